/* translational.c: the translational mechanical family.  Every element but
 * the Rack and Pinion is the twin of a rotational one: the same callbacks
 * (defined in rotational.c) with the same parameter order, other names and
 * units.  Port A is the unmarked flange, B the marked one; forces flow from A
 * to B, speeds are of B relative to A.
 * SPDX-License-Identifier: MIT */
#include "mech.h"
#include "registry.h"

/*---- rack and pinion ----*/

enum { ROT = NB_PORT(0), TRANS = NB_PORT(1) };

static int rack_ports(BlockCtx *c)
{
    double r = blk_p(c, 0);
    return r != 0 && isfinite(r) ? 0 : blk_perror(c, 0, "must be nonzero and finite (it is %g)", r);
}

/* v = R w as R e_rot - e_trans = 0: the multiplier is the force pushed into
 * the translational flange, and the torque taken from the pinion is R times
 * it (tau = R F, lossless). */
static int rack_stamp(BlockCtx *c, NetBuild *nb)
{
    const int term[2] = { ROT, TRANS };
    const double coef[2] = { blk_p(c, 0), -1.0 };
    nb_con(nb, 2, term, coef, -1, 0.0, 0.0);
    return 0;
}

/*---- descriptors ----*/

static const PhysPortSpec ab[] = { { "A", DOM_TRANS }, { "B", DOM_TRANS } };
static const PhysPortSpec ref_port[] = { { "A", DOM_TRANS } };
static const PhysPortSpec rack_port[] = { { "rot", DOM_ROT }, { "trans", DOM_TRANS } };
static const PortSpec state_out[] = { { "state", 1 } };
static const PortSpec f_in[] = { { "F", 1 } };
static const PortSpec v_in[] = { { "v", 1 } };
static const PortSpec x_in[] = { { "x", 1 } };
static const PortSpec fn_in[] = { { "fn", 1 } };

#define REF_PARAM { "reference", PK_BOOL, "1", PS_SCALAR, NAN, NAN, "", \
                    "flange A tied to the reference frame inside the block (connect B only)", NULL }
/* the line every block with "reference" adds to its conventions */
#define REF_CONV "reference (true by default) ties flange A to the reference frame: connect B only"

static const ParamSpec mass_params[] = {
    { "m", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "kg", "mass", NULL },
    { "v0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m/s", "initial speed", NULL },
    { "x0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "initial position (no effect on the dynamics)", NULL },
};

static const BlockType mass = {
    .name = "Mass", .family = "translational",
    .help = "sliding body: m dv/dt = sum of the forces into its two rigidly joined flanges",
    .conventions = "flanges A and B are one rigid body: the same position (m) and speed (m/s) at both\n"
                   "v0 and x0 are absolute: relative to the reference frame",
    .phys = ab, .n_phys = 2, .params = mass_params, .n_params = COUNT(mass_params),
    .flags = BT_PHYSICAL | BT_MAY_FLOAT,
    .ports = mech_body_ports, .stamp = mech_body_stamp,
};

static const ParamSpec ref_params[] = { REF_PARAM };

static const BlockType force_source = {
    .name = "ForceSource", .family = "translational",
    .help = "controlled force from flange A to flange B (input F)",
    .conventions = "a positive input F (N) acts from A to B: it pushes flange B forward and A backward\n"
                   REF_CONV,
    .in = f_in, .n_in = 1, .phys = ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .stamp = mech_through_stamp,
};

static const ParamSpec cforce_params[] = {
    REF_PARAM,
    { "F", PK_EXPR, "1", PS_SCALAR, NAN, NAN, "N", "force from A to B", NULL },
};

static const BlockType constant_force = {
    .name = "ConstantForce", .family = "translational",
    .help = "constant force F from flange A to flange B",
    .conventions = "a positive F (N) acts from A to B: it pushes flange B forward and A backward\n"
                   REF_CONV,
    .phys = ab, .n_phys = 2, .params = cforce_params, .n_params = COUNT(cforce_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .stamp = mech_const_through_stamp,
};

static const BlockType speed_source = {
    .name = "TranslationalSpeedSource", .family = "translational",
    .help = "controlled speed of flange B relative to flange A (input v)",
    .conventions = "the input v (m/s) is the speed of flange B relative to flange A: positive moves B "
                   "forward\n"
                   REF_CONV,
    .in = v_in, .n_in = 1, .phys = ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .stamp = mech_speed_stamp,
};

static const BlockType position_source = {
    .name = "TranslationalPositionSource", .family = "translational",
    .help = "controlled position of flange B relative to flange A (input x): B moves at the input's "
            "rate, which must be known; the position starts at the input's initial value",
    .conventions = "the input x (m) is the position of flange B relative to flange A; B moves at its rate (m/s)\n"
                   "the flange starts at the input's initial value: a sensor reads the input when its x0 is that\n"
                   REF_CONV,
    .in = x_in, .n_in = 1, .phys = ab, .n_phys = 2,
    .params = ref_params, .n_params = COUNT(ref_params),
    .flags = BT_PHYSICAL, .ports = mech_ref_ports, .setup = mech_position_setup,
    .init = mech_position_init, .output = mech_position_output, .event = mech_position_event,
    .stamp = mech_position_stamp,
};

static const ParamSpec spring_params[] = {
    { "c", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N/m", "spring constant", NULL },
    { "x0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "equilibrium (unstretched) displacement", NULL },
    { "dx0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "initial deformation", NULL },
};

static const BlockType spring = {
    .name = "TranslationalSpring", .family = "translational",
    .help = "ideal spring: force from A to B = -c (deformation)",
    .conventions = "deformation = position of B relative to A minus x0 (m); dx0 is its value at the start\n"
                   "force from A to B = -c deformation: with B stretched ahead of A, it holds B back",
    .phys = ab, .n_phys = 2, .params = spring_params, .n_params = COUNT(spring_params),
    .flags = BT_PHYSICAL, .ports = mech_spring_ports, .stamp = mech_spring_stamp,
};

static const ParamSpec damper_params[] = {
    { "D", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N*s/m", "damper constant", NULL },
    { "x0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "initial displacement (no effect on the dynamics)", NULL },
};

static const BlockType damper = {
    .name = "TranslationalDamper", .family = "translational",
    .help = "ideal viscous damper: force from A to B = -D (speed of B relative to A)",
    .conventions = "force from A to B = -D (v_B - v_A): it opposes the speed of B relative to A",
    .phys = ab, .n_phys = 2, .params = damper_params, .n_params = COUNT(damper_params),
    .flags = BT_PHYSICAL, .stamp = mech_damper_stamp,
};

static const ParamSpec friction_params[] = {
    { "F_brk", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N", "breakaway friction force", NULL },
    { "F_C", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "N", "Coulomb friction force (<= F_brk)", NULL },
    { "c_v", PK_EXPR, "0", PS_SCALAR, 0, NAN, "N*s/m", "viscous friction coefficient", NULL },
};

static const BlockType friction = {
    .name = "TranslationalFriction", .family = "translational",
    .help = "stick/slip friction between A and B: stuck up to F_brk, sliding -(F_C sign v + c_v v); "
            "output state -1/0/+1",
    .conventions = "v = speed of B relative to A; sliding, the force from A to B is -(F_C sign v + c_v v)\n"
                   "F_brk and F_C are magnitudes (N, >= 0): the friction always opposes the slip\n"
                   "output state: +1 sliding with v > 0, -1 with v < 0, 0 stuck",
    .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = friction_params, .n_params = COUNT(friction_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = mech_friction_ports, .setup = mech_switch_setup, .init = mech_friction_init,
    .output = mech_mode_output, .zc = mech_friction_zc, .event = mech_friction_event,
    .stamp = mech_friction_stamp,
};

/* Brake: controlled friction between the housing A (on the frame unless
 * "reference" is false) and B; a force needs no radius. */
enum { BR_REF = CF_OWN };

static int brake_ports(BlockCtx *c)
{
    if (blk_pbool(c, BR_REF))
        blk_phys_off(c, 0);
    return mech_cfric_check(c, -1);
}

static int brake_stamp(BlockCtx *c, NetBuild *nb) { return mech_cfric_stamp(c, nb, 1.0); }
static void brake_zc(BlockCtx *c, double *g) { mech_cfric_zc(c, g, 1.0); }
static int brake_event(BlockCtx *c) { return mech_cfric_event(c, 1.0); }

static const ParamSpec brake_params[] = {
    { "mu_brk", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "", "breakaway (static) friction coefficient", NULL },
    { "mu_C", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "", "Coulomb (sliding) friction coefficient (<= mu_brk)", NULL },
    { "c_v", PK_EXPR, "0", PS_SCALAR, 0, NAN, "N*s/m", "viscous friction coefficient while sliding, engaged or not", NULL },
    { "reference", PK_BOOL, "1", PS_SCALAR, NAN, NAN, "", "housing (flange A) fixed to the reference frame", NULL },
};

static const BlockType brake = {
    .name = "TranslationalBrake", .family = "translational",
    .help = "stick/slip friction between the housing A and B pressed by the normal force fn (input): "
            "stuck up to mu_brk fn, sliding -(mu_C fn sign v + c_v v); fn <= 0 disengaged; "
            "output state -1/0/+1",
    .conventions = "flange A is the housing; a brake whose housing moves is a clutch\n"
                   REF_CONV "\n"
                   "v = speed of B relative to A; sliding, the force from A to B is -(mu_C fn sign v + c_v v)\n"
                   "fn (N) presses the brake: stuck while the force held is within mu_brk fn; fn <= 0 is released\n"
                   "output state: +1 sliding with v > 0, -1 with v < 0, 0 stuck",
    .in = fn_in, .n_in = 1, .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = brake_params, .n_params = COUNT(brake_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = brake_ports, .setup = mech_cfric_setup, .init = mech_cfric_init,
    .output = mech_mode_output, .zc = brake_zc, .event = brake_event, .stamp = brake_stamp,
};

static const ParamSpec backlash_params[] = {
    { "b", PK_EXPR, NULL, PS_SCALAR, 0, NAN, "m", "total backlash (0: a rigid joint)", NULL },
    { "x0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "initial displacement of B relative to A", NULL },
};

static const BlockType backlash = {
    .name = "TranslationalBacklash", .family = "translational",
    .help = "free play of total width b; flanges lock at +-b/2 (inelastic) until the force would pull; "
            "output state -1/0/+1",
    .conventions = "displacement = position of B relative to A (m), free within [-b/2, b/2]: b is the "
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
    { "x_max", PK_EXPR, "inf", PS_SCALAR, -INFINITY, INFINITY, "m", "upper limit (inf: none)", NULL },
    { "x_min", PK_EXPR, "-inf", PS_SCALAR, -INFINITY, INFINITY, "m", "lower limit (-inf: none)", NULL },
    { "x0", PK_EXPR, "0", PS_SCALAR, NAN, NAN, "m", "initial displacement of B relative to A", NULL },
};

static const BlockType hard_stop = {
    .name = "TranslationalHardStop", .family = "translational",
    .help = "displacement of B relative to A limited to [x_min, x_max]; output state -1/0/+1",
    .conventions = "displacement = position of B relative to A (m), held within [x_min, x_max]\n"
                   "output state: +1 at x_max, -1 at x_min, 0 between",
    .out = state_out, .n_out = 1, .phys = ab, .n_phys = 2,
    .params = hardstop_params, .n_params = COUNT(hardstop_params),
    .flags = BT_PHYSICAL | BT_PROBE_STATIC,
    .ports = mech_hardstop_ports, .setup = mech_stop_setup, .init = mech_hardstop_init,
    .output = mech_mode_output, .derivs = mech_stop_derivs, .zc = mech_hardstop_zc,
    .event = mech_hardstop_event, .stamp = mech_stop_stamp,
};

static const BlockType reference = {
    .name = "TranslationalReference", .family = "translational",
    .help = "the translational reference frame (position and speed 0)",
    .phys = ref_port, .n_phys = 1, .flags = BT_REFERENCE,
};

static const ParamSpec rack_params[] = {
    { "R", PK_EXPR, NULL, PS_SCALAR, NAN, NAN, "m", "pinion radius (negative: reversed motion)", NULL },
};

static const BlockType rack_and_pinion = {
    .name = "RackAndPinion", .family = "translational",
    .help = "ideal rack and pinion: v = R w, tau = R F (ports rot, trans)",
    .conventions = "v = R w: the pinion (rot) turning forward moves the rack (trans) forward when R > 0\n"
                   "R is the pinion radius in m; a negative R reverses the motion\n"
                   "lossless: the torque at rot is R times the force at trans (tau = R F)",
    .phys = rack_port, .n_phys = 2, .params = rack_params, .n_params = COUNT(rack_params),
    .flags = BT_PHYSICAL, .ports = rack_ports, .stamp = rack_stamp,
};

const BlockType *const translational_blocks[] = {
    &mass, &force_source, &constant_force, &speed_source, &spring, &damper, &friction,
    &backlash, &hard_stop, &reference, &rack_and_pinion, &position_source, &brake, NULL,
};
