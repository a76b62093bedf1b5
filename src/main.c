/* main.c: the command line.  Only argument handling and the order of the
 * stages; everything else lives in the engine.
 *   flange run MODEL [options]     simulate, write CSV and PNG per scope
 *   flange check MODEL             validate without running
 *   flange set MODEL A=EXPR...     rewrite parameters in the file
 *   flange blocks [NAME]           the block library
 *   flange measure CSV TRACE OPT   data cursors on a result
 *   flange holds DIR               held traces
 *   flange sweep MODEL [options]   many runs: parameter sweeps, Monte Carlo
 * Exit codes: 0 success, 1 model or run error, 2 usage error.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dgm.h"
#include "holds.h"
#include "measure.h"
#include "model.h"
#include "output.h"
#include "registry.h"
#include "sweep.h"

#define FLANGE_VERSION "0.1.0"

static const char usage_main[] =
    "usage: flange COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  run MODEL      simulate a diagram; write each scope as CSV and PNG\n"
    "  check MODEL    read and compile a diagram without running it\n"
    "  set MODEL A=E  change parameters or variables in a diagram file\n"
    "  blocks [NAME]  list the block library, or describe one block\n"
    "  measure CSV TRACE OPTION   read values off a result (cursors, period, FFT)\n"
    "  holds DIR      list or remove held traces in an output folder\n"
    "  sweep MODEL    run a model for many parameter values (grids, random cases)\n"
    "\n"
    "`flange COMMAND --help` describes each command; `flange --version`.\n";

static const char usage_run[] =
    "usage: flange run MODEL [options]\n"
    "\n"
    "Simulates MODEL and writes, for each Scope, DIR/<scope path>.csv and .png\n"
    "(a scope inside a subsystem: the '/' of its path written as '.').\n"
    "Prints the final value of every trace.\n"
    "\n"
    "options:\n"
    "  -o, --out DIR        output folder (default out/<model name>)\n"
    "  --set NAME=EXPR      override a model variable\n"
    "  --set BLOCK.PARAM=EXPR  override a block parameter (path 'Sub/Block.param')\n"
    "  --stop T             stop time in seconds (default: the file's)\n"
    "  --reltol R, --abstol A, --max-step H\n"
    "                       integration settings, overriding the file's (reltol:\n"
    "                       the accuracy of the traces against their range)\n"
    "  --no-png             write CSV only\n"
    "  --hold LABEL         keep this run's traces in DIR under LABEL; later\n"
    "                       pictures in DIR draw every held run beside the current\n"
    "  --size WxH           picture size in pixels (default 1200 wide, 300 per plot)\n"
    "  --from T0, --to T1   time window of the pictures\n"
    "  --cursor T           a data cursor (up to two): values printed and drawn\n"
    "  --max-rows N         at most N rows per scope in the CSV, held set and picture:\n"
    "                       the run cut into equal time buckets, and of each its\n"
    "                       first and last row and where each trace is smallest and\n"
    "                       largest (needs 2 per trace + 2); the recording is whole\n"
    "  -q, --quiet          print nothing but errors\n"
    "\n"
    "A Scope's \"sample_time\" (seconds) writes its rows at the multiples of that\n"
    "interval instead of at every step, interpolated between the recorded steps.\n"
    "The files of a run are written as a set: DIR is locked while they are written\n"
    "(a second run into DIR waits), and they replace the earlier ones all together\n"
    "or not at all; an interrupted run leaves no temporaries behind.\n";

static const char usage_check[] =
    "usage: flange check MODEL [--set NAME=EXPR]...\n"
    "\n"
    "Reads, evaluates and compiles MODEL (parameters, connections, widths,\n"
    "networks, sorting) without simulating. Exit code 0 if it is valid.\n";

static const char usage_set[] =
    "usage: flange set MODEL [--force] ASSIGNMENT...\n"
    "\n"
    "Rewrites MODEL in place, changing only the values concerned:\n"
    "  BLOCK.PARAM=EXPR       a block parameter ('Sub/Block.param' inside subsystems)\n"
    "  NAME=EXPR              a model variable (kept under \"variables\")\n"
    "The edited model is checked as `flange check` does; an edit that leaves it\n"
    "with errors it did not have is refused, and on any error the file is left\n"
    "as it was.  The edit replaces the file (a new file under the same name, with\n"
    "the same mode and owner): other hard links keep the old contents.  Two\n"
    "`flange set` on one file take turns (a lock on the file).\n"
    "  --force                also edit a read-only file\n";

static const char usage_blocks[] =
    "usage: flange blocks [NAME]\n"
    "\n"
    "Without NAME, lists every block type by family. With NAME, prints its\n"
    "ports and parameters with units, defaults and ranges.\n";

static int is_help(const char *a) { return strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0; }

static int usage_error(const char *usage, const char *fmt, const char *arg)
{
    fprintf(stderr, "flange: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n\n%s", usage);
    return 2;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int parse_num(const char *s, double *v)
{
    char *end;
    *v = strtod(s, &end);
    return *s && !*end && *v == *v;
}

/*---- run / check ----*/

typedef struct RunArgs {
    const char *model, *out, *hold;
    SetArg set[256];
    int n_set;
    double stop, t0, t1, reltol, abstol, max_step;
    int png, quiet, width, height, n_cursors;
    double cursor[2];
    long max_rows;
} RunArgs;

static int parse_run(int argc, char **argv, RunArgs *a, const char *usage, int full)
{
    memset(a, 0, sizeof *a);
    a->stop = a->t0 = a->t1 = NAN;
    a->png = 1;
    for (int i = 0; i < argc; i++) {
        const char *s = argv[i];
        int more = i + 1 < argc;
        if (is_help(s)) {
            fputs(usage, stdout);
            return 1;
        } else if (strcmp(s, "--set") == 0 && more) {
            char *eq = strchr(argv[++i], '=');
            if (!eq || eq == argv[i])
                return usage_error(usage, "--set needs NAME=EXPR, got '%s'", argv[i]);
            if (a->n_set == 256)
                return usage_error(usage, "too many --set options (%s)", "256 at most");
            *eq = 0;
            a->set[a->n_set++] = (SetArg){ argv[i], eq + 1 };
        } else if (full && (strcmp(s, "-o") == 0 || strcmp(s, "--out") == 0) && more) {
            if (!*(a->out = argv[++i]))
                return usage_error(usage, "%s needs a folder, got an empty name", s);
        } else if (full && strcmp(s, "--stop") == 0 && more) {
            if (!parse_num(argv[++i], &a->stop) || !(a->stop > 0) || !(a->stop <= DGM_MAX_TIME))
                return usage_error(usage, "--stop needs a positive time in seconds (at most 1e15), got '%s'",
                                   argv[i]);
        } else if (full && strcmp(s, "--reltol") == 0 && more) {
            if (!parse_num(argv[++i], &a->reltol) || !(a->reltol > 0 && a->reltol < 1))
                return usage_error(usage, "--reltol needs a number between 0 and 1, got '%s'", argv[i]);
        } else if (full && strcmp(s, "--abstol") == 0 && more) {
            if (!parse_num(argv[++i], &a->abstol) || !(a->abstol > 0) || !isfinite(a->abstol))
                return usage_error(usage, "--abstol needs a positive number, got '%s'", argv[i]);
        } else if (full && strcmp(s, "--max-step") == 0 && more) {
            if (!parse_num(argv[++i], &a->max_step) || !(a->max_step > 0) || !isfinite(a->max_step))
                return usage_error(usage, "--max-step needs a positive time in seconds, got '%s'", argv[i]);
        } else if (full && strcmp(s, "--no-png") == 0)
            a->png = 0;
        else if (full && strcmp(s, "--hold") == 0 && more) {
            a->hold = argv[++i];
            if (!*a->hold || strchr(a->hold, '/'))
                return usage_error(usage, "--hold needs a label without '/', got '%s'", a->hold);
        } else if (full && strcmp(s, "--size") == 0 && more) {
            if (sscanf(argv[++i], "%dx%d", &a->width, &a->height) != 2 || a->width < 200 || a->height < 100 ||
                a->width > 10000 || a->height > 10000)
                return usage_error(usage, "--size needs WxH in pixels (200x100 to 10000x10000), got '%s'", argv[i]);
        } else if (full && strcmp(s, "--from") == 0 && more) {
            if (!parse_num(argv[++i], &a->t0))
                return usage_error(usage, "--from needs a time, got '%s'", argv[i]);
        } else if (full && strcmp(s, "--to") == 0 && more) {
            if (!parse_num(argv[++i], &a->t1))
                return usage_error(usage, "--to needs a time, got '%s'", argv[i]);
        } else if (full && strcmp(s, "--cursor") == 0 && more) {
            if (a->n_cursors == 2)
                return usage_error(usage, "at most two cursors (%s)", argv[i + 1]);
            if (!parse_num(argv[++i], &a->cursor[a->n_cursors++]))
                return usage_error(usage, "--cursor needs a time, got '%s'", argv[i]);
        } else if (full && strcmp(s, "--max-rows") == 0 && more) {
            char *end;
            a->max_rows = strtol(argv[++i], &end, 10);
            if (!*argv[i] || *end || a->max_rows < 4 || a->max_rows > 1000000000L)
                return usage_error(usage, "--max-rows needs a whole number of rows, 4 or more, got "
                                   "'%s'", argv[i]);
        } else if (full && (strcmp(s, "-q") == 0 || strcmp(s, "--quiet") == 0))
            a->quiet = 1;
        else if (s[0] == '-' && s[1]) {
            static const char *const valued[] = { "--set", "-o", "--out", "--stop", "--hold", "--size",
                                                  "--from", "--to", "--cursor", "--reltol", "--abstol",
                                                  "--max-step", "--max-rows" };
            for (int k = 0; k < (int)(sizeof valued / sizeof *valued); k++)
                if (strcmp(s, valued[k]) == 0 && !more && (full || k == 0))
                    return usage_error(usage, "option '%s' needs a value", s);
            return usage_error(usage, "unknown option '%s'", s);
        }
        else if (!a->model && !*s)
            return usage_error(usage, "%s", "the model path is empty");
        else if (!a->model)
            a->model = s;
        else
            return usage_error(usage, "unexpected argument '%s'", s);
    }
    if (!a->model)
        return usage_error(usage, "%s", "no model given");
    if (a->t0 == a->t0 && a->t1 == a->t1 && !(a->t1 > a->t0))
        return usage_error(usage, "--to must be after --from (%s)", "check the window");
    return 0;
}

static Model *load(const RunArgs *a, DiagList *d)
{
    Diagram *dg = dgm_read(a->model, d);
    if (!dg)
        return NULL;
    Model *m = model_compile(dg, a->set, a->n_set, d);
    if (!m)
        return NULL;   /* model_compile freed the diagram with the model */
    return m;
}

static void print_finals(const Model *m)
{
    size_t w = 0;
    for (int s = 0; s < m->n_scope; s++)
        for (int c = 0; c < m->scope[s].n_cols; c++)
            if (strlen(m->scope[s].col[c]) > w)
                w = strlen(m->scope[s].col[c]);
    for (int s = 0; s < m->n_scope; s++) {
        const ScopeRec *r = &m->scope[s];
        printf("%s (final values at t = %g s)\n", r->path, r->n ? r->t[r->n - 1] : NAN);
        for (int c = 0; c < r->n_cols; c++)
            printf("  %-*s  %.6g\n", (int)w, r->col[c], r->n ? r->y[(r->n - 1) * (size_t)r->n_cols + (size_t)c] : NAN);
    }
}

static int cmd_run(int argc, char **argv, int check_only)
{
    RunArgs a;
    int pr = parse_run(argc, argv, &a, check_only ? usage_check : usage_run, !check_only);
    if (pr)
        return pr == 1 ? 0 : pr;
    DiagList d = { 0 };
    d.quiet_warn = a.quiet;
    double t_start = now_s();
    Model *m = load(&a, &d);
    if (!m) {
        fprintf(stderr, "flange: %s: %d error%s\n", a.model, d.n_err, d.n_err == 1 ? "" : "s");
        return 1;
    }
    if (check_only) {
        int nx = m->nx, nb = m->n_blk;
        printf("%s: ok (%d blocks, %d states, %d networks%s)\n", a.model, nb, nx, m->n_net,
               d.n_warn ? ", see warnings" : "");
        model_free(m);
        return 0;
    }
    char dir[4096];
    if (a.out)
        snprintf(dir, sizeof dir, "%s", a.out);
    else {
        char name[256];
        dgm_safe_name(m->name, name, sizeof name);
        snprintf(dir, sizeof dir, "out/%s", name);
    }
    OutOpts oo = { .png = a.png, .hold = a.hold, .width = a.width, .height = a.height,
                   .t0 = a.t0, .t1 = a.t1, .n_cursors = a.n_cursors,
                   .cursor = { a.cursor[0], a.cursor[1] }, .max_rows = a.max_rows,
                   .quiet = a.quiet };
    if (!isnan(a.stop))
        m->sim.stop = a.stop;
    /* whatever can fail in the writing fails now, before the simulation */
    int rc = out_prepare(m, dir, &oo, &d);
    SimOpts so = { .stop = a.stop, .reltol = a.reltol, .abstol = a.abstol, .max_step = a.max_step,
                   .progress = !a.quiet };
    if (rc == 0)
        rc = sim_run(m, &so);
    double t_sim = now_s();
    if (rc == 0) {
        rc = out_write(m->scope, m->n_scope, dir, &oo, &d);
        if (rc == 0 && !a.quiet) {
            print_finals(m);
            printf("%s: %g s simulated in %.1f ms: %ld steps, %ld events, %ld topologies; results in %s/\n",
                   m->name, m->t, 1e3 * (t_sim - t_start), m->n_steps, m->n_events, m->n_topologies, dir);
        }
    }
    model_free(m);
    if (rc != 0) {
        fprintf(stderr, "flange: %s: run failed\n", a.model);
        return 1;
    }
    return 0;
}

/*---- set ----*/

static int cmd_set(int argc, char **argv)
{
    const char *model = NULL;
    char **assign = argv;               /* the assignments, gathered in place */
    int force = 0, n = 0;
    for (int i = 0; i < argc; i++) {
        if (is_help(argv[i])) {
            fputs(usage_set, stdout);
            return 0;
        }
        if (strcmp(argv[i], "--force") == 0) {
            force = 1;
        } else if (!model) {
            if (!*(model = argv[i]))
                return usage_error(usage_set, "%s", "the model path is empty");
        } else {
            const char *eq = strchr(argv[i], '=');
            if (!eq || eq == argv[i] || !eq[1])
                return usage_error(usage_set, "an assignment is NAME=EXPR or BLOCK.PARAM=EXPR, got '%s'", argv[i]);
            assign[n++] = argv[i];
        }
    }
    if (!model || !n)
        return usage_error(usage_set, "%s", model ? "no assignment given" : "no model given");
    DiagList d = { 0 };
    return dgm_set(model, n, assign, force, &d) == 0 ? 0 : 1;
}

/*---- blocks ----*/

static const char *dom_name(Domain d)
{
    static const char *const n[] = { "signal", "electrical", "rotational", "translational" };
    return d < DOM_N ? n[d] : "?";
}

static const char *kind_name(const ParamSpec *p)
{
    switch (p->kind) {
    case PK_EXPR: return p->shape == PS_SCALAR ? "scalar" : p->shape == PS_VECTOR ? "vector" : "matrix";
    case PK_BOOL: return "bool";
    case PK_STRING: return "string";
    case PK_CHOICE: return "choice";
    case PK_STRLIST: return "strings";
    case PK_STRLIST2: return "lists";
    }
    return "?";
}

static int cmd_blocks(int argc, char **argv)
{
    if (argc >= 1 && is_help(argv[0])) {
        fputs(usage_blocks, stdout);
        return 0;
    }
    const BlockType *all[REG_MAX];
    int n = reg_list(all, REG_MAX);
    if (n > REG_MAX)
        n = REG_MAX;
    if (argc == 0) {
        const char *fam = "";
        for (int k = 0; k < n; k++) {
            if (strcmp(all[k]->family, fam) != 0) {
                fam = all[k]->family;
                printf("%s%s:\n", k ? "\n" : "", fam);
            }
            printf("  %-26s %s\n", all[k]->name, all[k]->help ? all[k]->help : "");
        }
        return 0;
    }
    if (argc > 1)
        return usage_error(usage_blocks, "unexpected argument '%s'", argv[1]);
    const BlockType *t = reg_find(argv[0]);
    if (!t) {
        const char *near = reg_suggest(argv[0]);
        fprintf(stderr, "flange: no block type '%s'%s%s%s\n", argv[0], DIAG_DYM(near));
        fprintf(stderr, "  hint: `flange blocks` lists them all\n");
        return 1;
    }
    printf("%s (%s): %s\n", t->name, t->family, t->help ? t->help : "");
    if (t->n_in || t->n_out) {
        printf("\nsignal ports:\n");
        for (int k = 0; k < t->n_in; k++)
            printf("  in   %-10s width %s\n", t->in[k].name, t->in[k].width ? "fixed" : "inherited");
        for (int k = 0; k < t->n_out; k++)
            printf("  out  %-10s width %s\n", t->out[k].name, t->out[k].width ? "fixed" : "inherited");
    }
    if (t->n_phys) {
        printf("\nphysical ports:\n");
        for (int k = 0; k < t->n_phys; k++)
            printf("  %-10s %s\n", t->phys[k].name, dom_name(t->phys[k].dom));
    }
    if (t->conventions) {
        printf("\nconventions:\n");
        for (const char *l = t->conventions; *l;) {
            size_t len = strcspn(l, "\n");
            printf("  %.*s\n", (int)len, l);
            l += len + (l[len] == '\n');
        }
    }
    if (t->n_params) {
        printf("\nparameters:\n");
        printf("  %-12s %-8s %-14s %-12s %-16s %s\n", "name", "kind", "default", "unit", "range", "meaning");
        for (int k = 0; k < t->n_params; k++) {
            const ParamSpec *p = &t->params[k];
            char range[64] = "";
            if (p->lo == p->lo && p->hi == p->hi)
                snprintf(range, sizeof range, "[%g, %g]", p->lo, p->hi);
            else if (p->lo == p->lo)
                snprintf(range, sizeof range, ">= %g", p->lo);
            else if (p->hi == p->hi)
                snprintf(range, sizeof range, "<= %g", p->hi);
            else if (p->kind == PK_CHOICE)
                snprintf(range, sizeof range, "%s", p->choices);
            printf("  %-12s %-8s %-14s %-12s %-16s %s\n", p->name, kind_name(p), p->deflt ? p->deflt : "(required)",
                   p->unit && *p->unit ? p->unit : "-", range, p->help ? p->help : "");
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fputs(usage_main, stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (is_help(cmd) || strcmp(cmd, "help") == 0) {
        fputs(usage_main, stdout);
        return 0;
    }
    if (strcmp(cmd, "--version") == 0 || strcmp(cmd, "version") == 0) {
        printf("flange %s\n", FLANGE_VERSION);
        return 0;
    }
    if (strcmp(cmd, "run") == 0)
        return cmd_run(argc - 2, argv + 2, 0);
    if (strcmp(cmd, "check") == 0)
        return cmd_run(argc - 2, argv + 2, 1);
    if (strcmp(cmd, "set") == 0)
        return cmd_set(argc - 2, argv + 2);
    if (strcmp(cmd, "blocks") == 0)
        return cmd_blocks(argc - 2, argv + 2);
    if (strcmp(cmd, "measure") == 0)
        return cmd_measure(argc - 2, argv + 2);
    if (strcmp(cmd, "holds") == 0)
        return cmd_holds(argc - 2, argv + 2);
    if (strcmp(cmd, "sweep") == 0)
        return cmd_sweep(argc - 2, argv + 2);
    static const char *const cmds[] = { "run", "check", "set", "blocks", "measure", "holds", "sweep",
                                        "help" };
    const char *near = diag_nearest(cmd, cmds, (int)(sizeof cmds / sizeof *cmds));
    fprintf(stderr, "flange: unknown command '%s'%s%s%s\n\n%s", cmd, DIAG_DYM(near), usage_main);
    return 2;
}
