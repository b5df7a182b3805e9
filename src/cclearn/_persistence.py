"""Saving and loading fitted models without pickle.

A model file is one ``.npz`` archive (read with ``allow_pickle=False``) holding the
learned arrays and, under the key ``"__metadata__"``, a UTF-8 JSON document with the
format name and version, the estimator class and parameters, its scalar attributes and a
SHA-256 digest of every array. Loading therefore never executes code, and a truncated,
edited or foreign file is refused with a :class:`ValueError`.

A ``kind="selection"`` model cannot store its Jacobian function: pass it again, as
``cclearn.load(path, jacobian=arm.jacobian)``.
"""

from __future__ import annotations

import hashlib
import importlib
import io
import json
import os
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._atomic import atomic_output

__all__ = ["save", "load", "FORMAT_NAME", "FORMAT_VERSION", "PersistenceMixin"]

FORMAT_NAME = "cclearn-model"
FORMAT_VERSION = 1
_META_KEY = "__metadata__"

#: Estimators that save themselves through the hooks of :class:`PersistenceMixin`, by
#: class name → the module defining them (imported only when a file names the class).
_HOOKED_CLASSES: dict[str, str] = {
    "ClosedFormConstraint": "cclearn._closed_form",
    "PolicyLearner": "cclearn._policy",
}


class PersistenceMixin:
    """Adds :meth:`save` to an estimator.

    Estimators other than the three core ones describe their own fitted state with two
    hooks, found by :func:`save` and :func:`load`:

    ``_persist_state(self, prefix, arrays) -> dict``
        Put each fitted array into ``arrays`` under a key starting with ``prefix`` and
        return the JSON-able rest (at least ``{"scalars": {...}}``, set back with
        ``setattr``). A fitted sub-estimator is saved with :func:`persist_state`.
    ``_restore_state(self, meta, prefix, arrays, jacobian) -> None``
        Set the arrays back on a freshly constructed estimator (the scalars are already
        set); sub-estimators come back with :func:`restore_state`.

    A class using the hooks is listed in ``_HOOKED_CLASSES`` by module, so that loading
    imports nothing a file names.
    """

    def save(self, path: str | os.PathLike) -> None:
        """Write the fitted model to ``path`` atomically (see :func:`cclearn.save`)."""
        save(self, path)


# --------------------------------------------------------------------- state
def _basis_state(basis, prefix: str, arrays: dict) -> dict | None:
    if basis is None:
        return None
    arrays[prefix + "centres"] = basis.centres
    return {
        "n_basis": basis.n_basis,
        "width": basis.width,
        "width_scale": basis.width_scale,
        "linear_features": basis.linear_features,
    }


def _basis_from_state(meta: dict | None, prefix: str, arrays: dict):
    from ._basis import RadialBasis

    if meta is None:
        return None
    basis = RadialBasis(
        meta["n_basis"], width_scale=meta["width_scale"], linear_features=meta["linear_features"]
    )
    basis.set_params(arrays[prefix + "centres"], meta["width"])
    return basis


def _params(estimator) -> dict:
    params = estimator.get_params(deep=False)
    out = {}
    for key, value in params.items():
        if key == "jacobian":
            out[key] = None
        elif key == "random_state" and not (value is None or isinstance(value, (int, np.integer))):
            out[key] = None  # a generator's state is not kept; results are saved instead
        elif isinstance(value, np.integer):
            out[key] = int(value)
        elif isinstance(value, (tuple, list, np.ndarray)):  # candidate values
            out[key] = [v.item() if isinstance(v, np.generic) else v for v in value]
        else:
            out[key] = value
    return out


def _state(estimator, prefix: str, arrays: dict) -> dict:
    from ._constraints import ConstraintModel
    from ._null_space import NullSpaceComponent
    from ._projection import ProjectionLearner

    meta: dict[str, Any] = {"class": type(estimator).__name__, "params": _params(estimator)}
    if hasattr(estimator, "_persist_state"):
        if _HOOKED_CLASSES.get(meta["class"]) != type(estimator).__module__:
            raise TypeError(f"cannot save a {type(estimator).__name__}")
        meta.update(estimator._persist_state(prefix, arrays))
    elif isinstance(estimator, NullSpaceComponent):
        arrays[prefix + "weights"] = estimator.weights_
        meta["basis"] = _basis_state(estimator.basis_, prefix + "basis/", arrays)
        arrays[prefix + "ranks"] = estimator.ranks_
        arrays[prefix + "fold_costs"] = estimator.fold_costs_
        arrays[prefix + "folds_kept"] = estimator.folds_kept_
        arrays[prefix + "selection_costs"] = estimator.selection_costs_
        meta["candidates"] = [list(candidate) for candidate in estimator.candidates_]
        meta["scalars"] = {
            "n_basis_": estimator.n_basis_,
            "width_scale_": estimator.width_scale_,
            "cost_": estimator.cost_,
            "validation_cost_": estimator.validation_cost_,
            "n_iter_": estimator.n_iter_,
            "stop_reason_": estimator.stop_reason_,
            "n_features_in_": estimator.n_features_in_,
            "n_action_": estimator.n_action_,
        }
    elif isinstance(estimator, ConstraintModel):
        arrays[prefix + "weights"] = estimator.weights_
        arrays[prefix + "frames"] = estimator.frames_
        if estimator.kind == "selection":
            arrays[prefix + "selection"] = estimator.selection_
        for name, values in estimator.rank_trace_.items():
            arrays[prefix + "rank_trace/" + name] = values
        meta["basis"] = _basis_state(estimator.basis_, prefix + "basis/", arrays)
        meta["scalars"] = {
            "n_constraints_": estimator.n_constraints_,
            "rank_scale_": estimator.rank_scale_,
            "rank_rule_": estimator.rank_rule_,
            "identifiability_": estimator.identifiability_,
            "n_iter_": estimator.n_iter_,
            "stop_reason_": estimator.stop_reason_,
            "n_features_in_": estimator.n_features_in_,
            "n_action_": estimator.n_action_,
            "n_task_": estimator.n_task_,
        }
    elif isinstance(estimator, ProjectionLearner):
        meta["null_space"] = _state(estimator.null_space_, prefix + "null_space/", arrays)
        meta["constraint"] = _state(estimator.constraint_, prefix + "constraint/", arrays)
        meta["scalars"] = {
            "refinement_": estimator.refinement_,
            "n_constraints_": estimator.n_constraints_,
            "n_features_in_": estimator.n_features_in_,
            "n_action_": estimator.n_action_,
        }
    else:
        raise TypeError(f"cannot save a {type(estimator).__name__}")
    return meta


def _from_state(meta: dict, prefix: str, arrays: dict, jacobian):
    from ._constraints import ConstraintModel
    from ._null_space import NullSpaceComponent
    from ._projection import ProjectionLearner

    classes = {
        "NullSpaceComponent": NullSpaceComponent,
        "ConstraintModel": ConstraintModel,
        "ProjectionLearner": ProjectionLearner,
    }
    name = meta.get("class")
    if isinstance(name, str) and name in _HOOKED_CLASSES:
        classes[name] = getattr(importlib.import_module(_HOOKED_CLASSES[name]), name)
    cls = classes.get(name)
    if cls is None:
        raise ValueError(f"model file names an unknown estimator class {meta.get('class')!r}.")
    params = {
        key: tuple(value) if isinstance(value, list) else value
        for key, value in meta["params"].items()
    }
    if "jacobian" in params:
        params["jacobian"] = jacobian if params.get("kind") == "selection" else None
    estimator = cls(**params)
    for key, value in meta["scalars"].items():
        setattr(estimator, key, value)
    if name in _HOOKED_CLASSES:
        estimator._restore_state(meta, prefix, arrays, jacobian)
    elif cls is NullSpaceComponent:
        estimator.weights_ = arrays[prefix + "weights"]
        estimator.ranks_ = arrays[prefix + "ranks"]
        estimator.fold_costs_ = arrays[prefix + "fold_costs"]
        estimator.folds_kept_ = arrays[prefix + "folds_kept"].astype(bool)  # saved as float
        estimator.selection_costs_ = arrays[prefix + "selection_costs"]
        estimator.candidates_ = [tuple(candidate) for candidate in meta["candidates"]]
        estimator.basis_ = _basis_from_state(meta["basis"], prefix + "basis/", arrays)
    elif cls is ConstraintModel:
        estimator.weights_ = arrays[prefix + "weights"]
        estimator.frames_ = arrays[prefix + "frames"]
        if estimator.kind == "selection":
            estimator.selection_ = arrays[prefix + "selection"]
        estimator.rank_trace_ = {
            name: arrays[prefix + "rank_trace/" + name] for name in ("ns", "ts", "combined")
        }
        estimator.basis_ = _basis_from_state(meta["basis"], prefix + "basis/", arrays)
    else:
        estimator.null_space_ = _from_state(
            meta["null_space"], prefix + "null_space/", arrays, None
        )
        estimator.constraint_ = _from_state(
            meta["constraint"], prefix + "constraint/", arrays, jacobian
        )
        estimator._set_iterations()
    return estimator


def _needs_jacobian(meta: dict) -> bool:
    if meta.get("class") == "ProjectionLearner":
        return _needs_jacobian(meta["constraint"])
    if "constraint" in meta and isinstance(meta["constraint"], dict):
        return _needs_jacobian(meta["constraint"])
    return meta.get("params", {}).get("kind") == "selection"


def _digest(arrays: dict[str, NDArray]) -> dict[str, str]:
    return {
        key: hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()
        + f":{value.dtype.str}:{list(value.shape)}"
        for key, value in arrays.items()
    }


def persist_state(estimator, prefix: str, arrays: dict) -> dict:
    """State of a fitted sub-estimator (for the ``_persist_state`` hooks)."""
    return _state(estimator, prefix, arrays)


def restore_state(meta: dict, prefix: str, arrays: dict, jacobian=None):
    """Rebuild a sub-estimator saved with :func:`persist_state`."""
    return _from_state(meta, prefix, arrays, jacobian)


# ------------------------------------------------------------------ public
def save(estimator, path: str | os.PathLike) -> None:
    """Save a fitted estimator to ``path`` (an ``.npz`` file), atomically.

    The file is written to a temporary file in the same folder and renamed over ``path``
    only when complete, so a crash never leaves a half-written model behind.

    Parameters
    ----------
    estimator : NullSpaceComponent, ConstraintModel or ProjectionLearner
        A fitted estimator.
    path : str or path-like
    """
    from sklearn.utils.validation import check_is_fitted

    check_is_fitted(estimator)
    arrays: dict[str, NDArray] = {}
    meta = _state(estimator, "", arrays)
    arrays = {key: np.ascontiguousarray(value, dtype=np.float64) for key, value in arrays.items()}
    document = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "model": meta,
        "digests": _digest(arrays),
    }
    encoded = json.dumps(document, sort_keys=True).encode("utf-8")
    arrays[_META_KEY] = np.frombuffer(encoded, dtype=np.uint8)

    with atomic_output(path, "wb") as stream:
        np.savez(stream, **arrays)


def load(path: str | os.PathLike, *, jacobian: Callable | None = None):
    """Load an estimator saved by :func:`save` (no code is executed).

    Parameters
    ----------
    path : str or path-like
    jacobian : callable, optional
        Required for models fitted with ``kind="selection"``: the same Jacobian function
        (states (n, n_state) → (n, n_task, n_action)) used in fitting.

    Returns
    -------
    NullSpaceComponent, ConstraintModel or ProjectionLearner

    Raises
    ------
    ValueError
        If the file is missing, truncated, altered, of another format or version, or a
        selection model is loaded without its ``jacobian``.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no model file at {str(path)!r}.")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (
        zipfile.BadZipFile,
        OSError,
        EOFError,
        ValueError,
        KeyError,
        io.UnsupportedOperation,
    ) as exc:
        raise ValueError(
            f"{str(path)!r} is not a readable cclearn model (truncated or not an .npz file): {exc}"
        ) from None
    if _META_KEY not in arrays:
        raise ValueError(f"{str(path)!r} has no cclearn metadata; it is not a cclearn model.")
    try:
        document = json.loads(arrays.pop(_META_KEY).tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{str(path)!r} has corrupt metadata: {exc}") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT_NAME:
        raise ValueError(f"{str(path)!r} is not a cclearn model file.")
    if document.get("version") != FORMAT_VERSION:
        raise ValueError(
            f"{str(path)!r} uses model format version {document.get('version')!r}; this "
            f"cclearn reads version {FORMAT_VERSION}."
        )
    digests = document.get("digests", {})
    if set(digests) != set(arrays) or _digest(arrays) != digests:
        raise ValueError(
            f"{str(path)!r} has been altered: its arrays do not match their recorded checksums."
        )
    meta = document["model"]
    if _needs_jacobian(meta) and not callable(jacobian):
        raise ValueError(
            f"{str(path)!r} holds a kind='selection' model, whose Jacobian function is not "
            "stored: load it with cclearn.load(path, jacobian=f), f the function used in fit."
        )
    try:
        return _from_state(meta, "", arrays, jacobian)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{str(path)!r} has incomplete model metadata: {exc}") from None
