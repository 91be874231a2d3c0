/*
 * pole_placement_controller.c -- the thesis' continuous compensator (Figure I.2, Eq. IV.2.5) with its
 * design frozen, PolePlacementControllerC (model.h).
 *
 * Part of planar-arm-cosim. The same model as PolePlacementController.fmu
 * (fmu_src/pole_placement_controller.py), operation for operation, so that the two agree to roundoff:
 *
 *     u   = U [xc; y - theta_eq; v - theta_eq]           (Compensator.output_law: Fig. I.2 solved for u)
 *     xc' = Ac xc + Bc [u; y - theta_eq]                 (w = Q^-1(s)[K(s) u + H(s) y], order 4)
 *
 * The design (theta_eq, the poles, Ac, Bc, U) was computed in Python (controller_fmu.manipulator_design)
 * when the FMU was built and is constant. Over a communication step [t, t + h] the state is advanced
 * exactly (exact_hold.c, the map cached per canonical step) with
 *
 *   - y held at its value at t (input_extrapolation_order = 0) or extrapolated through its values at the
 *     last 2 or 3 communication points (1, 2);
 *   - the K(s)u path fed by the u this FMU output at t -- the first u a master read after the last
 *     doStep (in initialisation mode the last one read), else the value for the current inputs -- held
 *     or extrapolated from its own past outputs (u_path_extrapolation_order): what the plant does with u.
 *
 * The outputs react at once to inputs set at the current communication point (direct feedthrough from
 * v and y); right after a doStep, before an input is set, they use y extrapolated to t + h.
 */

#include <math.h>
#include <string.h>

#include "exact_hold.h"
#include "model.h"

#define NX 4 /* compensator states */
#define NI 4 /* its inputs: u1, u2, y1, y2 */
#define NZ (NX + 4)

typedef char check_ac[(Ac_ROWS == NX && Ac_COLS == NX) ? 1 : -1];
typedef char check_bc[(Bc_ROWS == NX && Bc_COLS == NI) ? 1 : -1];
typedef char check_u[(U_ROWS == 2 && U_COLS == NZ) ? 1 : -1];
typedef char check_hold_bounds[(NX <= HOLD_MAX_STATES && NI <= HOLD_MAX_INPUTS) ? 1 : -1];

typedef struct {
    double x[NX];
    double u_read[2]; /* the u the K(s)u path integrates next (valid if u_read_valid) */
    double y_ext[2];  /* y extrapolated to the end of the last step (valid if y_ext_valid) */
    InputHistory u_history, y_history;
    int32_t u_read_valid[2];
    int32_t y_ext_valid;
    int32_t stepped; /* a doStep since initialisation: then the first u read counts, else the last */
    int32_t fresh[2]; /* y1, y2 set since the last doStep */
    int32_t stale;    /* the outputs are not those of the current inputs */
    int32_t reserved;
    HoldMapCache maps; /* of Ac, Bc and map_order */
} ModelData;

const size_t model_data_size = sizeof(ModelData);

/* the order of the maps: one map for both input paths, so the higher of their two orders */
static int map_order(const FmuState *s) {
    int oy = s->i[I_input_extrapolation_order], ou = s->i[I_u_path_extrapolation_order];
    return oy > ou ? oy : ou;
}

static void outputs(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    double *r = s->r, z[NZ];
    const double eq1 = r[R_theta1_eq], eq2 = r[R_theta2_eq];
    const double y1 = (!m->y_ext_valid || m->fresh[0]) ? r[R_y1] : m->y_ext[0];
    const double y2 = (!m->y_ext_valid || m->fresh[1]) ? r[R_y2] : m->y_ext[1];
    int i, j;
    memcpy(z, m->x, sizeof m->x);
    z[NX] = y1 - eq1;
    z[NX + 1] = y2 - eq2;
    z[NX + 2] = r[R_v1] - eq1;
    z[NX + 3] = r[R_v2] - eq2;
    for (i = 0; i < 2; ++i) {
        double acc = 0.0;
        for (j = 0; j < NZ; ++j) acc += r[R_U + i * NZ + j] * z[j];
        r[i == 0 ? R_u1 : R_u2] = acc;
    }
}

/* the hidden state at the start (what reset_state of the Python unit does; the u read is kept) */
static void initial_state(ModelData *m) {
    memset(m->x, 0, sizeof m->x);
    memset(&m->u_history, 0, sizeof m->u_history);
    memset(&m->y_history, 0, sizeof m->y_history);
    m->y_ext_valid = 0;
    m->stepped = 0;
    m->fresh[0] = m->fresh[1] = 0;
    hold_map_cache_clear(&m->maps);
}

Status model_values_changed(Instance *c) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    initial_state(m);
    m->stale = 0;
    outputs(c);
    if (!isfinite(s->r[R_u1]) || !isfinite(s->r[R_u2]))
        return fmu_fail(c, "fmi2SetReal: with these inputs the outputs u1, u2 overflow");
    return STATUS_OK;
}

Status model_exit_initialization(Instance *c) {
    ModelData *m = (ModelData *)MODEL_DATA(c);
    initial_state(m);
    m->stale = 1;
    return STATUS_OK;
}

void model_reading_reals(Instance *c, const unsigned int vr[], size_t nvr) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    size_t k;
    int reads_u = 0;
    for (k = 0; k < nvr; ++k) reads_u |= vr[k] == VR_u1 || vr[k] == VR_u2;
    if (!reads_u) return;
    if (m->stale && (s->mode & (MODE_STEP_COMPLETE | MODE_TERMINATED))) {
        outputs(c);
        m->stale = 0;
    }
    /* after a doStep the FIRST u read is the one a Jacobi master passes to the plant; an engine that
     * reads u again after setting y reads a u the plant never receives. In initialisation the LAST. */
    for (k = 0; k < nvr; ++k) {
        int j = vr[k] == VR_u1 ? 0 : (vr[k] == VR_u2 ? 1 : -1);
        if (j < 0 || (m->stepped && m->u_read_valid[j])) continue;
        m->u_read[j] = s->r[j == 0 ? R_u1 : R_u2];
        m->u_read_valid[j] = 1;
    }
}

void model_inputs_set(Instance *c, const unsigned int vr[], size_t nvr) {
    ModelData *m = (ModelData *)MODEL_DATA(c);
    size_t k;
    for (k = 0; k < nvr; ++k) {
        if (vr[k] == VR_y1) m->fresh[0] = 1;
        if (vr[k] == VR_y2) m->fresh[1] = 1;
    }
    m->stale = 1;
}

Status model_do_step(Instance *c, double t, double h, double *end) {
    FmuState *s = fmu_state(c);
    ModelData *m = (ModelData *)MODEL_DATA(c);
    const double *r = s->r;
    const double eq1 = r[R_theta1_eq], eq2 = r[R_theta2_eq];
    double cu[6], cy[6], x[NX], ua, ub;
    const HoldMap *map;
    int nu, ny, i, k;
    char text[40];
    (void)end;
    if (m->stale && !(m->u_read_valid[0] && m->u_read_valid[1])) {
        outputs(c); /* the u for the current inputs, which no master has read yet */
        m->stale = 0;
    }
    ua = m->u_read_valid[0] ? m->u_read[0] : r[R_u1];
    ub = m->u_read_valid[1] ? m->u_read[1] : r[R_u2];
    history_push(&m->u_history, s->i[I_u_path_extrapolation_order], t, ua, ub);
    nu = history_coefficients(&m->u_history, cu);
    history_push(&m->y_history, s->i[I_input_extrapolation_order], t, r[R_y1], r[R_y2]);
    ny = history_coefficients(&m->y_history, cy);
    if (ny > 2) history_evaluate(cy, ny, h, m->y_ext);
    m->y_ext_valid = ny > 2;
    cy[0] -= eq1; /* the compensator sees y - theta_eq */
    cy[1] -= eq2;
    map = hold_map(&m->maps, NX, NI, r + R_Ac, r + R_Bc, map_order(s), h);
    if (map == NULL)
        return fmu_fail(c, "fmi2DoStep: the step map for communicationStepSize %s s is not finite",
                        fmu_format_real(text, h));
    for (i = 0; i < NX; ++i) { /* [Phi | Gamma_u | Gamma_y] [x; c_u; c_y], as the Python unit's rows */
        double acc = 0.0;
        int j;
        for (j = 0; j < NX; ++j) acc += map->phi[i * NX + j] * m->x[j];
        for (k = 0; k < nu; ++k) acc += map->gamma[((k / 2) * NX + i) * NI + k % 2] * cu[k];
        for (k = 0; k < ny; ++k) acc += map->gamma[((k / 2) * NX + i) * NI + 2 + k % 2] * cy[k];
        x[i] = acc;
    }
    if (!fmu_all_finite(x, NX) || (m->y_ext_valid && !fmu_all_finite(m->y_ext, 2)))
        return fmu_fail(c, "fmi2DoStep: the compensator state is not finite after the step from t = %s s: the loop "
                        "is unstable", fmu_format_real(text, t));
    memcpy(m->x, x, sizeof x);
    m->u_read_valid[0] = m->u_read_valid[1] = 0;
    m->stepped = 1;
    m->fresh[0] = m->fresh[1] = 0;
    m->stale = 1;
    return STATUS_OK;
}

int model_state_is_valid(const FmuState *s) {
    const ModelData *m = (const ModelData *)(const void *)s->model_data;
    int j;
    if (!fmu_all_finite(m->x, NX) || !history_is_valid(&m->u_history, s->i[I_u_path_extrapolation_order])
        || !history_is_valid(&m->y_history, s->i[I_input_extrapolation_order]))
        return 0;
    for (j = 0; j < 2; ++j) {
        if ((m->u_read_valid[j] != 0 && m->u_read_valid[j] != 1) || (m->fresh[j] != 0 && m->fresh[j] != 1)) return 0;
        if (m->u_read_valid[j] && !isfinite(m->u_read[j])) return 0;
    }
    if ((m->y_ext_valid != 0 && m->y_ext_valid != 1) || (m->stepped != 0 && m->stepped != 1)
        || (m->stale != 0 && m->stale != 1) || (m->y_ext_valid && !fmu_all_finite(m->y_ext, 2)))
        return 0;
    return hold_map_cache_is_valid(&m->maps, NX, NI, s->r + R_Ac, s->r + R_Bc, map_order(s));
}
