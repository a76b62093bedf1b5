/* png.c: the picture as an 8-bit RGB PNG, written to the path given: the
 * caller (output.c) gives a temporary of its set of files and renames it
 * into place with the others.  No time chunk: equal pictures give equal
 * files.
 * SPDX-License-Identifier: MIT */
#include <errno.h>
#include <png.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rnd_int.h"

typedef struct PngErr { char *err; size_t n; const char *path; } PngErr;

static void on_error(png_structp png, png_const_charp msg)
{
    PngErr *e = png_get_error_ptr(png);
    snprintf(e->err, e->n, "%s: libpng: %s", e->path, msg);
    png_longjmp(png, 1);
}

static void on_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

/* Everything that can longjmp is here; the caller owns fp. */
static int encode(FILE *fp, const RImg *im, PngErr *pe)
{
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, pe, on_error, on_warning);
    if (!png) {
        snprintf(pe->err, pe->n, "%s: out of memory", pe->path);
        return -1;
    }
    png_infop info = png_create_info_struct(png);
    if (!info || setjmp(png_jmpbuf(png))) {
        if (!info)
            snprintf(pe->err, pe->n, "%s: out of memory", pe->path);
        png_destroy_write_struct(&png, info ? &info : NULL);
        return -1;
    }
    png_init_io(png, fp);
    /* plots are mostly flat colour: one fixed filter and the fastest zlib
     * level give files about 1.3 times the size of the default settings in a
     * third of the time */
    png_set_compression_level(png, 1);
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
    png_set_IHDR(png, info, (png_uint_32)im->w, (png_uint_32)im->h, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE, PNG_FILTER_TYPE_BASE);
    png_write_info(png, info);
    for (int r = 0; r < im->h; r++)
        png_write_row(png, im->px + (size_t)r * (size_t)im->w * 3);
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    return 0;
}

int rnd_png_write(const char *path, const RImg *im, char *err, size_t errlen)
{
    FILE *fp = fopen(path, "wb");
    if (!fp) {
        snprintf(err, errlen, "%s: cannot create: %s", path, strerror(errno));
        return -1;
    }
    PngErr pe = { err, errlen, path };
    int rc = encode(fp, im, &pe);
    if (rc == 0 && fflush(fp) != 0) {
        snprintf(err, errlen, "%s: cannot write: %s", path, strerror(errno));
        rc = -1;
    }
    if (fclose(fp) != 0 && rc == 0) {
        snprintf(err, errlen, "%s: cannot write: %s", path, strerror(errno));
        rc = -1;
    }
    return rc;
}
