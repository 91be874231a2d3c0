/*
 * fmi2_functions.c -- the FMI 2.0 API of every native FMU of planar-arm-cosim, over model.h.
 *
 * The plumbing, once: the state machine of FMI 2.0 (section 2.1.3 for Co-Simulation, 3.2.1 for Model
 * Exchange), status and logging, get/set through the generated variable table, FMU states (copy,
 * serialise, deserialise with size, magic, version and GUID checks), reset and any number of
 * instances. The model's equations live in <model>.c behind model.h.
 *
 * Every call that returns fmi2Error logs why (category logStatusError) and leaves the instance in
 * the error state, from which only fmi2SetFMUstate, fmi2Reset, fmi2FreeInstance, the getters (for
 * debugging), fmi2SetDebugLogging and the FMU-state functions are accepted. A refused fmi2SetXXX
 * changes nothing. No global mutable data: any number of instances may coexist in one process.
 */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MODEL_CONFIG_TABLES /* the variable table and start values of model_config.h */
#include "model.h"

#define MAX_LOGGED_PROBLEMS 8
#define TIME_RTOL 1e-9
#define STATE_MAGIC UINT64_C(0x3145544154534d46)    /* "FMSTATE1" little endian */
#define INSTANCE_MAGIC UINT64_C(0x45434e4154534e49) /* "INSTANCE" */
#define STATE_VERSION 2u

/* bits of FmuState.flags used here (models use bits 8 and up) */
#define FLAG_STOP_DEFINED 1
#define FLAG_OUTPUTS_STALE 2 /* Model Exchange: outputs not yet computed for the current states */

#define ANY_MODE                                                                                              \
    (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_EVENT | MODE_CONTINUOUS |            \
     MODE_TERMINATED | MODE_ERROR)
#define GETTER_MODES                                                                                          \
    (MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR)
#define SETTER_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_EVENT | MODE_CONTINUOUS)
#define BEFORE_INITIALIZED (MODE_INSTANTIATED | MODE_INITIALIZATION)

typedef char check_guid_length[(sizeof(MODEL_GUID) <= 40) ? 1 : -1];
typedef char check_variables[(NUMBER_OF_VARIABLES >= 1) ? 1 : -1];

struct Instance {
    uint64_t magic;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int log_error;
    int log_discard;
    int log_events;
    size_t state_bytes;
    FmuState *s;
    FmuState *backup; /* the state before a fmi2SetXXX that the model may refuse */
};

static const char *mode_name(int mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INITIALIZATION: return "initializationMode";
    case MODE_STEP_COMPLETE: return "stepComplete";
    case MODE_EVENT: return "eventMode";
    case MODE_CONTINUOUS: return "continuousTimeMode";
    case MODE_TERMINATED: return "terminated";
    case MODE_ERROR: return "error";
    default: return "?";
    }
}

static const char *const KIND_TEXT[] = {"an input", "a parameter", "a constant", "an output",
                                        "a calculated parameter", "a local variable"};
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

/* ------------------------------------------------------------------------------ formatting, logging */

const char *fmu_format_real(char buf[40], double x) {
    int precision;
    for (precision = 15; precision <= 17; ++precision) {
        snprintf(buf, 40, "%.*g", precision, x);
        if (x != x || strtod(buf, NULL) == x) break;
    }
    return buf;
}

int fmu_all_finite(const double *v, int n) {
    int k;
    for (k = 0; k < n; ++k)
        if (!isfinite(v[k])) return 0;
    return 1;
}

static void log_raw(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name, fmi2Status status,
                    const char *category, const char *format, va_list args) {
    char message[1024];
    char *p;
    if (logger == NULL) return;
    vsnprintf(message, sizeof message, format, args);
    /* loggers may treat the message as a printf format: never pass a '%' */
    for (p = message; *p; ++p)
        if (*p == '%') *p = '#';
    logger(env, name, status, category, message);
}

static void log_instantiate_error(const fmi2CallbackFunctions *functions, const char *name, const char *format,
                                  ...) {
    va_list args;
    if (functions == NULL) return;
    va_start(args, format);
    log_raw(functions->logger, functions->componentEnvironment, name, fmi2Error, "logStatusError", format, args);
    va_end(args);
}

static void log_error(Instance *c, const char *format, ...) {
    va_list args;
    if (!c->log_error) return;
    va_start(args, format);
    log_raw(c->logger, c->env, c->name, fmi2Error, "logStatusError", format, args);
    va_end(args);
}

Status fmu_fail(Instance *c, const char *format, ...) {
    va_list args;
    if (c->log_error) {
        va_start(args, format);
        log_raw(c->logger, c->env, c->name, fmi2Error, "logStatusError", format, args);
        va_end(args);
    }
    c->s->mode = MODE_ERROR;
    return STATUS_ERROR;
}

static fmi2Status fail(Instance *c, const char *format, ...) {
    va_list args;
    if (c->log_error) {
        va_start(args, format);
        log_raw(c->logger, c->env, c->name, fmi2Error, "logStatusError", format, args);
        va_end(args);
    }
    c->s->mode = MODE_ERROR;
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

int fmu_logging_events(const Instance *c) { return c->log_events; }

void fmu_log_event(Instance *c, const char *format, ...) {
    va_list args;
    if (!c->log_events) return;
    va_start(args, format);
    log_raw(c->logger, c->env, c->name, fmi2OK, "logEvents", format, args);
    va_end(args);
}

FmuState *fmu_state(Instance *c) { return c->s; }

static Instance *as_instance(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (c == NULL || c->magic != INSTANCE_MAGIC) return NULL;
    return c;
}

/* 1 if the call is allowed in the current mode; else logs, enters the error state, returns 0 */
static int allowed(Instance *c, const char *function, int mask) {
    char list[200];
    int bit;
    if (c->s->mode & mask) return 1;
    list[0] = '\0';
    for (bit = MODE_INSTANTIATED; bit <= MODE_ERROR; bit <<= 1) {
        if (!(mask & bit)) continue;
        if (list[0]) strncat(list, ", ", sizeof list - strlen(list) - 1);
        strncat(list, mode_name(bit), sizeof list - strlen(list) - 1);
    }
    fail(c, "%s is not allowed in state %s (allowed in: %s)", function, mode_name(c->s->mode), list);
    return 0;
}

static fmi2Status status_of(Status s) { return (fmi2Status)s; }

/* ------------------------------------------------------------------------------ state */

static void set_start_values(FmuState *s) {
    memcpy(s->r, REAL_START, sizeof s->r); /* the tables have ARRAY_SIZE(n) entries, as the state */
    memcpy(s->i, INTEGER_START, sizeof s->i);
    memcpy(s->b, BOOLEAN_START, sizeof s->b);
}

static size_t state_bytes(void) {
    size_t data = (model_data_size + sizeof(double) - 1) / sizeof(double) * sizeof(double);
    return sizeof(FmuState) + data;
}

static Status reset_state(Instance *c, int interface_type) {
    FmuState *s = c->s;
    memset(s, 0, c->state_bytes);
    s->magic = STATE_MAGIC;
    memcpy(s->guid, MODEL_GUID, sizeof s->guid); /* 40 bytes, NUL-padded (model_config_values.c) */
    s->version = STATE_VERSION;
    s->bytes = (uint32_t)c->state_bytes;
    s->mode = MODE_INSTANTIATED;
    s->interface_type = interface_type;
    set_start_values(s);
    return model_values_changed(c);
}

static double time_tolerance(double t) {
    double a = fabs(t);
    return TIME_RTOL * (a > MODEL_TIME_SCALE ? a : MODEL_TIME_SCALE);
}

/* ------------------------------------------------------------------------------ common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *c = as_instance(component);
    size_t k;
    int on = loggingOn ? 1 : 0;
    if (c == NULL) return fmi2Error;
    if (nCategories == 0) {
        c->log_error = c->log_discard = c->log_events = on;
        return fmi2OK;
    }
    if (categories == NULL)
        return fail(c, "fmi2SetDebugLogging: categories is NULL but nCategories = %lu", (unsigned long)nCategories);
    for (k = 0; k < nCategories; ++k) {
        const char *name = categories[k];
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
    size_t length, bytes = state_bytes();
    (void)fmuResourceLocation;
    (void)visible;
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_instantiate_error(functions, "", "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (!((fmuType == fmi2CoSimulation && MODEL_CO_SIMULATION) || (fmuType == fmi2ModelExchange && MODEL_EXCHANGE))) {
        log_instantiate_error(functions, instanceName,
                              "fmi2Instantiate: fmuType %d is not implemented by this FMU (%s)", (int)fmuType,
                              MODEL_EXCHANGE ? (MODEL_CO_SIMULATION ? "fmi2ModelExchange (0), fmi2CoSimulation (1)"
                                                                    : "fmi2ModelExchange (0) only")
                                             : "fmuType must be fmi2CoSimulation (1): this FMU implements "
                                               "co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_instantiate_error(functions, instanceName, "fmi2Instantiate: fmuGUID %s does not match this binary's GUID %s",
                              fmuGUID ? fmuGUID : "(NULL)", MODEL_GUID);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof *c);
    length = strlen(instanceName);
    if (c == NULL || (c->name = (char *)malloc(length + 1)) == NULL || (c->s = (FmuState *)calloc(1, bytes)) == NULL
        || (c->backup = (FmuState *)calloc(1, bytes)) == NULL) {
        if (c != NULL) {
            free(c->s);
            free(c->name);
        }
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
    c->log_events = 0; /* per-event messages cost a logger call each: only on request (fmi2SetDebugLogging) */
    c->state_bytes = bytes;
    if (reset_state(c, fmuType == fmi2CoSimulation ? INTERFACE_CO_SIMULATION : INTERFACE_MODEL_EXCHANGE)
        != STATUS_OK) {
        fmi2FreeInstance(c); /* the start values of the variable table are refused: a build error */
        return NULL;
    }
    return c;
}

void fmi2FreeInstance(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return;
    c->magic = 0;
    free(c->backup);
    free(c->s);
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
    if (!allowed(c, "fmi2SetupExperiment", MODE_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime))
        return fail(c, "fmi2SetupExperiment: startTime must be finite, got %s", fmu_format_real(a, startTime));
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime))
        return fail(c, "fmi2SetupExperiment: stopTime must be finite and >= startTime = %s s, got %s",
                    fmu_format_real(a, startTime), fmu_format_real(b, stopTime));
    c->s->start_time = startTime;
    c->s->time = startTime;
    c->s->stop_time = stopTimeDefined ? stopTime : 0.0;
    if (stopTimeDefined)
        c->s->flags |= FLAG_STOP_DEFINED;
    else
        c->s->flags &= ~FLAG_STOP_DEFINED;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2EnterInitializationMode", MODE_INSTANTIATED)) return fmi2Error;
    c->s->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    Instance *c = as_instance(component);
    Status status;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2ExitInitializationMode", MODE_INITIALIZATION)) return fmi2Error;
    c->s->time = c->s->start_time;
    status = model_exit_initialization(c);
    if (status > STATUS_WARNING) return status_of(status);
    c->s->mode = c->s->interface_type == INTERFACE_CO_SIMULATION ? MODE_STEP_COMPLETE : MODE_EVENT;
    return status_of(status);
}

fmi2Status fmi2Terminate(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2Terminate", MODE_STEP_COMPLETE | MODE_EVENT | MODE_CONTINUOUS)) return fmi2Error;
    c->s->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    return status_of(reset_state(c, c->s->interface_type));
}

/* ------------------------------------------------------------------------------ values */

/* the problem with setting variable vr (of the given type) to value, or NULL; text is the buffer */
static const char *set_problem(Instance *c, fmi2ValueReference vr, int type, double value, char text[320]) {
    const VariableInfo *v;
    char a[40], b[40];
    const char *unit;
    if (vr >= NUMBER_OF_VARIABLES || MODEL_VARIABLES[vr].type != type) {
        snprintf(text, 320, "value reference %lu is not a %s variable of this FMU", (unsigned long)vr,
                 TYPE_NAMES[type]);
        return text;
    }
    v = &MODEL_VARIABLES[vr];
    unit = v->unit[0] ? v->unit : NULL;
    switch (v->kind) {
    case KIND_INPUT:
        break;
    case KIND_PARAMETER:
        if (!(c->s->mode & BEFORE_INITIALIZED)) {
            snprintf(text, 320, "%s is a fixed parameter: it can be set only before fmi2ExitInitializationMode",
                     v->name);
            return text;
        }
        break;
    case KIND_CONSTANT: {
        double current = type == TYPE_REAL ? c->s->r[v->slot] : (double)(type == TYPE_INTEGER ? c->s->i[v->slot]
                                                                                                : c->s->b[v->slot]);
        snprintf(text, 320, "%s is a constant of this FMU: its value is %s%s%s, frozen when the FMU was built, and "
                 "cannot be changed (got %s%s%s)", v->name, fmu_format_real(a, current), unit ? " " : "",
                 unit ? unit : "", fmu_format_real(b, value), unit ? " " : "", unit ? unit : "");
        return text;
    }
    default:
        snprintf(text, 320, "%s is %s and cannot be set", v->name, KIND_TEXT[v->kind]);
        return text;
    }
    if (!isfinite(value)) {
        snprintf(text, 320, "%s must be a finite number, got %s", v->name, fmu_format_real(a, value));
        return text;
    }
    if (v->bounds) {
        int low = (v->bounds & BOUND_LOWER) != 0, high = (v->bounds & BOUND_UPPER) != 0;
        int low_strict = (v->bounds & BOUND_LOWER_STRICT) != 0, high_strict = (v->bounds & BOUND_UPPER_STRICT) != 0;
        int bad = (low && (low_strict ? !(value > v->lower) : !(value >= v->lower)))
                  || (high && (high_strict ? !(value < v->upper) : !(value <= v->upper)));
        if (bad) {
            char range[120];
            if (low && high)
                snprintf(range, sizeof range, "in %s%s, %s%s", low_strict ? "(" : "[", fmu_format_real(a, v->lower),
                         fmu_format_real(b, v->upper), high_strict ? ")" : "]");
            else if (low)
                snprintf(range, sizeof range, "%s %s", low_strict ? ">" : ">=", fmu_format_real(a, v->lower));
            else
                snprintf(range, sizeof range, "%s %s", high_strict ? "<" : "<=", fmu_format_real(a, v->upper));
            snprintf(text, 320, "%s must be a %s %s%s%s%s, got %s", v->name,
                     type == TYPE_REAL ? "finite number" : "whole number", range, unit ? " [" : "", unit ? unit : "",
                     unit ? "]" : "", fmu_format_real(b, value));
            return text;
        }
    }
    return NULL;
}

/* validate every value of a fmi2SetXXX call; log and enter the error state if one is bad */
static int refused(Instance *c, const char *function, const fmi2ValueReference vr[], size_t nvr, int type,
                   const fmi2Real *reals, const fmi2Integer *integers, const fmi2Boolean *booleans) {
    size_t k;
    int problems = 0;
    char text[320];
    for (k = 0; k < nvr; ++k) {
        double value = type == TYPE_REAL ? reals[k] : (double)(type == TYPE_INTEGER ? integers[k] : booleans[k]);
        const char *problem = set_problem(c, vr[k], type, value, text);
        if (problem != NULL) {
            if (problems < MAX_LOGGED_PROBLEMS) log_error(c, "%s: %s", function, problem);
            ++problems;
        }
    }
    if (problems > MAX_LOGGED_PROBLEMS)
        log_error(c, "%s: %d more problems not shown", function, problems - MAX_LOGGED_PROBLEMS);
    if (problems) c->s->mode = MODE_ERROR;
    return problems;
}

/* after values were stored: let the model see them (before initialisation ends), or mark ME outputs stale */
static fmi2Status values_changed(Instance *c) {
    if (c->s->mode & BEFORE_INITIALIZED) {
        if (model_values_changed(c) != STATUS_OK) {
            memcpy(c->s, c->backup, c->state_bytes);
            c->s->mode = MODE_ERROR;
            return fmi2Error;
        }
    } else if (c->s->mode & (MODE_EVENT | MODE_CONTINUOUS)) {
        c->s->flags |= FLAG_OUTPUTS_STALE;
    }
    return fmi2OK;
}

static void refresh_outputs(Instance *c) {
#if MODEL_EXCHANGE
    if (c->s->flags & FLAG_OUTPUTS_STALE) {
        c->s->flags &= ~FLAG_OUTPUTS_STALE;
        model_update_outputs(c);
    }
#else
    (void)c;
#endif
}

fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = as_instance(component);
    size_t k;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetReal", GETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) return fail(c, "fmi2GetReal: vr or value is NULL");
    refresh_outputs(c);
#if MODEL_OBSERVES_READS
    for (k = 0; k < nvr; ++k) /* every reference checked before the model sees the read */
        if (vr[k] >= NUMBER_OF_VARIABLES || MODEL_VARIABLES[vr[k]].type != TYPE_REAL)
            return fail(c, "fmi2GetReal: value reference %lu is not a Real variable of this FMU",
                        (unsigned long)vr[k]);
    model_reading_reals(c, vr, nvr);
#endif
    for (k = 0; k < nvr; ++k) {
        fmi2ValueReference r = vr[k];
        if (r >= NUMBER_OF_VARIABLES || MODEL_VARIABLES[r].type != TYPE_REAL)
            return fail(c, "fmi2GetReal: value reference %lu is not a Real variable of this FMU", (unsigned long)r);
        value[k] = c->s->r[MODEL_VARIABLES[r].slot];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *c = as_instance(component);
    size_t k;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetReal", SETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) return fail(c, "fmi2SetReal: vr or value is NULL");
    if (c->s->mode == MODE_STEP_COMPLETE) { /* the hot path of a co-simulation step: inputs only */
        for (k = 0; k < nvr; ++k) {
            fmi2ValueReference r = vr[k];
            if (r >= NUMBER_OF_VARIABLES || MODEL_VARIABLES[r].type != TYPE_REAL
                || MODEL_VARIABLES[r].kind != KIND_INPUT || !isfinite(value[k]))
                break;
        }
        if (k == nvr) {
            for (k = 0; k < nvr; ++k) c->s->r[MODEL_VARIABLES[vr[k]].slot] = value[k];
#if MODEL_OBSERVES_INPUTS
            model_inputs_set(c, vr, nvr);
#endif
            return fmi2OK;
        }
    }
    if (refused(c, "fmi2SetReal", vr, nvr, TYPE_REAL, value, NULL, NULL)) return fmi2Error;
    if (c->s->mode & BEFORE_INITIALIZED) memcpy(c->backup, c->s, c->state_bytes);
    for (k = 0; k < nvr; ++k) c->s->r[MODEL_VARIABLES[vr[k]].slot] = value[k];
#if MODEL_OBSERVES_INPUTS
    if (c->s->mode == MODE_STEP_COMPLETE) model_inputs_set(c, vr, nvr);
#endif
    return values_changed(c);
}

static fmi2Status no_variables(Instance *c, const char *function, const char *type, size_t nvr,
                               const fmi2ValueReference vr[]) {
    return fail(c, "%s: this FMU has no %s variables (value reference %lu)", function, type,
                (nvr > 0 && vr != NULL) ? (unsigned long)vr[0] : 0UL);
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *c = as_instance(component);
    size_t k;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetInteger", GETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (NUMBER_OF_INTEGERS == 0) return no_variables(c, "fmi2GetInteger", "Integer", nvr, vr);
    if (vr == NULL || value == NULL) return fail(c, "fmi2GetInteger: vr or value is NULL");
    for (k = 0; k < nvr; ++k) {
        if (vr[k] >= NUMBER_OF_VARIABLES || MODEL_VARIABLES[vr[k]].type != TYPE_INTEGER)
            return fail(c, "fmi2GetInteger: value reference %lu is not an Integer variable of this FMU",
                        (unsigned long)vr[k]);
        value[k] = c->s->i[MODEL_VARIABLES[vr[k]].slot];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *c = as_instance(component);
    size_t k;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetInteger", SETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (NUMBER_OF_INTEGERS == 0) return no_variables(c, "fmi2SetInteger", "Integer", nvr, vr);
    if (vr == NULL || value == NULL) return fail(c, "fmi2SetInteger: vr or value is NULL");
    if (refused(c, "fmi2SetInteger", vr, nvr, TYPE_INTEGER, NULL, value, NULL)) return fmi2Error;
    if (c->s->mode & BEFORE_INITIALIZED) memcpy(c->backup, c->s, c->state_bytes);
    for (k = 0; k < nvr; ++k) c->s->i[MODEL_VARIABLES[vr[k]].slot] = value[k];
    return values_changed(c);
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *c = as_instance(component);
    size_t k;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetBoolean", GETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (NUMBER_OF_BOOLEANS == 0) return no_variables(c, "fmi2GetBoolean", "Boolean", nvr, vr);
    if (vr == NULL || value == NULL) return fail(c, "fmi2GetBoolean: vr or value is NULL");
    refresh_outputs(c);
    for (k = 0; k < nvr; ++k) {
        if (vr[k] >= NUMBER_OF_VARIABLES || MODEL_VARIABLES[vr[k]].type != TYPE_BOOLEAN)
            return fail(c, "fmi2GetBoolean: value reference %lu is not a Boolean variable of this FMU",
                        (unsigned long)vr[k]);
        value[k] = c->s->b[MODEL_VARIABLES[vr[k]].slot] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *c = as_instance(component);
    size_t k;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetBoolean", SETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (NUMBER_OF_BOOLEANS == 0) return no_variables(c, "fmi2SetBoolean", "Boolean", nvr, vr);
    if (vr == NULL || value == NULL) return fail(c, "fmi2SetBoolean: vr or value is NULL");
    if (refused(c, "fmi2SetBoolean", vr, nvr, TYPE_BOOLEAN, NULL, NULL, value)) return fmi2Error;
    if (c->s->mode & BEFORE_INITIALIZED) memcpy(c->backup, c->s, c->state_bytes);
    for (k = 0; k < nvr; ++k) c->s->b[MODEL_VARIABLES[vr[k]].slot] = value[k] ? 1 : 0;
    return values_changed(c);
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetString", GETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return no_variables(c, "fmi2GetString", "String", nvr, vr);
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *c = as_instance(component);
    (void)value;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetString", SETTER_MODES)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    return no_variables(c, "fmi2SetString", "String", nvr, vr);
}

/* ------------------------------------------------------------------------------ FMU states */

static int valid_header(const FmuState *s, size_t bytes) {
    return s != NULL && s->magic == STATE_MAGIC && s->version == STATE_VERSION && s->bytes == bytes
           && strncmp(s->guid, MODEL_GUID, sizeof s->guid) == 0;
}

/* a deserialised state: header, mode, finite values, integers and booleans in range, the model's data */
static int valid_content(const FmuState *s) {
    int k;
    const int modes = ANY_MODE;
    if (!(s->mode > 0 && (s->mode & modes) == s->mode && (s->mode & (s->mode - 1)) == 0)) return 0;
    if (!(s->interface_type == INTERFACE_CO_SIMULATION ? MODEL_CO_SIMULATION
                                                        : (s->interface_type == INTERFACE_MODEL_EXCHANGE
                                                           && MODEL_EXCHANGE)))
        return 0;
    if (!isfinite(s->start_time) || !isfinite(s->time) || !isfinite(s->stop_time)) return 0;
    if (!fmu_all_finite(s->r, NUMBER_OF_REALS)) return 0;
    for (k = 0; k < NUMBER_OF_VARIABLES; ++k) {
        const VariableInfo *v = &MODEL_VARIABLES[k];
        double value;
        if (v->type == TYPE_BOOLEAN) {
            if (s->b[v->slot] != 0 && s->b[v->slot] != 1) return 0;
            continue;
        }
        value = v->type == TYPE_REAL ? s->r[v->slot] : (double)s->i[v->slot];
        if (v->kind == KIND_CONSTANT) {
            if (v->type == TYPE_REAL ? memcmp(&s->r[v->slot], &REAL_START[v->slot], sizeof(double)) != 0
                                     : s->i[v->slot] != INTEGER_START[v->slot])
                return 0;
            continue;
        }
        if (v->kind != KIND_INPUT && v->kind != KIND_PARAMETER) continue;
        if ((v->bounds & BOUND_LOWER)
            && ((v->bounds & BOUND_LOWER_STRICT) ? !(value > v->lower) : !(value >= v->lower)))
            return 0;
        if ((v->bounds & BOUND_UPPER)
            && ((v->bounds & BOUND_UPPER_STRICT) ? !(value < v->upper) : !(value <= v->upper)))
            return 0;
    }
    return model_state_is_valid(s);
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    Instance *c = as_instance(component);
    FmuState *copy;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2GetFMUstate", ANY_MODE)) return fmi2Error;
    if (FMUstate == NULL) return fail(c, "fmi2GetFMUstate: FMUstate is NULL");
    copy = (FmuState *)*FMUstate;
    if (copy != NULL && !valid_header(copy, c->state_bytes))
        return fail(c, "fmi2GetFMUstate: *FMUstate is neither NULL nor a state of this FMU");
    if (copy == NULL) {
        copy = (FmuState *)malloc(c->state_bytes);
        if (copy == NULL) return fail(c, "fmi2GetFMUstate: out of memory");
    }
    memcpy(copy, c->s, c->state_bytes);
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate) {
    Instance *c = as_instance(component);
    const FmuState *s = (const FmuState *)FMUstate;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetFMUstate", ANY_MODE)) return fmi2Error;
    if (!valid_header(s, c->state_bytes))
        return fail(c, "fmi2SetFMUstate: FMUstate is not a state of this FMU (GUID %s)", MODEL_GUID);
    if (s->interface_type != c->s->interface_type)
        return fail(c, "fmi2SetFMUstate: the state is of a %s instance, this one is %s",
                    s->interface_type == INTERFACE_CO_SIMULATION ? "co-simulation" : "model-exchange",
                    c->s->interface_type == INTERFACE_CO_SIMULATION ? "co-simulation" : "model-exchange");
    memcpy(c->s, s, c->state_bytes);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    Instance *c = as_instance(component);
    FmuState *s;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2FreeFMUstate", ANY_MODE)) return fmi2Error;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    s = (FmuState *)*FMUstate;
    if (!valid_header(s, c->state_bytes)) return fail(c, "fmi2FreeFMUstate: *FMUstate is not a state of this FMU");
    s->magic = 0;
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate, size_t *size) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SerializedFMUstateSize", ANY_MODE)) return fmi2Error;
    if (size == NULL) return fail(c, "fmi2SerializedFMUstateSize: size is NULL");
    if (!valid_header((const FmuState *)FMUstate, c->state_bytes))
        return fail(c, "fmi2SerializedFMUstateSize: FMUstate is not a state of this FMU");
    *size = c->state_bytes;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SerializeFMUstate", ANY_MODE)) return fmi2Error;
    if (!valid_header((const FmuState *)FMUstate, c->state_bytes))
        return fail(c, "fmi2SerializeFMUstate: FMUstate is not a state of this FMU");
    if (serializedState == NULL || size < c->state_bytes)
        return fail(c, "fmi2SerializeFMUstate: the buffer must hold %lu bytes (fmi2SerializedFMUstateSize), got %lu",
                    (unsigned long)c->state_bytes, (unsigned long)size);
    memcpy(serializedState, FMUstate, c->state_bytes);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *c = as_instance(component);
    FmuState *incoming, *target;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2DeSerializeFMUstate", ANY_MODE)) return fmi2Error;
    if (serializedState == NULL || FMUstate == NULL)
        return fail(c, "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL");
    if (size != c->state_bytes)
        return fail(c, "fmi2DeSerializeFMUstate: a serialized state of this FMU has %lu bytes, got %lu",
                    (unsigned long)c->state_bytes, (unsigned long)size);
    target = (FmuState *)*FMUstate;
    if (target != NULL && !valid_header(target, c->state_bytes))
        return fail(c, "fmi2DeSerializeFMUstate: *FMUstate is neither NULL nor a state of this FMU");
    incoming = (FmuState *)malloc(c->state_bytes);
    if (incoming == NULL) return fail(c, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(incoming, serializedState, c->state_bytes); /* aligned copy of the caller's bytes */
    if (!valid_header(incoming, c->state_bytes)) {
        free(incoming);
        return fail(c, "fmi2DeSerializeFMUstate: the bytes are not a state of this FMU (GUID %s, version %u)",
                    MODEL_GUID, STATE_VERSION);
    }
    if (!valid_content(incoming)) {
        free(incoming);
        return fail(c, "fmi2DeSerializeFMUstate: the serialized state is corrupt (a value out of range, not finite, "
                    "or a mode that does not exist)");
    }
    if (target != NULL) {
        memcpy(target, incoming, c->state_bytes);
        free(incoming);
        incoming = target;
    }
    *FMUstate = incoming;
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

/* ------------------------------------------------------------------------------ Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *c = as_instance(component);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2SetRealInputDerivatives", MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE))
        return fmi2Error;
    return fail(c, "fmi2SetRealInputDerivatives is not supported: the FMU holds or extrapolates its inputs itself "
                "(canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *c = as_instance(component);
    size_t k;
    (void)vr;
    (void)order;
    if (c == NULL) return fmi2Error;
    if (value != NULL)
        for (k = 0; k < nvr; ++k) value[k] = 0.0;
    if (!allowed(c, "fmi2GetRealOutputDerivatives", MODE_STEP_COMPLETE | MODE_TERMINATED | MODE_ERROR))
        return fmi2Error;
    return fail(c, "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = as_instance(component);
    double tc = currentCommunicationPoint, h = communicationStepSize, end;
    char a[40], b[40];
    Status status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
    if (c->s->mode != MODE_STEP_COMPLETE && !allowed(c, "fmi2DoStep", MODE_STEP_COMPLETE)) return fmi2Error;
    if (!isfinite(tc))
        return fail(c, "fmi2DoStep: currentCommunicationPoint must be finite, got %s", fmu_format_real(a, tc));
    if (!(isfinite(h) && h > 0.0))
        return fail(c, "fmi2DoStep: communicationStepSize must be a finite number > 0 s, got %s s",
                    fmu_format_real(a, h));
    if (fabs(tc - c->s->time) > time_tolerance(tc))
        return fail(c, "fmi2DoStep: currentCommunicationPoint %s s does not continue from the last communication "
                    "point %s s (use fmi2SetFMUstate to go back)", fmu_format_real(a, tc),
                    fmu_format_real(b, c->s->time));
    end = tc + h;
    status = model_do_step(c, tc, h, &end);
    if (status > STATUS_WARNING) return status_of(status);
    c->s->time = end;
    return status_of(status);
}

fmi2Status fmi2CancelStep(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    if (!allowed(c, "fmi2CancelStep", MODE_STEP_COMPLETE)) return fmi2Error;
    return fail(c, "fmi2CancelStep: no fmi2DoStep is pending (every step completes synchronously, "
                "canRunAsynchronuously=false)");
}

#define STATUS_MODES (MODE_STEP_COMPLETE | MODE_TERMINATED)

static fmi2Status status_unavailable(Instance *c, const char *function, fmi2StatusKind s) {
    static const char *const kinds[] = {"fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime",
                                        "fmi2Terminated"};
    const char *kind = ((int)s >= 0 && (int)s <= 3) ? kinds[(int)s] : "an unknown fmi2StatusKind";
    return discard(c, "%s: %s is not available (every fmi2DoStep completes synchronously and never returns "
                   "fmi2Pending or fmi2Discard)", function, kind);
}

/* the instance of an fmi2Get*Status call, or NULL (logged, fmi2Error) if it may not be made */
static Instance *status_instance(fmi2Component component, const char *function, const void *value) {
    Instance *c = as_instance(component);
    if (c == NULL || !allowed(c, function, STATUS_MODES)) return NULL;
    if (value == NULL) {
        fail(c, "%s: value is NULL", function);
        return NULL;
    }
    return c;
}

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value) {
    Instance *c = status_instance(component, "fmi2GetStatus", value);
    if (c == NULL) return fmi2Error;
    return status_unavailable(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = status_instance(component, "fmi2GetRealStatus", value);
    if (c == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = c->s->time;
        return fmi2OK;
    }
    return status_unavailable(c, "fmi2GetRealStatus", s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *c = status_instance(component, "fmi2GetIntegerStatus", value);
    if (c == NULL) return fmi2Error;
    return status_unavailable(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = status_instance(component, "fmi2GetBooleanStatus", value);
    if (c == NULL) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False; /* the slave never asks to end the simulation */
        return fmi2OK;
    }
    return status_unavailable(c, "fmi2GetBooleanStatus", s);
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value) {
    Instance *c = status_instance(component, "fmi2GetStringStatus", value);
    if (c == NULL) return fmi2Error;
    return status_unavailable(c, "fmi2GetStringStatus", s);
}

/* ------------------------------------------------------------------------------ Model Exchange */

#define ME_ONLY(c, function)                                                                                  \
    do {                                                                                                      \
        if (!MODEL_EXCHANGE || (c)->s->interface_type != INTERFACE_MODEL_EXCHANGE)                            \
            return fail((c), "%s: this instance is not a model-exchange instance", function);                  \
    } while (0)

fmi2Status fmi2EnterEventMode(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2EnterEventMode");
    if (!allowed(c, "fmi2EnterEventMode", MODE_EVENT | MODE_CONTINUOUS)) return fmi2Error;
    c->s->mode = MODE_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component component, fmi2EventInfo *eventInfo) {
    Instance *c = as_instance(component);
    Status status = STATUS_OK;
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2NewDiscreteStates");
    if (!allowed(c, "fmi2NewDiscreteStates", MODE_EVENT)) return fmi2Error;
    if (eventInfo == NULL) return fail(c, "fmi2NewDiscreteStates: eventInfo is NULL");
    c->s->event_flags = 0;
#if MODEL_EXCHANGE
    status = model_event_update(c);
    if (status > STATUS_WARNING) return status_of(status);
    c->s->flags |= FLAG_OUTPUTS_STALE;
#endif
    eventInfo->newDiscreteStatesNeeded = (c->s->event_flags & EVENT_NEW_DISCRETE_STATES_NEEDED) ? fmi2True : fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = (c->s->event_flags & EVENT_STATES_CHANGED) ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return status_of(status);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component component) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2EnterContinuousTimeMode");
    if (!allowed(c, "fmi2EnterContinuousTimeMode", MODE_EVENT)) return fmi2Error;
    c->s->mode = MODE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component component, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    Instance *c = as_instance(component);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2CompletedIntegratorStep");
    if (!allowed(c, "fmi2CompletedIntegratorStep", MODE_CONTINUOUS)) return fmi2Error;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return fail(c, "fmi2CompletedIntegratorStep: enterEventMode or terminateSimulation is NULL");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component component, fmi2Real time) {
    Instance *c = as_instance(component);
    char a[40];
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2SetTime");
    if (!allowed(c, "fmi2SetTime", MODE_EVENT | MODE_CONTINUOUS)) return fmi2Error;
    if (!isfinite(time)) return fail(c, "fmi2SetTime: time must be finite, got %s", fmu_format_real(a, time));
    c->s->time = time;
    c->s->flags |= FLAG_OUTPUTS_STALE;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component component, const fmi2Real x[], size_t nx) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2SetContinuousStates");
    if (!allowed(c, "fmi2SetContinuousStates", MODE_CONTINUOUS)) return fmi2Error;
    if (nx != (size_t)NUMBER_OF_STATES)
        return fail(c, "fmi2SetContinuousStates: this FMU has %d continuous states, got nx = %lu", NUMBER_OF_STATES,
                    (unsigned long)nx);
    if (x == NULL && nx > 0) return fail(c, "fmi2SetContinuousStates: x is NULL");
#if MODEL_EXCHANGE
    if (!fmu_all_finite(x, (int)nx)) return fail(c, "fmi2SetContinuousStates: the states must be finite");
    if (model_set_states(c, x) > STATUS_WARNING) return fmi2Error;
    c->s->flags |= FLAG_OUTPUTS_STALE;
#endif
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component component, fmi2Real derivatives[], size_t nx) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2GetDerivatives");
    if (!allowed(c, "fmi2GetDerivatives", MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR))
        return fmi2Error;
    if (nx != (size_t)NUMBER_OF_STATES)
        return fail(c, "fmi2GetDerivatives: this FMU has %d continuous states, got nx = %lu", NUMBER_OF_STATES,
                    (unsigned long)nx);
    if (derivatives == NULL && nx > 0) return fail(c, "fmi2GetDerivatives: derivatives is NULL");
#if MODEL_EXCHANGE
    return status_of(model_get_derivatives(c, derivatives));
#else
    return fmi2OK;
#endif
}

fmi2Status fmi2GetEventIndicators(fmi2Component component, fmi2Real eventIndicators[], size_t ni) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2GetEventIndicators");
    if (!allowed(c, "fmi2GetEventIndicators",
                 MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR))
        return fmi2Error;
    if (ni != (size_t)NUMBER_OF_EVENT_INDICATORS)
        return fail(c, "fmi2GetEventIndicators: this FMU has %d event indicators, got ni = %lu",
                    NUMBER_OF_EVENT_INDICATORS, (unsigned long)ni);
    if (eventIndicators == NULL && ni > 0) return fail(c, "fmi2GetEventIndicators: eventIndicators is NULL");
#if MODEL_EXCHANGE
    if (ni > 0) model_get_event_indicators(c, eventIndicators);
#endif
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component component, fmi2Real x[], size_t nx) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2GetContinuousStates");
    if (!allowed(c, "fmi2GetContinuousStates",
                 MODE_INITIALIZATION | MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR))
        return fmi2Error;
    if (nx != (size_t)NUMBER_OF_STATES)
        return fail(c, "fmi2GetContinuousStates: this FMU has %d continuous states, got nx = %lu", NUMBER_OF_STATES,
                    (unsigned long)nx);
    if (x == NULL && nx > 0) return fail(c, "fmi2GetContinuousStates: x is NULL");
#if MODEL_EXCHANGE
    model_get_states(c, x);
#endif
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component component, fmi2Real x_nominal[], size_t nx) {
    Instance *c = as_instance(component);
    if (c == NULL) return fmi2Error;
    ME_ONLY(c, "fmi2GetNominalsOfContinuousStates");
    if (!allowed(c, "fmi2GetNominalsOfContinuousStates",
                 MODE_INSTANTIATED | MODE_EVENT | MODE_CONTINUOUS | MODE_TERMINATED | MODE_ERROR))
        return fmi2Error;
    if (nx != (size_t)NUMBER_OF_STATES)
        return fail(c, "fmi2GetNominalsOfContinuousStates: this FMU has %d continuous states, got nx = %lu",
                    NUMBER_OF_STATES, (unsigned long)nx);
    if (x_nominal == NULL && nx > 0) return fail(c, "fmi2GetNominalsOfContinuousStates: x_nominal is NULL");
#if MODEL_EXCHANGE
    model_get_nominals(c, x_nominal);
#endif
    return fmi2OK;
}
