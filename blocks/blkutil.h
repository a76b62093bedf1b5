/* blkutil.h: helpers shared by the signal block families (signal.c,
 * discrete.c, sources.c, fromfile.c, control.c, nonlinear.c, routing.c):
 * broadcasting, sample-time parameters, input widths, rational transfer
 * functions, and the event conventions — the side of a threshold after an
 * event, tied crossings, instants within the time resolution.
 * Header-only: every helper is small and static.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_BLKUTIL_H
#define FLANGE_BLKUTIL_H

#include "block.h"

/* Has time t reached the scheduled instant te?  Instants closer than the
 * engine's time resolution (1e-12 relative, as for sample hits) are one:
 * an event announced a hair after the current time would be a step too
 * short to take. */
static inline int reached(double t, double te) { return t >= te - 1e-12 * fmax(1, fabs(te)); }

/* Element i of a vector of n elements that broadcasts (a scalar applies to all). */
static inline double el(const double *v, int n, int i) { return v[n == 1 ? 0 : i]; }

/* Stores v in *slot; 1 if that changed it. */
static inline int set_mode(int *slot, int v)
{
    int changed = *slot != v;
    *slot = v;
    return changed;
}

/* The side of a threshold that the signed distance g lies on over the
 * interval after an event: its sign, or exactly on it, the sign of its rate
 * dg.  With neither (*tie = 1, result 0) the crossing is tied: zc_tied()
 * then reports |g| - TIE, negative at the restart and crossing zero as soon
 * as g leaves 0 either way, so the block decides at that located instant. */
#define TIE 1e-100

static inline int side(double g, double dg, int *tie)
{
    *tie = 0;
    if (g > 0) return 1;
    if (g < 0) return -1;
    if (dg > 0) return 1;
    if (dg < 0) return -1;
    *tie = 1;
    return 0;
}

static inline double zc_tied(double g, int tie) { return tie ? fabs(g) - TIE : g; }

/* d/dt of element i of input k, 0 when the rate is not known. */
static inline double in_rate_el(const BlockCtx *c, int k, int i)
{
    const double *r = blk_in_rate(c, k);
    return r ? el(r, blk_in_width(c, k), i) : 0;
}

/* Width of input k once inference is over, or -1 after an error. */
static inline int in_width(BlockCtx *c, int k)
{
    int w = blk_in_width(c, k);
    if (w > 0)
        return w;
    if (!blk_in_connected(c, k))
        return blk_error(c, "input %d is not connected", k + 1);
    return blk_error(c, "the width of input %d could not be inferred (a loop of blocks that "
                     "inherit widths?)", k + 1);
}

/* A sample-time parameter: a period or [period offset], 0 <= offset <
 * period.  With `continuous`, a period of 0 is allowed and means a
 * continuous block.  0, or -1 after an error. */
static inline int ts_param(BlockCtx *c, int idx, int continuous, double *period, double *offset)
{
    int n;
    const double *v = blk_pv(c, idx, &n);
    if (n != 1 && n != 2)
        return blk_perror(c, idx, "has %d elements; give a period or [period offset]", n);
    *period = v[0];
    *offset = n == 2 ? v[1] : 0;
    if (continuous && *period == 0 && *offset == 0)
        return 0;
    if (!(*period > 0) || isinf(*period))
        return blk_perror(c, idx, "the sample period must be positive and finite%s (got %g)",
                          continuous ? ", or 0 for continuous" : "", *period);
    if (!(*offset >= 0 && *offset < *period))
        return blk_perror(c, idx, "the offset %g must lie in [0, period) = [0, %g)", *offset, *period);
    return 0;
}

/* Every element of parameter idx is finite; -1 after an error naming it. */
static inline int all_finite(BlockCtx *c, int idx)
{
    int n;
    const double *v = blk_pv(c, idx, &n);
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return blk_perror(c, idx, "element %d is %g; it must be finite", i + 1, v[i]);
    return 0;
}

/* The output as wide as input 0 or vector parameter ix0 (an initial
 * value), the wider one, once final. */
static inline void x0_widths(BlockCtx *c, int ix0)
{
    int n, wu = blk_in_width(c, 0);
    blk_pv(c, ix0, &n);
    if (blk_out_width(c, 0) > 0)
        return;
    if (n > 1 || wu > 0)
        blk_set_out_width(c, 0, n > wu ? n : wu);
}

/* The output as wide as input 0, once that is known. */
static inline void widths_like_input(BlockCtx *c)
{
    if (blk_in_width(c, 0) > 0)
        blk_set_out_width(c, 0, blk_in_width(c, 0));
}

/*---- rational transfer functions: TransferFunction, DiscreteTransferFunction ----*/

/* num(x)/den(x) in descending powers (of s or z) = (b0 x^n + ... + bn) /
 * (x^n + a1 x^(n-1) + ... + an) after dividing by den[0]; in controllable
 * canonical form per element, x_1 the highest derivative (or the newest
 * state): x_1' = u - sum a_i x_i, x_i' = x_(i-1), y = b0 u + sum c_i x_i
 * with c_i = b_i - a_i b0. */
typedef struct {
    const double *num, *den;   /* num without leading zeros */
    int m, n;                  /* numerator length, order (states per element) */
} RatP;

static inline RatP rat_get(const BlockCtx *c, int inum, int iden)
{
    RatP p;
    int nn, nd;
    p.num = blk_pv(c, inum, &nn);
    p.den = blk_pv(c, iden, &nd);
    while (nn > 0 && p.num[0] == 0) {
        p.num++;
        nn--;
    }
    p.m = nn;
    p.n = nd - 1;
    return p;
}

static inline double rat_a(const RatP *p, int j) { return p->den[j] / p->den[0]; }

/* b_j (j = 0..n) of the padded, normalised numerator. */
static inline double rat_b(const RatP *p, int j)
{
    int off = p->n + 1 - p->m;
    return j < off ? 0 : p->num[j - off] / p->den[0];
}

static inline double rat_c(const RatP *p, int i) { return rat_b(p, i) - rat_a(p, i) * rat_b(p, 0); }

/* y of one element with states x[0..n). */
static inline double rat_y(const RatP *p, const double *x, double u)
{
    double acc = rat_b(p, 0) * u;
    for (int i = 1; i <= p->n; i++)
        acc += rat_c(p, i) * x[i - 1];
    return acc;
}

/* x_1' (or x_1 at the next sample) of one element. */
static inline double rat_x1(const RatP *p, const double *x, double u)
{
    double acc = u;
    for (int i = 1; i <= p->n; i++)
        acc -= rat_a(p, i) * x[i - 1];
    return acc;
}

/* x' of one element into dx[0..n) (or the states at the next sample). */
static inline void rat_next(const RatP *p, const double *x, double u, double *dx)
{
    double x1 = rat_x1(p, x, u);
    for (int i = p->n - 1; i > 0; i--)
        dx[i] = x[i - 1];
    if (p->n > 0)
        dx[0] = x1;
}

/* A leading denominator coefficient that is not 0, finite coefficients, a
 * proper function; -1 after an error. */
static inline int rat_check(BlockCtx *c, int inum, int iden)
{
    int nn, nd;
    const double *num = blk_pv(c, inum, &nn), *den = blk_pv(c, iden, &nd);
    if (nd == 0 || den[0] == 0)
        return blk_perror(c, iden, "the leading coefficient must be nonzero");
    for (int i = 0; i < nd; i++)
        if (!isfinite(den[i]))
            return blk_perror(c, iden, "element %d is not finite", i + 1);
    for (int i = 0; i < nn; i++)
        if (!isfinite(num[i]))
            return blk_perror(c, inum, "element %d is not finite", i + 1);
    RatP p = rat_get(c, inum, iden);
    if (p.m > nd)
        return blk_perror(c, inum, "improper transfer function: the numerator has degree %d "
                          "but the denominator only %d", p.m - 1, nd - 1);
    return 0;
}

#endif
