/* rsiflc.h: robust single-input fuzzy logic control (paper eqs. 24, 27, 35, 36, with the
   disturbance estimator corrected so that d(taudis_hat)/dt = Gamma M_mu^-1 (tau_dis -
   taudis_hat)) and its SIFLC lookup (Table III); transcribes auvmslib.controllers.RsiflcLaw
   and the SIFLC part of auvmslib/fuzzy.py. */
#ifndef AUVMS_RSIFLC_H
#define AUVMS_RSIFLC_H

#include "task_control.h"

/* fuzzy.siflc_minus_u: -U_SIFLC of a signed distance ds, the piecewise-linear Table III
   surface, increasing, saturating at +-0.99 for |ds| >= 0.7; NaN for NaN. */
double siflc_minus_u(double ds);

/* fuzzy.siflc_u: U_SIFLC = -siflc_minus_u(ds). */
double siflc_u(double ds);

/* RsiflcLaw.state: the integral of e and the estimator state upsilon, per task axis. */
typedef struct RsiflcState {
    double integral_e[2];
    double upsilon[2];
} RsiflcState;

typedef struct RsiflcLaw {
    RsiflcSettings settings;
    RsiflcState state;
} RsiflcLaw;

/* RsiflcLaw.__init__: 1, or 0 with the ParameterError's message. */
int rsiflc_init(RsiflcLaw *law, const RsiflcSettings *settings,
                char message[AUVMS_MESSAGE_SIZE]);

/* RsiflcLaw.task_force (a TaskForceLaw on a RsiflcLaw): (tau_ct, taudis_hat), then the
   internal states advance by `step`. Never refuses. */
int rsiflc_task_force(void *law, const TaskState *state, double step, double force[2],
                      double dist_est[2], char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_RSIFLC_H */
