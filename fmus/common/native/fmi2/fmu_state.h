/* fmu_state.h: an FMU state of the native FMUs as bytes (fmi2GetFMUstate keeps these bytes,
   fmi2SerializeFMUstate copies them): tagged, versioned, sized and checksummed,
   little-endian and written field by field, so the bytes do not depend on the platform
   or compiler that built the binary. README.md beside this file
   specifies the layout. Reading checks everything before anything is used: the tag,
   version, model, build (GUID), size, checksum, and every value (Reals finite and as their
   variable requires, Integers whole and in range, Booleans 0 or 1, the model's state
   finite). */
#ifndef AUVMS_FMU_STATE_H
#define AUVMS_FMU_STATE_H

#include <stddef.h>

#include "fmu_model.h"

#define FMU_STATE_TAG "auvms-fmu-state" /* 15 characters and a NUL: 16 bytes */
#define FMU_STATE_VERSION 1u

/* The modes a state records (the state machine's states that hold values). */
typedef enum FmuMode {
    FMU_MODE_INSTANTIATED, FMU_MODE_INITIALIZATION, FMU_MODE_STEP_COMPLETE,
    FMU_MODE_TERMINATED
} FmuMode;

/* What a state holds. */
typedef struct FmuStateImage {
    FmuMode mode;
    int experiment_set, stop_defined, model_built;
    double start_time, stop_time, time;
    double *values;         /* one per variable */
    void *model_state;      /* FMU_MODEL.state_layout->size bytes (used if model_built) */
} FmuStateImage;

/* The size in bytes of every state of this FMU. */
size_t fmu_state_size(const FmuDescription *description, const FmuStateLayout *layout);

/* Write `image` into bytes (fmu_state_size of them). */
void fmu_state_write(const FmuDescription *description, const FmuStateLayout *layout,
                     const FmuStateImage *image, unsigned char *bytes);

/* Read `size` bytes into `image` (whose values and model_state point to room for them):
   1, or 0 with `FMU state refused: ...` in message (image then undefined). */
int fmu_state_read(const FmuDescription *description, const FmuStateLayout *layout,
                   const unsigned char *bytes, size_t size, FmuStateImage *image,
                   char *message, size_t message_size);

#endif /* AUVMS_FMU_STATE_H */
