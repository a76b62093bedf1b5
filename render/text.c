/* text.c: text for the scope pictures -- DejaVu Sans rasterised by FreeType
 * (light hinting, 8-bit coverage) and blended into the read-back image, so
 * text is crisp and the same on every run.  Glyphs are cached per size.
 * SPDX-License-Identifier: MIT */
#include <ft2build.h>
#include FT_FREETYPE_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "render.h"
#include "rnd_int.h"

typedef struct Glyph {
    unsigned cp;
    int px;
    unsigned index;           /* in the face, for kerning */
    int w, h, left, top;      /* bitmap and its offset from the pen */
    long adv;                 /* 26.6 */
    unsigned char *bm;        /* w x h coverage */
} Glyph;

struct RFont {
    FT_Library lib;
    FT_Face face;
    int size;                 /* pixel size the face is set to */
    Glyph *g;
    int n, cap;
};

/* The first of $FLANGE_FONT, the installed copy beside this library and
 * the system's font that exists; the system's when none does. */
static const char *font_path(char *buf, size_t n)
{
    const char *env = getenv("FLANGE_FONT");
    if (env && *env)
        return env;
    Dl_info info;
    if (dladdr((void *)&rnd_ready, &info) && info.dli_fname) {
        const char *slash = strrchr(info.dli_fname, '/');
        int dl = slash ? (int)(slash - info.dli_fname) : 1;
        snprintf(buf, n, "%.*s/../../share/flange/%s", dl, slash ? info.dli_fname : ".",
                 RND_FONT_NAME);
        if (access(buf, R_OK) == 0)
            return buf;
    }
    return RND_FONT;
}

RFont *rf_open(char *err, size_t errlen)
{
    RFont *f = calloc(1, sizeof *f);
    if (!f) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    FT_Error e = FT_Init_FreeType(&f->lib);
    if (e) {
        snprintf(err, errlen, "cannot start FreeType (error %d)", e);
        free(f);
        return NULL;
    }
    char path[4096];
    const char *tried = font_path(path, sizeof path);
    e = FT_New_Face(f->lib, tried, 0, &f->face);
    if (e) {
        snprintf(err, errlen, "cannot open the font %s (FreeType error %d); install "
                 "fonts-dejavu-core or set FLANGE_FONT", tried, e);
        FT_Done_FreeType(f->lib);
        free(f);
        return NULL;
    }
    return f;
}

__attribute__((visibility("default")))
int rnd_ready(char *err, size_t errlen)
{
    RFont *f = rf_open(err, errlen);
    rf_close(f);
    return f ? 0 : -1;
}

void rf_close(RFont *f)
{
    if (!f)
        return;
    for (int k = 0; k < f->n; k++)
        free(f->g[k].bm);
    free(f->g);
    FT_Done_Face(f->face);
    FT_Done_FreeType(f->lib);
    free(f);
}

static void set_size(RFont *f, int px)
{
    if (f->size != px) {
        FT_Set_Pixel_Sizes(f->face, 0, (FT_UInt)px);
        f->size = px;
    }
}

static const Glyph *glyph(RFont *f, int px, unsigned cp)
{
    for (int k = 0; k < f->n; k++)
        if (f->g[k].cp == cp && f->g[k].px == px)
            return &f->g[k];
    if (f->n == f->cap) {
        int cap = f->cap ? 2 * f->cap : 128;
        Glyph *g2 = realloc(f->g, (size_t)cap * sizeof *g2);
        if (!g2)
            return NULL;
        f->g = g2;
        f->cap = cap;
    }
    set_size(f, px);
    Glyph *g = &f->g[f->n];
    memset(g, 0, sizeof *g);
    g->cp = cp;
    g->px = px;
    g->index = FT_Get_Char_Index(f->face, cp);
    if (FT_Load_Glyph(f->face, g->index, FT_LOAD_RENDER | FT_LOAD_TARGET_LIGHT) == 0) {
        FT_GlyphSlot s = f->face->glyph;
        g->adv = s->advance.x;
        g->left = s->bitmap_left;
        g->top = s->bitmap_top;
        if (s->bitmap.pixel_mode == FT_PIXEL_MODE_GRAY && s->bitmap.width > 0 &&
            s->bitmap.rows > 0) {
            g->w = (int)s->bitmap.width;
            g->h = (int)s->bitmap.rows;
            g->bm = malloc((size_t)g->w * (size_t)g->h);
            if (!g->bm)
                return NULL;
            for (int r = 0; r < g->h; r++)
                memcpy(g->bm + (size_t)r * (size_t)g->w,
                       s->bitmap.buffer + (ptrdiff_t)r * s->bitmap.pitch, (size_t)g->w);
        }
    }
    f->n++;
    return g;
}

/* Next code point of UTF-8 text; malformed bytes read as U+FFFD. */
static unsigned next_cp(const char **s)
{
    const unsigned char *p = (const unsigned char *)*s;
    unsigned c = *p++;
    int more = c >= 0xF0 ? 3 : c >= 0xE0 ? 2 : c >= 0xC0 ? 1 : 0;
    if (c >= 0x80 && c < 0xC0) {
        *s = (const char *)p;
        return 0xFFFD;
    }
    if (more)
        c &= 0x3F >> more;
    for (int k = 0; k < more; k++) {
        if ((*p & 0xC0) != 0x80) {
            *s = (const char *)p;
            return 0xFFFD;
        }
        c = (c << 6) | (*p++ & 0x3F);
    }
    *s = (const char *)p;
    return c;
}

static long kern(RFont *f, int px, unsigned a, unsigned b)
{
    if (!a || !FT_HAS_KERNING(f->face))
        return 0;
    FT_Vector d;
    set_size(f, px);
    return FT_Get_Kerning(f->face, a, b, FT_KERNING_DEFAULT, &d) == 0 ? d.x : 0;
}

int rf_width(RFont *f, int px, const char *s)
{
    long pen = 0;
    unsigned prev = 0;
    while (*s) {
        const Glyph *g = glyph(f, px, next_cp(&s));
        if (!g)
            break;
        pen += kern(f, px, prev, g->index) + g->adv;
        prev = g->index;
    }
    return (int)((pen + 63) >> 6);
}

int rf_ascent(RFont *f, int px)
{
    set_size(f, px);
    return (int)((f->face->size->metrics.ascender + 63) >> 6);
}

int rf_descent(RFont *f, int px)
{
    set_size(f, px);
    return (int)((-f->face->size->metrics.descender + 63) >> 6);
}

static void blend(RImg *im, int x, int y, int a, const unsigned char rgb[3])
{
    if (x < 0 || y < 0 || x >= im->w || y >= im->h || a == 0)
        return;
    unsigned char *p = im->px + ((size_t)y * (size_t)im->w + (size_t)x) * 3;
    for (int c = 0; c < 3; c++)
        p[c] = (unsigned char)((rgb[c] * a + p[c] * (255 - a) + 127) / 255);
}

void rf_draw(RFont *f, RImg *im, int px, int x, int base, const char *s,
             const unsigned char rgb[3], int up)
{
    long pen = 0;
    unsigned prev = 0;
    while (*s) {
        const Glyph *g = glyph(f, px, next_cp(&s));
        if (!g)
            break;
        pen += kern(f, px, prev, g->index);
        prev = g->index;
        int gx = (int)((pen + 32) >> 6) + g->left;     /* along the baseline */
        for (int r = 0; r < g->h; r++)
            for (int c = 0; c < g->w; c++) {
                int a = g->bm[(size_t)r * (size_t)g->w + (size_t)c];
                int u = gx + c, v = r - g->top;            /* v < 0 above the baseline */
                if (up)
                    blend(im, x + v, base - u, a, rgb);
                else
                    blend(im, x + u, base + v, a, rgb);
            }
        pen += g->adv;
    }
}
