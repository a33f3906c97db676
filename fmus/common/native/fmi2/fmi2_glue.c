/* fmi2_glue.c: the FMI 2.0 Co-Simulation API of every native FMU, written once.

   It implements the project's FMI behaviour (docs/fmi-behaviour.md), which the pythonfmu
   FMUs implement too, over the model's variable table and callbacks (fmu_model.h):

   - states instantiated, initializationMode, stepComplete, terminated and error; a call FMI
     does not allow in the current state is fmi2Error `<function> not allowed in state
     <state>`; every fmi2Error moves the instance to error, where only the getters, the
     FMU-state functions, fmi2Reset, fmi2SetDebugLogging and fmi2FreeInstance work (FMI 2.0
     2.1.3); the native FMUs never return fmi2Fatal;
   - every call is atomic: a refused call changes no value (a failed step restores the
     model's state);
   - every argument and value is checked (NULL pointers, value references and their types,
     which variable may be set when, finite Reals meeting their requirement, Integers in
     their range, Booleans 0 or 1, setupExperiment's times, the communication point, the
     stop time); non-finite outputs are an error;
   - messages of status fmi2Discard, fmi2Error and fmi2Fatal always reach the host's logger
     (one line, passed as "%s" and the text), others only as fmi2SetDebugLogging asks;
   - FMU states are the bytes of fmu_state.c, checked when set.

   Everything lives in the instance: no global or static variable is written, so any
   number of instances of any of the project's FMUs share a process without interfering. */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h"
#include "fmu_state.h"
#include "fmu_values.h"
#include "pymath.h"
#include "resource.h"

#define GLUE_MESSAGE_SIZE 1024
#define INSTANCE_TAG UINT64_C(0x554d46534d565541)     /* "AUVMSFMU" */
#define FMU_STATE_OBJECT_TAG UINT64_C(0x5453534d56554100)
/* The largest serialized state fmi2DeSerializeFMUstate stores (a state of these FMUs is a
   few kB; fmi2SetFMUstate refuses anything that is not exactly one). */
#define DESERIALIZE_LIMIT (1024 * 1024)

typedef enum State {
    INSTANTIATED = 1, INITIALIZATION_MODE = 2, STEP_COMPLETE = 4, TERMINATED = 8, ERROR = 16
} State;
#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR)

/* Names of fmi2StatusKind's values. */
static const char *const STATUS_KINDS[] = {"fmi2DoStepStatus", "fmi2PendingStatus",
                                           "fmi2LastSuccessfulTime", "fmi2Terminated"};

typedef struct Instance {
    uint64_t tag;                   /* INSTANCE_TAG while alive: a handle check */
    struct Instance *self;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int logging_on;
    unsigned long categories;       /* enabled log categories (bit i: log_categories[i]) */
    State state;
    State consistent;               /* the state the values belong to (before an error) */
    int experiment_set, stop_defined;
    double start_time, stop_time, time;
    double *values;                 /* one per variable */
    int outputs_stale;              /* initializationMode: outputs to compute before a get */
    void *model, *scratch;          /* model objects (FMU_MODEL.size bytes) */
    unsigned char *saved_state;     /* the model's state before a step (to undo it) */
    double *outputs;                /* a step's outputs before they are taken */
    double *restored_values;        /* fmi2SetFMUstate's values before they are taken */
    unsigned char *restored_state;  /* ... and model state */
    void **groups;                  /* the settings structs, filled from the values */
} Instance;

/* An FMU state (fmi2FMUstate): its bytes. */
typedef struct StateObject {
    uint64_t tag;
    size_t size;
    unsigned char bytes[];
} StateObject;

/* -- logging ------------------------------------------------------------------------- */
static const char *state_name(State state)
{
    switch (state) {
    case INSTANTIATED: return "instantiated";
    case INITIALIZATION_MODE: return "initializationMode";
    case STEP_COMPLETE: return "stepComplete";
    case TERMINATED: return "terminated";
    default: return "error";
    }
}

static const char *status_category(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static int category_index(const char *category)
{
    size_t i;
    for (i = 0; i < FMU_DESCRIPTION.log_category_count; i++) {
        if (strcmp(FMU_DESCRIPTION.log_categories[i], category) == 0) return (int)i;
    }
    return -1;
}

/* Whether the host wants a message of this status: always for Discard and worse. */
static int wanted(const Instance *inst, fmi2Status status)
{
    const int category = category_index(status_category(status));
    const int all = category_index("logAll");
    if (status >= fmi2Discard) return 1;
    if (!inst->logging_on) return 0;
    return (category >= 0 && (inst->categories >> category & 1))
           || (all >= 0 && (inst->categories >> all & 1));
}

static void vlog(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment,
                 const char *name, fmi2Status status, const char *format, va_list args)
{
    char text[GLUE_MESSAGE_SIZE];
    vsnprintf(text, sizeof text, format, args);
    logger(environment, name, status, status_category(status), "%s", text);
}

static void log_message(const Instance *inst, fmi2Status status, const char *format, ...)
{
    va_list args;
    if (!wanted(inst, status)) return;
    va_start(args, format);
    vlog(inst->logger, inst->environment, inst->name, status, format, args);
    va_end(args);
}

/* Log an error and move to state error; returns fmi2Error. */
static fmi2Status refuse(Instance *inst, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(inst->logger, inst->environment, inst->name, fmi2Error, format, args);
    va_end(args);
    if (inst->state != ERROR) inst->consistent = inst->state;
    inst->state = ERROR;
    return fmi2Error;
}

/* Whether `function` may be called in the current state (else refused). */
static int allowed(Instance *inst, unsigned states, const char *function)
{
    if (inst->state & states) return 1;
    if (inst->state == ERROR) {
        refuse(inst, "%s not allowed in state error (call fmi2Reset or fmi2SetFMUstate first)",
               function);
    } else {
        refuse(inst, "%s not allowed in state %s", function, state_name(inst->state));
    }
    return 0;
}

static Instance *instance_of(fmi2Component c)
{
    Instance *inst = c;
    if (inst == NULL || inst->tag != INSTANCE_TAG || inst->self != inst) return NULL;
    return inst;
}

static void set_state(Instance *inst, State state)
{
    inst->state = inst->consistent = state;
}

/* -- the model ----------------------------------------------------------------------- */
/* The settings structs from `values`: defaults, then every parameter. */
static void fill_groups(Instance *inst, const double *values)
{
    size_t i;
    for (i = 0; i < FMU_DESCRIPTION.group_count; i++) {
        memcpy(inst->groups[i], FMU_DESCRIPTION.groups[i].defaults,
               FMU_DESCRIPTION.groups[i].size);
    }
    for (i = 0; i < FMU_DESCRIPTION.variable_count; i++) {
        const FmuVariable *v = &FMU_DESCRIPTION.variables[i];
        char *member;
        if (v->causality != FMU_PARAMETER) continue;
        member = (char *)inst->groups[v->group] + v->offset;
        if (v->type == AUVMS_REAL) {
            memcpy(member, &values[i], sizeof(double));
        } else {
            const int value = (int)values[i];
            memcpy(member, &value, sizeof value);
        }
    }
}

/* FMU_MODEL.create into `model` from `values`: 1, or 0 with the message. */
static int create_model(Instance *inst, void *model, const double *values,
                        char message[AUVMS_MESSAGE_SIZE])
{
    fill_groups(inst, values);
    message[0] = '\0';
    return FMU_MODEL.create(model, (const void *const *)inst->groups, inst->start_time,
                            message);
}

/* Whether input a sorts after input b in the message's order: larger |value| first, then
   (as Python's sorted(..., reverse=True) of (|value|, name)) the larger name. */
static int shown_before(const Instance *inst, size_t a, size_t b)
{
    const FmuDescription *d = &FMU_DESCRIPTION;
    const double va = fabs(inst->values[d->first_input + a]);
    const double vb = fabs(inst->values[d->first_input + b]);
    if (va != vb) return va > vb;
    return strcmp(d->variables[d->first_input + a].name,
                  d->variables[d->first_input + b].name) > 0;
}

/* The first non-finite entry of outputs as a message, with the three largest inputs (the
   pythonfmu FMUs' words), or 0 if all are finite. */
static int non_finite_output(const Instance *inst, const double *outputs, double t,
                             char *message, size_t size)
{
    const FmuDescription *d = &FMU_DESCRIPTION;
    char repr[PY_REPR_SIZE];
    size_t i, k, used, shown[3], count = 0;
    for (i = 0; i < d->output_count && isfinite(outputs[i]); i++) continue;
    if (i == d->output_count) return 0;
    used = (size_t)snprintf(message, size, "non-finite output %s = %s at t = %.17g s",
                            d->variables[d->first_output + i].name,
                            py_repr(outputs[i], repr), t);
    for (k = 0; k < d->input_count; k++) {  /* the three largest, in order */
        size_t at = count < 3 ? count++ : 3;
        while (at > 0 && shown_before(inst, k, shown[at - 1])) {
            if (at < 3) shown[at] = shown[at - 1];
            at--;
        }
        if (at < 3) shown[at] = k;
    }
    for (k = 0; k < count && used < size; k++) {
        const size_t vr = d->first_input + shown[k];
        used += (size_t)snprintf(message + used, size - used, "%s%s = %g",
                                 k == 0 ? " (largest inputs: " : ", ", d->variables[vr].name,
                                 inst->values[vr]);
    }
    if (count > 0 && used < size) snprintf(message + used, size - used, ")");
    return 1;
}

/* Build the model and publish its outputs at the current time (initialization). */
static fmi2Status initial_outputs(Instance *inst)
{
    char message[GLUE_MESSAGE_SIZE];
    const FmuDescription *d = &FMU_DESCRIPTION;
    if (!create_model(inst, inst->model, inst->values, message)) {
        return refuse(inst, "%s", message);
    }
    if (FMU_MODEL.publish != NULL) {
        FMU_MODEL.publish(inst->model, inst->time, inst->outputs);
        if (non_finite_output(inst, inst->outputs, inst->time, message, sizeof message)) {
            return refuse(inst, "%s", message);
        }
        memcpy(&inst->values[d->first_output], inst->outputs, d->output_count * sizeof(double));
    }
    inst->outputs_stale = 0;
    return fmi2OK;
}

static void start_values(Instance *inst)
{
    size_t i;
    for (i = 0; i < FMU_DESCRIPTION.variable_count; i++) {
        inst->values[i] = FMU_DESCRIPTION.variables[i].start;
    }
}

/* -- instances ----------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

static void free_instance(Instance *inst)
{
    size_t i;
    if (inst->groups != NULL) {
        for (i = 0; i < FMU_DESCRIPTION.group_count; i++) free(inst->groups[i]);
    }
    free(inst->groups);
    free(inst->name);
    free(inst->values);
    free(inst->model);
    free(inst->scratch);
    free(inst->saved_state);
    free(inst->outputs);
    free(inst->restored_values);
    free(inst->restored_state);
    inst->tag = 0;
    free(inst);
}

/* calloc of at least one byte (a model without state asks for 0). */
static void *allocate(size_t count, size_t size)
{
    return calloc(count > 0 ? count : 1, size > 0 ? size : 1);
}

static Instance *new_instance(const char *name)
{
    const FmuDescription *d = &FMU_DESCRIPTION;
    const size_t state_size = FMU_MODEL.state_layout->size;
    Instance *inst = calloc(1, sizeof *inst);
    size_t i;
    int ok;
    if (inst == NULL) return NULL;
    inst->name = malloc(strlen(name) + 1);
    inst->values = allocate(d->variable_count, sizeof(double));
    inst->model = allocate(1, FMU_MODEL.size);
    inst->scratch = allocate(1, FMU_MODEL.size);
    inst->saved_state = allocate(1, state_size);
    inst->outputs = allocate(d->output_count, sizeof(double));
    inst->restored_values = allocate(d->variable_count, sizeof(double));
    inst->restored_state = allocate(1, state_size);
    inst->groups = calloc(d->group_count, sizeof(void *));
    ok = inst->name && inst->values && inst->model && inst->scratch && inst->saved_state
         && inst->outputs && inst->restored_values && inst->restored_state && inst->groups;
    for (i = 0; ok && i < d->group_count; i++) {
        inst->groups[i] = allocate(1, d->groups[i].size);
        ok = inst->groups[i] != NULL;
    }
    if (!ok) {
        free_instance(inst);
        return NULL;
    }
    strcpy(inst->name, name);
    inst->tag = INSTANCE_TAG;
    inst->self = inst;
    return inst;
}

/* A message from fmi2Instantiate, which has no instance yet. */
static void instantiate_error(const fmi2CallbackFunctions *functions, fmi2String name,
                              const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog(functions->logger, functions->componentEnvironment, name != NULL ? name : "",
         fmi2Error, format, args);
    va_end(args);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    char problem[GLUE_MESSAGE_SIZE];
    Instance *inst;
    (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;  /* none to tell */
    if (instanceName == NULL || instanceName[0] == '\0') {
        instantiate_error(functions, instanceName, "fmi2Instantiate: instanceName is missing");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        instantiate_error(functions, instanceName, "fmi2Instantiate: only Co-Simulation is "
                          "implemented (fmuType %d is not fmi2CoSimulation)", (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_DESCRIPTION.guid) != 0) {
        instantiate_error(functions, instanceName, "fmi2Instantiate: GUID %s is not this FMU's "
                          "(%s): modelDescription.xml and binary are of different builds",
                          fmuGUID != NULL ? fmuGUID : "(NULL)", FMU_DESCRIPTION.guid);
        return NULL;
    }
    if (!resource_location_ok(fmuResourceLocation, FMU_DESCRIPTION.guid, problem,
                              sizeof problem)) {
        instantiate_error(functions, instanceName, "fmi2Instantiate: %s", problem);
        return NULL;
    }
    inst = new_instance(instanceName);
    if (inst == NULL) {
        instantiate_error(functions, instanceName, "fmi2Instantiate: out of memory");
        return NULL;
    }
    inst->logger = functions->logger;
    inst->environment = functions->componentEnvironment;
    inst->logging_on = loggingOn != fmi2False;
    inst->categories = ~0UL;
    start_values(inst);
    set_state(inst, INSTANTIATED);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = instance_of(c);
    if (inst != NULL) free_instance(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *inst = instance_of(c);
    unsigned long enabled = 0;
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, ANY_STATE, "fmi2SetDebugLogging")) return fmi2Error;
    if (nCategories > 0 && categories == NULL) {
        return refuse(inst, "fmi2SetDebugLogging: categories is NULL (nCategories = %lu)",
                      (unsigned long)nCategories);
    }
    for (i = 0; i < nCategories; i++) {
        const int index = categories[i] != NULL ? category_index(categories[i]) : -1;
        if (index < 0) {
            char known[GLUE_MESSAGE_SIZE] = "";
            size_t k;
            for (k = 0; k < FMU_DESCRIPTION.log_category_count; k++) {
                if (k > 0) strcat(known, ", ");
                strcat(known, FMU_DESCRIPTION.log_categories[k]);
            }
            return refuse(inst, "fmi2SetDebugLogging: unknown log category '%s' (categories: "
                          "%s)", categories[i] != NULL ? categories[i] : "(NULL)", known);
        }
        enabled |= 1UL << index;
    }
    inst->logging_on = loggingOn != fmi2False;
    inst->categories = nCategories > 0 ? enabled : ~0UL;
    return fmi2OK;
}

/* -- initialization, termination, reset ---------------------------------------------- */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *inst = instance_of(c);
    char a[FMU_TEXT_SIZE], b[FMU_TEXT_SIZE];
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, INSTANTIATED, "fmi2SetupExperiment")) return fmi2Error;
    if (!isfinite(startTime)) {
        return refuse(inst, "fmi2SetupExperiment: startTime %s must be a finite number",
                      fmu_time_text(startTime, a));
    }
    if (stopTimeDefined && !isfinite(stopTime)) {
        return refuse(inst, "fmi2SetupExperiment: stopTime %s must be a finite number",
                      fmu_time_text(stopTime, a));
    }
    if (stopTimeDefined && stopTime < startTime) {
        return refuse(inst, "fmi2SetupExperiment: stopTime %s is before startTime %s",
                      fmu_time_text(stopTime, a), fmu_time_text(startTime, b));
    }
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0)) {
        return refuse(inst, "fmi2SetupExperiment: tolerance %s must be a finite number > 0",
                      fmu_time_text(tolerance, a));
    }
    inst->experiment_set = 1;
    inst->stop_defined = stopTimeDefined != fmi2False;
    inst->start_time = startTime;
    inst->stop_time = inst->stop_defined ? stopTime : 0.0;
    inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, INSTANTIATED, "fmi2EnterInitializationMode")) return fmi2Error;
    if (!inst->experiment_set) {
        return refuse(inst, "fmi2SetupExperiment must be called before "
                      "fmi2EnterInitializationMode");
    }
    set_state(inst, INITIALIZATION_MODE);
    inst->outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, INITIALIZATION_MODE, "fmi2ExitInitializationMode")) return fmi2Error;
    if (initial_outputs(inst) != fmi2OK) return fmi2Error;
    set_state(inst, STEP_COMPLETE);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, STEP_COMPLETE, "fmi2Terminate")) return fmi2Error;
    set_state(inst, TERMINATED);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, ANY_STATE, "fmi2Reset")) return fmi2Error;
    start_values(inst);
    inst->experiment_set = inst->stop_defined = 0;
    inst->start_time = inst->stop_time = inst->time = 0.0;
    inst->outputs_stale = 0;
    set_state(inst, INSTANTIATED);
    return fmi2OK;
}

/* -- values -------------------------------------------------------------------------- */
typedef enum Kind { KIND_REAL = AUVMS_REAL, KIND_INTEGER = AUVMS_INTEGER,
                    KIND_BOOLEAN = AUVMS_BOOLEAN, KIND_STRING } Kind;

static const char *kind_article(Kind kind)
{
    return kind == KIND_STRING ? "a String" : fmu_type_article((AuvmsFieldKind)kind);
}

/* The pointer and value-reference checks of a get or set of `kind`. */
static int references_ok(Instance *inst, const char *function, const fmi2ValueReference vr[],
                         size_t nvr, const void *value, Kind kind)
{
    const FmuDescription *d = &FMU_DESCRIPTION;
    size_t i;
    if (nvr == 0) return 1;
    if (vr == NULL) {
        refuse(inst, "%s: vr is NULL (nvr = %lu)", function, (unsigned long)nvr);
        return 0;
    }
    if (value == NULL) {
        refuse(inst, "%s: value is NULL (nvr = %lu)", function, (unsigned long)nvr);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= d->variable_count) {
            refuse(inst, "%s: value reference %lu is not a variable of %s", function,
                   (unsigned long)vr[i], d->model_name);
            return 0;
        }
        if ((int)d->variables[vr[i]].type != (int)kind) {
            refuse(inst, "%s: value reference %lu (%s) is %s, not %s", function,
                   (unsigned long)vr[i], d->variables[vr[i]].name,
                   fmu_type_article(d->variables[vr[i]].type), kind_article(kind));
            return 0;
        }
    }
    return 1;
}

/* The checks of a getter: state, pointers, references; in initializationMode the outputs
   are computed first if one is asked for. */
static int get_ok(Instance *inst, const char *function, const fmi2ValueReference vr[],
                  size_t nvr, const void *value, Kind kind)
{
    size_t i;
    if (!allowed(inst, INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR, function)) {
        return 0;
    }
    if (!references_ok(inst, function, vr, nvr, value, kind)) return 0;
    if (inst->state == INITIALIZATION_MODE && inst->outputs_stale) {
        for (i = 0; i < nvr; i++) {
            if (FMU_DESCRIPTION.variables[vr[i]].causality == FMU_OUTPUT) {
                return initial_outputs(inst) == fmi2OK;
            }
        }
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *inst = instance_of(c);
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (!get_ok(inst, "fmi2GetReal", vr, nvr, value, KIND_REAL)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = inst->values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    Instance *inst = instance_of(c);
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (!get_ok(inst, "fmi2GetInteger", vr, nvr, value, KIND_INTEGER)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = (fmi2Integer)inst->values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    Instance *inst = instance_of(c);
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (!get_ok(inst, "fmi2GetBoolean", vr, nvr, value, KIND_BOOLEAN)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = inst->values[vr[i]] != 0.0 ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    /* No variable is a String: any value reference is refused. */
    return get_ok(inst, "fmi2GetString", vr, nvr, value, KIND_STRING) ? fmi2OK : fmi2Error;
}

/* Value i of a setter's array as a double. */
static double given(const void *value, Kind kind, size_t i)
{
    switch (kind) {
    case KIND_REAL: return ((const fmi2Real *)value)[i];
    case KIND_INTEGER: return ((const fmi2Integer *)value)[i];
    default: return ((const fmi2Boolean *)value)[i];
    }
}

/* Whether variable v may be set now with `value` (else refused with the reason). */
static int settable(Instance *inst, const FmuVariable *v, double value)
{
    char requirement[FMU_TEXT_SIZE], text[FMU_TEXT_SIZE];
    const char *problem;
    if (v->causality == FMU_OUTPUT) {
        refuse(inst, "%s is an output: outputs cannot be set", v->name);
        return 0;
    }
    if (v->causality == FMU_INPUT && inst->state == INSTANTIATED) {
        refuse(inst, "%s is an input: inputs can be set from fmi2EnterInitializationMode on",
               v->name);
        return 0;
    }
    if (v->causality == FMU_PARAMETER && inst->state == STEP_COMPLETE) {
        refuse(inst, "%s is a fixed parameter: it can be set only before "
               "fmi2ExitInitializationMode", v->name);
        return 0;
    }
    problem = fmu_value_problem(v, value, requirement);
    if (problem == NULL) return 1;
    if (v->type == AUVMS_BOOLEAN) {
        refuse(inst, "%s = %s refused: an fmi2Boolean is 0 or 1", v->name,
               fmu_value_text(v, value, text));
    } else {
        refuse(inst, "%s = %s refused: it must be %s", v->name, fmu_value_text(v, value, text),
               problem);
    }
    return 0;
}

/* A setter: every value checked, then all taken (or none). */
static fmi2Status set_values(fmi2Component c, const char *function,
                             const fmi2ValueReference vr[], size_t nvr, const void *value,
                             Kind kind)
{
    Instance *inst = instance_of(c);
    size_t i;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE, function)) {
        return fmi2Error;
    }
    if (!references_ok(inst, function, vr, nvr, value, kind)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (!settable(inst, &FMU_DESCRIPTION.variables[vr[i]], given(value, kind, i))) {
            return fmi2Error;
        }
    }
    for (i = 0; i < nvr; i++) inst->values[vr[i]] = given(value, kind, i);
    if (nvr > 0 && inst->state == INITIALIZATION_MODE) inst->outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return set_values(c, "fmi2SetReal", vr, nvr, value, KIND_REAL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return set_values(c, "fmi2SetInteger", vr, nvr, value, KIND_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return set_values(c, "fmi2SetBoolean", vr, nvr, value, KIND_BOOLEAN);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return set_values(c, "fmi2SetString", vr, nvr, value, KIND_STRING);
}

/* -- stepping ------------------------------------------------------------------------ */
static double tolerance_at(double t)
{
    return 1e-9 * py_max(1.0, fabs(t));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *inst = instance_of(c);
    const FmuDescription *d = &FMU_DESCRIPTION;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    const size_t state_size = FMU_MODEL.state_layout->size;
    char message[GLUE_MESSAGE_SIZE], a[FMU_TEXT_SIZE], b[FMU_TEXT_SIZE];
    void *state;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, STEP_COMPLETE, "fmi2DoStep")) return fmi2Error;
    if (!(isfinite(h) && h > 0)) {
        char repr[PY_REPR_SIZE];
        return refuse(inst, "communication step %s refused: it must be a finite number > 0",
                      py_repr(h, repr));
    }
    if (!(isfinite(t) && fabs(t - inst->time) <= tolerance_at(inst->time))) {
        return refuse(inst, "fmi2DoStep: currentCommunicationPoint %s is not the current time "
                      "%s", fmu_time_text(t, a), fmu_time_text(inst->time, b));
    }
    if (inst->stop_defined && !(t + h <= inst->stop_time + tolerance_at(inst->stop_time))) {
        return refuse(inst, "fmi2DoStep: the step to t = %s s goes beyond the declared stop "
                      "time %s s", fmu_time_text(t + h, a), fmu_time_text(inst->stop_time, b));
    }
    state = FMU_MODEL.state(inst->model);
    memcpy(inst->saved_state, state, state_size);
    message[0] = '\0';
    if (!FMU_MODEL.step(inst->model, &inst->values[d->first_input], t, h, inst->outputs,
                        message)) {
        memcpy(state, inst->saved_state, state_size);  /* the step is undone */
        return refuse(inst, "fmi2DoStep: %s", message);  /* the model says what happened */
    }
    if (non_finite_output(inst, inst->outputs, t + h, message, sizeof message)) {
        memcpy(state, inst->saved_state, state_size);
        return refuse(inst, "%s", message);
    }
    memcpy(&inst->values[d->first_output], inst->outputs, d->output_count * sizeof(double));
    inst->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    return refuse(inst, "fmi2CancelStep not allowed in state %s: no asynchronous step in "
                  "progress (fmi2DoStep never returns fmi2Pending)", state_name(inst->state));
}

/* -- status -------------------------------------------------------------------------- */
/* The checks of a status query; 1 to go on. */
static int status_ok(Instance *inst, const char *function, fmi2StatusKind s, const void *value)
{
    if (!allowed(inst, STEP_COMPLETE | TERMINATED, function)) return 0;
    if (value == NULL) {
        refuse(inst, "%s: value is NULL", function);
        return 0;
    }
    if ((int)s < 0 || (int)s > (int)fmi2Terminated) {
        refuse(inst, "%s: unknown status kind %d", function, (int)s);
        return 0;
    }
    return 1;
}

/* fmi2Discard: no status of that kind to give. */
static fmi2Status no_status(const Instance *inst, const char *function, fmi2StatusKind s)
{
    if (s == fmi2DoStepStatus || s == fmi2PendingStatus) {
        log_message(inst, fmi2Discard, "%s: no asynchronous step (%s)", function,
                    STATUS_KINDS[s]);
    } else {
        log_message(inst, fmi2Discard, "%s gives no status of kind %s", function,
                    STATUS_KINDS[s]);
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!status_ok(inst, "fmi2GetStatus", s, value)) return fmi2Error;
    return no_status(inst, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!status_ok(inst, "fmi2GetRealStatus", s, value)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return no_status(inst, "fmi2GetRealStatus", s);
    *value = inst->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!status_ok(inst, "fmi2GetIntegerStatus", s, value)) return fmi2Error;
    return no_status(inst, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!status_ok(inst, "fmi2GetBooleanStatus", s, value)) return fmi2Error;
    if (s != fmi2Terminated) return no_status(inst, "fmi2GetBooleanStatus", s);
    *value = fmi2False;  /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    Instance *inst = instance_of(c);
    if (inst == NULL) return fmi2Error;
    if (!status_ok(inst, "fmi2GetStringStatus", s, value)) return fmi2Error;
    return no_status(inst, "fmi2GetStringStatus", s);
}

/* -- derivatives: not provided ------------------------------------------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    Instance *inst = instance_of(c);
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown;
    (void)dvUnknown;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR,
                 "fmi2GetDirectionalDerivative")) {
        return fmi2Error;
    }
    return refuse(inst, "fmi2GetDirectionalDerivative is not provided "
                  "(providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    Instance *inst = instance_of(c);
    (void)vr, (void)nvr, (void)order, (void)value;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE,
                 "fmi2SetRealInputDerivatives")) {
        return fmi2Error;
    }
    return refuse(inst, "fmi2SetRealInputDerivatives is not provided "
                  "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    Instance *inst = instance_of(c);
    (void)vr, (void)nvr, (void)order, (void)value;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, STEP_COMPLETE | TERMINATED | ERROR, "fmi2GetRealOutputDerivatives")) {
        return fmi2Error;
    }
    return refuse(inst, "fmi2GetRealOutputDerivatives is not provided "
                  "(MaxOutputDerivativeOrder = 0)");
}

/* -- FMU states ---------------------------------------------------------------------- */
static StateObject *state_object(fmi2FMUstate state)
{
    StateObject *object = state;
    return object != NULL && object->tag == FMU_STATE_OBJECT_TAG ? object : NULL;
}

static StateObject *new_state_object(size_t size)
{
    StateObject *object = malloc(sizeof *object + (size > 0 ? size : 1));
    if (object != NULL) {
        object->tag = FMU_STATE_OBJECT_TAG;
        object->size = size;
    }
    return object;
}

static void free_state_object(StateObject *object)
{
    object->tag = 0;
    free(object);
}

static FmuMode mode_of(State state)
{
    switch (state) {
    case INITIALIZATION_MODE: return FMU_MODE_INITIALIZATION;
    case STEP_COMPLETE: return FMU_MODE_STEP_COMPLETE;
    case TERMINATED: return FMU_MODE_TERMINATED;
    default: return FMU_MODE_INSTANTIATED;
    }
}

static State state_of_mode(FmuMode mode)
{
    switch (mode) {
    case FMU_MODE_INITIALIZATION: return INITIALIZATION_MODE;
    case FMU_MODE_STEP_COMPLETE: return STEP_COMPLETE;
    case FMU_MODE_TERMINATED: return TERMINATED;
    default: return INSTANTIATED;
    }
}

/* A new or reused state object (*target, if it is one of this FMU's) of `size` bytes. */
static StateObject *state_target(Instance *inst, const char *function, fmi2FMUstate *target,
                                 size_t size)
{
    StateObject *object;
    if (target == NULL) {
        refuse(inst, "%s: FMUstate is NULL", function);
        return NULL;
    }
    if (*target != NULL) {
        object = state_object(*target);
        if (object == NULL) {
            refuse(inst, "%s: *FMUstate is no FMU state of this FMU (pass NULL for a new one)",
                   function);
            return NULL;
        }
        if (object->size == size) return object;
        free_state_object(object);
        *target = NULL;
    }
    object = new_state_object(size);
    if (object == NULL) refuse(inst, "%s: out of memory", function);
    return object;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = instance_of(c);
    const FmuStateLayout *layout = FMU_MODEL.state_layout;
    FmuStateImage image;
    StateObject *object;
    size_t size;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, ANY_STATE, "fmi2GetFMUstate")) return fmi2Error;
    size = fmu_state_size(&FMU_DESCRIPTION, layout);
    object = state_target(inst, "fmi2GetFMUstate", FMUstate, size);
    if (object == NULL) return fmi2Error;
    image.mode = mode_of(inst->state == ERROR ? inst->consistent : inst->state);
    image.experiment_set = inst->experiment_set;
    image.stop_defined = inst->stop_defined;
    image.model_built = image.mode >= FMU_MODE_STEP_COMPLETE;
    image.start_time = inst->start_time;
    image.stop_time = inst->stop_time;
    image.time = inst->time;
    image.values = inst->values;
    image.model_state = FMU_MODEL.state(inst->model);
    fmu_state_write(&FMU_DESCRIPTION, layout, &image, object->bytes);
    *FMUstate = object;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *inst = instance_of(c);
    const FmuDescription *d = &FMU_DESCRIPTION;
    const FmuStateLayout *layout = FMU_MODEL.state_layout;
    char message[GLUE_MESSAGE_SIZE];
    const StateObject *object;
    FmuStateImage image;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, ANY_STATE, "fmi2SetFMUstate")) return fmi2Error;
    if (FMUstate == NULL) return refuse(inst, "fmi2SetFMUstate: FMUstate is NULL");
    object = state_object(FMUstate);
    if (object == NULL) {
        return refuse(inst, "FMU state refused: it is no FMU state of this FMU's binary");
    }
    image.values = inst->restored_values;
    image.model_state = inst->restored_state;
    if (!fmu_state_read(d, layout, object->bytes, object->size, &image, message,
                        sizeof message)) {
        return refuse(inst, "%s", message);
    }
    if (image.model_built) {
        char problem[AUVMS_MESSAGE_SIZE];
        const double start_time = inst->start_time;
        void *model;
        inst->start_time = image.start_time;  /* the run the model is built for */
        if (!create_model(inst, inst->scratch, image.values, problem)) {
            inst->start_time = start_time;
            return refuse(inst, "FMU state refused: %s", problem);
        }
        memcpy(FMU_MODEL.state(inst->scratch), image.model_state, layout->size);
        model = inst->model;
        inst->model = inst->scratch;
        inst->scratch = model;
    }
    memcpy(inst->values, image.values, d->variable_count * sizeof(double));
    inst->experiment_set = image.experiment_set;
    inst->stop_defined = image.stop_defined;
    inst->start_time = image.start_time;
    inst->stop_time = image.stop_time;
    inst->time = image.time;
    set_state(inst, state_of_mode(image.mode));
    inst->outputs_stale = inst->state == INITIALIZATION_MODE;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *inst = instance_of(c);
    StateObject *object;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, ANY_STATE, "fmi2FreeFMUstate")) return fmi2Error;
    if (FMUstate == NULL) return refuse(inst, "fmi2FreeFMUstate: FMUstate is NULL");
    if (*FMUstate == NULL) return fmi2OK;
    object = state_object(*FMUstate);
    if (object == NULL) {
        return refuse(inst, "fmi2FreeFMUstate: *FMUstate is no FMU state of this FMU");
    }
    free_state_object(object);
    *FMUstate = NULL;
    return fmi2OK;
}

/* The FMU state a serializing function was given (else refused). */
static const StateObject *given_state(Instance *inst, const char *function,
                                      fmi2FMUstate state)
{
    const StateObject *object;
    if (!allowed(inst, ANY_STATE, function)) return NULL;
    object = state_object(state);
    if (object == NULL) {
        refuse(inst, "%s: FMUstate is %s", function,
               state == NULL ? "NULL" : "no FMU state of this FMU");
    }
    return object;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *inst = instance_of(c);
    const StateObject *object;
    if (inst == NULL) return fmi2Error;
    object = given_state(inst, "fmi2SerializedFMUstateSize", FMUstate);
    if (object == NULL) return fmi2Error;
    if (size == NULL) return refuse(inst, "fmi2SerializedFMUstateSize: size is NULL");
    *size = object->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    Instance *inst = instance_of(c);
    const StateObject *object;
    if (inst == NULL) return fmi2Error;
    object = given_state(inst, "fmi2SerializeFMUstate", FMUstate);
    if (object == NULL) return fmi2Error;
    if (serializedState == NULL) {
        return refuse(inst, "fmi2SerializeFMUstate: serializedState is NULL");
    }
    if (size < object->size) {
        return refuse(inst, "fmi2SerializeFMUstate: the buffer of %lu bytes is smaller than "
                      "the state's %lu (fmi2SerializedFMUstateSize)", (unsigned long)size,
                      (unsigned long)object->size);
    }
    memcpy(serializedState, object->bytes, object->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    Instance *inst = instance_of(c);
    StateObject *object;
    if (inst == NULL) return fmi2Error;
    if (!allowed(inst, ANY_STATE, "fmi2DeSerializeFMUstate")) return fmi2Error;
    if (serializedState == NULL && size > 0) {
        return refuse(inst, "fmi2DeSerializeFMUstate: serializedState is NULL (size = %lu)",
                      (unsigned long)size);
    }
    if (size > DESERIALIZE_LIMIT) {
        return refuse(inst, "fmi2DeSerializeFMUstate: %lu bytes are no FMU state of %s (a "
                      "state is %lu bytes)", (unsigned long)size, FMU_DESCRIPTION.model_name,
                      (unsigned long)fmu_state_size(&FMU_DESCRIPTION, FMU_MODEL.state_layout));
    }
    object = state_target(inst, "fmi2DeSerializeFMUstate", FMUstate, size);
    if (object == NULL) return fmi2Error;
    if (size > 0) memcpy(object->bytes, serializedState, size);  /* judged when set */
    *FMUstate = object;
    return fmi2OK;
}
