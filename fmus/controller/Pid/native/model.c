/* model.c: the PidController FMU's control law for the controller model of the FMI glue
   (fmus/controller/native/controller_model.h): PidLaw with its internal state. */
#include <stddef.h>

#include "controller_model.h"
#include "pid.h"

static int init(void *law, const void *settings, char message[AUVMS_MESSAGE_SIZE])
{
    return pid_init(law, settings, message);
}

static const FmuStateEntry STATE_ENTRIES[] = {
    {"integral_e", FMU_STATE_REAL, 2, offsetof(PidState, integral_e)},
};

const ControllerLaw CONTROLLER_LAW = {
    sizeof(PidLaw), init, pid_task_force, offsetof(PidLaw, state),
    {sizeof(PidState), STATE_ENTRIES, sizeof STATE_ENTRIES / sizeof STATE_ENTRIES[0]}};
