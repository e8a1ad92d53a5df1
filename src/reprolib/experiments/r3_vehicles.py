"""R3 sections 4.1-4.3 and 4.10: the two vehicles and the episode start (notebook ``r3/10_vehicles``).

Measures what the report states about its vehicles on our stand-ins: the car's top speed and turning
radius (PyBullet, :mod:`reprolib.envs.car`), the Mariner's cruise speed and a rudder-step turn
(:mod:`reprolib.envs.mariner`), the scale relations of section 4.3 as the envs implement them, the
start-pose ranges of section 4.10 from many seeded resets, and the raw cost of one env step of each
vehicle (one process, no learning) split into action / simulation / sensors.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd
from pydantic import PositiveFloat, PositiveInt, NonNegativeInt

from ..envs import car as car_module
from ..envs import mariner
from ..envs.registry import make
from ..envs import path_following as pf
from ..pipeline.params import notebook_params
from ..rl import a3c
from .r3_path_following import VEHICLE_ENVS, VEHICLE_NAMES


@notebook_params
class VehiclesParams:
    seed: NonNegativeInt = 0            # seeds the start-pose draws and the random steering of the cost run
    drive_seconds: PositiveFloat = 6.0  # car drives (top speed, full-lock circle); paper profile 15
    ship_seconds: PositiveFloat = 600.0  # Mariner rudder-step turn, s
    n_resets: PositiveInt = 50          # env resets per vehicle for the start ranges
    cost_steps: PositiveInt = 200       # env steps per vehicle for the raw step cost
    output_root: str = "scratch"


def car_facts(seconds: float) -> tuple[dict, dict, dict]:
    top = car_module.measure_top_speed(seconds=seconds)
    turn = car_module.measure_turning_radius(seconds=seconds)
    facts = {"top_speed_m_s": top["top_speed"], "t_95_s": top["t_95"],
             "turning_radius_front_axle_m": turn["radius_front_axle"],
             "turning_radius_center_m": turn["radius_center"], "turning_radius_rear_axle_m": turn["radius_rear_axle"],
             "geometric_front_axle_m": turn["geometric_front_axle"], "geometric_rear_axle_m": turn["geometric_rear_axle"],
             "full_lock_speed_m_s": turn["speed"]}
    return facts, top, turn


def ship_turn(seconds: float, rudder_deg: float = 20.0) -> pd.DataFrame:
    """The Mariner from cruise with a commanded rudder step of ``rudder_deg`` (positive: to port)."""
    prm = mariner.MarinerParams(dt=1.0)
    n = int(round(seconds / prm.dt))
    states = mariner.simulate(mariner.initial_state(), np.full(n, math.radians(rudder_deg)), prm)
    u, v = states[:, 0], states[:, 1]
    return pd.DataFrame({"t_s": np.arange(len(states)) * prm.dt, "x_m": states[:, 3], "y_m": states[:, 4],
                         "psi_deg": np.degrees(states[:, 5]), "speed_m_s": np.hypot(mariner.U0_DEFAULT + u, v),
                         "rudder_deg": np.degrees(mariner.rudder_command_frame(states[:, 6]))})


def start_draws(vehicle: str, n: int, seed: int) -> pd.DataFrame:
    """Lateral offset (m, signed e at reset) and heading error (deg) of ``n`` seeded resets."""
    env = make(VEHICLE_ENVS[vehicle])
    rows = []
    for k in range(n):
        _, info = env.reset(seed=seed + k)
        rows.append({"vehicle": VEHICLE_NAMES[vehicle], "offset_m": info["e"], "heading_deg": math.degrees(info["alpha"])})
    env.close()
    return pd.DataFrame(rows)


def step_cost(vehicle: str, n_steps: int, seed: int) -> dict:
    """Mean wall-clock of one ``env.step`` (uniform random commands, resets every 300 steps excluded),
    and its action / simulation / sensors split (see :mod:`reprolib.envs.path_following`)."""
    env = make(VEHICLE_ENVS[vehicle])
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    phases = env.unwrapped.phase_seconds
    before, total = dict(phases), 0.0
    for k in range(n_steps):
        if k and k % pf.EPISODE_STEPS == 0:
            env.reset()
        a = rng.uniform(-1, 1, size=1)
        t0 = time.perf_counter()
        env.step(a)
        total += time.perf_counter() - t0
    spent = {k: (phases[k] - before[k]) / n_steps for k in phases}
    env.close()
    return {"model": VEHICLE_NAMES[vehicle], "step_s": total / n_steps, **{f"{k}_s": v for k, v in spent.items()}}


def scale_facts() -> dict:
    """Section 4.3 as implemented: path scale, e scale, control steps and the start offset ranges."""
    ship, car = make(VEHICLE_ENVS["ship"]).unwrapped, make(VEHICLE_ENVS["car"]).unwrapped
    facts = {"path_scale_ship_over_car": ship.path.length / car.path.length, "e_scale_ship": ship.e_scale,
             "time_step_ratio": ship.dt / car.dt, "car_time_step_s": car.dt, "ship_time_step_s": ship.dt,
             "car_start_offset_max_m": car.start_offset, "ship_start_offset_max_m": ship.start_offset,
             "start_heading_max_deg": math.degrees(car.start_heading)}
    ship.close()
    car.close()
    return facts


def a3c_facts() -> dict:
    """Table 1 and section 4.7 as our A3C builds them: the default config and the networks' layers."""
    import torch

    config = a3c.A3CConfig()
    actor, critic = a3c.build_networks(config, 4, 1)
    with torch.no_grad():
        mu, sigma = actor(torch.tensor([[50.0, -50.0, 3.0, -3.0]]))
    return {"a3c_actor_lr": config.actor_lr, "a3c_critic_lr": config.critic_lr, "a3c_gamma": config.gamma,
            "a3c_entropy_beta": config.entropy_beta, "a3c_actor_layers": len(config.actor_hidden),
            "a3c_critic_layers": len(config.critic_hidden), "a3c_actor_width": min(config.actor_hidden),
            "a3c_critic_width": min(config.critic_hidden),
            "a3c_actor_relu": int(all(isinstance(m, torch.nn.ReLU) for m in actor.trunk[1::2])),
            "a3c_mu_in_unit_interval": int(bool(abs(float(mu)) <= 1.0)), "a3c_sigma_positive": int(bool(float(sigma) > 0)),
            "a3c_critic_outputs": critic.value.out_features}


def a3c_table1() -> "pd.DataFrame":
    """Table 1 as our A3C's defaults (``reprolib.rl.a3c.A3CConfig``), in the paper table's layout."""
    c = a3c.A3CConfig()
    rows = {"learning_rate_actor": c.actor_lr, "learning_rate_critic": c.critic_lr,
            "hidden_layers": len(c.actor_hidden), "neurons_per_layer_actor": c.actor_hidden[0],
            "neurons_per_layer_critic": c.critic_hidden[0], "discount_gamma": c.gamma, "entropy_beta": c.entropy_beta,
            "t_max_steps (not in Table 1)": c.t_max, "optimiser (not in Table 1)": "Adam, shared, fused"}
    return pd.DataFrame({"parameter": list(rows), "value": list(rows.values())})
