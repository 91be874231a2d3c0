/*
 * exact_hold.h -- exact discretisation of x' = A x + B w(tau) for a polynomial input over one step,
 * and the input history that gives the polynomial (the native twins of controller_fmu.discretization).
 *
 * Part of planar-arm-cosim, shared by the native models that integrate a linear system exactly
 * (pole_placement_controller.c, planar_arm_linear.c). Over a communication step [t, t + h] the input is
 * w(tau) = sum_k c_k tau^k (k <= order: held, linear or quadratic extrapolation through the last
 * communication points) and
 *
 *     x(h) = Phi x(0) + sum_k Gamma_k c_k,   Phi = e^(A h),   Gamma_k = int_0^h e^(A (h - s)) B s^k ds,
 *
 * all from one matrix exponential of Van Loan's augmented matrix (polynomial_hold_discretization's
 * docstring), computed by scaling and squaring with a diagonal Pade approximant. A model keeps the maps
 * of the steps it was asked for in a HoldMapCache (in its ModelData, so they travel with FMU states) and
 * gets them from hold_map.
 */
#ifndef ARMCOSIM_EXACT_HOLD_H
#define ARMCOSIM_EXACT_HOLD_H

#include <stdint.h>

#include "model.h"

#define HOLD_MAX_STATES 6
#define HOLD_MAX_INPUTS 4
#define HOLD_MAX_ORDER 2
#define HOLD_MAX_SIZE (HOLD_MAX_STATES + HOLD_MAX_INPUTS * (HOLD_MAX_ORDER + 1))
#define HOLD_MAX_MAPS 16 /* the steps a cache keeps (a master's refined start, then its step) */

/* e^M of a row-major n x n matrix M (n <= HOLD_MAX_SIZE) into E; 0 on success, -1 if not finite */
MODEL_INTERNAL int matrix_exponential(int n, const double *M, double *E);

/*
 * Phi (n x n) and Gammas ((order + 1) blocks of n x m, Gammas + k n m = Gamma_k) for step h:
 * controller_fmu.discretization.polynomial_hold_discretization. 0 on success, -1 if not finite.
 */
MODEL_INTERNAL int polynomial_hold(int n, int m, const double *A, const double *B, double h, int order, double *Phi,
                                   double *Gammas);

/* h rounded to 12 significant digits (armcosim_fmi_support.canonical_step): the step a map is built for */
MODEL_INTERNAL double canonical_step(double h);

/* the map of one step, laid out as polynomial_hold writes it for the n, m of its model */
typedef struct {
    double h;       /* the canonical step the map is for */
    double h_exact; /* the last exact step that was mapped to it */
    double phi[HOLD_MAX_STATES * HOLD_MAX_STATES];                          /* n x n */
    double gamma[(HOLD_MAX_ORDER + 1) * HOLD_MAX_STATES * HOLD_MAX_INPUTS]; /* Gamma_k at k n m, n x m each */
} HoldMap;

/*
 * The maps of one system (n, m, A, B, order) for the steps asked for so far (the native twin of
 * controller_fmu.step_map_cache.StepMapCache). It holds maps of h only: while it is in use A, B and the
 * order stay fixed; empty it (hold_map_cache_clear) when they change. Sized by the HOLD_MAX_* bounds,
 * so that every model has the same one.
 */
typedef struct {
    int32_t used;
    int32_t reserved;
    HoldMap maps[HOLD_MAX_MAPS];
} HoldMapCache;

MODEL_INTERNAL void hold_map_cache_clear(HoldMapCache *cache);

/*
 * The map of step h for x' = A x + B w (n <= HOLD_MAX_STATES, m <= HOLD_MAX_INPUTS, order <=
 * HOLD_MAX_ORDER): the cached map of exactly h, else that of canonical_step(h), else built now with
 * polynomial_hold (when HOLD_MAX_MAPS are in use the cache starts afresh). NULL if it is not finite.
 */
MODEL_INTERNAL const HoldMap *hold_map(HoldMapCache *cache, int n, int m, const double *A, const double *B, int order,
                                       double h);

/* 1 if every map in the cache is the map of its canonical step for this system (a restored FMU state) */
MODEL_INTERNAL int hold_map_cache_is_valid(const HoldMapCache *cache, int n, int m, const double *A, const double *B,
                                           int order);

/* the two inputs of a pair at the last (up to three) communication points, newest first */
typedef struct {
    double t[3];
    double v[3][2];
    int32_t n;
    int32_t reserved;
} InputHistory;

/* record the pair at communication point t (a repeated t replaces the newest), keep order + 1 points */
MODEL_INTERNAL void history_push(InputHistory *history, int order, double t, double a, double b);
/* [c0 a, c0 b, c1 a, c1 b, ...] through the points (extrapolation_coefficients); returns their count */
MODEL_INTERNAL int history_coefficients(const InputHistory *history, double c[6]);
/* the polynomial of history_coefficients at local time tau, into value[2] */
MODEL_INTERNAL void history_evaluate(const double c[6], int count, double tau, double value[2]);
/* 1 if the history could have been written by history_push with this order */
MODEL_INTERNAL int history_is_valid(const InputHistory *history, int order);

#endif
