/*
 * planar_arm_linear.c -- the arm linearised at its initial angles (Eqs. II.3.6-II.3.12), PlanarArmLinearC
 * (model.h).
 *
 * Part of planar-arm-cosim. The same model as PlanarArmLinear.fmu (fmu_src/planar_arm_linear.py),
 * operation for operation, so that the two agree to roundoff: the deviation dx from the equilibrium
 * (theta1_0, theta2_0, at rest, drives aligned) follows dx' = A dx + B u with A, B of
 * plant_fmu.linearization.linearize, advanced exactly over each communication step for the held or
 * extrapolated input (input_extrapolation_order; exact_hold.c, the map cached per canonical step).
 * Outputs are absolute; the torques are the linear spring ktau (x5 - theta1), the tip position the exact
 * kinematics of the linear model's angles.
 */

#include <math.h>
#include <string.h>

#include "arm_parameters.h"
#include "exact_hold.h"
#include "model.h"

#define PI 3.141592653589793
#define SLIP_ANGLE (PI / 4.0) /* the end of the linear range: 45 electrical degrees */
#define NX 6
#define NU 2

typedef char check_hold_bounds[(NX <= HOLD_MAX_STATES && NU <= HOLD_MAX_INPUTS) ? 1 : -1];

typedef struct {
    double dx[NX];
    double A[NX * NX], B[NX * NU]; /* the linearisation for the parameters (checked on restore) */
    InputHistory history;
    HoldMapCache maps; /* of A, B and input_extrapolation_order */
} ModelData;

const size_t model_data_size = sizeof(ModelData);

/* A, B of plant_fmu.linearization.linearize (Eqs. II.3.8-II.3.10, B.24-B.25), same operations */
static void linearisation(const double *r, double A[NX * NX], double B[NX * NU]) {
    /* Eq. II.2.2 with the payload at the tip, as ArmParameters.k1, k2, k3 */
    double k1 = r[R_m2] * r[R_l1] * r[R_lc2] + r[R_payload] * r[R_l1] * r[R_l2];
    double k2 = (r[R_I1] + r[R_I2] + r[R_m1] * pow(r[R_lc1], 2.0) + r[R_m2] * (pow(r[R_l1], 2.0) + pow(r[R_lc2], 2.0)))
                + r[R_payload] * (pow(r[R_l1], 2.0) + pow(r[R_l2], 2.0));
    double k3 = r[R_I2] + r[R_m2] * pow(r[R_lc2], 2.0) + r[R_payload] * pow(r[R_l2], 2.0);
    double ktau = r[R_ktau], cos2 = cos(r[R_theta2_0]);
    double h1 = 1.0 / (k2 * k3 - k3 * k3 - k1 * k1 * cos2 * cos2); /* Eq. II.3.9 */
    double a = -k3 * ktau * h1, b = (k1 * cos2 + k3) * ktau * h1, c = -(2.0 * k1 * cos2 + k2) * ktau * h1;
    double kd = r[R_kf] / ktau;
    const double row3[NX] = {a, b, kd * a, kd * b, -a, -b}, row4[NX] = {b, c, kd * b, kd * c, -b, -c};
    memset(A, 0, sizeof(double) * NX * NX);
    memset(B, 0, sizeof(double) * NX * NU);
    A[0 * NX + 2] = 1.0;
    A[1 * NX + 3] = 1.0;
    memcpy(A + 2 * NX, row3, sizeof row3);
    memcpy(A + 3 * NX, row4, sizeof row4);
    B[4 * NU + 0] = r[R_kv] * 1.0; /* Eq. II.3.10: x5' = kv u1, x6' = kv u2 */
    B[5 * NU + 1] = r[R_kv] * 1.0;
}

static void outputs(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    double *r = s->r;
    const double th1 = r[R_theta1_0] + m->dx[0], th2 = r[R_theta2_0] + m->dx[1];
    const double x5 = r[R_theta1_0] + m->dx[4], x6 = r[R_theta2_0] + m->dx[5];
    const double ktau = r[R_ktau], lag1 = x5 - th1, lag2 = x6 - th2;
    r[R_theta1] = th1;
    r[R_theta2] = th2;
    r[R_omega1] = 0.0 + m->dx[2];
    r[R_omega2] = 0.0 + m->dx[3];
    r[R_tau1] = ktau * lag1; /* Fig. II.1: the linear spring */
    r[R_tau2] = ktau * lag2;
    r[R_dtheta_e1] = SLIP_ANGLE * ktau * lag1 / r[R_tau_max]; /* plant_fmu.dynamics.torque_angle */
    r[R_dtheta_e2] = SLIP_ANGLE * ktau * lag2 / r[R_tau_max];
    s->b[B_slip] = fabs(r[R_dtheta_e1]) > SLIP_ANGLE || fabs(r[R_dtheta_e2]) > SLIP_ANGLE; /* Fig. II.2 */
    r[R_x_tip] = r[R_l1] * cos(th1) + r[R_l2] * cos(th1 + th2); /* Eq. A.2.2, lc2 -> l2 */
    r[R_y_tip] = r[R_l1] * sin(th1) + r[R_l2] * sin(th1 + th2);
}

static void initial_state(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    memset(m->dx, 0, sizeof m->dx);
    memset(&m->history, 0, sizeof m->history);
    linearisation(s->r, m->A, m->B);
    hold_map_cache_clear(&m->maps);
    outputs(c);
}

Status model_values_changed(Instance *c) {
    if (arm_check_payload(c) != STATUS_OK) return STATUS_ERROR; /* the bound the variable table cannot say */
    initial_state(c);
    return STATUS_OK;
}

Status model_exit_initialization(Instance *c) {
    initial_state(c);
    return STATUS_OK;
}

Status model_do_step(Instance *c, double t, double h, double *end) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    double u[6], dx[NX];
    const HoldMap *map;
    int n, i, j, k;
    char text[40];
    (void)end;
    history_push(&m->history, s->i[I_input_extrapolation_order], t, s->r[R_u1], s->r[R_u2]);
    n = history_coefficients(&m->history, u); /* u is its own deviation: the equilibrium input is 0 */
    map = hold_map(&m->maps, NX, NU, m->A, m->B, s->i[I_input_extrapolation_order], h);
    if (map == NULL)
        return fmu_fail(c, "fmi2DoStep: the step map for communicationStepSize %s s is not finite",
                        fmu_format_real(text, h));
    for (i = 0; i < NX; ++i) { /* [Phi | Gamma_0 | Gamma_1 | ...] [dx; c], as the Python unit's rows */
        double acc = 0.0;
        for (j = 0; j < NX; ++j) acc += map->phi[i * NX + j] * m->dx[j];
        for (k = 0; k < n; ++k) acc += map->gamma[((k / 2) * NX + i) * NU + k % 2] * u[k];
        dx[i] = acc;
    }
    if (!fmu_all_finite(dx, NX))
        return fmu_fail(c, "fmi2DoStep: the arm's state is not finite after the step from t = %s s: the loop is "
                        "unstable", fmu_format_real(text, t));
    memcpy(m->dx, dx, sizeof dx);
    outputs(c);
    return STATUS_OK;
}

int model_state_is_valid(const FmuState *s) {
    const ModelData *m = (const ModelData *)(const void *)s->model_data;
    double A[NX * NX], B[NX * NU];
    int order = s->i[I_input_extrapolation_order];
    linearisation(s->r, A, B);
    if (memcmp(A, m->A, sizeof A) != 0 || memcmp(B, m->B, sizeof B) != 0) return 0; /* the state's parameters' */
    if (!fmu_all_finite(m->dx, NX) || !history_is_valid(&m->history, order)) return 0;
    return hold_map_cache_is_valid(&m->maps, NX, NU, m->A, m->B, order);
}
