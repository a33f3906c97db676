/* pymath.c: py_pow in a translation unit of its own, and py_repr (see pymath.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pymath.h"

double py_pow(double x, double y)
{
    return pow(x, y);
}

char *py_repr(double x, char text[PY_REPR_SIZE])
{
    int digits, exponent;
    char scientific[PY_REPR_SIZE];
    if (isnan(x)) {
        snprintf(text, PY_REPR_SIZE, "nan");
        return text;
    }
    if (isinf(x)) {
        snprintf(text, PY_REPR_SIZE, x > 0 ? "inf" : "-inf");
        return text;
    }
    /* The fewest significant digits that read back as x (17 always do). */
    for (digits = 1; digits < 17; digits++) {
        snprintf(scientific, sizeof scientific, "%.*e", digits - 1, x);
        if (strtod(scientific, NULL) == x) break;
    }
    snprintf(scientific, sizeof scientific, "%.*e", digits - 1, x);
    exponent = atoi(strchr(scientific, 'e') + 1);
    if (exponent < -4 || exponent > 15) {
        /* Python's exponential layout: C's, e.g. 1e-05, 1.5e+16. */
        snprintf(text, PY_REPR_SIZE, "%s", scientific);
    } else {
        /* Fixed layout with at least one decimal: 0.001, 100.0. */
        int decimals = digits - 1 - exponent;
        snprintf(text, PY_REPR_SIZE, "%.*f", decimals > 1 ? decimals : 1, x);
    }
    return text;
}
