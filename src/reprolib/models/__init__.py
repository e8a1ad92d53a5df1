"""Learned dynamics models of R1: :mod:`~reprolib.models.one_step` (the one-step model),
:mod:`~reprolib.models.trajectory` (the trajectory-based model, ensembles) and
:mod:`~reprolib.models.normalize` (scalers). Import from the submodules."""
