"""Which seed a one-seed figure shows, and why: shared by every report's figures (R2's closed-loop paths,
R3's path-following performance), so that a caption never says "first seed" without a reason."""
from __future__ import annotations

import math


def representative_seed(values: dict[int, float], metric: str = "plateau", unit: str = "",
                        fmt: str = ".2f") -> tuple[int, str]:
    """The seed whose ``metric`` is the median of ``values`` (``seed -> value``; for an even count the
    lower-middle one; of several seeds with that value the smallest), and a short reason for a caption, e.g.
    ``"seed 2: median plateau of 3 runs (0.91)"`` or, with ``metric="closed-loop ADE", unit=" m"``,
    ``"seed 1: median closed-loop ADE of 3 runs (0.42 m)"``. NaN values are not candidates; an infinite
    value (a diverged run) is, and sorts to its end."""
    finite = {int(s): float(v) for s, v in values.items() if not math.isnan(float(v))}
    if not finite:
        raise ValueError(f"representative_seed needs at least one non-NaN {metric}, got {dict(values)!r}")
    n = len(finite)
    value = sorted(finite.values())[(n - 1) // 2]
    seed = min(s for s, v in finite.items() if v == value)
    if n == 1:
        what = "the only run"
    elif n % 2:
        what = f"median {metric} of {n} runs"
    else:
        what = f"lower-middle (median) {metric} of {n} runs"
    dropped = len(values) - n
    extra = f", {dropped} without a {metric}" if dropped else ""
    return seed, f"seed {seed}: {what} ({value:{fmt}}{unit}{extra})"
