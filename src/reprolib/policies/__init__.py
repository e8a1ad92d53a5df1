"""Control policies of R1: :mod:`~reprolib.policies.lqr` (eq. 17-20), :mod:`~reprolib.policies.nn`
(neural-network state feedback), :mod:`~reprolib.policies.cmaes` (policy search) and
:mod:`~reprolib.policies.trajectories` (datasets). Import from the submodules."""
