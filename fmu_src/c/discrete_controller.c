/*
 * discrete_controller.c -- the equations of a sampled-data controller in delta form (model.h).
 *
 * Part of planar-arm-cosim (DigitalPolePlacementControllerC). model_config.h, generated from the
 * FMU's variable table, gives the slots of the inputs v1, v2, y1, y2, the outputs u1, u2 and the
 * design's constants theta1_eq, theta2_eq, sample_period and the matrices A, B, C, S0 (frozen when
 * the FMU was built: variability constant, never settable).
 *
 * With sample period T and sample instants t0 + j T (t0 from fmi2SetupExperiment):
 *
 *     e_k     = [y1 - theta1_eq, y2 - theta2_eq, v1 - theta1_eq, v2 - theta2_eq]   (sampled at t0 + k T)
 *     s_(k+1) = s_k + T (A s_k + B e_k)
 *     u       = C s                        (held between sample instants)
 *     s_0     = S0 e_0                     (e_0 from the inputs in initialization mode)
 *
 * A communication step must be T or T/k (k = 1 .. MAX_SUBSTEPS) and must not cross a sample instant.
 * The first doStep of a sample period samples e; the doStep ending at the period's end applies the
 * update and sets u = C s_(k+1).
 */

#include <math.h>
#include <string.h>

#include "model.h"

#define NE 4 /* entries of e */
#define NU 2 /* outputs */
#define NS A_ROWS
#define MAX_SUBSTEPS 1000000
#define TIME_RTOL 1e-9

typedef char check_a[(A_COLS == NS) ? 1 : -1];
typedef char check_b[(B_ROWS == NS && B_COLS == NE) ? 1 : -1];
typedef char check_c[(C_ROWS == NU && C_COLS == NS) ? 1 : -1];
typedef char check_s0[(S0_ROWS == NS && S0_COLS == NE) ? 1 : -1];

typedef struct {
    int64_t period;     /* j: the current sample period is [t0 + j T, t0 + (j + 1) T] */
    int32_t have_sample; /* e was sampled at the start of the current period */
    int32_t reserved;
    double e[NE]; /* e sampled at the start of the current period */
    double s[NS]; /* controller state */
} ModelData;

const size_t model_data_size = sizeof(ModelData);

static void deviations(const double *r, double e[NE]) {
    e[0] = r[R_y1] - r[R_theta1_eq];
    e[1] = r[R_y2] - r[R_theta2_eq];
    e[2] = r[R_v1] - r[R_theta1_eq];
    e[3] = r[R_v2] - r[R_theta2_eq];
}

static void initial_state(const double *r, const double e[NE], double s[NS]) {
    int i, j;
    for (i = 0; i < NS; ++i) {
        double acc = 0.0;
        for (j = 0; j < NE; ++j) acc += r[R_S0 + i * NE + j] * e[j];
        s[i] = acc;
    }
}

static void outputs(const double *r, const double s[NS], double u[NU]) {
    int i, j;
    for (i = 0; i < NU; ++i) {
        double acc = 0.0;
        for (j = 0; j < NS; ++j) acc += r[R_C + i * NS + j] * s[j];
        u[i] = acc;
    }
}

/* in initialization mode u = C S0 e(inputs): the initial state follows the inputs */
Status model_values_changed(Instance *c) {
    FmuState *st = fmu_state(c);
    double e[NE], s[NS], u[NU];
    deviations(st->r, e);
    initial_state(st->r, e, s);
    outputs(st->r, s, u);
    if (!fmu_all_finite(e, NE) || !fmu_all_finite(s, NS) || !fmu_all_finite(u, NU))
        return fmu_fail(c, "fmi2SetReal: with these values the initial outputs C S0 e overflow");
    st->r[R_u1] = u[0];
    st->r[R_u2] = u[1];
    return STATUS_OK;
}

Status model_exit_initialization(Instance *c) {
    FmuState *st = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    double e[NE], s[NS], u[NU];
    deviations(st->r, e); /* s_0 = S0 e_0, frozen here */
    initial_state(st->r, e, s);
    outputs(st->r, s, u);
    if (!fmu_all_finite(s, NS) || !fmu_all_finite(u, NU))
        return fmu_fail(c, "fmi2ExitInitializationMode: the initial state S0 e_0 or the outputs C s_0 overflow "
                        "(inputs too large)");
    memcpy(m->s, s, sizeof s);
    memset(m->e, 0, sizeof m->e);
    st->r[R_u1] = u[0];
    st->r[R_u2] = u[1];
    m->period = 0;
    m->have_sample = 0;
    return STATUS_OK;
}

static double time_tolerance(double T, double t) {
    double a = fabs(t);
    return TIME_RTOL * (a > T ? a : T);
}

Status model_do_step(Instance *c, double tc, double h, double *end) {
    FmuState *st = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    const double *r = st->r;
    const double T = r[R_sample_period];
    double tol = time_tolerance(T, tc), t_start, t_next, tol_end, k;
    char a[40], b[40], d[40], f[40];
    k = floor(T / h + 0.5);
    if (!(k >= 1.0 && k <= MAX_SUBSTEPS && fabs(k * h - T) <= TIME_RTOL * T))
        return fmu_fail(c, "fmi2DoStep: communicationStepSize %s s does not fit sample_period %s s: use %s s or %s/k s "
                        "(k = 1, 2, ..., %d)", fmu_format_real(a, h), fmu_format_real(b, T), fmu_format_real(d, T),
                        fmu_format_real(d, T), MAX_SUBSTEPS);
    if (h < 10.0 * tol)
        return fmu_fail(c, "fmi2DoStep: communicationStepSize %s s is below the time resolution of the sampling at "
                        "t = %s s (10 * 1e-9 * max(|t|, sample_period) = %s s)", fmu_format_real(a, h),
                        fmu_format_real(b, tc), fmu_format_real(d, 10.0 * tol));
    t_start = st->start_time + (double)m->period * T;
    t_next = st->start_time + (double)(m->period + 1) * T;
    tol_end = time_tolerance(T, *end);
    if (*end > t_next + tol_end)
        return fmu_fail(c, "fmi2DoStep: the step from %s s to %s s crosses the sample instant %s s: a step must end on "
                        "or before the next sample instant (sample_period %s s, steps sample_period/k)",
                        fmu_format_real(a, tc), fmu_format_real(b, *end), fmu_format_real(d, t_next),
                        fmu_format_real(f, T));
    if (!m->have_sample) {
        if (fabs(tc - t_start) > tol) /* cannot happen with a consistent state */
            return fmu_fail(c, "fmi2DoStep: internal error: no sample taken in the period starting at %s s",
                            fmu_format_real(a, t_start));
        deviations(r, m->e); /* sample e at the period's start */
        m->have_sample = 1;
        if (fmu_logging_events(c))
            fmu_log_event(c, "t = %s s: sampled e = [%.17g, %.17g, %.17g, %.17g]", fmu_format_real(a, tc), m->e[0],
                          m->e[1], m->e[2], m->e[3]);
    }
    if (fabs(*end - t_next) <= tol_end) {
        double s_new[NS], u_new[NU];
        int i, j;
        for (i = 0; i < NS; ++i) { /* s_(k+1) = s_k + T (A s_k + B e_k) */
            double acc = 0.0;
            const double *row_a = r + R_A + i * NS;
            const double *row_b = r + R_B + i * NE;
            for (j = 0; j < NS; ++j) acc += row_a[j] * m->s[j];
            for (j = 0; j < NE; ++j) acc += row_b[j] * m->e[j];
            s_new[i] = m->s[i] + T * acc;
        }
        outputs(r, s_new, u_new);
        if (!fmu_all_finite(s_new, NS) || !fmu_all_finite(u_new, NU))
            return fmu_fail(c, "fmi2DoStep: the controller state overflowed at the sample instant %s s "
                            "(the closed loop diverged)", fmu_format_real(a, t_next));
        memcpy(m->s, s_new, sizeof s_new);
        st->r[R_u1] = u_new[0];
        st->r[R_u2] = u_new[1];
        m->period += 1;
        m->have_sample = 0;
        *end = t_next; /* snap to the sampling grid */
        if (fmu_logging_events(c))
            fmu_log_event(c, "t = %s s: update, u = [%.17g, %.17g]", fmu_format_real(a, t_next), u_new[0], u_new[1]);
    }
    return STATUS_OK;
}

int model_state_is_valid(const FmuState *st) {
    const ModelData *m = (const ModelData *)(const void *)st->model_data;
    return m->period >= 0 && (m->have_sample == 0 || m->have_sample == 1) && fmu_all_finite(m->e, NE)
           && fmu_all_finite(m->s, NS) && st->r[R_sample_period] > 0.0;
}
