"""R3 (sections 5.1-5.5): A3C path following with the car and the Mariner, transfer learning, the
steering-rate penalty and the time usage (notebooks ``r3/10`` ... ``r3/50``).

A *run* is one A3C training of one :class:`RunSpec` with one seed, written to
``data/r3/<name>/seed<k>/`` (one directory per configuration, so each stage owns its own outputs; runs
of a declared variant profile, :data:`PROFILES`, go to ``data/r3/<profile>/<name>/seed<k>/``):

- ``episodes.csv`` -- the A3C episode records (:data:`reprolib.rl.a3c.RECORD_COLUMNS`) with ``run`` and
  ``seed``, without the wall-clock columns, which are in
- ``episodes_timing.csv`` -- ``run, seed, episode``, the records' wall-clock columns
  (:data:`reprolib.rl.a3c.TIMING_COLUMNS`) and ``elapsed_s`` (seconds since the run started, over all its
  chunks); :func:`load_records` joins the two;
- ``a3c_latest.pt`` -- the final global networks and optimiser state (:func:`reprolib.rl.a3c.train`'s
  checkpoint; ``init_from`` runs start from another run's);
- ``actor_ep<NNNNN>.pt`` -- actor snapshots every ``snapshot_every`` episodes (``00000``: the initial
  weights), for the "progress of learning" figures.

A run trains in chunks of ``snapshot_every`` episodes, each resuming from the previous chunk's checkpoint
(networks, both Adam states, episode records); a resumed chunk reseeds its workers from (seed, episodes
done), so a chunked run is as reproducible as an unchunked one (see :mod:`reprolib.rl.a3c`): with one
worker every file of the run directory but ``episodes_timing.csv`` is byte-identical on a rerun into the
same root (the checkpoint's config names its directory).

Result tables hold no wall-clock numbers: :func:`split_timing` moves the columns of :data:`TIMING_COLUMNS`
of a training table into its ``<table>_timing`` twin, keyed by run and seed.

Profiles: declared variants
---------------------------
``table1`` is the report's protocol (Table 1's A3C settings) and the primary row of every comparison.
``actor_lr_1e-4`` is a *declared variant*: everything as Table 1 but the actor's Adam learning rate,
1e-4, the value of public continuous-action A3C code of the kind the report's design resembles (see
``reports/r3.md``); with 1e-3 about half of our runs end with the tanh mean saturated. A profile is a
set of :class:`~reprolib.rl.a3c.A3CConfig` overrides carried by every :class:`RunSpec` of the profile
(:func:`specs_for`); its stages and artifacts carry the profile's ``suffix`` (``r3_20_car_from_scratch_lr1e4``).

Collapse and success. Each training row carries ``collapsed`` (the one rule,
:func:`reprolib.rl.diagnostics.collapsed`, read from the actor's logged saturation) and ``reaches_level``
(the 50-episode moving average reaches :data:`FIXED_LEVEL`, the report's car plateau, at some episode).

Convergence rule (section 5.5 needs "episodes to converge", the report gives no rule): the first episode
at which the moving average (window :data:`WINDOW` episodes, in finishing order) of the scaled episode
reward reaches :data:`LEVEL` x a target; the target is the run's own plateau (mean of its last
:data:`PLATEAU_LAST` episodes) for from-scratch runs, and the car-from-scratch plateau for the fine-tuned
car (so "reaches the from-scratch level" is measured against the same bar).
"""
from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from pydantic import NonNegativeInt, PositiveInt

from ..envs import path_following as pf
from ..pipeline.artifacts import atomic_path
from ..pipeline.executor import run_tasks
from ..pipeline.params import notebook_params
from ..pipeline.provenance import PROJECT_ROOT
from ..rl import a3c, diagnostics

VEHICLE_ENVS = {"car": "reprolib/CarPath-v0", "ship": "reprolib/MarinerPath-v0"}
VEHICLE_NAMES = {"car": "Manta", "ship": "Mariner"}   # the report's names (our car stands in for the Manta)
RUNS_DIR = "data/r3"
WINDOW = 50
LEVEL = 0.95
PLATEAU_LAST = 100
FIXED_LEVEL = 0.8     # the report's car plateau (section 5.1): a run reaching it "succeeds"
STEPS_PER_EPISODE = pf.EPISODE_STEPS
EPISODE_TIMING = a3c.TIMING_COLUMNS + ("elapsed_s",)   # wall-clock columns of a run's records
RECORD_KEYS = ("run", "seed", "episode")
# wall-clock columns of training_row: they go to the <table>_timing tables, not the result tables
TIMING_COLUMNS = ("elapsed_to_converge_s", "elapsed_s", "step_s", "cpu_share")
STEER_LIMIT = {"car": math.radians(30.0), "ship": pf.RUDDER_MAX}   # rad, the command a = 1
# the fixed start of every performance episode (section 4.10's ranges: the largest offset, 30 deg)
PERFORMANCE_START = {"car": {"offset": 5.0, "heading": math.radians(30.0)},
                     "ship": {"offset": 100.0, "heading": math.radians(30.0)}}


@dataclasses.dataclass(frozen=True)
class Profile:
    """A set of A3C settings every run of a stage uses: ``label`` as reports show it, ``suffix`` of its
    stages and artifacts ("" for the primary profile), ``a3c`` the :class:`~reprolib.rl.a3c.A3CConfig`
    fields that differ from Table 1."""

    label: str
    suffix: str
    a3c: tuple = ()


PROFILES = {
    "table1": Profile("Table 1", ""),
    "actor_lr_1e-4": Profile("actor lr 1e-4 (declared variant)", "_lr1e4", (("actor_lr", 1e-4),)),
}
PRIMARY_PROFILE = "table1"
# A3CConfig fields a spec may override; the others are set per run by the stage (env, seed, episodes, files)
OVERRIDABLE = tuple(f.name for f in dataclasses.fields(a3c.A3CConfig)
                    if f.name not in ("env_id", "env_kwargs", "seed", "max_episodes", "checkpoint_dir",
                                      "checkpoint_every", "resume", "init_weights", "poll_s"))


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One training configuration. ``dt`` is the ship's control step (s; the car's is fixed at 0.1 s),
    ``width`` the Gaussian reward's sigma in network units, ``beta`` the steering-rate penalty (eq. 34)
    and ``penalty_per`` its reading (``"step"`` or ``"second"``, :mod:`reprolib.envs.path_following`),
    ``init_from`` the name of the run (same seed and profile) whose final networks start this one,
    ``a3c`` overrides of the A3C settings (a dict or ``(field, value)`` pairs, e.g. ``{"actor_lr": 1e-4}``;
    fields: :data:`OVERRIDABLE`) and ``profile`` the directory the run is written under."""

    name: str
    vehicle: str
    path: str = "straight"
    dt: float = 10.0
    width: float = pf.GAUSSIAN_WIDTH
    reward: str = "gaussian"
    beta: float = 0.0
    penalty_per: str = "step"
    init_from: str | None = None
    a3c: tuple = ()
    profile: str = PRIMARY_PROFILE

    def __post_init__(self):
        overrides = dict(self.a3c)
        unknown = sorted(set(overrides) - set(OVERRIDABLE))
        if unknown:
            raise ValueError(f"unknown A3C override(s) {unknown} in run {self.name!r}; allowed: {', '.join(OVERRIDABLE)}")
        object.__setattr__(self, "a3c", tuple(sorted(overrides.items())))
        if self.profile not in PROFILES:
            raise ValueError(f"unknown profile {self.profile!r}; allowed: {', '.join(PROFILES)}")
        if self.penalty_per not in pf.PENALTY_READINGS:
            raise ValueError(f"unknown penalty_per {self.penalty_per!r}; allowed: {', '.join(pf.PENALTY_READINGS)}")
        if self.vehicle not in VEHICLE_ENVS:
            raise ValueError(f"unknown vehicle {self.vehicle!r}; allowed: {', '.join(VEHICLE_ENVS)}")
        if self.path not in ("straight", "curved"):
            raise ValueError(f"unknown path {self.path!r}; allowed: straight, curved")
        if self.reward not in pf.REWARDS:
            raise ValueError(f"unknown reward {self.reward!r}; allowed: {', '.join(pf.REWARDS)}")

    @property
    def env_id(self) -> str:
        return VEHICLE_ENVS[self.vehicle]

    @property
    def env_kwargs(self) -> dict:
        kwargs = {"path": self.path, "reward": self.reward, "width": self.width, "beta": self.beta,
                  "penalty_per": self.penalty_per}
        if self.vehicle == "ship":
            kwargs["dt"] = self.dt
        return kwargs

    @property
    def e_scale(self) -> float:
        """Metres of cross-track error per network unit (ship: 200)."""
        return 1.0 if self.vehicle == "car" else pf.P.SHIP_SCALE


# The runs of the R3 stages (sections 5.1-5.4); each name is also its directory under data/r3/.
SPECS = {spec.name: spec for spec in (
    RunSpec("car_straight", "car"),                                    # 5.1, Figures 21-23
    RunSpec("car_curved", "car", path="curved"),                       # 5.1, Figures 24-25
    RunSpec("ship_straight", "ship"),                                  # 5.2, Figures 26-27
    RunSpec("ship_curved", "ship", path="curved"),                     # 5.2, Figures 26, 28
    RunSpec("ship_straight_1s", "ship", dt=1.0),                       # 5.2, Figures 29-30
    RunSpec("ship_straight_narrow", "ship", width=0.5),                # 5.2, the narrower Gaussian
    RunSpec("ship_straight_uniform", "ship", reward="uniform"),        # 5 / Figure 15, uniform reward
    RunSpec("car_finetune", "car", init_from="ship_straight"),         # 5.3, Figures 31, 33
    RunSpec("car_straight_beta01", "car", beta=0.1),                   # 5.4, Figure 34
    RunSpec("ship_curved_beta04", "ship", path="curved", beta=0.4),    # 5.4, Figure 35
    # eq. 34 read per second (|a_t - a_t-1| / dt): 10x the car's per-step penalty, 1/10 of the ship's
    RunSpec("car_straight_beta01_per_s", "car", beta=0.1, penalty_per="second"),
    RunSpec("ship_curved_beta04_per_s", "ship", path="curved", beta=0.4, penalty_per="second"),
)}
ProfileName = Literal[tuple(PROFILES)]


def specs_for(profile: str) -> dict[str, RunSpec]:
    """:data:`SPECS` under ``profile``: its A3C overrides and its run directories."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; allowed: {', '.join(PROFILES)}")
    return {name: dataclasses.replace(spec, a3c=PROFILES[profile].a3c, profile=profile) for name, spec in SPECS.items()}


@notebook_params
class CarFromScratchParams:
    """``r3/20_car_from_scratch`` (section 5.1)."""
    seed: NonNegativeInt = 0            # seed k of a run is seed + k
    n_seeds: PositiveInt = 1            # straight-path seeds (paper profile: 3; declared variant: 5)
    n_seeds_curved: PositiveInt = 1     # curved-path seeds (paper profile: 1; declared variant: 3)
    profile: ProfileName = PRIMARY_PROFILE
    episodes_straight: PositiveInt = 12
    episodes_curved: PositiveInt = 12
    n_workers: PositiveInt = 2          # A3C worker processes
    snapshot_every: PositiveInt = 6     # episodes per chunk / actor snapshot
    output_root: str = "scratch"


@notebook_params
class ShipFromScratchParams:
    """``r3/30_ship_from_scratch`` (section 5.2 and the reward shapes of section 5)."""
    seed: NonNegativeInt = 0
    n_seeds: PositiveInt = 1            # straight-path (10 s) seeds (paper profile: 3; declared variant: 5)
    n_seeds_other: PositiveInt = 1      # seeds of the other runs (paper profile: 1; declared variant: 3)
    profile: ProfileName = PRIMARY_PROFILE
    episodes: PositiveInt = 12          # per run
    n_workers: PositiveInt = 2
    snapshot_every: PositiveInt = 6
    output_root: str = "scratch"


@notebook_params
class TransferParams:
    """``r3/40_transfer_and_timing`` (sections 5.3 and 5.5, Table 2)."""
    seed: NonNegativeInt = 0
    n_seeds: PositiveInt = 1            # fine-tuned seeds; seed k starts from ship_straight seed k
    profile: ProfileName = PRIMARY_PROFILE
    episodes: PositiveInt = 12          # car fine-tuning episodes
    n_workers: PositiveInt = 2
    snapshot_every: PositiveInt = 6
    timing_episodes: PositiveInt = 4    # per vehicle and worker count, for Table 2
    output_root: str = "scratch"


@notebook_params
class SteeringPenaltyParams:
    """``r3/50_steering_penalty`` (section 5.4)."""
    seed: NonNegativeInt = 0
    n_seeds: PositiveInt = 1            # seeds per penalised run (paper profile: 1; declared variant: 3)
    profile: ProfileName = PRIMARY_PROFILE
    episodes_car: PositiveInt = 12
    episodes_ship: PositiveInt = 12
    n_workers: PositiveInt = 2
    snapshot_every: PositiveInt = 6
    output_root: str = "scratch"


def seeds_of(params, n_seeds: int | None = None) -> list[int]:
    return [params.seed + k for k in range(params.n_seeds if n_seeds is None else n_seeds)]


def runs_root(root: Path | str, profile: str = PRIMARY_PROFILE) -> Path:
    """Where a profile's run directories live: ``data/r3`` (primary) or ``data/r3/<profile>``."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; allowed: {', '.join(PROFILES)}")
    base = Path(root) / RUNS_DIR
    return base if profile == PRIMARY_PROFILE else base / profile


def run_dir(root: Path | str, name: str, seed: int, profile: str = PRIMARY_PROFILE) -> Path:
    return runs_root(root, profile) / name / f"seed{seed}"


def seeds_on_disk(root: Path | str, name: str, profile: str = PRIMARY_PROFILE) -> list[int]:
    """The seeds of run ``name`` that a stage has written (sorted); raises if there are none."""
    seeds = sorted(int(d.name.removeprefix("seed")) for d in (runs_root(root, profile) / name).glob("seed*")
                   if (d / "episodes.csv").exists())
    if not seeds:
        raise FileNotFoundError(f"no runs of {name} (profile {profile}) under {runs_root(root, profile)}: run its stage first")
    return seeds


def snapshot_name(episode: int) -> str:
    return f"actor_ep{episode:05d}.pt"


def config_for(spec: RunSpec, seed: int, n_workers: int, episodes: int, **kwargs) -> a3c.A3CConfig:
    """The A3C settings of one run: Table 1, the stage's worker count, then ``spec``'s overrides."""
    return a3c.A3CConfig(**{"env_id": spec.env_id, "env_kwargs": spec.env_kwargs, "n_workers": n_workers,
                            "max_episodes": episodes, "seed": seed, **kwargs, **dict(spec.a3c)})


def _save_actor(path: Path, actor: a3c.Actor) -> None:
    with atomic_path(path) as tmp:
        torch.save({k: v.detach().clone() for k, v in actor.state_dict().items()}, tmp)


def train_run(spec: RunSpec, seed: int, episodes: int, n_workers: int, root: Path | str = ".",
              snapshot_every: int = 100, progress: bool = True) -> pd.DataFrame:
    """Train ``spec`` with ``seed`` for ``episodes`` episodes (in chunks, see the module docstring) and
    return its episode records; writes the run directory (an earlier one of the same name is replaced)."""
    if episodes < 1 or snapshot_every < 1 or n_workers < 1:
        raise ValueError(f"episodes, snapshot_every and n_workers must be >= 1, got {episodes}, "
                         f"{snapshot_every}, {n_workers}")
    out = run_dir(root, spec.name, seed, spec.profile)
    init = None
    if spec.init_from is not None:
        init = a3c.checkpoint_path(run_dir(root, spec.init_from, seed, spec.profile))
        if not init.exists():
            raise FileNotFoundError(f"run {spec.name} starts from {spec.init_from} seed {seed}, but {init} "
                                    f"does not exist: run that stage first")
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    if init is None:   # the initial weights, exactly as train() draws them
        torch.manual_seed(seed)
        actor, _ = a3c.build_networks(config_for(spec, seed, n_workers, episodes), 4, 1)
    else:
        actor = load_actor_weights(init)
    _save_actor(out / snapshot_name(0), actor)
    done, elapsed, frames = 0, 0.0, []
    bar = tqdm(total=episodes, desc=f"{spec.name} seed {seed}", unit="episode", disable=not progress)
    while done < episodes:
        target = min(done + snapshot_every, episodes)
        config = config_for(spec, seed, n_workers, target, checkpoint_dir=str(out), checkpoint_every=snapshot_every,
                            resume=done > 0, init_weights=str(init) if done == 0 and init is not None else None)
        result = a3c.train(config)
        new = result.episodes.iloc[done:].copy()
        new["elapsed_s"] = elapsed + new.wall_s
        frames.append(new)
        elapsed += result.wall_s
        done = target
        _save_actor(out / snapshot_name(done), result.actor)
        bar.update(len(new))
    bar.close()
    records = pd.concat(frames, ignore_index=True)
    records.insert(0, "seed", seed)
    records.insert(0, "run", spec.name)
    results, timing = split_timing(records, EPISODE_TIMING, RECORD_KEYS)
    for name, table in (("episodes.csv", results), ("episodes_timing.csv", timing)):
        with atomic_path(out / name) as tmp:
            table.to_csv(tmp, index=False, lineterminator="\n")
    return records


def train_runs(jobs, n_workers: int, root: Path | str = ".", snapshot_every: int = 100,
               progress: bool = True) -> dict[tuple[str, int], pd.DataFrame]:
    """``{(spec.name, seed): train_run(spec, seed, episodes, ...)}`` for ``jobs`` ``[(spec, seed, episodes)]``, in
    job order. Each run is one task of :func:`reprolib.pipeline.executor.run_tasks` needing ``n_workers`` CPUs (its
    A3C worker processes) and writing only its own run directory; a run starting from another (``init_from``)
    needs that one finished, so such jobs go in a later call. With one A3C worker a run is deterministic whatever
    the backend; with several, A3C's asynchronous updates are not (:func:`repeatability_note`)."""
    jobs = list(jobs)
    specs = [(spec, seed, episodes, n_workers, str(root), snapshot_every) for spec, seed, episodes in jobs]
    results = run_tasks(_train_run_task, specs, cpus_per_task=n_workers, desc="A3C runs", progress=progress)
    return {(spec.name, seed): records for (spec, seed, _), records in zip(jobs, results)}


def _train_run_task(spec: tuple) -> pd.DataFrame:
    """One executor task of :func:`train_runs` (its own progress bar off: the tasks' bar counts runs)."""
    run_spec, seed, episodes, n_workers, root, snapshot_every = spec
    return train_run(run_spec, seed, episodes, n_workers, root, snapshot_every, progress=False)


def load_actor_weights(path: Path | str) -> a3c.Actor:
    """An actor (Table 1 sizes) from a checkpoint (``a3c_latest.pt``) or an actor snapshot."""
    state = torch.load(Path(path), map_location="cpu", weights_only=True)
    state = state.get("actor", state)
    trunk = sorted((int(k.split(".")[1]), v) for k, v in state.items() if k.startswith("trunk.") and k.endswith("weight"))
    obs_dim, act_dim = trunk[0][1].shape[1], state["mu.weight"].shape[0]
    actor = a3c.Actor(obs_dim, act_dim, hidden=tuple(v.shape[0] for _, v in trunk))
    actor.load_state_dict(state)
    return actor


def load_records(root: Path | str, name: str, seed: int, profile: str = PRIMARY_PROFILE) -> pd.DataFrame:
    """A run's episode records as :func:`train_run` returned them (``episodes.csv`` joined with
    ``episodes_timing.csv``)."""
    path = run_dir(root, name, seed, profile) / "episodes.csv"
    if not path.exists():
        raise FileNotFoundError(f"no records of run {name} seed {seed} at {path}: run its stage first")
    results, timing = pd.read_csv(path), pd.read_csv(path.with_name("episodes_timing.csv"))
    columns = ["run", "seed", *a3c.RECORD_COLUMNS, "elapsed_s"]
    return results.merge(timing, on=list(RECORD_KEYS), how="left", validate="one_to_one")[columns]


def final_actor(root: Path | str, name: str, seed: int, profile: str = PRIMARY_PROFILE) -> a3c.Actor:
    return load_actor_weights(a3c.checkpoint_path(run_dir(root, name, seed, profile)))


def snapshots(root: Path | str, name: str, seed: int, profile: str = PRIMARY_PROFILE) -> dict[int, Path]:
    """``episode -> actor snapshot`` of a run, in episode order."""
    paths = sorted(run_dir(root, name, seed, profile).glob("actor_ep*.pt"))
    return {int(p.stem.removeprefix("actor_ep")): p for p in paths}


# ------------------------------------------------------------------ wall clock and repeatability

def split_timing(table: pd.DataFrame, columns=TIMING_COLUMNS, keys=("run", "seed")) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``table`` without its wall-clock ``columns``, and the ``<table>_timing`` table: ``keys`` and
    those columns (so a rerun with the same seed leaves the result table byte-identical)."""
    columns, keys = list(columns), list(keys)
    return table.drop(columns=columns), table[keys + columns]


def cpu_share(records: pd.DataFrame) -> float:
    """Mean over episodes of a worker's CPU time over wall time per step (1: it had a core to itself;
    below 1 the machine was shared)."""
    return float((records.cpu_s / records.step_s).mean())


def timing_metrics(timing: pd.DataFrame) -> dict:
    """``<run>_<column>``: the mean over seeds of each wall-clock column of a ``*_training_timing`` table
    (for :meth:`~reprolib.pipeline.artifacts.Run.timings`)."""
    means = timing.groupby("run", sort=False)[list(TIMING_COLUMNS)].mean()
    return {f"{run}_{col}": float(means.loc[run, col]) for run in means.index for col in TIMING_COLUMNS}


def repeatability_note(n_workers: int) -> str:
    """The caption sentence on whether the A3C runs behind a table or figure repeat exactly."""
    if n_workers == 1:
        return "One A3C worker: deterministic, the same seed gives the same runs."
    return (f"{n_workers} asynchronous A3C workers: the order of their lock-free updates depends on the OS "
            "scheduler, so the same seed gives different runs (n_workers = 1 is deterministic).")


def titled(title: str, profile: str) -> str:
    """A figure title naming the profile of its runs when it is not the primary one."""
    return title if profile == PRIMARY_PROFILE else f"{title} [{PROFILES[profile].label}]"


def runs_of(records: dict, name: str) -> dict[int, pd.DataFrame]:
    """``seed -> records`` of run ``name`` in a ``(name, seed) -> records`` dict, in insertion order."""
    return {seed: r for (n, seed), r in records.items() if n == name}


def curve_entry(records: dict, name: str, label: str, color: str) -> tuple:
    """A :func:`reprolib.plotting.r3.training_curves` entry for run ``name``: the scaled rewards per
    seed and each seed's collapse flag (the one rule)."""
    runs = runs_of(records, name)
    return (label, [r.scaled_reward.to_numpy() for r in runs.values()], color,
            [diagnostics.collapsed(r) for r in runs.values()])


def plateaus(records: dict, name: str) -> dict[int, float]:
    """``seed -> plateau`` of run ``name`` (for picking the run a performance figure shows)."""
    return {seed: plateau(r.scaled_reward.to_numpy()) for seed, r in runs_of(records, name).items()}


# -------------------------------------------------------------------------------- curves and rules

def moving_average(values, window: int = WINDOW) -> np.ndarray:
    """Trailing moving average (the first ``window - 1`` entries average what exists so far)."""
    v = np.asarray(values, dtype=float)
    c = np.cumsum(np.insert(v, 0, 0.0))
    n = np.minimum(np.arange(1, len(v) + 1), window)
    return (c[1:] - c[np.arange(1, len(v) + 1) - n]) / n


def curves_table(records: dict, window: int = WINDOW) -> pd.DataFrame:
    """The training curves of the figures as one wide table (for DVC plots): ``episode`` (1-based) and a
    column ``<run>_seed<k>`` per ``(run, seed) -> records`` entry with the ``window``-episode
    :func:`moving_average` of the scaled episode reward; shorter runs end in empty cells."""
    table = pd.DataFrame({f"{name}_seed{seed}": pd.Series(moving_average(r.scaled_reward.to_numpy(), window))
                          for (name, seed), r in records.items()})
    table.insert(0, "episode", np.arange(1, len(table) + 1))
    return table


def plateau(scaled_reward, last: int = PLATEAU_LAST) -> float:
    """Mean scaled reward of the last ``last`` episodes."""
    v = np.asarray(scaled_reward, dtype=float)
    return float(v[-last:].mean())


def convergence_episode(scaled_reward, target: float, level: float = LEVEL, window: int = WINDOW) -> float:
    """Episodes (a count, 1-based) until the moving average first reaches ``level * target``; NaN if never.
    The first ``window - 1`` episodes are not eligible (their average is over fewer episodes)."""
    ma = moving_average(scaled_reward, window)
    hit = np.flatnonzero(ma[window - 1:] >= level * target)
    return float(hit[0] + window) if len(hit) else float("nan")


def episodes_to_level(scaled_reward, level: float = FIXED_LEVEL, window: int = WINDOW) -> float:
    """Episodes until the ``window``-episode moving average of the scaled reward first reaches the fixed
    ``level`` (NaN if never): success, and a sensitivity check of the plateau-relative rule above."""
    ma = moving_average(scaled_reward, window)
    hit = np.flatnonzero(ma[window - 1:] >= level)
    return float(hit[0] + window) if len(hit) else float("nan")


# ------------------------------------------------------------------------------------ performance

def performance(spec: RunSpec, actor: a3c.Actor, start: dict | None = None, seed: int = 0,
                vehicle: str | None = None) -> pd.DataFrame:
    """One deterministic episode of ``actor`` on ``spec``'s env (or the same path on ``vehicle``, for
    zero-shot transfer) from :data:`PERFORMANCE_START`; per-step log with time ``t_s`` and ``e_m``."""
    if vehicle is not None and vehicle != spec.vehicle:
        spec = dataclasses.replace(spec, vehicle=vehicle, init_from=None)
    start = PERFORMANCE_START[spec.vehicle] if start is None else start
    log = a3c.evaluate(actor, spec.env_id, spec.env_kwargs, n_episodes=1, seed=seed, reset_options=start)
    dt = 0.1 if spec.vehicle == "car" else spec.dt
    log.insert(2, "t_s", (log.step + 1) * dt)
    log["e_m"] = log.e
    if spec.vehicle == "car":
        log["command_rad"], log["actual_rad"] = log.steer_command, log.steer
        log["x_m"], log["y_m"], log["psi_rad"] = log.pose_0, log.pose_1, log.pose_2
    else:
        log["command_rad"], log["actual_rad"] = log.ui, log.rudder
        log["x_m"], log["y_m"], log["psi_rad"] = log.state_3, log.state_4, log.state_5
    return log


def performance_metrics(log: pd.DataFrame, spec: RunSpec, n_path_points: int | None = None) -> dict:
    """Settled tracking and steering statistics of one performance episode.

    ``settled``: the second half of the episode. ``e_*_net`` are in network units (ship: e / 200).
    ``chatter``: mean |a_t - a_{t-1}| of the normalised command; ``actual_chatter`` the same of the actual
    steering (rudder) divided by its limit (30 deg car, 40 deg ship). ``total_turn_deg``: |net heading change|
    over the episode; with ``path_progress`` (final closest path index / last index) it detects circling."""
    half = log.iloc[len(log) // 2:]
    a = log.action_0.to_numpy()
    psi = np.unwrap(log.psi_rad.to_numpy())
    out = {
        "settled_mean_abs_e_m": float(half.e_m.abs().mean()),
        "settled_max_abs_e_m": float(half.e_m.abs().max()),
        "max_abs_e_m": float(log.e_m.abs().max()),
        "mean_abs_command": float(np.abs(a).mean()),
        "chatter": float(np.abs(np.diff(a, prepend=0.0)).mean()),
        "share_full_command": float((np.abs(a) > 0.95).mean()),
        "mean_abs_actual_rad": float(log.actual_rad.abs().mean()),
        "actual_chatter": float(np.abs(np.diff(log.actual_rad.to_numpy() / STEER_LIMIT[spec.vehicle],
                                               prepend=0.0)).mean()),
        "total_turn_deg": float(abs(math.degrees(psi[-1] - psi[0]))),
        "episode_reward": float(log.reward.sum()),
    }
    out["settled_mean_abs_e_net"] = out["settled_mean_abs_e_m"] / spec.e_scale
    out["settled_max_abs_e_net"] = out["settled_max_abs_e_m"] / spec.e_scale
    if n_path_points is not None:
        out["path_progress"] = float(log["index"].iloc[-1] / (n_path_points - 1))
    return out


def path_of(spec: RunSpec):
    """The path ``spec``'s env follows (metres)."""
    env = a3c.make_env(spec.env_id, spec.env_kwargs)
    path = env.unwrapped.path
    env.close()
    return path


def training_row(spec: RunSpec, records: pd.DataFrame, target: float | None = None) -> dict:
    """Summary of one run's curve: plateau and episodes to converge, the collapse flag and success
    (module docstring); and its wall clock (:data:`TIMING_COLUMNS`, which :func:`split_timing` moves out
    of result tables): elapsed seconds to converge and in all, mean seconds per worker step, :func:`cpu_share`."""
    scaled = records.scaled_reward.to_numpy()
    own = plateau(scaled)
    episodes = convergence_episode(scaled, own if target is None else target)
    wall = float(records.elapsed_s.iloc[int(episodes) - 1]) if np.isfinite(episodes) else float("nan")
    return {"run": spec.name, "vehicle": spec.vehicle, "path": spec.path,
            "dt_s": 0.1 if spec.vehicle == "car" else spec.dt, "reward": spec.reward, "width": spec.width,
            "beta": spec.beta, "init_from": spec.init_from or "", "seed": int(records.seed.iloc[0]),
            "episodes": len(records), "first_50": float(scaled[:WINDOW].mean()), "plateau": own,
            "target": own if target is None else target, "episodes_to_converge": episodes,
            "reaches_level": bool(np.isfinite(episodes_to_level(scaled))),
            "final_share_saturated": diagnostics.final_share_saturated(records),
            "collapsed": diagnostics.collapsed(records), "profile": spec.profile,
            "elapsed_to_converge_s": wall, "elapsed_s": float(records.elapsed_s.iloc[-1]),
            "step_s": float(records.step_s.mean()), "cpu_share": cpu_share(records),
            "n_workers": int(records.worker.nunique())}


# ------------------------------------------------------------------------------------------ timing

def timing_run(vehicle: str, n_workers: int, episodes: int, seed: int = 0) -> pd.DataFrame:
    """A short from-scratch A3C run on the straight path, for the per-step timing of Table 2."""
    spec = RunSpec(f"timing_{vehicle}", vehicle)
    result = a3c.train(config_for(spec, seed, n_workers, episodes))
    return result.episodes.assign(model=VEHICLE_NAMES[vehicle], threads=n_workers)


def table2(records: pd.DataFrame) -> pd.DataFrame:
    """Table 2 from episode records with ``model`` and ``threads`` columns: mean and sd over episodes of
    the per-step times; ``cpu_share`` = CPU time / wall time of a worker (1: it had a core to itself)."""
    s = a3c.timing_summary(records, by=["model", "threads"])
    names = {"step_s": "total", "algorithm_s": "algorithm", "simulation_s": "simulation", "action_s": "action",
             "sensors_s": "sensors", "env_s": "env_total"}
    table = s[["model", "threads"]].copy()
    for col, name in names.items():
        table[f"{name}_s"] = s[f"{col}_mean"]
        table[f"{name}_sd"] = s[f"{col}_std"]
    table["cpu_share"] = s.cpu_s_mean / s.step_s_mean
    table["episodes"] = records.groupby(["model", "threads"]).size().to_numpy()
    return table.sort_values(["model", "threads"], ascending=[False, False]).reset_index(drop=True)


def paper_table(name: str) -> pd.DataFrame:
    """A published table of R3 as the project stores it (``data/paper_values/<name>.csv``)."""
    return pd.read_csv(PROJECT_ROOT / "data/paper_values" / f"{name}.csv")


def transfer_timing(car: pd.DataFrame, ship: pd.DataFrame, finetune: pd.DataFrame, step_cost: dict,
                    paper: pd.DataFrame) -> pd.DataFrame:
    """Section 5.5's computation from our runs. ``car``/``ship``/``finetune``: rows of
    :func:`training_row` (one per seed, wall-clock columns included); ``step_cost``: seconds per worker
    step of each vehicle with the runs' worker count (Table 2, measured side by side); ``paper``:
    ``r3_transfer_learning_timing``.

    Only healthy runs (``collapsed`` false) enter: a collapsed run's "episodes to converge" measures
    how fast it reached its own low plateau. ``runs_used`` names the seeds used out of those given.
    Per scenario: episodes to converge (mean over the healthy seeds), steps per worker (episodes x 300 / workers),
    times ``step_cost`` = ``total_time_s`` (the report's formula, with its Table 2 per-step cost); the
    measured elapsed seconds of our runs until convergence (``measured_s``, mean over seeds; on a shared
    machine it includes the contention, see ``cpu_share`` of the ``*_training_timing`` tables); and
    ``paper_priced_total_s``: our episode counts priced at the report's per-step cost and thread count."""
    price = {"car": paper.iloc[0], "ship": paper.iloc[1]}   # rows: Manta from scratch, Mariner from scratch
    ship_s_per_step = price["ship"].total_time_s / (price["ship"].episodes * STEPS_PER_EPISODE / 8)
    paper_cost = {"car": (price["car"].threads, price["car"].seconds_per_step), "ship": (8, ship_s_per_step)}
    rows = []
    for scenario, vehicle, given in ((paper.scenario[0], "car", car), (paper.scenario[1], "ship", ship),
                                     (paper.scenario[2], "car", finetune)):
        df = given[~given.collapsed.astype(bool)]
        used = ", ".join(str(s) for s in df.seed) or "none"
        episodes = float(df.episodes_to_converge.mean()) if len(df) else float("nan")
        workers = int(given.n_workers.iloc[0])
        threads, cost = paper_cost[vehicle]
        steps_per_thread = episodes * STEPS_PER_EPISODE / workers
        rows.append({"scenario": scenario, "vehicle": VEHICLE_NAMES[vehicle], "episodes": episodes,
                     "episodes_sd": float(df.episodes_to_converge.std(ddof=1)) if len(df) > 1 else float("nan"),
                     "n_seeds": len(df), "runs_used": f"healthy seeds {used} of {len(given)}",
                     "steps_per_episode": STEPS_PER_EPISODE, "threads": workers,
                     "steps_per_thread": steps_per_thread, "seconds_per_step": float(step_cost[vehicle]),
                     "total_time_s": steps_per_thread * float(step_cost[vehicle]),
                     "measured_s": float(df.elapsed_to_converge_s.mean()) if len(df) else float("nan"),
                     "paper_priced_total_s": episodes * STEPS_PER_EPISODE / threads * cost})
    total = {k: rows[1][k] + rows[2][k] for k in ("total_time_s", "measured_s", "paper_priced_total_s")}
    rows.append({"scenario": paper.scenario[3], "vehicle": "Mariner then Manta", **total})
    rows[-1]["runs_used"] = f"{rows[1]['runs_used']} (ship); {rows[2]['runs_used']} (fine-tune)"
    cols = ["scenario", "vehicle", "episodes", "episodes_sd", "n_seeds", "runs_used", "steps_per_episode", "threads",
            "steps_per_thread", "seconds_per_step", "total_time_s", "measured_s", "paper_priced_total_s"]
    return pd.DataFrame(rows)[cols]


def speedups(timing: pd.DataFrame) -> dict:
    """Car-from-scratch time over the transfer total, for each way of counting time."""
    scratch, total = timing.iloc[0], timing.iloc[3]
    return {f"transfer_speedup_{k}": float(scratch[col] / total[col])
            for k, col in (("formula", "total_time_s"), ("measured", "measured_s"),
                           ("paper_priced", "paper_priced_total_s"))}
