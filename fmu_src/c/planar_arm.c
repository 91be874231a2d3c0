/*
 * planar_arm.c -- the equations of the two-link arm with its stepper drives (model.h), PlanarArmC.
 *
 * Part of planar-arm-cosim. The same model as PlanarArm.fmu (fmu_src/planar_arm.py with
 * plant_fmu.dynamics.make_rk4_stepper), operation for operation, so that the two agree to roundoff:
 *
 *   state (Eq. II.3.2)   x = [theta1, theta2, omega1, omega2, x5, x6]
 *   torques (Fig. II.1)  tau_i = ktau (x_(i+4) - theta_i), clipped at +-tau_max with torque_model = 1
 *   motion (II.2.3-5)    M(theta2) [theta1'', theta2''] = [a4, a5], solved by the explicit inverse
 *   drives (Fig. II.1)   x5' = kv u1, x6' = kv u2
 *
 * Co-Simulation: over a communication step each input is the polynomial through its values at the
 * last 1, 2 or 3 communication points (input_extrapolation_order), the drive angles follow it exactly
 * and the arm is integrated by ceil(h / max_substep) classical RK4 substeps; with the saturated torque
 * a substep whose stages see different plateaus is redone as KINK_REFINEMENT substeps.
 *
 * Model Exchange: the six derivatives, and four event indicators tau_max -+ ktau (x_(i+4) - theta_i):
 * where the torque of a stepper reaches +-tau_max the saturated law has a kink and the slip criterion
 * |dtheta_e| > 45 deg(el) changes (the same boundary, Fig. II.2). Between events the plateau of each
 * stepper (ModelData.mode: -1, 0, +1) is fixed, so the right-hand side is smooth for the integrator;
 * the event update chooses the plateau the state is moving onto.
 */

#include <math.h>
#include <string.h>

#include "arm_parameters.h"
#include "model.h"

#define PI 3.141592653589793
#define SLIP_ANGLE (PI / 4.0)  /* the end of the linear range: 45 electrical degrees */
#define KINK_REFINEMENT 16
#define MAX_SUBSTEPS 10000000.0
/* an event update decides by the direction of motion within this fraction of tau_max of a kink */
#define KINK_TOLERANCE 1e-9

typedef struct {
    double x[6];       /* theta1, theta2, omega1, omega2, x5, x6 */
    double hist_t[3];  /* the last communication points, newest first */
    double hist_u[3][2];
    int32_t hist_n;
    int32_t mode[2]; /* Model Exchange: the plateau of each stepper's torque, -1, 0 (linear), +1 */
    int32_t reserved;
    /* constants of the parameters (plant_fmu.parameters.ArmParameters, make_rk4_stepper):
     * k1, k2, k3, k2 k3 - k3^2, k1^2, 2 k1 */
    double derived[6];
} ModelData;

const size_t model_data_size = sizeof(ModelData);

typedef struct {
    double k1, k2, k3, k23, k1sq, two_k1, kf, kv, ktau, tau_max;
    int saturated;
} Constants;

static void derived(const double *r, double out[6]) {
    /* Eq. II.2.2 with the payload at the tip, as ArmParameters.k1, k2, k3 (same operations) */
    double k1 = r[R_m2] * r[R_l1] * r[R_lc2] + r[R_payload] * r[R_l1] * r[R_l2];
    double k2 = (r[R_I1] + r[R_I2] + r[R_m1] * pow(r[R_lc1], 2.0) + r[R_m2] * (pow(r[R_l1], 2.0) + pow(r[R_lc2], 2.0)))
                + r[R_payload] * (pow(r[R_l1], 2.0) + pow(r[R_l2], 2.0));
    double k3 = r[R_I2] + r[R_m2] * pow(r[R_lc2], 2.0) + r[R_payload] * pow(r[R_l2], 2.0);
    out[0] = k1;
    out[1] = k2;
    out[2] = k3;
    out[3] = k2 * k3 - k3 * k3; /* Eq. II.2.6: det = k2 k3 - k3^2 - k1^2 cos^2(theta2) */
    out[4] = k1 * k1;
    out[5] = 2.0 * k1;
}

static Constants constants(const FmuState *s, const ModelData *m) {
    Constants k;
    k.k1 = m->derived[0];
    k.k2 = m->derived[1];
    k.k3 = m->derived[2];
    k.k23 = m->derived[3];
    k.k1sq = m->derived[4];
    k.two_k1 = m->derived[5];
    k.kf = s->r[R_kf];
    k.kv = s->r[R_kv];
    k.ktau = s->r[R_ktau];
    k.tau_max = s->r[R_tau_max];
    k.saturated = s->i[I_torque_model] == 1;
    return k;
}

/* the stepper torque law (plant_fmu.dynamics.stepper_torque) */
static double torque(const Constants *k, double lag) {
    double t = k->ktau * lag; /* Fig. II.1 */
    if (k->saturated) t = t > k->tau_max ? k->tau_max : (t < -k->tau_max ? -k->tau_max : t); /* Fig. II.2 */
    return t;
}

/* Eqs. II.2.3-II.2.5 for joint torques t1, t2 */
static void accelerations(const Constants *k, double th2, double w1, double w2, double t1, double t2, double *f,
                          double *g) {
    double c = cos(th2);
    double ks = k->k1 * sin(th2);
    double a2 = k->k3 + k->k1 * c; /* Eq. II.2.4 */
    double a4 = t1 + ks * w2 * (w2 + 2.0 * w1) - k->kf * w1;
    double a5 = t2 - ks * w1 * w1 - k->kf * w2;
    double inv = 1.0 / (k->k23 - k->k1sq * c * c);
    *f = (k->k3 * a4 - a2 * a5) * inv; /* Eq. II.2.5 */
    *g = ((k->k2 + k->two_k1 * c) * a5 - a2 * a4) * inv;
}

/* the accelerations with the stepper torques of the drive angles p1, p2; *code: the plateaus, t1 + 3 t2 */
static void accel(const Constants *k, double th1, double th2, double w1, double w2, double p1, double p2, double *f,
                  double *g, int *code) {
    double t1 = torque(k, p1 - th1), t2 = torque(k, p2 - th2);
    if (code != NULL)
        *code = ((t1 >= k->tau_max) - (t1 <= -k->tau_max)) + 3 * ((t2 >= k->tau_max) - (t2 <= -k->tau_max));
    accelerations(k, th2, w1, w2, t1, t2, f, g);
}

/* n saturated RK4 substeps of dt from local time t0 (make_rk4_stepper's span_saturated) */
static void span_saturated(const Constants *k, double y[4], double x50, double x60, const double pp[3],
                           const double qq[3], double t0, double dt, long n, int refine) {
    double th1 = y[0], th2 = y[1], w1 = y[2], w2 = y[3];
    const double p1 = pp[0], p2 = pp[1], p3 = pp[2], q1 = qq[0], q2 = qq[1], q3 = qq[2];
    const double hdt = 0.5 * dt, dt6 = dt / 6.0;
    long j;
    for (j = 0; j < n; ++j) {
        double ts = t0 + (double)j * dt, tm = ts + hdt, te = ts + dt;
        double d1 = x50 + ts * (p1 + ts * (p2 + ts * p3)), d2 = x60 + ts * (q1 + ts * (q2 + ts * q3));
        double m1 = x50 + tm * (p1 + tm * (p2 + tm * p3)), m2 = x60 + tm * (q1 + tm * (q2 + tm * q3));
        double e1 = x50 + te * (p1 + te * (p2 + te * p3)), e2 = x60 + te * (q1 + te * (q2 + te * q3));
        double f1, g1, f2, g2, f3, g3, f4, g4, w1b, w2b, w1c, w2c, w1d, w2d;
        int s1, s2, s3, s4;
        accel(k, th1, th2, w1, w2, d1, d2, &f1, &g1, &s1);
        w1b = w1 + hdt * f1;
        w2b = w2 + hdt * g1;
        accel(k, th1 + hdt * w1, th2 + hdt * w2, w1b, w2b, m1, m2, &f2, &g2, &s2);
        w1c = w1 + hdt * f2;
        w2c = w2 + hdt * g2;
        accel(k, th1 + hdt * w1b, th2 + hdt * w2b, w1c, w2c, m1, m2, &f3, &g3, &s3);
        w1d = w1 + dt * f3;
        w2d = w2 + dt * g3;
        accel(k, th1 + dt * w1c, th2 + dt * w2c, w1d, w2d, e1, e2, &f4, &g4, &s4);
        if (refine > 1 && !(s1 == s2 && s2 == s3 && s3 == s4)) {
            double z[4];
            z[0] = th1;
            z[1] = th2;
            z[2] = w1;
            z[3] = w2;
            span_saturated(k, z, x50, x60, pp, qq, ts, dt / refine, refine, 1);
            th1 = z[0];
            th2 = z[1];
            w1 = z[2];
            w2 = z[3];
            continue;
        }
        th1 += dt6 * (w1 + 2.0 * (w1b + w1c) + w1d);
        th2 += dt6 * (w2 + 2.0 * (w2b + w2c) + w2d);
        w1 += dt6 * (f1 + 2.0 * (f2 + f3) + f4);
        w2 += dt6 * (g1 + 2.0 * (g2 + g3) + g4);
    }
    y[0] = th1;
    y[1] = th2;
    y[2] = w1;
    y[3] = w2;
}

/* make_rk4_stepper's advance: the state after h for inputs u_i(tau) = c0 + c1 tau + c2 tau^2 */
static void advance(const Constants *k, double x[6], const double a[3], const double b[3], double h, long n) {
    double th1 = x[0], th2 = x[1], w1 = x[2], w2 = x[3];
    const double x50 = x[4], x60 = x[5];
    /* Eq. II.3.3: x5' = kv u1, integrated exactly: x5(t) = x50 + t (p1 + t (p2 + t p3)) */
    const double p1 = k->kv * a[0], p2 = 0.5 * k->kv * a[1], p3 = k->kv * a[2] / 3.0;
    const double q1 = k->kv * b[0], q2 = 0.5 * k->kv * b[1], q3 = k->kv * b[2] / 3.0;
    const double dt = h / (double)n;
    double d1, d2;
    long j;
    if (k->saturated) {
        double y[4], pp[3], qq[3];
        y[0] = th1;
        y[1] = th2;
        y[2] = w1;
        y[3] = w2;
        pp[0] = p1;
        pp[1] = p2;
        pp[2] = p3;
        qq[0] = q1;
        qq[1] = q2;
        qq[2] = q3;
        span_saturated(k, y, x50, x60, pp, qq, 0.0, dt, n, KINK_REFINEMENT);
        x[0] = y[0];
        x[1] = y[1];
        x[2] = y[2];
        x[3] = y[3];
        x[4] = x50 + h * (p1 + h * (p2 + h * p3));
        x[5] = x60 + h * (q1 + h * (q2 + h * q3));
        return;
    }
    {
        const double hdt = 0.5 * dt, dt6 = dt / 6.0;
        d1 = x50; /* drive angles at the substep start */
        d2 = x60;
        for (j = 0; j < n; ++j) {
            double tm = ((double)j + 0.5) * dt, te = (double)(j + 1) * dt;
            double m1 = x50 + tm * (p1 + tm * (p2 + tm * p3)), m2 = x60 + tm * (q1 + tm * (q2 + tm * q3));
            double e1 = x50 + te * (p1 + te * (p2 + te * p3)), e2 = x60 + te * (q1 + te * (q2 + te * q3));
            double f1, g1, f2, g2, f3, g3, f4, g4, w1b, w2b, w1c, w2c, w1d, w2d;
            /* classical RK4 on (theta1, theta2, omega1, omega2), drives exact at the stage times */
            accel(k, th1, th2, w1, w2, d1, d2, &f1, &g1, NULL);
            w1b = w1 + hdt * f1;
            w2b = w2 + hdt * g1;
            accel(k, th1 + hdt * w1, th2 + hdt * w2, w1b, w2b, m1, m2, &f2, &g2, NULL);
            w1c = w1 + hdt * f2;
            w2c = w2 + hdt * g2;
            accel(k, th1 + hdt * w1b, th2 + hdt * w2b, w1c, w2c, m1, m2, &f3, &g3, NULL);
            w1d = w1 + dt * f3;
            w2d = w2 + dt * g3;
            accel(k, th1 + dt * w1c, th2 + dt * w2c, w1d, w2d, e1, e2, &f4, &g4, NULL);
            th1 += dt6 * (w1 + 2.0 * (w1b + w1c) + w1d);
            th2 += dt6 * (w2 + 2.0 * (w2b + w2c) + w2d);
            w1 += dt6 * (f1 + 2.0 * (f2 + f3) + f4);
            w2 += dt6 * (g1 + 2.0 * (g2 + g3) + g4);
            d1 = e1;
            d2 = e2;
        }
    }
    x[0] = th1;
    x[1] = th2;
    x[2] = w1;
    x[3] = w2;
    x[4] = d1;
    x[5] = d2;
}

/* ------------------------------------------------------------------ the input history */

/* record u at t (newest first, a repeated t replaces), keep order + 1 points (armcosim_fmi_support.InputHistory) */
static void push_input(ModelData *m, int order, double t, double u1, double u2) {
    int j;
    if (m->hist_n > 0 && m->hist_t[0] == t) {
        m->hist_u[0][0] = u1;
        m->hist_u[0][1] = u2;
        return;
    }
    for (j = (m->hist_n < 2 ? m->hist_n : 2); j > 0; --j) {
        m->hist_t[j] = m->hist_t[j - 1];
        m->hist_u[j][0] = m->hist_u[j - 1][0];
        m->hist_u[j][1] = m->hist_u[j - 1][1];
    }
    m->hist_t[0] = t;
    m->hist_u[0][0] = u1;
    m->hist_u[0][1] = u2;
    m->hist_n = m->hist_n < 3 ? m->hist_n + 1 : 3;
    if (m->hist_n > order + 1) m->hist_n = order + 1;
}

/* the polynomial through the recorded points in tau = t - times[0] (controller_fmu.discretization.
 * extrapolation_coefficients, Newton's divided differences): a[] for u1, b[] for u2 */
static void input_coefficients(const ModelData *m, double a[3], double b[3]) {
    double a0 = m->hist_u[0][0], b0 = m->hist_u[0][1], t0, t1, t2, a1, b1, a2, b2, r01, r12, r02, da, db, dda, ddb, s;
    a[1] = a[2] = b[1] = b[2] = 0.0;
    a[0] = a0;
    b[0] = b0;
    if (m->hist_n == 1) return;
    t0 = m->hist_t[0];
    t1 = m->hist_t[1];
    a1 = m->hist_u[1][0];
    b1 = m->hist_u[1][1];
    r01 = 1.0 / (t0 - t1);
    da = (a0 - a1) * r01;
    db = (b0 - b1) * r01;
    if (m->hist_n == 2) {
        a[1] = da;
        b[1] = db;
        return;
    }
    t2 = m->hist_t[2];
    a2 = m->hist_u[2][0];
    b2 = m->hist_u[2][1];
    r12 = 1.0 / (t1 - t2);
    r02 = 1.0 / (t0 - t2);
    dda = (da - (a1 - a2) * r12) * r02;
    ddb = (db - (b1 - b2) * r12) * r02;
    s = t1 - t0;
    /* Newton form p(tau) = v0 + d01 tau + d012 tau (tau - s), expanded in powers of tau */
    a[1] = da - dda * s;
    b[1] = db - ddb * s;
    a[2] = dda;
    b[2] = ddb;
}

/* ------------------------------------------------------------------ outputs, plateaus */

static int plateau(const Constants *k, double lag) {
    double t = k->ktau * lag;
    return (t > k->tau_max) - (t < -k->tau_max);
}

/* the torque of Model Exchange: the plateau fixed between events (the linear branch extends past the kink) */
static double mode_torque(const Constants *k, int mode, double lag) {
    if (k->saturated && mode != 0) return mode > 0 ? k->tau_max : -k->tau_max;
    return k->ktau * lag;
}

static void derivatives(const FmuState *s, const ModelData *m, const Constants *k, double dx[6]) {
    const double *x = m->x;
    double t1, t2;
    if (s->interface_type == INTERFACE_MODEL_EXCHANGE) {
        t1 = mode_torque(k, m->mode[0], x[4] - x[0]);
        t2 = mode_torque(k, m->mode[1], x[5] - x[1]);
    } else {
        t1 = torque(k, x[4] - x[0]);
        t2 = torque(k, x[5] - x[1]);
    }
    dx[0] = x[2];
    dx[1] = x[3];
    accelerations(k, x[1], x[2], x[3], t1, t2, &dx[2], &dx[3]);
    dx[4] = k->kv * s->r[R_u1];
    dx[5] = k->kv * s->r[R_u2];
}

static void outputs(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    const Constants k = constants(s, m);
    const double *x = m->x;
    double *r = s->r, lag1 = x[4] - x[0], lag2 = x[5] - x[1], dx[6];
    r[R_theta1] = x[0];
    r[R_theta2] = x[1];
    r[R_omega1] = x[2];
    r[R_omega2] = x[3];
    r[R_x5] = x[4];
    r[R_x6] = x[5];
    /* the torque angle (plant_fmu.dynamics.torque_angle), whatever the torque model */
    r[R_dtheta_e1] = SLIP_ANGLE * k.ktau * lag1 / k.tau_max;
    r[R_dtheta_e2] = SLIP_ANGLE * k.ktau * lag2 / k.tau_max;
    if (s->interface_type == INTERFACE_MODEL_EXCHANGE) {
        r[R_tau1] = mode_torque(&k, m->mode[0], lag1);
        r[R_tau2] = mode_torque(&k, m->mode[1], lag2);
        s->b[B_slip] = m->mode[0] != 0 || m->mode[1] != 0; /* discrete: changes at events only */
    } else {
        r[R_tau1] = torque(&k, lag1);
        r[R_tau2] = torque(&k, lag2);
        s->b[B_slip] = fabs(r[R_dtheta_e1]) > SLIP_ANGLE || fabs(r[R_dtheta_e2]) > SLIP_ANGLE; /* Fig. II.2 */
    }
    r[R_x_tip] = r[R_l1] * cos(x[0]) + r[R_l2] * cos(x[0] + x[1]); /* Eq. A.2.2, lc2 -> l2 */
    r[R_y_tip] = r[R_l1] * sin(x[0]) + r[R_l2] * sin(x[0] + x[1]);
    derivatives(s, m, &k, dx);
    r[R_der_theta1] = dx[0];
    r[R_der_theta2] = dx[1];
    r[R_der_omega1] = dx[2];
    r[R_der_omega2] = dx[3];
    r[R_der_x5] = dx[4];
    r[R_der_x6] = dx[5];
}

/* the arm at rest at theta1_0, theta2_0 with the drives aligned (zero torque), no input history */
static void initial_state(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    Constants k;
    derived(s->r, m->derived);
    m->x[0] = s->r[R_theta1_0];
    m->x[1] = s->r[R_theta2_0];
    m->x[2] = 0.0;
    m->x[3] = 0.0;
    m->x[4] = s->r[R_theta1_0];
    m->x[5] = s->r[R_theta2_0];
    m->hist_n = 0;
    k = constants(s, m);
    m->mode[0] = plateau(&k, m->x[4] - m->x[0]);
    m->mode[1] = plateau(&k, m->x[5] - m->x[1]);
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
    const Constants k = constants(s, m);
    double a[3], b[3], x[6], q;
    char text[40], text2[40];
    long n;
    (void)end;
    q = ceil(h / s->r[R_max_substep] - 1e-9); /* the 1e-9 keeps h = n max_substep at n substeps */
    if (!(q <= MAX_SUBSTEPS))
        return fmu_fail(c, "fmi2DoStep: communicationStepSize %s s needs %s RK4 substeps of max_substep = %s s, more "
                        "than 10^7: raise max_substep", fmu_format_real(text, h), fmu_format_real(text2, q),
                        fmu_format_real(text2, s->r[R_max_substep]));
    n = q < 1.0 ? 1 : (long)q;
    push_input(m, s->i[I_input_extrapolation_order], t, s->r[R_u1], s->r[R_u2]);
    input_coefficients(m, a, b);
    memcpy(x, m->x, sizeof x);
    advance(&k, x, a, b, h, n);
    if (!fmu_all_finite(x, 6))
        return fmu_fail(c, "fmi2DoStep: the arm's state is not finite after the step from t = %s s: the loop is "
                        "unstable", fmu_format_real(text, t));
    memcpy(m->x, x, sizeof x);
    outputs(c);
    return STATUS_OK;
}

/* ------------------------------------------------------------------ Model Exchange */

void model_get_states(Instance *c, double x[]) { memcpy(x, ((ModelData *)MODEL_DATA(c))->x, 6 * sizeof(double)); }

Status model_set_states(Instance *c, const double x[]) {
    memcpy(((ModelData *)MODEL_DATA(c))->x, x, 6 * sizeof(double));
    return STATUS_OK;
}

void model_get_nominals(Instance *c, double nominals[]) {
    int j;
    (void)c;
    for (j = 0; j < 6; ++j) nominals[j] = 1.0; /* rad, rad/s */
}

Status model_get_derivatives(Instance *c, double dx[]) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    const Constants k = constants(s, m);
    char text[40];
    derivatives(s, m, &k, dx);
    if (!fmu_all_finite(dx, 6))
        return fmu_fail(c, "fmi2GetDerivatives: the derivatives are not finite at t = %s s (the states diverged)",
                        fmu_format_real(text, s->time));
    return STATUS_OK;
}

void model_get_event_indicators(Instance *c, double z[]) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    const double ktau = s->r[R_ktau], tau_max = s->r[R_tau_max];
    const double t1 = ktau * (m->x[4] - m->x[0]), t2 = ktau * (m->x[5] - m->x[1]);
    z[0] = tau_max - t1; /* stepper 1 reaches +tau_max */
    z[1] = tau_max + t1; /* ... -tau_max */
    z[2] = tau_max - t2;
    z[3] = tau_max + t2;
}

/* the plateau a stepper is on just after an event: by the torque, or where it is going if at a kink */
static int next_plateau(const Constants *k, int mode, double lag, double lag_rate) {
    const double t = k->ktau * lag, near = KINK_TOLERANCE * k->tau_max;
    if (fabs(t - k->tau_max) <= near) return lag_rate > 0.0 ? 1 : (lag_rate < 0.0 ? 0 : mode);
    if (fabs(t + k->tau_max) <= near) return lag_rate < 0.0 ? -1 : (lag_rate > 0.0 ? 0 : mode);
    return plateau(k, lag);
}

Status model_event_update(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    const Constants k = constants(s, m);
    const double *x = m->x;
    int j, changed = 0;
    char text[40];
    for (j = 0; j < 2; ++j) {
        int mode = next_plateau(&k, m->mode[j], x[4 + j] - x[j], k.kv * s->r[R_u1 + j] - x[2 + j]);
        if (mode != m->mode[j]) {
            if (fmu_logging_events(c))
                fmu_log_event(c, "t = %s s: stepper %d %s (torque %s)", fmu_format_real(text, s->time), j + 1,
                              mode == 0 ? "back in its linear range" : "outside its linear range: slip",
                              mode > 0 ? "+tau_max" : (mode < 0 ? "-tau_max" : "ktau lag"));
            m->mode[j] = mode;
            changed = 1;
        }
    }
    (void)changed; /* the plateaus change the equations, not the states' values */
    return STATUS_OK;
}

void model_update_outputs(Instance *c) { outputs(c); }

int model_state_is_valid(const FmuState *s) {
    const ModelData *m = (const ModelData *)(const void *)s->model_data;
    double d[6];
    int j, order = s->i[I_input_extrapolation_order];
    derived(s->r, d);
    if (memcmp(d, m->derived, sizeof d) != 0) return 0; /* the constants belong to the state's parameters */
    if (!fmu_all_finite(m->x, 6) || m->hist_n < 0 || m->hist_n > order + 1 || m->hist_n > 3) return 0;
    for (j = 0; j < m->hist_n; ++j)
        if (!isfinite(m->hist_t[j]) || !isfinite(m->hist_u[j][0]) || !isfinite(m->hist_u[j][1])) return 0;
    for (j = 1; j < m->hist_n; ++j)
        if (!(m->hist_t[j] < m->hist_t[j - 1])) return 0;
    for (j = 0; j < 2; ++j)
        if (m->mode[j] < -1 || m->mode[j] > 1) return 0;
    return 1;
}
