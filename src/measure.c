/* measure.c: numbers from one recorded trace (measure.h) and the
 * `flange measure` command.  Spectra use FFTW on a time-uniform resampling;
 * small least-squares systems use LAPACK.
 * SPDX-License-Identifier: MIT */
#include "measure.h"

#include <errno.h>
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "report.h"
#include "trace.h"

/*---- Values ----*/

/* Index of the last sample with t <= T, or -1 when T < t[0]. */
static long last_at_or_before(const double *t, size_t n, double T)
{
    size_t lo = 0, hi = n;           /* first index with t > T lies in [lo, hi] */
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (t[mid] <= T)
            lo = mid + 1;
        else
            hi = mid;
    }
    return (long)lo - 1;
}

static double interp(const double *t, const double *y, size_t n, long i, double T)
{
    if ((size_t)i + 1 >= n || t[i + 1] == t[i] || T == t[i])
        return y[i];
    double u = (T - t[i]) / (t[i + 1] - t[i]);
    return y[i] + u * (y[i + 1] - y[i]);
}

double meas_at(const double *t, const double *y, size_t n, double T)
{
    if (n == 0 || isnan(T))
        return NAN;
    long i = last_at_or_before(t, n, T);
    if (i < 0 || (i == (long)n - 1 && T > t[n - 1]))
        return NAN;
    return interp(t, y, n, i, T);
}

int meas_window(const double *t, const double *y, size_t n, double t0, double t1,
                double **wt, double **wy, size_t *wn)
{
    *wt = *wy = NULL;
    *wn = 0;
    if (n == 0)
        return -1;
    double lo = isnan(t0) || t0 < t[0] ? t[0] : t0;
    double hi = isnan(t1) || t1 > t[n - 1] ? t[n - 1] : t1;
    if (lo > hi)
        return -1;
    long i0 = last_at_or_before(t, n, lo);
    long i1 = last_at_or_before(t, n, hi);
    size_t cap = (size_t)(i1 - i0) + 3;
    double *a = malloc(cap * sizeof *a), *b = malloc(cap * sizeof *b);
    if (!a || !b) {
        free(a);
        free(b);
        return -1;
    }
    size_t m = 0;
    a[m] = lo;
    b[m++] = interp(t, y, n, i0, lo);
    for (long i = i0 + 1; i <= i1; i++) {
        a[m] = t[i];
        b[m++] = y[i];
    }
    if (a[m - 1] < hi) {
        a[m] = hi;
        b[m++] = interp(t, y, n, i1, hi);
    }
    *wt = a;
    *wy = b;
    *wn = m;
    return 0;
}

static double extreme(const double *t, const double *y, size_t n, double *targ, int sign)
{
    double best = NAN, when = NAN;
    for (size_t i = 0; i < n; i++) {
        if (isnan(y[i]))
            continue;
        if (isnan(best) || sign * y[i] > sign * best) {
            best = y[i];
            when = t[i];
        }
    }
    if (targ)
        *targ = when;
    return best;
}

double meas_max(const double *t, const double *y, size_t n, double *targ)
{
    return extreme(t, y, n, targ, 1);
}

double meas_min(const double *t, const double *y, size_t n, double *targ)
{
    return extreme(t, y, n, targ, -1);
}

double meas_mean(const double *t, const double *y, size_t n)
{
    if (n == 0)
        return NAN;
    double T = t[n - 1] - t[0];
    if (!(T > 0))
        return y[n - 1];
    double s = 0;
    for (size_t i = 1; i < n; i++)
        s += 0.5 * (t[i] - t[i - 1]) * (y[i] + y[i - 1]);
    return s / T;
}

double meas_rms(const double *t, const double *y, size_t n)
{
    if (n == 0)
        return NAN;
    double T = t[n - 1] - t[0];
    if (!(T > 0))
        return fabs(y[n - 1]);
    /* exact integral of the square of the linear interpolant */
    double s = 0;
    for (size_t i = 1; i < n; i++) {
        double a = y[i - 1], b = y[i];
        s += (t[i] - t[i - 1]) * (a * a + a * b + b * b) / 3;
    }
    return sqrt(s / T);
}

/* Time of the vertex of the parabola through samples i-1, i, i+1. */
static double vertex_time(const double *t, const double *r, size_t i)
{
    double x0 = t[i - 1] - t[i], x2 = t[i + 1] - t[i];
    if (!(x0 < 0 && x2 > 0))
        return t[i];
    double y0 = r[i - 1] - r[i], y2 = r[i + 1] - r[i];
    /* y = A x^2 + B x through (x0,y0), (0,0), (x2,y2) */
    double A = (y2 / x2 - y0 / x0) / (x2 - x0);
    double B = y0 / x0 - A * x0;
    if (!(A < 0))
        return t[i];
    double v = -B / (2 * A);
    if (v < x0)
        v = x0;
    if (v > x2)
        v = x2;
    return t[i] + v;
}

double meas_period(const double *t, const double *y, size_t n)
{
    if (n < 3)
        return NAN;
    /* the maxima of the trace itself, as data cursors would be put on
     * them (taking out a trend first moves them in a transient) */
    double *r = malloc(n * sizeof *r);
    if (!r)
        return NAN;
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        r[i] = y[i];
        if (r[i] < lo)
            lo = r[i];
        if (r[i] > hi)
            hi = r[i];
    }
    double delta = 0.02 * (hi - lo), scale = 0;
    for (size_t i = 0; i < n; i++)
        scale = fmax(scale, fabs(y[i]));
    double first = NAN, last = NAN;
    long count = 0;
    /* what is left of a straight line is rounding, not an oscillation */
    if (delta > 1e-11 * scale && isfinite(delta)) {
        int want_max = 1;
        double mx = r[0], mn = r[0];
        size_t mxi = 0;
        for (size_t i = 1; i < n; i++) {
            double v = r[i];
            if (want_max) {
                if (v > mx) {
                    mx = v;
                    mxi = i;
                } else if (v < mx - delta) {
                    /* a maximum at the window's first sample is not local */
                    if (mxi > 0) {
                        double tp = vertex_time(t, r, mxi);
                        if (count++ == 0)
                            first = tp;
                        last = tp;
                    }
                    want_max = 0;
                    mn = v;
                }
            } else if (v < mn) {
                mn = v;
            } else if (v > mn + delta) {
                want_max = 1;
                mx = v;
                mxi = i;
            }
        }
    }
    free(r);
    return count >= 2 ? (last - first) / (double)(count - 1) : NAN;
}

double meas_cross(const double *t, const double *y, size_t n, double level)
{
    long prev = -1;
    int side = 0;
    for (size_t i = 0; i < n; i++) {
        if (isnan(y[i]))
            continue;
        double d = y[i] - level;
        if (side == 0) {
            if (d != 0) {
                side = d > 0 ? 1 : -1;
                prev = (long)i;
            }
            continue;
        }
        if (d == 0)
            return t[i];
        if ((d > 0 ? 1 : -1) != side) {
            double ta = t[prev], ya = y[prev];
            if (t[i] == ta)
                return ta;
            return ta + (level - ya) * (t[i] - ta) / (y[i] - ya);
        }
        prev = (long)i;
    }
    return NAN;
}

/*---- Spectra ----*/

/* Solve the SPD system G c = r (m x m, G overwritten).  0 or -1. */
static int solve_spd(double *G, double *r, int m)
{
    return LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', m, 1, G, m, r, 1) == 0 ? 0 : -1;
}

double meas_amp(const double *t, const double *y, size_t n, double f, MeasAmpInfo *info)
{
    MeasAmpInfo dummy;
    if (!info)
        info = &dummy;
    *info = (MeasAmpInfo){ MEAS_SHORT, 0, 0 };
    MeasWhy *why = &info->why;
    if (n < 2 || !(f > 0) || !isfinite(f))
        return NAN;
    double T = t[n - 1] - t[0];
    double periods = floor(T * f * (1 + 1e-12));
    if (periods < 1)
        return NAN;
    double *wt, *wy;
    size_t wn;
    if (meas_window(t, y, n, t[n - 1] - periods / f, NAN, &wt, &wy, &wn) != 0)
        return NAN;
    double Tw = wt[wn - 1] - wt[0];
    info->n = wn;
    info->span = Tw;
    /* two samples per period on average, or the fit sees an alias */
    *why = MEAS_ALIASED;
    if (f > (double)(wn - 1) / (2 * Tw)) {
        free(wt);
        free(wy);
        return NAN;
    }
    /* normal equations of c + a cos + b sin, trapezoid-weighted */
    double G[9] = { 0 }, r[3] = { 0 }, w = 2 * M_PI * f, ta = wt[0];
    int finite = 1;
    for (size_t i = 0; i < wn; i++) {
        double h = (i > 0 ? wt[i] - wt[i - 1] : 0) + (i + 1 < wn ? wt[i + 1] - wt[i] : 0);
        double p[3] = { 1, cos(w * (wt[i] - ta)), sin(w * (wt[i] - ta)) };
        finite &= isfinite(wy[i]) != 0;
        for (int a = 0; a < 3; a++) {
            r[a] += 0.5 * h * p[a] * wy[i];
            for (int b = 0; b < 3; b++)
                G[3 * a + b] += 0.5 * h * p[a] * p[b];
        }
    }
    free(wt);
    free(wy);
    *why = MEAS_NONFINITE;
    if (!finite)
        return NAN;
    /* the samples must tell the three functions apart: a sine sampled at
     * its zeros, or three samples of a ramp, do not */
    double ev[3], A[9];
    memcpy(A, G, sizeof A);
    *why = MEAS_SINGULAR;
    if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'N', 'U', 3, A, 3, ev) != 0 || !(ev[0] > 1e-9 * ev[2]))
        return NAN;
    if (solve_spd(G, r, 3) != 0)
        return NAN;
    *why = MEAS_OK;
    return hypot(r[1], r[2]);
}

/*---- flange measure ----*/

static const char usage_text[] =
    "usage: flange measure CSV TRACE OPTION [--from T0] [--to T1]\n"
    "  TRACE is a column heading of CSV; OPTION is one of\n"
    "  --at T         value at time T (after a jump at T)\n"
    "  --final        last value          --max, --min      extreme values\n"
    "  --argmax       time of the maximum --argmin          time of the minimum\n"
    "  --mean         time average        --rms             root mean square\n"
    "  --ptp          peak to peak        --period          mean spacing of maxima\n"
    "  --freq         main frequency      --fft [N]         N largest components (5, at most 32)\n"
    "  --amp F        amplitude at frequency F (whole periods)\n"
    "  --cross LEVEL  first time the trace crosses LEVEL\n"
    "\n"
    "Between samples a trace is linear; --from/--to cut it there.\n"
    "--freq and --fft fit a line plus sinusoids to the samples of the window by\n"
    "least squares: each sinusoid is found at the largest peak of a Hann-windowed\n"
    "spectrum, refined between bins and over +-1.5 bins, then all are fitted\n"
    "together by Gauss-Newton.  For a line plus sinusoids the result is exact to\n"
    "rounding (about 1e-12) over any window of 1.5 periods or more; a component\n"
    "needs a whole period in the window and more than two samples per period on\n"
    "average; components closer than 1.5/T Hz (T the window) are not told apart;\n"
    "windows of more than 65536 samples are fitted on 65536 of them, evenly spread.\n"
    "Amplitudes are peak values (an rms value times sqrt(2)).\n"
    "--amp fits a constant plus a sinusoid of frequency F by least squares over the\n"
    "whole periods of F that end at the window's end: exact for a sinusoid of F Hz\n"
    "on a constant, and refused when the samples cannot resolve F.\n";

static int usage(const char *fmt, const char *arg)
{
    fputs("flange measure: error: ", stderr);
    fprintf(stderr, fmt, arg);
    fputc('\n', stderr);
    fputs(usage_text, stderr);
    return 2;
}

static int parse_double(const char *s, double *v)
{
    char *e;
    errno = 0;
    *v = strtod(s, &e);
    return (e != s && !*e && !isnan(*v)) ? 0 : -1;
}

static void print_num(double v)
{
    char buf[40];
    trace_fmt_double(buf, sizeof buf, v);
    puts(buf);
}

int cmd_measure(int argc, char **argv)
{
    const char *pos[2] = { NULL, NULL };
    const char *opt = NULL, *optarg_s = NULL;
    double t0 = NAN, t1 = NAN;
    int npos = 0, nfft = 5;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(usage_text, stdout);
            return 0;
        }
        if (strcmp(a, "--from") == 0 || strcmp(a, "--to") == 0) {
            if (i + 1 >= argc)
                return usage("%s needs a time", a);
            double v;
            if (parse_double(argv[i + 1], &v) != 0)
                return usage("not a time: '%s'", argv[i + 1]);
            *(a[2] == 'f' ? &t0 : &t1) = v;
            i++;
            continue;
        }
        static const char *const plain[] = { "--final", "--max", "--min", "--argmax",
                                             "--argmin", "--mean", "--rms", "--ptp",
                                             "--period", "--freq", "--fft" };
        static const char *const valued[] = { "--at", "--amp", "--cross" };
        int is_plain = 0, is_valued = 0;
        for (size_t k = 0; k < sizeof plain / sizeof *plain; k++)
            is_plain |= strcmp(a, plain[k]) == 0;
        for (size_t k = 0; k < sizeof valued / sizeof *valued; k++)
            is_valued |= strcmp(a, valued[k]) == 0;
        if (is_plain || is_valued) {
            if (opt)
                return usage("one measurement at a time (got %s as well)", a);
            opt = a;
            if (is_valued) {
                if (i + 1 >= argc)
                    return usage("%s needs a number", a);
                optarg_s = argv[++i];
            } else if (strcmp(a, "--fft") == 0 && i + 1 < argc) {
                char *e;
                long v = strtol(argv[i + 1], &e, 10);
                if (e != argv[i + 1] && !*e) {
                    if (v < 1 || v > MEAS_FFT_MAX)
                        return usage("--fft N: N must be 1 to 32, got '%s'", argv[i + 1]);
                    nfft = (int)v;
                    i++;
                }
            }
            continue;
        }
        if (a[0] == '-' && a[1] == '-')
            return usage("unknown option '%s'", a);
        if (npos == 2)
            return usage("unexpected argument '%s'", a);
        pos[npos++] = a;
    }
    if (npos < 2)
        return usage("%s", npos == 0 ? "missing CSV and TRACE" : "missing TRACE");
    if (!opt)
        return usage("%s", "missing OPTION");
    double arg = NAN;
    if (optarg_s && parse_double(optarg_s, &arg) != 0)
        return usage("not a number: '%s'", optarg_s);
    if (!isnan(t0) && !isnan(t1) && t0 > t1)
        return usage("%s", "--from is after --to");
    if (strcmp(opt, "--amp") == 0 && !(arg > 0))
        return usage("--amp F: F must be a positive frequency, got '%s'", optarg_s);

    DiagList d = { 0 };
    const char *file = pos[0], *name = pos[1];
    ScopeRec s;
    char err[512];
    if (trace_read_csv(file, &s, err, sizeof err) != 0) {
        rep_report(&d, 0, err);
        return 1;
    }
    int col = trace_find_column(&s, name);
    if (col < 0) {
        diag_err(&d, file, 0, 0, "no trace '%s'", name);
        const char *near = diag_nearest(name, (const char *const *)s.col, s.n_cols);
        if (near)
            diag_hint(&d, "did you mean '%s'?", near);
        FILE *f = stderr;
        fputs("  available:", f);
        for (int k = 0; k < s.n_cols; k++)
            fprintf(f, "%s '%s'", k ? "," : "", s.col[k]);
        fputs(s.n_cols ? "\n" : " none (the file has only a time column)\n", f);
        trace_free(&s);
        return 2;
    }
    double *y = calloc(s.n ? s.n : 1, sizeof *y);
    if (!y) {
        trace_free(&s);
        diag_err(&d, file, 0, 0, "out of memory");
        return 1;
    }
    for (size_t i = 0; i < s.n; i++)
        y[i] = s.y[i * (size_t)s.n_cols + (size_t)col];
    double *wt = NULL, *wy = NULL;
    size_t wn = 0;
    int rc = 1;
    if (meas_window(s.t, y, s.n, t0, t1, &wt, &wy, &wn) != 0) {
        if (s.n == 0)
            diag_err(&d, file, 0, 0, "trace '%s' has no samples", name);
        else
            diag_err(&d, file, 0, 0, "no samples of '%s' in the window [%g, %g]; the trace "
                     "spans [%g, %g]", name, isnan(t0) ? s.t[0] : t0,
                     isnan(t1) ? s.t[s.n - 1] : t1, s.t[0], s.t[s.n - 1]);
        goto done;
    }
    double v = NAN;
    const char *why = NULL;
    if (strcmp(opt, "--at") == 0) {
        v = meas_at(wt, wy, wn, arg);
        if (!(arg >= wt[0] && arg <= wt[wn - 1])) {
            diag_err(&d, file, 0, 0, "trace '%s': time %g is outside %s [%g, %g]", name, arg,
                     isnan(t0) && isnan(t1) ? "the trace's span" : "the window", wt[0],
                     wt[wn - 1]);
            goto done;
        }
        if (!isfinite(v)) {
            /* the sample that makes it so: at or before T, else after */
            long i = last_at_or_before(wt, wn, arg);
            if (i < 0 || isfinite(wy[i]))
                i++;
            char bt[40], by[40];
            trace_fmt_double(bt, sizeof bt, wt[i]);
            trace_fmt_double(by, sizeof by, wy[i]);
            diag_err(&d, file, 0, 0, "trace '%s' has no finite value at t = %g: the sample at "
                     "t = %s is %s", name, arg, bt, by);
            goto done;
        }
    } else if (strcmp(opt, "--final") == 0) {
        v = wy[wn - 1];
    } else if (strcmp(opt, "--max") == 0 || strcmp(opt, "--argmax") == 0) {
        double when;
        v = meas_max(wt, wy, wn, &when);
        if (opt[2] == 'a')
            v = when;
        why = "has no numbers";
    } else if (strcmp(opt, "--min") == 0 || strcmp(opt, "--argmin") == 0) {
        double when;
        v = meas_min(wt, wy, wn, &when);
        if (opt[2] == 'a')
            v = when;
        why = "has no numbers";
    } else if (strcmp(opt, "--mean") == 0) {
        v = meas_mean(wt, wy, wn);
    } else if (strcmp(opt, "--rms") == 0) {
        v = meas_rms(wt, wy, wn);
    } else if (strcmp(opt, "--ptp") == 0) {
        v = meas_max(wt, wy, wn, NULL) - meas_min(wt, wy, wn, NULL);
        why = "has no numbers";
    } else if (strcmp(opt, "--period") == 0) {
        v = meas_period(wt, wy, wn);
        why = "has fewer than two maxima in the window";
    } else if (strcmp(opt, "--freq") == 0) {
        v = meas_freq(wt, wy, wn);
        why = "has no oscillation in the window";
    } else if (strcmp(opt, "--amp") == 0) {
        MeasAmpInfo ai;
        v = meas_amp(wt, wy, wn, arg, &ai);
        if (ai.why == MEAS_ALIASED)
            diag_err(&d, file, 0, 0, "--amp %s: trace '%s': %g Hz is beyond what its samples "
                     "resolve: %zu samples in the last %g s (whole periods) resolve up to %g Hz, "
                     "two per period", optarg_s, name, arg, ai.n, ai.span,
                     (double)(ai.n - 1) / (2 * ai.span));
        else if (ai.why == MEAS_SINGULAR)
            diag_err(&d, file, 0, 0, "--amp %s: trace '%s': its %zu samples in the last %g s "
                     "cannot tell a sinusoid of %g Hz from a constant (a singular fit)",
                     optarg_s, name, ai.n, ai.span, arg);
        else if (ai.why == MEAS_NONFINITE)
            diag_err(&d, file, 0, 0, "--amp %s: trace '%s' is not finite everywhere in the last "
                     "%g s (the whole periods of %g Hz)", optarg_s, name, ai.span, arg);
        if (ai.why == MEAS_ALIASED || ai.why == MEAS_SINGULAR || ai.why == MEAS_NONFINITE)
            goto done;
        why = "is shorter than one period of that frequency in the window";
    } else if (strcmp(opt, "--cross") == 0) {
        v = meas_cross(wt, wy, wn, arg);
        why = "does not cross that level in the window";
    } else {                                    /* --fft */
        double *f = malloc((size_t)nfft * sizeof *f), *a = malloc((size_t)nfft * sizeof *a);
        int got = f && a ? meas_fft(wt, wy, wn, nfft, f, a) : -1;
        if (got <= 0) {
            diag_err(&d, file, 0, 0, "--fft: trace '%s' %s", name,
                     got < 0 ? "out of memory" : "has no oscillation in the window");
        } else {
            printf("%-24s %s\n", "# frequency [Hz]", "amplitude");
            for (int q = 0; q < got; q++) {
                char b1[40], b2[40];
                snprintf(b1, sizeof b1, "%.10g", f[q]);
                snprintf(b2, sizeof b2, "%.10g", a[q]);
                printf("%-24s %s\n", b1, b2);
            }
            rc = 0;
        }
        free(f);
        free(a);
        goto done;
    }
    if (isnan(v) && why) {
        diag_err(&d, file, 0, 0, "%s: trace '%s' %s", opt, name, why);
        goto done;
    }
    print_num(v);
    rc = 0;
done:
    free(wt);
    free(wy);
    free(y);
    trace_free(&s);
    return rc;
}
