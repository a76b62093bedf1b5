/* test_control.c: the control blocks against closed forms and independent
 * computations: Clarke/Park round trips and values, the PID step response,
 * a PI loop around a first-order lag, the three anti-windup rules, the
 * integrator reset, sampled PID against its difference equation, the
 * symmetrical PWM's edges and duty to 1e-12 s, StateSpace against
 * TransferFunction, DiscreteStateSpace and DiscreteTransferFunction against
 * difference equations, the filtered Derivative; and the errors a user can
 * reach with them, with their positions.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

#define HEAD(stop, tol) "{ \"flange\": 1, \"name\": \"t\", \"simulation\": { \"stop\": " #stop \
    ", \"reltol\": " #tol " },\n  \"blocks\": [\n"

/*---- transforms ----*/

static void test_transforms(void)
{
    /* a balanced set at w = 5 rad/s; Park at theta = w t */
    Model *m = lt_run(HEAD(2, 1e-6)
        "    { \"type\": \"Sine\", \"name\": \"abc\", \"amplitude\": 1, \"frequency\": 5,\n"
        "      \"phase\": \"[0, -2*pi/3, 2*pi/3]\" },\n"
        "    { \"type\": \"Clarke\", \"name\": \"C\" },\n"
        "    { \"type\": \"Clock\", \"name\": \"t\" },\n"
        "    { \"type\": \"Gain\", \"name\": \"th\", \"K\": 5 },\n"
        "    { \"type\": \"Park\", \"name\": \"P\" },\n"
        "    { \"type\": \"InversePark\", \"name\": \"IP\" },\n"
        "    { \"type\": \"InverseClarke\", \"name\": \"IC\" },\n"
        "    { \"type\": \"Constant\", \"name\": \"z\", \"value\": [1, 2, 4] },\n"
        "    { \"type\": \"Clarke\", \"name\": \"Cz\" },\n"
        "    { \"type\": \"InverseClarke\", \"name\": \"ICz\" },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"ab\", \"dq\", \"abc\", \"in\", \"z\", \"zab\"] }\n"
        "  ],\n  \"signals\": [\n"
        "    { \"from\": \"abc\", \"to\": [\"C\", \"S.in\"] }, { \"from\": \"C\", \"to\": [\"P.alphabeta\", \"S.ab\"] },\n"
        "    { \"from\": \"t\", \"to\": \"th\" }, { \"from\": \"th\", \"to\": [\"P.theta\", \"IP.theta\"] },\n"
        "    { \"from\": \"P\", \"to\": [\"IP.dq\", \"S.dq\"] }, { \"from\": \"IP\", \"to\": \"IC\" },\n"
        "    { \"from\": \"IC\", \"to\": \"S.abc\" },\n"
        "    { \"from\": \"z\", \"to\": \"Cz\" }, { \"from\": \"Cz\", \"to\": [\"ICz\", \"S.zab\"] },\n"
        "    { \"from\": \"ICz\", \"to\": \"S.z\" } ] }\n");
    if (!m)
        return;
    Col al = lt_col(m, "S", "ab[1]"), be = lt_col(m, "S", "ab[2]"), d = lt_col(m, "S", "dq[1]"),
        q = lt_col(m, "S", "dq[2]");
    double e_ab = 0, e_dq = 0, e_rt = 0;
    for (size_t i = 0; i < al.n; i++) {
        double t = al.t[i];
        e_ab = fmax(e_ab, fmax(fabs(al.y[i] - sin(5 * t)), fabs(be.y[i] + cos(5 * t))));
        e_dq = fmax(e_dq, fmax(fabs(d.y[i]), fabs(q.y[i] + 1)));
    }
    for (int k = 1; k <= 3; k++) {
        char h1[16], h2[16];
        snprintf(h1, sizeof h1, "abc[%d]", k);
        snprintf(h2, sizeof h2, "in[%d]", k);
        Col a = lt_col(m, "S", h1), b = lt_col(m, "S", h2);
        for (size_t i = 0; i < a.n; i++)
            e_rt = fmax(e_rt, fabs(a.y[i] - b.y[i]));
        col_free(&a);
        col_free(&b);
    }
    CHECK(al.n > 10);
    CHECK_NEAR(e_ab, 0, 1e-12);   /* alpha = sin, beta = -cos: exact formulas */
    CHECK_NEAR(e_dq, 0, 1e-12);   /* d = 0, q = -1 in the rotating frame */
    CHECK_NEAR(e_rt, 0, 1e-12);   /* inverse Park, inverse Clarke: the input back */
    /* the zero sequence (7/3) is removed: [1 2 4] -> [-4/3 -1/3 5/3] */
    CHECK_NEAR(rm_final(m, "S", "zab[1]"), 2.0 / 3 * (1 - 1 - 2), 1e-15);
    CHECK_NEAR(rm_final(m, "S", "zab[2]"), (2 - 4) / sqrt(3), 1e-15);
    CHECK_NEAR(rm_final(m, "S", "z[1]"), -4.0 / 3, 1e-15);
    CHECK_NEAR(rm_final(m, "S", "z[2]"), -1.0 / 3, 1e-15);
    CHECK_NEAR(rm_final(m, "S", "z[3]"), 5.0 / 3, 1e-15);
    col_free(&al);
    col_free(&be);
    col_free(&d);
    col_free(&q);
    rm_free(m);
}

/*---- PID and PI, continuous ----*/

static double pid_step(double t)
{
    if (t < 0.5)
        return 0;
    double s = t - 0.5;
    return 2 + 3 * s + 0.5 * 20 * exp(-20 * s);   /* Kp + Ki s + Kd N e^(-N s) */
}

static void test_pid_step(void)
{
    Model *m = lt_run(HEAD(2, 1e-9)
        "    { \"type\": \"Step\", \"name\": \"e\", \"time\": 0.5 },\n"
        "    { \"type\": \"PID\", \"name\": \"C\", \"Kp\": 2, \"Ki\": 3, \"Kd\": 0.5, \"N\": 20 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"e\", \"to\": \"C\" }, { \"from\": \"C\", \"to\": \"S.y\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "y");
    CHECK_NEAR(lt_maxerr(&y, 0, 0.5 - 1e-12, pid_step), 0, 0);
    CHECK_NEAR(lt_maxerr(&y, 0.5 + 1e-12, 2, pid_step), 0, 1e-7);
    CHECK_NEAR(lt_at(&y, 0.5), 2 + 10, 1e-12);      /* the derivative kick Kd N at the step */
    col_free(&y);
    rm_free(m);
}

/* PI (Kp 2, Ki 1) around 1/(s+1), unit step reference: the closed loop is
 * (2s + 1)/(s^2 + 3s + 1), poles p1,2 = (-3 +- sqrt 5)/2. */
static double pi_loop(double t)
{
    double p1 = (-3 + sqrt(5)) / 2, p2 = (-3 - sqrt(5)) / 2;
    /* y = 1 + A e^(p1 t) + B e^(p2 t): residues of (2s+1)/(s (s-p1)(s-p2)) */
    double A = (2 * p1 + 1) / (p1 * (p1 - p2)), B = (2 * p2 + 1) / (p2 * (p2 - p1));
    return 1 + A * exp(p1 * t) + B * exp(p2 * t);
}

static void test_pi_loop(void)
{
    Model *m = lt_run(HEAD(10, 1e-9)
        "    { \"type\": \"Constant\", \"name\": \"r\", \"value\": 1 },\n"
        "    { \"type\": \"Sum\", \"name\": \"err\", \"signs\": \"+-\" },\n"
        "    { \"type\": \"PI\", \"name\": \"C\", \"Kp\": 2, \"Ki\": 1 },\n"
        "    { \"type\": \"TransferFunction\", \"name\": \"G\", \"num\": 1, \"den\": [1, 1] },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"r\", \"to\": \"err.1\" }, { \"from\": \"G\", \"to\": [\"err.2\", \"S.y\"] },\n"
        "    { \"from\": \"err\", \"to\": \"C\" }, { \"from\": \"C\", \"to\": \"G\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "y");
    CHECK_NEAR(lt_maxerr(&y, 0, 10, pi_loop), 0, 1e-7);
    col_free(&y);
    rm_free(m);
}

/* Open loop, e = +1 until t = 2, then -1; Kp = Ki = 1, upper limit 2. */
#define WINDUP(block) HEAD(4, 1e-9) \
    "    { \"type\": \"Step\", \"name\": \"e\", \"time\": 2, \"before\": 1, \"after\": -1 },\n" \
    "    " block ",\n" \
    "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\"] }\n" \
    "  ],\n  \"signals\": [ { \"from\": \"e\", \"to\": \"C\" }, { \"from\": \"C\", \"to\": \"S.y\" } ] }\n"

static double aw_clamp(double t) { return t < 1 ? 1 + t : t < 2 ? 2 : -(t - 2); }
static double aw_none(double t) { return t < 1 ? 1 + t : t < 2 ? 2 : 1 + t < 2 ? 1 + t : 1 - (t - 2); }
/* back-calculation, Kb = 2: x' = 1 + 2 (2 - (1 + x)) while limited: x = 1.5 - 0.5 e^(-2 (t-1)) */
static double aw_back(double t)
{
    double x2 = 1.5 - 0.5 * exp(-2.0);
    return t < 1 ? 1 + t : t < 2 ? 2 : -1 + x2 - (t - 2);
}

static void test_antiwindup(void)
{
    struct { const char *json; double (*f)(double); const char *what; } c[] = {
        { WINDUP("{ \"type\": \"PI\", \"name\": \"C\", \"Kp\": 1, \"Ki\": 1, \"upper\": 2 }"), aw_clamp, "PI" },
        { WINDUP("{ \"type\": \"PID\", \"name\": \"C\", \"Kp\": 1, \"Ki\": 1, \"upper\": 2 }"), aw_clamp, "clamping" },
        { WINDUP("{ \"type\": \"PID\", \"name\": \"C\", \"Kp\": 1, \"Ki\": 1, \"upper\": 2, \"antiwindup\": \"none\" }"),
          aw_none, "none" },
        { WINDUP("{ \"type\": \"PID\", \"name\": \"C\", \"Kp\": 1, \"Ki\": 1, \"upper\": 2, "
                 "\"antiwindup\": \"back-calculation\", \"Kb\": 2 }"), aw_back, "back-calculation" },
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        Model *m = lt_run(c[k].json);
        if (!m)
            continue;
        Col y = lt_col(m, "S", "y");
        double e1 = lt_maxerr(&y, 0, 2 - 1e-9, c[k].f), e2 = lt_maxerr(&y, 2 + 1e-9, 4, c[k].f);
        if (e1 > 1e-6 || e2 > 1e-6)
            fprintf(stderr, "anti-windup %s: errors %g, %g\n", c[k].what, e1, e2);
        CHECK_NEAR(e1, 0, 1e-6);
        CHECK_NEAR(e2, 0, 1e-6);
        /* inside a linear piece, between samples */
        CHECK_NEAR(lt_val(&y, 2.5), c[k].f(2.5), 1e-6);
        col_free(&y);
        rm_free(m);
    }
    /* the limit's corner at t = 1 is located where it is an event (not with continuous clamping) */
    Model *m = lt_run(c[3].json);
    if (m) {
        Col y = lt_col(m, "S", "y");
        int found = 0;
        for (size_t i = 0; i < y.n; i++)
            found |= fabs(y.t[i] - 1) < 1e-9 && fabs(y.y[i] - 2) < 1e-9;
        CHECK(found);
        col_free(&y);
        rm_free(m);
    }
}

/* Conditional integration slides along the limit when the error keeps
 * pushing: PI (Kp 0.4, Ki 2, upper 0.5) around 1/(s+1) with an unreachable
 * reference 1: the output settles at the limit, the plant at 0.5 (to the
 * integration tolerance: the sliding is resolved by step-size control,
 * whose cost grows as 1/reltol, so a moderate one here). */
static void test_clamp_sliding(void)
{
    Model *m = lt_run(HEAD(20, 1e-4)
        "    { \"type\": \"Constant\", \"name\": \"r\", \"value\": 1 },\n"
        "    { \"type\": \"Sum\", \"name\": \"err\", \"signs\": \"+-\" },\n"
        "    { \"type\": \"PI\", \"name\": \"C\", \"Kp\": 0.4, \"Ki\": 2, \"upper\": 0.5 },\n"
        "    { \"type\": \"TransferFunction\", \"name\": \"G\", \"num\": 1, \"den\": [1, 1] },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"u\", \"y\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"r\", \"to\": \"err.1\" }, { \"from\": \"G\", \"to\": [\"err.2\", \"S.y\"] },\n"
        "    { \"from\": \"err\", \"to\": \"C\" }, { \"from\": \"C\", \"to\": [\"G\", \"S.u\"] } ] }\n");
    if (!m)
        return;
    Col u = lt_col(m, "S", "u");
    double umax = 0;
    for (size_t i = 0; i < u.n; i++)
        umax = fmax(umax, u.y[i]);
    CHECK_NEAR(umax, 0.5, 0);                         /* never above the limit */
    CHECK_NEAR(rm_final(m, "S", "u"), 0.5, 0);
    CHECK_NEAR(rm_final(m, "S", "y"), 0.5, 1e-4);
    col_free(&u);
    rm_free(m);
}

/* Reset of the integrator (Ki 1, e = 1) by pulses high on [0.25, 0.75) + k. */
static void test_reset(void)
{
    static const char *kinds[] = { "rising", "falling", "either", "level" };
    /* y at t = 1.0 and 1.3 for each kind */
    static const double y1[] = { 0.75, 0.25, 0.25, 0.25 }, y13[] = { 0.05, 0.55, 0.05, 0 };
    for (int k = 0; k < 4; k++) {
        char json[2048];
        snprintf(json, sizeof json, HEAD(2, 1e-9)
            "    { \"type\": \"Constant\", \"name\": \"e\", \"value\": 1 },\n"
            "    { \"type\": \"PulseGenerator\", \"name\": \"R\", \"period\": 1, \"duty\": 0.5, \"delay\": 0.25 },\n"
            "    { \"type\": \"PID\", \"name\": \"C\", \"Kp\": 0, \"Ki\": 1, \"reset\": \"%s\" },\n"
            "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\"] }\n"
            "  ],\n  \"signals\": [ { \"from\": \"e\", \"to\": \"C.e\" }, { \"from\": \"R\", \"to\": \"C.reset\" },\n"
            "    { \"from\": \"C\", \"to\": \"S.y\" } ] }\n", kinds[k]);
        Model *m = lt_run(json);
        if (!m)
            continue;
        Col y = lt_col(m, "S", "y");
        CHECK_NEAR(lt_val(&y, 1.0), y1[k], 1e-9);
        CHECK_NEAR(lt_val(&y, 1.3), y13[k], 1e-9);
        col_free(&y);
        rm_free(m);
    }
}

/*---- sampled PID: the difference equation, computed here ----*/

static void test_pid_sampled(void)
{
    const double T = 0.01, Kp = 1.5, Ki = 4, Kd = 0.2, N = 50, hi = 1.2, lo = -0.8;
    Model *m = lt_run(HEAD(1, 1e-6)
        "    { \"type\": \"Sine\", \"name\": \"e\", \"amplitude\": 1, \"frequency\": 7 },\n"
        "    { \"type\": \"PID\", \"name\": \"C\", \"Kp\": 1.5, \"Ki\": 4, \"Kd\": 0.2, \"N\": 50, \"Ts\": 0.01,\n"
        "      \"upper\": 1.2, \"lower\": -0.8 },\n"
        "    { \"type\": \"PI\", \"name\": \"P\", \"Kp\": 1.5, \"Ki\": 4, \"Ts\": 0.01, \"x0\": 0.1 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\", \"p\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"e\", \"to\": [\"C\", \"P\"] }, { \"from\": \"C\", \"to\": \"S.y\" },\n"
        "    { \"from\": \"P\", \"to\": \"S.p\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "y"), p = lt_col(m, "S", "p");
    double x = 0, f = 0, xp = 0.1, err = 0, errp = 0;
    int limited = 0;
    for (int k = 0; k < 100; k++) {
        double tk = k * T, e = sin(7 * tk);
        double u = Kp * e + x + Kd * N * (e - f), yk = u > hi ? hi : u < lo ? lo : u;
        int s = u > hi ? 1 : u < lo ? -1 : 0;
        limited |= s != 0;
        err = fmax(err, fabs(lt_at(&y, tk + 0.5 * T) - yk));   /* held until the next hit */
        errp = fmax(errp, fabs(lt_at(&p, tk + 0.5 * T) - (Kp * e + xp)));
        if (!(s != 0 && Ki * e * s > 0))                     /* clamping */
            x += T * Ki * e;
        f += T * N * (e - f);
        xp += T * Ki * e;
    }
    CHECK(limited);           /* the limits were exercised */
    CHECK_NEAR(err, 0, 1e-12);
    CHECK_NEAR(errp, 0, 1e-12);
    col_free(&y);
    col_free(&p);
    rm_free(m);
}

/*---- SymmetricalPWM ----*/

/* Every edge of three gates over 200 carrier periods at 10 kHz with
 * sinusoidal references sampled at the valleys, against the rule
 * on for t - t_k in [0, d Ts/2) and [Ts (1 - d/2), Ts), d = (1 + m(t_k))/2. */
static void test_pwm_edges(void)
{
    const double fc = 1e4, Ts = 1 / fc;
    const int N = 200;
    Model *m = lt_run(HEAD(0.02, 1e-6)
        "    { \"type\": \"Sine\", \"name\": \"m\", \"amplitude\": 0.9, \"frequency\": \"2*pi*50\",\n"
        "      \"phase\": \"[0, -2*pi/3, 2*pi/3]\" },\n"
        "    { \"type\": \"SymmetricalPWM\", \"name\": \"PWM\", \"fc\": 10000 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"g\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"m\", \"to\": \"PWM\" }, { \"from\": \"PWM\", \"to\": \"S.g\" } ] }\n");
    if (!m)
        return;
    static const double ph[3] = { 0, -2 * M_PI / 3, 2 * M_PI / 3 };
    for (int x = 0; x < 3; x++) {
        char h[16];
        snprintf(h, sizeof h, "g[%d]", x + 1);
        Col g = lt_col(m, "S", h);
        double worst = 0, worst_duty = 0;
        int n_edges = 0, expected = 0, bad_jump = 0;
        size_t i = 1;
        for (int k = 0; k < N; k++) {
            double tk = k * Ts, d = (1 + 0.9 * sin(2 * M_PI * 50 * tk + ph[x])) / 2;
            double off = tk + d * Ts / 2, on = tk + Ts * (1 - d / 2);
            /* the two edges of this period, in order */
            double seen[2] = { NAN, NAN };
            int ns = 0;
            for (; i < g.n && g.t[i] < tk + Ts - 1e-15; i++)
                if (g.y[i] != g.y[i - 1]) {
                    bad_jump |= g.t[i] != g.t[i - 1];    /* a jump is two samples at one time */
                    if (ns < 2)
                        seen[ns] = g.t[i];
                    ns++;
                    n_edges++;
                }
            expected += 2;
            worst = fmax(worst, fmax(fabs(seen[0] - off), fabs(seen[1] - on)));
            /* on-time over the period: [tk, off) and [on, tk + Ts) */
            worst_duty = fmax(worst_duty, fabs((seen[0] - tk) + (tk + Ts - seen[1]) - d * Ts));
            if (ns != 2)
                fprintf(stderr, "gate %d period %d: %d edges\n", x + 1, k, ns);
        }
        CHECK(n_edges == expected);
        CHECK(!bad_jump);
        CHECK_NEAR(worst, 0, 1e-12);
        CHECK_NEAR(worst_duty, 0, 1e-12);
        /* at an edge the recorded value after the event is already the new one */
        CHECK_NEAR(lt_at(&g, (1 + 0.9 * sin(ph[x])) / 2 * Ts / 2), 0, 0);
        col_free(&g);
    }
    rm_free(m);
}

/* m = +1 and -1: constant gates and no events but the valleys; one gate at
 * m = 0.3 adds exactly its two edges per period. */
static void test_pwm_events(void)
{
    const char *fmt = HEAD(0.01, 1e-6)
        "    { \"type\": \"Constant\", \"name\": \"m\", \"value\": %s },\n"
        "    { \"type\": \"SymmetricalPWM\", \"name\": \"PWM\", \"fc\": 10000 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"g\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"m\", \"to\": \"PWM\" }, { \"from\": \"PWM\", \"to\": \"S.g\" } ] }\n";
    char json[1024];
    snprintf(json, sizeof json, fmt, "[1, -1, 1.5, -7]");
    Model *m = lt_run(json);
    if (m) {
        /* the start and the valleys k = 1 .. 99 (the one at the stop time is not taken) */
        CHECK(m->n_events == 100);
        CHECK_NEAR(rm_final(m, "S", "g[1]"), 1, 0);
        CHECK_NEAR(rm_final(m, "S", "g[2]"), 0, 0);
        CHECK_NEAR(rm_final(m, "S", "g[3]"), 1, 0);   /* clipped to 1 */
        CHECK_NEAR(rm_final(m, "S", "g[4]"), 0, 0);   /* clipped to -1 */
        for (int x = 1; x <= 4; x++) {
            char h[16];
            snprintf(h, sizeof h, "g[%d]", x);
            Col g = lt_col(m, "S", h);
            int changes = 0;
            for (size_t i = 1; i < g.n; i++)
                changes += g.y[i] != g.y[i - 1];
            CHECK(changes == 0);
            col_free(&g);
        }
        rm_free(m);
    }
    snprintf(json, sizeof json, fmt, "[1, 0.3]");
    m = lt_run(json);
    if (m) {
        CHECK(m->n_events == 100 + 200);
        rm_free(m);
    }
}

/* A carrier offset: valleys at offset + k Ts; before the first one the
 * input at the start is used for the period that holds t = 0. */
static void test_pwm_offset(void)
{
    Model *m = lt_run(HEAD(0.0003, 1e-6)
        "    { \"type\": \"Constant\", \"name\": \"m\", \"value\": 0 },\n"
        "    { \"type\": \"SymmetricalPWM\", \"name\": \"PWM\", \"fc\": 10000, \"offset\": 3e-5 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"g\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"m\", \"to\": \"PWM\" }, { \"from\": \"PWM\", \"to\": \"S.g\" } ] }\n");
    if (!m)
        return;
    Col g = lt_col(m, "S", "g");
    /* d = 1/2: off from t_k + 25 us to t_k + 75 us; t_(-1) = -70 us */
    CHECK_NEAR(lt_at(&g, 0), 0, 0);
    CHECK_NEAR(lt_at(&g, 5.5e-6), 1, 0);        /* on from -70 + 75 = 5 us */
    CHECK_NEAR(lt_at(&g, 5.4e-5), 1, 0);        /* off from 30 + 25 = 55 us */
    CHECK_NEAR(lt_at(&g, 5.6e-5), 0, 0);
    CHECK_NEAR(lt_at(&g, 1.06e-4), 1, 0);       /* on from 30 + 75 = 105 us */
    col_free(&g);
    rm_free(m);
}

/*---- linear systems ----*/

/* (s + 3)/(s^2 + 2 s + 5) as a TransferFunction and as a StateSpace in
 * controllable form; and a 2x2 system with D against its closed form. */
/* x1 = 1 - e^-t, x2 = 0.25 (1 - e^-2t) for u = [1 0.5]; y = [x1 + x2 + 2 u1, x1 - x2 + 3 u2] */
static double ss_y1(double t) { return 1 - exp(-t) + 0.25 * (1 - exp(-2 * t)) + 2; }
static double ss_y2(double t) { return 1 - exp(-t) - 0.25 * (1 - exp(-2 * t)) + 1.5; }

static void test_state_space(void)
{
    Model *m = lt_run(HEAD(5, 1e-10)
        "    { \"type\": \"Sine\", \"name\": \"u\", \"amplitude\": 1, \"frequency\": 3 },\n"
        "    { \"type\": \"TransferFunction\", \"name\": \"H\", \"num\": [1, 3], \"den\": [1, 2, 5] },\n"
        "    { \"type\": \"StateSpace\", \"name\": \"SS\", \"A\": \"[-2 -5; 1 0]\", \"B\": \"[1; 0]\",\n"
        "      \"C\": \"[1 3]\", \"D\": 0 },\n"
        "    { \"type\": \"Constant\", \"name\": \"v\", \"value\": [1, 0.5] },\n"
        "    { \"type\": \"StateSpace\", \"name\": \"M\", \"A\": \"[-1 0; 0 -2]\", \"B\": \"[1 0; 0 1]\",\n"
        "      \"C\": \"[1 1; 1 -1]\", \"D\": \"[2 0; 0 3]\" },\n"
        "    { \"type\": \"StateSpace\", \"name\": \"G\", \"D\": \"[1 2; 3 4; 5 6]\" },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"tf\", \"ss\", \"m\", \"g\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u\", \"to\": [\"H\", \"SS\"] }, { \"from\": \"H\", \"to\": \"S.tf\" },\n"
        "    { \"from\": \"SS\", \"to\": \"S.ss\" }, { \"from\": \"v\", \"to\": [\"M\", \"G\"] },\n"
        "    { \"from\": \"M\", \"to\": \"S.m\" }, { \"from\": \"G\", \"to\": \"S.g\" } ] }\n");
    if (!m)
        return;
    Col a = lt_col(m, "S", "tf"), b = lt_col(m, "S", "ss"), y1 = lt_col(m, "S", "m[1]"),
        y2 = lt_col(m, "S", "m[2]");
    double e = 0;
    for (size_t i = 0; i < a.n; i++)
        e = fmax(e, fabs(a.y[i] - b.y[i]));
    CHECK_NEAR(e, 0, 1e-8);
    CHECK_NEAR(lt_maxerr(&y1, 0, 5, ss_y1), 0, 1e-8);
    CHECK_NEAR(lt_maxerr(&y2, 0, 5, ss_y2), 0, 1e-8);
    CHECK_NEAR(rm_final(m, "S", "g[1]"), 2, 0);
    CHECK_NEAR(rm_final(m, "S", "g[2]"), 5, 0);
    CHECK_NEAR(rm_final(m, "S", "g[3]"), 8, 0);
    col_free(&a);
    col_free(&b);
    col_free(&y1);
    col_free(&y2);
    rm_free(m);
}

static void test_discrete_systems(void)
{
    const double T = 0.1;
    Model *m = lt_run(HEAD(3, 1e-6)
        "    { \"type\": \"Sine\", \"name\": \"u\", \"amplitude\": 1, \"frequency\": 2 },\n"
        "    { \"type\": \"DiscreteTransferFunction\", \"name\": \"H\", \"num\": [0.5, 0.2],\n"
        "      \"den\": [1, -0.9, 0.2], \"Ts\": 0.1 },\n"
        "    { \"type\": \"DiscreteTransferFunction\", \"name\": \"F\", \"num\": [2, 1], \"den\": [2, -0.6],\n"
        "      \"Ts\": 0.1 },\n"
        "    { \"type\": \"DiscreteStateSpace\", \"name\": \"D\", \"A\": \"[0.5 0.1; 0 0.8]\", \"B\": \"[1; 0.5]\",\n"
        "      \"C\": \"[1 -1]\", \"D\": 0.25, \"x0\": [1, 2], \"Ts\": 0.1 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"h\", \"f\", \"d\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u\", \"to\": [\"H\", \"F\", \"D\"] }, { \"from\": \"H\", \"to\": \"S.h\" },\n"
        "    { \"from\": \"F\", \"to\": \"S.f\" }, { \"from\": \"D\", \"to\": \"S.d\" } ] }\n");
    if (!m)
        return;
    Col h = lt_col(m, "S", "h"), f = lt_col(m, "S", "f"), d = lt_col(m, "S", "d");
    double yh[32] = { 0 }, yf[32] = { 0 }, u[32], x1 = 1, x2 = 2, eh = 0, ef = 0, ed = 0;
    for (int k = 0; k < 30; k++) {
        u[k] = sin(2 * k * T);
        /* y[k] = 0.9 y[k-1] - 0.2 y[k-2] + 0.5 u[k-1] + 0.2 u[k-2] */
        yh[k] = (k >= 1 ? 0.9 * yh[k - 1] + 0.5 * u[k - 1] : 0) + (k >= 2 ? -0.2 * yh[k - 2] + 0.2 * u[k - 2] : 0);
        /* (z + 0.5)/(z - 0.3): y[k] = 0.3 y[k-1] + u[k] + 0.5 u[k-1] */
        yf[k] = u[k] + (k >= 1 ? 0.3 * yf[k - 1] + 0.5 * u[k - 1] : 0);
        double yd = x1 - x2 + 0.25 * u[k], n1 = 0.5 * x1 + 0.1 * x2 + u[k], n2 = 0.8 * x2 + 0.5 * u[k];
        x1 = n1;
        x2 = n2;
        double tm = k * T + 0.5 * T;
        eh = fmax(eh, fabs(lt_at(&h, tm) - yh[k]));
        ef = fmax(ef, fabs(lt_at(&f, tm) - yf[k]));
        ed = fmax(ed, fabs(lt_at(&d, tm) - yd));
    }
    CHECK_NEAR(eh, 0, 1e-12);
    CHECK_NEAR(ef, 0, 1e-12);
    CHECK_NEAR(ed, 0, 1e-12);
    col_free(&h);
    col_free(&f);
    col_free(&d);
    rm_free(m);
}

/* N s/(s + N) on sin(w t) from rest (the filter starts at u(0) = 0). */
static double der_sine(double t)
{
    double N = 40, w = 3, k = N / (N * N + w * w);
    double f = k * (N * sin(w * t) - w * cos(w * t)) + k * w * exp(-N * t);
    return N * (sin(w * t) - f);
}

static double der_ramp(double t) { return t < 1 ? 0 : 2 * (1 - exp(-40 * (t - 1))); }

static void test_derivative(void)
{
    Model *m = lt_run(HEAD(3, 1e-10)
        "    { \"type\": \"Sine\", \"name\": \"u\", \"amplitude\": 1, \"frequency\": 3 },\n"
        "    { \"type\": \"Ramp\", \"name\": \"r\", \"slope\": 2, \"start\": 1, \"x0\": 5 },\n"
        "    { \"type\": \"Derivative\", \"name\": \"D\", \"N\": 40 },\n"
        "    { \"type\": \"Derivative\", \"name\": \"Dr\", \"N\": 40 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\", \"yr\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u\", \"to\": \"D\" }, { \"from\": \"D\", \"to\": \"S.y\" },\n"
        "    { \"from\": \"r\", \"to\": \"Dr\" }, { \"from\": \"Dr\", \"to\": \"S.yr\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "y"), yr = lt_col(m, "S", "yr");
    CHECK_NEAR(lt_maxerr(&y, 0, 3, der_sine), 0, 1e-7);
    CHECK_NEAR(lt_maxerr(&yr, 0, 3, der_ramp), 0, 1e-7);   /* starts at 0 although u(0) = 5 */
    col_free(&y);
    col_free(&yr);
    rm_free(m);
}

/*---- errors ----*/

#define EHEAD "{ \"flange\": 1, \"name\": \"bad\", \"simulation\": { \"stop\": 1 },\n  \"blocks\": [\n"
#define ONE_INPUT(src, blk) EHEAD "    " src ",\n    " blk "\n  ],\n" \
    "  \"signals\": [ { \"from\": \"A\", \"to\": \"B\" } ] }\n"

static void test_errors(void)
{
    const char *j, *msg;
    struct { const char *json, *mark, *text; } c[] = {
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"PID\", \"name\": \"B\", \"Kd\": 1, \"N\": 300,\n      \"Ts\": 0.01 }"),
          "\"N\"", "block 'B' (blocks[1]): parameter 'N': N Ts = 3: the forward-Euler derivative filter is unstable" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"PI\", \"name\": \"B\", \"upper\": 1,\n      \"lower\": 2 }"),
          "\"lower\"", "parameter 'lower': lower limit 2 is above the upper limit 1" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"PI\", \"name\": \"B\",\n      \"Ts\": [0.1, 0.2] }"),
          "\"Ts\"", "parameter 'Ts': the offset 0.2 must lie in [0, period) = [0, 0.1)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"PI\", \"name\": \"B\",\n      \"Ts\": -1 }"),
          "\"Ts\"", "parameter 'Ts': must be >= 0 (got -1)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] }",
                    "{ \"type\": \"PI\", \"name\": \"B\",\n      \"x0\": [1, 2, 3] }"),
          "\"x0\"", "parameter 'x0': has 3 elements but the input has width 2" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"SymmetricalPWM\", \"name\": \"B\",\n      \"fc\": 0 }"),
          "\"fc\"", "parameter 'fc': must be positive and finite (got 0)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"SymmetricalPWM\", \"name\": \"B\", \"fc\": 1000,\n      \"offset\": 0.001 }"),
          "\"offset\"", "parameter 'offset': 0.001 s is not below the carrier period 1/fc = 0.001 s" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"SymmetricalPWM\", \"name\": \"B\" }"),
          "\"B\"", "parameter 'fc' is required" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] }",
                    "{ \"type\": \"Clarke\", \"name\": \"B\" }"),
          "\"signals\"", "input 'abc' needs width 3, but 'A.1' has width 2" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\",\n      \"A\": \"[1 2]\" }"),
          "\"A\": \"[", "parameter 'A': is 1x2; the state matrix must be square" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\", \"A\": -1,\n      \"B\": \"[1 2; 3 4]\", \"C\": 1 }"),
          "\"B\": \"[", "parameter 'B': is 2x2 but must have 1 rows (one per state)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\", \"A\": -1, \"B\": 1,\n      \"C\": \"[1 1]\" }"),
          "\"C\": \"[", "parameter 'C': is 1x2 but must have 1 columns (one per state)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\", \"A\": -1, \"B\": 1, \"C\": 1,\n      \"D\": \"[1 1]\" }"),
          "\"D\": \"[", "parameter 'D': is 1x2 but must be 1x1 (outputs x inputs)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\", \"A\": \"-eye(2)\", \"B\": \"[1; 1]\", \"C\": \"[1 1]\",\n      \"x0\": [1, 2, 3] }"),
          "\"x0\"", "parameter 'x0': has 3 elements; give 1 or 2 (one per state)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\", \"A\": -1, \"B\": 1, \"C\": 1 }"),
          "\"signals\"", "input '1' needs width 1, but 'A.1' has width 2" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"StateSpace\", \"name\": \"B\" }"),
          "\"B\"", "a system without states needs a D matrix of its size" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"DiscreteTransferFunction\", \"name\": \"B\",\n      \"num\": [1, 2, 3], \"den\": [1, 0.5], \"Ts\": 1 }"),
          "\"num\"", "parameter 'num': improper transfer function: the numerator has degree 2 but the denominator only 1" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"DiscreteTransferFunction\", \"name\": \"B\",\n      \"den\": [0, 1], \"Ts\": 1 }"),
          "\"den\"", "parameter 'den': the leading coefficient must be nonzero" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"DiscreteStateSpace\", \"name\": \"B\", \"A\": 0.5, \"B\": 1, \"C\": 1 }"),
          "\"B\"", "parameter 'Ts' is required" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"PID\", \"name\": \"B\", \"Kd\": 0.1,\n      \"N\": 0 }"),
          "\"N\"", "parameter 'N': must be positive with a derivative gain (got 0)" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"PID\", \"name\": \"B\",\n      \"antiwindup\": \"clamp\" }"),
          "\"antiwindup\"", "parameter 'antiwindup': 'clamp' is not one of clamping|back-calculation|none" },
        { ONE_INPUT("{ \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 }",
                    "{ \"type\": \"Derivative\", \"name\": \"B\",\n      \"N\": 0 }"),
          "\"N\"", "parameter 'N': must be positive and finite (got 0)" },
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        msg = lt_fails(c[k].json);
        CHECK_HAS(msg, c[k].text);
        CHECK_HAS(msg, lt_line_of(c[k].json, c[k].mark));
    }

    /* a reset input wider than the error */
    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"Constant\", \"name\": \"R\", \"value\": [0, 0, 0] },\n"
        "    { \"type\": \"PID\", \"name\": \"B\", \"reset\": \"rising\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"B.e\" }, { \"from\": \"R\", \"to\": \"B.reset\" } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'B' (blocks[2]): input 'reset' has width 3; give a scalar or one per element of 'e' (2)");
    CHECK_HAS(msg, lt_line_of(j, "\"PID\""));
    /* a PID without reset has no reset input */
    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"PID\", \"name\": \"B\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"B.reset\" } ] }\n";
    CHECK_HAS(lt_fails(j), "block 'B' (PID) has no input 'reset'");
    /* a NaN modulation index (here the square root of -1, computed at run
     * time: a NaN parameter is refused before) stops the run, naming the
     * block and the time */
    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": \"[0, -1]\" },\n"
        "    { \"type\": \"SymmetricalPWM\", \"name\": \"B\", \"fc\": 100 },\n"
        "    { \"type\": \"MathFunction\", \"name\": \"S\", \"function\": \"sqrt\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"S\" }, { \"from\": \"S\", \"to\": \"B\" } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'B' (blocks[1]): the modulation index m(2) is NaN");
    CHECK_HAS(msg, lt_line_of(j, "\"SymmetricalPWM\""));
}

int main(void)
{
    lt_init();
    test_transforms();
    test_pid_step();
    test_pi_loop();
    test_antiwindup();
    test_clamp_sliding();
    test_reset();
    test_pid_sampled();
    test_pwm_edges();
    test_pwm_events();
    test_pwm_offset();
    test_state_space();
    test_discrete_systems();
    test_derivative();
    test_errors();
    lt_cleanup();
    return MT_DONE();
}
