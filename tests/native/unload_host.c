/*
 * A host that unloads FMUs, as FMI4j, FMU containers and some C tools do: it loads several
 * FMUs' binaries, instantiates, initializes and steps each, then, in the order given, frees
 * one instance and dlcloses its library while the others go on stepping; at the end it loads
 * every FMU again and runs it once more (a host that reloads an FMU it closed). No crash, exit
 * status 0: tests/test_unload.py.
 *
 * Usage: unload_host <order> <folder> <modelIdentifier> <guid> [<folder> <id> <guid> ...]
 * with <order> the indices of the FMUs in the order they are unloaded, e.g. 2,0,1. Prints one
 * line per event; exit status 1 with the reason on stderr when an FMI call fails.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define HOST_NAME "unload_host"
#include "host_common.h"

#define MAX_FMUS 8
#define STEPS 10
#define H 0.01

typedef struct {
    const char *folder, *identifier, *guid;
    void *library;
    fmi2Component component;
    double time;
} Fmu;

static void logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)environment, (void)category;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s] %d: %s\n", instance, (int)status, text);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static void *function(Fmu *fmu, const char *name)
{
    void *f = dlsym(fmu->library, name);
    if (f == NULL)
        fail("%s lacks %s", fmu->identifier, name);
    return f;
}

static void check(fmi2Status status, const char *what, const Fmu *fmu)
{
    if (status > fmi2Warning)
        fail("%s of %s returned %d", what, fmu->identifier, (int)status);
}

static void load_and_start(Fmu *fmu)
{
    char path[8192], uri[8192];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", fmu->folder, fmu->identifier);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu->library == NULL)
        fail("cannot load %s: %s", path, dlerror());
    snprintf(uri, sizeof uri, "file://%s/resources", fmu->folder);
    fmu->component = ((fmi2InstantiateTYPE *)function(fmu, "fmi2Instantiate"))(
        fmu->identifier, fmi2CoSimulation, fmu->guid, uri, &CALLBACKS, fmi2False, fmi2False);
    if (fmu->component == NULL)
        fail("fmi2Instantiate of %s failed", fmu->identifier);
    check(((fmi2SetupExperimentTYPE *)function(fmu, "fmi2SetupExperiment"))(
              fmu->component, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment", fmu);
    check(((fmi2EnterInitializationModeTYPE *)function(fmu, "fmi2EnterInitializationMode"))(
              fmu->component), "fmi2EnterInitializationMode", fmu);
    check(((fmi2ExitInitializationModeTYPE *)function(fmu, "fmi2ExitInitializationMode"))(
              fmu->component), "fmi2ExitInitializationMode", fmu);
    fmu->time = 0.0;
    printf("started %s\n", fmu->identifier);
}

static void step(Fmu *fmu, int steps)
{
    fmi2DoStepTYPE *do_step = function(fmu, "fmi2DoStep");
    fmi2GetRealTYPE *get_real = function(fmu, "fmi2GetReal");
    fmi2ValueReference vr = 0;
    fmi2Real value;
    for (int k = 0; k < steps; k++) {
        check(do_step(fmu->component, fmu->time, H, fmi2True), "fmi2DoStep", fmu);
        fmu->time += H;
    }
    check(get_real(fmu->component, &vr, 1, &value), "fmi2GetReal", fmu);
}

static void unload(Fmu *fmu)
{
    ((fmi2FreeInstanceTYPE *)function(fmu, "fmi2FreeInstance"))(fmu->component);
    if (dlclose(fmu->library) != 0)
        fail("dlclose of %s failed: %s", fmu->identifier, dlerror());
    fmu->component = NULL;
    fmu->library = NULL;
    printf("unloaded %s\n", fmu->identifier);
}

int main(int argc, char **argv)
{
    Fmu fmus[MAX_FMUS];
    int n = (argc - 2) / 3;
    if (argc < 5 || (argc - 2) % 3 != 0 || n > MAX_FMUS)
        fail("usage: unload_host <order> <folder> <modelIdentifier> <guid> ...");
    for (int i = 0; i < n; i++)
        fmus[i] = (Fmu){argv[2 + 3 * i], argv[3 + 3 * i], argv[4 + 3 * i], NULL, NULL, 0.0};
    int order[MAX_FMUS], m = 0;
    for (char *save, *item = strtok_r(argv[1], ",", &save); item && m < MAX_FMUS;
         item = strtok_r(NULL, ",", &save))
        order[m++] = atoi(item);
    if (m != n)
        fail("the order must name each of the %d FMUs once", n);
    for (int i = 0; i < n; i++) {
        load_and_start(&fmus[i]);
        step(&fmus[i], STEPS);
    }
    for (int k = 0; k < n; k++) {
        unload(&fmus[order[k]]);
        for (int i = 0; i < n; i++) /* the others live on */
            if (fmus[i].library != NULL)
                step(&fmus[i], STEPS);
    }
    for (int i = 0; i < n; i++) { /* load each again, as a host that reopens an FMU */
        load_and_start(&fmus[i]);
        step(&fmus[i], STEPS);
        unload(&fmus[i]);
    }
    puts("done");
    return 0;
}
