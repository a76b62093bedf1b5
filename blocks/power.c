/* power.c: power semiconductors: IGBTs and converter bridges.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

const BlockType *const power_blocks[] = {
    NULL,
};
