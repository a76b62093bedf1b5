/* machines.c: electrical machines.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

const BlockType *const machines_blocks[] = {
    NULL,
};
