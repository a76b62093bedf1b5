/* holds.c: held sets in DIR/holds/, one text file per label, and the
 * `flange holds` command.  A held file reads like this:
 *
 *   # flange held set, format 1 ...
 *   label: Run 1
 *   created: 2025-05-01T10:00:00Z
 *   scopes: 2
 *   contains: 1001: Scope                 (rows and path of each scope, so a
 *   contains: 5003: Drive/Currents         listing need not read the data)
 *   scope: Drive/Currents                 one section per scope:
 *   stem: Drive.Currents
 *   model: ev_drive
 *   plot: 0 3 nan nan Phase currents [A]  first column, width, ymin, ymax, label
 *   data: 5003                            then the scope's CSV, exactly as in
 *   time,Phase currents [A]:ia,...         DIR/<stem>.csv, with that many rows
 *   0,0,0,0
 *   ...
 *
 * Values run to the end of their line, with "\n", "\r" and "\\" escaped.  The
 * file name is the label with bytes outside [A-Za-z0-9 _+=,()@.-] (and a
 * leading '.' or ' ') written as %XX; the label itself is the one inside.
 * SPDX-License-Identifier: MIT */
#include "holds.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "fileset.h"
#include "report.h"

/*---- Names ----*/

int holds_check_label(const char *label, char *err, size_t errlen)
{
    size_t n = strlen(label);
    if (n == 0 || n > 80) {
        rep_seterr(err, errlen, "a hold label has 1 to 80 characters, got %zu", n);
        return -1;
    }
    for (const unsigned char *p = (const unsigned char *)label; *p; p++)
        if (*p < 0x20 || *p == 0x7f || *p == '/') {
            rep_seterr(err, errlen, "a hold label may not contain '/' or control characters: '%s'",
                   label);
            return -1;
        }
    return 0;
}

static char *hold_path(const char *dir, const char *label)
{
    size_t n = strlen(dir) + 3 * strlen(label) + 16;
    char *p = malloc(n);
    if (!p)
        return NULL;
    size_t k = (size_t)snprintf(p, n, "%s/holds/", dir);
    for (const unsigned char *s = (const unsigned char *)label; *s; s++) {
        int keep = (*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') ||
                   (*s >= '0' && *s <= '9') || *s >= 0x80 || strchr(" _+=,()@.-", *s);
        if (s == (const unsigned char *)label && (*s == '.' || *s == ' '))
            keep = 0;
        if (keep)
            p[k++] = (char)*s;
        else
            k += (size_t)snprintf(p + k, n - k, "%%%02X", *s);
    }
    snprintf(p + k, n - k, ".hold");
    return p;
}

static void put_escaped(FILE *f, const char *v)
{
    for (; v && *v; v++) {
        if (*v == '\n')
            fputs("\\n", f);
        else if (*v == '\r')
            fputs("\\r", f);
        else if (*v == '\\')
            fputs("\\\\", f);
        else
            fputc(*v, f);
    }
}

static void put_value(FILE *f, const char *key, const char *v)
{
    fprintf(f, "%s: ", key);
    put_escaped(f, v);
    fputc('\n', f);
}

/* The value text [p, e) unescaped into a fresh string. */
static char *get_value(const char *p, const char *e)
{
    char *out = malloc((size_t)(e - p) + 1), *o = out;
    if (!out)
        return NULL;
    for (; p < e; p++) {
        if (*p == '\\' && p + 1 < e) {
            p++;
            *o++ = *p == 'n' ? '\n' : *p == 'r' ? '\r' : *p;
        } else {
            *o++ = *p;
        }
    }
    *o = 0;
    return out;
}

/*---- Saving ----*/

char *holds_file(const char *dir, const char *label)
{
    return hold_path(dir, label);
}

int holds_format(const char *label, const ScopeRec *s, int n, FILE *f)
{
    char when[32];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fputs("# flange held set, format 1: \"key: value\" lines, then per scope its plots\n"
          "# and \"data: ROWS\" followed by the scope's CSV (see src/holds.c)\n", f);
    put_value(f, "label", label);
    put_value(f, "created", when);
    fprintf(f, "scopes: %d\n", n);
    for (int k = 0; k < n; k++) {
        char pre[32];
        snprintf(pre, sizeof pre, "contains: %zu", s[k].n);
        put_value(f, pre, s[k].path);      /* "contains: ROWS: path" */
    }
    int bad = 0;
    for (int k = 0; k < n && !bad; k++) {
        const ScopeRec *r = &s[k];
        put_value(f, "scope", r->path);
        put_value(f, "stem", r->stem);
        put_value(f, "model", r->model ? r->model : "");
        for (int p = 0; p < r->n_plots; p++) {
            char lim[2][40];
            trace_fmt_double(lim[0], sizeof lim[0], r->plot[p].ymin);
            trace_fmt_double(lim[1], sizeof lim[1], r->plot[p].ymax);
            fprintf(f, "plot: %d %d %s %s ", r->plot[p].col0, r->plot[p].width, lim[0], lim[1]);
            put_escaped(f, r->plot[p].label);
            fputc('\n', f);
        }
        fprintf(f, "data: %zu\n", r->n);
        bad = trace_csv_fprint(r, f) != 0;
    }
    return bad || ferror(f) ? -1 : 0;
}

int holds_save(const char *dir, const char *label, const ScopeRec *s, int n,
               char *err, size_t errlen)
{
    if (holds_check_label(label, err, errlen) != 0)
        return -1;
    char *path = hold_path(dir, label);
    char *buf = NULL;
    size_t len = 0;
    FILE *f = path ? open_memstream(&buf, &len) : NULL;
    if (!f) {
        free(path);
        rep_seterr(err, errlen, "%s: out of memory", dir);
        return -1;
    }
    int bad = holds_format(label, s, n, f) != 0;
    bad |= fclose(f) != 0;
    int rc = -1;
    if (bad || !buf)
        rep_seterr(err, errlen, "%s: out of memory", path);
    else
        rc = write_atomic(path, buf, len, err, errlen);
    free(buf);
    free(path);
    return rc;
}

/*---- Loading ----*/

static void held_free1(HeldSet *h)
{
    free(h->label);
    free(h->file);
    free(h->created);
    for (int k = 0; k < h->n_scope; k++)
        trace_free(&h->scope[k]);
    free(h->scope);
    memset(h, 0, sizeof *h);
}

void holds_free(HeldSet *sets, int n)
{
    for (int k = 0; k < n; k++)
        held_free1(&sets[k]);
    free(sets);
}

static int key_is(const char *p, const char *e, const char *key, const char **val)
{
    size_t k = strlen(key);
    if ((size_t)(e - p) < k + 1 || memcmp(p, key, k) != 0 || p[k] != ':')
        return 0;
    *val = p + k + 1;
    if (*val < e && **val == ' ')
        (*val)++;
    return 1;
}

/* Parse one held file into h.  0 or -1 with err ("FILE:LINE: ..."). */
static int parse_held(const char *file, const char *text, size_t len, int data, HeldSet *h,
                      char *err, size_t errlen)
{
    memset(h, 0, sizeof *h);
    h->file = strdup(file);
    const char *p = text, *end = text + len;
    int line = 1, cur = -1, declared = -1, n_contains = 0;
    ScopeRec *sc = NULL;
    while (p < end) {
        const char *e = memchr(p, '\n', (size_t)(end - p));
        if (!e)
            e = end;
        const char *next = e < end ? e + 1 : e;
        const char *le = e > p && e[-1] == '\r' ? e - 1 : e, *v;
        if (p == le || *p == '#') {
            /* blank or comment */
        } else if (key_is(p, le, "label", &v)) {
            free(h->label);
            h->label = get_value(v, le);
        } else if (key_is(p, le, "created", &v)) {
            free(h->created);
            h->created = get_value(v, le);
        } else if (key_is(p, le, "scopes", &v)) {
            declared = atoi(v);
            if (h->scope || declared < 0 || declared > 100000) {
                rep_seterr(err, errlen, "%s:%d: bad scope count", file, line);
                return -1;
            }
            h->scope = calloc((size_t)declared + 1, sizeof *h->scope);
            if (!h->scope) {
                rep_seterr(err, errlen, "%s: out of memory", file);
                return -1;
            }
        } else if (key_is(p, le, "contains", &v)) {
            char *colon = memchr(v, ':', (size_t)(le - v));
            if (declared < 0 || n_contains >= declared || !colon) {
                rep_seterr(err, errlen, "%s:%d: unexpected 'contains' line", file, line);
                return -1;
            }
            /* the head's word on each scope, checked against its section */
            ScopeRec *r = &h->scope[n_contains];
            r->n = (size_t)strtoull(v, NULL, 10);
            r->path = get_value(colon + 1 + (colon[1] == ' '), le);
            n_contains++;
            if (h->n_scope < n_contains)
                h->n_scope = n_contains;          /* what held_free1 frees */
        } else if (key_is(p, le, "scope", &v)) {
            if (!data)
                break;                       /* a listing needs only the head */
            if (declared < 0 || cur + 1 >= declared) {
                rep_seterr(err, errlen, "%s:%d: more scopes than declared", file, line);
                return -1;
            }
            sc = &h->scope[++cur];
            char *path = get_value(v, le);
            if (cur >= n_contains || !path || !sc->path || strcmp(path, sc->path) != 0) {
                rep_seterr(err, errlen, "%s:%d: scope '%s' is not the scope the head lists "
                           "there ('%s'; a damaged file?)", file, line, path ? path : "?",
                           cur < n_contains && sc->path ? sc->path : "none");
                free(path);
                return -1;
            }
            free(path);
        } else if (sc && key_is(p, le, "stem", &v)) {
            free(sc->stem);
            sc->stem = get_value(v, le);
        } else if (sc && key_is(p, le, "model", &v)) {
            free(sc->model);
            sc->model = get_value(v, le);
        } else if (sc && key_is(p, le, "plot", &v)) {
            ScopePlot pl;
            char lo[40], hi[40];
            int used = 0;
            /* the label follows the four numbers after exactly one blank */
            if (sscanf(v, "%d %d %39s %39s%n", &pl.col0, &pl.width, lo, hi, &used) != 4 ||
                v + used >= le || v[used] != ' ') {
                rep_seterr(err, errlen, "%s:%d: bad plot line", file, line);
                return -1;
            }
            pl.ymin = strtod(lo, NULL);
            pl.ymax = strtod(hi, NULL);
            pl.label = get_value(v + used + 1, le);
            ScopePlot *p2 = realloc(sc->plot, (size_t)(sc->n_plots + 1) * sizeof *p2);
            if (!p2 || !pl.label) {
                free(pl.label);
                rep_seterr(err, errlen, "%s: out of memory", file);
                return -1;
            }
            sc->plot = p2;
            sc->plot[sc->n_plots++] = pl;
        } else if (sc && key_is(p, le, "data", &v)) {
            size_t rows = (size_t)strtoull(v, NULL, 10), used = 0;
            ScopeRec csv;
            if (trace_csv_parse(next, (size_t)(end - next), file, line + 1, &csv, &used, err,
                                errlen) != 0)
                return -1;
            if (csv.n != rows || rows != sc->n) {
                rep_seterr(err, errlen, "%s:%d: %zu rows of data, %zu declared (a damaged file?)",
                       file, line, csv.n, rows != sc->n ? sc->n : rows);
                trace_free(&csv);
                return -1;
            }
            for (const char *q = next; q < next + used; q++)
                line += *q == '\n';
            /* keep the stated plots; the CSV's own grouping is a guess */
            for (int k = 0; k < sc->n_plots; k++)
                if (sc->plot[k].col0 < 0 || sc->plot[k].width < 1 ||
                    sc->plot[k].col0 + sc->plot[k].width > csv.n_cols) {
                    rep_seterr(err, errlen, "%s: scope '%s': plot '%s' names columns the data "
                           "does not have", file, sc->path, sc->plot[k].label);
                    trace_free(&csv);
                    return -1;
                }
            if (sc->n_plots == 0) {
                sc->plot = csv.plot;
                sc->n_plots = csv.n_plots;
                csv.plot = NULL;
                csv.n_plots = 0;
            }
            sc->n_cols = csv.n_cols;
            sc->col = csv.col;
            sc->n = csv.n;
            sc->cap = csv.cap;
            sc->t = csv.t;
            sc->y = csv.y;
            csv.col = NULL;
            csv.n_cols = 0;
            csv.t = csv.y = NULL;
            trace_free(&csv);
            sc = NULL;                       /* a section ends with its data */
            p = next + used;
            line++;
            continue;
        } else {
            rep_seterr(err, errlen, "%s:%d: unexpected line '%.*s'", file, line,
                   (int)(le - p > 40 ? 40 : le - p), p);
            return -1;
        }
        p = next;
        line++;
    }
    if (!h->label || !*h->label) {
        rep_seterr(err, errlen, "%s: no label (not a held set?)", file);
        return -1;
    }
    if (!h->created)
        h->created = strdup("?");
    if (declared < 0 || n_contains != declared || (data && cur + 1 != declared)) {
        rep_seterr(err, errlen, "%s: %d of %d scope sections (a damaged file?)", file, cur + 1,
               declared);
        return -1;
    }
    for (int k = 0; data && k < h->n_scope; k++)
        if (!h->scope[k].col) {
            rep_seterr(err, errlen, "%s: scope '%s' has no data", file, h->scope[k].path);
            return -1;
        }
    return 0;
}

static int by_label(const void *a, const void *b)
{
    return strverscmp(((const HeldSet *)a)->label, ((const HeldSet *)b)->label);
}

/* The label a file name stands for: %XX decoded, ".hold" taken off. */
static char *label_of_file(const char *name)
{
    size_t n = strlen(name);
    char *out = malloc(n + 1), *o = out;
    if (!out)
        return NULL;
    if (n > 5 && strcmp(name + n - 5, ".hold") == 0)
        n -= 5;
    for (size_t i = 0; i < n; i++) {
        unsigned hex;
        if (name[i] == '%' && i + 2 < n + 1 && sscanf(name + i + 1, "%2x", &hex) == 1) {
            *o++ = (char)hex;
            i += 2;
        } else {
            *o++ = name[i];
        }
    }
    *o = 0;
    return out;
}

/* Is h in the file its label names? */
static int canonical(const char *dir, const HeldSet *h)
{
    char *p = hold_path(dir, h->label);
    int yes = p && strcmp(p, h->file) == 0;
    free(p);
    return yes;
}

/* Of sets with equal labels (adjacent after sorting) keep the one in the
 * file its label names, or the first; warn about the others. */
static int drop_duplicates(const char *dir, HeldSet *hs, int cnt, DiagList *d)
{
    int w = 0;
    for (int i = 0; i < cnt;) {
        int j = i + 1;
        while (j < cnt && strcmp(hs[j].label, hs[i].label) == 0)
            j++;
        int keep = i;
        for (int k = i; k < j; k++)
            if (canonical(dir, &hs[k]))
                keep = k;
        for (int k = i; k < j; k++) {
            if (k == keep)
                continue;
            diag_warn(d, hs[k].file, 0, 0, "held set '%s' is also in '%s'; this copy is left "
                      "out", hs[k].label, hs[keep].file);
            diag_hint(d, "remove one of the two files");
            held_free1(&hs[k]);
        }
        hs[w++] = hs[keep];
        i = j;
    }
    return w;
}

int holds_load(const char *dir, int data, const char *skip, HeldSet **sets, int *n,
               DiagList *d)
{
    *sets = NULL;
    *n = 0;
    size_t dl = strlen(dir) + 8;
    char *hdir = malloc(dl);
    if (!hdir)
        return -1;
    snprintf(hdir, dl, "%s/holds", dir);
    DIR *dp = opendir(hdir);
    if (!dp) {
        int e = errno;
        free(hdir);
        if (e == ENOENT)
            return 0;
        diag_err(d, dir, 0, 0, "cannot read the held sets in '%s/holds': %s", dir, strerror(e));
        return -1;
    }
    HeldSet *hs = NULL;
    int cnt = 0, cap = 0, rc = 0;
    struct dirent *de;
    while ((de = readdir(dp)) != NULL) {
        size_t nl = strlen(de->d_name);
        if (de->d_name[0] == '.' || nl <= 5 || strcmp(de->d_name + nl - 5, ".hold") != 0)
            continue;
        size_t pl = strlen(hdir) + nl + 2;
        char *path = malloc(pl), *named = label_of_file(de->d_name);
        HeldSet *h2 = cnt < cap ? hs : realloc(hs, (size_t)(cap = cap ? 2 * cap : 8) * sizeof *h2);
        if (!path || !named || !h2) {
            free(path);
            free(named);
            diag_err(d, dir, 0, 0, "out of memory reading the held sets");
            rc = -1;
            break;
        }
        hs = h2;
        snprintf(path, pl, "%s/%s", hdir, de->d_name);
        size_t len = 0;
        char err[512];
        char *text = rep_read_file(path, &len, err, sizeof err);
        HeldSet h;
        memset(&h, 0, sizeof h);
        if (!text || parse_held(path, text, len, data != HOLDS_HEAD, &h, err, sizeof err) != 0) {
            rep_report(d, 1, err);
            diag_hint(d, "the set is left out; `flange holds %s --drop '%s'` removes it", dir,
                      named);
            held_free1(&h);
        } else if (skip && strcmp(h.label, skip) == 0) {
            held_free1(&h);
        } else {
            for (int k = 0; data == HOLDS_CHECK && k < h.n_scope; k++) {
                ScopeRec *r = &h.scope[k];          /* checked: only the counts stay */
                size_t rows = r->n;
                char *p = r->path;
                r->path = NULL;
                trace_free(r);
                r->path = p;
                r->n = rows;
            }
            hs[cnt++] = h;
        }
        free(text);
        free(path);
        free(named);
    }
    closedir(dp);
    free(hdir);
    if (cnt > 1) {
        qsort(hs, (size_t)cnt, sizeof *hs, by_label);
        cnt = drop_duplicates(dir, hs, cnt, d);
    }
    if (rc != 0) {
        holds_free(hs, cnt);
        return -1;
    }
    *sets = hs;
    *n = cnt;
    return 0;
}

/* Does the held file at path hold `label` (by its head)?  A file that
 * cannot be read counts by its name alone. */
static int holds_label(const char *path, const char *name, const char *label)
{
    size_t len;
    char *text = rep_read_file(path, &len, NULL, 0);
    HeldSet h;
    memset(&h, 0, sizeof h);
    int yes;
    if (text && parse_held(path, text, len, 0, &h, NULL, 0) == 0) {
        yes = strcmp(h.label, label) == 0;
    } else {
        char *named = label_of_file(name);
        yes = named && strcmp(named, label) == 0;
        free(named);
    }
    held_free1(&h);
    free(text);
    return yes;
}

int holds_drop(const char *dir, const char *label, char *err, size_t errlen)
{
    size_t n = strlen(dir) + 8;
    char *hd = malloc(n);
    if (!hd) {
        rep_seterr(err, errlen, "%s: out of memory", dir);
        return -1;
    }
    snprintf(hd, n, "%s/holds", dir);
    DIR *dp = opendir(hd);
    int removed = 0, rc = 0;
    struct dirent *de;
    /* every file of that label: the one its name says, and copies */
    while (dp && (de = readdir(dp)) != NULL) {
        size_t nl = strlen(de->d_name);
        if (de->d_name[0] == '.' || nl <= 5 || strcmp(de->d_name + nl - 5, ".hold") != 0)
            continue;
        size_t pl = n + nl + 2;
        char *path = malloc(pl);
        if (!path)
            break;
        snprintf(path, pl, "%s/%s", hd, de->d_name);
        if (holds_label(path, de->d_name, label)) {
            if (unlink(path) == 0) {
                removed++;
            } else {
                rep_seterr(err, errlen, "%s: cannot remove: %s", path, strerror(errno));
                rc = -1;
            }
        }
        free(path);
    }
    if (dp)
        closedir(dp);
    if (removed)
        rmdir(hd);                           /* only when it is now empty */
    free(hd);
    if (rc == 0 && removed == 0) {
        rep_seterr(err, errlen, "%s: no held set '%s'", dir, label);
        rc = -1;
    }
    return rc;
}

int holds_clear(const char *dir, int *count, char *err, size_t errlen)
{
    if (count)
        *count = 0;
    size_t n = strlen(dir) + 8;
    char *hd = malloc(n);
    if (!hd)
        return -1;
    snprintf(hd, n, "%s/holds", dir);
    DIR *dp = opendir(hd);
    if (!dp) {
        int e = errno;
        free(hd);
        if (e == ENOENT)
            return 0;
        rep_seterr(err, errlen, "%s/holds: %s", dir, strerror(e));
        return -1;
    }
    int rc = 0;
    struct dirent *de;
    while ((de = readdir(dp)) != NULL) {
        size_t nl = strlen(de->d_name);
        if (nl <= 5 || strcmp(de->d_name + nl - 5, ".hold") != 0)
            continue;
        size_t pl = strlen(hd) + nl + 2;
        char *path = malloc(pl);
        if (!path) {
            rc = -1;
            break;
        }
        snprintf(path, pl, "%s/%s", hd, de->d_name);
        if (unlink(path) != 0) {
            rep_seterr(err, errlen, "%s: cannot remove: %s", path, strerror(errno));
            rc = -1;
        } else if (count) {
            (*count)++;
        }
        free(path);
    }
    closedir(dp);
    rmdir(hd);
    free(hd);
    return rc;
}

/*---- Matching ----*/

const ScopeRec *holds_scope(const HeldSet *h, const char *path)
{
    for (int k = 0; k < h->n_scope; k++)
        if (h->scope[k].path && strcmp(h->scope[k].path, path) == 0)
            return &h->scope[k];
    return NULL;
}

int holds_plot(const ScopeRec *s, const char *label)
{
    for (int p = 0; p < s->n_plots; p++)
        if (strcmp(s->plot[p].label, label) == 0)
            return p;
    return -1;
}

int holds_report_stale(const HeldSet *sets, int n, const ScopeRec *cur, int n_cur, DiagList *d)
{
    int warned = 0;
    for (int k = 0; k < n; k++) {
        const HeldSet *h = &sets[k];
        for (int j = 0; j < h->n_scope; j++) {
            const ScopeRec *hs = &h->scope[j];
            const ScopeRec *c = NULL;
            for (int i = 0; i < n_cur && !c; i++)
                if (strcmp(cur[i].path, hs->path) == 0)
                    c = &cur[i];
            if (!c) {
                diag_warn(d, h->file, 0, 0, "held set '%s': scope '%s' is not in this run; "
                          "its held traces are not drawn", h->label, hs->path);
                warned++;
                continue;
            }
            for (int p = 0; p < hs->n_plots; p++) {
                if (holds_plot(c, hs->plot[p].label) >= 0)
                    continue;
                diag_warn(d, h->file, 0, 0, "held set '%s': scope '%s' has no plot '%s' any "
                          "more; its held traces are not drawn", h->label, hs->path,
                          hs->plot[p].label);
                const char **lab = malloc((size_t)(c->n_plots + 1) * sizeof *lab);
                for (int q = 0; lab && q < c->n_plots; q++)
                    lab[q] = c->plot[q].label;
                const char *near = lab ? diag_nearest(hs->plot[p].label, lab, c->n_plots) : NULL;
                if (near)
                    diag_hint(d, "renamed to '%s'? hold the run again to compare", near);
                free(lab);
                warned++;
            }
        }
    }
    return warned;
}

/*---- flange holds ----*/

static const char holds_usage[] =
    "usage: flange holds DIR [-q] [--drop LABEL | --clear]\n"
    "  lists the held sets of output folder DIR (label, creation time, scopes and\n"
    "  their sample counts), each read whole and checked: a damaged set (cut short,\n"
    "  altered) or a second copy of a label is reported and left out, and the exit\n"
    "  code is then 1.  --drop removes every file of that label, --clear removes all.\n"
    "  -q, --quiet   no warnings or hints (the exit code still tells)\n";

static int holds_change(const char *dir, const char *drop, int clear, DiagList *dl);

int cmd_holds(int argc, char **argv)
{
    const char *dir = NULL, *drop = NULL;
    int clear = 0, quiet = 0;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            fputs(holds_usage, stdout);
            return 0;
        } else if (strcmp(argv[i], "--drop") == 0) {
            if (i + 1 >= argc) {
                fprintf(stderr, "flange holds: error: --drop needs a LABEL\n%s", holds_usage);
                return 2;
            }
            drop = argv[++i];
        } else if (strcmp(argv[i], "--clear") == 0) {
            clear = 1;
        } else if (strcmp(argv[i], "-q") == 0 || strcmp(argv[i], "--quiet") == 0) {
            quiet = 1;
        } else if (argv[i][0] == '-' && argv[i][1]) {
            fprintf(stderr, "flange holds: error: unknown option '%s'\n%s", argv[i], holds_usage);
            return 2;
        } else if (!dir) {
            dir = argv[i];
        } else {
            fprintf(stderr, "flange holds: error: unexpected argument '%s'\n%s", argv[i],
                    holds_usage);
            return 2;
        }
    }
    if (!dir || (drop && clear)) {
        fprintf(stderr, "flange holds: error: %s\n%s",
                dir ? "--drop and --clear exclude each other" : "missing DIR", holds_usage);
        return 2;
    }
    struct stat st;
    int st_rc = stat(dir, &st);
    if (st_rc != 0 || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: error: not an output folder: %s\n", dir,
                st_rc != 0 ? strerror(errno) : "not a directory");
        return 1;
    }
    DiagList d = { .quiet_warn = quiet };
    char err[512];
    /* a change waits for a run writing into DIR, and the run for it */
    int lock = drop || clear ? fs_lock_dir(dir, quiet, err, sizeof err) : -2;
    if (lock == -1) {
        rep_report(&d, 0, err);
        return 1;
    }
    int rc = holds_change(dir, drop, clear, &d);
    if (lock >= 0)
        close(lock);
    return rc;
}

/* The listing, --drop or --clear of cmd_holds; its exit code. */
static int holds_change(const char *dir, const char *drop, int clear, DiagList *dl)
{
    DiagList d = *dl;
    char err[512];
    if (clear) {
        int n = 0;
        if (holds_clear(dir, &n, err, sizeof err) != 0) {
            rep_report(&d, 0, err);
            return 1;
        }
        printf("%s: removed %d held set%s\n", dir, n, n == 1 ? "" : "s");
        return 0;
    }
    if (drop) {
        if (holds_drop(dir, drop, err, sizeof err) == 0) {
            printf("%s: removed held set '%s'\n", dir, drop);
            return 0;
        }
        rep_report(&d, 0, err);
        HeldSet *hs;
        int n;
        DiagList dq = { .quiet_warn = 1 };       /* only the labels, for the hint */
        if (holds_load(dir, HOLDS_HEAD, NULL, &hs, &n, &dq) == 0) {
            const char **lab = malloc((size_t)(n + 1) * sizeof *lab);
            for (int k = 0; lab && k < n; k++)
                lab[k] = hs[k].label;
            const char *near = lab ? diag_nearest(drop, lab, n) : NULL;
            if (near)
                diag_hint(&d, "did you mean '%s'?", near);
            else if (n == 0)
                diag_hint(&d, "%s has no held sets", dir);
            else
                diag_hint(&d, "`flange holds %s` lists them", dir);
            free(lab);
            holds_free(hs, n);
        }
        return 1;
    }
    HeldSet *hs;
    int n;
    if (holds_load(dir, HOLDS_CHECK, NULL, &hs, &n, &d) != 0)
        return 1;
    if (n == 0)
        printf("%s: no held sets\n", dir);
    for (int k = 0; k < n; k++) {
        printf("%s   (created %s, %d scope%s)\n", hs[k].label, hs[k].created, hs[k].n_scope,
               hs[k].n_scope == 1 ? "" : "s");
        for (int j = 0; j < hs[k].n_scope; j++)
            printf("    %-40s %10zu samples\n", hs[k].scope[j].path, hs[k].scope[j].n);
    }
    holds_free(hs, n);
    return d.n_warn ? 1 : 0;
}
