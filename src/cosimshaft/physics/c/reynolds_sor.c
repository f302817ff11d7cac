/* The Reynolds equation's projected SOR kernel (cosimshaft.physics.reynolds_sor), compiled
 * on first use with -O3 through cosimshaft.cbuild.cache and called through ctypes. */
#include <math.h>
#include <stddef.h>
/* Projected SOR for the Reynolds equation on a periodic-in-theta grid.
 * P[j*m + i], i = 0..m-1 periodic, j = 0..n1-1; rows 0 and n1-1 are held (P = 0).
 * A, B, Cz, Einv per circumferential index i; F per node; act: optional node mask
 * (nodes with act == 0 are held); clamp: project on P >= 0.
 * Returns the number of sweeps (negative: not converged); *res = sum|dP|/sum|P|. */
int reynolds_sor(int m, int n1, const double *A, const double *B, const double *Cz,
                 const double *Einv, const double *F, const unsigned char *act, int clamp,
                 double w, double tol, int max_iter, double *P, double *res)
{
    for (int it = 1; it <= max_iter; ++it) {
        double dsum = 0.0, psum = 0.0;
        for (int j = 1; j < n1 - 1; ++j) {
            double *row = P + (size_t)j * m;
            const double *up = row + m, *dn = row - m, *f = F + (size_t)j * m;
            const unsigned char *a = act ? act + (size_t)j * m : NULL;
            for (int i = 0; i < m; ++i) {
                if (a && !a[i]) continue;
                int ip = i + 1 == m ? 0 : i + 1, im = i == 0 ? m - 1 : i - 1;
                double gs = (A[i] * row[ip] + B[i] * row[im] + Cz[i] * (up[i] + dn[i]) - f[i]) * Einv[i];
                double pn = row[i] + w * (gs - row[i]);
                if (clamp && pn < 0.0) pn = 0.0;
                dsum += fabs(pn - row[i]);
                psum += fabs(pn);
                row[i] = pn;
            }
        }
        *res = psum > 0.0 ? dsum / psum : dsum;
        if (psum > 0.0 ? dsum <= tol * psum : dsum == 0.0) return it;
    }
    return -max_iter;
}
