/* model.c: the CflcController FMU's control law for the controller model of the FMI glue
   (fmus/controller/native/controller_model.h): CflcLaw, which has no internal state. */
#include "controller_model.h"
#include "cflc.h"

static int init(void *law, const void *settings, char message[AUVMS_MESSAGE_SIZE])
{
    return cflc_init(law, settings, message);
}

const ControllerLaw CONTROLLER_LAW = {sizeof(CflcLaw), init, cflc_task_force, 0, {0, NULL, 0}};
