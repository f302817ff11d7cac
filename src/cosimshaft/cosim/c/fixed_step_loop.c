/* The fixed-step master's hot loop in C (cosimshaft.cosim.compiled_loop): Jacobi or
 * Gauss-Seidel communication steps over FMUs that fmpy loaded, calling their
 * fmi2SetReal / fmi2DoStep / fmi2GetReal directly, inputs gathered from the global output
 * vector Y (optionally extrapolated linearly, the mid-step value), the rows recorded into
 * the result's arrays. The same arithmetic, in the same order, as Master.do_step and
 * Master._gather: the records are bit-identical to the Python loop's.
 *
 * It runs a chunk of steps and returns; Python keeps everything else (errors and their
 * messages, Ctrl-C between chunks, progress, retries). */
#define _POSIX_C_SOURCE 200809L /* clock_gettime under -std=c99 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#ifdef _WIN32
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

typedef unsigned int vr_t;
typedef int (*set_fn)(void *, const vr_t *, size_t, const double *);
typedef int (*step_fn)(void *, double, double, int);
typedef int (*get_fn)(void *, const vr_t *, size_t, double *);

typedef struct {
    void *component;
    set_fn set;
    step_fn step;
    get_fn get;
    int64_t n_in, any_extrap;
    const vr_t *in_vr;
    const int64_t *in_src;           /* indices into Y */
    const uint8_t *in_extrap, *in_fresh;
    double *in_buf;
    int64_t n_out, out_offset;
    const vr_t *out_vr;
    double seconds;                  /* inside the three calls */
} cs_unit;

typedef struct {
    int64_t n_units, gauss_seidel, have_prev, n_y;
    cs_unit *units;                  /* in stepping order */
    double *Y, *Y_prev, *Y_start;
    double *rec_time, *rec_data;     /* the result's arrays: rows x n_y */
    int64_t rec_capacity, rec_n;
    /* what stopped the chunk */
    int64_t fail_unit, fail_call, fail_status, fail_index;
} cs_loop;

enum { DONE = 0, CALL_FAILED = 1, NOT_FINITE = 2, RECORD_FULL = 3 };
enum { CALL_SET = 0, CALL_STEP = 1, CALL_GET = 2 };

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Master._gather */
static void gather(const cs_loop *L, cs_unit *u) {
    int any_fresh = 0;
    for (int64_t j = 0; j < u->n_in && L->gauss_seidel; ++j) any_fresh |= u->in_fresh[j];
    for (int64_t i = 0; i < u->n_in; ++i) {
        int64_t s = u->in_src[i];
        double y = L->Y[s];
        if (u->any_extrap && u->in_extrap[i]) {
            if (L->gauss_seidel && any_fresh) {
                double ys = L->Y_start[s], yp = L->have_prev ? L->Y_prev[s] : ys;
                y = u->in_fresh[i] ? 0.5 * (y + ys) : 1.5 * y - 0.5 * yp;
            } else if (L->have_prev) {
                y = 1.5 * y - 0.5 * L->Y_prev[s];
            }
        }
        u->in_buf[i] = y;
    }
}

/* Master._push_and_step: 0, or the failing call with its status */
static int push_and_step(cs_loop *L, cs_unit *u, double t, double h, int64_t index) {
    double t0 = now();
    int st;
    if (u->n_in && (st = u->set(u->component, u->in_vr, (size_t)u->n_in, u->in_buf)) > 1) {
        L->fail_call = CALL_SET;
    } else if ((st = u->step(u->component, t, h, 1)) > 1) {
        L->fail_call = CALL_STEP;
    } else if (u->n_out && (st = u->get(u->component, u->out_vr, (size_t)u->n_out, L->Y + u->out_offset)) > 1) {
        L->fail_call = CALL_GET;
    } else {
        u->seconds += now() - t0;
        return 0;
    }
    L->fail_unit = index;
    L->fail_status = st;
    return 1;
}

/* Master.do_step */
static int do_step(cs_loop *L, double t, double h) {
    memcpy(L->Y_start, L->Y, sizeof(double) * (size_t)L->n_y);
    if (!L->gauss_seidel)
        for (int64_t k = 0; k < L->n_units; ++k) gather(L, &L->units[k]);
    for (int64_t k = 0; k < L->n_units; ++k) {
        if (L->gauss_seidel) gather(L, &L->units[k]);
        if (push_and_step(L, &L->units[k], t, h, k)) return CALL_FAILED;
    }
    for (int64_t i = 0; i < L->n_y; ++i)
        if (!isfinite(L->Y[i])) { L->fail_index = i; return NOT_FINITE; }
    memcpy(L->Y_prev, L->Y_start, sizeof(double) * (size_t)L->n_y);
    L->have_prev = 1;
    return DONE;
}

/* Steps k = k0 ... k_end - 1 from t_k = t_start + k h, recording after step k when
 * (k + 1) % rec_every == 0. *k_done: the steps completed. Returns DONE, CALL_FAILED,
 * NOT_FINITE (step k_done failed) or RECORD_FULL (before a step whose row has no room). */
EXPORT int cs_run(cs_loop *L, int64_t k0, int64_t k_end, double t_start, double h, int64_t rec_every,
                  int64_t *k_done) {
    for (int64_t k = k0; k < k_end; ++k) {
        int rc;
        int records = (k + 1) % rec_every == 0;
        *k_done = k;
        if (records && L->rec_n >= L->rec_capacity) return RECORD_FULL;
        if ((rc = do_step(L, t_start + (double)k * h, h)) != DONE) return rc;
        if (records) {
            L->rec_time[L->rec_n] = t_start + (double)(k + 1) * h;
            memcpy(L->rec_data + L->rec_n * L->n_y, L->Y, sizeof(double) * (size_t)L->n_y);
            ++L->rec_n;
        }
    }
    *k_done = k_end;
    return DONE;
}

EXPORT int64_t cs_sizeof_unit(void) { return (int64_t)sizeof(cs_unit); }
EXPORT int64_t cs_sizeof_loop(void) { return (int64_t)sizeof(cs_loop); }
