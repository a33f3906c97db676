/*
 * The FMI specification cases (tests/fmi_spec.py) in a host that is not a Python process: a
 * plain C program that loads one FMU's binary, runs a call script and prints what every call
 * returned, exactly as tests/fmi_spec_runner.py does through FMPy (the script format is in
 * tests/test_fmi_spec.py). It links nothing but libdl and reads no environment variable; a
 * refusal must come back as a status, never as a crash of this process.
 *
 * Usage: fmi_spec_host <script>; exit status 0 when the script ran to its end, whatever the
 * statuses, 1 on a script it cannot read.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

#define HOST_NAME "fmi_spec_host"
#include "host_common.h"

#define MAX_TOKENS 16
#define MAX_ITEMS 256
#define SLOTS 8

static void logger(fmi2ComponentEnvironment environment, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)environment, (void)instance, (void)category;
    char text[8192];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    for (char *c = text; *c; c++) /* one line, as the Python runner prints it */
        if (*c == '\n' || *c == '\r' || *c == '\t')
            *c = ' ';
    printf("log %d %s\n", (int)status, text);
    fflush(stdout);
}

static void *resolve(void *library, const char *name)
{
    void *function = dlsym(library, name);
    if (function == NULL)
        fail("the FMU's binary lacks %s", name);
    return function;
}

static int is_null(const char *token) { return strcmp(token, "@null") == 0; }

static const char *text_argument(const char *token)
{
    return is_null(token) ? NULL : strcmp(token, "@empty") == 0 ? "" : token;
}

/* A comma list into `items` (strings point into a copy kept in `storage`); the count. */
static size_t split(const char *token, char *storage, size_t storage_size, char **items)
{
    size_t n = 0;
    snprintf(storage, storage_size, "%s", token);
    if (strcmp(storage, "@empty") == 0)
        return 0;
    for (char *save, *item = strtok_r(storage, ",", &save); item && n < MAX_ITEMS;
         item = strtok_r(NULL, ",", &save))
        items[n++] = item;
    return n;
}

/* A value-reference list (a token of the script) into `vr`: vr, or NULL for @null. */
static const fmi2ValueReference *value_references(const char *token, fmi2ValueReference *vr)
{
    char storage[65536];
    char *items[MAX_ITEMS];
    if (is_null(token))
        return NULL;
    for (size_t i = 0, k = split(token, storage, sizeof storage, items); i < k; i++)
        vr[i] = (fmi2ValueReference)strtoul(items[i], NULL, 10);
    return vr;
}

static unsigned char *from_hex(const char *hex, size_t *size)
{
    size_t n = strlen(hex) / 2;
    unsigned char *bytes = malloc(n + 1);
    if (bytes == NULL)
        fail("out of memory");
    for (size_t i = 0; i < n; i++) {
        unsigned value;
        if (sscanf(hex + 2 * i, "%2x", &value) != 1)
            fail("bad hex: %s", hex);
        bytes[i] = (unsigned char)value;
    }
    *size = n;
    return bytes;
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

typedef struct {
    void *library;
    fmi2Component live, stale, handle;
    fmi2FMUstate states[SLOTS];
    fmi2CallbackFunctions callbacks, no_logger;
} Host;

#define F(name) ((name##TYPE *)resolve(host->library, #name))

static int slot(const char *token)
{
    int k = atoi(token);
    if (k < 0 || k >= SLOTS)
        fail("no state slot %s", token);
    return k;
}

/* Runs one command; prints its result line ("call <status> [values] seconds=..."). */
static void run(Host *host, char **t, int n)
{
    const char *command = t[0];
    char storage[65536];
    char *items[MAX_ITEMS];
    char result[65536 + 64] = "";
    double started = now();
    fmi2Component c = host->handle;
    int status = 0;
#define NEED(count)                                                                        \
    if (n != (count) + 1)                                                                  \
        fail("%s needs %d arguments", command, count)
    if (strcmp(command, "instantiate") == 0) {
        NEED(6);
        const fmi2CallbackFunctions *functions =
            strcmp(t[5], "ok") == 0 ? &host->callbacks
            : strcmp(t[5], "nologger") == 0 ? &host->no_logger : NULL;
        fmi2Component made = F(fmi2Instantiate)(text_argument(t[1]), (fmi2Type)atoi(t[2]),
                                                text_argument(t[3]), text_argument(t[4]),
                                                functions, fmi2False, atoi(t[6]));
        if (made != NULL)
            host->live = host->handle = made;
        status = made != NULL ? 0 : -1;
    } else if (strcmp(command, "free") == 0) {
        F(fmi2FreeInstance)(host->handle);
        host->stale = host->handle;
        host->live = host->handle = NULL;
    } else if (strcmp(command, "handle") == 0) {
        NEED(1);
        host->handle = strcmp(t[1], "null") == 0 ? NULL
                     : strcmp(t[1], "stale") == 0 ? host->stale : host->live;
    } else if (strcmp(command, "enterInitializationMode") == 0) {
        status = F(fmi2EnterInitializationMode)(c);
    } else if (strcmp(command, "exitInitializationMode") == 0) {
        status = F(fmi2ExitInitializationMode)(c);
    } else if (strcmp(command, "terminate") == 0) {
        status = F(fmi2Terminate)(c);
    } else if (strcmp(command, "reset") == 0) {
        status = F(fmi2Reset)(c);
    } else if (strcmp(command, "cancelStep") == 0) {
        status = F(fmi2CancelStep)(c);
    } else if (strcmp(command, "setupExperiment") == 0) {
        NEED(5);
        status = F(fmi2SetupExperiment)(c, atoi(t[1]), strtod(t[2], NULL), strtod(t[3], NULL),
                                        atoi(t[4]), strtod(t[5], NULL));
    } else if (strcmp(command, "doStep") == 0) {
        NEED(2);
        status = F(fmi2DoStep)(c, strtod(t[1], NULL), strtod(t[2], NULL), fmi2True);
    } else if (strcmp(command, "steps") == 0) {
        NEED(3);
        long count = atol(t[1]), done = 0;
        double start = strtod(t[2], NULL), h = strtod(t[3], NULL);
        fmi2DoStepTYPE *step = F(fmi2DoStep);
        while (done < count && (status = step(c, start + done * h, h, fmi2True)) == fmi2OK)
            done++;
        snprintf(result, sizeof result, " %ld", done);
    } else if (strncmp(command, "get", 3) == 0 && (strcmp(command + 3, "Real") == 0
               || strcmp(command + 3, "Integer") == 0 || strcmp(command + 3, "Boolean") == 0
               || strcmp(command + 3, "String") == 0)) {
        NEED(3);
        size_t nvr = strtoul(t[1], NULL, 10);
        fmi2ValueReference vr[MAX_ITEMS];
        const fmi2ValueReference *vrs = value_references(t[2], vr);
        fmi2Real reals[MAX_ITEMS];
        fmi2Integer integers[MAX_ITEMS];
        fmi2String strings[MAX_ITEMS];
        int buffered = !is_null(t[3]);
        char kind = command[3];
        if (kind == 'R')
            status = F(fmi2GetReal)(c, vrs, nvr, buffered ? reals : NULL);
        else if (kind == 'I')
            status = F(fmi2GetInteger)(c, vrs, nvr, buffered ? integers : NULL);
        else if (kind == 'B')
            status = F(fmi2GetBoolean)(c, vrs, nvr, buffered ? integers : NULL);
        else
            status = F(fmi2GetString)(c, vrs, nvr, buffered ? strings : NULL);
        for (size_t i = 0; buffered && status <= fmi2Warning && i < nvr; i++) {
            size_t used = strlen(result);
            if (kind == 'R')
                snprintf(result + used, sizeof result - used, " %.17g", reals[i]);
            else if (kind == 'S')
                snprintf(result + used, sizeof result - used, " %s",
                         strings[i] ? strings[i] : "");
            else
                snprintf(result + used, sizeof result - used, " %d", (int)integers[i]);
        }
    } else if (strncmp(command, "set", 3) == 0 && (strcmp(command + 3, "Real") == 0
               || strcmp(command + 3, "Integer") == 0 || strcmp(command + 3, "Boolean") == 0
               || strcmp(command + 3, "String") == 0)) {
        NEED(3);
        size_t nvr = strtoul(t[1], NULL, 10);
        fmi2ValueReference vr[MAX_ITEMS];
        const fmi2ValueReference *vrs = value_references(t[2], vr);
        char values_storage[65536];
        char *values[MAX_ITEMS];
        int given = !is_null(t[3]);
        size_t k = given ? split(t[3], values_storage, sizeof values_storage, values) : 0;
        fmi2Real reals[MAX_ITEMS];
        fmi2Integer integers[MAX_ITEMS];
        fmi2String strings[MAX_ITEMS];
        for (size_t i = 0; i < k; i++) {
            reals[i] = strtod(values[i], NULL);
            integers[i] = (fmi2Integer)strtol(values[i], NULL, 10);
            strings[i] = values[i];
        }
        char kind = command[3];
        if (kind == 'R')
            status = F(fmi2SetReal)(c, vrs, nvr, given ? reals : NULL);
        else if (kind == 'I')
            status = F(fmi2SetInteger)(c, vrs, nvr, given ? integers : NULL);
        else if (kind == 'B')
            status = F(fmi2SetBoolean)(c, vrs, nvr, given ? integers : NULL);
        else
            status = F(fmi2SetString)(c, vrs, nvr, given ? strings : NULL);
    } else if (strcmp(command, "getStatus") == 0 || strcmp(command, "getIntegerStatus") == 0
               || strcmp(command, "getBooleanStatus") == 0) {
        NEED(2);
        fmi2StatusKind kind = (fmi2StatusKind)atoi(t[1]);
        int buffered = !is_null(t[2]);
        fmi2Status status_value = fmi2OK;
        fmi2Integer integer_value = 0;
        fmi2Boolean boolean_value = fmi2False;
        int value = 0;
        if (command[3] == 'S') {
            status = F(fmi2GetStatus)(c, kind, buffered ? &status_value : NULL);
            value = status_value;
        } else if (command[3] == 'I') {
            status = F(fmi2GetIntegerStatus)(c, kind, buffered ? &integer_value : NULL);
            value = integer_value;
        } else {
            status = F(fmi2GetBooleanStatus)(c, kind, buffered ? &boolean_value : NULL);
            value = boolean_value;
        }
        if (buffered && status == fmi2OK)
            snprintf(result, sizeof result, " %d", value);
    } else if (strcmp(command, "getRealStatus") == 0) {
        NEED(2);
        fmi2Real value;
        int buffered = !is_null(t[2]);
        status = F(fmi2GetRealStatus)(c, (fmi2StatusKind)atoi(t[1]), buffered ? &value : NULL);
        if (buffered && status == fmi2OK)
            snprintf(result, sizeof result, " %.17g", value);
    } else if (strcmp(command, "getStringStatus") == 0) {
        NEED(2);
        fmi2String value;
        int buffered = !is_null(t[2]);
        status = F(fmi2GetStringStatus)(c, (fmi2StatusKind)atoi(t[1]), buffered ? &value : NULL);
    } else if (strcmp(command, "getFMUstate") == 0) {
        NEED(1);
        status = F(fmi2GetFMUstate)(c, &host->states[slot(t[1])]);
    } else if (strcmp(command, "freeFMUstate") == 0) {
        NEED(1);
        status = F(fmi2FreeFMUstate)(c, &host->states[slot(t[1])]);
    } else if (strcmp(command, "setFMUstate") == 0) {
        NEED(1);
        status = F(fmi2SetFMUstate)(c, is_null(t[1]) ? NULL : host->states[slot(t[1])]);
    } else if (strcmp(command, "serialize") == 0) {
        NEED(1);
        size_t size = 0;
        status = F(fmi2SerializedFMUstateSize)(c, host->states[slot(t[1])], &size);
        if (status <= fmi2Warning) {
            fmi2Byte *bytes = malloc(size + 1);
            status = F(fmi2SerializeFMUstate)(c, host->states[slot(t[1])], bytes, size);
            for (size_t i = 0; status <= fmi2Warning && i < size && 2 * i + 3 < sizeof result;
                 i++)
                snprintf(result + 1 + 2 * i, 3, "%02x", (unsigned char)bytes[i]);
            result[0] = ' ';
            free(bytes);
        }
    } else if (strcmp(command, "deserialize") == 0) {
        NEED(2);
        size_t size;
        unsigned char *bytes = from_hex(t[2], &size);
        status = F(fmi2DeSerializeFMUstate)(c, (const fmi2Byte *)bytes, size,
                                           &host->states[slot(t[1])]);
        free(bytes);
    } else if (strcmp(command, "setDebugLogging") == 0) {
        NEED(3);
        size_t count = strtoul(t[2], NULL, 10);
        int given = !is_null(t[3]);
        size_t k = given ? split(t[3], storage, sizeof storage, items) : 0;
        (void)k;
        status = F(fmi2SetDebugLogging)(c, atoi(t[1]), count,
                                        given ? (const fmi2String *)items : NULL);
    } else if (strcmp(command, "getDirectionalDerivative") == 0) {
        NEED(1);
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(t[1], NULL, 10);
        fmi2Real known = 0.0, unknown = 0.0;
        status = F(fmi2GetDirectionalDerivative)(c, &vr, 1, &vr, 1, &known, &unknown);
    } else if (strcmp(command, "setRealInputDerivatives") == 0
               || strcmp(command, "getRealOutputDerivatives") == 0) {
        NEED(1);
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(t[1], NULL, 10);
        fmi2Integer order = 1;
        fmi2Real value = 0.0;
        status = command[0] == 's'
                     ? F(fmi2SetRealInputDerivatives)(c, &vr, 1, &order, &value)
                     : F(fmi2GetRealOutputDerivatives)(c, &vr, 1, &order, &value);
    } else {
        fail("unknown command %s", command);
    }
    printf("call %d%s seconds=%.6f\n", status, result, now() - started);
    fflush(stdout);
}

int main(int argc, char **argv)
{
    if (argc != 2)
        fail("usage: fmi_spec_host <script>");
    FILE *script = fopen(argv[1], "r");
    if (script == NULL)
        fail("cannot read %s", argv[1]);
    static char line[1 << 20];
    Host host = {0};
    host.callbacks.logger = logger;
    host.callbacks.allocateMemory = calloc;
    host.callbacks.freeMemory = free;
    host.no_logger = host.callbacks;
    host.no_logger.logger = NULL;
    while (fgets(line, sizeof line, script) != NULL) {
        char *t[MAX_TOKENS];
        int n = 0;
        for (char *save, *token = strtok_r(line, " \r\n", &save); token && n < MAX_TOKENS;
             token = strtok_r(NULL, " \r\n", &save))
            t[n++] = token;
        if (n == 0)
            continue;
        if (strcmp(t[0], "load") == 0) {
            char path[8192];
            if (n != 3)
                fail("load needs a folder and a model identifier");
            snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", t[1], t[2]);
            host.library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
            if (host.library == NULL)
                fail("cannot load %s: %s", path, dlerror());
        } else if (strcmp(t[0], "case") == 0) {
            if (host.live != NULL)
                ((fmi2FreeInstanceTYPE *)resolve(host.library, "fmi2FreeInstance"))(host.live);
            host.live = host.stale = host.handle = NULL;
            printf("case %s\n", n > 1 ? t[1] : "?");
            fflush(stdout);
        } else {
            run(&host, t, n);
        }
    }
    fclose(script);
    if (host.live != NULL)
        ((fmi2FreeInstanceTYPE *)resolve(host.library, "fmi2FreeInstance"))(host.live);
    puts("done");
    return 0;
}
