"""Built-in policies: output contract, seeding, no ground truth in the heuristic, oracle success."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import fgc_sim  # noqa: F401  (registers the environments)
from fgc_sim import policies
from fgc_sim.grasp.grasp_row import MAX_WIDTH, ROW_SIZE, SCORE, parse_row
from fgc_sim.policies.gripper_check import RG2, frames, lowest_z, points_in_gripper
from fgc_sim.policies.heuristic import AntipodalHeuristicPolicy
from fgc_sim.policies.network import SHIPPED
from fgc_sim.policies.oracle import OraclePolicy
from fgc_sim.policies.random_policy import RandomPolicy
from fgc_sim.sim import robot

NAMES = ("antipodal-heuristic", "oracle", "random")
#: Workspace of envs/world.toml plus the observation's 5 cm crop margin.
WS_X, WS_Y = (0.11, 0.45), (-0.17, 0.17)


@pytest.fixture(scope="module")
def env():
    # Privileged: the observations carry the ground-truth keys, so the tests can show which
    # policies ignore them (the evaluation withholds them from every policy but the oracle).
    e = gymnasium.make("FGCGrasp-Single-v0", privileged=True)
    yield e
    e.close()


@pytest.fixture(scope="module")
def scene_obs(env):
    """Two settled single-object scenes: (seed, observation) pairs."""
    out = []
    for seed, oid in ((3, 58), (4, 44)):
        obs, _ = env.reset(seed=seed, options={"object_id": oid})
        out.append((seed, oid, {k: np.copy(v) for k, v in obs.items()}))
    return out


def _plan(env, name, seed, oid, obs, policy_seed=0):
    env.reset(seed=seed, options={"object_id": oid})  # the oracle reads the live scene
    pol = policies.load(name, seed=policy_seed)
    pol.reset(env.unwrapped, seed=policy_seed)
    return pol.plan(obs)


@pytest.mark.parametrize("name", NAMES)
def test_load_by_name(name):
    pol = policies.load(name, seed=1)
    assert pol.name == name
    assert isinstance(pol, policies.Policy)
    assert name in policies.available()


@pytest.mark.parametrize("name", NAMES)
def test_rows_contract(env, scene_obs, name):
    for seed, oid, obs in scene_obs:
        rows = _plan(env, name, seed, oid, obs)
        assert isinstance(rows, np.ndarray) and rows.dtype == np.float64
        assert rows.ndim == 2 and rows.shape[1] == ROW_SIZE and len(rows) > 0
        assert np.all(np.diff(rows[:, SCORE]) <= 0), "rows must be sorted best first"
        for row in rows:
            g = parse_row(row)
            assert 0 < g.width <= MAX_WIDTH
            assert WS_X[0] <= g.translation[0] <= WS_X[1] and WS_Y[0] <= g.translation[1] <= WS_Y[1]
            assert -0.01 <= g.translation[2] <= 0.4
            assert g.approach[2] < 0.0, "approach must point down-ish"


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_rows(env, scene_obs, name):
    seed, oid, obs = scene_obs[0]
    a = _plan(env, name, seed, oid, obs, policy_seed=7)
    b = _plan(env, name, seed, oid, obs, policy_seed=7)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", ("antipodal-heuristic", "random"))
def test_different_seed_different_rows(scene_obs, name):
    _, _, obs = scene_obs[0]
    a, b = policies.load(name, seed=1), policies.load(name, seed=2)
    a.reset(None, seed=1)
    b.reset(None, seed=2)
    ra, rb = a.plan(obs), b.plan(obs)
    assert ra.shape != rb.shape or not np.array_equal(ra, rb)


def test_reset_reseeds(scene_obs):
    _, _, obs = scene_obs[0]
    pol = RandomPolicy(seed=0)
    pol.reset(None, seed=5)
    first = pol.plan(obs)
    pol.plan(obs)
    pol.reset(None, seed=5)
    np.testing.assert_array_equal(first, pol.plan(obs))


def test_heuristic_ignores_ground_truth(scene_obs):
    _, _, obs = scene_obs[1]
    pol = AntipodalHeuristicPolicy(seed=0)
    pol.reset(None, seed=0)
    ref = pol.plan(obs)
    scrambled = dict(obs)
    scrambled["points_object_id"] = np.random.default_rng(0).permutation(obs["points_object_id"])
    pol.reset(None, seed=0)
    np.testing.assert_array_equal(ref, pol.plan(scrambled))
    stripped = {k: v for k, v in obs.items() if k in ("points", "points_mask", "extrinsics")}
    pol.reset(None, seed=0)
    np.testing.assert_array_equal(ref, pol.plan(stripped))
    assert np.all(ref[:, 16] == -1), "the heuristic cannot know object ids"


@pytest.mark.parametrize("cls", (AntipodalHeuristicPolicy, RandomPolicy))
def test_empty_cloud_gives_empty_plan(scene_obs, cls):
    _, _, obs = scene_obs[0]
    empty = dict(obs)
    empty["points_mask"] = np.zeros_like(obs["points_mask"])
    rows = cls(seed=0).plan(empty)
    assert rows.shape == (0, ROW_SIZE)


def test_oracle_needs_env(scene_obs):
    with pytest.raises(RuntimeError):
        OraclePolicy().plan(scene_obs[0][2])


def test_oracle_grasps_toothpaste_box(env):
    pol = policies.load("oracle", seed=0)
    successes, reasons = 0, []
    for seed in range(5):
        obs, _ = env.reset(seed=100 + seed, options={"object_id": 58})
        pol.reset(env.unwrapped, seed=seed)
        rows = pol.plan(obs)
        assert len(rows) > 0
        assert np.all(rows[:, 16] == 58)
        _, reward, terminated, _, info = env.step(rows[0])
        successes += int(info["success"])
        reasons.append(info["outcome"])
    assert successes >= 4, reasons


def test_gripper_model_matches_mjcf():
    model = robot.robot_only_model()
    housing = model.geom("rg2_housing_collision").size
    finger = model.geom("rg2_left_finger_collision").size
    pad = model.geom("rg2_left_pad").size
    assert np.isclose(2 * housing[0], RG2.housing_length) and np.isclose(2 * housing[1], RG2.housing_width)
    assert np.isclose(2 * housing[2], RG2.housing_height)
    assert np.isclose(2 * finger[0], RG2.finger_length) and np.isclose(2 * finger[2], RG2.finger_height)
    assert np.isclose(2 * pad[1] + 2 * finger[1], RG2.finger_thickness)
    assert np.isclose(2 * pad[1], RG2.pad_thickness) and np.isclose(2 * pad[0], RG2.pad_length)


def test_gripper_model_matches_executor():
    from fgc_sim.control.executor import ExecutorConfig

    cfg = ExecutorConfig()
    assert RG2.open_margin == cfg.open_margin and RG2.standoff == cfg.standoff
    assert np.isclose(RG2.pad_centre_behind_tip, robot.FINGERTIP_OFFSET - robot.TCP_OFFSET)


def test_gripper_checks():
    rot = frames(np.array([[0.0, 0.0, -1.0]]), np.array([[0.0, 1.0, 0.0]]))
    centre = np.array([[0.3, 0.0, 0.05]])
    width, depth = np.array([0.04]), np.array([0.02])
    # Fingertips 2 cm below the centre, fingers 2 cm tall along world x: lowest point z = 0.03.
    assert np.isclose(lowest_z(rot, centre, width, depth)[0], 0.03)
    between = np.array([[0.3, 0.0, 0.04]])  # between the fingers: grasped, not a collision
    on_finger = np.array([[0.3, 0.0305, 0.04]])  # opening 0.06: finger face at y = 0.03
    in_path = np.array([[0.3, 0.035, 0.12]])  # behind the finger, crossed on the approach
    assert not points_in_gripper(between, rot, centre, width, depth)[0]
    assert points_in_gripper(on_finger, rot, centre, width, depth)[0]
    assert points_in_gripper(in_path, rot, centre, width, depth, swept=True)[0]
    assert not points_in_gripper(in_path, rot, centre, width, depth, swept=False)[0]


def test_clear_of_table_gives_up_depth_to_keep_the_gripper_above_the_table():
    from fgc_sim.grasp.grasp_row import make_rows
    from fgc_sim.policies.gripper_check import clear_of_table

    down = frames(np.array([[0.0, 0.0, -1.0]]), np.array([[0.0, 1.0, 0.0]]))[0]
    side = frames(np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))[0]
    # Top-down at z 0.05 depth 0.02 (lowest point 0.03: clear); at z 0.04 depth 0.04 (lowest 0.0:
    # rises to 0.035); at z 0.012 depth 0.02 (would need depth 0.007 < 0.01: dropped); sideways low (dropped).
    rots = np.stack([down, down, down, side])
    centres = np.array([[0.3, 0, 0.05], [0.3, 0, 0.04], [0.3, 0, 0.012], [0.3, 0, 0.005]])
    rows = make_rows(rots, centres, np.full(4, 0.04), np.array([0.02, 0.04, 0.02, 0.02]), np.arange(4.0, 0, -1))
    kept = clear_of_table(rows, 0.005, min_depth=0.01)
    assert kept[:, 0].tolist() == [4.0, 3.0]
    np.testing.assert_allclose(kept[:, 3], [0.02, 0.035])
    low = lowest_z(kept[:, 4:13].reshape(-1, 3, 3), kept[:, 13:16], kept[:, 1], kept[:, 3])
    np.testing.assert_allclose(low, [0.03, 0.005], atol=1e-12)
    np.testing.assert_array_equal(np.delete(kept, 3, axis=1), np.delete(rows[:2], 3, axis=1))
    assert rows[1, 3] == 0.04  # input untouched
    with pytest.raises(ValueError, match="table_clearance"):
        policies.load("fgc-wide-hpm", table_clearance=-0.01)
    assert policies.load("fgc-wide-hpm", collision_sweep=0.1).decode_config.approach_dist == 0.1
    with pytest.raises(ValueError, match="collision_sweep"):
        policies.load("fgc-wide-hpm", collision_sweep="far")
    assert policies.load("fgc-wide-hpm", collision_outer_margin=0.02).decode_config.outer_margin == 0.02
    assert policies.load("fgc-wide-hpm").decode_config.outer_margin == 0.0
    with pytest.raises(ValueError, match="collision_outer_margin"):
        policies.load("fgc-wide-hpm", collision_outer_margin=-0.01)


def test_load_passes_a_name_keyword_to_the_policy():
    """``--policy-arg name=...`` reaches the constructor instead of clashing with load()'s own name."""
    from fgc_sim.policies.network import policies_dir

    checkpoint = str(policies_dir() / "fgc-hpm" / "model.pt")
    policy = policies.load("fgc_sim.policies.network:NetworkPolicy", checkpoint=checkpoint, name="my-checkpoint")
    assert policy.name == "my-checkpoint"
    # The shipped checkpoints' factories take it too, and the other keywords with it.
    relabelled = policies.load("fgc-hpm", name="fgc-hpm +recentre", recentre=True)
    assert relabelled.name == "fgc-hpm +recentre" and relabelled.decode_config.recentre
    assert policies.load("fgc-hpm").name == "fgc-hpm" and not policies.load("fgc-hpm").decode_config.recentre


def test_network_policy_decode_options_reach_its_decode_config():
    """The shipped decode is 8 cells per seed on a 3 mm collision voxel; ``--policy-arg
    cells_per_seed=null --policy-arg collision_voxel=0.01`` gives GraspNet's; bad values are named."""
    default = policies.load("fgc-hpm").decode_config
    assert default.cells_per_seed == 8 and default.voxel_size == 0.003
    graspnet = policies.load("fgc-hpm", cells_per_seed=None, collision_voxel=0.01).decode_config
    assert graspnet.cells_per_seed is None and graspnet.voxel_size == 0.01
    assert graspnet.voxel_size == type(graspnet)().voxel_size  # DecodeConfig keeps GraspNet's decode
    with pytest.raises(ValueError, match="cells_per_seed"):
        policies.load("fgc-hpm", cells_per_seed=0)
    with pytest.raises(ValueError, match="collision_voxel"):
        policies.load("fgc-hpm", collision_voxel=0.0)
    with pytest.raises(ValueError, match="collision_voxel"):
        policies.load("fgc-hpm", collision_voxel=None)


@pytest.mark.parametrize("name", SHIPPED)  # every shipped name, each checked against its own folder
def test_shipped_checkpoints_are_what_their_names_say(name):
    """Each shipped checkpoint loads by name, is the model and label set its name says (all
    with the seed SA1 skip, as their cards and docs/networks.md say; the normal input exactly in
    the ``-normals-`` pair), and stays small."""
    import json

    from fgc_sim.policies.network import SHIPPED, policies_dir

    assert name in SHIPPED and name in policies.available()
    folder = policies_dir() / name
    assert (folder / "model.pt").stat().st_size < 8_000_000 and (folder / "README.md").is_file()
    cfg = policies.load(name).model.cfg
    family, labels = name.split("-")[0], name.split("-")[-1]
    assert cfg.model == {"fgc": "fgc", "graspnet": "baseline"}[family] and cfg.preset == "cpu"
    assert cfg.depth_classification == (family == "fgc" and "nodepth" not in name)
    assert cfg.seed_sa1_skip
    assert cfg.input_normals == ("-normals-" in name)
    train_config = json.loads((folder / "summary.json").read_text())["train_config"]
    seed = int(name.split("seed")[1][0]) if "-seed" in name else 0
    assert train_config["labels"] == labels and train_config["seed"] == seed


def test_steep_variants_are_the_wide_checkpoints_with_the_reach_prior():
    """``fgc-wide-*-steep`` load the ``fgc-wide-*`` weights, rank steep grasps first and say so in their name."""
    from fgc_sim.policies.network import STEEP_PRIOR

    for labels in ("hpm", "fcm"):
        plain, steep = policies.load(f"fgc-wide-{labels}"), policies.load(f"fgc-wide-{labels}-steep")
        assert steep.name == f"fgc-wide-{labels}-steep" and plain.prefer_downward is None
        assert steep.prefer_downward == STEEP_PRIOR and steep.checkpoint == plain.checkpoint
        assert policies.load(f"fgc-wide-{labels}-steep", prefer_downward=0.5).prefer_downward == 0.5
    with pytest.raises(ValueError, match="prefer_downward"):
        policies.load("fgc-wide-hpm-steep", prefer_downward="steep")  # not a number: a clear error, not a TypeError


def test_steep_deep_variants_add_the_fingertip_depth_to_the_reach_prior():
    """``fgc-wide-*-steep-deep``: the ``-steep`` decode with kept grasps pushed down to ``DEEPEN_TO``."""
    from fgc_sim.policies.network import DEEPEN_TO, STEEP_PRIOR

    for labels in ("hpm", "fcm"):
        steep, deep = policies.load(f"fgc-wide-{labels}-steep"), policies.load(f"fgc-wide-{labels}-steep-deep")
        assert deep.name == f"fgc-wide-{labels}-steep-deep" and deep.checkpoint == steep.checkpoint
        assert deep.prefer_downward == STEEP_PRIOR and deep.decode_config.deepen == DEEPEN_TO == 0.04
        assert steep.decode_config.deepen is None
    with pytest.raises(ValueError, match="deepen"):
        policies.load("fgc-wide-hpm-steep-deep", deepen="deep")
    with pytest.raises(ValueError, match="deepen"):
        policies.load("fgc-wide-hpm", deepen=0.5)  # half a metre past the surface: not a fingertip depth


def test_steep_deep_clear_variants_keep_the_planned_gripper_out_of_the_table():
    """``fgc-wide-*-steep-deep-clear``: the ``-steep-deep`` decode plus ``table_clearance=TABLE_CLEARANCE``."""
    from fgc_sim.policies.network import TABLE_CLEARANCE

    for labels in ("hpm", "fcm"):
        deep, clear = (
            policies.load(f"fgc-wide-{labels}-steep-deep"),
            policies.load(f"fgc-wide-{labels}-steep-deep-clear"),
        )
        assert clear.name == f"fgc-wide-{labels}-steep-deep-clear" and clear.checkpoint == deep.checkpoint
        assert clear.decode_config == deep.decode_config and clear.prefer_downward == deep.prefer_downward
        assert deep.table_clearance is None and clear.table_clearance == TABLE_CLEARANCE == 0.0


def test_vertical_variants_turn_the_steep_tier_straight_down():
    """``fgc-wide-*-steep-deep-clear-vertical``: the ``-clear`` decode plus ``snap_vertical=SNAP_VERTICAL``."""
    from fgc_sim.policies.network import SNAP_VERTICAL, STEEP_PRIOR

    for labels in ("hpm", "fcm"):
        clear, vertical = (
            policies.load(f"fgc-wide-{labels}-steep-deep-clear"),
            policies.load(f"fgc-wide-{labels}-steep-deep-clear-vertical"),
        )
        assert vertical.name == f"fgc-wide-{labels}-steep-deep-clear-vertical"
        assert vertical.checkpoint == clear.checkpoint and vertical.decode_config == clear.decode_config
        assert vertical.table_clearance == clear.table_clearance and vertical.prefer_downward == clear.prefer_downward
        assert clear.snap_vertical is None and vertical.snap_vertical == SNAP_VERTICAL == STEEP_PRIOR
    with pytest.raises(ValueError, match="snap_vertical"):
        policies.load("fgc-wide-hpm", snap_vertical="down")


def test_reach_variants_rank_what_the_ur3_can_lift_first():
    """``fgc-wide-*-steep-deep-clear-vertical-reach``: the ``-vertical`` decode plus ``reach_prior=True``."""
    for labels in ("hpm", "fcm"):
        vertical, reach = (
            policies.load(f"fgc-wide-{labels}-steep-deep-clear-vertical"),
            policies.load(f"fgc-wide-{labels}-steep-deep-clear-vertical-reach"),
        )
        assert reach.name == f"fgc-wide-{labels}-steep-deep-clear-vertical-reach"
        assert reach.checkpoint == vertical.checkpoint and reach.decode_config == vertical.decode_config
        assert reach.snap_vertical == vertical.snap_vertical and reach.table_clearance == vertical.table_clearance
        assert not vertical.reach_prior and reach.reach_prior
    with pytest.raises(ValueError, match="reach_prior"):
        policies.load("fgc-wide-hpm", reach_prior="yes")


def test_reach_prior_puts_a_reachable_row_first(scene_obs):
    """Object 44 rests 0.42 m from the base: the plain decode's best rows lie beyond the lift's
    reach; with the prior every reachable row leads the plan, nothing dropped."""
    from fgc_sim.policies.reach import UR3_STRAIGHT_DOWN

    obs = scene_obs[1][2]
    plain = policies.load("fgc-wide-hpm-steep-deep-clear-vertical", seed=0).plan(obs)
    ranked = policies.load("fgc-wide-hpm-steep-deep-clear-vertical-reach", seed=0).plan(obs)
    inside = UR3_STRAIGHT_DOWN.reachable(plain)
    assert len(ranked) == len(plain) and 0 < inside.sum() < len(plain) and not inside[0]
    assert UR3_STRAIGHT_DOWN.reachable(ranked)[: inside.sum()].all()
    assert (np.diff(ranked[:, SCORE]) <= 0).all()
