/* cflc.h: the conventional two-input fuzzy controller per task axis (paper eq. 49, Table I:
   seven triangular sets per input, a 49-rule Toeplitz table, min as AND, max over rules of
   one output set, centre of gravity over singletons k/3); transcribes
   auvmslib.controllers.CflcLaw and the CFLC part of auvmslib/fuzzy.py. */
#ifndef AUVMS_CFLC_H
#define AUVMS_CFLC_H

#include "task_control.h"

/* fuzzy.cflc_output: U_CFLC in [-1, 1] for the normalized error e and error rate edot
   (clipped to [-1, 1]). 1, or 0 with fuzzy._fuzzify's message for a NaN input. */
int cflc_output(double e, double edot, double *output, char message[AUVMS_MESSAGE_SIZE]);

/* CflcLaw (no internal states) */
typedef struct CflcLaw {
    CflcSettings settings;
} CflcLaw;

/* CflcLaw.__init__: 1, or 0 with the ParameterError's message. */
int cflc_init(CflcLaw *law, const CflcSettings *settings, char message[AUVMS_MESSAGE_SIZE]);

/* CflcLaw.task_force (a TaskForceLaw on a CflcLaw): tau_ct = Kc U_CFLC per axis, no
   disturbance estimate. Refuses a NaN error or error rate. */
int cflc_task_force(void *law, const TaskState *state, double step, double force[2],
                    double dist_est[2], char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_CFLC_H */
