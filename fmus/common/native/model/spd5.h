/* spd5.h: symmetric positive definite 5x5 systems A x = b in scalar closed form (LDL^T, no
   pivoting); transcribes auvmslib/spd5.py. A is packed as its upper triangle row by row:
   (a00, a01, a02, a03, a04, a11, a12, a13, a14, a22, a23, a24, a33, a34, a44). */
#ifndef AUVMS_SPD5_H
#define AUVMS_SPD5_H

#define SPD5_PACKED 15
#define SPD5_FACTORS 15

/* spd5.factor: (l10, l20, l30, l40, l21, l31, l41, l32, l42, l43, d0, d1, d2, d3, d4) of
   A = L D L^T. A zero pivot d divides by zero (Python raises ZeroDivisionError; here the
   factors become inf or NaN); a mass matrix is positive definite. */
void spd5_factor(const double a[SPD5_PACKED], double factors[SPD5_FACTORS]);

/* spd5.solve: x with A x = b from the factors of A. */
void spd5_solve(const double factors[SPD5_FACTORS], const double b[5], double x[5]);

/* spd5.multiply: A x. */
void spd5_multiply(const double a[SPD5_PACKED], const double x[5], double ax[5]);

#endif /* AUVMS_SPD5_H */
