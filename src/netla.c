/* netla.c: reduction of one topology of a linear physical network to an ODE
 * (contract in netla.h, method in DESIGN.md, appendix).  Structure (which
 * directions are dynamic, massless, undamped, floating) is decided on
 * incidence matrices times orthonormal bases, never on element values, so
 * the classification does not depend on how large an inertia is; the values
 * enter only through SPD solves.  All temporaries live in one scratch arena;
 * every failure (a user error or running out of memory) unwinds through one
 * longjmp back to netla_reduce, which frees everything.
 * SPDX-License-Identifier: MIT */
#include "netla.h"

#include <lapacke.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

/*---- Scratch arena and error unwinding ----*/

typedef struct Chunk {
    struct Chunk *next;
    size_t cap, used;   /* in doubles */
    double data[];
} Chunk;

typedef struct {
    Chunk *chunks;
    jmp_buf fail;
    char *err;
    size_t errlen;
    const NetSys *s;
} Ctx;

static _Noreturn void fail_oom(Ctx *c)
{
    if (c->err && c->errlen)
        snprintf(c->err, c->errlen, "network reduction: out of memory");
    longjmp(c->fail, 1);
}

/* Zeroed array of n doubles (at least one), freed with the arena. */
static double *dz(Ctx *c, size_t n)
{
    if (n == 0) n = 1;
    Chunk *h = c->chunks;
    if (!h || h->cap - h->used < n) {
        size_t cap = n > 4096 ? n : 4096;
        h = malloc(sizeof *h + cap * sizeof(double));
        if (!h) fail_oom(c);
        h->cap = cap;
        h->used = 0;
        h->next = c->chunks;
        c->chunks = h;
    }
    double *p = h->data + h->used;
    h->used += n;
    memset(p, 0, n * sizeof *p);
    return p;
}

static int *iz(Ctx *c, size_t n)
{
    /* ints in double-sized slots keep the arena single-typed and aligned */
    return (int *)(void *)dz(c, (n * sizeof(int) + sizeof(double) - 1) / sizeof(double));
}

static void arena_free(Ctx *c)
{
    while (c->chunks) {
        Chunk *n = c->chunks->next;
        free(c->chunks);
        c->chunks = n;
    }
}

/* Output arrays (owned by NetRed, freed by netla_free). */
static void *out_alloc(Ctx *c, size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) fail_oom(c);
    return p;
}

/* A growing message; truncates silently at the caller's buffer size. */
typedef struct {
    char *p;
    size_t cap, len;
} Msg;

static void msg_add(Msg *m, const char *fmt, ...)
{
    if (!m->p || m->cap == 0 || m->len + 1 >= m->cap) return;
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(m->p + m->len, m->cap - m->len, fmt, ap);
    va_end(ap);
    if (n > 0) m->len += (size_t)n < m->cap - m->len ? (size_t)n : m->cap - m->len - 1;
}

static Msg msg_start(Ctx *c)
{
    Msg m = { c->err, c->errlen, 0 };
    if (m.p && m.cap) m.p[0] = 0;
    return m;
}

static _Noreturn void fail_msg(Ctx *c) { longjmp(c->fail, 1); }

static void msg_name1(Msg *m, const char *const *names, int k, const char *fallback)
{
    if (names && names[k]) msg_add(m, "'%s'", names[k]);
    else msg_add(m, "%s %d", fallback, k + 1);
}

/* Append the names of the flagged items as "'A', 'B' and 'C'", skipping
 * repeats (one block may own several rows).  fallback names unnamed items. */
static void msg_names(Msg *m, const char *const *names, const int *flag, int n,
                      const char *fallback)
{
    int total = 0, done = 0;
    for (int k = 0; k < n; k++) {
        if (!flag[k]) continue;
        const char *nk = names ? names[k] : NULL;
        int dup = 0;
        for (int j = 0; j < k && !dup; j++)
            if (flag[j] && nk && names[j] && strcmp(nk, names[j]) == 0) dup = 1;
        if (!dup) total++;
    }
    for (int k = 0; k < n; k++) {
        if (!flag[k]) continue;
        const char *nk = names ? names[k] : NULL;
        int dup = 0;
        for (int j = 0; j < k && !dup; j++)
            if (flag[j] && nk && names[j] && strcmp(nk, names[j]) == 0) dup = 1;
        if (dup) continue;
        if (done) msg_add(m, done == total - 1 ? " and " : ", ");
        msg_name1(m, names, k, fallback);
        done++;
    }
}

static int count_flags(const int *flag, int n)
{
    int t = 0;
    for (int k = 0; k < n; k++) t += flag[k] != 0;
    return t;
}

/* Flag the entries of v (stride st) larger than NAME_TOL of its largest. */
static int *flag_big(Ctx *c, const double *v, int n, int st)
{
    int *f = iz(c, (size_t)n);
    double mx = 0;
    for (int k = 0; k < n; k++) mx = fmax(mx, fabs(v[(size_t)k * st]));
    for (int k = 0; k < n; k++) f[k] = mx > 0 && fabs(v[(size_t)k * st]) > NAME_TOL * mx;
    return f;
}

/*---- Dense row-major linear algebra ----*/

/* op(A) op(B): op(A) is m x k, op(B) is k x n; ta/tb mean the stored matrix is
 * the transpose (A stored k x m, B stored n x k). */
static double *mul(Ctx *c, const double *A, int ta, const double *B, int tb, int m, int k, int n)
{
    double *C = dz(c, (size_t)m * n);
    for (int i = 0; i < m; i++)
        for (int l = 0; l < k; l++) {
            double a = ta ? A[(size_t)l * m + i] : A[(size_t)i * k + l];
            if (a == 0) continue;
            double *ci = C + (size_t)i * n;
            if (tb)
                for (int j = 0; j < n; j++) ci[j] += a * B[(size_t)j * k + l];
            else {
                const double *bl = B + (size_t)l * n;
                for (int j = 0; j < n; j++) ci[j] += a * bl[j];
            }
        }
    return C;
}

/* A (m x n) += s * B */
static void axpy(double *A, double s, const double *B, size_t n)
{
    for (size_t k = 0; k < n; k++) A[k] += s * B[k];
}

/* Columns j0 .. j0+nj-1 of A (m x n). */
static double *cols(Ctx *c, const double *A, int m, int n, int j0, int nj)
{
    double *B = dz(c, (size_t)m * nj);
    for (int i = 0; i < m; i++)
        memcpy(B + (size_t)i * nj, A + (size_t)i * n + j0, (size_t)nj * sizeof *B);
    return B;
}

static double *transpose(Ctx *c, const double *A, int m, int n)
{
    double *B = dz(c, (size_t)m * n);
    for (int i = 0; i < m; i++)
        for (int j = 0; j < n; j++) B[(size_t)j * m + i] = A[(size_t)i * n + j];
    return B;
}

/* [A | B] for A m x na, B m x nb. */
static double *hcat(Ctx *c, const double *A, int na, const double *B, int nb, int m)
{
    double *D = dz(c, (size_t)m * (na + nb));
    for (int i = 0; i < m; i++) {
        memcpy(D + (size_t)i * (na + nb), A + (size_t)i * na, (size_t)na * sizeof *D);
        memcpy(D + (size_t)i * (na + nb) + na, B + (size_t)i * nb, (size_t)nb * sizeof *D);
    }
    return D;
}

static double *eye(Ctx *c, int n)
{
    double *Id = dz(c, (size_t)n * n);
    for (int k = 0; k < n; k++) Id[(size_t)k * n + k] = 1;
    return Id;
}

/* B diag(v) Bᵀ for B m x n. */
static double *bdbt(Ctx *c, const double *B, const double *v, int m, int n)
{
    double *M = dz(c, (size_t)m * m);
    for (int l = 0; l < n; l++) {
        if (v[l] == 0) continue;
        for (int i = 0; i < m; i++) {
            double a = B[(size_t)i * n + l] * v[l];
            if (a == 0) continue;
            for (int j = 0; j < m; j++) M[(size_t)i * m + j] += a * B[(size_t)j * n + l];
        }
    }
    return M;
}

static double colnorm(const double *A, int m, int n, int j)
{
    double s = 0;
    for (int i = 0; i < m; i++) s += A[(size_t)i * n + j] * A[(size_t)i * n + j];
    return sqrt(s);
}

/* Full SVD A = U diag(s) Vᵀ of A (m x n): U m x m, s min(m,n), Vt n x n. */
typedef struct {
    double *U, *s, *Vt;
    int m, n;
} Svd;

static _Noreturn void fail_numeric(Ctx *c, const char *what)
{
    Msg m = msg_start(c);
    msg_add(&m, "network reduction failed (%s): element values span more than double "
                "precision can resolve; check for extreme inertias, masses, stiffnesses or "
                "damping values", what);
    fail_msg(c);
}

static Svd svd(Ctx *c, const double *A, int m, int n)
{
    Svd o = { eye(c, m), dz(c, (size_t)(m < n ? m : n)), eye(c, n), m, n };
    if (m == 0 || n == 0) return o;
    double *a = dz(c, (size_t)m * n);
    memcpy(a, A, (size_t)m * n * sizeof *a);
    int mn = m < n ? m : n;
    double *sup = dz(c, (size_t)mn);
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', m, n, a, n, o.s, o.U, m,
                                     o.Vt, n, sup);
    if (info != 0) fail_numeric(c, "SVD did not converge");
    return o;
}

/* Number of singular values above tol * max(lo, largest). */
static int svd_rank(const Svd *o, double tol, double lo)
{
    int mn = o->m < o->n ? o->m : o->n, r = 0;
    double smax = mn ? o->s[0] : 0;
    while (r < mn && o->s[r] > tol * fmax(lo, smax)) r++;
    return r;
}

/* Columns j0 .. j0+nj-1 of V (n x n), from the stored Vt. */
static double *svd_v(Ctx *c, const Svd *o, int j0, int nj)
{
    double *V = dz(c, (size_t)o->n * nj);
    for (int i = 0; i < o->n; i++)
        for (int j = 0; j < nj; j++) V[(size_t)i * nj + j] = o->Vt[(size_t)(j0 + j) * o->n + i];
    return V;
}

/* X = M⁻¹ B for M n x n SPD, B n x k. */
static double *spd_solve(Ctx *c, const double *M, int n, const double *B, int k)
{
    double *X = dz(c, (size_t)n * k);
    if (n == 0 || k == 0) return X;
    double *a = dz(c, (size_t)n * n);
    memcpy(a, M, (size_t)n * n * sizeof *a);
    memcpy(X, B, (size_t)n * k * sizeof *X);
    if (LAPACKE_dposv(LAPACK_ROW_MAJOR, 'L', n, k, a, n, X, k) != 0)
        fail_numeric(c, "a mass, damping or stiffness matrix is not positive definite");
    return X;
}

/* A⁻¹ for a general nonsingular n x n A. */
static double *inverse(Ctx *c, const double *A, int n)
{
    double *X = eye(c, n);
    if (n == 0) return X;
    double *a = dz(c, (size_t)n * n);
    memcpy(a, A, (size_t)n * n * sizeof *a);
    int *piv = iz(c, (size_t)n);
    if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, n, n, a, n, piv, X, n) != 0)
        fail_numeric(c, "singular coordinate change");
    return X;
}

/* Choose n rows of A (m x n, rank n) that form a well-conditioned basis,
 * trying rows of class 0 first, then 1, ...: greedy Gram–Schmidt taking
 * the row with the largest remaining component.  Returns the row indices. */
static int *pick_rows(Ctx *c, const double *A, int m, int n, const int *cls, int ncls)
{
    int *piv = iz(c, (size_t)n), *used = iz(c, (size_t)m), got = 0;
    double *basis = dz(c, (size_t)n * n), *res = dz(c, (size_t)n);
    for (int cl = 0; cl < ncls && got < n; cl++) {
        while (got < n) {
            int best = -1;
            double bn = 0;
            for (int i = 0; i < m; i++) {
                if (used[i] || cls[i] != cl) continue;
                memcpy(res, A + (size_t)i * n, (size_t)n * sizeof *res);
                for (int b = 0; b < got; b++) {
                    double d = 0;
                    for (int j = 0; j < n; j++) d += res[j] * basis[(size_t)b * n + j];
                    for (int j = 0; j < n; j++) res[j] -= d * basis[(size_t)b * n + j];
                }
                double nr = 0;
                for (int j = 0; j < n; j++) nr += res[j] * res[j];
                nr = sqrt(nr);
                if (nr > bn) bn = nr, best = i;
            }
            if (best < 0 || bn <= NAME_TOL) break;
            memcpy(res, A + (size_t)best * n, (size_t)n * sizeof *res);
            for (int b = 0; b < got; b++) {
                double d = 0;
                for (int j = 0; j < n; j++) d += res[j] * basis[(size_t)b * n + j];
                for (int j = 0; j < n; j++) res[j] -= d * basis[(size_t)b * n + j];
            }
            for (int j = 0; j < n; j++) basis[(size_t)got * n + j] = res[j] / bn;
            used[best] = 1;
            piv[got++] = best;
        }
    }
    if (got < n) fail_numeric(c, "no set of physical coordinates");
    return piv;
}

/*---- Checks of the element values ----*/

static void check_values(Ctx *c)
{
    const NetSys *s = c->s;
    Msg m = msg_start(c);
    for (int k = 0; k < s->ncap; k++)
        if (!(s->cv[k] > 0) || !isfinite(s->cv[k])) {
            msg_add(&m, "inertia/mass/capacitance ");
            msg_name1(&m, s->cap_name, k, "element");
            msg_add(&m, " must be positive and finite (it is %g)", s->cv[k]);
            fail_msg(c);
        }
    for (int k = 0; k < s->nl; k++)
        if (!(s->Ld[k] > 0) || !isfinite(s->Ld[k])) {
            msg_add(&m, "spring/inductor ");
            msg_name1(&m, s->ind_name, k, "element");
            msg_add(&m, " must have a positive, finite compliance 1/c or inductance L (it is %g)",
                    s->Ld[k]);
            fail_msg(c);
        }
    for (int k = 0; k < s->ng; k++)
        if (!(s->gv[k] >= 0) || !isfinite(s->gv[k])) {
            msg_add(&m, "damping/conductance number %d must be zero or positive and finite "
                        "(it is %g)", k + 1, s->gv[k]);
            fail_msg(c);
        }
    const struct { const double *p; size_t n; const char *what; } arr[] = {
        { s->Al, (size_t)s->ne * s->nc, "constraint coefficient" },
        { s->S, (size_t)s->ne * s->nu, "source gain" },
        { s->R, (size_t)s->nc * s->nu, "constraint right-hand side" },
    };
    for (size_t a = 0; a < sizeof arr / sizeof arr[0]; a++)
        for (size_t k = 0; k < arr[a].n; k++)
            if (!isfinite(arr[a].p[k])) {
                msg_add(&m, "network has a non-finite %s (%g)", arr[a].what, arr[a].p[k]);
                fail_msg(c);
            }
}

/*---- Load sharing of redundant constraints ----*/

/* P (nc x nc) with lam_hat = P lam_hat_p, where lam_hat_p is the minimum-norm
 * solution and P adds the redundant combinations W (nc x nw) chosen
 * lexicographically: (1) stuck frictions that may carry nothing (breakaway 0,
 * or nothing for them to hold) get lam = 0; (2) the other stuck frictions
 * minimise sum w_k lam_k^2 with w_k = beta_k / brk_k, so a rigidly coupled
 * group works at one fraction of its breakaway forces; (3) plain constraints
 * get the minimum norm.  decided[k] (nc, zeroed by the caller) is set for the
 * frictions whose lam the rule settles on physical grounds: breakaway 0, or
 * a share of a motion no plain constraint locks (level 2); the 0 of a
 * friction beside a rigid joint is a convention that leaves the joint's
 * share open. */
static double *load_share(Ctx *c, const double *W, int nw, const double *Ah, const double *Dn,
                          int *decided)
{
    const NetSys *s = c->s;
    int nc = s->nc, ne = s->ne, nfr = 0, npl = 0;
    double *P = eye(c, nc);
    for (int k = 0; k < nc; k++) {
        if (s->brk && s->brk[k] >= 0) nfr++;
        else npl++;
    }
    if (nw == 0 || nfr == 0) return P;

    /* beta_k: size of friction k's row on the motions the plain constraints allow */
    double *Ap = dz(c, (size_t)npl * ne);
    for (int k = 0, r = 0; k < nc; k++)
        if (!(s->brk && s->brk[k] >= 0))
            memcpy(Ap + (size_t)r++ * ne, Ah + (size_t)k * ne, (size_t)ne * sizeof *Ap);
    Svd sp = svd(c, Ap, npl, ne);
    int rp = npl ? svd_rank(&sp, NULL_TOL, 1) : 0;
    double *Npl = svd_v(c, &sp, rp, ne - rp);
    int nnp = ne - rp;
    double *lev = dz(c, (size_t)nc), *d = dz(c, (size_t)nc);
    for (int k = 0; k < nc; k++) {
        if (!(s->brk && s->brk[k] >= 0)) { lev[k] = 3; d[k] = 1; continue; }
        double b2 = 0;
        for (int j = 0; j < nnp; j++) {
            double t = 0;
            for (int i = 0; i < ne; i++) t += Ah[(size_t)k * ne + i] * Npl[(size_t)i * nnp + j];
            b2 += t * t;
        }
        double beta = sqrt(b2) * Dn[k];      /* of the unnormalised row */
        if (s->brk[k] == 0 || beta <= NULL_TOL * Dn[k]) { lev[k] = 1; d[k] = 1; }
        else { lev[k] = 2; d[k] = sqrt(beta / s->brk[k]) / Dn[k]; }
        decided[k] = s->brk[k] == 0 || lev[k] == 2;
    }

    double *Y = dz(c, (size_t)nw * nc), *Z = eye(c, nw);
    int nz = nw;
    for (int l = 1; l <= 3 && nz > 0; l++) {
        int nL = 0;
        for (int k = 0; k < nc; k++) nL += lev[k] == l;
        if (nL == 0) continue;
        double *WZ = mul(c, W, 0, Z, 0, nc, nw, nz);
        double *WY = mul(c, W, 0, Y, 0, nc, nw, nc);
        double *M = dz(c, (size_t)nL * nz), *Rm = dz(c, (size_t)nL * nc);
        for (int k = 0, r = 0; k < nc; k++) {
            if (lev[k] != l) continue;
            for (int j = 0; j < nz; j++) M[(size_t)r * nz + j] = d[k] * WZ[(size_t)k * nz + j];
            for (int j = 0; j < nc; j++)
                Rm[(size_t)r * nc + j] = d[k] * ((j == k) + WY[(size_t)k * nc + j]);
            r++;
        }
        Svd sm = svd(c, M, nL, nz);
        int rm = svd_rank(&sm, 1e-12, 0);
        if (rm == 0) continue;
        /* T = M⁺ Rm = V_r S⁻¹ U_rᵀ Rm */
        double *UtR = mul(c, cols(c, sm.U, nL, nL, 0, rm), 1, Rm, 0, rm, nL, nc);
        for (int i = 0; i < rm; i++)
            for (int j = 0; j < nc; j++) UtR[(size_t)i * nc + j] /= sm.s[i];
        double *Vr = svd_v(c, &sm, 0, rm);
        double *T = mul(c, Vr, 0, UtR, 0, nz, rm, nc);
        double *ZT = mul(c, Z, 0, T, 0, nw, nz, nc);
        axpy(Y, -1, ZT, (size_t)nw * nc);
        double *Vn = svd_v(c, &sm, rm, nz - rm);
        Z = mul(c, Z, 0, Vn, 0, nw, nz, nz - rm);
        nz -= rm;
    }
    double *WY = mul(c, W, 0, Y, 0, nc, nw, nc);
    axpy(P, 1, WY, (size_t)nc * nc);
    return P;
}

/* NetRed.lam_free: the groups of redundant rows are the connected parts of
 * the support of the projector W Wᵀ (independent of the basis W: a split of
 * that graph would split the redundant space); within them a plain row is
 * undetermined if a redundant combination that leaves the decided frictions
 * alone still reaches it. */
static int *lam_groups(Ctx *c, const double *W, int nw, const int *decided)
{
    const NetSys *s = c->s;
    const int nc = s->nc;
    int *g = iz(c, (size_t)nc);
    if (nw == 0) return g;
    double *P = mul(c, W, 0, W, 1, nc, nw, nc);
    double *rn = dz(c, (size_t)nc);
    for (int k = 0; k < nc; k++) rn[k] = sqrt(fmax(P[(size_t)k * nc + k], 0));
    int ng = 0, *stack = iz(c, (size_t)nc);
    for (int k0 = 0; k0 < nc; k0++) {
        if (g[k0] || rn[k0] <= GROUP_TOL) continue;
        int top = 0;
        g[k0] = ++ng;
        stack[top++] = k0;
        while (top) {
            int k = stack[--top];
            for (int j = 0; j < nc; j++)
                if (!g[j] && rn[j] > GROUP_TOL &&
                    fabs(P[(size_t)k * nc + j]) > GROUP_TOL * rn[k] * rn[j]) {
                    g[j] = ng;
                    stack[top++] = j;
                }
        }
    }
    /* Wf = W Z, Z the null space of W's rows of the decided frictions */
    int nd = 0;
    for (int k = 0; k < nc; k++) nd += decided[k] != 0;
    double *Wd = dz(c, (size_t)nd * nw);
    for (int k = 0, r = 0; k < nc; k++)
        if (decided[k]) memcpy(Wd + (size_t)r++ * nw, W + (size_t)k * nw, (size_t)nw * sizeof *Wd);
    Svd sd = svd(c, Wd, nd, nw);
    int rd = nd ? svd_rank(&sd, STRUCT_TOL, 1) : 0, nf = nw - rd;
    double *Wf = mul(c, W, 0, svd_v(c, &sd, rd, nf), 0, nc, nw, nf);
    for (int k = 0; k < nc; k++) {
        if (!g[k]) continue;
        double f2 = 0;
        for (int j = 0; j < nf; j++) f2 += Wf[(size_t)k * nf + j] * Wf[(size_t)k * nf + j];
        int plain = !(s->brk && s->brk[k] >= 0);
        if (!plain || sqrt(f2) <= GROUP_TOL) g[k] = -g[k];
    }
    return g;
}

/*---- The reduction ----*/

static void reduce(Ctx *c, NetRed *r)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nl = s->nl, nc = s->nc, nu = s->nu, ncap = s->ncap, ng = s->ng;
    check_values(c);

    /* 1. Constraints: SVD of the row-normalised Alᵀ. */
    double *Ah = dz(c, (size_t)nc * ne), *Dn = dz(c, (size_t)nc), *Rh = dz(c, (size_t)nc * nu);
    for (int k = 0; k < nc; k++) {
        double n2 = 0;
        for (int j = 0; j < ne; j++) n2 += s->Al[(size_t)j * nc + k] * s->Al[(size_t)j * nc + k];
        Dn[k] = n2 > 0 ? sqrt(n2) : 1;
        for (int j = 0; j < ne; j++) Ah[(size_t)k * ne + j] = s->Al[(size_t)j * nc + k] / Dn[k];
        for (int j = 0; j < nu; j++) Rh[(size_t)k * nu + j] = s->R[(size_t)k * nu + j] / Dn[k];
    }
    Svd sa = svd(c, Ah, nc, ne);
    int mn = nc < ne ? nc : ne, rank = 0;
    double smax = mn ? sa.s[0] : 0;
    while (rank < mn && sa.s[rank] > RANK_TOL * smax) rank++;
    if (rank < mn && sa.s[rank] > NULL_TOL * smax) {
        int *f = iz(c, (size_t)nc);
        for (int j = rank; j < mn && sa.s[j] > NULL_TOL * smax; j++) {
            int *fj = flag_big(c, sa.U + j, nc, nc);
            for (int k = 0; k < nc; k++) f[k] |= fj[k];
        }
        Msg m = msg_start(c);
        msg_add(&m, "constraints ");
        msg_names(&m, s->con_name, f, nc, "constraint");
        msg_add(&m, " are nearly redundant (dependent to within %.1e): it cannot be decided "
                    "whether they lock a motion or repeat each other; make them exactly "
                    "dependent or clearly independent (check gear ratios and radii)",
                sa.s[rank] / smax);
        fail_msg(c);
    }
    const int nm = ne - rank, nw = nc - rank;
    double *N = svd_v(c, &sa, rank, nm);                 /* ne x nm: allowed motions */
    double *W = cols(c, sa.U, nc, nc, rank, nw);         /* nc x nw: redundant rows  */
    /* pinv(Âᵀ) = U_r S⁻¹ V_rᵀ (nc x ne) and pinv(Â) = its transpose */
    double *Vr = svd_v(c, &sa, 0, rank);
    double *UrS = cols(c, sa.U, nc, nc, 0, rank);
    for (int k = 0; k < nc; k++)
        for (int j = 0; j < rank; j++) UrS[(size_t)k * rank + j] /= sa.s[j];
    double *pinvT = mul(c, UrS, 0, Vr, 1, nc, rank, ne);

    /* inconsistent constraints: a redundant combination with a nonzero right side */
    double *WtR = mul(c, W, 1, Rh, 0, nw, nc, nu);
    for (int k = 0; k < nu && nw; k++) {
        double cn = colnorm(WtR, nw, nu, k), rn = colnorm(Rh, nc, nu, k);
        if (cn <= RHS_TOL * rn) continue;
        double *dir = dz(c, (size_t)nc);
        for (int i = 0; i < nc; i++)
            for (int j = 0; j < nw; j++) dir[i] += W[(size_t)i * nw + j] * WtR[(size_t)j * nu + k];
        int *f = flag_big(c, dir, nc, 1);
        Msg m = msg_start(c);
        if (count_flags(f, nc) == 1) {   /* a row with no node at all */
            msg_add(&m, "constraint ");
            msg_names(&m, s->con_name, f, nc, "constraint");
            msg_add(&m, " asks for a nonzero value between the reference and itself; "
                        "connect it to a node");
            fail_msg(c);
        }
        msg_add(&m, "constraints ");
        msg_names(&m, s->con_name, f, nc, "constraint");
        msg_add(&m, " are inconsistent: they fix the same motion to different values (two "
                    "speed or voltage sources in parallel, or rigid paths with different ratios "
                    "that are driven); remove one of them or put a spring or damper between them");
        fail_msg(c);
    }

    /* 3. Structure: dynamic directions N_d (row space of Bcᵀ N), massless N_a,
     *    damped massless N_r (row space of Bgᵀ N_a over positive dampers),
     *    undamped massless N_p. */
    double *BcN = mul(c, s->Bc, 1, N, 0, ncap, ne, nm);
    Svd s0 = svd(c, BcN, ncap, nm);
    const int nd = ncap ? svd_rank(&s0, STRUCT_TOL, 1) : 0, na = nm - nd;
    double *V0 = svd_v(c, &s0, 0, nm);
    double *Nz = mul(c, N, 0, V0, 0, ne, nm, nm);
    double *Nd = cols(c, Nz, ne, nm, 0, nd), *Na = cols(c, Nz, ne, nm, nd, na);

    int ngp = 0;
    for (int k = 0; k < ng; k++) ngp += s->gv[k] > 0;
    double *Bgt = dz(c, (size_t)ngp * ne);
    for (int k = 0, q = 0; k < ng; k++)
        if (s->gv[k] > 0) {
            for (int j = 0; j < ne; j++) Bgt[(size_t)q * ne + j] = s->Bg[(size_t)j * ng + k];
            q++;
        }
    double *BgNa = mul(c, Bgt, 0, Na, 0, ngp, ne, na);
    Svd s1 = svd(c, BgNa, ngp, na);
    const int nr = ngp ? svd_rank(&s1, STRUCT_TOL, 1) : 0, np = na - nr;
    double *V1 = svd_v(c, &s1, 0, na);
    double *Nn = mul(c, Na, 0, V1, 0, ne, na, na);
    double *Nr = cols(c, Nn, ne, na, 0, nr), *Np = cols(c, Nn, ne, na, nr, np);

    double *C = bdbt(c, s->Bc, s->cv, ne, ncap);
    double *G = bdbt(c, s->Bg, s->gv, ne, ng);
    double *CNd = mul(c, C, 0, Nd, 0, ne, ne, nd);
    double *Md = mul(c, Nd, 1, CNd, 0, nd, ne, nd);

    /* 2. Particular part e = E_p u carrying no momentum.  Where Bcᵀ E0 lies in
     *    the range of Bcᵀ N_d this is decided structurally (exactly Bcᵀ E_p = 0);
     *    otherwise the input fixes a capacitive across value and E_p is the
     *    momentum-free projection in the C metric. */
    double *E0 = mul(c, pinvT, 1, Rh, 0, ne, nc, nu);
    double *BcE0 = mul(c, s->Bc, 1, E0, 0, ncap, ne, nu);
    double *U0d = cols(c, s0.U, ncap, ncap, 0, nd);
    double *X0 = mul(c, U0d, 1, BcE0, 0, nd, ncap, nu);     /* U0dᵀ Bcᵀ E0 */
    double *res = mul(c, U0d, 0, X0, 0, ncap, nd, nu);
    for (size_t k = 0; k < (size_t)ncap * nu; k++) res[k] = BcE0[k] - res[k];
    for (int j = 0; j < nd; j++)
        for (int k = 0; k < nu; k++) X0[(size_t)j * nu + k] /= s0.s[j];
    /* X0 = S0⁻¹ U0dᵀ Bcᵀ E0 in the V0 coordinates: Bcᵀ N_d X0 = U0d U0dᵀ Bcᵀ E0 */
    double *Ep = dz(c, (size_t)ne * nu);
    int *rate = iz(c, (size_t)nu);
    double *Mi_NdCE0 = NULL;   /* M_d⁻¹ N_dᵀ C E0, only when an input needs it */
    for (int k = 0; k < nu; k++) {
        double en = colnorm(E0, ne, nu, k);
        int fixes = en > 0 && colnorm(res, ncap, nu, k) > RHS_TOL * en;
        const double *X = X0;
        if (fixes) {
            if (!s->rate_ok || !s->rate_ok[k]) {
                int *fi = iz(c, (size_t)nu), *fc = flag_big(c, res + k, ncap, nu);
                fi[k] = 1;
                Msg m = msg_start(c);
                msg_add(&m, "speed/voltage source ");
                msg_names(&m, s->in_name, fi, nu, "input");
                msg_add(&m, " fixes the across value of ");
                msg_names(&m, s->cap_name, fc, ncap, "capacitive element");
                msg_add(&m, " directly: its torque/force/current would follow the rate of its "
                            "input, which is not known here; put a damper/resistor or a "
                            "spring/inductor between them");
                fail_msg(c);
            }
            rate[k] = 1;
            if (!Mi_NdCE0)
                Mi_NdCE0 = spd_solve(c, Md, nd, mul(c, CNd, 1, E0, 0, nd, ne, nu), nu);
            X = Mi_NdCE0;
        }
        for (int i = 0; i < ne; i++) {
            double v = E0[(size_t)i * nu + k];
            for (int j = 0; j < nd; j++) v -= Nd[(size_t)i * nd + j] * X[(size_t)j * nu + k];
            Ep[(size_t)i * nu + k] = v;
        }
    }

    /* 4. Undamped massless directions: K i = H u. */
    double *Q;
    int nq;
    double *K = mul(c, Np, 1, s->AL, 0, np, ne, nl);
    if (np > 0) {
        double *H = mul(c, Np, 1, s->S, 0, np, ne, nu);
        Svd sk = svd(c, K, np, nl);
        int rk = nl ? svd_rank(&sk, STRUCT_TOL, 1) : 0;
        double *Snorm = dz(c, (size_t)nu);
        for (int k = 0; k < nu; k++) Snorm[k] = colnorm(s->S, ne, nu, k);
        /* directions with no spring: floating nodes or open sources */
        if (rk < np) {
            int nf = np - rk;
            double *Uf = cols(c, sk.U, np, np, rk, nf);
            double *Hf = mul(c, Uf, 1, H, 0, nf, np, nu);
            double *Fd = mul(c, Np, 0, Uf, 0, ne, np, nf);
            int *fn = iz(c, (size_t)ne), *fi = iz(c, (size_t)nu), open = 0;
            for (int f = 0; f < nf; f++) {
                int drives = 0;
                for (int k = 0; k < nu; k++)
                    if (fabs(Hf[(size_t)f * nu + k]) > RHS_TOL * Snorm[k]) fi[k] = drives = 1;
                if (open && !drives) continue;
                if (drives && !open) {
                    memset(fn, 0, (size_t)ne * sizeof *fn);
                    open = 1;
                }
                int *ff = flag_big(c, Fd + f, ne, nf);
                for (int j = 0; j < ne; j++) fn[j] |= ff[j];
            }
            Msg m = msg_start(c);
            if (open) {
                msg_add(&m, "torque/force/current source ");
                msg_names(&m, s->in_name, fi, nu, "input");
                msg_add(&m, count_flags(fn, ne) > 1 ? " drives nodes " : " drives node ");
                msg_names(&m, s->node_name, fn, ne, "node");
                msg_add(&m, ", where nothing can take it up (no inertia, damping, spring or "
                            "constraint): an open source; connect the node to the rest of "
                            "the network");
            } else {
                msg_add(&m, count_flags(fn, ne) > 1 ? "nodes " : "node ");
                msg_names(&m, s->node_name, fn, ne, "node");
                int pl = count_flags(fn, ne) > 1;
                msg_add(&m, pl ? " are floating" : " is floating");
                msg_add(&m, ": no inertia, damping, spring, source or constraint to the rest of "
                            "the network determines %s; connect %s, tie %s to the reference, "
                            "or add a damper", pl ? "their across values" : "its across value",
                        pl ? "them" : "it", pl ? "them" : "it");
            }
            fail_msg(c);
        }
        /* a spring whose through value an input fixes */
        double *Hk = mul(c, cols(c, sk.U, np, np, 0, rk), 1, H, 0, rk, np, nu);
        for (int k = 0; k < nu; k++) {
            if (colnorm(Hk, rk, nu, k) <= RHS_TOL * Snorm[k]) continue;
            double *ifx = dz(c, (size_t)nl);
            for (int l = 0; l < nl; l++)
                for (int j = 0; j < rk; j++)
                    ifx[l] += sk.Vt[(size_t)j * nl + l] * Hk[(size_t)j * nu + k] / sk.s[j];
            int *fl = flag_big(c, ifx, nl, 1), *fi = iz(c, (size_t)nu);
            fi[k] = 1;
            Msg m = msg_start(c);
            int pl = count_flags(fl, nl) > 1;
            msg_add(&m, pl ? "springs/inductors " : "spring/inductor ");
            msg_names(&m, s->ind_name, fl, nl, "spring");
            msg_add(&m, pl ? " are in series with torque/force/current source "
                           : " is in series with torque/force/current source ");
            msg_names(&m, s->in_name, fi, nu, "input");
            msg_add(&m, ": the source fixes its through value, so it cannot be a state; add "
                        "an inertia/mass or a damper at the node between them");
            fail_msg(c);
        }
        nq = nl - rk;
        Q = svd_v(c, &sk, rk, nq);
    } else {
        nq = nl;
        Q = eye(c, nl);
    }

    /* 5. Maps over v = (z_d, w), i = Q w. */
    const int nv = nd + nq;
    double *Pi_v = dz(c, (size_t)nl * nv);
    for (int l = 0; l < nl; l++)
        for (int j = 0; j < nq; j++) Pi_v[(size_t)l * nv + nd + j] = Q[(size_t)l * nq + j];
    double *ALQ = mul(c, s->AL, 0, Q, 0, ne, nl, nq);

    /* damped massless: N_rᵀ G N_r z_r = -N_rᵀ G (N_d z_d + E_p u) - N_rᵀ AL Q w + N_rᵀ S u */
    double *E1_v = hcat(c, Nd, nd, dz(c, (size_t)ne * nq), nq, ne);
    double *E1_u = dz(c, (size_t)ne * nu);
    memcpy(E1_u, Ep, (size_t)ne * nu * sizeof *E1_u);
    if (nr > 0) {
        double *GNr = mul(c, G, 0, Nr, 0, ne, ne, nr);
        double *Grr = mul(c, Nr, 1, GNr, 0, nr, ne, nr);
        double *rv = hcat(c, mul(c, GNr, 1, Nd, 0, nr, ne, nd), nd,
                          mul(c, Nr, 1, ALQ, 0, nr, ne, nq), nq, nr);
        for (size_t k = 0; k < (size_t)nr * nv; k++) rv[k] = -rv[k];
        double *ru = mul(c, Nr, 1, s->S, 0, nr, ne, nu);
        axpy(ru, -1, mul(c, GNr, 1, Ep, 0, nr, ne, nu), (size_t)nr * nu);
        axpy(E1_v, 1, mul(c, Nr, 0, spd_solve(c, Grr, nr, rv, nv), 0, ne, nr, nv),
             (size_t)ne * nv);
        axpy(E1_u, 1, mul(c, Nr, 0, spd_solve(c, Grr, nr, ru, nu), 0, ne, nr, nu),
             (size_t)ne * nu);
    }
    /* undamped massless: K Ld⁻¹ Kᵀ z_p = -K Ld⁻¹ ALᵀ e1 (from K i' = 0) */
    double *Pe_v = E1_v, *Qe = E1_u;
    if (np > 0) {
        double *KL = dz(c, (size_t)np * nl);
        for (int i = 0; i < np; i++)
            for (int l = 0; l < nl; l++) KL[(size_t)i * nl + l] = K[(size_t)i * nl + l] / s->Ld[l];
        double *Kp = mul(c, KL, 0, K, 1, np, nl, np);
        double *F = mul(c, KL, 0, s->AL, 1, np, nl, ne);
        double *Zv = spd_solve(c, Kp, np, mul(c, F, 0, E1_v, 0, np, ne, nv), nv);
        double *Zu = spd_solve(c, Kp, np, mul(c, F, 0, E1_u, 0, np, ne, nu), nu);
        axpy(Pe_v, -1, mul(c, Np, 0, Zv, 0, ne, np, nv), (size_t)ne * nv);
        axpy(Qe, -1, mul(c, Np, 0, Zu, 0, ne, np, nu), (size_t)ne * nu);
    }

    /* dynamics: M_d z_d' = N_dᵀ (S u - G e - AL i);  (QᵀLQ) w' = Qᵀ ALᵀ e */
    double *GPe = mul(c, G, 0, Pe_v, 0, ne, ne, nv), *GQe = mul(c, G, 0, Qe, 0, ne, ne, nu);
    double *ALPi = mul(c, s->AL, 0, Pi_v, 0, ne, nl, nv);
    double *fv = dz(c, (size_t)ne * nv), *fu = dz(c, (size_t)ne * nu);
    axpy(fv, -1, GPe, (size_t)ne * nv);
    axpy(fv, -1, ALPi, (size_t)ne * nv);
    memcpy(fu, s->S, (size_t)ne * nu * sizeof *fu);
    axpy(fu, -1, GQe, (size_t)ne * nu);
    double *Ad = spd_solve(c, Md, nd, mul(c, Nd, 1, fv, 0, nd, ne, nv), nv);
    double *Bd = spd_solve(c, Md, nd, mul(c, Nd, 1, fu, 0, nd, ne, nu), nu);
    double *QtL = dz(c, (size_t)nq * nl);
    for (int a = 0; a < nq; a++)
        for (int l = 0; l < nl; l++) QtL[(size_t)a * nl + l] = Q[(size_t)l * nq + a] * s->Ld[l];
    double *QLQ = mul(c, QtL, 0, Q, 0, nq, nl, nq);
    double *Aw = spd_solve(c, QLQ, nq, mul(c, ALQ, 1, Pe_v, 0, nq, ne, nv), nv);
    double *Bw = spd_solve(c, QLQ, nq, mul(c, ALQ, 1, Qe, 0, nq, ne, nu), nu);

    /* lam from the node balance: Al lam = f - C N_d z_d' - C E_p u' */
    int *decided = iz(c, (size_t)nc);
    double *Lmap = mul(c, load_share(c, W, nw, Ah, Dn, decided), 0, pinvT, 0, nc, nc, ne);
    int *lam_free = lam_groups(c, W, nw, decided);
    for (int k = 0; k < nc; k++)
        for (int j = 0; j < ne; j++) Lmap[(size_t)k * ne + j] /= Dn[k];
    axpy(fv, -1, mul(c, CNd, 0, Ad, 0, ne, nd, nv), (size_t)ne * nv);
    axpy(fu, -1, mul(c, CNd, 0, Bd, 0, ne, nd, nu), (size_t)ne * nu);
    double *CEp = mul(c, C, 0, Ep, 0, ne, ne, nu);
    double *Pl_v = mul(c, Lmap, 0, fv, 0, nc, ne, nv);
    double *Ql = mul(c, Lmap, 0, fu, 0, nc, ne, nu);
    double *Qld = mul(c, Lmap, 0, CEp, 0, nc, ne, nu);
    for (size_t k = 0; k < (size_t)nc * nu; k++) Qld[k] = -Qld[k];
    for (int i = 0; i < nc; i++)
        for (int k = 0; k < nu; k++)
            if (!rate[k]) Qld[(size_t)i * nu + k] = 0;   /* C E_p is rounding there */

    /* 6. Projection (energy metric). */
    double *Te_v = dz(c, (size_t)nv * ne), *Ti_v = dz(c, (size_t)nv * nl);
    double *TeD = spd_solve(c, Md, nd, transpose(c, CNd, ne, nd), ne);
    memcpy(Te_v, TeD, (size_t)nd * ne * sizeof *Te_v);
    double *TiW = spd_solve(c, QLQ, nq, QtL, nl);
    memcpy(Ti_v + (size_t)nd * nl, TiW, (size_t)nq * nl * sizeof *Ti_v);

    /* 7. Physical coordinates: x_d = across values of pivot nodes (preferring
     *    nodes with a grounded capacitive element that the state alone fixes),
     *    x_w = chosen spring through values.  Only where an input needs its
     *    rate (it moves every node of a dynamic direction) or capacitors all
     *    float can a pivot's across value carry more than the state: x_k is
     *    then the part of e_idx[k] that the state carries. */
    int *cls = iz(c, (size_t)(ne > nl ? ne : nl));
    for (int j = 0; j < ne; j++) {
        int gcap = 0, cap = 0, pure = 1;
        for (int b = 0; b < ncap; b++) {
            if (s->Bc[(size_t)j * ncap + b] == 0) continue;
            cap = 1;
            int others = 0;
            for (int i = 0; i < ne; i++) others += i != j && s->Bc[(size_t)i * ncap + b] != 0;
            gcap |= !others;
        }
        for (int a = 0; a < na && pure; a++) pure = fabs(Na[(size_t)j * na + a]) <= STRUCT_TOL;
        for (int k = 0; k < nu && pure; k++)
            pure = !rate[k] || fabs(Ep[(size_t)j * nu + k]) <= RHS_TOL * colnorm(Ep, ne, nu, k);
        cls[j] = pure ? (gcap ? 0 : 1) : (cap ? 2 : 3);
    }
    int *pd = pick_rows(c, Nd, ne, nd, cls, 4);
    for (int l = 0; l < nl; l++) cls[l] = 0;
    int *pw = pick_rows(c, Q, nl, nq, cls, 1);
    double *T = dz(c, (size_t)nv * nv);
    for (int a = 0; a < nd; a++)
        memcpy(T + (size_t)a * nv, Nd + (size_t)pd[a] * nd, (size_t)nd * sizeof *T);
    for (int a = 0; a < nq; a++)
        memcpy(T + (size_t)(nd + a) * nv + nd, Q + (size_t)pw[a] * nq, (size_t)nq * sizeof *T);
    double *Tinv = inverse(c, T, nv);

    /* assemble the outputs in x = T v */
    double *A_v = dz(c, (size_t)nv * nv), *B_v = dz(c, (size_t)nv * nu);
    memcpy(A_v, Ad, (size_t)nd * nv * sizeof *A_v);
    memcpy(A_v + (size_t)nd * nv, Aw, (size_t)nq * nv * sizeof *A_v);
    memcpy(B_v, Bd, (size_t)nd * nu * sizeof *B_v);
    memcpy(B_v + (size_t)nd * nu, Bw, (size_t)nq * nu * sizeof *B_v);

    r->nx = nv; r->ne = ne; r->nl = nl; r->nc = nc; r->nu = nu;
    struct { double **dst; double *src; size_t n; } o[] = {
        { &r->A, mul(c, mul(c, T, 0, A_v, 0, nv, nv, nv), 0, Tinv, 0, nv, nv, nv), (size_t)nv * nv },
        { &r->B, mul(c, T, 0, B_v, 0, nv, nv, nu), (size_t)nv * nu },
        { &r->Pe, mul(c, Pe_v, 0, Tinv, 0, ne, nv, nv), (size_t)ne * nv },
        { &r->Qe, Qe, (size_t)ne * nu },
        { &r->Pi, mul(c, Pi_v, 0, Tinv, 0, nl, nv, nv), (size_t)nl * nv },
        { &r->Qi, dz(c, (size_t)nl * nu), (size_t)nl * nu },
        { &r->Pl, mul(c, Pl_v, 0, Tinv, 0, nc, nv, nv), (size_t)nc * nv },
        { &r->Ql, Ql, (size_t)nc * nu },
        { &r->Qld, Qld, (size_t)nc * nu },
        { &r->Te, mul(c, T, 0, Te_v, 0, nv, nv, ne), (size_t)nv * ne },
        { &r->Ti, mul(c, T, 0, Ti_v, 0, nv, nv, nl), (size_t)nv * nl },
    };
    for (size_t k = 0; k < sizeof o / sizeof o[0]; k++) {
        *o[k].dst = out_alloc(c, o[k].n, sizeof(double));
        memcpy(*o[k].dst, o[k].src, o[k].n * sizeof(double));
    }
    r->needs_rate = out_alloc(c, (size_t)nu, sizeof(int));
    memcpy(r->needs_rate, rate, (size_t)nu * sizeof(int));
    r->lam_free = out_alloc(c, (size_t)nc, sizeof(int));
    memcpy(r->lam_free, lam_free, (size_t)nc * sizeof(int));
    r->kind = out_alloc(c, (size_t)nv + 1, 1);
    r->idx = out_alloc(c, (size_t)nv, sizeof(int));
    for (int a = 0; a < nv; a++) {
        r->kind[a] = a < nd ? 'e' : 'i';
        r->idx[a] = a < nd ? pd[a] : pw[a - nd];
    }
}

/* setjmp lives here, where no local changes before a longjmp comes back */
static int run(Ctx *c, NetRed *r)
{
    if (setjmp(c->fail)) return -1;
    reduce(c, r);
    return 0;
}

/* Entries of an output map (rows x cols, row-major) that are round-off of
 * the factorizations, below 1e-13 of the largest in their column, are set to
 * exactly zero: a node held still by a constraint then reads exactly 0, not
 * 1e-17 (which a scope would draw at full scale). */
static void flush_noise(double *M, int rows, int cols)
{
    if (!M)
        return;
    for (int k = 0; k < cols; k++) {
        double big = 0;
        for (int j = 0; j < rows; j++)
            big = fmax(big, fabs(M[(size_t)j * cols + k]));
        for (int j = 0; j < rows; j++)
            if (fabs(M[(size_t)j * cols + k]) < 1e-13 * big)
                M[(size_t)j * cols + k] = 0;
    }
}

int netla_reduce(const NetSys *s, NetRed *r, char *err, size_t errlen)
{
    memset(r, 0, sizeof *r);
    if (err && errlen) err[0] = 0;
    Ctx *c = calloc(1, sizeof *c);
    if (!c) {
        if (err && errlen) snprintf(err, errlen, "network reduction: out of memory");
        return -1;
    }
    c->err = err;
    c->errlen = errlen;
    c->s = s;
    int rc = run(c, r);
    arena_free(c);
    free(c);
    if (rc) {
        netla_free(r);
        return rc;
    }
    flush_noise(r->Pe, r->ne, r->nx);
    flush_noise(r->Qe, r->ne, r->nu);
    flush_noise(r->Pi, r->nl, r->nx);
    flush_noise(r->Qi, r->nl, r->nu);
    flush_noise(r->Pl, r->nc, r->nx);
    flush_noise(r->Ql, r->nc, r->nu);
    flush_noise(r->Qld, r->nc, r->nu);
    return 0;
}

void netla_free(NetRed *r)
{
    if (!r) return;
    free(r->A); free(r->B); free(r->Pe); free(r->Qe); free(r->Pi); free(r->Qi);
    free(r->Pl); free(r->Ql); free(r->Qld); free(r->Te); free(r->Ti);
    free(r->needs_rate); free(r->kind); free(r->idx); free(r->lam_free);
    memset(r, 0, sizeof *r);
}
