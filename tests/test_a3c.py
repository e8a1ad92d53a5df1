"""A3C (reprolib.rl.a3c): learning on the toy tracking task, determinism, failure paths, checkpoints."""
import multiprocessing
import os
import time

import numpy as np
import pandas as pd
import pytest
import torch

from reprolib.rl.a3c import (A3CConfig, Actor, Critic, SharedAdam, WorkerError, evaluate, load_checkpoint,
                             train)
from reprolib.rl.a3c import RECORD_COLUMNS, TIMING_COLUMNS, checkpoint_path, timing_summary
from reprolib.rl.toy import ENV_ID, Tracking1DEnv

RANDOM_POLICY_SCALED = 0.27  # uniform random actions on Tracking1D (see reprolib.rl.toy)


def small(**kw) -> A3CConfig:
    base = dict(env_id=ENV_ID, n_workers=1, max_episodes=20, t_max=10, actor_hidden=(16, 16),
                critic_hidden=(16, 16), seed=0)
    base.update(kw)
    return A3CConfig(**base)


def test_defaults_are_table_1():
    cfg = A3CConfig()
    assert (cfg.actor_lr, cfg.critic_lr, cfg.gamma, cfg.entropy_beta) == (1e-3, 1e-3, 0.95, 0.01)
    assert cfg.actor_hidden == (400, 400) and cfg.critic_hidden == (200, 200)
    assert cfg.n_workers == os.cpu_count() and cfg.env_id == "reprolib/MarinerPath-v0"


@pytest.mark.parametrize("kw, match", [
    (dict(start_method="thread"), "allowed: forkserver, spawn, fork"),
    (dict(t_max=0), "t_max must be an integer >= 1"),
    (dict(gamma=1.5), "gamma must be in"),
    (dict(actor_hidden=()), "actor_hidden"),
    (dict(resume=True), "needs a checkpoint_dir"),
])
def test_config_errors_name_the_value(kw, match):
    with pytest.raises(ValueError, match=match):
        small(**kw)


def test_unknown_env_lists_registered():
    with pytest.raises(ValueError, match="reprolib/Tracking1D-v0"):
        train(small(env_id="reprolib/Nope-v0"))


def test_actor_critic_shapes_and_bounds():
    torch.manual_seed(0)
    actor, critic = Actor(4, 1, (400, 400), sigma_eps=1e-3), Critic(4, (200, 200))
    obs = torch.randn(7, 4) * torch.tensor([1.0, 1.0, 1.0, 1e6])   # huge inputs saturate, must stay bounded
    mu, sigma = actor(obs)
    assert mu.shape == (7, 1) and sigma.shape == (7, 1) and critic(obs).shape == (7,)
    assert torch.all(mu.abs() <= 1) and torch.all(sigma >= 1e-3)
    a = actor.act(np.zeros(4), deterministic=False, generator=torch.Generator().manual_seed(0))
    assert a.shape == (1,) and a.dtype == np.float64 and np.all(np.abs(a) <= 1)
    assert [m.out_features for m in actor.trunk if isinstance(m, torch.nn.Linear)] == [400, 400]
    assert [m.out_features for m in critic.trunk if isinstance(m, torch.nn.Linear)] == [200, 200]


def test_shared_adam_state_is_eager_and_shared():
    net = Critic(2, (8,))
    opt = SharedAdam(net.parameters(), lr=1e-3).share_memory()
    states = [opt.state[p] for p in net.parameters()]
    assert all(set(s) == {"step", "exp_avg", "exp_avg_sq"} for s in states)
    assert all(t.is_shared() for s in states for t in s.values())
    net(torch.ones(3, 2)).sum().backward()
    opt.step()
    assert all(float(s["step"]) == 1.0 for s in states)   # stepped in place: still the shared tensors
    assert all(t.is_shared() for s in states for t in s.values())


def test_solves_tracking_with_two_workers():
    t = time.perf_counter()
    result = train(small(n_workers=2, max_episodes=300, t_max=30, actor_hidden=(64, 64), critic_hidden=(64, 64)))
    df = result.episodes
    assert list(df.columns) == list(RECORD_COLUMNS)
    assert len(df) == 300 and df.episode.tolist() == list(range(300)) and set(df.worker) == {0, 1}
    assert (df.steps == 30).all() and result.env_steps == 9000
    np.testing.assert_allclose(df.scaled_reward, df.reward / 30)
    first, last = df.scaled_reward[:50].mean(), df.scaled_reward[-50:].mean()
    assert last > first + 0.15 and last > RANDOM_POLICY_SCALED + 0.4, (first, last)
    assert (df.algorithm_s > 0).all() and (df.env_s > 0).all()
    np.testing.assert_allclose(df.step_s, df.algorithm_s + df.env_s, rtol=1e-9)
    assert df[["action_s", "simulation_s", "sensors_s"]].isna().all().all()   # the toy env keeps no phases
    log = evaluate(result.actor, ENV_ID, n_episodes=3, seed=123)
    assert {"episode", "step", "obs_0", "action_0", "reward", "error"} <= set(log.columns) and len(log) == 90
    assert log.groupby("episode").reward.sum().mean() / 30 > 0.8
    summary = timing_summary(df, by="worker")
    assert list(summary.worker) == [0, 1] and (summary.step_s_mean > 0).all()
    print(f"\ntracking: first50 {first:.3f} last50 {last:.3f}, {result.steps_per_s:.0f} steps/s, "
          f"{time.perf_counter() - t:.1f} s")


def test_single_worker_is_deterministic(tmp_path):
    """One worker, same seed: the same records (but for the wall clock), weights and checkpoint bytes."""
    runs, saved = [], []
    for kw in (dict(seed=3), dict(seed=3), dict(seed=4), dict(seed=3, start_method="spawn")):
        runs.append(train(small(checkpoint_dir=str(tmp_path), checkpoint_every=7, **kw)))
        saved.append(checkpoint_path(tmp_path).read_bytes())
    a, b, c, d = (r.episodes.drop(columns=list(TIMING_COLUMNS)) for r in runs)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(a, d)   # the start method does not change a run
    assert not np.array_equal(a.reward, c.reward)
    for net in ("actor", "critic"):
        for pa, pb in zip(getattr(runs[0], net).parameters(), getattr(runs[1], net).parameters()):
            assert torch.equal(pa, pb)
    assert saved[0] == saved[1] and saved[0] != saved[2]   # no wall-clock values in the checkpoint


def test_locked_unfused_updates_run():
    result = train(small(n_workers=2, max_episodes=6, fused_adam=False, lock_updates=True))
    assert len(result.episodes) == 6 and (result.episodes.cpu_s > 0).all()


def test_evaluate_is_seeded():
    actor = Actor(1, 1, (8,))
    a = evaluate(actor, ENV_ID, n_episodes=2, seed=5, deterministic=False)
    b = evaluate(actor, ENV_ID, n_episodes=2, seed=5, deterministic=False)
    assert a.equals(b) and len(a) == 60


@pytest.mark.parametrize("fault, match", [
    ("raise", r"A3C worker [01] failed: RuntimeError: Tracking1DEnv: injected fault at step 45"),
    ("nan", r"A3C worker [01] failed: FloatingPointError: non-finite loss"),
    ("exit", r"A3C worker [01] failed: process \d+ died without reporting \(exit code 3\)"),
])
def test_worker_failure_stops_training(fault, match):
    t = time.perf_counter()
    with pytest.raises(WorkerError, match=match) as info:
        train(small(n_workers=2, max_episodes=10_000, env_kwargs={"fault": fault, "fault_step": 45}))
    assert info.value.worker in (0, 1)
    assert time.perf_counter() - t < 30
    assert not multiprocessing.active_children()   # the other worker was stopped too


def test_checkpoint_and_resume(tmp_path):
    first = train(small(max_episodes=20, checkpoint_dir=str(tmp_path), checkpoint_every=5))
    ckpt = load_checkpoint(checkpoint_path(tmp_path))
    assert ckpt["episodes_done"] == 20 and len(ckpt["records"]) == 20
    assert {"actor", "critic", "actor_opt", "critic_opt"} <= set(ckpt)
    for name, p in first.actor.state_dict().items():
        assert torch.equal(ckpt["actor"][name], p)
    assert not list(tmp_path.glob(".*.tmp"))

    resumed = train(small(max_episodes=30, checkpoint_dir=str(tmp_path), checkpoint_every=5, resume=True))
    df = resumed.episodes
    assert resumed.resumed_from == 20 and len(df) == 30 and df.episode.tolist() == list(range(30))
    np.testing.assert_array_equal(df.reward[:20], first.episodes.reward)
    # the checkpoint keeps no wall clock: restored records have none, the resumed run's own have theirs
    assert df[list(TIMING_COLUMNS)][:20].isna().all().all() and (df.step_s[20:] > 0).all()
    assert resumed.env_steps == 10 * 30
    assert load_checkpoint(checkpoint_path(tmp_path))["episodes_done"] == 30
    # the resumed run started from the checkpointed weights and optimiser (Adam step count carried on)
    steps = float(next(iter(ckpt["actor_opt"]["state"].values()))["step"])
    assert steps == 20 * 3   # 30-step episodes in 10-step segments
    final = load_checkpoint(checkpoint_path(tmp_path))
    assert float(next(iter(final["actor_opt"]["state"].values()))["step"]) == 30 * 3


def test_init_weights_starts_fresh_count(tmp_path):
    train(small(max_episodes=5, checkpoint_dir=str(tmp_path)))
    result = train(small(max_episodes=5, init_weights=str(checkpoint_path(tmp_path)), actor_lr=1e-12,
                         critic_lr=1e-12))
    ckpt = load_checkpoint(checkpoint_path(tmp_path))
    assert result.resumed_from == 0 and len(result.episodes) == 5
    for name, p in result.actor.state_dict().items():
        torch.testing.assert_close(ckpt["actor"][name], p, atol=1e-6, rtol=0)


@pytest.mark.filterwarnings("ignore:.*infinity")
def test_toy_env_contract():
    from gymnasium.utils.env_checker import check_env
    env = Tracking1DEnv()
    check_env(env, skip_render_check=True)
    with pytest.raises(ValueError, match="allowed: None, 'raise', 'nan', 'exit'"):
        Tracking1DEnv(fault="boom")


def test_path_following_records_split_the_env_step():
    """A path-following env's phase times land in the records and sum to at most env_s."""
    result = train(A3CConfig(env_id="reprolib/MarinerPath-v0", n_workers=1, max_episodes=2, t_max=50,
                             actor_hidden=(16,), critic_hidden=(16,), seed=0))
    df = result.episodes
    phases = df[["action_s", "simulation_s", "sensors_s"]]
    assert (phases > 0).all().all()
    assert (phases.sum(axis=1) <= df.env_s).all()
    summary = timing_summary(df)
    assert {"simulation_s_mean", "sensors_s_mean", "action_s_mean"} <= set(summary.columns)


def test_records_log_the_actor_state_per_update():
    """The per-update diagnostics are finite, in range, and the update shift scales with the actor's lr."""
    from reprolib.rl.a3c import DIAGNOSTIC_COLUMNS

    runs = {lr: train(small(max_episodes=3, actor_lr=lr, t_max=200)).episodes for lr in (1e-3, 1e-4)}
    for df in runs.values():
        assert df[list(DIAGNOSTIC_COLUMNS)].notna().all().all()
        assert (df.share_saturated.between(0, 1)).all() and (df.mean_sigma > 0).all() and (df.update_shift > 0).all()
    # same seed, same first episode: the first update's shift of the pre-tanh mean is about lr-proportional (Adam)
    ratio = runs[1e-3].update_shift.iloc[0] / runs[1e-4].update_shift.iloc[0]
    assert 3 < ratio < 30
    np.testing.assert_allclose(runs[1e-3].mean_abs_pre_tanh.iloc[0], runs[1e-4].mean_abs_pre_tanh.iloc[0])


def test_actor_pre_tanh_is_the_mean_before_tanh():
    actor = Actor(3, 2, (8,))
    obs = torch.randn(5, 3)
    z, sigma = actor.pre_tanh(obs)
    mu, sigma2 = actor(obs)
    assert torch.allclose(torch.tanh(z), mu) and torch.equal(sigma, sigma2)
