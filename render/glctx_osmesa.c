/* glctx_osmesa.c: the GL context from Mesa's OSMesa (software, llvmpipe).
 * Link with -lOSMesa only: libGL's dispatch would be a second, inactive
 * copy of every GL entry point, and all drawing would silently do nothing.
 * SPDX-License-Identifier: MIT */
#include "glctx.h"

#include <GL/osmesa.h>
#include <stdio.h>
#include <stdlib.h>

struct GlCtx {
    OSMesaContext ctx;
    unsigned char *buf;
};

GlCtx *glctx_create(int w, int h, char *err, size_t errlen)
{
    GlCtx *c = calloc(1, sizeof *c);
    if (!c) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    /* compatibility profile: plot_gl.c draws with client-side vertex arrays */
    const int attr[] = { OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0,
                         OSMESA_STENCIL_BITS, 0, OSMESA_ACCUM_BITS, 0,
                         OSMESA_PROFILE, OSMESA_COMPAT_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 2, OSMESA_CONTEXT_MINOR_VERSION, 1, 0 };
    c->ctx = OSMesaCreateContextAttribs(attr, NULL);
    if (!c->ctx) {
        snprintf(err, errlen, "cannot create an OSMesa context (GL 2.1 compatibility profile)");
        free(c);
        return NULL;
    }
    c->buf = malloc((size_t)w * (size_t)h * 4);
    if (!c->buf || !OSMesaMakeCurrent(c->ctx, c->buf, GL_UNSIGNED_BYTE, w, h)) {
        snprintf(err, errlen, c->buf ? "OSMesaMakeCurrent failed for %dx%d" : "out of memory "
                 "for a %dx%d surface", w, h);
        glctx_destroy(c);
        return NULL;
    }
    return c;
}

GlProc glctx_proc(GlCtx *c, const char *name)
{
    (void)c;
    return (GlProc)OSMesaGetProcAddress(name);
}

void glctx_destroy(GlCtx *c)
{
    if (!c)
        return;
    if (c->ctx)
        OSMesaDestroyContext(c->ctx);
    free(c->buf);
    free(c);
}
