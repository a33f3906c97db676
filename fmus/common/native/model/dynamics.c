/* dynamics.c: transcribes the closed forms of auvmslib/dynamics.py (AuvmsDynamics.__init__,
   terms, accelerations, body_wrench, relative_velocity, kinetic_energy; arm_rows,
   packed_mass, quadratic_form, cross_flow_drag, _gauss_piece, end_effector_kinematics),
   in the same order of operations. The matrix forms there (body_jacobians,
   coriolis_matrix) are the Python tests' reference and have no counterpart here. */
#include <math.h>

#include "dynamics.h"
#include "parameters.h"

void dynamics_init(AuvmsDynamics *d, const PlantParameters *params, int hydrodynamics)
{
    const PlantParameters *p = &d->params;
    double iz[2], added[2], added_inertia[2];
    int i;
    d->params = *params;
    d->hydrodynamics = hydrodynamics != 0;
    link_inertias(p, iz);
    d->m_rb[0] = p->m_v; d->m_rb[1] = p->m_v; d->m_rb[2] = p->Iz_v;
    d->m_rb[3] = p->m1;  d->m_rb[4] = p->m1;  d->m_rb[5] = iz[0];
    d->m_rb[6] = p->m2;  d->m_rb[7] = p->m2;  d->m_rb[8] = iz[1];
    if (d->hydrodynamics) {
        link_added_masses(p, added);
        link_added_inertias(p, added_inertia);
        d->m_a[0] = -p->X_udot; d->m_a[1] = -p->Y_vdot; d->m_a[2] = -p->N_rdot;
        d->m_a[3] = 0.0; d->m_a[4] = added[0]; d->m_a[5] = added_inertia[0];
        d->m_a[6] = 0.0; d->m_a[7] = added[1]; d->m_a[8] = added_inertia[1];
    } else {
        for (i = 0; i < 9; i++) d->m_a[i] = 0.0;
    }
    for (i = 0; i < 9; i++) d->m_total[i] = d->m_rb[i] + d->m_a[i];
    d->geometry[0] = p->base_x;
    d->geometry[1] = p->base_y;
    d->geometry[2] = 0.5 * p->l1;
    d->geometry[3] = 0.5 * p->l2;
    d->geometry[4] = p->l1;
    d->damping[0] = p->X_u; d->damping[1] = p->X_uu;
    d->damping[2] = p->Y_v; d->damping[3] = p->Y_vv;
    d->damping[4] = p->N_r; d->damping[5] = p->N_rr;
    d->damping[6] = 0.5 * p->l1; d->damping[7] = p->rho * p->Cd1 * p->r1;
    d->damping[8] = 0.5 * p->l2; d->damping[9] = p->rho * p->Cd2 * p->r2;
}

void arm_rows(const double geometry[5], double psi, double q1, double q2,
              double rows[ARM_ROWS])
{
    const double bx = geometry[0], by = geometry[1], h1 = geometry[2], h2 = geometry[3];
    const double l1 = geometry[4];
    const double c0 = cos(psi), s0 = sin(psi);
    const double c1 = cos(psi + q1), s1 = sin(psi + q1);
    const double c2 = cos(psi + q1 + q2), s2 = sin(psi + q1 + q2);
    const double cq1 = cos(q1), sq1 = sin(q1);
    const double cq12 = cos(q1 + q2), sq12 = sin(q1 + q2);
    const double l1c2 = l1 * cos(q2), l1s2 = l1 * sin(q2);
    /* Base offset projected on the links' axes: R_b^T R(psi) (bx, by) = (dot, -cross). */
    const double bd1 = bx * cq1 + by * sq1, bc1 = bx * sq1 - by * cq1;
    const double bd2 = bx * cq12 + by * sq12, bc2 = bx * sq12 - by * cq12;
    rows[0] = c0; rows[1] = s0; rows[2] = c1; rows[3] = s1; rows[4] = c2; rows[5] = s2;
    rows[6] = bc1;
    rows[7] = bd1 + h1;
    rows[8] = bc2 + l1s2;
    rows[9] = l1s2;
    rows[10] = bd2 + l1c2 + h2;
    rows[11] = l1c2 + h2;
    rows[12] = bd1; rows[13] = bc1; rows[14] = bd2; rows[15] = bc2;
    rows[16] = l1c2; rows[17] = l1s2;
}

void packed_mass(const double rows[ARM_ROWS], double h1, double h2, const double masses[9],
                 double mass[SPD5_PACKED])
{
    const double c0 = rows[0], s0 = rows[1], c1 = rows[2], s1 = rows[3];
    const double c2 = rows[4], s2 = rows[5];
    const double u1_psi = rows[6], v1_psi = rows[7], u2_psi = rows[8], u2_q1 = rows[9];
    const double v2_psi = rows[10], v2_q1 = rows[11];
    const double mu0 = masses[0], mv0 = masses[1], mr0 = masses[2];
    const double mu1 = masses[3], mv1 = masses[4], mr1 = masses[5];
    const double mu2 = masses[6], mv2 = masses[7], mr2 = masses[8];
    mass[0] = mu0 * c0 * c0 + mv0 * s0 * s0 + mu1 * c1 * c1 + mv1 * s1 * s1
              + mu2 * c2 * c2 + mv2 * s2 * s2;
    mass[1] = (mu0 - mv0) * c0 * s0 + (mu1 - mv1) * c1 * s1 + (mu2 - mv2) * c2 * s2;
    mass[2] = mu1 * c1 * u1_psi - mv1 * s1 * v1_psi + mu2 * c2 * u2_psi
              - mv2 * s2 * v2_psi;
    mass[3] = -mv1 * s1 * h1 + mu2 * c2 * u2_q1 - mv2 * s2 * v2_q1;
    mass[4] = -mv2 * s2 * h2;
    mass[5] = mu0 * s0 * s0 + mv0 * c0 * c0 + mu1 * s1 * s1 + mv1 * c1 * c1
              + mu2 * s2 * s2 + mv2 * c2 * c2;
    mass[6] = mu1 * s1 * u1_psi + mv1 * c1 * v1_psi + mu2 * s2 * u2_psi
              + mv2 * c2 * v2_psi;
    mass[7] = mv1 * c1 * h1 + mu2 * s2 * u2_q1 + mv2 * c2 * v2_q1;
    mass[8] = mv2 * c2 * h2;
    mass[9] = mr0 + mu1 * u1_psi * u1_psi + mv1 * v1_psi * v1_psi + mr1
              + mu2 * u2_psi * u2_psi + mv2 * v2_psi * v2_psi + mr2;
    mass[10] = mv1 * v1_psi * h1 + mr1 + mu2 * u2_psi * u2_q1 + mv2 * v2_psi * v2_q1 + mr2;
    mass[11] = mv2 * v2_psi * h2 + mr2;
    mass[12] = mv1 * h1 * h1 + mr1 + mu2 * u2_q1 * u2_q1 + mv2 * v2_q1 * v2_q1 + mr2;
    mass[13] = mv2 * v2_q1 * h2 + mr2;
    mass[14] = mv2 * h2 * h2 + mr2;
}

double quadratic_form(const double packed[SPD5_PACKED], const double x[5])
{
    const double a00 = packed[0], a01 = packed[1], a02 = packed[2], a03 = packed[3];
    const double a04 = packed[4], a11 = packed[5], a12 = packed[6], a13 = packed[7];
    const double a14 = packed[8], a22 = packed[9], a23 = packed[10], a24 = packed[11];
    const double a33 = packed[12], a34 = packed[13], a44 = packed[14];
    const double x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4];
    return (a00 * x0 * x0 + a11 * x1 * x1 + a22 * x2 * x2 + a33 * x3 * x3 + a44 * x4 * x4
            + 2.0 * (x0 * (a01 * x1 + a02 * x2 + a03 * x3 + a04 * x4)
                     + x1 * (a12 * x2 + a13 * x3 + a14 * x4) + x2 * (a23 * x3 + a24 * x4)
                     + a34 * x3 * x4));
}

/* _gauss_piece: two-point Gauss-Legendre integrals of v_n |v_n| and sigma v_n |v_n| over
   [lo, hi]. */
static void gauss_piece(double v, double r, double lo, double hi, double *force,
                        double *moment)
{
    const double mid = 0.5 * (lo + hi), rad = 0.5 * (hi - lo);
    const double sigma_1 = mid - rad * GAUSS2, sigma_2 = mid + rad * GAUSS2;
    const double vn_1 = v + r * sigma_1, vn_2 = v + r * sigma_2;
    const double density_1 = rad * vn_1 * fabs(vn_1), density_2 = rad * vn_2 * fabs(vn_2);
    *force = density_1 + density_2;
    *moment = sigma_1 * density_1 + sigma_2 * density_2;
}

void cross_flow_drag(double v, double r, double half, double coeff, double *force,
                     double *moment)
{
    if (r != 0.0) {
        const double root = -v / r;  /* where v_n changes sign */
        if (-half < root && root < half) {
            double force_lo, moment_lo, force_hi, moment_hi;
            gauss_piece(v, r, -half, root, &force_lo, &moment_lo);
            gauss_piece(v, r, root, half, &force_hi, &moment_hi);
            *force = coeff * (force_lo + force_hi);
            *moment = coeff * (moment_lo + moment_hi);
            return;
        }
    }
    {
        /* One piece, symmetric about the centre (the common case, written out). */
        const double sigma = half * GAUSS2;
        const double vn_1 = v - r * sigma, vn_2 = v + r * sigma;
        const double density_1 = half * vn_1 * fabs(vn_1);
        const double density_2 = half * vn_2 * fabs(vn_2);
        *force = coeff * (density_1 + density_2);
        *moment = coeff * (sigma * (density_2 - density_1));
    }
}

void dynamics_terms(const AuvmsDynamics *d, const double q[5], const double qd[5],
                    const double current[2], int include_damping, double mass[SPD5_PACKED],
                    double bias[5])
{
    double rows[ARM_ROWS];
    const double *m = d->m_total;
    const double h1 = d->geometry[2], h2 = d->geometry[3];
    double c0, s0, c1, s1, c2, s2, u1_psi, v1_psi, u2_psi, u2_q1, v2_psi, v2_q1;
    double bd1, bc1, bd2, bc2, l1c2, l1s2;
    double mu0, mv0, mu1, mv1, mu2, mv2;
    double xd, yd, r0, dq1, dq2, r1, r2, u0, v0, u1, v1, u2, v2;
    double r00, r11, au1, av1, au2, av2, fu0, fv0, fr0, fu1, fv1, fr1, fu2, fv2, fr2;
    arm_rows(d->geometry, q[2], q[3], q[4], rows);
    c0 = rows[0]; s0 = rows[1]; c1 = rows[2]; s1 = rows[3]; c2 = rows[4]; s2 = rows[5];
    u1_psi = rows[6]; v1_psi = rows[7];
    u2_psi = rows[8]; u2_q1 = rows[9]; v2_psi = rows[10]; v2_q1 = rows[11];
    bd1 = rows[12]; bc1 = rows[13]; bd2 = rows[14]; bc2 = rows[15];
    l1c2 = rows[16]; l1s2 = rows[17];
    packed_mass(rows, h1, h2, m, mass);
    mu0 = m[0]; mv0 = m[1]; mu1 = m[3]; mv1 = m[4]; mu2 = m[6]; mv2 = m[7];
    /* nu = J qd_r, row by row (arm_rows). */
    xd = qd[0]; yd = qd[1]; r0 = qd[2]; dq1 = qd[3]; dq2 = qd[4];
    if (d->hydrodynamics) {
        xd = xd - current[0];
        yd = yd - current[1];
    }
    r1 = r0 + dq1;
    r2 = r1 + dq2;
    u0 = c0 * xd + s0 * yd;
    v0 = -s0 * xd + c0 * yd;
    u1 = c1 * xd + s1 * yd + u1_psi * r0;
    v1 = -s1 * xd + c1 * yd + v1_psi * r0 + h1 * dq1;
    u2 = c2 * xd + s2 * yd + u2_psi * r0 + u2_q1 * dq1;
    v2 = -s2 * xd + c2 * yd + v2_psi * r0 + v2_q1 * dq1 + h2 * dq2;
    /* Centripetal acceleration of each link's centre at qdd = 0 in its own frame. */
    r00 = r0 * r0;
    r11 = r1 * r1;
    au1 = -(r00 * bd1 + r11 * h1);
    av1 = r00 * bc1;
    au2 = -(r00 * bd2 + r11 * l1c2 + r2 * r2 * h2);
    av2 = r00 * bc2 + r11 * l1s2;
    fu0 = (mu0 - mv0) * v0 * r0;
    fv0 = (mu0 - mv0) * u0 * r0;
    fr0 = (mv0 - mu0) * u0 * v0;
    fu1 = mu1 * au1 + (mu1 - mv1) * v1 * r1;
    fv1 = mv1 * av1 + (mu1 - mv1) * u1 * r1;
    fr1 = (mv1 - mu1) * u1 * v1;
    fu2 = mu2 * au2 + (mu2 - mv2) * v2 * r2;
    fv2 = mv2 * av2 + (mu2 - mv2) * u2 * r2;
    fr2 = (mv2 - mu2) * u2 * v2;
    if (include_damping && d->hydrodynamics) {
        const double x_u = d->damping[0], x_uu = d->damping[1], y_v = d->damping[2];
        const double y_vv = d->damping[3], n_r = d->damping[4], n_rr = d->damping[5];
        const double half1 = d->damping[6], coeff1 = d->damping[7];
        const double half2 = d->damping[8], coeff2 = d->damping[9];
        double force, moment;
        fu0 -= (x_u + x_uu * fabs(u0)) * u0;
        fv0 -= (y_v + y_vv * fabs(v0)) * v0;
        fr0 -= (n_r + n_rr * fabs(r0)) * r0;
        cross_flow_drag(v1, r1, half1, coeff1, &force, &moment);
        fv1 = fv1 + force;
        fr1 = fr1 + moment;
        cross_flow_drag(v2, r2, half2, coeff2, &force, &moment);
        fv2 = fv2 + force;
        fr2 = fr2 + moment;
    }
    bias[0] = c0 * fu0 - s0 * fv0 + c1 * fu1 - s1 * fv1 + c2 * fu2 - s2 * fv2;
    bias[1] = s0 * fu0 + c0 * fv0 + s1 * fu1 + c1 * fv1 + s2 * fu2 + c2 * fv2;
    bias[2] = fr0 + u1_psi * fu1 + v1_psi * fv1 + fr1 + u2_psi * fu2 + v2_psi * fv2 + fr2;
    bias[3] = h1 * fv1 + fr1 + u2_q1 * fu2 + v2_q1 * fv2 + fr2;
    bias[4] = h2 * fv2 + fr2;
}

void dynamics_accelerations(const AuvmsDynamics *d, const double q[5], const double qd[5],
                            const double tau[5], const double current[2], double qdd[5])
{
    double mass[SPD5_PACKED], n[5], factors[SPD5_FACTORS], rhs[5];
    int i;
    dynamics_terms(d, q, qd, current, 1, mass, n);
    for (i = 0; i < 5; i++) rhs[i] = tau[i] - n[i];
    spd5_factor(mass, factors);
    spd5_solve(factors, rhs, qdd);
}

void dynamics_body_wrench(const AuvmsDynamics *d, const double thrust[N_THRUSTERS],
                          double wrench[3])
{
    const double ty = d->params.thruster_y, tx = d->params.thruster_x;
    const double fv0 = thrust[0], fr0 = thrust[1], fu1 = thrust[2], fv1 = thrust[3];
    wrench[0] = fv0 + fr0;
    wrench[1] = fu1 + fv1;
    wrench[2] = -ty * fv0 + ty * fr0 + tx * fu1 - tx * fv1;
}

void dynamics_relative_velocity(const AuvmsDynamics *d, const double qd[5],
                                const double current[2], double qd_r[5])
{
    int i;
    for (i = 0; i < 5; i++) qd_r[i] = qd[i];
    if (d->hydrodynamics) {
        qd_r[0] = qd[0] - current[0];
        qd_r[1] = qd[1] - current[1];
    }
}

double dynamics_kinetic_energy(const AuvmsDynamics *d, const double q[5], const double qd[5],
                               const double current[2])
{
    double rows[ARM_ROWS], rigid[SPD5_PACKED], added[SPD5_PACKED], qd_r[5];
    const double h1 = d->geometry[2], h2 = d->geometry[3];
    arm_rows(d->geometry, q[2], q[3], q[4], rows);
    packed_mass(rows, h1, h2, d->m_rb, rigid);
    packed_mass(rows, h1, h2, d->m_a, added);
    dynamics_relative_velocity(d, qd, current, qd_r);
    return 0.5 * (quadratic_form(rigid, qd) + quadratic_form(added, qd_r));
}

void end_effector_kinematics(const PlantParameters *p, const double q[5], const double qd[5],
                             EndEffectorKinematics *out)
{
    const double bx = p->base_x, by = p->base_y, l1 = p->l1, l2 = p->l2;
    const double psi = q[2], theta1 = q[2] + q[3];
    const double theta2 = theta1 + q[4];
    const double c0 = cos(psi), s0 = sin(psi);
    const double base_x = c0 * bx - s0 * by, base_y = s0 * bx + c0 * by;
    const double link1_x = l1 * cos(theta1), link1_y = l1 * sin(theta1);
    const double link2_x = l2 * cos(theta2), link2_y = l2 * sin(theta2);
    const double tip_x = base_x + link1_x + link2_x, tip_y = base_y + link1_y + link2_y;
    const double xd = qd[0], yd = qd[1], r0 = qd[2], dq1 = qd[3], dq2 = qd[4];
    const double r1 = r0 + dq1;
    const double r2 = r1 + dq2;
    double *row_x = out->row_x, *row_y = out->row_y;
    /* Column k of a revolute coordinate: S (tip - pivot), S = [[0, -1], [1, 0]]. */
    row_x[0] = 1.0; row_x[1] = 0.0; row_x[2] = -tip_y; row_x[3] = -(link1_y + link2_y);
    row_x[4] = -link2_y;
    row_y[0] = 0.0; row_y[1] = 1.0; row_y[2] = tip_x; row_y[3] = link1_x + link2_x;
    row_y[4] = link2_x;
    out->velocity[0] = xd + row_x[2] * r0 + row_x[3] * dq1 + row_x[4] * dq2;
    out->velocity[1] = yd + row_y[2] * r0 + row_y[3] * dq1 + row_y[4] * dq2;
    out->jdot_qd[0] = -(r0 * r0 * base_x + r1 * r1 * link1_x + r2 * r2 * link2_x);
    out->jdot_qd[1] = -(r0 * r0 * base_y + r1 * r1 * link1_y + r2 * r2 * link2_y);
    out->position[0] = q[0] + tip_x;
    out->position[1] = q[1] + tip_y;
}
