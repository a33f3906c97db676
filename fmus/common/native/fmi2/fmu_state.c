/* fmu_state.c: see fmu_state.h; the layout (README.md beside this file):

   offset  size  field
        0    16  tag "auvms-fmu-state" and a NUL
       16     4  format version (1)
       20     4  size of the whole state in bytes
       24    64  model name, NUL-padded
       88    48  GUID of the build, NUL-padded
      136     4  mode: 0 instantiated, 1 initializationMode, 2 stepComplete, 3 terminated
      140     4  flags: 1 experiment set up, 2 stop time defined, 4 model built
      144     8  start time      152  8  stop time      160  8  time
      168     4  number of variables n       172  4  number of model-state values m
      176  8 n   the variables' values in value-reference order (doubles)
        .  8 m   the model's state, entry by entry (doubles, or int64 for FMU_STATE_INT64)
        .     8  FNV-1a 64 checksum of every byte before it

   All numbers little-endian; doubles as their IEEE 754 bits. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmu_state.h"
#include "fmu_values.h"

#define NAME_BYTES 64
#define GUID_BYTES 48
#define HEADER_BYTES 176

enum { FLAG_EXPERIMENT = 1, FLAG_STOP = 2, FLAG_MODEL = 4 };

static size_t model_values(const FmuStateLayout *layout)
{
    size_t i, count = 0;
    for (i = 0; i < layout->entry_count; i++) count += layout->entries[i].count;
    return count;
}

size_t fmu_state_size(const FmuDescription *description, const FmuStateLayout *layout)
{
    return HEADER_BYTES + 8 * (description->variable_count + model_values(layout)) + 8;
}

static void put_u32(unsigned char *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; i++) p[i] = (unsigned char)(v >> (8 * i));
}

static void put_u64(unsigned char *p, uint64_t v)
{
    int i;
    for (i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}

static void put_f64(unsigned char *p, double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    put_u64(p, bits);
}

static uint32_t get_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const unsigned char *p)
{
    uint64_t v = 0;
    int i;
    for (i = 7; i >= 0; i--) v = v << 8 | p[i];
    return v;
}

static double get_f64(const unsigned char *p)
{
    const uint64_t bits = get_u64(p);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

static uint64_t fnv1a(const unsigned char *bytes, size_t size)
{
    uint64_t hash = UINT64_C(0xcbf29ce484222325);
    size_t i;
    for (i = 0; i < size; i++) {
        hash ^= bytes[i];
        hash *= UINT64_C(0x100000001b3);
    }
    return hash;
}

static void put_text(unsigned char *p, const char *text, size_t size)
{
    memset(p, 0, size);
    memcpy(p, text, strlen(text) < size - 1 ? strlen(text) : size - 1);
}

void fmu_state_write(const FmuDescription *description, const FmuStateLayout *layout,
                     const FmuStateImage *image, unsigned char *bytes)
{
    const size_t size = fmu_state_size(description, layout);
    const unsigned char *state = image->model_state;
    unsigned char *p;
    size_t i, k;
    memset(bytes, 0, HEADER_BYTES);
    memcpy(bytes, FMU_STATE_TAG, sizeof FMU_STATE_TAG);
    put_u32(bytes + 16, FMU_STATE_VERSION);
    put_u32(bytes + 20, (uint32_t)size);
    put_text(bytes + 24, description->model_name, NAME_BYTES);
    put_text(bytes + 88, description->guid, GUID_BYTES);
    put_u32(bytes + 136, (uint32_t)image->mode);
    put_u32(bytes + 140, (uint32_t)((image->experiment_set ? FLAG_EXPERIMENT : 0)
                                    | (image->stop_defined ? FLAG_STOP : 0)
                                    | (image->model_built ? FLAG_MODEL : 0)));
    put_f64(bytes + 144, image->start_time);
    put_f64(bytes + 152, image->stop_time);
    put_f64(bytes + 160, image->time);
    put_u32(bytes + 168, (uint32_t)description->variable_count);
    put_u32(bytes + 172, (uint32_t)model_values(layout));
    p = bytes + HEADER_BYTES;
    for (i = 0; i < description->variable_count; i++, p += 8) put_f64(p, image->values[i]);
    for (i = 0; i < layout->entry_count; i++) {
        const FmuStateEntry *entry = &layout->entries[i];
        for (k = 0; k < entry->count; k++, p += 8) {
            if (!image->model_built) {
                put_u64(p, 0);  /* no model: zeros */
            } else if (entry->kind == FMU_STATE_REAL) {
                double v;
                memcpy(&v, state + entry->offset + k * sizeof v, sizeof v);
                put_f64(p, v);
            } else {
                int64_t v;
                memcpy(&v, state + entry->offset + k * sizeof v, sizeof v);
                put_u64(p, (uint64_t)v);
            }
        }
    }
    put_u64(p, fnv1a(bytes, (size_t)(p - bytes)));
}

/* The NUL-padded text at p (size bytes) as a C string in text (size + 1 bytes). */
static const char *get_text(const unsigned char *p, size_t size, char *text)
{
    memcpy(text, p, size);
    text[size] = '\0';
    return text;
}

int fmu_state_read(const FmuDescription *description, const FmuStateLayout *layout,
                   const unsigned char *bytes, size_t size, FmuStateImage *image,
                   char *message, size_t message_size)
{
    const size_t expected = fmu_state_size(description, layout);
    char name[NAME_BYTES + 1], guid[GUID_BYTES + 1], text[FMU_TEXT_SIZE];
    char requirement[FMU_TEXT_SIZE], value_text[FMU_TEXT_SIZE];
    const unsigned char *p;
    uint32_t mode, flags;
    size_t i, k;
    if (size < HEADER_BYTES || memcmp(bytes, FMU_STATE_TAG, sizeof FMU_STATE_TAG) != 0) {
        snprintf(message, message_size, "FMU state refused: these %lu bytes are no FMU state "
                 "of an AUVMS native FMU (it starts with the tag %s)", (unsigned long)size,
                 FMU_STATE_TAG);
        return 0;
    }
    if (get_u32(bytes + 16) != FMU_STATE_VERSION) {
        snprintf(message, message_size, "FMU state refused: it has format version %lu, this "
                 "FMU reads version %u", (unsigned long)get_u32(bytes + 16), FMU_STATE_VERSION);
        return 0;
    }
    if (strcmp(get_text(bytes + 24, NAME_BYTES, name), description->model_name) != 0) {
        snprintf(message, message_size, "FMU state refused: it was saved by '%s', this is '%s'",
                 name, description->model_name);
        return 0;
    }
    if (strcmp(get_text(bytes + 88, GUID_BYTES, guid), description->guid) != 0) {
        snprintf(message, message_size, "FMU state refused: it was saved by another build of "
                 "%s (GUID %s, this build %s)", name, guid, description->guid);
        return 0;
    }
    if (size != expected || get_u32(bytes + 20) != expected
        || get_u32(bytes + 168) != description->variable_count
        || get_u32(bytes + 172) != model_values(layout)) {
        snprintf(message, message_size, "FMU state refused: it is %lu bytes (it says %lu), a "
                 "state of %s is %lu", (unsigned long)size, (unsigned long)get_u32(bytes + 20),
                 description->model_name, (unsigned long)expected);
        return 0;
    }
    if (get_u64(bytes + expected - 8) != fnv1a(bytes, expected - 8)) {
        snprintf(message, message_size, "FMU state refused: its checksum does not match its "
                 "bytes (damaged)");
        return 0;
    }
    mode = get_u32(bytes + 136);
    flags = get_u32(bytes + 140);
    if (mode > FMU_MODE_TERMINATED || flags > 7) {
        snprintf(message, message_size, "FMU state refused: mode %lu, flags %lu are not a "
                 "state's", (unsigned long)mode, (unsigned long)flags);
        return 0;
    }
    image->mode = (FmuMode)mode;
    image->experiment_set = (flags & FLAG_EXPERIMENT) != 0;
    image->stop_defined = (flags & FLAG_STOP) != 0;
    image->model_built = (flags & FLAG_MODEL) != 0;
    if (image->model_built != (image->mode >= FMU_MODE_STEP_COMPLETE)) {
        snprintf(message, message_size, "FMU state refused: it %s a model in mode %lu",
                 image->model_built ? "has" : "lacks", (unsigned long)mode);
        return 0;
    }
    image->start_time = get_f64(bytes + 144);
    image->stop_time = get_f64(bytes + 152);
    image->time = get_f64(bytes + 160);
    if (!isfinite(image->start_time) || !isfinite(image->stop_time) || !isfinite(image->time)) {
        snprintf(message, message_size, "FMU state refused: its start time, stop time or time "
                 "is not finite");
        return 0;
    }
    p = bytes + HEADER_BYTES;
    for (i = 0; i < description->variable_count; i++, p += 8) {
        const FmuVariable *v = &description->variables[i];
        const char *problem;
        image->values[i] = get_f64(p);
        problem = fmu_value_problem(v, image->values[i], requirement);
        if (problem != NULL) {
            snprintf(message, message_size, "FMU state refused: values.%s is %s, not %s",
                     v->name, fmu_value_text(v, image->values[i], value_text), problem);
            return 0;
        }
    }
    for (i = 0; i < layout->entry_count; i++) {
        const FmuStateEntry *entry = &layout->entries[i];
        unsigned char *state = image->model_state;
        for (k = 0; k < entry->count; k++, p += 8) {
            if (entry->kind == FMU_STATE_REAL) {
                const double v = get_f64(p);
                if (!isfinite(v)) {
                    snprintf(message, message_size, "FMU state refused: internal state %s[%lu] "
                             "is %s", entry->name, (unsigned long)k, fmu_time_text(v, text));
                    return 0;
                }
                if (image->model_built) memcpy(state + entry->offset + k * sizeof v, &v, sizeof v);
            } else {
                const int64_t v = (int64_t)get_u64(p);
                if (image->model_built) memcpy(state + entry->offset + k * sizeof v, &v, sizeof v);
            }
        }
    }
    return 1;
}
