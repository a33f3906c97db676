/* model.c: the AuvmsPlant FMU's model for the FMI glue (fmus/common/native/fmi2/
   fmu_model.h), as the pythonfmu adapter fmus/plant/AuvmsPlant.py: build the plant from
   the parameters, apply the commands, step, publish every output. */
#include <stddef.h>

#include "fmu_model.h"
#include "fmu_variables.h"
#include "plant.h"

/* The outputs in their table order: measured, true state, end effector, actuators, kinetic
   energy (AuvmsPlant._publish). */
static void publish(void *model, double time, double *outputs)
{
    PlantModel *plant = model;
    (void)time;  /* the plant keeps its own time */
    plant_measured(plant, &outputs[FMU_OUT_x_m]);
    plant_true_measured(plant, &outputs[FMU_OUT_x]);
    plant_end_effector(plant, &outputs[FMU_OUT_ee_x], &outputs[FMU_OUT_ee_vx]);
    plant_actuator_outputs(plant, &outputs[FMU_OUT_thrust_1], &outputs[FMU_OUT_tau_1]);
    outputs[FMU_OUT_kinetic_energy] = plant_kinetic_energy(plant);
}

/* groups: PlantSettings, PlantParameters (orchestration/native_codegen.py
   parameter_groups). */
static int create(void *model, const void *const *groups, double start_time,
                  char message[AUVMS_MESSAGE_SIZE])
{
    (void)start_time;
    return plant_init(model, groups[1], groups[0], message);
}

static int step(void *model, const double *inputs, double time, double h, double *outputs,
                char message[AUVMS_MESSAGE_SIZE])
{
    PlantModel *plant = model;
    plant_set_commands(plant, &inputs[FMU_IN_thrust_cmd_1], &inputs[FMU_IN_tau_cmd_1]);
    if (!plant_step(plant, h, message)) return 0;
    publish(plant, time + h, outputs);
    return 1;
}

static void *state(void *model)
{
    return &((PlantModel *)model)->state;
}

static const FmuStateEntry STATE_ENTRIES[] = {
    {"time", FMU_STATE_REAL, 1, offsetof(PlantState, time)},
    {"state", FMU_STATE_REAL, STATE_SIZE, offsetof(PlantState, x)},
    {"thrust_cmd", FMU_STATE_REAL, N_THRUSTERS, offsetof(PlantState, thrust_cmd)},
    {"torque_cmd", FMU_STATE_REAL, N_JOINTS, offsetof(PlantState, torque_cmd)},
    {"noise_sample_index", FMU_STATE_INT64, 1, offsetof(PlantState, noise_sample_index)},
    {"noise_value", FMU_STATE_REAL, N_MEASURED, offsetof(PlantState, noise_value)},
};

static const FmuStateLayout STATE_LAYOUT = {
    sizeof(PlantState), STATE_ENTRIES, sizeof STATE_ENTRIES / sizeof STATE_ENTRIES[0]};

const FmuModel FMU_MODEL = {sizeof(PlantModel), create, publish, step, state, &STATE_LAYOUT};
