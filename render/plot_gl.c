/* plot_gl.c: a scope picture in the manner of PLECS -- one plot per scope
 * input, stacked on a shared time axis, ticks at 1-2-5 steps, light grid,
 * legends for several traces or held runs, data cursors with their readings.
 * Layout is computed here in pixels; traces, grid and boxes are drawn with
 * OpenGL as triangles (4x MSAA framebuffer object, resolved with
 * glBlitFramebuffer, read back with glReadPixels); text is blended into the
 * read-back image (text.c).  Every two consecutive samples are joined
 * (equal times: a vertical jump).  Long traces are reduced per pixel column
 * to the column's first, smallest, largest and last sample, so no extreme is
 * lost however many samples there are, and steep edges stay slanted lines,
 * antialiased like the rest.  Legends go where no trace is, or beside the
 * plot when every place inside is taken; their boxes are semi-transparent.
 * SPDX-License-Identifier: MIT */
#include <GL/gl.h>
#include <GL/glext.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "glctx.h"
#include "render.h"
#include "rnd_int.h"

/*---- Style ----*/

enum {
    DEF_W = 1200, PLOT_PITCH = 300,        /* default picture: 300 px per plot   */
    TOP = 40, TOP_CURSORS = 74, BOTTOM = 56, GAP = 14,
    PX_TITLE = 15, PX_LABEL = 13, PX_TICK = 12, PX_BOX = 12,
    ROW = 17,                              /* legend / cursor box row height     */
    MIN_PLOT_H = 40, MIN_PLOT_W = 120,
    BOX_ALPHA = 204,                       /* legend and cursor boxes: 80 % white */
};

static const unsigned char PALETTE[][3] = {
    { 0x1f, 0x5f, 0xc4 }, { 0xd6, 0x27, 0x28 }, { 0x2c, 0xa0, 0x2c }, { 0xff, 0x7f, 0x0e },
    { 0x94, 0x67, 0xbd }, { 0x8c, 0x56, 0x4b }, { 0xe3, 0x77, 0xc2 }, { 0x17, 0xbe, 0xcf },
    { 0x7f, 0x7f, 0x7f }, { 0xbc, 0xbd, 0x22 },
};
enum { NPAL = sizeof PALETTE / sizeof PALETTE[0] };
static const unsigned char C_TEXT[3] = { 0x20, 0x20, 0x20 },
                           C_GRID[3] = { 0xe4, 0xe4, 0xe4 }, C_FRAME[3] = { 0x70, 0x70, 0x70 },
                           C_BOXLINE[3] = { 0xc4, 0xc4, 0xc4 }, C_CURSOR[3] = { 0x30, 0x30, 0x30 },
                           C_WHITE[3] = { 255, 255, 255 };
/* trace widths [px] */
static const float W_CURRENT = 1.6f, W_HELD = 1.4f;
static const double R_MARK = 3.5;          /* radius of a point's dot [px] */
/* dash patterns (on, off, on, off px; square caps add a width) of held sets */
static const float DASH[][4] = { { 6, 5, 6, 5 }, { 1, 4, 1, 4 }, { 8, 4, 1, 4 },
                                 { 3, 5, 3, 5 }, { 12, 5, 12, 5 } };
enum { NDASH = sizeof DASH / sizeof DASH[0] };

void rnd_seterr(char *err, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
}

void rnd_series_rgb(const RPlot *p, int k, unsigned char rgb[3], int *dashed)
{
    const RSeries *s = &p->s[k];
    int ncur = 0;
    for (int i = 0; i < p->n; i++)
        ncur += p->s[i].set == 0;
    int ci = ((s->color % NPAL) + NPAL) % NPAL;
    if (dashed)
        *dashed = s->set > 0;
    if (s->set <= 0) {
        memcpy(rgb, PALETTE[ci], 3);
    } else if (ncur <= 1) {
        /* one trace: every held run gets a colour of its own */
        memcpy(rgb, PALETTE[(ci + 1 + (s->set - 1) % (NPAL - 1)) % NPAL], 3);
    } else {
        /* several traces keep their colours; runs differ in shade and dash */
        double mix = s->set % 2 ? 0.45 : 0.35;
        for (int c = 0; c < 3; c++) {
            double v = PALETTE[ci][c];
            v = s->set % 2 ? v + mix * (255 - v) : v * (1 - mix);
            rgb[c] = (unsigned char)lround(v);
        }
    }
}

/*---- Ticks ----*/

void rnd_ticks(double lo, double hi, int target, RTicks *T)
{
    memset(T, 0, sizeof *T);
    if (target < 2)
        target = 2;
    if (target > 40)
        target = 40;
    double raw = (hi - lo) / target;
    double mag = pow(10, floor(log10(raw)));
    double r = raw / mag;
    double step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;   /* the nearest 1-2-5 */
    double k0 = ceil(lo / step - 1e-9), k1 = floor(hi / step + 1e-9);
    for (double k = k0; k <= k1 && T->n < (int)(sizeof T->v / sizeof T->v[0]); k++) {
        double v = k * step;
        T->v[T->n++] = fabs(v) < 1e-9 * step ? 0 : v;
    }
    T->step = step;
    double big = fmax(fabs(lo), fabs(hi));
    int e_step = (int)floor(log10(step) + 1e-9);
    if (big >= 1e6 || (step < 1e-4 && big > 0)) {
        int e_big = (int)floor(log10(big));
        T->sci = 1;
        T->dec = e_big - e_step > 0 ? e_big - e_step : 0;
    } else {
        T->dec = e_step < 0 ? -e_step : 0;
    }
}

void rnd_tick_text(const RTicks *t, double v, char *buf, size_t n)
{
    if (!t->sci) {
        snprintf(buf, n, "%.*f", t->dec, v);
        return;
    }
    if (v == 0) {
        snprintf(buf, n, "0");
        return;
    }
    /* 1.5e+06 -> 1.5e6, 2.0e-05 -> 2.0e-5 */
    char tmp[48];
    snprintf(tmp, sizeof tmp, "%.*e", t->dec, v);
    char *e = strchr(tmp, 'e');
    if (!e) {
        snprintf(buf, n, "%s", tmp);
        return;
    }
    int ex = atoi(e + 1);
    *e = 0;
    snprintf(buf, n, "%se%d", tmp, ex);
}

/* Readings shown at cursors: 6 significant digits, as out_write prints them. */
static void value_text(double v, char *buf, size_t n)
{
    if (isnan(v))
        snprintf(buf, n, "\u2013");
    else
        snprintf(buf, n, "%.6g", v);
}

/*---- Data ----*/

/* Index of the last sample with t <= T, or -1. */
static long last_le(const double *t, size_t n, double T)
{
    size_t lo = 0, hi = n;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (t[mid] <= T)
            lo = mid + 1;
        else
            hi = mid;
    }
    return (long)lo - 1;
}

/* Value at T, the one after a jump; NAN outside the trace.  (The same rule
 * as meas_at in src/measure.c, which the renderer does not link.) */
static double value_at(const RSeries *s, double T)
{
    if (s->n == 0 || isnan(T))
        return NAN;
    long i = last_le(s->t, s->n, T);
    if (i < 0 || (i == (long)s->n - 1 && T > s->t[s->n - 1]))
        return NAN;
    if ((size_t)i + 1 >= s->n || s->t[i + 1] == s->t[i] || T == s->t[i])
        return s->y[i];
    double u = (T - s->t[i]) / (s->t[i + 1] - s->t[i]);
    return s->y[i] + u * (s->y[i + 1] - s->y[i]);
}

/* Samples a..b of s cover the window [t0, t1] (one beyond each end). */
static int window_range(const RSeries *s, double t0, double t1, size_t *a, size_t *b)
{
    if (s->n == 0 || s->t[s->n - 1] < t0 || s->t[0] > t1)
        return -1;
    long i = last_le(s->t, s->n, t0);
    *a = i < 0 ? 0 : (size_t)i;
    long j = last_le(s->t, s->n, t1);
    if (j < 0)
        j = 0;
    while ((size_t)j + 1 < s->n && s->t[j] < t1)
        j++;
    *b = (size_t)j;
    return 0;
}

static void y_extent(const RSeries *s, double t0, double t1, double *lo, double *hi)
{
    size_t a, b;
    if (window_range(s, t0, t1, &a, &b) != 0)
        return;
    double ends[2] = { value_at(s, t0), value_at(s, t1) };
    for (int k = 0; k < 2; k++)
        if (isfinite(ends[k])) {
            *lo = fmin(*lo, ends[k]);
            *hi = fmax(*hi, ends[k]);
        }
    /* the samples inside; comparisons skip NaN, the bounds skip infinities */
    while (a <= b && s->t[a] < t0)
        a++;
    while (b > a && s->t[b] > t1)
        b--;
    double l = *lo, h = *hi;
    for (size_t i = a; i <= b && s->t[b] <= t1; i++) {
        double v = s->y[i];
        if (v < l && v > -HUGE_VAL)
            l = v;
        if (v > h && v < HUGE_VAL)
            h = v;
    }
    *lo = l;
    *hi = h;
}

/*---- Layout ----*/

double rnd_x(const RLayout *L, double t)
{
    const RRect *a = &L->box[0].area;
    return a->x0 + (t - L->t0) / (L->t1 - L->t0) * (a->x1 - a->x0);
}

double rnd_y(const RLayout *L, int p, double v)
{
    const RBox *b = &L->box[p];
    return b->area.y1 - (v - b->ymin) / (b->ymax - b->ymin) * (b->area.y1 - b->area.y0);
}

void rnd_layout_free(RLayout *L)
{
    if (L) {
        free(L->box);
        memset(L, 0, sizeof *L);
    }
}

/* extra_right: px kept free right of the plots (for legends beside them). */
static int layout(const RScope *sc, const RStyle *st, RFont *f, RLayout *L, int extra_right, char *err,
                  size_t errlen)
{
    memset(L, 0, sizeof *L);
    int np = sc->n_plots;
    if (np < 1) {
        rnd_seterr(err, errlen, "the scope has no plots to draw");
        return -1;
    }
    /* time window: the request, or the extent of every trace */
    double t0 = sc->t0, t1 = sc->t1, lo = INFINITY, hi = -INFINITY;
    for (int p = 0; p < np; p++)
        for (int k = 0; k < sc->plots[p].n; k++) {
            const RSeries *s = &sc->plots[p].s[k];
            if (s->n) {
                lo = fmin(lo, s->t[0]);
                hi = fmax(hi, s->t[s->n - 1]);
            }
        }
    if (!(lo <= hi))
        lo = 0, hi = 1;
    if (isnan(t0))
        t0 = lo;
    if (isnan(t1))
        t1 = hi;
    if (!(t0 <= t1) || !isfinite(t0) || !isfinite(t1)) {
        rnd_seterr(err, errlen, "the time window [%g, %g] is empty", t0, t1);
        return -1;
    }
    if (t0 == t1) {
        double d = t0 != 0 ? fabs(t0) * 0.05 : 0.5;
        t0 -= d;
        t1 += d;
    } else if (st && st->marks && isnan(sc->t0) && isnan(sc->t1)) {
        double d = 0.02 * (t1 - t0);       /* dots at the ends are drawn whole */
        t0 -= d;
        t1 += d;
    }
    L->t0 = t0;
    L->t1 = t1;

    int top = sc->n_cursors > 0 ? TOP_CURSORS : TOP;
    int W = sc->width > 0 ? sc->width : DEF_W;
    int H = sc->height > 0 ? sc->height : PLOT_PITCH * np + top;
    int ph = (H - top - BOTTOM - GAP * (np - 1)) / np;
    if (ph < MIN_PLOT_H) {
        rnd_seterr(err, errlen, "a %dx%d picture is too small for %d plot%s (at least %d px high)",
               W, H, np, np == 1 ? "" : "s", top + BOTTOM + GAP * (np - 1) + MIN_PLOT_H * np);
        return -1;
    }
    L->width = W;
    L->height = H;
    L->n_plots = np;
    L->box = calloc((size_t)np, sizeof *L->box);
    if (!L->box) {
        rnd_seterr(err, errlen, "out of memory");
        return -1;
    }
    int tick_w = 0;
    for (int p = 0; p < np; p++) {
        const RPlot *pl = &sc->plots[p];
        RBox *b = &L->box[p];
        double ylo = INFINITY, yhi = -INFINITY;
        for (int k = 0; k < pl->n; k++)
            y_extent(&pl->s[k], t0, t1, &ylo, &yhi);
        if (!(ylo <= yhi)) {
            ylo = -1;                 /* nothing to show in the window */
            yhi = 1;
        } else if (ylo == yhi) {
            /* a constant: centre it in a range of sensible size */
            double d = ylo != 0 ? fabs(ylo) * 0.1 : 1;
            ylo -= d;
            yhi += d;
        } else {
            double m = 0.05 * (yhi - ylo);
            ylo -= m;
            yhi += m;
        }
        b->ymin = isnan(pl->ymin) ? ylo : pl->ymin;
        b->ymax = isnan(pl->ymax) ? yhi : pl->ymax;
        if (!(b->ymin < b->ymax)) {
            if (!isnan(pl->ymin) && !isnan(pl->ymax)) {
                rnd_seterr(err, errlen, "plot '%s': ymin %g is not below ymax %g",
                       pl->ylabel ? pl->ylabel : "", pl->ymin, pl->ymax);
                return -1;
            }
            /* one limit given, the data all beyond it */
            if (isnan(pl->ymax))
                b->ymax = b->ymin + (fabs(b->ymin) > 0 ? fabs(b->ymin) : 1);
            else
                b->ymin = b->ymax - (fabs(b->ymax) > 0 ? fabs(b->ymax) : 1);
        }
        if (!isfinite(b->ymin) || !isfinite(b->ymax) || !isfinite(b->ymax - b->ymin)) {
            rnd_seterr(err, errlen, "plot '%s': values too large to draw (range [%g, %g])",
                   pl->ylabel ? pl->ylabel : "", b->ymin, b->ymax);
            return -1;
        }
        rnd_ticks(b->ymin, b->ymax, ph / 45, &b->yt);
        for (int k = 0; k < b->yt.n; k++) {
            char buf[48];
            rnd_tick_text(&b->yt, b->yt.v[k], buf, sizeof buf);
            int w = rf_width(f, PX_TICK, buf);
            if (w > tick_w)
                tick_w = w;
        }
    }
    int left = 12 + rf_ascent(f, PX_LABEL) + rf_descent(f, PX_LABEL) + 10 + tick_w + 9;
    int right = 24 + extra_right;
    int pw = W - left - right;
    if (pw < MIN_PLOT_W) {
        rnd_seterr(err, errlen, "a %dx%d picture is too narrow for its tick labels (at least %d px "
               "wide)", W, H, left + right + MIN_PLOT_W);
        return -1;
    }
    rnd_ticks(t0, t1, pw / 100, &L->xt);
    if (L->xt.n > 0) {
        char buf[48];
        rnd_tick_text(&L->xt, L->xt.v[L->xt.n - 1], buf, sizeof buf);
        int half = rf_width(f, PX_TICK, buf) / 2 + 4;
        if (half > right && pw - (half - right) >= MIN_PLOT_W) {
            pw -= half - right;
            rnd_ticks(t0, t1, pw / 100, &L->xt);
        }
    }
    for (int p = 0; p < np; p++) {
        RRect *a = &L->box[p].area;
        a->x0 = left;
        a->x1 = left + pw;
        a->y0 = top + p * (ph + GAP);
        a->y1 = a->y0 + ph;
    }
    return 0;
}

/*---- Polylines in pixels ----*/

typedef struct Poly {
    float *v;                  /* x, y pairs */
    unsigned char *in_col;     /* per vertex: the segment ending there lies in
                                  one pixel column (dashes keep it solid) */
    int nv, capv;
    int *start, *count, ns, caps;
} Poly;

static int poly_add(Poly *P, double x, double y, int new_strip, int in_col)
{
    if (P->nv == P->capv) {
        int cap = P->capv ? 2 * P->capv : 256;
        float *v2 = realloc(P->v, (size_t)cap * 2 * sizeof *v2);
        if (!v2)
            return -1;
        P->v = v2;
        unsigned char *f2 = realloc(P->in_col, (size_t)cap);
        if (!f2)
            return -1;
        P->in_col = f2;
        P->capv = cap;
    }
    if (new_strip || P->ns == 0) {
        if (P->ns == P->caps) {
            int cap = P->caps ? 2 * P->caps : 8;
            int *s2 = realloc(P->start, (size_t)cap * sizeof *s2);
            int *c2 = s2 ? realloc(P->count, (size_t)cap * sizeof *c2) : NULL;
            if (s2)
                P->start = s2;
            if (!c2)
                return -1;
            P->count = c2;
            P->caps = cap;
        }
        P->start[P->ns] = P->nv;
        P->count[P->ns++] = 0;
    }
    /* far-off values stay far off without overflowing the rasteriser */
    if (y > 1e5)
        y = 1e5;
    if (y < -1e5)
        y = -1e5;
    P->v[2 * P->nv] = (float)x;
    P->v[2 * P->nv + 1] = (float)y;
    P->in_col[P->nv] = (unsigned char)(in_col && P->count[P->ns - 1] > 0);
    P->nv++;
    P->count[P->ns - 1]++;
    return 0;
}

static void poly_free(Poly *P)
{
    free(P->v);
    free(P->in_col);
    free(P->start);
    free(P->count);
    memset(P, 0, sizeof *P);
}

/* The pixels of series s in plot p: a polyline through its samples, every
 * two consecutive ones joined (a jump, two samples at one time, is a
 * vertical segment) except across a non-finite value.  Many samples are
 * reduced one pixel column at a time to the column's first, smallest,
 * largest and last sample, in their order in time: the same pixels as all
 * of them, no extreme lost, and a steep edge stays a slanted line that the
 * multisampling smooths (not a stack of vertical bars). */
static int trace_poly(Poly *P, const RSeries *s, const RLayout *L, int p)
{
    size_t a, b;
    if (window_range(s, L->t0, L->t1, &a, &b) != 0)
        return 0;
    const RRect *ar = &L->box[p].area;
    const double *t = s->t, *y = s->y;
    double sx = (ar->x1 - ar->x0) / (L->t1 - L->t0);
    double sy = (ar->y1 - ar->y0) / (L->box[p].ymax - L->box[p].ymin);
    double ymin = L->box[p].ymin, t0 = L->t0;
#define PX(i) (ar->x0 + (t[i] - t0) * sx)
#define PY(i) (ar->y1 - (y[i] - ymin) * sy)
    int fresh = 1;
    /* a sample far outside the window (sparse data, zoomed in) is replaced
     * by the point of its segment a few pixels beyond the edge, so that no
     * coordinate loses the segment's slope to float rounding */
    enum { BEYOND = 4 };
    double start_y = NAN, end_x = NAN, end_y = NAN;
    if (a < b && PX(a) < ar->x0 - BEYOND && isfinite(y[a]) && isfinite(y[a + 1])) {
        double u = (ar->x0 - BEYOND - PX(a)) / (PX(a + 1) - PX(a));
        start_y = PY(a) + u * (PY(a + 1) - PY(a));
    }
    if (b > a && PX(b) > ar->x1 + BEYOND && isfinite(y[b]) && isfinite(y[b - 1])) {
        double u = (ar->x1 + BEYOND - PX(b - 1)) / (PX(b) - PX(b - 1));
        end_x = ar->x1 + BEYOND;
        end_y = PY(b - 1) + u * (PY(b) - PY(b - 1));
    }
    if (!isnan(start_y)) {
        if (poly_add(P, ar->x0 - BEYOND, start_y, 1, 0) != 0)
            return -1;
        fresh = 0;
        a++;
    }
    if (!isnan(end_x)) {
        if (b == a)                   /* one segment crossing the whole window */
            return poly_add(P, end_x, end_y, fresh, 0);
        b--;
    }
    int dense = b - a + 1 > (size_t)(2 * (ar->x1 - ar->x0));
    size_t i = a;
    while (i <= b) {
        if (!isfinite(y[i])) {
            fresh = 1;
            i++;
            continue;
        }
        size_t j = i + 1, pick[4] = { i, i, i, i };     /* first, min, max, last */
        if (dense) {
            double t_next = t0 + (floor(PX(i)) + 1 - ar->x0) / sx;   /* the next column */
            for (; j <= b && t[j] < t_next && isfinite(y[j]); j++) {
                if (y[j] < y[pick[1]])
                    pick[1] = j;
                if (y[j] > y[pick[2]])
                    pick[2] = j;
            }
            pick[3] = j - 1;
            if (pick[1] > pick[2]) {                     /* in the order of time */
                size_t x = pick[1];
                pick[1] = pick[2];
                pick[2] = x;
            }
            /* a column the line from the last point to its last sample
             * passes within a pixel (smooth, or one steep edge): that line */
            if (!fresh) {
                double ya = P->v[2 * P->nv - 1], yb = PY(pick[3]);
                double lo = fmin(ya, yb) - 0.75, hi = fmax(ya, yb) + 0.75;
                if (PY(pick[1]) >= lo && PY(pick[1]) <= hi && PY(pick[2]) >= lo &&
                    PY(pick[2]) <= hi)
                    pick[0] = pick[1] = pick[2] = pick[3];
            }
        }
        for (int k = 0; k < 4; k++) {
            if (k > 0 && pick[k] == pick[k - 1])
                continue;
            if (poly_add(P, PX(pick[k]), PY(pick[k]), fresh, k > 0 && pick[0] != pick[3]) != 0)
                return -1;
            fresh = 0;
        }
        i = j;
    }
#undef PX
#undef PY
    return isnan(end_x) ? 0 : poly_add(P, end_x, end_y, fresh, 0);
}

/*---- Boxes inside the plots ----*/

/* Coarse occupancy of a plot area by its traces, 4 px cells. */
typedef struct Occ { unsigned char *c; int gw, gh, x0, y0; } Occ;
enum { CELL = 4 };

static void occ_mark(Occ *o, const Poly *P)
{
    for (int s = 0; s < P->ns; s++) {
        const float *v = P->v + 2 * P->start[s];
        for (int k = 0; k < P->count[s]; k++) {
            double x0 = v[2 * k], y0 = v[2 * k + 1];
            double x1 = k + 1 < P->count[s] ? v[2 * k + 2] : x0;
            double y1 = k + 1 < P->count[s] ? v[2 * k + 3] : y0;
            int steps = (int)(fmax(fabs(x1 - x0), fabs(y1 - y0)) / 2) + 1;
            if (steps > 4000)
                steps = 4000;
            for (int q = 0; q <= steps; q++) {
                double u = (double)q / steps;
                int cx = (int)floor((x0 + u * (x1 - x0) - o->x0) / CELL);
                int cy = (int)floor((y0 + u * (y1 - y0) - o->y0) / CELL);
                if (cx >= 0 && cy >= 0 && cx < o->gw && cy < o->gh)
                    o->c[cy * o->gw + cx] = 1;
            }
        }
    }
}

static long occ_score(const Occ *o, RRect r)
{
    long n = 0;
    for (int cy = (r.y0 - o->y0) / CELL; cy <= (r.y1 - 1 - o->y0) / CELL; cy++)
        for (int cx = (r.x0 - o->x0) / CELL; cx <= (r.x1 - 1 - o->x0) / CELL; cx++)
            if (cx >= 0 && cy >= 0 && cx < o->gw && cy < o->gh)
                n += o->c[cy * o->gw + cx];
    return n;
}

static int overlaps(RRect a, RRect b)
{
    return a.x1 > a.x0 && b.x1 > b.x0 && a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 &&
           b.y0 < a.y1;
}

/* Where in area a w x h box covers the least trace, avoiding `avoid`: the
 * four corners in the order of preference `pref` (0 top-right, 1 top-left,
 * 2 bottom-right, 3 bottom-left), then places along the top and bottom
 * edges; among equally good places the earlier wins. */
static RRect place(const Occ *o, RRect area, int w, int h, const int pref[4], RRect avoid,
                   long *score)
{
    enum { INSET = 7, STEPS = 8, MARGIN = 2 };
    RRect best = { 0, 0, 0, 0 };
    long best_score = -1;
    int free_w = area.x1 - area.x0 - 2 * INSET - w;
    for (int k = 0; k < 4 + 2 * (STEPS - 1); k++) {
        RRect r;
        if (k < 4) {
            int c = pref[k];
            r.x0 = c % 2 == 0 ? area.x1 - INSET - w : area.x0 + INSET;
            r.y0 = c < 2 ? area.y0 + INSET : area.y1 - INSET - h;
        } else {
            int j = (k - 4) / 2 + 1;              /* 1 .. STEPS-1: inner places */
            r.x0 = area.x0 + INSET + free_w * j / STEPS;
            r.y0 = (k - 4) % 2 == 0 ? area.y0 + INSET : area.y1 - INSET - h;
        }
        r.x1 = r.x0 + w;
        r.y1 = r.y0 + h;
        if (overlaps(r, avoid))
            continue;
        /* a trace just outside the box still counts: its line has a width */
        long sc = occ_score(o, (RRect){ r.x0 - MARGIN, r.y0 - MARGIN, r.x1 + MARGIN,
                                        r.y1 + MARGIN });
        if (best_score < 0 || sc < best_score) {
            best = r;
            best_score = sc;
        }
    }
    if (score)
        *score = best_score;
    return best;
}

/* What goes into one plot's legend and cursor box. */
typedef struct Deco {
    int legend_rows;           /* series shown (the rest summarised)         */
    int cur_rows, show_names;  /* cursor box: series rows, name column       */
    int name_w, val_w;         /* column widths                              */
    char (*val)[3][32];        /* per series: y(c1), y(c2), dy               */
} Deco;

/*---- Drawing with GL ----*/

typedef struct GlFns {
    PFNGLGENFRAMEBUFFERSPROC GenFramebuffers;
    PFNGLDELETEFRAMEBUFFERSPROC DeleteFramebuffers;
    PFNGLBINDFRAMEBUFFERPROC BindFramebuffer;
    PFNGLGENRENDERBUFFERSPROC GenRenderbuffers;
    PFNGLDELETERENDERBUFFERSPROC DeleteRenderbuffers;
    PFNGLBINDRENDERBUFFERPROC BindRenderbuffer;
    PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC RenderbufferStorageMultisample;
    PFNGLFRAMEBUFFERRENDERBUFFERPROC FramebufferRenderbuffer;
    PFNGLCHECKFRAMEBUFFERSTATUSPROC CheckFramebufferStatus;
    PFNGLBLITFRAMEBUFFERPROC BlitFramebuffer;
} GlFns;

/* ARB / core names first, then the EXT extension's. */
static GlProc proc(GlCtx *c, const char *name)
{
    GlProc p = glctx_proc(c, name);
    if (!p) {
        char ext[64];
        snprintf(ext, sizeof ext, "%sEXT", name);
        p = glctx_proc(c, ext);
    }
    return p;
}

static int load_fns(GlCtx *c, GlFns *g)
{
    g->GenFramebuffers = (PFNGLGENFRAMEBUFFERSPROC)proc(c, "glGenFramebuffers");
    g->DeleteFramebuffers = (PFNGLDELETEFRAMEBUFFERSPROC)proc(c, "glDeleteFramebuffers");
    g->BindFramebuffer = (PFNGLBINDFRAMEBUFFERPROC)proc(c, "glBindFramebuffer");
    g->GenRenderbuffers = (PFNGLGENRENDERBUFFERSPROC)proc(c, "glGenRenderbuffers");
    g->DeleteRenderbuffers = (PFNGLDELETERENDERBUFFERSPROC)proc(c, "glDeleteRenderbuffers");
    g->BindRenderbuffer = (PFNGLBINDRENDERBUFFERPROC)proc(c, "glBindRenderbuffer");
    g->RenderbufferStorageMultisample =
        (PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC)proc(c, "glRenderbufferStorageMultisample");
    g->FramebufferRenderbuffer =
        (PFNGLFRAMEBUFFERRENDERBUFFERPROC)proc(c, "glFramebufferRenderbuffer");
    g->CheckFramebufferStatus =
        (PFNGLCHECKFRAMEBUFFERSTATUSPROC)proc(c, "glCheckFramebufferStatus");
    g->BlitFramebuffer = (PFNGLBLITFRAMEBUFFERPROC)proc(c, "glBlitFramebuffer");
    return g->GenFramebuffers && g->DeleteFramebuffers && g->BindFramebuffer &&
           g->GenRenderbuffers && g->DeleteRenderbuffers && g->BindRenderbuffer &&
           g->RenderbufferStorageMultisample && g->FramebufferRenderbuffer &&
           g->CheckFramebufferStatus && g->BlitFramebuffer ? 0 : -1;
}

/* Triangles with a colour per vertex, drawn with one call: llvmpipe's cost
 * per draw call is far above its cost per triangle. */
typedef struct Batch {
    float *v;
    unsigned char *c;
    size_t n, cap;
    int oom;
    unsigned char alpha;   /* of the vertices added now; 0 means opaque */
} Batch;

static void b_vertex(Batch *B, double x, double y, const unsigned char c[3])
{
    if (B->n == B->cap) {
        size_t cap = B->cap ? 2 * B->cap : 4096;
        float *v2 = realloc(B->v, cap * 2 * sizeof *v2);
        if (v2)
            B->v = v2;
        unsigned char *c2 = v2 ? realloc(B->c, cap * 4) : NULL;
        if (!c2) {
            B->oom = 1;
            return;
        }
        B->c = c2;
        B->cap = cap;
    }
    B->v[2 * B->n] = (float)x;
    B->v[2 * B->n + 1] = (float)y;
    memcpy(B->c + 4 * B->n, c, 3);
    B->c[4 * B->n + 3] = B->alpha ? B->alpha : 255;
    B->n++;
}

/* The quad p0 p1 p3 p2 (p0-p1 and p2-p3 opposite edges). */
static void b_quad(Batch *B, const double q[8], const unsigned char c[3])
{
    static const int idx[6] = { 0, 1, 2, 2, 1, 3 };
    for (int k = 0; k < 6; k++)
        b_vertex(B, q[2 * idx[k]], q[2 * idx[k] + 1], c);
}

static void b_rect(Batch *B, double x0, double y0, double x1, double y1, const unsigned char c[3])
{
    const double q[8] = { x0, y0, x1, y0, x0, y1, x1, y1 };
    b_quad(B, q, c);
}

static void b_outline(Batch *B, RRect r, const unsigned char c[3])
{
    b_rect(B, r.x0, r.y0, r.x1, r.y0 + 1, c);
    b_rect(B, r.x0, r.y1 - 1, r.x1, r.y1, c);
    b_rect(B, r.x0, r.y0 + 1, r.x0 + 1, r.y1 - 1, c);
    b_rect(B, r.x1 - 1, r.y0 + 1, r.x1, r.y1 - 1, c);
}

static void b_disc(Batch *B, double x, double y, double r, const unsigned char c[3])
{
    for (int k = 0; k < 16; k++) {
        double a0 = 2 * M_PI * k / 16, a1 = 2 * M_PI * (k + 1) / 16;
        b_vertex(B, x, y, c);
        b_vertex(B, x + r * cos(a0), y + r * sin(a0), c);
        b_vertex(B, x + r * cos(a1), y + r * sin(a1), c);
    }
}

/* A segment h px either side of its centre line, with square caps.
 * Traces are quads, not GL lines: llvmpipe's multisampled wide lines lose
 * coverage on the sub-pixel segments a dense trace is made of, and quads
 * look the same on every GL. */
static void b_segment(Batch *B, double x0, double y0, double x1, double y1, double h,
                      const unsigned char c[3])
{
    double dx = x1 - x0, dy = y1 - y0, len = hypot(dx, dy);
    double ux = len > 1e-9 ? dx / len : 1, uy = len > 1e-9 ? dy / len : 0;
    double ax = x0 - ux * h, ay = y0 - uy * h, bx = x1 + ux * h, by = y1 + uy * h;
    double nx = -uy * h, ny = ux * h;
    const double q[8] = { ax + nx, ay + ny, ax - nx, ay - ny, bx + nx, by + ny, bx - nx, by - ny };
    b_quad(B, q, c);
}

/* The strips of P, w px wide; a lone sample is a w x w dot. */
static void b_poly(Batch *B, const Poly *P, const unsigned char c[3], double w)
{
    for (int s = 0; s < P->ns; s++) {
        const float *v = P->v + 2 * P->start[s];
        int n = P->count[s];
        if (n == 1)
            b_segment(B, v[0], v[1], v[0], v[1], w / 2, c);
        for (int k = 0; k + 1 < n; k++)
            b_segment(B, v[2 * k], v[2 * k + 1], v[2 * k + 2], v[2 * k + 3], w / 2, c);
    }
}

/* The same, dashed: the pattern runs on along each strip; segments inside
 * one pixel column (dense data) stay solid, so no extreme is dashed away. */
static void b_dashed(Batch *B, const Poly *P, const float pat[4], const unsigned char c[3],
                     double w)
{
    for (int s = 0; s < P->ns; s++) {
        const float *v = P->v + 2 * P->start[s];
        const unsigned char *in_col = P->in_col + P->start[s];
        int n = P->count[s], seg = 0;
        double left = pat[0];                 /* of the current dash or gap */
        for (int k = 0; k + 1 < n; k++) {
            double x0 = v[2 * k], y0 = v[2 * k + 1], x1 = v[2 * k + 2], y1 = v[2 * k + 3];
            if (in_col[k + 1]) {
                b_segment(B, x0, y0, x1, y1, w / 2, c);
                continue;
            }
            double len = hypot(x1 - x0, y1 - y0), done = 0;
            while (done < len) {
                double step = fmin(left, len - done);
                if (seg % 2 == 0) {
                    double u0 = done / len, u1 = (done + step) / len;
                    b_segment(B, x0 + u0 * (x1 - x0), y0 + u0 * (y1 - y0),
                              x0 + u1 * (x1 - x0), y0 + u1 * (y1 - y0), w / 2, c);
                }
                done += step;
                left -= step;
                if (left <= 1e-6) {
                    seg = (seg + 1) % 4;
                    left = pat[seg];
                }
            }
        }
    }
}

/* A short line sample of a series' style, for legends and cursor boxes. */
static void b_swatch(Batch *B, double x0, double x1, double y, int set, const unsigned char c[3])
{
    Poly P = { 0 };
    if (poly_add(&P, x0, y, 1, 0) != 0 || poly_add(&P, x1, y, 0, 0) != 0)
        B->oom = 1;
    else if (set > 0)
        b_dashed(B, &P, DASH[(set - 1) % NDASH], c, W_HELD);
    else
        b_poly(B, &P, c, W_CURRENT);
    poly_free(&P);
}

static void b_draw(const Batch *B)
{
    if (B->n == 0)
        return;
    glVertexPointer(2, GL_FLOAT, 0, B->v);
    glColorPointer(4, GL_UNSIGNED_BYTE, 0, B->c);
    glDrawArrays(GL_TRIANGLES, 0, (GLsizei)B->n);
}

static void b_free(Batch *B)
{
    free(B->v);
    free(B->c);
    memset(B, 0, sizeof *B);
}

typedef struct Scene {
    const RScope *sc;
    const RStyle *st;          /* NULL: a scope's */
    const RLayout *L;
    Poly *poly;                /* per series, all plots in order */
    int *first;                /* per plot: index of its first series in poly */
    Deco *deco;
} Scene;

/* Grid under the traces; each plot's traces clipped to its area; cursors,
 * boxes, frames and ticks over them.  Only the boxes' backgrounds blend.
 * 0, or -1 when out of memory. */
static int gl_scene(const Scene *S)
{
    const RScope *sc = S->sc;
    const RLayout *L = S->L;
    int H = L->height;
    glViewport(0, 0, L->width, H);
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(0, L->width, H, 0, -1, 1);       /* pixels, y down */
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_COLOR_ARRAY);
    glClearColor(1, 1, 1, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    Batch B = { 0 };
    for (int p = 0; p < L->n_plots; p++) {
        const RBox *b = &L->box[p];
        const RRect a = b->area;
        for (int k = 0; k < L->xt.n; k++) {
            int x = (int)floor(rnd_x(L, L->xt.v[k]));
            if (x > a.x0 && x < a.x1 - 1)
                b_rect(&B, x, a.y0, x + 1, a.y1, C_GRID);
        }
        for (int k = 0; k < b->yt.n; k++) {
            int y = (int)floor(rnd_y(L, p, b->yt.v[k]));
            if (y > a.y0 && y < a.y1 - 1)
                b_rect(&B, a.x0, y, a.x1, y + 1, C_GRID);
        }
    }
    b_draw(&B);
    int oom = B.oom;
    glEnable(GL_SCISSOR_TEST);
    for (int p = 0; p < L->n_plots; p++) {
        const RRect a = L->box[p].area;
        const RPlot *pl = &sc->plots[p];
        B.n = 0;
        /* held runs first, the current run on top */
        for (int pass = 0; pass < 2; pass++)
            for (int k = 0; k < pl->n; k++) {
                const RSeries *s = &pl->s[k];
                if ((pass == 0) != (s->set > 0))
                    continue;
                unsigned char c[3];
                int dashed;
                rnd_series_rgb(pl, k, c, &dashed);
                const Poly *P = &S->poly[S->first[p] + k];
                int marks = S->st ? S->st->marks : 0;
                if (marks == 2)
                    ;                             /* dots only */
                else if (dashed)
                    b_dashed(&B, P, DASH[(s->set - 1) % NDASH], c, W_HELD);
                else
                    b_poly(&B, P, c, W_CURRENT);
                for (size_t i = 0; marks && i < s->n; i++)
                    if (isfinite(s->y[i]) && s->t[i] >= L->t0 && s->t[i] <= L->t1)
                        b_disc(&B, rnd_x(L, s->t[i]), rnd_y(L, p, s->y[i]), R_MARK, c);
            }
        glScissor(a.x0, H - a.y1, a.x1 - a.x0, a.y1 - a.y0);
        b_draw(&B);
        oom |= B.oom;
    }
    glDisable(GL_SCISSOR_TEST);
    B.n = 0;
    for (int p = 0; p < L->n_plots; p++) {
        const RBox *b = &L->box[p];
        const RRect a = b->area;
        const RPlot *pl = &sc->plots[p];
        const Deco *d = &S->deco[p];
        /* cursors and their points on every trace */
        for (int q = 0; q < sc->n_cursors; q++) {
            double xc = rnd_x(L, sc->cursor[q]);
            if (xc < a.x0 || xc > a.x1)
                continue;
            int x = (int)floor(xc);
            b_rect(&B, x, a.y0, x + 1, a.y1, C_CURSOR);
            for (int k = 0; k < pl->n; k++) {
                double v = value_at(&pl->s[k], sc->cursor[q]);
                if (!isfinite(v) || v < b->ymin || v > b->ymax)
                    continue;
                unsigned char c[3];
                rnd_series_rgb(pl, k, c, NULL);
                b_disc(&B, x + 0.5, rnd_y(L, p, v), 4, C_WHITE);
                b_disc(&B, x + 0.5, rnd_y(L, p, v), 3, c);
            }
        }
        if (b->legend.x1 > b->legend.x0) {
            B.alpha = BOX_ALPHA;
            b_rect(&B, b->legend.x0, b->legend.y0, b->legend.x1, b->legend.y1, C_WHITE);
            B.alpha = 0;
            b_outline(&B, b->legend, C_BOXLINE);
            for (int k = 0; k < d->legend_rows; k++) {
                if (k == d->legend_rows - 1 && d->legend_rows < pl->n)
                    break;                              /* the "... more" row */
                unsigned char c[3];
                rnd_series_rgb(pl, k, c, NULL);
                double y = b->legend.y0 + 5 + k * ROW + ROW / 2.0;
                b_swatch(&B, b->legend.x0 + 9, b->legend.x0 + 31, y, pl->s[k].set, c);
            }
        }
        if (b->cursors.x1 > b->cursors.x0) {
            B.alpha = BOX_ALPHA;
            b_rect(&B, b->cursors.x0, b->cursors.y0, b->cursors.x1, b->cursors.y1, C_WHITE);
            B.alpha = 0;
            b_outline(&B, b->cursors, C_BOXLINE);
            const int head = 1;                     /* the row of column titles */
            for (int k = 0; k < d->cur_rows; k++) {
                unsigned char c[3];
                rnd_series_rgb(pl, k, c, NULL);
                double y = b->cursors.y0 + 5 + (k + head) * ROW + ROW / 2.0;
                b_swatch(&B, b->cursors.x0 + 9, b->cursors.x0 + 23, y, pl->s[k].set, c);
            }
        }
        /* frame and ticks */
        b_outline(&B, (RRect){ a.x0 - 1, a.y0 - 1, a.x1 + 1, a.y1 + 1 }, C_FRAME);
        for (int k = 0; k < b->yt.n; k++) {
            int y = (int)floor(rnd_y(L, p, b->yt.v[k]));
            if (y >= a.y0 - 1 && y <= a.y1)
                b_rect(&B, a.x0 - 6, y, a.x0 - 1, y + 1, C_FRAME);
        }
        if (p == L->n_plots - 1)
            for (int k = 0; k < L->xt.n; k++) {
                int x = (int)floor(rnd_x(L, L->xt.v[k]));
                if (x >= a.x0 - 1 && x <= a.x1)
                    b_rect(&B, x, a.y1 + 1, x + 1, a.y1 + 6, C_FRAME);
            }
    }
    /* cursor tags above the top plot */
    for (int q = 0; q < sc->n_cursors; q++) {
        const RRect a = L->box[0].area;
        double xc = rnd_x(L, sc->cursor[q]);
        if (xc < a.x0 || xc > a.x1)
            continue;
        int x = (int)floor(xc);
        b_rect(&B, x - 8, a.y0 - 19, x + 9, a.y0 - 2, C_CURSOR);
        b_rect(&B, x, a.y0 - 2, x + 1, a.y0, C_CURSOR);
    }
    /* the boxes' backgrounds let the traces show through, should one lie
     * under them */
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    b_draw(&B);
    glDisable(GL_BLEND);
    oom |= B.oom;
    b_free(&B);
    return oom ? -1 : 0;
}

/* Draw the scene into im (RGB, top-down). */
static int gl_pass(const Scene *S, RImg *im, char *err, size_t errlen)
{
    int W = S->L->width, H = S->L->height;
    GlCtx *c = glctx_create(W, H, err, errlen);
    if (!c)
        return -1;
    GlFns g;
    int rc = -1;
    GLuint fb[2] = { 0, 0 }, rb[2] = { 0, 0 };
    unsigned char *rgba = NULL;
    if (load_fns(c, &g) != 0) {
        rnd_seterr(err, errlen, "OpenGL framebuffer objects are not available");
        goto done;
    }
    GLint max_rb = 0, max_samples = 0;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    if (W > max_rb || H > max_rb) {
        rnd_seterr(err, errlen, "a %dx%d picture exceeds OpenGL's limit of %d px", W, H, max_rb);
        goto done;
    }
    /* 4x multisampling, unless the picture is huge */
    int samples = max_samples < 4 ? max_samples : 4;
    if ((double)W * H > 16e6)
        samples = 0;
    /* fb[0] multisampled, drawn into; fb[1] its resolution, read back.
     * Without multisampling fb[1] is drawn into directly. */
    g.GenFramebuffers(2, fb);
    g.GenRenderbuffers(2, rb);
    for (int k = samples > 0 ? 0 : 1; k < 2; k++) {
        g.BindFramebuffer(GL_FRAMEBUFFER, fb[k]);
        g.BindRenderbuffer(GL_RENDERBUFFER, rb[k]);
        g.RenderbufferStorageMultisample(GL_RENDERBUFFER, k == 0 ? samples : 0, GL_RGBA8, W, H);
        g.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[k]);
        if (g.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            rnd_seterr(err, errlen, "cannot set up a %dx%d framebuffer (%d samples)", W, H,
                   k == 0 ? samples : 0);
            goto done;
        }
    }
    g.BindFramebuffer(GL_FRAMEBUFFER, fb[samples > 0 ? 0 : 1]);
    if (gl_scene(S) != 0) {
        rnd_seterr(err, errlen, "out of memory");
        goto done;
    }
    if (samples > 0) {
        g.BindFramebuffer(GL_READ_FRAMEBUFFER, fb[0]);
        g.BindFramebuffer(GL_DRAW_FRAMEBUFFER, fb[1]);
        g.BlitFramebuffer(0, 0, W, H, 0, 0, W, H, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    g.BindFramebuffer(GL_READ_FRAMEBUFFER, fb[1]);
    rgba = malloc((size_t)W * (size_t)H * 4);
    im->px = malloc((size_t)W * (size_t)H * 3);
    if (!rgba || !im->px) {
        rnd_seterr(err, errlen, "out of memory for a %dx%d picture", W, H);
        goto done;
    }
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    GLenum e = glGetError();
    if (e != GL_NO_ERROR) {
        rnd_seterr(err, errlen, "OpenGL error 0x%x while drawing", (unsigned)e);
        goto done;
    }
    /* GL rows are bottom-up */
    for (int r = 0; r < H; r++) {
        const unsigned char *src = rgba + (size_t)(H - 1 - r) * (size_t)W * 4;
        unsigned char *dst = im->px + (size_t)r * (size_t)W * 3;
        for (int x = 0; x < W; x++) {
            dst[3 * x] = src[4 * x];
            dst[3 * x + 1] = src[4 * x + 1];
            dst[3 * x + 2] = src[4 * x + 2];
        }
    }
    im->w = W;
    im->h = H;
    rc = 0;
done:
    if (fb[0] || fb[1]) {
        g.BindFramebuffer(GL_FRAMEBUFFER, 0);
        g.DeleteFramebuffers(2, fb);
        g.DeleteRenderbuffers(2, rb);
    }
    if (rc != 0) {
        free(im->px);
        im->px = NULL;
    }
    free(rgba);
    glctx_destroy(c);
    return rc;
}

/*---- Text ----*/

/* s shortened with an ellipsis to at most w px. */
void rnd_fit_text(RFont *f, int px, const char *s, int w, char *out, size_t n)
{
    snprintf(out, n, "%s", s);
    if (rf_width(f, px, out) <= w)
        return;
    size_t len = strlen(out);
    while (len > 0) {
        len--;
        while (len > 0 && ((unsigned char)out[len] & 0xC0) == 0x80)
            len--;                                   /* whole UTF-8 characters */
        char tmp[512];
        snprintf(tmp, sizeof tmp, "%.*s\u2026", (int)len, out);
        if (rf_width(f, px, tmp) <= w || len == 0) {
            snprintf(out, n, "%s", tmp);
            return;
        }
    }
}

static void text_pass(const Scene *S, RFont *f, RImg *im)
{
    const RScope *sc = S->sc;
    const RLayout *L = S->L;
    const RRect top = L->box[0].area, bot = L->box[L->n_plots - 1].area;
    int cx = (top.x0 + top.x1) / 2;
    char buf[512];
    if (sc->title) {
        rnd_fit_text(f, PX_TITLE, sc->title, L->width - 20, buf, sizeof buf);
        int w = rf_width(f, PX_TITLE, buf), base = 26;
        rf_draw(f, im, PX_TITLE, cx - w / 2, base, buf, C_TEXT, 0);
    }
    if (sc->n_cursors > 0) {
        char t1[40], t2[40], dt[40], inv[40];
        snprintf(t1, sizeof t1, "%.6g", sc->cursor[0]);
        if (sc->n_cursors == 2) {
            double d = sc->cursor[1] - sc->cursor[0];
            snprintf(t2, sizeof t2, "%.6g", sc->cursor[1]);
            snprintf(dt, sizeof dt, "%.6g", d);
            if (d != 0)
                snprintf(inv, sizeof inv, "%.6g", 1 / d);
            else
                snprintf(inv, sizeof inv, "\u2013");
            snprintf(buf, sizeof buf, "Cursor 1: t = %s s     Cursor 2: t = %s s     "
                     "\u0394t = %s s     1/\u0394t = %s Hz", t1, t2, dt, inv);
        } else {
            snprintf(buf, sizeof buf, "Cursor 1: t = %s s", t1);
        }
        int w = rf_width(f, PX_TICK, buf);
        rf_draw(f, im, PX_TICK, cx - w / 2, 46, buf, C_TEXT, 0);
        for (int q = 0; q < sc->n_cursors; q++) {
            double xc = rnd_x(L, sc->cursor[q]);
            if (xc < top.x0 || xc > top.x1)
                continue;
            const char *tag = q == 0 ? "1" : "2";
            int tw = rf_width(f, PX_TICK - 1, tag);
            rf_draw(f, im, PX_TICK - 1, (int)floor(xc) + 1 - tw / 2, top.y0 - 6, tag, C_WHITE, 0);
        }
    }
    int asc_t = rf_ascent(f, PX_TICK);
    int digit_mid = (asc_t * 7) / 20;          /* half a digit's height, about */
    for (int p = 0; p < L->n_plots; p++) {
        const RBox *b = &L->box[p];
        const RPlot *pl = &sc->plots[p];
        for (int k = 0; k < b->yt.n; k++) {
            int y = (int)floor(rnd_y(L, p, b->yt.v[k]));
            if (y < b->area.y0 - 1 || y > b->area.y1)
                continue;
            rnd_tick_text(&b->yt, b->yt.v[k], buf, sizeof buf);
            int w = rf_width(f, PX_TICK, buf);
            rf_draw(f, im, PX_TICK, b->area.x0 - 9 - w, y + digit_mid + 1, buf, C_TEXT, 0);
        }
        if (pl->ylabel && *pl->ylabel) {
            int h = b->area.y1 - b->area.y0;
            rnd_fit_text(f, PX_LABEL, pl->ylabel, h, buf, sizeof buf);
            int w = rf_width(f, PX_LABEL, buf);
            rf_draw(f, im, PX_LABEL, 12 + rf_ascent(f, PX_LABEL),
                    (b->area.y0 + b->area.y1) / 2 + w / 2,
                    buf, C_TEXT, 1);
        }
        const Deco *d = &S->deco[p];
        if (b->legend.x1 > b->legend.x0) {
            for (int k = 0; k < d->legend_rows; k++) {
                int base = b->legend.y0 + 5 + k * ROW + ROW / 2 + digit_mid + 1;
                if (k == d->legend_rows - 1 && d->legend_rows < pl->n)
                    snprintf(buf, sizeof buf, "\u2026 %d more", pl->n - k);
                else
                    snprintf(buf, sizeof buf, "%s", pl->s[k].name ? pl->s[k].name : "");
                rf_draw(f, im, PX_BOX, b->legend.x0 + 38, base, buf, C_TEXT, 0);
            }
        }
        if (b->cursors.x1 > b->cursors.x0) {
            const int head = 1, ncol = sc->n_cursors == 2 ? 3 : 1;
            int x_name = b->cursors.x0 + 30;
            int x_val = x_name + (d->show_names ? d->name_w + 12 : 0);
            static const char *const hd[3] = { "Cursor 1", "Cursor 2", "\u0394" };
            for (int c = 0; c < ncol; c++) {
                int w = rf_width(f, PX_BOX, hd[c]);
                rf_draw(f, im, PX_BOX, x_val + (c + 1) * d->val_w + c * 12 - w,
                        b->cursors.y0 + 5 + ROW / 2 + digit_mid + 1, hd[c], C_TEXT, 0);
            }
            for (int k = 0; k < d->cur_rows; k++) {
                int base = b->cursors.y0 + 5 + (k + head) * ROW + ROW / 2 + digit_mid + 1;
                if (d->show_names)
                    rf_draw(f, im, PX_BOX, x_name, base, pl->s[k].name ? pl->s[k].name : "",
                            C_TEXT, 0);
                for (int c = 0; c < ncol; c++) {
                    int w = rf_width(f, PX_BOX, d->val[k][c]);
                    rf_draw(f, im, PX_BOX, x_val + (c + 1) * d->val_w + c * 12 - w, base,
                            d->val[k][c], C_TEXT, 0);
                }
            }
        }
    }
    int base_x = bot.y1 + 7 + asc_t;
    for (int k = 0; k < L->xt.n; k++) {
        double x = rnd_x(L, L->xt.v[k]);
        if (x < bot.x0 - 1 || x > bot.x1 + 1)
            continue;
        rnd_tick_text(&L->xt, L->xt.v[k], buf, sizeof buf);
        int w = rf_width(f, PX_TICK, buf);
        rf_draw(f, im, PX_TICK, (int)floor(x) - w / 2 + 1, base_x, buf, C_TEXT, 0);
    }
    const char *xl = S->st && S->st->xlabel ? S->st->xlabel : "Time [s]";
    int w = rf_width(f, PX_LABEL, xl);
    rf_draw(f, im, PX_LABEL, (bot.x0 + bot.x1) / 2 - w / 2, L->height - 10, xl, C_TEXT, 0);
}

/*---- The whole picture ----*/

/* Legend and cursor box sizes and places, from the traces' occupancy.  A
 * legend goes where it covers no trace; when every place inside its plot
 * is taken, beside the plot if `beside` (the layout kept room right of the
 * plots), else at the least covered place.  *need (may be NULL) gets the
 * width a legend beside its plot would take, 0 when none needs to. */
enum { BESIDE_GAP = 10 };

static int decorate(const Scene *S, RFont *f, RLayout *L, int beside, int *need)
{
    if (need)
        *need = 0;
    const RScope *sc = S->sc;
    for (int p = 0; p < L->n_plots; p++) {
        const RPlot *pl = &sc->plots[p];
        RBox *b = &L->box[p];
        Deco *d = &S->deco[p];
        RRect a = b->area;
        int aw = a.x1 - a.x0, ah = a.y1 - a.y0;
        Occ o = { NULL, (aw + CELL - 1) / CELL, (ah + CELL - 1) / CELL, a.x0, a.y0 };
        o.c = calloc((size_t)o.gw * (size_t)o.gh, 1);
        if (!o.c)
            return -1;
        for (int k = 0; k < pl->n; k++)
            occ_mark(&o, &S->poly[S->first[p] + k]);
        int max_rows = (ah - 14 - 8) / ROW;
        RRect none = { 0, 0, 0, 0 };
        if (pl->n > 1 && max_rows >= 1) {
            d->legend_rows = pl->n <= max_rows ? pl->n : max_rows;
            int tw = 0;
            for (int k = 0; k < d->legend_rows; k++) {
                int w = rf_width(f, PX_BOX, pl->s[k].name ? pl->s[k].name : "");
                tw = w > tw ? w : tw;
            }
            int w = 38 + tw + 10, h = 5 + d->legend_rows * ROW + 4;
            static const int pref[4] = { 0, 1, 2, 3 };
            long busy = 1;
            if (w <= aw - 14)
                b->legend = place(&o, a, w, h, pref, none, &busy);
            if (busy && beside && a.x1 + BESIDE_GAP + w <= L->width) {
                b->legend = (RRect){ a.x1 + BESIDE_GAP, a.y0, a.x1 + BESIDE_GAP + w, a.y0 + h };
            } else if (busy && need && BESIDE_GAP + w > *need) {
                *need = BESIDE_GAP + w;
            }
            if (b->legend.x1 == 0)
                d->legend_rows = 0;
        }
        if (sc->n_cursors > 0 && pl->n > 0) {
            const int head = 1, two = sc->n_cursors == 2, ncol = two ? 3 : 1;
            d->val = calloc((size_t)pl->n, sizeof *d->val);
            if (!d->val) {
                free(o.c);
                return -1;
            }
            d->cur_rows = pl->n + head <= max_rows ? pl->n : max_rows - head;
            d->show_names = pl->n > 1;
            d->val_w = rf_width(f, PX_BOX, "Cursor 2");
            for (int k = 0; k < d->cur_rows; k++) {
                double v1 = value_at(&pl->s[k], sc->cursor[0]);
                value_text(v1, d->val[k][0], sizeof d->val[k][0]);
                if (two) {
                    double v2 = value_at(&pl->s[k], sc->cursor[1]);
                    value_text(v2, d->val[k][1], sizeof d->val[k][1]);
                    value_text(v2 - v1, d->val[k][2], sizeof d->val[k][2]);
                }
                for (int c = 0; c < ncol; c++) {
                    int w = rf_width(f, PX_BOX, d->val[k][c]);
                    d->val_w = w > d->val_w ? w : d->val_w;
                }
                if (d->show_names) {
                    int w = rf_width(f, PX_BOX, pl->s[k].name ? pl->s[k].name : "");
                    d->name_w = w > d->name_w ? w : d->name_w;
                }
            }
            int w = 30 + (d->show_names ? d->name_w + 12 : 0) + ncol * d->val_w +
                    (ncol - 1) * 12 + 10;
            int h = 5 + (d->cur_rows + head) * ROW + 4;
            if (d->cur_rows >= 1 && w <= aw - 14) {
                static const int pref[4] = { 1, 0, 3, 2 };
                b->cursors = place(&o, a, w, h, pref, b->legend, NULL);
                if (b->cursors.x1 == 0)
                    d->cur_rows = 0;
            } else {
                d->cur_rows = 0;
            }
        }
        free(o.c);
    }
    return 0;
}

int rnd_draw(const RScope *sc, RImg *im, RLayout *Lout, char *err, size_t errlen)
{
    return rnd_draw_styled(sc, NULL, im, Lout, err, errlen);
}

int rnd_draw_styled(const RScope *sc, const RStyle *st, RImg *im, RLayout *Lout, char *err,
                    size_t errlen)
{
    memset(im, 0, sizeof *im);
    RFont *f = rf_open(err, errlen);
    if (!f)
        return -1;
    RLayout L;
    memset(&L, 0, sizeof L);
    Scene S = { sc, st, &L, NULL, NULL, NULL };
    int rc = -1, n_ser = 0;
    S.first = calloc((size_t)sc->n_plots + 1, sizeof *S.first);
    S.deco = calloc((size_t)sc->n_plots + 1, sizeof *S.deco);
    for (int p = 0; S.first && p < sc->n_plots; p++) {
        S.first[p] = n_ser;
        n_ser += sc->plots[p].n;
    }
    S.poly = calloc((size_t)n_ser + 1, sizeof *S.poly);
    if (!S.first || !S.deco || !S.poly) {
        rnd_seterr(err, errlen, "out of memory");
        goto done;
    }
    /* a second pass when a legend finds no free place: the plots narrower,
     * that legend beside its plot */
    int need = 0;
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) {
            rnd_layout_free(&L);
            for (int k = 0; k < n_ser; k++)
                poly_free(&S.poly[k]);
            for (int p = 0; p < sc->n_plots; p++) {
                free(S.deco[p].val);
                memset(&S.deco[p], 0, sizeof S.deco[p]);
            }
        }
        if (layout(sc, st, f, &L, need, err, errlen) != 0)
            goto done;
        for (int p = 0; p < sc->n_plots; p++)
            for (int k = 0; k < sc->plots[p].n; k++)
                if (trace_poly(&S.poly[S.first[p] + k], &sc->plots[p].s[k], &L, p) != 0) {
                    rnd_seterr(err, errlen, "out of memory");
                    goto done;
                }
        if (decorate(&S, f, &L, pass == 1, pass == 0 ? &need : NULL) != 0) {
            rnd_seterr(err, errlen, "out of memory");
            goto done;
        }
        int pw = L.box[0].area.x1 - L.box[0].area.x0;
        if (need == 0 || pw - need < MIN_PLOT_W)
            break;
    }
    if (gl_pass(&S, im, err, errlen) != 0)
        goto done;
    text_pass(&S, f, im);
    /* the title's box, for tests: where its text was put */
    if (sc->title) {
        char buf[512];
        rnd_fit_text(f, PX_TITLE, sc->title, L.width - 20, buf, sizeof buf);
        int w = rf_width(f, PX_TITLE, buf), cx = (L.box[0].area.x0 + L.box[0].area.x1) / 2;
        L.title = (RRect){ cx - w / 2, 26 - rf_ascent(f, PX_TITLE), cx - w / 2 + w,
                           26 + rf_descent(f, PX_TITLE) };
    }
    rc = 0;
done:
    for (int k = 0; S.poly && k < n_ser; k++)
        poly_free(&S.poly[k]);
    for (int p = 0; S.deco && p < sc->n_plots; p++)
        free(S.deco[p].val);
    free(S.poly);
    free(S.first);
    free(S.deco);
    if (rc == 0 && Lout)
        *Lout = L;
    else
        rnd_layout_free(&L);
    rf_close(f);
    return rc;
}

__attribute__((visibility("default")))
int rnd_plot_png(const RScope *sc, const RStyle *st, const char *path, char *err, size_t errlen)
{
    RImg im;
    char msg[512];
    if (rnd_draw_styled(sc, st, &im, NULL, msg, sizeof msg) != 0) {
        snprintf(err, errlen, "%s: %s", path, msg);
        return -1;
    }
    int rc = rnd_png_write(path, &im, err, errlen);
    free(im.px);
    return rc;
}

__attribute__((visibility("default")))
int rnd_scope_png(const RScope *sc, const char *path, char *err, size_t errlen)
{
    return rnd_plot_png(sc, NULL, path, err, errlen);
}
