"""reprolib.lane: track geometry, FSM behaviour in PyBullet, determinism, dataset schema and tables."""
import numpy as np
import pytest

from reprolib.lane.behaviour import STATE_NAMES, BehaviourParams, State
from reprolib.lane.simulator import LaneScenario, LaneSimulator, simulate
from reprolib.lane.track import Track
from reprolib.lane.dataset import (delta_ranges, downsample_majority, load_run, minmax_scale, minmax_unscale,
                                   position_ranges, save_run, scenario_from_dataset, split_by_scenario)
from reprolib.lane.behaviour import idm_acceleration, wheel_speeds
from reprolib.lane.simulator import ROBOT_RADIUS, RobotParams

DT = 0.032


def steps(seconds):
    return int(round(seconds / DT))


# -- track --------------------------------------------------------------------------------------------
def test_track_spans_table_2_1_and_round_trips():
    tr = Track()
    xmin, xmax, ymin, ymax = tr.bounds()
    assert xmin == pytest.approx(-2.119, abs=1e-3) and xmax == pytest.approx(2.369, abs=1e-3)
    assert ymin == pytest.approx(-1.1267, abs=3e-3) and ymax == pytest.approx(1.13, abs=6e-3)
    rng = np.random.default_rng(0)
    s = rng.uniform(0, tr.perimeter, 2000)
    d = rng.uniform(-0.3, 0.3, 2000)
    x, y, heading = tr.pose(s, d)
    s2, d2, lane = tr.to_track(x, y)
    ds = (s2 - s + 0.5 * tr.perimeter) % tr.perimeter - 0.5 * tr.perimeter
    np.testing.assert_allclose(ds, 0, atol=1e-9)
    np.testing.assert_allclose(d2, d, atol=1e-9)
    np.testing.assert_array_equal(lane, tr.lane_of(d))
    # heading is the direction of travel along s
    x1, y1, _ = tr.pose(s + 1e-6, d)
    np.testing.assert_allclose(np.angle(np.exp(1j * (np.arctan2(y1 - y, x1 - x) - heading))), 0, atol=1e-5)
    np.testing.assert_allclose(tr.from_lane_arclength(tr.lane_arclength(s, d), d), s, atol=1e-9)
    radii = np.array([1.125, 0.925, 0.725])
    np.testing.assert_allclose(tr.lane_length(tr.lane_offsets), 2 * tr.straight + 2 * np.pi * radii)
    assert list(tr.lane_of([-0.25, -0.05, 0.05, 0.15, 0.4])) == [0, 1, 1, 2, 2]
    with pytest.raises(ValueError, match="lane must be integers in 0..2"):
        tr.lane_offset([0, 3])
    with pytest.raises(ValueError, match="radius"):
        Track(radius=0.2)


def test_idm_and_wheel_speeds():
    # free road: accelerates below v0, brakes above it; a close leader brakes hard
    assert idm_acceleration(0.1, np.inf, np.inf, 0.3, 1.0, 0.1, 0.5, 0.6) > 0.45
    assert idm_acceleration(0.35, np.inf, np.inf, 0.3, 1.0, 0.1, 0.5, 0.6) < 0
    assert idm_acceleration(0.3, 0.0, 0.05, 0.3, 1.0, 0.1, 0.5, 0.6) < -5
    left, right = wheel_speeds([0.4, 0.4], [0.0, 5.0], 0.025, 0.084, 20.0)
    assert left[0] == right[0] == pytest.approx(16.0)
    assert max(abs(left[1]), abs(right[1])) == pytest.approx(20.0)           # scaled down ...
    assert (right[1] - left[1]) / (right[1] + left[1]) == pytest.approx(5.0 * 0.042 / 0.4)  # ... same curvature


# -- simulator ----------------------------------------------------------------------------------------
def lateral_error(sim, run):
    _, d = sim.track.frenet(run["x"], run["y"])
    return np.abs(d - sim.track.lane_offsets[run["target_lane"]])


def test_robots_keep_their_lanes_without_lane_changes():
    sc = LaneScenario.from_seed(4, n_robots=6, lane_changes=False)
    with LaneSimulator(sc) as sim:
        run = sim.run(steps(10.0))
        err = lateral_error(sim, run)
    assert err.max() < 0.03, err.max()
    assert (run["lane"] == sc.lane[None, :]).all() and (run["target_lane"] == sc.lane[None, :]).all()
    assert set(np.unique(run["state"])) <= {State.CRUISE, State.FOLLOW}
    assert run["speed"][-steps(2.0):].mean() > 0.15                  # they do drive
    assert np.abs(run["theta"]).max() <= np.pi


@pytest.mark.parametrize("start, target, state", [(0, 1, State.CHANGE_LEFT), (2, 1, State.CHANGE_RIGHT)])
def test_forced_lane_change_completes_in_target_lane(start, target, state):
    sc = LaneScenario.from_seed(1, n_robots=1, lanes=start, lane_changes=False)
    with LaneSimulator(sc) as sim:
        before = sim.run(steps(1.0))
        sim.force_lane_change(0, target)
        with pytest.raises(ValueError, match="already changing"):
            sim.force_lane_change(0, start)
        after = sim.run(steps(6.0))
        err = lateral_error(sim, after)
    assert (before["lane"] == start).all()
    codes = after["state"][:, 0]
    assert codes[0] == state
    done = np.flatnonzero(codes != state)
    assert len(done) and (codes[done[0]:] <= State.FOLLOW).all()          # back to CRUISE/FOLLOW, stays
    assert done[0] * DT < 5.0                                            # within 5 s
    assert after["lane"][-1, 0] == target and after["target_lane"][-1, 0] == target
    assert err[-steps(1.0):].max() < 0.02


def test_no_overlap_in_a_quiet_scenario():
    sc = LaneScenario.from_seed(7, n_robots=8, lane_changes=True)
    with LaneSimulator(sc) as sim:
        run = sim.run(steps(12.0))
    p = np.stack([run["x"], run["y"]], axis=-1)
    dist = np.linalg.norm(p[:, :, None] - p[:, None], axis=-1)
    dist[:, np.arange(8), np.arange(8)] = np.inf
    assert dist.min() > 2 * ROBOT_RADIUS, dist.min()                   # bounding circles never touch


def test_same_seed_same_trajectories():
    a = simulate(LaneScenario.from_seed(11, n_robots=4), steps(2.0))
    b = simulate(LaneScenario.from_seed(11, n_robots=4), steps(2.0))
    c = simulate(LaneScenario.from_seed(12, n_robots=4), steps(2.0))
    for key in ("x", "y", "theta", "state", "lane", "target_lane", "speed"):
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["x"], c["x"])
    assert a["state_names"] == list(STATE_NAMES)


def test_lane_simulator_leaves_other_pybullet_clients_alone():
    """Bullet's contact breaking threshold is process-wide; the lane simulator must restore it."""
    from reprolib.envs.car import CarSim

    def car():
        with CarSim() as c:
            c.reset()
            return [c.step(0.3) for _ in range(15)]

    first = car()
    simulate(LaneScenario.from_seed(0, n_robots=2), 3)
    assert car() == first


def test_scenario_and_params_validation():
    with pytest.raises(ValueError, match="do not fit in lane"):
        LaneScenario.from_seed(0, n_robots=40, lanes=0, min_spacing=1.0)
    with pytest.raises(ValueError, match="lane must be integers in 0..2"):
        LaneScenario.from_seed(0, n_robots=2, lanes=[0, 5])
    with pytest.raises(ValueError, match="unknown behaviour parameter 'speed'"):
        BehaviourParams.sample(np.random.default_rng(0), [0, 1], ranges={"speed": (0.1, 0.2)})
    with pytest.raises(ValueError, match="control_dt must be a whole multiple"):
        RobotParams(physics_dt=0.005)
    with pytest.raises(ValueError, match="n_steps must be an integer >= 0"):
        with LaneSimulator(LaneScenario.from_seed(0, n_robots=1)) as sim:
            sim.run(-1)


# -- dataset ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_run():
    sc = LaneScenario.from_seed(3, n_robots=3)
    return sc, simulate(sc, 25)


def test_dataset_round_trip(tmp_path, small_run):
    sc, run = small_run
    path = save_run(tmp_path / "r2" / "scenario_003.npz", run, sc)
    ds = load_run(path)
    for key in ("t", "x", "y", "theta", "state", "lane", "target_lane"):
        np.testing.assert_array_equal(ds[key], run[key])
    assert ds["state_names"] == list(STATE_NAMES) and int(ds["seed"]) == 3
    again = scenario_from_dataset(ds)
    np.testing.assert_array_equal(again.s, sc.s)
    np.testing.assert_array_equal(again.params.desired_speed, sc.params.desired_speed)
    # the same run saved twice is byte-identical (no timestamps, wall time not stored)
    save_run(tmp_path / "again.npz", run, sc)
    assert (tmp_path / "again.npz").read_bytes() == path.read_bytes()


def test_dataset_schema_rejects_bad_files(tmp_path, small_run):
    sc, run = small_run
    good = save_run(tmp_path / "good.npz", run, sc)
    raw = good.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="truncated.npz: not a readable .npz"):
        load_run(truncated)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    with pytest.raises(ValueError, match="garbage.npz"):
        load_run(garbage)

    def write(name, **changes):
        with np.load(good) as npz:
            arrays = {k: npz[k] for k in npz.files}
        arrays.update(changes)
        for k, v in list(arrays.items()):
            if v is None:
                del arrays[k]
        path = tmp_path / name
        np.savez(path, **arrays)
        return path

    with pytest.raises(ValueError, match=r"wrong_shape.npz \(T=25 steps, N=3 robots, S=5 states\): "
                                         r"y has shape \(25, 2\), expected \(25, 3\)"):
        load_run(write("wrong_shape.npz", y=run["y"][:, :2]))
    with pytest.raises(ValueError, match=r"wrong_dtype.npz \(.*\): state has dtype float64, expected int8"):
        load_run(write("wrong_dtype.npz", state=run["state"].astype(float)))
    with pytest.raises(ValueError, match=r"missing.npz \(.*\): missing key"):
        load_run(write("missing.npz", theta=None))
    with pytest.raises(ValueError, match="state codes must be in 0..4"):
        load_run(write("codes.npz", state=np.full_like(run["state"], 9)))
    with pytest.raises(ValueError, match=r"bad_run.npz \(.*\): x has shape"):
        save_run(tmp_path / "bad_run.npz", {**run, "x": run["x"][:-1]}, sc)
    assert not (tmp_path / "bad_run.npz").exists()


def test_position_and_delta_ranges_on_a_tiny_dataset():
    run = {"x": np.array([[0.0, 1.0], [0.01, 0.99], [0.03, 0.98]]),
           "y": np.array([[-1.0, 0.5], [-1.0, 0.52], [-0.99, 0.53]]),
           "theta": np.array([[3.1, 0.0], [-3.1, 0.01], [-3.05, 0.0]])}
    pos = position_ranges(run).set_index("variable")
    assert pos.loc["x", "min"] == 0.0 and pos.loc["x", "max"] == 1.0 and pos.loc["x", "range"] == 1.0
    assert pos.loc["y", "range"] == pytest.approx(1.53)
    assert pos.loc["theta", "min"] == -3.1 and pos.loc["theta", "max"] == 3.1
    dl = delta_ranges(run).set_index("variable")
    assert dl.loc["delta_x", "min"] == pytest.approx(-0.01) and dl.loc["delta_x", "max"] == pytest.approx(0.02)
    assert dl.loc["delta_y", "max"] == pytest.approx(0.02)
    # 3.1 -> -3.1 is a +0.083 rad turn through pi, not -6.2
    assert dl.loc["delta_theta", "max"] == pytest.approx(2 * np.pi - 6.2)
    assert dl.loc["delta_theta", "min"] == pytest.approx(-0.01)
    # several runs: deltas never span two runs
    two = delta_ranges([run, {k: v + 5.0 for k, v in run.items()}]).set_index("variable")
    assert two.loc["delta_x", "max"] == pytest.approx(0.02)


def test_minmax_scale_and_split_by_scenario():
    a = np.array([[0.0, 10.0, 3.0], [2.0, 20.0, 3.0], [1.0, 15.0, 3.0]])
    scaled, lo, hi = minmax_scale(a)
    np.testing.assert_allclose(scaled[:, 0], [0, 1, 0.5])
    np.testing.assert_allclose(scaled[:, 2], 0)                        # constant feature
    np.testing.assert_allclose(minmax_unscale(scaled, lo, hi), a)
    other, _, _ = minmax_scale(a + 1.0, lo, hi)                          # train-set scaler reused
    np.testing.assert_allclose(other[:, 0], [0.5, 1.5, 1.0])
    split = split_by_scenario(range(10), seed=1)
    assert sorted(sum(split.values(), [])) == list(range(10))
    assert [len(split[k]) for k in ("train", "val", "test")] == [7, 2, 1] or \
        [len(split[k]) for k in ("train", "val", "test")] == [7, 1, 2]
    assert split == split_by_scenario(range(10), seed=1)
    assert all(len(v) == 1 for v in split_by_scenario([5, 6, 7]).values())


def test_downsample_majority_balances_and_is_seeded():
    labels = np.array([0] * 50 + [1] * 10 + [2] * 25)
    rng = np.random.default_rng(5)
    labels = labels[rng.permutation(len(labels))]
    idx = downsample_majority(labels, seed=0)
    assert np.array_equal(idx, np.sort(idx)) and len(np.unique(idx)) == len(idx)
    values, counts = np.unique(labels[idx], return_counts=True)
    assert list(values) == [0, 1, 2] and list(counts) == [10, 10, 10]
    assert set(np.flatnonzero(labels == 1)) <= set(idx)                   # minority kept whole
    np.testing.assert_array_equal(idx, downsample_majority(labels, seed=0))
    assert not np.array_equal(idx, downsample_majority(labels, seed=1))
    with pytest.raises(ValueError, match="1-D"):
        downsample_majority(labels.reshape(5, -1), seed=0)
