/* libtest.h: helpers for the tests of the block library (test_control.c,
 * test_nonlinear.c, test_routing.c, test_sources.c): run a model given as
 * JSON text, read its scope columns, and collect the messages of a model
 * that must fail.  Include after minitest.h and runmodel.h.
 * SPDX-License-Identifier: MIT */
#ifndef LIBTEST_H
#define LIBTEST_H

#include <stdlib.h>
#include <unistd.h>

static char lt_dir[64];

static __attribute__((unused)) void lt_init(void)
{
    snprintf(lt_dir, sizeof lt_dir, "/tmp/flange_libXXXXXX");
    if (!mkdtemp(lt_dir)) {
        perror("mkdtemp");
        exit(1);
    }
}

/* Write text to lt_dir/name; the path (static, one at a time). */
static __attribute__((unused)) const char *lt_write(const char *name, const char *text)
{
    static char path[160];
    snprintf(path, sizeof path, "%s/%s", lt_dir, name);
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        exit(1);
    }
    fputs(text, f);
    fclose(f);
    return path;
}

static __attribute__((unused)) void lt_cleanup(void)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", lt_dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", lt_dir);
}

/* Run a model file; NULL (messages printed) if anything failed. */
static __attribute__((unused)) Model *lt_run_file(const char *path, const char *const *sets)
{
    RmCapture cap;
    rm_capture_begin(&cap);
    Model *m = rm_run(path, sets, NAN, &cap.d);
    const char *msg = rm_capture_end(&cap);
    if (!m || cap.d.n_err)
        fprintf(stderr, "%s:\n%s", path, msg);
    CHECK(m != NULL);
    CHECK(cap.d.n_err == 0);
    free(cap.buf);
    return m;
}

/* Run a model written as JSON (file lt_dir/model.json). */
static __attribute__((unused)) Model *lt_run(const char *json) { return lt_run_file(lt_write("model.json", json), NULL); }

/* The messages of a model file that must fail to compile or run, with
 * --set style assignments (static); `shown` is printed if it ran (NULL:
 * the path). */
static __attribute__((unused)) const char *lt_fails_shown(const char *path, const char *const *sets, const char *shown)
{
    static char out[8192];
    RmCapture cap;
    rm_capture_begin(&cap);
    Model *m = rm_run(path, sets, NAN, &cap.d);
    snprintf(out, sizeof out, "%s", rm_capture_end(&cap));
    CHECK(m == NULL);
    CHECK(cap.d.n_err > 0);
    if (m) {
        fprintf(stderr, "model ran but should have failed:\n%s\n", shown ? shown : path);
        rm_free(m);
    }
    free(cap.buf);
    return out;
}

static __attribute__((unused)) const char *lt_fails_file(const char *path, const char *const *sets)
{
    return lt_fails_shown(path, sets, NULL);
}

/* The same for a model written as JSON. */
static __attribute__((unused)) const char *lt_fails(const char *json)
{
    return lt_fails_shown(lt_write("model.json", json), NULL, json);
}

/* "model.json:L:" for the line of the first occurrence of mark in json. */
static __attribute__((unused)) const char *lt_line_of(const char *json, const char *mark)
{
    static char buf[64];
    const char *p = strstr(json, mark);
    int line = 1;
    for (const char *q = json; p && q < p; q++)
        line += *q == '\n';
    snprintf(buf, sizeof buf, "model.json:%d:", p ? line : -1);
    return buf;
}

typedef struct { size_t n; double *t, *y; } Col;

/* Column `heading` of scope `scope` with its times (n = 0 if missing). */
static __attribute__((unused)) Col lt_col(const Model *m, const char *scope, const char *heading)
{
    Col c = { 0 };
    size_t n = 0;
    if (!m)
        return c;
    c.t = rm_col(m, scope, "time", &c.n);
    c.y = rm_col(m, scope, heading, &n);
    if (!c.y)
        fprintf(stderr, "no column '%s' in scope '%s'\n", heading, scope);
    CHECK(c.t && c.y && n == c.n && c.n > 1);
    if (!c.t || !c.y || n != c.n)
        c.n = 0;
    return c;
}

static __attribute__((unused)) void col_free(Col *c)
{
    free(c->t);
    free(c->y);
    c->t = c->y = NULL;
    c->n = 0;
}

/* Value of the last sample at or before tq (after the jump at an event). */
static __attribute__((unused)) double lt_at(const Col *c, double tq)
{
    double v = NAN;
    for (size_t i = 0; i < c->n && c->t[i] <= tq; i++)
        v = c->y[i];
    return v;
}

/* The trace at tq, interpolated linearly between its samples (after a jump
 * at tq: the value after it). */
static __attribute__((unused)) double lt_val(const Col *c, double tq)
{
    size_t i = 0;
    while (i < c->n && c->t[i] <= tq)
        i++;
    if (i == 0 || i == c->n || c->t[i - 1] == tq)
        return i ? c->y[i - 1] : NAN;
    double t0 = c->t[i - 1], t1 = c->t[i];
    return c->y[i - 1] + (c->y[i] - c->y[i - 1]) * (tq - t0) / (t1 - t0);
}

/* Largest |y - f(t)| over the samples with t in [t0, t1], f given by fn. */
static __attribute__((unused)) double lt_maxerr(const Col *c, double t0, double t1, double (*fn)(double t))
{
    double e = 0;
    for (size_t i = 0; i < c->n; i++)
        if (c->t[i] >= t0 && c->t[i] <= t1)
            e = fmax(e, fabs(c->y[i] - fn(c->t[i])));
    return e;
}

#endif
