/* netla.c: reduction of one topology of a linear physical network to an ODE
 * (contract in netla.h, method in DESIGN.md, appendix).  Structure (which
 * directions are dynamic, massless, undamped, floating) is decided on
 * incidence matrices times orthonormal bases, never on element values, so
 * the classification does not depend on how large an inertia is; the values
 * enter only through SPD solves.  Each step of the method is one function
 * over the intermediate results in Red; the arena, messages and linear
 * algebra are in netla_util.c.
 * SPDX-License-Identifier: MIT */
#include "netla_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Intermediate results of one reduction, filled step by step. */
typedef struct {
    /* 1. constraints */
    double *Ah, *Dn, *Rh;     /* row-normalised constraint rows nc x ne, norms, rhs nc x nu */
    int rank, nm, nw;
    double *N, *W, *pinvT;    /* allowed motions ne x nm, redundant rows nc x nw, pinv nc x ne */
    /* 3. structure */
    int nd, na, nr, np;
    double *Nd, *Na, *Nr, *Np, *U0d, *s0;
    double *C, *G, *CNd, *Md;
    /* 2. particular part */
    double *E0, *Ep;
    int *rate;
    /* 4. undamped massless */
    int rk, nf, nq;
    double *K, *Npk, *Kp, *Q, *F, *Hf;
    /* 5. maps over v = (z_d, w) */
    int nv;
    double *Pi_v, *ALQ, *Pe_v, *Qe;
    double *Ad, *Bd, *Aw, *Bw, *QtL, *QLQ;
    double *Pl_v, *Ql, *Qld;
    int *lam_free;
} Red;

/*---- checks of the element values ----*/

static void check_values(Ctx *c)
{
    const NetSys *s = c->s;
    Msg m = msg_start(c);
    for (int k = 0; k < s->ncap; k++)
        if (!(s->cv[k] > 0) || !isfinite(s->cv[k])) {
            msg_add(&m, "%s ", words(s->cap_dom ? s->cap_dom[k] : 0)->cap);
            msg_name1(&m, s->cap_name, k, "element");
            msg_add(&m, " must be positive and finite (it is %g)", s->cv[k]);
            fail_msg(c);
        }
    for (int k = 0; k < s->nl; k++)
        if (!(s->Ld[k] > 0) || !isfinite(s->Ld[k])) {
            msg_add(&m, "%s ", words(s->ind_dom ? s->ind_dom[k] : 0)->ind);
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

/*---- load sharing of redundant constraints ----*/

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
    Svd sp = svd(c, Ap, npl, ne, 0);
    int rp = npl ? svd_rank(&sp, NULL_TOL, 1) : 0;
    double *Npl = svd_v(c, &sp, rp, ne - rp);
    int nnp = ne - rp;
    double *AhN = mul(c, Ah, 0, Npl, 0, nc, ne, nnp);
    double *lev = dz(c, (size_t)nc), *d = dz(c, (size_t)nc);
    for (int k = 0; k < nc; k++) {
        if (!(s->brk && s->brk[k] >= 0)) { lev[k] = 3; d[k] = 1; continue; }
        double beta = colnorm(AhN + (size_t)k * nnp, 1, nnp, 0) * Dn[k];   /* of the unnormalised row */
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
        Svd sm = svd(c, M, nL, nz, 1);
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
    Svd sd = svd(c, Wd, nd, nw, 0);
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

/*---- 1. constraints: SVD of the row-normalised Alᵀ ----*/

/* Nearly dependent rows: neither answer (lock or repeat) can be trusted. */
static _Noreturn void fail_nearly(Ctx *c, const Svd *sa, int rank, int mn, double smax)
{
    const NetSys *s = c->s;
    int nc = s->nc, *f = iz(c, (size_t)nc);
    for (int j = rank; j < mn && sa->s[j] > NULL_TOL * smax; j++) {
        int *fj = flag_big(c, sa->U + j, nc, nc);
        for (int k = 0; k < nc; k++) f[k] |= fj[k];
    }
    int d = dom_of(-1, s->con_dom, f, nc);
    Msg m = msg_start(c);
    msg_add(&m, "constraints ");
    msg_names(&m, s->con_name, f, nc, "constraint");
    msg_add(&m, " are nearly redundant (dependent to within %.1e): it cannot be decided "
                "whether they lock a %s or repeat each other; make them exactly "
                "dependent or clearly independent (%s)",
            sa->s[rank] / smax, words(d)->motion,
            d == NETLA_DOM_ELEC ? "check transformer ratios" : "check gear ratios and radii");
    fail_msg(c);
}

/* A redundant combination of rows with a nonzero right-hand side: the rows
 * fix one motion (voltage) to two values. */
static _Noreturn void fail_inconsistent(Ctx *c, const double *dir)
{
    const NetSys *s = c->s;
    int nc = s->nc, *f = flag_big(c, dir, nc, 1);
    Msg m = msg_start(c);
    if (count_flags(f, nc) == 1) {   /* a row with no node at all */
        msg_add(&m, "constraint ");
        msg_names(&m, s->con_name, f, nc, "constraint");
        msg_add(&m, " asks for a nonzero value between the reference and itself; "
                    "connect it to a node");
        fail_msg(c);
    }
    if (dom_of(-1, s->con_dom, f, nc) == NETLA_DOM_ELEC) {
        /* sources have a right-hand side; joints (closed switches, conducting
         * diodes, ammeters) have none */
        int *fs = iz(c, (size_t)nc), *fj = iz(c, (size_t)nc);
        for (int k = 0; k < nc; k++) {
            int src = 0;
            for (int j = 0; j < s->nu; j++) src |= s->R[(size_t)k * s->nu + j] != 0;
            fs[k] = f[k] && src;
            fj[k] = f[k] && !src;
        }
        if (count_flags(fj, nc) > 0) {
            msg_add(&m, count_flags(fs, nc) > 1 ? "voltage sources " : "voltage source ");
            msg_names(&m, s->con_name, fs, nc, "source");
            msg_add(&m, count_flags(fs, nc) > 1 ? " are short-circuited by " : " is short-circuited by ");
            msg_names(&m, s->con_name, fj, nc, "switch");
            msg_add(&m, " (closed switches, conducting diodes or meters): a shoot-through; "
                        "the sources' current would be unlimited; check the gate signals (a dead "
                        "time between the switches of a leg) or add a resistance or inductance");
        } else {
            msg_add(&m, "voltage sources ");
            msg_names(&m, s->con_name, fs, nc, "source");
            msg_add(&m, " are in parallel with different voltages: their current would be "
                        "unlimited; remove one of them or put a resistor or inductor between them");
        }
        fail_msg(c);
    }
    msg_add(&m, "constraints ");
    msg_names(&m, s->con_name, f, nc, "constraint");
    msg_add(&m, " are inconsistent: they fix the same motion to different values (two "
                "speed or voltage sources in parallel, or rigid paths with different ratios "
                "that are driven); remove one of them or put a spring or damper between them");
    fail_msg(c);
}

static void step_constraints(Ctx *c, Red *R)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nc = s->nc, nu = s->nu;
    R->Ah = dz(c, (size_t)nc * ne);
    R->Dn = dz(c, (size_t)nc);
    R->Rh = dz(c, (size_t)nc * nu);
    for (int k = 0; k < nc; k++) {
        double n2 = 0;
        for (int j = 0; j < ne; j++) n2 += s->Al[(size_t)j * nc + k] * s->Al[(size_t)j * nc + k];
        R->Dn[k] = n2 > 0 ? sqrt(n2) : 1;
        for (int j = 0; j < ne; j++) R->Ah[(size_t)k * ne + j] = s->Al[(size_t)j * nc + k] / R->Dn[k];
        for (int j = 0; j < nu; j++) R->Rh[(size_t)k * nu + j] = s->R[(size_t)k * nu + j] / R->Dn[k];
    }
    Svd sa = svd(c, R->Ah, nc, ne, 1);
    int mn = nc < ne ? nc : ne, rank = 0;
    double smax = mn ? sa.s[0] : 0;
    while (rank < mn && sa.s[rank] > RANK_TOL * smax) rank++;
    if (rank < mn && sa.s[rank] > NULL_TOL * smax) fail_nearly(c, &sa, rank, mn, smax);
    R->rank = rank;
    R->nm = ne - rank;
    R->nw = nc - rank;
    R->N = svd_v(c, &sa, rank, R->nm);
    R->W = cols(c, sa.U, nc, nc, rank, R->nw);
    /* pinv(Âᵀ) = U_r S⁻¹ V_rᵀ (nc x ne) and pinv(Â) = its transpose */
    double *Vr = svd_v(c, &sa, 0, rank);
    double *UrS = cols(c, sa.U, nc, nc, 0, rank);
    for (int k = 0; k < nc; k++)
        for (int j = 0; j < rank; j++) UrS[(size_t)k * rank + j] /= sa.s[j];
    R->pinvT = mul(c, UrS, 0, Vr, 1, nc, rank, ne);

    double *WtR = mul(c, R->W, 1, R->Rh, 0, R->nw, nc, nu);
    for (int k = 0; k < nu && R->nw; k++) {
        double cn = colnorm(WtR, R->nw, nu, k), rn = colnorm(R->Rh, nc, nu, k);
        if (cn <= RHS_TOL * rn) continue;
        double *dir = dz(c, (size_t)nc);
        for (int i = 0; i < nc; i++)
            for (int j = 0; j < R->nw; j++) dir[i] += R->W[(size_t)i * R->nw + j] * WtR[(size_t)j * nu + k];
        fail_inconsistent(c, dir);
    }
}

/*---- 3. structure: dynamic N_d (row space of Bcᵀ N), massless N_a, damped
 *     massless N_r (row space of Bgᵀ N_a over positive dampers), undamped
 *     massless N_p ----*/

static void step_structure(Ctx *c, Red *R)
{
    const NetSys *s = c->s;
    const int ne = s->ne, ncap = s->ncap, ng = s->ng, nm = R->nm;
    double *BcN = mul(c, s->Bc, 1, R->N, 0, ncap, ne, nm);
    Svd s0 = svd(c, BcN, ncap, nm, 1);
    R->nd = ncap ? svd_rank(&s0, STRUCT_TOL, 1) : 0;
    R->na = nm - R->nd;
    R->U0d = cols(c, s0.U, ncap, ncap, 0, R->nd);
    R->s0 = s0.s;
    double *Nz = mul(c, R->N, 0, svd_v(c, &s0, 0, nm), 0, ne, nm, nm);
    R->Nd = cols(c, Nz, ne, nm, 0, R->nd);
    R->Na = cols(c, Nz, ne, nm, R->nd, R->na);

    int ngp = 0;
    for (int k = 0; k < ng; k++) ngp += s->gv[k] > 0;
    double *Bgt = dz(c, (size_t)ngp * ne);
    for (int k = 0, q = 0; k < ng; k++)
        if (s->gv[k] > 0) {
            for (int j = 0; j < ne; j++) Bgt[(size_t)q * ne + j] = s->Bg[(size_t)j * ng + k];
            q++;
        }
    double *BgNa = mul(c, Bgt, 0, R->Na, 0, ngp, ne, R->na);
    Svd s1 = svd(c, BgNa, ngp, R->na, 0);
    R->nr = ngp ? svd_rank(&s1, STRUCT_TOL, 1) : 0;
    R->np = R->na - R->nr;
    double *Nn = mul(c, R->Na, 0, svd_v(c, &s1, 0, R->na), 0, ne, R->na, R->na);
    R->Nr = cols(c, Nn, ne, R->na, 0, R->nr);
    R->Np = cols(c, Nn, ne, R->na, R->nr, R->np);

    R->C = bdbt(c, s->Bc, s->cv, ne, ncap);
    R->G = bdbt(c, s->Bg, s->gv, ne, ng);
    R->CNd = mul(c, R->C, 0, R->Nd, 0, ne, ne, R->nd);
    R->Md = mul(c, R->Nd, 1, R->CNd, 0, R->nd, ne, R->nd);
}

/*---- 2. particular part e = E_p u carrying no momentum ----*/

/* A source fixes a capacitive across value: its through value follows the
 * rate of its input, which must be known. */
static _Noreturn void fail_fixes(Ctx *c, int k, const double *res)
{
    const NetSys *s = c->s;
    int nu = s->nu, *fi = iz(c, (size_t)nu), *fc = flag_big(c, res + k, s->ncap, nu);
    fi[k] = 1;
    const Words *w = words(dom_of(dom_of(-1, s->in_dom, fi, nu), s->cap_dom, fc, s->ncap));
    Msg m = msg_start(c);
    msg_add(&m, "%s ", w->asrc);
    msg_names(&m, s->in_name, fi, nu, "input");
    msg_add(&m, " fixes the %s of ", w->across);
    msg_names(&m, s->cap_name, fc, s->ncap, "capacitive element");
    msg_add(&m, " directly: its %s would follow the rate of its input, which is not known here; "
                "put a %s or a %s between them", w->through, w->cond, w->ind);
    fail_msg(c);
}

/* Where Bcᵀ E0 lies in the range of Bcᵀ N_d this is decided structurally
 * (exactly Bcᵀ E_p = 0); otherwise the input fixes a capacitive across value
 * and E_p is the momentum-free projection in the C metric. */
static void step_particular(Ctx *c, Red *R)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nc = s->nc, nu = s->nu, ncap = s->ncap, nd = R->nd;
    R->E0 = mul(c, R->pinvT, 1, R->Rh, 0, ne, nc, nu);
    double *BcE0 = mul(c, s->Bc, 1, R->E0, 0, ncap, ne, nu);
    double *X0 = mul(c, R->U0d, 1, BcE0, 0, nd, ncap, nu);     /* U0dᵀ Bcᵀ E0 */
    double *res = mul(c, R->U0d, 0, X0, 0, ncap, nd, nu);
    for (size_t k = 0; k < (size_t)ncap * nu; k++) res[k] = BcE0[k] - res[k];
    for (int j = 0; j < nd; j++)
        for (int k = 0; k < nu; k++) X0[(size_t)j * nu + k] /= R->s0[j];
    /* X0 = S0⁻¹ U0dᵀ Bcᵀ E0 in the V0 coordinates: Bcᵀ N_d X0 = U0d U0dᵀ Bcᵀ E0 */
    R->Ep = dz(c, (size_t)ne * nu);
    R->rate = iz(c, (size_t)nu);
    double *Mi_NdCE0 = NULL;   /* M_d⁻¹ N_dᵀ C E0, only when an input needs it */
    for (int k = 0; k < nu; k++) {
        double en = colnorm(R->E0, ne, nu, k);
        int fixes = en > 0 && colnorm(res, ncap, nu, k) > RHS_TOL * en;
        const double *X = X0;
        if (fixes) {
            if (!s->rate_ok || !s->rate_ok[k]) fail_fixes(c, k, res);
            R->rate[k] = 1;
            if (!Mi_NdCE0)
                Mi_NdCE0 = spd_solve(c, R->Md, nd, mul(c, R->CNd, 1, R->E0, 0, nd, ne, nu), nu);
            X = Mi_NdCE0;
        }
        for (int i = 0; i < ne; i++) {
            double v = R->E0[(size_t)i * nu + k];
            for (int j = 0; j < nd; j++) v -= R->Nd[(size_t)i * nd + j] * X[(size_t)j * nu + k];
            R->Ep[(size_t)i * nu + k] = v;
        }
    }
}

/*---- 4. undamped massless directions: K i = H u ----*/

/* A spring whose through value an input fixes. */
static _Noreturn void fail_series(Ctx *c, const Svd *sk, const double *Hk, int k)
{
    const NetSys *s = c->s;
    int nl = s->nl, nu = s->nu;
    double *ifx = dz(c, (size_t)nl);
    int r = svd_rank(sk, STRUCT_TOL, 1);
    for (int l = 0; l < nl; l++)
        for (int j = 0; j < r; j++) ifx[l] += sk->Vt[(size_t)j * nl + l] * Hk[(size_t)j * nu + k] / sk->s[j];
    int *fl = flag_big(c, ifx, nl, 1), *fi = iz(c, (size_t)nu);
    fi[k] = 1;
    const Words *w = words(dom_of(dom_of(-1, s->in_dom, fi, nu), s->ind_dom, fl, nl));
    int pl = count_flags(fl, nl) > 1;
    Msg m = msg_start(c);
    msg_add(&m, "%s%s ", w->ind, pl ? "s" : "");
    msg_names(&m, s->ind_name, fl, nl, "spring");
    msg_add(&m, pl ? " are in series with %s " : " is in series with %s ", w->tsrc);
    msg_names(&m, s->in_name, fi, nu, "input");
    msg_add(&m, ": the source fixes its %s, so it cannot be a state; add %s %s or a %s at the "
                "node between them", w->through, w->cap[0] == 'i' ? "an" : "a", w->cap, w->cond);
    fail_msg(c);
}

static void step_undamped(Ctx *c, Red *R)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nl = s->nl, nu = s->nu, np = R->np;
    R->K = mul(c, R->Np, 1, s->AL, 0, np, ne, nl);
    if (np == 0) {
        R->nq = nl;
        R->Q = eye(c, nl);
        R->Npk = dz(c, 0);
        return;
    }
    double *H = mul(c, R->Np, 1, s->S, 0, np, ne, nu);
    Svd sk = svd(c, R->K, np, nl, 1);
    int rk = nl ? svd_rank(&sk, STRUCT_TOL, 1) : 0;
    double *Snorm = dz(c, (size_t)nu);
    for (int k = 0; k < nu; k++) Snorm[k] = colnorm(s->S, ne, nu, k);
    /* directions with no spring float: F, with the sources' injection Hf */
    R->rk = rk;
    R->nf = np - rk;
    double *Uf = cols(c, sk.U, np, np, rk, R->nf);
    R->F = mul(c, R->Np, 0, Uf, 0, ne, np, R->nf);
    R->Hf = mul(c, Uf, 1, H, 0, R->nf, np, nu);
    for (size_t k = 0; k < (size_t)R->nf * nu; k++)   /* round-off is no injection */
        if (fabs(R->Hf[k]) <= RHS_TOL * Snorm[k % (size_t)nu]) R->Hf[k] = 0;
    /* directions with springs: a spring fixed by an input is an error */
    double *Uk = cols(c, sk.U, np, np, 0, rk);
    double *Hk = mul(c, Uk, 1, H, 0, rk, np, nu);
    for (int k = 0; k < nu; k++)
        if (colnorm(Hk, rk, nu, k) > RHS_TOL * Snorm[k]) fail_series(c, &sk, Hk, k);
    R->Npk = mul(c, R->Np, 0, Uk, 0, ne, np, rk);
    R->nq = nl - rk;
    R->Q = svd_v(c, &sk, rk, R->nq);
}

/*---- 5. maps over v = (z_d, w), i = Q w ----*/

static void step_node_maps(Ctx *c, Red *R)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nl = s->nl, nu = s->nu, nd = R->nd, nq = R->nq, nr = R->nr, rk = R->rk;
    const int nv = R->nv = nd + nq;
    R->Pi_v = dz(c, (size_t)nl * nv);
    for (int l = 0; l < nl; l++)
        for (int j = 0; j < nq; j++) R->Pi_v[(size_t)l * nv + nd + j] = R->Q[(size_t)l * nq + j];
    R->ALQ = mul(c, s->AL, 0, R->Q, 0, ne, nl, nq);

    /* damped massless: N_rᵀ G N_r z_r = -N_rᵀ G (N_d z_d + E_p u) - N_rᵀ AL Q w + N_rᵀ S u */
    double *E1_v = hcat(c, R->Nd, nd, dz(c, (size_t)ne * nq), nq, ne);
    double *E1_u = dz(c, (size_t)ne * nu);
    memcpy(E1_u, R->Ep, (size_t)ne * nu * sizeof *E1_u);
    if (nr > 0) {
        double *GNr = mul(c, R->G, 0, R->Nr, 0, ne, ne, nr);
        double *Grr = mul(c, R->Nr, 1, GNr, 0, nr, ne, nr);
        double *rv = hcat(c, mul(c, GNr, 1, R->Nd, 0, nr, ne, nd), nd,
                          mul(c, R->Nr, 1, R->ALQ, 0, nr, ne, nq), nq, nr);
        for (size_t k = 0; k < (size_t)nr * nv; k++) rv[k] = -rv[k];
        double *ru = mul(c, R->Nr, 1, s->S, 0, nr, ne, nu);
        axpy(ru, -1, mul(c, GNr, 1, R->Ep, 0, nr, ne, nu), (size_t)nr * nu);
        axpy(E1_v, 1, mul(c, R->Nr, 0, spd_solve(c, Grr, nr, rv, nv), 0, ne, nr, nv), (size_t)ne * nv);
        axpy(E1_u, 1, mul(c, R->Nr, 0, spd_solve(c, Grr, nr, ru, nu), 0, ne, nr, nu), (size_t)ne * nu);
    }
    /* undamped massless with springs: K Ld⁻¹ Kᵀ z_p = -K Ld⁻¹ ALᵀ e1 (from
     * K i' = 0); the floating directions keep phi = 0 */
    R->Pe_v = E1_v;
    R->Qe = E1_u;
    if (rk > 0) {
        double *Kk = mul(c, R->Npk, 1, s->AL, 0, rk, ne, nl);
        double *KL = dz(c, (size_t)rk * nl);
        for (int i = 0; i < rk; i++)
            for (int l = 0; l < nl; l++) KL[(size_t)i * nl + l] = Kk[(size_t)i * nl + l] / s->Ld[l];
        R->Kp = mul(c, KL, 0, Kk, 1, rk, nl, rk);
        double *Fm = mul(c, KL, 0, s->AL, 1, rk, nl, ne);
        double *Zv = spd_solve(c, R->Kp, rk, mul(c, Fm, 0, E1_v, 0, rk, ne, nv), nv);
        double *Zu = spd_solve(c, R->Kp, rk, mul(c, Fm, 0, E1_u, 0, rk, ne, nu), nu);
        axpy(R->Pe_v, -1, mul(c, R->Npk, 0, Zv, 0, ne, rk, nv), (size_t)ne * nv);
        axpy(R->Qe, -1, mul(c, R->Npk, 0, Zu, 0, ne, rk, nu), (size_t)ne * nu);
        R->K = Kk;   /* the spring part, for the spike map */
    }
}

/* dynamics: M_d z_d' = N_dᵀ (S u - G e - AL i);  (QᵀLQ) w' = Qᵀ ALᵀ e; and
 * lam from the node balance: Al lam = f - C N_d z_d' - C E_p u' */
static void step_dynamics(Ctx *c, Red *R)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nl = s->nl, nu = s->nu, nc = s->nc, nd = R->nd, nq = R->nq, nv = R->nv;
    double *GPe = mul(c, R->G, 0, R->Pe_v, 0, ne, ne, nv), *GQe = mul(c, R->G, 0, R->Qe, 0, ne, ne, nu);
    double *ALPi = mul(c, s->AL, 0, R->Pi_v, 0, ne, nl, nv);
    double *fv = dz(c, (size_t)ne * nv), *fu = dz(c, (size_t)ne * nu);
    axpy(fv, -1, GPe, (size_t)ne * nv);
    axpy(fv, -1, ALPi, (size_t)ne * nv);
    memcpy(fu, s->S, (size_t)ne * nu * sizeof *fu);
    axpy(fu, -1, GQe, (size_t)ne * nu);
    R->Ad = spd_solve(c, R->Md, nd, mul(c, R->Nd, 1, fv, 0, nd, ne, nv), nv);
    R->Bd = spd_solve(c, R->Md, nd, mul(c, R->Nd, 1, fu, 0, nd, ne, nu), nu);
    R->QtL = dz(c, (size_t)nq * nl);
    for (int a = 0; a < nq; a++)
        for (int l = 0; l < nl; l++) R->QtL[(size_t)a * nl + l] = R->Q[(size_t)l * nq + a] * s->Ld[l];
    R->QLQ = mul(c, R->QtL, 0, R->Q, 0, nq, nl, nq);
    R->Aw = spd_solve(c, R->QLQ, nq, mul(c, R->ALQ, 1, R->Pe_v, 0, nq, ne, nv), nv);
    R->Bw = spd_solve(c, R->QLQ, nq, mul(c, R->ALQ, 1, R->Qe, 0, nq, ne, nu), nu);

    int *decided = iz(c, (size_t)nc);
    double *Lmap = mul(c, load_share(c, R->W, R->nw, R->Ah, R->Dn, decided), 0, R->pinvT, 0, nc, nc, ne);
    R->lam_free = lam_groups(c, R->W, R->nw, decided);
    for (int k = 0; k < nc; k++)
        for (int j = 0; j < ne; j++) Lmap[(size_t)k * ne + j] /= R->Dn[k];
    axpy(fv, -1, mul(c, R->CNd, 0, R->Ad, 0, ne, nd, nv), (size_t)ne * nv);
    axpy(fu, -1, mul(c, R->CNd, 0, R->Bd, 0, ne, nd, nu), (size_t)ne * nu);
    double *CEp = mul(c, R->C, 0, R->Ep, 0, ne, ne, nu);
    R->Pl_v = mul(c, Lmap, 0, fv, 0, nc, ne, nv);
    R->Ql = mul(c, Lmap, 0, fu, 0, nc, ne, nu);
    R->Qld = mul(c, Lmap, 0, CEp, 0, nc, ne, nu);
    for (size_t k = 0; k < (size_t)nc * nu; k++) R->Qld[k] = -R->Qld[k];
    for (int i = 0; i < nc; i++)
        for (int k = 0; k < nu; k++)
            if (!R->rate[k]) R->Qld[(size_t)i * nu + k] = 0;   /* C E_p is rounding there */
}

/*---- 6, 7. projection and physical coordinates; the outputs ----*/

/* x_d = across values of pivot nodes (preferring nodes with a grounded
 * capacitive element that the state alone fixes), x_w = chosen spring
 * through values.  Only where an input needs its rate (it moves every node
 * of a dynamic direction) or capacitors all float can a pivot's across value
 * carry more than the state: x_k is then the part of e_idx[k] that the state
 * carries. */
static double *coordinates(Ctx *c, Red *R, int *pd, int *pw)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nl = s->nl, nu = s->nu, ncap = s->ncap, nd = R->nd, nq = R->nq, nv = R->nv;
    int *cls = iz(c, (size_t)(ne > nl ? ne : nl));
    double *Epn = dz(c, (size_t)nu);
    for (int k = 0; k < nu; k++) Epn[k] = colnorm(R->Ep, ne, nu, k);
    for (int j = 0; j < ne; j++) {
        int gcap = 0, cap = 0, pure = 1;
        for (int b = 0; b < ncap; b++) {
            if (s->Bc[(size_t)j * ncap + b] == 0) continue;
            cap = 1;
            int others = 0;
            for (int i = 0; i < ne; i++) others += i != j && s->Bc[(size_t)i * ncap + b] != 0;
            gcap |= !others;
        }
        for (int a = 0; a < R->na && pure; a++) pure = fabs(R->Na[(size_t)j * R->na + a]) <= STRUCT_TOL;
        for (int k = 0; k < nu && pure; k++)
            pure = !R->rate[k] || fabs(R->Ep[(size_t)j * nu + k]) <= RHS_TOL * Epn[k];
        cls[j] = pure ? (gcap ? 0 : 1) : (cap ? 2 : 3);
    }
    int *p = pick_rows(c, R->Nd, ne, nd, cls, 4);
    memcpy(pd, p, (size_t)nd * sizeof *pd);
    for (int l = 0; l < nl; l++) cls[l] = 0;
    p = pick_rows(c, R->Q, nl, nq, cls, 1);
    memcpy(pw, p, (size_t)nq * sizeof *pw);
    double *T = dz(c, (size_t)nv * nv);
    for (int a = 0; a < nd; a++)
        memcpy(T + (size_t)a * nv, R->Nd + (size_t)pd[a] * nd, (size_t)nd * sizeof *T);
    for (int a = 0; a < nq; a++)
        memcpy(T + (size_t)(nd + a) * nv + nd, R->Q + (size_t)pw[a] * nq, (size_t)nq * sizeof *T);
    return T;
}

static void *copy_out(Ctx *c, const void *src, size_t n, size_t size)
{
    void *d = out_alloc(c, n, size);
    if (n) memcpy(d, src, n * size);
    return d;
}

static void assemble(Ctx *c, Red *R, NetRed *r)
{
    const NetSys *s = c->s;
    const int ne = s->ne, nl = s->nl, nu = s->nu, nc = s->nc, nd = R->nd, nq = R->nq, nv = R->nv;
    /* projection in the energy metric */
    double *Te_v = dz(c, (size_t)nv * ne), *Ti_v = dz(c, (size_t)nv * nl);
    double *TeD = spd_solve(c, R->Md, nd, transpose(c, R->CNd, ne, nd), ne);
    memcpy(Te_v, TeD, (size_t)nd * ne * sizeof *Te_v);
    double *TiW = spd_solve(c, R->QLQ, nq, R->QtL, nl);
    memcpy(Ti_v + (size_t)nd * nl, TiW, (size_t)nq * nl * sizeof *Ti_v);

    int *pd = iz(c, (size_t)nd), *pw = iz(c, (size_t)nq);
    double *T = coordinates(c, R, pd, pw), *Tinv = inverse(c, T, nv);
    double *A_v = dz(c, (size_t)nv * nv), *B_v = dz(c, (size_t)nv * nu);
    memcpy(A_v, R->Ad, (size_t)nd * nv * sizeof *A_v);
    memcpy(A_v + (size_t)nd * nv, R->Aw, (size_t)nq * nv * sizeof *A_v);
    memcpy(B_v, R->Bd, (size_t)nd * nu * sizeof *B_v);
    memcpy(B_v + (size_t)nd * nu, R->Bw, (size_t)nq * nu * sizeof *B_v);

    /* the spike: node impulse Npk (K Ld⁻¹ Kᵀ)⁻¹ K di at the undamped massless nodes */
    double *Dsp = dz(c, (size_t)ne * nl);
    if (R->rk > 0)
        Dsp = mul(c, R->Npk, 0, spd_solve(c, R->Kp, R->rk, R->K, nl), 0, ne, R->rk, nl);

    r->nx = nv; r->ne = ne; r->nl = nl; r->nc = nc; r->nu = nu; r->nf = R->nf;
    struct { double **dst; double *src; size_t n; } o[] = {
        { &r->A, mul(c, mul(c, T, 0, A_v, 0, nv, nv, nv), 0, Tinv, 0, nv, nv, nv), (size_t)nv * nv },
        { &r->B, mul(c, T, 0, B_v, 0, nv, nv, nu), (size_t)nv * nu },
        { &r->Pe, mul(c, R->Pe_v, 0, Tinv, 0, ne, nv, nv), (size_t)ne * nv },
        { &r->Qe, R->Qe, (size_t)ne * nu },
        { &r->Pi, mul(c, R->Pi_v, 0, Tinv, 0, nl, nv, nv), (size_t)nl * nv },
        { &r->Qi, dz(c, (size_t)nl * nu), (size_t)nl * nu },
        { &r->Pl, mul(c, R->Pl_v, 0, Tinv, 0, nc, nv, nv), (size_t)nc * nv },
        { &r->Ql, R->Ql, (size_t)nc * nu },
        { &r->Qld, R->Qld, (size_t)nc * nu },
        { &r->Te, mul(c, T, 0, Te_v, 0, nv, nv, ne), (size_t)nv * ne },
        { &r->Ti, mul(c, T, 0, Ti_v, 0, nv, nv, nl), (size_t)nv * nl },
        { &r->F, R->F, (size_t)ne * R->nf },
        { &r->Hf, R->Hf, (size_t)R->nf * nu },
        { &r->Dsp, Dsp, (size_t)ne * nl },
    };
    for (size_t k = 0; k < sizeof o / sizeof o[0]; k++)
        *o[k].dst = copy_out(c, o[k].src, o[k].n, sizeof(double));
    r->needs_rate = copy_out(c, R->rate, (size_t)nu, sizeof(int));
    r->lam_free = copy_out(c, R->lam_free, (size_t)nc, sizeof(int));
    r->kind = out_alloc(c, (size_t)nv + 1, 1);
    r->idx = out_alloc(c, (size_t)nv, sizeof(int));
    for (int a = 0; a < nv; a++) {
        r->kind[a] = a < nd ? 'e' : 'i';
        r->idx[a] = a < nd ? pd[a] : pw[a - nd];
    }
}

static void reduce(Ctx *c, NetRed *r)
{
    Red R;
    memset(&R, 0, sizeof R);
    check_values(c);
    step_constraints(c, &R);
    step_structure(c, &R);
    step_particular(c, &R);
    step_undamped(c, &R);
    step_node_maps(c, &R);
    step_dynamics(c, &R);
    assemble(c, &R, r);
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
    flush_noise(r->F, r->ne, r->nf);
    flush_noise(r->Dsp, r->ne, r->nl);
    return 0;
}

void netla_free(NetRed *r)
{
    if (!r) return;
    free(r->A); free(r->B); free(r->Pe); free(r->Qe); free(r->Pi); free(r->Qi);
    free(r->Pl); free(r->Ql); free(r->Qld); free(r->Te); free(r->Ti);
    free(r->needs_rate); free(r->kind); free(r->idx); free(r->lam_free);
    free(r->F); free(r->Hf); free(r->Dsp);
    memset(r, 0, sizeof *r);
}

/*---- messages about floating parts ----*/

static void floating_msg(Ctx *c, const NetRed *r, const int *dir, int drives, const char *reader)
{
    const NetSys *s = c->s;
    int ne = s->ne, nu = s->nu, nf = r->nf;
    int *fn = iz(c, (size_t)ne), *fi = iz(c, (size_t)nu);
    for (int f = 0; f < nf; f++) {
        if (dir && !dir[f]) continue;
        int *ff = flag_big(c, r->F + f, ne, nf);
        for (int j = 0; j < ne; j++) fn[j] |= ff[j];
        for (int k = 0; k < nu; k++) fi[k] |= r->Hf[(size_t)f * nu + k] != 0;
    }
    int pl = count_flags(fn, ne) > 1;
    Msg m = msg_start(c);
    if (drives) {
        const Words *w = words(dom_of(-1, s->in_dom, fi, nu));
        msg_add(&m, "%s ", w->tsrc);
        msg_names(&m, s->in_name, fi, nu, "input");
        msg_add(&m, pl ? " drives nodes " : " drives node ");
        msg_names(&m, s->node_name, fn, ne, "node");
        msg_add(&m, ", where nothing can take it up (no %s, %s, %s or constraint): an open "
                    "source; connect the node to the rest of the network", w->cap, w->cond, w->ind);
        return;
    }
    const Words *w = words(dom_of(-1, s->node_dom, fn, ne));
    msg_add(&m, pl ? "nodes " : "node ");
    msg_names(&m, s->node_name, fn, ne, "node");
    msg_add(&m, pl ? " are floating" : " is floating");
    if (reader)
        msg_add(&m, " and %s reads %s %s", reader, pl ? "their" : "its", w->across);
    msg_add(&m, ": no %s, %s, %s, source or constraint to the rest of the network determines %s; "
                "connect %s, tie %s to the reference, or add a %s",
            w->cap, w->cond, w->ind, pl ? "their values" : "its value", pl ? "them" : "it",
            pl ? "them" : "it", w->cond);
}

static int run_msg(Ctx *c, const NetRed *r, const int *dir, int drives, const char *reader)
{
    if (setjmp(c->fail)) return -1;
    floating_msg(c, r, dir, drives, reader);
    return 0;
}

void netla_floating_msg(const NetSys *s, const NetRed *r, const int *dir, int drives,
                        const char *reader, char *err, size_t errlen)
{
    Ctx c;
    memset(&c, 0, sizeof c);
    c.err = err;
    c.errlen = errlen;
    c.s = s;
    if (err && errlen) err[0] = 0;
    run_msg(&c, r, dir, drives, reader);
    arena_free(&c);
}
