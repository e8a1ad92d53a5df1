"""Multi-robot lane driving (report R2): the ground-truth PyBullet simulator and its dataset.

- :mod:`~reprolib.lane.track`: the closed 3-lane stadium track and its (s, d, lane) coordinates.
- :mod:`~reprolib.lane.behaviour`: per-robot FSM (IDM following, MOBIL lane changes) and lane centring.
- :mod:`~reprolib.lane.simulator`: :class:`LaneScenario` (from a seed) and :class:`LaneSimulator`.
- :mod:`~reprolib.lane.dataset`: the ``.npz`` format with a schema check, Tables 2.1/2.2, section 2.4
  preprocessing, scenario-level splits.
"""
from .behaviour import STATE_NAMES, BehaviourParams, ControllerParams, LaneBehaviour, State
from .dataset import (delta_ranges, deltas, downsample_majority, load_run, minmax_scale, minmax_unscale,
                      position_ranges, save_run, scenario_from_dataset, split_by_scenario)
from .simulator import LaneScenario, LaneSimulator, RobotParams, real_time_factor, simulate
from .track import Track, wrap_angle

__all__ = [
    "STATE_NAMES", "BehaviourParams", "ControllerParams", "LaneBehaviour", "State",
    "delta_ranges", "deltas", "downsample_majority", "load_run", "minmax_scale", "minmax_unscale",
    "position_ranges", "save_run", "scenario_from_dataset", "split_by_scenario",
    "LaneScenario", "LaneSimulator", "RobotParams", "real_time_factor", "simulate",
    "Track", "wrap_angle",
]
