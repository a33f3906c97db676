/* controller_model.h: the model of the four controller FMUs for the FMI glue
   (fmus/common/native/fmi2/fmu_model.h), written once (controller_model.c), as the
   pythonfmu adapter base fmus/common/auvmsfmi/controller_slave.py: trajectory and measured
   plant state in, commands out. Each controller's native/model.c supplies its control law
   as CONTROLLER_LAW. */
#ifndef AUVMS_CONTROLLER_MODEL_H
#define AUVMS_CONTROLLER_MODEL_H

#include <stddef.h>

#include "fmu_model.h"
#include "task_control.h"

/* Room for a control law (its settings and state) inside the model object. */
#define CONTROLLER_LAW_ROOM 32  /* doubles */

/* A control law: RsiflcLaw, CflcLaw, SmcLaw or PidLaw. */
typedef struct ControllerLaw {
    size_t size;            /* sizeof the law's struct, at most CONTROLLER_LAW_ROOM doubles */
    /* <law>_init from the law's Settings: 1, or 0 with the ParameterError's message. */
    int (*init)(void *law, const void *settings, char message[AUVMS_MESSAGE_SIZE]);
    TaskForceLaw task_force;
    size_t state_offset;    /* offsetof the law's state in its struct */
    FmuStateLayout state;   /* the law's state (size 0: none) */
} ControllerLaw;

extern const ControllerLaw CONTROLLER_LAW;

#endif /* AUVMS_CONTROLLER_MODEL_H */
