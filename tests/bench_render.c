/* bench_render.c: time of one scope picture -- 4 plots, 1e5 samples per
 * trace, the current run and two held sets -- rendered N times; prints the
 * median in ms (target: 100 ms or less).
 *   bench_render [N] [OUT.png]      (default 15, /tmp/flange_bench_render.png)
 * Build: link with the render objects or build/libflange-render.so.
 * SPDX-License-Identifier: MIT */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE          /* M_PI, clock_gettime under -std=c11 */
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "render.h"

enum { NS = 100000, NPLOT = 4, NSET = 3 };

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 15;
    const char *out = argc > 2 ? argv[2] : "/tmp/flange_bench_render.png";
    if (reps < 1)
        reps = 1;
    double *t = malloc(NS * sizeof *t);
    double *y = malloc((size_t)NPLOT * NSET * NS * sizeof *y);
    if (!t || !y)
        return 1;
    /* a switching waveform: PWM-like ripple on a step response, with jumps */
    for (int i = 0; i < NS; i++)
        t[i] = 0.5 * i / (NS - 1.0);
    for (int p = 0; p < NPLOT; p++)
        for (int k = 0; k < NSET; k++) {
            double *v = y + ((size_t)p * NSET + (size_t)k) * NS;
            double g = 1 + 0.15 * k;
            for (int i = 0; i < NS; i++) {
                double x = t[i];
                v[i] = g * (p + 1) * (1 - exp(-x / (0.05 + 0.02 * p))) *
                       (1 + 0.05 * sin(2 * M_PI * 2000 * x)) + 0.1 * ((i / 500) % 2);
            }
        }
    static const char *const names[NSET] = { "current", "Run 1", "Run 2" };
    static const char *const labels[NPLOT] = { "Motor speed [rad/s]", "Torque [Nm]",
                                                "Current [A]", "Voltage [V]" };
    RSeries ser[NPLOT][NSET];
    RPlot plots[NPLOT];
    for (int p = 0; p < NPLOT; p++) {
        for (int k = 0; k < NSET; k++)
            ser[p][k] = (RSeries){ names[k], k, 0, t, y + ((size_t)p * NSET + (size_t)k) * NS, NS };
        plots[p] = (RPlot){ labels[p], NAN, NAN, NSET, ser[p] };
    }
    RScope sc = { "Scope \u2014 bench", NPLOT, plots, 0, 0, NAN, NAN, 2, { 0.1, 0.3 } };
    double *ms = malloc((size_t)reps * sizeof *ms);
    char err[512];
    for (int r = 0; r < reps; r++) {
        double t0 = now_ms();
        if (rnd_scope_png(&sc, out, err, sizeof err) != 0) {
            fprintf(stderr, "bench_render: %s\n", err);
            return 1;
        }
        ms[r] = now_ms() - t0;
    }
    double first = ms[0];
    qsort(ms, (size_t)reps, sizeof *ms, cmp);
    printf("bench_render: 4 plots x 3 sets x %d samples, %d runs: median %.1f ms "
           "(min %.1f, max %.1f, first %.1f)\n", NS, reps, ms[reps / 2], ms[0], ms[reps - 1],
           first);
    free(ms);
    free(t);
    free(y);
    return 0;
}
