/* test_netla.c: netla_reduce against closed forms.  Networks are stamped by
 * hand with the conventions of DESIGN.md (a branch's through value and a
 * constraint's lam leave its +1 node); every reduction is also checked
 * against the full DAE it came from, the projection, and the physical
 * meaning of its coordinates.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "netla.h"

#include <stdlib.h>
#include <time.h>

#define MAXN 8
#define MAXB 12
#define MAXU 4
#define REL 1e-10

/*---- A small stamping helper ----*/

typedef struct {
    int ne, nu, ncap, ng, nl, nc;
    double bc[MAXB][MAXN], cv[MAXB];     /* branch-major while stamping */
    double bg[MAXB][MAXN], gv[MAXB];
    double bl[MAXB][MAXN], ld[MAXB];
    double al[MAXB][MAXN], rr[MAXB][MAXU], brk[MAXB];
    double S[MAXN][MAXU];
    int rate_ok[MAXU], use_rate;
    const char *node_name[MAXN], *cap_name[MAXB], *ind_name[MAXB], *con_name[MAXB],
        *in_name[MAXU];
    /* row-major copies handed to netla */
    double Bc[MAXN * MAXB], Bg[MAXN * MAXB], AL[MAXN * MAXB], Al[MAXN * MAXB];
    double Sr[MAXN * MAXU], R[MAXB * MAXU];
    NetSys sys;
} Net;

static void net_init(Net *n, int ne, int nu)
{
    static const char *const nodes[MAXN] = { "n0", "n1", "n2", "n3", "n4", "n5", "n6", "n7" };
    memset(n, 0, sizeof *n);
    n->ne = ne;
    n->nu = nu;
    for (int j = 0; j < ne; j++) n->node_name[j] = nodes[j];
    n->in_name[0] = "constant";
}

/* +1 at node a, -1 at node b; -1 is the reference */
static void stamp(double col[MAXN], int a, int b)
{
    if (a >= 0) col[a] += 1;
    if (b >= 0) col[b] -= 1;
}

static void cap(Net *n, int a, int b, double v, const char *name)
{
    stamp(n->bc[n->ncap], a, b);
    n->cv[n->ncap] = v;
    n->cap_name[n->ncap++] = name;
}

static void damper(Net *n, int a, int b, double v)
{
    stamp(n->bg[n->ng], a, b);
    n->gv[n->ng++] = v;
}

/* a spring of stiffness k, or an inductor of inductance 1/k */
static void spring(Net *n, int a, int b, double k, const char *name)
{
    stamp(n->bl[n->nl], a, b);
    n->ld[n->nl] = 1 / k;
    n->ind_name[n->nl++] = name;
}

/* constraint ca e_a + cb e_b = sum_k rhs_k u_k; returns its index */
static int con(Net *n, int a, double ca, int b, double cb, double brk, const char *name)
{
    int k = n->nc++;
    if (a >= 0) n->al[k][a] += ca;
    if (b >= 0) n->al[k][b] += cb;
    n->brk[k] = brk;
    n->con_name[k] = name;
    return k;
}

static void src(Net *n, int node, int in, double gain, const char *name)
{
    n->S[node][in] += gain;
    if (name) n->in_name[in] = name;
}

static const NetSys *sys(Net *n)
{
    for (int j = 0; j < n->ne; j++) {
        for (int b = 0; b < n->ncap; b++) n->Bc[j * n->ncap + b] = n->bc[b][j];
        for (int b = 0; b < n->ng; b++) n->Bg[j * n->ng + b] = n->bg[b][j];
        for (int b = 0; b < n->nl; b++) n->AL[j * n->nl + b] = n->bl[b][j];
        for (int b = 0; b < n->nc; b++) n->Al[j * n->nc + b] = n->al[b][j];
        for (int k = 0; k < n->nu; k++) n->Sr[j * n->nu + k] = n->S[j][k];
    }
    for (int b = 0; b < n->nc; b++)
        for (int k = 0; k < n->nu; k++) n->R[b * n->nu + k] = n->rr[b][k];
    n->sys = (NetSys){
        .ne = n->ne, .nl = n->nl, .nc = n->nc, .nu = n->nu, .ncap = n->ncap, .ng = n->ng,
        .Bc = n->Bc, .cv = n->cv, .Bg = n->Bg, .gv = n->gv, .AL = n->AL, .Ld = n->ld,
        .Al = n->Al, .S = n->Sr, .R = n->R, .brk = n->brk,
        .rate_ok = n->use_rate ? n->rate_ok : NULL,
        .node_name = n->node_name, .cap_name = n->cap_name, .ind_name = n->ind_name,
        .con_name = n->con_name, .in_name = n->in_name,
    };
    return &n->sys;
}

/*---- Generic checks of a reduction ----*/

static double at(const double *M, int cols, int i, int j) { return M[i * cols + j]; }

/* position of the state with the given meaning, or -1 */
static int xpos(const NetRed *r, char kind, int idx)
{
    for (int k = 0; k < r->nx; k++)
        if (r->kind[k] == kind && r->idx[k] == idx) return k;
    return -1;
}

/* |res| <= REL * (the size of its terms + a millionth of the largest size of
 * any equation of its kind: an equation whose terms are all zero in exact
 * arithmetic is held to the rounding of its neighbours) */
typedef struct {
    double res[MAXN + MAXB], sc[MAXN + MAXB];
    int n;
} Resid;

static void add_resid(Resid *z, double res, double sc)
{
    z->res[z->n] = res;
    z->sc[z->n++] = sc;
}

static void check_resid(const Resid *z, const char *what)
{
    double g = 0;
    for (int k = 0; k < z->n; k++) g = fmax(g, z->sc[k]);
    for (int k = 0; k < z->n; k++) {
        if (fabs(z->res[k]) <= REL * (z->sc[k] + 1e-6 * g) + 1e-300) mt_pass++;
        else {
            mt_fail++;
            fprintf(stderr, "DAE residual %s[%d] = %g (scale %g)\n", what, k, z->res[k], z->sc[k]);
        }
    }
}

/* The reduced maps satisfy the full DAE for arbitrary x, u, u'; the
 * projection inverts the maps; the coordinates mean what kind/idx say. */
static void check_dae(const Net *n, const NetRed *r)
{
    const int nx = r->nx, ne = n->ne, nl = n->nl, nc = n->nc, nu = n->nu;
    for (int t = 0; t < 3; t++) {
        double x[MAXB], u[MAXU], ud[MAXU], xd[MAXB] = { 0 };
        double e[MAXN] = { 0 }, ed[MAXN] = { 0 }, i[MAXB] = { 0 }, id[MAXB] = { 0 };
        double lam[MAXB] = { 0 };
        for (int k = 0; k < nx; k++) x[k] = sin(1.7 * k + 0.9 * t + 0.3);
        for (int k = 0; k < nu; k++) u[k] = k == 0 ? 1 : cos(2.3 * k + t);
        for (int k = 0; k < nu; k++) ud[k] = k == 0 ? 0 : sin(0.7 * k + 1.9 * t);
        for (int a = 0; a < nx; a++) {
            for (int b = 0; b < nx; b++) xd[a] += at(r->A, nx, a, b) * x[b];
            for (int k = 0; k < nu; k++) xd[a] += at(r->B, nu, a, k) * u[k];
        }
        for (int j = 0; j < ne; j++) {
            for (int b = 0; b < nx; b++) e[j] += at(r->Pe, nx, j, b) * x[b];
            for (int b = 0; b < nx; b++) ed[j] += at(r->Pe, nx, j, b) * xd[b];
            for (int k = 0; k < nu; k++) e[j] += at(r->Qe, nu, j, k) * u[k];
            for (int k = 0; k < nu; k++) ed[j] += at(r->Qe, nu, j, k) * ud[k];
        }
        for (int l = 0; l < nl; l++) {
            for (int b = 0; b < nx; b++) i[l] += at(r->Pi, nx, l, b) * x[b];
            for (int b = 0; b < nx; b++) id[l] += at(r->Pi, nx, l, b) * xd[b];
            for (int k = 0; k < nu; k++) i[l] += at(r->Qi, nu, l, k) * u[k];
            for (int k = 0; k < nu; k++) id[l] += at(r->Qi, nu, l, k) * ud[k];
        }
        for (int q = 0; q < nc; q++) {
            for (int b = 0; b < nx; b++) lam[q] += at(r->Pl, nx, q, b) * x[b];
            for (int k = 0; k < nu; k++) lam[q] += at(r->Ql, nu, q, k) * u[k];
            for (int k = 0; k < nu; k++) lam[q] += at(r->Qld, nu, q, k) * ud[k];
        }
        /* each residual against the size its terms would have with every
         * variable at its largest magnitude in this trial */
        double emax = 0, edmax = 0, imax = 0, idmax = 0, lmax = 0, umax = 0;
        for (int j = 0; j < ne; j++) emax = fmax(emax, fabs(e[j])), edmax = fmax(edmax, fabs(ed[j]));
        for (int l = 0; l < nl; l++) imax = fmax(imax, fabs(i[l])), idmax = fmax(idmax, fabs(id[l]));
        for (int q = 0; q < nc; q++) lmax = fmax(lmax, fabs(lam[q]));
        for (int k = 0; k < nu; k++) umax = fmax(umax, fabs(u[k]));
        /* node balance C e' + G e + AL i + Al lam - S u = 0 */
        Resid zn = { .n = 0 }, zl = { .n = 0 }, zc = { .n = 0 };
        for (int j = 0; j < ne; j++) {
            double res = 0, sc = 0;
            for (int b = 0; b < n->ncap; b++)
                for (int m = 0; m < ne; m++) {
                    double cf = n->bc[b][j] * n->cv[b] * n->bc[b][m];
                    res += cf * ed[m], sc += fabs(cf) * edmax;
                }
            for (int b = 0; b < n->ng; b++)
                for (int m = 0; m < ne; m++) {
                    double cf = n->bg[b][j] * n->gv[b] * n->bg[b][m];
                    res += cf * e[m], sc += fabs(cf) * emax;
                }
            for (int b = 0; b < nl; b++) res += n->bl[b][j] * i[b], sc += fabs(n->bl[b][j]) * imax;
            for (int b = 0; b < nc; b++) res += n->al[b][j] * lam[b], sc += fabs(n->al[b][j]) * lmax;
            for (int k = 0; k < nu; k++) res -= n->S[j][k] * u[k], sc += fabs(n->S[j][k]) * umax;
            add_resid(&zn, res, sc);
        }
        for (int l = 0; l < nl; l++) {
            double res = n->ld[l] * id[l], sc = n->ld[l] * idmax;
            for (int j = 0; j < ne; j++) res -= n->bl[l][j] * e[j], sc += fabs(n->bl[l][j]) * emax;
            add_resid(&zl, res, sc);
        }
        for (int q = 0; q < nc; q++) {
            double res = 0, sc = 0;
            for (int j = 0; j < ne; j++) res += n->al[q][j] * e[j], sc += fabs(n->al[q][j]) * emax;
            for (int k = 0; k < nu; k++) res -= n->rr[q][k] * u[k], sc += fabs(n->rr[q][k]) * umax;
            add_resid(&zc, res, sc);
        }
        check_resid(&zn, "node");
        check_resid(&zl, "spring");
        check_resid(&zc, "constraint");
    }
    /* projection: Te Pe + Ti Pi = I, Te Qe + Ti Qi = 0 */
    int ok = 1;
    for (int a = 0; a < nx; a++) {
        for (int b = 0; b < nx; b++) {
            double s = 0;
            for (int j = 0; j < ne; j++) s += at(r->Te, ne, a, j) * at(r->Pe, nx, j, b);
            for (int l = 0; l < nl; l++) s += at(r->Ti, nl, a, l) * at(r->Pi, nx, l, b);
            ok &= fabs(s - (a == b)) <= 1e-10;
        }
        for (int k = 0; k < nu; k++) {
            double s = 0;
            for (int j = 0; j < ne; j++) s += at(r->Te, ne, a, j) * at(r->Qe, nu, j, k);
            for (int l = 0; l < nl; l++) s += at(r->Ti, nl, a, l) * at(r->Qi, nu, l, k);
            ok &= fabs(s) <= 1e-10 * (1 + fabs(at(r->Te, ne, a, 0)));
        }
    }
    CHECK(ok);
    /* x_k is the across value of node idx[k] or the through value of branch idx[k] */
    for (int a = 0; a < nx; a++) {
        const double *P = r->kind[a] == 'e' ? r->Pe : r->Pi;
        const double *Qm = r->kind[a] == 'e' ? r->Qe : r->Qi;
        CHECK(r->kind[a] == 'e' || r->kind[a] == 'i');
        int row = r->idx[a], good = 1;
        for (int b = 0; b < nx; b++) good &= fabs(at(P, nx, row, b) - (a == b)) <= 1e-12;
        /* (a rate-driven input moves every node of its direction: no node is
         *  then the state alone, and x is the part the state carries) */
        for (int k = 0; k < nu; k++)
            good &= r->needs_rate[k] || fabs(at(Qm, nu, row, k)) <= 1e-12;
        CHECK(good);
    }
}

static int reduce_ok(Net *n, NetRed *r)
{
    char err[512];
    int rc = netla_reduce(sys(n), r, err, sizeof err);
    if (rc != 0) fprintf(stderr, "unexpected error: %s\n", err);
    CHECK(rc == 0);
    if (rc == 0) check_dae(n, r);
    return rc;
}

/* Expect an error; its message goes to err. */
static void reduce_err(Net *n, char *err, size_t len)
{
    NetRed r;
    int rc = netla_reduce(sys(n), &r, err, len);
    CHECK(rc == -1);
    CHECK(r.A == NULL && r.nx == 0);
    netla_free(&r);
}

/*---- Closed-form cases ----*/

static void test_inertia_torque(void)
{
    Net n;
    NetRed r;
    const double J = 0.014;
    net_init(&n, 1, 2);
    cap(&n, 0, -1, J, "Motor");
    src(&n, 0, 1, 1, "Torque");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 1);
    CHECK(r.kind[0] == 'e' && r.idx[0] == 0);
    CHECK_NEAR(r.A[0], 0, 1e-300);
    CHECK_NEAR(r.B[0], 0, 1e-300);
    CHECK_REL(r.B[1], 1 / J, REL);
    CHECK_REL(r.Te[0], 1, REL);
    CHECK(r.needs_rate[0] == 0 && r.needs_rate[1] == 0);
    netla_free(&r);
}

static void test_inertia_damper(void)
{
    Net n;
    NetRed r;
    const double J = 2.5, D = 0.7;
    net_init(&n, 1, 2);
    cap(&n, 0, -1, J, "J");
    damper(&n, 0, -1, D);
    src(&n, 0, 1, 1, "Torque");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 1);
    CHECK_REL(r.A[0], -D / J, REL);
    CHECK_REL(r.B[1], 1 / J, REL);
    netla_free(&r);
}

/* No state at all: a torque into a damper gives e = u / D directly. */
static void test_damper_only(void)
{
    Net n;
    NetRed r;
    net_init(&n, 1, 2);
    damper(&n, 0, -1, 4);
    src(&n, 0, 1, 1, "Torque");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 0);
    CHECK_STR(r.kind, "");
    CHECK_REL(r.Qe[1], 0.25, REL);
    netla_free(&r);
}

static void test_spring_mass(void)
{
    Net n;
    NetRed r;
    const double m = 3, k = 250;
    net_init(&n, 1, 1);
    cap(&n, 0, -1, m, "Mass");
    spring(&n, 0, -1, k, "Spring");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 2);
    int v = xpos(&r, 'e', 0), f = xpos(&r, 'i', 0);
    CHECK(v >= 0 && f >= 0);
    if (v < 0 || f < 0) return;
    /* m v' = -F, F' = k v: eigenvalues ±i sqrt(k/m) */
    CHECK_NEAR(r.A[v * 2 + v], 0, 1e-12);
    CHECK_REL(r.A[v * 2 + f], -1 / m, REL);
    CHECK_REL(r.A[f * 2 + v], k, REL);
    CHECK_NEAR(r.A[f * 2 + f], 0, 1e-12);
    double tr = r.A[0] + r.A[3], det = r.A[0] * r.A[3] - r.A[1] * r.A[2];
    CHECK_NEAR(tr, 0, 1e-12);
    CHECK_REL(sqrt(det), sqrt(k / m), REL);   /* |eigenvalue| with zero real part */
    netla_free(&r);
}

static void test_rlc(void)
{
    Net n;
    NetRed r;
    const double R = 4.7, L = 2e-3, C = 1e-6;
    net_init(&n, 3, 2);
    int v = con(&n, 0, 1, -1, 0, -1, "Vs");
    n.rr[v][1] = 1;                          /* e0 = u1 */
    n.in_name[1] = "Vs";
    damper(&n, 0, 1, 1 / R);
    spring(&n, 1, 2, 1 / L, "L1");
    cap(&n, 2, -1, C, "C1");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 2);
    int vc = xpos(&r, 'e', 2), il = xpos(&r, 'i', 0);
    CHECK(vc >= 0 && il >= 0);
    if (vc < 0 || il < 0) return;
    /* C vc' = i, L i' = u - R i - vc */
    CHECK_NEAR(r.A[vc * 2 + vc], 0, 1e-9);
    CHECK_REL(r.A[vc * 2 + il], 1 / C, REL);
    CHECK_REL(r.A[il * 2 + vc], -1 / L, REL);
    CHECK_REL(r.A[il * 2 + il], -R / L, REL);
    CHECK_REL(r.B[il * 2 + 1], 1 / L, REL);
    CHECK_NEAR(r.B[vc * 2 + 1], 0, 1e-6);
    /* the source current leaves its + node: lam = -i */
    CHECK_REL(r.Pl[il], -1, REL);
    CHECK_NEAR(r.Pl[vc], 0, 1e-12);
    /* the node between R and L: e1 = u - R i */
    CHECK_REL(r.Pe[1 * 2 + il], -R, REL);
    CHECK_REL(r.Qe[1 * 2 + 1], 1, REL);
    netla_free(&r);
}

static void test_gear(void)
{
    Net n;
    NetRed r;
    const double J1 = 0.8, J2 = 0.05, g = 7.5;
    net_init(&n, 2, 2);
    cap(&n, 0, -1, J1, "Slow");
    cap(&n, 1, -1, J2, "Fast");
    con(&n, 1, 1, 0, -g, -1, "Gear");       /* e_marked - g e_other = 0 */
    src(&n, 0, 1, 1, "Torque");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 1);
    /* slow-side acceleration from a slow-side torque */
    double acc = r.Pe[0] * r.B[1];
    CHECK_REL(acc, 1 / (J1 + g * g * J2), REL);
    /* gear torque: J2 w1' = -lam */
    CHECK_REL(r.Ql[1], -J2 * g / (J1 + g * g * J2), REL);
    CHECK_NEAR(r.A[0], 0, 1e-12);
    netla_free(&r);
}

/* The tutorial's driveline: motor inertia and torque source at n0, shaft
 * spring || damper n0 -> n1, backlash n1 -> n2 (a joint in contact), gear
 * (marked flange n2 on the shaft) to n3, rack and pinion to the vehicle n4,
 * mass and two frictions (stuck: constraints; sliding: viscous road load and
 * Coulomb forces stamped as a conductance and a source). */
enum { TIRE = 3, ROAD = 4 };
static const double dJ = 0.014, dc = 45.45, dD = 0.5, dg = 10, dR = 0.28, dm = 1200,
                    dbv = 2000, dF0 = -212;

static void driveline(Net *n, int contact, int stuck)
{
    net_init(n, 5, 2);
    cap(n, 0, -1, dJ, "Motor");
    src(n, 0, 1, 1, "Motor torque");
    spring(n, 0, 1, dc, "Shaft stiffness");
    damper(n, 0, 1, dD);
    if (contact) con(n, 1, 1, 2, -1, -1, "Backlash");
    con(n, 2, 1, 3, -dg, -1, "Gear");
    con(n, 4, 1, 3, -dR, -1, "Rack and pinion");
    cap(n, 4, -1, dm, "Vehicle mass");
    if (stuck) {
        con(n, 4, 1, -1, 0, 12, "Tire friction");
        con(n, 4, 1, -1, 0, 200, "Road load");
    } else {
        damper(n, 4, -1, dbv);
        src(n, 4, 0, dF0, NULL);
    }
}

static void test_driveline(void)
{
    static const int nx_expect[2][2] = { { 3, 2 }, { 3, 2 } };   /* [contact][stuck] */
    const double rho = dg / dR;   /* shaft speed per vehicle speed in contact */
    for (int contact = 0; contact < 2; contact++)
        for (int stuck = 0; stuck < 2; stuck++) {
            Net n;
            NetRed r;
            driveline(&n, contact, stuck);
            if (reduce_ok(&n, &r)) continue;
            CHECK(r.nx == nx_expect[contact][stuck]);
            int w = xpos(&r, 'e', 0), sp = xpos(&r, 'i', 0), v = xpos(&r, 'e', 4);
            CHECK(w >= 0 && sp >= 0);
            CHECK((v >= 0) == !stuck);
            if (w < 0 || sp < 0 || (v >= 0) != !stuck) { netla_free(&r); continue; }
            const int nx = r.nx;
            if (contact && !stuck) {
                /* J w' = T - i - D (w - rho v);  i' = c (w - rho v);
                 * m v' = rho (i + D (w - rho v)) - b v + F0 */
                CHECK_REL(at(r.A, nx, w, w), -dD / dJ, REL);
                CHECK_REL(at(r.A, nx, w, v), rho * dD / dJ, REL);
                CHECK_REL(at(r.A, nx, w, sp), -1 / dJ, REL);
                CHECK_REL(at(r.A, nx, v, w), rho * dD / dm, REL);
                CHECK_REL(at(r.A, nx, v, v), -(rho * rho * dD + dbv) / dm, REL);
                CHECK_REL(at(r.A, nx, v, sp), rho / dm, REL);
                CHECK_REL(at(r.A, nx, sp, w), dc, REL);
                CHECK_REL(at(r.A, nx, sp, v), -rho * dc, REL);
                CHECK_NEAR(at(r.A, nx, sp, sp), 0, 1e-9);
                CHECK_REL(at(r.B, 2, w, 1), 1 / dJ, REL);
                CHECK_REL(at(r.B, 2, v, 0), dF0 / dm, REL);
            } else if (!contact) {
                /* open backlash: the shaft end is massless and damped,
                 * e1 = w + i/D, i' = -(c/D) i, J w' = T */
                CHECK_REL(at(r.Pe, nx, 1, w), 1, REL);
                CHECK_REL(at(r.Pe, nx, 1, sp), 1 / dD, REL);
                CHECK_REL(at(r.A, nx, sp, sp), -dc / dD, REL);
                CHECK_NEAR(at(r.A, nx, w, w), 0, 1e-9);
                CHECK_NEAR(at(r.A, nx, w, sp), 0, 1e-9);
                CHECK_REL(at(r.B, 2, w, 1), 1 / dJ, REL);
                if (!stuck) CHECK_REL(at(r.A, nx, v, v), -dbv / dm, REL);
            } else {
                /* contact and stuck: the frictions hold rho (i + D w), shared 12 : 200
                 * -- with the steady 1 Nm through the shaft, 35.7 N in all */
                double x[3] = { 0 }, lam[2] = { 0 }, u[2] = { 1, 1 };
                x[w] = 0, x[sp] = 1;
                for (int q = 0; q < 2; q++) {
                    for (int b = 0; b < nx; b++) lam[q] += at(r.Pl, nx, TIRE + q, b) * x[b];
                    for (int k = 0; k < 2; k++) lam[q] += at(r.Ql, 2, TIRE + q, k) * u[k];
                }
                CHECK_REL(lam[0] + lam[1], rho, REL);
                CHECK_REL(lam[0], rho * 12 / 212, REL);
                CHECK_REL(lam[1], rho * 200 / 212, REL);
                CHECK_REL(lam[0] / lam[1], 12.0 / 200.0, REL);
                /* load per unit speed of the motor: the damper part */
                CHECK_REL(at(r.Pl, nx, TIRE, w) + at(r.Pl, nx, ROAD, w), rho * dD, REL);
                CHECK_REL(at(r.Pl, nx, TIRE, w) / at(r.Pl, nx, ROAD, w), 12.0 / 200.0, REL);
            }
            netla_free(&r);
        }
}

/* The massless node between a spring-damper pair and an open backlash. */
static void test_massless_damped(void)
{
    Net n;
    NetRed r;
    const double J = 0.3, c = 80, D = 1.5;
    net_init(&n, 2, 2);
    cap(&n, 0, -1, J, "J");
    src(&n, 0, 1, 1, "Torque");
    spring(&n, 0, 1, c, "Shaft");
    damper(&n, 0, 1, D);
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 2);
    int w = xpos(&r, 'e', 0), sp = xpos(&r, 'i', 0);
    CHECK(w >= 0 && sp >= 0);
    if (w < 0 || sp < 0) return;
    CHECK_REL(at(r.Pe, 2, 1, w), 1, REL);
    CHECK_REL(at(r.Pe, 2, 1, sp), 1 / D, REL);
    CHECK_REL(at(r.A, 2, sp, sp), -c / D, REL);
    CHECK_NEAR(at(r.A, 2, sp, w), 0, 1e-9);
    CHECK_REL(at(r.B, 2, w, 1), 1 / J, REL);
    netla_free(&r);
}

/* Two springs in series between inertias: a cutset of springs only. */
static void test_spring_cutset(void)
{
    Net n;
    NetRed r;
    const double J1 = 0.2, J2 = 0.9, k1 = 100, k2 = 300, keq = k1 * k2 / (k1 + k2);
    net_init(&n, 3, 1);
    cap(&n, 0, -1, J1, "J1");
    cap(&n, 2, -1, J2, "J2");
    spring(&n, 0, 1, k1, "K1");
    spring(&n, 1, 2, k2, "K2");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 3);
    int w1 = xpos(&r, 'e', 0), w2 = xpos(&r, 'e', 2);
    int sp = r.kind[2] == 'i' ? 2 : -1;
    CHECK(w1 >= 0 && w2 >= 0 && sp == 2);
    if (w1 < 0 || w2 < 0 || sp < 0) return;
    CHECK_REL(at(r.A, 3, w1, sp), -1 / J1, REL);
    CHECK_REL(at(r.A, 3, w2, sp), 1 / J2, REL);
    CHECK_REL(at(r.A, 3, sp, w1), keq, REL);
    CHECK_REL(at(r.A, 3, sp, w2), -keq, REL);
    /* one torque through both springs; the middle node at the stiffness-weighted mean */
    CHECK_REL(at(r.Pi, 3, 0, sp), 1, REL);
    CHECK_REL(at(r.Pi, 3, 1, sp), 1, REL);
    CHECK_REL(at(r.Pe, 3, 1, w1), k1 / (k1 + k2), REL);
    CHECK_REL(at(r.Pe, 3, 1, w2), k2 / (k1 + k2), REL);
    /* projecting a torque pair that is not in the cutset: energy-weighted mean */
    double i[2] = { 1, 4 };
    CHECK_REL(r.Ti[sp * 2 + 0] * i[0] + r.Ti[sp * 2 + 1] * i[1],
              (i[0] / k1 + i[1] / k2) / (1 / k1 + 1 / k2), REL);
    netla_free(&r);
}

/* A spinning inertia locking onto a resting one: an inelastic impact. */
static void test_impact(void)
{
    Net n;
    NetRed r;
    net_init(&n, 2, 1);
    cap(&n, 0, -1, 1, "J1");
    cap(&n, 1, -1, 3, "J2");
    con(&n, 0, 1, 1, -1, -1, "Clutch");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 1);
    const double e_old[2] = { 10, 0 };
    double x = r.Te[0] * e_old[0] + r.Te[1] * e_old[1];
    double e_new[2] = { r.Pe[0] * x, r.Pe[1] * x };
    CHECK_REL(e_new[0], 2.5, REL);
    CHECK_REL(e_new[1], 2.5, REL);
    double ke0 = 0.5 * (1 * 100 + 0), ke1 = 0.5 * (1 * e_new[0] * e_new[0] + 3 * e_new[1] * e_new[1]);
    CHECK_REL(ke0, 50, REL);
    CHECK_REL(ke1, 12.5, REL);
    CHECK_REL(ke0 - ke1, 37.5, REL);
    netla_free(&r);
}

/* Two gears in parallel with different ratios, undriven, lock the shafts. */
static void test_gear_lock(void)
{
    Net n;
    NetRed r;
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 1, "J1");
    cap(&n, 1, -1, 2, "J2");
    con(&n, 1, 1, 0, -2, -1, "Gear 1");
    con(&n, 1, 1, 0, -3, -1, "Gear 2");
    src(&n, 0, 1, 1, "Torque");
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 0);
    CHECK_NEAR(r.Qe[0 * 2 + 1], 0, 1e-12);
    CHECK_NEAR(r.Qe[1 * 2 + 1], 0, 1e-12);
    netla_free(&r);
}

/* Redundant constraints: equal speed sources share, a friction beside a
 * joint carries nothing, a breakaway of 0 carries nothing, frictions in
 * different domains of one rigid group work at one fraction. */
static void test_load_sharing(void)
{
    Net n;
    NetRed r;
    net_init(&n, 1, 2);
    damper(&n, 0, -1, 2);
    int a = con(&n, 0, 1, -1, 0, -1, "Speed A"), b = con(&n, 0, 1, -1, 0, -1, "Speed B");
    n.rr[a][0] = n.rr[b][0] = 3;
    src(&n, 0, 1, 1, "Torque");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.nx == 0);
        CHECK_REL(r.Qe[0], 3, REL);
        CHECK_REL(r.Ql[0], -3, REL);   /* each holds half of the damper's 6 */
        CHECK_REL(r.Ql[2], -3, REL);
        CHECK_REL(r.Ql[1], 0.5, REL);
        netla_free(&r);
    }

    net_init(&n, 1, 2);
    cap(&n, 0, -1, 5, "Body");
    src(&n, 0, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, -1, "Lock");
    con(&n, 0, 1, -1, 0, 50, "Friction");
    if (!reduce_ok(&n, &r)) {
        CHECK_REL(r.Ql[0 * 2 + 1], 1, REL);
        CHECK_NEAR(r.Ql[1 * 2 + 1], 0, 1e-14);
        netla_free(&r);
    }

    net_init(&n, 1, 2);
    cap(&n, 0, -1, 5, "Body");
    src(&n, 0, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, 0, "No friction");
    con(&n, 0, 1, -1, 0, 30, "Friction");
    if (!reduce_ok(&n, &r)) {
        CHECK_NEAR(r.Ql[0 * 2 + 1], 0, 1e-14);
        CHECK_REL(r.Ql[1 * 2 + 1], 1, REL);
        netla_free(&r);
    }

    /* a rotational friction on the pinion shaft (5 Nm) and a translational
     * one on the vehicle (100 N): each at the same fraction of its limit */
    net_init(&n, 2, 2);
    cap(&n, 1, -1, 1000, "Vehicle");
    con(&n, 1, 1, 0, -0.3, -1, "Wheel");
    src(&n, 0, 1, 1, "Drive torque");
    int fr = con(&n, 0, 1, -1, 0, 5, "Axle friction");
    int ft = con(&n, 1, 1, -1, 0, 100, "Tire friction");
    if (!reduce_ok(&n, &r)) {
        double lr = r.Ql[fr * 2 + 1], lt = r.Ql[ft * 2 + 1];
        CHECK_REL(lr / 5, lt / 100, REL);
        CHECK_REL(lr + 0.3 * lt, 1, REL);   /* together they hold the torque */
        netla_free(&r);
    }
}

/* NetRed.lam_free: rigid constraints in parallel leave their split open (any
 * share balances the network), stuck frictions that share by their limits
 * decide theirs and that of constraints in series with them.  A joint beside
 * a stuck friction is undetermined: the rule gives the friction 0 only by
 * convention (the joint already locks the motion), so which of them carries
 * the load is not a property of the network; beside a breakaway of 0 (which
 * can carry nothing) the joint is determined. */
static void test_lam_free(void)
{
    Net n;
    NetRed r;
    /* two joints in parallel, and a third, alone, elsewhere */
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 5, "Body");
    cap(&n, 1, -1, 3, "Other");
    src(&n, 0, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, -1, "Meter 1");
    con(&n, 0, 1, -1, 0, -1, "Meter 2");
    con(&n, 1, 1, 0, -1, -1, "Shaft");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] > 0 && r.lam_free[1] == r.lam_free[0]);
        CHECK(r.lam_free[2] == 0);
        netla_free(&r);
    }

    /* two independent parallel pairs: two groups */
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 5, "Body");
    cap(&n, 1, -1, 3, "Other");
    src(&n, 1, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, -1, "A1");
    con(&n, 1, 1, 0, -1, -1, "B1");
    con(&n, 0, 1, -1, 0, -1, "A2");
    con(&n, 1, 1, 0, -1, -1, "B2");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] > 0 && r.lam_free[1] > 0);
        CHECK(r.lam_free[0] != r.lam_free[1]);
        CHECK(r.lam_free[2] == r.lam_free[0] && r.lam_free[3] == r.lam_free[1]);
        netla_free(&r);
    }

    /* joint beside a stuck friction: the joint free, the friction decided (0) */
    net_init(&n, 1, 2);
    cap(&n, 0, -1, 5, "Body");
    src(&n, 0, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, -1, "Sensor");
    con(&n, 0, 1, -1, 0, 50, "Friction");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] > 0);
        CHECK(r.lam_free[1] == -r.lam_free[0]);
        netla_free(&r);
    }

    /* joint beside a breakaway of 0: it carries all, determined */
    net_init(&n, 1, 2);
    cap(&n, 0, -1, 5, "Body");
    src(&n, 0, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, -1, "Sensor");
    con(&n, 0, 1, -1, 0, 0, "No friction");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] < 0 && r.lam_free[1] == r.lam_free[0]);
        CHECK_REL(r.Ql[0 * 2 + 1], 1, REL);
        netla_free(&r);
    }

    /* two stuck frictions on one body: shared by their limits, none free */
    net_init(&n, 1, 2);
    cap(&n, 0, -1, 5, "Body");
    src(&n, 0, 1, 1, "Force");
    con(&n, 0, 1, -1, 0, 50, "Small");
    con(&n, 0, 1, -1, 0, 200, "Large");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] < 0 && r.lam_free[1] == r.lam_free[0]);
        netla_free(&r);
    }

    /* force sensors in series with those frictions: decided through them */
    net_init(&n, 3, 2);
    cap(&n, 0, -1, 10, "Body");
    src(&n, 0, 1, 1, "Push");
    con(&n, 0, 1, 1, -1, -1, "F1");
    con(&n, 0, 1, 2, -1, -1, "F2");
    con(&n, 1, 1, -1, 0, 50, "Small");
    con(&n, 2, 1, -1, 0, 200, "Large");
    if (!reduce_ok(&n, &r)) {
        for (int k = 0; k < 4; k++) CHECK(r.lam_free[k] < 0 && r.lam_free[k] == r.lam_free[0]);
        CHECK_REL(r.Ql[0 * 2 + 1], 0.2, REL);    /* 50 / (50 + 200) of the push */
        CHECK_REL(r.Ql[1 * 2 + 1], 0.8, REL);
        netla_free(&r);
    }

    /* a joint in series with a friction, and a plain joint across that
     * branch: the friction holds nothing the joint does not lock, so both
     * joints are free */
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 10, "Body");
    src(&n, 0, 1, 1, "Push");
    con(&n, 0, 1, 1, -1, -1, "F1");
    con(&n, 1, 1, -1, 0, 50, "Small");
    con(&n, 0, 1, -1, 0, -1, "Lock");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] > 0 && r.lam_free[2] == r.lam_free[0]);
        CHECK(r.lam_free[1] == -r.lam_free[0]);
        netla_free(&r);
    }

    /* two equal gears in parallel: redundant, both free (reading them is
     * what net.c rejects; nobody does) */
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 1, "J1");
    cap(&n, 1, -1, 2, "J2");
    con(&n, 1, 1, 0, -2, -1, "Gear 1");
    con(&n, 1, 1, 0, -2, -1, "Gear 2");
    src(&n, 0, 1, 1, "Torque");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] > 0 && r.lam_free[1] == r.lam_free[0]);
        netla_free(&r);
    }

    /* no redundancy at all */
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 1, "J1");
    cap(&n, 1, -1, 2, "J2");
    con(&n, 1, 1, 0, -2, -1, "Gear");
    con(&n, 0, 1, -1, 0, 5, "Brake");
    src(&n, 0, 1, 1, "Torque");
    if (!reduce_ok(&n, &r)) {
        CHECK(r.lam_free[0] == 0 && r.lam_free[1] == 0);
        netla_free(&r);
    }

    /* a failed reduction leaves nothing to free */
    net_init(&n, 1, 2);
    damper(&n, 0, -1, 1);
    int a = con(&n, 0, 1, -1, 0, -1, "V1"), b = con(&n, 0, 1, -1, 0, -1, "V2");
    n.rr[a][0] = 5;
    n.rr[b][0] = 6;
    char err[512];
    reduce_err(&n, err, sizeof err);
    NetRed z;
    CHECK(netla_reduce(sys(&n), &z, err, sizeof err) == -1 && z.lam_free == NULL);
}

/* A speed source driving an inertia directly is allowed once its rate is known. */
static void test_speed_source_rate(void)
{
    Net n;
    NetRed r;
    char err[512];
    const double J = 0.25;
    net_init(&n, 1, 2);
    cap(&n, 0, -1, J, "Flywheel");
    int s = con(&n, -1, 0, 0, -1, -1, "Drive");   /* unmarked at ref, marked on n0 */
    n.rr[s][1] = -1;                              /* -e0 = -u1 */
    n.in_name[1] = "Drive";
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "speed/voltage source 'Drive' fixes the across value of 'Flywheel' directly");

    n.use_rate = 1;
    n.rate_ok[0] = n.rate_ok[1] = 1;
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 0);
    CHECK(r.needs_rate[1] == 1 && r.needs_rate[0] == 0);
    CHECK_REL(r.Qe[1], 1, REL);
    CHECK_REL(r.Qld[1], J, REL);                  /* lam = J u' */
    CHECK_NEAR(r.Ql[1], 0, 1e-14);
    netla_free(&r);

    /* between two inertias: the reduced mass, and the common speed stays a state */
    const double J1 = 2, J2 = 6;
    net_init(&n, 2, 2);
    cap(&n, 0, -1, J1, "J1");
    cap(&n, 1, -1, J2, "J2");
    s = con(&n, 0, 1, 1, -1, -1, "Drive");        /* e0 - e1 = u1 */
    n.rr[s][1] = 1;
    n.in_name[1] = "Drive";
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "source 'Drive' fixes the across value of 'J1' and 'J2' directly");
    n.use_rate = 1;
    n.rate_ok[1] = 1;
    if (reduce_ok(&n, &r)) return;
    CHECK(r.nx == 1 && r.needs_rate[1] == 1);
    CHECK_REL(r.Qld[1], -J1 * J2 / (J1 + J2), REL);
    /* the input moves the inertias without changing the momentum */
    CHECK_NEAR(J1 * r.Qe[0 * 2 + 1] + J2 * r.Qe[1 * 2 + 1], 0, 1e-14);
    CHECK_REL(r.Qe[0 * 2 + 1] - r.Qe[1 * 2 + 1], 1, REL);
    netla_free(&r);
}

/*---- Errors ----*/

static void test_errors(void)
{
    Net n;
    char err[512];

    /* floating: two nodes joined by a gear, nothing else.  The reduction
     * allows it (one free direction, phi = 0) and describes it on request. */
    net_init(&n, 3, 2);
    n.node_name[1] = "Gear.F, Spare.A";
    n.node_name[2] = "Gear.B";
    cap(&n, 0, -1, 1, "J");
    src(&n, 0, 1, 1, "Torque");
    con(&n, 1, 1, 2, -4, -1, "Gear");
    {
        NetRed r;
        CHECK(netla_reduce(sys(&n), &r, err, sizeof err) == 0);
        CHECK(r.nf == 1 && r.nx == 1);
        /* the constraint e1 - 4 e2 = 0 holds along the free direction */
        CHECK_REL(r.F[1] / r.F[2], 4, REL);
        CHECK(r.F[0] == 0);
        CHECK(r.Hf[0] == 0 && r.Hf[1] == 0);      /* nothing drives it */
        CHECK(r.Pe[1] == 0 && r.Pe[2] == 0);      /* phi = 0: it reads 0 */
        netla_floating_msg(&n.sys, &r, NULL, 0, "'Meter'", err, sizeof err);
        CHECK_HAS(err, "nodes 'Gear.F, Spare.A' and 'Gear.B' are floating and 'Meter' reads their across value");
        CHECK(strstr(err, "'n0'") == NULL);
        netla_free(&r);
    }

    /* open source: a torque into a node with nothing else */
    net_init(&n, 2, 2);
    n.node_name[1] = "Torque.F";
    cap(&n, 0, -1, 1, "J");
    src(&n, 1, 1, 1, "Torque");
    {
        NetRed r;
        CHECK(netla_reduce(sys(&n), &r, err, sizeof err) == 0);
        CHECK(r.nf == 1);
        CHECK_REL(fabs(r.Hf[1]), 1, REL);         /* the torque drives the free direction */
        CHECK(r.Hf[0] == 0);
        netla_floating_msg(&n.sys, &r, NULL, 1, NULL, err, sizeof err);
        CHECK_HAS(err, "source 'Torque' drives node 'Torque.F'");
        CHECK_HAS(err, "open source");
        netla_free(&r);
    }

    /* torque source in series with a spring */
    net_init(&n, 2, 2);
    cap(&n, 0, -1, 1, "J");
    spring(&n, 0, 1, 10, "Shaft");
    src(&n, 1, 1, 1, "Torque");
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "spring/inductor 'Shaft' is in series with torque/force/current source 'Torque'");

    /* two speed sources in parallel */
    net_init(&n, 1, 3);
    damper(&n, 0, -1, 1);
    int a = con(&n, 0, 1, -1, 0, -1, "Speed A"), b = con(&n, 0, 1, -1, 0, -1, "Speed B");
    n.rr[a][1] = 1, n.rr[b][2] = 1;
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "constraints 'Speed A' and 'Speed B' are inconsistent");

    /* inconsistent gear loop: two ratios between driven shafts */
    net_init(&n, 2, 2);
    damper(&n, 0, -1, 1);
    damper(&n, 1, -1, 1);
    int s = con(&n, 0, 1, -1, 0, -1, "Speed");
    n.rr[s][1] = 1;
    con(&n, 1, 1, 0, -2, -1, "Gear 1");
    con(&n, 1, 1, 0, -3, -1, "Gear 2");
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "constraints 'Speed', 'Gear 1' and 'Gear 2' are inconsistent");

    /* nearly redundant: gear ratios that differ by 1e-7 */
    net_init(&n, 3, 1);
    cap(&n, 0, -1, 1, "J1");
    cap(&n, 1, -1, 1, "J2");
    cap(&n, 2, -1, 1, "J3");
    con(&n, 1, 1, 0, -2, -1, "Gear 1");
    con(&n, 1, 1, 0, -2 * (1 + 1e-7), -1, "Gear 2");
    con(&n, 2, 1, -1, 0, -1, "Lock A");   /* an exact redundancy elsewhere is not named */
    con(&n, 2, 1, -1, 0, -1, "Lock B");
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "constraints 'Gear 1' and 'Gear 2' are nearly redundant");

    /* a bad value */
    net_init(&n, 1, 1);
    cap(&n, 0, -1, 0, "Motor");
    reduce_err(&n, err, sizeof err);
    CHECK_HAS(err, "'Motor' must be positive");
}

/* Inertias over eleven decades classify the same way. */
static void test_value_range(void)
{
    const double Js[] = { 1e-7, 1, 1e4 };
    for (int k = 0; k < 3; k++)
        for (int l = 0; l < 3; l++) {
            Net n;
            NetRed r;
            net_init(&n, 3, 2);
            cap(&n, 0, -1, Js[k], "J1");
            cap(&n, 2, -1, Js[l], "J2");
            spring(&n, 0, 1, 1e3, "K");
            damper(&n, 1, 2, 1e-2);
            con(&n, 1, 1, 2, -1, -1, "Clutch");
            src(&n, 0, 1, 1, "Torque");
            if (reduce_ok(&n, &r)) continue;
            CHECK(r.nx == 3);
            netla_free(&r);
        }
}

static void bench(void)
{
    Net n;
    NetRed r;
    driveline(&n, 1, 1);
    const NetSys *s = sys(&n);
    char err[256];
    const int reps = 20000;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int k = 0; k < reps; k++) {
        if (netla_reduce(s, &r, err, sizeof err) != 0) break;
        netla_free(&r);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double us = ((t1.tv_sec - t0.tv_sec) * 1e6 + (t1.tv_nsec - t0.tv_nsec) * 1e-3) / reps;
    printf("netla_reduce, tutorial driveline (5 nodes, 5 constraints): %.1f us\n", us);
}

int main(void)
{
    test_inertia_torque();
    test_inertia_damper();
    test_damper_only();
    test_spring_mass();
    test_rlc();
    test_gear();
    test_driveline();
    test_massless_damped();
    test_spring_cutset();
    test_impact();
    test_gear_lock();
    test_load_sharing();
    test_lam_free();
    test_speed_source_rate();
    test_errors();
    test_value_range();
    if (getenv("NETLA_BENCH")) bench();
    return MT_DONE();
}
