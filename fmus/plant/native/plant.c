/* plant.c: transcribes auvmslib/plant.py (AuvmsPlantModel: __init__, initial_state,
   set_commands, _accelerations, _actuator_outputs, _turn_substeps, step, _rk4 and the
   outputs; measured_quantities, _saturated; SensorNoise.at with the counter-based
   generator of noise.h in place of numpy's). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "noise.h"
#include "parameters.h"
#include "plant.h"
#include "pymath.h"

void measured_quantities(const double q[5], const double qd[5], double measured[N_MEASURED])
{
    const double c = cos(q[2]), s = sin(q[2]);
    measured[0] = q[0];
    measured[1] = q[1];
    measured[2] = q[2];
    measured[3] = c * qd[0] + s * qd[1];
    measured[4] = -s * qd[0] + c * qd[1];
    measured[5] = qd[2];
    measured[6] = q[3];
    measured[7] = q[4];
    measured[8] = qd[3];
    measured[9] = qd[4];
}

/* AuvmsPlantModel.initial_state: at rest in the initial configuration, sensors settled. */
static void initial_state(const PlantSettings *s, double x[STATE_SIZE])
{
    const double c = cos(s->psi0), sn = sin(s->psi0);
    int i;
    for (i = 0; i < STATE_SIZE; i++) x[i] = 0.0;
    x[STATE_Q + 0] = s->x0;
    x[STATE_Q + 1] = s->y0;
    x[STATE_Q + 2] = s->psi0;
    x[STATE_Q + 3] = s->q1_0;
    x[STATE_Q + 4] = s->q2_0;
    x[STATE_QD + 0] = c * s->u0 - sn * s->v0;
    x[STATE_QD + 1] = sn * s->u0 + c * s->v0;
    x[STATE_QD + 2] = s->r0;
    x[STATE_QD + 3] = s->dq1_0;
    x[STATE_QD + 4] = s->dq2_0;
    measured_quantities(&x[STATE_Q], &x[STATE_QD], &x[STATE_SENSOR]);
}

int plant_init(PlantModel *m, const PlantParameters *params, const PlantSettings *settings,
               char message[AUVMS_MESSAGE_SIZE])
{
    const PlantSettings *s = settings;
    PlantState *state = &m->state;
    int i;
    if (!validate_parameters(params, message)) return 0;
    if (!validate_fields(settings, PLANT_SETTINGS_FIELDS, PLANT_SETTINGS_FIELD_COUNT, message)) {
        return 0;
    }
    m->params = *params;
    m->settings = *settings;
    dynamics_init(&m->dynamics, params, s->hydrodynamics);
    m->current[0] = s->hydrodynamics ? s->current_x : 0.0;
    m->current[1] = s->hydrodynamics ? s->current_y : 0.0;
    m->disturbance[0] = s->dist_X;
    m->disturbance[1] = s->dist_Y;
    m->disturbance[2] = s->dist_N;
    m->disturbance[3] = s->dist_tau1;
    m->disturbance[4] = s->dist_tau2;
    /* PlantSettings.noise_mean, noise_std; an int seed converts modulo 2^64. */
    m->noise_key = noise_stream_key((uint64_t)(int64_t)s->noise_seed);
    for (i = 0; i < N_MEASURED; i++) m->noise_mean[i] = 0.0;
    m->noise_mean[0] = m->noise_mean[1] = s->noise_pos_mean;
    m->noise_std[0] = m->noise_std[1] = s->noise_pos_std;
    m->noise_std[2] = s->noise_ang_std;
    m->noise_std[3] = m->noise_std[4] = s->noise_vel_std;
    m->noise_std[5] = s->noise_rate_std;
    m->noise_std[6] = m->noise_std[7] = s->noise_joint_std;
    m->noise_std[8] = m->noise_std[9] = s->noise_joint_rate_std;
    state->time = 0.0;
    initial_state(s, state->x);
    for (i = 0; i < N_THRUSTERS; i++) state->thrust_cmd[i] = 0.0;
    for (i = 0; i < N_JOINTS; i++) state->torque_cmd[i] = 0.0;
    state->noise_sample_index = -1;
    for (i = 0; i < N_MEASURED; i++) state->noise_value[i] = 0.0;
    return 1;
}

void plant_set_commands(PlantModel *m, const double thrust_cmd[N_THRUSTERS],
                        const double torque_cmd[N_JOINTS])
{
    int i;
    for (i = 0; i < N_THRUSTERS; i++) {
        m->state.thrust_cmd[i] = py_clip(thrust_cmd[i], m->params.thrust_max);
    }
    for (i = 0; i < N_JOINTS; i++) {
        m->state.torque_cmd[i] = py_clip(torque_cmd[i], m->params.torque_max);
    }
}

/* _accelerations: qdd at (q, qd) with the body-frame thruster wrench and joint torques. */
static void accelerations(const PlantModel *m, const double q[5], const double qd[5],
                          const double wrench[3], const double torque[2], double qdd[5])
{
    const double c = cos(q[2]), s = sin(q[2]);
    const double x_b = wrench[0], y_b = wrench[1], n = wrench[2];
    const double *d = m->disturbance;
    double tau[5];
    tau[0] = c * x_b - s * y_b + d[0];
    tau[1] = s * x_b + c * y_b + d[1];
    tau[2] = n + d[2];
    tau[3] = torque[0] + d[3];
    tau[4] = torque[1] + d[4];
    dynamics_accelerations(&m->dynamics, q, qd, tau, m->current, qdd);
}

/* _actuator_outputs of a state x: the lag states, or the commands if a lag is zero. */
static void actuator_outputs(const PlantModel *m, const double x[STATE_SIZE],
                             double thrust[N_THRUSTERS], double torque[N_JOINTS])
{
    const double *t = m->params.T_thruster > 0 ? &x[STATE_THRUST] : m->state.thrust_cmd;
    const double *j = m->params.T_motor > 0 ? &x[STATE_TORQUE] : m->state.torque_cmd;
    int i;
    for (i = 0; i < N_THRUSTERS; i++) thrust[i] = t[i];
    for (i = 0; i < N_JOINTS; i++) torque[i] = j[i];
}

void plant_rk4(const PlantModel *m, const double x[STATE_SIZE], double h, const LagRk4 lags[3],
               const double command_wrench[3], double x_new[STATE_SIZE])
{
    const LagRk4 *thrust_lag = &lags[0], *torque_lag = &lags[1], *sensor_lag = &lags[2];
    const double *gaps = thrust_lag->gaps, *torque_gaps = torque_lag->gaps;
    const double *cmd_torque = m->state.torque_cmd;
    const double weights[3] = {0.5 * h, 0.5 * h, h};
    const double x_c = command_wrench[0], y_c = command_wrench[1], n_c = command_wrench[2];
    double thrust[N_THRUSTERS], torque[N_JOINTS], wrench_f[3];
    double x_g, y_g, n_g, t1_c, t2_c, t1_g, t2_g, sixth;
    double stage_q[4][5], stage_qd[4][5], stage_qdd[4][5], sensed[4][N_MEASURED];
    int i, k;
    /* Actuator outputs at stage i: command - (command - output) * gaps[i]; linear in the
       forces, so the thrusters' body-frame wrench follows the same weights. */
    actuator_outputs(m, x, thrust, torque);
    dynamics_body_wrench(&m->dynamics, thrust, wrench_f);
    x_g = x_c - wrench_f[0];
    y_g = y_c - wrench_f[1];
    n_g = n_c - wrench_f[2];
    t1_c = cmd_torque[0];
    t2_c = cmd_torque[1];
    t1_g = t1_c - torque[0];
    t2_g = t2_c - torque[1];
    for (k = 0; k < 5; k++) {
        stage_q[0][k] = x[STATE_Q + k];
        stage_qd[0][k] = x[STATE_QD + k];
    }
    for (i = 0; i < 4; i++) {
        const double g = gaps[i], g_t = torque_gaps[i];
        const double wrench[3] = {x_c - x_g * g, y_c - y_g * g, n_c - n_g * g};
        const double joint_torque[2] = {t1_c - t1_g * g_t, t2_c - t2_g * g_t};
        accelerations(m, stage_q[i], stage_qd[i], wrench, joint_torque, stage_qdd[i]);
        if (i < 3) {
            for (k = 0; k < 5; k++) {
                stage_q[i + 1][k] = x[STATE_Q + k] + weights[i] * stage_qd[i][k];
                stage_qd[i + 1][k] = x[STATE_QD + k] + weights[i] * stage_qdd[i][k];
            }
        }
    }
    sixth = h / 6.0;
    for (k = 0; k < 5; k++) {
        x_new[STATE_Q + k] = x[STATE_Q + k] + sixth * (stage_qd[0][k] + 2.0 * stage_qd[1][k]
                                                       + 2.0 * stage_qd[2][k] + stage_qd[3][k]);
        x_new[STATE_QD + k] = x[STATE_QD + k]
                              + sixth * (stage_qdd[0][k] + 2.0 * stage_qdd[1][k]
                                         + 2.0 * stage_qdd[2][k] + stage_qdd[3][k]);
    }
    lag_advance(thrust_lag, &x[STATE_THRUST], m->state.thrust_cmd, N_THRUSTERS,
                &x_new[STATE_THRUST]);
    lag_advance(torque_lag, &x[STATE_TORQUE], cmd_torque, N_JOINTS, &x_new[STATE_TORQUE]);
    for (i = 0; i < 4; i++) measured_quantities(stage_q[i], stage_qd[i], sensed[i]);
    lag_advance_tracking(sensor_lag, &x[STATE_SENSOR], &sensed[0][0], N_MEASURED,
                         &x_new[STATE_SENSOR]);
}

/* AuvmsPlantModel._fastest_turn_rate: the fastest yaw rate of the three bodies. */
static double fastest_turn_rate(const double qd[5])
{
    return py_max(py_max(fabs(qd[2]), fabs(qd[2] + qd[3])), fabs(qd[2] + qd[3] + qd[4]));
}

/* AuvmsPlantModel._span */
static int span_text(const PlantModel *m, double step, char *text, size_t size)
{
    return snprintf(text, size, "in the step from t = %g s to t = %g s", m->state.time,
                    m->state.time + step);
}

/* AuvmsPlantModel._too_fast */
static void too_fast_message(const PlantModel *m, const double x[STATE_SIZE], double turns,
                             long index, double block, double step,
                             char message[AUVMS_MESSAGE_SIZE])
{
    const PlantParameters *p = &m->params;
    char span[96];
    span_text(m, step, span, sizeof span);
    snprintf(message, AUVMS_MESSAGE_SIZE,
             "the plant needs more than %d RK4 sub-steps (max_substeps_per_step) %s: at t = "
             "%g s the fastest body turns at %g rad/s, %g sub-steps of at most "
             "max_turn_per_substep = %g rad in the next %g s (raise max_substeps_per_step or "
             "shorten the communication step)", p->max_substeps_per_step, span,
             m->state.time + (double)index * block, fastest_turn_rate(&x[STATE_QD]), turns,
             p->max_turn_per_substep, block);
}

/* AuvmsPlantModel._diverged: the block's end time and the last finite values of q and qd. */
static void diverged_message(const PlantModel *m, const double x[STATE_SIZE], long index,
                             double block, double step, char message[AUVMS_MESSAGE_SIZE])
{
    char span[96], values[AUVMS_MESSAGE_SIZE];
    size_t used = 0;
    int i;
    span_text(m, step, span, sizeof span);
    values[0] = '\0';
    for (i = 0; i < 10 && used < sizeof values; i++) {
        used += (size_t)snprintf(values + used, sizeof values - used, "%s%s = %g",
                                 i > 0 ? ", " : "", STATE_NAMES[i], x[i]);
    }
    snprintf(message, AUVMS_MESSAGE_SIZE,
             "non-finite state at t = %g s %s (last finite state, at t = %g s: %s)",
             m->state.time + (double)(index + 1) * block, span,
             m->state.time + (double)index * block, values);
}

/* Whether all 26 values are finite. */
static int all_finite(const double x[STATE_SIZE])
{
    int i;
    for (i = 0; i < STATE_SIZE; i++) {
        if (!isfinite(x[i])) return 0;
    }
    return 1;
}

int plant_step(PlantModel *m, double step, char message[AUVMS_MESSAGE_SIZE])
{
    const PlantParameters *p = &m->params;
    const double budget = p->max_substeps_per_step;
    double x[STATE_SIZE], next[STATE_SIZE], command_wrench[3];
    double blocks, block, used = 0.0;
    long index;
    if (!isfinite(step)) {
        char text[PY_REPR_SIZE];
        snprintf(message, AUVMS_MESSAGE_SIZE, "the plant's step size must be finite, not %s",
                 py_repr(step, text));
        return 0;
    }
    if (!(step / p->h_max - 1e-9 <= budget)) {  /* every block takes at least one sub-step */
        char span[96];
        span_text(m, step, span, sizeof span);
        snprintf(message, AUVMS_MESSAGE_SIZE,
                 "the plant needs more than %d RK4 sub-steps (max_substeps_per_step) %s: %g "
                 "blocks of at most h_max = %g s (raise max_substeps_per_step or h_max, or "
                 "shorten the communication step)", p->max_substeps_per_step, span,
                 step / p->h_max, p->h_max);
        return 0;
    }
    blocks = py_max(1.0, ceil(step / p->h_max - 1e-9));
    block = step / blocks;
    dynamics_body_wrench(&m->dynamics, m->state.thrust_cmd, command_wrench); /* held */
    memcpy(x, m->state.x, sizeof x);
    for (index = 0; index < (long)blocks; index++) {
        /* _turns: sub-steps so that no body turns more than max_turn_per_substep in one */
        const double turns = fastest_turn_rate(&x[STATE_QD]) * block / p->max_turn_per_substep
                             - 1e-9;
        double n, h, substep;
        LagRk4 lags[3];
        if (!(used < budget && turns <= budget - used)) {
            too_fast_message(m, x, turns, index, block, step, message);
            return 0;
        }
        n = py_max(1.0, ceil(turns));
        used += n;
        h = block / n;
        lag_rk4_init(&lags[0], p->T_thruster, h);
        lag_rk4_init(&lags[1], p->T_motor, h);
        lag_rk4_init(&lags[2], p->T_sensor, h);
        memcpy(next, x, sizeof next);
        for (substep = 0; substep < n; substep++) {
            double stage_result[STATE_SIZE];
            plant_rk4(m, next, h, lags, command_wrench, stage_result);
            memcpy(next, stage_result, sizeof next);
        }
        if (!all_finite(next)) {
            diverged_message(m, x, index, block, step, message);
            return 0;
        }
        memcpy(x, next, sizeof x);
    }
    memcpy(m->state.x, x, sizeof x);
    m->state.time += step;
    return 1;
}

void plant_true_measured(const PlantModel *m, double values[N_MEASURED])
{
    measured_quantities(&m->state.x[STATE_Q], &m->state.x[STATE_QD], values);
}

/* SensorNoise.at: the noise held at time t, that of sample floor(t / period + 1e-9); the
   held sample moves only forward, as Python's loop over draws does. */
static const double *noise_at(PlantModel *m, double t)
{
    PlantState *s = &m->state;
    double index;
    int64_t sample;
    int j;
    if (!m->settings.noise_enabled) return s->noise_value;
    index = floor(t / m->params.sensor_period + 1e-9);
    /* Python's int has no limit; samples beyond +-2^63 (|t| > 9e16 s at 0.01 s) share the
       last one. */
    sample = index >= 9223372036854775807.0 ? INT64_MAX
             : index <= -9223372036854775807.0 ? INT64_MIN : (int64_t)index;
    if (sample > s->noise_sample_index) {
        double normals[N_MEASURED];
        noise_sample(m->noise_key, (uint64_t)sample, N_MEASURED, normals);
        for (j = 0; j < N_MEASURED; j++) {
            s->noise_value[j] = m->noise_mean[j] + m->noise_std[j] * normals[j];
        }
        s->noise_sample_index = sample;
    }
    return s->noise_value;
}

void plant_measured(PlantModel *m, double values[N_MEASURED])
{
    double sensed[N_MEASURED];
    const double *noise;
    int j;
    if (m->params.T_sensor > 0) {
        memcpy(sensed, &m->state.x[STATE_SENSOR], sizeof sensed);
    } else {
        plant_true_measured(m, sensed);
    }
    noise = noise_at(m, m->state.time);
    for (j = 0; j < N_MEASURED; j++) values[j] = sensed[j] + noise[j];
}

void plant_end_effector(const PlantModel *m, double position[2], double velocity[2])
{
    EndEffectorKinematics ee;
    end_effector_kinematics(&m->params, &m->state.x[STATE_Q], &m->state.x[STATE_QD], &ee);
    position[0] = ee.position[0];
    position[1] = ee.position[1];
    velocity[0] = ee.velocity[0];
    velocity[1] = ee.velocity[1];
}

void plant_actuator_outputs(const PlantModel *m, double thrust[N_THRUSTERS],
                            double torque[N_JOINTS])
{
    actuator_outputs(m, m->state.x, thrust, torque);
}

double plant_kinetic_energy(const PlantModel *m)
{
    return dynamics_kinetic_energy(&m->dynamics, &m->state.x[STATE_Q], &m->state.x[STATE_QD],
                                   m->current);
}
