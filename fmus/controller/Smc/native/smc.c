/* smc.c: transcribes auvmslib.controllers.SmcLaw. */
#include "parameters.h"
#include "pymath.h"
#include "smc.h"

int smc_init(SmcLaw *law, const SmcSettings *settings, char message[AUVMS_MESSAGE_SIZE])
{
    if (!validate_fields(settings, SMC_SETTINGS_FIELDS, SMC_SETTINGS_FIELD_COUNT, message)) {
        return 0;
    }
    law->settings = *settings;
    return 1;
}

int smc_task_force(void *law_, const TaskState *ts, double step, double force[2],
                   double dist_est[2], char message[AUVMS_MESSAGE_SIZE])
{
    const SmcLaw *law = law_;
    const SmcSettings *k = &law->settings;
    double reference[2], inertial[2];
    int i;
    (void)step;
    (void)message;
    for (i = 0; i < 2; i++) {
        const double sigma = ts->edot[i] + k->sliding_lambda * ts->e[i];
        const double switching = k->boundary_layer == 0
            ? law_sign(sigma)
            : py_min(py_max(sigma / k->boundary_layer, -1.0), 1.0);
        reference[i] = ts->mudd_d[i] + k->Ks1 * sigma + k->Ks2 * switching;
    }
    mat2_vec(ts->M_mu, reference, inertial);
    force[0] = inertial[0] + ts->H[0];
    force[1] = inertial[1] + ts->H[1];
    dist_est[0] = dist_est[1] = 0.0;
    return 1;
}
