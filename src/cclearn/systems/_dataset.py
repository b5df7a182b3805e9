"""Container for simulated constrained data together with its ground truth."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ConstrainedDataset"]


@dataclass(frozen=True)
class ConstrainedDataset:
    """Observations ``u = A⁺ b + N π`` with every ground-truth quantity.

    Rows are samples. Only ``X`` and ``U`` would be available in a real
    demonstration; the other arrays are the simulator's ground truth, for
    evaluating learnt models.

    Parameters
    ----------
    X : ndarray of shape (n_samples, n_state)
        States x.
    U : ndarray of shape (n_samples, n_action)
        Observed actions u = U_ts + U_ns.
    U_ts : ndarray of shape (n_samples, n_action)
        Task-space components A⁺ b.
    U_ns : ndarray of shape (n_samples, n_action)
        Null-space components N π.
    Pi : ndarray of shape (n_samples, n_action)
        Null-space policy value π(x) at each sample (before projection).
    A : ndarray of shape (n_samples, n_constraints, n_action)
        True constraint matrices A(x).
    b : ndarray of shape (n_samples, n_constraints)
        Task-space policy values b(x).
    N : ndarray of shape (n_samples, n_action, n_action)
        True null-space projections I - A⁺ A.
    trajectory : ndarray of shape (n_samples,), int
        Trajectory id of each sample. Samples drawn independently (the toy
        system) carry their own ids ``0 .. n_samples - 1``, so that splitting
        by trajectory is splitting by sample.
    info : dict
        Parameters used to generate the data (e.g. ``theta``, ``targets``,
        ``constraint``, ``dt``). The sub-dictionary ``info["per_sample"]``, if
        present, holds extra arrays with one row per sample (e.g. the
        noise-free ``Pi_clean``); :meth:`subset` slices those too. Every other
        entry is copied by reference.

    Notes
    -----
    Arrays are converted to float64 (``trajectory`` to int64) and their shapes
    checked against each other on construction; inconsistent shapes raise
    ``ValueError``.
    """

    X: NDArray[np.float64]
    U: NDArray[np.float64]
    U_ts: NDArray[np.float64]
    U_ns: NDArray[np.float64]
    Pi: NDArray[np.float64]
    A: NDArray[np.float64]
    b: NDArray[np.float64]
    N: NDArray[np.float64]
    trajectory: NDArray[np.int64]
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("X", "U", "U_ts", "U_ns", "Pi", "A", "b", "N"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        object.__setattr__(self, "trajectory", np.asarray(self.trajectory, dtype=np.int64))
        if self.X.ndim != 2:
            raise ValueError(f"X must have shape (n_samples, n_state), got {self.X.shape}.")
        if self.U.ndim != 2:
            raise ValueError(f"U must have shape (n_samples, n_action), got {self.U.shape}.")
        n_samples, n_action = self.U.shape
        if self.A.ndim != 3:
            raise ValueError(
                f"A must have shape (n_samples, n_constraints, n_action), got {self.A.shape}."
            )
        n_constraints = self.A.shape[1]
        expected = {
            "X": (n_samples, self.X.shape[1]),
            "U_ts": (n_samples, n_action),
            "U_ns": (n_samples, n_action),
            "Pi": (n_samples, n_action),
            "A": (n_samples, n_constraints, n_action),
            "b": (n_samples, n_constraints),
            "N": (n_samples, n_action, n_action),
            "trajectory": (n_samples,),
        }
        for name, shape in expected.items():
            actual = getattr(self, name).shape
            if actual != shape:
                raise ValueError(
                    f"{name} must have shape {shape} to match U {self.U.shape} and "
                    f"A {self.A.shape}, got {actual}."
                )

    @property
    def n_samples(self) -> int:
        """Number of samples (rows)."""
        return self.U.shape[0]

    @property
    def n_constraints(self) -> int:
        """Number of constraint rows S of the true A."""
        return self.A.shape[1]

    def subset(self, mask_or_indices: ArrayLike) -> ConstrainedDataset:
        """Return a new dataset holding copies of the selected samples.

        Parameters
        ----------
        mask_or_indices : array-like of shape (n_samples,) of bool, or of int
            Boolean mask over samples, or integer sample indices.

        Returns
        -------
        dataset : ConstrainedDataset
            Copies of the selected rows; ``info["per_sample"]`` arrays are
            sliced the same way, other ``info`` entries are shared.

        Examples
        --------
        Split by trajectory:

        >>> train = data.subset(np.isin(data.trajectory, [0, 1, 2]))  # doctest: +SKIP
        """
        selection = np.asarray(mask_or_indices)
        if selection.dtype == bool:
            if selection.shape != (self.n_samples,):
                raise ValueError(
                    f"a boolean mask must have shape ({self.n_samples},), got {selection.shape}."
                )
        elif selection.size == 0:
            selection = selection.astype(np.intp)
        elif not np.issubdtype(selection.dtype, np.integer) or selection.ndim != 1:
            raise ValueError(
                "mask_or_indices must be a 1-D boolean mask or integer index array, "
                f"got dtype {selection.dtype} and shape {selection.shape}."
            )
        info = dict(self.info)
        if "per_sample" in info:
            info["per_sample"] = {
                key: np.asarray(value)[selection] for key, value in info["per_sample"].items()
            }
        # Fancy indexing always copies, so the new dataset shares no sample memory.
        return ConstrainedDataset(
            X=self.X[selection],
            U=self.U[selection],
            U_ts=self.U_ts[selection],
            U_ns=self.U_ns[selection],
            Pi=self.Pi[selection],
            A=self.A[selection],
            b=self.b[selection],
            N=self.N[selection],
            trajectory=self.trajectory[selection],
            info=info,
        )
