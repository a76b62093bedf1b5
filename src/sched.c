/* sched.c: the order of evaluation.  Blocks are sorted by direct
 * feedthrough (a block comes after every block whose output it reads
 * directly, and a physical block after the sources its probes depend on in
 * the current topology); a loop of such dependencies is an algebraic loop.
 * Also which outputs have known time derivatives (rates).
 * SPDX-License-Identifier: MIT */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "net.h"

/* Edges: for each block, the blocks whose outputs it needs first. */
typedef struct { int *adj; int *off; } Graph;

static int add_dep(int **deps, int *nd, int *cap, int v)
{
    for (int k = 0; k < *nd; k++)
        if ((*deps)[k] == v)
            return 0;
    if (*nd == *cap) {
        int c = *cap ? 2 * *cap : 8;
        int *d = realloc(*deps, (size_t)c * sizeof **deps);
        if (!d)
            return -1;
        *deps = d;
        *cap = c;
    }
    (*deps)[(*nd)++] = v;
    return 1;
}

/* 0, or -1 when out of memory (gr is then empty). */
static int build_graph(Model *m, Graph *gr)
{
    int n = m->n_blk, rc = 0;
    int **deps = calloc((size_t)n + 1, sizeof *deps);
    int *nd = calloc((size_t)n + 1, sizeof *nd), *cap = calloc((size_t)n + 1, sizeof *cap);
    gr->off = gr->adj = NULL;
    if (!deps || !nd || !cap)
        rc = -1;
    for (int i = 0; i < n && rc == 0; i++) {
        BlockCtx *b = &m->blk[i];
        for (int k = 0; k < b->n_in; k++)
            if (b->in[k].feedthrough && b->in[k].src_blk >= 0 &&
                add_dep(&deps[i], &nd[i], &cap[i], b->in[k].src_blk) < 0)
                rc = -1;
        if (b->net && b->n_probes && !(b->type->flags & BT_PROBE_STATIC)) {
            Net *net = b->net;
            for (int u = 1; u < net->nu; u++) {
                int dep = 0;
                for (int p = 0; p < b->n_probes && !dep; p++)
                    dep = net_probe_depends(net, b->probe0 + p, u);
                int src = net_input_block(net, u);
                if (dep && src >= 0 && src != i && add_dep(&deps[i], &nd[i], &cap[i], src) < 0)
                    rc = -1;
            }
        }
    }
    int tot = 0;
    for (int i = 0; i < n && rc == 0; i++)
        tot += nd[i];
    if (rc == 0) {
        gr->off = malloc((size_t)(n + 1) * sizeof *gr->off);
        gr->adj = malloc((size_t)(tot + 1) * sizeof *gr->adj);
        rc = gr->off && gr->adj ? 0 : -1;
    }
    for (int i = 0, k = 0; i < n && rc == 0; i++) {
        gr->off[i] = k;
        if (nd[i])
            memcpy(gr->adj + k, deps[i], (size_t)nd[i] * sizeof(int));
        k += nd[i];
        gr->off[n] = k;
    }
    for (int i = 0; deps && i < n; i++)
        free(deps[i]);
    free(deps);
    free(nd);
    free(cap);
    if (rc) {
        free(gr->off);
        free(gr->adj);
        gr->off = gr->adj = NULL;
    }
    return rc;
}

/* Depth-first order; a back edge is an algebraic loop: report the cycle. */
int sched_sort(Model *m, DiagList *d)
{
    int n = m->n_blk;
    Graph gr;
    int gc = build_graph(m, &gr);
    int *state = calloc((size_t)n + 1, sizeof *state);    /* 0 new, 1 open, 2 done */
    int *stack = malloc((size_t)(n + 1) * sizeof *stack);
    int *edge = malloc((size_t)(n + 1) * sizeof *edge);
    int *sched = malloc((size_t)(n + 1) * sizeof *m->sched);
    int rc = 0;
    if (gc || !state || !stack || !edge || !sched) {
        diag_err(d, m->file, 0, 0, "out of memory while sorting the blocks");
        free(sched);
        rc = -1;
        n = 0;                  /* skip the sort; the old order stays */
    } else {
        free(m->sched);
        m->sched = sched;
        m->n_sched = 0;
    }
    for (int root = 0; root < n && rc == 0; root++) {
        if (state[root])
            continue;
        int sp = 0;
        stack[sp] = root;
        edge[sp] = gr.off[root];
        state[root] = 1;
        while (sp >= 0 && rc == 0) {
            int v = stack[sp];
            if (edge[sp] < gr.off[v + 1]) {
                int w = gr.adj[edge[sp]++];
                if (state[w] == 0) {
                    state[w] = 1;
                    stack[++sp] = w;
                    edge[sp] = gr.off[w];
                } else if (state[w] == 1) {
                    /* the loop is the stack from w up to v */
                    char msg[4096];
                    int len = 0, start = sp;
                    while (start > 0 && stack[start] != w)
                        start--;
                    /* stack[k+1] feeds stack[k]: print in the direction of the signals */
                    for (int k = sp; k >= start && len < (int)sizeof msg - 300; k--)
                        len += snprintf(msg + len, sizeof msg - (size_t)len, "'%s' -> ", m->blk[stack[k]].path);
                    snprintf(msg + len, sizeof msg - (size_t)len, "'%s'", m->blk[stack[sp]].path);
                    diag_err(d, m->file, 0, 0, "algebraic loop: %s", msg);
                    diag_hint(d, "every block on the loop passes its input straight to its output; "
                                 "break it with a block that has state (Integrator, Unit Delay, Transfer Function)");
                    rc = -1;
                }
            } else {
                state[v] = 2;
                m->blk[v].order = m->n_sched;
                m->sched[m->n_sched++] = v;
                sp--;
            }
        }
    }
    free(state);
    free(stack);
    free(edge);
    free(gr.adj);
    free(gr.off);
    return rc;
}

/* The order depends on the topologies only through which probes read which
 * inputs: orders already found are kept by that signature (a PWM-switched
 * bridge meets a handful of them, thousands of times). */
enum { SCHED_CACHE = 64 };

struct SchedCache {
    uint64_t key[SCHED_CACHE];
    int *order[SCHED_CACHE];
    int n, next;
};

void sched_cache_free(Model *m)
{
    struct SchedCache *c = m->sched_cache;
    if (!c)
        return;
    for (int k = 0; k < c->n; k++)
        free(c->order[k]);
    free(c);
    m->sched_cache = NULL;
}

int model_resort(Model *m)
{
    uint64_t key = 1469598103934665603u;
    for (int n = 0; n < m->n_net; n++) {
        key ^= net_deps(m->net[n]);
        key *= 1099511628211u;
    }
    struct SchedCache *c = m->sched_cache;
    if (!c && !(c = m->sched_cache = calloc(1, sizeof *c)))
        return sched_sort(m, m->diag);
    for (int k = 0; k < c->n; k++)
        if (c->key[k] == key) {
            memcpy(m->sched, c->order[k], (size_t)m->n_sched * sizeof *m->sched);
            for (int j = 0; j < m->n_sched; j++)
                m->blk[m->sched[j]].order = j;
            return 0;
        }
    if (sched_sort(m, m->diag) != 0)
        return -1;
    int slot = c->n < SCHED_CACHE ? c->n++ : c->next++ % SCHED_CACHE;
    free(c->order[slot]);
    c->order[slot] = malloc((size_t)(m->n_sched + 1) * sizeof *c->order[slot]);
    if (c->order[slot]) {
        memcpy(c->order[slot], m->sched, (size_t)m->n_sched * sizeof *m->sched);
        c->key[slot] = key;
    } else
        c->key[slot] = 0, c->n = slot;
    return 0;
}

/*---- rates ----*/

/* An output's rate is known when its block has a .rate callback and every
 * input it reads has a known rate.  Propagated from the sources along the
 * signals, so that it is linear in blocks and signals whatever their order
 * in the file; -1 when out of memory. */
static int mark_rates(Model *m)
{
    int n = m->n_blk, ne = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < m->blk[i].n_in; k++)
            ne += m->blk[i].in[k].src_blk >= 0;
    int *off = calloc((size_t)n + 2, sizeof *off), *dst = malloc(((size_t)ne + 1) * sizeof *dst);
    int *port = malloc(((size_t)ne + 1) * sizeof *port), *need = malloc(((size_t)n + 1) * sizeof *need);
    int *queue = malloc(((size_t)n + 1) * sizeof *queue);
    int rc = off && dst && port && need && queue ? 0 : -1;
    for (int i = 0; i < n && rc == 0; i++)      /* the signals grouped by their source */
        for (int k = 0; k < m->blk[i].n_in; k++)
            if (m->blk[i].in[k].src_blk >= 0)
                off[m->blk[i].in[k].src_blk + 2]++;
    for (int i = 0; i < n && rc == 0; i++)
        off[i + 2] += off[i + 1];
    int len = 0;
    for (int i = 0; i < n && rc == 0; i++) {
        BlockCtx *b = &m->blk[i];
        int cand = b->type->rate && !(b->type->flags & BT_PHYSICAL);
        need[i] = cand ? 0 : -1;
        for (int k = 0; k < b->n_in; k++) {
            const InPort *in = &b->in[k];
            if (in->src_blk >= 0) {
                int e = off[in->src_blk + 1]++;
                dst[e] = i;
                port[e] = in->src_port;
            }
            if (cand && (in->src_blk < 0 || !m->blk[in->src_blk].out[in->src_port].rate_ok))
                need[i] = in->src_blk < 0 || need[i] < 0 ? -1 : need[i] + 1;
        }
        if (need[i] == 0)
            queue[len++] = i;
    }
    for (int h = 0; h < len && rc == 0; h++) {
        BlockCtx *b = &m->blk[queue[h]];
        for (int e = off[queue[h]]; e < off[queue[h] + 1]; e++)
            if (!b->out[port[e]].rate_ok && need[dst[e]] > 0 && --need[dst[e]] == 0)
                queue[len++] = dst[e];
        for (int k = 0; k < b->n_out; k++)
            b->out[k].rate_ok = 1;
    }
    free(off);
    free(dst);
    free(port);
    free(need);
    free(queue);
    return rc;
}

void sched_mark_rates(Model *m)
{
    if (mark_rates(m) == 0)
        return;
    /* out of memory: the same fixed point, by passes over all blocks */
    for (int changed = 1; changed;) {
        changed = 0;
        for (int i = 0; i < m->n_blk; i++) {
            BlockCtx *b = &m->blk[i];
            if (!b->type->rate || (b->type->flags & BT_PHYSICAL))
                continue;
            int ok = 1;
            for (int k = 0; k < b->n_in; k++)
                ok &= b->in[k].src_blk >= 0 && m->blk[b->in[k].src_blk].out[b->in[k].src_port].rate_ok;
            for (int k = 0; k < b->n_out; k++)
                if (ok && !b->out[k].rate_ok) {
                    b->out[k].rate_ok = 1;
                    changed = 1;
                }
        }
    }
}
