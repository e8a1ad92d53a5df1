"""``.npz`` artifacts: a deterministic writer, a reader with clear errors, and one schema checker.

Used by the R1 trajectory datasets (:mod:`reprolib.policies.trajectories`), the R2 lane runs
(:mod:`reprolib.lane.dataset`) and ``Run.arrays``. A schema is ``{key: (dtype, shape)}``: ``dtype`` is
a NumPy dtype or :data:`STR` (any unicode string dtype); ``shape`` is a tuple whose entries are ints or
``None`` (any length). Every problem is reported with the file (or source) name and what was expected.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Mapping

import numpy as np

from .atomic import atomic_path

STR = "str"

# np.savez stamps each zip entry with the current time, so saving the same arrays a second later gives
# other bytes (and DVC sees a changed output). This writer is np.savez's format with a fixed timestamp.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def write_npz(path: Path | str, arrays: Mapping) -> Path:
    """Atomically write ``arrays`` as an uncompressed ``.npz`` (``np.load`` reads it; no pickles) whose
    bytes depend only on the keys, their order and the arrays."""
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for key, value in arrays.items():
                with zf.open(zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_EPOCH), "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)
    return Path(path)


def read_npz(path: Path | str) -> dict:
    """All arrays of an ``.npz`` file (no pickles); ``ValueError`` naming the file if it is truncated,
    corrupt or not an ``.npz`` at all (``FileNotFoundError`` is passed through)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except FileNotFoundError:
        raise
    except Exception as exc:                     # truncated / corrupt zip, bad member, pickled object ...
        raise ValueError(f"{path}: not a readable .npz file, truncated or corrupt? "
                         f"({type(exc).__name__}: {exc})") from exc


def _shape_text(shape) -> str:
    return "(" + ", ".join("?" if s is None else str(s) for s in shape) + (",)" if len(shape) == 1 else ")")


def check_schema(arrays: Mapping, schema: Mapping, source: str, allow_extra: bool = False) -> None:
    """Raise ``ValueError`` naming ``source`` and the first key that breaks ``schema``: a missing key,
    an unexpected one (unless ``allow_extra``), a wrong dtype or a wrong shape."""
    missing = [k for k in schema if k not in arrays]
    if missing:
        raise ValueError(f"{source}: missing key(s) {', '.join(missing)}; required: {', '.join(schema)}")
    extra = sorted(set(arrays) - set(schema))
    if extra and not allow_extra:
        raise ValueError(f"{source}: unexpected key(s) {', '.join(extra)}; allowed: {', '.join(schema)}")
    for key, (dtype, shape) in schema.items():
        a = arrays[key]
        kind = getattr(a, "dtype", None)
        ok = kind is not None and (kind.kind == "U" if dtype == STR else kind == np.dtype(dtype))
        if not ok:
            want = "a unicode string" if dtype == STR else str(np.dtype(dtype))
            raise ValueError(f"{source}: {key} has dtype {kind if kind is not None else type(a).__name__}, "
                             f"expected {want}")
        got = a.shape
        if len(got) != len(shape) or any(s is not None and g != s for g, s in zip(got, shape)):
            raise ValueError(f"{source}: {key} has shape {got}, expected {_shape_text(shape)}")
