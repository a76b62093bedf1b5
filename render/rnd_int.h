/* rnd_int.h: the renderer's insides, shared by its files and by
 * tests/unit/test_render.c (which links the objects directly).  Nothing here
 * is exported from libflange-render.so; rnd_scope_png (render.h) is.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_RND_INT_H
#define FLANGE_RND_INT_H

#include <stddef.h>

#include "render.h"

#pragma GCC visibility push(hidden)

/* An RGB picture, 3 bytes per pixel, rows top-down. */
typedef struct RImg {
    unsigned char *px;
    int w, h;
} RImg;

/*---- text.c: FreeType, DejaVu Sans ----*/

/* The font: $FLANGE_FONT, else the copy an install puts beside the
 * renderer (PREFIX/share/flange/ for PREFIX/lib/flange/), else Debian's
 * fonts-dejavu-core. */
#define RND_FONT "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
#define RND_FONT_NAME "DejaVuSans.ttf"

typedef struct RFont RFont;
RFont *rf_open(char *err, size_t errlen);
void   rf_close(RFont *f);
/* Advance width of UTF-8 text s at px pixels. */
int    rf_width(RFont *f, int px, const char *s);
int    rf_ascent(RFont *f, int px);         /* above the baseline */
int    rf_descent(RFont *f, int px);        /* below the baseline, positive */
/* Blend s into im in colour rgb, its baseline at row `base`, starting at
 * column x.  up != 0 turns it a quarter left (reading bottom to top): then
 * x is the baseline's column and base the row where the text starts. */
void   rf_draw(RFont *f, RImg *im, int px, int x, int base, const char *s,
               const unsigned char rgb[3], int up);

/*---- png.c ----*/

/* Write im as an 8-bit RGB PNG to path (created or truncated).  0 or -1
 * with err. */
int rnd_png_write(const char *path, const RImg *im, char *err, size_t errlen);

/*---- plot_gl.c: layout and drawing ----*/

/* A message into err (of n bytes), printf-style. */
void rnd_seterr(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

typedef struct RTicks {
    int    n;
    double v[48];
    double step;
    int    dec, sci;          /* decimals, or scientific with dec mantissa decimals */
} RTicks;

typedef struct RRect { int x0, y0, x1, y1; } RRect;   /* [x0,x1) x [y0,y1), 0 size = none */

typedef struct RBox {
    RRect  area;              /* data area: t0 at x0, t1 at x1, ymax at y0, ymin at y1 */
    double ymin, ymax;
    RTicks yt;
    RRect  legend, cursors;   /* boxes drawn inside the area */
} RBox;

typedef struct RLayout {
    int    width, height;
    double t0, t1;
    RTicks xt;
    int    n_plots;
    RBox  *box;
    RRect  title;             /* bounding box of the title text */
} RLayout;

/* Ticks at 1-2-5 steps, about `target` of them, over [lo, hi]. */
void   rnd_ticks(double lo, double hi, int target, RTicks *T);
/* s shortened with an ellipsis to at most w px. */
void   rnd_fit_text(RFont *f, int px, const char *s, int w, char *out, size_t n);

/* Draw sc into a fresh image (free im->px); with L != NULL also return the
 * layout (free with rnd_layout_free).  0 or -1 with err. */
int    rnd_draw(const RScope *sc, RImg *im, RLayout *L, char *err, size_t errlen);
/* The same in a style (NULL = the scopes'). */
int    rnd_draw_styled(const RScope *sc, const RStyle *st, RImg *im, RLayout *L, char *err,
                       size_t errlen);
void   rnd_layout_free(RLayout *L);
/* Pixel coordinates (continuous, top-down) of time t and of value v in plot p. */
double rnd_x(const RLayout *L, double t);
double rnd_y(const RLayout *L, int p, double v);
/* The colour series k of plot p is drawn in, and whether it is dashed. */
void   rnd_series_rgb(const RPlot *p, int k, unsigned char rgb[3], int *dashed);
/* Text of tick value v as drawn. */
void   rnd_tick_text(const RTicks *t, double v, char *buf, size_t n);

/*---- heat.c: heat maps of two-parameter sweeps ----*/

typedef struct RHeatMap {
    RRect  area;              /* the cells; row 0 of the grid at the bottom  */
    RRect  bar;               /* the colour scale                            */
    double lo, hi;            /* the values at its ends                      */
    RTicks ticks;
} RHeatMap;

typedef struct RHeatLayout {
    int       width, height;
    int       n_maps;
    RHeatMap *maps;
} RHeatLayout;

/* The colour of u in [0, 1] (clamped) on the ramp. */
void   rnd_heat_rgb(double u, unsigned char rgb[3]);
/* The range a map's colours span: its finite values', widened when they are
 * all equal (or none). */
void   rnd_heat_range(const double *z, int n, double *lo, double *hi);
int    rnd_heat_layout(const RHeat *h, RFont *f, RHeatLayout *L, char *err, size_t errlen);
void   rnd_heat_layout_free(RHeatLayout *L);
/* The pixels of cell (i, j) of map m. */
RRect  rnd_heat_cell(const RHeat *h, const RHeatLayout *L, int m, int i, int j);
/* Draw h into a fresh image (free im->px); with L != NULL also return the
 * layout.  0 or -1 with err. */
int    rnd_heat_draw(const RHeat *h, RImg *im, RHeatLayout *L, char *err, size_t errlen);

#pragma GCC visibility pop

#endif
