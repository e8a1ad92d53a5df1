"""Notebook parameter validation: one function every notebook calls before it writes anything.

A notebook's first code cell (tagged ``parameters``) assigns plain variables; papermill may inject
overrides after it. The notebook then calls::

    params = validate_params(MyNotebookParams, globals())

``MyNotebookParams`` is a pydantic dataclass declared with :func:`notebook_params`, so types,
bounds (``NonNegativeInt``...) and choices (``Literal[...]``) are declared once, next to their
defaults, and an unknown name, a wrong type, a negative count or an unknown choice stops the
notebook with a message naming the parameter and what is allowed.
"""
from __future__ import annotations

import dataclasses
import types
import typing

import pydantic
from pydantic.dataclasses import dataclass as _pydantic_dataclass

__all__ = ["ParameterError", "notebook_params", "validate_params", "notebook_namespace"]

# Names IPython and papermill put into a kernel's globals that are not parameters.
_KERNEL_NAMES = {"In", "Out", "get_ipython", "exit", "quit", "open"}


class ParameterError(ValueError):
    """A notebook parameter is unknown, of the wrong type, or out of its allowed range."""


def notebook_params(cls):
    """Class decorator: a frozen, strict pydantic dataclass that forbids unknown fields."""
    config = pydantic.ConfigDict(strict=True, extra="forbid")
    return _pydantic_dataclass(frozen=True, config=config)(cls)


def notebook_namespace(namespace: dict) -> dict:
    """The plain variables of a notebook namespace: no modules, functions, classes or IPython names."""
    return {
        name: value
        for name, value in namespace.items()
        if not name.startswith("_")
        and name not in _KERNEL_NAMES
        and not isinstance(value, types.ModuleType)
        and not callable(value)  # functions, classes and other imported helpers
    }


def _allowed(field: dataclasses.Field) -> str:
    hint = field.type
    if typing.get_origin(hint) is typing.Literal:
        return "one of " + ", ".join(repr(v) for v in typing.get_args(hint))
    return str(hint)


def validate_params(config_cls, namespace: dict):
    """Build ``config_cls`` from the notebook variables in ``namespace``, or raise ParameterError.

    Every problem is reported at once: unknown names (with the list of allowed names), wrong
    types and out-of-range values (with pydantic's description of what is allowed).
    """
    fields = {f.name: f for f in dataclasses.fields(config_cls)}
    values = notebook_namespace(namespace)
    problems = [
        f"unknown parameter {name!r}; allowed parameters: {', '.join(fields)}"
        for name in values
        if name not in fields
    ]
    known = {name: value for name, value in values.items() if name in fields}
    try:
        config = config_cls(**known)
    except pydantic.ValidationError as err:
        config = None
        for e in err.errors():
            name = ".".join(str(p) for p in e["loc"]) or "?"
            allowed = f" (declared type: {_allowed(fields[name])})" if name in fields else ""
            problems.append(f"parameter {name!r} = {e.get('input')!r}: {e['msg']}{allowed}")
    if problems:
        raise ParameterError(
            f"invalid parameters for {config_cls.__name__}:\n  - " + "\n  - ".join(problems)
        )
    return config
