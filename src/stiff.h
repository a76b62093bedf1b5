/* stiff.h: the step the spectrum allows, and stiffness (stiff.c).
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_STIFF_H
#define FLANGE_STIFF_H

enum { STIFF_KRYLOV = 16 };       /* Arnoldi steps: extreme eigenvalues only */
#define STIFF_SAFETY 0.8          /* of the stability boundary */
#define STIFF_RATIO 200.0         /* time scale over the stable step that makes it stiff */

typedef struct Spectrum {
    double rho;                   /* largest |eigenvalue| found */
    double hstab;                 /* largest stable Dormand-Prince step (INFINITY: none) */
    double lim_re, lim_im;        /* the eigenvalue that limits it */
    int    lim_state;             /* the state its mode moves most (-1: unknown) */
    int    stiff;                 /* calls for BDF */
} Spectrum;

/* The spectrum of J (n x n), known through Jv(v, J v, ctx); tscale is the
 * time over which the solution should be smooth (the largest step). */
void stiff_analyse(int n, void (*Jv)(const double *, double *, void *), void *ctx, double tscale,
                   Spectrum *sp);

#endif
