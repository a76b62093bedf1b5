/* sweep_case.c: the cases of a sweep -- varied parameters and their values,
 * random draws that depend on nothing but (seed, case, parameter), running
 * one case in-process, and the bytes that carry cases and results between
 * the coordinator and its workers.
 * SPDX-License-Identifier: MIT */
#include "sweep.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dgm.h"
#include "trace.h"

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e3 * (double)ts.tv_sec + 1e-6 * (double)ts.tv_nsec;
}

/*---- random numbers ----*/

/* SplitMix64's finaliser: every input bit reaches every output bit. */
static uint64_t mix64(uint64_t z)
{
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

double sw_uniform(uint64_t seed, long k, int dim, int draw)
{
    uint64_t h = mix64(seed);
    h = mix64(h ^ (uint64_t)k);
    h = mix64(h ^ ((uint64_t)(unsigned)dim << 32 | (uint64_t)(unsigned)draw));
    return ((double)(h >> 11) + 0.5) * 0x1p-53;      /* never 0 or 1 */
}

/* A standard normal number by Box-Muller from two of the draws. */
static double std_normal(uint64_t seed, long k, int dim)
{
    double u1 = sw_uniform(seed, k, dim, 0), u2 = sw_uniform(seed, k, dim, 1);
    return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/*---- varied parameters ----*/

void sw_vary_free(SwVary *v)
{
    free(v->name);
    free(v->values);
    free(v->v);
    memset(v, 0, sizeof *v);
}

void sw_seterr(char *err, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
}

/* Evaluate text[0..len) (at column col0 of the argument) as a scalar. */
static int eval_scalar(const char *arg, const char *text, size_t len, const ExScope *vars,
                       double *x, char *err, size_t errlen)
{
    char *s = strndup(text, len);
    ExVal v = { 0 };
    ExError e;
    int rc = -1;
    if (!s) {
        sw_seterr(err, errlen, "--vary %s: out of memory", arg);
    } else if (ex_eval(vars, s, &v, &e) != 0) {
        sw_seterr(err, errlen, "--vary %s: column %d: %s", arg, (int)(text - arg) + e.col, e.msg);
    } else if (v.rows * v.cols != 1) {
        sw_seterr(err, errlen, "--vary %s: '%s' must be a number, got a %dx%d value", arg, s, v.rows,
               v.cols);
    } else if (!isfinite(v.v[0])) {
        sw_seterr(err, errlen, "--vary %s: '%s' is not finite", arg, s);
    } else {
        *x = v.v[0];
        rc = 0;
    }
    ex_free(&v);
    free(s);
    return rc;
}

/* uniform(a,b) and the like: 1 with the kind and the two arguments' extents,
 * 0 when text is not a distribution, -1 with err. */
static int distribution(const char *arg, const char *text, SwKind *kind, const char *ab[2],
                        size_t abl[2], char *err, size_t errlen)
{
    static const struct { const char *name; SwKind kind; } dist[] = {
        { "uniform", SW_UNIFORM }, { "normal", SW_NORMAL }, { "lognormal", SW_LOGNORMAL } };
    const char *p = text;
    while (isspace((unsigned char)*p))
        p++;
    size_t id = 0;
    while (isalnum((unsigned char)p[id]) || p[id] == '_')
        id++;
    int which = -1;
    for (int k = 0; k < 3; k++)
        if (strlen(dist[k].name) == id && strncmp(p, dist[k].name, id) == 0)
            which = k;
    const char *q = p + id;
    while (isspace((unsigned char)*q))
        q++;
    if (which < 0 || *q != '(')
        return 0;
    const char *end = text + strlen(text);
    while (end > q && isspace((unsigned char)end[-1]))
        end--;
    if (end[-1] != ')') {
        sw_seterr(err, errlen, "--vary %s: %s(...) must close with ')' and stand alone", arg,
               dist[which].name);
        return -1;
    }
    /* the arguments: split at the commas outside brackets */
    const char *a0 = q + 1, *close = end - 1;
    int n = 0, depth = 0;
    for (const char *c = a0; c <= close; c++) {
        if (c < close && (*c == '(' || *c == '['))
            depth++;
        else if (c < close && (*c == ')' || *c == ']'))
            depth--;
        else if (c == close || (*c == ',' && depth == 0)) {
            if (n < 2) {
                ab[n] = a0;
                abl[n] = (size_t)(c - a0);
            }
            n++;
            a0 = c + 1;
        }
    }
    if (n != 2) {
        sw_seterr(err, errlen, "--vary %s: %s takes two arguments, %s, got %d", arg,
               dist[which].name, which == 0 ? "(a, b)" : "(mu, sigma)", n);
        return -1;
    }
    *kind = dist[which].kind;
    return 1;
}

int sw_vary_parse(SwVary *v, const char *arg, const ExScope *vars, char *err, size_t errlen)
{
    memset(v, 0, sizeof *v);
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg || !eq[1]) {
        sw_seterr(err, errlen, "--vary needs NAME=VALUES (\"Backlash.b=0:0.001:0.006\", "
               "\"J=[1 2 3]\", \"m=normal(1200, 50)\"), got '%s'", arg);
        return -1;
    }
    const char *vals = eq + 1, *ab[2];
    size_t abl[2];
    SwKind kind;
    int d = distribution(arg, vals, &kind, ab, abl, err, errlen);
    if (d < 0)
        return -1;
    if (d == 1) {
        double a, b;
        if (eval_scalar(arg, ab[0], abl[0], vars, &a, err, errlen) != 0 ||
            eval_scalar(arg, ab[1], abl[1], vars, &b, err, errlen) != 0)
            return -1;
        if (kind == SW_UNIFORM && !(a < b)) {
            sw_seterr(err, errlen, "--vary %s: uniform(a, b) needs a < b, got a = %g, b = %g", arg, a, b);
            return -1;
        }
        if (kind != SW_UNIFORM && !(b >= 0)) {
            sw_seterr(err, errlen, "--vary %s: sigma must be >= 0, got %g", arg, b);
            return -1;
        }
        v->a = a;
        v->b = b;
    } else {
        ExVal x = { 0 };
        ExError e;
        if (ex_eval(vars, vals, &x, &e) != 0) {
            sw_seterr(err, errlen, "--vary %s: column %d: %s", arg, (int)(vals - arg) + e.col, e.msg);
            return -1;
        }
        long n = (long)x.rows * x.cols;
        if (x.rows > 1 && x.cols > 1) {
            sw_seterr(err, errlen, "--vary %s: VALUES must be a vector, got a %dx%d matrix", arg, x.rows,
                   x.cols);
            ex_free(&x);
            return -1;
        }
        if (n == 0) {
            sw_seterr(err, errlen, "--vary %s: VALUES is empty: no cases", arg);
            ex_free(&x);
            return -1;
        }
        for (long i = 0; i < n; i++)
            if (!isfinite(x.v[i])) {
                sw_seterr(err, errlen, "--vary %s: value %ld of %ld is not finite (%g)", arg, i + 1, n,
                       x.v[i]);
                ex_free(&x);
                return -1;
            }
        kind = SW_GRID;
        v->v = x.v;                           /* taken over from the ExVal */
        v->n = n;
    }
    v->kind = kind;
    v->name = strndup(arg, (size_t)(eq - arg));
    v->values = strdup(vals);
    if (!v->name || !v->values) {
        sw_vary_free(v);
        sw_seterr(err, errlen, "out of memory");
        return -1;
    }
    return 0;
}

/*---- case values ----*/

void sw_case_values(const Sweep *sw, long k, double *val)
{
    long per = sw->samples > 0 ? sw->samples : 1;
    long g = k / per;
    /* grid: the last --vary changes fastest, as in nested loops written in
     * the order of the options; --zip takes element g of each */
    long rest = g;
    for (int j = sw->n_vary - 1; j >= 0; j--) {
        const SwVary *v = &sw->vary[j];
        if (v->kind != SW_GRID)
            continue;
        if (sw->zip) {
            val[j] = v->v[g];
        } else {
            val[j] = v->v[rest % v->n];
            rest /= v->n;
        }
    }
    for (int j = 0; j < sw->n_vary; j++) {
        const SwVary *v = &sw->vary[j];
        if (v->kind == SW_UNIFORM)
            val[j] = v->a + (v->b - v->a) * sw_uniform(sw->seed, k, j, 0);
        else if (v->kind == SW_NORMAL)
            val[j] = v->a + v->b * std_normal(sw->seed, k, j);
        else if (v->kind == SW_LOGNORMAL)
            val[j] = exp(v->a + v->b * std_normal(sw->seed, k, j));
    }
}

int sw_in_shard(const Sweep *sw, long k)
{
    return sw->shard_n <= 1 || k % sw->shard_n == sw->shard_i - 1;
}

/*---- one case ----*/

void sw_result_free(SwResult *r)
{
    free(r->m);
    free(r->msg);
    free(r->warn);
    memset(r, 0, sizeof *r);
}

/* Append text to *s (NULL = empty) after "; ". */
static void append(char **s, const char *text, size_t len)
{
    size_t old = *s ? strlen(*s) : 0;
    char *n = realloc(*s, old + len + 3);
    if (!n)
        return;
    if (old)
        memcpy(n + old, "; ", 2), old += 2;
    memcpy(n + old, text, len);
    n[old + len] = 0;
    *s = n;
}

/* The diagnostics a case printed, as one line of errors and one of
 * warnings; a hint goes with the message before it. */
static void split_diag(const char *text, char **errs, char **warns)
{
    int last_warn = 0;
    for (const char *p = text; *p;) {
        const char *nl = strchr(p, '\n');
        size_t len = nl ? (size_t)(nl - p) : strlen(p);
        if (len > 0) {
            const char *t = p;
            size_t l = len;
            int hint = strncmp(p, "  hint: ", 8) == 0;
            if (hint) {
                t += 2;
                l -= 2;
            } else {
                char *line = strndup(p, len);
                last_warn = line && (strncmp(line, "warning: ", 9) == 0 || strstr(line, ": warning: ")) &&
                            !strstr(line, ": error: ");
                free(line);
            }
            append(last_warn ? warns : errs, t, l);
        }
        p += len + (nl ? 1 : 0);
    }
}

static void write_traces(const Sweep *sw, long k, const Model *m, char **errs)
{
    char dir[4096], err[1024];
    snprintf(dir, sizeof dir, "%s/case-%04ld", sw->dir, k + 1);
    for (int s = 0; s < m->n_scope; s++)
        if (trace_write_csv(&m->scope[s], dir, err, sizeof err) != 0) {
            append(errs, err, strlen(err));
            return;
        }
}

void sw_run_case(const Sweep *sw, long k, const double *val, SwResult *r)
{
    double t_start = now_ms();
    memset(r, 0, sizeof *r);
    r->k = k;
    r->m = malloc(((size_t)sw->n_mcol + 1) * sizeof *r->m);
    for (int c = 0; r->m && c < sw->n_mcol; c++)
        r->m[c] = NAN;
    int n_set = sw->n_set + sw->n_vary;
    SetArg *set = malloc(((size_t)n_set + 1) * sizeof *set);
    char (*text)[40] = malloc(((size_t)sw->n_vary + 1) * sizeof *text);
    char *dtext = NULL, *errs = NULL, *warns = NULL;
    size_t dlen = 0;
    FILE *mf = open_memstream(&dtext, &dlen);
    if (!r->m || !set || !text || !mf) {
        r->msg = strdup("out of memory");
        free(set);
        free(text);
        if (mf)
            fclose(mf);
        free(dtext);
        return;
    }
    for (int i = 0; i < sw->n_set; i++)
        set[i] = sw->set[i];
    for (int j = 0; j < sw->n_vary; j++) {
        /* the shortest text that reads back as exactly this value */
        trace_fmt_double(text[j], sizeof text[j], val[j]);
        set[sw->n_set + j] = (SetArg){ sw->vary[j].name, text[j] };
    }
    DiagList d = { .out = mf };
    Diagram *g = dgm_read(sw->model, &d);
    Model *m = g ? model_compile(g, set, n_set, &d) : NULL;
    int ok = 0;
    if (m) {
        SimOpts so = { .stop = sw->stop, .progress = 0 };
        double t0 = now_ms();
        ok = sim_run(m, &so) == 0;
        r->sim_ms = now_ms() - t0;
    }
    if (ok) {
        for (int i = 0, c = 0; i < sw->n_meas; c += sw->meas[i].ncol, i++) {
            char why[600];
            if (sw_meas_eval(&sw->meas[i], m, r->m + c, why, sizeof why) != 0) {
                char line[1200];
                snprintf(line, sizeof line, "measure '%s': %s", sw->meas[i].spec, why);
                append(&errs, line, strlen(line));
                ok = 0;
            }
        }
        if (sw->keep_traces)
            write_traces(sw, k, m, &errs);
    }
    model_free(m);
    fclose(mf);
    char *derr = NULL;
    split_diag(dtext ? dtext : "", &derr, &warns);
    free(dtext);
    if (derr) {                      /* the engine's messages come first */
        if (errs)
            append(&derr, errs, strlen(errs));
        free(errs);
        errs = derr;
    }
    r->ok = ok && !errs;
    if (!r->ok)
        r->msg = errs ? errs : strdup(m ? "the run failed" : "the model did not compile");
    else
        free(errs);
    r->warn = warns;
    free(set);
    free(text);
    r->wall_ms = now_ms() - t_start;
}

/*---- messages ----*/

/* A growing byte buffer. */
typedef struct Buf { char *p; size_t n, cap; int oom; } Buf;

static void put(Buf *b, const void *data, size_t n)
{
    if (b->n + n > b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 256;
        while (cap < b->n + n)
            cap *= 2;
        char *p = realloc(b->p, cap);
        if (!p) {
            b->oom = 1;
            return;
        }
        b->p = p;
        b->cap = cap;
    }
    memcpy(b->p + b->n, data, n);
    b->n += n;
}

static void put_str(Buf *b, const char *s)
{
    uint32_t n = s ? (uint32_t)strlen(s) : UINT32_MAX;
    put(b, &n, sizeof n);
    if (s)
        put(b, s, n);
}

static int get(const char *buf, size_t len, size_t *at, void *out, size_t n)
{
    if (*at + n > len)
        return -1;
    memcpy(out, buf + *at, n);
    *at += n;
    return 0;
}

static int get_str(const char *buf, size_t len, size_t *at, char **s)
{
    uint32_t n;
    *s = NULL;
    if (get(buf, len, at, &n, sizeof n) != 0)
        return -1;
    if (n == UINT32_MAX)
        return 0;
    if (*at + n > len || !(*s = strndup(buf + *at, n)))
        return -1;
    *at += n;
    return 0;
}

size_t sw_case_pack(long k, const double *val, int n_vary, char **buf)
{
    Buf b = { 0 };
    int64_t kk = k;
    put(&b, &kk, sizeof kk);
    if (k >= 0)
        put(&b, val, (size_t)n_vary * sizeof *val);
    if (b.oom) {
        free(b.p);
        *buf = NULL;
        return 0;
    }
    *buf = b.p;
    return b.n;
}

int sw_case_unpack(const char *buf, size_t len, int n_vary, long *k, double *val)
{
    size_t at = 0;
    int64_t kk;
    if (get(buf, len, &at, &kk, sizeof kk) != 0)
        return -1;
    *k = (long)kk;
    if (kk < 0)
        return at == len ? 0 : -1;
    if (get(buf, len, &at, val, (size_t)n_vary * sizeof *val) != 0)
        return -1;
    return at == len ? 0 : -1;
}

size_t sw_result_pack(const SwResult *r, int n_mcol, char **buf)
{
    Buf b = { 0 };
    int64_t k = r->k;
    int32_t ok = r->ok;
    put(&b, &k, sizeof k);
    put(&b, &ok, sizeof ok);
    put(&b, &r->wall_ms, sizeof r->wall_ms);
    put(&b, &r->sim_ms, sizeof r->sim_ms);
    put(&b, r->m, (size_t)n_mcol * sizeof *r->m);
    put_str(&b, r->msg);
    put_str(&b, r->warn);
    if (b.oom) {
        free(b.p);
        *buf = NULL;
        return 0;
    }
    *buf = b.p;
    return b.n;
}

int sw_result_unpack(const char *buf, size_t len, int n_mcol, SwResult *r)
{
    memset(r, 0, sizeof *r);
    size_t at = 0;
    int64_t k;
    int32_t ok;
    r->m = malloc(((size_t)n_mcol + 1) * sizeof *r->m);
    if (!r->m || get(buf, len, &at, &k, sizeof k) != 0 || get(buf, len, &at, &ok, sizeof ok) != 0 ||
        get(buf, len, &at, &r->wall_ms, sizeof r->wall_ms) != 0 ||
        get(buf, len, &at, &r->sim_ms, sizeof r->sim_ms) != 0 ||
        get(buf, len, &at, r->m, (size_t)n_mcol * sizeof *r->m) != 0 ||
        get_str(buf, len, &at, &r->msg) != 0 || get_str(buf, len, &at, &r->warn) != 0 || at != len) {
        sw_result_free(r);
        return -1;
    }
    r->k = (long)k;
    r->ok = ok;
    return 0;
}
