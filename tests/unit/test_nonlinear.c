/* test_nonlinear.c: the nonlinear blocks against formulas evaluated here:
 * MinMax (and the min-max zero-sequence injection), Fcn (values, speed
 * path, errors pointing into the expression), Lookup1D and Lookup2D at
 * interior and exterior points with both extrapolations and with their
 * breakpoints located, DeadZone, Relay switching points, RateLimiter ramp
 * slopes (continuous and sampled), LogicalOperator; and the errors a user
 * can reach, with their positions.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

#include "expr.h"

#define HEAD(stop, tol) "{ \"flange\": 1, \"name\": \"t\", \"simulation\": { \"stop\": " #stop \
    ", \"reltol\": " #tol " },\n  \"blocks\": [\n"

/* Is there a recorded sample within tol of time t? */
static int sample_near(const Col *c, double t, double tol)
{
    for (size_t i = 0; i < c->n; i++)
        if (fabs(c->t[i] - t) <= tol)
            return 1;
    return 0;
}

/*---- MinMax ----*/

static void test_minmax(void)
{
    Model *m = lt_run(HEAD(7, 1e-8)
        "    { \"type\": \"Sine\", \"name\": \"v\", \"amplitude\": 1, \"frequency\": 1,\n"
        "      \"phase\": \"[0, -2*pi/3, 2*pi/3]\" },\n"
        "    { \"type\": \"MinMax\", \"name\": \"Max\", \"function\": \"max\" },\n"
        "    { \"type\": \"MinMax\", \"name\": \"Min\", \"function\": \"min\" },\n"
        "    { \"type\": \"Sum\", \"name\": \"s\", \"signs\": \"++\" },\n"
        "    { \"type\": \"Gain\", \"name\": \"v0\", \"K\": -0.5 },\n"
        "    { \"type\": \"Constant\", \"name\": \"c\", \"value\": 0.2 },\n"
        "    { \"type\": \"MinMax\", \"name\": \"EW\", \"function\": \"min\", \"inputs\": 2 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"v\", \"max\", \"min\", \"v0\", \"ew\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"v\", \"to\": [\"Max\", \"Min\", \"S.v\", \"EW.1\"] },\n"
        "    { \"from\": \"Max\", \"to\": [\"s.1\", \"S.max\"] }, { \"from\": \"Min\", \"to\": [\"s.2\", \"S.min\"] },\n"
        "    { \"from\": \"s\", \"to\": \"v0\" }, { \"from\": \"v0\", \"to\": \"S.v0\" },\n"
        "    { \"from\": \"c\", \"to\": \"EW.2\" }, { \"from\": \"EW\", \"to\": \"S.ew\" } ] }\n");
    if (!m)
        return;
    Col mx = lt_col(m, "S", "max"), mn = lt_col(m, "S", "min"), v0 = lt_col(m, "S", "v0");
    double emx = 0, emn = 0, ev0 = 0, eew = 0;
    for (size_t i = 0; i < mx.n; i++) {
        double t = mx.t[i], a = sin(t), b = sin(t - 2 * M_PI / 3), c = sin(t + 2 * M_PI / 3);
        double hi = fmax(a, fmax(b, c)), lo = fmin(a, fmin(b, c));
        emx = fmax(emx, fabs(mx.y[i] - hi));
        emn = fmax(emn, fabs(mn.y[i] - lo));
        ev0 = fmax(ev0, fabs(v0.y[i] + 0.5 * (hi + lo)));
    }
    static const double ph[3] = { 0, -2 * M_PI / 3, 2 * M_PI / 3 };
    for (int k = 0; k < 3; k++) {
        char h[16];
        snprintf(h, sizeof h, "ew[%d]", k + 1);
        Col e = lt_col(m, "S", h);
        for (size_t i = 0; i < e.n; i++)   /* element-wise, the constant broadcast */
            eew = fmax(eew, fabs(e.y[i] - fmin(sin(e.t[i] + ph[k]), 0.2)));
        col_free(&e);
    }
    CHECK_NEAR(emx, 0, 1e-9);
    CHECK_NEAR(emn, 0, 1e-9);
    CHECK_NEAR(ev0, 0, 1e-9);
    CHECK_NEAR(eew, 0, 1e-9);
    /* sin t = sin(t + 2pi/3) at t = pi/6: a takes over from c, located */
    CHECK(sample_near(&mx, M_PI / 6, 1e-9));
    CHECK(sample_near(&mx, M_PI / 6 + 2 * M_PI / 3, 1e-9));   /* b takes over from a */
    col_free(&mx);
    col_free(&mn);
    col_free(&v0);
    rm_free(m);
}

/*---- Fcn ----*/

static double fcn_ref(double u1, double u2)
{
    double K = 0.75, V[3] = { 1, 2.5, 4 };
    double md = fmod(u2, 1);
    if (md < 0)
        md += 1;
    return sqrt(u1 * u1 + K) * atan2(u2, 2) + fmax(u1, 0.5) - md + V[1] * u1 * (u2 > 1.5) +
           pow(fabs(u1), 1.5) - V[2] / 2;
}

static void test_fcn(void)
{
    Model *m = lt_run("{ \"flange\": 1, \"name\": \"t\", \"simulation\": { \"stop\": 3 },\n"
        "  \"variables\": { \"K\": 0.75, \"V\": [1, 2.5, 4] },\n  \"blocks\": [\n"
        "    { \"type\": \"Sine\", \"name\": \"s\", \"amplitude\": 2, \"frequency\": 2 },\n"
        "    { \"type\": \"Clock\", \"name\": \"t\" },\n"
        "    { \"type\": \"Mux\", \"name\": \"u\" },\n"
        "    { \"type\": \"Fcn\", \"name\": \"F\", \"expr\": \"sqrt(u(1)^2 + K) * atan2(u(end), 2) + max(u(1), 0.5)"
        " - mod(u(2), 1) + V(2)*u(1)*(u(2) > 1.5) + abs(u(1)).^1.5 - V(end)/2\" },\n"
        "    { \"type\": \"Fcn\", \"name\": \"G\", \"expr\": \"-u^2 + ~u + (u >= 1 && u < 2)\" },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"u\", \"f\", \"g\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"s\", \"to\": \"u.1\" }, { \"from\": \"t\", \"to\": [\"u.2\", \"G\"] },\n"
        "    { \"from\": \"u\", \"to\": [\"F\", \"S.u\"] }, { \"from\": \"F\", \"to\": \"S.f\" },\n"
        "    { \"from\": \"G\", \"to\": \"S.g\" } ] }\n");
    if (!m)
        return;
    Col u1 = lt_col(m, "S", "u[1]"), u2 = lt_col(m, "S", "u[2]"), f = lt_col(m, "S", "f"),
        g = lt_col(m, "S", "g");
    double ef = 0, eg = 0;
    for (size_t i = 0; i < f.n; i++) {
        double t = u2.y[i];
        ef = fmax(ef, fabs(f.y[i] - fcn_ref(u1.y[i], t)));
        eg = fmax(eg, fabs(g.y[i] - (-t * t + (t == 0) + (t >= 1 && t < 2))));
    }
    CHECK(f.n > 10);
    CHECK_NEAR(ef, 0, 1e-12);
    CHECK_NEAR(eg, 0, 1e-12);
    col_free(&u1);
    col_free(&u2);
    col_free(&f);
    col_free(&g);
    rm_free(m);

    /* the compiled program directly: scalars only, NaN where a script would stop */
    ExScope *s = ex_scope_new(NULL);
    ExError e;
    double u[3] = { -1, 2, 3 };
    ExProg *p = ex_prog_new(s, "sqrt(u(1)) + 0*u(2)", "u", 3, &e);
    CHECK(p && isnan(ex_prog_eval(p, u)));
    ex_prog_free(p);
    p = ex_prog_new(s, "(u(1) < 0) | (u(3) == 3) & ~(u(2) ~= 2)", "u", 3, &e);
    CHECK(p && ex_prog_eval(p, u) == 1);
    ex_prog_free(p);
    p = ex_prog_new(s, "hypot(u(2), 1.5) - rem(-7, u(3)) + floor(-0.5) + sign(u(1)) + u(1)'", "u", 3, &e);
    CHECK(p != NULL);
    if (p)
        CHECK_NEAR(ex_prog_eval(p, u), 2.5 - (-1) - 1 - 1 - 1, 1e-15);
    ex_prog_free(p);
    p = ex_prog_new(s, "sum([1 2 3]) * u(2)", "u", 3, &e);   /* the constant part uses the whole language */
    CHECK(p && ex_prog_eval(p, u) == 12);
    ex_prog_free(p);
    struct { const char *text, *msg; int col; } bad[] = {
        { "u(4) + 1", "index 4 into 'u' is not one of 1 .. 3 (the input's width)", 3 },
        { "2 * u", "'u' has 3 elements: use u(1) .. u(3)", 5 },
        { "sum(u)", "'sum' cannot be applied to 'u' here", 1 },
        { "[u(1) u(2)]", "computes one number, not a matrix", 1 },
        { "u(1) + [1 2]", "this part is 1x2", 8 },
        { "u(u(1))", "an index of 'u' must not depend on 'u'", 3 },
        { "u(1:2)", "index 'u' with one number", 3 },
        { "u(1) * Kp", "unknown name 'Kp'", 8 },
        { "u(1) +", "expected", 7 },
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        p = ex_prog_new(s, bad[k].text, "u", 3, &e);
        CHECK(p == NULL);
        CHECK_HAS(e.msg, bad[k].msg);
        if (e.col != bad[k].col)
            fprintf(stderr, "'%s': error at column %d, expected %d (%s)\n", bad[k].text, e.col,
                    bad[k].col, e.msg);
        CHECK(e.col == bad[k].col);
        ex_prog_free(p);
    }
    ex_scope_free(s);
}

/*---- lookup tables ----*/

static const double bx[] = { 0, 1, 3, 4 }, by[] = { 0, 2, 1, 5 };

/* Linear interpolation over bx/by, extended (clip 0) or held (clip 1). */
static double lookup_ref(double u, int clip)
{
    if (clip)
        u = u < 0 ? 0 : u > 4 ? 4 : u;
    int s = u < 1 ? 0 : u < 3 ? 1 : 2;
    return by[s] + (by[s + 1] - by[s]) * (u - bx[s]) / (bx[s + 1] - bx[s]);
}

static void test_lookup1d(void)
{
    const char *fmt = HEAD(7, 1e-8)
        "    { \"type\": \"Ramp\", \"name\": \"u\", \"slope\": 1, \"start\": 0, \"x0\": -1.5 },\n"
        "    { \"type\": \"Lookup1D\", \"name\": \"L\", \"x\": [0, 1, 3, 4], \"y\": [0, 2, 1, 5],\n"
        "      \"extrapolation\": \"%s\", \"events\": %s },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"u\", \"y\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u\", \"to\": [\"L\", \"S.u\"] }, { \"from\": \"L\", \"to\": \"S.y\" } ] }\n";
    for (int clip = 0; clip < 2; clip++)
        for (int ev = 0; ev < 2; ev++) {
            char json[2048];
            snprintf(json, sizeof json, fmt, clip ? "clip" : "linear", ev ? "true" : "false");
            Model *m = lt_run(json);
            if (!m)
                continue;
            Col u = lt_col(m, "S", "u"), y = lt_col(m, "S", "y");
            double e = 0;
            for (size_t i = 0; i < y.n; i++)
                e = fmax(e, fabs(y.y[i] - lookup_ref(u.y[i], clip)));
            CHECK_NEAR(e, 0, 1e-12);
            /* u = t - 1.5 meets the breakpoints at t = 1.5, 2.5, 4.5, 5.5 */
            if (ev) {
                CHECK(sample_near(&y, 2.5, 1e-9));
                CHECK(sample_near(&y, 4.5, 1e-9));
                CHECK(sample_near(&y, 1.5, 1e-9) == clip);   /* the ends are corners only when clipping */
                CHECK(sample_near(&y, 5.5, 1e-9) == clip);
                CHECK(m->n_events == 1 + 2 + 2 * clip);     /* the start (and ramp start), the corners */
            } else
                CHECK(m->n_events == 1);
            col_free(&u);
            col_free(&y);
            rm_free(m);
        }
}

static const double tx[] = { 0, 1, 2 }, ty[] = { -1, 1, 4 };
static const double tab[3][3] = { { 0, 1, 3 }, { 2, -1, 0 }, { 5, 4, 1 } };

static double axis_ref(const double *b, double u, int clip, double *t)
{
    if (clip)
        u = u < b[0] ? b[0] : u > b[2] ? b[2] : u;
    int s = u < b[1] ? 0 : 1;
    *t = (u - b[s]) / (b[s + 1] - b[s]);
    return s;
}

static double lookup2_ref(double u1, double u2, int clip)
{
    double t1, t2;
    int i = (int)axis_ref(tx, u1, clip, &t1), j = (int)axis_ref(ty, u2, clip, &t2);
    return (1 - t1) * ((1 - t2) * tab[i][j] + t2 * tab[i][j + 1]) +
           t1 * ((1 - t2) * tab[i + 1][j] + t2 * tab[i + 1][j + 1]);
}

static void test_lookup2d(void)
{
    const char *fmt = HEAD(4, 1e-8)
        "    { \"type\": \"Ramp\", \"name\": \"u1\", \"slope\": 1, \"x0\": -0.7 },\n"
        "    { \"type\": \"Sine\", \"name\": \"u2\", \"amplitude\": 3, \"frequency\": 2, \"bias\": 1.5 },\n"
        "    { \"type\": \"Lookup2D\", \"name\": \"L\", \"x\": [0, 1, 2], \"y\": [-1, 1, 4],\n"
        "      \"table\": \"[0 1 3; 2 -1 0; 5 4 1]\", \"extrapolation\": \"%s\", \"events\": %s },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"u1\", \"u2\", \"y\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u1\", \"to\": [\"L.1\", \"S.u1\"] },\n"
        "    { \"from\": \"u2\", \"to\": [\"L.2\", \"S.u2\"] }, { \"from\": \"L\", \"to\": \"S.y\" } ] }\n";
    for (int clip = 0; clip < 2; clip++)
        for (int ev = 0; ev < 2; ev++) {
            char json[2048];
            snprintf(json, sizeof json, fmt, clip ? "clip" : "linear", ev ? "true" : "false");
            Model *m = lt_run(json);
            if (!m)
                continue;
            Col a = lt_col(m, "S", "u1"), b = lt_col(m, "S", "u2"), y = lt_col(m, "S", "y");
            double e = 0;
            int outside = 0, inside = 0;
            for (size_t i = 0; i < y.n; i++) {
                e = fmax(e, fabs(y.y[i] - lookup2_ref(a.y[i], b.y[i], clip)));
                int out = a.y[i] < 0 || a.y[i] > 2 || b.y[i] < -1 || b.y[i] > 4;
                outside += out;
                inside += !out;
            }
            CHECK(outside > 10 && inside > 10);   /* exterior and interior points both visited */
            CHECK_NEAR(e, 0, 1e-12);
            if (ev)   /* u1 = t - 0.7 crosses x = 1 at t = 1.7 */
                CHECK(sample_near(&y, 1.7, 1e-9));
            col_free(&a);
            col_free(&b);
            col_free(&y);
            rm_free(m);
        }
}

/*---- DeadZone, Relay ----*/

static double dz_ref(double t)
{
    double u = 2 * sin(t);
    return u > 0.5 ? u - 0.5 : u < -1 ? u + 1 : 0;
}

static void test_deadzone_relay(void)
{
    Model *m = lt_run(HEAD(7, 1e-9)
        "    { \"type\": \"Sine\", \"name\": \"u\", \"amplitude\": 2, \"frequency\": 1 },\n"
        "    { \"type\": \"DeadZone\", \"name\": \"D\", \"lower\": -1, \"upper\": 0.5 },\n"
        "    { \"type\": \"Sine\", \"name\": \"v\", \"amplitude\": 1, \"frequency\": 2 },\n"
        "    { \"type\": \"Relay\", \"name\": \"R\", \"on\": 0.5, \"off\": -0.3, \"y_on\": 3, \"y_off\": -2 },\n"
        "    { \"type\": \"Relay\", \"name\": \"R0\", \"on\": 0.5, \"off\": -0.3, \"initial\": true },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"d\", \"r\", \"r0\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u\", \"to\": \"D\" }, { \"from\": \"D\", \"to\": \"S.d\" },\n"
        "    { \"from\": \"v\", \"to\": [\"R\", \"R0\"] }, { \"from\": \"R\", \"to\": \"S.r\" },\n"
        "    { \"from\": \"R0\", \"to\": \"S.r0\" } ] }\n");
    if (!m)
        return;
    Col d = lt_col(m, "S", "d"), r = lt_col(m, "S", "r"), r0 = lt_col(m, "S", "r0");
    CHECK_NEAR(lt_maxerr(&d, 0, 7, dz_ref), 0, 1e-9);
    CHECK_NEAR(rm_final(m, "S", "d"), dz_ref(7), 1e-9);
    CHECK(sample_near(&d, asin(0.25), 1e-9));            /* the corners, located */
    CHECK(sample_near(&d, M_PI + asin(0.5), 1e-9));
    /* v = sin 2t: on at 2t = asin(0.5), off at 2t = pi + asin(0.3), on at 2pi + asin(0.5) */
    double t_on = asin(0.5) / 2, t_off = (M_PI + asin(0.3)) / 2, t_on2 = (2 * M_PI + asin(0.5)) / 2;
    size_t k = 0;
    double first_on = -1, first_off = -1, second_on = -1;
    for (k = 1; k < r.n; k++) {
        if (r.y[k] == 3 && r.y[k - 1] == -2 && first_on < 0)
            first_on = r.t[k];
        else if (r.y[k] == -2 && r.y[k - 1] == 3 && first_off < 0)
            first_off = r.t[k];
        else if (r.y[k] == 3 && r.y[k - 1] == -2 && first_off > 0 && second_on < 0)
            second_on = r.t[k];
    }
    CHECK_NEAR(first_on, t_on, 1e-9);
    CHECK_NEAR(first_off, t_off, 1e-9);
    CHECK_NEAR(second_on, t_on2, 1e-9);
    CHECK_NEAR(lt_at(&r, 0), -2, 0);      /* starts off between the points */
    CHECK_NEAR(lt_at(&r0, 0), 1, 0);      /* or on, as asked */
    CHECK_NEAR(lt_at(&r0, t_off + 1e-6), 0, 0);
    col_free(&d);
    col_free(&r);
    col_free(&r0);
    rm_free(m);
}

/*---- RateLimiter ----*/

/* u: 0 until 1, then 3 t until 2 (held at 3), falling 2/s from 6 until 7
 * (held at 1); limits +1, -0.5.  Closed form of the output. */
static double rl_ref(double t)
{
    if (t < 1)
        return 0;
    if (t < 4)
        return t - 1;
    if (t < 6)
        return 3;
    if (t < 10)
        return 3 - 0.5 * (t - 6);
    return 1;
}

static void test_ratelimiter(void)
{
    Model *m = lt_run(HEAD(12, 1e-9)
        "    { \"type\": \"Ramp\", \"name\": \"r1\", \"slope\": 3, \"start\": 1 },\n"
        "    { \"type\": \"Ramp\", \"name\": \"r2\", \"slope\": -3, \"start\": 2 },\n"
        "    { \"type\": \"Ramp\", \"name\": \"r3\", \"slope\": -2, \"start\": 6 },\n"
        "    { \"type\": \"Ramp\", \"name\": \"r4\", \"slope\": 2, \"start\": 7 },\n"
        "    { \"type\": \"Sum\", \"name\": \"u\", \"signs\": \"++++\" },\n"
        "    { \"type\": \"RateLimiter\", \"name\": \"L\", \"rising\": 1, \"falling\": -0.5 },\n"
        "    { \"type\": \"Sine\", \"name\": \"w\", \"amplitude\": 0.2, \"frequency\": 1 },\n"
        "    { \"type\": \"RateLimiter\", \"name\": \"T\", \"rising\": 1, \"falling\": -0.5 },\n"
        "    { \"type\": \"Step\", \"name\": \"st\", \"time\": 0.55 },\n"
        "    { \"type\": \"RateLimiter\", \"name\": \"D\", \"rising\": 2, \"falling\": -1, \"Ts\": 0.1 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\", \"w\", \"tw\", \"d\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"r1\", \"to\": \"u.1\" }, { \"from\": \"r2\", \"to\": \"u.2\" },\n"
        "    { \"from\": \"r3\", \"to\": \"u.3\" }, { \"from\": \"r4\", \"to\": \"u.4\" },\n"
        "    { \"from\": \"u\", \"to\": \"L\" }, { \"from\": \"L\", \"to\": \"S.y\" },\n"
        "    { \"from\": \"w\", \"to\": [\"T\", \"S.w\"] }, { \"from\": \"T\", \"to\": \"S.tw\" },\n"
        "    { \"from\": \"st\", \"to\": \"D\" }, { \"from\": \"D\", \"to\": \"S.d\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "y"), w = lt_col(m, "S", "w"), tw = lt_col(m, "S", "tw"), d = lt_col(m, "S", "d");
    CHECK_NEAR(lt_maxerr(&y, 0, 12, rl_ref), 0, 1e-7);
    CHECK(sample_near(&y, 4, 1e-7));     /* catching up with the input: located */
    CHECK(sample_near(&y, 10, 1e-7));
    double e = 0;
    for (size_t i = 0; i < w.n; i++)
        e = fmax(e, fabs(w.y[i] - tw.y[i]));
    CHECK_NEAR(e, 0, 0);                 /* within the limits it is the input itself */
    /* sampled: y[k] = y[k-1] + clip(u[k] - y[k-1], -0.1, 0.2) */
    double yk = 0, ed = 0;
    for (int k = 0; k < 100; k++) {
        double tk = 0.1 * k, uk = tk >= 0.55 ? 1 : 0, du = uk - yk;
        yk = k == 0 ? uk : yk + (du > 0.2 ? 0.2 : du < -0.1 ? -0.1 : du);
        ed = fmax(ed, fabs(lt_at(&d, tk + 0.05) - yk));
    }
    CHECK_NEAR(ed, 0, 1e-12);
    col_free(&y);
    col_free(&w);
    col_free(&tw);
    col_free(&d);
    rm_free(m);
}

/*---- LogicalOperator ----*/

static int pulse_at(double t, double P, double duty) { double ph = fmod(t, P); return ph < duty * P; }

static void test_logic(void)
{
    Model *m = lt_run(HEAD(3, 1e-6)
        "    { \"type\": \"PulseGenerator\", \"name\": \"a\", \"period\": 1, \"duty\": 0.5 },\n"
        "    { \"type\": \"PulseGenerator\", \"name\": \"b\", \"period\": 0.4, \"duty\": 0.25 },\n"
        "    { \"type\": \"LogicalOperator\", \"name\": \"AND\" },\n"
        "    { \"type\": \"LogicalOperator\", \"name\": \"XOR\", \"operator\": \"XOR\" },\n"
        "    { \"type\": \"LogicalOperator\", \"name\": \"NOR\", \"operator\": \"NOR\" },\n"
        "    { \"type\": \"LogicalOperator\", \"name\": \"NOT\", \"operator\": \"NOT\", \"inputs\": 1 },\n"
        "    { \"type\": \"Mux\", \"name\": \"ab\" },\n"
        "    { \"type\": \"LogicalOperator\", \"name\": \"ANY\", \"operator\": \"OR\", \"inputs\": 1 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"and\", \"xor\", \"nor\", \"not\", \"any\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"a\", \"to\": [\"AND.1\", \"XOR.1\", \"NOR.1\", \"NOT\", \"ab.1\"] },\n"
        "    { \"from\": \"b\", \"to\": [\"AND.2\", \"XOR.2\", \"NOR.2\", \"ab.2\"] },\n"
        "    { \"from\": \"ab\", \"to\": \"ANY\" },\n"
        "    { \"from\": \"AND\", \"to\": \"S.and\" }, { \"from\": \"XOR\", \"to\": \"S.xor\" },\n"
        "    { \"from\": \"NOR\", \"to\": \"S.nor\" }, { \"from\": \"NOT\", \"to\": \"S.not\" },\n"
        "    { \"from\": \"ANY\", \"to\": \"S.any\" } ] }\n");
    if (!m)
        return;
    const char *names[] = { "and", "xor", "nor", "not", "any" };
    int bad = 0;
    for (int k = 0; k < 5; k++) {
        Col c = lt_col(m, "S", names[k]);
        for (int j = 0; j < 300; j++) {
            double t = 0.005 + 0.01 * j;   /* between the edges */
            int a = pulse_at(t, 1, 0.5), b = pulse_at(t, 0.4, 0.25);
            int v = k == 0 ? a && b : k == 1 ? a != b : k == 2 ? !a && !b : k == 3 ? !a : a || b;
            bad += lt_at(&c, t) != v;
        }
        col_free(&c);
    }
    CHECK(bad == 0);
    /* they switch exactly at the pulses' edges: at t = 0.5 (a falls), AND is 0 */
    Col c = lt_col(m, "S", "not");
    CHECK_NEAR(lt_at(&c, 0.5), 1, 0);
    CHECK_NEAR(lt_at(&c, 1.0), 0, 0);
    col_free(&c);
    rm_free(m);
}

/*---- errors ----*/

#define EHEAD "{ \"flange\": 1, \"name\": \"bad\", \"simulation\": { \"stop\": 1 },\n  \"blocks\": [\n"
#define ONE_INPUT(src, blk) EHEAD "    " src ",\n    " blk "\n  ],\n" \
    "  \"signals\": [ { \"from\": \"A\", \"to\": \"B\" } ] }\n"
#define SRC1 "{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }"

static void test_errors(void)
{
    struct { const char *json, *mark, *text; } c[] = {
        { ONE_INPUT(SRC1, "{ \"type\": \"Lookup1D\", \"name\": \"B\",\n      \"x\": [0, 2, 2, 3], \"y\": [1, 2, 3, 4] }"),
          "\"x\"", "block 'B' (blocks[1]): parameter 'x': breakpoints must increase strictly: element 3 (2) is not above element 2 (2)" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Lookup1D\", \"name\": \"B\", \"x\": [0, 1],\n      \"y\": [1, 2, 3] }"),
          "\"y\"", "parameter 'y': has 3 elements but 'x' has 2 breakpoints" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Lookup1D\", \"name\": \"B\",\n      \"x\": [0], \"y\": [1] }"),
          "\"x\"", "parameter 'x': has 1 element; a table needs at least 2 breakpoints" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Lookup1D\", \"name\": \"B\",\n      \"x\": \"[0 inf]\", \"y\": [1, 2] }"),
          "\"x\"", "parameter 'x': element 2 is not finite (got inf)" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Lookup1D\", \"name\": \"B\", \"x\": [0, 1], \"y\": [1, 2],\n      \"extrapolation\": \"hold\" }"),
          "\"extrapolation\"", "parameter 'extrapolation': 'hold' is not one of linear|clip" },
        { EHEAD SRC1 ",\n    { \"type\": \"Lookup2D\", \"name\": \"B\", \"x\": [0, 1], \"y\": [0, 1, 2],\n"
          "      \"table\": \"[1 2; 3 4]\" }\n  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": [\"B.1\", \"B.2\"] } ] }\n",
          "\"table\"", "parameter 'table': is 2x2 but must be 2x3 (one row per x breakpoint, one column per y breakpoint)" },
        { EHEAD SRC1 ",\n    { \"type\": \"Lookup2D\", \"name\": \"B\", \"x\": [0, 1],\n      \"y\": [1, 0],"
          " \"table\": \"[1 2; 3 4]\" }\n  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": [\"B.1\", \"B.2\"] } ] }\n",
          "\"y\"", "parameter 'y': breakpoints must increase strictly: element 2 (0) is not above element 1 (1)" },
        { EHEAD "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
          "    { \"type\": \"Constant\", \"name\": \"C\", \"value\": [1, 2, 3] },\n"
          "    { \"type\": \"Lookup2D\", \"name\": \"B\", \"x\": [0, 1], \"y\": [0, 1], \"table\": \"[1 2; 3 4]\" }\n"
          "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"B.1\" }, { \"from\": \"C\", \"to\": \"B.2\" } ] }\n",
          "\"Lookup2D\"", "block 'B' (blocks[2]): input 2 has width 3 but input 1 has width 2" },
        { ONE_INPUT(SRC1, "{ \"type\": \"DeadZone\", \"name\": \"B\", \"lower\": 1,\n      \"upper\": 1 }"),
          "\"upper\"", "parameter 'upper': 1 must be finite and above 'lower' (1)" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Relay\", \"name\": \"B\", \"on\": 0,\n      \"off\": 1 }"),
          "\"off\"", "parameter 'off': switch-off point 1 is above the switch-on point 0" },
        { ONE_INPUT(SRC1, "{ \"type\": \"MinMax\", \"name\": \"B\",\n      \"inputs\": 2.5 }"),
          "\"inputs\"", "parameter 'inputs': must be a whole number from 1 to 1000 (got 2.5)" },
        { ONE_INPUT(SRC1, "{ \"type\": \"LogicalOperator\", \"name\": \"B\", \"operator\": \"NOT\",\n      \"inputs\": 2 }"),
          "\"inputs\"", "parameter 'inputs': NOT takes one input (got 2)" },
        { ONE_INPUT(SRC1, "{ \"type\": \"RateLimiter\", \"name\": \"B\",\n      \"falling\": 1 }"),
          "\"falling\"", "parameter 'falling': must be <= 0 (got 1)" },
        { ONE_INPUT("{ \"type\": \"Step\", \"name\": \"A\" }", "{ \"type\": \"RateLimiter\", \"name\": \"B\" }"),
          "\"RateLimiter\"", "block 'B' (blocks[1]): a continuous rate limiter needs the rate of its input" },
        { ONE_INPUT(SRC1, "{ \"type\": \"RateLimiter\", \"name\": \"B\",\n      \"Ts\": [0.1, 0.1] }"),
          "\"Ts\"", "parameter 'Ts': the offset 0.1 must lie in [0, period) = [0, 0.1)" },
        { EHEAD "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
          "    { \"type\": \"Constant\", \"name\": \"C\", \"value\": [1, 2, 3] },\n"
          "    { \"type\": \"MinMax\", \"name\": \"B\", \"inputs\": 2 }\n"
          "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"B.1\" }, { \"from\": \"C\", \"to\": \"B.2\" } ] }\n",
          "\"MinMax\"", "block 'B' (blocks[2]): input 2 has width 3 but input 1 has width 2" },
        { EHEAD "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
          "    { \"type\": \"Constant\", \"name\": \"C\", \"value\": [1, 2, 3] },\n"
          "    { \"type\": \"LogicalOperator\", \"name\": \"B\" }\n"
          "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"B.1\" }, { \"from\": \"C\", \"to\": \"B.2\" } ] }\n",
          "\"LogicalOperator\"", "block 'B' (blocks[2]): input 2 has width 3 but input 1 has width 2" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Lookup2D\", \"name\": \"B\", \"x\": [0, 1], \"y\": [0, 1],\n"
                    "      \"table\": \"[1 2; 3 NaN]\" }"),
          "\"table\"", "parameter 'table': element 4 is not finite (got NaN)" },
        { ONE_INPUT(SRC1, "{ \"type\": \"Fcn\", \"name\": \"B\" }"),
          "\"Fcn\"", "parameter 'expr' is required" },
        /* errors inside an expression point at the character, in the file */
        { ONE_INPUT(SRC1, "{ \"type\": \"Fcn\", \"name\": \"B\",\n    \"expr\": \"u(1) + Kq\" }"),
          "\"expr\"", "model.json:5:21: error: block 'B' (blocks[1]): parameter 'expr': unknown name 'Kq'" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] }",
                    "{ \"type\": \"Fcn\", \"name\": \"B\",\n    \"expr\": \"2*u(3)\" }"),
          "\"expr\"", "model.json:5:18: error: block 'B' (blocks[1]): parameter 'expr': index 3 into 'u' is not one of 1 .. 2" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] }",
                    "{ \"type\": \"Fcn\", \"name\": \"B\",\n    \"expr\": \"sin(u)\" }"),
          "\"expr\"", "model.json:5:18: error: block 'B' (blocks[1]): parameter 'expr': 'u' has 2 elements" },
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        const char *msg = lt_fails(c[k].json);
        CHECK_HAS(msg, c[k].text);
        CHECK_HAS(msg, lt_line_of(c[k].json, c[k].mark));
    }
}

int main(void)
{
    lt_init();
    test_minmax();
    test_fcn();
    test_lookup1d();
    test_lookup2d();
    test_deadzone_relay();
    test_ratelimiter();
    test_logic();
    test_errors();
    lt_cleanup();
    return MT_DONE();
}
