/* output.h: what happens to recorded scope data after a run: CSV files, held
 * sets, pictures (through the lazily loaded renderer) and cursor readings.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_OUTPUT_H
#define FLANGE_OUTPUT_H

#include "diag.h"
#include "trace.h"

typedef struct OutOpts {
    int png;                 /* draw pictures (0 with --no-png) */
    const char *hold;        /* --hold LABEL, or NULL */
    int width, height;       /* --size WxH, 0 = default */
    double t0, t1;           /* --from/--to, NAN = whole run */
    int n_cursors; double cursor[2];   /* --cursor T (up to two) */
} OutOpts;

/* Write every scope of the run into dir: DIR/<stem>.csv (atomic), the held
 * set if o->hold (replacing one of the same label), then DIR/<stem>.png
 * drawing the current run and every held set of DIR; print cursor readings
 * to stdout.  0, or -1 after reporting to d (nothing half-written).
 * The renderer (libflange-render.so next to the executable, or $FLANGE_RENDER)
 * is loaded only when o->png is set. */
int out_write(const ScopeRec *s, int n, const char *dir, const OutOpts *o, DiagList *d);

#endif
