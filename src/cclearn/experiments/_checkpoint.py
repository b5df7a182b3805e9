"""Resumable runs: each finished trial saved to a folder, and reused when nothing changed.

``cclearn reproduce all --trials 50`` takes hours on a laptop. Inside
:func:`trial_checkpoint`, :func:`~cclearn.experiments._common.run_trials` writes the
result of every trial as it finishes to ``<folder>/<key>.json`` and, on a later run,
takes a trial from there instead of running it again. The key is a SHA-256 over

* the trial function (module and name), its seed and its keyword arguments
  (:func:`joblib.hash`, which hashes the objects without storing them), and
* a fingerprint of the code that computes the result: every ``.py`` file of the installed
  ``cclearn`` package and the versions of Python, NumPy, SciPy, scikit-learn and joblib.

So a stored trial is reused only by the same trial of the same code: an interrupted run
picks up where it stopped, and any change to cclearn starts afresh (old files are left in
the folder; delete it to reclaim the space). Results are stored as JSON, with arrays,
tuples and NumPy scalars tagged so that they come back with their types, bit for bit:
loading never executes code (no pickle). A result that JSON cannot hold is simply not
stored (its trial runs again next time).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import os
import platform
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_output

__all__ = [
    "active_folder",
    "code_fingerprint",
    "decode",
    "encode",
    "load_trial",
    "store_trial",
    "trial_checkpoint",
    "trial_key",
]

_FOLDER: Path | None = None
#: Bumped when the stored layout changes, so that old files are not misread.
FORMAT = 1


@contextlib.contextmanager
def trial_checkpoint(folder: str | os.PathLike | None) -> Iterator[Path | None]:
    """Save and reuse finished trials in ``folder`` (created if missing) inside the block.

    ``None`` does nothing, so that callers can pass an optional folder straight through.
    """
    global _FOLDER
    if folder is None:
        yield None
        return
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise ValueError(f"the checkpoint folder {str(path)!r} is a file, not a folder.")
    path.mkdir(parents=True, exist_ok=True)
    previous, _FOLDER = _FOLDER, path
    try:
        yield path
    finally:
        _FOLDER = previous


def active_folder() -> Path | None:
    """The folder of the enclosing :func:`trial_checkpoint`, or ``None``."""
    return _FOLDER


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """SHA-256 of the cclearn package's Python sources and of the numerical libraries'
    versions: what a trial's result depends on besides its own arguments."""
    import joblib
    import scipy
    import sklearn

    package = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for version in (
        platform.python_version(),
        np.__version__,
        scipy.__version__,
        sklearn.__version__,
        joblib.__version__,
    ):
        digest.update(version.encode() + b"\0")
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode() + b"\0")
        digest.update(source.read_bytes() + b"\0")
    return digest.hexdigest()


def trial_key(function: Any, argument: Any, kwargs: dict[str, Any]) -> str:
    """The file stem under which ``function(argument, **kwargs)`` is stored."""
    import joblib

    name = f"{function.__module__}.{function.__qualname__}"
    digest = hashlib.sha256()
    parts = (str(FORMAT), name, joblib.hash(argument), joblib.hash(kwargs), code_fingerprint())
    for part in parts:
        digest.update(part.encode() + b"\0")
    return f"{function.__name__}-{digest.hexdigest()[:32]}"


# ------------------------------------------------------------------- codec
_TAG = "__cclearn__"


def encode(value: Any) -> Any:
    """``value`` as plain JSON types; :func:`decode` gives it back, types included.

    Raises
    ------
    TypeError
        For an object JSON cannot hold (a custom class, a dict with non-string keys).
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.generic):
        kind = value.dtype
        if kind.kind not in "biuf":
            raise TypeError(f"cannot store a NumPy scalar of dtype {kind}.")
        return {_TAG: "scalar", "dtype": kind.str, "value": _number(value.item())}
    if isinstance(value, (int, float)):
        return _number(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise TypeError(f"cannot store an array of dtype {value.dtype}.")
        flat = [_number(item) for item in value.ravel().tolist()]
        return {_TAG: "array", "dtype": value.dtype.str, "shape": list(value.shape), "data": flat}
    if isinstance(value, tuple):
        return {_TAG: "tuple", "items": [encode(item) for item in value]}
    if isinstance(value, list):
        return [encode(item) for item in value]
    if isinstance(value, dict):
        if not all(isinstance(key, str) for key in value):
            raise TypeError("cannot store a dict whose keys are not all strings.")
        if _TAG in value:
            raise TypeError(f"cannot store a dict with the reserved key {_TAG!r}.")
        return {key: encode(item) for key, item in value.items()}
    raise TypeError(f"cannot store an object of type {type(value).__name__}.")


def _number(value: Any) -> Any:
    # JSON has no NaN or infinity: tag them (floats otherwise round-trip exactly)
    if isinstance(value, float) and not math.isfinite(value):
        return {_TAG: "float", "value": repr(value)}
    return value


def decode(value: Any) -> Any:
    """The inverse of :func:`encode`."""
    if isinstance(value, list):
        return [decode(item) for item in value]
    if not isinstance(value, dict):
        return value
    tag = value.get(_TAG)
    if tag is None:
        return {key: decode(item) for key, item in value.items()}
    if tag == "float":
        return float(value["value"])
    if tag == "scalar":
        return np.dtype(value["dtype"]).type(decode(value["value"]))
    if tag == "array":
        data = [decode(item) for item in value["data"]]
        return np.array(data, dtype=np.dtype(value["dtype"])).reshape(value["shape"])
    if tag == "tuple":
        return tuple(decode(item) for item in value["items"])
    raise ValueError(f"unknown tag {tag!r} in a stored trial.")


# ------------------------------------------------------------------- files
def load_trial(folder: Path, key: str) -> tuple[bool, Any]:
    """``(True, result)`` if ``folder`` holds the trial ``key``, else ``(False, None)``.

    A file that cannot be read (cut short by a crash, edited by hand) counts as absent.
    """
    path = folder / f"{key}.json"
    try:
        stored = json.loads(path.read_text(encoding="utf-8"))
        if stored.get("key") != key:
            return False, None
        return True, decode(stored["result"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False, None


def store_trial(folder: Path, key: str, result: Any) -> bool:
    """Write ``result`` under ``key`` atomically; ``False`` if JSON cannot hold it."""
    try:
        text = json.dumps({"key": key, "result": encode(result)}, allow_nan=False)
    except (TypeError, ValueError):
        return False
    with atomic_output(folder / f"{key}.json", "w") as stream:
        stream.write(text)
    return True
