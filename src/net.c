/* net.c: physical networks, between the blocks' stamps and the linear algebra
 * of netla.c.  net_compile groups the physical blocks into connected
 * networks and stamps each once to learn its probes, inputs and internal
 * nodes; net_start builds the first topology and the initial state.  The
 * builder API of blocks/block.h lives here; topologies, probes and events in
 * net_topo.c.
 * SPDX-License-Identifier: MIT */
#include "net_int.h"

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

/*---- allocation ----*/

void *net_grow(void *p, int *cap, int need, size_t size)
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

#define PUSH NET_PUSH

void *net_xcalloc(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) {
        fputs("flange: out of memory\n", stderr);
        abort();
    }
    return p;
}

#define xcalloc net_xcalloc

static char *xstrdup(const char *s)
{
    char *d = strdup(s);
    if (!d) {
        fputs("flange: out of memory\n", stderr);
        abort();
    }
    return d;
}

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

/* Network input index of signal input `in` of the stamping block, or of its
 * own drive value NB_SELF(k) (stored as in_port -1 - k); 0 for none. */
static int net_input(NetBuild *nb, int in)
{
    if (nb->failed || (in < 0 && in > NB_SELF(0)))
        return 0;
    Net *n = nb->n;
    if (in <= NB_SELF(0)) {
        int k = NB_SELF(0) - in;
        if (k >= nb->b->ndrive)
            return nb_fail(nb, "its stamp uses drive value %d, but it declared %d", k, nb->b->ndrive), 0;
        in = -1 - k;
    } else if (in >= nb->b->n_in)
        return nb_fail(nb, "its stamp uses signal input %d, which it does not have", in), 0;
    for (int k = 1; k < n->nu; k++)
        if (n->in_blk[k] == nb->b && n->in_port[k] == in)
            return k;
    if (!nb->learning)
        return nb_fail(nb, "its stamp uses input '%s' only in some of its modes",
                       in >= 0 ? nb->b->in[in].name : "(its own drive value)"), 0;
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

void nb_margin(NetBuild *nb, int p)
{
    if (nb->failed)
        return;
    if (p < 0 || p >= nb->e_nprobe) {
        nb_fail(nb, "nb_margin: probe %d is not declared", p);
        return;
    }
    *PUSH(nb->marg, nb->nmarg, nb->cmarg) = nb->b->probe0 + p;
}

/*---- stamping ----*/

int net_stamp_all(Net *n, int learning)
{
    Impl *im = n->impl;
    NetBuild *nb = &im->nb;
    nb->learning = learning;
    nb->failed = 0;
    nb->ncap = nb->ncond = nb->nind = nb->nsrc = nb->ncon = nb->nct = nb->npt = nb->nmarg = 0;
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

const OutPort *net_driver(const Net *n, int k)
{
    if (n->in_port[k] < 0)
        return NULL;
    const InPort *p = &n->in_blk[k]->in[n->in_port[k]];
    return p->src_blk < 0 ? NULL : &n->in_blk[k]->m->blk[p->src_blk].out[p->src_port];
}

int net_input_block(const Net *n, int k)
{
    const BlockCtx *b = n->in_blk[k];
    if (n->in_port[k] < 0)
        return (int)(b - b->m->blk);
    return b->in[n->in_port[k]].src_blk;
}

int net_input_rate_ok(const Net *n, int k)
{
    if (n->in_port[k] < 0)
        return n->in_blk[k]->drive_rate_ok;
    const OutPort *o = net_driver(n, k);
    return o && o->rate_ok;
}

/* u (and u', 0 where unknown) as the driving outputs hold them now. */
void net_read_inputs(const Net *n, double *u, double *ud)
{
    u[0] = 1;
    if (ud)
        ud[0] = 0;
    for (int k = 1; k < n->nu; k++) {
        if (n->in_port[k] < 0) {      /* the element's own drive value */
            const BlockCtx *b = n->in_blk[k];
            int j = -1 - n->in_port[k];
            u[k] = b->drive[j];
            if (ud)
                ud[k] = b->drive_rate_ok ? b->drive_rate[j] : 0;
            continue;
        }
        const OutPort *o = net_driver(n, k);
        u[k] = o ? o->y[0] : 0;
        if (ud)
            ud[k] = o && o->rate_ok ? o->ydot[0] : 0;
    }
}

/*---- small dense helpers (row-major) ----*/

/* y (+)= A x, A rows x cols */
void net_gemv(const double *A, int rows, int cols, const double *x, double *y, int add)
{
    for (int r = 0; r < rows; r++) {
        double s = add ? y[r] : 0;
        for (int c = 0; c < cols; c++)
            s += A[(size_t)r * cols + c] * x[c];
        y[r] = s;
    }
}

/*---- compile ----*/

static int uf_find(int *par, int k)
{
    while (par[k] != k)
        k = par[k] = par[par[k]];
    return k;
}

static const char *domain_word(Domain d)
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

static void node_domains(Net *n);

int net_compile(Model *m, DiagList *d)
{
    net_cache_reset();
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
                         b->path, b->index, b->type->phys[k].name, domain_word(da), o->path,
                         o->type->phys[first_port[g]].name, domain_word(db));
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
        if (net_stamp_all(n, 1) != 0) {
            rc = -1;
            continue;
        }
        Impl *im = n->impl;
        n->probe = xcalloc((size_t)n->n_probe, sizeof *n->probe);
        n->nx_max = n->n_nodes + im->nb.nind;
        n->x_off = m->nx;
        m->nx += n->nx_max;
        n->zc_off = m->nzc;
        m->nzc += NET_NZC;
        int nmax = n->nu > n->n_nodes ? n->nu : n->n_nodes;
        nmax = nmax > n->nx_max ? nmax : n->nx_max;
        im->u = xcalloc((size_t)n->nu, sizeof(double));
        im->ud = xcalloc((size_t)n->nu, sizeof(double));
        im->u2 = xcalloc((size_t)n->nu, sizeof(double));
        im->ud2 = xcalloc((size_t)n->nu, sizeof(double));
        im->e = xcalloc((size_t)nmax, sizeof(double));
        im->i = xcalloc((size_t)im->nb.nind, sizeof(double));
        im->i0 = xcalloc((size_t)im->nb.nind, sizeof(double));
        im->xd = xcalloc((size_t)nmax, sizeof(double));
        im->phi = xcalloc((size_t)n->n_nodes, sizeof(double));
        im->phid = xcalloc((size_t)n->n_nodes, sizeof(double));
        im->tmp = xcalloc((size_t)(n->n_nodes + n->nu), sizeof(double));
        im->pgen = xcalloc((size_t)n->n_probe, sizeof *im->pgen);
        im->forced = xcalloc((size_t)n->n_probe + 1, 1);
        im->node_dom = xcalloc((size_t)n->n_nodes, 1);
        node_domains(n);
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

/* Each node's domain (for the words of messages): that of a port there, or
 * of the element owning an internal node. */
static void node_domains(Net *n)
{
    Impl *im = n->impl;
    for (int e = 0; e < n->n_elem; e++) {
        const BlockCtx *b = n->elem[e];
        for (int k = 0; k < b->n_phys; k++) {
            int j = im->port_node[im->port0[e] + k];
            Domain d = b->type->phys[k].dom;
            if (j >= 0)
                im->node_dom[j] = d == DOM_ELEC ? NETLA_DOM_ELEC : d == DOM_ROT ? NETLA_DOM_ROT : NETLA_DOM_TRANS;
        }
    }
    for (int k = 0; k < im->n_extra; k++) {
        Domain d = net_elem_dom(n->elem[im->extra[k].elem]);
        if (im->extra[k].key < NB_INNER(0))
            d = n->elem[im->extra[k].elem]->type->phys[im->extra[k].key].dom;
        im->node_dom[im->extra[k].node] = d == DOM_ELEC ? NETLA_DOM_ELEC : d == DOM_ROT ? NETLA_DOM_ROT : NETLA_DOM_TRANS;
    }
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

Domain net_elem_dom(const BlockCtx *b) { return b->n_phys ? b->type->phys[0].dom : DOM_NONE; }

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
        int el = net_elem_dom(n->elem[br->owner]) == DOM_ELEC;
        blk_warn(n->elem[br->owner], "initial %s %g does not fit the rigid couplings of its network: it starts at %g "
                 "(%s conserved)", el ? "voltage" : "speed", br->v0, v, el ? "charge" : "momentum");
    }
    last = -1;
    for (int k = 0; k < nb->nind; k++) {
        const Branch *br = &nb->ind[k];
        if (fabs(i[k] - br->v0) <= tol || br->owner == last)
            continue;
        last = br->owner;
        Domain dm = net_elem_dom(n->elem[br->owner]);
        blk_warn(n->elem[br->owner], "initial %s %g does not fit the other branches of its network: it starts at %g",
                 dm == DOM_ELEC ? "current" : dm == DOM_ROT ? "torque" : "force", br->v0, i[k]);
    }
}

/* Each block that drives a network's input knows the network: evaluating
 * it makes the network read its inputs again (need_inputs). */
static void link_feeds(Model *m, Net *n)
{
    for (int k = 1; k < n->nu; k++) {
        int bi = net_input_block(n, k);
        if (bi < 0)
            continue;
        BlockCtx *b = &m->blk[bi];
        int have = 0;
        for (int j = 0; j < b->n_feeds && !have; j++)
            have = b->feeds[j] == n;
        if (have)
            continue;
        b->feeds = realloc(b->feeds, (size_t)(b->n_feeds + 1) * sizeof *b->feeds);
        if (!b->feeds)
            abort();
        b->feeds[b->n_feeds++] = n;
    }
}

int net_start(Model *m, DiagList *d)
{
    (void)d;   /* reduction errors go to m->diag, which is d during compilation */
    int rc = 0;
    for (int k = 0; k < m->n_net; k++)
        link_feeds(m, m->net[k]);
    for (int k = 0; k < m->n_net; k++) {
        Net *n = m->net[k];
        Impl *im = n->impl;
        net_fill_key(n, im->key);
        Topo *t = net_topo_get(n, NULL);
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
            im->i[j] = im->i0[j] = nb->ind[j].v0;
        double *xs = m->x + n->x_off;
        net_project(n, t, im->e, im->i, xs);
        net_read_inputs(n, im->u, NULL);
        net_full_state(n, t, xs, im->u, im->e, im->i);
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
        net_read_inputs(n, im->u, NULL);
        net_full_state(n, im->cur, m->x + n->x_off, im->u, im->e, im->i);
        warn_moved(n, im->e, im->i);
    }
}

void net_free(Net *n)
{
    if (!n)
        return;
    Impl *im = n->impl;
    if (im) {
        net_topo_free_all(n);
        free(im->port0);
        free(im->port_node);
        free(im->extra);
        free(im->e_nind);
        free(im->key);
        free(im->u);
        free(im->ud);
        free(im->u2);
        free(im->ud2);
        free(im->e);
        free(im->i);
        free(im->xd);
        free(im->i0);
        free(im->phi);
        free(im->phid);
        free(im->tmp);
        free(im->pgen);
        free(im->forced);
        free(im->node_dom);
        free(im->phi_bind);
        NetBuild *nb = &im->nb;
        free(nb->cap);
        free(nb->cond);
        free(nb->ind);
        free(nb->src);
        free(nb->con);
        free(nb->ct);
        free(nb->pt);
        free(nb->marg);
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
