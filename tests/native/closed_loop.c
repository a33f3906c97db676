/* closed_loop.c: transcribes auvmslib.closed_loop.simulate. */
#include <string.h>

#include "closed_loop.h"

int closed_loop_simulate(PlantModel *plant, const Trajectory *trajectory,
                         const TaskSpaceController *machinery, TaskForceLaw law_force,
                         void *law, long n_steps, double step, double *rows,
                         char message[AUVMS_MESSAGE_SIZE])
{
    double thrust_cmd[N_THRUSTERS] = {0.0}, torque_cmd[N_JOINTS] = {0.0};
    ControllerOutput output;
    int have_output = 0;
    long k;
    for (k = 0; k <= n_steps; k++) {
        /* The time as a trajectory FMU computes it: the last communication point plus the
           step. */
        const double t = k == 0 ? 0.0 : (double)(k - 1) * step + step;
        double *row = rows + k * CLOSED_LOOP_COLUMNS;
        double desired[6], measured[N_MEASURED];
        trajectory_desired(trajectory, t, desired);
        plant_measured(plant, measured);
        memcpy(row, desired, sizeof desired);
        memcpy(row + 6, measured, sizeof measured);
        plant_true_measured(plant, row + 16);
        plant_end_effector(plant, row + 26, row + 28);
        plant_actuator_outputs(plant, row + 32, row + 36);
        memset(row + 30, 0, 2 * sizeof(double));
        memset(row + 38, 0, 4 * sizeof(double));
        if (have_output) {
            memcpy(row + 30, output.ee_measured, sizeof output.ee_measured);
            memcpy(row + 38, output.task_force, sizeof output.task_force);
            memcpy(row + 40, output.dist_est, sizeof output.dist_est);
        }
        row[42] = plant_kinetic_energy(plant);
        if (k == n_steps) break;
        plant_set_commands(plant, thrust_cmd, torque_cmd);
        if (!task_controller_step(machinery, law_force, law, desired, measured, step, &output,
                                  message)) {
            return 0;
        }
        have_output = 1;
        if (!plant_step(plant, step, message)) return 0;
        memcpy(thrust_cmd, output.thrust, sizeof thrust_cmd);
        memcpy(torque_cmd, output.torque, sizeof torque_cmd);
    }
    return 1;
}
