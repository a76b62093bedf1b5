/* netla.h: reduction of one topology of a linear physical network to an ODE.
 * Pure linear algebra (LAPACKE); knows nothing of blocks or domains.  The
 * network glue (net.c) stamps elements into a NetSys, calls netla_reduce once
 * per topology and caches the NetRed.  See DESIGN.md, appendix.
 *
 *   C e' = -G e - AL i - Al lam + S u     node balance (ne rows)
 *   Ld i' =  ALᵀ e                        inductive branches (nl)
 *   0     =  Alᵀ e - R u                  constraints (nc)
 *
 * All matrices are dense, row-major, owned by the caller.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_NETLA_H
#define FLANGE_NETLA_H

#include <stddef.h>

/* Domains, for the words of messages only (the algebra is the same). */
enum { NETLA_DOM_GENERIC, NETLA_DOM_ELEC, NETLA_DOM_ROT, NETLA_DOM_TRANS };

typedef struct NetSys {
    int ne;            /* node unknowns (the reference node is not one)      */
    int nl;            /* inductive branches (springs, inductors)            */
    int nc;            /* constraint rows                                    */
    int nu;            /* inputs                                             */
    int ncap, ng;      /* capacitive and conductive branches                 */
    const double *Bc;  /* ne x ncap incidence of capacitive branches (+1/-1) */
    const double *cv;  /* ncap values (J, m, C), > 0                         */
    const double *Bg;  /* ne x ng incidence of conductive branches           */
    const double *gv;  /* ng values (D, 1/R), >= 0                           */
    const double *AL;  /* ne x nl incidence of inductive branches            */
    const double *Ld;  /* nl values (1/c, L), > 0                            */
    const double *Al;  /* ne x nc constraint columns (real coefficients)     */
    const double *S;   /* ne x nu source injection                           */
    const double *R;   /* nc x nu constraint right-hand sides                */
    const double *brk; /* nc: breakaway limit of a stuck friction, or -1     */
    const int *rate_ok;/* nu: 1 if the rate of input k is known (NULL: none). A
                          source that fixes a capacitive node (speed source on an
                          inertia, voltage source across a capacitor) needs it:
                          its through value depends on the input's rate.      */
    /* names for messages (may be NULL entries): who owns what */
    const char *const *node_name;  /* ne: e.g. "Motor.B, Shaft stiffness.A" */
    const char *const *cap_name;   /* ncap: block names                      */
    const char *const *ind_name;   /* nl                                     */
    const char *const *con_name;   /* nc                                     */
    const char *const *in_name;    /* nu: block owning the input             */
    /* domains (NETLA_DOM_*) of the same items, for the words of messages;
     * NULL: generic words */
    const unsigned char *node_dom, *cap_dom, *ind_dom, *con_dom, *in_dom;
} NetSys;

/* The reduced system of one topology:
 *   x' = A x + B u
 *   e   = Pe x + Qe u            lam = Pl x + Ql u + Qld u'
 *   i   = Pi x + Qi u
 * and the projection of a full state onto this topology's coordinates,
 *   x = Te e + Ti i   (energy metric: conserves momentum / charge).       */
typedef struct NetRed {
    int nx, ne, nl, nc, nu;
    double *A, *B;        /* nx x nx, nx x nu */
    double *Pe, *Qe;      /* ne x nx, ne x nu */
    double *Pi, *Qi;      /* nl x nx, nl x nu */
    double *Pl, *Ql, *Qld;/* nc x nx, nc x nu, nc x nu */
    double *Te, *Ti;      /* nx x ne, nx x nl */
    int    *needs_rate;   /* nu: 1 if lam depends on the rate of input k   */
    /* what x means, for messages and physical scaling: for k < nx,
     * kind[k] = 'e' (across of node idx[k]) or 'i' (inductive branch idx[k]) */
    char   *kind;
    int    *idx;
    /* nc: which multipliers the network leaves undetermined.  Redundant
     * constraints (rows the null space W of the constraint matrix reaches)
     * fall into groups g = 1, 2, ... of rows that redundant combinations join
     * (rigid paths in parallel).  lam_free[k] = g: lam_k is in group g and
     * undetermined (a plain constraint that a redundant combination still
     * reaches once the load sharing has fixed the stuck frictions it truly
     * decides: breakaway 0, or holding a motion no plain constraint locks;
     * a friction beside a rigid joint carries 0 only by convention, so the
     * joint's share stays undetermined).  -g: in group g but determined (a
     * stuck friction, or a plain constraint in series with a friction that
     * shares).  0: in no group.  Test "undetermined" as lam_free[k] > 0. */
    int    *lam_free;
    /* Floating parts: directions of the node values along which no branch
     * changes and every constraint holds (an isolated star point, a bridge's
     * AC side while every switch blocks).  Nothing determines their
     * potential: e above has no component along them (phi = 0), and the
     * network glue decides phi where switching conditions depend on it.
     *   F   ne x nf  orthonormal directions
     *   Hf  nf x nu  source injection into them: H u != 0 means a source
     *                drives a part with no path (only a switching element
     *                at its edge can take it up)
     * Spike: when a topology change leaves inductive through values that the
     * new topology cannot carry (an inductor current interrupted), their
     * change di = i_new - i_old comes with a voltage impulse (a speed
     * impulse) at the undamped massless nodes, e_imp = Dsp di (ne x nl):
     * switching elements at those nodes that it forward-biases take the
     * current up. */
    int     nf;
    double *F, *Hf, *Dsp;
} NetRed;

/* Reduce one topology.  Returns 0, or -1 with a message in err that names the
 * blocks involved and says what is wrong (inconsistent constraints, a source
 * fixing a spring, a floating node, ...).  r is zeroed on failure. */
int  netla_reduce(const NetSys *s, NetRed *r, char *err, size_t errlen);
void netla_free(NetRed *r);

/* The error for floating parts that are not allowed (the network glue
 * decides which): directions dir[0..nf) of r flagged (NULL: all).  With
 * drives != 0, names the sources that drive them ("an open source"),
 * otherwise the nodes that float; reader, if not NULL, names who reads the
 * undetermined value. */
void netla_floating_msg(const NetSys *s, const NetRed *r, const int *dir, int drives,
                        const char *reader, char *err, size_t errlen);

#endif
