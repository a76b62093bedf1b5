/* test_accuracy: the traces a model's own settings give are right to 1e-3
 * of their range (issue 8).  Each tutorial model (models/mechanical_domain_1
 * and _2, and _2 as the tutorial's Runs 1 and 2) and each example in
 * models/examples/ runs at its file's settings and again at reltol 1e-10
 * (abstol 1e-12); every trace of every scope of the first must lie within
 * 1e-3 of the trace's range (max - min over the tight run) of the second,
 * interpolated linearly at the loose run's sample times.  Equal sample times
 * mark an event: both runs are cut there and segment k is compared with
 * segment k only, so the two sides of a jump are never mixed.  The checker is
 * itself tested on constructed traces and on a run that must fail it.
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include <dirent.h>
#include <time.h>

#include "minitest.h"
#include "runmodel.h"

#define TOL       1e-3     /* of a trace's range */
#define TIGHT_REL 1e-10
#define TIGHT_ABS 1e-12

typedef struct {
    double dev;            /* worst |loose - tight| / range; INFINITY if not finite */
    double abs_dev, range, t;
    char   scope[128], trace[128];
    /* the runs disagree on the events of a scope (or its columns): a failure */
    int    events_differ;
    int    n_loose, n_tight;   /* event counts */
    double t_event;            /* first time where the event lists differ */
} Finding;

/* Events of a recording: the indices i > 0 with t[i] == t[i-1]. */
static size_t events(const ScopeRec *r, size_t *ev)
{
    size_t n = 0;
    for (size_t i = 1; i < r->n; i++)
        if (r->t[i] == r->t[i - 1])
            ev[n++] = i;
    return n;
}

/* Column c of r in samples [a, b) (one segment: strictly increasing times)
 * at time t: linear between the samples around t, the end pieces extended
 * beyond the segment (the runs' event times differ by their tolerance). */
static double seg_at(const ScopeRec *r, int c, size_t a, size_t b, double t)
{
    size_t nc = (size_t)r->n_cols;
    if (b - a == 1)
        return r->y[a * nc + (size_t)c];
    size_t lo = a + 1, hi = b - 1;          /* first j in [a+1, b-1] with t[j] >= t */
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (r->t[mid] >= t)
            hi = mid;
        else
            lo = mid + 1;
    }
    double t0 = r->t[lo - 1], t1 = r->t[lo];
    double y0 = r->y[(lo - 1) * nc + (size_t)c], y1 = r->y[lo * nc + (size_t)c];
    return y0 + (y1 - y0) * (t - t0) / (t1 - t0);
}

/* The first event time where the sorted lists tl and tt differ by more than
 * `slack` (their time tolerance), or the first extra event of the longer. */
static double first_event_difference(const ScopeRec *l, const size_t *el, size_t nl, const ScopeRec *t,
                                     const size_t *et, size_t nt, double slack)
{
    size_t k = 0;
    while (k < nl && k < nt && fabs(l->t[el[k]] - t->t[et[k]]) <= slack)
        k++;
    if (k < nl && k < nt)
        return fmin(l->t[el[k]], t->t[et[k]]);
    return k < nl ? l->t[el[k]] : t->t[et[k]];
}

/* Compare one scope's loose recording with its tight one; keep the worst in
 * *f.  Returns 0, or -1 when the runs cannot be compared (events, columns). */
static int compare_scope(const ScopeRec *l, const ScopeRec *t, Finding *f)
{
    if (l->n_cols != t->n_cols || l->n == 0 || t->n == 0) {
        snprintf(f->scope, sizeof f->scope, "%s", l->path);
        f->events_differ = 1;
        f->n_loose = f->n_tight = -1;
        f->t_event = NAN;
        return -1;
    }
    size_t *el = malloc(l->n * sizeof *el), *et = malloc(t->n * sizeof *et);
    size_t nl = events(l, el), nt = events(t, et);
    int rc = 0;
    if (nl != nt) {
        if (!f->events_differ) {
            snprintf(f->scope, sizeof f->scope, "%s", l->path);
            f->events_differ = 1;
            f->n_loose = (int)nl;
            f->n_tight = (int)nt;
            f->t_event = first_event_difference(l, el, nl, t, et, nt, TOL * (t->t[t->n - 1] - t->t[0]));
        }
        rc = -1;
        goto out;
    }
    size_t nc = (size_t)l->n_cols;
    for (int c = 0; c < l->n_cols; c++) {
        double mn = INFINITY, mx = -INFINITY;
        for (size_t i = 0; i < t->n; i++) {
            double y = t->y[i * nc + (size_t)c];
            mn = fmin(mn, y);
            mx = fmax(mx, y);
        }
        /* a constant trace: its deviation is measured against its size */
        double range = mx > mn ? mx - mn : fmax(fabs(mx), 1.0);
        size_t la = 0, ta = 0;
        for (size_t k = 0; k <= nl; k++) {
            size_t lb = k < nl ? el[k] : l->n, tb = k < nt ? et[k] : t->n;
            for (size_t i = la; i < lb; i++) {
                double y = l->y[i * nc + (size_t)c], ref = seg_at(t, c, ta, tb, l->t[i]);
                double d = fabs(y - ref);
                if (!(d == d && range == range && fabs(range) < INFINITY))
                    d = INFINITY;
                if (d / range > f->dev || f->scope[0] == 0) {
                    f->dev = d / range;
                    f->abs_dev = d;
                    f->range = range;
                    f->t = l->t[i];
                    snprintf(f->scope, sizeof f->scope, "%s", l->path);
                    snprintf(f->trace, sizeof f->trace, "%s", l->col[c]);
                }
            }
            la = lb;
            ta = tb;
        }
    }
out:
    free(el);
    free(et);
    return rc;
}

/* All scopes of two runs of one model. */
static int compare_runs(const Model *lo, const Model *ti, Finding *f)
{
    memset(f, 0, sizeof *f);
    if (lo->n_scope != ti->n_scope) {
        f->events_differ = 1;
        f->n_loose = f->n_tight = -1;
        return -1;
    }
    int rc = 0;
    for (int s = 0; s < lo->n_scope; s++)
        if (compare_scope(&lo->scope[s], &ti->scope[s], f) != 0)
            rc = -1;
    return rc;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static Model *run_at(const char *path, const char *const *sets, double reltol, double abstol)
{
    RmCapture cap;
    rm_capture_begin(&cap);
    SimOpts o = { .stop = NAN, .reltol = reltol, .abstol = abstol };
    Model *m = rm_run_opts(path, sets, &o, &cap.d);
    const char *msg = rm_capture_end(&cap);
    if (!m)
        fprintf(stderr, "%s (reltol %g): %s\n", path, reltol, msg);
    free(cap.buf);
    return m;
}

static void report(FILE *out, const char *what, const Finding *f)
{
    if (f->events_differ && f->n_loose < 0)
        fprintf(out, "%s: scope '%s': the two runs recorded different scopes or columns\n", what, f->scope);
    else if (f->events_differ)
        fprintf(out, "%s: scope '%s': %d events in the run at the file's settings, %d at reltol %g; "
                "the event lists first differ at t = %.9g\n",
                what, f->scope, f->n_loose, f->n_tight, TIGHT_REL, f->t_event);
    else
        fprintf(out, "%s: scope '%s', trace '%s': %.3g from the tight run at t = %.9g, %.3g of its range %.6g "
                "(allowed %g)\n", what, f->scope, f->trace, f->abs_dev, f->t, f->dev, f->range, TOL);
}

/* One model at its settings against itself at reltol 1e-10. */
static void check_model(const char *path, const char *label, const char *const *sets)
{
    char what[300];
    snprintf(what, sizeof what, "%s%s%s", path, label ? " " : "", label ? label : "");
    Model *lo = run_at(path, sets, 0, 0);
    double t0 = now();
    Model *ti = run_at(path, sets, TIGHT_REL, TIGHT_ABS);
    double secs = now() - t0;
    CHECK(lo != NULL && ti != NULL);
    if (lo && ti) {
        Finding f;
        int ok = compare_runs(lo, ti, &f) == 0 && f.dev <= TOL;
        if (!ok) {
            fprintf(stderr, "FAIL ");
            report(stderr, what, &f);
        }
        CHECK(ok);
        printf("  %-58s worst %.2e of range (%s: %s, t = %.4g); tight run %.2f s\n", what, f.dev, f.scope,
               f.trace, f.t, secs);
    }
    rm_free(lo);
    rm_free(ti);
}

static int by_name(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

static void check_examples(const char *dir)
{
    DIR *d = opendir(dir);
    CHECK(d != NULL);
    if (!d)
        return;
    char *names[256];
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) && n < 256) {
        size_t len = strlen(e->d_name);
        if (len > 5 && strcmp(e->d_name + len - 5, ".json") == 0 && strncmp(e->d_name, "err_", 4) != 0)
            names[n++] = strdup(e->d_name);
    }
    closedir(d);
    CHECK(n > 10 && n < 256);
    qsort(names, (size_t)n, sizeof *names, by_name);
    for (int k = 0; k < n; k++) {
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        check_model(path, NULL, NULL);
        free(names[k]);
    }
}

/*---- the checker on constructed recordings ----*/

/* A one-column recording of y(t) at times ts (n of them). */
static void make_rec(ScopeRec *r, const double *ts, size_t n, double (*y)(double, int), int side)
{
    static char *col[] = { "y" };
    memset(r, 0, sizeof *r);
    r->path = "S";
    r->n_cols = 1;
    r->col = col;
    r->n = n;
    r->t = malloc(n * sizeof *r->t);
    r->y = malloc(n * sizeof *r->y);
    for (size_t i = 0; i < n; i++) {
        r->t[i] = ts[i];
        /* at an event (equal times) the first sample is the left limit */
        int left = i + 1 < n && ts[i + 1] == ts[i];
        r->y[i] = y(ts[i], left ? -1 : side);
    }
}

/* What report() says, malloc'ed. */
static char *report_text(const char *what, const Finding *f)
{
    char *msg = NULL;
    size_t len = 0;
    FILE *mf = open_memstream(&msg, &len);
    report(mf, what, f);
    fclose(mf);
    return msg;
}

static void free_rec(ScopeRec *r) { free(r->t), free(r->y); }   /* its names are static */

static double step_at_1(double t, int side) { return (t < 1 || (t == 1 && side < 0) ? 0 : 10) + t; }
static double step_at_1b(double t, int side) { return (t < 1 + 1e-6 || side < 0 ? 0 : 10) + t; }
static double ramp(double t, int side) { return t; }
static double ramp_bump(double t, int side) { return t + (fabs(t - 0.5) < 1e-9 ? 0.005 : 0); }

static void checker_selftest(void)
{
    char *msg;
    /* the same jump at 1 and at 1 + 1e-6: kept apart, the deviation is the
     * slope times the shift at most, never the jump */
    double ta[] = { 0, 0.5, 1, 1, 1.5, 2 };
    double tb[] = { 0, 0.25, 0.5, 0.75, 1 + 1e-6, 1 + 1e-6, 1.25, 1.5, 2 };
    ScopeRec a, b;
    make_rec(&a, ta, 6, step_at_1, 1);
    make_rec(&b, tb, 9, step_at_1b, 1);
    Finding f;
    memset(&f, 0, sizeof f);
    CHECK(compare_scope(&a, &b, &f) == 0);
    CHECK(f.dev < 1e-9);                     /* piecewise linear: exact */
    free_rec(&a);

    /* one more event in the tight run: named, with its time */
    double tc[] = { 0, 0.5, 1, 1.5, 2 };
    ScopeRec c;
    make_rec(&c, tc, 5, ramp, 1);
    memset(&f, 0, sizeof f);
    CHECK(compare_scope(&c, &b, &f) == -1);
    CHECK(f.events_differ && f.n_loose == 0 && f.n_tight == 1);
    CHECK_NEAR(f.t_event, 1 + 1e-6, 1e-12);
    CHECK_STR(f.scope, "S");
    msg = report_text("m.json", &f);
    CHECK_HAS(msg, "m.json: scope 'S': 0 events in the run at the file's settings, 1 at reltol 1e-10; "
                   "the event lists first differ at t = 1.000001");
    free(msg);

    /* a deviation of 5e-3 of the range 2 at t = 0.5 is found and placed */
    ScopeRec d, e;
    make_rec(&d, tc, 5, ramp_bump, 1);
    make_rec(&e, tc, 5, ramp, 1);
    memset(&f, 0, sizeof f);
    CHECK(compare_scope(&d, &e, &f) == 0);
    CHECK_NEAR(f.dev, 0.005 / 2, 1e-12);
    CHECK_NEAR(f.t, 0.5, 0);
    CHECK_NEAR(f.range, 2, 1e-15);
    CHECK_STR(f.trace, "y");
    msg = report_text("m.json", &f);
    CHECK_HAS(msg, "m.json: scope 'S', trace 'y': 0.005 from the tight run at t = 0.5, 0.0025 of its range 2");
    free(msg);
    free_rec(&b), free_rec(&c), free_rec(&d), free_rec(&e);
}

/* The checker must fail a run that is visibly wrong: model 2 at reltol 0.3. */
static void negative_control(void)
{
    const char *path = "models/mechanical_domain_2.json";
    Model *lo = run_at(path, NULL, 0.3, 0), *ti = run_at(path, NULL, TIGHT_REL, TIGHT_ABS);
    CHECK(lo != NULL && ti != NULL);
    if (lo && ti) {
        Finding f;
        CHECK(compare_runs(lo, ti, &f) == 0);
        CHECK(f.dev > TOL);
        printf("  %-58s worst %.2e of range (%s: %s, t = %.4g): must fail, and does%s\n",
               "negative control: mechanical_domain_2.json at reltol 0.3", f.dev, f.scope, f.trace, f.t,
               f.dev > TOL ? "" : " NOT");
    }
    rm_free(lo);
    rm_free(ti);
}

int main(void)
{
    checker_selftest();
    negative_control();
    check_model("models/mechanical_domain_1.json", NULL, NULL);
    check_model("models/mechanical_domain_2.json", NULL, NULL);
    const char *run1[] = { "Torque demand.value=1", NULL };
    const char *run2[] = { "Torque demand.value=1", "Backlash.b=0.006", NULL };
    check_model("models/mechanical_domain_2.json", "(Run 1)", run1);
    check_model("models/mechanical_domain_2.json", "(Run 2)", run2);
    check_examples("models/examples");
    return MT_DONE();
}
