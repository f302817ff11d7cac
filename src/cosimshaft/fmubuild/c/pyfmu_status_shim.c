/* FMI 2.0 status shim for pythonfmu FMUs (cosimshaft).
 *
 * Why: pythonfmu 0.7.0 answers a Python exception in a slave method (e.g. a
 * ParameterError raised in exitInitializationMode) with fmi2Fatal. Fatal tells the
 * host that every instance of the FMU is corrupted, yet the Python object is intact
 * and the exception was logged; our standard for invalid parameters/inputs is
 * fmi2Error. And a slave that does not raise but only logs an error (the way
 * cosimshaft's CosimSlave rejects a parameter) gets fmi2OK from pythonfmu.
 *
 * This library becomes the FMU's binaries/<platform>/<id>.so. It loads pythonfmu's
 * export library shipped alongside as <id>_pythonfmu.so (found from this library's own
 * path via dladdr) and forwards every FMI 2.0 co-simulation function; per instance it
 * interposes on the logger callback, and each status-returning call returns
 *   fmi2Error  if pythonfmu returned fmi2Fatal, or if a message with status fmi2Error
 *              or fmi2Fatal was logged during the call;
 *   the status pythonfmu returned otherwise.
 * fmi2Instantiate and fmi2FreeInstance return no status and keep their semantics: a
 * failed instantiation stays NULL (no instance exists to recover), free just frees.
 * It also keeps the FMI 2.0 co-simulation state machine, which pythonfmu does not: a
 * call not allowed in the instance's state (doStep before initialisation or after
 * fmi2Terminate, fmi2EnterInitializationMode twice, a setter after fmi2Terminate …) is
 * answered with fmi2Error and a log message naming call and state, and is not forwarded.
 * A failed fmi2ExitInitializationMode keeps the instance in initialisation mode, so a host
 * may correct the parameter and call it again. Getters and FMU-state calls are allowed in
 * every state.
 * pythonfmu calls the logger synchronously before returning from each call, which is
 * what makes the per-call error detection exact. pythonfmu drops every message (errors
 * too) when logging is off, so the shim keeps pythonfmu's logging on and filters
 * itself: warnings and errors always reach the host, other messages only when the host
 * enabled logging (fmi2Instantiate's loggingOn / fmi2SetDebugLogging, by category).
 * Build: gcc -O2 -fPIC -shared -I<fmi2 headers> pyfmu_status_shim.c -o <id>.so -ldl */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void *lib;
static char lib_error[1200];
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void load(void) {
    Dl_info info;
    char path[1024];
    size_t n;
    if (!dladdr((void *)&load, &info) || !info.dli_fname) {
        snprintf(lib_error, sizeof lib_error, "status shim: cannot locate itself (dladdr failed)");
        return;
    }
    n = strlen(info.dli_fname);
    if (n < 3 || n + 16 > sizeof path || strcmp(info.dli_fname + n - 3, ".so") != 0) {
        snprintf(lib_error, sizeof lib_error, "status shim: unexpected library path %s", info.dli_fname);
        return;
    }
    memcpy(path, info.dli_fname, n - 3);
    strcpy(path + n - 3, "_pythonfmu.so");
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) snprintf(lib_error, sizeof lib_error, "status shim: cannot load %s: %s", path, dlerror());
}

/* When the host unloads this library, unload pythonfmu's with it, so that its
   finaliser runs then (the host process fully alive) rather than among the C exit
   handlers after the C++ static destructors, where it reads freed memory. */
__attribute__((destructor)) static void unload_inner(void) {
    if (lib) {
        dlclose(lib);
        lib = NULL;
    }
}

static void *resolve(const char *name) {
    pthread_once(&once, load);
    return lib ? dlsym(lib, name) : NULL;
}

/* Our instance: pythonfmu's component, the host callbacks, our copy of them whose
 * logger notes errors (componentEnvironment points back to this struct). */
#define MAX_CATS 16
enum { PH_INSTANTIATED, PH_INIT, PH_STEP, PH_TERMINATED };
static const char *phase_name[] = {"instantiated (before initialisation)", "initialisation mode",
                                   "step mode", "terminated"};
typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions host, mine;
    fmi2String name;             /* instance name as given to fmi2Instantiate (copied) */
    char name_buf[128];
    int phase;
    int error_logged;
    int logging, ncats;          /* host's debug-logging switch; ncats 0 = all categories */
    char cats[MAX_CATS][64];
} Shim;

static int wanted(const Shim *sh, fmi2Status st, fmi2String cat) {
    if (st != fmi2OK && st != fmi2Pending) return 1;
    if (!sh->logging) return 0;
    if (sh->ncats == 0) return 1;
    for (int i = 0; i < sh->ncats; ++i)
        if (cat && strcmp(cat, sh->cats[i]) == 0) return 1;
    return 0;
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status st,
                        fmi2String cat, fmi2String msg, ...) {
    Shim *sh = (Shim *)env;
    if (st == fmi2Error || st == fmi2Fatal) sh->error_logged = 1;
    /* pythonfmu passes finished text (no format arguments): hand it on unchanged */
    if (sh->host.logger && wanted(sh, st, cat))
        sh->host.logger(sh->host.componentEnvironment, name, st, cat, msg);
}

/* Kept in the shim (pythonfmu's own logging stays on, see above). */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    Shim *sh = (Shim *)c;
    if (!sh) return fmi2Error;
    sh->logging = on ? 1 : 0;
    sh->ncats = 0;
    for (size_t i = 0; on && cat && i < n && i < MAX_CATS; ++i)
        if (cat[i]) snprintf(sh->cats[sh->ncats++], sizeof sh->cats[0], "%s", cat[i]);
    return fmi2OK;
}

/* 0 if the call is allowed in the current phase (mask of allowed phases), else logs */
static int refused(Shim *sh, const char *call, unsigned allowed) {
    char msg[256];
    if (allowed & (1u << sh->phase)) return 0;
    snprintf(msg, sizeof msg, "%s is not allowed when the instance is %s", call, phase_name[sh->phase]);
    if (sh->host.logger) sh->host.logger(sh->host.componentEnvironment, sh->name, fmi2Error, "logStatusError", msg);
    return 1;
}

#define IN(p) (1u << (p))
#define ANY (IN(PH_INSTANTIATED) | IN(PH_INIT) | IN(PH_STEP) | IN(PH_TERMINATED))
#define LIVE (IN(PH_INSTANTIATED) | IN(PH_INIT) | IN(PH_STEP))

static fmi2Status finish(Shim *sh, fmi2Status st) {
    if (st == fmi2Fatal) return fmi2Error;
    if (sh->error_logged && st != fmi2Error) return fmi2Error;
    return st;
}

/* one forwarder per status-returning function: check the phase, resolve once, call
 * pythonfmu with its own component (the inner c shadows ours), map the status, then move
 * to phase `next` if the call succeeded (-1: stay) */
#define FORWARD_IN(name, allowed, next, params, args)                        \
    fmi2Status name params {                                                 \
        static name##TYPE *fn;                                               \
        Shim *sh = (Shim *)c;                                                \
        fmi2Status st;                                                       \
        if (!sh || (!fn && !(fn = (name##TYPE *)resolve(#name)))) return fmi2Error; \
        if (refused(sh, #name, (allowed))) return fmi2Error;                 \
        sh->error_logged = 0;                                                \
        {                                                                    \
            fmi2Component c = sh->inner;                                     \
            st = fn args;                                                    \
        }                                                                    \
        st = finish(sh, st);                                                 \
        if ((next) >= 0 && st <= fmi2Warning) sh->phase = (next);            \
        return st;                                                           \
    }
#define FORWARD(name, params, args) FORWARD_IN(name, ANY, -1, params, args)

typedef fmi2Component C;
typedef const fmi2ValueReference VR;

const char *fmi2GetTypesPlatform(void) {
    fmi2GetTypesPlatformTYPE *fn = (fmi2GetTypesPlatformTYPE *)resolve("fmi2GetTypesPlatform");
    return fn ? fn() : fmi2TypesPlatform;
}

const char *fmi2GetVersion(void) {
    fmi2GetVersionTYPE *fn = (fmi2GetVersionTYPE *)resolve("fmi2GetVersion");
    return fn ? fn() : fmi2Version;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    fmi2InstantiateTYPE *fn = (fmi2InstantiateTYPE *)resolve("fmi2Instantiate");
    Shim *sh;
    if (!fn) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       lib_error[0] ? lib_error : "status shim: fmi2Instantiate not found");
        return NULL;
    }
    if (!cb || !(sh = (Shim *)calloc(1, sizeof(Shim)))) return NULL;
    {   /* the members may be const (FMI 2.0.x headers): build, then copy */
        fmi2CallbackFunctions mine = {shim_logger, cb->allocateMemory, cb->freeMemory,
                                      cb->stepFinished, sh};
        memcpy(&sh->host, cb, sizeof *cb);
        memcpy(&sh->mine, &mine, sizeof mine);
    }
    sh->logging = logging ? 1 : 0;
    snprintf(sh->name_buf, sizeof sh->name_buf, "%s", name ? name : "");
    sh->name = sh->name_buf;
    sh->phase = PH_INSTANTIATED;
    sh->inner = fn(name, type, guid, resources, &sh->mine, visible, fmi2True);
    if (!sh->inner) {
        free(sh);
        return NULL;
    }
    return sh;
}

void fmi2FreeInstance(C c) {
    fmi2FreeInstanceTYPE *fn = (fmi2FreeInstanceTYPE *)resolve("fmi2FreeInstance");
    if (!c) return;
    if (fn) fn(((Shim *)c)->inner);
    free(c);
}

FORWARD_IN(fmi2SetupExperiment, IN(PH_INSTANTIATED), -1,
           (C c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1), (c, td, tol, t0, sd, t1))
FORWARD_IN(fmi2EnterInitializationMode, IN(PH_INSTANTIATED), PH_INIT, (C c), (c))
FORWARD_IN(fmi2ExitInitializationMode, IN(PH_INIT), PH_STEP, (C c), (c))
/* also from initialisation mode: a host cleaning up after a failed initialisation */
FORWARD_IN(fmi2Terminate, IN(PH_INIT) | IN(PH_STEP), PH_TERMINATED, (C c), (c))
FORWARD_IN(fmi2Reset, ANY, PH_INSTANTIATED, (C c), (c))
FORWARD(fmi2GetReal, (C c, VR vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2GetInteger, (C c, VR vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2GetBoolean, (C c, VR vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2GetString, (C c, VR vr[], size_t n, fmi2String v[]), (c, vr, n, v))
FORWARD_IN(fmi2SetReal, LIVE, -1, (C c, VR vr[], size_t n, const fmi2Real v[]), (c, vr, n, v))
FORWARD_IN(fmi2SetInteger, LIVE, -1, (C c, VR vr[], size_t n, const fmi2Integer v[]), (c, vr, n, v))
FORWARD_IN(fmi2SetBoolean, LIVE, -1, (C c, VR vr[], size_t n, const fmi2Boolean v[]), (c, vr, n, v))
FORWARD_IN(fmi2SetString, LIVE, -1, (C c, VR vr[], size_t n, const fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2GetFMUstate, (C c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SetFMUstate, (C c, fmi2FMUstate s), (c, s))
FORWARD(fmi2FreeFMUstate, (C c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SerializedFMUstateSize, (C c, fmi2FMUstate s, size_t *n), (c, s, n))
FORWARD(fmi2SerializeFMUstate, (C c, fmi2FMUstate s, fmi2Byte b[], size_t n), (c, s, b, n))
FORWARD(fmi2DeSerializeFMUstate, (C c, const fmi2Byte b[], size_t n, fmi2FMUstate *s), (c, b, n, s))
FORWARD(fmi2GetDirectionalDerivative, (C c, VR u[], size_t nu, VR z[], size_t nz, const fmi2Real dz[],
        fmi2Real du[]), (c, u, nu, z, nz, dz, du))
FORWARD_IN(fmi2SetRealInputDerivatives, IN(PH_INIT) | IN(PH_STEP), -1, (C c, VR vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]),
        (c, vr, n, o, v))
FORWARD(fmi2GetRealOutputDerivatives, (C c, VR vr[], size_t n, const fmi2Integer o[], fmi2Real v[]),
        (c, vr, n, o, v))
FORWARD_IN(fmi2DoStep, IN(PH_STEP), -1, (C c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior), (c, t, h, noPrior))
FORWARD(fmi2CancelStep, (C c), (c))
FORWARD(fmi2GetStatus, (C c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
FORWARD(fmi2GetRealStatus, (C c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
FORWARD(fmi2GetIntegerStatus, (C c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))
FORWARD(fmi2GetBooleanStatus, (C c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))
FORWARD(fmi2GetStringStatus, (C c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
