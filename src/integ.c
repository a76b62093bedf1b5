/* integ.c: the integrators of a run.  Every (re)start looks at the
 * configuration of modes it starts in (every block's modes, so every
 * network's topology): the extreme eigenvalues of the Jacobian there,
 * computed once per configuration, give Dormand-Prince's stable step (a
 * bound on its steps, so the error controller never works at the edge of
 * stability) and say whether the configuration is stiff.  With "solver":
 * "auto" (the default) a stiff configuration is integrated by CVODE's BDF,
 * the others by ARKODE's Dormand-Prince 5(4); "dopri" and "bdf" force one
 * (dopri on a stiff configuration with a warning naming where the fast mode
 * is).  Both integrators are created when first needed and restarted after.
 * SPDX-License-Identifier: MIT */
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "net.h"
#include "sim_int.h"
#include "stiff.h"

/*---- spectra per configuration ----*/

typedef struct Cfg {
    uint64_t key;
    Spectrum sp;
    double   hgood;     /* the step the error controller last chose here (0: none yet) */
} Cfg;

typedef struct CfgCache {
    Cfg *tab;
    int cap, n;
} CfgCache;

static uint64_t cfg_key(const Model *m)
{
    uint64_t h = 1469598103934665603u;
    for (int i = 0; i < m->n_blk; i++)
        for (int k = 0; k < m->blk[i].nmode; k++) {
            h ^= (uint64_t)(unsigned)m->blk[i].mode[k] + 0x9e3779b97f4a7c15u * (uint64_t)(i + 1);
            h *= 1099511628211u;
        }
    return h;
}

static Cfg *cfg_find(CfgCache *c, uint64_t key)
{
    if (!c->cap)
        return NULL;
    for (int j = (int)(key & (uint64_t)(c->cap - 1));; j = (j + 1) & (c->cap - 1)) {
        if (!c->tab[j].key)
            return NULL;
        if (c->tab[j].key == key)
            return &c->tab[j];
    }
}

static Cfg *cfg_add(CfgCache *c, uint64_t key)
{
    if (2 * (c->n + 1) > c->cap) {
        int nc = c->cap ? 2 * c->cap : 64;
        Cfg *nt = calloc((size_t)nc, sizeof *nt);
        if (!nt)
            return NULL;
        for (int j = 0; j < c->cap; j++)
            if (c->tab[j].key) {
                int i = (int)(c->tab[j].key & (uint64_t)(nc - 1));
                while (nt[i].key)
                    i = (i + 1) & (nc - 1);
                nt[i] = c->tab[j];
            }
        free(c->tab);
        c->tab = nt;
        c->cap = nc;
    }
    int i = (int)(key & (uint64_t)(c->cap - 1));
    while (c->tab[i].key)
        i = (i + 1) & (c->cap - 1);
    c->tab[i].key = key;
    c->n++;
    return &c->tab[i];
}

/* J v by a forward difference of the state rate at (m->t, m->x), whose rate
 * is r->f0. */
static void jv(const double *v, double *out, void *ctx)
{
    Run *r = ctx;
    Model *m = r->m;
    double big = 0;
    for (int i = 0; i < r->n; i++)
        big = fmax(big, fabs(m->x[i]));
    double eps = 1e-7 * (1 + big);
    for (int i = 0; i < r->n; i++)
        r->jx[i] = (i < m->nx ? m->x[i] : 0) + eps * v[i];
    sim_state_rate(m, m->t, r->jx, r->jf);
    for (int i = 0; i < r->n; i++)
        out[i] = (r->jf[i] - r->f0[i]) / eps;
}

/* The block (or network element) a state belongs to, for messages. */
static const char *state_owner(const Model *m, int k)
{
    for (int i = 0; i < m->n_blk; i++)
        if (m->blk[i].nx && k >= m->blk[i].x_off && k < m->blk[i].x_off + m->blk[i].nx)
            return m->blk[i].path;
    for (int n = 0; n < m->n_net; n++) {
        const Net *net = m->net[n];
        if (k >= net->x_off && k < net->x_off + net->nx_max)
            return net->elem[0]->path;
    }
    return "?";
}

/* The configuration now, its spectrum analysed when first met. */
static Cfg *config(Run *r)
{
    Model *m = r->m;
    if (!r->cfg && !(r->cfg = calloc(1, sizeof *r->cfg)))
        return NULL;
    uint64_t key = cfg_key(m) | 1;   /* 0 marks an empty slot */
    Cfg *c = cfg_find(r->cfg, key);
    if (c)
        return c;
    if (!(c = cfg_add(r->cfg, key)))
        return NULL;
    sim_state_rate(m, m->t, m->x, r->f0);
    stiff_analyse(m->nx, jv, r, r->hmax, &c->sp);
    sim_state_rate(m, m->t, m->x, r->f0);   /* the outputs as they were */
    return c;
}

/*---- the two integrators ----*/

static int stab_fn(N_Vector y, realtype t, realtype *hstab, void *data)
{
    (void)y;
    (void)t;
    *hstab = ((const Run *)data)->hstab;
    return 0;
}

static int erk_create(Run *r)
{
    Model *m = r->m;
    void *e = r->erk = ERKStepCreate(sim_rhs, m->t, r->y, r->ctx);
    int ok = e && ERKStepSetTableNum(e, ARKODE_DORMAND_PRINCE_7_4_5) == 0 &&
             ERKStepSStolerances(e, r->rtol, r->atol) == 0 && ERKStepSetUserData(e, m) == 0 &&
             ERKStepSetMaxNumSteps(e, 1000000) == 0 && ERKStepSetMaxStep(e, r->hmax) == 0 &&
             ERKStepSetStabilityFn(e, stab_fn, r) == 0 && ERKStepSetCFLFraction(e, 0.99) == 0;
    if (ok && r->nzc)
        ok = ERKStepRootInit(e, r->nzc, sim_roots) == 0 && ERKStepSetNoInactiveRootWarn(e) == 0;
    if (ok && m->sim.init_step == m->sim.init_step && m->sim.init_step > 0)
        ok = ERKStepSetInitStep(e, m->sim.init_step) == 0;
    return ok ? 0 : -1;
}

static int cv_create(Run *r)
{
    Model *m = r->m;
    void *c = r->cv = CVodeCreate(CV_BDF, r->ctx);
    int ok = c && CVodeInit(c, sim_rhs, m->t, r->y) == 0 && CVodeSStolerances(c, r->rtol, r->atol) == 0;
    r->A = SUNDenseMatrix(r->n, r->n, r->ctx);
    r->LS = SUNLinSol_Dense(r->y, r->A, r->ctx);
    ok = ok && r->A && r->LS && CVodeSetLinearSolver(c, r->LS, r->A) == 0 && CVodeSetUserData(c, m) == 0 &&
         CVodeSetMaxNumSteps(c, 1000000) == 0 && CVodeSetMaxStep(c, r->hmax) == 0;
    if (ok && r->nzc)
        ok = CVodeRootInit(c, r->nzc, sim_roots) == 0 && CVodeSetNoInactiveRootWarn(c) == 0;
    if (ok && m->sim.init_step == m->sim.init_step && m->sim.init_step > 0)
        ok = CVodeSetInitStep(c, m->sim.init_step) == 0;
    return ok ? 0 : -1;
}

int integ_start(Run *r)
{
    Model *m = r->m;
    double *y = N_VGetArrayPointer(r->y);
    memcpy(y, m->x, (size_t)m->nx * sizeof *y);
    if (!m->nx)
        y[0] = 0;
    if (!r->jx) {
        r->jx = calloc((size_t)r->n, sizeof *r->jx);
        r->jf = calloc((size_t)r->n, sizeof *r->jf);
        if (!r->jx || !r->jf)
            return diag_err(m->diag, m->file, 0, 0, "out of memory setting up the integrator"), -1;
    }
    Cfg *cfg = r->cfg_now = config(r);
    if (!cfg)
        return diag_err(m->diag, m->file, 0, 0, "out of memory setting up the integrator"), -1;
    const Spectrum *sp = &cfg->sp;
    r->hstab = sp->hstab;
    r->bdf = r->solver == SOLVER_BDF || (r->solver == SOLVER_AUTO && sp->stiff);
    if (r->solver == SOLVER_DOPRI && sp->stiff && !r->warned_stiff) {
        r->warned_stiff = 1;
        diag_warn(m->diag, m->file, 0, 0,
                  "at t = %.9g s the model is stiff: a mode at '%s' decays with time constant %.3g s, so "
                  "Dormand-Prince needs steps below %.3g s; without \"solver\": \"dopri\" flange "
                  "integrates such stretches with BDF",
                  m->t, sp->lim_state >= 0 ? state_owner(m, sp->lim_state) : "?", -1 / sp->lim_re, sp->hstab);
    }
    /* a restart in the same method starts with the larger of the step it
     * had reached and the one its error controller last chose in this
     * configuration: its own first-step estimate is cautious, and the last
     * step was cut short by the event (between the edges of a PWM, one step
     * per interval, not two); the error test corrects it where the
     * dynamics changed */
    double hlast = 0;
    int ok, same = r->mem && (r->mem == r->cv) == r->bdf;
    if (same)
        (r->bdf ? CVodeGetLastStep(r->mem, &hlast) : ERKStepGetLastStep(r->mem, &hlast));
    if (r->bdf) {
        ok = r->cv ? CVodeReInit(r->cv, m->t, r->y) == 0 : cv_create(r) == 0;
        r->mem = r->cv;
    } else {
        ok = r->erk ? ERKStepReInit(r->erk, sim_rhs, m->t, r->y) == 0 : erk_create(r) == 0;
        r->mem = r->erk;
    }
    double h = same ? fmax(hlast, cfg->hgood) : 0;
    if (ok && h > 0) {
        h = fmin(h, fmin(r->hmax, r->bdf ? INFINITY : r->hstab));
        ok = (r->bdf ? CVodeSetInitStep(r->mem, h) : ERKStepSetInitStep(r->mem, h)) == 0;
    }
    r->h0 = ok && h > 0 ? h : 0;
    r->fresh = 1;
    r->nfail = 0;
    if (ok)
        (r->bdf ? CVodeGetNumErrTestFails(r->mem, &r->nfail) : ERKStepGetNumErrTestFails(r->mem, &r->nfail));
    if (!ok)
        diag_err(m->diag, m->file, 0, 0, "cannot %s the %s integrator at t = %.9g s",
                 r->mem ? "restart" : "set up", r->bdf ? "BDF" : "Dormand-Prince", m->t);
    return ok ? 0 : -1;
}

/* How much longer the next Dormand-Prince step may be than the last, from
 * the last step's error estimate (err ~ h^5, at 0.9 of the tolerance, at
 * most tenfold): ARKODE's own proposal is not exposed. */
static double erk_growth(Run *r)
{
    if (ERKStepGetEstLocalErrors(r->mem, r->yi) != 0 || ERKStepGetErrWeights(r->mem, r->ywt) != 0)
        return 1;
    N_VProd(r->yi, r->ywt, r->yi);
    double dsm = N_VWrmsNorm(r->yi, r->yone);
    return dsm > 1e-5 ? fmin(10, fmax(1, 0.9 * pow(dsm, -0.2))) : 10;
}

void integ_stepped(Run *r, int chosen)
{
    Cfg *c = r->cfg_now;
    double h = 0;
    long nf = 0;
    if (!c || (r->bdf ? CVodeGetLastStep(r->mem, &h) : ERKStepGetLastStep(r->mem, &h)) != 0)
        return;
    (r->bdf ? CVodeGetNumErrTestFails(r->mem, &nf) : ERKStepGetNumErrTestFails(r->mem, &nf));
    if (chosen)
        c->hgood = r->bdf ? h : h * erk_growth(r);
    else if (nf > r->nfail)      /* cut back on the way to an event: too large here */
        c->hgood = fmin(c->hgood, h);
    r->nfail = nf;
}

void integ_free(Run *r)
{
    if (r->cv) {
        CVodeFree(&r->cv);
        SUNLinSolFree(r->LS);
        SUNMatDestroy(r->A);
    }
    if (r->erk)
        ERKStepFree(&r->erk);
    r->mem = NULL;
    if (r->cfg)
        free(r->cfg->tab);
    free(r->cfg);
    free(r->jx);
    free(r->jf);
}
