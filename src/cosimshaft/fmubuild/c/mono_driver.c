/* n_rec records of n_sub RK4 steps of the monolithic reference model (one call, no
   Python loop). Compiled with the CasADi code mono_gen.c/.h (mono_rk4, mono_out) and the
   header mono_dims.h by cosimshaft.reference.compiled. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "mono_gen.h"
#include "mono_dims.h"   /* NX, NY: generated from the model */

#define EXPORT __attribute__((visibility("default")))

/* MX functions with calls need arg/res arrays of sz_arg/sz_res entries (scratch) */
static const casadi_real **arg_s = 0, **arg_o = 0;
static casadi_real **res_s = 0, **res_o = 0;
static casadi_int *iw_s = 0, *iw_o = 0;
static casadi_real *w_s = 0, *w_o = 0;

static int ensure_work(void) {
    if (w_s) return 0;
    casadi_int na, nr, ni, nw;
    mono_rk4_work(&na, &nr, &ni, &nw);
    arg_s = (const casadi_real**)calloc(na + 3, sizeof(casadi_real*));
    res_s = (casadi_real**)calloc(nr + 1, sizeof(casadi_real*));
    iw_s = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_s = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    mono_out_work(&na, &nr, &ni, &nw);
    arg_o = (const casadi_real**)calloc(na + 2, sizeof(casadi_real*));
    res_o = (casadi_real**)calloc(nr + 2, sizeof(casadi_real*));
    iw_o = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_o = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    return (w_s && w_o && iw_s && iw_o && arg_s && res_s && arg_o && res_o) ? 0 : -1;
}

EXPORT int mono_outputs(const double *x, const double *p, double *y, double *pen) {
    if (ensure_work()) return -1;
    arg_o[0] = x; arg_o[1] = p;
    res_o[0] = y; res_o[1] = pen;
    mono_out(arg_o, res_o, iw_o, w_o, 0);
    return 0;
}

/* Returns 0, or 1 + the index of the step that made the state non-finite (x keeps the
   last finite state, records up to there are written), -1 when out of memory. */
EXPORT int mono_run(double *x, const double *p, double h, int n_sub, int n_rec, double *y,
                    double *pen_max) {
    double xn[NX], pen;
    if (ensure_work()) return -1;
    *pen_max = 0.0;
    for (int r = 0; r < n_rec; ++r) {
        for (int k = 0; k < n_sub; ++k) {
            arg_s[0] = x; arg_s[1] = p; arg_s[2] = &h;
            res_s[0] = xn;
            mono_rk4(arg_s, res_s, iw_s, w_s, 0);
            for (int i = 0; i < NX; ++i)
                if (!isfinite(xn[i])) return r * n_sub + k + 1;
            memcpy(x, xn, sizeof(xn));
        }
        mono_outputs(x, p, y + (long)r * NY, &pen);
        if (pen > *pen_max) *pen_max = pen;
    }
    return 0;
}
