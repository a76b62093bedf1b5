/* control.c: controls: PID and PI controllers, coordinate transforms, modulators.
 * SPDX-License-Identifier: MIT */
#include "registry.h"

const BlockType *const control_blocks[] = {
    NULL,
};
