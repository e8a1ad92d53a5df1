"""Render the reproduction report from artifacts only: a one-screen summary and a page per report.

Inputs: ``data/claims/registry.csv`` (claims, rules, kinds, evidence), ``data/claims/beyond.csv``
(findings beyond the reports, with rules), ``data/paper_values/`` (published tables and
``tables.yaml``: key and metric columns of each), ``reports/tables/``, ``reports/figures/`` (captions
from the ``.prov.json`` sidecars), ``reports/metrics/`` and ``reports/benchmarks/``.
Outputs: ``reports/README.md`` (summary), ``reports/r1.md``, ``r2.md``, ``r3.md`` (detail),
``reports/claims.csv``, ``reports/figures/summary_verdicts.png`` and ``reports/metrics/report.json``.
Nothing is recomputed here: every number comes from a stage's artifacts.

Verdicts are counted per claim kind (``finding``, ``setup``: holds by construction or configuration,
``not applicable``: our stand-ins cannot have the property); "reproduced" is never counted over setup
claims.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd

from .artifacts import BENCHMARKS, FIGURES, METRICS, TABLES, atomic_path, write_json, write_text
from .claims import (
    ABLATIONS, DECLARED_VARIANTS, KINDS, VERDICTS, add_explanations, as_number, evaluate_claims, load_registry, verdict,
)
from .paper_values import PAPER_VALUES, paper_beside_ours, published_layout
from .stages import STAGES

STAGE_NAMES = frozenset(s.name for s in STAGES)

REPORTS = {
    "r1": "R1: trajectory-based dynamics models with high-dimensional policies (cartpole, reacher)",
    "r2": "R2: neural surrogates of a multi-robot lane-driving simulator",
    "r3": "R3: A3C path following (car and Mariner ship), transfer learning",
}
#: Issues that will build what is not built yet (registry column ``issue``), for the summary.
ISSUES = {"11": "R3 fidelity: declared A3C variants", "12": "R1 fidelity: protocol ablation",
          "13": "R2 surrogate fidelity", "14": "R1 on the 5-joint reacher", "15": "R2 part 2: RL, BC, DAgger"}
VERDICT_COLORS = {"reproduced": "#2e7d32", "partly": "#f9a825", "not reproduced": "#c62828",
                  "not yet run": "#9e9e9e"}
SUMMARY_FIGURE = "summary_verdicts"
#: R3's per-run diagnosis (stage r3_70): each A3C run of each profile, whether it reached 0.8 and collapsed.
RUN_DIAGNOSIS = "r3_a3c_run_diagnosis"
#: R3's declared variants beside Table 1 (stage r3_70) and the figure of the logged actor state
R3_SIDE_BY_SIDE, R3_UPDATE_FIGURE = "r3_a3c_variants_side_by_side", "r3_a3c_update_sizes"
#: The public continuous-action A3C code the declared variant's actor lr comes from (repository, file, commit)
R3_PUBLIC_CODE = (
    ("MorvanZhou/Reinforcement-learning-with-tensorflow", "contents/10_A3C/A3C_continuous_action.py",
     "682e89bd7f00b7c2b3598a7bb5975598def9e4cf"),
    ("stefanbo92/A3C-Continuous", "a3c.py", "ecdb7cb6b985e840ec2fa214bc695326d75b1865"),
)
#: Eq. 34 read per second: the claims whose rules read the penalised runs, and the renaming that makes the
#: per-second runs (``*_per_s``) answer to the per-step names
PENALTY_CLAIMS, PER_SECOND = ("R3-17", "R3-18"), {"_per_s": ""}
#: metric-name prefixes of r3_40 that stand for a run of the diagnosis table
RUN_ALIASES = {"car_scratch": "car_straight", "ship_scratch": "ship_straight", "finetune": "car_finetune",
               "finetuned": "car_finetune", "zero_shot": "ship_straight", "car_trained": "car_straight"}
#: R3 ratio metrics -> the runs both sides of the ratio come from (a name prefix names only its first run)
RATIO_RUNS = {"ship_over_car_episodes_to_converge": ("ship_straight", "car_straight"),
              "car_over_ship_time_to_master": ("car_straight", "ship_straight"),
              "car_curved_over_straight_episodes": ("car_curved", "car_straight")}
#: R3 figures that show ONE seed of one run (their captions say which and why) -> that run of the diagnosis table;
#: a ``_lr1e4`` figure reads the same run under the declared actor-lr profile
FIGURE_RUNS = {"r3_fig22_car_learning_progress": "car_straight", "r3_fig23_car_straight_performance": "car_straight",
               "r3_fig25_car_curved_performance": "car_curved", "r3_fig27_ship_straight_performance": "ship_straight",
               "r3_fig28_ship_curved_performance": "ship_curved",
               "r3_fig30_ship_straight_1s_performance": "ship_straight_1s",
               "r3_fig32_zero_shot_transfer": "ship_straight", "r3_fig33_finetuned_performance": "car_finetune",
               "r3_fig34_steering_penalty_car": "car_straight_beta01",
               "r3_fig35_penalty_circling_ship": "ship_curved_beta04",
               "r3_fig35_penalty_circling_ship_per_s": "ship_curved_beta04_per_s",
               "r3_sec5_2_ship_narrow_gaussian_performance": "ship_straight_narrow"}
LR_SUFFIX, LR_PROFILE = "_lr1e4", "actor_lr_1e-4"
MAX_INLINE_ROWS = 30

PREAMBLE = """# Reproduction report

Every number here is computed by `dvc repro` from the pipeline's artifacts (each has a `.prov.json`
with the notebook, parameters, git commit and seed). The reports' simulators (V-REP, Webots, MATLAB,
MuJoCo) are not available: PyBullet and NumPy stand-ins are built to the reports' stated dimensions.
Times come from this machine and are compared as ratios only. Verdicts follow from the rule written
beside each claim in `data/claims/registry.csv`.
"""


def _read(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def _caption(artifact: Path) -> str:
    prov = artifact.with_name(artifact.name + ".prov.json")
    if not prov.exists():
        return ""
    record = json.loads(prov.read_text())
    return record.get("caption") or ""


def _short(value) -> str:
    """Numbers to 4 significant digits for display (claims.csv keeps the full value)."""
    return f"{value:.4g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def _md(df: pd.DataFrame) -> str:
    return df.to_markdown(index=False, disable_numparse=True) if len(df) else "_(none)_"


def stage_costs(root: Path | str = ".") -> pd.DataFrame:
    """One row per stage of the stage table: its last run's wall time (min) and whether it is timed."""
    rows = []
    for s in STAGES:
        timing = Path(root) / METRICS / f"{s.name}_timing.json"
        wall = json.loads(timing.read_text()).get("stage_wall_s") if s.notebook and timing.exists() else None
        rows.append({"stage": s.name, "minutes": "-" if wall is None else f"{wall / 60:.1f}",
                     "timed": "yes" if s.timed else ""})
    return pd.DataFrame(rows)


def flagged_runs(root: Path, profile: str = "table1") -> dict[str, list[str]]:
    """Every run of R3's run diagnosis under ``profile`` -> its flagged seeds ("... seed 2: collapsed";
    [] if none)."""
    path = root / TABLES / f"{RUN_DIAGNOSIS}.csv"
    if not path.exists():
        return {}
    flags: dict[str, list[str]] = {}
    table = _read(path)
    for _, row in table[table.profile == profile].iterrows():
        problems = [p for p, bad in (("collapsed", row.get("collapsed") == "True"),
                                     ("did not reach 0.8", row.get("reaches_level") == "False")) if bad]
        flags.setdefault(row.run, [])
        if problems:
            flags[row.run].append(f"{row.run} seed {row.seed}: {' and '.join(problems)}")
    return flags


def run_flags(claim, flagged: dict[str, list[str]]) -> str:
    """The flagged A3C runs a claim's metric or rules read (by the run names their metric names start with, both
    runs of a ratio in :data:`RATIO_RUNS`)."""
    names = set()
    for text in (claim.metric, claim.rule, claim.partly_rule):
        names |= {w for w in text.replace("(", " ").replace(")", " ").split() if w.isidentifier()}
    hits = []
    for name in sorted(names):
        if name in RATIO_RUNS:
            hits += [flag for run in RATIO_RUNS[name] for flag in flagged.get(run, [])]
            continue
        for alias, run in RUN_ALIASES.items():
            if name == alias or name.startswith(alias + "_"):
                name = run + name[len(alias):]
        runs = [r for r in flagged if name == r or name.startswith(r + "_")]
        if runs:
            hits += flagged[max(runs, key=len)]
    return "; ".join(dict.fromkeys(hits))


def flagged_runs_by_profile(root: Path) -> dict[str, dict[str, list[str]]]:
    """:func:`flagged_runs` of Table 1's profile and of the declared actor-lr profile, read once per report."""
    return {profile: flagged_runs(root, profile) for profile in ("table1", LR_PROFILE)}


def figure_run_flags(flagged: dict[str, dict[str, list[str]]], stem: str, caption: str) -> str:
    """For a one-seed R3 figure (:data:`FIGURE_RUNS`): the flags of the run it shows (``flagged`` from
    :func:`flagged_runs_by_profile`), the seed the caption names marked, so that a reader sees whether the
    seed drawn collapsed ("" for other figures)."""
    base, profile = (stem[:-len(LR_SUFFIX)], LR_PROFILE) if stem.endswith(LR_SUFFIX) else (stem, "table1")
    if base not in FIGURE_RUNS:
        return ""
    run = FIGURE_RUNS[base]
    flags = flagged[profile].get(run)
    if flags is None:
        return ""
    shown = re.search(r"seed \(?(\d+)", caption)
    seed = shown.group(1) if shown else None
    marked = [f"{f} (the seed shown)" if f.startswith(f"{run} seed {seed}:") else f for f in flags]
    line = (f" Runs of {run} flagged in `{RUN_DIAGNOSIS}`: {'; '.join(marked)}." if marked
            else f" No run of {run} is flagged in `{RUN_DIAGNOSIS}`.")
    if seed is not None and marked == flags and flags:
        line += f" The seed shown ({seed}) is not flagged."
    return line


def verdict_counts(claims: pd.DataFrame) -> pd.DataFrame:
    """Per report: findings by verdict, then the setup and not-applicable claims (counted apart)."""
    rows = []
    for prefix in REPORTS:
        mine = claims[claims.report == prefix.upper()]
        findings = mine[mine.kind == "finding"]
        row = {"report": prefix.upper()}
        row.update({f"findings {v}": int((findings.verdict == v).sum()) for v in VERDICTS})
        row["setup (hold by construction)"] = int((mine.kind == "setup").sum())
        row["not applicable"] = int((mine.kind == "not applicable").sum())
        rows.append(row)
    return pd.DataFrame(rows)


def discrepancies(claims: pd.DataFrame, n: int = 5) -> pd.DataFrame:
    """The ``n`` findings (partly / not reproduced) whose value is furthest from the paper's, as a factor
    (both numeric), with the claim's explanation or "unexplained"."""
    rows = []
    for _, c in claims[(claims.kind == "finding") & claims.verdict.isin(["partly", "not reproduced"])].iterrows():
        paper, ours = as_number(c.paper_value), as_number(c.our_value)
        if paper and ours and paper * ours > 0:
            rows.append({"claim": _link(c), "paper": c.paper_value, "ours": _short(ours),
                         "factor": abs(ours / paper) if abs(ours) >= abs(paper) else abs(paper / ours),
                         "verdict": c.verdict,
                         "explanation": c.get("explanation", "") or "unexplained (no ablation or variant covers it yet)"})
    table = pd.DataFrame(rows, columns=["claim", "paper", "ours", "factor", "verdict", "explanation"])
    table = table.sort_values("factor", ascending=False, kind="stable").head(n)
    return table.assign(factor=table.factor.map(lambda f: f"{f:.3g}x"))


def _link(claim) -> str:
    return f"[{claim.id}]({claim.report.lower()}.md#{claim.id.lower()})"


def _evidence(evidence: str) -> list[tuple[str, str]]:
    """``"table:a;figure:b"`` -> ``[("table", "a"), ("figure", "b")]``."""
    return [item.strip().partition(":")[::2] for item in evidence.split(";") if item.strip()]


def _evidence_links(evidence: str) -> str:
    links = []
    for kind, name in _evidence(evidence):
        if kind == "table":
            links.append(f"[{name}](tables/{name}.md)")
        elif kind == "figure":
            links.append(f"[{name}](figures/{name if Path(name).suffix else name + '.png'})")
    return ", ".join(links)


def evaluate_beyond(path: Path, metrics_dir: Path) -> pd.DataFrame:
    """Findings beyond the reports, each with its rule evaluated like a claim's ("holds" or not); a missing or
    header-only file gives an empty table with the same columns."""
    columns = ["id", "report", "finding", "metric", "results", "rule", "evidence", "our_value", "holds"]
    if not path.exists():
        return pd.DataFrame(columns=columns)
    beyond = _read(path)
    words = {"reproduced": "holds", "not reproduced": "does not hold", "not yet run": "not yet run"}
    out = []
    for _, row in beyond.assign(partly_rule="").iterrows():
        v, ours = verdict(row, metrics_dir)
        out.append({**row.drop("partly_rule").to_dict(), "our_value": _short(ours), "holds": words[v]})
    return pd.DataFrame(out, columns=list(dict.fromkeys([*beyond.columns, *columns])))


def summary_figure(counts: pd.DataFrame, path: Path) -> Path:
    """Stacked bars: per report, findings by verdict (colours), then setup and not-applicable (hatched grey)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 2.6))
    left = [0] * len(counts)
    segments = [(f"findings {v}", f"finding: {v}", VERDICT_COLORS[v], None) for v in VERDICTS]
    segments += [("setup (hold by construction)", "setup (holds by construction)", "#e0e0e0", "//"),
                 ("not applicable", "not applicable", "#ffffff", "xx")]
    for column, label, color, hatch in segments:
        values = counts[column].tolist()
        ax.barh(counts.report, values, left=left, color=color, hatch=hatch, edgecolor="0.4", label=label)
        for i, v in enumerate(values):
            if v:
                ax.text(left[i] + v / 2, i, str(v), ha="center", va="center", fontsize=8)
        left = [a + b for a, b in zip(left, values)]
    ax.invert_yaxis()
    ax.set_xlabel("number of claims")
    ax.set_title("Claims of each report by verdict")
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.35), frameon=False)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return path


def _figure_claims(claims: pd.DataFrame) -> dict[tuple[str, str], list[str]]:
    """``("figure" | "table", name)`` -> the claim ids whose evidence names it, each once."""
    supports: dict[tuple[str, str], list[str]] = {}
    for _, c in claims.iterrows():
        for kind, name in _evidence(c.evidence):
            ids = supports.setdefault((kind, name), [])
            if c.id not in ids:
                ids.append(c.id)
    return supports


def _supports(supports: dict, kind: str, name: str) -> str:
    """The caption's tail naming the claims an artifact is evidence for (a figure no claim cites says so)."""
    ids = supports.get((kind, name), [])
    if ids:
        return f" Supports {', '.join(f'[{i}](#{i.lower()})' for i in ids)}."
    return " Supports no claim (context, a diagnostic or a declared variant)." if kind == "figure" else ""


def report_page(root: Path, prefix: str, claims: pd.DataFrame, beyond: pd.DataFrame) -> str:
    """``reports/<prefix>.md``: claims with kinds and evidence, tables beside the paper's, figures."""
    paper_dir = root / PAPER_VALUES
    mine = claims[claims.report == prefix.upper()]
    supports = _figure_claims(mine)
    out = [f"# {REPORTS[prefix]}", "", "[Summary](README.md) · [claims.csv](claims.csv)", "",
           "Contents: [Claims](#claims) · " + ("[Declared variants](#declared-variants) · " if prefix == "r3" else "")
           + ("[Why our numbers differ](#why-our-numbers-differ) · " if prefix == "r1" else "")
           + "[Findings beyond the report](#findings-beyond-the-report) · "
           "[Published tables beside ours](#published-tables-beside-ours) · [Our tables](#our-tables) · "
           "[Figures](#figures)", "", "## Claims", ""]
    for kind in KINDS:
        rows = mine[mine.kind == kind]
        if not len(rows):
            continue
        out += [f"### {kind.capitalize()} claims ({len(rows)})", ""]
        shown = pd.DataFrame({
            "id": [f'<a id="{i.lower()}"></a>{i}' for i in rows.id], "section": rows.section, "claim": rows.claim,
            "paper": rows.paper_value, "ours": rows.our_value.map(_short), "verdict": rows.verdict,
            "metric": [f"[`{r.metric}`](metrics/{r.results}.json)" if r.results else (f"`{r.metric}`" if r.metric else "")
                       for r in rows.itertuples()],
            **{label: rows[column].replace("", "-") for column, label in DECLARED_VARIANTS.values()
               if (rows[column] != "").any()},
            "evidence": rows.evidence.map(_evidence_links),
            "note": [" ".join(filter(None, (r.kind_reason, r.contradiction,
                                            f"Rests on flagged runs: {r.rests_on_flagged_runs}."
                                            if r.rests_on_flagged_runs else ""))) for r in rows.itertuples()],
            "rule": rows.rule})
        out += [_md(shown), ""]
    if prefix == "r3":
        out += declared_variants_section(root, claims)
    if prefix == "r1":
        out += why_numbers_differ(mine)
    out += ["## Findings beyond the report", ""]
    extra = beyond[beyond.report == prefix.upper()]
    out += [_md(extra.assign(evidence=extra.evidence.map(_evidence_links))[
        ["id", "finding", "metric", "our_value", "holds", "evidence", "rule"]]) if len(extra) else "_(none)_", ""]
    out += ["## Published tables beside ours", ""]
    shown_tables = set()
    for paper_csv in sorted(paper_dir.glob(f"{prefix}_*.csv")):
        name, ours = paper_csv.stem, root / TABLES / f"{paper_csv.stem}.csv"
        out.append(f"### Table `{name}`")
        published = published_layout(root, name)
        if published and ours.exists():
            out.append(_md(paper_beside_ours(published["paper"], _read(ours), published["keys"], published["metrics"])))
            out += ["", _caption(ours) + _supports(supports, "table", name)]
            shown_tables.add(name)
        else:
            out.append("Paper values (not reproduced yet):\n\n" + _md(_read(paper_csv)))
        out.append("")
    out += ["## Our tables", ""]
    for ours in sorted((root / TABLES).glob(f"{prefix}_*.csv")):
        if ours.stem in shown_tables:
            continue
        table = _read(ours)
        claims_line = _supports(supports, "table", ours.stem)
        out.append(f"### Table `{ours.stem}`")
        if len(table) > MAX_INLINE_ROWS:
            out.append(f"{len(table)} rows: [Markdown](tables/{ours.stem}.md), [CSV](tables/{ours.stem}.csv).")
        else:
            out.append(_md(table))
        out += ["", _caption(ours) + claims_line, ""]
    out += ["## Figures", ""]
    flagged = flagged_runs_by_profile(root) if prefix == "r3" else {}
    for fig in sorted((root / FIGURES).glob(f"{prefix}_*.png")):
        caption = _caption(fig)
        runs_line = figure_run_flags(flagged, fig.stem, caption) if flagged else ""
        claims_line = runs_line + _supports(supports, "figure", fig.stem)
        out += [f"### {fig.stem}", "", f"![{fig.stem}](figures/{fig.name})", "", caption + claims_line, ""]
    return "\n".join(out).rstrip() + "\n"


def why_numbers_differ(claims: pd.DataFrame) -> list[str]:
    """The partly / not reproduced findings with their computed explanation (``claims.explain``)."""
    gaps = claims[(claims.kind == "finding") & claims.verdict.isin(["partly", "not reproduced"])]
    out = ["## Why our numbers differ", "",
           "Each finding that is partly or not reproduced, with its explanation computed from the protocol ablation and the "
           f"declared readings ({', '.join(f'`{a}`' for a in sorted(set(ABLATIONS.values())))}): a variant closes a gap when the "
           "claim's own rule holds on that variant's metrics (declared before the ablation ran); the closest variant is "
           "named among those that change the claim's metric. Claims outside their reach say so.", ""]
    if not len(gaps):
        return out + ["_(none)_", ""]
    table = pd.DataFrame({"claim": [_link(c) for c in gaps.itertuples()], "paper": gaps.paper_value,
                          "ours": gaps.our_value.map(_short), "verdict": gaps.verdict,
                          "explanation": gaps.explanation.replace("", "no ablation row covers this claim (or it has not run)")})
    return out + [_md(table), ""]


def penalty_readings(root: Path, claims: pd.DataFrame) -> pd.DataFrame:
    """R3-17 and R3-18 (the steering-rate penalty) judged by their unchanged rules on the runs of each
    reading of eq. 34 (per control step: our primary; per second: the ``*_per_s`` runs) and each profile."""
    rows = []
    for c in claims[claims.id.isin(PENALTY_CLAIMS)].itertuples():
        row = {"claim": _link(c), "claim text": c.claim}
        for suffix, label in (("", "Table 1"), *((s, lab) for s, (_, lab) in DECLARED_VARIANTS.items())):
            for reading, rename in (("per step", None), ("per second", PER_SECOND)):
                row[f"{label}, {reading}"] = verdict(c._asdict(), root / METRICS, c.results + suffix, rename)[0]
        rows.append(row)
    return pd.DataFrame(rows)


def declared_variants_section(root: Path, claims: pd.DataFrame) -> list[str]:
    """R3's declared variants: what each shows from our logs (the side-by-side table, generated), the
    public code the variant's learning rate comes from, and the penalty readings. No cause is claimed."""
    out = ["## Declared variants", "",
           "The report's protocol (Table 1: actor and critic Adam lr 1e-3) is the primary verdict column. Beside it, "
           "every R3 experiment is rerun at actor lr 1e-4, everything else Table 1 (stages `*_lr1e4`), and car straight and "
           "Mariner straight with one worker at Table 1's lr (r3/60). The rules are unchanged; the second verdict column of "
           "the claims above is computed from the variant's runs. The lr 1e-4 is that of public continuous-action A3C code of "
           "the kind the report's design resembles (tanh mean, softplus sigma, entropy 0.01, Python threads): "
           + "; ".join(f"[{repo}](https://github.com/{repo}/blob/{commit}/{path}) `{path}` at `{commit[:10]}`"
                       for repo, path, commit in R3_PUBLIC_CODE)
           + " (`LR_A = 0.0001`, `LR_C = 0.001`, RMSProp).", ""]
    table_path = root / TABLES / f"{R3_SIDE_BY_SIDE}.csv"
    if not table_path.exists():
        out += ["_The run diagnosis and the variants side by side (stage `r3_70_a3c_runs`) have not run yet: until they "
                "do, no claim names the collapsed runs it rests on._", ""]
    else:
        table = _read(table_path)
        out += ["What the runs show (from `r3_a3c_variants_side_by_side`; a run is *collapsed* by the one rule of "
                "`reprolib.rl.diagnostics`, it *succeeds* when its 50-episode average reaches 0.8):", ""]
        for r in table.itertuples():
            out.append(f"- {r.task}, {r.variant}: {int(float(r.n_runs) - float(r.n_healthy))} of {r.n_runs} runs collapsed, "
                       f"success rate {_short(float(r.success_rate))} [{_short(float(r.success_low))}, "
                       f"{_short(float(r.success_high))}], IQM plateau {_short(float(r.iqm_all))} over all runs and "
                       f"{_short(float(r.iqm_healthy)) if r.iqm_healthy else '-'} over healthy runs, median update shift of "
                       f"the pre-tanh mean in the first 100 episodes {_short(float(r.median_early_update_shift))}, median "
                       f"final share of saturated steps {_short(float(r.median_final_share_saturated))}.")
        out += ["", _md(table), "", _caption(table_path), ""]
    figure = root / FIGURES / f"{R3_UPDATE_FIGURE}.png"
    if figure.exists():
        out += [f"![{figure.stem}](figures/{figure.name})", "", _caption(figure), ""]
    counts = {label: claims[(claims.report == "R3") & (claims.kind == "finding") & (claims[column] != "")][column]
              .value_counts().reindex(VERDICTS, fill_value=0) for column, label in DECLARED_VARIANTS.values()}
    primary = claims[(claims.report == "R3") & (claims.kind == "finding")
                     & claims.results.map(lambda r: any(r + s in STAGE_NAMES for s in DECLARED_VARIANTS))]
    if len(primary):
        summary = pd.DataFrame({"Table 1": primary.verdict.value_counts().reindex(VERDICTS, fill_value=0), **counts})
        out += ["R3 findings that have a variant stage, by verdict under each protocol:", "",
                _md(summary.rename_axis("verdict").reset_index()), ""]
    out += ["### The steering-rate penalty under both readings of eq. 34", "",
            "Eq. 34 writes a rate without units. Per control step (our primary reading) or per second (divided by dt: 10x "
            "the car's per-step penalty at 0.1 s, 1/10 of the Mariner's at 10 s, an effective beta of 0.04 for R3-18). The "
            "same rules, on the runs of each reading:", "", _md(penalty_readings(root, claims)), ""]
    return out


SCALING = "pipeline_scaling"


def scale_out(root: Path) -> list[str]:
    """The scaling benchmark's projection of the paper profile onto more cores (``benchmarks/pipeline_scaling.py``:
    its CSV, figure and longest task), or nothing before it has run."""
    record, table = root / BENCHMARKS / f"{SCALING}.json", root / BENCHMARKS / f"{SCALING}_projection.csv"
    if not (record.exists() and table.exists()):
        return []
    bench, rows = json.loads(record.read_text()), pd.read_csv(table)
    lt = bench.get("longest_task") or {}
    columns = [c for c in ("cores", "critical_path_h", "shared_cores_h", "cpu_bound_h", "speedup_shared_cores",
                           "critical_path_stages") if c in rows.columns]
    return ["### Scale-out: the paper profile projected onto more cores", "",
            f"From the task durations the committed stages recorded (`benchmarks/pipeline_scaling.py`, model in its "
            f"docstring; figure `reports/benchmarks/{SCALING}.png`). Measured on this machine: serial / "
            f"processes speed-up {_short(bench['ratio'])} on {bench.get('cpu_count', '?')} CPUs (goal "
            f"{_short(bench['goal'])}). The longest single task, a lower bound at any core count: "
            f"{lt.get('stage', '?')} / {lt.get('task', '?')} ({_short(lt.get('seconds', float('nan')) / 3600)} h); the chain "
            f"of stages on the critical path bounds it from there on. A stage recorded before its runs used the executor "
            f"counts as one task.", "",
            _md(rows[columns].map(_short)), ""]


def summary_page(root: Path, claims: pd.DataFrame, beyond: pd.DataFrame, counts: pd.DataFrame) -> str:
    not_built = claims[(claims.verdict == "not yet run") & (claims.kind != "not applicable")]
    pending = []
    for issue, group in not_built.groupby("issue", sort=True):
        ids = ", ".join(_link(c) for c in group.itertuples())
        what = ISSUES.get(str(issue), "open issue") if issue else "not planned: " + "; ".join(
            f"{c.id}: {c.kind_reason or 'no reason recorded'}" for c in group.itertuples())
        pending.append({"issue": issue or "-", "what": what, "claims": ids})
    bench = [json.loads(p.read_text()) for p in sorted((root / BENCHMARKS).glob("*.json"))]
    bench_md = _md(pd.DataFrame(bench).reindex(columns=["name", "metric", "ratio", "goal", "goal_met"]).assign(
        ratio=lambda d: d.ratio.map(_short))) if bench else "_No benchmark has run yet._"
    out = [PREAMBLE,
           "Contents: [Summary](#summary) · [Largest discrepancies](#largest-discrepancies) · "
           "[Findings beyond the reports](#findings-beyond-the-reports) · [Not built yet](#not-built-yet) · "
           "[Benchmarks](#benchmarks) · [Stage costs](#stage-costs) · [Claim index](#claim-index) · detail per report: "
           + " · ".join(f"[{p.upper()}]({p}.md)" for p in REPORTS) + " · [all claims (CSV)](claims.csv)", "",
           "## Summary", "", f"![claims by verdict](figures/{SUMMARY_FIGURE}.png)", "",
           _md(counts.assign(report=counts.report.map(lambda r: f"[{r}]({r.lower()}.md)"))), "",
           "Findings are claims the reports make about their results. *Setup* claims hold by construction or "
           "configuration (e.g. a track fitted to Table 2.1), so they are not counted as reproduced findings; "
           "*not applicable* claims concern properties our stand-ins cannot have (V-REP's blocking I/O).", "",
           "## Largest discrepancies", "", _md(discrepancies(claims)), "",
           "## Findings beyond the reports", "",
           _md(beyond.assign(finding=beyond.report + ": " + beyond.finding)[["id", "finding", "our_value", "holds"]])
           if len(beyond) else "_(none)_", "",
           "## Not built yet", "", _md(pd.DataFrame(pending, columns=["issue", "what", "claims"])), "",
           "## Benchmarks", "", bench_md, "", *scale_out(root),
           "## Stage costs", "", _md(stage_costs(root)), "",
           "Measured `stage_wall_s` of each stage's last run (`reports/metrics/<stage>_timing.json`; `-`: not "
           "run since timings were recorded). Timed stages measure wall clock and need an otherwise idle machine.", "",
           "## Claim index", "",
           "Every claim with its verdict and the figures and tables that show it (one click away; the claim's row "
           "on its report page has the rule, the metric and the note).", "",
           _md(pd.DataFrame({"claim": [_link(c) for c in claims.itertuples()], "kind": claims.kind,
                             "verdict": claims.verdict, "evidence": claims.evidence.map(_evidence_links)}))]
    return "\n".join(out).rstrip() + "\n"


def build_report(root: Path | str = ".") -> str:
    root = Path(root)
    claims = evaluate_claims(load_registry(root / "data/claims/registry.csv"), root / METRICS, STAGE_NAMES)
    claims = add_explanations(claims, root / METRICS)
    flagged = flagged_runs(root)
    claims["rests_on_flagged_runs"] = [run_flags(c, flagged) if c.results.startswith("r3_") else ""
                                       for c in claims.itertuples()]
    beyond = evaluate_beyond(root / "data/claims/beyond.csv", root / METRICS)
    with atomic_path(root / "reports/claims.csv") as tmp:
        claims.to_csv(tmp, index=False, lineterminator="\n")
    findings = claims[claims.kind == "finding"]
    write_json(root / METRICS / "report.json",
               {f"findings_{v.replace(' ', '_')}": int((findings.verdict == v).sum()) for v in VERDICTS}
               | {f"claims_{k.replace(' ', '_')}": int((claims.kind == k).sum()) for k in KINDS})
    counts = verdict_counts(claims)
    summary_figure(counts, root / FIGURES / f"{SUMMARY_FIGURE}.png")
    for prefix in REPORTS:
        write_text(root / f"reports/{prefix}.md", report_page(root, prefix, claims, beyond))
    text = summary_page(root, claims, beyond, counts)
    write_text(root / "reports/README.md", text)
    return text


if __name__ == "__main__":  # the `report` DVC stage
    build_report(".")
