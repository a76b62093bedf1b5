/* test_sources.c: the periodic generators (PulseGenerator, TriangleGenerator,
 * Sawtooth) against their formulas, their edges at the exact instants and
 * without drift over thousands of periods; SignalFromFile with linear and
 * zero-order-hold interpolation, every outside rule, located time points,
 * a path relative to the model; and the errors a user can reach, naming the
 * file, line and column.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

#include <sys/stat.h>

#define HEAD(stop, tol) "{ \"flange\": 1, \"name\": \"t\", \"simulation\": { \"stop\": " #stop \
    ", \"reltol\": " #tol " },\n  \"blocks\": [\n"
#define ONE_SCOPE(blk) HEAD(2, 1e-8) "    " blk ",\n" \
    "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\"] }\n" \
    "  ],\n  \"signals\": [ { \"from\": \"G\", \"to\": \"S.y\" } ] }\n"

/* The times where the trace jumps (two samples at one time with different values). */
static int jumps(const Col *c, double *t, int max)
{
    int n = 0;
    for (size_t i = 1; i < c->n; i++)
        if (c->t[i] == c->t[i - 1] && c->y[i] != c->y[i - 1]) {
            if (n < max)
                t[n] = c->t[i];
            n++;
        }
    return n;
}

/*---- periodic generators ----*/

static void test_pulse(void)
{
    Model *m = lt_run(ONE_SCOPE("{ \"type\": \"PulseGenerator\", \"name\": \"G\", \"high\": 2, \"low\": -1,\n"
                                "      \"period\": 0.3, \"duty\": 0.25, \"delay\": 0.1 }"));
    if (!m)
        return;
    Col y = lt_col(m, "S", "y");
    double t[64];
    int n = jumps(&y, t, 64), k_max = 0, bad = 0;
    /* rises at 0.1 + 0.3 k, falls 0.075 later, up to the stop time 2 */
    for (int k = 0; 0.1 + k * 0.3 < 2; k++) {
        double rise = 0.1 + k * 0.3, fall = rise + 0.25 * 0.3;
        bad += 2 * k >= n || t[2 * k] != rise || lt_at(&y, rise) != 2;
        if (fall < 2)
            bad += 2 * k + 1 >= n || t[2 * k + 1] != fall || lt_at(&y, fall) != -1;
        k_max = k;
    }
    CHECK(bad == 0);
    CHECK(n == 2 * k_max + 2);
    CHECK_NEAR(lt_at(&y, 0.09), -1, 0);    /* low before the delay */
    CHECK(m->n_events == 1 + n);
    col_free(&y);
    rm_free(m);

    /* 2000 periods of 1 ms: the last edge is where the formula puts it */
    m = lt_run(ONE_SCOPE("{ \"type\": \"PulseGenerator\", \"name\": \"G\", \"period\": 0.001, \"duty\": 0.4 }"));
    if (!m)
        return;
    y = lt_col(m, "S", "y");
    double *all = malloc(5000 * sizeof *all);
    n = jumps(&y, all, 5000);
    CHECK(n == 3999);                                 /* 2000 rises (the first at the start), 2000 falls */
    CHECK(n > 2 && all[n - 1] == 1999 * 0.001 + 0.4 * 0.001);
    CHECK(n > 2 && all[n - 2] == 1999 * 0.001);
    free(all);
    col_free(&y);
    rm_free(m);
}

static double tri_ref(double t)
{
    double ph = fmod(t - 0.1 + 1, 0.5);
    return ph < 0.15 ? -1 + 4 * ph / 0.15 : 3 - 4 * (ph - 0.15) / 0.35;
}

static double saw_ref(double t) { return 4 * t - floor(4 * t); }

static void test_triangle_sawtooth(void)
{
    Model *m = lt_run(HEAD(2, 1e-8)
        "    { \"type\": \"TriangleGenerator\", \"name\": \"T\", \"min\": -1, \"max\": 3, \"frequency\": 2,\n"
        "      \"duty\": 0.3, \"delay\": 0.1 },\n"
        "    { \"type\": \"Sawtooth\", \"name\": \"W\", \"frequency\": 4 },\n"
        "    { \"type\": \"Integrator\", \"name\": \"I\" },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"tri\", \"saw\", \"int\"] }\n"
        "  ],\n  \"signals\": [ { \"from\": \"T\", \"to\": [\"S.tri\", \"I\"] }, { \"from\": \"W\", \"to\": \"S.saw\" },\n"
        "    { \"from\": \"I\", \"to\": \"S.int\" } ] }\n");
    if (!m)
        return;
    Col tr = lt_col(m, "S", "tri"), sw = lt_col(m, "S", "saw");
    CHECK_NEAR(lt_maxerr(&tr, 0, 2, tri_ref), 0, 1e-12);
    /* the corners are samples, located: 0.1 + k/2 (at -1), 0.25 + k/2 (at 3) */
    int corners = 0;
    for (int k = 0; k < 8; k++) {
        double tc = (k & 1 ? 0.25 : 0.1) + 0.5 * (k / 2), yc = k & 1 ? 3 : -1;
        for (size_t i = 0; i < tr.n; i++)
            if (fabs(tr.t[i] - tc) < 1e-12 && fabs(tr.y[i] - yc) < 1e-12) {
                corners++;
                break;
            }
    }
    CHECK(corners == 8);
    double e = 0, t[16];
    for (size_t i = 0; i + 1 < sw.n; i++) {  /* (the last sample, at the stop time, is before its jump) */
        int before_jump = sw.t[i + 1] == sw.t[i] && sw.y[i + 1] != sw.y[i];
        e = fmax(e, fabs(sw.y[i] - (before_jump ? 1 : saw_ref(sw.t[i]))));
    }
    CHECK_NEAR(e, 0, 1e-12);
    int n = jumps(&sw, t, 16);
    CHECK(n == 7);
    for (int k = 0; k < n && k < 16; k++)
        CHECK(t[k] == (k + 1) * 0.25);
    /* its integral over 4 whole periods: 2 s at the mean (max + min)/2 = 1 */
    CHECK_NEAR(rm_final(m, "S", "int"), 2, 1e-7);
    col_free(&tr);
    col_free(&sw);
    rm_free(m);
}

/*---- SignalFromFile ----*/

static const char *csv_text =
    "# two signals\n"
    "  # indented comment\n"
    "time_s, a, b\n"
    "\n"
    "0.5, 1, 10\r\n"
    "1, 3, 10\n"
    "2.5, 2, -5\n"
    "4,2,0\n";

static const double ft[] = { 0.5, 1, 2.5, 4 }, fa[] = { 1, 3, 2, 2 }, fb[] = { 10, 10, -5, 0 };

/* Reference: element e of the table at t with interpolation zoh and rule out. */
static double ff_ref(double t, int e, int zoh, const char *out)
{
    const double *v = e ? fb : fa;
    int j = -1;
    for (int k = 0; k < 4; k++)
        if (ft[k] <= t)
            j = k;
    if (j < 0 || j == 3) {
        if (!strcmp(out, "zero"))
            return 0;
        if (!strcmp(out, "extrapolate") && !zoh) {
            int s = j < 0 ? 0 : 2;
            return v[s] + (v[s + 1] - v[s]) * (t - ft[s]) / (ft[s + 1] - ft[s]);
        }
        return j < 0 ? v[0] : v[3];
    }
    if (zoh)
        return v[j];
    return v[j] + (v[j + 1] - v[j]) * (t - ft[j]) / (ft[j + 1] - ft[j]);
}

static void test_from_file(void)
{
    char dir[200];
    snprintf(dir, sizeof dir, "%s/data", lt_dir);
    mkdir(dir, 0755);
    lt_write("data/sig.csv", csv_text);
    static const char *outs[] = { "hold", "extrapolate", "zero" };
    for (int zoh = 0; zoh < 2; zoh++)
        for (int o = 0; o < 3; o++)
            for (int ev = 0; ev < 2; ev++) {
                char json[2048];
                snprintf(json, sizeof json, HEAD(5, 1e-8)
                    "    { \"type\": \"SignalFromFile\", \"name\": \"F\", \"file\": \"data/sig.csv\",\n"
                    "      \"interpolation\": \"%s\", \"outside\": \"%s\", \"events\": %s },\n"
                    "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"y\"] }\n"
                    "  ],\n  \"signals\": [ { \"from\": \"F\", \"to\": \"S.y\" } ] }\n",
                    zoh ? "zoh" : "linear", outs[o], ev ? "true" : "false");
                Model *m = lt_run(json);
                if (!m)
                    continue;
                double err = 0;
                for (int e = 0; e < 2; e++) {
                    Col y = lt_col(m, "S", e ? "y[2]" : "y[1]");
                    for (size_t i = 0; i < y.n; i++) {
                        int before_jump = i + 1 < y.n && y.t[i + 1] == y.t[i];
                        double t = y.t[i], ref = ff_ref(before_jump ? t - 1e-9 : t, e, zoh, outs[o]);
                        if (!(before_jump && fabs(ff_ref(t - 1e-9, e, zoh, outs[o]) - y.y[i]) < 1e-7))
                            err = fmax(err, fabs(y.y[i] - ref));
                    }
                    /* located: the trace as drawn passes through every time point's
                     * value (a corner or a jump there is a sample; elsewhere the
                     * line between samples covers it) */
                    if (zoh || ev)
                        for (int k = 1; k < 4; k++)
                            CHECK_NEAR(lt_val(&y, ft[k]), ff_ref(ft[k], e, zoh, outs[o]), 1e-12);
                    col_free(&y);
                }
                if (err > 1e-9)
                    fprintf(stderr, "SignalFromFile %s %s events %d: error %g\n", zoh ? "zoh" : "linear",
                            outs[o], ev, err);
                CHECK_NEAR(err, 0, 1e-9);
                /* steps and ends located: start, then the points (zoh/events), else only where 'zero' jumps */
                int expect = 1 + (zoh || ev ? 4 : !strcmp(outs[o], "zero") ? 2 : 0);
                if (m->n_events != expect)
                    fprintf(stderr, "SignalFromFile %s %s events %d: %ld events, expected %d\n",
                            zoh ? "zoh" : "linear", outs[o], ev, m->n_events, expect);
                CHECK(m->n_events == expect);
                rm_free(m);
            }
}

/*---- errors ----*/

#define FF(file, extra) HEAD(5, 1e-6) "    { \"type\": \"SignalFromFile\", \"name\": \"F\",\n" \
    "      \"file\": \"" file "\"" extra " }\n  ] }\n"

static void test_errors(void)
{
    const char *msg, *j;
    struct { const char *csv, *text; } bad[] = {
        { "t,x\n0,1\n1,abc\n", "bad.csv:3:3: 'abc' is not a finite number" },
        { "t,x\n0,1\n1,2,3\n", "bad.csv:3:1: 3 cells where the header has 2" },
        { "0,1\n1,2\n1,3\n", "bad.csv:3:1: time 1 does not increase (the row before has 1)" },
        { "t,x\n0,1\n2,\n", "bad.csv:3:3: empty cell" },
        { "t,x\n0,1\n2, nan\n", "bad.csv:3:4: 'nan' is not a finite number" },
        { "t,x\n0,1\n2,1 2\n", "bad.csv:3:3: '1 2' is not a single number" },
        { "# nothing\nt,x\n", "has no rows of numbers" },
        { "t\n0\n1\n", "bad.csv:2:1: a row needs a time and at least one value" },
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        lt_write("bad.csv", bad[k].csv);
        j = FF("bad.csv", "");
        msg = lt_fails(j);
        CHECK_HAS(msg, bad[k].text);
        CHECK_HAS(msg, "block 'F' (blocks[0]): parameter 'file':");
        CHECK_HAS(msg, lt_line_of(j, "\"file\""));
    }
    j = FF("nope.csv", "");
    msg = lt_fails(j);
    CHECK_HAS(msg, "cannot read '");
    CHECK_HAS(msg, "/nope.csv': No such file or directory");
    CHECK_HAS(msg, lt_line_of(j, "\"file\""));
    j = FF(".", "");
    CHECK_HAS(lt_fails(j), "is not a regular file");
    {   /* a line of more than 1 MiB (a file that is not a table) */
        size_t n = (1 << 20) + 100;
        char *big = malloc(n + 8);
        memcpy(big, "0,1\n", 4);
        memset(big + 4, '1', n);
        strcpy(big + 4 + n, "\n");
        lt_write("big.csv", big);
        free(big);
        j = FF("big.csv", "");
        CHECK_HAS(lt_fails(j), "big.csv:2: the line is longer than 1048576 bytes");
    }
    lt_write("one.csv", "0,1\n");
    j = FF("one.csv", ", \"outside\": \"extrapolate\"");
    CHECK_HAS(lt_fails(j), "parameter 'outside': extrapolation needs at least two time points");
    /* 'error' outside the time points stops the run at the first instant past them */
    lt_write("short.csv", "0,1\n2,3\n");
    j = FF("short.csv", ", \"outside\": \"error\"");
    msg = lt_fails(j);
    CHECK_HAS(msg, "block 'F' (blocks[0]) at t = 2 s: parameter 'outside': the run goes on after the "
              "time points of 'short.csv' (0 to 2 s); choose hold, extrapolate or zero");
    CHECK_HAS(msg, lt_line_of(j, "\"outside\""));
    lt_write("late.csv", "1,1\n2,3\n");
    j = FF("late.csv", ", \"outside\": \"error\"");
    CHECK_HAS(lt_fails(j), "parameter 'outside': the run starts before the time points of 'late.csv' (1 to 2 s)");

    /* generators */
    struct { const char *json, *mark, *text; } c[] = {
        { ONE_SCOPE("{ \"type\": \"PulseGenerator\", \"name\": \"G\",\n      \"period\": 0 }"), "\"period\"",
          "block 'G' (blocks[0]): parameter 'period': must be positive and finite (got 0)" },
        { ONE_SCOPE("{ \"type\": \"PulseGenerator\", \"name\": \"G\",\n      \"duty\": 1.5 }"), "\"duty\"",
          "parameter 'duty': must be between 0 and 1 (got 1.5)" },
        { ONE_SCOPE("{ \"type\": \"TriangleGenerator\", \"name\": \"G\",\n      \"duty\": 1 }"), "\"duty\"",
          "parameter 'duty': 1 must lie strictly between 0 and 1 (for a ramp that jumps back, use Sawtooth)" },
        { ONE_SCOPE("{ \"type\": \"TriangleGenerator\", \"name\": \"G\", \"min\": 2,\n      \"max\": 1 }"), "\"max\"",
          "parameter 'max': 1 must be above 'min' (2)" },
        { ONE_SCOPE("{ \"type\": \"Sawtooth\", \"name\": \"G\",\n      \"frequency\": 0 }"), "\"frequency\"",
          "parameter 'frequency': must be positive and finite (got 0)" },
    };
    for (size_t k = 0; k < sizeof c / sizeof c[0]; k++) {
        msg = lt_fails(c[k].json);
        CHECK_HAS(msg, c[k].text);
        CHECK_HAS(msg, lt_line_of(c[k].json, c[k].mark));
    }
}

int main(void)
{
    lt_init();
    test_pulse();
    test_triangle_sawtooth();
    test_from_file();
    test_errors();
    lt_cleanup();
    return MT_DONE();
}
