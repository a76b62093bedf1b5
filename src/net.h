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

#include <stdint.h>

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
    double    *probe;                     /* probe values (cached per evaluation) */
    int        zc_off;                    /* its NET_NZC zero crossings in the model's g */
    int        u_dirty;                   /* a block driving an input was evaluated */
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

/* The block whose output drives network input k (for a block's own drive
 * value, that block), -1 if none; and whether its rate is known. */
int  net_input_block(const Net *n, int k);
int  net_input_rate_ok(const Net *n, int k);

/* Does probe p of network n depend directly on network input k (in the
 * current topology)?  Used to sort blocks. */
int  net_probe_depends(const Net *n, int p, int k);

/* Probe p (of all the network's) from the model's state and the block
 * inputs feeding the network as they are now; evaluated once per
 * evaluation of the model (Model.gen) and cached.  net_probe_rate is its
 * time derivative (input rates as known, else 0). */
double net_probe(Net *n, int p);
double net_probe_rate(Net *n, int p);
/* The size of the terms probe p sums (rate: of its rate's terms), which
 * its round-off is relative to: the scale of its tolerance. */
double net_probe_scale(Net *n, int p, int rate);
/* dx for the network's slot. */
void net_derivs(Net *n, const double *x, double *dx);

/* Zero crossings of the network itself (NET_NZC per network, at
 * n->zc_off in the model's g): a source starting to drive a floating part. */
enum { NET_NZC = 2 };
void net_zc(Net *n, double *g);

/* An event instant.  net_event_begin keeps the inductive through values
 * from before it; after the elements' event callbacks changed modes,
 * net_retopo builds or fetches the new topology (cached) and projects the
 * state onto it through the full (e, i): the capacitive part from the
 * current topology (momentum and charge are conserved, impacts are
 * inelastic), the inductive part from before the instant.  If the state
 * does not fit the topology — an inductor current it would interrupt, or a
 * source driving a floating part — the blocking elements that take it up
 * are forced (their blocking conditions read +inf) and 1 is returned, as
 * for a changed topology, so that another pass switches them; when nothing
 * can take it up, an error names the elements.  Returns 1 if the topology
 * or the forced set changed, 0 if not, -1 on error (reported to m->diag,
 * naming the blocks and the time); 2 when the topology changed which
 * probes depend on which inputs (the blocks must be sorted again).
 * net_event_end clears the instant. */
void net_event_begin(Net *n);
/* At the start of every pass: does the state fit the current topology?
 * Forces blocking elements as described; also, where no potential of a
 * floating part keeps every blocking element at its edge blocked, forces
 * those at the violated ends on and the others off.  1 if it forced
 * anything, 0 if not, -1 on error. */
int  net_event_check(Net *n);
int  net_retopo(Net *n, double *x);
void net_event_end(Net *n);

/* Which probes read which inputs in the current topology, hashed: the
 * blocks' order depends on nothing else of it. */
uint64_t net_deps(const Net *n);

/* The topology cache, for the run's statistics. */
typedef struct NetStats { long built, hits, evicted, cached; size_t bytes; } NetStats;
void net_stats(const Model *m, NetStats *s);

void net_free(Net *n);

#endif
