/* test_routing.c: Goto/From (local to a subsystem level, and their errors
 * naming the blocks), Selector, TransportDelay (a delayed sine, a delayed
 * step — the jump located delay seconds later — and the delay differential
 * equation x' = -x(t - 1) against its solution by steps), and Memory (one
 * major step late, breaking an algebraic loop).
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

#define HEAD(stop, tol) "{ \"flange\": 1, \"name\": \"t\", \"simulation\": { \"stop\": " #stop \
    ", \"reltol\": " #tol " },\n  \"blocks\": [\n"
/* The delay's history is the input at the integrator's steps, interpolated
 * by a polynomial of degree up to 5: its error falls as h^5 with the step
 * (4e-8 at h = 0.02, 4e-9 at 0.01 for the equation below).  The signals
 * here are slow for the integrator, so the steps are capped. */
#define HEAD_STEP(stop, tol, h) "{ \"flange\": 1, \"name\": \"t\", \"simulation\": { \"stop\": " #stop \
    ", \"reltol\": " #tol ", \"max_step\": " #h " },\n  \"blocks\": [\n"

/*---- Goto / From ----*/

/* The same tag at the top and inside a subsystem: each From reads its own level. */
static void test_goto_from(void)
{
    Model *m = lt_run(HEAD(1, 1e-6)
        "    { \"type\": \"Sine\", \"name\": \"s\", \"amplitude\": 2, \"frequency\": 3 },\n"
        "    { \"type\": \"Goto\", \"name\": \"G\", \"tag\": \"x\" },\n"
        "    { \"type\": \"From\", \"name\": \"F\", \"tag\": \"x\" },\n"
        "    { \"type\": \"From\", \"name\": \"F2\", \"tag\": \"x\" },\n"
        "    { \"type\": \"Subsystem\", \"name\": \"Sub\", \"blocks\": [\n"
        "        { \"type\": \"Constant\", \"name\": \"c\", \"value\": [4, 5] },\n"
        "        { \"type\": \"Goto\", \"name\": \"G\", \"tag\": \"x\" },\n"
        "        { \"type\": \"From\", \"name\": \"F\", \"tag\": \"x\" },\n"
        "        { \"type\": \"Outport\", \"name\": \"y\" } ],\n"
        "      \"signals\": [ { \"from\": \"c\", \"to\": \"G\" }, { \"from\": \"F\", \"to\": \"y\" } ] },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"s\", \"f\", \"f2\", \"sub\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"s\", \"to\": [\"G\", \"S.s\"] }, { \"from\": \"F\", \"to\": \"S.f\" },\n"
        "    { \"from\": \"F2\", \"to\": \"S.f2\" }, { \"from\": \"Sub.y\", \"to\": \"S.sub\" } ] }\n");
    if (!m)
        return;
    Col s = lt_col(m, "S", "s"), f = lt_col(m, "S", "f"), f2 = lt_col(m, "S", "f2");
    double e = 0;
    for (size_t i = 0; i < s.n; i++)
        e = fmax(e, fmax(fabs(s.y[i] - f.y[i]), fabs(s.y[i] - f2.y[i])));
    CHECK(s.n > 10);
    CHECK_NEAR(e, 0, 0);
    CHECK_NEAR(rm_final(m, "S", "sub[1]"), 4, 0);
    CHECK_NEAR(rm_final(m, "S", "sub[2]"), 5, 0);
    col_free(&s);
    col_free(&f);
    col_free(&f2);
    rm_free(m);
}

/*---- Selector ----*/

static void test_selector(void)
{
    Model *m = lt_run(HEAD(1, 1e-6)
        "    { \"type\": \"Constant\", \"name\": \"c\", \"value\": [10, 20, 30] },\n"
        "    { \"type\": \"Selector\", \"name\": \"P\", \"indices\": [3, 1, 1] },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"p\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"c\", \"to\": \"P\" }, { \"from\": \"P\", \"to\": \"S.p\" } ] }\n");
    if (!m)
        return;
    CHECK_NEAR(rm_final(m, "S", "p[1]"), 30, 0);
    CHECK_NEAR(rm_final(m, "S", "p[2]"), 10, 0);
    CHECK_NEAR(rm_final(m, "S", "p[3]"), 10, 0);
    rm_free(m);
}

/*---- TransportDelay ----*/

static double delayed_sine(double t) { return t < 0.7 ? 0.3 : sin(2 * (t - 0.7)); }

static void test_delay_sine_step(void)
{
    Model *m = lt_run(HEAD_STEP(5, 1e-8, 0.01)
        "    { \"type\": \"Sine\", \"name\": \"u\", \"amplitude\": 1, \"frequency\": 2 },\n"
        "    { \"type\": \"TransportDelay\", \"name\": \"D\", \"delay\": 0.7, \"x0\": 0.3 },\n"
        "    { \"type\": \"Step\", \"name\": \"st\", \"time\": 0.3, \"before\": -1, \"after\": 2 },\n"
        "    { \"type\": \"TransportDelay\", \"name\": \"Ds\", \"delay\": 0.5, \"x0\": 7 },\n"
        "    { \"type\": \"TransportDelay\", \"name\": \"D0\", \"delay\": 0 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\", \"ys\", \"y0\", \"u\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"u\", \"to\": [\"D\", \"D0\", \"S.u\"] }, { \"from\": \"D\", \"to\": \"S.y\" },\n"
        "    { \"from\": \"st\", \"to\": \"Ds\" }, { \"from\": \"Ds\", \"to\": \"S.ys\" },\n"
        "    { \"from\": \"D0\", \"to\": \"S.y0\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "y"), ys = lt_col(m, "S", "ys"), y0 = lt_col(m, "S", "y0"), u = lt_col(m, "S", "u");
    CHECK_NEAR(lt_maxerr(&y, 0, 0.7 - 1e-12, delayed_sine), 0, 0);
    CHECK_NEAR(lt_maxerr(&y, 0.7 + 1e-12, 5, delayed_sine), 0, 1e-7);
    /* the jumps from x0 at 0.7 and 0.5 and the step's at 0.3 + 0.5 = 0.8, each at its instant */
    CHECK_NEAR(lt_at(&y, 0.7), 0, 1e-15);
    CHECK_NEAR(lt_at(&ys, 0.5 - 1e-9), 7, 0);
    CHECK_NEAR(lt_at(&ys, 0.5), -1, 0);
    CHECK_NEAR(lt_at(&ys, 0.8 - 1e-9), -1, 0);
    CHECK_NEAR(lt_at(&ys, 0.8), 2, 0);
    int pair = 0;
    for (size_t i = 1; i < ys.n; i++)
        pair |= ys.t[i] == ys.t[i - 1] && fabs(ys.t[i] - 0.8) < 1e-12 && ys.y[i - 1] == -1 && ys.y[i] == 2;
    CHECK(pair);
    double e0 = 0;
    for (size_t i = 0; i < u.n; i++)
        e0 = fmax(e0, fabs(u.y[i] - y0.y[i]));
    CHECK_NEAR(e0, 0, 0);     /* no delay: the input itself */
    col_free(&y);
    col_free(&ys);
    col_free(&y0);
    col_free(&u);
    rm_free(m);
}

/* x' = -x(t - 1), x = 1 up to 0: x = 1 - t on [0, 1], then
 * x = -(2t - t^2/2 - 3/2) on [1, 2], and on [2, 3]
 * x' = (2(t-1) - (t-1)^2/2 - 3/2): x = -1/2 + [(t-1)^2 - (t-1)^3/6 - 3(t-1)/2] from 2. */
static double dde(double t)
{
    if (t <= 1)
        return 1 - t;
    if (t <= 2)
        return -(2 * t - t * t / 2 - 1.5);
    double a = t - 1, b = 1;
    return -0.5 + (a * a - a * a * a / 6 - 1.5 * a) - (b * b - b * b * b / 6 - 1.5 * b);
}

static void test_delay_feedback(void)
{
    Model *m = lt_run(HEAD_STEP(3, 1e-9, 0.01)
        "    { \"type\": \"Integrator\", \"name\": \"x\", \"x0\": 1 },\n"
        "    { \"type\": \"TransportDelay\", \"name\": \"D\", \"delay\": 1, \"x0\": 1 },\n"
        "    { \"type\": \"Gain\", \"name\": \"k\", \"K\": -1 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"x\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"x\", \"to\": [\"D\", \"S.x\"] }, { \"from\": \"D\", \"to\": \"k\" },\n"
        "    { \"from\": \"k\", \"to\": \"x\" } ] }\n");
    if (!m)
        return;
    Col x = lt_col(m, "S", "x");
    /* within reltol of the range (1.5): the corners the delay passes on
     * around the loop (of the second derivative at 1, the third at 2) are
     * breakpoints of its history */
    CHECK_NEAR(lt_maxerr(&x, 0, 3, dde), 0, 1.5e-9);
    CHECK_NEAR(lt_val(&x, 2), -0.5, 1.5e-9);
    col_free(&x);
    rm_free(m);
}

/*---- Memory ----*/

/* Memory of the clock: its output takes, one step late, the times of the
 * integrator's accepted steps — each value is a recorded step end, they
 * increase, and one of them goes by per step.  In a loop it breaks the
 * algebraic loop: x = sin 5t + x(previous step)/2, checked step by step. */
static void test_memory(void)
{
    Model *m = lt_run(HEAD(1, 1e-6)
        "    { \"type\": \"Clock\", \"name\": \"t\" },\n"
        "    { \"type\": \"Memory\", \"name\": \"M\", \"x0\": -1 },\n"
        "    { \"type\": \"Sine\", \"name\": \"s\", \"frequency\": 5 },\n"
        "    { \"type\": \"Sum\", \"name\": \"x\", \"signs\": \"++\" },\n"
        "    { \"type\": \"Memory\", \"name\": \"L\" },\n"
        "    { \"type\": \"Gain\", \"name\": \"k\", \"K\": 0.5 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"m\", \"x\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"t\", \"to\": \"M\" }, { \"from\": \"M\", \"to\": \"S.m\" },\n"
        "    { \"from\": \"s\", \"to\": \"x.1\" }, { \"from\": \"x\", \"to\": [\"L\", \"S.x\"] },\n"
        "    { \"from\": \"L\", \"to\": \"k\" }, { \"from\": \"k\", \"to\": \"x.2\" } ] }\n");
    if (!m)
        return;
    Col y = lt_col(m, "S", "m"), x = lt_col(m, "S", "x");
    double *ends = malloc((y.n + 1) * sizeof *ends);
    int ne = 0, bad = 0;
    for (size_t i = 0; i < y.n; i++) {
        bad += !(y.y[i] < y.t[i]);                       /* always a time already past */
        if (y.y[i] != -1 && (ne == 0 || y.y[i] != ends[ne - 1])) {
            bad += ne > 0 && !(y.y[i] > ends[ne - 1]);
            ends[ne++] = y.y[i];
        }
    }
    for (int k = 0; k < ne; k++) {                      /* each one a recorded sample time */
        int found = 0;
        for (size_t i = 0; i < y.n && !found; i++)
            found = y.t[i] == ends[k];
        bad += !found;
    }
    CHECK(bad == 0);
    CHECK(ne >= m->n_steps - 2 && ne <= m->n_steps);   /* one per step (the last two still to come) */
    double e = 0;                                       /* x at step end k+1 from x at step end k */
    for (int k = 0; k + 1 < ne; k++)
        e = fmax(e, fabs(lt_at(&x, ends[k + 1]) - (sin(5 * ends[k + 1]) + 0.5 * lt_at(&x, ends[k]))));
    CHECK(ne > 10);
    CHECK_NEAR(e, 0, 1e-12);
    free(ends);
    col_free(&y);
    col_free(&x);
    rm_free(m);
}

/*---- errors ----*/

#define EHEAD "{ \"flange\": 1, \"name\": \"bad\", \"simulation\": { \"stop\": 1 },\n  \"blocks\": [\n"

static void test_errors(void)
{
    const char *j, *msg;
    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"Goto\", \"name\": \"G\", \"tag\": \"a\" },\n"
        "    { \"type\": \"From\", \"name\": \"F\", \"tag\": \"b\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"G\" } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'F' (blocks[2]): no Goto with tag 'b' at this level (tags here: 'a')");
    CHECK_HAS(msg, lt_line_of(j, "\"From\""));
    CHECK_HAS(msg, "hint: Goto and From tags are local");

    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"Goto\", \"name\": \"G1\", \"tag\": \"a\" },\n"
        "    { \"type\": \"Goto\", \"name\": \"G2\", \"tag\": \"a\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": [\"G1\", \"G2\"] } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'G2' (blocks[2]): tag 'a' is already used by Goto 'G1' (blocks[1]) at this level");
    CHECK_HAS(msg, lt_line_of(j, "\"G2\""));

    /* a Goto inside a subsystem is not seen from outside */
    j = EHEAD
        "    { \"type\": \"Subsystem\", \"name\": \"Sub\", \"blocks\": [\n"
        "        { \"type\": \"Constant\", \"name\": \"c\", \"value\": 1 },\n"
        "        { \"type\": \"Goto\", \"name\": \"G\", \"tag\": \"in\" } ],\n"
        "      \"signals\": [ { \"from\": \"c\", \"to\": \"G\" } ] },\n"
        "    { \"type\": \"From\", \"name\": \"F\", \"tag\": \"in\" }\n  ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'F' (blocks[1]): no Goto with tag 'in' at this level (tags here: none)");

    j = EHEAD
        "    { \"type\": \"Goto\", \"name\": \"G\", \"tag\": \"a\" },\n"
        "    { \"type\": \"From\", \"name\": \"F\", \"tag\": \"a\" }\n  ] }\n";
    CHECK_HAS(lt_fails(j), "block 'F' (blocks[1]): its Goto 'G' (tag 'a') has no input signal");

    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": 1 },\n"
        "    { \"type\": \"Goto\", \"name\": \"G\", \"tag\": \"a\" },\n"
        "    { \"type\": \"From\", \"name\": \"F\", \"tag\": \"a\" }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": [\"G\", \"F.1\"] } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'F' (blocks[2]): a From has no input to connect: it reads the signal of its Goto (tag 'a')");
    CHECK_HAS(msg, lt_line_of(j, "\"signals\""));

    j = EHEAD "    { \"type\": \"Goto\", \"name\": \"G\",\n      \"tag\": \"\" }\n  ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'G' (blocks[0]): parameter 'tag': must not be empty");
    CHECK_HAS(msg, lt_line_of(j, "\"tag\""));

    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"Selector\", \"name\": \"P\",\n      \"indices\": [1, 3] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"P\" } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'P' (blocks[1]): parameter 'indices': element 2 selects element 3, but the input has width 2");
    CHECK_HAS(msg, lt_line_of(j, "\"indices\""));
    j = EHEAD "    { \"type\": \"Selector\", \"name\": \"P\", \"indices\": [0, 1] }\n  ] }\n";
    CHECK_HAS(lt_fails(j), "parameter 'indices': must be >= 1 (got 0)");
    j = EHEAD "    { \"type\": \"Selector\", \"name\": \"P\", \"indices\": [1.5] }\n  ] }\n";
    CHECK_HAS(lt_fails(j), "parameter 'indices': element 1 is 1.5; indices are whole numbers from 1");

    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"TransportDelay\", \"name\": \"D\",\n      \"x0\": [1, 2, 3] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"D\" } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'D' (blocks[1]): parameter 'x0': has 3 elements but the input has width 2");
    CHECK_HAS(msg, lt_line_of(j, "\"x0\""));
    j = EHEAD "    { \"type\": \"TransportDelay\", \"name\": \"D\", \"delay\": -1 }\n  ] }\n";
    CHECK_HAS(lt_fails(j), "parameter 'delay': must be >= 0 (got -1)");
    j = EHEAD "    { \"type\": \"TransportDelay\", \"name\": \"D\",\n      \"delay\": \"inf\" }\n  ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'D' (blocks[0]): parameter 'delay': must be a finite number (got inf)");
    CHECK_HAS(msg, lt_line_of(j, "\"delay\""));
    j = EHEAD
        "    { \"type\": \"Constant\", \"name\": \"A\", \"value\": [1, 2] },\n"
        "    { \"type\": \"Memory\", \"name\": \"M\",\n      \"x0\": [1, 2, 3] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"A\", \"to\": \"M\" } ] }\n";
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'M' (blocks[1]): parameter 'x0': has 3 elements but the input has width 2");
    CHECK_HAS(msg, lt_line_of(j, "\"x0\""));
}

int main(void)
{
    lt_init();
    test_goto_from();
    test_selector();
    test_delay_sine_step();
    test_delay_feedback();
    test_memory();
    test_errors();
    lt_cleanup();
    return MT_DONE();
}
