"""The reports' published tables (``data/paper_values/``) beside ours, as the report page, the notebooks
and every ``reports/tables/<published name>.md`` show them."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import yaml

PAPER_VALUES = "data/paper_values"


def _ratio(ours: pd.Series, paper: pd.Series) -> pd.Series:
    """ours / paper, as text with 3 significant digits, where both are numbers and the paper's is not 0; else "-"."""
    o, p = pd.to_numeric(ours, errors="coerce"), pd.to_numeric(paper, errors="coerce")
    ratio = (o / p.where(p != 0)).astype(float)
    return ratio.map(lambda r: "-" if pd.isna(r) else f"{r:.3g}")


def paper_beside_ours(paper: pd.DataFrame, ours: pd.DataFrame, keys: list[str], metrics: list[str]) -> pd.DataFrame:
    """Paper rows first (in the paper's order), then rows only we have: their keys, then
    ``<metric> (paper)`` beside ``<metric> (ours)`` and, where some row has both as numbers,
    ``<metric> ratio (ours/paper)``; then any extra columns of ours (seeds, CIs...)."""
    missing = [c for c in keys + metrics if c not in ours.columns]
    if missing:
        raise ValueError(f"reproduced table lacks the paper's columns {missing}")
    extra = [c for c in ours.columns if c not in keys + metrics and c not in paper.columns]
    # paper rows in the paper's order (a left merge keeps it), then rows only we have
    merged = paper[keys + metrics].merge(ours[keys + metrics + extra], on=keys, how="left", suffixes=(" (paper)", " (ours)"))
    only_ours = ours.merge(paper[keys], on=keys, how="left", indicator=True)
    only_ours = only_ours[only_ours["_merge"] == "left_only"].drop(columns="_merge")
    only_ours = only_ours.rename(columns={m: f"{m} (ours)" for m in metrics})
    merged = pd.concat([merged, only_ours], ignore_index=True)
    order = list(keys)
    for m in metrics:
        order += [f"{m} (paper)", f"{m} (ours)"]
        ratio = _ratio(merged[f"{m} (ours)"], merged[f"{m} (paper)"])
        if (ratio != "-").any():
            merged[f"{m} ratio (ours/paper)"] = ratio
            order.append(f"{m} ratio (ours/paper)")
    merged = merged[order + extra]
    merged[[f"{m} (paper)" for m in metrics]] = merged[[f"{m} (paper)" for m in metrics]].fillna("-")
    return merged.fillna("not yet run")


def published_layout(root: Path | str, name: str) -> dict | None:
    """``{"paper": DataFrame, "keys": [...], "metrics": [...]}`` when ``name`` is a published table
    (``data/paper_values/<name>.csv`` with its key and metric columns in ``tables.yaml``), else None."""
    folder = Path(root) / PAPER_VALUES
    csv, layout = folder / f"{name}.csv", folder / "tables.yaml"
    if not (csv.exists() and layout.exists()):
        return None
    spec = (yaml.safe_load(layout.read_text()) or {}).get(name)
    if not spec:
        return None
    return {"paper": pd.read_csv(csv, dtype=str, keep_default_na=False), **spec}
