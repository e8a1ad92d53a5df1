"""Reinforcement learning of report R3: A3C (:mod:`reprolib.rl.a3c`) and its toy test env
(:mod:`reprolib.rl.toy`, registered as ``reprolib/Tracking1D-v0`` on import)."""
from . import toy
from .a3c import (A3CConfig, A3CResult, Actor, Critic, SharedAdam, WorkerError, checkpoint_path, evaluate,
                  load_checkpoint, timing_summary, train)

__all__ = ["A3CConfig", "A3CResult", "Actor", "Critic", "SharedAdam", "WorkerError", "checkpoint_path",
           "evaluate", "load_checkpoint", "timing_summary", "toy", "train"]
