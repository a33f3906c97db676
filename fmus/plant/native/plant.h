/* plant.h: the AUVMS plant as a stepped system (set commands, step, read outputs);
   transcribes auvmslib/plant.py with the project's counter-based sensor noise (noise.h).

   State (STATE_SIZE = 26 values, layout STATE_Q, STATE_QD, STATE_THRUST, STATE_TORQUE,
   STATE_SENSOR): q (5), qd (5), thruster forces (4), joint torques (2), sensor filter states
   (10) of the measured quantities (x, y, psi, u, v, r, q1, q2, dq1, dq2). One classic RK4
   integrates them together in blocks of at most h_max, each block in as many equal
   sub-steps as the turn limit asks. Commands are held over a step, saturated, and each
   actuator is a first-order lag towards its command. Sensor noise is that of sample
   floor(t / sensor_period), held until the next sample. */
#ifndef AUVMS_PLANT_H
#define AUVMS_PLANT_H

#include <stdint.h>

#include "auvms_generated.h"
#include "dynamics.h"
#include "lag.h"

/* PlantState: everything that evolves, as plain data; copying it is AuvmsPlantModel's
   snapshot, copying it back its restore (for the same parameters and settings). */
typedef struct PlantState {
    double time;
    double x[STATE_SIZE];
    double thrust_cmd[N_THRUSTERS];
    double torque_cmd[N_JOINTS];
    int64_t noise_sample_index;     /* the sample whose noise is held; -1 before the first */
    double noise_value[N_MEASURED]; /* mean + std * normals of that sample */
} PlantState;

/* AuvmsPlantModel */
typedef struct PlantModel {
    PlantParameters params;
    PlantSettings settings;
    AuvmsDynamics dynamics;
    double current[2];                 /* (0, 0) without hydrodynamics */
    double disturbance[5];
    uint64_t noise_key;                /* noise_stream_key(noise_seed) */
    double noise_mean[N_MEASURED];     /* PlantSettings.noise_mean */
    double noise_std[N_MEASURED];      /* PlantSettings.noise_std */
    PlantState state;
} PlantModel;

/* AuvmsPlantModel.__init__: 1, or 0 with the ParameterError's message. */
int plant_init(PlantModel *m, const PlantParameters *params, const PlantSettings *settings,
               char message[AUVMS_MESSAGE_SIZE]);

/* measured_quantities: (x, y, psi, u, v, r, q1, q2, dq1, dq2) of (q, qd). */
void measured_quantities(const double q[5], const double qd[5], double measured[N_MEASURED]);

/* AuvmsPlantModel.set_commands: thruster forces and joint torques, saturated (NaN passes). */
void plant_set_commands(PlantModel *m, const double thrust_cmd[N_THRUSTERS],
                        const double torque_cmd[N_JOINTS]);

/* AuvmsPlantModel._rk4: one classic RK4 sub-step h of all 26 states x into x_new, with the
   lags of thrusters, motors and sensors for h and the body wrench of the commands. */
void plant_rk4(const PlantModel *m, const double x[STATE_SIZE], double h, const LagRk4 lags[3],
               const double command_wrench[3], double x_new[STATE_SIZE]);

/* AuvmsPlantModel.step: advance by `step` seconds with the commands held. 1, or 0 with
   the SimulationError's message (the state unchanged) if the step needs more than
   max_substeps_per_step RK4 sub-steps (counted before each block) or the state is not
   finite after a block (where Python's math raises inside the block, C computes on to
   NaN: the same refusal). */
int plant_step(PlantModel *m, double step, char message[AUVMS_MESSAGE_SIZE]);

/* AuvmsPlantModel.true_measured_values */
void plant_true_measured(const PlantModel *m, double values[N_MEASURED]);

/* AuvmsPlantModel.measured_values: filtered quantities plus the noise held at the time; it
   moves the held noise sample forward, as in Python. */
void plant_measured(PlantModel *m, double values[N_MEASURED]);

/* AuvmsPlantModel.end_effector: true end-effector position and velocity. */
void plant_end_effector(const PlantModel *m, double position[2], double velocity[2]);

/* AuvmsPlantModel.actuator_outputs: actual thruster forces and joint torques. */
void plant_actuator_outputs(const PlantModel *m, double thrust[N_THRUSTERS],
                            double torque[N_JOINTS]);

/* AuvmsPlantModel.kinetic_energy */
double plant_kinetic_energy(const PlantModel *m);

#endif /* AUVMS_PLANT_H */
