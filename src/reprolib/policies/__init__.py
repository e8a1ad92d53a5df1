"""Control policies: LQR (eq. 17-20), neural-network state feedback, and CMA-ES policy search."""
from .lqr import lqr_action, lqr_gain, sample_lqr_gains
from .nn import DEPTHS, flatten, forward, layer_sizes, make_policy, n_params, unflatten

__all__ = [
    "lqr_action", "lqr_gain", "sample_lqr_gains",
    "DEPTHS", "flatten", "forward", "layer_sizes", "make_policy", "n_params", "unflatten",
]
