/* task_control.h: the task-space machinery shared by the four controllers; transcribes
   auvmslib/control.py and the control-law frame of auvmslib/controllers.py (TaskController,
   ControllerOutput, _sign). From the measured state it computes the end effector's position
   and velocity and the nominal model's operational-space terms

       M_mu = (J M^-1 J^T)^-1,  H = M_mu (J M^-1 n(q, qd) - Jdot qd),  Jbar = M^-1 J^T M_mu,

   and maps a law's task force F to tau = J^T F + (I - J^T Jbar^T) tau_0 (tau_0 the
   null-space posture force), allocated to thrusters (body frame, pseudo-inverse of B) and
   joints, saturated. */
#ifndef AUVMS_TASK_CONTROL_H
#define AUVMS_TASK_CONTROL_H

#include "auvms_generated.h"
#include "dynamics.h"

/* TaskState: what a control law needs at one instant (all from the measured state). */
typedef struct TaskState {
    double q[5];             /* generalized coordinates (x, y, psi, q1, q2) */
    double qd[5];            /* generalized velocities (inertial xdot, ydot, r, dq1, dq2) */
    double mu[2];            /* end-effector position */
    double mud[2];           /* end-effector velocity J qd */
    double e[2];             /* mu_d - mu */
    double edot[2];          /* mud_d - mud */
    double mudd_d[2];        /* desired end-effector acceleration */
    double M_mu[2][2];       /* task inertia (nominal model) */
    double M_mu_inv[2][2];   /* its inverse, J M^-1 J^T */
    double H[2];             /* task bias (nominal model) */
} TaskState;

/* TaskTerms: the nominal model's terms at that instant that the force mapping needs. */
typedef struct TaskTerms {
    double mass[SPD5_PACKED];  /* M(q), packed */
    double bias[5];            /* n(q, qd) */
    double jac[2][5];          /* rows x and y of the end-effector Jacobian J */
    double jac_bar[2][5];      /* columns x and y of Jbar = M^-1 J^T M_mu */
} TaskTerms;

/* TaskSpaceController: the shared machinery of one controller. */
typedef struct TaskSpaceController {
    PlantParameters params;          /* the nominal parameters (kinematics, limits) */
    TaskControlSettings settings;
    AuvmsDynamics nominal;           /* the model: params scaled by model_scale */
    double B_pinv[N_THRUSTERS][3];   /* pseudo-inverse of the thruster matrix, per thruster */
    double rest_offset[2];           /* end effector of the rest pose from the vehicle */
} TaskSpaceController;

/* ControllerOutput: the controller FMU's outputs of one step. */
typedef struct ControllerOutput {
    double thrust[N_THRUSTERS];  /* thruster commands T1..T4 [N] */
    double torque[N_JOINTS];     /* joint torque commands [N m] */
    double task_force[2];        /* tau_ct [N] */
    double ee_measured[2];       /* end-effector position from the measured state [m] */
    double dist_est[2];          /* estimated lumped disturbance [N] (RSIFLC; zeros elsewhere) */
} ControllerOutput;

/* controllers._sign: 1.0, -1.0 or 0.0 (also for NaN). */
static inline double law_sign(double value)
{
    return value > 0 ? 1.0 : value < 0 ? -1.0 : 0.0;
}

/* control.mat2_vec: m v for a 2x2 m given as rows. */
static inline void mat2_vec(const double m[2][2], const double v[2], double mv[2])
{
    const double v0 = v[0], v1 = v[1];
    mv[0] = m[0][0] * v0 + m[0][1] * v1;
    mv[1] = m[1][0] * v0 + m[1][1] * v1;
}

/* control.generalized_state: (q, qd) from the measured (x, y, psi, u, v, r, q1, q2, dq1,
   dq2). */
void generalized_state(const double measured[N_MEASURED], double q[5], double qd[5]);

/* control.thruster_pseudo_inverse: pinv(B) in closed form, B B^T being diagonal. */
void thruster_pseudo_inverse(const PlantParameters *p, double pinv[N_THRUSTERS][3]);

/* TaskSpaceController.__init__: 1, or 0 with the ParameterError's message for parameters or
   settings out of their range. */
int task_space_init(TaskSpaceController *c, const PlantParameters *params,
                    const TaskControlSettings *settings, char message[AUVMS_MESSAGE_SIZE]);

/* TaskSpaceController.task_state: the TaskState and the terms kept for the force mapping
   (desired: xd, yd, vxd, vyd, axd, ayd). A singular J M^-1 J^T divides by zero (Python
   raises ZeroDivisionError; here the terms become inf or NaN); J has the identity in its
   vehicle columns, so it is not singular for a positive definite M. */
void task_state(const TaskSpaceController *c, const double desired[6],
                const double measured[N_MEASURED], TaskState *state, TaskTerms *terms);

/* TaskSpaceController.posture_force: tau_0 = M qdd_0 + n towards the task-consistent
   reference configuration. */
void posture_force(const TaskSpaceController *c, const double desired[6],
                   const TaskState *state, const TaskTerms *terms, double tau_0[5]);

/* TaskSpaceController.command: thruster and joint commands for the task force plus the
   null-space posture, saturated. */
void task_command(const TaskSpaceController *c, const double task_force[2],
                  const double desired[6], const TaskState *state, const TaskTerms *terms,
                  double thrust[N_THRUSTERS], double torque[N_JOINTS]);

/* A control law's task_force (RsiflcLaw.task_force, ...): writes tau_ct and the disturbance
   estimate and advances the law's internal states by `step`; 1, or 0 with a message if the
   law refuses its input. */
typedef int (*TaskForceLaw)(void *law, const TaskState *state, double step, double force[2],
                            double dist_est[2], char message[AUVMS_MESSAGE_SIZE]);

/* TaskController.step: commands from the inputs at the start of a step; advances the law's
   states. 1, or 0 with the law's message (the law's states then stay). */
int task_controller_step(const TaskSpaceController *machinery, TaskForceLaw law_force,
                         void *law, const double desired[6],
                         const double measured[N_MEASURED], double step,
                         ControllerOutput *out, char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_TASK_CONTROL_H */
