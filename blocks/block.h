/* block.h: the block descriptor and the accessor API that block code uses.
 * A block type is one const BlockType; its ParamSpec table is the only place
 * its parameters exist.  Blocks never see the engine's structures: they get
 * everything through an opaque BlockCtx (implemented in src/blkctx.c).
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_BLOCK_H
#define FLANGE_BLOCK_H

#include <math.h>
#include <stddef.h>

#define COUNT(a) ((int)(sizeof(a) / sizeof((a)[0])))

typedef struct BlockCtx BlockCtx;   /* engine-owned, opaque to blocks */
typedef struct NetBuild NetBuild;   /* network stamp builder (src/net.c) */

/*---- parameters ----*/

typedef enum {
    PK_EXPR,      /* number, vector or matrix: JSON number/array or expression string */
    PK_BOOL,      /* JSON true/false, or an expression (nonzero = true)              */
    PK_STRING,    /* literal JSON string, not evaluated (Sum signs "+-+")            */
    PK_CHOICE,    /* literal string out of .choices ("sin|cos|abs")                  */
    PK_STRLIST,   /* JSON array of strings (Scope plot labels)                       */
    PK_STRLIST2,  /* JSON array whose items are arrays of strings or null            */
} ParamKind;

typedef enum {
    PS_SCALAR,    /* exactly one element                          */
    PS_VECTOR,    /* row or column vector (a scalar is allowed)   */
    PS_ANY,       /* any matrix                                   */
    PS_ANY_AUTO,  /* any matrix; a NaN (null) element means "automatic" */
} ParamShape;

typedef struct ParamSpec {
    const char *name;     /* as written in diagrams: "J"                       */
    ParamKind   kind;
    const char *deflt;    /* default as text (expression or string); NULL = required */
    ParamShape  shape;    /* PK_EXPR only                                       */
    double      lo, hi;   /* inclusive bounds on every element; NAN = none.  Every
                             element is finite, except that +-INFINITY as a bound
                             makes infinity a value (a limit that is absent)    */
    const char *unit;     /* "kg*m^2"; "" if dimensionless                      */
    const char *help;     /* one line for `flange blocks NAME`                  */
    const char *choices;  /* PK_CHOICE: "sin|cos|abs"                           */
} ParamSpec;

/*---- ports ----*/

typedef enum { DOM_NONE, DOM_ELEC, DOM_ROT, DOM_TRANS, DOM_N } Domain;

typedef struct PortSpec {
    const char *name;     /* "u", "y", "T"                                      */
    int         width;    /* >0 fixed, 0 = inherited / inferred                 */
} PortSpec;

typedef struct PhysPortSpec {
    const char *name;     /* "A" (unmarked), "B" (marked), "p", "n", ...        */
    Domain      dom;
} PhysPortSpec;

/*---- descriptor ----*/

enum {                              /* BlockType.flags                         */
    BT_FEEDTHROUGH   = 1u << 0,     /* outputs read inputs directly (all inputs) */
    BT_PHYSICAL      = 1u << 1,     /* has physical ports and a stamp callback   */
    BT_PROBE_STATIC  = 1u << 2,     /* physical block whose outputs do not read probes
                                       (only its states/modes): not feedthrough    */
    BT_MAY_FLOAT     = 1u << 3,     /* physical ports may be left unconnected      */
    BT_SCOPE         = 1u << 4,     /* records its inputs (Scope)                  */
    BT_SUBSYSTEM     = 1u << 5,     /* expanded by the flattener, never compiled   */
    BT_REFERENCE     = 1u << 6,     /* its one physical port is the reference node */
    BT_PURE          = 1u << 9,     /* outputs are a function of inputs, parameters,
                                       modes and discrete states only (not of time or
                                       continuous states): fed by discrete blocks, it
                                       is evaluated only at their hits and at events */
    BT_GOTO          = 1u << 7,     /* Goto/From: the flattener joins them by their */
    BT_FROM          = 1u << 8,     /*   string parameter "tag" (compile.c)          */
    BT_STEP_HOOK     = 1u << 10,    /* learns of accepted steps in its zc callback,
                                       where its outputs or what its derivs take may
                                       move on: nothing evaluated before is reused */
};

typedef struct BlockType {
    const char          *name;      /* unique type name: "Gain"                   */
    const char          *family;    /* "signal", "rotational", ...                */
    const char          *help;      /* one line                                   */
    /* Signs, directions and units that could surprise (which way a source
     * drives, what a sensor measures, a ratio's sense, rad/s against Hz):
     * one per line, lines separated by '\n', printed by `flange blocks NAME`
     * and listed in docs/diagram-format.md.  NULL: nothing to say. */
    const char          *conventions;
    const PortSpec      *in;   int n_in;     /* default signal inputs             */
    const PortSpec      *out;  int n_out;    /* default signal outputs            */
    const PhysPortSpec  *phys; int n_phys;   /* physical ports                    */
    const ParamSpec     *params; int n_params;
    unsigned             flags;

    /* All callbacks are optional; NULL means "nothing to do" and the engine
     * supplies the default.  Those returning int return 0 or -1 after
     * blk_error()/blk_perror(). */

    /* After parameters are evaluated: cross-parameter checks and variable port
     * counts (blk_set_n_in, blk_set_in_name, ...). */
    int  (*ports)(BlockCtx *c);
    /* Width inference, called repeatedly until nothing changes: set output
     * widths from known input widths (blk_in_width returns 0 while unknown).
     * Default: every output whose spec width is 0 gets the largest known
     * input width (scalars broadcast); fixed spec widths are used as they are. */
    void (*widths)(BlockCtx *c);
    /* After widths are fixed: check them, declare states, zero crossings,
     * modes, sample time, per-input feedthrough. */
    int  (*setup)(BlockCtx *c);
    /* Initial values of x, d, modes (all zeroed before). */
    int  (*init)(BlockCtx *c);
    /* y = g(t, x, d, mode, u).  Called in minor steps too: only read state. */
    void (*output)(BlockCtx *c);
    /* dx = f(t, x, d, mode, u). */
    void (*derivs)(BlockCtx *c);
    /* Discrete update at this block's sample hits, after all outputs. */
    void (*update)(BlockCtx *c);
    /* Zero-crossing functions g[0..n_zc-1]: a sign change means an event. */
    void (*zc)(BlockCtx *c, double *g);
    /* At an event instant: look at inputs/states/probes, change modes or
     * reset states.  Return 1 if anything changed, 0 otherwise. */
    int  (*event)(BlockCtx *c);
    /* Next scheduled event strictly after blk_t(c), or INFINITY. */
    double (*next_event)(BlockCtx *c);
    /* Time derivative of the outputs, for smooth outputs only (Sine, Ramp,
     * Gain, ...): lets a network use the rate of a source input.  Inputs'
     * rates are read with blk_in_rate.  Return -1 if not available. */
    int  (*rate)(BlockCtx *c);
    /* Physical blocks: stamp branches for the current modes (see NetBuild). */
    int  (*stamp)(BlockCtx *c, NetBuild *nb);
} BlockType;

/*---- accessors: parameters ----*/

double              blk_p(const BlockCtx *c, int idx);            /* first element   */
const double       *blk_pv(const BlockCtx *c, int idx, int *n);   /* all, row-major  */
void                blk_pdims(const BlockCtx *c, int idx, int *rows, int *cols);
int                 blk_pbool(const BlockCtx *c, int idx);
const char         *blk_ps(const BlockCtx *c, int idx);           /* PK_STRING/CHOICE */
int                 blk_pchoice(const BlockCtx *c, int idx);      /* index in choices */
const char *const  *blk_plist(const BlockCtx *c, int idx, int *n);
/* PK_STRLIST2: item k (NULL, *n = 0 when the item is null or absent) */
const char *const  *blk_plist2(const BlockCtx *c, int idx, int k, int *n);
int                 blk_pgiven(const BlockCtx *c, int idx);       /* set in the file  */

/* In .setup only: string parameter idx compiled as a scalar expression of
 * the input vector `var` of n elements (var(1) .. var(n)) with the model's
 * variables visible, for ex_prog_eval (src/expr.h); free with ex_prog_free.
 * NULL after an error pointing into the text. */
typedef struct ExProg ExProg;
ExProg             *blk_pprog(BlockCtx *c, int idx, const char *var, int n);

/*---- accessors: identity and diagnostics ----*/

const char *blk_name(const BlockCtx *c);                 /* hierarchical path */
/* A file name written in the block's diagram, resolved as that diagram's
 * own paths are (relative to its directory); malloc'ed. */
char       *blk_path(const BlockCtx *c, const char *name);
/* Errors name the file, the block (and its index) and, for blk_perror, the
 * parameter.  Both return -1.  At run time they also stop the simulation. */
int  blk_error(BlockCtx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int  blk_perror(BlockCtx *c, int idx, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
void blk_warn(BlockCtx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/*---- accessors: ports ----*/

void        blk_set_n_in(BlockCtx *c, int n);            /* names default to "1".."n" */
void        blk_set_in_name(BlockCtx *c, int k, const char *name);   /* copied */
void        blk_set_in_width(BlockCtx *c, int k, int w);  /* a required width */
void        blk_set_n_out(BlockCtx *c, int n);
void        blk_set_out_name(BlockCtx *c, int k, const char *name);
int         blk_n_in(const BlockCtx *c);
int         blk_n_out(const BlockCtx *c);
int         blk_in_width(const BlockCtx *c, int k);       /* 0 while unknown */
int         blk_out_width(const BlockCtx *c, int k);
void        blk_set_out_width(BlockCtx *c, int k, int w);
void        blk_set_feedthrough(BlockCtx *c, int k, int yes);  /* input k; default from flag */
int         blk_in_connected(const BlockCtx *c, int k);
const double *blk_in(const BlockCtx *c, int k);
const double *blk_in_rate(const BlockCtx *c, int k);      /* NULL if not available */
double       *blk_out(BlockCtx *c, int k);
double       *blk_out_rate(BlockCtx *c, int k);           /* written by .rate */

/*---- accessors: drive values (NB_SELF) ----*/

void    blk_set_ndrive(BlockCtx *c, int n);   /* in setup                        */
double *blk_drive(BlockCtx *c);               /* n values, set in output         */
double *blk_drive_rate(BlockCtx *c);          /* their rates, set by .rate if it knows them */
void    blk_set_drive_rates(BlockCtx *c, int known);   /* in setup: the rate callback sets them */

/*---- accessors: states, modes, time ----*/

void    blk_set_nx(BlockCtx *c, int n);      /* continuous states     */
void    blk_set_nd(BlockCtx *c, int n);      /* discrete states       */
void    blk_set_nmode(BlockCtx *c, int n);   /* integer modes         */
void    blk_set_nzc(BlockCtx *c, int n);     /* zero-crossing functions */
void    blk_set_sample(BlockCtx *c, double period, double offset);
double *blk_x(BlockCtx *c);
double *blk_dx(BlockCtx *c);
double *blk_d(BlockCtx *c);
int    *blk_mode(BlockCtx *c);
int     blk_nx(const BlockCtx *c);
/* Block-private memory (history buffers, tables, compiled expressions):
 * zeroed, kept until the model is freed, when fini (may be NULL) is called
 * on it first.  blk_priv returns it, NULL before the allocation. */
void   *blk_priv_alloc(BlockCtx *c, size_t size, void (*fini)(void *));
void   *blk_priv(const BlockCtx *c);
/* In .setup or .init: this block reads its inputs' rates (blk_in_rate) in
 * output, derivs or zc, so the engine evaluates rates at every evaluation. */
void    blk_use_in_rates(BlockCtx *c);
double  blk_t(const BlockCtx *c);
double  blk_period(const BlockCtx *c);
int     blk_hit(const BlockCtx *c);          /* at this block's sample hit (output/update) */
int     blk_event_pass(const BlockCtx *c);   /* 0 on the first pass at an instant */
int     blk_at_start(const BlockCtx *c);     /* the initial event at t = start */
/* Within an instant (sample hits, event passes): what a block sees then may
 * already be after a jump; outside, the values on the way to it. */
int     blk_in_instant(const BlockCtx *c);
double  blk_reltol(const BlockCtx *c);

/*---- physical networks ----*/

/* Terminals of a stamp: a physical port, an element-internal node, or the
 * reference of the port's domain (ground / reference frame). */
#define NB_REF       (-1)
#define NB_PORT(k)   (k)
#define NB_INNER(k)  (1000 + (k))
/* As the `in` of a source or constraint: the block's own drive value k
 * (blk_drive), which it computes in its output callback from its states —
 * how a machine with its own equations (a PMSM's currents, its torque) acts
 * on the network it sits in. */
#define NB_SELF(k)   (-100 - (k))

/* Signs: a branch's through variable leaves terminal a and enters b; stamp
 * two-flange elements with a = unmarked, b = marked and the through variable
 * is PLECS's torque/force (unmarked -> marked).  Inputs: `in` is a signal
 * input port of this block (element 0), or -1 for none. */
void nb_cap(NetBuild *nb, int a, int b, double c, double v0);   /* c d(ea-eb)/dt, v0 = ea-eb at start */
void nb_cond(NetBuild *nb, int a, int b, double g);             /* through = g (ea - eb)  */
int  nb_ind(NetBuild *nb, int a, int b, double L, double i0);   /* L di/dt = ea - eb; id  */
int  nb_src(NetBuild *nb, int a, int b, int in, double k, double k0); /* through = k u + k0; id */
/* Ideal constraint: sum coef[j] e(term[j]) = k u + k0.  Its multiplier
 * leaves the terminals with the same coefficients.  Returns an id. */
int  nb_con(NetBuild *nb, int n, const int *term, const double *coef,
            int in, double k, double k0);
/* A constraint that is a stuck friction with breakaway limit brk >= 0:
 * redundant ones share their load in proportion to their limits. */
void nb_con_limit(NetBuild *nb, int con, double brk);
/* Probes: linear functionals of the network solution that the block reads
 * back with blk_probe().  Declare the same number in every mode. */
int  nb_probe(NetBuild *nb);
void nb_pe(NetBuild *nb, int p, int term, double coef);   /* += coef * e(term) */
void nb_pi(NetBuild *nb, int p, int ind, double coef);    /* += coef * i(ind)  */
void nb_pl(NetBuild *nb, int p, int con, double coef);    /* += coef * lambda(con) */
void nb_ps(NetBuild *nb, int p, int src, double coef);    /* += coef * through of src */
void nb_pk(NetBuild *nb, int p, double k0);               /* += k0 */
/* Probe p (node terms and a constant only) is a blocking condition in this
 * mode: the element blocks while it is <= 0 (a diode's forward voltage
 * minus Vf while off).  Where a part of the network floats behind blocking
 * elements (an isolated star point, a bridge whose switches all block), the
 * network decides its potential from these conditions; and it reads +inf
 * when the network needs the element to conduct at an event (an inductor
 * current that would be interrupted, a source driving a floating part). */
void nb_margin(NetBuild *nb, int p);

/* In .ports: physical port k is tied to the reference inside the block
 * ("second flange connected to the reference frame"); connecting it is an
 * error.  Its stamp terminal NB_PORT(k) then means the reference. */
void blk_phys_off(BlockCtx *c, int k);
int  blk_phys_connected(const BlockCtx *c, int k);

double blk_probe(const BlockCtx *c, int p);       /* value now               */
double blk_probe_rate(const BlockCtx *c, int p);  /* d/dt (input rates as known, else 0) */
double blk_probe_scale(const BlockCtx *c, int p); /* size of the terms it sums: its round-off
                                                     is relative to it */
double blk_probe_rate_scale(const BlockCtx *c, int p);   /* the same of its rate */

#endif
