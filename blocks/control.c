/* control.c: controls: Clarke and Park transforms and their inverses, the
 * PID and PI controllers (one core), the symmetrical PWM modulator, linear
 * systems (StateSpace, DiscreteStateSpace, DiscreteTransferFunction) and a
 * filtered Derivative.
 *
 * Sampled blocks follow discrete.c: at a hit `output` (blk_hit() true)
 * computes from the input and the state, `update` advances the state, and
 * between hits `output` returns the value held since the last hit.
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <stdlib.h>
#include <string.h>

/*==== coordinate transforms (amplitude-invariant) ====*/

#define SQRT3 1.7320508075688772

static void clarke(const double *abc, double *ab)
{
    ab[0] = (2.0 / 3) * (abc[0] - 0.5 * abc[1] - 0.5 * abc[2]);
    ab[1] = (abc[1] - abc[2]) / SQRT3;
}

static void inv_clarke(const double *ab, double *abc)
{
    abc[0] = ab[0];
    abc[1] = -0.5 * ab[0] + 0.5 * SQRT3 * ab[1];
    abc[2] = -abc[0] - abc[1];
}

/* dir +1: alpha-beta -> d-q; -1: d-q -> alpha-beta (the rotation by -theta). */
static void rotate(const double *in, double th, int dir, double *out)
{
    double c = cos(th), s = dir * sin(th);
    out[0] = c * in[0] + s * in[1];
    out[1] = -s * in[0] + c * in[1];
}

static void clarke_output(BlockCtx *c) { clarke(blk_in(c, 0), blk_out(c, 0)); }
static void inv_clarke_output(BlockCtx *c) { inv_clarke(blk_in(c, 0), blk_out(c, 0)); }

/* Linear maps: the rate is the map of the input's rate. */
static int clarke_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    clarke(du, blk_out_rate(c, 0));
    return 0;
}

static int inv_clarke_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    inv_clarke(du, blk_out_rate(c, 0));
    return 0;
}

static void park_output(BlockCtx *c) { rotate(blk_in(c, 0), blk_in(c, 1)[0], 1, blk_out(c, 0)); }
static void inv_park_output(BlockCtx *c) { rotate(blk_in(c, 0), blk_in(c, 1)[0], -1, blk_out(c, 0)); }

/* d/dt R(th) v = R(th) v' + th' R'(th) v, with R'(th) v = R(th + pi/2) v. */
static int rot_rate(BlockCtx *c, int dir)
{
    const double *v = blk_in(c, 0), *dv = blk_in_rate(c, 0), *dth = blk_in_rate(c, 1);
    if (!dv || !dth)
        return -1;
    double th = blk_in(c, 1)[0], a[2], b[2], *r = blk_out_rate(c, 0);
    rotate(dv, th, dir, a);
    rotate(v, th + dir * M_PI / 2, dir, b);
    r[0] = a[0] + dth[0] * b[0];
    r[1] = a[1] + dth[0] * b[1];
    return 0;
}

static int park_rate(BlockCtx *c) { return rot_rate(c, 1); }
static int inv_park_rate(BlockCtx *c) { return rot_rate(c, -1); }

static const PortSpec abc_port[] = { { "abc", 3 } };
static const PortSpec ab_port[] = { { "alphabeta", 2 } };
static const PortSpec ab_theta_in[] = { { "alphabeta", 2 }, { "theta", 1 } };
static const PortSpec dq_port[] = { { "dq", 2 } };
static const PortSpec dq_theta_in[] = { { "dq", 2 }, { "theta", 1 } };

static const BlockType bt_clarke = {
    .name = "Clarke", .family = "control",
    .help = "three-phase abc to [alpha beta], amplitude-invariant: alpha = 2/3 (a - b/2 - c/2), "
            "beta = (b - c)/sqrt(3)",
    .conventions = "amplitude-invariant: a balanced set of amplitude X gives an [alpha beta] vector of "
                   "length X",
    .in = abc_port, .n_in = 1, .out = ab_port, .n_out = 1, .flags = BT_FEEDTHROUGH | BT_PURE,
    .output = clarke_output, .rate = clarke_rate,
};

static const BlockType bt_inv_clarke = {
    .name = "InverseClarke", .family = "control",
    .help = "[alpha beta] to three-phase abc: a = alpha, b = -alpha/2 + sqrt(3)/2 beta, c = -a - b",
    .conventions = "amplitude-invariant, the inverse of Clarke; no zero-sequence part (a + b + c = 0)",
    .in = ab_port, .n_in = 1, .out = abc_port, .n_out = 1, .flags = BT_FEEDTHROUGH | BT_PURE,
    .output = inv_clarke_output, .rate = inv_clarke_rate,
};

static const BlockType bt_park = {
    .name = "Park", .family = "control",
    .help = "[alpha beta] to [d q] in the frame at angle theta (rad): d = alpha cos + beta sin, "
            "q = -alpha sin + beta cos",
    .conventions = "theta (rad) is the angle of the d axis from the alpha axis; the q axis leads d by 90 "
                   "degrees",
    .in = ab_theta_in, .n_in = 2, .out = dq_port, .n_out = 1, .flags = BT_FEEDTHROUGH | BT_PURE,
    .output = park_output, .rate = park_rate,
};

static const BlockType bt_inv_park = {
    .name = "InversePark", .family = "control",
    .help = "[d q] at angle theta (rad) to [alpha beta]: alpha = d cos - q sin, beta = d sin + q cos",
    .conventions = "theta (rad) is the angle of the d axis from the alpha axis; the q axis leads d by 90 "
                   "degrees",
    .in = dq_theta_in, .n_in = 2, .out = ab_port, .n_out = 1, .flags = BT_FEEDTHROUGH | BT_PURE,
    .output = inv_park_output, .rate = inv_park_rate,
};

/*==== PID and PI ====*/

/* One core for both: u = Kp e + x + Kd N (e - f), y = u limited to
 * [lower, upper], per element of the error e.  x is the integrator
 * (x' = Ki e, or x <- x + Ts Ki e at the hits: forward Euler), f the
 * derivative filter (f' = N (e - f), so that the derivative term is
 * Kd s N/(s + N) e).
 *
 * Anti-windup: clamping freezes the integrator while the output is limited
 * and Ki e would drive it further; back-calculation adds Kb (y - u) to x'.
 * Continuous clamping is a sliding mode at the limit (the integrator follows
 * u = limit as long as Ki e can keep up, which only the error's rate could
 * tell), so there the freezing rule and the limit are applied directly and
 * left to the step-size control — exact to the tolerance, at a cost that
 * grows as 1/reltol while sliding; otherwise the limit's corners are located
 * as events like Saturation's.
 *
 * Reset (PID): while the reset input is > 0 it is "high"; a rising/falling/
 * either edge sets the integrator to x0, "level" holds it at x0 while high.
 *
 * Continuous: x[i], f at x[w+i] (with Kd != 0).  Modes: m[i] limit side,
 * m[w+2i], m[w+2i+1] ties of zc[2i] = u - upper, zc[2i+1] = u - lower;
 * m[3w+i] reset high, m[4w+i] tie of zc[2w+i] = reset input.
 * Sampled: d[i] x, d[w+i] f, d[2w+i] y held, d[3w+i] reset high at the last
 * hit, d[4w] 1 after the first hit. */
enum { AW_CLAMP, AW_BACK, AW_NONE };                                  /* order of choices */
enum { RST_NONE, RST_RISING, RST_FALLING, RST_EITHER, RST_LEVEL };

typedef struct {
    double Kp, Ki, Kd, N, hi, lo, Kb, T, offset;
    const double *x0;
    int n0, aw, reset;
} PidP;

#define GAIN_SPEC(nm, def, un, hl) { .name = nm, .kind = PK_EXPR, .deflt = def, .shape = PS_SCALAR, \
    .lo = NAN, .hi = NAN, .unit = un, .help = hl }
#define PID_TS_SPEC { .name = "Ts", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = 0, \
    .hi = NAN, .unit = "s", .help = "sample time: 0 for continuous, or a period or [period offset] " \
    "(forward Euler: x <- x + Ts Ki e at the hits)" }
#define LIMIT_SPEC(nm, def, hl) { .name = nm, .kind = PK_EXPR, .deflt = def, .shape = PS_SCALAR, \
    .lo = -INFINITY, .hi = INFINITY, .unit = "", .help = hl }
#define X0_SPEC { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, \
    .hi = NAN, .unit = "", .help = "initial integrator state (scalar or per element)" }

enum { PID_KP, PID_KI, PID_KD, PID_N, PID_TS, PID_UPPER, PID_LOWER, PID_AW, PID_KB, PID_X0,
       PID_RESET, PID_NP };
static const ParamSpec pid_par[] = {
    GAIN_SPEC("Kp", "1", "", "proportional gain"),
    GAIN_SPEC("Ki", "0", "1/s", "integral gain"),
    GAIN_SPEC("Kd", "0", "s", "derivative gain"),
    { .name = "N", .kind = PK_EXPR, .deflt = "100", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "1/s", .help = "derivative filter coefficient: the derivative term is Kd s N/(s + N)" },
    PID_TS_SPEC,
    LIMIT_SPEC("upper", "inf", "upper output limit; inf: none"),
    LIMIT_SPEC("lower", "-inf", "lower output limit; -inf: none"),
    { .name = "antiwindup", .kind = PK_CHOICE, .deflt = "clamping", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "with limits: clamping (integration frozen while limited and "
      "the error drives further), back-calculation (x' += Kb (y - u)) or none",
      .choices = "clamping|back-calculation|none" },
    { .name = "Kb", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "1/s", .help = "back-calculation gain" },
    X0_SPEC,
    { .name = "reset", .kind = PK_CHOICE, .deflt = "none", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "external reset of the integrator to x0 by input 'reset' (high when > 0): "
      "on its rising, falling or either edge, or held while high (level)",
      .choices = "none|rising|falling|either|level" },
};
_Static_assert(COUNT(pid_par) == PID_NP, "PID parameter table");

enum { PI_KP, PI_KI, PI_TS, PI_UPPER, PI_LOWER, PI_X0, PI_NP };
static const ParamSpec pi_par[] = {
    GAIN_SPEC("Kp", "1", "", "proportional gain"),
    GAIN_SPEC("Ki", "1", "1/s", "integral gain"),
    PID_TS_SPEC,
    LIMIT_SPEC("upper", "inf", "upper output limit; inf: none (the integrator is frozen while "
               "the output is limited and the error drives further)"),
    LIMIT_SPEC("lower", "-inf", "lower output limit; -inf: none"),
    X0_SPEC,
};
_Static_assert(COUNT(pi_par) == PI_NP, "PI parameter table");

static PidP pid_get(const BlockCtx *c)
{
    PidP p = { blk_p(c, PID_KP), blk_p(c, PID_KI), blk_p(c, PID_KD), blk_p(c, PID_N),
               blk_p(c, PID_UPPER), blk_p(c, PID_LOWER), blk_p(c, PID_KB), 0, 0, NULL, 0,
               blk_pchoice(c, PID_AW), blk_pchoice(c, PID_RESET) };
    int n;
    const double *ts = blk_pv(c, PID_TS, &n);
    p.T = ts[0];
    p.offset = n > 1 ? ts[1] : 0;
    p.x0 = blk_pv(c, PID_X0, &p.n0);
    return p;
}

static PidP pi_get(const BlockCtx *c)
{
    PidP p = { blk_p(c, PI_KP), blk_p(c, PI_KI), 0, 1, blk_p(c, PI_UPPER), blk_p(c, PI_LOWER), 0,
               0, 0, NULL, 0, AW_CLAMP, RST_NONE };
    int n;
    const double *ts = blk_pv(c, PI_TS, &n);
    p.T = ts[0];
    p.offset = n > 1 ? ts[1] : 0;
    p.x0 = blk_pv(c, PI_X0, &p.n0);
    return p;
}

static int pid_limited(const PidP *p) { return isfinite(p->hi) || isfinite(p->lo); }
/* Continuous clamping applies the limit directly (see above). */
static int pid_located(const PidP *p) { return pid_limited(p) && !(p->T == 0 && p->aw == AW_CLAMP); }

static double clip(double u, double lo, double hi) { return u > hi ? hi : u < lo ? lo : u; }

/* Checks shared by PID and PI; idx are their parameter indices. */
static int pid_check(BlockCtx *c, const PidP *p, int its, int ilo, int in, int ix0)
{
    double period = 0, offset = 0;
    if (ts_param(c, its, 1, &period, &offset) < 0)
        return -1;
    if (!(p->lo <= p->hi))
        return blk_perror(c, ilo, "lower limit %g is above the upper limit %g", p->lo, p->hi);
    if (p->n0 == 0)
        return blk_perror(c, ix0, "must not be empty");
    if (p->Kd != 0 && !(p->N > 0))
        return blk_perror(c, in, "must be positive with a derivative gain (got %g)", p->N);
    if (p->Kd != 0 && period > 0 && !(p->N * period < 2))
        return blk_perror(c, in, "N Ts = %g: the forward-Euler derivative filter is unstable for "
                          "N Ts >= 2; lower N or the sample time", p->N * period);
    return 0;
}

static int pid_ports_core(BlockCtx *c, const PidP *p)
{
    blk_set_n_in(c, p->reset == RST_NONE ? 1 : 2);
    blk_set_in_name(c, 0, "e");
    if (p->reset != RST_NONE)
        blk_set_in_name(c, 1, "reset");
    blk_set_out_name(c, 0, "y");
    return 0;
}

static void pid_widths_core(BlockCtx *c, const PidP *p)
{
    int w = blk_in_width(c, 0);
    if (w > 0 || p->n0 > 1)
        blk_set_out_width(c, 0, w > p->n0 ? w : p->n0);
}

static int pid_setup_core(BlockCtx *c, const PidP *p, int ix0)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    if (p->n0 != 1 && p->n0 != w)
        return blk_perror(c, ix0, "has %d elements but the input has width %d", p->n0, w);
    if (p->reset != RST_NONE) {
        int wr = in_width(c, 1);
        if (wr < 0)
            return -1;
        if (wr != 1 && wr != w)
            return blk_error(c, "input 'reset' has width %d; give a scalar or one per element "
                             "of 'e' (%d)", wr, w);
        blk_set_feedthrough(c, 1, 0);   /* it acts on the state at events */
    }
    blk_set_feedthrough(c, 0, p->Kp != 0 || p->Kd != 0);
    if (p->T > 0) {
        blk_set_sample(c, p->T, p->offset);
        blk_set_nd(c, 4 * w + 1);
        return 0;
    }
    blk_set_nx(c, p->Kd != 0 ? 2 * w : w);
    if (pid_located(p) || p->reset != RST_NONE) {
        blk_set_nmode(c, 5 * w);
        blk_set_nzc(c, 3 * w);
    }
    return 0;
}

static int pid_init_core(BlockCtx *c, const PidP *p)
{
    int w = blk_out_width(c, 0);
    double *s = p->T > 0 ? blk_d(c) : blk_x(c);
    for (int i = 0; i < w; i++)
        s[i] = el(p->x0, p->n0, i);
    return 0;
}

/* An element's error, integrator, filter and the unlimited output u. */
typedef struct { double e, x, f, u; } PidEl;

static PidEl pid_val(const PidP *p, double e, double x, double f)
{
    PidEl v = { e, x, f, p->Kp * e + x + (p->Kd != 0 ? p->Kd * p->N * (e - f) : 0) };
    return v;
}

static double pid_e(BlockCtx *c, int i) { return el(blk_in(c, 0), blk_in_width(c, 0), i); }

/* Element i from the states st: x at st[i], f at st[w + i]. */
static PidEl pid_el(BlockCtx *c, const PidP *p, const double *st, int i)
{
    int w = blk_out_width(c, 0);
    return pid_val(p, pid_e(c, i), st[i], p->Kd != 0 ? st[w + i] : 0);
}

static double pid_reset_in(BlockCtx *c, int i) { return el(blk_in(c, 1), blk_in_width(c, 1), i); }

/* Does a reset of kind `kind` fire when the input goes from was to hi (0/1)? */
static int reset_fires(int kind, int was, int hi)
{
    return (kind == RST_RISING && hi && !was) || (kind == RST_FALLING && !hi && was) ||
           (kind == RST_EITHER && hi != was);
}

/* Does the integrator input k (Ki e) push the output further past the limit side s? */
static int pushes_out(double k, int s) { return (s > 0 && k > 0) || (s < 0 && k < 0); }

/*---- continuous ----*/

static void pidc_output(BlockCtx *c, const PidP *p)
{
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        PidEl v = pid_el(c, p, blk_x(c), i);
        if (pid_located(p))
            y[i] = m[i] > 0 ? p->hi : m[i] < 0 ? p->lo : v.u;
        else
            y[i] = clip(v.u, p->lo, p->hi);
    }
}

/* x' of element i given the output side s (+1 upper, -1 lower, 0 inside). */
static double pidc_xdot(const PidP *p, const PidEl *v, int s, int held)
{
    double k = p->Ki * v->e;
    if (held)
        return 0;
    if (p->aw == AW_CLAMP && pushes_out(k, s))
        return 0;
    if (p->aw == AW_BACK && s)
        k += p->Kb * ((s > 0 ? p->hi : p->lo) - v->u);
    return k;
}

static int pidc_side(BlockCtx *c, const PidP *p, const PidEl *v, int i)
{
    if (pid_located(p))
        return blk_mode(c)[i];
    return v->u > p->hi ? 1 : v->u < p->lo ? -1 : 0;
}

static void pidc_derivs(BlockCtx *c, const PidP *p)
{
    int w = blk_out_width(c, 0);
    const int *m = blk_mode(c);
    double *dx = blk_dx(c);
    for (int i = 0; i < w; i++) {
        PidEl v = pid_el(c, p, blk_x(c), i);
        int held = p->reset == RST_LEVEL && m[3 * w + i];
        dx[i] = pidc_xdot(p, &v, pidc_side(c, p, &v, i), held);
        if (p->Kd != 0)
            dx[w + i] = p->N * (v.e - v.f);
    }
}

static void pidc_zc(BlockCtx *c, const PidP *p, double *g)
{
    int w = blk_out_width(c, 0);
    const int *m = blk_mode(c);
    for (int i = 0; i < w; i++) {
        PidEl v = pid_el(c, p, blk_x(c), i);
        g[2 * i] = pid_located(p) && isfinite(p->hi) ? zc_tied(v.u - p->hi, m[w + 2 * i]) : -1;
        g[2 * i + 1] = pid_located(p) && isfinite(p->lo) ? zc_tied(v.u - p->lo, m[w + 2 * i + 1]) : 1;
        g[2 * w + i] = p->reset != RST_NONE ? zc_tied(pid_reset_in(c, i), m[4 * w + i]) : 1;
    }
}

/* The reset input's edges and level, then the output's side of the limits
 * judged with the rate of u where known (the error's rate, else 0). */
static int pidc_event(BlockCtx *c, const PidP *p)
{
    int w = blk_out_width(c, 0), *m = blk_mode(c), changed = 0;
    double *x = blk_x(c);
    for (int i = 0; i < w; i++) {
        if (p->reset != RST_NONE) {
            int tie, hi = side(pid_reset_in(c, i), in_rate_el(c, 1, i), &tie) > 0, was = m[3 * w + i];
            int fire = !blk_at_start(c) && reset_fires(p->reset, was, hi);
            if ((fire || (p->reset == RST_LEVEL && hi)) && x[i] != el(p->x0, p->n0, i)) {
                x[i] = el(p->x0, p->n0, i);
                changed = 1;
            }
            changed |= set_mode(&m[3 * w + i], hi);
            changed |= set_mode(&m[4 * w + i], tie);
        }
        if (!pid_located(p))
            continue;
        PidEl v = pid_el(c, p, x, i);
        double de = in_rate_el(c, 0, i), df = p->N * (v.e - v.f);
        double du = p->Kp * de + pidc_xdot(p, &v, 0, 0) + (p->Kd != 0 ? p->Kd * p->N * (de - df) : 0);
        int th, tl, sh = side(v.u - p->hi, du, &th), sl = side(v.u - p->lo, du, &tl);
        changed |= set_mode(&m[i], sh > 0 ? 1 : sl < 0 ? -1 : 0);
        changed |= set_mode(&m[w + 2 * i], th);
        changed |= set_mode(&m[w + 2 * i + 1], tl);
    }
    return changed;
}

/* y' where the error's rate is known: 0 at a limit, else u'. */
static int pidc_rate(BlockCtx *c, const PidP *p)
{
    int w = blk_out_width(c, 0);
    const int *m = blk_mode(c);
    const double *de = blk_in_rate(c, 0);
    if (!de && (p->Kp != 0 || p->Kd != 0))
        return -1;
    double *r = blk_out_rate(c, 0);
    for (int i = 0; i < w; i++) {
        PidEl v = pid_el(c, p, blk_x(c), i);
        int s = pidc_side(c, p, &v, i);
        double dei = de ? el(de, blk_in_width(c, 0), i) : 0, df = p->N * (v.e - v.f);
        double du = p->Kp * dei + pidc_xdot(p, &v, s, p->reset == RST_LEVEL && m[3 * w + i]) +
                    (p->Kd != 0 ? p->Kd * p->N * (dei - df) : 0);
        r[i] = s ? 0 : du;
    }
    return 0;
}

/*---- sampled ----*/

/* Element i at this hit: the state after a reset, u and the limited y. */
static PidEl pidd_at_hit(BlockCtx *c, const PidP *p, int i, double *y)
{
    int w = blk_out_width(c, 0);
    double *d = blk_d(c), x = d[i];
    if (p->reset != RST_NONE) {
        int hi = pid_reset_in(c, i) > 0, was = d[3 * w + i] != 0, first = d[4 * w] == 0;
        int fire = !first && reset_fires(p->reset, was, hi);
        if (fire || (p->reset == RST_LEVEL && hi))
            x = el(p->x0, p->n0, i);
    }
    PidEl v = pid_val(p, pid_e(c, i), x, p->Kd != 0 ? d[w + i] : 0);
    *y = clip(v.u, p->lo, p->hi);
    return v;
}

static void pidd_output(BlockCtx *c, const PidP *p)
{
    int w = blk_out_width(c, 0);
    double *y = blk_out(c, 0);
    for (int i = 0; i < w; i++) {
        if (blk_hit(c))
            pidd_at_hit(c, p, i, &y[i]);
        else
            y[i] = blk_d(c)[2 * w + i];
    }
}

static void pidd_update(BlockCtx *c, const PidP *p)
{
    int w = blk_out_width(c, 0);
    double *d = blk_d(c), T = blk_period(c);
    for (int i = 0; i < w; i++) {
        double y;
        PidEl v = pidd_at_hit(c, p, i, &y);
        int s = y != v.u ? (v.u > y ? 1 : -1) : 0;
        int held = p->reset == RST_LEVEL && pid_reset_in(c, i) > 0;
        double k = p->Ki * v.e;
        if (held || (p->aw == AW_CLAMP && pushes_out(k, s)))
            k = 0;
        else if (p->aw == AW_BACK)
            k += p->Kb * (y - v.u);
        d[i] = v.x + T * k;
        if (p->Kd != 0)
            d[w + i] = v.f + T * p->N * (v.e - v.f);
        d[2 * w + i] = y;
        if (p->reset != RST_NONE)
            d[3 * w + i] = pid_reset_in(c, i) > 0;
    }
    d[4 * w] = 1;
}

/* Sampled: the output is constant between hits.  (Rates are a property of
 * the block type for the engine, so the sampled form reports 0 rather than
 * none.) */
static int pidd_rate(BlockCtx *c)
{
    memset(blk_out_rate(c, 0), 0, (size_t)blk_out_width(c, 0) * sizeof(double));
    return 0;
}

/*---- the two descriptors ----*/

/* Each callback of PID and PI reads its parameters and calls the core. */
#define PID_WRAPPERS(pre, get, its, ilo, in, ix0)                                              \
    static int pre##_ports(BlockCtx *c)                                                        \
    {                                                                                          \
        PidP p = get(c);                                                                       \
        return pid_check(c, &p, its, ilo, in, ix0) < 0 ? -1 : pid_ports_core(c, &p);           \
    }                                                                                          \
    static void pre##_widths(BlockCtx *c) { PidP p = get(c); pid_widths_core(c, &p); }         \
    static int pre##_setup(BlockCtx *c) { PidP p = get(c); return pid_setup_core(c, &p, ix0); } \
    static int pre##_init(BlockCtx *c) { PidP p = get(c); return pid_init_core(c, &p); }       \
    static void pre##_output(BlockCtx *c)                                                      \
    {                                                                                          \
        PidP p = get(c);                                                                       \
        if (p.T > 0)                                                                           \
            pidd_output(c, &p);                                                                \
        else                                                                                   \
            pidc_output(c, &p);                                                                \
    }                                                                                          \
    static void pre##_update(BlockCtx *c) { PidP p = get(c); pidd_update(c, &p); }             \
    static void pre##_derivs(BlockCtx *c) { PidP p = get(c); pidc_derivs(c, &p); }             \
    static void pre##_zc(BlockCtx *c, double *g) { PidP p = get(c); pidc_zc(c, &p, g); }       \
    static int pre##_event(BlockCtx *c)                                                        \
    {                                                                                          \
        PidP p = get(c);                                                                       \
        return p.T > 0 ? 0 : pidc_event(c, &p);                                                \
    }                                                                                          \
    static int pre##_rate(BlockCtx *c)                                                         \
    {                                                                                          \
        PidP p = get(c);                                                                       \
        return p.T > 0 ? pidd_rate(c) : pidc_rate(c, &p);                                      \
    }

PID_WRAPPERS(pid, pid_get, PID_TS, PID_LOWER, PID_N, PID_X0)
PID_WRAPPERS(pi, pi_get, PI_TS, PI_LOWER, -1, PI_X0)   /* no N: Kd = 0 */

static const PortSpec e_port[] = { { "e", 0 } };
static const PortSpec y_port[] = { { "y", 0 } };

#define PID_CALLBACKS(pre) .ports = pre##_ports, .widths = pre##_widths, .setup = pre##_setup, \
    .init = pre##_init, .output = pre##_output, .update = pre##_update, .derivs = pre##_derivs, \
    .zc = pre##_zc, .event = pre##_event, .rate = pre##_rate

static const BlockType bt_pid = {
    .name = "PID", .family = "control",
    .help = "PID controller Kp + Ki/s + Kd s N/(s + N) on the error e, continuous or sampled, with "
            "output limits, anti-windup and an optional integrator reset",
    .conventions = "parallel gains, not time constants: Ki = Kp/Ti (1/s), Kd = Kp Td (s)\n"
                   "the input e is the error: form it yourself (a Sum with \"+-\": setpoint minus "
                   "measurement)",
    .in = e_port, .n_in = 1, .out = y_port, .n_out = 1,
    .params = pid_par, .n_params = PID_NP, .flags = BT_FEEDTHROUGH, PID_CALLBACKS(pid),
};

static const BlockType bt_pi = {
    .name = "PI", .family = "control",
    .help = "PI controller Kp + Ki/s on the error e, continuous or sampled (forward Euler), with "
            "output limits and conditional integration",
    .conventions = "parallel gains, not time constants: Ki = Kp/Ti (1/s)\n"
                   "the input e is the error: form it yourself (a Sum with \"+-\": setpoint minus "
                   "measurement)",
    .in = e_port, .n_in = 1, .out = y_port, .n_out = 1,
    .params = pi_par, .n_params = PI_NP, .flags = BT_FEEDTHROUGH, PID_CALLBACKS(pi),
};

/*==== SymmetricalPWM ====*/

/* Triangular carrier in [-1, 1] with its valleys at t_k = offset + k Ts
 * (Ts = 1/fc) and its peaks half way; m is sampled at each valley (a
 * sample hit) and held for the period (regular sampling).  Gate x is on
 * while m_x >= carrier: for t - t_k in [0, d Ts/2) and [Ts (1 - d/2), Ts),
 * d = (1 + m)/2 with m clipped to [-1, 1].  Both switching instants of a
 * period are computed at its valley and announced with next_event, so the
 * integrator stops exactly there and no zero crossing is searched for; the
 * output is the mode, switched by `event` at those instants.  A pulse
 * shorter than the time resolution of the run (1e-12 relative) is dropped
 * rather than announced (it would merge with the valley's hit).
 * d[0..n): duty of the period, d[n]: its valley t_k, d[n+1]: 1 once sampled.
 * Before the first valley the input at the start is used. */
enum { PWM_FC, PWM_OFFSET, PWM_NP };
static const ParamSpec pwm_par[] = {
    { .name = "fc", .kind = PK_EXPR, .deflt = NULL, .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "Hz", .help = "carrier frequency; m is sampled at every carrier valley" },
    { .name = "offset", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "time of the first carrier valley, in [0, 1/fc)" },
};
_Static_assert(COUNT(pwm_par) == PWM_NP, "SymmetricalPWM parameter table");

static int pwm_ports(BlockCtx *c)
{
    double fc = blk_p(c, PWM_FC), off = blk_p(c, PWM_OFFSET);
    if (!(fc > 0) || isinf(fc))
        return blk_perror(c, PWM_FC, "must be positive and finite (got %g)", fc);
    if (!(off < 1 / fc))
        return blk_perror(c, PWM_OFFSET, "%g s is not below the carrier period 1/fc = %g s", off, 1 / fc);
    return 0;
}

static int pwm_setup(BlockCtx *c)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    blk_set_sample(c, 1 / blk_p(c, PWM_FC), blk_p(c, PWM_OFFSET));
    blk_set_nd(c, w + 2);
    blk_set_nmode(c, w);
    return 0;
}

/* Sample the input for the period whose valley is tk. */
static void pwm_sample(BlockCtx *c, double tk)
{
    int w = blk_out_width(c, 0);
    const double *m = blk_in(c, 0);
    double *d = blk_d(c), Ts = blk_period(c), res = 1e-12 * fmax(1, fabs(tk + Ts));
    for (int i = 0; i < w; i++) {
        if (isnan(m[i])) {
            blk_error(c, "the modulation index m(%d) is NaN", i + 1);
            return;
        }
        double di = (1 + clip(m[i], -1, 1)) / 2;
        d[i] = di * Ts / 2 < res ? 0 : (1 - di) * Ts < res ? 1 : di;
    }
    d[w] = tk;
    d[w + 1] = 1;
}

static void pwm_update(BlockCtx *c) { pwm_sample(c, blk_t(c)); }

/* The two switching instants of element i in the current period. */
static void pwm_edges(const BlockCtx *c, int i, double *off, double *on)
{
    int w = blk_out_width(c, 0);
    const double *d = blk_d((BlockCtx *)c);
    double Ts = blk_period(c);
    *off = d[w] + d[i] * Ts / 2;
    *on = d[w] + Ts * (1 - d[i] / 2);
}

static int pwm_on(const BlockCtx *c, int i, double t)
{
    const double di = blk_d((BlockCtx *)c)[i];
    if (di <= 0 || di >= 1)
        return di >= 1;
    double off, on;
    pwm_edges(c, i, &off, &on);
    return !reached(t, off) || reached(t, on);
}

static void pwm_output(BlockCtx *c)
{
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i];
}

static int pwm_event(BlockCtx *c)
{
    int w = blk_out_width(c, 0), *m = blk_mode(c), changed = 0;
    double t = blk_t(c);
    if (!blk_d(c)[w + 1]) {       /* started between valleys: the period holding t */
        double Ts = blk_period(c), off = blk_p(c, PWM_OFFSET);
        pwm_sample(c, off + floor((t - off) / Ts) * Ts);
    }
    for (int i = 0; i < w; i++)
        changed |= set_mode(&m[i], pwm_on(c, i, t));
    return changed;
}

static double pwm_next(BlockCtx *c)
{
    int w = blk_out_width(c, 0);
    const double *d = blk_d(c);
    double t = blk_t(c), best = INFINITY;
    if (!d[w + 1])
        return best;
    for (int i = 0; i < w; i++) {
        if (d[i] <= 0 || d[i] >= 1)
            continue;
        double off, on;
        pwm_edges(c, i, &off, &on);
        double te = !reached(t, off) ? off : !reached(t, on) ? on : INFINITY;
        best = te < best ? te : best;
    }
    return best;
}

static const PortSpec pwm_in[] = { { "m", 0 } };
static const PortSpec pwm_out[] = { { "g", 0 } };

static const BlockType bt_pwm = {
    .name = "SymmetricalPWM", .family = "control",
    .help = "symmetrical (triangle-carrier) PWM, m sampled at each valley: gate = 1 while m >= "
            "carrier; switching instants announced, not searched for",
    .conventions = "the carrier runs between -1 and 1: m = 1 keeps the gate at 1, m = -1 at 0; fc in Hz",
    .in = pwm_in, .n_in = 1, .out = pwm_out, .n_out = 1,
    .params = pwm_par, .n_params = PWM_NP,
    .ports = pwm_ports, .setup = pwm_setup, .output = pwm_output, .update = pwm_update,
    .event = pwm_event, .next_event = pwm_next,
};

/*==== StateSpace and DiscreteStateSpace ====*/

/* x' = A x + B u (or x <- A x + B u at the hits), y = C x + D u; n states,
 * m inputs, p outputs; matrices row-major as evaluated.  D = 0 may be
 * written as a scalar for any size.  Sampled: d[0..n) x, d[n..n+p) y held;
 * the block's private buffer holds n doubles for the update. */
enum { SS_A, SS_B, SS_C, SS_D, SS_X0, SS_TS, SS_NP };
#define MAT_SPEC(nm, def, hl) { .name = nm, .kind = PK_EXPR, .deflt = def, .shape = PS_ANY, \
    .lo = NAN, .hi = NAN, .unit = "", .help = hl }
static const ParamSpec ss_par[] = {
    MAT_SPEC("A", "[]", "state matrix, n x n ([] for a static gain D)"),
    MAT_SPEC("B", "[]", "input matrix, n x m"),
    MAT_SPEC("C", "[]", "output matrix, p x n"),
    MAT_SPEC("D", "0", "feedthrough matrix, p x m (a scalar 0 for none)"),
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "initial state (scalar or n elements)" },
    { .name = "Ts", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "sample time: period, or [period offset] with 0 <= offset < period" },
};
_Static_assert(COUNT(ss_par) == SS_NP, "StateSpace parameter table");

typedef struct {
    const double *A, *B, *C, *D, *x0;
    int n, m, p, n0, dzero;    /* dzero: D is the scalar 0 */
} SsP;

static SsP ss_get(const BlockCtx *c)
{
    SsP s;
    int r, k, rc, kc, rd, kd;
    s.A = blk_pv(c, SS_A, NULL);
    s.B = blk_pv(c, SS_B, NULL);
    s.C = blk_pv(c, SS_C, NULL);
    s.D = blk_pv(c, SS_D, NULL);
    s.x0 = blk_pv(c, SS_X0, &s.n0);
    blk_pdims(c, SS_A, &r, &k);
    blk_pdims(c, SS_B, &rc, &kc);
    s.n = r;
    s.m = kc;
    blk_pdims(c, SS_C, &rc, &kc);
    s.p = rc;
    blk_pdims(c, SS_D, &rd, &kd);
    s.dzero = rd * kd == 1 && s.D[0] == 0;
    if (s.n == 0 && !s.dzero) {   /* a static gain: the sizes are D's */
        s.m = kd;
        s.p = rd;
    }
    return s;
}

static double ss_d(const SsP *s, int i, int j) { return s->dzero ? 0 : s->D[i * s->m + j]; }

static int ss_dims(BlockCtx *c, int idx, int rows, int cols, const char *what)
{
    int r, k;
    blk_pdims(c, idx, &r, &k);
    if (r != rows || k != cols)
        return blk_perror(c, idx, "is %dx%d but must be %dx%d (%s)", r, k, rows, cols, what);
    return all_finite(c, idx);
}

static int ss_ports(BlockCtx *c)
{
    int r, k;
    blk_pdims(c, SS_A, &r, &k);
    if (r != k)
        return blk_perror(c, SS_A, "is %dx%d; the state matrix must be square", r, k);
    SsP s = ss_get(c);
    if (s.n == 0 && s.dzero)
        return blk_perror(c, SS_D, "a system without states needs a D matrix of its size (p x m)");
    if (s.n > 0) {
        blk_pdims(c, SS_B, &r, &k);
        if (r != s.n || k == 0)
            return blk_perror(c, SS_B, "is %dx%d but must have %d rows (one per state) and one "
                              "column per input", r, k, s.n);
        blk_pdims(c, SS_C, &r, &k);
        if (k != s.n || r == 0)
            return blk_perror(c, SS_C, "is %dx%d but must have %d columns (one per state) and one "
                              "row per output", r, k, s.n);
        if (all_finite(c, SS_A) < 0 || all_finite(c, SS_B) < 0 || all_finite(c, SS_C) < 0)
            return -1;
    }
    if (!s.dzero && ss_dims(c, SS_D, s.p, s.m, "outputs x inputs") < 0)
        return -1;
    if (s.n0 != 1 && s.n0 != s.n)
        return blk_perror(c, SS_X0, "has %d elements; give 1 or %d (one per state)", s.n0, s.n);
    blk_set_in_width(c, 0, s.m);
    return 0;
}

static void ss_widths(BlockCtx *c) { blk_set_out_width(c, 0, ss_get(c).p); }

/* Does any element of D differ from 0? */
static int ss_ft(const SsP *s)
{
    for (int i = 0; i < s->p; i++)
        for (int j = 0; j < s->m; j++)
            if (ss_d(s, i, j) != 0)
                return 1;
    return 0;
}

static int ss_setup(BlockCtx *c)
{
    SsP s = ss_get(c);
    blk_set_feedthrough(c, 0, ss_ft(&s));
    blk_set_nx(c, s.n);
    return 0;
}

static void ss_x0(BlockCtx *c, double *x)
{
    SsP s = ss_get(c);
    for (int i = 0; i < s.n; i++)
        x[i] = el(s.x0, s.n0, i);
}

static int ss_init(BlockCtx *c)
{
    ss_x0(c, blk_x(c));
    return 0;
}

/* y = C x + D u */
static void ss_y(const SsP *s, const double *x, const double *u, double *y)
{
    for (int i = 0; i < s->p; i++) {
        double acc = 0;
        for (int j = 0; j < s->n; j++)
            acc += s->C[i * s->n + j] * x[j];
        for (int j = 0; j < s->m; j++)
            acc += ss_d(s, i, j) * u[j];
        y[i] = acc;
    }
}

/* dx = A x + B u */
static void ss_ax_bu(const SsP *s, const double *x, const double *u, double *dx)
{
    for (int i = 0; i < s->n; i++) {
        double acc = 0;
        for (int j = 0; j < s->n; j++)
            acc += s->A[i * s->n + j] * x[j];
        for (int j = 0; j < s->m; j++)
            acc += s->B[i * s->m + j] * u[j];
        dx[i] = acc;
    }
}

static void ss_output(BlockCtx *c)
{
    SsP s = ss_get(c);
    ss_y(&s, blk_x(c), blk_in(c, 0), blk_out(c, 0));
}

static void ss_derivs(BlockCtx *c)
{
    SsP s = ss_get(c);
    ss_ax_bu(&s, blk_x(c), blk_in(c, 0), blk_dx(c));
}

/* y' = C x' + D u' */
static int ss_rate(BlockCtx *c)
{
    SsP s = ss_get(c);
    const double *du = blk_in_rate(c, 0);
    if (!du && ss_ft(&s))
        return -1;
    double *dx = blk_priv(c), *r = blk_out_rate(c, 0);
    ss_ax_bu(&s, blk_x(c), blk_in(c, 0), dx);
    for (int i = 0; i < s.p; i++) {
        double acc = 0;
        for (int j = 0; j < s.n; j++)
            acc += s.C[i * s.n + j] * dx[j];
        for (int j = 0; du && j < s.m; j++)
            acc += ss_d(&s, i, j) * du[j];
        r[i] = acc;
    }
    return 0;
}

static int ss_setup_c(BlockCtx *c)
{
    if (ss_setup(c) < 0)
        return -1;
    return blk_priv_alloc(c, (size_t)(ss_get(c).n + 1) * sizeof(double), NULL) ? 0
           : blk_error(c, "out of memory");
}

static const PortSpec port1[] = { { "1", 0 } };

static const BlockType bt_ss = {
    .name = "StateSpace", .family = "control",
    .help = "continuous linear system x' = A x + B u, y = C x + D u (u of width m, y of width p)",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = ss_par, .n_params = SS_NP - 1, .flags = BT_FEEDTHROUGH,
    .ports = ss_ports, .widths = ss_widths, .setup = ss_setup_c, .init = ss_init,
    .output = ss_output, .derivs = ss_derivs, .rate = ss_rate,
};

static int dss_setup(BlockCtx *c)
{
    double period = 0, offset = 0;
    SsP s = ss_get(c);
    if (ts_param(c, SS_TS, 0, &period, &offset) < 0 || ss_setup(c) < 0)
        return -1;
    blk_set_nx(c, 0);
    blk_set_nd(c, s.n + s.p);
    blk_set_sample(c, period, offset);
    return blk_priv_alloc(c, (size_t)(s.n + 1) * sizeof(double), NULL) ? 0
           : blk_error(c, "out of memory");
}

static int dss_init(BlockCtx *c)
{
    ss_x0(c, blk_d(c));
    return 0;
}

static void dss_output(BlockCtx *c)
{
    SsP s = ss_get(c);
    const double *d = blk_d(c);
    if (blk_hit(c))
        ss_y(&s, d, blk_in(c, 0), blk_out(c, 0));
    else
        memcpy(blk_out(c, 0), d + s.n, (size_t)s.p * sizeof *d);
}

static void dss_update(BlockCtx *c)
{
    SsP s = ss_get(c);
    double *d = blk_d(c), *xn = blk_priv(c);
    const double *u = blk_in(c, 0);
    ss_y(&s, d, u, d + s.n);
    ss_ax_bu(&s, d, u, xn);
    memcpy(d, xn, (size_t)s.n * sizeof *d);
}

static const BlockType bt_dss = {
    .name = "DiscreteStateSpace", .family = "control",
    .help = "sampled linear system x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = ss_par, .n_params = SS_NP, .flags = BT_FEEDTHROUGH,
    .ports = ss_ports, .widths = ss_widths, .setup = dss_setup, .init = dss_init,
    .output = dss_output, .update = dss_update,
};

/*==== DiscreteTransferFunction ====*/

/* H(z) = (b0 z^n + ... + bn) / (z^n + a1 z^(n-1) + ... + an) after dividing
 * by den[0], per input element, in controllable canonical form:
 *   x1[k+1] = u[k] - sum a_i x_i[k],  x_i[k+1] = x_(i-1)[k],
 *   y[k] = b0 u[k] + sum (b_i - a_i b0) x_i[k].
 * d[e n .. e n + n): states of element e; d[w n + e]: its output held. */
enum { DTF_NUM, DTF_DEN, DTF_TS, DTF_NP };
static const ParamSpec dtf_par[] = {
    { .name = "num", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "numerator coefficients in descending powers of z" },
    { .name = "den", .kind = PK_EXPR, .deflt = "[1 0]", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "denominator coefficients in descending powers of z ([1 -0.5]: z - 0.5)" },
    { .name = "Ts", .kind = PK_EXPR, .deflt = NULL, .shape = PS_VECTOR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "sample time: period, or [period offset] with 0 <= offset < period" },
};
_Static_assert(COUNT(dtf_par) == DTF_NP, "DiscreteTransferFunction parameter table");

static RatP dtf_get(const BlockCtx *c) { return rat_get(c, DTF_NUM, DTF_DEN); }

static int dtf_ports(BlockCtx *c)
{
    double period = 0, offset = 0;
    return rat_check(c, DTF_NUM, DTF_DEN) < 0 ? -1 : ts_param(c, DTF_TS, 0, &period, &offset);
}

static int dtf_setup(BlockCtx *c)
{
    double period = 0, offset = 0;
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    ts_param(c, DTF_TS, 0, &period, &offset);
    RatP p = dtf_get(c);
    blk_set_nd(c, (p.n + 1) * w);
    blk_set_sample(c, period, offset);
    blk_set_feedthrough(c, 0, p.m == p.n + 1);
    return 0;
}

static void dtf_output(BlockCtx *c)
{
    RatP p = dtf_get(c);
    int w = blk_out_width(c, 0);
    const double *d = blk_d(c), *u = blk_in(c, 0);
    double *y = blk_out(c, 0);
    for (int e = 0; e < w; e++)
        y[e] = blk_hit(c) ? rat_y(&p, d + e * p.n, u[e]) : d[w * p.n + e];
}

/* The output held, then the states shifted (rat_next reads x before writing). */
static void dtf_update(BlockCtx *c)
{
    RatP p = dtf_get(c);
    int w = blk_out_width(c, 0);
    const double *u = blk_in(c, 0);
    double *d = blk_d(c);
    for (int e = 0; e < w; e++) {
        double *x = d + e * p.n;
        d[w * p.n + e] = rat_y(&p, x, u[e]);
        rat_next(&p, x, u[e], x);
    }
}

static const BlockType bt_dtf = {
    .name = "DiscreteTransferFunction", .family = "control",
    .help = "sampled transfer function num(z)/den(z), applied per input element",
    .conventions = "coefficients in descending powers of z: [1 -0.5] is z - 0.5 (not powers of 1/z)",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = dtf_par, .n_params = DTF_NP, .flags = BT_FEEDTHROUGH,
    .ports = dtf_ports, .widths = widths_like_input, .setup = dtf_setup,
    .output = dtf_output, .update = dtf_update,
};

/*==== Derivative ====*/

/* y = N s/(s + N) u per element: the derivative seen through a first-order
 * filter of bandwidth N (an exact derivative of an arbitrary signal is not
 * available to a variable-step integrator).  x' = N (u - x), y = N (u - x);
 * the filter starts at the input's initial value, so y(0) = 0. */
enum { DER_N, DER_NP };
static const ParamSpec der_par[] = {
    { .name = "N", .kind = PK_EXPR, .deflt = "1000", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "rad/s", .help = "filter bandwidth: y = N s/(s + N) u, the derivative below N" },
};
_Static_assert(COUNT(der_par) == DER_NP, "Derivative parameter table");

static int der_ports(BlockCtx *c)
{
    double N = blk_p(c, DER_N);
    return N > 0 && isfinite(N) ? 0 : blk_perror(c, DER_N, "must be positive and finite (got %g)", N);
}

static int der_setup(BlockCtx *c)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    blk_set_nx(c, w);
    return 0;
}

static void der_output(BlockCtx *c)
{
    double N = blk_p(c, DER_N), *y = blk_out(c, 0);
    const double *u = blk_in(c, 0), *x = blk_x(c);
    for (int i = 0, w = blk_nx(c); i < w; i++)
        y[i] = N * (u[i] - x[i]);
}

static void der_derivs(BlockCtx *c)
{
    double N = blk_p(c, DER_N), *dx = blk_dx(c);
    const double *u = blk_in(c, 0), *x = blk_x(c);
    for (int i = 0, w = blk_nx(c); i < w; i++)
        dx[i] = N * (u[i] - x[i]);
}

static int der_event(BlockCtx *c)
{
    if (!blk_at_start(c))
        return 0;
    const double *u = blk_in(c, 0);
    double *x = blk_x(c);
    int changed = 0;
    for (int i = 0, w = blk_nx(c); i < w; i++)
        if (x[i] != u[i]) {
            x[i] = u[i];
            changed = 1;
        }
    return changed;
}

/* y' = N (u' - x') */
static int der_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0), *u = blk_in(c, 0), *x = blk_x(c);
    if (!du)
        return -1;
    double N = blk_p(c, DER_N), *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_nx(c); i < w; i++)
        r[i] = N * (du[i] - N * (u[i] - x[i]));
    return 0;
}

static const BlockType bt_derivative = {
    .name = "Derivative", .family = "control",
    .help = "filtered derivative N s/(s + N) of each element (starts at 0)",
    .conventions = "N (rad/s) is the filter's corner: the output is close to du/dt well below N",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = der_par, .n_params = DER_NP, .flags = BT_FEEDTHROUGH,
    .ports = der_ports, .setup = der_setup, .output = der_output, .derivs = der_derivs,
    .event = der_event, .rate = der_rate,
};

const BlockType *const control_blocks[] = {
    &bt_clarke, &bt_inv_clarke, &bt_park, &bt_inv_park, &bt_pid, &bt_pi, &bt_pwm,
    &bt_ss, &bt_dss, &bt_dtf, &bt_derivative, NULL,
};
