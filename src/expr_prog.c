/* expr_prog.c: expressions compiled once and evaluated fast, for blocks
 * that compute a formula of their input at every evaluation (Fcn).  The
 * parse tree of expr.c is turned into a small stack program over scalars:
 * every part that does not mention the input is evaluated once, by the tree
 * evaluator and with the whole language (model variables, indexing, sum,
 * matrix products), and becomes a constant; the parts that do become
 * instructions.  Evaluation then reads the input vector and touches only the
 * program's own stack: no parsing, no allocation, no error paths (what
 * would be an error in a script — sqrt(-1), NaN in a logical operation —
 * gives NaN).
 * SPDX-License-Identifier: MIT */
#include "expr_int.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum {
    P_CONST, P_IN,              /* push k / push u[arg]                       */
    P_NEG, P_NOT, P_FN1,        /* top = -top, ~top, map1(arg, top)           */
    P_ADD, P_SUB, P_MUL, P_DIV, /* the common binary operators, inline         */
    P_BIN,                      /* top2 = exi_binop(arg, top2, top)            */
};

typedef struct PIns { int op, arg; double k; } PIns;

struct ExProg {
    PIns   *code;
    int     n, cap;
    int     depth, max_depth;   /* while compiling */
    double *stack;
};

typedef struct Pc {             /* compile context */
    ExProg *p;
    const ExScope *s;
    const char *var;
    int n_in;
    ExError *err;
} Pc;

static int emit(Pc *c, const Node *at, int op, int arg, double k)
{
    ExProg *p = c->p;
    if (p->n == p->cap) {
        int cap = p->cap ? 2 * p->cap : 16;
        PIns *code = realloc(p->code, (size_t)cap * sizeof *code);
        if (!code)
            return exi_set_err(c->err, at->line, at->col, "out of memory");
        p->code = code;
        p->cap = cap;
    }
    p->code[p->n++] = (PIns){ op, arg, k };
    p->depth += op == P_CONST || op == P_IN ? 1 : op >= P_ADD ? -1 : 0;
    if (p->depth > p->max_depth)
        p->max_depth = p->depth;
    return 0;
}

static int is_var(const Pc *c, const Node *n)
{
    return (n->kind == N_NAME || n->kind == N_CALL) && strcmp(n->name, c->var) == 0;
}

/* Does subtree n mention the input? */
static int uses_var(const Pc *c, const Node *n)
{
    if (is_var(c, n))
        return 1;
    for (int k = 0; k < n->nkid; k++)
        if (uses_var(c, n->kid[k]))
            return 1;
    return 0;
}

static int fail_at(Pc *c, const Node *n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail_at(Pc *c, const Node *n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    exi_verr(c->err, n->sline, n->scol, fmt, ap);
    va_end(ap);
    return -1;
}

/* A part without the input: its value now, which must be a scalar. */
static int compile_const(Pc *c, const Node *n)
{
    ExVal v;
    if (exi_eval_node(c->s, n, -1, &v, c->err))
        return -1;
    if (v.rows * v.cols != 1) {
        int r = v.rows, k = v.cols;
        ex_free(&v);
        return fail_at(c, n, "this part is %dx%d: an expression of '%s' computes one number "
                       "(index vectors, as in K(2))", r, k, c->var);
    }
    double x = v.v[0];
    ex_free(&v);
    return emit(c, n, P_CONST, 0, x);
}

/* var(i): i is evaluated now, with `end` the input's width. */
static int compile_input(Pc *c, const Node *n)
{
    if (n->kind == N_NAME) {
        if (c->n_in == 1)
            return emit(c, n, P_IN, 0, 0);
        return fail_at(c, n, "'%s' has %d elements: use %s(1) .. %s(%d)", c->var, c->n_in,
                       c->var, c->var, c->n_in);
    }
    if (n->nkid != 1 || n->kid[0]->kind == N_ALL)
        return fail_at(c, n, "index '%s' with one number, as in %s(1)", c->var, c->var);
    const Node *ix = n->kid[0];
    if (uses_var(c, ix))
        return fail_at(c, ix, "an index of '%s' must not depend on '%s'", c->var, c->var);
    ExVal v;
    if (exi_eval_node(c->s, ix, c->n_in, &v, c->err))
        return -1;
    double k = v.rows * v.cols == 1 ? v.v[0] : NAN;
    int scalar = v.rows * v.cols == 1;
    ex_free(&v);
    if (!scalar)
        return fail_at(c, ix, "index '%s' with one number, as in %s(1)", c->var, c->var);
    if (!(k >= 1 && k <= c->n_in && k == floor(k)))
        return fail_at(c, ix, "index %g into '%s' is not one of 1 .. %d (the input's width)", k,
                       c->var, c->n_in);
    return emit(c, n, P_IN, (int)k - 1, 0);
}

static int compile(Pc *c, const Node *n);

static int compile_call(Pc *c, const Node *n)
{
    if (ex_scope_get(c->s, n->name))
        return fail_at(c, n, "an index of '%s' must not depend on '%s'", n->name, c->var);
    const Builtin *b = exi_builtin_find(n->name);
    int tag, kind = b ? exi_builtin_scalar(b, n->nkid, &tag) : 0;
    if (!kind)
        return fail_at(c, n, "'%s' cannot be applied to '%s' here: on the input, use operators "
                       "and functions of scalars (sin, sqrt, atan2, min, max, mod, ...)",
                       n->name, c->var);
    for (int k = 0; k < n->nkid; k++)
        if (compile(c, n->kid[k]))
            return -1;
    if (kind == EXI_S1)
        return emit(c, n, P_FN1, tag, 0);
    if (kind == EXI_S2)
        return emit(c, n, P_BIN, tag, 0);
    return 0;
}

static int compile_binary(Pc *c, const Node *n)
{
    if (compile(c, n->kid[0]) || compile(c, n->kid[1]))
        return -1;
    switch (n->op) {
    case T_PLUS: return emit(c, n, P_ADD, 0, 0);
    case T_MINUS: return emit(c, n, P_SUB, 0, 0);
    case T_STAR: case T_ESTAR: return emit(c, n, P_MUL, 0, 0);
    case T_SLASH: case T_ESLASH: return emit(c, n, P_DIV, 0, 0);
    case T_ANDAND: return emit(c, n, P_BIN, T_AND, 0);   /* scalars without side effects */
    case T_OROR: return emit(c, n, P_BIN, T_OR, 0);
    default: return emit(c, n, P_BIN, n->op, 0);
    }
}

static int compile(Pc *c, const Node *n)
{
    if (!uses_var(c, n))
        return compile_const(c, n);
    switch (n->kind) {
    case N_NAME:
        return compile_input(c, n);
    case N_CALL:
        return is_var(c, n) ? compile_input(c, n) : compile_call(c, n);
    case N_UNARY:
        if (compile(c, n->kid[0]))
            return -1;
        return n->op == T_MINUS ? emit(c, n, P_NEG, 0, 0) : n->op == T_NOT ? emit(c, n, P_NOT, 0, 0) : 0;
    case N_TRANS:                      /* of a scalar: itself */
        return compile(c, n->kid[0]);
    case N_BINARY:
        return compile_binary(c, n);
    case N_MATRIX:
        if (n->nkid == 1)
            return compile(c, n->kid[0]);
        return fail_at(c, n, "an expression of '%s' computes one number, not a matrix", c->var);
    }
    return fail_at(c, n, "a range or ':' cannot be computed from '%s'", c->var);
}

ExProg *ex_prog_new(const ExScope *s, const char *text, const char *var, int n, ExError *err)
{
    ExError dummy;
    const Node *root;
    if (!err)
        err = &dummy;
    ExiTree *tree = exi_parse(text, &root, err);
    if (!tree)
        return NULL;
    ExProg *p = calloc(1, sizeof *p);
    Pc c = { p, s, var, n, err };
    int rc = p ? compile(&c, root) : exi_set_err(err, 1, 1, "out of memory");
    exi_tree_free(tree);
    if (rc == 0 && !(p->stack = malloc((size_t)(p->max_depth + 1) * sizeof *p->stack)))
        rc = exi_set_err(err, 1, 1, "out of memory");
    if (rc) {
        ex_prog_free(p);
        return NULL;
    }
    return p;
}

void ex_prog_free(ExProg *p)
{
    if (!p)
        return;
    free(p->code);
    free(p->stack);
    free(p);
}

double ex_prog_eval(ExProg *p, const double *u)
{
    double *st = p->stack, r;
    int sp = 0;
    for (const PIns *i = p->code, *end = p->code + p->n; i < end; i++)
        switch (i->op) {
        case P_CONST: st[sp++] = i->k; break;
        case P_IN: st[sp++] = u[i->arg]; break;
        case P_NEG: st[sp - 1] = -st[sp - 1]; break;
        case P_NOT: st[sp - 1] = isnan(st[sp - 1]) ? NAN : st[sp - 1] == 0; break;
        case P_FN1: st[sp - 1] = exi_map1(i->arg, st[sp - 1]); break;
        case P_ADD: sp--; st[sp - 1] += st[sp]; break;
        case P_SUB: sp--; st[sp - 1] -= st[sp]; break;
        case P_MUL: sp--; st[sp - 1] *= st[sp]; break;
        case P_DIV: sp--; st[sp - 1] /= st[sp]; break;
        default:
            sp--;
            st[sp - 1] = exi_binop(i->arg, st[sp - 1], st[sp], &r) == BIN_OK ? r : NAN;
            break;
        }
    return st[0];
}
