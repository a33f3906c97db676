/* spd5.c: transcribes auvmslib/spd5.py (factor, solve, multiply), term by term. */
#include "spd5.h"

void spd5_factor(const double a[SPD5_PACKED], double factors[SPD5_FACTORS])
{
    const double a00 = a[0], a01 = a[1], a02 = a[2], a03 = a[3], a04 = a[4];
    const double a11 = a[5], a12 = a[6], a13 = a[7], a14 = a[8];
    const double a22 = a[9], a23 = a[10], a24 = a[11], a33 = a[12], a34 = a[13], a44 = a[14];
    const double d0 = a00;
    const double l10 = a01 / d0, l20 = a02 / d0, l30 = a03 / d0, l40 = a04 / d0;
    const double d1 = a11 - l10 * a01;
    const double u21 = a12 - l20 * a01, u31 = a13 - l30 * a01, u41 = a14 - l40 * a01;
    const double l21 = u21 / d1, l31 = u31 / d1, l41 = u41 / d1;
    const double d2 = a22 - l20 * a02 - l21 * u21;
    const double u32 = a23 - l30 * a02 - l31 * u21;
    const double u42 = a24 - l40 * a02 - l41 * u21;
    const double l32 = u32 / d2, l42 = u42 / d2;
    const double d3 = a33 - l30 * a03 - l31 * u31 - l32 * u32;
    const double u43 = a34 - l40 * a03 - l41 * u31 - l42 * u32;
    const double l43 = u43 / d3;
    const double d4 = a44 - l40 * a04 - l41 * u41 - l42 * u42 - l43 * u43;
    factors[0] = l10; factors[1] = l20; factors[2] = l30; factors[3] = l40;
    factors[4] = l21; factors[5] = l31; factors[6] = l41;
    factors[7] = l32; factors[8] = l42; factors[9] = l43;
    factors[10] = d0; factors[11] = d1; factors[12] = d2; factors[13] = d3; factors[14] = d4;
}

void spd5_solve(const double factors[SPD5_FACTORS], const double b[5], double x[5])
{
    const double l10 = factors[0], l20 = factors[1], l30 = factors[2], l40 = factors[3];
    const double l21 = factors[4], l31 = factors[5], l41 = factors[6];
    const double l32 = factors[7], l42 = factors[8], l43 = factors[9];
    const double d0 = factors[10], d1 = factors[11], d2 = factors[12], d3 = factors[13];
    const double d4 = factors[14];
    const double b0 = b[0], b1 = b[1], b2 = b[2], b3 = b[3], b4 = b[4];
    const double z1 = b1 - l10 * b0;
    const double z2 = b2 - l20 * b0 - l21 * z1;
    const double z3 = b3 - l30 * b0 - l31 * z1 - l32 * z2;
    const double z4 = b4 - l40 * b0 - l41 * z1 - l42 * z2 - l43 * z3;
    const double x4 = z4 / d4;
    const double x3 = z3 / d3 - l43 * x4;
    const double x2 = z2 / d2 - l32 * x3 - l42 * x4;
    const double x1 = z1 / d1 - l21 * x2 - l31 * x3 - l41 * x4;
    const double x0 = b0 / d0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4;
    x[0] = x0; x[1] = x1; x[2] = x2; x[3] = x3; x[4] = x4;
}

void spd5_multiply(const double a[SPD5_PACKED], const double x[5], double ax[5])
{
    const double a00 = a[0], a01 = a[1], a02 = a[2], a03 = a[3], a04 = a[4];
    const double a11 = a[5], a12 = a[6], a13 = a[7], a14 = a[8];
    const double a22 = a[9], a23 = a[10], a24 = a[11], a33 = a[12], a34 = a[13], a44 = a[14];
    const double x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4];
    ax[0] = a00 * x0 + a01 * x1 + a02 * x2 + a03 * x3 + a04 * x4;
    ax[1] = a01 * x0 + a11 * x1 + a12 * x2 + a13 * x3 + a14 * x4;
    ax[2] = a02 * x0 + a12 * x1 + a22 * x2 + a23 * x3 + a24 * x4;
    ax[3] = a03 * x0 + a13 * x1 + a23 * x2 + a33 * x3 + a34 * x4;
    ax[4] = a04 * x0 + a14 * x1 + a24 * x2 + a34 * x3 + a44 * x4;
}
