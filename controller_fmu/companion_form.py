"""Controllability indices and the controllable companion form (Appendix C.3).

Pure functions over numpy arrays; nothing here knows about the arm.
"""
import numpy as np

from .errors import InvalidSystemError, NotControllableError

__all__ = [
    "validate_state_space",
    "controllability_indices",
    "controllable_companion_form",
    "CompanionForm",
]

#: Relative tolerance of the rank decisions (a column is independent if its component orthogonal
#: to the columns already chosen exceeds this fraction of its own norm).
RANK_TOLERANCE = 1e-9


def validate_state_space(A, B, C, D):
    """Check shapes and finiteness of (A, B, C, D); return them as float arrays.

    Parameters
    ----------
    A, B, C, D : array_like
        n x n, n x m, p x n and p x m.

    Returns
    -------
    tuple of numpy.ndarray

    Raises
    ------
    InvalidSystemError
        Listing every inconsistent shape and every matrix with a NaN or infinite entry.
    """
    matrices = {"A": A, "B": B, "C": C, "D": D}
    arrays = {}
    problems = []
    for name, value in matrices.items():
        array = np.atleast_2d(np.asarray(value, dtype=float))
        if array.ndim != 2:
            problems.append(f"{name} must be a 2-D matrix; got shape {array.shape}")
        elif not np.all(np.isfinite(array)):
            problems.append(f"{name} must be finite; it holds NaN or infinite entries")
        arrays[name] = array
    if problems:
        raise InvalidSystemError(problems)
    n = arrays["A"].shape[0]
    m = arrays["B"].shape[1]
    p = arrays["C"].shape[0]
    expected = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
    for name, shape in expected.items():
        if arrays[name].shape != shape:
            problems.append(f"{name} must be {shape[0]}x{shape[1]}; got {arrays[name].shape}")
    if problems:
        raise InvalidSystemError(problems)
    return arrays["A"], arrays["B"], arrays["C"], arrays["D"]


def _is_independent(basis, column):
    """Whether ``column`` is independent of the orthonormal ``basis`` columns; its residual."""
    norm = np.linalg.norm(column)
    if norm == 0.0:
        return False, column
    residual = column - basis @ (basis.T @ column) if basis.shape[1] else column
    # Re-orthogonalise once: classical Gram-Schmidt loses orthogonality otherwise.
    if basis.shape[1]:
        residual = residual - basis @ (basis.T @ residual)
    return bool(np.linalg.norm(residual) > RANK_TOLERANCE * norm), residual


def controllability_indices(A, B):
    """Controllability indices ``d_1..d_m`` (Eqs. C.3.1-C.3.3).

    The first n linearly independent columns of [B, AB, ..., A^(n-1) B] are chosen from left to
    right; ``d_j`` counts the chosen columns that involve ``b_j``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m), of full column rank

    Returns
    -------
    numpy.ndarray of int, shape (m,)
        The indices; they sum to n.

    Raises
    ------
    NotControllableError
        If B is not of full column rank or the pair is not completely controllable.

    Examples
    --------
    >>> A = np.array([[0.0, 1.0], [3.0, 2.0]]); B = np.array([[0.0], [1.0]])
    >>> controllability_indices(A, B).tolist()
    [2]
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    basis = np.zeros((n, 0))
    indices = np.zeros(m, dtype=int)
    # Once A^k b_j depends on earlier columns, so do all its higher powers: stop following it.
    active = np.ones(m, dtype=bool)
    power_columns = B.copy()
    for power in range(n):
        for j in range(m):
            if not active[j]:
                continue
            independent, residual = _is_independent(basis, power_columns[:, j])
            if independent:
                basis = np.column_stack([basis, residual / np.linalg.norm(residual)])
                indices[j] += 1
            else:
                active[j] = False
                if power == 0:
                    raise NotControllableError(
                        f"B must have full column rank {m}; column b{j + 1} depends on the others"
                    )
        if basis.shape[1] == n:
            return indices
        power_columns = A @ power_columns
    raise NotControllableError(
        f"(A, B) is not completely state controllable: the controllability matrix has rank "
        f"{basis.shape[1]}, needed n = {n}"
    )


class CompanionForm:
    """Result of :func:`controllable_companion_form` (Eqs. C.2.8, C.3.6-C.3.8).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        The equivalent system ``QAQ^-1, QB, CQ^-1, D``.
    transformation : numpy.ndarray
        The n x n equivalence transformation ``Q`` of Eq. C.3.6 (``x_hat = Q x``).
    indices : numpy.ndarray of int
        Controllability indices ``d_j``.
    sigma : numpy.ndarray of int
        ``sigma_k = d_1 + ... + d_k`` (Eq. C.3.4), 1-based row numbers of the nontrivial rows.
    """

    __slots__ = ("A", "B", "C", "D", "transformation", "indices", "sigma")

    def __init__(self, *, A, B, C, D, transformation, indices):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.transformation = transformation
        self.indices = indices
        self.sigma = np.cumsum(indices)

    @property
    def A_m(self):
        """The m x n matrix of the sigma_k-th rows of A (Section C.5)."""
        return self.A[self.sigma - 1]

    @property
    def B_m(self):
        """The m x m matrix of the sigma_k-th rows of B, upper triangular with unit diagonal."""
        return self.B[self.sigma - 1]


def controllable_companion_form(A, B, C, D):
    """Transform a controllable system to its controllable companion form (Appendix C.3).

    Parameters
    ----------
    A, B, C, D : array_like
        A controllable state-space system with B of full column rank.

    Returns
    -------
    CompanionForm

    Raises
    ------
    InvalidSystemError, NotControllableError

    Examples
    --------
    >>> A = np.array([[2.0, 3.0], [1.0, 0.0]]); B = np.array([[1.0], [0.0]])
    >>> C = np.array([[1.0, 2.0]]); D = np.zeros((1, 1))
    >>> form = controllable_companion_form(A, B, C, D)
    >>> np.round(form.A, 12).tolist(), np.round(form.B, 12).tolist()
    ([[0.0, 1.0], [3.0, 2.0]], [[0.0], [1.0]])
    """
    A, B, C, D = validate_state_space(A, B, C, D)
    indices = controllability_indices(A, B)
    m = B.shape[1]
    # Eq. C.3.2: L = [b1, A b1, ..., A^(d1-1) b1, b2, ...]
    columns = []
    for j in range(m):
        column = B[:, j]
        for _ in range(indices[j]):
            columns.append(column)
            column = A @ column
    L = np.column_stack(columns)
    L_inverse = np.linalg.inv(L)
    sigma = np.cumsum(indices)
    # Eq. C.3.6: rows q_k^T A^i, q_k^T the sigma_k-th row of L^-1
    rows = []
    for k in range(m):
        row = L_inverse[sigma[k] - 1]
        for _ in range(indices[k]):
            rows.append(row)
            row = row @ A
    transformation = np.vstack(rows)
    transformation_inverse = np.linalg.inv(transformation)
    return CompanionForm(
        A=transformation @ A @ transformation_inverse,  # Eq. C.2.8
        B=transformation @ B,
        C=C @ transformation_inverse,
        D=D.copy(),
        transformation=transformation,
        indices=indices,
    )
