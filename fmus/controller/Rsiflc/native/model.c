/* model.c: the RsiflcController FMU's control law for the controller model of the FMI glue
   (fmus/controller/native/controller_model.h): RsiflcLaw with its internal state. */
#include <stddef.h>

#include "controller_model.h"
#include "rsiflc.h"

static int init(void *law, const void *settings, char message[AUVMS_MESSAGE_SIZE])
{
    return rsiflc_init(law, settings, message);
}

static const FmuStateEntry STATE_ENTRIES[] = {
    {"integral_e", FMU_STATE_REAL, 2, offsetof(RsiflcState, integral_e)},
    {"upsilon", FMU_STATE_REAL, 2, offsetof(RsiflcState, upsilon)},
};

const ControllerLaw CONTROLLER_LAW = {
    sizeof(RsiflcLaw), init, rsiflc_task_force, offsetof(RsiflcLaw, state),
    {sizeof(RsiflcState), STATE_ENTRIES, sizeof STATE_ENTRIES / sizeof STATE_ENTRIES[0]}};
