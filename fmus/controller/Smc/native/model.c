/* model.c: the SmcController FMU's control law for the controller model of the FMI glue
   (fmus/controller/native/controller_model.h): SmcLaw, which has no internal state. */
#include "controller_model.h"
#include "smc.h"

static int init(void *law, const void *settings, char message[AUVMS_MESSAGE_SIZE])
{
    return smc_init(law, settings, message);
}

const ControllerLaw CONTROLLER_LAW = {sizeof(SmcLaw), init, smc_task_force, 0, {0, NULL, 0}};
