/* registry.h: the block library, looked up by type name.
 * registry.c is the only file that lists the block families.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_REGISTRY_H
#define FLANGE_REGISTRY_H

#include "block.h"

enum { REG_MAX = 256 };                               /* room for every type */
const BlockType        *reg_find(const char *name);   /* NULL if unknown */
/* Every type, family by family, into out[0..max); returns how many there
 * are (more than max means out holds only the first max). */
int                     reg_list(const BlockType **out, int max);
/* Nearest type name to a misspelt one, or NULL. */
const char             *reg_suggest(const char *name);

/* Each family file ends with a NULL-terminated table of its types. */
extern const BlockType *const sources_blocks[];       /* blocks/sources.c   */
extern const BlockType *const fromfile_blocks[];      /* blocks/fromfile.c  */
extern const BlockType *const signal_blocks[];        /* blocks/signal.c    */
extern const BlockType *const discrete_blocks[];      /* blocks/discrete.c  */
extern const BlockType *const rotational_blocks[];    /* blocks/rotational.c */
extern const BlockType *const translational_blocks[]; /* blocks/translational.c */
extern const BlockType *const electrical_blocks[];    /* blocks/electrical.c */
extern const BlockType *const sensors_blocks[];       /* blocks/sensors.c   */
extern const BlockType *const control_blocks[];       /* blocks/control.c   */
extern const BlockType *const nonlinear_blocks[];     /* blocks/nonlinear.c */
extern const BlockType *const routing_blocks[];       /* blocks/routing.c   */
extern const BlockType *const power_blocks[];         /* blocks/power.c     */
extern const BlockType *const machines_blocks[];      /* blocks/machines.c  */
extern const BlockType *const pmsm_blocks[];          /* blocks/pmsm.c      */
extern const BlockType *const system_blocks[];        /* registry.c: Subsystem, Inport, Outport, Port */

#endif
