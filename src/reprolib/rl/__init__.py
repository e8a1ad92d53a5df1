"""Reinforcement learning of report R3: A3C (:mod:`reprolib.rl.a3c`) and its toy test env
(:mod:`reprolib.rl.toy`, registered as ``reprolib/Tracking1D-v0`` on import). Import from the submodules."""
