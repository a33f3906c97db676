/* lag.c: transcribes auvmslib.plant.LagRk4 (__init__, advance, advance_tracking). */
#include "lag.h"

void lag_rk4_init(LagRk4 *lag, double time_constant, double h)
{
    const double a = time_constant > 0 ? h / time_constant : 0.0;
    const double stage_weights[3] = {0.5 * a, 0.5 * a, a};
    double x[5], stage[5], errors[4][5];
    int i, k;
    lag->active = time_constant > 0;
    lag->gaps[0] = 1.0;
    for (i = 0; i < 3; i++) lag->gaps[i + 1] = 1.0 - stage_weights[i] * lag->gaps[i];
    lag->gap = 1.0 - a / 6.0 * (lag->gaps[0] + 2.0 * lag->gaps[1] + 2.0 * lag->gaps[2]
                                + lag->gaps[3]);
    /* The same recurrence on the coefficients of (x, y_1, y_2, y_3, y_4): x and the first
       stage are unit(0); stage i's error is unit(i + 1) - stage. */
    for (k = 0; k < 5; k++) x[k] = stage[k] = k == 0 ? 1.0 : 0.0;
    for (i = 0; i < 4; i++) {
        for (k = 0; k < 5; k++) errors[i][k] = (k == i + 1 ? 1.0 : 0.0) - stage[k];
        if (i < 3) {
            for (k = 0; k < 5; k++) stage[k] = x[k] + stage_weights[i] * errors[i][k];
        }
    }
    for (k = 0; k < 5; k++) {
        lag->weights[k] = x[k] + a / 6.0 * (errors[0][k] + 2.0 * errors[1][k]
                                            + 2.0 * errors[2][k] + errors[3][k]);
    }
}

void lag_advance(const LagRk4 *lag, const double *state, const double *target, int count,
                 double *result)
{
    int j;
    for (j = 0; j < count; j++) {
        result[j] = lag->active ? target[j] - (target[j] - state[j]) * lag->gap : state[j];
    }
}

void lag_advance_tracking(const LagRk4 *lag, const double *state, const double *stage_targets,
                          int count, double *result)
{
    const double *w = lag->weights;
    int j;
    for (j = 0; j < count; j++) {
        result[j] = lag->active
            ? w[0] * state[j] + w[1] * stage_targets[j] + w[2] * stage_targets[count + j]
              + w[3] * stage_targets[2 * count + j] + w[4] * stage_targets[3 * count + j]
            : state[j];
    }
}
