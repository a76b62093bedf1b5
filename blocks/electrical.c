/* electrical.c: the electrical block family.  Every element is stamped into
 * the domain-free network solver (net.c / netla.c) by analogy with the
 * mechanical ones: voltage is the across value, current the through value.
 * Two-terminal elements have ports "p" (+, marked) and "n"; a branch's
 * current is positive from p through the element to n, so the stamps use
 * a = p, b = n (see blocks/block.h).
 * SPDX-License-Identifier: MIT */
#include "registry.h"

#define P NB_PORT(0)
#define N NB_PORT(1)

static const PhysPortSpec pn_ports[] = { { "p", DOM_ELEC }, { "n", DOM_ELEC } };

/* e_p - e_n = k u + k0, a joint when k = k0 = 0.  Its multiplier is the
 * current from p through the element to n. */
static int joint(NetBuild *nb, int in, double k, double k0)
{
    const int term[2] = { P, N };
    const double coef[2] = { 1.0, -1.0 };
    return nb_con(nb, 2, term, coef, in, k, k0);
}

/* Parameter bounds are inclusive; these values must be > 0 and finite. */
static int need_positive(BlockCtx *c, int idx, const char *what)
{
    double v = blk_p(c, idx);
    if (!(v > 0.0) || !isfinite(v))
        return blk_perror(c, idx, "%s must be > 0 and finite (got %g)", what, v);
    return 0;
}

static int need_finite(BlockCtx *c, int idx)
{
    double v = blk_p(c, idx);
    return isfinite(v) ? 0 : blk_perror(c, idx, "must be finite (got %g)", v);
}

/* Switch and diode: one mode (0 open / off, 1 closed / on), one zero crossing. */
static int switching_setup(BlockCtx *c)
{
    blk_set_nmode(c, 1);
    blk_set_nzc(c, 1);
    return 0;
}

/*---- Resistor ----*/

static const ParamSpec resistor_params[] = {
    { "R", PK_EXPR, NULL, PS_SCALAR, 0.0, INFINITY, "Ohm",
      "resistance (0: a short, inf: an open circuit)", NULL },
};

static int resistor_stamp(BlockCtx *c, NetBuild *nb)
{
    double r = blk_p(c, 0);
    if (r == 0.0)
        joint(nb, -1, 0.0, 0.0);
    else
        nb_cond(nb, P, N, isinf(r) ? 0.0 : 1.0 / r);   /* i = (vp - vn)/R */
    return 0;
}

static const BlockType resistor = {
    .name = "Resistor", .family = "electrical",
    .help = "ideal resistor: current p->n = (vp - vn)/R",
    .conventions = "current positive from p through the resistor to n: i = (vp - vn)/R",
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .params = resistor_params, .n_params = COUNT(resistor_params),
    .flags = BT_PHYSICAL,
    .stamp = resistor_stamp,
};

/*---- Inductor ----*/

static const ParamSpec inductor_params[] = {
    { "L", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "H", "inductance", NULL },
    { "i0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "A", "initial current p->n", NULL },
};

static int inductor_ports(BlockCtx *c)
{
    return need_positive(c, 0, "the inductance") || need_finite(c, 1) ? -1 : 0;
}

static int inductor_stamp(BlockCtx *c, NetBuild *nb)
{
    nb_ind(nb, P, N, blk_p(c, 0), blk_p(c, 1));          /* L di/dt = vp - vn */
    return 0;
}

static const BlockType inductor = {
    .name = "Inductor", .family = "electrical",
    .help = "ideal inductor: L di/dt = vp - vn, i from p to n",
    .conventions = "current i positive from p through the inductor to n; i0 (A) is its value at the start",
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .params = inductor_params, .n_params = COUNT(inductor_params),
    .flags = BT_PHYSICAL,
    .ports = inductor_ports, .stamp = inductor_stamp,
};

/*---- Capacitor ----*/

static const ParamSpec capacitor_params[] = {
    { "C", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "F", "capacitance", NULL },
    { "v0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "V", "initial voltage vp - vn", NULL },
};

static int capacitor_ports(BlockCtx *c)
{
    return need_positive(c, 0, "the capacitance") || need_finite(c, 1) ? -1 : 0;
}

static int capacitor_stamp(BlockCtx *c, NetBuild *nb)
{
    nb_cap(nb, P, N, blk_p(c, 0), blk_p(c, 1));          /* i = C d(vp - vn)/dt */
    return 0;
}

static const BlockType capacitor = {
    .name = "Capacitor", .family = "electrical",
    .help = "ideal capacitor: current p->n = C d(vp - vn)/dt",
    .conventions = "v0 (V) is vp - vn at the start; current positive from p through the capacitor to n",
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .params = capacitor_params, .n_params = COUNT(capacitor_params),
    .flags = BT_PHYSICAL,
    .ports = capacitor_ports, .stamp = capacitor_stamp,
};

/*---- voltage sources ----*/

static const ParamSpec dcv_params[] = {
    { "V", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "V", "voltage vp - vn", NULL },
};

static int dcv_ports(BlockCtx *c) { return need_finite(c, 0); }

static int dcv_stamp(BlockCtx *c, NetBuild *nb)
{
    joint(nb, -1, 0.0, blk_p(c, 0));
    return 0;
}

static const BlockType dc_voltage_source = {
    .name = "DCVoltageSource", .family = "electrical",
    .help = "ideal constant voltage source: vp - vn = V",
    .conventions = "V (V) = vp - vn: p is the + terminal",
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .params = dcv_params, .n_params = COUNT(dcv_params),
    .flags = BT_PHYSICAL,
    .ports = dcv_ports, .stamp = dcv_stamp,
};

static const PortSpec v_in[] = { { "v", 1 } };

static int cvs_stamp(BlockCtx *c, NetBuild *nb)
{
    joint(nb, 0, 1.0, 0.0);
    return 0;
}

static const BlockType voltage_source = {
    .name = "VoltageSource", .family = "electrical",
    .help = "ideal controlled voltage source: vp - vn = input v",
    .conventions = "the input v (V) = vp - vn: p is the + terminal",
    .in = v_in, .n_in = COUNT(v_in),
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .flags = BT_PHYSICAL,
    .stamp = cvs_stamp,
};

/*---- CurrentSource ----*/

static const PortSpec i_in[] = { { "i", 1 } };

/* As in SPICE, Modelica and Simscape: a positive current i enters the
 * source at p and leaves it at n, so it is driven out of n into the circuit
 * (PLECS draws the same as an arrow from p to n). */
static int ccs_stamp(BlockCtx *c, NetBuild *nb)
{
    nb_src(nb, P, N, 0, 1.0, 0.0);
    return 0;
}

static const BlockType current_source = {
    .name = "CurrentSource", .family = "electrical",
    .help = "ideal controlled current source: input i flows from p through the source to n "
            "(into the circuit at n), as in SPICE",
    .conventions = "a positive input i (A) enters the source at p and leaves it at n: it drives current "
                   "out of n\n"
                   "the same as SPICE, Modelica and Simscape; PLECS names no terminals: its arrow points "
                   "from p to n",
    .in = i_in, .n_in = COUNT(i_in),
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .flags = BT_PHYSICAL,
    .stamp = ccs_stamp,
};

/*---- DCCurrentSource ----*/

static const ParamSpec dci_params[] = {
    { "I", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "A", "current from p through the source to n", NULL },
};

static int dci_stamp(BlockCtx *c, NetBuild *nb)
{
    nb_src(nb, P, N, -1, 0.0, blk_p(c, 0));
    return 0;
}

static const BlockType dc_current_source = {
    .name = "DCCurrentSource", .family = "electrical",
    .help = "ideal constant current source: I flows from p through the source to n (into the circuit "
            "at n), as CurrentSource",
    .conventions = "I (A) flows from p through the source to n: it enters the circuit at n, as CurrentSource",
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .params = dci_params, .n_params = COUNT(dci_params),
    .flags = BT_PHYSICAL,
    .stamp = dci_stamp,
};

/*---- Transformer and MutualInductance ----*/

/* Two windings on one core, as the T circuit: each winding's resistance and
 * leakage inductance in series from its terminal p, the magnetizing
 * inductance across the primary's ideal winding, and the ideal transformer
 * itself as one constraint on the four terminals of the ideal windings,
 * v1 = n v2: its multiplier is the current into the ideal primary i1', and
 * the secondary then carries i2 = -n i1' (currents into the p terminals). */
enum { T_P1, T_N1, T_P2, T_N2 };

typedef struct { double n, r1, l1, r2, l2, lm; } Windings;

/* A resistance r (if > 0), then an inductance l (if > 0) in series from
 * terminal t through internal nodes inner and inner + 1: the terminal the
 * chain ends at. */
static int series_rl(NetBuild *nb, int t, double r, double l, int inner)
{
    if (r > 0) {
        nb_cond(nb, t, NB_INNER(inner), 1.0 / r);
        t = NB_INNER(inner);
    }
    if (l > 0) {
        nb_ind(nb, t, NB_INNER(inner + 1), l, 0.0);
        t = NB_INNER(inner + 1);
    }
    return t;
}

static void windings_stamp(NetBuild *nb, const Windings *w)
{
    int w1 = series_rl(nb, NB_PORT(T_P1), w->r1, w->l1, 0);
    int w2 = series_rl(nb, NB_PORT(T_P2), w->r2, w->l2, 2);
    if (isfinite(w->lm))
        nb_ind(nb, w1, NB_PORT(T_N1), w->lm, 0.0);
    const int term[4] = { w1, NB_PORT(T_N1), w2, NB_PORT(T_N2) };
    const double coef[4] = { 1.0, -1.0, -w->n, w->n };
    nb_con(nb, 4, term, coef, -1, 0.0, 0.0);
}

static const PhysPortSpec two_windings[] = {
    { "p1", DOM_ELEC }, { "n1", DOM_ELEC }, { "p2", DOM_ELEC }, { "n2", DOM_ELEC },
};

enum { TR_N, TR_R1, TR_R2, TR_L1, TR_L2, TR_LM };

static const ParamSpec transformer_params[] = {
    { "n", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "", "turns ratio N1/N2: v1 = n v2 (negative: reversed winding)", NULL },
    { "R1", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "Ohm", "primary winding resistance", NULL },
    { "R2", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "Ohm", "secondary winding resistance", NULL },
    { "L1", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "H", "primary leakage inductance", NULL },
    { "L2", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "H", "secondary leakage inductance", NULL },
    { "Lm", PK_EXPR, "inf", PS_SCALAR, 0.0, INFINITY, "H",
      "magnetizing inductance, seen from the primary (inf: none, an ideal core)", NULL },
};

static int transformer_ports(BlockCtx *c)
{
    if (blk_p(c, TR_N) == 0)
        return blk_perror(c, TR_N, "the turns ratio must be nonzero");
    if (!(blk_p(c, TR_LM) > 0))
        return blk_perror(c, TR_LM, "the magnetizing inductance must be > 0 (inf for none)");
    return 0;
}

static int transformer_stamp(BlockCtx *c, NetBuild *nb)
{
    Windings w = { blk_p(c, TR_N), blk_p(c, TR_R1), blk_p(c, TR_L1), blk_p(c, TR_R2), blk_p(c, TR_L2),
                   blk_p(c, TR_LM) };
    windings_stamp(nb, &w);
    return 0;
}

static const BlockType transformer = {
    .name = "Transformer", .family = "electrical",
    .help = "two-winding transformer: ideal (v1 = n v2, i2 = -n i1) by default, with winding resistances, "
            "leakage and magnetizing inductances as given; primary p1-n1, secondary p2-n2",
    .conventions = "v1 = vp1 - vn1, v2 = vp2 - vn2; currents i1, i2 counted into p1 and p2\n"
                   "ideal: v1 = n v2 and i2 = -n i1 (n is the primary turns over the secondary)\n"
                   "Lm (H) is seen from the primary, across its winding after R1 and L1",
    .phys = two_windings, .n_phys = COUNT(two_windings),
    .params = transformer_params, .n_params = COUNT(transformer_params),
    .flags = BT_PHYSICAL,
    .ports = transformer_ports, .stamp = transformer_stamp,
};

/* Coupled inductors v1 = L1 i1' + M i2', v2 = M i1' + L2 i2' as the T
 * circuit with the ratio a = sign(M) sqrt(L1/L2): magnetizing a M, leakages
 * L1 - a M = (1 - k) L1 and L2 - M/a = (1 - k) L2, k = |M| / sqrt(L1 L2). */
enum { MI_L1, MI_L2, MI_M, MI_R1, MI_R2 };

static const ParamSpec mutual_params[] = {
    { "L1", PK_EXPR, NULL, PS_SCALAR, 0.0, NAN, "H", "self-inductance of winding 1", NULL },
    { "L2", PK_EXPR, NULL, PS_SCALAR, 0.0, NAN, "H", "self-inductance of winding 2", NULL },
    { "M", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "H", "mutual inductance, 0 < |M| <= sqrt(L1 L2)", NULL },
    { "R1", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "Ohm", "resistance of winding 1", NULL },
    { "R2", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "Ohm", "resistance of winding 2", NULL },
};

static int mutual_ports(BlockCtx *c)
{
    double l1 = blk_p(c, MI_L1), l2 = blk_p(c, MI_L2), m = blk_p(c, MI_M);
    if (!(l1 > 0))
        return blk_perror(c, MI_L1, "the inductance must be > 0");
    if (!(l2 > 0))
        return blk_perror(c, MI_L2, "the inductance must be > 0");
    if (m == 0)
        return blk_perror(c, MI_M, "is 0: the windings are not coupled; use two Inductors");
    if (fabs(m) > sqrt(l1 * l2) * (1 + 1e-12))
        return blk_perror(c, MI_M, "|M| = %g exceeds sqrt(L1 L2) = %g: the coupling factor would be above 1",
                          fabs(m), sqrt(l1 * l2));
    return 0;
}

static int mutual_stamp(BlockCtx *c, NetBuild *nb)
{
    double l1 = blk_p(c, MI_L1), l2 = blk_p(c, MI_L2), m = blk_p(c, MI_M);
    double a = copysign(sqrt(l1 / l2), m), k = fmin(1.0, fabs(m) / sqrt(l1 * l2));
    Windings w = { a, blk_p(c, MI_R1), (1 - k) * l1, blk_p(c, MI_R2), (1 - k) * l2, a * m };
    windings_stamp(nb, &w);
    return 0;
}

static const BlockType mutual_inductance = {
    .name = "MutualInductance", .family = "electrical",
    .help = "two coupled inductors: v1 = L1 di1/dt + M di2/dt, v2 = M di1/dt + L2 di2/dt (currents into "
            "p1 and p2), with winding resistances R1, R2",
    .conventions = "v1 = vp1 - vn1, v2 = vp2 - vn2; currents i1, i2 counted into p1 and p2\n"
                   "M > 0: a current into p1 induces a voltage positive at p2 (dotted ends p1, p2)",
    .phys = two_windings, .n_phys = COUNT(two_windings),
    .params = mutual_params, .n_params = COUNT(mutual_params),
    .flags = BT_PHYSICAL,
    .ports = mutual_ports, .stamp = mutual_stamp,
};

/*---- Ground ----*/

static const PhysPortSpec ground_port[] = { { "p", DOM_ELEC } };

static const BlockType ground = {
    .name = "Ground", .family = "electrical",
    .help = "electrical ground: the node it is connected to is at 0 V",
    .phys = ground_port, .n_phys = COUNT(ground_port),
    .flags = BT_REFERENCE,
};

/*---- meters ----*/

static const PortSpec v_out[] = { { "v", 1 } };
static const PortSpec i_out[] = { { "i", 1 } };

/* Ideally compliant: no branch, only a probe of vp - vn. */
static int voltmeter_stamp(BlockCtx *c, NetBuild *nb)
{
    int p = nb_probe(nb);
    nb_pe(nb, p, P, 1.0);
    nb_pe(nb, p, N, -1.0);
    return 0;
}

static void probe0_output(BlockCtx *c) { blk_out(c, 0)[0] = blk_probe(c, 0); }

static const BlockType voltmeter = {
    .name = "Voltmeter", .family = "electrical",
    .help = "ideal voltmeter (no current): output v = vp - vn",
    .conventions = "output v (V) = vp - vn; it draws no current",
    .out = v_out, .n_out = COUNT(v_out),
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .flags = BT_PHYSICAL,
    .output = probe0_output, .stamp = voltmeter_stamp,
};

/* Ideally rigid: a joint whose multiplier is the current p -> n. */
static int ammeter_stamp(BlockCtx *c, NetBuild *nb)
{
    int k = joint(nb, -1, 0.0, 0.0);
    int p = nb_probe(nb);
    nb_pl(nb, p, k, 1.0);
    return 0;
}

static const BlockType ammeter = {
    .name = "Ammeter", .family = "electrical",
    .help = "ideal ammeter (no voltage drop): output i = current from p through the meter to n",
    .conventions = "output i (A): current entering the meter at p and leaving it at n; no voltage drop",
    .out = i_out, .n_out = COUNT(i_out),
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .flags = BT_PHYSICAL,
    .output = probe0_output, .stamp = ammeter_stamp,
};

/*---- IdealSwitch ----*/

static const PortSpec gate_in[] = { { "g", 1 } };

static int switch_stamp(BlockCtx *c, NetBuild *nb)
{
    if (blk_mode(c)[0])
        joint(nb, -1, 0.0, 0.0);
    return 0;
}

/* Closed, the gate's sign changes are events (it passes through zero);
 * open, its leaving zero is: |g| rising through a tiny level, which also
 * catches a gate that starts exactly at zero and moves away (a root there
 * would not be reported).  A piecewise-constant gate changes at other
 * blocks' events, where the engine runs every event callback. */
#define GATE_EPS 1e-12

static void switch_zc(BlockCtx *c, double *g)
{
    double u = blk_in(c, 0)[0];
    g[0] = blk_mode(c)[0] ? u : fabs(u) - GATE_EPS;
}

static int switch_event(BlockCtx *c)
{
    /* A continuous gate that is zero only at this instant (passing through
     * zero, or leaving it) is nonzero right after: the switch is closed. */
    const double *r = blk_in_rate(c, 0);
    int closed = blk_in(c, 0)[0] != 0.0 || (r && r[0] != 0.0);
    if (closed == blk_mode(c)[0])
        return 0;
    blk_mode(c)[0] = closed;
    return 1;
}

static const BlockType ideal_switch = {
    .name = "IdealSwitch", .family = "electrical",
    .help = "ideal switch: closed (no voltage drop) while the gate g is nonzero, open otherwise",
    .conventions = "closed while the gate g is nonzero, of either sign, open at g = 0; closed, it "
                   "conducts both ways",
    .in = gate_in, .n_in = COUNT(gate_in),
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .flags = BT_PHYSICAL,
    .setup = switching_setup, .zc = switch_zc, .event = switch_event,
    .stamp = switch_stamp,
};

/*---- Diode ----*/

/* Ideal by default: on = a joint (or, with Ron > 0, a resistor) behind a
 * forward voltage Vf; off = open, or with Goff > 0 a conductance.  Mode 0
 * off, 1 on.  The switching condition is continuous within a topology:
 * off, the margin v - Vf (turn on when it rises through 0; a blocking
 * condition of the network, which decides floating parts by it); on, the
 * conducting current (turn off when it falls through 0).  With Goff the
 * characteristic is continuous at the knee (Modelica's ideal diode): off
 * i = Goff v, on i = (v - Vf)/Ron + Goff Vf.  Probes, the same in every mode: */
enum { D_MARGIN, D_CURRENT };
enum { DP_VF, DP_RON, DP_GOFF };

static const ParamSpec diode_params[] = {
    { "Vf", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "V", "forward voltage", NULL },
    { "Ron", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "Ohm", "on-resistance (0: ideal)", NULL },
    { "Goff", PK_EXPR, "0", PS_SCALAR, 0.0, NAN, "S", "off-state conductance (0: ideal, blocks fully)", NULL },
};

static int diode_ports(BlockCtx *c)
{
    return need_finite(c, DP_VF) || need_finite(c, DP_RON) || need_finite(c, DP_GOFF) ? -1 : 0;
}

static int diode_stamp(BlockCtx *c, NetBuild *nb)
{
    double vf = blk_p(c, DP_VF), ron = blk_p(c, DP_RON), goff = blk_p(c, DP_GOFF);
    int pm = nb_probe(nb), pi = nb_probe(nb);
    nb_pe(nb, pm, P, 1.0);
    nb_pe(nb, pm, N, -1.0);
    nb_pk(nb, pm, -vf);
    if (!blk_mode(c)[0]) {
        nb_margin(nb, pm);
        if (goff > 0.0)
            nb_cond(nb, P, N, goff);
        nb_pk(nb, pi, 0.0);
    } else if (ron > 0.0) {                 /* i = (vp - vn - Vf)/Ron */
        nb_cond(nb, P, N, 1.0 / ron);
        if (vf != 0.0)
            nb_src(nb, P, N, -1, 0.0, goff * vf - vf / ron);
        nb_pe(nb, pi, P, 1.0 / ron);
        nb_pe(nb, pi, N, -1.0 / ron);
        nb_pk(nb, pi, -vf / ron);
    } else {                                /* vp - vn = Vf */
        nb_pl(nb, pi, joint(nb, -1, 0.0, vf), 1.0);
    }
    return 0;
}

/* Tolerances of the switching conditions: a voltage within tol_v of the
 * threshold, or a current within tol_i of zero, sits on it.  Both are
 * round-off relative to the terms the network sums for them (node voltages,
 * branch currents); the absolute parts are far below anything a circuit
 * resolves (PLECS's turn-on threshold is 1 mV). */
#define DIODE_REL   1e-10
#define DIODE_V_ABS 1e-12   /* V */
#define DIODE_I_ABS 1e-12   /* A */

static double diode_tol_v(const BlockCtx *c)
{
    return DIODE_REL * (blk_probe_scale(c, D_MARGIN) + blk_p(c, DP_VF)) + DIODE_V_ABS;
}

static double diode_tol_i(const BlockCtx *c)
{
    return DIODE_REL * blk_probe_scale(c, D_CURRENT) + DIODE_I_ABS;
}

/* Offset by twice the tolerance: at a located crossing the condition is
 * strictly past it, and a condition left sitting on its threshold after an
 * event is strictly on the near side when the integrator restarts. */
static void diode_zc(BlockCtx *c, double *g)
{
    if (blk_mode(c)[0])
        g[0] = blk_probe(c, D_CURRENT) + 2 * diode_tol_i(c);
    else
        g[0] = blk_probe(c, D_MARGIN) - 2 * diode_tol_v(c);
}

/* Decide the mode at an event instant.  A condition past its tolerance
 * flips the diode.  One sitting on its threshold flips it only on the first
 * pass of the instant and only if moving the wrong way (its rate): later
 * passes flip only conditions strictly past, so a diode that just turned
 * off with its voltage leaving zero tangentially (the rectifier's turn-off)
 * is not turned on again.  The rates' tolerances add what the value moves
 * in a time window far below the integrator's root location. */
static int diode_event(BlockCtx *c)
{
    int on = blk_mode(c)[0], first = blk_event_pass(c) == 0, flip;
    double tau = 1e-12 * (1.0 + fabs(blk_t(c)));
    if (!on) {
        double v = blk_probe(c, D_MARGIN);
        double vr = isinf(v) ? 0 : blk_probe_rate(c, D_MARGIN);
        double tv = diode_tol_v(c) + fabs(vr) * tau;
        flip = v > tv || (first && v >= -tv && vr > DIODE_REL * blk_probe_rate_scale(c, D_MARGIN) + DIODE_V_ABS);
    } else {
        double i = blk_probe(c, D_CURRENT), ir = blk_probe_rate(c, D_CURRENT);
        double ti = diode_tol_i(c) + fabs(ir) * tau;
        flip = i < -ti || (first && i <= ti && ir < -(DIODE_REL * blk_probe_rate_scale(c, D_CURRENT) + DIODE_I_ABS));
    }
    if (!flip)
        return 0;
    blk_mode(c)[0] = !on;
    return 1;
}

static const BlockType diode = {
    .name = "Diode", .family = "electrical",
    .help = "diode, ideal by default: conducts p->n (anode p) once vp - vn exceeds Vf, "
            "blocks when its current would reverse",
    .conventions = "anode p, cathode n: it conducts from p to n once vp - vn exceeds Vf (V)",
    .phys = pn_ports, .n_phys = COUNT(pn_ports),
    .params = diode_params, .n_params = COUNT(diode_params),
    .flags = BT_PHYSICAL,
    .ports = diode_ports, .setup = switching_setup, .zc = diode_zc, .event = diode_event,
    .stamp = diode_stamp,
};

const BlockType *const electrical_blocks[] = {
    &resistor, &inductor, &capacitor, &dc_voltage_source, &voltage_source,
    &current_source, &ground, &voltmeter, &ammeter, &ideal_switch, &diode,
    &dc_current_source, &transformer, &mutual_inductance, NULL,
};
