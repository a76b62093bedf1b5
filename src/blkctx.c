/* blkctx.c: the accessors of blocks/block.h, over the engine's BlockCtx
 * (src/model.h).  Physical-network builders (nb_*) and blk_probe_rate live in
 * net.c, next to the data they fill.
 * SPDX-License-Identifier: MIT */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "net.h"

/*---- parameters ----*/

double blk_p(const BlockCtx *c, int idx)
{
    const ExVal *v = &c->p[idx].v;
    return v->rows * v->cols > 0 ? v->v[0] : NAN;
}

const double *blk_pv(const BlockCtx *c, int idx, int *n)
{
    const ExVal *v = &c->p[idx].v;
    if (n)
        *n = v->rows * v->cols;
    return v->v;
}

void blk_pdims(const BlockCtx *c, int idx, int *rows, int *cols)
{
    *rows = c->p[idx].v.rows;
    *cols = c->p[idx].v.cols;
}

int blk_pbool(const BlockCtx *c, int idx)
{
    double x = blk_p(c, idx);
    return x == x && x != 0;
}

const char *blk_ps(const BlockCtx *c, int idx) { return c->p[idx].s; }
int blk_pchoice(const BlockCtx *c, int idx) { return c->p[idx].choice; }
int blk_pgiven(const BlockCtx *c, int idx) { return c->p[idx].given; }

const char *const *blk_plist(const BlockCtx *c, int idx, int *n)
{
    *n = c->p[idx].n_list;
    return (const char *const *)c->p[idx].list;
}

const char *const *blk_plist2(const BlockCtx *c, int idx, int k, int *n)
{
    const PVal *p = &c->p[idx];
    if (k < 0 || k >= p->n_list || !p->list2 || !p->list2[k]) {
        *n = 0;
        return NULL;
    }
    *n = p->n2[k];
    return (const char *const *)p->list2[k];
}

/*---- identity and diagnostics ----*/

const char *blk_name(const BlockCtx *c) { return c->path; }
char *blk_path(const BlockCtx *c, const char *name) { return dgm_path_rel(c->file, name); }

/* "file:line:col: error: block 'P' (blocks[3]): <msg>" — at run time with the
 * time.  The position is `at` when given, else the parameter's or the block's. */
static void report(BlockCtx *c, int warn, int idx, const DgLoc *at, const char *fmt, va_list ap)
{
    char msg[1024];
    vsnprintf(msg, sizeof msg, fmt, ap);
    DgLoc loc = at ? *at : idx >= 0 && c->p[idx].loc.line ? c->p[idx].loc : c->loc;
    char where[256] = "";
    if (c->m->t == c->m->t && c->m->n_steps + c->m->n_events > 0)
        snprintf(where, sizeof where, " at t = %.9g s", c->m->t);
    char par[128] = "";
    if (idx >= 0)
        snprintf(par, sizeof par, " parameter '%s':", c->type->params[idx].name);
    if (warn)
        diag_warn(c->m->diag, c->file, loc.line, loc.col, "block '%s' (blocks[%d])%s:%s %s",
                  c->path, c->index, where, par, msg);
    else
        diag_err(c->m->diag, c->file, loc.line, loc.col, "block '%s' (blocks[%d])%s:%s %s",
                 c->path, c->index, where, par, msg);
}

int blk_error(BlockCtx *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(c, 0, -1, NULL, fmt, ap);
    va_end(ap);
    c->m->failed = 1;
    return -1;
}

int blk_perror(BlockCtx *c, int idx, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(c, 0, idx, NULL, fmt, ap);
    va_end(ap);
    c->m->failed = 1;
    return -1;
}

void blk_warn(BlockCtx *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(c, 1, -1, NULL, fmt, ap);
    va_end(ap);
}

static int perror_at(BlockCtx *c, int idx, DgLoc at, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int perror_at(BlockCtx *c, int idx, DgLoc at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(c, 0, idx, &at, fmt, ap);
    va_end(ap);
    c->m->failed = 1;
    return -1;
}

ExProg *blk_pprog(BlockCtx *c, int idx, const char *var, int n)
{
    ExError e;
    const PVal *p = &c->p[idx];
    if (!c->scope) {
        blk_perror(c, idx, "expressions are compiled in .setup only (library bug)");
        return NULL;
    }
    ExProg *prog = ex_prog_new(c->scope, p->s, var, n, &e);
    if (prog)
        return prog;
    /* the position of the character inside the JSON string (after its quote);
     * a value from --set is not in the file */
    DgLoc at = p->from_set ? (DgLoc){ 0, 0 } : p->loc;
    if (at.line && e.line <= 1)
        at.col += e.col;
    else if (at.line) {
        at.line += e.line - 1;
        at.col = e.col;
    }
    if (at.line)
        perror_at(c, idx, at, "%s", e.msg);
    else
        blk_perror(c, idx, "%s (column %d of \"%s\")", e.msg, e.col, p->s);
    return NULL;
}

/*---- ports ----*/

/* Port k is named by its number, "1".."n", until the block names it. */
static char *number_name(int k)
{
    char buf[16];
    snprintf(buf, sizeof buf, "%d", k + 1);
    return strdup(buf);
}

/* Out of memory, the setters leave c->in (c->out) NULL with no ports, or a
 * name NULL; compile.c checks after the block's .ports. */
void blk_set_n_in(BlockCtx *c, int n)
{
    for (int k = 0; k < c->n_in; k++)
        free(c->in[k].name);
    free(c->in);
    c->in = calloc((size_t)(n > 0 ? n : 1), sizeof *c->in);
    c->n_in = c->in ? n : 0;
    for (int k = 0; k < c->n_in; k++) {
        c->in[k].name = number_name(k);
        c->in[k].src_blk = c->in[k].src_port = -1;
        c->in[k].feedthrough = (c->type->flags & BT_FEEDTHROUGH) != 0;
    }
}

void blk_set_in_name(BlockCtx *c, int k, const char *name)
{
    if (k < 0 || k >= c->n_in)
        return;
    free(c->in[k].name);
    c->in[k].name = strdup(name);
}

void blk_set_in_width(BlockCtx *c, int k, int w)
{
    if (k >= 0 && k < c->n_in)
        c->in[k].req_width = w;
}

void blk_set_n_out(BlockCtx *c, int n)
{
    for (int k = 0; k < c->n_out; k++)
        free(c->out[k].name);
    free(c->out);
    c->out = calloc((size_t)(n > 0 ? n : 1), sizeof *c->out);
    c->n_out = c->out ? n : 0;
    for (int k = 0; k < c->n_out; k++)
        c->out[k].name = number_name(k);
}

void blk_set_out_name(BlockCtx *c, int k, const char *name)
{
    if (k < 0 || k >= c->n_out)
        return;
    free(c->out[k].name);
    c->out[k].name = strdup(name);
}

int blk_n_in(const BlockCtx *c) { return c->n_in; }
int blk_n_out(const BlockCtx *c) { return c->n_out; }
int blk_in_width(const BlockCtx *c, int k) { return c->in[k].width; }
int blk_out_width(const BlockCtx *c, int k) { return c->out[k].width; }
void blk_set_out_width(BlockCtx *c, int k, int w) { c->out[k].width = w; }
void blk_set_feedthrough(BlockCtx *c, int k, int yes) { c->in[k].feedthrough = yes != 0; }
int blk_in_connected(const BlockCtx *c, int k) { return c->in[k].src_blk >= 0; }

const double *blk_in(const BlockCtx *c, int k)
{
    const InPort *p = &c->in[k];
    return c->m->blk[p->src_blk].out[p->src_port].y;
}

const double *blk_in_rate(const BlockCtx *c, int k)
{
    const InPort *p = &c->in[k];
    const OutPort *o = &c->m->blk[p->src_blk].out[p->src_port];
    return o->rate_ok ? o->ydot : NULL;
}

double *blk_out(BlockCtx *c, int k) { return c->out[k].y; }
double *blk_out_rate(BlockCtx *c, int k) { return c->out[k].ydot; }

/*---- drive values ----*/

void blk_set_ndrive(BlockCtx *c, int n)
{
    free(c->drive);
    free(c->drive_rate);
    c->ndrive = 0;
    c->drive = calloc((size_t)(n > 0 ? n : 1), sizeof *c->drive);
    c->drive_rate = calloc((size_t)(n > 0 ? n : 1), sizeof *c->drive_rate);
    if (!c->drive || !c->drive_rate) {
        blk_error(c, "out of memory");
        return;
    }
    c->ndrive = n;
}

double *blk_drive(BlockCtx *c) { return c->drive; }
double *blk_drive_rate(BlockCtx *c) { return c->drive_rate; }
void blk_set_drive_rates(BlockCtx *c, int known) { c->drive_rate_ok = known != 0; }

/*---- states, modes, time ----*/

void blk_set_nx(BlockCtx *c, int n) { c->nx = n; }
void blk_set_nd(BlockCtx *c, int n) { c->nd = n; }
void blk_set_nmode(BlockCtx *c, int n) { c->nmode = n; }
void blk_set_nzc(BlockCtx *c, int n) { c->nzc = n; }

void blk_set_sample(BlockCtx *c, double period, double offset)
{
    c->period = period;
    c->offset = offset;
}

double *blk_x(BlockCtx *c) { return c->m->x + c->x_off; }
double *blk_dx(BlockCtx *c) { return c->m->dx + c->x_off; }
double *blk_d(BlockCtx *c) { return c->d; }
int *blk_mode(BlockCtx *c) { return c->mode; }
int blk_nx(const BlockCtx *c) { return c->nx; }

void *blk_priv_alloc(BlockCtx *c, size_t size, void (*fini)(void *))
{
    if (!c->priv) {
        c->priv = calloc(1, size ? size : 1);
        c->priv_fini = fini;
    }
    return c->priv;
}

void *blk_priv(const BlockCtx *c) { return c->priv; }
void blk_use_in_rates(BlockCtx *c) { c->m->need_rates = 1; }
double blk_t(const BlockCtx *c) { return c->m->t; }
double blk_period(const BlockCtx *c) { return c->period; }
int blk_hit(const BlockCtx *c) { return c->hit; }
int blk_event_pass(const BlockCtx *c) { return c->m->event_pass; }
int blk_at_start(const BlockCtx *c) { return c->m->at_start; }
int blk_in_instant(const BlockCtx *c) { return c->m->in_instant; }
double blk_reltol(const BlockCtx *c) { return c->m->sim.reltol; }

/*---- physical ports ----*/

void blk_phys_off(BlockCtx *c, int k) { c->phys_off[k] = 1; }
/* phys_off[k]: 0 connected by the user, 1 tied to the reference by the block,
 * 2 left floating (allowed by BT_MAY_FLOAT). */
int blk_phys_connected(const BlockCtx *c, int k) { return c->phys_off[k] == 0; }

double blk_probe(const BlockCtx *c, int p) { return net_probe(c->net, c->probe0 + p); }
double blk_probe_rate(const BlockCtx *c, int p) { return net_probe_rate(c->net, c->probe0 + p); }
double blk_probe_scale(const BlockCtx *c, int p) { return net_probe_scale(c->net, c->probe0 + p, 0); }
double blk_probe_rate_scale(const BlockCtx *c, int p) { return net_probe_scale(c->net, c->probe0 + p, 1); }

/*---- engine side ----*/

void blk_eval_outputs(Model *m, BlockCtx *b)
{
    (void)m;   /* probes are evaluated when read (net_probe) */
    if (b->type->output)
        b->type->output(b);
    for (int k = 0; k < b->n_feeds; k++)   /* the networks read their inputs again */
        b->feeds[k]->u_dirty = 1;
}

void blk_eval_rate(BlockCtx *b)
{
    b->type->rate(b);
    for (int k = 0; k < b->n_feeds; k++)
        b->feeds[k]->u_dirty = 1;
}
