/* Generic FMI 2.0 co-simulation wrapper for CasADi-generated models (cosimshaft).
 *
 * Model-independent: everything model-specific comes from the generated "fmu_model.h"
 * (variable tables, value references, start/min/max, names of the model functions; see
 * fmi2_cs_wrapper.h for the calling convention). Discipline follows the FMI Reference
 * FMUs: every call checks the instance state, every failure is reported through the
 * logger naming the variable and returns fmi2Error, never a crash and never a NaN out.
 *
 * Phases: instantiated -> initialization mode -> stepping -> terminated; a failing
 * model evaluation moves to the error phase (only getters, get/set FMU state, reset and
 * free remain allowed, as FMI 2.0 section 2.1.3 asks). Rejected calls (wrong state,
 * bad value reference, value out of range) return fmi2Error but leave the phase as it
 * was, so that a host may correct a parameter and retry. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h"

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

enum { PH_INSTANTIATED = 1, PH_INIT = 2, PH_STEP = 4, PH_TERMINATED = 8, PH_ERROR = 16 };
#define PH_ANY (PH_INSTANTIATED | PH_INIT | PH_STEP | PH_TERMINATED | PH_ERROR)

#define N_P (MODEL_N_PARAMS + MODEL_N_STRINGS)
#define MAX_TEXT 4096 /* longest free-text String value, bytes */
#ifdef MODEL_LOAD_DATA
#define N_ARG_DATA 1  /* the model functions take D as their last argument */
#else
#define N_ARG_DATA 0
#endif
/* flat FMU state: [length, phase, time, dirty, reals..., string indices..., model state...,
 * the free-text Strings' bytes (MAX_TEXT each, one per double)] */
#define N_FMUSTATE_FIXED (4 + MODEL_N_REALS + MODEL_N_STRINGS + MODEL_N_STATE)
#define N_FMUSTATE (N_FMUSTATE_FIXED + MODEL_N_TEXTS * MAX_TEXT)

typedef struct {
    fmi2CallbackFunctions cb;
    char name[256];
    int logging;
    int phase;
    double time;
    int dirty; /* inputs changed since the outputs were computed */
    double r[MODEL_N_REALS];
    int sidx[MODEL_N_STRINGS > 0 ? MODEL_N_STRINGS : 1];
    double s[MODEL_N_STATE > 0 ? MODEL_N_STATE : 1];
    /* scratch for the model calls */
    double P[N_P > 0 ? N_P : 1], U[MODEL_N_INPUTS > 0 ? MODEL_N_INPUTS : 1];
    double Y[MODEL_N_OUTPUTS > 0 ? MODEL_N_OUTPUTS : 1], status;
    double s_next[MODEL_N_STATE > 0 ? MODEL_N_STATE : 1];
    char *text[MODEL_N_STRINGS > 0 ? MODEL_N_STRINGS : 1]; /* free-text values (NULL: start) */
    char *resource_dir; /* the resources folder as a path, NULL when unknown */
    double *D;          /* model data (MODEL_LOAD_DATA), NULL without */
    double P_data[N_P > 0 ? N_P : 1]; /* the parameters D was prepared from */
    char *text_data[MODEL_N_STRINGS > 0 ? MODEL_N_STRINGS : 1]; /* and the free texts */
    int have_data;
    /* model warnings: when first logged, and the largest value of their output since */
    int warned[MODEL_N_WARNINGS > 0 ? MODEL_N_WARNINGS : 1];
    double warn_max[MODEL_N_WARNINGS > 0 ? MODEL_N_WARNINGS : 1];
    double warn_t[MODEL_N_WARNINGS > 0 ? MODEL_N_WARNINGS : 1];
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
} Instance;

/* ---- logging ------------------------------------------------------------------------ */
static void logmsg(Instance *c, fmi2Status st, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    const char *cat = st == fmi2Error ? "logStatusError" : st == fmi2Warning ? "logStatusWarning" : "logAll";
    if (!c->cb.logger) return;
    if (st == fmi2OK && !c->logging) return; /* errors and warnings are always reported */
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    for (char *p = buf; *p; ++p) if (*p == '%') *p = ' '; /* the logger may printf it */
    c->cb.logger(c->cb.componentEnvironment, c->name, st, cat, buf);
}

static const char *phase_name(int ph) {
    switch (ph) {
    case PH_INSTANTIATED: return "instantiated";
    case PH_INIT: return "initialization mode";
    case PH_STEP: return "step mode (initialised)";
    case PH_TERMINATED: return "terminated";
    default: return "error";
    }
}

/* Reject a call in the wrong phase. */
static int bad_phase(Instance *c, const char *fn, int allowed) {
    if (!c) return 1;
    if (c->phase & allowed) return 0;
    logmsg(c, fmi2Error, "%s: %s is not allowed in %s", MODEL_IDENTIFIER, fn, phase_name(c->phase));
    return 1;
}

static int is_text(int j) { return MODEL_STRINGS[j].choices == NULL; }

/* the value of String j: its choice, or its free text */
static const char *string_value(const Instance *c, int j) {
    if (!is_text(j)) return MODEL_STRINGS[j].choices[c->sidx[j]];
    return c->text[j] ? c->text[j] : MODEL_STRINGS[j].text_start;
}

static void clear_texts(Instance *c) {
    for (int j = 0; j < MODEL_N_STRINGS; ++j) { free(c->text[j]); c->text[j] = NULL; }
}

static char *copy_text(const char *s) {
    char *copy = (char *)malloc(strlen(s) + 1);
    if (copy) strcpy(copy, s);
    return copy;
}

/* ---- model calls -------------------------------------------------------------------- */
static void gather(Instance *c) {
    int k = 0, u = 0;
    for (int i = 0; i < MODEL_N_REALS; ++i) {
        if (MODEL_REALS[i].causality == FMU_PARAMETER) c->P[k++] = c->r[i];
        else if (MODEL_REALS[i].causality == FMU_INPUT) c->U[u++] = c->r[i];
    }
    for (int j = 0; j < MODEL_N_STRINGS; ++j) c->P[k++] = is_text(j) ? 0.0 : (double)c->sidx[j];
}

#ifdef MODEL_LOAD_DATA
static fmi2Status load_data(Instance *c) {
    const char *strings[MODEL_N_STRINGS > 0 ? MODEL_N_STRINGS : 1];
    char err[1024] = "";
    for (int j = 0; j < MODEL_N_STRINGS; ++j) strings[j] = string_value(c, j);
    c->have_data = 0;
    if (MODEL_LOAD_DATA(c->P, strings, c->resource_dir, c->D, err, sizeof err) != 0) {
        logmsg(c, fmi2Error, "%s: %s", MODEL_IDENTIFIER, err[0] ? err : "model data could not be prepared");
        return fmi2Error;
    }
    memcpy(c->P_data, c->P, sizeof c->P_data);
    for (int j = 0; j < MODEL_N_STRINGS; ++j) {
        free(c->text_data[j]);
        c->text_data[j] = NULL;
        if (is_text(j) && !(c->text_data[j] = copy_text(strings[j]))) return fmi2Error;
    }
    c->have_data = 1;
    return fmi2OK;
}

/* after fmi2SetFMUstate: the data again if the restored parameters differ from its own */
static fmi2Status refresh_data(Instance *c) {
    int same = c->have_data;
    if (!(c->phase & (PH_STEP | PH_TERMINATED | PH_ERROR))) return fmi2OK; /* prepared later */
    gather(c);
    if (same) same = memcmp(c->P, c->P_data, sizeof c->P_data) == 0;
    for (int j = 0; j < MODEL_N_STRINGS && same; ++j)
        if (is_text(j)) same = strcmp(string_value(c, j), c->text_data[j]) == 0;
    return same ? fmi2OK : load_data(c);
}
#endif

static fmi2Status model_status(Instance *c, const char *what, int rc) {
    if (rc != 0) {
        logmsg(c, fmi2Error, "%s: %s: the model function failed (code %d) at t = %.9g s",
               MODEL_IDENTIFIER, what, rc, c->time);
        return fmi2Error;
    }
    if (!(c->status == 0.0)) {
        /* k < 0: the step cannot be made at this size (fmi2Discard, state kept) */
        int k = (int)c->status, discard = k < 0;
        const char *m;
        if (discard) k = -k;
        m = (k >= 1 && k <= MODEL_N_MESSAGES) ? MODEL_MESSAGES[k - 1] : "unknown failure";
        logmsg(c, discard ? fmi2Warning : fmi2Error, "%s: %s at t = %.9g s %s: %s", MODEL_IDENTIFIER, what,
               c->time, discard ? "discarded" : "failed", m);
        return discard ? fmi2Discard : fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status call_init(Instance *c) {
    int a = 1;
    c->arg[0] = c->P;
#ifdef MODEL_INIT_INPUTS
    c->arg[a++] = c->U; /* the initial state may depend on the inputs at the start */
#endif
    if (N_ARG_DATA) c->arg[a] = c->D;
    c->res[0] = c->s;
    c->res[1] = &c->status;
    c->status = 0.0;
    return model_status(c, "initialisation", MODEL_INIT(c->arg, c->res, c->iw, c->w, 0));
}

/* A model warning (status MODEL_WARNING_BASE + k of the outputs): logged once with the
 * value of its output, then only its largest value tracked (reported at fmi2Terminate). */
static void note_warning(Instance *c) {
    int k = (int)c->status - MODEL_WARNING_BASE - 1;
    double v;
    c->status = 0.0;
    if (k < 0 || k >= MODEL_N_WARNINGS) return;
    v = c->Y[MODEL_WARNING_OUTPUT[k]];
    if (!c->warned[k]) {
        c->warned[k] = 1;
        c->warn_max[k] = v;
        c->warn_t[k] = c->time;
        logmsg(c, fmi2Warning, "%s: t = %.9g s: %s (%s = %.4g)", MODEL_IDENTIFIER, c->time,
               MODEL_WARNINGS[k], MODEL_WARNING_NAME[k], v);
    } else if (v > c->warn_max[k]) {
        c->warn_max[k] = v;
        c->warn_t[k] = c->time;
    }
}

static void report_warnings(Instance *c) {
    for (int k = 0; k < MODEL_N_WARNINGS; ++k)
        if (c->warned[k])
            logmsg(c, fmi2Warning, "%s: %s: largest %s = %.4g, at t = %.9g s", MODEL_IDENTIFIER,
                   MODEL_WARNINGS[k], MODEL_WARNING_NAME[k], c->warn_max[k], c->warn_t[k]);
}

/* Outputs from the current parameters, state and inputs; refuses to publish non-finite
 * values (the previous outputs are kept). */
static fmi2Status call_output(Instance *c) {
    fmi2Status st;
    int rc;
    double t = c->time;
    gather(c);
    c->arg[0] = c->P; c->arg[1] = c->s; c->arg[2] = c->U; c->arg[3] = &t;
    if (N_ARG_DATA) c->arg[4] = c->D;
    c->res[0] = c->Y; c->res[1] = &c->status;
    c->status = 0.0;
    rc = MODEL_OUTPUT(c->arg, c->res, c->iw, c->w, 0);
    if (rc == 0 && c->status > MODEL_WARNING_BASE) note_warning(c);
    st = model_status(c, "output evaluation", rc);
    if (st != fmi2OK) return st;
    for (int i = 0, o = 0; i < MODEL_N_REALS; ++i) {
        if (MODEL_REALS[i].causality != FMU_OUTPUT) continue;
        if (!isfinite(c->Y[o])) {
            logmsg(c, fmi2Error, "%s: output %s = %g at t = %.9g s is not finite", MODEL_IDENTIFIER,
                   MODEL_REALS[i].name, c->Y[o], c->time);
            return fmi2Error;
        }
        ++o;
    }
    for (int i = 0, o = 0; i < MODEL_N_REALS; ++i)
        if (MODEL_REALS[i].causality == FMU_OUTPUT) c->r[i] = c->Y[o++];
    c->dirty = 0;
    return fmi2OK;
}

#ifdef MODEL_UPDATE
static fmi2Status call_update(Instance *c, double dt) {
    fmi2Status st;
    double t = c->time;
    gather(c);
    c->arg[0] = c->P; c->arg[1] = c->s; c->arg[2] = c->U; c->arg[3] = &t; c->arg[4] = &dt;
    if (N_ARG_DATA) c->arg[5] = c->D;
    c->res[0] = c->s_next; c->res[1] = &c->status;
    c->status = 0.0;
    st = model_status(c, "step", MODEL_UPDATE(c->arg, c->res, c->iw, c->w, 0));
    if (st != fmi2OK) return st; /* state and time stay at the step's start */
    for (int i = 0; i < MODEL_N_STATE; ++i)
        if (!isfinite(c->s_next[i])) {
            logmsg(c, fmi2Error, "%s: model state %d is not finite after the step from t = %.9g s",
                   MODEL_IDENTIFIER, i, c->time);
            return fmi2Error;
        }
    memcpy(c->s, c->s_next, sizeof(double) * MODEL_N_STATE);
    return fmi2OK;
}
#endif

static void set_start_values(Instance *c) {
    for (int i = 0; i < MODEL_N_REALS; ++i) c->r[i] = MODEL_REALS[i].start;
    for (int j = 0; j < MODEL_N_STRINGS; ++j) c->sidx[j] = MODEL_STRINGS[j].start;
    clear_texts(c);
    memset(c->s, 0, sizeof c->s);
    memset(c->warned, 0, sizeof c->warned);
    c->time = 0.0;
    c->dirty = 1;
    c->phase = PH_INSTANTIATED;
}

/* ---- common functions --------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    Instance *c = (Instance *)comp;
    if (!c) return fmi2Error;
    (void)n; (void)cats; /* one switch for all categories */
    c->logging = on ? 1 : 0;
    return fmi2OK;
}

static void work_size(casadi_int *a, casadi_int *r, casadi_int *i, casadi_int *w,
                      int (*fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *)) {
    casadi_int sa = 0, sr = 0, si = 0, sw = 0;
    fn(&sa, &sr, &si, &sw);
    if (sa > *a) *a = sa;
    if (sr > *r) *r = sr;
    if (si > *i) *i = si;
    if (sw > *w) *w = sw;
}

/* The resources folder of a file URI (file:///a/b%20c, file:/a/b, file://localhost/a/b;
 * /C:/x on Windows becomes C:/x) as a path, or NULL. */
static char *resource_path(const char *uri) {
    const char *p;
    char *out, *o;
    if (!uri || strncmp(uri, "file:", 5) != 0) return NULL;
    p = uri + 5;
    if (strncmp(p, "//localhost/", 12) == 0) p += 11;
    else if (strncmp(p, "///", 3) == 0) p += 2;
    out = o = (char *)malloc(strlen(p) + 1);
    if (!out) return NULL;
    for (; *p; ++p) {
        unsigned int byte;
        if (p[0] == '%' && p[1] && p[2] && sscanf(p + 1, "%2x", &byte) == 1) { *o++ = (char)byte; p += 2; }
        else *o++ = *p;
    }
    *o = 0;
#ifdef _WIN32
    if (out[0] == '/' && out[1] && out[2] == ':') memmove(out, out + 1, strlen(out));
#endif
    return out;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    casadi_int na = 5, nr = 2, ni = 1, nw = 1;
    (void)visible;
    if (!functions || !functions->logger) return NULL; /* nobody to tell */
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *functions;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : MODEL_IDENTIFIER);
    c->logging = loggingOn ? 1 : 0;
    if (fmuType != fmi2CoSimulation) {
        logmsg(c, fmi2Error, "%s: only co-simulation is supported", MODEL_IDENTIFIER);
        free(c);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        logmsg(c, fmi2Error, "%s: GUID %s does not match the binary's %s", MODEL_IDENTIFIER,
               guid ? guid : "(null)", MODEL_GUID);
        free(c);
        return NULL;
    }
    work_size(&na, &nr, &ni, &nw, CAT(MODEL_INIT, _work));
    work_size(&na, &nr, &ni, &nw, CAT(MODEL_OUTPUT, _work));
#ifdef MODEL_UPDATE
    work_size(&na, &nr, &ni, &nw, CAT(MODEL_UPDATE, _work));
#endif
    c->arg = (const casadi_real **)calloc((size_t)na, sizeof(casadi_real *));
    c->res = (casadi_real **)calloc((size_t)nr, sizeof(casadi_real *));
    c->iw = (casadi_int *)calloc((size_t)(ni > 0 ? ni : 1), sizeof(casadi_int));
    c->w = (casadi_real *)calloc((size_t)(nw > 0 ? nw : 1), sizeof(casadi_real));
    c->resource_dir = resource_path(resourceLocation);
#ifdef MODEL_LOAD_DATA
    c->D = (double *)calloc(MODEL_N_DATA, sizeof(double));
#endif
    if (!c->arg || !c->res || !c->iw || !c->w || (N_ARG_DATA && !c->D)) {
        logmsg(c, fmi2Error, "%s: out of memory", MODEL_IDENTIFIER);
        free(c->arg); free(c->res); free(c->iw); free(c->w); free(c->D); free(c->resource_dir); free(c);
        return NULL;
    }
    set_start_values(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!c) return;
    clear_texts(c);
    for (int j = 0; j < MODEL_N_STRINGS; ++j) free(c->text_data[j]);
    free(c->arg); free(c->res); free(c->iw); free(c->w); free(c->D); free(c->resource_dir);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = (Instance *)comp;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (bad_phase(c, "fmi2SetupExperiment", PH_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) {
        logmsg(c, fmi2Error, "%s: start time %g is not finite", MODEL_IDENTIFIER, startTime);
        return fmi2Error;
    }
    c->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2EnterInitializationMode", PH_INSTANTIATED)) return fmi2Error;
    c->phase = PH_INIT;
    return fmi2OK;
}

/* Check every parameter (finite, inside [min, max]), then let the model initialise. */
fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    int bad = 0;
    if (bad_phase(c, "fmi2ExitInitializationMode", PH_INIT)) return fmi2Error;
    for (int i = 0; i < MODEL_N_REALS; ++i) {
        const fmu_real_var *v = &MODEL_REALS[i];
        double x = c->r[i];
        if (v->causality == FMU_OUTPUT) continue;
        if (!isfinite(x)) {
            logmsg(c, fmi2Error, "%s: %s %s = %g is not finite", MODEL_IDENTIFIER,
                   v->causality == FMU_PARAMETER ? "parameter" : "input", v->name, x);
            bad = 1;
        } else if (x < v->min || x > v->max) {
            logmsg(c, fmi2Error, "%s: %s %s = %.9g%s%s is outside its range [%g, %g]", MODEL_IDENTIFIER,
                   v->causality == FMU_PARAMETER ? "parameter" : "input", v->name, x, v->unit[0] ? " " : "",
                   v->unit, v->min, v->max);
            bad = 1;
        }
    }
    if (bad) return fmi2Error;
    gather(c);
#ifdef MODEL_LOAD_DATA
    if (load_data(c) != fmi2OK) return fmi2Error;
#endif
    if (call_init(c) != fmi2OK) return fmi2Error;
    if (call_output(c) != fmi2OK) return fmi2Error;
    c->phase = PH_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2Terminate", PH_STEP | PH_INIT)) return fmi2Error;
    report_warnings(c);
    c->phase = PH_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2Reset", PH_ANY)) return fmi2Error;
    set_start_values(c);
    return fmi2OK;
}

/* ---- getters and setters ------------------------------------------------------------ */
static int bad_vr(Instance *c, const char *fn, fmi2ValueReference vr, size_t n) {
    if (vr < n) return 0;
    logmsg(c, fmi2Error, "%s: %s: unknown value reference %u", MODEL_IDENTIFIER, fn, (unsigned)vr);
    return 1;
}

/* the numeric variables: Reals and Integers share MODEL_REALS; ``integer`` says which
 * of the two kinds of call may touch them */
static int bad_kind(Instance *c, const char *fn, fmi2ValueReference vr, int integer) {
    if (bad_vr(c, fn, vr, MODEL_N_REALS)) return 1;
    if (MODEL_REALS[vr].integer == integer) return 0;
    logmsg(c, fmi2Error, "%s: %s: %s is %s variable", MODEL_IDENTIFIER, fn, MODEL_REALS[vr].name,
           integer ? "a Real" : "an Integer");
    return 1;
}

static fmi2Status get_numbers(Instance *c, const char *fn, const fmi2ValueReference vr[], size_t nvr, int integer) {
    if (bad_phase(c, fn, PH_INIT | PH_STEP | PH_TERMINATED | PH_ERROR)) return fmi2Error;
    if (nvr > 0 && !vr) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k)
        if (bad_kind(c, fn, vr[k], integer)) return fmi2Error;
    /* direct feedthrough: refresh the outputs after new inputs */
    if (c->dirty && c->phase == PH_STEP) {
        for (size_t k = 0; k < nvr; ++k)
            if (MODEL_REALS[vr[k]].causality == FMU_OUTPUT) {
                if (call_output(c) != fmi2OK) { c->phase = PH_ERROR; return fmi2Error; }
                break;
            }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    if (nvr > 0 && !value) return fmi2Error;
    if (get_numbers(c, "fmi2GetReal", vr, nvr, 0) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k) value[k] = c->r[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *c = (Instance *)comp;
    if (nvr > 0 && !value) return fmi2Error;
    if (get_numbers(c, "fmi2GetInteger", vr, nvr, 1) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k) value[k] = (fmi2Integer)c->r[vr[k]];
    return fmi2OK;
}

/* validate all first: a rejected call changes nothing */
static fmi2Status check_set(Instance *c, const char *fn, fmi2ValueReference vr, double x, int integer) {
    const fmu_real_var *v;
    if (bad_kind(c, fn, vr, integer)) return fmi2Error;
    v = &MODEL_REALS[vr];
    if (v->causality == FMU_OUTPUT) {
        logmsg(c, fmi2Error, "%s: %s is an output and cannot be set", MODEL_IDENTIFIER, v->name);
        return fmi2Error;
    }
    if (v->causality == FMU_PARAMETER && v->fixed && c->phase == PH_STEP) {
        logmsg(c, fmi2Error, "%s: cannot set fixed parameter %s after initialisation", MODEL_IDENTIFIER, v->name);
        return fmi2Error;
    }
    if (isnan(x) || isinf(x)) {
        logmsg(c, fmi2Error, "%s: %s %s = %g is not finite", MODEL_IDENTIFIER,
               v->causality == FMU_INPUT ? "input" : "parameter", v->name, x);
        return fmi2Error;
    }
    /* a parameter's range is checked when initialisation ends (all of them at once), a
     * tunable one's again when it changes while stepping */
    if ((v->causality == FMU_INPUT || c->phase == PH_STEP) && (x < v->min || x > v->max)) {
        logmsg(c, fmi2Error, "%s: %s %s = %.9g%s%s is outside its range [%g, %g]", MODEL_IDENTIFIER,
               v->causality == FMU_INPUT ? "input" : "parameter", v->name, x, v->unit[0] ? " " : "", v->unit,
               v->min, v->max);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2SetReal", PH_INSTANTIATED | PH_INIT | PH_STEP)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k)
        if (check_set(c, "fmi2SetReal", vr[k], value[k], 0) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k) {
        c->r[vr[k]] = value[k];
        c->dirty = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2SetInteger", PH_INSTANTIATED | PH_INIT | PH_STEP)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k)
        if (check_set(c, "fmi2SetInteger", vr[k], (double)value[k], 1) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k) {
        c->r[vr[k]] = (double)value[k];
        c->dirty = 1;
    }
    return fmi2OK;
}

static int string_index(fmi2ValueReference vr) {
    for (int j = 0; j < MODEL_N_STRINGS; ++j) if (MODEL_STRINGS[j].vr == vr) return j;
    return -1;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2GetString", PH_INIT | PH_STEP | PH_TERMINATED | PH_ERROR)) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k) {
        int j = string_index(vr[k]);
        if (j < 0) return bad_vr(c, "fmi2GetString", vr[k], 0), fmi2Error;
        value[k] = string_value(c, j);
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2SetString", PH_INSTANTIATED | PH_INIT | PH_STEP)) return fmi2Error;
    for (int pass = 0; pass < 2; ++pass) /* validate all first: a rejected call changes nothing */
        for (size_t k = 0; k < nvr; ++k) {
            int j = string_index(vr[k]), m;
            const fmu_string_var *v;
            char allowed[512] = "";
            if (j < 0) return bad_vr(c, "fmi2SetString", vr[k], 0), fmi2Error;
            v = &MODEL_STRINGS[j];
            if (v->fixed && c->phase == PH_STEP) {
                logmsg(c, fmi2Error, "%s: cannot set fixed parameter %s after initialisation", MODEL_IDENTIFIER, v->name);
                return fmi2Error;
            }
            if (is_text(j)) {
                if (!value[k] || strlen(value[k]) >= MAX_TEXT) {
                    logmsg(c, fmi2Error, "%s: parameter %s: %s", MODEL_IDENTIFIER, v->name,
                           value[k] ? "value longer than 4095 bytes" : "null value");
                    return fmi2Error;
                }
                if (pass == 1) {
                    char *copy = copy_text(value[k]);
                    if (!copy) { logmsg(c, fmi2Error, "%s: out of memory", MODEL_IDENTIFIER); return fmi2Error; }
                    free(c->text[j]);
                    c->text[j] = copy;
                    c->dirty = 1;
                }
                continue;
            }
            for (m = 0; v->choices[m]; ++m)
                if (value[k] && strcmp(value[k], v->choices[m]) == 0) break;
            if (!v->choices[m]) {
                for (int a = 0; v->choices[a]; ++a) {
                    strncat(allowed, a ? ", " : "", sizeof allowed - strlen(allowed) - 1);
                    strncat(allowed, v->choices[a], sizeof allowed - strlen(allowed) - 1);
                }
                logmsg(c, fmi2Error, "%s: parameter %s = \"%s\" is not allowed; allowed values: %s",
                       MODEL_IDENTIFIER, v->name, value[k] ? value[k] : "(null)", allowed);
                return fmi2Error;
            }
            if (pass == 1) { c->sidx[j] = m; c->dirty = 1; }
        }
    return fmi2OK;
}

/* This model family has no Boolean variables: any value reference is unknown. */
fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *c = (Instance *)comp;
    (void)value;
    if (!c) return fmi2Error;
    return nvr == 0 ? fmi2OK : (bad_vr(c, "fmi2GetBoolean", vr[0], 0), fmi2Error);
}
fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *c = (Instance *)comp;
    (void)value;
    if (!c) return fmi2Error;
    return nvr == 0 ? fmi2OK : (bad_vr(c, "fmi2SetBoolean", vr[0], 0), fmi2Error);
}

/* ---- FMU state: one flat array of doubles -------------------------------------------- */
static void pack(const Instance *c, double *d) {
    d[0] = N_FMUSTATE; d[1] = c->phase; d[2] = c->time; d[3] = c->dirty;
    memcpy(d + 4, c->r, sizeof(double) * MODEL_N_REALS);
    for (int j = 0; j < MODEL_N_STRINGS; ++j) d[4 + MODEL_N_REALS + j] = c->sidx[j];
    memcpy(d + 4 + MODEL_N_REALS + MODEL_N_STRINGS, c->s, sizeof(double) * MODEL_N_STATE);
    for (int j = 0, t = 0; j < MODEL_N_STRINGS; ++j) {
        const char *v;
        double *out;
        if (!is_text(j)) continue;
        v = string_value(c, j);
        out = d + N_FMUSTATE_FIXED + MAX_TEXT * t++;
        for (int k = 0; k < MAX_TEXT; ++k) out[k] = k < (int)strlen(v) ? (double)(unsigned char)v[k] : 0.0;
    }
}

static int unpack(Instance *c, const double *d) {
    if (d[0] != (double)N_FMUSTATE) {
        logmsg(c, fmi2Error, "%s: FMU state has length %g, expected %d", MODEL_IDENTIFIER, d[0], N_FMUSTATE);
        return 1;
    }
    for (int j = 0; j < MODEL_N_STRINGS; ++j) {
        double v = d[4 + MODEL_N_REALS + j];
        int m = 0;
        if (is_text(j)) continue;
        while (MODEL_STRINGS[j].choices[m]) ++m;
        if (!(v >= 0 && v < m)) {
            logmsg(c, fmi2Error, "%s: FMU state holds an invalid value for %s", MODEL_IDENTIFIER, MODEL_STRINGS[j].name);
            return 1;
        }
    }
    c->phase = (int)d[1]; c->time = d[2]; c->dirty = (int)d[3];
    memcpy(c->r, d + 4, sizeof(double) * MODEL_N_REALS);
    for (int j = 0; j < MODEL_N_STRINGS; ++j) if (!is_text(j)) c->sidx[j] = (int)d[4 + MODEL_N_REALS + j];
    memcpy(c->s, d + 4 + MODEL_N_REALS + MODEL_N_STRINGS, sizeof(double) * MODEL_N_STATE);
    for (int j = 0, t = 0; j < MODEL_N_STRINGS; ++j) {
        char text[MAX_TEXT];
        const double *in;
        if (!is_text(j)) continue;
        in = d + N_FMUSTATE_FIXED + MAX_TEXT * t++;
        for (int k = 0; k < MAX_TEXT; ++k) text[k] = (char)(unsigned char)in[k];
        text[MAX_TEXT - 1] = 0;
        free(c->text[j]);
        c->text[j] = copy_text(text);
    }
#ifdef MODEL_LOAD_DATA
    if (refresh_data(c) != fmi2OK) return 1;
#endif
    return 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2GetFMUstate", PH_ANY) || !state) return fmi2Error;
    if (!*state) *state = calloc(N_FMUSTATE, sizeof(double));
    if (!*state) { logmsg(c, fmi2Error, "%s: out of memory", MODEL_IDENTIFIER); return fmi2Error; }
    pack(c, (double *)*state);
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Instance *c = (Instance *)comp;
    if (bad_phase(c, "fmi2SetFMUstate", PH_ANY)) return fmi2Error;
    if (!state) { logmsg(c, fmi2Error, "%s: fmi2SetFMUstate: null state", MODEL_IDENTIFIER); return fmi2Error; }
    return unpack(c, (const double *)state) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    (void)comp;
    if (state) { free(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)comp; (void)state;
    if (!size) return fmi2Error;
    *size = sizeof(double) * N_FMUSTATE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Instance *c = (Instance *)comp;
    if (!c || !state || !bytes) return fmi2Error;
    if (size < sizeof(double) * N_FMUSTATE) {
        logmsg(c, fmi2Error, "%s: buffer of %zu bytes is too small for the FMU state", MODEL_IDENTIFIER, size);
        return fmi2Error;
    }
    memcpy(bytes, state, sizeof(double) * N_FMUSTATE);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *c = (Instance *)comp;
    double length;
    if (!c || !bytes || !state) return fmi2Error;
    if (size != sizeof(double) * N_FMUSTATE) {
        logmsg(c, fmi2Error, "%s: serialized FMU state has %zu bytes, expected %zu", MODEL_IDENTIFIER,
               size, sizeof(double) * N_FMUSTATE);
        return fmi2Error;
    }
    memcpy(&length, bytes, sizeof length);
    if (length != (double)N_FMUSTATE) {
        logmsg(c, fmi2Error, "%s: serialized FMU state is not from this FMU", MODEL_IDENTIFIER);
        return fmi2Error;
    }
    if (!*state) *state = calloc(N_FMUSTATE, sizeof(double));
    if (!*state) return fmi2Error;
    memcpy(*state, bytes, sizeof(double) * N_FMUSTATE);
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vU[], size_t nU,
                                        const fmi2ValueReference vK[], size_t nK, const fmi2Real dvK[],
                                        fmi2Real dvU[]) {
    Instance *c = (Instance *)comp;
    (void)vU; (void)nU; (void)vK; (void)nK; (void)dvK; (void)dvU;
    if (c) logmsg(c, fmi2Error, "%s: directional derivatives are not provided (K and C are outputs)", MODEL_IDENTIFIER);
    return fmi2Error;
}

/* ---- co-simulation ------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (c) logmsg(c, fmi2Error, "%s: canInterpolateInputs is false", MODEL_IDENTIFIER);
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    (void)vr; (void)nvr; (void)order; (void)value;
    if (c) logmsg(c, fmi2Error, "%s: maxOutputDerivativeOrder is 0", MODEL_IDENTIFIER);
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = (Instance *)comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (bad_phase(c, "fmi2DoStep", PH_STEP)) return fmi2Error;
    if (!(h > 0.0) || !isfinite(h)) {
        logmsg(c, fmi2Error, "%s: communication step size %g must be positive and finite", MODEL_IDENTIFIER, h);
        return fmi2Error;
    }
    if (fabs(t - c->time) > 1e-9 * (1.0 + fabs(c->time))) {
        logmsg(c, fmi2Error, "%s: fmi2DoStep from t = %.12g s but the FMU is at t = %.12g s",
               MODEL_IDENTIFIER, t, c->time);
        return fmi2Error;
    }
#ifdef MODEL_UPDATE
    {
        fmi2Status st = call_update(c, h);
        if (st == fmi2Discard) return fmi2Discard; /* a shorter step may succeed */
        if (st != fmi2OK) { c->phase = PH_ERROR; return fmi2Error; }
    }
#endif
    c->time = t + h;
    if (call_output(c) != fmi2OK) { c->phase = PH_ERROR; return fmi2Error; }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c) logmsg(c, fmi2Error, "%s: fmi2DoStep never runs asynchronously; nothing to cancel", MODEL_IDENTIFIER);
    return fmi2Error;
}

/* fmi2Discard for a status kind this FMU does not provide, with the reason logged
 * (every status other than fmi2OK carries a message) */
static fmi2Status no_status(fmi2Component comp, const char *call, int kind) {
    if (comp) logmsg((Instance *)comp, fmi2Discard, "%s: %s: status kind %d is not provided "
                     "(fmi2DoStep never runs asynchronously)", MODEL_IDENTIFIER, call, kind);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    (void)value; /* fmi2DoStep never returns fmi2Pending */
    return no_status(comp, "fmi2GetStatus", (int)s);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = (Instance *)comp;
    if (!c || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = c->time; return fmi2OK; }
    return no_status(comp, "fmi2GetRealStatus", (int)s);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    (void)value;
    return no_status(comp, "fmi2GetIntegerStatus", (int)s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    if (!comp || !value) return fmi2Error;
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return no_status(comp, "fmi2GetBooleanStatus", (int)s);
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    (void)value;
    return no_status(comp, "fmi2GetStringStatus", (int)s);
}
