/* pid.h: PID per task axis (paper eq. 50) with an optional force limit and
   conditional-integration anti-windup; transcribes auvmslib.controllers.PidLaw. */
#ifndef AUVMS_PID_H
#define AUVMS_PID_H

#include "task_control.h"

/* PidLaw.state: the integral of e per task axis. */
typedef struct PidState {
    double integral_e[2];
} PidState;

typedef struct PidLaw {
    PidSettings settings;
    PidState state;
} PidLaw;

/* PidLaw.__init__: 1, or 0 with the ParameterError's message. */
int pid_init(PidLaw *law, const PidSettings *settings, char message[AUVMS_MESSAGE_SIZE]);

/* PidLaw.task_force (a TaskForceLaw on a PidLaw): KP e + KI integral + KD edot per axis,
   limited to +-force_limit if that is > 0; then the integral advances by `step` (not while
   anti_windup holds it). Never refuses. */
int pid_task_force(void *law, const TaskState *state, double step, double force[2],
                   double dist_est[2], char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_PID_H */
