/* report.h: what trace.c, holds.c, measure.c and output.c share, below all
 * of them: messages in a caller's buffer, turning such a message into a
 * diagnostic, and reading a regular file whole.
 * Messages put in an `err` buffer start with the file they are about:
 * "FILE: text" or "FILE:LINE:COL: text".
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_REPORT_H
#define FLANGE_REPORT_H

#include <stddef.h>

#include "diag.h"

/* printf into err (n bytes); nothing when err is NULL or n is 0. */
void  rep_seterr(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
/* Report a message "FILE: text", "FILE:LINE: text" or "FILE:LINE:COL: text"
 * as an error (warn = 0) or a warning placed at that file and position. */
void  rep_report(DiagList *d, int warn, const char *msg);
/* Open path for reading only if it is a regular file: a FIFO, device or
 * directory is refused at once instead of blocking the process.  The
 * descriptor (O_CLOEXEC, blocking), or -1 with err ("PATH: ..."). */
int   rep_open_regular(const char *path, char *err, size_t errlen);
/* The whole regular file at path, NUL-terminated, its length in *len.
 * NULL with err (not a regular file, unreadable, out of memory). */
char *rep_read_file(const char *path, size_t *len, char *err, size_t errlen);

#endif
