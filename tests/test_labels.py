"""Grasp labels: views, contacts, FCM, HPM, collision, caching (fgc_sim.grasp)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from fgc_sim.grasp import labels as labels_mod
from fgc_sim.grasp.collision import gripper_hits_points
from fgc_sim.grasp.contacts import grasp_contacts
from fgc_sim.grasp.fcm import MU_LEVELS, force_closure_score, friction_angles, min_friction
from fgc_sim.grasp.gripper import DEFAULT_GRIPPER, GripperGeometry
from fgc_sim.grasp.hpm import HPM_WEIGHTS, gravity_distance
from fgc_sim.grasp.labels import (
    LabelParams,
    compute_object_labels,
    compute_point_labels,
    label_cache_path,
    label_key,
    load_labels,
    save_labels,
)
from fgc_sim.grasp.sampling import sample_surface_even
from fgc_sim.grasp.status import GraspStatus
from fgc_sim.grasp.views import DEPTHS, generate_views, grasp_rotations, viewpoint_to_matrix

YCB = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "ycb_sample"
TOP_DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FGC_SIM_CACHE", str(tmp_path / "cache"))


def _fcm_of(mesh, point, rotation, depth=0.03):
    """mu, status and width of one hand-made grasp (rotation (3, 3)) at one depth."""
    con = grasp_contacts(mesh, np.asarray(point, float)[None], rotation[None, None], np.array([depth]), DEFAULT_GRIPPER)
    mu = min_friction(friction_angles(con.points, con.normals))
    return float(mu[0, 0, 0, 0]), int(con.status[0, 0, 0, 0]), float(con.width[0, 0, 0, 0]), con


# --- views ---------------------------------------------------------------------------------


def test_views_follow_graspnet_fibonacci_lattice():
    v = generate_views(300)
    assert v.shape == (300, 3)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(v[:, 2], (2 * np.arange(300) + 1) / 300 - 1)
    phi = (np.sqrt(5) - 1) / 2
    np.testing.assert_allclose(np.arctan2(v[5, 1], v[5, 0]) % (2 * np.pi), (2 * np.pi * 5 * phi) % (2 * np.pi))


def test_rotations_are_graspnet_frames():
    r = grasp_rotations()
    assert r.shape == (300, 12, 3, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(r[:, 0, :, 0], -generate_views(300), atol=1e-12)  # x = approach = -view
    base = r[:, 0]
    assert np.allclose(base[:, 2, 1], 0.0)  # angle-0 closing axis is horizontal
    # angle k rotates y about x by k*pi/12
    ang = np.pi / 12 * 3
    np.testing.assert_allclose(r[:, 3, :, 1], np.cos(ang) * base[:, :, 1] + np.sin(ang) * base[:, :, 2], atol=1e-12)
    # vertical approach: degenerate y -> (0, 1, 0)
    np.testing.assert_allclose(viewpoint_to_matrix(TOP_DOWN, 0.0)[:, 1], [0, 1, 0])


# --- FCM on hand-made grasps ---------------------------------------------------------------


def test_box_across_parallel_faces_is_mu_01():
    box = trimesh.creation.box((0.2, 0.05, 0.1))
    mu, status, width, con = _fcm_of(box, [0, 0, 0.05], viewpoint_to_matrix(TOP_DOWN, 0.0))
    assert status == GraspStatus.VALID
    assert mu == pytest.approx(0.1)
    assert force_closure_score(np.array([mu]))[0] == pytest.approx(1.0)
    assert width == pytest.approx(0.05 + DEFAULT_GRIPPER.width_margin)
    np.testing.assert_allclose(con.points[0, 0, 0, 0, :, 1], [-0.025, 0.025], atol=1e-9)


@pytest.mark.parametrize("deg", [12.0, 25.0, 38.0, 44.0, 50.0])
def test_closing_axis_tilted_from_face_normals_gets_smallest_bin_above_tan(deg):
    # Top-down on a box; in-plane angle a turns the closing axis by a from the face normals.
    box = trimesh.creation.box((0.2, 0.04, 0.1))
    a = np.radians(deg)
    mu, status, _, _ = _fcm_of(box, [0, 0, 0.05], viewpoint_to_matrix(TOP_DOWN, a))
    assert status == GraspStatus.VALID
    t = np.tan(a)
    expected = MU_LEVELS[MU_LEVELS >= t].min() if t <= MU_LEVELS.max() else -1.0
    assert mu == pytest.approx(expected)


@pytest.mark.parametrize("deg", [8.0, 20.0, 33.0])
def test_wedge_with_tilted_faces(deg):
    # Trapezoid prism: side faces tilted by a from vertical, closed across them top-down.
    a = np.radians(deg)
    half_top, half_bot, h, length = 0.025, 0.025 + 0.08 * np.tan(a), 0.08, 0.1
    xs = [-half_bot, half_bot, half_top, -half_top]
    zs = [0.0, 0.0, h, h]
    pts = [[x, y, z] for x, z in zip(xs, zs) for y in (-length / 2, length / 2)]
    wedge = trimesh.convex.convex_hull(pts)
    # Closing along world x: approach -z at angle 0 gives y = (0, 1, 0); turn by 90 deg.
    mu, status, _, _ = _fcm_of(wedge, [0, 0, h], viewpoint_to_matrix(TOP_DOWN, np.pi / 2), depth=0.03)
    assert status == GraspStatus.VALID
    assert mu == pytest.approx(MU_LEVELS[MU_LEVELS >= np.tan(a)].min())


def test_sphere_grasps_through_centre_are_antipodal():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.03)
    pts = sample_surface_even(sphere, 0.02, seed=3, max_points=6).points
    con = grasp_contacts(sphere, pts, grasp_rotations(), DEPTHS, DEFAULT_GRIPPER)
    ok = con.status == GraspStatus.VALID
    through = ok & (gravity_distance(con.points, np.zeros(3)) < 1e-3)
    assert through.sum() > 20
    mu = min_friction(friction_angles(con.points, con.normals))
    assert np.all(mu[through] == pytest.approx(0.1))


def test_too_wide_is_rejected_and_scores_minus_one():
    box = trimesh.creation.box((0.3, 0.12, 0.1))  # 0.12 m across the closing axis > stroke
    _, status, width, _ = _fcm_of(box, [0, 0, 0.05], viewpoint_to_matrix(TOP_DOWN, 0.0))
    assert status == GraspStatus.TOO_WIDE and np.isnan(width)
    box2 = trimesh.creation.box((0.3, 0.105, 0.1))  # fits, but 0.105 + margin > 0.11
    _, status2, _, _ = _fcm_of(box2, [0, 0, 0.05], viewpoint_to_matrix(TOP_DOWN, 0.0))
    assert status2 == GraspStatus.TOO_WIDE
    lab = compute_point_labels(box, box.center_mass, np.array([[0, 0, 0.05]]), name="wide box")
    assert np.all(lab.fcm[lab.status == GraspStatus.TOO_WIDE] == -1)
    assert np.all(lab.width[lab.valid] <= DEFAULT_GRIPPER.max_width)


def test_finger_hitting_a_bump_collides():
    box = trimesh.creation.box((0.2, 0.05, 0.1))
    # A small block beside the +y face, off the contact line (world x 0.004..0.009) but
    # inside the 0.02-high finger: pad lines miss it, the finger box does not.
    bump = trimesh.creation.box((0.005, 0.005, 0.03))
    bump.apply_translation([0.0065, 0.0335, 0.035])
    mesh = trimesh.util.concatenate([box, bump])
    rot = viewpoint_to_matrix(TOP_DOWN, 0.0)
    con = grasp_contacts(mesh, np.array([[0, 0, 0.05]]), rot[None, None], np.array([0.03]), DEFAULT_GRIPPER)
    assert con.status[0, 0, 0, 0] == GraspStatus.VALID and not con.ray_collision[0, 0, 0, 0]
    surf = sample_surface_even(mesh, 0.002, seed=1).points - [0, 0, 0.05]
    hit = gripper_hits_points(
        surf, rot[None, None], con.width[0], np.array([0.03]), np.ones((1, 1, 1), bool), DEFAULT_GRIPPER
    )
    assert hit[0, 0, 0]
    clear = sample_surface_even(box, 0.002, seed=1).points - [0, 0, 0.05]
    assert not gripper_hits_points(
        clear, rot[None, None], con.width[0], np.array([0.03]), np.ones((1, 1, 1), bool), DEFAULT_GRIPPER
    )[0, 0, 0]


def test_off_centre_grasp_collides():
    box = trimesh.creation.box((0.2, 0.05, 0.1))
    con = grasp_contacts(
        box,
        np.array([[0, 0.012, 0.05]]),
        viewpoint_to_matrix(TOP_DOWN, 0.0)[None, None],
        np.array([0.03]),
        DEFAULT_GRIPPER,
    )
    # Contacts at -0.037 / +0.013 from the centre: a finger at -w/2 would start inside the box.
    assert con.status[0, 0, 0, 0] == GraspStatus.VALID and con.ray_collision[0, 0, 0, 0]


def test_collision_matches_brute_force_box_test():
    rng = np.random.default_rng(0)
    g = GripperGeometry()
    rot = grasp_rotations(20, np.arange(12) * np.pi / 12)
    depths = np.asarray(DEPTHS)
    widths = rng.uniform(0.02, 0.11, size=(20, 12, 4))
    mask = rng.random((20, 12, 4)) < 0.8
    rel = rng.uniform(-0.07, 0.07, size=(3000, 3))
    fast = gripper_hits_points(rel, rot, widths, depths, mask, g)
    local = np.einsum("mi,vaij->vamj", rel, rot)  # (V, A, M, 3)
    boxes = g.box_extents(widths, np.broadcast_to(depths, widths.shape))
    slow = np.zeros_like(fast)
    for part, lo_hi in boxes.items():
        lo, hi = lo_hi[..., 0, :], lo_hi[..., 1, :]  # (V, A, D, 3)
        p = local[:, :, None]  # (V, A, 1, M, 3)
        inside = (p > lo[..., None, :]) & (p < hi[..., None, :])
        if part == "plate":  # plate's far face is closed: x in (-db - pt, -db]
            inside[..., 0] = (p[..., 0] > lo[..., None, 0]) & (p[..., 0] <= hi[..., None, 0])
        else:  # fingers' inner / outer faces are closed: |y| in [w/2, w/2 + fw]
            inside[..., 1] = (p[..., 1] >= lo[..., None, 1]) & (p[..., 1] <= hi[..., None, 1])
        slow |= inside.all(axis=-1).any(axis=-1)
    np.testing.assert_array_equal(fast, slow & mask)
    assert fast.sum() > 50


# --- full label sets ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def capsule_labels(tmp_path_factory):
    mesh = trimesh.creation.capsule(height=0.06, radius=0.028, count=[24, 24])
    params = LabelParams(max_points=24)
    return mesh, compute_object_labels(mesh, mesh.center_mass, params, name="capsule", cache=False)


def test_label_layout_and_invalid_entries(capsule_labels):
    _, lab = capsule_labels
    n = len(lab.points)
    assert lab.points.shape == (n, 3)
    assert lab.offsets.shape == (n, 300, 12, 4, 3) and lab.offsets.dtype == np.float32
    for arr in (lab.collision, lab.fcm, lab.hpm, lab.mu, lab.status, lab.s_f1, lab.s_g):
        assert arr.shape == (n, 300, 12, 4)
    np.testing.assert_allclose(lab.offsets[0, 0, 5, 2, :2], [5 * np.pi / 12, 0.03], rtol=1e-6)
    invalid = ~lab.valid
    assert np.all(lab.fcm[invalid] == -1) and np.all(lab.hpm[invalid] == -1)
    assert lab.collision.any() and np.all(lab.fcm[lab.collision] == -1)
    assert np.all(lab.hpm[lab.collision] == -1)
    assert np.all(lab.status[lab.valid] == GraspStatus.VALID)
    assert np.all((lab.width[lab.valid] > 0) & (lab.width[lab.valid] <= 0.11))
    np.testing.assert_allclose(lab.fcm[lab.valid], 1.1 - lab.mu[lab.valid], atol=1e-6)


def test_fcm_has_ten_levels_and_hpm_is_fine_grained(capsule_labels):
    _, lab = capsule_labels
    fcm = lab.fcm[lab.valid]
    hpm = lab.hpm[lab.valid]
    assert len(np.unique(fcm)) <= 10
    assert set(np.round(np.unique(fcm).astype(float), 6)) <= set(np.round(1.1 - MU_LEVELS, 6))
    assert len(np.unique(hpm)) > 1000
    assert hpm.min() >= 0.0 and hpm.max() <= 1.0
    assert hpm.max() == pytest.approx(1.0) and hpm.min() == pytest.approx(lab.params.hpm_floor)
    for term in (lab.s_f1, lab.s_f2, lab.s_g, lab.s_c):
        t = term[lab.valid]
        assert t.min() >= 0.0 and t.max() <= 1.0 + 1e-3
    assert lab.s_g[lab.valid].max() == pytest.approx(1.0, abs=1e-3)


def test_hpm_is_the_weighted_sum_renormalised(capsule_labels):
    _, lab = capsule_labels
    v = lab.valid
    raw = 0.7 * lab.fcm[v] + 0.2 * lab.s_f1[v] * lab.s_f2[v] + 0.05 * lab.s_g[v] + 0.05 * lab.s_c[v]
    expected = 0.01 + 0.99 * (raw - raw.min()) / (raw.max() - raw.min())
    np.testing.assert_allclose(lab.hpm[v], expected, atol=2e-3)  # terms are stored at float16
    assert np.corrcoef(lab.hpm[v], lab.fcm[v])[0, 1] > 0.8


def test_hpm_with_other_weights_leaves_terms_out_and_keeps_the_default(capsule_labels):
    _, lab = capsule_labels
    v = lab.valid
    np.testing.assert_allclose(lab.hpm_with_weights(HPM_WEIGHTS)[v], lab.hpm[v], atol=2e-3)
    assert np.all(lab.hpm_with_weights((0.7, 0.0, 0.05, 0.0))[~v] == -1)
    # Force closure alone: min-max of S_t, so the same order as FCM within the object.
    t_only = lab.hpm_with_weights((0.7, 0.0, 0.0, 0.0))[v]
    fcm = lab.fcm[v]
    np.testing.assert_allclose(t_only, 0.01 + 0.99 * (fcm - fcm.min()) / (fcm.max() - fcm.min()), atol=1e-5)
    # Clearance alone ranks by S_c, and leaving it out of HPM changes the labels.
    order = np.argsort(lab.s_c[v], kind="stable")
    assert np.all(np.diff(lab.hpm_with_weights((0.0, 0.0, 0.0, 1.0))[v][order]) >= 0)
    assert np.abs(lab.hpm_with_weights((0.7, 0.2, 0.05, 0.0))[v] - lab.hpm[v]).max() > 1e-3
    with pytest.raises(ValueError, match="four finite numbers"):
        lab.hpm_with_weights((0.7, 0.2, -0.05, 0.05))


def test_sampling_is_deterministic_and_spaced():
    mesh = trimesh.creation.box((0.1, 0.1, 0.1))
    a = sample_surface_even(mesh, 0.01, seed=4).points
    b = sample_surface_even(mesh, 0.01, seed=4).points
    c = sample_surface_even(mesh, 0.01, seed=5).points
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert 0.5 * 600 < len(a) < 2.5 * 600  # about area / spacing^2
    np.testing.assert_allclose(np.abs(a).max(axis=1), 0.05, atol=1e-9)  # on the surface


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")  # trimesh OBJ load
@pytest.mark.parametrize("obj", ["004_sugar_box", "006_mustard_bottle", "025_mug"])
def test_ycb_scans_label_without_error(obj):
    path = YCB / obj / "textured.obj"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    mesh = trimesh.load(path, force="mesh")
    lab = compute_object_labels(mesh, mesh.center_mass, LabelParams(max_points=6), name=obj, cache=False)
    assert lab.valid.any()
    assert len(np.unique(lab.fcm[lab.valid])) <= 10
    assert lab.hpm[lab.valid].min() >= 0 and lab.hpm[lab.valid].max() <= 1


# --- cache and bad input --------------------------------------------------------------------


def test_second_call_hits_the_cache(monkeypatch):
    mesh = trimesh.creation.box((0.05, 0.06, 0.08))
    params = LabelParams(max_points=3)
    first = compute_object_labels(mesh, mesh.center_mass, params, name="box")
    assert not first.from_cache
    assert label_cache_path(first.key).is_file()

    def boom(*a, **k):
        raise AssertionError("recomputed despite a cache entry")

    monkeypatch.setattr(labels_mod, "_compute", boom)
    second = compute_object_labels(mesh.copy(), mesh.center_mass, params, name="box")
    assert second.from_cache and second.key == first.key
    for name in ("points", "width", "collision", "status", "mu", "fcm", "hpm", "s_f1", "s_f2", "s_g", "s_c"):
        np.testing.assert_array_equal(getattr(second, name), getattr(first, name), err_msg=name)
    # a different parameter or centre of mass is a different entry
    assert label_key(mesh, mesh.center_mass, LabelParams(max_points=4)) != first.key
    assert label_key(mesh, mesh.center_mass + 0.01, params) != first.key


def test_corrupt_cache_entry_is_recomputed():
    mesh = trimesh.creation.box((0.05, 0.06, 0.08))
    params = LabelParams(max_points=2)
    first = compute_object_labels(mesh, mesh.center_mass, params, name="box")
    label_cache_path(first.key).write_bytes(b"not an npz")
    again = compute_object_labels(mesh, mesh.center_mass, params, name="box")
    assert not again.from_cache
    np.testing.assert_array_equal(again.hpm, first.hpm)


@pytest.mark.parametrize(
    "mesh",
    [
        trimesh.Trimesh(),
        trimesh.Trimesh(vertices=[[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], faces=[[0, 1, 2]], process=False),
        trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [2, 0, 0]], faces=[[0, 1, 2]], process=False),
        "not a mesh",
    ],
    ids=["empty", "nan", "zero-area", "string"],
)
def test_bad_mesh_raises_naming_it_and_caches_nothing(mesh, tmp_path):
    with pytest.raises(ValueError, match="broken_thing"):
        compute_object_labels(mesh, np.zeros(3), LabelParams(max_points=2), name="broken_thing")
    cache = tmp_path / "cache" / "labels"
    assert not cache.exists() or not any(cache.iterdir())


def test_bad_centre_of_mass_raises():
    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    with pytest.raises(ValueError, match="centre of mass"):
        compute_object_labels(mesh, [0, np.inf, 0], LabelParams(max_points=2), name="cube")


def test_save_and_load_round_trip(tmp_path, capsule_labels):
    _, lab = capsule_labels
    path = save_labels(lab, tmp_path / "capsule.npz")
    back = load_labels(path)
    np.testing.assert_array_equal(back.hpm, lab.hpm)
    np.testing.assert_array_equal(back.fcm, lab.fcm)
    np.testing.assert_array_equal(back.collision, lab.collision)
    assert back.params == lab.params
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="junk.npz"):
        load_labels(tmp_path / "junk.npz")
    assert (tmp_path / "junk.npz").exists()  # a user's file is never deleted


def test_flatness_is_high_on_faces_low_at_edges_and_ignores_far_wall():
    from scipy.spatial import cKDTree

    from fgc_sim.grasp.hpm import contact_flatness

    box = trimesh.creation.box((0.1, 0.1, 0.1))
    s = sample_surface_even(box, 0.003, seed=1)
    tree = cKDTree(s.points)
    q = np.array([[0.0, 0.0, 0.05], [0.0, 0.049, 0.05]])  # top-face centre, 1 mm from an edge
    f = contact_flatness(tree, s.normals, q, np.array([[0, 0, 1.0], [0, 0, 1.0]]))
    assert f[0] == pytest.approx(1.0) and f[1] < 0.8
    # a 2 mm thin plate: the underside's neighbours do not make the top look curved
    plate = trimesh.creation.box((0.1, 0.1, 0.002))
    sp = sample_surface_even(plate, 0.003, seed=1)
    fp = contact_flatness(cKDTree(sp.points), sp.normals, np.array([[0.0, 0.0, 0.001]]), np.array([[0, 0, 1.0]]))
    assert fp[0] == pytest.approx(1.0)


def test_gripper_sketch_puts_fingertips_width_apart():
    from fgc_sim.grasp.plot import gripper_sketch

    rot = viewpoint_to_matrix(TOP_DOWN, 0.3)[None]
    segs = gripper_sketch(rot, np.array([[0.0, 0.0, 0.1]]), np.array([0.06]), np.array([0.03]))
    left_tip, right_tip = segs[0, 0, 0], segs[0, 2, 1]
    assert np.linalg.norm(left_tip - right_tip) == pytest.approx(0.06)
    np.testing.assert_allclose((left_tip + right_tip) / 2, [0, 0, 0.07])  # 0.03 below the centre
