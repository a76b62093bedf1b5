/* test_power.c: switching circuits in the one network solver against closed
 * forms: a three-phase diode bridge on an isolated star point with line
 * inductance (mean DC voltage and overlap angle), a six-step IGBT inverter
 * on an RL load (its exact periodic steady state), freewheeling through the
 * antiparallel diodes in a dead time, a current source that only a diode can
 * carry; and the errors of switching circuits (shoot-through, an inductor
 * current interrupted, a current source with no path).
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"

#define EX "models/examples/"
#define FX "tests/fixtures/power/"

typedef struct { size_t n; double *t, *y[4]; } Trace;

static Model *run_at(const char *path, const char *const *sets, double reltol, const char *const *cols, int ncol,
                     Trace *tr, int warnings_ok)
{
    RmCapture cap;
    memset(tr, 0, sizeof *tr);
    rm_capture_begin(&cap);
    SimOpts o = { .stop = NAN, .reltol = reltol };
    Model *m = rm_run_opts(path, sets, &o, &cap.d);
    const char *msg = rm_capture_end(&cap);
    CHECK(m != NULL);
    CHECK(cap.d.n_err == 0 && (warnings_ok || cap.d.n_warn == 0));
    if (*msg && !warnings_ok)
        fprintf(stderr, "%s", msg);
    free(cap.buf);
    if (!m)
        return NULL;
    tr->t = rm_col(m, "Scope", "time", &tr->n);
    for (int k = 0; k < ncol; k++) {
        size_t n = 0;
        tr->y[k] = rm_col(m, "Scope", cols[k], &n);
        CHECK(tr->y[k] != NULL && n == tr->n);
    }
    return m;
}

static Model *run(const char *path, const char *const *sets, const char *const *cols, int ncol, Trace *tr,
                  int warnings_ok)
{
    return run_at(path, sets, NAN, cols, ncol, tr, warnings_ok);
}

static void tr_free(Trace *tr)
{
    free(tr->t);
    for (int k = 0; k < 4; k++)
        free(tr->y[k]);
}

/* Mean of the recorded polyline over [t0, t1] (samples at both sides of a
 * jump share a time and add nothing). */
static double mean(const Trace *tr, const double *y, double t0, double t1)
{
    double s = 0, T = 0;
    for (size_t i = 1; i < tr->n; i++) {
        double a = fmax(tr->t[i - 1], t0), b = fmin(tr->t[i], t1);
        if (b <= a || tr->t[i] <= tr->t[i - 1])
            continue;
        double w = tr->t[i] - tr->t[i - 1];
        double ya = y[i - 1] + (y[i] - y[i - 1]) * (a - tr->t[i - 1]) / w;
        double yb = y[i - 1] + (y[i] - y[i - 1]) * (b - tr->t[i - 1]) / w;
        s += 0.5 * (ya + yb) * (b - a);
        T += b - a;
    }
    return s / T;
}

/* Value at time t by linear interpolation; the later sample at a jump. */
static double at(const Trace *tr, const double *y, double t)
{
    for (size_t i = 1; i < tr->n; i++)
        if (tr->t[i] >= t && tr->t[i] > tr->t[i - 1]) {
            double w = (t - tr->t[i - 1]) / (tr->t[i] - tr->t[i - 1]);
            return y[i - 1] + w * (y[i] - y[i - 1]);
        }
    return y[tr->n - 1];
}

/*---- B6 diode bridge: isolated star point, line inductance ----*/

static void test_b6(void)
{
    const double VLL = 400, w = 2 * M_PI * 50, Ls = 60e-6, Rdc = 1.0624;
    const char *cols[] = { "vdc", "i1", "i2", "i3" };
    Trace tr;
    Model *m = run(EX "b6_diode_bridge.json", NULL, cols, 4, &tr, 0);
    if (!m)
        return;
    /* the DC current settles where Vdc = Rdc Id with Vdc from the closed form */
    double Vd0 = 3 * sqrt(2) / M_PI * VLL, k = 3 / M_PI * w * Ls;
    double Id = Vd0 / (Rdc + k), Vdc = Vd0 - k * Id;
    CHECK_NEAR(Vdc, 531.19, 0.01);
    CHECK_REL(mean(&tr, tr.y[0], 0.04, 0.1), Vdc, 1e-3);
    CHECK_REL(mean(&tr, tr.y[0], 0.04, 0.1), Vdc, 1e-4);      /* what it gives: 5e-5 */
    /* overlap: phase 1 takes over from phase 3 where v1 = v3, at wt = 30 deg
     * after the period start (t = 1/600 s + k/50); i1 leaves 0 there and i3
     * reaches 0 after mu.  (The DC current's ripple puts Ls dId/dt, about
     * 2 mV, on phase 3's terminal: the start moves by some 1e-8 s.) */
    double cosmu = 1 - 2 * w * Ls * Id / (sqrt(2) * VLL), mu = acos(cosmu) / w;
    CHECK_NEAR(acos(cosmu) * 180 / M_PI, 14.83, 0.01);
    for (int per = 2; per < 5; per++) {
        double t0 = per / 50.0 + 1.0 / 600, ton = NAN, toff = NAN;
        for (size_t i = 1; i < tr.n; i++) {
            if (tr.t[i] < t0 - 1e-4 || tr.t[i] > t0 + 2e-3)
                continue;
            double z = 1e-9 * Id;     /* a current that is zero, but for round-off */
            if (isnan(ton) && fabs(tr.y[1][i - 1]) <= z && tr.y[1][i] > z)
                ton = tr.t[i - 1];
            if (!isnan(ton) && isnan(toff) && fabs(tr.y[3][i]) <= z && tr.y[3][i - 1] > z)
                toff = tr.t[i];
        }
        CHECK_NEAR(ton, t0, 1e-7);
        CHECK_REL(toff - ton, mu, 1e-3);
    }
    /* one event per commutation start and end: 12 per period, and the start */
    CHECK(m->n_events >= 60 && m->n_events <= 62);
    /* every current sums to zero at the isolated star point */
    double worst = 0;
    for (size_t i = 0; i < tr.n; i++)
        worst = fmax(worst, fabs(tr.y[1][i] + tr.y[2][i] + tr.y[3][i]));
    CHECK(worst < 1e-9 * 500);
    tr_free(&tr);
    rm_free(m);
}

/*---- six-step inverter on an RL load ----*/

/* The exact periodic steady state: over each sixth of the period the phase
 * voltage against the isolated star is constant (Vdc/3, 2Vdc/3, Vdc/3, then
 * negative), so the current is an exponential towards v/R; half-wave
 * symmetry i(T/2) = -i(0) closes it. */
static void six_step_current(double Vdc, double R, double L, double f, double *ib /* 7 */)
{
    double h = 1 / f / 6, a = exp(-R * h / L), v[3] = { Vdc / 3, 2 * Vdc / 3, Vdc / 3 };
    double c = 0;
    for (int k = 0; k < 3; k++)
        c = v[k] / R + (c - v[k] / R) * a;
    ib[0] = -c / (1 + a * a * a);
    for (int k = 0; k < 6; k++) {
        double vk = k < 3 ? v[k] : -v[k - 3];
        ib[k + 1] = vk / R + (ib[k] - vk / R) * a;
    }
}

/* At the model's settings (reltol 1e-3, the traces' accuracy against their
 * range: checked at a fifth of it, which the integrator holds its local
 * error to) and tight (reltol 1e-9: within 1e-7 of the amplitude, the
 * solver's exactness).  The last periods, where the transient (L/R = 10 ms
 * at most) is below 1e-12. */
static void test_six_step(const char *const *sets, double R, double L, double reltol, double rel)
{
    const char *cols[] = { "ia", "ib", "van" };
    Trace tr;
    Model *m = run_at(EX "six_step_inverter.json", sets, reltol, cols, 3, &tr, 0);
    if (!m)
        return;
    double ib[7];
    six_step_current(400, R, L, 50, ib);
    CHECK_NEAR(ib[3], -ib[0], 1e-9 * fabs(ib[0]));
    CHECK_NEAR(ib[6], ib[0], 1e-9 * fabs(ib[0]));
    double tol = isnan(reltol) ? 2e-4 * 2 * fabs(ib[0]) : rel * fabs(ib[0]);
    for (int per = 17; per < 20; per++)
        for (int k = 0; k <= 6; k++) {
            double t = per / 50.0 + k / 300.0;
            CHECK_NEAR(at(&tr, tr.y[0], t), ib[k], tol);
        }
    /* the leg voltage against n is Vdc while the upper IGBT leads, else 0 */
    CHECK_NEAR(at(&tr, tr.y[2], 0.381), 400, 1e-9);
    CHECK_NEAR(at(&tr, tr.y[2], 0.391), 0, 1e-9);
    tr_free(&tr);
    rm_free(m);
}

/*---- dead time: the current freewheels through the opposite diode ----*/

static void test_dead_time(void)
{
    const char *sets[] = { "Inverter.td=50e-6", NULL };
    const char *cols[] = { "ia", "ib", "van" };
    Trace tr;
    Model *m = run(EX "six_step_inverter.json", sets, cols, 3, &tr, 0);
    if (!m)
        return;
    /* leg a's upper IGBT turns on 50 us after each rising command (t = k/50):
     * meanwhile the current, negative there (it lags), flows through the
     * upper diode and the leg sits at Vdc already; after the falling command
     * (t = k/50 + 1/100) the current is positive and flows through the lower
     * diode: the leg sits at 0 during the dead time */
    double ib[7];
    six_step_current(400, 2, 0.01, 50, ib);
    CHECK(ib[0] < 0 && ib[3] > 0);
    for (int per = 17; per < 20; per++) {
        CHECK_NEAR(at(&tr, tr.y[2], per / 50.0 + 25e-6), 400, 1e-9);
        CHECK_NEAR(at(&tr, tr.y[2], per / 50.0 + 0.01 + 25e-6), 0, 1e-9);
    }
    /* in every dead time the diode that conducts is the one of the IGBT that
     * is to turn on (the currents lag), so nothing changes: the steady
     * state is that of the ideal inverter */
    for (int per = 17; per < 20; per++)
        for (int k = 0; k <= 6; k++)
            CHECK_NEAR(at(&tr, tr.y[0], per / 50.0 + k / 300.0), ib[k], 2e-4 * 2 * fabs(ib[0]));
    tr_free(&tr);
    rm_free(m);
}

/*---- errors ----*/

static void expect_error(const char *path, const char *const *sets, const char *const *needles)
{
    RmCapture cap;
    rm_capture_begin(&cap);
    Model *m = rm_run(path, sets, NAN, &cap.d);
    const char *msg = rm_capture_end(&cap);
    CHECK(m == NULL);
    for (int k = 0; needles[k]; k++)
        CHECK_HAS(msg, needles[k]);
    rm_free(m);
    free(cap.buf);
}

static void test_errors(void)
{
    /* six gate signals, both IGBTs of leg a on */
    expect_error(FX "shoot_through.json", NULL,
                 (const char *[]){ "shoot_through.json", "block 'Inverter'", "leg a", "shoot-through", NULL });
    /* two single IGBTs closing across the DC source */
    expect_error(FX "shoot_through_igbts.json", NULL,
                 (const char *[]){ "shoot_through_igbts.json", "voltage source 'Vdc' is short-circuited by",
                                   "'T1' and 'T2'", "shoot-through", NULL });
    /* an IGBT without a freewheeling diode turns off an inductive current */
    expect_error(FX "interrupted_inductor.json", NULL,
                 (const char *[]){ "interrupted_inductor.json", "at t = 0.01 s", "'Load'",
                                   "current (up to", "interrupted", "freewheeling", NULL });
    /* a current source whose only path opens */
    expect_error(FX "open_current_source.json", NULL,
                 (const char *[]){ "open_current_source.json", "at t = 0.01 s", "current source 'Isrc'",
                                   "drives node", "open source", NULL });
    /* a voltmeter across a part nothing determines */
    expect_error(FX "floating_meter.json", NULL,
                 (const char *[]){ "floating_meter.json", "floating", "'Vm' reads", NULL });
}

/*---- a current source that only a diode can carry ----*/

static void test_forced_diode(void)
{
    /* a current source drives 2 sin(wt) A into a node whose only way out is
     * a diode into a 10 Ohm resistor: the diode conducts from the start
     * (where the current leaves zero), v = 20 sin(wt) V; when the current
     * reverses at t = 0.01 s nothing can take it and the run stops with the
     * error of open_current_source.json */
    const char *cols[] = { "v", "i" };
    Trace tr;
    Model *m = run(FX "forced_diode.json", NULL, cols, 2, &tr, 0);
    if (!m)
        return;
    for (double t = 0.001; t < 0.0095; t += 0.001) {
        CHECK_NEAR(at(&tr, tr.y[0], t), 20 * sin(2 * M_PI * 50 * t), 2e-3 * 20);
        CHECK_NEAR(at(&tr, tr.y[1], t), 2 * sin(2 * M_PI * 50 * t), 2e-3 * 2);
    }
    tr_free(&tr);
    rm_free(m);
}

int main(void)
{
    test_b6();
    test_six_step(NULL, 2, 0.01, NAN, 0);
    test_six_step((const char *[]){ "R=1", "L=0.01", NULL }, 1, 0.01, NAN, 0);
    test_six_step((const char *[]){ "R=1", "L=0.01", NULL }, 1, 0.01, 1e-9, 1e-7);
    test_dead_time();
    test_forced_diode();
    test_errors();
    return MT_DONE();
}
