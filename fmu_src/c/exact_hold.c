/*
 * exact_hold.c -- the matrix exponential, the exact step map of a polynomial input hold and its cache per
 * step, and the input history (exact_hold.h).
 *
 * Part of planar-arm-cosim. matrix_exponential is Higham's scaling and squaring with the [13/13] Pade
 * approximant ("The scaling and squaring method for the matrix exponential revisited", SIAM J. Matrix
 * Anal. Appl. 26(4), 2005, Algorithm 2.3 with m = 13): M is scaled by 2^-s so that ||M||_1 2^-s <=
 * theta_13 = 5.37, where the approximant's backward error is below the unit roundoff, and the result is
 * squared s times. scipy.linalg.expm (what the Python units use) is the same method with the lower-degree
 * approximants added for small norms, so the two agree to a few units of roundoff times the problem's
 * conditioning.
 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "exact_hold.h"

#define N_MAX HOLD_MAX_SIZE
#define THETA_13 5.371920351148152

static const double PADE_13[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                   1187353796428800.0,  129060195264000.0,   10559470521600.0,
                                   670442572800.0,      33522128640.0,       1323241920.0,
                                   40840800.0,          960960.0,            16380.0,
                                   182.0,               1.0};

/* C = A B, n x n row-major (C may not alias A or B) */
static void multiply(int n, const double *A, const double *B, double *C) {
    int i, j, k;
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            double acc = 0.0;
            for (k = 0; k < n; ++k) acc += A[i * n + k] * B[k * n + j];
            C[i * n + j] = acc;
        }
    }
}

static double norm_1(int n, const double *A) {
    double best = 0.0;
    int i, j;
    for (j = 0; j < n; ++j) {
        double sum = 0.0;
        for (i = 0; i < n; ++i) sum += fabs(A[i * n + j]);
        if (sum > best || sum != sum) best = sum;
    }
    return best;
}

/* solve P X = Q for X (n x n, row-major) by LU with partial pivoting; P and Q are overwritten */
static int solve(int n, double *P, double *Q) {
    int i, j, k;
    for (k = 0; k < n; ++k) {
        int pivot = k;
        double big = fabs(P[k * n + k]);
        for (i = k + 1; i < n; ++i)
            if (fabs(P[i * n + k]) > big) {
                big = fabs(P[i * n + k]);
                pivot = i;
            }
        if (!(big > 0.0)) return -1;
        if (pivot != k)
            for (j = 0; j < n; ++j) {
                double t = P[k * n + j];
                P[k * n + j] = P[pivot * n + j];
                P[pivot * n + j] = t;
                t = Q[k * n + j];
                Q[k * n + j] = Q[pivot * n + j];
                Q[pivot * n + j] = t;
            }
        for (i = k + 1; i < n; ++i) {
            double factor = P[i * n + k] / P[k * n + k];
            if (factor == 0.0) continue;
            for (j = k; j < n; ++j) P[i * n + j] -= factor * P[k * n + j];
            for (j = 0; j < n; ++j) Q[i * n + j] -= factor * Q[k * n + j];
        }
    }
    for (k = n - 1; k >= 0; --k)
        for (j = 0; j < n; ++j) {
            double acc = Q[k * n + j];
            for (i = k + 1; i < n; ++i) acc -= P[k * n + i] * Q[i * n + j];
            Q[k * n + j] = acc / P[k * n + k];
        }
    return 0;
}

int matrix_exponential(int n, const double *M, double *E) {
    double A[N_MAX * N_MAX], A2[N_MAX * N_MAX], A4[N_MAX * N_MAX], A6[N_MAX * N_MAX];
    double T[N_MAX * N_MAX], U[N_MAX * N_MAX], V[N_MAX * N_MAX];
    const double *b = PADE_13;
    double norm, scale = 1.0;
    int i, s = 0, nn = n * n;
    if (n < 1 || n > N_MAX) return -1;
    norm = norm_1(n, M);
    if (!isfinite(norm)) return -1;
    if (norm > THETA_13) {
        s = (int)ceil(log2(norm / THETA_13));
        scale = ldexp(1.0, -s);
    }
    for (i = 0; i < nn; ++i) A[i] = M[i] * scale;
    multiply(n, A, A, A2);
    multiply(n, A2, A2, A4);
    multiply(n, A2, A4, A6);
    for (i = 0; i < nn; ++i) T[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
    multiply(n, A6, T, U); /* U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I] */
    for (i = 0; i < nn; ++i) U[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i];
    for (i = 0; i < n; ++i) U[i * n + i] += b[1];
    memcpy(T, U, sizeof(double) * (size_t)nn);
    multiply(n, A, T, U);
    for (i = 0; i < nn; ++i) T[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
    multiply(n, A6, T, V); /* V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
    for (i = 0; i < nn; ++i) V[i] += b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i];
    for (i = 0; i < n; ++i) V[i * n + i] += b[0];
    /* r = (V - U)^-1 (V + U) = I + F with F = 2 (V - U)^-1 U; carried as F through the squarings,
     * (I + F)^2 = I + (2 F + F^2), and I added last: entries near 1 (e^(A h) for small h) are then
     * rounded once, not at every stage */
    for (i = 0; i < nn; ++i) {
        A[i] = V[i] - U[i];
        E[i] = 2.0 * U[i];
    }
    if (solve(n, A, E) != 0) return -1;
    for (; s > 0; --s) {
        multiply(n, E, E, T);
        for (i = 0; i < nn; ++i) E[i] = 2.0 * E[i] + T[i];
    }
    for (i = 0; i < n; ++i) E[i * n + i] += 1.0;
    for (i = 0; i < nn; ++i)
        if (!isfinite(E[i])) return -1;
    return 0;
}

int polynomial_hold(int n, int m, const double *A, const double *B, double h, int order, double *Phi,
                    double *Gammas) {
    double M[N_MAX * N_MAX], E[N_MAX * N_MAX];
    const int size = n + m * (order + 1);
    int i, j, k;
    double factorial = 1.0;
    if (n > HOLD_MAX_STATES || m > HOLD_MAX_INPUTS || order < 0 || order > HOLD_MAX_ORDER) return -1;
    memset(M, 0, sizeof M);
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) M[i * size + j] = A[i * n + j] * h;
        for (j = 0; j < m; ++j) M[i * size + n + j] = B[i * m + j] * h;
    }
    for (k = 0; k < order; ++k) /* the chain of integrators zeta_k' = zeta_(k+1) */
        for (j = 0; j < m; ++j) M[(n + k * m + j) * size + n + (k + 1) * m + j] = h;
    if (matrix_exponential(size, M, E) != 0) return -1;
    for (i = 0; i < n; ++i)
        for (j = 0; j < n; ++j) Phi[i * n + j] = E[i * size + j];
    for (k = 0; k <= order; ++k) {
        if (k > 0) factorial *= (double)k; /* Gamma_k = k! E_k */
        for (i = 0; i < n; ++i)
            for (j = 0; j < m; ++j) Gammas[(k * n + i) * m + j] = factorial * E[i * size + n + k * m + j];
    }
    return 0;
}

double canonical_step(double h) {
    char text[40];
    snprintf(text, sizeof text, "%.12g", h);
    return strtod(text, NULL);
}

/* the map of the canonical step h, its unused entries 0 (so that a restored map compares bytewise) */
static int build_map(int n, int m, const double *A, const double *B, int order, double h, HoldMap *map) {
    map->h = h;
    map->h_exact = h;
    memset(map->phi, 0, sizeof map->phi);
    memset(map->gamma, 0, sizeof map->gamma);
    return polynomial_hold(n, m, A, B, h, order, map->phi, map->gamma);
}

void hold_map_cache_clear(HoldMapCache *cache) { cache->used = 0; }

const HoldMap *hold_map(HoldMapCache *cache, int n, int m, const double *A, const double *B, int order, double h) {
    double canonical;
    int j;
    for (j = 0; j < cache->used; ++j)
        if (cache->maps[j].h_exact == h) return &cache->maps[j];
    canonical = canonical_step(h);
    for (j = 0; j < cache->used; ++j)
        if (cache->maps[j].h == canonical) {
            cache->maps[j].h_exact = h;
            return &cache->maps[j];
        }
    if (cache->used >= HOLD_MAX_MAPS) cache->used = 0; /* start afresh (the maps depend on h only) */
    if (build_map(n, m, A, B, order, canonical, &cache->maps[cache->used]) != 0) return NULL;
    cache->maps[cache->used].h_exact = h;
    return &cache->maps[cache->used++];
}

int hold_map_cache_is_valid(const HoldMapCache *cache, int n, int m, const double *A, const double *B, int order) {
    int j;
    if (cache->used < 0 || cache->used > HOLD_MAX_MAPS) return 0;
    for (j = 0; j < cache->used; ++j) {
        HoldMap check;
        const HoldMap *map = &cache->maps[j];
        if (!(map->h > 0.0 && isfinite(map->h) && canonical_step(map->h) == map->h
              && canonical_step(map->h_exact) == map->h))
            return 0;
        if (build_map(n, m, A, B, order, map->h, &check) != 0 || memcmp(check.phi, map->phi, sizeof check.phi) != 0
            || memcmp(check.gamma, map->gamma, sizeof check.gamma) != 0)
            return 0;
    }
    return 1;
}

void history_push(InputHistory *history, int order, double t, double a, double b) {
    int j;
    if (history->n > 0 && history->t[0] == t) {
        history->v[0][0] = a;
        history->v[0][1] = b;
        return;
    }
    for (j = (history->n < 2 ? history->n : 2); j > 0; --j) {
        history->t[j] = history->t[j - 1];
        history->v[j][0] = history->v[j - 1][0];
        history->v[j][1] = history->v[j - 1][1];
    }
    history->t[0] = t;
    history->v[0][0] = a;
    history->v[0][1] = b;
    history->n = history->n + 1 > order + 1 ? order + 1 : history->n + 1;
}

int history_coefficients(const InputHistory *history, double c[6]) {
    double a0 = history->v[0][0], b0 = history->v[0][1], t0, t1, t2, a1, b1, a2, b2, r01, r12, r02, da, db, dda, ddb,
           s;
    c[0] = a0;
    c[1] = b0;
    if (history->n < 2) return 2;
    t0 = history->t[0];
    t1 = history->t[1];
    a1 = history->v[1][0];
    b1 = history->v[1][1];
    r01 = 1.0 / (t0 - t1);
    da = (a0 - a1) * r01;
    db = (b0 - b1) * r01;
    if (history->n < 3) {
        c[2] = da;
        c[3] = db;
        return 4;
    }
    t2 = history->t[2];
    a2 = history->v[2][0];
    b2 = history->v[2][1];
    r12 = 1.0 / (t1 - t2);
    r02 = 1.0 / (t0 - t2);
    dda = (da - (a1 - a2) * r12) * r02;
    ddb = (db - (b1 - b2) * r12) * r02;
    s = t1 - t0;
    /* Newton form p(tau) = v0 + d01 tau + d012 tau (tau - s), expanded in powers of tau */
    c[2] = da - dda * s;
    c[3] = db - ddb * s;
    c[4] = dda;
    c[5] = ddb;
    return 6;
}

void history_evaluate(const double c[6], int count, double tau, double value[2]) {
    if (count == 6) {
        value[0] = c[0] + tau * (c[2] + tau * c[4]);
        value[1] = c[1] + tau * (c[3] + tau * c[5]);
    } else if (count == 4) {
        value[0] = c[0] + tau * c[2];
        value[1] = c[1] + tau * c[3];
    } else {
        value[0] = c[0];
        value[1] = c[1];
    }
}

int history_is_valid(const InputHistory *history, int order) {
    int j;
    if (history->n < 0 || history->n > order + 1 || history->n > 3) return 0;
    for (j = 0; j < history->n; ++j)
        if (!isfinite(history->t[j]) || !isfinite(history->v[j][0]) || !isfinite(history->v[j][1])) return 0;
    for (j = 1; j < history->n; ++j)
        if (!(history->t[j] < history->t[j - 1])) return 0;
    return 1;
}
