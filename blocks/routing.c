/* routing.c: signal routing: Goto and From (tags within one subsystem
 * level, joined by the flattener: compile.c, resolve_goto_from), Selector,
 * and the delays TransportDelay and Memory.
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <stdlib.h>
#include <string.h>

static const PortSpec port1[] = { { "1", 0 } };

/*==== Goto and From ====*/

enum { TAG_TAG, TAG_NP };
static const ParamSpec goto_par[] = {
    { .name = "tag", .kind = PK_STRING, .deflt = NULL, .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "name of the signal; the From blocks with this tag at the same level "
      "(in the same subsystem) read it" },
};
static const ParamSpec from_par[] = {
    { .name = "tag", .kind = PK_STRING, .deflt = NULL, .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "tag of the Goto, at the same level, whose input this block outputs" },
};
_Static_assert(COUNT(goto_par) == TAG_NP && COUNT(from_par) == TAG_NP, "Goto/From parameter tables");

static int tag_ports(BlockCtx *c)
{
    return *blk_ps(c, TAG_TAG) ? 0 : blk_perror(c, TAG_TAG, "must not be empty");
}

/* Its one input is wired by the flattener to the signal of its Goto. */
static int from_ports(BlockCtx *c)
{
    if (tag_ports(c) < 0)
        return -1;
    blk_set_n_in(c, 1);
    blk_set_in_name(c, 0, "goto");
    return 0;
}

static void copy_output(BlockCtx *c)
{
    memcpy(blk_out(c, 0), blk_in(c, 0), (size_t)blk_out_width(c, 0) * sizeof(double));
}

static int copy_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    memcpy(blk_out_rate(c, 0), du, (size_t)blk_out_width(c, 0) * sizeof(double));
    return 0;
}

static const BlockType bt_goto = {
    .name = "Goto", .family = "routing",
    .help = "sends its input to the From blocks with the same tag in this subsystem",
    .in = port1, .n_in = 1,
    .params = goto_par, .n_params = TAG_NP, .flags = BT_GOTO | BT_PURE, .ports = tag_ports,
};

static const BlockType bt_from = {
    .name = "From", .family = "routing",
    .help = "outputs the signal of the Goto with the same tag in this subsystem",
    .out = port1, .n_out = 1,
    .params = from_par, .n_params = TAG_NP, .flags = BT_FROM | BT_FEEDTHROUGH | BT_PURE,
    .ports = from_ports, .output = copy_output, .rate = copy_rate,
};

/*==== Selector: y(k) = u(indices(k)) ====*/

enum { SEL_INDICES, SEL_NP };
static const ParamSpec sel_par[] = {
    { .name = "indices", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = 1, .hi = NAN,
      .unit = "", .help = "elements of the input to output, in order, counted from 1 "
      "([3 1]: the third, then the first; repeats allowed)" },
};
_Static_assert(COUNT(sel_par) == SEL_NP, "Selector parameter table");

static int sel_ports(BlockCtx *c)
{
    int n;
    const double *ix = blk_pv(c, SEL_INDICES, &n);
    if (n == 0)
        return blk_perror(c, SEL_INDICES, "must not be empty");
    for (int k = 0; k < n; k++)
        if (!(ix[k] == floor(ix[k]) && ix[k] <= 1e9))
            return blk_perror(c, SEL_INDICES, "element %d is %g; indices are whole numbers from 1",
                              k + 1, ix[k]);
    return 0;
}

static void sel_widths(BlockCtx *c)
{
    int n;
    blk_pv(c, SEL_INDICES, &n);
    blk_set_out_width(c, 0, n);
}

static int sel_setup(BlockCtx *c)
{
    int n, w = in_width(c, 0);
    const double *ix = blk_pv(c, SEL_INDICES, &n);
    if (w < 0)
        return -1;
    for (int k = 0; k < n; k++)
        if (ix[k] > w)
            return blk_perror(c, SEL_INDICES, "element %d selects element %g, but the input has "
                              "width %d", k + 1, ix[k], w);
    return 0;
}

static void sel_copy(BlockCtx *c, const double *u, double *y)
{
    int n;
    const double *ix = blk_pv(c, SEL_INDICES, &n);
    for (int k = 0; k < n; k++)
        y[k] = u[(int)ix[k] - 1];
}

static void sel_output(BlockCtx *c) { sel_copy(c, blk_in(c, 0), blk_out(c, 0)); }

static int sel_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    sel_copy(c, du, blk_out_rate(c, 0));
    return 0;
}

static const BlockType bt_selector = {
    .name = "Selector", .family = "routing",
    .help = "picks and reorders elements of its input vector",
    .conventions = "indices count from 1: [3 1] is the third element, then the first",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = sel_par, .n_params = SEL_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = sel_ports, .widths = sel_widths, .setup = sel_setup, .output = sel_output,
    .rate = sel_rate,
};

/*==== TransportDelay: y(t) = u(t - delay) ====*/

/* The input's history is taken where the integrator evaluates the
 * zero-crossing functions (the block has one that never crosses): at the
 * end of every accepted step and on its interpolant where it locates a
 * root, never inside a rejected step or at a stage (stage values are not
 * solutions).  Its states integrate the input (x' = u), so the step-size
 * control resolves the input the delay will reproduce.  At an event instant
 * the value before is recorded, and where the input jumps the value after
 * follows at the same time; such a jump (and the start, where the output
 * leaves x0) reappears delay seconds later as an event, announced with
 * next_event and taken by `event`, so the integrator never steps across it.
 * Between points the output is the polynomial through up to three points on
 * either side (error ~ h^5 in the step h), none beyond another block's event
 * instant, where the input may have a corner; beyond the newest point (a
 * delay shorter than the step) extrapolated from the last two.  Before
 * start + delay it is x0.  Without delay it is the input. */
enum { TD_DELAY, TD_X0, TD_NP };
static const ParamSpec td_par[] = {
    { .name = "delay", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "time by which the input is delayed" },
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output until start + delay (scalar or per element)" },
};
_Static_assert(COUNT(td_par) == TD_NP, "TransportDelay parameter table");

enum { TD_KEEP = 64,      /* points kept before the oldest time still needed */
       TD_SIDE = 3 };     /* interpolation points on each side of a query */

typedef struct TdHist {
    int     w;              /* input width */
    double *t, *u;          /* points [head, n): times, w values each */
    unsigned char *brk;     /* per point: taken at an event instant */
    int     head, n, cap;
    double *disc;           /* jumps not yet passed on (and the start), ascending */
    int     nd, capd;
    double  t0;             /* start of the run (first point) */
    int     started;
    double  t_event;        /* the last event instant seen */
    double  done;           /* the jumps up to this time have been passed on */
} TdHist;

static void td_fini(void *p)
{
    TdHist *h = p;
    free(h->t);
    free(h->u);
    free(h->brk);
    free(h->disc);
}

static int td_ports(BlockCtx *c)
{
    double d = blk_p(c, TD_DELAY);
    return isfinite(d) ? 0 : blk_perror(c, TD_DELAY, "must be finite (got %g)", d);
}

static void td_widths(BlockCtx *c) { x0_widths(c, TD_X0); }

static int td_setup(BlockCtx *c)
{
    int n, w = in_width(c, 0);
    blk_pv(c, TD_X0, &n);
    if (w < 0)
        return -1;
    if (n != 1 && n != w)
        return blk_perror(c, TD_X0, "has %d elements but the input has width %d", n, w);
    if (blk_p(c, TD_DELAY) == 0)
        return 0;
    blk_set_feedthrough(c, 0, 0);
    blk_set_nx(c, w);             /* x' = u: see above */
    blk_set_nzc(c, 1);
    TdHist *h = blk_priv_alloc(c, sizeof *h, td_fini);
    if (!h)
        return blk_error(c, "out of memory");
    h->w = w;
    h->t_event = h->done = -INFINITY;
    return 0;
}

static int td_grow(BlockCtx *c, TdHist *h)
{
    if (h->head > 0 && h->head >= h->n / 2) {     /* slide the live part down */
        memmove(h->t, h->t + h->head, (size_t)(h->n - h->head) * sizeof *h->t);
        memmove(h->brk, h->brk + h->head, (size_t)(h->n - h->head));
        memmove(h->u, h->u + (size_t)h->head * h->w, (size_t)(h->n - h->head) * h->w * sizeof *h->u);
        h->n -= h->head;
        h->head = 0;
    }
    if (h->n < h->cap)
        return 0;
    int cap = h->cap ? 2 * h->cap : 256;
    double *t = realloc(h->t, (size_t)cap * sizeof *t), *u = t ? realloc(h->u, (size_t)cap * h->w * sizeof *u) : NULL;
    if (t)
        h->t = t;
    if (u)
        h->u = u;
    unsigned char *b = u ? realloc(h->brk, (size_t)cap) : NULL;
    if (!b)
        return blk_error(c, "out of memory for the delay's history");
    h->brk = b;
    h->cap = cap;
    return 0;
}

static void td_add_disc(TdHist *h, double t)
{
    if (h->nd > 0 && h->disc[h->nd - 1] >= t)
        return;
    if (h->nd == h->capd) {
        int cap = h->capd ? 2 * h->capd : 16;
        double *d = realloc(h->disc, (size_t)cap * sizeof *d);
        if (!d)
            return;   /* the jump is then stepped across instead of located */
        h->disc = d;
        h->capd = cap;
    }
    h->disc[h->nd++] = t;
}

static int td_near(double a, double b) { return fabs(a - b) <= 1e-12 * fmax(1, fabs(b)); }

/* Record u at t.  At an event instant (at_event) a point already taken at
 * that instant is the value before the event: if u differs, u follows it as
 * the value after (two points at one time, both marking the instant), else
 * it is updated.  Otherwise a point at an existing time is a repeat: the
 * newest is updated, an older one left; anything else goes in time order.
 * Then the points no later query can reach are forgotten. */
static void td_record(BlockCtx *c, TdHist *h, double t, const double *u, int at_event)
{
    size_t w = (size_t)h->w;
    if (td_grow(c, h) < 0)        /* room for one more (may move the points down) */
        return;
    int last = h->n - 1;
    if (at_event && last >= h->head && td_near(h->t[last], t)) {
        int pair = last > h->head && h->t[last - 1] == h->t[last];
        h->t[last] = t;
        h->brk[last] = 1;      /* a breakpoint: see td_at */
        if (pair || !memcmp(h->u + last * w, u, w * sizeof *u)) {
            memcpy(h->u + last * w, u, w * sizeof *u);
            return;
        }
    } else {
        int k = last;
        while (k >= h->head && h->t[k] > t)
            k--;
        if (k >= h->head && h->t[k] == t) {
            if (k == last)
                memcpy(h->u + last * w, u, w * sizeof *u);
            return;
        }
        k++;                      /* its place: usually the end */
        memmove(h->t + k + 1, h->t + k, (size_t)(h->n - k) * sizeof *h->t);
        memmove(h->brk + k + 1, h->brk + k, (size_t)(h->n - k));
        memmove(h->u + (k + 1) * w, h->u + k * w, (size_t)(h->n - k) * w * sizeof *h->u);
        h->t[k] = t;
        h->brk[k] = (unsigned char)at_event;
        memcpy(h->u + k * w, u, w * sizeof *u);
        h->n++;
        goto prune;
    }
    h->brk[h->n - 1] = 1;          /* a jump: both sides mark the instant */
    h->t[h->n] = t;
    h->brk[h->n] = 1;
    td_add_disc(h, t);            /* and it reappears delay seconds on */
    memcpy(h->u + (size_t)h->n * w, u, w * sizeof *u);
    h->n++;
prune:;
    double keep = h->n - h->head > TD_KEEP ? h->t[h->n - 1 - TD_KEEP] - blk_p(c, TD_DELAY) : -INFINITY;
    while (h->head + 1 < h->n && h->t[h->head + 1] < keep)
        h->head++;
}

/* The integrator evaluates the zero-crossing functions at the end of every
 * accepted step and where it locates roots (on its accurate interpolant),
 * never inside a rejected step: that is where the history is taken. */
static void td_zc(BlockCtx *c, double *g)
{
    TdHist *h = blk_priv(c);
    double t = blk_t(c);
    g[0] = 1;
    if (h->started)
        td_record(c, h, t, blk_in(c, 0), t == h->t_event);
}

/* Only the value after an event is taken here (stages are not solutions). */
static void td_derivs(BlockCtx *c)
{
    TdHist *h = blk_priv(c);
    memcpy(blk_dx(c), blk_in(c, 0), (size_t)h->w * sizeof(double));
    if (h->started && blk_t(c) == h->t_event)
        td_record(c, h, blk_t(c), blk_in(c, 0), 1);
}

/* Element i of the input at time tq, with the side of a jump at tq chosen by
 * whether it has been passed on. */
static double td_at(const TdHist *h, double tq, int i)
{

    int lo = h->head, hi = h->n - 1;
    if (h->n - h->head == 1 || tq <= h->t[lo])
        return h->u[(size_t)lo * h->w + i];
    if (tq >= h->t[hi]) {         /* beyond the newest point: extrapolate */
        double t1 = h->t[hi - 1], t2 = h->t[hi];
        double y1 = h->u[(size_t)(hi - 1) * h->w + i], y2 = h->u[(size_t)hi * h->w + i];
        return t2 > t1 ? y2 + (y2 - y1) * (tq - t2) / (t2 - t1) : y2;
    }
    while (hi - lo > 1) {         /* t[lo] <= tq < t[hi] */
        int mid = (lo + hi) / 2;
        if (h->t[mid] <= tq)
            lo = mid;
        else
            hi = mid;
    }
    if (h->t[lo] == tq && lo > h->head && h->t[lo - 1] == tq && tq > h->done)
        return h->u[(size_t)(lo - 1) * h->w + i];    /* before the jump */
    /* the polynomial through up to three points on each side, none beyond
     * an event instant (where the input may jump or have a corner: also at
     * this block's own passing-on, which reaches its input through any loop
     * around it), and each
     * at least half the bracket's width from the previous one: after an
     * event the integrator restarts with tiny steps, and points that close
     * would make the polynomial wild */
    int pick[2 * TD_SIDE], np = 0, left[TD_SIDE], right[TD_SIDE], nl = 0, nr = 0;
    double gap = 0.5 * (h->t[hi] - h->t[lo]);
    for (int prev = lo; nl < TD_SIDE - 1 && !h->brk[prev];) {
        int j = prev - 1;
        while (j >= h->head && !h->brk[j] && h->t[prev] - h->t[j] < gap)
            j--;
        if (j < h->head || h->t[prev] - h->t[j] < gap)
            break;
        left[nl++] = prev = j;
    }
    for (int prev = hi; nr < TD_SIDE - 1 && !h->brk[prev];) {
        int j = prev + 1;
        while (j < h->n && !h->brk[j] && h->t[j] - h->t[prev] < gap)
            j++;
        if (j >= h->n || h->t[j] - h->t[prev] < gap)
            break;
        right[nr++] = prev = j;
    }
    for (int k = nl - 1; k >= 0; k--)
        pick[np++] = left[k];
    pick[np++] = lo;
    pick[np++] = hi;
    for (int k = 0; k < nr; k++)
        pick[np++] = right[k];
    double y = 0;
    for (int a = 0; a < np; a++) {
        double l = 1;
        for (int b = 0; b < np; b++)
            if (b != a)
                l *= (tq - h->t[pick[b]]) / (h->t[pick[a]] - h->t[pick[b]]);
        y += l * h->u[(size_t)pick[a] * h->w + i];
    }
    return y;
}

static void td_output(BlockCtx *c)
{
    int n, w = blk_out_width(c, 0);
    const double *x0 = blk_pv(c, TD_X0, &n);
    double *y = blk_out(c, 0), delay = blk_p(c, TD_DELAY);
    TdHist *h = blk_priv(c);
    if (delay == 0) {
        memcpy(y, blk_in(c, 0), (size_t)w * sizeof *y);
        return;
    }
    double tq = blk_t(c) - delay;
    if (td_near(h->done + delay, blk_t(c)))  /* on a jump's time: exactly there */
        tq = h->done;
    for (int k = 0; k < h->nd; k++)
        if (td_near(h->disc[k] + delay, blk_t(c)))
            tq = h->disc[k];
    int before = !h->started || tq < h->t0 || (tq == h->t0 && h->t0 > h->done);
    for (int i = 0; i < w; i++)
        y[i] = before ? el(x0, n, i) : td_at(h, tq, i);
}

/* Jumps reach the output delay seconds after they happened. */
static double td_next(BlockCtx *c)
{
    TdHist *h = blk_priv(c);
    double t = blk_t(c), delay = blk_p(c, TD_DELAY);
    if (!h)
        return INFINITY;
    for (int k = 0; k < h->nd; k++)
        if (h->disc[k] > h->done && !reached(t, h->disc[k] + delay))
            return h->disc[k] + delay;
    return INFINITY;
}

/* At an event instant: points beyond it (the integrator may have stepped
 * past a root it then located) are dropped, the instant is recorded (its
 * first pass sees the values before the event, later ones after) and
 * announced for delay seconds on; jumps due now are passed on. */
static int td_event(BlockCtx *c)
{
    TdHist *h = blk_priv(c);
    if (!h)
        return 0;
    double t = blk_t(c), delay = blk_p(c, TD_DELAY);
    if (!h->started) {
        h->started = 1;
        h->t0 = t;
    }
    while (h->n > h->head && h->t[h->n - 1] > t && !td_near(h->t[h->n - 1], t))
        h->n--;
    int changed = 0, k = 0;
    for (; k < h->nd && reached(t, h->disc[k] + delay); k++) {
        if (h->disc[k] > h->done) {
            h->done = h->disc[k];
            changed = 1;
        }
    }
    if (h->t_event != t) {
        h->t_event = t;
        if (blk_at_start(c))
            td_add_disc(h, t);    /* from x0 to the input, delay seconds on */
    }
    td_record(c, h, t, blk_in(c, 0), 1);
    if (k > 0) {                  /* passed on: forget them */
        memmove(h->disc, h->disc + k, (size_t)(h->nd - k) * sizeof *h->disc);
        h->nd -= k;
    }
    return changed;
}

static const BlockType bt_delay = {
    .name = "TransportDelay", .family = "routing",
    .help = "y(t) = u(t - delay), x0 before; jumps of the input reappear as located events",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = td_par, .n_params = TD_NP, .flags = BT_FEEDTHROUGH | BT_STEP_HOOK,
    .ports = td_ports, .widths = td_widths, .setup = td_setup, .output = td_output,
    .derivs = td_derivs, .zc = td_zc, .event = td_event, .next_event = td_next,
};

/*==== Memory: the input of the previous major time step ====*/

/* As TransportDelay, the block learns of the integrator's accepted steps
 * where the zero-crossing functions are evaluated (one that never crosses):
 * at the end t_n of step n its output moves on, from t_n on and through the
 * next step, to the input at t_(n-1); before t_n (the recorder samples the
 * step just taken) it stays the input at t_(n-2).  The input at t_n is
 * taken where the engine evaluates the derivatives at t_n after the step
 * (its one dummy state), so that it already sees this output.  Evaluations
 * at earlier times (a root being located) are not steps; when an event is
 * located inside the last step, the event instant is that step's end.  x0
 * until the second step. */
enum { MEM_X0, MEM_NP };
static const ParamSpec mem_par[] = {
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output during the first major time step (scalar or per element)" },
};
_Static_assert(COUNT(mem_par) == MEM_NP, "Memory parameter table");

typedef struct MemSt {
    int     w;
    double  t_last;     /* the last accepted step's end (or event instant) */
    double *u_last;     /* the input there */
    double *held;       /* the output from t_last on: the input one step before */
    double *before;     /* the output before t_last */
} MemSt;

static void mem_fini(void *p)
{
    MemSt *s = p;
    free(s->u_last);
    free(s->held);
    free(s->before);
}

static void mem_widths(BlockCtx *c) { x0_widths(c, MEM_X0); }

static int mem_setup(BlockCtx *c)
{
    int n, w = in_width(c, 0);
    const double *x0 = blk_pv(c, MEM_X0, &n);
    if (w < 0)
        return -1;
    if (n != 1 && n != w)
        return blk_perror(c, MEM_X0, "has %d elements but the input has width %d", n, w);
    blk_set_feedthrough(c, 0, 0);
    blk_set_nx(c, 1);
    blk_set_nzc(c, 1);
    MemSt *s = blk_priv_alloc(c, sizeof *s, mem_fini);
    if (!s || !(s->u_last = malloc((size_t)w * sizeof *s->u_last)) ||
        !(s->held = malloc((size_t)w * sizeof *s->held)) || !(s->before = malloc((size_t)w * sizeof *s->before)))
        return blk_error(c, "out of memory");
    s->w = w;
    s->t_last = -INFINITY;
    for (int i = 0; i < w; i++)
        s->before[i] = s->held[i] = s->u_last[i] = el(x0, n, i);
    return 0;
}

static void mem_output(BlockCtx *c)
{
    const MemSt *s = blk_priv(c);
    memcpy(blk_out(c, 0), blk_t(c) >= s->t_last ? s->held : s->before, (size_t)s->w * sizeof *s->held);
}

/* A later time is the end of a new step: the output moves on by one. */
static void mem_zc(BlockCtx *c, double *g)
{
    MemSt *s = blk_priv(c);
    double t = blk_t(c);
    g[0] = 1;
    if (t > s->t_last && s->t_last > -INFINITY) {
        memcpy(s->before, s->held, (size_t)s->w * sizeof *s->held);
        memcpy(s->held, s->u_last, (size_t)s->w * sizeof *s->held);
        s->t_last = t;
    }
}

/* The input at the step's end, with the output already moved on. */
static void mem_derivs(BlockCtx *c)
{
    MemSt *s = blk_priv(c);
    blk_dx(c)[0] = 0;
    if (blk_t(c) == s->t_last)
        memcpy(s->u_last, blk_in(c, 0), (size_t)s->w * sizeof *s->u_last);
}

/* At the start, or at an event located before the last step's end. */
static int mem_event(BlockCtx *c)
{
    MemSt *s = blk_priv(c);
    if (blk_t(c) < s->t_last || s->t_last == -INFINITY)
        s->t_last = blk_t(c);
    return 0;
}

static const BlockType bt_memory = {
    .name = "Memory", .family = "routing",
    .help = "the input of the previous major time step (x0 during the first); no direct feedthrough",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = mem_par, .n_params = MEM_NP, .flags = BT_FEEDTHROUGH | BT_STEP_HOOK,
    .widths = mem_widths, .setup = mem_setup, .output = mem_output, .derivs = mem_derivs,
    .zc = mem_zc, .event = mem_event,
};

const BlockType *const routing_blocks[] = {
    &bt_goto, &bt_from, &bt_selector, &bt_delay, &bt_memory, NULL,
};
