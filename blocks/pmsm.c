/* pmsm.c: the permanent magnet synchronous machine, in the rotor reference
 * frame as PLECS models it (amplitude-invariant dq quantities):
 *
 *   Ld did/dt = vd - Rs id + we Lq iq        phi_d = Ld id + phi_m
 *   Lq diq/dt = vq - Rs iq - we Ld id - we phi_m        phi_q = Lq iq
 *   Te = 3/2 p (phi_d iq - phi_q id) = 3/2 p (phi_m iq + (Ld - Lq) id iq)
 *
 * with we = p w and the electrical angle theta_e = p theta (the d axis on
 * phase a at theta = 0).  The stator currents are the machine's own states:
 * it drives them into its terminals a, b, c (isolated star point) through
 * current sources of the network it sits in, reads the terminal voltages
 * back, and turns its rotor — an inertia J with viscous friction F, part of
 * the mechanical network like any Inertia — through a torque source.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

enum { P_RS, P_LD, P_LQ, P_PHI, P_P, P_J, P_F, P_W0, P_TH0, P_I0 };
enum { PT_A, PT_B, PT_C, PT_SHAFT };
enum { PR_VAB, PR_VBC, PR_W };              /* probes */
enum { X_ID, X_IQ, X_TH };                  /* states */
enum { D_IA, D_IB, D_TE };                  /* drive values */
enum { O_I, O_THE, O_W, O_TH, O_TE };       /* outputs */

static const ParamSpec pmsm_params[] = {
    { "Rs", PK_EXPR, NULL, PS_SCALAR, 0, 1e6, "Ohm", "stator resistance", NULL },
    { "Ld", PK_EXPR, NULL, PS_SCALAR, 0, 1e6, "H", "d-axis inductance (leakage and magnetizing)", NULL },
    { "Lq", PK_EXPR, NULL, PS_SCALAR, 0, 1e6, "H", "q-axis inductance (leakage and magnetizing)", NULL },
    { "phi_m", PK_EXPR, NULL, PS_SCALAR, 0, 1e6, "V*s",
      "flux linkage of the magnets (amplitude-invariant: the peak phase flux)", NULL },
    { "p", PK_EXPR, NULL, PS_SCALAR, 1, 1000, "", "number of pole pairs", NULL },
    { "J", PK_EXPR, NULL, PS_SCALAR, 0, 1e9, "kg*m^2", "rotor inertia", NULL },
    { "F", PK_EXPR, "0", PS_SCALAR, 0, 1e9, "N*m*s/rad", "viscous friction of the rotor", NULL },
    { "w0", PK_EXPR, "0", PS_SCALAR, -1e9, 1e9, "rad/s", "initial mechanical speed", NULL },
    { "theta0", PK_EXPR, "0", PS_SCALAR, -1e9, 1e9, "rad", "initial mechanical angle", NULL },
    { "i0", PK_EXPR, "[0 0]", PS_VECTOR, -1e9, 1e9, "A", "initial stator currents [ia ib] (ic = -ia - ib)", NULL },
};

static int pmsm_ports(BlockCtx *c)
{
    static const int positive[] = { P_LD, P_LQ, P_J };
    for (int k = 0; k < COUNT(positive); k++)
        if (!(blk_p(c, positive[k]) > 0))
            return blk_perror(c, positive[k], "must be positive (it is %g)", blk_p(c, positive[k]));
    if (blk_p(c, P_P) != floor(blk_p(c, P_P)))
        return blk_perror(c, P_P, "the number of pole pairs must be a whole number (it is %g)", blk_p(c, P_P));
    int n;
    blk_pv(c, P_I0, &n);
    if (n != 2)
        return blk_perror(c, P_I0, "give the initial currents of phases a and b, [ia ib] (got %d values)", n);
    return 0;
}

static int pmsm_setup(BlockCtx *c)
{
    blk_set_nx(c, 3);
    blk_set_ndrive(c, 3);
    blk_set_drive_rates(c, 1);
    return 0;
}

static int pmsm_init(BlockCtx *c)
{
    double *x = blk_x(c), th = blk_p(c, P_P) * blk_p(c, P_TH0);
    const double *i0 = blk_pv(c, P_I0, NULL);
    double ia = i0[0], ib = i0[1], ic = -ia - ib;
    double al = (2 * ia - ib - ic) / 3, be = (ib - ic) / sqrt(3);
    x[X_ID] = al * cos(th) + be * sin(th);
    x[X_IQ] = -al * sin(th) + be * cos(th);
    x[X_TH] = blk_p(c, P_TH0);
    return 0;
}

static int pmsm_stamp(BlockCtx *c, NetBuild *nb)
{
    const int A = NB_PORT(PT_A), B = NB_PORT(PT_B), C = NB_PORT(PT_C), S = NB_PORT(PT_SHAFT);
    /* the currents into the machine leave the network at a and b and come
     * back at c (ic = -ia - ib); the torque drives the shaft forward */
    nb_src(nb, A, C, NB_SELF(D_IA), 1.0, 0.0);
    nb_src(nb, B, C, NB_SELF(D_IB), 1.0, 0.0);
    nb_src(nb, NB_REF, S, NB_SELF(D_TE), 1.0, 0.0);
    nb_cap(nb, S, NB_REF, blk_p(c, P_J), blk_p(c, P_W0));
    if (blk_p(c, P_F) > 0)
        nb_cond(nb, S, NB_REF, blk_p(c, P_F));
    int pv = nb_probe(nb), pw = nb_probe(nb), ps = nb_probe(nb);
    nb_pe(nb, pv, A, 1.0);
    nb_pe(nb, pv, B, -1.0);
    nb_pe(nb, pw, B, 1.0);
    nb_pe(nb, pw, C, -1.0);
    nb_pe(nb, ps, S, 1.0);
    return 0;
}

/* What the machine's equations need at one instant. */
typedef struct {
    double id, iq, th, the, c, s, w, we, Te;
    double ia, ib;
} State;

static State state_of(BlockCtx *c)
{
    const double *x = blk_x(c);
    double p = blk_p(c, P_P), Ld = blk_p(c, P_LD), Lq = blk_p(c, P_LQ), phi = blk_p(c, P_PHI);
    State s = { .id = x[X_ID], .iq = x[X_IQ], .th = x[X_TH] };
    s.the = p * s.th;
    s.c = cos(s.the);
    s.s = sin(s.the);
    s.w = blk_probe(c, PR_W);
    s.we = p * s.w;
    s.Te = 1.5 * p * (phi * s.iq + (Ld - Lq) * s.id * s.iq);
    double al = s.id * s.c - s.iq * s.s, be = s.id * s.s + s.iq * s.c;
    s.ia = al;
    s.ib = -0.5 * al + 0.5 * sqrt(3) * be;
    return s;
}

static void pmsm_output(BlockCtx *c)
{
    State s = state_of(c);
    double *dr = blk_drive(c), *i = blk_out(c, O_I);
    dr[D_IA] = s.ia;
    dr[D_IB] = s.ib;
    dr[D_TE] = s.Te;
    i[0] = s.ia;
    i[1] = s.ib;
    i[2] = -s.ia - s.ib;
    blk_out(c, O_THE)[0] = s.the;
    blk_out(c, O_W)[0] = s.w;
    blk_out(c, O_TH)[0] = s.th;
    blk_out(c, O_TE)[0] = s.Te;
}

/* did/dt, diq/dt from the terminal voltages (zero sequence dropped). */
static void current_rates(BlockCtx *c, const State *s, double *did, double *diq)
{
    double vab = blk_probe(c, PR_VAB), vbc = blk_probe(c, PR_VBC);
    double al = (2 * vab + vbc) / 3, be = vbc / sqrt(3);
    double vd = al * s->c + be * s->s, vq = -al * s->s + be * s->c;
    double Rs = blk_p(c, P_RS), Ld = blk_p(c, P_LD), Lq = blk_p(c, P_LQ), phi = blk_p(c, P_PHI);
    *did = (vd - Rs * s->id + s->we * Lq * s->iq) / Ld;
    *diq = (vq - Rs * s->iq - s->we * Ld * s->id - s->we * phi) / Lq;
}

static void pmsm_derivs(BlockCtx *c)
{
    State s = state_of(c);
    double *dx = blk_dx(c);
    current_rates(c, &s, &dx[X_ID], &dx[X_IQ]);
    dx[X_TH] = s.w;
}

/* The rates of the drive values and outputs (the switching decisions of the
 * network read them). */
static int pmsm_rate(BlockCtx *c)
{
    State s = state_of(c);
    double did, diq, p = blk_p(c, P_P), Ld = blk_p(c, P_LD), Lq = blk_p(c, P_LQ), phi = blk_p(c, P_PHI);
    current_rates(c, &s, &did, &diq);
    double dal = did * s.c - diq * s.s - s.we * (s.id * s.s + s.iq * s.c);
    double dbe = did * s.s + diq * s.c + s.we * (s.id * s.c - s.iq * s.s);
    double dia = dal, dib = -0.5 * dal + 0.5 * sqrt(3) * dbe;
    double dTe = 1.5 * p * (phi * diq + (Ld - Lq) * (did * s.iq + s.id * diq));
    double *dr = blk_drive_rate(c), *ri = blk_out_rate(c, O_I);
    dr[D_IA] = dia;
    dr[D_IB] = dib;
    dr[D_TE] = dTe;
    ri[0] = dia;
    ri[1] = dib;
    ri[2] = -dia - dib;
    blk_out_rate(c, O_THE)[0] = s.we;
    blk_out_rate(c, O_W)[0] = blk_probe_rate(c, PR_W);
    blk_out_rate(c, O_TH)[0] = s.w;
    blk_out_rate(c, O_TE)[0] = dTe;
    return 0;
}

static const PhysPortSpec pmsm_phys[] = {
    { "a", DOM_ELEC }, { "b", DOM_ELEC }, { "c", DOM_ELEC }, { "shaft", DOM_ROT },
};
static const PortSpec pmsm_out[] = {
    { "i", 3 }, { "theta_e", 1 }, { "w", 1 }, { "theta", 1 }, { "Te", 1 },
};

static const BlockType pmsm = {
    .name = "PMSM", .family = "machines",
    .help = "permanent magnet synchronous machine (rotor-frame dq model, amplitude-invariant, isolated "
            "star point): terminals a, b, c, rotor inertia J on flange shaft; outputs phase currents i, "
            "electrical angle theta_e, mechanical speed w and angle theta, torque Te",
    .conventions = "phase currents i = [ia ib ic] (A) are positive into the machine at a, b, c\n"
                   "Te (N*m) > 0 drives the shaft forward against the frame; w, theta are the shaft's, absolute\n"
                   "theta_e = p theta (rad), the d axis on phase a at theta = 0; dq amplitude-invariant",
    .out = pmsm_out, .n_out = COUNT(pmsm_out), .phys = pmsm_phys, .n_phys = COUNT(pmsm_phys),
    .params = pmsm_params, .n_params = COUNT(pmsm_params),
    .flags = BT_PHYSICAL,
    .ports = pmsm_ports, .setup = pmsm_setup, .init = pmsm_init, .output = pmsm_output,
    .derivs = pmsm_derivs, .rate = pmsm_rate, .stamp = pmsm_stamp,
};

const BlockType *const pmsm_blocks[] = {
    &pmsm, NULL,
};
