/*
 * A minimal FMI 2.0 co-simulation host in plain C: the tests' stand-in for a tool that is not
 * a Python process (FMU Compliance Checker, fmusim, commercial tools). It links nothing but
 * libdl (on Windows: KERNEL32), reads no environment variable, and runs instances wired by a
 * text description:
 *
 *     instance <name> <unzipped FMU directory> <modelIdentifier> <guid>
 *     real <instance> <valueReference> <value>        start value (set in initialization mode)
 *     integer <instance> <valueReference> <value>
 *     boolean <instance> <valueReference> <0|1>
 *     connect <from instance> <output vr> <to instance> <input vr>     (Real variables)
 *     record <instance> <valueReference> <column name>                 (Real variables)
 *     step <communication step size>
 *     steps <number of steps>
 *
 * Blank lines and lines starting with '#' are ignored. The host instantiates every instance
 * (in the order given), initializes it at time 0 with its start values, and then, for each
 * communication point t: writes the recorded variables as a CSV row, copies every connected
 * output to its input, and steps every instance from t (fixed-step Jacobi scheme, the one
 * tests/test_native_host.py repeats through FMPy). The last row is written after the last
 * step. Per instance it prints the mean wall-clock cost of fmi2DoStep, and the mean cost of
 * one whole communication step, as "timing <instance|step> <microseconds>" lines on stdout.
 *
 * Usage: fmi2_host <description> <results.csv>; exit status 0 on success, 1 on any FMI
 * status worse than fmi2Warning or a bad description, with the reason on stderr.
 *
 * The same source builds for Windows (x86_64-w64-mingw32-gcc; run under wine by the tests):
 * it then loads <directory>/binaries/win64/<identifier>.dll, and a directory such as
 * Z:/tmp/fmu becomes the resource URI file:///Z:/tmp/fmu/resources.
 */
#define _GNU_SOURCE
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if defined(_WIN32)
#include <windows.h>
#define PLATFORM "win64"
#define LIBRARY_SUFFIX ".dll"
#else
#include <dlfcn.h>
#define PLATFORM "linux64"
#define LIBRARY_SUFFIX ".so"
#endif

#include "fmi2Functions.h"

#define HOST_NAME "fmi2_host"
#include "host_common.h"

#define MAX_INSTANCES 32
#define MAX_ITEMS 512
#define MAX_TEXT 4096

typedef struct {
    void *library;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2TerminateTYPE *terminate;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
} Api;

typedef struct {
    char name[256];
    Api api;
    fmi2Component component;
    double do_step_seconds; /* summed wall-clock time inside fmi2DoStep */
} Instance;

typedef enum { START_REAL, START_INTEGER, START_BOOLEAN } StartKind;

typedef struct {
    int instance;
    fmi2ValueReference vr;
    StartKind kind;
    double value;
} StartValue;

typedef struct {
    int from, to;
    fmi2ValueReference output, input;
} Connection;

typedef struct {
    int instance;
    fmi2ValueReference vr;
    char column[256];
} Recorded;

typedef struct {
    Instance instances[MAX_INSTANCES];
    int n_instances;
    StartValue starts[MAX_ITEMS];
    int n_starts;
    Connection connections[MAX_ITEMS];
    int n_connections;
    Recorded recorded[MAX_ITEMS];
    int n_recorded;
    double step;
    long steps;
} System;

static void copy_text(char *target, size_t size, const char *text)
{
    if (snprintf(target, size, "%s", text) >= (int)size)
        fail("name too long: %s", text);
}

static void logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)environment;
    char text[MAX_TEXT];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s] status %d %s: %s\n", instance, (int)status,
            category != NULL ? category : "", text);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void check(fmi2Status status, const char *function, const Instance *instance)
{
    if (status > fmi2Warning)
        fail("%s of %s returned status %d", function, instance->name, (int)status);
}

#if defined(_WIN32)
static void *open_library(const char *path)
{
    return (void *)LoadLibraryA(path);
}

static const char *library_error(void)
{
    static char text[64];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}

static void *symbol(void *library, const char *name)
{
    void *function;
    FARPROC address = GetProcAddress((HMODULE)library, name);
    memcpy(&function, &address, sizeof function);
    return function;
}
#else
static void *open_library(const char *path)
{
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
}

static const char *library_error(void)
{
    return dlerror();
}

static void *symbol(void *library, const char *name)
{
    return dlsym(library, name);
}
#endif

static void *resolve(void *library, const char *name, const char *path)
{
    void *function = symbol(library, name);
    if (function == NULL)
        fail("%s lacks %s", path, name);
    return function;
}

/* Loads <directory>/binaries/<platform>/<identifier>.<so|dll> (the loader shares one copy
 * among the instances of an FMU) and resolves the functions the host calls. */
static Api load_api(const char *directory, const char *identifier)
{
    char path[MAX_TEXT];
    if (snprintf(path, sizeof path, "%s/binaries/" PLATFORM "/%s" LIBRARY_SUFFIX, directory,
                 identifier) >= (int)sizeof path)
        fail("path too long: %s", directory);
    Api api = {0};
    api.library = open_library(path);
    if (api.library == NULL)
        fail("cannot load %s: %s", path, library_error());
#define RESOLVE(field, name) api.field = (name##TYPE *)resolve(api.library, #name, path)
    RESOLVE(instantiate, fmi2Instantiate);
    RESOLVE(free_instance, fmi2FreeInstance);
    RESOLVE(setup_experiment, fmi2SetupExperiment);
    RESOLVE(enter_initialization, fmi2EnterInitializationMode);
    RESOLVE(exit_initialization, fmi2ExitInitializationMode);
    RESOLVE(terminate, fmi2Terminate);
    RESOLVE(get_real, fmi2GetReal);
    RESOLVE(set_real, fmi2SetReal);
    RESOLVE(set_integer, fmi2SetInteger);
    RESOLVE(set_boolean, fmi2SetBoolean);
    RESOLVE(do_step, fmi2DoStep);
#undef RESOLVE
    return api;
}

/* The file: URI of <directory>/resources, percent-encoded (RFC 3986: every byte but the
 * unreserved characters and '/' as %XX; a drive letter's ':' kept, a '\' written as '/'). */
static void resource_uri(const char *directory, char *uri, size_t size)
{
    static const char unreserved[] = "-._~/";
    size_t used = (size_t)snprintf(uri, size, "file://%s",
                                   directory[0] != '\0' && directory[1] == ':' ? "/" : "");
    for (const char *c = directory; *c != '\0' && used + 4 < size; c++) {
        const unsigned char byte = (unsigned char)(*c == '\\' ? '/' : *c);
        if ((byte >= 'a' && byte <= 'z') || (byte >= 'A' && byte <= 'Z')
            || (byte >= '0' && byte <= '9') || (byte != '\0' && strchr(unreserved, byte))
            || (byte == ':' && c == directory + 1))
            uri[used++] = (char)byte;
        else
            used += (size_t)snprintf(uri + used, size - used, "%%%02X", byte);
    }
    if (used + sizeof "/resources" > size)
        fail("path too long: %s", directory);
    strcpy(uri + used, "/resources");
}

static int instance_index(const System *system, const char *name)
{
    for (int i = 0; i < system->n_instances; i++)
        if (strcmp(system->instances[i].name, name) == 0)
            return i;
    fail("unknown instance %s", name);
    return -1;
}

static void add_instance(System *system, const char *name, const char *directory,
                         const char *identifier, const char *guid)
{
    if (system->n_instances == MAX_INSTANCES)
        fail("more than %d instances", MAX_INSTANCES);
    Instance *instance = &system->instances[system->n_instances++];
    copy_text(instance->name, sizeof instance->name, name);
    instance->api = load_api(directory, identifier);
    char resources[MAX_TEXT];
    resource_uri(directory, resources, sizeof resources);
    instance->component = instance->api.instantiate(name, fmi2CoSimulation, guid, resources,
                                                    &callbacks, fmi2False, fmi2False);
    if (instance->component == NULL)
        fail("fmi2Instantiate of %s (%s) failed", name, directory);
}

static void read_description(System *system, const char *path)
{
    FILE *file = fopen(path, "r");
    if (file == NULL)
        fail("cannot open %s", path);
    char line[MAX_TEXT], a[MAX_TEXT], b[MAX_TEXT], c[MAX_TEXT], d[MAX_TEXT], e[MAX_TEXT];
    for (int number = 1; fgets(line, sizeof line, file) != NULL; number++) {
        int n = sscanf(line, "%s %s %s %s %s", a, b, c, d, e);
        if (n <= 0 || a[0] == '#')
            continue;
        if (strcmp(a, "instance") == 0 && n == 5) {
            add_instance(system, b, c, d, e);
        } else if ((strcmp(a, "real") == 0 || strcmp(a, "integer") == 0
                    || strcmp(a, "boolean") == 0) && n == 4 && system->n_starts < MAX_ITEMS) {
            StartValue *start = &system->starts[system->n_starts++];
            start->instance = instance_index(system, b);
            start->vr = (fmi2ValueReference)strtoul(c, NULL, 10);
            start->kind = a[0] == 'r' ? START_REAL : a[0] == 'i' ? START_INTEGER : START_BOOLEAN;
            start->value = strtod(d, NULL);
        } else if (strcmp(a, "connect") == 0 && n == 5 && system->n_connections < MAX_ITEMS) {
            Connection *connection = &system->connections[system->n_connections++];
            connection->from = instance_index(system, b);
            connection->output = (fmi2ValueReference)strtoul(c, NULL, 10);
            connection->to = instance_index(system, d);
            connection->input = (fmi2ValueReference)strtoul(e, NULL, 10);
        } else if (strcmp(a, "record") == 0 && n == 4 && system->n_recorded < MAX_ITEMS) {
            Recorded *recorded = &system->recorded[system->n_recorded++];
            recorded->instance = instance_index(system, b);
            recorded->vr = (fmi2ValueReference)strtoul(c, NULL, 10);
            copy_text(recorded->column, sizeof recorded->column, d);
        } else if (strcmp(a, "step") == 0 && n == 2) {
            system->step = strtod(b, NULL);
        } else if (strcmp(a, "steps") == 0 && n == 2) {
            system->steps = strtol(b, NULL, 10);
        } else {
            fail("%s:%d: cannot read (or too many items): %s", path, number, line);
        }
    }
    fclose(file);
    if (!(system->step > 0) || system->steps <= 0)
        fail("%s must give a step > 0 and steps > 0", path);
}

static void set_start_value(const System *system, const StartValue *start)
{
    const Instance *instance = &system->instances[start->instance];
    if (start->kind == START_REAL) {
        fmi2Real value = start->value;
        check(instance->api.set_real(instance->component, &start->vr, 1, &value), "fmi2SetReal",
              instance);
    } else if (start->kind == START_INTEGER) {
        fmi2Integer value = (fmi2Integer)start->value;
        check(instance->api.set_integer(instance->component, &start->vr, 1, &value),
              "fmi2SetInteger", instance);
    } else {
        fmi2Boolean value = start->value != 0;
        check(instance->api.set_boolean(instance->component, &start->vr, 1, &value),
              "fmi2SetBoolean", instance);
    }
}

static void initialize(const System *system)
{
    for (int i = 0; i < system->n_instances; i++) {
        const Instance *instance = &system->instances[i];
        check(instance->api.setup_experiment(instance->component, fmi2False, 0.0, 0.0, fmi2False,
                                             0.0), "fmi2SetupExperiment", instance);
        check(instance->api.enter_initialization(instance->component),
              "fmi2EnterInitializationMode", instance);
        for (int s = 0; s < system->n_starts; s++)
            if (system->starts[s].instance == i)
                set_start_value(system, &system->starts[s]);
        check(instance->api.exit_initialization(instance->component),
              "fmi2ExitInitializationMode", instance);
    }
}

static fmi2Real get_real(const Instance *instance, fmi2ValueReference vr)
{
    fmi2Real value;
    check(instance->api.get_real(instance->component, &vr, 1, &value), "fmi2GetReal", instance);
    return value;
}

static void write_row(const System *system, FILE *csv, double time)
{
    fprintf(csv, "%.17g", time);
    for (int r = 0; r < system->n_recorded; r++) {
        const Recorded *recorded = &system->recorded[r];
        fprintf(csv, ",%.17g", get_real(&system->instances[recorded->instance], recorded->vr));
    }
    fputc('\n', csv);
}

static void exchange(const System *system)
{
    for (int k = 0; k < system->n_connections; k++) {
        const Connection *connection = &system->connections[k];
        const Instance *to = &system->instances[connection->to];
        fmi2Real value = get_real(&system->instances[connection->from], connection->output);
        check(to->api.set_real(to->component, &connection->input, 1, &value), "fmi2SetReal", to);
    }
}

static double seconds_now(void)
{
#if defined(_WIN32)
    LARGE_INTEGER count, frequency;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&frequency);
    return (double)count.QuadPart / (double)frequency.QuadPart;
#else
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return now.tv_sec + 1e-9 * now.tv_nsec;
#endif
}

static void step_all(System *system, double time)
{
    for (int i = 0; i < system->n_instances; i++) {
        Instance *instance = &system->instances[i];
        double start = seconds_now();
        fmi2Status status = instance->api.do_step(instance->component, time, system->step,
                                                  fmi2True);
        instance->do_step_seconds += seconds_now() - start;
        check(status, "fmi2DoStep", instance);
    }
}

static void simulate(System *system, FILE *csv)
{
    fputs("time", csv);
    for (int r = 0; r < system->n_recorded; r++)
        fprintf(csv, ",%s", system->recorded[r].column);
    fputc('\n', csv);
    double start = seconds_now();
    for (long k = 0; k < system->steps; k++) {
        double time = k * system->step; /* not summed: no drift of communication points */
        write_row(system, csv, time);
        exchange(system);
        step_all(system, time);
    }
    double elapsed = seconds_now() - start;
    write_row(system, csv, system->steps * system->step);
    for (int i = 0; i < system->n_instances; i++)
        printf("timing %s %.3f\n", system->instances[i].name,
               1e6 * system->instances[i].do_step_seconds / system->steps);
    printf("timing step %.3f\n", 1e6 * elapsed / system->steps);
}

static void finish(const System *system)
{
    for (int i = 0; i < system->n_instances; i++) {
        const Instance *instance = &system->instances[i];
        check(instance->api.terminate(instance->component), "fmi2Terminate", instance);
        instance->api.free_instance(instance->component);
    }
}

int main(int argc, char **argv)
{
    if (argc != 3)
        fail("usage: fmi2_host <description> <results.csv>");
    static System system; /* large: not on the stack */
    read_description(&system, argv[1]);
    FILE *csv = fopen(argv[2], "w");
    if (csv == NULL)
        fail("cannot write %s", argv[2]);
    initialize(&system);
    simulate(&system, csv);
    fclose(csv);
    finish(&system);
    return 0;
}
