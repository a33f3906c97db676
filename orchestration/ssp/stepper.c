/*
 * stepper.c: the stepping loop of orchestration/ssp/master.py in C.
 *
 * The master's Python loop (master._Run.step_in_python) is the readable form and the one an
 * instrumented run takes; this is the same loop, call for call, for speed: through ctypes
 * each FMI call costs the master one to three microseconds, more than a native FMU's own
 * work for most of them. The master fills a Loop (every pointer its own: FMI functions,
 * instances, value references, exchange buffers, the results table) and runs the steps in
 * chunks, testing for a stop request and showing progress between them.
 *
 * Per communication step k (t = start + k step):
 *   every component: fmi2DoStep(t, step, fmi2True);
 *   every get call (fmi2Get<Type> into its window of the output buffer);
 *   every route copies an output into a connected input, then every transformed connection
 *   (Real) sets input = factor * output + offset;
 *   every set call (fmi2Set<Type> from its window of the input buffer);
 *   a table row (time, then every recorded output or input as a double) after every
 *   `interval` steps and after the last one.
 * A status above fmi2Warning ends the chunk with the call that gave it (Failure); the master
 * raises the error the Python loop would.
 *
 * Compiled with -ffp-contract=off: factor * output + offset must round as Python's does.
 */
#include <stddef.h>
#include <string.h>

#define FMI2_WARNING 1
#define FMI2_TRUE 1

typedef int (*DoStepFunction)(void *instance, double t, double h, int no_prior_state);
typedef int (*TransferFunction)(void *instance, const unsigned int *references, size_t count,
                                void *values);

typedef struct {
    void *function;                 /* an fmi2Get<Type> or fmi2Set<Type> */
    void *instance;
    const unsigned int *references;
    size_t count;
    void *values;                   /* its window of an exchange buffer */
} Transfer;

typedef struct {
    size_t components;
    void *const *do_steps;          /* fmi2DoStep of each component, in stepping order */
    void *const *instances;
    size_t gets, sets;
    const Transfer *get, *set;
    size_t routes;                  /* input <- output, `route_size` bytes each */
    void *const *route_to;
    const void *const *route_from;
    const size_t *route_size;
    size_t transforms;              /* Real input <- factor * output + offset */
    double *const *transform_to;
    const double *const *transform_from;
    const double *factor, *offset;
    size_t recorded;                /* table columns after time */
    const void *const *record_from;
    const int *record_real;         /* 1: a double; 0: an int (fmi2Integer, fmi2Boolean) */
    double *table;                  /* rows of 1 + recorded doubles */
} Loop;

enum { FAILED_NOWHERE = 0, FAILED_STEP = 1, FAILED_GET = 2, FAILED_SET = 3 };

typedef struct {
    int where;                      /* FAILED_* */
    size_t index;                   /* of the component (step) or call (get, set) */
    int status;
    long long k;                    /* the step */
} Failure;

/* The digest of this file it was built from: the master uses only a current build. */
#ifndef STEPPER_DIGEST
#error "compile with -DSTEPPER_DIGEST=\"<sha256 of stepper.c>\""
#endif

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

EXPORT const char *auvms_stepper_digest(void)
{
    return STEPPER_DIGEST;
}

static int transfer(const Transfer *calls, size_t n, int where, long long k, Failure *failure)
{
    for (size_t i = 0; i < n; i++) {
        int status = ((TransferFunction)calls[i].function)(calls[i].instance,
                                                           calls[i].references,
                                                           calls[i].count, calls[i].values);
        if (status > FMI2_WARNING) {
            failure->where = where, failure->index = i, failure->status = status;
            failure->k = k;
            return 0;
        }
    }
    return 1;
}

static void record(const Loop *loop, long long row, double t)
{
    double *cell = loop->table + row * (long long)(1 + loop->recorded);
    cell[0] = t;
    for (size_t c = 0; c < loop->recorded; c++)
        cell[1 + c] = loop->record_real[c] ? *(const double *)loop->record_from[c]
                                           : (double)*(const int *)loop->record_from[c];
}

/* Steps k .. end - 1 of n_steps; *row is the next table row. 1 when all went, 0 on a failure
 * (the steps before it are done and recorded). */
EXPORT int auvms_steps(const Loop *loop, double start, double step, long long k,
                       long long end, long long n_steps, long long interval, long long *row,
                       Failure *failure)
{
    failure->where = FAILED_NOWHERE;
    for (; k < end; k++) {
        const double t = start + (double)k * step;
        for (size_t i = 0; i < loop->components; i++) {
            int status = ((DoStepFunction)loop->do_steps[i])(loop->instances[i], t, step,
                                                             FMI2_TRUE);
            if (status > FMI2_WARNING) {
                failure->where = FAILED_STEP, failure->index = i, failure->status = status;
                failure->k = k;
                return 0;
            }
        }
        if (!transfer(loop->get, loop->gets, FAILED_GET, k, failure)) return 0;
        for (size_t r = 0; r < loop->routes; r++)
            memcpy(loop->route_to[r], loop->route_from[r], loop->route_size[r]);
        for (size_t x = 0; x < loop->transforms; x++)
            *loop->transform_to[x] = loop->factor[x] * *loop->transform_from[x] +
                                     loop->offset[x];
        if (!transfer(loop->set, loop->sets, FAILED_SET, k, failure)) return 0;
        if ((k + 1) % interval == 0 || k + 1 == n_steps) {
            record(loop, *row, start + (double)(k + 1) * step);
            *row += 1;
        }
    }
    return 1;
}
