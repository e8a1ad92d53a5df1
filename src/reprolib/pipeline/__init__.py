"""The pipeline's own plumbing: parameter validation, artifacts with provenance, claims, report."""
from .artifacts import Run, atomic_path, write_json, write_text
from .claims import evaluate_claims, load_registry
from .params import ParameterError, notebook_params, validate_params

__all__ = [
    "Run", "atomic_path", "write_json", "write_text", "evaluate_claims", "load_registry",
    "ParameterError", "notebook_params", "validate_params",
]
