/* expr.h: the MATLAB-compatible expression language of parameters and init
 * scripts (DESIGN.md section 3).  Values are real matrices; a scalar is 1x1.
 * Variables live in scopes chained to a parent (model -> subsystem masks).
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_EXPR_H
#define FLANGE_EXPR_H

#include <stddef.h>

typedef struct ExVal {
    int     rows, cols;   /* 0x0 is the empty matrix [] */
    double *v;            /* rows*cols, row-major, malloc'ed, owned by the value */
} ExVal;

typedef struct ExError {
    char msg[512];        /* "unknown name 'J_motr' (did you mean 'J_motor'?)" */
    int  line, col;       /* 1-based position inside the evaluated text      */
} ExError;

typedef struct ExScope ExScope;

ExScope      *ex_scope_new(const ExScope *parent);   /* parent may be NULL  */
void          ex_scope_free(ExScope *s);
/* Set (copying v); replaces an existing variable of this scope. 0 or -1. */
int           ex_scope_set(ExScope *s, const char *name, const ExVal *v);
int           ex_scope_set_scalar(ExScope *s, const char *name, double x);
/* Look up through the parents; NULL if unknown. */
const ExVal  *ex_scope_get(const ExScope *s, const char *name);
/* Iterate the names of this scope only (not parents), for suggestions. */
int           ex_scope_count(const ExScope *s);
const char   *ex_scope_name(const ExScope *s, int k);

/* Evaluate one expression.  0 on success (out owned by the caller, free it
 * with ex_free), -1 with err filled. */
int  ex_eval(const ExScope *s, const char *text, ExVal *out, ExError *err);
/* Run a script of statements `name = expr;` / `name = expr` with `%` comments
 * and `...` continuations, assigning into s.  0 or -1 with err (line, col
 * within the script). */
int  ex_run(ExScope *s, const char *text, ExError *err);

/* An expression compiled once for fast evaluation over a vector input
 * named `var` of n elements (var(1) .. var(n); var alone when n is 1), the
 * rest of its names taken from s as they are now (they become constants).
 * The result is one number.  NULL with err (position in text) when the
 * text is not such an expression. */
typedef struct ExProg ExProg;
ExProg *ex_prog_new(const ExScope *s, const char *text, const char *var, int n, ExError *err);
/* The value for input u[0..n): no parsing, no allocation; NaN where a script
 * would stop with an error (sqrt(-1), NaN in a logical operation). */
double  ex_prog_eval(ExProg *p, const double *u);
void    ex_prog_free(ExProg *p);

void ex_free(ExVal *v);
int  ex_copy(ExVal *dst, const ExVal *src);  /* 0 or -1 (out of memory) */
/* The closest name to `name` among the scope chain's variables and the
 * built-in functions and constants, or NULL if none is close. */
const char *ex_suggest(const ExScope *s, const char *name);

#endif
