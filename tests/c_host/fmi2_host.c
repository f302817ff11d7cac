/* fmi2_host: a minimal FMI 2.0 co-simulation host in plain C99 (POSIX: dlopen/dlsym).
 *
 * Like the FMI Reference-FMUs' fmusim, only smaller: it loads one unzipped FMU's binary,
 * instantiates it, sets start values, initialises, steps with fmi2DoStep from t = 0 to
 * STOP_TIME and prints a CSV of the chosen Real outputs to stdout, one row after the
 * initialisation (t = 0) and one after every step. Variables are addressed by value
 * reference (the caller reads modelDescription.xml); the host knows nothing of the model.
 *
 * Usage:
 *   fmi2_host UNZIPPED_DIR MODEL_IDENTIFIER GUID STOP_TIME STEP_SIZE [option ...]
 * Options:
 *   --real VR=VALUE     set a Real before initialisation (parameter, or an input's start)
 *   --integer VR=VALUE  set an Integer before initialisation
 *   --string VR=TEXT    set a String before initialisation
 *   --input VR=VALUE    a constant Real input: set in initialisation mode and again before
 *                       every fmi2DoStep, as a master sets its inputs
 *   --out VR,VR,...     the Real variables printed after the time column
 *
 * The communication points are t_k = k * STEP_SIZE (k = 0 .. round(STOP_TIME / STEP_SIZE)),
 * each step fmi2DoStep(t_k, t_k+1 - t_k): the same grid as fmpy.simulate_fmu.
 *
 * stderr: every message of the FMU's logger (one line each), and at the end a report of
 * the process: the number of environment variables, every shared object mapped into it
 * (from /proc/self/maps) and whether any of them is a libpython.
 *
 * Exit status: 0 when every FMI call returned fmi2OK, 1 after the first call that did
 * not (named on stderr), 2 for a usage or loading error. The instance is freed and the
 * library closed in every case once they exist. */
#define _XOPEN_SOURCE 700 /* POSIX.1-2008 with realpath */
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#define HOST_NAME "fmi2_host"
#include "host_common.h"

#if defined(__APPLE__)
#define PLATFORM "darwin64"
#define SHARED_SUFFIX ".dylib"
#elif defined(__LP64__) || defined(_LP64)
#define PLATFORM "linux64"
#define SHARED_SUFFIX ".so"
#else
#define PLATFORM "linux32"
#define SHARED_SUFFIX ".so"
#endif

#define MAX_VARS 256     /* variables per option */



/* ---- logging and status -------------------------------------------------------------- */

/* FMI 2.0: the message may hold printf directives for the trailing arguments */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list ap;
    (void)env;
    fprintf(stderr, "log %s %s [%s]: ", status_name(status), instance ? instance : "?",
            category ? category : "");
    va_start(ap, message);
    if (message) vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* 1 (and a line on stderr) when an FMI call did not return fmi2OK */
static int failed(fmi2Status s, const char *call) {
    if (s == fmi2OK) return 0;
    fprintf(stderr, "fmi2_host: %s returned %s\n", call, status_name(s));
    return 1;
}


/* ---- arguments ----------------------------------------------------------------------- */
typedef struct {
    fmi2ValueReference vr[MAX_VARS];
    const char *text[MAX_VARS]; /* the part after '=' */
    size_t n;
} Settings;

static int add_setting(Settings *s, const char *arg) {
    char *end;
    unsigned long vr = strtoul(arg, &end, 10);
    if (end == arg || *end != '=' || s->n == MAX_VARS) return 0;
    s->vr[s->n] = (fmi2ValueReference)vr;
    s->text[s->n] = end + 1;
    s->n++;
    return 1;
}

static int number(const char *text, double *x) {
    char *end;
    *x = strtod(text, &end);
    return end != text && *end == 0;
}

static int parse_out(Settings *out, const char *list) {
    const char *p = list;
    while (*p) {
        char *end;
        unsigned long vr = strtoul(p, &end, 10);
        if (end == p || (*end != ',' && *end != 0) || out->n == MAX_VARS) return 0;
        out->vr[out->n++] = (fmi2ValueReference)vr;
        p = *end ? end + 1 : end;
    }
    return 1;
}

/* the file URI of a directory: file:// + the absolute path, bytes outside
 * [A-Za-z0-9/._~-] percent-encoded */
static void file_uri(char *uri, size_t size, const char *path) {
    static const char hex[] = "0123456789ABCDEF";
    size_t o = (size_t)snprintf(uri, size, "file://");
    for (const unsigned char *p = (const unsigned char *)path; *p && o + 4 < size; ++p) {
        if ((*p >= 'A' && *p <= 'Z') || (*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') ||
            strchr("/._~-", *p)) {
            uri[o++] = (char)*p;
        } else {
            uri[o++] = '%';
            uri[o++] = hex[*p >> 4];
            uri[o++] = hex[*p & 15];
        }
    }
    uri[o] = 0;
}

static void usage(void) {
    fprintf(stderr, "usage: fmi2_host UNZIPPED_DIR MODEL_IDENTIFIER GUID STOP_TIME STEP_SIZE\n"
                    "       [--real VR=VALUE] [--integer VR=VALUE] [--string VR=TEXT]\n"
                    "       [--input VR=VALUE] [--out VR,VR,...]\n");
}

/* ---- the simulation ------------------------------------------------------------------ */
static int set_start_values(Api *f, fmi2Component c, const Settings *reals, const Settings *ints,
                            const Settings *strings) {
    for (size_t k = 0; k < reals->n; ++k) {
        double x;
        number(reals->text[k], &x);
        if (failed(f->setReal(c, &reals->vr[k], 1, &x), "fmi2SetReal")) return 0;
    }
    for (size_t k = 0; k < ints->n; ++k) {
        fmi2Integer i = (fmi2Integer)strtol(ints->text[k], NULL, 10);
        if (failed(f->setInteger(c, &ints->vr[k], 1, &i), "fmi2SetInteger")) return 0;
    }
    for (size_t k = 0; k < strings->n; ++k) {
        fmi2String s = strings->text[k];
        if (failed(f->setString(c, &strings->vr[k], 1, &s), "fmi2SetString")) return 0;
    }
    return 1;
}

static int set_inputs(Api *f, fmi2Component c, const Settings *inputs, const double *values) {
    return inputs->n == 0 || !failed(f->setReal(c, inputs->vr, inputs->n, values), "fmi2SetReal");
}

static int print_row(Api *f, fmi2Component c, double t, const Settings *out) {
    double y[MAX_VARS];
    if (out->n && failed(f->getReal(c, out->vr, out->n, y), "fmi2GetReal")) return 0;
    printf("%.17g", t);
    for (size_t k = 0; k < out->n; ++k) printf(",%.17g", y[k]);
    putchar('\n');
    return 1;
}

static int simulate(Api *f, fmi2Component c, double stop, double h, const Settings *reals,
                    const Settings *ints, const Settings *strings, const Settings *inputs,
                    const double *input_values, const Settings *out) {
    long n_steps = (long)(stop / h + 0.5);
    if (failed(f->setupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop), "fmi2SetupExperiment")) return 0;
    if (!set_start_values(f, c, reals, ints, strings)) return 0;
    if (failed(f->enterInitializationMode(c), "fmi2EnterInitializationMode")) return 0;
    if (!set_inputs(f, c, inputs, input_values)) return 0;
    if (failed(f->exitInitializationMode(c), "fmi2ExitInitializationMode")) return 0;
    printf("time");
    for (size_t k = 0; k < out->n; ++k) printf(",%u", (unsigned)out->vr[k]);
    putchar('\n');
    if (!print_row(f, c, 0.0, out)) return 0;
    for (long k = 0; k < n_steps; ++k) {
        double t = (double)k * h, t_next = (double)(k + 1) * h;
        if (!set_inputs(f, c, inputs, input_values)) return 0;
        if (failed(f->doStep(c, t, t_next - t, fmi2True), "fmi2DoStep")) return 0;
        if (!print_row(f, c, t_next, out)) return 0;
    }
    return !failed(f->terminate(c), "fmi2Terminate");
}

int main(int argc, char **argv) {
    static Settings reals, ints, strings, inputs, out;
    static double input_values[MAX_VARS];
    static char dir[PATH_MAX], lib[PATH_MAX + 64], resources[PATH_MAX + 16], uri[3 * PATH_MAX + 32];
    double stop, h;
    Api fmu;
    fmi2Component c;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    int ok;

    if (argc < 6 || !number(argv[4], &stop) || !number(argv[5], &h) || !(h > 0) || !(stop >= 0)) {
        usage();
        return 2;
    }
    for (int a = 6; a < argc; ++a) {
        const char *opt = argv[a], *val = a + 1 < argc ? argv[a + 1] : NULL;
        double x;
        int good = val != NULL;
        if (good && strcmp(opt, "--real") == 0) good = add_setting(&reals, val) && number(reals.text[reals.n - 1], &x);
        else if (good && strcmp(opt, "--integer") == 0) good = add_setting(&ints, val);
        else if (good && strcmp(opt, "--string") == 0) good = add_setting(&strings, val);
        else if (good && strcmp(opt, "--input") == 0) {
            good = add_setting(&inputs, val) && number(inputs.text[inputs.n - 1], &input_values[inputs.n - 1]);
        } else if (good && strcmp(opt, "--out") == 0) good = parse_out(&out, val);
        else good = 0;
        if (!good) {
            fprintf(stderr, "fmi2_host: bad argument %s %s\n", opt, val ? val : "");
            usage();
            return 2;
        }
        ++a;
    }
    if (!realpath(argv[1], dir)) {
        fprintf(stderr, "fmi2_host: no directory %s\n", argv[1]);
        return 2;
    }
    snprintf(lib, sizeof lib, "%s/binaries/" PLATFORM "/%s" SHARED_SUFFIX, dir, argv[2]);
    snprintf(resources, sizeof resources, "%s/resources", dir);
    file_uri(uri, sizeof uri, resources);

    memset(&fmu, 0, sizeof fmu);
    if (!load(&fmu, lib)) {
        if (fmu.lib) dlclose(fmu.lib);
        return 2;
    }
    c = fmu.instantiate("host", fmi2CoSimulation, argv[3], uri, &callbacks, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "fmi2_host: fmi2Instantiate returned NULL\n");
        ok = 0;
    } else {
        ok = simulate(&fmu, c, stop, h, &reals, &ints, &strings, &inputs, input_values, &out);
    }
    fflush(stdout);
    report_process(); /* the FMU's library is still mapped here */
    if (c) fmu.freeInstance(c);
    dlclose(fmu.lib);
    return ok ? 0 : 1;
}
