/* test_measure.c: measure.h on synthetic traces with known answers, and the
 * `flange measure` command's output, exit codes and messages.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include "measure.h"
#include "output.h"
#include "trace.h"

static double *linspace(double a, double b, size_t n)
{
    double *t = malloc(n * sizeof *t);
    for (size_t i = 0; i < n; i++)
        t[i] = a + (b - a) * (double)i / (double)(n - 1);
    return t;
}

static void test_values(void)
{
    /* a jump at t = 1 from 0 to 5: two samples at equal time */
    double t[] = { 0, 1, 1, 2 }, y[] = { 0, 0, 5, 5 };
    CHECK_NEAR(meas_at(t, y, 4, 0.5), 0, 0);
    CHECK_NEAR(meas_at(t, y, 4, 1.0), 5, 0);          /* the value after the jump */
    CHECK_NEAR(meas_at(t, y, 4, 1.5), 5, 0);
    CHECK_NEAR(meas_at(t, y, 4, 2.0), 5, 0);
    CHECK(isnan(meas_at(t, y, 4, 2.5)));
    CHECK(isnan(meas_at(t, y, 4, -0.1)));
    double t2[] = { 0, 2 }, y2[] = { 1, 3 };
    CHECK_NEAR(meas_at(t2, y2, 2, 0.5), 1.5, 1e-15);
    /* mean of the step: (0*1 + 5*1) / 2 */
    CHECK_NEAR(meas_mean(t, y, 4), 2.5, 1e-15);
    /* mean and rms of a ramp 0..2 over [0, 2]: 1 and 2/sqrt(3) exactly */
    CHECK_NEAR(meas_mean(t2, (double[]){ 0, 2 }, 2), 1, 1e-15);
    CHECK_NEAR(meas_rms(t2, (double[]){ 0, 2 }, 2), 2 / sqrt(3), 1e-15);
    double when;
    double ty[] = { 0, 1, 2, 3, 4 }, yy[] = { 1, 7, -2, 7, 3 };
    CHECK_NEAR(meas_max(ty, yy, 5, &when), 7, 0);
    CHECK_NEAR(when, 1, 0);                               /* the first occurrence */
    CHECK_NEAR(meas_min(ty, yy, 5, &when), -2, 0);
    CHECK_NEAR(when, 2, 0);
    /* zero duration: the last value */
    double tz[] = { 3, 3 }, yz[] = { 1, 4 };
    CHECK_NEAR(meas_mean(tz, yz, 2), 4, 0);
}

static void test_window(void)
{
    double t[] = { 0, 1, 2, 2, 3 }, y[] = { 0, 10, 20, 0, 0 };
    double *wt, *wy;
    size_t wn;
    CHECK(meas_window(t, y, 5, 0.5, 2.5, &wt, &wy, &wn) == 0);
    CHECK(wn == 5);            /* 0.5, 1, 2 (before), 2 (after), 2.5 */
    CHECK_NEAR(wt[0], 0.5, 0);
    CHECK_NEAR(wy[0], 5, 1e-15);
    CHECK_NEAR(wy[2], 20, 0);
    CHECK_NEAR(wy[3], 0, 0);
    CHECK_NEAR(wt[4], 2.5, 0);
    free(wt);
    free(wy);
    /* starting on the jump: only the value after it */
    CHECK(meas_window(t, y, 5, 2, NAN, &wt, &wy, &wn) == 0);
    CHECK(wn == 2 && wy[0] == 0 && wt[1] == 3);
    free(wt);
    free(wy);
    /* outside the data */
    CHECK(meas_window(t, y, 5, 4, 5, &wt, &wy, &wn) == -1);
    /* clipped to the data */
    CHECK(meas_window(t, y, 5, -1, 0.5, &wt, &wy, &wn) == 0);
    CHECK(wn == 2 && wt[0] == 0 && wt[1] == 0.5);
    free(wt);
    free(wy);
}

static void test_cross(void)
{
    size_t n = 2001;
    double *t = linspace(0, 2, n), *y = malloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++)
        y[i] = t[i] * t[i];
    /* t^2 = 2 at sqrt(2); the chord's error is below h^2/8 * y'' / y' ~ 1e-7 */
    CHECK_NEAR(meas_cross(t, y, n, 2), sqrt(2), 2e-7);
    CHECK(isnan(meas_cross(t, y, n, 5)));
    /* a jump across the level counts at the jump */
    double tj[] = { 0, 1, 1, 2 }, yj[] = { 0, 0, 5, 5 };
    CHECK_NEAR(meas_cross(tj, yj, 4, 2.5), 1, 0);
    /* starting on the level is not a crossing; reaching it again is */
    double tl[] = { 0, 1, 2, 3 }, yl[] = { 1, 2, 0, 2 };
    CHECK_NEAR(meas_cross(tl, yl, 4, 1), 1.5, 1e-15);
    free(t);
    free(y);
}

static void test_period(void)
{
    /* a damped 2 Hz sine on a ramp: the mean spacing of its maxima, found
     * here as the zeros of y' from + to - (the ramp moves each one a little
     * later than the sine's own) */
    size_t n = 20001;
    double *t = linspace(0, 5, n), *y = malloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++)
        y[i] = exp(-0.3 * t[i]) * sin(2 * M_PI * 2 * t[i]) + 0.8 * t[i];
    double w = 4 * M_PI, tmax[16];
    int nmax = 0;
    for (double a = 0; a + 1e-3 < 5 && nmax < 16; a += 1e-3) {
#define DY(x) (exp(-0.3 * (x)) * (w * cos(w * (x)) - 0.3 * sin(w * (x))) + 0.8)
        double b = a + 1e-3;
        if (DY(a) > 0 && DY(b) <= 0) {
            for (int it = 0; it < 60; it++) {
                double c = 0.5 * (a + b);
                if (DY(c) > 0)
                    a = c;
                else
                    b = c;
            }
            tmax[nmax++] = a;
        }
#undef DY
    }
    CHECK(nmax >= 9);
    CHECK_REL(meas_period(t, y, n), (tmax[nmax - 1] - tmax[0]) / (nmax - 1), 1e-5);
    CHECK(fabs(meas_period(t, y, n) - 0.5) > 1e-3);   /* not the sine's own period */
    /* an undamped sine: exact up to the parabola fit, 1e-6 */
    for (size_t i = 0; i < n; i++)
        y[i] = 3 * sin(2 * M_PI * 1.7 * t[i] + 0.4) - 2;
    CHECK_REL(meas_period(t, y, n), 1 / 1.7, 1e-6);
    /* numerical ripple of 0.1 % does not add maxima */
    for (size_t i = 0; i < n; i++)
        y[i] = sin(2 * M_PI * 1.7 * t[i]) + 1e-3 * ((i % 2) ? 1 : -1);
    CHECK_REL(meas_period(t, y, n), 1 / 1.7, 1e-3);
    /* a monotonic trace has no period */
    for (size_t i = 0; i < n; i++)
        y[i] = t[i] * t[i];
    CHECK(isnan(meas_period(t, y, n)));
    free(t);
    free(y);
}

static void test_spectrum(void)
{
    /* two sines off the FFT bins plus an offset and a ramp; 0.25 s hold about
     * 12.6 and 33 periods */
    size_t n = 5001;
    double f1 = 50.37, a1 = 1.5, f2 = 131.9, a2 = 0.4;
    double *t = linspace(0, 0.25, n), *y = malloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++)
        y[i] = a1 * sin(2 * M_PI * f1 * t[i]) + a2 * cos(2 * M_PI * f2 * t[i] + 0.3) + 0.7 +
               0.4 * t[i];
    double f[3], a[3];
    int got = meas_fft(t, y, n, 2, f, a);
    CHECK(got == 2);
    CHECK_REL(f[0], f1, 1e-3);
    CHECK_REL(a[0], a1, 1e-3);
    CHECK_REL(f[1], f2, 1e-3);
    CHECK_REL(a[1], a2, 1e-3);
    CHECK_REL(meas_freq(t, y, n), f1, 1e-3);
    /* amplitude at a given frequency, least squares over whole periods of it
     * (here 0.24 s: 12 periods of the fundamental, 36 of its third harmonic,
     * so the two are orthogonal on either window) */
    size_t n2 = 4801;
    double *t2 = linspace(0, 0.24, n2), *y2 = malloc(n2 * sizeof *y2);
    for (size_t i = 0; i < n2; i++)
        y2[i] = 1.7 * sin(2 * M_PI * 50 * t2[i] + 1) + 0.3 * sin(2 * M_PI * 150 * t2[i]) + 0.5;
    CHECK_REL(meas_amp(t2, y2, n2, 50, NULL), 1.7, 1e-4);
    CHECK_REL(meas_amp(t2, y2, n2, 150, NULL), 0.3, 1e-4);
    CHECK(isnan(meas_amp(t2, y2, n2, 2, NULL)));    /* window shorter than a period */
    free(t2);
    free(y2);
    /* rms of a sine over whole periods: A / sqrt(2), less the piecewise-linear
     * trace's own deficit of about (w h)^2 / 12 = 1.3e-5 */
    for (size_t i = 0; i < n; i++)
        y[i] = 2 * sin(2 * M_PI * 40 * t[i]);
    CHECK_REL(meas_rms(t, y, n), 2 / sqrt(2), 3e-5);
    CHECK_NEAR(meas_mean(t, y, n), 0, 1e-6);
    /* a constant has no oscillation */
    for (size_t i = 0; i < n; i++)
        y[i] = 3;
    CHECK(meas_fft(t, y, n, 3, f, a) == 0);
    CHECK(isnan(meas_freq(t, y, n)));
    free(t);
    free(y);
}

/* A sine of f Hz and amplitude A (phase 0.3) over `periods` periods, plus a
 * ramp of slope `ramp` /s and a 10 kHz ripple of amplitude `rip`, sampled
 * at fs; with jitter != 0 the sample times are uneven (by up to 40 % of a
 * step). */
static size_t test_sig(double f, double A, double periods, double ramp, double rip, double fs,
                       int jitter, double **tt, double **yy)
{
    double T = periods / f;
    size_t n = (size_t)ceil(T * fs) + 1;
    double *t = malloc(n * sizeof *t), *y = malloc(n * sizeof *y);
    unsigned long long r = 42;
    for (size_t i = 0; i < n; i++) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        double u = jitter && i > 0 && i + 1 < n ? 0.8 * ((double)(r >> 11) * 0x1p-53 - 0.5) : 0;
        t[i] = 0.01 + T * ((double)i + u) / (double)(n - 1);
        y[i] = A * sin(2 * M_PI * f * t[i] + 0.3) + 0.2 + ramp * t[i] +
               rip * sin(2 * M_PI * 1e4 * t[i] + 1.1);
    }
    *tt = t;
    *yy = y;
    return n;
}

/* Frequency and amplitude over short windows (issue 9: 2 periods gave 44.30
 * Hz and 0.742): exact for a sine, a sine on a ramp, a sine with ripple. */
static void test_short_windows(void)
{
    static const double periods[] = { 1.5, 2, 4, 40 };
    for (int p = 0; p < 4; p++) {
        for (int kind = 0; kind < 4; kind++) {
            double *t, *y;
            double ramp = kind == 1 ? 30 : 0, rip = kind == 2 ? 0.05 : 0;
            double fs = kind == 2 ? 2e5 : 2e4;
            size_t n = test_sig(50, 1, periods[p], ramp, rip, fs, kind == 3, &t, &y);
            double f[3] = { 0 }, a[3] = { 0 };
            int got = meas_fft(t, y, n, kind == 2 ? 2 : 1, f, a);
            double fr = meas_freq(t, y, n);
            if (kind == 2) {
                CHECK(got == 2);
                CHECK_REL(f[1], 1e4, 1e-9);
                CHECK_REL(a[1], 0.05, 1e-9);
            } else {
                CHECK(got == 1);
            }
            CHECK_REL(f[0], 50, 1e-9);
            CHECK_REL(a[0], 1, 1e-9);
            CHECK_REL(fr, 50, 1e-9);
            if (fabs(f[0] - 50) > 5e-8 || fabs(a[0] - 1) > 1e-9)
                fprintf(stderr, "  (%g periods, signal %d: %.12g Hz, %.12g)\n", periods[p], kind,
                        f[0], a[0]);
            free(t);
            free(y);
        }
    }
}

/*---- The command ----*/

typedef struct Run { int rc; char out[4096], err[4096]; } Run;

static void slurp_fd(int fd, char *buf, size_t n)
{
    lseek(fd, 0, SEEK_SET);
    ssize_t k = read(fd, buf, n - 1);
    buf[k > 0 ? k : 0] = 0;
}

/* cmd_measure with stdout and stderr captured. */
static Run run(int argc, const char **argv)
{
    Run r;
    fflush(stdout);
    fflush(stderr);
    char o[] = "/tmp/tm_outXXXXXX", e[] = "/tmp/tm_errXXXXXX";
    int fo = mkstemp(o), fe = mkstemp(e);
    int so = dup(1), se = dup(2);
    dup2(fo, 1);
    dup2(fe, 2);
    r.rc = cmd_measure(argc, (char **)argv);
    fflush(stdout);
    fflush(stderr);
    dup2(so, 1);
    dup2(se, 2);
    close(so);
    close(se);
    slurp_fd(fo, r.out, sizeof r.out);
    slurp_fd(fe, r.err, sizeof r.err);
    close(fo);
    close(fe);
    unlink(o);
    unlink(e);
    return r;
}

static void test_cli(void)
{
    char dir[] = "/tmp/tm_dirXXXXXX";
    CHECK(mkdtemp(dir) != NULL);
    char csv[256];
    snprintf(csv, sizeof csv, "%s/Scope.csv", dir);
    FILE *f = fopen(csv, "w");
    fputs("time,Motor speed [rad/s],Currents:ia,Currents:ib\n", f);
    for (int i = 0; i <= 1000; i++) {
        double t = i * 1e-3;
        fprintf(f, "%.17g,%.17g,%.17g,%.17g\n", t, 10 * t, sin(2 * M_PI * 20 * t),
                0.5 * cos(2 * M_PI * 20 * t));
    }
    fclose(f);
    Run r = run(4, (const char *[]){ csv, "Motor speed [rad/s]", "--at", "0.25" });
    CHECK(r.rc == 0);
    CHECK_NEAR(atof(r.out), 2.5, 1e-12);
    r = run(3, (const char *[]){ csv, "Motor speed [rad/s]", "--final" });
    CHECK(r.rc == 0 && strcmp(r.out, "10\n") == 0);
    r = run(7, (const char *[]){ csv, "Motor speed [rad/s]", "--mean", "--from", "0.2", "--to",
                                 "0.4" });
    CHECK(r.rc == 0);
    CHECK_NEAR(atof(r.out), 3, 1e-12);
    /* samples 1 ms apart miss the crests of 20 Hz by 1 - cos(0.063) */
    r = run(3, (const char *[]){ csv, "Currents:ia", "--ptp" });
    CHECK_NEAR(atof(r.out), 2 * sin(2 * M_PI * 20 * 0.012), 1e-12);
    r = run(3, (const char *[]){ csv, "Currents:ia", "--freq" });
    CHECK(r.rc == 0);
    CHECK_REL(atof(r.out), 20, 1e-3);
    r = run(4, (const char *[]){ csv, "Currents:ib", "--fft", "1" });
    CHECK(r.rc == 0);
    CHECK_HAS(r.out, "# frequency [Hz]");
    double ff = 0, aa = 0;
    const char *row = strchr(r.out, '\n');
    CHECK(row && sscanf(row + 1, "%lf %lf", &ff, &aa) == 2);
    CHECK_REL(ff, 20, 1e-3);
    CHECK_REL(aa, 0.5, 1e-3);
    r = run(4, (const char *[]){ csv, "Currents:ib", "--amp", "20" });
    CHECK_REL(atof(r.out), 0.5, 1e-4);
    r = run(4, (const char *[]){ csv, "Motor speed [rad/s]", "--cross", "7.5" });
    CHECK_NEAR(atof(r.out), 0.75, 1e-12);
    r = run(5, (const char *[]){ csv, "Currents:ia", "--argmax", "--to", "0.04" });
    CHECK_NEAR(atof(r.out), 0.0125, 0.5e-3 + 1e-12);
    r = run(3, (const char *[]){ csv, "Motor speed [rad/s]", "--argmin" });
    CHECK(r.rc == 0 && strcmp(r.out, "0\n") == 0);

    /* usage errors: exit 2 */
    r = run(2, (const char *[]){ csv, "Currents:ia" });
    CHECK(r.rc == 2);
    CHECK_HAS(r.err, "missing OPTION");
    CHECK_HAS(r.err, "usage: flange measure");
    r = run(4, (const char *[]){ csv, "Currents:ia", "--max", "--min" });
    CHECK(r.rc == 2);
    CHECK_HAS(r.err, "one measurement at a time");
    r = run(4, (const char *[]){ csv, "Currents:ia", "--at", "soon" });
    CHECK(r.rc == 2);
    CHECK_HAS(r.err, "not a number: 'soon'");
    r = run(3, (const char *[]){ csv, "Currents:ia", "--median" });
    CHECK(r.rc == 2);
    CHECK_HAS(r.err, "unknown option '--median'");
    r = run(7, (const char *[]){ csv, "Currents:ia", "--max", "--from", "2", "--to", "1" });
    CHECK(r.rc == 2);
    CHECK_HAS(r.err, "--from is after --to");
    /* an unknown trace lists the labels and suggests the nearest */
    r = run(3, (const char *[]){ csv, "Motr speed [rad/s]", "--max" });
    CHECK(r.rc == 2);
    CHECK_HAS(r.err, "Scope.csv: error: no trace 'Motr speed [rad/s]'");
    CHECK_HAS(r.err, "did you mean 'Motor speed [rad/s]'?");
    CHECK_HAS(r.err, "available: 'Motor speed [rad/s]', 'Currents:ia', 'Currents:ib'");

    /* data errors: exit 1, naming the file */
    r = run(4, (const char *[]){ csv, "Motor speed [rad/s]", "--cross", "50" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "--cross: trace 'Motor speed [rad/s]' does not cross that level");
    r = run(4, (const char *[]){ csv, "Motor speed [rad/s]", "--at", "3" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "time 3 is outside the trace's span [0, 1]");
    r = run(7, (const char *[]){ csv, "Motor speed [rad/s]", "--max", "--from", "5", "--to", "6" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "no samples of 'Motor speed [rad/s]' in the window [5, 6]");
    r = run(3, (const char *[]){ "/nonexistent/x.csv", "a", "--max" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "/nonexistent/x.csv: error: cannot open");
    r = run(3, (const char *[]){ csv, "Motor speed [rad/s]", "--period" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "fewer than two maxima");
    /* --amp beyond what 1 ms samples resolve (500 Hz) */
    r = run(4, (const char *[]){ csv, "Currents:ia", "--amp", "5000" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "--amp 5000: trace 'Currents:ia': 5000 Hz is beyond what its samples "
                     "resolve: 1001 samples in the last 1 s (whole periods) resolve up to 500 Hz");
    /* three samples of a ramp: a sinusoid of 0.5 Hz is zero at every one (singular), one
     * of 1 Hz unresolved (this gave 4e15) */
    f = fopen(csv, "w");
    fputs("time,a,b\n0,0,1\n1,1,nan\n2,2,3\n", f);
    fclose(f);
    r = run(4, (const char *[]){ csv, "a", "--amp", "0.5" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "its 3 samples in the last 2 s cannot tell a sinusoid of 0.5 Hz from a "
                     "constant (a singular fit)");
    r = run(4, (const char *[]){ csv, "a", "--amp", "1" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "1 Hz is beyond what its samples resolve");
    r = run(4, (const char *[]){ csv, "b", "--amp", "0.5" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "is not finite everywhere in the last");
    /* --at next to a non-finite sample says so; at a finite sample it is that value */
    r = run(4, (const char *[]){ csv, "b", "--at", "0.5" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "trace 'b' has no finite value at t = 0.5: the sample at t = 1 is nan");
    r = run(4, (const char *[]){ csv, "b", "--at", "1.5" });
    CHECK_HAS(r.err, "the sample at t = 1 is nan");
    r = run(4, (const char *[]){ csv, "b", "--at", "2" });
    CHECK(r.rc == 0 && strcmp(r.out, "3\n") == 0);
    /* a damaged file: the position of the bad field */
    f = fopen(csv, "w");
    fputs("time,a\n0,1\n0.5,x1\n", f);
    fclose(f);
    r = run(3, (const char *[]){ csv, "a", "--max" });
    CHECK(r.rc == 1);
    CHECK_HAS(r.err, "Scope.csv:3:5: error: not a number: 'x1'");
    unlink(csv);
    rmdir(dir);
}

int main(void)
{
    test_values();
    test_window();
    test_cross();
    test_period();
    test_spectrum();
    test_short_windows();
    test_cli();
    return MT_DONE();
}
