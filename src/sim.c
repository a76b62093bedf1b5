/* sim.c: the run loop.  Variable-step integration from SUNDIALS (ARKODE's
 * Dormand-Prince 5(4) by default, CVODE's BDF for stiff models), zero
 * crossings located by their root finding, sample hits and announced events
 * hit exactly through the stop time; at every event instant the switching
 * conditions are iterated to a consistent set (DESIGN.md section 6).  Scopes
 * record every accepted step and both sides of every discontinuity.
 * SPDX-License-Identifier: MIT */
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <math.h>
#include <nvector/nvector_serial.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <time.h>
#include <unistd.h>

#include "model.h"
#include "net.h"
#include "sim_int.h"

/*---- evaluation ----*/

/* Outputs in schedule order; each block's rates right after its outputs
 * (so that probes downstream read rates of this evaluation) where a network
 * uses input rates, and always at events, where switching decisions ask
 * whether a condition is moving towards its threshold. */
static void eval_outputs_at(Model *m, int rates)
{
    m->gen++;      /* a new evaluation: probes are read afresh */
    for (int k = 0; k < m->n_sched; k++) {
        BlockCtx *b = &m->blk[m->sched[k]];
        blk_eval_outputs(m, b);
        if (rates && b->type->rate)
            blk_eval_rate(b);
    }
}

/* Within a step (the right-hand side, roots, samples between steps) the
 * blocks whose outputs only change at hits and events keep them. */
static void eval_outputs(Model *m)
{
    m->gen++;
    for (int k = 0; k < m->n_sched; k++) {
        BlockCtx *b = &m->blk[m->sched[k]];
        if (m->evonly[m->sched[k]])
            continue;
        blk_eval_outputs(m, b);
        if (m->need_rates && b->type->rate)
            blk_eval_rate(b);
    }
}

/* Blocks whose outputs change only at sample hits and events: discrete
 * blocks (they hold their outputs between hits), and pure functions
 * (BT_PURE) of nothing else — a controller's algebra behind its sample
 * and hold.  A fixed point: a block loses the mark when any input comes
 * from a block without it. */
static unsigned char *event_only(const Model *m)
{
    unsigned char *ev = calloc((size_t)m->n_blk + 1, 1);
    if (!ev)
        return NULL;
    for (int i = 0; i < m->n_blk; i++) {
        const BlockCtx *b = &m->blk[i];
        int discrete = b->period > 0 && b->nx == 0;
        ev[i] = !(b->type->flags & BT_PHYSICAL) && !(b->type->flags & BT_SCOPE) && b->nx == 0 &&
                (discrete || (b->type->flags & BT_PURE));
    }
    for (int changed = 1; changed;) {
        changed = 0;
        for (int i = 0; i < m->n_blk; i++) {
            const BlockCtx *b = &m->blk[i];
            if (!ev[i] || b->period > 0)
                continue;
            for (int k = 0; k < b->n_in && ev[i]; k++)
                if (b->in[k].src_blk >= 0 && !ev[b->in[k].src_blk]) {
                    ev[i] = 0;
                    changed = 1;
                }
        }
    }
    return ev;
}

static void eval_derivs(Model *m)
{
    memset(m->dx, 0, (size_t)m->nx * sizeof *m->dx);
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (b->type->derivs && b->nx)
            b->type->derivs(b);
    }
    for (int n = 0; n < m->n_net; n++)
        net_derivs(m->net[n], m->x, m->dx);
}

/* Is every output that of (t, x), nothing evaluated since?  The
 * integrator asks for the same point more than once: the step's last stage
 * (Dormand-Prince's first-same-as-last), the roots at its end and the
 * engine's own look there; the start of a restart, its roots and the
 * engine's rate there. */
static int at_point(const Model *m, double t, const double *x)
{
    return m->ev_x && m->ev_gen == m->gen && m->ev_t == t &&
           !memcmp(m->ev_x, x, (size_t)m->nx * sizeof *x);
}

static void note_point(Model *m, double t, const double *x, const double *f)
{
    if (!m->ev_x)
        return;
    m->ev_gen = m->gen;
    m->ev_t = t;
    memcpy(m->ev_x, x, (size_t)m->nx * sizeof *x);
    m->ev_f_ok = f != NULL;
    if (f)
        memcpy(m->ev_f, f, (size_t)(m->nx ? m->nx : 1) * sizeof *f);
}

/* f = dx/dt at (t, x): outputs, then derivatives.  The buffers are
 * borrowed for the call: blocks read and write through m->x and m->dx. */
void sim_state_rate(Model *m, double t, double *x, double *f)
{
    int here = at_point(m, t, x);
    if (here && m->ev_f_ok) {
        memcpy(f, m->ev_f, (size_t)(m->nx ? m->nx : 1) * sizeof *f);
        return;
    }
    double *xs = m->x, *dxs = m->dx;
    m->x = x;
    m->dx = f;
    m->t = t;
    if (!here)
        eval_outputs(m);
    eval_derivs(m);
    if (!m->nx)
        f[0] = 0;
    m->x = xs;
    m->dx = dxs;
    note_point(m, t, x, f);
}

int sim_rhs(double t, N_Vector y, N_Vector ydot, void *user)
{
    Model *m = user;
    sim_state_rate(m, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    return m->failed ? -1 : 0;
}

static void eval_zc(Model *m, double *g)
{
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (b->nzc && b->type->zc) {
            b->type->zc(b, g + b->zc_off);
            if (b->type->flags & BT_STEP_HOOK)
                m->ev_gen = m->gen - 1;     /* what was evaluated at this point is not reused */
        }
    }
    for (int n = 0; n < m->n_net; n++)
        net_zc(m->net[n], g + m->net[n]->zc_off);
}

int sim_roots(double t, N_Vector y, double *g, void *user)
{
    Model *m = user;
    double *x = m->x;
    m->x = N_VGetArrayPointer(y);
    m->t = t;
    if (!at_point(m, t, m->x)) {
        eval_outputs(m);
        note_point(m, t, m->x, NULL);
    }
    eval_zc(m, g);
    m->x = x;
    return m->failed ? -1 : 0;
}

/*---- events ----*/

static const char *changed_names(Model *m, const unsigned char *flag, char *buf, size_t len)
{
    buf[0] = 0;
    size_t l = 0;
    for (int i = 0; i < m->n_blk && l + 80 < len; i++)
        if (flag[i])
            l += (size_t)snprintf(buf + l, len - l, "%s'%s'", l ? ", " : "", m->blk[i].path);
    return buf;
}

/* Iterate every switching condition at the current instant until nothing
 * changes; topology changes go through the networks. */
static int event_loop(Model *m)
{
    unsigned char *flag = calloc((size_t)m->n_blk + 1, 1);
    int rc = flag ? 0 : -1, pass, clean = 0;
    for (int n = 0; n < m->n_net; n++)
        net_event_begin(m->net[n]);
    for (pass = 0; pass < MAX_PASSES && rc == 0; pass++) {
        m->event_pass = pass;
        m->gen++;
        int changed = 0, retopo = 0, resort = 0;
        memset(flag, 0, (size_t)m->n_blk);
        /* outputs in schedule order, a signal block's decision right after
         * its output: a block that switches is evaluated again at once, so
         * the blocks after it see the switch in this pass (a PWM edge and
         * the bridge it gates settle in one pass) */
        for (int k = 0; k < m->n_sched; k++) {
            BlockCtx *b = &m->blk[m->sched[k]];
            blk_eval_outputs(m, b);
            if (b->type->rate)
                blk_eval_rate(b);
            if (!(b->type->flags & BT_PHYSICAL) && b->type->event && b->type->event(b)) {
                flag[m->sched[k]] = 1;
                changed = 1;
                m->gen++;       /* what networks read of it is read afresh */
                blk_eval_outputs(m, b);
                if (b->type->rate)
                    blk_eval_rate(b);
            }
        }
        if (m->failed)
            rc = -1;
        for (int n = 0; n < m->n_net && rc == 0; n++)
            rc = net_event_check(m->net[n]) < 0 ? -1 : 0;
        /* the physical elements decide on the network's values */
        for (int k = 0; k < m->n_sched && rc == 0; k++) {
            BlockCtx *b = &m->blk[m->sched[k]];
            if ((b->type->flags & BT_PHYSICAL) && b->type->event && b->type->event(b)) {
                flag[m->sched[k]] = 1;
                changed = 1;
            }
        }
        for (int n = 0; n < m->n_net && rc == 0; n++) {
            int r = net_retopo(m->net[n], m->x);
            rc = r < 0 ? -1 : 0;
            retopo |= r > 0;
            resort |= r > 1;
        }
        if (rc == 0 && m->failed)
            rc = -1;
        if (rc == 0 && resort && model_resort(m) != 0)
            rc = -1;
        if (rc == 0 && !changed && !retopo) {
            clean = 1;
            break;
        }
    }
    if (rc == 0 && !clean) {
        char names[2048];
        diag_err(m->diag, m->file, 0, 0, "chattering at t = %.9g s: %s kept switching at this instant",
                 m->t, changed_names(m, flag, names, sizeof names));
        diag_hint(m->diag, "the switching conditions of these blocks contradict each other");
        rc = -1;
    }
    m->event_pass = 0;
    for (int n = 0; n < m->n_net; n++)
        net_event_end(m->net[n]);
    free(flag);
    m->n_events++;
    return m->failed ? -1 : rc;
}

/* Sample hits and announced events at time t (within rounding). */
static double next_time(Model *m, double t)
{
    double best = INFINITY;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (b->period > 0 && b->next_hit < best)
            best = b->next_hit;
        if (b->type->next_event) {
            double te = b->type->next_event(b);
            if (te > t && te < best)
                best = te;
        }
    }
    return best;
}

static double hit_after(const BlockCtx *b, double t)
{
    double k = ceil((t - b->offset) / b->period - 1e-9);
    double th = b->offset + k * b->period;
    if (th <= t * (1 + 1e-12) + 1e-300 && th <= t)
        th = b->offset + (k + 1) * b->period;
    return th;
}

static int near_time(double a, double b) { return fabs(a - b) <= 1e-12 * fmax(1, fabs(b)); }

/* At time t: discrete blocks due compute their outputs and update; then the
 * event loop, since a jump of an input can move a condition past its
 * threshold without a zero crossing. */
static int take_instant(Model *m);

static int process_instant(Model *m)
{
    m->in_instant = 1;
    int rc = take_instant(m);
    m->in_instant = 0;
    return rc;
}

static int take_instant(Model *m)
{
    int any = 0;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (b->period > 0 && near_time(b->next_hit, m->t)) {
            b->hit = 1;
            any = 1;
        }
    }
    if (any) {
        eval_outputs_at(m, m->need_rates);
        for (int i = 0; i < m->n_blk; i++) {
            BlockCtx *b = &m->blk[i];
            if (b->hit && b->type->update)
                b->type->update(b);
        }
        for (int i = 0; i < m->n_blk; i++) {
            BlockCtx *b = &m->blk[i];
            if (b->hit) {
                b->hit = 0;
                b->next_hit = hit_after(b, m->t);
            }
        }
    }
    return event_loop(m);
}

static const char *flag_text(int bdf, int flag)
{
    return bdf ? CVodeGetReturnFlagName(flag) : ERKStepGetReturnFlagName(flag);
}

/* A progress line on the terminal, for runs long enough to need one: the
 * first after half a second, then four a second; the last only if any. */
static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void progress(Run *r, int last)
{
    double now = wall_s();
    if (last ? !r->progress_shown : now - r->last_progress < (r->progress_shown ? 0.25 : 0.5))
        return;
    r->last_progress = now;
    r->progress_shown = 1;
    fprintf(stderr, "\r  t = %-10.4g of %g s (%3.0f%%)%s", r->m->t, r->stop,
            100 * r->m->t / (r->stop > 0 ? r->stop : 1), last ? "\n" : "");
}

int sim_run(Model *m, const SimOpts *o)
{
    if (o && o->reltol > 0)
        m->sim.reltol = o->reltol;
    if (o && o->abstol > 0)
        m->sim.abstol = o->abstol;
    if (o && o->max_step > 0)
        m->sim.max_step = o->max_step;
    Run r = { .m = m };
    double t0 = m->sim.start == m->sim.start ? m->sim.start : 0;
    r.stop = o && o->stop == o->stop ? o->stop : m->sim.stop == m->sim.stop ? m->sim.stop : 1.0;
    if (!(r.stop > t0)) {
        diag_err(m->diag, m->file, 0, 0, "stop time %g must be after the start time %g", r.stop, t0);
        return -1;
    }
    r.solver = !m->sim.solver || strcmp(m->sim.solver, "auto") == 0 ? SOLVER_AUTO
               : strcmp(m->sim.solver, "bdf") == 0                 ? SOLVER_BDF
                                                                    : SOLVER_DOPRI;
    /* reltol is the accuracy of the recorded traces against their range: the
     * local error per step is held at a fifth of it, so that what the steps
     * add up to stays within it (DOPRI's cost grows as tol^(-1/5): 1.4x) */
    r.rtol = INTEG_TOL_FRACTION * m->sim.reltol;
    r.atol = INTEG_TOL_FRACTION *
             (m->sim.abstol == m->sim.abstol && m->sim.abstol > 0 ? m->sim.abstol : 1e-3 * m->sim.reltol);
    /* Simulink's default: a fiftieth of the run, so that zero crossings of
     * inputs are not stepped over where no state limits the step. */
    r.hmax = m->sim.max_step == m->sim.max_step && m->sim.max_step > 0 ? m->sim.max_step : (r.stop - t0) / 50;
    r.n = m->nx > 0 ? m->nx : 1;
    r.nzc = m->nzc;
    r.roots = calloc((size_t)r.nzc + 1, sizeof *r.roots);
    for (int s = 0; s < m->n_scope; s++)
        r.ncols += m->scope[s].n_cols;
    r.rowbuf = calloc(5 * (size_t)(r.ncols + 1), sizeof *r.rowbuf);
    r.scale = calloc((size_t)r.ncols + 1, sizeof *r.scale);
    r.tol_rel = 0.2 * m->sim.reltol;     /* a fifth of the integration's own */
    r.tol_abs = 1e-12;
    free(m->evonly);
    m->evonly = event_only(m);
    if (!m->evonly || rec_start(&r) != 0) {
        if (!m->evonly)
            diag_err(m->diag, m->file, 0, 0, "out of memory starting the run");
        rec_free(&r);
        return -1;
    }
    int show = o && o->progress && isatty(2);
    r.last_progress = wall_s();
    if (SUNContext_Create(NULL, &r.ctx) != 0) {
        diag_err(m->diag, m->file, 0, 0, "cannot create the SUNDIALS context");
        free(r.roots);
        return -1;
    }
    r.y = N_VNew_Serial(r.n, r.ctx);
    r.yi = N_VNew_Serial(r.n, r.ctx);
    r.ywt = N_VNew_Serial(r.n, r.ctx);
    r.yone = N_VNew_Serial(r.n, r.ctx);
    if (r.yone)
        N_VConst(1.0, r.yone);
    double *xbuf = calloc(8 * (size_t)r.n, sizeof *xbuf);
    int rc = 0;
    if (!xbuf || !r.y || !r.yi || !r.ywt || !r.yone) {
        diag_err(m->diag, m->file, 0, 0, "out of memory starting the run");
        rc = -1;
        goto done;
    }
    r.x0 = xbuf;
    r.f0 = xbuf + r.n;
    r.x1 = xbuf + 2 * r.n;
    r.f1 = xbuf + 3 * r.n;
    r.xm = xbuf + 4 * r.n;
    r.xj = xbuf + 5 * r.n;
    m->ev_x = xbuf + 6 * r.n;
    m->ev_f = xbuf + 7 * r.n;
    m->ev_gen = m->gen - 1;

    /* the initial instant: first hits, consistent modes, one sample */
    m->t = t0;
    m->at_start = 1;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (b->period > 0)
            b->next_hit = b->offset >= t0 ? b->offset : hit_after(b, t0);
    }
    rc = process_instant(m);
    m->at_start = 0;
    if (rc == 0)
        net_warn_start(m);
    if (rc == 0)
        rc = rec_now(&r, 1);
    if (rc == 0)
        rc = integ_start(&r);
    if (rc == 0) {
        memcpy(r.x0, m->x, (size_t)m->nx * sizeof *r.x0);
        sim_state_rate(m, t0, r.x0, r.f0);
    }

    while (rc == 0 && m->t < r.stop) {
        double tnext = fmin(r.stop, next_time(m, m->t));
        /* A restart whose first step reaches the next event takes exactly
         * that step: with a stop time there, ARKODE would interpolate its
         * end (an extra right-hand side for Dormand-Prince's quintic
         * interpolant at every PWM edge, and a state a rounding off the
         * step's own); the stop time is then set beyond it, and set at the
         * event once a step has fallen short */
        int f, single = r.fresh && !r.bdf && r.h0 > 0 && tnext - m->t <= r.h0;
        if (single)
            f = ERKStepSetInitStep(r.mem, tnext - m->t) == 0 ? ERKStepSetStopTime(r.mem, 2 * tnext - m->t) : -1;
        else
            f = r.bdf ? CVodeSetStopTime(r.mem, tnext) : ERKStepSetStopTime(r.mem, tnext);
        r.fresh = 0;
        double tret = m->t;
        if (f == 0)
            f = r.bdf ? CVode(r.mem, tnext, r.y, &tret, CV_ONE_STEP)
                      : ERKStepEvolve(r.mem, tnext, r.y, &tret, ARK_ONE_STEP);
        if (f < 0) {
            if (!m->failed)
                diag_err(m->diag, m->file, 0, 0, "integration failed at t = %.9g s: %s", tret,
                         flag_text(r.bdf, f));
            rc = -1;
            break;
        }
        m->n_steps++;
        memcpy(m->x, N_VGetArrayPointer(r.y), (size_t)m->nx * sizeof *m->x);
        memcpy(r.x1, m->x, (size_t)m->nx * sizeof *r.x1);
        sim_state_rate(m, tret, r.x1, r.f1);     /* also the outputs at tret */
        int root = r.bdf ? f == CV_ROOT_RETURN : f == ARK_ROOT_RETURN;
        integ_stepped(&r, f == 0);
        int at_next = near_time(tret, tnext) && tnext < r.stop;
        rc = rec_step(&r, tret, root || at_next || !(tret < r.stop));
        memcpy(r.x0, r.x1, (size_t)r.n * sizeof *r.x0);
        memcpy(r.f0, r.f1, (size_t)r.n * sizeof *r.f0);
        if (rc == 0 && (root || at_next)) {
            if (near_time(tret, r.t_last_event)) {
                if (++r.same_instant > MAX_SAME_INSTANT) {
                    unsigned char *flag = calloc((size_t)m->n_blk + 1, 1);
                    if (root && (r.bdf ? CVodeGetRootInfo(r.mem, r.roots) : ERKStepGetRootInfo(r.mem, r.roots)) == 0)
                        for (int i = 0; i < m->n_blk; i++)
                            for (int k = 0; k < m->blk[i].nzc; k++)
                                flag[i] |= r.roots[m->blk[i].zc_off + k] != 0;
                    char names[2048];
                    diag_err(m->diag, m->file, 0, 0, "chattering at t = %.9g s: %s switch again and again at this instant",
                             tret, changed_names(m, flag, names, sizeof names));
                    free(flag);
                    rc = -1;
                    break;
                }
            } else
                r.same_instant = 0;
            r.t_last_event = tret;
            if (at_next)
                m->t = tnext;    /* exactly the hit time */
            rc = process_instant(m);
            if (rc == 0)
                rc = rec_now(&r, 1);
            if (rc == 0)
                rc = integ_start(&r);
            if (rc == 0) {     /* the state may have jumped: the next step starts here */
                memcpy(r.x0, m->x, (size_t)m->nx * sizeof *r.x0);
                sim_state_rate(m, m->t, r.x0, r.f0);
            }
        }
        if (show)
            progress(&r, 0);
    }
    if (rc == 0)
        rc = rec_finish(&r);
    if (show)
        progress(&r, 1);
done:
    m->ev_x = m->ev_f = NULL;
    integ_free(&r);
    N_VDestroy(r.y);
    N_VDestroy(r.yi);
    N_VDestroy(r.ywt);
    N_VDestroy(r.yone);
    free(xbuf);
    SUNContext_Free(&r.ctx);
    free(r.roots);
    free(r.rowbuf);
    free(r.scale);
    rec_free(&r);
    return rc;
}
