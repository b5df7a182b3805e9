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
