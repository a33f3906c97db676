/* smc.h: sliding-mode control (paper eq. 51) with an optional boundary layer; transcribes
   auvmslib.controllers.SmcLaw. */
#ifndef AUVMS_SMC_H
#define AUVMS_SMC_H

#include "task_control.h"

/* SmcLaw (no internal states) */
typedef struct SmcLaw {
    SmcSettings settings;
} SmcLaw;

/* SmcLaw.__init__: 1, or 0 with the ParameterError's message. */
int smc_init(SmcLaw *law, const SmcSettings *settings, char message[AUVMS_MESSAGE_SIZE]);

/* SmcLaw.task_force (a TaskForceLaw on a SmcLaw): tau_ct = M_mu (mudd_d + Ks1 sigma +
   Ks2 sign(sigma)) + H, sigma = edot + lambda e; sign(sigma) becomes sigma / phi clipped
   to [-1, 1] with a boundary layer phi > 0. Never refuses. */
int smc_task_force(void *law, const TaskState *state, double step, double force[2],
                   double dist_est[2], char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_SMC_H */
