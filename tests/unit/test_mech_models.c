/* test_mech_models.c: the mechanical blocks and the network glue (net.c) in
 * whole models: the tutorial's numbers (models/mechanical_domain_1.json and
 * _2.json, tolerances of the issue), closed forms of the cases a reduction
 * must get right (geared inertias, an inelastic impact, stick/slip, load
 * sharing and simultaneous breakaway, a hard stop, spring signs, a speed
 * source on an inertia with a known input rate, inconsistent initial
 * speeds), and the network errors a user can draw (tests/fixtures/net).
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"

#include "net.h"

#define FIX "tests/fixtures/net/"

typedef struct { size_t n; double *t, *y[5]; } Trace;

/* Run a model and fetch the columns named in cols from its scope "Scope". */
static Model *run(const char *path, const char *const *sets, const char *const *cols, int ncol, Trace *tr,
                  RmCapture *cap)
{
    memset(tr, 0, sizeof *tr);
    rm_capture_begin(cap);
    Model *m = rm_run(path, sets, NAN, &cap->d);
    const char *msg = rm_capture_end(cap);
    if (!m)
        fprintf(stderr, "%s: %s\n", path, msg);
    CHECK(m != NULL);
    if (!m)
        return NULL;
    tr->t = rm_col(m, "Scope", "time", &tr->n);
    for (int k = 0; k < ncol; k++) {
        size_t n = 0;
        tr->y[k] = rm_col(m, "Scope", cols[k], &n);
        CHECK(tr->y[k] != NULL && n == tr->n);
    }
    CHECK(tr->t != NULL && tr->n >= 2);
    return m;
}

static void done(Model *m, Trace *tr, RmCapture *cap)
{
    free(tr->t);
    for (int k = 0; k < 5; k++)
        free(tr->y[k]);
    free(cap->buf);
    rm_free(m);
}

static double final(const Trace *tr, int k) { return tr->y[k][tr->n - 1]; }

/* Linear interpolation of column k at time t (the first sample at a
 * discontinuity, where two share a time). */
static double at(const Trace *tr, int k, double t)
{
    for (size_t i = 1; i < tr->n; i++)
        if (tr->t[i] >= t) {
            double h = tr->t[i] - tr->t[i - 1];
            double w = h > 0 ? (t - tr->t[i - 1]) / h : 1;
            return tr->y[k][i - 1] + w * (tr->y[k][i] - tr->y[k][i - 1]);
        }
    return final(tr, k);
}

static double maxval(const Trace *tr, int k)
{
    double v = -INFINITY;
    for (size_t i = 0; i < tr->n; i++)
        v = fmax(v, tr->y[k][i]);
    return v;
}

/* First time column k satisfies |y - ref| > tol (or NAN). */
static double first_off(const Trace *tr, int k, double ref, double tol)
{
    for (size_t i = 0; i < tr->n; i++)
        if (fabs(tr->y[k][i] - ref) > tol)
            return tr->t[i];
    return NAN;
}

/* Spacing of the first two local maxima of column k. */
static double peak_spacing(const Trace *tr, int k)
{
    double p[2];
    int np = 0;
    for (size_t i = 1; i + 1 < tr->n && np < 2; i++)
        if (tr->y[k][i - 1] < tr->y[k][i] && tr->y[k][i] >= tr->y[k][i + 1])
            p[np++] = tr->t[i];
    return np == 2 ? p[1] - p[0] : NAN;
}

/*---- the tutorial ----*/

static const char *const scope_cols[] = { "Vehicle speed [mph]", "Motor speed [rad/s]", "Motor angle [rad]", "Force [N]" };
enum { VEH, MOT, ANG, FRC };

static void test_model1(void)
{
    const char *cols[] = { "Motor speed [rad/s]" };
    Trace tr;
    RmCapture cap;
    Model *m = run("models/mechanical_domain_1.json", NULL, cols, 1, &tr, &cap);
    if (!m)
        return;
    CHECK_REL(peak_spacing(&tr, 0), 0.11614, 0.005);
    CHECK(m->n_net == 1 && m->net[0]->nx == 3);   /* motor, shaft torque, vehicle */
    done(m, &tr, &cap);
}

static void test_model2(void)
{
    Trace tr;
    RmCapture cap;
    Model *m = run("models/mechanical_domain_2.json", NULL, scope_cols, 4, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(tr.t[tr.n - 1], 5.0, 1e-9);
    CHECK_REL(final(&tr, VEH), 3.6944, 0.003);
    CHECK_REL(final(&tr, MOT), 59.973, 0.003);
    CHECK_REL(final(&tr, FRC), 3571.41, 0.003);
    CHECK(m->net[0]->nx == 3);                    /* joined backlash, sliding vehicle */
    CHECK(cap.d.n_warn == 0);
    CHECK(rm_final(m, "Scope", "Force [N]") == final(&tr, FRC));
    done(m, &tr, &cap);
}

static void test_run1(void)
{
    const char *sets[] = { "Torque demand.value=1", NULL };
    Trace tr;
    RmCapture cap;
    Model *m = run("models/mechanical_domain_2.json", sets, scope_cols, 4, &tr, &cap);
    if (!m)
        return;
    CHECK(fabs(final(&tr, VEH)) < 1e-6);
    CHECK(fabs(final(&tr, MOT)) < 1e-4);
    CHECK_REL(final(&tr, ANG), 0.022002, 0.005);
    CHECK_REL(final(&tr, FRC), 35.714, 0.005);
    CHECK_REL(maxval(&tr, MOT), 0.82931, 0.005);
    CHECK(first_off(&tr, VEH, 0, 0) != first_off(&tr, VEH, 0, 0));   /* never moves: NAN */
    CHECK(m->net[0]->nx == 2);                    /* joined backlash, stuck vehicle */
    done(m, &tr, &cap);
}

static void test_run2(void)
{
    const char *sets[] = { "Torque demand.value=1", "Backlash.b=0.006", NULL };
    Trace tr;
    RmCapture cap;
    Model *m = run("models/mechanical_domain_2.json", sets, scope_cols, 4, &tr, &cap);
    if (!m)
        return;
    CHECK(fabs(final(&tr, VEH)) < 1e-6);
    CHECK(fabs(final(&tr, MOT)) < 1e-4);
    CHECK_REL(final(&tr, ANG), 0.025002, 0.005);
    CHECK_REL(final(&tr, FRC), 35.714, 0.005);
    CHECK_REL(maxval(&tr, MOT), 0.96212, 0.005);
    /* the free play closes at sqrt(2 (b/2) J / T) */
    CHECK_NEAR(1e3 * first_off(&tr, FRC, 0, 1e-6), 9.165, 0.1);
    CHECK_NEAR(1e3 * first_off(&tr, FRC, 0, 1e-6), 1e3 * sqrt(2 * 0.003 * 0.014 / 1), 0.01);
    CHECK(m->net[0]->nx == 2);                    /* contact, stuck vehicle */
    /* held by its frictions through the impact, the vehicle reads exactly 0
     * (not the round-off of the reduction) */
    size_t moved = 0;
    for (size_t i = 0; i < tr.n; i++)
        moved += tr.y[VEH][i] != 0;
    CHECK(moved == 0);
    done(m, &tr, &cap);
}

/* The driveline in all four combinations of backlash and vehicle state:
 * a free backlash with a sliding vehicle has three states. */
static void test_driveline_variants(void)
{
    const char *sets[] = { "Backlash.b=0.006", NULL };
    Trace tr;
    RmCapture cap;
    Model *m = run("models/mechanical_domain_2.json", sets, scope_cols, 4, &tr, &cap);
    if (!m)
        return;
    /* the force settles at the same value: T g / R */
    CHECK_REL(final(&tr, FRC), 100 * 10 / 0.28, 0.003);
    CHECK(m->n_topologies == 4);   /* sliding-free (start), stuck-free, stuck-contact, sliding-contact */
    CHECK(m->net[0]->nx == 3);
    done(m, &tr, &cap);
    /* below breakaway after the transient overshoot: sticks again */
    const char *sets5[] = { "Torque demand.value=5", NULL };
    m = run("models/mechanical_domain_2.json", sets5, scope_cols, 4, &tr, &cap);
    if (!m)
        return;
    CHECK(maxval(&tr, VEH) > 1e-3);                    /* it did slide */
    CHECK(fabs(final(&tr, VEH)) < 1e-9);               /* and stuck again */
    CHECK_REL(final(&tr, FRC), 5 * 10 / 0.28, 1e-3);
    done(m, &tr, &cap);
}

/*---- closed forms ----*/

/* Largest |y_k(t) - f(t)| over the samples with t0 <= t <= t1 (0 if none). */
static double curve_err(const Trace *tr, int k, double (*f)(double), double t0, double t1)
{
    double e = 0;
    int n = 0;
    for (size_t i = 0; i < tr->n; i++)
        if (tr->t[i] >= t0 && tr->t[i] <= t1) {
            e = fmax(e, fabs(tr->y[k][i] - f(tr->t[i])));
            n++;
        }
    CHECK(n > 0);
    return e;
}

/* J1 + g^2 J2 from the slow side; one state. */
static void test_gear(void)
{
    const char *cols[] = { "w slow", "w fast", "torque" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "gear_inertia.json", NULL, cols, 3, &tr, &cap);
    if (!m)
        return;
    double jeq = 1 + 100 * 0.01;
    CHECK_REL(final(&tr, 0), 2 / jeq * 1.0, 1e-6);
    CHECK_REL(final(&tr, 1), 10 * 2 / jeq, 1e-6);
    CHECK_REL(final(&tr, 2), 0.01 * 10 * 2 / jeq, 1e-6);   /* J2 dw2/dt */
    CHECK(m->net[0]->nx == 1);
    done(m, &tr, &cap);
}

static double c10(double t) { (void)t; return 10; }
static double c0(double t) { (void)t; return 0; }
static double c25(double t) { (void)t; return 2.5; }

/* J1 = 1 at 10 rad/s closes a 0.1 rad gap onto J2 = 3 at rest at 0.01 s:
 * 2.5 rad/s, 37.5 J lost. */
static void test_impact(void)
{
    const char *cols[] = { "w1", "w2", "state" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "impact.json", NULL, cols, 3, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(first_off(&tr, 0, 10, 1e-6), 0.01, 1e-6);
    CHECK_NEAR(curve_err(&tr, 0, c10, 0, 0.0099), 0, 1e-9);
    CHECK_NEAR(curve_err(&tr, 1, c0, 0, 0.0099), 0, 1e-9);
    CHECK_NEAR(curve_err(&tr, 0, c25, 0.0101, 1), 0, 1e-9);
    CHECK_NEAR(curve_err(&tr, 1, c25, 0.0101, 1), 0, 1e-9);
    CHECK_NEAR(0.5 * 10 * 10 - 0.5 * 4 * final(&tr, 0) * final(&tr, 0), 37.5, 1e-6);
    CHECK_NEAR(final(&tr, 2), -1, 0);   /* B lags A: the lower stop */
    done(m, &tr, &cap);
}

/* m = 2 at 3 m/s against F_C = 4: stops at 1.5 s after 2.25 m, then stuck. */
static double fs_v(double t) { return t < 1.5 ? 3 - 2 * t : 0; }
static double fs_x(double t) { return t < 1.5 ? 3 * t - t * t : 2.25; }

static void test_friction_stop(void)
{
    const char *cols[] = { "v", "x", "state" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "friction_stop.json", NULL, cols, 3, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(curve_err(&tr, 0, fs_v, 0, 3), 0, 1e-6);
    CHECK_NEAR(curve_err(&tr, 1, fs_x, 0, 3), 0, 1e-6);
    CHECK_NEAR(first_off(&tr, 2, 1, 0), 1.5, 1e-6);
    CHECK_NEAR(final(&tr, 0), 0, 1e-12);
    CHECK_NEAR(final(&tr, 2), 0, 0);
    done(m, &tr, &cap);
}

/* -20 N against a mass sliding forward at 1 m/s, F_brk 10, F_C 5: it stops
 * at 0.04 s and, the push exceeding breakaway, slides back at -15 m/s^2. */
static double fr_v(double t) { return t < 0.04 ? 1 - 25 * t : -15 * (t - 0.04); }
static double fr_x(double t) { return t < 0.04 ? t - 12.5 * t * t : 0.02 - 7.5 * (t - 0.04) * (t - 0.04); }

static void test_friction_reverse(void)
{
    const char *cols[] = { "v", "x", "state" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "friction_reverse.json", NULL, cols, 3, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(curve_err(&tr, 0, fr_v, 0, 1), 0, 1e-6);
    CHECK_NEAR(curve_err(&tr, 1, fr_x, 0, 1), 0, 1e-6);
    CHECK_NEAR(final(&tr, 2), -1, 0);
    CHECK_NEAR(first_off(&tr, 2, 1, 0), 0.04, 1e-6);
    done(m, &tr, &cap);
}

/* A ramp of 100 N/s on two stuck frictions (50 and 200 N): the load is
 * shared 1 : 4, and both break away together at 2.5 s. */
static double sh_f1(double t) { return -100 * t * 50 / 250; }
static double sh_f2(double t) { return -100 * t * 200 / 250; }

static void test_friction_share(void)
{
    const char *cols[] = { "F1", "F2", "s1", "s2", "v" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "friction_share.json", NULL, cols, 5, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(curve_err(&tr, 0, sh_f1, 0, 2.49), 0, 1e-6);
    CHECK_NEAR(curve_err(&tr, 1, sh_f2, 0, 2.49), 0, 1e-6);
    double t1 = first_off(&tr, 2, 0, 0), t2 = first_off(&tr, 3, 0, 0);
    CHECK_NEAR(t1, 2.5, 1e-5);
    CHECK(t1 == t2);
    CHECK_NEAR(final(&tr, 2), 1, 0);
    CHECK_NEAR(final(&tr, 3), 1, 0);
    CHECK_NEAR(final(&tr, 0), -50, 1e-9);     /* sliding: the Coulomb levels */
    CHECK_NEAR(final(&tr, 1), -100, 1e-9);
    CHECK_NEAR(final(&tr, 4), (50 * (16 - 6.25) - 150 * 1.5) / 10, 1e-4);
    done(m, &tr, &cap);
}

/* 1 m/s and +1 N into a stop at 0.5 m (an impact on the frame at
 * sqrt(2) - 1 s), held there, pulled away by -2 N from t = 1. */
static double hs_x(double t)
{
    return t < M_SQRT2 - 1 ? t + 0.5 * t * t : t < 1 ? 0.5 : 0.5 - (t - 1) * (t - 1);
}

static void test_hard_stop(void)
{
    const char *cols[] = { "x", "v", "state" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "hard_stop.json", NULL, cols, 3, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(curve_err(&tr, 0, hs_x, 0, 2), 0, 1e-6);
    CHECK_NEAR(first_off(&tr, 2, 0, 0), M_SQRT2 - 1, 1e-6);
    CHECK_NEAR(curve_err(&tr, 1, c0, 0.5, 1.0), 0, 1e-12);
    CHECK_NEAR(at(&tr, 2, 0.99), 1, 0);     /* in contact until the pull at t = 1 */
    CHECK_NEAR(at(&tr, 2, 1.01), 0, 0);
    CHECK_NEAR(final(&tr, 0), -0.5, 1e-6);
    CHECK_NEAR(final(&tr, 2), 0, 0);
    done(m, &tr, &cap);
}

/* Spring A on the frame, inertia on B deformed by +0.1 rad: the torque from
 * A to B is -0.4 N*m, so theta = 0.1 cos 2t, w = -0.2 sin 2t. */
static double sp_w(double t) { return -0.2 * sin(2 * t); }
static double sp_th(double t) { return 0.1 * cos(2 * t); }

static void test_spring_signs(void)
{
    const char *cols[] = { "w", "theta" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "spring_release.json", NULL, cols, 2, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(curve_err(&tr, 0, sp_w, 0, 2), 0, 1e-6);
    CHECK_NEAR(curve_err(&tr, 1, sp_th, 0, 2), 0, 1e-6);
    CHECK_NEAR(final(&tr, 1), -0.1, 1e-6);
    done(m, &tr, &cap);
}

/* w = 2 sin 10t imposed on J = 0.5: T = J dw/dt = 10 cos 10t, from the
 * input's rate (the engine must evaluate rates in schedule order). */
static double sn_t(double t) { return 10 * cos(10 * t); }

static void test_speed_source_rate(void)
{
    const char *cols[] = { "torque" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "sine_speed.json", NULL, cols, 1, &tr, &cap);
    if (!m)
        return;
    CHECK(m->need_rates == 1);
    CHECK_NEAR(curve_err(&tr, 0, sn_t, 0, 1), 0, 1e-6);
    done(m, &tr, &cap);
}

/* 1 at 10 rad/s rigidly joined to 3 at rest: both start at 2.5, with a
 * warning naming each moved value. */
static void test_rigid_initial(void)
{
    const char *cols[] = { "w" };
    Trace tr;
    RmCapture cap;
    Model *m = run(FIX "rigid_initial.json", NULL, cols, 1, &tr, &cap);
    if (!m)
        return;
    CHECK_NEAR(curve_err(&tr, 0, c25, 0, 1), 0, 1e-12);
    CHECK(cap.d.n_warn == 2);
    CHECK_HAS(cap.buf, "block 'Rotor 1'");
    CHECK_HAS(cap.buf, "block 'Rotor 2'");
    CHECK_HAS(cap.buf, "starts at 2.5");
    done(m, &tr, &cap);
}

/*---- errors ----*/

/* The model must fail; its messages must hold every string of `has`. */
static void expect_error(const char *path, const char *const *sets, const char *const *has)
{
    RmCapture cap;
    rm_capture_begin(&cap);
    Model *m = rm_run(path, sets, NAN, &cap.d);
    const char *msg = rm_capture_end(&cap);
    CHECK(m == NULL);
    CHECK(cap.d.n_err > 0);
    for (int k = 0; has[k]; k++)
        CHECK_HAS(msg, has[k]);
    rm_free(m);
    free(cap.buf);
}

static void test_network_errors(void)
{
    expect_error(FIX "torque_source_spring.json", NULL,
                 (const char *[]){ "torque_source_spring.json", "'Shaft'", "'Drive'", "series", NULL });
    expect_error(FIX "torque_source_open.json", NULL,
                 (const char *[]){ "torque_source_open.json", "'Drive'", "Drive.B, Speed.B", "open", NULL });
    expect_error(FIX "speed_sources_parallel.json", NULL,
                 (const char *[]){ "speed_sources_parallel.json", "'Source 1'", "'Source 2'", "inconsistent", NULL });
    expect_error(FIX "speed_source_inertia.json", NULL,
                 (const char *[]){ "speed_source_inertia.json", "'Drive'", "'Rotor'", NULL });
    expect_error(FIX "floating_node.json", NULL,
                 (const char *[]){ "floating_node.json", "Sensor 1.B, Sensor 2.B", "floating", NULL });
    expect_error(FIX "inconsistent_ratios.json", NULL,
                 (const char *[]){ "inconsistent_ratios.json", "'Gear 2'", "'Gear 3'", "'Drive'", NULL });
    expect_error(FIX "shorted_source.json", NULL,
                 (const char *[]){ "shorted_source.json", "block 'Drive'", "short-circuited", NULL });
    /* at run time: the gap closes at 0.1 s and joins two speed sources */
    expect_error(FIX "contact_inconsistent.json", NULL,
                 (const char *[]){ "contact_inconsistent.json", "at t = 0.1", "when 'Play' switched", "'Source 1'",
                                   "'Source 2'", "inconsistent", NULL });
}

static void test_parameter_errors(void)
{
    expect_error(FIX "friction_stop.json", (const char *[]){ "Friction.F_C=20", NULL },
                 (const char *[]){ "block 'Friction'", "parameter 'F_C'", "breakaway", NULL });
    expect_error(FIX "impact.json", (const char *[]){ "Play.theta0=0.2", NULL },
                 (const char *[]){ "block 'Play'", "parameter 'theta0'", "free play", NULL });
    expect_error(FIX "hard_stop.json", (const char *[]){ "Stop.x_min=1", NULL },
                 (const char *[]){ "block 'Stop'", "parameter 'x_min'", "above the upper limit", NULL });
    expect_error(FIX "gear_inertia.json", (const char *[]){ "Gear.g=0", NULL },
                 (const char *[]){ "block 'Gear'", "parameter 'g'", "nonzero", NULL });
    expect_error(FIX "gear_inertia.json", (const char *[]){ "Slow.J=0", NULL },
                 (const char *[]){ "block 'Slow'", "parameter 'J'", "positive", NULL });
    expect_error(FIX "spring_release.json", (const char *[]){ "Spring.c=0", NULL },
                 (const char *[]){ "block 'Spring'", "parameter 'c'", "positive", NULL });
}

int main(void)
{
    test_model1();
    test_model2();
    test_run1();
    test_run2();
    test_driveline_variants();
    test_gear();
    test_impact();
    test_friction_stop();
    test_friction_reverse();
    test_friction_share();
    test_hard_stop();
    test_spring_signs();
    test_speed_source_rate();
    test_rigid_initial();
    test_network_errors();
    test_parameter_errors();
    return MT_DONE();
}
