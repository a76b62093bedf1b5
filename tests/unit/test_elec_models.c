/* test_elec_models.c: the electrical blocks run in whole models against
 * closed forms: an underdamped RLC step response, a half-wave rectifier
 * with an RC load (ideal diode switching instants to 1e-9 s), an LC tank,
 * a switched RC, a current source, a diode with Vf and Ron; and the errors
 * a user can reach with electrical elements.
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"

typedef struct { size_t n; double *t, *y[4]; } Trace;

/* Run a model and fetch the scope "Scope" columns named in cols. */
static Model *run(const char *path, const char *const *sets, const char *const *cols, int ncol, Trace *tr)
{
    RmCapture cap;
    memset(tr, 0, sizeof *tr);
    rm_capture_begin(&cap);
    Model *m = rm_run(path, sets, NAN, &cap.d);
    const char *msg = rm_capture_end(&cap);
    CHECK(m != NULL);
    CHECK(cap.d.n_err == 0 && cap.d.n_warn == 0);    /* the models run clean */
    if (*msg)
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
    CHECK(tr->t != NULL && tr->n > 2);
    return m;
}

static void tr_free(Trace *tr)
{
    free(tr->t);
    for (int k = 0; k < 4; k++)
        free(tr->y[k]);
}

/* Index of the sample nearest to time t. */
static size_t nearest(const Trace *tr, double t)
{
    size_t best = 0;
    for (size_t i = 0; i < tr->n; i++)
        if (fabs(tr->t[i] - t) < fabs(tr->t[best] - t))
            best = i;
    return best;
}

/*---- RLC series step response ----*/

/* V, R, L, C as in models/examples/rlc_series_step.json (set explicitly). */
static void test_rlc(void)
{
    const double V = 10, R = 2, L = 0.01, C = 1e-4;
    const double a = R / (2 * L), w0 = 1 / sqrt(L * C), wd = sqrt(w0 * w0 - a * a);
    const char *sets[] = { "V=10", "R=2", "L=0.01", "C=1e-4", NULL };
    const char *cols[] = { "vC", "i" };
    Trace tr;
    Model *m = run("models/examples/rlc_series_step.json", sets, cols, 2, &tr);
    if (!m)
        return;
    double *vc = tr.y[0], *ii = tr.y[1];
    /* vC = V (1 - e^-at (cos wd t + a/wd sin wd t)),  i = V/(L wd) e^-at sin wd t */
    const double at[] = { 0.5e-3, 1e-3, 2.5e-3, 5e-3, 1e-2, 2e-2 };
    for (int k = 0; k < COUNT(at); k++) {
        size_t j = nearest(&tr, at[k]);
        double t = tr.t[j];
        CHECK_NEAR(t, at[k], 2e-5);
        double ex = V * (1 - exp(-a * t) * (cos(wd * t) + a / wd * sin(wd * t)));
        CHECK_NEAR(vc[j], ex, 1e-5 * V);
        CHECK_NEAR(ii[j], V / (L * wd) * exp(-a * t) * sin(wd * t), 1e-5 * V / (L * wd));
    }
    double emax = 0;
    for (size_t j = 0; j < tr.n; j++) {
        double t = tr.t[j];
        double ex = V * (1 - exp(-a * t) * (cos(wd * t) + a / wd * sin(wd * t)));
        emax = fmax(emax, fabs(vc[j] - ex));
    }
    CHECK_NEAR(emax, 0, 1e-5 * V);
    /* peak: the first downward zero of the current, interpolated */
    double tp = NAN, vmax = 0;
    for (size_t j = 1; j < tr.n; j++) {
        vmax = fmax(vmax, vc[j]);
        if (isnan(tp) && ii[j - 1] > 0 && ii[j] <= 0)
            tp = tr.t[j - 1] + (tr.t[j] - tr.t[j - 1]) * ii[j - 1] / (ii[j - 1] - ii[j]);
    }
    CHECK_REL(tp, M_PI / wd, 1e-5);
    CHECK_REL(vmax, V * (1 + exp(-a * M_PI / wd)), 1e-5);
    CHECK_REL(tr.t[tr.n - 1], 0.02, 1e-12);
    tr_free(&tr);
    rm_free(m);
}

/*---- half-wave rectifier ----*/

typedef struct { double V, w, R, C, toff, voff; } Rect;

/* V sin(w t) - voff e^-(t - toff)/RC on [lo, hi], rising through 0 there. */
static double rect_f(const Rect *r, double t)
{
    return r->V * sin(r->w * t) - r->voff * exp(-(t - r->toff) / (r->R * r->C));
}

static double bisect(const Rect *r, double lo, double hi)
{
    for (int k = 0; k < 200 && hi - lo > 1e-16; k++) {
        double mid = 0.5 * (lo + hi);
        if (rect_f(r, mid) < 0)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

static void test_rectifier(void)
{
    Rect r = { .V = 10, .w = 2 * M_PI * 50, .R = 100, .C = 1e-4 };
    const char *sets[] = { "Vpk=10", "w=2*pi*50", "R=100", "C=1e-4", NULL };
    const char *cols[] = { "vs", "vC", "iD" };
    Trace tr;
    Model *m = run("models/examples/halfwave_rectifier.json", sets, cols, 3, &tr);
    if (!m)
        return;
    double *vs = tr.y[0], *vc = tr.y[1], *id = tr.y[2];
    const double T = 2 * M_PI / r.w, RC = r.R * r.C, stop = 0.1;
    /* While conducting the capacitor sits across the source: i = V sin/R +
     * C V w cos, which falls through 0 at tan(w t) = -wRC. */
    r.toff = (M_PI - atan(r.w * RC)) / r.w;
    r.voff = r.V * sin(r.w * r.toff);
    /* then it decays until the next rising sine meets it */
    double ton = bisect(&r, T, T + T / 4);
    CHECK(rect_f(&r, T) < 0 && rect_f(&r, T + T / 4) > 0);

    /* switching instants in the trace: off = first ~zero current after
     * conduction; on = the first positive current after blocking (it
     * jumps, the scope has both sides of the event at that time) */
    double offs[16], ons[16];
    int noff = 0, non = 0, conducting = id[0] > 1e-9, n_back = 0, n_jump = 0;
    for (size_t j = 1; j < tr.n; j++) {
        if (conducting && fabs(id[j]) <= 1e-9) {
            if (noff < 16)
                offs[noff++] = tr.t[j];
            conducting = 0;
        } else if (!conducting && id[j] > 1e-6) {
            if (non < 16 && tr.t[j] > 1e-9)     /* conducting from the start */
                ons[non++] = tr.t[j];
            n_jump += tr.t[j] == tr.t[j - 1] && tr.t[j] > 1e-9;   /* the jump is one instant */
            conducting = 1;
        }
        n_back += id[j] < -1e-9;                 /* an ideal diode never conducts backwards */
    }
    CHECK(n_back == 0);
    CHECK(n_jump == non);
    int want_off = 0, want_on = 0;
    for (int k = 0; r.toff + k * T < stop; k++)
        want_off++;
    for (int k = 0; ton + k * T < stop; k++)
        want_on++;
    CHECK(noff == want_off);
    CHECK(non == want_on);
    CHECK(want_off == 5 && want_on == 4);
    double eoff = 0, eon = 0;
    for (int k = 0; k < noff && k < want_off; k++)
        eoff = fmax(eoff, fabs(offs[k] - (r.toff + k * T)));
    for (int k = 0; k < non && k < want_on; k++)
        eon = fmax(eon, fabs(ons[k] - (ton + k * T)));
    CHECK_NEAR(eoff, 0, 1e-9);
    CHECK_NEAR(eon, 0, 1e-9);
    if (getenv("VERBOSE"))
        printf("rectifier: off at %.12g s, on at %.12g s; errors %.3g s, %.3g s\n", r.toff, ton, eoff, eon);

    /* waveforms: conducting, vC = vs and i = vs/R + C dvs/dt; blocking,
     * the exponential decay from the turn-off voltage */
    double econd = 0, edecay = 0, ecur = 0;
    for (size_t j = 0; j < tr.n; j++) {
        double t = tr.t[j], ph = fmod(t, T);
        double tk = t - ph;                       /* start of this period */
        if (t < 1e-9)
            continue;                             /* it turns on at the start */
        if (t < r.toff || (ph > ton - T + 1e-7 && ph < r.toff - 1e-7)) {
            econd = fmax(econd, fabs(vc[j] - vs[j]));
            double ie = r.V * sin(r.w * t) / r.R + r.C * r.V * r.w * cos(r.w * t);
            ecur = fmax(ecur, fabs(id[j] - ie));
        } else if (ph > r.toff + 1e-7 || ph < ton - T - 1e-7) {
            double t0 = ph > r.toff ? tk + r.toff : tk - T + r.toff;
            edecay = fmax(edecay, fabs(vc[j] - r.voff * exp(-(t - t0) / RC)));
        }
    }
    CHECK_NEAR(econd, 0, 1e-9 * r.V);
    CHECK_NEAR(ecur, 0, 1e-6 * r.V * r.C * r.w);
    CHECK_NEAR(edecay, 0, 1e-6 * r.V);
    CHECK_NEAR(vc[nearest(&tr, ton)], r.V * sin(r.w * ton), 1e-6 * r.V);
    tr_free(&tr);
    rm_free(m);
}

/*---- smaller circuits (tests/fixtures/elec) ----*/

static void test_current_source(void)
{
    const char *cols[] = { "v", "i" };
    Trace tr;
    Model *m = run("tests/fixtures/elec/current_source.json", NULL, cols, 2, &tr);
    if (!m)
        return;
    /* 1.5 A through the source p -> n, out of n into R = 2: +3 V across R, 1.5 A through R p->n */
    CHECK_REL(tr.y[0][tr.n - 1], 3.0, 1e-12);
    CHECK_REL(tr.y[1][tr.n - 1], 1.5, 1e-12);
    CHECK_REL(tr.y[0][0], 3.0, 1e-12);
    CHECK_REL(rm_final(m, "Scope", "i"), 1.5, 1e-12);
    CHECK(isnan(rm_final(m, "Scope", "no such column")));
    tr_free(&tr);
    rm_free(m);
}

static void test_lc_tank(void)
{
    const double L = 1e-3, C = 1e-5, v0 = 5, i0 = 0.2, w0 = 1 / sqrt(L * C);
    const char *cols[] = { "vC" };
    Trace tr;
    Model *m = run("tests/fixtures/elec/lc_tank.json", NULL, cols, 1, &tr);
    if (!m)
        return;
    /* C dv/dt = -i (i flows p->n through the inductor), L di/dt = v:
     * v = v0 cos w0 t - i0 sqrt(L/C) sin w0 t */
    double amp = hypot(v0, i0 * sqrt(L / C)), e = 0;
    for (size_t j = 0; j < tr.n; j++) {
        double t = tr.t[j];
        e = fmax(e, fabs(tr.y[0][j] - (v0 * cos(w0 * t) - i0 * sqrt(L / C) * sin(w0 * t))));
    }
    CHECK_NEAR(e, 0, 1e-5 * amp);
    CHECK_NEAR(tr.y[0][0], v0, 1e-9);
    tr_free(&tr);
    rm_free(m);
}

static void test_switch_rc(void)
{
    const double V = 10, RC = 1000 * 1e-4, ton = 0.05, toff = 0.2;
    const char *cols[] = { "vC" };
    Trace tr;
    Model *m = run("tests/fixtures/elec/switch_rc.json", NULL, cols, 1, &tr);
    if (!m)
        return;
    double e = 0;
    for (size_t j = 0; j < tr.n; j++) {
        double t = tr.t[j], ex;
        if (t <= ton)
            ex = 0;
        else if (t <= toff)
            ex = V * (1 - exp(-(t - ton) / RC));
        else
            ex = V * (1 - exp(-(toff - ton) / RC));    /* open: the capacitor holds */
        e = fmax(e, fabs(tr.y[0][j] - ex));
    }
    CHECK_NEAR(e, 0, 1e-6 * V);
    CHECK_REL(tr.y[0][tr.n - 1], V * (1 - exp(-(toff - ton) / RC)), 1e-6);
    tr_free(&tr);
    rm_free(m);
}

/* A sine gate is zero only at isolated instants: always closed. */
static void test_switch_sine_gate(void)
{
    const char *cols[] = { "i", "g" };
    Trace tr;
    Model *m = run("tests/fixtures/elec/switch_sine_gate.json", NULL, cols, 2, &tr);
    if (!m)
        return;
    double e = 0;
    int sign_changes = 0;
    for (size_t j = 0; j < tr.n; j++) {
        if (tr.t[j] > 1e-9)                  /* at t = 0 the gate is exactly 0 */
            e = fmax(e, fabs(tr.y[0][j] - 10.0 / 4));
        sign_changes += j > 0 && tr.y[1][j - 1] * tr.y[1][j] < 0;
    }
    CHECK_NEAR(e, 0, 1e-12);
    CHECK(sign_changes >= 3);            /* the gate did cross zero */
    tr_free(&tr);
    rm_free(m);
}

static void test_diode_vf_ron(void)
{
    const double V = 10, w = 100, Vf = 0.7, Ron = 1, R = 9;
    const char *cols[] = { "i" };
    Trace tr;
    Model *m = run("tests/fixtures/elec/diode_vf_ron.json", NULL, cols, 1, &tr);
    if (!m)
        return;
    double e = 0, imax = 0, ton = NAN;
    for (size_t j = 1; j < tr.n && isnan(ton); j++)
        if (tr.t[j] == tr.t[j - 1] && tr.t[j] > 0)
            ton = tr.t[j];                       /* the first event after the start */
    for (size_t j = 0; j < tr.n; j++) {
        double vs = V * sin(w * tr.t[j]);
        double ex = vs > Vf ? (vs - Vf) / (Ron + R) : 0;
        /* at the switching instants either side is right */
        if (fabs(vs - Vf) > 1e-6)
            e = fmax(e, fabs(tr.y[0][j] - ex));
        imax = fmax(imax, tr.y[0][j]);
    }
    CHECK_NEAR(e, 0, 1e-9);
    CHECK_REL(imax, (V - Vf) / (Ron + R), 1e-6);
    /* the current rises continuously from 0: it turns on where vs = Vf */
    CHECK_NEAR(ton, asin(Vf / V) / w, 1e-9);
    tr_free(&tr);
    rm_free(m);
}

/*---- errors ----*/

/* Run a model that must fail; the messages it printed. */
static const char *run_err(const char *path, RmCapture *cap)
{
    rm_capture_begin(cap);
    Model *m = rm_run(path, NULL, NAN, &cap->d);
    CHECK(m == NULL);
    rm_free(m);
    const char *msg = rm_capture_end(cap);
    CHECK(cap->d.n_err > 0);
    return msg;
}

static void test_errors(void)
{
    RmCapture cap;
    const char *msg = run_err("tests/fixtures/elec/err_inductance.json", &cap);
    CHECK_HAS(msg, "tests/fixtures/elec/err_inductance.json:7:");
    CHECK_HAS(msg, "block 'L1'");
    CHECK_HAS(msg, "parameter 'L'");
    CHECK_HAS(msg, "inductance must be > 0");
    free(cap.buf);

    msg = run_err("tests/fixtures/elec/err_capacitance.json", &cap);
    CHECK_HAS(msg, "err_capacitance.json:8:47:");
    CHECK_HAS(msg, "block 'C1'");
    CHECK_HAS(msg, "parameter 'C'");
    CHECK_HAS(msg, "capacitance must be > 0");
    free(cap.buf);

    msg = run_err("tests/fixtures/elec/err_resistance.json", &cap);
    CHECK_HAS(msg, "err_resistance.json:6:");
    CHECK_HAS(msg, "block 'R1'");
    CHECK_HAS(msg, "parameter 'R'");
    free(cap.buf);

    /* network structure: the message names the blocks involved */
    msg = run_err("tests/fixtures/elec/err_parallel_sources.json", &cap);
    CHECK_HAS(msg, "err_parallel_sources.json");
    CHECK_HAS(msg, "'V1'");
    CHECK_HAS(msg, "'V2'");
    free(cap.buf);

    msg = run_err("tests/fixtures/elec/err_diode_ron.json", &cap);
    CHECK_HAS(msg, "err_diode_ron.json:6:");
    CHECK_HAS(msg, "block 'D1'");
    CHECK_HAS(msg, "parameter 'Ron'");
    CHECK_HAS(msg, "finite");
    free(cap.buf);

    /* a topology reached at run time: the message says when and who switched */
    msg = run_err("tests/fixtures/elec/err_source_shorted.json", &cap);
    CHECK_HAS(msg, "at t = 0.5 s");
    CHECK_HAS(msg, "'S1'");
    CHECK_HAS(msg, "'V1'");
    free(cap.buf);

    msg = run_err("tests/fixtures/elec/err_isrc_inductor.json", &cap);
    CHECK_HAS(msg, "'L1'");
    CHECK_HAS(msg, "'Is'");
    free(cap.buf);
}

int main(void)
{
    test_rlc();
    test_rectifier();
    test_current_source();
    test_lc_tank();
    test_switch_rc();
    test_switch_sine_gate();
    test_diode_vf_ron();
    test_errors();
    return MT_DONE();
}
