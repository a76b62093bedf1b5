/* trace.c: scope records in memory and as CSV files; atomic file writes.
 * The CSV is `time,<heading>...` with RFC 4180 quoting of headings and
 * numbers in shortest round-trip form, so write -> read is bit-exact.
 * Messages put in `err` start with the file they are about: "FILE: ..." or
 * "FILE:LINE:COL: ..." (rep_report in report.c turns them into diagnostics).
 * SPDX-License-Identifier: MIT */
#include "trace.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <search.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "fileset.h"
#include "report.h"

/*---- Samples ----*/

int trace_append(ScopeRec *s, double t, const double *row)
{
    if (s->n == s->cap) {
        size_t cap = s->cap ? 2 * s->cap : 1024;
        size_t nc = s->n_cols > 0 ? (size_t)s->n_cols : 0;
        if (cap > SIZE_MAX / sizeof(double) / (nc ? nc : 1))
            return -1;
        double *t2 = realloc(s->t, cap * sizeof *t2);
        if (!t2)
            return -1;
        s->t = t2;
        if (nc) {
            double *y2 = realloc(s->y, cap * nc * sizeof *y2);
            if (!y2)
                return -1;
            s->y = y2;
        }
        s->cap = cap;
    }
    s->t[s->n] = t;
    if (s->n_cols > 0)
        memcpy(s->y + s->n * (size_t)s->n_cols, row, (size_t)s->n_cols * sizeof *row);
    s->n++;
    return 0;
}

void trace_free(ScopeRec *s)
{
    if (!s)
        return;
    free(s->path);
    free(s->stem);
    free(s->model);
    for (int k = 0; k < s->n_plots; k++)
        free(s->plot[k].label);
    free(s->plot);
    for (int k = 0; k < s->n_cols; k++)
        free(s->col[k]);
    free(s->col);
    free(s->t);
    free(s->y);
    memset(s, 0, sizeof *s);
}

const char *trace_plot_of(const char *heading, char *buf, size_t n)
{
    size_t len = strlen(heading);
    const char *colon = strrchr(heading, ':');
    if (colon && colon > heading) {
        len = (size_t)(colon - heading);
    } else if (len >= 3 && heading[len - 1] == ']') {
        /* "label[12]": strip a trailing index of digits only, so that a unit
         * like "Speed [rad/s]" stays part of the label */
        size_t k = len - 1;
        while (k > 0 && heading[k - 1] >= '0' && heading[k - 1] <= '9')
            k--;
        if (k > 1 && k < len - 1 && heading[k - 1] == '[')
            len = k - 1;
    }
    if (n == 0)
        return buf;
    if (len >= n)
        len = n - 1;
    memcpy(buf, heading, len);
    buf[len] = 0;
    return buf;
}

/*---- What is written of a recording ----*/

/* s without its samples, every string its own. */
static int copy_head(const ScopeRec *s, ScopeRec *o)
{
    memset(o, 0, sizeof *o);
    o->path = s->path ? strdup(s->path) : NULL;
    o->stem = s->stem ? strdup(s->stem) : NULL;
    o->model = s->model ? strdup(s->model) : NULL;
    o->plot = calloc((size_t)s->n_plots + 1, sizeof *o->plot);
    o->col = calloc((size_t)s->n_cols + 1, sizeof *o->col);
    o->sample_time = s->sample_time;
    if ((s->path && !o->path) || (s->stem && !o->stem) || (s->model && !o->model) || !o->plot ||
        !o->col)
        goto fail;
    for (int k = 0; k < s->n_plots; k++) {
        o->plot[k] = s->plot[k];
        o->plot[k].label = strdup(s->plot[k].label);
        if (!o->plot[k].label)
            goto fail;
        o->n_plots = k + 1;
    }
    for (int k = 0; k < s->n_cols; k++) {
        o->col[k] = strdup(s->col[k]);
        if (!o->col[k])
            goto fail;
        o->n_cols = k + 1;
    }
    o->n_cols = s->n_cols;
    return 0;
fail:
    trace_free(o);
    return -1;
}

int trace_resample(const ScopeRec *s, double ts, ScopeRec *out)
{
    if (copy_head(s, out) != 0)
        return -1;
    if (s->n == 0 || !(ts > 0))
        return 0;
    size_t nc = (size_t)s->n_cols;
    double t0 = s->t[0], t1 = s->t[s->n - 1];
    /* the multiples of ts in [t0, t1], rounding forgiven by 1e-9 of ts */
    double k0 = ceil(t0 / ts - 1e-9), k1 = floor(t1 / ts + 1e-9);
    double *row = malloc((nc + 1) * sizeof *row);
    if (!row) {
        trace_free(out);
        return -1;
    }
    size_t i = 0;
    for (double k = k0; k <= k1; k++) {
        double T = k * ts + 0.0, Tc = fmin(fmax(T, t0), t1);     /* + 0.0: never -0 */
        while (i + 1 < s->n && s->t[i + 1] <= Tc)
            i++;
        const double *a = s->y + i * nc;
        double u = i + 1 < s->n && s->t[i + 1] > s->t[i] ? (Tc - s->t[i]) / (s->t[i + 1] - s->t[i]) : 0;
        for (size_t c = 0; c < nc; c++)
            row[c] = u > 0 ? a[c] + u * (a[nc + c] - a[c]) : a[c];
        if (trace_append(out, T, row) != 0) {
            free(row);
            trace_free(out);
            return -1;
        }
    }
    free(row);
    return 0;
}

size_t trace_min_rows(const ScopeRec *s)
{
    return 2 * (size_t)(s->n_cols > 0 ? s->n_cols : 0) + 2;
}

/* Mark the rows kept with `buckets` buckets; how many. */
static size_t pick_rows(const ScopeRec *s, size_t buckets, unsigned char *keep, size_t *ext)
{
    size_t n = s->n, nc = (size_t)s->n_cols;
    double t0 = s->t[0], span = s->t[n - 1] - s->t[0];
    memset(keep, 0, n);
    keep[0] = keep[n - 1] = 1;
    for (size_t b0 = 0, i = 0; i < n; b0 = i) {
        /* the bucket of row b0: rows up to the next bucket's start */
        size_t b = span > 0 ? (size_t)((s->t[b0] - t0) / span * (double)buckets) : 0;
        if (b >= buckets)
            b = buckets - 1;
        double t_end = t0 + span * (double)(b + 1) / (double)buckets;
        for (size_t c = 0; c < 2 * nc; c++)
            ext[c] = (size_t)-1;
        i = b0;
        do {                                 /* row b0 always: rounding never stalls */
            for (size_t c = 0; c < nc; c++) {
                double v = s->y[i * nc + c];
                if (v != v)
                    continue;
                if (ext[2 * c] == (size_t)-1 || v < s->y[ext[2 * c] * nc + c])
                    ext[2 * c] = i;
                if (ext[2 * c + 1] == (size_t)-1 || v > s->y[ext[2 * c + 1] * nc + c])
                    ext[2 * c + 1] = i;
            }
            i++;
        } while (i < n && (s->t[i] < t_end || b + 1 == buckets));
        keep[b0] = keep[i - 1] = 1;
        for (size_t c = 0; c < 2 * nc; c++)
            if (ext[c] != (size_t)-1)
                keep[ext[c]] = 1;
    }
    size_t m = 0;
    for (size_t i = 0; i < n; i++)
        m += keep[i];
    return m;
}

int trace_decimate(const ScopeRec *s, size_t max_rows, ScopeRec *out)
{
    if (copy_head(s, out) != 0)
        return -1;
    size_t n = s->n, nc = (size_t)s->n_cols;
    unsigned char *keep = malloc(n ? n : 1);
    size_t *ext = malloc((2 * nc + 1) * sizeof *ext);
    int rc = -1;
    if (!keep || !ext)
        goto done;
    if (n <= max_rows || max_rows < trace_min_rows(s)) {
        memset(keep, 1, n);
    } else {
        /* as many buckets as the budget allows: each holds at most
         * trace_min_rows rows, usually far fewer, so try doubling */
        size_t best = max_rows / trace_min_rows(s);
        if (best < 1)
            best = 1;
        for (size_t b = 2 * best; b <= max_rows && pick_rows(s, b, keep, ext) <= max_rows; b *= 2)
            best = b;
        pick_rows(s, best, keep, ext);
    }
    for (size_t i = 0; i < n; i++)
        if (keep[i] && trace_append(out, s->t[i], s->y + i * nc) != 0)
            goto done;
    rc = 0;
done:
    free(keep);
    free(ext);
    if (rc != 0)
        trace_free(out);
    return rc;
}

/*---- Numbers ----*/

static const uint64_t P10[20] = {
    1ull, 10ull, 100ull, 1000ull, 10000ull, 100000ull, 1000000ull, 10000000ull, 100000000ull,
    1000000000ull, 10000000000ull, 100000000000ull, 1000000000000ull, 10000000000000ull,
    100000000000000ull, 1000000000000000ull, 10000000000000000ull, 100000000000000000ull,
    1000000000000000000ull, 10000000000000000000ull,
};

/* The decimal digits of v > 0, most significant first; their count. */
static int u64_digits(uint64_t v, char *d)
{
    static const char pairs[] = "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
                                "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
                                "8081828384858687888990919293949596979899";
    int n = 1;
    while (n < 20 && v >= P10[n])
        n++;
    int i = n;
    for (; v >= 100; v /= 100) {            /* two digits a division */
        i -= 2;
        memcpy(d + i, pairs + 2 * (v % 100), 2);
    }
    if (v >= 10) {
        i -= 2;
        memcpy(d + i, pairs + 2 * v, 2);
    } else
        d[--i] = (char)('0' + v);
    return n;
}

/* Shortest decimal that reads back as v, by exact integer arithmetic, for
 * the doubles most traces hold (about 5e-7 to 9e15, not a power of two): v = m 2^e, and the numbers that round to v are the open (closed for
 * even m) interval ((2m-1) 2^(e-1), (2m+1) 2^(e-1)).  In units of 10^-p,
 * with 10^p >= 2^-e, that interval is [lo, hi] of integers; the candidate
 * with the most trailing zeros, nearest to v, is the answer.  Returns the
 * length, or -1 when v is outside that range. */
static int fmt_exact(char *out, double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    int neg = (int)(bits >> 63), be = (int)((bits >> 52) & 0x7ff);
    uint64_t frac = bits & ((UINT64_C(1) << 52) - 1);
    if (be == 0 || frac == 0)
        return -1;                 /* subnormal, or a power of two: asymmetric gaps */
    uint64_t m = frac | (UINT64_C(1) << 52);
    int e = be - 1075;             /* v = m 2^e */
    char digits[24];
    int nd = 0, point;             /* value = 0.digits x 10^point */
    if (e >= 0) {
        if (e > 0)
            return -1;             /* integers of 2^53 and more: fewer digits may do */
        nd = u64_digits(m, digits);   /* 2^52 <= v < 2^53, the ulp is 1: every digit counts */
        point = nd;
        while (nd > 1 && digits[nd - 1] == '0')
            nd--;
    } else {
        if (e < -73)
            return -1;
        int p = (int)ceil(-e * 0.30102999566398120);   /* 10^p >= 2^-e */
        unsigned __int128 pow10 = p <= 19 ? P10[p] : (unsigned __int128)P10[19] * P10[p - 19];
        if (pow10 < ((unsigned __int128)1 << -e))
            pow10 *= 10, p++;
        unsigned sh = (unsigned)(1 - e);                /* S = 2^(1-e) */
        unsigned __int128 L = (unsigned __int128)(2 * m - 1) * pow10;
        unsigned __int128 H = (unsigned __int128)(2 * m + 1) * pow10;
        unsigned __int128 C = (unsigned __int128)(2 * m) * pow10;
        unsigned __int128 mask = ((unsigned __int128)1 << sh) - 1;
        int even = (m & 1) == 0;
        uint64_t lo = (uint64_t)(L >> sh), hi = (uint64_t)(H >> sh);
        if ((L & mask) != 0 || !even)
            lo++;                  /* ceil, or strictly above */
        if ((H & mask) == 0 && !even)
            hi--;                  /* strictly below */
        if (lo > hi)
            return -1;
        /* the most trailing zeros a number in [lo, hi] can have: about the
         * digits of hi - lo; look one power either side */
        int k = 0;
        while (k < 19 && P10[k + 1] <= hi - lo)
            k++;
        if (k > 0)
            k--;
        while (k < 19 && P10[k + 1] <= hi && (lo + P10[k + 1] - 1) / P10[k + 1] * P10[k + 1] <= hi)
            k++;
        uint64_t step = P10[k], best = lo;
        /* the multiple of step nearest to v, moved into [lo, hi] */
        uint64_t vu = (uint64_t)(C >> sh), q = vu / step, rem = vu - q * step;
        best = q * step;
        if (2 * rem > step || (2 * rem == step && (C & mask)))
            best += step;
        if (best < lo)
            best += step;
        if (best > hi)
            best -= step;
        if (!best)
            return -1;
        nd = u64_digits(best / step, digits);   /* its trailing zeros are known */
        point = nd + k - p;
        while (nd > 1 && digits[nd - 1] == '0')
            nd--;
    }
    /* plain notation for exponents from -4, unless d.ddde+XX is shorter */
    char *o = out;
    if (neg)
        *o++ = '-';
    int x10 = point - 1;
    int plain_len = point <= 0 ? 2 - point + nd : (nd > point ? nd + 1 : point);
    int sci_len = nd + (nd > 1) + 4 + (x10 >= 100 || x10 <= -100);
    if (x10 < -4 || sci_len < plain_len) {
        *o++ = digits[0];
        if (nd > 1) {
            *o++ = '.';
            memcpy(o, digits + 1, (size_t)nd - 1);
            o += nd - 1;
        }
        int ax = x10 < 0 ? -x10 : x10;      /* e+XX, as printf writes it */
        *o++ = 'e';
        *o++ = x10 < 0 ? '-' : '+';
        if (ax >= 100)
            *o++ = (char)('0' + ax / 100);
        *o++ = (char)('0' + ax / 10 % 10);
        *o++ = (char)('0' + ax % 10);
    } else if (point <= 0) {
        *o++ = '0';
        *o++ = '.';
        for (int i = 0; i < -point; i++)
            *o++ = '0';
        memcpy(o, digits, (size_t)nd);
        o += nd;
    } else {
        for (int i = 0; i < point; i++)
            *o++ = i < nd ? digits[i] : '0';
        if (nd > point) {
            *o++ = '.';
            memcpy(o, digits + point, (size_t)(nd - point));
            o += nd - point;
        }
    }
    *o = 0;
    return (int)(o - out);
}

int trace_fmt_double(char *buf, size_t n, double v)
{
    if (isnan(v))
        return snprintf(buf, n, "nan");
    if (isinf(v))
        return snprintf(buf, n, v > 0 ? "inf" : "-inf");
    char tmp[40];
    int len;
    if (v == 0)                    /* common in traces: no printf for it */
        len = signbit(v) ? (memcpy(tmp, "-0", 3), 2) : (memcpy(tmp, "0", 2), 1);
    else
        len = fmt_exact(tmp, v);
    /* elsewhere: the shortest of %.15g .. %.17g that round-trips (17 always does) */
    for (int prec = 15; len < 0 && prec <= 17; prec++) {
        int l = snprintf(tmp, sizeof tmp, "%.*g", prec, v);
        if (prec == 17 || strtod(tmp, NULL) == v)
            len = l;
    }
    if (n) {
        size_t c = (size_t)len < n ? (size_t)len : n - 1;
        memcpy(buf, tmp, c);
        buf[c] = 0;
    }
    return len;
}

/*---- Writing ----*/

static int needs_quotes(const char *s)
{
    if (!*s || *s == ' ' || *s == '\t' || s[strlen(s) - 1] == ' ')
        return 1;
    return strpbrk(s, ",\"\r\n") != NULL;
}

static void put_field(FILE *f, const char *s)
{
    if (!needs_quotes(s)) {
        fputs(s, f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

int trace_csv_fprint(const ScopeRec *s, FILE *f)
{
    fputs("time", f);
    for (int k = 0; k < s->n_cols; k++) {
        fputc(',', f);
        put_field(f, s->col[k]);
    }
    fputc('\n', f);
    size_t nc = s->n_cols > 0 ? (size_t)s->n_cols : 0;
    size_t cap = 32 * (nc + 1) + 2;
    char *row = malloc(cap);
    if (!row)
        return -1;
    for (size_t i = 0; i < s->n; i++) {
        size_t p = (size_t)trace_fmt_double(row, cap, s->t[i]);
        for (size_t k = 0; k < nc; k++) {
            row[p++] = ',';
            p += (size_t)trace_fmt_double(row + p, cap - p, s->y[i * nc + k]);
        }
        row[p++] = '\n';
        if (fwrite(row, 1, p, f) != p)
            break;
    }
    free(row);
    return ferror(f) ? -1 : 0;
}

/* An open temporary file next to its destination. */
typedef struct Atomic {
    char *path, *tmp;
    FILE *f;
} Atomic;

static int atomic_open(Atomic *a, const char *path, char *err, size_t errlen)
{
    memset(a, 0, sizeof *a);
    const char *slash = strrchr(path, '/');
    char *dir = slash ? strndup(path, (size_t)(slash - path)) : strdup("");
    if (!dir || fs_mkdirs(dir) != 0) {
        int e = dir ? errno : ENOMEM;
        rep_seterr(err, errlen, "%s: cannot create directory '%s': %s", path, dir ? dir : "?",
                   strerror(e));
        free(dir);
        return -1;
    }
    size_t n = strlen(path) + 64;
    a->tmp = malloc(n);
    a->path = strdup(path);
    if (!a->tmp || !a->path) {
        rep_seterr(err, errlen, "%s: out of memory", path);
        free(dir);
        goto fail;
    }
    /* the kernel applies the umask to 0666, which mkstemp's 0600 would not;
     * the name is one fs_sweep knows (fileset.h) */
    fs_tmp_name(a->tmp, n, dir, "tmp");
    free(dir);
    int fd = open(a->tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        rep_seterr(err, errlen, "%s: cannot create a temporary file: %s", path, strerror(errno));
        goto fail;
    }
    a->f = fdopen(fd, "w");
    if (!a->f) {
        close(fd);
        unlink(a->tmp);
        rep_seterr(err, errlen, "%s: %s", path, strerror(errno));
        goto fail;
    }
    return 0;
fail:
    free(a->tmp);
    free(a->path);
    a->tmp = a->path = NULL;
    return -1;
}

/* Flush and rename into place; on any failure (or when `ok` is 0) remove
 * the temporary file and leave the destination untouched.  No fsync: these
 * are results a run can make again, and readers see the old file or the
 * whole new one either way (model files edited by `flange set` are synced). */
static int atomic_close(Atomic *a, int ok, char *err, size_t errlen)
{
    int rc = -1;
    if (!a->f)
        return -1;
    if (!ok) {
        fclose(a->f);
    } else if (fflush(a->f) != 0 || ferror(a->f)) {
        rep_seterr(err, errlen, "%s: cannot write: %s", a->path, strerror(errno));
        fclose(a->f);
    } else if (fclose(a->f) != 0) {
        rep_seterr(err, errlen, "%s: cannot write: %s", a->path, strerror(errno));
    } else if (rename(a->tmp, a->path) != 0) {
        rep_seterr(err, errlen, "%s: cannot replace: %s", a->path, strerror(errno));
    } else {
        rc = 0;
    }
    if (rc != 0)
        unlink(a->tmp);
    free(a->tmp);
    free(a->path);
    memset(a, 0, sizeof *a);
    return rc;
}

int write_atomic(const char *path, const void *data, size_t len, char *err, size_t errlen)
{
    Atomic a;
    if (atomic_open(&a, path, err, errlen) != 0)
        return -1;
    int ok = fwrite(data, 1, len, a.f) == len;
    if (!ok)
        rep_seterr(err, errlen, "%s: cannot write: %s", path, strerror(errno));
    return atomic_close(&a, ok, err, errlen);
}

int trace_write_csv(const ScopeRec *s, const char *dir, char *err, size_t errlen)
{
    size_t n = strlen(dir) + strlen(s->stem) + 8;
    char *path = malloc(n);
    if (!path) {
        rep_seterr(err, errlen, "%s: out of memory", dir);
        return -1;
    }
    snprintf(path, n, "%s%s%s.csv", dir, *dir && dir[strlen(dir) - 1] != '/' ? "/" : "", s->stem);
    Atomic a;
    int rc = -1;
    if (atomic_open(&a, path, err, errlen) == 0) {
        int ok = trace_csv_fprint(s, a.f) == 0;
        if (!ok)
            rep_seterr(err, errlen, "%s: cannot write: %s", path, strerror(errno));
        rc = atomic_close(&a, ok, err, errlen);
    }
    free(path);
    return rc;
}

/*---- Reading ----*/

typedef struct Cur {
    const char *p, *end, *name;
    int line;
    const char *bol;              /* start of the current line, for columns */
} Cur;

static int cur_col(const Cur *c, const char *at) { return (int)(at - c->bol) + 1; }

/* One field at c->p into a fresh string; *eor is set at the end of a record.
 * NULL on bad quoting (err set). */
static char *read_field(Cur *c, int *eor, char *err, size_t errlen)
{
    size_t cap = 32, n = 0;
    char *out = malloc(cap);
    if (!out) {
        rep_seterr(err, errlen, "%s: out of memory", c->name);
        return NULL;
    }
    const char *start = c->p;
    int line0 = c->line, col0 = cur_col(c, start);
    if (c->p < c->end && *c->p == '"') {
        c->p++;
        for (;;) {
            if (c->p >= c->end) {
                rep_seterr(err, errlen, "%s:%d:%d: unterminated quoted field", c->name, line0,
                       col0);
                free(out);
                return NULL;
            }
            char ch = *c->p++;
            if (ch == '"') {
                if (c->p < c->end && *c->p == '"') {
                    c->p++;
                } else {
                    break;
                }
            } else if (ch == '\n') {
                c->line++;
                c->bol = c->p;
            }
            if (n + 2 > cap) {
                char *o2 = realloc(out, cap *= 2);
                if (!o2) {
                    free(out);
                    rep_seterr(err, errlen, "%s: out of memory", c->name);
                    return NULL;
                }
                out = o2;
            }
            out[n++] = ch;
        }
        if (c->p < c->end && *c->p == '\r')
            c->p++;
        if (c->p < c->end && *c->p != ',' && *c->p != '\n') {
            rep_seterr(err, errlen, "%s:%d:%d: text after a closing quote", c->name, c->line,
                   cur_col(c, c->p));
            free(out);
            return NULL;
        }
    } else {
        const char *q = c->p;
        while (q < c->end && *q != ',' && *q != '\n')
            q++;
        const char *e = q;
        if (e > c->p && e[-1] == '\r')
            e--;
        n = (size_t)(e - c->p);
        if (n + 1 > cap) {
            char *o2 = realloc(out, n + 1);
            if (!o2) {
                free(out);
                rep_seterr(err, errlen, "%s: out of memory", c->name);
                return NULL;
            }
            out = o2;
        }
        memcpy(out, c->p, n);
        c->p = q;
    }
    out[n] = 0;
    *eor = 1;
    if (c->p < c->end && *c->p == ',') {
        c->p++;
        *eor = 0;
    } else if (c->p < c->end) {         /* '\n' */
        c->p++;
        c->line++;
        c->bol = c->p;
    }
    return out;
}

/* Group columns into plots by plot label, in order of first appearance;
 * columns of one plot become adjacent (data permuted to match).  Labels are
 * found by hash (glibc's hsearch_r), so a file of 10^5 columns takes no
 * longer per column than one of ten. */
static int group_plots(ScopeRec *s)
{
    int nc = s->n_cols;
    int *plot_of = calloc((size_t)nc + 1, sizeof *plot_of);
    int *perm = calloc((size_t)nc + 1, sizeof *perm);
    int *next = NULL;
    s->plot = calloc((size_t)nc + 1, sizeof *s->plot);
    struct hsearch_data ht;
    memset(&ht, 0, sizeof ht);
    int rc = -1, have_ht = 0;
    if (!plot_of || !perm || !s->plot || !hcreate_r((size_t)nc + 16, &ht))
        goto done;
    have_ht = 1;
    s->n_plots = 0;
    for (int k = 0; k < nc; k++) {
        size_t len = strlen(s->col[k]) + 1;
        char *lab = malloc(len);
        if (!lab)
            goto done;
        trace_plot_of(s->col[k], lab, len);
        ENTRY e = { lab, NULL }, *found = NULL;
        if (!hsearch_r(e, FIND, &found, &ht) || !found) {
            int p = s->n_plots;
            s->plot[p].label = lab;             /* the table's key from now on */
            s->plot[p].ymin = s->plot[p].ymax = NAN;
            s->n_plots++;
            e.data = (void *)(intptr_t)p;
            if (!hsearch_r(e, ENTER, &found, &ht))
                goto done;
        } else {
            free(lab);
        }
        int p = (int)(intptr_t)found->data;
        plot_of[k] = p;
        s->plot[p].width++;
    }
    /* each plot's first column, then every column to its place in order */
    next = malloc(((size_t)s->n_plots + 1) * sizeof *next);
    if (!next)
        goto done;
    int pos = 0;
    for (int p = 0; p < s->n_plots; p++) {
        s->plot[p].col0 = next[p] = pos;
        pos += s->plot[p].width;
    }
    int identity = 1;
    for (int k = 0; k < nc; k++)
        perm[next[plot_of[k]]++] = k;
    for (int k = 0; k < nc; k++)
        identity &= perm[k] == k;
    if (!identity) {
        char **col = malloc((size_t)nc * sizeof *col);
        double *row = malloc((size_t)nc * sizeof *row);
        if (!col || !row) {
            free(col);
            free(row);
            goto done;
        }
        for (int k = 0; k < nc; k++)
            col[k] = s->col[perm[k]];
        memcpy(s->col, col, (size_t)nc * sizeof *col);
        for (size_t i = 0; i < s->n; i++) {
            double *y = s->y + i * (size_t)nc;
            for (int k = 0; k < nc; k++)
                row[k] = y[perm[k]];
            memcpy(y, row, (size_t)nc * sizeof *row);
        }
        free(col);
        free(row);
    }
    rc = 0;
done:
    if (have_ht)
        hdestroy_r(&ht);
    free(next);
    free(plot_of);
    free(perm);
    return rc;
}

/* A number field: optional blanks around a strtod number. */
static int parse_num(const char *f, double *v)
{
    char *e;
    while (*f == ' ' || *f == '\t')
        f++;
    if (!*f)
        return -1;
    *v = strtod(f, &e);
    if (e == f)
        return -1;
    while (*e == ' ' || *e == '\t')
        e++;
    return *e ? -1 : 0;
}

static int starts_number(const char *p, const char *end)
{
    while (p < end && (*p == ' ' || *p == '\t'))
        p++;
    if (p < end && (*p == '+' || *p == '-'))
        p++;
    if (p >= end)
        return 0;
    if ((*p >= '0' && *p <= '9') || *p == '.')
        return 1;
    return (end - p >= 3) && (strncasecmp(p, "nan", 3) == 0 || strncasecmp(p, "inf", 3) == 0);
}

int trace_csv_parse(const char *text, size_t len, const char *name, int line0,
                    ScopeRec *s, size_t *used, char *err, size_t errlen)
{
    memset(s, 0, sizeof *s);
    Cur c = { text, text + len, name, line0, text };
    /* a UTF-8 byte order mark, as spreadsheet programs write it */
    if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0)
        c.p = c.bol = text + 3;
    while (c.p < c.end && (*c.p == '\n' || *c.p == '\r')) {
        if (*c.p == '\n') {
            c.line++;
            c.bol = c.p + 1;
        }
        c.p++;
    }
    if (c.p >= c.end) {
        rep_seterr(err, errlen, "%s: no header row (empty file)", name);
        return -1;
    }
    int capc = 8, eor = 0;
    s->col = malloc((size_t)capc * sizeof *s->col);
    char *first = s->col ? read_field(&c, &eor, err, errlen) : NULL;
    if (!first) {
        if (!s->col)
            rep_seterr(err, errlen, "%s: out of memory", name);
        goto fail;
    }
    free(first);                       /* the time column's heading: any name */
    while (!eor) {
        char *h = read_field(&c, &eor, err, errlen);
        if (!h)
            goto fail;
        if (s->n_cols == capc) {
            char **c2 = realloc(s->col, (size_t)(capc *= 2) * sizeof *c2);
            if (!c2) {
                free(h);
                rep_seterr(err, errlen, "%s: out of memory", name);
                goto fail;
            }
            s->col = c2;
        }
        s->col[s->n_cols++] = h;
    }
    size_t nc = (size_t)s->n_cols;
    double *row = malloc((nc + 1) * sizeof *row);
    if (!row) {
        rep_seterr(err, errlen, "%s: out of memory", name);
        goto fail;
    }
    while (c.p < c.end) {
        const char *lp = c.p;
        int line = c.line;
        /* blank lines (a trailing newline, CRLF files) are not records */
        const char *q = lp;
        while (q < c.end && (*q == ' ' || *q == '\t' || *q == '\r'))
            q++;
        if (q >= c.end || *q == '\n') {
            c.p = q < c.end ? q + 1 : q;
            if (q < c.end) {
                c.line++;
                c.bol = c.p;
            }
            continue;
        }
        if (used && !starts_number(lp, c.end)) {
            *used = (size_t)(lp - text);
            free(row);
            goto done;
        }
        size_t k = 0;
        eor = 0;
        while (!eor) {
            const char *fs = c.p;
            char *f = read_field(&c, &eor, err, errlen);
            if (!f) {
                free(row);
                goto fail;
            }
            if (k > nc) {
                rep_seterr(err, errlen, "%s:%d:%d: more fields than the %zu of the header row",
                       name, line, (int)(fs - lp) + 1, nc + 1);
                free(f);
                free(row);
                goto fail;
            }
            if (parse_num(f, &row[k]) != 0) {
                rep_seterr(err, errlen, "%s:%d:%d: not a number: '%.40s'", name, line,
                       (int)(fs - lp) + 1, f);
                free(f);
                free(row);
                goto fail;
            }
            free(f);
            k++;
        }
        if (k != nc + 1) {
            rep_seterr(err, errlen, "%s:%d: %zu fields, the header row has %zu", name, line, k,
                   nc + 1);
            free(row);
            goto fail;
        }
        if (isnan(row[0])) {
            rep_seterr(err, errlen, "%s:%d:1: time is not a number", name, line);
            free(row);
            goto fail;
        }
        if (s->n > 0 && row[0] < s->t[s->n - 1]) {
            rep_seterr(err, errlen, "%s:%d:1: time goes backwards (%.17g after %.17g)", name,
                   line, row[0], s->t[s->n - 1]);
            free(row);
            goto fail;
        }
        if (trace_append(s, row[0], row + 1) != 0) {
            rep_seterr(err, errlen, "%s: out of memory", name);
            free(row);
            goto fail;
        }
    }
    free(row);
    if (used)
        *used = len;
done:
    if (group_plots(s) != 0) {
        rep_seterr(err, errlen, "%s: out of memory", name);
        goto fail;
    }
    return 0;
fail:
    trace_free(s);
    return -1;
}

int trace_read_csv(const char *path, ScopeRec *s, char *err, size_t errlen)
{
    memset(s, 0, sizeof *s);
    size_t len;
    char *text = rep_read_file(path, &len, err, errlen);
    if (!text)
        return -1;
    int rc = trace_csv_parse(text, len, path, 1, s, NULL, err, errlen);
    free(text);
    if (rc != 0)
        return -1;
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    size_t bl = strlen(base);
    if (bl > 4 && strcasecmp(base + bl - 4, ".csv") == 0)
        bl -= 4;
    s->stem = strndup(base, bl);
    s->path = strndup(base, bl);
    if (!s->stem || !s->path) {
        trace_free(s);
        rep_seterr(err, errlen, "%s: out of memory", path);
        return -1;
    }
    return 0;
}

int trace_find_column(const ScopeRec *s, const char *name)
{
    for (int k = 0; k < s->n_cols; k++)
        if (strcmp(s->col[k], name) == 0)
            return k;
    for (int p = 0; p < s->n_plots; p++)
        if (s->plot[p].width == 1 && strcmp(s->plot[p].label, name) == 0)
            return s->plot[p].col0;
    return -1;
}
