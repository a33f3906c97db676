/* cflc.c: transcribes auvmslib.fuzzy (_fuzzify, _saturated, cflc_output) and
   auvmslib.controllers.CflcLaw. */
#include <math.h>
#include <stdio.h>

#include "cflc.h"
#include "parameters.h"
#include "pymath.h"

/* _fuzzify: the index of the lower of the two sets x (clipped to [-1, 1]) belongs to, and
   its membership in the set above; 0 for NaN. */
static int fuzzify(double x, int *lower, double *upper_membership,
                   char message[AUVMS_MESSAGE_SIZE])
{
    double scaled, floor_scaled;
    if (x != x) {
        snprintf(message, AUVMS_MESSAGE_SIZE,
                 "CFLC input is NaN: check the error and its rate fed to the controller");
        return 0;
    }
    scaled = CFLC_LEVELS * py_min(py_max(x, -1.0), 1.0);
    floor_scaled = floor(scaled);
    *lower = floor_scaled < CFLC_LEVELS - 1 ? (int)floor_scaled : CFLC_LEVELS - 1;
    *upper_membership = scaled - *lower;
    return 1;
}

/* _saturated: an output-set index limited to -CFLC_LEVELS .. CFLC_LEVELS. */
static int saturated(int k)
{
    return k < -CFLC_LEVELS ? -CFLC_LEVELS : k > CFLC_LEVELS ? CFLC_LEVELS : k;
}

int cflc_output(double e, double edot, double *output, char message[AUVMS_MESSAGE_SIZE])
{
    int i, j, k_low, k_mid, k_high;
    double e_upper, edot_upper, e_lower, edot_lower, low, mid, high;
    if (!fuzzify(e, &i, &e_upper, message) || !fuzzify(edot, &j, &edot_upper, message)) {
        return 0;
    }
    e_lower = 1.0 - e_upper;
    edot_lower = 1.0 - edot_upper;
    low = py_min(e_lower, edot_lower);                                              /* (i, j) */
    mid = py_max(py_min(e_lower, edot_upper), py_min(e_upper, edot_lower)); /* (i, j+1), (i+1, j) */
    high = py_min(e_upper, edot_upper);                                     /* (i+1, j+1) */
    k_low = saturated(i + j);
    k_mid = saturated(i + j + 1);
    k_high = saturated(i + j + 2);
    if (k_high == k_mid) {
        mid = py_max(mid, high);
        high = 0.0;
    }
    if (k_low == k_mid) {
        mid = py_max(mid, low);
        low = 0.0;
    }
    /* low + mid + high >= 0.5: each input has a membership >= 0.5 in one of its two sets. */
    *output = (k_low * low + k_mid * mid + k_high * high) / (CFLC_LEVELS * (low + mid + high));
    return 1;
}

int cflc_init(CflcLaw *law, const CflcSettings *settings, char message[AUVMS_MESSAGE_SIZE])
{
    if (!validate_fields(settings, CFLC_SETTINGS_FIELDS, CFLC_SETTINGS_FIELD_COUNT, message)) {
        return 0;
    }
    law->settings = *settings;
    return 1;
}

int cflc_task_force(void *law_, const TaskState *ts, double step, double force[2],
                    double dist_est[2], char message[AUVMS_MESSAGE_SIZE])
{
    const CflcLaw *law = law_;
    const CflcSettings *k = &law->settings;
    double output[2];
    int i;
    (void)step;
    for (i = 0; i < 2; i++) {
        if (!cflc_output(ts->e[i] / k->e_scale, ts->edot[i] / k->edot_scale, &output[i],
                         message)) {
            return 0;
        }
    }
    for (i = 0; i < 2; i++) {
        force[i] = k->Kc * output[i];
        dist_est[i] = 0.0;
    }
    return 1;
}
