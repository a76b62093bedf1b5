/* power.c: power semiconductors: IGBT, IGBT with antiparallel diode, and the
 * two-level three-phase bridge built of six of those.  Every device is
 * stamped into the one network solver like the diode (electrical.c): on, a
 * joint behind its forward voltage (or a resistor with Ron); off, open, with
 * blocking conditions the network reads (a gated IGBT blocks like a diode,
 * an ungated one blocks any voltage; the antiparallel diode always blocks
 * like a diode).  An ideal IGBT with an ideal antiparallel diode, gated on,
 * is a closed switch in both directions, so its current may reverse without
 * an event.  Terminals: collector "c", emitter "e"; the bridge has DC "p",
 * "n" and AC "a", "b", "c".
 * SPDX-License-Identifier: MIT */
#include "registry.h"

#include <string.h>

/* Tolerances as the diode's: round-off relative to the network's terms. */
#define SW_REL   1e-10
#define SW_V_ABS 1e-12   /* V */
#define SW_I_ABS 1e-12   /* A */
#define GATE_EPS 1e-12

/*---- one device ----*/

enum { M_OFF, M_IGBT, M_DIODE, M_CLOSED };   /* conduction mode */
enum { PR_MI, PR_MD, PR_I, PR_N };           /* probes: IGBT and diode margins, current c->e */
enum { ZC_N = 2 };                           /* zero crossings of a device */

typedef struct {
    int igbt, diode;            /* the parts it has */
    double vf, ron, vfd, rond;
} Dev;

static int dev_ideal(const Dev *d)
{
    return d->igbt && d->diode && d->vf == 0 && d->ron == 0 && d->vfd == 0 && d->rond == 0;
}

/* e_c - e_e = k0 (a joint behind a forward voltage): its multiplier is the
 * current from c to e. */
static int dev_joint(NetBuild *nb, int c, int e, double k0)
{
    const int term[2] = { c, e };
    const double coef[2] = { 1.0, -1.0 };
    return nb_con(nb, 2, term, coef, -1, 0.0, k0);
}

/* Conducting from a to b with forward voltage vf and resistance ron; probe
 * pi reads the current a -> b times sign. */
static void dev_conduct(NetBuild *nb, int a, int b, double vf, double ron, int pi, double sign)
{
    if (ron > 0) {
        nb_cond(nb, a, b, 1.0 / ron);
        if (vf != 0)
            nb_src(nb, a, b, -1, 0.0, -vf / ron);
        nb_pe(nb, pi, a, sign / ron);
        nb_pe(nb, pi, b, -sign / ron);
        nb_pk(nb, pi, -sign * vf / ron);
    } else
        nb_pl(nb, pi, dev_joint(nb, a, b, vf), sign);
}

/* Stamp a device in mode `mode` with effective gate `gate` between
 * terminals c and e; it declares PR_N probes. */
static void dev_stamp(NetBuild *nb, const Dev *d, int c, int e, int mode, int gate)
{
    int pmi = nb_probe(nb), pmd = nb_probe(nb), pi = nb_probe(nb);
    nb_pe(nb, pmi, c, 1.0);              /* v_ce - Vf */
    nb_pe(nb, pmi, e, -1.0);
    nb_pk(nb, pmi, -d->vf);
    nb_pe(nb, pmd, e, 1.0);              /* v_ec - Vfd */
    nb_pe(nb, pmd, c, -1.0);
    nb_pk(nb, pmd, -d->vfd);
    switch (mode) {
    case M_IGBT:
        dev_conduct(nb, c, e, d->vf, d->ron, pi, 1.0);
        break;
    case M_DIODE:
        dev_conduct(nb, e, c, d->vfd, d->rond, pi, -1.0);
        break;
    case M_CLOSED:
        nb_pl(nb, pi, dev_joint(nb, c, e, 0.0), 1.0);
        break;
    default:
        if (d->igbt && gate)
            nb_margin(nb, pmi);
        if (d->diode)
            nb_margin(nb, pmd);
        nb_pk(nb, pi, 0.0);
        break;
    }
}

static double tol_v(const BlockCtx *c, int p, double vf)
{
    return SW_REL * (blk_probe_scale(c, p) + vf) + SW_V_ABS;
}

static double tol_i(const BlockCtx *c, int p) { return SW_REL * blk_probe_scale(c, p) + SW_I_ABS; }

/* Zero crossings of a device with probes from p0: in OFF its blocking
 * conditions, conducting its current, closed none (its gate's are apart).
 * Offset by twice the tolerance, as the diode's. */
static void dev_zc(const BlockCtx *c, const Dev *d, int p0, int mode, int gate, double *g)
{
    g[0] = g[1] = -1;
    if (mode == M_OFF) {
        if (d->igbt && gate)
            g[0] = blk_probe(c, p0 + PR_MI) - 2 * tol_v(c, p0 + PR_MI, d->vf);
        if (d->diode)
            g[1] = blk_probe(c, p0 + PR_MD) - 2 * tol_v(c, p0 + PR_MD, d->vfd);
    } else if (mode == M_IGBT)
        g[0] = blk_probe(c, p0 + PR_I) + 2 * tol_i(c, p0 + PR_I);
    else if (mode == M_DIODE)
        g[0] = -blk_probe(c, p0 + PR_I) + 2 * tol_i(c, p0 + PR_I);
}

/* A condition past its threshold, or on the first pass of an instant
 * sitting on it and moving past it (the diode's rule). */
static int past(const BlockCtx *c, int p, double sign, double tol, int is_current)
{
    double v = sign * blk_probe(c, p), tau = 1e-12 * (1.0 + fabs(blk_t(c)));
    double r = isinf(v) ? 0 : sign * blk_probe_rate(c, p);
    double rt = SW_REL * blk_probe_rate_scale(c, p) + (is_current ? SW_I_ABS : SW_V_ABS);
    tol += fabs(r) * tau;
    return v > tol || (blk_event_pass(c) == 0 && v >= -tol && r > rt);
}

/* The new conduction mode of a device at an event instant. */
static int dev_event(const BlockCtx *c, const Dev *d, int p0, int mode, int gate)
{
    int closed_ok = dev_ideal(d);
    switch (mode) {
    case M_OFF:
        if (d->igbt && gate && past(c, p0 + PR_MI, 1, tol_v(c, p0 + PR_MI, d->vf), 0))
            return closed_ok ? M_CLOSED : M_IGBT;
        if (d->diode && past(c, p0 + PR_MD, 1, tol_v(c, p0 + PR_MD, d->vfd), 0))
            return closed_ok && gate ? M_CLOSED : M_DIODE;
        return M_OFF;
    case M_IGBT:     /* turns off with its gate, or when its current would reverse */
        if (!gate || past(c, p0 + PR_I, -1, tol_i(c, p0 + PR_I), 1))
            return M_OFF;
        return M_IGBT;
    case M_DIODE:
        if (past(c, p0 + PR_I, 1, tol_i(c, p0 + PR_I), 1))
            return M_OFF;
        return closed_ok && gate ? M_CLOSED : M_DIODE;
    default:         /* closed: its gate off opens it; where the current then has no
                      * other way, the network turns the diode on (net_event_check) */
        return gate ? M_CLOSED : M_OFF;
    }
}

/*---- gates ----*/

/* A gate signal is on while nonzero.  Closed, its sign changes are events;
 * open, its leaving zero is (|u| rising through a tiny level, which also
 * catches a gate that starts at zero and moves away).  A piecewise-constant
 * gate (a PWM) changes at announced events, where every event callback
 * runs. */
static double gate_zc(double u, int on) { return on ? u : fabs(u) - GATE_EPS; }

static int gate_now(const BlockCtx *c, int k, int el)
{
    const double *r = blk_in_rate(c, k);
    return blk_in(c, k)[el] != 0.0 || (r && r[el] != 0.0);
}

/*---- parameters ----*/

enum { P_VF, P_RON, P_VFD, P_ROND };

static Dev dev_of(const BlockCtx *c, int igbt, int diode)
{
    Dev d = { igbt, diode, 0, 0, 0, 0 };
    if (igbt) {
        d.vf = blk_p(c, P_VF);
        d.ron = blk_p(c, P_RON);
    }
    if (diode) {
        d.vfd = blk_p(c, igbt ? P_VFD : P_VF);
        d.rond = blk_p(c, igbt ? P_ROND : P_RON);
    }
    return d;
}

#define VF_PARAM(n, what) { n, PK_EXPR, "0", PS_SCALAR, 0.0, 1e6, "V", what " forward voltage", NULL }
#define RON_PARAM(n, what) { n, PK_EXPR, "0", PS_SCALAR, 0.0, 1e6, "Ohm", what " on-resistance (0: ideal)", NULL }

static const ParamSpec igbt_params[] = {
    VF_PARAM("Vf", "IGBT"), RON_PARAM("Ron", "IGBT"),
};

static const ParamSpec igbtd_params[] = {
    VF_PARAM("Vf", "IGBT"), RON_PARAM("Ron", "IGBT"),
    VF_PARAM("Vfd", "diode"), RON_PARAM("Rond", "diode"),
};

/*---- IGBT and IGBTDiode ----*/

/* modes: conduction, effective gate; zero crossings: the device's, the gate's */
static int single_setup(BlockCtx *c)
{
    blk_set_nmode(c, 2);
    blk_set_nzc(c, ZC_N + 1);
    return 0;
}

#define C_ NB_PORT(0)
#define E_ NB_PORT(1)

static int igbt_stamp(BlockCtx *c, NetBuild *nb)
{
    Dev d = dev_of(c, 1, 0);
    dev_stamp(nb, &d, C_, E_, blk_mode(c)[0], blk_mode(c)[1]);
    return 0;
}

static int igbtd_stamp(BlockCtx *c, NetBuild *nb)
{
    Dev d = dev_of(c, 1, 1);
    dev_stamp(nb, &d, C_, E_, blk_mode(c)[0], blk_mode(c)[1]);
    return 0;
}

static void single_zc(BlockCtx *c, const Dev *d, double *g)
{
    int *mode = blk_mode(c);
    dev_zc(c, d, 0, mode[0], mode[1], g);
    g[ZC_N] = gate_zc(blk_in(c, 0)[0], mode[1]);
}

static int single_event(BlockCtx *c, const Dev *d)
{
    int *mode = blk_mode(c), old0 = mode[0], old1 = mode[1];
    mode[1] = gate_now(c, 0, 0);
    mode[0] = dev_event(c, d, 0, mode[0], mode[1]);
    return mode[0] != old0 || mode[1] != old1;
}

static void igbt_zc(BlockCtx *c, double *g)
{
    Dev d = dev_of(c, 1, 0);
    single_zc(c, &d, g);
}

static int igbt_event(BlockCtx *c)
{
    Dev d = dev_of(c, 1, 0);
    return single_event(c, &d);
}

static void igbtd_zc(BlockCtx *c, double *g)
{
    Dev d = dev_of(c, 1, 1);
    single_zc(c, &d, g);
}

static int igbtd_event(BlockCtx *c)
{
    Dev d = dev_of(c, 1, 1);
    return single_event(c, &d);
}

static const PhysPortSpec ce_ports[] = { { "c", DOM_ELEC }, { "e", DOM_ELEC } };
static const PortSpec g_in[] = { { "g", 1 } };

static const BlockType igbt = {
    .name = "IGBT", .family = "power",
    .help = "IGBT, ideal by default: while the gate g is nonzero it conducts from collector c to "
            "emitter e once v_ce exceeds Vf, and turns off when its current would reverse or the "
            "gate goes to zero",
    .conventions = "collector c, emitter e: it conducts from c to e only, when gated and vc - ve exceeds "
                   "Vf (V)\n"
                   "gated while g is nonzero, of either sign",
    .in = g_in, .n_in = 1, .phys = ce_ports, .n_phys = 2,
    .params = igbt_params, .n_params = COUNT(igbt_params),
    .flags = BT_PHYSICAL,
    .setup = single_setup, .zc = igbt_zc, .event = igbt_event, .stamp = igbt_stamp,
};

static const BlockType igbt_diode = {
    .name = "IGBTDiode", .family = "power",
    .help = "IGBT with antiparallel diode (anode e, cathode c); ideal by default: gated on it "
            "conducts both ways, gated off only its diode conducts (from e to c)",
    .conventions = "the IGBT conducts from c to e; its diode (anode e, cathode c) from e to c, whatever "
                   "the gate\n"
                   "gated while g is nonzero, of either sign",
    .in = g_in, .n_in = 1, .phys = ce_ports, .n_phys = 2,
    .params = igbtd_params, .n_params = COUNT(igbtd_params),
    .flags = BT_PHYSICAL,
    .setup = single_setup, .zc = igbtd_zc, .event = igbtd_event, .stamp = igbtd_stamp,
};

/*---- the two-level three-phase bridge ----*/

/* Devices 0..5: leg x = 0, 1, 2 (a, b, c) has its upper device 2x (from p
 * to x) and its lower device 2x+1 (from x to n).  Modes: per device its
 * conduction and its effective gate.  Discrete states: per device the time
 * its gate becomes effective (dead time), INFINITY when none is pending,
 * and its commanded gate. */
enum { BR_P, BR_N, BR_A, BR_B, BR_C };
enum { BRP_VF, BRP_RON, BRP_VFD, BRP_ROND, BRP_TD };
enum { NDEV = 6 };

static const ParamSpec bridge_params[] = {
    VF_PARAM("Vf", "IGBT"), RON_PARAM("Ron", "IGBT"),
    VF_PARAM("Vfd", "diode"), RON_PARAM("Rond", "diode"),
    { "td", PK_EXPR, "0", PS_SCALAR, 0.0, 1.0, "s",
      "dead time: each IGBT turns on td after its gate command (the other of its leg turns off at once)", NULL },
};

static int bridge_setup(BlockCtx *c)
{
    int w = blk_in_width(c, 0);
    if (w != 3 && w != 6)
        return blk_error(c, "its gate input g has %d signals: give 3 (one per leg: upper IGBT on while "
                         "nonzero, the lower one otherwise) or 6 (a+, a-, b+, b-, c+, c-)", w);
    blk_set_nmode(c, 2 * NDEV);
    blk_set_nzc(c, ZC_N * NDEV + w);
    blk_set_nd(c, 2 * NDEV);
    return 0;
}

static int bridge_init(BlockCtx *c)
{
    double *d = blk_d(c);
    for (int k = 0; k < NDEV; k++)
        d[k] = INFINITY;
    return 0;
}

static void dev_terms(int k, int *tc, int *te)
{
    int leg = NB_PORT(BR_A + k / 2);
    *tc = k % 2 ? leg : NB_PORT(BR_P);
    *te = k % 2 ? NB_PORT(BR_N) : leg;
}

static int bridge_stamp(BlockCtx *c, NetBuild *nb)
{
    Dev d = dev_of(c, 1, 1);
    const int *mode = blk_mode(c);
    for (int k = 0; k < NDEV; k++) {
        int tc, te;
        dev_terms(k, &tc, &te);
        dev_stamp(nb, &d, tc, te, mode[2 * k], mode[2 * k + 1]);
    }
    return 0;
}

static void bridge_zc(BlockCtx *c, double *g)
{
    Dev d = dev_of(c, 1, 1);
    const int *mode = blk_mode(c);
    for (int k = 0; k < NDEV; k++)
        dev_zc(c, &d, PR_N * k, mode[2 * k], mode[2 * k + 1], g + ZC_N * k);
    int w = blk_in_width(c, 0);
    const double *u = blk_in(c, 0);
    for (int j = 0; j < w; j++) {
        int on = blk_d(c)[NDEV + (w == 3 ? 2 * j : j)] != 0;
        g[ZC_N * NDEV + j] = gate_zc(u[j], on);
    }
}

/* Commanded gates from the input: with 3 signals the legs are
 * complementary, with 6 each device has its own. */
static void bridge_command(const BlockCtx *c, int *cmd)
{
    int w = blk_in_width(c, 0);
    for (int j = 0; j < w; j++) {
        int on = gate_now(c, 0, j);
        if (w == 3) {
            cmd[2 * j] = on;
            cmd[2 * j + 1] = !on;
        } else
            cmd[j] = on;
    }
}

static int bridge_event(BlockCtx *c)
{
    Dev d = dev_of(c, 1, 1);
    int *mode = blk_mode(c), changed = 0, cmd[NDEV];
    double *dd = blk_d(c), t = blk_t(c), td = blk_p(c, BRP_TD);
    bridge_command(c, cmd);
    for (int k = 0; k < NDEV; k++) {
        /* a new command: off at once, on after the dead time */
        if (cmd[k] != (dd[NDEV + k] != 0)) {
            dd[NDEV + k] = cmd[k];
            dd[k] = cmd[k] && td > 0 ? t + td : INFINITY;
        }
        int gate = cmd[k] && (td == 0 || dd[k] <= t * (1 + 1e-15) + 1e-300 || mode[2 * k + 1]);
        if (gate && dd[k] <= t * (1 + 1e-15) + 1e-300)
            dd[k] = INFINITY;
        if (gate != mode[2 * k + 1]) {
            mode[2 * k + 1] = gate;
            changed = 1;
        }
    }
    for (int x = 0; x < 3; x++)
        if (mode[4 * x + 1] && mode[4 * x + 3])
            return blk_error(c, "both IGBTs of leg %c are gated on at t = %.9g s: a shoot-through of "
                             "the DC link; gate the legs complementarily (3 gate signals) or give a "
                             "dead time td", 'a' + x, t);
    for (int k = 0; k < NDEV; k++) {
        int m = dev_event(c, &d, PR_N * k, mode[2 * k], mode[2 * k + 1]);
        if (m != mode[2 * k]) {
            mode[2 * k] = m;
            changed = 1;
        }
    }
    return changed;
}

static double bridge_next(BlockCtx *c)
{
    double t = blk_t(c), best = INFINITY;
    for (int k = 0; k < NDEV; k++)
        if (blk_d(c)[k] > t && blk_d(c)[k] < best)
            best = blk_d(c)[k];
    return best;
}

static const PhysPortSpec bridge_phys[] = {
    { "p", DOM_ELEC }, { "n", DOM_ELEC }, { "a", DOM_ELEC }, { "b", DOM_ELEC }, { "c", DOM_ELEC },
};
static const PortSpec bridge_in[] = { { "g", 0 } };

static const BlockType bridge = {
    .name = "IGBTBridge", .family = "power",
    .help = "two-level three-phase IGBT bridge (six IGBTs with antiparallel diodes) between DC p, n and "
            "AC a, b, c; gate g: 3 signals (leg x: upper IGBT on while nonzero, else the lower) or 6 "
            "(a+, a-, b+, b-, c+, c-), optional dead time td",
    .conventions = "leg x (a, b, c): the upper IGBT conducts from p to x, the lower from x to n; their "
                   "diodes back\n"
                   "3 gates: leg x's upper IGBT on while its gate is nonzero, else the lower one\n"
                   "6 gates, in the order a+, a-, b+, b-, c+, c-: each IGBT on while its gate is nonzero\n"
                   "td (s) delays each turn-on after its command; a turn-off is immediate",
    .in = bridge_in, .n_in = 1, .phys = bridge_phys, .n_phys = COUNT(bridge_phys),
    .params = bridge_params, .n_params = COUNT(bridge_params),
    .flags = BT_PHYSICAL,
    .setup = bridge_setup, .init = bridge_init, .zc = bridge_zc,
    .event = bridge_event, .next_event = bridge_next, .stamp = bridge_stamp,
};

const BlockType *const power_blocks[] = {
    &igbt, &igbt_diode, &bridge, NULL,
};
