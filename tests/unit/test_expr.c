/* test_expr.c: the expression language (src/expr.c): values of every operator
 * and function against closed forms, MATLAB's precedence and whitespace rules,
 * matrix building, ranges, indexing, scripts, scopes, and every error path
 * with its message and position.
 * SPDX-License-Identifier: MIT */
#include "expr.h"
#include "minitest.h"

#include <stdlib.h>
#include <time.h>

static const ExVal BAD = { -1, -1, NULL };

/* The value of text in s; BAD (and a note on stderr) when evaluation fails. */
static ExVal ev(const ExScope *s, const char *text)
{
    ExVal v;
    ExError e;
    if (ex_eval(s, text, &v, &e)) {
        fprintf(stderr, "  ex_eval(\"%s\") failed: %d:%d: %s\n", text, e.line, e.col, e.msg);
        return BAD;
    }
    return v;
}

/* The scalar value of text; NaN (and a note) when it fails or is not 1x1. */
static double sc(const ExScope *s, const char *text)
{
    ExVal v = ev(s, text);
    double x = NAN;
    if (v.rows == 1 && v.cols == 1)
        x = v.v[0];
    else if (v.rows >= 0)
        fprintf(stderr, "  \"%s\" is %dx%d, not a scalar\n", text, v.rows, v.cols);
    if (v.rows >= 0)
        ex_free(&v);
    return x;
}

/* Is text NaN (and not an error)? */
static int is_nan(const ExScope *s, const char *text)
{
    ExVal v = ev(s, text);
    int ok = v.rows == 1 && v.cols == 1 && isnan(v.v[0]);
    if (v.rows >= 0)
        ex_free(&v);
    return ok;
}

/* Does text evaluate to the r x c matrix want (row-major) within tol? */
static int mat_is(const ExScope *s, const char *text, int r, int c, const double *want, double tol)
{
    ExVal v = ev(s, text);
    if (v.rows < 0)
        return 0;
    int ok = v.rows == r && v.cols == c;
    if (!ok)
        fprintf(stderr, "  \"%s\" is %dx%d, expected %dx%d\n", text, v.rows, v.cols, r, c);
    for (int k = 0; ok && k < r * c; k++)
        if (!(fabs(v.v[k] - want[k]) <= tol || (v.v[k] == want[k]))) {
            fprintf(stderr, "  \"%s\" element %d is %.17g, expected %.17g\n", text, k, v.v[k], want[k]);
            ok = 0;
        }
    ex_free(&v);
    return ok;
}
#define MAT(s, text, r, c, ...) mat_is(s, text, r, c, (const double[]){ __VA_ARGS__ }, 1e-12)

/* Only the size of the result. */
static int size_is(const ExScope *s, const char *text, int r, int c)
{
    ExVal v = ev(s, text);
    if (v.rows < 0)
        return 0;
    int ok = v.rows == r && v.cols == c;
    if (!ok)
        fprintf(stderr, "  \"%s\" is %dx%d, expected %dx%d\n", text, v.rows, v.cols, r, c);
    ex_free(&v);
    return ok;
}

static int err_check(int rc, const ExError *e, const char *text, const char *frag, int line, int col)
{
    if (rc == 0) {
        fprintf(stderr, "  \"%s\" succeeded, expected the error \"%s\"\n", text, frag);
        return 0;
    }
    if (!strstr(e->msg, frag) || e->line != line || e->col != col) {
        fprintf(stderr, "  \"%s\": got %d:%d \"%s\", expected %d:%d \"...%s...\"\n", text,
                e->line, e->col, e->msg, line, col, frag);
        return 0;
    }
    return 1;
}

/* Does ex_eval fail with a message containing frag at line:col? */
static int err_is(const ExScope *s, const char *text, const char *frag, int line, int col)
{
    ExVal v;
    ExError e;
    int rc = ex_eval(s, text, &v, &e);
    if (rc == 0)
        ex_free(&v);
    return err_check(rc, &e, text, frag, line, col);
}

/* Does ex_run fail so in a fresh scope? */
static int run_err_is(const char *text, const char *frag, int line, int col)
{
    ExScope *s = ex_scope_new(NULL);
    ExError e;
    int ok = err_check(ex_run(s, text, &e), &e, text, frag, line, col);
    ex_scope_free(s);
    return ok;
}

static void set_vec(ExScope *s, const char *name, int r, int c, const double *x)
{
    ExVal v = { r, c, (double *)x };
    CHECK(ex_scope_set(s, name, &v) == 0);
}

static void test_literals(void)
{
    CHECK_NEAR(sc(NULL, "1"), 1, 0);
    CHECK_NEAR(sc(NULL, "1.5"), 1.5, 0);
    CHECK_NEAR(sc(NULL, ".5"), 0.5, 0);
    CHECK_NEAR(sc(NULL, "5."), 5, 0);
    CHECK_NEAR(sc(NULL, "1.e2"), 100, 0);
    CHECK_NEAR(sc(NULL, "1e-3"), 0.001, 0);
    CHECK_NEAR(sc(NULL, "2E+4"), 20000, 0);
    CHECK_NEAR(sc(NULL, "2.5e2"), 250, 0);
    CHECK_NEAR(sc(NULL, ".25E1"), 2.5, 0);
    CHECK_NEAR(sc(NULL, "  42  "), 42, 0);
    CHECK_NEAR(sc(NULL, "0.014;"), 0.014, 0);       /* a script-style trailing ';' */
    CHECK_NEAR(sc(NULL, "7 % comment"), 7, 0);
    CHECK_NEAR(sc(NULL, "pi"), 3.14159265358979323846, 1e-15);
    CHECK_NEAR(sc(NULL, "e"), 2.71828182845904523536, 1e-15);
    CHECK_NEAR(sc(NULL, "eps"), 2.220446049250313e-16, 1e-30);
    CHECK(isinf(sc(NULL, "inf")) && sc(NULL, "inf") > 0);
    CHECK(isinf(sc(NULL, "Inf")) && sc(NULL, "-Inf") < 0);
    CHECK(is_nan(NULL, "nan"));
    CHECK(is_nan(NULL, "NaN"));
    CHECK_NEAR(sc(NULL, "true"), 1, 0);
    CHECK_NEAR(sc(NULL, "false"), 0, 0);
    CHECK(sc(NULL, "1e400") == INFINITY);      /* overflow is Inf, as in MATLAB */
    CHECK(MAT(NULL, "pi(2)", 2, 2, M_PI, M_PI, M_PI, M_PI));
    CHECK(MAT(NULL, "nan(1,2) == 0", 1, 2, 0, 0));
    CHECK(MAT(NULL, "true(1,3)", 1, 3, 1, 1, 1));
}

static void test_operators(void)
{
    CHECK_NEAR(sc(NULL, "2 + 3"), 5, 0);
    CHECK_NEAR(sc(NULL, "2 - 3"), -1, 0);
    CHECK_NEAR(sc(NULL, "2 * 3"), 6, 0);
    CHECK_NEAR(sc(NULL, "3 / 4"), 0.75, 0);
    CHECK_NEAR(sc(NULL, "4 \\ 3"), 0.75, 0);
    CHECK_NEAR(sc(NULL, "2 ^ 10"), 1024, 0);
    CHECK_NEAR(sc(NULL, "2 ^ 0.5"), sqrt(2), 1e-15);
    CHECK_NEAR(sc(NULL, "(-8) ^ 2"), 64, 0);
    CHECK_NEAR(sc(NULL, "(-2) ^ -1"), -0.5, 0);
    CHECK(sc(NULL, "1/0") == INFINITY);
    CHECK(sc(NULL, "-1/0") == -INFINITY);
    CHECK(is_nan(NULL, "0/0"));
    CHECK(MAT(NULL, "[1 2 3] + 1", 1, 3, 2, 3, 4));
    CHECK(MAT(NULL, "10 - [1 2 3]", 1, 3, 9, 8, 7));
    CHECK(MAT(NULL, "[1 2 3] + [10 20 30]", 1, 3, 11, 22, 33));
    CHECK(MAT(NULL, "[1 2 3] .* [4 5 6]", 1, 3, 4, 10, 18));
    CHECK(MAT(NULL, "[1 2 3] ./ [4 5 6]", 1, 3, 0.25, 0.4, 0.5));
    CHECK(MAT(NULL, "[4 5 6] .\\ [1 2 3]", 1, 3, 0.25, 0.4, 0.5));
    CHECK(MAT(NULL, "[1 2 3] .^ 2", 1, 3, 1, 4, 9));
    CHECK(MAT(NULL, "2 .^ [1 2 3]", 1, 3, 2, 4, 8));
    CHECK(MAT(NULL, "[1 2 3] .^ [3 2 1]", 1, 3, 1, 4, 3));
    CHECK(MAT(NULL, "[2 4] * 3", 1, 2, 6, 12));
    CHECK(MAT(NULL, "3 * [2 4]", 1, 2, 6, 12));
    CHECK(MAT(NULL, "[2 4] / 2", 1, 2, 1, 2));
    CHECK(MAT(NULL, "2 \\ [2 4]", 1, 2, 1, 2));
    CHECK(MAT(NULL, "1 ./ [1 2 4]", 1, 3, 1, 0.5, 0.25));
    /* matrix product against the hand-computed one */
    CHECK(MAT(NULL, "[1 2; 3 4] * [5 6; 7 8]", 2, 2, 19, 22, 43, 50));
    CHECK(MAT(NULL, "[1 2 3] * [4; 5; 6]", 1, 1, 32));
    CHECK(MAT(NULL, "[1; 2] * [3 4]", 2, 2, 3, 4, 6, 8));
    CHECK(MAT(NULL, "[1 2; 3 4] * [1; 1]", 2, 1, 3, 7));
    CHECK(size_is(NULL, "zeros(2, 0) * zeros(0, 3)", 2, 3));
    CHECK(MAT(NULL, "zeros(2, 0) * zeros(0, 2)", 2, 2, 0, 0, 0, 0));
    /* matrix power by repeated product; ^0 is the identity */
    CHECK(MAT(NULL, "[1 1; 1 0] ^ 10", 2, 2, 89, 55, 55, 34));
    CHECK(MAT(NULL, "[1 2; 3 4] ^ 2", 2, 2, 7, 10, 15, 22));
    CHECK(MAT(NULL, "[1 2; 3 4] ^ 0", 2, 2, 1, 0, 0, 1));
    CHECK(MAT(NULL, "[2 0; 0 3] ^ 3", 2, 2, 8, 0, 0, 27));
    /* transpose */
    CHECK(MAT(NULL, "[1 2 3]'", 3, 1, 1, 2, 3));
    CHECK(MAT(NULL, "[1 2; 3 4]'", 2, 2, 1, 3, 2, 4));
    CHECK(MAT(NULL, "[1 2; 3 4].'", 2, 2, 1, 3, 2, 4));
    CHECK(MAT(NULL, "[1 2 3]''", 1, 3, 1, 2, 3));
    CHECK(MAT(NULL, "[1 2 3; 4 5 6]'", 3, 2, 1, 4, 2, 5, 3, 6));
    /* unary */
    CHECK_NEAR(sc(NULL, "-3"), -3, 0);
    CHECK_NEAR(sc(NULL, "+3"), 3, 0);
    CHECK_NEAR(sc(NULL, "--3"), 3, 0);
    CHECK_NEAR(sc(NULL, "- -3"), 3, 0);
    CHECK_NEAR(sc(NULL, "2*-3"), -6, 0);
    CHECK_NEAR(sc(NULL, "2 - -3"), 5, 0);
    CHECK(MAT(NULL, "-[1 -2]", 1, 2, -1, 2));
    /* comparisons give 0/1, element-wise */
    CHECK(MAT(NULL, "[1 2 3] == 2", 1, 3, 0, 1, 0));
    CHECK(MAT(NULL, "[1 2 3] ~= 2", 1, 3, 1, 0, 1));
    CHECK(MAT(NULL, "[1 2 3] != 2", 1, 3, 1, 0, 1));
    CHECK(MAT(NULL, "[1 2 3] < 2", 1, 3, 1, 0, 0));
    CHECK(MAT(NULL, "[1 2 3] <= 2", 1, 3, 1, 1, 0));
    CHECK(MAT(NULL, "[1 2 3] > 2", 1, 3, 0, 0, 1));
    CHECK(MAT(NULL, "[1 2 3] >= 2", 1, 3, 0, 1, 1));
    CHECK(MAT(NULL, "[1 2 3] == [3 2 1]", 1, 3, 0, 1, 0));
    CHECK_NEAR(sc(NULL, "nan == nan"), 0, 0);
    CHECK_NEAR(sc(NULL, "nan ~= nan"), 1, 0);
    /* logical */
    CHECK(MAT(NULL, "[1 0 1 0] & [1 1 0 0]", 1, 4, 1, 0, 0, 0));
    CHECK(MAT(NULL, "[1 0 1 0] | [1 1 0 0]", 1, 4, 1, 1, 1, 0));
    CHECK(MAT(NULL, "~[1 0 2 -1]", 1, 4, 0, 1, 0, 0));
    CHECK(MAT(NULL, "![1 0]", 1, 2, 0, 1));
    CHECK_NEAR(sc(NULL, "1 && 2"), 1, 0);
    CHECK_NEAR(sc(NULL, "1 && 0"), 0, 0);
    CHECK_NEAR(sc(NULL, "0 || 0"), 0, 0);
    CHECK_NEAR(sc(NULL, "0 || -1"), 1, 0);
    /* short circuit: the right side is not evaluated at all */
    CHECK_NEAR(sc(NULL, "0 && undefined_name"), 0, 0);
    CHECK_NEAR(sc(NULL, "1 || [1 2 3]"), 1, 0);
    CHECK(err_is(NULL, "1 && undefined_name", "unknown name 'undefined_name'", 1, 6));
}

static void test_precedence(void)
{
    CHECK_NEAR(sc(NULL, "-2^2"), -4, 0);
    CHECK_NEAR(sc(NULL, "-2^-2"), -0.25, 0);
    CHECK_NEAR(sc(NULL, "2^-1"), 0.5, 0);
    CHECK_NEAR(sc(NULL, "2^+1"), 2, 0);
    CHECK_NEAR(sc(NULL, "2^-1*4"), 2, 0);           /* (2^-1)*4 */
    CHECK_NEAR(sc(NULL, "2^3^2"), 64, 0);           /* left to right */
    CHECK_NEAR(sc(NULL, "1-2-3"), -4, 0);
    CHECK_NEAR(sc(NULL, "2/2/2"), 0.5, 0);
    CHECK_NEAR(sc(NULL, "1+2*3"), 7, 0);
    CHECK_NEAR(sc(NULL, "(1+2)*3"), 9, 0);
    CHECK_NEAR(sc(NULL, "2*3^2"), 18, 0);
    CHECK_NEAR(sc(NULL, "-3*2+1"), -5, 0);
    CHECK_NEAR(sc(NULL, "12/3*2"), 8, 0);
    CHECK_NEAR(sc(NULL, "1 + 2 == 3"), 1, 0);
    CHECK_NEAR(sc(NULL, "3 > 2 > 1"), 0, 0);        /* (3>2) > 1 */
    CHECK_NEAR(sc(NULL, "~0 == 1"), 1, 0);          /* (~0) == 1 */
    CHECK_NEAR(sc(NULL, "~1 + 1"), 1, 0);           /* (~1) + 1 */
    CHECK_NEAR(sc(NULL, "1 | 0 & 0"), 1, 0);        /* & binds tighter than | */
    CHECK_NEAR(sc(NULL, "0 & 1 | 1"), 1, 0);
    CHECK_NEAR(sc(NULL, "1 || 0 && 0"), 1, 0);      /* && binds tighter than || */
    CHECK_NEAR(sc(NULL, "1 < 2 & 2 < 3"), 1, 0);
    CHECK_NEAR(sc(NULL, "2^3'"), 8, 0);
    CHECK(MAT(NULL, "1:3+1", 1, 4, 1, 2, 3, 4));   /* : below + */
    CHECK(MAT(NULL, "1:2:3 == 3", 1, 2, 0, 1));    /* : above == */
    CHECK(MAT(NULL, "-[1 2]'", 2, 1, -1, -2));
    CHECK(MAT(NULL, "[1 2]'.^2", 2, 1, 1, 4));
    CHECK(MAT(NULL, "2*[1 2]'", 2, 1, 2, 4));
    CHECK_NEAR(sc(NULL, "((((((((((1))))))))))"), 1, 0);
}

static void test_matrices(void)
{
    ExScope *s = ex_scope_new(NULL);
    const double v3[] = { 1, 2, 3 }, c2[] = { 7, 8 };
    set_vec(s, "a", 1, 1, (const double[]){ 4 });
    set_vec(s, "b", 1, 1, (const double[]){ 5 });
    set_vec(s, "v", 1, 3, v3);
    set_vec(s, "c", 2, 1, c2);
    CHECK(MAT(s, "[1 2 3]", 1, 3, 1, 2, 3));
    CHECK(MAT(s, "[1, 2, 3]", 1, 3, 1, 2, 3));
    CHECK(MAT(s, "[1,2,3]", 1, 3, 1, 2, 3));
    CHECK(MAT(s, "[1;2;3]", 3, 1, 1, 2, 3));
    CHECK(MAT(s, "[1 2; 3 4]", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(s, "[ 1 2 ; 3 4 ]", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(s, "[1 2\n3 4]", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(s, "[\n 1 2\n 3 4\n]", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(s, "[1 2;\n 3 4]", 2, 2, 1, 2, 3, 4));   /* ';' then newline: one break */
    CHECK(MAT(s, "[1 2 ...\n 3 4]", 1, 4, 1, 2, 3, 4)); /* continuation joins */
    CHECK(MAT(s, "[1 2 % first row\n 3 4]", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(s, "[1, 2, ]", 1, 2, 1, 2));
    CHECK(MAT(s, "[1; 2;]", 2, 1, 1, 2));
    CHECK(MAT(s, "[a b]", 1, 2, 4, 5));
    CHECK(MAT(s, "[a, b; b a]", 2, 2, 4, 5, 5, 4));
    CHECK(MAT(s, "[v 4]", 1, 4, 1, 2, 3, 4));
    CHECK(MAT(s, "[0 v]", 1, 4, 0, 1, 2, 3));
    CHECK(MAT(s, "[v v]", 1, 6, 1, 2, 3, 1, 2, 3));
    CHECK(MAT(s, "[v; v]", 2, 3, 1, 2, 3, 1, 2, 3));
    CHECK(MAT(s, "[v; 4 5 6]", 2, 3, 1, 2, 3, 4, 5, 6));
    CHECK(MAT(s, "[c c]", 2, 2, 7, 7, 8, 8));
    CHECK(MAT(s, "[c; 9]", 3, 1, 7, 8, 9));
    CHECK(MAT(s, "[c [1 2; 3 4]]", 2, 3, 7, 1, 2, 8, 3, 4));
    CHECK(MAT(s, "[[1 2]; [3 4]]", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(s, "[[1; 2] [3; 4]]", 2, 2, 1, 3, 2, 4));
    CHECK(MAT(s, "[[1 2; 3 4], [5; 6]; 7 8 9]", 3, 3, 1, 2, 5, 3, 4, 6, 7, 8, 9));
    CHECK(MAT(s, "[v', v']", 3, 2, 1, 1, 2, 2, 3, 3));
    CHECK(MAT(s, "[[] 1 []]", 1, 1, 1));   /* empty blocks drop out */
    CHECK(MAT(s, "[[]; v]", 1, 3, 1, 2, 3));
    CHECK(MAT(s, "[1:3; 4:6]", 2, 3, 1, 2, 3, 4, 5, 6));
    CHECK(size_is(s, "[]", 0, 0));
    CHECK(size_is(s, "[ ]", 0, 0));
    CHECK(size_is(s, "[[] []]", 0, 0));
    CHECK(size_is(s, "[zeros(1, 0)]", 1, 0));
    ex_scope_free(s);
}

static void test_whitespace_rule(void)
{
    ExScope *s = ex_scope_new(NULL);
    set_vec(s, "a", 1, 1, (const double[]){ 4 });
    set_vec(s, "b", 1, 1, (const double[]){ 5 });
    set_vec(s, "v", 1, 3, (const double[]){ 1, 2, 3 });
    CHECK(MAT(s, "[1 -2]", 1, 2, 1, -2));
    CHECK(MAT(s, "[1 - 2]", 1, 1, -1));
    CHECK(MAT(s, "[1-2]", 1, 1, -1));
    CHECK(MAT(s, "[1- 2]", 1, 1, -1));
    CHECK(MAT(s, "[1 -  2]", 1, 1, -1));
    CHECK(MAT(s, "[1 +2]", 1, 2, 1, 2));
    CHECK(MAT(s, "[1 + 2]", 1, 1, 3));
    CHECK(MAT(s, "[a -b]", 1, 2, 4, -5));
    CHECK(MAT(s, "[a - b]", 1, 1, -1));
    CHECK(MAT(s, "[a-b]", 1, 1, -1));
    CHECK(MAT(s, "[a -b + 1]", 1, 2, 4, -4));
    CHECK(MAT(s, "[1 - -2]", 1, 1, 3));
    CHECK(MAT(s, "[-1 -2]", 1, 2, -1, -2));
    CHECK(MAT(s, "[a' -b']", 1, 2, 4, -5));
    CHECK(MAT(s, "[v' v']", 3, 2, 1, 1, 2, 2, 3, 3));
    CHECK(MAT(s, "[a ~b]", 1, 2, 4, 0));
    CHECK(MAT(s, "[a ~= b]", 1, 1, 1));
    CHECK(MAT(s, "[a * b]", 1, 1, 20));
    CHECK(MAT(s, "[a *b]", 1, 1, 20));
    CHECK(MAT(s, "[a ^ 2]", 1, 1, 16));
    CHECK(MAT(s, "[a :3:10]", 1, 3, 4, 7, 10));
    CHECK(MAT(s, "[a (1)]", 1, 2, 4, 1));      /* blank before '(': a new element */
    CHECK(MAT(s, "[v(2) -v(1)]", 1, 2, 2, -1));
    CHECK(MAT(s, "[v(1 -1+2)]", 1, 1, 2));     /* inside ( ) blanks do not separate */
    CHECK(MAT(s, "[(1 -2)]", 1, 1, -1));
    CHECK(MAT(s, "[abs(1 -3) 1]", 1, 2, 2, 1));
    CHECK(MAT(s, "[1 .5]", 1, 2, 1, 0.5));
    CHECK(MAT(s, "[1\t-2]", 1, 2, 1, -2));     /* tab is a blank */
    /* outside brackets blanks never matter */
    CHECK_NEAR(sc(s, "a -b"), -1, 0);
    CHECK_NEAR(sc(s, "1 -2"), -1, 0);
    CHECK(MAT(s, "v '", 3, 1, 1, 2, 3));
    ex_scope_free(s);
}

static void test_ranges(void)
{
    CHECK(MAT(NULL, "1:5", 1, 5, 1, 2, 3, 4, 5));
    CHECK(MAT(NULL, "1:2:6", 1, 3, 1, 3, 5));
    CHECK(MAT(NULL, "5:-1:1", 1, 5, 5, 4, 3, 2, 1));
    CHECK(MAT(NULL, "-1:1", 1, 3, -1, 0, 1));
    CHECK(MAT(NULL, "0.5:2", 1, 2, 0.5, 1.5));
    CHECK(MAT(NULL, "(1:3)'", 3, 1, 1, 2, 3));
    CHECK(MAT(NULL, "3:3", 1, 1, 3));
    CHECK(size_is(NULL, "1:0", 1, 0));
    CHECK(size_is(NULL, "5:1", 1, 0));
    CHECK(size_is(NULL, "1:-1:5", 1, 0));
    CHECK(size_is(NULL, "1:0:5", 1, 0));
    /* decimal steps count with a tolerance and end exactly on the bound */
    CHECK(MAT(NULL, "0:0.1:0.3", 1, 4, 0, 0.1, 0.2, 0.3));
    CHECK_NEAR(sc(NULL, "numel(0:0.1:1)"), 11, 0);
    CHECK_NEAR(sc(NULL, "max(0:0.1:0.3) == 0.3"), 1, 0);
    CHECK_NEAR(sc(NULL, "numel(0:pi/4:pi)"), 5, 0);
    CHECK_NEAR(sc(NULL, "sum(1:100)"), 5050, 0);
    CHECK(is_nan(NULL, "1:nan"));
}

static void test_indexing(void)
{
    ExScope *s = ex_scope_new(NULL);
    set_vec(s, "v", 1, 4, (const double[]){ 10, 20, 30, 40 });
    set_vec(s, "w", 3, 1, (const double[]){ 1, 2, 3 });
    set_vec(s, "M", 2, 3, (const double[]){ 1, 2, 3, 4, 5, 6 });
    set_vec(s, "x", 1, 1, (const double[]){ 7 });
    CHECK_NEAR(sc(s, "v(2)"), 20, 0);
    CHECK_NEAR(sc(s, "v(end)"), 40, 0);
    CHECK_NEAR(sc(s, "v(end-1)"), 30, 0);
    CHECK_NEAR(sc(s, "v(end/2)"), 20, 0);
    CHECK(MAT(s, "v(2:3)", 1, 2, 20, 30));
    CHECK(MAT(s, "v(2:end)", 1, 3, 20, 30, 40));
    CHECK(MAT(s, "v(end:-1:1)", 1, 4, 40, 30, 20, 10));
    CHECK(MAT(s, "v([4 1 1])", 1, 3, 40, 10, 10));
    CHECK(MAT(s, "v([1; 2])", 1, 2, 10, 20));   /* a vector keeps its orientation */
    CHECK(MAT(s, "w([1 3])", 2, 1, 1, 3));
    CHECK(MAT(s, "v(:)", 4, 1, 10, 20, 30, 40));
    CHECK(MAT(s, "v(:)'", 1, 4, 10, 20, 30, 40));
    CHECK(size_is(s, "v([])", 1, 0));
    CHECK(MAT(s, "v()", 1, 4, 10, 20, 30, 40));
    CHECK_NEAR(sc(s, "M(1,2)"), 2, 0);
    CHECK_NEAR(sc(s, "M(2,3)"), 6, 0);
    CHECK_NEAR(sc(s, "M(end,end)"), 6, 0);
    CHECK_NEAR(sc(s, "M(end,1)"), 4, 0);
    CHECK_NEAR(sc(s, "M(1,end)"), 3, 0);
    CHECK(MAT(s, "M(:,1)", 2, 1, 1, 4));
    CHECK(MAT(s, "M(2,:)", 1, 3, 4, 5, 6));
    CHECK(MAT(s, "M(:,:)", 2, 3, 1, 2, 3, 4, 5, 6));
    CHECK(MAT(s, "M(:,[3 1])", 2, 2, 3, 1, 6, 4));
    CHECK(MAT(s, "M([2 1],2:3)", 2, 2, 5, 6, 2, 3));
    /* linear indexing is column-major, as in MATLAB */
    CHECK_NEAR(sc(s, "M(2)"), 4, 0);
    CHECK_NEAR(sc(s, "M(3)"), 2, 0);
    CHECK_NEAR(sc(s, "M(end)"), 6, 0);
    CHECK(MAT(s, "M(:)", 6, 1, 1, 4, 2, 5, 3, 6));
    CHECK(MAT(s, "M([1 2])", 1, 2, 1, 4));
    CHECK(MAT(s, "M([1 2; 3 4])", 2, 2, 1, 4, 2, 5));   /* matrix source: index shape */
    CHECK(MAT(s, "x([1 1 1])", 1, 3, 7, 7, 7));
    CHECK(MAT(s, "x([1; 1])", 2, 1, 7, 7));
    CHECK_NEAR(sc(s, "x(1)"), 7, 0);
    /* end refers to the innermost indexed variable, also through calls */
    CHECK_NEAR(sc(s, "v(w(end))"), 30, 0);
    CHECK_NEAR(sc(s, "v(min(end, 9))"), 40, 0);
    CHECK_NEAR(sc(s, "v(numel(w(2:end)))"), 20, 0);
    CHECK(MAT(s, "v([1 end])", 1, 2, 10, 40));
    CHECK_NEAR(sc(s, "M(end)+v(end)"), 46, 0);
    CHECK(MAT(s, "v(2:3)'", 2, 1, 20, 30));
    ex_scope_free(s);
}

static void test_functions(void)
{
    const double x = 0.3;
    CHECK_NEAR(sc(NULL, "sqrt(16)"), 4, 0);
    CHECK_NEAR(sc(NULL, "sin(0.3)"), sin(x), 1e-15);
    CHECK_NEAR(sc(NULL, "sin(pi/6)"), 0.5, 1e-15);
    CHECK_NEAR(sc(NULL, "cos(pi/3)"), 0.5, 1e-15);
    CHECK_NEAR(sc(NULL, "tan(pi/4)"), 1, 1e-15);
    CHECK_NEAR(sc(NULL, "asin(0.5)"), M_PI / 6, 1e-15);
    CHECK_NEAR(sc(NULL, "acos(0.5)"), M_PI / 3, 1e-15);
    CHECK_NEAR(sc(NULL, "atan(1)"), M_PI / 4, 1e-15);
    CHECK_NEAR(sc(NULL, "atan2(1, -1)"), 3 * M_PI / 4, 1e-15);
    CHECK_NEAR(sc(NULL, "atan2(-1, 0)"), -M_PI / 2, 1e-15);
    CHECK_NEAR(sc(NULL, "sinh(1)"), (M_E - 1 / M_E) / 2, 1e-15);
    CHECK_NEAR(sc(NULL, "cosh(1)"), (M_E + 1 / M_E) / 2, 1e-15);
    CHECK_NEAR(sc(NULL, "tanh(1)"), (M_E * M_E - 1) / (M_E * M_E + 1), 1e-15);
    CHECK_NEAR(sc(NULL, "exp(1)"), M_E, 1e-15);
    CHECK_NEAR(sc(NULL, "log(e^2)"), 2, 1e-15);
    CHECK_NEAR(sc(NULL, "log10(1000)"), 3, 1e-15);
    CHECK_NEAR(sc(NULL, "log2(1024)"), 10, 0);
    CHECK(sc(NULL, "log(0)") == -INFINITY);
    CHECK_NEAR(sc(NULL, "abs(-2.5)"), 2.5, 0);
    CHECK(MAT(NULL, "sign([-2 0 3])", 1, 3, -1, 0, 1));
    CHECK(MAT(NULL, "floor([-1.5 1.5])", 1, 2, -2, 1));
    CHECK(MAT(NULL, "ceil([-1.5 1.5])", 1, 2, -1, 2));
    CHECK(MAT(NULL, "round([-2.5 -1.4 0.5 2.5])", 1, 4, -3, -1, 1, 3));   /* halves away from 0 */
    CHECK(MAT(NULL, "fix([-2.7 2.7])", 1, 2, -2, 2));
    CHECK(MAT(NULL, "mod([5 -1 5 -5], [3 3 -3 -3])", 1, 4, 2, 2, -1, -2));
    CHECK(MAT(NULL, "rem([5 -1 5 -5], [3 3 -3 -3])", 1, 4, 2, -1, 2, -2));
    CHECK_NEAR(sc(NULL, "mod(5.5, 2)"), 1.5, 0);
    CHECK_NEAR(sc(NULL, "mod(7, 0)"), 7, 0);           /* mod(x, 0) is x */
    CHECK(is_nan(NULL, "rem(7, 0)"));                  /* rem(x, 0) is NaN */
    CHECK(MAT(NULL, "mod(0:4, 2)", 1, 5, 0, 1, 0, 1, 0));
    CHECK_NEAR(sc(NULL, "hypot(3, 4)"), 5, 0);
    CHECK(MAT(NULL, "hypot([3 5], [4 12])", 1, 2, 5, 13));
    CHECK(MAT(NULL, "sqrt([4 9; 16 25])", 2, 2, 2, 3, 4, 5));
    CHECK(MAT(NULL, "abs([-1 2; -3 4])", 2, 2, 1, 2, 3, 4));
    CHECK(MAT(NULL, "exp([0 1])", 1, 2, 1, M_E));
    /* min/max: one vector, a matrix by columns, two arguments broadcast */
    CHECK_NEAR(sc(NULL, "min([3 1 2])"), 1, 0);
    CHECK_NEAR(sc(NULL, "max([3 1 2])"), 3, 0);
    CHECK_NEAR(sc(NULL, "max([3; 7; 2])"), 7, 0);
    CHECK_NEAR(sc(NULL, "max([1 nan 3])"), 3, 0);      /* NaN is skipped */
    CHECK(is_nan(NULL, "max([nan nan])"));
    CHECK(MAT(NULL, "max([1 5; 4 2])", 1, 2, 4, 5));
    CHECK(MAT(NULL, "min([1 5; 4 2])", 1, 2, 1, 2));
    CHECK(MAT(NULL, "min([1 5 3], 2)", 1, 3, 1, 2, 2));
    CHECK(MAT(NULL, "max([1 5 3], [4 4 4])", 1, 3, 4, 5, 4));
    CHECK_NEAR(sc(NULL, "max(2, nan)"), 2, 0);
    CHECK_NEAR(sc(NULL, "min(4, 9)"), 4, 0);
    CHECK(size_is(NULL, "max([])", 0, 0));
    /* sum/prod */
    CHECK_NEAR(sc(NULL, "sum([1 2 3])"), 6, 0);
    CHECK_NEAR(sc(NULL, "sum([1; 2; 3])"), 6, 0);
    CHECK(MAT(NULL, "sum([1 2; 3 4])", 1, 2, 4, 6));
    CHECK(MAT(NULL, "sum([1 2; 3 4], 1)", 1, 2, 4, 6));
    CHECK(MAT(NULL, "sum([1 2; 3 4], 2)", 2, 1, 3, 7));
    CHECK(MAT(NULL, "sum([1 2 3], 1)", 1, 3, 1, 2, 3));
    CHECK_NEAR(sc(NULL, "sum([])"), 0, 0);
    CHECK_NEAR(sc(NULL, "prod([1 2 3 4])"), 24, 0);
    CHECK(MAT(NULL, "prod([1 2; 3 4])", 1, 2, 3, 8));
    CHECK(MAT(NULL, "prod([1 2; 3 4], 2)", 2, 1, 2, 12));
    CHECK_NEAR(sc(NULL, "prod([])"), 1, 0);
    /* sizes */
    CHECK_NEAR(sc(NULL, "numel([1 2; 3 4; 5 6])"), 6, 0);
    CHECK_NEAR(sc(NULL, "numel([])"), 0, 0);
    CHECK_NEAR(sc(NULL, "length([1 2; 3 4; 5 6])"), 3, 0);
    CHECK_NEAR(sc(NULL, "length(zeros(2, 7))"), 7, 0);
    CHECK_NEAR(sc(NULL, "length(zeros(3, 0))"), 0, 0);
    CHECK(MAT(NULL, "size([1 2 3; 4 5 6])", 1, 2, 2, 3));
    CHECK_NEAR(sc(NULL, "size([1 2 3; 4 5 6], 1)"), 2, 0);
    CHECK_NEAR(sc(NULL, "size([1 2 3; 4 5 6], 2)"), 3, 0);
    CHECK_NEAR(sc(NULL, "size([1 2 3; 4 5 6], 3)"), 1, 0);
    CHECK(MAT(NULL, "size([])", 1, 2, 0, 0));
    /* constructors */
    CHECK(MAT(NULL, "zeros(2)", 2, 2, 0, 0, 0, 0));
    CHECK(MAT(NULL, "zeros(1, 3)", 1, 3, 0, 0, 0));
    CHECK(MAT(NULL, "zeros([2 1])", 2, 1, 0, 0));
    CHECK(MAT(NULL, "zeros", 1, 1, 0));
    CHECK(MAT(NULL, "ones(2, 3)", 2, 3, 1, 1, 1, 1, 1, 1));
    CHECK(MAT(NULL, "ones(size([1 2 3]))", 1, 3, 1, 1, 1));
    CHECK(size_is(NULL, "ones(0)", 0, 0));
    CHECK(size_is(NULL, "zeros(-2, 3)", 0, 3));        /* negative sizes count as 0 */
    CHECK(MAT(NULL, "eye(3)", 3, 3, 1, 0, 0, 0, 1, 0, 0, 0, 1));
    CHECK(MAT(NULL, "eye(2, 3)", 2, 3, 1, 0, 0, 0, 1, 0));
    CHECK(MAT(NULL, "linspace(0, 1, 5)", 1, 5, 0, 0.25, 0.5, 0.75, 1));
    CHECK(MAT(NULL, "linspace(2, -2, 3)", 1, 3, 2, 0, -2));
    CHECK(MAT(NULL, "linspace(3, 7, 1)", 1, 1, 7));
    CHECK(size_is(NULL, "linspace(0, 1)", 1, 100));
    CHECK(size_is(NULL, "linspace(0, 1, 0)", 1, 0));
}

static void test_names(void)
{
    ExScope *s = ex_scope_new(NULL);
    CHECK(ex_scope_set_scalar(s, "machine.n_p", 4) == 0);
    CHECK(ex_scope_set_scalar(s, "a", 3) == 0);
    CHECK(ex_scope_set_scalar(s, "b", 2) == 0);
    set_vec(s, "x", 1, 3, (const double[]){ 1, 2, 4 });
    CHECK_NEAR(sc(s, "machine.n_p * 2"), 8, 0);
    CHECK_NEAR(sc(s, "machine.n_p^2"), 16, 0);
    CHECK(MAT(s, "x.*x", 1, 3, 1, 4, 16));
    CHECK(MAT(s, "x./2", 1, 3, 0.5, 1, 2));
    CHECK(MAT(s, "x.^2", 1, 3, 1, 4, 16));
    CHECK(MAT(s, "x.\\4", 1, 3, 4, 2, 1));
    CHECK(MAT(s, "x'", 3, 1, 1, 2, 4));
    CHECK(MAT(s, "x.'", 3, 1, 1, 2, 4));
    CHECK(MAT(s, "1./x", 1, 3, 1, 0.5, 0.25));
    CHECK(MAT(s, "2.^x", 1, 3, 2, 4, 16));
    CHECK(MAT(s, "2.*x", 1, 3, 2, 4, 8));
    CHECK_NEAR(sc(s, "a.*b"), 6, 0);
    CHECK_NEAR(sc(s, "a./b"), 1.5, 0);
    CHECK_NEAR(sc(s, "a.^b"), 9, 0);
    CHECK_NEAR(sc(s, "a'"), 3, 0);
    CHECK_NEAR(sc(s, "machine.n_p'"), 4, 0);
    CHECK_NEAR(sc(s, "1.5.*2"), 3, 0);
    /* a variable shadows a constant or function of the same name */
    CHECK(ex_scope_set_scalar(s, "e", 5) == 0);
    CHECK_NEAR(sc(s, "e"), 5, 0);
    CHECK_NEAR(sc(s, "exp(1)"), M_E, 1e-15);
    CHECK(ex_scope_set_scalar(s, "pi", 3) == 0);
    CHECK_NEAR(sc(s, "pi"), 3, 0);
    set_vec(s, "max", 1, 2, (const double[]){ 8, 9 });
    CHECK_NEAR(sc(s, "max(2)"), 9, 0);                 /* indexing, not the function */
    ex_scope_free(s);
}

static void test_scopes(void)
{
    ExScope *root = ex_scope_new(NULL), *mid = ex_scope_new(root), *leaf = ex_scope_new(mid);
    ExError e;
    CHECK(root && mid && leaf);
    CHECK(ex_scope_set_scalar(root, "J", 0.5) == 0);
    CHECK(ex_scope_set_scalar(root, "k", 10) == 0);
    CHECK(ex_scope_set_scalar(mid, "k", 20) == 0);      /* shadows root's k */
    CHECK(ex_scope_set_scalar(leaf, "d", 1) == 0);
    CHECK_NEAR(sc(leaf, "J + k + d"), 21.5, 0);
    CHECK_NEAR(sc(mid, "k"), 20, 0);
    CHECK_NEAR(sc(root, "k"), 10, 0);
    CHECK(err_is(root, "d", "unknown name 'd'", 1, 1));
    CHECK(ex_scope_get(leaf, "J") == ex_scope_get(root, "J"));
    CHECK(ex_scope_get(leaf, "nope") == NULL);
    CHECK(ex_scope_get(NULL, "J") == NULL);
    CHECK(ex_scope_count(root) == 2 && ex_scope_count(mid) == 1 && ex_scope_count(leaf) == 1);
    CHECK_STR(ex_scope_name(root, 0), "J");
    CHECK_STR(ex_scope_name(root, 1), "k");
    CHECK(ex_scope_name(root, 2) == NULL && ex_scope_name(root, -1) == NULL);
    /* a script in the leaf reads the parents and writes only the leaf */
    CHECK(ex_run(leaf, "k2 = 2*k\nJ = J*4", &e) == 0);
    CHECK_NEAR(ex_scope_get(leaf, "k2")->v[0], 40, 0);
    CHECK_NEAR(ex_scope_get(leaf, "J")->v[0], 2, 0);
    CHECK_NEAR(ex_scope_get(root, "J")->v[0], 0.5, 0);
    CHECK(ex_scope_count(leaf) == 3);
    /* replacing keeps the order and the count */
    CHECK(ex_scope_set_scalar(root, "J", 0.7) == 0);
    CHECK(ex_scope_count(root) == 2);
    CHECK_STR(ex_scope_name(root, 0), "J");
    CHECK_NEAR(ex_scope_get(root, "J")->v[0], 0.7, 0);
    /* set copies: the caller's buffer may change afterwards */
    double buf[2] = { 1, 2 };
    ExVal v = { 1, 2, buf };
    CHECK(ex_scope_set(root, "vec", &v) == 0);
    buf[0] = 99;
    CHECK(MAT(root, "vec", 1, 2, 1, 2));
    /* setting a variable from its own stored value is safe */
    CHECK(ex_scope_set(root, "vec", ex_scope_get(root, "vec")) == 0);
    CHECK(MAT(root, "vec", 1, 2, 1, 2));
    ExVal empty = { 0, 0, NULL };
    CHECK(ex_scope_set(root, "nothing", &empty) == 0);
    CHECK(size_is(root, "nothing", 0, 0));
    /* names that could never be referenced are refused */
    CHECK(ex_scope_set_scalar(root, "", 1) == -1);
    CHECK(ex_scope_set_scalar(root, "J motor", 1) == -1);
    CHECK(ex_scope_set_scalar(root, "2x", 1) == -1);
    CHECK(ex_scope_set_scalar(root, "a.", 1) == -1);
    CHECK(ex_scope_set_scalar(root, "end", 1) == -1);
    CHECK(ex_scope_set_scalar(root, NULL, 1) == -1);
    CHECK(ex_scope_set_scalar(NULL, "x", 1) == -1);
    ExVal broken = { 2, 2, NULL };
    CHECK(ex_scope_set(root, "broken", &broken) == -1);
    CHECK(ex_scope_set(root, "broken", NULL) == -1);
    CHECK(ex_scope_count(root) == 4);
    /* many variables: the hash table grows and lookups stay right */
    char name[32];
    int bad = 0;
    for (int k = 0; k < 3000; k++) {
        snprintf(name, sizeof name, "p%d", k);
        bad += ex_scope_set_scalar(mid, name, k) != 0;
    }
    for (int k = 0; k < 3000; k++) {
        snprintf(name, sizeof name, "p%d", k);
        const ExVal *p = ex_scope_get(leaf, name);
        bad += !p || p->v[0] != k;
    }
    CHECK(bad == 0);
    CHECK(ex_scope_count(mid) == 3001);
    ex_scope_free(leaf);
    ex_scope_free(mid);
    ex_scope_free(root);
    ex_scope_free(NULL);
    CHECK(ex_scope_count(NULL) == 0);
}

static void test_copy_free(void)
{
    double x[3] = { 1, 2, 3 };
    ExVal a = { 1, 3, x }, b, e = { 0, 0, NULL }, c;
    CHECK(ex_copy(&b, &a) == 0 && b.rows == 1 && b.cols == 3 && b.v != x && b.v[2] == 3);
    ex_free(&b);
    CHECK(b.v == NULL && b.rows == 0 && b.cols == 0);
    ex_free(&b);   /* twice is harmless */
    ex_free(NULL);
    CHECK(ex_copy(&c, &e) == 0 && c.v == NULL && c.rows == 0);
    ExVal neg = { -1, 2, x };
    CHECK(ex_copy(&c, &neg) == -1);
}

static void test_suggest(void)
{
    ExScope *root = ex_scope_new(NULL), *s = ex_scope_new(root);
    CHECK(ex_scope_set_scalar(root, "J_motor", 0.014) == 0);
    CHECK(ex_scope_set_scalar(s, "k_spring", 1e4) == 0);
    CHECK_STR(ex_suggest(s, "J_motr"), "J_motor");
    CHECK_STR(ex_suggest(s, "k_sprng"), "k_spring");
    CHECK_STR(ex_suggest(s, "sqr"), "sqrt");
    CHECK_STR(ex_suggest(s, "lenght"), "length");
    CHECK_STR(ex_suggest(NULL, "linspce"), "linspace");
    CHECK(ex_suggest(s, "completely_different") == NULL);
    CHECK(err_is(s, "2*J_motr", "unknown name 'J_motr' (did you mean 'J_motor'?)", 1, 3));
    CHECK(err_is(s, "sqr(2)", "unknown name 'sqr' (did you mean 'sqrt'?)", 1, 1));
    CHECK(err_is(s, "qqqqqqq + 1", "unknown name 'qqqqqqq'", 1, 1));
    ExVal v;
    ExError e;
    CHECK(ex_eval(s, "qqqqqqq", &v, &e) == -1 && strstr(e.msg, "did you mean") == NULL);
    ex_scope_free(s);
    ex_scope_free(root);
}

static void test_scripts(void)
{
    ExScope *s = ex_scope_new(NULL);
    ExError e;
    const char *script =
        "% mechanical_domain_init: drive parameters\n"
        "J_motor = 0.014;      % kg m^2\n"
        "\n"
        "   \n"
        "k_shaft = 2e4; d_shaft = 5   # Octave-style comment\n"
        "machine.n_p = 4, machine.R_s = 0.2;\n"
        "%{\n"
        "this = is (not parsed [\n"
        "%}\n"
        "ratio = 9.73 * ...   the rest of this line is a comment\n"
        "        2;\n"
        "T = [1 2 3\n"
        "     4 5 6];\n"
        "w_max = max(T(:)) / machine.n_p\n"
        "v = 1:3;\n"
        "v(2) = 7;\n"
        "v(end+1) = 9;\n"
        "v(6) = 1;\n"
        "M = zeros(2);\n"
        "M(1, :) = [5 6];\n"
        "M(:, 3) = [1; 2];\n"
        "G(2, 2) = 3;\n"
        "c = [1; 2]; c(4) = 4;\n"
        "k_shaft = k_shaft / 2;\n";
    CHECK(ex_run(s, script, &e) == 0);
    if (e.msg[0])
        fprintf(stderr, "  script: %d:%d %s\n", e.line, e.col, e.msg);
    CHECK_NEAR(sc(s, "J_motor"), 0.014, 0);
    CHECK_NEAR(sc(s, "k_shaft"), 1e4, 0);
    CHECK_NEAR(sc(s, "d_shaft"), 5, 0);
    CHECK_NEAR(sc(s, "machine.n_p"), 4, 0);
    CHECK_NEAR(sc(s, "machine.R_s"), 0.2, 0);
    CHECK_NEAR(sc(s, "ratio"), 19.46, 1e-12);
    CHECK(MAT(s, "T", 2, 3, 1, 2, 3, 4, 5, 6));
    CHECK_NEAR(sc(s, "w_max"), 1.5, 0);
    CHECK(MAT(s, "v", 1, 6, 1, 7, 3, 9, 0, 1));
    CHECK(MAT(s, "M", 2, 3, 5, 6, 1, 0, 0, 2));
    CHECK(MAT(s, "G", 2, 2, 0, 0, 0, 3));
    CHECK(MAT(s, "c", 4, 1, 1, 2, 0, 4));
    CHECK(ex_scope_get(s, "this") == NULL);
    CHECK(ex_scope_count(s) == 12);
    /* indexed assignment of matrices, ranges and linear indices */
    CHECK(ex_run(s, "A = [1 2; 3 4]; A(2, :) = 0; A(3) = 8\nB = 1:5; B([1 end]) = [10 50]\n"
                    "C = eye(2); C(:) = 1:4\nD = zeros(2,2); D(:, :) = 7", &e) == 0);
    CHECK(MAT(s, "A", 2, 2, 1, 8, 0, 0));   /* A(3) is row 1, column 2 */
    CHECK(MAT(s, "B", 1, 5, 10, 2, 3, 4, 50));
    CHECK(MAT(s, "C", 2, 2, 1, 3, 2, 4));   /* column-major fill */
    CHECK(MAT(s, "D", 2, 2, 7, 7, 7, 7));
    /* indices may read the variable being assigned; a failed assignment leaves it alone */
    CHECK(ex_run(s, "u = [3 1 2]; u(u(1)) = 9; u(u == 1) = 5", &e) == -1);
    CHECK(MAT(s, "u", 1, 3, 3, 1, 9));
    CHECK(e.line == 1 && strstr(e.msg, "index 0 into 'u'"));
    CHECK(ex_run(s, "u(2, 5) = [1 2]", &e) == -1);
    CHECK(MAT(s, "u", 1, 3, 3, 1, 9));
    /* a parent's variable is copied into the child scope, the parent keeps its own */
    ExScope *child = ex_scope_new(s);
    CHECK(ex_run(child, "u(1) = -1", &e) == 0);
    CHECK(MAT(child, "u", 1, 3, -1, 1, 9));
    CHECK(MAT(s, "u", 1, 3, 3, 1, 9));
    ex_scope_free(child);
    /* CRLF line ends and a script without a final newline */
    CHECK(ex_run(s, "p = 1;\r\nq = p + 1\r\n", &e) == 0);
    CHECK_NEAR(sc(s, "q"), 2, 0);
    CHECK(ex_run(s, "tau = 2.5; % Drehmoment in N\xc2\xb7m, \xc2\xb5s\n", &e) == 0);   /* UTF-8 comment */
    CHECK_NEAR(sc(s, "tau"), 2.5, 0);
    CHECK(ex_run(s, "", &e) == 0);
    CHECK(ex_run(s, "% only a comment", &e) == 0);
    CHECK(ex_run(s, "\n\n;;,\n", &e) == 0);
    ex_scope_free(s);
}

static void test_errors(void)
{
    ExScope *s = ex_scope_new(NULL);
    set_vec(s, "v", 1, 3, (const double[]){ 1, 2, 3 });
    set_vec(s, "M", 2, 2, (const double[]){ 1, 2, 3, 4 });
    /* syntax */
    CHECK(err_is(s, "(1 + 2", "expected ')' but found end of input", 1, 7));
    CHECK(err_is(s, "sin(1, 2", "expected ')'", 1, 9));
    CHECK(err_is(s, "sin(1 2)", "expected ')' but found number '2'", 1, 7));
    CHECK(err_is(s, "[1 2", "expected ']' but found end of input", 1, 5));
    CHECK(err_is(s, "[1 2)", "expected ']' but found ')'", 1, 5));
    CHECK(err_is(s, "1 + ]", "unexpected ']'", 1, 5));
    CHECK(err_is(s, "[1 2]]", "unexpected ']'", 1, 6));
    CHECK(err_is(s, "1 +", "unexpected end of input", 1, 4));
    CHECK(err_is(s, "1 2", "unexpected number '2'", 1, 3));
    CHECK(err_is(s, "v v", "unexpected name 'v'", 1, 3));
    CHECK(err_is(s, "*2", "unexpected '*'", 1, 1));
    CHECK(err_is(s, "[, 1]", "unexpected ','", 1, 2));
    CHECK(err_is(s, "[1,, 2]", "unexpected ','", 1, 4));
    CHECK(err_is(s, "[2pi]", "separate matrix elements", 1, 3));
    CHECK(err_is(s, "x = 3", "unexpected '=' (use '==' to compare)", 1, 3));
    CHECK(err_is(s, "1 = 3", "unexpected '='", 1, 3));
    CHECK(err_is(s, "", "empty expression", 1, 1));
    CHECK(err_is(s, "  % nothing", "empty expression", 1, 12));
    CHECK(err_is(s, "2e", "malformed number '2e'", 1, 1));
    CHECK(err_is(s, "1 + 3e+", "malformed number '3e+'", 1, 5));
    CHECK(err_is(s, "'abc'", "strings are not supported", 1, 1));
    CHECK(err_is(s, "[v 'abc']", "strings are not supported", 1, 4));
    CHECK(err_is(s, "1 + \"abc\"", "strings are not supported", 1, 5));
    CHECK(err_is(s, "{1, 2}", "cell arrays are not supported", 1, 1));
    CHECK(err_is(s, "2 @ 3", "unexpected character '@'", 1, 3));
    CHECK(err_is(s, "2 \x01 3", "unexpected byte 0x01", 1, 3));
    CHECK(err_is(s, "2 \xc2\xb7 3", "unexpected byte 0xC2", 1, 3));   /* a middle dot is no operator */
    CHECK(err_is(s, "v . 2", "unexpected '.'", 1, 3));
    CHECK(err_is(s, "v(2)(1)", "only a variable can be indexed", 1, 5));
    CHECK(err_is(s, "[1 2 3](1)", "only a variable can be indexed", 1, 8));
    CHECK(err_is(s, "linspace(0, 1)(end)", "only a variable can be indexed", 1, 15));
    CHECK(err_is(s, "1 + (2\n + 3)", "expected ')' but found end of line", 1, 7));
    CHECK(err_is(s, "end", "'end' is only allowed inside an index", 1, 1));
    CHECK(err_is(s, "v(1) + end", "'end' is only allowed inside an index", 1, 8));
    CHECK(err_is(s, "sin(end)", "'end' is only allowed inside an index", 1, 5));
    CHECK(err_is(s, "sum(:)", "':' alone is only allowed as an index", 1, 5));
    CHECK(err_is(s, "%{\nstill open\n", "unterminated block comment", 1, 1));
    /* nesting is bounded, never a stack overflow */
    {
        char deep[1300];
        memset(deep, '(', 600);
        deep[600] = '1';
        memset(deep + 601, ')', 600);
        deep[1201] = 0;
        CHECK(err_is(s, deep, "too deeply nested", 1, 201));
        char chain[8000];
        int n = 0;
        for (int k = 0; k < 1500; k++)
            n += snprintf(chain + n, sizeof chain - (size_t)n, "1+");
        chain[n - 1] = 0;
        CHECK(err_is(s, chain, "too deeply nested", 1, 2000));
        char neg[1200];
        memset(neg, '-', 1000);
        neg[1000] = '1';
        neg[1001] = 0;
        CHECK(err_is(s, neg, "too deeply nested", 1, 200));
    }
    /* names */
    CHECK(err_is(s, "v + w", "unknown name 'w' (did you mean 'v'?)", 1, 5));
    CHECK(err_is(s, "2 * foo_bar_baz", "unknown name 'foo_bar_baz'", 1, 5));
    /* argument counts */
    CHECK(err_is(s, "sin(1, 2)", "wrong number of arguments for 'sin': expected 1, got 2", 1, 1));
    CHECK(err_is(s, "1 + sin", "wrong number of arguments for 'sin': expected 1, got 0", 1, 5));
    CHECK(err_is(s, "atan2(1)", "'atan2': expected 2, got 1", 1, 1));
    CHECK(err_is(s, "max(1, 2, 3)", "'max': expected 1 to 2, got 3", 1, 1));
    CHECK(err_is(s, "zeros(1, 2, 3)", "'zeros': expected 0 to 2, got 3", 1, 1));
    CHECK(err_is(s, "linspace(1)", "'linspace': expected 2 to 3, got 1", 1, 1));
    CHECK(err_is(s, "sqrt()", "'sqrt': expected 1, got 0", 1, 1));
    /* bad function arguments */
    CHECK(err_is(s, "zeros(1.5)", "sizes given to 'zeros' must be integers", 1, 1));
    CHECK(err_is(s, "ones([1 2 3])", "size argument of 'ones' must be a scalar or [rows cols]", 1, 1));
    CHECK(err_is(s, "zeros(v, 2)", "argument 1 of 'zeros' must be a scalar, not 1x3", 1, 1));
    CHECK(err_is(s, "zeros(1e5)", "too large", 1, 1));
    CHECK(err_is(s, "ones(inf, 1)", "too large", 1, 1));
    CHECK(err_is(s, "linspace(v, 1)", "argument 1 of 'linspace' must be a scalar", 1, 1));
    CHECK(err_is(s, "linspace(0, 1, nan)", "number of points of 'linspace' is NaN", 1, 1));
    CHECK(err_is(s, "sum(M, 0)", "argument 2 of 'sum' must be a positive integer", 1, 1));
    CHECK(err_is(s, "size(M, 1.5)", "argument 2 of 'size' must be a positive integer", 1, 1));
    CHECK(err_is(s, "1 + sqrt(-4)", "sqrt(-4) would be complex", 1, 5));
    CHECK(err_is(s, "log([1 -1])", "log(-1) would be complex", 1, 1));
    CHECK(err_is(s, "log10(-1)", "log10(-1) would be complex", 1, 1));
    CHECK(err_is(s, "log2(-2)", "log2(-2) would be complex", 1, 1));
    CHECK(err_is(s, "asin(2)", "asin(2) would be complex", 1, 1));
    CHECK(err_is(s, "acos(-1.5)", "acos(-1.5) would be complex", 1, 1));
    /* sizes */
    CHECK(err_is(s, "[1 2 3] + [1 2]", "incompatible sizes 1x3 and 1x2 for '+'", 1, 9));
    CHECK(err_is(s, "v - [1; 2; 3]", "incompatible sizes 1x3 and 3x1 for '-'", 1, 3));
    CHECK(err_is(s, "v .* M", "incompatible sizes 1x3 and 2x2 for '.*'", 1, 3));
    CHECK(err_is(s, "v ./ [1 2]", "incompatible sizes 1x3 and 1x2 for './'", 1, 3));
    CHECK(err_is(s, "v .^ [1 2]", "for '.^'", 1, 3));
    CHECK(err_is(s, "v == [1 2]", "for '=='", 1, 3));
    CHECK(err_is(s, "v & [1 2]", "for '&'", 1, 3));
    CHECK(err_is(s, "[] + v", "incompatible sizes 0x0 and 1x3 for '+'", 1, 4));
    CHECK(err_is(s, "atan2(v, [1 2])", "incompatible sizes 1x3 and 1x2 for 'atan2'", 1, 1));
    CHECK(err_is(s, "max(v, [1 2])", "incompatible sizes 1x3 and 1x2 for 'max'", 1, 1));
    CHECK(err_is(s, "v * v", "incompatible sizes 1x3 and 1x3 for '*' (inner dimensions", 1, 3));
    CHECK(err_is(s, "M * [1 2]", "incompatible sizes 2x2 and 1x2 for '*'", 1, 3));
    CHECK(err_is(s, "[1 2; 3 4 5]", "incompatible sizes 1x2 and 1x3 for vertical concatenation", 1, 7));
    CHECK(err_is(s, "[M v]", "incompatible sizes 2x2 and 1x3 for horizontal concatenation", 1, 4));
    CHECK(err_is(s, "[v; M]", "incompatible sizes 1x3 and 2x2 for vertical", 1, 5));
    CHECK(err_is(s, "[1 2\n3]", "for vertical concatenation", 2, 1));
    /* division and power */
    CHECK(err_is(s, "1 / v", "matrix right division (1x1 / 1x3) is not supported", 1, 3));
    CHECK(err_is(s, "M / M", "use './' for element-wise division", 1, 3));
    CHECK(err_is(s, "M \\ v", "matrix left division (2x2 \\ 1x3) is not supported", 1, 3));
    CHECK(err_is(s, "v ^ 2", "'^' needs a square matrix and a scalar exponent, not 1x3 ^ 1x1", 1, 3));
    CHECK(err_is(s, "2 ^ M", "'^' needs a square matrix", 1, 3));
    CHECK(err_is(s, "M ^ -1", "matrix power with the exponent -1 is not supported", 1, 3));
    CHECK(err_is(s, "M ^ 0.5", "matrix power with the exponent 0.5", 1, 3));
    CHECK(err_is(s, "(-8) ^ (1/3)", "negative base -8 with the non-integer exponent", 1, 6));
    CHECK(err_is(s, "[-1 4] .^ 0.5", "'.^' of the negative base -1", 1, 8));
    /* logic */
    CHECK(err_is(s, "v && 1", "the operands of '&&' must be scalars, not 1x3", 1, 3));
    CHECK(err_is(s, "0 || []", "the operands of '||' must be scalars, not 0x0", 1, 3));
    CHECK(err_is(s, "nan && 1", "NaN cannot be used as a logical value in '&&'", 1, 5));
    CHECK(err_is(s, "[1 nan] | 1", "NaN cannot be used as a logical value in '|'", 1, 9));
    CHECK(err_is(s, "~nan", "NaN cannot be used as a logical value in '~'", 1, 1));
    /* ranges */
    CHECK(err_is(s, "1:inf", "has too many elements", 1, 2));
    CHECK(err_is(s, "0:1e-9:1", "has too many elements", 1, 2));
    CHECK(err_is(s, "v:5", "the bounds and step of ':' must be scalars, not 1x3", 1, 1));
    CHECK(err_is(s, "1:2:v", "must be scalars", 1, 5));
    /* indices */
    CHECK(err_is(s, "v(4)", "index 4 out of range for 'v' (1x3)", 1, 3));
    CHECK(err_is(s, "v(end+1)", "index 4 out of range for 'v' (1x3)", 1, 3));
    CHECK(err_is(s, "v([1 7])", "index 7 out of range for 'v'", 1, 3));
    CHECK(err_is(s, "v(0)", "index 0 into 'v' is not a positive integer (indices start at 1)", 1, 3));
    CHECK(err_is(s, "v(-1)", "index -1 into 'v' is not a positive integer", 1, 3));
    CHECK(err_is(s, "v(1.5)", "index 1.5 into 'v' is not a positive integer", 1, 3));
    CHECK(err_is(s, "v(nan)", "index NaN into 'v'", 1, 3));
    CHECK(err_is(s, "M(5)", "index 5 out of range for 'M' (2x2)", 1, 3));
    CHECK(err_is(s, "M(3, 1)", "row index 3 out of range for 'M' (2x2)", 1, 3));
    CHECK(err_is(s, "M(1, 3)", "column index 3 out of range for 'M' (2x2)", 1, 6));
    CHECK(err_is(s, "M(1, end + 1)", "column index 3 out of range", 1, 6));
    CHECK(err_is(s, "M(1, 1, 1)", "too many indices for 'M' (at most 2 are supported)", 1, 9));
    CHECK(err_is(s, "v(w)", "unknown name 'w'", 1, 3));
    /* positions count lines and columns of the text, tabs as one column */
    CHECK(err_is(s, "[1 2\n 3 4\n 5 v]", "for vertical concatenation", 3, 2));
    CHECK(err_is(s, "1 + ...\n  foo", "unknown name 'foo'", 2, 3));
    CHECK(err_is(s, "\t\tq", "unknown name 'q'", 1, 3));
    ex_scope_free(s);
}

static void test_script_errors(void)
{
    CHECK(run_err_is("a = 1\n  a == 2\n", "expected 'name = expression'", 2, 3));
    CHECK(run_err_is("a = 1;\nsin(a)\n", "expected 'name = expression'", 2, 1));
    CHECK(run_err_is("J_motor 0.014", "expected 'name = expression'", 1, 1));
    CHECK(run_err_is("3 = x", "expected 'name = expression'", 1, 1));
    CHECK(run_err_is("x", "expected 'name = expression'", 1, 1));
    CHECK(run_err_is("a = 1\nfor k = 1:3\n", "'for' statements are not supported", 2, 1));
    CHECK(run_err_is("if a > 1", "'if' statements are not supported", 1, 1));
    CHECK(run_err_is("end = 1", "'end' statements are not supported", 1, 1));
    CHECK(run_err_is("a = 1 2\n", "unexpected number '2' (statements end at", 1, 7));
    CHECK(run_err_is("a = \n", "unexpected end of line", 1, 5));
    CHECK(run_err_is("a = 1\nb = 2\nc = a +\nd = 3\n", "unexpected end of line", 3, 8));
    CHECK(run_err_is("a = 1\nb = a + c_x\n", "unknown name 'c_x'", 2, 9));
    CHECK(run_err_is("p = [1 2 ...\n 3] + [1 2]\n", "incompatible sizes 1x3 and 1x2 for '+'", 2, 5));
    CHECK(run_err_is("x = 1\n%{\nnever closed\n", "unterminated block comment", 2, 1));
    CHECK(run_err_is("x = 'str'\n", "strings are not supported", 1, 5));
    CHECK(run_err_is("v = [1 2 3];\nv(0) = 1", "index 0 into 'v' is not a positive integer", 2, 3));
    CHECK(run_err_is("v = [1 2 3];\nv(1:2) = [1 2 3]", "cannot assign 1x3 to 2 elements of 'v'", 2, 1));
    CHECK(run_err_is("M = eye(2);\nM(7) = 1", "a matrix cannot grow through a linear index", 2, 3));
    CHECK(run_err_is("M = eye(2);\nM(1, :) = [1 2 3]", "cannot assign 1x3 to 1x2 elements of 'M'", 2, 1));
    CHECK(run_err_is("v = 1:3;\nv(2) = []", "deleting elements with 'v(...) = []' is not supported", 2, 1));
    CHECK(run_err_is("v = 1:3;\nv() = 1", "an index is needed in 'v() = ...'", 2, 1));
    CHECK(run_err_is("v = 1:3;\nv(1, 1, 1) = 1", "too many indices for 'v'", 2, 9));
    CHECK(run_err_is("v(1e9) = 1", "too large", 1, 1));
    /* statements before the failing one have run; the ones after have not */
    ExScope *s = ex_scope_new(NULL);
    ExError e;
    CHECK(ex_run(s, "a = 1\nb = a +* 2\nc = 3\n", &e) == -1);
    CHECK(e.line == 2 && e.col == 8 && strstr(e.msg, "unexpected '*'"));
    CHECK(ex_scope_get(s, "a") != NULL && ex_scope_get(s, "c") == NULL);
    CHECK(ex_run(NULL, "a = 1", &e) == -1);
    CHECK(ex_run(s, NULL, &e) == -1);
    CHECK(ex_run(s, "a = 2", NULL) == 0);                 /* err may be NULL */
    ExVal v;
    CHECK(ex_eval(s, "zz", &v, NULL) == -1);
    CHECK(ex_eval(s, NULL, &v, &e) == -1);
    ex_scope_free(s);
}

/* A long script: linear in its length (timed loosely, printed for the record). */
static void test_long_script(void)
{
    enum { N = 4000 };
    size_t cap = (size_t)N * 64;
    char *text = malloc(cap);
    size_t n = 0;
    n += (size_t)snprintf(text + n, cap - n, "x0 = 1;\nacc = zeros(1, %d);\n", N);
    for (int k = 1; k < N; k++)
        n += (size_t)snprintf(text + n, cap - n, "x%d = x%d + 1; acc(%d) = x%d; %% line %d\n",
                              k, k - 1, k, k, k);
    ExScope *s = ex_scope_new(NULL);
    ExError e;
    clock_t t0 = clock();
    CHECK(ex_run(s, text, &e) == 0);
    double dt = (double)(clock() - t0) / CLOCKS_PER_SEC;
    char last[32];
    snprintf(last, sizeof last, "x%d", N - 1);
    CHECK_NEAR(sc(s, last), N, 0);
    /* acc(k) = x_k = k + 1 for k < N, acc(N) = 0 */
    CHECK_NEAR(sc(s, "sum(acc)"), (double)(N - 1) * N / 2 + (N - 1), 0);
    CHECK_NEAR(sc(s, "acc(end-1)"), N, 0);
    printf("long script: %d lines in %.3f s\n", N + 1, dt);
    ex_scope_free(s);
    free(text);
}

/* Inputs found by the expression fuzzer (tests/fuzz/fuzz_expr.c): each once
 * hung, allocated without bound or gave a wrong value. */
static void test_fuzz_regressions(void)
{
    ExScope *s = ex_scope_new(NULL);
    set_vec(s, "M", 2, 2, (const double[]){ 1, 2, 3, 4 });
    /* matrix power by squaring never reached p == 0 for p = Inf */
    CHECK(err_is(s, "M^inf", "matrix power with the exponent Inf is not supported", 1, 2));
    CHECK(err_is(s, "zeros(0)^Inf", "matrix power with the exponent Inf is not supported", 1, 9));
    /* products and powers whose work, not size, is unbounded */
    CHECK(err_is(s, "ones(3000)*ones(3000)",
                 "the product 3000x3000 * 3000x3000 is too large (limit 1000000000 multiply-adds)",
                 1, 11));
    CHECK(err_is(s, "ones(100)^1e300", "the matrix power 100x100 ^ 1e+300 is too large", 1, 10));
    CHECK(MAT(s, "M^2", 2, 2, 7, 10, 15, 22));
    /* ones(3)^p = 3^(p-1) ones(3) */
    CHECK(MAT(s, "ones(3)^40 / 3^39", 3, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1));
    /* a matrix literal held every element before checking the total size */
    CHECK(err_is(s, "[ones(1e7,1) ones(1e7,1)]", "concatenation result is too large", 1, 14));
    CHECK(err_is(s, "[ones(1,6e6); ones(1,6e6)]", "concatenation result is too large", 1, 15));
    CHECK(size_is(s, "[ones(1,5e6) ones(1,5e6)]", 1, 10000000));
    /* repeated indices asked for 1e14 writes into a 2x2 matrix */
    CHECK(run_err_is("a = [1 2; 3 4]; a(ones(1,4e3), ones(1,4e3)) = 1",
                     "indexed assignment to 4000x4000 elements of 'a' is too large", 1, 17));
    {
        ExScope *t = ex_scope_new(NULL);
        ExError e;
        CHECK(ex_run(t, "a = [1 2; 3 4]; a(ones(1,3), [2 2]) = 9", &e) == 0);
        CHECK(MAT(t, "a", 2, 2, 1, 9, 3, 4));
        ex_scope_free(t);
    }
    /* an infinite step: 0 * Inf made the only element NaN */
    CHECK(MAT(s, "1:inf:5", 1, 1, 1));
    CHECK(MAT(s, "5:-inf:1", 1, 1, 5));
    /* huge bounds with a small step: the tolerance counted rounding as elements */
    CHECK(MAT(s, "1e308:1e308", 1, 1, 1e308));
    CHECK_NEAR(sc(s, "numel(1e16:1:1e16+4)"), 5, 0);
    CHECK(MAT(s, "0:0.1:0.3", 1, 4, 0, 0.1, 0.2, 0.3));
    /* each nesting level kept an 80 MB operand alive (200 levels: 16 GB);
     * three held operands are fine, the fifth is refused */
    CHECK(size_is(s, "ones(1e7,1)+(ones(1e7,1)+(ones(1e7,1)+1))", 10000000, 1));
    CHECK(err_is(s, "ones(1e7,1)+(ones(1e7,1)+(ones(1e7,1)+(ones(1e7,1)+(ones(1e7,1)+1))))",
                 "intermediate results would hold more than 40000000 elements", 1, 58));
    CHECK(err_is(s, "max(ones(1e7,1), max(ones(1e7,1), max(ones(1e7,1), max(ones(1e7,1), "
                 "max(ones(1e7,1), 2)))))", "would hold more than 40000000 elements", 1, 78));
    /* the left side's count is released before the right side runs */
    CHECK_NEAR(sc(s, "sum((ones(1e7,1)+(ones(1e7,1)+1)) + (ones(1e7,1)+(ones(1e7,1)+1)))"),
               6e7, 0);
    ex_scope_free(s);
}

int main(void)
{
    test_literals();
    test_operators();
    test_precedence();
    test_matrices();
    test_whitespace_rule();
    test_ranges();
    test_indexing();
    test_functions();
    test_names();
    test_scopes();
    test_copy_free();
    test_suggest();
    test_scripts();
    test_errors();
    test_script_errors();
    test_long_script();
    test_fuzz_regressions();
    return MT_DONE();
}
