"""Write the model files that tests/test_persistence_compat.py loads with today's code.

Run from a checkout::

    PYTHONPATH=src python tests/data/make_models.py

It fits one small model of every estimator and kind on fixed data, saves each with
``cclearn.save`` into ``tests/data/models/<name>.npz`` and writes, into
``tests/data/models/expected.npz``, the states the predictions are made at and the
predictions of each model there (key ``"<name>/<method>"``), computed from the fitted
model in memory before it was saved.

The files in the repository were produced by commit c21208a (branch main, before the
persistence registry of branch wt-persist), i.e. with the save code that wrote the three
core estimators attribute by attribute. Rerunning this script with a later commit rewrites
them with that commit's save code; do that only on purpose (e.g. for a new format version),
and keep old files loadable.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

import cclearn
from cclearn import (
    ClosedFormConstraint,
    ConstraintModel,
    NullSpaceComponent,
    PolicyLearner,
    ProjectionLearner,
)
from cclearn.systems import ThreeLinkArm, make_arm, make_toy

__all__ = ["MODELS_DIR", "datasets", "models", "main"]

MODELS_DIR = Path(__file__).resolve().parent / "models"

#: Methods whose output is recorded, per estimator class.
PREDICTIONS = {
    "NullSpaceComponent": ("predict",),
    "ConstraintModel": ("predict_projection", "predict_constraint"),
    "ClosedFormConstraint": ("predict_projection", "predict_constraint"),
    "PolicyLearner": ("predict",),
    "ProjectionLearner": ("predict_projection", "predict_constraint", "predict_null_space"),
}


def datasets():
    """The training data: the toy system (2-D) and the three-link arm (selection kind)."""
    toy = make_toy(60, "limit_cycle", random_state=0)
    arm = make_arm("xz", n_trajectories=4, n_steps=15, random_state=0)
    return toy, arm


def models(toy, arm):
    """(name, data set name, fitted model) for every estimator and kind."""
    jacobian = ThreeLinkArm().jacobian
    small = dict(n_basis=5, n_restarts=1, random_state=0)
    out = [
        ("null_space", "toy", NullSpaceComponent(**small).fit(toy.X, toy.U)),
    ]
    for kind, data, extra in (
        ("state_independent", toy, {}),
        ("state_dependent", toy, {"n_basis": 5}),
        ("selection", arm, {"jacobian": jacobian}),
    ):
        name = "toy" if data is toy else "arm"
        out.append(
            (
                f"constraint_{kind}",
                name,
                ConstraintModel(kind, random_state=0, **extra).fit(data.X, data.U_ns, data.U_ts),
            )
        )
        out.append(
            (
                f"closed_form_{kind}",
                name,
                ClosedFormConstraint(kind, random_state=0, **extra).fit(
                    data.X, data.U_ns, data.U_ts
                ),
            )
        )
    for model in ("rbf", "local_linear"):
        policy = PolicyLearner(model, n_basis=5, random_state=0).fit(toy.X, toy.U_ns)
        out.append((f"policy_{model}", "toy", policy))
    for kind, data, extra in (
        ("state_independent", toy, {}),
        ("state_dependent", toy, {}),
        ("selection", arm, {"jacobian": jacobian}),
    ):
        name = "toy" if data is toy else "arm"
        for refine in (False, True):
            learner = ProjectionLearner(kind, refine=refine, **small, **extra)
            out.append((f"projection_{kind}_refine_{refine}", name, learner.fit(data.X, data.U)))
    closed = ProjectionLearner("state_dependent", method="closed_form", **small)
    out.append(("projection_closed_form", "toy", closed.fit(toy.X, toy.U)))
    return out


def main() -> None:
    warnings.simplefilter("ignore")
    MODELS_DIR.mkdir(parents=True, exist_ok=True)
    toy, arm = datasets()
    states = {"toy": toy.X[::3], "arm": arm.X[::3]}
    expected = {f"states/{key}": value for key, value in states.items()}
    for name, data_name, model in models(toy, arm):
        cclearn.save(model, MODELS_DIR / f"{name}.npz")
        expected[f"{name}/dataset"] = np.array(data_name)
        for method in PREDICTIONS[type(model).__name__]:
            expected[f"{name}/{method}"] = getattr(model, method)(states[data_name])
    np.savez(MODELS_DIR / "expected.npz", **expected)


if __name__ == "__main__":
    main()
