"""R1 fidelity, the LQR side of issue 12: a one-factor-at-a-time ablation of the cartpole protocol and the
protocol table (notebook ``r1/50_cartpole_ablation``).

Our R1 cartpole numbers are far from the report's (LQR test / train: report 0.95, ours about 24). Each
variant below changes ONE protocol choice from today's (``r1/20`` datasets, ``r1/30`` models), except the
last, which takes every anchor choice the LQR side allows. Every variant goes through the same code as
``r1/20`` and ``r1/30``: new LQR datasets come from
:func:`~reprolib.experiments.r1_cartpole_trajectories.generate` (with its gain-range parameters), models
from :func:`~reprolib.models.trajectory.train_trajectory` with a :class:`~reprolib.models.trajectory.TrajectoryConfig`,
evaluations from :func:`~reprolib.experiments.r1_cartpole_models.evaluation` (eq. 21 on states min-max
normalised with the training set) and seed summaries from :func:`~reprolib.experiments.r1_cartpole_models.summary`
(percentile bootstrap over the model seeds, :func:`~reprolib.analysis.prediction_metrics.bootstrap_ci`).

Variants (:func:`variants`; "today" is retrained here with the stage's model seeds, the seeds r1/30 uses):

- ``today``: r1/20's LQR data (gain factors U(0.5, 1.5), our choice), (s_0, t) -> s_t, 3 x 250 ReLU,
  batch 256, lr 1e-3, ``trajectory_epochs`` epochs;
- ``gains_stable`` / ``gains_chaotic``: new LQR training AND test sets with gain factors U(1, 1.5) (the anchor's
  default branch) / U(0, 0.75) (its "chaotic" mode); r1/20's seed, so the initial states and the underlying
  uniform draws are the same as today's (only the stability rejections differ);
- ``all_pairs``: training samples from all pairs (s_i, j - i, theta) -> s_j, 5 % kept, at most
  ``all_pairs_samples`` (about 50k) -- r1/30's all-pairs variant with the anchor's cap;
- ``anchor_recipe``: the pinned anchor recipe (:data:`ANCHOR`: all pairs, 5 % kept, at most 50k of which
  80 % are trained on, batch 32, lr 4e-4, 50 epochs);
- ``more_trajectories``: ``n_train_more`` (paper 1000) training trajectories, test set unchanged (r1/20's seed
  and stream: the first draws are today's);
- ``test_s0_from_train`` / ``test_gains_from_train``: today's models, a test set whose trajectories start
  from the TRAINING set's initial states (with today's test gains) / use the training set's gains (from
  today's test initial states) -- the overlap hypothesis;
- ``no_policy_scaled``: today's models, Table 3's no-policy input as zero in SCALED space (the training
  midpoint) instead of raw zero (today);
- ``eq21_mean_steps`` / ``eq21_mean_steps_dims``: today's predictions, the per-step MSE averaged (not summed)
  over the 250 steps, and also averaged (not summed) over the 4 state dimensions;
- ``anchor_all``: gains U(1, 1.5) + the anchor recipe (all pairs, its cap and optimiser).

Metrics: ``<variant>__<name>`` for every name the R1 cartpole claims' rules read from ``r1/30``'s metrics
file. The LQR names (:data:`MEASURED`) are measured here; the others (NN policies, one-step model, ensemble)
are r1/30's values, carried over unchanged (or, for the eq. 21 readings, rescaled by the same factor when
they are MSEs): :func:`metric_sources` says which.

The NN side (:func:`build_nn_anchor_datasets`, :func:`nn_anchor_metrics`; variant ``nn_anchor``): new NN-policy
datasets for depths 0, 1 and 5 with the anchor code's policy class and search (``policies.nn.cartpole_policy``
``"nn_anchor"``: ReLU, force = 10 N x clip(output, -1, 1); ``policies.cmaes.ANCHOR_SEARCH``: full pycma from
sigma0 = 1, its default population and ``tolfun`` 1, on the plain eq. 17 cost), capped at ``nn_anchor_maxfevals``
rollouts per search (paper profile: 3200, our searches' budget; uncapped pycma runs about 1e6 iterations per
search, :data:`NN_SEARCH_COST`), same sizes, seeds stream 2 and 100 s stability filter as r1/20; today's model
recipe. Measured: the NN names of Tables 2-3 for these depths (:data:`NN_MEASURED`); the depth trend over the
three depths; the rest carried over from r1/30.

Cost at paper scale, measured on 2026-12-16 on the 2 shared cores: 33 min (the LQR side 18 min, its model fits
executor tasks, :mod:`reprolib.pipeline.executor`; the nn_anchor searches 14 min, CMA-ES chunks resumable from
``data/.partial/r1_ablation``; estimate in ``params.yaml``).
"""
from __future__ import annotations

import dataclasses
import inspect
import json
import math
import re
import shutil
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import pandas as pd
from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt

from ..analysis.prediction_metrics import STATE_DIM, bootstrap_ci, fit_minmax, zeros_baseline
from ..envs.cartpole import CartPoleEnv, CartPoleParams, linearize, rollout
from ..models.trajectory import TrajectoryConfig, predict, train_trajectory, training_samples
from ..pipeline.executor import run_tasks
from ..pipeline.params import notebook_params
from ..pipeline.provenance import PROJECT_ROOT
from ..policies import cmaes
from ..policies.cmaes import trajectory_cost
from ..policies.lqr import lqr_gain
from ..policies.nn import DEPTHS, n_params
from ..policies.trajectories import dataset_policy, long_run_stable, validate_dataset
from .r1_cartpole_models import HORIZON, evaluation, summary, trajectory_variance
from .r1_cartpole_trajectories import PARTIAL, CartpoleTrajectoriesParams, TooFewStable, generate, load_split, select

DATA_DIR = "data/r1/ablation"
PROTOCOL_CSV = "data/r1_protocol.csv"
R1_30_METRICS = "reports/metrics/r1_30_cartpole_models.json"
MAX_ROUNDS = 60            # stability-rejection rounds of generate(): U(0, 0.75) keeps only ~23 % of its draws
PAIR_FRACTION = 0.05       # the anchor's filter_rate 0.95 (and r1/30's all-pairs variant)

ANCHOR_REPO = "natolambert/continuousprediction"
#: The anchor files we follow, each at the commit whose stored version we read (the index holds a few
#: versions per file, not one commit holding all of them).
ANCHOR = {
    "data": ("cartpole_lqr.py", "6450e5ba2649d75c5cac8ca5149dddebe26015e2",
             "collect_data_lqr: K* x F element-wise; F = .5 rand + 1 (default branch), .75 rand (chaotic), "
             "1.5 rand - .75 (unstable); env.seed(s + i), s = randint(0, 100) per call; redraw while the run fails"),
    "env": ("envs/cartpole.py", "0a2c1efe86b759a771f396fe6b3eb25029a17315",
            "gym CartPole: half-length 0.5, Euler, force 10 N x action in [-1, 1], reset x, theta ~ U(-1, 1)"),
    "env_config": ("conf/envs/cartpole.yaml", "072b50710c9b788eafac1a4f5641d3fb4bfa1fac",
                   "num_trials 100, trial_timesteps 200, data_mode chaotic, t_range 200, scalers"),
    "recipe": ("conf/models/t.yaml", "6d9288241553c8707237f500edf91e36b92efecb",
               "hid_width 250, hid_depth 2 (3 hidden layers), filter_rate 0.95, epochs 50, batch 32, lr 4e-4, "
               "split 0.8, max_size 50000, Adam"),
    "training": ("dynamics_model.py", "0018fc069a0c4cb41172d77f6a5d90badae2bda0",
                 "Net: ReLU MLP; optimize: scalers fitted, random.sample(max_size), first 80 % trained, MSELoss, Adam"),
    "policy": ("policy.py", "1861a6b4bd5a06407b58d9fc01ededa527cab385",
               "NN: ReLU hidden layers, linear output clipped to [-1, 1]; LQR via control.lqr, actionBounds"),
    "cmaes": ("nn_policy.py", "1861a6b4bd5a06407b58d9fc01ededa527cab385",
              "cmaes_opt: cma.CMAEvolutionStrategy(num_params * [0], 1, tolfun=1).optimize (to convergence)"),
}
#: Other stored versions of the recipe file (not followed): they differ in epochs, batch, lr and the cap.
ANCHOR_OTHER_RECIPES = {
    "1738a3ad4230427c17d6582322a1e8485c8396df": "epochs 20, batch 32, lr 5e-4, max_size 50000 (its filter_rate line "
                                                "is mis-indented: the file does not parse as YAML)",
    "03d1bbd38a72aed252b45ace0ba41fa6ee667eb6": "epochs 3, batch 128, lr 0.01, no filter_rate, no max_size",
}
ANCHOR_GAINS = {"stable": (1.0, 1.5), "chaotic": (0.0, 0.75)}   # cartpole_lqr.py's default and "chaotic" branches
ANCHOR_RECIPE = {"epochs": 50, "batch_size": 32, "lr": 4e-4, "max_size": 50_000, "split": 0.8}
NN_SEARCH_COST = ("variant nn_anchor: depths 0, 1, 5 with a maxfevals cap per search (paper profile 3200, our searches' "
                  "budget; r1/20 spent 512 s on its 100 + 100 searches of each of these depths at that budget); "
                  "uncapped pycma would run about 1e6 iterations per search, about a month here")
NN_ANCHOR_DEPTHS = (0, 1, 5)
NN_ANCHOR_STREAM = 2        # r1_cartpole_trajectories.class_seed stream (0: r1/20's datasets, 1: r1/40's)
#: Draws per needed trajectory before an nn_anchor depth is recorded as unbuildable: a split whose stable share
#: stays under 1 / 4 of its draws (measured at the 3200 cap, 16 searches each: depths 0 and 1 about 0.69, depth 5
#: 0 of 16) costs 4 x n searches, not MAX_ROUNDS rounds (the failed first run: 60 rounds of depth 5, nothing kept).
NN_ANCHOR_MAX_DRAWS = 4
#: The NN names measured by the nn_anchor variant (the others are r1/30's, carried over).
NN_MEASURED = tuple(f"mse_traj_nn_d{d}_{s}" for d in NN_ANCHOR_DEPTHS for s in ("test", "train")) + tuple(
    f"zero_theta_ratio_nn_d{d}" for d in NN_ANCHOR_DEPTHS) + ("min_nn_test_over_train", "mse_test_depth_spearman")

#: The names measured here for every variant (the LQR side of r1/30's metrics); all others are r1/30's.
MEASURED = ("mse_traj_lqr_test", "mse_traj_lqr_train", "lqr_test_over_train", "zero_theta_ratio_lqr",
            "zeros_baseline_lqr_test", "trajectory_variance_lqr", "trajectory_variance_spearman")
#: r1/30 names that are eq. 21 MSEs (rescaled with the reading); the others are ratios, counts, correlations
MSE_NAME = re.compile(r"^(mse_(one_step|traj)_\w+|zeros_baseline_\w+|ensemble_mse|ensemble_member_mse_mean)$")
#: eq. 21 readings -> divisor of the sum over the 250 steps of the squared-norm per-step MSE
READINGS = {"sum": 1, "mean_steps": HORIZON, "mean_steps_dims": HORIZON * STATE_DIM}
CI = ("ci_low", "ci_high")


@notebook_params
class CartpoleAblationParams:
    seed: NonNegativeInt = 0            # model seeds seed, seed + 1, ... (as r1/30)
    n_seeds: Annotated[int, Field(ge=3)] = 3   # trained models per variant (at least 3)
    trajectory_epochs: PositiveInt = 3  # today's recipe (r1/30's trajectory_epochs; paper 30)
    n_train_more: PositiveInt = 80      # training trajectories of the more_trajectories variant (paper 1000)
    all_pairs_samples: PositiveInt = 50_000   # cap of the all_pairs variant's samples
    anchor_epochs: PositiveInt = 2      # the pinned anchor recipe: 50
    anchor_batch_size: PositiveInt = 32
    anchor_lr: PositiveFloat = 4e-4
    anchor_samples: PositiveInt = 40_000      # its max_size 50000 x split 0.8
    n_boot: PositiveInt = 1000          # bootstrap resamples of every CI over the model seeds
    nn_anchor_maxfevals: PositiveInt = 800   # rollouts per anchor-style NN search (paper profile: 3200, our budget)
    output_root: str = "scratch"        # where r1/20 and r1/30 wrote; "." in the DVC stage


@dataclasses.dataclass(frozen=True)
class Variant:
    """One row of the ablation: which training set, test set, recipe, no-policy input and eq. 21 reading."""
    name: str
    factor: str                 # the protocol choice varied (a ``choice`` of data/r1_protocol.csv)
    change: str                 # what differs from today's protocol
    train: str = "today"        # training set: today | gains_stable | gains_chaotic | more
    test: str = "today"         # test set: today | gains_stable | gains_chaotic | s0_from_train | gains_from_train
    recipe: str = "today"       # today | all_pairs | anchor
    zero_in: str = "raw"        # Table 3's no-policy input: raw zero | scaled zero
    reading: str = "sum"        # eq. 21 over the steps and dimensions: a key of READINGS

    @property
    def model_key(self) -> tuple[str, str]:
        return self.train, self.recipe


def variants(params: CartpoleAblationParams) -> tuple[Variant, ...]:
    p = params
    lo, hi = ANCHOR_GAINS["stable"]
    clo, chi = ANCHOR_GAINS["chaotic"]
    anchor = (f"the pinned anchor recipe: all pairs, {PAIR_FRACTION:.0%} kept, at most {p.anchor_samples} trained "
              f"samples, batch {p.anchor_batch_size}, lr {p.anchor_lr:g}, {p.anchor_epochs} epochs")
    return (
        Variant("today", "(baseline)", "today's protocol, retrained with this stage's model seeds"),
        Variant("gains_stable", "LQR gain scheme", f"gain factors U({lo:g}, {hi:g}) (anchor default branch), new "
                "training and test sets", train="gains_stable", test="gains_stable"),
        Variant("gains_chaotic", "LQR gain scheme", f"gain factors U({clo:g}, {chi:g}) (anchor 'chaotic' mode), new "
                "training and test sets (stable draws only)", train="gains_chaotic", test="gains_chaotic"),
        Variant("all_pairs", "training pairs", f"all pairs (s_i, j - i, theta) -> s_j, {PAIR_FRACTION:.0%} kept, at most "
                f"{p.all_pairs_samples} samples; today's optimiser", recipe="all_pairs"),
        Variant("anchor_recipe", "epochs, batch, lr", anchor, recipe="anchor"),
        Variant("more_trajectories", "trajectories and horizon", f"{p.n_train_more} training trajectories (test set "
                "unchanged)", train="more"),
        Variant("test_s0_from_train", "train/test overlap", "test set: today's test gains started from the training "
                "set's initial states (today's models)", test="s0_from_train"),
        Variant("test_gains_from_train", "train/test overlap", "test set: the training set's gains started from today's "
                "test initial states (today's models)", test="gains_from_train"),
        Variant("no_policy_scaled", "no-policy reading", "no-policy input: scaled theta = 0 (training midpoint) instead "
                "of raw theta = 0 (today's models)", zero_in="scaled"),
        Variant("eq21_mean_steps", "eq. 21 over steps", "per-step MSE averaged over the 250 steps instead of summed "
                "(today's predictions)", reading="mean_steps"),
        Variant("eq21_mean_steps_dims", "eq. 21 over state dimensions", "averaged over the 250 steps and over the 4 "
                "state dimensions instead of summed (today's predictions)", reading="mean_steps_dims"),
        Variant("anchor_all", "every anchor choice", f"gain factors U({lo:g}, {hi:g}) + {anchor}",
                train="gains_stable", test="gains_stable", recipe="anchor"),
    )


def recipes(params: CartpoleAblationParams) -> dict[str, TrajectoryConfig]:
    """The training recipes of the variants (all on the same code path, r1/30's :class:`TrajectoryConfig`)."""
    return {
        "today": TrajectoryConfig(epochs=params.trajectory_epochs),
        "all_pairs": TrajectoryConfig(epochs=params.trajectory_epochs, all_pairs=True, pair_fraction=PAIR_FRACTION,
                                      max_samples=params.all_pairs_samples),
        "anchor": TrajectoryConfig(epochs=params.anchor_epochs, batch_size=params.anchor_batch_size, lr=params.anchor_lr,
                                   all_pairs=True, pair_fraction=PAIR_FRACTION, max_samples=params.anchor_samples),
    }


# ------------------------------------------------------------------------------------------------ inputs

def read_json(path: Path | str) -> dict:
    """A metrics file (non-finite numbers are stored as strings, see ``artifacts.write_json``)."""
    values = json.loads(Path(path).read_text())
    return {k: float(v) if v in ("inf", "-inf", "nan") else v for k, v in values.items()}


def provenance_params(path: Path | str) -> dict:
    """The parameters recorded beside an artifact (``<file>.prov.json``), or {} if there is no record."""
    prov = Path(str(path) + ".prov.json")
    return json.loads(prov.read_text()).get("parameters", {}) if prov.exists() else {}


def r1_20_params(root: Path | str, today: dict) -> CartpoleTrajectoriesParams:
    """r1/20's parameters as recorded with its LQR training set (defaults where the record lacks one: a
    dataset written before ``lqr_gain_low`` / ``lqr_gain_high`` existed used the defaults), with the sizes of
    the datasets it wrote."""
    recorded = provenance_params(Path(root) / "data/r1/trajectories/lqr_train.npz")
    fields = {f.name for f in dataclasses.fields(CartpoleTrajectoriesParams)}
    known = {k: v for k, v in recorded.items() if k in fields and k != "output_root"}
    known.update(n_train=len(today["train"]["theta"]), n_test=len(today["test"]["theta"]), output_root=str(root))
    return CartpoleTrajectoriesParams(**known)


def gain_factors(ds: dict, params: CartPoleParams = CartPoleParams()) -> np.ndarray:
    """The element-wise factors ``theta / K*`` of an LQR dataset ``(n, 4)``."""
    return np.asarray(ds["theta"]) / lqr_gain(*linearize(params))[0]


# -------------------------------------------------------------------------------------------- datasets

def lqr_dataset(theta, initial_states, seed: int, horizon: int = HORIZON) -> dict:
    """LQR trajectories ``u = -K_k s`` for given gains and initial states (one batched rollout, the dataset
    schema of :mod:`reprolib.policies.trajectories`)."""
    theta, s0 = np.asarray(theta, dtype=float), np.asarray(initial_states, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        states, actions = rollout(s0, dataset_policy({"policy": "lqr", "theta": theta, "depth": -1}), horizon)
    ds = {"theta": theta, "initial_states": s0, "states": states, "actions": actions,
          "cost": trajectory_cost(states, actions, "lqr_cost"), "policy": "lqr", "depth": -1, "seed": int(seed)}
    validate_dataset(ds)
    return ds


OVERLAP = {"s0_from_train": "initial_states", "gains_from_train": "theta"}


def overlap_test_set(train: dict, test: dict, reuse: str) -> dict:
    """Today's test set with one component taken from the training set: ``reuse="initial_states"`` starts the
    test gains from the training set's initial states, ``reuse="theta"`` runs the training set's gains from
    the test initial states (pair k uses training trajectory ``k mod n_train``). Asymptotically stable
    trajectories only (100 s re-roll, as every dataset of r1/20)."""
    if reuse not in OVERLAP.values():
        raise ValueError(f"reuse must be one of {', '.join(OVERLAP.values())}, got {reuse!r}")
    idx = np.arange(len(test["theta"])) % len(train["theta"])
    s0 = train["initial_states"][idx] if reuse == "initial_states" else test["initial_states"]
    theta = train["theta"][idx] if reuse == "theta" else test["theta"]
    ds = lqr_dataset(theta, s0, test["seed"], test["states"].shape[1] - 1)
    return select(ds, long_run_stable(ds))


def build_datasets(params: CartpoleAblationParams, root: Path | str, save=None) -> tuple[dict, dict, dict]:
    """Every training and test set the variants use: ``(train_sets, test_sets, seconds)``.

    ``today``: r1/20's LQR datasets; gain variants and ``more``: :func:`generate` with r1/20's parameters and
    the gain range / training size changed; overlap sets: :func:`overlap_test_set`. ``save(relative_path, ds)``
    stores each new dataset under ``data/r1/ablation/``. ``seconds`` holds the generation time per dataset key.
    """
    today = {split: load_split(root, "lqr", split) for split in ("train", "test")}
    base = r1_20_params(root, today)
    train_sets, test_sets, seconds = {"today": today["train"]}, {"today": today["test"]}, {}
    for key, (lo, hi) in (("gains_stable", ANCHOR_GAINS["stable"]), ("gains_chaotic", ANCHOR_GAINS["chaotic"])):
        gen = dataclasses.replace(base, lqr_gain_low=lo, lqr_gain_high=hi)
        start = time.perf_counter()
        train_sets[key], _, _ = generate(gen, "lqr", "train", max_rounds=MAX_ROUNDS)
        test_sets[key], _, _ = generate(gen, "lqr", "test", max_rounds=MAX_ROUNDS)
        seconds[key] = time.perf_counter() - start
    start = time.perf_counter()
    train_sets["more"], _, _ = generate(dataclasses.replace(base, n_train=params.n_train_more), "lqr", "train",
                                        max_rounds=MAX_ROUNDS)
    seconds["more"] = time.perf_counter() - start
    for key, reuse in OVERLAP.items():
        start = time.perf_counter()
        test_sets[key] = overlap_test_set(today["train"], today["test"], reuse)
        seconds[key] = time.perf_counter() - start
    if save is not None:
        for kind, sets in (("train", train_sets), ("test", test_sets)):
            for key, ds in sets.items():
                if key != "today":
                    save(f"{DATA_DIR}/lqr_{key}_{kind}.npz", ds)
    return train_sets, test_sets, seconds


def nn_anchor_search(params: CartpoleAblationParams) -> dict:
    """The anchor-style searches' settings (``generate``'s ``search``): class, plain eq. 17 cost, the cap."""
    return {"policy": "nn_anchor", "objective": "lqr_cost", "cma_options": {"maxfevals": params.nn_anchor_maxfevals}}


def build_nn_anchor_datasets(params: CartpoleAblationParams, root: Path | str, save=None) -> tuple[dict, dict]:
    """The nn_anchor variant's datasets ``{depth: {split: ds}}`` (module docstring) and a record: generation
    seconds (keys ``nn_anchor_d<depth>``), the stable share of the draws (``share_stable_drawn_d<depth>_<split>``,
    100 s re-roll as r1/20), the draws (``n_drawn_d<depth>_<split>``) and ``buildable_d<depth>`` (1 or 0).

    A depth is *unbuildable* when a split finds fewer than ``n`` stable trajectories in
    :data:`NN_ANCHOR_MAX_DRAWS` x ``n`` draws (:class:`TooFewStable`): its share is recorded, its other split is
    not drawn, and it is left out of ``sets`` (no model, NaN metrics) -- a measured outcome, not a failure.
    ``save(relative_path, ds)`` stores each built dataset under ``data/r1/ablation/``. Resumable: completed
    CMA-ES chunks are kept under ``<root>/data/.partial/r1_ablation/`` until :func:`clear_partial`.
    """
    today = {split: load_split(root, "lqr", split) for split in ("train", "test")}
    base = r1_20_params(root, today)
    sets, record = {}, {}
    for depth in NN_ANCHOR_DEPTHS:
        start = time.perf_counter()
        built = {}
        for split in ("train", "test"):
            n = base.n_train if split == "train" else base.n_test
            try:
                built[split], _, draws = generate(
                    base, f"nn_d{depth}", split, NN_ANCHOR_STREAM, max_rounds=MAX_ROUNDS, search=nn_anchor_search(params),
                    cache_dir=partial_dir(root) / f"nn_anchor_d{depth}_{split}", max_draws=NN_ANCHOR_MAX_DRAWS * n)
            except TooFewStable as short:
                draws = short.draws
            record[f"share_stable_drawn_d{depth}_{split}"] = draws.stable / draws.drawn
            record[f"n_drawn_d{depth}_{split}"] = draws.drawn
            if split not in built:
                break
        record[f"buildable_d{depth}"] = int(len(built) == 2)
        record[f"nn_anchor_d{depth}"] = time.perf_counter() - start
        if len(built) == 2:
            sets[depth] = built
            if save is not None:
                for split, ds in built.items():
                    save(f"{DATA_DIR}/nn_anchor_d{depth}_{split}.npz", ds)
    return sets, record


def partial_dir(root: Path | str) -> Path:
    """Where the nn_anchor searches keep their completed CMA-ES chunks (outside the stage's DVC outputs,
    which ``dvc repro`` deletes before a run; see ``r1_cartpole_trajectories.PARTIAL``)."""
    return Path(root) / PARTIAL / "r1_ablation"


def clear_partial(root: Path | str) -> None:
    """Remove the chunk cache once every output of the stage is written (the notebook's last step)."""
    shutil.rmtree(partial_dir(root), ignore_errors=True)


def today_reproduced(root: Path | str) -> bool:
    """Whether :func:`generate` with r1/20's recorded parameters rebuilds r1/20's LQR datasets exactly (so the
    gain variants, drawn with the same seeds, differ from today's in the gain range only)."""
    today = {split: load_split(root, "lqr", split) for split in ("train", "test")}
    base = r1_20_params(root, today)
    for split in ("train", "test"):
        ds, _, _ = generate(base, "lqr", split, max_rounds=MAX_ROUNDS)
        if not all(np.array_equal(ds[k], today[split][k]) for k in ("theta", "initial_states", "states")):
            return False
    return True


# ------------------------------------------------------------------------------------ training and evaluation

def fit_and_evaluate(train: dict, config: TrajectoryConfig, seed: int, evals: dict, scaler) -> dict:
    """Train one model (:func:`train_trajectory`) and evaluate it (:func:`evaluation`) on every entry of
    ``evals`` ``{name: (dataset, zero_in or None)}`` (None: the normal theta input; else the no-policy input).
    Returns the per-step MSEs ``mse_t``, the training sample count, and seconds of training and of each
    evaluation."""
    start = time.perf_counter()
    model = train_trajectory(train, config, seed)
    out = {"train_s": time.perf_counter() - start, "mse_t": {}, "eval_s": {}}
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))   # train_trajectory's sample stream
    out["n_samples"] = int(training_samples(train["states"], train["theta"], config, rng)[0].shape[0])
    for name, (ds, zero_in) in evals.items():
        start = time.perf_counter()
        T = ds["states"].shape[1] - 1
        pred = predict(model, ds["initial_states"], ds["theta"], T, zero_theta=zero_in is not None,
                       zero_in=zero_in or "raw")
        out["mse_t"][name] = evaluation(pred, ds["states"], scaler)["mse_t"]
        out["eval_s"][name] = time.perf_counter() - start
    return out


def eval_names(v: Variant) -> tuple[str, str, str]:
    """The evaluation names of a variant: test set, training set, no-policy test set."""
    return f"test:{v.test}", "train", f"zero_{v.zero_in}:{v.test}"


def run_models(params: CartpoleAblationParams, train_sets: dict, test_sets: dict, progress: bool = True) -> dict:
    """Train every (training set, recipe) the variants need once per model seed and evaluate it on what the
    variants sharing it read. Returns ``{model_key: [fit_and_evaluate result per seed]}`` (:func:`fit_all`)."""
    configs = recipes(params)
    seeds = [params.seed + k for k in range(params.n_seeds)]
    evals: dict[tuple, dict] = {}
    for v in variants(params):
        test, train, zero = eval_names(v)
        e = evals.setdefault(v.model_key, {"train": (train_sets[v.train], None)})
        e[test] = (test_sets[v.test], None)
        e[zero] = (test_sets[v.test], v.zero_in)
    args = {(key, seed): (train_sets[key[0]], configs[key[1]], seed, evals[key], fit_minmax(train_sets[key[0]]["states"]))
            for key in evals for seed in seeds}
    results = fit_all(args, "ablation models", progress)
    return {key: [results[(key, seed)] for seed in seeds] for key in evals}


def _fit_job(args: tuple) -> dict:
    """One executor task: :func:`fit_and_evaluate` on its argument tuple (top level, so workers can import it)."""
    return fit_and_evaluate(*args)


def fit_all(args: dict, desc: str, progress: bool = True) -> dict:
    """``{job: fit_and_evaluate(*args[job])}``, each job one task of :func:`reprolib.pipeline.executor.run_tasks`
    (the backend of ``$REPROLIB_EXECUTOR``; every model is seeded and single-threaded, so the results do not
    depend on the backend or the pool size)."""
    jobs = list(args)
    results = run_tasks(_fit_job, [args[j] for j in jobs], cpus_per_task=1, desc=desc, progress=progress)
    return dict(zip(jobs, results))


def run_nn_anchor_models(params: CartpoleAblationParams, sets: dict, progress: bool = True) -> dict:
    """Today's recipe on each nn_anchor training set, one model per seed, evaluated on the test set, the
    training set and the no-policy test set (raw theta = 0): ``{depth: [result per seed]}``."""
    config = recipes(params)["today"]
    seeds = [params.seed + k for k in range(params.n_seeds)]
    args = {(d, seed): (sets[d]["train"], config, seed, {"test": (sets[d]["test"], None), "train": (sets[d]["train"], None),
                                                       "zero_raw": (sets[d]["test"], "raw")},
                        fit_minmax(sets[d]["train"]["states"]))
            for d in sets for seed in seeds}
    results = fit_all(args, "anchor-style NN models", progress)
    return {d: [results[(d, seed)] for seed in seeds] for d in sets}


# --------------------------------------------------------------------------------------------- metrics

def reading_value(mse_t, reading: str) -> float:
    """Eq. 21's per-step MSE ``(T,)`` (squared norm: summed over the 4 dimensions) read as a table entry:
    ``sum`` over the steps, ``mean_steps`` (sum / T), ``mean_steps_dims`` (sum / (T * 4))."""
    mse_t = np.asarray(mse_t, dtype=float)
    if reading not in READINGS:
        raise ValueError(f"unknown reading {reading!r}; allowed: {', '.join(READINGS)}")
    return float(mse_t.sum() / {"sum": 1, "mean_steps": mse_t.size, "mean_steps_dims": mse_t.size * STATE_DIM}[reading])


def _summary(runs: list, reading: str, params: CartpoleAblationParams) -> dict:
    """r1/30's :func:`summary` (mean over seeds of the sum over steps, bootstrap CI over the seeds) in a reading."""
    s = summary([{"mse_t": m} for m in runs], params.n_boot, params.seed)
    scale = reading_value(np.ones(len(runs[0])), reading) / len(runs[0])   # 1, 1/T or 1/(4T)
    return {"value": s["mse"] * scale, "ci_low": s["ci_low"] * scale, "ci_high": s["ci_high"] * scale}


def _ratio(num: list, den: list, params: CartpoleAblationParams) -> dict:
    """Ratio of the seed means (as r1/30's metrics); CI: bootstrap of the per-seed ratios (paired seeds)."""
    a, b = np.array([m.sum() for m in num]), np.array([m.sum() for m in den])
    low, high = bootstrap_ci(a / b, params.n_boot, params.seed)
    return {"value": float(a.mean() / b.mean()), "ci_low": low, "ci_high": high}


def variant_metrics(v: Variant, runs: list[dict], train: dict, test: dict, r1_30: dict,
                    params: CartpoleAblationParams) -> dict:
    """The full metric set of one variant (un-prefixed names): :data:`MEASURED` and their CIs from ``runs``
    (one :func:`fit_and_evaluate` result per seed), every other r1/30 name carried over (MSEs rescaled to
    the variant's eq. 21 reading)."""
    import scipy.stats  # here, not at the top: ~0.5 s that the executor's workers, which never call it, skip

    test_name, train_name, zero_name = eval_names(v)
    t = [r["mse_t"][test_name] for r in runs]
    tr = [r["mse_t"][train_name] for r in runs]
    z = [r["mse_t"][zero_name] for r in runs]
    scaler = fit_minmax(train["states"])
    m = {}
    for name, stats in (("mse_traj_lqr_test", _summary(t, v.reading, params)),
                        ("mse_traj_lqr_train", _summary(tr, v.reading, params)),
                        ("mse_traj_lqr_test_no_policy", _summary(z, v.reading, params)),
                        ("lqr_test_over_train", _ratio(t, tr, params)),
                        ("zero_theta_ratio_lqr", _ratio(z, t, params))):
        m[name] = stats["value"]
        m.update({f"{name}_{c}": stats[c] for c in CI})
    m["zeros_baseline_lqr_test"] = reading_value(zeros_baseline(test["states"], scaler), v.reading)
    m["trajectory_variance_lqr"] = trajectory_variance({"lqr": {"train": train}}, {"lqr": scaler}, "lqr")
    nn_var = [r1_30[f"trajectory_variance_nn_d{d}"] for d in DEPTHS]
    m["trajectory_variance_spearman"] = float(scipy.stats.spearmanr([4] + [n_params(d) for d in DEPTHS],
                                                                    [m["trajectory_variance_lqr"]] + nn_var).statistic)
    m["n_train_lqr"], m["n_test_lqr"] = len(train["theta"]), len(test["theta"])
    m["n_train_samples"] = runs[0]["n_samples"]
    scale = READINGS[v.reading]
    for name, value in r1_30.items():
        if name not in m:
            m[name] = value / scale if MSE_NAME.match(name) and isinstance(value, (int, float)) else value
    return {k: float(val) for k, val in m.items()}


def nn_anchor_metrics(results: dict, r1_30: dict, params: CartpoleAblationParams) -> dict:
    """The nn_anchor variant's full metric set (un-prefixed names): :data:`NN_MEASURED` with CIs from
    ``results`` (:func:`run_nn_anchor_models`), every other r1/30 name carried over. An unbuildable depth
    (absent from ``results``) gets NaN for its measured names -- never r1/30's value under this variant's
    name; the depth summaries (min test / train, Spearman over depths) use the built depths, NaN below 2 / 3."""
    import scipy.stats  # here, not at the top: ~0.5 s that the executor's workers, which never call it, skip

    m = {}
    for d in NN_ANCHOR_DEPTHS:
        names = (f"mse_traj_nn_d{d}_test", f"mse_traj_nn_d{d}_train", f"zero_theta_ratio_nn_d{d}")
        if d not in results:
            m.update({f"{name}{suffix}": np.nan for name in names for suffix in ("",) + tuple(f"_{c}" for c in CI)})
            continue
        t, tr, z = ([r["mse_t"][k] for r in results[d]] for k in ("test", "train", "zero_raw"))
        for name, stats in zip(names, (_summary(t, "sum", params), _summary(tr, "sum", params), _ratio(z, t, params))):
            m[name] = stats["value"]
            m.update({f"{name}_{c}": stats[c] for c in CI})
    depths = [d for d in NN_ANCHOR_DEPTHS if d in results]
    ratios = [m[f"mse_traj_nn_d{d}_test"] / m[f"mse_traj_nn_d{d}_train"] for d in depths]
    m["min_nn_test_over_train"] = min(ratios) if len(depths) >= 2 else np.nan
    m["mse_test_depth_spearman"] = (float(scipy.stats.spearmanr(depths, [m[f"mse_traj_nn_d{d}_test"] for d in depths]).statistic)
                                    if len(depths) >= 3 else np.nan)
    for name, value in r1_30.items():
        m.setdefault(name, value)
    return {k: float(val) for k, val in m.items()}


def nn_anchor_table(metrics: dict, r1_30: dict, sets: dict, record: dict) -> pd.DataFrame:
    """Per depth: today's NN class (r1/30) beside the anchor-style class (measured here), test and training
    MSE (eq. 21 summed over the 250 steps, mean over seeds, CI over seeds), test / train, no-policy / normal.
    ``buildable`` 0: the anchor-style searches found too few stable policies (:func:`build_nn_anchor_datasets`);
    its draws and stable share are shown, its MSEs are empty."""
    rows = []
    for d in NN_ANCHOR_DEPTHS:
        rows.append({"policy_class": "today (tanh, unbounded force, sep-CMA-ES, eq. 17 + cost-to-go)", "depth": d,
                     "n_params": n_params(d), "source": "r1/30",
                     "mse_test": r1_30.get(f"mse_traj_nn_d{d}_test", np.nan), "mse_train": r1_30.get(f"mse_traj_nn_d{d}_train", np.nan),
                     "zero_theta_ratio": r1_30.get(f"zero_theta_ratio_nn_d{d}", np.nan)})
        g = lambda k: metrics[f"nn_anchor__{k}"]
        rows.append({"policy_class": "nn_anchor (ReLU, 10 N x clip, full CMA-ES, plain eq. 17)", "depth": d,
                     "n_params": n_params(d), "source": "measured here", "buildable": record[f"buildable_d{d}"],
                     "n_train": len(sets[d]["train"]["theta"]) if d in sets else 0,
                     "n_test": len(sets[d]["test"]["theta"]) if d in sets else 0,
                     **{f"{c}_{split}": record.get(f"{c}_d{d}_{split}", np.nan)
                        for c in ("n_drawn", "share_stable_drawn") for split in ("train", "test")},
                     "mse_test": g(f"mse_traj_nn_d{d}_test"), "mse_test_ci_low": g(f"mse_traj_nn_d{d}_test_ci_low"),
                     "mse_test_ci_high": g(f"mse_traj_nn_d{d}_test_ci_high"), "mse_train": g(f"mse_traj_nn_d{d}_train"),
                     "zero_theta_ratio": g(f"zero_theta_ratio_nn_d{d}")})
    table = pd.DataFrame(rows)
    table["test_over_train"] = table["mse_test"] / table["mse_train"]
    return table


def metric_sources(v: Variant, r1_30: dict) -> dict[str, str]:
    """Where each of a variant's rule names comes from: measured here, or r1/30's value carried over
    (rescaled for an eq. 21 reading other than the sum)."""
    scale = READINGS[v.reading]
    out = {}
    for name in r1_30:
        if name in MEASURED:
            out[name] = "measured here"
        elif MSE_NAME.match(name) and scale != 1:
            out[name] = f"carried over from r1/30, rescaled (/ {scale})"
        else:
            out[name] = "carried over from r1/30"
    return out


def all_metrics(params, results: dict, train_sets: dict, test_sets: dict, r1_30: dict) -> dict:
    """``<variant>__<name>`` for every variant and name (:func:`variant_metrics`)."""
    out = {}
    for v in variants(params):
        m = variant_metrics(v, results[v.model_key], train_sets[v.train], test_sets[v.test], r1_30, params)
        out.update({f"{v.name}__{k}": val for k, val in m.items()})
    return out


def rule_names(registry: pd.DataFrame, results: str = "r1_30_cartpole_models") -> set[str]:
    """The identifiers that the ``metric``, ``rule`` and ``partly_rule`` of the claims with ``results`` read."""
    names = set()
    for _, row in registry[registry["results"] == results].iterrows():
        for text in (row["metric"], row["rule"], row["partly_rule"]):
            names |= set(re.findall(r"(?<![\w.])[A-Za-z_]\w*", text or ""))   # not the e of 1e-6
    return names - {"abs", "min", "max", "log10", "isfinite", "and", "or", "not"}


# ---------------------------------------------------------------------------------------------- tables

TABLE_METRICS = ("mse_traj_lqr_test", "mse_traj_lqr_train", "lqr_test_over_train", "mse_traj_lqr_test_no_policy",
                 "zero_theta_ratio_lqr")


def ablation_table(params, metrics: dict, r1_30: dict) -> pd.DataFrame:
    """One row per variant: what changed, the LQR rows of Tables 1 and 3 with CIs, and what is carried over."""
    configs = recipes(params)
    rows = []
    for v in variants(params):
        g = lambda k: metrics[f"{v.name}__{k}"]
        sources = metric_sources(v, r1_30)
        carried = [n for n, s in sources.items() if s != "measured here"]
        rescaled = [n for n, s in sources.items() if "rescaled" in s]
        config = configs[v.recipe]
        steps = config.epochs * math.ceil(g("n_train_samples") / config.batch_size)
        row = {"variant": v.name, "factor": v.factor, "change": v.change,
               "models": "trained here" if v.name == "today" or v.model_key != ("today", "today") else "today's models",
               "eq21_reading": v.reading, "no_policy_input": v.zero_in, "n_train": int(g("n_train_lqr")),
               "n_test": int(g("n_test_lqr")), "n_seeds": params.n_seeds, "n_train_samples": int(g("n_train_samples")),
               "gradient_steps_per_model": steps}
        for name in TABLE_METRICS:
            row[name] = g(name)
            row.update({f"{name}_{c}": g(f"{name}_{c}") for c in CI})
        row["zeros_baseline_lqr_test"] = g("zeros_baseline_lqr_test")
        row["carried_over"] = (f"{len(carried)} names from r1/30 (NN-policy, one-step and ensemble metrics"
                               + (f"; {len(rescaled)} MSEs rescaled" if rescaled else "") + ")")
        rows.append(row)
    return pd.DataFrame(rows)


def sources_table(params, metrics: dict, r1_30: dict) -> pd.DataFrame:
    """Long form: every variant's every rule name, its value and where it comes from."""
    return pd.DataFrame([{"variant": v.name, "metric": name, "key": f"{v.name}__{name}",
                          "value": metrics[f"{v.name}__{name}"], "source": source}
                         for v in variants(params) for name, source in metric_sources(v, r1_30).items()])


def timing_table(params, results: dict, seconds: dict) -> pd.DataFrame:
    """Wall-clock cost per variant: generation of the datasets it introduced, training of the models it
    introduced (summed over seeds) and its own evaluations (s). A variant reusing another's data or models
    pays only what it adds."""
    seen_data, seen_models, rows = set(), set(), []
    for v in variants(params):
        data_s = 0.0
        for key in (v.train, v.test):
            if key in seconds and key not in seen_data:
                data_s += seconds[key]
                seen_data.add(key)
        runs = results[v.model_key]
        train_s = sum(r["train_s"] for r in runs) if v.model_key not in seen_models else 0.0
        seen_models.add(v.model_key)
        names = eval_names(v)
        eval_s = sum(r["eval_s"][n] for r in runs for n in names)
        rows.append({"variant": v.name, "data_s": round(data_s, 2), "train_s": round(train_s, 2),
                     "eval_s": round(eval_s, 2), "total_s": round(data_s + train_s + eval_s, 2),
                     "train_s_per_model": round(sum(r["train_s"] for r in runs) / len(runs), 2)})
    return pd.DataFrame(rows)


def paper_lqr() -> dict:
    """R1's LQR values (Tables 1 and 3, ``data/paper_values``) and the ratios they give."""
    paper_dir = PROJECT_ROOT / "data/paper_values"
    t1 = pd.read_csv(paper_dir / "r1_table1_model_comparison_cartpole.csv").set_index("type")["mse"]
    t3 = pd.read_csv(paper_dir / "r1_table3_no_policy_cartpole.csv")
    t3 = t3[t3["policy"] == "LQR"].set_index("no_policy")["mse"]
    test, train, zero = float(t1["LQR"]), float(t1["LQR(train)"]), float(t3[True])
    return {"mse_traj_lqr_test": test, "mse_traj_lqr_train": train, "mse_traj_lqr_test_no_policy": zero,
            "lqr_test_over_train": test / train, "zero_theta_ratio_lqr": zero / test}


def figure(table: pd.DataFrame, paper: dict, title: str = ""):
    """LQR test (and training) MSE, test / train and no-policy / normal per variant, with CI bars and R1's
    values as reference lines, log scale."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, NullFormatter

    fig, axes = plt.subplots(1, 3, figsize=(15, 0.42 * len(table) + 2.6), sharey=True, layout="constrained")
    y = np.arange(len(table))[::-1]
    panels = (("LQR MSE (eq. 21 in the variant's reading)", (("mse_traj_lqr_test", "test", "o", "C0"),
                                                            ("mse_traj_lqr_train", "train", "s", "C1"))),
              ("LQR test MSE / training MSE", (("lqr_test_over_train", "test / train", "o", "C2"),)),
              ("LQR no-policy MSE / normal MSE (Table 3)", (("zero_theta_ratio_lqr", "no-policy / normal", "o", "C3"),)))
    for ax, (panel_title, series) in zip(axes, panels):
        for k, (name, label, marker, color) in enumerate(series):
            v, lo, hi = (table[c].to_numpy(float) for c in (name, f"{name}_ci_low", f"{name}_ci_high"))
            err = np.vstack([np.clip(v - lo, 0, None), np.clip(hi - v, 0, None)])
            ax.errorbar(v, y + 0.18 * (k - (len(series) - 1) / 2), xerr=np.where(np.isfinite(err), err, 0), fmt=marker,
                        color=color, capsize=3, label=f"{label}: mean over seeds, CI bars")
            ax.axvline(paper[name], color=color, ls="--", lw=1, label=f"R1 {label}: {paper[name]:.3g}")
        ax.set(xscale="log", title=panel_title)
        label_fn = FuncFormatter(lambda x, _: f"{x:g}")
        ax.xaxis.set_major_formatter(label_fn)
        low, high = ax.get_xlim()
        ax.xaxis.set_minor_formatter(label_fn if np.log10(high / low) < 1.2 else NullFormatter())  # < 1 decade: 2, 3, ...
        ax.grid(alpha=0.3, which="both", axis="x")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=2, frameon=False)
    axes[0].set_yticks(y, table["variant"])
    if title:
        fig.suptitle(title)
    return fig


# ------------------------------------------------------------------------------------------ protocol table

def ours_values(root: Path | str, today: dict) -> dict[str, str]:
    """What we run for each protocol choice, read from the code and the parameters r1/20 and r1/30 recorded
    (the ``{placeholders}`` of ``data/r1_protocol.csv``'s ``ours`` column)."""
    cp, cfg = CartPoleParams(), TrajectoryConfig()
    r1_20 = r1_20_params(root, today)
    r1_30 = provenance_params(Path(root) / R1_30_METRICS)
    factors = gain_factors(today["train"])
    stab = inspect.signature(long_run_stable).parameters
    by_value: dict[float, list] = {}
    for depth, s0 in cmaes.DEFAULT_SIGMA0.items():
        by_value.setdefault(s0, []).append(str(depth))
    sigma0 = ", ".join(f"{v:g} (depth {'/'.join(d)})" for v, d in by_value.items())
    return {
        "cartpole": f"M = {cp.M:g} kg, m = {cp.m:g} kg point mass, L = {cp.L:g} m, tau = {cp.tau:g} s",
        "integrator": cp.integrator,
        "env_force_limit": f"{inspect.signature(CartPoleEnv).parameters['force_limit'].default:g}",
        "s0_scale": f"{cmaes.S0_SCALE:g}",
        "stability": f"{stab['horizon'].default * cp.tau:g} s re-roll, tol {stab['tol'].default:g}",
        "lqr_gain_opt": "[" + ", ".join(f"{k:.3g}" for k in lqr_gain(*linearize(cp))[0]) + "]",
        "gain_low": f"{r1_20.lqr_gain_low:g}", "gain_high": f"{r1_20.lqr_gain_high:g}",
        "observed_gain_factors": f"{factors.min():.3f} to {factors.max():.3f}",
        "n_train": str(r1_20.n_train), "n_test": str(r1_20.n_test), "horizon": str(today["train"]["states"].shape[1] - 1),
        "nn_params": "/".join(str(n_params(d)) for d in DEPTHS),
        "cma": f"sep-CMA-ES (pycma CMA_diagonal), popsize {r1_20.popsize}, sigma0 {sigma0}; biases' initial std x "
               f"{cmaes.BIAS_STD_FACTOR:g}",
        "cma_budget": f"{r1_20.max_iter} generations", "objective": cmaes.DEFAULT_OBJECTIVE,
        "pairs": "all pairs" if cfg.all_pairs else "(s_0, t) -> s_t, t = 1..T",
        "network": f"{len(cfg.hidden)} x {cfg.hidden[0]} {cfg.activation}",
        "optimiser": f"{r1_30.get('trajectory_epochs', cfg.epochs)} epochs, batch {cfg.batch_size}, Adam lr {cfg.lr:g}",
    }


FILLED = ("ours", "ablation")   # columns of data/r1_protocol.csv with {placeholders}


def protocol_table(root: Path | str, today: dict, path: Path | str | None = None) -> pd.DataFrame:
    """``data/r1_protocol.csv`` with the ``{placeholders}`` of its ``ours`` and ``ablation`` columns filled in
    (:func:`ours_values`, and ``{nn_cost}``: :data:`NN_SEARCH_COST`)."""
    table = pd.read_csv(path or PROJECT_ROOT / PROTOCOL_CSV, dtype=str, keep_default_na=False)
    values = {**ours_values(root, today), "nn_cost": NN_SEARCH_COST}
    for column in FILLED:
        table[column] = [text.format_map(values) for text in table[column]]
    return table
