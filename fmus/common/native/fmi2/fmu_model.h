/* fmu_model.h: the contract between the FMI 2.0 glue (fmi2_glue.c, written once for all
   FMUs) and one FMU's model, in the style of the Reference FMUs.

   The glue does everything FMI asks (instances, the state machine, every argument and
   value check, get and set over the variable table, logging, FMU states); a model supplies
   two things:

   - FMU_DESCRIPTION, generated from auvmslib.interface.fmu_variables by
     orchestration/native_codegen.py (fmu_variables.c): the variables in value-reference
     order (inputs, outputs, parameters) and the settings structs its parameters are
     members of (generated from the model library's dataclasses);
   - FMU_MODEL, written by hand in the FMU's native/model.c: build the model from the
     settings structs, publish the outputs, step, and where its evolving state lives.

   Every value is stored by the glue as a double per variable (an Integer or Boolean as
   its exact value). Inputs and outputs reach the model as arrays in table order, indexed
   by the FMU_IN_<name> and FMU_OUT_<name> macros of the generated fmu_variables.h. */
#ifndef AUVMS_FMU_MODEL_H
#define AUVMS_FMU_MODEL_H

#include <stddef.h>

#include "fields.h"

typedef enum FmuCausality { FMU_INPUT, FMU_OUTPUT, FMU_PARAMETER } FmuCausality;

/* One variable; its index in FmuDescription.variables is its value reference. */
typedef struct FmuVariable {
    const char *name;
    AuvmsFieldKind type;            /* AUVMS_REAL, AUVMS_INTEGER, AUVMS_BOOLEAN */
    FmuCausality causality;         /* inputs: continuous; outputs: continuous, calculated;
                                       parameters: fixed, exact */
    AuvmsRequirement requirement;   /* what a Real value must be */
    int has_range;                  /* an Integer's declared minimum..maximum */
    int minimum, maximum;
    double start;                   /* the value before anything is set or computed */
    int group;                      /* a parameter: its settings struct (FmuDescription.groups) */
    size_t offset;                  /* ... and offsetof its member there */
} FmuVariable;

/* A settings struct that parameters are members of, with its defaults: members that are no
   variable keep their default (the controllers' nominal PlantParameters). */
typedef struct FmuGroup {
    const char *name;
    size_t size;
    const void *defaults;
} FmuGroup;

typedef struct FmuDescription {
    const char *model_name;         /* = modelIdentifier */
    const char *guid;               /* the build's digest (fmu_guid.c) */
    const FmuVariable *variables;
    size_t variable_count;
    size_t first_input, input_count;
    size_t first_output, output_count;
    const FmuGroup *groups;
    size_t group_count;
    const char *const *log_categories;  /* the modelDescription's LogCategories */
    size_t log_category_count;
} FmuDescription;

/* The evolving state of a model (what an FMU state holds beyond the variables): a struct
   inside the model object, described entry by entry so that the glue can serialize it
   portably and check every value it reads back. */
typedef enum FmuStateKind { FMU_STATE_REAL, FMU_STATE_INT64 } FmuStateKind;

typedef struct FmuStateEntry {
    const char *name;
    FmuStateKind kind;              /* double (must be finite) or int64_t */
    size_t count;
    size_t offset;                  /* offsetof in the state struct */
} FmuStateEntry;

typedef struct FmuStateLayout {
    size_t size;                    /* sizeof the state struct (0: none) */
    const FmuStateEntry *entries;
    size_t entry_count;
} FmuStateLayout;

/* A model's callbacks. Messages are one line, written into message (AUVMS_MESSAGE_SIZE). */
typedef struct FmuModel {
    size_t size;                    /* bytes of the model object (the glue allocates it) */
    /* Build the model from the filled settings structs (groups[i] of
       FmuDescription.groups[i]) for a run from start_time: 1, or 0 with the message. */
    int (*create)(void *model, const void *const *groups, double start_time,
                  char message[AUVMS_MESSAGE_SIZE]);
    /* The outputs at `time` right after create (initialization mode); NULL: the outputs
       keep their start values until the first step. */
    void (*publish)(void *model, double time, double *outputs);
    /* One communication step from `time` over h > 0 with the inputs held, writing the
       outputs at time + h: 1, or 0 with the message (the glue then restores the state). */
    int (*step)(void *model, const double *inputs, double time, double h, double *outputs,
                char message[AUVMS_MESSAGE_SIZE]);
    /* The evolving state inside the model object. */
    void *(*state)(void *model);
    const FmuStateLayout *state_layout;
} FmuModel;

extern const FmuDescription FMU_DESCRIPTION;
extern const FmuModel FMU_MODEL;

#endif /* AUVMS_FMU_MODEL_H */
