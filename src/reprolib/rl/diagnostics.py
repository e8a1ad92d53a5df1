"""When has an A3C run collapsed? The one rule, read from the per-update logs of :mod:`reprolib.rl.a3c`.

A run has **collapsed** when, over its last :data:`LAST_EPISODES` episodes (all of them if it is shorter),
the actor's mean action sat at the edge of the box (``|tanh(z)| >`` :data:`reprolib.rl.a3c.SATURATION`) on
at least :data:`COLLAPSE_SHARE` of the steps: ``mean(share_saturated) >= COLLAPSE_SHARE``. There the
gradient through tanh vanishes, so the policy cannot come back; on the path-following tasks the vehicle
circles at full lock. The rule reads the logged actor state only, not the reward: a policy that follows
the path steers at full lock for a few steps after the start at most (a healthy run's share is a few
per cent), a collapsed one on nearly all of them, so the rule does not depend on a reward threshold.
Whether a run *succeeds* (reaches a reward level) is a separate column wherever runs are tabulated.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

LAST_EPISODES = 100
COLLAPSE_SHARE = 0.5


def final_share_saturated(records: pd.DataFrame, last: int = LAST_EPISODES) -> float:
    """Mean ``share_saturated`` of the last ``last`` episode records (in finishing order)."""
    if "share_saturated" not in records:
        raise ValueError("episode records lack 'share_saturated': they predate the per-update diagnostics of "
                         "reprolib.rl.a3c; rerun the stage that trained them")
    if len(records) == 0:
        raise ValueError("no episode records")
    return float(np.mean(records.share_saturated.to_numpy()[-last:]))


def collapsed(records: pd.DataFrame, last: int = LAST_EPISODES, share: float = COLLAPSE_SHARE) -> bool:
    """The collapse rule of the module docstring."""
    return final_share_saturated(records, last) >= share
