/* glctx.h: an off-screen OpenGL context (compatibility profile), the only
 * thing plot_gl.c needs from the platform.  glctx_osmesa.c implements it
 * with OSMesa; an EGL-surfaceless backend could replace that file alone.
 * Drawing goes to framebuffer objects, so the context's own surface is never
 * read.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_GLCTX_H
#define FLANGE_GLCTX_H

#include <stddef.h>

#pragma GCC visibility push(hidden)

typedef struct GlCtx GlCtx;
typedef void (*GlProc)(void);

/* A context with a w x h surface, made current.  NULL with err. */
GlCtx *glctx_create(int w, int h, char *err, size_t errlen);
/* An entry point by name (FBO functions and other post-1.1 GL), or NULL. */
GlProc glctx_proc(GlCtx *c, const char *name);
void   glctx_destroy(GlCtx *c);

#pragma GCC visibility pop

#endif
