/* runmodel.h: run a model in-process for tests and look at what its scopes
 * recorded.  Include after minitest.h.
 * SPDX-License-Identifier: MIT */
#ifndef RUNMODEL_H
#define RUNMODEL_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dgm.h"
#include "model.h"

/* Read, compile and simulate `path` with --set style assignments "LHS=EXPR"
 * (NULL-terminated `sets`, may be NULL) and stop time `stop` (NAN: the
 * file's).  Diagnostics go to `d` (caller initialises; set d->out to capture).
 * Returns the model (free with rm_free) or NULL if any stage failed. */
static Model *rm_run_opts(const char *path, const char *const *sets, const SimOpts *o, DiagList *d)
{
    Diagram *dg = dgm_read(path, d);
    if (!dg)
        return NULL;
    SetArg sa[32];
    int ns = 0;
    char *copies[32];
    for (; sets && sets[ns] && ns < 32; ns++) {
        copies[ns] = strdup(sets[ns]);
        char *eq = strchr(copies[ns], '=');
        if (!eq) { fprintf(stderr, "rm_run: bad set '%s'\n", sets[ns]); exit(2); }
        *eq = 0;
        sa[ns].lhs = copies[ns];
        sa[ns].expr = eq + 1;
    }
    Model *m = model_compile(dg, sa, ns, d);
    if (m && sim_run(m, o) != 0) {
        model_free(m);
        m = NULL;
    }
    for (int k = 0; k < ns; k++)
        free(copies[k]);
    return m;      /* the model owns its Diagram: model_compile and model_free free it */
}

/* The same with the file's settings and stop time `stop` (NAN: the file's). */
static __attribute__((unused)) Model *rm_run(const char *path, const char *const *sets, double stop, DiagList *d)
{
    SimOpts o = { .stop = stop, .progress = 0 };
    return rm_run_opts(path, sets, &o, d);
}

static void rm_free(Model *m) { if (m) model_free(m); }

/* A scope column by scope path and heading ("time" for the time column).
 * Returns a freshly allocated copy (free it) and its length in *n, or NULL. */
static double *rm_col(const Model *m, const char *scope, const char *heading, size_t *n)
{
    for (int s = 0; s < m->n_scope; s++) {
        const ScopeRec *r = &m->scope[s];
        if (strcmp(r->path, scope) != 0)
            continue;
        int c = -1;
        if (strcmp(heading, "time") != 0) {
            for (int k = 0; k < r->n_cols; k++)
                if (strcmp(r->col[k], heading) == 0)
                    c = k;
            if (c < 0)
                return NULL;
        }
        double *v = malloc((r->n ? r->n : 1) * sizeof *v);
        for (size_t i = 0; i < r->n; i++)
            v[i] = c < 0 ? r->t[i] : r->y[i * (size_t)r->n_cols + (size_t)c];
        *n = r->n;
        return v;
    }
    return NULL;
}

/* Final value of a scope column, NAN if absent. */
static __attribute__((unused)) double rm_final(const Model *m, const char *scope, const char *heading)
{
    size_t n = 0;
    double *v = rm_col(m, scope, heading, &n);
    double f = v && n ? v[n - 1] : NAN;
    free(v);
    return f;
}

/* Capture diagnostics in memory: DiagList with out = open_memstream. */
typedef struct { DiagList d; char *buf; size_t len; } RmCapture;
static void rm_capture_begin(RmCapture *c) { memset(c, 0, sizeof *c); c->d.out = open_memstream(&c->buf, &c->len); }
static const char *rm_capture_end(RmCapture *c) { fflush(c->d.out); fclose(c->d.out); c->d.out = NULL; return c->buf ? c->buf : ""; }

#endif
