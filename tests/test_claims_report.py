"""Claim verdicts follow from metrics and rules; the report puts paper beside ours."""
import json

import pandas as pd
import pytest

from reprolib.pipeline.claims import REGISTRY_COLUMNS, VERDICTS, ClaimError, evaluate_claims, load_registry
from reprolib.pipeline.report import build_report, paper_beside_ours


def registry(rows):
    return pd.DataFrame([{c: r.get(c, "") for c in REGISTRY_COLUMNS} for r in rows])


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
    assert list(out.columns) == ["depth", "mse (paper)", "mse (ours)", "n_seeds"]
    assert out["mse (ours)"].tolist() == ["0.7", "1.1"]
    ours_extra = pd.DataFrame({"depth": ["9", "0", "5"], "mse": ["3", "0.7", "1"]})
    out = paper_beside_ours(pd.DataFrame({"depth": ["5", "0"], "mse": ["1.32", "0.839"]}), ours_extra, ["depth"], ["mse"])
    assert out.depth.tolist() == ["5", "0", "9"]  # paper order, then rows only we have
    assert out["mse (paper)"].tolist() == ["1.32", "0.839", "-"]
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
    (tmp_path / "reports/metrics/s.json").write_text('{"v": 1.5}')
    registry([dict(id="R1-01", report="R1", claim="v is small", metric="v", results="s", rule="v < 2")]).to_csv(
        tmp_path / "data/claims/registry.csv", index=False)
    text = build_report(tmp_path)
    assert "| k   | v (paper)   | v (ours)    |" in text and "| b   | 2           | not yet run |" in text
    assert "reproduced" in text and (tmp_path / "reports/claims.csv").exists()
    assert json.loads((tmp_path / "reports/metrics/report.json").read_text())["claims_reproduced"] == 1
