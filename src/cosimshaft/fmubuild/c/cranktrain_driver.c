/* n RK4 substeps of the crank train in one call; outputs at the end. Two generated
   variants: ct_* (lumped journals) and ctb_* (journals' lateral block, FE shaft), chosen
   by p[P_LATERAL] (1: the FE shaft's 5th journal exists). Compiled with the CasADi code
   ct_gen.c/.h and the header ct_dims.h by cosimshaft.fmubuild.cranktrain_c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "ct_gen.h"
#include "ct_dims.h"   /* NX, P_LATERAL: generated from cosimshaft.physics.crank_train */

#define EXPORT __attribute__((visibility("default")))

static casadi_int *iw_s = 0, *iw_o = 0;
static casadi_real *w_s = 0, *w_o = 0;

static int ensure_work(void) {
    if (w_s) return 0;
    casadi_int na, nr, ni, nw, ni2, nw2;
    ct_rk4_work(&na, &nr, &ni, &nw);
    ctb_rk4_work(&na, &nr, &ni2, &nw2);
    if (ni2 > ni) ni = ni2;
    if (nw2 > nw) nw = nw2;
    iw_s = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_s = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    ct_out_work(&na, &nr, &ni, &nw);
    ctb_out_work(&na, &nr, &ni2, &nw2);
    if (ni2 > ni) ni = ni2;
    if (nw2 > nw) nw = nw2;
    iw_o = (casadi_int*)calloc(ni + 1, sizeof(casadi_int));
    w_o = (casadi_real*)calloc(nw + 1, sizeof(casadi_real));
    return (w_s && w_o && iw_s && iw_o) ? 0 : -1;
}

/* Returns 0 on success, k > 0 when substep k produced a non-finite state (x keeps
   the last finite state), -1 when out of memory. */
EXPORT int ct_step(double *x, const double *u, const double *p, double h, int n) {
    double xn[NX];
    const casadi_real *arg[4];
    casadi_real *res[1];
    if (ensure_work()) return -1;
    int (*rk4)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int) =
        p[P_LATERAL] != 0.0 ? ctb_rk4 : ct_rk4;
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
    const casadi_real *arg[3] = {x, u, p};
    casadi_real *res[1] = {y};
    if (ensure_work()) return -1;
    if (p[P_LATERAL] != 0.0) ctb_out(arg, res, iw_o, w_o, 0);
    else ct_out(arg, res, iw_o, w_o, 0);
    return 0;
}
