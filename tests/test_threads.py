"""The one-thread contexts of cclearn._threads, and the small-vector norm of _optimize."""

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from cclearn._optimize import _norm
from cclearn._threads import single_threaded, single_threaded_blas


def _threads(user_api):
    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == user_api]


def test_single_threaded_blas_limits_blas_and_restores_it():
    before = _threads("blas")
    if not before:
        pytest.skip("no BLAS thread pool found by threadpoolctl")
    with single_threaded_blas():
        assert _threads("blas") == [1] * len(before)
    assert _threads("blas") == before


def test_single_threaded_limits_every_pool_and_is_reentrant():
    before = {api: _threads(api) for api in ("blas", "openmp")}
    with single_threaded():
        for api, counts in before.items():
            assert _threads(api) == [1] * len(counts)
        with single_threaded_blas():  # nested, as a fit inside an experiment does
            assert _threads("blas") == [1] * len(before["blas"])
        assert _threads("blas") == [1] * len(before["blas"])
    assert {api: _threads(api) for api in before} == before


@pytest.mark.parametrize("size", [1, 3, 200, 301])
def test_norm_is_numpys_bit_for_bit(size):
    vector = np.random.default_rng(size).normal(size=size) * 10.0 ** (size % 7)
    assert _norm(vector) == np.linalg.norm(vector)
    assert np.isinf(_norm(np.array([np.inf, 1.0]))) and np.isnan(_norm(np.array([np.nan])))


# ---------------------------------------------------------------- thread_map and n_jobs


def test_thread_map_keeps_the_order_and_runs_in_the_callers_thread_by_default():
    import threading

    from cclearn._threads import thread_map

    caller = threading.get_ident()
    names = thread_map(lambda i: (i * i, threading.get_ident()), range(5), None)
    assert [value for value, _ in names] == [0, 1, 4, 9, 16]
    assert {ident for _, ident in names} == {caller}
    pooled = thread_map(lambda i: (i, threading.current_thread().name), range(6), 2)
    assert [i for i, _ in pooled] == list(range(6))
    assert all(name.startswith("cclearn") for _, name in pooled)
    assert thread_map(lambda i: i, [], 2) == []


def test_thread_count_counts_as_scikit_learn_and_ignores_joblib_backends():
    import threading

    from joblib import cpu_count, parallel_config

    from cclearn._threads import thread_count, thread_map

    assert thread_count(None) == 1 and thread_count(1) == 1 and thread_count(3) == 3
    assert thread_count(-1) == cpu_count()
    assert thread_count(-2) == max(1, cpu_count() - 1)
    assert thread_count(-10_000) == 1
    caller = threading.get_ident()
    with parallel_config(backend="threading", n_jobs=4):  # a joblib context: not ours
        idents = thread_map(lambda _: threading.get_ident(), range(4), None)
    assert set(idents) == {caller}


def test_thread_map_raises_what_the_function_raised():
    from cclearn._threads import thread_map

    def fail_on_three(i):
        if i == 3:
            raise RuntimeError("three")
        return i

    with pytest.raises(RuntimeError, match="three"):
        thread_map(fail_on_three, range(5), 2)


@pytest.fixture(scope="module")
def arm():
    from cclearn.systems import make_arm

    return make_arm("xz", n_trajectories=8, n_steps=25, random_state=3)


def _same_fit(first, second, arrays):
    for name in arrays:
        assert np.array_equal(getattr(first, name), getattr(second, name)), name


@pytest.mark.parametrize("n_jobs", [2, -1])
def test_null_space_component_is_the_same_in_threads(arm, n_jobs):
    from cclearn import NullSpaceComponent

    one = NullSpaceComponent(20, random_state=0).fit(arm.X, arm.U)
    many = NullSpaceComponent(20, random_state=0, n_jobs=n_jobs).fit(arm.X, arm.U)
    _same_fit(one, many, ["weights_", "ranks_", "fold_costs_", "folds_kept_"])
    assert one.n_iter_ == many.n_iter_ and one.stop_reason_ == many.stop_reason_
    assert np.array_equal(one.predict(arm.X), many.predict(arm.X))


@pytest.mark.parametrize("kind", ["state_dependent", "state_independent"])
def test_constraint_model_is_the_same_in_threads(arm, kind):
    from cclearn import ConstraintModel

    U_ts = arm.U - arm.U_ns
    one = ConstraintModel(kind, 20, n_restarts=2, random_state=0).fit(arm.X, arm.U_ns, U_ts)
    many = ConstraintModel(kind, 20, n_restarts=2, random_state=0, n_jobs=2)
    many.fit(arm.X, arm.U_ns, U_ts)
    _same_fit(one, many, ["weights_", "frames_"])
    assert one.n_constraints_ == many.n_constraints_ and one.n_iter_ == many.n_iter_


def test_projection_learner_is_the_same_in_threads_and_passes_them_on(arm):
    from cclearn import NullSpaceComponent, ProjectionLearner

    one = ProjectionLearner(n_basis=20, random_state=0).fit(arm.X, arm.U)
    many = ProjectionLearner(n_basis=20, random_state=0, n_jobs=2).fit(arm.X, arm.U)
    assert many.null_space_.n_jobs == 2 and many.constraint_.n_jobs == 2
    assert np.array_equal(one.predict_projection(arm.X), many.predict_projection(arm.X))
    assert one.refinement_["cost_after"] == many.refinement_["cost_after"]
    # a given step with threads of its own keeps them; one without takes the learner's
    given = ProjectionLearner(null_space=NullSpaceComponent(20, n_jobs=1), n_jobs=2)
    given.fit(arm.X, arm.U)
    assert given.null_space_.n_jobs == 1 and given.constraint_.n_jobs == 2


@pytest.mark.parametrize("value", [0, 1.5, "2", True])
def test_a_bad_thread_count_is_refused_by_every_estimator(arm, value):
    from cclearn import ConstraintModel, NullSpaceComponent, ProjectionLearner

    for estimator, targets in (
        (NullSpaceComponent(4, n_jobs=value), (arm.X, arm.U)),
        (ConstraintModel(n_basis=4, n_jobs=value), (arm.X, arm.U_ns)),
        (ProjectionLearner(n_basis=4, n_jobs=value), (arm.X, arm.U)),
    ):
        with pytest.raises(ValueError, match=r"n_jobs must be None or a non-zero integer"):
            estimator.fit(*targets)
