/* output.h: what happens to recorded scope data after a run: CSV files, held
 * sets, pictures (through the lazily loaded renderer) and cursor readings;
 * and the `flange measure` / `flange holds` commands.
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

/* A function of the renderer (libflange-render.so next to the executable,
 * or $FLANGE_RENDER), loaded on first use; NULL after reporting to d. */
void *out_renderer_sym(const char *name, DiagList *d);

/* The subcommands; argv[0] is the first argument after the command name.
 * Exit codes: 0 done, 1 data error, 2 usage error. */
int cmd_measure(int argc, char **argv);  /* flange measure CSV TRACE OPTION... */
int cmd_holds(int argc, char **argv);    /* flange holds DIR [--drop LABEL | --clear] */

/* Report a message of the form "FILE: text" or "FILE:LINE:COL: text" (what
 * trace.c and holds.c put in their err buffers) as an error (warn = 0) or a
 * warning placed at that file and position. */
void out_report(DiagList *d, int warn, const char *msg);

#endif
