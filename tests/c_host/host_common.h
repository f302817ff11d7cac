/* What both C hosts share (fmi2_host.c, fmi2_system.c): status names and the report of
 * the process (environment size, every shared object mapped, whether libpython is
 * among them), which the tests read to prove no Python was in the process; the FMU
 * library's functions (Api, load). HOST_NAME is the program's name for messages. */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_OBJECTS 1024 /* distinct shared objects reported */

extern char **environ;

static const char *status_name(fmi2Status s) {
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    default: return "unknown status";
    }
}

/* ---- the process report -------------------------------------------------------------- */
static void report_process(void) {
    static char line[PATH_MAX + 256], seen[MAX_OBJECTS][PATH_MAX];
    int n_env = 0, n_seen = 0, python = 0;
    FILE *maps;
    while (environ && environ[n_env]) ++n_env;
    fprintf(stderr, "environment variables: %d\n", n_env);
    maps = fopen("/proc/self/maps", "r");
    if (!maps) {
        fprintf(stderr, "shared objects: unknown (no /proc/self/maps)\n");
        return;
    }
    /* address perms offset dev inode [pathname] */
    while (fgets(line, sizeof line, maps)) {
        char *path = strchr(line, '/');
        int k;
        if (!path) continue;
        path[strcspn(path, "\n")] = 0;
        if (!strstr(path, ".so")) continue;
        for (k = 0; k < n_seen && strcmp(seen[k], path) != 0; ++k) {}
        if (k < n_seen || n_seen == MAX_OBJECTS) continue;
        snprintf(seen[n_seen++], PATH_MAX, "%s", path);
        fprintf(stderr, "shared object: %s\n", path);
        if (strstr(path, "libpython")) python = 1;
    }
    fclose(maps);
    fprintf(stderr, "libpython: %s\n", python ? "present" : "absent");
}

/* ---- the FMU's functions ------------------------------------------------------------- */
typedef struct {
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2SetStringTYPE *setString;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
} Api;

/* dlsym returns an object pointer; POSIX guarantees it converts to a function pointer */
static int load(Api *f, const char *path) {
#define LOAD(field, name)                                                      \
    do {                                                                       \
        void *sym = dlsym(f->lib, name);                                       \
        if (!sym) {                                                            \
            fprintf(stderr, "%s: %s: no symbol %s\n", HOST_NAME, path, name); \
            return 0;                                                          \
        }                                                                      \
        memcpy(&f->field, &sym, sizeof sym);                                   \
    } while (0)
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "%s: cannot load %s: %s\n", HOST_NAME, path, dlerror());
        return 0;
    }
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(freeInstance, "fmi2FreeInstance");
    LOAD(setupExperiment, "fmi2SetupExperiment");
    LOAD(enterInitializationMode, "fmi2EnterInitializationMode");
    LOAD(exitInitializationMode, "fmi2ExitInitializationMode");
    LOAD(terminate, "fmi2Terminate");
    LOAD(setReal, "fmi2SetReal");
    LOAD(setInteger, "fmi2SetInteger");
    LOAD(setBoolean, "fmi2SetBoolean");
    LOAD(setString, "fmi2SetString");
    LOAD(getReal, "fmi2GetReal");
    LOAD(doStep, "fmi2DoStep");
    return 1;
#undef LOAD
}

#endif
