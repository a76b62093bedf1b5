/* fuzz_expr.c: libFuzzer harness for the expression language (src/expr.h).
 * The input bytes are one text, run both as a script (ex_run, into a scope
 * whose parent holds a few variables) and as a single expression (ex_eval in
 * that scope, so names the script assigned are visible too).  A value that is
 * produced must have a sane shape; everything is freed, so LeakSanitizer sees
 * any leak.  Build and run: tests/fuzz/README.md, section "expression fuzzer".
 * SPDX-License-Identifier: MIT */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "expr.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The variables every input may use: a scalar, vectors, a matrix, a dotted name. */
static ExScope *base_scope(void)
{
    static const double row[3] = { 1, 2, 3 }, mat[4] = { 1, 2, 3, 4 }, col[2] = { 5, 6 };
    ExScope *s = ex_scope_new(NULL);
    if (!s)
        return NULL;
    ExVal r = { 1, 3, (double *)row }, m = { 2, 2, (double *)mat }, c = { 2, 1, (double *)col };
    ExVal empty = { 0, 0, NULL };
    if (ex_scope_set_scalar(s, "x", 2.5) || ex_scope_set(s, "v", &r) ||
        ex_scope_set(s, "M", &m) || ex_scope_set(s, "c", &c) || ex_scope_set(s, "E", &empty) ||
        ex_scope_set_scalar(s, "machine.p", 4) || ex_scope_set_scalar(s, "machine.J", 1e-3)) {
        ex_scope_free(s);
        return NULL;
    }
    return s;
}

/* A result that breaks the ExVal contract is a bug: crash so libFuzzer keeps it. */
static void check_val(const ExVal *v)
{
    if (v->rows < 0 || v->cols < 0 || (double)v->rows * v->cols > 1e7 ||
        ((double)v->rows * v->cols > 0 && !v->v))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* The language takes a NUL-terminated text; embedded NULs just end it early. */
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';

    ExScope *base = base_scope();
    ExScope *s = base ? ex_scope_new(base) : NULL;
    if (s) {
        ExError err;
        if (ex_run(s, text, &err) == 0) {
            for (int k = 0; k < ex_scope_count(s); k++) {
                const ExVal *v = ex_scope_get(s, ex_scope_name(s, k));
                if (!v)
                    abort();
                check_val(v);
            }
        } else if (err.line < 1 || err.col < 1 || !err.msg[0]) {
            abort();   /* every error must say what and where */
        }
        ExVal out;
        if (ex_eval(s, text, &out, &err) == 0) {
            check_val(&out);
            ex_free(&out);
        } else if (err.line < 1 || err.col < 1 || !err.msg[0]) {
            abort();
        }
    }
    ex_scope_free(s);
    ex_scope_free(base);
    free(text);
    return 0;
}
