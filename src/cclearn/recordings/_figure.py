"""The figure of a surface recording (matplotlib, imported only when drawing)."""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import ArrayLike

from .._plotting import new_figure, save_figure

__all__ = ["plot_surface_recording"]


def plot_surface_recording(
    positions: ArrayLike,
    normal: ArrayLike,
    centre: ArrayLike,
    constraints,
    path: str | os.PathLike,
    *,
    quadric=None,
    title: str | None = None,
) -> None:
    """A recording under a surface constraint in 3-D: the cleaned positions, the plane
    fitted to them and its normal, the quadric fitted to them and its normals, and the
    learnt constraint.

    Parameters
    ----------
    positions : array-like of shape (n, 3)
        Cleaned positions, drawn as a thin path.
    normal, centre : array-like of shape (3,)
        The fitted plane (e.g. from :func:`cclearn.recordings.plane_normal`).
    constraints : array-like of shape (S, 3), or a fitted constraint model
        Learnt constraint vectors (rows of Ã), drawn as arrows from the centre; S may
        be 0. A model with ``kind="state_dependent"`` is drawn as its first constraint
        vector at 12 positions along the path, beside the quadric's normals there.
    path : str or path-like
        Output file.
    quadric : QuadricSurface, optional
        Drawn as a wireframe (see :func:`cclearn.recordings.fit_quadric`).
    title : str, optional
    """
    P = np.asarray(positions, dtype=np.float64)
    along = None  # (points, learnt rows) for a state-dependent model
    if hasattr(constraints, "predict_constraint"):
        model = constraints
        if getattr(model, "kind", None) == "state_dependent" and model.n_constraints_ > 0:
            picks = P[np.linspace(0, P.shape[0] - 1, 12).astype(int)]
            along = (picks, model.predict_constraint(picks)[:, 0])
            constraints = np.zeros((0, 3))
        else:
            constraints = model.predict_constraint(P[:1])[0]
    normal = np.asarray(normal, dtype=np.float64).ravel()
    centre = np.asarray(centre, dtype=np.float64).ravel()
    rows = np.asarray(constraints, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2:
        raise ValueError(f"positions must have shape (n >= 2, 3); got {P.shape}.")
    if normal.shape != (3,) or centre.shape != (3,):
        raise ValueError(
            f"normal and centre must have shape (3,); got {normal.shape} and {centre.shape}."
        )
    if rows.ndim == 1:
        rows = rows.reshape(1, -1) if rows.size else rows.reshape(0, 3)
    if rows.ndim != 2 or rows.shape[1] != 3:
        raise ValueError(f"constraints must have shape (S, 3); got {rows.shape}.")
    normal = normal / np.linalg.norm(normal)
    # the plane: a patch over the extent of the points in the plane's own coordinates
    basis = np.linalg.svd(normal.reshape(1, 3))[2][1:]  # two in-plane unit vectors
    local = (P - centre) @ basis.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    a, b = np.meshgrid(np.linspace(lo[0], hi[0], 2), np.linspace(lo[1], hi[1], 2))
    patch = centre + a[..., None] * basis[0] + b[..., None] * basis[1]
    length = 0.5 * float(np.max(hi - lo))

    figure = new_figure((6.4, 5.6))
    axis = figure.add_subplot(projection="3d")
    axis.plot(*P.T, color="tab:blue", linewidth=0.6, alpha=0.8, label="cleaned positions")
    axis.plot_surface(
        patch[..., 0], patch[..., 1], patch[..., 2], color="grey", alpha=0.25, linewidth=0
    )
    axis.quiver(*centre, *(length * normal), color="black", linewidth=2.0, label="plane normal")
    if quadric is not None:
        local_q = quadric.local(P)[:, :2]
        qlo, qhi = local_q.min(axis=0), local_q.max(axis=0)
        a, b = np.meshgrid(np.linspace(qlo[0], qhi[0], 9), np.linspace(qlo[1], qhi[1], 9))
        grid = quadric.surface(a, b)
        axis.plot_wireframe(
            grid[..., 0], grid[..., 1], grid[..., 2], color="tab:green", linewidth=0.5,
            alpha=0.6, label="fitted quadric",
        )  # fmt: skip
    if along is not None:
        picks, learnt = along
        scale = 0.4 * length
        learnt = learnt / np.linalg.norm(learnt, axis=1, keepdims=True)
        if quadric is not None:
            reference = quadric.normals(picks)
            axis.quiver(
                *picks.T, *(scale * reference).T, color="tab:green", linewidth=1.2,
                label="quadric normals",
            )  # fmt: skip
        else:
            reference = np.broadcast_to(normal, learnt.shape)
        signs = np.where(np.sum(learnt * reference, axis=1) < 0, -1.0, 1.0)[:, None]
        axis.quiver(
            *picks.T, *(scale * signs * learnt).T, color="red", linewidth=1.2,
            linestyle="--", label="learnt constraint",
        )  # fmt: skip
    for s, row in enumerate(rows):
        unit = row / np.linalg.norm(row)
        unit = unit * (np.sign(unit @ normal) or 1.0)  # a constraint has no sign
        axis.quiver(
            *centre, *(length * unit), color="red", linewidth=1.5, linestyle="--",
            label="learnt constraint" if s == 0 else None,
        )  # fmt: skip
    span = np.max(P.max(axis=0) - P.min(axis=0)) / 2
    middle = (P.max(axis=0) + P.min(axis=0)) / 2
    axis.set_xlim(middle[0] - span, middle[0] + span)
    axis.set_ylim(middle[1] - span, middle[1] + span)
    axis.set_zlim(middle[2] - span, middle[2] + span)
    axis.set_xlabel("x")
    axis.set_ylabel("y")
    axis.set_zlabel("z")
    axis.legend(loc="upper left", fontsize="small")
    if title:
        axis.set_title(title, fontsize="medium")
    save_figure(figure, path)
