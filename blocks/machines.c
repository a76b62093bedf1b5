/* machines.c: electrical machines.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

/*---- DCMachine: a permanent-magnet (or separately excited, constant field)
 *     DC machine, stator on the reference frame:
 *
 *   La di/dt = v - Ra i - K w        J dw/dt = K i - F w + (load torques)
 *
 * These equations are linear, so the machine is stamped into the network
 * it sits in rather than integrated as states of its own: the armature's Ra
 * and La are a resistor and an inductor from p, and the energy conversion is
 * one ideal constraint across the two domains, e_x - e_n - K w = 0 (e_x the
 * node after La and Ra): its multiplier is the armature current i, which
 * enters the shaft with the coefficient K, as the torque K i — a lossless
 * gyrator (the electrical power i (e_x - e_n) = K i w is the mechanical
 * one).  J and F are an inertia and a damper from the shaft to the frame,
 * part of the mechanical network like any Inertia.  Everything the network
 * does with resistors, inductors and inertias then holds for the machine:
 * an inductor in series with the armature, a chopper's diodes that take up
 * the armature current, La = 0 (the EMF behind Ra alone). ----*/

enum { DC_RA, DC_LA, DC_K, DC_J, DC_F, DC_W0, DC_I0 };
enum { DC_P, DC_N, DC_SHAFT };
enum { DC_PR_I, DC_PR_W, DC_PR_TE };   /* probes = outputs */

static const ParamSpec dc_params[] = {
    { "Ra", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "Ohm", "armature resistance", NULL },
    { "La", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "H", "armature inductance (0: none)", NULL },
    { "K", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "N*m/A",
      "torque constant = back-EMF constant (V*s/rad): torque K i, EMF K w", NULL },
    { "J", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "kg*m^2", "rotor inertia", NULL },
    { "F", PK_EXPR, "0", PS_SCALAR, 0, NAN, "N*m*s/rad", "viscous friction of the rotor", NULL },
    { "w0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad/s", "initial speed", NULL },
    { "i0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "A", "initial armature current (from p through the armature to n)", NULL },
};

static int dc_ports(BlockCtx *c)
{
    if (blk_p(c, DC_K) == 0)
        return blk_perror(c, DC_K, "the torque constant must be nonzero (a machine with no field "
                          "converts nothing)");
    if (!(blk_p(c, DC_J) > 0))
        return blk_perror(c, DC_J, "the rotor inertia must be positive (it is %g)", blk_p(c, DC_J));
    if (blk_p(c, DC_LA) == 0 && blk_p(c, DC_I0) != 0)
        return blk_perror(c, DC_I0, "an initial current needs an armature inductance (La is 0)");
    return 0;
}

static int dc_stamp(BlockCtx *c, NetBuild *nb)
{
    const int S = NB_PORT(DC_SHAFT);
    double ra = blk_p(c, DC_RA), la = blk_p(c, DC_LA), k = blk_p(c, DC_K), f = blk_p(c, DC_F);
    int x = NB_PORT(DC_P);
    if (la > 0) {
        nb_ind(nb, x, NB_INNER(0), la, blk_p(c, DC_I0));
        x = NB_INNER(0);
    }
    if (ra > 0) {
        nb_cond(nb, x, NB_INNER(1), 1.0 / ra);
        x = NB_INNER(1);
    }
    const int term[3] = { x, NB_PORT(DC_N), S };
    const double coef[3] = { 1.0, -1.0, -k };
    int emf = nb_con(nb, 3, term, coef, -1, 0.0, 0.0);
    nb_cap(nb, S, NB_REF, blk_p(c, DC_J), blk_p(c, DC_W0));
    if (f > 0)
        nb_cond(nb, S, NB_REF, f);
    int pi = nb_probe(nb), pw = nb_probe(nb), pt = nb_probe(nb);
    nb_pl(nb, pi, emf, 1.0);
    nb_pe(nb, pw, S, 1.0);
    nb_pl(nb, pt, emf, k);
    return 0;
}

static void dc_output(BlockCtx *c)
{
    for (int k = 0; k < 3; k++)
        blk_out(c, k)[0] = blk_probe(c, k);
}

static const PhysPortSpec dc_phys[] = { { "p", DOM_ELEC }, { "n", DOM_ELEC }, { "shaft", DOM_ROT } };
static const PortSpec dc_out[] = { { "i", 1 }, { "w", 1 }, { "Te", 1 } };

static const BlockType dc_machine = {
    .name = "DCMachine", .family = "machines",
    .help = "DC machine with a constant field: La di/dt = v - Ra i - K w, torque K i on the rotor "
            "(inertia J, viscous friction F) at flange shaft; terminals p, n; outputs armature current i, "
            "speed w, torque Te",
    .conventions = "armature current i (A) positive from p through the machine to n: motoring for v i > 0\n"
                   "Te = K i (N*m) drives the shaft forward against the frame; w (rad/s) is the shaft's, absolute\n"
                   "the stator is on the reference frame: connect the shaft only",
    .out = dc_out, .n_out = COUNT(dc_out), .phys = dc_phys, .n_phys = COUNT(dc_phys),
    .params = dc_params, .n_params = COUNT(dc_params),
    .flags = BT_PHYSICAL,
    .ports = dc_ports, .output = dc_output, .stamp = dc_stamp,
};

const BlockType *const machines_blocks[] = {
    &dc_machine, NULL,
};
