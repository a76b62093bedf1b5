/* expr_fn.c: the run-time side of the expression language (DESIGN.md
 * section 3): values and error messages, scopes of named values, element-wise
 * and matrix operations, and the built-in functions and constants.  The
 * lexer, parser and tree evaluator that use them are in expr.c; what the two
 * files share is declared in expr_int.h.
 * SPDX-License-Identifier: MIT */
#include "expr_int.h"
#include "diag.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/*==== errors ====*/

int exi_verr(ExError *e, int line, int col, const char *fmt, va_list ap)
{
    vsnprintf(e->msg, sizeof e->msg, fmt, ap);
    e->line = line;
    e->col = col;
    return -1;
}

int exi_set_err(ExError *e, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    exi_verr(e, line, col, fmt, ap);
    va_end(ap);
    return -1;
}

/*==== values ====*/

/* Most multiply-adds one matrix product (or a whole matrix power) may take,
 * about a second: ones(3000) * ones(3000) must fail, not run for a minute. */
#define MAX_MATMUL_WORK 1e9

void ex_free(ExVal *v)
{
    if (!v)
        return;
    free(v->v);
    *v = EMPTY;
}

int ex_copy(ExVal *dst, const ExVal *src)
{
    *dst = EMPTY;
    if (!src || src->rows < 0 || src->cols < 0)
        return -1;
    size_t n = (size_t)src->rows * (size_t)src->cols;
    if (n) {
        if (!src->v || !(dst->v = malloc(n * sizeof *dst->v)))
            return -1;
        memcpy(dst->v, src->v, n * sizeof *dst->v);
    }
    dst->rows = src->rows;
    dst->cols = src->cols;
    return 0;
}

const char *exi_dimstr(char *buf, size_t n, const ExVal *v)
{
    snprintf(buf, n, "%dx%d", v->rows, v->cols);
    return buf;
}

/* A number for messages, spelled as MATLAB prints NaN and Inf. */
const char *exi_numstr(char *buf, size_t n, double x)
{
    if (isnan(x))
        snprintf(buf, n, "NaN");
    else if (isinf(x))
        snprintf(buf, n, x > 0 ? "Inf" : "-Inf");
    else
        snprintf(buf, n, "%.15g", x);
    return buf;
}

/* A new r x c value (uninitialised); negative sizes count as 0. */
int exi_val_new(ExError *err, int line, int col, double r, double c, ExVal *out)
{
    *out = EMPTY;
    if (r < 0)
        r = 0;
    if (c < 0)
        c = 0;
    if (r * c > MAX_ELEMS || r > MAX_ELEMS || c > MAX_ELEMS)
        return exi_set_err(err, line, col,
                           "result of size %.0fx%.0f is too large (limit %.0f elements)",
                           r, c, MAX_ELEMS);
    size_t n = (size_t)r * (size_t)c;
    if (n && !(out->v = malloc(n * sizeof *out->v)))
        return exi_set_err(err, line, col, "out of memory");
    out->rows = (int)r;
    out->cols = (int)c;
    return 0;
}

/*==== scopes ====*/

static uint32_t name_hash(const char *s)
{
    uint32_t h = 2166136261u;
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

int exi_scope_find(const ExScope *s, const char *name)
{
    if (!s->hcap)
        return -1;
    uint32_t m = (uint32_t)s->hcap - 1;
    for (uint32_t h = name_hash(name) & m; s->slot[h]; h = (h + 1) & m) {
        int k = s->slot[h] - 1;
        if (strcmp(s->names[k], name) == 0)
            return k;
    }
    return -1;
}

static int scope_rehash(ExScope *s, int hcap)
{
    int *slot = calloc((size_t)hcap, sizeof *slot);
    if (!slot)
        return -1;
    uint32_t m = (uint32_t)hcap - 1;
    for (int k = 0; k < s->n; k++) {
        uint32_t h = name_hash(s->names[k]) & m;
        while (slot[h])
            h = (h + 1) & m;
        slot[h] = k + 1;
    }
    free(s->slot);
    s->slot = slot;
    s->hcap = hcap;
    return 0;
}

/* Store *v under name, taking its data (v is left empty).  0 or -1. */
int exi_scope_put(ExScope *s, const char *name, ExVal *v)
{
    int k = exi_scope_find(s, name);
    if (k >= 0) {
        ex_free(&s->vals[k]);
        s->vals[k] = *v;
        *v = EMPTY;
        return 0;
    }
    if (s->n == s->cap) {
        int cap = s->cap ? 2 * s->cap : 16;
        char **nn = realloc(s->names, (size_t)cap * sizeof *nn);
        if (!nn)
            return -1;
        s->names = nn;
        ExVal *nv = realloc(s->vals, (size_t)cap * sizeof *nv);
        if (!nv)
            return -1;
        s->vals = nv;
        s->cap = cap;
    }
    if (2 * (s->n + 1) > s->hcap && scope_rehash(s, s->hcap ? 2 * s->hcap : 32))
        return -1;
    size_t len = strlen(name);
    char *copy = malloc(len + 1);
    if (!copy)
        return -1;
    memcpy(copy, name, len + 1);
    uint32_t m = (uint32_t)s->hcap - 1, h = name_hash(name) & m;
    while (s->slot[h])
        h = (h + 1) & m;
    s->slot[h] = s->n + 1;
    s->names[s->n] = copy;
    s->vals[s->n] = *v;
    s->n++;
    *v = EMPTY;
    return 0;
}

/* Identifiers with optional dotted parts: `J_motor`, `machine.n_p`. */
static int valid_name(const char *s)
{
    if (!s || !is_alpha((unsigned char)*s) || strcmp(s, "end") == 0)
        return 0;
    for (;;) {
        while (is_alnum((unsigned char)*s))
            s++;
        if (!*s)
            return 1;
        if (*s != '.' || !is_alpha((unsigned char)s[1]))
            return 0;
        s++;
    }
}

ExScope *ex_scope_new(const ExScope *parent)
{
    ExScope *s = calloc(1, sizeof *s);
    if (s)
        s->parent = parent;
    return s;
}

void ex_scope_free(ExScope *s)
{
    if (!s)
        return;
    for (int k = 0; k < s->n; k++) {
        free(s->names[k]);
        ex_free(&s->vals[k]);
    }
    free(s->names);
    free(s->vals);
    free(s->slot);
    free(s);
}

int ex_scope_set(ExScope *s, const char *name, const ExVal *v)
{
    ExVal c;
    if (!s || !valid_name(name) || ex_copy(&c, v))
        return -1;
    if (exi_scope_put(s, name, &c)) {
        ex_free(&c);
        return -1;
    }
    return 0;
}

int ex_scope_set_scalar(ExScope *s, const char *name, double x)
{
    ExVal v = { 1, 1, &x };
    return ex_scope_set(s, name, &v);
}

const ExVal *ex_scope_get(const ExScope *s, const char *name)
{
    if (!name)
        return NULL;
    for (; s; s = s->parent) {
        int k = exi_scope_find(s, name);
        if (k >= 0)
            return &s->vals[k];
    }
    return NULL;
}

int ex_scope_count(const ExScope *s) { return s ? s->n : 0; }

const char *ex_scope_name(const ExScope *s, int k)
{
    return s && k >= 0 && k < s->n ? s->names[k] : NULL;
}

/*==== element-wise operations ====*/

const char *const exi_op_text[OP_COUNT] = {
    [T_LP] = "(", [T_RP] = ")", [T_LB] = "[", [T_RB] = "]", [T_COMMA] = ",",
    [T_SEMI] = ";", [T_COLON] = ":", [T_ASSIGN] = "=", [T_PLUS] = "+", [T_MINUS] = "-",
    [T_STAR] = "*", [T_SLASH] = "/", [T_BSLASH] = "\\", [T_CARET] = "^",
    [T_ESTAR] = ".*", [T_ESLASH] = "./", [T_EBSLASH] = ".\\", [T_ECARET] = ".^",
    [T_QUOTE] = "'", [T_EQUOTE] = ".'", [T_EQ] = "==", [T_NE] = "~=", [T_LT] = "<",
    [T_LE] = "<=", [T_GT] = ">", [T_GE] = ">=", [T_AND] = "&", [T_OR] = "|",
    [T_ANDAND] = "&&", [T_OROR] = "||", [T_NOT] = "~",
    [OP_ATAN2] = "atan2", [OP_HYPOT] = "hypot", [OP_MOD] = "mod", [OP_REM] = "rem",
    [OP_MIN] = "min", [OP_MAX] = "max",
};

int exi_binop(int op, double x, double y, double *r)
{
    switch (op) {
    case T_PLUS: *r = x + y; break;
    case T_MINUS: *r = x - y; break;
    case T_STAR: case T_ESTAR: *r = x * y; break;
    case T_SLASH: case T_ESLASH: *r = x / y; break;
    case T_BSLASH: case T_EBSLASH: *r = y / x; break;
    case T_CARET: case T_ECARET:
        if (x < 0 && isfinite(y) && y != floor(y))
            return BIN_COMPLEX;
        *r = pow(x, y);
        break;
    case T_EQ: *r = x == y; break;
    case T_NE: *r = x != y; break;
    case T_LT: *r = x < y; break;
    case T_LE: *r = x <= y; break;
    case T_GT: *r = x > y; break;
    case T_GE: *r = x >= y; break;
    case T_AND:
    case T_OR:
        if (isnan(x) || isnan(y))
            return BIN_NANLOGIC;
        *r = op == T_AND ? (x != 0 && y != 0) : (x != 0 || y != 0);
        break;
    case OP_ATAN2: *r = atan2(x, y); break;
    case OP_HYPOT: *r = hypot(x, y); break;
    case OP_MOD:   /* sign of the divisor; mod(x, 0) is x */
        if (y == 0) {
            *r = x;
        } else {
            double m = fmod(x, y);
            if (m != 0 && (m < 0) != (y < 0))
                m += y;
            *r = m;
        }
        break;
    case OP_REM: *r = fmod(x, y); break;   /* rem(x, 0) is NaN, as in MATLAB */
    case OP_MIN: *r = isnan(x) ? y : isnan(y) ? x : (y < x ? y : x); break;
    case OP_MAX: *r = isnan(x) ? y : isnan(y) ? x : (y > x ? y : x); break;
    default: *r = NAN; break;
    }
    return BIN_OK;
}

/* a op b element by element; a scalar operand is broadcast. */
int exi_elementwise(ExError *err, int line, int col, int op, const ExVal *a,
                    const ExVal *b, ExVal *out)
{
    double na = numel(a), nb = numel(b);
    const ExVal *shape = na == 1 ? b : a;
    char d1[32], d2[32];
    *out = EMPTY;
    if (na != 1 && nb != 1 && (a->rows != b->rows || a->cols != b->cols))
        return exi_set_err(err, line, col, "incompatible sizes %s and %s for '%s'",
                           exi_dimstr(d1, sizeof d1, a), exi_dimstr(d2, sizeof d2, b),
                           exi_op_text[op]);
    if (exi_val_new(err, line, col, shape->rows, shape->cols, out))
        return -1;
    long n = (long)shape->rows * shape->cols;
    for (long k = 0; k < n; k++) {
        double x = na == 1 ? a->v[0] : a->v[k], y = nb == 1 ? b->v[0] : b->v[k];
        int rc = exi_binop(op, x, y, &out->v[k]);
        if (rc == BIN_COMPLEX) {
            ex_free(out);
            return exi_set_err(err, line, col,
                               "'%s' of the negative base %s with the non-integer exponent %.6g "
                               "gives a complex result (not supported)", exi_op_text[op],
                               exi_numstr(d1, sizeof d1, x), y);
        }
        if (rc == BIN_NANLOGIC) {
            ex_free(out);
            return exi_set_err(err, line, col, "NaN cannot be used as a logical value in '%s'",
                               exi_op_text[op]);
        }
    }
    return 0;
}

int exi_matmul(ExError *err, int line, int col, const ExVal *a, const ExVal *b, ExVal *out)
{
    char d1[32], d2[32];
    if (a->cols != b->rows)
        return exi_set_err(err, line, col,
                           "incompatible sizes %s and %s for '*' (inner dimensions must agree; "
                           "use '.*' for the element-wise product)",
                           exi_dimstr(d1, sizeof d1, a), exi_dimstr(d2, sizeof d2, b));
    if ((double)a->rows * a->cols * b->cols > MAX_MATMUL_WORK)
        return exi_set_err(err, line, col, "the product %s * %s is too large (limit %.0f "
                           "multiply-adds)", exi_dimstr(d1, sizeof d1, a),
                           exi_dimstr(d2, sizeof d2, b), MAX_MATMUL_WORK);
    if (exi_val_new(err, line, col, a->rows, b->cols, out))
        return -1;
    int n = a->cols, nc = b->cols;
    for (int i = 0; i < a->rows; i++)
        for (int j = 0; j < nc; j++) {
            double s = 0;
            for (int k = 0; k < n; k++)
                s += a->v[(long)i * n + k] * b->v[(long)k * nc + j];
            out->v[(long)i * nc + j] = s;
        }
    return 0;
}

/* a^p for a square matrix and a non-negative integer p, by squaring. */
int exi_matpow(ExError *err, int line, int col, const ExVal *a, double p, ExVal *out)
{
    ExVal base, acc, tmp;
    int n = a->rows;
    char d1[32], d2[32];
    /* squaring takes up to two products per bit of p */
    if (!isfinite(p) || (double)n * n * n * 2 * (floor(log2(p + 1)) + 1) > MAX_MATMUL_WORK)
        return exi_set_err(err, line, col, "the matrix power %s ^ %s is too large (limit %.0f "
                           "multiply-adds)", exi_dimstr(d1, sizeof d1, a),
                           exi_numstr(d2, sizeof d2, p), MAX_MATMUL_WORK);
    if (exi_val_new(err, line, col, n, n, &acc))
        return -1;
    for (long k = 0; k < (long)n * n; k++)
        acc.v[k] = k % (n + 1) == 0;
    if (ex_copy(&base, a)) {
        ex_free(&acc);
        return exi_set_err(err, line, col, "out of memory");
    }
    while (p > 0) {
        if (fmod(p, 2) == 1) {
            if (exi_matmul(err, line, col, &acc, &base, &tmp))
                goto fail;
            ex_free(&acc);
            acc = tmp;
        }
        p = floor(p / 2);
        if (p > 0) {
            if (exi_matmul(err, line, col, &base, &base, &tmp))
                goto fail;
            ex_free(&base);
            base = tmp;
        }
    }
    ex_free(&base);
    *out = acc;
    return 0;
fail:
    ex_free(&base);
    ex_free(&acc);
    return -1;
}

int exi_transpose(ExError *err, int line, int col, const ExVal *a, ExVal *out)
{
    if (exi_val_new(err, line, col, a->cols, a->rows, out))
        return -1;
    for (int r = 0; r < a->rows; r++)
        for (int c = 0; c < a->cols; c++)
            out->v[(long)c * a->rows + r] = a->v[(long)r * a->cols + c];
    return 0;
}

enum { R_SUM, R_PROD, R_MIN, R_MAX };

/* sum/prod/min/max along dim (1 down the columns, 2 along the rows; 0: the
 * first dimension that is not 1, as MATLAB picks it). */
static int reduce(ExError *err, int line, int col, const ExVal *a, int dim, int kind, ExVal *out)
{
    static const double init[] = { 0, 1, NAN, NAN };
    if (dim == 0 && a->rows == 0 && a->cols == 0) {
        if (kind == R_MIN || kind == R_MAX) {
            *out = EMPTY;
            return 0;
        }
        if (exi_val_new(err, line, col, 1, 1, out))
            return -1;
        out->v[0] = init[kind];
        return 0;
    }
    if (dim == 0)
        dim = a->rows != 1 ? 1 : 2;
    int len = dim == 1 ? a->rows : a->cols, cnt = dim == 1 ? a->cols : a->rows;
    if (len == 0 && (kind == R_MIN || kind == R_MAX)) {
        *out = EMPTY;
        return 0;
    }
    if (exi_val_new(err, line, col, dim == 1 ? 1 : a->rows, dim == 1 ? a->cols : 1, out))
        return -1;
    for (int j = 0; j < cnt; j++) {
        double acc = init[kind];
        for (int i = 0; i < len; i++) {
            double x = dim == 1 ? a->v[(long)i * a->cols + j] : a->v[(long)j * a->cols + i];
            switch (kind) {
            case R_SUM: acc += x; break;
            case R_PROD: acc *= x; break;
            case R_MIN: if (!isnan(x) && (isnan(acc) || x < acc)) acc = x; break;
            case R_MAX: if (!isnan(x) && (isnan(acc) || x > acc)) acc = x; break;
            }
        }
        out->v[j] = acc;
    }
    return 0;
}

/*==== built-in functions and constants ====*/

static int b_fail(Ev *ev, const Node *at, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int b_fail(Ev *ev, const Node *at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    exi_verr(ev->err, at->line, at->col, fmt, ap);
    va_end(ap);
    return -1;
}

/* Argument k (0-based) of b must be a scalar. */
static int scalar_arg(Ev *ev, const Node *at, const Builtin *b, const ExVal *a, int k, double *x)
{
    char d[32];
    if (numel(&a[k]) != 1)
        return b_fail(ev, at, "argument %d of '%s' must be a scalar, not %s", k + 1, b->name,
                      exi_dimstr(d, sizeof d, &a[k]));
    *x = a[k].v[0];
    return 0;
}

/* Like scalar_arg, and a positive integer (a dimension number). */
static int dim_arg(Ev *ev, const Node *at, const Builtin *b, const ExVal *a, int k, int *dim)
{
    char d[32];
    double x;
    if (scalar_arg(ev, at, b, a, k, &x))
        return -1;
    if (!(x >= 1 && x <= 1e9 && x == floor(x)))
        return b_fail(ev, at, "argument %d of '%s' must be a positive integer dimension, not %s",
                      k + 1, b->name, exi_numstr(d, sizeof d, x));
    *dim = (int)x;
    return 0;
}

enum { M_SQRT, M_SIN, M_COS, M_TAN, M_ASIN, M_ACOS, M_ATAN, M_SINH, M_COSH, M_TANH,
       M_EXP, M_LOG, M_LOG10, M_LOG2, M_ABS, M_SIGN, M_FLOOR, M_CEIL, M_ROUND, M_FIX };

double exi_map1(int tag, double x)
{
    switch (tag) {
    case M_SQRT: return sqrt(x);
    case M_SIN: return sin(x);
    case M_COS: return cos(x);
    case M_TAN: return tan(x);
    case M_ASIN: return asin(x);
    case M_ACOS: return acos(x);
    case M_ATAN: return atan(x);
    case M_SINH: return sinh(x);
    case M_COSH: return cosh(x);
    case M_TANH: return tanh(x);
    case M_EXP: return exp(x);
    case M_LOG: return log(x);
    case M_LOG10: return log10(x);
    case M_LOG2: return log2(x);
    case M_ABS: return fabs(x);
    case M_SIGN: return x > 0 ? 1 : x < 0 ? -1 : x;   /* keeps 0 and NaN */
    case M_FLOOR: return floor(x);
    case M_CEIL: return ceil(x);
    case M_ROUND: return round(x);   /* halves away from zero, like MATLAB */
    default: return trunc(x);        /* fix */
    }
}

static int fn_map1(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    char d[32];
    (void)na;
    long n = (long)a[0].rows * a[0].cols;
    for (long k = 0; k < n; k++) {
        double x = a[0].v[k];
        int bad = ((b->tag == M_SQRT || b->tag == M_LOG || b->tag == M_LOG10 ||
                    b->tag == M_LOG2) && x < 0) ||
                  ((b->tag == M_ASIN || b->tag == M_ACOS) && fabs(x) > 1);
        if (bad)
            return b_fail(ev, at, "%s(%s) would be complex (complex values are not supported)",
                          b->name, exi_numstr(d, sizeof d, x));
    }
    /* the argument is ours: transform it in place */
    *out = a[0];
    a[0] = EMPTY;
    for (long k = 0; k < n; k++)
        out->v[k] = exi_map1(b->tag, out->v[k]);
    return 0;
}

static int fn_map2(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    (void)na;
    return exi_elementwise(ev->err, at->line, at->col, b->tag, &a[0], &a[1], out);
}

/* min(v), max(v) reduce; min(a, b), max(a, b) compare element-wise. */
static int fn_minmax(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    if (na == 2)
        return exi_elementwise(ev->err, at->line, at->col, b->tag == R_MIN ? OP_MIN : OP_MAX,
                               &a[0], &a[1], out);
    return reduce(ev->err, at->line, at->col, &a[0], 0, b->tag, out);
}

static int fn_sumprod(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    int dim = 0;
    if (na == 2 && dim_arg(ev, at, b, a, 1, &dim))
        return -1;
    if (dim > 2)   /* along a third dimension nothing is combined */
        return ex_copy(out, &a[0]) ? b_fail(ev, at, "out of memory") : 0;
    return reduce(ev->err, at->line, at->col, &a[0], dim, b->tag, out);
}

int exi_make_scalar(Ev *ev, const Node *at, double x, ExVal *out)
{
    if (exi_val_new(ev->err, at->line, at->col, 1, 1, out))
        return -1;
    out->v[0] = x;
    return 0;
}

static int fn_numel(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    (void)na;
    double n = numel(&a[0]);
    if (b->tag == 1)   /* length: the longest dimension, 0 when empty */
        n = n == 0 ? 0 : (a[0].rows > a[0].cols ? a[0].rows : a[0].cols);
    return exi_make_scalar(ev, at, n, out);
}

static int fn_size(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    if (na == 2) {
        int dim = 0;
        if (dim_arg(ev, at, b, a, 1, &dim))
            return -1;
        return exi_make_scalar(ev, at, dim == 1 ? a[0].rows : dim == 2 ? a[0].cols : 1, out);
    }
    if (exi_val_new(ev->err, at->line, at->col, 1, 2, out))
        return -1;
    out->v[0] = a[0].rows;
    out->v[1] = a[0].cols;
    return 0;
}

/* The size arguments of zeros/ones/eye/inf/...: (), (n), ([r c]), (r, c). */
static int size_args(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na,
                     double *r, double *c)
{
    double d[2] = { 1, 1 };
    char buf[32];
    if (na == 1) {
        double n = numel(&a[0]);
        if (n != 1 && n != 2)
            return b_fail(ev, at, "the size argument of '%s' must be a scalar or [rows cols], not %s",
                          b->name, exi_dimstr(buf, sizeof buf, &a[0]));
        d[0] = a[0].v[0];
        d[1] = n == 2 ? a[0].v[1] : a[0].v[0];
    } else if (na == 2) {
        if (scalar_arg(ev, at, b, a, 0, &d[0]) || scalar_arg(ev, at, b, a, 1, &d[1]))
            return -1;
    }
    for (int k = 0; k < 2; k++) {
        if (isnan(d[k]) || d[k] != floor(d[k]))
            return b_fail(ev, at, "the sizes given to '%s' must be integers, not %s", b->name,
                          exi_numstr(buf, sizeof buf, d[k]));
        if (d[k] < 0)
            d[k] = 0;
    }
    *r = d[0];
    *c = d[1];
    return 0;
}

enum { F_ZEROS, F_ONES, F_EYE, F_PI, F_E, F_INF, F_NAN, F_TRUE, F_FALSE, F_EPS };

static int fn_fill(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    static const double val[] = { 0, 1, 0, 3.14159265358979323846, 2.71828182845904523536,
                                  INFINITY, NAN, 1, 0, DBL_EPSILON };
    double r = 0, c = 0;
    if (size_args(ev, at, b, a, na, &r, &c) || exi_val_new(ev->err, at->line, at->col, r, c, out))
        return -1;
    for (int i = 0; i < out->rows; i++)
        for (int j = 0; j < out->cols; j++)
            out->v[(long)i * out->cols + j] = b->tag == F_EYE ? (i == j) : val[b->tag];
    return 0;
}

static int fn_linspace(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    double x0 = 0, x1 = 0, n = 100;
    if (scalar_arg(ev, at, b, a, 0, &x0) || scalar_arg(ev, at, b, a, 1, &x1) ||
        (na == 3 && scalar_arg(ev, at, b, a, 2, &n)))
        return -1;
    if (isnan(n))
        return b_fail(ev, at, "the number of points of 'linspace' is NaN");
    n = n < 1 ? 0 : floor(n);
    if (exi_val_new(ev->err, at->line, at->col, 1, n, out))
        return -1;
    for (int k = 0; k < out->cols; k++)
        out->v[k] = k == out->cols - 1 ? x1 : x0 + (x1 - x0) * k / (n - 1);
    return 0;
}

/* Sorted by name only for the reader; lookups are linear (the list is short). */
static const Builtin builtins[] = {
    { "Inf", 0, 2, fn_fill, F_INF },
    { "NaN", 0, 2, fn_fill, F_NAN },
    { "abs", 1, 1, fn_map1, M_ABS },
    { "acos", 1, 1, fn_map1, M_ACOS },
    { "asin", 1, 1, fn_map1, M_ASIN },
    { "atan", 1, 1, fn_map1, M_ATAN },
    { "atan2", 2, 2, fn_map2, OP_ATAN2 },
    { "ceil", 1, 1, fn_map1, M_CEIL },
    { "cos", 1, 1, fn_map1, M_COS },
    { "cosh", 1, 1, fn_map1, M_COSH },
    { "e", 0, 2, fn_fill, F_E },
    { "eps", 0, 2, fn_fill, F_EPS },
    { "exp", 1, 1, fn_map1, M_EXP },
    { "eye", 0, 2, fn_fill, F_EYE },
    { "false", 0, 2, fn_fill, F_FALSE },
    { "fix", 1, 1, fn_map1, M_FIX },
    { "floor", 1, 1, fn_map1, M_FLOOR },
    { "hypot", 2, 2, fn_map2, OP_HYPOT },
    { "inf", 0, 2, fn_fill, F_INF },
    { "length", 1, 1, fn_numel, 1 },
    { "linspace", 2, 3, fn_linspace, 0 },
    { "log", 1, 1, fn_map1, M_LOG },
    { "log10", 1, 1, fn_map1, M_LOG10 },
    { "log2", 1, 1, fn_map1, M_LOG2 },
    { "max", 1, 2, fn_minmax, R_MAX },
    { "min", 1, 2, fn_minmax, R_MIN },
    { "mod", 2, 2, fn_map2, OP_MOD },
    { "nan", 0, 2, fn_fill, F_NAN },
    { "numel", 1, 1, fn_numel, 0 },
    { "ones", 0, 2, fn_fill, F_ONES },
    { "pi", 0, 2, fn_fill, F_PI },
    { "prod", 1, 2, fn_sumprod, R_PROD },
    { "rem", 2, 2, fn_map2, OP_REM },
    { "round", 1, 1, fn_map1, M_ROUND },
    { "sign", 1, 1, fn_map1, M_SIGN },
    { "sin", 1, 1, fn_map1, M_SIN },
    { "sinh", 1, 1, fn_map1, M_SINH },
    { "size", 1, 2, fn_size, 0 },
    { "sqrt", 1, 1, fn_map1, M_SQRT },
    { "sum", 1, 2, fn_sumprod, R_SUM },
    { "tan", 1, 1, fn_map1, M_TAN },
    { "tanh", 1, 1, fn_map1, M_TANH },
    { "true", 0, 2, fn_fill, F_TRUE },
    { "zeros", 0, 2, fn_fill, F_ZEROS },
};
#define N_BUILTINS ((int)(sizeof builtins / sizeof builtins[0]))

int exi_builtin_scalar(const Builtin *b, int na, int *tag)
{
    *tag = b->tag;
    if (b->fn == fn_map1 && na == 1)
        return EXI_S1;
    if (b->fn == fn_map2 && na == 2)
        return EXI_S2;
    if (b->fn == fn_minmax) {
        *tag = b->tag == R_MIN ? OP_MIN : OP_MAX;
        return na == 2 ? EXI_S2 : EXI_SID;    /* min or max of one scalar is itself */
    }
    return 0;
}

const Builtin *exi_builtin_find(const char *name)
{
    for (int k = 0; k < N_BUILTINS; k++)
        if (strcmp(builtins[k].name, name) == 0)
            return &builtins[k];
    return NULL;
}

const char *ex_suggest(const ExScope *s, const char *name)
{
    int n = N_BUILTINS;
    for (const ExScope *p = s; p; p = p->parent)
        n += p->n;
    const char **cand = malloc((size_t)n * sizeof *cand);
    if (!cand || !name) {
        free(cand);
        return NULL;
    }
    int k = 0;
    for (const ExScope *p = s; p; p = p->parent)
        for (int j = 0; j < p->n; j++)
            cand[k++] = p->names[j];
    for (int j = 0; j < N_BUILTINS; j++)
        cand[k++] = builtins[j].name;
    const char *best = diag_nearest(name, cand, k);
    free(cand);
    return best;
}
