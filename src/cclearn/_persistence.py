"""Saving and loading fitted models without pickle, through one registry of estimators.

A model file is one ``.npz`` archive (read with ``allow_pickle=False``) holding the
learned arrays and, under the key ``"__metadata__"``, a UTF-8 JSON document with the
format name and version, the estimator class and parameters, its scalar attributes, its
column names (if it was fitted with names) and a SHA-256 digest of every array. Loading
therefore never executes code, and a truncated, edited or foreign file is refused with a
:class:`ValueError`.

This module knows no estimator. Every class deriving from :class:`PersistenceMixin` that
defines the two hooks below is entered, under its class name (the name written into model
files), in a registry when the class is created; importing :mod:`cclearn` imports every
estimator and so fills it. Saving writes the class name, the constructor parameters
(``get_params(deep=False)``; an unfitted sub-estimator as its own class and parameters)
and what ``_persist_state`` returns; loading looks the name up in the registry, constructs
the estimator from the parameters and hands the rest to ``_restore_state``.

A ``kind="selection"`` model cannot store its Jacobian function: pass it again, as
``cclearn.load(path, jacobian=arm.jacobian)``.
"""

from __future__ import annotations

import hashlib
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

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "PersistenceMixin",
    "load",
    "persist_state",
    "registered_classes",
    "restore_state",
    "save",
]

FORMAT_NAME = "cclearn-model"
FORMAT_VERSION = 1
_META_KEY = "__metadata__"

#: Class name written into model files → the estimator class (see PersistenceMixin).
_REGISTRY: dict[str, type] = {}


class PersistenceMixin:
    """Adds :meth:`save` to an estimator and enters its class in the registry.

    A subclass describes its fitted state with two methods; a class defining (or
    inheriting) both is registered under its ``__name__`` when it is created.

    ``_persist_state(self, prefix, arrays) -> dict``
        Put each fitted array into ``arrays`` under a key starting with ``prefix`` and
        return the JSON-able rest, with at least ``{"scalars": {...}}`` (attributes set
        back with ``setattr`` before ``_restore_state`` runs). A fitted sub-estimator is
        saved with :func:`persist_state` under a longer prefix.
    ``_restore_state(self, meta, prefix, arrays, jacobian) -> None``
        Set the arrays back on the estimator constructed from the saved parameters (the
        scalars are already set); a sub-estimator comes back with :func:`restore_state`.

    Raises
    ------
    TypeError
        At class creation, if another class of the same name is already registered
        (model files name the class, so the names must be unique).
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if callable(getattr(cls, "_persist_state", None)) and callable(
            getattr(cls, "_restore_state", None)
        ):
            _register(cls)

    def save(self, path: str | os.PathLike) -> None:
        """Write the fitted model to ``path`` atomically (see :func:`cclearn.save`)."""
        save(self, path)


def _register(cls: type) -> None:
    name = cls.__name__
    known = _REGISTRY.get(name)
    same = known is not None and (known.__module__, known.__qualname__) == (
        cls.__module__,
        cls.__qualname__,
    )
    if known is not None and not same:
        raise TypeError(
            f"cannot register {cls.__module__}.{cls.__qualname__} for saving: the name "
            f"{name!r} is taken by {known.__module__}.{known.__qualname__}."
        )
    _REGISTRY[name] = cls  # a re-created class (module reloaded) replaces its old self


def registered_classes() -> dict[str, type]:
    """The estimator classes model files can name, by the name written into them."""
    return dict(_REGISTRY)


# --------------------------------------------------------------------- state
def _encode(key: str, value: Any) -> Any:
    """One constructor parameter as JSON (a sub-estimator as its class and parameters)."""
    if key == "jacobian":
        return None  # a function is not stored; load(jacobian=...) gives it back
    if isinstance(value, PersistenceMixin):
        return {"class": _registered_name(value), "params": _params(value)}
    if key == "random_state" and not (value is None or isinstance(value, (int, np.integer))):
        return None  # a generator's state is not kept; results are saved instead
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (tuple, list, np.ndarray)):  # candidate values
        return [v.item() if isinstance(v, np.generic) else v for v in value]
    return value


def _params(estimator) -> dict:
    return {key: _encode(key, value) for key, value in estimator.get_params(deep=False).items()}


def _registered_name(estimator) -> str:
    name = type(estimator).__name__
    if _REGISTRY.get(name) is not type(estimator):
        raise TypeError(
            f"cannot save a {type(estimator).__module__}.{type(estimator).__qualname__}: it "
            "does not define the persistence hooks of cclearn._persistence.PersistenceMixin."
        )
    return name


def _registered_class(name) -> type:
    cls = _REGISTRY.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ValueError(
            f"model file names an unknown estimator class {name!r}; this cclearn knows "
            f"{sorted(_REGISTRY)}."
        )
    return cls


def _construct(description: dict, jacobian):
    """The unfitted estimator a saved ``{"class", "params"}`` description names."""
    cls = _registered_class(description.get("class"))
    params = {}
    for key, value in description["params"].items():
        if isinstance(value, dict):  # an unfitted sub-estimator
            value = _construct(value, jacobian)
        elif isinstance(value, list):
            value = tuple(value)
        params[key] = value
    if "jacobian" in params:
        params["jacobian"] = jacobian if params.get("kind") == "selection" else None
    return cls(**params)


#: Fitted column names (see cclearn._base), kept as JSON lists under "names" when set.
_NAME_ATTRIBUTES = ("feature_names_in_", "action_names_")


def _state(estimator, prefix: str, arrays: dict) -> dict:
    meta: dict[str, Any] = {"class": _registered_name(estimator), "params": _params(estimator)}
    meta.update(estimator._persist_state(prefix, arrays))
    names = {
        attribute: [str(name) for name in getattr(estimator, attribute)]
        for attribute in _NAME_ATTRIBUTES
        if hasattr(estimator, attribute)
    }
    if names:  # a model fitted without names is written exactly as before
        meta["names"] = names
    return meta


def _from_state(meta: dict, prefix: str, arrays: dict, jacobian):
    estimator = _construct(meta, jacobian)
    for key, value in meta["scalars"].items():
        setattr(estimator, key, value)
    for attribute, names in meta.get("names", {}).items():
        if attribute not in _NAME_ATTRIBUTES or not all(isinstance(n, str) for n in names):
            raise ValueError(f"unexpected column names {attribute}: {names!r}.")
        setattr(estimator, attribute, np.array(names, dtype=object))
    estimator._restore_state(meta, prefix, arrays, jacobian)
    return estimator


def _needs_jacobian(description: dict) -> bool:
    """Whether a saved estimator, or one saved inside it, is of ``kind="selection"``."""
    params = description.get("params", {})
    if "jacobian" in params and params.get("kind") == "selection":
        return True
    inside = [*params.values(), *description.values()]  # sub-estimators, fitted or not
    return any(
        isinstance(value, dict) and "class" in value and _needs_jacobian(value) for value in inside
    )


def _digest(arrays: dict[str, NDArray]) -> dict[str, str]:
    return {
        key: hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()
        + f":{value.dtype.str}:{list(value.shape)}"
        for key, value in arrays.items()
    }


def persist_state(estimator, prefix: str, arrays: dict) -> dict:
    """State of a fitted sub-estimator (for the ``_persist_state`` hooks).

    Parameters
    ----------
    estimator : PersistenceMixin
        A fitted estimator of a registered class.
    prefix : str
        Prefix of the keys of its arrays, e.g. ``"null_space/"``.
    arrays : dict of str to ndarray
        The archive being written; the estimator's arrays are added.

    Returns
    -------
    dict
        Its class, parameters and the JSON-able part of its state.
    """
    return _state(estimator, prefix, arrays)


def restore_state(meta: dict, prefix: str, arrays: dict, jacobian=None):
    """Rebuild a sub-estimator saved with :func:`persist_state` (for ``_restore_state``)."""
    return _from_state(meta, prefix, arrays, jacobian)


# ------------------------------------------------------------------ public
def save(estimator, path: str | os.PathLike) -> None:
    """Save a fitted estimator to ``path`` (an ``.npz`` file), atomically.

    The file is written to a temporary file in the same folder and renamed over ``path``
    only when complete, so a crash never leaves a half-written model behind.

    Parameters
    ----------
    estimator : NullSpaceComponent, ConstraintModel, ClosedFormConstraint, PolicyLearner \
            or ProjectionLearner
        A fitted estimator (of any class in :func:`registered_classes`).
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


_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGIC = b"PK\x03\x04"  # an .npz is a zip archive; an empty one starts PK\x05\x06
_MODEL_IS = "a model is the .npz that cclearn.save or `cclearn fit` writes"


def _decodes(data: bytes) -> bool:
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


def _not_a_model(path: Path) -> str | None:
    """What ``path`` is when it cannot be a model file, read from its first bytes only,
    e.g. ``"a NumPy .npy array, as numpy.save writes"``; ``None`` if it may be one."""
    if path.is_dir():
        return "a directory"
    with open(path, "rb") as stream:
        start = stream.read(256)
    if not start:
        return "an empty file"
    if start.startswith(_NPY_MAGIC):
        return f"a NumPy .npy array, as numpy.save writes; {_MODEL_IS}"
    if start.startswith((_ZIP_MAGIC, b"PK\x05\x06")):
        return None
    try:  # the 256 bytes may end inside a character: up to 3 bytes of it dropped
        text = next(
            start[: len(start) - cut].decode("utf-8")
            for cut in range(4)
            if _decodes(start[: len(start) - cut])
        )
    except StopIteration:
        return "binary data, neither an .npz archive nor text"
    first = text.lstrip("\ufeff").splitlines()[0] if text.strip() else ""
    shown = first if len(first) <= 40 else first[:40] + "..."
    return f"text, starting {shown!r}; {_MODEL_IS}"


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
    NullSpaceComponent, ConstraintModel, ClosedFormConstraint, PolicyLearner or \
            ProjectionLearner
        The class named in the file, looked up in :func:`registered_classes`.

    Raises
    ------
    ValueError
        If the file is missing, not a cclearn model (``"<file>: not a cclearn model
        (<what it is>)"``: a directory, an empty file, a NumPy ``.npy`` array, text such
        as CSV, an ``.npz`` archive of other arrays), truncated, altered, of another
        format or version, names an estimator class this cclearn does not know, or holds
        a selection model and is loaded without its ``jacobian``.
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"no model file at {str(path)!r}.")
    found = _not_a_model(path)
    if found is not None:
        raise ValueError(f"{path}: not a cclearn model ({found}).")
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
        reason = " ".join(str(exc).split())
        if "pickle" in reason:  # NumPy's reason would point at unsafe loading: not repeated
            raise ValueError(
                f"{path}: not a cclearn model (an .npz archive holding Python objects, "
                "which cclearn never loads)."
            ) from None
        raise ValueError(
            f"{path}: not a readable cclearn model (a truncated or damaged .npz archive: "
            f"{reason})."
        ) from None
    if _META_KEY not in arrays:
        names = ", ".join(sorted(arrays)[:8]) + (", ..." if len(arrays) > 8 else "")
        raise ValueError(
            f"{path}: not a cclearn model (an .npz archive of arrays {names or '(none)'}, "
            "without cclearn's metadata)."
        )
    try:
        document = json.loads(arrays.pop(_META_KEY).tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{str(path)!r} has corrupt metadata: {exc}") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT_NAME:
        raise ValueError(f"{str(path)!r} is not a cclearn model file.")
    version = document.get("version")
    if version != FORMAT_VERSION:
        newer = isinstance(version, int) and version > FORMAT_VERSION
        raise ValueError(
            f"{str(path)!r} uses model format version {version!r}; this cclearn reads "
            f"version {FORMAT_VERSION}"
            + (" (the file was written by a newer cclearn: upgrade to load it)." if newer else ".")
        )
    digests = document.get("digests", {})
    if set(digests) != set(arrays) or _digest(arrays) != digests:
        raise ValueError(
            f"{str(path)!r} has been altered: its arrays do not match their recorded checksums."
        )
    meta = document.get("model")
    if not isinstance(meta, dict) or not isinstance(meta.get("params"), dict):
        raise ValueError(f"{str(path)!r} has incomplete model metadata: no estimator in it.")
    if _needs_jacobian(meta) and not callable(jacobian):
        raise ValueError(
            f"{str(path)!r} holds a kind='selection' model, whose Jacobian function is not "
            "stored: load it with cclearn.load(path, jacobian=f), f the function used in fit."
        )
    try:
        return _from_state(meta, "", arrays, jacobian)
    except ValueError as exc:  # e.g. an unknown class
        raise ValueError(f"{str(path)!r}: {exc}") from None
    except (KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{str(path)!r} has incomplete model metadata: {exc!r}") from None
