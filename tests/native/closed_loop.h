/* closed_loop.h: the closed loop trajectory -> controller -> plant in-process, in C;
   transcribes auvmslib/closed_loop.py (simulate): a Jacobi exchange at a fixed
   communication step, the controller's commands applied one step later. */
#ifndef AUVMS_CLOSED_LOOP_H
#define AUVMS_CLOSED_LOOP_H

#include "plant.h"
#include "task_control.h"
#include "trajectory.h"

/* The columns of one recorded row, in simulate's order: desired (6), measured (10),
   true (10), ee (2), ee_v (2), ee_m (2), thrust (4), torque (2), task_force (2),
   dist_est (2), kinetic_energy (1). */
#define CLOSED_LOOP_COLUMNS 43

/* simulate: rows 0 .. n_steps (n_steps = round(stop_time / step)) of CLOSED_LOOP_COLUMNS
   values each into rows; 1, or 0 with the message of the plant's or the controller's
   refusal. */
int closed_loop_simulate(PlantModel *plant, const Trajectory *trajectory,
                         const TaskSpaceController *machinery, TaskForceLaw law_force,
                         void *law, long n_steps, double step, double *rows,
                         char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_CLOSED_LOOP_H */
