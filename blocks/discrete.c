/* discrete.c: sampled blocks: ZeroOrderHold, UnitDelay, DiscreteIntegrator.
 * Each samples at offset + k*period (parameter Ts: a period or [period
 * offset]).  At a hit the engine calls `output` with blk_hit() true, then
 * `update`; between hits `output` returns the value held since the last hit,
 * which is kept in the discrete states.  Inputs and x0 broadcast (a scalar
 * applies to every element).
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <string.h>

/* Common width of the input and x0, or -1 after an error naming both. */
static int x0_check(BlockCtx *c, int ix0)
{
    int n, wu = blk_in_width(c, 0);
    blk_pv(c, ix0, &n);
    if (wu <= 0)
        return blk_error(c, "the width of the input could not be inferred");
    if (n == 0)
        return blk_perror(c, ix0, "must not be empty");
    if (n != 1 && wu != 1 && n != wu)
        return blk_perror(c, ix0, "has %d elements but the input has width %d; give a scalar or "
                          "one value per input element", n, wu);
    return n > wu ? n : wu;
}

/* Common setup: width check, nd = k * width, sample time; the width or -1. */
static int sampled_setup(BlockCtx *c, int its, int ix0, int k)
{
    double period = 0, offset = 0;
    int w = x0_check(c, ix0);
    if (w < 0 || ts_param(c, its, 0, &period, &offset) < 0)
        return -1;
    blk_set_nd(c, k * w);
    blk_set_sample(c, period, offset);
    return w;
}

/* d[j*w + i] = x0[i] for every block j of w states. */
static void fill_x0(BlockCtx *c, int ix0, int blocks)
{
    int n, w = blk_out_width(c, 0);
    const double *x0 = blk_pv(c, ix0, &n);
    double *d = blk_d(c);
    for (int j = 0; j < blocks; j++)
        for (int i = 0; i < w; i++)
            d[j * w + i] = el(x0, n, i);
}

static const PortSpec port1[] = { { "1", 0 } };

#define TS_SPEC(what) { .name = "Ts", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, \
    .lo = 0, .hi = NAN, .unit = "s", .help = "sample time: period, or [period offset] with " \
    "0 <= offset < period; " what }

/*==== ZeroOrderHold: samples u at each hit and holds it ====*/

/* d[0..w): the held value. */
enum { ZOH_TS, ZOH_X0, ZOH_NP };
static const ParamSpec zoh_par[] = {
    TS_SPEC("the input is sampled at the hits"),
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output before the first hit (scalar or per element)" },
};
_Static_assert(COUNT(zoh_par) == ZOH_NP, "ZeroOrderHold parameter table");

static int zoh_ports(BlockCtx *c)
{
    double p, o;
    return ts_param(c, ZOH_TS, 0, &p, &o);
}

static void zoh_widths(BlockCtx *c) { x0_widths(c, ZOH_X0); }
static int zoh_setup(BlockCtx *c) { return sampled_setup(c, ZOH_TS, ZOH_X0, 1) < 0 ? -1 : 0; }

static int zoh_init(BlockCtx *c)
{
    fill_x0(c, ZOH_X0, 1);
    return 0;
}

static void zoh_output(BlockCtx *c)
{
    int wu = blk_in_width(c, 0);
    const double *u = blk_in(c, 0), *d = blk_d(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = blk_hit(c) ? el(u, wu, i) : d[i];
}

static void zoh_update(BlockCtx *c)
{
    int wu = blk_in_width(c, 0);
    const double *u = blk_in(c, 0);
    double *d = blk_d(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        d[i] = el(u, wu, i);
}

static const BlockType zoh = {
    .name = "ZeroOrderHold", .family = "discrete",
    .help = "samples its input at each hit and holds it until the next",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = zoh_par, .n_params = ZOH_NP, .flags = BT_FEEDTHROUGH,
    .ports = zoh_ports, .widths = zoh_widths, .setup = zoh_setup, .init = zoh_init,
    .output = zoh_output, .update = zoh_update,
};

/*==== UnitDelay: y[k] = u[k-1] ====*/

/* d[0..w): the output held since the last hit; d[w..2w): u at the last hit. */
enum { UD_TS, UD_X0, UD_NP };
static const ParamSpec ud_par[] = {
    TS_SPEC("the output changes only at the hits"),
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output until the second hit (scalar or per element)" },
};
_Static_assert(COUNT(ud_par) == UD_NP, "UnitDelay parameter table");

static int ud_ports(BlockCtx *c)
{
    double p, o;
    return ts_param(c, UD_TS, 0, &p, &o);
}

static void ud_widths(BlockCtx *c) { x0_widths(c, UD_X0); }
static int ud_setup(BlockCtx *c) { return sampled_setup(c, UD_TS, UD_X0, 2) < 0 ? -1 : 0; }

static int ud_init(BlockCtx *c)
{
    fill_x0(c, UD_X0, 2);
    return 0;
}

static void ud_output(BlockCtx *c)
{
    int w = blk_out_width(c, 0);
    const double *d = blk_d(c);
    memcpy(blk_out(c, 0), d + (blk_hit(c) ? w : 0), (size_t)w * sizeof *d);
}

static void ud_update(BlockCtx *c)
{
    int w = blk_out_width(c, 0), wu = blk_in_width(c, 0);
    const double *u = blk_in(c, 0);
    double *d = blk_d(c);
    for (int i = 0; i < w; i++) {
        d[i] = d[w + i];
        d[w + i] = el(u, wu, i);
    }
}

static const BlockType unit_delay = {
    .name = "UnitDelay", .family = "discrete",
    .help = "delays its input by one sample period: y[k] = u[k-1]",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = ud_par, .n_params = UD_NP,
    .ports = ud_ports, .widths = ud_widths, .setup = ud_setup, .init = ud_init,
    .output = ud_output, .update = ud_update,
};

/*==== DiscreteIntegrator ====*/

/* As in PLECS, with x[k+1] = y[k] and y[0] = x[0] at the first hit:
 *   forward      y[k] = x[k] + T u[k-1]
 *   backward     y[k] = x[k] + T u[k]
 *   trapezoidal  y[k] = x[k] + T/2 (u[k-1] + u[k])
 * d[0..w): x (also the output held between hits), d[w..2w): u[k-1],
 * d[2w]: 1 after the first hit. */
enum { DI_FORWARD, DI_BACKWARD, DI_TRAPEZOIDAL };        /* order of choices */
enum { DI_TS, DI_X0, DI_METHOD, DI_NP };
static const ParamSpec di_par[] = {
    TS_SPEC("T in the update is the period"),
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "initial state: the output at the first hit (scalar or per element)" },
    { .name = "method", .kind = PK_CHOICE, .deflt = "forward", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "integration rule: forward Euler, backward Euler or "
      "trapezoidal", .choices = "forward|backward|trapezoidal" },
};
_Static_assert(COUNT(di_par) == DI_NP, "DiscreteIntegrator parameter table");

static int di_ports(BlockCtx *c)
{
    double p, o;
    return ts_param(c, DI_TS, 0, &p, &o);
}

static void di_widths(BlockCtx *c) { x0_widths(c, DI_X0); }

static int di_setup(BlockCtx *c)
{
    int w = sampled_setup(c, DI_TS, DI_X0, 2);
    if (w < 0)
        return -1;
    blk_set_nd(c, 2 * w + 1);
    /* forward Euler reads only the stored input */
    blk_set_feedthrough(c, 0, blk_pchoice(c, DI_METHOD) != DI_FORWARD);
    return 0;
}

static int di_init(BlockCtx *c)
{
    fill_x0(c, DI_X0, 2);
    blk_d(c)[2 * blk_out_width(c, 0)] = 0;
    return 0;
}

/* y[k] of element i at a hit. */
static double di_step(BlockCtx *c, int i)
{
    int w = blk_out_width(c, 0), wu = blk_in_width(c, 0);
    const double *d = blk_d(c);
    double x = d[i], up = d[w + i], u = el(blk_in(c, 0), wu, i), T = blk_period(c);
    if (d[2 * w] == 0)
        return x;
    switch (blk_pchoice(c, DI_METHOD)) {
    case DI_FORWARD: return x + T * up;
    case DI_BACKWARD: return x + T * u;
    default: return x + 0.5 * T * (up + u);
    }
}

static void di_output(BlockCtx *c)
{
    double *y = blk_out(c, 0);
    const double *d = blk_d(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = blk_hit(c) ? di_step(c, i) : d[i];
}

static void di_update(BlockCtx *c)
{
    int w = blk_out_width(c, 0), wu = blk_in_width(c, 0);
    const double *u = blk_in(c, 0);
    double *d = blk_d(c);
    for (int i = 0; i < w; i++) {
        double y = di_step(c, i);
        d[i] = y;
        d[w + i] = el(u, wu, i);
    }
    d[2 * w] = 1;
}

static const BlockType discrete_integrator = {
    .name = "DiscreteIntegrator", .family = "discrete",
    .help = "sampled integrator: forward Euler, backward Euler or trapezoidal rule",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = di_par, .n_params = DI_NP, .flags = BT_FEEDTHROUGH,
    .ports = di_ports, .widths = di_widths, .setup = di_setup, .init = di_init,
    .output = di_output, .update = di_update,
};

const BlockType *const discrete_blocks[] = { &zoh, &unit_delay, &discrete_integrator, NULL };
