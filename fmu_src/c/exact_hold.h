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
 * docstring), computed by scaling and squaring with a diagonal Pade approximant.
 */
#ifndef ARMCOSIM_EXACT_HOLD_H
#define ARMCOSIM_EXACT_HOLD_H

#include <stdint.h>

#include "model.h"

#define HOLD_MAX_STATES 6
#define HOLD_MAX_INPUTS 4
#define HOLD_MAX_ORDER 2
#define HOLD_MAX_SIZE (HOLD_MAX_STATES + HOLD_MAX_INPUTS * (HOLD_MAX_ORDER + 1))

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
