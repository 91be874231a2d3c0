"""The eliminant matrix of R(s) and P(s) (Eqs. III.4.7-III.4.8, Definition III.4.1, Theorem III.4.1).

For k = 1, 2, ... the stacked polynomial matrix

    [R; s R; ...; s^(k-1) R; P; s P; ...; s^(k-1) P]      (k(p+m) x m, Eq. III.4.7)

equals ``M_ek S_ek(s)``, where ``S_ek(s)`` holds the monic powers 1, s, ..., s^(d_j+k-1) of column j
(n + mk rows). The eliminant matrix ``M_e`` is ``M_ek`` for the least k = nu at which the rank
defect ``n + mk - rank M_ek`` is smallest; R and P are relatively right prime iff the defect is 0
(Theorem III.4.1).
"""
import numpy as np

from . import polynomial_matrix as pm
from .errors import DesignError, NotCoprimeError

__all__ = [
    "eliminant_block",
    "eliminant_matrix",
    "independent_rows",
    "is_relatively_right_prime",
    "Eliminant",
]

#: Relative tolerance of the rank decisions on M_ek (see ``independent_rows``).
RANK_TOLERANCE = 1e-9


def _check_pair(R, P):
    R, P = pm.as_polynomial_matrix(R), pm.as_polynomial_matrix(P)
    problems = []
    if P.shape[1] != P.shape[2]:
        problems.append(f"P(s) must be square; got {P.shape[1]}x{P.shape[2]}")
    if R.shape[2] != P.shape[2]:
        problems.append(
            f"R(s) and P(s) must have the same number of columns; got {R.shape[2]} and {P.shape[2]}"
        )
    if problems:
        raise DesignError(problems)
    if not pm.is_column_proper(P):
        raise DesignError("P(s) must be column proper (|Gamma_c[P(s)]| != 0)")
    d = pm.column_degrees(P)
    if np.any(d < 1):
        raise DesignError(f"every column degree d_j of P(s) must be >= 1; got {d.tolist()}")
    r_degrees = pm.column_degrees(R)
    if np.any(r_degrees > d):
        raise DesignError(
            f"the column degrees of R(s) must not exceed those of P(s); got {r_degrees.tolist()} "
            f"against {d.tolist()}"
        )
    return R, P, d


def eliminant_block(R, P, k):
    """The constant matrix ``M_ek`` of Eq. III.4.8 and the column degrees of ``S_ek(s)``.

    Parameters
    ----------
    R : array_like, shape (deg+1, p, m)
    P : array_like, shape (deg+1, m, m), column proper, column degrees d_j >= 1
    k : int
        Number of shifted copies, k >= 1.

    Returns
    -------
    M : numpy.ndarray, shape (k(p+m), n + mk)
        Rows ordered R, sR, ..., s^(k-1)R, P, ..., s^(k-1)P; columns ordered by column j of the
        polynomial matrices and, within it, by power 0..d_j+k-1 (Eq. IV.1.12 for the arm).
    degrees : numpy.ndarray of int
        ``d_j + k - 1``, the highest power of column j of ``S_ek(s)``.

    Examples
    --------
    Section III.5 (Eq. III.5.12): r(s) = s + 2, p(s) = s^2 - 2s - 3, k = 2

    >>> M, _ = eliminant_block([2.0, 1.0], [-3.0, -2.0, 1.0], 2)
    >>> M.tolist()
    [[2.0, 1.0, 0.0, 0.0], [0.0, 2.0, 1.0, 0.0], [-3.0, -2.0, 1.0, 0.0], [0.0, -3.0, -2.0, 1.0]]
    """
    R, P, d = _check_pair(R, P)
    if int(k) != k or k < 1:
        raise ValueError(f"k must be an integer >= 1; got {k}")
    k = int(k)
    degrees = d + k - 1
    offsets = np.concatenate([[0], np.cumsum(degrees + 1)])
    blocks = [pm.shift(R, i) for i in range(k)] + [pm.shift(P, i) for i in range(k)]
    rows = sum(block.shape[1] for block in blocks)
    M = np.zeros((rows, offsets[-1]))
    row = 0
    for block in blocks:
        for j in range(block.shape[2]):
            top = min(block.shape[0], degrees[j] + 1)
            M[row : row + block.shape[1], offsets[j] : offsets[j] + top] = block[:top, :, j].T
        row += block.shape[1]
    return M, degrees


def independent_rows(matrix, tolerance=RANK_TOLERANCE):
    """Indices of the first linearly independent rows of ``matrix``, scanned top to bottom.

    A row is kept when its component orthogonal to the rows kept so far exceeds ``tolerance``
    times the largest row norm of the matrix (so the rank decision does not depend on the
    scaling of single rows).
    """
    matrix = np.asarray(matrix, dtype=float)
    scale = max(np.max(np.linalg.norm(matrix, axis=1)), np.finfo(float).tiny)
    basis = np.zeros((0, matrix.shape[1]))
    kept = []
    for i, row in enumerate(matrix):
        residual = row - (row @ basis.T) @ basis if basis.shape[0] else row.copy()
        if basis.shape[0]:
            residual = residual - (residual @ basis.T) @ basis
        norm = np.linalg.norm(residual)
        if norm > tolerance * scale:
            basis = np.vstack([basis, residual / norm])
            kept.append(i)
    return np.array(kept, dtype=int)


class Eliminant:
    """The eliminant matrix and what the design needs of it (Definition III.4.1).

    Attributes
    ----------
    matrix : numpy.ndarray, shape (nu(p+m), n + m nu)
        ``M_e``.
    nu : int
        The least k of Definition III.4.1.
    rows : numpy.ndarray of int
        The first n + m nu linearly independent rows of ``M_e``; ``M_e[rows]`` is ``M_e hat``
        (Eq. III.4.10), square and nonsingular when R and P are relatively right prime.
    defect : int
        ``n + m nu - rank M_e``; zero iff R and P are relatively right prime.
    degrees : numpy.ndarray of int
        ``d_j + nu - 1``, the column degrees of ``S_e(s)``.
    """

    __slots__ = ("matrix", "nu", "rows", "defect", "degrees")

    def __init__(self, *, matrix, nu, rows, defect, degrees):
        self.matrix, self.nu, self.rows = matrix, nu, rows
        self.defect, self.degrees = defect, degrees

    @property
    def reduced(self):
        """``M_e hat``: the selected rows of ``M_e``."""
        return self.matrix[self.rows]


def eliminant_matrix(R, P, max_k=None):
    """The eliminant matrix ``M_e`` of R(s) and P(s) and its index nu (Definition III.4.1).

    Parameters
    ----------
    R, P : array_like
        Polynomial matrices with P column proper, ``dc[R] <= dc[P]`` and column degrees >= 1.
    max_k : int, optional
        Largest k tried; default n + 1, beyond which the defect cannot fall further.

    Returns
    -------
    Eliminant

    Examples
    --------
    >>> e = eliminant_matrix([2.0, 1.0], [-3.0, -2.0, 1.0])   # Section III.5
    >>> e.nu, e.defect
    (2, 0)
    >>> (np.round(np.linalg.inv(e.reduced), 6) + 0.0).tolist()[0]   # first row, Eq. III.5.13
    [0.8, -0.2, 0.2, 0.0]
    """
    R, P, d = _check_pair(R, P)
    n, m = int(np.sum(d)), P.shape[1]
    limit = n + 1 if max_k is None else int(max_k)
    best = None
    for k in range(1, limit + 1):
        M, degrees = eliminant_block(R, P, k)
        rows = independent_rows(M)
        defect = n + m * k - rows.size
        if best is None or defect < best.defect:
            best = Eliminant(matrix=M, nu=k, rows=rows, defect=defect, degrees=degrees)
        if defect == 0:
            break
    return best


def is_relatively_right_prime(R, P):
    """Theorem III.4.1: R(s), P(s) are relatively right prime iff their eliminant has full rank.

    Examples
    --------
    Example III.2.2 / C.1.2 share the divisor diag(s, 1), so they are not right prime:

    >>> R = np.zeros((2, 2, 2)); R[1] = [[1, -1], [0, 0]]; R[0] = [[0, 0], [0, 1]]
    >>> P = np.zeros((3, 2, 2)); P[2] = [[1, 0], [0, 1]]; P[1] = [[0, 0], [-1, 0]]
    >>> P[0] = [[0, -1], [0, 0]]
    >>> is_relatively_right_prime(R, P)
    False
    """
    return eliminant_matrix(R, P).defect == 0


def require_relatively_right_prime(R, P):
    """The eliminant of R, P, raising ``NotCoprimeError`` if they are not right prime."""
    eliminant = eliminant_matrix(R, P)
    if eliminant.defect:
        raise NotCoprimeError(
            f"R(s) and P(s) are not relatively right prime: the eliminant matrix lacks "
            f"{eliminant.defect} of full column rank {eliminant.matrix.shape[1]} "
            f"(the state model is not observable)"
        )
    return eliminant
