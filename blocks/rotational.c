/* rotational.c: the rotational mechanical family, and the element callbacks
 * it shares with translational.c (the two domains differ only in names and
 * units; a translational block keeps its rotational twin's parameter order).
 *
 * Stamps follow PLECS's conventions (DESIGN.md section 5): port A is the
 * unmarked flange, B the marked one; a two-flange element is stamped from A
 * to B, so a branch's through variable and a constraint's multiplier are the
 * torque flowing from A to B, and relative speeds are e_B - e_A.
 *
 * Switching elements (friction, backlash, hard stop) decide at events with
 * thresholds scaled to the element: a condition g > 0 ("past") switches when
 * g exceeds its tolerance, and on the first pass at an instant also when it is
 * within tolerance and moving towards the threshold (simultaneous events:
 * rigidly coupled frictions reach their limits together).  Their zero-crossing
 * functions are g - 2 tol, so a condition left sitting on its threshold is
 * strictly on the near side when the integrator restarts and its crossing
 * cannot be missed.
 * SPDX-License-Identifier: MIT */
#include "mech.h"
#include "registry.h"

#define A NB_PORT(0)
#define B NB_PORT(1)

/* Tolerances of switching conditions. */
#define SWITCH_REL 1e-9   /* of a breakaway limit or a free-play width          */
#define SPEED_TOL  1e-9   /* rad/s or m/s: a relative speed this small is zero  */
#define FORCE_TOL  1e-6   /* N*m or N: a contact force this small is zero       */
#define LENGTH_TOL 1e-9   /* rad or m: gap tolerance of a one-sided hard stop   */

/*---- helpers ----*/

/* e_A - e_B = 0: its multiplier is the torque from A to B. */
static int joint(NetBuild *nb)
{
    static const int term[2] = { A, B };
    static const double coef[2] = { 1.0, -1.0 };
    return nb_con(nb, 2, term, coef, -1, 0.0, 0.0);
}

/* Probe of the relative speed e_B - e_A. */
static int speed_probe(NetBuild *nb)
{
    int p = nb_probe(nb);
    nb_pe(nb, p, B, 1.0);
    nb_pe(nb, p, A, -1.0);
    return p;
}

static int need_positive(BlockCtx *c, int idx)
{
    double v = blk_p(c, idx);
    return v > 0 && isfinite(v) ? 0 : blk_perror(c, idx, "must be positive and finite (it is %g)", v);
}

/* Condition g > 0 means "past the threshold" (see the top of the file). */
static int past(const BlockCtx *c, double g, double rate, double tol)
{
    if (g > tol)
        return 1;
    return blk_event_pass(c) == 0 && g >= -tol && rate > 0;
}

/*---- sources and bodies ----*/

/* Sources and sensors: "reference" (param 0) ties flange A to the frame. */
int mech_ref_ports(BlockCtx *c)
{
    if (blk_pbool(c, 0))
        blk_phys_off(c, 0);
    return 0;
}

int mech_body_ports(BlockCtx *c) { return need_positive(c, 0); }

/* A body: its inertia from its flange to the frame; two connected flanges
 * are one rigid body (a joint), and an unconnected one is left out. */
int mech_body_stamp(BlockCtx *c, NetBuild *nb)
{
    int ca = blk_phys_connected(c, 0), cb = blk_phys_connected(c, 1);
    nb_cap(nb, ca || !cb ? A : B, NB_REF, blk_p(c, 0), blk_p(c, 1));
    if (ca && cb)
        joint(nb);
    return 0;
}

/* Controlled torque/force from A to B: positive input drives B forward. */
int mech_through_stamp(BlockCtx *c, NetBuild *nb)
{
    nb_src(nb, A, B, 0, 1.0, 0.0);
    return 0;
}

int mech_const_through_stamp(BlockCtx *c, NetBuild *nb)
{
    nb_src(nb, A, B, -1, 0.0, blk_p(c, 1));
    return 0;
}

/* Controlled speed: e_B - e_A = u, i.e. e_A - e_B = -u. */
int mech_speed_stamp(BlockCtx *c, NetBuild *nb)
{
    static const int term[2] = { A, B };
    static const double coef[2] = { 1.0, -1.0 };
    nb_con(nb, 2, term, coef, 0, -1.0, 0.0);
    return 0;
}

/*---- position sources: e_B - e_A = the input's rate, a drive value ----*/

/* A jump of the input within an instant: beyond its round-off (relative to
 * its size, and what it moves in a time window far above the integrator's
 * root location, where a continuous input may switch its formula), or an
 * absolute floor */
#define JUMP_REL  1e-9
#define JUMP_TIME 1e-10   /* relative to 1 + |t| */
#define JUMP_ABS  1e-12

/* input and rate: at the last evaluation on the way to an instant (pre),
 * and what the instant compares with (0) */
typedef struct { double u0, r0, u_pre, r_pre, t_pre; } PosSrc;

/* The input is feedthrough: the drive value is its rate at the same
 * evaluation, which the engine then computes at every evaluation. */
int mech_position_setup(BlockCtx *c)
{
    blk_set_ndrive(c, 1);
    blk_set_feedthrough(c, 0, 1);
    blk_use_in_rates(c);
    return blk_priv_alloc(c, sizeof(PosSrc), NULL) ? 0 : blk_error(c, "out of memory");
}

/* Rates are known once the blocks are set up: a source whose input has none
 * cannot move its flange. */
int mech_position_init(BlockCtx *c)
{
    if (blk_in_rate(c, 0))
        return 0;
    return blk_error(c, "its input has no known rate (time derivative), and the flange moves at that "
                     "rate: drive it from a continuous block that has one (Sine, Ramp, Integrator, "
                     "TransferFunction, Lookup1D, SignalFromFile with linear interpolation, or a Gain or "
                     "Sum of those), not a Step, a discrete or a switched signal");
}

static double in_rate0(const BlockCtx *c)
{
    const double *r = blk_in_rate(c, 0);
    return r ? r[0] : 0.0;
}

void mech_position_output(BlockCtx *c)
{
    PosSrc *ps = blk_priv(c);
    blk_drive(c)[0] = in_rate0(c);
    if (!blk_in_instant(c)) {
        ps->u_pre = blk_in(c, 0)[0];
        ps->r_pre = in_rate0(c);
        ps->t_pre = blk_t(c);
    }
}

/* A position that jumps at an event (a hold or a table stepping) would need
 * an infinite speed: the rate the flange follows knows nothing of it.  A
 * continuous input keeps its value through an instant; a change from the
 * last evaluation on the way to it (the step's end) or between passes is a
 * jump.  The start is exempt: the flange starts where the input starts. */
int mech_position_event(BlockCtx *c)
{
    PosSrc *ps = blk_priv(c);
    double u = blk_in(c, 0)[0], r = in_rate0(c);
    if (blk_at_start(c)) {
        ps->u0 = u;
        ps->r0 = r;
        return 0;
    }
    if (blk_event_pass(c) == 0) {      /* the value on the way here, if at this time */
        int pre = ps->t_pre == blk_t(c);
        ps->u0 = pre ? ps->u_pre : u;
        ps->r0 = pre ? ps->r_pre : r;
    }
    double tol = JUMP_REL * (fabs(u) + fabs(ps->u0)) + JUMP_ABS
               + JUMP_TIME * (1 + fabs(blk_t(c))) * fmax(fabs(r), fabs(ps->r0));
    if (!(fabs(u - ps->u0) <= tol))
        blk_error(c, "its input jumps from %.9g to %.9g: a position source cannot follow a jump (the "
                  "speed would be infinite); give it a continuous position, or drive the flange "
                  "with a speed source", ps->u0, u);
    return 0;
}

int mech_position_stamp(BlockCtx *c, NetBuild *nb)
{
    static const int term[2] = { A, B };
    static const double coef[2] = { 1.0, -1.0 };
    nb_con(nb, 2, term, coef, NB_SELF(0), -1.0, 0.0);
    return 0;
}

/*---- springs and dampers ----*/

int mech_spring_ports(BlockCtx *c) { return need_positive(c, 0); }

/* tau = -c dtheta is an inductive branch A -> B with L = 1/c:
 * (1/c) dtau/dt = e_A - e_B; initial torque -c dtheta0. */
int mech_spring_stamp(BlockCtx *c, NetBuild *nb)
{
    double k = blk_p(c, 0);
    nb_ind(nb, A, B, 1.0 / k, -k * blk_p(c, 2));
    return 0;
}

/* tau = -D (e_B - e_A) = D (e_A - e_B).  D = 0 is no branch at all, so a
 * zero damper does not count as damping in the network's structure. */
int mech_damper_stamp(BlockCtx *c, NetBuild *nb)
{
    double d = blk_p(c, 0);
    if (d > 0)
        nb_cond(nb, A, B, d);
    return 0;
}

/*---- friction: mode 0 stuck, +1 sliding forward, -1 backward ----*/

enum { PR_SPEED, PR_FORCE };   /* probes of the switching elements */

int mech_friction_ports(BlockCtx *c)
{
    if (blk_p(c, 1) > blk_p(c, 0))
        return blk_perror(c, 1, "the Coulomb level %g must not exceed the breakaway level %g",
                          blk_p(c, 1), blk_p(c, 0));
    return 0;
}

/* Friction, backlash, hard stop: one mode, two zero crossings. */
int mech_switch_setup(BlockCtx *c)
{
    blk_set_nmode(c, 1);
    blk_set_nzc(c, 2);
    return 0;
}

/* Sliding until the initial event looks at the relative speed: a stuck start
 * would project a body's initial speed away before anyone could look. */
int mech_friction_init(BlockCtx *c)
{
    blk_mode(c)[0] = 1;
    return 0;
}

/* Stuck: a joint that holds up to brk.  Sliding: the Coulomb force from A to
 * B as a source k u + k0 (u signal input `in`, or none), and the viscous
 * part c_v. */
static void friction_stamp(BlockCtx *c, NetBuild *nb, double brk, int in, double k, double k0, double cv)
{
    speed_probe(nb);
    int pf = nb_probe(nb);
    if (blk_mode(c)[0] == 0) {
        int j = joint(nb);
        nb_con_limit(nb, j, brk);
        nb_pl(nb, pf, j, 1.0);
        return;
    }
    nb_ps(nb, pf, nb_src(nb, A, B, in, k, k0), 1.0);
    if (cv > 0) {
        nb_cond(nb, A, B, cv);
        nb_pe(nb, pf, A, cv);
        nb_pe(nb, pf, B, -cv);
    }
}

/* sliding: -(F_C sign(v) + c_v v) from A to B, with v = e_B - e_A */
int mech_friction_stamp(BlockCtx *c, NetBuild *nb)
{
    friction_stamp(c, nb, blk_p(c, 0), -1, 0.0, -blk_p(c, 1) * blk_mode(c)[0], blk_p(c, 2));
    return 0;
}

/* with a floor, so that a zero breakaway's condition is never exactly zero */
static double brk_tol(double brk) { return SWITCH_REL * brk + 1e-3 * FORCE_TOL; }

static void friction_zc(BlockCtx *c, double brk, double *g)
{
    int s = blk_mode(c)[0];
    if (s == 0) {
        double f = blk_probe(c, PR_FORCE), tol = brk_tol(brk);
        g[0] = f - brk - 2 * tol;
        g[1] = -f - brk - 2 * tol;
    } else {
        g[0] = -s * blk_probe(c, PR_SPEED) - 2 * SPEED_TOL;
        g[1] = -1;
    }
}

void mech_friction_zc(BlockCtx *c, double *g) { friction_zc(c, blk_p(c, 0), g); }

/* The breakaway limit brk changes at the rate brk_rate. */
static int friction_event(BlockCtx *c, double brk, double brk_rate)
{
    int *mode = blk_mode(c), old = mode[0];
    if (old == 0) {
        /* stuck: break away when the holding force exceeds the limit; it
         * then slides the way the force pushes (a force from A to B beyond
         * +brk is holding B back, so B slides backwards relative to A) */
        double f = blk_probe(c, PR_FORCE), fr = blk_probe_rate(c, PR_FORCE), tol = brk_tol(brk);
        if (past(c, f - brk, fr - brk_rate, tol))
            mode[0] = -1;
        else if (past(c, -f - brk, -fr - brk_rate, tol))
            mode[0] = 1;
    } else {
        double v = blk_probe(c, PR_SPEED);
        if (blk_at_start(c) && blk_event_pass(c) == 0)
            mode[0] = fabs(v) <= SPEED_TOL ? 0 : v > 0 ? 1 : -1;
        else if (past(c, -old * v, -old * blk_probe_rate(c, PR_SPEED), SPEED_TOL))
            mode[0] = 0;    /* stuck; the next pass breaks it away again if needed */
    }
    return mode[0] != old;
}

int mech_friction_event(BlockCtx *c) { return friction_event(c, blk_p(c, 0), 0.0); }

/*---- controlled friction (clutches, brakes): the limits scale with the
 *     normal force fn (input 0); fn <= 0 is disengaged.  Mode 1 says, while
 *     sliding, whether fn > 0 (the Coulomb force mu_C geo fn is then a source
 *     in fn; disengaged it is 0, so a negative fn never pushes); stuck, it is
 *     1, so that the configurations of a stuck element are one.  The
 *     Coulomb force is continuous at fn = 0: where exactly it switches does
 *     not matter, and FORCE_TOL serves as its hysteresis. ----*/

int mech_cfric_check(BlockCtx *c, int i_geo)
{
    if (i_geo >= 0 && !(blk_p(c, i_geo) > 0))
        return blk_perror(c, i_geo, "must be positive (it is %g)", blk_p(c, i_geo));
    if (blk_p(c, CF_MU_C) > blk_p(c, CF_MU_BRK))
        return blk_perror(c, CF_MU_C, "the Coulomb coefficient %g must not exceed the breakaway "
                          "coefficient %g", blk_p(c, CF_MU_C), blk_p(c, CF_MU_BRK));
    return 0;
}

int mech_cfric_setup(BlockCtx *c)
{
    blk_set_nmode(c, 2);
    blk_set_nzc(c, 3);
    return 0;
}

/* Sliding and engaged, so that the first stamp learns the input. */
int mech_cfric_init(BlockCtx *c)
{
    blk_mode(c)[0] = 1;
    blk_mode(c)[1] = 1;
    return 0;
}

static double cf_fn(const BlockCtx *c) { return blk_in(c, 0)[0]; }

static double cf_fn_rate(const BlockCtx *c)
{
    const double *r = blk_in_rate(c, 0);
    return r ? r[0] : 0.0;
}

/* The breakaway limit mu_brk geo max(fn, 0) now, and its rate. */
static double cf_limit(const BlockCtx *c, double geo, double *rate)
{
    double fn = cf_fn(c), mu = blk_p(c, CF_MU_BRK) * geo, fr = cf_fn_rate(c);
    *rate = fn > 0 || (fn == 0 && fr > 0) ? mu * fr : 0.0;
    return fn > 0 ? mu * fn : 0.0;
}

/* The limit a stuck element's topology is built with is the one at that
 * instant: it shares the load of redundant stuck frictions (DESIGN.md,
 * appendix, step 6), which the network decides when it builds the topology. */
int mech_cfric_stamp(BlockCtx *c, NetBuild *nb, double geo)
{
    double rate, brk = cf_limit(c, geo, &rate);
    int *mode = blk_mode(c);
    if (!isfinite(brk))
        brk = 0;          /* the event callback reports a normal force that is not finite */
    double k = -blk_p(c, CF_MU_C) * geo * mode[0] * (mode[1] != 0);
    friction_stamp(c, nb, brk, 0, k, 0.0, blk_p(c, CF_CV));
    return 0;
}

void mech_cfric_zc(BlockCtx *c, double *g, double geo)
{
    double rate, brk = cf_limit(c, geo, &rate);
    const int *mode = blk_mode(c);
    friction_zc(c, isfinite(brk) ? brk : 0, g);
    double fn = cf_fn(c);
    if (mode[0] == 0)
        g[2] = -1;
    else
        g[2] = (mode[1] ? -fn : fn) - 2 * FORCE_TOL;
}

int mech_cfric_event(BlockCtx *c, double geo)
{
    double fn = cf_fn(c), fr = cf_fn_rate(c);
    if (!isfinite(fn)) {
        blk_error(c, "the normal force fn is %g; it must be finite", fn);
        return 0;
    }
    int *mode = blk_mode(c), old = mode[1];
    double rate, brk = cf_limit(c, geo, &rate);
    int changed = friction_event(c, brk, rate);
    if (mode[0] == 0)
        mode[1] = 1;
    else if (mode[1] && past(c, -fn, -fr, FORCE_TOL))
        mode[1] = 0;
    else if (!mode[1] && past(c, fn, fr, FORCE_TOL))
        mode[1] = 1;
    return changed || mode[1] != old;
}

void mech_mode_output(BlockCtx *c)
{
    int s = blk_mode(c)[0];
    blk_out(c, 0)[0] = s == 1 ? 1.0 : s == -1 ? -1.0 : 0.0;
}

/*---- backlash and hard stop: mode 0 free, +1 upper / -1 lower contact,
 *     2 permanently joined (no free play); state x = relative displacement ----*/

int mech_stop_stamp(BlockCtx *c, NetBuild *nb)
{
    speed_probe(nb);
    int pf = nb_probe(nb), mode = blk_mode(c)[0];
    if (mode == 2)          /* no free play: a permanent joint nobody reads */
        joint(nb);
    else if (mode != 0)     /* in contact: the contact torque decides release */
        nb_pl(nb, pf, joint(nb), 1.0);
    return 0;
}

void mech_stop_derivs(BlockCtx *c)
{
    blk_dx(c)[0] = blk_mode(c)[0] == 0 ? blk_probe(c, PR_SPEED) : 0.0;
}

static int stop_init(BlockCtx *c, double lo, double hi, double x0)
{
    blk_x(c)[0] = x0;
    blk_mode(c)[0] = lo == hi ? 2 : 0;
    return 0;
}

static double gap_tol(double lo, double hi)
{
    return isfinite(hi - lo) ? SWITCH_REL * (hi - lo) : LENGTH_TOL;
}

static void stop_zc(BlockCtx *c, double lo, double hi, double *g)
{
    int s = blk_mode(c)[0];
    double x = blk_x(c)[0], tol = gap_tol(lo, hi);
    g[0] = g[1] = -1;
    if (s == 0) {
        if (isfinite(hi))
            g[0] = x - hi - 2 * tol;
        if (isfinite(lo))
            g[1] = lo - x - 2 * tol;
    } else if (s != 2)      /* contact releases when the force would pull */
        g[0] = s * blk_probe(c, PR_FORCE) - 2 * FORCE_TOL;
}

static int stop_event(BlockCtx *c, double lo, double hi)
{
    int *mode = blk_mode(c), old = mode[0];
    double *x = blk_x(c);
    if (old == 0) {
        double v = blk_probe(c, PR_SPEED), tol = gap_tol(lo, hi);
        if (isfinite(hi) && past(c, x[0] - hi, v, tol)) {
            mode[0] = 1;
            x[0] = hi;          /* exactly at the stop: the gap is closed */
        } else if (isfinite(lo) && past(c, lo - x[0], -v, tol)) {
            mode[0] = -1;
            x[0] = lo;
        }
    } else if (old != 2) {
        /* in contact at the upper stop the force from A to B is negative
         * (it holds B back); it would pull when it turns positive */
        double f = old * blk_probe(c, PR_FORCE), fr = old * blk_probe_rate(c, PR_FORCE);
        if (past(c, f, fr, FORCE_TOL))
            mode[0] = 0;
    }
    return mode[0] != old;
}

/* Backlash: params b (total free play), theta0/x0 (initial displacement). */
int mech_backlash_ports(BlockCtx *c)
{
    double h = blk_p(c, 0) / 2, x0 = blk_p(c, 1);
    if (!isfinite(h))
        return blk_perror(c, 0, "must be finite (it is %g)", 2 * h);
    if (fabs(x0) > h)
        return blk_perror(c, 1, "the initial displacement %g is outside the free play [%g, %g]", x0, -h, h);
    return 0;
}

int mech_backlash_init(BlockCtx *c)
{
    double h = blk_p(c, 0) / 2;
    return stop_init(c, -h, h, blk_p(c, 1));
}

void mech_backlash_zc(BlockCtx *c, double *g)
{
    double h = blk_p(c, 0) / 2;
    stop_zc(c, -h, h, g);
}

int mech_backlash_event(BlockCtx *c)
{
    double h = blk_p(c, 0) / 2;
    return stop_event(c, -h, h);
}

/* Hard stop: params upper limit, lower limit, initial displacement. */
int mech_hardstop_ports(BlockCtx *c)
{
    double hi = blk_p(c, 0), lo = blk_p(c, 1), x0 = blk_p(c, 2);
    if (!(lo <= hi))
        return blk_perror(c, 1, "the lower limit %g is above the upper limit %g", lo, hi);
    if (!(x0 >= lo && x0 <= hi))
        return blk_perror(c, 2, "the initial displacement %g is outside the limits [%g, %g]", x0, lo, hi);
    return 0;
}

int mech_hardstop_init(BlockCtx *c) { return stop_init(c, blk_p(c, 1), blk_p(c, 0), blk_p(c, 2)); }
void mech_hardstop_zc(BlockCtx *c, double *g) { stop_zc(c, blk_p(c, 1), blk_p(c, 0), g); }
int mech_hardstop_event(BlockCtx *c) { return stop_event(c, blk_p(c, 1), blk_p(c, 0)); }

/* setup of backlash and hard stop: the displacement state */
int mech_stop_setup(BlockCtx *c)
{
    blk_set_nx(c, 1);
    return mech_switch_setup(c);
}

/*---- gear (rotational only) ----*/

static int gear_ports(BlockCtx *c)
{
    double g = blk_p(c, 0);
    return g != 0 && isfinite(g) ? 0 : blk_perror(c, 0, "must be nonzero and finite (it is %g)", g);
}

/* e_B = g e_A as g e_A - e_B = 0: the torque at B is the multiplier, the
 * torque at A is g times it (lossless). */
static int gear_stamp(BlockCtx *c, NetBuild *nb)
{
    const int term[2] = { A, B };
    const double coef[2] = { blk_p(c, 0), -1.0 };
    nb_con(nb, 2, term, coef, -1, 0.0, 0.0);
    return 0;
}

/*---- descriptors ----*/

static const PhysPortSpec ab[] = { { "A", DOM_ROT }, { "B", DOM_ROT } };
static const PhysPortSpec ref_port[] = { { "A", DOM_ROT } };
static const PortSpec state_out[] = { { "state", 1 } };
static const PortSpec t_in[] = { { "T", 1 } };
static const PortSpec w_in[] = { { "w", 1 } };
static const PortSpec theta_in[] = { { "theta", 1 } };
static const PortSpec fn_in[] = { { "fn", 1 } };

#define REF_PARAM { "reference", PK_BOOL, "1", PS_SCALAR, NAN, NAN, "", \
                    "flange A tied to the reference frame inside the block (connect B only)", NULL }
/* the line every block with "reference" adds to its conventions */
#define REF_CONV "reference (true by default) ties flange A to the reference frame: connect B only"

static const ParamSpec inertia_params[] = {
    { "J", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "kg*m^2", "moment of inertia", NULL },
    { "w0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad/s", "initial speed", NULL },
    { "theta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "initial angle (no effect on the dynamics)", NULL },
};

static const BlockType inertia = {
    .name = "Inertia", .family = "rotational",
    .help = "rotating body: J dw/dt = sum of the torques into its two rigidly joined flanges",
    .conventions = "flanges A and B are one rigid body: the same angle (rad) and speed (rad/s) at both\n"
                   "w0 and theta0 are absolute: relative to the reference frame",
    .phys = ab, .n_phys = 2, .params = inertia_params, .n_params = COUNT(inertia_params),
    .flags = BT_PHYSICAL | BT_MAY_FLOAT,
    .ports = mech_body_ports, .stamp = mech_body_stamp,
};

static const ParamSpec ref_params[] = { REF_PARAM };

static const BlockType torque_source = {
    .name = "TorqueSource", .family = "rotational",
    .help = "controlled torque from flange A to flange B (input T)",
    .conventions = "a positive input T (N*m) acts from A to B: it drives flange B forward and A backward\n"
                   REF_CONV,
    .in = t_in, .n_in = 1, .phys = ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .stamp = mech_through_stamp,
};

static const ParamSpec ctorque_params[] = {
    REF_PARAM,
    { "tau", PK_EXPR, "1", PS_SCALAR, NAN, NAN, "N*m", "torque from A to B", NULL },
};

static const BlockType constant_torque = {
    .name = "ConstantTorque", .family = "rotational",
    .help = "constant torque tau from flange A to flange B",
    .conventions = "a positive tau (N*m) acts from A to B: it drives flange B forward and A backward\n"
                   REF_CONV,
    .phys = ab, .n_phys = 2, .params = ctorque_params, .n_params = COUNT(ctorque_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .stamp = mech_const_through_stamp,
};

static const BlockType speed_source = {
    .name = "RotationalSpeedSource", .family = "rotational",
    .help = "controlled speed of flange B relative to flange A (input w)",
    .conventions = "the input w (rad/s) is the speed of flange B relative to flange A: positive turns B "
                   "forward\n"
                   REF_CONV,
    .in = w_in, .n_in = 1, .phys = ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .stamp = mech_speed_stamp,
};

static const BlockType position_source = {
    .name = "RotationalPositionSource", .family = "rotational",
    .help = "controlled angle of flange B relative to flange A (input theta): B turns at the input's "
            "rate, which must be known; the angle starts at the input's initial value",
    .conventions = "the input theta (rad) is the angle of flange B relative to flange A; B turns at its rate (rad/s)\n"
                   "the flange starts at the input's initial value: a sensor reads the input when its theta0 is that\n"
                   REF_CONV,
    .in = theta_in, .n_in = 1, .phys = ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .setup = mech_position_setup,
    .init = mech_position_init, .output = mech_position_output, .event = mech_position_event,
    .stamp = mech_position_stamp,
};

static const ParamSpec spring_params[] = {
    { "c", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N*m/rad", "spring constant", NULL },
    { "theta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "equilibrium (unstretched) displacement", NULL },
    { "dtheta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "initial deformation", NULL },
};

static const BlockType torsion_spring = {
    .name = "TorsionSpring", .family = "rotational",
    .help = "ideal torsion spring: torque from A to B = -c (deformation)",
    .conventions = "deformation = angle of B relative to A minus theta0 (rad); dtheta0 is its value at "
                   "the start\n"
                   "torque from A to B = -c deformation: with B twisted ahead of A, it holds B back",
    .phys = ab, .n_phys = 2, .params = spring_params, .n_params = COUNT(spring_params),
    .flags = BT_PHYSICAL, .ports = mech_spring_ports, .stamp = mech_spring_stamp,
};

static const ParamSpec damper_params[] = {
    { "D", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N*m*s/rad", "damper constant", NULL },
    { "theta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "initial displacement (no effect on the dynamics)", NULL },
};

static const BlockType rotational_damper = {
    .name = "RotationalDamper", .family = "rotational",
    .help = "ideal viscous damper: torque from A to B = -D (speed of B relative to A)",
    .conventions = "torque from A to B = -D (w_B - w_A): it opposes the speed of B relative to A",
    .phys = ab, .n_phys = 2, .params = damper_params, .n_params = COUNT(damper_params),
    .flags = BT_PHYSICAL, .stamp = mech_damper_stamp,
};

static const ParamSpec gear_params[] = {
    { "g", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "", "gear ratio: B turns g times as fast as A", NULL },
};

static const BlockType gear = {
    .name = "Gear", .family = "rotational",
    .help = "ideal gear: w_B = g w_A, torque at B = torque at A / g",
    .conventions = "g is PLECS's ratio: flange B turns g times as fast as flange A (w_B = g w_A)\n"
                   "Modelica's IdealGear ratio is its inverse: ratio = 1/g (flange_a = A, flange_b = B)\n"
                   "torque at B = torque at A / g (lossless); a negative g turns B against A",
    .phys = ab, .n_phys = 2, .params = gear_params, .n_params = COUNT(gear_params),
    .flags = BT_PHYSICAL, .ports = gear_ports, .stamp = gear_stamp,
};

static const ParamSpec backlash_params[] = {
    { "b", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "rad", "total backlash (0: a rigid joint)", NULL },
    { "theta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "initial displacement of B relative to A", NULL },
};

static const BlockType rotational_backlash = {
    .name = "RotationalBacklash", .family = "rotational",
    .help = "free play of total width b; flanges lock at +-b/2 (inelastic) until the torque would pull; "
            "output state -1/0/+1",
    .conventions = "displacement = angle of B relative to A (rad), free within [-b/2, b/2]: b is the "
                   "total play\n"
                   "output state: +1 in contact at +b/2, -1 at -b/2, 0 free",
    .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = backlash_params, .n_params = COUNT(backlash_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = mech_backlash_ports, .setup = mech_stop_setup, .init = mech_backlash_init,
    .output = mech_mode_output, .derivs = mech_stop_derivs, .zc = mech_backlash_zc,
    .event = mech_backlash_event, .stamp = mech_stop_stamp,
};

static const ParamSpec hardstop_params[] = {
    { "theta_max", PK_EXPR, "inf", PS_SCALAR, -INFINITY, INFINITY, "rad", "upper limit (inf: none)", NULL },
    { "theta_min", PK_EXPR, "-inf", PS_SCALAR, -INFINITY, INFINITY, "rad", "lower limit (-inf: none)", NULL },
    { "theta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "initial displacement of B relative to A", NULL },
};

static const BlockType rotational_hard_stop = {
    .name = "RotationalHardStop", .family = "rotational",
    .help = "displacement of B relative to A limited to [theta_min, theta_max]; output state -1/0/+1",
    .conventions = "displacement = angle of B relative to A (rad), held within [theta_min, theta_max]\n"
                   "output state: +1 at theta_max, -1 at theta_min, 0 between",
    .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = hardstop_params, .n_params = COUNT(hardstop_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = mech_hardstop_ports, .setup = mech_stop_setup, .init = mech_hardstop_init,
    .output = mech_mode_output, .derivs = mech_stop_derivs, .zc = mech_hardstop_zc,
    .event = mech_hardstop_event, .stamp = mech_stop_stamp,
};

static const ParamSpec friction_params[] = {
    { "tau_brk", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N*m", "breakaway friction torque", NULL },
    { "tau_C", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N*m", "Coulomb friction torque (<= tau_brk)", NULL },
    { "c_v", PK_EXPR, "0", PS_SCALAR, 0, NAN, "N*m*s/rad", "viscous friction coefficient", NULL },
};

static const BlockType rotational_friction = {
    .name = "RotationalFriction", .family = "rotational",
    .help = "stick/slip friction between A and B: stuck up to tau_brk, sliding -(tau_C sign w + c_v w); "
            "output state -1/0/+1",
    .conventions = "w = speed of B relative to A; sliding, the torque from A to B is -(tau_C sign w + "
                   "c_v w)\n"
                   "tau_brk and tau_C are magnitudes (N*m, >= 0): the friction always opposes the slip\n"
                   "output state: +1 sliding with w > 0, -1 with w < 0, 0 stuck",
    .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = friction_params, .n_params = COUNT(friction_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = mech_friction_ports, .setup = mech_switch_setup, .init = mech_friction_init,
    .output = mech_mode_output, .zc = mech_friction_zc, .event = mech_friction_event,
    .stamp = mech_friction_stamp,
};

/*---- clutch and brake: controlled friction with the effective radius R ----*/

enum { CF_R = CF_OWN, CF_REF };

static int clutch_ports(BlockCtx *c) { return mech_cfric_check(c, CF_R); }

static int brake_ports(BlockCtx *c)
{
    if (blk_pbool(c, CF_REF))
        blk_phys_off(c, 0);
    return mech_cfric_check(c, CF_R);
}

static int clutch_stamp(BlockCtx *c, NetBuild *nb) { return mech_cfric_stamp(c, nb, blk_p(c, CF_R)); }
static void clutch_zc(BlockCtx *c, double *g) { mech_cfric_zc(c, g, blk_p(c, CF_R)); }
static int clutch_event(BlockCtx *c) { return mech_cfric_event(c, blk_p(c, CF_R)); }

#define CFRIC_PARAMS \
    { "mu_brk", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "", "breakaway (static) friction coefficient", NULL }, \
    { "mu_C", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "", "Coulomb (sliding) friction coefficient (<= mu_brk)", NULL }, \
    { "c_v", PK_EXPR, "0", PS_SCALAR, 0, NAN, "N*m*s/rad", \
      "viscous friction coefficient while sliding, engaged or not", NULL }, \
    { "R", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "m", \
      "effective friction radius (plates: N (r_o + r_i)/2 for N friction faces)", NULL }

static const ParamSpec clutch_params[] = { CFRIC_PARAMS };
static const ParamSpec brake_params[] = {
    CFRIC_PARAMS,
    { "reference", PK_BOOL, "1", PS_SCALAR, NAN, NAN, "", "housing (flange A) fixed to the reference frame", NULL },
};

static const BlockType rotational_clutch = {
    .name = "RotationalClutch", .family = "rotational",
    .help = "stick/slip friction between A and B pressed by the normal force fn (input): stuck up to "
            "mu_brk R fn, sliding -(mu_C R fn sign w + c_v w); fn <= 0 disengaged; output state -1/0/+1",
    .conventions = "w = speed of B relative to A; sliding, the torque from A to B is -(mu_C R fn sign w + c_v w)\n"
                   "fn (N) presses the plates: stuck while the torque held is within mu_brk R fn; fn <= 0 is disengaged\n"
                   "output state: +1 sliding with w > 0, -1 with w < 0, 0 stuck",
    .in = fn_in, .n_in = 1, .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = clutch_params, .n_params = COUNT(clutch_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = clutch_ports, .setup = mech_cfric_setup, .init = mech_cfric_init,
    .output = mech_mode_output, .zc = clutch_zc, .event = clutch_event, .stamp = clutch_stamp,
};

static const BlockType rotational_brake = {
    .name = "RotationalBrake", .family = "rotational",
    .help = "a clutch whose flange A is the housing, on the reference frame unless reference is false: "
            "stuck up to mu_brk R fn, sliding -(mu_C R fn sign w + c_v w); output state -1/0/+1",
    .conventions = "flange A is the housing; a brake whose housing moves is a clutch\n"
                   REF_CONV "\n"
                   "w = speed of B relative to A; sliding, the torque from A to B is -(mu_C R fn sign w + c_v w)\n"
                   "fn (N) presses the brake: stuck while the torque held is within mu_brk R fn; fn <= 0 is released\n"
                   "output state: +1 sliding with w > 0, -1 with w < 0, 0 stuck",
    .in = fn_in, .n_in = 1, .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = brake_params, .n_params = COUNT(brake_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = brake_ports, .setup = mech_cfric_setup, .init = mech_cfric_init,
    .output = mech_mode_output, .zc = clutch_zc, .event = clutch_event, .stamp = clutch_stamp,
};

static const BlockType rotational_reference = {
    .name = "RotationalReference", .family = "rotational",
    .help = "the rotational reference frame (angle and speed 0)",
    .phys = ref_port, .n_phys = 1, .flags = BT_REFERENCE,
};

const BlockType *const rotational_blocks[] = {
    &inertia, &torque_source, &constant_torque, &speed_source, &torsion_spring, &rotational_damper,
    &gear, &rotational_backlash, &rotational_hard_stop, &rotational_friction, &rotational_reference,
    &position_source, &rotational_clutch, &rotational_brake, NULL,
};
