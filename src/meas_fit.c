/* meas_fit.c: the main frequencies of a trace (meas_fft, meas_freq in
 * measure.h), right on short windows too.
 *
 * The model is a line plus K sinusoids over the window [t0, t1],
 *   y(u) = c0 + c1 u + sum_q a_q cos(th_q u) + b_q sin(th_q u),
 * u = 2 (t - tmid) / T in [-1, 1], so a component of f Hz has th = pi f T.
 * Components are found one at a time: the largest peak of the Hann-windowed
 * spectrum of what the model does not yet explain (a uniform resampling of
 * the trace), refined between bins, is scanned over +-1.5 bins for the best
 * least-squares fit to the samples (on a window of 1.5 periods the
 * spectrum's peak lies up to a bin off), then fitted by Gauss-Newton.  A
 * final Gauss-Newton fit of the line and the largest components together
 * makes the result exact for a line plus sinusoids: the fit is to the
 * samples themselves (trapezoid-weighted, at most NFIT of them), not to the
 * spectrum.  Least squares by LAPACK's QR (dgels), spectra by FFTW.
 * SPDX-License-Identifier: MIT */
#include <fftw3.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "measure.h"

enum {
    KJOINT = 8,            /* components refined together at the end          */
    NFIT = 1 << 16,        /* samples fitted, at most (evenly chosen)          */
    NSCAN = 25,            /* scan points over +-1.5 bins                      */
};

typedef struct Comp { double a, b, th; } Comp;    /* a cos(th u) + b sin(th u) */

typedef struct Fit {
    size_t n;
    double *u, *v, *sw;    /* samples: position in [-1, 1], value, sqrt(weight) */
    double T;              /* window length [s] */
    double c0, c1;         /* the line */
    int K;
    Comp c[MEAS_FFT_MAX];
} Fit;

static double comp_at(const Comp *c, double u)
{
    return c->a * cos(c->th * u) + c->b * sin(c->th * u);
}

/* The samples to fit: every one, or NFIT spread evenly over the window;
 * trapezoid weights so that a densely sampled stretch does not outweigh
 * the rest.  0, or -1 (out of memory or a non-finite sample). */
static int fit_init(Fit *F, const double *t, const double *y, size_t n)
{
    memset(F, 0, sizeof *F);
    size_t m = n > NFIT ? NFIT : n;
    F->u = malloc(m * sizeof *F->u);
    F->v = malloc(m * sizeof *F->v);
    F->sw = malloc(m * sizeof *F->sw);
    if (!F->u || !F->v || !F->sw)
        return -1;
    F->n = m;
    F->T = t[n - 1] - t[0];
    double tm = 0.5 * (t[0] + t[n - 1]);
    for (size_t j = 0; j < m; j++) {
        size_t i = m == n ? j : (size_t)llround((double)j * (double)(n - 1) / (double)(m - 1));
        if (!isfinite(y[i]))
            return -1;
        F->u[j] = 2 * (t[i] - tm) / F->T;
        F->v[j] = y[i];
    }
    for (size_t j = 0; j < m; j++) {
        double lo = j > 0 ? F->u[j - 1] : F->u[j], hi = j + 1 < m ? F->u[j + 1] : F->u[j];
        F->sw[j] = sqrt(0.5 * (hi - lo));
    }
    return 0;
}

static void fit_free(Fit *F)
{
    free(F->u);
    free(F->v);
    free(F->sw);
}

/* Parameters of a Gauss-Newton fit: the line and the components idx[]. */
typedef struct Par { double c0, c1; Comp c[KJOINT]; } Par;

/* cos/sin of every component of P at every sample (cs, sn: n x ni) and the
 * weighted sum of squares of e - model. */
static double par_eval(const Fit *F, const double *e, const Par *P, int ni, double *cs,
                       double *sn)
{
    double s = 0;
    for (size_t j = 0; j < F->n; j++) {
        double u = F->u[j], r = e[j] - P->c0 - P->c1 * u;
        for (int k = 0; k < ni; k++) {
            double c, d;
            sincos(P->c[k].th * u, &d, &c);
            cs[j * (size_t)ni + (size_t)k] = c;
            sn[j * (size_t)ni + (size_t)k] = d;
            r -= P->c[k].a * c + P->c[k].b * d;
        }
        s += F->sw[j] * F->sw[j] * r * r;
    }
    return s;
}

/* The Gauss-Newton step of P for target e: the normal equations of the
 * linearised problem, accumulated sample by sample (their conditioning
 * limits only how fast the iteration converges, not where to), solved by
 * Cholesky, with a touch of damping if need be.  0, or -1. */
static int gn_step(const Fit *F, const double *e, const Par *P, int ni, const double *cs,
                   const double *sn, double *step)
{
    enum { M = 2 + 3 * KJOINT };
    int m = 2 + 3 * ni;
    double G[M * M], row[M];
    memset(G, 0, sizeof G);
    memset(step, 0, (size_t)m * sizeof *step);
    for (size_t j = 0; j < F->n; j++) {
        double u = F->u[j], w2 = F->sw[j] * F->sw[j], res = e[j] - P->c0 - P->c1 * u;
        row[0] = 1;
        row[1] = u;
        for (int k = 0; k < ni; k++) {
            double c = cs[j * (size_t)ni + (size_t)k], d = sn[j * (size_t)ni + (size_t)k];
            res -= P->c[k].a * c + P->c[k].b * d;
            row[2 + 3 * k] = c;
            row[3 + 3 * k] = d;
            row[4 + 3 * k] = u * (P->c[k].b * c - P->c[k].a * d);
        }
        for (int a = 0; a < m; a++) {
            double wa = w2 * row[a];
            step[a] += wa * res;
            for (int b = a; b < m; b++)
                G[a * m + b] += wa * row[b];
        }
    }
    double dmax = 0;
    for (int a = 0; a < m; a++)
        dmax = fmax(dmax, G[a * m + a]);
    for (int tries = 0; tries < 2; tries++) {
        double A[M * M], x[M];
        memcpy(A, G, (size_t)(m * m) * sizeof *A);
        memcpy(x, step, (size_t)m * sizeof *x);
        for (int a = 0; tries && a < m; a++)
            A[a * m + a] += 1e-10 * dmax;
        if (LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', m, 1, A, m, x, 1) == 0) {
            memcpy(step, x, (size_t)m * sizeof *x);
            return 0;
        }
    }
    return -1;
}

/* Gauss-Newton fit of the line and the components idx[0..ni) of F to the
 * target e (the samples less every other component), at most `iters`
 * steps, each halved until the cost falls; F is updated. */
static void fit_gn(Fit *F, const double *e, const int *idx, int ni, int iters)
{
    size_t n = F->n, nk = n * (size_t)(ni ? ni : 1);
    double *cs = malloc(2 * nk * sizeof *cs), *tcs = malloc(2 * nk * sizeof *tcs);
    if (!cs || !tcs || n < (size_t)(2 + 3 * ni) + 1)
        goto done;
    Par P = { F->c0, F->c1, { { 0, 0, 0 } } };
    for (int k = 0; k < ni; k++)
        P.c[k] = F->c[idx[k]];
    double cost = par_eval(F, e, &P, ni, cs, cs + nk), r[2 + 3 * KJOINT];
    for (int it = 0; it < iters; it++) {
        if (gn_step(F, e, &P, ni, cs, cs + nk, r) != 0)
            break;
        Par Q = P;
        double step = 1, tc = INFINITY, dth = 0;
        for (int h = 0; h < 12; h++, step *= 0.5) {
            Q.c0 = P.c0 + step * r[0];
            Q.c1 = P.c1 + step * r[1];
            for (int k = 0; k < ni; k++) {
                Q.c[k].a = P.c[k].a + step * r[2 + 3 * k];
                Q.c[k].b = P.c[k].b + step * r[3 + 3 * k];
                Q.c[k].th = P.c[k].th + step * r[4 + 3 * k];
            }
            tc = par_eval(F, e, &Q, ni, tcs, tcs + nk);
            if (tc <= cost)
                break;
        }
        if (!(tc <= cost))
            break;
        for (int k = 0; k < ni; k++)
            dth = fmax(dth, fabs(Q.c[k].th - P.c[k].th) / fabs(P.c[k].th));
        double drop = cost - tc;
        P = Q;
        cost = tc;
        double *x = cs;
        cs = tcs;
        tcs = x;
        /* converged: the next step would change nothing that shows */
        if (ni == 0 || dth < 1e-12 || drop <= 1e-10 * tc)
            break;
    }
    F->c0 = P.c0;
    F->c1 = P.c1;
    for (int k = 0; k < ni; k++)
        F->c[idx[k]] = P.c[k];
done:
    free(cs);
    free(tcs);
}

/* The best single sinusoid plus line for e at th in [lo, hi] (NSCAN points),
 * on every s-th sample: enough for eight per period of hi, at least 4096. */
static Comp fit_scan(const Fit *F, const double *e, double lo, double hi, double *c0, double *c1)
{
    Comp best = { 0, 0, lo };
    double best_cost = INFINITY, need = fmax(4096, 8 * hi / M_PI);
    size_t s = need >= (double)F->n ? 1 : (size_t)((double)F->n / need);
    for (int q = 0; q < NSCAN; q++) {
        double th = lo + (hi - lo) * q / (NSCAN - 1);
        double G[16] = { 0 }, g[4] = { 0 }, ee = 0;
        for (size_t j = 0; j < F->n; j += s) {
            double u = F->u[j], w = F->sw[j] * F->sw[j], c, d;
            sincos(th * u, &d, &c);
            double p[4] = { 1, u, c, d };
            for (int a = 0; a < 4; a++) {
                g[a] += w * p[a] * e[j];
                for (int b = a; b < 4; b++)
                    G[4 * a + b] += w * p[a] * p[b];
            }
            ee += w * e[j] * e[j];
        }
        double x[4];
        memcpy(x, g, sizeof x);
        if (LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', 4, 1, G, 4, x, 1) != 0)
            continue;
        double cost = ee - (x[0] * g[0] + x[1] * g[1] + x[2] * g[2] + x[3] * g[3]);
        if (cost < best_cost) {
            best_cost = cost;
            best = (Comp){ x[2], x[3], th };
            *c0 = x[0];
            *c1 = x[1];
        }
    }
    return best;
}

/* Smallest 2^a 3^b 5^c >= n: sizes FFTW transforms fastest. */
static size_t nice_size(size_t n)
{
    for (size_t m = n;; m++) {
        size_t r = m;
        while (r % 2 == 0)
            r /= 2;
        while (r % 3 == 0)
            r /= 3;
        while (r % 5 == 0)
            r /= 5;
        if (r == 1)
            return m;
    }
}

/* A uniform resampling of the window, for spectra. */
typedef struct Grid {
    size_t N;
    double *x, *r;         /* samples, and what the model leaves of them */
    double *in;            /* FFTW buffers */
    fftw_complex *out;
    fftw_plan plan;
} Grid;

/* 0, 1 when the trace has non-finite values in the window, -1 when out of
 * memory. */
static int grid_init(Grid *g, const double *t, const double *y, size_t n)
{
    memset(g, 0, sizeof *g);
    double T = t[n - 1] - t[0];
    /* the spectrum only points at candidates (the fit is to the samples),
     * so a resampling of a size FFTW transforms fast serves every trace */
    size_t N = nice_size(n < 1024 ? 1024 : n > (1u << 22) ? (1u << 22) : n);
    g->N = N;
    g->x = malloc(N * sizeof *g->x);
    g->r = malloc(N * sizeof *g->r);
    g->in = fftw_malloc(N * sizeof *g->in);
    g->out = fftw_malloc((N / 2 + 1) * sizeof *g->out);
    if (!g->x || !g->r || !g->in || !g->out)
        return -1;
    size_t i = 0;
    for (size_t j = 0; j < N; j++) {
        double tj = j + 1 < N ? t[0] + T * (double)j / (double)(N - 1) : t[n - 1];
        while (i + 1 < n && t[i + 1] <= tj)
            i++;
        double v = y[i];
        if (i + 1 < n && t[i + 1] > t[i])
            v += (tj - t[i]) / (t[i + 1] - t[i]) * (y[i + 1] - y[i]);
        if (!isfinite(v))
            return 1;
        g->x[j] = v;
    }
    g->plan = fftw_plan_dft_r2c_1d((int)N, g->in, g->out, FFTW_ESTIMATE);
    return g->plan ? 0 : -1;
}

static void grid_free(Grid *g)
{
    if (g->plan)
        fftw_destroy_plan(g->plan);
    free(g->x);
    free(g->r);
    fftw_free(g->in);
    fftw_free(g->out);
}

/* g->r = g->x less the model, the sinusoids by rotation (re-anchored every
 * 1024 samples). */
static void grid_residual(Grid *g, const Fit *F)
{
    double du = 2.0 / (double)(g->N - 1);
    for (size_t j = 0; j < g->N; j++)
        g->r[j] = g->x[j] - F->c0 - F->c1 * (-1 + du * (double)j);
    for (int k = 0; k < F->K; k++) {
        const Comp *c = &F->c[k];
        double cd = cos(c->th * du), sd = sin(c->th * du), cs = 0, sn = 0;
        for (size_t j = 0; j < g->N; j++) {
            if (j % 1024 == 0) {
                double u = -1 + du * (double)j;
                cs = cos(c->th * u);
                sn = sin(c->th * u);
            } else {
                double c2 = cs * cd - sn * sd;
                sn = sn * cd + cs * sd;
                cs = c2;
            }
            g->r[j] -= c->a * cs + c->b * sn;
        }
    }
}

/* The largest peak of the Hann-windowed spectrum of g->r below th_max,
 * away from the components F has already, as th (bins refined by the window's exact
 * ratio of neighbours); 0 when there is none. */
static double grid_peak(Grid *g, const Fit *F, double th_max)
{
    size_t N = g->N, nb = N / 2 + 1;
    for (size_t j = 0; j < N; j++)
        g->in[j] = g->r[j] * (0.5 - 0.5 * cos(2 * M_PI * (double)j / (double)N));
    fftw_execute(g->plan);
    double *mag = g->in;                    /* reuse: the input is spent */
    for (size_t m = 0; m < nb; m++)
        mag[m] = hypot(g->out[m][0], g->out[m][1]);
    /* one bin is 1/TN Hz, TN = N T / (N - 1); th = pi f T */
    double bin_th = M_PI * (double)(N - 1) / (double)N;
    size_t best = 0;
    for (size_t m = 1; m + 1 < nb && (double)m * bin_th < th_max; m++) {
        if (!(mag[m] > mag[m - 1] && mag[m] >= mag[m + 1]) || (best && mag[m] <= mag[best]))
            continue;
        int near = 0;
        for (int k = 0; k < F->K && !near; k++)
            near = fabs(F->c[k].th / bin_th - (double)m) < 1.5;
        if (!near)
            best = m;
    }
    if (!best)
        return 0;
    /* a pure tone between bins: |X[m+-1]| / |X[m]| = (1 + d) / (2 - d) */
    double left = mag[best - 1], right = mag[best + 1], d;
    double al = (right >= left ? right : left) / mag[best];
    d = (2 * al - 1) / (al + 1);
    if (right < left)
        d = -d;
    d = fmax(-0.5, fmin(0.5, d));
    return ((double)best + d) * bin_th;
}

/* Components of F that count: not numerical dust, below the sampling's
 * mean Nyquist rate; the rest are dropped, and the others sorted by
 * amplitude, largest first.  (A component of less than a period stays in
 * the model, as part of the trend, but is not reported.) */
static void fit_sort(Fit *F, double scale)
{
    double th_max = M_PI * (double)(F->n - 1) / 2, amax = 0;
    for (int k = 0; k < F->K; k++)
        amax = fmax(amax, hypot(F->c[k].a, F->c[k].b));
    int w = 0;
    for (int k = 0; k < F->K; k++) {
        Comp c = F->c[k];
        if (c.th < 0) {                       /* the same sinusoid */
            c.th = -c.th;
            c.b = -c.b;
        }
        double a = hypot(c.a, c.b);
        if (c.th < th_max && a > 1e-9 * amax && a > 1e-11 * scale)
            F->c[w++] = c;
    }
    F->K = w;
    for (int a = 1; a < F->K; a++)
        for (int b = a; b > 0 && hypot(F->c[b].a, F->c[b].b) > hypot(F->c[b - 1].a, F->c[b - 1].b);
             b--) {
            Comp x = F->c[b];
            F->c[b] = F->c[b - 1];
            F->c[b - 1] = x;
        }
}

/* A component to report: a whole period in the window or more. */
static int reportable(const Comp *c) { return c->th >= M_PI * (1 - 1e-9); }

static double amp_max(const Fit *F)
{
    double a = 0;
    for (int k = 0; k < F->K; k++)
        a = fmax(a, hypot(F->c[k].a, F->c[k].b));
    return a;
}

/* The line and the largest components together, the others held, by at
 * most `iters` Gauss-Newton steps; e (scratch) ends as the samples less
 * every component. */
static void fit_joint(Fit *F, double *e, int iters)
{
    int idx[KJOINT], ni = F->K < KJOINT ? F->K : KJOINT;
    for (int k = 0; k < ni; k++)
        idx[k] = k;                           /* fit_sort sorted them */
    for (size_t j = 0; j < F->n; j++) {
        e[j] = F->v[j];
        for (int k = ni; k < F->K; k++)
            e[j] -= comp_at(&F->c[k], F->u[j]);
    }
    fit_gn(F, e, idx, ni, iters);
    for (size_t j = 0; j < F->n; j++)
        for (int k = 0; k < ni; k++)
            e[j] -= comp_at(&F->c[k], F->u[j]);
}

/* Add components to F one at a time until `want` of them are to be
 * reported, each found in what the others leave and refined with them. */
static void fit_stages(Fit *F, Grid *g, double *e, int want, double scale)
{
    memcpy(e, F->v, F->n * sizeof *e);
    double th_max = M_PI * (double)(F->n - 1) / 2;     /* the fit's mean Nyquist rate */
    for (int s = 0; s < want + 4 && F->K < MEAS_FFT_MAX; s++) {
        int nr = 0, K0 = F->K;
        for (int k = 0; k < F->K; k++)
            nr += reportable(&F->c[k]);
        /* two slow components model a curved trend; more would only fit
         * its remainder */
        if (nr >= want || F->K - nr > 2)
            break;
        grid_residual(g, F);
        double th0 = grid_peak(g, F, 0.95 * th_max);
        if (!(th0 > 0))
            break;
        double bin = M_PI, lo = fmax(0.5 * bin, th0 - 1.5 * bin), hi = th0 + 1.5 * bin;
        double c0 = F->c0, c1 = F->c1;
        Comp c = fit_scan(F, e, lo, hi, &c0, &c1);
        double a = hypot(c.a, c.b), amax = fmax(a, amp_max(F));
        if (!(a > 1e-9 * amax) || !(amax > 1e-11 * scale))
            break;                            /* dust: nothing more to find */
        F->c0 = c0;
        F->c1 = c1;
        F->c[F->K++] = c;
        fit_sort(F, scale);
        if (F->K <= K0)
            break;                            /* no progress */
        fit_joint(F, e, 4);                   /* enough to find the next one */
    }
    fit_joint(F, e, 20);
    fit_sort(F, scale);
}

int meas_fft(const double *t, const double *y, size_t n, int k, double *freq, double *amp)
{
    if (n < 4 || k < 1 || !(t[n - 1] > t[0]))
        return 0;
    if (k > MEAS_FFT_MAX)
        k = MEAS_FFT_MAX;
    double scale = 0;
    for (size_t j = 0; j < n; j++)
        scale = fmax(scale, fabs(y[j]));
    Fit F;
    Grid g;
    int found = -1, gi = grid_init(&g, t, y, n), fi = gi == 0 ? fit_init(&F, t, y, n) : 0;
    double *e = gi == 0 && fi == 0 ? malloc(F.n * sizeof *e) : NULL;
    if (gi == 1) {
        found = 0;                            /* no spectrum of a trace with gaps */
    } else if (e) {
        /* the line first; a few components more than asked for, so that
         * the ones reported are not biased by those left out */
        fit_gn(&F, F.v, NULL, 0, 1);
        fit_stages(&F, &g, e, k + 2 < MEAS_FFT_MAX ? k + 2 : MEAS_FFT_MAX, scale);
        found = 0;
        for (int q = 0; q < F.K && found < k; q++)
            if (reportable(&F.c[q])) {
                freq[found] = F.c[q].th / (M_PI * F.T);
                amp[found++] = hypot(F.c[q].a, F.c[q].b);
            }
    }
    free(e);
    if (gi == 0)
        fit_free(&F);
    grid_free(&g);
    return found;
}

double meas_freq(const double *t, const double *y, size_t n)
{
    double f, a;
    return meas_fft(t, y, n, 1, &f, &a) == 1 ? f : NAN;
}
