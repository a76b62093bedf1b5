/* heat.c: heat maps of a two-parameter sweep, in the scope pictures' style
 * (fonts, ticks, frame colours, PNG writing).  A map is a grid of
 * axis-aligned cells, so it is filled directly into the image: crisp edges
 * and no GL context needed.  Each map has a colour scale beside it; a cell's
 * value is written into it when it fits.
 * SPDX-License-Identifier: MIT */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"
#include "rnd_int.h"

enum {
    DEF_W = 1000, MAP_PITCH = 360, TOP = 40, BOTTOM = 58, GAP = 44, CAPTION = 22,
    BAR_GAP = 16, BAR_W = 18, PX_TITLE = 15, PX_LABEL = 13, PX_TICK = 12, PX_CELL = 11,
    MIN_MAP_H = 60, MIN_MAP_W = 120,
};

static const unsigned char C_TEXT[3] = { 0x20, 0x20, 0x20 }, C_FRAME[3] = { 0x70, 0x70, 0x70 },
                           C_NONE[3] = { 0xd8, 0xd8, 0xd8 }, C_CROSS[3] = { 0xa0, 0xa0, 0xa0 },
                           C_WHITE[3] = { 255, 255, 255 };

/* Dark blue through teal and green to yellow: lightness rises steadily, so
 * the order of values survives printing in grey. */
static const unsigned char RAMP[][3] = {
    { 0x2a, 0x10, 0x5a }, { 0x2c, 0x4c, 0x8c }, { 0x21, 0x8a, 0x8d },
    { 0x4c, 0xbb, 0x6a }, { 0xc2, 0xd9, 0x3a }, { 0xfb, 0xe7, 0x4b },
};
enum { NRAMP = sizeof RAMP / sizeof RAMP[0] };

void rnd_heat_rgb(double u, unsigned char rgb[3])
{
    if (!(u > 0))
        u = 0;
    if (u > 1)
        u = 1;
    double x = u * (NRAMP - 1);
    int k = (int)floor(x);
    if (k >= NRAMP - 1)
        k = NRAMP - 2;
    double f = x - k;
    for (int c = 0; c < 3; c++)
        rgb[c] = (unsigned char)lround(RAMP[k][c] + f * (RAMP[k + 1][c] - RAMP[k][c]));
}

static void fill(RImg *im, int x0, int y0, int x1, int y1, const unsigned char c[3])
{
    if (x0 < 0)
        x0 = 0;
    if (y0 < 0)
        y0 = 0;
    if (x1 > im->w)
        x1 = im->w;
    if (y1 > im->h)
        y1 = im->h;
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++)
            memcpy(im->px + ((size_t)y * (size_t)im->w + (size_t)x) * 3, c, 3);
}

static void frame(RImg *im, RRect r, const unsigned char c[3])
{
    fill(im, r.x0 - 1, r.y0 - 1, r.x1 + 1, r.y0, c);
    fill(im, r.x0 - 1, r.y1, r.x1 + 1, r.y1 + 1, c);
    fill(im, r.x0 - 1, r.y0, r.x0, r.y1, c);
    fill(im, r.x1, r.y0, r.x1 + 1, r.y1, c);
}

/* The cross of a cell without a value: one pixel wide, corner to corner. */
static void cross(RImg *im, int x0, int y0, int x1, int y1)
{
    int w = x1 - x0, h = y1 - y0, n = w > h ? w : h;
    for (int k = 0; k < n; k++) {
        int x = x0 + (int)((long)k * w / n), y = y0 + (int)((long)k * h / n);
        fill(im, x, y, x + 1, y + 1, C_CROSS);
        fill(im, x, y1 - 1 - (y - y0), x + 1, y1 - (y - y0), C_CROSS);
    }
}

/* Cell i of n across [a, b): its first pixel. */
static int edge(int a, int b, int i, int n) { return a + (int)((long)(b - a) * i / n); }

static void num_text(double v, char *buf, size_t n) { snprintf(buf, n, "%.4g", v); }

/* Every how many labels fit along a side of len px, labels w px apart. */
static int stride(int len, int n, int w)
{
    int s = 1;
    while (s < n && (long)len * s / n < w)
        s++;
    return s;
}

void rnd_heat_range(const double *z, int n, double *lo, double *hi)
{
    double a = INFINITY, b = -INFINITY;
    for (int k = 0; k < n; k++)
        if (isfinite(z[k])) {
            a = fmin(a, z[k]);
            b = fmax(b, z[k]);
        }
    if (!(a <= b)) {
        a = 0;
        b = 1;
    } else if (a == b) {
        double d = a != 0 ? fabs(a) * 0.1 : 1;
        a -= d;
        b += d;
    }
    *lo = a;
    *hi = b;
}

int rnd_heat_layout(const RHeat *h, RFont *f, RHeatLayout *L, char *err, size_t errlen)
{
    memset(L, 0, sizeof *L);
    if (h->n_maps < 1 || h->nx < 1 || h->ny < 1) {
        rnd_seterr(err, errlen, "nothing to draw (%d maps of %d x %d cells)", h->n_maps, h->nx, h->ny);
        return -1;
    }
    int n = h->n_maps;
    L->width = h->width > 0 ? h->width : DEF_W;
    L->height = h->height > 0 ? h->height : TOP + n * (MAP_PITCH + CAPTION) + (n - 1) * GAP + BOTTOM;
    int mh = (L->height - TOP - BOTTOM - n * CAPTION - (n - 1) * GAP) / n;
    int yw = 0, bw = 0;
    char buf[64];
    for (int j = 0; j < h->ny; j++) {
        num_text(h->yv[j], buf, sizeof buf);
        int w = rf_width(f, PX_TICK, buf);
        yw = w > yw ? w : yw;
    }
    L->maps = calloc((size_t)n, sizeof *L->maps);
    if (!L->maps) {
        rnd_seterr(err, errlen, "out of memory");
        return -1;
    }
    L->n_maps = n;
    for (int m = 0; m < n; m++) {
        RHeatMap *p = &L->maps[m];
        rnd_heat_range(h->z[m], h->nx * h->ny, &p->lo, &p->hi);
        rnd_ticks(p->lo, p->hi, mh / 45, &p->ticks);
        for (int k = 0; k < p->ticks.n; k++) {
            rnd_tick_text(&p->ticks, p->ticks.v[k], buf, sizeof buf);
            int w = rf_width(f, PX_TICK, buf);
            bw = w > bw ? w : bw;
        }
    }
    int left = 12 + rf_ascent(f, PX_LABEL) + rf_descent(f, PX_LABEL) + 10 + yw + 9;
    int right = BAR_GAP + BAR_W + 7 + bw + 16;
    int mw = L->width - left - right;
    if (mh < MIN_MAP_H || mw < MIN_MAP_W) {
        rnd_seterr(err, errlen, "a %dx%d picture is too small for %d heat map%s", L->width, L->height, n,
               n == 1 ? "" : "s");
        rnd_heat_layout_free(L);
        return -1;
    }
    for (int m = 0; m < n; m++) {
        RHeatMap *p = &L->maps[m];
        p->area.x0 = left;
        p->area.x1 = left + mw;
        p->area.y0 = TOP + CAPTION + m * (mh + CAPTION + GAP);
        p->area.y1 = p->area.y0 + mh;
        p->bar = (RRect){ p->area.x1 + BAR_GAP, p->area.y0, p->area.x1 + BAR_GAP + BAR_W, p->area.y1 };
    }
    return 0;
}

void rnd_heat_layout_free(RHeatLayout *L)
{
    free(L->maps);
    memset(L, 0, sizeof *L);
}

RRect rnd_heat_cell(const RHeat *h, const RHeatLayout *L, int m, int i, int j)
{
    const RRect a = L->maps[m].area;
    /* row 0 at the bottom, as on a y axis */
    return (RRect){ edge(a.x0, a.x1, i, h->nx), edge(a.y0, a.y1, h->ny - 1 - j, h->ny),
                    edge(a.x0, a.x1, i + 1, h->nx), edge(a.y0, a.y1, h->ny - j, h->ny) };
}

static void draw_map(const RHeat *h, const RHeatLayout *L, int m, RFont *f, RImg *im)
{
    const RHeatMap *p = &L->maps[m];
    const double *z = h->z[m];
    char buf[64];
    int asc = rf_ascent(f, PX_CELL);
    for (int j = 0; j < h->ny; j++)
        for (int i = 0; i < h->nx; i++) {
            RRect c = rnd_heat_cell(h, L, m, i, j);
            double v = z[j * h->nx + i];
            if (!isfinite(v)) {
                fill(im, c.x0, c.y0, c.x1, c.y1, C_NONE);
                cross(im, c.x0, c.y0, c.x1, c.y1);
                continue;
            }
            unsigned char rgb[3];
            double u = (v - p->lo) / (p->hi - p->lo);
            rnd_heat_rgb(u, rgb);
            fill(im, c.x0, c.y0, c.x1, c.y1, rgb);
            num_text(v, buf, sizeof buf);
            int w = rf_width(f, PX_CELL, buf);
            if (w + 8 <= c.x1 - c.x0 && asc + 8 <= c.y1 - c.y0) {
                /* dark text on the light end of the ramp, white on the dark */
                const unsigned char *tc = u > 0.55 ? C_TEXT : C_WHITE;
                rf_draw(f, im, PX_CELL, (c.x0 + c.x1 - w) / 2, (c.y0 + c.y1 + asc) / 2, buf, tc, 0);
            }
        }
    frame(im, p->area, C_FRAME);
    /* the colour scale: the ramp bottom to top, ticks at 1-2-5 values */
    RRect b = p->bar;
    for (int y = b.y0; y < b.y1; y++) {
        unsigned char rgb[3];
        rnd_heat_rgb((double)(b.y1 - 1 - y) / (double)(b.y1 - b.y0 - 1), rgb);
        fill(im, b.x0, y, b.x1, y + 1, rgb);
    }
    frame(im, b, C_FRAME);
    int mid = (rf_ascent(f, PX_TICK) * 7) / 20;
    for (int k = 0; k < p->ticks.n; k++) {
        double v = p->ticks.v[k];
        int y = b.y1 - 1 - (int)lround((v - p->lo) / (p->hi - p->lo) * (b.y1 - b.y0 - 1));
        if (y < b.y0 || y >= b.y1)
            continue;
        fill(im, b.x1, y, b.x1 + 5, y + 1, C_FRAME);
        rnd_tick_text(&p->ticks, v, buf, sizeof buf);
        rf_draw(f, im, PX_TICK, b.x1 + 7, y + mid + 1, buf, C_TEXT, 0);
    }
    /* caption: what the colour means */
    char cap[512];
    rnd_fit_text(f, PX_LABEL, h->label && h->label[m] ? h->label[m] : "", p->area.x1 - p->area.x0,
                 cap, sizeof cap);
    rf_draw(f, im, PX_LABEL, p->area.x0, p->area.y0 - 8, cap, C_TEXT, 0);
    /* the values of the rows and columns */
    const RRect a = p->area;
    int sy = stride(a.y1 - a.y0, h->ny, rf_ascent(f, PX_TICK) + 6);
    for (int j = 0; j < h->ny; j += sy) {
        RRect c = rnd_heat_cell(h, L, m, 0, j);
        num_text(h->yv[j], buf, sizeof buf);
        int w = rf_width(f, PX_TICK, buf);
        rf_draw(f, im, PX_TICK, a.x0 - 9 - w, (c.y0 + c.y1) / 2 + mid + 1, buf, C_TEXT, 0);
    }
    int wx = 0;
    for (int i = 0; i < h->nx; i++) {
        num_text(h->xv[i], buf, sizeof buf);
        int w = rf_width(f, PX_TICK, buf);
        wx = w > wx ? w : wx;
    }
    int sx = stride(a.x1 - a.x0, h->nx, wx + 10);
    for (int i = 0; i < h->nx; i += sx) {
        RRect c = rnd_heat_cell(h, L, m, i, 0);
        num_text(h->xv[i], buf, sizeof buf);
        int w = rf_width(f, PX_TICK, buf);
        rf_draw(f, im, PX_TICK, (c.x0 + c.x1 - w) / 2, a.y1 + 7 + rf_ascent(f, PX_TICK), buf,
                C_TEXT, 0);
    }
    if (h->ylabel && *h->ylabel) {
        rnd_fit_text(f, PX_LABEL, h->ylabel, a.y1 - a.y0, cap, sizeof cap);
        int w = rf_width(f, PX_LABEL, cap);
        rf_draw(f, im, PX_LABEL, 12 + rf_ascent(f, PX_LABEL), (a.y0 + a.y1) / 2 + w / 2, cap, C_TEXT, 1);
    }
}

int rnd_heat_draw(const RHeat *h, RImg *im, RHeatLayout *Lout, char *err, size_t errlen)
{
    memset(im, 0, sizeof *im);
    RFont *f = rf_open(err, errlen);
    if (!f)
        return -1;
    RHeatLayout L;
    if (rnd_heat_layout(h, f, &L, err, errlen) != 0) {
        rf_close(f);
        return -1;
    }
    im->w = L.width;
    im->h = L.height;
    im->px = malloc((size_t)im->w * (size_t)im->h * 3);
    if (!im->px) {
        rnd_seterr(err, errlen, "out of memory for a %dx%d picture", im->w, im->h);
        rnd_heat_layout_free(&L);
        rf_close(f);
        return -1;
    }
    fill(im, 0, 0, im->w, im->h, C_WHITE);
    for (int m = 0; m < h->n_maps; m++)
        draw_map(h, &L, m, f, im);
    char buf[512];
    if (h->title) {
        rnd_fit_text(f, PX_TITLE, h->title, L.width - 20, buf, sizeof buf);
        int w = rf_width(f, PX_TITLE, buf);
        const RRect a = L.maps[0].area;
        rf_draw(f, im, PX_TITLE, (a.x0 + a.x1 - w) / 2, 26, buf, C_TEXT, 0);
    }
    if (h->xlabel) {
        const RRect a = L.maps[L.n_maps - 1].area;
        rnd_fit_text(f, PX_LABEL, h->xlabel, a.x1 - a.x0, buf, sizeof buf);
        int w = rf_width(f, PX_LABEL, buf);
        rf_draw(f, im, PX_LABEL, (a.x0 + a.x1 - w) / 2, L.height - 10, buf, C_TEXT, 0);
    }
    rf_close(f);
    if (Lout)
        *Lout = L;
    else
        rnd_heat_layout_free(&L);
    return 0;
}

__attribute__((visibility("default")))
int rnd_heat_png(const RHeat *h, const char *path, char *err, size_t errlen)
{
    RImg im;
    char msg[512];
    if (rnd_heat_draw(h, &im, NULL, msg, sizeof msg) != 0) {
        snprintf(err, errlen, "%s: %s", path, msg);
        return -1;
    }
    int rc = rnd_png_write(path, &im, err, errlen);
    free(im.px);
    return rc;
}
