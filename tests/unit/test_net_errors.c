/* test_net_errors.c: a probe that reads a multiplier the network leaves
 * undetermined is an error (net.c with NetRed.lam_free): rigid meters in
 * parallel with each other, with a closed switch, a backlash of no free play
 * or a stuck friction, at compile time and at the run-time event that forms
 * the parallel paths.  And what must stay allowed: one meter, meters made
 * determinate by branch resistors, frictions sharing by their limits (with
 * sensors in series), redundant gears nobody reads.  Fixtures in
 * tests/fixtures/net.  Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"
#include "runmodel.h"

#define FIX "tests/fixtures/net/"

/* Run a model that must fail; returns its diagnostics (free them). */
static char *run_fail(const char *path)
{
    RmCapture cap;
    rm_capture_begin(&cap);
    Model *m = rm_run(path, NULL, NAN, &cap.d);
    rm_capture_end(&cap);
    CHECK(m == NULL);
    rm_free(m);
    return cap.buf ? cap.buf : strdup("");
}

/* Run a model that must succeed; NULL (after reporting) if it did not. */
static Model *run_ok(const char *path, const char *const *sets, RmCapture *cap)
{
    rm_capture_begin(cap);
    Model *m = rm_run(path, sets, NAN, &cap->d);
    const char *msg = rm_capture_end(cap);
    if (!m)
        fprintf(stderr, "%s: %s\n", path, msg);
    CHECK(m != NULL);
    return m;
}

static void test_parallel_ammeters(void)
{
    char *msg = run_fail(FIX "parallel_ammeters.json");
    CHECK_HAS(msg, FIX "parallel_ammeters.json: error: ");
    CHECK_HAS(msg, "'A1' and 'A2' are rigid paths in parallel: the current through each is undefined");
    CHECK_HAS(msg, "and 'A1' and 'A2' read it");
    CHECK_HAS(msg, "measure the total with one ammeter, or put a resistor in one branch");
    CHECK(strstr(msg, "'Load'") == NULL && strstr(msg, "'V1'") == NULL);
    CHECK(strstr(msg, " at t = ") == NULL);    /* the initial topology: at compile time */
    free(msg);
}

static void test_parallel_torque_sensors(void)
{
    char *msg = run_fail(FIX "parallel_torque_sensors.json");
    CHECK_HAS(msg, FIX "parallel_torque_sensors.json: error: ");
    CHECK_HAS(msg, "'T1' and 'T2' are rigid paths in parallel: the torque through each is undefined");
    CHECK_HAS(msg, "measure the total with one torque sensor, or put a spring or damper in one branch");
    CHECK(strstr(msg, "'Rotor'") == NULL);
    free(msg);
}

static void test_parallel_force_sensors(void)
{
    char *msg = run_fail(FIX "parallel_force_sensors.json");
    CHECK_HAS(msg, "'Front' and 'Rear' are rigid paths in parallel: the force through each is undefined");
    CHECK_HAS(msg, "measure the total with one force sensor");
    free(msg);
}

/* A backlash with b = 0 is a permanent joint that reads nothing: only the
 * sensor is named as the reader. */
static void test_sensor_backlash(void)
{
    char *msg = run_fail(FIX "sensor_backlash.json");
    CHECK_HAS(msg, "'Sensor' and 'Coupling' are rigid paths in parallel: the torque through each is undefined");
    CHECK_HAS(msg, "and 'Sensor' reads it;");
    free(msg);
}

/* The switch closes at 0.05 s: the error carries the time and the element. */
static void test_ammeter_switch_close(void)
{
    char *msg = run_fail(FIX "ammeter_switch_close.json");
    CHECK_HAS(msg, FIX "ammeter_switch_close.json: error: at t = 0.05 s, when 'Bypass' switched: "
                   "'A1' and 'Bypass' are rigid paths in parallel: the current through each is undefined");
    CHECK_HAS(msg, "and 'A1' reads it;");
    free(msg);
}

/* The friction sticks at the initial event: the sharing rule would give it
 * 0 and the sensor everything, but the network does not decide that. */
static void test_sensor_friction(void)
{
    char *msg = run_fail(FIX "sensor_friction.json");
    CHECK_HAS(msg, "at t = 0 s, when 'Clutch' switched: 'Sensor' and 'Clutch' are rigid paths in parallel: "
                   "the torque through each is undefined");
    CHECK_HAS(msg, "and 'Sensor' reads it;");
    free(msg);
}

/*---- what stays allowed ----*/

static void test_single_ammeter(void)
{
    RmCapture cap;
    Model *m = run_ok(FIX "single_ammeter.json", NULL, &cap);
    if (m)
        CHECK_REL(rm_final(m, "Scope", "i1"), 10.0 / 5.0, 1e-12);
    free(cap.buf);
    rm_free(m);
}

/* 10 V over 5 + 2||3 Ohm; the branches split 3:2. */
static void test_branch_resistors(void)
{
    RmCapture cap;
    Model *m = run_ok(FIX "ammeters_branch_resistors.json", NULL, &cap);
    if (m) {
        double total = 10.0 / (5.0 + 2.0 * 3.0 / 5.0);
        CHECK_REL(rm_final(m, "Scope", "i1"), total * 3.0 / 5.0, 1e-12);
        CHECK_REL(rm_final(m, "Scope", "i2"), total * 2.0 / 5.0, 1e-12);
    }
    free(cap.buf);
    rm_free(m);
}

/* Two stuck frictions on the vehicle share the load by their limits: the
 * tutorial's run 1 (Torque demand 1 N*m) holds the vehicle with 35.714 N at
 * the sensor (tolerance of the tutorial's issue, 0.5 %). */
static void test_friction_sharing(void)
{
    static const char *const sets[] = { "Torque demand.value=1", NULL };
    RmCapture cap;
    Model *m = run_ok("models/mechanical_domain_2.json", sets, &cap);
    if (m)
        CHECK_REL(rm_final(m, "Scope", "Force [N]"), 35.714, 0.005);
    free(cap.buf);
    rm_free(m);
}

/* Force sensors in series with two sharing frictions: determined through
 * them (50 : 200 of the 100 N/s ramp while both stick; the force from A on
 * the friction side to B on the body holds the body back: negative). */
static void test_friction_share_sensors(void)
{
    RmCapture cap;
    Model *m = run_ok(FIX "friction_share.json", NULL, &cap);
    if (m) {
        size_t n = 0;
        double *t = rm_col(m, "Scope", "time", &n), *f1 = rm_col(m, "Scope", "F1", &n);
        double *f2 = rm_col(m, "Scope", "F2", &n);
        CHECK(t && f1 && f2 && n > 2);
        /* both stuck until 250 N at 2.5 s: the traces as drawn (straight
         * lines between samples) */
        for (double tq = 0.2; t && f1 && f2 && n > 2 && tq < 2.45; tq += 0.1) {
            size_t i = 1;
            while (i + 1 < n && t[i] < tq)
                i++;
            double w = (tq - t[i - 1]) / (t[i] - t[i - 1]);
            CHECK_REL(f1[i - 1] + w * (f1[i] - f1[i - 1]), -100.0 * tq * 50.0 / 250.0, 1e-6);
            CHECK_REL(f2[i - 1] + w * (f2[i] - f2[i - 1]), -100.0 * tq * 200.0 / 250.0, 1e-6);
        }
        free(t);
        free(f1);
        free(f2);
    }
    free(cap.buf);
    rm_free(m);
}

/* Redundant gears that nobody reads: w1 = T t/(J1 + g^2 J2), w2 = g w1. */
static void test_parallel_gears(void)
{
    RmCapture cap;
    Model *m = run_ok(FIX "parallel_gears.json", NULL, &cap);
    if (m) {
        double w1 = 2.0 * 0.1 / (0.5 + 4.0 * 0.25);
        CHECK_REL(rm_final(m, "Scope", "w1"), w1, 1e-6);
        CHECK_REL(rm_final(m, "Scope", "w2"), 2.0 * w1, 1e-6);
    }
    free(cap.buf);
    rm_free(m);
}

int main(void)
{
    test_parallel_ammeters();
    test_parallel_torque_sensors();
    test_parallel_force_sensors();
    test_sensor_backlash();
    test_ammeter_switch_close();
    test_sensor_friction();
    test_single_ammeter();
    test_branch_resistors();
    test_friction_sharing();
    test_friction_share_sensors();
    test_parallel_gears();
    return MT_DONE();
}
