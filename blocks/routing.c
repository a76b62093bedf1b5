/* routing.c: signal routing and memory: tags, selectors, delays.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

const BlockType *const routing_blocks[] = {
    NULL,
};
