"""R1 reacher policies (section 5.1.2, 5.2): the lineage's PD, the NN classes and their parameter counts,
CMA-ES on the batched arm, the stability rule, the PyBullet ground truth and the dataset schema."""
import numpy as np
import pytest

from reprolib.envs.reacher import N_JOINTS, TORQUE_LIMIT, ReacherParams
from reprolib.policies import reacher_trajectories as rt
from reprolib.policies.nn import forward, n_params
from reprolib.policies.pid import PDPolicy, check_pid_params, sample_pid_params

FREE = ReacherParams(joint_limits=False)


@pytest.mark.parametrize("policy,counts", [("nn", (116, 146, 206, 266)), ("nn5", (140, 170, 230, 290))])
def test_nn_parameter_counts_match_r1_table5(policy, counts):
    assert tuple(rt.policy_n_params(policy, d) for d in (0, 1, 3, 5)) == counts
    assert rt.policy_n_params("pid") == 15


def test_relu_and_outputs():
    rng = np.random.default_rng(0)
    theta = rng.normal(size=n_params(0, n_inputs=3, width=2, n_outputs=2))
    x = rng.normal(size=(4, 3))
    W1, b1 = theta[:6].reshape(2, 3), theta[6:8]
    W2, b2 = theta[8:12].reshape(2, 2), theta[12:14]
    expected = np.maximum(x @ W1.T + b1, 0) @ W2.T + b2
    np.testing.assert_allclose(forward(theta, x, 0, n_inputs=3, width=2, n_outputs=2, activation="relu"), expected)
    with pytest.raises(ValueError, match="unknown activation 'sigmoid'.*tanh, relu"):
        forward(theta, x, 0, n_inputs=3, width=2, n_outputs=2, activation="sigmoid")


def test_pd_policy_is_the_lineage_pd():
    theta = sample_pid_params(np.random.default_rng(1), 3)
    P, D, target = theta[:, :5] * 5, theta[:, 5:10], theta[:, 10:]
    pd = PDPolicy(theta)
    q0, q1 = np.full((3, 5), 0.1), np.full((3, 5), 0.2)
    e0, e1 = target - q0, target - q1
    np.testing.assert_allclose(pd(q0), (P * e0 + D * e0) / TORQUE_LIMIT)       # e_{-1} = 0
    np.testing.assert_allclose(pd(q1), (P * e1 + D * (e1 - e0)) / TORQUE_LIMIT)
    quirk = PDPolicy(theta, "cos_q")
    np.testing.assert_allclose(quirk(q0), (P + D) * (target - np.cos(q0)) / TORQUE_LIMIT)


def test_pid_parameters_are_checked():
    theta = sample_pid_params(np.random.default_rng(2), 1)
    assert theta.min() >= -1 and theta[:, :10].min() >= 0 and theta.max() <= 1
    bad = theta.copy()
    bad[0, 0] = 1.2          # P = 6 > 5
    with pytest.raises(ValueError, match="outside their sampling ranges"):
        check_pid_params(bad)
    with pytest.raises(ValueError, match=r"shape \(n, 15\)"):
        check_pid_params(np.zeros((1, 14)))
    with pytest.raises(ValueError, match="unknown angle_input 'sin_q'"):
        PDPolicy(theta, "sin_q")


def test_bad_policy_class_and_depth():
    with pytest.raises(ValueError, match="unknown policy class 'lqr'; allowed: pid, pid_cos_q, nn, nn5"):
        rt.policy_n_params("lqr")
    with pytest.raises(ValueError, match="depth 2 not allowed for policy 'nn'; allowed: 0, 1, 3, 5"):
        rt.policy_n_params("nn", 2)
    with pytest.raises(ValueError, match=r"starts must be finite with shape \(n, 13\)"):
        rt.split_starts(np.full((1, 13), np.nan))


def test_search_is_seeded_and_lockstep_equals_alone():
    together = rt.search_nn_policies("nn", 0, [4, 9], popsize=6, max_iter=3, horizon=20)
    alone = rt.search_nn_policies("nn", 0, [9], popsize=6, max_iter=3, horizon=20)
    np.testing.assert_array_equal(together[0][1], alone[0][0])
    np.testing.assert_array_equal(together[1][1], alone[1][0])
    assert together[2][1] == alone[2][0]
    # the cost is the negative return of the found policy
    ret = rt.batched_rollout("nn", 0, together[0], together[1], 20).returns
    np.testing.assert_allclose(together[2], -ret, rtol=1e-12)
    q0, qd0, goal = rt.split_starts(together[1])
    assert np.abs(q0).max() <= 0.01 and np.abs(qd0).max() <= 0.01 and np.abs(goal).max() <= 0.5


def test_batched_rollout_matches_pybullet_for_pd_without_limits():
    theta, starts = rt.draw_policies("pid", -1, 3, 5)
    batched = rt.batched_rollout("pid", -1, theta, starts, 60, FREE)
    q, q_dot, obs, actions, rewards = rt.pybullet_rollout("pid", -1, theta, starts, 60, FREE)
    np.testing.assert_allclose(batched.q, q, atol=1e-9)
    np.testing.assert_allclose(batched.observations, obs, atol=1e-9)
    np.testing.assert_allclose(batched.rewards, rewards, atol=1e-9)
    np.testing.assert_allclose(batched.actions, actions, atol=1e-9)


def test_chunks_are_balanced_over_the_workers():
    sizes = lambda n, c, w: [sl.stop - sl.start for sl in rt.balanced_chunks(n, c, w)]
    assert sizes(100, 50, 2) == [50, 50]
    assert sizes(151, 50, 2) == [38, 38, 38, 37]           # not 50, 50, 50, 1: no worker idles on a lone chunk
    assert sizes(76, 50, 2) == [38, 38] and sizes(3, 50, 2) == [2, 1] and sizes(7, 3, 1) == [3, 3, 1]
    assert rt.balanced_chunks(0, 50, 2) == []
    for n, c, w in ((151, 50, 2), (17, 4, 3), (1, 1, 1)):
        sl = rt.balanced_chunks(n, c, w)
        assert sl[0].start == 0 and sl[-1].stop == n and all(a.stop == b.start for a, b in zip(sl, sl[1:]))
        assert max(s.stop - s.start for s in sl) <= c
    with pytest.raises(ValueError, match="n_workers must be an int >= 1, got 0"):
        rt.balanced_chunks(10, 5, 0)
    with pytest.raises(ValueError, match="chunk_size must be an int >= 1, got 0"):
        rt.draw_policies("nn", 0, 2, 0, chunk_size=0)


def test_pybullet_rollouts_in_chunks_equal_one_client(monkeypatch):
    """Spreading the PyBullet re-simulation over processes gives the same arrays: a trajectory does not depend
    on those simulated before it in the same client (chunks run in-process here, each in its own client)."""
    monkeypatch.setenv("REPROLIB_EXECUTOR", "serial")
    theta, starts = rt.draw_policies("pid", -1, 5, 3)
    one = rt.pybullet_rollout("pid", -1, theta, starts, 80)
    chunked = rt.pybullet_rollouts("pid", -1, theta, starts, 80, n_workers=2)
    assert len(one) == len(chunked) == 5
    for a, b in zip(one, chunked):
        np.testing.assert_array_equal(a, b)


def test_settled_rule():
    t = np.arange(101)[None, :, None]
    decaying = np.broadcast_to(np.exp(-0.1 * t), (1, 101, N_JOINTS))
    spinning = np.broadcast_to(1.0 + 0 * t, (1, 101, N_JOINTS))
    assert rt.is_settled(np.concatenate([decaying, spinning])).tolist() == [True, False]
    assert not rt.is_settled(np.where(t == 50, np.nan, decaying))[0]
    roll_spins = np.concatenate([decaying[..., :4], spinning[..., :1]], axis=-1)
    assert rt.is_settled(roll_spins)[0] and not rt.is_settled(roll_spins, range(5))[0]
    with pytest.raises(ValueError, match="subset of 0..4"):
        rt.is_settled(decaying, [5])


def test_pid_dataset_roundtrip_and_schema(tmp_path):
    ds, record = rt.generate_dataset("pid", -1, 3, seed=7, horizon=30, progress=False)
    assert ds["states"].shape == (3, 31, 21) and ds["actions"].shape == (3, 30, 5) and ds["theta"].shape == (3, 15)
    assert record["n_drawn"] >= 3 and record["n_stable"] >= 3
    again, _ = rt.generate_dataset("pid", -1, 3, seed=7, horizon=30, progress=False)
    for key in rt.ARRAY_KEYS:
        np.testing.assert_array_equal(ds[key], again[key])
    path = rt.save_dataset(tmp_path / "pid.npz", ds)
    loaded = rt.load_dataset(path)
    np.testing.assert_array_equal(loaded["states"], ds["states"])
    assert loaded["policy"] == "pid" and loaded["depth"] == -1
    broken = dict(ds, actions=ds["actions"][:, :, :4])
    with pytest.raises(ValueError, match="actions"):
        rt.save_dataset(tmp_path / "bad.npz", broken)
    assert not (tmp_path / "bad.npz").exists()
    (tmp_path / "corrupt.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="corrupt.npz"):
        rt.load_dataset(tmp_path / "corrupt.npz")


def test_dataset_filled_in_the_last_allowed_round_is_kept():
    """The rounds stop once n trajectories are stable: a quota met in round max_rounds is a dataset, not an
    error (it raised before: r1_60's nn5_d1 test set, 100 stable of 324 draws in its 10th round), and no
    round at all names the shortfall."""
    full, record = rt.generate_dataset("pid", -1, 4, seed=3, horizon=20, progress=False)
    assert record["n_drawn"] == 4 and record["n_stable"] == 4          # seed 3: round 0 fills the quota
    ds, again = rt.generate_dataset("pid", -1, 4, seed=3, horizon=20, max_rounds=1, progress=False)
    np.testing.assert_array_equal(ds["states"], full["states"])
    assert (again["n_drawn"], again["n_stable"]) == (4, 4)
    with pytest.raises(RuntimeError, match="fewer than 4 stable trajectories after 0 rounds"):
        rt.generate_dataset("pid", -1, 4, seed=3, horizon=20, max_rounds=0, progress=False)
