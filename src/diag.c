/* diag.c: printing and counting of diagnostics; typo suggestions.
 * SPDX-License-Identifier: MIT */
#include "diag.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Text from a user (names, paths, expressions) may hold control
 * characters: written as \xHH (C1 as \u0080..\u009F) so that no message
 * can act on the terminal or break its line. */
static void put_clean(FILE *f, const char *s)
{
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p < 0x20 || *p == 0x7f)
            fprintf(f, "\\x%02x", *p);
        else if (*p == 0xC2 && p[1] >= 0x80 && p[1] <= 0x9F)
            fprintf(f, "\\u%04x", *++p);
        else
            fputc(*p, f);
    }
}

static void vput_clean(FILE *f, const char *fmt, va_list ap)
{
    char small[1024], *buf = small;
    va_list aq;
    va_copy(aq, ap);
    int n = vsnprintf(small, sizeof small, fmt, aq);
    va_end(aq);
    if (n >= (int)sizeof small && (buf = malloc((size_t)n + 1)))
        vsnprintf(buf, (size_t)n + 1, fmt, ap);
    put_clean(f, buf ? buf : small);    /* out of memory: the message cut short */
    if (buf != small)
        free(buf);
}

/* The list whose last message was a warning left unprinted: its hints are
 * not printed either.  (A pointer here rather than a field, so that every
 * initialiser of DiagList stays as it is.) */
static const DiagList *muted;

static void emit(DiagList *d, const char *kind, const char *file, int line,
                 int col, const char *fmt, va_list ap)
{
    FILE *f = d && d->out ? d->out : stderr;
    if (file) {
        put_clean(f, file);
        if (line > 0 && col > 0)
            fprintf(f, ":%d:%d", line, col);
        else if (line > 0)
            fprintf(f, ":%d", line);
        fputs(": ", f);
    }
    fprintf(f, "%s: ", kind);
    vput_clean(f, fmt, ap);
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
    vput_clean(f, fmt, ap);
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
