"""Turn a profile file (e.g. params-quick.yaml) into ``dvc exp run`` ``-S key=value`` flags.

``python -m reprolib.pipeline.profiles params-quick.yaml`` prints
``-S r1_10_cartpole_lqr.n_rollouts=20 ...`` for the Makefile's ``repro-quick`` target.
"""
from __future__ import annotations

import shlex
import sys

import yaml


def flatten(tree: dict, prefix: str = "") -> dict:
    flat = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def set_param_flags(profile: dict, base: dict) -> list[str]:
    """``-S`` flags for every profile value; unknown keys (not in ``base``) are an error."""
    known = flatten(base)
    flags = []
    for name, value in flatten(profile).items():
        if name not in known:
            raise KeyError(f"profile sets unknown parameter {name!r}; params.yaml has: {', '.join(known)}")
        flags += ["-S", f"{name}={yaml.safe_dump(value, default_flow_style=True).strip().removesuffix('...').strip()}"]
    return flags


if __name__ == "__main__":
    with open(sys.argv[1]) as f, open("params.yaml") as g:
        print(shlex.join(set_param_flags(yaml.safe_load(f), yaml.safe_load(g))))
