"""Claim verdicts follow from metrics and rules; the report puts paper beside ours."""
import ast
import json

import pandas as pd
import pytest

from reprolib.pipeline.claims import (KINDS, REGISTRY_COLUMNS, VERDICTS, ClaimError, _load_metrics, evaluate_claims,
                                     load_registry)
from reprolib.pipeline.report import build_report, paper_beside_ours


def registry(rows):
    return pd.DataFrame([{c: r.get(c, "finding" if c == "kind" else "") for c in REGISTRY_COLUMNS} for r in rows])


@pytest.fixture
def metrics_dir(tmp_path):
    (tmp_path / "stage.json").write_text(json.dumps({"mse": 0.5, "n": 3, "blowup": "inf"}))
    return tmp_path


def test_verdicts_are_computed_from_rules(metrics_dir):
    reg = registry([
        dict(id="A", metric="mse", results="stage", rule="mse < 1"),
        dict(id="B", metric="mse", results="stage", rule="mse < 0.1", partly_rule="mse < 1"),
        dict(id="C", metric="n", results="stage", rule="n == 4", partly_rule="n == 5"),
        dict(id="D", metric="mse", results="missing_stage", rule="mse < 1"),
        dict(id="E", metric="mse", results="", rule=""),
        dict(id="F", metric="blowup", results="stage", rule="blowup > 1e10 and not isfinite(blowup)"),
    ])
    out = evaluate_claims(reg, metrics_dir).set_index("id")
    assert out.verdict.to_dict() == {"A": "reproduced", "B": "partly", "C": "not reproduced",
                                     "D": "not yet run", "E": "not yet run", "F": "reproduced"}
    assert out.loc["A", "our_value"] == 0.5
    assert set(out.verdict) <= set(VERDICTS)


def test_rules_read_the_stage_timing_file_too_and_names_must_not_clash(metrics_dir):
    (metrics_dir / "stage_timing.json").write_text(json.dumps({"train_s": 40.0, "stage_wall_s": 9.0}))
    reg = registry([dict(id="T", metric="train_s", results="stage", rule="train_s / n < 20 and mse < 1")])
    out = evaluate_claims(reg, metrics_dir).set_index("id")
    assert out.loc["T", "verdict"] == "reproduced" and out.loc["T", "our_value"] == 40.0
    (metrics_dir / "stage_timing.json").write_text(json.dumps({"mse": 0.1}))
    with pytest.raises(ClaimError, match=r"stage.json and stage_timing.json both define \['mse'\]"):
        evaluate_claims(reg, metrics_dir)


def test_bad_rules_and_missing_metrics_fail_clearly(metrics_dir):
    with pytest.raises(ClaimError, match="metric 'rmse' not in"):
        evaluate_claims(registry([dict(id="X", metric="rmse", results="stage", rule="rmse < 1")]), metrics_dir)
    with pytest.raises(ClaimError, match="cannot evaluate rule 'msee < 1'.*available metrics"):
        evaluate_claims(registry([dict(id="Y", metric="mse", results="stage", rule="msee < 1")]), metrics_dir)
    with pytest.raises(ClaimError, match="cannot evaluate"):
        evaluate_claims(registry([dict(id="Z", metric="mse", results="stage", rule="__import__('os')")]), metrics_dir)


def test_shipped_registry_is_well_formed(root):
    reg = load_registry(root / "data/claims/registry.csv")
    assert set(reg.report) == {"R1", "R2", "R3"}
    assert all(reg.metric.map(str.isidentifier))
    assert all(reg.rule[reg.results != ""] != ""), "a claim bound to results needs a rule"
    assert set(reg.kind) == set(KINDS)


def _names(rule: str) -> set[str]:
    return {n.id for n in ast.walk(ast.parse(rule, mode="eval")) if isinstance(n, ast.Name)} - {"abs", "min", "max",
                                                                                               "log10", "isfinite"}


@pytest.mark.parametrize("path", ["data/claims/registry.csv", "data/claims/beyond.csv"])
def test_every_rule_can_decide_and_reads_metrics_its_results_file_has(root, path):
    """No rule is a constant (it could never change its verdict), and every name a rule or metric uses is
    in the committed results file (stage metrics plus its timing twin) it points to."""
    rows = pd.read_csv(root / path, dtype=str, keep_default_na=False)
    for row in rows[rows.results != ""].itertuples():
        for rule in filter(None, (row.rule, getattr(row, "partly_rule", ""))):
            assert _names(rule), f"{row.id}: rule {rule!r} is a constant"
        results = root / "reports/metrics" / f"{row.results}.json"
        if not results.exists():
            continue        # a stage that has not run yet: its claims read "not yet run"
        available = set(_load_metrics(results))
        timing = results.with_name(f"{row.results}_timing.json")
        if timing.exists():
            available |= set(_load_metrics(timing))
        used = {row.metric} | set().union(*(_names(r) for r in (row.rule, getattr(row, "partly_rule", "")) if r))
        assert used <= available, f"{row.id}: {sorted(used - available)} not in {results.name} (or its timing twin)"


def test_every_tested_claim_names_its_evidence_and_every_untested_one_says_why(root):
    reg = load_registry(root / "data/claims/registry.csv")
    tested = reg[reg.results != ""]
    assert (tested.evidence != "").all(), tested.loc[tested.evidence == "", "id"].tolist()
    untested = reg[reg.results == ""]
    assert (untested.kind_reason != "").all(), untested.loc[untested.kind_reason == "", "id"].tolist()


def test_registry_refuses_unknown_kinds_and_unexplained_setup_claims(tmp_path):
    good = registry([dict(id="A", report="R1", kind="setup", kind_reason="configuration")])
    good.to_csv(tmp_path / "ok.csv", index=False)
    assert load_registry(tmp_path / "ok.csv").kind.tolist() == ["setup"]
    registry([dict(id="A", kind="obvious")]).to_csv(tmp_path / "kind.csv", index=False)
    with pytest.raises(ClaimError, match=r"claims \['A'\] have an unknown kind; allowed: finding, setup"):
        load_registry(tmp_path / "kind.csv")
    registry([dict(id="B", kind="setup")]).to_csv(tmp_path / "reason.csv", index=False)
    with pytest.raises(ClaimError, match="without a kind_reason"):
        load_registry(tmp_path / "reason.csv")


def test_registry_refuses_duplicates_and_missing_columns(tmp_path):
    path = tmp_path / "reg.csv"
    registry([dict(id="A"), dict(id="A")]).to_csv(path, index=False)
    with pytest.raises(ClaimError, match="duplicated claim ids"):
        load_registry(path)
    pd.DataFrame({"id": ["A"]}).to_csv(path, index=False)
    with pytest.raises(ClaimError, match="missing columns"):
        load_registry(path)


def test_paper_beside_ours_aligns_rows_and_keeps_extras():
    paper = pd.DataFrame({"depth": ["0", "1"], "mse": ["0.839", "1.30"]})
    ours = pd.DataFrame({"depth": ["1", "0"], "mse": ["1.1", "0.7"], "n_seeds": ["3", "3"]})
    out = paper_beside_ours(paper, ours, ["depth"], ["mse"])
    assert list(out.columns) == ["depth", "mse (paper)", "mse (ours)", "mse ratio (ours/paper)", "n_seeds"]
    assert out["mse ratio (ours/paper)"].tolist() == ["0.834", "0.846"]
    assert out["mse (ours)"].tolist() == ["0.7", "1.1"]
    ours_extra = pd.DataFrame({"depth": ["9", "0", "5"], "mse": ["3", "0.7", "1"]})
    out = paper_beside_ours(pd.DataFrame({"depth": ["5", "0"], "mse": ["1.32", "0.839"]}), ours_extra, ["depth"], ["mse"])
    assert out.depth.tolist() == ["5", "0", "9"]  # paper order, then rows only we have
    assert out["mse (paper)"].tolist() == ["1.32", "0.839", "-"]
    assert out["mse ratio (ours/paper)"].tolist() == ["0.758", "0.834", "-"]
    text_only = paper_beside_ours(pd.DataFrame({"k": ["a"], "v": ["3 h 33"]}), pd.DataFrame({"k": ["a"], "v": ["2 h"]}),
                                  ["k"], ["v"])
    assert list(text_only.columns) == ["k", "v (paper)", "v (ours)"]   # no ratio where nothing is numeric
    with pytest.raises(ValueError, match="lacks the paper's columns"):
        paper_beside_ours(paper, ours.drop(columns="mse"), ["depth"], ["mse"])


def test_build_report_reads_only_artifacts(tmp_path, root):
    (tmp_path / "data/claims").mkdir(parents=True)
    (tmp_path / "data/paper_values").mkdir()
    (tmp_path / "data/paper_values/tables.yaml").write_text("r1_t: {keys: [k], metrics: [v]}\n")
    (tmp_path / "data/paper_values/r1_t.csv").write_text("k,v\na,1\nb,2\n")
    (tmp_path / "reports/tables").mkdir(parents=True)
    (tmp_path / "reports/tables/r1_t.csv").write_text("k,v\na,1.5\n")
    (tmp_path / "reports/metrics").mkdir()
    (tmp_path / "reports/metrics/s.json").write_text('{"v": 1.5, "w": 30.0}')
    registry([
        dict(id="R1-01", report="R1", claim="v is small", metric="v", results="s", rule="v < 2", paper_value="1",
             evidence="table:r1_t"),
        dict(id="R1-02", report="R1", claim="w is 3", metric="w", results="s", rule="w < 4", partly_rule="w < 40",
             paper_value="3"),
        dict(id="R1-03", report="R1", claim="the track fits", kind="setup", kind_reason="fitted"),
        dict(id="R2-01", report="R2", claim="later", issue="15"),
        dict(id="R2-02", report="R2", claim="never", kind_reason="nothing can test it"),
    ]).to_csv(tmp_path / "data/claims/registry.csv", index=False)
    (tmp_path / "reports/figures").mkdir(parents=True)
    (tmp_path / "reports/figures/r1_uncited.png").write_bytes(b"\x89PNG")
    (tmp_path / "data/claims/beyond.csv").write_text(
        "id,report,finding,metric,results,rule,evidence\nB1-01,R1,v is below w,v,s,v < w,table:r1_t\n")
    summary = build_report(tmp_path)
    page = (tmp_path / "reports/r1.md").read_text()
    assert "| k   | v (paper)   | v (ours)    |" in page and "| b   | 2           | not yet run |" in page
    assert "[R1-02](r1.md#r1-02)" in summary and "10x" in summary and "unexplained" in summary   # discrepancy
    assert "| B1-01 | R1: v is below w | 1.5" in summary and "holds" in summary
    assert "[R2-01](r2.md#r2-01)" in summary and "R2 part 2" in summary                       # not built yet
    assert "R2-02: nothing can test it" in summary                                            # and why
    assert "Supports [R1-01](#r1-01)." in page and '<a id="r1-01"></a>R1-01' in page
    assert "Supports no claim" in page.split("### r1_uncited")[1]                          # an uncited figure says so
    assert "[`v`](metrics/s.json)" in page                                                  # claim -> metric file
    index = summary.split("## Claim index")[1]                                               # claim -> figure, one click
    assert "[R1-01](r1.md#r1-01)" in index and "[r1_t](tables/r1_t.md)" in index
    assert (tmp_path / "reports/figures/summary_verdicts.png").read_bytes()[:4] == b"\x89PNG"
    counts = json.loads((tmp_path / "reports/metrics/report.json").read_text())
    assert counts["findings_reproduced"] == 1 and counts["findings_partly"] == 1 and counts["claims_setup"] == 1
    assert (tmp_path / "reports/claims.csv").exists()


def test_a_header_only_beyond_file_gives_an_empty_findings_table(tmp_path):
    from reprolib.pipeline.report import evaluate_beyond

    path = tmp_path / "beyond.csv"
    path.write_text("id,report,finding,metric,results,rule,evidence\n")
    table = evaluate_beyond(path, tmp_path)
    assert table.empty and {"report", "our_value", "holds"} <= set(table.columns)
    assert table[table.report == "R1"].empty                      # what report_page does with it
    assert list(evaluate_beyond(tmp_path / "missing.csv", tmp_path).columns) == list(table.columns)


def test_r3_claims_name_the_flagged_runs_they_rest_on(tmp_path):
    from reprolib.pipeline.report import flagged_runs, run_flags

    (tmp_path / "reports/tables").mkdir(parents=True)
    (tmp_path / "reports/tables/r3_a3c_run_diagnosis.csv").write_text(
        "profile,run,seed,episodes,plateau,reaches_level,collapsed\n"
        "table1,car_straight,0,600,0.9,True,False\ntable1,car_straight,2,600,0.1,False,False\n"
        "table1,ship_straight,0,600,0.3,False,True\ntable1,ship_straight_1s,0,600,0.9,True,False\n"
        "actor_lr_1e-4,ship_straight_1s,0,600,0.2,False,True\n")
    assert flagged_runs(tmp_path, "actor_lr_1e-4") == {"ship_straight_1s": ["ship_straight_1s seed 0: collapsed and did not reach 0.8"]}
    flagged = flagged_runs(tmp_path)
    assert flagged == {"car_straight": ["car_straight seed 2: did not reach 0.8"],
                       "ship_straight": ["ship_straight seed 0: collapsed and did not reach 0.8"], "ship_straight_1s": []}
    claim = pd.Series({"metric": "car_scratch_episodes_to_converge", "rule": "ship_straight_1s_plateau > 0.5",
                       "partly_rule": ""})
    assert run_flags(claim, flagged) == "car_straight seed 2: did not reach 0.8"   # alias; 1s is another run
    ratio = pd.Series({"metric": "ship_over_car_episodes_to_converge", "rule": "ship_over_car_episodes_to_converge > 2",
                       "partly_rule": ""})                                         # both sides of the ratio
    assert run_flags(ratio, flagged) == ("ship_straight seed 0: collapsed and did not reach 0.8; "
                                         "car_straight seed 2: did not reach 0.8")


def test_one_seed_r3_figures_say_whether_the_seed_shown_is_flagged(tmp_path):
    from reprolib.pipeline.report import figure_run_flags, flagged_runs_by_profile

    (tmp_path / "reports/tables").mkdir(parents=True)
    (tmp_path / "reports/tables/r3_a3c_run_diagnosis.csv").write_text(
        "profile,run,seed,episodes,plateau,reaches_level,collapsed\n"
        "table1,car_straight,0,600,0.06,False,True\ntable1,car_straight,1,600,0.6,False,False\n"
        "table1,car_straight,2,600,0.06,False,True\nactor_lr_1e-4,car_straight,1,600,0.96,True,False\n")
    flagged = flagged_runs_by_profile(tmp_path)
    line = figure_run_flags(flagged, "r3_fig22_car_learning_progress", "... seed 2: median plateau of 3 runs (0.06).")
    assert line == (" Runs of car_straight flagged in `r3_a3c_run_diagnosis`: car_straight seed 0: collapsed and did "
                    "not reach 0.8; car_straight seed 1: did not reach 0.8; car_straight seed 2: collapsed and did not "
                    "reach 0.8 (the seed shown).")
    assert figure_run_flags(flagged, "r3_fig22_car_learning_progress_lr1e4", "seed 1: ...") == (
        " No run of car_straight is flagged in `r3_a3c_run_diagnosis`.")              # the declared profile's runs
    assert figure_run_flags(flagged, "r3_fig23_car_straight_performance", "seed 1: median") == (
        " Runs of car_straight flagged in `r3_a3c_run_diagnosis`: car_straight seed 0: collapsed and did not reach "
        "0.8; car_straight seed 1: did not reach 0.8 (the seed shown); car_straight seed 2: collapsed and did not "
        "reach 0.8.")
    (tmp_path / "reports/tables/r3_a3c_run_diagnosis.csv").write_text(
        "profile,run,seed,episodes,plateau,reaches_level,collapsed\n"
        "table1,car_straight,0,600,0.06,False,True\ntable1,car_straight,1,600,0.9,True,False\n")
    flagged = flagged_runs_by_profile(tmp_path)
    assert figure_run_flags(flagged, "r3_fig22_car_learning_progress", "first seed (1: every seed ...)") == (
        " Runs of car_straight flagged in `r3_a3c_run_diagnosis`: car_straight seed 0: collapsed and did not reach "
        "0.8. The seed shown (1) is not flagged.")
    assert figure_run_flags(flagged, "r3_fig21_car_straight_training", "") == ""     # shows every seed already
    assert figure_run_flags(flagged, "r3_fig25_car_curved_performance", "seed 0") == ""   # run not in the table


def test_declared_variant_verdicts_use_the_same_rule_on_the_variant_stage(metrics_dir):
    (metrics_dir / "stage_lr1e4.json").write_text(json.dumps({"mse": 0.05, "n": 3, "blowup": "inf"}))
    reg = registry([dict(id="A", metric="mse", results="stage", rule="mse < 0.1", partly_rule="mse < 1"),
                    dict(id="B", metric="mse", results="other", rule="mse < 1")])
    out = evaluate_claims(reg, metrics_dir, variant_stages={"stage_lr1e4", "other_lr1e4"}).set_index("id")
    assert out.loc["A", "verdict"] == "partly" and out.loc["A", "verdict_actor_lr_1e-4"] == "reproduced"
    assert out.loc["B", "verdict_actor_lr_1e-4"] == "not yet run"          # a variant stage that has not run
    none = evaluate_claims(reg, metrics_dir).set_index("id")               # no variant stage: no verdict
    assert (none["verdict_actor_lr_1e-4"] == "").all()


def test_a_rule_can_read_another_reading_of_the_runs(metrics_dir):
    from reprolib.pipeline.claims import verdict

    (metrics_dir / "pen.json").write_text(json.dumps({"car_beta01_chatter": 0.5, "car_beta01_per_s_chatter": 0.05}))
    row = dict(id="P", metric="car_beta01_chatter", results="pen", rule="car_beta01_chatter < 0.1", partly_rule="")
    assert verdict(row, metrics_dir)[0] == "not reproduced"
    assert verdict(row, metrics_dir, rename={"_per_s": ""}) == ("reproduced", 0.05)


def test_explanations_name_the_variants_that_close_a_gap(tmp_path, monkeypatch):
    from reprolib.pipeline import claims as C

    monkeypatch.setattr(C, "ABLATIONS", {"stage": "abl"})
    (tmp_path / "stage.json").write_text(json.dumps({"mse": 5.0}))
    (tmp_path / "abl.json").write_text(json.dumps({"today__mse": 5.0, "gains__mse": 0.9, "pairs__mse": 3.0,
                                                   "pairs__other": 1.0}))
    reg = registry([dict(id="A", metric="mse", results="stage", rule="mse < 1", paper_value="0.8"),
                    dict(id="B", metric="mse", results="stage", rule="mse < 0.1", paper_value="0.05"),
                    dict(id="C", metric="mse", results="stage", rule="mse < 10", paper_value="1")])
    out = C.add_explanations(evaluate_claims(reg, tmp_path), tmp_path).set_index("id")
    assert out.loc["A", "explanation"].startswith("closed by gains ")
    assert out.loc["B", "explanation"] == "unexplained: no variant of abl closes the gap; closest: gains (18x from the paper)"
    assert out.loc["C", "verdict"] == "reproduced" and out.loc["C", "explanation"] == ""     # no gap, nothing to explain
    assert list(out.columns).index("explanation") == list(out.columns).index("verdict") + 1
    # variants that carry the claim's metric over unchanged (and today's rerun) are never the "closest"
    (tmp_path / "abl.json").write_text(json.dumps({"today__mse": 0.06, "gains__mse": 5.0, "pairs__mse": 0.5}))
    out = C.add_explanations(evaluate_claims(reg, tmp_path), tmp_path).set_index("id")
    assert out.loc["B", "explanation"] == "unexplained: no variant of abl closes the gap; closest: pairs (10x from the paper)"
    (tmp_path / "abl.json").write_text(json.dumps({"today__mse": 5.0, "gains__mse": 5.0, "pairs__mse": float("nan")}))
    out = C.add_explanations(evaluate_claims(reg, tmp_path), tmp_path).set_index("id")
    assert out.loc["B", "explanation"] == "unexplained: no variant of abl changes mse"
    # a paper value that is not one number ("23.7 vs 11.8", "1/2/3") gives no "closest" factor
    (tmp_path / "abl.json").write_text(json.dumps({"today__mse": 5.0, "gains__mse": 0.5}))
    for text in ("0.05 vs 0.1", "0.05/0.1/0.2"):
        reg = registry([dict(id="B", metric="mse", results="stage", rule="mse < 0.1", paper_value=text)])
        out = C.add_explanations(evaluate_claims(reg, tmp_path), tmp_path).set_index("id")
        assert out.loc["B", "explanation"] == "unexplained: no variant of abl closes the gap"
    assert C.as_number("0.0125") == 0.0125 and C.as_number("nan") is None and C.as_number("23.7 vs 11.8") is None


def test_report_shows_the_scale_out_projection_once_the_benchmark_has_run(tmp_path):
    from reprolib.pipeline.report import scale_out

    assert scale_out(tmp_path) == []
    bench = tmp_path / "reports/benchmarks"
    bench.mkdir(parents=True)
    (bench / "pipeline_scaling.json").write_text(json.dumps({"ratio": 1.83, "goal": 1.8, "cpu_count": 2, "longest_task": {
        "stage": "r1_60_reacher_trajectories", "task": "nn_d5_train", "seconds": 7200.0}}))
    (bench / "pipeline_scaling_projection.csv").write_text(
        "cores,critical_path_h,shared_cores_h,cpu_bound_h,speedup_shared_cores,critical_path_stages\n"
        "8,3.123456,4.5,1.25,2.0,r1_20 > r1_60\ninf,2.0,2.0,0.0,4.5,r1_20 > r1_60\n")
    text = "\n".join(scale_out(tmp_path))
    assert "serial / processes speed-up 1.83 on 2 CPUs (goal 1.8)" in text
    assert "lower bound at any core count: r1_60_reacher_trajectories / nn_d5_train (2 h)" in text and "| 3.123 " in text
