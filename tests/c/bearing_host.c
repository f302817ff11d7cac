/* Tiny FMI 2.0 co-simulation host with no Python: dlopen an unzipped FMU binary, run
 * the OilFilmBearing through initialisation and a few communication steps, and print
 * the outputs (one "name value" per line) plus the mean time per set+doStep+get.
 * usage: bearing_host <binary.so> <guid> <mode> <method> <x> <y> <vx> <vy> <omega> <nsteps> */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String inst, fmi2Status st, fmi2String cat,
                   fmi2String msg, ...) {
    (void)env;
    printf("log %s %d %s: %s\n", inst, (int)st, cat, msg);
}

#define LOAD(T, name) T name = (T)dlsym(h, #name); if (!name) { printf("missing %s\n", #name); return 2; }

int main(int argc, char **argv) {
    if (argc != 11) { fprintf(stderr, "usage: see source\n"); return 2; }
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { printf("dlopen: %s\n", dlerror()); return 2; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2SetStringTYPE *, fmi2SetString)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c) { printf("instantiate failed\n"); return 3; }
    /* value references: 0..5 Real parameters, 6..10 inputs, 11..24 outputs, 25 mode, 26 method */
    const fmi2ValueReference vr_in[5] = {6, 7, 8, 9, 10};
    const fmi2ValueReference vr_str[2] = {25, 26};
    const char *names[14] = {"Fx", "Fy", "Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy",
                             "eps", "attitude", "h_min", "rub"};
    fmi2ValueReference vr_out[14];
    for (int i = 0; i < 14; ++i) vr_out[i] = 11 + i;
    fmi2String strs[2] = {argv[3], argv[4]};
    double u[5], y[14];
    for (int i = 0; i < 5; ++i) u[i] = atof(argv[5 + i]);
    int n = atoi(argv[10]);
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK) return 4;
    if (fmi2EnterInitializationMode(c) != fmi2OK) return 4;
    if (fmi2SetString(c, vr_str, 2, strs) != fmi2OK) return 4;
    if (fmi2ExitInitializationMode(c) != fmi2OK) { printf("init failed\n"); return 5; }
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int k = 0; k < n; ++k) {
        if (fmi2SetReal(c, vr_in, 5, u) != fmi2OK) return 6;
        if (fmi2DoStep(c, k * 1e-4, 1e-4, fmi2True) != fmi2OK) { printf("doStep failed at %d\n", k); return 7; }
        if (fmi2GetReal(c, vr_out, 14, y) != fmi2OK) return 8;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    for (int i = 0; i < 14; ++i) printf("%s %.17g\n", names[i], y[i]);
    printf("us_per_step %.4f\n", ((t1.tv_sec - t0.tv_sec) * 1e6 + (t1.tv_nsec - t0.tv_nsec) * 1e-3) / (n > 0 ? n : 1));
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    dlclose(h);
    return 0;
}
