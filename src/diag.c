/* diag.c: printing and counting of diagnostics; typo suggestions.
 * SPDX-License-Identifier: MIT */
#include "diag.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

/* The list whose last message was a warning left unprinted: its hints are
 * not printed either.  (A pointer here rather than a field, so that every
 * initialiser of DiagList stays as it is.) */
static const DiagList *muted;

static void emit(DiagList *d, const char *kind, const char *file, int line,
                 int col, const char *fmt, va_list ap)
{
    FILE *f = d && d->out ? d->out : stderr;
    if (file && line > 0 && col > 0)
        fprintf(f, "%s:%d:%d: ", file, line, col);
    else if (file && line > 0)
        fprintf(f, "%s:%d: ", file, line);
    else if (file)
        fprintf(f, "%s: ", file);
    fprintf(f, "%s: ", kind);
    vfprintf(f, fmt, ap);
    fputc('\n', f);
}

void diag_err(DiagList *d, const char *file, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    emit(d, "error", file, line, col, fmt, ap);
    va_end(ap);
    if (d)
        d->n_err++;
    if (muted == d)
        muted = NULL;
}

void diag_warn(DiagList *d, const char *file, int line, int col, const char *fmt, ...)
{
    if (d)
        d->n_warn++;
    muted = d && d->quiet_warn ? d : muted == d ? NULL : muted;
    if (d && d->quiet_warn)
        return;
    va_list ap;
    va_start(ap, fmt);
    emit(d, "warning", file, line, col, fmt, ap);
    va_end(ap);
}

void diag_hint(DiagList *d, const char *fmt, ...)
{
    if (d && d == muted)
        return;
    FILE *f = d && d->out ? d->out : stderr;
    va_list ap;
    va_start(ap, fmt);
    fputs("  hint: ", f);
    vfprintf(f, fmt, ap);
    fputc('\n', f);
    va_end(ap);
}

/* Levenshtein distance, case-insensitive; strings are short names. */
static int distance(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    if (la > 64 || lb > 64)
        return 1 << 20;
    int row[65];
    for (size_t j = 0; j <= lb; j++)
        row[j] = (int)j;
    for (size_t i = 1; i <= la; i++) {
        int diag = row[0];
        row[0] = (int)i;
        for (size_t j = 1; j <= lb; j++) {
            int ca = a[i - 1] | 0x20, cb = b[j - 1] | 0x20;
            int sub = diag + (ca != cb);
            int del = row[j] + 1, ins = row[j - 1] + 1;
            diag = row[j];
            row[j] = sub < del ? (sub < ins ? sub : ins) : (del < ins ? del : ins);
        }
    }
    return row[lb];
}

const char *diag_nearest(const char *name, const char *const *cand, int n)
{
    const char *best = NULL;
    int bd = 1 << 20;
    for (int k = 0; k < n; k++) {
        if (!cand[k])
            continue;
        int dk = distance(name, cand[k]);
        if (dk < bd) {
            bd = dk;
            best = cand[k];
        }
    }
    size_t len = strlen(name);
    int limit = len <= 3 ? 1 : len <= 6 ? 2 : 3;
    return bd <= limit ? best : NULL;
}
