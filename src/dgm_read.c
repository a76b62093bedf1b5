/* dgm_read.c: reads diagram files (format v1, docs/diagram-format.md) into a
 * Diagram, checking syntax (jansson) and structure: keys, JSON types, names,
 * block types and parameter names (the registry), references from signals and
 * nodes to blocks, subsystem files and their cycles.  Values are not evaluated
 * (compile.c does that); ports are not checked (they need compiled ports).
 * Also the position pass (dgm_tok_*) that dgm_edit.c uses for its edits.
 * SPDX-License-Identifier: MIT */
#include "dgm.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "diag.h"
#include "names.h"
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

/* The contents of a JSON string s[0, n) (without the quotes), unescaped
 * into out (room for n + 1 bytes).  jansson has validated the escapes. */
static void unescape_to(char *out, const char *s, size_t n)
{
    char *o = out;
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
}

/* The position pass allocates from an arena freed at once: a generated model
 * of a million blocks has ten million values. */
typedef struct Chunk { struct Chunk *next; size_t used, cap; max_align_t data[]; } Chunk;

typedef struct TokRoot {        /* what dgm_tok_parse allocates; t is returned */
    Chunk *arena;
    DgTok t;
} TokRoot;

typedef struct TokParse {
    Scan sc;
    Chunk **arena;
    DgTok *stk;  DgMember *mstk;          /* items of the open containers */
    size_t n_stk, cap_stk;
    Names keys;                           /* distinct keys, stored once */
} TokParse;

static void *arena_alloc(Chunk **a, size_t n)
{
    n = (n + sizeof(max_align_t) - 1) / sizeof(max_align_t) * sizeof(max_align_t);
    if (!*a || (*a)->cap - (*a)->used < n) {
        size_t cap = n > ((size_t)1 << 20) ? n : (size_t)1 << 20;
        Chunk *c = malloc(sizeof *c + cap);
        if (!c)
            return NULL;
        c->next = *a;
        c->used = 0;
        c->cap = cap;
        *a = c;
    }
    void *p = (char *)(*a)->data + (*a)->used;
    (*a)->used += n;
    return p;
}

static void arena_free(Chunk *a)
{
    while (a) {
        Chunk *next = a->next;
        free(a);
        a = next;
    }
}

/* The key of a member, unescaped and interned; NULL when out of memory. */
static char *tok_key(TokParse *P, const char *s, size_t n)
{
    char small[256], *tmp = n < sizeof small ? small : malloc(n + 1);
    if (!tmp)
        return NULL;
    unescape_to(tmp, s, n);
    size_t len = strlen(tmp);
    char *key = (char *)names_key(&P->keys, tmp, len);
    int known = key != NULL;
    if (!key)
        key = arena_alloc(P->arena, len + 1);
    if (key && !known) {
        memcpy(key, tmp, len + 1);
        if (names_add(&P->keys, key, 0) < 0)
            key = NULL;
    }
    if (tmp != small)
        free(tmp);
    return key;
}

static int tok_push(TokParse *P)
{
    if (P->n_stk < P->cap_stk)
        return 0;
    size_t cap = P->cap_stk ? 2 * P->cap_stk : 256;
    DgTok *t = realloc(P->stk, cap * sizeof *t);
    if (t)
        P->stk = t;
    DgMember *m = realloc(P->mstk, cap * sizeof *m);
    if (m)
        P->mstk = m;
    if (!t || !m)
        return -1;
    P->cap_stk = cap;
    return 0;
}

/*---- the position pass checks what jansson checks, so that an item parsed
 * on its own later (tok_json) cannot fail but for want of memory ----*/

/* The length of the UTF-8 sequence at s (n bytes left), or 0 when jansson
 * would refuse it: overlong, a surrogate, beyond U+10FFFF, cut short. */
static int utf8_len(const unsigned char *s, size_t n)
{
    unsigned c = s[0], v;
    int len;
    if (c < 0x80)
        return 1;
    if (c < 0xC2)
        return 0;
    if (c < 0xE0)
        len = 2, v = c & 0x1F;
    else if (c < 0xF0)
        len = 3, v = c & 0x0F;
    else if (c <= 0xF4)
        len = 4, v = c & 0x07;
    else
        return 0;
    if ((size_t)len > n)
        return 0;
    for (int i = 1; i < len; i++) {
        if ((s[i] & 0xC0) != 0x80)
            return 0;
        v = v << 6 | (s[i] & 0x3F);
    }
    if ((len == 3 && v < 0x800) || (len == 4 && v < 0x10000) || v > 0x10FFFF ||
        (v >= 0xD800 && v <= 0xDFFF))
        return 0;
    return len;
}

static int hex4_at(const Scan *sc, size_t at, unsigned *cp)
{
    if (at + 4 > sc->len)
        return 0;
    for (int k = 0; k < 4; k++)
        if (!strchr("0123456789abcdefABCDEF", sc->s[at + k]) || !sc->s[at + k])
            return 0;
    *cp = hex4(sc->s + at);
    return 1;
}

static void sc_skip(Scan *sc, size_t n)
{
    while (n-- && sc->pos < sc->len)
        sc_adv(sc);
}

/* A string at the opening quote: no raw control characters, valid escapes
 * (\u0000 and unpaired surrogates refused) and UTF-8.  0 or -1. */
static int tok_string(Scan *sc)
{
    sc_adv(sc);
    for (int ch; (ch = sc_peek(sc)) != '"';) {
        if (ch < 0x20)                  /* also the end of the text */
            return -1;
        if (ch == '\\') {
            unsigned cp, lo;
            ch = sc->pos + 1 < sc->len ? (unsigned char)sc->s[sc->pos + 1] : 0;
            if (ch != 'u') {
                if (!ch || !strchr("\"\\/bfnrt", ch))
                    return -1;
                sc_skip(sc, 2);
                continue;
            }
            if (!hex4_at(sc, sc->pos + 2, &cp) || cp == 0 || (cp >= 0xDC00 && cp <= 0xDFFF))
                return -1;
            sc_skip(sc, 6);
            if (cp >= 0xD800 && cp <= 0xDBFF) {
                if (sc_peek(sc) != '\\' || sc->pos + 1 >= sc->len || sc->s[sc->pos + 1] != 'u' ||
                    !hex4_at(sc, sc->pos + 2, &lo) || lo < 0xDC00 || lo > 0xDFFF)
                    return -1;
                sc_skip(sc, 6);
            }
            continue;
        }
        int n = utf8_len((const unsigned char *)sc->s + sc->pos, sc->len - sc->pos);
        if (!n)
            return -1;
        sc_skip(sc, (size_t)n);
    }
    sc_adv(sc);
    return 0;
}

static int is_digit(int ch) { return ch >= '0' && ch <= '9'; }

/* A number: JSON's grammar; an integer within 64 bits, a real that does not
 * overflow (jansson's limits).  0 or -1. */
static int tok_number(Scan *sc)
{
    const char *p0 = sc->s + sc->pos;
    int real = 0;
    if (sc_peek(sc) == '-')
        sc_adv(sc);
    if (sc_peek(sc) == '0') {
        sc_adv(sc);
        if (is_digit(sc_peek(sc)))
            return -1;
    } else if (is_digit(sc_peek(sc))) {
        while (is_digit(sc_peek(sc)))
            sc_adv(sc);
    } else {
        return -1;
    }
    if (sc_peek(sc) == '.') {
        sc_adv(sc);
        if (!is_digit(sc_peek(sc)))
            return -1;
        while (is_digit(sc_peek(sc)))
            sc_adv(sc);
        real = 1;
    }
    if (sc_peek(sc) == 'e' || sc_peek(sc) == 'E') {
        sc_adv(sc);
        if (sc_peek(sc) == '+' || sc_peek(sc) == '-')
            sc_adv(sc);
        if (!is_digit(sc_peek(sc)))
            return -1;
        while (is_digit(sc_peek(sc)))
            sc_adv(sc);
        real = 1;
    }
    errno = 0;
    if (!real) {
        (void)strtoll(p0, NULL, 10);
        return errno == ERANGE ? -1 : 0;
    }
    double v = strtod(p0, NULL);
    return errno == ERANGE && v != 0 ? -1 : 0;
}

/* The n keys (interned: equal keys are one pointer) of an object are
 * distinct.  1, 0, or -2 when out of memory. */
static int keys_distinct(const DgMember *m, int n)
{
    if (n <= 16) {
        for (int i = 1; i < n; i++)
            for (int j = 0; j < i; j++)
                if (m[i].key == m[j].key)
                    return 0;
        return 1;
    }
    Names seen = { 0 };
    int rc = 1;
    for (int i = 0; i < n && rc == 1; i++) {
        int before = seen.n;
        if (names_add(&seen, m[i].key, i) < 0)
            rc = -2;
        else if (seen.n == before)
            rc = 0;
    }
    names_free(&seen);
    return rc;
}

/* One value at the scan position into t; 0, -1 if the text is not JSON (as
 * jansson reads it), -2 when out of memory. */
static int tok_value(TokParse *P, DgTok *t, int depth)
{
    Scan *sc = &P->sc;
    memset(t, 0, sizeof *t);
    t->start = (unsigned)sc->pos;
    t->loc = (DgLoc){ sc->line, sc->col };
    int ch = sc_peek(sc);
    if (ch == '{' || ch == '[') {
        int obj = ch == '{', close = obj ? '}' : ']';
        if (depth >= 2048)              /* jansson's JSON_PARSER_MAX_DEPTH */
            return -1;
        size_t base = P->n_stk;
        t->kind = (char)ch;
        sc_adv(sc);
        sc_ws(sc);
        while (sc_peek(sc) != close) {
            DgMember m = { NULL, 0, { 0, 0 } };
            if (obj) {
                if (sc_peek(sc) != '"')
                    return -1;
                m.key_start = (unsigned)sc->pos;
                m.key_loc = (DgLoc){ sc->line, sc->col };
                DgTok key;
                if (tok_value(P, &key, depth + 1) < 0)
                    return -1;
                if (!(m.key = tok_key(P, sc->s + key.start + 1, key.end - key.start - 2)))
                    return -2;
                sc_ws(sc);
                if (sc_peek(sc) != ':')
                    return -1;
                sc_adv(sc);
                sc_ws(sc);
            }
            DgTok item;             /* parsed first: its own items use the stack above */
            int e = tok_value(P, &item, depth + 1);
            if (e < 0)
                return e;
            if (tok_push(P) != 0)
                return -2;
            P->stk[P->n_stk] = item;
            P->mstk[P->n_stk++] = m;
            sc_ws(sc);
            ch = sc_peek(sc);
            if (ch == ',') {
                sc_adv(sc);
                sc_ws(sc);
                if (sc_peek(sc) == close)
                    return -1;      /* a trailing comma */
            } else if (ch != close) {
                return -1;
            }
        }
        sc_adv(sc);
        t->n = (int)(P->n_stk - base);
        if (t->n) {
            t->item = arena_alloc(P->arena, (size_t)t->n * sizeof *t->item);
            t->mem = obj ? arena_alloc(P->arena, (size_t)t->n * sizeof *t->mem) : NULL;
            if (!t->item || (obj && !t->mem))
                return -2;
            memcpy(t->item, P->stk + base, (size_t)t->n * sizeof *t->item);
            if (obj)
                memcpy(t->mem, P->mstk + base, (size_t)t->n * sizeof *t->mem);
        }
        P->n_stk = base;
        int distinct = obj ? keys_distinct(t->mem, t->n) : 1;
        if (distinct <= 0)
            return distinct ? -2 : -1;
    } else if (ch == '"') {
        t->kind = '"';
        if (tok_string(sc) != 0)
            return -1;
    } else if (ch == '-' || is_digit(ch)) {
        t->kind = '0';
        if (tok_number(sc) != 0)
            return -1;
    } else if (ch >= 'a' && ch <= 'z') {
        t->kind = 'l';
        const char *w = sc->s + sc->pos;
        while (((ch = sc_peek(sc)) >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z'))
            sc_adv(sc);
        size_t n = (size_t)(sc->s + sc->pos - w);
        if (!((n == 4 && memcmp(w, "true", 4) == 0) || (n == 5 && memcmp(w, "false", 5) == 0) ||
              (n == 4 && memcmp(w, "null", 4) == 0)))
            return -1;
    } else {
        return -1;
    }
    t->end = (unsigned)sc->pos;
    return 0;
}

DgTok *dgm_tok_parse(const char *text, size_t len)
{
    if (len > (size_t)1 << 31) {
        errno = EFBIG;
        return NULL;
    }
    Chunk *arena = NULL;
    TokRoot *r = arena_alloc(&arena, sizeof *r);
    if (!r) {
        errno = ENOMEM;
        return NULL;
    }
    TokParse P = { { text, len, 0, 1, 1 }, &arena, NULL, NULL, 0, 0, { 0 } };
    sc_ws(&P.sc);
    int e = tok_value(&P, &r->t, 0);
    free(P.stk);
    free(P.mstk);
    names_free(&P.keys);
    if (e < 0) {
        arena_free(arena);
        errno = e == -2 ? ENOMEM : EINVAL;
        return NULL;
    }
    r->arena = arena;
    return &r->t;
}

void dgm_tok_free(DgTok *t)
{
    if (t)
        arena_free(((TokRoot *)((char *)t - offsetof(TokRoot, t)))->arena);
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

typedef struct FileEnt {        /* a subsystem file read already */
    char *id;                   /* "dev:inode", the key of Rd.by_id */
    Diagram *g;                 /* NULL: it has errors, reported when first read */
} FileEnt;

typedef struct Rd {             /* one dgm_read call */
    DiagList *d;
    int n_err;
    int oom;                    /* out of memory was reported: say nothing more */
    FileEnt *files; int n_files, cap_files;   /* each file is read once */
    Names by_id;
} Rd;

typedef struct FileRd {         /* one file being read */
    const char *path, *text;
    size_t len;
    int syntax;                 /* a syntax error was reported: say nothing more */
} FileRd;

typedef struct Ctx {            /* one diagram body: a file, or an inline subsystem */
    Rd *rd;
    Diagram *g;
    const char *prefix;         /* block path of an inline subsystem, "Sub/", or "" */
    const Chain *chain;
    int depth;                  /* subsystem levels above this body */
    const char *text;           /* the file's text, for positions */
    FileRd *f;
} Ctx;

static void verr(Rd *rd, const char *file, DgLoc at, const char *fmt, va_list ap)
{
    char msg[2048];
    vsnprintf(msg, sizeof msg, fmt, ap);
    if (!rd->oom)
        diag_err(rd->d, file, at.line, at.col, "%s", msg);
    rd->n_err++;
}

static void err(const Ctx *c, DgLoc at, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void err(const Ctx *c, DgLoc at, const char *fmt, ...)
{
    if (c->f && c->f->syntax) {     /* consequences of the syntax error */
        c->rd->n_err++;
        return;
    }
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
    if (!c->rd->oom && !(c->f && c->f->syntax))
        diag_hint(c->rd->d, "%s", msg);
}

/* Out of memory: said once, then every later message is left out (they
 * would only be its consequences); the read fails. */
static void rd_nomem(Rd *rd, const char *file)
{
    if (!rd->oom)
        diag_err(rd->d, file, 0, 0, "out of memory while reading the diagram");
    rd->oom = 1;
    rd->n_err++;
}

static void *nomem(const Ctx *c)
{
    rd_nomem(c->rd, c->g->file);
    return NULL;
}

static char *sdup(const Ctx *c, const char *s)
{
    char *p = strdup(s);
    return p ? p : nomem(c);
}

static void *zalloc(const Ctx *c, size_t n, size_t size)
{
    void *p = calloc(n + 1, size);
    return p ? p : nomem(c);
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

/* A growing text, for lists in hints and the cycle chain.  When memory runs
 * out it keeps what it has and sets oom. */
typedef struct Buf { char *s; size_t n, cap; int oom; } Buf;

static void buf_add(Buf *b, const char *s)
{
    size_t k = strlen(s);
    if (b->n + k + 1 > b->cap) {
        char *t = realloc(b->s, 2 * (b->n + k + 1));
        if (!t) {
            b->oom = 1;
            return;
        }
        b->s = t;
        b->cap = 2 * (b->n + k + 1);
    }
    memcpy(b->s + b->n, s, k + 1);
    b->n += k;
}

static const char *buf_str(const Buf *b)
{
    return b->s ? b->s : "";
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

/* What a path names when it is not a regular file, for messages. */
static const char *file_kind(mode_t m)
{
    return S_ISDIR(m) ? "a directory" : S_ISFIFO(m) ? "a FIFO (named pipe)"
         : S_ISCHR(m) ? "a character device" : S_ISBLK(m) ? "a block device"
         : S_ISSOCK(m) ? "a socket" : "not a regular file";
}

/* Whole file into *text (NUL-terminated); 0, or -1 with the reason in why.
 * Only regular files are read: a FIFO would block for ever and a device
 * such as /dev/zero never ends. */
static int load_text(const char *path, char **text, size_t *len, char *why, size_t nwhy)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0) {
        snprintf(why, nwhy, "%s", strerror(errno));
        if (fd >= 0)
            close(fd);
        return -1;
    }
    if (!S_ISREG(st.st_mode)) {
        snprintf(why, nwhy, "it is %s, not a regular file", file_kind(st.st_mode));
        close(fd);
        return -1;
    }
    /* a diagram or script is text: a generated model of a million blocks
     * is about 90 MB; stop at 1 GiB */
    const size_t max_text = (size_t)1 << 30;
    size_t n = 0, cap = (size_t)st.st_size + 2;
    if ((size_t)st.st_size >= max_text)
        cap = 4096;
    char *s = malloc(cap);
    int e = s ? 0 : ENOMEM;
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    for (ssize_t k; !e && (k = read(fd, s + n, cap - n - 1)) != 0;) {
        if (k < 0) {
            if (errno != EINTR)
                e = errno;
            continue;
        }
        n += (size_t)k;
        if (n >= max_text)
            e = EFBIG;
        else if (cap - n - 1 == 0) {
            char *t = realloc(s, cap *= 2);
            if (t)
                s = t;
            else
                e = ENOMEM;
        }
    }
    close(fd);
    if (e) {
        free(s);
        snprintf(why, nwhy, "%s", e == ENOMEM ? "out of memory" : strerror(e));
        return -1;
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
    if (!p)
        return NULL;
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

/*---- the file's JSON, one array item at a time ----*/

/* A large model is mostly its "blocks", "signals" and "nodes" arrays: their
 * items are parsed one by one from the text as they are read, so that the
 * whole file is never one jansson tree (ten times the size of the text).
 * The position pass has checked the structure; jansson checks each value.
 * When it finds an error, the whole file is parsed once more so that the
 * message is the one, at the place, jansson gives for the file. */
static void syntax_fallback(Rd *rd, FileRd *f, int item)
{
    if (f->syntax)
        return;
    json_error_t je;
    json_t *all = json_loadb(f->text, f->len, JSON_REJECT_DUPLICATES, &je);
    if (!all && json_error_code(&je) == json_error_out_of_memory)
        rd_nomem(rd, f->path);
    else if (!all)
        syntax_error(rd, f->path, f->text, f->len, &je);
    else if (item)
        rd_nomem(rd, f->path);      /* the file parses: the item failed for want of memory */
    else {
        diag_err(rd->d, f->path, 0, 0, "internal error: the position pass does not accept this JSON");
        rd->n_err++;
    }
    json_decref(all);
    f->syntax = 1;
}

/* The value of token t as JSON (a new reference); NULL after an error. */
static json_t *tok_json(const Ctx *c, const DgTok *t)
{
    if (c->f->syntax || c->rd->oom)
        return NULL;
    json_error_t je;
    json_t *v = json_loadb(c->f->text + t->start, t->end - t->start,
                           JSON_DECODE_ANY | JSON_REJECT_DUPLICATES, &je);
    if (v)
        return v;
    if (json_error_code(&je) == json_error_out_of_memory)
        return nomem(c);
    syntax_fallback(c->rd, c->f, 1);
    return NULL;
}

/* Item k of array v, or of the array token t when v is NULL (an array read
 * from the text); a new reference, NULL after an error. */
static json_t *item_json(const Ctx *c, json_t *v, const DgTok *t, int k)
{
    return v ? json_incref(json_array_get(v, (size_t)k)) : tok_json(c, &t->item[k]);
}

/* The JSON type of a token, for messages. */
static const char *tok_type(const Ctx *c, const DgTok *t)
{
    switch (t->kind) {
    case '{': return "object";
    case '[': return "array";
    case '"': return "string";
    case '0': return "number";
    default: return c->f->text[t->start] == 'n' ? "null" : "boolean";
    }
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
    if (!(*out = zalloc(c, (size_t)t->n, sizeof **out)))
        return;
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
        DgParam *p = &(*out)[*n_out];
        if (!(p->name = sdup(c, name)))
            return;
        (*n_out)++;
        p->value = json_incref(val);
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
            g->init_text = sdup(c, s);
            return;
        }
        char *path = dgm_path_rel(g->file, s), *text = NULL, why[128];
        size_t len;
        if (!path) {
            nomem(c);
            return;
        }
        if (load_text(path, &text, &len, why, sizeof why) != 0) {
            err(c, t->loc, "init: cannot read init script '%s': %s", path, why);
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
        g->init_text = b.oom ? nomem(c) : sdup(c, buf_str(&b));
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
            s->solver = sdup(c, sv);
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
        if (k < 2 && !(fabs(val) <= DGM_MAX_TIME)) {
            err(c, vt->loc, "simulation: '%s' must be a time within +-%g s, got %g", keys[k],
                DGM_MAX_TIME, val);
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
                          Diagram *parent, const Chain *up, int depth);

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

static int printable(const Ctx *c, const char *where, const char *what, json_t *v, const DgTok *t);

/* The strings of array v (token t), labels of plots and traces: printable. */
static int labels_printable(const Ctx *c, const char *who, const char *pn, json_t *v,
                            const DgTok *t)
{
    char what[200];
    for (int k = 0; k < t->n; k++) {
        snprintf(what, sizeof what, "parameter '%s': item %d", pn, k);
        if (!printable(c, who, what, json_array_get(v, (size_t)k), &t->item[k]))
            return 0;
    }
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
            return labels_printable(c, who, pn, v, t);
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
            if (json_is_array(x) && !labels_printable(c, who, pn, x, &t->item[k]))
                return 0;
        }
        return 1;
    }
    return 1;
}

static int add_param(const Ctx *c, DgBlock *b, const char *name, json_t *v, DgLoc at)
{
    DgParam *p = realloc(b->params, (size_t)(b->n_params + 1) * sizeof *b->params);
    if (!p) {
        nomem(c);
        return -1;
    }
    b->params = p;
    char *nm = sdup(c, name);
    if (!nm)
        return -1;
    b->params[b->n_params++] = (DgParam){ nm, json_incref(v), at };
    return 0;
}

/*---- names: printable, and with positions ----*/

/* Index (in characters) of the first control character of the UTF-8 text
 * s[0, n): C0, DEL, C1 or an embedded NUL; -1 if none.  *cp gets it.  They
 * would act on a terminal that prints the name and end up in file names. */
static int control_char(const char *s, size_t n, unsigned *cp)
{
    int k = 0;
    for (size_t i = 0; i < n; k++) {
        unsigned char ch = (unsigned char)s[i];
        if (ch < 0x20 || ch == 0x7f) {
            *cp = ch;
            return k;
        }
        if (ch == 0xC2 && i + 1 < n && (unsigned char)s[i + 1] >= 0x80 &&
            (unsigned char)s[i + 1] <= 0x9F) {
            *cp = (unsigned char)s[i + 1];
            return k;
        }
        for (i++; i < n && ((unsigned char)s[i] & 0xC0) == 0x80; i++)
            ;
    }
    return -1;
}

/* Where character k of the JSON string token t starts in the file: a
 * string never spans lines, so it is the quote's column plus the characters
 * (escapes counted as the one they stand for) before it. */
static DgLoc char_loc(const Ctx *c, const DgTok *t, int k)
{
    DgLoc at = t->loc;
    if (!c->text || !at.line)
        return at;
    const char *p = c->text + t->start + 1;
    at.col++;
    for (int i = 0; i < k && *p && *p != '"'; i++) {
        if (*p == '\\') {
            p += p[1] == 'u' ? 6 : 2;
            if (p[-6] == 'u' && p[0] == '\\' && p[1] == 'u')   /* a surrogate pair is one */
                p += 6;
        } else {
            for (p++; ((unsigned char)*p & 0xC0) == 0x80; p++)
                ;
        }
        at.col++;
    }
    return at;
}

/* 1 if the string value v (token t) is free of control characters,
 * otherwise 0 after an error at the character naming `what`. */
static int printable(const Ctx *c, const char *where, const char *what, json_t *v, const DgTok *t)
{
    unsigned cp;
    int k = control_char(json_string_value(v), json_string_length(v), &cp);
    if (k < 0)
        return 1;
    char *shown = json_dumps(v, JSON_ENCODE_ANY);     /* escaped: safe to print */
    err(c, char_loc(c, t, k), "%s%s%s %s contains a control character (U+%04X) at character "
        "%d", where, *where ? ": " : "", what, shown ? shown : "", cp, k + 1);
    hint(c, "names and labels are printed and become file names: use printable characters");
    free(shown);
    return 0;
}

/*---- subsystems ----*/

/* Keys of a Subsystem block that are not mask parameter values. */
static const char *const sub_keys[] = { "type", "name", "file", "blocks", "signals",
                                        "nodes", "init", "variables", "mask" };

static int same_file(const Chain *ch, const struct stat *st, const char *path)
{
    return ch->has_id ? st && ch->dev == st->st_dev && ch->ino == st->st_ino
                      : strcmp(ch->file, path) == 0;
}

static void cycle_error(const Ctx *c, const char *who, const char *path, DgLoc at)
{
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
}

/* Remember that file id (a regular file read once) gave g (NULL: errors). */
static void remember(Rd *rd, const char *id, Diagram *g)
{
    if (rd->n_files == rd->cap_files) {
        int cap = rd->cap_files ? 2 * rd->cap_files : 16;
        FileEnt *f = realloc(rd->files, (size_t)cap * sizeof *f);
        if (!f)
            return;               /* not remembered: read again if used again */
        rd->files = f;
        rd->cap_files = cap;
    }
    char *key = strdup(id);
    if (!key)
        return;
    if (names_add(&rd->by_id, key, rd->n_files) != rd->n_files) {
        free(key);
        return;
    }
    rd->files[rd->n_files++] = (FileEnt){ key, g };
    if (g)
        g->refs++;
}

/* "file": the subsystem's own diagram file.  Each file is read once and
 * shared by every instance, so that files including the level below twice
 * cost their size, not 2^depth readings. */
static Diagram *read_sub_file(const Ctx *c, const char *who, const char *rel, DgLoc at)
{
    char *path = dgm_path_rel(c->g->file, rel);
    if (!path)
        return nomem(c);
    struct stat st;
    int have = stat(path, &st) == 0;
    for (const Chain *ch = c->chain; ch; ch = ch->up)
        if (same_file(ch, have ? &st : NULL, path)) {
            cycle_error(c, who, path, at);
            free(path);
            return NULL;
        }
    char id[64] = "";
    if (have)
        snprintf(id, sizeof id, "%llx:%llx", (unsigned long long)st.st_dev,
                 (unsigned long long)st.st_ino);
    int known = have ? names_get(&c->rd->by_id, id, strlen(id)) : -1;
    if (known >= 0) {
        Diagram *g = c->rd->files[known].g;
        free(path);
        if (!g) {
            c->rd->n_err++;     /* reported when it was first read */
            return NULL;
        }
        g->refs++;
        return g;
    }
    char *text = NULL, why[128];
    size_t len = 0;
    if (load_text(path, &text, &len, why, sizeof why) != 0) {
        err(c, at, "%s: cannot read subsystem file '%s': %s", who, path, why);
        free(path);
        return NULL;
    }
    Chain link = { path, have ? st.st_dev : 0, have ? st.st_ino : 0, have, c->chain };
    Diagram *sub = read_file(c->rd, path, text, len, c->g, &link, c->depth + 1);
    if (have)
        remember(c->rd, id, sub);
    free(path);
    return sub;
}

static Diagram *read_inline(const Ctx *c, const DgBlock *b, json_t *v, const DgTok *t)
{
    Diagram *sub = zalloc(c, 1, sizeof *sub);
    if (!sub)
        return NULL;
    sub->refs = 1;
    sub->file = sdup(c, c->g->file);
    sub->name = sdup(c, b->name ? b->name : "");
    sub->parent = c->g;
    sub->sim = (DgSim){ NAN, NAN, NAN, NAN, NAN, NAN, NULL, { 0, 0 } };
    size_t np = strlen(c->prefix) + strlen(b->name ? b->name : "") + 2;
    char *prefix = malloc(np);
    if (!prefix || !sub->file || !sub->name) {
        free(prefix);
        dgm_free(sub);
        return nomem(c);
    }
    snprintf(prefix, np, "%s%s/", c->prefix, sub->name);
    Ctx sc = { c->rd, sub, prefix, c->chain, c->depth + 1, c->text, c->f };
    read_diagram_body(&sc, v, t);
    free(prefix);
    return sub;
}

/* A key of a Subsystem block that gives a value to one of its mask parameters. */
static void read_mask_value(const Ctx *c, DgBlock *b, json_t *val, const DgTok *t, int i,
                            const char *who)
{
    const char *key = t->mem[i].key;
    const Diagram *s = b->sub;
    for (int k = 0; k < s->n_mask; k++)
        if (strcmp(s->mask[k].name, key) == 0) {
            char where[700];
            snprintf(where, sizeof where, "%s: mask parameter ", who);
            if (value_ok(c, val, t->item[i].loc, where, key))
                add_param(c, b, key, val, t->item[i].loc);
            return;
        }
    const char **names = malloc(((size_t)s->n_mask + 1) * sizeof *names);
    if (!names) {
        nomem(c);
        return;
    }
    for (int k = 0; k < s->n_mask; k++)
        names[k] = s->mask[k].name;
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
    free(names);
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
    if (!file && !dgm_tok_get(t, "blocks", NULL)) {
        err(c, t->loc, "%s: a Subsystem needs \"file\": \"path.json\" or inline \"blocks\"", who);
        return;
    }
    if (c->depth >= DGM_MAX_DEPTH) {
        err(c, t->loc, "%s: subsystems are nested more than %d levels deep here", who,
            DGM_MAX_DEPTH);
        hint(c, "does a chain of subsystem files include itself under other names?");
        return;
    }
    if (file) {
        if (!json_is_string(file) || json_string_length(file) == 0) {
            err(c, ft->loc, "%s: 'file' must be the path of a diagram file, got %s", who,
                json_is_string(file) ? "an empty string" : jtype(file));
            return;
        }
        if (!(b->sub_file = sdup(c, json_string_value(file))))
            return;
        b->sub = read_sub_file(c, who, b->sub_file, ft->loc);
    } else {
        b->sub = read_inline(c, b, v, t);
    }
    if (!b->sub)
        return;                     /* its errors are reported already */
    /* Every other key gives a value to one of the subsystem's mask parameters. */
    for (int i = 0; i < t->n; i++) {
        int reserved = 0;
        for (int k = 0; k < COUNT(sub_keys) && !reserved; k++)
            reserved = strcmp(t->mem[i].key, sub_keys[k]) == 0;
        if (!reserved)
            read_mask_value(c, b, json_object_get(v, t->mem[i].key), t, i, who);
    }
}

/*---- blocks ----*/

/* "name": non-empty, printable, without '.', '/' or spaces at the ends. */
static void read_block_name(const Ctx *c, int k, json_t *v, const DgTok *t, DgBlock *b,
                            char *who, size_t nwho)
{
    json_t *name = json_object_get(v, "name");
    const DgTok *nt = dgm_tok_get(t, "name", NULL);
    if (!name) {
        err(c, t->loc, "%s: missing required key 'name'", who);
        return;
    }
    if (!json_is_string(name)) {
        err(c, nt->loc, "%s: 'name' must be a string, got %s", who, jtype(name));
        return;
    }
    const char *s = json_string_value(name);
    size_t n = json_string_length(name);
    if (n == 0)
        err(c, nt->loc, "%s: the block name is empty", who);
    else if (!printable(c, who, "block name", name, nt))
        ;
    else if (strchr(s, '.'))
        err(c, nt->loc, "%s: block name '%s' must not contain '.' (it separates block and "
            "port in signals and nodes)", who, s);
    else if (strchr(s, '/'))
        err(c, nt->loc, "%s: block name '%s' must not contain '/' (it separates the levels "
            "of a block path)", who, s);
    else if (s[0] == ' ' || s[n - 1] == ' ')
        err(c, nt->loc, "%s: block name '%s' begins or ends with a space", who, s);
    else if ((b->name = sdup(c, s)))
        snprintf(who, nwho, "block '%s%s' (blocks[%d])", c->prefix, s, k);
}

/* An unknown parameter key of a block of type bt. */
static void unknown_param(const Ctx *c, const BlockType *bt, const char *who, const char *key,
                          DgLoc at)
{
    const char **names = malloc(((size_t)bt->n_params + 1) * sizeof *names);
    if (!names) {
        nomem(c);
        return;
    }
    Buf lb = { 0 };
    for (int p = 0; p < bt->n_params; p++) {
        names[p] = bt->params[p].name;
        buf_add(&lb, p ? ", " : "");
        buf_add(&lb, names[p]);
    }
    const char *near = diag_nearest(key, names, bt->n_params);
    err(c, at, "%s: unknown parameter '%s'%s%s%s", who, key, DIAG_DYM(near));
    if (bt->n_params)
        hint(c, "parameters of %s: %s", bt->name, buf_str(&lb));
    else
        hint(c, "%s has no parameters", bt->name);
    free(lb.s);
    free(names);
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
    snprintf(who, sizeof who, "blocks[%d]", k);
    read_block_name(c, k, v, t, b, who, sizeof who);
    json_t *type = json_object_get(v, "type");
    const DgTok *tt = dgm_tok_get(t, "type", NULL);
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
    if (!(b->type = sdup(c, ty)))
        return;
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
            unknown_param(c, bt, who, key, t->mem[i].key_loc);
            continue;
        }
        json_t *val = json_object_get(v, key);
        if (check_param(c, who, ps, val, &t->item[i]))
            add_param(c, b, key, val, t->item[i].loc);
    }
}

/* Blocks once subsystems are expanded, saturating above the limit. */
static long flat_count(const Diagram *g)
{
    long n = 0;
    for (int k = 0; k < g->n_blocks && n <= DGM_MAX_BLOCKS; k++) {
        const DgBlock *b = &g->blocks[k];
        n += b->sub ? b->sub->n_flat : b->type && strcmp(b->type, "Subsystem") != 0;
    }
    return n <= DGM_MAX_BLOCKS ? n : DGM_MAX_BLOCKS + 1;
}

static void check_flat_count(const Ctx *c, const DgTok *t)
{
    Diagram *g = c->g;
    g->n_flat = flat_count(g);
    if (g->n_flat <= DGM_MAX_BLOCKS)
        return;
    int big = -1;
    for (int k = 0; k < g->n_blocks; k++)
        if (g->blocks[k].sub && (big < 0 || g->blocks[k].sub->n_flat > g->blocks[big].sub->n_flat))
            big = k;
    err(c, t->loc, "these blocks expand to more than %d blocks with their subsystems, more than "
        "a model may have", DGM_MAX_BLOCKS);
    if (big >= 0)
        hint(c, "subsystem '%s' (blocks[%d]) alone expands to %ld blocks", g->blocks[big].name,
             big, g->blocks[big].sub->n_flat);
}

static void read_blocks(const Ctx *c, json_t *v, const DgTok *t)
{
    static const char *const term[] = { "Inport", "Outport", "Port" };
    Diagram *g = c->g;
    if (t->kind != '[') {
        err(c, t->loc, "'blocks' must be an array of block objects, got %s", tok_type(c, t));
        return;
    }
    if (!(g->blocks = zalloc(c, (size_t)t->n, sizeof *g->blocks)))
        return;
    g->n_blocks = t->n;
    for (int k = 0; k < t->n; k++) {
        json_t *bv = item_json(c, v, t, k);
        if (!bv)
            return;
        read_block(c, k, bv, &t->item[k], &g->blocks[k]);
        json_decref(bv);
    }
    for (int k = 0; k < t->n; k++) {
        DgBlock *b = &g->blocks[k];
        if (!b->name)
            continue;
        int j = names_add(&g->names, b->name, k);
        if (j < 0) {
            nomem(c);
            return;
        }
        if (j != k) {
            const DgTok *nt = dgm_tok_get(&t->item[k], "name", NULL);
            err(c, nt->loc, "blocks[%d]: duplicate block name '%s' (blocks[%d], line %d, "
                "has it already)", k, b->name, j, g->blocks[j].loc.line);
        }
        for (int i = 0; i < COUNT(term) && b->type; i++)
            if (strcmp(b->type, term[i]) == 0 && g->n_term[i]++ == 0)
                g->term0[i] = k;
    }
    check_flat_count(c, t);
}

const DgBlock *dgm_block(const Diagram *g, const char *name, size_t len)
{
    int k = names_get(&g->names, name, len);
    return k >= 0 ? &g->blocks[k] : NULL;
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
    if (dgm_block(g, ref, nb))
        return 1;
    const char **names = malloc(((size_t)g->n_blocks + 1) * sizeof *names);
    char *blk = strndup(ref, nb);
    if (!names || !blk) {
        free(names);
        free(blk);
        nomem(c);
        return 0;
    }
    for (int k = 0; k < g->n_blocks; k++)
        names[k] = g->blocks[k].name;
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

/* One "from"/"to" string into *out (a copy); 0 after an error. */
static int signal_end(const Ctx *c, const char *where, json_t *x, const DgTok *xt, char **out)
{
    if (!check_ref(c, xt->loc, where, json_string_value(x)))
        return 0;
    return (*out = sdup(c, json_string_value(x))) != NULL;
}

static void read_signal(const Ctx *c, int k, json_t *s, const DgTok *st, DgSignal *sg)
{
    static const char *const keys[] = { "from", "to" };
    char where[64], kw[80];
    snprintf(where, sizeof where, "signals[%d]", k);
    if (!json_is_object(s)) {
        err(c, st->loc, "%s must be an object {\"from\": \"Block.port\", \"to\": ...}, got %s",
            where, jtype(s));
        return;
    }
    snprintf(kw, sizeof kw, "%s: ", where);
    check_keys(c, st, kw, keys, COUNT(keys));
    json_t *from = json_object_get(s, "from"), *to = json_object_get(s, "to");
    const DgTok *fromt = dgm_tok_get(st, "from", NULL), *tot = dgm_tok_get(st, "to", NULL);
    sg->index = k;
    sg->loc = st->loc;
    if (!from)
        err(c, st->loc, "%s: missing required key 'from'", where);
    else if (!json_is_string(from))
        err(c, fromt->loc, "%s: 'from' must be a string \"Block.port\", got %s", where, jtype(from));
    else
        signal_end(c, where, from, fromt, &sg->from);
    if (!to) {
        err(c, st->loc, "%s: missing required key 'to'", where);
    } else if (json_is_string(to)) {
        if ((sg->to = zalloc(c, 1, sizeof *sg->to)) && signal_end(c, where, to, tot, &sg->to[0]))
            sg->n_to = 1;
    } else if (json_is_array(to) && json_array_size(to) > 0) {
        if (!(sg->to = zalloc(c, (size_t)tot->n, sizeof *sg->to)))
            return;
        for (int i = 0; i < tot->n; i++) {
            json_t *x = json_array_get(to, (size_t)i);
            if (!json_is_string(x))
                err(c, tot->item[i].loc, "%s: 'to' item %d must be a string, got %s",
                    where, i, jtype(x));
            else if (signal_end(c, where, x, &tot->item[i], &sg->to[sg->n_to]))
                sg->n_to++;
        }
    } else {
        err(c, tot->loc, "%s: 'to' must be a string or a non-empty array of strings, got %s",
            where, json_is_array(to) ? "an empty array" : jtype(to));
    }
}

static void free_signal(DgSignal *sg)
{
    free(sg->from);
    for (int i = 0; i < sg->n_to; i++)
        free(sg->to[i]);
    free(sg->to);
    memset(sg, 0, sizeof *sg);
}

static void read_signals(const Ctx *c, json_t *v, const DgTok *t)
{
    Diagram *g = c->g;
    if (t->kind != '[') {
        err(c, t->loc, "'signals' must be an array of {\"from\": ..., \"to\": ...}, got %s",
            tok_type(c, t));
        return;
    }
    if (!(g->signals = zalloc(c, (size_t)t->n, sizeof *g->signals)))
        return;
    for (int k = 0; k < t->n; k++) {
        DgSignal *sg = &g->signals[g->n_signals];
        int n_err0 = c->rd->n_err;
        json_t *sv = item_json(c, v, t, k);
        if (!sv)
            return;
        read_signal(c, k, sv, &t->item[k], sg);
        json_decref(sv);
        if (c->rd->n_err != n_err0)
            free_signal(sg);        /* kept only when complete */
        else
            g->n_signals++;
    }
}

static void free_strs(char **s, int n)
{
    for (int i = 0; s && i < n; i++)
        free(s[i]);
    free(s);
}

/* One node (item k of the nodes array t) into g->nodes.  seen maps every
 * port named so far to the index of its node in t; its keys are the copies
 * of the ports.  Returns those copies when the node is refused (the caller
 * keeps them while seen lives), NULL otherwise. */
static char **read_node(const Ctx *c, int k, json_t *nv, const DgTok *t, Names *seen)
{
    Diagram *g = c->g;
    const DgTok *nt = &t->item[k];
    char where[64];
    snprintf(where, sizeof where, "nodes[%d]", k);
    if (!json_is_array(nv)) {
        err(c, nt->loc, "%s must be an array of ports [\"Block.port\", ...], got %s",
            where, jtype(nv));
        return NULL;
    }
    if (nt->n < 2) {
        err(c, nt->loc, "%s: a node joins two or more ports, this one has %d", where, nt->n);
        return NULL;
    }
    char **ports = zalloc(c, (size_t)nt->n, sizeof *ports);
    if (!ports)
        return NULL;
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
        if (!check_ref(c, nt->item[i].loc, where, p) || !(ports[i] = sdup(c, p))) {
            ok = 0;
            continue;
        }
        int before = seen->n, m = names_add(seen, ports[i], k);
        if (m < 0) {
            nomem(c);
            ok = 0;
        } else if (seen->n > before) {
            continue;
        } else if (m == k) {
            err(c, nt->item[i].loc, "%s: port '%s' appears twice in this node", where, p);
        } else {
            err(c, nt->item[i].loc, "%s: port '%s' is already in nodes[%d] (line %d); "
                "a port belongs to one node", where, p, m, t->item[m].loc.line);
            hint(c, "join the two nodes into one");
        }
        ok = 0;
    }
    if (!ok)
        return ports;
    DgNode *nd = &g->nodes[g->n_nodes++];
    nd->ports = ports;
    nd->n = nt->n;
    nd->index = k;
    nd->loc = nt->loc;
    return NULL;
}

static void read_nodes(const Ctx *c, json_t *v, const DgTok *t)
{
    Diagram *g = c->g;
    if (t->kind != '[') {
        err(c, t->loc, "'nodes' must be an array of nodes, each an array of \"Block.port\", got %s",
            tok_type(c, t));
        return;
    }
    g->nodes = zalloc(c, (size_t)t->n, sizeof *g->nodes);
    char ***refused = zalloc(c, (size_t)t->n, sizeof *refused);
    Names seen = { 0 };
    for (int k = 0; g->nodes && refused && k < t->n; k++) {
        json_t *nv = item_json(c, v, t, k);
        if (!nv)
            break;
        refused[k] = read_node(c, k, nv, t, &seen);
        json_decref(nv);
    }
    names_free(&seen);
    for (int k = 0; refused && k < t->n; k++)
        free_strs(refused[k], t->item[k].n);
    free(refused);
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
        if (!vt || (!v && k < 3))   /* the arrays may be left to be read from the text */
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

/* The position pass parsed one value: only blanks may follow, and it is an
 * object or array (jansson would report either). */
static int top_ok(const DgTok *t, const char *text, size_t len)
{
    for (size_t k = t->end; k < len; k++)
        if (!strchr(" \t\r\n", text[k]))
            return 0;
    return t->kind == '{' || t->kind == '[';
}

/* The top object without the arrays of blocks, signals and nodes, which
 * are read from the text item by item; NULL after an error. */
static json_t *top_json(const Ctx *c, const DgTok *t)
{
    json_t *root = json_object();
    if (!root)
        return nomem(c);
    for (int k = 0; k < t->n; k++) {
        const char *key = t->mem[k].key;
        if (strcmp(key, "blocks") == 0 || strcmp(key, "signals") == 0 || strcmp(key, "nodes") == 0)
            continue;
        json_t *v = tok_json(c, &t->item[k]);
        if (!v || json_object_set_new(root, key, v) != 0) {
            if (v && !c->rd->oom)
                nomem(c);
            json_decref(root);
            return NULL;
        }
    }
    return root;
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
    else if (name && printable(c, "", "the model name", name, nt))
        g->name = sdup(c, json_string_value(name));
    if (!name && !(g->name = file_stem(g->file)))
        nomem(c);
    json_t *desc = json_object_get(root, "description");
    const DgTok *dt = dgm_tok_get(t, "description", NULL);
    if (desc && !json_is_string(desc) && !(json_is_array(desc) && is_string_array(desc)))
        err(c, dt->loc, "'description' must be a string or an array of strings, got %s", jtype(desc));
    json_t *sim = json_object_get(root, "simulation");
    if (sim)
        read_sim(c, sim, dgm_tok_get(t, "simulation", NULL));
    read_diagram_body(c, root, t);
}

/* Parse and check one file at subsystem depth `depth`; takes text.  NULL if
 * it (or a file it includes) has errors. */
static Diagram *read_file(Rd *rd, const char *path, char *text, size_t len,
                          Diagram *parent, const Chain *up, int depth)
{
    int n_err0 = rd->n_err;
    if (strlen(text) != len) {
        DgLoc at = loc_of(text, len, strlen(text));
        diag_err(rd->d, path, at.line, at.col, "the file contains a NUL byte (is it a text file?)");
        rd->n_err++;
        free(text);
        return NULL;
    }
    FileRd f = { path, text, len, 0 };
    DgTok *t = dgm_tok_parse(text, len);
    if (!t && errno == ENOMEM) {
        rd_nomem(rd, path);
        free(text);
        return NULL;
    }
    if (!t || !top_ok(t, text, len)) {
        syntax_fallback(rd, &f, 0);   /* jansson says what is wrong */
        dgm_tok_free(t);
        free(text);
        return NULL;
    }
    Diagram *g = calloc(1, sizeof *g);
    if (!g || !(g->file = strdup(path))) {
        rd_nomem(rd, path);
        free(g);
        dgm_tok_free(t);
        free(text);
        return NULL;
    }
    g->refs = 1;
    g->text = text;
    g->parent = parent;
    g->sim = (DgSim){ NAN, NAN, NAN, NAN, NAN, NAN, NULL, { 0, 0 } };
    Chain self = { path, 0, 0, 0, up };
    struct stat st;
    if (!up && stat(path, &st) == 0) {      /* the top file starts the chain */
        self.dev = st.st_dev;
        self.ino = st.st_ino;
        self.has_id = 1;
    }
    Ctx c = { rd, g, "", up ? up : &self, depth, text, &f };
    if (t->kind != '{')
        err(&c, t->loc, "a diagram file is a JSON object '{...}', found %s", tok_type(&c, t));
    else if ((g->root = top_json(&c, t)))
        read_top(&c, g->root, t);
    dgm_tok_free(t);
    if (rd->n_err != n_err0) {
        dgm_free(g);
        return NULL;
    }
    /* The values hold their own references: the objects and arrays around
     * them (most of jansson's memory) go now. */
    json_decref(g->root);
    g->root = NULL;
    return g;
}

static Diagram *read_top_file(const char *path, char *text, size_t len, DiagList *d)
{
    Rd rd = { .d = d };
    Diagram *g = read_file(&rd, path, text, len, NULL, NULL, 0);
    for (int k = 0; k < rd.n_files; k++) {
        dgm_free(rd.files[k].g);        /* the reader's reference */
        free(rd.files[k].id);
    }
    free(rd.files);
    names_free(&rd.by_id);
    return g;
}

Diagram *dgm_read(const char *path, DiagList *d)
{
    char *text, why[128];
    size_t len;
    if (load_text(path, &text, &len, why, sizeof why) != 0) {
        diag_err(d, path, 0, 0, "cannot read the diagram file: %s", why);
        return NULL;
    }
    return read_top_file(path, text, len, d);
}

Diagram *dgm_read_string(const char *text, const char *name, DiagList *d)
{
    char *copy = strdup(text);
    if (!copy) {
        diag_err(d, name, 0, 0, "out of memory while reading the diagram");
        return NULL;
    }
    return read_top_file(name ? name : "<string>", copy, strlen(text), d);
}

static void free_params(DgParam *p, int n)
{
    for (int k = 0; k < n; k++) {
        free(p[k].name);
        json_decref(p[k].value);
    }
    free(p);
}

void dgm_free(Diagram *g)
{
    if (!g || --g->refs > 0)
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
    for (int k = 0; k < g->n_signals; k++)
        free_signal(&g->signals[k]);
    free(g->signals);
    for (int k = 0; k < g->n_nodes; k++) {
        for (int i = 0; i < g->nodes[k].n; i++)
            free(g->nodes[k].ports[i]);
        free(g->nodes[k].ports);
    }
    free(g->nodes);
    free_params(g->vars, g->n_vars);
    free_params(g->mask, g->n_mask);
    names_free(&g->names);
    free(g->sim.solver);
    free(g->name);
    free(g->init_text);
    free(g->init_file);
    free(g->file);
    free(g->text);
    json_decref(g->root);
    free(g);
}

void dgm_safe_name(const char *name, char *buf, size_t n)
{
    size_t k = 0;
    for (const unsigned char *p = (const unsigned char *)name; *p && k + 1 < n; p++) {
        unsigned char ch = *p;
        int ctl = ch < 0x20 || ch == 0x7f || (ch == 0xC2 && p[1] >= 0x80 && p[1] <= 0x9F);
        if (ctl && ch == 0xC2)
            p++;
        int bad = ctl || ch == '/' || ch == '\\' || (k == 0 && ch == '.');
        buf[k] = bad ? '_' : (char)ch;
        k++;
    }
    if (name[0] && strlen(name) >= n) {     /* cut: drop a character left incomplete */
        size_t j = k;
        while (j > 0 && ((unsigned char)buf[j - 1] & 0xC0) == 0x80)
            j--;
        if (j > 0 && (unsigned char)buf[j - 1] >= 0xC0) {
            unsigned char lead = (unsigned char)buf[j - 1];
            size_t want = lead >= 0xF0 ? 4 : lead >= 0xE0 ? 3 : 2;
            if (k - (j - 1) < want)
                k = j - 1;
        }
    }
    if (k == 0)
        buf[k++] = '_';
    buf[k] = 0;
}
