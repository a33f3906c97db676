/* fields.h: what the generated field tables say about each settings field (a member of one
   of the structs of auvms_generated.h): its name, kind, place and requirement, as
   auvmslib.parameters.param_field records them in the dataclass field's metadata. */
#ifndef AUVMS_FIELDS_H
#define AUVMS_FIELDS_H

#include <stddef.h>

/* Room for the one-line messages of refused values and failed steps. */
#define AUVMS_MESSAGE_SIZE 512

typedef enum AuvmsFieldKind { AUVMS_REAL, AUVMS_INTEGER, AUVMS_BOOLEAN } AuvmsFieldKind;

/* parameters.FINITE, NONNEGATIVE, POSITIVE (checked for Real fields only). */
typedef enum AuvmsRequirement { AUVMS_FINITE, AUVMS_NONNEGATIVE, AUVMS_POSITIVE } AuvmsRequirement;

typedef struct AuvmsField {
    const char *name;
    AuvmsFieldKind kind;     /* AUVMS_REAL: a double member; otherwise an int member */
    size_t offset;           /* offsetof the member in its struct */
    AuvmsRequirement requirement;
} AuvmsField;

#endif /* AUVMS_FIELDS_H */
