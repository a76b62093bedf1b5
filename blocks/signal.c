/* signal.c: continuous signal blocks: Gain, Sum, Product, Mux, Demux,
 * Saturation, MathFunction, RelationalOperator, Switch, Integrator,
 * TransferFunction, Scope.
 *
 * Element-wise blocks take inputs and vector parameters of one common width;
 * scalars broadcast.  Blocks with corners or jumps (Saturation, abs/sign,
 * RelationalOperator, Switch, a limited Integrator) latch their state in
 * modes: `output` computes from the modes only, the zero-crossing functions
 * are continuous so the integrator locates each corner, and `event` decides
 * the modes from the values at the event instant.  A value that sits exactly
 * on its threshold at an event needs care, since the root finder never
 * reports a root at the start of a segment: the input's rate, when known,
 * says which side the next interval lies on; otherwise the crossing is marked
 * tied (see side()).
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/*==== helpers ====*/

/* Element-wise width inference over inputs 0..n_in-1 and the vector
 * parameters pidx[0..np-1].  The engine copies an input's width once and
 * counts only outputs that become known, so the output is set once, when it
 * is final: an operand wider than 1 fixes it (any other width would be an
 * error reported by setup); otherwise all inputs must be known. */
static void ew_widths_n(BlockCtx *c, int n_in, const int *pidx, int np)
{
    int w = 0, all = 1;
    if (blk_out_width(c, 0) > 0)
        return;
    for (int k = 0; k < n_in; k++) {
        int wk = blk_in_width(c, k);
        all &= wk > 0;
        w = wk > w ? wk : w;
    }
    for (int k = 0; k < np; k++) {
        int n;
        blk_pv(c, pidx[k], &n);
        w = n > w ? n : w;
    }
    if (w > 1 || (all && w == 1))
        blk_set_out_width(c, 0, w);
}

/* The common width of inputs 0..n_in-1 and the vector parameters
 * pidx[0..np-1] (named pname[]): every operand has width 1 or w.  Returns w,
 * or -1 after an error naming the two clashing sizes. */
static int ew_check(BlockCtx *c, int n_in, const int *pidx, const char *const *pname, int np)
{
    int w = 1;
    char ref[96] = "";
    for (int k = 0; k < n_in + np; k++) {
        int n;
        char what[96];
        if (k < n_in) {
            if ((n = in_width(c, k)) < 0)
                return -1;
            snprintf(what, sizeof what, "input %d has width %d", k + 1, n);
        } else {
            blk_pv(c, pidx[k - n_in], &n);
            if (n == 0)
                return blk_perror(c, pidx[k - n_in], "must not be empty");
            snprintf(what, sizeof what, "'%s' has %d elements", pname[k - n_in], n);
        }
        if (n == 1)
            continue;
        if (w == 1) {
            w = n;
            memcpy(ref, what, sizeof ref);
        } else if (n != w) {
            const char *hint = "element-wise operands must have the same width or be scalars";
            if (k >= n_in)   /* the message already names the parameter */
                return blk_perror(c, pidx[k - n_in], "has %d elements but %s; %s", n, ref, hint);
            return blk_error(c, "%s but %s; %s", what, ref, hint);
        }
    }
    return w;
}

/* Setup of a stateless element-wise block: its operands' widths agree. */
static int ew_setup(BlockCtx *c, int n_in, const int *pidx, const char *const *pname, int np)
{
    return ew_check(c, n_in, pidx, pname, np) < 0 ? -1 : 0;
}

static const PortSpec port1[] = { { "1", 0 } };
static const PortSpec ports2[] = { { "1", 0 }, { "2", 0 } };
static const PortSpec ports3[] = { { "1", 0 }, { "2", 0 }, { "3", 0 } };

/*==== Gain: y = K .* u ====*/

enum { GAIN_K, GAIN_NP };
static const ParamSpec gain_par[] = {
    { .name = "K", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "gain, element-wise: a scalar or one element per input element" },
};
_Static_assert(COUNT(gain_par) == GAIN_NP, "Gain parameter table");
static const int gain_vec[] = { GAIN_K };
static const char *const gain_vec_name[] = { "K" };

static void gain_widths(BlockCtx *c) { ew_widths_n(c, 1, gain_vec, 1); }
static int gain_setup(BlockCtx *c) { return ew_setup(c, 1, gain_vec, gain_vec_name, 1); }

static void gain_output(BlockCtx *c)
{
    int nk, wu = blk_in_width(c, 0);
    const double *k = blk_pv(c, GAIN_K, &nk), *u = blk_in(c, 0);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = el(k, nk, i) * el(u, wu, i);
}

static int gain_rate(BlockCtx *c)
{
    int nk, wu = blk_in_width(c, 0);
    const double *k = blk_pv(c, GAIN_K, &nk), *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    double *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        r[i] = el(k, nk, i) * el(du, wu, i);
    return 0;
}

static const BlockType bt_gain = {
    .name = "Gain", .family = "signal", .help = "y = K .* u (element-wise gain)",
    .conventions = "element-wise: K times each element, never a matrix product (StateSpace with D = K is "
                   "one)",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = gain_par, .n_params = GAIN_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .widths = gain_widths, .setup = gain_setup, .output = gain_output, .rate = gain_rate,
};

/*==== Sum and Product: operator strings ====*/

/* Operators in a string such as "+-|+" (pos '+', neg '-'), '|' and blanks
 * being spacers, or a plain count "3" meaning three pos operators.  Returns
 * the count, or -1 with *bad set to the offending offset. */
static int ops_count(const char *s, char pos, char neg, int *bad)
{
    const char *p = s;
    while (*p == ' ')
        p++;
    if (*p >= '0' && *p <= '9') {
        char *end;
        long n = strtol(p, &end, 10);
        while (*end == ' ')
            end++;
        if (*end) {
            *bad = (int)(end - s);
            return -1;
        }
        return n > 100000 ? 100000 : (int)n;
    }
    int n = 0;
    for (p = s; *p; p++) {
        if (*p == pos || *p == neg)
            n++;
        else if (*p != '|' && *p != ' ') {
            *bad = (int)(p - s);
            return -1;
        }
    }
    return n;
}

/* +1 or -1: the operator of input k (a count string gives +1 throughout). */
static int op_sign(const char *s, char pos, char neg, int k)
{
    for (; *s; s++)
        if ((*s == pos || *s == neg) && k-- == 0)
            return *s == neg ? -1 : 1;
    return 1;
}

static int ops_ports(BlockCtx *c, int idx, char pos, char neg)
{
    const char *s = blk_ps(c, idx);
    int bad = 0, n = ops_count(s, pos, neg, &bad);
    if (n < 0)
        return blk_perror(c, idx, "unexpected '%c' at position %d of \"%s\"; use '%c', '%c' and "
                          "'|' spacers, or a number of inputs", s[bad], bad + 1, s, pos, neg);
    if (n == 0)
        return blk_perror(c, idx, "\"%s\" has no operators; write one '%c' or '%c' per input",
                          s, pos, neg);
    if (n > 1000)
        return n < 100000 ? blk_perror(c, idx, "%d inputs is too many (at most 1000)", n)
                          : blk_perror(c, idx, "\"%.24s\" asks for far too many inputs (at most 1000)", s);
    blk_set_n_in(c, n);
    return 0;
}

/* One input: a reduction over its elements, so the output is a scalar. */
static void ops_widths(BlockCtx *c)
{
    if (blk_n_in(c) == 1)
        blk_set_out_width(c, 0, 1);
    else
        ew_widths_n(c, blk_n_in(c), NULL, 0);
}

static int ops_setup(BlockCtx *c) { return ew_setup(c, blk_n_in(c), NULL, NULL, 0); }

enum { SUM_SIGNS, SUM_NP };
static const ParamSpec sum_par[] = {
    { .name = "signs", .kind = PK_STRING, .deflt = "++", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "one '+' or '-' per input, '|' spacers ignored (\"+-\"), or a number "
      "of inputs; a single input is summed over its elements" },
};
_Static_assert(COUNT(sum_par) == SUM_NP, "Sum parameter table");

static int sum_ports(BlockCtx *c) { return ops_ports(c, SUM_SIGNS, '+', '-'); }

static void sum_output(BlockCtx *c)
{
    const char *s = blk_ps(c, SUM_SIGNS);
    int n = blk_n_in(c), w = blk_out_width(c, 0);
    double *y = blk_out(c, 0);
    if (n == 1) {
        const double *u = blk_in(c, 0);
        double acc = 0;
        for (int i = 0, wu = blk_in_width(c, 0); i < wu; i++)
            acc += u[i];
        y[0] = op_sign(s, '+', '-', 0) * acc;
        return;
    }
    for (int i = 0; i < w; i++)
        y[i] = 0;
    for (int k = 0; k < n; k++) {
        const double *u = blk_in(c, k);
        int sg = op_sign(s, '+', '-', k), wk = blk_in_width(c, k);
        for (int i = 0; i < w; i++)
            y[i] += sg * el(u, wk, i);
    }
}

static int sum_rate(BlockCtx *c)
{
    const char *s = blk_ps(c, SUM_SIGNS);
    int n = blk_n_in(c), w = blk_out_width(c, 0);
    double *r = blk_out_rate(c, 0);
    for (int k = 0; k < n; k++)
        if (!blk_in_rate(c, k))
            return -1;
    if (n == 1) {
        const double *du = blk_in_rate(c, 0);
        double acc = 0;
        for (int i = 0, wu = blk_in_width(c, 0); i < wu; i++)
            acc += du[i];
        r[0] = op_sign(s, '+', '-', 0) * acc;
        return 0;
    }
    for (int i = 0; i < w; i++)
        r[i] = 0;
    for (int k = 0; k < n; k++) {
        const double *du = blk_in_rate(c, k);
        int sg = op_sign(s, '+', '-', k), wk = blk_in_width(c, k);
        for (int i = 0; i < w; i++)
            r[i] += sg * el(du, wk, i);
    }
    return 0;
}

static const BlockType bt_sum = {
    .name = "Sum", .family = "signal",
    .help = "element-wise sum with signs (\"+-\"); one input: sum of its elements",
    .conventions = "signs apply to the inputs in order: \"+-\" is input 1 minus input 2",
    .in = ports2, .n_in = 2, .out = port1, .n_out = 1,
    .params = sum_par, .n_params = SUM_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = sum_ports, .widths = ops_widths, .setup = ops_setup,
    .output = sum_output, .rate = sum_rate,
};

enum { PROD_OPS, PROD_NP };
static const ParamSpec prod_par[] = {
    { .name = "ops", .kind = PK_STRING, .deflt = "**", .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "one '*' (multiply) or '/' (divide) per input (\"**/\"), or a number "
      "of inputs; a single input gives the product of its elements (or its reciprocal)" },
};
_Static_assert(COUNT(prod_par) == PROD_NP, "Product parameter table");

static int prod_ports(BlockCtx *c) { return ops_ports(c, PROD_OPS, '*', '/'); }

static void prod_output(BlockCtx *c)
{
    const char *s = blk_ps(c, PROD_OPS);
    int n = blk_n_in(c), w = blk_out_width(c, 0);
    double *y = blk_out(c, 0);
    if (n == 1) {
        const double *u = blk_in(c, 0);
        double p = 1;
        for (int i = 0, wu = blk_in_width(c, 0); i < wu; i++)
            p *= u[i];
        y[0] = op_sign(s, '*', '/', 0) > 0 ? p : 1 / p;
        return;
    }
    for (int i = 0; i < w; i++)
        y[i] = 1;
    for (int k = 0; k < n; k++) {
        const double *u = blk_in(c, k);
        int mul = op_sign(s, '*', '/', k) > 0, wk = blk_in_width(c, k);
        for (int i = 0; i < w; i++)
            y[i] = mul ? y[i] * el(u, wk, i) : y[i] / el(u, wk, i);
    }
}

/* Product rule without dividing by the factors (a factor may be zero):
 * d(prod f_k) = sum_k f_k' prod_{j != k} f_j, with f = u or 1/u. */
static int prod_rate(BlockCtx *c)
{
    const char *s = blk_ps(c, PROD_OPS);
    int n = blk_n_in(c), w = blk_out_width(c, 0);
    double *r = blk_out_rate(c, 0);
    for (int k = 0; k < n; k++)
        if (!blk_in_rate(c, k))
            return -1;
    if (n == 1) {
        const double *u = blk_in(c, 0), *du = blk_in_rate(c, 0);
        int wu = blk_in_width(c, 0);
        double p = 1, dp = 0;
        for (int i = 0; i < wu; i++) {
            dp = dp * u[i] + p * du[i];
            p *= u[i];
        }
        r[0] = op_sign(s, '*', '/', 0) > 0 ? dp : -dp / (p * p);
        return 0;
    }
    for (int i = 0; i < w; i++) {
        double p = 1, dp = 0;
        for (int k = 0; k < n; k++) {
            int wk = blk_in_width(c, k);
            double u = el(blk_in(c, k), wk, i), du = el(blk_in_rate(c, k), wk, i);
            double f = u, df = du;
            if (op_sign(s, '*', '/', k) < 0) {
                f = 1 / u;
                df = -du / (u * u);
            }
            dp = dp * f + p * df;
            p *= f;
        }
        r[i] = dp;
    }
    return 0;
}

static const BlockType bt_product = {
    .name = "Product", .family = "signal",
    .help = "element-wise product and quotient (\"**/\"); one input: product of its elements",
    .conventions = "ops apply to the inputs in order: \"*/\" is input 1 divided by input 2",
    .in = ports2, .n_in = 2, .out = port1, .n_out = 1,
    .params = prod_par, .n_params = PROD_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = prod_ports, .widths = ops_widths, .setup = ops_setup,
    .output = prod_output, .rate = prod_rate,
};

/*==== Mux and Demux ====*/

/* The `width` parameter of Mux/Demux: positive integers.  Returns the number
 * of ports it defines (a scalar n: n ports; a vector: one port per element),
 * or -1 after an error. */
static int width_ports(BlockCtx *c, int idx)
{
    int n;
    const double *v = blk_pv(c, idx, &n);
    if (n == 0)
        return blk_perror(c, idx, "must not be empty");
    for (int k = 0; k < n; k++)
        if (!(v[k] >= 1 && v[k] <= 1e6 && v[k] == floor(v[k])))
            return blk_perror(c, idx, "element %d is %g; widths and port counts are positive "
                              "integers", k + 1, v[k]);
    if (n == 1 && v[0] > 1000)
        return blk_perror(c, idx, "%g ports is too many (at most 1000)", v[0]);
    return n == 1 ? (int)v[0] : n;
}

/* Width of port k as given by `width` (1 when it is a count). */
static int width_of(const BlockCtx *c, int idx, int k)
{
    int n;
    const double *v = blk_pv(c, idx, &n);
    return n == 1 ? 1 : (int)v[k];
}

enum { MUX_WIDTH, MUX_NP };
static const ParamSpec mux_par[] = {
    { .name = "width", .kind = PK_EXPR, .deflt = "2", .shape = PS_VECTOR, .lo = 1, .hi = NAN,
      .unit = "", .help = "number of inputs (each of any width), or a vector of the input widths" },
};
_Static_assert(COUNT(mux_par) == MUX_NP, "Mux parameter table");

static int mux_fixed(const BlockCtx *c)
{
    int n;
    blk_pv(c, MUX_WIDTH, &n);
    return n > 1;
}

static int mux_ports(BlockCtx *c)
{
    int n = width_ports(c, MUX_WIDTH);
    if (n < 0)
        return -1;
    blk_set_n_in(c, n);
    if (mux_fixed(c))
        for (int k = 0; k < n; k++)
            blk_set_in_width(c, k, width_of(c, MUX_WIDTH, k));
    return 0;
}

static void mux_widths(BlockCtx *c)
{
    int sum = 0, fixed = mux_fixed(c);
    for (int k = 0; k < blk_n_in(c); k++) {
        int w = fixed ? width_of(c, MUX_WIDTH, k) : blk_in_width(c, k);
        if (w == 0)
            return;
        sum += w;
    }
    blk_set_out_width(c, 0, sum);
}

static int mux_setup(BlockCtx *c)
{
    for (int k = 0; k < blk_n_in(c); k++) {
        int w = in_width(c, k);
        if (w < 0)
            return -1;
        if (mux_fixed(c) && w != width_of(c, MUX_WIDTH, k))
            return blk_perror(c, MUX_WIDTH, "input %d has width %d but 'width' gives it %d",
                              k + 1, w, width_of(c, MUX_WIDTH, k));
    }
    return 0;
}

static void mux_copy(BlockCtx *c, int rates)
{
    double *y = rates ? blk_out_rate(c, 0) : blk_out(c, 0);
    for (int k = 0; k < blk_n_in(c); k++) {
        int w = blk_in_width(c, k);
        memcpy(y, rates ? blk_in_rate(c, k) : blk_in(c, k), (size_t)w * sizeof *y);
        y += w;
    }
}

static void mux_output(BlockCtx *c) { mux_copy(c, 0); }

static int mux_rate(BlockCtx *c)
{
    for (int k = 0; k < blk_n_in(c); k++)
        if (!blk_in_rate(c, k))
            return -1;
    mux_copy(c, 1);
    return 0;
}

static const BlockType bt_mux = {
    .name = "Mux", .family = "signal", .help = "concatenates its inputs into one vector",
    .in = ports2, .n_in = 2, .out = port1, .n_out = 1,
    .params = mux_par, .n_params = MUX_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = mux_ports, .widths = mux_widths, .setup = mux_setup,
    .output = mux_output, .rate = mux_rate,
};

enum { DEMUX_WIDTH, DEMUX_NP };
static const ParamSpec demux_par[] = {
    { .name = "width", .kind = PK_EXPR, .deflt = "2", .shape = PS_VECTOR, .lo = 1, .hi = NAN,
      .unit = "", .help = "number of scalar outputs, or a vector of the output widths" },
};
_Static_assert(COUNT(demux_par) == DEMUX_NP, "Demux parameter table");

static int demux_total(const BlockCtx *c)
{
    int n, t = 0;
    const double *v = blk_pv(c, DEMUX_WIDTH, &n);
    if (n == 1)
        return (int)v[0];
    for (int k = 0; k < n; k++)
        t += (int)v[k];
    return t;
}

static int demux_ports(BlockCtx *c)
{
    int n = width_ports(c, DEMUX_WIDTH);
    if (n < 0)
        return -1;
    blk_set_n_out(c, n);
    blk_set_in_width(c, 0, demux_total(c));
    return 0;
}

static void demux_widths(BlockCtx *c)
{
    for (int k = 0; k < blk_n_out(c); k++)
        blk_set_out_width(c, k, width_of(c, DEMUX_WIDTH, k));
}

static int demux_setup(BlockCtx *c)
{
    int w = in_width(c, 0), t = demux_total(c);
    if (w < 0)
        return -1;
    if (w != t)
        return blk_perror(c, DEMUX_WIDTH, "the input has width %d but the outputs add up to %d",
                          w, t);
    return 0;
}

static void demux_copy(BlockCtx *c, const double *u, int rates)
{
    for (int k = 0; k < blk_n_out(c); k++) {
        int w = blk_out_width(c, k);
        memcpy(rates ? blk_out_rate(c, k) : blk_out(c, k), u, (size_t)w * sizeof *u);
        u += w;
    }
}

static void demux_output(BlockCtx *c) { demux_copy(c, blk_in(c, 0), 0); }

static int demux_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    if (!du)
        return -1;
    demux_copy(c, du, 1);
    return 0;
}

static const BlockType bt_demux = {
    .name = "Demux", .family = "signal", .help = "splits a vector into several outputs",
    .in = port1, .n_in = 1, .out = ports2, .n_out = 2,
    .params = demux_par, .n_params = DEMUX_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = demux_ports, .widths = demux_widths, .setup = demux_setup,
    .output = demux_output, .rate = demux_rate,
};

/*==== Saturation ====*/

/* mode[i]: 0 inside, +1 at the upper limit, -1 at the lower; mode[w+2i],
 * mode[w+2i+1]: ties of zc[2i] = u - upper and zc[2i+1] = u - lower
 * (constants for infinite limits). */
enum { SAT_UPPER, SAT_LOWER, SAT_NP };
static const ParamSpec sat_par[] = {
    { .name = "upper", .kind = PK_EXPR, .deflt = "inf", .shape = PS_VECTOR, .lo = -INFINITY, .hi = INFINITY,
      .unit = "", .help = "upper limit (scalar or per element); inf disables it" },
    { .name = "lower", .kind = PK_EXPR, .deflt = "-inf", .shape = PS_VECTOR, .lo = -INFINITY, .hi = INFINITY,
      .unit = "", .help = "lower limit (scalar or per element); -inf disables it" },
};
_Static_assert(COUNT(sat_par) == SAT_NP, "Saturation parameter table");
static const int sat_vec[] = { SAT_UPPER, SAT_LOWER };
static const char *const sat_vec_name[] = { "upper", "lower" };

/* upper >= lower element by element (both broadcast); -1 after an error. */
static int limits_check(BlockCtx *c, int iu, int il)
{
    int nu, nl;
    const double *u = blk_pv(c, iu, &nu), *l = blk_pv(c, il, &nl);
    int n = nu > nl ? nu : nl;
    if (nu == 0 || nl == 0)
        return blk_perror(c, nu == 0 ? iu : il, "must not be empty");
    if (nu != 1 && nl != 1 && nu != nl)
        return blk_perror(c, il, "has %d elements but 'upper' has %d", nl, nu);
    for (int i = 0; i < n; i++)
        if (!(el(u, nu, i) >= el(l, nl, i)))
            return blk_perror(c, il, "element %d: lower limit %g is above the upper limit %g",
                              i + 1, el(l, nl, i), el(u, nu, i));
    return 0;
}

static int sat_ports(BlockCtx *c) { return limits_check(c, SAT_UPPER, SAT_LOWER); }
static void sat_widths(BlockCtx *c) { ew_widths_n(c, 1, sat_vec, 2); }

static int sat_setup(BlockCtx *c)
{
    int w = ew_check(c, 1, sat_vec, sat_vec_name, 2);
    if (w < 0)
        return -1;
    blk_set_nmode(c, 3 * w);
    blk_set_nzc(c, 2 * w);
    return 0;
}

typedef struct { const double *u, *hi, *lo; int nu, nh, nl; } SatP;

static SatP sat_get(const BlockCtx *c)
{
    SatP p;
    p.u = blk_in(c, 0);
    p.nu = blk_in_width(c, 0);
    p.hi = blk_pv(c, SAT_UPPER, &p.nh);
    p.lo = blk_pv(c, SAT_LOWER, &p.nl);
    return p;
}

static void sat_output(BlockCtx *c)
{
    SatP p = sat_get(c);
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i] > 0 ? el(p.hi, p.nh, i) : m[i] < 0 ? el(p.lo, p.nl, i) : el(p.u, p.nu, i);
}

static void sat_zc(BlockCtx *c, double *g)
{
    SatP p = sat_get(c);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        double u = el(p.u, p.nu, i), hi = el(p.hi, p.nh, i), lo = el(p.lo, p.nl, i);
        g[2 * i] = isinf(hi) ? -1 : zc_tied(u - hi, m[w + 2 * i]);
        g[2 * i + 1] = isinf(lo) ? 1 : zc_tied(u - lo, m[w + 2 * i + 1]);
    }
}

static int sat_event(BlockCtx *c)
{
    SatP p = sat_get(c);
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        double u = el(p.u, p.nu, i), du = in_rate_el(c, 0, i);
        int th, tl, sh = side(u - el(p.hi, p.nh, i), du, &th);
        int sl = side(u - el(p.lo, p.nl, i), du, &tl);
        changed |= set_mode(&m[i], sh > 0 ? 1 : sl < 0 ? -1 : 0);
        changed |= set_mode(&m[w + 2 * i], th);
        changed |= set_mode(&m[w + 2 * i + 1], tl);
    }
    return changed;
}

static int sat_rate(BlockCtx *c)
{
    const double *du = blk_in_rate(c, 0);
    const int *m = blk_mode(c);
    if (!du)
        return -1;
    double *r = blk_out_rate(c, 0);
    for (int i = 0, w = blk_out_width(c, 0), wu = blk_in_width(c, 0); i < w; i++)
        r[i] = m[i] ? 0 : el(du, wu, i);
    return 0;
}

static const BlockType bt_saturation = {
    .name = "Saturation", .family = "signal",
    .help = "limits its input to [lower, upper]; corners located as events",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = sat_par, .n_params = SAT_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .ports = sat_ports, .widths = sat_widths, .setup = sat_setup, .output = sat_output,
    .zc = sat_zc, .event = sat_event, .rate = sat_rate,
};

/*==== MathFunction ====*/

/* The functions, in the order of their `choices` string. */
#define MF_FUNCS(X) X(SIN, sin) X(COS, cos) X(TAN, tan) X(ASIN, asin) X(ACOS, acos) \
    X(ATAN, atan) X(SINH, sinh) X(COSH, cosh) X(TANH, tanh) X(EXP, exp) X(LOG, log)   \
    X(LOG10, log10) X(SQRT, sqrt) X(SQUARE, square) X(RECIPROCAL, reciprocal)         \
    X(ABS, abs) X(SIGN, sign)
#define MF_ENUM(id, s) MF_##id,
#define MF_STR(id, s) "|" #s
enum { MF_FUNCS(MF_ENUM) MF_N };

enum { MF_FUNCTION, MF_NP };
static const ParamSpec mf_par[] = {
    { .name = "function", .kind = PK_CHOICE, .deflt = "sin", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "function applied to each element (abs and sign are "
      "located as events)", .choices = &MF_FUNCS(MF_STR)[1] },
};
_Static_assert(COUNT(mf_par) == MF_NP, "MathFunction parameter table");

/* abs and sign have corners/jumps at u = 0: mode[i] = side of 0 (abs: never
 * 0), mode[w+i] = tie of zc[i] = u. */
static int mf_modal(const BlockCtx *c)
{
    int f = blk_pchoice(c, MF_FUNCTION);
    return f == MF_ABS || f == MF_SIGN;
}

static int mf_setup(BlockCtx *c)
{
    int w = in_width(c, 0);
    if (w < 0)
        return -1;
    if (mf_modal(c)) {
        blk_set_nmode(c, 2 * w);
        blk_set_nzc(c, w);
    }
    if (blk_pchoice(c, MF_FUNCTION) == MF_SIGN)
        blk_set_feedthrough(c, 0, 0);   /* its output is the mode */
    return 0;
}

static int mf_init(BlockCtx *c)
{
    if (blk_pchoice(c, MF_FUNCTION) == MF_ABS)
        for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
            blk_mode(c)[i] = 1;
    return 0;
}

static double mf_eval(int f, double u, int mode)
{
    switch (f) {
    case MF_SIN: return sin(u);
    case MF_COS: return cos(u);
    case MF_TAN: return tan(u);
    case MF_ASIN: return asin(u);
    case MF_ACOS: return acos(u);
    case MF_ATAN: return atan(u);
    case MF_SINH: return sinh(u);
    case MF_COSH: return cosh(u);
    case MF_TANH: return tanh(u);
    case MF_EXP: return exp(u);
    case MF_LOG: return log(u);
    case MF_LOG10: return log10(u);
    case MF_SQRT: return sqrt(u);
    case MF_SQUARE: return u * u;
    case MF_RECIPROCAL: return 1 / u;
    case MF_ABS: return mode * u;
    default: return u == 0 ? 0 : mode; /* MF_SIGN: the mode says which side, exactly 0 is 0 */
    }
}

/* df/du, for the rate. */
static double mf_deriv(int f, double u, int mode)
{
    switch (f) {
    case MF_SIN: return cos(u);
    case MF_COS: return -sin(u);
    case MF_TAN: return 1 / (cos(u) * cos(u));
    case MF_ASIN: return 1 / sqrt(1 - u * u);
    case MF_ACOS: return -1 / sqrt(1 - u * u);
    case MF_ATAN: return 1 / (1 + u * u);
    case MF_SINH: return cosh(u);
    case MF_COSH: return sinh(u);
    case MF_TANH: return 1 - tanh(u) * tanh(u);
    case MF_EXP: return exp(u);
    case MF_LOG: return 1 / u;
    case MF_LOG10: return 1 / (u * M_LN10);
    case MF_SQRT: return 0.5 / sqrt(u);
    case MF_SQUARE: return 2 * u;
    case MF_RECIPROCAL: return -1 / (u * u);
    case MF_ABS: return mode;
    default: return 0;                 /* MF_SIGN */
    }
}

static void mf_output(BlockCtx *c)
{
    int f = blk_pchoice(c, MF_FUNCTION), modal = mf_modal(c);
    const double *u = blk_in(c, 0);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = mf_eval(f, u[i], modal ? blk_mode(c)[i] : 0);
}

static void mf_zc(BlockCtx *c, double *g)
{
    if (!mf_modal(c))
        return;
    const double *u = blk_in(c, 0);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        g[i] = zc_tied(u[i], m[w + i]);
}

static int mf_event(BlockCtx *c)
{
    if (!mf_modal(c))
        return 0;
    int abs_fn = blk_pchoice(c, MF_FUNCTION) == MF_ABS, *m = blk_mode(c), changed = 0;
    const double *u = blk_in(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        int tie, nm = side(u[i], in_rate_el(c, 0, i), &tie);
        if (abs_fn && nm == 0)
            nm = m[i];                 /* |0|: either branch gives 0 */
        changed |= set_mode(&m[i], nm);
        changed |= set_mode(&m[w + i], tie);
    }
    return changed;
}

static int mf_rate(BlockCtx *c)
{
    int f = blk_pchoice(c, MF_FUNCTION), modal = mf_modal(c);
    const double *u = blk_in(c, 0), *du = blk_in_rate(c, 0);
    double *r = blk_out_rate(c, 0);
    if (f == MF_SIGN) {
        for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
            r[i] = 0;
        return 0;
    }
    if (!du)
        return -1;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        r[i] = mf_deriv(f, u[i], modal ? blk_mode(c)[i] : 0) * du[i];
    return 0;
}

static const BlockType bt_mathfn = {
    .name = "MathFunction", .family = "signal",
    .help = "element-wise function: sin cos tan asin acos atan sinh cosh tanh exp log log10 "
            "sqrt square reciprocal abs sign",
    .conventions = "angles in rad; log is the natural logarithm (log10: base 10)",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = mf_par, .n_params = MF_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .setup = mf_setup, .init = mf_init, .output = mf_output, .zc = mf_zc, .event = mf_event,
    .rate = mf_rate,
};

/*==== RelationalOperator: y = (u1 OP u2) as 0/1 ====*/

/* mode[i]: the 0/1 result, mode[w+i]: tie of zc[i] = u1 - u2.  The output
 * is the mode, so the block has no direct feedthrough. */
enum { REL_LT, REL_LE, REL_EQ, REL_NE, REL_GE, REL_GT };     /* order of choices */
enum { REL_OPERATOR, REL_NP };
static const ParamSpec rel_par[] = {
    { .name = "operator", .kind = PK_CHOICE, .deflt = ">=", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "comparison of input 1 with input 2, element-wise; "
      "the output is 1 where it holds, else 0", .choices = "<|<=|==|~=|>=|>" },
};
_Static_assert(COUNT(rel_par) == REL_NP, "RelationalOperator parameter table");

static void rel_widths(BlockCtx *c) { ew_widths_n(c, 2, NULL, 0); }

static int rel_setup(BlockCtx *c)
{
    int w = ew_check(c, 2, NULL, NULL, 0);
    if (w < 0)
        return -1;
    blk_set_nmode(c, 2 * w);
    blk_set_nzc(c, w);
    blk_set_feedthrough(c, 0, 0);
    blk_set_feedthrough(c, 1, 0);
    return 0;
}

static void rel_output(BlockCtx *c)
{
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i];
}

static void rel_zc(BlockCtx *c, double *g)
{
    const double *a = blk_in(c, 0), *b = blk_in(c, 1);
    const int *m = blk_mode(c);
    int wa = blk_in_width(c, 0), wb = blk_in_width(c, 1);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        g[i] = zc_tied(el(a, wa, i) - el(b, wb, i), m[w + i]);
}

/* The comparison on the interval that follows (see side()); tied, the
 * comparison of the values themselves. */
static int rel_event(BlockCtx *c)
{
    const double *a = blk_in(c, 0), *b = blk_in(c, 1);
    int wa = blk_in_width(c, 0), wb = blk_in_width(c, 1), op = blk_pchoice(c, REL_OPERATOR);
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        double d = el(a, wa, i) - el(b, wb, i);
        int tie, s = side(d, in_rate_el(c, 0, i) - in_rate_el(c, 1, i), &tie), v;
        switch (op) {
        case REL_LT: v = s < 0; break;
        case REL_LE: v = s <= 0; break;
        case REL_EQ: v = s == 0; break;
        case REL_NE: v = s != 0; break;
        case REL_GE: v = s >= 0; break;
        default: v = s > 0; break;
        }
        changed |= set_mode(&m[i], v);
        changed |= set_mode(&m[w + i], tie);
    }
    return changed;
}

static const BlockType bt_relop = {
    .name = "RelationalOperator", .family = "signal",
    .help = "compares input 1 with input 2 (< <= == ~= >= >): 1 or 0, switching located "
            "as events",
    .conventions = "input 1 is the left operand: 1 where (input 1) operator (input 2) holds, else 0",
    .in = ports2, .n_in = 2, .out = port1, .n_out = 1,
    .params = rel_par, .n_params = REL_NP,
    .widths = rel_widths, .setup = rel_setup, .output = rel_output, .zc = rel_zc,
    .event = rel_event,
    .flags = BT_PURE,
};

/*==== Switch: y = u1 where the criterion on u2 holds, else u3 ====*/

/* mode[i]: 1 passes input 1, 0 passes input 3; mode[w+i]: tie of
 * zc[i] = u2 - threshold (u2 for "u2 ~= 0").  Feedthrough from inputs 1 and 3
 * only. */
enum { SW_GE, SW_GT, SW_NE };                                 /* order of choices */
enum { SW_CRITERION, SW_THRESHOLD, SW_NP };
static const ParamSpec sw_par[] = {
    { .name = "criterion", .kind = PK_CHOICE, .deflt = "u2 >= threshold", .shape = PS_SCALAR,
      .lo = NAN, .hi = NAN, .unit = "", .help = "when input 1 is passed (else input 3)",
      .choices = "u2 >= threshold|u2 > threshold|u2 ~= 0" },
    { .name = "threshold", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "threshold for the control input 2 (scalar or per element)" },
};
_Static_assert(COUNT(sw_par) == SW_NP, "Switch parameter table");
static const int sw_vec[] = { SW_THRESHOLD };
static const char *const sw_vec_name[] = { "threshold" };

static void sw_widths(BlockCtx *c) { ew_widths_n(c, 3, sw_vec, 1); }

static int sw_setup(BlockCtx *c)
{
    int w = ew_check(c, 3, sw_vec, sw_vec_name, 1);
    if (w < 0)
        return -1;
    blk_set_nmode(c, 2 * w);
    blk_set_nzc(c, w);
    blk_set_feedthrough(c, 1, 0);
    return 0;
}

static void sw_output(BlockCtx *c)
{
    const double *a = blk_in(c, 0), *b = blk_in(c, 2);
    int wa = blk_in_width(c, 0), wb = blk_in_width(c, 2);
    const int *m = blk_mode(c);
    double *y = blk_out(c, 0);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        y[i] = m[i] ? el(a, wa, i) : el(b, wb, i);
}

static double sw_g(const BlockCtx *c, int i)
{
    int nt;
    const double *th = blk_pv(c, SW_THRESHOLD, &nt);
    double u2 = el(blk_in(c, 1), blk_in_width(c, 1), i);
    return blk_pchoice(c, SW_CRITERION) == SW_NE ? u2 : u2 - el(th, nt, i);
}

static void sw_zc(BlockCtx *c, double *g)
{
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++)
        g[i] = zc_tied(sw_g(c, i), m[w + i]);
}

static int sw_event(BlockCtx *c)
{
    int crit = blk_pchoice(c, SW_CRITERION), *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_out_width(c, 0); i < w; i++) {
        int tie, s = side(sw_g(c, i), in_rate_el(c, 1, i), &tie);
        changed |= set_mode(&m[i], crit == SW_GE ? s >= 0 : crit == SW_GT ? s > 0 : s != 0);
        changed |= set_mode(&m[w + i], tie);
    }
    return changed;
}

static const BlockType bt_sw = {
    .name = "Switch", .family = "signal",
    .help = "passes input 1 where the criterion on input 2 holds, else input 3",
    .conventions = "the control input is the middle one, 2: input 1 passes where its criterion holds, "
                   "else input 3",
    .in = ports3, .n_in = 3, .out = port1, .n_out = 1,
    .params = sw_par, .n_params = SW_NP, .flags = BT_FEEDTHROUGH | BT_PURE,
    .widths = sw_widths, .setup = sw_setup, .output = sw_output, .zc = sw_zc,
    .event = sw_event,
};

/*==== Integrator ====*/

/* With finite limits: mode[i] 0 free, +1 held at upper, -1 held at lower;
 * mode[w+2i], mode[w+2i+1]: ties of zc[2i], zc[2i+1].  Free, zc[2i] =
 * x - upper and zc[2i+1] = x - lower locate the hit; held, the zc on that
 * side is the input, whose sign change means it turned inward. */
enum { INT_X0, INT_UPPER, INT_LOWER, INT_NP };
static const ParamSpec int_par[] = {
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "initial condition (scalar or per element)" },
    { .name = "upper", .kind = PK_EXPR, .deflt = "inf", .shape = PS_VECTOR, .lo = -INFINITY, .hi = INFINITY,
      .unit = "", .help = "upper limit of the state (scalar or per element); inf: none" },
    { .name = "lower", .kind = PK_EXPR, .deflt = "-inf", .shape = PS_VECTOR, .lo = -INFINITY, .hi = INFINITY,
      .unit = "", .help = "lower limit of the state (scalar or per element); -inf: none" },
};
_Static_assert(COUNT(int_par) == INT_NP, "Integrator parameter table");
static const int int_vec[] = { INT_X0, INT_UPPER, INT_LOWER };
static const char *const int_vec_name[] = { "x0", "upper", "lower" };

typedef struct { const double *x0, *hi, *lo; int n0, nh, nl; } IntP;

static IntP int_get(const BlockCtx *c)
{
    IntP p;
    p.x0 = blk_pv(c, INT_X0, &p.n0);
    p.hi = blk_pv(c, INT_UPPER, &p.nh);
    p.lo = blk_pv(c, INT_LOWER, &p.nl);
    return p;
}

static int int_limited(const BlockCtx *c)
{
    IntP p = int_get(c);
    for (int i = 0; i < p.nh; i++)
        if (!isinf(p.hi[i]))
            return 1;
    for (int i = 0; i < p.nl; i++)
        if (!isinf(p.lo[i]))
            return 1;
    return 0;
}

static int int_ports(BlockCtx *c)
{
    if (limits_check(c, INT_UPPER, INT_LOWER) < 0)
        return -1;
    IntP p = int_get(c);
    int n = p.n0 > p.nh ? p.n0 : p.nh;
    n = n > p.nl ? n : p.nl;
    if (p.n0 == 0)
        return blk_perror(c, INT_X0, "must not be empty");
    if (p.n0 != 1 && n != p.n0)
        return blk_perror(c, INT_X0, "has %d elements but the limits have %d", p.n0, n);
    for (int i = 0; i < n; i++) {
        double x = el(p.x0, p.n0, i), hi = el(p.hi, p.nh, i), lo = el(p.lo, p.nl, i);
        if (!(x >= lo && x <= hi))
            return blk_perror(c, INT_X0, "element %d is %g, outside the limits [%g, %g]",
                              i + 1, x, lo, hi);
    }
    return 0;
}

static void int_widths(BlockCtx *c) { ew_widths_n(c, 1, int_vec, 3); }

static int int_setup(BlockCtx *c)
{
    int w = ew_check(c, 1, int_vec, int_vec_name, 3);
    if (w < 0)
        return -1;
    blk_set_nx(c, w);
    if (int_limited(c)) {
        blk_set_nmode(c, 3 * w);
        blk_set_nzc(c, 2 * w);
    }
    return 0;
}

static int int_init(BlockCtx *c)
{
    IntP p = int_get(c);
    double *x = blk_x(c);
    for (int i = 0, w = blk_nx(c); i < w; i++)
        x[i] = el(p.x0, p.n0, i);
    return 0;
}

static void int_output(BlockCtx *c)
{
    memcpy(blk_out(c, 0), blk_x(c), (size_t)blk_nx(c) * sizeof(double));
}

/* dx/dt = u while free, 0 while held at a limit. */
static void int_slope(BlockCtx *c, double *dx)
{
    const double *u = blk_in(c, 0);
    const int *m = int_limited(c) ? blk_mode(c) : NULL;
    for (int i = 0, w = blk_nx(c), wu = blk_in_width(c, 0); i < w; i++)
        dx[i] = m && m[i] ? 0 : el(u, wu, i);
}

static void int_derivs(BlockCtx *c) { int_slope(c, blk_dx(c)); }

static int int_rate(BlockCtx *c)
{
    int_slope(c, blk_out_rate(c, 0));
    return 0;
}

static void int_zc(BlockCtx *c, double *g)
{
    if (!int_limited(c))
        return;
    IntP p = int_get(c);
    const double *x = blk_x(c), *u = blk_in(c, 0);
    const int *m = blk_mode(c);
    for (int i = 0, w = blk_nx(c), wu = blk_in_width(c, 0); i < w; i++) {
        double hi = el(p.hi, p.nh, i), lo = el(p.lo, p.nl, i), ui = el(u, wu, i);
        int th = m[w + 2 * i], tl = m[w + 2 * i + 1];
        g[2 * i] = m[i] > 0 ? zc_tied(ui, th) : isinf(hi) ? -1 : zc_tied(x[i] - hi, th);
        g[2 * i + 1] = m[i] < 0 ? zc_tied(ui, tl) : isinf(lo) ? 1 : zc_tied(x[i] - lo, tl);
    }
}

/* Hold at a limit when the state is on it (within a hair of it: the root
 * finder may stop just short) and the input pushes outward; leave when the
 * input turns inward.  A state found past a limit is put back on it.  Ties:
 * held with an input of exactly 0, or free and resting exactly on a limit
 * with an input of exactly 0 (rates unknown). */
static int int_event(BlockCtx *c)
{
    if (!int_limited(c))
        return 0;
    IntP p = int_get(c);
    double *x = blk_x(c);
    const double *u = blk_in(c, 0);
    int *m = blk_mode(c), changed = 0;
    for (int i = 0, w = blk_nx(c), wu = blk_in_width(c, 0); i < w; i++) {
        double hi = el(p.hi, p.nh, i), lo = el(p.lo, p.nl, i);
        int tie, s = side(el(u, wu, i), in_rate_el(c, 0, i), &tie), nm = m[i];
        if (nm > 0 && s < 0)
            nm = 0;
        else if (nm < 0 && s > 0)
            nm = 0;
        else if (nm == 0) {
            if (x[i] >= hi - 1e-12 * fmax(1, fabs(hi)) && s > 0)
                nm = 1;
            else if (x[i] <= lo + 1e-12 * fmax(1, fabs(lo)) && s < 0)
                nm = -1;
        }
        double nx = nm > 0 ? hi : nm < 0 ? lo : fmin(fmax(x[i], lo), hi);
        changed |= set_mode(&m[i], nm);
        changed |= set_mode(&m[w + 2 * i], nm > 0 ? tie : nm == 0 && nx == hi && tie);
        changed |= set_mode(&m[w + 2 * i + 1], nm < 0 ? tie : nm == 0 && nx == lo && tie);
        if (nx != x[i]) {
            x[i] = nx;
            changed = 1;
        }
    }
    return changed;
}

static const BlockType bt_integrator = {
    .name = "Integrator", .family = "signal",
    .help = "integral of the input from x0, optionally held between lower and upper limits",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = int_par, .n_params = INT_NP,
    .ports = int_ports, .widths = int_widths, .setup = int_setup, .init = int_init,
    .output = int_output, .derivs = int_derivs, .zc = int_zc, .event = int_event,
    .rate = int_rate,
};

/*==== TransferFunction ====*/

/* H(s) = (b0 s^n + ... + bn) / (s^n + a1 s^(n-1) + ... + an) after dividing
 * by den[0], in controllable canonical form per input element e:
 *   x' = [-a1 .. -an; I 0] x + [1; 0 ..] u,  y = sum (b_i - a_i b0) x_i + b0 u
 * with x_1 the highest derivative; states of element e at [e*n, e*n+n). */
enum { TF_NUM, TF_DEN, TF_X0, TF_NP };
static const ParamSpec tf_par[] = {
    { .name = "num", .kind = PK_EXPR, .deflt = "1", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "numerator coefficients in descending powers of s" },
    { .name = "den", .kind = PK_EXPR, .deflt = "[1 1]", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "denominator coefficients in descending powers of s (s^2+2s+1: [1 2 1])" },
    { .name = "x0", .kind = PK_EXPR, .deflt = "0", .shape = PS_VECTOR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "initial states in controllable canonical form (highest derivative "
      "first): scalar, one per state, or one per state for each input element in turn" },
};
_Static_assert(COUNT(tf_par) == TF_NP, "TransferFunction parameter table");

static RatP tf_get(const BlockCtx *c) { return rat_get(c, TF_NUM, TF_DEN); }
static int tf_ports(BlockCtx *c) { return rat_check(c, TF_NUM, TF_DEN); }

static int tf_setup(BlockCtx *c)
{
    int w = in_width(c, 0), n0;
    if (w < 0)
        return -1;
    RatP p = tf_get(c);
    const double *x0 = blk_pv(c, TF_X0, &n0);
    for (int i = 0; p.n == 0 && i < n0; i++)
        if (x0[i] != 0)
            return blk_perror(c, TF_X0, "a transfer function of order 0 has no states to start "
                              "at %g", x0[i]);
    if (p.n > 0 && n0 != 1 && n0 != p.n && n0 != p.n * w)
        return blk_perror(c, TF_X0, "has %d elements; give 1, %d (one per state) or %d (one per "
                          "state and input element)", n0, p.n, p.n * w);
    blk_set_nx(c, p.n * w);
    blk_set_feedthrough(c, 0, p.m == p.n + 1);
    return 0;
}

static int tf_init(BlockCtx *c)
{
    int n0;
    const double *x0 = blk_pv(c, TF_X0, &n0);
    double *x = blk_x(c);
    int nx = blk_nx(c), n = tf_get(c).n;
    for (int i = 0; i < nx; i++)
        x[i] = n0 == 1 ? x0[0] : n0 == n ? x0[i % n] : x0[i];
    return 0;
}

static void tf_output(BlockCtx *c)
{
    RatP p = tf_get(c);
    const double *x = blk_x(c), *u = blk_in(c, 0);
    double *y = blk_out(c, 0);
    for (int e = 0, w = blk_out_width(c, 0); e < w; e++)
        y[e] = rat_y(&p, x + e * p.n, u[e]);
}

static void tf_derivs(BlockCtx *c)
{
    RatP p = tf_get(c);
    const double *x = blk_x(c), *u = blk_in(c, 0);
    double *dx = blk_dx(c);
    for (int e = 0, w = blk_out_width(c, 0); e < w; e++)
        rat_next(&p, x + e * p.n, u[e], dx + e * p.n);
}

/* y' = C x' + D u' (x'_1 from the state equation, x'_i = x_(i-1)); needs u'
 * only with direct feedthrough. */
static int tf_rate(BlockCtx *c)
{
    RatP p = tf_get(c);
    const double *x = blk_x(c), *u = blk_in(c, 0), *du = blk_in_rate(c, 0);
    double *r = blk_out_rate(c, 0), b0 = rat_b(&p, 0);
    if (b0 != 0 && !du)
        return -1;
    for (int e = 0, w = blk_out_width(c, 0); e < w; e++) {
        const double *xe = x + e * p.n;
        double acc = b0 != 0 ? b0 * du[e] : 0, dx1 = rat_x1(&p, xe, u[e]);
        for (int i = 1; i <= p.n; i++)
            acc += rat_c(&p, i) * (i == 1 ? dx1 : xe[i - 2]);
        r[e] = acc;
    }
    return 0;
}

static const BlockType bt_tf = {
    .name = "TransferFunction", .family = "signal",
    .help = "continuous transfer function num(s)/den(s), applied per input element",
    .conventions = "coefficients in descending powers of s: [1 2 1] is s^2 + 2 s + 1",
    .in = port1, .n_in = 1, .out = port1, .n_out = 1,
    .params = tf_par, .n_params = TF_NP,
    .ports = tf_ports, .widths = widths_like_input, .setup = tf_setup, .init = tf_init,
    .output = tf_output, .derivs = tf_derivs, .rate = tf_rate,
};

/*==== Scope ====*/

/* The engine records the inputs; this block only checks the labels, trace
 * names and axis limits and names its input ports after the labels. */
enum { SCOPE_INPUTS, SCOPE_TRACES, SCOPE_YMIN, SCOPE_YMAX, SCOPE_TS, SCOPE_NP };
static const ParamSpec scope_par[] = {
    { .name = "inputs", .kind = PK_STRLIST, .deflt = NULL, .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "plot labels, one plot and one input port (named by the "
      "label) each: [\"Speed [rad/s]\", \"Torque [Nm]\"]" },
    { .name = "traces", .kind = PK_STRLIST2, .deflt = "[]", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "per plot: names of the traces of a vector input, or null "
      "([[\"a\", \"b\"], null])" },
    { .name = "ymin", .kind = PK_EXPR, .deflt = "[]", .shape = PS_ANY_AUTO, .lo = NAN, .hi = NAN,
      .unit = "", .help = "lower end of each plot's y axis (scalar or one per plot); [] or a "
      "NaN/null element: automatic" },
    { .name = "ymax", .kind = PK_EXPR, .deflt = "[]", .shape = PS_ANY_AUTO, .lo = NAN, .hi = NAN,
      .unit = "", .help = "upper end of each plot's y axis (scalar or one per plot); [] or a "
      "NaN/null element: automatic" },
    { .name = "sample_time", .kind = PK_EXPR, .deflt = "0", .shape = PS_SCALAR, .lo = 0,
      .hi = NAN, .unit = "s", .help = "output interval: rows written at its multiples, "
      "interpolated between the recorded steps; 0: every recorded step" },
};
_Static_assert(COUNT(scope_par) == SCOPE_NP, "Scope parameter table");

static int scope_axis_check(BlockCtx *c, int idx, int n_plots)
{
    int r, k;
    blk_pdims(c, idx, &r, &k);
    if (r * k > 1 && ((r != 1 && k != 1) || r * k != n_plots))
        return blk_perror(c, idx, "has %dx%d elements; give a scalar or a vector of %d (one per "
                          "plot)", r, k, n_plots);
    return 0;
}

static int scope_ports(BlockCtx *c)
{
    int n;
    const char *const *lab = blk_plist(c, SCOPE_INPUTS, &n);
    if (n == 0)
        return blk_perror(c, SCOPE_INPUTS, "give at least one plot label");
    for (int k = 0; k < n; k++) {
        if (!lab[k][0])
            return blk_perror(c, SCOPE_INPUTS, "label %d is empty", k + 1);
        for (int j = 0; j < k; j++)
            if (strcmp(lab[j], lab[k]) == 0)
                return blk_perror(c, SCOPE_INPUTS, "label '%s' appears twice (labels name the "
                                  "input ports)", lab[k]);
    }
    int nt;
    blk_plist(c, SCOPE_TRACES, &nt);
    if (nt > n)
        return blk_perror(c, SCOPE_TRACES, "has %d items but the scope has %d plots", nt, n);
    for (int k = 0; k < n; k++) {
        int m;
        const char *const *tr = blk_plist2(c, SCOPE_TRACES, k, &m);
        for (int i = 0; i < m; i++)
            for (int j = 0; j < i; j++)
                if (strcmp(tr[i], tr[j]) == 0)
                    return blk_perror(c, SCOPE_TRACES, "plot '%s': trace name '%s' appears "
                                      "twice", lab[k], tr[i]);
    }
    if (scope_axis_check(c, SCOPE_YMIN, n) < 0 || scope_axis_check(c, SCOPE_YMAX, n) < 0)
        return -1;
    int n0, n1;
    const double *lo = blk_pv(c, SCOPE_YMIN, &n0), *hi = blk_pv(c, SCOPE_YMAX, &n1);
    for (int k = 0; n0 && n1 && k < n; k++) {
        double a = el(lo, n0, k), b = el(hi, n1, k);
        if (!isnan(a) && !isnan(b) && !(a < b))
            return blk_perror(c, SCOPE_YMAX, "plot '%s': ymax %g is not above ymin %g",
                              lab[k], b, a);
    }
    blk_set_n_in(c, n);
    for (int k = 0; k < n; k++)
        blk_set_in_name(c, k, lab[k]);
    return 0;
}

static int scope_setup(BlockCtx *c)
{
    int n;
    const char *const *lab = blk_plist(c, SCOPE_INPUTS, &n);
    for (int k = 0; k < n; k++) {
        int m, w = blk_in_width(c, k);
        blk_plist2(c, SCOPE_TRACES, k, &m);
        if (w == 0)
            return blk_error(c, "input '%s' %s", lab[k], blk_in_connected(c, k)
                             ? "has a width that could not be inferred" : "is not connected");
        if (m > 0 && m != w)
            return blk_perror(c, SCOPE_TRACES, "plot '%s' has %d trace names but its input has "
                              "width %d", lab[k], m, w);
    }
    return 0;
}

static const BlockType bt_scope = {
    .name = "Scope", .family = "signal",
    .help = "records its inputs, one plot per input; written as CSV and PNG",
    .params = scope_par, .n_params = SCOPE_NP, .flags = BT_SCOPE | BT_FEEDTHROUGH,
    .ports = scope_ports, .setup = scope_setup,
};

const BlockType *const signal_blocks[] = {
    &bt_gain, &bt_sum, &bt_product, &bt_mux, &bt_demux, &bt_saturation, &bt_mathfn,
    &bt_relop, &bt_sw, &bt_integrator, &bt_tf, &bt_scope, NULL,
};
