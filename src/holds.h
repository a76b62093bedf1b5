/* holds.h: held sets -- the traces of an earlier run kept under a label in an
 * output folder, drawn beside later runs.  One text file per label,
 * DIR/holds/<label>.hold, holding every scope of that run (format in
 * holds.c).  Held traces are matched to the current run by scope path, then
 * by plot label, then by column heading.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_HOLDS_H
#define FLANGE_HOLDS_H

#include <stddef.h>
#include <stdio.h>

#include "diag.h"
#include "trace.h"

typedef struct HeldSet {
    char     *label;
    char     *file;          /* DIR/holds/<encoded label>.hold               */
    char     *created;       /* "2025-05-01T10:00:00Z" (UTC)                  */
    int       n_scope;
    ScopeRec *scope;         /* with data; when listed only: path and n       */
} HeldSet;

/* A usable label: 1..80 bytes, no control characters, no '/'.  0 or -1 with
 * err. */
int  holds_check_label(const char *label, char *err, size_t errlen);
/* The file of label's held set in dir (free it): DIR/holds/<encoded>.hold. */
char *holds_file(const char *dir, const char *label);
/* The held set of scopes s[0..n) under label, as its file holds it, to f.
 * 0, or -1 on a write error. */
int  holds_format(const char *label, const ScopeRec *s, int n, FILE *f);
/* Keep scopes s[0..n) in DIR/holds/ under label, replacing a set of the same
 * label, atomically.  0 or -1 with err. */
int  holds_save(const char *dir, const char *label, const ScopeRec *s, int n,
                char *err, size_t errlen);
/* The held sets of dir, in natural order of their labels ("Run 2" before
 * "Run 10"), without the one labelled `skip` (may be NULL).  HOLDS_HEAD
 * reads only labels, creation times, scope paths and sample counts;
 * HOLDS_DATA everything; HOLDS_CHECK reads and checks everything but keeps
 * only what HOLDS_HEAD does.  A damaged file (cut short, altered, not a
 * regular file) is reported to d as a warning and left out, and so is every
 * copy of a label but the one in the file its label names.  0, or -1 when dir
 * cannot be read (reported). */
enum { HOLDS_HEAD, HOLDS_DATA, HOLDS_CHECK };
int  holds_load(const char *dir, int data, const char *skip, HeldSet **sets, int *n,
                DiagList *d);
void holds_free(HeldSet *sets, int n);
/* Remove the held set of that label (every file holding it); -1 with err
 * when there is none. */
int  holds_drop(const char *dir, const char *label, char *err, size_t errlen);
/* Remove every held set; *count (may be NULL) gets how many.  0 or -1. */
int  holds_clear(const char *dir, int *count, char *err, size_t errlen);

/* The held scope of the given path, or NULL. */
const ScopeRec *holds_scope(const HeldSet *h, const char *path);
/* Index of the plot labelled `label` in s, or -1. */
int  holds_plot(const ScopeRec *s, const char *label);
/* Warn (to d) about every held scope or plot that the current scopes no
 * longer have: those traces are not drawn.  Returns the number of warnings. */
int  holds_report_stale(const HeldSet *sets, int n, const ScopeRec *cur, int n_cur,
                        DiagList *d);

/* flange holds DIR [--drop LABEL | --clear]; argv[0] is the first argument
 * after the command name.  Exit codes: 0 done, 1 data error, 2 usage error. */
int  cmd_holds(int argc, char **argv);

#endif
