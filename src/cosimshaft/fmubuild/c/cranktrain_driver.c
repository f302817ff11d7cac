/* n RK4 substeps of the crank train in one call; outputs at the end. Three generated
   variants: ct_* (lumped chain and journals), ctb_* (the spinning FE body on its films)
   and ctr_* (the FE body on rigid journals), chosen by p[P_LATERAL] (0, 1, 2); on films
   the FE body's implicit-explicit substep ctb_imex instead where imex is set. Compiled
   with the CasADi code ct_gen.c/.h and the header ct_dims.h by
   cosimshaft.fmubuild.cranktrain_c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "ct_gen.h"
#include "ct_dims.h"   /* NX, P_LATERAL: generated from cosimshaft.physics.crank_train */

#define EXPORT __attribute__((visibility("default")))

static casadi_int *iw_s = 0, *iw_o = 0;
static casadi_real *w_s = 0, *w_o = 0;
/* argument and result pointer slots: an MX function (ctb_imex) uses more than its own
   for the functions it calls */
static const casadi_real **arg_s = 0;
static casadi_real **res_s = 0;

typedef int (*casadi_fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef int (*casadi_work_fn)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);

static casadi_int na_s = 4, nr_s = 1;

static void grow(casadi_work_fn f, casadi_int *ni, casadi_int *nw) {
    casadi_int na = 0, nr = 0, i = 0, w = 0;
    f(&na, &nr, &i, &w);
    if (i > *ni) *ni = i;
    if (w > *nw) *nw = w;
    if (na > na_s) na_s = na;
    if (nr > nr_s) nr_s = nr;
}

static int ensure_work(void) {
    if (w_s) return 0;
    casadi_int ni = 0, nw = 0;
    grow(ct_rk4_work, &ni, &nw);
    grow(ctb_rk4_work, &ni, &nw);
    grow(ctr_rk4_work, &ni, &nw);
    grow(ctb_imex_work, &ni, &nw);
    iw_s = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_s = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    ni = nw = 0;
    grow(ct_out_work, &ni, &nw);
    grow(ctb_out_work, &ni, &nw);
    grow(ctr_out_work, &ni, &nw);
    iw_o = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_o = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    arg_s = (const casadi_real**)calloc(na_s, sizeof(casadi_real*));
    res_s = (casadi_real**)calloc(nr_s, sizeof(casadi_real*));
    return (w_s && w_o && iw_s && iw_o && arg_s && res_s) ? 0 : -1;
}

/* Returns 0 on success, k > 0 when substep k produced a non-finite state (x keeps
   the last finite state), -1 when out of memory. */
EXPORT int ct_step(double *x, const double *u, const double *p, double h, int n, int imex) {
    double xn[NX];
    const casadi_real **arg;
    casadi_real **res;
    if (ensure_work()) return -1;
    arg = arg_s;
    res = res_s;
    casadi_fn rk4 = p[P_LATERAL] == 1.0 ? (imex ? ctb_imex : ctb_rk4) : p[P_LATERAL] == 2.0 ? ctr_rk4 : ct_rk4;
    for (int k = 0; k < n; ++k) {
        arg[0] = x; arg[1] = u; arg[2] = p; arg[3] = &h;
        res[0] = xn;
        rk4(arg, res, iw_s, w_s, 0);
        for (int i = 0; i < NX; ++i)
            if (!isfinite(xn[i])) return k + 1;
        memcpy(x, xn, sizeof(xn));
    }
    return 0;
}

EXPORT int ct_outputs(const double *x, const double *u, const double *p, double *y) {
    const casadi_real **arg;
    casadi_real **res;
    if (ensure_work()) return -1;
    arg = arg_s;
    res = res_s;
    arg[0] = x; arg[1] = u; arg[2] = p;
    res[0] = y;
    casadi_fn out = p[P_LATERAL] == 1.0 ? ctb_out : p[P_LATERAL] == 2.0 ? ctr_out : ct_out;
    out(arg, res, iw_o, w_o, 0);
    return 0;
}
