/*
 * FMI 2.0 Co-Simulation front binary of the project's FMUs.
 *
 * orchestration/build.py ships this library as binaries/linux64/<modelIdentifier>.so and
 * pythonfmu's own binary beside it as <modelIdentifier>_pythonfmu.so (the "backend"). Every
 * fmi2* call is forwarded to the backend; the shim exists for two reasons:
 *
 * 1. Refusals become fmi2Error. pythonfmu turns every Python exception into fmi2Fatal and, in
 *    doing so, releases the Python slave object, so the instance cannot be used again. Our
 *    base class (auvmsfmi/slave.py) therefore never lets a refusal escape as an exception: it
 *    logs the message with status fmi2Error behind REFUSAL_MARKER and returns normally. The
 *    shim's logger recognises the marker, forwards the message without it, and the call
 *    returns fmi2Error instead of the backend's fmi2OK. Nothing else is changed: every other
 *    message passes through with its status and category, and a real fmi2Fatal stays fatal.
 *
 * 2. Messages are never lost. pythonfmu drops every message while logging is off, so the shim
 *    keeps the backend's logging on and applies the host's loggingOn / categories itself.
 *    Messages with status fmi2Error or fmi2Fatal always reach the host: they explain a failed
 *    call (as the FMI Reference FMUs do).
 *
 * 3. The FMU loads in any host, not only in a Python process. pythonfmu's binary leaves
 *    Python's C symbols unresolved (PythonFMU #202) and lets the embedded interpreter find its
 *    prefix through the host's PATH. Before opening the backend, a host without Python gets
 *    the libpython of the build loaded with RTLD_GLOBAL (the backend and Python's extension
 *    modules such as numpy's resolve against it), and an interpreter not yet initialized gets
 *    the build's Python as program name, so that it finds that Python's standard library and
 *    site-packages. In a Python host the interpreter is already running: nothing changes.
 *
 *    Two more defects of pythonfmu's binary matter to such hosts and are mended here: it
 *    creates and destroys a Python thread state per call from a thread Python does not know
 *    (keep_python_thread_state), and it releases its interpreter twice at process exit
 *    (release_python_at_exit).
 *
 * 4. Bad FMU-state arguments (NULL pointers, a buffer too small) get fmi2Error, not a crash
 *    or a truncated state in the backend, and a previous state passed to fmi2GetFMUstate or
 *    fmi2DeSerializeFMUstate for re-use is freed (the backend would leak it).
 *
 * Only the Co-Simulation and common functions exist: the FMUs declare no Model Exchange.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#include "fmi2Functions.h"

/* The Python runtime of the build (orchestration/build.py defines both): the libpython file
 * and the interpreter whose site-packages hold the FMUs' dependencies (numpy, ...). */
#if !defined(AUVMS_LIBPYTHON) || !defined(AUVMS_PYTHON_PROGRAM)
#error "compile with -DAUVMS_LIBPYTHON=\"<path of libpython3.x.so>\" -DAUVMS_PYTHON_PROGRAM=\"<python>\""
#endif

/* Prefix of a refusal message; must equal REFUSAL_MARKER in fmus/common/auvmsfmi/slave.py. */
#define REFUSAL_MARKER "[auvms-refused] "
/* The backend's file name is the shim's with this instead of ".so". */
#define BACKEND_SUFFIX "_pythonfmu.so"

/* Every backend function the shim forwards to; all of them must exist. */
#define BACKEND_FUNCTIONS(X) \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) \
    X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) \
    X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) \
    X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)

typedef struct {
#define DECLARE_POINTER(name) name##TYPE *name;
    BACKEND_FUNCTIONS(DECLARE_POINTER)
#undef DECLARE_POINTER
} Backend;

static Backend backend;
static int backend_loaded;
static pthread_mutex_t backend_lock = PTHREAD_MUTEX_INITIALIZER;

typedef struct {
    fmi2Component real;              /* the backend's instance */
    char *name;                      /* instanceName, for the shim's own messages */
    fmi2CallbackFunctions host;      /* the host's callbacks */
    fmi2CallbackFunctions to_backend; /* ours; the backend keeps a pointer to it */
    fmi2Boolean logging_on;          /* the host's debug-logging wish ... */
    size_t n_categories;             /* ... restricted to these categories (none: all) */
    char **categories;
    int refused;                     /* the current call logged a refusal */
    int broken;                      /* the backend returned fmi2Fatal */
} Instance;

/* Messages go to the host as "%s" plus the text: pythonfmu passes its text as the format
 * string without arguments, so a '%' in a Python message must not be read as a directive. */
static void host_log(const Instance *inst, fmi2String name, fmi2Status status,
                     fmi2String category, const char *text)
{
    if (inst->host.logger != NULL)
        inst->host.logger(inst->host.componentEnvironment, name, status, category, "%s", text);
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
        if (category != NULL && strcmp(inst->categories[i], category) == 0)
            return 1;
    return 0;
}

/* The backend's logger callback (it never passes format arguments). */
static void backend_logger(fmi2ComponentEnvironment environment, fmi2String name,
                           fmi2Status status, fmi2String category, fmi2String message, ...)
{
    Instance *inst = environment;
    const size_t marker_length = strlen(REFUSAL_MARKER);
    if (message == NULL)
        return;
    if (status == fmi2Error && strncmp(message, REFUSAL_MARKER, marker_length) == 0) {
        inst->refused = 1;
        host_log(inst, name, fmi2Error, "logStatusError", message + marker_length);
    } else if (host_wants(inst, status, category)) {
        host_log(inst, name, status, category, message);
    }
}

/* Writes the backend's path, beside this library, into `path`; 0 on success. */
static int backend_path(char *path, size_t size, char *error, size_t error_size)
{
    Dl_info self;
    if (dladdr((void *)&fmi2Instantiate, &self) == 0 || self.dli_fname == NULL) {
        snprintf(error, error_size, "cannot find the file of the FMU's binary (dladdr failed)");
        return -1;
    }
    size_t stem = strlen(self.dli_fname);
    if (stem >= 3 && strcmp(self.dli_fname + stem - 3, ".so") == 0)
        stem -= 3;
    if ((size_t)snprintf(path, size, "%.*s%s", (int)stem, self.dli_fname, BACKEND_SUFFIX)
        >= size) {
        snprintf(error, error_size, "the path of the FMU's binary is too long: %s",
                 self.dli_fname);
        return -1;
    }
    return 0;
}

/* The few functions of Python's C API the shim calls, resolved in the process at run time:
 * the shim does not link libpython (a Python host must keep its own). */
#define PYTHON_FUNCTIONS(X)                                                                \
    X(int, Py_IsInitialized, (void))                                                       \
    X(wchar_t *, Py_DecodeLocale, (const char *text, size_t *size))                        \
    X(void, Py_SetProgramName, (const wchar_t *name))                                      \
    X(void *, PyGILState_GetThisThreadState, (void))                                       \
    X(int, PyGILState_Ensure, (void))                                                      \
    X(void *, PyEval_SaveThread, (void))

typedef struct {
#define DECLARE_PYTHON_POINTER(result, name, parameters) result(*name) parameters;
    PYTHON_FUNCTIONS(DECLARE_PYTHON_POINTER)
#undef DECLARE_PYTHON_POINTER
} Python;

static Python python;

/* Makes libpython's symbols global in the process unless they are already (a Python host, a
 * preloaded libpython, or another of our FMUs did it); 0 on success. Only the build's file
 * will do: another libpython (the system's, of another patch release) would not match the
 * standard library that the program name leads to. */
static int provide_libpython(char *error, size_t error_size)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL)
        return 0;
    if (dlopen(AUVMS_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL) != NULL)
        return 0;
    snprintf(error, error_size, "the FMU runs on the Python that built it, whose libpython "
             "cannot be loaded: %s (documentation/python-runtime.txt in the FMU; rebuild the "
             "FMUs on this machine)", dlerror());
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

/* Before pythonfmu initializes the interpreter, names the build's Python as its program, so
 * that the interpreter's prefix (standard library, site-packages) does not depend on the
 * host's PATH. Returns 0 on success. */
static int name_python_program(char *error, size_t error_size)
{
    if (python.Py_IsInitialized())
        return 0;
    /* Python aborts the process if it finds no standard library: refuse instead. */
    if (access(AUVMS_PYTHON_PROGRAM, X_OK) != 0) {
        snprintf(error, error_size, "the FMU runs on the Python that built it, %s, which is "
                 "not on this machine (documentation/python-runtime.txt in the FMU; rebuild "
                 "the FMUs on this machine)", AUVMS_PYTHON_PROGRAM);
        return -1;
    }
    /* Python keeps the pointer until it is initialized: the decoded name is never freed. */
    static wchar_t *program_name;
    if (program_name == NULL)
        program_name = python.Py_DecodeLocale(AUVMS_PYTHON_PROGRAM, NULL);
    if (program_name == NULL) {
        snprintf(error, error_size, "cannot decode the Python program name %s",
                 AUVMS_PYTHON_PROGRAM);
        return -1;
    }
    python.Py_SetProgramName(program_name);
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
 * empty. */
static void release_python_at_exit(void *handle)
{
    backend_finalize = (FinalizeFunction *)dlsym(handle, "finalizePythonInterpreter");
    if (backend_finalize != NULL)
        atexit(finalize_backend_at_exit);
}

/* Opens the backend at `path` and resolves its functions into `loaded`; 0 on success. */
static int open_backend(const char *path, Backend *loaded, char *error, size_t error_size)
{
    if (provide_libpython(error, error_size) != 0 || resolve_python(error, error_size) != 0
        || name_python_program(error, error_size) != 0)
        return -1;
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(error, error_size, "cannot load the FMU's pythonfmu binary %s: %s", path,
                 dlerror());
        return -1;
    }
#define RESOLVE(name)                                                                      \
    loaded->name = (name##TYPE *)dlsym(handle, #name);                                     \
    if (loaded->name == NULL) {                                                            \
        snprintf(error, error_size, "the FMU's pythonfmu binary %s lacks the function %s", \
                 path, #name);                                                             \
        return -1;                                                                         \
    }
    BACKEND_FUNCTIONS(RESOLVE)
#undef RESOLVE
    release_python_at_exit(handle);
    return 0;
}

/* Opens the backend once per loaded shim (each FMU has its own); 0 on success. It is never
 * closed: pythonfmu's binary cannot be unloaded (it finalizes Python at process exit). */
static int load_backend(char *error, size_t error_size)
{
    char path[4096];
    pthread_mutex_lock(&backend_lock);
    int result = 0;
    if (!backend_loaded) {
        result = backend_path(path, sizeof path, error, error_size);
        if (result == 0)
            result = open_backend(path, &backend, error, error_size);
        backend_loaded = result == 0;
    }
    pthread_mutex_unlock(&backend_lock);
    return result;
}

static void free_instance(Instance *inst)
{
    free(inst->name);
    for (size_t i = 0; i < inst->n_categories; i++)
        free(inst->categories[i]);
    free(inst->categories);
    free(inst);
}

/* The instance behind `c` if the backend may be called for it, else NULL (a broken instance
 * says why). */
static Instance *usable(fmi2Component c, const char *function)
{
    Instance *inst = c;
    if (inst == NULL)
        return NULL;
    if (inst->broken) {
        char text[256];
        snprintf(text, sizeof text, "%s not carried out: the instance returned fmi2Fatal "
                 "before; free it and instantiate a new one", function);
        host_log(inst, inst->name, fmi2Fatal, "logStatusFatal", text);
        return NULL;
    }
    inst->refused = 0;
    keep_python_thread_state();
    return inst;
}

/* The host's view of the backend's status: a logged refusal is fmi2Error. */
static fmi2Status outcome(Instance *inst, fmi2Status status)
{
    if (status == fmi2Fatal)
        inst->broken = 1;
    else if (inst->refused && status < fmi2Error)
        status = fmi2Error;
    inst->refused = 0;
    return status;
}

/* Body of a forwarding function: `function` on the backend with the component and the rest
 * of the arguments. A NULL component is a host error; a broken instance stays fatal. */
#define FORWARD(function, c, ...)                                                          \
    do {                                                                                   \
        fmi2Status forwarded;                                                              \
        CALL_BACKEND(forwarded, function, c, ##__VA_ARGS__);                               \
        return forwarded;                                                                  \
    } while (0)

/* FORWARD's call without the return: `status` receives the host's view of the result. */
#define CALL_BACKEND(status, function, c, ...)                                             \
    do {                                                                                   \
        Instance *callee = usable(c, #function);                                           \
        status = callee == NULL ? (c == NULL ? fmi2Error : fmi2Fatal)                      \
                                : outcome(callee, backend.function(callee->real,           \
                                                                   ##__VA_ARGS__));        \
    } while (0)

/* ---- FMI 2.0 common functions -------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    /* Not forwarded: the backend keeps logging everything so that refusals are seen. */
    Instance *inst = c;
    if (inst == NULL || (nCategories > 0 && categories == NULL))
        return fmi2Error;
    char **copies = nCategories > 0 ? calloc(nCategories, sizeof *copies) : NULL;
    if (nCategories > 0 && copies == NULL)
        return fmi2Error;
    for (size_t i = 0; i < nCategories; i++) {
        copies[i] = strdup(categories[i] != NULL ? categories[i] : "");
        if (copies[i] == NULL) {
            while (i > 0)
                free(copies[--i]);
            free(copies);
            return fmi2Error;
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

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance *inst = calloc(1, sizeof *inst);
    if (inst == NULL)
        return NULL;
    inst->name = strdup(instanceName != NULL ? instanceName : "");
    if (inst->name == NULL) {
        free(inst);
        return NULL;
    }
    if (functions != NULL)
        inst->host = *functions;
    inst->logging_on = loggingOn;
    inst->to_backend = inst->host;
    inst->to_backend.logger = backend_logger;
    inst->to_backend.componentEnvironment = inst;
    inst->to_backend.stepFinished = NULL; /* no asynchronous steps (canRunAsynchronuously) */

    char error[4096 + 256];
    if (load_backend(error, sizeof error) != 0) {
        host_log(inst, instanceName, fmi2Error, "logStatusError", error);
        free_instance(inst);
        return NULL;
    }
    inst->real = backend.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation,
                                         &inst->to_backend, visible, fmi2True);
    if (inst->real == NULL) {
        host_log(inst, instanceName, fmi2Error, "logStatusError",
                 "fmi2Instantiate failed in the FMU's pythonfmu binary (see the messages "
                 "before this one)");
        free_instance(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *inst = c;
    if (inst == NULL)
        return;
    /* After a fatal error pythonfmu has already released the Python slave; freeing the
     * backend instance would release it a second time. Leaking it is the safe choice. */
    if (!inst->broken)
        backend.fmi2FreeInstance(inst->real);
    free_instance(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    FORWARD(fmi2SetupExperiment, c, toleranceDefined, tolerance, startTime, stopTimeDefined,
            stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    FORWARD(fmi2EnterInitializationMode, c);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    FORWARD(fmi2ExitInitializationMode, c);
}

fmi2Status fmi2Terminate(fmi2Component c) { FORWARD(fmi2Terminate, c); }

fmi2Status fmi2Reset(fmi2Component c) { FORWARD(fmi2Reset, c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    FORWARD(fmi2GetReal, c, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    FORWARD(fmi2GetInteger, c, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    FORWARD(fmi2GetBoolean, c, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    FORWARD(fmi2GetString, c, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    FORWARD(fmi2SetReal, c, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    FORWARD(fmi2SetInteger, c, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    FORWARD(fmi2SetBoolean, c, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    FORWARD(fmi2SetString, c, vr, nvr, value);
}

/* Logs `text` as an error if `bad` (an argument the backend would misuse: a NULL pointer it
 * dereferences, a buffer too small); returns `bad`, for the caller to return fmi2Error. */
static int refuse_argument(fmi2Component c, int bad, const char *text)
{
    if (bad && c != NULL)
        host_log(c, ((Instance *)c)->name, fmi2Error, "logStatusError", text);
    return bad;
}

/* After the backend made `fresh` (with `status`): stores it in *FMUstate and frees the state
 * the host passed in there, if any. FMI 2.0 lets a host pass a previous state for re-use;
 * the backend would overwrite the pointer and leak that state. */
static fmi2Status replace_state(fmi2Component c, fmi2Status status, fmi2FMUstate *FMUstate,
                                fmi2FMUstate fresh)
{
    if (status > fmi2Warning)
        return status;
    fmi2FMUstate previous = *FMUstate;
    *FMUstate = fresh;
    if (previous != NULL)
        CALL_BACKEND(status, fmi2FreeFMUstate, c, &previous);
    return status;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    if (refuse_argument(c, FMUstate == NULL, "fmi2GetFMUstate: FMUstate is NULL"))
        return fmi2Error;
    fmi2FMUstate fresh = NULL;
    fmi2Status status;
    CALL_BACKEND(status, fmi2GetFMUstate, c, &fresh);
    return replace_state(c, status, FMUstate, fresh);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    if (refuse_argument(c, FMUstate == NULL, "fmi2SetFMUstate: FMUstate is NULL"))
        return fmi2Error;
    FORWARD(fmi2SetFMUstate, c, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    if (refuse_argument(c, FMUstate == NULL, "fmi2FreeFMUstate: FMUstate is NULL"))
        return fmi2Error;
    if (*FMUstate == NULL)
        return fmi2OK; /* FMI 2.0: freeing a NULL state is ignored */
    fmi2Status status;
    CALL_BACKEND(status, fmi2FreeFMUstate, c, FMUstate);
    *FMUstate = NULL; /* FMI 2.0: the function returns a null pointer in FMUstate */
    return status;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    if (refuse_argument(c, FMUstate == NULL || size == NULL,
                    "fmi2SerializedFMUstateSize: FMUstate or size is NULL"))
        return fmi2Error;
    FORWARD(fmi2SerializedFMUstateSize, c, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    if (refuse_argument(c, FMUstate == NULL || serializedState == NULL,
                    "fmi2SerializeFMUstate: FMUstate or serializedState is NULL"))
        return fmi2Error;
    /* The backend copies `size` bytes whatever the state's length: it would read past the
     * state for a larger size and silently truncate it for a smaller one. */
    size_t needed = 0;
    fmi2Status status;
    CALL_BACKEND(status, fmi2SerializedFMUstateSize, c, FMUstate, &needed);
    if (status > fmi2Warning)
        return status;
    if (refuse_argument(c, size < needed, "fmi2SerializeFMUstate: the buffer is smaller than "
                                      "fmi2SerializedFMUstateSize says the state needs"))
        return fmi2Error;
    FORWARD(fmi2SerializeFMUstate, c, FMUstate, serializedState, needed);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    if (refuse_argument(c, FMUstate == NULL || (serializedState == NULL && size > 0),
                    "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL"))
        return fmi2Error;
    fmi2FMUstate fresh = NULL;
    fmi2Status status;
    CALL_BACKEND(status, fmi2DeSerializeFMUstate, c, serializedState, size, &fresh);
    return replace_state(c, status, FMUstate, fresh);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    FORWARD(fmi2GetDirectionalDerivative, c, vUnknown_ref, nUnknown, vKnown_ref, nKnown,
            dvKnown, dvUnknown);
}

/* ---- FMI 2.0 Co-Simulation functions ------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    FORWARD(fmi2SetRealInputDerivatives, c, vr, nvr, order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    FORWARD(fmi2GetRealOutputDerivatives, c, vr, nvr, order, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    FORWARD(fmi2DoStep, c, currentCommunicationPoint, communicationStepSize,
            noSetFMUStatePriorToCurrentCommunicationPoint);
}

fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD(fmi2CancelStep, c); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    FORWARD(fmi2GetStatus, c, s, value);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    FORWARD(fmi2GetRealStatus, c, s, value);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    FORWARD(fmi2GetIntegerStatus, c, s, value);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    FORWARD(fmi2GetBooleanStatus, c, s, value);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    FORWARD(fmi2GetStringStatus, c, s, value);
}
