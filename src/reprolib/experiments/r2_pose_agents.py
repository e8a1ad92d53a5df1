"""R2 chapters 4 and 5: RL agents (PPO, A2C) and imitation learners (behaviour cloning from three experts,
DAgger) as pose generators, their evaluation, closed loop and Table 5.3 (notebooks ``r2/30_rl_agents`` and
``r2/40_imitation``).

Both notebooks read the recorded runs and the scenario-level split of ``r2/10_lane_dataset``
(``data/r2/lane_runs/``, ``data/r2/lane_preprocessing.npz``); ``r2/40`` also reads ``r2/30``'s PPO policy
(``data/r2/pose_agents/``) for its "rl" and "hybrid" experts and Table 5.3's RL row. PyBullet stands in for
Webots (R2's "WeBots expert" is our recorded simulator runs).

Environment and action scaling
------------------------------
Every agent trains on the **training** scenarios with :class:`~reprolib.lane.pose_env.LanePoseVecEnv`
(``n_history`` poses in, ``episode_length`` steps, :class:`~reprolib.lane.pose_reward.RewardParams`
defaults) behind :class:`~reprolib.lane.imitation.ScaledActionVecEnv`: all agents act in policy units
``[-1, 1]^3`` that are multiplied by the action bounds ``(0.015, 0.03, 0.5)`` (SB3's Gaussian starts with
std 1, which on the raw box would put almost every action on a corner; see :mod:`reprolib.lane.imitation`).
The map is the same for PPO, A2C, BC and DAgger, and the env's semantics are untouched.

RL agents (R2 section 4.2; :func:`train_agent`)
-----------------------------------------------
SB3 ``PPO`` and ``A2C`` with ``"MlpPolicy"`` and SB3's default hyper-parameters (PPO: n_steps 2048 per env,
batch 64, 10 epochs, lr 3e-4, gamma 0.99, GAE 0.95, clip 0.2; A2C: n_steps 5, RMSprop lr 7e-4), on
``n_envs`` envs at once (ours: SB3 has no default for it), ``ppo_timesteps`` / ``a2c_timesteps`` env steps
(R2: "1 million epochs", read as 1e6 timesteps), seeds ``seed + k``, one torch thread on the CPU.
``log_std_init`` (default 0, SB3's) is the one policy knob exposed: with std 1 in policy units an
exploring agent moves up to 5 times the largest recorded step per step and leaves the lane within a few
steps (training episodes of ~3-4 steps at the start), and the heading bound (+-0.5 normalised, +-pi rad per
step, 60 times the largest recorded change) makes exploring headings nearly random.

Checkpoints and resuming. Every ``checkpoint_every`` env steps SB3's ``CheckpointCallback`` writes
``<output_root>/data/.partial/r2_pose_agents/<algo>_seed<k>/model_<steps>_steps.zip`` (weights,
optimiser state, step count) and, just before it, ``curve_<steps>_steps.csv`` (the learning curve so far)
and ``progress_<steps>_steps.json`` (wall seconds so far). With ``resume=True`` a run starts from the
latest complete checkpoint (model + curve + progress) of each (algo, seed) and learns only the remaining
steps (``reset_num_timesteps=False``); a checkpoint that already has the requested steps is loaded without
training. The directory keeps a ``config.json`` (algo, seed, n_envs, n_history, episode_length, training
scenarios): checkpoints of another configuration are deleted, never resumed. With ``resume=False`` (the
default) existing checkpoints of that (algo, seed) are deleted first, so a rerun after a code change always
retrains. A resumed run is *statistically* the same run, not bit-identical: SB3 saves no env or RNG state,
so the env is reset and reseeded (``seed + steps``) at the resume point, and the partial rollout since the
last checkpoint is lost. The checkpoint folder lives in ``data/.partial/`` (git-ignored, outside the DVC
outputs, as the resumable caches of r1's dataset stages), apart from the stage's model folder
``data/r2/pose_agents``, so that DVC never deletes it before a rerun.

Evaluation protocol (:func:`eval_starts`, :func:`evaluate`, :func:`summarise`)
-----------------------------------------------------------------------------
Deterministic actions (the Gaussian's mean, :func:`~reprolib.lane.imitation.policy_actions`) on
``eval_episodes`` start points (scenario, robot, start step) of the **test** scenarios, drawn once from
``eval_seed`` (``LanePoseEnv.reset`` from ``SeedSequence([eval_seed, 7])`` and on), the same set for every
model and both notebooks. Score of an episode: the sum of its step rewards (R2's "x / 288"; at most
``episode_length``); an episode is *full length* when it is truncated at ``episode_length`` steps rather than
terminated by leaving the recorded robot's lane. Per model: mean with a 95 % stratified-bootstrap CI, IQM
with its CI and the share of full-length episodes with its CI (:mod:`reprolib.common.run_aggregates`:
scores are an ``(episodes, seeds)`` matrix, episodes resampled within each seed, ``n_boot`` replicates,
bootstrap seed ``seed``). The row "expert replay" is the recorded trajectory replayed on the same start
points (the env's corrective expert; :func:`~reprolib.lane.pose_reward.expert_replay_score` analytically).

Closed loop (R2 Figures 4.9, 5.1, 5.2; :func:`policy_closed_loop`)
------------------------------------------------------------------
A trained policy drives **all** robots of a test scenario at once: from the recorded last ``n_history``
poses at ``closed_loop_starts`` start steps of every test scenario (the surrogates' rule,
:func:`~reprolib.experiments.r2_lane_surrogates.scene_reference`), its deterministic action (network called
directly on the batch of ``scenes x robots`` observations) moves each robot, for ``closed_loop_steps`` steps,
without any termination (a robot that leaves its lane keeps driving). Poses come out as ``(B, T + 1, N, 3)``,
so the part-1 surrogate metrics apply unchanged
(:func:`~reprolib.experiments.r2_lane_surrogates.closed_metrics`: ADE, FDE, lane accuracy, heading error and
:func:`reprolib.lane.metrics.closed_loop_metrics`), with the same verdict rule
(:func:`~reprolib.experiments.r2_lane_surrogates.closed_loop_verdict`). Simulation time (Table 6.1): one
``timing_steps``-step closed loop of one scenario's robots, wall seconds on this machine.

Imitation (R2 chapter 5; :mod:`reprolib.lane.imitation`)
--------------------------------------------------------
BC from the "simulator" expert (recorded pairs of the training scenarios, every ``simulator_stride``-th
step), the "rl" expert (``rl_expert_episodes`` deterministic rollouts of r2/30's PPO policy of seed
``seed`` on the training scenarios) and the "hybrid" expert (both); DAgger with ``dagger_rounds`` rounds of
``dagger_episodes_per_round`` episodes, beta linear from ``dagger_beta_start`` to ``dagger_beta_end``,
``dagger_epochs`` epochs over the aggregate after each round; every BC/DAgger model with ``n_seeds`` seeds
(``seed + k``: init and minibatches). Training time of a BC model: making its demonstrations (the rl
expert's rollouts included) plus fitting; ``training_time_incl_expert_min`` adds the PPO's training (R2's
"326 minutes" for the hybrid).

Table 5.3 (:func:`r2_table5_3_imitation_comparison`)
---------------------------------------------------
Rows keyed as the thesis (``RL agent`` = our PPO, ``BC WeBots expert`` = BC from our simulator runs, ...),
``mean_reward`` out of ``max_reward = episode_length`` (288 at paper scale) on the test start points,
``training_time_min`` (mean over seeds, this machine), and beside them the CI, IQM, full-length share,
training time including the expert, and ``paper_table6_1_training_time_min``: the thesis's two tables
disagree on the BC hybrid and DAgger minutes (Table 5.3: 126 and 136; Table 6.1: 136 and 126), so Table
6.1's values sit beside the paper's Table 5.3 column of :func:`beside_paper`.

Wall-clock numbers (training seconds, simulation time) sit in the ``_timing`` tables, ``run.timings`` and
Table 5.3's time columns only; every other table is the same for the same seed (one torch thread).
"""
from __future__ import annotations

import json
import math
import re
import shutil
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated

import numpy as np
import pandas as pd
import torch
from pydantic import Field, NonNegativeInt, PositiveInt, field_validator
from stable_baselines3 import A2C, PPO
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.vec_env import VecMonitor

from ..common.run_aggregates import iqm, stratified_bootstrap_ci
from ..common.torch_training import seeded_torch
from ..lane import imitation as il
from ..lane.pose_env import (
    EPISODE_LENGTH,
    N_HISTORY,
    LanePoseEnv,
    PoseScenarios,
    advance_poses,
    normalise_poses,
)
from ..lane.pose_reward import WINDOW, RewardParams, expert_replay_score
from ..lane.track import Track
from ..pipeline.artifacts import atomic_path, write_json
from ..pipeline.params import notebook_params
from .r2_lane_dataset import beside_paper, draw_track
from .r2_lane_surrogates import (
    CLOSED_LOOP_MAX_ADE_M,
    SEPARATING,
    STEP_S,
    closed_loop_verdict,
    closed_metrics,
    load_dataset,
    scene_reference,
)

AGENTS_DIR = "data/r2/pose_agents"                   # r2/30: <algo>_seed<k>.zip (SB3 models) + training.json
CHECKPOINT_DIR = "data/.partial/r2_pose_agents"      # r2/30: resumable SB3 checkpoints (module docstring)
IMITATION_DIR = "data/r2/imitation"                  # r2/40: <model>_seed<k>.zip (SB3 ActorCriticPolicy.save)
RL_STAGE = "r2_30_rl_agents (notebooks/r2/30_rl_agents.ipynb)"
ALGOS = {"ppo": PPO, "a2c": A2C}
EXPERT_ROW = "expert replay"
TABLE_5_3 = "r2_table5_3_imitation_comparison"
#: our model names -> Table 5.3's row keys (``data/paper_values/r2_table5_3_imitation_comparison.csv``)
TABLE_5_3_KEYS = {"ppo": "RL agent", "bc_simulator": "BC WeBots expert", "bc_rl": "BC RL expert",
                  "bc_hybrid": "BC hybrid expert", "dagger": "IL (DAgger)"}
#: Table 6.1's training minutes of the same models (they disagree with Table 5.3 on BC hybrid and DAgger)
PAPER_TABLE_6_1_MINUTES = {"RL agent": 200.0, "BC WeBots expert": 75.0, "BC RL expert": 76.0,
                           "BC hybrid expert": 136.0, "IL (DAgger)": 126.0}
BC_MODELS = tuple(f"bc_{e}" for e in il.EXPERTS)
LABELS = {"ppo": "PPO", "a2c": "A2C", "bc_simulator": "BC (simulator expert)", "bc_rl": "BC (RL expert)",
          "bc_hybrid": "BC (hybrid expert)", "dagger": "DAgger", EXPERT_ROW: "expert replay"}
COLORS = {"ppo": "tab:red", "a2c": "tab:blue", "bc_simulator": "tab:cyan", "bc_rl": "tab:orange",
          "bc_hybrid": "tab:purple", "dagger": "tab:brown"}
HEADLINE_RL = ("mean_reward_rl_agent", "mean_reward_a2c", "full_length_share_ppo", "ppo_closed_lane_acc")
HEADLINE_IL = ("mean_reward_rl_agent", "mean_reward_bc_webots", "mean_reward_bc_rl", "mean_reward_bc_hybrid",
               "mean_reward_dagger", "bc_hybrid_and_rl_beat_bc_webots")
_MODEL_FILE = re.compile(r"model_(\d+)_steps\.zip")


@notebook_params
class RLAgentsParams:
    seed: NonNegativeInt = 0                # agent k of each algorithm uses seed + k
    n_seeds: PositiveInt = 1                # agents per algorithm (paper profile: 3)
    ppo_timesteps: PositiveInt = 8192       # env steps of PPO (R2: 1e6)
    a2c_timesteps: PositiveInt = 8192       # env steps of A2C
    n_envs: PositiveInt = 4                 # envs stepped at once during training
    log_std_init: float = 0.0               # initial log std of the Gaussian, policy units (SB3's default 0: std 1)
    n_history: PositiveInt = N_HISTORY      # poses in the observation
    episode_length: PositiveInt = 150       # steps per episode (R2: 288); quick runs have 200-step scenarios
    checkpoint_every: PositiveInt = 4096    # env steps between SB3 checkpoints
    resume: bool = False                    # continue from the latest checkpoints (module docstring)
    eval_episodes: PositiveInt = 20         # start points on the test scenarios (paper profile: 100)
    eval_seed: NonNegativeInt = 0           # draws the start points (the same in r2/30 and r2/40)
    closed_loop_steps: PositiveInt = 150    # closed-loop horizon (32 ms steps)
    closed_loop_starts: PositiveInt = 1     # start steps per test scenario
    timing_steps: PositiveInt = 100         # steps of the timed closed loop (5625 = 180 s)
    n_boot: Annotated[int, Field(ge=1)] = 1000   # bootstrap replicates of the CIs
    output_root: str = "scratch"            # where r2/10 wrote its data; "." in the DVC stage


@notebook_params
class ImitationParams:
    seed: NonNegativeInt = 0                # BC / DAgger model k uses seed + k; the rl expert is r2/30's PPO of seed
    n_seeds: PositiveInt = 1                # models per variant (paper profile: 3)
    n_history: PositiveInt = N_HISTORY      # must equal r2/30's
    episode_length: PositiveInt = 150       # must equal r2/30's for Table 5.3's RL row (R2: 288)
    bc_epochs: PositiveInt = 5              # epochs of every BC fit
    bc_batch_size: PositiveInt = 256
    bc_lr: float = 1e-3                     # Adam on the actor mean
    simulator_stride: PositiveInt = 1       # simulator expert: every k-th recorded step
    rl_expert_episodes: PositiveInt = 20    # rl expert: deterministic PPO episodes on the training scenarios
    dagger_rounds: PositiveInt = 3          # R2 gives none; paper profile 10
    dagger_episodes_per_round: PositiveInt = 10
    dagger_beta_start: Annotated[float, Field(ge=0.0, le=1.0)] = 1.0
    dagger_beta_end: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    dagger_epochs: PositiveInt = 2          # epochs over the aggregate after every round
    eval_episodes: PositiveInt = 20
    eval_seed: NonNegativeInt = 0
    closed_loop_steps: PositiveInt = 150
    closed_loop_starts: PositiveInt = 1
    timing_steps: PositiveInt = 100
    n_boot: Annotated[int, Field(ge=1)] = 1000
    output_root: str = "scratch"

    @field_validator("bc_lr")
    @classmethod
    def _positive_lr(cls, v):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"bc_lr must be a finite number > 0, got {v}")
        return v


# -- data -------------------------------------------------------------------------------------------
def load_pose_data(params) -> dict:
    """r2/10's runs (:func:`~reprolib.experiments.r2_lane_surrogates.load_dataset`) plus ``PoseScenarios`` of
    every split (``pose_train``, ``pose_val``, ``pose_test``); ValueError if ``episode_length`` does not fit."""
    data = load_dataset(params.output_root)
    need = params.episode_length + max(params.n_history, WINDOW + 1)
    if data["n_steps"] < need:
        raise ValueError(f"episode_length={params.episode_length} needs runs of at least {need} steps, r2/10's have "
                         f"{data['n_steps']}: allowed episode_length <= {data['n_steps'] - max(params.n_history, WINDOW + 1)}")
    for split in ("train", "val", "test"):
        data[f"pose_{split}"] = PoseScenarios(data[split])
    return data


def seeds_of(params) -> list[int]:
    return [params.seed + k for k in range(params.n_seeds)]


def _stream(seed: int, *stream: int) -> int:
    return int(np.random.SeedSequence([int(seed), *map(int, stream)]).generate_state(1)[0])


# -- RL training with checkpoints ---------------------------------------------------------------------
class CheckpointWithCurve(CheckpointCallback):
    """SB3's ``CheckpointCallback`` (``model_<steps>_steps.zip`` every ``save_freq`` calls) that also keeps
    the finished episodes (VecMonitor's ``info["episode"]``) and writes, before each model file,
    ``curve_<steps>_steps.csv`` (``timesteps, reward, length``) and ``progress_<steps>_steps.json``."""

    def __init__(self, save_freq: int, save_path: Path, rows: list, seconds_before: float):
        super().__init__(save_freq, str(save_path), name_prefix="model")
        self.rows, self.seconds_before, self.t0 = rows, seconds_before, time.perf_counter()

    def seconds(self) -> float:
        return self.seconds_before + time.perf_counter() - self.t0

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            ep = info.get("episode")
            if ep is not None:
                self.rows.append((int(self.num_timesteps), float(ep["r"]), int(ep["l"])))
        if self.n_calls % self.save_freq == 0:
            write_curve(Path(self.save_path), int(self.num_timesteps), self.rows, self.seconds())
        return super()._on_step()


def write_curve(directory: Path, steps: int, rows: list, seconds: float) -> None:
    df = pd.DataFrame(rows, columns=["timesteps", "reward", "length"])
    with atomic_path(directory / f"curve_{steps}_steps.csv") as tmp:
        df.to_csv(tmp, index=False)
    write_json(directory / f"progress_{steps}_steps.json", {"timesteps": steps, "seconds": seconds})


def latest_checkpoint(directory: Path, at_most: int | None = None) -> int | None:
    """The largest step count (``<= at_most`` if given) with a model, curve and progress file in
    ``directory`` (None if none)."""
    if not directory.is_dir():
        return None
    steps = [int(m.group(1)) for p in directory.iterdir() if (m := _MODEL_FILE.fullmatch(p.name))]
    steps = [s for s in steps if at_most is None or s <= at_most]
    steps = [s for s in steps if (directory / f"curve_{s}_steps.csv").exists()
             and (directory / f"progress_{s}_steps.json").exists()]
    return max(steps) if steps else None


def _checkpoint_config(algo: str, params, seed: int, data: dict) -> dict:
    return {"algo": algo, "seed": int(seed), "n_envs": params.n_envs, "n_history": params.n_history,
            "episode_length": params.episode_length, "log_std_init": float(params.log_std_init),
            "train_scenarios": list(data["ids"]["train"]), "format": 1}


def train_agent(algo: str, params: RLAgentsParams, data: dict, seed: int) -> dict:
    """Train (or resume, module docstring) one SB3 agent; returns ``model``, ``curve`` (DataFrame ``timesteps,
    reward, length`` of every finished training episode), ``seconds`` (wall, all sessions), ``timesteps``
    and ``resumed_from`` (checkpoint steps, 0 for a fresh run)."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; allowed: {', '.join(ALGOS)}")
    cls = ALGOS[algo]
    total = params.ppo_timesteps if algo == "ppo" else params.a2c_timesteps
    directory = Path(params.output_root) / CHECKPOINT_DIR / f"{algo}_seed{seed}"
    config = _checkpoint_config(algo, params, seed, data)
    cfg_file = directory / "config.json"
    stale = cfg_file.exists() and json.loads(cfg_file.read_text()) != json.loads(json.dumps(config))
    if directory.exists() and (stale or not params.resume):
        shutil.rmtree(directory)
    directory.mkdir(parents=True, exist_ok=True)
    write_json(cfg_file, config)
    env = VecMonitor(il.scaled_vec_env(data["pose_train"], params.n_envs, params.n_history, params.episode_length))
    start = latest_checkpoint(directory, at_most=total) if params.resume else None
    with seeded_torch(int(seed), 1):
        if start is not None:
            model = cls.load(directory / f"model_{start}_steps.zip", env=env, device="cpu")
            rows = [tuple(r) for r in pd.read_csv(directory / f"curve_{start}_steps.csv").itertuples(index=False)]
            before = float(json.loads((directory / f"progress_{start}_steps.json").read_text())["seconds"])
            env.seed(int(seed) + int(start))
        else:
            model = cls("MlpPolicy", env, seed=int(seed), device="cpu", verbose=0,
                        policy_kwargs={"log_std_init": float(params.log_std_init)})
            rows, before = [], 0.0
        callback = CheckpointWithCurve(max(params.checkpoint_every // params.n_envs, 1), directory, rows, before)
        remaining = total - model.num_timesteps
        seconds = before
        if remaining > 0:
            model.learn(remaining, callback=callback, reset_num_timesteps=start is None, progress_bar=False)
            seconds = callback.seconds()
            write_curve(directory, int(model.num_timesteps), rows, seconds)
            model.save(directory / f"model_{int(model.num_timesteps)}_steps.zip")
    curve = pd.DataFrame(rows, columns=["timesteps", "reward", "length"])
    return {"model": model, "curve": curve, "seconds": seconds, "timesteps": int(model.num_timesteps),
            "resumed_from": int(start or 0)}


def train_agents(params: RLAgentsParams, data: dict) -> dict:
    """:func:`train_agent` for every algorithm of :data:`ALGOS` and seed: ``{(algo, seed): result}``."""
    return {(algo, s): train_agent(algo, params, data, s) for algo in ALGOS for s in seeds_of(params)}


def save_agents(agents: Mapping[tuple, dict], root: Path | str, run=None) -> Path:
    """``<root>/data/r2/pose_agents/<algo>_seed<k>.zip`` (SB3 ``model.save``, atomic) and ``training.json``
    (per agent: timesteps, wall seconds, resumed_from: the model card r2/40 reads for Table 5.3)."""
    folder = Path(root) / AGENTS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    card = []
    for (algo, seed), res in agents.items():
        path = folder / f"{algo}_seed{seed}.zip"
        with atomic_path(path) as tmp:
            res["model"].save(tmp)
        if run is not None:
            run.stamp(path, algo=algo, seed=seed, timesteps=res["timesteps"])
        card.append({"algo": algo, "seed": int(seed), "timesteps": res["timesteps"], "train_s": res["seconds"],
                     "resumed_from": res["resumed_from"], "n_history": int(res["model"].observation_space.shape[0])})
    out = write_json(folder / "training.json", {"agents": card})
    if run is not None:
        run.stamp(out)
    return out


def load_agent_policy(root: Path | str, algo: str, seed: int):
    """The ``ActorCriticPolicy`` of r2/30's ``<algo>_seed<seed>.zip`` (FileNotFoundError naming the stage)."""
    path = Path(root) / AGENTS_DIR / f"{algo}_seed{seed}.zip"
    if not path.exists():
        have = sorted(p.name for p in path.parent.glob("*.zip")) if path.parent.exists() else []
        raise FileNotFoundError(f"{path} is missing (have: {have or 'nothing'}): run the {RL_STAGE} stage with "
                                f"output_root={str(root)!r} and a seed range that includes {seed} first")
    policy = ALGOS[algo].load(path, device="cpu").policy
    policy.set_training_mode(False)
    return policy


def agent_training(root: Path | str) -> pd.DataFrame:
    """r2/30's ``training.json`` as a table (``algo, seed, timesteps, train_s, resumed_from, n_history``)."""
    path = Path(root) / AGENTS_DIR / "training.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run the {RL_STAGE} stage with output_root={str(root)!r} first")
    return pd.DataFrame(json.loads(path.read_text())["agents"])


CURVE_BINS = 100          # step bins of the learning-curve table


def learning_curves(agents: Mapping[tuple, dict], bins: int = CURVE_BINS) -> pd.DataFrame:
    """The training episodes binned by env steps (``bins`` equal bins over ``0 .. timesteps`` per agent; the raw
    episodes stay in the checkpoint folder's ``curve_*.csv``): ``algo, seed, timesteps`` (bin end),
    ``episodes`` (finished in the bin), ``episode_reward`` and ``episode_length`` (their means; NaN: none)."""
    rows = []
    for (algo, seed), res in agents.items():
        c = res["curve"]
        edges = np.linspace(0, max(res["timesteps"], 1), bins + 1)
        k = np.clip(np.searchsorted(edges, c["timesteps"].to_numpy(), side="left") - 1, 0, bins - 1)
        for b in range(bins):
            sel = c[k == b]
            rows.append({"algo": algo, "seed": seed, "timesteps": round(float(edges[b + 1])), "episodes": len(sel),
                         "episode_reward": float(sel["reward"].mean()) if len(sel) else math.nan,
                         "episode_length": float(sel["length"].mean()) if len(sel) else math.nan})
    return pd.DataFrame(rows, columns=["algo", "seed", "timesteps", "episodes", "episode_reward", "episode_length"])


def training_timing(agents: Mapping[tuple, dict]) -> pd.DataFrame:
    """Wall-clock: ``algo, seed, timesteps, resumed_from, train_s, train_min, steps_per_s``."""
    rows = [{"algo": a, "seed": s, "timesteps": r["timesteps"], "resumed_from": r["resumed_from"], "train_s": r["seconds"],
             "train_min": r["seconds"] / 60.0,
             "steps_per_s": (r["timesteps"] - r["resumed_from"]) / r["seconds"] if r["seconds"] > 0 else math.nan}
            for (a, s), r in agents.items()]
    return pd.DataFrame(rows)


# -- evaluation ---------------------------------------------------------------------------------------
def eval_starts(data_test: PoseScenarios, n_episodes: int, eval_seed: int, episode_length: int = EPISODE_LENGTH,
                n_history: int = N_HISTORY) -> list[dict]:
    """``n_episodes`` reset options ``{"scenario", "robot", "start"}`` of the test scenarios: ``LanePoseEnv.reset``
    seeded once with ``SeedSequence([eval_seed, 7])``, then reset again (the same list for every model)."""
    env = LanePoseEnv(data_test, n_history, episode_length)
    out = []
    for k in range(int(n_episodes)):
        _, info = env.reset(seed=_stream(eval_seed, 7) if k == 0 else None)
        out.append({key: int(info[key]) for key in ("scenario", "robot", "start")})
    return out


def evaluate(actor, data_test: PoseScenarios, starts: Sequence[dict], episode_length: int = EPISODE_LENGTH,
             n_history: int = N_HISTORY) -> pd.DataFrame:
    """One episode per start point, all at once, deterministic: ``actor`` is an SB3 ``ActorCriticPolicy``
    (PPO, A2C, BC, DAgger alike) or ``"expert"`` (the recorded trajectory). Columns ``episode, scenario,
    robot, start, reward, steps, full_length``."""
    if isinstance(actor, str):
        if actor != "expert":
            raise ValueError(f"actor must be an ActorCriticPolicy or 'expert', got {actor!r}")
        act = lambda obs, env: env.expert_actions()                     
    else:
        act = lambda obs, env: il.policy_actions(actor, obs)            
    roll = il.rollouts(data_test, len(starts), act, lambda obs, a, env: a, 0, "rl", n_history, episode_length,
                       options=list(starts))
    return roll.episodes.rename(columns={"env": "episode"})


def evaluate_models(policies: Mapping[tuple, object], data_test: PoseScenarios, starts, params,
                    expert: bool = True) -> pd.DataFrame:
    """:func:`evaluate` of every ``{(model, seed): policy}`` (and the expert replay, seed -1): one row per
    model, seed and episode."""
    frames = [evaluate(p, data_test, starts, params.episode_length, params.n_history).assign(model=m, seed=s)
              for (m, s), p in policies.items()]
    if expert:
        frames.append(evaluate("expert", data_test, starts, params.episode_length, params.n_history)
                      .assign(model=EXPERT_ROW, seed=-1))
    df = pd.concat(frames, ignore_index=True)
    return df[["model", "seed", "episode", "scenario", "robot", "start", "reward", "steps", "full_length"]]


def _matrix(g: pd.DataFrame, column: str) -> np.ndarray:
    seeds = sorted(g["seed"].unique())
    return np.stack([g[g["seed"] == s].sort_values("episode")[column].to_numpy(dtype=float) for s in seeds], axis=1)


def summarise(episodes: pd.DataFrame, episode_length: int, n_boot: int, seed: int = 0) -> pd.DataFrame:
    """Per model (first-appearance order): ``n_seeds, episodes, max_reward, mean_reward`` with its 95 % CI,
    ``iqm_reward`` with its CI, ``full_length_share`` with its CI and ``mean_steps`` (module docstring)."""
    rows = []
    for model, g in episodes.groupby("model", sort=False):
        r, f = _matrix(g, "reward"), _matrix(g, "full_length")
        mean, lo, hi = stratified_bootstrap_ci(r, np.mean, n_boot, seed=seed)
        q, qlo, qhi = stratified_bootstrap_ci(r, iqm, n_boot, seed=seed)
        share, slo, shi = stratified_bootstrap_ci(f, np.mean, n_boot, seed=seed)
        rows.append({"model": model, "n_seeds": r.shape[1], "episodes": r.shape[0], "max_reward": int(episode_length),
                     "mean_reward": mean, "mean_reward_low": lo, "mean_reward_high": hi, "iqm_reward": q,
                     "iqm_reward_low": qlo, "iqm_reward_high": qhi, "full_length_share": share,
                     "full_length_low": slo, "full_length_high": shi, "mean_steps": float(g["steps"].mean())})
    return pd.DataFrame(rows)


# -- closed loop --------------------------------------------------------------------------------------
def policy_closed_loop(policy, history, n_steps: int) -> np.ndarray:
    """All robots of all scenes driven by ``policy`` at once (module docstring): recorded poses
    ``history (B, N, n_history, 3)`` (m, m, rad) in, poses ``(B, n_steps + 1, N, 3)`` out (slot 0 the last
    history pose, as :func:`reprolib.lane.rollout.closed_loop`)."""
    hist = np.array(history, dtype=np.float64)
    if hist.ndim != 4 or hist.shape[3] != 3:
        raise ValueError(f"history must be poses (B, N, n_history, 3), got shape {hist.shape}")
    B, N, k, _ = hist.shape
    want = policy.observation_space.shape
    if (k, 3) != want:
        raise ValueError(f"history has {k} poses per robot, the policy observes {want[0]}")
    out = np.empty((B, int(n_steps) + 1, N, 3))
    out[:, 0] = hist[:, :, -1]
    pose = hist[:, :, -1].reshape(B * N, 3).copy()
    # The observation window is kept normalised: each new pose is normalised once, when it is made (the
    # scaling is element-wise, so the window equals normalise_poses of the raw window, bit for bit).
    window = normalise_poses(hist).reshape(B * N, k, 3)
    obs = torch.empty((B * N, k, 3), dtype=torch.float32, device=policy.device)
    new_pose = np.empty((B * N, 3))
    with il.evaluating(policy):
        actor = il.compiled_actor(policy, window)
        for t in range(int(n_steps)):
            obs.copy_(torch.from_numpy(window))           # float32, as mean_actions converts it
            advance_poses(actor(obs).cpu().numpy(), pose, window, new_pose)
            out[:, t + 1] = new_pose.reshape(B, N, 3)
    return out


def test_reference(data: dict, params) -> dict:
    """The recorded test scenes of the closed loop (:func:`~reprolib.experiments.r2_lane_surrogates.scene_reference`)."""
    return scene_reference(data["test"], params.n_history, params.closed_loop_steps, params.closed_loop_starts)


def closed_loop_study(policies: Mapping[tuple, object], ref: dict, track: Track, params, dt: float = STEP_S) -> dict:
    """Closed loop of every ``{(model, seed): policy}`` on ``ref``: ``{"per_seed": DataFrame, "poses": {(model,
    seed): (B, T+1, N, 3)}, "curves": {model: mean error curve over seeds}}``."""
    rows, poses, curves = [], {}, {}
    for (m, s), p in policies.items():
        out = policy_closed_loop(p, ref["history"], params.closed_loop_steps)
        c = closed_metrics(out, ref, track, dt)
        curves.setdefault(m, []).append(c.pop("curve"))
        poses[(m, s)] = out
        rows.append({"model": m, "seed": s, **c})
    return {"per_seed": pd.DataFrame(rows), "poses": poses, "curves": {m: np.mean(v, axis=0) for m, v in curves.items()}}


CLOSED_COLUMNS = ("closed_ade_m", "closed_fde_m", "closed_lane_acc", "closed_heading_err_rad", "closed_finite_share",
                  *(f"closed_{k}" for k in SEPARATING))


def closed_loop_table(per_seed: pd.DataFrame, params) -> pd.DataFrame:
    """Means over seeds of the closed-loop metrics per model, with the surrogates' verdict rule."""
    g = per_seed.groupby("model", sort=False)[list(CLOSED_COLUMNS)].mean().reset_index()
    g.insert(1, "n_seeds", per_seed.groupby("model", sort=False).size().to_numpy())
    g.insert(2, "steps", params.closed_loop_steps)
    g["closed_verdict"] = [closed_loop_verdict(a, e) for a, e in zip(g["closed_lane_acc"], g["closed_ade_m"])]
    return g


def time_closed_loop(policy, ref: dict, n_steps: int) -> float:
    """Wall seconds of one ``n_steps``-step closed loop of the first test scene's robots (Table 6.1's
    simulation time; the policy needs no recording beyond the start)."""
    t0 = time.perf_counter()
    policy_closed_loop(policy, ref["history"][:1], n_steps)
    return time.perf_counter() - t0


def simulation_timing(policies: Mapping[tuple, object], ref: dict, params) -> pd.DataFrame:
    """Wall-clock: ``model, seed, steps, robots, simulation_s`` (first seed of every model; after a one-step warm-up
    that traces the actor, :func:`~reprolib.lane.imitation.compiled_actor`)."""
    rows, seen = [], set()
    with seeded_torch(0, 1):
        for (m, s), p in policies.items():
            if m in seen:
                continue
            seen.add(m)
            # warm-up: traces the actor for this shape, set-up as the simulator's world building is
            policy_closed_loop(p, ref["history"][:1], 1)
            rows.append({"model": m, "seed": s, "steps": params.timing_steps, "robots": int(ref["history"].shape[1]),
                         "simulation_s": time_closed_loop(p, ref, params.timing_steps)})
    return pd.DataFrame(rows)


# -- imitation ----------------------------------------------------------------------------------------
def bc_config(params: ImitationParams, epochs: int | None = None) -> il.BCConfig:
    return il.BCConfig(epochs=epochs or params.bc_epochs, batch_size=params.bc_batch_size, lr=params.bc_lr)


def expert_demos(params: ImitationParams, data: dict, rl_policy) -> tuple[dict, dict]:
    """``({expert: Demonstrations}, {expert: seconds to make them})`` on the training scenarios."""
    t0 = time.perf_counter()
    sim = il.simulator_demonstrations(data["pose_train"], params.n_history, params.simulator_stride)
    t_sim = time.perf_counter() - t0
    t0 = time.perf_counter()
    with seeded_torch(params.seed, 1):
        rl = il.policy_demonstrations(rl_policy, data["pose_train"], params.rl_expert_episodes, _stream(params.seed, 11),
                                      params.n_history, params.episode_length).demos
    t_rl = time.perf_counter() - t0
    demos = {"simulator": sim, "rl": rl, "hybrid": il.Demonstrations.concatenate([sim, rl])}
    return demos, {"simulator": t_sim, "rl": t_rl, "hybrid": t_sim + t_rl}


def train_imitation(params: ImitationParams, data: dict, rl_policy) -> dict:
    """BC from every expert and DAgger, every seed: ``policies {(model, seed)}``, ``records`` (BC records; DAgger
    results), ``seconds {(model, seed)}`` (demonstrations + fit), ``demos`` sizes and the DAgger ``rounds`` table."""
    demos, demo_s = expert_demos(params, data, rl_policy)
    obs_space = rl_policy.observation_space
    policies, records, seconds, rounds = {}, {}, {}, []
    for expert in il.EXPERTS:
        for s in seeds_of(params):
            policy = il.make_policy(obs_space, s)
            rec = il.train_bc(policy, demos[expert], bc_config(params), seed=s, label=f"BC {expert} seed {s}")
            policies[(f"bc_{expert}", s)], records[(f"bc_{expert}", s)] = policy, rec
            seconds[(f"bc_{expert}", s)] = demo_s[expert] + rec.seconds
    cfg = il.DAggerConfig(rounds=params.dagger_rounds, episodes_per_round=params.dagger_episodes_per_round,
                          beta_start=params.dagger_beta_start, beta_end=params.dagger_beta_end,
                          bc=bc_config(params, params.dagger_epochs))
    for s in seeds_of(params):
        res = il.dagger(data["pose_train"], cfg, seed=s, n_history=params.n_history, episode_length=params.episode_length,
                        policy=il.make_policy(obs_space, s), label=f"DAgger seed {s}")
        policies[("dagger", s)], records[("dagger", s)], seconds[("dagger", s)] = res.policy, res, res.seconds
        rounds.append(res.rounds.assign(seed=s))
    sizes = pd.DataFrame([{"expert": e, **il.describe(d)} for e, d in demos.items()]).fillna(0)
    return {"policies": policies, "records": records, "seconds": seconds, "demos": sizes,
            "rounds": pd.concat(rounds, ignore_index=True)[["seed", *rounds[0].columns[:-1]]]}


def save_policies(policies: Mapping[tuple, object], root: Path | str, run=None) -> list[Path]:
    """``<root>/data/r2/imitation/<model>_seed<k>.zip`` (:func:`~reprolib.lane.imitation.save_policy`, atomic)."""
    paths = []
    for (m, s), p in policies.items():
        path = Path(root) / IMITATION_DIR / f"{m}_seed{s}.zip"
        with atomic_path(path) as tmp:
            il.save_policy(p, tmp)
        if run is not None:
            run.stamp(path, model=m, seed=s)
        paths.append(path)
    return paths


def imitation_timing(seconds: Mapping[tuple, float]) -> pd.DataFrame:
    """Wall-clock: ``model, seed, train_s, train_min`` (demonstrations + fit; DAgger: rollouts + fits)."""
    return pd.DataFrame([{"model": m, "seed": s, "train_s": v, "train_min": v / 60.0} for (m, s), v in seconds.items()])


def bc_curves(records: Mapping[tuple, object]) -> pd.DataFrame:
    """``model, seed, epoch, loss``: BC's mean loss per epoch, DAgger's per epoch over all rounds."""
    rows = []
    for (m, s), rec in records.items():
        losses = [x for r in rec.records for x in r.losses] if isinstance(rec, il.DAggerResult) else rec.losses
        rows += [{"model": m, "seed": s, "epoch": k + 1, "loss": v} for k, v in enumerate(losses)]
    return pd.DataFrame(rows)


# -- Table 5.3 ----------------------------------------------------------------------------------------
def r2_table5_3_imitation_comparison(summary: pd.DataFrame, minutes: Mapping[str, float],
                                     expert_minutes: float) -> pd.DataFrame:
    """Table 5.3 (module docstring): ``summary`` (:func:`summarise`, rows ``ppo``, ``bc_*``, ``dagger``),
    ``minutes {model: mean training minutes}`` (``ppo`` from r2/30), ``expert_minutes`` the PPO's (added to
    the rl and hybrid rows' ``training_time_incl_expert_min``). Columns: ``model, mean_reward, max_reward,
    training_time_min`` (the paper's), then ``mean_reward_low, mean_reward_high, iqm_reward,
    full_length_share, training_time_incl_expert_min, paper_table6_1_training_time_min, n_seeds, episodes``."""
    by = summary.set_index("model")
    missing = [m for m in TABLE_5_3_KEYS if m not in by.index or m not in minutes]
    if missing:
        raise ValueError(f"Table 5.3 needs evaluations and training minutes of {missing}")
    rows = []
    for m, key in TABLE_5_3_KEYS.items():
        r = by.loc[m]
        with_expert = minutes[m] + (expert_minutes if m in ("bc_rl", "bc_hybrid") else 0.0)
        rows.append({"model": key, "mean_reward": r["mean_reward"], "max_reward": int(r["max_reward"]),
                     "training_time_min": minutes[m], "mean_reward_low": r["mean_reward_low"],
                     "mean_reward_high": r["mean_reward_high"], "iqm_reward": r["iqm_reward"],
                     "full_length_share": r["full_length_share"], "training_time_incl_expert_min": with_expert,
                     "paper_table6_1_training_time_min": PAPER_TABLE_6_1_MINUTES[key],
                     "n_seeds": int(r["n_seeds"]), "episodes": int(r["episodes"])})
    return pd.DataFrame(rows)


def table5_3_beside_paper(t53: pd.DataFrame) -> pd.DataFrame:
    """Table 5.3 beside the paper's (``training_time_min (paper)`` is Table 5.3's; Table 6.1's is moved beside it)."""
    out = beside_paper(TABLE_5_3, t53)
    col = out.pop("paper_table6_1_training_time_min")
    out.insert(list(out.columns).index("training_time_min (paper)") + 1, "training_time_min (paper, Table 6.1)", col)
    return out.rename(columns={"training_time_min (paper)": "training_time_min (paper, Table 5.3)"})


# -- metrics ------------------------------------------------------------------------------------------
def _row(df: pd.DataFrame, model: str) -> pd.Series:
    return df.set_index("model").loc[model]


def rl_metrics(params: RLAgentsParams, summary: pd.DataFrame, closed: pd.DataFrame) -> dict:
    """r2/30's result numbers (names of data/claims/registry.csv where it has them)."""
    out = {"episode_length": params.episode_length, "eval_episodes": params.eval_episodes, "n_seeds": params.n_seeds,
           "ppo_timesteps": params.ppo_timesteps, "a2c_timesteps": params.a2c_timesteps,
           "closed_loop_steps": params.closed_loop_steps,
           "reward_webots_expert": float(_row(summary, EXPERT_ROW)["mean_reward"]),
           "reward_expert_replay_analytic": expert_replay_score(RewardParams(), params.episode_length),
           "mean_reward_rl_agent": float(_row(summary, "ppo")["mean_reward"]),
           "mean_reward_a2c": float(_row(summary, "a2c")["mean_reward"])}
    for m in ALGOS:
        r = _row(summary, m)
        out.update({f"mean_reward_{m}_low": float(r["mean_reward_low"]), f"mean_reward_{m}_high": float(r["mean_reward_high"]),
                    f"iqm_reward_{m}": float(r["iqm_reward"]), f"full_length_share_{m}": float(r["full_length_share"])})
        c = _row(closed, m)
        out.update({f"{m}_{k}": float(c[k]) for k in CLOSED_COLUMNS})
        out[f"{m}_closed_verdict"] = str(c["closed_verdict"])
    return out


def il_metrics(params: ImitationParams, summary: pd.DataFrame, closed: pd.DataFrame) -> dict:
    """r2/40's result numbers (registry names: mean_reward_rl_agent, mean_reward_bc_webots, ...)."""
    names = {"ppo": "mean_reward_rl_agent", "bc_simulator": "mean_reward_bc_webots", "bc_rl": "mean_reward_bc_rl",
             "bc_hybrid": "mean_reward_bc_hybrid", "dagger": "mean_reward_dagger"}
    out = {"episode_length": params.episode_length, "eval_episodes": params.eval_episodes, "n_seeds": params.n_seeds,
           "closed_loop_steps": params.closed_loop_steps,
           "reward_webots_expert": float(_row(summary, EXPERT_ROW)["mean_reward"])}
    for m, name in names.items():
        r = _row(summary, m)
        out.update({name: float(r["mean_reward"]), f"{name}_low": float(r["mean_reward_low"]),
                    f"{name}_high": float(r["mean_reward_high"]), f"iqm_reward_{m}": float(r["iqm_reward"]),
                    f"full_length_share_{m}": float(r["full_length_share"])})
        c = _row(closed, m)
        out.update({f"{m}_{k}": float(c[k]) for k in CLOSED_COLUMNS})
        out[f"{m}_closed_verdict"] = str(c["closed_verdict"])
    sim = out["mean_reward_bc_webots"]
    out["bc_hybrid_and_rl_beat_bc_webots"] = int(out["mean_reward_bc_hybrid"] > sim and out["mean_reward_bc_rl"] > sim)
    out["bc_hybrid_best"] = int(out["mean_reward_bc_hybrid"] == max(out[n] for n in names.values()))
    out["bc_rl_beats_rl_agent"] = int(out["mean_reward_bc_rl"] > out["mean_reward_rl_agent"])
    out["closed_loop_ok_rl_il"] = "; ".join(f"{TABLE_5_3_KEYS[m]} {out[f'{m}_closed_verdict']}" for m in names)
    return out


def il_timing_metrics(t53: pd.DataFrame, sim: pd.DataFrame) -> dict:
    """Wall-clock numbers of r2/40 for ``Run.timings`` (registry: train_time_min_bc_hybrid_total)."""
    by = t53.set_index("model")
    out = {f"train_time_min_{m}": float(by.loc[k, "training_time_min"]) for m, k in TABLE_5_3_KEYS.items()}
    out["train_time_min_bc_hybrid_total"] = float(by.loc["BC hybrid expert", "training_time_incl_expert_min"])
    out.update({f"simulation_s_{r.model}": float(r.simulation_s) for r in sim.itertuples()})
    out["timed_steps"] = int(sim["steps"].iloc[0]) if len(sim) else 0
    return out


# -- figures ------------------------------------------------------------------------------------------
def plot_learning_curves(axes, curves: pd.DataFrame):
    """Episode reward (left) and length (right) against env steps per algorithm, from :func:`learning_curves`'s
    bins: the mean over seeds (bold) and each seed (thin)."""
    ax_r, ax_l = axes
    for algo, g in curves.groupby("algo", sort=False):
        for j, (ax, col) in enumerate(((ax_r, "episode_reward"), (ax_l, "episode_length"))):
            for _, gs in g.groupby("seed"):
                ax.plot(gs["timesteps"], gs[col], color=COLORS[algo], lw=0.6, alpha=0.35)
            mean = g.groupby("timesteps")[col].mean()
            ax.plot(mean.index, mean.to_numpy(), color=COLORS[algo], lw=1.8, label=LABELS[algo])
    ax_r.set_ylabel("training episode reward (sum of step rewards)")
    ax_l.set_ylabel("training episode length (steps)")
    for ax in axes:
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return axes


def plot_all_robots(axes, pred: np.ndarray, true: np.ndarray, track: Track, dt: float, title: str,
                    color: str = "tab:red", label: str = "policy"):
    """R2 Figure 4.9's view: top, every robot's recorded path (green) and the policy's closed loop (``color``,
    dashed) from the same start (black dots); bottom, each robot's position error (thin) and their mean (bold)
    against time (s), log scale, with one lane width dotted. ``pred``, ``true``: ``(T + 1, N, 3)``."""
    ax, ax_err = axes
    draw_track(ax, track)
    for i in range(true.shape[1]):
        ax.plot(true[:, i, 0], true[:, i, 1], color="tab:green", lw=1.3, label="simulator (recorded)" if i == 0 else None)
        ax.plot(pred[:, i, 0], pred[:, i, 1], "--", color=color, lw=1.0, label=f"{label} (closed loop)" if i == 0 else None)
    ax.plot(true[0, :, 0], true[0, :, 1], "k.", ms=5, label="start")
    x0, x1, y0, y1 = track.bounds()
    ax.set_xlim(x0 - 0.4, x1 + 0.4)
    ax.set_ylim(y0 - 0.4, y1 + 0.4)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="center")
    t = np.arange(1, len(true)) * dt
    with np.errstate(all="ignore"):
        err = np.hypot(pred[1:, :, 0] - true[1:, :, 0], pred[1:, :, 1] - true[1:, :, 1])
    ax_err.plot(t, err, color=color, lw=0.5, alpha=0.35)
    ax_err.plot(t, err.mean(axis=1), color=color, lw=1.8, label=f"mean over {true.shape[1]} robots")
    ax_err.axhline(CLOSED_LOOP_MAX_ADE_M, color="k", lw=0.8, ls=":", label="one lane width")
    ax_err.set_yscale("log")
    ax_err.set_xlabel("time since the start (s)")
    ax_err.set_ylabel("position error (m)")
    ax_err.grid(alpha=0.3, which="both")
    ax_err.legend(fontsize=7)
    return axes


def plot_rewards(ax, summary: pd.DataFrame):
    """Mean episode reward with its 95 % CI (bars) and IQM (diamonds) per model, max reward dotted."""
    x = np.arange(len(summary))
    colors = [COLORS.get(m, "0.5") for m in summary["model"]]
    err = np.abs(np.vstack([summary["mean_reward"] - summary["mean_reward_low"],
                            summary["mean_reward_high"] - summary["mean_reward"]]))
    ax.bar(x, summary["mean_reward"], color=colors, yerr=err, capsize=3)
    ax.plot(x, summary["iqm_reward"], "kD", ms=4, label="IQM")
    ax.axhline(summary["max_reward"].iloc[0], color="k", ls=":", lw=0.8, label=f"max {summary['max_reward'].iloc[0]}")
    ax.set_xticks(x, [LABELS.get(m, m) for m in summary["model"]], fontsize=8, rotation=15)
    ax.set_ylabel("test episode reward (mean, 95 % CI)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    return ax
