/*
 * discrete_controller.c -- FMI 2.0 co-simulation FMU of a generic sampled-data controller.
 *
 * Part of planar-arm-cosim; written into an FMU by cosim/fmi/native_fmu.py, which generates the
 * companion header "discrete_controller_data.h" (the frozen design: state dimension DC_NS, GUID,
 * parameter start values printed with 17 significant digits, read-only information values).
 *
 * The controller (delta form, sample period T, sample instants t0 + j T):
 *
 *     e_k     = [y1 - theta1_eq, y2 - theta2_eq, v1 - theta1_eq, v2 - theta2_eq]   (sampled at t0 + k T)
 *     s_(k+1) = s_k + T (A s_k + B e_k)
 *     u       = C s                        (held between sample instants)
 *     s_0     = S0 e_0                     (e_0 from the inputs in initialization mode)
 *
 * A communication step must be T or T/k (k = 1 .. DC_MAX_SUBSTEPS) and must not cross a sample
 * instant. The first doStep of a sample period samples e; the doStep ending at the period's end
 * applies the update and sets u = C s_(k+1).
 *
 * Every call that returns fmi2Error logs a message (category logStatusError) and leaves the instance
 * in the error state, from which only fmi2SetFMUstate, fmi2Reset, fmi2FreeInstance, the getters (for
 * debugging), fmi2SetDebugLogging and the FMU-state functions are accepted (FMI 2.0, section 2.1.3).
 *
 * No global mutable data: any number of instances may coexist in one process. C99, no dependencies
 * beyond the C library.
 */

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "discrete_controller_data.h"

/* ------------------------------------------------------------------------------ dimensions */

#define NE 4 /* entries of e */
#define NU 2 /* outputs */
#define NS DC_NS

/* parameter vector p: theta1_eq, theta2_eq, sample_period, A (row-major), B, C, S0 */
#define P_THETA1 0
#define P_THETA2 1
#define P_T 2
#define P_A 3
#define P_B (P_A + NS * NS)
#define P_C (P_B + NS * NE)
#define P_S0 (P_C + NU * NS)
#define NP (P_S0 + NS * NE)

/* value references (= index in ModelVariables - 1) */
#define VR_V1 0
#define VR_V2 1
#define VR_Y1 2
#define VR_Y2 3
#define VR_U1 4
#define VR_U2 5
#define VR_P0 6
#define VR_INFO0 (VR_P0 + NP)
#define VR_END (VR_INFO0 + DC_N_INFO)

#define DC_MAX_SUBSTEPS 1000000
#define DC_TIME_RTOL 1e-9
#define DC_MAX_LOGGED_PROBLEMS 8

/* compile-time checks (C99: a negative array size is an error) */
typedef char dc_check_np[(DC_NP == NP) ? 1 : -1];
typedef char dc_check_ns[(NS >= 1) ? 1 : -1];
typedef char dc_check_guid[(sizeof(DC_GUID) <= 40) ? 1 : -1];

/* ------------------------------------------------------------------------------ state */

enum {
    M_INSTANTIATED = 1,
    M_INITIALIZATION = 2,
    M_STEP = 4,
    M_TERMINATED = 8,
    M_ERROR = 16
};
#define M_ANY (M_INSTANTIATED | M_INITIALIZATION | M_STEP | M_TERMINATED | M_ERROR)

#define F_HAVE_SAMPLE 1
#define F_STOP_DEFINED 2

#define STATE_MAGIC UINT64_C(0x3145544154534344) /* "DCSTATE1" little endian */
#define STATE_VERSION 1
#define INSTANCE_MAGIC UINT64_C(0x45434e4154534e49)

/*
 * Everything that defines the instance's behaviour; an FMU state is a copy, its serialisation the
 * raw bytes (native byte order: restore on the platform that saved it). Laid out without padding
 * (8 + 40 + 4 * 4 + 8 = 72 bytes, then doubles) so that serialised states are byte-deterministic.
 */
typedef struct {
    uint64_t magic;
    char guid[40];
    int32_t version;
    int32_t mode;
    int32_t ns;
    int32_t flags;
    int64_t period;    /* j: the current sample period is [t0 + j T, t0 + (j + 1) T] */
    double t0;         /* start time of fmi2SetupExperiment */
    double time;       /* last communication point (end of the last successful step) */
    double stop_time;  /* informative (not enforced) */
    double x[NE];      /* inputs v1, v2, y1, y2 */
    double e[NE];      /* e sampled at the start of the current period */
    double s[NS];      /* controller state */
    double u[NU];      /* outputs */
    double p[NP];      /* parameters */
} DcState;

typedef char dc_check_layout[(offsetof(DcState, t0) == 72) ? 1 : -1];

typedef struct {
    uint64_t magic;
    DcState st;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int log_error;
    int log_discard;
    int log_events;
} Instance;

static const char *const MODE_NAMES[] = {
    "?", "instantiated", "initializationMode", "?", "stepComplete", "?", "?", "?", "terminated",
};

static const char *mode_name(int mode) {
    if (mode == M_ERROR) return "error";
    if (mode > 0 && mode <= M_TERMINATED) return MODE_NAMES[mode];
    return "?";
}

/* ------------------------------------------------------------------------------ formatting */

/* shortest of %.15g .. %.17g that reads back to x */
static const char *fmt_real(char buf[40], double x) {
    int precision;
    for (precision = 15; precision <= 17; ++precision) {
        snprintf(buf, 40, "%.*g", precision, x);
        if (strtod(buf, NULL) == x || x != x) break;
    }
    return buf;
}

static const char *variable_name(char buf[64], fmi2ValueReference vr) {
    static const char *const fixed[] = {"v1", "v2", "y1", "y2", "u1", "u2",
                                        "theta1_eq", "theta2_eq", "sample_period"};
    unsigned long k;
    if (vr < VR_P0 + P_A) return fixed[vr];
    if (vr >= VR_END) {
        snprintf(buf, 64, "value reference %lu", (unsigned long)vr);
        return buf;
    }
    if (vr >= VR_INFO0) return DC_INFO_NAMES[vr - VR_INFO0];
    k = (unsigned long)(vr - VR_P0);
    if (k < P_B)
        snprintf(buf, 64, "A[%lu,%lu]", (k - P_A) / NS + 1, (k - P_A) % NS + 1);
    else if (k < P_C)
        snprintf(buf, 64, "B[%lu,%lu]", (k - P_B) / NE + 1, (k - P_B) % NE + 1);
    else if (k < P_S0)
        snprintf(buf, 64, "C[%lu,%lu]", (k - P_C) / NS + 1, (k - P_C) % NS + 1);
    else
        snprintf(buf, 64, "S0[%lu,%lu]", (k - P_S0) / NE + 1, (k - P_S0) % NE + 1);
    return buf;
}

/* ------------------------------------------------------------------------------ logging */

static void log_raw(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
                    fmi2Status status, const char *category, const char *format, va_list args) {
    char message[1024];
    char *p;
    if (logger == NULL) return;
    vsnprintf(message, sizeof message, format, args);
    /* loggers may treat the message as a printf format: never pass a '%' */
    for (p = message; *p; ++p)
        if (*p == '%') *p = '#';
    logger(env, name, status, category, message);
}

static void log_instantiate_error(const fmi2CallbackFunctions *functions, const char *name,
                                  const char *format, ...) {
    va_list args;
    if (functions == NULL) return;
    va_start(args, format);
    log_raw(functions->logger, functions->componentEnvironment, name, fmi2Error, "logStatusError",
            format, args);
    va_end(args);
}

static void log_error(Instance *c, const char *format, ...) {
    va_list args;
    if (!c->log_error) return;
    va_start(args, format);
    log_raw(c->logger, c->env, c->name, fmi2Error, "logStatusError", format, args);
    va_end(args);
}

static void log_event(Instance *c, const char *format, ...) {
    va_list args;
    va_start(args, format);
    log_raw(c->logger, c->env, c->name, fmi2OK, "logEvents", format, args);
    va_end(args);
}

/* log, enter the error state, return fmi2Error */
static fmi2Status fail(Instance *c, const char *format, ...) {
    va_list args;
    if (c->log_error) {
        va_start(args, format);
        log_raw(c->logger, c->env, c->name, fmi2Error, "logStatusError", format, args);
        va_end(args);
    }
    c->st.mode = M_ERROR;
    return fmi2Error;
}

static fmi2Status discard(Instance *c, const char *format, ...) {
    va_list args;
    if (c->log_discard) {
        va_start(args, format);
        log_raw(c->logger, c->env, c->name, fmi2Discard, "logStatusDiscard", format, args);
        va_end(args);
    }
    return fmi2Discard;
}

static Instance *as_instance(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (c == NULL || c->magic != INSTANCE_MAGIC) return NULL;
    return c;
}

/* 1 if the call is allowed in the current state; else logs, enters the error state, returns 0 */
static int allowed(Instance *c, const char *function, int mask) {
    char list[160];
    int bit;
    if (c->st.mode & mask) return 1;
    list[0] = '\0';
    for (bit = M_INSTANTIATED; bit <= M_ERROR; bit <<= 1) {
        if (!(mask & bit)) continue;
        if (list[0]) strncat(list, ", ", sizeof list - strlen(list) - 1);
        strncat(list, mode_name(bit), sizeof list - strlen(list) - 1);
    }
    fail(c, "%s is not allowed in state %s (allowed in: %s)", function, mode_name(c->st.mode), list);
    return 0;
}

/* ------------------------------------------------------------------------------ the controller */

static void deviations(const DcState *st, double e[NE]) {
    e[0] = st->x[2] - st->p[P_THETA1];
    e[1] = st->x[3] - st->p[P_THETA2];
    e[2] = st->x[0] - st->p[P_THETA1];
    e[3] = st->x[1] - st->p[P_THETA2];
}

static void initial_state(const DcState *st, const double e[NE], double s[NS]) {
    int i, j;
    for (i = 0; i < NS; ++i) {
        double acc = 0.0;
        for (j = 0; j < NE; ++j) acc += st->p[P_S0 + i * NE + j] * e[j];
        s[i] = acc;
    }
}

static void outputs(const DcState *st, const double s[NS], double u[NU]) {
    int i, j;
    for (i = 0; i < NU; ++i) {
        double acc = 0.0;
        for (j = 0; j < NS; ++j) acc += st->p[P_C + i * NS + j] * s[j];
        u[i] = acc;
    }
}

static int all_finite(const double *v, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* u = C S0 e(inputs): the outputs while the initial state follows the inputs; 0 on overflow */
static int update_initial_outputs(DcState *st) {
    double e[NE], s[NS], u[NU];
    deviations(st, e);
    initial_state(st, e, s);
    outputs(st, s, u);
    if (!all_finite(e, NE) || !all_finite(s, NS) || !all_finite(u, NU)) return 0;
    memcpy(st->u, u, sizeof u);
    return 1;
}

static void reset_state(DcState *st) {
    memset(st, 0, sizeof *st);
    st->magic = STATE_MAGIC;
    strncpy(st->guid, DC_GUID, sizeof st->guid - 1);
    st->version = STATE_VERSION;
    st->mode = M_INSTANTIATED;
    st->ns = NS;
    memcpy(st->p, DC_PARAMETER_START, sizeof st->p);
    st->x[0] = st->p[P_THETA1]; /* the inputs start at the equilibrium: e = 0 */
    st->x[1] = st->p[P_THETA2];
    st->x[2] = st->p[P_THETA1];
    st->x[3] = st->p[P_THETA2];
    update_initial_outputs(st);
}

static double time_tolerance(double T, double t) {
    double a = fabs(t);
    return DC_TIME_RTOL * (a > T ? a : T);
}

/* ------------------------------------------------------------------------------ FMI: common */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *c = as_instance(component);
    size_t i;
    int on = loggingOn ? 1 : 0;
    if (c == NULL) return fmi2Error;
    if (nCategories == 0) {
        c->log_error = c->log_discard = c->log_events = on;
        return fmi2OK;
    }
    if (categories == NULL)
        return fail(c, "fmi2SetDebugLogging: categories is NULL but nCategories = %lu", (unsigned long)nCategories);
    for (i = 0; i < nCategories; ++i) {
        const char *name = categories[i];
        if (name != NULL && strcmp(name, "logStatusError") == 0)
            c->log_error = on;
        else if (name != NULL && strcmp(name, "logStatusDiscard") == 0)
            c->log_discard = on;
        else if (name != NULL && strcmp(name, "logEvents") == 0)
            c->log_events = on;
        else
            return fail(c, "fmi2SetDebugLogging: unknown log category \"%s\"; the categories are logStatusError, "
                        "logStatusDiscard, logEvents", name ? name : "(NULL)");
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    size_t length;
    (void)fmuResourceLocation;
    (void)visible;
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_instantiate_error(functions, "", "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: fmuType must be fmi2CoSimulation (%d): this FMU implements "
                              "co-simulation only, got %d", (int)fmi2CoSimulation, (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, DC_GUID) != 0) {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: fmuGUID %s does not match this binary's GUID %s",
                              fmuGUID ? fmuGUID : "(NULL)", DC_GUID);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    length = strlen(instanceName);
    if (c == NULL || (c->name = (char *)malloc(length + 1)) == NULL) {
        free(c);
        log_instantiate_error(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(c->name, instanceName, length + 1);
    c->magic = INSTANCE_MAGIC;
    c->logger = functions ? functions->logger : NULL;
    c->env = functions ? functions->componentEnvironment : NULL;
    c->log_error = 1; /* errors are always reported (FMI 2.0, section 2.1.3) */
    c->log_discard = loggingOn ? 1 : 0;
    /* per-sample event messages cost a logger call each: only on request (fmi2SetDebugLogging) */
    c->log_events = 0;
    reset_state(&c->st);
    return c;
}

void fmi2FreeInstance(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return;
    c->magic = 0;
    free(c->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = as_instance(component);
    char a[40], b[40];
    (void)toleranceDefined;
    (void)tolerance;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetupExperiment", M_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime))
        return fail(c, "fmi2SetupExperiment: startTime must be finite, got %s", fmt_real(a, startTime));
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))
        return fail(c, "fmi2SetupExperiment: stopTime must be finite and >= startTime = %s s, got %s",
                    fmt_real(a, startTime), fmt_real(b, stopTime));
    c->st.t0 = startTime;
    c->st.time = startTime;
    c->st.stop_time = stopTimeDefined ? stopTime : 0.0;
    if (stopTimeDefined)
        c->st.flags |= F_STOP_DEFINED;
    else
        c->st.flags &= ~F_STOP_DEFINED;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2EnterInitializationMode", M_INSTANTIATED)) return fmi2Error;
    c->st.mode = M_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    Instance *c = as_instance(component);
    DcState *st;
    double e[NE], s[NS], u[NU];
    char a[40];
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2ExitInitializationMode", M_INITIALIZATION)) return fmi2Error;
    st = &c->st;
    if (!(isfinite(st->p[P_T]) && st->p[P_T] > 0.0))
        return fail(c, "fmi2ExitInitializationMode: sample_period must be > 0 s, got %s", fmt_real(a, st->p[P_T]));
    deviations(st, e); /* Eq.: s_0 = S0 e_0, frozen here */
    initial_state(st, e, s);
    outputs(st, s, u);
    if (!all_finite(s, NS) || !all_finite(u, NU))
        return fail(c, "fmi2ExitInitializationMode: the initial state S0 e_0 or the outputs C s_0 overflow "
                    "(inputs or parameters too large)");
    memcpy(st->s, s, sizeof s);
    memcpy(st->u, u, sizeof u);
    memset(st->e, 0, sizeof st->e);
    st->period = 0;
    st->flags &= ~F_HAVE_SAMPLE;
    st->time = st->t0;
    st->mode = M_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2Terminate", M_STEP)) return fmi2Error;
    c->st.mode = M_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    reset_state(&c->st);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------ FMI: values */

#define GETTER_MASK (M_INITIALIZATION | M_STEP | M_TERMINATED | M_ERROR)
#define SETTER_MASK (M_INSTANTIATED | M_INITIALIZATION | M_STEP)

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = as_instance(component);
    size_t i;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetReal", GETTER_MASK)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) return fail(c, "fmi2GetReal: vr or value is NULL");
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        if (r < VR_U1)
            value[i] = c->st.x[r];
        else if (r < VR_P0)
            value[i] = c->st.u[r - VR_U1];
        else if (r < VR_INFO0)
            value[i] = c->st.p[r - VR_P0];
        else if (r < VR_END)
            value[i] = DC_INFO[r - VR_INFO0];
        else
            return fail(c, "fmi2GetReal: value reference %lu does not exist (the Real variables are 0..%d)",
                        (unsigned long)r, VR_END - 1);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *c = as_instance(component);
    size_t i;
    int problems = 0;
    char name[64], a[40];
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetReal", SETTER_MASK)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) return fail(c, "fmi2SetReal: vr or value is NULL");
    /* validate everything first: a refused call changes nothing */
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        const char *problem = NULL;
        char text[256];
        if (r >= VR_END) {
            snprintf(text, sizeof text, "value reference %lu does not exist (the Real variables are 0..%d)",
                     (unsigned long)r, VR_END - 1);
            problem = text;
        } else if ((r >= VR_U1 && r < VR_P0) || r >= VR_INFO0) {
            snprintf(text, sizeof text, "%s is %s and cannot be set", variable_name(name, r),
                     r < VR_P0 ? "an output" : "a calculated parameter");
            problem = text;
        } else if (r >= VR_P0 && c->st.mode == M_STEP) {
            snprintf(text, sizeof text, "%s is a fixed parameter: it can be set only before "
                     "fmi2ExitInitializationMode", variable_name(name, r));
            problem = text;
        } else if (!isfinite(value[i])) {
            snprintf(text, sizeof text, "%s must be a finite number, got %s", variable_name(name, r),
                     fmt_real(a, value[i]));
            problem = text;
        } else if (r == VR_P0 + P_T && !(value[i] > 0.0)) {
            snprintf(text, sizeof text, "sample_period must be > 0 s, got %s s", fmt_real(a, value[i]));
            problem = text;
        }
        if (problem != NULL) {
            if (problems < DC_MAX_LOGGED_PROBLEMS) log_error(c, "fmi2SetReal: %s", problem);
            ++problems;
        }
    }
    if (problems > DC_MAX_LOGGED_PROBLEMS)
        log_error(c, "fmi2SetReal: %d more problems not shown", problems - DC_MAX_LOGGED_PROBLEMS);
    if (problems) {
        c->st.mode = M_ERROR;
        return fmi2Error;
    }
    {
        DcState backup = c->st;
        for (i = 0; i < nvr; ++i) {
            fmi2ValueReference r = vr[i];
            if (r < VR_U1)
                c->st.x[r] = value[i];
            else
                c->st.p[r - VR_P0] = value[i];
        }
        if (c->st.mode != M_STEP && !update_initial_outputs(&c->st)) {
            c->st = backup;
            return fail(c, "fmi2SetReal: with these values the initial outputs C S0 e overflow");
        }
    }
    return fmi2OK;
}

static fmi2Status no_variables(Instance *c, const char *function, const char *type, size_t nvr,
                               const fmi2ValueReference vr[], int mask) {
    if (!allowed(c, function, mask)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return fail(c, "%s: this FMU has no %s variables (value reference %lu); all its variables are Real",
                function, type, vr ? (unsigned long)vr[0] : 0UL);
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    return no_variables(c, "fmi2GetInteger", "Integer", nvr, vr, GETTER_MASK);
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    return no_variables(c, "fmi2GetBoolean", "Boolean", nvr, vr, GETTER_MASK);
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    return no_variables(c, "fmi2GetString", "String", nvr, vr, GETTER_MASK);
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    return no_variables(c, "fmi2SetInteger", "Integer", nvr, vr, SETTER_MASK);
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    return no_variables(c, "fmi2SetBoolean", "Boolean", nvr, vr, SETTER_MASK);
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    return no_variables(c, "fmi2SetString", "String", nvr, vr, SETTER_MASK);
}

/* ------------------------------------------------------------------------------ FMI: FMU state */

static int valid_state(const DcState *st) {
    return st != NULL && st->magic == STATE_MAGIC && st->version == STATE_VERSION && st->ns == NS
           && strncmp(st->guid, DC_GUID, sizeof st->guid) == 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    Instance *c = as_instance(component);
    DcState *copy;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetFMUstate", M_ANY)) return fmi2Error;
    if (FMUstate == NULL) return fail(c, "fmi2GetFMUstate: FMUstate is NULL");
    copy = (DcState *)*FMUstate;
    if (copy != NULL && !valid_state(copy))
        return fail(c, "fmi2GetFMUstate: *FMUstate is neither NULL nor a state of this FMU");
    if (copy == NULL) {
        copy = (DcState *)malloc(sizeof *copy);
        if (copy == NULL) return fail(c, "fmi2GetFMUstate: out of memory");
    }
    memcpy(copy, &c->st, sizeof *copy);
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetFMUstate", M_ANY)) return fmi2Error;
    if (!valid_state((const DcState *)FMUstate))
        return fail(c, "fmi2SetFMUstate: FMUstate is not a state of this FMU (GUID %s)", DC_GUID);
    memcpy(&c->st, FMUstate, sizeof c->st);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    Instance *c = as_instance(component);
    DcState *st;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2FreeFMUstate", M_ANY)) return fmi2Error;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    st = (DcState *)*FMUstate;
    if (!valid_state(st)) return fail(c, "fmi2FreeFMUstate: *FMUstate is not a state of this FMU");
    st->magic = 0;
    free(st);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate, size_t *size) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SerializedFMUstateSize", M_ANY)) return fmi2Error;
    if (size == NULL) return fail(c, "fmi2SerializedFMUstateSize: size is NULL");
    if (!valid_state((const DcState *)FMUstate))
        return fail(c, "fmi2SerializedFMUstateSize: FMUstate is not a state of this FMU");
    *size = sizeof(DcState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SerializeFMUstate", M_ANY)) return fmi2Error;
    if (!valid_state((const DcState *)FMUstate))
        return fail(c, "fmi2SerializeFMUstate: FMUstate is not a state of this FMU");
    if (serializedState == NULL || size < sizeof(DcState))
        return fail(c, "fmi2SerializeFMUstate: the buffer must hold %lu bytes (fmi2SerializedFMUstateSize), got %lu",
                    (unsigned long)sizeof(DcState), (unsigned long)size);
    memcpy(serializedState, FMUstate, sizeof(DcState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *c = as_instance(component);
    DcState incoming, *target;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2DeSerializeFMUstate", M_ANY)) return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL)
        return fail(c, "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL");
    if (size != sizeof(DcState))
        return fail(c, "fmi2DeSerializeFMUstate: a serialized state of this FMU has %lu bytes, got %lu",
                    (unsigned long)sizeof(DcState), (unsigned long)size);
    memcpy(&incoming, serializedState, sizeof incoming);
    if (!valid_state(&incoming))
        return fail(c, "fmi2DeSerializeFMUstate: the bytes are not a state of this FMU (GUID %s, %d states)",
                    DC_GUID, NS);
    if (!(incoming.mode == M_INSTANTIATED || incoming.mode == M_INITIALIZATION || incoming.mode == M_STEP
          || incoming.mode == M_TERMINATED || incoming.mode == M_ERROR)
        || !all_finite(incoming.x, NE) || !all_finite(incoming.e, NE) || !all_finite(incoming.s, NS)
        || !all_finite(incoming.u, NU) || !all_finite(incoming.p, NP) || !isfinite(incoming.t0)
        || !isfinite(incoming.time) || !(incoming.p[P_T] > 0.0) || incoming.period < 0)
        return fail(c, "fmi2DeSerializeFMUstate: the serialized state is corrupt");
    target = (DcState *)*FMUstate;
    if (target != NULL && !valid_state(target))
        return fail(c, "fmi2DeSerializeFMUstate: *FMUstate is neither NULL nor a state of this FMU");
    if (target == NULL) {
        target = (DcState *)malloc(sizeof *target);
        if (target == NULL) return fail(c, "fmi2DeSerializeFMUstate: out of memory");
    }
    memcpy(target, &incoming, sizeof *target);
    *FMUstate = target;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    Instance *c = as_instance(component);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    if (c == NULL) return fmi2Error;
    return fail(c, "fmi2GetDirectionalDerivative is not supported (providesDirectionalDerivative=false)");
}

/* ------------------------------------------------------------------------------ FMI: co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *c = as_instance(component);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetRealInputDerivatives", M_INSTANTIATED | M_INITIALIZATION | M_STEP)) return fmi2Error;
    return fail(c, "fmi2SetRealInputDerivatives is not supported: the inputs are sampled, not interpolated "
                "(canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *c = as_instance(component);
    size_t i;
    (void)vr;
    (void)order;
    if (c == NULL) return fmi2Error;
    if (value != NULL)
        for (i = 0; i < nvr; ++i) value[i] = 0.0;
    if (!allowed(c, "fmi2GetRealOutputDerivatives", M_STEP | M_TERMINATED | M_ERROR)) return fmi2Error;
    return fail(c, "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = as_instance(component);
    DcState *st;
    double tc = currentCommunicationPoint, h = communicationStepSize;
    double T, tol, t_start, t_next, end, tol_end, k;
    char a[40], b[40], d[40], f[40];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2DoStep", M_STEP)) return fmi2Error;
    st = &c->st;
    T = st->p[P_T];
    if (!isfinite(tc)) return fail(c, "fmi2DoStep: currentCommunicationPoint must be finite, got %s", fmt_real(a, tc));
    if (!(isfinite(h) && h > 0.0))
        return fail(c, "fmi2DoStep: communicationStepSize must be a finite number > 0 s, got %s s "
                    "(use sample_period %s s or sample_period/k)", fmt_real(a, h), fmt_real(b, T));
    tol = time_tolerance(T, tc);
    if (fabs(tc - st->time) > tol)
        return fail(c, "fmi2DoStep: currentCommunicationPoint %s s does not continue from the last communication "
                    "point %s s (use fmi2SetFMUstate to go back)", fmt_real(a, tc), fmt_real(b, st->time));
    k = floor(T / h + 0.5);
    if (!(k >= 1.0 && k <= DC_MAX_SUBSTEPS && fabs(k * h - T) <= DC_TIME_RTOL * T))
        return fail(c, "fmi2DoStep: communicationStepSize %s s does not fit sample_period %s s: use %s s or %s/k s "
                    "(k = 1, 2, ..., %d)", fmt_real(a, h), fmt_real(b, T), fmt_real(d, T), fmt_real(d, T),
                    DC_MAX_SUBSTEPS);
    if (h < 10.0 * tol)
        return fail(c, "fmi2DoStep: communicationStepSize %s s is below the time resolution of the sampling at "
                    "t = %s s (10 * 1e-9 * max(|t|, sample_period) = %s s)", fmt_real(a, h), fmt_real(b, tc),
                    fmt_real(d, 10.0 * tol));
    t_start = st->t0 + (double)st->period * T;
    t_next = st->t0 + (double)(st->period + 1) * T;
    end = tc + h;
    tol_end = time_tolerance(T, end);
    if (end > t_next + tol_end)
        return fail(c, "fmi2DoStep: the step from %s s to %s s crosses the sample instant %s s: a step must end on "
                    "or before the next sample instant (sample_period %s s, steps sample_period/k)",
                    fmt_real(a, tc), fmt_real(b, end), fmt_real(d, t_next), fmt_real(f, T));
    if (!(st->flags & F_HAVE_SAMPLE)) {
        if (fabs(tc - t_start) > tol) /* cannot happen with a consistent state */
            return fail(c, "fmi2DoStep: internal error: no sample taken in the period starting at %s s",
                        fmt_real(a, t_start));
        deviations(st, st->e); /* sample e at the period's start */
        st->flags |= F_HAVE_SAMPLE;
        if (c->log_events)
            log_event(c, "t = %s s: sampled e = [%.17g, %.17g, %.17g, %.17g]", fmt_real(a, tc), st->e[0], st->e[1],
                      st->e[2], st->e[3]);
    }
    if (fabs(end - t_next) <= tol_end) {
        double s_new[NS], u_new[NU];
        int i, j;
        for (i = 0; i < NS; ++i) { /* s_(k+1) = s_k + T (A s_k + B e_k) */
            double acc = 0.0;
            const double *row_a = st->p + P_A + i * NS;
            const double *row_b = st->p + P_B + i * NE;
            for (j = 0; j < NS; ++j) acc += row_a[j] * st->s[j];
            for (j = 0; j < NE; ++j) acc += row_b[j] * st->e[j];
            s_new[i] = st->s[i] + T * acc;
        }
        outputs(st, s_new, u_new);
        if (!all_finite(s_new, NS) || !all_finite(u_new, NU))
            return fail(c, "fmi2DoStep: the controller state overflowed at the sample instant %s s "
                        "(the closed loop diverged)", fmt_real(a, t_next));
        memcpy(st->s, s_new, sizeof s_new);
        memcpy(st->u, u_new, sizeof u_new);
        st->period += 1;
        st->flags &= ~F_HAVE_SAMPLE;
        st->time = t_next; /* snap to the sampling grid */
        if (c->log_events)
            log_event(c, "t = %s s: update, u = [%.17g, %.17g]", fmt_real(a, t_next), st->u[0], st->u[1]);
    } else {
        st->time = end;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2CancelStep", M_STEP)) return fmi2Error;
    return fail(c, "fmi2CancelStep: no fmi2DoStep is pending (every step completes synchronously, "
                "canRunAsynchronuously=false)");
}

#define STATUS_MASK (M_STEP | M_TERMINATED)

static fmi2Status status_unavailable(Instance *c, const char *function, fmi2StatusKind s) {
    static const char *const kinds[] = {"fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime",
                                        "fmi2Terminated"};
    const char *kind = ((int)s >= 0 && (int)s <= 3) ? kinds[(int)s] : "an unknown fmi2StatusKind";
    return discard(c, "%s: %s is not available (every fmi2DoStep completes synchronously and never returns "
                   "fmi2Pending or fmi2Discard)", function, kind);
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetStatus", STATUS_MASK)) return fmi2Error;
    if (value == NULL) return fail(c, "fmi2GetStatus: value is NULL");
    return status_unavailable(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetRealStatus", STATUS_MASK)) return fmi2Error;
    if (value == NULL) return fail(c, "fmi2GetRealStatus: value is NULL");
    if (s == fmi2LastSuccessfulTime) {
        *value = c->st.time;
        return fmi2OK;
    }
    return status_unavailable(c, "fmi2GetRealStatus", s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetIntegerStatus", STATUS_MASK)) return fmi2Error;
    if (value == NULL) return fail(c, "fmi2GetIntegerStatus: value is NULL");
    return status_unavailable(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetBooleanStatus", STATUS_MASK)) return fmi2Error;
    if (value == NULL) return fail(c, "fmi2GetBooleanStatus: value is NULL");
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the slave never asks to end the simulation */
        return fmi2OK;
    }
    return status_unavailable(c, "fmi2GetBooleanStatus", s);
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetStringStatus", STATUS_MASK)) return fmi2Error;
    if (value == NULL) return fail(c, "fmi2GetStringStatus: value is NULL");
    return status_unavailable(c, "fmi2GetStringStatus", s);
}
