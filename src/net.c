/* net.c: physical networks, between the blocks' stamps and the linear algebra
 * of netla.c.  net_compile groups the physical blocks into connected
 * networks and stamps each once to learn its probes, inputs and internal
 * nodes; per topology (the modes of all its elements) every element is
 * stamped again into a NetSys, reduced by netla_reduce and cached together
 * with the row vectors of its probes.  A topology change goes through the
 * full (e, i) of the old topology, so the projection onto the new one
 * conserves momentum and charge (DESIGN.md, appendix).
 * SPDX-License-Identifier: MIT */
#include "net.h"

#include <lapacke.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A user's initial value counts as moved by the projection beyond this
 * fraction of the largest initial value of its network. */
#define MOVED_TOL 1e-6

/*---- growable arrays ----*/

static void *grow(void *p, int *cap, int need, size_t size)
{
    if (need <= *cap)
        return p;
    int nc = *cap ? *cap : 8;
    while (nc < need)
        nc *= 2;
    void *q = realloc(p, (size_t)nc * size);
    if (!q) {
        fputs("flange: out of memory\n", stderr);
        abort();
    }
    *cap = nc;
    return q;
}

/* Append one zeroed element to arr (count n, capacity cap); its address. */
#define PUSH(arr, n, cap) \
    ((arr) = grow((arr), &(cap), (n) + 1, sizeof *(arr)), memset(&(arr)[n], 0, sizeof *(arr)), &(arr)[(n)++])

static void *xcalloc(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) {
        fputs("flange: out of memory\n", stderr);
        abort();
    }
    return p;
}

static char *xstrdup(const char *s)
{
    char *d = strdup(s);
    if (!d) {
        fputs("flange: out of memory\n", stderr);
        abort();
    }
    return d;
}

/*---- what one stamp of all elements produced ----*/

typedef struct { int a, b, owner; double v, v0; } Branch;     /* cap, cond, ind */
typedef struct { int a, b, u, owner; double k, k0; } Source;  /* u: network input, 0 = none */
typedef struct { int t0, nt, u, owner; double k, k0, brk; } Constraint;
typedef struct { int node; double coef; } CTerm;
typedef struct { int probe; char kind; int idx; double coef; } PTerm;   /* kind: e i l s k */
typedef struct { int elem, key, node; } Extra;   /* lazily numbered node */

struct NetBuild {
    Net      *n;
    int       learning;     /* the first stamp: may add nodes and inputs */
    int       failed;
    int       elem;         /* the element stamping now */
    BlockCtx *b;
    int       e_nind, e_nprobe;   /* its counts so far */
    Branch   *cap, *cond, *ind;
    int       ncap, ncond, nind, ccap, ccond, cind;
    Source   *src;        int nsrc, csrc;
    Constraint *con;      int ncon, ccon;
    CTerm    *ct;         int nct, cct;
    PTerm    *pt;         int npt, cpt;
};

typedef struct Topo {
    int     *key;
    uint64_t hash;
    NetRed   r;
    double  *cx, *cu, *cud;     /* probe rows: n_probe x nx, x nu, x nu */
} Topo;

typedef struct Impl {
    Model    *m;
    int      *port0;      /* per element: its first entry in port_node */
    int      *port_node;  /* per port: local node, -1 reference, -2 numbered on use */
    Extra    *extra;  int n_extra, c_extra;
    int      *e_nind;     /* per element: inductive branches of its first stamp */
    int       nkey;
    int      *key;        /* scratch: the current modes */
    Topo    **topo;   int n_topo, c_topo;
    Topo     *cur;
    double   *u, *ud, *e, *i, *xd;   /* scratch */
    NetBuild  nb;
} Impl;

/*---- terminals and inputs ----*/

static int nb_fail(NetBuild *nb, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int nb_fail(NetBuild *nb, const char *fmt, ...)
{
    if (!nb->failed) {
        char msg[512];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        blk_error(nb->b, "%s (library bug)", msg);
    }
    nb->failed = 1;
    return -1;
}

static int add_node(Net *n, const char *name)
{
    int j = n->n_nodes++;
    n->node_name = realloc(n->node_name, (size_t)n->n_nodes * sizeof *n->node_name);
    if (!n->node_name)
        abort();
    n->node_name[j] = xstrdup(name);
    return j;
}

/* Internal nodes and floating ports get a node when a stamp first uses them,
 * so an unused floating flange is no floating node. */
static int extra_node(NetBuild *nb, int key)
{
    Impl *im = nb->n->impl;
    for (int k = 0; k < im->n_extra; k++)
        if (im->extra[k].elem == nb->elem && im->extra[k].key == key)
            return im->extra[k].node;
    if (!nb->learning)
        return nb_fail(nb, "its stamp uses %s %d, which its first stamp did not",
                       key >= NB_INNER(0) ? "internal node" : "floating port",
                       key >= NB_INNER(0) ? key - NB_INNER(0) : key);
    char name[512];
    if (key >= NB_INNER(0))
        snprintf(name, sizeof name, "%s (internal node %d)", nb->b->path, key - NB_INNER(0));
    else
        snprintf(name, sizeof name, "%s.%s (not connected)", nb->b->path, nb->b->type->phys[key].name);
    Extra *x = PUSH(im->extra, im->n_extra, im->c_extra);
    x->elem = nb->elem;
    x->key = key;
    x->node = add_node(nb->n, name);
    return x->node;
}

/* Network node of a stamp terminal: >= 0, or -1 for the reference; -2 after
 * an error. */
static int term_node(NetBuild *nb, int t)
{
    if (nb->failed)
        return -2;
    if (t == NB_REF)
        return -1;
    const BlockCtx *b = nb->b;
    Impl *im = nb->n->impl;
    if (t >= 0 && t < b->n_phys) {
        int j = im->port_node[im->port0[nb->elem] + t];
        return j == -2 ? extra_node(nb, t) : j;
    }
    if (t >= NB_INNER(0))
        return extra_node(nb, t);
    nb_fail(nb, "its stamp uses terminal %d, which is neither a port nor an internal node", t);
    return -2;
}

/* Network input index of signal input `in` of the stamping block; 0 for none. */
static int net_input(NetBuild *nb, int in)
{
    if (in < 0 || nb->failed)
        return 0;
    Net *n = nb->n;
    if (in >= nb->b->n_in)
        return nb_fail(nb, "its stamp uses signal input %d, which it does not have", in), 0;
    for (int k = 1; k < n->nu; k++)
        if (n->in_blk[k] == nb->b && n->in_port[k] == in)
            return k;
    if (!nb->learning)
        return nb_fail(nb, "its stamp uses input '%s' only in some of its modes", nb->b->in[in].name), 0;
    int k = n->nu++;
    n->in_blk = realloc(n->in_blk, (size_t)n->nu * sizeof *n->in_blk);
    n->in_port = realloc(n->in_port, (size_t)n->nu * sizeof *n->in_port);
    if (!n->in_blk || !n->in_port)
        abort();
    n->in_blk[k] = nb->b;
    n->in_port[k] = in;
    return k;
}

/*---- the builder API of blocks/block.h ----*/

static void branch(NetBuild *nb, Branch **arr, int *cnt, int *cap, int a, int b, double v, double v0)
{
    int na = term_node(nb, a), nbn = term_node(nb, b);
    if (na == -2 || nbn == -2)
        return;
    Branch *br = PUSH(*arr, *cnt, *cap);
    br->a = na;
    br->b = nbn;
    br->v = v;
    br->v0 = v0;
    br->owner = nb->elem;
}

void nb_cap(NetBuild *nb, int a, int b, double c, double v0)
{
    branch(nb, &nb->cap, &nb->ncap, &nb->ccap, a, b, c, v0);
}

void nb_cond(NetBuild *nb, int a, int b, double g)
{
    branch(nb, &nb->cond, &nb->ncond, &nb->ccond, a, b, g, 0);
}

int nb_ind(NetBuild *nb, int a, int b, double L, double i0)
{
    branch(nb, &nb->ind, &nb->nind, &nb->cind, a, b, L, i0);
    if (nb->failed)
        return -1;
    nb->e_nind++;
    return nb->nind - 1;
}

int nb_src(NetBuild *nb, int a, int b, int in, double k, double k0)
{
    int na = term_node(nb, a), nbn = term_node(nb, b), u = net_input(nb, in);
    if (nb->failed)
        return -1;
    Source *s = PUSH(nb->src, nb->nsrc, nb->csrc);
    s->a = na;
    s->b = nbn;
    s->u = u;
    s->k = u ? k : 0;
    s->k0 = k0;
    s->owner = nb->elem;
    return nb->nsrc - 1;
}

int nb_con(NetBuild *nb, int n, const int *term, const double *coef, int in, double k, double k0)
{
    int u = net_input(nb, in);
    int t0 = nb->nct;
    for (int j = 0; j < n && !nb->failed; j++) {
        int node = term_node(nb, term[j]);
        if (node >= 0 && coef[j] != 0) {
            CTerm *t = PUSH(nb->ct, nb->nct, nb->cct);
            t->node = node;
            t->coef = coef[j];
        }
    }
    if (nb->failed)
        return -1;
    Constraint *c = PUSH(nb->con, nb->ncon, nb->ccon);
    c->t0 = t0;
    c->nt = nb->nct - t0;
    c->u = u;
    c->k = u ? k : 0;
    c->k0 = k0;
    c->brk = -1;
    c->owner = nb->elem;
    return nb->ncon - 1;
}

void nb_con_limit(NetBuild *nb, int con, double brk)
{
    if (nb->failed)
        return;
    if (con < 0 || con >= nb->ncon || nb->con[con].owner != nb->elem || !(brk >= 0)) {
        nb_fail(nb, "nb_con_limit: bad constraint %d or limit %g", con, brk);
        return;
    }
    nb->con[con].brk = brk;
}

int nb_probe(NetBuild *nb) { return nb->failed ? 0 : nb->e_nprobe++; }

static void pterm(NetBuild *nb, int p, char kind, int idx, double coef)
{
    if (nb->failed)
        return;
    if (p < 0 || p >= nb->e_nprobe) {
        nb_fail(nb, "its stamp writes probe %d before declaring it", p);
        return;
    }
    PTerm *t = PUSH(nb->pt, nb->npt, nb->cpt);
    t->probe = nb->b->probe0 + p;
    t->kind = kind;
    t->idx = idx;
    t->coef = coef;
}

void nb_pe(NetBuild *nb, int p, int term, double coef)
{
    int node = term_node(nb, term);
    if (node >= 0)
        pterm(nb, p, 'e', node, coef);
}

void nb_pi(NetBuild *nb, int p, int ind, double coef)
{
    if (!nb->failed && (ind < 0 || ind >= nb->nind || nb->ind[ind].owner != nb->elem))
        nb_fail(nb, "nb_pi: bad inductive branch %d", ind);
    pterm(nb, p, 'i', ind, coef);
}

void nb_pl(NetBuild *nb, int p, int con, double coef)
{
    if (!nb->failed && (con < 0 || con >= nb->ncon || nb->con[con].owner != nb->elem))
        nb_fail(nb, "nb_pl: bad constraint %d", con);
    pterm(nb, p, 'l', con, coef);
}

void nb_ps(NetBuild *nb, int p, int src, double coef)
{
    if (!nb->failed && (src < 0 || src >= nb->nsrc || nb->src[src].owner != nb->elem))
        nb_fail(nb, "nb_ps: bad source %d", src);
    pterm(nb, p, 's', src, coef);
}

void nb_pk(NetBuild *nb, int p, double k0) { pterm(nb, p, 'k', 0, k0); }

/*---- stamping ----*/

static int stamp_all(Net *n, int learning)
{
    Impl *im = n->impl;
    NetBuild *nb = &im->nb;
    nb->learning = learning;
    nb->failed = 0;
    nb->ncap = nb->ncond = nb->nind = nb->nsrc = nb->ncon = nb->nct = nb->npt = 0;
    int probes = 0;
    for (int e = 0; e < n->n_elem; e++) {
        BlockCtx *b = n->elem[e];
        nb->elem = e;
        nb->b = b;
        nb->e_nind = nb->e_nprobe = 0;
        if (learning)
            b->probe0 = probes;
        if (b->type->stamp(b, nb) != 0 || nb->failed)
            return -1;
        if (learning) {
            b->n_probes = nb->e_nprobe;
            im->e_nind[e] = nb->e_nind;
        } else if (nb->e_nprobe != b->n_probes || nb->e_nind != im->e_nind[e])
            return blk_error(b, "declares %d probes and %d inductive branches in this mode but %d and %d in "
                             "its first one (library bug)", nb->e_nprobe, nb->e_nind, b->n_probes, im->e_nind[e]);
        probes += nb->e_nprobe;
    }
    if (learning)
        n->n_probe = probes;
    return 0;
}

/*---- inputs ----*/

static const OutPort *driver(const Net *n, int k)
{
    const InPort *p = &n->in_blk[k]->in[n->in_port[k]];
    return p->src_blk < 0 ? NULL : &n->in_blk[k]->m->blk[p->src_blk].out[p->src_port];
}

/* u (and u', 0 where unknown) as the driving outputs hold them now. */
static void read_inputs(const Net *n, double *u, double *ud)
{
    u[0] = 1;
    if (ud)
        ud[0] = 0;
    for (int k = 1; k < n->nu; k++) {
        const OutPort *o = driver(n, k);
        u[k] = o ? o->y[0] : 0;
        if (ud)
            ud[k] = o && o->rate_ok ? o->ydot[0] : 0;
    }
}

/*---- small dense helpers (row-major) ----*/

/* y (+)= A x, A rows x cols */
static void gemv(const double *A, int rows, int cols, const double *x, double *y, int add)
{
    for (int r = 0; r < rows; r++) {
        double s = add ? y[r] : 0;
        for (int c = 0; c < cols; c++)
            s += A[(size_t)r * cols + c] * x[c];
        y[r] = s;
    }
}

static void axpy(double *y, double a, const double *x, int n)
{
    for (int k = 0; k < n; k++)
        y[k] += a * x[k];
}

/*---- topologies ----*/

static void fill_key(const Net *n, int *key)
{
    for (int e = 0, j = 0; e < n->n_elem; e++)
        for (int k = 0; k < n->elem[e]->nmode; k++)
            key[j++] = n->elem[e]->mode[k];
}

static uint64_t key_hash(const int *key, int n)
{
    uint64_t h = 1469598103934665603u;
    for (int k = 0; k < n; k++) {
        h ^= (uint64_t)(unsigned)key[k];
        h *= 1099511628211u;
    }
    return h;
}

static void topo_free(Topo *t)
{
    if (!t)
        return;
    netla_free(&t->r);
    free(t->key);
    free(t->cx);
    free(t->cu);
    free(t->cud);
    free(t);
}

/* Probe p = cx x + cu u + cud u' in topology t, from the terms of the stamp
 * that built it (still in the NetBuild). */
static void probe_rows(Net *n, Topo *t, const int *colmap)
{
    const NetBuild *nb = &((Impl *)n->impl)->nb;
    const NetRed *r = &t->r;
    int nx = r->nx, nu = n->nu;
    t->cx = xcalloc((size_t)n->n_probe * nx, sizeof(double));
    t->cu = xcalloc((size_t)n->n_probe * nu, sizeof(double));
    t->cud = xcalloc((size_t)n->n_probe * nu, sizeof(double));
    for (int k = 0; k < nb->npt; k++) {
        const PTerm *p = &nb->pt[k];
        double *cx = t->cx + (size_t)p->probe * nx, *cu = t->cu + (size_t)p->probe * nu;
        double *cud = t->cud + (size_t)p->probe * nu;
        int j = p->idx;
        switch (p->kind) {
        case 'e':
            axpy(cx, p->coef, r->Pe + (size_t)j * nx, nx);
            axpy(cu, p->coef, r->Qe + (size_t)j * nu, nu);
            break;
        case 'i':
            axpy(cx, p->coef, r->Pi + (size_t)j * nx, nx);
            axpy(cu, p->coef, r->Qi + (size_t)j * nu, nu);
            break;
        case 'l':
            if ((j = colmap[j]) < 0)
                break;     /* a constraint that joins a node to itself carries nothing */
            axpy(cx, p->coef, r->Pl + (size_t)j * nx, nx);
            axpy(cu, p->coef, r->Ql + (size_t)j * nu, nu);
            axpy(cud, p->coef, r->Qld + (size_t)j * nu, nu);
            break;
        case 's':
            cu[nb->src[j].u] += p->coef * nb->src[j].k;
            cu[0] += p->coef * nb->src[j].k0;
            break;
        default:
            cu[0] += p->coef;
            break;
        }
    }
}

/* Element names of the modes that differ between two keys, for messages. */
static void changed_elems(const Net *n, const int *a, const int *b, char *buf, size_t len)
{
    size_t l = 0;
    buf[0] = 0;
    for (int e = 0, j = 0; e < n->n_elem; e++) {
        int diff = 0;
        for (int k = 0; k < n->elem[e]->nmode; k++, j++)
            diff |= a[j] != b[j];
        if (diff && l + 8 < len)
            l += (size_t)snprintf(buf + l, len - l, "%s'%s'", l ? ", " : "", n->elem[e]->path);
    }
    if (l >= len)
        buf[len - 1] = 0;
}

static Domain elem_dom(const BlockCtx *b);

/* "'A', 'B' and 'C'": the flagged elements, in model order. */
static void elem_list(const Net *n, const unsigned char *flag, char *buf, size_t len)
{
    int total = 0, done = 0;
    size_t l = 0;
    buf[0] = 0;
    for (int e = 0; e < n->n_elem; e++)
        total += flag[e] != 0;
    for (int e = 0; e < n->n_elem && l < len; e++) {
        if (!flag[e])
            continue;
        const char *sep = done == 0 ? "" : done == total - 1 ? " and " : ", ";
        l += (size_t)snprintf(buf + l, len - l, "%s'%s'", sep, n->elem[e]->path);
        done++;
    }
}

/* A probe may not read a multiplier the network leaves undetermined: rigid
 * paths in parallel (meters, closed switches, joints, a joint beside a stuck
 * friction) carry their load in any split.  Reports every such group, naming
 * all its elements and those that read it; -1 if there was one.  Multipliers
 * that nobody reads (parallel gears or joints) are fine. */
static int check_free_reads(Net *n, const Topo *t, const int *colmap, const char *when)
{
    Impl *im = n->impl;
    const NetBuild *nb = &im->nb;
    const int *lf = t->r.lam_free;
    int ngrp = 0, rc = 0;
    for (int j = 0; lf && j < t->r.nc; j++)
        ngrp = abs(lf[j]) > ngrp ? abs(lf[j]) : ngrp;
    if (ngrp == 0)
        return 0;
    unsigned char *reader = xcalloc((size_t)n->n_elem, 1), *member = xcalloc((size_t)n->n_elem, 1);
    for (int g = 1; g <= ngrp; g++) {
        memset(reader, 0, (size_t)n->n_elem);
        int first = -1;
        for (int a = 0; a < nb->npt; a++) {
            const PTerm *p = &nb->pt[a];
            if (p->kind != 'l' || colmap[p->idx] < 0 || lf[colmap[p->idx]] != g)
                continue;
            double coef = 0;   /* its total weight in this probe */
            for (int b = 0; b < nb->npt; b++)
                if (nb->pt[b].kind == 'l' && nb->pt[b].probe == p->probe && nb->pt[b].idx == p->idx)
                    coef += nb->pt[b].coef;
            if (coef == 0)
                continue;
            int owner = nb->con[p->idx].owner;
            reader[owner] = 1;
            if (first < 0)
                first = owner;
        }
        if (first < 0)
            continue;
        memset(member, 0, (size_t)n->n_elem);
        for (int c = 0; c < nb->ncon; c++)
            if (colmap[c] >= 0 && abs(lf[colmap[c]]) == g)
                member[nb->con[c].owner] = 1;
        int nread = 0, nmem = 0;
        for (int e = 0; e < n->n_elem; e++) {
            nread += reader[e];
            nmem += member[e];
        }
        char who[1024], readers[1024];
        elem_list(n, member, who, sizeof who);
        elem_list(n, reader, readers, sizeof readers);
        Domain d = elem_dom(n->elem[first]);
        const char *what = d == DOM_ELEC ? "current" : d == DOM_ROT ? "torque" : "force";
        const char *meter = d == DOM_ELEC ? "ammeter" : d == DOM_ROT ? "torque sensor" : "force sensor";
        const char *soft = d == DOM_ELEC ? "a resistor" : "a spring or damper";
        diag_err(im->m->diag, im->m->file, 0, 0,
                 "%s%s %s rigid paths in parallel: the %s through each is undefined (any split "
                 "balances the network), and %s read%s it; measure the total with one %s, or put "
                 "%s in one branch", when ? when : "", who, nmem > 1 ? "are" : "is part of", what,
                 readers, nread > 1 ? "" : "s", meter, soft);
        rc = -1;
    }
    free(reader);
    free(member);
    return rc;
}

/* Stamp all elements in their current modes, reduce and cache.  NULL after
 * reporting an error (prefixed by `when`). */
static Topo *topo_build(Net *n, const char *when)
{
    Impl *im = n->impl;
    Model *m = im->m;
    NetBuild *nb = &im->nb;
    if (stamp_all(n, 0) != 0)
        return NULL;
    int ne = n->n_nodes, nu = n->nu, nl = nb->nind, ncap = nb->ncap, ng = nb->ncond;

    /* constraints whose coefficients cancel (a joint from a node to itself)
     * carry nothing; one that still demands a value is short-circuited */
    int *colmap = xcalloc((size_t)nb->ncon, sizeof *colmap);
    double *col = xcalloc((size_t)ne, sizeof *col);
    int nc = 0;
    for (int c = 0; c < nb->ncon; c++) {
        const Constraint *k = &nb->con[c];
        memset(col, 0, (size_t)ne * sizeof *col);
        for (int t = 0; t < k->nt; t++)
            col[nb->ct[k->t0 + t].node] += nb->ct[k->t0 + t].coef;
        int any = 0;
        for (int j = 0; j < ne; j++)
            any |= col[j] != 0;
        colmap[c] = any ? nc++ : -1;
        if (!any && (k->k != 0 || k->k0 != 0)) {
            blk_error(n->elem[k->owner], "its constraint has both ends on one node: it is short-circuited");
            free(colmap);
            free(col);
            return NULL;
        }
    }
    double *Bc = xcalloc((size_t)ne * ncap, sizeof(double)), *cv = xcalloc((size_t)ncap, sizeof(double));
    double *Bg = xcalloc((size_t)ne * ng, sizeof(double)), *gv = xcalloc((size_t)ng, sizeof(double));
    double *AL = xcalloc((size_t)ne * nl, sizeof(double)), *Ld = xcalloc((size_t)nl, sizeof(double));
    double *Al = xcalloc((size_t)ne * nc, sizeof(double)), *S = xcalloc((size_t)ne * nu, sizeof(double));
    double *R = xcalloc((size_t)nc * nu, sizeof(double)), *brk = xcalloc((size_t)nc, sizeof(double));
    int *rate_ok = xcalloc((size_t)nu, sizeof(int));
    const char **cap_name = xcalloc((size_t)ncap, sizeof(char *)), **ind_name = xcalloc((size_t)nl, sizeof(char *));
    const char **con_name = xcalloc((size_t)nc, sizeof(char *)), **in_name = xcalloc((size_t)nu, sizeof(char *));
    const struct { const Branch *br; int n; double *B, *v; const char **name; } inc[] = {
        { nb->cap, ncap, Bc, cv, cap_name }, { nb->cond, ng, Bg, gv, NULL }, { nb->ind, nl, AL, Ld, ind_name },
    };
    for (size_t a = 0; a < sizeof inc / sizeof inc[0]; a++)
        for (int k = 0; k < inc[a].n; k++) {
            const Branch *br = &inc[a].br[k];
            if (br->a >= 0)
                inc[a].B[(size_t)br->a * inc[a].n + k] += 1;
            if (br->b >= 0)
                inc[a].B[(size_t)br->b * inc[a].n + k] -= 1;
            inc[a].v[k] = br->v;
            if (inc[a].name)
                inc[a].name[k] = n->elem[br->owner]->path;
        }
    for (int k = 0; k < nb->nsrc; k++) {      /* through k u + k0 leaves a, enters b */
        const Source *s = &nb->src[k];
        if (s->a >= 0) {
            S[(size_t)s->a * nu + s->u] -= s->k;
            S[(size_t)s->a * nu] -= s->k0;
        }
        if (s->b >= 0) {
            S[(size_t)s->b * nu + s->u] += s->k;
            S[(size_t)s->b * nu] += s->k0;
        }
    }
    for (int c = 0; c < nb->ncon; c++) {
        const Constraint *k = &nb->con[c];
        int j = colmap[c];
        if (j < 0)
            continue;
        for (int t = 0; t < k->nt; t++)
            Al[(size_t)nb->ct[k->t0 + t].node * nc + j] += nb->ct[k->t0 + t].coef;
        R[(size_t)j * nu + k->u] += k->k;
        R[(size_t)j * nu] += k->k0;
        brk[j] = k->brk;
        con_name[j] = n->elem[k->owner]->path;
    }
    rate_ok[0] = 1;
    for (int k = 1; k < nu; k++) {
        const OutPort *o = driver(n, k);
        rate_ok[k] = o && o->rate_ok;
        in_name[k] = n->in_blk[k]->path;
    }
    NetSys s = {
        .ne = ne, .nl = nl, .nc = nc, .nu = nu, .ncap = ncap, .ng = ng,
        .Bc = Bc, .cv = cv, .Bg = Bg, .gv = gv, .AL = AL, .Ld = Ld, .Al = Al, .S = S, .R = R,
        .brk = brk, .rate_ok = rate_ok,
        .node_name = (const char *const *)n->node_name, .cap_name = cap_name, .ind_name = ind_name,
        .con_name = con_name, .in_name = in_name,
    };
    Topo *t = xcalloc(1, sizeof *t);
    char err[2048];
    int rc = netla_reduce(&s, &t->r, err, sizeof err);
    free(Bc); free(cv); free(Bg); free(gv); free(AL); free(Ld); free(Al); free(S); free(R); free(brk);
    free(rate_ok); free(cap_name); free(ind_name); free(con_name); free(in_name); free(col);
    if (rc != 0) {
        diag_err(m->diag, m->file, 0, 0, "%s%s", when ? when : "", err);
        if (when)
            m->failed = 1;
        free(colmap);
        free(t);
        return NULL;
    }
    probe_rows(n, t, colmap);
    if (check_free_reads(n, t, colmap, when) != 0) {
        if (when)
            m->failed = 1;
        free(colmap);
        topo_free(t);
        return NULL;
    }
    free(colmap);
    for (int k = 0; k < nu; k++)
        if (t->r.needs_rate && t->r.needs_rate[k])
            m->need_rates = 1;
    t->key = xcalloc((size_t)im->nkey, sizeof *t->key);
    memcpy(t->key, im->key, (size_t)im->nkey * sizeof *t->key);
    t->hash = key_hash(t->key, im->nkey);
    *PUSH(im->topo, im->n_topo, im->c_topo) = t;
    m->n_topologies++;
    return t;
}

/* The topology of the modes in im->key, cached or built. */
static Topo *topo_get(Net *n, const char *when)
{
    Impl *im = n->impl;
    uint64_t h = key_hash(im->key, im->nkey);
    for (int k = 0; k < im->n_topo; k++) {
        Topo *t = im->topo[k];
        if (t->hash == h && !memcmp(t->key, im->key, (size_t)im->nkey * sizeof *im->key))
            return t;
    }
    return topo_build(n, when);
}

/* Full (e, i) of topology t at reduced state x. */
static void full_state(const Net *n, const Topo *t, const double *x, const double *u, double *e, double *i)
{
    const NetRed *r = &t->r;
    gemv(r->Pe, n->n_nodes, r->nx, x, e, 0);
    gemv(r->Qe, n->n_nodes, n->nu, u, e, 1);
    gemv(r->Pi, r->nl, r->nx, x, i, 0);
    gemv(r->Qi, r->nl, n->nu, u, i, 1);
}

/* x = Te e + Ti i, and the unused tail of the slot held at zero. */
static void project(Net *n, const Topo *t, const double *e, const double *i, double *xs)
{
    const NetRed *r = &t->r;
    gemv(r->Te, r->nx, n->n_nodes, e, xs, 0);
    gemv(r->Ti, r->nx, r->nl, i, xs, 1);
    for (int k = r->nx; k < n->nx_max; k++)
        xs[k] = 0;
    n->nx = r->nx;
}

/*---- compile ----*/

static int uf_find(int *par, int k)
{
    while (par[k] != k)
        k = par[k] = par[par[k]];
    return k;
}

static const char *dom_word(Domain d)
{
    return d == DOM_ELEC ? "electrical" : d == DOM_ROT ? "rotational" : d == DOM_TRANS ? "translational" : "?";
}

/* One network of the elements elem[0..n_elem) (model order); gmap maps
 * model node ids to local nodes, -1 until numbered. */
static Net *net_new(Model *m, BlockCtx **elem, int n_elem, int id, int *gmap)
{
    Net *n = xcalloc(1, sizeof *n);
    Impl *im = xcalloc(1, sizeof *im);
    n->impl = im;
    n->id = id;
    im->m = m;
    im->nb.n = n;
    n->n_elem = n_elem;
    n->elem = xcalloc((size_t)n_elem, sizeof *n->elem);
    memcpy(n->elem, elem, (size_t)n_elem * sizeof *elem);
    n->nu = 1;
    n->in_blk = xcalloc(1, sizeof *n->in_blk);
    n->in_port = xcalloc(1, sizeof *n->in_port);
    n->in_port[0] = -1;
    im->port0 = xcalloc((size_t)n_elem, sizeof *im->port0);
    im->e_nind = xcalloc((size_t)n_elem, sizeof *im->e_nind);
    int np = 0;
    for (int e = 0; e < n_elem; e++) {
        im->port0[e] = np;
        np += elem[e]->n_phys;
        im->nkey += elem[e]->nmode;
        elem[e]->net = n;
    }
    im->port_node = xcalloc((size_t)np, sizeof *im->port_node);
    /* local node numbers in order of first appearance; names list the ports */
    for (int e = 0; e < n_elem; e++)
        for (int k = 0; k < elem[e]->n_phys; k++) {
            const BlockCtx *b = elem[e];
            int *pn = &im->port_node[im->port0[e] + k];
            if (b->phys_off[k] == 1 || b->node[k] < 0)
                *pn = -1;
            else if (b->phys_off[k] == 2)
                *pn = -2;
            else {
                int g = b->node[k];
                if (gmap[g] < 0)
                    gmap[g] = add_node(n, "");
                *pn = gmap[g];
                const char *old = n->node_name[*pn];
                size_t len = strlen(old) + strlen(b->path) + strlen(b->type->phys[k].name) + 4;
                char *s = xcalloc(len, 1);
                snprintf(s, len, "%s%s%s.%s", old, *old ? ", " : "", b->path, b->type->phys[k].name);
                free(n->node_name[*pn]);
                n->node_name[*pn] = s;
            }
        }
    im->key = xcalloc((size_t)im->nkey, sizeof *im->key);
    return n;
}

int net_compile(Model *m, DiagList *d)
{
    int n_el = 0, n_gid = 0, rc = 0;
    BlockCtx **el = xcalloc((size_t)m->n_blk, sizeof *el);
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (!(b->type->flags & BT_PHYSICAL) || !b->type->stamp)
            continue;
        el[n_el++] = b;
        for (int k = 0; k < b->n_phys; k++)
            if (b->node[k] >= n_gid)
                n_gid = b->node[k] + 1;
    }
    /* union elements that share a node; check domains on the way */
    int *par = xcalloc((size_t)n_el, sizeof *par);
    int *first = xcalloc((size_t)n_gid, sizeof *first), *first_port = xcalloc((size_t)n_gid, sizeof *first_port);
    for (int e = 0; e < n_el; e++)
        par[e] = e;
    for (int g = 0; g < n_gid; g++)
        first[g] = -1;
    for (int e = 0; e < n_el; e++)
        for (int k = 0; k < el[e]->n_phys; k++) {
            const BlockCtx *b = el[e];
            int g = b->node[k];
            if (g < 0 || b->phys_off[k] == 1)
                continue;
            if (first[g] < 0) {
                first[g] = e;
                first_port[g] = k;
                continue;
            }
            const BlockCtx *o = el[first[g]];
            Domain da = b->type->phys[k].dom, db = o->type->phys[first_port[g]].dom;
            if (da != db) {
                diag_err(d, b->file, b->loc.line, b->loc.col,
                         "block '%s' (blocks[%d]): port '%s' (%s) is joined to '%s.%s' (%s): a node joins ports of one domain",
                         b->path, b->index, b->type->phys[k].name, dom_word(da), o->path,
                         o->type->phys[first_port[g]].name, dom_word(db));
                rc = -1;
            }
            par[uf_find(par, e)] = uf_find(par, first[g]);
        }
    int *gmap = xcalloc((size_t)n_gid, sizeof *gmap);
    for (int g = 0; g < n_gid; g++)
        gmap[g] = -1;
    BlockCtx **grp = xcalloc((size_t)n_el, sizeof *grp);
    unsigned char *done = xcalloc((size_t)n_el, 1);
    for (int e = 0; e < n_el && rc == 0; e++) {
        if (done[e])
            continue;
        int r = uf_find(par, e), ng = 0;
        for (int f = e; f < n_el; f++)
            if (!done[f] && uf_find(par, f) == r) {
                done[f] = 1;
                grp[ng++] = el[f];
            }
        Net *n = net_new(m, grp, ng, m->n_net, gmap);
        m->net = realloc(m->net, (size_t)(m->n_net + 1) * sizeof *m->net);
        if (!m->net)
            abort();
        m->net[m->n_net++] = n;
        if (stamp_all(n, 1) != 0) {
            rc = -1;
            continue;
        }
        Impl *im = n->impl;
        n->probe = xcalloc((size_t)n->n_probe, sizeof *n->probe);
        n->nx_max = n->n_nodes + im->nb.nind;
        n->x_off = m->nx;
        m->nx += n->nx_max;
        int nmax = n->nu > n->n_nodes ? n->nu : n->n_nodes;
        nmax = nmax > n->nx_max ? nmax : n->nx_max;
        im->u = xcalloc((size_t)n->nu, sizeof(double));
        im->ud = xcalloc((size_t)n->nu, sizeof(double));
        im->e = xcalloc((size_t)nmax, sizeof(double));
        im->i = xcalloc((size_t)im->nb.nind, sizeof(double));
        im->xd = xcalloc((size_t)nmax, sizeof(double));
    }
    free(el);
    free(par);
    free(first);
    free(first_port);
    free(gmap);
    free(grp);
    free(done);
    return rc;
}

/*---- start ----*/

/* Node values e with C e = Bc diag(c) v0: the least-squares fit, weighted
 * by c, of every capacitive branch's initial across value.  Only C e enters
 * the projection (the dynamic part), so any solution will do. */
static void initial_e(const Net *n, double *e)
{
    const NetBuild *nb = &((const Impl *)n->impl)->nb;
    int ne = n->n_nodes, nr = nb->ncap;
    memset(e, 0, (size_t)ne * sizeof *e);
    if (!ne || !nr)
        return;
    int ldb = nr > ne ? nr : ne;
    double *A = xcalloc((size_t)nr * ne, sizeof *A), *rhs = xcalloc((size_t)ldb, sizeof *rhs);
    double *sv = xcalloc((size_t)(nr < ne ? nr : ne), sizeof *sv);
    for (int k = 0; k < nr; k++) {
        const Branch *br = &nb->cap[k];
        double w = sqrt(br->v);
        if (br->a >= 0)
            A[(size_t)k * ne + br->a] += w;
        if (br->b >= 0)
            A[(size_t)k * ne + br->b] -= w;
        rhs[k] = w * br->v0;
    }
    lapack_int rank;
    if (LAPACKE_dgelsd(LAPACK_ROW_MAJOR, nr, ne, 1, A, ne, rhs, 1, sv, 1e-13, &rank) == 0)
        memcpy(e, rhs, (size_t)ne * sizeof *e);
    free(A);
    free(rhs);
    free(sv);
}

static Domain elem_dom(const BlockCtx *b) { return b->n_phys ? b->type->phys[0].dom : DOM_NONE; }

/* Warn about every initial value the projection moved. */
static void warn_moved(Net *n, const double *e, const double *i)
{
    const NetBuild *nb = &((Impl *)n->impl)->nb;
    double scale = 0;
    for (int k = 0; k < nb->ncap; k++)
        scale = fmax(scale, fabs(nb->cap[k].v0));
    for (int k = 0; k < nb->nind; k++)
        scale = fmax(scale, fabs(nb->ind[k].v0));
    double tol = MOVED_TOL * scale + 1e-12;   /* all zero: round-off only */
    int last = -1;
    for (int k = 0; k < nb->ncap; k++) {
        const Branch *br = &nb->cap[k];
        double v = (br->a >= 0 ? e[br->a] : 0) - (br->b >= 0 ? e[br->b] : 0);
        if (fabs(v - br->v0) <= tol || br->owner == last)
            continue;
        last = br->owner;
        int el = elem_dom(n->elem[br->owner]) == DOM_ELEC;
        blk_warn(n->elem[br->owner], "initial %s %g does not fit the rigid couplings of its network: it starts at %g "
                 "(%s conserved)", el ? "voltage" : "speed", br->v0, v, el ? "charge" : "momentum");
    }
    last = -1;
    for (int k = 0; k < nb->nind; k++) {
        const Branch *br = &nb->ind[k];
        if (fabs(i[k] - br->v0) <= tol || br->owner == last)
            continue;
        last = br->owner;
        Domain dm = elem_dom(n->elem[br->owner]);
        blk_warn(n->elem[br->owner], "initial %s %g does not fit the other branches of its network: it starts at %g",
                 dm == DOM_ELEC ? "current" : dm == DOM_ROT ? "torque" : "force", br->v0, i[k]);
    }
}

int net_start(Model *m, DiagList *d)
{
    (void)d;   /* reduction errors go to m->diag, which is d during compilation */
    int rc = 0;
    for (int k = 0; k < m->n_net; k++) {
        Net *n = m->net[k];
        Impl *im = n->impl;
        fill_key(n, im->key);
        Topo *t = topo_get(n, NULL);
        if (!t) {
            rc = -1;
            continue;
        }
        im->cur = t;
        /* the cache was empty: topo_get stamped the current modes, so the
         * elements' initial values are in nb */
        const NetBuild *nb = &im->nb;
        initial_e(n, im->e);
        for (int j = 0; j < nb->nind; j++)
            im->i[j] = nb->ind[j].v0;
        double *xs = m->x + n->x_off;
        project(n, t, im->e, im->i, xs);
        read_inputs(n, im->u, NULL);
        full_state(n, t, xs, im->u, im->e, im->i);
    }
    return rc;
}

void net_warn_start(Model *m)
{
    for (int k = 0; k < m->n_net; k++) {
        Net *n = m->net[k];
        Impl *im = n->impl;
        if (!im->cur)
            continue;
        read_inputs(n, im->u, NULL);
        full_state(n, im->cur, m->x + n->x_off, im->u, im->e, im->i);
        warn_moved(n, im->e, im->i);
    }
}

/*---- run time ----*/

int net_probe_depends(const Net *n, int p, int k)
{
    const Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t || p < 0 || p >= n->n_probe || k < 0 || k >= n->nu)
        return 0;
    const double *cx = t->cx + (size_t)p * t->r.nx, *cu = t->cu + (size_t)p * n->nu;
    const double *cud = t->cud + (size_t)p * n->nu;
    /* round-off of the reduction is no dependence: compare with the row's size */
    double big = 1;
    for (int j = 0; j < t->r.nx; j++)
        big = fmax(big, fabs(cx[j]));
    for (int j = 0; j < n->nu; j++)
        big = fmax(big, fmax(fabs(cu[j]), fabs(cud[j])));
    return fabs(cu[k]) > 1e-10 * big || fabs(cud[k]) > 1e-10 * big;
}

void net_eval_probes(Net *n, BlockCtx *b, const double *x)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t)
        return;
    int nx = t->r.nx, nu = n->nu;
    read_inputs(n, im->u, im->ud);
    const double *xs = x + n->x_off;
    for (int p = b->probe0; p < b->probe0 + b->n_probes; p++) {
        const double *cx = t->cx + (size_t)p * nx, *cu = t->cu + (size_t)p * nu, *cud = t->cud + (size_t)p * nu;
        double v = 0;
        for (int j = 0; j < nx; j++)
            v += cx[j] * xs[j];
        for (int j = 0; j < nu; j++)
            v += cu[j] * im->u[j] + cud[j] * im->ud[j];
        n->probe[p] = v;
    }
}

void net_derivs(Net *n, const double *x, double *dx)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t)
        return;
    read_inputs(n, im->u, NULL);
    const double *xs = x + n->x_off;
    double *dxs = dx + n->x_off;
    gemv(t->r.A, t->r.nx, t->r.nx, xs, dxs, 0);
    gemv(t->r.B, t->r.nx, n->nu, im->u, dxs, 1);
    for (int k = t->r.nx; k < n->nx_max; k++)
        dxs[k] = 0;
}

double blk_probe_rate(const BlockCtx *c, int p)
{
    Net *n = c->net;
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t || p < 0 || p >= c->n_probes)
        return 0;
    int nx = t->r.nx, nu = n->nu, g = c->probe0 + p;
    read_inputs(n, im->u, im->ud);
    const double *xs = c->m->x + n->x_off;
    gemv(t->r.A, nx, nx, xs, im->xd, 0);
    gemv(t->r.B, nx, nu, im->u, im->xd, 1);
    const double *cx = t->cx + (size_t)g * nx, *cu = t->cu + (size_t)g * nu;
    double v = 0;
    for (int j = 0; j < nx; j++)
        v += cx[j] * im->xd[j];
    for (int j = 0; j < nu; j++)
        v += cu[j] * im->ud[j];    /* the u'' of the cud part is not known: 0 */
    return v;
}

int net_retopo(Net *n, double *x)
{
    Impl *im = n->impl;
    Topo *old = im->cur;
    if (!old)
        return 0;
    fill_key(n, im->key);
    if (!memcmp(im->key, old->key, (size_t)im->nkey * sizeof *im->key))
        return 0;
    double *xs = x + n->x_off;
    read_inputs(n, im->u, NULL);
    full_state(n, old, xs, im->u, im->e, im->i);
    char who[1024], when[1200];
    changed_elems(n, old->key, im->key, who, sizeof who);
    snprintf(when, sizeof when, "at t = %.9g s, when %s switched: ", im->m->t, who);
    Topo *t = topo_get(n, when);
    if (!t)
        return -1;
    project(n, t, im->e, im->i, xs);
    im->cur = t;
    return 1;
}

void net_free(Net *n)
{
    if (!n)
        return;
    Impl *im = n->impl;
    if (im) {
        for (int k = 0; k < im->n_topo; k++)
            topo_free(im->topo[k]);
        free(im->topo);
        free(im->port0);
        free(im->port_node);
        free(im->extra);
        free(im->e_nind);
        free(im->key);
        free(im->u);
        free(im->ud);
        free(im->e);
        free(im->i);
        free(im->xd);
        NetBuild *nb = &im->nb;
        free(nb->cap);
        free(nb->cond);
        free(nb->ind);
        free(nb->src);
        free(nb->con);
        free(nb->ct);
        free(nb->pt);
        free(im);
    }
    for (int k = 0; k < n->n_nodes; k++)
        free(n->node_name[k]);
    free(n->node_name);
    free(n->elem);
    free(n->in_blk);
    free(n->in_port);
    free(n->probe);
    free(n);
}
