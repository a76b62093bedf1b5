/* test_sweep.c: the pieces of `flange sweep` -- --vary values and their
 * errors, case order (product, zip, samples), random draws (reproducible,
 * and their mean and spread against the distributions'), measures on known
 * traces against closed forms, the table written and read back (quoting,
 * truncated rows, mismatches), the worker messages, one case of the
 * tutorial's vehicle against the free-travel closed form, a failing case,
 * and the pictures: dots of a 1-D sweep and heat-map cells pixel by pixel.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <math.h>
#include <stdlib.h>
#include <unistd.h>

#include "measure.h"
#include "render.h"
#include "rnd_int.h"
#include "sweep.h"
#include "trace.h"

static char err[2048];

static void test_vary(void)
{
    SwVary v;
    CHECK(sw_vary_parse(&v, "Backlash.b=0:0.001:0.003", NULL, err, sizeof err) == 0);
    CHECK_STR(v.name, "Backlash.b");
    CHECK_STR(v.values, "0:0.001:0.003");
    CHECK(v.kind == SW_GRID && v.n == 4);
    CHECK_NEAR(v.v[3], 0.003, 1e-15);
    sw_vary_free(&v);
    CHECK(sw_vary_parse(&v, "Sub/Sensor Error.e=[0 2.5 5]", NULL, err, sizeof err) == 0);
    CHECK_STR(v.name, "Sub/Sensor Error.e");
    CHECK(v.n == 3 && v.v[1] == 2.5);
    sw_vary_free(&v);
    CHECK(sw_vary_parse(&v, "J=linspace(1, 2, 5)'", NULL, err, sizeof err) == 0);   /* a column */
    CHECK(v.n == 5 && v.v[4] == 2);
    sw_vary_free(&v);
    /* the model's workspace evaluates VALUES */
    ExScope *ws = ex_scope_new(NULL);
    ex_scope_set_scalar(ws, "b_max", 0.012);
    CHECK(sw_vary_parse(&v, "Backlash.b=[0 b_max/2 b_max]", ws, err, sizeof err) == 0);
    CHECK(v.n == 3 && v.v[2] == 0.012 && v.v[1] == 0.006);
    sw_vary_free(&v);
    CHECK(sw_vary_parse(&v, "m=normal(1200, b_max * 1000)", ws, err, sizeof err) == 0);
    CHECK(v.kind == SW_NORMAL && v.a == 1200 && v.b == 12);
    sw_vary_free(&v);
    CHECK(sw_vary_parse(&v, "m=uniform(0.9*1200, 1.1*1200)", ws, err, sizeof err) == 0);
    CHECK(v.kind == SW_UNIFORM);
    CHECK_NEAR(v.a, 1080, 1e-12);
    sw_vary_free(&v);
    CHECK(sw_vary_parse(&v, "c=lognormal(log(45), 0.1)", ws, err, sizeof err) == 0);
    CHECK(v.kind == SW_LOGNORMAL);
    CHECK_NEAR(v.a, log(45), 1e-15);
    sw_vary_free(&v);
    /* errors, with the column inside the argument */
    CHECK(sw_vary_parse(&v, "Backlash.b=0:0.001:", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "--vary Backlash.b=0:0.001:: column 20:");
    CHECK(sw_vary_parse(&v, "Backlash.b=[0 bmax]", ws, err, sizeof err) == -1);
    CHECK_HAS(err, "column 15");
    CHECK_HAS(err, "bmax");
    CHECK(sw_vary_parse(&v, "Backlash.b", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "--vary needs NAME=VALUES");
    CHECK(sw_vary_parse(&v, "=1", NULL, err, sizeof err) == -1);
    CHECK(sw_vary_parse(&v, "b=[1 2; 3 4]", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "must be a vector, got a 2x2 matrix");
    CHECK(sw_vary_parse(&v, "b=[]", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "VALUES is empty");
    CHECK(sw_vary_parse(&v, "b=[1 inf]", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "value 2 of 2 is not finite");
    CHECK(sw_vary_parse(&v, "b=uniform(2, 1)", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "uniform(a, b) needs a < b");
    CHECK(sw_vary_parse(&v, "b=normal(1, -1)", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "sigma must be >= 0");
    CHECK(sw_vary_parse(&v, "b=normal(1)", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "normal takes two arguments, (mu, sigma), got 1");
    CHECK(sw_vary_parse(&v, "b=uniform(1, 2, 3)", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "got 3");
    CHECK(sw_vary_parse(&v, "b=uniform(1, 2) + 1", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "must close with ')' and stand alone");
    CHECK(sw_vary_parse(&v, "b=normal([1 2], 1)", NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "must be a number, got a 1x2 value");
    ex_scope_free(ws);
}

static Sweep sweep_of(SwVary *v, int n)
{
    Sweep sw = { 0 };
    sw.vary = v;
    sw.n_vary = n;
    sw.stop = NAN;
    sw.seed = 1;
    return sw;
}

static void test_cases(void)
{
    SwVary v[3];
    CHECK(sw_vary_parse(&v[0], "a=[1 2]", NULL, err, sizeof err) == 0);
    CHECK(sw_vary_parse(&v[1], "b=[10 20 30]", NULL, err, sizeof err) == 0);
    CHECK(sw_vary_parse(&v[2], "c=uniform(0, 1)", NULL, err, sizeof err) == 0);
    /* product: the last --vary changes fastest */
    Sweep sw = sweep_of(v, 2);
    double val[3];
    static const double pa[6] = { 1, 1, 1, 2, 2, 2 }, pb[6] = { 10, 20, 30, 10, 20, 30 };
    int same = 1;
    for (long k = 0; k < 6; k++) {
        sw_case_values(&sw, k, val);
        same &= val[0] == pa[k] && val[1] == pb[k];
    }
    CHECK(same);
    /* zip: element by element */
    v[1].n = 2;
    sw.zip = 1;
    sw_case_values(&sw, 1, val);
    CHECK(val[0] == 2 && val[1] == 20);
    v[1].n = 3;
    /* samples per grid point: grid outer, samples inner; draws depend on
     * the case alone, whatever order they are asked in */
    sw = sweep_of(v, 3);
    sw.samples = 4;
    sw.seed = 7;
    double first[24], again[24];
    for (long k = 0; k < 24; k++) {
        sw_case_values(&sw, k, val);
        first[k] = val[2];
        if (k == 5)
            CHECK(val[0] == 1 && val[1] == 20);    /* grid point 1 = (1, 20), sample 1 */
    }
    int equal = 1, inside = 1;
    for (long k = 23; k >= 0; k--) {
        sw_case_values(&sw, k, val);
        again[k] = val[2];
        equal &= again[k] == first[k];
        inside &= val[2] > 0 && val[2] < 1;
    }
    CHECK(equal);
    CHECK(inside);
    sw.seed = 8;
    sw_case_values(&sw, 0, val);
    CHECK(val[2] != first[0]);
    /* shards: round robin, from 1 */
    sw.shard_i = 2;
    sw.shard_n = 3;
    CHECK(!sw_in_shard(&sw, 0) && sw_in_shard(&sw, 1) && !sw_in_shard(&sw, 2) && sw_in_shard(&sw, 4));
    for (int j = 0; j < 3; j++)
        sw_vary_free(&v[j]);
}

/* Mean and standard deviation of n draws of vary 0 against the
 * distribution's: within 5 standard errors. */
static void moments(const char *spec, long n, double mean, double sd)
{
    SwVary v;
    CHECK(sw_vary_parse(&v, spec, NULL, err, sizeof err) == 0);
    Sweep sw = sweep_of(&v, 1);
    sw.samples = n;
    sw.seed = 12345;
    double s = 0, s2 = 0, val;
    for (long k = 0; k < n; k++) {
        sw_case_values(&sw, k, &val);
        s += val;
        s2 += val * val;
    }
    double m = s / (double)n, var = s2 / (double)n - m * m;
    CHECK_NEAR(m, mean, 5 * sd / sqrt((double)n));
    /* the standard error of a sample variance is about sd^2 sqrt(2/n) for
     * a normal; 6 of them covers the other two shapes here */
    CHECK_NEAR(var, sd * sd, 6 * sd * sd * sqrt(2.0 / (double)n) * 2);
    sw_vary_free(&v);
}

static void test_random(void)
{
    moments("a=uniform(2, 5)", 200000, 3.5, 3 / sqrt(12));
    moments("a=normal(1200, 50)", 200000, 1200, 50);
    /* lognormal(mu, s): mean exp(mu + s^2/2), variance (exp(s^2) - 1) exp(2 mu + s^2) */
    double mu = log(45), s = 0.25;
    moments("a=lognormal(log(45), 0.25)", 200000, exp(mu + s * s / 2),
            sqrt((exp(s * s) - 1) * exp(2 * mu + s * s)));
    /* every draw lies strictly inside (0, 1) */
    int ok = 1;
    for (long k = 0; k < 100000; k++) {
        double u = sw_uniform(99, k, 0, 0);
        ok &= u > 0 && u < 1;
    }
    CHECK(ok);
    CHECK(sw_uniform(1, 5, 0, 0) != sw_uniform(1, 5, 1, 0));
    CHECK(sw_uniform(1, 5, 0, 0) != sw_uniform(1, 5, 0, 1));
    CHECK(sw_uniform(1, 5, 0, 0) == sw_uniform(1, 5, 0, 0));
}

static void test_meas_parse(void)
{
    SwMeas m;
    CHECK(sw_meas_parse(&m, "Scope:Force [N]:cross 1e-6", err, sizeof err) == 0);
    CHECK_STR(m.scope, "Scope");
    CHECK_STR(m.trace, "Force [N]");
    CHECK(m.op == SM_CROSS && m.arg == 1e-6 && m.ncol == 1 && isnan(m.t0) && isnan(m.t1));
    sw_meas_free(&m);
    /* a heading with ':' inside; leading dashes; a window */
    CHECK(sw_meas_parse(&m, "Drive/Currents:Phase currents:ia:--amp 38.2 from 1 to 2", err,
                        sizeof err) == 0);
    CHECK_STR(m.scope, "Drive/Currents");
    CHECK_STR(m.trace, "Phase currents:ia");
    CHECK(m.op == SM_AMP && m.arg == 38.2 && m.t0 == 1 && m.t1 == 2);
    sw_meas_free(&m);
    CHECK(sw_meas_parse(&m, "S:y:fft 3", err, sizeof err) == 0);
    CHECK(m.op == SM_FFT && m.nfft == 3 && m.ncol == 6);
    char h[256];
    sw_meas_heading(&m, 3, h, sizeof h);
    CHECK_STR(h, "S:y:fft 3 a2");
    sw_meas_free(&m);
    static const char *const plain[] = { "final", "max", "min", "argmax", "argmin", "mean", "rms",
                                         "ptp", "period", "freq", "fft", "at 0.5" };
    int all = 1;
    for (int k = 0; k < 12; k++) {
        char spec[64];
        snprintf(spec, sizeof spec, "S:y:%s", plain[k]);
        all &= sw_meas_parse(&m, spec, err, sizeof err) == 0;
        sw_meas_free(&m);
    }
    CHECK(all);
    CHECK(sw_meas_parse(&m, "Scope:Force [N]", err, sizeof err) == -1);
    CHECK_HAS(err, "--measure needs SCOPE:TRACE:OPTION");
    CHECK(sw_meas_parse(&m, "Scope:Force [N]:maxx", err, sizeof err) == -1);
    CHECK_HAS(err, "unknown option 'maxx' (did you mean 'max'?)");
    CHECK(sw_meas_parse(&m, "Scope:Force [N]:cross", err, sizeof err) == -1);
    CHECK_HAS(err, "cross needs a number");
    CHECK(sw_meas_parse(&m, "Scope:Force [N]:cross x", err, sizeof err) == -1);
    CHECK_HAS(err, "cross needs a number, got 'x'");
    CHECK(sw_meas_parse(&m, "S:y:amp -1", err, sizeof err) == -1);
    CHECK_HAS(err, "amp F needs a positive frequency");
    CHECK(sw_meas_parse(&m, "S:y:fft 0", err, sizeof err) == -1);
    CHECK_HAS(err, "fft N needs N from 1 to 1000");
    CHECK(sw_meas_parse(&m, "S:y:max from 2 to 1", err, sizeof err) == -1);
    CHECK_HAS(err, "the window is empty");
    CHECK(sw_meas_parse(&m, "S:y:max until 2", err, sizeof err) == -1);
    CHECK_HAS(err, "unexpected 'until'");
    CHECK(sw_meas_parse(&m, "S:y:max to", err, sizeof err) == -1);
    CHECK_HAS(err, "to needs a time in seconds");
    CHECK(sw_meas_parse(&m, "S:y:", err, sizeof err) == -1);
    CHECK_HAS(err, "no OPTION");
    CHECK(sw_meas_parse(&m, ":y:max", err, sizeof err) == -1);
    CHECK_HAS(err, "the SCOPE is empty");
}

/* A model with one scope "S" recording y = 1 + 2 sin(2 pi 5 t) over [0, 1]
 * in 4001 samples, and a second trace z. */
static Model *fake_model(double zbad)
{
    Model *m = calloc(1, sizeof *m);
    ScopeRec *s = calloc(1, sizeof *s);
    s->path = strdup("S");
    s->stem = strdup("S");
    s->n_cols = 2;
    s->col = calloc(2, sizeof *s->col);
    s->col[0] = strdup("y");
    s->col[1] = strdup("z");
    s->n_plots = 2;
    s->plot = calloc(2, sizeof *s->plot);
    s->plot[0] = (ScopePlot){ strdup("y"), 0, 1, NAN, NAN };
    s->plot[1] = (ScopePlot){ strdup("z"), 1, 1, NAN, NAN };
    for (int i = 0; i <= 4000; i++) {
        double t = i / 4000.0, row[2] = { 1 + 2 * sin(2 * M_PI * 5 * t), i == 2000 ? zbad : t };
        trace_append(s, t, row);
    }
    m->scope = s;
    m->n_scope = 1;
    return m;
}

static void free_fake(Model *m)
{
    trace_free(m->scope);
    free(m->scope);
    free(m);
}

static double eval(const Model *m, const char *spec, int *rc)
{
    SwMeas ms;
    double v[10] = { NAN };
    if (sw_meas_parse(&ms, spec, err, sizeof err) != 0) {
        *rc = -2;
        return NAN;
    }
    *rc = sw_meas_eval(&ms, m, v, err, sizeof err);
    sw_meas_free(&ms);
    return v[0];
}

static void test_meas_eval(void)
{
    Model *m = fake_model(0.5);
    int rc;
    CHECK_NEAR(eval(m, "S:y:max", &rc), 3, 1e-6);
    CHECK(rc == 0);
    CHECK_NEAR(eval(m, "S:y:min", &rc), -1, 1e-6);
    CHECK_NEAR(eval(m, "S:y:argmax", &rc), 0.05, 1e-9);    /* the first crest */
    CHECK_NEAR(eval(m, "S:y:mean", &rc), 1, 1e-6);
    CHECK_NEAR(eval(m, "S:y:rms", &rc), sqrt(3), 1e-5);     /* sqrt(1 + 2^2/2) */
    CHECK_NEAR(eval(m, "S:y:ptp", &rc), 4, 1e-5);
    CHECK_NEAR(eval(m, "S:y:final", &rc), 1, 1e-9);
    CHECK_NEAR(eval(m, "S:y:at 0.025", &rc), 1 + 2 * sin(M_PI / 4), 1e-5);
    CHECK_NEAR(eval(m, "S:y:period", &rc), 0.2, 1e-5);
    /* the spectrum's numbers are measure.c's own (tested there): the sweep
     * gives exactly them */
    size_t ns = m->scope->n;
    double *ty = malloc(ns * sizeof *ty);
    for (size_t i = 0; i < ns; i++)
        ty[i] = m->scope->y[2 * i];
    CHECK(eval(m, "S:y:freq", &rc) == meas_freq(m->scope->t, ty, ns));
    CHECK_NEAR(eval(m, "S:y:freq", &rc), 5, 5e-3);
    CHECK_NEAR(eval(m, "S:y:amp 5", &rc), 2, 1e-4);
    /* 1 + 2 sin(w t) = 2 first at sin = 1/2: t = 1/60 */
    CHECK_NEAR(eval(m, "S:y:cross 2", &rc), 1.0 / 60, 1e-6);
    CHECK_NEAR(eval(m, "S:y:max from 0.3 to 0.32", &rc), 1 + 2 * sin(2 * M_PI * 5 * 0.3), 1e-6);
    CHECK_NEAR(eval(m, "S:z:final", &rc), 1, 1e-12);         /* a one-column plot by label */
    /* fft: frequency and amplitude of the largest component */
    SwMeas ms;
    double v[4] = { NAN, NAN, NAN, NAN };
    CHECK(sw_meas_parse(&ms, "S:y:fft 2", err, sizeof err) == 0);
    CHECK(sw_meas_eval(&ms, m, v, err, sizeof err) == 0);
    double ff[2], aa[2];
    int nf = meas_fft(m->scope->t, ty, ns, 2, ff, aa);
    CHECK(nf >= 1 && v[0] == ff[0] && v[1] == aa[0]);
    CHECK(nf == 2 ? v[2] == ff[1] && v[3] == aa[1] : isnan(v[2]));
    sw_meas_free(&ms);
    free(ty);
    /* no value: the reasons of `flange measure` */
    eval(m, "S:y:cross 5", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "trace 'y' does not cross that level in the window");
    eval(m, "S:y:at 7", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "time 7 is outside the trace's span [0, 1]");
    eval(m, "S:y:max from 2 to 3", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "no samples of 'y' in the window [2, 3]");
    eval(m, "S:z:period", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "fewer than two maxima");
    eval(m, "S:w:max", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "this case has no trace 'w'");
    eval(m, "T:y:max", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "this case has no scope 'T'");
    /* a check against the compiled model, with suggestions */
    DiagList d = { 0 };
    char *text = NULL;
    size_t len = 0;
    d.out = open_memstream(&text, &len);
    CHECK(sw_meas_parse(&ms, "S:yy:max", err, sizeof err) == 0);
    CHECK(sw_meas_check(&ms, m, &d) == -1);
    sw_meas_free(&ms);
    CHECK(sw_meas_parse(&ms, "Sc:y:max", err, sizeof err) == 0);
    CHECK(sw_meas_check(&ms, m, &d) == -1);
    sw_meas_free(&ms);
    fclose(d.out);
    CHECK_HAS(text, "scope 'S' has no trace 'yy' (did you mean 'y'?)");
    CHECK_HAS(text, "hint: its traces: 'y', 'z'");
    CHECK_HAS(text, "the model has no scope 'Sc' (did you mean 'S'?)");
    free(text);
    free_fake(m);
    /* a trace that is not finite somewhere: no number rather than a wrong one */
    m = fake_model(NAN);
    eval(m, "S:z:max", &rc);
    CHECK(rc == -1);
    CHECK_HAS(err, "trace 'z' is not finite (nan) at t = 0.5 s");
    CHECK_NEAR(eval(m, "S:y:max", &rc), 3, 1e-6);   /* the other trace is fine */
    free_fake(m);
}

static void test_csv(void)
{
    char *b = NULL;
    size_t len = 0, cap = 0;
    CHECK(sw_csv_field(&b, &len, &cap, "plain") == 0);
    CHECK_STR(b, "plain");
    len = 0;
    CHECK(sw_csv_field(&b, &len, &cap, "a, \"b\"") == 0);
    CHECK_STR(b, "\"a, \"\"b\"\"\"");
    char *f[8];
    int n = sw_csv_split("1,\"a, \"\"b\"\"\",,x", f, 8);
    CHECK(n == 4);
    if (n == 4) {
        CHECK_STR(f[1], "a, \"b\"");
        CHECK_STR(f[2], "");
        CHECK_STR(f[3], "x");
        for (int k = 0; k < n; k++)
            free(f[k]);
    }
    CHECK(sw_csv_split("1,\"open", f, 8) == -1);
    CHECK(sw_csv_split("1,\"a\"b", f, 8) == -1);
    CHECK(sw_csv_split("1,2,3", f, 2) == -1);
    free(b);
}

/* The error of reading back a table file of this text (--resume). */
static const char *load_error(const Sweep *sw, const char *path, const char *head, const char *rows)
{
    FILE *fp = fopen(path, "w");
    fputs(head, fp);
    fputs(rows, fp);
    fclose(fp);
    SwTable u;
    int found;
    strcpy(err, "(no error)");
    if (sw_table_init(&u, sw) != 0 || sw_table_load(&u, sw, path, &found, err, sizeof err) == 0)
        strcpy(err, "(no error)");
    sw_table_free(&u);
    return err;
}

static void test_table(void)
{
    SwVary v;
    CHECK(sw_vary_parse(&v, "Backlash.b=[0 0.5 1]", NULL, err, sizeof err) == 0);
    SwMeas ms[2];
    CHECK(sw_meas_parse(&ms[0], "Scope:Force [N]:cross 1e-6", err, sizeof err) == 0);
    CHECK(sw_meas_parse(&ms[1], "Scope:a, b:max", err, sizeof err) == 0);
    Sweep sw = sweep_of(&v, 1);
    sw.meas = ms;
    sw.n_meas = 2;
    sw.n_mcol = 2;
    sw.n_cases = 3;
    SwTable t;
    CHECK(sw_table_init(&t, &sw) == 0);
    CHECK(t.n_col == 6);
    double m0[2] = { 0.1, NAN }, m2[2] = { 1.0 / 3, 2 };
    SwResult r0 = { .k = 0, .ok = 1, .wall_ms = 1.25, .m = m0 };
    SwResult r2 = { .k = 2, .ok = 0, .wall_ms = 0.5, .m = m2, .msg = "model.json:3:4: error: bad, \"very\"" };
    double val0 = 0, val2 = 1;
    CHECK(sw_table_put(&t, &sw, &val0, &r0) == 0);
    CHECK(sw_table_put(&t, &sw, &val2, &r2) == 0);
    CHECK(sw_table_put(&t, &sw, &val2, &r2) == -1);       /* a case goes in once */
    CHECK(t.n_done == 2 && t.n_failed == 1);
    char dir[] = "/tmp/flange_test_sweep_XXXXXX", path[256];
    CHECK(mkdtemp(dir) != NULL);
    snprintf(path, sizeof path, "%s/sweep.csv", dir);
    CHECK(sw_table_write(&t, path, err, sizeof err) == 0);
    FILE *fp = fopen(path, "r");
    char text[2048] = "";
    size_t got = fp ? fread(text, 1, sizeof text - 1, fp) : 0;
    text[got] = 0;
    if (fp)
        fclose(fp);
    CHECK_STR(text, "case,Backlash.b,Scope:Force [N]:cross 1e-6,\"Scope:a, b:max\",status,wall_ms\n"
                    "1,0,0.1,,ok,1.250\n"
                    "3,1,0.3333333333333333,2,\"model.json:3:4: error: bad, \"\"very\"\"\",0.500\n");
    /* read back: the rows as written */
    SwTable u;
    int found;
    CHECK(sw_table_init(&u, &sw) == 0);
    CHECK(sw_table_load(&u, &sw, path, &found, err, sizeof err) == 0);
    CHECK(found && u.n_done == 2 && u.n_failed == 1);
    CHECK(u.row[1] == NULL);
    CHECK_STR(u.row[2], "3,1,0.3333333333333333,2,\"model.json:3:4: error: bad, \"\"very\"\"\",0.500");
    sw_table_free(&u);
    /* a row cut off by a kill is not a row */
    fp = fopen(path, "a");
    fputs("2,0.5,0.2", fp);
    fclose(fp);
    CHECK(sw_table_init(&u, &sw) == 0);
    CHECK(sw_table_load(&u, &sw, path, &found, err, sizeof err) == 0);
    CHECK(u.n_done == 2 && u.row[1] == NULL);
    sw_table_free(&u);
    /* another sweep's values, columns, duplicates: errors with the line */
    v.v[2] = 2;
    CHECK(sw_table_init(&u, &sw) == 0);
    CHECK(sw_table_load(&u, &sw, path, &found, err, sizeof err) == -1);
    CHECK_HAS(err, "sweep.csv:3: case 3 has Backlash.b = 1, but this sweep's case 3 has 2");
    sw_table_free(&u);
    v.v[2] = 1;
    static const char head[] = "case,Backlash.b,Scope:Force [N]:cross 1e-6,\"Scope:a, b:max\",status,wall_ms\n";
    CHECK_HAS(load_error(&sw, path, "case,Backlash.b,other,\"Scope:a, b:max\",status,wall_ms\n", ""),
              "the columns are not this sweep's");
    CHECK_HAS(load_error(&sw, path, head, "1,0,1,2,ok,1\n1,0,1,2,ok,1\n"), "sweep.csv:3: case 1 appears twice");
    CHECK_HAS(load_error(&sw, path, head, "4,0,1,2,ok,1\n"), "'4' is not a case number of this sweep (1 to 3)");
    CHECK_HAS(load_error(&sw, path, head, "1,0,1,2\n"), "sweep.csv:2: 4 fields, the header has 6");
    CHECK_HAS(load_error(&sw, path, "", ""), "no header line");
    unlink(path);
    CHECK(sw_table_init(&u, &sw) == 0);
    CHECK(sw_table_load(&u, &sw, path, &found, err, sizeof err) == 0 && !found);
    sw_table_free(&u);
    rmdir(dir);
    sw_table_free(&t);
    sw_meas_free(&ms[0]);
    sw_meas_free(&ms[1]);
    sw_vary_free(&v);
}

static void test_messages(void)
{
    double val[3] = { 1.5, -2, 1e-300 }, back[3];
    char *buf;
    long k = 0;
    size_t n = sw_case_pack(41, val, 3, &buf);
    CHECK(n > 0 && sw_case_unpack(buf, n, 3, &k, back) == 0);
    CHECK(k == 41 && back[0] == 1.5 && back[1] == -2 && back[2] == 1e-300);
    CHECK(sw_case_unpack(buf, n - 1, 3, &k, back) == -1);
    free(buf);
    n = sw_case_pack(-1, NULL, 0, &buf);
    CHECK(sw_case_unpack(buf, n, 3, &k, back) == 0 && k == -1);
    free(buf);
    double m[2] = { 0.25, NAN };
    SwResult r = { .k = 7, .ok = 0, .wall_ms = 1.5, .sim_ms = 1, .m = m, .msg = "bad", .warn = NULL }, s;
    n = sw_result_pack(&r, 2, &buf);
    CHECK(sw_result_unpack(buf, n, 2, &s) == 0);
    CHECK(s.k == 7 && !s.ok && s.wall_ms == 1.5 && s.m[0] == 0.25 && isnan(s.m[1]));
    CHECK_STR(s.msg, "bad");
    CHECK(s.warn == NULL);
    sw_result_free(&s);
    CHECK(sw_result_unpack(buf, n + 0 - 3, 2, &s) == -1);
    free(buf);
}

/* One case of the tutorial's vehicle: the motor (J = 0.014 kg m^2) starts
 * from rest under 1 Nm; the shaft's far end is massless, so while the
 * backlash is open the spring and damper carry nothing and the motor turns
 * freely, theta = T t^2 / (2 J), until it has closed half the free play,
 * b/2 (the vehicle side is held by the frictions).  The force appears at
 * that instant: t = sqrt(J b / T). */
static void test_run_case(void)
{
    SwVary v;
    CHECK(sw_vary_parse(&v, "Backlash.b=[0.006 0.01]", NULL, err, sizeof err) == 0);
    SwMeas ms[2];
    CHECK(sw_meas_parse(&ms[0], "Scope:Force [N]:cross 1e-6", err, sizeof err) == 0);
    CHECK(sw_meas_parse(&ms[1], "Scope:Force [N]:final", err, sizeof err) == 0);
    SetArg set[1] = { { "Torque demand.value", "1" } };
    Sweep sw = sweep_of(&v, 1);
    sw.model = "models/mechanical_domain_2.json";
    sw.dir = "/tmp";
    sw.set = set;
    sw.n_set = 1;
    sw.meas = ms;
    sw.n_meas = 2;
    sw.n_mcol = 2;
    sw.n_cases = 2;
    SwResult r;
    for (long k = 0; k < 2; k++) {
        double b;
        sw_case_values(&sw, k, &b);
        sw_run_case(&sw, k, &b, &r);
        CHECK(r.ok && r.k == k && r.msg == NULL);
        CHECK_REL(r.m[0], sqrt(0.014 * b / 1), 1e-6);
        CHECK_REL(r.m[1], 1 * 10 / 0.28, 1e-4);      /* the final force: T g / R */
        CHECK(r.wall_ms >= r.sim_ms && r.sim_ms > 0);
        sw_result_free(&r);
    }
    /* a value the model rejects: the case fails with the model's message */
    double bad = -1;
    sw_run_case(&sw, 0, &bad, &r);
    CHECK(!r.ok && isnan(r.m[0]));
    CHECK_HAS(r.msg, "block 'Backlash'");
    CHECK_HAS(r.msg, "parameter 'b'");
    sw_result_free(&r);
    /* a measure with no value fails the case and says which */
    sw_meas_free(&ms[1]);
    CHECK(sw_meas_parse(&ms[1], "Scope:Force [N]:cross 1e9", err, sizeof err) == 0);
    double b = 0.006;
    sw_run_case(&sw, 0, &b, &r);
    CHECK(!r.ok && isfinite(r.m[0]) && isnan(r.m[1]));
    CHECK_HAS(r.msg, "measure 'Scope:Force [N]:cross 1e9': trace 'Force [N]' does not cross that level");
    sw_result_free(&r);
    sw_meas_free(&ms[0]);
    sw_meas_free(&ms[1]);
    sw_vary_free(&v);
}

static void test_progress(void)
{
    char buf[128];
    sw_progress_text(buf, sizeof buf, 15, 40, 2, 10, 35, 2.0);   /* 0.2 s a case, 25 to go */
    CHECK_STR(buf, "  15/40 cases, 2 failed, 5 s left");
    sw_progress_text(buf, sizeof buf, 5, 40, 0, 0, 35, 2.0);
    CHECK_STR(buf, "  5/40 cases, 0 failed, - left");
    sw_progress_text(buf, sizeof buf, 10, 100, 0, 10, 100, 10.0);   /* 90 s to go */
    CHECK_STR(buf, "  10/100 cases, 0 failed, 2 min left");
    sw_progress_text(buf, sizeof buf, 1, 1000, 0, 1, 1000, 10.0);
    CHECK_STR(buf, "  1/1000 cases, 0 failed, 2.8 h left");
}

static int near_rgb(const unsigned char *a, const unsigned char *b)
{
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) + abs(a[2] - b[2]) <= 3;
}

static const unsigned char *pix(const RImg *im, int x, int y)
{
    return im->px + ((size_t)y * (size_t)im->w + (size_t)x) * 3;
}

static void test_heat(void)
{
    double xv[3] = { 0, 0.5, 1 }, yv[2] = { 10, 20 };
    double z0[6] = { 1, 2, 3, 4, NAN, 6 };         /* z[j * 3 + i] */
    const double *zs[1] = { z0 };
    const char *labels[1] = { "Force [N]: max" };
    RHeat h = { .title = "t", .xlabel = "a", .ylabel = "b", .nx = 3, .ny = 2, .xv = xv, .yv = yv,
                .n_maps = 1, .label = labels, .z = zs };
    RImg im;
    RHeatLayout L;
    CHECK(rnd_heat_draw(&h, &im, &L, err, sizeof err) == 0);
    CHECK(im.w == 1000 && L.n_maps == 1);
    CHECK(L.maps[0].lo == 1 && L.maps[0].hi == 6);
    int cells_ok = 1;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 3; i++) {
            RRect c = rnd_heat_cell(&h, &L, 0, i, j);
            unsigned char want[3];
            double z = z0[j * 3 + i];
            if (isnan(z)) {
                static const unsigned char grey[3] = { 0xd8, 0xd8, 0xd8 };
                memcpy(want, grey, 3);
            } else {
                rnd_heat_rgb((z - 1) / 5, want);
            }
            /* a corner of the cell, away from its text and the frame */
            cells_ok &= near_rgb(pix(&im, c.x0 + 4, c.y1 - 6), want);
        }
    CHECK(cells_ok);
    /* row 0 is at the bottom, column 0 at the left */
    RRect c00 = rnd_heat_cell(&h, &L, 0, 0, 0), c21 = rnd_heat_cell(&h, &L, 0, 2, 1);
    CHECK(c00.x0 == L.maps[0].area.x0 && c00.y1 == L.maps[0].area.y1);
    CHECK(c21.x1 == L.maps[0].area.x1 && c21.y0 == L.maps[0].area.y0);
    /* the colour scale runs from the lowest value at the bottom to the highest */
    unsigned char lo[3], hi[3];
    rnd_heat_rgb(0, lo);
    rnd_heat_rgb(1, hi);
    RRect b = L.maps[0].bar;
    CHECK(near_rgb(pix(&im, (b.x0 + b.x1) / 2, b.y1 - 1), lo));
    CHECK(near_rgb(pix(&im, (b.x0 + b.x1) / 2, b.y0), hi));
    /* the ramp's lightness rises: its order survives printing in grey */
    int rising = 1;
    double prev = -1;
    for (int k = 0; k <= 20; k++) {
        unsigned char c[3];
        rnd_heat_rgb(k / 20.0, c);
        double l = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        rising &= l > prev;
        prev = l;
    }
    CHECK(rising);
    free(im.px);
    rnd_heat_layout_free(&L);
    /* all equal: a range around the value */
    double lo2, hi2, same[2] = { 5, 5 };
    rnd_heat_range(same, 2, &lo2, &hi2);
    CHECK(lo2 < 5 && hi2 > 5);
    h.n_maps = 0;
    CHECK(rnd_heat_draw(&h, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "nothing to draw");
    h.n_maps = 1;
    h.width = 150;
    CHECK(rnd_heat_draw(&h, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "too small");
}

/* A 1-D sweep's picture: a dot at every point; with dots only, nothing
 * between two distant points. */
static void test_dots(void)
{
    double x[3] = { 0, 1, 2 }, y[3] = { 0, 1, 0 };
    RSeries s = { .name = "m", .t = x, .y = y, .n = 3 };
    RPlot p = { .ylabel = "m", .ymin = NAN, .ymax = NAN, .n = 1, .s = &s };
    RScope sc = { .title = "sweep", .n_plots = 1, .plots = &p, .t0 = NAN, .t1 = NAN };
    RStyle st = { .xlabel = "b", .marks = 2 };
    RImg im;
    RLayout L;
    CHECK(rnd_draw_styled(&sc, &st, &im, &L, err, sizeof err) == 0);
    unsigned char c[3];
    rnd_series_rgb(&p, 0, c, NULL);
    int dots = 1;
    for (int k = 0; k < 3; k++)
        dots &= near_rgb(pix(&im, (int)rnd_x(&L, x[k]), (int)rnd_y(&L, 0, y[k])), c);
    CHECK(dots);
    /* the padding keeps the end dots whole: both ends inside the area */
    CHECK(rnd_x(&L, 0) > L.box[0].area.x0 + 4 && rnd_x(&L, 2) < L.box[0].area.x1 - 4);
    /* midway between the first two points, where a line would be */
    int mx = (int)rnd_x(&L, 0.5), my = (int)rnd_y(&L, 0, 0.5);
    CHECK(!near_rgb(pix(&im, mx, my), c));
    free(im.px);
    rnd_layout_free(&L);
    st.marks = 1;                                   /* a line and dots */
    CHECK(rnd_draw_styled(&sc, &st, &im, &L, err, sizeof err) == 0);
    mx = (int)rnd_x(&L, 0.5);
    my = (int)rnd_y(&L, 0, 0.5);
    int line = 0;
    for (int dy = -2; dy <= 2; dy++)
        line |= near_rgb(pix(&im, mx, my + dy), c);
    CHECK(line);
    free(im.px);
    rnd_layout_free(&L);
}

int main(void)
{
    test_vary();
    test_cases();
    test_random();
    test_meas_parse();
    test_meas_eval();
    test_csv();
    test_table();
    test_messages();
    test_run_case();
    test_progress();
    test_heat();
    test_dots();
    return MT_DONE();
}
