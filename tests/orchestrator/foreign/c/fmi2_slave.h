/* A minimal FMI 2.0 Co-Simulation slave, shared by the C stand-ins for foreign FMUs.
 *
 * Not a header in the usual sense: it holds the implementation of every fmi2 function and
 * is included once, by the model's own C file, after the model has defined
 *
 *   MODEL_GUID                      the guid of its modelDescription.xml
 *   N_REAL, N_INTEGER, N_BOOLEAN,   how many variables of each type (value references
 *   N_STRING                        0..N-1 per type, as FMI 2.0 allows; each at least 1)
 *
 * and before it defines the hooks declared below. The variables live in arrays indexed by
 * value reference, so the whole state is one plain struct: saving and restoring it
 * (fmi2GetFMUstate / fmi2SetFMUstate / serialization) is a copy.
 *
 * The hooks:
 *   model_reset(s)        start values of every variable (fmi2Instantiate, fmi2Reset)
 *   model_initialize(s)   states from parameters; called in initialization mode before every
 *                         get and at fmi2ExitInitializationMode. Returns an error message or NULL.
 *   model_calculate(s)    outputs from states and inputs (direct feedthrough); before every get
 *   model_do_step(s,t,h)  advance from t to t + h; returns an error message or NULL
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define STRING_SIZE 64

typedef struct {
    fmi2Real r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    char s[N_STRING][STRING_SIZE];
    fmi2Real time;
    int steps;  /* completed fmi2DoStep calls, for models that need them */
} State;

static void model_reset(State *s);
static const char *model_initialize(State *s);
static void model_calculate(State *s);
static const char *model_do_step(State *s, double t, double h);

typedef enum { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED } Phase;

typedef struct {
    State state;
    Phase phase;
    fmi2CallbackFunctions callbacks;
    char name[STRING_SIZE];
} Instance;

static void log_message(Instance *m, fmi2Status status, const char *category, const char *format, ...) {
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (m->callbacks.logger) {
        /* the message is passed as an argument, not as the format: it may contain '%' */
        m->callbacks.logger(m->callbacks.componentEnvironment, m->name, status, category, "%s", message);
    }
}

static void refresh(Instance *m) {
    if (m->phase == INITIALIZATION) model_initialize(&m->state);
    model_calculate(&m->state);
}

#define CHECK_VR(kind, n)                                                                  \
    for (size_t k = 0; k < nvr; k++) {                                                    \
        if (vr[k] >= (n)) {                                                                \
            log_message(m, fmi2Error, "logStatusError", "%s: no " kind " variable with value reference %u", \
                        __func__, (unsigned)vr[k]);                                        \
            return fmi2Error;                                                              \
        }                                                                                  \
    }

/* -- inquiry and life cycle ---------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    Instance *m = functions->allocateMemory(1, sizeof(Instance));
    if (!m) return NULL;
    m->callbacks = *functions;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    if (type != fmi2CoSimulation) {
        log_message(m, fmi2Error, "logStatusError", "only Co-Simulation is supported");
        functions->freeMemory(m);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        log_message(m, fmi2Error, "logStatusError", "wrong guid %s, expected %s", guid ? guid : "(null)", MODEL_GUID);
        functions->freeMemory(m);
        return NULL;
    }
    model_reset(&m->state);
    m->phase = INSTANTIATED;
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = c;
    if (m) m->callbacks.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    Instance *m = c;
    m->state.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = c;
    m->phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = c;
    const char *error = model_initialize(&m->state);
    if (error) {
        log_message(m, fmi2Error, "logStatusError", "%s", error);
        return fmi2Error;
    }
    model_calculate(&m->state);
    m->phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *m = c;
    m->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = c;
    model_reset(&m->state);
    m->phase = INSTANTIATED;
    return fmi2OK;
}

/* -- values ---------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *m = c;
    CHECK_VR("Real", N_REAL);
    refresh(m);
    for (size_t k = 0; k < nvr; k++) value[k] = m->state.r[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *m = c;
    CHECK_VR("Integer", N_INTEGER);
    refresh(m);
    for (size_t k = 0; k < nvr; k++) value[k] = m->state.i[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *m = c;
    CHECK_VR("Boolean", N_BOOLEAN);
    refresh(m);
    for (size_t k = 0; k < nvr; k++) value[k] = m->state.b[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *m = c;
    CHECK_VR("String", N_STRING);
    refresh(m);
    for (size_t k = 0; k < nvr; k++) value[k] = m->state.s[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *m = c;
    CHECK_VR("Real", N_REAL);
    for (size_t k = 0; k < nvr; k++) m->state.r[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *m = c;
    CHECK_VR("Integer", N_INTEGER);
    for (size_t k = 0; k < nvr; k++) m->state.i[vr[k]] = value[k];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *m = c;
    CHECK_VR("Boolean", N_BOOLEAN);
    for (size_t k = 0; k < nvr; k++) m->state.b[vr[k]] = value[k] ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *m = c;
    CHECK_VR("String", N_STRING);
    for (size_t k = 0; k < nvr; k++) {
        if (!value[k] || strlen(value[k]) >= STRING_SIZE) {
            log_message(m, fmi2Error, "logStatusError", "string for value reference %u is missing or too long",
                        (unsigned)vr[k]);
            return fmi2Error;
        }
        strcpy(m->state.s[vr[k]], value[k]);
    }
    return fmi2OK;
}

/* -- state ----------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *m = c;
    State *copy = *FMUstate ? *FMUstate : m->callbacks.allocateMemory(1, sizeof(State));
    if (!copy) return fmi2Error;
    *copy = m->state;
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *m = c;
    if (!FMUstate) return fmi2Error;
    m->state = *(State *)FMUstate;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *m = c;
    if (FMUstate && *FMUstate) {
        m->callbacks.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)c; (void)FMUstate;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serialized[], size_t size) {
    (void)c;
    if (size != sizeof(State)) return fmi2Error;
    memcpy(serialized, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serialized[], size_t size, fmi2FMUstate *FMUstate) {
    Instance *m = c;
    if (size != sizeof(State)) return fmi2Error;
    if (!*FMUstate) *FMUstate = m->callbacks.allocateMemory(1, sizeof(State));
    if (!*FMUstate) return fmi2Error;
    memcpy(*FMUstate, serialized, sizeof(State));
    return fmi2OK;
}

/* -- not provided (the model description does not claim them) ---------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du;
    log_message(c, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative is not provided");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    log_message(c, fmi2Error, "logStatusError", "fmi2SetRealInputDerivatives is not provided");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    log_message(c, fmi2Error, "logStatusError", "fmi2GetRealOutputDerivatives is not provided");
    return fmi2Error;
}

/* -- stepping ---------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *m = c;
    if (m->phase != STEPPING) {
        log_message(m, fmi2Error, "logStatusError", "fmi2DoStep called before initialization finished");
        return fmi2Error;
    }
    model_calculate(&m->state);
    const char *error = model_do_step(&m->state, t, h);
    if (error) {
        log_message(m, fmi2Error, "logStatusError", "at t=%g: %s", t, error);
        return fmi2Error;
    }
    m->state.time = t + h;
    m->state.steps++;
    model_calculate(&m->state);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; *value = fmi2OK; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *m = c;
    if (s == fmi2LastSuccessfulTime) { *value = m->state.time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)c; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value; return fmi2Discard;
}
