"""The pipeline's own plumbing: parameter validation, atomic artifacts with provenance (used by every
stage, so re-exported here), and, in their own modules, claims, the report, stages and benchmarks."""
from .artifacts import Run, atomic_path, write_json, write_text
from .params import ParameterError, notebook_params, validate_params

__all__ = ["Run", "atomic_path", "write_json", "write_text", "ParameterError", "notebook_params", "validate_params"]
