"""The reports' published tables (``data/paper_values/``) beside ours, as the report page and the
notebooks show them."""
from __future__ import annotations

import pandas as pd


def paper_beside_ours(paper: pd.DataFrame, ours: pd.DataFrame, keys: list[str], metrics: list[str]) -> pd.DataFrame:
    """Paper rows first (in the paper's order), then rows only we have: their keys, then
    ``<metric> (paper)`` beside ``<metric> (ours)``, then any extra columns of ours (seeds, CIs...)."""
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
    order = keys + [f"{m} ({who})" for m in metrics for who in ("paper", "ours")] + extra
    merged = merged[order]
    merged[[f"{m} (paper)" for m in metrics]] = merged[[f"{m} (paper)" for m in metrics]].fillna("-")
    return merged.fillna("not yet run")
