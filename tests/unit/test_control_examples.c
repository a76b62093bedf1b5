/* test_control_examples.c: the two extensions of the tutorial's conclusion,
 * checked against what they promise.
 *  - models/active_damping.json: the start-up oscillation of the motor speed
 *    has a damping ratio of at least 0.7 (0.32 without the controller),
 *    measured from the scope's traces by the logarithmic decrement; the final
 *    speed is the undamped model's within 0.1 %.
 *  - models/drive_cycle.json: over the EPA urban cycle the distance is the
 *    cycle's within 0.5 % (7.450 mi by the trapezoidal rule, computed here
 *    from models/udds.csv), the rms tracking error below 1 km/h, and the
 *    positive energy at the wheel within 2 % of the cycle's own kinematics,
 *    integral of max(0, (m a + F_road(v)) v) dt, computed here.
 *  - models/examples/minmax_pwm.json: the min-max zero-sequence injection
 *    that the drive's modulator uses, against its formula.
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"
#include "libtest.h"

/*---- active damping ----*/

/* Damping ratio of the start-up oscillation: x = motor speed - the vehicle's
 * speed seen at the motor (v g / R), i.e. the shaft's twist rate; from its
 * first extremum x1 and the next one of opposite sign x2 (half a period on),
 * delta = ln|x1/x2|, zeta = delta / sqrt(pi^2 + delta^2).  No opposite
 * extremum within the second means no overshoot: zeta >= 1 (returned as 1). */
static double startup_zeta(const Model *m, double *t1, double *t2)
{
    Col w = lt_col(m, "Scope", "Motor speed [rad/s]"), v = lt_col(m, "Scope", "Vehicle speed [mph]");
    double zeta = NAN, x1 = NAN;
    *t1 = *t2 = NAN;
    for (size_t i = 1; i + 1 < w.n && w.t[i] < 1; i++) {
        double x0 = w.y[i - 1] - v.y[i - 1] / 2.2 * 10 / 0.28, x = w.y[i] - v.y[i] / 2.2 * 10 / 0.28;
        double xn = w.y[i + 1] - v.y[i + 1] / 2.2 * 10 / 0.28;
        if ((x - x0) * (xn - x) >= 0)
            continue;              /* not an extremum */
        if (isnan(x1)) {
            x1 = x;
            *t1 = w.t[i];
        } else if (x * x1 < 0) {
            double d = log(fabs(x1 / x));
            zeta = d / sqrt(M_PI * M_PI + d * d);
            *t2 = w.t[i];
            break;
        }
    }
    if (!isnan(x1) && isnan(zeta))
        zeta = 1;
    col_free(&w);
    col_free(&v);
    return zeta;
}

static void test_active_damping(void)
{
    static const char *const undamped[] = { "K_ad=0", NULL };
    Model *m = lt_run_file("models/active_damping.json", NULL);
    Model *u = lt_run_file("models/active_damping.json", undamped);
    if (!m || !u) {
        rm_free(m);
        rm_free(u);
        return;
    }
    double t1, t2, z = startup_zeta(m, &t1, &t2), t1u, t2u, zu = startup_zeta(u, &t1u, &t2u);
    printf("active damping: zeta %.3f (undamped %.3f, half period %.4f s); final speed %.5f vs %.5f rad/s\n",
           z, zu, t2u - t1u, rm_final(m, "Scope", "Motor speed [rad/s]"), rm_final(u, "Scope", "Motor speed [rad/s]"));
    CHECK(z >= 0.7);
    CHECK(zu > 0.25 && zu < 0.4);           /* the measurement sees the tutorial's oscillation */
    CHECK_NEAR(t2u - t1u, 0.058, 0.005);    /* half of its 0.116 s period */
    CHECK_REL(rm_final(m, "Scope", "Motor speed [rad/s]"), rm_final(u, "Scope", "Motor speed [rad/s]"), 1e-3);
    CHECK_REL(rm_final(m, "Scope", "Vehicle speed [mph]"), rm_final(u, "Scope", "Vehicle speed [mph]"), 1e-3);
    /* the feedback acts only while the shaft twists: none at the end */
    CHECK_NEAR(rm_final(m, "Damping", "Motor torque [Nm]"), 100, 0.01);
    rm_free(m);
    rm_free(u);
}

/*---- drive cycle ----*/

/* The cycle from the CSV: times and speeds in m/s; returns the count. */
static int read_cycle(double *t, double *v, int max)
{
    FILE *f = fopen("models/udds.csv", "r");
    CHECK(f != NULL);
    if (!f)
        return 0;
    char line[256];
    int n = 0;
    while (fgets(line, sizeof line, f))
        if (line[0] != '#' && line[0] >= '0' && line[0] <= '9' && n < max &&
            sscanf(line, "%lf,%lf", &t[n], &v[n]) == 2) {
            v[n] *= 0.44704;
            n++;
        }
    fclose(f);
    return n;
}

static void test_drive_cycle(void)
{
    enum { MAXP = 2000 };
    static double t[MAXP], v[MAXP];
    int n = read_cycle(t, v, MAXP);
    CHECK(n == 1370);
    /* distance by the trapezoidal rule; positive wheel energy of the cycle's
     * own kinematics (v linear in each second, so a constant there), with
     * the model's road load: 0.01 m g rolling while moving, rho CdA v^2 / 2 */
    const double m = 1200, F_rr = 0.01 * m * 9.81, k_aero = 0.5 * 1.2 * 0.7;
    double dist = 0, energy = 0;
    for (int i = 0; i + 1 < n; i++) {
        double dt = t[i + 1] - t[i], a = (v[i + 1] - v[i]) / dt;
        dist += 0.5 * (v[i] + v[i + 1]) * dt;
        for (int j = 0; j < 100; j++) {     /* midpoint rule inside the second */
            double vv = v[i] + (v[i + 1] - v[i]) * (j + 0.5) / 100;
            double P = (m * a + (vv > 0 ? F_rr : 0) + k_aero * vv * vv) * vv;
            energy += P > 0 ? P * dt / 100 : 0;
        }
    }
    dist /= 1609.344;
    energy /= 3.6e6;
    CHECK_NEAR(dist, 7.450, 0.0005);        /* as the file's header says */

    Model *mdl = lt_run_file("models/drive_cycle.json", NULL);
    if (!mdl)
        return;
    double d_sim = rm_final(mdl, "Scope", "Distance [mi]"), e_sim = rm_final(mdl, "Scope", "Wheel energy [kWh]");
    double rms = rm_final(mdl, "Scope", "RMS tracking error [km/h]");
    /* the rms and the largest error again, from the recorded trace (trapezoidal) */
    Col e = lt_col(mdl, "Scope", "Tracking error [km/h]");
    double sq = 0, emax = 0;
    for (size_t i = 1; i < e.n; i++) {
        sq += 0.5 * (e.y[i] * e.y[i] + e.y[i - 1] * e.y[i - 1]) * (e.t[i] - e.t[i - 1]);
        emax = fmax(emax, fabs(e.y[i]));
    }
    double rms_trace = e.n ? sqrt(sq / (e.t[e.n - 1] - e.t[0])) : NAN;
    printf("drive cycle: distance %.4f mi (cycle %.4f), wheel energy %.4f kWh (kinematics %.4f), "
           "tracking error rms %.3f km/h (trace %.3f), max %.3f km/h\n", d_sim, dist, e_sim, energy, rms,
           rms_trace, emax);
    CHECK_REL(d_sim, dist, 0.005);
    CHECK(rms < 1);
    CHECK_REL(rms, rms_trace, 0.01);
    CHECK_REL(e_sim, energy, 0.02);
    CHECK(emax < 5);                        /* no runaway anywhere on the cycle */
    CHECK_NEAR(rm_final(mdl, "Scope", "Speed [km/h]:vehicle"), 0, 0.01);   /* stopped at the end */
    col_free(&e);
    rm_free(mdl);
}

/*---- min-max injection into the PWM (models/examples/minmax_pwm.json) ----*/

/* m_x = v_x - (max v + min v)/2 for v of amplitude 1.1: its peak is
 * 1.1 cos(30 deg) = 0.9526, inside the carrier's range. */
static void test_minmax_pwm(void)
{
    Model *m = lt_run_file("models/examples/minmax_pwm.json", NULL);
    if (!m)
        return;
    static const double ph[3] = { 0, -2 * M_PI / 3, 2 * M_PI / 3 };
    double e = 0, peak = 0;
    for (int x = 0; x < 3; x++) {
        char h[32];
        snprintf(h, sizeof h, "Modulation index:%c", 'a' + x);
        Col c = lt_col(m, "Scope", h);
        for (size_t i = 0; i < c.n; i++) {
            double w = 2 * M_PI * 50 * c.t[i], v[3], hi = -2, lo = 2;
            for (int k = 0; k < 3; k++) {
                v[k] = 1.1 * sin(w + ph[k]);
                hi = fmax(hi, v[k]);
                lo = fmin(lo, v[k]);
            }
            e = fmax(e, fabs(c.y[i] - (v[x] - 0.5 * (hi + lo))));
            peak = fmax(peak, fabs(c.y[i]));
        }
        col_free(&c);
    }
    CHECK_NEAR(e, 0, 1e-9);
    CHECK_NEAR(peak, 1.1 * sqrt(3) / 2, 1e-6);
    rm_free(m);
}

int main(void)
{
    lt_init();
    test_active_damping();
    test_drive_cycle();
    test_minmax_pwm();
    lt_cleanup();
    return MT_DONE();
}
