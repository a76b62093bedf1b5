/* render.h: scope pictures, drawn off-screen with OpenGL and written as PNG.
 * The plotting code knows nothing of the engine: it gets plain arrays.
 * Built into build/libflange-render.so and loaded only when a picture is
 * wanted, so runs with --no-png never load Mesa.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_RENDER_H
#define FLANGE_RENDER_H

#include <stddef.h>

typedef struct RSeries {
    const char   *name;   /* legend text: "ia", "Run 1", "Run 1: ia", "current" */
    int           set;    /* 0 = current run, 1.. = held set k (own colour/dash) */
    int           color;  /* index into the palette for traces of the current run */
    const double *t, *y;  /* n points, t non-decreasing (equal t = a jump)     */
    size_t        n;
} RSeries;

typedef struct RPlot {
    const char *ylabel;   /* plot label */
    double      ymin, ymax;  /* NAN = automatic with a small margin */
    int         n;  const RSeries *s;
} RPlot;

typedef struct RScope {
    const char  *title;          /* "Scope — mechanical_domain_2" */
    int          n_plots;  const RPlot *plots;
    int          width, height;  /* pixels; 0 = default (1200 x 300 per plot) */
    double       t0, t1;         /* time window; NAN = the data's extent      */
    int          n_cursors;      /* 0..2 */
    double       cursor[2];
} RScope;

/* Draw the scope and write it as a PNG to path (created or truncated: give
 * a temporary that is renamed into place later).  0 or -1 with err. */
int rnd_scope_png(const RScope *sc, const char *path, char *err, size_t errlen);
typedef int (*rnd_scope_png_fn)(const RScope *, const char *, char *, size_t);
/* Whether pictures can be drawn at all (the font opens): 0, or -1 with err.
 * Asked before a run simulates, so a missing font fails it at once. */
int rnd_ready(char *err, size_t errlen);
typedef int (*rnd_ready_fn)(char *, size_t);

#endif
