/* stiff.c: what the spectrum of the model's Jacobian says about the step.
 * The extreme eigenvalues come from a few Arnoldi steps on Jacobian-vector
 * products (finite differences of the state rate, supplied by the caller),
 * so the cost is a few evaluations of the model whatever its size.  From
 * them: the largest step at which Dormand-Prince 5(4) is stable, and
 * whether the configuration is stiff (a strongly damped mode far faster than
 * the run's time scale), which calls for BDF.
 * SPDX-License-Identifier: MIT */
#include "stiff.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Dormand-Prince 5(4)'s stability function (the fifth-order solution):
 * R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 + z⁵/120 + z⁶/600. */
static double dp5_abs(double re, double im)
{
    static const double c[] = { 1, 1, 1.0 / 2, 1.0 / 6, 1.0 / 24, 1.0 / 120, 1.0 / 600 };
    double pr = 0, pi = 0;    /* Horner in complex arithmetic */
    for (int k = 6; k >= 0; k--) {
        double r = pr * re - pi * im + c[k], i = pr * im + pi * re;
        pr = r;
        pi = i;
    }
    return hypot(pr, pi);
}

/* The distance from 0 to the edge of the stability region along the ray
 * at angle theta (pi/2 .. pi): scanned, then bisected. */
static double dp5_radius(double theta)
{
    double c = cos(theta), s = sin(theta), r = 0, dr = 0.01;
    while (r < 10 && dp5_abs((r + dr) * c, (r + dr) * s) <= 1 + 1e-12)
        r += dr;
    double lo = r, hi = r + dr;
    for (int k = 0; k < 40; k++) {
        double mid = 0.5 * (lo + hi);
        if (dp5_abs(mid * c, mid * s) <= 1 + 1e-12)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

enum { NANG = 64 };

static double radius_at(double theta)
{
    static double tab[NANG + 1];
    static int ready;
    if (!ready) {
        for (int k = 0; k <= NANG; k++)
            tab[k] = dp5_radius(M_PI / 2 + M_PI / 2 * k / NANG);
        ready = 1;
    }
    double f = (theta - M_PI / 2) / (M_PI / 2) * NANG;
    if (f <= 0)
        return tab[0];
    if (f >= NANG)
        return tab[NANG];
    int k = (int)f;
    return tab[k] + (f - k) * (tab[k + 1] - tab[k]);
}

/* Ritz values of J from k Arnoldi steps started at v0; re/im get them
 * (returns how many).  Jv(v, out, ctx) computes J v. */
static int ritz(int n, int k, void (*Jv)(const double *, double *, void *), void *ctx, double *re, double *im,
                double *vecs /* n x k: real parts of the Ritz vectors */)
{
    double *V = calloc((size_t)(k + 1) * n, sizeof *V), *H = calloc((size_t)(k + 1) * k, sizeof *H);
    double *w = calloc((size_t)n, sizeof *w);
    int m = 0;
    if (!V || !H || !w)
        goto done;
    /* a fixed, spread start vector: every state takes part */
    double nv = 0;
    for (int i = 0; i < n; i++) {
        V[i] = 1.0 + 0.5 * sin(1.0 + 7.3 * i);
        nv += V[i] * V[i];
    }
    for (int i = 0; i < n; i++)
        V[i] /= sqrt(nv);
    for (m = 0; m < k; m++) {
        Jv(V + (size_t)m * n, w, ctx);
        for (int pass = 0; pass < 2; pass++)       /* Gram-Schmidt, twice */
            for (int j = 0; j <= m; j++) {
                double h = 0;
                for (int i = 0; i < n; i++)
                    h += w[i] * V[(size_t)j * n + i];
                H[(size_t)j * k + m] += h;
                for (int i = 0; i < n; i++)
                    w[i] -= h * V[(size_t)j * n + i];
            }
        double hn = 0;
        for (int i = 0; i < n; i++)
            hn += w[i] * w[i];
        hn = sqrt(hn);
        if (m + 1 < k)
            H[(size_t)(m + 1) * k + m] = hn;
        if (hn <= 1e-12 * (1 + fabs(H[(size_t)m * k + m]))) {   /* an invariant subspace: exact */
            m++;
            break;
        }
        for (int i = 0; i < n; i++)
            V[(size_t)(m + 1) * n + i] = w[i] / hn;
    }
    if (m > 0) {
        double *Hm = calloc((size_t)m * m, sizeof *Hm), *Y = calloc((size_t)m * m, sizeof *Y), vl;
        if (!Hm || !Y) {
            free(Hm);
            free(Y);
            m = 0;
            goto done;
        }
        for (int i = 0; i < m; i++)
            for (int j = 0; j < m; j++)
                Hm[(size_t)i * m + j] = H[(size_t)i * k + j];
        if (LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'V', m, Hm, m, re, im, &vl, 1, Y, m) != 0)
            m = 0;
        /* Ritz vectors V y (for a complex pair, its real part: enough to see
         * which states the mode moves) */
        for (int i = 0; i < n; i++)
            for (int j = 0; j < m; j++) {
                double v = 0;
                for (int a = 0; a < m; a++)
                    v += V[(size_t)a * n + i] * Y[(size_t)a * m + j];
                vecs[(size_t)i * k + j] = v;
            }
        free(Hm);
        free(Y);
    }
done:
    free(V);
    free(H);
    free(w);
    return m;
}

void stiff_analyse(int n, void (*Jv)(const double *, double *, void *), void *ctx, double tscale,
                   Spectrum *sp)
{
    memset(sp, 0, sizeof *sp);
    sp->hstab = INFINITY;
    if (n <= 0)
        return;
    int k = n < STIFF_KRYLOV ? n : STIFF_KRYLOV;
    double re[STIFF_KRYLOV], im[STIFF_KRYLOV];
    double *vecs = calloc((size_t)n * k, sizeof *vecs);
    if (!vecs)
        return;
    int m = ritz(n, k, Jv, ctx, re, im, vecs), lim = -1;
    double worst = 0;   /* the largest |lambda| / r(theta) */
    for (int j = 0; j < m; j++) {
        double a = hypot(re[j], im[j]);
        sp->rho = fmax(sp->rho, a);
        if (a == 0 || re[j] > 1e-9 * a)      /* growing modes are the system's own */
            continue;
        double th = atan2(fabs(im[j]), re[j]), q = a / radius_at(th);
        if (q > worst) {
            worst = q;
            sp->lim_re = re[j];
            sp->lim_im = im[j];
            lim = j;
        }
    }
    sp->lim_state = -1;
    double big = 0;
    for (int i = 0; lim >= 0 && i < n; i++)
        if (fabs(vecs[(size_t)i * k + lim]) > big) {
            big = fabs(vecs[(size_t)i * k + lim]);
            sp->lim_state = i;
        }
    free(vecs);
    if (worst > 0)
        sp->hstab = STIFF_SAFETY / worst;
    /* stiff: the mode that limits the step is strongly damped and decays
     * far within the run's time scale, so an implicit method may step over
     * it where the explicit one cannot */
    double a = hypot(sp->lim_re, sp->lim_im);
    sp->stiff = worst > 0 && -sp->lim_re >= 0.7 * a && tscale > STIFF_RATIO * sp->hstab;
}
