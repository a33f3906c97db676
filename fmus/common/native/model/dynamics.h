/* dynamics.h: equations of motion of the planar AUVMS in q = (x, y, psi, q1, q2),
       M(q) qdd + C(q, qd_r) qd_r + D(q, qd_r) qd_r + g(q) = tau + tau_dis,
   qd_r = qd - (Vc, 0, 0, 0); transcribes the closed forms of auvmslib/dynamics.py (the
   module's docstring derives them: Fossen's m2c Coriolis and Munk moment per body, linear
   plus quadratic vehicle damping, the links' cross-flow drag, g = 0 in this plane). */
#ifndef AUVMS_DYNAMICS_H
#define AUVMS_DYNAMICS_H

#include "auvms_generated.h"
#include "spd5.h"

#define ARM_ROWS 18

/* AuvmsDynamics: M, C, D, g and the actuator maps for one parameter set. */
typedef struct AuvmsDynamics {
    PlantParameters params;
    int hydrodynamics;       /* 0: no added mass, no damping, no current */
    /* Diagonal body masses (surge / axial, sway / transverse, yaw) of the vehicle, link 1,
       link 2, in a row: the rows of Python's arrays, ravelled. */
    double m_rb[9];          /* rigid body */
    double m_a[9];           /* added mass (zeros without hydrodynamics) */
    double m_total[9];       /* m_rb + m_a */
    double geometry[5];      /* base_x, base_y, l1 / 2, l2 / 2, l1 */
    /* X_u, X_uu, Y_v, Y_vv, N_r, N_rr, then per link half length and rho Cd r */
    double damping[10];
} AuvmsDynamics;

/* AuvmsDynamics.__init__ (params copied; call validate_parameters first). */
void dynamics_init(AuvmsDynamics *d, const PlantParameters *params, int hydrodynamics);

/* arm_rows: the 18 entries (c0, s0, c1, s1, c2, s2, A1, B1, A2, a2, B2, b2, bd1, bc1, bd2,
   bc2, l1c2, l1s2) of the body Jacobian rows at psi, q1, q2; geometry as in AuvmsDynamics. */
void arm_rows(const double geometry[5], double psi, double q1, double q2,
              double rows[ARM_ROWS]);

/* packed_mass: sum over the nine rows of m_row J_row^T J_row, packed (spd5.h). */
void packed_mass(const double rows[ARM_ROWS], double h1, double h2, const double masses[9],
                 double mass[SPD5_PACKED]);

/* quadratic_form: x^T A x for a packed A. */
double quadratic_form(const double packed[SPD5_PACKED], const double x[5]);

/* cross_flow_drag: strip-theory drag (force, moment about the centre) of a link with normal
   velocity v + r sigma (r its yaw rate), sigma in [-half, half]. */
void cross_flow_drag(double v, double r, double half, double coeff, double *force,
                     double *moment);

/* AuvmsDynamics.terms: M(q) packed and n(q, qd_r) = C qd_r + D qd_r + g (without D if
   include_damping is 0), qd_r = qd - (current, 0, 0, 0). */
void dynamics_terms(const AuvmsDynamics *d, const double q[5], const double qd[5],
                    const double current[2], int include_damping, double mass[SPD5_PACKED],
                    double bias[5]);

/* AuvmsDynamics.accelerations: qdd from M(q) qdd = tau - n(q, qd_r). */
void dynamics_accelerations(const AuvmsDynamics *d, const double q[5], const double qd[5],
                            const double tau[5], const double current[2], double qdd[5]);

/* AuvmsDynamics.body_wrench: (X_b, Y_b, N) = B f of the thruster forces f. */
void dynamics_body_wrench(const AuvmsDynamics *d, const double thrust[N_THRUSTERS],
                          double wrench[3]);

/* AuvmsDynamics.relative_velocity: qd - (current, 0, 0, 0) (qd without hydrodynamics). */
void dynamics_relative_velocity(const AuvmsDynamics *d, const double qd[5],
                                const double current[2], double qd_r[5]);

/* AuvmsDynamics.kinetic_energy: (qd^T M_RB qd + qd_r^T M_A qd_r) / 2. */
double dynamics_kinetic_energy(const AuvmsDynamics *d, const double q[5], const double qd[5],
                               const double current[2]);

/* end_effector_kinematics: the inertial end-effector position and velocity, the rows of
   J(q) (p_ee' = J qd) and Jdot qd. */
typedef struct EndEffectorKinematics {
    double position[2];
    double velocity[2];
    double row_x[5];
    double row_y[5];
    double jdot_qd[2];
} EndEffectorKinematics;

void end_effector_kinematics(const PlantParameters *p, const double q[5], const double qd[5],
                             EndEffectorKinematics *out);

#endif /* AUVMS_DYNAMICS_H */
