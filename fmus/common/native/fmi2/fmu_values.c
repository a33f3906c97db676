/* fmu_values.c: see fmu_values.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmu_values.h"
#include "parameters.h"
#include "pymath.h"

const char *fmu_value_problem(const FmuVariable *v, double value, char text[FMU_TEXT_SIZE])
{
    switch (v->type) {
    case AUVMS_REAL: {
        const int ok = isfinite(value)
                       && (v->requirement == AUVMS_FINITE
                           || (v->requirement == AUVMS_POSITIVE && value > 0)
                           || (v->requirement == AUVMS_NONNEGATIVE && value >= 0));
        return ok ? NULL : requirement_text(v->requirement);
    }
    case AUVMS_INTEGER:
        if (!(value == floor(value) && value >= -2147483648.0 && value <= 2147483647.0)) {
            return "a whole number in -2147483648..2147483647";
        }
        if (v->has_range && (value < v->minimum || value > v->maximum)) {
            snprintf(text, FMU_TEXT_SIZE, "in %d..%d", v->minimum, v->maximum);
            return text;
        }
        return NULL;
    default:
        return value == 0.0 || value == 1.0 ? NULL : "0 or 1";
    }
}

const char *fmu_value_text(const FmuVariable *v, double value, char text[FMU_TEXT_SIZE])
{
    if (v->type == AUVMS_REAL || !(fabs(value) < 1e18) || value != floor(value)) {
        char repr[PY_REPR_SIZE];
        snprintf(text, FMU_TEXT_SIZE, "%s", py_repr(value, repr));
    } else {
        snprintf(text, FMU_TEXT_SIZE, "%.0f", value);
    }
    return text;
}

const char *fmu_time_text(double t, char text[FMU_TEXT_SIZE])
{
    int digits;
    if (!isfinite(t)) {
        char repr[PY_REPR_SIZE];
        snprintf(text, FMU_TEXT_SIZE, "%s", py_repr(t, repr));  /* nan, inf, -inf */
        return text;
    }
    for (digits = 6; digits < 17; digits++) {
        snprintf(text, FMU_TEXT_SIZE, "%.*g", digits, t);
        if (strtod(text, NULL) == t) return text;
    }
    snprintf(text, FMU_TEXT_SIZE, "%.17g", t);
    return text;
}

const char *fmu_type_article(AuvmsFieldKind type)
{
    switch (type) {
    case AUVMS_REAL: return "a Real";
    case AUVMS_INTEGER: return "an Integer";
    default: return "a Boolean";
    }
}
