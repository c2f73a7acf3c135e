"""Object assets: a surface mesh, its mass properties and its convex collision parts.

``load_object`` is the one entry point: a GraspNet id (the shipped YCB scan where there is
one, else the embedded stand-in; ``standins=True`` prefers the stand-in; with
``objects_dir`` the real model from a GraspNet-1Billion ``models/`` folder), an id of the
shipped real set (``fgc_sim.sim.objects.real``), a YCB ``google_16k`` folder, or any
OBJ/PLY/STL file. Scans that are not watertight still work: their mass properties come
from the union of convex parts instead of the (open) surface.

Every asset says where it came from (``origin``: "real" for the shipped scans, "standin",
"external" for anything read from the user's disk) and where its mass came from
(``mass_source``: the manifest's words, or "estimated: ..." for a density guess).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
import trimesh

from fgc_sim.cache import content_hash
from fgc_sim.paths import assets_dir
from fgc_sim.sim.objects.decompose import ConvexParts, DecompositionParams, convex_decomposition
from fgc_sim.sim.objects.graspnet_names import graspnet_name
from fgc_sim.sim.objects.loaders import load_mesh_file, name_from_path, resolve_mesh_path
from fgc_sim.sim.objects.manifest import ManifestEntry, read_manifest
from fgc_sim.sim.objects.real import (
    FIRST_EXTRA_ID,
    REAL_SET_VERSION,
    has_real,
    read_shipped_mesh,
    real_objects,
    real_set_dir,
)
from fgc_sim.sim.objects.standins import STANDIN_VERSION, STANDINS, standin_mesh

#: Density used when neither a mass nor a density is given: light plastic/cardboard goods.
DEFAULT_DENSITY = 500.0


@dataclass
class ObjectAsset:
    """Everything the simulator and the label generator need to know about one object."""

    name: str
    object_id: int | None
    mesh: trimesh.Trimesh  # surface in the object frame, metres
    mass: float
    center_of_mass: np.ndarray  # (3,), object frame
    inertia: np.ndarray  # (3, 3) about the centre of mass, object frame
    parts: ConvexParts
    key: str  # content hash of mesh + decomposition parameters
    source: str  # "standin", or the file it was read from
    watertight: bool = field(default=False)
    origin: str = "external"  # "real" (shipped scan), "standin" or "external" (user's mesh)
    mass_source: str = ""  # where ``mass`` comes from; starts with "estimated" for a density guess

    @property
    def label(self) -> str:
        """Human-readable tag used in tables: ``"5 banana"`` or the file stem."""
        return f"{self.object_id} {self.name}" if self.object_id is not None else self.name


def _mass_properties(
    mesh: trimesh.Trimesh, parts: ConvexParts, mass: float | None, density: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it; volume integrals from the watertight surface or the parts."""
    # trimesh types concatenate() as returning a Geometry; given meshes it returns a Trimesh.
    solid = (
        mesh
        if mesh.is_watertight and mesh.volume > 0
        else cast(trimesh.Trimesh, trimesh.util.concatenate(parts.meshes()))
    )
    volume = float(solid.volume)
    if not np.isfinite(volume) or volume <= 0:
        raise ValueError(f"object has no positive volume ({volume}); cannot compute mass properties")
    total = float(mass) if mass is not None else density * volume
    if total <= 0:
        raise ValueError(f"object mass must be positive, got {total}")
    com = np.asarray(solid.center_mass, dtype=float)
    inertia = np.asarray(solid.moment_inertia, dtype=float) * (total / volume)  # trimesh uses unit density
    return total, com, inertia


def _committed_parts_dir() -> Path:
    return assets_dir() / "objects" / "standins"


@dataclass(frozen=True)
class ObjectIdentity:
    """What an object id stands for, known without loading it: name, origin, mass and its source.

    ``mass`` is None where it will be estimated from the volume of the convex parts
    (``density`` kg/m^3); ``mass_source`` then starts with "estimated".
    """

    object_id: int
    name: str
    origin: str  # "real", "standin" or "external"
    mass: float | None
    mass_source: str
    density: float = DEFAULT_DENSITY

    def as_dict(self) -> dict[str, object]:
        return {"name": self.name, "origin": self.origin, "mass": self.mass, "mass_source": self.mass_source}


def identify_object(
    object_id: int, objects_dir: str | Path | None = None, standins: bool = False, density: float = DEFAULT_DENSITY
) -> ObjectIdentity:
    """Which object ``load_object(object_id, objects_dir, standins=standins)`` loads, and its mass.

    Raises ``KeyError`` for an id that neither the shipped set nor the stand-ins have (with no ``objects_dir``).
    """
    object_id = int(object_id)
    if objects_dir is not None:
        listed = _manifest_entry(object_id, objects_dir)
        name = listed.name or graspnet_name(object_id) or f"{object_id:03d}"
        if listed.mass is not None:
            source = listed.mass_source or f"manifest {Path(objects_dir) / 'objects.toml'}"
            return ObjectIdentity(object_id, name, "external", listed.mass, source)
        why = "no mass in objects.toml" if listed.density is not None else "no objects.toml entry"
        dens = listed.density or density
        return ObjectIdentity(object_id, name, "external", None, f"estimated: {dens:g} kg/m^3 x volume ({why})", dens)
    if has_real(object_id) and not (standins and object_id in STANDINS):
        obj = real_objects()[object_id]
        return ObjectIdentity(object_id, obj.name, "real", obj.mass, obj.mass_source)
    if object_id in STANDINS:
        entry = STANDINS[object_id]
        return ObjectIdentity(object_id, entry.name, "standin", entry.mass, "stand-in: the real object's mass")
    real = sorted(real_objects()) if has_real(FIRST_EXTRA_ID) else []
    raise KeyError(
        f"no object with id {object_id}: the shipped real objects are {real}, the stand-ins "
        f"{sorted(STANDINS)}; load GraspNet models with objects_dir=..."
    )


def load_object(
    spec: int | str | Path,
    objects_dir: str | Path | None = None,
    mass: float | None = None,
    density: float = DEFAULT_DENSITY,
    params: DecompositionParams = DecompositionParams(),
    standins: bool = False,
) -> ObjectAsset:
    """Load and decompose an object.

    ``spec``: an object id (``objects_dir`` given: the model in that GraspNet ``models/``
    folder, named and weighed by its ``objects.toml`` where it has one; otherwise the shipped
    YCB scan, or the embedded stand-in where there is no scan or ``standins`` is set), or a
    path to a mesh file or a YCB folder. ``mass`` overrides everything; stand-ins and
    shipped scans default to the real object's mass, other meshes to ``density`` x volume.
    See ``identify_object`` for which object an id means.
    """
    if isinstance(spec, (int, np.integer)):
        who = identify_object(int(spec), objects_dir, standins, density)
        if who.origin == "real":
            return load_real_object(who.object_id, mass=mass)
        if who.origin == "standin":
            return load_standin(who.object_id, mass=mass, params=params)
        assert objects_dir is not None  # without one, identify_object gives "real", "standin" or raises
        listed = _manifest_entry(who.object_id, objects_dir)
        path = Path(objects_dir) / listed.mesh if listed.mesh else resolve_mesh_path(spec, objects_dir)
        path = resolve_mesh_path(path)
        name, object_id, density = who.name, who.object_id, who.density
        mass, mass_source = (mass, "given by the caller") if mass is not None else (who.mass, who.mass_source)
    else:
        path = resolve_mesh_path(spec)
        name, object_id = name_from_path(path), None
        mass_source = "given by the caller" if mass is not None else f"estimated: {density:g} kg/m^3 x volume"
    mesh = load_mesh_file(path)
    parts, key = convex_decomposition(mesh, params)
    total, com, inertia = _mass_properties(mesh, parts, mass, density)
    return ObjectAsset(
        name,
        object_id,
        mesh,
        total,
        com,
        inertia,
        parts,
        key,
        str(path),
        bool(mesh.is_watertight),
        "external",
        mass_source,
    )


def load_standin(
    object_id: int, mass: float | None = None, params: DecompositionParams = DecompositionParams()
) -> ObjectAsset:
    """The embedded procedural stand-in for GraspNet id ``object_id`` (committed parts, real mass)."""
    mesh = standin_mesh(int(object_id))
    entry = STANDINS[int(object_id)]
    parts, key = convex_decomposition(mesh, params, search_dirs=(_committed_parts_dir(),))
    total, com, inertia = _mass_properties(mesh, parts, entry.mass if mass is None else mass, DEFAULT_DENSITY)
    return ObjectAsset(
        entry.name,
        entry.object_id,
        mesh,
        total,
        com,
        inertia,
        parts,
        content_hash(key, f"standin-v{STANDIN_VERSION}"),
        "standin",
        True,
        "standin",
        "given by the caller" if mass is not None else "stand-in: the real object's mass",
    )


def load_real_object(object_id: int, mass: float | None = None) -> ObjectAsset:
    """A scan of the shipped real-object set, with its committed parts and official (or estimated) mass.

    Parts are looked up by the content key of the shipped mesh and the settings recorded in
    the manifest; a miss would run CoACD, which ``tests/test_real_objects.py`` rules out.
    """
    obj = real_objects()[int(object_id)]
    root = real_set_dir()
    path = root / obj.mesh
    mesh = read_shipped_mesh(path)
    parts, key = convex_decomposition(mesh, obj.decomposition, search_dirs=(root / "parts",))
    total, com, inertia = _mass_properties(mesh, parts, obj.mass if mass is None else mass, DEFAULT_DENSITY)
    return ObjectAsset(
        obj.name,
        obj.object_id,
        mesh,
        total,
        com,
        inertia,
        parts,
        content_hash(key, f"real-v{REAL_SET_VERSION}"),
        str(path),
        False,
        "real",
        "given by the caller" if mass is not None else obj.mass_source,
    )


def load_scaled_real_object(index: int, mass: float | None = None) -> ObjectAsset:
    """A scale variant of a shipped scan (``fgc_sim.sim.objects.scaled``): the scan and its parts stretched per axis.

    The mass is the real object's times the volume ratio (same density) unless given.
    """
    from fgc_sim.sim.objects.scaled import parse_variant_index, variant_key, variant_scale

    object_id, variant = parse_variant_index(index)
    base = load_real_object(object_id)
    scale = variant_scale(object_id, variant)
    mesh = base.mesh.copy()
    mesh.apply_transform(np.diag([*scale, 1.0]))
    parts = ConvexParts([v * scale for v in base.parts.vertices], [f.copy() for f in base.parts.faces])
    default_mass = base.mass * float(np.prod(scale))
    total, com, inertia = _mass_properties(mesh, parts, default_mass if mass is None else mass, DEFAULT_DENSITY)
    return ObjectAsset(
        f"{base.name}_x{variant}",
        None,
        mesh,
        total,
        com,
        inertia,
        parts,
        variant_key(base.key, scale),
        f"{base.source} scaled {np.round(scale, 3).tolist()}",
        False,
        "real-scaled",
        "given by the caller" if mass is not None else f"{base.mass_source}, x {np.prod(scale):.3f} (volume ratio)",
    )


def _manifest_entry(object_id: int | None, objects_dir: str | Path | None) -> ManifestEntry:
    """The ``objects.toml`` entry of ``object_id`` in ``objects_dir`` (an empty one if none)."""
    if object_id is None or objects_dir is None:
        return ManifestEntry(-1 if object_id is None else object_id)
    return read_manifest(objects_dir).get(object_id, ManifestEntry(object_id))


def load_family_object(
    family: str, index: int, mass: float | None = None, params: DecompositionParams = DecompositionParams()
) -> ObjectAsset:
    """A training object (``fgc_sim.sim.objects.families``) as an asset; parts cached like any mesh.

    Family ``"ycb"`` is the shipped real set, ``index`` the object id; ``"ycb-scaled"`` a
    scale variant of one of its scans (``fgc_sim.sim.objects.scaled``).
    """
    from fgc_sim.sim.objects.families import REAL_FAMILY, family_object
    from fgc_sim.sim.objects.scaled import SCALED_REAL_FAMILY

    if family == REAL_FAMILY:
        return load_real_object(index, mass=mass)
    if family == SCALED_REAL_FAMILY:
        return load_scaled_real_object(index, mass=mass)
    obj = family_object(family, index)
    parts, key = convex_decomposition(obj.mesh, params)
    total, com, inertia = _mass_properties(obj.mesh, parts, obj.mass if mass is None else mass, DEFAULT_DENSITY)
    return ObjectAsset(
        obj.name,
        None,
        obj.mesh,
        total,
        com,
        inertia,
        parts,
        key,
        f"family:{family}/{index}",
        True,
        "procedural",
        "family recipe density",
    )
