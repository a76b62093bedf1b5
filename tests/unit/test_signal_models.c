/* test_signal_models.c: the sources, signal and discrete blocks run in whole
 * models (models/examples/) against closed forms: the integral of a sine, a
 * first-order transfer function's step response, discrete integrators at
 * their hits, a limited integrator's hit and release times, a comparator
 * driving a switch (switching located to 1e-9 s), vector widths through
 * Mux/Demux/Sum/Gain/Product, a vector integrator, output rates feeding a
 * physical source; the engine's algebraic-loop
 * and chattering errors; and the errors a user can reach with these blocks
 * (message fragments and positions).  Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"

#include <unistd.h>

#define EX "models/examples/"

typedef struct { size_t n; double *t, *y; } Col;

/* Run a model quietly; NULL (and the messages printed) if it failed. */
static Model *run(const char *path)
{
    RmCapture cap;
    rm_capture_begin(&cap);
    Model *m = rm_run(path, NULL, NAN, &cap.d);
    const char *msg = rm_capture_end(&cap);
    if (!m || cap.d.n_err)
        fprintf(stderr, "%s:\n%s", path, msg);
    CHECK(m != NULL);
    CHECK(cap.d.n_err == 0);
    free(cap.buf);
    return m;
}

/* Scope "Scope" column `heading` with its time column. */
static Col col(const Model *m, const char *heading)
{
    Col c = { 0 };
    size_t n = 0;
    c.t = rm_col(m, "Scope", "time", &c.n);
    c.y = rm_col(m, "Scope", heading, &n);
    if (!c.y)
        fprintf(stderr, "no column '%s'\n", heading);
    CHECK(c.t && c.y && n == c.n && c.n > 1);
    if (!c.t || !c.y || n != c.n)
        c.n = 0;
    return c;
}

static void col_free(Col *c)
{
    free(c->t);
    free(c->y);
}

/* Value of the last sample at or before tq (after the jump at an event). */
static double at(const Col *c, double tq)
{
    double v = NAN;
    for (size_t i = 0; i < c->n && c->t[i] <= tq; i++)
        v = c->y[i];
    return v;
}

/* Time of the first sample from index `from` on whose value is exactly v (-1 if none). */
static double first_eq(const Col *c, size_t from, double v, size_t *idx)
{
    for (size_t i = from; i < c->n; i++)
        if (c->y[i] == v) {
            if (idx)
                *idx = i;
            return c->t[i];
        }
    return -1;
}

/* Time of the last sample whose value is v (to round-off), before time tmax. */
static double last_eq(const Col *c, double v, double tmax)
{
    double t = -1;
    for (size_t i = 0; i < c->n && c->t[i] < tmax; i++)
        if (fabs(c->y[i] - v) <= 1e-12 * fabs(v))
            t = c->t[i];
    return t;
}

/*---- continuous models ----*/

static void test_sine_integral(void)
{
    Model *m = run(EX "sine_integral.json");
    if (!m)
        return;
    Col u = col(m, "u"), x = col(m, "x");
    double eu = 0, ex = 0;
    for (size_t i = 0; i < x.n; i++) {
        double t = x.t[i];
        eu = fmax(eu, fabs(u.y[i] - (2 * sin(3 * t + 0.4) + 0.5)));
        ex = fmax(ex, fabs(x.y[i] - (1 + 0.5 * t + 2.0 / 3 * (cos(0.4) - cos(3 * t + 0.4)))));
    }
    CHECK_NEAR(eu, 0, 1e-12);
    CHECK_NEAR(ex, 0, 1e-6);
    CHECK_NEAR(x.t[x.n - 1], 5, 1e-12);
    CHECK_NEAR(rm_final(m, "Scope", "x"), 1 + 2.5 + 2.0 / 3 * (cos(0.4) - cos(15.4)), 1e-6);
    col_free(&u);
    col_free(&x);
    rm_free(m);
}

/* 2/(0.5 s + 1), (s + 3)/(s + 1) and 4/2 after a unit step at t = 0.5. */
static void test_tf_step(void)
{
    Model *m = run(EX "tf_step.json");
    if (!m)
        return;
    Col u = col(m, "u"), y = col(m, "y"), z = col(m, "z"), g = col(m, "g");
    double ey = 0, ez = 0, eg = 0;
    for (size_t i = 0; i < y.n; i++) {
        double t = y.t[i];
        eg = fmax(eg, fabs(g.y[i] - 2 * u.y[i]));     /* the static 4/2, sample by sample */
        if (t < 0.5 - 1e-12) {
            ey = fmax(ey, fabs(y.y[i]));
            ez = fmax(ez, fabs(z.y[i]));
        } else if (t > 0.5 + 1e-12) {
            ey = fmax(ey, fabs(y.y[i] - 2 * (1 - exp(-2 * (t - 0.5)))));
            ez = fmax(ez, fabs(z.y[i] - (3 - 2 * exp(-(t - 0.5)))));
        }
    }
    CHECK_NEAR(ey, 0, 1e-6);
    CHECK_NEAR(ez, 0, 1e-6);
    CHECK_NEAR(eg, 0, 0);
    /* the step is hit exactly; the lead-lag passes it straight through */
    size_t k = 0;
    CHECK_NEAR(first_eq(&z, 0, 1, &k), 0.5, 1e-12);
    CHECK(k > 0 && z.y[k - 1] == 0 && z.t[k - 1] == z.t[k]);
    CHECK_NEAR(rm_final(m, "Scope", "y"), 2 * (1 - exp(-7)), 1e-6);
    col_free(&u);
    col_free(&y);
    col_free(&z);
    col_free(&g);
    rm_free(m);
}

/* u = t, T = 0.1: forward y[k] = T^2 k(k-1)/2, backward T^2 k(k+1)/2,
 * trapezoidal (x0 = 1) 1 + T^2 k^2/2; the hold (offset 0.05) and the delay. */
static void test_discrete(void)
{
    Model *m = run(EX "discrete.json");
    if (!m)
        return;
    Col f = col(m, "forward"), b = col(m, "backward"), tr = col(m, "trapezoidal");
    Col h = col(m, "hold"), d = col(m, "delay");
    for (int k = 0; k <= 9; k++) {
        double tm = 0.1 * k + 0.05 - 1e-6;    /* inside the k-th period, before the hold's hit */
        CHECK_NEAR(at(&f, tm), 0.005 * k * (k - 1), 1e-12);
        CHECK_NEAR(at(&b, tm), 0.005 * k * (k + 1), 1e-12);
        CHECK_NEAR(at(&tr, tm), 1 + 0.005 * k * k, 1e-12);
        CHECK_NEAR(at(&d, tm), k == 0 ? -2 : 0.1 * (k - 1), 1e-12);
        CHECK_NEAR(at(&h, tm), k == 0 ? -1 : 0.1 * k - 0.05, 1e-12);
        CHECK_NEAR(at(&h, tm + 0.05), 0.1 * k + 0.05, 1e-12);
    }
    /* the hold jumps exactly at its first hit, both sides recorded */
    size_t i = 0;
    CHECK_NEAR(first_eq(&h, 0, 0.05, &i), 0.05, 1e-12);
    CHECK(i > 0 && h.y[i - 1] == -1);
    CHECK_NEAR(rm_final(m, "Scope", "trapezoidal"), 1 + 0.005 * 100, 1e-12);
    col_free(&f);
    col_free(&b);
    col_free(&tr);
    col_free(&h);
    col_free(&d);
    rm_free(m);
}

/* x' = cos t held in [-0.5, 0.5]: hits 0.5 at pi/6, leaves at pi/2, hits
 * -0.5 at pi, leaves at 3 pi/2. */
static void test_limited_integrator(void)
{
    Model *m = run(EX "limited_integrator.json");
    if (!m)
        return;
    Col x = col(m, "x");
    const double pi = M_PI;
    double e = 0, over = 0;
    for (size_t i = 0; i < x.n; i++) {
        double t = x.t[i], ex;
        if (t < pi / 6) ex = sin(t);
        else if (t < pi / 2) ex = 0.5;
        else if (t < pi) ex = sin(t) - 0.5;
        else if (t < 1.5 * pi) ex = -0.5;
        else ex = sin(t) + 0.5;
        e = fmax(e, fabs(x.y[i] - ex));
        over = fmax(over, fabs(x.y[i]) - 0.5);   /* only the sample before a hit */
    }
    CHECK_NEAR(e, 0, 1e-6);
    CHECK(over < 1e-9);
    CHECK_NEAR(first_eq(&x, 0, 0.5, NULL), pi / 6, 1e-9);
    CHECK_NEAR(first_eq(&x, 0, -0.5, NULL), pi, 1e-9);
    CHECK_NEAR(last_eq(&x, 0.5, 3), pi / 2, 1e-6);
    CHECK_NEAR(last_eq(&x, -0.5, 6), 1.5 * pi, 1e-6);
    col_free(&x);
    rm_free(m);
}

/* sin t >= 0.5 -> Switch selects +10: on at pi/6, off at 5 pi/6. */
static void test_relational_switch(void)
{
    Model *m = run(EX "relational_switch.json");
    if (!m)
        return;
    Col y = col(m, "y"), cmp = col(m, "compare");
    size_t on = 0, off = 0;
    double t_on = first_eq(&y, 0, 10, &on);
    double t_off = first_eq(&y, on, -10, &off);
    CHECK_NEAR(t_on, M_PI / 6, 1e-9);
    CHECK_NEAR(t_off, 5 * M_PI / 6, 1e-9);
    CHECK(on > 0 && y.y[on - 1] == -10 && y.t[on - 1] == y.t[on]);   /* both sides kept */
    CHECK(off > 0 && y.y[off - 1] == 10 && y.t[off - 1] == y.t[off]);
    CHECK_NEAR(first_eq(&cmp, 0, 1, NULL), M_PI / 6, 1e-9);
    int bad = 0;
    for (size_t i = 0; i < y.n; i++) {
        double t = y.t[i];
        if (fabs(t - M_PI / 6) > 1e-9 && fabs(t - 5 * M_PI / 6) > 1e-9)
            bad += y.y[i] != (sin(t) >= 0.5 ? 10 : -10) || cmp.y[i] != (sin(t) >= 0.5);
    }
    CHECK(bad == 0);
    col_free(&y);
    col_free(&cmp);
    rm_free(m);
}

/* 2 sin t through Saturation [-0.5, 1], abs, sign (starting exactly at 0) and square. */
static void test_nonlinear(void)
{
    Model *m = run(EX "nonlinear.json");
    if (!m)
        return;
    Col s = col(m, "sat"), a = col(m, "abs"), g = col(m, "sign"), q = col(m, "square");
    double es = 0, ea = 0, eq = 0;
    int bad_sign = 0;
    for (size_t i = 0; i < s.n; i++) {
        double t = s.t[i], u = 2 * sin(t);
        es = fmax(es, fabs(s.y[i] - fmin(fmax(u, -0.5), 1)));
        ea = fmax(ea, fabs(a.y[i] - fabs(u)));
        eq = fmax(eq, fabs(q.y[i] - u * u));
        double k = t / M_PI;
        if (fabs(k - floor(k + 0.5)) * M_PI > 1e-9)
            bad_sign += g.y[i] != (u > 0 ? 1 : -1);
    }
    CHECK_NEAR(es, 0, 1e-9);
    CHECK_NEAR(ea, 0, 1e-9);
    CHECK_NEAR(eq, 0, 1e-9);
    CHECK(bad_sign == 0);
    CHECK_NEAR(g.y[0], 0, 0);                        /* sign(0) at t = 0 */
    CHECK_NEAR(first_eq(&s, 0, 1, NULL), asin(0.5), 1e-9);
    CHECK_NEAR(last_eq(&s, 1, 3), M_PI - asin(0.5), 1e-9);
    CHECK_NEAR(first_eq(&s, 0, -0.5, NULL), M_PI + asin(0.25), 1e-9);
    col_free(&s);
    col_free(&a);
    col_free(&g);
    col_free(&q);
    rm_free(m);
}

static void test_vector_widths(void)
{
    Model *m = run(EX "vector_widths.json");
    if (!m)
        return;
    const struct { const char *col; double v; } ex[] = {
        { "mux[1]", 1 }, { "mux[2]", 2 }, { "mux[3]", 3 },
        { "gain[1]", 1 }, { "gain[2]", 20 }, { "gain[3]", 300 },
        { "diff:a", 19 }, { "diff:b", 299 }, { "total", 320 }, { "neg", -320 },
        { "ratio[1]", 20 }, { "ratio[2]", 300 }, { "prod", 6000 },
        { "typed[1]", 1 }, { "typed[2]", 2 }, { "typed[3]", 3 }, { "inv", 1.0 / 6000 },
        { "count[1]", 2 }, { "count[2]", 22 }, { "count[3]", 303 },
    };
    for (int k = 0; k < COUNT(ex); k++) {
        double v = rm_final(m, "Scope", ex[k].col);
        if (v != ex[k].v)
            fprintf(stderr, "column %s\n", ex[k].col);
        CHECK_NEAR(v, ex[k].v, 0);
    }
    CHECK(m->n_scope == 1 && m->scope[0].n_cols == COUNT(ex));
    rm_free(m);
}

static void test_vector_integrator(void)
{
    Model *m = run(EX "vector_integrator.json");
    if (!m)
        return;
    CHECK_NEAR(rm_final(m, "Scope", "x:a"), 2, 1e-9);
    CHECK_NEAR(rm_final(m, "Scope", "x:b"), -3, 1e-9);
    CHECK_NEAR(rm_final(m, "Scope", "x:c"), 8, 1e-9);
    CHECK_NEAR(rm_final(m, "Scope", "lag:p"), 1 - exp(-2), 1e-7);
    CHECK_NEAR(rm_final(m, "Scope", "lag:q"), 2 * (1 - exp(-2)), 1e-7);
    Col p = col(m, "lag:q");
    double e = 0;
    for (size_t i = 0; i < p.n; i++)
        e = fmax(e, fabs(p.y[i] - 2 * (1 - exp(-p.t[i]))));
    CHECK_NEAR(e, 0, 1e-7);
    col_free(&p);
    rm_free(m);
}

/* A voltage source across a 1 F capacitor: the current is dv/dt, which the
 * network takes from the output rates of Sine, Ramp, Clock, Constant, Mux,
 * Gain, Demux, Product, Integrator, TransferFunction and Sum. */
static void test_source_rates(void)
{
    Model *m = run(EX "source_rates.json");
    if (!m)
        return;
    Col v = col(m, "v"), i = col(m, "i");
    double ev = 0, ei = 0;
    for (size_t k = 0; k < v.n; k++) {
        double t = v.t[k], s = sin(2 * t), r = 1 + 3 * t;
        ev = fmax(ev, fabs(v.y[k] - (s * r + 4 - t + t * t / 2 + t - 1 + exp(-t))));
        ei = fmax(ei, fabs(i.y[k] - (2 * cos(2 * t) * r + 3 * s - 1 + t + 1 - exp(-t))));
    }
    CHECK_NEAR(ev, 0, 1e-7);
    CHECK_NEAR(ei, 0, 1e-6);
    col_free(&v);
    col_free(&i);
    rm_free(m);
}

/*---- the engine's errors on example models ----*/

/* Read, compile and run a model that must fail; 1 if it did.  Not rm_run:
 * model_compile owns the Diagram and frees it on failure, which rm_run then
 * frees again. */
static int must_fail(const char *path, DiagList *d)
{
    Diagram *dg = dgm_read(path, d);
    Model *m = dg ? model_compile(dg, NULL, 0, d) : NULL;
    SimOpts o = { .stop = NAN, .progress = 0 };
    int rc = m ? sim_run(m, &o) : -1;
    rm_free(m);
    return rc != 0;
}

static const char *run_fail(const char *path, RmCapture *cap)
{
    rm_capture_begin(cap);
    CHECK(must_fail(path, &cap->d));
    const char *msg = rm_capture_end(cap);
    CHECK(cap->d.n_err > 0);
    return msg;
}

static void test_engine_errors(void)
{
    RmCapture cap;
    const char *msg = run_fail(EX "err_algebraic_loop.json", &cap);
    CHECK_HAS(msg, "algebraic loop");
    CHECK_HAS(msg, "'Loop sum'");
    CHECK_HAS(msg, "'Forward gain'");
    CHECK_HAS(msg, "'Feedback gain'");
    CHECK(!strstr(msg, "'Input'"));     /* not on the loop */
    CHECK_HAS(msg, "err_algebraic_loop.json");
    free(cap.buf);

    msg = run_fail(EX "err_chattering.json", &cap);
    CHECK_HAS(msg, "chattering");
    CHECK_HAS(msg, "'Compare'");
    CHECK_HAS(msg, "t = 0.5");
    free(cap.buf);
}

/*---- errors a user can reach ----*/

static char tmpdir[64];

/* Write `json` to a model file, run it, and return its messages (static). */
static const char *fails(const char *json)
{
    static char out[8192];
    char path[128];
    snprintf(path, sizeof path, "%s/model.json", tmpdir);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (!f)
        return "";
    fputs(json, f);
    fclose(f);
    RmCapture cap;
    rm_capture_begin(&cap);
    int failed = must_fail(path, &cap.d);
    snprintf(out, sizeof out, "%s", rm_capture_end(&cap));
    CHECK(failed);
    CHECK(cap.d.n_err > 0);
    if (!failed)
        fprintf(stderr, "model ran but should have failed:\n%s\n", json);
    free(cap.buf);
    remove(path);
    return out;
}

/* "model.json:L:" where L is the line of the first occurrence of `mark`. */
static const char *line_of(const char *json, const char *mark)
{
    static char buf[64];
    const char *p = strstr(json, mark);
    int line = 1;
    for (const char *q = json; p && q < p; q++)
        line += *q == '\n';
    snprintf(buf, sizeof buf, "model.json:%d:", p ? line : -1);
    return buf;
}

#define HEAD "{ \"flange\": 1, \"name\": \"bad\", \"simulation\": { \"stop\": 1 },\n  \"blocks\": [\n"

static void test_user_errors(void)
{
    const char *j, *msg;

    /* width mismatches name both sizes */
    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"C\", \"value\": [1, 2, 3] },\n"
        "    { \"type\": \"Gain\", \"name\": \"G\",\n      \"K\": [1, 2] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"C\", \"to\": \"G\" } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "block 'G'");
    CHECK_HAS(msg, "parameter 'K': has 2 elements but input 1 has width 3");
    CHECK_HAS(msg, line_of(j, "\"K\""));

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"Constant\", \"name\": \"B\", \"value\": [1, 2, 3] },\n"
        "    { \"type\": \"Sum\", \"name\": \"S\", \"signs\": \"+-\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"S.1\" }, { \"from\": \"B\", \"to\": \"S.2\" } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "block 'S'");
    CHECK_HAS(msg, "input 2 has width 3 but input 1 has width 2");
    CHECK_HAS(msg, line_of(j, "\"Sum\""));

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2, 3] },\n"
        "    { \"type\": \"Switch\", \"name\": \"Sw\", \"threshold\": [1, 2] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": [\"Sw.1\", \"Sw.2\", \"Sw.3\"] } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "parameter 'threshold': has 2 elements but input 1 has width 3");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"Mux\", \"name\": \"M\", \"width\": [2, 1] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": [\"M.1\", \"M.2\"] } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "block 'M'");
    CHECK_HAS(msg, "needs width 2");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"Demux\", \"name\": \"D\", \"width\": [1, 2] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"D\" } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "block 'D'");
    CHECK_HAS(msg, "needs width 3");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2, 3] },\n"
        "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [\"v\"],\n      \"traces\": [[\"a\", \"b\"]] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"Sc.v\" } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "plot 'v' has 2 trace names but its input has width 3");
    CHECK_HAS(msg, line_of(j, "\"traces\""));

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"Integrator\", \"name\": \"I\", \"x0\": [0, 0, 0] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"I\" } ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "parameter 'x0': has 3 elements but input 1 has width 2");

    /* bad parameters */
    j = HEAD "    { \"type\": \"Sum\", \"name\": \"S\",\n      \"signs\": \"+*\" }\n  ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "parameter 'signs': unexpected '*' at position 2");
    CHECK_HAS(msg, line_of(j, "\"signs\""));

    j = HEAD "    { \"type\": \"Sum\", \"name\": \"S\", \"signs\": \"||\" }\n  ] }\n";
    CHECK_HAS(fails(j), "has no operators");

    j = HEAD "    { \"type\": \"Product\", \"name\": \"P\", \"ops\": \"*-\" }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'ops': unexpected '-' at position 2");

    j = HEAD "    { \"type\": \"TransferFunction\", \"name\": \"H\",\n      \"num\": [1, 2, 3], \"den\": [1, 1] }\n  ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "parameter 'num': improper transfer function: the numerator has degree 2 but "
              "the denominator only 1");
    CHECK_HAS(msg, line_of(j, "\"num\""));

    j = HEAD "    { \"type\": \"TransferFunction\", \"name\": \"H\", \"den\": [0, 1] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'den': the leading coefficient must be nonzero");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"TransferFunction\", \"name\": \"H\", \"den\": [1, 2, 1], \"x0\": [1, 2, 3] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"H\" } ] }\n";
    CHECK_HAS(fails(j), "parameter 'x0': has 3 elements; give 1, 2 (one per state)");

    j = HEAD "    { \"type\": \"Saturation\", \"name\": \"L\", \"upper\": 1, \"lower\": 2 }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'lower': element 1: lower limit 2 is above the upper limit 1");

    j = HEAD "    { \"type\": \"Integrator\", \"name\": \"I\", \"x0\": 2, \"upper\": 1 }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'x0': element 1 is 2, outside the limits [-inf, 1]");

    j = HEAD "    { \"type\": \"Mux\", \"name\": \"M\", \"width\": 1.5 }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'width': element 1 is 1.5; widths and port counts are positive integers");

    j = HEAD "    { \"type\": \"Demux\", \"name\": \"D\", \"width\": 0 }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'width'");

    j = HEAD "    { \"type\": \"ZeroOrderHold\", \"name\": \"Z\",\n      \"Ts\": [0.1, 0.2] }\n  ] }\n";
    msg = fails(j);
    CHECK_HAS(msg, "parameter 'Ts': the offset 0.2 must lie in [0, period) = [0, 0.1)");
    CHECK_HAS(msg, line_of(j, "\"Ts\""));

    j = HEAD "    { \"type\": \"UnitDelay\", \"name\": \"U\", \"Ts\": 0 }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'Ts': the sample period must be positive and finite (got 0)");

    j = HEAD "    { \"type\": \"DiscreteIntegrator\", \"name\": \"U\", \"Ts\": [1, 2, 3] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'Ts': has 3 elements; give a period or [period offset]");

    j = HEAD "    { \"type\": \"UnitDelay\", \"name\": \"U\" }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'Ts' is required");

    j = HEAD "    { \"type\": \"RelationalOperator\", \"name\": \"R\", \"operator\": \"=>\" }\n  ] }\n";
    CHECK_HAS(fails(j), "'=>' is not one of");

    j = HEAD "    { \"type\": \"DiscreteIntegrator\", \"name\": \"U\", \"Ts\": 1, \"method\": \"euler\" }\n  ] }\n";
    CHECK_HAS(fails(j), "'euler' is not one of forward|backward|trapezoidal");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\" }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'inputs' is required");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [\"a\", \"a\"] }\n  ] }\n";
    CHECK_HAS(fails(j), "label 'a' appears twice");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [\"a\"], \"traces\": [null, null] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'traces': has 2 items but the scope has 1 plots");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [\"a\", \"b\"], \"ymin\": [0, 1, 2] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'ymin': has 1x3 elements; give a scalar or a vector of 2");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [\"a\"], \"ymin\": 1, \"ymax\": 0 }\n  ] }\n";
    CHECK_HAS(fails(j), "plot 'a': ymax 0 is not above ymin 1");

    j = HEAD "    { \"type\": \"Step\", \"name\": \"St\", \"before\": [1, 2], \"after\": [1, 2, 3] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'after': has 3 elements but 'before' has 2");

    j = HEAD "    { \"type\": \"Constant\", \"name\": \"C\", \"value\": [] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'value'");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"Gain\", \"name\": \"G\", \"K\": [] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"G\" } ] }\n";
    CHECK_HAS(fails(j), "parameter 'K': must not be empty");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2, 3] },\n"
        "    { \"type\": \"UnitDelay\", \"name\": \"U\", \"Ts\": 0.1, \"x0\": [1, 2] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"U\" } ] }\n";
    CHECK_HAS(fails(j), "parameter 'x0': has 2 elements but the input has width 3");

    j = HEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"TransferFunction\", \"name\": \"H\", \"num\": 3, \"den\": 2, \"x0\": 1 }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"H\" } ] }\n";
    CHECK_HAS(fails(j), "parameter 'x0': a transfer function of order 0 has no states");

    j = HEAD "    { \"type\": \"TransferFunction\", \"name\": \"H\", \"den\": \"[1 inf]\" }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'den': element 2 is not finite");

    j = HEAD "    { \"type\": \"Sum\", \"name\": \"S\", \"signs\": \"1001\" }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'signs': 1001 inputs is too many");

    j = HEAD "    { \"type\": \"Mux\", \"name\": \"M\", \"width\": 5000 }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'width': 5000 ports is too many");

    j = HEAD "    { \"type\": \"Saturation\", \"name\": \"L\", \"upper\": [1, 2], \"lower\": [0, 0, 0] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'lower': has 3 elements but 'upper' has 2");

    j = HEAD "    { \"type\": \"Integrator\", \"name\": \"I\", \"x0\": [0, 0], \"upper\": [1, 1, 1] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'x0': has 2 elements but the limits have 3");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [] }\n  ] }\n";
    CHECK_HAS(fails(j), "parameter 'inputs': give at least one plot label");

    j = HEAD "    { \"type\": \"Scope\", \"name\": \"Sc\", \"inputs\": [\"a\"], \"traces\": [[\"x\", \"x\"]] }\n  ] }\n";
    CHECK_HAS(fails(j), "plot 'a': trace name 'x' appears twice");
}

int main(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/flange_sigXXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    test_sine_integral();
    test_tf_step();
    test_discrete();
    test_limited_integrator();
    test_relational_switch();
    test_nonlinear();
    test_vector_widths();
    test_vector_integrator();
    test_source_rates();
    test_engine_errors();
    test_user_errors();
    rmdir(tmpdir);
    return MT_DONE();
}
