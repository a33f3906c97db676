/*
 * FMI 2.0 Co-Simulation front binary of the project's pythonfmu FMUs.
 *
 * orchestration/build.py ships this library as binaries/linux64/<modelIdentifier>.so and
 * pythonfmu's own binary beside it as <modelIdentifier>_pythonfmu.so (the "backend"). The
 * FMUs behave as docs/fmi-behaviour.md specifies; the work is split with the Python base
 * class (fmus/common/auvmsfmi/slave.py) by what each side sees. The shim sees every call with
 * its raw arguments, before pythonfmu's C++ dereferences them:
 *
 * 1. The state machine. Each instance is in one FMI state (instantiated, initializationMode,
 *    stepComplete, terminated, error, fatal); a function FMI does not allow in it returns
 *    fmi2Error without reaching Python, and every fmi2Error moves the instance to error,
 *    from which only getters, the FMU-state functions, fmi2Reset and fmi2FreeInstance are
 *    allowed. A handle this library did not return (or has freed) is refused.
 *
 * 2. Arguments. NULL arrays with counts > 0, Booleans other than 0 and 1, bad debug-logging
 *    categories and every fmi2Instantiate argument (instance name, fmuType, GUID, the
 *    resource URI, percent-decoded) are refused with a message; the functions the FMUs do not
 *    implement (derivatives, asynchronous steps, status queries) are answered here.
 *
 * 3. Refusals become fmi2Error. pythonfmu turns every Python exception into fmi2Fatal and
 *    releases the slave object; the base class therefore catches everything and logs its
 *    message with status fmi2Error behind REFUSAL_MARKER. The shim's logger recognises the
 *    marker, forwards the message without it, and the call returns fmi2Error. Two more
 *    markers carry what only Python knows: the state an instance returned to in
 *    fmi2SetFMUstate (MODE_MARKER), and a KeyboardInterrupt that ended a call
 *    (INTERRUPT_MARKER), which the shim re-arms for the host once the call has returned.
 *
 * 4. Messages are never lost. pythonfmu drops every message while logging is off, so the shim
 *    keeps the backend's logging on and applies the host's loggingOn / categories itself.
 *    Messages with status fmi2Error or fmi2Fatal always reach the host.
 *
 * 5. The FMU loads in any host, not only in a Python process. pythonfmu's binary leaves
 *    Python's C symbols unresolved (PythonFMU #202) and lets the embedded interpreter find its
 *    prefix through the host's PATH. In a host without Python the shim finds a Python of the
 *    build's version (the recorded one, else AUVMS_FMU_PYTHON, else python3.X on PATH), loads
 *    its libpython with RTLD_GLOBAL and names that interpreter as the program before Python
 *    starts; it restores the host's SIGINT, SIGPIPE and SIGXFSZ dispositions, which Python's
 *    start changes. In a Python host it only checks the Python version.
 *
 *    Defects of pythonfmu's binary mended here: it creates and destroys a Python thread state
 *    per call from a thread Python does not know (keep_python_thread_state), it releases its
 *    interpreter twice at process exit (release_python_at_exit), and it finalizes the
 *    interpreter when its library is unloaded, which other FMUs of the process may still be
 *    using: this library pins itself, so the interpreter ends only with the process.
 *
 * 6. Bad FMU-state arguments (NULL pointers, a buffer too small) get fmi2Error, not a crash
 *    or a truncated state in the backend, and a previous state passed to fmi2GetFMUstate or
 *    fmi2DeSerializeFMUstate for re-use is freed (the backend would leak it).
 *
 * Only the Co-Simulation and common functions exist: the FMUs declare no Model Exchange.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <wchar.h>

#include "fmi2Functions.h"

/* The Python runtime of the build (orchestration/build.py defines them): the interpreter whose
 * site-packages the FMUs may use, its libpython, its version "X.Y" and the platform's
 * multiarch triplet (libraries of Debian-style prefixes live in lib/<triplet>/). */
#if !defined(AUVMS_LIBPYTHON) || !defined(AUVMS_PYTHON_PROGRAM) || \
    !defined(AUVMS_PYTHON_VERSION) || !defined(AUVMS_MULTIARCH)
#error "compile with -DAUVMS_LIBPYTHON, -DAUVMS_PYTHON_PROGRAM, -DAUVMS_PYTHON_VERSION, -DAUVMS_MULTIARCH"
#endif
/* The environment variable naming a Python to use when the recorded one is missing. */
#define PYTHON_VARIABLE "AUVMS_FMU_PYTHON"

/* Message prefixes; must equal the markers in fmus/common/auvmsfmi/slave.py. */
#define REFUSAL_MARKER "[auvms-refused] "
#define INTERRUPT_MARKER "[auvms-interrupted] "
#define MODE_MARKER "[auvms-mode] "
/* The backend's file name is the shim's with this instead of ".so". */
#define BACKEND_SUFFIX "_pythonfmu.so"
/* In the FMU's resources folder: the GUID of its build, and pythonfmu's module name file. */
#define GUID_FILE "guid.txt"
#define MODULE_FILE "slavemodule.txt"
#define TEXT_SIZE 4352

/* Every backend function the shim forwards to; all of them must exist. */
#define BACKEND_FUNCTIONS(X) \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) \
    X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) \
    X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2DoStep)

typedef struct {
#define DECLARE_POINTER(name) name##TYPE *name;
    BACKEND_FUNCTIONS(DECLARE_POINTER)
#undef DECLARE_POINTER
} Backend;

static Backend backend;
static int backend_loaded;
static pthread_mutex_t backend_lock = PTHREAD_MUTEX_INITIALIZER;

/* The FMI states (docs/fmi-behaviour.md), as bits so that a function's allowed states are a
 * mask. stepInProgress, stepFailed and stepCanceled are never reached (no asynchronous
 * steps; a step is carried out completely or not at all). */
typedef enum {
    INSTANTIATED = 1,
    INITIALIZATION_MODE = 2,
    STEP_COMPLETE = 4,
    TERMINATED = 8,
    ERROR_STATE = 16,
    FATAL_STATE = 32
} State;
#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR_STATE)
#define GETTER_STATES (INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR_STATE)
#define SETTER_STATES (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE)

static const struct {
    State state;
    const char *name;
} STATE_NAMES[] = {{INSTANTIATED, "instantiated"},
                   {INITIALIZATION_MODE, "initializationMode"},
                   {STEP_COMPLETE, "stepComplete"},
                   {TERMINATED, "terminated"},
                   {ERROR_STATE, "error"},
                   {FATAL_STATE, "fatal"}};

static const char *state_name(State state)
{
    for (size_t i = 0; i < sizeof STATE_NAMES / sizeof STATE_NAMES[0]; i++)
        if (STATE_NAMES[i].state == state)
            return STATE_NAMES[i].name;
    return "?";
}

/* The log categories the modelDescription declares (pythonfmu's Fmi2Slave.log_categories). */
static const char *const LOG_CATEGORIES[] = {"logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal", "logAll"};
#define N_LOG_CATEGORIES (sizeof LOG_CATEGORIES / sizeof LOG_CATEGORIES[0])

typedef struct {
    fmi2Component real;              /* the backend's instance */
    char *name;                      /* instanceName, for the shim's own messages */
    fmi2CallbackFunctions host;      /* the host's callbacks */
    fmi2CallbackFunctions to_backend; /* ours; the backend keeps a pointer to it */
    fmi2Boolean logging_on;          /* the host's debug-logging wish ... */
    size_t n_categories;             /* ... restricted to these categories (none: all) */
    char **categories;
    State state;
    fmi2Real time;                   /* of the last successful step (fmi2LastSuccessfulTime) */
    int refused;                     /* the current call logged a refusal */
    int interrupted;                 /* ... a KeyboardInterrupt */
    int restored;                    /* ... the state fmi2SetFMUstate returned to: */
    State restored_state;
    fmi2Real restored_time;
    int instantiating;               /* collect the backend's messages in `failure` */
    char failure[TEXT_SIZE];
} Instance;

/* ---- the live instances: a handle is used only if this library returned it ---------------- */
static Instance **live;
static size_t n_live, live_capacity;
static pthread_mutex_t live_lock = PTHREAD_MUTEX_INITIALIZER;

static int register_instance(Instance *inst)
{
    pthread_mutex_lock(&live_lock);
    int ok = 1;
    if (n_live == live_capacity) {
        size_t capacity = live_capacity ? 2 * live_capacity : 16;
        Instance **grown = realloc(live, capacity * sizeof *grown);
        if (grown == NULL)
            ok = 0;
        else
            live = grown, live_capacity = capacity;
    }
    if (ok)
        live[n_live++] = inst;
    pthread_mutex_unlock(&live_lock);
    return ok;
}

static Instance *registered(fmi2Component c)
{
    Instance *found = NULL;
    if (c == NULL)
        return NULL;
    pthread_mutex_lock(&live_lock);
    for (size_t i = n_live; i-- > 0;)
        if (live[i] == c) {
            found = c;
            break;
        }
    pthread_mutex_unlock(&live_lock);
    return found;
}

static void unregister_instance(Instance *inst)
{
    pthread_mutex_lock(&live_lock);
    for (size_t i = 0; i < n_live; i++)
        if (live[i] == inst) {
            live[i] = live[--n_live];
            break;
        }
    pthread_mutex_unlock(&live_lock);
}

/* ---- logging -------------------------------------------------------------------------------- */
static const char *status_category(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static int host_wants(const Instance *inst, fmi2Status status, fmi2String category)
{
    if (status == fmi2Error || status == fmi2Fatal)
        return 1;
    if (!inst->logging_on)
        return 0;
    if (inst->n_categories == 0)
        return 1;
    for (size_t i = 0; i < inst->n_categories; i++)
        if (category != NULL && (strcmp(inst->categories[i], category) == 0
                                 || strcmp(inst->categories[i], "logAll") == 0))
            return 1;
    return 0;
}

/* Messages go to the host as "%s" plus the text: pythonfmu passes its text as the format
 * string without arguments, so a '%' in a Python message must not be read as a directive. */
static void host_log(const Instance *inst, fmi2Status status, fmi2String category,
                     const char *text)
{
    if (inst->host.logger != NULL && host_wants(inst, status, category))
        inst->host.logger(inst->host.componentEnvironment, inst->name, status, category, "%s",
                          text);
}

static void shim_log(const Instance *inst, fmi2Status status, const char *format, ...)
{
    char text[TEXT_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    host_log(inst, status, status_category(status), text);
}

static State parse_state(const char *name)
{
    for (size_t i = 0; i < sizeof STATE_NAMES / sizeof STATE_NAMES[0]; i++) {
        size_t length = strlen(STATE_NAMES[i].name);
        if (strncmp(name, STATE_NAMES[i].name, length) == 0 && name[length] == ' ')
            return STATE_NAMES[i].state;
    }
    return 0;
}

/* The backend's logger callback (it never passes format arguments). */
static void backend_logger(fmi2ComponentEnvironment environment, fmi2String name,
                           fmi2Status status, fmi2String category, fmi2String message, ...)
{
    Instance *inst = environment;
    (void)name;
    if (message == NULL)
        return;
    if (inst->instantiating) { /* fmi2Instantiate reports them in one message */
        if (status >= fmi2Error)
            snprintf(inst->failure, sizeof inst->failure, "%s", message);
        return;
    }
    if (strncmp(message, REFUSAL_MARKER, strlen(REFUSAL_MARKER)) == 0) {
        inst->refused = 1;
        host_log(inst, fmi2Error, "logStatusError", message + strlen(REFUSAL_MARKER));
    } else if (strncmp(message, INTERRUPT_MARKER, strlen(INTERRUPT_MARKER)) == 0) {
        inst->refused = inst->interrupted = 1;
        host_log(inst, fmi2Error, "logStatusError", message + strlen(INTERRUPT_MARKER));
    } else if (strncmp(message, MODE_MARKER, strlen(MODE_MARKER)) == 0) {
        const char *text = message + strlen(MODE_MARKER);
        State state = parse_state(text);
        if (state != 0) {
            inst->restored = 1;
            inst->restored_state = state;
            inst->restored_time = strtod(strchr(text, ' ') + 1, NULL);
        }
    } else {
        host_log(inst, status, category, message);
    }
}

/* ---- the Python runtime -------------------------------------------------------------------- */
/* The few functions of Python's C API the shim calls, resolved in the process at run time:
 * the shim does not link libpython (a Python host must keep its own). */
#define PYTHON_FUNCTIONS(X)                                                                \
    X(int, Py_IsInitialized, (void))                                                       \
    X(const char *, Py_GetVersion, (void))                                                 \
    X(wchar_t *, Py_DecodeLocale, (const char *text, size_t *size))                        \
    X(void, Py_SetProgramName, (const wchar_t *name))                                      \
    X(void *, PyGILState_GetThisThreadState, (void))                                       \
    X(int, PyGILState_Ensure, (void))                                                      \
    X(void *, PyEval_SaveThread, (void))                                                   \
    X(void, PyErr_SetInterrupt, (void))

typedef struct {
#define DECLARE_PYTHON_POINTER(result, name, parameters) result(*name) parameters;
    PYTHON_FUNCTIONS(DECLARE_PYTHON_POINTER)
#undef DECLARE_PYTHON_POINTER
} Python;

static Python python;

/* Appends a formatted note to `notes` (what the runtime search tried). */
static void note(char *notes, size_t size, const char *format, ...)
{
    size_t used = strlen(notes);
    if (used + 1 >= size)
        return;
    va_list args;
    va_start(args, format);
    vsnprintf(notes + used, size - used, format, args);
    va_end(args);
}

/* The libpython of the build's version that belongs to the interpreter `program`: in its
 * prefix's lib/<multiarch>/, lib/ or lib64/ (prefix = the folder above the one holding the
 * resolved program). 0 and the path in `libpython` if there is one. */
static int libpython_of(const char *program, char *libpython, size_t size)
{
    const char *soname = strrchr(AUVMS_LIBPYTHON, '/');
    soname = soname ? soname + 1 : AUVMS_LIBPYTHON;
    char resolved[PATH_MAX];
    if (realpath(program, resolved) == NULL)
        return -1;
    for (int up = 0; up < 2; up++) {
        char *slash = strrchr(resolved, '/');
        if (slash == NULL)
            return -1;
        *slash = '\0';
    }
    const char *folders[] = {"lib/" AUVMS_MULTIARCH, "lib", "lib64"};
    for (size_t i = 0; i < sizeof folders / sizeof folders[0]; i++) {
        if ((size_t)snprintf(libpython, size, "%s/%s/%s", resolved, folders[i], soname) < size
            && access(libpython, R_OK) == 0)
            return 0;
    }
    return -1;
}

/* Whether `program` (a candidate interpreter) can be used: executable, with its libpython;
 * else a note why not. */
static int usable_python(const char *what, const char *program, char *libpython, size_t size,
                         char *notes, size_t notes_size)
{
    if (access(program, X_OK) != 0) {
        note(notes, notes_size, "%s%s (%s: not found)", notes[0] ? ", " : "", what, program);
        return 0;
    }
    if (libpython_of(program, libpython, size) != 0) {
        note(notes, notes_size, "%s%s (%s: no %s beside it)", notes[0] ? ", " : "", what,
             program, strrchr(AUVMS_LIBPYTHON, '/') ? strrchr(AUVMS_LIBPYTHON, '/') + 1
                                                    : AUVMS_LIBPYTHON);
        return 0;
    }
    return 1;
}

/* The Python for a host without one: the recorded interpreter and libpython, else
 * $AUVMS_FMU_PYTHON, else python3.X on PATH (the build's X). 0 on success. */
static int find_python(char *program, char *libpython, size_t size, char *error,
                       size_t error_size)
{
    char notes[2048] = "";
    if (access(AUVMS_PYTHON_PROGRAM, X_OK) == 0 && access(AUVMS_LIBPYTHON, R_OK) == 0) {
        snprintf(program, size, "%s", AUVMS_PYTHON_PROGRAM);
        snprintf(libpython, size, "%s", AUVMS_LIBPYTHON);
        return 0;
    }
    note(notes, sizeof notes, "the Python that built it (%s%s)", AUVMS_PYTHON_PROGRAM,
         access(AUVMS_PYTHON_PROGRAM, X_OK) == 0 ? ", but not its libpython " AUVMS_LIBPYTHON
                                                 : ": not found");
    const char *chosen = getenv(PYTHON_VARIABLE);
    if (chosen != NULL && chosen[0] != '\0') {
        snprintf(program, size, "%s", chosen);
        if (usable_python(PYTHON_VARIABLE, program, libpython, size, notes, sizeof notes))
            return 0;
    } else {
        note(notes, sizeof notes, ", " PYTHON_VARIABLE " (not set)");
    }
    const char *path = getenv("PATH");
    int found_on_path = 0;
    if (path != NULL) {
        char folders[4096];
        snprintf(folders, sizeof folders, "%s", path);
        for (char *save, *folder = strtok_r(folders, ":", &save); folder != NULL;
             folder = strtok_r(NULL, ":", &save)) {
            if ((size_t)snprintf(program, size, "%s/python" AUVMS_PYTHON_VERSION, folder)
                >= size || access(program, X_OK) != 0)
                continue;
            found_on_path = 1;
            if (usable_python("python" AUVMS_PYTHON_VERSION " on PATH", program, libpython,
                              size, notes, sizeof notes))
                return 0;
        }
    }
    if (!found_on_path)
        note(notes, sizeof notes, ", python" AUVMS_PYTHON_VERSION " on PATH (%s: none)",
             path != NULL ? path : "PATH not set");
    snprintf(error, error_size, "the FMU needs Python " AUVMS_PYTHON_VERSION " with its shared "
             "library and found none; tried %s. Set " PYTHON_VARIABLE " to a Python "
             AUVMS_PYTHON_VERSION " interpreter (documentation/python-runtime.txt in the FMU) "
             "or rebuild the FMUs on this machine", notes);
    return -1;
}

/* Resolves `python` in the process (libpython is global by now); 0 on success. */
static int resolve_python(char *error, size_t error_size)
{
#define RESOLVE_PYTHON(result, name, parameters)                                           \
    *(void **)&python.name = dlsym(RTLD_DEFAULT, #name);                                   \
    if (python.name == NULL) {                                                             \
        snprintf(error, error_size, "the Python runtime in this process lacks %s", #name); \
        return -1;                                                                         \
    }
    PYTHON_FUNCTIONS(RESOLVE_PYTHON)
#undef RESOLVE_PYTHON
    return 0;
}

/* Makes a Python of the build's version available: a Python host's own (its version
 * checked), else the one find_python chooses, loaded with global symbols (the backend and
 * Python's extension modules resolve against it) and named as the program before the
 * interpreter starts, so that its prefix (standard library, site-packages) does not depend on
 * the host's PATH. */
static int provide_python(char *error, size_t error_size)
{
    static char program[PATH_MAX], libpython[PATH_MAX];
    int found = 0;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) { /* no Python in the process yet */
        if (find_python(program, libpython, sizeof program, error, error_size) != 0)
            return -1;
        found = 1;
        if (dlopen(libpython, RTLD_NOW | RTLD_GLOBAL) == NULL) {
            snprintf(error, error_size, "cannot load %s for the FMU's Python: %s", libpython,
                     dlerror());
            return -1;
        }
    }
    if (resolve_python(error, error_size) != 0)
        return -1;
    const char *version = python.Py_GetVersion();
    size_t length = strlen(AUVMS_PYTHON_VERSION);
    if (strncmp(version, AUVMS_PYTHON_VERSION, length) != 0 || version[length] != '.') {
        snprintf(error, error_size, "the FMU's pythonfmu binary needs Python "
                 AUVMS_PYTHON_VERSION " and this process runs Python %.16s: load it in a "
                 "Python " AUVMS_PYTHON_VERSION " process or in a host without Python", version);
        return -1;
    }
    if (!python.Py_IsInitialized()) {
        if (!found && find_python(program, libpython, sizeof program, error, error_size) != 0)
            return -1;
        /* Python keeps the pointer until it is initialized: the decoded name is never
         * freed. */
        wchar_t *name = python.Py_DecodeLocale(program, NULL);
        if (name == NULL) {
            snprintf(error, error_size, "cannot decode the Python program name %s", program);
            return -1;
        }
        python.Py_SetProgramName(name);
    }
    return 0;
}

/* pythonfmu wraps every call in PyGILState_Ensure / PyGILState_Release. On a thread that has
 * no Python thread state (every thread of a C host, libcosim's workers) that pair creates and
 * destroys one per call, which costs more than many of the calls themselves. Once per thread,
 * after the interpreter runs, the shim gives the thread a state that outlives the calls: it
 * takes one with PyGILState_Ensure and releases the GIL without releasing the state. */
static void keep_python_thread_state(void)
{
    static __thread int kept;
    if (kept || !python.Py_IsInitialized())
        return;
    kept = 1;
    if (python.PyGILState_GetThisThreadState() == NULL) {
        python.PyGILState_Ensure();
        python.PyEval_SaveThread();
    }
}

typedef void FinalizeFunction(void);
static FinalizeFunction *backend_finalize;

static void finalize_backend_at_exit(void) { backend_finalize(); }

/* pythonfmu's binary releases its interpreter keeper (a static shared_ptr) twice at process
 * exit: its static destructor runs first, then its ELF destructor finalizePythonInterpreter
 * assigns to the destroyed pointer and frees the keeper again, which corrupts the heap and
 * aborts a C host at exit. Calling finalizePythonInterpreter from an atexit handler
 * registered after the backend was opened (so it runs before the backend's static
 * destructor) releases the keeper once, while it is alive; the two later calls find it
 * empty. The handler runs at process exit only because this library is pinned
 * (pin_this_library): an atexit handler of a library runs when it is unloaded. */
static void release_python_at_exit(void *handle)
{
    backend_finalize = (FinalizeFunction *)dlsym(handle, "finalizePythonInterpreter");
    if (backend_finalize != NULL)
        atexit(finalize_backend_at_exit);
}

/* The file of this library; 0 on success. */
static int this_library(Dl_info *self, char *error, size_t error_size)
{
    if (dladdr((void *)&fmi2Instantiate, self) == 0 || self->dli_fname == NULL) {
        snprintf(error, error_size, "cannot find the file of the FMU's binary (dladdr failed)");
        return -1;
    }
    return 0;
}

/* Keeps this library (and so the backend it opened) loaded until the process exits, whatever
 * the host unloads: the first of the project's FMUs to load pythonfmu's binary owns the
 * interpreter, which its unloading would finalize under the other FMUs of the process. */
static int pin_this_library(const char *path, char *error, size_t error_size)
{
    if (dlopen(path, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) == NULL) {
        snprintf(error, error_size, "cannot keep the FMU's binary %s loaded: %s", path,
                 dlerror());
        return -1;
    }
    return 0;
}

/* Opens the backend beside this library and resolves its functions; 0 on success. */
static int open_backend(char *error, size_t error_size)
{
    Dl_info self;
    char path[PATH_MAX];
    if (this_library(&self, error, error_size) != 0)
        return -1;
    size_t stem = strlen(self.dli_fname);
    if (stem >= 3 && strcmp(self.dli_fname + stem - 3, ".so") == 0)
        stem -= 3;
    if ((size_t)snprintf(path, sizeof path, "%.*s%s", (int)stem, self.dli_fname,
                         BACKEND_SUFFIX) >= sizeof path) {
        snprintf(error, error_size, "the path of the FMU's binary is too long: %s",
                 self.dli_fname);
        return -1;
    }
    if (provide_python(error, error_size) != 0
        || pin_this_library(self.dli_fname, error, error_size) != 0)
        return -1;
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(error, error_size, "cannot load the FMU's pythonfmu binary %s: %s", path,
                 dlerror());
        return -1;
    }
#define RESOLVE(name)                                                                      \
    backend.name = (name##TYPE *)dlsym(handle, #name);                                     \
    if (backend.name == NULL) {                                                            \
        snprintf(error, error_size, "the FMU's pythonfmu binary %s lacks the function %s", \
                 path, #name);                                                             \
        return -1;                                                                         \
    }
    BACKEND_FUNCTIONS(RESOLVE)
#undef RESOLVE
    release_python_at_exit(handle);
    return 0;
}

/* Opens the backend once per loaded shim (each FMU has its own); 0 on success. */
static int load_backend(char *error, size_t error_size)
{
    pthread_mutex_lock(&backend_lock);
    int result = 0;
    if (!backend_loaded) {
        result = open_backend(error, error_size);
        backend_loaded = result == 0;
    }
    pthread_mutex_unlock(&backend_lock);
    return result;
}

/* ---- entering and leaving a call ------------------------------------------------------------ */
/* The instance behind `c` if `function` may run on it now (its state is one of `allowed`),
 * else NULL with *status the call's result: fmi2Error for a handle this library does not know
 * and for a call not allowed in the state (which moves the instance to error; `why` explains
 * the rule where it helps), fmi2Fatal after fmi2Fatal. */
static Instance *begin_explained(fmi2Component c, const char *function, unsigned allowed,
                                 const char *why, fmi2Status *status)
{
    Instance *inst = registered(c);
    if (inst == NULL) {
        *status = fmi2Error;
        return NULL;
    }
    if (inst->state == FATAL_STATE) {
        shim_log(inst, fmi2Fatal, "%s not carried out: the instance returned fmi2Fatal "
                 "before; free it and instantiate a new one", function);
        *status = fmi2Fatal;
        return NULL;
    }
    if (!(inst->state & allowed)) {
        shim_log(inst, fmi2Error, "%s not allowed in state %s%s", function,
                 state_name(inst->state),
                 inst->state == ERROR_STATE ? " (an earlier call returned fmi2Error: call "
                                              "fmi2Reset or fmi2SetFMUstate first)" : why);
        inst->state = ERROR_STATE;
        *status = fmi2Error;
        return NULL;
    }
    inst->refused = inst->interrupted = inst->restored = 0;
    keep_python_thread_state();
    return inst;
}

static Instance *begin(fmi2Component c, const char *function, unsigned allowed,
                       fmi2Status *status)
{
    return begin_explained(c, function, allowed, "", status);
}

/* The host's view of the backend's `status`: a logged refusal is fmi2Error; fmi2Error moves
 * the instance to error, fmi2Fatal to fatal. A KeyboardInterrupt the call caught is raised
 * again for the host's own code (the GIL is not needed for it). */
static fmi2Status end(Instance *inst, fmi2Status status)
{
    if (inst->refused && status < fmi2Error)
        status = fmi2Error;
    if (status == fmi2Fatal)
        inst->state = FATAL_STATE;
    else if (status == fmi2Error)
        inst->state = ERROR_STATE;
    if (inst->interrupted)
        python.PyErr_SetInterrupt();
    inst->refused = inst->interrupted = 0;
    return status;
}

/* Refuses the current call with a message: fmi2Error, the instance in error. */
static fmi2Status refuse(Instance *inst, const char *format, ...)
{
    char text[TEXT_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    host_log(inst, fmi2Error, "logStatusError", text);
    inst->state = ERROR_STATE;
    return fmi2Error;
}

/* ---- FMI 2.0 common functions -------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    /* Not forwarded: the backend keeps logging everything so that refusals are seen. */
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SetDebugLogging", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (nCategories > 0 && categories == NULL)
        return refuse(inst, "fmi2SetDebugLogging: categories is NULL (nCategories = %zu)",
                      nCategories);
    for (size_t i = 0; i < nCategories; i++) {
        int known = 0;
        for (size_t k = 0; categories[i] != NULL && k < N_LOG_CATEGORIES; k++)
            known |= strcmp(categories[i], LOG_CATEGORIES[k]) == 0;
        if (!known)
            return refuse(inst, "fmi2SetDebugLogging: unknown log category '%s' (categories: "
                          "logStatusWarning, logStatusDiscard, logStatusError, "
                          "logStatusFatal, logAll)", categories[i] ? categories[i] : "NULL");
    }
    char **copies = nCategories > 0 ? calloc(nCategories, sizeof *copies) : NULL;
    if (nCategories > 0 && copies == NULL)
        return refuse(inst, "fmi2SetDebugLogging: out of memory");
    for (size_t i = 0; i < nCategories; i++) {
        copies[i] = strdup(categories[i]);
        if (copies[i] == NULL) {
            while (i > 0)
                free(copies[--i]);
            free(copies);
            return refuse(inst, "fmi2SetDebugLogging: out of memory");
        }
    }
    for (size_t i = 0; i < inst->n_categories; i++)
        free(inst->categories[i]);
    free(inst->categories);
    inst->logging_on = loggingOn;
    inst->n_categories = nCategories;
    inst->categories = copies;
    return fmi2OK;
}

static void free_instance(Instance *inst)
{
    free(inst->name);
    for (size_t i = 0; i < inst->n_categories; i++)
        free(inst->categories[i]);
    free(inst->categories);
    free(inst);
}

static int hex_digit(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
         : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

static int valid_utf8(const unsigned char *s)
{
    while (*s) {
        int extra = *s < 0x80 ? 0 : (*s & 0xE0) == 0xC0 ? 1 : (*s & 0xF0) == 0xE0 ? 2
                  : (*s & 0xF8) == 0xF0 ? 3 : -1;
        if (extra < 0)
            return 0;
        s++;
        for (int i = 0; i < extra; i++, s++)
            if ((*s & 0xC0) != 0x80)
                return 0;
    }
    return 1;
}

/* The local folder of a file: URI (file:///p, file:/p, file://localhost/p), percent-decoded,
 * into `path`; "" on success, else why not. */
static const char *decode_file_uri(const char *uri, char *path, size_t size)
{
    if (strncasecmp(uri, "file:", 5) != 0)
        return "is not a file: URI";
    const char *p = uri + 5;
    if (strncmp(p, "//", 2) == 0) {
        p += 2;
        if (strncasecmp(p, "localhost/", 10) == 0)
            p += 9;
        else if (*p != '/')
            return "names another host (only local file: URIs are possible)";
    }
    if (*p != '/')
        return "is not an absolute file: URI";
    size_t n = 0;
    for (; *p != '\0'; p++) {
        char c = *p;
        if (c == '%') {
            int high = hex_digit(p[1]), low = high < 0 ? -1 : hex_digit(p[2]);
            if (low < 0)
                return "has an invalid percent escape";
            c = (char)(16 * high + low);
            if (c == '\0')
                return "encodes a NUL character";
            p += 2;
        }
        if (n + 1 >= size)
            return "is too long";
        path[n++] = c;
    }
    while (n > 1 && path[n - 1] == '/')
        n--;
    path[n] = '\0';
    if (!valid_utf8((const unsigned char *)path))
        return "is not UTF-8 once decoded";
    return "";
}

/* The first line of `folder`/`file` into `line`; 0 on success. */
static int read_line(const char *folder, const char *file, char *line, size_t size)
{
    char path[PATH_MAX];
    if ((size_t)snprintf(path, sizeof path, "%s/%s", folder, file) >= sizeof path)
        return -1;
    FILE *stream = fopen(path, "r");
    if (stream == NULL)
        return -1;
    int ok = fgets(line, (int)size, stream) != NULL;
    fclose(stream);
    if (!ok)
        return -1;
    line[strcspn(line, "\r\n")] = '\0';
    return 0;
}

/* Checks the fmi2Instantiate arguments of `inst` (its name and callbacks are set) and writes
 * the resources folder; 0 if they are acceptable, else logged. */
static int check_instantiation(Instance *inst, fmi2Type fmuType, fmi2String fmuGUID,
                               fmi2String location, char *resources, size_t size)
{
    char line[512];
    struct stat info;
    if (inst->name[0] == '\0') {
        shim_log(inst, fmi2Error, "fmi2Instantiate: instanceName is missing (NULL or empty)");
        return -1;
    }
    if (fmuType != fmi2CoSimulation) {
        shim_log(inst, fmi2Error, "fmi2Instantiate: only Co-Simulation is implemented "
                 "(fmuType = %d)", (int)fmuType);
        return -1;
    }
    if (fmuGUID == NULL) {
        shim_log(inst, fmi2Error, "fmi2Instantiate: fmuGUID is NULL");
        return -1;
    }
    if (location == NULL) {
        shim_log(inst, fmi2Error, "fmi2Instantiate: the resource location is NULL");
        return -1;
    }
    const char *problem = decode_file_uri(location, resources, size);
    if (problem[0] == '\0' && (stat(resources, &info) != 0 || !S_ISDIR(info.st_mode)))
        problem = "is not a folder";
    if (problem[0] == '\0' && (strstr(resources, "%20") != NULL
                               || strstr(resources, "file://") != NULL))
        problem = "leads to a folder whose path holds '%20' or 'file://', which pythonfmu "
                  "0.7.0 reads wrongly: move the FMU to another folder";
    if (problem[0] == '\0' && read_line(resources, MODULE_FILE, line, sizeof line) != 0)
        problem = "is not the resources folder of a pythonfmu FMU (it has no " MODULE_FILE ")";
    char module[PATH_MAX];
    /* pythonfmu would call a NULL class (a crash) if the module's file were missing. */
    if (problem[0] == '\0' && ((size_t)snprintf(module, sizeof module, "%s/%s.py", resources,
                                                 line) >= sizeof module
                                || access(module, R_OK) != 0))
        problem = "is an incomplete resources folder (the adapter module that " MODULE_FILE
                  " names is missing)";
    if (problem[0] != '\0') {
        shim_log(inst, fmi2Error, "fmi2Instantiate: the resource location '%s' %s", location,
                 problem);
        return -1;
    }
    if (read_line(resources, GUID_FILE, line, sizeof line) != 0) {
        shim_log(inst, fmi2Error, "fmi2Instantiate: %s/" GUID_FILE " is missing: the FMU is "
                 "incomplete or was built by an older orchestration/build.py; rebuild it",
                 resources);
        return -1;
    }
    if (strcmp(line, fmuGUID) != 0) {
        shim_log(inst, fmi2Error, "fmi2Instantiate: GUID %s is not this FMU's (%s): the "
                 "modelDescription.xml and the resources are of different builds", fmuGUID,
                 line);
        return -1;
    }
    return 0;
}

/* What Python's start changes in a host that had no Python: its SIGINT handler would keep
 * Ctrl-C from ending the host, and it ignores SIGPIPE and SIGXFSZ. */
static const int HOST_SIGNALS[] = {SIGINT, SIGPIPE, SIGXFSZ};
#define N_HOST_SIGNALS (sizeof HOST_SIGNALS / sizeof HOST_SIGNALS[0])

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    if (functions == NULL || functions->logger == NULL)
        return NULL; /* FMI 2.0: the logger is required; nothing could say why */
    Instance *inst = calloc(1, sizeof *inst);
    if (inst == NULL)
        return NULL;
    inst->name = strdup(instanceName != NULL ? instanceName : "");
    if (inst->name == NULL) {
        free(inst);
        return NULL;
    }
    inst->host = *functions;
    inst->logging_on = loggingOn;
    inst->to_backend = inst->host;
    inst->to_backend.logger = backend_logger;
    inst->to_backend.componentEnvironment = inst;
    inst->to_backend.stepFinished = NULL; /* no asynchronous steps (canRunAsynchronuously) */

    char error[TEXT_SIZE], resources[PATH_MAX];
    if (check_instantiation(inst, fmuType, fmuGUID, fmuResourceLocation, resources,
                            sizeof resources) != 0) {
        free_instance(inst);
        return NULL;
    }
    if (load_backend(error, sizeof error) != 0) {
        shim_log(inst, fmi2Error, "fmi2Instantiate: %s", error);
        free_instance(inst);
        return NULL;
    }
    struct sigaction host_actions[N_HOST_SIGNALS];
    int starts_python = !python.Py_IsInitialized();
    for (size_t i = 0; starts_python && i < N_HOST_SIGNALS; i++)
        sigaction(HOST_SIGNALS[i], NULL, &host_actions[i]);
    inst->instantiating = 1;
    /* The decoded folder: pythonfmu only strips file:// and decodes %20. */
    inst->real = backend.fmi2Instantiate(inst->name, fmuType, fmuGUID, resources,
                                         &inst->to_backend, visible, fmi2True);
    inst->instantiating = 0;
    if (starts_python && python.Py_IsInitialized())
        for (size_t i = 0; i < N_HOST_SIGNALS; i++)
            sigaction(HOST_SIGNALS[i], &host_actions[i], NULL);
    if (inst->real == NULL) {
        /* pythonfmu's message: "Fatal py exception encountered: [ctor] findClass\n<error>" */
        char *reason = strrchr(inst->failure, '\n');
        shim_log(inst, fmi2Error, "fmi2Instantiate: the FMU's Python code failed to load: %s",
                 reason ? reason + 1 : inst->failure[0] ? inst->failure
                                                         : "(pythonfmu gave no reason)");
        free_instance(inst);
        return NULL;
    }
    inst->state = INSTANTIATED;
    if (!register_instance(inst)) {
        backend.fmi2FreeInstance(inst->real);
        free_instance(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = registered(c);
    if (inst == NULL)
        return;
    unregister_instance(inst);
    /* After a fatal error pythonfmu has already released the Python slave; freeing the
     * backend instance would release it a second time. Leaking it is the safe choice. */
    if (inst->state != FATAL_STATE) {
        keep_python_thread_state();
        backend.fmi2FreeInstance(inst->real);
    }
    free_instance(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SetupExperiment", INSTANTIATED, &status);
    if (inst == NULL)
        return status;
    status = end(inst, backend.fmi2SetupExperiment(inst->real, toleranceDefined, tolerance,
                                                   startTime, stopTimeDefined, stopTime));
    if (status <= fmi2Warning)
        inst->time = startTime;
    return status;
}

/* The backend call `function` allowed in `from`, which on success moves to state `to`. */
#define TRANSITION(function, from, to, c)                                                  \
    do {                                                                                   \
        fmi2Status status_;                                                                \
        Instance *inst_ = begin(c, #function, from, &status_);                             \
        if (inst_ == NULL)                                                                 \
            return status_;                                                                \
        status_ = end(inst_, backend.function(inst_->real));                               \
        if (status_ <= fmi2Warning)                                                        \
            inst_->state = to;                                                             \
        return status_;                                                                    \
    } while (0)

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    TRANSITION(fmi2EnterInitializationMode, INSTANTIATED, INITIALIZATION_MODE, c);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    TRANSITION(fmi2ExitInitializationMode, INITIALIZATION_MODE, STEP_COMPLETE, c);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    TRANSITION(fmi2Terminate, STEP_COMPLETE, TERMINATED, c);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    TRANSITION(fmi2Reset, ANY_STATE, INSTANTIATED, c);
}

/* The checks of every get and set: NULL arrays with a count > 0. */
#define CHECK_ARRAYS(inst, function, vr, nvr, value)                                       \
    do {                                                                                   \
        if ((nvr) > 0 && (vr) == NULL)                                                     \
            return refuse(inst, "%s: vr is NULL (nvr = %zu)", function, (size_t)(nvr));   \
        if ((nvr) > 0 && (value) == NULL)                                                  \
            return refuse(inst, "%s: value is NULL (nvr = %zu)", function, (size_t)(nvr)); \
        if ((nvr) == 0)                                                                    \
            return fmi2OK;                                                                 \
    } while (0)

/* A get or set: state, arrays, then the backend. */
#define EXCHANGE(function, allowed, c, vr, nvr, value)                                     \
    do {                                                                                   \
        fmi2Status status_;                                                                \
        Instance *inst_ = begin(c, #function, allowed, &status_);                          \
        if (inst_ == NULL)                                                                 \
            return status_;                                                                \
        CHECK_ARRAYS(inst_, #function, vr, nvr, value);                                    \
        return end(inst_, backend.function(inst_->real, vr, nvr, value));                  \
    } while (0)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    EXCHANGE(fmi2GetReal, GETTER_STATES, c, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    EXCHANGE(fmi2GetInteger, GETTER_STATES, c, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    EXCHANGE(fmi2GetBoolean, GETTER_STATES, c, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    EXCHANGE(fmi2GetString, GETTER_STATES, c, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    EXCHANGE(fmi2SetReal, SETTER_STATES, c, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    EXCHANGE(fmi2SetInteger, SETTER_STATES, c, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SetBoolean", SETTER_STATES, &status);
    if (inst == NULL)
        return status;
    CHECK_ARRAYS(inst, "fmi2SetBoolean", vr, nvr, value);
    /* pythonfmu would read any non-zero value as true. */
    for (size_t i = 0; i < nvr; i++)
        if (value[i] != fmi2False && value[i] != fmi2True)
            return refuse(inst, "fmi2SetBoolean: value reference %u = %d refused: an "
                          "fmi2Boolean is 0 or 1 (fmi2False or fmi2True)", vr[i],
                          (int)value[i]);
    return end(inst, backend.fmi2SetBoolean(inst->real, vr, nvr, value));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SetString", SETTER_STATES, &status);
    if (inst == NULL)
        return status;
    CHECK_ARRAYS(inst, "fmi2SetString", vr, nvr, value);
    for (size_t i = 0; i < nvr; i++)
        if (value[i] == NULL)
            return refuse(inst, "fmi2SetString: value[%zu] is NULL", i);
    return end(inst, backend.fmi2SetString(inst->real, vr, nvr, value));
}

/* After the backend made `fresh` (with `status`): stores it in *FMUstate and frees the state
 * the host passed in there, if any. FMI 2.0 lets a host pass a previous state for re-use;
 * the backend would overwrite the pointer and leak that state. */
static fmi2Status replace_state(Instance *inst, fmi2Status status, fmi2FMUstate *FMUstate,
                                fmi2FMUstate fresh)
{
    if (status > fmi2Warning)
        return status;
    fmi2FMUstate previous = *FMUstate;
    *FMUstate = fresh;
    if (previous != NULL)
        status = end(inst, backend.fmi2FreeFMUstate(inst->real, &previous));
    return status;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2GetFMUstate", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (FMUstate == NULL)
        return refuse(inst, "fmi2GetFMUstate: FMUstate is NULL");
    fmi2FMUstate fresh = NULL;
    status = end(inst, backend.fmi2GetFMUstate(inst->real, &fresh));
    return replace_state(inst, status, FMUstate, fresh);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SetFMUstate", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (FMUstate == NULL)
        return refuse(inst, "fmi2SetFMUstate: FMUstate is NULL");
    status = end(inst, backend.fmi2SetFMUstate(inst->real, FMUstate));
    if (status <= fmi2Warning && inst->restored) { /* the state it was saved in */
        inst->state = inst->restored_state;
        inst->time = inst->restored_time;
    }
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2FreeFMUstate", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (FMUstate == NULL)
        return refuse(inst, "fmi2FreeFMUstate: FMUstate is NULL");
    if (*FMUstate == NULL)
        return fmi2OK; /* FMI 2.0: freeing a NULL state is ignored */
    status = end(inst, backend.fmi2FreeFMUstate(inst->real, FMUstate));
    *FMUstate = NULL; /* FMI 2.0: the function returns a null pointer in FMUstate */
    return status;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SerializedFMUstateSize", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (FMUstate == NULL || size == NULL)
        return refuse(inst, "fmi2SerializedFMUstateSize: FMUstate or size is NULL");
    return end(inst, backend.fmi2SerializedFMUstateSize(inst->real, FMUstate, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2SerializeFMUstate", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (FMUstate == NULL || serializedState == NULL)
        return refuse(inst, "fmi2SerializeFMUstate: FMUstate or serializedState is NULL");
    /* The backend copies `size` bytes whatever the state's length: it would read past the
     * state for a larger size and silently truncate it for a smaller one. */
    size_t needed = 0;
    status = end(inst, backend.fmi2SerializedFMUstateSize(inst->real, FMUstate, &needed));
    if (status > fmi2Warning)
        return status;
    if (size < needed)
        return refuse(inst, "fmi2SerializeFMUstate: the buffer is smaller (%zu bytes) than "
                      "fmi2SerializedFMUstateSize says the state needs (%zu)", size, needed);
    return end(inst, backend.fmi2SerializeFMUstate(inst->real, FMUstate, serializedState,
                                                   needed));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2DeSerializeFMUstate", ANY_STATE, &status);
    if (inst == NULL)
        return status;
    if (FMUstate == NULL || (serializedState == NULL && size > 0))
        return refuse(inst, "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL");
    fmi2FMUstate fresh = NULL;
    status = end(inst, backend.fmi2DeSerializeFMUstate(inst->real, serializedState, size,
                                                       &fresh));
    return replace_state(inst, status, FMUstate, fresh);
}

/* A function the FMUs do not provide, where FMI allows it: fmi2Error saying why. */
#define NOT_PROVIDED(function, allowed, c, why)                                            \
    do {                                                                                   \
        fmi2Status status_;                                                                \
        Instance *inst_ = begin(c, #function, allowed, &status_);                          \
        if (inst_ == NULL)                                                                 \
            return status_;                                                                \
        return refuse(inst_, "%s is not provided (%s)", #function, why);                   \
    } while (0)

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown;
    (void)dvUnknown;
    NOT_PROVIDED(fmi2GetDirectionalDerivative, GETTER_STATES, c,
                 "providesDirectionalDerivative = false");
}

/* ---- FMI 2.0 Co-Simulation functions ------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    NOT_PROVIDED(fmi2SetRealInputDerivatives, SETTER_STATES, c, "canInterpolateInputs = false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    NOT_PROVIDED(fmi2GetRealOutputDerivatives, STEP_COMPLETE | TERMINATED | ERROR_STATE, c,
                 "MaxOutputDerivativeOrder = 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    fmi2Status status;
    Instance *inst = begin(c, "fmi2DoStep", STEP_COMPLETE, &status);
    if (inst == NULL)
        return status;
    status = end(inst, backend.fmi2DoStep(inst->real, currentCommunicationPoint,
                                          communicationStepSize,
                                          noSetFMUStatePriorToCurrentCommunicationPoint));
    if (status <= fmi2Warning)
        inst->time = currentCommunicationPoint + communicationStepSize;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    fmi2Status status;
    begin_explained(c, "fmi2CancelStep", 0, ": no asynchronous step in progress (the FMUs "
                    "step synchronously)", &status);
    return status;
}

static const char *const STATUS_KINDS[] = {"fmi2DoStepStatus", "fmi2PendingStatus",
                                           "fmi2LastSuccessfulTime", "fmi2Terminated"};

/* The start of every status query, allowed in stepComplete and terminated: NULL if the call
 * ends here (*status set), else the instance. */
static Instance *begin_status(fmi2Component c, const char *function, fmi2StatusKind s,
                              const void *value, fmi2Status *status)
{
    Instance *inst = begin(c, function, STEP_COMPLETE | TERMINATED, status);
    if (inst == NULL)
        return NULL;
    if (value == NULL) {
        *status = refuse(inst, "%s: value is NULL", function);
        return NULL;
    }
    if ((int)s < 0 || (int)s > fmi2Terminated) {
        *status = refuse(inst, "%s: unknown status kind %d", function, (int)s);
        return NULL;
    }
    return inst;
}

/* Discard: the status cannot be given (FMI 2.0). */
static fmi2Status no_status(Instance *inst, const char *function, fmi2StatusKind s)
{
    if (s == fmi2DoStepStatus || s == fmi2PendingStatus)
        shim_log(inst, fmi2Discard, "%s(%s): no asynchronous step (the FMUs step "
                 "synchronously)", function, STATUS_KINDS[s]);
    else
        shim_log(inst, fmi2Discard, "%s gives no status of kind %s", function,
                 STATUS_KINDS[s]);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    fmi2Status status;
    Instance *inst = begin_status(c, "fmi2GetStatus", s, value, &status);
    return inst == NULL ? status : no_status(inst, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    fmi2Status status;
    Instance *inst = begin_status(c, "fmi2GetRealStatus", s, value, &status);
    if (inst == NULL)
        return status;
    if (s != fmi2LastSuccessfulTime)
        return no_status(inst, "fmi2GetRealStatus", s);
    *value = inst->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    fmi2Status status;
    Instance *inst = begin_status(c, "fmi2GetIntegerStatus", s, value, &status);
    return inst == NULL ? status : no_status(inst, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    fmi2Status status;
    Instance *inst = begin_status(c, "fmi2GetBooleanStatus", s, value, &status);
    if (inst == NULL)
        return status;
    if (s != fmi2Terminated)
        return no_status(inst, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the FMUs never ask to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    fmi2Status status;
    Instance *inst = begin_status(c, "fmi2GetStringStatus", s, value, &status);
    return inst == NULL ? status : no_status(inst, "fmi2GetStringStatus", s);
}
