/* fmu_values.h: what a value of a variable must be, and its text in messages; shared by
   the setters (fmi2_glue.c) and the reading of FMU states (fmu_state.c). */
#ifndef AUVMS_FMU_VALUES_H
#define AUVMS_FMU_VALUES_H

#include <stddef.h>

#include "fmu_model.h"

/* Room for the text of one value or requirement. */
#define FMU_TEXT_SIZE 64

/* Why `value` cannot be the value of v: NULL if it can; else what it must be, e.g.
   "a finite number > 0" (a Real's requirement, parameters.REQUIREMENT_TEXT), "in 0..3" (an
   Integer's declared range), "a whole number" (an Integer stored as a double), "0 or 1"
   (a Boolean), written into text. */
const char *fmu_value_problem(const FmuVariable *v, double value, char text[FMU_TEXT_SIZE]);

/* The value as messages write it: repr of a float for a Real (as the Python adapters
   write it), the integer for an Integer or Boolean. */
const char *fmu_value_text(const FmuVariable *v, double value, char text[FMU_TEXT_SIZE]);

/* A time or step as messages write it: %g with as many digits as it takes to read back
   exactly (at least 6: 0.01, 10, 1e+06). */
const char *fmu_time_text(double t, char text[FMU_TEXT_SIZE]);

/* "a Real", "an Integer", "a Boolean". */
const char *fmu_type_article(AuvmsFieldKind type);

#endif /* AUVMS_FMU_VALUES_H */
