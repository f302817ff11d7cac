/* CrankTrain: the model's own C over the generated functions (see model.py).
 *
 * CrankTrain_prepare (model data, when initialisation ends): the stepper's parameter
 * vector and the eigenvalue bounds of the substep rule, D = [pv, lambda_torsion,
 * lambda_contacts, lambda_rub] [1/s]; lambda_torsion = sqrt of the largest eigenvalue of
 * K v = lambda M v (Cholesky, then cyclic Jacobi on L^-1 K L^-T).
 *
 * CrankTrain_step (fmi2DoStep): the substep count of CrankTrain._plan (h lambda_max <= 1,
 * the FE body's bound divided by CT_FE_H_LAMBDA, and h <= max_substep, at most
 * CT_MAX_SUBSTEPS), the RK4 substeps of the variant the parameter vector selects (the FE
 * body on films: or the implicit-explicit ones, ctb_imex, by fe_stepper and the bound
 * without the films' damping over CT_IMEX_H_LAMBDA), the blow-up guard. A failed step
 * leaves the state as it was:
 * status -k (fmi2Discard) for a state that became non-finite or a pin beyond
 * blowup_factor times its clearance, +k (fmi2Error) for a step that needs too many
 * substeps.
 *
 * CT_NO_FE (a layout other than the default geometry's): the FE body's functions (ctb_*,
 * ctr_*, CrankTrain_body) are not generated; the lumped variant is the only one (the
 * parameter rules refuse shaft_model = fe). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_params.h"

#define N_ARG 16

#ifdef CT_NO_FE
#define GROW_FE() ((void)0)
#else
#define GROW_FE()                                   \
    do {                                            \
        grow(ctb_rk4_work, &na, &nr, &ni, &nw);     \
        grow(ctr_rk4_work, &na, &nr, &ni, &nw);     \
        grow(ctb_imex_work, &na, &nr, &ni, &nw);    \
        grow(ctb_out_work, &na, &nr, &ni, &nw);     \
        grow(ctr_out_work, &na, &nr, &ni, &nw);     \
        grow(CrankTrain_body_work, &na, &nr, &ni, &nw); \
    } while (0)
#endif
#define NL CT_N_LAT
#define NT CT_N_TORSION

typedef int (*casadi_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
typedef int (*casadi_work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

static void grow(casadi_work_fn f, casadi_int *na, casadi_int *nr, casadi_int *ni, casadi_int *nw) {
    casadi_int a = 0, r = 0, i = 0, w = 0;
    f(&a, &r, &i, &w);
    if (a > *na) *na = a;
    if (r > *nr) *nr = r;
    if (i > *ni) *ni = i;
    if (w > *nw) *nw = w;
}

/* ---- preparation ----------------------------------------------------------------------- */
/* Largest lambda of K v = lambda M v (M symmetric positive definite, both n x n, row-major;
 * overwritten), -1 when M is not positive definite. */
static double largest_eigenvalue(double *M, double *K, int n) {
    /* M = L L^T in the lower triangle of M */
    for (int j = 0; j < n; ++j) {
        double d = M[j * n + j];
        for (int k = 0; k < j; ++k) d -= M[j * n + k] * M[j * n + k];
        if (!(d > 0)) return -1.0;
        M[j * n + j] = sqrt(d);
        for (int i = j + 1; i < n; ++i) {
            double s = M[i * n + j];
            for (int k = 0; k < j; ++k) s -= M[i * n + k] * M[j * n + k];
            M[i * n + j] = s / M[j * n + j];
        }
    }
    /* K <- L^-1 K L^-T: solve L X = K (columns), then L Y = X^T */
    for (int pass = 0; pass < 2; ++pass) {
        for (int c = 0; c < n; ++c)
            for (int i = 0; i < n; ++i) {
                double s = K[i * n + c];
                for (int k = 0; k < i; ++k) s -= M[i * n + k] * K[k * n + c];
                K[i * n + c] = s / M[i * n + i];
            }
        for (int i = 0; i < n; ++i) /* transpose */
            for (int j = i + 1; j < n; ++j) {
                double t = K[i * n + j];
                K[i * n + j] = K[j * n + i];
                K[j * n + i] = t;
            }
    }
    /* cyclic Jacobi rotations until the off-diagonal part is negligible */
    for (int sweep = 0; sweep < 100; ++sweep) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                if (i == j) diag += K[i * n + i] * K[i * n + i];
                else off += K[i * n + j] * K[i * n + j];
            }
        if (!(off > 1e-30 * diag)) break;
        for (int p = 0; p < n; ++p)
            for (int q = p + 1; q < n; ++q) {
                double apq = K[p * n + q], theta, t, c, s;
                if (apq == 0.0) continue;
                theta = (K[q * n + q] - K[p * n + p]) / (2.0 * apq);
                t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                c = 1.0 / sqrt(t * t + 1.0);
                s = t * c;
                for (int k = 0; k < n; ++k) { /* rows p, q */
                    double kp = K[p * n + k], kq = K[q * n + k];
                    K[p * n + k] = c * kp - s * kq;
                    K[q * n + k] = s * kp + c * kq;
                }
                for (int k = 0; k < n; ++k) { /* columns p, q */
                    double kp = K[k * n + p], kq = K[k * n + q];
                    K[k * n + p] = c * kp - s * kq;
                    K[k * n + q] = s * kp + c * kq;
                }
            }
    }
    {
        double top = K[0];
        for (int i = 1; i < n; ++i) top = fmax(top, K[i * n + i]);
        return top;
    }
}

int CrankTrain_prepare(const double *P, const char *const *strings, const char *resource_dir, double *D,
                       char *err, size_t n_err) {
    casadi_int na = 1, nr = 6, ni = 1, nw = 1;
    const casadi_real **arg;
    casadi_real **res, *w, lam[2], status = 0.0, *M, *K;
    casadi_int *iw;
    double top;
    (void)strings; (void)resource_dir;
    grow(CrankTrain_pvec_work, &na, &nr, &ni, &nw);
    w = (casadi_real *)malloc(sizeof(casadi_real) * (size_t)(nw + 2 * NT * NT));
    iw = (casadi_int *)malloc(sizeof(casadi_int) * (size_t)(ni + 1));
    arg = (const casadi_real **)calloc((size_t)na, sizeof(casadi_real *));
    res = (casadi_real **)calloc((size_t)nr, sizeof(casadi_real *));
    if (!w || !iw || !arg || !res) {
        free(w); free(iw); free(arg); free(res);
        snprintf(err, n_err, "out of memory");
        return 1;
    }
    M = w + nw;
    K = M + NT * NT;
    arg[0] = P;
    res[0] = D; res[1] = M; res[2] = K; res[3] = lam; res[4] = lam + 1; res[5] = &status;
    CrankTrain_pvec(arg, res, iw, w, 0);
    D[CT_D_LAM + 1] = lam[0];
    D[CT_D_LAM + 2] = lam[1];
    /* a violated parameter rule: initialisation reports it (the matrices may be meaningless) */
    top = status == 0.0 ? largest_eigenvalue(M, K, NT) : 0.0;
    free(w); free(iw); free(arg); free(res);
    if (top < 0) {
        snprintf(err, n_err, "the torsional chain's mass matrix is not positive definite (J_hub_motor, "
                 "J_hub_crank, J_throw_i, m_rec_i, m_rot_i)");
        return 1;
    }
    D[CT_D_LAM] = sqrt(top);
    return 0;
}

/* ---- the step -------------------------------------------------------------------------- */
typedef struct {
    casadi_int *iw;
    casadi_real *w;  /* the generated functions' work */
    double *x, *xn, *u, *y, *S0, *S1, *S2, *T; /* scratch (S0, S1, S2, T: NL x NL) */
} Work;

static casadi_int casadi_w_size(void) {
    casadi_int na = 0, nr = 0, ni = 0, nw = 0;
    grow(ct_rk4_work, &na, &nr, &ni, &nw);
    grow(ct_out_work, &na, &nr, &ni, &nw);
    GROW_FE();
    return nw;
}

#define N_SCRATCH (2 * CT_NX + CT_NU + CT_NY + 4 * NL * NL)

int CrankTrain_step_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
    casadi_int na = 6, nr = 4, ni = 0, nw = 0;
    grow(ct_rk4_work, &na, &nr, &ni, &nw);
    grow(ct_out_work, &na, &nr, &ni, &nw);
    GROW_FE();
    if (na > N_ARG || nr > N_ARG) return 1; /* cannot happen for these functions; see call() */
    if (sz_arg) *sz_arg = na;
    if (sz_res) *sz_res = nr;
    if (sz_iw) *sz_iw = ni;
    if (sz_w) *sz_w = nw + N_SCRATCH;
    return 0;
}

/* the generated functions called here are SX or flat MX functions: at most N_ARG
 * argument and result slots (checked in CrankTrain_step_work) */
static void call(casadi_fn f, const casadi_real *a0, const casadi_real *a1, const casadi_real *a2,
                 const casadi_real *a3, casadi_real *r0, casadi_real *r1, Work *wk) {
    const casadi_real *arg[N_ARG] = {a0, a1, a2, a3};
    casadi_real *res[N_ARG] = {r0, r1};
    f(arg, res, wk->iw, wk->w, 0);
}

/* the largest eigenvalue of the symmetric NL x NL matrix S (overwritten) */
static double symmetric_top(double *S, Work *wk) {
    for (int k = 0; k < NL * NL; ++k) wk->T[k] = (k % (NL + 1)) == 0 ? 1.0 : 0.0;
    return largest_eigenvalue(wk->T, S, NL);
}

/* The FE body's bound on |lambda| on the films of u (physics.crank_train.body_lambda):
 * c/2 + sqrt(c^2/4 + k), k = k0 + top(S_K), c = c0 + top(S_C); *no_film_damping: the
 * same with S_C of the rub alone (the implicit-explicit substep's explicit part). */
static double fe_body_lambda(const double *pv, const double *u, Work *wk, double *no_film_damping) {
#ifdef CT_NO_FE
    (void)pv; (void)u; (void)wk;
    *no_film_damping = 0.0;
    return 0.0;
#else
    const casadi_real *arg[N_ARG] = {pv, u};
    double k0, c0, k, c, c_rub;
    casadi_real *res[N_ARG] = {wk->S0, wk->S1, &k0, &c0, wk->S2};
    CrankTrain_body(arg, res, wk->iw, wk->w, 0);
    k = k0 + symmetric_top(wk->S0, wk);
    c = c0 + symmetric_top(wk->S1, wk);
    c_rub = c0 + symmetric_top(wk->S2, wk);
    *no_film_damping = 0.5 * c_rub + sqrt(0.25 * c_rub * c_rub + k);
    return 0.5 * c + sqrt(0.25 * c * c + k);
#endif
}

/* the film's lambda over the lumped journals: 2 sqrt(|K|max / m) + 2 |C|max / m */
static double film_lambda(const double *pv, const double *u) {
    double lam = 0.0;
    for (int j = 0; j < CT_N_JOURNALS; ++j) {
        const double *b = u + 2 + CT_N_THROWS + CT_N_PORTS * j;
        double Kn = 0.0, Cn = 0.0, inv = 1.0 / pv[CT_P_M_JOURNAL + j], l;
        for (int k = 2; k < 6; ++k) Kn = fmax(Kn, fabs(b[k]));
        for (int k = 6; k < 10; ++k) Cn = fmax(Cn, fabs(b[k]));
        l = 2.0 * sqrt(Kn * inv) + 2.0 * Cn * inv;
        lam = j == 0 ? l : (l > lam || isnan(l) ? l : lam);
    }
    return lam;
}

/* The substeps h <= max_substep and h lambda <= 1 ask over lam[0..n_terms), unrounded
 * (CrankTrain._count); *driver: the message of the largest lambda. */
static void count(const double *P, const double *lam, const int *drivers, int n_terms, double dt,
                  double *n_acc, double *n_stab, int *driver) {
    double best = -1.0;
    int k_best = 0;
    for (int k = 0; k < n_terms; ++k) { /* the first largest; not finite counts as infinite */
        double key = isfinite(lam[k]) ? lam[k] : INFINITY;
        if (key > best) { best = key; k_best = k; }
    }
    /* (1 - 1e-9): a host's dt a few ulp above a multiple of max_substep (an integer-
     * nanosecond clock) must not add a substep */
    *n_acc = dt / P[P_max_substep] * (1 - 1e-9);
    *n_stab = dt * lam[k_best] / 1.0;
    *driver = drivers[k_best];
}

/* the substeps a count asks, for comparing two (not finite: infinite) */
static double needed(double n_acc, double n_stab) {
    double n = 1.0;
    n = fmax(n, isfinite(n_acc) ? ceil(n_acc) : INFINITY);
    n = fmax(n, isfinite(n_stab) ? ceil(n_stab) : INFINITY);
    return n;
}

/* The substeps for a step dt (CrankTrain._plan): 0 with *n and *imex, or a message number. */
static int substep_count(const double *P, const double *D, const double *u, double dt, int fe, int film,
                         const double *fe_lambda, long *n, int *imex) {
    double lam[4], n_acc, n_stab;
    int drivers[4], n_terms = 2, driver;
    lam[0] = D[CT_D_LAM]; drivers[0] = CT_MSG_TORSION;
    lam[1] = D[CT_D_LAM + 1]; drivers[1] = CT_MSG_CONTACTS;
    *imex = 0;
    if (fe) {
        lam[2] = fe_lambda[0] / CT_FE_H_LAMBDA; drivers[2] = CT_MSG_FE_LATERAL; n_terms = 3;
    } else if (film) {
        lam[2] = film_lambda(D, u); drivers[2] = CT_MSG_FILM;
        lam[3] = D[CT_D_LAM + 2]; drivers[3] = CT_MSG_RUB;
        n_terms = 4;
    }
    count(P, lam, drivers, n_terms, dt, &n_acc, &n_stab, &driver);
    if (fe && film && P[P_fe_stepper] != CT_STEPPER_RK4) {
        double ie_acc, ie_stab;
        int ie_driver;
        lam[2] = fe_lambda[1] / CT_IMEX_H_LAMBDA; drivers[2] = CT_MSG_FE_IMEX;
        count(P, lam, drivers, n_terms, dt, &ie_acc, &ie_stab, &ie_driver);
        if (P[P_fe_stepper] == CT_STEPPER_IMEX || needed(ie_acc, ie_stab) * CT_IMEX_COST < needed(n_acc, n_stab)) {
            n_acc = ie_acc; n_stab = ie_stab; driver = ie_driver;
            *imex = 1;
        }
    }
    if (!(n_acc <= CT_MAX_SUBSTEPS)) return CT_MSG_ACCURACY;
    if (!(n_stab <= CT_MAX_SUBSTEPS)) return driver;
    *n = 1;
    if ((long)ceil(n_acc) > *n) *n = (long)ceil(n_acc);
    if ((long)ceil(n_stab) > *n) *n = (long)ceil(n_stab);
    return 0;
}

int CrankTrain_step(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem) {
    const double *P = arg[0], *S = arg[1], *U = arg[2], dt = *arg[4], *D = arg[5], *pv = D;
    double *S_next = res[0], *status = res[1];
    int fe = P[P_shaft_model] == CT_FE, film = P[P_journal_support] == CT_FILM, st, imex = 0;
    long n = 0;
    double fe_lambda[2] = {0.0, 0.0};
    Work wk;
    int variant = (int)pv[CT_P_LATERAL];  /* 0 lumped, 1 the FE body on films, 2 on rigid journals */
#ifdef CT_NO_FE
    casadi_fn rk4 = ct_rk4, out = ct_out;  /* variant is 0: the parameter rules refuse fe */
    (void)variant;
#else
    casadi_fn rk4 = variant == 1 ? ctb_rk4 : variant == 2 ? ctr_rk4 : ct_rk4;
    casadi_fn out = variant == 1 ? ctb_out : variant == 2 ? ctr_out : ct_out;
#endif
    (void)mem;
    wk.iw = iw;
    wk.w = w;
    wk.x = w + casadi_w_size();
    wk.xn = wk.x + CT_NX;
    wk.u = wk.xn + CT_NX;
    wk.y = wk.u + CT_NU;
    wk.S0 = wk.y + CT_NY;
    wk.S1 = wk.S0 + NL * NL;
    wk.S2 = wk.S1 + NL * NL;
    wk.T = wk.S2 + NL * NL;
    *status = 0.0;
    memcpy(S_next, S, sizeof(double) * CT_N_STATE);
    /* u: the inputs, the journals' states at the step's start (the film's reference; fe: in
     * the body's frame, with the frame's angle and speed), the pistons' positions there (the
     * gas-force slope's) */
    memcpy(wk.u, U, sizeof(double) * CT_N_FILM_U);
    for (int j = 0; j < CT_N_JOURNALS; ++j) {
        double *ref = wk.u + CT_N_FILM_U + 4 * j;
        ref[0] = S[CT_JB + 2 * j];
        ref[1] = S[CT_JB + 2 * j + 1];
        ref[2] = S[CT_JB + 2 * CT_N_JOURNALS + 2 * j];
        ref[3] = S[CT_JB + 2 * CT_N_JOURNALS + 2 * j + 1];
    }
    wk.u[CT_U_FRAME] = S[CT_X_FRAME];
    wk.u[CT_U_FRAME + 1] = S[CT_X_FRAME_SPEED];
    memcpy(wk.u + CT_U_SLOPE, U + CT_N_FILM_U, sizeof(double) * CT_N_THROWS);
    memcpy(wk.u + CT_U_XREF, S + CT_S_XREF, sizeof(double) * CT_N_THROWS);
    if (fe) fe_lambda[0] = fe_body_lambda(pv, wk.u, &wk, fe_lambda + 1);
    st = substep_count(P, D, wk.u, dt, fe, film, fe_lambda, &n, &imex);
    if (st) { *status = st; return 0; }
#ifndef CT_NO_FE
    if (imex && variant == 1) rk4 = ctb_imex;
#endif
    memcpy(wk.x, S, sizeof(double) * CT_NX);
    wk.x[CT_IDX_TAU] = 0.0;
    {
        double h = dt / (double)n;
        for (long k = 0; k < n; ++k) {
            call(rk4, wk.x, wk.u, pv, &h, wk.xn, 0, &wk);
            for (int i = 0; i < CT_NX; ++i)
                if (!isfinite(wk.xn[i])) { *status = -CT_MSG_NONFINITE; return 0; }
            memcpy(wk.x, wk.xn, sizeof(double) * CT_NX);
        }
    }
    call(out, wk.x, wk.u, pv, 0, wk.y, 0, &wk);
    if (wk.y[CT_NY - 1] > P[P_blowup_factor]) { *status = -CT_MSG_BLOWUP; return 0; }
    memcpy(S_next, wk.x, sizeof(double) * CT_NX);
    memcpy(S_next + CT_S_U, wk.u, sizeof(double) * CT_NU);
    memcpy(S_next + CT_S_XREF, wk.y + CT_OUT_X, sizeof(double) * CT_N_THROWS);
    S_next[CT_S_NSUB] = (double)n;
    S_next[CT_S_IMEX] = (double)imex;
    return 0;
}
