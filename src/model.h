/* model.h: the compiled model, shared by the engine's stages (compile.c,
 * blkctx.c, net.c, sim.c, main.c).  Blocks never include this file; they see
 * only blocks/block.h.  One Model owns everything it points to.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_MODEL_H
#define FLANGE_MODEL_H

#include "block.h"
#include "diag.h"
#include "dgm.h"
#include "expr.h"
#include "netla.h"
#include "trace.h"

typedef struct Model Model;
typedef struct Net Net;

typedef struct PVal {            /* one evaluated parameter */
    ExVal   v;                   /* PK_EXPR, PK_BOOL                       */
    char   *s;                   /* PK_STRING, PK_CHOICE                   */
    int     choice;              /* PK_CHOICE                              */
    char  **list;  int n_list;   /* PK_STRLIST; PK_STRLIST2: items below   */
    char ***list2; int *n2;      /* PK_STRLIST2: list2[k] (NULL = null)    */
    int     given;               /* written in the file or --set           */
    int     from_set;            /* the value is --set's, not the file's   */
    DgLoc   loc;
} PVal;

typedef struct InPort {
    char   *name;
    int     width;               /* resolved width (0 while unknown)       */
    int     req_width;           /* required by the block, 0 = any         */
    int     src_blk, src_port;   /* driving output; -1 if unconnected      */
    int     feedthrough;
    DgLoc   loc;                 /* the signal that drives it              */
} InPort;

typedef struct OutPort {
    char   *name;
    int     width;
    double *y;                   /* width values                            */
    double *ydot;                /* width values, valid when rate_ok        */
    int     rate_ok;
    int     n_dest;              /* inputs it drives                        */
} OutPort;

/* A block instance.  BlockCtx is this struct: blocks get a pointer to it
 * and use the accessors of block.h (blkctx.c). */
struct BlockCtx {
    const BlockType *type;
    Model  *m;
    char   *path;                /* "Electric Drive/PMSM"                   */
    const char *file;            /* the diagram file it was written in      */
    int     index;               /* its position in that file's blocks[]    */
    DgLoc   loc;
    PVal   *p;                   /* type->n_params                          */
    int     n_in, n_out;
    InPort *in;
    OutPort *out;
    int     nx, nd, nmode, nzc;
    int     x_off, zc_off;       /* into the model's x / g vectors          */
    double *d;
    int    *mode;
    double  period, offset;      /* sample time; period 0 = continuous      */
    int     hit;                 /* inside output/update at a sample hit    */
    double  next_hit;
    /* physical blocks */
    int     n_phys;
    int    *node;                /* per port: node id in its Net, -1 = reference */
    unsigned char *phys_off;     /* 0 connected, 1 tied to the reference by the
                                    block, 2 left floating (BT_MAY_FLOAT)    */
    Net    *net;
    Net   **feeds;  int n_feeds; /* networks one of its outputs or drive values is an input of */
    int     probe0, n_probes;    /* this block's probes in net->probe[]      */
    int     ndrive;              /* its own drive values (NB_SELF)           */
    double *drive, *drive_rate;
    int     drive_rate_ok;
    int     order;               /* position in the schedule                 */
    void   *priv;                /* blk_priv_alloc, freed with the model     */
    void  (*priv_fini)(void *);
    const ExScope *scope;        /* its parameters' scope, during .setup only */
};

struct Model {
    char      *name;
    char      *file;
    Diagram   *dg;               /* kept for messages                        */
    ExScope   *vars;             /* model workspace                          */
    DgSim      sim;              /* settings after --stop                    */
    BlockCtx  *blk;   int n_blk; /* flattened, in file order                 */
    int       *sched; int n_sched;   /* output order (indices into blk)     */
    int        nx, nzc;          /* global continuous states, zero crossings */
    double    *x, *dx;           /* current state and derivative buffers     */
    double     t;
    int        at_start, event_pass;
    int        in_instant;   /* within process_instant: hits and the event loop */
    Net      **net;   int n_net;
    ScopeRec  *scope; int n_scope;   /* one per Scope block, in blk order   */
    int       *scope_blk;
    DiagList  *diag;
    int        failed;           /* a runtime error was reported             */
    int        need_rates;       /* a network topology uses input rates: the
                                    engine calls .rate callbacks after outputs */
    unsigned long gen;           /* evaluation count: probes are cached per value */
    unsigned char *evonly;       /* per block: outputs change only at hits and events (sim.c) */
    /* the last evaluation within the run (sim.c): every output is that of
     * (ev_t, ev_x) while gen == ev_gen, and ev_f its state rate if ev_f_ok */
    double    *ev_x, *ev_f, ev_t;
    unsigned long ev_gen;
    int        ev_f_ok;
    struct SchedCache *sched_cache;   /* orders by dependency signature (sched.c) */
    /* run statistics */
    long       n_steps, n_events, n_topologies, n_topo_hits, n_topo_evicted;
};

/*---- compile.c: Diagram -> Model ----*/

typedef struct SetArg { const char *lhs, *expr; } SetArg;   /* --set LHS=EXPR */

/* Evaluate init script, variables, --set overrides; flatten subsystems;
 * evaluate parameters; connect; infer widths; set up blocks and networks;
 * sort.  NULL after reporting errors to d. */
Model *model_compile(Diagram *dg, const SetArg *set, int n_set, DiagList *d);
void   model_free(Model *m);
/* Re-sort after a network's input->output structure grew (a new topology). */
int    model_resort(Model *m);
void   sched_cache_free(Model *m);

/*---- sched.c ----*/
int    sched_sort(Model *m, DiagList *d);   /* 0, or -1 naming an algebraic loop */
void   sched_mark_rates(Model *m);          /* OutPort.rate_ok from .rate callbacks */

/*---- sim.c ----*/

typedef struct SimOpts {
    double stop;                 /* NAN: from the file                        */
    double reltol, abstol, max_step;   /* 0 or NAN: from the file            */
    int    progress;             /* show progress on stderr                   */
} SimOpts;
int sim_run(Model *m, const SimOpts *o);   /* 0 or -1 after reporting */

/*---- blkctx.c (engine side) ----*/
void blk_eval_outputs(Model *m, BlockCtx *b);   /* the block's output callback */
void blk_eval_rate(BlockCtx *b);               /* its rate callback (it has one) */

#endif
