"""Multi-robot lane driving (report R2): the ground-truth PyBullet simulator, its dataset and surrogates.

- :mod:`~reprolib.lane.track`: the closed 3-lane stadium track and its (s, d, lane) coordinates.
- :mod:`~reprolib.lane.behaviour`: per-robot FSM (IDM following, MOBIL lane changes) and lane centring.
- :mod:`~reprolib.lane.simulator`: :class:`LaneScenario` (from a seed) and :class:`LaneSimulator`.
- :mod:`~reprolib.lane.dataset`: the ``.npz`` format with a schema check, Tables 2.1/2.2, section 2.4
  preprocessing, scenario-level splits.
- :mod:`~reprolib.lane.windows`, :mod:`~reprolib.lane.graphs`, :mod:`~reprolib.lane.surrogates`,
  :mod:`~reprolib.lane.training`, :mod:`~reprolib.lane.rollout`: the learned surrogates.
- :mod:`~reprolib.lane.baselines`: kinematic baselines (stand still, constant velocity, CTRV), open and closed loop.
- :mod:`~reprolib.lane.metrics`: closed-loop metrics that tell phase drift from leaving the lane.
- :mod:`~reprolib.lane.pose_reward`: chapter 4's six reward terms (section 4.3), :class:`RewardParams`, the
  expert's analytic score and the reward curves of Figures 4.2-4.8.
- :mod:`~reprolib.lane.pose_env`: chapter 4's pose-generator env over recorded runs, ``reprolib/LanePose-v0``
  (:class:`LanePoseEnv`), and :class:`LanePoseVecEnv`, many robots in one NumPy step (an SB3 VecEnv).

Import from the submodules (this file imports nothing, so a stage depends only on what it uses).
"""
