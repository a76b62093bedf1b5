/* output.h: what happens to recorded scope data after a run: CSV files, held
 * sets, pictures (through the lazily loaded renderer) and cursor readings.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_OUTPUT_H
#define FLANGE_OUTPUT_H

#include "diag.h"
#include "trace.h"

typedef struct Model Model;

typedef struct OutOpts {
    int png;                 /* draw pictures (0 with --no-png) */
    const char *hold;        /* --hold LABEL, or NULL */
    int width, height;       /* --size WxH, 0 = default */
    double t0, t1;           /* --from/--to, NAN = whole run */
    int n_cursors; double cursor[2];   /* --cursor T (up to two) */
    long max_rows;           /* --max-rows N: at most N rows per scope, 0 = all */
    int quiet;               /* -q: no cursor readings, notes or waiting message */
} OutOpts;

/* Before simulating: take each Scope block's "sample_time" into its
 * ScopeRec, and check everything out_write would need that can fail: the
 * hold label, every file name (length, a folder in a file's place, two
 * scopes on one file), the output folder (can it be made and written), the
 * --max-rows budget, the renderer and its font.  0, or -1 after reporting. */
int out_prepare(Model *m, const char *dir, const OutOpts *o, DiagList *d);
/* The checks of out_prepare on the names and the folder alone. */
int out_check(const ScopeRec *s, int n, const char *dir, const OutOpts *o, DiagList *d);

/* Write every scope of the run into dir as one set (fileset.h): the folder
 * locked, DIR/<stem>.csv, the held set if o->hold (replacing one of the same
 * label), DIR/<stem>.png drawing the current run and every held set of DIR
 * -- each what the scope's sample_time and o->max_rows leave of the
 * recording -- all put in place together or not at all; cursor readings to
 * stdout.  0, or -1 after reporting to d (the folder as it was).  The
 * renderer is loaded only when o->png is set: $FLANGE_RENDER, or
 * libflange-render.so beside the executable or in ../lib/flange/. */
int out_write(const ScopeRec *s, int n, const char *dir, const OutOpts *o, DiagList *d);

/* A function of the renderer (libflange-render.so, found as out_write does),
 * loaded on first use; NULL after reporting to d. */
void *out_renderer_sym(const char *name, DiagList *d);

#endif
