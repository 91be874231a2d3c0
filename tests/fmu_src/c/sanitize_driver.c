/*
 * sanitize_driver.c -- drives a native FMU's sources (the C layer and one model) through every FMI 2.0
 * call path, for a build under -fsanitize=address,undefined (tests/fmu_src/test_sanitizers.py).
 *
 * Compiled together with fmi2_functions.c, the model file and the FMU's model_config.h; exits 0 if every
 * call answered as it must (a refused call fmi2Error, never a crash), 1 otherwise.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MODEL_CONFIG_TABLES
#include "model.h"

static int failures = 0;
static int logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    (void)message;
    ++logged;
}

#define EXPECT(condition)                                                                                     \
    do {                                                                                                      \
        if (!(condition)) {                                                                                   \
            fprintf(stderr, "%s:%d: expected %s\n", __FILE__, __LINE__, #condition);                          \
            ++failures;                                                                                       \
        }                                                                                                     \
    } while (0)

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

/* set every input to `value`, read every variable */
static void touch_all(fmi2Component c, double value, int set_inputs) {
    unsigned int k;
    for (k = 0; k < NUMBER_OF_VARIABLES; ++k) {
        const VariableInfo *v = &MODEL_VARIABLES[k];
        fmi2ValueReference vr = k;
        if (v->type == TYPE_REAL) {
            double x;
            if (set_inputs && v->kind == KIND_INPUT) EXPECT(fmi2SetReal(c, &vr, 1, &value) == fmi2OK);
            EXPECT(fmi2GetReal(c, &vr, 1, &x) == fmi2OK && isfinite(x));
        } else if (v->type == TYPE_INTEGER) {
            fmi2Integer x;
            EXPECT(fmi2GetInteger(c, &vr, 1, &x) == fmi2OK);
        } else {
            fmi2Boolean x;
            EXPECT(fmi2GetBoolean(c, &vr, 1, &x) == fmi2OK);
        }
    }
}

static void states_round_trip(fmi2Component c) {
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    fmi2Byte *bytes;
    EXPECT(fmi2GetFMUstate(c, &state) == fmi2OK);
    EXPECT(fmi2SerializedFMUstateSize(c, state, &size) == fmi2OK && size > 0);
    bytes = (fmi2Byte *)malloc(size);
    EXPECT(fmi2SerializeFMUstate(c, state, bytes, size) == fmi2OK);
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &copy) == fmi2OK);
    EXPECT(fmi2SetFMUstate(c, copy) == fmi2OK);
    EXPECT(fmi2FreeFMUstate(c, &copy) == fmi2OK && copy == NULL);
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size - 1, &copy) == fmi2Error); /* truncated */
    {
        size_t k;
        for (k = 0; k < size; ++k) bytes[k] = (fmi2Byte)(rand() & 0xff); /* garbage */
    }
    EXPECT(fmi2DeSerializeFMUstate(c, bytes, size, &copy) == fmi2Error && copy == NULL);
    EXPECT(fmi2SetFMUstate(c, state) == fmi2OK); /* back from the error state */
    EXPECT(fmi2FreeFMUstate(c, &state) == fmi2OK);
    free(bytes);
}

static void co_simulation(void) {
    fmi2Component c = fmi2Instantiate("cs", fmi2CoSimulation, MODEL_GUID, "", &callbacks, fmi2False, fmi2True);
    double nan = NAN, t = 0.0, h = MODEL_TIME_SCALE;
    fmi2ValueReference first_input = 0;
    int k;
    EXPECT(c != NULL);
    if (c == NULL) return;
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c) == fmi2OK);
    touch_all(c, 0.001, 1);
    EXPECT(fmi2ExitInitializationMode(c) == fmi2OK);
    for (k = 0; k < 200; ++k) {
        touch_all(c, 0.01 * sin(0.1 * k), 1);
        EXPECT(fmi2DoStep(c, t, h, fmi2True) == fmi2OK);
        t += h;
    }
    states_round_trip(c);
    while (first_input < NUMBER_OF_VARIABLES && MODEL_VARIABLES[first_input].kind != KIND_INPUT) ++first_input;
    EXPECT(fmi2SetReal(c, &first_input, 1, &nan) == fmi2Error);
    EXPECT(fmi2DoStep(c, t, -h, fmi2True) == fmi2Error);
    EXPECT(fmi2Reset(c) == fmi2OK);
    EXPECT(fmi2DoStep(c, 0.0, h, fmi2True) == fmi2Error); /* not initialised */
    fmi2FreeInstance(c);
}

static void model_exchange(void) {
#if MODEL_EXCHANGE
    fmi2Component c = fmi2Instantiate("me", fmi2ModelExchange, MODEL_GUID, "", &callbacks, fmi2False, fmi2True);
    double x[NUMBER_OF_STATES], dx[NUMBER_OF_STATES], z[NUMBER_OF_EVENT_INDICATORS], t = 0.0, h = 1e-4;
    fmi2EventInfo info;
    int k, j;
    EXPECT(c != NULL);
    if (c == NULL) return;
    EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    EXPECT(fmi2EnterInitializationMode(c) == fmi2OK);
    touch_all(c, 0.05, 1);
    EXPECT(fmi2ExitInitializationMode(c) == fmi2OK);
    EXPECT(fmi2NewDiscreteStates(c, &info) == fmi2OK);
    EXPECT(fmi2EnterContinuousTimeMode(c) == fmi2OK);
    for (k = 0; k < 500; ++k) { /* explicit Euler, an event update every 50 steps */
        EXPECT(fmi2GetContinuousStates(c, x, NUMBER_OF_STATES) == fmi2OK);
        EXPECT(fmi2GetDerivatives(c, dx, NUMBER_OF_STATES) == fmi2OK);
        EXPECT(fmi2GetEventIndicators(c, z, NUMBER_OF_EVENT_INDICATORS) == fmi2OK);
        for (j = 0; j < NUMBER_OF_STATES; ++j) x[j] += h * dx[j];
        t += h;
        EXPECT(fmi2SetTime(c, t) == fmi2OK);
        EXPECT(fmi2SetContinuousStates(c, x, NUMBER_OF_STATES) == fmi2OK);
        touch_all(c, 0.05, 0);
        if (k % 50 == 49) {
            EXPECT(fmi2EnterEventMode(c) == fmi2OK);
            EXPECT(fmi2NewDiscreteStates(c, &info) == fmi2OK);
            EXPECT(fmi2EnterContinuousTimeMode(c) == fmi2OK);
        }
    }
    states_round_trip(c);
    EXPECT(fmi2GetDerivatives(c, dx, NUMBER_OF_STATES + 1) == fmi2Error);
    EXPECT(fmi2Reset(c) == fmi2OK);
    fmi2FreeInstance(c);
#endif
}

int main(void) {
    srand(7);
    co_simulation();
    model_exchange();
    EXPECT(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);
    printf("%d failures, %d messages logged\n", failures, logged);
    return failures ? 1 : 0;
}
