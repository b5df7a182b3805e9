"""Model files written by earlier cclearn still load, and predict as they did: to rounding
across machines, to the bit when saved again in the same environment.

The files under tests/data/models/ and their expected predictions were written by
tests/data/make_models.py (its docstring names the commit). A change to the save format
that breaks them must bump ``FORMAT_VERSION`` and keep a reader for version 1.
"""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import cclearn
from cclearn.systems import ThreeLinkArm

MODELS = Path(__file__).resolve().parent / "data" / "models"
EXPECTED = MODELS / "expected.npz"
NAMES = sorted(path.stem for path in MODELS.glob("*.npz") if path != EXPECTED)
CLASSES = {
    "null_space": "NullSpaceComponent",
    "constraint": "ConstraintModel",
    "closed_form": "ClosedFormConstraint",
    "policy": "PolicyLearner",
    "projection": "ProjectionLearner",
}


@pytest.fixture(scope="module")
def expected():
    with np.load(EXPECTED, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def _load(path):
    return cclearn.load(path, jacobian=ThreeLinkArm().jacobian)


def _predictions(name, expected):
    prefix = name + "/"
    return {
        key[len(prefix) :]: value
        for key, value in expected.items()
        if key.startswith(prefix) and key != prefix + "dataset"
    }


def test_every_estimator_and_kind_has_a_file():
    assert len(NAMES) == 16
    assert {name for name in NAMES if name.startswith("projection_")} >= {
        f"projection_{kind}_refine_{refine}"
        for kind in ("state_independent", "state_dependent", "selection")
        for refine in (False, True)
    }


def _assert_same_predictions(predicted, stored, what):
    """To rounding, not to the bit: the stored values were computed on another machine, and
    NumPy's bundled OpenBLAS picks its kernels by CPU, so the same model's predictions differ
    in the last bits between machines and versions (measured below 1e-15 absolute: NumPy
    1.24 in the minimum-versions run, NumPy 2.4.6 on an AMD EPYC, whose OpenBLAS uses its
    Haswell kernels). A loading error would be of the order of the values themselves.
    Within one environment, saving again is checked to the bit
    (``test_old_file_saves_again_with_the_same_predictions``)."""
    assert_allclose(predicted, stored, rtol=1e-8, atol=1e-13, err_msg=what)


@pytest.mark.parametrize("name", NAMES)
def test_old_file_predicts_identically(name, expected):
    model = _load(MODELS / f"{name}.npz")
    family = next(prefix for prefix in CLASSES if name.startswith(prefix))
    assert type(model).__name__ == CLASSES[family]
    states = expected["states/" + str(expected[f"{name}/dataset"])]
    predictions = _predictions(name, expected)
    assert predictions
    for method, values in predictions.items():
        _assert_same_predictions(getattr(model, method)(states), values, f"{name}.{method}")


@pytest.mark.parametrize("name", NAMES)
def test_old_file_saves_again_with_the_same_predictions(name, expected, tmp_path):
    model = _load(MODELS / f"{name}.npz")
    path = tmp_path / "again.npz"
    model.save(path)
    again = _load(path)
    assert again.get_params(deep=False).keys() == model.get_params(deep=False).keys()
    states = expected["states/" + str(expected[f"{name}/dataset"])]
    for method, values in _predictions(name, expected).items():
        predicted = getattr(again, method)(states)
        # the same environment: saving again changes nothing, to the bit
        assert_array_equal(predicted, getattr(model, method)(states), err_msg=name)
        _assert_same_predictions(predicted, values, f"{name}.{method}")
