/* pid.c: transcribes auvmslib.controllers.PidLaw. */
#include <math.h>

#include "parameters.h"
#include "pid.h"
#include "pymath.h"

int pid_init(PidLaw *law, const PidSettings *settings, char message[AUVMS_MESSAGE_SIZE])
{
    if (!validate_fields(settings, PID_SETTINGS_FIELDS, PID_SETTINGS_FIELD_COUNT, message)) {
        return 0;
    }
    law->settings = *settings;
    law->state.integral_e[0] = law->state.integral_e[1] = 0.0;
    return 1;
}

int pid_task_force(void *law_, const TaskState *ts, double step, double force[2],
                   double dist_est[2], char message[AUVMS_MESSAGE_SIZE])
{
    PidLaw *law = law_;
    const PidSettings *k = &law->settings;
    double integrated[2];
    int i;
    (void)message;
    for (i = 0; i < 2; i++) {
        const double integral = law->state.integral_e[i];
        double f = k->KP * ts->e[i] + k->KI * integral + k->KD * ts->edot[i];
        int integrate = 1;
        if (k->force_limit > 0) {
            if (k->anti_windup && fabs(f) > k->force_limit) {
                integrate = law_sign(ts->e[i]) != law_sign(f);
            }
            f = py_min(py_max(f, -k->force_limit), k->force_limit);
        }
        force[i] = f;
        integrated[i] = integrate ? integral + step * ts->e[i] : integral;
    }
    law->state.integral_e[0] = integrated[0];
    law->state.integral_e[1] = integrated[1];
    dist_est[0] = dist_est[1] = 0.0;
    return 1;
}
