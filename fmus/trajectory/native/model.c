/* model.c: the TaskTrajectory FMU's model for the FMI glue (fmus/common/native/fmi2/
   fmu_model.h), as the pythonfmu adapter fmus/trajectory/TaskTrajectory.py: the desired
   motion at each communication point. It has no evolving state: the motion is a function
   of the time and the parameters. */
#include "fmu_model.h"
#include "fmu_variables.h"
#include "trajectory.h"

static void publish(void *model, double time, double *outputs)
{
    trajectory_desired(model, time, &outputs[FMU_OUT_xd]);
}

/* groups: TrajectorySettings. */
static int create(void *model, const void *const *groups, double start_time,
                  char message[AUVMS_MESSAGE_SIZE])
{
    (void)start_time;
    return trajectory_init(model, groups[0], message);
}

static int step(void *model, const double *inputs, double time, double h, double *outputs,
                char message[AUVMS_MESSAGE_SIZE])
{
    (void)inputs, (void)message;
    publish(model, time + h, outputs);
    return 1;
}

static void *state(void *model)
{
    return model;
}

static const FmuStateLayout STATE_LAYOUT = {0, NULL, 0};

const FmuModel FMU_MODEL = {sizeof(Trajectory), create, publish, step, state, &STATE_LAYOUT};
