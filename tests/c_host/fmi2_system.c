/* fmi2_system: a whole FMI 2.0 co-simulation system in plain C99 (POSIX: dlopen/dlsym).
 *
 * A fixed-step Jacobi master, the same algorithm as cosimshaft's Master with
 * algorithm = "jacobi" and no extrapolation (inputs held over the step), for the
 * "compiled physics alone": no Python, no XML, no allocation and no printing in the
 * step loop except the recorded rows. The system comes as a plain text file (written by
 * tests/c_host/system_file.py from the SSP of a cosimshaft System), one item a line:
 *
 *   experiment START STOP STEP [RECORD_EVERY]
 *   fmu NAME MODEL_IDENTIFIER GUID UNZIPPED_DIR     (the directory: the rest of the line)
 *   real NAME VR VALUE                              a parameter (or start value)
 *   integer NAME VR VALUE
 *   boolean NAME VR 0|1
 *   string NAME VR TEXT                             (TEXT: all after the space after VR)
 *   connect SRC_NAME SRC_VR DST_NAME DST_VR         a Real output to a Real input
 *   record NAME VR [LABEL]                          a Real in the CSV (LABEL: its header)
 *
 * Blank lines and lines starting with '#' are ignored; an "fmu" line comes before the
 * lines naming it. Usage:
 *
 *   fmi2_system SYSTEM_FILE [OUT_CSV]               (the CSV to stdout without OUT_CSV)
 *
 * Initialisation, as cosimshaft's Master (init_propagation = True):
 *   1. every FMU: fmi2Instantiate (instance name NAME, resourceLocation the file URI of
 *      UNZIPPED_DIR/resources, logging off: warnings and errors are still reported);
 *   2. every FMU in file order: fmi2SetupExperiment(START, stop time STOP, no
 *      tolerance), fmi2EnterInitializationMode, then its parameter values;
 *   3. the FMUs leave initialisation in the connection-graph order (init_order below:
 *      topological, a cycle broken at the FMU whose outputs feed the most inputs); before
 *      its fmi2ExitInitializationMode each FMU receives the inputs whose source has
 *      already left initialisation, and after it its outputs are read.
 *   (Our FMUs compute their outputs when initialisation ends, so outputs copied before
 *   that would be start values.)
 * Then at every communication point t_k = START + k * STEP, k = 0 .. round((STOP -
 * START) / STEP): fmi2GetReal of every FMU's connected and recorded outputs (k > 0; for
 * k = 0 they were read in step 3), the row of recorded values (when k is a multiple of
 * RECORD_EVERY, default 1), and for k < the last: fmi2SetReal of every FMU's connected
 * inputs, then fmi2DoStep(t_k, STEP) of every FMU. Each FMU gets one fmi2SetReal and
 * one fmi2GetReal per step, like the Master.
 *
 * stderr: every message of the FMUs' loggers (one line each); at the end the time spent
 * in initialisation and in the step loop, the number of environment variables, every
 * shared object mapped into the process (/proc/self/maps) and whether any of them is a
 * libpython (like fmi2_host.c).
 *
 * Exit status: 0 when every FMI call returned fmi2OK; 1 after the first call that did
 * not, or the first value that is not finite (one line on stderr naming the FMU, the
 * call and t; no further rows); 2 for a usage, system-file or loading error. */
#define _XOPEN_SOURCE 700 /* POSIX.1-2008: realpath, clock_gettime, strdup */
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#define HOST_NAME "fmi2_system"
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

#define MAX_FMUS 64
#define MAX_STARTS 4096      /* parameter values, all FMUs */
#define MAX_CONNECTIONS 4096
#define MAX_RECORDS 4096
#define MAX_SLOTS (MAX_CONNECTIONS + MAX_RECORDS) /* Reals read from the FMUs */
#define MAX_NAME 128
#define MAX_LINE 16384



/* ---- the system ---------------------------------------------------------------------- */
enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };

typedef struct {          /* a parameter value */
    int unit, type;
    fmi2ValueReference vr;
    double real;
    int integer;          /* Integer and Boolean */
    char *text;           /* String */
} Start;

typedef struct {
    char name[MAX_NAME], id[MAX_NAME], guid[MAX_NAME], dir[PATH_MAX];
    Api api;
    fmi2Component c;
    /* inputs: in_vr/in_val/in_src[in_first .. in_first + n_in) of the global arrays */
    size_t in_first, n_in;
    /* Reals read: slot_vr/Y[out_first .. out_first + n_out) */
    size_t out_first, n_out;
    int initialised;      /* left initialisation mode */
} Unit;

typedef struct {
    int src, dst;
    fmi2ValueReference src_vr, dst_vr;
} Connection;

static Unit units[MAX_FMUS];
static int n_units;
static Start starts[MAX_STARTS];
static size_t n_starts;
static Connection connections[MAX_CONNECTIONS];
static size_t n_connections;
static int record_unit[MAX_RECORDS];
static fmi2ValueReference record_vr[MAX_RECORDS];
static char *record_label[MAX_RECORDS];
static size_t n_records;
static double t_start, t_stop, h;
static long record_every = 1;

/* the exchange buffers, laid out once before the run */
static double Y[MAX_SLOTS];                   /* every Real read, grouped by FMU */
static fmi2ValueReference slot_vr[MAX_SLOTS];
static fmi2ValueReference in_vr[MAX_CONNECTIONS];
static double in_val[MAX_CONNECTIONS];
static size_t in_src[MAX_CONNECTIONS];        /* slot of each input's source */
static int in_unit[MAX_CONNECTIONS];          /* and the FMU it belongs to */
static fmi2ValueReference init_vr[MAX_CONNECTIONS]; /* the inputs set in initialisation */
static double init_val[MAX_CONNECTIONS];
static size_t record_slot[MAX_RECORDS];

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

/* 1 (and the line on stderr) when an FMI call of FMU u at time t did not return fmi2OK */
static int failed(fmi2Status s, const Unit *u, const char *call, double t) {
    if (s == fmi2OK) return 0;
    fprintf(stderr, "fmi2_system: %s: %s at t = %.17g returned %s\n", u->name, call, t, status_name(s));
    return 1;
}


static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- the system file ----------------------------------------------------------------- */
static const char *sys_path;
static long line_no;

static int bad(const char *what) {
    fprintf(stderr, "fmi2_system: %s:%ld: %s\n", sys_path, line_no, what);
    return 0;
}

/* the next whitespace-separated word of *p (NUL-terminated in place), or NULL */
static char *word(char **p) {
    char *s = *p, *e;
    while (*s == ' ' || *s == '\t') ++s;
    if (!*s) return NULL;
    for (e = s; *e && *e != ' ' && *e != '\t'; ++e) {}
    if (*e) *e++ = 0;
    *p = e;
    return s;
}

static int unit_named(const char *name) {
    for (int i = 0; name && i < n_units; ++i)
        if (strcmp(units[i].name, name) == 0) return i;
    return -1;
}

static int parse_vr(const char *text, fmi2ValueReference *vr) {
    char *end;
    unsigned long v;
    if (!text || !*text) return 0;
    v = strtoul(text, &end, 10);
    if (*end || v > 0xFFFFFFFFul) return 0;
    *vr = (fmi2ValueReference)v;
    return 1;
}

static int parse_real(const char *text, double *x) {
    char *end;
    if (!text) return 0;
    *x = strtod(text, &end);
    return end != text && *end == 0;
}

static int parse_int(const char *text, int *i) {
    char *end;
    long v;
    if (!text) return 0;
    v = strtol(text, &end, 10);
    if (end == text || *end || v < INT_MIN || v > INT_MAX) return 0;
    *i = (int)v;
    return 1;
}

/* "NAME VR" at *p: the unit's index and the value reference */
static int unit_and_vr(char **p, int *unit, fmi2ValueReference *vr) {
    char *name = word(p);
    *unit = unit_named(name);
    if (*unit < 0) return bad(name ? "unknown FMU (no earlier 'fmu' line names it)" : "FMU name missing");
    if (!parse_vr(word(p), vr)) return bad("bad value reference");
    return 1;
}

static int parse_line(char *line) {
    char *p = line, *key = word(&p);
    if (!key || key[0] == '#') return 1;
    if (strcmp(key, "experiment") == 0) {
        char *every;
        if (!parse_real(word(&p), &t_start) || !parse_real(word(&p), &t_stop) || !parse_real(word(&p), &h))
            return bad("expected: experiment START STOP STEP [RECORD_EVERY]");
        if ((every = word(&p)) != NULL) {
            int e;
            if (!parse_int(every, &e) || e < 1) return bad("RECORD_EVERY must be an integer >= 1");
            record_every = e;
        }
        if (!(h > 0) || !(t_stop > t_start) || !isfinite(t_stop)) return bad("need STEP > 0 and STOP > START");
        return word(&p) ? bad("extra words") : 1;
    }
    if (strcmp(key, "fmu") == 0) {
        Unit *u = &units[n_units];
        char *name = word(&p), *id = word(&p), *guid = word(&p);
        while (*p == ' ' || *p == '\t') ++p;
        if (!name || !id || !guid || !*p) return bad("expected: fmu NAME MODEL_IDENTIFIER GUID UNZIPPED_DIR");
        if (n_units == MAX_FMUS) return bad("too many FMUs");
        if (unit_named(name) >= 0) return bad("FMU name used twice");
        if (strlen(name) >= MAX_NAME || strlen(id) >= MAX_NAME || strlen(guid) >= MAX_NAME)
            return bad("name, model identifier or GUID too long");
        if (!realpath(p, u->dir)) return bad("no such directory");
        snprintf(u->name, MAX_NAME, "%s", name);
        snprintf(u->id, MAX_NAME, "%s", id);
        snprintf(u->guid, MAX_NAME, "%s", guid);
        ++n_units;
        return 1;
    }
    if (strcmp(key, "real") == 0 || strcmp(key, "integer") == 0 || strcmp(key, "boolean") == 0 ||
        strcmp(key, "string") == 0) {
        Start *s = &starts[n_starts];
        if (n_starts == MAX_STARTS) return bad("too many parameter values");
        if (!unit_and_vr(&p, &s->unit, &s->vr)) return 0;
        if (key[0] == 'r') {
            s->type = T_REAL;
            if (!parse_real(word(&p), &s->real)) return bad("bad Real value");
        } else if (key[0] == 'i' || key[0] == 'b') {
            s->type = key[0] == 'i' ? T_INTEGER : T_BOOLEAN;
            if (!parse_int(word(&p), &s->integer)) return bad("bad Integer value");
            if (s->type == T_BOOLEAN && s->integer != 0 && s->integer != 1) return bad("a Boolean is 0 or 1");
        } else {
            s->type = T_STRING; /* the rest of the line: word() took the one separator */
            if (!(s->text = strdup(p))) return bad("out of memory");
            ++n_starts;
            return 1;
        }
        ++n_starts;
        return word(&p) ? bad("extra words") : 1;
    }
    if (strcmp(key, "connect") == 0) {
        Connection *c = &connections[n_connections];
        if (n_connections == MAX_CONNECTIONS) return bad("too many connections");
        if (!unit_and_vr(&p, &c->src, &c->src_vr) || !unit_and_vr(&p, &c->dst, &c->dst_vr)) return 0;
        for (size_t k = 0; k < n_connections; ++k)
            if (connections[k].dst == c->dst && connections[k].dst_vr == c->dst_vr)
                return bad("input connected twice");
        ++n_connections;
        return word(&p) ? bad("extra words") : 1;
    }
    if (strcmp(key, "record") == 0) {
        char *label;
        if (n_records == MAX_RECORDS) return bad("too many recorded variables");
        if (!unit_and_vr(&p, &record_unit[n_records], &record_vr[n_records])) return 0;
        label = word(&p);
        if (label) record_label[n_records] = strdup(label);
        ++n_records;
        return word(&p) ? bad("extra words") : 1;
    }
    return bad("unknown keyword (experiment, fmu, real, integer, boolean, string, connect, record)");
}

static int read_system(const char *path) {
    static char line[MAX_LINE];
    FILE *f = fopen(path, "r");
    int ok = 1;
    sys_path = path;
    if (!f) {
        fprintf(stderr, "fmi2_system: cannot open %s\n", path);
        return 0;
    }
    while (ok && fgets(line, sizeof line, f)) {
        size_t n = strlen(line);
        ++line_no;
        if (n && line[n - 1] == '\n') line[--n] = 0;
        else if (n == sizeof line - 1) ok = bad("line too long");
        if (ok) ok = parse_line(line);
    }
    fclose(f);
    if (ok && n_units == 0) ok = bad("no 'fmu' line");
    if (ok && h == 0) ok = bad("no 'experiment' line");
    return ok;
}

/* the slot holding Real vr of unit u, added to u's slots if new (u's are the last ones) */
static size_t slot_of(int u, fmi2ValueReference vr) {
    Unit *x = &units[u];
    size_t k;
    for (k = x->out_first; k < x->out_first + x->n_out; ++k)
        if (slot_vr[k] == vr) return k;
    slot_vr[k] = vr;
    x->n_out++;
    return k;
}

/* lay out the exchange buffers: each FMU's inputs and the Reals read from it contiguous,
 * so one fmi2SetReal and one fmi2GetReal per FMU move them */
static void wire(void) {
    size_t n_in = 0, n_slots = 0;
    for (int u = 0; u < n_units; ++u) {
        Unit *x = &units[u];
        x->out_first = n_slots;
        x->n_out = 0;
        for (size_t k = 0; k < n_connections; ++k)
            if (connections[k].src == u) slot_of(u, connections[k].src_vr);
        for (size_t k = 0; k < n_records; ++k)
            if (record_unit[k] == u) record_slot[k] = slot_of(u, record_vr[k]);
        n_slots += x->n_out;
    }
    for (int u = 0; u < n_units; ++u) {
        Unit *x = &units[u];
        x->in_first = n_in;
        for (size_t k = 0; k < n_connections; ++k) {
            const Connection *c = &connections[k];
            if (c->dst != u) continue;
            in_vr[n_in] = c->dst_vr;
            in_src[n_in] = slot_of(c->src, c->src_vr);   /* already there */
            in_unit[n_in] = c->src;
            ++n_in;
        }
        x->n_in = n_in - x->in_first;
    }
}

/* the Master's order (cosimshaft.cosim.master.Master._order): repeatedly the first FMU
 * in file order whose sources (other FMUs) are all placed; if none (a cycle), the FMU
 * whose outputs feed the most inputs of other FMUs (the first of equals) */
static void init_order(int order[]) {
    static char depends[MAX_FMUS][MAX_FMUS];
    int fan[MAX_FMUS] = {0}, placed[MAX_FMUS] = {0};
    for (size_t k = 0; k < n_connections; ++k) {
        const Connection *c = &connections[k];
        if (c->src == c->dst) continue;
        depends[c->dst][c->src] = 1;
        fan[c->src]++;
    }
    for (int n = 0; n < n_units; ++n) {
        int pick = -1;
        for (int i = 0; i < n_units && pick < 0; ++i) {
            int ready = !placed[i];
            for (int j = 0; j < n_units && ready; ++j)
                if (!placed[j] && depends[i][j]) ready = 0;
            if (ready) pick = i;
        }
        if (pick < 0)
            for (int i = 0; i < n_units; ++i)
                if (!placed[i] && (pick < 0 || fan[i] > fan[pick])) pick = i;
        order[n] = pick;
        placed[pick] = 1;
    }
}

/* ---- the simulation ------------------------------------------------------------------ */
static int set_parameters(Unit *u, int index) {
    for (size_t k = 0; k < n_starts; ++k) {
        const Start *s = &starts[k];
        fmi2Status st;
        const char *call;
        if (s->unit != index) continue;
        switch (s->type) {
        case T_REAL:
            call = "fmi2SetReal";
            st = u->api.setReal(u->c, &s->vr, 1, &s->real);
            break;
        case T_INTEGER:
            call = "fmi2SetInteger";
            st = u->api.setInteger(u->c, &s->vr, 1, &s->integer);
            break;
        case T_BOOLEAN: {
            fmi2Boolean b = s->integer ? fmi2True : fmi2False;
            call = "fmi2SetBoolean";
            st = u->api.setBoolean(u->c, &s->vr, 1, &b);
            break;
        }
        default: {
            fmi2String text = s->text;
            call = "fmi2SetString";
            st = u->api.setString(u->c, &s->vr, 1, &text);
        }
        }
        if (failed(st, u, call, t_start)) return 0;
    }
    return 1;
}

/* fmi2GetReal of u's slots, checked finite */
static int read_outputs(Unit *u, double t) {
    if (!u->n_out) return 1;
    if (failed(u->api.getReal(u->c, &slot_vr[u->out_first], u->n_out, &Y[u->out_first]), u, "fmi2GetReal", t))
        return 0;
    for (size_t k = u->out_first; k < u->out_first + u->n_out; ++k)
        if (!isfinite(Y[k])) {
            fprintf(stderr, "fmi2_system: %s: value reference %u is %g at t = %.17g\n", u->name,
                    (unsigned)slot_vr[k], Y[k], t);
            return 0;
        }
    return 1;
}

static int initialise(void) {
    int order[MAX_FMUS];
    for (int i = 0; i < n_units; ++i) {
        Unit *u = &units[i];
        if (failed(u->api.setupExperiment(u->c, fmi2False, 0.0, t_start, fmi2True, t_stop), u,
                   "fmi2SetupExperiment", t_start) ||
            failed(u->api.enterInitializationMode(u->c), u, "fmi2EnterInitializationMode", t_start) ||
            !set_parameters(u, i))
            return 0;
    }
    init_order(order);
    for (int n = 0; n < n_units; ++n) {
        Unit *u = &units[order[n]];
        size_t m = 0;
        for (size_t k = u->in_first; k < u->in_first + u->n_in; ++k)
            if (units[in_unit[k]].initialised) {
                init_vr[m] = in_vr[k];
                init_val[m++] = Y[in_src[k]];
            }
        if (m && failed(u->api.setReal(u->c, init_vr, m, init_val), u, "fmi2SetReal", t_start)) return 0;
        if (failed(u->api.exitInitializationMode(u->c), u, "fmi2ExitInitializationMode", t_start)) return 0;
        u->initialised = 1;
        if (!read_outputs(u, t_start)) return 0;
    }
    return 1;
}

static void write_header(FILE *out) {
    fputs("time", out);
    for (size_t k = 0; k < n_records; ++k) {
        if (record_label[k]) fprintf(out, ",%s", record_label[k]);
        else fprintf(out, ",%s.%u", units[record_unit[k]].name, (unsigned)record_vr[k]);
    }
    fputc('\n', out);
}

static void write_row(FILE *out, double t) {
    fprintf(out, "%.17g", t);
    for (size_t k = 0; k < n_records; ++k) fprintf(out, ",%.17g", Y[record_slot[k]]);
    fputc('\n', out);
}

/* the step loop: nothing allocated, nothing printed but the rows */
static int run(FILE *out, long *steps_done) {
    long n_steps = (long)floor((t_stop - t_start) / h + 0.5);
    for (long k = 0;; ++k) {
        double t = t_start + (double)k * h;
        if (k > 0)
            for (int i = 0; i < n_units; ++i)
                if (!read_outputs(&units[i], t)) return 0;
        if (k % record_every == 0) write_row(out, t);
        if (k == n_steps) return 1;
        for (int i = 0; i < n_units; ++i) {
            Unit *u = &units[i];
            if (!u->n_in) continue;
            for (size_t j = u->in_first; j < u->in_first + u->n_in; ++j) in_val[j] = Y[in_src[j]];
            if (failed(u->api.setReal(u->c, &in_vr[u->in_first], u->n_in, &in_val[u->in_first]), u,
                       "fmi2SetReal", t))
                return 0;
        }
        for (int i = 0; i < n_units; ++i)
            if (failed(units[i].api.doStep(units[i].c, t, h, fmi2True), &units[i], "fmi2DoStep", t)) return 0;
        *steps_done = k + 1;
    }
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

int main(int argc, char **argv) {
    static char lib[PATH_MAX + 2 * MAX_NAME], resources[PATH_MAX + 16], uri[3 * PATH_MAX + 64];
    static char out_buffer[1 << 20];
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    FILE *out = stdout;
    int status = 0;
    long steps = 0;
    double t0, t1 = 0, t2 = 0;

    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: fmi2_system SYSTEM_FILE [OUT_CSV]\n");
        return 2;
    }
    if (!read_system(argv[1])) return 2;
    wire();
    if (argc == 3 && !(out = fopen(argv[2], "w"))) {
        fprintf(stderr, "fmi2_system: cannot write %s\n", argv[2]);
        return 2;
    }
    setvbuf(out, out_buffer, _IOFBF, sizeof out_buffer);

    t0 = now();
    for (int i = 0; i < n_units && status == 0; ++i) {
        Unit *u = &units[i];
        snprintf(lib, sizeof lib, "%s/binaries/" PLATFORM "/%s" SHARED_SUFFIX, u->dir, u->id);
        if (!load(&u->api, lib)) {
            status = 2;
            break;
        }
        snprintf(resources, sizeof resources, "%s/resources", u->dir);
        file_uri(uri, sizeof uri, resources);
        u->c = u->api.instantiate(u->name, fmi2CoSimulation, u->guid, uri, &callbacks, fmi2False, fmi2False);
        if (!u->c) {
            fprintf(stderr, "fmi2_system: %s: fmi2Instantiate at t = %.17g returned NULL\n", u->name, t_start);
            status = 1;
        }
    }
    if (status == 0 && !initialise()) status = 1;
    if (status == 0) {
        t1 = now();
        write_header(out);
        if (!run(out, &steps)) status = 1;
        t2 = now();
    }
    for (int i = 0; i < n_units && status == 0; ++i)
        if (failed(units[i].api.terminate(units[i].c), &units[i], "fmi2Terminate", t_stop)) status = 1;
    if (fflush(out) != 0 || (out != stdout && fclose(out) != 0)) {
        fprintf(stderr, "fmi2_system: writing the results failed\n");
        if (status == 0) status = 2;
    }
    if (t2 > 0)
        fprintf(stderr, "seconds: initialisation %.6f, steps %.6f (%ld steps of %d FMUs)\n", t1 - t0, t2 - t1,
                steps, n_units);
    report_process(); /* the FMUs' libraries are still mapped here */
    for (int i = 0; i < n_units; ++i) {
        if (units[i].c) units[i].api.freeInstance(units[i].c);
        if (units[i].api.lib) dlclose(units[i].api.lib);
    }
    return status;
}
