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

/* A scope-like picture whose x axis is not time (flange sweep: measures
 * against a parameter): the x label, and how the points are drawn. */
typedef struct RStyle {
    const char *xlabel;          /* NULL = "Time [s]"                          */
    int         marks;           /* 0 lines; 1 lines and a dot at every point; 2 dots */
} RStyle;

/* rnd_scope_png in a style (NULL = the scopes'). */
int rnd_plot_png(const RScope *sc, const RStyle *st, const char *path, char *err, size_t errlen);
typedef int (*rnd_plot_png_fn)(const RScope *, const RStyle *, const char *, char *, size_t);

/* Heat maps over a grid of two parameters (flange sweep), stacked, one per
 * map, each with its colour scale; a cell without a value (NAN) is grey and
 * crossed.  Cells are equally wide whatever the values, which label them. */
typedef struct RHeat {
    const char   *title;
    const char   *xlabel, *ylabel;
    int           nx, ny;
    const double *xv, *yv;       /* the values of the columns and rows         */
    int           n_maps;
    const char *const *label;    /* per map: what its colour shows             */
    const double *const *z;      /* per map: z[j * nx + i] at (xv[i], yv[j])   */
    int           width, height; /* pixels; 0 = default                        */
} RHeat;

/* Draw the maps and write a PNG at path atomically.  0 or -1 with err. */
int rnd_heat_png(const RHeat *h, const char *path, char *err, size_t errlen);
typedef int (*rnd_heat_png_fn)(const RHeat *, const char *, char *, size_t);

#endif
