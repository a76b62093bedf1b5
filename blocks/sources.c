/* sources.c: signal sources without inputs: Constant, Step, Ramp, Sine, Clock,
 * PulseGenerator, TriangleGenerator, Sawtooth (SignalFromFile: fromfile.c).
 * Every source is vector-capable: its vector parameters broadcast against
 * each other (a scalar applies to every element) and set the output width.
 * Step and Ramp change their formula at a known time: they announce it with
 * next_event and compute their output from a mode flipped in `event`, so the
 * integrator never steps across the corner.
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <string.h>

/* Checks that vector parameters idx[0..n-1] broadcast (each has one element
 * or the same number as the others, none is empty); returns the common
 * width or -1 after an error naming the clashing parameters. */
static int bcast_params(BlockCtx *c, const int *idx, int n, const char *const *names)
{
    int w = 1, wi = -1;
    for (int k = 0; k < n; k++) {
        int m;
        blk_pv(c, idx[k], &m);
        if (m == 0)
            return blk_perror(c, idx[k], "must not be empty");
        if (m == 1)
            continue;
        if (w != 1 && m != w)
            return blk_perror(c, idx[k], "has %d elements but '%s' has %d; vector parameters "
                              "must have one element or the same number", m, names[wi], w);
        w = m;
        wi = k;
    }
    return w;
}

static const PortSpec out1[] = { { "1", 0 } };

/*---- Constant: y = value ----*/

enum { CONST_VALUE, CONST_NP };
static const ParamSpec const_par[] = {
    { .name = "value", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output value; a vector gives a vector signal" },
};
_Static_assert(COUNT(const_par) == CONST_NP, "Constant parameter table");

static int const_ports(BlockCtx *c)
{
    int n;
    blk_pv(c, CONST_VALUE, &n);
    return n > 0 ? 0 : blk_perror(c, CONST_VALUE, "must not be empty");
}

static void const_widths(BlockCtx *c)
{
    int n;
    blk_pv(c, CONST_VALUE, &n);
    blk_set_out_width(c, 0, n);
}

static void const_output(BlockCtx *c)
{
    int n;
    const double *v = blk_pv(c, CONST_VALUE, &n);
    memcpy(blk_out(c, 0), v, (size_t)n * sizeof *v);
}

/* Every piecewise-constant source: the output does not move between events. */
static int zero_rate(BlockCtx *c)
{
    double *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        r[i] = 0;
    return 0;
}

static const BlockType constant = {
    .name = "Constant", .family = "sources", .help = "constant signal (scalar or vector)",
    .conventions = "no unit of its own: value is in the unit of the input it drives (N*m for TorqueSource.T)",
    .out = out1, .n_out = 1, .params = const_par, .n_params = CONST_NP,
    .ports = const_ports, .widths = const_widths, .output = const_output, .rate = zero_rate,
    .flags = BT_PURE,
};

/*---- Step: y = before for t < time, after from t = time on ----*/

enum { STEP_TIME, STEP_BEFORE, STEP_AFTER, STEP_NP };
static const ParamSpec step_par[] = {
    { .name = "time", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "s", .help = "step time; the output is 'after' from this instant on" },
    { .name = "before", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output before the step (scalar or vector)" },
    { .name = "after", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output after the step (scalar or vector)" },
};
_Static_assert(COUNT(step_par) == STEP_NP, "Step parameter table");

static const int step_vec[] = { STEP_BEFORE, STEP_AFTER };
static const char *const step_vec_names[] = { "before", "after" };

static int step_ports(BlockCtx *c)
{
    return bcast_params(c, step_vec, 2, step_vec_names) < 0 ? -1 : 0;
}

static void step_widths(BlockCtx *c)
{
    int nb, na;
    blk_pv(c, STEP_BEFORE, &nb);
    blk_pv(c, STEP_AFTER, &na);
    blk_set_out_width(c, 0, nb > na ? nb : na);
}

/* mode[0]: 1 once the step has happened (set by the event at the start and
 * at the step time). */
static int step_setup(BlockCtx *c)
{
    blk_set_nmode(c, 1);
    return 0;
}

static void step_output(BlockCtx *c)
{
    int n;
    const double *v = blk_pv(c, blk_mode(c)[0] ? STEP_AFTER : STEP_BEFORE, &n);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = el(v, n, i);
}

static int step_event(BlockCtx *c)
{
    int on = reached(blk_t(c), blk_p(c, STEP_TIME));
    int *m = blk_mode(c);
    if (m[0] == on)
        return 0;
    m[0] = on;
    return 1;
}

static double step_next(BlockCtx *c)
{
    double ts = blk_p(c, STEP_TIME);
    return !blk_mode(c)[0] && !reached(blk_t(c), ts) ? ts : INFINITY;
}

/* No .rate: the output jumps, and a network source that needs the rate of
 * its input (a speed source on an inertia) must not meet an impulse. */
static const BlockType step = {
    .name = "Step", .family = "sources", .help = "step from 'before' to 'after' at 'time'",
    .conventions = "the output is 'after' from t = time on, that instant included, and 'before' until then",
    .out = out1, .n_out = 1, .params = step_par, .n_params = STEP_NP,
    .ports = step_ports, .widths = step_widths, .setup = step_setup,
    .output = step_output, .event = step_event, .next_event = step_next,
};

/*---- Ramp: y = x0 + slope * max(0, t - start) ----*/

/* mode[0]: 1 once the ramp has started (the corner is an event). */
enum { RAMP_SLOPE, RAMP_START, RAMP_X0, RAMP_NP };
static const ParamSpec ramp_par[] = {
    { .name = "slope", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "1/s", .help = "rate of rise after the start time (scalar or vector)" },
    { .name = "start", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "s", .help = "time at which the ramp starts rising" },
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output before the start time (scalar or vector)" },
};
_Static_assert(COUNT(ramp_par) == RAMP_NP, "Ramp parameter table");

static const int ramp_vec[] = { RAMP_SLOPE, RAMP_X0 };
static const char *const ramp_vec_names[] = { "slope", "x0" };

static int ramp_ports(BlockCtx *c)
{
    return bcast_params(c, ramp_vec, 2, ramp_vec_names) < 0 ? -1 : 0;
}

static void ramp_widths(BlockCtx *c)
{
    int ns, nx;
    blk_pv(c, RAMP_SLOPE, &ns);
    blk_pv(c, RAMP_X0, &nx);
    blk_set_out_width(c, 0, ns > nx ? ns : nx);
}

static void ramp_output(BlockCtx *c)
{
    int ns, nx;
    const double *s = blk_pv(c, RAMP_SLOPE, &ns), *x0 = blk_pv(c, RAMP_X0, &nx);
    double dt = blk_mode(c)[0] ? blk_t(c) - blk_p(c, RAMP_START) : 0;
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = el(x0, nx, i) + el(s, ns, i) * dt;
}

static int ramp_event(BlockCtx *c)
{
    int on = reached(blk_t(c), blk_p(c, RAMP_START));
    int *m = blk_mode(c);
    if (m[0] == on)
        return 0;
    m[0] = on;
    return 1;
}

static double ramp_next(BlockCtx *c)
{
    double ts = blk_p(c, RAMP_START);
    return !blk_mode(c)[0] && !reached(blk_t(c), ts) ? ts : INFINITY;
}

static int ramp_rate(BlockCtx *c)
{
    int ns;
    const double *s = blk_pv(c, RAMP_SLOPE, &ns);
    int on = blk_mode(c)[0];
    double *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        r[i] = on ? el(s, ns, i) : 0;
    return 0;
}

static const BlockType ramp = {
    .name = "Ramp", .family = "sources", .help = "ramp of 'slope' starting at 'start' from 'x0'",
    .conventions = "slope is in output units per second: x0 + slope (t - start) from t = start on, x0 before",
    .out = out1, .n_out = 1, .params = ramp_par, .n_params = RAMP_NP,
    .ports = ramp_ports, .widths = ramp_widths, .setup = step_setup,
    .output = ramp_output, .event = ramp_event, .next_event = ramp_next, .rate = ramp_rate,
};

/*---- Sine: y = amplitude * sin(frequency * t + phase) + bias ----*/

enum { SINE_AMPLITUDE, SINE_FREQUENCY, SINE_PHASE, SINE_BIAS, SINE_NP };
static const ParamSpec sine_par[] = {
    { .name = "amplitude", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "peak value of the sine (scalar or vector)" },
    { .name = "frequency", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "rad/s", .help = "angular frequency in rad/s, as in PLECS (2*pi*f for f in Hz)" },
    { .name = "phase", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "rad", .help = "phase at t = 0" },
    { .name = "bias", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "offset added to the sine" },
};
_Static_assert(COUNT(sine_par) == SINE_NP, "Sine parameter table");

static const int sine_vec[] = { SINE_AMPLITUDE, SINE_FREQUENCY, SINE_PHASE, SINE_BIAS };
static const char *const sine_vec_names[] = { "amplitude", "frequency", "phase", "bias" };

static int sine_ports(BlockCtx *c)
{
    return bcast_params(c, sine_vec, SINE_NP, sine_vec_names) < 0 ? -1 : 0;
}

static void sine_widths(BlockCtx *c)
{
    int w = 1;
    for (int k = 0; k < SINE_NP; k++) {
        int n;
        blk_pv(c, sine_vec[k], &n);
        if (n > w)
            w = n;
    }
    blk_set_out_width(c, 0, w);
}

typedef struct { const double *a, *f, *p, *b; int na, nf, np, nb; } SineP;

static SineP sine_params(const BlockCtx *c)
{
    SineP s;
    s.a = blk_pv(c, SINE_AMPLITUDE, &s.na);
    s.f = blk_pv(c, SINE_FREQUENCY, &s.nf);
    s.p = blk_pv(c, SINE_PHASE, &s.np);
    s.b = blk_pv(c, SINE_BIAS, &s.nb);
    return s;
}

static void sine_output(BlockCtx *c)
{
    SineP s = sine_params(c);
    double t = blk_t(c), *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = el(s.a, s.na, i) * sin(el(s.f, s.nf, i) * t + el(s.p, s.np, i)) + el(s.b, s.nb, i);
}

static int sine_rate(BlockCtx *c)
{
    SineP s = sine_params(c);
    double t = blk_t(c), *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        double f = el(s.f, s.nf, i);
        r[i] = el(s.a, s.na, i) * f * cos(f * t + el(s.p, s.np, i));
    }
    return 0;
}

static const BlockType sine = {
    .name = "Sine", .family = "sources",
    .help = "sine wave amplitude*sin(frequency*t + phase) + bias, frequency in rad/s",
    .conventions = "frequency is angular, in rad/s as in PLECS: for 50 Hz write 2*pi*50\n"
                   "a sine of t, the simulation time: phase (rad) is its angle at t = 0; pi/2 gives a cosine",
    .out = out1, .n_out = 1, .params = sine_par, .n_params = SINE_NP,
    .ports = sine_ports, .widths = sine_widths, .output = sine_output, .rate = sine_rate,
};

/*---- Clock: y = t ----*/

static const PortSpec clock_out[] = { { "1", 1 } };

static void clock_output(BlockCtx *c) { blk_out(c, 0)[0] = blk_t(c); }

static int clock_rate(BlockCtx *c)
{
    blk_out_rate(c, 0)[0] = 1;
    return 0;
}

static const BlockType clock_blk = {
    .name = "Clock", .family = "sources", .help = "simulation time t",
    .conventions = "output t in s: the simulation time itself, which starts at the model's start, not at 0",
    .out = clock_out, .n_out = 1, .output = clock_output, .rate = clock_rate,
};

/*---- periodic waves: PulseGenerator, TriangleGenerator, Sawtooth ----*/

/* Period k runs from t_k = delay + k P (computed by one multiplication, so
 * that the instants do not drift) and has two segments split at t_k + split.
 * d[0] = k and mode[0] = segment, moved only by `event` at the instants that
 * next_event announces; the output is computed from them, so it takes its
 * new piece exactly there.  d[1] = 1 once located. */
typedef struct { double P, delay, split; } Wave;

static double wave_tk(const Wave *w, double k) { return w->delay + k * w->P; }

static int wave_event(BlockCtx *c, const Wave *w)
{
    double t = blk_t(c), *d = blk_d(c), k = d[1] ? d[0] : floor((t - w->delay) / w->P);
    while (reached(t, wave_tk(w, k + 1)))
        k++;
    while (!reached(t, wave_tk(w, k)))
        k--;
    int seg = reached(t, wave_tk(w, k) + w->split), changed = k != d[0] || !d[1];
    d[0] = k;
    d[1] = 1;
    return set_mode(blk_mode(c), seg) | changed;
}

/* The next instant the piece changes: the split (when inside the period)
 * or the next period. */
static double wave_next(BlockCtx *c, const Wave *w)
{
    const double *d = blk_d(c);
    if (!d[1])
        return INFINITY;
    double ts = wave_tk(w, d[0]) + w->split;
    return !blk_mode(c)[0] && w->split > 0 && w->split < w->P ? ts : wave_tk(w, d[0] + 1);
}

static int wave_setup(BlockCtx *c)
{
    blk_set_nd(c, 2);
    blk_set_nmode(c, 1);
    return 0;
}

/* Time since the start of the current period. */
static double wave_phase(BlockCtx *c, const Wave *w) { return blk_t(c) - wave_tk(w, blk_d(c)[0]); }

static int positive_param(BlockCtx *c, int idx)
{
    double v = blk_p(c, idx);
    return v > 0 && isfinite(v) ? 0 : blk_perror(c, idx, "must be positive and finite (got %g)", v);
}

static const PortSpec out1s[] = { { "1", 1 } };

/* PulseGenerator: low before `delay`, then high for duty P at the start of
 * every period P. */
enum { PULSE_HIGH, PULSE_LOW, PULSE_PERIOD, PULSE_DUTY, PULSE_DELAY, PULSE_NP };
static const ParamSpec pulse_par[] = {
    { .name = "high", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output during the pulse" },
    { .name = "low", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "output between pulses and before the delay" },
    { .name = "period", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "time from one pulse start to the next" },
    { .name = "duty", .kind = PK_EXPR, .deflt = "0.5", .shape = PS_SCALAR, .lo = 0, .hi = 1,
      .unit = "", .help = "fraction of the period the output is high" },
    { .name = "delay", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = 0, .hi = NAN,
      .unit = "s", .help = "start of the first pulse" },
};
_Static_assert(COUNT(pulse_par) == PULSE_NP, "PulseGenerator parameter table");

static Wave pulse_wave(const BlockCtx *c)
{
    Wave w = { blk_p(c, PULSE_PERIOD), blk_p(c, PULSE_DELAY), 0 };
    w.split = blk_p(c, PULSE_DUTY) * w.P;
    return w;
}

static int pulse_ports(BlockCtx *c) { return positive_param(c, PULSE_PERIOD); }

static int pulse_event(BlockCtx *c)
{
    Wave w = pulse_wave(c);
    return wave_event(c, &w);
}

static int pulse_high(BlockCtx *c)
{
    double duty = blk_p(c, PULSE_DUTY);
    return blk_d(c)[1] && blk_d(c)[0] >= 0 && (duty >= 1 || (duty > 0 && !blk_mode(c)[0]));
}

static void pulse_output(BlockCtx *c)
{
    blk_out(c, 0)[0] = blk_p(c, pulse_high(c) ? PULSE_HIGH : PULSE_LOW);
}

/* A duty of 0 or 1 is constant after the delay: nothing more to announce. */
static double pulse_next(BlockCtx *c)
{
    Wave w = pulse_wave(c);
    double duty = blk_p(c, PULSE_DUTY), t = blk_t(c);
    if (duty <= 0 || duty >= 1)
        return !reached(t, w.delay) && duty > 0 ? w.delay : INFINITY;
    if (blk_d(c)[1] && blk_d(c)[0] < 0)     /* before the first pulse */
        return w.delay;
    return wave_next(c, &w);
}

static const BlockType pulse = {
    .name = "PulseGenerator", .family = "sources",
    .help = "rectangular pulses: 'high' for duty*period from delay + k*period, else 'low'",
    .conventions = "period and delay in s (not a frequency); duty is a fraction of the period, not a "
                   "percentage\n"
                   "each period begins high: from delay + k period for duty period, then low",
    .out = out1s, .n_out = 1, .params = pulse_par, .n_params = PULSE_NP,
    .ports = pulse_ports, .setup = wave_setup, .output = pulse_output, .event = pulse_event,
    .next_event = pulse_next,
};

/* TriangleGenerator and Sawtooth: from min at t_k up to max at t_k + split,
 * back down to min at t_(k+1) (the sawtooth's split is the whole period:
 * it jumps back). */
enum { TRI_MIN, TRI_MAX, TRI_FREQ, TRI_DELAY, TRI_DUTY, TRI_NP };
#define WAVE_COMMON_PAR(lo_def) \
    { .name = "min", .kind = PK_EXPR, .deflt = lo_def, .shape = PS_SCALAR, .lo = NAN, .hi = NAN, \
      .unit = "", .help = "lowest value, at delay + k/frequency" }, \
    { .name = "max", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = NAN, .hi = NAN, \
      .unit = "", .help = "highest value" }, \
    { .name = "frequency", .kind = PK_EXPR, .deflt = "1", .shape = PS_SCALAR, .lo = 0, .hi = NAN, \
      .unit = "Hz", .help = "periods per second" }, \
    { .name = "delay", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = 0, .hi = NAN, \
      .unit = "s", .help = "time of a minimum (the wave is periodic before it too)" }
static const ParamSpec tri_par[] = {
    WAVE_COMMON_PAR("-1"),
    { .name = "duty", .kind = PK_EXPR, .deflt = "0.5", .shape = PS_SCALAR, .lo = 0, .hi = 1,
      .unit = "", .help = "fraction of the period spent rising, strictly between 0 and 1 "
      "(for a ramp that jumps back, use Sawtooth)" },
};
static const ParamSpec saw_par[] = { WAVE_COMMON_PAR("0") };
_Static_assert(COUNT(tri_par) == TRI_NP && COUNT(saw_par) == TRI_DUTY, "wave parameter tables");

static Wave tri_wave(const BlockCtx *c, int saw)
{
    Wave w = { 1 / blk_p(c, TRI_FREQ), blk_p(c, TRI_DELAY), 0 };
    w.split = saw ? w.P : blk_p(c, TRI_DUTY) * w.P;
    return w;
}

static int tri_check(BlockCtx *c, int saw)
{
    if (positive_param(c, TRI_FREQ) < 0)
        return -1;
    if (!(blk_p(c, TRI_MIN) < blk_p(c, TRI_MAX)))
        return blk_perror(c, TRI_MAX, "%g must be above 'min' (%g)", blk_p(c, TRI_MAX), blk_p(c, TRI_MIN));
    double duty = saw ? 0.5 : blk_p(c, TRI_DUTY);
    if (!(duty > 0 && duty < 1))
        return blk_perror(c, TRI_DUTY, "%g must lie strictly between 0 and 1 (for a ramp that "
                          "jumps back, use Sawtooth)", duty);
    return 0;
}

/* Value and slope at the current time from the located piece. */
static double tri_value(BlockCtx *c, int saw, double *slope)
{
    Wave w = tri_wave(c, saw);
    double lo = blk_p(c, TRI_MIN), span = blk_p(c, TRI_MAX) - lo, ph = wave_phase(c, &w);
    if (!blk_mode(c)[0]) {
        *slope = span / w.split;
        return lo + *slope * ph;
    }
    *slope = -span / (w.P - w.split);
    return lo + span + *slope * (ph - w.split);
}

#define TRI_CALLBACKS(pre, saw)                                                                  \
    static int pre##_ports(BlockCtx *c) { return tri_check(c, saw); }                            \
    static void pre##_output(BlockCtx *c)                                                        \
    {                                                                                            \
        double s;                                                                                \
        blk_out(c, 0)[0] = tri_value(c, saw, &s);                                                \
    }                                                                                            \
    static int pre##_event(BlockCtx *c)                                                          \
    {                                                                                            \
        Wave w = tri_wave(c, saw);                                                               \
        return wave_event(c, &w);                                                                \
    }                                                                                            \
    static double pre##_next(BlockCtx *c)                                                        \
    {                                                                                            \
        Wave w = tri_wave(c, saw);                                                               \
        return wave_next(c, &w);                                                                 \
    }
TRI_CALLBACKS(tri, 0)
TRI_CALLBACKS(saw, 1)

/* The triangle is continuous: its slope is its rate (the sawtooth jumps). */
static int tri_rate(BlockCtx *c)
{
    tri_value(c, 0, blk_out_rate(c, 0));
    return 0;
}

static const BlockType triangle = {
    .name = "TriangleGenerator", .family = "sources",
    .help = "triangle wave between min and max, rising for duty/frequency from each minimum",
    .conventions = "frequency in Hz, periods per second (Sine's is in rad/s)\n"
                   "minima at delay + k/frequency (s); duty is the rising fraction of each period",
    .out = out1s, .n_out = 1, .params = tri_par, .n_params = TRI_NP,
    .ports = tri_ports, .setup = wave_setup, .output = tri_output, .event = tri_event,
    .next_event = tri_next, .rate = tri_rate,
};

static const BlockType sawtooth = {
    .name = "Sawtooth", .family = "sources",
    .help = "ramp from min to max over each period 1/frequency, then back to min at once",
    .conventions = "frequency in Hz, periods per second (Sine's is in rad/s)\n"
                   "min at delay + k/frequency (s), rising to max, where it jumps back at the end of "
                   "each period",
    .out = out1s, .n_out = 1, .params = saw_par, .n_params = TRI_DUTY,
    .ports = saw_ports, .setup = wave_setup, .output = saw_output, .event = saw_event,
    .next_event = saw_next,
};

const BlockType *const sources_blocks[] = {
    &constant, &step, &ramp, &sine, &clock_blk, &pulse, &triangle, &sawtooth, NULL,
};
