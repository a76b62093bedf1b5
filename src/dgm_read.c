/* dgm_read.c: reads diagram files (format v1, docs/diagram-format.md) into a
 * Diagram, checking syntax (jansson) and structure: keys, JSON types, names,
 * block types and parameter names (the registry), references from signals and
 * nodes to blocks, subsystem files and their cycles.  Values are not evaluated
 * (compile.c does that); ports are not checked (they need compiled ports).
 * Also the position pass (dgm_tok_*) that dgm_edit.c uses for its edits.
 * SPDX-License-Identifier: MIT */
#include "dgm.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "diag.h"
#include "registry.h"

/*---- positions: a second pass over the text ----*/

typedef struct Scan {
    const char *s;
    size_t len, pos;
    int line, col;      /* of s[pos] */
} Scan;

static void sc_adv(Scan *sc)
{
    unsigned char ch = (unsigned char)sc->s[sc->pos++];
    if (ch == '\n') {
        sc->line++;
        sc->col = 1;
    } else if ((ch & 0xC0) != 0x80) {   /* UTF-8 continuation bytes add no column */
        sc->col++;
    }
}

static int sc_peek(const Scan *sc)
{
    return sc->pos < sc->len ? (unsigned char)sc->s[sc->pos] : -1;
}

static void sc_ws(Scan *sc)
{
    for (int ch; (ch = sc_peek(sc)) == ' ' || ch == '\t' || ch == '\n' || ch == '\r';)
        sc_adv(sc);
}

static void put_utf8(char **o, unsigned cp)
{
    unsigned char *p = (unsigned char *)*o;
    if (cp < 0x80) {
        *p++ = (unsigned char)cp;
    } else if (cp < 0x800) {
        *p++ = (unsigned char)(0xC0 | cp >> 6);
        *p++ = (unsigned char)(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
        *p++ = (unsigned char)(0xE0 | cp >> 12);
        *p++ = (unsigned char)(0x80 | ((cp >> 6) & 0x3F));
        *p++ = (unsigned char)(0x80 | (cp & 0x3F));
    } else {
        *p++ = (unsigned char)(0xF0 | cp >> 18);
        *p++ = (unsigned char)(0x80 | ((cp >> 12) & 0x3F));
        *p++ = (unsigned char)(0x80 | ((cp >> 6) & 0x3F));
        *p++ = (unsigned char)(0x80 | (cp & 0x3F));
    }
    *o = (char *)p;
}

static unsigned hex4(const char *s)
{
    unsigned v = 0;
    for (int k = 0; k < 4; k++) {
        int ch = s[k];
        v = v * 16 + (unsigned)(ch <= '9' ? ch - '0' : (ch | 0x20) - 'a' + 10);
    }
    return v;
}

/* The contents of a JSON string s[0, n) (without the quotes), unescaped.
 * jansson has validated the escapes. */
static char *unescape(const char *s, size_t n)
{
    char *out = malloc(n + 1), *o = out;
    for (size_t i = 0; i < n; i++) {
        if (s[i] != '\\') {
            *o++ = s[i];
            continue;
        }
        char e = s[++i];
        switch (e) {
        case 'b': *o++ = '\b'; break;
        case 'f': *o++ = '\f'; break;
        case 'n': *o++ = '\n'; break;
        case 'r': *o++ = '\r'; break;
        case 't': *o++ = '\t'; break;
        case 'u': {
            unsigned cp = i + 4 < n ? hex4(s + i + 1) : 0xFFFD;
            i += 4;
            if (cp >= 0xD800 && cp < 0xDC00 && i + 6 < n && s[i + 1] == '\\' && s[i + 2] == 'u') {
                unsigned lo = hex4(s + i + 3);
                cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
                i += 6;
            }
            put_utf8(&o, cp);
            break;
        }
        default: *o++ = e; break;    /* \" \\ \/ */
        }
    }
    *o = 0;
    return out;
}

static void tok_clear(DgTok *t)
{
    for (int k = 0; k < t->n; k++) {
        tok_clear(&t->item[k]);
        if (t->mem)
            free(t->mem[k].key);
    }
    free(t->item);
    free(t->mem);
}

/* One value at sc->pos into t; 0 or -1 if the text is not JSON. */
static int tok_value(Scan *sc, DgTok *t, int depth)
{
    memset(t, 0, sizeof *t);
    t->start = sc->pos;
    t->loc = (DgLoc){ sc->line, sc->col };
    int ch = sc_peek(sc), cap = 0;
    if (depth > 4096)
        return -1;
    if (ch == '{' || ch == '[') {
        int obj = ch == '{', close = obj ? '}' : ']';
        t->kind = (char)ch;
        sc_adv(sc);
        sc_ws(sc);
        if (sc_peek(sc) == close) {
            sc_adv(sc);
            t->end = sc->pos;
            return 0;
        }
        for (;;) {
            if (t->n == cap) {
                cap = cap ? 2 * cap : 8;
                t->item = realloc(t->item, (size_t)cap * sizeof *t->item);
                if (obj)
                    t->mem = realloc(t->mem, (size_t)cap * sizeof *t->mem);
            }
            if (obj) {
                DgMember *m = &t->mem[t->n];
                if (sc_peek(sc) != '"')
                    return -1;
                m->key_start = sc->pos;
                m->key_loc = (DgLoc){ sc->line, sc->col };
                DgTok key;
                if (tok_value(sc, &key, depth + 1) < 0)
                    return -1;
                m->key = unescape(sc->s + key.start + 1, key.end - key.start - 2);
                sc_ws(sc);
                if (sc_peek(sc) != ':') {
                    free(m->key);
                    return -1;
                }
                sc_adv(sc);
                sc_ws(sc);
            }
            if (tok_value(sc, &t->item[t->n], depth + 1) < 0) {
                if (obj)
                    free(t->mem[t->n].key);
                return -1;
            }
            t->n++;
            sc_ws(sc);
            ch = sc_peek(sc);
            if (ch == ',') {
                sc_adv(sc);
                sc_ws(sc);
            } else if (ch == close) {
                sc_adv(sc);
                break;
            } else {
                return -1;
            }
        }
    } else if (ch == '"') {
        t->kind = '"';
        sc_adv(sc);
        while ((ch = sc_peek(sc)) != '"') {
            if (ch < 0)
                return -1;
            if (ch == '\\')
                sc_adv(sc);
            if (sc->pos < sc->len)
                sc_adv(sc);
        }
        sc_adv(sc);
    } else if (ch == '-' || (ch >= '0' && ch <= '9')) {
        t->kind = '0';
        while ((ch = sc_peek(sc)) >= 0 && strchr("0123456789+-.eE", ch))
            sc_adv(sc);
    } else if (ch >= 'a' && ch <= 'z') {
        t->kind = 'l';
        while ((ch = sc_peek(sc)) >= 'a' && ch <= 'z')
            sc_adv(sc);
    } else {
        return -1;
    }
    t->end = sc->pos;
    return 0;
}

DgTok *dgm_tok_parse(const char *text, size_t len)
{
    Scan sc = { text, len, 0, 1, 1 };
    DgTok *t = calloc(1, sizeof *t);
    sc_ws(&sc);
    if (tok_value(&sc, t, 0) < 0) {
        tok_clear(t);
        free(t);
        return NULL;
    }
    return t;
}

void dgm_tok_free(DgTok *t)
{
    if (!t)
        return;
    tok_clear(t);
    free(t);
}

const DgTok *dgm_tok_get(const DgTok *t, const char *key, int *k)
{
    if (!t || t->kind != '{')
        return NULL;
    for (int i = 0; i < t->n; i++)
        if (strcmp(t->mem[i].key, key) == 0) {
            if (k)
                *k = i;
            return &t->item[i];
        }
    return NULL;
}

/* Line and column of byte offset off, counted as the scanner does. */
static DgLoc loc_of(const char *text, size_t len, size_t off)
{
    Scan sc = { text, len, 0, 1, 1 };
    while (sc.pos < off && sc.pos < len)
        sc_adv(&sc);
    return (DgLoc){ sc.line, sc.col };
}

/*---- reading context ----*/

typedef struct Chain {          /* subsystem files being read, for the cycle check */
    const char *file;
    dev_t dev;
    ino_t ino;
    int has_id;
    const struct Chain *up;
} Chain;

typedef struct Rd {             /* one dgm_read call */
    DiagList *d;
    int n_err;
    struct FileId { dev_t dev; ino_t ino; } *failed;   /* files read with errors */
    int n_failed;
} Rd;

typedef struct Ctx {            /* one diagram body: a file, or an inline subsystem */
    Rd *rd;
    Diagram *g;
    const char *prefix;         /* block path of an inline subsystem, "Sub/", or "" */
    const Chain *chain;
} Ctx;

static void verr(Rd *rd, const char *file, DgLoc at, const char *fmt, va_list ap)
{
    char msg[2048];
    vsnprintf(msg, sizeof msg, fmt, ap);
    diag_err(rd->d, file, at.line, at.col, "%s", msg);
    rd->n_err++;
}

static void err(const Ctx *c, DgLoc at, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void err(const Ctx *c, DgLoc at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    verr(c->rd, c->g->file, at, fmt, ap);
    va_end(ap);
}

static void hint(const Ctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void hint(const Ctx *c, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    diag_hint(c->rd->d, "%s", msg);
}

static const char *jtype(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT: return "object";
    case JSON_ARRAY: return "array";
    case JSON_STRING: return "string";
    case JSON_INTEGER:
    case JSON_REAL: return "number";
    case JSON_TRUE:
    case JSON_FALSE: return "boolean";
    default: return "null";
    }
}

/* A growing text, for lists in hints and the cycle chain. */
typedef struct Buf { char *s; size_t n, cap; } Buf;

static void buf_add(Buf *b, const char *s)
{
    size_t k = strlen(s);
    if (b->n + k + 1 > b->cap) {
        b->cap = 2 * (b->n + k + 1);
        b->s = realloc(b->s, b->cap);
    }
    memcpy(b->s + b->n, s, k + 1);
    b->n += k;
}

static const char *buf_str(Buf *b)
{
    if (!b->s)
        buf_add(b, "");
    return b->s;
}

/* "unknown key 'x' (did you mean 'y'?)" and, without a suggestion, the list. */
static void unknown_key(const Ctx *c, DgLoc at, const char *where, const char *what,
                        const char *key, const char *const *valid, int n)
{
    const char *near = diag_nearest(key, valid, n);
    if (near) {
        err(c, at, "%sunknown %s '%s' (did you mean '%s'?)", where, what, key, near);
        return;
    }
    err(c, at, "%sunknown %s '%s'", where, what, key);
    Buf b = { 0 };
    for (int k = 0; k < n; k++) {
        buf_add(&b, k ? ", " : "");
        buf_add(&b, valid[k]);
    }
    hint(c, "valid keys here: %s", buf_str(&b));
    free(b.s);
}

/* Check that every key of object t is in valid[]. */
static void check_keys(const Ctx *c, const DgTok *t, const char *where,
                       const char *const *valid, int n)
{
    for (int i = 0; i < t->n; i++) {
        int ok = 0;
        for (int k = 0; k < n && !ok; k++)
            ok = strcmp(t->mem[i].key, valid[k]) == 0;
        if (!ok)
            unknown_key(c, t->mem[i].key_loc, where, "key", t->mem[i].key, valid, n);
    }
}

static int is_ident(const char *s)
{
    if (!((*s >= 'A' && *s <= 'Z') || (*s >= 'a' && *s <= 'z')))
        return 0;
    for (s++; *s; s++)
        if (!((*s >= 'A' && *s <= 'Z') || (*s >= 'a' && *s <= 'z') ||
              (*s >= '0' && *s <= '9') || *s == '_'))
            return 0;
    return 1;
}

/*---- files and paths ----*/

/* Whole file into *text (NUL-terminated); 0 or an errno value. */
static int load_text(const char *path, char **text, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return errno;
    /* a diagram or script is text of human size: stop at 64 MiB (a path to
     * a device such as /dev/zero would otherwise be read for ever) */
    enum { MAX_TEXT = 64 << 20 };
    size_t n = 0, cap = 4096;
    char *s = malloc(cap);
    int e = s ? 0 : ENOMEM;
    for (size_t k; !e && (k = fread(s + n, 1, cap - n - 1, f)) > 0;) {
        n += k;
        if (n >= MAX_TEXT)
            e = EFBIG;
        else if (cap - n - 1 == 0) {
            char *t = realloc(s, cap *= 2);
            if (t)
                s = t;
            else
                e = ENOMEM;
        }
    }
    if (!e && ferror(f))
        e = errno ? errno : EIO;
    fclose(f);
    if (e) {
        free(s);
        return e;
    }
    s[n] = 0;
    *text = s;
    *len = n;
    return 0;
}

/* rel resolved against the directory of base (a file path). */
char *dgm_path_rel(const char *base, const char *rel)
{
    const char *slash = strrchr(base, '/');
    if (rel[0] == '/' || !slash)
        return strdup(rel);
    size_t nd = (size_t)(slash - base);
    char *p = malloc(nd + strlen(rel) + 2);
    memcpy(p, base, nd);
    p[nd] = '/';
    strcpy(p + nd + 1, rel);
    return p;
}

static char *file_stem(const char *path)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    const char *dot = strrchr(b, '.');
    size_t n = dot && dot != b ? (size_t)(dot - b) : strlen(b);
    return strndup(b, n);
}

/*---- syntax errors (jansson's, with a start position and plainer words) ----*/

static void syntax_error(Rd *rd, const char *file, const char *text, size_t len,
                         const json_error_t *e)
{
    char tok[200] = "", what[200] = "";
    const char *near = strstr(e->text, " near ");
    size_t off = (size_t)e->position <= len ? (size_t)e->position : len;
    if (near) {
        snprintf(what, sizeof what, "%.*s", (int)(near - e->text), e->text);
        const char *q = near + 6;
        if (*q == '\'') {
            snprintf(tok, sizeof tok, "%s", q + 1);
            size_t k = strlen(tok);
            if (k && tok[k - 1] == '\'')
                tok[--k] = 0;
            if (strncmp(what, "unable to decode", 16) != 0 && k <= off)
                off -= k;                       /* jansson points past the token */
        }
    } else {
        snprintf(what, sizeof what, "%s", e->text);
        if (strstr(what, "integer"))           /* "too big integer": back over it */
            while (off > 0 && strchr("0123456789-", text[off - 1]))
                off--;
    }
    DgLoc at = loc_of(text, len, off);
    int eof = near && strcmp(near + 6, "end of file") == 0;
    char msg[600];
    if (strcmp(what, "duplicate object key") == 0)
        snprintf(msg, sizeof msg, "duplicate key %s in this object", tok);
    else if (eof)
        snprintf(msg, sizeof msg, "unexpected end of file (%s)", what);
    else if (tok[0] == '/')
        snprintf(msg, sizeof msg, "comments are not allowed in JSON");
    else if (strcmp(what, "unexpected token") == 0 && tok[0] == ']')
        snprintf(msg, sizeof msg, "trailing comma before ']' (JSON allows none)");
    else if (strcmp(what, "'}' expected") == 0)
        snprintf(msg, sizeof msg, "expected ',' or '}' after an object member, found %s", tok);
    else if (strcmp(what, "']' expected") == 0)
        snprintf(msg, sizeof msg, "expected ',' or ']' after an array item, found %s", tok);
    else if (strcmp(what, "string or '}' expected") == 0 && tok[0] == '}')
        snprintf(msg, sizeof msg, "trailing comma before '}' (JSON allows none)");
    else if (strcmp(what, "string or '}' expected") == 0)
        snprintf(msg, sizeof msg, "expected a key in double quotes or '}', found %s", tok);
    else if (strcmp(what, "':' expected") == 0)
        snprintf(msg, sizeof msg, "expected ':' after the key, found %s", tok);
    else if (strcmp(what, "'[' or '{' expected") == 0)
        snprintf(msg, sizeof msg, "a diagram file is a JSON object '{...}', found %s", tok);
    else if (strcmp(what, "end of file expected") == 0)
        snprintf(msg, sizeof msg, "text after the end of the top-level object: %s", tok);
    else if (strcmp(what, "unexpected newline") == 0)
        snprintf(msg, sizeof msg, "unterminated string %s (write a line break in a string as \\n)", tok);
    else if (strcmp(what, "invalid token") == 0 && tok[0] == '\'')
        snprintf(msg, sizeof msg, "strings must be in double quotes, found %s", tok);
    else if (strcmp(what, "invalid token") == 0 && tok[0] == ']')
        snprintf(msg, sizeof msg, "trailing comma before ']' (JSON allows none)");
    else if (strcmp(what, "invalid token") == 0 && tok[0] == '0')
        snprintf(msg, sizeof msg, "invalid number %s (no leading zeros in JSON)", tok);
    else if (strcmp(what, "invalid token") == 0)
        snprintf(msg, sizeof msg, "invalid token %s (expected a value: string, number, "
                 "true, false, null, array or object)", tok);
    else if (strcmp(what, "real number overflow") == 0)
        snprintf(msg, sizeof msg, "number %s is too large", tok);
    else if (strncmp(what, "unable to decode byte", 21) == 0)
        snprintf(msg, sizeof msg, "invalid UTF-8 (byte%s): the file must be UTF-8", what + 21);
    else if (near && tok[0])
        snprintf(msg, sizeof msg, "%s at %s", what, tok);
    else
        snprintf(msg, sizeof msg, "%s", what);
    diag_err(rd->d, file, at.line, at.col, "%s", msg);
    rd->n_err++;
}

/*---- values ----*/

/* number | string | array: variables, mask defaults and values */
static int value_ok(const Ctx *c, const json_t *v, DgLoc at, const char *where, const char *name)
{
    if (json_is_number(v) || json_is_array(v))
        return 1;
    if (json_is_string(v)) {
        if (json_string_length(v) > 0)
            return 1;
        err(c, at, "%s'%s' is an empty string", where, name);
        return 0;
    }
    err(c, at, "%s'%s' must be a number, an expression string or an array, got %s",
        where, name, jtype(v));
    return 0;
}

/* "variables" and "mask": { NAME: value } */
static void read_vars(const Ctx *c, const char *key, json_t *v, const DgTok *t,
                      DgParam **out, int *n_out)
{
    char where[64];
    snprintf(where, sizeof where, "%s: ", key);
    if (!json_is_object(v)) {
        err(c, t->loc, "'%s' must be an object { \"NAME\": value, ... }, got %s", key, jtype(v));
        return;
    }
    *out = calloc((size_t)t->n + 1, sizeof **out);
    for (int k = 0; k < t->n; k++) {
        const char *name = t->mem[k].key;
        json_t *val = json_object_get(v, name);
        if (!is_ident(name)) {
            err(c, t->mem[k].key_loc, "%s'%s' is not a valid name (a letter, then letters, "
                "digits or '_')", where, name);
            continue;
        }
        if (!value_ok(c, val, t->item[k].loc, where, name))
            continue;
        DgParam *p = &(*out)[(*n_out)++];
        p->name = strdup(name);
        p->value = val;
        p->loc = t->item[k].loc;
    }
}

/* A string ending in ".m" that is not a statement names a script file. */
static int is_script_file(const char *s)
{
    size_t n = strlen(s);
    return n > 2 && strcmp(s + n - 2, ".m") == 0 && !strpbrk(s, "=;\n");
}

static void read_init(const Ctx *c, json_t *v, const DgTok *t)
{
    Diagram *g = c->g;
    g->init_loc = t->loc;
    if (json_is_string(v)) {
        const char *s = json_string_value(v);
        if (!is_script_file(s)) {
            g->init_text = strdup(s);
            return;
        }
        char *path = dgm_path_rel(g->file, s), *text = NULL;
        size_t len;
        int e = load_text(path, &text, &len);
        if (e) {
            err(c, t->loc, "init: cannot read init script '%s': %s", path, strerror(e));
            free(path);
            return;
        }
        if (strlen(text) != len)
            err(c, t->loc, "init: init script '%s' contains a NUL byte", path);
        g->init_file = path;
        g->init_text = text;
    } else if (json_is_array(v)) {
        Buf b = { 0 };
        for (int k = 0; k < t->n; k++) {
            json_t *line = json_array_get(v, (size_t)k);
            if (!json_is_string(line)) {
                err(c, t->item[k].loc, "init[%d] must be a string (one line of the script), got %s",
                    k, jtype(line));
                continue;
            }
            buf_add(&b, json_string_value(line));
            buf_add(&b, "\n");
        }
        g->init_text = strdup(buf_str(&b));
        free(b.s);
    } else {
        err(c, t->loc, "'init' must be a script file name (\"model_init.m\"), script text or "
            "an array of lines, got %s", jtype(v));
    }
}

static void read_sim(const Ctx *c, json_t *v, const DgTok *t)
{
    static const char *const keys[] = { "start", "stop", "solver", "reltol", "abstol",
                                        "max_step", "init_step" };
    DgSim *s = &c->g->sim;
    if (!json_is_object(v)) {
        err(c, t->loc, "'simulation' must be an object, got %s", jtype(v));
        return;
    }
    check_keys(c, t, "simulation: ", keys, COUNT(keys));
    double *num[] = { &s->start, &s->stop, NULL, &s->reltol, &s->abstol, &s->max_step,
                      &s->init_step };
    for (int k = 0; k < COUNT(keys); k++) {
        const DgTok *vt = dgm_tok_get(t, keys[k], NULL);
        json_t *x = json_object_get(v, keys[k]);
        if (!vt || !x)
            continue;
        if (!num[k]) {
            s->loc_solver = vt->loc;
            if (!json_is_string(x)) {
                err(c, vt->loc, "simulation: 'solver' must be a string (\"auto\", \"dopri\" or \"bdf\"), got %s",
                    jtype(x));
                continue;
            }
            const char *sv = json_string_value(x);
            if (strcmp(sv, "auto") != 0 && strcmp(sv, "dopri") != 0 && strcmp(sv, "bdf") != 0) {
                static const char *const solvers[] = { "auto", "dopri", "bdf" };
                const char *near = diag_nearest(sv, solvers, 3);
                err(c, vt->loc, "simulation: unknown solver '%s'%s%s%s", sv,
                    DIAG_DYM(near));
                hint(c, "solvers: \"auto\" (the default: Dormand-Prince 5(4), BDF where the model is "
                     "stiff), \"dopri\" and \"bdf\"");
                continue;
            }
            s->solver = strdup(sv);
            continue;
        }
        if (!json_is_number(x)) {
            err(c, vt->loc, "simulation: '%s' must be a number, got %s", keys[k], jtype(x));
            continue;
        }
        double val = json_number_value(x);
        if (k >= 3 && !(val > 0)) {
            err(c, vt->loc, "simulation: '%s' must be > 0, got %g", keys[k], val);
            continue;
        }
        *num[k] = val;
    }
    const DgTok *st = dgm_tok_get(t, "stop", NULL);
    double start = isnan(s->start) ? 0 : s->start;
    if (st && !isnan(s->stop) && !(s->stop > start))
        err(c, st->loc, "simulation: 'stop' (%g) must be greater than 'start' (%g)", s->stop, start);
}

/*---- blocks ----*/

static void read_diagram_body(const Ctx *c, json_t *obj, const DgTok *t);
static Diagram *read_file(Rd *rd, const char *path, char *text, size_t len,
                          Diagram *parent, const Chain *up);

static const ParamSpec *find_spec(const BlockType *bt, const char *name)
{
    for (int k = 0; k < bt->n_params; k++)
        if (strcmp(bt->params[k].name, name) == 0)
            return &bt->params[k];
    return NULL;
}

static int is_string_array(const json_t *v)
{
    size_t i;
    json_t *x;
    json_array_foreach(v, i, x)
        if (!json_is_string(x))
            return 0;
    return 1;
}

/* The JSON type a parameter's kind allows; the value itself is compile.c's. */
static int check_param(const Ctx *c, const char *who, const ParamSpec *ps,
                       json_t *v, const DgTok *t)
{
    const char *pn = ps->name;
    if (json_is_null(v) && ps->deflt) {
        err(c, t->loc, "%s: parameter '%s': null is not a value; leave '%s' out to use "
            "its default (%s)", who, pn, pn, ps->deflt);
        return 0;
    }
    if (json_is_null(v)) {
        err(c, t->loc, "%s: parameter '%s': null is not a value, and '%s' has no default",
            who, pn, pn);
        return 0;
    }
    switch (ps->kind) {
    case PK_EXPR:
        if (json_is_string(v) && json_string_length(v) == 0) {
            err(c, t->loc, "%s: parameter '%s': empty expression", who, pn);
            return 0;
        }
        if (json_is_number(v) || json_is_string(v) || json_is_array(v))
            return 1;
        err(c, t->loc, "%s: parameter '%s': must be a number, an expression string or an "
            "array, got %s", who, pn, jtype(v));
        return 0;
    case PK_BOOL:
        if (json_is_boolean(v) || json_is_number(v) ||
            (json_is_string(v) && json_string_length(v) > 0))
            return 1;
        err(c, t->loc, "%s: parameter '%s': must be true, false, a number or an expression "
            "string, got %s", who, pn, jtype(v));
        return 0;
    case PK_STRING:
        if (json_is_string(v))
            return 1;
        err(c, t->loc, "%s: parameter '%s': must be a string, got %s", who, pn, jtype(v));
        return 0;
    case PK_CHOICE: {
        if (!json_is_string(v)) {
            err(c, t->loc, "%s: parameter '%s': must be a string, one of %s; got %s",
                who, pn, ps->choices ? ps->choices : "", jtype(v));
            return 0;
        }
        const char *s = json_string_value(v), *ch = ps->choices ? ps->choices : "";
        char opts[32][64];
        const char *cand[32];
        int n = 0;
        for (const char *p = ch; *p && n < 32;) {
            size_t k = strcspn(p, "|");
            snprintf(opts[n], sizeof opts[n], "%.*s", (int)k, p);
            cand[n] = opts[n];
            if (strcmp(opts[n], s) == 0)
                return 1;
            n++;
            p += k + (p[k] == '|');
        }
        const char *near = diag_nearest(s, cand, n);
        err(c, t->loc, "%s: parameter '%s': '%s' is not one of %s%s%s%s", who, pn, s, ch,
            DIAG_DYM(near));
        return 0;
    }
    case PK_STRLIST:
        if (json_is_array(v) && is_string_array(v))
            return 1;
        if (json_is_array(v)) {
            for (int k = 0; k < t->n; k++)
                if (!json_is_string(json_array_get(v, (size_t)k))) {
                    err(c, t->item[k].loc, "%s: parameter '%s': item %d must be a string, got %s",
                        who, pn, k, jtype(json_array_get(v, (size_t)k)));
                    break;
                }
            return 0;
        }
        err(c, t->loc, "%s: parameter '%s': must be an array of strings, got %s", who, pn, jtype(v));
        return 0;
    case PK_STRLIST2:
        if (!json_is_array(v)) {
            err(c, t->loc, "%s: parameter '%s': must be an array whose items are arrays of "
                "strings or null, got %s", who, pn, jtype(v));
            return 0;
        }
        for (int k = 0; k < t->n; k++) {
            json_t *x = json_array_get(v, (size_t)k);
            if (!json_is_null(x) && !(json_is_array(x) && is_string_array(x))) {
                err(c, t->item[k].loc, "%s: parameter '%s': item %d must be an array of strings "
                    "or null, got %s", who, pn, k, jtype(x));
                return 0;
            }
        }
        return 1;
    }
    return 1;
}

static void add_param(DgBlock *b, const char *name, json_t *v, DgLoc at)
{
    b->params = realloc(b->params, (size_t)(b->n_params + 1) * sizeof *b->params);
    b->params[b->n_params++] = (DgParam){ strdup(name), v, at };
}

/* Keys of a Subsystem block that are not mask parameter values. */
static const char *const sub_keys[] = { "type", "name", "file", "blocks", "signals",
                                        "nodes", "init", "variables", "mask" };

static int same_file(const Chain *ch, const struct stat *st, const char *path)
{
    return ch->has_id ? st && ch->dev == st->st_dev && ch->ino == st->st_ino
                      : strcmp(ch->file, path) == 0;
}

/* "file": the subsystem's own diagram file, read recursively. */
static Diagram *read_sub_file(const Ctx *c, const char *who, const char *rel, DgLoc at)
{
    char *path = dgm_path_rel(c->g->file, rel);
    struct stat st;
    int have = stat(path, &st) == 0;
    for (const Chain *ch = c->chain; ch; ch = ch->up) {
        if (!same_file(ch, have ? &st : NULL, path))
            continue;
        const char *list[64];
        int n = 0;
        for (const Chain *p = c->chain; p && n < 63; p = p->up)
            list[n++] = p->file;
        Buf b = { 0 };
        for (int k = n - 1; k >= 0; k--) {
            buf_add(&b, list[k]);
            buf_add(&b, " -> ");
        }
        buf_add(&b, path);
        err(c, at, "%s: subsystem cycle: %s", who, buf_str(&b));
        hint(c, "a subsystem file must not include itself, directly or through other files");
        free(b.s);
        free(path);
        return NULL;
    }
    for (int k = 0; have && k < c->rd->n_failed; k++)
        if (c->rd->failed[k].dev == st.st_dev && c->rd->failed[k].ino == st.st_ino) {
            c->rd->n_err++;     /* reported when it was first read */
            free(path);
            return NULL;
        }
    char *text = NULL;
    size_t len = 0;
    int e = load_text(path, &text, &len);
    if (e) {
        err(c, at, "%s: cannot read subsystem file '%s': %s", who, path, strerror(e));
        free(path);
        return NULL;
    }
    Chain link = { path, have ? st.st_dev : 0, have ? st.st_ino : 0, have, c->chain };
    Diagram *sub = read_file(c->rd, path, text, len, c->g, &link);
    if (!sub && have) {
        c->rd->failed = realloc(c->rd->failed, (size_t)(c->rd->n_failed + 1) * sizeof *c->rd->failed);
        c->rd->failed[c->rd->n_failed++] = (struct FileId){ st.st_dev, st.st_ino };
    }
    free(path);
    return sub;
}

static void read_subsystem(const Ctx *c, DgBlock *b, json_t *v, const DgTok *t, const char *who)
{
    json_t *file = json_object_get(v, "file");
    const DgTok *ft = dgm_tok_get(t, "file", NULL);
    int inl = -1;                   /* the first inline key, if any */
    for (int k = 3, i; k < COUNT(sub_keys); k++)
        if (dgm_tok_get(t, sub_keys[k], &i) && (inl < 0 || i < inl))
            inl = i;
    if (file && inl >= 0) {
        err(c, t->mem[inl].key_loc, "%s: '%s' cannot be used together with 'file' (a subsystem "
            "is either inline or in its own file)", who, t->mem[inl].key);
        return;
    }
    if (file) {
        if (!json_is_string(file) || json_string_length(file) == 0) {
            err(c, ft->loc, "%s: 'file' must be the path of a diagram file, got %s", who,
                json_is_string(file) ? "an empty string" : jtype(file));
            return;
        }
        b->sub_file = strdup(json_string_value(file));
        b->sub = read_sub_file(c, who, b->sub_file, ft->loc);
    } else if (dgm_tok_get(t, "blocks", NULL)) {
        Diagram *sub = calloc(1, sizeof *sub);
        sub->file = strdup(c->g->file);
        sub->text = strdup(c->g->text);
        sub->root = json_incref(v);
        sub->name = strdup(b->name ? b->name : "");
        sub->parent = c->g;
        sub->sim = (DgSim){ NAN, NAN, NAN, NAN, NAN, NAN, NULL, { 0, 0 } };
        size_t np = strlen(c->prefix) + strlen(sub->name) + 2;
        char *prefix = malloc(np);
        snprintf(prefix, np, "%s%s/", c->prefix, sub->name);
        Ctx sc = { c->rd, sub, prefix, c->chain };
        read_diagram_body(&sc, v, t);
        free(prefix);
        b->sub = sub;
    } else {
        err(c, t->loc, "%s: a Subsystem needs \"file\": \"path.json\" or inline \"blocks\"", who);
        return;
    }
    /* Every other key gives a value to one of the subsystem's mask parameters. */
    for (int i = 0; i < t->n; i++) {
        const char *key = t->mem[i].key;
        int reserved = 0;
        for (int k = 0; k < COUNT(sub_keys) && !reserved; k++)
            reserved = strcmp(key, sub_keys[k]) == 0;
        if (reserved)
            continue;
        json_t *val = json_object_get(v, key);
        if (!b->sub)
            continue;               /* its errors are reported already */
        const Diagram *s = b->sub;
        const char **names = malloc(((size_t)s->n_mask + 1) * sizeof *names);
        int found = 0;
        for (int k = 0; k < s->n_mask; k++) {
            names[k] = s->mask[k].name;
            found |= strcmp(names[k], key) == 0;
        }
        if (!found) {
            const char *near = diag_nearest(key, names, s->n_mask);
            err(c, t->mem[i].key_loc, "%s: unknown mask parameter '%s'%s%s%s", who, key,
                DIAG_DYM(near));
            if (!near) {
                Buf lb = { 0 };
                for (int k = 0; k < s->n_mask; k++) {
                    buf_add(&lb, k ? ", " : "");
                    buf_add(&lb, names[k]);
                }
                if (s->n_mask)
                    hint(c, "mask parameters of this subsystem: %s", buf_str(&lb));
                else
                    hint(c, "the subsystem declares no \"mask\"; other keys of a Subsystem block "
                         "set its mask parameters");
                free(lb.s);
            }
        } else {
            char where[700];
            snprintf(where, sizeof where, "%s: mask parameter ", who);
            if (value_ok(c, val, t->item[i].loc, where, key))
                add_param(b, key, val, t->item[i].loc);
        }
        free(names);
    }
}

static void read_block(const Ctx *c, int k, json_t *v, const DgTok *t, DgBlock *b)
{
    b->index = k;
    b->loc = t->loc;
    if (!json_is_object(v)) {
        err(c, t->loc, "blocks[%d] must be an object { \"type\": ..., \"name\": ... }, got %s",
            k, jtype(v));
        return;
    }
    char who[600];
    json_t *name = json_object_get(v, "name"), *type = json_object_get(v, "type");
    const DgTok *nt = dgm_tok_get(t, "name", NULL), *tt = dgm_tok_get(t, "type", NULL);
    snprintf(who, sizeof who, "blocks[%d]", k);
    if (!name) {
        err(c, t->loc, "%s: missing required key 'name'", who);
    } else if (!json_is_string(name)) {
        err(c, nt->loc, "%s: 'name' must be a string, got %s", who, jtype(name));
    } else {
        const char *s = json_string_value(name);
        size_t n = strlen(s);
        if (n == 0)
            err(c, nt->loc, "%s: the block name is empty", who);
        else if (strchr(s, '.'))
            err(c, nt->loc, "%s: block name '%s' must not contain '.' (it separates block and "
                "port in signals and nodes)", who, s);
        else if (strchr(s, '/'))
            err(c, nt->loc, "%s: block name '%s' must not contain '/' (it separates the levels "
                "of a block path)", who, s);
        else if (s[0] == ' ' || s[n - 1] == ' ')
            err(c, nt->loc, "%s: block name '%s' begins or ends with a space", who, s);
        else if (n != json_string_length(name) || strpbrk(s, "\n\t\r"))
            err(c, nt->loc, "%s: block name contains a control character", who);
        else {
            b->name = strdup(s);
            snprintf(who, sizeof who, "block '%s%s' (blocks[%d])", c->prefix, s, k);
        }
    }
    if (!type) {
        err(c, t->loc, "%s: missing required key 'type'", who);
        hint(c, "`flange blocks` lists the block types");
        return;
    }
    if (!json_is_string(type)) {
        err(c, tt->loc, "%s: 'type' must be a string, got %s", who, jtype(type));
        return;
    }
    const char *ty = json_string_value(type);
    b->type = strdup(ty);
    if (strcmp(ty, "Subsystem") == 0) {
        read_subsystem(c, b, v, t, who);
        return;
    }
    const BlockType *bt = reg_find(ty);
    if (!bt) {
        const char *near = reg_suggest(ty);
        err(c, tt->loc, "%s: unknown block type '%s'%s%s%s", who, ty,
            DIAG_DYM(near));
        hint(c, "`flange blocks` lists the block types");
        return;
    }
    for (int i = 0; i < t->n; i++) {
        const char *key = t->mem[i].key;
        if (strcmp(key, "type") == 0 || strcmp(key, "name") == 0)
            continue;
        const ParamSpec *ps = find_spec(bt, key);
        if (!ps) {
            const char **names = malloc(((size_t)bt->n_params + 1) * sizeof *names);
            Buf lb = { 0 };
            for (int p = 0; p < bt->n_params; p++) {
                names[p] = bt->params[p].name;
                buf_add(&lb, p ? ", " : "");
                buf_add(&lb, names[p]);
            }
            const char *near = diag_nearest(key, names, bt->n_params);
            err(c, t->mem[i].key_loc, "%s: unknown parameter '%s'%s%s%s", who, key,
                DIAG_DYM(near));
            if (bt->n_params)
                hint(c, "parameters of %s: %s", bt->name, buf_str(&lb));
            else
                hint(c, "%s has no parameters", bt->name);
            free(lb.s);
            free(names);
            continue;
        }
        json_t *val = json_object_get(v, key);
        if (check_param(c, who, ps, val, &t->item[i]))
            add_param(b, key, val, t->item[i].loc);
    }
}

static void read_blocks(const Ctx *c, json_t *v, const DgTok *t)
{
    Diagram *g = c->g;
    if (!json_is_array(v)) {
        err(c, t->loc, "'blocks' must be an array of block objects, got %s", jtype(v));
        return;
    }
    g->n_blocks = t->n;
    g->blocks = calloc((size_t)t->n + 1, sizeof *g->blocks);
    for (int k = 0; k < t->n; k++)
        read_block(c, k, json_array_get(v, (size_t)k), &t->item[k], &g->blocks[k]);
    for (int k = 0; k < t->n; k++)
        for (int j = 0; j < k && g->blocks[k].name; j++)
            if (g->blocks[j].name && strcmp(g->blocks[j].name, g->blocks[k].name) == 0) {
                const DgTok *nt = dgm_tok_get(&t->item[k], "name", NULL);
                err(c, nt->loc, "blocks[%d]: duplicate block name '%s' (blocks[%d], line %d, "
                    "has it already)", k, g->blocks[k].name, j, g->blocks[j].loc.line);
                break;
            }
}

/*---- signals and nodes ----*/

/* "Block" or "Block.port": the block must exist in this diagram. */
static int check_ref(const Ctx *c, DgLoc at, const char *where, const char *ref)
{
    const Diagram *g = c->g;
    const char *dot = strchr(ref, '.');
    size_t nb = dot ? (size_t)(dot - ref) : strlen(ref);
    if (nb == 0) {
        err(c, at, "%s: '%s' names no block (write \"Block\" or \"Block.port\")", where, ref);
        return 0;
    }
    if (dot && !dot[1]) {
        err(c, at, "%s: '%s': the port name after '.' is empty", where, ref);
        return 0;
    }
    const char **names = malloc(((size_t)g->n_blocks + 1) * sizeof *names);
    for (int k = 0; k < g->n_blocks; k++) {
        names[k] = g->blocks[k].name;
        if (names[k] && strlen(names[k]) == nb && strncmp(names[k], ref, nb) == 0) {
            free(names);
            return 1;
        }
    }
    char *blk = strndup(ref, nb);
    const char *near = diag_nearest(blk, names, g->n_blocks);
    if (dot)
        err(c, at, "%s: unknown block '%s' in '%s'%s%s%s", where, blk, ref,
            DIAG_DYM(near));
    else
        err(c, at, "%s: unknown block '%s'%s%s%s", where, blk,
            DIAG_DYM(near));
    free(blk);
    free(names);
    return 0;
}

static void read_signals(const Ctx *c, json_t *v, const DgTok *t)
{
    static const char *const keys[] = { "from", "to" };
    Diagram *g = c->g;
    if (!json_is_array(v)) {
        err(c, t->loc, "'signals' must be an array of {\"from\": ..., \"to\": ...}, got %s", jtype(v));
        return;
    }
    g->signals = calloc((size_t)t->n + 1, sizeof *g->signals);
    for (int k = 0; k < t->n; k++) {
        json_t *s = json_array_get(v, (size_t)k);
        const DgTok *st = &t->item[k];
        DgSignal *sg = &g->signals[g->n_signals];
        char where[64];
        snprintf(where, sizeof where, "signals[%d]", k);
        if (!json_is_object(s)) {
            err(c, st->loc, "%s must be an object {\"from\": \"Block.port\", \"to\": ...}, got %s",
                where, jtype(s));
            continue;
        }
        char kw[80];
        snprintf(kw, sizeof kw, "%s: ", where);
        check_keys(c, st, kw, keys, COUNT(keys));
        json_t *from = json_object_get(s, "from"), *to = json_object_get(s, "to");
        const DgTok *fromt = dgm_tok_get(st, "from", NULL), *tot = dgm_tok_get(st, "to", NULL);
        int ok = 1;
        if (!from) {
            err(c, st->loc, "%s: missing required key 'from'", where);
            ok = 0;
        } else if (!json_is_string(from)) {
            err(c, fromt->loc, "%s: 'from' must be a string \"Block.port\", got %s", where, jtype(from));
            ok = 0;
        } else {
            ok &= check_ref(c, fromt->loc, where, json_string_value(from));
        }
        if (!to) {
            err(c, st->loc, "%s: missing required key 'to'", where);
            ok = 0;
        } else if (json_is_string(to)) {
            ok &= check_ref(c, tot->loc, where, json_string_value(to));
        } else if (json_is_array(to) && json_array_size(to) > 0) {
            for (int i = 0; i < tot->n; i++) {
                json_t *x = json_array_get(to, (size_t)i);
                if (!json_is_string(x)) {
                    err(c, tot->item[i].loc, "%s: 'to' item %d must be a string, got %s",
                        where, i, jtype(x));
                    ok = 0;
                } else {
                    ok &= check_ref(c, tot->item[i].loc, where, json_string_value(x));
                }
            }
        } else {
            err(c, tot->loc, "%s: 'to' must be a string or a non-empty array of strings, got %s",
                where, json_is_array(to) ? "an empty array" : jtype(to));
            ok = 0;
        }
        if (!ok)
            continue;
        sg->from = strdup(json_string_value(from));
        sg->n_to = json_is_string(to) ? 1 : (int)json_array_size(to);
        sg->to = calloc((size_t)sg->n_to, sizeof *sg->to);
        for (int i = 0; i < sg->n_to; i++)
            sg->to[i] = strdup(json_is_string(to) ? json_string_value(to)
                                                  : json_string_value(json_array_get(to, (size_t)i)));
        sg->index = k;
        sg->loc = st->loc;
        g->n_signals++;
    }
}

static void read_nodes(const Ctx *c, json_t *v, const DgTok *t)
{
    Diagram *g = c->g;
    if (!json_is_array(v)) {
        err(c, t->loc, "'nodes' must be an array of nodes, each an array of \"Block.port\", got %s",
            jtype(v));
        return;
    }
    g->nodes = calloc((size_t)t->n + 1, sizeof *g->nodes);
    for (int k = 0; k < t->n; k++) {
        json_t *nv = json_array_get(v, (size_t)k);
        const DgTok *nt = &t->item[k];
        char where[64];
        snprintf(where, sizeof where, "nodes[%d]", k);
        if (!json_is_array(nv)) {
            err(c, nt->loc, "%s must be an array of ports [\"Block.port\", ...], got %s",
                where, jtype(nv));
            continue;
        }
        if (nt->n < 2) {
            err(c, nt->loc, "%s: a node joins two or more ports, this one has %d", where, nt->n);
            continue;
        }
        int ok = 1;
        for (int i = 0; i < nt->n; i++) {
            json_t *x = json_array_get(nv, (size_t)i);
            if (!json_is_string(x)) {
                err(c, nt->item[i].loc, "%s: item %d must be a string \"Block.port\", got %s",
                    where, i, jtype(x));
                ok = 0;
                continue;
            }
            const char *p = json_string_value(x);
            if (!check_ref(c, nt->item[i].loc, where, p)) {
                ok = 0;
                continue;
            }
            for (int j = 0; j < i; j++) {
                json_t *y = json_array_get(nv, (size_t)j);
                if (json_is_string(y) && strcmp(json_string_value(y), p) == 0) {
                    err(c, nt->item[i].loc, "%s: port '%s' appears twice in this node", where, p);
                    ok = 0;
                }
            }
            for (int m = 0; m < g->n_nodes; m++)
                for (int j = 0; j < g->nodes[m].n; j++)
                    if (strcmp(g->nodes[m].ports[j], p) == 0) {
                        err(c, nt->item[i].loc, "%s: port '%s' is already in nodes[%d] (line %d); "
                            "a port belongs to one node", where, p, g->nodes[m].index,
                            g->nodes[m].loc.line);
                        hint(c, "join the two nodes into one");
                        ok = 0;
                    }
        }
        if (!ok)
            continue;
        DgNode *nd = &g->nodes[g->n_nodes++];
        nd->n = nt->n;
        nd->ports = calloc((size_t)nt->n, sizeof *nd->ports);
        for (int i = 0; i < nt->n; i++)
            nd->ports[i] = strdup(json_string_value(json_array_get(nv, (size_t)i)));
        nd->index = k;
        nd->loc = nt->loc;
    }
}

/*---- diagrams ----*/

/* The members a file and an inline subsystem share; blocks before the
 * signals and nodes that refer to them. */
static void read_diagram_body(const Ctx *c, json_t *obj, const DgTok *t)
{
    static const char *const order[] = { "init", "variables", "mask", "blocks", "signals", "nodes" };
    for (int k = 0; k < COUNT(order); k++) {
        const DgTok *vt = dgm_tok_get(t, order[k], NULL);
        json_t *v = json_object_get(obj, order[k]);
        if (!vt || !v)
            continue;
        switch (k) {
        case 0: read_init(c, v, vt); break;
        case 1: read_vars(c, "variables", v, vt, &c->g->vars, &c->g->n_vars); break;
        case 2: read_vars(c, "mask", v, vt, &c->g->mask, &c->g->n_mask); break;
        case 3: read_blocks(c, v, vt); break;
        case 4: read_signals(c, v, vt); break;
        case 5: read_nodes(c, v, vt); break;
        }
    }
}

static void read_top(const Ctx *c, json_t *root, const DgTok *t)
{
    static const char *const keys[] = { "flange", "name", "description", "init", "simulation",
                                         "variables", "mask", "blocks", "signals", "nodes" };
    Diagram *g = c->g;
    check_keys(c, t, "", keys, COUNT(keys));
    json_t *ver = json_object_get(root, "flange");
    const DgTok *vt = dgm_tok_get(t, "flange", NULL);
    if (!ver) {
        err(c, t->loc, "missing required key 'flange' (the format version)");
        hint(c, "begin the file with { \"flange\": 1, ...");
    } else if (!json_is_number(ver)) {
        err(c, vt->loc, "'flange' must be the format version number 1, got %s", jtype(ver));
    } else if (json_number_value(ver) != 1) {
        err(c, vt->loc, "unsupported format version %g: this flange reads version 1",
            json_number_value(ver));
    }
    json_t *name = json_object_get(root, "name");
    const DgTok *nt = dgm_tok_get(t, "name", NULL);
    if (name && (!json_is_string(name) || json_string_length(name) == 0))
        err(c, nt->loc, "'name' must be a non-empty string, got %s",
            json_is_string(name) ? "an empty string" : jtype(name));
    g->name = name && json_is_string(name) && json_string_length(name) ? strdup(json_string_value(name))
                                                                       : file_stem(g->file);
    json_t *desc = json_object_get(root, "description");
    const DgTok *dt = dgm_tok_get(t, "description", NULL);
    if (desc && !json_is_string(desc) && !(json_is_array(desc) && is_string_array(desc)))
        err(c, dt->loc, "'description' must be a string or an array of strings, got %s", jtype(desc));
    json_t *sim = json_object_get(root, "simulation");
    if (sim)
        read_sim(c, sim, dgm_tok_get(t, "simulation", NULL));
    read_diagram_body(c, root, t);
}

/* Parse and check one file; takes text.  NULL if it (or a file it includes)
 * has errors. */
static Diagram *read_file(Rd *rd, const char *path, char *text, size_t len,
                          Diagram *parent, const Chain *up)
{
    int n_err0 = rd->n_err;
    if (strlen(text) != len) {
        DgLoc at = loc_of(text, len, strlen(text));
        diag_err(rd->d, path, at.line, at.col, "the file contains a NUL byte (is it a text file?)");
        rd->n_err++;
        free(text);
        return NULL;
    }
    json_error_t je;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &je);
    if (!root) {
        syntax_error(rd, path, text, len, &je);
        free(text);
        return NULL;
    }
    DgTok *t = dgm_tok_parse(text, len);
    Diagram *g = calloc(1, sizeof *g);
    g->file = strdup(path);
    g->text = text;
    g->root = root;
    g->parent = parent;
    g->sim = (DgSim){ NAN, NAN, NAN, NAN, NAN, NAN, NULL, { 0, 0 } };
    Chain self = { path, 0, 0, 0, up };
    struct stat st;
    if (!up && stat(path, &st) == 0) {      /* the top file starts the chain */
        self.dev = st.st_dev;
        self.ino = st.st_ino;
        self.has_id = 1;
    }
    Ctx c = { rd, g, "", up ? up : &self };
    if (!t) {
        err(&c, (DgLoc){ 0, 0 }, "internal error: the position pass does not accept this JSON");
    } else if (!json_is_object(root)) {
        err(&c, t->loc, "a diagram file is a JSON object '{...}', found %s", jtype(root));
    } else {
        read_top(&c, root, t);
    }
    dgm_tok_free(t);
    if (rd->n_err != n_err0) {
        dgm_free(g);
        return NULL;
    }
    return g;
}

static Diagram *read_top_file(const char *path, char *text, size_t len, DiagList *d)
{
    Rd rd = { d, 0, NULL, 0 };
    Diagram *g = read_file(&rd, path, text, len, NULL, NULL);
    free(rd.failed);
    return g;
}

Diagram *dgm_read(const char *path, DiagList *d)
{
    char *text;
    size_t len;
    int e = load_text(path, &text, &len);
    if (e) {
        diag_err(d, path, 0, 0, "cannot read the diagram file: %s", strerror(e));
        return NULL;
    }
    return read_top_file(path, text, len, d);
}

Diagram *dgm_read_string(const char *text, const char *name, DiagList *d)
{
    return read_top_file(name ? name : "<string>", strdup(text), strlen(text), d);
}

static void free_params(DgParam *p, int n)
{
    for (int k = 0; k < n; k++)
        free(p[k].name);
    free(p);
}

void dgm_free(Diagram *g)
{
    if (!g)
        return;
    for (int k = 0; k < g->n_blocks; k++) {
        DgBlock *b = &g->blocks[k];
        free(b->type);
        free(b->name);
        free_params(b->params, b->n_params);
        dgm_free(b->sub);
        free(b->sub_file);
    }
    free(g->blocks);
    for (int k = 0; k < g->n_signals; k++) {
        free(g->signals[k].from);
        for (int i = 0; i < g->signals[k].n_to; i++)
            free(g->signals[k].to[i]);
        free(g->signals[k].to);
    }
    free(g->signals);
    for (int k = 0; k < g->n_nodes; k++) {
        for (int i = 0; i < g->nodes[k].n; i++)
            free(g->nodes[k].ports[i]);
        free(g->nodes[k].ports);
    }
    free(g->nodes);
    free_params(g->vars, g->n_vars);
    free_params(g->mask, g->n_mask);
    free(g->sim.solver);
    free(g->name);
    free(g->init_text);
    free(g->init_file);
    free(g->file);
    free(g->text);
    json_decref(g->root);
    free(g);
}
