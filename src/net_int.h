/* net_int.h: what the network glue's two files share (not for other
 * modules).  net.c builds networks from the blocks' stamps (the builder API
 * of blocks/block.h), numbers nodes and inputs, and starts them; net_topo.c
 * turns one combination of modes into a reduced topology, caches it, and
 * evaluates probes, rates, derivatives, floating parts and the switching
 * decisions that belong to the network as a whole.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_NET_INT_H
#define FLANGE_NET_INT_H

#include <stdint.h>

#include "net.h"

/*---- what one stamp of all elements produced ----*/

typedef struct { int a, b, owner; double v, v0; } Branch;     /* cap, cond, ind */
typedef struct { int a, b, u, owner; double k, k0; } Source;  /* u: network input, 0 = none */
typedef struct { int t0, nt, u, owner; double k, k0, brk; } Constraint;
typedef struct { int node; double coef; } CTerm;
typedef struct { int probe; char kind; int idx; double coef; } PTerm;   /* kind: e i l s k */
typedef struct { int elem, key, node; } Extra;   /* lazily numbered node */

struct NetBuild {
    Net      *n;
    int       learning;     /* the first stamp: may add nodes and inputs */
    int       failed;
    int       elem;         /* the element stamping now */
    BlockCtx *b;
    int       e_nind, e_nprobe;   /* its counts so far */
    Branch   *cap, *cond, *ind;
    int       ncap, ncond, nind, ccap, ccond, cind;
    Source   *src;        int nsrc, csrc;
    Constraint *con;      int ncon, ccon;
    CTerm    *ct;         int nct, cct;
    PTerm    *pt;         int npt, cpt;
    int      *marg;       int nmarg, cmarg;   /* blocking conditions (global probes) */
};

/* One reduced topology with the rows of every probe over it. */
typedef struct Topo {
    int     *key;
    uint64_t hash;
    NetRed   r;
    double  *cx, *cu, *cud;     /* probe rows: n_probe x nx, x nu, x nu */
    uint64_t *pin;              /* per probe: the inputs it reads directly (bit k % 64) */
    double  *cf;                /* n_probe x nf: on the floating directions */
    int      nmarg, *marg;      /* blocking conditions: probe indices */
    double  *me;                /* nmarg x ne: their coefficients on the node values */
    int      nphi;              /* floating directions the blocking conditions span */
    unsigned char *through;     /* per probe: reads through values (else across) */
    unsigned char *undet;       /* per probe: reads a potential nothing decides */
    double  *Vphi;              /* nf x nphi: an orthonormal basis of them */
    int      inject;            /* some source drives a floating direction (Hf != 0) */
    uint64_t deps;              /* which probes read which inputs, hashed */
    size_t   bytes;             /* memory held, for the cache's bound */
    unsigned long used;         /* last use, for least-recently-used eviction */
    struct Topo *next;          /* hash chain */
} Topo;

typedef struct Impl {
    Model    *m;
    int      *port0;      /* per element: its first entry in port_node */
    int      *port_node;  /* per port: local node, -1 reference, -2 numbered on use */
    Extra    *extra;  int n_extra, c_extra;
    int      *e_nind;     /* per element: inductive branches of its first stamp */
    int       nkey;
    int      *key;        /* scratch: the current modes */
    unsigned char *node_dom;   /* per node: NETLA_DOM_* */
    /* the topology cache: hash chains, and the memory it holds */
    Topo    **htab;   int hcap, n_topo;
    size_t    bytes;
    unsigned long clock;
    Topo     *cur;
    /* per evaluation (the model's generation): inputs, state rate, phi */
    unsigned long gen_u, gen_xd, gen_phi, gen_phid;
    unsigned long *pgen;  /* per probe: the generation of n->probe[p] */
    double   *u, *ud, *xd, *phi, *phid;
    double   *u2, *ud2;          /* the inputs read again within an evaluation */
    double   *e, *i, *tmp;       /* scratch */
    /* an event instant: the inductive through values before it, and the
     * blocking conditions the network forces (they read +inf) */
    int       snap;
    double   *i0;
    double    iscale;     /* largest inductive through value seen at an instant */
    double    escale;     /* largest across value seen at an instant */
    /* phi's centre: t* (< 0: no phi keeps every condition blocked), its
     * tolerance, and per blocking condition whether it binds there (1) or
     * lies on the floating part without binding (-1) */
    double    phi_t, phi_tol;
    int      *phi_bind, c_bind;
    unsigned char *forced;
    NetBuild  nb;
} Impl;

/*---- shared helpers (net.c) ----*/

void *net_xcalloc(size_t n, size_t size);     /* aborts on out of memory */
void *net_grow(void *p, int *cap, int need, size_t size);
#define NET_PUSH(arr, n, cap) \
    ((arr) = net_grow((arr), &(cap), (n) + 1, sizeof *(arr)), memset(&(arr)[n], 0, sizeof *(arr)), &(arr)[(n)++])
int  net_stamp_all(Net *n, int learning);
void net_read_inputs(const Net *n, double *u, double *ud);
const OutPort *net_driver(const Net *n, int k);
Domain net_elem_dom(const BlockCtx *b);
/* y (+)= A x, A rows x cols */
void net_gemv(const double *A, int rows, int cols, const double *x, double *y, int add);

/*---- net_topo.c, for net.c ----*/

void  net_fill_key(const Net *n, int *key);
/* The topology of the modes in key, cached or built; old_key: the modes
 * before a switching instant, for messages (NULL at the start). */
Topo *net_topo_get(Net *n, const int *old_key);
void  net_full_state(const Net *n, const Topo *t, const double *x, const double *u, double *e, double *i);
void  net_project(Net *n, const Topo *t, const double *e, const double *i, double *xs);
void  net_topo_free_all(Net *n);
void  net_cache_reset(void);

#endif
