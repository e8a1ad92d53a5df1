"""Control policies: LQR (and, in later work, PID and neural-network policies)."""
from .lqr import lqr_action, lqr_gain

__all__ = ["lqr_action", "lqr_gain"]
