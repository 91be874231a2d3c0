"""Wolovich's frequency-domain pole placement with state estimation (Ch. III, Figure I.2).

The compensator of Figure I.2 is

    u = G v + Q^-1(s) [K(s) u + H(s) y]

and, when ``H(s) R(s) + K(s) P(s) = Q(s) F(s)`` with ``F = P - P_F`` (Theorem III.2.1, Eq.
III.2.14), the closed loop is ``y = R(s) P_F^-1(s) G v`` (Eq. III.3.7) with characteristic
polynomial ``|Q(s)| |P_F(s)|``. This module builds Q(s) from the roots wanted for |Q(s)|, solves for
H(s), K(s) through the eliminant matrix, and chooses P_F(s) and G for :func:`place` (or, decoupled as
in Chapter IV, :func:`decoupled_denominator`).

Nothing here assumes that the indeterminate is the Laplace variable: the same algebra, applied to a
plant written in the delta operator, gives the digital design of :mod:`controller_fmu.delta_design`.
"""
import numpy as np

from . import polynomial_matrix as pm
from .eliminant_matrix import require_relatively_right_prime
from .errors import DesignError
from .poles import exact_conjugates, validate_pole_set
from .structure_theorem import structure_theorem

__all__ = [
    "Compensator",
    "observer_denominator",
    "closed_loop_denominator",
    "monic_denominator",
    "decoupled_denominator",
    "compensator_from_denominator",
    "unit_dc_gain",
    "default_input_gain",
    "place",
]


class Compensator:
    """The compensator ``u = G v + Q^-1(s)[K(s) u + H(s) y]`` of Figure I.2.

    Built by :func:`compensator_from_denominator` (and :func:`place`); constructed with every
    attribute below as a keyword.

    Attributes
    ----------
    G : numpy.ndarray, shape (m, m)
    H : numpy.ndarray, shape (nu, m, p) (or (nu + 1, m, p), see below)
        Polynomial matrix H(s), coefficient of s^k at index k (degree nu - 1 from Theorem III.2.1;
        the arm's digital design adds terms up to degree nu, below its Q's row degree nu + 1).
    K : numpy.ndarray, shape (nu, m, m) (or (nu + 1, m, m), as H)
    Q : numpy.ndarray, shape (k + 1, m, m)
        Row proper with all row degrees k and Gamma_r[Q] = I (for k >= 1): Eq. III.4.13's
        structure unless another Q was given (:func:`compensator_from_denominator`). The thesis has
        k = nu - 1 (Q^-1 H proper); k = nu makes Q^-1 [K H] strictly proper.
    R, P : numpy.ndarray
        The plant's right factorisation T(s) = R(s) P^-1(s).
    P_F : numpy.ndarray
        The closed-loop denominator, ``F(s) = P(s) - P_F(s)`` (Eq. III.3.5).
    nu : int
        The index of the eliminant matrix (Definition III.4.1).
    HK : numpy.ndarray, shape (m, nu (p + m)), or None
        The constant matrix [H, K] of Eq. III.4.11 (columns H_0, ..., H_(nu-1), K_0, ...); None for
        the arm's digital compensator, whose H and K are not one solution of Eq. III.4.11.
    beta : numpy.ndarray or None
        The constant matrix with ``Q(s) F(s) = beta S_e(s)`` (Eq. III.4.17); None as HK.
    poles, observer_poles : numpy.ndarray of complex
        The closed-loop poles (roots of |P_F(s)|) and the roots of |Q(s)|.
    """

    def __init__(self, *, G, H, K, Q, R, P, P_F, nu, poles, observer_poles, HK=None, beta=None):
        self.G, self.H, self.K, self.Q = G, H, K, Q
        self.R, self.P, self.P_F, self.nu = R, P, P_F, nu
        self.HK, self.beta = HK, beta
        self.poles, self.observer_poles = poles, observer_poles

    @property
    def inputs(self):
        """m, the number of plant inputs."""
        return self.G.shape[0]

    @property
    def outputs(self):
        """p, the number of plant outputs."""
        return self.H.shape[2]

    @property
    def q_degree(self):
        """k, the row degree of Q(s): nu - 1 in the thesis, nu for a strictly proper compensator."""
        return pm.degree(self.Q)

    @property
    def F(self):
        """``F(s) = P(s) - P_F(s)`` (Eq. III.3.5)."""
        return pm.subtract(self.P, self.P_F)

    def numerators(self):
        """``adj Q(s) K(s)`` and ``adj Q(s) H(s)``: Q^-1 K and Q^-1 H over |Q(s)| (Eq. IV.2.10).

        Returns
        -------
        numerator_K, numerator_H, denominator : numpy.ndarray
            Polynomial matrices (degree+1, m, m), (degree+1, m, p) and the coefficients of |Q(s)|.
        """
        adjugate = pm.adjugate(self.Q)
        return (
            pm.multiply(adjugate, self.K),
            pm.multiply(adjugate, self.H),
            pm.determinant(self.Q),
        )

    def state_space(self):
        """A realisation of ``w = Q^-1(s)[K(s) u + H(s) y]`` of order deg|Q(s)| = m k.

        Q(s) = I s^k + Q_(k-1) s^(k-1) + ... + Q_0 with k = :attr:`q_degree` (nu - 1 in the thesis),
        and N = [K H] has degree <= k, so the block observer form of the left fraction
        Q^-1(s) N(s) is minimal in its order:

            x' = A x + B [u; y],   w = C x + D [u; y]

        Returns
        -------
        A : numpy.ndarray, shape (m k, m k)
        B : numpy.ndarray, shape (m k, m + p)
        C : numpy.ndarray, shape (m, m k)
        D : numpy.ndarray, shape (m, m + p)
            ``D[:, :m]`` is the direct path from u (zero when Q^-1 K is strictly proper, as for
            the arm), ``D[:, m:]`` the direct feedthrough from y; all of D is zero when k >= nu
            and H, K have degree below k (the digital designs).

        Examples
        --------
        Section III.5: w = [1.8 u - (10.8 s + 34.8) y] / (s + 5)

        >>> A = np.array([[2.0, 3.0], [1.0, 0.0]]); B = np.array([[1.0], [0.0]])
        >>> C = np.array([[1.0, 2.0]]); D = np.zeros((1, 1))
        >>> c = place(A, B, C, D, [-3, -4], [-5])
        >>> [np.round(x, 6).tolist() for x in c.state_space()]
        [[[-5.0]], [[1.8, 19.2]], [[1.0]], [[0.0, -10.8]]]
        """
        m, p = self.inputs, self.outputs
        k = self.q_degree
        N = np.concatenate(
            [_pad_degree(self.K, k + 1), _pad_degree(self.H, k + 1)], axis=2
        )  # (k+1, m, m+p)
        Q = _pad_degree(self.Q, k + 1)
        # Gamma_r[Q] is I for nu >= 2; for nu = 1, Q is the constant unit lower triangle of
        # Eq. III.4.13. Normalise so the realisation below sees a monic Q.
        leading = np.linalg.inv(Q[k])
        Q = np.einsum("ij,kjl->kil", leading, Q)
        N = np.einsum("ij,kjl->kil", leading, N)
        D = N[k].copy()
        if k == 0:
            return np.zeros((0, 0)), np.zeros((0, m + p)), np.zeros((m, 0)), D
        # N(s) - Q(s) D has degree < k: the strictly proper part.
        remainder = N[:k] - np.einsum("kij,jl->kil", Q[:k], D)
        order = m * k
        A = np.zeros((order, order))
        for block in range(k):
            if block > 0:
                A[block * m : (block + 1) * m, (block - 1) * m : block * m] = np.eye(m)
            A[block * m : (block + 1) * m, (k - 1) * m :] = -Q[block]
        B = remainder.reshape(k * m, m + p)
        C = np.zeros((m, order))
        C[:, (k - 1) * m :] = np.eye(m)
        return A, B, C, D

    def output_law(self):
        """The compensator's output solved for u: ``u = U_x x_c + U_y y + U_v v`` (Fig. I.2, Eq. IV.2.5).

        ``u = G v + w`` with ``w = C_c x_c + D_u u + D_y y`` (the realisation of :meth:`state_space`),
        so ``[U_x, U_y, U_v] = (I - D_u)^-1 [C_c, D_y, G]`` (:func:`output_law`). For the arm, y and v
        enter as deviations from the design equilibrium.

        Returns
        -------
        U_x, U_y, U_v : numpy.ndarray
            Shapes (m, m k), (m, p), (m, m).
        """
        _, _, Cc, Dc = self.state_space()
        return output_law(Cc, Dc, self.G)

    def closed_loop_system(self, A, B, C, D):
        """The loop of plant (A, B, C, D) and this compensator, from v to y, as (A, B, C, D).

        A second, state-space route to the closed loop, independent of the polynomial algebra;
        its eigenvalues are the poles and the roots of |Q(s)|.
        """
        Ac, Bc, Cc, Dc = self.state_space()
        m = self.inputs
        Bu, By = Bc[:, :m], Bc[:, m:]
        U_x, U_y, U_v = output_law(Cc, Dc, self.G)
        # u = U_x xc + U_y (C x + D u) + U_v v  =>  u = M (U_x xc + U_y C x + U_v v)
        M = np.linalg.inv(np.eye(m) - U_y @ D)
        u_x, u_c, u_v = M @ U_y @ C, M @ U_x, M @ U_v
        y_x, y_c, y_v = C + D @ u_x, D @ u_c, D @ u_v
        A_loop = np.block(
            [[A + B @ u_x, B @ u_c], [Bu @ u_x + By @ y_x, Ac + Bu @ u_c + By @ y_c]]
        )
        B_loop = np.vstack([B @ u_v, Bu @ u_v + By @ y_v])
        C_loop = np.hstack([y_x, y_c])
        return A_loop, B_loop, C_loop, y_v


def output_law(C_c, D_c, G):
    """The law ``u = G v + C_c x_c + D_u u + D_y y`` of Figure I.2 solved for u.

    The one definition of the loop closure, for the continuous compensator
    (:meth:`Compensator.output_law`) and for a sampled one alike.

    Parameters
    ----------
    C_c : array_like, shape (m, N)
    D_c : array_like, shape (m, m + p)
        ``[D_u, D_y]``: the direct paths from u and from y.
    G : array_like, shape (m, m)

    Returns
    -------
    U_x, U_y, U_v : numpy.ndarray
        ``u = U_x x_c + U_y y + U_v v``, ``[U_x, U_y, U_v] = (I - D_u)^-1 [C_c, D_y, G]``.

    Raises
    ------
    DesignError
        If ``I - D_u`` is singular (an algebraic loop with no solution).

    Examples
    --------
    >>> U_x, U_y, U_v = output_law([[1.0]], [[0.5, 2.0]], [[3.0]])
    >>> U_x.tolist(), U_y.tolist(), U_v.tolist()
    ([[2.0]], [[4.0]], [[6.0]])
    """
    C_c, D_c, G = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (C_c, D_c, G))
    m = G.shape[0]
    loop = np.eye(m) - D_c[:, :m]
    if np.linalg.matrix_rank(loop) < m:
        raise DesignError("I - D_u is singular: the compensator's direct u path makes the law unsolvable")
    M = np.linalg.inv(loop)
    return M @ C_c, M @ D_c[:, m:], M @ G


def _pad_degree(matrix, length):
    matrix = pm.as_polynomial_matrix(matrix)
    if matrix.shape[0] > length:
        if np.any(np.abs(matrix[length:]) > pm.RELATIVE_ZERO * np.max(np.abs(matrix))):
            raise DesignError(f"polynomial matrix of degree {matrix.shape[0] - 1} exceeds {length - 1}")
        return matrix[:length]
    padding = np.zeros((length - matrix.shape[0],) + matrix.shape[1:])
    return np.concatenate([matrix, padding])


def observer_denominator(observer_poles, m, nu, q_degree=None):
    """Q(s) of Eqs. III.4.13-III.4.15 with |Q(s)| having the given roots.

    With k = nu - 1 (the thesis), Q(s) has s^k on the diagonal, -1 below it, and in its last column
    the polynomials ``q_im(s) = sum_j q_((i-1)k+j) s^j`` (degree k - 1), so that
    ``|Q(s)| = q_0 + q_1 s + ... + s^(mk)`` (Eqs. III.4.14, III.4.16). The same structure with a
    larger k (``q_degree``) gives a Q(s) of higher row degree.

    Parameters
    ----------
    observer_poles : sequence of complex
        The m k roots wanted for |Q(s)|: self-conjugate, in Re(s) < 0.
    m : int
        Number of plant inputs.
    nu : int
        Index of the eliminant matrix.
    q_degree : int, optional
        k, the row degree of Q(s); default nu - 1 (Eq. III.4.13). k = nu makes the compensator
        strictly proper (see :func:`compensator_from_denominator`).

    Returns
    -------
    Q : numpy.ndarray, shape (k + 1, m, m)
    q : numpy.ndarray, shape (m k,)
        q_0, q_1, ...

    Raises
    ------
    InvalidPoleSetError

    Examples
    --------
    The arm (m = 2, nu = 3) with the thesis' roots, Eq. IV.1.11:

    >>> Q, q = observer_denominator([-0.5, -1, -1.1, -1.5], 2, 3)
    >>> np.round(q, 4).tolist()
    [0.825, 3.775, 6.05, 4.1]
    >>> np.round(Q[:, 0, 1], 4).tolist(), np.round(Q[:, 1, 1], 4).tolist()
    ([0.825, 3.775, 0.0], [6.05, 4.1, 1.0])
    """
    k = nu - 1 if q_degree is None else int(q_degree)
    if k < 0:
        raise DesignError(f"q_degree must be an integer >= 0; got {q_degree!r}")
    roots = validate_pole_set(observer_poles, m * k, name="observer_poles")
    q = pm.polynomial_from_roots(roots)[:-1]
    Q = np.zeros((k + 1, m, m))
    for i in range(m):
        Q[k, i, i] = 1.0
        if i > 0:
            Q[0, i, i - 1] = -1.0
        # Eq. III.4.15: q_im(s) in the last column
        Q[:k, i, m - 1] += q[i * k : (i + 1) * k]
    return Q, q


def _checked_observer_matrix(Q, m, nu, q_degree):
    """A given Q(s) as a real array, with every row of one degree k in {nu - 1, nu}."""
    Q = pm.trim(pm.as_polynomial_matrix(Q).real)
    problems = []
    if Q.shape[1:] != (m, m):
        raise DesignError(f"Q must be {m}x{m}; got {Q.shape[1]}x{Q.shape[2]}")
    rows = pm.row_degrees(Q)
    allowed = (nu - 1, nu) if q_degree is None else (q_degree,)
    if np.any(rows != rows[0]) or rows[0] not in allowed:
        problems.append(f"every row of Q must have one degree in {list(allowed)}; got {rows.tolist()}")
    elif np.linalg.matrix_rank(Q[rows[0]]) < m:
        problems.append("Q must be row proper (Gamma_r[Q] nonsingular)")
    if problems:
        raise DesignError(problems)
    return Q


def _assign_to_columns(poles, degrees):
    """Split a self-conjugate pole set into real monic polynomials of the given degrees.

    Returns the list of root groups, one per column, or None when the complex pairs do not fit
    (a pair needs two places in one column).
    """
    poles = np.asarray(poles, dtype=complex)
    upper = [p for p in poles if p.imag > 0]
    real = [p.real for p in poles if p.imag == 0]
    remaining = list(int(d) for d in degrees)
    groups = [[] for _ in degrees]
    if sum(d // 2 for d in remaining) < len(upper):
        return None
    # Greedy: each pair goes to the column with most room; this meets the bound above.
    for pair in upper:
        j = int(np.argmax(remaining))
        groups[j] += [pair, np.conj(pair)]
        remaining[j] -= 2
    for j in range(len(groups)):
        while remaining[j]:
            groups[j].append(real.pop(0))
            remaining[j] -= 1
    return groups


def closed_loop_denominator(P, poles):
    """A choice of ``P_F(s)`` with ``|P_F(s)|`` having the given roots (Section III.4's conditions).

    ``P_F(s) = Gamma_c[P(s)] W(s)`` with Gamma_c[W] = I and W sharing P's ordered column degrees
    d_j, so that ``F = P - P_F`` has ``dc[F] < dc[P]`` (Eq. III.2.13). W(s) is diagonal (one real
    polynomial of degree d_j per column: the loop is then as decoupled as the structure allows)
    whenever the complex pairs can be split over the columns; otherwise W(s) couples the columns
    like Q(s) of Eq. III.4.13: ``|W| = s^n + sum_i c_i(s) s^(d_1 + ... + d_(i-1))``.

    Parameters
    ----------
    P : array_like, shape (deg+1, m, m)
        Column proper, column degrees d_j >= 1.
    poles : sequence of complex
        n = sum d_j self-conjugate poles in Re(s) < 0.

    Returns
    -------
    numpy.ndarray, shape (max d + 1, m, m)

    Raises
    ------
    InvalidPoleSetError
    """
    P = pm.as_polynomial_matrix(P)
    W = monic_denominator(poles, pm.column_degrees(P), name="poles")
    return pm.scale(W, pm.leading_column_matrix(P))


def monic_denominator(roots, degrees, name="poles"):
    """``W(s)`` with Gamma_c[W] = I, column degrees ``degrees`` and |W(s)| having the given roots.

    Diagonal (one real monic polynomial of degree d_j per column) whenever the complex pairs can
    be split over the columns; otherwise the columns are coupled like Q(s) of Eq. III.4.13:
    ``|W| = s^n + sum_i c_i(s) s^(d_1 + ... + d_(i-1))``. With equal degrees W is also row proper
    with Gamma_r[W] = I, so it serves as a Q(s) as well (the coupled form then is Eq. III.4.13's).

    Parameters
    ----------
    roots : sequence of complex
        sum(degrees) self-conjugate roots in Re < 0.
    degrees : sequence of int
        d_j >= 0.
    name : str
        The parameter's name in messages.

    Returns
    -------
    numpy.ndarray, shape (max d + 1, m, m)

    Raises
    ------
    InvalidPoleSetError

    Examples
    --------
    >>> W = monic_denominator([-0.5, -1.0, -1.1, -1.5], [2, 2])
    >>> W[:, 0, 0].tolist(), W[:, 1, 1].round(4).tolist(), W[:, 0, 1].tolist()
    ([0.5, 1.5, 1.0], [1.65, 2.6, 1.0], [0.0, 0.0, 0.0])
    """
    degrees = np.asarray(degrees, dtype=int)
    n = int(np.sum(degrees))
    poles = exact_conjugates(validate_pole_set(roots, n, name=name))
    m = degrees.size
    top = int(np.max(degrees))
    W = np.zeros((top + 1, m, m))
    groups = _assign_to_columns(poles, degrees)
    if groups is not None:
        for j, group in enumerate(groups):
            W[: degrees[j] + 1, j, j] = pm.polynomial_from_roots(group)
    else:
        # Put the column of highest degree last so that deg c_i = d_i - 1 < d_last for i < m.
        order = np.argsort(degrees, kind="stable")
        ordered = degrees[order]
        phi = pm.polynomial_from_roots(poles)
        offsets = np.concatenate([[0], np.cumsum(ordered)])
        coupled = np.zeros((top + 1, m, m))
        for a in range(m):
            coupled[ordered[a], a, a] = 1.0
            if a > 0:
                coupled[0, a, a - 1] = -1.0
            coupled[: ordered[a], a, m - 1] += phi[offsets[a] : offsets[a + 1]]
        W[:, order[:, None], order[None, :]] = coupled
    return W


def unit_dc_gain(R, P_F):
    """G for unit DC gain of the closed loop ``R(0) P_F(0)^-1 G = I`` (p = m).

    Raises
    ------
    DesignError
        If p != m or R(0) is singular (a transmission zero at s = 0).
    """
    R0 = pm.evaluate(R, 0.0).real
    P_F0 = pm.evaluate(P_F, 0.0).real
    if R0.shape[0] != R0.shape[1]:
        raise DesignError(f"unit DC gain needs as many outputs as inputs; got p={R0.shape[0]}, m={R0.shape[1]}")
    if np.linalg.matrix_rank(R0) < R0.shape[0]:
        raise DesignError("unit DC gain is impossible: R(0) is singular (a zero at s = 0)")
    return P_F0 @ np.linalg.inv(R0)


def decoupled_denominator(R, P, w_polynomials):
    """The decoupled P_F(s) and G of Chapter IV for a square plant whose columns share one degree.

    ``P_F(s) = Gamma_c[P] R(0)^-1 W(s) R(0)`` and ``G = Gamma_c[P] R(0)^-1 W(0)`` with
    ``W(s) = diag(w_1(s), ..., w_m(s))``. The closed loop ``R P_F^-1 G`` (Eq. III.3.7) is then
    ``R(s) R(0)^-1 W(s)^-1 W(0)``: unit DC gain, and, when R(s) is constant (the arm, Eq. IV.1.1),
    ``diag(c_i / w_i(s))`` with ``c_i = w_i(0)`` (Eq. IV.1.4). For the arm this is the thesis'
    choice ``G^-1 P_F(s) = -kv diag(w1/c1, w2/c2) [[a, b], [b, c]]`` (Eq. IV.1.2, App. D) with
    G of Eq. IV.1.10.

    Parameters
    ----------
    R : array_like, shape (deg+1, m, m)
        R(0) must be nonsingular (no transmission zero at 0).
    P : array_like, shape (d+1, m, m)
        Column proper, every column of degree d.
    w_polynomials : sequence of m array_like
        Real monic polynomials of degree d, lowest power first (``polynomial_from_roots``).

    Returns
    -------
    P_F : numpy.ndarray, shape (d+1, m, m)
        With ``Gamma_c[P_F] = Gamma_c[P]``, so that dc[P - P_F] < dc[P] (Eq. III.2.13).
    G : numpy.ndarray, shape (m, m)

    Raises
    ------
    DesignError
        Listing every problem: R not square or R(0) singular, unequal column degrees of P, a w of
        the wrong count, degree or leading coefficient.

    Examples
    --------
    The arm at theta20 = 0, Table V.1 (G printed as .5335, .1486, .1718, .0689):

    >>> from controller_fmu.manipulator import manipulator_factorisation
    >>> from plant_fmu.linearization import linear_coefficients
    >>> R, P = manipulator_factorisation(*linear_coefficients(0.0), 34.2)
    >>> w1 = pm.polynomial_from_roots([-3.2 - 0.2j, -3.2 + 0.2j, -900])
    >>> w2 = pm.polynomial_from_roots([-3 - 1j, -3 + 1j, -800])
    >>> P_F, G = decoupled_denominator(R, P, [w1, w2])
    >>> np.round(G, 3).tolist()
    [[0.533, 0.149], [0.172, 0.069]]
    """
    R, P = pm.as_polynomial_matrix(R).real, pm.as_polynomial_matrix(P).real
    m = P.shape[1]
    degrees = pm.column_degrees(P)
    problems = []
    if R.shape[1:] != (m, m):
        problems.append(f"R(s) must be {m}x{m} (as many outputs as inputs); got {R.shape[1]}x{R.shape[2]}")
    elif np.linalg.matrix_rank(pm.evaluate(R, 0.0)) < m:
        problems.append("R(0) must be nonsingular (the plant has a transmission zero at 0)")
    if np.any(degrees != degrees[0]):
        problems.append(f"every column of P(s) must have the same degree; got {degrees.tolist()}")
    d = int(degrees[0])
    w_list = [np.trim_zeros(np.asarray(w, dtype=float), "b") for w in w_polynomials]
    if len(w_list) != m:
        problems.append(f"w_polynomials: expected {m} polynomials, got {len(w_list)}")
    for i, w in enumerate(w_list):
        if w.size != d + 1 or abs(w[-1] - 1.0) > 1e-12:
            problems.append(
                f"w_polynomials[{i}] must be monic of degree {d} (lowest power first); got {w.tolist()}"
            )
    if problems:
        raise DesignError(problems)
    W = np.zeros((d + 1, m, m))
    for i, w in enumerate(w_list):
        W[:, i, i] = w
    R0 = pm.evaluate(R, 0.0)
    left = pm.leading_column_matrix(P) @ np.linalg.inv(R0)  # Gamma_c[P] R(0)^-1
    P_F = np.einsum("ij,kjl,lm->kim", left, W, R0)  # Eq. IV.1.2 (E.4), W(s) = diag(w_i)
    # The leading coefficient is Gamma_c[P] R(0)^-1 I R(0) = Gamma_c[P]; set it exactly, so that
    # F = P - P_F has no rounding left at s^d (it would enter Q F and give K(s) a spurious
    # direct u path, K_(nu-1) ~ 1e-16 instead of 0).
    P_F[d] = pm.leading_column_matrix(P)
    G = left @ W[0]  # Eq. IV.1.10: T_c(0) = R(0) P_F(0)^-1 G = I
    return P_F, G


def compensator_from_denominator(R, P, P_F, G, observer_poles, poles=None, q_degree=None, Q=None):
    """Solve ``H(s) R(s) + K(s) P(s) = Q(s) F(s)`` for a given closed-loop denominator P_F(s).

    Follows the proof of Theorem III.2.1: ``F = P - P_F`` (Eq. III.3.5), Q(s) from the roots of
    |Q(s)| (Eq. III.4.13), ``Q F = beta S_e`` (Eq. III.4.17), ``[H^, K^] = beta M_e^-1`` on the first
    independent rows of the eliminant matrix (Eq. III.4.11), zero columns re-inserted, then
    unpacked into H(s) and K(s) (Eq. III.4.12).

    H(s) and K(s) always have degree nu - 1. With the thesis' Q(s) (row degree nu - 1) the
    compensator Q^-1 [K H] is proper, with a direct feedthrough from y. With ``q_degree = nu``
    it is strictly proper: ``Q F`` then has column degrees ``nu + d_j - 1``, exactly those of the
    eliminant's ``S_e(s)``, so the same eliminant matrix solves for [H, K]; |Q(s)| has m nu roots.

    Any other row-proper Q(s) with all row degrees k in {nu - 1, nu} may be given instead of the
    structure of Eq. III.4.13 (``Q``; the digital design's is a delay factor times a
    :func:`monic_denominator`).

    Parameters
    ----------
    R : array_like, shape (deg+1, p, m)
    P : array_like, shape (deg+1, m, m)
        Relatively right prime, P column proper with column degrees d_j >= 1, dc[R] <= dc[P].
    P_F : array_like, shape (deg+1, m, m)
        With dc[P - P_F] < dc[P].
    G : array_like, shape (m, m)
        Nonsingular input gain.
    observer_poles : sequence of complex or None
        The m k roots of |Q(s)| (k = ``q_degree``). When ``Q`` is given they are only kept for
        reference (None: computed from |Q(s)|).
    poles : sequence of complex, optional
        The roots of |P_F(s)|, kept for reference (computed if not given).
    q_degree : int, optional
        k, the row degree of Q(s): nu - 1 (the default, Eq. III.4.13) or nu (strictly proper).
    Q : array_like, shape (k + 1, m, m), optional
        Q(s) itself: every row of degree k in {nu - 1, nu}, Gamma_r[Q] nonsingular. Default: Eq.
        III.4.13's structure with the roots ``observer_poles``.

    Returns
    -------
    Compensator

    Raises
    ------
    DesignError, NotCoprimeError, InvalidPoleSetError
    """
    R, P, P_F = (pm.as_polynomial_matrix(x).real for x in (R, P, P_F))
    G = np.asarray(G, dtype=float)
    m, p = P.shape[1], R.shape[1]
    eliminant = require_relatively_right_prime(R, P)
    nu = eliminant.nu
    d = pm.column_degrees(P)
    F = pm.subtract(P, P_F)
    f_degrees = pm.column_degrees(F)
    if np.any(f_degrees >= d):
        raise DesignError(
            f"P_F(s) must share P(s)'s leading column coefficients: dc[F] = {f_degrees.tolist()} "
            f"must be below dc[P] = {d.tolist()} (Eq. III.2.13)"
        )
    if G.shape != (m, m) or np.linalg.matrix_rank(G) < m:
        raise DesignError(f"G must be a nonsingular {m}x{m} matrix; got shape {G.shape}")
    if q_degree is not None and q_degree not in (nu - 1, nu):
        raise DesignError(
            f"q_degree must be nu - 1 = {nu - 1} (proper) or nu = {nu} (strictly proper); got {q_degree!r}"
        )
    if Q is None:
        Q, _ = observer_denominator(observer_poles, m, nu, q_degree=q_degree)
    else:
        Q = _checked_observer_matrix(Q, m, nu, q_degree)
        if observer_poles is None:
            observer_poles = np.roots(pm.determinant(Q)[::-1])
    QF = pm.multiply(Q, F)
    # Eq. III.4.17: beta collects the coefficients of Q F column by column, powers 0..d_j+nu-1
    # (for either row degree of Q: dc_j[Q F] <= q_degree + d_j - 1 <= d_j + nu - 1).
    offsets = np.concatenate([[0], np.cumsum(eliminant.degrees + 1)])
    beta = np.zeros((m, offsets[-1]))
    for j in range(m):
        top = min(QF.shape[0], eliminant.degrees[j] + 1)
        beta[:, offsets[j] : offsets[j] + top] = QF[:top, :, j].T
    # Eq. III.4.11: [H^, K^] M_e^ = beta, then zero columns for the rows left out.
    reduced = eliminant.reduced
    HK = np.zeros((m, eliminant.matrix.shape[0]))
    HK[:, eliminant.rows] = np.linalg.solve(reduced.T, beta.T).T
    # Eq. III.4.12: the columns of [H, K] are H_0 .. H_(nu-1), K_0 .. K_(nu-1).
    H = HK[:, : nu * p].reshape(m, nu, p).transpose(1, 0, 2).copy()
    K = HK[:, nu * p :].reshape(m, nu, m).transpose(1, 0, 2).copy()
    if poles is None:
        poles = np.roots(pm.determinant(P_F)[::-1])
    observer = np.asarray(observer_poles, dtype=complex)
    return Compensator(G=G, H=H, K=K, Q=Q, R=R, P=P, P_F=P_F, nu=nu, HK=HK, beta=beta,
                       poles=np.asarray(poles, dtype=complex), observer_poles=observer)


def place(A, B, C, D, poles, observer_poles, G=None):
    """Pole placement by frequency-domain state estimation and feedback (Ch. III).

    Parameters
    ----------
    A, B, C, D : array_like
        A controllable and observable plant, B of full column rank (n states, m inputs, p outputs).
    poles : sequence of complex
        The n closed-loop poles, a self-conjugate set in Re(s) < 0. They are split into one real
        polynomial per column of P(s) when the complex pairs allow it, and coupled otherwise (see
        :func:`closed_loop_denominator`).
    observer_poles : sequence of complex
        The m(nu - 1) roots of |Q(s)|, nu the index of the eliminant matrix (the observability
        index of the plant).
    G : array_like, optional
        The m x m input gain. Default: unit DC gain of the closed loop, ``G = P_F(0) R(0)^-1``,
        when p = m and R(0) is nonsingular; otherwise ``G = Gamma_c[P(s)]``, which makes
        ``G^-1 P_F(s)`` monic column by column (the closed loop then has the DC gain
        ``R(0) W(0)^-1``, reported by ``Compensator.closed_loop_system``).

    Returns
    -------
    Compensator

    Raises
    ------
    InvalidSystemError, NotControllableError, NotCoprimeError, InvalidPoleSetError, DesignError
        Each a ValueError.

    Examples
    --------
    Section III.5: T(s) = (s + 2)/(s^2 - 2s - 3), poles -3, -4, |Q(s)| = s + 5:

    >>> A = np.array([[2.0, 3.0], [1.0, 0.0]]); B = np.array([[1.0], [0.0]])
    >>> C = np.array([[1.0, 2.0]]); D = np.zeros((1, 1))
    >>> c = place(A, B, C, D, [-3, -4], [-5])
    >>> np.round(c.H[:, 0, 0], 6).tolist(), np.round(c.K[:, 0, 0], 6).tolist()  # Eq. III.5.21
    ([-34.8, -10.8], [1.8, 0.0])
    >>> np.round(c.Q[:, 0, 0], 6).tolist()                                       # Eq. III.5.15
    [5.0, 1.0]
    """
    R, P, _ = structure_theorem(A, B, C, D)
    P_F = closed_loop_denominator(P, poles)
    if G is None:
        G = default_input_gain(R, P, P_F)
    return compensator_from_denominator(R, P, P_F, G, observer_poles, poles=poles)


def default_input_gain(R, P, P_F):
    """:func:`place`'s default G: unit DC gain when p = m and R(0) is nonsingular, else Gamma_c[P].

    "DC" is the indeterminate at 0: s = 0 for a continuous plant, delta = 0 (z = 1) for a plant in
    the delta operator.
    """
    p, m = R.shape[1], R.shape[2]
    R0 = pm.evaluate(R, 0.0)
    if p == m and np.linalg.matrix_rank(R0) == m:
        return unit_dc_gain(R, P_F)
    return pm.leading_column_matrix(P)
