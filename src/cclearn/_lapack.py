"""SciPy's BLAS and LAPACK routines of the Levenberg–Marquardt solver, called without the GIL.

SciPy's wrappers in :mod:`scipy.linalg.blas` and :mod:`scipy.linalg.lapack` hold the
interpreter lock while the routine runs, so two fits (or two fold paths of one fit) in
threads take turns: ``python benchmarks/thread_limits.py`` measured two threads running
``dsyrk`` at 0.8× the speed of one. SciPy also exports the very same routines, for
compiled extensions, as C function pointers in :mod:`scipy.linalg.cython_blas` and
:mod:`scipy.linalg.cython_lapack` (``__pyx_capi__``); :mod:`ctypes` calls a C function
pointer with the lock released. The routines are the ones the wrappers call, in the same
library, with the same arguments, so the results are the same to the last bit
(``tests/test_lapack.py`` checks each against its SciPy wrapper).

Only what :mod:`cclearn._optimize` needs is here: the upper triangle of RᵀR (``dsyrk``), the
Cholesky factorisation (``dpotrf``), its solve (``dpotrs``) and a triangular solve
(``dtrtrs``), all in double precision, with the 32-bit integers of SciPy's LAPACK.
"""

from __future__ import annotations

import ctypes

import numpy as np
import scipy.linalg.cython_blas as _cython_blas
import scipy.linalg.cython_lapack as _cython_lapack
from numpy.typing import NDArray

__all__ = ["cholesky_lower", "cholesky_solve_lower", "syrk_upper", "triangular_solve_transposed"]

_capsule_name = ctypes.pythonapi.PyCapsule_GetName
_capsule_name.restype = ctypes.c_char_p
_capsule_name.argtypes = [ctypes.py_object]
_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]

# Every argument is passed by reference: as an address (an int), which ctypes passes on
# with the least work, or as a one-letter Fortran CHARACTER
_ADDRESS = ctypes.c_void_p
_FLAG = ctypes.c_char_p
_INT = _ARRAY = _DOUBLE = _ADDRESS


def _routine(module, name: str, *argtypes):
    """The routine ``name`` exported by ``module`` as a ctypes function (lock released)."""
    capsule = module.__pyx_capi__[name]
    address = _capsule_pointer(capsule, _capsule_name(capsule))
    return ctypes.CFUNCTYPE(None, *argtypes)(address)


# the Fortran signatures (every argument by reference)
_dsyrk = _routine(
    _cython_blas, "dsyrk", _FLAG, _FLAG, _INT, _INT, _DOUBLE, _ARRAY, _INT, _DOUBLE, _ARRAY, _INT
)
_dpotrf = _routine(_cython_lapack, "dpotrf", _FLAG, _INT, _ARRAY, _INT, _INT)
_dpotrs = _routine(_cython_lapack, "dpotrs", _FLAG, _INT, _INT, _ARRAY, _INT, _ARRAY, _INT, _INT)
_dtrtrs = _routine(
    _cython_lapack, "dtrtrs", _FLAG, _FLAG, _FLAG, _INT, _INT, _ARRAY, _INT, _ARRAY, _INT, _INT
)


# Integers and doubles that the routines only read: one object per value, made on first
# use, kept for the life of the process and shared by every call and thread
_CONSTANTS: dict[tuple[type, int | float], ctypes._SimpleCData] = {}
# the element type through which an array's buffer is lent to ctypes for its address
_BYTE = ctypes.c_char


def _constant(kind: type, value) -> ctypes._SimpleCData:
    """A C ``int`` or ``double`` holding ``value`` that no routine writes to."""
    key = (kind, value)
    found = _CONSTANTS.get(key)
    if found is None:
        found = _CONSTANTS.setdefault(key, kind(value))
    return found


def _address(array: NDArray[np.float64]) -> int:
    """The address of a contiguous array's first element.

    Through the buffer protocol, a few times cheaper than ``array.ctypes.data`` (which
    builds an object per call; these routines are called thousands of times a fit); a
    read-only array, which the protocol will not lend as writable, takes that route.
    """
    try:
        return ctypes.addressof(_BYTE.from_buffer(array if array.flags.c_contiguous else array.T))
    except (TypeError, ValueError):
        return array.ctypes.data


def _square(matrix: NDArray[np.float64], name: str) -> int:
    if (
        matrix.dtype != np.float64
        or matrix.ndim != 2
        or matrix.shape[0] != matrix.shape[1]
        or not matrix.flags.f_contiguous
    ):
        raise ValueError(
            f"{name} must be a square Fortran-ordered float64 matrix; got dtype "
            f"{matrix.dtype}, shape {matrix.shape}."
        )
    return matrix.shape[0]


def _right_hand_side(vector: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    if vector.shape != (n,):
        raise ValueError(f"the right-hand side must have shape ({n},); got {vector.shape}.")
    return np.array(vector, dtype=np.float64, copy=True)


def syrk_upper(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """The upper triangle of rowsᵀrows, zeros below the diagonal.

    What ``scipy.linalg.blas.dsyrk(1.0, rows.T, trans=0, c=zeros, overwrite_c=1)`` returns
    for a C-ordered ``rows`` and Fortran-ordered zeros.

    Parameters
    ----------
    rows : ndarray of shape (n, p), C-ordered float64

    Returns
    -------
    ndarray of shape (p, p), Fortran-ordered
    """
    if rows.dtype != np.float64 or rows.ndim != 2 or not rows.flags.c_contiguous:
        raise ValueError(
            f"rows must be a C-ordered float64 matrix; got dtype {rows.dtype}, shape {rows.shape}."
        )
    n, p = rows.shape
    out = np.zeros((p, p), order="F")
    if n == 0 or p == 0:
        return out
    # rows.T (p × n) is Fortran-ordered with leading dimension p: C = 1·AAᵀ + 0·C, A = rowsᵀ
    size, depth = _constant(ctypes.c_int, p), _constant(ctypes.c_int, n)
    one, zero = _constant(ctypes.c_double, 1.0), _constant(ctypes.c_double, 0.0)
    at = ctypes.addressof
    _dsyrk(
        b"U",
        b"N",
        at(size),
        at(depth),
        at(one),
        _address(rows),
        at(size),
        at(zero),
        _address(out),
        at(size),
    )
    return out


def cholesky_lower(matrix: NDArray[np.float64]) -> int:
    """Factorise ``matrix`` = L Lᵀ in place (``dpotrf``, lower); its upper triangle is left
    as it was, as with ``scipy.linalg.lapack.dpotrf(..., lower=1, clean=0)``.

    Parameters
    ----------
    matrix : ndarray of shape (n, n), Fortran-ordered float64
        Overwritten by L in its lower triangle.

    Returns
    -------
    int
        LAPACK's ``info``: 0 on success, k > 0 if the leading minor of order k is not
        positive definite.
    """
    n = _square(matrix, "matrix")
    if not matrix.flags.writeable:
        raise ValueError(
            "matrix is factorised in place and must be writeable; got a read-only one."
        )
    size, info = _constant(ctypes.c_int, n), ctypes.c_int(0)
    at = ctypes.addressof
    _dpotrf(b"L", at(size), _address(matrix), at(size), at(info))
    return info.value


def _solve(routine, flags: tuple[bytes, ...], matrix, vector, name: str):
    """x of one right-hand side by ``routine`` (``dpotrs`` or ``dtrtrs``, whose arguments
    after the flags are n, nrhs, A, lda, B, ldb, info)."""
    n = _square(matrix, name)
    solution = _right_hand_side(vector, n)
    size, columns, info = _constant(ctypes.c_int, n), _constant(ctypes.c_int, 1), ctypes.c_int(0)
    at = ctypes.addressof
    routine(
        *flags,
        at(size),
        at(columns),
        _address(matrix),
        at(size),
        _address(solution),
        at(size),
        at(info),
    )
    return solution


def cholesky_solve_lower(factor: NDArray[np.float64], vector: NDArray[np.float64]):
    """x with L Lᵀ x = ``vector`` (``dpotrs``, lower), L from :func:`cholesky_lower`.

    Parameters
    ----------
    factor : ndarray of shape (n, n), Fortran-ordered float64
    vector : ndarray of shape (n,)

    Returns
    -------
    ndarray of shape (n,)
    """
    return _solve(_dpotrs, (b"L",), factor, vector, "factor")


def triangular_solve_transposed(upper: NDArray[np.float64], vector: NDArray[np.float64]):
    """x with Rᵀ x = ``vector``, R the upper triangle of ``upper`` (``dtrtrs``, upper,
    transposed, non-unit diagonal); x = ``vector`` unchanged if R has a zero on its
    diagonal, as LAPACK leaves it.

    Parameters
    ----------
    upper : ndarray of shape (n, n), Fortran-ordered float64
    vector : ndarray of shape (n,)

    Returns
    -------
    ndarray of shape (n,)
    """
    return _solve(_dtrtrs, (b"U", b"T", b"N"), upper, vector, "upper")
