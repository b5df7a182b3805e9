"""Saving and loading: bit-identical round trips, refusal of damaged files, no pickle."""

import json
import zipfile

import numpy as np
import pytest

import cclearn
from cclearn import ConstraintModel, NullSpaceComponent, ProjectionLearner
from cclearn.systems import ThreeLinkArm, make_arm, make_toy


@pytest.fixture(scope="module")
def toy():
    return make_toy(100, "limit_cycle", random_state=0)


@pytest.fixture(scope="module")
def fitted(toy):
    return ProjectionLearner("state_dependent", n_basis=8, random_state=0).fit(toy.X, toy.U)


def test_round_trip_is_bit_identical(tmp_path, toy, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)
    loaded = cclearn.load(path)
    assert type(loaded) is ProjectionLearner
    assert loaded.get_params() == fitted.get_params()
    assert loaded.n_constraints_ == fitted.n_constraints_
    assert np.array_equal(loaded.predict_projection(toy.X), fitted.predict_projection(toy.X))
    assert np.array_equal(loaded.predict_null_space(toy.X), fitted.predict_null_space(toy.X))
    for name in ("ns", "ts", "combined"):
        assert np.array_equal(
            loaded.constraint_.rank_trace_[name], fitted.constraint_.rank_trace_[name]
        )


@pytest.mark.parametrize("kind", ["state_independent", "state_dependent"])
def test_each_estimator_round_trips(tmp_path, toy, kind):
    for model in (
        NullSpaceComponent(6, random_state=0).fit(toy.X, toy.U),
        ConstraintModel(kind, n_basis=6, random_state=0).fit(toy.X, toy.U_ns, toy.U_ts),
    ):
        path = tmp_path / f"{type(model).__name__}.npz"
        cclearn.save(model, path)
        loaded = cclearn.load(path)
        method = "predict" if isinstance(model, NullSpaceComponent) else "predict_projection"
        assert np.array_equal(getattr(loaded, method)(toy.X), getattr(model, method)(toy.X))


def test_selection_model_needs_its_jacobian_again(tmp_path):
    arm = ThreeLinkArm()
    data = make_arm("xz", n_trajectories=5, random_state=0)
    model = ConstraintModel("selection", jacobian=arm.jacobian, random_state=0)
    model.fit(data.X, data.U_ns, data.U_ts)
    path = tmp_path / "selection.npz"
    model.save(path)
    with pytest.raises(ValueError, match="jacobian"):
        cclearn.load(path)
    loaded = cclearn.load(path, jacobian=arm.jacobian)
    assert np.array_equal(loaded.predict_projection(data.X), model.predict_projection(data.X))


def test_truncated_file_is_refused(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a readable cclearn model"):
        cclearn.load(path)


def _rewrite(path, change):
    with np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    change(arrays)
    np.savez(path, **arrays)


def test_tampered_array_is_refused(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)

    def nudge(arrays):
        key = next(k for k in arrays if k.endswith("weights"))
        arrays[key] = arrays[key] + 1e-9

    _rewrite(path, nudge)
    with pytest.raises(ValueError, match="altered"):
        cclearn.load(path)


def test_wrong_version_is_refused(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)

    def bump(arrays):
        document = json.loads(arrays["__metadata__"].tobytes())
        document["version"] = 99
        arrays["__metadata__"] = np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)

    _rewrite(path, bump)
    with pytest.raises(ValueError, match="version 99"):
        cclearn.load(path)


def test_foreign_and_missing_files_are_refused(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ValueError, match="not a cclearn model"):
        cclearn.load(other)
    with pytest.raises(ValueError, match="no model file"):
        cclearn.load(tmp_path / "missing.npz")
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not a readable"):
        cclearn.load(text)


def test_file_holds_no_pickled_object(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)
    with zipfile.ZipFile(path) as archive:
        for name in archive.namelist():
            header = archive.read(name)[:128]
            assert b"'descr': '|O'" not in header  # object arrays would need pickle
    assert [p.name for p in tmp_path.iterdir()] == ["model.npz"]  # no temporary left


def test_failed_write_leaves_previous_file_intact(tmp_path, fitted, monkeypatch):
    path = tmp_path / "model.npz"
    fitted.save(path)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError):
        fitted.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["model.npz"]


def test_unfitted_model_cannot_be_saved(tmp_path):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        ProjectionLearner().save(tmp_path / "x.npz")
