/* task_control.c: transcribes auvmslib/control.py (generalized_state, _dot,
   _clip, thruster_pseudo_inverse, TaskSpaceController.__init__, task_state, posture_force,
   command) and auvmslib.controllers.TaskController.step. */
#include <math.h>
#include <string.h>

#include "parameters.h"
#include "pymath.h"
#include "task_control.h"

void generalized_state(const double measured[N_MEASURED], double q[5], double qd[5])
{
    const double x = measured[0], y = measured[1], psi = measured[2], u = measured[3];
    const double v = measured[4], r = measured[5], q1 = measured[6], q2 = measured[7];
    const double dq1 = measured[8], dq2 = measured[9];
    const double c = cos(psi), s = sin(psi);
    q[0] = x; q[1] = y; q[2] = psi; q[3] = q1; q[4] = q2;
    qd[0] = c * u - s * v; qd[1] = s * u + c * v; qd[2] = r; qd[3] = dq1; qd[4] = dq2;
}

/* _dot */
static double dot5(const double a[5], const double b[5])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4];
}

void thruster_pseudo_inverse(const PlantParameters *p, double pinv[N_THRUSTERS][3])
{
    const double ty = p->thruster_y, tx = p->thruster_x;
    const double yaw = 2.0 * (ty * ty + tx * tx);
    /* validate_parameters refuses tx = ty = 0 */
    pinv[0][0] = 0.5; pinv[0][1] = 0.0; pinv[0][2] = -ty / yaw;
    pinv[1][0] = 0.5; pinv[1][1] = 0.0; pinv[1][2] = ty / yaw;
    pinv[2][0] = 0.0; pinv[2][1] = 0.5; pinv[2][2] = tx / yaw;
    pinv[3][0] = 0.0; pinv[3][1] = 0.5; pinv[3][2] = -tx / yaw;
}

int task_space_init(TaskSpaceController *c, const PlantParameters *params,
                    const TaskControlSettings *settings, char message[AUVMS_MESSAGE_SIZE])
{
    const TaskControlSettings *s = settings;
    const PlantParameters *p = params;
    PlantParameters model;
    double a1, a12, rest_x, rest_y, cs, sn;
    if (!validate_parameters(params, message)) return 0;
    if (!validate_fields(settings, TASK_CONTROL_SETTINGS_FIELDS,
                         TASK_CONTROL_SETTINGS_FIELD_COUNT, message)) {
        return 0;
    }
    c->params = *params;
    c->settings = *settings;
    model = scaled_parameters(params, settings->model_scale);
    dynamics_init(&c->nominal, &model, 1);
    thruster_pseudo_inverse(params, c->B_pinv);
    a1 = s->rest_q1;
    a12 = s->rest_q1 + s->rest_q2;
    /* End-effector offset of the rest pose in the body frame, then turned by rest_psi. */
    rest_x = p->base_x + p->l1 * cos(a1) + p->l2 * cos(a12);
    rest_y = p->base_y + p->l1 * sin(a1) + p->l2 * sin(a12);
    cs = cos(s->rest_psi);
    sn = sin(s->rest_psi);
    c->rest_offset[0] = cs * rest_x - sn * rest_y;
    c->rest_offset[1] = sn * rest_x + cs * rest_y;
    return 1;
}

void task_state(const TaskSpaceController *c, const double desired[6],
                const double measured[N_MEASURED], TaskState *state, TaskTerms *terms)
{
    static const double no_current[2] = {0.0, 0.0};
    EndEffectorKinematics ee;
    double factors[SPD5_FACTORS], minv_jx[5], minv_jy[5], minv_n[5], h_rhs[2];
    double a00, a01, a11, det, m00, m01, m11;
    int k;
    generalized_state(measured, state->q, state->qd);
    dynamics_terms(&c->nominal, state->q, state->qd, no_current, 1, terms->mass, terms->bias);
    end_effector_kinematics(&c->params, state->q, state->qd, &ee);
    spd5_factor(terms->mass, factors);
    spd5_solve(factors, ee.row_x, minv_jx);
    spd5_solve(factors, ee.row_y, minv_jy);
    spd5_solve(factors, terms->bias, minv_n);
    /* M_mu^-1 = J M^-1 J^T (symmetric), M_mu its 2x2 inverse. */
    a00 = dot5(ee.row_x, minv_jx);
    a01 = dot5(ee.row_x, minv_jy);
    a11 = dot5(ee.row_y, minv_jy);
    det = a00 * a11 - a01 * a01;
    m00 = a11 / det;
    m01 = -a01 / det;
    m11 = a00 / det;
    {
        const double m_mu[2][2] = {{m00, m01}, {m01, m11}};
        h_rhs[0] = dot5(ee.row_x, minv_n) - ee.jdot_qd[0];
        h_rhs[1] = dot5(ee.row_y, minv_n) - ee.jdot_qd[1];
        mat2_vec(m_mu, h_rhs, state->H);
        memcpy(state->M_mu, m_mu, sizeof m_mu);
    }
    for (k = 0; k < 5; k++) {
        terms->jac[0][k] = ee.row_x[k];
        terms->jac[1][k] = ee.row_y[k];
        terms->jac_bar[0][k] = minv_jx[k] * m00 + minv_jy[k] * m01;
        terms->jac_bar[1][k] = minv_jx[k] * m01 + minv_jy[k] * m11;
    }
    state->mu[0] = ee.position[0]; state->mu[1] = ee.position[1];
    state->mud[0] = ee.velocity[0]; state->mud[1] = ee.velocity[1];
    state->e[0] = desired[0] - ee.position[0];
    state->e[1] = desired[1] - ee.position[1];
    state->edot[0] = desired[2] - ee.velocity[0];
    state->edot[1] = desired[3] - ee.velocity[1];
    state->mudd_d[0] = desired[4];
    state->mudd_d[1] = desired[5];
    state->M_mu_inv[0][0] = a00; state->M_mu_inv[0][1] = a01;
    state->M_mu_inv[1][0] = a01; state->M_mu_inv[1][1] = a11;
}

void posture_force(const TaskSpaceController *c, const double desired[6],
                   const TaskState *state, const TaskTerms *terms, double tau_0[5])
{
    const TaskControlSettings *s = &c->settings;
    const double kp = s->posture_kp, kd = s->posture_kd;
    const double *q = state->q, *v = state->qd;
    double qdd_0[5], m[5];
    int k;
    /* qdd_0 = qdd_ref + kp (q_ref - q) + kd (qd_ref - qd), with q_ref = (desired - rest
       offset, rest_psi, rest_q1, rest_q2), qd_ref = (vd, 0, 0, 0), qdd_ref = (ad, 0, 0, 0). */
    qdd_0[0] = desired[4] + kp * (desired[0] - c->rest_offset[0] - q[0])
               + kd * (desired[2] - v[0]);
    qdd_0[1] = desired[5] + kp * (desired[1] - c->rest_offset[1] - q[1])
               + kd * (desired[3] - v[1]);
    qdd_0[2] = kp * (s->rest_psi - q[2]) - kd * v[2];
    qdd_0[3] = kp * (s->rest_q1 - q[3]) - kd * v[3];
    qdd_0[4] = kp * (s->rest_q2 - q[4]) - kd * v[4];
    spd5_multiply(terms->mass, qdd_0, m);
    for (k = 0; k < 5; k++) tau_0[k] = m[k] + terms->bias[k];
}

void task_command(const TaskSpaceController *c, const double task_force[2],
                  const double desired[6], const TaskState *state, const TaskTerms *terms,
                  double thrust[N_THRUSTERS], double torque[N_JOINTS])
{
    const PlantParameters *p = &c->params;
    double tau_0[5], tau[5], f_x, f_y, cs, sn, x_b, y_b, n_b;
    int k;
    posture_force(c, desired, state, terms, tau_0);
    /* J^T (F - Jbar^T tau_0) + tau_0 */
    f_x = task_force[0] - dot5(terms->jac_bar[0], tau_0);
    f_y = task_force[1] - dot5(terms->jac_bar[1], tau_0);
    for (k = 0; k < 5; k++) tau[k] = terms->jac[0][k] * f_x + terms->jac[1][k] * f_y + tau_0[k];
    cs = cos(state->q[2]);
    sn = sin(state->q[2]);
    x_b = cs * tau[0] + sn * tau[1];
    y_b = -sn * tau[0] + cs * tau[1];
    n_b = tau[2];
    for (k = 0; k < N_THRUSTERS; k++) {
        const double *b = c->B_pinv[k];
        thrust[k] = py_clip(b[0] * x_b + b[1] * y_b + b[2] * n_b, p->thrust_max);
    }
    torque[0] = py_clip(tau[3], p->torque_max);
    torque[1] = py_clip(tau[4], p->torque_max);
}

int task_controller_step(const TaskSpaceController *machinery, TaskForceLaw law_force,
                         void *law, const double desired[6],
                         const double measured[N_MEASURED], double step,
                         ControllerOutput *out, char message[AUVMS_MESSAGE_SIZE])
{
    TaskState state;
    TaskTerms terms;
    task_state(machinery, desired, measured, &state, &terms);
    if (!law_force(law, &state, step, out->task_force, out->dist_est, message)) return 0;
    task_command(machinery, out->task_force, desired, &state, &terms, out->thrust, out->torque);
    out->ee_measured[0] = state.mu[0];
    out->ee_measured[1] = state.mu[1];
    return 1;
}
