/* expr_int.h: the insides of the expression language, shared by expr.c
 * (lexer, parser, evaluator, scripts) and expr_fn.c (values, scopes,
 * operations, built-ins).  Private to those two files: nothing else includes
 * it, and the contract for the rest of flange stays expr.h.  Names visible
 * across the two files carry the prefix exi_.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_EXPR_INT_H
#define FLANGE_EXPR_INT_H

#include "expr.h"

#include <stdarg.h>
#include <stddef.h>

/* Largest array an expression may create: zeros(1e6) or 1:inf must fail
 * with a message, not exhaust memory. */
#define MAX_ELEMS 10000000.0
/* Largest total of the intermediate results one evaluation may hold at once:
 * without it, nesting ones(1e7,1)+(ones(1e7,1)+(...)) keeps one large value
 * per level alive. */
#define MAX_HELD (4 * MAX_ELEMS)

static const ExVal EMPTY = { 0, 0, NULL };

static inline int is_alpha(int c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}
static inline int is_digit(int c) { return c >= '0' && c <= '9'; }
static inline int is_alnum(int c) { return is_alpha(c) || is_digit(c); }

/*---- expr_fn.c: errors and values ----*/

/* Fill e with the message and its 1-based position; both return -1. */
int exi_verr(ExError *e, int line, int col, const char *fmt, va_list ap);
int exi_set_err(ExError *e, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static inline double numel(const ExVal *v) { return (double)v->rows * v->cols; }

/* Element k of a in MATLAB's column-major order. */
static inline double at_colmajor(const ExVal *a, long k)
{
    long r = k % a->rows, c = k / a->rows;
    return a->v[r * a->cols + c];
}

/* "RxC" of v into buf, for messages; returns buf. */
const char *exi_dimstr(char *buf, size_t n, const ExVal *v);
/* x into buf as MATLAB prints it (NaN, Inf, -Inf); returns buf. */
const char *exi_numstr(char *buf, size_t n, double x);
/* A new r x c value (uninitialised); 0 or -1 with err at line:col. */
int exi_val_new(ExError *err, int line, int col, double r, double c, ExVal *out);

/*---- expr_fn.c: scopes ----*/

struct ExScope {
    const ExScope *parent;
    int     n, cap;
    char  **names;   /* insertion order, for ex_scope_name */
    ExVal  *vals;
    int    *slot;    /* open-addressing hash of index + 1; 0 is free */
    int     hcap;    /* power of two, at least twice n */
};

/* Index of name among s's own variables (not the parents'), or -1. */
int exi_scope_find(const ExScope *s, const char *name);
/* Store *v under name in s, taking its data (v is left empty).  0 or -1. */
int exi_scope_put(ExScope *s, const char *name, ExVal *v);

/*---- token kinds, which are also the operators of the operations ----*/

enum {
    T_EOF, T_NL, T_NUM, T_NAME,
    T_LP, T_RP, T_LB, T_RB, T_COMMA, T_SEMI, T_COLON, T_ASSIGN,
    T_PLUS, T_MINUS, T_STAR, T_SLASH, T_BSLASH, T_CARET,
    T_ESTAR, T_ESLASH, T_EBSLASH, T_ECARET, T_QUOTE, T_EQUOTE,
    T_EQ, T_NE, T_LT, T_LE, T_GT, T_GE, T_AND, T_OR, T_ANDAND, T_OROR, T_NOT,
    /* built-in functions that share the element-wise machinery */
    OP_ATAN2, OP_HYPOT, OP_MOD, OP_REM, OP_MIN, OP_MAX, OP_COUNT
};

/* How each operator (and OP_ built-in) is spelled in messages. */
extern const char *const exi_op_text[OP_COUNT];

/*---- syntax tree (built by expr.c's parser) ----*/

enum { N_NUM, N_NAME, N_CALL, N_END, N_ALL, N_UNARY, N_BINARY, N_TRANS, N_RANGE, N_MATRIX };

typedef struct Node Node;
struct Node {
    int     kind, op;
    int     line, col;     /* the operator or name: where errors point */
    int     sline, scol;   /* the node's first token */
    int     depth;
    double  num;
    const char *name;      /* N_NAME, N_CALL */
    Node  **kid;
    int     nkid;
    int    *rowlen;        /* N_MATRIX: elements per row */
    int     nrow;
};

/*---- expr_fn.c: element-wise and matrix operations ----*/

/* Each returns 0, or -1 with err at line:col; out is the caller's. */

/* a op b element by element (op a T_ or OP_ kind); a scalar is broadcast. */
int exi_elementwise(ExError *err, int line, int col, int op, const ExVal *a,
                    const ExVal *b, ExVal *out);
/* The matrix product a * b. */
int exi_matmul(ExError *err, int line, int col, const ExVal *a, const ExVal *b, ExVal *out);
/* a^p for a square matrix and a non-negative integer p. */
int exi_matpow(ExError *err, int line, int col, const ExVal *a, double p, ExVal *out);
/* a' (real values: the plain transpose). */
int exi_transpose(ExError *err, int line, int col, const ExVal *a, ExVal *out);

/*---- expr_fn.c: built-in functions and constants ----*/

typedef struct Ev {
    const ExScope *s;
    ExError *err;
    double held;   /* elements of results kept while a sibling is evaluated */
} Ev;

typedef struct Builtin Builtin;
typedef int (*BuiltinFn)(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out);
struct Builtin {
    const char *name;
    int amin, amax;
    BuiltinFn fn;
    int tag;
};

/* The built-in called name, or NULL. */
const Builtin *exi_builtin_find(const char *name);

/*---- scalar forms, for compiled programs (expr_prog.c) ----*/

enum { BIN_OK, BIN_COMPLEX, BIN_NANLOGIC };
/* x op y for an operator (T_ kind) or OP_ built-in: BIN_OK with *r, or why not. */
int exi_binop(int op, double x, double y, double *r);
/* Built-in function of one argument by its tag (see exi_builtin_scalar). */
double exi_map1(int tag, double x);
/* How built-in b works on na scalar arguments: EXI_S1 (exi_map1(tag, x)),
 * EXI_S2 (exi_binop(tag, x, y)), EXI_SID (the argument itself), or 0 when it
 * has no scalar form (zeros, size, linspace, ...). */
enum { EXI_S1 = 1, EXI_S2, EXI_SID };
int exi_builtin_scalar(const Builtin *b, int na, int *tag);

/*---- expr.c: parsing and evaluating trees, for compiled programs ----*/

typedef struct ExiTree ExiTree;
/* One expression parsed; its root in *root, valid until exi_tree_free.
 * NULL with err filled. */
ExiTree *exi_parse(const char *text, const Node **root, ExError *err);
void     exi_tree_free(ExiTree *t);
/* Evaluate subtree n in scope s; `end` inside it stands for end_n (when
 * end_n >= 0: the extent of the vector it indexes).  0 or -1 with err. */
int      exi_eval_node(const ExScope *s, const Node *n, long end_n, ExVal *out, ExError *err);
/* The 1x1 value x; 0 or -1 with the error at `at`. */
int exi_make_scalar(Ev *ev, const Node *at, double x, ExVal *out);

#endif
