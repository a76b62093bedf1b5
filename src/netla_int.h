/* netla_int.h: what the two halves of the network reduction share (not for
 * other modules): the scratch arena with its error unwinding, messages in
 * the words of a domain, and dense row-major linear algebra over BLAS and
 * LAPACK.  netla_util.c implements it, netla.c is the reduction.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_NETLA_INT_H
#define FLANGE_NETLA_INT_H

#include <setjmp.h>
#include <stddef.h>

#include "netla.h"

/* Relative singular-value thresholds for the constraint rows: above RANK_TOL
 * a row is independent, at or below NULL_TOL it is redundant, in between the
 * rows are too nearly dependent to trust either answer. */
#define RANK_TOL 1e-6
#define NULL_TOL 1e-9
/* Rank threshold of incidence-based matrices (entries O(1), bases orthonormal). */
#define STRUCT_TOL 1e-9
/* A right-hand side counts as nonzero above this fraction of its own scale. */
#define RHS_TOL 1e-8
/* Which entries of a direction are named in messages. */
#define NAME_TOL 1e-6
/* A redundant combination reaches a constraint row above this (W is
 * orthonormal, so its entries are O(1) and round-off is O(1e-16)). */
#define GROUP_TOL 1e-7

typedef struct Chunk Chunk;

/* All temporaries live in one arena; every failure (a user error or running
 * out of memory) unwinds through one longjmp back to netla_reduce. */
typedef struct {
    Chunk *chunks;
    jmp_buf fail;
    char *err;
    size_t errlen;
    const NetSys *s;
} Ctx;

_Noreturn void fail_oom(Ctx *c);
_Noreturn void fail_msg(Ctx *c);
_Noreturn void fail_numeric(Ctx *c, const char *what);
double *dz(Ctx *c, size_t n);                  /* zeroed doubles, freed with the arena */
int    *iz(Ctx *c, size_t n);
void    arena_free(Ctx *c);
void   *out_alloc(Ctx *c, size_t n, size_t size);   /* owned by the NetRed */

/*---- messages ----*/

/* The words of a domain (NETLA_DOM_*): "inertia" in a drivetrain,
 * "capacitor" in a circuit, both where a message spans domains. */
typedef struct {
    const char *across, *through;        /* speed / voltage, torque / current   */
    const char *cap, *ind, *cond;        /* inertia, spring, damper             */
    const char *asrc, *tsrc;             /* speed source, torque source         */
    const char *motion;                  /* motion / voltage                    */
} Words;
const Words *words(int dom);
/* The domain of the flagged items of dom[] (NULL: generic), combined with cur
 * (-1 to start): one domain if they share it, generic otherwise. */
int  dom_of(int cur, const unsigned char *dom, const int *flag, int n);

typedef struct {
    char *p;
    size_t cap, len;
} Msg;
Msg  msg_start(Ctx *c);
void msg_add(Msg *m, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void msg_name1(Msg *m, const char *const *names, int k, const char *fallback);
/* "'A', 'B' and 'C'": the flagged names, each once. */
void msg_names(Msg *m, const char *const *names, const int *flag, int n, const char *fallback);
int  count_flags(const int *flag, int n);
/* The entries of v (stride st) larger than NAME_TOL of its largest. */
int *flag_big(Ctx *c, const double *v, int n, int st);

/*---- dense row-major linear algebra ----*/

/* op(A) op(B), op(A) m x k, op(B) k x n; ta/tb: the stored matrix is the
 * transpose (A stored k x m, B stored n x k).  BLAS dgemm. */
double *mul(Ctx *c, const double *A, int ta, const double *B, int tb, int m, int k, int n);
void    axpy(double *A, double s, const double *B, size_t n);          /* A += s B */
double *cols(Ctx *c, const double *A, int m, int n, int j0, int nj);
double *transpose(Ctx *c, const double *A, int m, int n);
double *hcat(Ctx *c, const double *A, int na, const double *B, int nb, int m);
double *eye(Ctx *c, int n);
double *bdbt(Ctx *c, const double *B, const double *v, int m, int n);  /* B diag(v) Bᵀ */
double  colnorm(const double *A, int m, int n, int j);

/* A = U diag(s) Vᵀ of A (m x n).  want_u = 0 leaves U unset (NULL). */
typedef struct {
    double *U, *s, *Vt;
    int m, n;
} Svd;
Svd     svd(Ctx *c, const double *A, int m, int n, int want_u);
int     svd_rank(const Svd *o, double tol, double lo);   /* s > tol * max(lo, s[0]) */
double *svd_v(Ctx *c, const Svd *o, int j0, int nj);     /* columns of V */
double *spd_solve(Ctx *c, const double *M, int n, const double *B, int k);   /* M⁻¹ B */
double *inverse(Ctx *c, const double *A, int n);
/* n rows of A (m x n, rank n) forming a well-conditioned basis, trying rows of
 * class 0 first, then 1, ...: greedy pivoting on updated residuals, O(m n²). */
int    *pick_rows(Ctx *c, const double *A, int m, int n, const int *cls, int ncls);

#endif
