"""The structure theorem: T(s) = R(s) P^-1(s) from a controllable state model (Appendix C.5)."""
import numpy as np

from .companion_form import controllable_companion_form

__all__ = ["structure_matrix", "structure_theorem"]


def structure_matrix(indices):
    """``S(s)`` of Eq. C.5.2: column j holds 1, s, ..., s^(d_j - 1) in the rows of block j.

    Parameters
    ----------
    indices : sequence of int
        The controllability indices ``d_j``.

    Returns
    -------
    numpy.ndarray, shape (max(d), n, m)

    Examples
    --------
    >>> structure_matrix([2, 1])[:, :, 0].tolist()   # column 1 = [1, s, 0]
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    indices = [int(d) for d in indices]
    n, m = sum(indices), len(indices)
    matrix = np.zeros((max(indices), n, m))
    row = 0
    for j, d in enumerate(indices):
        for power in range(d):
            matrix[power, row, j] = 1.0
            row += 1
    return matrix


def structure_theorem(A, B, C, D):
    """Right factorisation ``T(s) = C(sI - A)^-1 B + D = R(s) P^-1(s)`` (Theorem C.5.1).

    Parameters
    ----------
    A, B, C, D : array_like
        A controllable system with B of full column rank.

    Returns
    -------
    R : numpy.ndarray, shape (max(d)+1, p, m)
        ``R(s) = C_hat S(s) + D B_m^-1 delta(s)`` (Eq. C.5.5).
    P : numpy.ndarray, shape (max(d)+1, m, m)
        ``P(s) = B_m^-1 delta(s)`` (Eq. C.5.6); column proper with ``Gamma_c[P] = B_m^-1`` and
        column degrees ``d_j``.
    indices : numpy.ndarray of int
        The controllability indices ``d_j``.

    Raises
    ------
    InvalidSystemError, NotControllableError

    Examples
    --------
    Section III.5, T(s) = (s + 2)/(s^2 - 2s - 3), from a realisation:

    >>> A = np.array([[2.0, 3.0], [1.0, 0.0]]); B = np.array([[1.0], [0.0]])
    >>> C = np.array([[1.0, 2.0]]); D = np.zeros((1, 1))
    >>> R, P, d = structure_theorem(A, B, C, D)
    >>> np.round(R[:, 0, 0], 12).tolist(), np.round(P[:, 0, 0], 12).tolist()
    ([2.0, 1.0, 0.0], [-3.0, -2.0, 1.0])
    """
    form = controllable_companion_form(A, B, C, D)
    indices = form.indices
    m = len(indices)
    S = structure_matrix(indices)
    top = int(max(indices))
    # Eq. C.5.4: delta(s) = diag(s^d_j) - A_m S(s)
    delta = np.zeros((top + 1, m, m))
    for j, d in enumerate(indices):
        delta[d, j, j] = 1.0
    delta[:top] -= np.einsum("ij,kjl->kil", form.A_m, S)
    B_m_inverse = np.linalg.inv(form.B_m)
    P = np.einsum("ij,kjl->kil", B_m_inverse, delta)  # Eq. C.5.6
    R = np.zeros((top + 1, C.shape[0] if np.ndim(C) == 2 else 1, m))
    R[:top] = np.einsum("ij,kjl->kil", form.C, S)  # Eq. C.5.5
    R += np.einsum("ij,kjl->kil", form.D @ B_m_inverse, delta)
    return R, P, indices
