/* controller_model.c: see controller_model.h. */
#include <string.h>

#include "controller_model.h"
#include "fmu_variables.h"

/* The model object: the shared task-space machinery and the law. */
typedef struct ControllerModel {
    TaskSpaceController machinery;
    double law[CONTROLLER_LAW_ROOM];
} ControllerModel;

/* groups: the law's Settings, TaskControlSettings, the nominal PlantParameters
   (orchestration/native_codegen.py parameter_groups); the law first, as
   auvmslib.factories.controller builds it. */
static int create(void *model, const void *const *groups, double start_time,
                  char message[AUVMS_MESSAGE_SIZE])
{
    ControllerModel *controller = model;
    (void)start_time;
    if (CONTROLLER_LAW.size > sizeof controller->law) {
        strcpy(message, "internal error: the control law does not fit CONTROLLER_LAW_ROOM");
        return 0;
    }
    return CONTROLLER_LAW.init(controller->law, groups[0], message)
           && task_space_init(&controller->machinery, groups[2], groups[1], message);
}

/* TaskControllerSlave.step: the commands from the inputs at the start of the step. */
static int step(void *model, const double *inputs, double time, double h, double *outputs,
                char message[AUVMS_MESSAGE_SIZE])
{
    ControllerModel *controller = model;
    ControllerOutput out;
    int i;
    (void)time;
    if (!task_controller_step(&controller->machinery, CONTROLLER_LAW.task_force,
                              controller->law, &inputs[FMU_IN_xd], &inputs[FMU_IN_x_m], h, &out,
                              message)) {
        return 0;
    }
    for (i = 0; i < N_THRUSTERS; i++) outputs[FMU_OUT_thrust_cmd_1 + i] = out.thrust[i];
    for (i = 0; i < N_JOINTS; i++) outputs[FMU_OUT_tau_cmd_1 + i] = out.torque[i];
    outputs[FMU_OUT_fx_task] = out.task_force[0];
    outputs[FMU_OUT_fy_task] = out.task_force[1];
    outputs[FMU_OUT_ee_x_m] = out.ee_measured[0];
    outputs[FMU_OUT_ee_y_m] = out.ee_measured[1];
    outputs[FMU_OUT_dist_est_x] = out.dist_est[0];
    outputs[FMU_OUT_dist_est_y] = out.dist_est[1];
    return 1;
}

static void *state(void *model)
{
    return (char *)((ControllerModel *)model)->law + CONTROLLER_LAW.state_offset;
}

/* No publish: a controller's outputs are its start values until its first step. */
const FmuModel FMU_MODEL = {sizeof(ControllerModel), create, NULL, step, state,
                            &CONTROLLER_LAW.state};
