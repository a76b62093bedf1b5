/* expr.c: the MATLAB-compatible expression language of parameters and init
 * scripts (DESIGN.md section 3).  A lexer turns the text into tokens, a
 * recursive-descent parser builds a small tree per expression or statement
 * (arena-allocated, freed at once), and a tree walker evaluates it over real
 * matrices.  A tree rather than direct evaluation lets `&&`/`||` skip their
 * right side and lets `end` be resolved against the value being indexed.
 * Storage is row-major (ExVal); linear indexing and reductions follow
 * MATLAB's column-major meaning.
 * SPDX-License-Identifier: MIT */
#include "expr.h"
#include "diag.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Largest array an expression may create: zeros(1e6) or 1:inf must fail
 * with a message, not exhaust memory. */
#define MAX_ELEMS 10000000.0
/* Nesting limits keep parser and evaluator recursion far from the stack's end. */
#define MAX_PARSE_DEPTH 200
#define MAX_TREE_DEPTH  1000

static const ExVal EMPTY = { 0, 0, NULL };

static int verr(ExError *e, int line, int col, const char *fmt, va_list ap)
{
    vsnprintf(e->msg, sizeof e->msg, fmt, ap);
    e->line = line;
    e->col = col;
    return -1;
}

static int set_err(ExError *e, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int set_err(ExError *e, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    verr(e, line, col, fmt, ap);
    va_end(ap);
    return -1;
}

static int is_alpha(int c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
static int is_digit(int c) { return c >= '0' && c <= '9'; }
static int is_alnum(int c) { return is_alpha(c) || is_digit(c); }
static int is_blank(int c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/*==== values ====*/

static double numel(const ExVal *v) { return (double)v->rows * v->cols; }

void ex_free(ExVal *v)
{
    if (!v)
        return;
    free(v->v);
    *v = EMPTY;
}

int ex_copy(ExVal *dst, const ExVal *src)
{
    *dst = EMPTY;
    if (!src || src->rows < 0 || src->cols < 0)
        return -1;
    size_t n = (size_t)src->rows * (size_t)src->cols;
    if (n) {
        if (!src->v || !(dst->v = malloc(n * sizeof *dst->v)))
            return -1;
        memcpy(dst->v, src->v, n * sizeof *dst->v);
    }
    dst->rows = src->rows;
    dst->cols = src->cols;
    return 0;
}

static const char *dimstr(char *buf, size_t n, const ExVal *v)
{
    snprintf(buf, n, "%dx%d", v->rows, v->cols);
    return buf;
}

/* A number for messages, spelled as MATLAB prints NaN and Inf. */
static const char *numstr(char *buf, size_t n, double x)
{
    if (isnan(x))
        snprintf(buf, n, "NaN");
    else if (isinf(x))
        snprintf(buf, n, x > 0 ? "Inf" : "-Inf");
    else
        snprintf(buf, n, "%.15g", x);
    return buf;
}

/* A new r x c value (uninitialised); negative sizes count as 0. */
static int val_new(ExError *err, int line, int col, double r, double c, ExVal *out)
{
    *out = EMPTY;
    if (r < 0)
        r = 0;
    if (c < 0)
        c = 0;
    if (r * c > MAX_ELEMS || r > MAX_ELEMS || c > MAX_ELEMS)
        return set_err(err, line, col, "result of size %.0fx%.0f is too large (limit %.0f elements)",
                       r, c, MAX_ELEMS);
    size_t n = (size_t)r * (size_t)c;
    if (n && !(out->v = malloc(n * sizeof *out->v)))
        return set_err(err, line, col, "out of memory");
    out->rows = (int)r;
    out->cols = (int)c;
    return 0;
}

/* Element k of a in MATLAB's column-major order. */
static double at_colmajor(const ExVal *a, long k)
{
    long r = k % a->rows, c = k / a->rows;
    return a->v[r * a->cols + c];
}

/*==== scopes ====*/

struct ExScope {
    const ExScope *parent;
    int     n, cap;
    char  **names;   /* insertion order, for ex_scope_name */
    ExVal  *vals;
    int    *slot;    /* open-addressing hash of index + 1; 0 is free */
    int     hcap;    /* power of two, at least twice n */
};

static uint32_t name_hash(const char *s)
{
    uint32_t h = 2166136261u;
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

static int scope_find(const ExScope *s, const char *name)
{
    if (!s->hcap)
        return -1;
    uint32_t m = (uint32_t)s->hcap - 1;
    for (uint32_t h = name_hash(name) & m; s->slot[h]; h = (h + 1) & m) {
        int k = s->slot[h] - 1;
        if (strcmp(s->names[k], name) == 0)
            return k;
    }
    return -1;
}

static int scope_rehash(ExScope *s, int hcap)
{
    int *slot = calloc((size_t)hcap, sizeof *slot);
    if (!slot)
        return -1;
    uint32_t m = (uint32_t)hcap - 1;
    for (int k = 0; k < s->n; k++) {
        uint32_t h = name_hash(s->names[k]) & m;
        while (slot[h])
            h = (h + 1) & m;
        slot[h] = k + 1;
    }
    free(s->slot);
    s->slot = slot;
    s->hcap = hcap;
    return 0;
}

/* Store *v under name, taking its data (v is left empty).  0 or -1. */
static int scope_put(ExScope *s, const char *name, ExVal *v)
{
    int k = scope_find(s, name);
    if (k >= 0) {
        ex_free(&s->vals[k]);
        s->vals[k] = *v;
        *v = EMPTY;
        return 0;
    }
    if (s->n == s->cap) {
        int cap = s->cap ? 2 * s->cap : 16;
        char **nn = realloc(s->names, (size_t)cap * sizeof *nn);
        if (!nn)
            return -1;
        s->names = nn;
        ExVal *nv = realloc(s->vals, (size_t)cap * sizeof *nv);
        if (!nv)
            return -1;
        s->vals = nv;
        s->cap = cap;
    }
    if (2 * (s->n + 1) > s->hcap && scope_rehash(s, s->hcap ? 2 * s->hcap : 32))
        return -1;
    size_t len = strlen(name);
    char *copy = malloc(len + 1);
    if (!copy)
        return -1;
    memcpy(copy, name, len + 1);
    uint32_t m = (uint32_t)s->hcap - 1, h = name_hash(name) & m;
    while (s->slot[h])
        h = (h + 1) & m;
    s->slot[h] = s->n + 1;
    s->names[s->n] = copy;
    s->vals[s->n] = *v;
    s->n++;
    *v = EMPTY;
    return 0;
}

/* Identifiers with optional dotted parts: `J_motor`, `machine.n_p`. */
static int valid_name(const char *s)
{
    if (!s || !is_alpha((unsigned char)*s) || strcmp(s, "end") == 0)
        return 0;
    for (;;) {
        while (is_alnum((unsigned char)*s))
            s++;
        if (!*s)
            return 1;
        if (*s != '.' || !is_alpha((unsigned char)s[1]))
            return 0;
        s++;
    }
}

ExScope *ex_scope_new(const ExScope *parent)
{
    ExScope *s = calloc(1, sizeof *s);
    if (s)
        s->parent = parent;
    return s;
}

void ex_scope_free(ExScope *s)
{
    if (!s)
        return;
    for (int k = 0; k < s->n; k++) {
        free(s->names[k]);
        ex_free(&s->vals[k]);
    }
    free(s->names);
    free(s->vals);
    free(s->slot);
    free(s);
}

int ex_scope_set(ExScope *s, const char *name, const ExVal *v)
{
    ExVal c;
    if (!s || !valid_name(name) || ex_copy(&c, v))
        return -1;
    if (scope_put(s, name, &c)) {
        ex_free(&c);
        return -1;
    }
    return 0;
}

int ex_scope_set_scalar(ExScope *s, const char *name, double x)
{
    ExVal v = { 1, 1, &x };
    return ex_scope_set(s, name, &v);
}

const ExVal *ex_scope_get(const ExScope *s, const char *name)
{
    if (!name)
        return NULL;
    for (; s; s = s->parent) {
        int k = scope_find(s, name);
        if (k >= 0)
            return &s->vals[k];
    }
    return NULL;
}

int ex_scope_count(const ExScope *s) { return s ? s->n : 0; }

const char *ex_scope_name(const ExScope *s, int k)
{
    return s && k >= 0 && k < s->n ? s->names[k] : NULL;
}

/*==== lexer ====*/

enum {
    T_EOF, T_NL, T_NUM, T_NAME,
    T_LP, T_RP, T_LB, T_RB, T_COMMA, T_SEMI, T_COLON, T_ASSIGN,
    T_PLUS, T_MINUS, T_STAR, T_SLASH, T_BSLASH, T_CARET,
    T_ESTAR, T_ESLASH, T_EBSLASH, T_ECARET, T_QUOTE, T_EQUOTE,
    T_EQ, T_NE, T_LT, T_LE, T_GT, T_GE, T_AND, T_OR, T_ANDAND, T_OROR, T_NOT,
    /* built-in functions that share the element-wise machinery */
    OP_ATAN2, OP_HYPOT, OP_MOD, OP_REM, OP_MIN, OP_MAX, OP_COUNT
};

static const char *const op_text[OP_COUNT] = {
    [T_LP] = "(", [T_RP] = ")", [T_LB] = "[", [T_RB] = "]", [T_COMMA] = ",",
    [T_SEMI] = ";", [T_COLON] = ":", [T_ASSIGN] = "=", [T_PLUS] = "+", [T_MINUS] = "-",
    [T_STAR] = "*", [T_SLASH] = "/", [T_BSLASH] = "\\", [T_CARET] = "^",
    [T_ESTAR] = ".*", [T_ESLASH] = "./", [T_EBSLASH] = ".\\", [T_ECARET] = ".^",
    [T_QUOTE] = "'", [T_EQUOTE] = ".'", [T_EQ] = "==", [T_NE] = "~=", [T_LT] = "<",
    [T_LE] = "<=", [T_GT] = ">", [T_GE] = ">=", [T_AND] = "&", [T_OR] = "|",
    [T_ANDAND] = "&&", [T_OROR] = "||", [T_NOT] = "~",
    [OP_ATAN2] = "atan2", [OP_HYPOT] = "hypot", [OP_MOD] = "mod", [OP_REM] = "rem",
    [OP_MIN] = "min", [OP_MAX] = "max",
};

typedef struct Tok {
    int    k;
    int    line, col;
    int    off, len;       /* lexeme in the source */
    unsigned char spb;     /* whitespace (or a line start) before it */
    unsigned char spa;     /* whitespace, a line end or the end after it */
    double num;
} Tok;

typedef struct Lex {
    const char *src;
    size_t  i, bol;        /* position, beginning of the current line */
    int     line;
    Tok    *t;
    int     n, cap;
    ExError *err;
} Lex;

static int lex_push(Lex *L, int k, size_t off, size_t len, int spb)
{
    if (L->n == L->cap) {
        int cap = L->cap ? 2 * L->cap : 64;
        Tok *t = realloc(L->t, (size_t)cap * sizeof *t);
        if (!t)
            return set_err(L->err, L->line, (int)(off - L->bol) + 1, "out of memory");
        L->t = t;
        L->cap = cap;
    }
    Tok *t = &L->t[L->n++];
    t->k = k;
    t->line = L->line;
    t->col = (int)(off - L->bol) + 1;
    t->off = (int)off;
    t->len = (int)len;
    t->spb = (unsigned char)spb;
    t->spa = 0;
    t->num = 0;
    return 0;
}

/* Does the line at p hold only `what`, with blanks around it? (%{ ... %}) */
static int line_only(const char *p, const char *what)
{
    size_t n = strlen(what);
    while (is_blank((unsigned char)*p))
        p++;
    if (strncmp(p, what, n) != 0)
        return 0;
    for (p += n; is_blank((unsigned char)*p); p++)
        ;
    return *p == '\n' || *p == 0;
}

static int lex_block_comment(Lex *L)
{
    int line0 = L->line, col0 = (int)(L->i - L->bol) + 1, depth = 1;
    size_t p = L->i;
    for (;;) {
        while (L->src[p] && L->src[p] != '\n')
            p++;
        if (!L->src[p])
            return set_err(L->err, line0, col0,
                           "unterminated block comment: '%%{' needs a line with '%%}'");
        p++;
        L->line++;
        L->bol = p;
        if (line_only(L->src + p, "%{"))
            depth++;
        else if (line_only(L->src + p, "%}") && --depth == 0)
            break;
    }
    while (L->src[p] && L->src[p] != '\n')
        p++;
    L->i = p;
    return 0;
}

static int lex_number(Lex *L, int spb)
{
    const char *s = L->src;
    size_t i = L->i, j = i;
    int col = (int)(i - L->bol) + 1;
    while (is_digit((unsigned char)s[j]))
        j++;
    /* `1./x`, `2.^k`, `a.'`: the dot belongs to the operator */
    if (s[j] == '.' && !(s[j + 1] && strchr("*/\\^'.", s[j + 1]))) {
        j++;
        while (is_digit((unsigned char)s[j]))
            j++;
    }
    if (s[j] == 'e' || s[j] == 'E') {
        size_t k = j + 1;
        if (s[k] == '+' || s[k] == '-')
            k++;
        if (!is_digit((unsigned char)s[k]))
            return set_err(L->err, L->line, col, "malformed number '%.*s': the exponent needs digits",
                           (int)(k - i), s + i);
        for (j = k; is_digit((unsigned char)s[j]); j++)
            ;
    }
    char buf[256];
    if (j - i >= sizeof buf)
        return set_err(L->err, L->line, col, "number too long");
    memcpy(buf, s + i, j - i);
    buf[j - i] = 0;
    if (lex_push(L, T_NUM, i, j - i, spb))
        return -1;
    L->t[L->n - 1].num = strtod(buf, NULL);
    L->i = j;
    return 0;
}

/* The operator at L->i: its kind and length, or -1 with err filled. */
static int lex_op(Lex *L, int *len)
{
    const char *s = L->src + L->i;
    int col = (int)(L->i - L->bol) + 1;
    char c = s[0], d = s[1];
    *len = 1;
    switch (c) {
    case '(': return T_LP;
    case ')': return T_RP;
    case '[': return T_LB;
    case ']': return T_RB;
    case ',': return T_COMMA;
    case ';': return T_SEMI;
    case ':': return T_COLON;
    case '+': return T_PLUS;
    case '-': return T_MINUS;
    case '*': return T_STAR;
    case '/': return T_SLASH;
    case '\\': return T_BSLASH;
    case '^': return T_CARET;
    case '\'': return T_QUOTE;
    case '.':
        *len = 2;
        switch (d) {
        case '*': return T_ESTAR;
        case '/': return T_ESLASH;
        case '\\': return T_EBSLASH;
        case '^': return T_ECARET;
        case '\'': return T_EQUOTE;
        }
        return set_err(L->err, L->line, col, "unexpected '.'");
    case '=': if (d == '=') { *len = 2; return T_EQ; } return T_ASSIGN;
    case '~':
    case '!': if (d == '=') { *len = 2; return T_NE; } return T_NOT;
    case '<': if (d == '=') { *len = 2; return T_LE; } return T_LT;
    case '>': if (d == '=') { *len = 2; return T_GE; } return T_GT;
    case '&': if (d == '&') { *len = 2; return T_ANDAND; } return T_AND;
    case '|': if (d == '|') { *len = 2; return T_OROR; } return T_OR;
    case '"': return set_err(L->err, L->line, col, "strings are not supported");
    case '{':
    case '}': return set_err(L->err, L->line, col,
                             "unexpected character '%c' (cell arrays are not supported)", c);
    }
    if ((unsigned char)c >= 0x20 && (unsigned char)c < 0x7f)
        return set_err(L->err, L->line, col, "unexpected character '%c'", c);
    return set_err(L->err, L->line, col, "unexpected byte 0x%02X", (unsigned char)c);
}

/* Tokenise the whole text; the array ends with T_EOF.  0 or -1. */
static int lex_all(const char *src, Tok **out, ExError *err)
{
    Lex L = { src, 0, 0, 1, NULL, 0, 0, err };
    int sp = 1;
    for (;;) {
        unsigned char c = (unsigned char)src[L.i];
        if (is_blank(c)) {
            L.i++;
            sp = 1;
        } else if (c == '%' || c == '#') {
            if (c == '%' && src[L.i + 1] == '{' && line_only(src + L.bol, "%{")) {
                if (lex_block_comment(&L))
                    goto fail;
            } else {
                while (src[L.i] && src[L.i] != '\n')
                    L.i++;
            }
            sp = 1;
        } else if (c == '.' && src[L.i + 1] == '.' && src[L.i + 2] == '.') {
            /* continuation: the rest of the line is a comment, the newline vanishes */
            while (src[L.i] && src[L.i] != '\n')
                L.i++;
            if (src[L.i] == '\n') {
                L.i++;
                L.line++;
                L.bol = L.i;
            }
            sp = 1;
        } else if (c == '\n') {
            if (lex_push(&L, T_NL, L.i, 1, sp))
                goto fail;
            L.i++;
            L.line++;
            L.bol = L.i;
            sp = 1;
        } else if (c == 0) {
            if (lex_push(&L, T_EOF, L.i, 0, sp))
                goto fail;
            break;
        } else if (is_digit(c) || (c == '.' && is_digit((unsigned char)src[L.i + 1]))) {
            if (lex_number(&L, sp))
                goto fail;
            sp = 0;
        } else if (is_alpha(c)) {
            size_t j = L.i;
            while (is_alnum((unsigned char)src[j]))
                j++;
            while (src[j] == '.' && is_alpha((unsigned char)src[j + 1]))
                for (j++; is_alnum((unsigned char)src[j]); j++)
                    ;
            if (lex_push(&L, T_NAME, L.i, j - L.i, sp))
                goto fail;
            L.i = j;
            sp = 0;
        } else {
            int len, k = lex_op(&L, &len);
            if (k < 0 || lex_push(&L, k, L.i, (size_t)len, sp))
                goto fail;
            L.i += (size_t)len;
            sp = 0;
        }
    }
    for (int k = 0; k + 1 < L.n; k++)
        L.t[k].spa = L.t[k + 1].spb || L.t[k + 1].k == T_NL || L.t[k + 1].k == T_EOF;
    L.t[L.n - 1].spa = 1;
    *out = L.t;
    return 0;
fail:
    free(L.t);
    *out = NULL;
    return -1;
}

/*==== syntax tree ====*/

enum { N_NUM, N_NAME, N_CALL, N_END, N_ALL, N_UNARY, N_BINARY, N_TRANS, N_RANGE, N_MATRIX };

typedef struct Node Node;
struct Node {
    int     kind, op;
    int     line, col;     /* the operator or name: where errors point */
    int     sline, scol;   /* the node's first token */
    int     depth;
    double  num;
    const char *name;      /* N_NAME, N_CALL */
    Node  **kid;
    int     nkid;
    int    *rowlen;        /* N_MATRIX: elements per row */
    int     nrow;
};

/* Bump allocator for one parse; everything is freed together. */
typedef struct ArenaBlk {
    struct ArenaBlk *next;
    size_t used, cap;
    max_align_t data[];
} ArenaBlk;

static void *arena_alloc(ArenaBlk **A, size_t n)
{
    const size_t al = _Alignof(max_align_t);
    n = (n + al - 1) / al * al;
    if (!*A || (*A)->used + n > (*A)->cap) {
        size_t cap = n > 8192 ? n : 8192;
        ArenaBlk *b = malloc(sizeof *b + cap);
        if (!b)
            return NULL;
        b->next = *A;
        b->used = 0;
        b->cap = cap;
        *A = b;
    }
    void *p = (char *)(*A)->data + (*A)->used;
    (*A)->used += n;
    return p;
}

static void arena_free(ArenaBlk **A)
{
    while (*A) {
        ArenaBlk *next = (*A)->next;
        free(*A);
        *A = next;
    }
}

/*==== parser ====*/

typedef struct Parser {
    const Tok  *t;
    int         pos;
    const char *src;
    ExError    *err;
    ArenaBlk   *A;
    int         in_br;      /* innermost enclosure is [ ]: blanks separate elements */
    int         idx_depth;  /* inside name( ... ): `end` may appear */
    int         depth;
} Parser;

#define CUR(P) (&(P)->t[(P)->pos])

static void tok_desc(const Parser *P, const Tok *t, char *buf, size_t n)
{
    int len = t->len > 40 ? 40 : t->len;
    switch (t->k) {
    case T_EOF: snprintf(buf, n, "end of input"); break;
    case T_NL: snprintf(buf, n, "end of line"); break;
    case T_NUM: snprintf(buf, n, "number '%.*s'", len, P->src + t->off); break;
    case T_NAME: snprintf(buf, n, "name '%.*s'", len, P->src + t->off); break;
    default: snprintf(buf, n, "'%.*s'", len, P->src + t->off); break;
    }
}

static void *p_unexpected(Parser *P, const Tok *t, const char *hint)
{
    char d[64];
    tok_desc(P, t, d, sizeof d);
    set_err(P->err, t->line, t->col, "unexpected %s%s", d, hint ? hint : "");
    return NULL;
}

static void *p_expected(Parser *P, const char *what, const Tok *t)
{
    char d[64];
    tok_desc(P, t, d, sizeof d);
    set_err(P->err, t->line, t->col, "expected '%s' but found %s", what, d);
    return NULL;
}

static void *p_oom(Parser *P, const Tok *t)
{
    set_err(P->err, t->line, t->col, "out of memory");
    return NULL;
}

static Node *node_new(Parser *P, int kind, const Tok *t)
{
    Node *n = arena_alloc(&P->A, sizeof *n);
    if (!n)
        return p_oom(P, t);
    memset(n, 0, sizeof *n);
    n->kind = kind;
    n->op = t->k;
    n->line = n->sline = t->line;
    n->col = n->scol = t->col;
    n->depth = 1;
    return n;
}

/* Attach kids (copied into the arena) and check the tree depth. */
static Node *node_kids(Parser *P, Node *n, const Tok *t, Node *const *kid, int nkid)
{
    if (!n)
        return NULL;
    if (nkid) {
        n->kid = arena_alloc(&P->A, (size_t)nkid * sizeof *n->kid);
        if (!n->kid)
            return p_oom(P, t);
        memcpy(n->kid, kid, (size_t)nkid * sizeof *n->kid);
    }
    n->nkid = nkid;
    for (int k = 0; k < nkid; k++)
        if (kid[k]->depth + 1 > n->depth)
            n->depth = kid[k]->depth + 1;
    if (n->depth > MAX_TREE_DEPTH) {
        set_err(P->err, t->line, t->col, "expression is too deeply nested");
        return NULL;
    }
    return n;
}

static Node *node_op(Parser *P, int kind, const Tok *t, Node *l, Node *r)
{
    Node *kid[2] = { l, r };
    Node *n = node_kids(P, node_new(P, kind, t), t, kid, r ? 2 : 1);
    if (n && r) {   /* binary: the node starts where its left operand does */
        n->sline = l->sline;
        n->scol = l->scol;
    }
    return n;
}

/* Growable list of nodes inside the arena (old copies are abandoned). */
typedef struct NList { Node **v; int n, cap; } NList;

static int nl_push(Parser *P, NList *l, Node *x, const Tok *t)
{
    if (l->n == l->cap) {
        int cap = l->cap ? 2 * l->cap : 8;
        Node **v = arena_alloc(&P->A, (size_t)cap * sizeof *v);
        if (!v) {
            p_oom(P, t);
            return -1;
        }
        if (l->n)
            memcpy(v, l->v, (size_t)l->n * sizeof *v);
        l->v = v;
        l->cap = cap;
    }
    l->v[l->n++] = x;
    return 0;
}

static Node *parse_expr(Parser *P);
static Node *parse_unary(Parser *P);

static int tok_is_end(const Parser *P, const Tok *t)
{
    return t->k == T_NAME && t->len == 3 && memcmp(P->src + t->off, "end", 3) == 0;
}

static char *tok_name(Parser *P, const Tok *t)
{
    char *s = arena_alloc(&P->A, (size_t)t->len + 1);
    if (!s)
        return p_oom(P, t);
    memcpy(s, P->src + t->off, (size_t)t->len);
    s[t->len] = 0;
    return s;
}

/* The argument list of name( ... ); the current token is '('. */
static Node *parse_args(Parser *P, Node *n)
{
    const Tok *open = CUR(P);
    int save_br = P->in_br;
    NList l = { 0 };
    P->pos++;
    P->in_br = 0;
    P->idx_depth++;
    if (CUR(P)->k != T_RP) {
        for (;;) {
            const Tok *t = CUR(P);
            Node *a;
            if (t->k == T_COLON && (t[1].k == T_COMMA || t[1].k == T_RP)) {
                a = node_new(P, N_ALL, t);
                P->pos++;
            } else {
                a = parse_expr(P);
            }
            if (!a || nl_push(P, &l, a, t))
                return NULL;
            if (CUR(P)->k == T_COMMA) {
                P->pos++;
                continue;
            }
            if (CUR(P)->k == T_RP)
                break;
            return p_expected(P, ")", CUR(P));
        }
    }
    P->pos++;
    P->in_br = save_br;
    P->idx_depth--;
    n->kind = N_CALL;
    return node_kids(P, n, open, l.v, l.n);
}

static int starts_expr(int k)
{
    return k == T_NUM || k == T_NAME || k == T_LP || k == T_LB || k == T_PLUS ||
           k == T_MINUS || k == T_NOT || k == T_QUOTE;
}

/* [ ... ]; the current token is '['.  Rows split at ';' and newlines,
 * elements at ',' and blanks. */
static Node *parse_matrix(Parser *P)
{
    const Tok *open = CUR(P);
    int save_br = P->in_br, inrow = 0, after_comma = 0;
    NList el = { 0 };
    int *rowlen = NULL, nrow = 0, rowcap = 0;
    P->pos++;
    P->in_br = 1;
    for (;;) {
        const Tok *t = CUR(P);
        if (t->k == T_RB) {
            P->pos++;
            break;
        }
        if (t->k == T_SEMI || t->k == T_NL || t->k == T_COMMA) {
            if (t->k == T_COMMA && (!inrow || after_comma))
                return p_unexpected(P, t, NULL);
            if (t->k == T_COMMA) {
                after_comma = 1;
                P->pos++;
                continue;
            }
            if (inrow) {
                if (nrow == rowcap) {
                    int cap = rowcap ? 2 * rowcap : 8;
                    int *v = arena_alloc(&P->A, (size_t)cap * sizeof *v);
                    if (!v)
                        return p_oom(P, t);
                    if (nrow)
                        memcpy(v, rowlen, (size_t)nrow * sizeof *v);
                    rowlen = v;
                    rowcap = cap;
                }
                rowlen[nrow++] = inrow;
            }
            inrow = after_comma = 0;
            P->pos++;
            continue;
        }
        if (!starts_expr(t->k))
            return p_expected(P, "]", t);
        if (inrow && !after_comma && !t->spb)
            return p_unexpected(P, t, " (separate matrix elements with ',' or a space)");
        Node *e = parse_expr(P);
        if (!e || nl_push(P, &el, e, t))
            return NULL;
        inrow++;
        after_comma = 0;
    }
    if (inrow) {   /* the last row, closed by ']' */
        int *v = arena_alloc(&P->A, (size_t)(nrow + 1) * sizeof *v);
        if (!v)
            return p_oom(P, open);
        if (nrow)
            memcpy(v, rowlen, (size_t)nrow * sizeof *v);
        rowlen = v;
        rowlen[nrow++] = inrow;
    }
    P->in_br = save_br;
    Node *n = node_kids(P, node_new(P, N_MATRIX, open), open, el.v, el.n);
    if (n) {
        n->rowlen = rowlen;
        n->nrow = nrow;
    }
    return n;
}

static Node *parse_primary(Parser *P)
{
    const Tok *t = CUR(P);
    switch (t->k) {
    case T_NUM: {
        Node *n = node_new(P, N_NUM, t);
        if (n)
            n->num = t->num;
        P->pos++;
        return n;
    }
    case T_NAME: {
        P->pos++;
        if (tok_is_end(P, t)) {
            if (!P->idx_depth) {
                set_err(P->err, t->line, t->col,
                        "'end' is only allowed inside an index, as in v(end)");
                return NULL;
            }
            return node_new(P, N_END, t);
        }
        Node *n = node_new(P, N_NAME, t);
        if (!n || !(n->name = tok_name(P, t)))
            return NULL;
        const Tok *lp = CUR(P);
        /* inside [ ], `a (1)` is two elements */
        if (lp->k == T_LP && !(P->in_br && lp->spb))
            return parse_args(P, n);
        return n;
    }
    case T_LP: {
        int save_br = P->in_br;
        P->pos++;
        P->in_br = 0;
        Node *e = parse_expr(P);
        if (!e)
            return NULL;
        if (CUR(P)->k != T_RP)
            return p_expected(P, ")", CUR(P));
        P->pos++;
        P->in_br = save_br;
        e->sline = t->line;
        e->scol = t->col;
        return e;
    }
    case T_LB:
        return parse_matrix(P);
    case T_QUOTE:
        set_err(P->err, t->line, t->col, "strings are not supported");
        return NULL;
    case T_ASSIGN:
        return p_unexpected(P, t, " (use '==' to compare)");
    }
    return p_unexpected(P, t, NULL);
}

static int enter(Parser *P)
{
    if (++P->depth > MAX_PARSE_DEPTH) {
        const Tok *t = CUR(P);
        set_err(P->err, t->line, t->col, "expression is too deeply nested");
        return -1;
    }
    return 0;
}

/* The operand of ^ and .^ may carry unary signs: 2^-1, a.^-b. */
static Node *parse_pow_operand(Parser *P)
{
    const Tok *t = CUR(P);
    if (t->k != T_PLUS && t->k != T_MINUS && t->k != T_NOT)
        return parse_primary(P);
    if (enter(P))
        return NULL;
    P->pos++;
    Node *x = parse_pow_operand(P);
    P->depth--;
    return x ? node_op(P, N_UNARY, t, x, NULL) : NULL;
}

/* Power and transpose: one left-to-right level above unary minus, so
 * -2^2 is -4 and 2^3' is (2^3)'. */
static Node *parse_postfix(Parser *P)
{
    Node *x = parse_primary(P);
    while (x) {
        const Tok *t = CUR(P);
        if (t->k == T_EQUOTE || (t->k == T_QUOTE && !(P->in_br && t->spb))) {
            P->pos++;
            x = node_op(P, N_TRANS, t, x, NULL);
            if (x) {
                x->sline = x->kid[0]->sline;
                x->scol = x->kid[0]->scol;
            }
        } else if (t->k == T_CARET || t->k == T_ECARET) {
            P->pos++;
            Node *y = parse_pow_operand(P);
            x = y ? node_op(P, N_BINARY, t, x, y) : NULL;
        } else if (t->k == T_LP && !P->in_br) {
            return p_unexpected(P, t, " (only a variable can be indexed; assign the "
                                "intermediate result to a name first)");
        } else {
            break;
        }
    }
    return x;
}

static Node *parse_unary(Parser *P)
{
    const Tok *t = CUR(P);
    if (t->k != T_PLUS && t->k != T_MINUS && t->k != T_NOT)
        return parse_postfix(P);
    if (enter(P))
        return NULL;
    P->pos++;
    Node *x = parse_unary(P);
    P->depth--;
    return x ? node_op(P, N_UNARY, t, x, NULL) : NULL;
}

/* Binary levels, loosest first; level 5 is the range, 8 the unary level. */
static int level_has(int level, int k)
{
    switch (level) {
    case 0: return k == T_OROR;
    case 1: return k == T_ANDAND;
    case 2: return k == T_OR;
    case 3: return k == T_AND;
    case 4: return k == T_EQ || k == T_NE || k == T_LT || k == T_LE || k == T_GT || k == T_GE;
    case 6: return k == T_PLUS || k == T_MINUS;
    case 7: return k == T_STAR || k == T_SLASH || k == T_BSLASH || k == T_ESTAR ||
                   k == T_ESLASH || k == T_EBSLASH;
    }
    return 0;
}

static Node *parse_level(Parser *P, int level);

/* a:b and a:s:b sit between comparisons and + -. */
static Node *parse_range(Parser *P)
{
    Node *a = parse_level(P, 6);
    if (!a || CUR(P)->k != T_COLON)
        return a;
    const Tok *colon = CUR(P);
    P->pos++;
    Node *kid[3] = { a, parse_level(P, 6), NULL };
    if (!kid[1])
        return NULL;
    int nkid = 2;
    if (CUR(P)->k == T_COLON) {
        P->pos++;
        if (!(kid[2] = parse_level(P, 6)))
            return NULL;
        nkid = 3;
    }
    Node *n = node_kids(P, node_new(P, N_RANGE, colon), colon, kid, nkid);
    if (n) {
        n->sline = a->sline;
        n->scol = a->scol;
    }
    return n;
}

static Node *parse_level(Parser *P, int level)
{
    if (level == 5)
        return parse_range(P);
    if (level == 8)
        return parse_unary(P);
    Node *l = parse_level(P, level + 1);
    while (l) {
        const Tok *t = CUR(P);
        if (!level_has(level, t->k))
            break;
        /* MATLAB's rule inside [ ]: `1 -2` is two elements, `1 - 2` and `1-2` one */
        if (level == 6 && P->in_br && t->spb && !t->spa)
            break;
        P->pos++;
        Node *r = parse_level(P, level + 1);
        l = r ? node_op(P, N_BINARY, t, l, r) : NULL;
    }
    return l;
}

static Node *parse_expr(Parser *P)
{
    if (enter(P))
        return NULL;
    Node *n = parse_level(P, 0);
    P->depth--;
    return n;
}

/*==== element-wise operations ====*/

enum { BIN_OK, BIN_COMPLEX, BIN_NANLOGIC };

static int binop(int op, double x, double y, double *r)
{
    switch (op) {
    case T_PLUS: *r = x + y; break;
    case T_MINUS: *r = x - y; break;
    case T_STAR: case T_ESTAR: *r = x * y; break;
    case T_SLASH: case T_ESLASH: *r = x / y; break;
    case T_BSLASH: case T_EBSLASH: *r = y / x; break;
    case T_CARET: case T_ECARET:
        if (x < 0 && isfinite(y) && y != floor(y))
            return BIN_COMPLEX;
        *r = pow(x, y);
        break;
    case T_EQ: *r = x == y; break;
    case T_NE: *r = x != y; break;
    case T_LT: *r = x < y; break;
    case T_LE: *r = x <= y; break;
    case T_GT: *r = x > y; break;
    case T_GE: *r = x >= y; break;
    case T_AND:
    case T_OR:
        if (isnan(x) || isnan(y))
            return BIN_NANLOGIC;
        *r = op == T_AND ? (x != 0 && y != 0) : (x != 0 || y != 0);
        break;
    case OP_ATAN2: *r = atan2(x, y); break;
    case OP_HYPOT: *r = hypot(x, y); break;
    case OP_MOD:   /* sign of the divisor; mod(x, 0) is x */
        if (y == 0) {
            *r = x;
        } else {
            double m = fmod(x, y);
            if (m != 0 && (m < 0) != (y < 0))
                m += y;
            *r = m;
        }
        break;
    case OP_REM: *r = fmod(x, y); break;   /* rem(x, 0) is NaN, as in MATLAB */
    case OP_MIN: *r = isnan(x) ? y : isnan(y) ? x : (y < x ? y : x); break;
    case OP_MAX: *r = isnan(x) ? y : isnan(y) ? x : (y > x ? y : x); break;
    default: *r = NAN; break;
    }
    return BIN_OK;
}

/* a op b element by element; a scalar operand is broadcast. */
static int elementwise(ExError *err, int line, int col, int op, const ExVal *a,
                       const ExVal *b, ExVal *out)
{
    double na = numel(a), nb = numel(b);
    const ExVal *shape = na == 1 ? b : a;
    char d1[32], d2[32];
    *out = EMPTY;
    if (na != 1 && nb != 1 && (a->rows != b->rows || a->cols != b->cols))
        return set_err(err, line, col, "incompatible sizes %s and %s for '%s'",
                       dimstr(d1, sizeof d1, a), dimstr(d2, sizeof d2, b), op_text[op]);
    if (val_new(err, line, col, shape->rows, shape->cols, out))
        return -1;
    long n = (long)shape->rows * shape->cols;
    for (long k = 0; k < n; k++) {
        double x = na == 1 ? a->v[0] : a->v[k], y = nb == 1 ? b->v[0] : b->v[k];
        int rc = binop(op, x, y, &out->v[k]);
        if (rc == BIN_COMPLEX) {
            ex_free(out);
            return set_err(err, line, col,
                           "'%s' of the negative base %s with the non-integer exponent %.6g "
                           "gives a complex result (not supported)", op_text[op],
                           numstr(d1, sizeof d1, x), y);
        }
        if (rc == BIN_NANLOGIC) {
            ex_free(out);
            return set_err(err, line, col, "NaN cannot be used as a logical value in '%s'",
                           op_text[op]);
        }
    }
    return 0;
}

static int matmul(ExError *err, int line, int col, const ExVal *a, const ExVal *b, ExVal *out)
{
    char d1[32], d2[32];
    if (a->cols != b->rows)
        return set_err(err, line, col,
                       "incompatible sizes %s and %s for '*' (inner dimensions must agree; "
                       "use '.*' for the element-wise product)",
                       dimstr(d1, sizeof d1, a), dimstr(d2, sizeof d2, b));
    if (val_new(err, line, col, a->rows, b->cols, out))
        return -1;
    int n = a->cols, nc = b->cols;
    for (int i = 0; i < a->rows; i++)
        for (int j = 0; j < nc; j++) {
            double s = 0;
            for (int k = 0; k < n; k++)
                s += a->v[(long)i * n + k] * b->v[(long)k * nc + j];
            out->v[(long)i * nc + j] = s;
        }
    return 0;
}

/* a^p for a square matrix and a non-negative integer p, by squaring. */
static int matpow(ExError *err, int line, int col, const ExVal *a, double p, ExVal *out)
{
    ExVal base, acc, tmp;
    int n = a->rows;
    if (val_new(err, line, col, n, n, &acc))
        return -1;
    for (long k = 0; k < (long)n * n; k++)
        acc.v[k] = k % (n + 1) == 0;
    if (ex_copy(&base, a)) {
        ex_free(&acc);
        return set_err(err, line, col, "out of memory");
    }
    while (p > 0) {
        if (fmod(p, 2) == 1) {
            if (matmul(err, line, col, &acc, &base, &tmp))
                goto fail;
            ex_free(&acc);
            acc = tmp;
        }
        p = floor(p / 2);
        if (p > 0) {
            if (matmul(err, line, col, &base, &base, &tmp))
                goto fail;
            ex_free(&base);
            base = tmp;
        }
    }
    ex_free(&base);
    *out = acc;
    return 0;
fail:
    ex_free(&base);
    ex_free(&acc);
    return -1;
}

static int transpose(ExError *err, int line, int col, const ExVal *a, ExVal *out)
{
    if (val_new(err, line, col, a->cols, a->rows, out))
        return -1;
    for (int r = 0; r < a->rows; r++)
        for (int c = 0; c < a->cols; c++)
            out->v[(long)c * a->rows + r] = a->v[(long)r * a->cols + c];
    return 0;
}

enum { R_SUM, R_PROD, R_MIN, R_MAX };

/* sum/prod/min/max along dim (1 down the columns, 2 along the rows; 0: the
 * first dimension that is not 1, as MATLAB picks it). */
static int reduce(ExError *err, int line, int col, const ExVal *a, int dim, int kind, ExVal *out)
{
    static const double init[] = { 0, 1, NAN, NAN };
    if (dim == 0 && a->rows == 0 && a->cols == 0) {
        if (kind == R_MIN || kind == R_MAX) {
            *out = EMPTY;
            return 0;
        }
        if (val_new(err, line, col, 1, 1, out))
            return -1;
        out->v[0] = init[kind];
        return 0;
    }
    if (dim == 0)
        dim = a->rows != 1 ? 1 : 2;
    int len = dim == 1 ? a->rows : a->cols, cnt = dim == 1 ? a->cols : a->rows;
    if (len == 0 && (kind == R_MIN || kind == R_MAX)) {
        *out = EMPTY;
        return 0;
    }
    if (val_new(err, line, col, dim == 1 ? 1 : a->rows, dim == 1 ? a->cols : 1, out))
        return -1;
    for (int j = 0; j < cnt; j++) {
        double acc = init[kind];
        for (int i = 0; i < len; i++) {
            double x = dim == 1 ? a->v[(long)i * a->cols + j] : a->v[(long)j * a->cols + i];
            switch (kind) {
            case R_SUM: acc += x; break;
            case R_PROD: acc *= x; break;
            case R_MIN: if (!isnan(x) && (isnan(acc) || x < acc)) acc = x; break;
            case R_MAX: if (!isnan(x) && (isnan(acc) || x > acc)) acc = x; break;
            }
        }
        out->v[j] = acc;
    }
    return 0;
}

/*==== built-in functions and constants ====*/

typedef struct Ev {
    const ExScope *s;
    ExError *err;
} Ev;

typedef struct Builtin Builtin;
typedef int (*BuiltinFn)(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out);
struct Builtin {
    const char *name;
    int amin, amax;
    BuiltinFn fn;
    int tag;
};

static int b_fail(Ev *ev, const Node *at, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int b_fail(Ev *ev, const Node *at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    verr(ev->err, at->line, at->col, fmt, ap);
    va_end(ap);
    return -1;
}

/* Argument k (0-based) of b must be a scalar. */
static int scalar_arg(Ev *ev, const Node *at, const Builtin *b, const ExVal *a, int k, double *x)
{
    char d[32];
    if (numel(&a[k]) != 1)
        return b_fail(ev, at, "argument %d of '%s' must be a scalar, not %s", k + 1, b->name,
                      dimstr(d, sizeof d, &a[k]));
    *x = a[k].v[0];
    return 0;
}

/* Like scalar_arg, and a positive integer (a dimension number). */
static int dim_arg(Ev *ev, const Node *at, const Builtin *b, const ExVal *a, int k, int *dim)
{
    char d[32];
    double x;
    if (scalar_arg(ev, at, b, a, k, &x))
        return -1;
    if (!(x >= 1 && x <= 1e9 && x == floor(x)))
        return b_fail(ev, at, "argument %d of '%s' must be a positive integer dimension, not %s",
                      k + 1, b->name, numstr(d, sizeof d, x));
    *dim = (int)x;
    return 0;
}

enum { M_SQRT, M_SIN, M_COS, M_TAN, M_ASIN, M_ACOS, M_ATAN, M_SINH, M_COSH, M_TANH,
       M_EXP, M_LOG, M_LOG10, M_LOG2, M_ABS, M_SIGN, M_FLOOR, M_CEIL, M_ROUND, M_FIX };

static int fn_map1(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    char d[32];
    (void)na;
    long n = (long)a[0].rows * a[0].cols;
    for (long k = 0; k < n; k++) {
        double x = a[0].v[k];
        int bad = ((b->tag == M_SQRT || b->tag == M_LOG || b->tag == M_LOG10 ||
                    b->tag == M_LOG2) && x < 0) ||
                  ((b->tag == M_ASIN || b->tag == M_ACOS) && fabs(x) > 1);
        if (bad)
            return b_fail(ev, at, "%s(%s) would be complex (complex values are not supported)",
                          b->name, numstr(d, sizeof d, x));
    }
    /* the argument is ours: transform it in place */
    *out = a[0];
    a[0] = EMPTY;
    for (long k = 0; k < n; k++) {
        double x = out->v[k], y;
        switch (b->tag) {
        case M_SQRT: y = sqrt(x); break;
        case M_SIN: y = sin(x); break;
        case M_COS: y = cos(x); break;
        case M_TAN: y = tan(x); break;
        case M_ASIN: y = asin(x); break;
        case M_ACOS: y = acos(x); break;
        case M_ATAN: y = atan(x); break;
        case M_SINH: y = sinh(x); break;
        case M_COSH: y = cosh(x); break;
        case M_TANH: y = tanh(x); break;
        case M_EXP: y = exp(x); break;
        case M_LOG: y = log(x); break;
        case M_LOG10: y = log10(x); break;
        case M_LOG2: y = log2(x); break;
        case M_ABS: y = fabs(x); break;
        case M_SIGN: y = x > 0 ? 1 : x < 0 ? -1 : x; break;   /* keeps 0 and NaN */
        case M_FLOOR: y = floor(x); break;
        case M_CEIL: y = ceil(x); break;
        case M_ROUND: y = round(x); break;   /* halves away from zero, like MATLAB */
        default: y = trunc(x); break;        /* fix */
        }
        out->v[k] = y;
    }
    return 0;
}

static int fn_map2(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    (void)na;
    return elementwise(ev->err, at->line, at->col, b->tag, &a[0], &a[1], out);
}

/* min(v), max(v) reduce; min(a, b), max(a, b) compare element-wise. */
static int fn_minmax(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    if (na == 2)
        return elementwise(ev->err, at->line, at->col, b->tag == R_MIN ? OP_MIN : OP_MAX,
                           &a[0], &a[1], out);
    return reduce(ev->err, at->line, at->col, &a[0], 0, b->tag, out);
}

static int fn_sumprod(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    int dim = 0;
    if (na == 2 && dim_arg(ev, at, b, a, 1, &dim))
        return -1;
    if (dim > 2)   /* along a third dimension nothing is combined */
        return ex_copy(out, &a[0]) ? b_fail(ev, at, "out of memory") : 0;
    return reduce(ev->err, at->line, at->col, &a[0], dim, b->tag, out);
}

static int make_scalar(Ev *ev, const Node *at, double x, ExVal *out)
{
    if (val_new(ev->err, at->line, at->col, 1, 1, out))
        return -1;
    out->v[0] = x;
    return 0;
}

static int fn_numel(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    (void)na;
    double n = numel(&a[0]);
    if (b->tag == 1)   /* length: the longest dimension, 0 when empty */
        n = n == 0 ? 0 : (a[0].rows > a[0].cols ? a[0].rows : a[0].cols);
    return make_scalar(ev, at, n, out);
}

static int fn_size(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    if (na == 2) {
        int dim = 0;
        if (dim_arg(ev, at, b, a, 1, &dim))
            return -1;
        return make_scalar(ev, at, dim == 1 ? a[0].rows : dim == 2 ? a[0].cols : 1, out);
    }
    if (val_new(ev->err, at->line, at->col, 1, 2, out))
        return -1;
    out->v[0] = a[0].rows;
    out->v[1] = a[0].cols;
    return 0;
}

/* The size arguments of zeros/ones/eye/inf/...: (), (n), ([r c]), (r, c). */
static int size_args(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na,
                     double *r, double *c)
{
    double d[2] = { 1, 1 };
    char buf[32];
    if (na == 1) {
        double n = numel(&a[0]);
        if (n != 1 && n != 2)
            return b_fail(ev, at, "the size argument of '%s' must be a scalar or [rows cols], not %s",
                          b->name, dimstr(buf, sizeof buf, &a[0]));
        d[0] = a[0].v[0];
        d[1] = n == 2 ? a[0].v[1] : a[0].v[0];
    } else if (na == 2) {
        if (scalar_arg(ev, at, b, a, 0, &d[0]) || scalar_arg(ev, at, b, a, 1, &d[1]))
            return -1;
    }
    for (int k = 0; k < 2; k++) {
        if (isnan(d[k]) || d[k] != floor(d[k]))
            return b_fail(ev, at, "the sizes given to '%s' must be integers, not %s", b->name,
                          numstr(buf, sizeof buf, d[k]));
        if (d[k] < 0)
            d[k] = 0;
    }
    *r = d[0];
    *c = d[1];
    return 0;
}

enum { F_ZEROS, F_ONES, F_EYE, F_PI, F_E, F_INF, F_NAN, F_TRUE, F_FALSE, F_EPS };

static int fn_fill(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    static const double val[] = { 0, 1, 0, 3.14159265358979323846, 2.71828182845904523536,
                                  INFINITY, NAN, 1, 0, DBL_EPSILON };
    double r = 0, c = 0;
    if (size_args(ev, at, b, a, na, &r, &c) || val_new(ev->err, at->line, at->col, r, c, out))
        return -1;
    for (int i = 0; i < out->rows; i++)
        for (int j = 0; j < out->cols; j++)
            out->v[(long)i * out->cols + j] = b->tag == F_EYE ? (i == j) : val[b->tag];
    return 0;
}

static int fn_linspace(Ev *ev, const Node *at, const Builtin *b, ExVal *a, int na, ExVal *out)
{
    double x0 = 0, x1 = 0, n = 100;
    if (scalar_arg(ev, at, b, a, 0, &x0) || scalar_arg(ev, at, b, a, 1, &x1) ||
        (na == 3 && scalar_arg(ev, at, b, a, 2, &n)))
        return -1;
    if (isnan(n))
        return b_fail(ev, at, "the number of points of 'linspace' is NaN");
    n = n < 1 ? 0 : floor(n);
    if (val_new(ev->err, at->line, at->col, 1, n, out))
        return -1;
    for (int k = 0; k < out->cols; k++)
        out->v[k] = k == out->cols - 1 ? x1 : x0 + (x1 - x0) * k / (n - 1);
    return 0;
}

/* Sorted by name only for the reader; lookups are linear (the list is short). */
static const Builtin builtins[] = {
    { "Inf", 0, 2, fn_fill, F_INF },
    { "NaN", 0, 2, fn_fill, F_NAN },
    { "abs", 1, 1, fn_map1, M_ABS },
    { "acos", 1, 1, fn_map1, M_ACOS },
    { "asin", 1, 1, fn_map1, M_ASIN },
    { "atan", 1, 1, fn_map1, M_ATAN },
    { "atan2", 2, 2, fn_map2, OP_ATAN2 },
    { "ceil", 1, 1, fn_map1, M_CEIL },
    { "cos", 1, 1, fn_map1, M_COS },
    { "cosh", 1, 1, fn_map1, M_COSH },
    { "e", 0, 2, fn_fill, F_E },
    { "eps", 0, 2, fn_fill, F_EPS },
    { "exp", 1, 1, fn_map1, M_EXP },
    { "eye", 0, 2, fn_fill, F_EYE },
    { "false", 0, 2, fn_fill, F_FALSE },
    { "fix", 1, 1, fn_map1, M_FIX },
    { "floor", 1, 1, fn_map1, M_FLOOR },
    { "hypot", 2, 2, fn_map2, OP_HYPOT },
    { "inf", 0, 2, fn_fill, F_INF },
    { "length", 1, 1, fn_numel, 1 },
    { "linspace", 2, 3, fn_linspace, 0 },
    { "log", 1, 1, fn_map1, M_LOG },
    { "log10", 1, 1, fn_map1, M_LOG10 },
    { "log2", 1, 1, fn_map1, M_LOG2 },
    { "max", 1, 2, fn_minmax, R_MAX },
    { "min", 1, 2, fn_minmax, R_MIN },
    { "mod", 2, 2, fn_map2, OP_MOD },
    { "nan", 0, 2, fn_fill, F_NAN },
    { "numel", 1, 1, fn_numel, 0 },
    { "ones", 0, 2, fn_fill, F_ONES },
    { "pi", 0, 2, fn_fill, F_PI },
    { "prod", 1, 2, fn_sumprod, R_PROD },
    { "rem", 2, 2, fn_map2, OP_REM },
    { "round", 1, 1, fn_map1, M_ROUND },
    { "sign", 1, 1, fn_map1, M_SIGN },
    { "sin", 1, 1, fn_map1, M_SIN },
    { "sinh", 1, 1, fn_map1, M_SINH },
    { "size", 1, 2, fn_size, 0 },
    { "sqrt", 1, 1, fn_map1, M_SQRT },
    { "sum", 1, 2, fn_sumprod, R_SUM },
    { "tan", 1, 1, fn_map1, M_TAN },
    { "tanh", 1, 1, fn_map1, M_TANH },
    { "true", 0, 2, fn_fill, F_TRUE },
    { "zeros", 0, 2, fn_fill, F_ZEROS },
};
#define N_BUILTINS ((int)(sizeof builtins / sizeof builtins[0]))

static const Builtin *builtin_find(const char *name)
{
    for (int k = 0; k < N_BUILTINS; k++)
        if (strcmp(builtins[k].name, name) == 0)
            return &builtins[k];
    return NULL;
}

const char *ex_suggest(const ExScope *s, const char *name)
{
    int n = N_BUILTINS;
    for (const ExScope *p = s; p; p = p->parent)
        n += p->n;
    const char **cand = malloc((size_t)n * sizeof *cand);
    if (!cand || !name) {
        free(cand);
        return NULL;
    }
    int k = 0;
    for (const ExScope *p = s; p; p = p->parent)
        for (int j = 0; j < p->n; j++)
            cand[k++] = p->names[j];
    for (int j = 0; j < N_BUILTINS; j++)
        cand[k++] = builtins[j].name;
    const char *best = diag_nearest(name, cand, k);
    free(cand);
    return best;
}

/*==== evaluation ====*/

/* What `end` means inside the index being evaluated. */
typedef struct EndCtx {
    const ExVal *v;
    int pos, nargs;
} EndCtx;

static int eval(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out);

static int e_fail(Ev *ev, const Node *n, int at_start, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int e_fail(Ev *ev, const Node *n, int at_start, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    verr(ev->err, at_start ? n->sline : n->line, at_start ? n->scol : n->col, fmt, ap);
    va_end(ap);
    return -1;
}

static int unknown_name(Ev *ev, const Node *n)
{
    const char *hint = ex_suggest(ev->s, n->name);
    if (hint)
        return e_fail(ev, n, 0, "unknown name '%s' (did you mean '%s'?)", n->name, hint);
    return e_fail(ev, n, 0, "unknown name '%s'", n->name);
}

static int call_builtin(Ev *ev, const Node *n, const Builtin *b, const EndCtx *ec, ExVal *out)
{
    ExVal a[3] = { EMPTY, EMPTY, EMPTY };
    int na = n->kind == N_CALL ? n->nkid : 0, rc = -1;
    if (na < b->amin || na > b->amax) {
        if (b->amin == b->amax)
            return e_fail(ev, n, 0, "wrong number of arguments for '%s': expected %d, got %d",
                          b->name, b->amin, na);
        return e_fail(ev, n, 0, "wrong number of arguments for '%s': expected %d to %d, got %d",
                      b->name, b->amin, b->amax, na);
    }
    for (int k = 0; k < na; k++) {
        if (n->kid[k]->kind == N_ALL) {
            e_fail(ev, n->kid[k], 0, "':' alone is only allowed as an index, as in M(:, 1)");
            goto done;
        }
        if (eval(ev, n->kid[k], ec, &a[k]))
            goto done;
    }
    rc = b->fn(ev, n, b, a, na, out);
done:
    for (int k = 0; k < na; k++)
        ex_free(&a[k]);
    return rc;
}

/* One evaluated index argument: 0-based positions, or all of the dimension. */
typedef struct Idx {
    int   all;
    long  n;
    long *k;
    int   rows, cols;    /* shape of the index value */
    long  max;           /* largest position + 1 */
} Idx;

/* extent < 0: no bound check (assignment may grow the value). */
static int eval_index(Ev *ev, const Node *arg, const char *name, const ExVal *base, int pos,
                      int nargs, long extent, const char *what, Idx *ix)
{
    char d[32];
    memset(ix, 0, sizeof *ix);
    if (arg->kind == N_ALL) {
        ix->all = 1;
        return 0;
    }
    EndCtx ec = { base, pos, nargs };
    ExVal x;
    if (eval(ev, arg, &ec, &x))
        return -1;
    ix->n = (long)x.rows * x.cols;
    ix->rows = x.rows;
    ix->cols = x.cols;
    if (ix->n && !(ix->k = malloc((size_t)ix->n * sizeof *ix->k))) {
        ex_free(&x);
        return e_fail(ev, arg, 1, "out of memory");
    }
    for (long i = 0; i < ix->n; i++) {
        double v = x.v[i];
        if (!(v >= 1 && v <= 2147483647.0 && v == floor(v))) {
            e_fail(ev, arg, 1, "%s %s into '%s' is not a positive integer%s", what,
                   numstr(d, sizeof d, v), name,
                   v == 0 ? " (indices start at 1)" : "");
            goto fail;
        }
        if (extent >= 0 && v > (double)extent) {
            e_fail(ev, arg, 1, "%s %.0f out of range for '%s' (%s)", what, v, name,
                   dimstr(d, sizeof d, base));
            goto fail;
        }
        ix->k[i] = (long)v - 1;
        if ((long)v > ix->max)
            ix->max = (long)v;
    }
    ex_free(&x);
    return 0;
fail:
    ex_free(&x);
    free(ix->k);
    ix->k = NULL;
    return -1;
}

static long idx_count(const Idx *ix, long extent) { return ix->all ? extent : ix->n; }
static long idx_at(const Idx *ix, long i) { return ix->all ? i : ix->k[i]; }

static int check_nidx(Ev *ev, const Node *n)
{
    if (n->nkid > 2)
        return e_fail(ev, n->kid[2], 1, "too many indices for '%s' (at most 2 are supported)",
                      n->name);
    return 0;
}

/* name(i) or name(i, j) for a variable. */
static int index_read(Ev *ev, const Node *n, const ExVal *base, ExVal *out)
{
    Idx I, J;
    int rc = -1;
    if (n->nkid == 0)
        return ex_copy(out, base) ? e_fail(ev, n, 0, "out of memory") : 0;
    if (check_nidx(ev, n))
        return -1;
    if (n->nkid == 1) {
        long total = (long)base->rows * base->cols;
        if (eval_index(ev, n->kid[0], n->name, base, 0, 1, total, "index", &I))
            return -1;
        long cnt = idx_count(&I, total);
        /* a vector indexed by a vector keeps its orientation; otherwise the
         * result has the index's shape, and (:) makes a column */
        int base_vec = (base->rows == 1) != (base->cols == 1);
        int idx_vec = I.rows == 1 || I.cols == 1 || I.n == 0;
        double r = I.all ? cnt : base_vec && idx_vec ? (base->rows == 1 ? 1 : cnt) : I.rows;
        double c = I.all ? 1 : base_vec && idx_vec ? (base->rows == 1 ? cnt : 1) : I.cols;
        if (!val_new(ev->err, n->line, n->col, r, c, out)) {
            for (long i = 0; i < cnt; i++)
                out->v[i] = at_colmajor(base, idx_at(&I, i));
            rc = 0;
        }
        free(I.k);
        return rc;
    }
    if (eval_index(ev, n->kid[0], n->name, base, 0, 2, base->rows, "row index", &I))
        return -1;
    if (eval_index(ev, n->kid[1], n->name, base, 1, 2, base->cols, "column index", &J)) {
        free(I.k);
        return -1;
    }
    long nr = idx_count(&I, base->rows), nc = idx_count(&J, base->cols);
    if (!val_new(ev->err, n->line, n->col, nr, nc, out)) {
        for (long i = 0; i < nr; i++)
            for (long j = 0; j < nc; j++)
                out->v[i * nc + j] = base->v[idx_at(&I, i) * base->cols + idx_at(&J, j)];
        rc = 0;
    }
    free(I.k);
    free(J.k);
    return rc;
}

static int eval_name(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    const ExVal *v = ex_scope_get(ev->s, n->name);
    if (v) {
        if (n->kind == N_CALL)
            return index_read(ev, n, v, out);
        return ex_copy(out, v) ? e_fail(ev, n, 0, "out of memory") : 0;
    }
    const Builtin *b = builtin_find(n->name);
    if (b)
        return call_builtin(ev, n, b, ec, out);
    return unknown_name(ev, n);
}

/* Truth of a scalar operand of && and ||. */
static int truth(Ev *ev, const Node *n, const ExVal *x, int *t)
{
    char d[32];
    if (numel(x) != 1)
        return e_fail(ev, n, 0, "the operands of '%s' must be scalars, not %s", op_text[n->op],
                      dimstr(d, sizeof d, x));
    if (isnan(x->v[0]))
        return e_fail(ev, n, 0, "NaN cannot be used as a logical value in '%s'", op_text[n->op]);
    *t = x->v[0] != 0;
    return 0;
}

static int eval_shortcircuit(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    ExVal x;
    int t;
    if (eval(ev, n->kid[0], ec, &x))
        return -1;
    int rc = truth(ev, n, &x, &t);
    ex_free(&x);
    if (rc)
        return -1;
    if (t == (n->op == T_ANDAND)) {   /* the left side does not decide */
        if (eval(ev, n->kid[1], ec, &x))
            return -1;
        rc = truth(ev, n, &x, &t);
        ex_free(&x);
        if (rc)
            return -1;
    }
    return make_scalar(ev, n, t, out);
}

static int eval_binary(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    ExVal a, b;
    char d1[32], d2[32];
    int rc = -1;
    if (n->op == T_ANDAND || n->op == T_OROR)
        return eval_shortcircuit(ev, n, ec, out);
    if (eval(ev, n->kid[0], ec, &a))
        return -1;
    if (eval(ev, n->kid[1], ec, &b)) {
        ex_free(&a);
        return -1;
    }
    double na = numel(&a), nb = numel(&b);
    switch (n->op) {
    case T_STAR:
        if (na == 1 || nb == 1)
            rc = elementwise(ev->err, n->line, n->col, T_STAR, &a, &b, out);
        else
            rc = matmul(ev->err, n->line, n->col, &a, &b, out);
        break;
    case T_SLASH:
        if (nb == 1)
            rc = elementwise(ev->err, n->line, n->col, T_SLASH, &a, &b, out);
        else
            rc = e_fail(ev, n, 0, "matrix right division (%s / %s) is not supported: the divisor "
                        "of '/' must be a scalar (use './' for element-wise division)",
                        dimstr(d1, sizeof d1, &a), dimstr(d2, sizeof d2, &b));
        break;
    case T_BSLASH:
        if (na == 1)
            rc = elementwise(ev->err, n->line, n->col, T_BSLASH, &a, &b, out);
        else
            rc = e_fail(ev, n, 0, "matrix left division (%s \\ %s) is not supported: the left "
                        "operand of '\\' must be a scalar (use '.\\' for element-wise division)",
                        dimstr(d1, sizeof d1, &a), dimstr(d2, sizeof d2, &b));
        break;
    case T_CARET:
        if (na == 1 && nb == 1)
            rc = elementwise(ev->err, n->line, n->col, T_CARET, &a, &b, out);
        else if (nb != 1 || a.rows != a.cols)
            rc = e_fail(ev, n, 0, "'^' needs a square matrix and a scalar exponent, not %s ^ %s "
                        "(use '.^' for the element-wise power)",
                        dimstr(d1, sizeof d1, &a), dimstr(d2, sizeof d2, &b));
        else if (!(b.v[0] >= 0 && b.v[0] == floor(b.v[0])))
            rc = e_fail(ev, n, 0, "matrix power with the exponent %s is not supported (only "
                        "non-negative integers; use '.^' for the element-wise power)",
                        numstr(d1, sizeof d1, b.v[0]));
        else
            rc = matpow(ev->err, n->line, n->col, &a, b.v[0], out);
        break;
    default:
        rc = elementwise(ev->err, n->line, n->col, n->op, &a, &b, out);
        break;
    }
    ex_free(&a);
    ex_free(&b);
    return rc;
}

static int eval_unary(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    if (eval(ev, n->kid[0], ec, out))
        return -1;
    long cnt = (long)out->rows * out->cols;
    for (long k = 0; k < cnt; k++) {
        double x = out->v[k];
        if (n->op == T_MINUS) {
            out->v[k] = -x;
        } else if (n->op == T_NOT) {
            if (isnan(x)) {
                ex_free(out);
                return e_fail(ev, n, 0, "NaN cannot be used as a logical value in '~'");
            }
            out->v[k] = x == 0;
        }
    }
    return 0;
}

/* start:stop or start:step:stop, a row vector. */
static int eval_range(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    double b[3] = { 0, 0, 0 };
    char d[32], d2[32], d3[32];
    for (int k = 0; k < n->nkid; k++) {
        ExVal x;
        if (eval(ev, n->kid[k], ec, &x))
            return -1;
        if (numel(&x) != 1) {
            e_fail(ev, n->kid[k], 1, "the bounds and step of ':' must be scalars, not %s",
                   dimstr(d, sizeof d, &x));
            ex_free(&x);
            return -1;
        }
        b[k] = x.v[0];
        ex_free(&x);
    }
    double a = b[0], s = n->nkid == 3 ? b[1] : 1, z = n->nkid == 3 ? b[2] : b[1];
    if (isnan(a) || isnan(s) || isnan(z))
        return make_scalar(ev, n, NAN, out);
    if (s == 0 || (s > 0 && a > z) || (s < 0 && a < z))
        return val_new(ev->err, n->line, n->col, 1, 0, out);
    /* count with a tolerance, so 0:0.1:0.3 has four elements */
    double tol = 3 * DBL_EPSILON * fmax(fabs(a), fabs(z)) / fabs(s);
    double q = (z - a) / s, cnt = floor(q + tol) + 1;
    if (!isfinite(q) || cnt > MAX_ELEMS)
        return e_fail(ev, n, 0, "the range %s:%s:%s has too many elements",
                      numstr(d, sizeof d, a), numstr(d2, sizeof d2, s), numstr(d3, sizeof d3, z));
    if (val_new(ev->err, n->line, n->col, 1, cnt, out))
        return -1;
    long m = out->cols;
    /* the upper half counts back from the end, which is the exact bound
     * when the steps reach it (MATLAB does the same) */
    double last = fabs(a + (m - 1) * s - z) <= tol * fabs(s) ? z : a + (m - 1) * s;
    for (long k = 0; k < m; k++)
        out->v[k] = k < m / 2 ? a + k * s : last - (m - 1 - k) * s;
    return 0;
}

/* Concatenate m blocks side by side (horiz) or on top of each other; empty
 * blocks are skipped.  at[k] is where block k was written. */
static int concat(Ev *ev, const Node *const *at, ExVal *blk, int m, int horiz, ExVal *out)
{
    char d1[32], d2[32];
    if (m == 1) {   /* [x] is x, whatever its shape */
        *out = blk[0];
        blk[0] = EMPTY;
        return 0;
    }
    ExVal acc = { -1, 0, NULL };   /* shape so far */
    for (int k = 0; k < m; k++) {
        if (numel(&blk[k]) == 0)
            continue;
        int along = horiz ? blk[k].rows : blk[k].cols;
        if (acc.rows < 0) {
            acc.rows = horiz ? blk[k].rows : 0;
            acc.cols = horiz ? 0 : blk[k].cols;
        } else if (along != (horiz ? acc.rows : acc.cols)) {
            return e_fail(ev, at[k], 1, "incompatible sizes %s and %s for %s concatenation "
                          "(%s counts differ)", dimstr(d1, sizeof d1, &acc),
                          dimstr(d2, sizeof d2, &blk[k]), horiz ? "horizontal" : "vertical",
                          horiz ? "row" : "column");
        }
        if (horiz)
            acc.cols += blk[k].cols;
        else
            acc.rows += blk[k].rows;
        if ((double)acc.rows * acc.cols > MAX_ELEMS)
            return e_fail(ev, at[k], 1, "concatenation result is too large (limit %.0f elements)",
                          MAX_ELEMS);
    }
    if (acc.rows < 0) {
        *out = EMPTY;
        return 0;
    }
    if (val_new(ev->err, at[0]->sline, at[0]->scol, acc.rows, acc.cols, out))
        return -1;
    long off = 0;
    for (int k = 0; k < m; k++) {
        const ExVal *b = &blk[k];
        long nb = (long)b->rows * b->cols;
        if (!nb)
            continue;
        if (!horiz) {
            memcpy(out->v + off, b->v, (size_t)nb * sizeof *b->v);
            off += nb;
            continue;
        }
        for (int r = 0; r < b->rows; r++)
            memcpy(out->v + (long)r * out->cols + off, b->v + (long)r * b->cols,
                   (size_t)b->cols * sizeof *b->v);
        off += b->cols;
    }
    return 0;
}

static int eval_matrix(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    int rc = -1, first = 0, r = 0;
    if (n->nrow == 0) {
        *out = EMPTY;
        return 0;
    }
    ExVal *rows = calloc((size_t)n->nrow, sizeof *rows);
    const Node **row_at = calloc((size_t)n->nrow, sizeof *row_at);
    ExVal *el = calloc((size_t)n->nkid, sizeof *el);
    if (!rows || !row_at || !el) {
        e_fail(ev, n, 0, "out of memory");
        goto done;
    }
    for (r = 0; r < n->nrow; first += n->rowlen[r], r++) {
        const Node *const *kid = (const Node *const *)n->kid + first;
        for (int k = 0; k < n->rowlen[r]; k++)
            if (eval(ev, kid[k], ec, &el[first + k]))
                goto done;
        row_at[r] = kid[0];
        if (concat(ev, kid, el + first, n->rowlen[r], 1, &rows[r]))
            goto done;
    }
    rc = concat(ev, row_at, rows, n->nrow, 0, out);
done:
    for (int k = 0; el && k < n->nkid; k++)
        ex_free(&el[k]);
    for (int k = 0; rows && k < n->nrow; k++)
        ex_free(&rows[k]);
    free(el);
    free(rows);
    free(row_at);
    return rc;
}

static int eval(Ev *ev, const Node *n, const EndCtx *ec, ExVal *out)
{
    *out = EMPTY;
    switch (n->kind) {
    case N_NUM:
        return make_scalar(ev, n, n->num, out);
    case N_NAME:
    case N_CALL:
        return eval_name(ev, n, ec, out);
    case N_END:
        if (!ec)
            return e_fail(ev, n, 0, "'end' is only allowed inside an index, as in v(end)");
        return make_scalar(ev, n, ec->nargs == 1 ? numel(ec->v) : ec->pos == 0 ? ec->v->rows
                                                             : ec->v->cols, out);
    case N_ALL:
        return e_fail(ev, n, 0, "':' alone is only allowed as an index, as in M(:, 1)");
    case N_UNARY:
        return eval_unary(ev, n, ec, out);
    case N_TRANS: {
        ExVal a;
        if (eval(ev, n->kid[0], ec, &a))
            return -1;
        int rc = transpose(ev->err, n->line, n->col, &a, out);
        ex_free(&a);
        return rc;
    }
    case N_BINARY:
        return eval_binary(ev, n, ec, out);
    case N_RANGE:
        return eval_range(ev, n, ec, out);
    case N_MATRIX:
        return eval_matrix(ev, n, ec, out);
    }
    return e_fail(ev, n, 0, "internal error: unknown node");
}

/*==== assignment ====*/

/* v resized to r x c, keeping its elements in place and zero-filling. */
static int resize(Ev *ev, const Node *at, ExVal *v, long r, long c)
{
    ExVal nv;
    if (val_new(ev->err, at->line, at->col, r, c, &nv))
        return -1;
    for (long i = 0; i < r; i++)
        for (long j = 0; j < c; j++)
            nv.v[i * c + j] = i < v->rows && j < v->cols ? v->v[i * v->cols + j] : 0;
    ex_free(v);
    *v = nv;
    return 0;
}

/* name(i) = rhs or name(i, j) = rhs, growing the variable as MATLAB does. */
static int assign_indexed(Ev *ev, ExScope *s, const Node *lhs, const ExVal *rhs)
{
    const char *name = lhs->name;
    const ExVal *cur = ex_scope_get(s, name);
    ExVal v = EMPTY;
    Idx I = { 0 }, J = { 0 };
    char d[32];
    int rc = -1, own = -1;
    double nr = numel(rhs);
    if (lhs->nkid == 0)
        return e_fail(ev, lhs, 0, "an index is needed in '%s() = ...'", name);
    if (check_nidx(ev, lhs))
        return -1;
    /* indices first: they may read the variable itself, as in v(v(1)) = 0 */
    if (eval_index(ev, lhs->kid[0], name, cur ? cur : &EMPTY, 0, lhs->nkid, -1,
                   lhs->nkid == 1 ? "index" : "row index", &I) ||
        (lhs->nkid == 2 && eval_index(ev, lhs->kid[1], name, cur ? cur : &EMPTY, 1, 2, -1,
                                      "column index", &J)))
        goto done;
    /* a variable of this scope is changed in place (no copy per statement);
     * one of a parent scope is copied into this one */
    own = scope_find(s, name);
    if (own >= 0) {
        v = s->vals[own];
        s->vals[own] = EMPTY;
    } else if (cur && ex_copy(&v, cur)) {
        e_fail(ev, lhs, 0, "out of memory");
        goto done;
    }
    if (lhs->nkid == 1) {
        long total = (long)v.rows * v.cols, cnt = idx_count(&I, total);
        if (nr == 0 && cnt > 0) {
            e_fail(ev, lhs, 0, "deleting elements with '%s(...) = []' is not supported", name);
            goto done;
        }
        if (nr != 1 && nr != cnt) {
            e_fail(ev, lhs, 0, "cannot assign %s to %ld element%s of '%s'",
                   dimstr(d, sizeof d, rhs), cnt, cnt == 1 ? "" : "s", name);
            goto done;
        }
        if (!I.all && I.max > total) {
            if (v.rows > 1 && v.cols > 1) {
                e_fail(ev, lhs->kid[0], 1, "index %ld out of range for '%s' (%s): a matrix cannot "
                       "grow through a linear index", I.max, name, dimstr(d, sizeof d, &v));
                goto done;
            }
            int col_vec = v.cols == 1 && v.rows > 1;
            if (resize(ev, lhs, &v, col_vec ? I.max : 1, col_vec ? 1 : I.max))
                goto done;
        }
        for (long i = 0; i < cnt; i++) {
            long k = idx_at(&I, i);
            v.v[(k % v.rows) * v.cols + k / v.rows] = nr == 1 ? rhs->v[0] : at_colmajor(rhs, i);
        }
    } else {
        /* M(:, j) on an empty M takes its extent from the right side */
        long ni = I.all ? (v.rows ? v.rows : nr == 1 ? 1 : rhs->rows) : I.n;
        long nj = J.all ? (v.cols ? v.cols : nr == 1 ? 1 : rhs->cols) : J.n;
        long cnt = ni * nj;
        if (nr == 0 && cnt > 0) {
            e_fail(ev, lhs, 0, "deleting elements with '%s(...) = []' is not supported", name);
            goto done;
        }
        if (nr != 1 && nr != cnt) {
            e_fail(ev, lhs, 0, "cannot assign %s to %ldx%ld elements of '%s'",
                   dimstr(d, sizeof d, rhs), ni, nj, name);
            goto done;
        }
        long r = I.all ? ni : I.max, c = J.all ? nj : J.max;
        if (r < v.rows)
            r = v.rows;
        if (c < v.cols)
            c = v.cols;
        if ((r != v.rows || c != v.cols) && resize(ev, lhs, &v, r, c))
            goto done;
        for (long j = 0; j < nj; j++)
            for (long i = 0; i < ni; i++)
                v.v[idx_at(&I, i) * v.cols + idx_at(&J, j)] =
                    nr == 1 ? rhs->v[0] : at_colmajor(rhs, j * ni + i);
    }
    if (scope_put(s, name, &v)) {
        e_fail(ev, lhs, 0, "out of memory");
        goto done;
    }
    own = -1;   /* stored: nothing to put back */
    rc = 0;
done:
    if (own >= 0)
        s->vals[own] = v;   /* a failed assignment leaves the variable as it was */
    else
        ex_free(&v);
    free(I.k);
    free(J.k);
    return rc;
}

/*==== public entry points ====*/

int ex_eval(const ExScope *s, const char *text, ExVal *out, ExError *err)
{
    ExError dummy;
    Tok *t;
    if (!err)
        err = &dummy;
    err->msg[0] = 0;
    err->line = err->col = 0;
    *out = EMPTY;
    if (!text)
        return set_err(err, 1, 1, "no expression");
    if (lex_all(text, &t, err))
        return -1;
    Parser P = { t, 0, text, err, NULL, 0, 0, 0 };
    int rc = -1;
    while (CUR(&P)->k == T_NL)
        P.pos++;
    if (CUR(&P)->k == T_EOF) {
        set_err(err, CUR(&P)->line, CUR(&P)->col, "empty expression");
        goto done;
    }
    Node *n = parse_expr(&P);
    if (!n)
        goto done;
    while (CUR(&P)->k == T_SEMI || CUR(&P)->k == T_NL)   /* "0.014;" as in a script */
        P.pos++;
    if (CUR(&P)->k != T_EOF) {
        p_unexpected(&P, CUR(&P), CUR(&P)->k == T_ASSIGN ? " (use '==' to compare)" : NULL);
        goto done;
    }
    Ev ev = { s, err };
    rc = eval(&ev, n, NULL, out);
done:
    arena_free(&P.A);
    free(t);
    return rc;
}

static int is_sep(int k) { return k == T_NL || k == T_SEMI || k == T_COMMA || k == T_EOF; }

int ex_run(ExScope *s, const char *text, ExError *err)
{
    static const char *const keywords[] = {
        "if", "else", "elseif", "for", "parfor", "while", "switch", "case", "otherwise",
        "function", "try", "catch", "global", "persistent", "return", "break", "continue", "end",
    };
    ExError dummy;
    Tok *t;
    if (!err)
        err = &dummy;
    err->msg[0] = 0;
    err->line = err->col = 0;
    if (!s || !text)
        return set_err(err, 1, 1, "no scope or no script");
    if (lex_all(text, &t, err))
        return -1;
    Parser P = { t, 0, text, err, NULL, 0, 0, 0 };
    Ev ev = { s, err };
    int rc = 0;
    for (;;) {
        while (CUR(&P)->k != T_EOF && is_sep(CUR(&P)->k))
            P.pos++;
        const Tok *t0 = CUR(&P);
        if (t0->k == T_EOF)
            break;
        rc = -1;
        if (t0->k == T_NAME)
            for (size_t k = 0; k < sizeof keywords / sizeof keywords[0]; k++)
                if ((size_t)t0->len == strlen(keywords[k]) &&
                    memcmp(text + t0->off, keywords[k], (size_t)t0->len) == 0) {
                    set_err(err, t0->line, t0->col, "'%s' statements are not supported: "
                            "expected 'name = expression'", keywords[k]);
                    goto done;
                }
        if (t0->k != T_NAME) {
            set_err(err, t0->line, t0->col, "expected 'name = expression'");
            goto done;
        }
        P.pos++;
        Node *lhs = node_new(&P, N_NAME, t0);
        if (!lhs || !(lhs->name = tok_name(&P, t0)))
            goto done;
        if (CUR(&P)->k == T_LP && !parse_args(&P, lhs))
            goto done;
        if (CUR(&P)->k != T_ASSIGN) {
            set_err(err, t0->line, t0->col, "expected 'name = expression'");
            goto done;
        }
        P.pos++;
        Node *rhs = parse_expr(&P);
        if (!rhs)
            goto done;
        if (!is_sep(CUR(&P)->k)) {
            p_unexpected(&P, CUR(&P), " (statements end at ';', ',' or a new line)");
            goto done;
        }
        ExVal v;
        if (eval(&ev, rhs, NULL, &v))
            goto done;
        if (lhs->kind == N_CALL) {
            int r = assign_indexed(&ev, s, lhs, &v);
            ex_free(&v);
            if (r)
                goto done;
        } else if (scope_put(s, lhs->name, &v)) {
            ex_free(&v);
            set_err(err, t0->line, t0->col, "out of memory");
            goto done;
        }
        arena_free(&P.A);   /* each statement's tree is done with */
        rc = 0;
    }
done:
    arena_free(&P.A);
    free(t);
    return rc;
}
