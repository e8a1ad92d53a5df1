"""Figure helpers, one module per report (:mod:`~reprolib.plotting.r1`, :mod:`~reprolib.plotting.r3`;
R2's live beside its experiments), so that editing one report's figures reruns no other report's stage."""
