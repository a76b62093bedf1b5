/* test_machines.c: the DC machine, the transformer, the coupled inductors
 * and the DC current source against closed forms (tests/fixtures/phys),
 * the DC machine against the same machine built from parts, and their
 * parameter errors.  Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

#include "net.h"

#define FIX "tests/fixtures/phys/"

/*---- x' = A x + b from x(0) = 0, two states with real eigenvalues:
 *     x = (e^{At} - I) A^-1 b, and its integral A^-1 (x - b t) ----*/

typedef struct { double a[4], b[2]; } Lin2;

static void lin2_mul(const double *m, const double *v, double *out)
{
    double o0 = m[0] * v[0] + m[1] * v[1], o1 = m[2] * v[0] + m[3] * v[1];
    out[0] = o0;
    out[1] = o1;
}

static void lin2_inv(const double *a, double *ai)
{
    double det = a[0] * a[3] - a[1] * a[2];
    ai[0] = a[3] / det, ai[1] = -a[1] / det, ai[2] = -a[2] / det, ai[3] = a[0] / det;
}

/* x(t) into x, and (if xi) its integral from 0 into xi; e^{At} by
 * Sylvester's formula over the eigenvalues l1 != l2. */
static void lin2_at(const Lin2 *s, double t, double *x, double *xi)
{
    const double *a = s->a;
    double tr = a[0] + a[3], det = a[0] * a[3] - a[1] * a[2], disc = sqrt(tr * tr / 4 - det);
    double l1 = tr / 2 + disc, l2 = tr / 2 - disc, e1 = exp(l1 * t), e2 = exp(l2 * t);
    double c0 = (l1 * e2 - l2 * e1) / (l1 - l2), c1 = (e1 - e2) / (l1 - l2);
    double E[4] = { c0 + c1 * a[0], c1 * a[1], c1 * a[2], c0 + c1 * a[3] }, ai[4], y[2], ey[2];
    lin2_inv(a, ai);
    lin2_mul(ai, s->b, y);
    lin2_mul(E, y, ey);
    x[0] = ey[0] - y[0];
    x[1] = ey[1] - y[1];
    if (xi) {
        double z[2] = { x[0] - s->b[0] * t, x[1] - s->b[1] * t };
        lin2_mul(ai, z, xi);
    }
}

/*---- the DC motor on a voltage step: V = 12, Ra = 1, La = 0.5, K = 0.01,
 *     J = 0.01, F = 0.1 (armature and mechanical time constants 0.5 s
 *     and 0.1 s, coupled) ----*/

static const double M_V = 12, M_Ra = 1, M_La = 0.5, M_K = 0.01, M_J = 0.01, M_F = 0.1;

static Lin2 motor(void)
{
    Lin2 s = { { -M_Ra / M_La, -M_K / M_La, M_K / M_J, -M_F / M_J }, { M_V / M_La, 0 } };
    return s;
}

static double motor_i(double t) { Lin2 s = motor(); double x[2]; lin2_at(&s, t, x, NULL); return x[0]; }
static double motor_w(double t) { Lin2 s = motor(); double x[2]; lin2_at(&s, t, x, NULL); return x[1]; }
static double motor_te(double t) { return M_K * motor_i(t); }
static double motor_th(double t)
{
    Lin2 s = motor();
    double x[2], xi[2];
    lin2_at(&s, t, x, xi);
    return xi[1];
}

/* La = 0: J w' = K (V - K w)/Ra - F w, first order */
static double motor0_w(double t)
{
    double a = (M_K * M_K / M_Ra + M_F) / M_J;
    return M_K * M_V / M_Ra / M_J / a * (1 - exp(-a * t));
}

static void test_dc_motor(void)
{
    Model *m = lt_run_file(FIX "dc_motor_step.json", NULL);
    Col i = lt_col(m, "Scope", "i"), w = lt_col(m, "Scope", "w"), te = lt_col(m, "Scope", "Te");
    Col th = lt_col(m, "Scope", "theta");
    CHECK(lt_maxerr(&i, 0, 3, motor_i) < 1e-8 * 12);       /* of about 12 A */
    CHECK(lt_maxerr(&w, 0, 3, motor_w) < 1e-8 * 1.2);      /* of about 1.2 rad/s */
    CHECK(lt_maxerr(&te, 0, 3, motor_te) < 1e-8 * 0.12);
    CHECK(lt_maxerr(&th, 0, 3, motor_th) < 1e-8 * 3);
    /* towards the steady state w = K V / (Ra F + K^2) */
    CHECK_REL(motor_w(30), M_K * M_V / (M_Ra * M_F + M_K * M_K), 1e-12);
    CHECK(m->n_net == 1 && m->net[0]->nx == 2);             /* i and w: one network, two states */
    col_free(&i), col_free(&w), col_free(&te), col_free(&th);
    rm_free(m);

    /* an inductor in series with the armature is more armature inductance */
    m = lt_run_file(FIX "dc_motor_series_l.json", NULL);
    i = lt_col(m, "Scope", "i");
    w = lt_col(m, "Scope", "w");
    CHECK(lt_maxerr(&i, 0, 3, motor_i) < 1e-8 * 12);
    CHECK(lt_maxerr(&w, 0, 3, motor_w) < 1e-8 * 1.2);
    CHECK(m->net[0]->nx == 2);                              /* the two inductors carry one current */
    col_free(&i), col_free(&w);
    rm_free(m);

    const char *nol[] = { "La=0", NULL };
    m = lt_run_file(FIX "dc_motor_step.json", nol);
    w = lt_col(m, "Scope", "w");
    CHECK(lt_maxerr(&w, 0, 3, motor0_w) < 1e-8);
    CHECK(m->net[0]->nx == 1);
    col_free(&w);
    rm_free(m);

    /* Ra = La = 0 on an ideal source: the EMF equals V at once, w = V/K */
    const char *ideal[] = { "La=0", "Ra=0", NULL };
    RmCapture cap;
    rm_capture_begin(&cap);
    m = rm_run(FIX "dc_motor_step.json", ideal, NAN, &cap.d);
    rm_capture_end(&cap);
    CHECK(m != NULL);
    w = lt_col(m, "Scope", "w");
    i = lt_col(m, "Scope", "i");
    CHECK_REL(lt_val(&w, 0), M_V / M_K, 1e-12);
    CHECK_REL(lt_val(&i, 3), M_F * M_V / M_K / M_K, 1e-9);  /* the current that turns F w */
    CHECK(cap.d.n_warn == 1);                                /* the initial speed 0 was moved */
    CHECK_HAS(cap.buf, "starts at 1200");
    col_free(&w), col_free(&i);
    free(cap.buf);
    rm_free(m);
}

/* The same motor from a resistor, an inductor, a controlled voltage source
 * K w and a torque source K i: two loops through sensors and gains into the
 * network's sources, read after the sensors within each evaluation.  Both
 * run at reltol 1e-9: the traces agree to 1e-8 of full scale. */
static void test_dc_motor_parts(void)
{
    Model *a = lt_run_file(FIX "dc_motor_step.json", NULL), *b = lt_run_file(FIX "dc_motor_parts.json", NULL);
    const char *cols[] = { "i", "w", "Te", "theta" };
    const double scale[] = { 12, 1.2, 0.12, 3 };
    for (int k = 0; k < 4; k++) {
        Col ca = lt_col(a, "Scope", cols[k]), cb = lt_col(b, "Scope", cols[k]);
        double e = 0;
        for (double t = 0; t <= 3; t += 0.01)
            e = fmax(e, fabs(lt_val(&ca, t) - lt_val(&cb, t)));
        CHECK(e < 1e-8 * scale[k]);
        col_free(&ca), col_free(&cb);
    }
    rm_free(a);
    rm_free(b);
}

/* A loop through a network's input, the sensor first in the file (and so
 * evaluated before the gain that drives the source): J w' = -k w, w =
 * exp(-k t / J), to reltol 1e-9 of its range. */
static double fb_w(double t) { return 2 * exp(-0.5 * t); }

static void test_feedback_loop(void)
{
    Model *m = lt_run(
        "{ \"flange\": 1, \"simulation\": { \"stop\": 4, \"reltol\": 1e-9 },\n"
        "  \"blocks\": [\n"
        "    { \"type\": \"RotationalSpeedSensor\", \"name\": \"w\" },\n"
        "    { \"type\": \"Gain\", \"name\": \"k\", \"K\": -1.5 },\n"
        "    { \"type\": \"TorqueSource\", \"name\": \"T\" },\n"
        "    { \"type\": \"Inertia\", \"name\": \"J\", \"J\": 3, \"w0\": 2 },\n"
        "    { \"type\": \"Scope\", \"name\": \"S\", \"inputs\": [\"w\"] } ],\n"
        "  \"signals\": [ { \"from\": \"w\", \"to\": [\"k\", \"S.w\"] }, { \"from\": \"k\", \"to\": \"T\" } ],\n"
        "  \"nodes\": [ [\"T.B\", \"J.A\", \"w.B\"] ] }\n");
    if (!m)
        return;
    Col w = lt_col(m, "S", "w");
    CHECK_NEAR(lt_maxerr(&w, 0, 4, fb_w), 0, 2e-9 * 2);
    col_free(&w);
    rm_free(m);
}

/* Driven at w = 100 into RL = 3.5: i = -K w/(Ra + RL) (1 - exp(-t (Ra + RL)/La)),
 * Ra = 0.5, La = 0.02, K = 0.2, F = 0.01. */
static const double G_w = 100, G_Ra = 0.5, G_La = 0.02, G_K = 0.2, G_F = 0.01, G_RL = 3.5;

static double gen_i(double t) { return -G_K * G_w / (G_Ra + G_RL) * (1 - exp(-t * (G_Ra + G_RL) / G_La)); }
static double gen_v(double t) { return -G_RL * gen_i(t); }
static double gen_tq(double t) { return G_F * G_w - G_K * gen_i(t); }

static void test_dc_generator(void)
{
    Model *m = lt_run_file(FIX "dc_generator.json", NULL);
    Col i = lt_col(m, "Scope", "i"), v = lt_col(m, "Scope", "v"), tq = lt_col(m, "Scope", "T");
    CHECK(lt_maxerr(&i, 0, 0.1, gen_i) < 1e-8 * 5);
    CHECK(lt_maxerr(&v, 0, 0.1, gen_v) < 1e-8 * 17.5);
    CHECK(lt_maxerr(&tq, 0, 0.1, gen_tq) < 1e-8 * 2);      /* the drive's torque: friction and K i */
    CHECK(lt_val(&i, 0.1) < 0);                             /* generating: the current leaves at p */
    col_free(&i), col_free(&v), col_free(&tq);
    rm_free(m);
}

/* models/examples/dc_motor_chopper.json: the averages over whole periods of
 * the periodic steady state obey the DC equations with the mean voltage D V. */
static double mean_over(const Col *c, double t0, double t1)
{
    double s = 0;
    for (size_t i = 1; i < c->n; i++) {
        double a = fmax(c->t[i - 1], t0), b = fmin(c->t[i], t1);
        if (b > a) {
            double ya = lt_val(c, a), yb = c->t[i] <= t1 ? c->y[i] : lt_val(c, b);
            s += (b - a) * (ya + yb) / 2;
        }
    }
    return s / (t1 - t0);
}

static void test_chopper(void)
{
    const double V = 24, Ra = 1, K = 0.05, F = 1e-4;
    const double duty[] = { 0.5, 0.2 };
    for (int k = 0; k < 2; k++) {
        char set[32];
        snprintf(set, sizeof set, "D=%g", duty[k]);
        const char *sets[] = { set, NULL };
        Model *m = lt_run_file("models/examples/dc_motor_chopper.json", sets);
        Col w = lt_col(m, "Scope", "Speed [rad/s]"), i = lt_col(m, "Scope", "Armature current [A]");
        double ws = K * duty[k] * V / (Ra * F + K * K);
        CHECK_REL(mean_over(&w, 1.4, 1.5), ws, 1e-6);
        CHECK_REL(mean_over(&i, 1.4, 1.5), F * ws / K, 1e-5);   /* a ripple of 0.3 A around 0.46 A */
        col_free(&w), col_free(&i);
        rm_free(m);
    }
}

/*---- the transformer ----*/

/* V = 10 through Rs = 2 into n = 5, loaded by R = 3 and L = 0.6 */
static double X_V = 10, X_Rs = 2, X_n = 5, X_R = 3, X_L = 0.6;

static double xl_i(double t)
{
    double rr = X_R + X_Rs / (X_n * X_n);
    return X_V / X_n / rr * (1 - exp(-t * rr / X_L));
}
static double xl_i1(double t) { return xl_i(t) / X_n; }
static double xl_v1(double t) { return X_V - X_Rs * xl_i1(t); }
static double xl_v2(double t) { return xl_v1(t) / X_n; }

static void check_xfmr_load(const char *const *sets, double stop)
{
    Model *m = lt_run_file(FIX "xfmr_load.json", sets);
    Col i1 = lt_col(m, "Scope", "i1"), i2 = lt_col(m, "Scope", "i2");
    Col v1 = lt_col(m, "Scope", "v1"), v2 = lt_col(m, "Scope", "v2");
    double iscale = fabs(X_V / X_n / X_R), vscale = fabs(X_V / X_n);   /* secondary's sizes */
    CHECK(lt_maxerr(&i1, 0, stop, xl_i1) < 1e-9 * fmax(1, iscale));
    CHECK(lt_maxerr(&i2, 0, stop, xl_i) < 1e-9 * fmax(1, iscale));
    CHECK(lt_maxerr(&v1, 0, stop, xl_v1) < 1e-9 * X_V);
    CHECK(lt_maxerr(&v2, 0, stop, xl_v2) < 1e-9 * vscale);
    col_free(&i1), col_free(&i2), col_free(&v1), col_free(&v2);
    rm_free(m);
}

static void test_transformer(void)
{
    check_xfmr_load(NULL, 1);
    /* the time constant L / (R + Rs/n^2) */
    Model *m = lt_run_file(FIX "xfmr_load.json", NULL);
    Col i2 = lt_col(m, "Scope", "i2");
    double tau = X_L / (X_R + X_Rs / (X_n * X_n)), iinf = X_V / X_n / (X_R + X_Rs / (X_n * X_n));
    CHECK_NEAR(lt_val(&i2, tau), iinf * (1 - exp(-1)), 1e-8);   /* interpolated between samples */
    col_free(&i2);
    rm_free(m);
    /* the resistive load seen from the primary: n^2 R once L carries its
     * steady current (exp(-25.7) left) */
    SimOpts o = { .stop = 5 };
    RmCapture cap;
    rm_capture_begin(&cap);
    m = rm_run_opts(FIX "xfmr_load.json", NULL, &o, &cap.d);
    rm_capture_end(&cap);
    free(cap.buf);
    CHECK(m != NULL);
    Col i1 = lt_col(m, "Scope", "i1");
    CHECK_REL(lt_val(&i1, 5), X_V / (X_Rs + X_n * X_n * X_R), 1e-10);
    col_free(&i1);
    rm_free(m);
    /* a reversed winding (n < 0) and a step-up ratio */
    const char *rev[] = { "n=-5", NULL };
    X_n = -5;
    check_xfmr_load(rev, 1);
    const char *up[] = { "n=0.25", NULL };
    X_n = 0.25;
    check_xfmr_load(up, 1);
    X_n = 5;
}

/* R1 = 4, L1 = 0.1, Lm = 0.7, n = 2, the secondary open: tau = (L1 + Lm)/R1 */
static double Q_V = 10, Q_n = 2, Q_R1 = 4, Q_L1 = 0.1, Q_Lm = 0.7;

static double mag_i1(double t) { return Q_V / Q_R1 * (1 - exp(-t * Q_R1 / (Q_L1 + Q_Lm))); }
static double mag_v2(double t) { return Q_Lm / (Q_L1 + Q_Lm) * Q_V * exp(-t * Q_R1 / (Q_L1 + Q_Lm)) / Q_n; }

static void test_magnetizing(void)
{
    Model *m = lt_run_file(FIX "xfmr_magnetizing.json", NULL);
    Col i1 = lt_col(m, "Scope", "i1"), v2 = lt_col(m, "Scope", "v2");
    CHECK(lt_maxerr(&i1, 0, 1, mag_i1) < 1e-9);
    CHECK(lt_maxerr(&v2, 1e-12, 1, mag_v2) < 1e-9);
    CHECK_NEAR(lt_val(&v2, 0), Q_Lm / (Q_L1 + Q_Lm) * Q_V / Q_n, 1e-9);   /* the divider at the step */
    col_free(&i1), col_free(&v2);
    rm_free(m);
    /* no leakage: the whole step across Lm */
    const char *noleak[] = { "L1=0", NULL };
    Q_L1 = 0;
    m = lt_run_file(FIX "xfmr_magnetizing.json", noleak);
    i1 = lt_col(m, "Scope", "i1");
    v2 = lt_col(m, "Scope", "v2");
    CHECK(lt_maxerr(&i1, 0, 1, mag_i1) < 1e-9);
    CHECK(lt_maxerr(&v2, 1e-12, 1, mag_v2) < 1e-9);
    col_free(&i1), col_free(&v2);
    rm_free(m);
    Q_L1 = 0.1;
}

/*---- coupled inductors: L1 = 0.4, L2 = 0.1, M = +-0.15, R1 = 2, R2 = 1 ----*/

static double Y_V = 10, Y_L1 = 0.4, Y_L2 = 0.1, Y_M = 0.15, Y_R1 = 2, Y_R2 = 1;

/* L x' = -R x + (V, 0): x' = -L^-1 R x + L^-1 (V, 0) */
static Lin2 mutual(void)
{
    double d = Y_L1 * Y_L2 - Y_M * Y_M, li[4] = { Y_L2 / d, -Y_M / d, -Y_M / d, Y_L1 / d };
    Lin2 s = { { -li[0] * Y_R1, -li[1] * Y_R2, -li[2] * Y_R1, -li[3] * Y_R2 }, { li[0] * Y_V, li[2] * Y_V } };
    return s;
}

static double mut_i1(double t) { Lin2 s = mutual(); double x[2]; lin2_at(&s, t, x, NULL); return x[0]; }
static double mut_i2(double t) { Lin2 s = mutual(); double x[2]; lin2_at(&s, t, x, NULL); return x[1]; }

static void test_mutual(void)
{
    const char *pos[] = { NULL }, *neg[] = { "M=-0.15", NULL }, *weak[] = { "M=0.02", NULL };
    const char *const *sets[] = { pos, neg, weak };
    const double ms[] = { 0.15, -0.15, 0.02 };
    for (int k = 0; k < 3; k++) {
        Y_M = ms[k];
        Model *m = lt_run_file(FIX "mutual_step.json", sets[k]);
        Col i1 = lt_col(m, "Scope", "i1"), i2 = lt_col(m, "Scope", "i2");
        CHECK(lt_maxerr(&i1, 0, 1, mut_i1) < 1e-9 * 5);
        CHECK(lt_maxerr(&i2, 0, 1, mut_i2) < 1e-9 * 5);
        CHECK(ms[k] > 0 ? lt_val(&i2, 0.05) < 0 : lt_val(&i2, 0.05) > 0);   /* Lenz */
        col_free(&i1), col_free(&i2);
        rm_free(m);
    }
    Y_M = 0.15;
}

/*---- DC current source: I = 2 into R = 5 || C = 0.1 ----*/

static double dci_v(double t) { return -2 * 5 * (1 - exp(-t / 0.5)); }
static double dci_i(double t) { (void)t; return 2; }

static void test_dc_current_source(void)
{
    Model *m = lt_run_file(FIX "dc_current_source.json", NULL);
    Col v = lt_col(m, "Scope", "v"), i = lt_col(m, "Scope", "i");
    CHECK(lt_maxerr(&v, 0, 3, dci_v) < 1e-9 * 10);
    CHECK(lt_maxerr(&i, 0, 3, dci_i) < 1e-12);
    col_free(&v), col_free(&i);
    rm_free(m);
}

/*---- errors: each names the file, line and column of the parameter ----*/

static void test_errors(void)
{
    struct { const char *file, *set, *msg; } e[] = {
        { "dc_motor_step.json", "K=0", "dc_motor_step.json:9:74: error: block 'Motor' (blocks[1]): "
          "parameter 'K': the torque constant must be nonzero" },
        { "dc_motor_step.json", "J=0", "dc_motor_step.json:9:84: error: block 'Motor' (blocks[1]): "
          "parameter 'J': the rotor inertia must be positive (it is 0)" },
        { "dc_motor_step.json", "Ra=-1", "dc_motor_step.json:9:51: error: block 'Motor' (blocks[1]): "
          "parameter 'Ra'" },
        { "xfmr_load.json", "n=0", "xfmr_load.json:11:48: error: block 'T' (blocks[3]): parameter 'n': "
          "the turns ratio must be nonzero" },
        { "xfmr_magnetizing.json", "Lm=0", "xfmr_magnetizing.json:10:83: error: block 'T' (blocks[2]): "
          "parameter 'Lm': the magnetizing inductance must be > 0 (inf for none)" },
        { "mutual_step.json", "M=0", "mutual_step.json:10:77: error: block 'M' (blocks[2]): parameter 'M': "
          "is 0: the windings are not coupled; use two Inductors" },
        { "mutual_step.json", "M=0.3", "mutual_step.json:10:77: error: block 'M' (blocks[2]): parameter 'M': "
          "|M| = 0.3 exceeds sqrt(L1 L2) = 0.2: the coupling factor would be above 1" },
        { "mutual_step.json", "L1=0", "mutual_step.json:10:54: error: block 'M' (blocks[2]): parameter "
          "'L1': the inductance must be > 0" },
        { "mutual_step.json", "L2=0", "mutual_step.json:10:66: error: block 'M' (blocks[2]): parameter "
          "'L2': the inductance must be > 0" },
    };
    for (int k = 0; k < COUNT(e); k++) {
        char path[128], want[512];
        snprintf(path, sizeof path, FIX "%s", e[k].file);
        snprintf(want, sizeof want, FIX "%s", e[k].msg);
        const char *sets[] = { e[k].set, NULL };
        CHECK_HAS(lt_fails_file(path, sets), want);
    }
    const char *i0[] = { "Motor.i0=1", "La=0", NULL };
    CHECK_HAS(lt_fails_file(FIX "dc_motor_step.json", i0), "block 'Motor' (blocks[1]): parameter 'i0': an initial "
              "current needs an armature inductance (La is 0)");
}

int main(void)
{
    lt_init();
    test_dc_motor();
    test_dc_motor_parts();
    test_feedback_loop();
    test_dc_generator();
    test_chopper();
    test_transformer();
    test_magnetizing();
    test_mutual();
    test_dc_current_source();
    test_errors();
    lt_cleanup();
    return MT_DONE();
}
