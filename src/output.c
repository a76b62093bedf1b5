/* output.c: after a run -- CSV per scope, the held set, cursor readings and
 * pictures, each what the scope's sample_time and --max-rows leave of the
 * recording, written as one set (fileset.h); and before the run, the checks
 * that let everything that can fail in the writing fail first.  Pictures
 * come from libflange-render.so, opened with dlopen only when one is
 * wanted, so `flange run --no-png` never loads Mesa.
 * SPDX-License-Identifier: MIT */
#include "output.h"

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fileset.h"
#include "holds.h"
#include "measure.h"
#include "model.h"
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

typedef struct Renderer { rnd_scope_png_fn draw; rnd_ready_fn ready; } Renderer;

/* The folder of the running executable into buf ("." if unknown). */
static void exe_dir(char *buf, size_t n)
{
    ssize_t k = readlink("/proc/self/exe", buf, n - 1);
    buf[k > 0 ? k : 0] = 0;
    char *slash = strrchr(buf, '/');
    if (k <= 0 || !slash)
        snprintf(buf, n, ".");
    else
        *slash = 0;
}

/* libflange-render.so: $FLANGE_RENDER, else beside the executable (the
 * build tree), else PREFIX/lib/flange/ for PREFIX/bin/flange (an install).
 * Opened once; it stays loaded (Mesa does not support being unloaded and
 * reloaded in one process).  Its path goes to path (for messages). */
static void *open_renderer(char *path, size_t len, DiagList *d)
{
    static void *h;
    static char where_loaded[PATH_MAX + 64];
    if (h) {
        snprintf(path, len, "%s", where_loaded);
        return h;
    }
    char dir[PATH_MAX];
    const char *env = getenv("FLANGE_RENDER");
    if (env && *env) {
        snprintf(path, len, "%s", env);
        h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    } else {
        exe_dir(dir, sizeof dir);
        static const char *const where[] = { "%s/libflange-render.so",
                                             "%s/../lib/flange/libflange-render.so" };
        for (int k = 0; k < 2 && !h; k++) {
            snprintf(path, len, where[k], dir);
            if (access(path, F_OK) == 0 || k == 1)
                h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        }
    }
    if (!h) {
        diag_err(d, path, 0, 0, "cannot load the renderer: %s", dlerror());
        diag_hint(d, "build it with `make`, point FLANGE_RENDER at it, or run with --no-png");
        return NULL;
    }
    snprintf(where_loaded, sizeof where_loaded, "%s", path);
    return h;
}

void *out_renderer_sym(const char *name, DiagList *d)
{
    char path[PATH_MAX + 64];
    void *h = open_renderer(path, sizeof path, d);
    if (!h)
        return NULL;
    void *sym = dlsym(h, name);
    if (!sym)
        diag_err(d, path, 0, 0, "not this flange's renderer: %s", dlerror());
    return sym;
}

static int load_renderer(Renderer *r, DiagList *d)
{
    static Renderer loaded;
    if (loaded.draw) {
        *r = loaded;
        return 0;
    }
    void *s1 = out_renderer_sym("rnd_scope_png", d), *s2 = s1 ? out_renderer_sym("rnd_ready", d) : NULL;
    if (!s1 || !s2)
        return -1;
    memcpy(&loaded.draw, &s1, sizeof s1);      /* object to function pointer */
    memcpy(&loaded.ready, &s2, sizeof s2);
    *r = loaded;
    return 0;
}

/*---- Checks before the run ----*/

/* Can dir be made and written?  0, or -1 after reporting. */
static int check_dir(const char *dir, DiagList *d)
{
    char *p = strdup(*dir ? dir : ".");
    if (!p)
        return -1;
    int rc = 0, made = 0;
    struct stat st;
    /* the folder, or the nearest one above it that exists */
    while (stat(p, &st) != 0) {
        char *slash = strrchr(p, '/');
        made = 1;
        if (!slash) {
            snprintf(p, 2, ".");
        } else if (slash == p) {
            p[1] = 0;
        } else {
            *slash = 0;
        }
    }
    if (!S_ISDIR(st.st_mode) && made) {
        diag_err(d, p, 0, 0, "not a folder, so the output folder '%s' cannot be made in it", dir);
        rc = -1;
    } else if (!S_ISDIR(st.st_mode)) {
        diag_err(d, p, 0, 0, "not a folder; give an output folder with -o");
        rc = -1;
    } else if (access(p, W_OK | X_OK) != 0) {
        if (made)
            diag_err(d, p, 0, 0, "cannot write here (%s), so the output folder '%s' cannot be "
                     "made in it", strerror(errno), dir);
        else
            diag_err(d, p, 0, 0, "cannot write in the output folder: %s", strerror(errno));
        rc = -1;
    }
    free(p);
    return rc;
}

/* A file the run will write into dir: its name within NAME_MAX, the path
 * within PATH_MAX, nothing but a file in its place.  0, or -1 reported. */
static int check_dest(const char *path, const char *what, DiagList *d)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    struct stat st;
    if (strlen(base) > NAME_MAX) {
        diag_err(d, NULL, 0, 0, "%s: the file name '%.40s...' has %zu bytes, more than the %d "
                 "a file name may have", what, base, strlen(base), NAME_MAX);
        return -1;
    }
    if (strlen(path) >= PATH_MAX) {
        diag_err(d, NULL, 0, 0, "%s: the path of '%s' is longer than %d bytes", what, base,
                 PATH_MAX - 1);
        return -1;
    }
    if (lstat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
        diag_err(d, path, 0, 0, "%s: a folder is where this file goes; it is not replaced", what);
        return -1;
    }
    return 0;
}

static char *join(const char *dir, const char *name, const char *ext)
{
    size_t n = strlen(dir) + strlen(name) + strlen(ext) + 2;
    char *p = malloc(n);
    if (p)
        snprintf(p, n, "%s%s%s%s", dir, *dir && dir[strlen(dir) - 1] != '/' ? "/" : "", name, ext);
    return p;
}

static int by_stem(const void *a, const void *b)
{
    const ScopeRec *x = *(const ScopeRec *const *)a, *y = *(const ScopeRec *const *)b;
    int c = strcmp(x->stem, y->stem);
    return c ? c : strcmp(x->path, y->path);
}

int out_check(const ScopeRec *s, int n, const char *dir, const OutOpts *o, DiagList *d)
{
    int e0 = d->n_err;
    char err[1024];
    if (o->hold && holds_check_label(o->hold, err, sizeof err) != 0)
        diag_err(d, NULL, 0, 0, "--hold: %s", err);
    else if (o->hold) {
        char *hp = holds_file(dir, o->hold);
        if (hp)
            check_dest(hp, "--hold", d);
        free(hp);
    }
    if (check_dir(dir, d) != 0)
        return -1;
    const ScopeRec **by = malloc(((size_t)n + 1) * sizeof *by);
    if (!by)
        return -1;
    for (int k = 0; k < n; k++) {
        by[k] = &s[k];
        char what[512];
        snprintf(what, sizeof what, "scope '%.400s'", s[k].path);
        for (int e = 0; e < 1 + (o->png != 0); e++) {
            char *p = join(dir, s[k].stem, e ? ".png" : ".csv");
            if (!p || check_dest(p, what, d) != 0)
                e = 2;
            free(p);
        }
        if (o->max_rows > 0 && (size_t)o->max_rows < trace_min_rows(&s[k]))
            diag_err(d, NULL, 0, 0, "--max-rows %ld: scope '%s' has %d traces; keeping the "
                     "smallest and largest value of each needs at least %zu rows", o->max_rows,
                     s[k].path, s[k].n_cols, trace_min_rows(&s[k]));
    }
    /* two scopes, one file: "A/B" and a scope named "A.B" */
    qsort(by, (size_t)n, sizeof *by, by_stem);
    for (int k = 1; k < n; k++)
        if (strcmp(by[k]->stem, by[k - 1]->stem) == 0)
            diag_err(d, NULL, 0, 0, "scopes '%s' and '%s' would both be written as %s.csv",
                     by[k - 1]->path, by[k]->path, by[k]->stem);
    free(by);
    return d->n_err > e0 ? -1 : 0;
}

/* The index of parameter `name` of block b, or -1. */
static int param_index(const BlockCtx *b, const char *name)
{
    for (int k = 0; k < b->type->n_params; k++)
        if (strcmp(b->type->params[k].name, name) == 0)
            return k;
    return -1;
}

int out_prepare(Model *m, const char *dir, const OutOpts *o, DiagList *d)
{
    double stop = m->sim.stop == m->sim.stop ? m->sim.stop : 1.0;   /* sim.c's default */
    for (int k = 0; k < m->n_scope; k++) {
        const BlockCtx *b = &m->blk[m->scope_blk[k]];
        int ip = param_index(b, "sample_time");
        double ts = ip >= 0 ? blk_p(b, ip) : 0;
        m->scope[k].sample_time = ts > 0 ? ts : 0;
        /* rows at multiples of ts up to the stop time, within reason */
        if (ts > 0 && isfinite(stop) && stop / ts > 1e8) {
            diag_err(d, b->file, b->loc.line, b->loc.col, "block '%s' (Scope): parameter "
                     "'sample_time': %g s would write %.3g rows per trace up to t = %g s (at "
                     "most 1e8)", b->path, ts, stop / ts, stop);
            return -1;
        }
    }
    if (out_check(m->scope, m->n_scope, dir, o, d) != 0)
        return -1;
    Renderer r;
    char err[1024];
    if (o->png && m->n_scope > 0) {
        if (load_renderer(&r, d) != 0)
            return -1;
        if (r.ready(err, sizeof err) != 0) {
            diag_err(d, NULL, 0, 0, "cannot draw pictures: %s", err);
            diag_hint(d, "or run with --no-png");
            return -1;
        }
    }
    return 0;
}

/*---- Writing ----*/

enum { RESAMPLED = 1, DECIMATED = 2 };

/* What is written of scope s: its sample_time's rows, then within
 * --max-rows.  *w is s itself or a fresh copy in *own (trace_free it).
 * *how gets RESAMPLED | DECIMATED.  0 or -1. */
static int reduce(const ScopeRec *s, const OutOpts *o, const ScopeRec **w, ScopeRec *own,
                  int *how)
{
    memset(own, 0, sizeof *own);
    *w = s;
    *how = 0;
    ScopeRec tmp;
    if (s->sample_time > 0) {
        if (trace_resample(s, s->sample_time, own) != 0)
            return -1;
        *w = own;
        *how |= RESAMPLED;
    }
    if (o->max_rows > 0 && (*w)->n > (size_t)o->max_rows) {
        if (trace_decimate(*w, (size_t)o->max_rows, &tmp) != 0) {
            trace_free(own);
            return -1;
        }
        trace_free(own);
        *own = tmp;
        *w = own;
        *how |= DECIMATED;
    }
    return 0;
}

/* Everything of the run into the set fs: CSVs, the held set, pictures
 * (with the held sets of dir), cursor readings.  0, or -1 reported. */
static int write_all(FileSet *fs, const ScopeRec *const *w, int n, const char *dir,
                     const OutOpts *o, const Renderer *r, DiagList *d)
{
    char err[1024];
    snprintf(err, sizeof err, "out of memory");
    for (int k = 0; k < n; k++) {
        char *dest = join(dir, w[k]->stem, ".csv");
        FILE *f = dest ? fs_open(fs, dest, err, sizeof err) : NULL;
        int bad = !f || trace_csv_fprint(w[k], f) != 0;
        if (f && fs_close(f, dest, err, sizeof err) != 0)
            bad = 1;
        else if (f && bad)
            snprintf(err, sizeof err, "%s: cannot write: %s", dest, strerror(errno));
        free(dest);
        if (bad) {
            rep_report(d, 0, err);
            return -1;
        }
    }
    if (o->hold) {
        /* the held set is what the CSVs hold */
        ScopeRec *copy = malloc(((size_t)n + 1) * sizeof *copy);
        char *dest = holds_file(dir, o->hold);
        FILE *f = copy && dest ? fs_open(fs, dest, err, sizeof err) : NULL;
        for (int k = 0; copy && k < n; k++)
            copy[k] = *w[k];
        int bad = !f || holds_format(o->hold, copy, n, f) != 0;
        if (f && fs_close(f, dest, err, sizeof err) != 0)
            bad = 1;
        else if (f && bad)
            snprintf(err, sizeof err, "%s: cannot write: %s", dest, strerror(errno));
        free(copy);
        free(dest);
        if (bad) {
            rep_report(d, 0, err);
            return -1;
        }
    }
    if (!o->png && (o->n_cursors == 0 || o->quiet))
        return 0;
    HeldSet *hs = NULL;
    int nh = 0;
    if (holds_load(dir, HOLDS_DATA, o->hold, &hs, &nh, d) != 0)
        return -1;
    ScopeRec *cur = malloc(((size_t)n + 1) * sizeof *cur);
    if (!cur) {
        holds_free(hs, nh);
        return -1;
    }
    for (int k = 0; k < n; k++)
        cur[k] = *w[k];
    holds_report_stale(hs, nh, cur, n, d);
    int rc = 0;
    for (int k = 0; k < n && rc == 0; k++) {
        Built b;
        if (build(&b, w[k], hs, nh, o) != 0) {
            diag_err(d, NULL, 0, 0, "scope '%s': out of memory", w[k]->path);
            rc = -1;
        } else {
            if (o->n_cursors > 0 && !o->quiet)
                print_cursors(&b, w[k], o);
            char *dest = o->png ? join(dir, w[k]->stem, ".png") : NULL;
            const char *tmp = dest ? fs_add(fs, dest, err, sizeof err) : NULL;
            if (o->png && (!tmp || r->draw(&b.sc, tmp, err, sizeof err) != 0)) {
                /* the renderer's message names the temporary: name the picture */
                const char *msg = tmp && strncmp(err, tmp, strlen(tmp)) == 0 ? err + strlen(tmp) : NULL;
                char full[1400];
                if (msg)
                    snprintf(full, sizeof full, "%s%s", dest, msg);
                rep_report(d, 0, msg ? full : dest ? err : "out of memory");
                rc = -1;
            }
            free(dest);
        }
        built_free(&b);
    }
    free(cur);
    holds_free(hs, nh);
    return rc;
}

int out_write(const ScopeRec *s, int n, const char *dir, const OutOpts *o, DiagList *d)
{
    if (out_check(s, n, dir, o, d) != 0)
        return -1;
    Renderer r = { NULL, NULL };
    if (o->png && n > 0 && load_renderer(&r, d) != 0)
        return -1;
    const ScopeRec **w = calloc((size_t)n + 1, sizeof *w);
    ScopeRec *own = calloc((size_t)n + 1, sizeof *own);
    int *how = calloc((size_t)n + 1, sizeof *how);
    int rc = w && own && how ? 0 : -1, made = 0;
    for (; rc == 0 && made < n; made++)
        if (reduce(&s[made], o, &w[made], &own[made], &how[made]) != 0)
            rc = -1;
    if (rc != 0)
        diag_err(d, NULL, 0, 0, "out of memory preparing the output");
    FileSet fs;
    char err[1024];
    if (rc == 0 && fs_begin(&fs, dir, o->quiet, err, sizeof err) != 0) {
        rep_report(d, 0, err);
        rc = -1;
    } else if (rc == 0) {
        if (write_all(&fs, w, n, dir, o, &r, d) != 0) {
            fs_abort(&fs);
            diag_hint(d, "nothing of this run was kept; the earlier files are as they were");
            rc = -1;
        } else if (fs_commit(&fs, err, sizeof err) != 0) {
            rep_report(d, 0, err);
            diag_hint(d, "nothing of this run was kept; the earlier files are as they were");
            rc = -1;
        }
    }
    for (int k = 0; rc == 0 && !o->quiet && k < n; k++)
        if (how[k])
            printf("%s: %zu rows written of %zu recorded (%s%s%s)\n", s[k].path, w[k]->n, s[k].n,
                   how[k] & RESAMPLED ? "at multiples of the sample_time" : "",
                   how[k] == (RESAMPLED | DECIMATED) ? ", then " : "",
                   how[k] & DECIMATED ? "--max-rows: each time bucket's extremes kept" : "");
    for (int k = 0; own && k < made; k++)
        trace_free(&own[k]);
    free(own);
    free(w);
    free(how);
    return rc;
}
