"""Polynomial matrices as coefficient arrays (Definitions III.2.1-III.2.2, C.1.1-C.1.3).

A polynomial matrix ``M(s) = M_0 + M_1 s + ... + M_d s^d`` with ``r`` rows and ``c`` columns is a
numpy array of shape ``(d + 1, r, c)``; the coefficient of ``s^k`` is ``M[k]`` (see CONVENTIONS.md).
Every function here is pure and returns new arrays.

Degrees of identically zero entries, columns or rows are ``-1`` (a convenient stand-in for
minus infinity that keeps the arrays integer).
"""
import numpy as np

__all__ = [
    "as_polynomial_matrix",
    "trim",
    "degree",
    "entry_degrees",
    "column_degrees",
    "row_degrees",
    "leading_column_matrix",
    "leading_row_matrix",
    "is_column_proper",
    "is_row_proper",
    "add",
    "subtract",
    "multiply",
    "scale",
    "shift",
    "evaluate",
    "determinant",
    "determinant_degree",
    "adjugate",
    "identity",
    "polynomial_from_roots",
]

#: Coefficients below this fraction of a matrix's largest coefficient count as zero in degree
#: computations. The design produces exact zeros structurally, but arithmetic leaves rounding.
RELATIVE_ZERO = 1e-12


def as_polynomial_matrix(coefficients):
    """Return ``coefficients`` as a float (or complex) array of shape (degree+1, rows, cols).

    A 2-D array is a constant matrix; a 1-D array is a scalar polynomial (lowest power first).

    Examples
    --------
    >>> as_polynomial_matrix([[1.0, 2.0]]).shape
    (1, 1, 2)
    >>> as_polynomial_matrix([3.0, 0.0, 1.0]).shape  # 3 + s^2
    (3, 1, 1)
    """
    array = np.asarray(coefficients)
    if not np.issubdtype(array.dtype, np.complexfloating):
        array = array.astype(float)
    if array.ndim == 1:
        array = array.reshape(-1, 1, 1)
    elif array.ndim == 2:
        array = array[np.newaxis]
    elif array.ndim != 3:
        raise ValueError(
            f"a polynomial matrix must have 1, 2 or 3 dimensions (degree+1, rows, cols); "
            f"got an array of shape {array.shape}"
        )
    if array.shape[0] == 0:
        raise ValueError("a polynomial matrix needs at least one coefficient matrix; got none")
    return array


def _zero_threshold(matrix):
    scale_ = np.max(np.abs(matrix)) if matrix.size else 0.0
    return RELATIVE_ZERO * scale_


def trim(matrix, tolerance=None):
    """Drop trailing (highest-power) coefficient matrices that are zero.

    Parameters
    ----------
    matrix : array_like, shape (d+1, r, c)
    tolerance : float, optional
        Absolute size below which a coefficient counts as zero; default ``RELATIVE_ZERO`` times the
        largest coefficient.

    Returns
    -------
    numpy.ndarray
        The same polynomial matrix with at least one coefficient matrix kept.
    """
    matrix = as_polynomial_matrix(matrix)
    threshold = _zero_threshold(matrix) if tolerance is None else tolerance
    last = matrix.shape[0]
    while last > 1 and np.all(np.abs(matrix[last - 1]) <= threshold):
        last -= 1
    return matrix[:last].copy()


def entry_degrees(matrix, tolerance=None):
    """Degree of every entry, ``-1`` for an identically zero entry (array of shape (r, c))."""
    matrix = as_polynomial_matrix(matrix)
    threshold = _zero_threshold(matrix) if tolerance is None else tolerance
    nonzero = np.abs(matrix) > threshold
    powers = np.arange(matrix.shape[0]).reshape(-1, 1, 1)
    return np.max(np.where(nonzero, powers, -1), axis=0)


def degree(matrix, tolerance=None):
    """Degree of the polynomial element of highest degree (Definition III.2.1)."""
    return int(np.max(entry_degrees(matrix, tolerance)))


def column_degrees(matrix, tolerance=None):
    """Column degrees ``d_j = dc_j[M(s)]`` (Definition III.2.1), ``-1`` for a zero column.

    Examples
    --------
    Example III.2.1, M(s) = [[s^2-3, 1, 2s], [4s+2, 2, 0], [-s^2, s+3, -3s+2]]:

    >>> M = np.zeros((3, 3, 3))
    >>> M[0] = [[-3, 1, 0], [2, 2, 0], [0, 3, 2]]
    >>> M[1] = [[0, 0, 2], [4, 0, 0], [0, 1, -3]]
    >>> M[2] = [[1, 0, 0], [0, 0, 0], [-1, 0, 0]]
    >>> column_degrees(M).tolist()
    [2, 1, 1]
    """
    return np.max(entry_degrees(matrix, tolerance), axis=0)


def row_degrees(matrix, tolerance=None):
    """Row degrees ``dr_i[M(s)]`` (Definition C.1.2), ``-1`` for a zero row."""
    return np.max(entry_degrees(matrix, tolerance), axis=1)


def leading_column_matrix(matrix, tolerance=None):
    """``Gamma_c[M(s)]``: the coefficients of the highest power of each column (Def. III.2.1).

    Examples
    --------
    Example III.2.1 again (Eq. III.2.2):

    >>> M = np.zeros((3, 3, 3))
    >>> M[0] = [[-3, 1, 0], [2, 2, 0], [0, 3, 2]]
    >>> M[1] = [[0, 0, 2], [4, 0, 0], [0, 1, -3]]
    >>> M[2] = [[1, 0, 0], [0, 0, 0], [-1, 0, 0]]
    >>> leading_column_matrix(M).tolist()
    [[1.0, 0.0, 2.0], [0.0, 0.0, 0.0], [-1.0, 1.0, -3.0]]
    """
    matrix = as_polynomial_matrix(matrix)
    degrees = column_degrees(matrix, tolerance)
    gamma = np.zeros(matrix.shape[1:], dtype=matrix.dtype)
    for j, d in enumerate(degrees):
        if d >= 0:
            gamma[:, j] = matrix[d, :, j]
    return gamma


def leading_row_matrix(matrix, tolerance=None):
    """``Gamma_r[M(s)]``: the coefficients of the highest power of each row (Def. C.1.2)."""
    matrix = as_polynomial_matrix(matrix)
    degrees = row_degrees(matrix, tolerance)
    gamma = np.zeros(matrix.shape[1:], dtype=matrix.dtype)
    for i, d in enumerate(degrees):
        if d >= 0:
            gamma[i, :] = matrix[d, i, :]
    return gamma


def is_column_proper(matrix, tolerance=None):
    """True if ``Gamma_c[M(s)]`` has full rank min(rows, cols) (Definition III.2.2)."""
    gamma = leading_column_matrix(matrix, tolerance)
    return bool(np.linalg.matrix_rank(gamma) == min(gamma.shape))


def is_row_proper(matrix, tolerance=None):
    """True if ``Gamma_r[M(s)]`` has full rank min(rows, cols) (Definition C.1.3)."""
    gamma = leading_row_matrix(matrix, tolerance)
    return bool(np.linalg.matrix_rank(gamma) == min(gamma.shape))


def _pad(matrix, length):
    if matrix.shape[0] >= length:
        return matrix
    padding = np.zeros((length - matrix.shape[0],) + matrix.shape[1:], dtype=matrix.dtype)
    return np.concatenate([matrix, padding])


def add(first, second):
    """``first(s) + second(s)`` for polynomial matrices of equal size."""
    first, second = as_polynomial_matrix(first), as_polynomial_matrix(second)
    length = max(first.shape[0], second.shape[0])
    return _pad(first, length) + _pad(second, length)


def subtract(first, second):
    """``first(s) - second(s)`` for polynomial matrices of equal size."""
    return add(first, -as_polynomial_matrix(second))


def multiply(first, second):
    """Matrix product ``first(s) second(s)`` (a convolution over powers of s).

    Examples
    --------
    >>> A = as_polynomial_matrix([[[1.0]], [[1.0]]])   # 1 + s
    >>> multiply(A, A)[:, 0, 0].tolist()                # 1 + 2 s + s^2
    [1.0, 2.0, 1.0]
    """
    first, second = as_polynomial_matrix(first), as_polynomial_matrix(second)
    if first.shape[2] != second.shape[1]:
        raise ValueError(
            f"cannot multiply a {first.shape[1]}x{first.shape[2]} by a "
            f"{second.shape[1]}x{second.shape[2]} polynomial matrix"
        )
    dtype = np.result_type(first, second)
    product = np.zeros(
        (first.shape[0] + second.shape[0] - 1, first.shape[1], second.shape[2]), dtype=dtype
    )
    for i in range(first.shape[0]):
        for k in range(second.shape[0]):
            product[i + k] += first[i] @ second[k]
    return product


def scale(matrix, constant):
    """Left product ``constant @ M(s)`` with a constant matrix (or scalar)."""
    matrix = as_polynomial_matrix(matrix)
    constant = np.asarray(constant)
    if constant.ndim == 0:
        return matrix * constant
    return np.einsum("ij,kjl->kil", constant, matrix)


def shift(matrix, power):
    """``s^power M(s)`` for a non-negative integer power."""
    matrix = as_polynomial_matrix(matrix)
    if power < 0:
        raise ValueError(f"power must be a non-negative integer; got {power}")
    zeros = np.zeros((power,) + matrix.shape[1:], dtype=matrix.dtype)
    return np.concatenate([zeros, matrix])


def evaluate(matrix, s):
    """Value of ``M(s)`` at a (complex) number ``s`` (Horner's rule)."""
    matrix = as_polynomial_matrix(matrix)
    value = np.zeros(matrix.shape[1:], dtype=np.result_type(matrix, np.asarray(s)))
    for coefficient in matrix[::-1]:
        value = value * s + coefficient
    return value


def identity(size):
    """The constant identity polynomial matrix of shape (1, size, size)."""
    return np.eye(size)[np.newaxis]


def _scalar_multiply(first, second):
    return np.convolve(first, second)


def _scalar_add(first, second):
    length = max(len(first), len(second))
    result = np.zeros(length, dtype=np.result_type(first, second))
    result[: len(first)] += first
    result[: len(second)] += second
    return result


def _determinant_entries(entries):
    """Laplace expansion along the first row; entries is a list of lists of 1-D arrays."""
    size = len(entries)
    if size == 1:
        return entries[0][0]
    total = np.zeros(1)
    for j in range(size):
        minor = [row[:j] + row[j + 1 :] for row in entries[1:]]
        term = _scalar_multiply(entries[0][j], _determinant_entries(minor))
        total = _scalar_add(total, term if j % 2 == 0 else -term)
    return total


def _entries(matrix):
    return [[matrix[:, i, j] for j in range(matrix.shape[2])] for i in range(matrix.shape[1])]


def determinant(matrix):
    """Coefficients (lowest power first) of ``|M(s)|`` for a square polynomial matrix.

    Uses Laplace expansion, which is exact in the coefficients and cheap for the small sizes of
    this project (m <= 4).

    Examples
    --------
    >>> Q = np.zeros((3, 2, 2))
    >>> Q[2] = np.eye(2); Q[0] = [[0, 0.825], [-1, 6.05]]; Q[1] = [[0, 3.775], [0, 4.1]]
    >>> np.round(determinant(Q), 3).tolist()     # Eq. IV.1.11: s^4 + 4.1 s^3 + ...
    [0.825, 3.775, 6.05, 4.1, 1.0]
    """
    matrix = as_polynomial_matrix(matrix)
    if matrix.shape[1] != matrix.shape[2]:
        raise ValueError(f"the determinant needs a square matrix; got {matrix.shape[1:]}")
    if matrix.shape[1] == 0:
        return np.ones(1)
    return _determinant_entries(_entries(matrix))


def determinant_degree(matrix):
    """Degree of ``|M(s)|`` (``-1`` if it is identically zero)."""
    coefficients = determinant(matrix)
    threshold = RELATIVE_ZERO * max(np.max(np.abs(coefficients)), 1e-300)
    nonzero = np.nonzero(np.abs(coefficients) > threshold)[0]
    return int(nonzero[-1]) if nonzero.size else -1


def adjugate(matrix):
    """The adjugate ``adj M(s)`` so that ``M(s) adj M(s) = |M(s)| I``.

    Examples
    --------
    >>> Q = np.zeros((3, 2, 2))
    >>> Q[2] = np.eye(2); Q[0] = [[0, 0.825], [-1, 6.05]]; Q[1] = [[0, 3.775], [0, 4.1]]
    >>> (adjugate(Q)[:, 1, 0] + 0.0).tolist()   # Eq. IV.2.4: numerator of q21 is 1
    [1.0, 0.0, 0.0]
    """
    matrix = as_polynomial_matrix(matrix)
    size = matrix.shape[1]
    if size != matrix.shape[2]:
        raise ValueError(f"the adjugate needs a square matrix; got {matrix.shape[1:]}")
    entries = _entries(matrix)
    if size == 1:
        return np.ones((1, 1, 1), dtype=matrix.dtype)
    cofactors = [[None] * size for _ in range(size)]
    for i in range(size):
        for j in range(size):
            minor = [row[:j] + row[j + 1 :] for k, row in enumerate(entries) if k != i]
            value = _determinant_entries(minor)
            cofactors[j][i] = value if (i + j) % 2 == 0 else -value  # transposed: adjugate
    length = max(len(c) for row in cofactors for c in row)
    result = np.zeros((length, size, size), dtype=matrix.dtype)
    for i in range(size):
        for j in range(size):
            result[: len(cofactors[i][j]), i, j] = cofactors[i][j]
    return result


def polynomial_from_roots(roots):
    """Real coefficients, lowest power first, of the monic polynomial with the given roots.

    The roots must be self-conjugate; the tiny imaginary parts that rounding leaves are dropped.

    Examples
    --------
    >>> polynomial_from_roots([-0.5, -1, -1.1, -1.5]).round(4).tolist()   # Sec. V: q0..q3, 1
    [0.825, 3.775, 6.05, 4.1, 1.0]
    """
    coefficients = np.poly(np.asarray(roots, dtype=complex))[::-1] if len(roots) else np.ones(1)
    return np.real(coefficients).astype(float)
