/* nonlinear.c: nonlinear signal blocks: MinMax, Fcn, Lookup1D, Lookup2D,
 * DeadZone, Relay, RateLimiter, LogicalOperator.
 *
 * Corners and jumps are located as events the way signal.c does it: the
 * output is computed from modes, continuous zero-crossing functions tell the
 * integrator where a mode must change, and `event` decides the modes at the
 * located instant, using the input's rate (where known) for a value that
 * sits exactly on its threshold, else marking the crossing tied.
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "expr.h"

static const PortSpec port1[] = { { "1", 0 } };
static const PortSpec ports2[] = { { "1", 0 }, { "2", 0 } };
static const PortSpec y1_port[] = { { "1", 1 } };

/* Inputs 0..n-1 broadcast element-wise: their common width, or -1 after an
 * error naming two that clash. */
static int common_width(BlockCtx *c, int n)
{
    int w = 1, wk = 0;
    for (int k = 0; k < n; k++) {
        int m = in_width(c, k);
        if (m < 0)
            return -1;
        if (m == 1)
            continue;
        if (w != 1 && m != w)
            return blk_error(c, "input %d has width %d but input %d has width %d; element-wise "
                             "inputs must have the same width or be scalars", k + 1, m, wk + 1, w);
        w = m;
        wk = k;
    }
    return w;
}

/* Output width of an element-wise block over n inputs, set once final. */
static void ew_widths(BlockCtx *c, int n)
{
    int w = 0, all = 1;
    for (int k = 0; k < n; k++) {
        int m = blk_in_width(c, k);
        all &= m > 0;
        w = m > w ? m : w;
    }
    if (w > 1 || (all && w == 1))
        blk_set_out_width(c, 0, w);
}

/* A count parameter: an integer in [1, max]; -1 after an error. */
static int count_param(BlockCtx *c, int idx, int max)
{
    double n = blk_p(c, idx);
    if (!(n >= 1 && n <= max && n == floor(n)))
        return blk_perror(c, idx, "must be a whole number from 1 to %d (got %g)", max, n);
    return (int)n;
}

/*==== MinMax ====*/

/* One input: the min or max of its elements (a scalar); several: element by
 * element.  The output is the selected candidate, located as events: per
 * output element i (K candidates) mode[i (K+1)] is the selected index and
 * mode[i (K+1) + 1 + j] the tie of zc[i K + j] = s (c_sel - c_j), s = +1 for
 * max and -1 for min, which turns negative when candidate j takes over. */
enum { MM_FUNCTION, MM_INPUTS, MM_NP };
static const ParamSpec mm_par[] = {
    { .name = "function", .kind = PK_CHOICE, .deflt = "max", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "the smallest or the largest value", .choices = "min|max" },
    { .name = "inputs", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = 1, .hi = 1000,
      .unit = "", .help = "number of inputs: 1 reduces the elements of its input to one value; "
      "more compare element by element (scalars broadcast)" },
};
_Static_assert(COUNT(mm_par) == MM_NP, "MinMax parameter table");

static int mm_ports(BlockCtx *c)
{
    int n = count_param(c, MM_INPUTS, 1000);
    if (n < 0)
        return -1;
    blk_set_n_in(c, n);
    return 0;
}

static void mm_widths(BlockCtx *c)
{
    if (blk_n_in(c) == 1)
        blk_set_out_width(c, 0, 1);
    else
        ew_widths(c, blk_n_in(c));
}

static int mm_cands(const BlockCtx *c) { return blk_n_in(c) == 1 ? blk_in_width(c, 0) : blk_n_in(c); }

static int mm_setup(BlockCtx *c)
{
    int w = blk_n_in(c) == 1 ? in_width(c, 0) : common_width(c, blk_n_in(c));
    if (w < 0)
        return -1;
    int k = mm_cands(c);
    w = blk_out_width(c, 0);
    blk_set_nmode(c, w * (k + 1));
    blk_set_nzc(c, w * k);
    return 0;
}

/* Candidate j of output element i, signed so that the selected one is the
 * largest; its rate likewise (0 where not known). */
static double mm_cand(const BlockCtx *c, int i, int j, double *rate)
{
    int sg = blk_pchoice(c, MM_FUNCTION) == 0 ? -1 : 1;
    if (blk_n_in(c) == 1) {
        *rate = sg * in_rate_el(c, 0, j);
        return sg * blk_in(c, 0)[j];
    }
    *rate = sg * in_rate_el(c, j, i);
    return sg * el(blk_in(c, j), blk_in_width(c, j), i);
}

static void mm_output(BlockCtx *c)
{
    int k = mm_cands(c), sg = blk_pchoice(c, MM_FUNCTION) == 0 ? -1 : 1;
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0), r;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = sg * mm_cand(c, i, m[i * (k + 1)], &r);
}

static void mm_zc(BlockCtx *c, double *g)
{
    int k = mm_cands(c);
    const int *m = blk_mode(c);
    double r;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        const int *mi = m + i * (k + 1);
        double best = mm_cand(c, i, mi[0], &r);
        for (int j = 0; j < k; j++)
            g[i * k + j] = j == mi[0] ? 1 : zc_tied(best - mm_cand(c, i, j, &r), mi[1 + j]);
    }
}

/* The largest candidate, by value and then by rate; exact ties with equal
 * rates are marked. */
static int mm_event(BlockCtx *c)
{
    int k = mm_cands(c), *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        int *mi = m + i * (k + 1), sel = 0;
        double bv, br, v, r;
        bv = mm_cand(c, i, 0, &br);
        for (int j = 1; j < k; j++) {
            v = mm_cand(c, i, j, &r);
            if (v > bv || (v == bv && r > br)) {
                sel = j;
                bv = v;
                br = r;
            }
        }
        changed |= set_mode(&mi[0], sel);
        for (int j = 0; j < k; j++) {
            v = mm_cand(c, i, j, &r);
            changed |= set_mode(&mi[1 + j], j != sel && v == bv && r == br);
        }
    }
    return changed;
}

static int mm_rate(BlockCtx *c)
{
    int k = mm_cands(c), sg = blk_pchoice(c, MM_FUNCTION) == 0 ? -1 : 1;
    for (int j = 0; j < blk_n_in(c); j++)
        if (!blk_in_rate(c, j))
            return -1;
    const int *m = blk_mode(c);
    double *dr = blk_out_rate(c, 0), r;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        mm_cand(c, i, m[i * (k + 1)], &r);
        dr[i] = sg * r;
    }
    return 0;
}

static const BlockType bt_minmax = {
    .name = "MinMax", .family = "nonlinear",
    .help = "min or max of one input's elements, or element-wise over several inputs; "
            "changes of the selected input located as events",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = mm_par, .n_params = MM_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = mm_ports, .widths = mm_widths, .setup = mm_setup, .output = mm_output,
    .zc = mm_zc, .event = mm_event, .rate = mm_rate,
};

/*==== Fcn ====*/

/* y = f(u), an expression of the input vector u (u(1), u(2), ...) and the
 * model's variables, compiled once at setup (src/expr_prog.c). */
enum { FCN_EXPR, FCN_NP };
static const ParamSpec fcn_par[] = {
    { .name = "expr", .kind = PK_STRING, .deflt = NULL, .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "expression of the input vector u and model variables, one number: "
      "\"sqrt(u(1)^2 + u(2)^2) / Vdc\"" },
};
_Static_assert(COUNT(fcn_par) == FCN_NP, "Fcn parameter table");

static void fcn_fini(void *p) { ex_prog_free(*(ExProg **)p); }

static int fcn_setup(BlockCtx *c)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    ExProg *prog = blk_pprog(c, FCN_EXPR, "u", w);
    if (!prog)
        return -1;
    ExProg **slot = blk_priv_alloc(c, sizeof *slot, fcn_fini);
    if (!slot) {
        ex_prog_free(prog);
        return blk_error(c, "out of memory");
    }
    *slot = prog;
    return 0;
}

static void fcn_output(BlockCtx *c)
{
    blk_out(c, 0)[0] = ex_prog_eval(*(ExProg **)blk_priv(c), blk_in(c, 0));
}

static const BlockType bt_fcn = {
    .name = "Fcn", .family = "nonlinear",
    .help = "y = an expression of the input vector u (u(1), u(2), ...) and model variables, "
            "compiled once",
    .conventions = "elements are counted from 1: u(1) is the first",
    .in = port1, .n_in = 1, .out = y1_port, .n_out = 1,
    .params = fcn_par, .n_params = FCN_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .setup = fcn_setup, .output = fcn_output,
};

/*==== breakpoint axes: Lookup1D, Lookup2D, DeadZone ====*/

/* Strictly increasing breakpoints bp[0..n).  Interval j holds bp[j] <= u <
 * bp[j+1]; j = -1 lies below bp[0], j = n-1 at or above bp[n-1].  With
 * `ends` the outer breakpoints are corners too (clipping; a dead zone),
 * otherwise the end segments extend (intervals clamp to 0..n-2).  Events,
 * where asked for: zc[0] = u - bp[j] (lower end), zc[1] = u - bp[j+1]. */
typedef struct { const double *bp; int n, ends; } Axis;

static int axis_find(const Axis *a, double u)
{
    int lo = -1, hi = a->n;          /* bp[lo] <= u < bp[hi], with bp[-1] = -inf, bp[n] = inf */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (a->bp[mid] <= u)
            lo = mid;
        else
            hi = mid;
    }
    return a->ends ? lo : lo < 0 ? 0 : lo > a->n - 2 ? a->n - 2 : lo;
}

/* Segment used for the value and its fraction t along it (the input
 * clipped to the table's range with `ends`, extrapolated otherwise). */
static int axis_seg(const Axis *a, int j, double u, double *t)
{
    int s = j < 0 ? 0 : j > a->n - 2 ? a->n - 2 : j;
    if (a->ends)
        u = u < a->bp[0] ? a->bp[0] : u > a->bp[a->n - 1] ? a->bp[a->n - 1] : u;
    *t = (u - a->bp[s]) / (a->bp[s + 1] - a->bp[s]);
    return s;
}

static int axis_has_lo(const Axis *a, int j) { return a->ends ? j >= 0 : j >= 1; }
static int axis_has_hi(const Axis *a, int j) { return a->ends ? j + 1 <= a->n - 1 : j + 1 <= a->n - 2; }

static void axis_zc(const Axis *a, int j, double u, const int *tie, double *g)
{
    g[0] = axis_has_lo(a, j) ? zc_tied(u - a->bp[j], tie[0]) : 1;
    g[1] = axis_has_hi(a, j) ? zc_tied(u - a->bp[j + 1], tie[1]) : -1;
}

/* The interval after this instant: on a breakpoint the rate says which
 * side; without one the interval to the right, its lower end tied. */
static int axis_event(const Axis *a, double u, double du, int *j, int *tie)
{
    int nj = axis_find(a, u), t0 = 0, changed;
    if (axis_has_lo(a, nj) && u == a->bp[nj]) {
        if (du < 0)
            nj--;
        else
            t0 = du == 0;
    }
    changed = set_mode(j, nj);
    changed |= set_mode(&tie[0], t0);
    changed |= set_mode(&tie[1], 0);
    return changed;
}

/* Breakpoints parameter idx: finite, at least 2, strictly increasing. */
static int bp_check(BlockCtx *c, int idx)
{
    int n;
    const double *v = blk_pv(c, idx, &n);
    if (n < 2)
        return blk_perror(c, idx, "has %d element%s; a table needs at least 2 breakpoints", n,
                          n == 1 ? "" : "s");
    if (all_finite(c, idx) < 0)
        return -1;
    for (int i = 1; i < n; i++)
        if (!(v[i] > v[i - 1]))
            return blk_perror(c, idx, "breakpoints must increase strictly: element %d (%g) is not "
                              "above element %d (%g)", i + 1, v[i], i, v[i - 1]);
    return 0;
}

#define EXTRAP_SPEC { .name = "extrapolation", .kind = PK_CHOICE, .deflt = "linear", \
    .shape = PS_SCALAR, .lo = NAN, .hi = NAN, .unit = "", .help = "outside the breakpoints: " \
    "extend the end segments (linear) or hold the end values (clip)", .choices = "linear|clip" }
#define LOCATE_SPEC { .name = "events", .kind = PK_BOOL, .deflt = "false", .shape = PS_SCALAR, \
    .lo = NAN, .hi = NAN, .unit = "", .help = "locate the breakpoints (the corners of the " \
    "interpolation) as events, so that no step straddles one" }

/*==== Lookup1D ====*/

/* y = linear interpolation of table over breakpoints x, per input element.
 * With events: mode[i] interval, mode[w+2i], mode[w+2i+1] ties. */
enum { L1_X, L1_Y, L1_EXTRAP, L1_EVENTS, L1_NP };
static const ParamSpec l1_par[] = {
    { .name = "x", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "breakpoints of the input, strictly increasing" },
    { .name = "y", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "table: the output at each breakpoint" },
    EXTRAP_SPEC, LOCATE_SPEC,
};
_Static_assert(COUNT(l1_par) == L1_NP, "Lookup1D parameter table");

static Axis l1_axis(const BlockCtx *c)
{
    Axis a;
    a.bp = blk_pv(c, L1_X, &a.n);
    a.ends = blk_pchoice(c, L1_EXTRAP) == 1;
    return a;
}

static int l1_ports(BlockCtx *c)
{
    int nx, ny;
    blk_pv(c, L1_X, &nx);
    blk_pv(c, L1_Y, &ny);
    if (bp_check(c, L1_X) < 0 || all_finite(c, L1_Y) < 0)
        return -1;
    if (ny != nx)
        return blk_perror(c, L1_Y, "has %d elements but 'x' has %d breakpoints", ny, nx);
    return 0;
}

static int lookup_setup(BlockCtx *c, int n_in, int axes, int ievents)
{
    int w = common_width(c, n_in);
    if (w < 0)
        return -1;
    if (blk_pbool(c, ievents)) {
        blk_set_nmode(c, 3 * axes * w);
        blk_set_nzc(c, 2 * axes * w);
    }
    return 0;
}

static int l1_setup(BlockCtx *c) { return lookup_setup(c, 1, 1, L1_EVENTS); }

static double l1_value(const BlockCtx *c, int j, double u, double *slope)
{
    Axis a = l1_axis(c);
    const double *y = blk_pv(c, L1_Y, NULL);
    double t;
    int s = axis_seg(&a, j, u, &t);
    int flat = a.ends && (u < a.bp[0] || u > a.bp[a.n - 1] || j < 0 || j > a.n - 2);
    *slope = flat ? 0 : (y[s + 1] - y[s]) / (a.bp[s + 1] - a.bp[s]);
    return y[s] + t * (y[s + 1] - y[s]);
}

/* Interval of element i: its mode with events, else found now. */
static int l1_interval(const BlockCtx *c, int i, double u)
{
    Axis a = l1_axis(c);
    return blk_pbool(c, L1_EVENTS) ? blk_mode((BlockCtx *)c)[i] : axis_find(&a, u);
}

static void l1_output(BlockCtx *c)
{
    const double *u = blk_in(c, 0);
    double *y = blk_out(c, 0), s;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = l1_value(c, l1_interval(c, i, u[i]), u[i], &s);
}

static void l1_zc(BlockCtx *c, double *g)
{
    Axis a = l1_axis(c);
    const double *u = blk_in(c, 0);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        axis_zc(&a, m[i], u[i], m + w + 2 * i, g + 2 * i);
}

static int l1_event(BlockCtx *c)
{
    if (!blk_pbool(c, L1_EVENTS))
        return 0;
    Axis a = l1_axis(c);
    const double *u = blk_in(c, 0);
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        changed |= axis_event(&a, u[i], in_rate_el(c, 0, i), &m[i], m + w + 2 * i);
    return changed;
}

static int l1_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0), *u = blk_in(c, 0);
    if (!du)
        return -1;
    double *r = blk_out_rate(c, 0), s;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        l1_value(c, l1_interval(c, i, u[i]), u[i], &s);
        r[i] = s * du[i];
    }
    return 0;
}

static const BlockType bt_lookup1 = {
    .name = "Lookup1D", .family = "nonlinear",
    .help = "1-D table: linear interpolation of y over breakpoints x, per input element",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = l1_par, .n_params = L1_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = l1_ports, .setup = l1_setup, .output = l1_output, .zc = l1_zc, .event = l1_event,
    .rate = l1_rate,
};

/*==== Lookup2D ====*/

/* Bilinear interpolation of table(i, j) at (input 1 over x, input 2 over
 * y), element-wise.  With events: mode[2i], mode[2i+1] intervals of the two
 * axes, mode[2w + 4i ..] their ties, zc[4i ..] their ends. */
enum { L2_X, L2_Y, L2_TABLE, L2_EXTRAP, L2_EVENTS, L2_NP };
static const ParamSpec l2_par[] = {
    { .name = "x", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "breakpoints of input 1 (the table's rows), strictly increasing" },
    { .name = "y", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "breakpoints of input 2 (the table's columns), strictly increasing" },
    { .name = "table", .kind = PK_EXPR, .deflt = NULL, .shape = PS_ANY, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output values, one row per x and one column per y breakpoint" },
    EXTRAP_SPEC, LOCATE_SPEC,
};
_Static_assert(COUNT(l2_par) == L2_NP, "Lookup2D parameter table");

static Axis l2_axis(const BlockCtx *c, int k)
{
    Axis a;
    a.bp = blk_pv(c, k == 0 ? L2_X : L2_Y, &a.n);
    a.ends = blk_pchoice(c, L2_EXTRAP) == 1;
    return a;
}

static int l2_ports(BlockCtx *c)
{
    int nx, ny, r, k;
    blk_pv(c, L2_X, &nx);
    blk_pv(c, L2_Y, &ny);
    blk_pdims(c, L2_TABLE, &r, &k);
    if (bp_check(c, L2_X) < 0 || bp_check(c, L2_Y) < 0 || all_finite(c, L2_TABLE) < 0)
        return -1;
    if (r != nx || k != ny)
        return blk_perror(c, L2_TABLE, "is %dx%d but must be %dx%d (one row per x breakpoint, "
                          "one column per y breakpoint)", r, k, nx, ny);
    return 0;
}

static void l2_widths(BlockCtx *c) { ew_widths(c, 2); }
static int l2_setup(BlockCtx *c) { return lookup_setup(c, 2, 2, L2_EVENTS); }

static double l2_in(const BlockCtx *c, int k, int i) { return el(blk_in(c, k), blk_in_width(c, k), i); }

static void l2_output(BlockCtx *c)
{
    const double *T = blk_pv(c, L2_TABLE, NULL);
    int ev = blk_pbool(c, L2_EVENTS), ny;
    blk_pv(c, L2_Y, &ny);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        int s[2];
        double t[2];
        for (int k = 0; k < 2; k++) {
            Axis a = l2_axis(c, k);
            double u = l2_in(c, k, i);
            s[k] = axis_seg(&a, ev ? blk_mode(c)[2 * i + k] : axis_find(&a, u), u, &t[k]);
        }
        const double *r0 = T + s[0] * ny + s[1], *r1 = r0 + ny;
        y[i] = (1 - t[0]) * ((1 - t[1]) * r0[0] + t[1] * r0[1]) + t[0] * ((1 - t[1]) * r1[0] + t[1] * r1[1]);
    }
}

static void l2_zc(BlockCtx *c, double *g)
{
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        for (int k = 0; k < 2; k++) {
            Axis a = l2_axis(c, k);
            axis_zc(&a, m[2 * i + k], l2_in(c, k, i), m + 2 * w + 4 * i + 2 * k, g + 4 * i + 2 * k);
        }
}

static int l2_event(BlockCtx *c)
{
    if (!blk_pbool(c, L2_EVENTS))
        return 0;
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        for (int k = 0; k < 2; k++) {
            Axis a = l2_axis(c, k);
            changed |= axis_event(&a, l2_in(c, k, i), in_rate_el(c, k, i), &m[2 * i + k],
                                  m + 2 * w + 4 * i + 2 * k);
        }
    return changed;
}

static const BlockType bt_lookup2 = {
    .name = "Lookup2D", .family = "nonlinear",
    .help = "2-D table: bilinear interpolation at (input 1 over x, input 2 over y), element-wise",
    .conventions = "input 1 is looked up along x (the table's rows), input 2 along y (its columns)",
    .in = ports2, .n_in = 2, .out = port1, .n_out = 1,
    .params = l2_par, .n_params = L2_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = l2_ports, .widths = l2_widths, .setup = l2_setup, .output = l2_output, .zc = l2_zc,
    .event = l2_event,
};

/*==== DeadZone ====*/

/* y = u - lower below lower, 0 between, u - upper above; the two corners
 * located as events (an Axis over [lower, upper] with both ends).
 * mode[i] region -1/0/+1 (interval -1/0/1), mode[w+2i..] ties. */
enum { DZ_LOWER, DZ_UPPER, DZ_NP };
static const ParamSpec dz_par[] = {
    { .name = "lower", .kind = PK_EXPR, .deflt = "-0.5", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "start of the dead zone" },
    { .name = "upper", .kind = PK_EXPR, .deflt = "0.5", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "end of the dead zone (above lower)" },
};
_Static_assert(COUNT(dz_par) == DZ_NP, "DeadZone parameter table");

/* The axis over [lower, upper], its breakpoints in bp. */
static Axis dz_axis(const BlockCtx *c, double *bp)
{
    bp[0] = blk_p(c, DZ_LOWER);
    bp[1] = blk_p(c, DZ_UPPER);
    Axis a = { bp, 2, 1 };
    return a;
}

static int dz_ports(BlockCtx *c)
{
    double lo = blk_p(c, DZ_LOWER), hi = blk_p(c, DZ_UPPER);
    if (!(lo < hi) || !isfinite(lo) || !isfinite(hi))
        return blk_perror(c, DZ_UPPER, "%g must be finite and above 'lower' (%g)", hi, lo);
    return 0;
}

static int dz_setup(BlockCtx *c)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    blk_set_nmode(c, 3 * w);
    blk_set_nzc(c, 2 * w);
    return 0;
}

static void dz_output(BlockCtx *c)
{
    const double *u = blk_in(c, 0);
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0), lo = blk_p(c, DZ_LOWER), hi = blk_p(c, DZ_UPPER);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i] < 0 ? u[i] - lo : m[i] > 0 ? u[i] - hi : 0;
}

static void dz_zc(BlockCtx *c, double *g)
{
    double bp[2];
    Axis a = dz_axis(c, bp);
    const double *u = blk_in(c, 0);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        axis_zc(&a, m[i], u[i], m + w + 2 * i, g + 2 * i);
}

static int dz_event(BlockCtx *c)
{
    double bp[2];
    Axis a = dz_axis(c, bp);
    const double *u = blk_in(c, 0);
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        changed |= axis_event(&a, u[i], in_rate_el(c, 0, i), &m[i], m + w + 2 * i);
    return changed;
}

static int dz_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    const int *m = blk_mode(c);
    double *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        r[i] = m[i] ? du[i] : 0;
    return 0;
}

static const BlockType bt_deadzone = {
    .name = "DeadZone", .family = "nonlinear",
    .help = "zero output inside [lower, upper], the input less the nearer end outside; corners "
            "located as events",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = dz_par, .n_params = DZ_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = dz_ports, .setup = dz_setup, .output = dz_output, .zc = dz_zc, .event = dz_event,
    .rate = dz_rate,
};

/*==== Relay ====*/

/* Switches on when u rises to `on`, off when it falls to `off` (on >= off:
 * hysteresis between them); output y_on or y_off.  mode[i] on/off,
 * mode[w+i] tie of zc[i] = u - off (on) or u - on (off). */
enum { RELAY_ON, RELAY_OFF, RELAY_YON, RELAY_YOFF, RELAY_INIT, RELAY_NP };
static const ParamSpec relay_par[] = {
    { .name = "on", .kind = PK_EXPR, .deflt = "0.5", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "switch-on point: on once u >= on" },
    { .name = "off", .kind = PK_EXPR, .deflt = "-0.5", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "switch-off point: off once u <= off (at most 'on')" },
    { .name = "y_on", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output while on" },
    { .name = "y_off", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output while off" },
    { .name = "initial", .kind = PK_BOOL, .deflt = "false", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "on at the start when u lies between the points" },
};
_Static_assert(COUNT(relay_par) == RELAY_NP, "Relay parameter table");

static int relay_ports(BlockCtx *c)
{
    double on = blk_p(c, RELAY_ON), off = blk_p(c, RELAY_OFF);
    if (!(off <= on))
        return blk_perror(c, RELAY_OFF, "switch-off point %g is above the switch-on point %g", off, on);
    return 0;
}

static int relay_setup(BlockCtx *c)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    blk_set_nmode(c, 2 * w);
    blk_set_nzc(c, w);
    blk_set_feedthrough(c, 0, 0);
    return 0;
}

static int relay_init(BlockCtx *c)
{
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        blk_mode(c)[i] = blk_pbool(c, RELAY_INIT);
    return 0;
}

static void relay_output(BlockCtx *c)
{
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0), yon = blk_p(c, RELAY_YON), yoff = blk_p(c, RELAY_YOFF);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i] ? yon : yoff;
}

static void relay_zc(BlockCtx *c, double *g)
{
    const double *u = blk_in(c, 0);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        g[i] = zc_tied(u[i] - blk_p(c, m[i] ? RELAY_OFF : RELAY_ON), m[w + i]);
}

/* On once u >= on (exactly on it: unless falling), off once u <= off
 * (exactly on it: unless rising); the new threshold's crossing is tied when
 * u sits on it with no known rate. */
static int relay_event(BlockCtx *c)
{
    const double *u = blk_in(c, 0);
    int *m = blk_mode(c), changed = 0;
    double on = blk_p(c, RELAY_ON), off = blk_p(c, RELAY_OFF);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        double du = in_rate_el(c, 0, i);
        int tie, st = m[i];
        if (!st && side(u[i] - on, du, &tie) >= 0)
            st = 1;
        else if (st && side(u[i] - off, du, &tie) <= 0)
            st = 0;
        side(u[i] - (st ? off : on), du, &tie);
        changed |= set_mode(&m[i], st);
        changed |= set_mode(&m[w + i], tie);
    }
    return changed;
}

static const BlockType bt_relay = {
    .name = "Relay", .family = "nonlinear",
    .help = "on when the input rises to 'on', off when it falls to 'off' (hysteresis); "
            "switching located as events",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = relay_par, .n_params = RELAY_NP,
    .ports = relay_ports, .setup = relay_setup, .init = relay_init, .output = relay_output,
    .zc = relay_zc, .event = relay_event,
    .flags = BT_PURE,
};

/*==== RateLimiter ====*/

/* y follows u with its rate limited to [falling, rising].
 * Sampled (Ts > 0): y[k] = y[k-1] + clip(u[k] - y[k-1], falling Ts, rising
 * Ts), y[0] = u[0]; d[i] y held, d[w] 1 after the first hit.
 * Continuous: the limits apply to u', so the input's rate must be known
 * (sources, gains, integrators, transfer functions ... provide it).  mode[i]
 * 0 tracking (y = u), +1 rising at the limit, -1 falling; the state x is y
 * while limited and follows u while tracking (x' = u').  Tracking ends when
 * u' crosses a limit (zc u' - rising, u' - falling), a limited stretch when
 * u meets y again (zc u - x).  A jump of u at an event (beyond 10 reltol of
 * its size) starts a limited stretch from the value before it.
 * mode[w+2i], mode[w+2i+1]: ties. */
enum { RL_RISING, RL_FALLING, RL_TS, RL_NP };
static const ParamSpec rl_par[] = {
    { .name = "rising", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "1/s", .help = "largest rate of rise of the output" },
    { .name = "falling", .kind = PK_EXPR, .deflt = "-1", .shape = PS_SCALAR, .lo = NAN, .hi = 0,
      .unit = "1/s", .help = "largest rate of fall, negative" },
    { .name = "Ts", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "sample time: 0 for continuous (needs the input's rate), or a period "
      "or [period offset]" },
};
_Static_assert(COUNT(rl_par) == RL_NP, "RateLimiter parameter table");

static int rl_sampled(const BlockCtx *c) { return blk_p(c, RL_TS) > 0; }

static int rl_ports(BlockCtx *c)
{
    double p, o;
    return ts_param(c, RL_TS, 1, &p, &o);
}

static int rl_setup(BlockCtx *c)
{
    double p = 0, o = 0;
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    ts_param(c, RL_TS, 1, &p, &o);
    if (p > 0) {
        blk_set_sample(c, p, o);
        blk_set_nd(c, w + 1);
        return 0;
    }
    blk_set_nx(c, w);
    blk_set_nmode(c, 3 * w);
    blk_set_nzc(c, 2 * w);
    blk_use_in_rates(c);
    return 0;
}

static int rl_init(BlockCtx *c)
{
    if (!rl_sampled(c) && !blk_in_rate(c, 0))
        return blk_error(c, "a continuous rate limiter needs the rate of its input, which the "
                         "block driving it does not provide (its output jumps or comes from a "
                         "network)");
    return 0;
}

static double rl_step(const BlockCtx *c, double yprev, double u)
{
    double T = blk_period(c), r = blk_p(c, RL_RISING) * T, f = blk_p(c, RL_FALLING) * T;
    double du = u - yprev;
    return yprev + (du > r ? r : du < f ? f : du);
}

static void rl_output(BlockCtx *c)
{
    int w = blk_out_width(c, 0);
    const double *u = blk_in(c, 0);
    double *y = blk_out(c, 0);
    if (rl_sampled(c)) {
        const double *d = blk_d(c);
        for (int i = 0; i < w; i++)
            y[i] = !blk_hit(c) ? d[i] : d[w] ? rl_step(c, d[i], u[i]) : u[i];
        return;
    }
    const int *m = blk_mode(c);
    const double *x = blk_x(c);
    for (int i = 0; i < w; i++)
        y[i] = m[i] ? x[i] : u[i];
}

static void rl_update(BlockCtx *c)
{
    int w = blk_out_width(c, 0);
    const double *u = blk_in(c, 0);
    double *d = blk_d(c);
    for (int i = 0; i < w; i++)
        d[i] = d[w] ? rl_step(c, d[i], u[i]) : u[i];
    d[w] = 1;
}

static void rl_derivs(BlockCtx *c)
{
    const int *m = blk_mode(c);
    double *dx = blk_dx(c);
    for (int i = 0, w = blk_nx(c); i < w; i++)
        dx[i] = m[i] > 0 ? blk_p(c, RL_RISING) : m[i] < 0 ? blk_p(c, RL_FALLING) : in_rate_el(c, 0, i);
}

static void rl_zc(BlockCtx *c, double *g)
{
    const double *u = blk_in(c, 0), *x = blk_x(c);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_nx(c); i < w; i++) {
        const int *t = m + w + 2 * i;
        double du = in_rate_el(c, 0, i);
        if (m[i] == 0) {
            g[2 * i] = zc_tied(du - blk_p(c, RL_RISING), t[0]);
            g[2 * i + 1] = zc_tied(du - blk_p(c, RL_FALLING), t[1]);
        } else {
            g[2 * i] = zc_tied(u[i] - x[i], t[0]);
            g[2 * i + 1] = 1;
        }
    }
}

/* On the input (within the jump threshold) its rate decides the mode;
 * away from it the output chases it at the limit. */
static int rl_event(BlockCtx *c)
{
    const double *u = blk_in(c, 0);
    double *x = blk_x(c), R = blk_p(c, RL_RISING), F = blk_p(c, RL_FALLING);
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_nx(c); i < w; i++) {
        double du = in_rate_el(c, 0, i), gap = blk_at_start(c) ? 0 : u[i] - x[i];
        double jump = 10 * blk_reltol(c) * fmax(fabs(u[i]), fabs(x[i]));
        int nm, tr = 0, tf = 0;
        if (fabs(gap) <= jump) {
            if (x[i] != u[i]) {
                x[i] = u[i];
                changed = 1;
            }
            int sr = side(du - R, 0, &tr), sf = side(du - F, 0, &tf);
            nm = sr > 0 ? 1 : sf < 0 ? -1 : 0;
        } else
            nm = gap > 0 ? 1 : -1;
        changed |= set_mode(&m[i], nm);
        changed |= set_mode(&m[w + 2 * i], nm == 0 && tr);
        changed |= set_mode(&m[w + 2 * i + 1], nm == 0 && tf);
    }
    return changed;
}

/* Sampled: constant between hits (see pidd_rate in control.c). */
static int rl_rate(BlockCtx *c)
{
    const int *m = blk_mode(c);
    double *r = blk_out_rate(c, 0);
    if (rl_sampled(c)) {
        memset(r, 0, (size_t)blk_out_width(c, 0) * sizeof *r);
        return 0;
    }
    for (int i = 0, w = blk_nx(c); i < w; i++)
        r[i] = m[i] > 0 ? blk_p(c, RL_RISING) : m[i] < 0 ? blk_p(c, RL_FALLING) : in_rate_el(c, 0, i);
    return 0;
}

static const BlockType bt_ratelimiter = {
    .name = "RateLimiter", .family = "nonlinear",
    .help = "output follows the input with its rate limited to [falling, rising]; continuous "
            "(limits located as events) or sampled",
    .conventions = "falling is negative: -2 lets the output fall by at most 2 per second",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = rl_par, .n_params = RL_NP, .flags = BT_FEEDTHROUGH,
    .ports = rl_ports, .setup = rl_setup, .init = rl_init, .output = rl_output,
    .update = rl_update, .derivs = rl_derivs, .zc = rl_zc, .event = rl_event, .rate = rl_rate,
};

/*==== LogicalOperator ====*/

/* Inputs are true where nonzero; the output, 1 or 0, is the mode, decided at
 * events (a continuous input is 0 only at isolated instants, so only inputs
 * that jump — comparators, relays, sampled logic — change it).  One input
 * with several elements (except NOT) is reduced to one value. */
enum { LOG_AND, LOG_OR, LOG_NAND, LOG_NOR, LOG_XOR, LOG_NOT };      /* order of choices */
enum { LOG_OPERATOR, LOG_INPUTS, LOG_NP };
static const ParamSpec log_par[] = {
    { .name = "operator", .kind = PK_CHOICE, .deflt = "AND", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "logical function of the inputs (nonzero is true)",
      .choices = "AND|OR|NAND|NOR|XOR|NOT" },
    { .name = "inputs", .kind = PK_EXPR, .deflt = "2", .shape = PS_SCALAR, .lo = 1, .hi = 1000,
      .unit = "", .help = "number of inputs (NOT: 1); one input with several elements is "
      "reduced over them" },
};
_Static_assert(COUNT(log_par) == LOG_NP, "LogicalOperator parameter table");

static int log_ports(BlockCtx *c)
{
    int n = count_param(c, LOG_INPUTS, 1000);
    if (n < 0)
        return -1;
    if (blk_pchoice(c, LOG_OPERATOR) == LOG_NOT && n != 1)
        return blk_perror(c, LOG_INPUTS, "NOT takes one input (got %d)", n);
    blk_set_n_in(c, n);
    return 0;
}

static int log_reduces(const BlockCtx *c)
{
    return blk_n_in(c) == 1 && blk_pchoice(c, LOG_OPERATOR) != LOG_NOT;
}

static void log_widths(BlockCtx *c)
{
    if (log_reduces(c))
        blk_set_out_width(c, 0, 1);
    else
        ew_widths(c, blk_n_in(c));
}

static int log_setup(BlockCtx *c)
{
    if (common_width(c, blk_n_in(c)) < 0)
        return -1;
    blk_set_nmode(c, blk_out_width(c, 0));
    for (int k = 0; k < blk_n_in(c); k++)
        blk_set_feedthrough(c, k, 0);
    return 0;
}

static void log_output(BlockCtx *c)
{
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i];
}

static int log_event(BlockCtx *c)
{
    int op = blk_pchoice(c, LOG_OPERATOR), *m = blk_mode(c), changed = 0;
    int red = log_reduces(c), nk = red ? blk_in_width(c, 0) : blk_n_in(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        int n_true = 0;
        for (int k = 0; k < nk; k++)
            n_true += (red ? blk_in(c, 0)[k] : el(blk_in(c, k), blk_in_width(c, k), i)) != 0;
        int v;
        switch (op) {
        case LOG_AND: v = n_true == nk; break;
        case LOG_OR: v = n_true > 0; break;
        case LOG_NAND: v = n_true != nk; break;
        case LOG_NOR: v = n_true == 0; break;
        case LOG_XOR: v = n_true % 2; break;
        default: v = n_true == 0; break;   /* NOT */
        }
        changed |= set_mode(&m[i], v);
    }
    return changed;
}

static const BlockType bt_logic = {
    .name = "LogicalOperator", .family = "nonlinear",
    .help = "AND OR NAND NOR XOR NOT of its inputs (nonzero is true): 1 or 0",
    .in = ports2, .n_in = 2, .out = port1, .n_out = 1,
    .params = log_par, .n_params = LOG_NP,
    .ports = log_ports, .widths = log_widths, .setup = log_setup, .output = log_output,
    .event = log_event,
    .flags = BT_PURE,
};

const BlockType *const nonlinear_blocks[] = {
    &bt_minmax, &bt_fcn, &bt_lookup1, &bt_lookup2, &bt_deadzone, &bt_relay, &bt_ratelimiter,
    &bt_logic, NULL,
};
