"""Claims of the three reports, with verdicts computed from the pipeline's metrics.

The registry ``data/claims/registry.csv`` holds one row per claim:

``id, report, section, claim, metric, paper_value, results, rule, partly_rule, kind, kind_reason,
contradiction, evidence, issue``

``kind`` is ``finding`` (a result the report claims), ``setup`` (holds by construction or configuration:
a track fitted to a table, a hyperparameter set to the report's) or ``not applicable`` (a property our
stand-ins cannot have), with a one-line ``kind_reason``; a finding that no stage tests (no ``results``)
says why there. ``contradiction`` says where the report contradicts itself on the claim; ``evidence``
names the tables and figures that show it (``table:<name>;figure:<name>``; every claim with ``results``
has one).

``results`` names a stage's metrics file ``reports/metrics/<results>.json``; its wall-clock twin
``<results>_timing.json`` (``Run.timings``), if present, is read with it (the two share no name), so a
timing claim reads the same way as any other. ``metric`` is the number shown as "our value"; ``rule``
and ``partly_rule`` are expressions over the names in those files (evaluated by simpleeval: comparisons, arithmetic, ``and``/``or``, ``abs``,
``min``, ``max``, ``log10``). The verdict is

- ``not yet run``     -- no results file or no rule yet,
- ``reproduced``      -- ``rule`` is true,
- ``partly``          -- ``rule`` is false and ``partly_rule`` is true,
- ``not reproduced``  -- both are false.

Verdicts are never typed in: they follow from the data and the rule written beside the claim.

Declared variants. Where a claim's results stage has a second stage under a declared variant of the
protocol (:data:`DECLARED_VARIANTS`: stage ``<results><suffix>``, e.g. R3 at actor lr 1e-4), the same rule
is evaluated on that stage's metrics into a second column, ``verdict_<variant>``; the first column
stays the verdict under the report's protocol. Claims without such a stage get "" there.

Explanations. A claim that is partly or not reproduced gets an ``explanation`` when an ablation stage
covers its results stage (:data:`ABLATIONS`). The ablation writes every metric a rule reads once per
protocol variant, as ``<variant>__<metric>``. Declared before any ablation ran: a variant *closes the gap*
when the claim's own rule (the one that decides "reproduced") holds on that variant's metrics. The
explanation names the variants that close it, or says "unexplained" and names the closest variant (the
one whose value of the claim's metric is nearest the paper's, as a factor, among the variants that change
it: a value carried over unchanged from the results stage, a NaN (not measured), and the ablation's rerun of
today's protocol say nothing about the gap). It is computed, never typed.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pandas as pd
from simpleeval import EvalWithCompoundTypes

VERDICTS = ("reproduced", "partly", "not reproduced", "not yet run")
KINDS = ("finding", "setup", "not applicable")
REGISTRY_COLUMNS = ["id", "report", "section", "claim", "metric", "paper_value", "results", "rule", "partly_rule",
                    "kind", "kind_reason", "contradiction", "evidence", "issue", "rule_change"]
#: suffix of a declared-variant stage -> (claims.csv column, label); the rules are the same, the data the variant's
DECLARED_VARIANTS = {"_lr1e4": ("verdict_actor_lr_1e-4", "actor lr 1e-4 (declared variant)")}
#: results stage -> the stage whose metrics hold its ``<variant>__<metric>`` readings: the R1 protocol ablation for
#: the cartpole data and models (r1/50 measures what it changes; names it lacks leave a claim unexplained),
#: r1/10 itself for the time constant's two definitions (R1 states none), and r1/65 itself for the reacher's
#: eq. 21 without the spinning forearm roll (a rescoring of the same predictions).
ABLATIONS = {"r1_30_cartpole_models": "r1_50_cartpole_ablation", "r1_20_cartpole_trajectories": "r1_50_cartpole_ablation",
             "r1_40_cartpole_more_data": "r1_50_cartpole_ablation", "r1_10_cartpole_lqr": "r1_10_cartpole_lqr",
             "r1_65_reacher_models": "r1_65_reacher_models"}
ABLATION_BASELINE = "today"   # the variant of an ablation that reruns today's protocol (never an explanation)
_FUNCTIONS = {"abs": abs, "min": min, "max": max, "log10": math.log10, "isfinite": math.isfinite}


class ClaimError(ValueError):
    """A claim's rule cannot be evaluated (bad expression or a metric the results file lacks)."""


def load_registry(path: Path | str) -> pd.DataFrame:
    reg = pd.read_csv(path, dtype=str, keep_default_na=False)
    missing = [c for c in REGISTRY_COLUMNS if c not in reg.columns]
    if missing:
        raise ClaimError(f"{path}: missing columns {missing}; expected {REGISTRY_COLUMNS}")
    duplicated = reg["id"][reg["id"].duplicated()].tolist()
    if duplicated:
        raise ClaimError(f"{path}: duplicated claim ids {duplicated}")
    bad = reg.loc[~reg["kind"].isin(KINDS), "id"].tolist()
    if bad:
        raise ClaimError(f"{path}: claims {bad} have an unknown kind; allowed: {', '.join(KINDS)}")
    unexplained = reg.loc[(reg["kind"] != "finding") & (reg["kind_reason"] == ""), "id"].tolist()
    if unexplained:
        raise ClaimError(f"{path}: claims {unexplained} are setup / not applicable without a kind_reason")
    return reg[REGISTRY_COLUMNS]


def _load_metrics(path: Path) -> dict:
    values = json.loads(path.read_text())
    # non-finite numbers are stored as strings by artifacts.write_json
    values = {k: float(v) if v in ("inf", "-inf", "nan") else v for k, v in values.items()}
    # a rule can only name identifiers: "actor_lr_1e-4_collapsed" is also readable as "actor_lr_1e_4_collapsed"
    aliases = {re.sub(r"\W", "_", k): v for k, v in values.items() if re.sub(r"\W", "_", k) not in values}
    return {**values, **aliases}


def evaluate_rule(rule: str, names: dict, claim_id: str = "?") -> bool:
    try:
        return bool(EvalWithCompoundTypes(names=names, functions=_FUNCTIONS).eval(rule))
    except Exception as err:  # simpleeval raises several types; report them all the same way
        raise ClaimError(
            f"claim {claim_id}: cannot evaluate rule {rule!r}: {err}; available metrics: {sorted(names)}"
        ) from err


def verdict(row, metrics_dir: Path, results: str | None = None, rename: dict[str, str] | None = None) -> tuple[str, object]:
    """(verdict, our value) of one registry row, from its results stage or from ``results`` (a declared
    variant's stage); ``rename`` maps a substring of metric names to another (``{"_per_s": ""}`` reads
    the per-second runs under the per-step names), so one rule can judge another reading's runs."""
    results = results or row["results"]
    if not results or not row["rule"]:
        return "not yet run", ""
    path = Path(metrics_dir) / f"{results}.json"
    if not path.exists():
        return "not yet run", ""
    names = _load_metrics(path)
    for old, new in (rename or {}).items():
        names.update({k.replace(old, new): v for k, v in list(names.items()) if old in k})
    timing = path.with_name(f"{results}_timing.json")
    if timing.exists():
        timing_names = _load_metrics(timing)
        shared = sorted(set(names) & set(timing_names))
        if shared:
            raise ClaimError(f"claim {row['id']}: {path.name} and {timing.name} both define {shared}")
        names.update(timing_names)
    if row["metric"] not in names:
        raise ClaimError(f"claim {row['id']}: metric {row['metric']!r} not in {path}; available: {sorted(names)}")
    ours = names[row["metric"]]
    if evaluate_rule(row["rule"], names, row["id"]):
        return "reproduced", ours
    if row["partly_rule"] and evaluate_rule(row["partly_rule"], names, row["id"]):
        return "partly", ours
    return "not reproduced", ours


def evaluate_claims(registry: pd.DataFrame, metrics_dir: Path | str, variant_stages: set[str] = frozenset()) -> pd.DataFrame:
    """The registry with ``our_value`` and the computed ``verdict`` added, and per declared variant
    (:data:`DECLARED_VARIANTS`) its verdict column: the same rule on ``<results><suffix>`` where that
    stage is one of ``variant_stages`` (the pipeline's stage names), else ""."""
    results = [verdict(row, Path(metrics_dir)) for _, row in registry.iterrows()]
    out = registry.copy()
    out["our_value"] = [ours for _, ours in results]
    out["verdict"] = [v for v, _ in results]
    columns = []
    for suffix, (column, _) in DECLARED_VARIANTS.items():
        out[column] = [verdict(row, Path(metrics_dir), row["results"] + suffix)[0]
                       if row["results"] and row["results"] + suffix in variant_stages else ""
                       for _, row in registry.iterrows()]
        columns.append(column)
    return out[["id", "report", "section", "claim", "kind", "metric", "paper_value", "our_value", "verdict", *columns,
                "rule", "partly_rule", "results", "kind_reason", "contradiction", "evidence", "issue", "rule_change"]]


def as_number(text) -> float | None:
    """``text`` as a finite number, else None: a paper value such as "23.7 vs 11.8" or "10.6/11.8/14.9/13.3"
    is not one number, so no factor is computed against it."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def explain(row, metrics_dir: Path | str) -> str:
    """The ``explanation`` of a partly / not reproduced claim (module docstring); "" when no ablation
    covers its results stage or the ablation has not run."""
    ablation = ABLATIONS.get(row["results"])
    path = Path(metrics_dir) / f"{ablation}.json" if ablation else None
    if path is None or not path.exists():
        return ""
    values = _load_metrics(path)
    variants = sorted({k.split("__", 1)[0] for k in values if "__" in k})
    closing, distance, changed = [], {}, False
    primary = row.get("our_value")
    for variant in variants:
        if variant == ABLATION_BASELINE:
            continue                      # the ablation's own rerun of today's protocol changes nothing
        names = {k.split("__", 1)[1]: v for k, v in values.items() if k.startswith(variant + "__")}
        try:
            holds = evaluate_rule(row["rule"], names, row["id"])
        except ClaimError:
            continue                      # this variant lacks a metric the rule reads: it cannot decide
        if holds:
            closing.append(variant)
        paper, ours = as_number(row["paper_value"]), names.get(row["metric"])
        if not isinstance(ours, (int, float)) or not math.isfinite(ours) or ours == primary:
            continue                      # not measured (NaN: e.g. an unbuildable dataset) or carried over unchanged
        changed = True
        if paper and ours * paper > 0:
            distance[variant] = abs(math.log(ours / paper))
    if closing:
        return f"closed by {', '.join(closing)} (the claim's rule holds on {ablation}'s metrics of that variant)"
    if not changed:
        return f"unexplained: no variant of {ablation} changes {row['metric']}"
    closest = min(distance, key=distance.get) if distance else None
    return ("unexplained: no variant of " + ablation + " closes the gap"
            + (f"; closest: {closest} ({math.exp(distance[closest]):.3g}x from the paper)" if closest else ""))


def add_explanations(claims: pd.DataFrame, metrics_dir: Path | str) -> pd.DataFrame:
    """``claims`` (from :func:`evaluate_claims`) with the ``explanation`` column after ``verdict``."""
    out = claims.copy()
    gap = out.verdict.isin(["partly", "not reproduced"])
    out["explanation"] = [explain(row, metrics_dir) if g else "" for (_, row), g in zip(out.iterrows(), gap)]
    columns = list(claims.columns)
    columns.insert(columns.index("verdict") + 1, "explanation")
    return out[columns]
