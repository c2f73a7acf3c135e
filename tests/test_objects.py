"""Object library: stand-ins, loaders, decomposition cache, mass properties."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from fgc_sim.paths import cache_dir
from fgc_sim.sim.objects import CLUTTER_SCENES, SINGLE_OBJECT_IDS, STANDINS, load_object, load_standin
from fgc_sim.sim.objects.decompose import (
    DecompositionParams,
    convex_decomposition,
    decomposition_key,
    rounded_decomposition_key,
)
from fgc_sim.sim.objects.standins import standin_mesh

CHEAP = DecompositionParams(threshold=0.2, max_convex_hull=4, preprocess_resolution=20, mcts_iterations=20)


def test_every_table_object_has_a_standin():
    table_ids = set(SINGLE_OBJECT_IDS) | {i for ids in CLUTTER_SCENES.values() for i in ids}
    assert table_ids == set(STANDINS)
    assert len(table_ids) == 21  # 8 single + 20 clutter slots, 7 shared between them


@pytest.mark.parametrize("object_id", sorted(STANDINS))
def test_standin_is_watertight_sized_and_deterministic(object_id: int):
    mesh = standin_mesh(object_id)
    assert mesh.is_watertight and mesh.volume > 0
    assert 0.03 <= mesh.extents.max() <= 0.2, mesh.extents  # hand-held goods
    assert mesh.extents.min() <= 0.105, "must fit the RG2's 110 mm stroke along some axis"
    again = standin_mesh(object_id)
    assert np.array_equal(mesh.vertices, again.vertices) and np.array_equal(mesh.faces, again.faces)


def test_a_mesh_moved_by_float_round_off_finds_its_committed_parts():
    """Another CPU's float kernels move a procedural mesh's last bits (AVX-512: up to 1.4e-17 m);
    the committed parts must still be found (by the manifest's rounded key), not recomputed."""
    from fgc_sim.paths import assets_dir

    committed = assets_dir() / "objects" / "standins"
    mesh = standin_mesh(39)
    exact, key = convex_decomposition(mesh, DecompositionParams(), search_dirs=(committed,))
    moved = mesh.copy()
    moved.vertices = np.nextafter(moved.vertices, np.inf)  # one ulp up
    assert decomposition_key(moved, DecompositionParams()) != key
    assert rounded_decomposition_key(moved, DecompositionParams()) == rounded_decomposition_key(
        mesh, DecompositionParams()
    )
    parts, found = convex_decomposition(moved, DecompositionParams(), search_dirs=(committed,))
    assert found == key
    assert all(np.array_equal(a, b) for a, b in zip(parts.vertices, exact.vertices))


def test_standins_use_committed_decompositions_not_coacd():
    """A cold machine must not run CoACD for the stand-ins: parts come from assets/.

    Checked by key as well as through the cache: a test that loaded a stand-in earlier in
    the session leaves its parts in the cache, which hid 11 missing files once.
    """
    from fgc_sim.paths import assets_dir

    committed = assets_dir() / "objects" / "standins"
    manifest = json.loads((committed / "manifest.json").read_text())["objects"]
    by_rounded = {e["rounded_key"]: e["key"] for e in manifest.values()}

    def committed_file(mesh: trimesh.Trimesh) -> Path:
        exact = committed / f"{decomposition_key(mesh, DecompositionParams())}.npz"
        if exact.is_file():
            return exact
        return committed / f"{by_rounded.get(rounded_decomposition_key(mesh, DecompositionParams()), 'none')}.npz"

    missing = [i for i in sorted(STANDINS) if not committed_file(standin_mesh(i)).is_file()]
    assert not missing, (
        f"stand-ins {missing}: parts missing from {committed}; run python -m fgc_sim.sim.objects.generate_assets"
    )
    before = set((cache_dir() / "coacd").glob("*.npz")) if (cache_dir() / "coacd").exists() else set()
    for object_id in sorted(STANDINS):
        asset = load_object(object_id, standins=True)
        assert asset.origin == "standin"
        assert len(asset.parts) >= 1
        assert asset.mass == pytest.approx(STANDINS[object_id].mass)
        assert np.all(np.linalg.eigvalsh(asset.inertia) > 0)
        # centre of mass inside the bounding box
        assert np.all(asset.center_of_mass >= asset.mesh.bounds[0] - 1e-9)
        assert np.all(asset.center_of_mass <= asset.mesh.bounds[1] + 1e-9)
    after = set((cache_dir() / "coacd").glob("*.npz")) if (cache_dir() / "coacd").exists() else set()
    assert after == before, "stand-in decompositions missing from assets/objects/standins: run generate_assets"


def test_concave_standins_are_split_into_several_parts():
    assert len(load_object(67).parts) > 3  # lion: legs, mane, tail
    assert len(load_standin(12).parts) == 1  # apple: nearly convex, keeps its hull


def test_decomposition_cache_hit_and_key(tmp_path):
    mesh = trimesh.creation.annulus(r_min=0.02, r_max=0.035, height=0.03)
    parts, key = convex_decomposition(mesh, CHEAP)
    assert len(parts) >= 2  # a ring is not convex
    again, key2 = convex_decomposition(mesh, CHEAP)
    assert key2 == key and all(np.array_equal(a, b) for a, b in zip(parts.vertices, again.vertices))
    assert decomposition_key(mesh, DecompositionParams()) != key  # parameters are part of the key
    assert not list((cache_dir() / "coacd").glob(".*tmp*")), "no temporary files left behind"


def test_mass_override_and_density():
    heavy = load_object(5, mass=0.5)
    assert heavy.mass == pytest.approx(0.5) and heavy.mass_source == "given by the caller"
    light = load_object(5)
    np.testing.assert_allclose(heavy.inertia / 0.5, light.inertia / light.mass, rtol=1e-9)


def test_mesh_file_and_graspnet_folder(tmp_path: Path):
    mesh = standin_mesh(59)  # soap bar
    models = tmp_path / "models" / "059"
    models.mkdir(parents=True)
    mesh.export(models / "nontextured.ply")
    asset = load_object(59, objects_dir=tmp_path / "models", params=CHEAP)
    assert asset.object_id == 59 and asset.name == "soap" and asset.source.endswith("nontextured.ply")
    assert asset.mass == pytest.approx(500.0 * mesh.volume, rel=1e-3)  # default density
    assert asset.origin == "external" and asset.mass_source.startswith("estimated: 500 kg/m^3")
    stl = tmp_path / "bar.stl"
    mesh.export(stl)
    from_file = load_object(stl, density=800.0, params=CHEAP)
    assert from_file.name == "bar" and from_file.mass == pytest.approx(800.0 * mesh.volume, rel=1e-3)


@pytest.mark.slow  # tens of seconds; run with -m slow
def test_open_scan_still_gets_mass_properties(tmp_path: Path):
    """Scans are not watertight: mass properties come from the convex parts."""
    box = trimesh.creation.box(extents=(0.06, 0.05, 0.04))
    box.update_faces(np.arange(len(box.faces)) != 0)  # punch a hole
    assert not box.is_watertight
    path = tmp_path / "open_box.obj"
    box.export(path)
    asset = load_object(path, mass=0.2, params=CHEAP)
    assert not asset.watertight and asset.mass == pytest.approx(0.2)
    np.testing.assert_allclose(asset.center_of_mass, [0, 0, 0], atol=5e-3)  # coarse CHEAP parts


@pytest.mark.parametrize("content,error", [(b"", "empty"), (b"this is not a mesh\n\x00\x01", "")])
def test_bad_mesh_files_raise_naming_the_file_and_leave_no_cache(tmp_path: Path, content: bytes, error: str):
    path = tmp_path / "broken.obj"
    path.write_bytes(content)
    before = sorted(os.listdir(cache_dir()))
    with pytest.raises(ValueError, match="broken.obj") as info:
        load_object(path)
    assert error in str(info.value)
    assert sorted(os.listdir(cache_dir())) == before


def test_missing_and_unsupported_files(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        load_object(tmp_path / "nope.obj")
    odd = tmp_path / "mesh.xyz"
    odd.write_text("1 2 3\n")
    with pytest.raises(ValueError, match="unsupported format"):
        load_object(odd)
    with pytest.raises(FileNotFoundError, match="042"):
        load_object(42, objects_dir=tmp_path)
    with pytest.raises(KeyError, match="no object with id 99"):
        load_object(99)  # neither a shipped scan nor a stand-in


def test_millimetre_meshes_are_rejected(tmp_path: Path):
    path = tmp_path / "mm.stl"
    trimesh.creation.box(extents=(60.0, 50.0, 40.0)).export(path)
    with pytest.raises(ValueError, match="expected metres"):
        load_object(path)


@pytest.mark.slow
@pytest.mark.parametrize("folder", ["004_sugar_box", "006_mustard_bottle", "025_mug"])
def test_ycb_scans_load_and_decompose(ycb_sample: Path, folder: str):
    asset = load_object(ycb_sample / folder)
    assert len(asset.parts) >= 1 and asset.mass > 0
    assert np.all(np.linalg.eigvalsh(asset.inertia) > 0)
