/* sweep_out.c: what a sweep leaves in DIR --
 *   sweep.csv    one row per case in case order: case number (from 1), the
 *                varied values, the measures (empty where there is none),
 *                status ("ok" or the error), wall time of the case in ms
 *   sweep.json   the sweep's definition (model, --set, --vary, --measure,
 *                cases, seed, shard), which --resume and --merge compare
 *   sweep.png    the measures against the varied parameter, or heat maps
 * A shard I of N writes sweep.I.csv and sweep.I.json instead.  Numbers are
 * written as the shortest text that reads back as the same double, so
 * tables from different schedules are equal byte for byte but for the wall
 * time.
 * SPDX-License-Identifier: MIT */
#include "sweep.h"

#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "output.h"
#include "report.h"
#include "render.h"
#include "trace.h"

/*---- CSV ----*/

static int grow(char **buf, size_t *cap, size_t need)
{
    if (need <= *cap)
        return 0;
    size_t c = *cap ? *cap : 256;
    while (c < need)
        c *= 2;
    char *b = realloc(*buf, c);
    if (!b)
        return -1;
    *buf = b;
    *cap = c;
    return 0;
}

int sw_csv_field(char **buf, size_t *len, size_t *cap, const char *s)
{
    size_t n = strlen(s);
    int quote = n > 0 && (strpbrk(s, ",\"\r\n") || s[0] == ' ' || s[n - 1] == ' ');
    if (grow(buf, cap, *len + 2 * n + 3) != 0)
        return -1;
    char *p = *buf + *len;
    if (quote)
        *p++ = '"';
    for (const char *c = s; *c; c++) {
        if (*c == '"')
            *p++ = '"';
        *p++ = *c == '\n' || *c == '\r' ? ' ' : *c;
    }
    if (quote)
        *p++ = '"';
    *p = 0;
    *len = (size_t)(p - *buf);
    return 0;
}

int sw_csv_split(const char *line, char **field, int max)
{
    int n = 0;
    const char *p = line;
    for (;;) {
        size_t cap = strlen(p) + 1, k = 0;
        char *f = malloc(cap);
        if (!f || n == max) {
            free(f);
            goto bad;
        }
        if (*p == '"') {
            for (p++;; p++) {
                if (!*p) {
                    free(f);
                    goto bad;                   /* an unclosed quote */
                }
                if (*p == '"' && p[1] == '"')
                    f[k++] = *p++;
                else if (*p == '"')
                    break;
                else
                    f[k++] = *p;
            }
            p++;
            if (*p && *p != ',') {
                free(f);
                goto bad;
            }
        } else {
            while (*p && *p != ',')
                f[k++] = *p++;
        }
        f[k] = 0;
        field[n++] = f;
        if (!*p)
            return n;
        p++;                                    /* the comma */
    }
bad:
    for (int i = 0; i < n; i++)
        free(field[i]);
    return -1;
}

static void free_fields(char **f, int n)
{
    for (int i = 0; i < n; i++)
        free(f[i]);
}

/*---- the table ----*/

void sw_table_free(SwTable *t)
{
    for (int c = 0; t->head && c < t->n_col; c++)
        free(t->head[c]);
    for (long k = 0; t->row && k < t->n_rows; k++)
        free(t->row[k]);
    free(t->head);
    free(t->row);
    memset(t, 0, sizeof *t);
}

int sw_table_init(SwTable *t, const Sweep *sw)
{
    memset(t, 0, sizeof *t);
    t->n_col = 1 + sw->n_vary + sw->n_mcol + 2;
    t->head = calloc((size_t)t->n_col, sizeof *t->head);
    t->n_rows = sw->n_cases;
    t->row = calloc((size_t)t->n_rows + 1, sizeof *t->row);
    if (!t->head || !t->row) {
        sw_table_free(t);
        return -1;
    }
    int c = 0;
    t->head[c++] = strdup("case");
    for (int j = 0; j < sw->n_vary; j++)
        t->head[c++] = strdup(sw->vary[j].name);
    for (int i = 0; i < sw->n_meas; i++)
        for (int q = 0; q < sw->meas[i].ncol; q++) {
            char h[1200];
            sw_meas_heading(&sw->meas[i], q, h, sizeof h);
            t->head[c++] = strdup(h);
        }
    t->head[c++] = strdup("status");
    t->head[c++] = strdup("wall_ms");
    for (c = 0; c < t->n_col; c++)
        if (!t->head[c]) {
            sw_table_free(t);
            return -1;
        }
    return 0;
}

static char *header_line(const SwTable *t)
{
    char *b = NULL;
    size_t len = 0, cap = 0;
    for (int c = 0; c < t->n_col; c++)
        if ((c && (grow(&b, &cap, len + 2) != 0 || (b[len++] = ',', 0))) ||
            sw_csv_field(&b, &len, &cap, t->head[c]) != 0) {
            free(b);
            return NULL;
        }
    return b;
}

/* The CSV text of case k's varied values, into b. */
static int put_values(char **b, size_t *len, size_t *cap, const double *val, int n)
{
    for (int j = 0; j < n; j++) {
        char num[40];
        trace_fmt_double(num, sizeof num, val[j]);
        if (grow(b, cap, *len + 2) != 0)
            return -1;
        (*b)[(*len)++] = ',';
        if (sw_csv_field(b, len, cap, num) != 0)
            return -1;
    }
    return 0;
}

int sw_table_put(SwTable *t, const Sweep *sw, const double *val, const SwResult *r)
{
    char *b = NULL, num[40];
    size_t len = 0, cap = 0;
    snprintf(num, sizeof num, "%ld", r->k + 1);
    int rc = sw_csv_field(&b, &len, &cap, num);
    if (rc == 0)
        rc = put_values(&b, &len, &cap, val, sw->n_vary);
    for (int c = 0; rc == 0 && c < sw->n_mcol; c++) {
        if (isnan(r->m[c]))
            num[0] = 0;
        else
            trace_fmt_double(num, sizeof num, r->m[c]);
        rc = grow(&b, &cap, len + 2);
        if (rc == 0) {
            b[len++] = ',';
            rc = sw_csv_field(&b, &len, &cap, num);
        }
    }
    snprintf(num, sizeof num, "%.3f", r->wall_ms);
    const char *tail[2] = { r->ok ? "ok" : r->msg ? r->msg : "failed", num };
    for (int q = 0; rc == 0 && q < 2; q++) {
        rc = grow(&b, &cap, len + 2);
        if (rc == 0) {
            b[len++] = ',';
            rc = sw_csv_field(&b, &len, &cap, tail[q]);
        }
    }
    if (rc != 0 || r->k < 0 || r->k >= t->n_rows || t->row[r->k]) {
        free(b);
        return -1;
    }
    t->row[r->k] = b;
    t->n_done++;
    t->n_failed += !r->ok;
    return 0;
}

int sw_table_write(const SwTable *t, const char *path, char *err, size_t errlen)
{
    char *head = header_line(t);
    size_t len = head ? strlen(head) : 0, cap = len + 2;
    char *b = head;
    int rc = head ? 0 : -1;
    if (rc == 0)
        b[len++] = '\n', b[len] = 0;
    for (long k = 0; rc == 0 && k < t->n_rows; k++) {
        if (!t->row[k])
            continue;
        size_t n = strlen(t->row[k]);
        rc = grow(&b, &cap, len + n + 2);
        if (rc == 0) {
            memcpy(b + len, t->row[k], n);
            len += n;
            b[len++] = '\n';
        }
    }
    if (rc != 0)
        sw_seterr(err, errlen, "%s: out of memory", path);
    else
        rc = write_atomic(path, b, len, err, errlen);
    free(b);
    return rc;
}

/* The whole file (up to a NUL, which no table has).  0, 1 when it does
 * not exist, -1 with err. */
static int read_text(const char *path, char **text, size_t *len, char *err, size_t errlen)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return errno == ENOENT ? 1 : (sw_seterr(err, errlen, "%s: %s", path, strerror(errno)), -1);
    char *b = NULL;
    size_t cap = 0;
    ssize_t n = getdelim(&b, &cap, 0, f);
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(b);
        sw_seterr(err, errlen, "%s: cannot read", path);
        return -1;
    }
    if (n < 0) {                               /* an empty file */
        free(b);
        b = strdup("");
        n = 0;
    }
    *text = b;
    *len = (size_t)n;
    return b ? 0 : (sw_seterr(err, errlen, "%s: out of memory", path), -1);
}

/* A row read back belongs to case k: its number, shard and (with sw) its
 * varied values.  0, or -1 with err. */
static int check_row(const SwTable *t, const Sweep *sw, int shard_i, int shard_n, char **f,
                     const char *path, int line, long *kout, char *err, size_t errlen)
{
    char *e;
    long k = strtol(f[0], &e, 10) - 1;
    if (*e || e == f[0] || k < 0 || k >= t->n_rows) {
        sw_seterr(err, errlen, "%s:%d: '%s' is not a case number of this sweep (1 to %ld)", path, line,
               f[0], t->n_rows);
        return -1;
    }
    if (shard_n > 1 && k % shard_n != shard_i - 1) {
        sw_seterr(err, errlen, "%s:%d: case %ld does not belong to shard %d/%d", path, line, k + 1,
               shard_i, shard_n);
        return -1;
    }
    if (t->row[k]) {
        sw_seterr(err, errlen, "%s:%d: case %ld appears twice", path, line, k + 1);
        return -1;
    }
    if (sw) {
        double *val = malloc(((size_t)sw->n_vary + 1) * sizeof *val);
        if (!val) {
            sw_seterr(err, errlen, "out of memory");
            return -1;
        }
        sw_case_values(sw, k, val);
        for (int j = 0; j < sw->n_vary; j++) {
            char num[40];
            trace_fmt_double(num, sizeof num, val[j]);
            if (strcmp(num, f[1 + j]) != 0) {
                sw_seterr(err, errlen, "%s:%d: case %ld has %s = %s, but this sweep's case %ld has %s",
                       path, line, k + 1, sw->vary[j].name, f[1 + j], k + 1, num);
                free(val);
                return -1;
            }
        }
        free(val);
    }
    *kout = k;
    return 0;
}

static int table_load(SwTable *t, const Sweep *sw, int shard_i, int shard_n, const char *path,
                      int *found, char *err, size_t errlen)
{
    char *text;
    size_t len;
    *found = 0;
    int rr = read_text(path, &text, &len, err, errlen);
    if (rr != 0)
        return rr > 0 ? 0 : -1;
    *found = 1;
    char *head = header_line(t);
    char **f = calloc((size_t)t->n_col + 1, sizeof *f);
    int rc = head && f ? 0 : -1, line = 0;
    if (rc)
        sw_seterr(err, errlen, "out of memory");
    for (char *p = text; rc == 0 && *p;) {
        char *nl = strchr(p, '\n');
        if (!nl)
            break;                      /* cut off while being written: not a row */
        *nl = 0;
        line++;
        if (line == 1) {
            if (strcmp(p, head) != 0) {
                sw_seterr(err, errlen, "%s: the columns are not this sweep's: '%s' (this sweep: '%s')",
                       path, p, head);
                rc = -1;
            }
        } else {
            int nf = sw_csv_split(p, f, t->n_col + 1);
            long k;
            if (nf != t->n_col) {
                sw_seterr(err, errlen, "%s:%d: %d fields, the header has %d", path, line,
                       nf < 0 ? 0 : nf, t->n_col);
                rc = -1;
            } else if (check_row(t, sw, shard_i, shard_n, f, path, line, &k, err, errlen) != 0) {
                rc = -1;
            } else if (!(t->row[k] = strdup(p))) {
                rc = -1;
            } else {
                t->n_done++;
                t->n_failed += strcmp(f[t->n_col - 2], "ok") != 0;
            }
            if (nf > 0)
                free_fields(f, nf);
        }
        p = nl + 1;
    }
    if (rc == 0 && line == 0) {
        sw_seterr(err, errlen, "%s: no header line", path);
        rc = -1;
    }
    free(f);
    free(head);
    free(text);
    return rc;
}

int sw_table_load(SwTable *t, const Sweep *sw, const char *path, int *found, char *err,
                  size_t errlen)
{
    return table_load(t, sw, sw->shard_i, sw->shard_n, path, found, err, errlen);
}

/*---- the definition ----*/

static const char *kind_name(SwKind k)
{
    static const char *const n[] = { "grid", "uniform", "normal", "lognormal" };
    return n[k];
}

/* The file's text: indented, in the order written, with a final newline. */
static char *meta_text(json_t *o)
{
    char *s = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
    char *s2 = s ? realloc(s, strlen(s) + 2) : NULL;
    if (!s2) {
        free(s);
        return NULL;
    }
    return strcat(s2, "\n");
}

char *sw_meta_json(const Sweep *sw)
{
    json_t *o = json_object(), *set = json_array(), *vary = json_array(), *meas = json_array();
    json_object_set_new(o, "flange_sweep", json_integer(1));
    json_object_set_new(o, "model", json_string(sw->model));
    json_object_set_new(o, "name", json_string(sw->name));
    for (int i = 0; i < sw->n_set; i++) {
        char *s = malloc(strlen(sw->set[i].lhs) + strlen(sw->set[i].expr) + 2);
        if (s) {
            sprintf(s, "%s=%s", sw->set[i].lhs, sw->set[i].expr);
            json_array_append_new(set, json_string(s));
        }
        free(s);
    }
    json_object_set_new(o, "set", set);
    json_object_set_new(o, "stop", isnan(sw->stop) ? json_null() : json_real(sw->stop));
    for (int j = 0; j < sw->n_vary; j++) {
        const SwVary *v = &sw->vary[j];
        json_t *e = json_object();
        json_object_set_new(e, "name", json_string(v->name));
        json_object_set_new(e, "values", json_string(v->values));
        json_object_set_new(e, "kind", json_string(kind_name(v->kind)));
        if (v->kind == SW_GRID)
            json_object_set_new(e, "n", json_integer(v->n));
        json_array_append_new(vary, e);
    }
    json_object_set_new(o, "vary", vary);
    json_object_set_new(o, "zip", json_boolean(sw->zip));
    json_object_set_new(o, "samples", json_integer(sw->samples));
    json_object_set_new(o, "seed", json_integer((json_int_t)sw->seed));
    for (int i = 0; i < sw->n_meas; i++)
        json_array_append_new(meas, json_string(sw->meas[i].spec));
    json_object_set_new(o, "measures", meas);
    json_object_set_new(o, "cases", json_integer(sw->n_cases));
    if (sw->shard_n > 1)
        json_object_set_new(o, "shard", json_pack("[ii]", sw->shard_i, sw->shard_n));
    char *s = meta_text(o);
    json_decref(o);
    return s;
}

/*---- merging shards ----*/

/* The definition without its shard, as comparable text. */
static char *definition(json_t *meta)
{
    json_t *c = json_deep_copy(meta);
    json_object_del(c, "shard");
    char *s = json_dumps(c, JSON_COMPACT | JSON_SORT_KEYS);
    json_decref(c);
    return s;
}

typedef struct Shard { int i, n; json_t *meta; } Shard;

static int by_shard(const void *a, const void *b)
{
    return ((const Shard *)a)->i - ((const Shard *)b)->i;
}

/* DIR/sweep.I.json of every shard, sorted by I.  0 or -1 after reporting. */
static int find_shards(const char *dir, Shard **out, int *n_out, DiagList *d)
{
    DIR *dp = opendir(dir);
    if (!dp) {
        diag_err(d, dir, 0, 0, "cannot read the folder: %s", strerror(errno));
        return -1;
    }
    Shard *sh = NULL;
    int n = 0, rc = 0;
    struct dirent *de;
    while ((de = readdir(dp)) != NULL) {
        int i, used = 0;
        if (sscanf(de->d_name, "sweep.%d.json%n", &i, &used) != 1 || de->d_name[used] || i < 1)
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        json_error_t je;
        json_t *m = json_load_file(path, 0, &je);
        json_t *s = m ? json_object_get(m, "shard") : NULL;
        if (!m || !json_is_array(s) || json_array_size(s) != 2 ||
            json_integer_value(json_array_get(s, 0)) != i) {
            diag_err(d, path, m ? 0 : je.line, m ? 0 : je.column, "%s",
                     m ? "not a shard's sweep definition (no \"shard\": [I, N] with this I)" : je.text);
            json_decref(m);
            rc = -1;
            continue;
        }
        Shard *s2 = realloc(sh, (size_t)(n + 1) * sizeof *sh);
        if (!s2) {
            json_decref(m);
            rc = -1;
            break;
        }
        sh = s2;
        sh[n++] = (Shard){ i, (int)json_integer_value(json_array_get(s, 1)), m };
    }
    closedir(dp);
    if (n)
        qsort(sh, (size_t)n, sizeof *sh, by_shard);
    *out = sh;
    *n_out = n;
    return rc;
}

static void free_shards(Shard *sh, int n)
{
    for (int k = 0; k < n; k++)
        json_decref(sh[k].meta);
    free(sh);
}

/* The shards are one sweep, all there: 0, or -1 after reporting. */
static int check_shards(const char *dir, const Shard *sh, int n, DiagList *d)
{
    if (n == 0) {
        diag_err(d, dir, 0, 0, "no shards to merge (no sweep.I.json)");
        diag_hint(d, "run `flange sweep ... --shard I/N -o %s` for I = 1 .. N first", dir);
        return -1;
    }
    int N = sh[0].n, rc = 0;
    char *def0 = definition(sh[0].meta);
    for (int k = 0; k < n; k++) {
        char *def = definition(sh[k].meta);
        if (sh[k].n != N) {
            diag_err(d, dir, 0, 0, "sweep.%d.json is shard %d of %d, sweep.%d.json of %d", sh[0].i,
                     sh[0].i, N, sh[k].i, sh[k].n);
            rc = -1;
        } else if (!def || !def0 || strcmp(def, def0) != 0) {
            diag_err(d, dir, 0, 0, "sweep.%d.json and sweep.%d.json define different sweeps "
                     "(model, --set, --vary, --measure or --seed differ)", sh[0].i, sh[k].i);
            rc = -1;
        }
        free(def);
    }
    free(def0);
    for (int i = 1, k = 0; rc == 0 && i <= N; i++) {
        while (k < n && sh[k].i < i)
            k++;
        if (k == n || sh[k].i != i) {
            diag_err(d, dir, 0, 0, "shard %d of %d is missing (no sweep.%d.json)", i, N, i);
            rc = -1;
        }
    }
    if (rc == 0 && n != N) {
        diag_err(d, dir, 0, 0, "shards beyond %d of %d are present", N, N);
        rc = -1;
    }
    return rc;
}

/* The header of a table from a shard's CSV and definition. */
static int table_from_csv(SwTable *t, json_t *meta, const char *csv, DiagList *d)
{
    memset(t, 0, sizeof *t);
    FILE *f = fopen(csv, "r");
    char *line = NULL;
    size_t cap = 0;
    ssize_t n = f ? getline(&line, &cap, f) : -1;
    if (f)
        fclose(f);
    if (n <= 0 || line[n - 1] != '\n') {
        diag_err(d, csv, 0, 0, "%s", f ? "no header line" : strerror(errno));
        free(line);
        return -1;
    }
    line[n - 1] = 0;
    char *fld[4096];
    int nf = sw_csv_split(line, fld, 4096);
    free(line);
    if (nf < 3) {
        diag_err(d, csv, 1, 0, "not a sweep table's header");
        if (nf > 0)
            free_fields(fld, nf);
        return -1;
    }
    t->n_col = nf;
    t->head = malloc((size_t)nf * sizeof *t->head);
    t->n_rows = (long)json_integer_value(json_object_get(meta, "cases"));
    t->row = calloc((size_t)t->n_rows + 1, sizeof *t->row);
    if (!t->head || !t->row) {
        free_fields(fld, nf);
        sw_table_free(t);
        return -1;
    }
    memcpy(t->head, fld, (size_t)nf * sizeof *fld);
    return 0;
}

int sw_merge(const char *dir, int no_png, int quiet)
{
    DiagList d = { 0 };
    Shard *sh = NULL;
    int n = 0;
    if (find_shards(dir, &sh, &n, &d) != 0 || check_shards(dir, sh, n, &d) != 0) {
        free_shards(sh, n);
        return 1;
    }
    char path[4096], err[2048];
    SwTable t;
    snprintf(path, sizeof path, "%s/sweep.1.csv", dir);
    int rc = table_from_csv(&t, sh[0].meta, path, &d) == 0 ? 0 : 1;
    for (int k = 0; rc == 0 && k < n; k++) {
        int found;
        snprintf(path, sizeof path, "%s/sweep.%d.csv", dir, sh[k].i);
        if (table_load(&t, NULL, sh[k].i, sh[k].n, path, &found, err, sizeof err) != 0 || !found) {
            if (found)
                rep_report(&d, 0, err);
            else
                diag_err(&d, path, 0, 0, "missing: shard %d of %d has no table", sh[k].i, sh[k].n);
            rc = 1;
        }
    }
    long missing = 0, first = -1;
    for (long k = 0; rc == 0 && k < t.n_rows; k++)
        if (!t.row[k] && missing++ == 0)
            first = k;
    if (rc == 0 && missing) {
        int N = sh[0].n;
        diag_err(&d, dir, 0, 0, "%ld of %ld cases have no row (the first: case %ld, of shard %ld/%d)",
                 missing, t.n_rows, first + 1, first % N + 1, N);
        diag_hint(&d, "finish that shard with the same command and --resume, then merge again");
        rc = 1;
    }
    json_t *meta = NULL;
    char *text = NULL;
    if (rc == 0) {
        meta = json_deep_copy(sh[0].meta);
        json_object_del(meta, "shard");
        text = meta_text(meta);
        snprintf(path, sizeof path, "%s/sweep.csv", dir);
        if (sw_table_write(&t, path, err, sizeof err) != 0) {
            rep_report(&d, 0, err);
            rc = 1;
        }
    }
    if (rc == 0 && !text) {
        diag_err(&d, dir, 0, 0, "out of memory");
        rc = 1;
    }
    if (rc == 0) {
        snprintf(path, sizeof path, "%s/sweep.json", dir);
        if (write_atomic(path, text, strlen(text), err, sizeof err) != 0) {
            rep_report(&d, 0, err);
            rc = 1;
        }
    }
    const char *why = NULL;
    if (rc == 0 && !no_png) {
        snprintf(path, sizeof path, "%s/sweep.png", dir);
        if (sw_picture(text, &t, path, &why, &d) != 0)
            rc = 1;
    }
    if (rc == 0 && !quiet)
        printf("merged %d shards: %ld cases (%ld ok, %ld failed) into %s/sweep.csv%s%s%s\n", n,
               t.n_rows, t.n_rows - t.n_failed, t.n_failed, dir, no_png || why ? "" : " and sweep.png",
               why ? "; no picture: " : "", why ? why : "");
    if (rc == 0 && t.n_failed)
        rc = 1;
    free(text);
    json_decref(meta);
    sw_table_free(&t);
    free_shards(sh, n);
    return rc;
}

/*---- the picture ----*/

/* The plot label of a measure heading "Scope:Force [N]:cross 1e-6":
 * "Force [N]: cross 1e-6". */
static void measure_label(const char *head, char *buf, size_t n)
{
    const char *c1 = strchr(head, ':'), *c2 = strrchr(head, ':');
    if (c1 && c2 > c1)
        snprintf(buf, n, "%.*s: %s", (int)(c2 - c1 - 1), c1 + 1, c2 + 1);
    else
        snprintf(buf, n, "%s", head);
}

typedef struct Cells {
    long    n;               /* rows */
    int     nv, nm;          /* varied values, measures per row */
    double *v, *m;           /* n x nv, n x nm */
} Cells;

static int read_cells(const SwTable *t, int nv, Cells *c)
{
    c->n = t->n_rows;
    c->nv = nv;
    c->nm = t->n_col - 3 - nv;
    c->v = malloc(((size_t)c->n * (size_t)nv + 1) * sizeof *c->v);
    c->m = malloc(((size_t)c->n * (size_t)c->nm + 1) * sizeof *c->m);
    char **f = calloc((size_t)t->n_col + 1, sizeof *f);
    if (!c->v || !c->m || !f || c->nm < 0) {
        free(f);
        return -1;
    }
    for (long k = 0; k < c->n; k++) {
        int nf = t->row[k] ? sw_csv_split(t->row[k], f, t->n_col + 1) : -1;
        for (int j = 0; j < nv + c->nm; j++) {
            double x = NAN;
            if (nf == t->n_col && f[1 + j][0]) {
                char *e;
                x = strtod(f[1 + j], &e);
                if (*e)
                    x = NAN;
            }
            if (j < nv)
                c->v[k * nv + j] = x;
            else
                c->m[k * c->nm + j - nv] = x;
        }
        if (nf > 0)
            free_fields(f, nf);
    }
    free(f);
    return 0;
}

static int rnd_sym(const char *name, void *fn, size_t size, DiagList *d)
{
    void *s = out_renderer_sym(name, d);
    if (!s)
        return -1;
    memcpy(fn, &s, size);                 /* object to function pointer */
    return 0;
}

typedef struct Order { double x; long k; } Order;

static int by_x(const void *a, const void *b)
{
    const Order *p = a, *q = b;
    return p->x < q->x ? -1 : p->x > q->x ? 1 : (p->k > q->k) - (p->k < q->k);
}

/* Every measure against varied value 0 (a grid: points joined by a line;
 * random values: points). */
static int line_picture(json_t *meta, const SwTable *t, const Cells *c, int points_only,
                        const char *path, DiagList *d)
{
    rnd_plot_png_fn draw;
    if (rnd_sym("rnd_plot_png", &draw, sizeof draw, d) != 0)
        return -1;
    Order *o = malloc(((size_t)c->n + 1) * sizeof *o);
    double *x = malloc(((size_t)c->n + 1) * sizeof *x);
    double *y = malloc(((size_t)c->n * (size_t)c->nm + 1) * sizeof *y);
    RPlot *pl = calloc((size_t)c->nm + 1, sizeof *pl);
    RSeries *se = calloc((size_t)c->nm + 1, sizeof *se);
    char (*lab)[512] = calloc((size_t)c->nm + 1, sizeof *lab);
    int rc = -1;
    if (!o || !x || !y || !pl || !se || !lab) {
        diag_err(d, path, 0, 0, "out of memory");
        goto done;
    }
    long n = 0;
    for (long k = 0; k < c->n; k++)
        if (isfinite(c->v[k * c->nv]))
            o[n++] = (Order){ c->v[k * c->nv], k };
    qsort(o, (size_t)n, sizeof *o, by_x);
    for (long i = 0; i < n; i++)
        x[i] = o[i].x;
    for (int q = 0; q < c->nm; q++) {
        double *yq = y + (size_t)q * (size_t)c->n;
        for (long i = 0; i < n; i++)
            yq[i] = c->m[o[i].k * c->nm + q];
        measure_label(t->head[1 + c->nv + q], lab[q], sizeof lab[q]);
        se[q] = (RSeries){ .name = lab[q], .t = x, .y = yq, .n = (size_t)n };
        pl[q] = (RPlot){ .ylabel = lab[q], .ymin = NAN, .ymax = NAN, .n = 1, .s = &se[q] };
    }
    const char *name = json_string_value(json_object_get(meta, "name"));
    char title[1024];
    snprintf(title, sizeof title, "sweep of %s \u2014 %s", t->head[1], name ? name : "");
    RScope sc = { .title = title, .n_plots = c->nm, .plots = pl, .t0 = NAN, .t1 = NAN };
    RStyle st = { .xlabel = t->head[1], .marks = points_only ? 2 : 1 };
    char err[1024];
    rc = draw(&sc, &st, path, err, sizeof err);
    if (rc != 0)
        rep_report(d, 0, err);
done:
    free(o);
    free(x);
    free(y);
    free(pl);
    free(se);
    free(lab);
    return rc;
}

/* A heat map per measure over the grid of varied values 0 (x) and 1 (y). */
static int heat_picture(json_t *meta, const SwTable *t, const Cells *c, long n0, long n1,
                        const char *path, DiagList *d)
{
    rnd_heat_png_fn draw;
    if (rnd_sym("rnd_heat_png", &draw, sizeof draw, d) != 0)
        return -1;
    double *xv = malloc(((size_t)n0 + 1) * sizeof *xv), *yv = malloc(((size_t)n1 + 1) * sizeof *yv);
    double *z = malloc(((size_t)c->nm * (size_t)n0 * (size_t)n1 + 1) * sizeof *z);
    const double **zm = calloc((size_t)c->nm + 1, sizeof *zm);
    const char **lb = calloc((size_t)c->nm + 1, sizeof *lb);
    char (*lab)[512] = calloc((size_t)c->nm + 1, sizeof *lab);
    int rc = -1;
    if (!xv || !yv || !z || !zm || !lb || !lab) {
        diag_err(d, path, 0, 0, "out of memory");
        goto done;
    }
    /* case i*n1 + j is (x_i, y_j): the first --vary is the outer loop */
    for (long i = 0; i < n0; i++)
        xv[i] = c->v[(i * n1) * c->nv];
    for (long j = 0; j < n1; j++)
        yv[j] = c->v[j * c->nv + 1];
    for (int q = 0; q < c->nm; q++) {
        double *zq = z + (size_t)q * (size_t)(n0 * n1);
        for (long i = 0; i < n0; i++)
            for (long j = 0; j < n1; j++)
                zq[j * n0 + i] = c->m[(i * n1 + j) * c->nm + q];
        zm[q] = zq;
        measure_label(t->head[1 + c->nv + q], lab[q], sizeof lab[q]);
        lb[q] = lab[q];
    }
    const char *name = json_string_value(json_object_get(meta, "name"));
    char title[1024];
    snprintf(title, sizeof title, "sweep of %s and %s \u2014 %s", t->head[1], t->head[2],
             name ? name : "");
    RHeat h = { .title = title, .xlabel = t->head[1], .ylabel = t->head[2], .nx = (int)n0,
                .ny = (int)n1, .xv = xv, .yv = yv, .n_maps = c->nm, .label = lb, .z = zm };
    char err[1024];
    rc = draw(&h, path, err, sizeof err);
    if (rc != 0)
        rep_report(d, 0, err);
done:
    free(xv);
    free(yv);
    free(z);
    free(zm);
    free(lb);
    free(lab);
    return rc;
}

int sw_picture(const char *meta_json, const SwTable *t, const char *path, const char **why,
               DiagList *d)
{
    *why = NULL;
    json_error_t je;
    json_t *meta = json_loads(meta_json, 0, &je);
    json_t *vary = json_object_get(meta, "vary");
    int nv = (int)json_array_size(vary), zip = json_is_true(json_object_get(meta, "zip"));
    int n_grid = 0;
    for (int j = 0; j < nv; j++) {
        const char *kind = json_string_value(json_object_get(json_array_get(vary, j), "kind"));
        n_grid += kind && strcmp(kind, "grid") == 0;
    }
    long samples = (long)json_integer_value(json_object_get(meta, "samples"));
    Cells c = { 0 };
    int rc = 0;
    if (!meta) {
        diag_err(d, path, 0, 0, "internal error: the sweep's definition does not parse: %s", je.text);
        return -1;
    }
    if (read_cells(t, nv, &c) != 0) {
        diag_err(d, path, 0, 0, "out of memory");
        rc = -1;
    } else if (c.nm == 0) {
        *why = "no measures to draw";
    } else if (nv == 1 || (zip && n_grid == nv && samples == 0)) {
        rc = line_picture(meta, t, &c, n_grid == 0, path, d);
    } else if (nv == 2 && n_grid == 2 && samples == 0) {
        long n0 = (long)json_integer_value(json_object_get(json_array_get(vary, 0), "n"));
        long n1 = (long)json_integer_value(json_object_get(json_array_get(vary, 1), "n"));
        rc = heat_picture(meta, t, &c, n0, n1, path, d);
    } else {
        *why = "a picture is drawn for one varied parameter, or two on a grid";
    }
    free(c.v);
    free(c.m);
    json_decref(meta);
    return rc;
}
