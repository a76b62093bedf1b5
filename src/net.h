/* net.h: physical networks seen from the engine (implemented in net.c).
 * net.c groups the physical blocks into connected networks, numbers their
 * nodes, stamps every element for the current modes into a NetSys, reduces
 * it with netla_reduce (cached per topology), evaluates probes and state
 * derivatives, and projects the state when the topology changes.
 * The network's reduced state lives in the model's x at [x_off, x_off+nx_max):
 * entries past the current nx are held at 0 with zero derivative.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_NET_H
#define FLANGE_NET_H

#include "model.h"

struct Net {
    int        id;
    int        n_elem;  BlockCtx **elem;  /* its physical blocks            */
    int        n_nodes;                   /* non-reference nodes             */
    char     **node_name;                 /* "Motor.B, Shaft stiffness.A"    */
    int        nu;                        /* inputs: u[0] = 1, then signals  */
    BlockCtx **in_blk;  int *in_port;     /* for k >= 1: which block input   */
    int        nx_max, x_off, nx;         /* state slot in the model's x     */
    int        n_probe;                   /* total probes of its blocks      */
    double    *probe;                     /* current probe values            */
    void      *impl;                      /* net.c's own data (cache, maps)  */
};

/* After every block's setup: build the networks from the physical blocks and
 * the diagram's nodes (blk->node filled by compile.c: each physical port's
 * node number, -1 for the reference; node ids are per model, net.c renumbers
 * them per network).  Reserves state slots starting at m->nx and grows m->nx.
 * Reports errors (a floating network, a domain mismatch) to d. */
int  net_compile(Model *m, DiagList *d);

/* The initial topology of every network, and the initial state in m->x from
 * the elements' initial values (projected; warns when that moves them). */
int  net_start(Model *m, DiagList *d);

/* At the first instant, once inputs are known: warn about every initial
 * value (speed, voltage, spring torque, current) that the network's rigid
 * couplings or sources moved. */
void net_warn_start(Model *m);

/* Does probe p of network n depend directly on network input k (in the
 * current topology)?  Used to sort blocks. */
int  net_probe_depends(const Net *n, int p, int k);

/* Evaluate block b's probes from the state x and the block inputs feeding the
 * network (read through in_blk/in_port at call time). */
void net_eval_probes(Net *n, BlockCtx *b, const double *x);
/* dx for the network's slot. */
void net_derivs(Net *n, const double *x, double *dx);

/* After modes of its elements changed at an event: new topology (cached),
 * state projected through the full (e, i) of the old one.  Returns 1 if the
 * topology changed, 0 if not, -1 on error (reported to m->diag, naming the
 * blocks and the time). */
int  net_retopo(Net *n, double *x);

void net_free(Net *n);

#endif
