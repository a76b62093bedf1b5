/* sensors.c: mechanical sensors, rotational and translational.  A sensor
 * measures flange B (marked) relative to flange A, which "reference" ties to
 * the reference frame (the default).  Speed sensors are ideally compliant:
 * only a probe, no branch.  Angle and position sensors integrate that probe
 * in a state of their own.  Torque and force sensors are ideally rigid: a
 * joint between A and B whose multiplier, the flow from A to B, they read.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

#define A NB_PORT(0)
#define B NB_PORT(1)

static int ref_ports(BlockCtx *c)
{
    if (blk_pbool(c, 0))
        blk_phys_off(c, 0);
    return 0;
}

static void probe_output(BlockCtx *c) { blk_out(c, 0)[0] = blk_probe(c, 0); }

/*---- speed, and its integral ----*/

static int speed_stamp(BlockCtx *c, NetBuild *nb)
{
    int p = nb_probe(nb);
    nb_pe(nb, p, B, 1.0);
    nb_pe(nb, p, A, -1.0);
    return 0;
}

static int angle_setup(BlockCtx *c)
{
    blk_set_nx(c, 1);
    return 0;
}

static int angle_init(BlockCtx *c)
{
    blk_x(c)[0] = blk_p(c, 1);
    return 0;
}

static void angle_derivs(BlockCtx *c) { blk_dx(c)[0] = blk_probe(c, 0); }
static void angle_output(BlockCtx *c) { blk_out(c, 0)[0] = blk_x(c)[0]; }

/*---- torque / force ----*/

static int flow_stamp(BlockCtx *c, NetBuild *nb)
{
    static const int term[2] = { A, B };
    static const double coef[2] = { 1.0, -1.0 };
    int k = nb_con(nb, 2, term, coef, -1, 0.0, 0.0);
    int p = nb_probe(nb);
    nb_pl(nb, p, k, 1.0);
    return 0;
}

/*---- descriptors ----*/

static const PhysPortSpec rot_ab[] = { { "A", DOM_ROT }, { "B", DOM_ROT } };
static const PhysPortSpec trans_ab[] = { { "A", DOM_TRANS }, { "B", DOM_TRANS } };

#define REF_PARAM { "reference", PK_BOOL, "1", PS_SCALAR, NAN, NAN, "", \
                    "flange A tied to the reference frame inside the block (connect B only)", NULL }
/* the line every block with "reference" adds to its conventions */
#define REF_CONV "reference (true by default) ties flange A to the reference frame: connect B only"

static const ParamSpec ref_params[] = { REF_PARAM };
static const ParamSpec angle_params[] = {
    REF_PARAM,
    { "theta0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "rad", "angle at the start", NULL },
};
static const ParamSpec position_params[] = {
    REF_PARAM,
    { "x0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "position at the start", NULL },
};

static const PortSpec w_out[] = { { "w", 1 } };
static const PortSpec theta_out[] = { { "theta", 1 } };
static const PortSpec t_out[] = { { "T", 1 } };
static const PortSpec v_out[] = { { "v", 1 } };
static const PortSpec x_out[] = { { "x", 1 } };
static const PortSpec f_out[] = { { "F", 1 } };

static const BlockType rot_speed = {
    .name = "RotationalSpeedSensor", .family = "sensors",
    .help = "speed of flange B relative to flange A (rad/s)",
    .conventions = "output w (rad/s): speed of flange B relative to flange A, positive when B turns forward\n"
                   REF_CONV,
    .out = w_out, .n_out = 1, .phys = rot_ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params), .flags = BT_PHYSICAL,
    .ports = ref_ports, .output = probe_output, .stamp = speed_stamp,
};

static const BlockType angle = {
    .name = "AngleSensor", .family = "sensors",
    .help = "angle of flange B relative to flange A (rad), theta0 at the start",
    .conventions = "output theta (rad): angle of flange B relative to flange A, positive forward\n"
                   "it starts at its own theta0, whatever the theta0 of the bodies it measures\n"
                   REF_CONV,
    .out = theta_out, .n_out = 1, .phys = rot_ab, .n_phys = 2,
    .params = angle_params, .n_params = COUNT(angle_params), .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = ref_ports, .setup = angle_setup, .init = angle_init, .output = angle_output,
    .derivs = angle_derivs, .stamp = speed_stamp,
};

static const BlockType torque = {
    .name = "TorqueSensor", .family = "sensors",
    .help = "torque flowing from flange A to flange B (N*m); ideally rigid",
    .conventions = "output T (N*m): torque flowing from A to B, positive when the side at A drives B "
                   "forward\n"
                   "ideally rigid: A and B turn together\n"
                   REF_CONV,
    .out = t_out, .n_out = 1, .phys = rot_ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params), .flags = BT_PHYSICAL,
    .ports = ref_ports, .output = probe_output, .stamp = flow_stamp,
};

static const BlockType trans_speed = {
    .name = "TranslationalSpeedSensor", .family = "sensors",
    .help = "speed of flange B relative to flange A (m/s)",
    .conventions = "output v (m/s): speed of flange B relative to flange A, positive when B moves forward\n"
                   REF_CONV,
    .out = v_out, .n_out = 1, .phys = trans_ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params), .flags = BT_PHYSICAL,
    .ports = ref_ports, .output = probe_output, .stamp = speed_stamp,
};

static const BlockType position = {
    .name = "PositionSensor", .family = "sensors",
    .help = "position of flange B relative to flange A (m), x0 at the start",
    .conventions = "output x (m): position of flange B relative to flange A, positive forward\n"
                   "it starts at its own x0, whatever the x0 of the bodies it measures\n"
                   REF_CONV,
    .out = x_out, .n_out = 1, .phys = trans_ab, .n_phys = 2,
    .params = position_params, .n_params = COUNT(position_params), .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = ref_ports, .setup = angle_setup, .init = angle_init, .output = angle_output,
    .derivs = angle_derivs, .stamp = speed_stamp,
};

static const BlockType force = {
    .name = "ForceSensor", .family = "sensors",
    .help = "force flowing from flange A to flange B (N); ideally rigid",
    .conventions = "output F (N): force flowing from A to B, positive when the side at A pushes B forward\n"
                   "ideally rigid: A and B move together\n"
                   REF_CONV,
    .out = f_out, .n_out = 1, .phys = trans_ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params), .flags = BT_PHYSICAL,
    .ports = ref_ports, .output = probe_output, .stamp = flow_stamp,
};

const BlockType *const sensors_blocks[] = {
    &rot_speed, &angle, &torque, &trans_speed, &position, &force, NULL,
};
