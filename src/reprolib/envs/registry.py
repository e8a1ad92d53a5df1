"""gymnasium registration of the reports' environments under ``reprolib/``.

Each env module registers its own env when imported (as gymnasium's own envs sit next to their
registration), so importing the cartpole of R1 registers nothing of R3 and a stage depends only on
the env modules it imports. :func:`make` is ``gymnasium.make`` restricted to registered reprolib ids.
"""
import gymnasium as gym

PREFIX = "reprolib/"


def register(env_id: str, entry_point: str, max_episode_steps: int) -> None:
    """Register ``env_id`` once (re-importing a module is a no-op)."""
    if not env_id.startswith(PREFIX):
        raise ValueError(f"reprolib env ids start with {PREFIX!r}, got {env_id!r}")
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps)


def registered() -> list[str]:
    """The reprolib env ids registered so far (by the env modules imported)."""
    return sorted(k for k in gym.registry if k.startswith(PREFIX))


def make(env_id: str, **kwargs) -> gym.Env:
    """``gymnasium.make`` of a registered reprolib env, with the registered ids in the error."""
    if env_id not in registered():
        raise ValueError(f"unknown env {env_id!r}; registered reprolib envs: {', '.join(registered())} "
                         f"(an env registers when its module, e.g. reprolib.envs.cartpole, is imported)")
    return gym.make(env_id, **kwargs)
