/* net_topo.c: topologies of a network.  One combination of the elements'
 * modes is stamped into a NetSys, reduced by netla_reduce and cached with
 * the rows of every probe over its state (a bounded cache, looked up by
 * hash, least recently used evicted).  Probes and rates are evaluated on
 * demand, once per evaluation of the model.  Floating parts (DESIGN.md
 * section 5) get their potential phi here, from the blocking conditions at
 * their edges; and at an event instant the network checks that its state
 * fits the new topology (an inductor current it would interrupt, a source
 * driving a floating part) and forces the blocking elements that take it up.
 * SPDX-License-Identifier: MIT */
#include "net_int.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The cache's memory, all networks of a model together. */
#define CACHE_BYTES ((size_t)256 << 20)
/* Relative tolerance of the fit checks: an interrupted current, an
 * injection into a floating part, a forward bias from a spike. */
#define FIT_REL 1e-9
#define FIT_ABS 1e-12
/* A row on the floating directions lies in the span the blocking
 * conditions decide when what is outside is below this (relative; the
 * directions come from SVDs). */
#define PHI_TOL 1e-6

static size_t cache_bytes_total;   /* of the model being run; reset by net_compile */

static unsigned char netla_dom(Domain d)
{
    return d == DOM_ELEC ? NETLA_DOM_ELEC : d == DOM_ROT ? NETLA_DOM_ROT : NETLA_DOM_TRANS;
}

/*---- keys and the hash table ----*/

void net_fill_key(const Net *n, int *key)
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
    free(t->pin);
    free(t->cf);
    free(t->marg);
    free(t->me);
    free(t->Vphi);
    free(t->through);
    free(t->undet);
    free(t);
}

static void hash_insert(Impl *im, Topo *t)
{
    if (im->n_topo + 1 > im->hcap / 2) {      /* keep chains short: rehash */
        int nc = im->hcap ? 2 * im->hcap : 64;
        Topo **nt = net_xcalloc((size_t)nc, sizeof *nt);
        for (int b = 0; b < im->hcap; b++)
            for (Topo *p = im->htab[b], *nx; p; p = nx) {
                nx = p->next;
                p->next = nt[p->hash & (uint64_t)(nc - 1)];
                nt[p->hash & (uint64_t)(nc - 1)] = p;
            }
        free(im->htab);
        im->htab = nt;
        im->hcap = nc;
    }
    Topo **b = &im->htab[t->hash & (uint64_t)(im->hcap - 1)];
    t->next = *b;
    *b = t;
    im->n_topo++;
    im->bytes += t->bytes;
    cache_bytes_total += t->bytes;
}

static void hash_remove(Impl *im, Topo *t)
{
    for (Topo **p = &im->htab[t->hash & (uint64_t)(im->hcap - 1)]; *p; p = &(*p)->next)
        if (*p == t) {
            *p = t->next;
            im->n_topo--;
            im->bytes -= t->bytes;
            cache_bytes_total -= t->bytes;
            return;
        }
}

/* Least recently used out until the model's cache fits its bound again;
 * the current topology stays. */
static void evict(Net *n)
{
    Impl *im = n->impl;
    while (cache_bytes_total > CACHE_BYTES && im->n_topo > 1) {
        Topo *old = NULL;
        for (int b = 0; b < im->hcap; b++)
            for (Topo *p = im->htab[b]; p; p = p->next)
                if (p != im->cur && (!old || p->used < old->used))
                    old = p;
        if (!old)
            return;
        hash_remove(im, old);
        topo_free(old);
        im->m->n_topo_evicted++;
    }
}

void net_topo_free_all(Net *n)
{
    Impl *im = n->impl;
    for (int b = 0; b < im->hcap; b++)
        for (Topo *p = im->htab[b], *nx; p; p = nx) {
            nx = p->next;
            cache_bytes_total -= p->bytes;
            topo_free(p);
        }
    free(im->htab);
    im->htab = NULL;
    im->hcap = im->n_topo = 0;
    im->bytes = 0;
}

void net_stats(const Model *m, NetStats *s)
{
    memset(s, 0, sizeof *s);
    s->built = m->n_topologies;
    s->hits = m->n_topo_hits;
    s->evicted = m->n_topo_evicted;
    for (int k = 0; k < m->n_net; k++) {
        const Impl *im = m->net[k]->impl;
        s->cached += im->n_topo;
        s->bytes += im->bytes;
    }
}

/*---- building a topology ----*/

/* Probe p = cx x + cu u + cud u' + cf phi in topology t, from the terms of
 * the stamp that built it (still in the NetBuild). */
static void probe_rows(Net *n, Topo *t, const int *colmap)
{
    const NetBuild *nb = &((Impl *)n->impl)->nb;
    const NetRed *r = &t->r;
    int nx = r->nx, nu = n->nu, nf = r->nf, np = n->n_probe;
    t->cx = net_xcalloc((size_t)np * nx, sizeof(double));
    t->cu = net_xcalloc((size_t)np * nu, sizeof(double));
    t->cud = net_xcalloc((size_t)np * nu, sizeof(double));
    t->cf = net_xcalloc((size_t)np * nf, sizeof(double));
    double *esum = net_xcalloc((size_t)np + 1, sizeof *esum);
    t->through = net_xcalloc((size_t)np + 1, 1);
    for (int k = 0; k < nb->npt; k++) {
        const PTerm *p = &nb->pt[k];
        if (p->kind == 'e')
            esum[p->probe] += fabs(p->coef);
        if (p->kind == 'i' || p->kind == 'l' || p->kind == 's')
            t->through[p->probe] = 1;
        double *cx = t->cx + (size_t)p->probe * nx, *cu = t->cu + (size_t)p->probe * nu;
        double *cud = t->cud + (size_t)p->probe * nu, *cf = t->cf + (size_t)p->probe * nf;
        int j = p->idx;
        switch (p->kind) {
        case 'e':
            for (int a = 0; a < nx; a++) cx[a] += p->coef * r->Pe[(size_t)j * nx + a];
            for (int a = 0; a < nu; a++) cu[a] += p->coef * r->Qe[(size_t)j * nu + a];
            for (int a = 0; a < nf; a++) cf[a] += p->coef * r->F[(size_t)j * nf + a];
            break;
        case 'i':
            for (int a = 0; a < nx; a++) cx[a] += p->coef * r->Pi[(size_t)j * nx + a];
            for (int a = 0; a < nu; a++) cu[a] += p->coef * r->Qi[(size_t)j * nu + a];
            break;
        case 'l':
            if ((j = colmap[j]) < 0)
                break;     /* a constraint that joins a node to itself carries nothing */
            for (int a = 0; a < nx; a++) cx[a] += p->coef * r->Pl[(size_t)j * nx + a];
            for (int a = 0; a < nu; a++) {
                cu[a] += p->coef * r->Ql[(size_t)j * nu + a];
                cud[a] += p->coef * r->Qld[(size_t)j * nu + a];
            }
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
    t->pin = net_xcalloc((size_t)np + 1, sizeof *t->pin);
    for (int p = 0; p < np; p++)
        for (int a = 1; a < nu; a++)
            if (t->cu[(size_t)p * nu + a] != 0 || t->cud[(size_t)p * nu + a] != 0)
                t->pin[p] |= (uint64_t)1 << (a % 64);
    /* F is orthonormal: what cancels in a difference of nodes is round-off */
    for (int p = 0; p < np; p++)
        for (int a = 0; a < nf; a++)
            if (fabs(t->cf[(size_t)p * nf + a]) <= 1e-12 * esum[p])
                t->cf[(size_t)p * nf + a] = 0;
    free(esum);
}

/* The blocking conditions of this topology: their node coefficients (for the
 * spike) and the floating directions they span (where phi is decided). */
static void margin_rows(Net *n, Topo *t)
{
    const NetBuild *nb = &((Impl *)n->impl)->nb;
    int nm = nb->nmarg, ne = n->n_nodes, nf = t->r.nf;
    t->nmarg = nm;
    t->marg = net_xcalloc((size_t)nm, sizeof *t->marg);
    t->me = net_xcalloc((size_t)nm * ne, sizeof *t->me);
    if (nm)
        memcpy(t->marg, nb->marg, (size_t)nm * sizeof *t->marg);
    for (int k = 0; k < nm; k++)
        for (int a = 0; a < nb->npt; a++)
            if (nb->pt[a].probe == t->marg[k] && nb->pt[a].kind == 'e')
                t->me[(size_t)k * ne + nb->pt[a].idx] += nb->pt[a].coef;
    t->Vphi = net_xcalloc((size_t)nf * (nf ? nf : 1), sizeof *t->Vphi);
    if (nf == 0 || nm == 0)
        return;
    double *M = net_xcalloc((size_t)nm * nf, sizeof *M), *s = net_xcalloc((size_t)nf, sizeof *s);
    double *Vt = net_xcalloc((size_t)nf * nf, sizeof *Vt), *sup = net_xcalloc((size_t)nf, sizeof *sup), u1;
    for (int k = 0; k < nm; k++)
        memcpy(M + (size_t)k * nf, t->cf + (size_t)t->marg[k] * nf, (size_t)nf * sizeof *M);
    if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', nm, nf, M, nf, s, &u1, 1, Vt, nf, sup) == 0) {
        int mn = nm < nf ? nm : nf;
        while (t->nphi < mn && s[t->nphi] > 1e-9 * fmax(1, s[0]))
            t->nphi++;
        for (int i = 0; i < nf; i++)
            for (int j = 0; j < t->nphi; j++)
                t->Vphi[(size_t)i * t->nphi + j] = Vt[(size_t)j * nf + i];
    }
    free(M);
    free(s);
    free(Vt);
    free(sup);
}

/* The part of row v (nf) outside the span of Vphi, relative to |v|. */
static double outside_phi(const Topo *t, const double *v)
{
    int nf = t->r.nf, d = t->nphi;
    double vv = 0, pp = 0;
    for (int i = 0; i < nf; i++)
        vv += v[i] * v[i];
    for (int j = 0; j < d; j++) {
        double c = 0;
        for (int i = 0; i < nf; i++)
            c += v[i] * t->Vphi[(size_t)i * d + j];
        pp += c * c;
    }
    return vv > 0 ? sqrt(fmax(0, vv - pp) / vv) : 0;
}

/* Floating parts are allowed where nothing depends on their potential, or
 * where blocking conditions at their edges decide it.  A source that drives
 * a floating part no blocking element touches is an error naming it; the
 * probes that would read an undecided potential are marked (t->undet), and
 * reading one is the error. */
static int check_floating(Net *n, Topo *t, const NetSys *s, const char *when)
{
    Impl *im = n->impl;
    const NetRed *r = &t->r;
    int nf = r->nf, nu = n->nu, np = n->n_probe;
    if (nf == 0)
        return 0;
    unsigned char *is_marg = net_xcalloc((size_t)np + 1, 1);
    for (int k = 0; k < t->nmarg; k++)
        is_marg[t->marg[k]] = 1;
    int *dir = net_xcalloc((size_t)nf, sizeof *dir), rc = 0;
    char err[2048];
    /* a source into a part no blocking element touches: an open source */
    for (int k = 0; k < nu && rc == 0; k++) {
        double *h = im->tmp;
        for (int f = 0; f < nf; f++)
            h[f] = r->Hf[(size_t)f * nu + k];
        if (outside_phi(t, h) <= PHI_TOL)
            continue;
        for (int f = 0; f < nf; f++)
            dir[f] = h[f] != 0;
        netla_floating_msg(s, r, dir, 1, NULL, err, sizeof err);
        rc = -1;
    }
    /* values nothing decides: an error when a block reads one (net_probe) */
    t->undet = net_xcalloc((size_t)np + 1, 1);
    for (int p = 0; p < np; p++)
        t->undet[p] = !is_marg[p] && outside_phi(t, t->cf + (size_t)p * nf) > PHI_TOL;
    for (size_t k = 0; k < (size_t)nf * nu && !t->inject; k++)
        t->inject = r->Hf[k] != 0;
    if (rc)
        diag_err(im->m->diag, im->m->file, 0, 0, "%s%s", when ? when : "", err);
    free(is_marg);
    free(dir);
    return rc;
}

static const char *dom_word(Domain d)
{
    return d == DOM_ELEC ? "current" : d == DOM_ROT ? "torque" : "force";
}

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
    unsigned char *reader = net_xcalloc((size_t)n->n_elem, 1), *member = net_xcalloc((size_t)n->n_elem, 1);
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
        Domain d = net_elem_dom(n->elem[first]);
        const char *meter = d == DOM_ELEC ? "ammeter" : d == DOM_ROT ? "torque sensor" : "force sensor";
        const char *soft = d == DOM_ELEC ? "a resistor" : "a spring or damper";
        diag_err(im->m->diag, im->m->file, 0, 0,
                 "%s%s %s rigid paths in parallel: the %s through each is undefined (any split "
                 "balances the network), and %s read%s it; measure the total with one %s, or put "
                 "%s in one branch", when ? when : "", who, nmem > 1 ? "are" : "is part of", dom_word(d),
                 readers, nread > 1 ? "" : "s", meter, soft);
        rc = -1;
    }
    free(reader);
    free(member);
    return rc;
}

/* Bytes a topology holds. */
static size_t topo_size(const Net *n, const Topo *t)
{
    const NetRed *r = &t->r;
    size_t d = (size_t)r->nx * r->nx + (size_t)r->nx * r->nu + (size_t)r->ne * (r->nx + r->nu) +
               (size_t)r->nl * (r->nx + r->nu) + (size_t)r->nc * (r->nx + 2 * r->nu) +
               (size_t)r->nx * (r->ne + r->nl) + (size_t)r->ne * (r->nf + r->nl) + (size_t)r->nf * r->nu +
               (size_t)n->n_probe * (r->nx + 2 * r->nu + r->nf) + (size_t)t->nmarg * r->ne;
    return d * sizeof(double) + sizeof *t + 64;
}

/* The NetSys of the current stamp (in nb), with its arrays in one block. */
typedef struct {
    NetSys s;
    int *colmap, *rate_ok;
    double *mem;
    const char **names;
    unsigned char *doms;
} Stamp;

static void stamp_free(Stamp *st)
{
    free(st->colmap);
    free(st->rate_ok);
    free(st->mem);
    free(st->names);
    free(st->doms);
}

static int branch_dom(const Impl *im, const Branch *br)
{
    int j = br->a >= 0 ? br->a : br->b;
    return j >= 0 ? im->node_dom[j] : NETLA_DOM_GENERIC;
}

/* Constraints whose coefficients cancel (a joint from a node to itself)
 * carry nothing and are left out (colmap -1); one that still demands a
 * value is short-circuited, an error. */
static int stamp_sys(Net *n, Stamp *st)
{
    Impl *im = n->impl;
    NetBuild *nb = &im->nb;
    int ne = n->n_nodes, nu = n->nu, nl = nb->nind, ncap = nb->ncap, ng = nb->ncond;
    memset(st, 0, sizeof *st);
    st->colmap = net_xcalloc((size_t)nb->ncon + 1, sizeof *st->colmap);
    double *col = net_xcalloc((size_t)ne + 1, sizeof *col);
    int nc = 0;
    for (int c = 0; c < nb->ncon; c++) {
        const Constraint *k = &nb->con[c];
        for (int t = 0; t < k->nt; t++)
            col[nb->ct[k->t0 + t].node] += nb->ct[k->t0 + t].coef;
        int any = 0;
        for (int t = 0; t < k->nt; t++) {
            any |= col[nb->ct[k->t0 + t].node] != 0;
            col[nb->ct[k->t0 + t].node] = 0;
        }
        st->colmap[c] = any ? nc++ : -1;
        if (!any && (k->k != 0 || k->k0 != 0)) {
            free(col);
            return blk_error(n->elem[k->owner], "its constraint has both ends on one node: it is short-circuited");
        }
    }
    free(col);
    size_t nd = (size_t)ne * ncap + ncap + (size_t)ne * ng + ng + (size_t)ne * nl + nl + (size_t)ne * nc +
                (size_t)ne * nu + (size_t)nc * nu + nc;
    double *p = st->mem = net_xcalloc(nd + 1, sizeof(double));
    double *Bc = p; p += (size_t)ne * ncap;
    double *cv = p; p += ncap;
    double *Bg = p; p += (size_t)ne * ng;
    double *gv = p; p += ng;
    double *AL = p; p += (size_t)ne * nl;
    double *Ld = p; p += nl;
    double *Al = p; p += (size_t)ne * nc;
    double *S = p; p += (size_t)ne * nu;
    double *R = p; p += (size_t)nc * nu;
    double *brk = p;
    const char **nm = st->names = net_xcalloc((size_t)(ncap + nl + nc + nu) + 1, sizeof *nm);
    const char **cap_name = nm, **ind_name = nm + ncap, **con_name = nm + ncap + nl, **in_name = nm + ncap + nl + nc;
    unsigned char *dm = st->doms = net_xcalloc((size_t)(ncap + nl + nc + nu) + 1, 1);
    unsigned char *cap_dom = dm, *ind_dom = dm + ncap, *con_dom = dm + ncap + nl, *in_dom = dm + ncap + nl + nc;
    const struct { const Branch *br; int n; double *B, *v; const char **name; unsigned char *dom; } inc[] = {
        { nb->cap, ncap, Bc, cv, cap_name, cap_dom }, { nb->cond, ng, Bg, gv, NULL, NULL },
        { nb->ind, nl, AL, Ld, ind_name, ind_dom },
    };
    for (size_t a = 0; a < sizeof inc / sizeof inc[0]; a++)
        for (int k = 0; k < inc[a].n; k++) {
            const Branch *br = &inc[a].br[k];
            if (br->a >= 0)
                inc[a].B[(size_t)br->a * inc[a].n + k] += 1;
            if (br->b >= 0)
                inc[a].B[(size_t)br->b * inc[a].n + k] -= 1;
            inc[a].v[k] = br->v;
            if (inc[a].name) {
                inc[a].name[k] = n->elem[br->owner]->path;
                inc[a].dom[k] = (unsigned char)branch_dom(im, br);
            }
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
        int j = st->colmap[c], d = -1;
        if (j < 0)
            continue;
        for (int t = 0; t < k->nt; t++) {
            int node = nb->ct[k->t0 + t].node;
            Al[(size_t)node * nc + j] += nb->ct[k->t0 + t].coef;
            d = d < 0 ? im->node_dom[node] : d == im->node_dom[node] ? d : NETLA_DOM_GENERIC;
        }
        R[(size_t)j * nu + k->u] += k->k;
        R[(size_t)j * nu] += k->k0;
        brk[j] = k->brk;
        con_name[j] = n->elem[k->owner]->path;
        con_dom[j] = (unsigned char)(d < 0 ? NETLA_DOM_GENERIC : d);
    }
    st->rate_ok = net_xcalloc((size_t)nu, sizeof *st->rate_ok);
    st->rate_ok[0] = 1;
    for (int k = 1; k < nu; k++) {
        st->rate_ok[k] = net_input_rate_ok(n, k);
        in_name[k] = n->in_blk[k]->path;
        in_dom[k] = netla_dom(net_elem_dom(n->in_blk[k]));
    }
    st->s = (NetSys){
        .ne = ne, .nl = nl, .nc = nc, .nu = nu, .ncap = ncap, .ng = ng,
        .Bc = Bc, .cv = cv, .Bg = Bg, .gv = gv, .AL = AL, .Ld = Ld, .Al = Al, .S = S, .R = R,
        .brk = brk, .rate_ok = st->rate_ok,
        .node_name = (const char *const *)n->node_name, .cap_name = cap_name, .ind_name = ind_name,
        .con_name = con_name, .in_name = in_name,
        .node_dom = im->node_dom, .cap_dom = cap_dom, .ind_dom = ind_dom, .con_dom = con_dom, .in_dom = in_dom,
    };
    return 0;
}

static uint64_t deps_hash(const Net *n, Topo *t);

/* Stamp all elements in their current modes, reduce and cache.  NULL after
 * reporting an error (prefixed by `when`). */
static Topo *topo_build(Net *n, const char *when)
{
    Impl *im = n->impl;
    Model *m = im->m;
    if (net_stamp_all(n, 0) != 0)
        return NULL;
    Stamp st;
    if (stamp_sys(n, &st) != 0) {
        stamp_free(&st);
        return NULL;
    }
    Topo *t = net_xcalloc(1, sizeof *t);
    char err[2048];
    int rc = netla_reduce(&st.s, &t->r, err, sizeof err);
    if (rc != 0) {
        diag_err(m->diag, m->file, 0, 0, "%s%s", when ? when : "", err);
        if (when)
            m->failed = 1;
        stamp_free(&st);
        free(t);
        return NULL;
    }
    probe_rows(n, t, st.colmap);
    margin_rows(n, t);
    if (check_free_reads(n, t, st.colmap, when) != 0 || check_floating(n, t, &st.s, when) != 0) {
        if (when)
            m->failed = 1;
        stamp_free(&st);
        topo_free(t);
        return NULL;
    }
    stamp_free(&st);
    for (int k = 0; k < n->nu; k++)
        if (t->r.needs_rate && t->r.needs_rate[k])
            m->need_rates = 1;
    t->key = net_xcalloc((size_t)im->nkey + 1, sizeof *t->key);
    memcpy(t->key, im->key, (size_t)im->nkey * sizeof *t->key);
    t->hash = key_hash(t->key, im->nkey);
    t->bytes = topo_size(n, t);
    t->deps = deps_hash(n, t);
    hash_insert(im, t);
    m->n_topologies++;
    return t;
}

static int row_depends(const Net *n, const Topo *t, int p, int k);

/* Which probes read which inputs (the sort depends on nothing else of a
 * topology), hashed. */
static uint64_t deps_hash(const Net *n, Topo *t)
{
    const Impl *im = n->impl;
    const Topo *keep = im->cur;
    ((Impl *)im)->cur = t;
    uint64_t h = 1469598103934665603u;
    for (int p = 0; p < n->n_probe; p++)
        for (int k = 1; k < n->nu; k++)
            if (net_probe_depends(n, p, k)) {
                h ^= (uint64_t)p * 1000003u + (uint64_t)k;
                h *= 1099511628211u;
            }
    ((Impl *)im)->cur = (Topo *)keep;
    return h;
}

static void changed_elems(const Net *n, const int *a, const int *b, char *buf, size_t len);

Topo *net_topo_get(Net *n, const int *old_key)
{
    Impl *im = n->impl;
    uint64_t h = key_hash(im->key, im->nkey);
    Topo *t = NULL;
    for (Topo *p = im->hcap ? im->htab[h & (uint64_t)(im->hcap - 1)] : NULL; p && !t; p = p->next)
        if (p->hash == h && !memcmp(p->key, im->key, (size_t)im->nkey * sizeof *im->key))
            t = p;
    if (t)
        im->m->n_topo_hits++;
    else {
        char when[1200], who[1024];
        if (old_key) {      /* for the messages of a new topology: when and who switched */
            changed_elems(n, old_key, im->key, who, sizeof who);
            snprintf(when, sizeof when, "at t = %.9g s, when %s switched: ", im->m->t, who);
        }
        if (!(t = topo_build(n, old_key ? when : NULL)))
            return NULL;
    }
    t->used = ++im->clock;
    if (cache_bytes_total > CACHE_BYTES) {
        Topo *keep = im->cur;
        im->cur = t;           /* the one asked for is not evicted */
        evict(n);
        im->cur = keep;
    }
    return t;
}

void net_cache_reset(void) { cache_bytes_total = 0; }

uint64_t net_deps(const Net *n)
{
    const Topo *t = ((const Impl *)n->impl)->cur;
    return t ? t->deps : 0;
}

/*---- state maps ----*/

void net_full_state(const Net *n, const Topo *t, const double *x, const double *u, double *e, double *i)
{
    const NetRed *r = &t->r;
    net_gemv(r->Pe, n->n_nodes, r->nx, x, e, 0);
    net_gemv(r->Qe, n->n_nodes, n->nu, u, e, 1);
    net_gemv(r->Pi, r->nl, r->nx, x, i, 0);
    net_gemv(r->Qi, r->nl, n->nu, u, i, 1);
}

void net_project(Net *n, const Topo *t, const double *e, const double *i, double *xs)
{
    const NetRed *r = &t->r;
    net_gemv(r->Te, r->nx, n->n_nodes, e, xs, 0);
    net_gemv(r->Ti, r->nx, r->nl, i, xs, 1);
    for (int k = r->nx; k < n->nx_max; k++)
        xs[k] = 0;
    n->nx = r->nx;
}

static void msg_sys(const Net *n, NetSys *s);

/*---- evaluation, once per generation of the model ----*/

/* The inputs of this evaluation.  Within one, a block that drives an input
 * may run after a sensor has read a probe that does not depend on it (a
 * speed read before the controller that sets the torque): the inputs are
 * read again at each use, and where one has changed, what was derived from
 * the old values (state rates, phi, probes) is derived afresh. */
static void need_inputs(Net *n)
{
    Impl *im = n->impl;
    size_t sz = (size_t)n->nu * sizeof *im->u;
    if (im->gen_u != im->m->gen) {
        net_read_inputs(n, im->u, im->ud);
        im->gen_u = im->m->gen;
        n->u_dirty = 0;
        return;
    }
    if (!n->u_dirty)
        return;
    n->u_dirty = 0;
    net_read_inputs(n, im->u2, im->ud2);
    if (!memcmp(im->u, im->u2, sz) && !memcmp(im->ud, im->ud2, sz))
        return;
    im->gen_xd = 0;
    const Topo *t = im->cur;
    if (t && t->nphi) {      /* phi moves with the inputs: every probe on it */
        im->gen_phi = im->gen_phid = 0;
        memset(im->pgen, 0, (size_t)n->n_probe * sizeof *im->pgen);
    } else if (t) {           /* the probes that read a changed input directly */
        uint64_t changed = 0;
        for (int k = 1; k < n->nu; k++)
            if (im->u[k] != im->u2[k] || im->ud[k] != im->ud2[k])
                changed |= (uint64_t)1 << (k % 64);
        for (int p = 0; p < n->n_probe; p++)
            if (t->pin[p] & changed)
                im->pgen[p] = 0;
    }
    memcpy(im->u, im->u2, sz);
    memcpy(im->ud, im->ud2, sz);
}

static void need_xd(Net *n)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    need_inputs(n);
    if (im->gen_xd == im->m->gen)
        return;
    const double *xs = im->m->x + n->x_off;
    net_gemv(t->r.A, t->r.nx, t->r.nx, xs, im->xd, 0);
    net_gemv(t->r.B, t->r.nx, n->nu, im->u, im->xd, 1);
    im->gen_xd = im->m->gen;
}

/* cx x + cu u + cud u' of probe p (phi = 0), or its rate. */
static double probe_base(Net *n, const Topo *t, int p, int rate)
{
    Impl *im = n->impl;
    int nx = t->r.nx, nu = n->nu;
    const double *cx = t->cx + (size_t)p * nx, *cu = t->cu + (size_t)p * nu, *cud = t->cud + (size_t)p * nu;
    const double *x = rate ? im->xd : im->m->x + n->x_off, *u = rate ? im->ud : im->u;
    double v = 0;
    for (int j = 0; j < nx; j++)
        v += cx[j] * x[j];
    for (int j = 0; j < nu; j++)
        v += cu[j] * u[j];
    if (!rate)
        for (int j = 0; j < nu; j++)
            v += cud[j] * im->ud[j];      /* the u'' of the cud part is not known: 0 */
    return v;
}

/* The Chebyshev centre of the blocking conditions in the floating
 * directions they span: psi maximising t with every condition at most -t
 * (normalised), b_k + a_k psi <= -t |a_k|.  One direction (the usual case: a
 * bridge's AC side against its DC side): the midpoint of the interval the
 * conditions leave, or its one end.  More: vertices of the small LP, within
 * a box where it is open. */
static double phi_solve(int nm, int d, const double *a, const double *b, double *psi)
{
    memset(psi, 0, (size_t)d * sizeof *psi);
    if (d == 1) {
        double lo = -INFINITY, hi = INFINITY;
        for (int k = 0; k < nm; k++) {
            if (a[k] > 0)
                hi = fmin(hi, -b[k] / a[k]);
            else if (a[k] < 0)
                lo = fmax(lo, -b[k] / a[k]);
        }
        psi[0] = isfinite(lo) && isfinite(hi) ? 0.5 * (lo + hi) : isfinite(hi) ? hi : isfinite(lo) ? lo : 0;
        return isfinite(lo) && isfinite(hi) ? 0.5 * (hi - lo) : INFINITY;
    }
    /* rows: the conditions, then the box |psi_j| <= B */
    double B = 1;
    for (int k = 0; k < nm; k++)
        B = fmax(B, fabs(b[k]));
    B *= 1e3;
    int nr = nm + 2 * d, nv = d + 1, best_ok = 0;
    double best_t = -INFINITY;
    double *Arow = malloc((size_t)nr * nv * sizeof *Arow), *rhs = malloc((size_t)nr * sizeof *rhs);
    double *M = malloc((size_t)nv * nv * sizeof *M), *z = malloc((size_t)nv * sizeof *z);
    int *sel = malloc((size_t)nv * sizeof *sel), *piv = malloc((size_t)nv * sizeof *piv);
    if (!Arow || !rhs || !M || !z || !sel || !piv)
        goto done;
    for (int k = 0; k < nm; k++) {
        double na = 0;
        for (int j = 0; j < d; j++)
            na += a[(size_t)k * d + j] * a[(size_t)k * d + j];
        for (int j = 0; j < d; j++)
            Arow[(size_t)k * nv + j] = a[(size_t)k * d + j];
        Arow[(size_t)k * nv + d] = sqrt(na);
        rhs[k] = -b[k];
    }
    for (int j = 0; j < 2 * d; j++) {
        double *r = Arow + (size_t)(nm + j) * nv;
        memset(r, 0, (size_t)nv * sizeof *r);
        r[j / 2] = j % 2 ? -1 : 1;
        rhs[nm + j] = B;
    }
    for (int k = 0; k < nv; k++)
        sel[k] = k;
    for (;;) {      /* every nv-subset of the rows as the active set */
        for (int i = 0; i < nv; i++)
            memcpy(M + (size_t)i * nv, Arow + (size_t)sel[i] * nv, (size_t)nv * sizeof *M);
        for (int i = 0; i < nv; i++)
            z[i] = rhs[sel[i]];
        if (LAPACKE_dgesv(LAPACK_ROW_MAJOR, nv, 1, M, nv, piv, z, 1) == 0 && z[d] > best_t) {
            int ok = 1;
            for (int k = 0; k < nr && ok; k++) {
                double s = 0;
                for (int j = 0; j < nv; j++)
                    s += Arow[(size_t)k * nv + j] * z[j];
                ok = s <= rhs[k] + 1e-9 * (fabs(rhs[k]) + B * 1e-3);
            }
            if (ok) {
                best_t = z[d];
                best_ok = 1;
                memcpy(psi, z, (size_t)d * sizeof *psi);
            }
        }
        int i = nv - 1;
        while (i >= 0 && sel[i] == nr - nv + i)
            i--;
        if (i < 0)
            break;
        sel[i]++;
        for (int j = i + 1; j < nv; j++)
            sel[j] = sel[j - 1] + 1;
    }
done:
    free(Arow);
    free(rhs);
    free(M);
    free(z);
    free(sel);
    free(piv);
    return best_ok ? best_t : INFINITY;
}

/* phi (nf) of this generation, and with rates its derivative: the centre
 * moves with the conditions that bound it, so its rate comes from theirs. */
static void need_phi(Net *n, int rate)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    unsigned long *g = rate ? &im->gen_phid : &im->gen_phi;
    need_inputs(n);
    if (*g == im->m->gen)
        return;
    int nf = t->r.nf, d = t->nphi, nm = t->nmarg;
    double *out = rate ? im->phid : im->phi;
    memset(out, 0, (size_t)nf * sizeof *out);
    *g = im->m->gen;
    if (!rate) {
        im->phi_t = INFINITY;
        im->phi_bind = net_grow(im->phi_bind, &im->c_bind, nm + 1, sizeof *im->phi_bind);
        memset(im->phi_bind, 0, (size_t)(nm + 1) * sizeof *im->phi_bind);
    }
    if (d == 0)
        return;
    need_inputs(n);
    if (rate)
        need_xd(n);
    double *a = net_xcalloc((size_t)nm * d + 1, sizeof *a), *b = net_xcalloc((size_t)nm + 1, sizeof *b);
    double *psi = net_xcalloc((size_t)d, sizeof *psi);
    for (int k = 0; k < nm; k++) {
        const double *cf = t->cf + (size_t)t->marg[k] * nf;
        for (int j = 0; j < d; j++)
            for (int i = 0; i < nf; i++)
                a[(size_t)k * d + j] += cf[i] * t->Vphi[(size_t)i * d + j];
        b[k] = probe_base(n, t, t->marg[k], 0);
    }
    double tstar = phi_solve(nm, d, a, b, psi);
    if (!rate) {
        /* infeasible (t* < 0): which conditions bind, for the event check */
        im->phi_t = tstar;
        double bmax = 0;
        for (int k = 0; k < nm; k++)
            bmax = fmax(bmax, fabs(b[k]));
        im->phi_tol = FIT_REL * bmax + FIT_ABS;
        for (int k = 0; k < nm; k++) {
            double na = 0, v = b[k];
            for (int j = 0; j < d; j++) {
                na += a[(size_t)k * d + j] * a[(size_t)k * d + j];
                v += a[(size_t)k * d + j] * psi[j];
            }
            na = sqrt(na);
            im->phi_bind[k] = na > 0 ? (v / na >= -tstar - 1e-9 * (fabs(tstar) + bmax) - FIT_ABS ? 1 : -1) : 0;
        }
    }
    if (rate) {
        /* psi is a combination of the bounds that are active at it: step each
         * condition by its rate over a short time and solve again */
        double *bd = net_xcalloc((size_t)nm + 1, sizeof *bd), *psi2 = net_xcalloc((size_t)d, sizeof *psi2);
        double bmax = 0, bdmax = 0;
        for (int k = 0; k < nm; k++) {
            bd[k] = probe_base(n, t, t->marg[k], 1);
            bmax = fmax(bmax, fabs(b[k]));
            bdmax = fmax(bdmax, fabs(bd[k]));
        }
        /* a step far below the distance between two bounds' crossings */
        double h = bdmax > 0 ? 1e-9 * (1 + bmax) / bdmax : 1;
        for (int k = 0; k < nm; k++)
            b[k] += h * bd[k];
        free(bd);
        (void)phi_solve(nm, d, a, b, psi2);
        for (int j = 0; j < d; j++)
            psi[j] = (psi2[j] - psi[j]) / h;
        free(psi2);
    }
    for (int i = 0; i < nf; i++)
        for (int j = 0; j < d; j++)
            out[i] += t->Vphi[(size_t)i * d + j] * psi[j];
    free(a);
    free(b);
    free(psi);
}

/* A block reads a value on a floating part that no blocking condition
 * decides: the error names the nodes and the block (once). */
static void undetermined(Net *n, const Topo *t, int p)
{
    Impl *im = n->impl;
    if (im->m->failed)
        return;
    const BlockCtx *reader = NULL;
    for (int e = 0; e < n->n_elem && !reader; e++)
        if (p >= n->elem[e]->probe0 && p < n->elem[e]->probe0 + n->elem[e]->n_probes)
            reader = n->elem[e];
    int nf = t->r.nf, *dir = net_xcalloc((size_t)nf, sizeof *dir);
    for (int f = 0; f < nf; f++)
        dir[f] = fabs(t->cf[(size_t)p * nf + f]) > 1e-9;
    char who[600], err[2048];
    snprintf(who, sizeof who, "'%s'", reader ? reader->path : "?");
    NetSys ms;
    msg_sys(n, &ms);
    netla_floating_msg(&ms, &t->r, dir, 0, who, err, sizeof err);
    free((void *)ms.in_name);
    free((void *)ms.in_dom);
    free(dir);
    Model *m = im->m;
    if (m->n_steps + m->n_events > 0 || m->t != 0)
        diag_err(m->diag, m->file, 0, 0, "at t = %.9g s: %s", m->t, err);
    else
        diag_err(m->diag, m->file, 0, 0, "%s", err);
    m->failed = 1;
}

double net_probe(Net *n, int p)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t || p < 0 || p >= n->n_probe)
        return 0;
    need_inputs(n);
    if (im->pgen[p] == im->m->gen)
        return n->probe[p];
    if (t->undet && t->undet[p] && !im->snap)    /* within an instant it may be passing */
        undetermined(n, t, p);
    double v = probe_base(n, t, p, 0);
    int nf = t->r.nf;
    if (nf && t->nphi) {
        const double *cf = t->cf + (size_t)p * nf;
        int any = 0;
        for (int i = 0; i < nf && !any; i++)
            any = cf[i] != 0;
        if (any) {
            need_phi(n, 0);
            for (int i = 0; i < nf; i++)
                v += cf[i] * im->phi[i];
        }
    }
    if (im->forced && im->forced[p])
        v = im->forced[p] == 1 ? INFINITY : -INFINITY;
    n->probe[p] = v;
    im->pgen[p] = im->m->gen;
    return v;
}

double net_probe_scale(Net *n, int p, int rate)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t || p < 0 || p >= n->n_probe)
        return 0;
    need_inputs(n);
    if (rate)
        need_xd(n);
    int nx = t->r.nx, nu = n->nu, nf = t->r.nf;
    const double *cx = t->cx + (size_t)p * nx, *cu = t->cu + (size_t)p * nu, *cud = t->cud + (size_t)p * nu;
    const double *x = rate ? im->xd : im->m->x + n->x_off, *u = rate ? im->ud : im->u;
    double s = 0;
    for (int j = 0; j < nx; j++)
        s += fabs(cx[j] * x[j]);
    for (int j = 0; j < nu; j++)
        s += fabs(cu[j] * u[j]);
    if (!rate)
        for (int j = 0; j < nu; j++)
            s += fabs(cud[j] * im->ud[j]);
    if (nf && t->nphi) {
        need_phi(n, rate);
        for (int f = 0; f < nf; f++)
            s += fabs(t->cf[(size_t)p * nf + f] * (rate ? im->phid : im->phi)[f]);
    }
    /* a value that is a small difference of large ones (a current just
     * commutated, a state projected at an event) carries the round-off of
     * the network's own scale */
    if (!rate)
        s += t->through[p] ? im->iscale : im->escale;
    return s;
}

double net_probe_rate(Net *n, int p)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t || p < 0 || p >= n->n_probe)
        return 0;
    need_xd(n);
    double v = probe_base(n, t, p, 1);
    int nf = t->r.nf;
    if (nf && t->nphi) {
        const double *cf = t->cf + (size_t)p * nf;
        need_phi(n, 1);
        for (int i = 0; i < nf; i++)
            v += cf[i] * im->phid[i];
    }
    return v;
}

/* Does row p of t read input k directly?  Round-off of the reduction is no
 * dependence: compare with the row's size. */
static int row_depends(const Net *n, const Topo *t, int p, int k)
{
    const double *cx = t->cx + (size_t)p * t->r.nx, *cu = t->cu + (size_t)p * n->nu;
    const double *cud = t->cud + (size_t)p * n->nu;
    double big = 1;
    for (int j = 0; j < t->r.nx; j++)
        big = fmax(big, fabs(cx[j]));
    for (int j = 0; j < n->nu; j++)
        big = fmax(big, fmax(fabs(cu[j]), fabs(cud[j])));
    return fabs(cu[k]) > 1e-10 * big || fabs(cud[k]) > 1e-10 * big;
}

int net_probe_depends(const Net *n, int p, int k)
{
    const Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t || p < 0 || p >= n->n_probe || k < 0 || k >= n->nu)
        return 0;
    if (row_depends(n, t, p, k))
        return 1;
    /* a value on a floating part depends on every condition that decides phi */
    int nf = t->r.nf, onphi = 0;
    for (int i = 0; i < nf && t->nphi && !onphi; i++)
        onphi = t->cf[(size_t)p * nf + i] != 0;
    for (int m = 0; onphi && m < t->nmarg; m++)
        if (row_depends(n, t, t->marg[m], k))
            return 1;
    return 0;
}

void net_derivs(Net *n, const double *x, double *dx)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    if (!t)
        return;
    need_inputs(n);
    const double *xs = x + n->x_off;
    double *dxs = dx + n->x_off;
    net_gemv(t->r.A, t->r.nx, t->r.nx, xs, dxs, 0);
    net_gemv(t->r.B, t->r.nx, n->nu, im->u, dxs, 1);
    for (int k = t->r.nx; k < n->nx_max; k++)
        dxs[k] = 0;
    if (x == im->m->x) {          /* the same evaluation: the rates of probes reuse it */
        memcpy(im->xd, dxs, (size_t)t->r.nx * sizeof *im->xd);
        im->gen_xd = im->m->gen;
    }
}

/*---- floating parts driven by a source: zero crossings and fit ----*/

/* The injection h = Hf u into the floating directions and its tolerance. */
static double injection(Net *n, const Topo *t, double *h, double *hd)
{
    Impl *im = n->impl;
    int nf = t->r.nf, nu = n->nu;
    double scale = 0;
    for (int f = 0; f < nf; f++) {
        double s = 0, sd = 0;
        for (int k = 0; k < nu; k++) {
            double c = t->r.Hf[(size_t)f * nu + k];
            s += c * im->u[k];
            sd += c * im->ud[k];
            scale = fmax(scale, fabs(c * im->u[k]));
        }
        h[f] = s;
        if (hd)
            hd[f] = sd;
    }
    return FIT_REL * scale + FIT_ABS;
}

void net_zc(Net *n, double *g)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    g[0] = g[1] = -1;
    if (!t || !t->inject)
        return;
    need_inputs(n);
    double *h = im->tmp, tol = injection(n, t, h, NULL), up = -INFINITY, dn = -INFINITY;
    for (int f = 0; f < t->r.nf; f++) {
        up = fmax(up, h[f]);
        dn = fmax(dn, -h[f]);
    }
    /* offset by twice the tolerance, like the elements' conditions */
    g[0] = up - 2 * tol;
    g[1] = dn - 2 * tol;
}

/* Force the blocking conditions that a spike d (node impulse, or with phi
 * the direction hphi over the floating directions) reaches first: the
 * smallest s with b_k + s r_k = 0 among those it forward-biases.  Returns
 * how many were forced. */
static int force_first(Net *n, const double *d, const double *hphi)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    int ne = n->n_nodes, nf = t->r.nf, nm = t->nmarg, nforced = 0;
    double *r = net_xcalloc((size_t)nm + 1, sizeof *r), rmax = 0, smin = INFINITY;
    for (int k = 0; k < nm; k++) {
        if (d)
            for (int j = 0; j < ne; j++)
                r[k] += t->me[(size_t)k * ne + j] * d[j];
        if (hphi)
            for (int f = 0; f < nf; f++)
                r[k] += t->cf[(size_t)t->marg[k] * nf + f] * hphi[f];
        rmax = fmax(rmax, fabs(r[k]));
    }
    for (int k = 0; k < nm; k++)
        if (r[k] > 1e-9 * rmax && rmax > 0)
            smin = fmin(smin, fmax(0, -net_probe(n, t->marg[k])) / r[k]);
    for (int k = 0; k < nm && isfinite(smin); k++)
        if (r[k] > 1e-9 * rmax && fmax(0, -net_probe(n, t->marg[k])) / r[k] <= smin * (1 + 1e-9) + 1e-300) {
            im->forced[t->marg[k]] = 1;
            nforced++;
        }
    free(r);
    return nforced;
}

/* The names of the network's nodes and inputs, for messages after the
 * stamp that built a topology is gone. */
static void msg_sys(const Net *n, NetSys *s)
{
    const Impl *im = n->impl;
    memset(s, 0, sizeof *s);
    s->ne = n->n_nodes;
    s->nu = n->nu;
    s->node_name = (const char *const *)n->node_name;
    s->node_dom = im->node_dom;
    const char **in = net_xcalloc((size_t)n->nu, sizeof *in);
    unsigned char *dom = net_xcalloc((size_t)n->nu, 1);
    for (int k = 1; k < n->nu; k++) {
        in[k] = n->in_blk[k]->path;
        dom[k] = netla_dom(net_elem_dom(n->in_blk[k]));
    }
    s->in_name = in;
    s->in_dom = dom;
}

/* Does the state fit the current topology at this event instant?  If an
 * inductive through value would jump, or a source drives a floating part,
 * force the blocking elements that take it up: 1.  Fits: 0.  Nothing can
 * take it up: -1, reported. */
static int fit(Net *n)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    Model *m = im->m;
    int nl = t->r.nl, nf = t->r.nf;
    need_inputs(n);
    if (t->inject) {
        double *h = net_xcalloc((size_t)nf + 1, sizeof *h), *hd = net_xcalloc((size_t)nf + 1, sizeof *hd);
        double tol = injection(n, t, h, hd), tau = 1e-9 * (1 + fabs(m->t)), big = 0;
        for (int f = 0; f < nf; f++) {
            if (fabs(h[f]) <= tol && fabs(h[f] + hd[f] * tau) > tol)
                h[f] += hd[f] * tau;      /* leaving zero now: it drives the part right after */
            big = fmax(big, fabs(h[f]));
        }
        int rc = 0;
        if (big > tol) {
            rc = force_first(n, NULL, h) ? 1 : -1;
            if (rc < 0) {
                char err[2048];
                int *dir = net_xcalloc((size_t)nf, sizeof *dir);
                for (int f = 0; f < nf; f++)
                    dir[f] = fabs(h[f]) > tol;
                NetSys ms;
                msg_sys(n, &ms);
                netla_floating_msg(&ms, &t->r, dir, 1, NULL, err, sizeof err);
                free((void *)ms.in_name);
                free((void *)ms.in_dom);
                free(dir);
                diag_err(m->diag, m->file, 0, 0, "at t = %.9g s: %s", m->t, err);
            }
        }
        free(h);
        free(hd);
        if (rc)
            return rc;
    }
    /* inductive through values the topology does not carry.  At the start
     * they are the users' initial values, which need not fit any topology:
     * the projection moves them and net_warn_start says so. */
    if (m->at_start)
        return 0;
    const double *xs = m->x + n->x_off;
    double *inew = im->i, scale = im->iscale, big = 0;
    net_gemv(t->r.Pi, nl, t->r.nx, xs, inew, 0);
    for (int l = 0; l < nl; l++)
        inew[l] -= im->i0[l];
    for (int l = 0; l < nl; l++)
        big = fmax(big, fabs(inew[l]));
    if (big <= FIT_REL * scale + FIT_ABS)
        return 0;
    double *d = im->e;
    net_gemv(t->r.Dsp, n->n_nodes, nl, inew, d, 0);
    if (t->nmarg && force_first(n, d, NULL))
        return 1;
    /* nothing takes it up: name the elements whose through value jumps */
    unsigned char *flag = net_xcalloc((size_t)n->n_elem, 1);
    const NetBuild *nb = &im->nb;
    double worst = 0;
    for (int l = 0; l < nl; l++)
        if (fabs(inew[l]) > FIT_REL * scale + FIT_ABS) {
            flag[nb->ind[l].owner] = 1;
            worst = fmax(worst, fabs(im->i0[l]));
        }
    char who[1024];
    elem_list(n, flag, who, sizeof who);
    int el = 0;
    for (int e = 0; e < n->n_elem; e++)
        el |= flag[e] && net_elem_dom(n->elem[e]) == DOM_ELEC;
    diag_err(m->diag, m->file, 0, 0,
             el ? "at t = %.9g s: %s would have its current (up to %g A) interrupted at once: nothing in the circuit "
                  "can take it up (no conducting or freewheeling path); add a freewheeling diode or a "
                  "snubber, or check the switches' gate signals"
                : "at t = %.9g s: %s would have its force or torque (up to %g) released at once: nothing can take it "
                  "up; add a damper or a mass at the node between them",
             m->t, who, worst);
    free(flag);
    return -1;
}

/*---- events ----*/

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

void net_event_begin(Net *n)
{
    Impl *im = n->impl;
    if (!im->cur)
        return;
    need_inputs(n);
    /* at the start, the users' initial values are what the topology must
     * carry (net_start kept them); later the state before the instant */
    if (!im->m->at_start)
        net_full_state(n, im->cur, im->m->x + n->x_off, im->u, im->e, im->i0);
    for (int l = 0; l < im->nb.nind; l++)
        im->iscale = fmax(im->iscale, fabs(im->i0[l]));
    for (int j = 0; j < n->n_nodes; j++)
        im->escale = fmax(im->escale, fabs(im->e[j]));
    im->snap = 1;
    memset(im->forced, 0, (size_t)n->n_probe + 1);
}

void net_event_end(Net *n)
{
    Impl *im = n->impl;
    im->snap = 0;
    memset(im->forced, 0, (size_t)n->n_probe + 1);
    im->m->gen++;
}

int net_retopo(Net *n, double *x)
{
    Impl *im = n->impl;
    Topo *old = im->cur;
    Model *m = im->m;
    if (!old)
        return 0;
    net_fill_key(n, im->key);
    int changed = memcmp(im->key, old->key, (size_t)im->nkey * sizeof *im->key) != 0;
    if (changed) {
        double *xs = x + n->x_off;
        need_inputs(n);
        net_full_state(n, old, xs, im->u, im->e, im->i);
        Topo *t = net_topo_get(n, old->key);
        if (!t)
            return -1;
        /* capacitive part from now, inductive part from before the instant */
        net_project(n, t, im->e, im->snap ? im->i0 : im->i, xs);
        im->cur = t;
        m->gen++;
        if (t->deps != old->deps)
            changed = 2;        /* which probes read which inputs changed: sort again */
    }
    return changed;
}

int net_event_check(Net *n)
{
    Impl *im = n->impl;
    const Topo *t = im->cur;
    Model *m = im->m;
    if (!t || !im->snap)
        return 0;
    memset(im->forced, 0, (size_t)n->n_probe + 1);
    m->gen++;
    if (t->nphi) {
        /* no potential of a floating part keeps every blocking element at its
         * edge blocked: those at the violated ends conduct together, the
         * others stay as they are; the rest is decided in the next pass */
        need_phi(n, 0);
        if (im->phi_t < -im->phi_tol) {
            for (int k = 0; k < t->nmarg; k++)
                if (im->phi_bind[k])
                    im->forced[t->marg[k]] = im->phi_bind[k] > 0 ? 1 : 2;
            m->gen++;
            return 1;
        }
    }
    int f = fit(n);
    if (f < 0) {
        m->failed = 1;
        return -1;
    }
    m->gen++;
    return f;
}
