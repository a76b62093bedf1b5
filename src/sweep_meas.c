/* sweep_meas.c: the measures of a sweep, "SCOPE:TRACE:OPTION", evaluated on
 * a case's recorded traces in-process with the functions of measure.h --
 * the options, windows and reasons of `flange measure`, so a sweep's number
 * is the one `flange measure` prints on that case's CSV.
 * SPDX-License-Identifier: MIT */
#include "sweep.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "measure.h"
#include "trace.h"

static const struct {
    const char *name;
    SwOp        op;
    int         valued;       /* takes a number: 1; fft: an optional count, 2 */
} OPS[] = {
    { "at", SM_AT, 1 },         { "final", SM_FINAL, 0 },   { "max", SM_MAX, 0 },
    { "min", SM_MIN, 0 },       { "argmax", SM_ARGMAX, 0 }, { "argmin", SM_ARGMIN, 0 },
    { "mean", SM_MEAN, 0 },     { "rms", SM_RMS, 0 },       { "ptp", SM_PTP, 0 },
    { "period", SM_PERIOD, 0 }, { "freq", SM_FREQ, 0 },     { "fft", SM_FFT, 2 },
    { "amp", SM_AMP, 1 },       { "cross", SM_CROSS, 1 },
};
enum { N_OPS = sizeof OPS / sizeof OPS[0] };

void sw_meas_free(SwMeas *m)
{
    free(m->spec);
    free(m->scope);
    free(m->trace);
    memset(m, 0, sizeof *m);
}

static int number(const char *s, double *v)
{
    char *e;
    *v = strtod(s, &e);
    return e != s && !*e && !isnan(*v) ? 0 : -1;
}

/* The words of the OPTION part, "--" taken off. */
static int words(char *text, char **w, int max)
{
    int n = 0;
    for (char *p = strtok(text, " \t"); p; p = strtok(NULL, " \t")) {
        if (n == max)
            return -1;
        w[n++] = p[0] == '-' && p[1] == '-' ? p + 2 : p;
    }
    return n;
}

static int parse_option(SwMeas *m, char *opt, char *err, size_t errlen)
{
    char *w[16];
    int nw = words(opt, w, 16);
    if (nw <= 0) {
        sw_seterr(err, errlen, "measure '%s': %s", m->spec, nw == 0 ? "no OPTION after the second ':'"
                                                                 : "too many words in OPTION");
        return -1;
    }
    int k = 0;
    while (k < N_OPS && strcmp(OPS[k].name, w[0]) != 0)
        k++;
    if (k == N_OPS) {
        const char *cand[N_OPS];
        for (int i = 0; i < N_OPS; i++)
            cand[i] = OPS[i].name;
        const char *near = diag_nearest(w[0], cand, N_OPS);
        sw_seterr(err, errlen, "measure '%s': unknown option '%s'%s%s%s; the options: at T, final, max, "
               "min, argmax, argmin, mean, rms, ptp, period, freq, fft [N], amp F, cross LEVEL",
               m->spec, w[0], DIAG_DYM(near));
        return -1;
    }
    m->op = OPS[k].op;
    m->nfft = 5;
    int i = 1;
    if (OPS[k].valued == 1) {
        if (i >= nw || number(w[i], &m->arg) != 0) {
            sw_seterr(err, errlen, "measure '%s': %s needs a number%s%s%s", m->spec, OPS[k].name,
                   i < nw ? ", got '" : "", i < nw ? w[i] : "", i < nw ? "'" : "");
            return -1;
        }
        i++;
        if (m->op == SM_AMP && !(m->arg > 0 && isfinite(m->arg))) {
            sw_seterr(err, errlen, "measure '%s': amp F needs a positive frequency in Hz, got %s",
                   m->spec, w[i - 1]);
            return -1;
        }
    } else if (OPS[k].valued == 2 && i < nw && isdigit((unsigned char)w[i][0])) {
        char *e;
        long v = strtol(w[i], &e, 10);
        if (*e || v < 1 || v > 1000) {
            sw_seterr(err, errlen, "measure '%s': fft N needs N from 1 to 1000, got '%s'", m->spec, w[i]);
            return -1;
        }
        m->nfft = (int)v;
        i++;
    }
    for (; i < nw; i += 2) {
        int from = strcmp(w[i], "from") == 0;
        if (!from && strcmp(w[i], "to") != 0) {
            sw_seterr(err, errlen, "measure '%s': unexpected '%s' (after the option only 'from T0' and "
                   "'to T1' may follow)", m->spec, w[i]);
            return -1;
        }
        if (i + 1 >= nw || number(w[i + 1], from ? &m->t0 : &m->t1) != 0) {
            sw_seterr(err, errlen, "measure '%s': %s needs a time in seconds%s%s%s", m->spec, w[i],
                   i + 1 < nw ? ", got '" : "", i + 1 < nw ? w[i + 1] : "", i + 1 < nw ? "'" : "");
            return -1;
        }
    }
    if (!isnan(m->t0) && !isnan(m->t1) && !(m->t0 < m->t1)) {
        sw_seterr(err, errlen, "measure '%s': the window is empty: 'from %g' is not before 'to %g'",
               m->spec, m->t0, m->t1);
        return -1;
    }
    m->ncol = m->op == SM_FFT ? 2 * m->nfft : 1;
    return 0;
}

int sw_meas_parse(SwMeas *m, const char *spec, char *err, size_t errlen)
{
    memset(m, 0, sizeof *m);
    m->t0 = m->t1 = NAN;
    const char *c1 = strchr(spec, ':'), *c2 = strrchr(spec, ':');
    if (!c1 || c1 == c2) {
        sw_seterr(err, errlen, "--measure needs SCOPE:TRACE:OPTION (\"Scope:Force [N]:cross 1e-6\", "
               "\"Scope:Motor speed [rad/s]:max\"), got '%s'", spec);
        return -1;
    }
    m->spec = strdup(spec);
    m->scope = strndup(spec, (size_t)(c1 - spec));
    m->trace = strndup(c1 + 1, (size_t)(c2 - c1 - 1));
    char *opt = strdup(c2 + 1);
    if (!m->spec || !m->scope || !m->trace || !opt) {
        free(opt);
        sw_meas_free(m);
        sw_seterr(err, errlen, "out of memory");
        return -1;
    }
    int rc = 0;
    if (!*m->scope || !*m->trace) {
        sw_seterr(err, errlen, "measure '%s': the %s is empty (SCOPE:TRACE:OPTION)", spec,
               *m->scope ? "TRACE" : "SCOPE");
        rc = -1;
    } else {
        rc = parse_option(m, opt, err, errlen);
    }
    free(opt);
    if (rc)
        sw_meas_free(m);
    return rc;
}

void sw_meas_heading(const SwMeas *m, int c, char *buf, size_t n)
{
    if (m->op == SM_FFT)
        snprintf(buf, n, "%s %c%d", m->spec, c % 2 ? 'a' : 'f', c / 2 + 1);
    else
        snprintf(buf, n, "%s", m->spec);
}

/*---- finding the trace ----*/

static const ScopeRec *find_scope(const Model *model, const char *path)
{
    for (int s = 0; s < model->n_scope; s++)
        if (strcmp(model->scope[s].path, path) == 0)
            return &model->scope[s];
    return NULL;
}

/* "'a', 'b', 'c'" into buf. */
static void name_list(const char *const *names, int n, char *buf, size_t len)
{
    buf[0] = 0;
    for (int k = 0; k < n; k++) {
        size_t l = strlen(buf);
        snprintf(buf + l, len - l, "%s'%s'", k ? ", " : "", names[k]);
    }
}

int sw_meas_check(const SwMeas *m, const Model *model, DiagList *d)
{
    char list[2048];
    const ScopeRec *s = find_scope(model, m->scope);
    if (!s) {
        const char **cand = malloc(((size_t)model->n_scope + 1) * sizeof *cand);
        for (int k = 0; cand && k < model->n_scope; k++)
            cand[k] = model->scope[k].path;
        const char *near = cand ? diag_nearest(m->scope, cand, model->n_scope) : NULL;
        diag_err(d, NULL, 0, 0, "--measure '%s': the model has no scope '%s'%s%s%s", m->spec,
                 m->scope, DIAG_DYM(near));
        if (cand && model->n_scope) {
            name_list(cand, model->n_scope, list, sizeof list);
            diag_hint(d, "its scopes: %s", list);
        } else if (!model->n_scope) {
            diag_hint(d, "the model has no Scope blocks: measures read scope traces");
        }
        free(cand);
        return -1;
    }
    if (trace_find_column(s, m->trace) >= 0)
        return 0;
    const char *near = diag_nearest(m->trace, (const char *const *)s->col, s->n_cols);
    diag_err(d, NULL, 0, 0, "--measure '%s': scope '%s' has no trace '%s'%s%s%s", m->spec, s->path,
             m->trace, DIAG_DYM(near));
    name_list((const char *const *)s->col, s->n_cols, list, sizeof list);
    diag_hint(d, "its traces: %s", s->n_cols ? list : "none");
    return -1;
}

/*---- evaluation ----*/

static int eval_window(const SwMeas *m, const double *t, const double *y, size_t n, double *out,
                       char *why, size_t wn_len)
{
    double v = NAN;
    const char *reason = NULL;
    switch (m->op) {
    case SM_AT:
        v = meas_at(t, y, n, m->arg);
        if (isnan(v)) {
            sw_seterr(why, wn_len, "time %g is outside %s [%g, %g]", m->arg,
                   isnan(m->t0) && isnan(m->t1) ? "the trace's span" : "the window", t[0], t[n - 1]);
            return -1;
        }
        break;
    case SM_FINAL: v = y[n - 1]; break;
    case SM_MAX: v = meas_max(t, y, n, NULL); break;
    case SM_MIN: v = meas_min(t, y, n, NULL); break;
    case SM_ARGMAX: meas_max(t, y, n, &v); break;
    case SM_ARGMIN: meas_min(t, y, n, &v); break;
    case SM_MEAN: v = meas_mean(t, y, n); break;
    case SM_RMS: v = meas_rms(t, y, n); break;
    case SM_PTP: v = meas_max(t, y, n, NULL) - meas_min(t, y, n, NULL); break;
    case SM_PERIOD:
        v = meas_period(t, y, n);
        reason = "has fewer than two maxima in the window";
        break;
    case SM_FREQ:
        v = meas_freq(t, y, n);
        reason = "has no oscillation in the window";
        break;
    case SM_AMP: {
        MeasAmpInfo info;
        v = meas_amp(t, y, n, m->arg, &info);
        reason = info.why == MEAS_ALIASED    ? "is sampled too coarsely for that frequency in the window"
                 : info.why == MEAS_SINGULAR  ? "cannot tell that frequency from a constant in the window"
                 : info.why == MEAS_NONFINITE ? "has non-finite values in the window"
                                              : "is shorter than one period of that frequency in the window";
        break;
    }
    case SM_CROSS:
        v = meas_cross(t, y, n, m->arg);
        reason = "does not cross that level in the window";
        break;
    case SM_FFT: {
        double *f = malloc((size_t)m->nfft * sizeof *f), *a = malloc((size_t)m->nfft * sizeof *a);
        int got = f && a ? meas_fft(t, y, n, m->nfft, f, a) : -1;
        for (int q = 0; q < got; q++) {
            out[2 * q] = f[q];
            out[2 * q + 1] = a[q];
        }
        free(f);
        free(a);
        if (got <= 0) {
            sw_seterr(why, wn_len, "trace '%s' %s", m->trace,
                   got < 0 ? "out of memory" : "has no oscillation in the window");
            return -1;
        }
        return 0;                  /* fewer components than asked: the rest stay empty */
    }
    }
    if (isnan(v)) {
        sw_seterr(why, wn_len, "trace '%s' %s", m->trace, reason ? reason : "has no value");
        return -1;
    }
    if (!isfinite(v)) {
        sw_seterr(why, wn_len, "the value is not finite (%g)", v);
        return -1;
    }
    *out = v;
    return 0;
}

int sw_meas_eval(const SwMeas *m, const Model *model, double *out, char *why, size_t n)
{
    const ScopeRec *s = find_scope(model, m->scope);
    int col = s ? trace_find_column(s, m->trace) : -1;
    if (col < 0) {
        sw_seterr(why, n, "this case has no %s '%s'", s ? "trace" : "scope", s ? m->trace : m->scope);
        return -1;
    }
    if (s->n == 0) {
        sw_seterr(why, n, "trace '%s' has no samples", m->trace);
        return -1;
    }
    double *y = malloc(s->n * sizeof *y);
    if (!y) {
        sw_seterr(why, n, "out of memory");
        return -1;
    }
    for (size_t i = 0; i < s->n; i++) {
        y[i] = s->y[i * (size_t)s->n_cols + (size_t)col];
        /* a NaN would be skipped by the extremes and spoil the averages:
         * no number is better than a wrong one */
        if (!isfinite(y[i])) {
            sw_seterr(why, n, "trace '%s' is not finite (%g) at t = %g s", m->trace, y[i], s->t[i]);
            free(y);
            return -1;
        }
    }
    double *wt, *wy;
    size_t wn;
    int rc = -1;
    if (meas_window(s->t, y, s->n, m->t0, m->t1, &wt, &wy, &wn) != 0) {
        sw_seterr(why, n, "no samples of '%s' in the window [%g, %g]; the trace spans [%g, %g]", m->trace,
               isnan(m->t0) ? s->t[0] : m->t0, isnan(m->t1) ? s->t[s->n - 1] : m->t1, s->t[0],
               s->t[s->n - 1]);
    } else {
        rc = eval_window(m, wt, wy, wn, out, why, n);
        free(wt);
        free(wy);
    }
    free(y);
    return rc;
}
