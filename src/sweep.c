/* sweep.c: the `flange sweep` command.  Options are checked first, then
 * against the model (its variables evaluate --vary, its scopes answer
 * --measure, its parameters must take the varied values); then a
 * coordinator hands the cases out -- to worker processes forked here
 * (-j N), or to the other ranks under mpirun -- keeping two cases with
 * every worker so none waits for the next, and files the results into the
 * table in case order.  The table is rewritten atomically as results come
 * (at most four times a second while cases are short), so a killed sweep
 * keeps what it finished and --resume runs only the rest.
 * Each case is read and compiled afresh (sweep_case.c): that costs about
 * 0.16 ms for the tutorial's vehicle model, a fifth of its run.
 * SPDX-License-Identifier: MIT */
#include "sweep.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "dgm.h"
#include "output.h"
#include "report.h"
#include "trace.h"

static const char usage_sweep[] =
    "usage: flange sweep MODEL [options]\n"
    "       flange sweep --merge DIR\n"
    "\n"
    "Runs MODEL once per case and writes DIR/sweep.csv: per case its number, the\n"
    "varied values, the measures, 'ok' or the error, and its wall time in ms;\n"
    "DIR/sweep.png draws the measures against one varied parameter, or heat maps\n"
    "for two.  Exit code 0 if every case ran, 1 if any failed.\n"
    "\n"
    "cases:\n"
    "  --vary NAME=VALUES   a parameter (\"Block.param\", \"Sub/Block.param\") or model\n"
    "                       variable, set as --set sets it, to each value of a vector\n"
    "                       expression (\"Backlash.b=0:0.001:0.006\", \"J=[1 2 4]\");\n"
    "                       several --vary form every combination (the last changes\n"
    "                       fastest)\n"
    "  --zip                pair the --vary vectors element by element instead\n"
    "  --vary NAME=uniform(a,b) | normal(mu,sigma) | lognormal(mu,sigma)\n"
    "                       a random value per case (lognormal: mu and sigma of the\n"
    "                       logarithm); needs --samples\n"
    "  --samples N          N random cases (per combination of the vectors)\n"
    "  --seed S             the random cases' seed (default 1): the same cases\n"
    "                       whatever the number of workers, ranks or shards\n"
    "  --set NAME=EXPR      for every case;  --stop T  the stop time of every case\n"
    "\n"
    "results:\n"
    "  --measure \"SCOPE:TRACE:OPTION\"  a number per case, OPTION as `flange measure`\n"
    "                       takes it: at T, final, max, min, argmax, argmin, mean, rms,\n"
    "                       ptp, period, freq, fft N, amp F, cross LEVEL; then\n"
    "                       optionally 'from T0' and 'to T1' (\"Scope:Force [N]:cross 1e-6\")\n"
    "  -o, --out DIR        output folder (default out/<model name>-sweep)\n"
    "  --keep-traces        also each case's scope CSVs in DIR/case-NNNN/\n"
    "  --resume             keep the cases already in DIR/sweep.csv, run the rest\n"
    "  --no-png             no picture\n"
    "  -q, --quiet          print nothing but errors\n"
    "\n"
    "where:\n"
    "  -j, --jobs N         worker processes (default: the number of cores)\n"
    "  --shard I/N          only cases I, I+N, I+2N, ... (I from 1): DIR/sweep.I.csv,\n"
    "                       for a scheduler's job array; then `flange sweep --merge DIR`\n"
    "  mpirun -n K build/flange-mpi sweep ...   rank 0 hands out the cases and\n"
    "                       writes DIR/sweep.csv, ranks 1 .. K-1 run them\n";

enum { MAX_ARGS = 256, DEPTH = 2, MAX_SHOWN = 5 };

static int is_help(const char *a) { return strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0; }

static int usage(const char *fmt, const char *arg)
{
    fputs("flange: ", stderr);
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n\n%s", usage_sweep);
    return 2;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/*---- options ----*/

typedef struct Opts {
    Sweep       sw;
    const char *vary[MAX_ARGS];  int n_vary;
    SetArg      set[MAX_ARGS];
    int         jobs, jobs_given, resume, no_png, quiet;
    const char *merge;
} Opts;

static int parse_long(const char *s, long lo, long hi, long *v)
{
    char *e;
    errno = 0;
    *v = strtol(s, &e, 10);
    return e != s && !*e && !errno && *v >= lo && *v <= hi ? 0 : -1;
}

static int parse_opts(int argc, char **argv, Opts *o)
{
    Sweep *sw = &o->sw;
    sw->stop = NAN;
    sw->seed = 1;
    sw->set = o->set;
    o->jobs = 0;
    int seed_given = 0;
    for (int i = 0; i < argc; i++) {
        const char *s = argv[i];
        int more = i + 1 < argc;
        long v;
        if (is_help(s)) {
            fputs(usage_sweep, stdout);
            return 1;
        } else if (strcmp(s, "--vary") == 0 && more) {
            if (o->n_vary == MAX_ARGS)
                return usage("too many --vary options (%s)", "256 at most");
            o->vary[o->n_vary++] = argv[++i];
        } else if (strcmp(s, "--measure") == 0 && more) {
            char err[1024];
            SwMeas *m2 = realloc(sw->meas, (size_t)(sw->n_meas + 1) * sizeof *m2);
            if (!m2)
                return usage("%s", "out of memory");
            sw->meas = m2;
            if (sw_meas_parse(&sw->meas[sw->n_meas], argv[++i], err, sizeof err) != 0)
                return usage("%s", err);
            sw->n_mcol += sw->meas[sw->n_meas++].ncol;
        } else if (strcmp(s, "--set") == 0 && more) {
            char *eq = strchr(argv[++i], '=');
            if (!eq || eq == argv[i])
                return usage("--set needs NAME=EXPR, got '%s'", argv[i]);
            if (sw->n_set == MAX_ARGS)
                return usage("too many --set options (%s)", "256 at most");
            *eq = 0;
            o->set[sw->n_set++] = (SetArg){ argv[i], eq + 1 };
        } else if (strcmp(s, "--zip") == 0) {
            sw->zip = 1;
        } else if (strcmp(s, "--samples") == 0 && more) {
            if (parse_long(argv[++i], 1, 10000000, &v) != 0)
                return usage("--samples needs a number of cases from 1 to 10^7, got '%s'", argv[i]);
            sw->samples = v;
        } else if (strcmp(s, "--seed") == 0 && more) {
            if (parse_long(argv[++i], 0, LONG_MAX, &v) != 0)
                return usage("--seed needs a whole number >= 0, got '%s'", argv[i]);
            sw->seed = (uint64_t)v;
            seed_given = 1;
        } else if (strcmp(s, "--stop") == 0 && more) {
            char *e;
            sw->stop = strtod(argv[++i], &e);
            if (e == argv[i] || *e || !(sw->stop > 0) || !isfinite(sw->stop))
                return usage("--stop needs a positive time in seconds, got '%s'", argv[i]);
        } else if ((strcmp(s, "-o") == 0 || strcmp(s, "--out") == 0) && more) {
            sw->dir = argv[++i];
        } else if ((strcmp(s, "-j") == 0 || strcmp(s, "--jobs") == 0) && more) {
            if (parse_long(argv[++i], 1, 4096, &v) != 0)
                return usage("-j needs a number of worker processes from 1 to 4096, got '%s'", argv[i]);
            o->jobs = (int)v;
            o->jobs_given = 1;
        } else if (strcmp(s, "--shard") == 0 && more) {
            int a, b, used = 0;
            const char *x = argv[++i];
            if (sscanf(x, "%d/%d%n", &a, &b, &used) != 2 || x[used] || b < 1 || a < 1 || a > b)
                return usage("--shard needs I/N with 1 <= I <= N (\"2/8\"), got '%s'", x);
            sw->shard_i = a;
            sw->shard_n = b;
        } else if (strcmp(s, "--merge") == 0 && more) {
            o->merge = argv[++i];
        } else if (strcmp(s, "--keep-traces") == 0) {
            sw->keep_traces = 1;
        } else if (strcmp(s, "--resume") == 0) {
            o->resume = 1;
        } else if (strcmp(s, "--no-png") == 0) {
            o->no_png = 1;
        } else if (strcmp(s, "-q") == 0 || strcmp(s, "--quiet") == 0) {
            o->quiet = 1;
        } else if (s[0] == '-' && s[1]) {
            static const char *const valued[] = { "--vary", "--measure", "--set", "--samples", "--seed",
                                                  "--stop", "-o", "--out", "-j", "--jobs", "--shard",
                                                  "--merge" };
            for (size_t k = 0; k < sizeof valued / sizeof *valued; k++)
                if (strcmp(s, valued[k]) == 0)
                    return usage("option '%s' needs a value", s);
            return usage("unknown option '%s'", s);
        } else if (!sw->model) {
            sw->model = s;
        } else {
            return usage("unexpected argument '%s'", s);
        }
    }
    if (o->merge) {
        if (sw->model || o->n_vary || sw->n_meas)
            return usage("--merge DIR takes no model or other options (%s)", "it joins DIR's shards");
        return 0;
    }
    if (!sw->model)
        return usage("%s", "no model given");
    if (o->n_vary == 0)
        return usage("%s", "nothing to vary: give --vary NAME=VALUES");
    if (seed_given && !sw->samples)
        return usage("%s", "--seed needs --samples N and a random --vary");
    return 0;
}

/*---- checks against the model ----*/

/* Read and compile the model with these --set arguments; the messages go
 * to *msgs (may be NULL: dropped). */
static Model *compile_with(const Sweep *sw, const SetArg *set, int n, char **msgs)
{
    char *text = NULL;
    size_t len = 0;
    FILE *mf = open_memstream(&text, &len);
    DiagList d = { .out = mf ? mf : stderr };
    Diagram *g = dgm_read(sw->model, &d);
    Model *m = g ? model_compile(g, set, n, &d) : NULL;
    if (mf)
        fclose(mf);
    if (msgs)
        *msgs = text;
    else
        free(text);
    return m;
}

/* NAME is certainly one that --set takes: a variable of the model, or a
 * parameter of one of its blocks (the cheap answer; mask parameters and
 * unknown names are left to the compiler). */
static int known_name(const Model *m, const char *name)
{
    const char *dot = strrchr(name, '.');
    if (!dot)
        return ex_scope_get(m->vars, name) != NULL;
    size_t lp = (size_t)(dot - name);
    for (int i = 0; i < m->n_blk; i++) {
        const BlockCtx *b = &m->blk[i];
        if (strlen(b->path) != lp || strncmp(b->path, name, lp) != 0)
            continue;
        for (int k = 0; k < b->type->n_params; k++)
            if (strcmp(b->type->params[k].name, dot + 1) == 0)
                return 1;
    }
    return 0;
}

/* Every varied parameter takes a value: its name is known, or with case
 * 0's values the model compiles, or else each parameter alone with one of
 * its first values does.  A name the model does not have fails every value. */
static int check_names(const Sweep *sw, const Model *base, DiagList *d)
{
    int known = 1;
    for (int j = 0; j < sw->n_vary; j++)
        known &= known_name(base, sw->vary[j].name);
    if (known)
        return 0;
    int n = sw->n_set + sw->n_vary;
    SetArg *set = malloc(((size_t)n + 1) * sizeof *set);
    double *val = malloc(((size_t)sw->n_vary + 1) * sizeof *val);
    char (*text)[40] = malloc(((size_t)sw->n_vary + 1) * sizeof *text);
    if (!set || !val || !text) {
        free(set);
        free(val);
        free(text);
        diag_err(d, NULL, 0, 0, "out of memory");
        return -1;
    }
    memcpy(set, sw->set, (size_t)sw->n_set * sizeof *set);
    sw_case_values(sw, 0, val);
    for (int j = 0; j < sw->n_vary; j++) {
        trace_fmt_double(text[j], sizeof text[j], val[j]);
        set[sw->n_set + j] = (SetArg){ sw->vary[j].name, text[j] };
    }
    Model *m = compile_with(sw, set, n, NULL);
    int rc = 0;
    for (int j = 0; !m && j < sw->n_vary; j++) {
        const SwVary *v = &sw->vary[j];
        char *first = NULL;
        int ok = 0;
        for (long t = 0; t < 16 && !ok && (v->kind != SW_GRID || t < v->n); t++) {
            double x;
            if (v->kind == SW_GRID) {
                x = v->v[t];
            } else {
                sw_case_values(sw, t, val);
                x = val[j];
            }
            trace_fmt_double(text[0], sizeof text[0], x);
            set[sw->n_set] = (SetArg){ v->name, text[0] };
            char *msgs;
            Model *mj = compile_with(sw, set, sw->n_set + 1, &msgs);
            ok = mj != NULL;
            model_free(mj);
            if (!first)
                first = msgs;
            else
                free(msgs);
        }
        if (!ok) {
            diag_err(d, NULL, 0, 0, "--vary %s=%s: the model takes none of its values; with the first:",
                     v->name, v->values);
            FILE *f = d->out ? d->out : stderr;
            for (char *p = first; p && *p;) {
                char *nl = strchr(p, '\n');
                fprintf(f, "  %.*s\n", nl ? (int)(nl - p) : (int)strlen(p), p);
                p = nl ? nl + 1 : p + strlen(p);
            }
            rc = -1;
        }
        free(first);
    }
    model_free(m);
    free(set);
    free(val);
    free(text);
    return rc;
}

/* The --vary options evaluated in the model's workspace, and the case count.
 * 0, 1 (a model error, reported), 2 (a usage error, reported). */
static int make_cases(Opts *o, const Model *base, DiagList *d)
{
    Sweep *sw = &o->sw;
    char err[2048];
    sw->vary = calloc((size_t)o->n_vary, sizeof *sw->vary);
    if (!sw->vary)
        return 1;
    int n_grid = 0, n_random = 0;
    long zip_n = -1;
    for (int j = 0; j < o->n_vary; j++) {
        if (sw_vary_parse(&sw->vary[j], o->vary[j], base->vars, err, sizeof err) != 0) {
            diag_err(d, NULL, 0, 0, "%s", err);
            return 2;
        }
        sw->n_vary++;
        const SwVary *v = &sw->vary[j];
        for (int i = 0; i < j; i++)
            if (strcmp(sw->vary[i].name, v->name) == 0) {
                diag_err(d, NULL, 0, 0, "--vary %s is given twice", v->name);
                return 2;
            }
        for (int i = 0; i < sw->n_set; i++)
            if (strcmp(sw->set[i].lhs, v->name) == 0) {
                diag_err(d, NULL, 0, 0, "%s is both set (--set) and varied (--vary)", v->name);
                return 2;
            }
        if (v->kind != SW_GRID) {
            n_random++;
            continue;
        }
        n_grid++;
        if (sw->zip && zip_n >= 0 && v->n != zip_n) {
            diag_err(d, NULL, 0, 0, "--zip pairs vectors of one length: %s has %ld values, %s %ld",
                     sw->vary[0].name, zip_n, v->name, v->n);
            return 2;
        }
        if (zip_n < 0)
            zip_n = v->n;
    }
    if (n_random && !sw->samples) {
        diag_err(d, NULL, 0, 0, "a random --vary needs --samples N (how many cases to draw)");
        return 2;
    }
    if (sw->samples && !n_random) {
        diag_err(d, NULL, 0, 0, "--samples needs a random --vary (uniform, normal or lognormal)");
        return 2;
    }
    if (sw->zip && n_grid < 2) {
        diag_err(d, NULL, 0, 0, "--zip pairs two or more vectors; there %s %d", n_grid == 1 ? "is" : "are",
                 n_grid);
        return 2;
    }
    double n = 1;
    for (int j = 0; j < sw->n_vary; j++)
        if (sw->vary[j].kind == SW_GRID && !sw->zip)
            n *= (double)sw->vary[j].n;
    if (sw->zip)
        n = (double)zip_n;
    sw->n_grid = (long)n;
    n *= sw->samples ? (double)sw->samples : 1;
    if (n > 1e7) {
        diag_err(d, NULL, 0, 0, "%.0f cases are too many (10^7 at most: split the sweep)", n);
        return 2;
    }
    sw->n_cases = (long)n;
    for (int i = 0; i < sw->n_meas; i++)
        if (sw_meas_check(&sw->meas[i], base, d) != 0)
            return 2;
    return check_names(sw, base, d) == 0 ? 0 : 1;
}

/*---- the coordinator ----*/

static volatile sig_atomic_t interrupted;
static void on_signal(int sig) { interrupted = sig; }

typedef struct Coord {
    Sweep   *sw;
    SwTable  table;
    char     path[4096];     /* DIR/sweep.csv or DIR/sweep.I.csv */
    long     n_total;                    /* cases of this shard */
    long    *todo;  long n_todo, next;   /* cases to run, in order */
    long    *again; long n_again;        /* handed back by a worker that died */
    long     n_run;                      /* finished in this run */
    long     n_warned;
    long     n_written;                  /* rows in the file, -1 = none yet */
    double   t_start, last_write, write_cost, last_progress, sim_ms;
    int      progress, quiet, write_failed, progress_shown;
    int      n_workers;
    long   (*queue)[DEPTH];  int *n_queue;    /* per worker: cases handed out */
    int    (*send)(struct Coord *c, int w, const char *buf, size_t len);
    void    *ctx;
} Coord;

static int have_next(const Coord *c) { return c->n_again > 0 || c->next < c->n_todo; }

static long take_next(Coord *c)
{
    return c->n_again > 0 ? c->again[--c->n_again] : c->todo[c->next++];
}

/* Give worker w cases until it holds DEPTH.  -1 when it cannot be reached. */
static int fill(Coord *c, int w)
{
    double *val = malloc(((size_t)c->sw->n_vary + 1) * sizeof *val);
    int rc = val ? 0 : -1;
    while (rc == 0 && c->n_queue[w] < DEPTH && have_next(c)) {
        long k = take_next(c);
        char *buf;
        sw_case_values(c->sw, k, val);
        size_t len = sw_case_pack(k, val, c->sw->n_vary, &buf);
        c->queue[w][c->n_queue[w]++] = k;
        if (!len || c->send(c, w, buf, len) != 0)
            rc = -1;
        free(buf);
    }
    free(val);
    return rc;
}

/* The table as it stands, unless that is what the file holds already. */
static void write_table(Coord *c)
{
    char err[1024];
    if (c->table.n_done == c->n_written)
        return;
    c->n_written = c->table.n_done;
    double t0 = now_s();
    if (sw_table_write(&c->table, c->path, err, sizeof err) != 0) {
        if (!c->write_failed)
            fprintf(stderr, "flange: error: %s\n", err);
        c->write_failed = 1;
    }
    c->last_write = now_s();
    c->write_cost = c->last_write - t0;
}

static void clear_progress(Coord *c)
{
    if (c->progress_shown)
        fprintf(stderr, "\r%*s\r", 60, "");
    c->progress_shown = 0;
}

void sw_progress_text(char *buf, size_t n, long done, long total, long failed, long run,
                      long todo, double elapsed)
{
    double left = run ? elapsed / (double)run * (double)(todo - run) : 0;
    char eta[32];
    if (!run)
        snprintf(eta, sizeof eta, "-");
    else if (left < 60)
        snprintf(eta, sizeof eta, "%.0f s", ceil(left));
    else if (left < 3600)
        snprintf(eta, sizeof eta, "%.0f min", ceil(left / 60));
    else
        snprintf(eta, sizeof eta, "%.1f h", left / 3600);
    snprintf(buf, n, "  %ld/%ld cases, %ld failed, %s left", done, total, failed, eta);
}

static void tick(Coord *c)
{
    double now = now_s();
    /* rewrite the table at most four times a second, and never spend more
     * than a twentieth of the time on it */
    if (now - c->last_write >= fmax(0.25, 20 * c->write_cost))
        write_table(c);
    if (c->progress && now - c->last_progress >= 0.25 && now - c->t_start >= 0.5) {
        char line[128];
        sw_progress_text(line, sizeof line, c->table.n_done, c->n_total, c->table.n_failed,
                         c->n_run, c->n_todo, now - c->t_start);
        fprintf(stderr, "\r%-60s", line);
        c->progress_shown = 1;
        c->last_progress = now;
    }
}

static void report_case(Coord *c, const SwResult *r, const double *val)
{
    if ((r->ok && !r->warn) || c->n_warned >= MAX_SHOWN) {
        if (!r->ok || r->warn)
            c->n_warned++;
        return;
    }
    clear_progress(c);
    char vals[512] = "";
    for (int j = 0; j < c->sw->n_vary; j++) {
        size_t l = strlen(vals);
        char num[40];
        trace_fmt_double(num, sizeof num, val[j]);
        snprintf(vals + l, sizeof vals - l, "%s%s=%s", j ? ", " : "", c->sw->vary[j].name, num);
    }
    if (!r->ok)
        fprintf(stderr, "flange: case %ld (%s) failed: %s\n", r->k + 1, vals, r->msg ? r->msg : "?");
    if (r->warn && !c->quiet)
        fprintf(stderr, "flange: case %ld (%s): %s\n", r->k + 1, vals, r->warn);
    c->n_warned++;
}

/* A result from worker w.  -1 when it is not one of w's cases. */
static int take_result(Coord *c, int w, const char *buf, size_t len)
{
    SwResult r;
    if (sw_result_unpack(buf, len, c->sw->n_mcol, &r) != 0 || c->n_queue[w] == 0 ||
        r.k != c->queue[w][0]) {
        if (r.m)
            sw_result_free(&r);
        return -1;
    }
    memmove(c->queue[w], c->queue[w] + 1, (size_t)(DEPTH - 1) * sizeof c->queue[w][0]);
    c->n_queue[w]--;
    double *val = malloc(((size_t)c->sw->n_vary + 1) * sizeof *val);
    if (val) {
        sw_case_values(c->sw, r.k, val);
        sw_table_put(&c->table, c->sw, val, &r);
        report_case(c, &r, val);
    }
    c->n_run++;
    c->sim_ms += r.sim_ms;
    free(val);
    sw_result_free(&r);
    tick(c);
    return 0;
}

/* Worker w is gone: its first case is recorded as failed with why, the
 * others go back to be run elsewhere. */
static void worker_lost(Coord *c, int w, const char *why)
{
    for (int q = c->n_queue[w] - 1; q >= 1; q--)
        c->again[c->n_again++] = c->queue[w][q];
    if (c->n_queue[w] > 0) {
        SwResult r = { .k = c->queue[w][0], .ok = 0, .msg = (char *)why };
        r.m = malloc(((size_t)c->sw->n_mcol + 1) * sizeof *r.m);
        for (int k = 0; r.m && k < c->sw->n_mcol; k++)
            r.m[k] = NAN;
        double *val = malloc(((size_t)c->sw->n_vary + 1) * sizeof *val);
        if (val && r.m) {
            sw_case_values(c->sw, r.k, val);
            sw_table_put(&c->table, c->sw, val, &r);
            report_case(c, &r, val);
        }
        c->n_run++;
        free(val);
        free(r.m);
    }
    c->n_queue[w] = 0;
}

/*---- local workers ----*/

typedef struct Local {
    pid_t *pid;
    int   *to, *from;
    char **buf; size_t *len, *cap;   /* results being read */
} Local;

/* All n bytes through fd, however the pipe splits them.  0 or -1. */
static int move_all(int fd, char *p, size_t n, int out)
{
    while (n > 0) {
        ssize_t k = out ? write(fd, p, n) : read(fd, p, n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return -1;
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

/* A message on a pipe: its length (4 bytes), then its bytes. */
static int send_frame(int fd, const char *buf, size_t len)
{
    uint32_t n = (uint32_t)len;
    char *f = malloc(len + sizeof n);
    if (!f)
        return -1;
    memcpy(f, &n, sizeof n);                  /* one write: one wake-up of the reader */
    memcpy(f + sizeof n, buf, len);
    int rc = move_all(fd, f, len + sizeof n, 1);
    free(f);
    return rc;
}

static int local_send(Coord *c, int w, const char *buf, size_t len)
{
    Local *L = c->ctx;
    return send_frame(L->to[w], buf, len);
}

/* One case message in, its result out; 1 at the stop message, -1 on a bad
 * message. */
static int serve(const Sweep *sw, const char *in, size_t len, char **out, size_t *out_len)
{
    long k;
    double *val = malloc(((size_t)sw->n_vary + 1) * sizeof *val);
    if (!val || sw_case_unpack(in, len, sw->n_vary, &k, val) != 0) {
        free(val);
        return -1;
    }
    if (k < 0) {
        free(val);
        return 1;
    }
    SwResult r;
    sw_run_case(sw, k, val, &r);
    *out_len = sw_result_pack(&r, sw->n_mcol, out);
    sw_result_free(&r);
    free(val);
    return *out_len ? 0 : -1;
}

static void worker_main(const Sweep *sw, int in, int out)
{
    for (;;) {
        uint32_t n;
        if (move_all(in, (char *)&n, sizeof n, 0) != 0)
            break;
        char *buf = malloc((size_t)n + 1), *res;
        size_t rlen;
        if (!buf || move_all(in, buf, n, 0) != 0) {
            free(buf);
            break;
        }
        int rc = serve(sw, buf, n, &res, &rlen);
        free(buf);
        if (rc != 0)
            break;
        rc = send_frame(out, res, rlen);
        free(res);
        if (rc != 0)
            break;
    }
    _exit(0);
}

static int spawn(Coord *c, int w)
{
    Local *L = c->ctx;
    int a[2], b[2];
    if (pipe(a) != 0)
        return -1;
    if (pipe(b) != 0) {
        close(a[0]);
        close(a[1]);
        return -1;
    }
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        close(a[0]);
        close(a[1]);
        close(b[0]);
        close(b[1]);
        return -1;
    }
    if (pid == 0) {
        signal(SIGPIPE, SIG_DFL);
        signal(SIGINT, SIG_DFL);
        signal(SIGTERM, SIG_DFL);
        for (int k = 0; k < c->n_workers; k++)
            if (k != w && L->pid[k] > 0) {
                close(L->to[k]);
                close(L->from[k]);
            }
        close(a[1]);
        close(b[0]);
        worker_main(c->sw, a[0], b[1]);
    }
    close(a[0]);
    close(b[1]);
    L->pid[w] = pid;
    L->to[w] = a[1];
    L->from[w] = b[0];
    L->len[w] = 0;
    return 0;
}

/* Worker w ended: collect it and say how. */
static void reap(Coord *c, int w, char *why, size_t n)
{
    Local *L = c->ctx;
    int st = 0;
    close(L->to[w]);
    close(L->from[w]);
    if (waitpid(L->pid[w], &st, 0) > 0 && WIFSIGNALED(st))
        snprintf(why, n, "the worker running this case was killed by signal %d (%s)", WTERMSIG(st),
                 strsignal(WTERMSIG(st)));
    else
        snprintf(why, n, "the worker running this case ended (exit status %d)",
                 WIFEXITED(st) ? WEXITSTATUS(st) : -1);
    L->pid[w] = -1;
}

/* Read what worker w sent; hand over each whole message.  -1 at its end. */
static int drain(Coord *c, int w)
{
    Local *L = c->ctx;
    if (L->cap[w] < L->len[w] + 65536) {
        size_t cap = L->len[w] + 65536;
        char *b = realloc(L->buf[w], cap);
        if (!b)
            return -1;
        L->buf[w] = b;
        L->cap[w] = cap;
    }
    ssize_t r = read(L->from[w], L->buf[w] + L->len[w], L->cap[w] - L->len[w]);
    if (r < 0 && errno == EINTR)
        return 0;
    if (r <= 0)
        return -1;
    L->len[w] += (size_t)r;
    size_t at = 0;
    while (L->len[w] - at >= 4) {
        uint32_t n;
        memcpy(&n, L->buf[w] + at, 4);
        if (L->len[w] - at - 4 < n)
            break;
        if (take_result(c, w, L->buf[w] + at + 4, n) != 0)
            return -1;
        at += 4 + n;
    }
    memmove(L->buf[w], L->buf[w] + at, L->len[w] - at);
    L->len[w] -= at;
    return 0;
}

/* Worker w died (or spoke nonsense): its case is recorded as failed, the
 * others it held go to the rest, and a new worker takes its place while
 * cases remain.  0, or -1 when no process can be started. */
static int replace_worker(Coord *c, int w)
{
    Local *L = c->ctx;
    char why[256];
    kill(L->pid[w], SIGKILL);
    reap(c, w, why, sizeof why);
    worker_lost(c, w, why);
    if (!have_next(c) || interrupted)
        return 0;
    if (spawn(c, w) != 0) {
        fprintf(stderr, "flange: error: cannot start a worker process: %s\n", strerror(errno));
        return -1;
    }
    return 0;
}

static int run_local(Coord *c, int jobs)
{
    Local L = { 0 };
    c->n_workers = jobs;
    c->ctx = &L;
    c->send = local_send;
    L.pid = malloc((size_t)jobs * sizeof *L.pid);
    L.to = malloc((size_t)jobs * sizeof *L.to);
    L.from = malloc((size_t)jobs * sizeof *L.from);
    L.buf = calloc((size_t)jobs, sizeof *L.buf);
    L.len = calloc((size_t)jobs, sizeof *L.len);
    L.cap = calloc((size_t)jobs, sizeof *L.cap);
    struct pollfd *pf = malloc((size_t)jobs * sizeof *pf);
    int rc = L.pid && L.to && L.from && L.buf && L.len && L.cap && pf ? 0 : -1;
    for (int w = 0; rc == 0 && w < jobs; w++)
        L.pid[w] = -1;
    for (int w = 0; rc == 0 && w < jobs; w++)
        if (spawn(c, w) != 0) {
            fprintf(stderr, "flange: error: cannot start a worker process: %s\n", strerror(errno));
            rc = -1;
        }
    char why[256];
    while (rc == 0 && !interrupted && c->n_run < c->n_todo && !c->write_failed) {
        for (int w = 0; w < jobs && rc == 0; w++)
            if (L.pid[w] > 0 && fill(c, w) != 0)
                rc = replace_worker(c, w);
        int np = 0;
        for (int w = 0; w < jobs; w++)
            if (L.pid[w] > 0)
                pf[np++] = (struct pollfd){ .fd = L.from[w], .events = POLLIN };
        int pr = np ? poll(pf, (nfds_t)np, 100) : 0;
        if (pr < 0 && errno != EINTR)
            rc = -1;
        for (int w = 0, i = 0; pr > 0 && w < jobs && rc == 0; w++) {
            if (L.pid[w] <= 0)
                continue;
            if (pf[i++].revents && drain(c, w) != 0)
                rc = replace_worker(c, w);
        }
        tick(c);
    }
    /* stop every worker, then write while they end */
    for (int w = 0; L.pid && w < jobs; w++)
        if (L.pid[w] > 0) {
            if (interrupted || rc != 0 || c->write_failed)
                kill(L.pid[w], SIGTERM);
            char *stop;
            size_t len = sw_case_pack(-1, NULL, 0, &stop);
            if (len)
                send_frame(L.to[w], stop, len);
            free(stop);
        }
    write_table(c);
    for (int w = 0; L.pid && w < jobs; w++)
        if (L.pid[w] > 0)
            reap(c, w, why, sizeof why);
    for (int w = 0; L.buf && w < jobs; w++)
        free(L.buf[w]);
    free(L.pid);
    free(L.to);
    free(L.from);
    free(L.buf);
    free(L.len);
    free(L.cap);
    free(pf);
    return rc;
}

/*---- MPI ranks ----*/

static int mpi_send(Coord *c, int w, const char *buf, size_t len)
{
    return sw_mpi_send(w + 1, buf, len);
}

static void stop_ranks(int size)
{
    char *stop;
    size_t len = sw_case_pack(-1, NULL, 0, &stop);
    for (int r = 1; len && r < size; r++)
        sw_mpi_send(r, stop, len);
    free(stop);
}

/* Rank 0: cases to ranks 1 .. size-1, results into the table. */
static int run_mpi_root(Coord *c, int size)
{
    c->n_workers = size - 1;
    c->send = mpi_send;
    int rc = 0;
    for (int w = 0; w < c->n_workers && rc == 0; w++)
        rc = fill(c, w);
    while (rc == 0 && c->n_run < c->n_todo && !c->write_failed) {
        int from;
        char *buf;
        size_t len;
        if (sw_mpi_recv(&from, &buf, &len) != 0 || from < 1 || from >= size) {
            rc = -1;
            break;
        }
        if (take_result(c, from - 1, buf, len) != 0)
            rc = -1;
        free(buf);
        if (rc == 0)
            rc = fill(c, from - 1);
    }
    stop_ranks(size);
    return rc;
}

/* Ranks 1 ..: run what rank 0 sends until it says stop. */
static void run_mpi_worker(const Sweep *sw)
{
    for (;;) {
        int from;
        char *buf, *res;
        size_t len, rlen;
        if (sw_mpi_recv(&from, &buf, &len) != 0)
            return;
        int rc = serve(sw, buf, len, &res, &rlen);
        free(buf);
        if (rc != 0)
            return;
        rc = sw_mpi_send(0, res, rlen);
        free(res);
        if (rc != 0)
            return;
    }
}

/*---- the command ----*/

static int cores(void)
{
    cpu_set_t cs;
    if (sched_getaffinity(0, sizeof cs, &cs) == 0 && CPU_COUNT(&cs) > 0)
        return CPU_COUNT(&cs);
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)n : 1;
}

/* DIR/sweep.json (or sweep.I.json): written for a new sweep, compared for
 * --resume.  0 or -1 after reporting. */
static int definition_file(const Coord *c, int resume, DiagList *d)
{
    char path[4096], err[1024];
    const Sweep *sw = c->sw;
    if (sw->shard_n > 1)
        snprintf(path, sizeof path, "%s/sweep.%d.json", sw->dir, sw->shard_i);
    else
        snprintf(path, sizeof path, "%s/sweep.json", sw->dir);
    char *meta = sw_meta_json(sw);
    if (!meta) {
        diag_err(d, path, 0, 0, "out of memory");
        return -1;
    }
    int rc = 0;
    FILE *f = resume ? fopen(path, "r") : NULL;
    if (resume && !f && access(c->path, F_OK) == 0) {
        /* a table without its definition: its --set, --stop or measures
         * cannot be compared, so its rows cannot be trusted */
        diag_err(d, path, 0, 0, "--resume: missing, so %s cannot be told to be this sweep's", c->path);
        diag_hint(d, "run without --resume to start afresh");
        rc = -1;
    } else if (f) {
        char *old = NULL;
        size_t cap = 0;
        ssize_t n = getdelim(&old, &cap, 0, f);
        fclose(f);
        if (n < 0 || strcmp(old, meta) != 0) {
            diag_err(d, path, 0, 0, "--resume: this file defines a different sweep (model, --set, "
                     "--vary, --measure, --samples, --seed, --stop or --shard differ)");
            diag_hint(d, "resume with the options of the first run, or use another -o DIR");
            rc = -1;
        }
        free(old);
    } else if (write_atomic(path, meta, strlen(meta), err, sizeof err) != 0) {
        rep_report(d, 0, err);
        rc = -1;
    }
    free(meta);
    return rc;
}

static void summary(const Coord *c, const Opts *o, int workers, int mpi, double wall,
                    const char *png_why, int png)
{
    const SwTable *t = &c->table;
    if (c->n_warned > MAX_SHOWN)
        fprintf(stderr, "flange: %ld more cases failed or warned (see %s)\n", c->n_warned - MAX_SHOWN,
                c->path);
    if (o->quiet)
        return;
    long kept = t->n_done - c->n_run;
    printf("%s: %ld case%s, %ld ok, %ld failed, in %.1f ms with %d %s%s (simulating %.1f ms)",
           c->sw->name, t->n_done, t->n_done == 1 ? "" : "s", t->n_done - t->n_failed, t->n_failed,
           1e3 * wall, workers, mpi ? "rank" : "worker", workers == 1 ? "" : "s", c->sim_ms);
    if (kept > 0)
        printf("; %ld kept from before", kept);
    printf("\n  results in %s%s%s%s\n", c->path, png ? " and sweep.png" : "",
           png_why ? "; no picture: " : "", png_why ? png_why : "");
}

static void free_opts(Opts *o)
{
    Sweep *sw = &o->sw;
    for (int j = 0; j < sw->n_vary; j++)
        sw_vary_free(&sw->vary[j]);
    free(sw->vary);
    for (int i = 0; i < sw->n_meas; i++)
        sw_meas_free(&sw->meas[i]);
    free(sw->meas);
    free(sw->name);
}

/* Everything before the cases run, identical on every rank.  0, 1 or 2. */
static int prepare(Opts *o, int loud)
{
    Sweep *sw = &o->sw;
    char *msgs = NULL;
    Model *base = compile_with(sw, sw->set, sw->n_set, &msgs);
    if (loud && msgs)
        fputs(msgs, stderr);
    free(msgs);
    if (!base) {
        if (loud)
            fprintf(stderr, "flange: %s: the model does not compile with the --set options alone\n",
                    sw->model);
        return 1;
    }
    sw->name = strdup(base->name);
    char *text = NULL;
    size_t len = 0;
    FILE *mf = loud ? NULL : open_memstream(&text, &len);
    DiagList d = { .out = mf };
    int rc = make_cases(o, base, &d);
    if (mf)
        fclose(mf);
    free(text);
    model_free(base);
    if (rc == 2 && loud)
        fprintf(stderr, "  see `flange sweep --help`\n");
    if (!sw->dir) {
        static char dir[4096];
        snprintf(dir, sizeof dir, "out/%s-sweep", sw->name ? sw->name : "model");
        sw->dir = dir;
    }
    return rc;
}

/* Rank 0 or the only process: the table, the cases, the picture. */
static int coordinate(Opts *o, int mpi, int size, double t_cmd)
{
    Sweep *sw = &o->sw;
    Coord c = { .sw = sw, .quiet = o->quiet, .n_written = -1 };
    DiagList d = { 0 };
    int rc = 0;
    if (sw->shard_n > 1)
        snprintf(c.path, sizeof c.path, "%s/sweep.%d.csv", sw->dir, sw->shard_i);
    else
        snprintf(c.path, sizeof c.path, "%s/sweep.csv", sw->dir);
    if (!o->resume) {
        /* an earlier sweep's table and picture go first: no moment shows
         * them beside this sweep's definition */
        char png[4096];
        snprintf(png, sizeof png, "%s/sweep.png", sw->dir);
        if ((unlink(c.path) != 0 && errno != ENOENT) ||
            (sw->shard_n <= 1 && unlink(png) != 0 && errno != ENOENT)) {
            diag_err(&d, sw->dir, 0, 0, "cannot remove the earlier sweep's results: %s", strerror(errno));
            return 1;
        }
    }
    if (sw_table_init(&c.table, sw) != 0 || definition_file(&c, o->resume, &d) != 0) {
        if (mpi)
            stop_ranks(size);
        sw_table_free(&c.table);
        return 1;
    }
    char err[2048];
    int found = 0;
    if (o->resume && sw_table_load(&c.table, sw, c.path, &found, err, sizeof err) != 0) {
        rep_report(&d, 0, err);
        diag_hint(&d, "--resume needs the table of the same sweep; without --resume it is replaced");
        if (mpi)
            stop_ranks(size);
        sw_table_free(&c.table);
        return 1;
    }
    c.todo = malloc(((size_t)sw->n_cases + 1) * sizeof *c.todo);
    c.again = malloc(((size_t)sw->n_cases + 1) * sizeof *c.again);
    int workers = mpi ? size - 1 : o->jobs ? o->jobs : cores();
    c.queue = calloc((size_t)workers + 1, sizeof *c.queue);
    c.n_queue = calloc((size_t)workers + 1, sizeof *c.n_queue);
    if (!c.todo || !c.again || !c.queue || !c.n_queue) {
        fprintf(stderr, "flange: error: out of memory\n");
        rc = 1;
    }
    for (long k = 0; rc == 0 && k < sw->n_cases; k++)
        if (sw_in_shard(sw, k)) {
            c.n_total++;
            if (!c.table.row[k])
                c.todo[c.n_todo++] = k;
        }
    if (!mpi && workers > c.n_todo)
        workers = c.n_todo > 0 ? (int)c.n_todo : 1;
    c.progress = !o->quiet && isatty(2);
    c.t_start = c.last_write = now_s();
    /* local workers: an interrupted sweep stops them and keeps its table;
     * under mpirun the launcher's signal ends every rank */
    struct sigaction sa = { .sa_handler = on_signal }, ign = { .sa_handler = SIG_IGN };
    struct sigaction old_int, old_term, old_pipe;
    if (!mpi) {
        sigaction(SIGINT, &sa, &old_int);
        sigaction(SIGTERM, &sa, &old_term);
        sigaction(SIGPIPE, &ign, &old_pipe);      /* a dead worker is an error, not our end */
    }
    if (rc == 0) {
        if (o->resume && found)
            c.n_written = c.table.n_done;  /* the file holds the kept rows */
        if (c.n_todo > 0)
            rc = mpi ? run_mpi_root(&c, size) : run_local(&c, workers);
        else if (mpi)
            stop_ranks(size);
        write_table(&c);
    }
    clear_progress(&c);
    if (!mpi) {
        sigaction(SIGINT, &old_int, NULL);
        sigaction(SIGTERM, &old_term, NULL);
        sigaction(SIGPIPE, &old_pipe, NULL);
    }
    if (rc != 0 && !interrupted)
        fprintf(stderr, "flange: error: the workers stopped answering; %ld of %ld cases done\n",
                c.table.n_done, c.n_total);
    const char *why = NULL;
    int png = 0, done = c.n_run == c.n_todo;
    if (interrupted) {
        fprintf(stderr, "flange: interrupted: %ld of %ld cases are in %s; `--resume` runs the rest\n",
                c.table.n_done, c.n_total, c.path);
        rc = 1;
    } else if (rc == 0 && !c.write_failed && done && sw->shard_n <= 1 && !o->no_png) {
        char path[4096], *meta = sw_meta_json(sw);
        snprintf(path, sizeof path, "%s/sweep.png", sw->dir);
        if (!meta || sw_picture(meta, &c.table, path, &why, &d) != 0)
            rc = 1;
        png = rc == 0 && !why;
        free(meta);
    }
    if (!interrupted && !c.write_failed)
        summary(&c, o, workers, mpi, now_s() - t_cmd, why, png);
    if (rc == 0 && (c.write_failed || c.table.n_failed))
        rc = 1;
    free(c.todo);
    free(c.again);
    free(c.queue);
    free(c.n_queue);
    sw_table_free(&c.table);
    return rc ? 1 : 0;
}

int cmd_sweep(int argc, char **argv)
{
    double t_cmd = now_s();
    Opts o;
    memset(&o, 0, sizeof o);
    int rc = parse_opts(argc, argv, &o);
    if (rc) {
        free_opts(&o);
        return rc == 1 ? 0 : rc;
    }
    if (o.merge) {
        free_opts(&o);
        return sw_merge(o.merge, o.no_png, o.quiet);
    }
    int rank = 0, size = 1;
    int mpi = sw_mpi_start(&rank, &size);
    if (mpi && (o.jobs_given)) {
        if (rank == 0)
            usage("-j does not apply under mpirun (%s): each rank runs one case at a time", "ranks run cases");
        sw_mpi_stop();
        free_opts(&o);
        return 2;
    }
    rc = prepare(&o, rank == 0);
    if (mpi)
        rc = sw_mpi_max(rc);                  /* one rank failing stops them all */
    if (rc == 0) {
        if (rank == 0)
            rc = coordinate(&o, mpi, size, t_cmd);
        else
            run_mpi_worker(&o.sw);
    }
    sw_mpi_stop();
    free_opts(&o);
    return rc;
}
