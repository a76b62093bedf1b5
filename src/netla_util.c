/* netla_util.c: the scratch arena, messages in a domain's words and the
 * dense linear algebra of the network reduction (netla_int.h).
 * SPDX-License-Identifier: MIT */
#include "netla_int.h"

#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/*---- arena and unwinding ----*/

struct Chunk {
    struct Chunk *next;
    size_t cap, used;   /* in doubles */
    double data[];
};

_Noreturn void fail_oom(Ctx *c)
{
    if (c->err && c->errlen)
        snprintf(c->err, c->errlen, "network reduction: out of memory");
    longjmp(c->fail, 1);
}

_Noreturn void fail_msg(Ctx *c) { longjmp(c->fail, 1); }

double *dz(Ctx *c, size_t n)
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

int *iz(Ctx *c, size_t n)
{
    /* ints in double-sized slots keep the arena single-typed and aligned */
    return (int *)(void *)dz(c, (n * sizeof(int) + sizeof(double) - 1) / sizeof(double));
}

void arena_free(Ctx *c)
{
    while (c->chunks) {
        Chunk *n = c->chunks->next;
        free(c->chunks);
        c->chunks = n;
    }
}

void *out_alloc(Ctx *c, size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) fail_oom(c);
    return p;
}

/*---- words ----*/

static const Words word_tab[] = {
    [NETLA_DOM_GENERIC] = { "across value", "through value", "inertia/mass/capacitor", "spring/inductor",
                            "damper/resistor", "speed/voltage source", "torque/force/current source",
                            "motion" },
    [NETLA_DOM_ELEC] = { "voltage", "current", "capacitor", "inductor", "resistor", "voltage source",
                         "current source", "voltage" },
    [NETLA_DOM_ROT] = { "speed", "torque", "inertia", "spring", "damper", "speed source", "torque source",
                        "motion" },
    [NETLA_DOM_TRANS] = { "speed", "force", "mass", "spring", "damper", "speed source", "force source",
                          "motion" },
};

const Words *words(int dom)
{
    return dom >= 0 && dom < (int)(sizeof word_tab / sizeof word_tab[0]) ? &word_tab[dom]
                                                                        : &word_tab[NETLA_DOM_GENERIC];
}

int dom_of(int cur, const unsigned char *dom, const int *flag, int n)
{
    for (int k = 0; k < n; k++) {
        if (flag && !flag[k]) continue;
        int d = dom ? dom[k] : NETLA_DOM_GENERIC;
        if (cur < 0) cur = d;
        else if (cur != d) cur = NETLA_DOM_GENERIC;
    }
    return cur;
}

/*---- messages ----*/

Msg msg_start(Ctx *c)
{
    Msg m = { c->err, c->errlen, 0 };
    if (m.p && m.cap) m.p[0] = 0;
    return m;
}

void msg_add(Msg *m, const char *fmt, ...)
{
    if (!m->p || m->cap == 0 || m->len + 1 >= m->cap) return;
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(m->p + m->len, m->cap - m->len, fmt, ap);
    va_end(ap);
    if (n > 0) m->len += (size_t)n < m->cap - m->len ? (size_t)n : m->cap - m->len - 1;
}

void msg_name1(Msg *m, const char *const *names, int k, const char *fallback)
{
    if (names && names[k]) msg_add(m, "'%s'", names[k]);
    else msg_add(m, "%s %d", fallback, k + 1);
}

static int is_repeat(const char *const *names, const int *flag, int k)
{
    const char *nk = names ? names[k] : NULL;
    for (int j = 0; j < k && nk; j++)
        if (flag[j] && names[j] && strcmp(nk, names[j]) == 0) return 1;
    return 0;
}

void msg_names(Msg *m, const char *const *names, const int *flag, int n, const char *fallback)
{
    int total = 0, done = 0;
    for (int k = 0; k < n; k++)
        total += flag[k] && !is_repeat(names, flag, k);
    for (int k = 0; k < n; k++) {
        if (!flag[k] || is_repeat(names, flag, k)) continue;
        if (done) msg_add(m, done == total - 1 ? " and " : ", ");
        msg_name1(m, names, k, fallback);
        done++;
    }
}

int count_flags(const int *flag, int n)
{
    int t = 0;
    for (int k = 0; k < n; k++) t += flag[k] != 0;
    return t;
}

int *flag_big(Ctx *c, const double *v, int n, int st)
{
    int *f = iz(c, (size_t)n);
    double mx = 0;
    for (int k = 0; k < n; k++) mx = fmax(mx, fabs(v[(size_t)k * st]));
    for (int k = 0; k < n; k++) f[k] = mx > 0 && fabs(v[(size_t)k * st]) > NAME_TOL * mx;
    return f;
}

/*---- dense linear algebra ----*/

double *mul(Ctx *c, const double *A, int ta, const double *B, int tb, int m, int k, int n)
{
    double *C = dz(c, (size_t)m * n);
    if (m == 0 || n == 0 || k == 0) return C;
    cblas_dgemm(CblasRowMajor, ta ? CblasTrans : CblasNoTrans, tb ? CblasTrans : CblasNoTrans, m, n, k,
                1.0, A, ta ? m : k, B, tb ? k : n, 0.0, C, n);
    return C;
}

void axpy(double *A, double s, const double *B, size_t n)
{
    for (size_t k = 0; k < n; k++) A[k] += s * B[k];
}

double *cols(Ctx *c, const double *A, int m, int n, int j0, int nj)
{
    double *B = dz(c, (size_t)m * nj);
    for (int i = 0; i < m && nj > 0; i++)
        memcpy(B + (size_t)i * nj, A + (size_t)i * n + j0, (size_t)nj * sizeof *B);
    return B;
}

double *transpose(Ctx *c, const double *A, int m, int n)
{
    double *B = dz(c, (size_t)m * n);
    for (int i = 0; i < m; i++)
        for (int j = 0; j < n; j++) B[(size_t)j * m + i] = A[(size_t)i * n + j];
    return B;
}

double *hcat(Ctx *c, const double *A, int na, const double *B, int nb, int m)
{
    double *D = dz(c, (size_t)m * (na + nb));
    for (int i = 0; i < m; i++) {
        if (na) memcpy(D + (size_t)i * (na + nb), A + (size_t)i * na, (size_t)na * sizeof *D);
        if (nb) memcpy(D + (size_t)i * (na + nb) + na, B + (size_t)i * nb, (size_t)nb * sizeof *D);
    }
    return D;
}

double *eye(Ctx *c, int n)
{
    double *Id = dz(c, (size_t)n * n);
    for (int k = 0; k < n; k++) Id[(size_t)k * n + k] = 1;
    return Id;
}

/* An incidence column has a few nonzero entries: gather them first, so the
 * cost is the number of entries, not m² per branch. */
double *bdbt(Ctx *c, const double *B, const double *v, int m, int n)
{
    double *M = dz(c, (size_t)m * m);
    int *nz = iz(c, (size_t)m);
    for (int l = 0; l < n; l++) {
        if (v[l] == 0) continue;
        int cnt = 0;
        for (int i = 0; i < m; i++)
            if (B[(size_t)i * n + l] != 0) nz[cnt++] = i;
        for (int a = 0; a < cnt; a++) {
            double ba = B[(size_t)nz[a] * n + l] * v[l];
            for (int b = 0; b < cnt; b++) M[(size_t)nz[a] * m + nz[b]] += ba * B[(size_t)nz[b] * n + l];
        }
    }
    return M;
}

double colnorm(const double *A, int m, int n, int j)
{
    double s = 0;
    for (int i = 0; i < m; i++) s += A[(size_t)i * n + j] * A[(size_t)i * n + j];
    return sqrt(s);
}

_Noreturn void fail_numeric(Ctx *c, const char *what)
{
    Msg m = msg_start(c);
    const NetSys *s = c->s;
    int d = dom_of(dom_of(-1, s->cap_dom, NULL, s->ncap), s->ind_dom, NULL, s->nl);
    const Words *w = words(d < 0 ? NETLA_DOM_GENERIC : d);
    msg_add(&m, "network reduction failed (%s): element values span more than double "
                "precision can resolve; check for extreme %s, %s or %s values",
            what, w->cap, w->ind, w->cond);
    fail_msg(c);
}

Svd svd(Ctx *c, const double *A, int m, int n, int want_u)
{
    Svd o = { want_u ? eye(c, m) : NULL, dz(c, (size_t)(m < n ? m : n)), eye(c, n), m, n };
    if (m == 0 || n == 0) return o;
    double *a = dz(c, (size_t)m * n);
    memcpy(a, A, (size_t)m * n * sizeof *a);
    int mn = m < n ? m : n;
    double *sup = dz(c, (size_t)mn), udummy = 0;
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, want_u ? 'A' : 'N', 'A', m, n, a, n, o.s,
                                     want_u ? o.U : &udummy, want_u ? m : 1, o.Vt, n, sup);
    if (info != 0) fail_numeric(c, "SVD did not converge");
    return o;
}

int svd_rank(const Svd *o, double tol, double lo)
{
    int mn = o->m < o->n ? o->m : o->n, r = 0;
    double smax = mn ? o->s[0] : 0;
    while (r < mn && o->s[r] > tol * fmax(lo, smax)) r++;
    return r;
}

double *svd_v(Ctx *c, const Svd *o, int j0, int nj)
{
    double *V = dz(c, (size_t)o->n * nj);
    for (int i = 0; i < o->n; i++)
        for (int j = 0; j < nj; j++) V[(size_t)i * nj + j] = o->Vt[(size_t)(j0 + j) * o->n + i];
    return V;
}

double *spd_solve(Ctx *c, const double *M, int n, const double *B, int k)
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

double *inverse(Ctx *c, const double *A, int n)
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

/* Modified Gram–Schmidt with pivoting: every pick removes the new basis
 * vector from the residuals of all remaining rows, so a pick costs O(m n)
 * and the rows' residual norms are always current. */
int *pick_rows(Ctx *c, const double *A, int m, int n, const int *cls, int ncls)
{
    int *piv = iz(c, (size_t)n), *used = iz(c, (size_t)m), got = 0;
    double *res = dz(c, (size_t)m * n), *nrm = dz(c, (size_t)m), *q = dz(c, (size_t)n);
    memcpy(res, A, (size_t)m * n * sizeof *res);
    for (int i = 0; i < m; i++) nrm[i] = colnorm(res + (size_t)i * n, 1, n, 0);
    for (int cl = 0; cl < ncls && got < n; cl++) {
        while (got < n) {
            int best = -1;
            double bn = 0;
            for (int i = 0; i < m; i++)
                if (!used[i] && cls[i] == cl && nrm[i] > bn) bn = nrm[i], best = i;
            if (best < 0 || bn <= NAME_TOL) break;
            const double *rb = res + (size_t)best * n;
            for (int j = 0; j < n; j++) q[j] = rb[j] / bn;
            used[best] = 1;
            piv[got++] = best;
            for (int i = 0; i < m; i++) {
                if (used[i]) continue;
                double *ri = res + (size_t)i * n, d = 0, s2 = 0;
                for (int j = 0; j < n; j++) d += ri[j] * q[j];
                for (int j = 0; j < n; j++) {
                    ri[j] -= d * q[j];
                    s2 += ri[j] * ri[j];
                }
                nrm[i] = sqrt(s2);
            }
        }
    }
    if (got < n) fail_numeric(c, "no set of physical coordinates");
    return piv;
}
