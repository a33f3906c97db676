/* parameters.h: the plant's physical parameters (the struct PlantParameters and its defaults
   are generated from auvmslib.parameters.PlantParameters), their derived geometry and the
   checks of every settings struct; transcribes auvmslib/parameters.py. */
#ifndef AUVMS_PARAMETERS_H
#define AUVMS_PARAMETERS_H

#include <stddef.h>

#include "auvms_generated.h"

/* PlantParameters.link_inertias: m (3 r^2 + l^2) / 12 of each link. */
void link_inertias(const PlantParameters *p, double inertias[2]);

/* PlantParameters.link_added_masses: Ca rho pi r^2 l of each link. */
void link_added_masses(const PlantParameters *p, double masses[2]);

/* PlantParameters.link_added_inertias: Ca rho pi r^2 l^3 / 12 of each link. */
void link_added_inertias(const PlantParameters *p, double inertias[2]);

/* PlantParameters.scaled: every mass, inertia, added mass and damping coefficient (and rho)
   times factor. */
PlantParameters scaled_parameters(const PlantParameters *p, double factor);

/* requirement_text: the words of parameters.REQUIREMENT_TEXT for a requirement. */
const char *requirement_text(AuvmsRequirement requirement);

/* check_value: 1 if value meets the requirement; else 0 and the ParameterError's message
   ("parameter NAME = VALUE is invalid: it must be ...") in message. */
int check_value(const char *name, double value, AuvmsRequirement requirement,
                char message[AUVMS_MESSAGE_SIZE]);

/* validate_fields: check_value on every Real field of a settings struct (its generated
   field table); Integer and Boolean fields are taken as they are. 1 if all are valid. */
int validate_fields(const void *settings, const AuvmsField *fields, size_t count,
                    char message[AUVMS_MESSAGE_SIZE]);

/* validate_parameters: validate_fields, and the hydrodynamic derivatives must be <= 0. */
int validate_parameters(const PlantParameters *p, char message[AUVMS_MESSAGE_SIZE]);

#endif /* AUVMS_PARAMETERS_H */
