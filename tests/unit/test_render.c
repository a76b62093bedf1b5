/* test_render.c: scope pictures checked pixel by pixel against the layout
 * the renderer reports (render/rnd_int.h): size, background, grid, frame,
 * traces where their values say (a sine's crest, a jump, a one-sample spike
 * in 10^6 points), text where the labels go, legends and held runs in their
 * own colours, cursors, zoom, axis ranges, tick texts, errors, and equal
 * files for equal input.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <stdlib.h>
#include <unistd.h>

#include <png.h>

#include "output.h"
#include "render.h"
#include "rnd_int.h"

static const unsigned char WHITE[3] = { 255, 255, 255 };

static const unsigned char *px(const RImg *im, int x, int y)
{
    static const unsigned char none[3] = { 0, 0, 0 };
    if (x < 0 || y < 0 || x >= im->w || y >= im->h)
        return none;
    return im->px + ((size_t)y * (size_t)im->w + (size_t)x) * 3;
}

static int dist(const unsigned char *a, const unsigned char *b)
{
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) + abs(a[2] - b[2]);
}

/* Covered by colour c for the most part (on the line, not its soft edge). */
static int is(const RImg *im, int x, int y, const unsigned char c[3])
{
    return dist(px(im, x, y), c) < 140;
}

static int is_dark(const RImg *im, int x, int y)
{
    const unsigned char *p = px(im, x, y);
    return p[0] < 110 && p[1] < 110 && p[2] < 110;
}

static int dark_in(const RImg *im, RRect r)
{
    int n = 0;
    for (int y = r.y0; y < r.y1; y++)
        for (int x = r.x0; x < r.x1; x++)
            n += is_dark(im, x, y);
    return n;
}

static int colour_in(const RImg *im, RRect r, const unsigned char c[3])
{
    int n = 0;
    for (int y = r.y0; y < r.y1; y++)
        for (int x = r.x0; x < r.x1; x++)
            n += is(im, x, y, c);
    return n;
}

/* First row from the top (dir = 1) or bottom (dir = -1) of plot p's area
 * where column x shows colour c; -1 if none. */
static int edge_row(const RImg *im, const RLayout *L, int p, int x, const unsigned char c[3],
                    int dir)
{
    const RRect a = L->box[p].area;
    for (int k = 0; k < a.y1 - a.y0; k++) {
        int y = dir > 0 ? a.y0 + k : a.y1 - 1 - k;
        if (is(im, x, y, c))
            return y;
    }
    return -1;
}

static double *sine(size_t n, double t1, double amp, double f, double **tt)
{
    double *t = malloc(n * sizeof *t), *y = malloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++) {
        t[i] = t1 * (double)i / (double)(n - 1);
        y[i] = amp * sin(2 * M_PI * f * t[i]);
    }
    *tt = t;
    return y;
}

static void test_sine(void)
{
    double *t, *y = sine(2001, 2, 2, 1, &t);
    RSeries s = { "y", 0, 0, t, y, 2001 };
    RPlot p = { "Speed [rad/s]", NAN, NAN, 1, &s };
    RScope sc = { "Scope \u2014 test", 1, &p, 0, 0, NAN, NAN, 0, { 0, 0 } };
    RImg im;
    RLayout L;
    char err[256] = "";
    CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
    if (!im.px) {
        fprintf(stderr, "render failed: %s\n", err);
        return;
    }
    CHECK(im.w == 1200 && im.h == 340);
    CHECK(L.width == 1200 && L.height == 340 && L.n_plots == 1);
    /* range with a 5 % margin, time from the data */
    CHECK_NEAR(L.box[0].ymin, -2.2, 1e-12);
    CHECK_NEAR(L.box[0].ymax, 2.2, 1e-12);
    CHECK_NEAR(L.t0, 0, 0);
    CHECK_NEAR(L.t1, 2, 0);
    RRect a = L.box[0].area;
    CHECK_NEAR(rnd_x(&L, 0), a.x0, 1e-9);
    CHECK_NEAR(rnd_x(&L, 2), a.x1, 1e-9);
    /* background */
    CHECK(dist(px(&im, 2, 2), WHITE) == 0);
    CHECK(dist(px(&im, im.w - 3, im.h - 3), WHITE) == 0);
    /* the crests and troughs of the sine, within 2 px of their rows */
    unsigned char c[3];
    int dashed = 1;
    rnd_series_rgb(&p, 0, c, &dashed);
    CHECK(dashed == 0);
    for (int k = 0; k < 2; k++) {
        int x = (int)floor(rnd_x(&L, 0.25 + k));
        int top = edge_row(&im, &L, 0, x, c, 1);
        CHECK(top >= 0 && fabs(top - rnd_y(&L, 0, 2)) <= 2);
        x = (int)floor(rnd_x(&L, 0.75 + k));
        int bot = edge_row(&im, &L, 0, x, c, -1);
        CHECK(bot >= 0 && fabs(bot - rnd_y(&L, 0, -2)) <= 2);
    }
    /* where the trace is not: white (or grid), at the crest's column far below */
    int xc = (int)floor(rnd_x(&L, 0.25));
    CHECK(!is(&im, xc, (int)rnd_y(&L, 0, -1.5), c));
    /* grid lines at the inner ticks, light grey, above the crest */
    static const unsigned char GRID[3] = { 0xe4, 0xe4, 0xe4 };
    int grid_ok = 0, grid_n = 0;
    for (int k = 0; k < L.xt.n; k++) {
        int x = (int)floor(rnd_x(&L, L.xt.v[k]));
        if (x <= a.x0 || x >= a.x1 - 1)
            continue;
        grid_n++;
        grid_ok += dist(px(&im, x, a.y0 + 3), GRID) == 0 &&
                   dist(px(&im, x + 3, a.y0 + 3), WHITE) == 0;
    }
    CHECK(grid_n >= 5 && grid_ok == grid_n);
    /* 1-2-5 ticks: 0, 0.2, ... 2 on the time axis; -2 .. 2 by 1 */
    CHECK_NEAR(L.xt.step, 0.2, 1e-12);
    CHECK(L.xt.n == 11);
    CHECK_NEAR(L.box[0].yt.step, 1, 1e-12);
    char buf[32];
    rnd_tick_text(&L.xt, L.xt.v[3], buf, sizeof buf);
    CHECK_STR(buf, "0.6");
    rnd_tick_text(&L.box[0].yt, L.box[0].yt.v[0], buf, sizeof buf);
    CHECK_STR(buf, "-2");
    /* frame */
    static const unsigned char FRAME[3] = { 0x70, 0x70, 0x70 };
    CHECK(dist(px(&im, a.x0 - 1, (a.y0 + a.y1) / 2), FRAME) == 0);
    CHECK(dist(px(&im, (a.x0 + a.x1) / 2, a.y1), FRAME) == 0);
    /* text: the title, the y tick labels left of their rows, the y label, the
     * time axis label; none where no text goes */
    CHECK(L.title.x1 - L.title.x0 > 60);
    CHECK(abs((L.title.x0 + L.title.x1) / 2 - (a.x0 + a.x1) / 2) <= 1);
    CHECK(dark_in(&im, L.title) > 40);
    for (int k = 0; k < L.box[0].yt.n; k++) {
        int row = (int)floor(rnd_y(&L, 0, L.box[0].yt.v[k]));
        CHECK(dark_in(&im, (RRect){ a.x0 - 40, row - 7, a.x0 - 8, row + 7 }) > 5);
    }
    CHECK(dark_in(&im, (RRect){ 8, a.y0 + 20, 34, a.y1 - 20 }) > 60);     /* rotated label */
    CHECK(dark_in(&im, (RRect){ (a.x0 + a.x1) / 2 - 40, im.h - 25, (a.x0 + a.x1) / 2 + 40,
                                im.h - 5 }) > 40);                         /* Time [s] */
    CHECK(dark_in(&im, (RRect){ a.x0 + 200, 4, a.x0 + 300, 34 }) == 0);     /* beside the title */
    CHECK(L.box[0].legend.x1 == 0);             /* one trace: no legend */
    free(im.px);
    rnd_layout_free(&L);
    free(t);
    free(y);
}

static void test_held_and_legend(void)
{
    double *t, *y = sine(1001, 1, 1, 2, &t);
    double *yh = malloc(1001 * sizeof *yh);
    for (int i = 0; i < 1001; i++)
        yh[i] = 0.5 * y[i] - 2;
    RSeries s[2] = { { "current", 0, 0, t, y, 1001 }, { "Run 1", 1, 0, t, yh, 1001 } };
    RPlot p = { "Torque [Nm]", NAN, NAN, 2, s };
    RScope sc = { "Scope", 1, &p, 900, 400, NAN, NAN, 0, { 0, 0 } };
    RImg im;
    RLayout L;
    char err[256] = "";
    CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
    if (!im.px)
        return;
    CHECK(im.w == 900 && im.h == 400);
    unsigned char cc[3], ch[3];
    int dc, dh;
    rnd_series_rgb(&p, 0, cc, &dc);
    rnd_series_rgb(&p, 1, ch, &dh);
    CHECK(dc == 0 && dh == 1);
    CHECK(dist(cc, ch) > 150);                  /* its own colour */
    RRect lg = L.box[0].legend, a = L.box[0].area;
    CHECK(lg.x1 > lg.x0 && lg.y1 > lg.y0);
    CHECK(lg.x0 >= a.x0 && lg.x1 <= a.x1 && lg.y0 >= a.y0 && lg.y1 <= a.y1);
    /* swatches of both styles and the two names in the legend */
    CHECK(colour_in(&im, lg, ch) >= 6);
    CHECK(colour_in(&im, lg, cc) >= 15);
    CHECK(dark_in(&im, lg) > 40);
    /* the held trace where its values say: crest of 0.5 sin - 2 at t = 0.125 */
    int x = (int)floor(rnd_x(&L, 0.125));
    int found = 0;
    for (int dx = -6; dx <= 6 && !found; dx++) {      /* dashed: look along the crest */
        int r = edge_row(&im, &L, 0, x + dx, ch, 1);
        found = r >= 0 && fabs(r - rnd_y(&L, 0, -1.5)) <= 2;
    }
    CHECK(found);
    /* the legend sits where the traces are not (they fill the middle) */
    CHECK(colour_in(&im, (RRect){ lg.x0 + 40, lg.y0 + 2, lg.x1 - 2, lg.y1 - 2 }, cc) == 0);
    free(im.px);
    rnd_layout_free(&L);
    free(t);
    free(y);
    free(yh);
}

static void test_jump_spike_and_gaps(void)
{
    /* a step at t = 1: two samples at equal time, drawn as a vertical line */
    double ts[] = { 0, 1, 1, 2 }, ys[] = { 0, 0, 1, 1 };
    /* 10^6 points of small noise with one sample at 1: the spike survives */
    size_t n = 1000000;
    double *t = malloc(n * sizeof *t), *y = malloc(n * sizeof *y);
    unsigned long long r = 12345;
    for (size_t i = 0; i < n; i++) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        t[i] = 2.0 * (double)i / (double)(n - 1);
        y[i] = 0.02 * ((double)(r >> 11) * 0x1p-53 - 0.5);
    }
    y[n / 3] = 1;
    /* a gap of NaN between 1.2 and 1.4 */
    double tg[] = { 0, 0.6, 1.2, 1.3, 1.4, 2 }, yg[] = { 0.5, 0.5, 0.5, NAN, 0.5, 0.5 };
    RSeries s0 = { "step", 0, 0, ts, ys, 4 }, s1 = { "noise", 0, 0, t, y, n },
            s2 = { "gap", 0, 0, tg, yg, 6 };
    RPlot p[3] = { { "Step", NAN, NAN, 1, &s0 }, { "Noise", NAN, NAN, 1, &s1 },
                   { "Gap", 0, 1, 1, &s2 } };
    RScope sc = { "Scope", 3, p, 0, 0, NAN, NAN, 0, { 0, 0 } };
    RImg im;
    RLayout L;
    char err[256] = "";
    CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
    if (!im.px)
        return;
    CHECK(im.w == 1200 && im.h == 940);
    unsigned char c[3];
    rnd_series_rgb(&p[0], 0, c, NULL);
    int xj = (int)floor(rnd_x(&L, 1));
    int y_lo = (int)ceil(rnd_y(&L, 0, 1)), y_hi = (int)floor(rnd_y(&L, 0, 0));
    int gaps = 0;
    for (int yy = y_lo; yy <= y_hi; yy++)
        gaps += !(is(&im, xj, yy, c) || is(&im, xj - 1, yy, c) || is(&im, xj + 1, yy, c));
    CHECK(y_hi - y_lo > 100 && gaps == 0);
    /* the spike: one sample in 3000 per pixel column */
    int xs = (int)floor(rnd_x(&L, t[n / 3]));
    int top = -1;
    for (int dx = -1; dx <= 1; dx++) {
        int rr = edge_row(&im, &L, 1, xs + dx, c, 1);
        if (rr >= 0 && (top < 0 || rr < top))
            top = rr;
    }
    CHECK(top >= 0 && fabs(top - rnd_y(&L, 1, 1)) <= 2);
    /* data in [-0.01, 1]: 5 % of 1.01 above the spike */
    CHECK_NEAR(L.box[1].ymax, 1.0505, 1e-3);
    /* the gap: nothing drawn in its middle, the line on both sides */
    int yrow = (int)floor(rnd_y(&L, 2, 0.5));
    int xm = (int)floor(rnd_x(&L, 1.3));
    int hit_mid = 0, hit_side = 0;
    for (int dy = -2; dy <= 2; dy++) {
        hit_mid += is(&im, xm, yrow + dy, c);
        hit_side += is(&im, (int)floor(rnd_x(&L, 0.9)), yrow + dy, c);
    }
    CHECK(hit_mid == 0 && hit_side > 0);
    /* fixed range of the third plot */
    CHECK_NEAR(L.box[2].ymin, 0, 0);
    CHECK_NEAR(L.box[2].ymax, 1, 0);
    free(im.px);
    rnd_layout_free(&L);
    free(t);
    free(y);
}

static void test_cursors_zoom_ranges(void)
{
    double *t, *y = sine(401, 2, 1, 1, &t);
    double *yc = malloc(401 * sizeof *yc);
    for (int i = 0; i < 401; i++)
        yc[i] = 5;
    RSeries s[2] = { { "ia", 0, 0, t, y, 401 }, { "ib", 0, 1, t, yc, 401 } };
    RSeries sk = { "const", 0, 0, t, yc, 401 };
    RPlot p[2] = { { "Currents", NAN, NAN, 2, s }, { "Constant", NAN, NAN, 1, &sk } };
    RScope sc = { "Scope", 2, p, 1000, 0, 0.5, 1.5, 2, { 0.75, 1.25 } };
    RImg im;
    RLayout L;
    char err[256] = "";
    CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
    if (!im.px)
        return;
    CHECK(im.w == 1000 && im.h == 2 * 300 + 74);
    /* the zoom */
    CHECK_NEAR(L.t0, 0.5, 0);
    CHECK_NEAR(L.t1, 1.5, 0);
    /* a constant: a range of +-10 % around it */
    CHECK_NEAR(L.box[1].ymin, 4.5, 1e-12);
    CHECK_NEAR(L.box[1].ymax, 5.5, 1e-12);
    /* cursor lines through both plots, where no box covers them */
    static const unsigned char CUR[3] = { 0x30, 0x30, 0x30 };
    for (int q = 0; q < 2; q++) {
        int x = (int)floor(rnd_x(&L, sc.cursor[q]));
        for (int pl = 0; pl < 2; pl++) {
            RRect a = L.box[pl].area, b = L.box[pl].cursors, g = L.box[pl].legend;
            int on = 0, rows = 0;
            for (int yy = a.y0; yy < a.y1; yy++) {
                if ((x >= b.x0 && x < b.x1 && yy >= b.y0 && yy < b.y1) ||
                    (x >= g.x0 && x < g.x1 && yy >= g.y0 && yy < g.y1))
                    continue;
                rows++;
                on += dist(px(&im, x, yy), CUR) < 40;
            }
            CHECK(rows > 50 && on >= rows - 20);   /* two markers sit on it */
        }
        /* its tag above the top plot */
        CHECK(dist(px(&im, x - 6, L.box[0].area.y0 - 10), CUR) == 0);
    }
    /* the readings box of each plot, with text */
    for (int pl = 0; pl < 2; pl++) {
        RRect b = L.box[pl].cursors;
        CHECK(b.x1 > b.x0);
        CHECK(dark_in(&im, b) > 80);
    }
    /* the header line with the cursor times */
    CHECK(dark_in(&im, (RRect){ 300, 34, 700, 50 }) > 100);
    free(im.px);
    rnd_layout_free(&L);
    free(t);
    free(y);
    free(yc);
}

/* Zoomed far into a sparse trace: the segment keeps its slope. */
static void test_far_zoom(void)
{
    double t[] = { 0, 1e6 }, y[] = { 0, 1e6 };
    RSeries s = { "y", 0, 0, t, y, 2 };
    RPlot p = { "Line", NAN, NAN, 1, &s };
    RScope sc = { "zoom", 1, &p, 0, 0, 499999.5, 500000.5, 0, { 0, 0 } };
    RImg im;
    RLayout L;
    char err[256] = "";
    CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
    if (!im.px)
        return;
    unsigned char c[3];
    rnd_series_rgb(&p, 0, c, NULL);
    for (int k = 1; k < 8; k++) {
        double tk = 499999.5 + k / 8.0;
        int x = (int)floor(rnd_x(&L, tk));
        int top = edge_row(&im, &L, 0, x, c, 1);
        CHECK(top >= 0 && fabs(top - rnd_y(&L, 0, tk)) <= 2);
    }
    free(im.px);
    rnd_layout_free(&L);
}

/* One plot of one trace, drawn: 0, or -1 (reported) with no image.  *c gets
 * the trace's colour. */
static int draw_one(const char *label, const double *t, const double *y, size_t n,
                    double ymin, double ymax, RImg *im, RLayout *L, unsigned char c[3])
{
    RSeries s = { "trace", 0, 0, t, y, n };
    RPlot p = { label, ymin, ymax, 1, &s };
    RScope sc = { label, 1, &p, 0, 0, NAN, NAN, 0, { 0, 0 } };
    char err[256] = "";
    int rc = rnd_draw(&sc, im, L, err, sizeof err);
    CHECK(rc == 0);
    if (rc != 0)
        fprintf(stderr, "  render failed: %s\n", err);
    rnd_series_rgb(&p, 0, c, NULL);
    return rc;
}

/* Every two consecutive samples are joined (issue 9: between two dense
 * stretches, two samples 0.1 s apart were left unjoined, so a capacitor
 * voltage seemed to jump): every pixel column between them has ink on the
 * straight line between them. */
static void test_no_gaps(void)
{
    size_t n1 = 100000, n = 2 * n1;
    double *t = malloc(n * sizeof *t), *y = malloc(n * sizeof *y);
    for (size_t i = 0; i < n1; i++) {
        t[i] = 0.45 * (double)i / (double)(n1 - 1);
        t[n1 + i] = 0.55 + 0.45 * (double)i / (double)(n1 - 1);
        y[i] = 0.8 + 0.1 * sin(2 * M_PI * 3000 * t[i]);
        y[n1 + i] = -0.6 + 0.1 * sin(2 * M_PI * 3000 * t[n1 + i]);
    }
    y[n1 - 1] = 0.8;
    y[n1] = -0.6;
    RImg im;
    RLayout L;
    unsigned char c[3];
    if (draw_one("Voltage [V]", t, y, n, -1, 1, &im, &L, c) != 0)
        return;
    int x0 = (int)ceil(rnd_x(&L, 0.45)) + 1, x1 = (int)floor(rnd_x(&L, 0.55)) - 1, missing = 0;
    for (int x = x0; x <= x1; x++) {
        double tx = L.t0 + (x + 0.5 - L.box[0].area.x0) / (L.box[0].area.x1 - L.box[0].area.x0) *
                                (L.t1 - L.t0);
        double yv = 0.8 + (tx - 0.45) / 0.1 * (-1.4);
        int row = (int)floor(rnd_y(&L, 0, yv)), ink = 0;
        for (int dy = -2; dy <= 2; dy++)
            ink |= is(&im, x, row + dy, c);
        missing += !ink;
    }
    CHECK(x1 - x0 > 80);
    CHECK(missing == 0);
    if (missing)
        fprintf(stderr, "  %d of %d columns between the samples have no ink\n", missing,
                x1 - x0 + 1);
    free(im.px);
    rnd_layout_free(&L);
    free(t);
    free(y);
}

/* A steep edge at full scale is a straight antialiased line, not a stair of
 * vertical bars: along it, the ink's centre in each row moves with the row
 * as a line does (a stair holds it for several rows, then jumps a pixel). */
static void test_steep_edge(void)
{
    size_t n = 200000;
    double *t = malloc(n * sizeof *t), *y = malloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++) {
        t[i] = (double)i / (double)(n - 1);
        y[i] = fmax(-1, fmin(1, (t[i] - 0.53) * 100));
    }
    RImg im;
    RLayout L;
    unsigned char c[3];
    if (draw_one("Edge", t, y, n, -1.1, 1.1, &im, &L, c) != 0)
        return;
    /* rows of the middle half of the edge (y from -0.5 to 0.5), away from
     * the grid lines, which would weigh in */
    int r0 = (int)ceil(rnd_y(&L, 0, 0.5)), r1 = (int)floor(rnd_y(&L, 0, -0.5));
    int xa = (int)floor(rnd_x(&L, 0.53 - 0.5 / 100)) - 6, xb = (int)ceil(rnd_x(&L, 0.53 + 0.5 / 100)) + 6;
    for (int k = 0; k < L.xt.n; k++) {
        int xg = (int)floor(rnd_x(&L, L.xt.v[k]));
        CHECK(xg < xa || xg > xb);
    }
    double sr = 0, sx = 0, srr = 0, srx = 0, cx[400];
    int nr = 0, rr[400];
    for (int r = r0; r <= r1 && nr < 400; r++) {
        int on_grid = 0;
        for (int k = 0; k < L.box[0].yt.n; k++)
            on_grid |= abs(r - (int)floor(rnd_y(&L, 0, L.box[0].yt.v[k]))) <= 1;
        if (on_grid)
            continue;
        double wsum = 0, wx = 0;
        for (int x = xa; x <= xb; x++) {
            double w = dist(px(&im, x, r), WHITE);
            wsum += w;
            wx += w * (x + 0.5);
        }
        cx[nr] = wsum > 0 ? wx / wsum : NAN;
        rr[nr] = r;
        sr += r;
        sx += cx[nr];
        srr += (double)r * r;
        srx += r * cx[nr];
        nr++;
    }
    double slope = (nr * srx - sr * sx) / (nr * srr - sr * sr), icpt = (sx - slope * sr) / nr;
    double worst = 0;
    for (int k = 0; k < nr; k++)
        worst = fmax(worst, fabs(cx[k] - (icpt + slope * rr[k])));
    CHECK(nr > 100);
    CHECK(worst < 0.25);
    if (!(worst < 0.25))
        fprintf(stderr, "  the edge's centre strays %.3f px from a line\n", worst);
    free(im.px);
    rnd_layout_free(&L);
    free(t);
    free(y);
}

/* Three phase currents fill the plot, every corner: the legend goes beside
 * the plot, covering nothing (issue 9: it hid two peaks).  When the picture
 * is too narrow for that, it sits where it covers least, and the traces
 * show through its background. */
static void test_legend_place(void)
{
    size_t n = 3001;
    double *t = malloc(n * sizeof *t), *y[3];
    for (int k = 0; k < 3; k++)
        y[k] = malloc(n * sizeof *y[k]);
    for (size_t i = 0; i < n; i++) {
        t[i] = 0.1 * (double)i / (double)(n - 1);
        for (int k = 0; k < 3; k++)
            y[k][i] = 10 * sin(2 * M_PI * 50 * t[i] - 2 * M_PI * k / 3);
    }
    RSeries s[3] = { { "phase current a [A]", 0, 0, t, y[0], n },
                     { "phase current b [A]", 0, 1, t, y[1], n },
                     { "phase current c [A]", 0, 2, t, y[2], n } };
    RPlot p = { "Currents", NAN, NAN, 3, s };
    for (int narrow = 0; narrow < 2; narrow++) {
        RScope sc = { "legend", 1, &p, narrow ? 320 : 0, 0, NAN, NAN, 0, { 0, 0 } };
        RImg im;
        RLayout L;
        char err[256] = "";
        CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
        if (!im.px)
            continue;
        RRect lg = L.box[0].legend, a = L.box[0].area;
        CHECK(lg.x1 > lg.x0 && lg.x1 <= im.w);
        if (!narrow) {
            CHECK(lg.x0 >= a.x1);                          /* beside the plot */
            CHECK(a.x1 - a.x0 > 800);
            CHECK(dark_in(&im, lg) > 60);                  /* its three names */
        } else {
            CHECK(lg.x0 >= a.x0 && lg.x1 <= a.x1);         /* no room beside: inside */
            /* trace pixels under the box, seen through its 80 % white */
            int seen = 0;
            for (int k = 0; k < 3; k++) {
                unsigned char c[3], m[3];
                rnd_series_rgb(&p, k, c, NULL);
                for (int j = 0; j < 3; j++)
                    m[j] = (unsigned char)(0.8 * 255 + 0.2 * c[j]);
                for (int yy = lg.y0 + 2; yy < lg.y1 - 2; yy++)
                    for (int xx = lg.x0 + 34; xx < lg.x1 - 2; xx++) {
                        const unsigned char *q = px(&im, xx, yy);
                        int lo = q[0] < q[1] ? q[0] : q[1], hi = q[0] > q[1] ? q[0] : q[1];
                        lo = q[2] < lo ? q[2] : lo;
                        hi = q[2] > hi ? q[2] : hi;
                        seen += dist(q, m) < 30 && hi - lo >= 15;   /* tinted: not text */
                    }
            }
            CHECK(seen > 5);
        }
        free(im.px);
        rnd_layout_free(&L);
    }
    free(t);
    for (int k = 0; k < 3; k++)
        free(y[k]);
}

static void test_ticks_and_errors(void)
{
    RTicks tk;
    char b[32];
    RLayout L;
    RImg im;
    char err[256] = "";
    /* tick texts with the digits of their step */
    double t2[] = { 0, 1 }, big[] = { 0, 3e6 }, small[] = { 0, 1e-4 };
    RSeries s1 = { "b", 0, 0, t2, big, 2 }, s2 = { "s", 0, 0, t2, small, 2 };
    RPlot p[2] = { { "Big", NAN, NAN, 1, &s1 }, { "Small", NAN, NAN, 1, &s2 } };
    RScope sc = { "t", 2, p, 0, 0, NAN, NAN, 0, { 0, 0 } };
    CHECK(rnd_draw(&sc, &im, &L, err, sizeof err) == 0);
    if (im.px) {
        tk = L.box[0].yt;
        CHECK(tk.sci == 1);
        CHECK_NEAR(tk.step, 5e5, 0);                /* digits of the step: one decimal */
        rnd_tick_text(&tk, 1e6, b, sizeof b);
        CHECK_STR(b, "1.0e6");
        rnd_tick_text(&tk, 1.5e6, b, sizeof b);
        CHECK_STR(b, "1.5e6");
        rnd_tick_text(&tk, 0, b, sizeof b);
        CHECK_STR(b, "0");
        tk = L.box[1].yt;
        CHECK(tk.sci == 1);
        rnd_tick_text(&tk, 1e-4, b, sizeof b);
        CHECK_STR(b, "1.0e-4");
        rnd_tick_text(&tk, -tk.step, b, sizeof b);
        CHECK(strlen(b) == 7 && b[0] == '-' && strstr(b, ".0e-5"));
        rnd_tick_text(&L.xt, 0.5, b, sizeof b);
        CHECK_STR(b, "0.5");
        free(im.px);
        rnd_layout_free(&L);
    }
    /* errors */
    RScope none = { "t", 0, p, 0, 0, NAN, NAN, 0, { 0, 0 } };
    CHECK(rnd_draw(&none, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "the scope has no plots to draw");
    RScope tiny = { "t", 2, p, 300, 150, NAN, NAN, 0, { 0, 0 } };
    CHECK(rnd_draw(&tiny, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "a 300x150 picture is too small for 2 plots (at least 190 px high)");
    RScope narrow = { "t", 1, p, 150, 300, NAN, NAN, 0, { 0, 0 } };
    CHECK(rnd_draw(&narrow, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "too narrow for its tick labels");
    RScope back = { "t", 1, p, 0, 0, 2, 1, 0, { 0, 0 } };
    CHECK(rnd_draw(&back, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "the time window [2, 1] is empty");
    RPlot bad = { "Bad", 3, 1, 1, &s1 };
    RScope badr = { "t", 1, &bad, 0, 0, NAN, NAN, 0, { 0, 0 } };
    CHECK(rnd_draw(&badr, &im, NULL, err, sizeof err) == -1);
    CHECK_HAS(err, "plot 'Bad': ymin 3 is not below ymax 1");
    CHECK(rnd_scope_png(&badr, "/tmp/never.png", err, sizeof err) == -1);
    CHECK_HAS(err, "/tmp/never.png: plot 'Bad'");
    /* an empty trace still gives a picture */
    RSeries e = { "e", 0, 0, t2, big, 0 };
    RPlot pe = { "Empty", NAN, NAN, 1, &e };
    RScope se = { "t", 1, &pe, 0, 0, NAN, NAN, 0, { 0, 0 } };
    CHECK(rnd_draw(&se, &im, &L, err, sizeof err) == 0);
    if (im.px) {
        CHECK(L.box[0].ymin == -1 && L.box[0].ymax == 1 && L.t0 == 0 && L.t1 == 1);
        free(im.px);
        rnd_layout_free(&L);
    }
}

static unsigned char *slurp(const char *path, long *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    *len = ftell(f);
    rewind(f);
    unsigned char *b = malloc((size_t)*len);
    if (fread(b, 1, (size_t)*len, f) != (size_t)*len)
        *len = -1;
    fclose(f);
    return b;
}

static void test_png_files(void)
{
    double *t, *y = sine(3000, 1, 3, 4, &t);
    RSeries s[2] = { { "current", 0, 0, t, y, 3000 }, { "Run 1", 1, 0, t, y, 2000 } };
    RPlot p = { "Voltage [V]", NAN, NAN, 2, s };
    RScope sc = { "Scope \u2014 png", 1, &p, 640, 360, NAN, NAN, 1, { 0.3, 0 } };
    char dir[] = "/tmp/test_render_XXXXXX", a[64], b[64], err[256] = "";
    CHECK(mkdtemp(dir) != NULL);
    snprintf(a, sizeof a, "%s/a.png", dir);
    snprintf(b, sizeof b, "%s/b.png", dir);
    CHECK(rnd_scope_png(&sc, a, err, sizeof err) == 0);
    CHECK(rnd_scope_png(&sc, b, err, sizeof err) == 0);
    long la = 0, lb = 0;
    unsigned char *da = slurp(a, &la), *db = slurp(b, &lb);
    CHECK(da && db && la > 1000 && la == lb && memcmp(da, db, (size_t)la) == 0);
    /* a PNG of the stated size: signature, IHDR width and height */
    CHECK(da && memcmp(da, "\x89PNG\r\n\x1a\n", 8) == 0);
    CHECK(da && da[16] == 0 && da[17] == 0 && da[18] == 640 / 256 && da[19] == 640 % 256);
    CHECK(da && da[22] == 360 / 256 && da[23] == 360 % 256);
    free(da);
    free(db);
    /* no temporary files left behind; a missing folder is an error */
    char cmd[128];
    snprintf(cmd, sizeof cmd, "test $(ls -A '%s' | wc -l) -eq 2", dir);
    CHECK(system(cmd) == 0);
    char bad[96];
    snprintf(bad, sizeof bad, "%s/missing/x.png", dir);
    CHECK(rnd_scope_png(&sc, bad, err, sizeof err) == -1);
    CHECK_HAS(err, "missing/x.png: cannot create: No such file or directory");
    unlink(a);
    unlink(b);
    rmdir(dir);
    free(t);
    free(y);
}

/* Pixels of colour c (within a small distance) in a PNG file; -1 if unreadable. */
static long png_count(const char *path, const unsigned char c[3], int *w, int *h)
{
    png_image pi;
    memset(&pi, 0, sizeof pi);
    pi.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&pi, path))
        return -1;
    pi.format = PNG_FORMAT_RGB;
    unsigned char *b = malloc(PNG_IMAGE_SIZE(pi));
    if (!b || !png_image_finish_read(&pi, NULL, b, 0, NULL)) {
        free(b);
        png_image_free(&pi);
        return -1;
    }
    long n = 0;
    for (size_t i = 0; i < (size_t)pi.width * pi.height; i++)
        n += dist(b + 3 * i, c) < 60;
    *w = (int)pi.width;
    *h = (int)pi.height;
    free(b);
    return n;
}

/* The whole path: out_write loads the renderer and draws the held set of
 * an earlier run in its own colour (the second of the palette for a plot of
 * one trace), but not the run being held itself. */
static void test_out_write_png(void)
{
    const char *so = "build/libflange-render.so";
    if (access(so, R_OK) != 0) {
        fprintf(stderr, "%s: %s not built: out_write picture test skipped\n", __FILE__, so);
        return;
    }
    setenv("FLANGE_RENDER", so, 1);
    ScopeRec s;
    memset(&s, 0, sizeof s);
    s.path = strdup("Scope");
    s.stem = strdup("Scope");
    s.model = strdup("m");
    s.n_plots = 1;
    s.plot = calloc(1, sizeof *s.plot);
    s.plot[0] = (ScopePlot){ strdup("Speed [rad/s]"), 0, 1, NAN, NAN };
    s.n_cols = 1;
    s.col = calloc(1, sizeof *s.col);
    s.col[0] = strdup("Speed [rad/s]");
    for (int i = 0; i <= 200; i++) {
        double v = sin(0.05 * i);
        trace_append(&s, 0.01 * i, &v);
    }
    char dir[] = "/tmp/test_render_out_XXXXXX", png[96];
    CHECK(mkdtemp(dir) != NULL);
    snprintf(png, sizeof png, "%s/Scope.png", dir);
    DiagList d = { 0 };
    OutOpts o = { .png = 1, .hold = "Run 1", .width = 700, .height = 0, .t0 = NAN, .t1 = NAN };
    CHECK(out_write(&s, 1, dir, &o, &d) == 0);
    static const unsigned char RED[3] = { 0xd6, 0x27, 0x28 }, BLUE[3] = { 0x1f, 0x5f, 0xc4 };
    int w = 0, h = 0;
    CHECK(png_count(png, RED, &w, &h) == 0);
    CHECK(w == 700 && h == 340);
    CHECK(png_count(png, BLUE, &w, &h) > 300);
    for (size_t i = 0; i < s.n; i++)
        s.y[i] *= 0.5;
    OutOpts o2 = { .png = 1, .t0 = NAN, .t1 = NAN };
    CHECK(out_write(&s, 1, dir, &o2, &d) == 0);
    CHECK(png_count(png, RED, &w, &h) > 100);          /* Run 1 beside the current run */
    CHECK(d.n_err == 0 && d.n_warn == 0);
    unsetenv("FLANGE_RENDER");
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    CHECK(system(cmd) == 0);
    trace_free(&s);
}

int main(void)
{
    test_sine();
    test_held_and_legend();
    test_jump_spike_and_gaps();
    test_cursors_zoom_ranges();
    test_far_zoom();
    test_no_gaps();
    test_steep_edge();
    test_legend_place();
    test_ticks_and_errors();
    test_png_files();
    test_out_write_png();
    return MT_DONE();
}
