/* output.c: after a run -- CSV per scope, the held set, cursor readings and
 * pictures.  Pictures come from libflange-render.so, opened with dlopen only
 * when one is wanted, so `flange run --no-png` never loads Mesa.
 * SPDX-License-Identifier: MIT */
#include "output.h"

#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "holds.h"
#include "measure.h"
#include "render.h"
#include "report.h"

/*---- The scope as the renderer sees it ----*/

typedef struct Built {
    RScope   sc;
    RPlot   *plot;
    RSeries *ser;         /* all series of all plots                        */
    int      n_ser;
    void   **own;         /* strings and columns to free                     */
    int      n_own, cap_own;
    const char **row;     /* stdout name of each series ("Run 1: heading")  */
} Built;

static void *own(Built *b, void *p)
{
    if (!p)
        return NULL;
    if (b->n_own == b->cap_own) {
        int cap = b->cap_own ? 2 * b->cap_own : 64;
        void **o2 = realloc(b->own, (size_t)cap * sizeof *o2);
        if (!o2) {
            free(p);
            return NULL;
        }
        b->own = o2;
        b->cap_own = cap;
    }
    b->own[b->n_own++] = p;
    return p;
}

static char *fmt(Built *b, const char *a, const char *sep, const char *c)
{
    size_t n = strlen(a) + strlen(sep) + strlen(c) + 1;
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s%s%s", a, sep, c);
    return own(b, s);
}

static void built_free(Built *b)
{
    for (int k = 0; k < b->n_own; k++)
        free(b->own[k]);
    free(b->own);
    free(b->plot);
    free(b->ser);
    free(b->row);
    memset(b, 0, sizeof *b);
}

static const double *column(Built *b, const ScopeRec *s, int c)
{
    double *v = own(b, malloc((s->n ? s->n : 1) * sizeof *v));
    for (size_t i = 0; v && i < s->n; i++)
        v[i] = s->y[i * (size_t)s->n_cols + (size_t)c];
    return v;
}

/* The legend name of a heading in a plot: "label:ia" -> "ia", "label[2]" ->
 * "[2]", otherwise the heading. */
static const char *trace_name(const char *heading, const char *label)
{
    size_t n = strlen(label);
    if (strncmp(heading, label, n) == 0 && heading[n] == ':' && heading[n + 1])
        return heading + n + 1;
    if (strncmp(heading, label, n) == 0 && heading[n] == '[')
        return heading + n;
    return heading;
}

/* Series of scope s and the matching plots of the held sets.  0 or -1. */
static int build(Built *b, const ScopeRec *s, const HeldSet *hs, int nh, const OutOpts *o)
{
    memset(b, 0, sizeof *b);
    int max_ser = s->n_cols;
    for (int k = 0; k < nh; k++) {
        const ScopeRec *h = holds_scope(&hs[k], s->path);
        max_ser += h ? h->n_cols : 0;
    }
    b->plot = calloc((size_t)s->n_plots + 1, sizeof *b->plot);
    b->ser = calloc((size_t)max_ser + 1, sizeof *b->ser);
    b->row = calloc((size_t)max_ser + 1, sizeof *b->row);
    if (!b->plot || !b->ser || !b->row)
        return -1;
    for (int p = 0; p < s->n_plots; p++) {
        const ScopePlot *sp = &s->plot[p];
        RPlot *rp = &b->plot[p];
        rp->ylabel = sp->label;
        rp->ymin = sp->ymin;
        rp->ymax = sp->ymax;
        rp->s = b->ser + b->n_ser;
        int held_here = 0;
        for (int k = 0; k < nh; k++) {
            const ScopeRec *h = holds_scope(&hs[k], s->path);
            held_here += h && holds_plot(h, sp->label) >= 0;
        }
        for (int j = 0; j < sp->width; j++) {
            int c = sp->col0 + j;
            RSeries *r = &b->ser[b->n_ser];
            const char *tn = trace_name(s->col[c], sp->label);
            if (sp->width == 1)
                r->name = held_here ? (o->hold ? o->hold : "current") : tn;
            else
                r->name = o->hold && held_here ? fmt(b, o->hold, ": ", tn) : tn;
            r->set = 0;
            r->color = j;
            r->t = s->t;
            r->y = column(b, s, c);
            r->n = s->n;
            b->row[b->n_ser] = s->col[c];
            if (!r->name || !r->y)
                return -1;
            b->n_ser++;
        }
        for (int k = 0; k < nh; k++) {
            const ScopeRec *h = holds_scope(&hs[k], s->path);
            int hp = h ? holds_plot(h, sp->label) : -1;
            if (hp < 0)
                continue;
            const ScopePlot *hpl = &h->plot[hp];
            for (int j = 0; j < hpl->width; j++) {
                int c = hpl->col0 + j;
                RSeries *r = &b->ser[b->n_ser];
                /* the colour of the current trace of the same heading */
                r->color = sp->width + j;
                for (int i = 0; i < sp->width; i++)
                    if (strcmp(s->col[sp->col0 + i], h->col[c]) == 0)
                        r->color = i;
                r->name = hpl->width == 1 ? hs[k].label
                                          : fmt(b, hs[k].label, ": ",
                                                trace_name(h->col[c], hpl->label));
                r->set = k + 1;
                r->t = h->t;
                r->y = column(b, h, c);
                r->n = h->n;
                b->row[b->n_ser] = fmt(b, hs[k].label, ": ", h->col[c]);
                if (!r->name || !r->y || !b->row[b->n_ser])
                    return -1;
                b->n_ser++;
            }
        }
        rp->n = (int)(b->ser + b->n_ser - rp->s);
    }
    const char *title = s->model && *s->model ? fmt(b, s->path, " \u2014 ", s->model) : s->path;
    if (!title)
        return -1;
    b->sc = (RScope){ .title = title, .n_plots = s->n_plots, .plots = b->plot,
                      .width = o->width, .height = o->height, .t0 = o->t0, .t1 = o->t1,
                      .n_cursors = o->n_cursors, .cursor = { o->cursor[0], o->cursor[1] } };
    return 0;
}

static void print_value(double v)
{
    if (isnan(v))
        printf("  %14s", "n/a");
    else
        printf("  %14.6g", v);
}

/* The numbers the picture's cursor boxes show. */
static void print_cursors(const Built *b, const ScopeRec *s, const OutOpts *o)
{
    int nc = o->n_cursors;
    double c1 = o->cursor[0], c2 = o->cursor[1];
    if (nc == 1) {
        printf("%s: cursor at t = %g s\n", s->path, c1);
    } else {
        double dt = c2 - c1;
        printf("%s: cursors at t1 = %g s, t2 = %g s (dt = %g s, 1/dt = %g Hz)\n", s->path, c1,
               c2, dt, dt != 0 ? 1 / dt : NAN);
    }
    int w = 5;
    for (int k = 0; k < b->n_ser; k++)
        if ((int)strlen(b->row[k]) > w)
            w = (int)strlen(b->row[k]);
    printf("  %-*s", w, "trace");
    printf(nc == 1 ? "  %14s\n" : "  %14s  %14s  %14s\n", "y(t1)", "y(t2)", "dy");
    for (int k = 0; k < b->n_ser; k++) {
        const RSeries *r = &b->ser[k];
        double v1 = meas_at(r->t, r->y, r->n, c1);
        printf("  %-*s", w, b->row[k]);
        print_value(v1);
        if (nc == 2) {
            double v2 = meas_at(r->t, r->y, r->n, c2);
            print_value(v2);
            print_value(v2 - v1);
        }
        putchar('\n');
    }
}

/*---- The renderer ----*/

/* Open libflange-render.so once per call; it stays loaded (Mesa does not
 * support being unloaded and reloaded in one process). */
static rnd_scope_png_fn load_renderer(DiagList *d)
{
    char path[PATH_MAX + 32];
    const char *env = getenv("FLANGE_RENDER");
    if (env && *env) {
        snprintf(path, sizeof path, "%s", env);
    } else {
        char exe[PATH_MAX];
        ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
        if (n <= 0) {
            diag_err(d, NULL, 0, 0, "cannot find the renderer: /proc/self/exe is unreadable");
            diag_hint(d, "set FLANGE_RENDER to the path of libflange-render.so");
            return NULL;
        }
        exe[n] = 0;
        char *slash = strrchr(exe, '/');
        if (slash)
            *slash = 0;
        snprintf(path, sizeof path, "%s/libflange-render.so", slash ? exe : ".");
    }
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        diag_err(d, path, 0, 0, "cannot load the renderer: %s", dlerror());
        diag_hint(d, "build it with `make`, point FLANGE_RENDER at it, or run with --no-png");
        return NULL;
    }
    rnd_scope_png_fn fn;
    void *sym = dlsym(h, "rnd_scope_png");
    memcpy(&fn, &sym, sizeof fn);              /* object to function pointer */
    if (!sym) {
        diag_err(d, path, 0, 0, "not the flange renderer: %s", dlerror());
        return NULL;
    }
    return fn;
}

int out_write(const ScopeRec *s, int n, const char *dir, const OutOpts *o, DiagList *d)
{
    char err[1024];
    if (o->hold && holds_check_label(o->hold, err, sizeof err) != 0) {
        diag_err(d, NULL, 0, 0, "--hold: %s", err);
        return -1;
    }
    for (int k = 0; k < n; k++)
        if (trace_write_csv(&s[k], dir, err, sizeof err) != 0) {
            rep_report(d, 0, err);
            return -1;
        }
    if (o->hold && holds_save(dir, o->hold, s, n, err, sizeof err) != 0) {
        rep_report(d, 0, err);
        return -1;
    }
    if (!o->png && o->n_cursors == 0)
        return 0;
    HeldSet *hs = NULL;
    int nh = 0;
    if (holds_load(dir, HOLDS_DATA, o->hold, &hs, &nh, d) != 0)
        return -1;
    holds_report_stale(hs, nh, s, n, d);
    rnd_scope_png_fn draw = NULL;
    if (o->png && n > 0 && !(draw = load_renderer(d))) {
        holds_free(hs, nh);
        return -1;
    }
    int rc = 0;
    for (int k = 0; k < n && rc == 0; k++) {
        Built b;
        if (build(&b, &s[k], hs, nh, o) != 0) {
            diag_err(d, NULL, 0, 0, "scope '%s': out of memory", s[k].path);
            rc = -1;
        } else {
            if (o->n_cursors > 0)
                print_cursors(&b, &s[k], o);
            if (draw) {
                size_t pl = strlen(dir) + strlen(s[k].stem) + 8;
                char *png = malloc(pl);
                if (!png) {
                    rc = -1;
                } else {
                    snprintf(png, pl, "%s/%s.png", dir, s[k].stem);
                    if (draw(&b.sc, png, err, sizeof err) != 0) {
                        rep_report(d, 0, err);
                        rc = -1;
                    }
                    free(png);
                }
            }
        }
        built_free(&b);
    }
    holds_free(hs, nh);
    return rc;
}
