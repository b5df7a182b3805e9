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
    return ProjectionLearner("state_dependent", n_basis=16, random_state=0).fit(toy.X, toy.U)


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
    with pytest.raises(ValueError, match=r"not a cclearn model \(text, starting 'hello'"):
        cclearn.load(text)


def test_an_npz_of_python_objects_is_refused_without_pointing_at_pickle(tmp_path):
    """Regression: NumPy's own message advised loading the file with allow_pickle."""
    path = tmp_path / "objects.npz"
    np.savez(path, a=np.array([{"x": 1}], dtype=object))
    with pytest.raises(ValueError, match="not a cclearn model") as info:
        cclearn.load(path)
    assert "allow_pickle" not in str(info.value)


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


# --------------------------------------------------------------------- registry
def test_every_estimator_is_registered_under_the_name_files_carry():
    from cclearn._persistence import registered_classes

    registry = registered_classes()
    for cls in (
        cclearn.ClosedFormConstraint,
        ConstraintModel,
        NullSpaceComponent,
        cclearn.PolicyLearner,
        ProjectionLearner,
    ):
        assert registry[cls.__name__] is cls
    assert "ActionEstimator" not in registry  # the base class has no state to save


def fitted_attribute_uses(source: str) -> list[str]:
    """Fitted attributes (``x.name_``) and estimator classes a module's code names."""
    import ast

    estimators = {"NullSpaceComponent", "ConstraintModel", "ClosedFormConstraint"}
    estimators |= {"PolicyLearner", "ProjectionLearner"}
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr.endswith("_"):
            if not node.attr.startswith("_"):
                found.append(node.attr)
        elif isinstance(node, ast.Name) and node.id in estimators:
            found.append(node.id)
    return found


def test_persistence_holds_no_estimator_code():
    """Regression: _persistence.py once wrote the fitted attributes of three estimators
    itself, by name (49 uses), and imported them."""
    import inspect

    import cclearn._persistence as persistence

    assert fitted_attribute_uses(inspect.getsource(persistence)) == []
    assert fitted_attribute_uses("model.weights_ = ProjectionLearner()") == [
        "weights_",
        "ProjectionLearner",
    ]


def _edit_metadata(path, change):
    def edit(arrays):
        document = json.loads(arrays["__metadata__"].tobytes())
        change(document)
        arrays["__metadata__"] = np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)

    _rewrite(path, edit)


def test_unknown_class_name_is_refused(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)
    _edit_metadata(path, lambda document: document["model"].update({"class": "os.system"}))
    with pytest.raises(ValueError, match="unknown estimator class 'os.system'"):
        cclearn.load(path)


def test_unknown_nested_class_name_is_refused(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)

    def rename(document):
        document["model"]["null_space"]["class"] = "Pipeline"

    _edit_metadata(path, rename)
    with pytest.raises(ValueError, match="unknown estimator class 'Pipeline'"):
        cclearn.load(path)


def test_newer_format_version_says_so(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)
    _edit_metadata(path, lambda document: document.update({"version": 2}))
    with pytest.raises(ValueError, match="version 2.*newer cclearn"):
        cclearn.load(path)


@pytest.mark.parametrize("model", [None, [], {"class": "ProjectionLearner"}])
def test_metadata_without_a_model_is_refused(tmp_path, fitted, model):
    path = tmp_path / "model.npz"
    fitted.save(path)
    _edit_metadata(path, lambda document: document.update({"model": model}))
    with pytest.raises(ValueError, match="incomplete model metadata"):
        cclearn.load(path)


def test_missing_array_is_refused(tmp_path, fitted):
    path = tmp_path / "model.npz"
    fitted.save(path)

    def drop(arrays):
        del arrays["null_space/ranks"]
        document = json.loads(arrays["__metadata__"].tobytes())
        del document["digests"]["null_space/ranks"]
        arrays["__metadata__"] = np.frombuffer(json.dumps(document).encode(), dtype=np.uint8)

    _rewrite(path, drop)
    with pytest.raises(ValueError, match="incomplete model metadata.*ranks"):
        cclearn.load(path)


def test_a_new_estimator_saves_through_the_same_hooks(tmp_path):
    from cclearn._base import ActionEstimator

    class MeanAction(ActionEstimator):
        def __init__(self, scale=1.0):
            self.scale = scale

        def fit(self, X, U):
            self.mean_ = self.scale * np.mean(U, axis=0)
            self.n_features_in_ = np.shape(X)[1]
            return self

        def _persist_state(self, prefix, arrays):
            arrays[prefix + "mean"] = self.mean_
            return {"scalars": {"n_features_in_": self.n_features_in_}}

        def _restore_state(self, meta, prefix, arrays, jacobian):
            self.mean_ = arrays[prefix + "mean"]

    model = MeanAction(scale=2.0).fit(np.zeros((3, 2)), np.arange(6.0).reshape(3, 2))
    model.save(tmp_path / "mean.npz")
    loaded = cclearn.load(tmp_path / "mean.npz")
    assert type(loaded) is MeanAction
    assert loaded.scale == 2.0
    assert np.array_equal(loaded.mean_, model.mean_)


def test_estimator_without_hooks_cannot_be_saved(tmp_path):
    from cclearn._base import ActionEstimator

    class NoHooks(ActionEstimator):
        def fit(self, X, U):
            self.done_ = True
            return self

    with pytest.raises(TypeError, match="persistence hooks"):
        NoHooks().fit(None, None).save(tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()


def test_two_classes_cannot_share_a_saved_name():
    with pytest.raises(TypeError, match="'NullSpaceComponent' is taken"):

        class NullSpaceComponent(cclearn.NullSpaceComponent):
            pass
