"""Symmetric banded matrices in LAPACK lower storage, the form every solver here works on.

``ab[k, j] = A[j + k, j]`` for ``0 <= k <= bw``: row 0 is the diagonal, row k the k-th
sub-diagonal (zero-padded at its end). This is what ``scipy.linalg.cholesky_banded(lower=True)``
takes.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def from_sparse(A, bw: int) -> np.ndarray:
    """Lower band storage of a symmetric sparse matrix of half-bandwidth ``bw``."""
    A = sp.csr_matrix(A)
    n = A.shape[0]
    ab = np.zeros((bw + 1, n))
    for k in range(bw + 1):
        ab[k, :n - k] = A.diagonal(-k)
    return ab


def to_sparse(ab: np.ndarray) -> sp.csr_matrix:
    """The symmetric CSR matrix of a lower band storage."""
    bw, n = ab.shape[0] - 1, ab.shape[1]
    diags = [ab[0]] + [ab[k, :n - k] for k in range(1, bw + 1)]
    lower = sp.diags(diags, [-k for k in range(bw + 1)], shape=(n, n))
    return sp.csr_matrix(lower + sp.triu(lower.T, 1))


def matvec(ab: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A @ x for symmetric lower band storage; x may be (n,) or (n, m)."""
    bw, n = ab.shape[0] - 1, ab.shape[1]
    x = np.asarray(x)
    col = ab if x.ndim == 1 else ab[..., None]
    y = col[0] * x
    for k in range(1, bw + 1):
        y[k:] += col[k, :n - k] * x[:n - k]
        y[:n - k] += col[k, :n - k] * x[k:]
    return y


def to_general(ab: np.ndarray) -> np.ndarray:
    """Full (l = u = bw) band storage for ``scipy.linalg.solve_banded`` of a symmetric matrix."""
    bw, n = ab.shape[0] - 1, ab.shape[1]
    g = np.zeros((2 * bw + 1, n), dtype=ab.dtype)
    g[bw] = ab[0]
    for k in range(1, bw + 1):
        g[bw + k, :n - k] = ab[k, :n - k]      # sub-diagonal k
        g[bw - k, k:] = ab[k, :n - k]          # super-diagonal k
    return g
