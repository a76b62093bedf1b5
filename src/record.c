/* record.c: what scopes keep of a run.  Each scope keeps the samples its
 * curves need: the ends of segments (the run's start and end, both sides of
 * every event where a value jumps), every interior extremum, samples inside
 * a step where a straight line would stray from the solution, and of the
 * step ends only those the straight line between the samples kept cannot
 * stand in for — every trace within a fifth of reltol of its size so far.
 * A long smooth stretch integrated in many short steps (between the edges
 * of a PWM) costs no rows.
 *
 * Inside a step the state comes from a quartic through both ends' states
 * and slopes and the integrator's dense output at the midpoint; that
 * dense output is asked for only where a cheap look (the cubic Hermite
 * through the ends) says the step may need samples or holds an extremum.
 * SPDX-License-Identifier: MIT */
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "net.h"
#include "sim_int.h"

enum {
    MAX_REFINE = 128,    /* samples recorded inside one step, at most */
    MAX_EXTREMA = 8,     /* extrema placed inside one step, at most   */
    MAX_PEND = 32,       /* step ends a straight line may stand in for */
};

/* Of a trace's size: a change across an event instant beyond it is a jump */
#define JUMP_REL 1e-9

/* Per scope: the step ends offered since its last kept sample, which the
 * line from that sample to the newest one stands in for. */
struct RecState {
    int     *col0;       /* per scope: its first column in a gathered row */
    double  *pend;       /* per scope: MAX_PEND rows of (t, its columns)  */
    int     *npend;
    double  *prev;       /* the gathered row at the start of the step     */
    double   t_prev;
    double  *side;       /* the row before the event instant now taken    */
    int      side_set;
};

/*---- gathering ----*/

/* The current values of every scope's inputs, scope after scope. */
static void gather(Model *m, double *row)
{
    for (int s = 0, c = 0; s < m->n_scope; s++) {
        BlockCtx *b = &m->blk[m->scope_blk[s]];
        for (int k = 0; k < b->n_in; k++) {
            const double *u = blk_in(b, k);
            for (int j = 0; j < b->in[k].width; j++)
                row[c++] = u[j];
        }
    }
}

/* The blocks a scope's inputs depend on: back along signals from the
 * scopes, and from a physical block to the drivers of its network's inputs.
 * Only they are evaluated for recorded samples between steps. */
static unsigned char *scope_cone(Model *m)
{
    unsigned char *in = calloc((size_t)m->n_blk + 1, 1);
    int *stack = malloc((size_t)(m->n_blk + 1) * sizeof *stack), sp = 0;
    if (!in || !stack) {
        free(in);
        free(stack);
        return NULL;
    }
    for (int s = 0; s < m->n_scope; s++) {
        in[m->scope_blk[s]] = 1;
        stack[sp++] = m->scope_blk[s];
    }
    while (sp) {
        const BlockCtx *b = &m->blk[stack[--sp]];
        for (int k = 0; k < b->n_in; k++) {
            int src = b->in[k].src_blk;
            if (src >= 0 && !in[src]) {
                in[src] = 1;
                stack[sp++] = src;
            }
        }
        for (int u = 1; b->net && u < b->net->nu; u++) {
            int src = net_input_block(b->net, u);
            if (src >= 0 && !in[src]) {
                in[src] = 1;
                stack[sp++] = src;
            }
        }
    }
    free(stack);
    return in;
}

/* Outputs of the blocks scopes depend on, for the state x at t, gathered. */
static void row_at(Run *r, double t, double *x, double *row)
{
    Model *m = r->m;
    double *xs = m->x;
    m->x = x;
    m->t = t;
    m->gen++;
    for (int k = 0; k < m->n_sched; k++) {
        BlockCtx *b = &m->blk[m->sched[k]];
        if (r->cone[m->sched[k]] && !m->evonly[m->sched[k]]) {
            blk_eval_outputs(m, b);
            if (m->need_rates && b->type->rate)
                blk_eval_rate(b);
        }
    }
    gather(m, row);
    m->x = xs;
}

/*---- keeping samples ----*/

static double tol_of(const Run *r, int k) { return r->tol_rel * r->scale[k] + r->tol_abs; }

static int keep(Run *r, int s, double t, const double *y)
{
    Model *m = r->m;
    if (trace_append(&m->scope[s], t, y) != 0) {
        diag_err(m->diag, m->file, 0, 0, "out of memory recording scope '%s'", m->scope[s].path);
        return -1;
    }
    return 0;
}

/* Does the line from scope s's last kept sample to (t, y) stand in for its
 * pending rows? */
static int line_covers(const Run *r, int s, double t, const double *y)
{
    const ScopeRec *sr = &r->m->scope[s];
    const struct RecState *st = r->rec;
    int nc = sr->n_cols;
    double t0 = sr->t[sr->n - 1];
    const double *y0 = sr->y + (sr->n - 1) * (size_t)nc;
    if (!(t > t0))
        return 0;
    for (int p = 0; p < st->npend[s]; p++) {
        const double *pr = st->pend + ((size_t)s * MAX_PEND + p) * (nc + 1);
        double w = (pr[0] - t0) / (t - t0);
        for (int k = 0; k < nc; k++)
            if (fabs(pr[1 + k] - (y0[k] + w * (y[k] - y0[k]))) > tol_of(r, st->col0[s] + k))
                return 0;
    }
    return 1;
}

/* Offer scope s the row y (its columns) at t: kept at once where `force`
 * (a segment's end, an extremum), else pending while a straight line can
 * stand in for it. */
static int offer_scope(Run *r, int s, double t, const double *y, int force)
{
    ScopeRec *sr = &r->m->scope[s];
    struct RecState *st = r->rec;
    int nc = sr->n_cols;
    double *pend = st->pend + (size_t)s * MAX_PEND * (nc + 1);
    if (sr->n == 0)
        return keep(r, s, t, y);
    int n = st->npend[s];
    if (n > 0 && (n == MAX_PEND || !line_covers(r, s, t, y))) {
        /* the newest pending row is needed: keep it; the line from it to
         * this row stands in for nothing (nothing lies between) */
        if (keep(r, s, pend[(size_t)(n - 1) * (nc + 1)], pend + (size_t)(n - 1) * (nc + 1) + 1) != 0)
            return -1;
        n = 0;
    }
    if (force) {
        if (keep(r, s, t, y) != 0)
            return -1;
        n = 0;
    } else {
        pend[(size_t)n * (nc + 1)] = t;
        memcpy(pend + (size_t)n * (nc + 1) + 1, y, (size_t)nc * sizeof *y);
        n++;
    }
    st->npend[s] = n;
    return 0;
}

/* Offer a gathered row at t to every scope. */
static int offer(Run *r, double t, const double *row, int force)
{
    for (int s = 0; s < r->m->n_scope; s++)
        if (offer_scope(r, s, t, row + r->rec->col0[s], force) != 0)
            return -1;
    return 0;
}

/* Both sides of an event instant: where a scope's traces jump, both rows,
 * kept (two rows at one time); where none jumps (by more than round-off of
 * its size: not a question of the tolerance, so that runs at any settings
 * agree on where the jumps are), the row after is an ordinary sample of
 * that scope, kept only if a straight line cannot stand in for it (a
 * corner).  A PWM edge does not double the rows of a scope it does not make
 * jump. */
static int offer_sides(Run *r, double t, const double *pre, const double *post)
{
    Model *m = r->m;
    for (int s = 0; s < m->n_scope; s++) {
        int c0 = r->rec->col0[s], nc = m->scope[s].n_cols, jump = 0;
        for (int k = c0; k < c0 + nc && !jump; k++)
            jump = !(fabs(post[k] - pre[k]) <= JUMP_REL * (r->scale[k] + fabs(pre[k])) + r->tol_abs) &&
                   post[k] != pre[k];
        if ((jump && offer_scope(r, s, t, pre + c0, 1) != 0) || offer_scope(r, s, t, post + c0, jump) != 0)
            return -1;
    }
    return 0;
}

static void update_scale(Run *r, const double *row)
{
    for (int k = 0; k < r->ncols; k++) {
        double a = fabs(row[k]);
        if (a > r->scale[k] && a < INFINITY)
            r->scale[k] = a;
    }
}

/*---- inside a step ----*/

/* The state inside the step [t0, t0 + h], theta in (0, 1): the quartic
 * through x0, x1 with slopes f0, f1 at the ends and the integrator's own
 * dense output xm at the midpoint. */
static void quartic(const Run *r, double h, double theta, double *x)
{
    for (int k = 0; k < r->n; k++) {
        double a1 = h * r->f0[k];
        double d1 = r->x1[k] - r->x0[k] - a1, d2 = h * r->f1[k] - a1, d3 = r->xm[k] - r->x0[k] - 0.5 * a1;
        double e1 = d2 - 2 * d1, e2 = 4 * d1 - 16 * d3;
        double a4 = 2 * e1 - e2, a3 = e1 - 2 * a4, a2 = d1 - a3 - a4;
        x[k] = r->x0[k] + theta * (a1 + theta * (a2 + theta * (a3 + theta * a4)));
    }
}

/* The row at theta in (0, 1) of the step [t0, t1], into yj. */
static void row_inside(Run *r, double t0, double t1, double theta, double *yj)
{
    if (theta == 0.5) {
        memcpy(yj, r->rowbuf + 2 * (size_t)r->ncols, (size_t)r->ncols * sizeof *yj);
        return;
    }
    quartic(r, t1 - t0, theta, r->xj);
    row_at(r, t0 + (t1 - t0) * theta, r->xj, yj);
}

/* Where a trace may have an interior extremum: the parabola through its
 * values at the ends and the middle of the step puts one at theta. */
static double extremum_at(const Run *r, int k, const double *y0, const double *ym, const double *y1)
{
    double A = 2 * y1[k] + 2 * y0[k] - 4 * ym[k], B = 4 * ym[k] - 3 * y0[k] - y1[k];
    if (!(A != 0) || !isfinite(A))
        return NAN;
    double th = -B / (2 * A), peak = y0[k] + th * (B + th * A);
    double out = A < 0 ? peak - fmax(y0[k], y1[k]) : fmin(y0[k], y1[k]) - peak;
    return th > 0.02 && th < 0.98 && out > 1e-3 * tol_of(r, k) ? th : NAN;
}

/* Interior extrema of the traces placed: one evaluation at the parabola's
 * theta and a second parabola through it and its two neighbours (to the
 * accuracy of the step's own interpolation).  Extrema matter where a user
 * reads them (a maximum, its time, the period between them), and a flat top
 * sticks out of its chord by less than the drawing tolerance. */
static int extrema(Run *r, double t0, const double *y0, double t1, const double *y1, double *ex)
{
    int nc = r->ncols, nex = 0;
    const double *ym = r->rowbuf + 2 * (size_t)nc;
    double *yj = r->rowbuf + 3 * (size_t)nc;
    for (int k = 0; k < nc && nex < MAX_EXTREMA; k++) {
        double th = extremum_at(r, k, y0, ym, y1);
        if (isnan(th))
            continue;
        int dup = 0;
        for (int j = 0; j < nex && !dup; j++)
            dup = fabs(ex[j] - th) < 1e-2;
        if (dup)
            continue;
        row_inside(r, t0, t1, th, yj);
        double a = th < 0.5 ? 0 : 0.5, b = a + 0.5, ya = a == 0 ? y0[k] : ym[k], yb = b == 1 ? y1[k] : ym[k];
        double yt = yj[k], d1 = (yt - ya) / (th - a), d2 = (yb - yt) / (b - th), c2 = (d2 - d1) / (b - a);
        double th2 = c2 != 0 ? 0.5 * (a + th) - d1 / (2 * c2) : th;
        ex[nex++] = th2 > a && th2 < b ? th2 : th;
    }
    return nex;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* How far the midpoint row ym strays from the line between y0 and y1, in
 * tolerances; and whether a trace may have an extremum inside. */
static double stray(const Run *r, const double *y0, const double *ym, const double *y1, int *peak)
{
    double rho = 0;
    *peak = 0;
    for (int k = 0; k < r->ncols; k++) {
        double e = fabs(ym[k] - 0.5 * (y0[k] + y1[k])) / tol_of(r, k);
        rho = e > rho ? e : rho;
        *peak |= !isnan(extremum_at(r, k, y0, ym, y1));
    }
    return rho;
}

/* Samples inside the step [t0, t1] (rows y0, y1): if the solution at the
 * midpoint strays from the straight line by rho tolerances, the deviation
 * of a line over 1/n of the step is about rho/n^2 — so n-1 evenly spaced
 * samples with n^2 >= 2 rho; and one at every interior extremum (kept). */
static int refine(Run *r, double t0, const double *y0, double t1, const double *y1)
{
    Model *m = r->m;
    int nc = r->ncols, peak;
    double *ym = r->rowbuf + 2 * (size_t)nc, *yj = r->rowbuf + 3 * (size_t)nc, tm = 0.5 * (t0 + t1), h = t1 - t0;
    /* a first look from the cubic Hermite through the ends: no
     * interpolation of the integrator's */
    for (int k = 0; k < r->n; k++)
        r->xm[k] = 0.5 * (r->x0[k] + r->x1[k]) + h * (r->f0[k] - r->f1[k]) / 8;
    row_at(r, tm, r->xm, ym);
    double rho = stray(r, y0, ym, y1, &peak);
    if (!(rho > 0.25) && !peak)
        return 0;
    int f = r->bdf ? CVodeGetDky(r->mem, tm, 0, r->yi) : ERKStepGetDky(r->mem, tm, 0, r->yi);
    if (f != 0)
        return 0;
    memcpy(r->xm, N_VGetArrayPointer(r->yi), (size_t)r->n * sizeof *r->xm);
    row_at(r, tm, r->xm, ym);
    rho = stray(r, y0, ym, y1, &peak);
    double th[MAX_REFINE + MAX_EXTREMA];
    int nth = 0;
    if (rho > 1) {
        int n = (int)ceil(sqrt(2 * rho));
        n = n < 2 ? 2 : n > MAX_REFINE ? MAX_REFINE : n + (n & 1);   /* even: the midpoint is one */
        for (int j = 1; j < n; j++)
            th[nth++] = (double)j / n;
    }
    int nex = peak ? extrema(r, t0, y0, t1, y1, th + nth) : 0;
    for (int j = nth; j < nth + nex; j++)      /* an extremum replaces an even sample near it */
        for (int i = 0; i < nth; i++)
            if (fabs(th[i] - th[j]) < 0.25 / (nth + 1) && th[i] != 0.5)
                th[i] = th[j];
    unsigned char is_ex[MAX_REFINE + MAX_EXTREMA] = { 0 };
    double exv[MAX_EXTREMA];
    memcpy(exv, th + nth, (size_t)nex * sizeof *exv);
    nth += nex;
    qsort(th, (size_t)nth, sizeof *th, cmp_double);
    for (int j = 0; j < nth; j++)
        for (int e = 0; e < nex; e++)
            is_ex[j] |= th[j] == exv[e];
    for (int j = 0; j < nth; j++) {
        if (j > 0 && th[j] == th[j - 1])
            continue;
        double tj = t0 + h * th[j];
        row_inside(r, t0, t1, th[j], yj);
        m->t = tj;
        if (offer(r, tj, yj, is_ex[j]) != 0)
            return -1;
    }
    return 0;
}

/*---- the run's interface ----*/

int rec_start(Run *r)
{
    Model *m = r->m;
    struct RecState *st = r->rec = calloc(1, sizeof *r->rec);
    r->cone = scope_cone(m);
    if (!st || !r->cone)
        return diag_err(m->diag, m->file, 0, 0, "out of memory starting the run"), -1;
    st->col0 = calloc((size_t)m->n_scope + 1, sizeof *st->col0);
    st->npend = calloc((size_t)m->n_scope + 1, sizeof *st->npend);
    st->pend = calloc((size_t)MAX_PEND * (r->ncols + m->n_scope) + 1, sizeof *st->pend);
    st->prev = calloc((size_t)r->ncols + 1, sizeof *st->prev);
    st->side = calloc((size_t)r->ncols + 1, sizeof *st->side);
    if (!st->col0 || !st->npend || !st->pend || !st->prev || !st->side)
        return diag_err(m->diag, m->file, 0, 0, "out of memory starting the run"), -1;
    for (int s = 0, c = 0; s < m->n_scope; s++) {
        st->col0[s] = c;
        c += m->scope[s].n_cols;
    }
    return 0;
}

/* The outputs now, as the row of time m->t: the start (kept), or the far
 * side of the event instant rec_step arrived at. */
int rec_now(Run *r, int force)
{
    Model *m = r->m;
    struct RecState *st = r->rec;
    if (!r->ncols)
        return 0;
    gather(m, st->prev);
    update_scale(r, st->prev);
    st->t_prev = m->t;
    if (!st->side_set)
        return offer(r, m->t, st->prev, force);
    st->side_set = 0;
    return offer_sides(r, m->t, st->side, st->prev);
}

/* After a step to t1 (the outputs evaluated there): samples inside the
 * step, then its end — at an event instant (`at_event`) held until rec_now
 * gives the other side. */
int rec_step(Run *r, double t1, int at_event)
{
    Model *m = r->m;
    struct RecState *st = r->rec;
    if (!r->ncols || !(t1 > st->t_prev))
        return 0;
    double *y0 = r->rowbuf, *y1 = r->rowbuf + r->ncols;
    memcpy(y0, st->prev, (size_t)r->ncols * sizeof *y0);
    gather(m, y1);
    update_scale(r, y1);
    int rc = refine(r, st->t_prev, y0, t1, y1);
    if (rc == 0)     /* the samples in between left other values behind */
        row_at(r, t1, m->x, r->rowbuf + 3 * (size_t)r->ncols);
    memcpy(st->prev, y1, (size_t)r->ncols * sizeof *y1);
    st->t_prev = t1;
    if (rc != 0)
        return rc;
    if (at_event) {
        memcpy(st->side, y1, (size_t)r->ncols * sizeof *y1);
        st->side_set = 1;
        return 0;
    }
    return offer(r, t1, y1, 0);
}

int rec_finish(Run *r)
{
    Model *m = r->m;
    struct RecState *st = r->rec;
    if (st && st->side_set && offer(r, st->t_prev, st->side, 1) != 0)
        return -1;
    for (int s = 0; st && s < m->n_scope; s++) {
        int n = st->npend[s], nc = m->scope[s].n_cols;
        const double *last = st->pend + ((size_t)s * MAX_PEND + (size_t)(n > 0 ? n - 1 : 0)) * (nc + 1);
        if (n > 0 && keep(r, s, last[0], last + 1) != 0)
            return -1;
        st->npend[s] = 0;
    }
    return 0;
}

void rec_free(Run *r)
{
    struct RecState *st = r->rec;
    if (st) {
        free(st->col0);
        free(st->pend);
        free(st->npend);
        free(st->prev);
        free(st->side);
        free(st);
    }
    r->rec = NULL;
    free(r->cone);
    r->cone = NULL;
}
