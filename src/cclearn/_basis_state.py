"""A fitted :class:`~cclearn._basis.RadialBasis` as saved arrays and JSON, and back.

Used by the persistence hooks of the estimators that own a basis (see
:mod:`cclearn._persistence`): the centres go into the archive, the rest into the metadata.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._basis import RadialBasis

__all__ = ["basis_state", "basis_from_state"]


def basis_state(
    basis: RadialBasis | None, prefix: str, arrays: dict[str, NDArray[np.float64]]
) -> dict | None:
    """Put the centres into ``arrays`` under ``prefix + "centres"``; return the rest.

    Parameters
    ----------
    basis : RadialBasis or None
        A fitted basis (None for estimators without one, e.g. constant constraints).
    prefix : str
        Key prefix of the estimator's arrays, ending in ``"basis/"``.
    arrays : dict of str to ndarray
        The archive being written; ``centres`` of shape (n_basis, n_state) is added.

    Returns
    -------
    dict or None
        ``n_basis``, ``width``, ``width_scale`` and ``linear_features``; None without a basis.
    """
    if basis is None:
        return None
    arrays[prefix + "centres"] = basis.centres
    return {
        "n_basis": basis.n_basis,
        "width": basis.width,
        "width_scale": basis.width_scale,
        "linear_features": basis.linear_features,
    }


def basis_from_state(
    meta: dict | None, prefix: str, arrays: dict[str, NDArray[np.float64]]
) -> RadialBasis | None:
    """Rebuild the basis saved by :func:`basis_state` (None if none was saved)."""
    if meta is None:
        return None
    basis = RadialBasis(
        meta["n_basis"], width_scale=meta["width_scale"], linear_features=meta["linear_features"]
    )
    basis.set_params(arrays[prefix + "centres"], meta["width"])
    return basis
