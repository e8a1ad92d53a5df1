"""The reports' environments registered with gymnasium under ``reprolib/`` (on import of this module).

Kept out of ``reprolib.envs.__init__`` so that importing one env module (e.g. the cartpole of R1) does
not make a stage depend on the others (the PyBullet car of R3): only code that makes envs by id
imports this registry.
"""
import gymnasium as gym

ENV_IDS = {
    "reprolib/CartPole-v0": "reprolib.envs.cartpole:CartPoleEnv",
    "reprolib/MarinerPath-v0": "reprolib.envs.path_following:MarinerPathEnv",
    "reprolib/CarPath-v0": "reprolib.envs.car:CarPathEnv",
}
EPISODE_STEPS = {"reprolib/CartPole-v0": 250, "reprolib/MarinerPath-v0": 300, "reprolib/CarPath-v0": 300}

for _env_id, _entry_point in ENV_IDS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=_entry_point, max_episode_steps=EPISODE_STEPS[_env_id])


def make(env_id: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` restricted to reprolib's envs, with the allowed ids in the error."""
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env {env_id!r}; allowed: {', '.join(ENV_IDS)}")
    return gym.make(env_id, **kwargs)
