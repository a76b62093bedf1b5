/* diag.h: diagnostics.  Every error names its place: `file:line:col: error: ...`
 * for positions in a file, `file: block 'Path' (blocks[3]): parameter 'J': ...`
 * for semantic errors.  Messages are printed as they are found (to the
 * DiagList's stream, stderr by default) and counted.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_DIAG_H
#define FLANGE_DIAG_H

#include <stdio.h>

typedef struct DiagList {
    FILE *out;          /* NULL means stderr */
    int   n_err, n_warn;
    int   quiet_warn;   /* 1: count warnings but do not print them (nor their hints) */
} DiagList;

/* file may be NULL; line/col 0 leave the position out. */
void diag_err(DiagList *d, const char *file, int line, int col,
              const char *fmt, ...) __attribute__((format(printf, 5, 6)));
void diag_warn(DiagList *d, const char *file, int line, int col,
               const char *fmt, ...) __attribute__((format(printf, 5, 6)));
/* A "  hint: ..." line after the last message (none when that message was
 * a warning left unprinted). */
void diag_hint(DiagList *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* printf arguments for a "%s%s%s" in a message: " (did you mean 'X'?)" when
 * near is a name, nothing when it is NULL. */
#define DIAG_DYM(near) (near) ? " (did you mean '" : "", (near) ? (near) : "", (near) ? "'?)" : ""

/* The closest of n candidate names to `name` (edit distance), or NULL when
 * none is close enough to be a likely typo. */
const char *diag_nearest(const char *name, const char *const *cand, int n);

#endif
