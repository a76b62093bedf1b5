/* fromfile.c: SignalFromFile, a time series read from a CSV file.
 *
 * The file: lines starting with '#' are comments, blank lines are skipped;
 * the first other line may be a header (when its first cell is not a
 * number); then rows of comma-separated numbers, time first (strictly
 * increasing, s), then one or more values (the output's elements).  The
 * path is relative to the directory of the diagram that holds the block.
 * Any problem is an error naming the file, line and column.
 *
 * Between time points: linear interpolation or zero-order hold.  Outside
 * them: hold the end value, extrapolate the end segment, output zero, or
 * stop with an error.  The output is computed on the interval d[0] (-1
 * before the first point, j for t_j <= t < t_(j+1), n-1 from the last on),
 * which `event` moves at the instants next_event announces: the steps of a
 * zero-order hold always, the points of a linear interpolation where asked
 * for (its corners), and the ends where the outside rule jumps.
 * SPDX-License-Identifier: MIT */
#include "blkutil.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

enum { FF_LINEAR, FF_ZOH };                                  /* order of choices */
enum { OUT_HOLD, OUT_EXTRAPOLATE, OUT_ZERO, OUT_ERROR };
enum { FF_FILE, FF_INTERP, FF_OUTSIDE, FF_EVENTS, FF_NP };
static const ParamSpec ff_par[] = {
    { .name = "file", .kind = PK_STRING, .deflt = NULL, .shape = PS_SCALAR, .lo = NAN, .hi = NAN,
      .unit = "", .help = "CSV file, relative to this diagram's directory: time, then one column "
      "per output element; '#' comment lines and a header line allowed" },
    { .name = "interpolation", .kind = PK_CHOICE, .deflt = "linear", .shape = PS_SCALAR,
      .lo = NAN, .hi = NAN, .unit = "", .help = "between time points: linear, or zoh (each value "
      "held until the next time point)", .choices = "linear|zoh" },
    { .name = "outside", .kind = PK_CHOICE, .deflt = "hold", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "before the first and after the last time point: hold the "
      "end value, extrapolate the end segment, zero, or stop with an error",
      .choices = "hold|extrapolate|zero|error" },
    { .name = "events", .kind = PK_BOOL, .deflt = "false", .shape = PS_SCALAR, .lo = NAN,
      .hi = NAN, .unit = "", .help = "linear: locate every time point (a corner) as an event; "
      "zero-order-hold steps always are" },
};
_Static_assert(COUNT(ff_par) == FF_NP, "SignalFromFile parameter table");

typedef struct Table {
    int     n, w;           /* rows, values per row */
    double *t, *v;          /* n times; n x w values */
    double *scratch;        /* w values: the part of ff_eval a caller does not want */
    int     reported;       /* the outside error was reported */
} Table;

static void table_fini(void *p)
{
    Table *tb = p;
    free(tb->t);
    free(tb->v);
    free(tb->scratch);
}

enum { MAX_LINE = 1 << 20 };

/* The cells of one line: start columns and values; -1 after an error. */
static int parse_row(BlockCtx *c, const char *path, int line, char *s, double *val, int max,
                     int *n, int header_ok, int *is_header)
{
    int k = 0;
    char *p = s;
    *is_header = 0;
    for (;;) {
        while (*p == ' ' || *p == '\t')
            p++;
        int col = (int)(p - s) + 1;
        char *end;
        errno = 0;
        double x = strtod(p, &end);
        char *q = end;
        while (*q == ' ' || *q == '\t' || *q == '\r')
            q++;
        if (end == p || (*q && *q != ',') || !isfinite(x)) {
            if (header_ok && k == 0) {
                *is_header = 1;
                return 0;
            }
            char cell[40];
            size_t len = strcspn(p, ",\r\n");
            snprintf(cell, sizeof cell, "%.*s", (int)(len < 32 ? len : 32), p);
            if (!len)
                return blk_perror(c, FF_FILE, "%s:%d:%d: empty cell; every row needs a time and "
                                  "%s values", path, line, col, max > 1 ? "its" : "the");
            return blk_perror(c, FF_FILE, "%s:%d:%d: '%s%s' is not a %snumber", path, line, col,
                              cell, len > 32 ? "..." : "", end != p && isfinite(x) ? "single " : "finite ");
        }
        if (k < max)
            val[k] = x;
        k++;
        if (!*q)
            break;
        p = q + 1;
    }
    *n = k;
    return 0;
}

static int table_add(Table *tb, int *cap, const double *row)
{
    if (tb->n == *cap) {
        int nc = *cap ? 2 * *cap : 1024;
        double *t = realloc(tb->t, (size_t)nc * sizeof *t);
        if (t)
            tb->t = t;
        double *v = t ? realloc(tb->v, (size_t)nc * tb->w * sizeof *v) : NULL;
        if (!v)
            return -1;
        tb->v = v;
        *cap = nc;
    }
    tb->t[tb->n] = row[0];
    memcpy(tb->v + (size_t)tb->n * tb->w, row + 1, (size_t)tb->w * sizeof *row);
    tb->n++;
    return 0;
}

/* Read and check the whole file into tb; -1 after an error. */
static int table_read(BlockCtx *c, const char *path, Table *tb)
{
    struct stat st;
    FILE *f = fopen(path, "r");
    if (!f)
        return blk_perror(c, FF_FILE, "cannot read '%s': %s", path, strerror(errno));
    if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        fclose(f);
        return blk_perror(c, FF_FILE, "'%s' is not a regular file", path);
    }
    char *s = NULL;
    size_t sz = 0;
    ssize_t len;
    int line = 0, rc = 0, cap = 0, ncols = 0, header_seen = 0, data_seen = 0, max = 0;
    double *row = NULL;
    while (rc == 0 && (len = getline(&s, &sz, f)) >= 0) {
        line++;
        if (len > MAX_LINE) {
            rc = blk_perror(c, FF_FILE, "%s:%d: the line is longer than %d bytes", path, line, MAX_LINE);
            break;
        }
        if (len && s[len - 1] == '\n')
            s[--len] = 0;
        if (len && s[len - 1] == '\r')
            s[--len] = 0;
        char *p = s + strspn(s, " \t");
        if (!*p || *p == '#')
            continue;
        if (!row) {                 /* room for any row of this length */
            max = (int)len / 2 + 2;
            row = malloc((size_t)max * sizeof *row);
        }
        int n = 0, is_header = 0;
        if (len / 2 + 2 > max) {
            double *r = realloc(row, (size_t)(len / 2 + 2) * sizeof *r);
            if (!r) {
                rc = blk_perror(c, FF_FILE, "%s:%d: out of memory", path, line);
                break;
            }
            row = r;
            max = (int)len / 2 + 2;
        }
        if (parse_row(c, path, line, s, row, max, &n, !header_seen && !data_seen, &is_header) < 0) {
            rc = -1;
            break;
        }
        if (is_header) {
            header_seen = 1;
            ncols = 1;
            for (const char *q = s; (q = strchr(q, ',')); q++)
                ncols++;
            continue;
        }
        if (!ncols)
            ncols = n;
        if (n != ncols) {
            rc = blk_perror(c, FF_FILE, "%s:%d:1: %d cells where the %s has %d", path, line, n,
                            header_seen ? "header" : "first row", ncols);
            break;
        }
        if (ncols < 2) {
            rc = blk_perror(c, FF_FILE, "%s:%d:1: a row needs a time and at least one value", path, line);
            break;
        }
        if (!data_seen) {
            tb->w = ncols - 1;
            data_seen = 1;
        }
        if (tb->n > 0 && !(row[0] > tb->t[tb->n - 1])) {
            rc = blk_perror(c, FF_FILE, "%s:%d:%d: time %g does not increase (the row before has %g)",
                            path, line, (int)(strspn(s, " \t")) + 1, row[0], tb->t[tb->n - 1]);
            break;
        }
        if (table_add(tb, &cap, row) < 0)
            rc = blk_perror(c, FF_FILE, "%s:%d: out of memory", path, line);
    }
    if (rc == 0 && ferror(f))
        rc = blk_perror(c, FF_FILE, "cannot read '%s': %s", path, strerror(errno));
    if (rc == 0 && tb->n == 0)
        rc = blk_perror(c, FF_FILE, "'%s' has no rows of numbers", path);
    free(s);
    free(row);
    fclose(f);
    return rc;
}

static int ff_ports(BlockCtx *c)
{
    char *path = blk_path(c, blk_ps(c, FF_FILE));
    Table *tb = blk_priv_alloc(c, sizeof *tb, table_fini);
    int rc = tb ? table_read(c, path, tb) : blk_error(c, "out of memory");
    if (rc == 0 && !(tb->scratch = malloc((size_t)tb->w * sizeof *tb->scratch)))
        rc = blk_error(c, "out of memory");
    if (rc == 0 && tb->n < 2 && blk_pchoice(c, FF_OUTSIDE) == OUT_EXTRAPOLATE)
        rc = blk_perror(c, FF_OUTSIDE, "extrapolation needs at least two time points ('%s' has one)", path);
    free(path);
    return rc;
}

static void ff_widths(BlockCtx *c) { blk_set_out_width(c, 0, ((Table *)blk_priv(c))->w); }

static int ff_setup(BlockCtx *c)
{
    blk_set_nd(c, 1);
    return 0;
}

static int ff_init(BlockCtx *c)
{
    blk_d(c)[0] = -2;             /* not located yet */
    return 0;
}

/* Interval of t: -1 before t_0, j for t_j <= t < t_(j+1), n-1 from t_(n-1). */
static int ff_find(const Table *tb, double t)
{
    int lo = -1, hi = tb->n;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (tb->t[mid] <= t)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* Is the interval tracked by events (else found from t each time)? */
static int ff_tracked(const BlockCtx *c)
{
    return blk_pchoice(c, FF_INTERP) == FF_ZOH || blk_pbool(c, FF_EVENTS);
}

/* The interval for the output: the one `event` located when tracked; else
 * found from t, but on the side of the ends that `event` decided (so that a
 * jump at an end happens at its event, not a step early). */
static int ff_interval(BlockCtx *c, const Table *tb)
{
    double r = blk_d(c)[0];
    int out = blk_pchoice(c, FF_OUTSIDE), jumps = out == OUT_ZERO || out == OUT_ERROR;
    if (r < -1 || (!ff_tracked(c) && !jumps))   /* not located yet, or nothing to locate */
        return ff_find(tb, blk_t(c));
    if (ff_tracked(c) || r < 0 || r >= tb->n - 1)
        return (int)r;
    int j = ff_find(tb, blk_t(c));
    return j < 0 ? 0 : j > tb->n - 2 ? tb->n - 2 : j;
}

/* Output (and slope) on interval j at time t. */
static void ff_eval(BlockCtx *c, Table *tb, int j, double t, double *y, double *dy)
{
    int interp = blk_pchoice(c, FF_INTERP), out = blk_pchoice(c, FF_OUTSIDE), w = tb->w;
    int outside = j < 0 || j >= tb->n - 1;
    if (outside && out == OUT_ERROR)   /* reported by ff_event */
        out = OUT_HOLD;
    for (int i = 0; i < w; i++) {
        int s = j < 0 ? 0 : j > tb->n - 2 ? tb->n - 2 : j;
        const double *v0 = tb->v + (size_t)(tb->n > 1 ? s : 0) * w;
        double slope = 0, base;
        if (outside && out == OUT_ZERO) {
            y[i] = dy[i] = 0;
            continue;
        }
        if (tb->n < 2) {
            y[i] = v0[i];
            dy[i] = 0;
            continue;
        }
        if (interp == FF_ZOH) {
            base = j < 0 ? tb->v[i] : tb->v[(size_t)j * w + i];
        } else if (outside && out != OUT_EXTRAPOLATE) {
            base = j < 0 ? tb->v[i] : tb->v[(size_t)(tb->n - 1) * w + i];
        } else {
            slope = (v0[w + i] - v0[i]) / (tb->t[s + 1] - tb->t[s]);
            base = v0[i] + slope * (t - tb->t[s]);
        }
        y[i] = base;
        dy[i] = slope;
    }
}

static void ff_output(BlockCtx *c)
{
    Table *tb = blk_priv(c);
    ff_eval(c, tb, ff_interval(c, tb), blk_t(c), blk_out(c, 0), tb->scratch);
}

static int ff_rate(BlockCtx *c)
{
    Table *tb = blk_priv(c);
    ff_eval(c, tb, ff_interval(c, tb), blk_t(c), tb->scratch, blk_out_rate(c, 0));
    return 0;
}

/* The interval of t, a time point within the time resolution counted as reached. */
static int ff_find_reached(const Table *tb, double t)
{
    int j = ff_find(tb, t);
    return j + 1 < tb->n && reached(t, tb->t[j + 1]) ? j + 1 : j;
}

/* With 'error', the run stops where it leaves the time points: at the start
 * before the first, or at the last when the run goes on (an event is taken
 * only before the stop time). */
static int ff_event(BlockCtx *c)
{
    Table *tb = blk_priv(c);
    double t = blk_t(c), j = ff_find_reached(tb, t);
    if (blk_pchoice(c, FF_OUTSIDE) == OUT_ERROR && (j < 0 || j >= tb->n - 1) && !tb->reported) {
        tb->reported = 1;
        return blk_perror(c, FF_OUTSIDE, "the run %s the time points of '%s' (%g to %g s); choose "
                          "hold, extrapolate or zero, or a shorter run", j < 0 ? "starts before" :
                          "goes on after", blk_ps(c, FF_FILE), tb->t[0], tb->t[tb->n - 1]);
    }
    if (blk_d(c)[0] == j)
        return 0;
    blk_d(c)[0] = j;
    return 1;
}

/* Where the output must change piece: every time point while tracked; else
 * only the ends where the outside rule jumps (zero, error). */
static double ff_next(BlockCtx *c)
{
    const Table *tb = blk_priv(c);
    double t = blk_t(c);
    int j = ff_find_reached(tb, t), out = blk_pchoice(c, FF_OUTSIDE);
    if (j + 1 >= tb->n)
        return INFINITY;
    if (ff_tracked(c))
        return tb->t[j + 1];
    if (out == OUT_ZERO || out == OUT_ERROR)
        return j < 0 ? tb->t[0] : tb->t[tb->n - 1];
    return INFINITY;
}

static const PortSpec ff_out[] = { { "1", 0 } };

static const BlockType bt_fromfile = {
    .name = "SignalFromFile", .family = "sources",
    .help = "time series from a CSV file (time, then one column per element): linear or "
            "zero-order hold, a choice outside its time points",
    .conventions = "the first column is time in s on the simulation's clock (absolute, not since the start)\n"
                   "each further column is one output element, in order",
    .out = ff_out, .n_out = 1, .params = ff_par, .n_params = FF_NP,
    .ports = ff_ports, .widths = ff_widths, .setup = ff_setup, .init = ff_init,
    .output = ff_output, .event = ff_event, .next_event = ff_next, .rate = ff_rate,
};

const BlockType *const fromfile_blocks[] = { &bt_fromfile, NULL };
