/* test_mech_new.c: the controlled frictions (RotationalClutch,
 * RotationalBrake, TranslationalBrake) and the position sources against
 * closed forms (tests/fixtures/phys), and the errors a user can reach with
 * them.  Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

#define FIX "tests/fixtures/phys/"

/* First time at or after t0 where column c equals v exactly (NAN if never). */
static double first_eq(const Col *c, double t0, double v)
{
    for (size_t i = 0; i < c->n; i++)
        if (c->t[i] >= t0 && c->y[i] == v)
            return c->t[i];
    return NAN;
}

/*---- a brake stopping a sliding mass: m = 2, v0 = 10, fn = 100, mu_C = 0.4 ----*/

static double B_v0 = 10, B_a = 20, B_ts = 0.5;   /* deceleration mu_C fn / m, stop m v0 / (mu_C fn) */

static double brake_v(double t) { return t < B_ts ? B_v0 - B_a * t : 0; }
static double brake_x(double t)
{
    double s = fmin(t, B_ts);
    return B_v0 * s - B_a * s * s / 2;
}

static void test_brake_stop(void)
{
    Model *m = lt_run_file(FIX "brake_stop.json", NULL);
    Col v = lt_col(m, "Scope", "v"), x = lt_col(m, "Scope", "x"), st = lt_col(m, "Scope", "state");
    /* it sticks where the speed is within 2 SPEED_TOL (1e-9 m/s each) of 0 */
    CHECK(lt_maxerr(&v, 0, 1, brake_v) < 3e-9);
    CHECK(lt_maxerr(&x, 0, 1, brake_x) < 1e-9);
    CHECK_NEAR(first_eq(&st, 0, 0), B_ts, 1e-9);             /* it sticks when it stops */
    CHECK_NEAR(lt_val(&st, 0.25), 1, 0);                      /* B slides forward against the housing */
    CHECK(lt_val(&v, 0.75) == 0 && lt_val(&st, 1) == 0);      /* and stays: nothing pulls */
    CHECK_NEAR(lt_val(&x, 1), B_v0 * B_v0 / (2 * B_a), 1e-9);
    col_free(&v), col_free(&x), col_free(&st);
    rm_free(m);
    /* 0.8 times the force: the stopping time 1/0.8 times as long */
    const char *less[] = { "fn=80", NULL };
    m = lt_run_file(FIX "brake_stop.json", less);
    st = lt_col(m, "Scope", "state");
    CHECK_NEAR(first_eq(&st, 0, 0), B_ts / 0.8, 1e-9);
    col_free(&st);
    rm_free(m);
    /* released (fn = 0) or pulled away (fn < 0): no force, the mass coasts */
    const char *released[][2] = { { "fn=0", NULL }, { "fn=-100", NULL } };
    for (int k = 0; k < 2; k++) {
        m = lt_run_file(FIX "brake_stop.json", released[k]);
        v = lt_col(m, "Scope", "v");
        x = lt_col(m, "Scope", "x");
        CHECK_NEAR(lt_val(&v, 1), B_v0, 1e-12);
        CHECK_NEAR(lt_val(&x, 1), B_v0, 1e-9);
        col_free(&v), col_free(&x);
        rm_free(m);
    }
}

/*---- a clutch engaging two inertias as the normal force ramps, fn = a t:
 *     J1 = 2 at w0 = 50, J2 = 3 at rest, a = 40, mu_C = 0.3, R = 0.1 ----*/

static double C_J1 = 2, C_J2 = 3, C_w0 = 50, C_k = 0.3 * 0.1 * 40;   /* mu_C R a */

static double clutch_tlock(void) { return sqrt(2 * C_w0 / (C_k * (1 / C_J1 + 1 / C_J2))); }
static double clutch_wf(void) { return C_J1 * C_w0 / (C_J1 + C_J2); }
/* the torque mu_C R a t from A (the engine) to B (the load) */
static double clutch_w1(double t)
{
    return t < clutch_tlock() ? C_w0 - C_k * t * t / 2 / C_J1 : clutch_wf();
}
static double clutch_w2(double t) { return t < clutch_tlock() ? C_k * t * t / 2 / C_J2 : clutch_wf(); }

static void test_clutch_engage(void)
{
    Model *m = lt_run_file(FIX "clutch_engage.json", NULL);
    Col w1 = lt_col(m, "Scope", "w1"), w2 = lt_col(m, "Scope", "w2"), st = lt_col(m, "Scope", "state");
    double tl = clutch_tlock();
    CHECK_NEAR(tl, 10, 1e-12);
    CHECK(lt_maxerr(&w1, 0, 12, clutch_w1) < 1e-6);    /* the lock instant within 1e-8 s */
    CHECK(lt_maxerr(&w2, 0, 12, clutch_w2) < 1e-6);
    CHECK(lt_maxerr(&w1, 0, tl - 1e-6, clutch_w1) < 1e-9);
    CHECK(lt_maxerr(&w1, tl + 1e-6, 12, clutch_w1) < 1e-9);
    CHECK_NEAR(first_eq(&st, 1e-9, 0), tl, 1e-8);
    CHECK_NEAR(lt_val(&st, 5), -1, 0);                  /* B slower than A */
    CHECK_NEAR(lt_val(&w1, 12), clutch_wf(), 1e-9);     /* momentum conserved: 20 rad/s */
    CHECK_NEAR(lt_val(&w2, 12), clutch_wf(), 1e-9);
    col_free(&w1), col_free(&w2), col_free(&st);
    rm_free(m);
}

/*---- breakaway under a rising load and a falling normal force:
 *     T = T0 + b t, fn = F0 - c t; J = 0.5, T0 = 1, b = 2, F0 = 100, c = 10,
 *     mu_brk = 0.5, mu_C = 0.3, R = 0.1 ----*/

static const double K_J = 0.5, K_T0 = 1, K_b = 2, K_F0 = 100, K_c = 10, K_mb = 0.5 * 0.1, K_mc = 0.3 * 0.1;

static double bk_tb(void) { return (K_mb * K_F0 - K_T0) / (K_b + K_mb * K_c); }
static double bk_w(double t)
{
    double tb = bk_tb(), tr = K_F0 / K_c;    /* breakaway, release (fn = 0) */
    if (t <= tb)
        return 0;
    double s = fmin(t, tr);
    double w = ((K_T0 - K_mc * K_F0) * (s - tb) + (K_b + K_mc * K_c) * (s * s - tb * tb) / 2) / K_J;
    if (t > tr)
        w += (K_T0 * (t - tr) + K_b * (t * t - tr * tr) / 2) / K_J;
    return w;
}

static void test_brake_breakaway(void)
{
    Model *m = lt_run_file(FIX "brake_breakaway.json", NULL);
    Col w = lt_col(m, "Scope", "w"), st = lt_col(m, "Scope", "state");
    double tb = bk_tb();
    CHECK_NEAR(tb, 1.6, 1e-12);
    CHECK_NEAR(first_eq(&st, 0, 1), tb, 1e-8);          /* the limit fell to meet the load */
    CHECK(lt_val(&w, tb - 1e-6) == 0);                  /* held exactly until then */
    CHECK(lt_maxerr(&w, 0, 12, bk_w) < 1e-6 * bk_w(12));
    CHECK_NEAR(lt_val(&w, 10), 190.512, 1e-6);
    CHECK_NEAR(lt_val(&w, 12), 282.512, 1e-6);          /* released: fn < 0 does not push */
    col_free(&w), col_free(&st);
    rm_free(m);
}

/*---- position sources ----*/

/* m x'' + d x' + c x = c U sin(W t) from rest: m = 1, c = 100, d = 4, U = 0.05, W = 7 */
static const double P_m = 1, P_c = 100, P_d = 4, P_U = 0.05, P_W = 7;

static double psm_x(double t)
{
    double a = P_c - P_m * P_W * P_W, b = P_d * P_W, det = a * a + b * b;
    double A = P_c * P_U * a / det, Bc = -P_c * P_U * b / det;      /* A sin + Bc cos */
    double wn = sqrt(P_c / P_m), z = P_d / (2 * sqrt(P_c * P_m)), sg = z * wn, wd = wn * sqrt(1 - z * z);
    double c1 = -Bc, c2 = (-A * P_W + sg * c1) / wd;
    return A * sin(P_W * t) + Bc * cos(P_W * t) + exp(-sg * t) * (c1 * cos(wd * t) + c2 * sin(wd * t));
}
static double psm_u(double t) { return P_U * sin(P_W * t); }
static double psm_f(double t) { return P_c * (psm_u(t) - psm_x(t)); }

static void test_position_spring_mass(void)
{
    Model *m = lt_run_file(FIX "position_spring_mass.json", NULL);
    Col x = lt_col(m, "Scope", "x"), u = lt_col(m, "Scope", "u"), f = lt_col(m, "Scope", "F");
    CHECK(lt_maxerr(&x, 0, 6, psm_x) < 1e-10);
    CHECK(lt_maxerr(&u, 0, 6, psm_u) < 1e-10);     /* the sensor's integral of the speed is the input */
    CHECK(lt_maxerr(&f, 0, 6, psm_f) < 1e-8);      /* the reaction force, of about 1 N */
    /* the steady state: amplitude c U / |c - m W^2 + i d W| over the last period */
    double amp = 0, a = P_c - P_m * P_W * P_W, b = P_d * P_W;
    for (size_t i = 0; i < x.n; i++)
        if (x.t[i] >= 6 - 2 * M_PI / P_W)
            amp = fmax(amp, fabs(x.y[i]));
    CHECK_REL(amp, P_c * P_U / sqrt(a * a + b * b), 1e-4);   /* transient left: exp(-2 t) < 1e-5 */
    col_free(&x), col_free(&u), col_free(&f);
    rm_free(m);
}

/* A ramp of angle W t into a torsion spring c on an inertia J damped by d:
 * J th'' + d th' + c th = c W t from rest. */
static const double R_J = 0.2, R_c = 20, R_d = 1, R_W = 3;

static double rot_th(double t)
{
    double wn = sqrt(R_c / R_J), z = R_d / (2 * sqrt(R_c * R_J)), sg = z * wn, wd = wn * sqrt(1 - z * z);
    double c1 = R_d * R_W / R_c, c2 = (sg * c1 - R_W) / wd;    /* th(0) = 0, th'(0) = 0 */
    return R_W * t - R_d * R_W / R_c + exp(-sg * t) * (c1 * cos(wd * t) + c2 * sin(wd * t));
}
static double rot_u(double t) { return R_W * t; }
static double rot_tq(double t) { return R_c * (rot_u(t) - rot_th(t)); }

static void test_position_rotational(void)
{
    Model *m = lt_run_file(FIX "position_rotational.json", NULL);
    Col th = lt_col(m, "Scope", "theta"), u = lt_col(m, "Scope", "u"), tq = lt_col(m, "Scope", "T");
    CHECK(lt_maxerr(&th, 0, 4, rot_th) < 1e-9);
    CHECK(lt_maxerr(&u, 0, 4, rot_u) < 1e-9);
    CHECK(lt_maxerr(&tq, 0, 4, rot_tq) < 1e-7);
    col_free(&th), col_free(&u), col_free(&tq);
    rm_free(m);
}

/*---- the examples ----*/

/* models/examples/clutch_launch.json: J_e = 0.2, T_e = 100, w0 = 100,
 * J_v = 5, fn = min(a t, F_max) with a = 2000, F_max = 4000, mu_C R = 0.036 */
static const double L_Je = 0.2, L_Te = 100, L_w0 = 100, L_Jv = 5, L_a = 2000, L_F = 4000, L_k = 0.3 * 0.12;

static double launch_tr(void) { return L_F / L_a; }     /* the pedal reaches F_max */
static double launch_we(double t)                        /* while slipping */
{
    double tr = launch_tr(), s = fmin(t, tr);
    double w = L_w0 + (L_Te * s - L_k * L_a * s * s / 2) / L_Je;
    return t <= tr ? w : w + (L_Te - L_k * L_F) * (t - tr) / L_Je;
}
static double launch_wv(double t)
{
    double tr = launch_tr(), s = fmin(t, tr);
    double w = L_k * L_a * s * s / 2 / L_Jv;
    return t <= tr ? w : w + L_k * L_F * (t - tr) / L_Jv;
}
static double launch_tlock(void)
{
    double tr = launch_tr(), slip = launch_we(tr) - launch_wv(tr);
    return tr + slip / ((L_k * L_F - L_Te) / L_Je + L_k * L_F / L_Jv);
}
static double launch_w(double t, int engine)
{
    double tl = launch_tlock();
    if (t < tl)
        return engine ? launch_we(t) : launch_wv(t);
    return launch_we(tl) + L_Te / (L_Je + L_Jv) * (t - tl);
}
static double launch_e(double t) { return launch_w(t, 1); }
static double launch_v(double t) { return launch_w(t, 0); }

static void test_clutch_launch(void)
{
    Model *m = lt_run_file("models/examples/clutch_launch.json", NULL);
    Col we = lt_col(m, "Scope", "Engine speed [rad/s]"), wv = lt_col(m, "Scope", "Clutch speed [rad/s]");
    Col st = lt_col(m, "Scope", "Clutch state");
    double tl = launch_tlock();
    CHECK(tl > launch_tr() && tl < 5);
    CHECK_NEAR(first_eq(&st, 1e-9, 0), tl, 1e-8);
    CHECK(lt_maxerr(&we, 0, tl - 1e-6, launch_e) < 1e-9 * 450);
    CHECK(lt_maxerr(&wv, 0, tl - 1e-6, launch_v) < 1e-9 * 100);
    CHECK(lt_maxerr(&we, tl + 1e-6, 5, launch_e) < 1e-6);
    CHECK(lt_maxerr(&wv, tl + 1e-6, 5, launch_v) < 1e-6);
    CHECK(lt_val(&st, 5) == 0);        /* it holds J_v T_e / (J_e + J_v) = 96 < mu_brk R F_max = 168 */
    col_free(&we), col_free(&wv), col_free(&st);
    rm_free(m);
}

/* models/examples/quarter_car_curb.json: the network against its own
 * equations as a StateSpace block, and the tire force kt (road - wheel). */
static void test_quarter_car(void)
{
    Model *m = lt_run_file("models/examples/quarter_car_curb.json", NULL);
    Col road = lt_col(m, "Scope", "Road [m]"), body = lt_col(m, "Scope", "Body [m]");
    Col wheel = lt_col(m, "Scope", "Wheel [m]"), tire = lt_col(m, "Scope", "Tire force [N]");
    Col be = lt_col(m, "Scope", "Body (equations) [m]"), we = lt_col(m, "Scope", "Wheel (equations) [m]");
    double eb = 0, ew = 0, ef = 0, bmax = 0;
    for (size_t i = 0; i < body.n; i++) {
        eb = fmax(eb, fabs(body.y[i] - be.y[i]));
        ew = fmax(ew, fabs(wheel.y[i] - we.y[i]));
        ef = fmax(ef, fabs(tire.y[i] - 160000 * (road.y[i] - wheel.y[i])));
        bmax = fmax(bmax, body.y[i]);
    }
    CHECK(eb < 1e-10 && ew < 1e-10);     /* of 5 cm */
    CHECK(ef < 1e-6);                    /* of 2.6 kN */
    CHECK(bmax > 0.07 && bmax < 0.09);   /* the body overshoots the curb */
    CHECK_NEAR(lt_val(&road, 1), 0.05, 0);
    col_free(&road), col_free(&body), col_free(&wheel), col_free(&tire), col_free(&be), col_free(&we);
    rm_free(m);
}

/*---- errors ----*/

static void test_errors(void)
{
    const char *msg = lt_fails_file(FIX "err_position_step.json", NULL);
    CHECK_HAS(msg, FIX "err_position_step.json:8:5: error: block 'Cam' (blocks[1]): its input has no "
                   "known rate (time derivative)");
    CHECK_HAS(msg, "not a Step");
    msg = lt_fails_file(FIX "err_position_jump.json", NULL);
    CHECK_HAS(msg, FIX "err_position_jump.json:8:5: error: block 'Road' (blocks[1]) at t = 1 s: its "
                   "input jumps from 0 to 0.2: a position source cannot follow a jump");
    msg = lt_fails_file(FIX "err_position_mass.json", NULL);
    CHECK_HAS(msg, "'Road' fixes the speed of 'Body' directly");
    CHECK_HAS(msg, "put a damper or a spring between them");
    const char *r0[] = { "R=0", NULL };
    CHECK_HAS(lt_fails_file(FIX "clutch_engage.json", r0),
              FIX "clutch_engage.json:9:94: error: block 'Clutch' (blocks[1]): parameter 'R': must be "
                  "positive (it is 0)");
    const char *mu[] = { "mu_C=0.5", NULL };
    CHECK_HAS(lt_fails_file(FIX "clutch_engage.json", mu),
              FIX "clutch_engage.json:9:81: error: block 'Clutch' (blocks[1]): parameter 'mu_C': the "
                  "Coulomb coefficient 0.5 must not exceed the breakaway coefficient 0.4");
    const char *neg[] = { "mu_brk=-1", NULL };
    CHECK_HAS(lt_fails_file(FIX "brake_stop.json", neg), "parameter 'mu_brk'");
    msg = lt_fails_file(FIX "err_brake_fn.json", NULL);
    CHECK_HAS(msg, FIX "err_brake_fn.json:10:5: error: block 'Brake' (blocks[3]): the normal force fn "
                   "is inf; it must be finite");
}

int main(void)
{
    lt_init();
    test_brake_stop();
    test_clutch_engage();
    test_brake_breakaway();
    test_position_spring_mass();
    test_position_rotational();
    test_clutch_launch();
    test_quarter_car();
    test_errors();
    lt_cleanup();
    return MT_DONE();
}
