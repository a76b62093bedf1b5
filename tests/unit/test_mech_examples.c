/* test_mech_examples.c: the mechanical example models (models/examples/)
 * against their closed forms, each also run mirrored (negative torque,
 * force, stretch or speed: every trace must change sign).  Tolerances are
 * relative to the trace's scale; all runs at reltol 1e-8.
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"

enum { MAXCOL = 4 };

typedef struct { Model *m; size_t n; double *t, *y[MAXCOL]; } Run;

/* Run a model with --set style assignments; fetch the scope "Scope". */
static int run(Run *r, const char *path, const char *const *sets, const char *const *cols, int ncol)
{
    RmCapture cap;
    memset(r, 0, sizeof *r);
    rm_capture_begin(&cap);
    r->m = rm_run(path, sets, NAN, &cap.d);
    const char *msg = rm_capture_end(&cap);
    CHECK(r->m != NULL);
    CHECK(cap.d.n_err == 0 && cap.d.n_warn == 0);    /* the examples run clean */
    if (*msg)
        fprintf(stderr, "%s", msg);
    free(cap.buf);
    if (!r->m)
        return -1;
    r->t = rm_col(r->m, "Scope", "time", &r->n);
    int ok = r->t != NULL && r->n > 2;
    for (int k = 0; k < ncol; k++) {
        size_t n = 0;
        r->y[k] = rm_col(r->m, "Scope", cols[k], &n);
        ok &= r->y[k] != NULL && n == r->n;
    }
    CHECK(ok);
    return ok ? 0 : -1;
}

static void run_free(Run *r)
{
    free(r->t);
    for (int k = 0; k < MAXCOL; k++)
        free(r->y[k]);
    rm_free(r->m);
}

/* Times of the events: the scope records both sides, two rows at one time. */
static int events(const Run *r, double *te, int max)
{
    int n = 0;
    for (size_t j = 1; j < r->n; j++)
        if (r->t[j] == r->t[j - 1] && r->t[j] > r->t[0] && n < max && (n == 0 || te[n - 1] != r->t[j]))
            te[n++] = r->t[j];
    return n;
}

/*---- two inertias and a gear ----*/

static void test_gear(double T)
{
    const double J1 = 0.5, J2 = 0.02, g = 5;
    char set[64];
    snprintf(set, sizeof set, "T=%.17g", T);
    const char *sets[] = { set, "J1=0.5", "J2=0.02", "g=5", NULL };
    const char *cols[] = { "w1", "w2", "theta2", "T2" };
    Run r;
    if (run(&r, "models/examples/gear_two_inertias.json", sets, cols, 4) == 0) {
        /* J2 is seen from the slow side as g^2 J2 */
        double a = T / (J1 + g * g * J2), e[4] = { 0 };
        for (size_t j = 0; j < r.n; j++) {
            double t = r.t[j];
            e[0] = fmax(e[0], fabs(r.y[0][j] - a * t));
            e[1] = fmax(e[1], fabs(r.y[1][j] - g * a * t));
            e[2] = fmax(e[2], fabs(r.y[2][j] - g * a * t * t / 2));
            e[3] = fmax(e[3], fabs(r.y[3][j] - J2 * g * a));
        }
        double tf = r.t[r.n - 1];
        CHECK_REL(tf, 2.0, 1e-12);
        CHECK_NEAR(e[0], 0, 1e-7 * fabs(a) * tf);
        CHECK_NEAR(e[1], 0, 1e-7 * fabs(g * a) * tf);
        CHECK_NEAR(e[2], 0, 1e-7 * fabs(g * a) * tf * tf / 2);
        CHECK_NEAR(e[3], 0, 1e-7 * fabs(J2 * g * a));
        CHECK_REL(rm_final(r.m, "Scope", "w1"), 2 * a, 1e-7);
        CHECK(T > 0 ? r.y[1][r.n - 1] > 0 : r.y[1][r.n - 1] < 0);
    }
    run_free(&r);
}

/*---- gear, rack and pinion, mass ----*/

static void test_gear_rack(double T)
{
    const double J = 0.01, g = 2, R = 0.05, m = 2;
    char set[64];
    snprintf(set, sizeof set, "T=%.17g", T);
    const char *sets[] = { set, "J=0.01", "g=2", "R=0.05", "m=2", NULL };
    const char *cols[] = { "w", "v", "x", "F" };
    Run r;
    if (run(&r, "models/examples/gear_rack_mass.json", sets, cols, 4) == 0) {
        /* v = g R w: the inertia seen from the mass is J/(g R)^2 */
        double gr = g * R, a = T / gr / (m + J / (gr * gr)), e[4] = { 0 };
        for (size_t j = 0; j < r.n; j++) {
            double t = r.t[j];
            e[0] = fmax(e[0], fabs(r.y[0][j] - a * t / gr));
            e[1] = fmax(e[1], fabs(r.y[1][j] - a * t));
            e[2] = fmax(e[2], fabs(r.y[2][j] - a * t * t / 2));
            e[3] = fmax(e[3], fabs(r.y[3][j] - m * a));
        }
        CHECK_NEAR(e[0], 0, 1e-7 * fabs(a) / gr);
        CHECK_NEAR(e[1], 0, 1e-7 * fabs(a));
        CHECK_NEAR(e[2], 0, 1e-7 * fabs(a) / 2);
        CHECK_NEAR(e[3], 0, 1e-7 * fabs(m * a));
        CHECK_REL(r.y[1][r.n - 1], a * 1.0, 1e-7);     /* stop time 1 s */
        CHECK_REL(fabs(a), 10.0, 1e-12);                /* the chosen numbers */
    }
    run_free(&r);
}

/*---- spring, mass and Coulomb friction ----*/

static void test_friction_oscillator(double X0)
{
    const double m = 1, c = 100, FC = 1, Fbrk = 1.5, w = sqrt(c / m), half = M_PI / w;
    char set[64];
    snprintf(set, sizeof set, "X0=%.17g", X0);
    const char *sets[] = { set, "m=1", "c=100", "F_C=1", "F_brk=1.5", NULL };
    const char *cols[] = { "x", "v", "state" };
    Run r;
    if (run(&r, "models/examples/friction_oscillator.json", sets, cols, 3) != 0) {
        run_free(&r);
        return;
    }
    /* Half-cycle n starts at rest at t = n half, x_n = (-1)^n (|X0| - 2 n F_C/c)
     * sign(X0), and oscillates about the offset the sliding friction gives,
     * unless the spring force there is within the breakaway force. */
    double xn[16], tn[16];
    int nrest = -1;
    for (int n = 0; n < 16; n++) {
        xn[n] = (n % 2 ? -1 : 1) * (fabs(X0) - 2 * n * FC / c) * (X0 > 0 ? 1 : -1);
        tn[n] = n * half;
        if (nrest < 0 && fabs(c * xn[n]) <= Fbrk)
            nrest = n;
    }
    CHECK(nrest == 5);
    double ex = 0, ev = 0;
    for (size_t j = 0; j < r.n; j++) {
        double t = r.t[j];
        int n = (int)floor(t / half);
        double x, v;
        if (n >= nrest) {
            x = xn[nrest];
            v = 0;
        } else {
            double s = xn[n] > 0 ? -1 : 1;            /* direction of motion */
            double xc = -FC * s / c;                   /* centre while sliding */
            x = xc + (xn[n] - xc) * cos(w * (t - tn[n]));
            v = -(xn[n] - xc) * w * sin(w * (t - tn[n]));
        }
        /* near a turning point either side of the event is right */
        if (fabs(t - n * half) > 1e-8 && fabs(t - (n + 1) * half) > 1e-8) {
            ex = fmax(ex, fabs(r.y[0][j] - x));
            ev = fmax(ev, fabs(r.y[1][j] - v));
        }
    }
    CHECK_NEAR(ex, 0, 1e-6 * fabs(X0));
    CHECK_NEAR(ev, 0, 1e-6 * fabs(X0) * w);
    /* the turning points are events (stuck for an instant, then breaking
     * away the other way): the amplitude falls by 4 F_C/c per cycle */
    double te[32];
    int ne = events(&r, te, 32);
    CHECK(ne == nrest);
    double xt[32];
    for (int k = 0; k < ne; k++) {
        /* located where the speed has passed the friction's speed
         * tolerance (rotational.c: 2e-9 m/s), a few ns after the turn */
        CHECK_NEAR(te[k], tn[k + 1], 1e-8);
        size_t j = 0;
        while (j < r.n && r.t[j] != te[k])
            j++;
        xt[k] = j < r.n ? r.y[0][j] : NAN;
        CHECK_NEAR(xt[k], xn[k + 1], 1e-7 * fabs(X0));
    }
    for (int k = 0; k + 2 < ne; k++)
        CHECK_NEAR(fabs(xt[k]) - fabs(xt[k + 2]), 4 * FC / c, 1e-6 * fabs(X0));
    CHECK_NEAR(fabs(X0) - fabs(xt[1]), 4 * FC / c, 1e-6 * fabs(X0));
    /* at rest within the breakaway band, for good */
    double xf = r.y[0][r.n - 1];
    CHECK(fabs(xf) <= Fbrk / c);
    CHECK_NEAR(xf, xn[nrest], 1e-7 * fabs(X0));
    CHECK_NEAR(xf, X0 > 0 ? -0.005 : 0.005, 1e-7);
    CHECK(r.y[1][r.n - 1] == 0 && r.y[2][r.n - 1] == 0);
    run_free(&r);
}

/*---- breakaway ----*/

static void test_breakaway(double F)
{
    const double m = 2, Fbrk = 10, FC = 8, cv = 2;
    char set[64];
    snprintf(set, sizeof set, "F=%.17g", F);
    const char *sets[] = { set, "m=2", "F_brk=10", "F_C=8", "c_v=2", NULL };
    const char *cols[] = { "v", "x", "state" };
    Run r;
    if (run(&r, "models/examples/friction_breakaway.json", sets, cols, 3) == 0) {
        double ev = 0, ex = 0, s = F > 0 ? 1 : -1;
        int nstate = 0;
        /* stuck while |F| <= F_brk; beyond, from rest at t = 0:
         * m dv/dt = F - F_C sign(v) - c_v v */
        double vinf = fabs(F) > Fbrk ? (F - s * FC) / cv : 0, tau = m / cv;
        for (size_t j = 0; j < r.n; j++) {
            double t = r.t[j];
            ev = fmax(ev, fabs(r.y[0][j] - vinf * (1 - exp(-t / tau))));
            ex = fmax(ex, fabs(r.y[1][j] - vinf * (t - tau * (1 - exp(-t / tau)))));
            if (j > 0 && r.t[j] > r.t[0])
                nstate += r.y[2][j] == (vinf != 0 ? s : 0);
        }
        CHECK(nstate == (int)r.n - 2 || nstate == (int)r.n - 1);
        if (vinf == 0) {
            CHECK_NEAR(ev, 0, 1e-12);
            CHECK_NEAR(ex, 0, 1e-12);
        } else {
            CHECK_NEAR(ev, 0, 1e-7 * fabs(vinf));
            CHECK_NEAR(ex, 0, 1e-7 * fabs(vinf) * 3);
            CHECK_REL(r.y[0][r.n - 1], vinf * (1 - exp(-3 / tau)), 1e-7);
        }
    }
    run_free(&r);
}

/*---- backlash impact ----*/

static void test_backlash(double w0)
{
    const double J1 = 1, J2 = 3, b = 0.2;
    char set[64];
    snprintf(set, sizeof set, "w0=%.17g", w0);
    const char *sets[] = { set, "J1=1", "J2=3", "b=0.2", NULL };
    const char *cols[] = { "w1", "w2", "state" };
    Run r;
    if (run(&r, "models/examples/backlash_impact.json", sets, cols, 3) != 0) {
        run_free(&r);
        return;
    }
    /* the gap closes after b/2 at relative speed w0; then one speed */
    double tc = b / 2 / fabs(w0), wc = J1 * w0 / (J1 + J2);
    double te[8];
    int ne = events(&r, te, 8);
    CHECK(ne == 1);
    /* the contact is located once the gap has passed its tolerance
     * (rotational.c: 2e-6 b), 4e-8 s after the closed-form instant */
    CHECK_REL(te[0], tc, 1e-5);
    double e = 0, ep = 0;
    for (size_t j = 0; j < r.n; j++) {
        double t = r.t[j];
        if (t != te[0]) {
            e = fmax(e, fabs(r.y[0][j] - (t < te[0] ? w0 : wc)));
            e = fmax(e, fabs(r.y[1][j] - (t < te[0] ? 0 : wc)));
        }
        ep = fmax(ep, fabs(J1 * r.y[0][j] + J2 * r.y[1][j] - J1 * w0));   /* momentum */
    }
    CHECK_NEAR(e, 0, 1e-9 * fabs(w0));
    CHECK_NEAR(ep, 0, 1e-9 * fabs(J1 * w0));
    double w1 = r.y[0][r.n - 1], w2 = r.y[1][r.n - 1];
    CHECK_REL(w1, w0 / 4, 1e-9);
    CHECK_REL(w2, w0 / 4, 1e-9);
    double lost = 0.5 * J1 * w0 * w0 - 0.5 * (J1 * w1 * w1 + J2 * w2 * w2);
    CHECK_REL(lost, 37.5 * (w0 * w0 / 100), 1e-9);
    CHECK(r.y[2][r.n - 1] == (w0 > 0 ? -1 : 1));    /* B lags A: the lower contact */
    run_free(&r);
}

/*---- undamped spring-mass over 100 periods ----*/

static void test_spring_mass(double X0)
{
    const double m = 1, c = 4 * M_PI * M_PI, w = sqrt(c / m);
    char set[64];
    snprintf(set, sizeof set, "X0=%.17g", X0);
    const char *sets[] = { set, "m=1", "c=4*pi^2", NULL };
    const char *cols[] = { "x", "v" };
    Run r;
    if (run(&r, "models/examples/spring_mass_undamped.json", sets, cols, 2) == 0) {
        double E0 = 0.5 * c * X0 * X0, eE = 0, ex = 0;
        for (size_t j = 0; j < r.n; j++) {
            double x = r.y[0][j], v = r.y[1][j];
            eE = fmax(eE, fabs(0.5 * m * v * v + 0.5 * c * x * x - E0));
            ex = fmax(ex, fabs(x - X0 * cos(w * r.t[j])));
        }
        CHECK_REL(r.t[r.n - 1], 100.0, 1e-12);
        CHECK_NEAR(eE / E0, 0, 1e-4);
        CHECK_NEAR(ex, 0, 1e-4 * fabs(X0));
        CHECK_REL(r.y[0][r.n - 1], X0, 1e-4);
        if (getenv("VERBOSE"))
            printf("spring-mass: energy error %.3g (relative), position error %.3g m over %zu samples\n",
                   eE / E0, ex, r.n);
    }
    run_free(&r);
}

/*---- hard stop ----*/

/* Pushed on against the stop it stays; pulled away it falls back at once. */
static void test_hard_stop(double F, double v0)
{
    const double m = 1, xmax = 0.5, a = F / m;
    char s1[64], s2[64];
    snprintf(s1, sizeof s1, "F=%.17g", F);
    snprintf(s2, sizeof s2, "v0=%.17g", v0);
    const char *sets[] = { s1, s2, "m=1", "x_max=0.5", NULL };
    const char *cols[] = { "x", "v", "state" };
    Run r;
    if (run(&r, "models/examples/hard_stop.json", sets, cols, 3) != 0) {
        run_free(&r);
        return;
    }
    /* x = v0 t + a t^2/2 reaches x_max at tc; the impact is inelastic */
    double tc = (-v0 + sqrt(v0 * v0 + 2 * a * xmax)) / a;     /* the first root */
    double te[8];
    int ne = events(&r, te, 8);
    CHECK(ne == 1);
    /* located once the gap has passed its tolerance (rotational.c: 2e-9 m) */
    CHECK_NEAR(te[0], tc, 1e-8);
    double ex = 0, ev = 0;
    for (size_t j = 0; j < r.n; j++) {
        double t = r.t[j], x, v;
        if (t < te[0] || (t == te[0] && j + 1 < r.n && r.t[j + 1] == t)) {
            x = v0 * t + a * t * t / 2;
            v = v0 + a * t;
        } else if (a > 0) {
            x = xmax;
            v = 0;
        } else {
            x = xmax + a * (t - tc) * (t - tc) / 2;
            v = a * (t - tc);
        }
        ex = fmax(ex, fabs(r.y[0][j] - x));
        ev = fmax(ev, fabs(r.y[1][j] - v));
    }
    CHECK_NEAR(ex, 0, 1e-7 * xmax);
    CHECK_NEAR(ev, 0, 1e-7 * (fabs(v0) + fabs(a)));
    CHECK(r.y[2][r.n - 1] == (a > 0 ? 1 : 0));
    CHECK_NEAR(r.y[0][r.n - 1], a > 0 ? xmax : xmax + a * (2 - tc) * (2 - tc) / 2, 1e-7 * xmax);
    run_free(&r);
}

/*---- speed source into a damper ----*/

static void test_speed_damper(double W)
{
    const double Om = 5, D = 0.4;
    char set[64];
    snprintf(set, sizeof set, "W=%.17g", W);
    const char *sets[] = { set, "Omega=5", "D=0.4", NULL };
    const char *cols[] = { "w", "T", "theta" };
    Run r;
    if (run(&r, "models/examples/speed_source_damper.json", sets, cols, 3) == 0) {
        double ew = 0, eT = 0, eth = 0;
        for (size_t j = 0; j < r.n; j++) {
            double t = r.t[j];
            ew = fmax(ew, fabs(r.y[0][j] - W * sin(Om * t)));
            eT = fmax(eT, fabs(r.y[1][j] - D * W * sin(Om * t)));   /* the damper's torque */
            eth = fmax(eth, fabs(r.y[2][j] - W / Om * (1 - cos(Om * t))));
        }
        CHECK_NEAR(ew, 0, 1e-12 * fabs(W));
        CHECK_NEAR(eT, 0, 1e-12 * fabs(D * W));
        CHECK_NEAR(eth, 0, 1e-6 * fabs(W / Om));
    }
    run_free(&r);
}

/*---- a friction under a rising torque ----*/

/* Breakaway when k t reaches tau_brk; then J w' + c_v w = k t - tau_C with
 * w(t_b) = 0: w = (k/c)(t - t_b) + (k t_b - tau_C)/c - (k J/c^2) + C e^(-c (t - t_b)/J). */
static void test_friction_ramp(double k)
{
    const double J = 0.5, brk = 3, tc = 2, cv = 0.1, s = k > 0 ? 1 : -1, ka = fabs(k);
    char set[64];
    snprintf(set, sizeof set, "k=%.17g", k);
    const char *sets[] = { set, NULL };
    const char *cols[] = { "w", "state" };
    Run r;
    if (run(&r, "models/examples/friction_ramp.json", sets, cols, 2) == 0) {
        double tb = brk / ka, te[4];
        CHECK(events(&r, te, 4) >= 1);
        CHECK_NEAR(te[0], tb, 1e-8);                   /* located to 10 ns */
        double p0 = (ka * tb - tc) / cv - ka * J / (cv * cv), err = 0;
        for (size_t j = 0; j < r.n; j++) {
            double t = r.t[j], w = 0;
            if (t > tb)
                w = ka / cv * (t - tb) + p0 - p0 * exp(-cv * (t - tb) / J);
            if (fabs(t - tb) > 1e-8) {                 /* away from the event itself */
                err = fmax(err, fabs(r.y[0][j] - s * w));
                CHECK(r.y[1][j] == (t < tb ? 0 : s));  /* stuck, then sliding forward */
            }
        }
        CHECK_NEAR(err, 0, 1e-6 * ka * 3);
    }
    run_free(&r);
}

int main(void)
{
    for (int s = 1; s >= -1; s -= 2) {     /* then everything mirrored */
        test_gear(2.0 * s);
        test_gear_rack(3.0 * s);
        test_friction_oscillator(0.105 * s);
        test_breakaway(9.99 * s);          /* just below the breakaway force */
        test_breakaway(10.01 * s);         /* just above */
        test_backlash(10.0 * s);
        test_spring_mass(0.1 * s);
        test_speed_damper(3.0 * s);
        test_friction_ramp(2.0 * s);
    }
    test_hard_stop(1, 0);                  /* pushed on: stays at the stop */
    test_hard_stop(-1, 2);                 /* pulled back: leaves at once */
    return MT_DONE();
}
