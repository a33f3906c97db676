/* pymath.h: Python's float semantics, where plain C would compute something else.

   The native model code repeats the Python model library (fmus/common/auvmslib) operation by
   operation, so that with gcc and glibc on Linux both give the same doubles (README.md beside
   this file has the rules). These helpers cover the places where a C idiom would differ. */
#ifndef AUVMS_PYMATH_H
#define AUVMS_PYMATH_H

#include "auvms_generated.h"

/* Python's x ** y on floats (CPython's float_pow): the C library's pow(x, y), called at run
   time. It lives in pymath.c, out of the compiler's sight: GCC turns pow(x, 2.0) into x * x
   and evaluates calls on constants at compile time, and glibc's pow(x, 2.0) differs from
   x * x in the last bit for about one argument in 1200. For the exponents used here (2, 3)
   CPython's special cases (0, negative bases) give the same result as pow. */
double py_pow(double x, double y);

/* math.radians(x): CPython computes x * (pi / 180). */
static inline double py_radians(double x) { return x * PY_DEG_TO_RAD; }

/* min(a, b) and max(a, b): Python keeps the first argument unless the second compares
   smaller (larger), so min(nan, 1.0) is nan and min(1.0, nan) is 1.0 (fmin differs). */
static inline double py_min(double a, double b) { return b < a ? b : a; }
static inline double py_max(double a, double b) { return b > a ? b : a; }

/* x clipped to [-limit, limit] as auvmslib writes it,
   -limit if x < -limit else limit if x > limit else x: NaN passes through. */
static inline double py_clip(double x, double limit)
{
    return x < -limit ? -limit : x > limit ? limit : x;
}

/* repr(x) of a float, e.g. "0.1", "-1.0", "1e-05", "1e+16", "nan" (the shortest digits
   that read back as x, in Python's layout), for messages that read as the Python model's.
   Writes at most PY_REPR_SIZE bytes; returns text. */
#define PY_REPR_SIZE 32
char *py_repr(double x, char text[PY_REPR_SIZE]);

#endif /* AUVMS_PYMATH_H */
