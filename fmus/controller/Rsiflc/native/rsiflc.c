/* rsiflc.c: transcribes auvmslib.fuzzy.siflc_minus_u and siflc_u (the scalar path, which is
   np.interp's arithmetic) and auvmslib.controllers.RsiflcLaw. */
#include <math.h>

#include "parameters.h"
#include "pymath.h"
#include "rsiflc.h"

double siflc_minus_u(double ds)
{
    const double *d = SIFLC_TABLE_DS, *u = SIFLC_TABLE_MINUS_U;
    int lo = 0, hi = SIFLC_TABLE_SIZE, j;
    if (ds >= d[SIFLC_TABLE_SIZE - 1]) return u[SIFLC_TABLE_SIZE - 1];
    if (ds < d[0]) return u[0];
    if (ds != ds) return NAN;
    /* j = bisect_right(d, ds) - 1; then np.interp's slope times the offset plus u[j]. */
    while (lo < hi) {
        const int mid = (lo + hi) / 2;
        if (ds < d[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    j = lo - 1;
    return (u[j + 1] - u[j]) / (d[j + 1] - d[j]) * (ds - d[j]) + u[j];
}

double siflc_u(double ds)
{
    return -siflc_minus_u(ds);
}

int rsiflc_init(RsiflcLaw *law, const RsiflcSettings *settings,
                char message[AUVMS_MESSAGE_SIZE])
{
    int i;
    if (!validate_fields(settings, RSIFLC_SETTINGS_FIELDS, RSIFLC_SETTINGS_FIELD_COUNT,
                         message)) {
        return 0;
    }
    law->settings = *settings;
    for (i = 0; i < 2; i++) law->state.integral_e[i] = 0.0;
    law->state.upsilon[0] = settings->upsilon0_x;
    law->state.upsilon[1] = settings->upsilon0_y;
    return 1;
}

int rsiflc_task_force(void *law_, const TaskState *ts, double step, double force[2],
                      double dist_est[2], char message[AUVMS_MESSAGE_SIZE])
{
    RsiflcLaw *law = law_;
    const RsiflcSettings *k = &law->settings;
    const double *integral = law->state.integral_e, *upsilon = law->state.upsilon;
    const double lam = k->Lambda, gamma = k->Gamma;
    const double scale = k->k1 / sqrt(1.0 + py_pow(k->chi, 2.0));
    const double *e = ts->e, *edot = ts->edot, *mud = ts->mud, *h_mu = ts->H;
    double sliding[2], u_siflc[2], mudd_r[2], dist_hat[2], inertial[2], estimator[2];
    double correction[2], residual[2], integral_new[2], upsilon_new[2];
    int i;
    (void)message;
    /* The augmented sliding variable (24) takes the place of edot + chi e in the signed
       distance (19); normalized by k1, looked up in Table III, scaled back by k2. */
    for (i = 0; i < 2; i++) {
        sliding[i] = edot[i] + 2.0 * lam * e[i] + py_pow(lam, 2.0) * integral[i];
        u_siflc[i] = k->k2 * siflc_u(scale * sliding[i]);
        mudd_r[i] = ts->mudd_d[i] + 2.0 * lam * edot[i] + py_pow(lam, 2.0) * e[i];
        dist_hat[i] = upsilon[i] + gamma * mud[i];
    }
    mat2_vec(ts->M_mu, mudd_r, inertial);
    for (i = 0; i < 2; i++) {
        force[i] = inertial[i] - k->Kc * u_siflc[i] - dist_hat[i] + h_mu[i];
        residual[i] = force[i] + dist_hat[i] - h_mu[i];
    }
    /* d(upsilon)/dt = -Gamma M_mu^-1 (tau_ct + upsilon + Gamma mud - H) + M_mu^-1 U */
    mat2_vec(ts->M_mu_inv, residual, estimator);
    mat2_vec(ts->M_mu_inv, u_siflc, correction);
    for (i = 0; i < 2; i++) {
        integral_new[i] = integral[i] + step * e[i];
        upsilon_new[i] = upsilon[i] + step * (-gamma * estimator[i] + correction[i]);
        dist_est[i] = dist_hat[i];
    }
    for (i = 0; i < 2; i++) {
        law->state.integral_e[i] = integral_new[i];
        law->state.upsilon[i] = upsilon_new[i];
    }
    return 1;
}
