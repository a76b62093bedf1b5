/* registry.c: the block library.  The only file that lists the families;
 * lookup is by name, so their order never matters.  Also holds the system
 * blocks the flattener understands: Subsystem and its terminals.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

#include <string.h>

#include "diag.h"

/*---- system blocks ----*/

/* Subsystem parameters are its mask, declared by the subsystem itself; the
 * reader and the flattener handle them, so the descriptor has none. */
static const BlockType sys_subsystem = {
    .name = "Subsystem", .family = "system",
    .help = "a diagram inside a block, inline or from a file; mask parameters are its variables",
    .flags = BT_SUBSYSTEM,
};

/* Terminals are identity blocks after flattening: an Inport copies the signal
 * that drives the subsystem's input, an Outport the one inside it. */
static const PortSpec term_in[] = { { "u", 0 } };
static const PortSpec term_out[] = { { "y", 0 } };

static void term_output(BlockCtx *c)
{
    const double *u = blk_in(c, 0);
    double *y = blk_out(c, 0);
    for (int i = 0, n = blk_out_width(c, 0); i < n; i++)
        y[i] = u[i];
}

static int term_rate(BlockCtx *c)
{
    const double *u = blk_in_rate(c, 0);
    if (!u)
        return -1;
    double *y = blk_out_rate(c, 0);
    for (int i = 0, n = blk_out_width(c, 0); i < n; i++)
        y[i] = u[i];
    return 0;
}

static const BlockType sys_inport = {
    .name = "Inport", .family = "system",
    .help = "signal input terminal of a subsystem, named by the block's name",
    .in = term_in, .n_in = 1, .out = term_out, .n_out = 1,
    .flags = BT_FEEDTHROUGH | BT_PURE, .output = term_output, .rate = term_rate,
};

static const BlockType sys_outport = {
    .name = "Outport", .family = "system",
    .help = "signal output terminal of a subsystem, named by the block's name",
    .in = term_in, .n_in = 1, .out = term_out, .n_out = 1,
    .flags = BT_FEEDTHROUGH | BT_PURE, .output = term_output, .rate = term_rate,
};

static const BlockType sys_port = {
    .name = "Port", .family = "system",
    .help = "physical terminal of a subsystem (any domain), named by the block's name",
};

const BlockType *const system_blocks[] = {
    &sys_subsystem, &sys_inport, &sys_outport, &sys_port, NULL,
};

/*---- lookup ----*/

static const BlockType *const *const families[] = {
    system_blocks, sources_blocks, fromfile_blocks, signal_blocks, discrete_blocks,
    rotational_blocks, translational_blocks, sensors_blocks, electrical_blocks,
    control_blocks, nonlinear_blocks, routing_blocks, power_blocks, machines_blocks, pmsm_blocks,
};

int reg_list(const BlockType **out, int max)
{
    int n = 0;
    for (int f = 0; f < COUNT(families); f++)
        for (const BlockType *const *t = families[f]; *t; t++) {
            if (n < max)
                out[n] = *t;
            n++;
        }
    return n;
}

const BlockType *reg_find(const char *name)
{
    for (int f = 0; f < COUNT(families); f++)
        for (const BlockType *const *t = families[f]; *t; t++)
            if (strcmp((*t)->name, name) == 0)
                return *t;
    return NULL;
}

const char *reg_suggest(const char *name)
{
    const BlockType *all[REG_MAX];
    const char *names[REG_MAX];
    int n = reg_list(all, REG_MAX);
    if (n > REG_MAX)
        n = REG_MAX;
    for (int k = 0; k < n; k++)
        names[k] = all[k]->name;
    return diag_nearest(name, names, n);
}
