/* mech.h: the element callbacks shared by the rotational and translational
 * families.  They are defined in rotational.c; a translational element is
 * its rotational twin with other names and units and the same parameter
 * order, so both descriptor tables point at these.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_MECH_H
#define FLANGE_MECH_H

#include "block.h"

/* sources, bodies, springs and dampers */
int  mech_ref_ports(BlockCtx *c);
int  mech_body_ports(BlockCtx *c);
int  mech_body_stamp(BlockCtx *c, NetBuild *nb);
int  mech_through_stamp(BlockCtx *c, NetBuild *nb);
int  mech_const_through_stamp(BlockCtx *c, NetBuild *nb);
int  mech_speed_stamp(BlockCtx *c, NetBuild *nb);
int  mech_spring_ports(BlockCtx *c);
int  mech_spring_stamp(BlockCtx *c, NetBuild *nb);
int  mech_damper_stamp(BlockCtx *c, NetBuild *nb);

/* friction with constant limits: params brk, C, c_v */
int  mech_friction_ports(BlockCtx *c);
int  mech_switch_setup(BlockCtx *c);
int  mech_friction_init(BlockCtx *c);
int  mech_friction_stamp(BlockCtx *c, NetBuild *nb);
void mech_friction_zc(BlockCtx *c, double *g);
int  mech_friction_event(BlockCtx *c);
void mech_mode_output(BlockCtx *c);

/* backlash and hard stop */
int  mech_stop_stamp(BlockCtx *c, NetBuild *nb);
void mech_stop_derivs(BlockCtx *c);
int  mech_stop_setup(BlockCtx *c);
int  mech_backlash_ports(BlockCtx *c);
int  mech_backlash_init(BlockCtx *c);
void mech_backlash_zc(BlockCtx *c, double *g);
int  mech_backlash_event(BlockCtx *c);
int  mech_hardstop_ports(BlockCtx *c);
int  mech_hardstop_init(BlockCtx *c);
void mech_hardstop_zc(BlockCtx *c, double *g);
int  mech_hardstop_event(BlockCtx *c);

/* Friction whose limits scale with a normal-force input fn (clutches and
 * brakes): params mu_brk, mu_C, c_v, then the type's own.  `geo` is the
 * effective radius of a rotational element (torque = mu fn geo), 1 for a
 * translational one. */
enum { CF_MU_BRK, CF_MU_C, CF_CV, CF_OWN };
int  mech_cfric_check(BlockCtx *c, int i_geo);
int  mech_cfric_setup(BlockCtx *c);
int  mech_cfric_init(BlockCtx *c);
int  mech_cfric_stamp(BlockCtx *c, NetBuild *nb, double geo);
void mech_cfric_zc(BlockCtx *c, double *g, double geo);
int  mech_cfric_event(BlockCtx *c, double geo);

/* Position sources: the flange B follows the input's value relative to A,
 * moving at the input's rate (param 0 "reference"). */
int  mech_position_setup(BlockCtx *c);
int  mech_position_init(BlockCtx *c);
void mech_position_output(BlockCtx *c);
int  mech_position_event(BlockCtx *c);
int  mech_position_stamp(BlockCtx *c, NetBuild *nb);

#endif
