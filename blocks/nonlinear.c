/* nonlinear.c: nonlinear and table blocks: lookup tables, expressions, min/max, limiters, relays, logic.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

const BlockType *const nonlinear_blocks[] = {
    NULL,
};
