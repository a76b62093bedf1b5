/* sim_int.h: what the run loop (sim.c) and the integrators (integ.c) share.
 * Not for other modules.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_SIM_INT_H
#define FLANGE_SIM_INT_H

#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include "model.h"

enum { SOLVER_AUTO, SOLVER_DOPRI, SOLVER_BDF };

/* Of the user's tolerances, for the integrator's local error. */
#define INTEG_TOL_FRACTION 0.2

enum {
    MAX_PASSES = 64,        /* passes of the event loop at one instant         */
    MAX_SAME_INSTANT = 50,  /* event instants in a row at one time: chattering */
};

typedef struct Run {
    Model      *m;
    SUNContext  ctx;
    N_Vector    y;
    N_Vector    yi;         /* interpolated states for the recording          */
    N_Vector    ywt, yone;  /* error weights; ones (integ.c)                   */
    double     *x0, *f0;    /* state and its rate at the start of the step     */
    double     *x1, *f1;    /* ... at its end                                  */
    double     *xm, *xj;    /* at the midpoint (dense output), at a sample     */
    int         bdf;        /* the method now: BDF, or Dormand-Prince         */
    int         solver;     /* SOLVER_*: the file's choice                     */
    void       *mem;        /* the integrator now: erk or cv                   */
    void       *erk, *cv;   /* both, created when first needed                 */
    SUNMatrix   A;
    SUNLinearSolver LS;
    double      rtol, atol, hmax;
    double      hstab;      /* Dormand-Prince's stable step in this configuration */
    struct CfgCache *cfg;   /* spectra per configuration of modes (integ.c)    */
    struct Cfg *cfg_now;    /* the configuration integrated now                 */
    long        nfail;      /* error-test failures since the (re)start           */
    double      h0;         /* the first step set at the (re)start (0: the integrator's own) */
    int         fresh;      /* no step taken since the (re)start                  */
    double     *jx, *jf;    /* scratch of the Jacobian-vector products          */
    int         warned_stiff;
    int         n;          /* integrator length: max(nx, 1)                   */
    int         nzc;
    int        *roots;
    double      stop;
    double      t_last_event;
    int         same_instant;
    int         ncols;      /* all scopes' columns                              */
    double     *rowbuf;     /* 5 rows of ncols: before, after, midpoint, sample,
                               spare                                        */
    double     *scale;      /* per column: largest magnitude recorded so far     */
    double      tol_rel, tol_abs;   /* of the recorded polyline              */
    unsigned char *cone;    /* per block: a scope depends on it                 */
    struct RecState *rec;   /* record.c                                          */
    double      last_progress;   /* wall time of the last progress line */
    int         progress_shown;
} Run;

/* sim.c */
void sim_state_rate(Model *m, double t, double *x, double *f);   /* f = dx/dt at (t, x) */
int  sim_rhs(double t, N_Vector y, N_Vector ydot, void *user);
int  sim_roots(double t, N_Vector y, double *g, void *user);

/* record.c: what the scopes keep.  rec_now offers the outputs at m->t
 * (the start, kept; or the far side of an event instant); rec_step, after a
 * step to t1 with the outputs evaluated there, samples inside the step and
 * offers its end (at_event: the near side of an instant, held for rec_now);
 * rec_finish keeps what is pending at the end. */
int  rec_start(Run *r);
int  rec_now(Run *r, int force);
int  rec_step(Run *r, double t1, int at_event);
int  rec_finish(Run *r);
void rec_free(Run *r);

/* integ.c: (re)start the integration at m->t from m->x with the method the
 * configuration of modes calls for (its spectrum: stable step, stiffness);
 * the first call creates what is needed. */
int  integ_start(Run *r);
/* After each accepted step: chosen when the error controller chose its
 * length (not cut to reach an event or a stop time). */
void integ_stepped(Run *r, int chosen);
void integ_free(Run *r);

#endif
