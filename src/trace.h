/* trace.h: what a Scope recorded in one run, and the CSV form of it.
 * A ScopeRec has one time column and n_cols trace columns; plots group the
 * columns (a vector input gives one plot with several traces).
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_TRACE_H
#define FLANGE_TRACE_H

#include <stddef.h>
#include <stdio.h>

typedef struct ScopePlot {
    char  *label;         /* plot label: "Motor speed [rad/s]"               */
    int    col0, width;   /* its columns: col0 .. col0+width-1               */
    double ymin, ymax;    /* NAN = automatic                                  */
} ScopePlot;

typedef struct ScopeRec {
    char      *path;      /* block path "Electric Drive/Currents"            */
    char      *stem;      /* file stem  "Electric Drive.Currents"            */
    char      *model;     /* model name, for the picture's title              */
    int        n_plots;
    ScopePlot *plot;
    int        n_cols;
    char     **col;       /* headings: "label", "label:trace" or "label[k]"   */
    size_t     n, cap;    /* samples recorded                                 */
    double    *t;         /* n times (non-decreasing; equal at a discontinuity) */
    double    *y;         /* n x n_cols, row-major                            */
    double     sample_time;  /* output interval [s] (the Scope's "sample_time");
                                0 = every sample; the recording itself is whole */
} ScopeRec;

/* Append one sample (row of n_cols values). 0 or -1 (out of memory). */
int  trace_append(ScopeRec *s, double t, const double *row);
void trace_free(ScopeRec *s);
/* Write DIR/<stem>.csv atomically (temporary file, then rename). 0 or -1 with
 * a message in err. */
int  trace_write_csv(const ScopeRec *s, const char *dir, char *err, size_t errlen);
/* Read a CSV written by trace_write_csv (or any CSV with a header row whose
 * first column is time) into a ScopeRec with one plot per distinct plot
 * label.  0 or -1 with err. */
int  trace_read_csv(const char *path, ScopeRec *s, char *err, size_t errlen);
/* Plot label of a column heading: "a:b" -> "a", "a[2]" -> "a". Static buffer-free:
 * writes into buf. */
const char *trace_plot_of(const char *heading, char *buf, size_t n);

/* The column of `name`: a heading, or the label of a one-column plot; -1
 * if there is none.  (`flange measure` and sweep measures find traces so.) */
int  trace_find_column(const ScopeRec *s, const char *name);
/* What is written of a recording (output.c): the same scope with rows at
 * the multiples k ts of the output interval inside the recording (linear
 * between samples, after a jump at a row's time the value after it), or
 * with at most max_rows rows: the recording cut into equal time buckets,
 * and of each bucket its first and last row and the rows where each column
 * is smallest and largest, so no extreme is lost.  *out is a fresh copy
 * (trace_free it).  0, or -1 when out of memory.  trace_decimate needs
 * max_rows >= trace_min_rows(s). */
int    trace_resample(const ScopeRec *s, double ts, ScopeRec *out);
int    trace_decimate(const ScopeRec *s, size_t max_rows, ScopeRec *out);
size_t trace_min_rows(const ScopeRec *s);

/* Write `data` (len bytes) to path atomically. 0 or -1 with err. */
int  write_atomic(const char *path, const void *data, size_t len, char *err, size_t errlen);

/*---- CSV pieces shared by trace.c, holds.c and measure.c (added by the
 * output helper; purely additive) ----*/
/* Shortest decimal text that strtod reads back as exactly v ("nan", "inf",
 * "-inf" for the others).  n >= 32 always suffices.  Returns the length. */
int  trace_fmt_double(char *buf, size_t n, double v);
/* s as CSV (header row, then one row per sample) to f.  0, or -1 on a write
 * error. */
int  trace_csv_fprint(const ScopeRec *s, FILE *f);
/* Parse CSV text the way trace_read_csv does; `name` and `line0` (the line
 * number of text[0]) place messages.  With used != NULL, parsing stops
 * without error at the first line after the header that does not start with
 * a number, and *used is that line's offset in text. */
int  trace_csv_parse(const char *text, size_t len, const char *name, int line0,
                     ScopeRec *s, size_t *used, char *err, size_t errlen);

#endif
