"""Error bounds for the numerical tests, derived from the conditioning of each problem.

A bound here is what floating point guarantees on any CPU and BLAS kernel, not what one run printed:
OpenBLAS picks its kernels by CPU (and by the alignment of the arrays), they sum in different orders,
and a bound that sits just above one machine's roundoff fails on the next. numpy and scipy call
backward-stable algorithms; each bound below takes the perturbation such an algorithm is allowed
and propagates it, to first order, through the condition number of the problem:

- rounding n terms: relative error at most ``gamma(n) = n eps / (1 - n eps)`` (Higham, *Accuracy and
  Stability of Numerical Algorithms*, 2nd ed., Sec. 3.1);
- LU with partial pivoting solves ``(A + E) x = b`` exactly with ``|E| <= gamma(3n) |L| |U|``
  (Higham, Thm. 9.4);
- the QR algorithm (LAPACK geev, gees) returns the exact eigenvalues of ``A + E`` with
  ``||E||_2 <= p(n) eps ||A||_2``, p(n) a modest function of n, taken as n here (Golub & Van Loan,
  *Matrix Computations*, 4th ed., Sec. 7.5.6); the singular values of ``A`` to ``p(n) eps ||A||_2``;
- a simple eigenvalue moves by at most ``kappa ||E||`` with ``kappa = 1 / |y^H x|`` for unit left
  and right eigenvectors; a cluster of k eigenvalues moves as a block: its mean by at most
  ``||P|| ||E||`` (P its spectral projector), and a k-fold defective eigenvalue splits by up to
  ``O(||E||^(1/k))`` (Golub & Van Loan, Secs. 7.2.2-7.2.4; Kato, *Perturbation Theory for Linear
  Operators*, II.5).

Eigenvalue bounds are taken on the balanced matrix ``D^-1 A D`` (D a diagonal of powers of 2:
exact, the eigenvalues unchanged), the matrix geev itself works on.

The pole-placement loops add one design bound (:func:`identity_residual_effect`): the compensator
solves Theorem III.2.1's ``H R + K P = Q F`` by LU and SVD, so its residual is of the size of a
backward error of those solves, and it moves the loop's characteristic polynomial by a computable
amount.
"""
import math

import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from controller_fmu import polynomial_matrix as pm

EPS = np.finfo(float).eps


def gamma(n):
    """Higham's gamma_n = n eps / (1 - n eps): the relative error bound of n rounded operations."""
    return n * EPS / (1.0 - n * EPS)


def balance(matrix):
    """``D^-1 A D`` with D a diagonal of powers of 2 (LAPACK gebal, no permutation): exact."""
    balanced, _ = scipy.linalg.matrix_balance(np.asarray(matrix), permute=False, separate=True)
    return balanced


def balancing_scale(matrix):
    """The diagonal D of :func:`balance` (``A_b = D^-1 A D``)."""
    _, (scale, _) = scipy.linalg.matrix_balance(np.asarray(matrix), permute=False, separate=True)
    return scale


def eigensolver_perturbation(matrix):
    """||E||_2 that explains the computed eigenvalues of ``matrix``: gamma(n) ||A_b||_2 for the QR
    algorithm on the balanced A_b, plus gamma(n) || |A_b| ||_2 for having rounded each entry of A in
    building it (componentwise relative errors, which a diagonal similarity leaves unchanged)."""
    balanced = balance(matrix)
    n = balanced.shape[0]
    return gamma(n) * (np.linalg.norm(balanced, 2) + np.linalg.norm(np.abs(balanced), 2))


def backward_errors(matrix, wanted):
    """``sigma_min(A_b - w I)`` for each wanted w: the norm of the smallest E with w an exact
    eigenvalue of ``A_b + E`` (well conditioned, however sensitive w is as an eigenvalue)."""
    balanced = balance(matrix)
    identity = np.eye(balanced.shape[0])
    return np.array([np.linalg.svd(balanced - w * identity, compute_uv=False)[-1] for w in np.asarray(wanted)])


def _elementary_symmetric(values):
    """e_1..e_k of the values: (-1)^r e_r is the coefficient of x^(k - r) in prod (x - v)."""
    coefficients = np.array([1.0 + 0j])
    for v in values:
        coefficients = np.convolve(coefficients, [1.0, -v])
    return np.array([(-1) ** r * coefficients[r] for r in range(1, len(values) + 1)])


def _minor_sum_bound(k, r, block, singular):
    """Bound on the change of e_r (the sum of the binom(k, r) principal r x r minors) of N by a
    perturbation of norm ``block``: each minor of N + F expands into det(F_qq) det(N_(r-q)) terms,
    binom(r, q)^2 of them for q F-rows, with |det F_qq| <= block^q and |det N_(r-q)| at most the
    product of the r - q largest singular values of N."""
    return math.comb(k, r) * sum(
        math.comb(r, q) ** 2 * block**q * float(np.prod(singular[: r - q])) for q in range(1, r + 1)
    )


def _separated_block(balanced, eigenvalues, members):
    """Schur form with ``members`` (indices into eigenvalues) first; T11, T12, T22 and sep(T11, T22)."""
    chosen = eigenvalues[members]
    others = np.delete(eigenvalues, members)

    def first(x):
        return others.size == 0 or np.min(np.abs(x - chosen)) < np.min(np.abs(x - others))

    schur, _, selected = scipy.linalg.schur(balanced.astype(complex), output="complex", sort=first)
    k = len(members)
    if selected != k:
        raise AssertionError(f"could not separate {k} eigenvalues near {chosen} by a Schur reordering")
    T11, T12, T22 = schur[:k, :k], schur[:k, k:], schur[k:, k:]
    if T22.size == 0:
        return T11, T12, T22, math.inf
    sylvester = np.kron(np.eye(T22.shape[0]), T11) - np.kron(T22.T, np.eye(k))
    return T11, T12, T22, np.linalg.svd(sylvester, compute_uv=False)[-1]


def eigenvalue_check(matrix, wanted, perturbation):
    """Compare the eigenvalues of ``matrix`` with ``wanted`` within what ``perturbation`` allows.

    The eigenvalues of the balanced matrix are matched one to one with the wanted values and grouped:
    a group grows (by the nearest eigenvalue outside) until Stewart's condition
    ``||E|| <= sep(T11, T22) / 5`` holds for its Schur block T11 (Golub & Van Loan, Thm. 7.2.4), so
    that first-order theory applies to it. For each group of k, with ``F = ||P|| ||E||`` the
    perturbation of the decoupled block (``||P|| = sqrt(1 + ||X||^2)``, ``T11 X - X T22 = T12``) and
    ``c`` the mean of its wanted values:

    - the coefficients of its characteristic polynomial, ``e_r`` of the eigenvalues less c, differ from
      the wanted ones by at most ``binom(k, r) sum_q binom(r, q)^2 F^q prod_(i<=r-q) sigma_i(N)``,
      N = T11 - c I (:func:`_minor_sum_bound`; to first order ``binom(k, r) r^2 F prod_(i<r)
      sigma_i(N)``); for k = 1 this is ``|lambda - w| <= kappa ||E||``, and ``e_1`` is k times the
      mean;
    - each eigenvalue lies within ``2 max_r (|e_r(wanted - c)| + bound_r)^(1/r)`` of c (Fujiwara's
      bound on the roots of the perturbed polynomial): the eps^(1/k) of a k-fold defective cluster.

    Parameters
    ----------
    matrix : array_like, shape (n, n)
    wanted : array_like, shape (n,)
        The exact eigenvalues the matrix should have.
    perturbation : float
        ||E||_2 of a perturbation of the balanced matrix that covers the eigensolver and every
        rounding before it (:func:`eigensolver_perturbation` plus, for a computed design, its
        backward error).

    Returns
    -------
    list of dict
        One per group: ``members`` (computed), ``wanted``, ``coefficient_bounds`` (the bounds on
        e_1..e_k; for a single eigenvalue, on its error), ``coefficient_ratio`` and
        ``radius_ratio`` (error over bound, each <= 1 when the check passes), ``projector_norm``.
    """
    balanced = balance(matrix)
    wanted = np.asarray(wanted, dtype=complex)
    eigenvalues, left, right = scipy.linalg.eig(balanced, left=True, right=True)  # unit eigenvectors
    if eigenvalues.size != wanted.size:
        raise AssertionError(f"expected {wanted.size} eigenvalues, got {eigenvalues.size}")
    kappa = 1.0 / np.maximum(np.abs(np.sum(left.conj() * right, axis=0)), np.finfo(float).tiny)
    rows, columns = linear_sum_assignment(np.abs(eigenvalues[:, None] - wanted[None, :]))
    eigenvalues, kappa, wanted = eigenvalues[rows], kappa[rows], wanted[columns]
    # Initial groups: wanted values closer than their first-order discs (equal ones at least).
    groups = [[i] for i in range(wanted.size)]
    merged = True
    while merged:
        merged = False
        for a in range(len(groups)):
            for b in range(a + 1, len(groups)):
                reach = max(kappa[groups[a]]) + max(kappa[groups[b]])
                if np.min(np.abs(wanted[groups[a]][:, None] - wanted[groups[b]][None, :])) <= 2 * reach * perturbation:
                    groups[a] += groups.pop(b)
                    merged = True
                    break
            if merged:
                break
    results = []
    pending = sorted(groups, key=len, reverse=True)
    done = set()
    while pending:
        group = pending.pop(0)
        if done.intersection(group):
            continue
        while True:
            T11, T12, T22, separation = _separated_block(balanced, eigenvalues, group)
            if perturbation <= separation / 5.0:
                break
            outside = [i for i in range(wanted.size) if i not in group]
            nearest = min(outside, key=lambda i: np.min(np.abs(wanted[i] - wanted[group])))
            group = group + [nearest]
        done.update(group)
        k = len(group)
        coupling = scipy.linalg.solve_sylvester(T11, -T22, T12) if T22.size else np.zeros((k, 0))
        projector = math.sqrt(1.0 + np.linalg.norm(coupling, 2) ** 2) if coupling.size else 1.0
        block = projector * perturbation
        center = np.mean(wanted[group])
        singular = np.linalg.svd(T11 - center * np.eye(k), compute_uv=False)
        bounds = np.array([_minor_sum_bound(k, r, block, singular) for r in range(1, k + 1)])
        computed = _elementary_symmetric(eigenvalues[group] - center)
        exact = _elementary_symmetric(wanted[group] - center)
        radius = 2.0 * max((abs(exact[r - 1]) + bounds[r - 1]) ** (1.0 / r) for r in range(1, k + 1))
        results.append(
            {
                "members": eigenvalues[group],
                "wanted": wanted[group],
                "coefficient_bounds": bounds,
                "coefficient_ratio": float(np.max(np.abs(computed - exact) / bounds)),
                "radius_ratio": float(np.max(np.abs(eigenvalues[group] - center)) / radius),
                "projector_norm": projector,
            }
        )
    return results


def assert_eigenvalues(matrix, wanted, perturbation=None):
    """Assert :func:`eigenvalue_check` passes (every ratio <= 1); returns its groups.

    ``perturbation`` defaults to :func:`eigensolver_perturbation` (the matrix is exact up to the
    rounding of its entries)."""
    if perturbation is None:
        perturbation = eigensolver_perturbation(matrix)
    groups = eigenvalue_check(matrix, wanted, perturbation)
    bad = [g for g in groups if g["coefficient_ratio"] > 1.0 or g["radius_ratio"] > 1.0]
    assert not bad, bad
    return groups


def solve_error_bound(M, B, C=None, entries=None):
    """Componentwise first-order bound on the error of ``C M^-1 B`` computed by LU (np.linalg.solve).

    ``|delta X| <= |M^-1| ((gamma(3n) P|L||U| + gamma(n) entries) |X| + gamma(n) |B|)``: LU's
    backward error (Higham, Thm. 9.4) and the rounding of building M and B (each entry a sum of at
    most n rounded products: a relative error gamma(n) of the magnitude it was rounded at); then
    ``|C| |delta X| + gamma(n) |C| |X|`` for the product with C.

    Parameters
    ----------
    M : array_like, shape (n, n)
    B : array_like, shape (n, k)
    C : array_like, shape (p, n), optional
    entries : array_like, shape (n, n), optional
        The magnitudes M's entries were rounded at; default |M|. For ``M = I - L`` with L near I
        (a sampled loop at z = 1) it is |L|: the rounding of L_ii ~ 1 is an absolute eps, large
        against 1 - L_ii.

    Returns
    -------
    X : numpy.ndarray
        ``C M^-1 B`` (``M^-1 B`` without C), computed with np.linalg.solve.
    bound : numpy.ndarray
        Its entrywise error bound.
    """
    M, B = np.asarray(M), np.asarray(B)
    n = M.shape[0]
    entries = np.abs(M) if entries is None else np.asarray(entries)
    permutation, lower, upper = scipy.linalg.lu(M)
    X = np.linalg.solve(M, B)
    backward = gamma(3 * n) * (permutation @ (np.abs(lower) @ np.abs(upper))) + gamma(n) * entries
    error = np.abs(np.linalg.inv(M)) @ (backward @ np.abs(X) + gamma(n) * np.abs(B))
    if C is None:
        return X, error
    C = np.asarray(C)
    return C @ X, np.abs(C) @ error + gamma(n) * (np.abs(C) @ np.abs(X))


def determinant_error_bound(M):
    """First-order bound on the relative error of ``np.linalg.det(M)`` (LU):
    ``|tr(M^-1 E)| <= sum |M^-1|^T o (gamma(3n) P|L||U| + eps |M|)``, plus gamma(n) for the product
    of the n pivots."""
    M = np.asarray(M)
    n = M.shape[0]
    permutation, lower, upper = scipy.linalg.lu(M)
    backward = gamma(3 * n) * (permutation @ (np.abs(lower) @ np.abs(upper))) + EPS * np.abs(M)
    return float(np.sum(np.abs(np.linalg.inv(M)).T * backward).real) + gamma(n)


def identity_residual_effect(compensator, values, variable_scale=1.0):
    """The residual of Theorem III.2.1 as the loop sees it, and the bound a backward-stable design meets.

    Wolovich's loop denominator is ``Q P - K P - H R = Q P_F - Delta`` with ``Delta = H R + K P -
    Q F``, so the residual changes the loop's characteristic polynomial by the relative
    ``-tr((Q P_F)^-1 Delta)`` (first order). The design solves the identity by LU (and, for the digital
    design's M term, an SVD): a normwise backward error of gamma(3N) on its N = (deg H + 1) m (p + m)
    unknown coefficients, each of the scale of the terms it sums, ``|H||R| + |K||P| + |Q||F|``
    coefficient by coefficient (they cancel: Q F is up to 1e3 times smaller). At a value v of the
    variable the bound is ``sum |(Q P_F)^-1(v)| o gamma(3N) max(scale) sum_k |v|^k``.

    Parameters
    ----------
    compensator : controller_fmu.Compensator
    values : array_like of complex
        Where to evaluate, in the variable ``v = variable_scale x`` (x the compensator's variable).
    variable_scale : float, optional
        For a digital design in delta, T: v = T delta = z - 1, the variable in which the loop's
        coefficients are of one size (in delta they span (1/T)^k).

    Returns
    -------
    effect, bound : numpy.ndarray
        |tr((Q P_F)^-1 Delta)| and its bound at each value.
    """
    def rescaled(polynomial):  # coefficient k of x^k times variable_scale^-k: the same in v
        return polynomial * (variable_scale ** -np.arange(polynomial.shape[0], dtype=float))[:, None, None]

    H, R, K, P, Q, F, P_F = (
        rescaled(x)
        for x in (compensator.H, compensator.R, compensator.K, compensator.P, compensator.Q, compensator.F, compensator.P_F)
    )
    residual = pm.subtract(pm.add(pm.multiply(H, R), pm.multiply(K, P)), pm.multiply(Q, F))
    scale = pm.add(pm.add(pm.multiply(np.abs(H), np.abs(R)), pm.multiply(np.abs(K), np.abs(P))), pm.multiply(np.abs(Q), np.abs(F)))
    m, p = K.shape[1], H.shape[2]
    unknowns = H.shape[0] * m * (p + m)
    denominator = pm.multiply(Q, P_F)
    effect, bound = [], []
    for v in np.asarray(values):
        inverse = np.linalg.inv(pm.evaluate(denominator, v))
        effect.append(abs(np.trace(inverse @ pm.evaluate(residual, v))))
        size = gamma(3 * unknowns) * np.max(scale) * sum(abs(v) ** k for k in range(scale.shape[0]))
        bound.append(np.sum(np.abs(inverse)) * size)
    return np.array(effect), np.array(bound)


def modal_gramians(poles, B, C):
    """The Gramians of the diagonal realisation ``(diag(poles), B, C)`` by scipy's
    ``solve_continuous_lyapunov``, and a bound on each entry's error.

    A posteriori: the Lyapunov operator of a diagonal A acts entry by entry, ``(A W + W A^H)_jk =
    (l_j + conj(l_k)) W_jk``, so an entry's error is the residual's entry over ``|l_j + conj(l_k)|``;
    the residual ``A W + W A^H + B B^H`` is evaluated with its own rounding, ``gamma(3) (|A||W| +
    |W||A^H| + |B||B^H|)``, added.

    Returns
    -------
    Wc, Wo, Wc_error, Wo_error : numpy.ndarray
        The Gramians (``A Wc + Wc A^H + B B^H = 0``, ``A^H Wo + Wo A + C^H C = 0``) and the entrywise bounds.
    """
    poles = np.asarray(poles, dtype=complex)
    A = np.diag(poles)
    B, C = np.asarray(B, dtype=complex), np.asarray(C, dtype=complex)
    separation = np.abs(poles[:, None] + poles.conj()[None, :])
    results = []
    for matrix, forcing in ((A, B @ B.conj().T), (A.conj().T, C.conj().T @ C)):
        W = scipy.linalg.solve_continuous_lyapunov(matrix, -forcing)
        residual = matrix @ W + W @ matrix.conj().T + forcing
        rounding = gamma(3) * (np.abs(matrix) @ np.abs(W) + np.abs(W) @ np.abs(matrix.conj().T) + np.abs(forcing))
        results.append((W, (np.abs(residual) + rounding) / separation))  # |l_j + conj(l_k)| for both
    (Wc, Wc_error), (Wo, Wo_error) = results
    return Wc, Wo, Wc_error, Wo_error


def hankel_values_from_gramians(Wc, Wo, Wc_error, Wo_error):
    """Hankel singular values from two Hermitian Gramians, and a bound on each one's error.

    sigma_i^2 are the eigenvalues of the Hermitian ``M = L^H Wc L`` with ``Wo = L L^H`` (Cholesky),
    by ``eigvalsh``. Weyl's inequality bounds what moves them: the Gramians' own errors
    (``||Wo|| ||dWc|| + ||Wc|| ||dWo||``, the Frobenius norm of the entrywise bounds), Cholesky's
    backward error ``|F| <= gamma(n + 1) |L||L^H|`` (Higham, Thm. 10.3) seen through Wc, the rounding
    of the product, ``gamma(2n) |L^H||Wc||L|``, and eigvalsh's backward error ``n gamma(n) ||M||``.
    From ``|s^2 - t^2| <= d``: ``|s - t| <= min(sqrt(d), d / s)``. The Gramians' errors are entrywise
    bounds (arrays) or bounds on their Frobenius norms (numbers).

    Returns
    -------
    values, bounds : numpy.ndarray
        Largest first.
    """
    n = Wc.shape[0]
    Wc_error, Wo_error = (np.linalg.norm(e) if np.ndim(e) else float(e) for e in (Wc_error, Wo_error))
    L = np.linalg.cholesky(Wo)
    M = L.conj().T @ Wc @ L
    squares = np.sort(np.linalg.eigvalsh(0.5 * (M + M.conj().T)))[::-1]
    absolute_L = np.abs(L)
    d = (np.linalg.norm(Wo, 2) * Wc_error + np.linalg.norm(Wc, 2) * Wo_error
         + np.linalg.norm(Wc, 2) * gamma(n + 1) * np.linalg.norm(absolute_L @ absolute_L.T, 2)
         + gamma(2 * n) * np.linalg.norm(absolute_L.T @ np.abs(Wc) @ absolute_L, 2)
         + n * gamma(n) * np.linalg.norm(M, 2))
    values = np.sqrt(np.maximum(squares, 0.0))
    with np.errstate(divide="ignore"):
        bounds = np.minimum(np.sqrt(d), np.where(values > 0, d / values, np.inf))
    return values, bounds


def square_root_rounding(A, B, C):
    """First-order absolute rounding of Hankel singular values computed by the square-root method
    (SLICOT AB09AD: the singular values of ``S_o^T S_c``, S the Cholesky factors of the Gramians):
    ``n gamma(n) ||S_o|| ||S_c|| = n gamma(n) sqrt(||Wo|| ||Wc||)``, the Gramians' norms from scipy."""
    A, B, C = (np.asarray(x, dtype=float) for x in (A, B, C))
    n = A.shape[0]
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    return n * gamma(n) * math.sqrt(np.linalg.norm(Wc, 2) * np.linalg.norm(Wo, 2))


def gramians(A, B, C):
    """The Gramians of a stable real ``(A, B, C)`` by scipy's ``solve_continuous_lyapunov``, and bounds
    on their errors' Frobenius norms.

    A posteriori: ``||W - W_exact||_F <= ||residual||_F / sep`` with ``sep = sigma_min(I (x) A + A (x) I)``,
    the smallest singular value of the Lyapunov operator (Higham, Sec. 16.2), the residual evaluated
    with its own rounding ``gamma(n + 1) (2 |A||W| + |B||B^T|)`` added.

    Returns
    -------
    Wc, Wo : numpy.ndarray
    Wc_error, Wo_error : float
    """
    A, B, C = (np.asarray(x, dtype=float) for x in (A, B, C))
    n = A.shape[0]
    results = []
    for matrix, forcing in ((A, B @ B.T), (A.T, C.T @ C)):
        W = scipy.linalg.solve_continuous_lyapunov(matrix, -forcing)
        operator = np.kron(np.eye(n), matrix) + np.kron(matrix, np.eye(n))
        separation = np.linalg.svd(operator, compute_uv=False)[-1]
        residual = matrix @ W + W @ matrix.T + forcing
        rounding = gamma(n + 1) * (2 * np.abs(matrix) @ np.abs(W) + np.abs(forcing))
        results.append((W, (np.linalg.norm(residual) + np.linalg.norm(rounding)) / separation))
    (Wc, Wc_error), (Wo, Wo_error) = results
    return Wc, Wo, Wc_error, Wo_error


def balancing_condition(Wc, values):
    """An upper bound on the condition number of the balancing transformation T of a realisation with
    controllability Gramian ``Wc`` and Hankel singular values ``values``: with ``Wc = R^T R`` and
    ``R Wo R^T = U Sigma^2 U^T``, ``T^-1 = R^T U Sigma^-1/2``, so ``kappa(T) <= sqrt(sigma_1 / sigma_n)
    sqrt(kappa(Wc))``. A backward-stable balancing returns a realisation balanced up to a relative
    perturbation of about ``n gamma(n) kappa(T)``."""
    values = np.asarray(values, dtype=float)
    return math.sqrt(math.sqrt(values.max() / values.min()) * np.linalg.cond(Wc))
