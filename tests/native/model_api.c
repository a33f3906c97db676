/* model_api.c: the native model code behind a flat interface for the tests' ctypes
   (tests/native_model.py): settings come as arrays of doubles in the order of the Python
   dataclass's fields (Booleans and Integers as whole numbers), results go to arrays. Test
   code only: the FMUs' glue is written against the model code itself. */
#include <stdlib.h>
#include <string.h>

#include "cflc.h"
#include "closed_loop.h"
#include "noise.h"
#include "parameters.h"
#include "pid.h"
#include "plant.h"
#include "rsiflc.h"
#include "smc.h"
#include "task_control.h"
#include "trajectory.h"

/* A settings struct from its field values, in field-table order. */
static void fill(void *settings, const AuvmsField *fields, size_t count, const double *values)
{
    size_t i;
    for (i = 0; i < count; i++) {
        char *member = (char *)settings + fields[i].offset;
        if (fields[i].kind == AUVMS_REAL) {
            *(double *)member = values[i];
        } else {
            *(int *)member = (int)values[i];
        }
    }
}

static PlantParameters plant_parameters(const double *values)
{
    PlantParameters p;
    fill(&p, PLANT_PARAMETERS_FIELDS, PLANT_PARAMETERS_FIELD_COUNT, values);
    return p;
}

void api_free(void *object) { free(object); }

size_t api_plant_state_size(void) { return sizeof(PlantState); }

/* -- dynamics ----------------------------------------------------------------------------- */
void *api_dynamics_new(const double *param_values, int hydrodynamics)
{
    AuvmsDynamics *d = malloc(sizeof *d);
    const PlantParameters p = plant_parameters(param_values);
    if (d) dynamics_init(d, &p, hydrodynamics);
    return d;
}

/* The masses (m_rb, m_a, m_total), geometry and damping coefficients: 9 + 9 + 9 + 5 + 10. */
void api_dynamics_constants(const AuvmsDynamics *d, double *out)
{
    memcpy(out, d->m_rb, sizeof d->m_rb);
    memcpy(out + 9, d->m_a, sizeof d->m_a);
    memcpy(out + 18, d->m_total, sizeof d->m_total);
    memcpy(out + 27, d->geometry, sizeof d->geometry);
    memcpy(out + 32, d->damping, sizeof d->damping);
}

/* The end effector's position (2), velocity (2), J rows (5, 5), Jdot qd (2). */
void api_end_effector_kinematics(const AuvmsDynamics *d, const double *q, const double *qd,
                                     double *out)
{
    EndEffectorKinematics ee;
    end_effector_kinematics(&d->params, q, qd, &ee);
    memcpy(out, ee.position, sizeof ee.position);
    memcpy(out + 2, ee.velocity, sizeof ee.velocity);
    memcpy(out + 4, ee.row_x, sizeof ee.row_x);
    memcpy(out + 9, ee.row_y, sizeof ee.row_y);
    memcpy(out + 14, ee.jdot_qd, sizeof ee.jdot_qd);
}

/* LagRk4 of (T, h): gaps (4), gap, weights (5). */
void api_lag_rk4(double time_constant, double h, double *out)
{
    LagRk4 lag;
    lag_rk4_init(&lag, time_constant, h);
    memcpy(out, lag.gaps, sizeof lag.gaps);
    out[4] = lag.gap;
    memcpy(out + 5, lag.weights, sizeof lag.weights);
}

/* -- plant -------------------------------------------------------------------------------- */
PlantModel *api_plant_new(const double *param_values, const double *settings_values,
                              char *message)
{
    PlantModel *m = malloc(sizeof *m);
    PlantSettings s;
    const PlantParameters p = plant_parameters(param_values);
    fill(&s, PLANT_SETTINGS_FIELDS, PLANT_SETTINGS_FIELD_COUNT, settings_values);
    if (m && !plant_init(m, &p, &s, message)) {
        free(m);
        return NULL;
    }
    return m;
}

/* Every output in the plant FMU's order: measured (10), true (10), ee (2), ee_v (2),
   thrust (4), torque (2), kinetic energy (1). */
void api_plant_outputs(PlantModel *m, double *out)
{
    plant_measured(m, out);
    plant_true_measured(m, out + 10);
    plant_end_effector(m, out + 20, out + 22);
    plant_actuator_outputs(m, out + 24, out + 28);
    out[30] = plant_kinetic_energy(m);
}

/* The time and the 26 states. */
void api_plant_get_x(const PlantModel *m, double *time, double *x)
{
    *time = m->state.time;
    memcpy(x, m->state.x, sizeof m->state.x);
}

void api_plant_set_x(PlantModel *m, const double *x)
{
    memcpy(m->state.x, x, sizeof m->state.x);
}

/* One RK4 sub-step h of x with the lags for h and the commands' wrench, as step() does. */
void api_plant_rk4(const PlantModel *m, const double *x, double h, double *x_new)
{
    LagRk4 lags[3];
    double wrench[3];
    lag_rk4_init(&lags[0], m->params.T_thruster, h);
    lag_rk4_init(&lags[1], m->params.T_motor, h);
    lag_rk4_init(&lags[2], m->params.T_sensor, h);
    dynamics_body_wrench(&m->dynamics, m->state.thrust_cmd, wrench);
    plant_rk4(m, x, h, lags, wrench, x_new);
}

void api_plant_snapshot(const PlantModel *m, PlantState *snapshot) { *snapshot = m->state; }

void api_plant_restore(PlantModel *m, const PlantState *snapshot) { m->state = *snapshot; }

/* -- trajectory --------------------------------------------------------------------------- */
Trajectory *api_trajectory_new(const double *values, char *message)
{
    Trajectory *t = malloc(sizeof *t);
    TrajectorySettings s;
    fill(&s, TRAJECTORY_SETTINGS_FIELDS, TRAJECTORY_SETTINGS_FIELD_COUNT, values);
    if (t && !trajectory_init(t, &s, message)) {
        free(t);
        return NULL;
    }
    return t;
}

/* -- controllers -------------------------------------------------------------------------- */
enum { LAW_RSIFLC, LAW_CFLC, LAW_SMC, LAW_PID };

typedef struct Controller {
    TaskSpaceController machinery;
    TaskForceLaw law_force;
    union { RsiflcLaw rsiflc; CflcLaw cflc; SmcLaw smc; PidLaw pid; } law;
} Controller;

/* A controller of law LAW_*, its Settings, TaskControlSettings and nominal PlantParameters
   as field values; NULL with the message if refused. */
Controller *api_controller_new(int law, const double *law_values, const double *task_values,
                                   const double *nominal_values, char *message)
{
    Controller *c = calloc(1, sizeof *c);
    TaskControlSettings task;
    const PlantParameters p = plant_parameters(nominal_values);
    int ok = c != NULL;
    fill(&task, TASK_CONTROL_SETTINGS_FIELDS, TASK_CONTROL_SETTINGS_FIELD_COUNT, task_values);
    ok = ok && task_space_init(&c->machinery, &p, &task, message);
    if (ok && law == LAW_RSIFLC) {
        RsiflcSettings s;
        fill(&s, RSIFLC_SETTINGS_FIELDS, RSIFLC_SETTINGS_FIELD_COUNT, law_values);
        ok = rsiflc_init(&c->law.rsiflc, &s, message);
        c->law_force = rsiflc_task_force;
    } else if (ok && law == LAW_CFLC) {
        CflcSettings s;
        fill(&s, CFLC_SETTINGS_FIELDS, CFLC_SETTINGS_FIELD_COUNT, law_values);
        ok = cflc_init(&c->law.cflc, &s, message);
        c->law_force = cflc_task_force;
    } else if (ok && law == LAW_SMC) {
        SmcSettings s;
        fill(&s, SMC_SETTINGS_FIELDS, SMC_SETTINGS_FIELD_COUNT, law_values);
        ok = smc_init(&c->law.smc, &s, message);
        c->law_force = smc_task_force;
    } else if (ok && law == LAW_PID) {
        PidSettings s;
        fill(&s, PID_SETTINGS_FIELDS, PID_SETTINGS_FIELD_COUNT, law_values);
        ok = pid_init(&c->law.pid, &s, message);
        c->law_force = pid_task_force;
    } else if (ok) {
        ok = 0;
    }
    if (!ok) {
        free(c);
        return NULL;
    }
    return c;
}

/* One step: thrust (4), torque (2), task force (2), ee measured (2), dist est (2). */
int api_controller_step(Controller *c, const double *desired, const double *measured,
                            double step, double *out, char *message)
{
    ControllerOutput o;
    if (!task_controller_step(&c->machinery, c->law_force, &c->law, desired, measured, step, &o,
                              message)) {
        return 0;
    }
    memcpy(out, o.thrust, sizeof o.thrust);
    memcpy(out + 4, o.torque, sizeof o.torque);
    memcpy(out + 6, o.task_force, sizeof o.task_force);
    memcpy(out + 8, o.ee_measured, sizeof o.ee_measured);
    memcpy(out + 10, o.dist_est, sizeof o.dist_est);
    return 1;
}

/* The law's internal states as four values (RSIFLC: integral_e, upsilon; PID: integral_e
   and two zeros; CFLC, SMC: zeros) into out, set from values first unless that is NULL. */
void api_controller_law_state(Controller *c, const double *values, double *out)
{
    double *slots[4] = {NULL, NULL, NULL, NULL};
    int i;
    if (c->law_force == rsiflc_task_force) {
        RsiflcState *s = &c->law.rsiflc.state;
        slots[0] = &s->integral_e[0]; slots[1] = &s->integral_e[1];
        slots[2] = &s->upsilon[0]; slots[3] = &s->upsilon[1];
    } else if (c->law_force == pid_task_force) {
        slots[0] = &c->law.pid.state.integral_e[0];
        slots[1] = &c->law.pid.state.integral_e[1];
    }
    for (i = 0; i < 4; i++) {
        if (slots[i] && values) *slots[i] = values[i];
        out[i] = slots[i] ? *slots[i] : 0.0;
    }
}

/* task_state and the terms, flattened: q (5), qd (5), mu, mud, e, edot, mudd_d (2 each),
   M_mu, M_mu_inv (4 each, by rows), H (2); mass (15), bias (5), jac (10), jac_bar (10). */
void api_task_state(const Controller *c, const double *desired, const double *measured,
                        double *out)
{
    TaskState s;
    TaskTerms t;
    double *o = out;
    task_state(&c->machinery, desired, measured, &s, &t);
    memcpy(o, s.q, sizeof s.q); o += 5;
    memcpy(o, s.qd, sizeof s.qd); o += 5;
    memcpy(o, s.mu, sizeof s.mu); o += 2;
    memcpy(o, s.mud, sizeof s.mud); o += 2;
    memcpy(o, s.e, sizeof s.e); o += 2;
    memcpy(o, s.edot, sizeof s.edot); o += 2;
    memcpy(o, s.mudd_d, sizeof s.mudd_d); o += 2;
    memcpy(o, s.M_mu, sizeof s.M_mu); o += 4;
    memcpy(o, s.M_mu_inv, sizeof s.M_mu_inv); o += 4;
    memcpy(o, s.H, sizeof s.H); o += 2;
    memcpy(o, t.mass, sizeof t.mass); o += 15;
    memcpy(o, t.bias, sizeof t.bias); o += 5;
    memcpy(o, t.jac, sizeof t.jac); o += 10;
    memcpy(o, t.jac_bar, sizeof t.jac_bar);
}

/* posture_force and command of a task force at the task state of (desired, measured):
   tau_0 (5), thrust (4), torque (2). */
void api_task_command(const Controller *c, const double *task_force, const double *desired,
                          const double *measured, double *out)
{
    TaskState s;
    TaskTerms t;
    task_state(&c->machinery, desired, measured, &s, &t);
    posture_force(&c->machinery, desired, &s, &t, out);
    task_command(&c->machinery, task_force, desired, &s, &t, out + 5, out + 9);
}

/* -- noise -------------------------------------------------------------------------------- */
/* Samples first .. first + count - 1 of `channels` channels each, row by row. */
void api_noise_samples(uint64_t key, uint64_t first, long count, int channels, double *out)
{
    long k;
    for (k = 0; k < count; k++) noise_sample(key, first + (uint64_t)k, channels, out + k * channels);
}

/* -- closed loop -------------------------------------------------------------------------- */
int api_closed_loop(PlantModel *plant, const Trajectory *trajectory, Controller *c,
                        long n_steps, double step, double *rows, char *message)
{
    return closed_loop_simulate(plant, trajectory, &c->machinery, c->law_force, &c->law, n_steps,
                                step, rows, message);
}
