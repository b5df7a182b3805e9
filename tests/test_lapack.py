"""cclearn._lapack calls SciPy's own BLAS and LAPACK routines without the GIL: each must
give what SciPy's wrapper gives, bit for bit, and refuse arrays it cannot pass as they are."""

import threading

import numpy as np
import pytest
from scipy.linalg.blas import dsyrk
from scipy.linalg.lapack import dpotrf, dpotrs, dtrtrs

from cclearn._lapack import (
    cholesky_lower,
    cholesky_solve_lower,
    syrk_upper,
    triangular_solve_transposed,
)


def _spd(size: int, seed: int) -> np.ndarray:
    rows = np.random.default_rng(seed).normal(size=(2 * size + 3, size))
    return np.asfortranarray(rows.T @ rows + 1e-3 * np.eye(size))


@pytest.mark.parametrize(("n", "p", "seed"), [(1, 1, 0), (7, 3, 1), (500, 40, 2), (2000, 300, 3)])
def test_syrk_upper_is_scipys_dsyrk(n, p, seed):
    rows = np.random.default_rng(seed).normal(size=(n, p)) * 10.0 ** (seed - 1)
    kept = rows.copy()
    expected = dsyrk(1.0, rows.T, trans=0, c=np.zeros((p, p), order="F"), overwrite_c=1)
    got = syrk_upper(rows)
    assert got.flags.f_contiguous and got.shape == (p, p)
    assert np.array_equal(got, expected)
    assert np.array_equal(np.tril(got, -1), np.zeros((p, p)))
    assert np.array_equal(rows, kept)  # the input is read, not written


def test_syrk_upper_of_no_rows_is_zero():
    assert np.array_equal(syrk_upper(np.zeros((0, 4))), np.zeros((4, 4)))


@pytest.mark.parametrize(("size", "seed"), [(1, 0), (5, 1), (64, 2), (301, 3)])
def test_cholesky_and_its_solves_are_scipys(size, seed):
    matrix = _spd(size, seed)
    vector = np.random.default_rng(seed + 10).normal(size=size)
    expected, expected_info = dpotrf(matrix.copy(order="F"), lower=1, clean=0, overwrite_a=1)
    factor = matrix.copy(order="F")
    info = cholesky_lower(factor)
    assert info == expected_info == 0
    assert np.array_equal(factor, expected)  # L below, the matrix's upper triangle kept
    assert np.array_equal(np.triu(factor, 1), np.triu(matrix, 1))
    solution = cholesky_solve_lower(factor, vector)
    assert np.array_equal(solution, dpotrs(expected, vector, lower=1)[0])
    np.testing.assert_allclose(matrix @ solution, vector, rtol=1e-6, atol=1e-8)
    # the call _optimize makes for q = L⁻¹p: Lᵀ, copied to Fortran order, transposed
    q = triangular_solve_transposed(np.asfortranarray(factor.T), solution)
    assert np.array_equal(q, dtrtrs(factor.T, solution, lower=0, trans=1)[0])
    np.testing.assert_allclose(np.tril(factor) @ q, solution, rtol=1e-8, atol=1e-10)


def test_cholesky_reports_the_first_minor_that_is_not_positive():
    matrix = np.asfortranarray(np.diag([4.0, 1.0, -1.0, 2.0]))
    expected_info = dpotrf(matrix.copy(order="F"), lower=1, clean=0)[1]
    assert cholesky_lower(matrix.copy(order="F")) == expected_info == 3


def test_triangular_solve_leaves_the_vector_where_the_diagonal_has_a_zero():
    upper = np.asfortranarray(np.array([[1.0, 2.0], [0.0, 0.0]]))
    vector = np.array([1.0, 1.0])
    expected = dtrtrs(upper, vector, lower=0, trans=1)[0]
    assert np.array_equal(triangular_solve_transposed(upper, vector), expected)


def test_read_only_inputs_are_read_as_writeable_ones_are():
    # read-only arrays reach the routines by another route (the buffer protocol lends
    # only writeable ones): the same bits
    rows = np.random.default_rng(4).normal(size=(60, 9))
    factor = _spd(9, 4)
    cholesky_lower(factor)
    vector = np.random.default_rng(5).normal(size=9)
    expected = (syrk_upper(rows), cholesky_solve_lower(factor, vector))
    for array in (rows, factor, vector):
        array.flags.writeable = False
    assert np.array_equal(syrk_upper(rows), expected[0])
    assert np.array_equal(cholesky_solve_lower(factor, vector), expected[1])
    with pytest.raises(ValueError, match="writeable"):
        cholesky_lower(factor)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: syrk_upper(np.zeros((3, 2), order="F")), "C-ordered float64"),
        (lambda: syrk_upper(np.zeros((3, 2), dtype=np.float32)), "C-ordered float64"),
        (lambda: cholesky_lower(np.eye(3)[:, :2].copy(order="F")), "square Fortran"),
        (lambda: cholesky_lower(np.ascontiguousarray(_spd(3, 0)[:, ::-1])), "square Fortran"),
        (lambda: cholesky_solve_lower(_spd(3, 0), np.ones(2)), r"shape \(3,\)"),
        (lambda: triangular_solve_transposed(_spd(3, 0), np.ones((3, 1))), r"shape \(3,\)"),
    ],
)
def test_arrays_that_cannot_be_passed_as_they_are_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_routines_give_the_same_bits_from_several_threads():
    matrices = [_spd(120, seed) for seed in range(6)]
    rows = [np.random.default_rng(seed).normal(size=(800, 90)) for seed in range(6)]

    def work(index):
        factor = matrices[index].copy(order="F")
        cholesky_lower(factor)
        return syrk_upper(rows[index]), factor

    alone = [work(i) for i in range(6)]
    together = [None] * 6
    threads = [
        threading.Thread(target=lambda i=i: together.__setitem__(i, work(i))) for i in range(6)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for (gram, factor), (gram_t, factor_t) in zip(alone, together, strict=True):
        assert np.array_equal(gram, gram_t) and np.array_equal(factor, factor_t)
