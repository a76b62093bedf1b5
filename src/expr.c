/* expr.c: the MATLAB-compatible expression language of parameters and init
 * scripts (DESIGN.md section 3).  A lexer turns the text into tokens, a
 * recursive-descent parser builds a small tree per expression or statement
 * (arena-allocated, freed at once), and a tree walker evaluates it over real
 * matrices.  A tree rather than direct evaluation lets `&&`/`||` skip their
 * right side and lets `end` be resolved against the value being indexed.
 * Storage is row-major (ExVal); linear indexing and reductions follow
 * MATLAB's column-major meaning.  Values, scopes, the operations on
 * values and the built-in functions are in expr_fn.c (shared: expr_int.h).
 * SPDX-License-Identifier: MIT */
#include "expr_int.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Nesting limits keep parser and evaluator recursion far from the stack's end. */
#define MAX_PARSE_DEPTH 200
#define MAX_TREE_DEPTH  1000

static int is_blank(int c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/*==== lexer ====*/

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
            return exi_set_err(L->err, L->line, (int)(off - L->bol) + 1, "out of memory");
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
            return exi_set_err(L->err, line0, col0,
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
            return exi_set_err(L->err, L->line, col,
                               "malformed number '%.*s': the exponent needs digits",
                               (int)(k - i), s + i);
        for (j = k; is_digit((unsigned char)s[j]); j++)
            ;
    }
    char buf[256];
    if (j - i >= sizeof buf)
        return exi_set_err(L->err, L->line, col, "number too long");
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
        return exi_set_err(L->err, L->line, col, "unexpected '.'");
    case '=': if (d == '=') { *len = 2; return T_EQ; } return T_ASSIGN;
    case '~':
    case '!': if (d == '=') { *len = 2; return T_NE; } return T_NOT;
    case '<': if (d == '=') { *len = 2; return T_LE; } return T_LT;
    case '>': if (d == '=') { *len = 2; return T_GE; } return T_GT;
    case '&': if (d == '&') { *len = 2; return T_ANDAND; } return T_AND;
    case '|': if (d == '|') { *len = 2; return T_OROR; } return T_OR;
    case '"': return exi_set_err(L->err, L->line, col, "strings are not supported");
    case '{':
    case '}': return exi_set_err(L->err, L->line, col,
                                 "unexpected character '%c' (cell arrays are not supported)", c);
    }
    if ((unsigned char)c >= 0x20 && (unsigned char)c < 0x7f)
        return exi_set_err(L->err, L->line, col, "unexpected character '%c'", c);
    return exi_set_err(L->err, L->line, col, "unexpected byte 0x%02X", (unsigned char)c);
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
    exi_set_err(P->err, t->line, t->col, "unexpected %s%s", d, hint ? hint : "");
    return NULL;
}

static void *p_expected(Parser *P, const char *what, const Tok *t)
{
    char d[64];
    tok_desc(P, t, d, sizeof d);
    exi_set_err(P->err, t->line, t->col, "expected '%s' but found %s", what, d);
    return NULL;
}

static void *p_oom(Parser *P, const Tok *t)
{
    exi_set_err(P->err, t->line, t->col, "out of memory");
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
        exi_set_err(P->err, t->line, t->col, "expression is too deeply nested");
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
                exi_set_err(P->err, t->line, t->col,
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
        exi_set_err(P->err, t->line, t->col, "strings are not supported");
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
        exi_set_err(P->err, t->line, t->col, "expression is too deeply nested");
        return -1;
    }
    return 0;
}

/* Unary signs (+ - ~) before an operand that `next` parses. */
typedef Node *(*ParseFn)(Parser *P);

static Node *parse_signs(Parser *P, ParseFn next)
{
    const Tok *t = CUR(P);
    if (t->k != T_PLUS && t->k != T_MINUS && t->k != T_NOT)
        return next(P);
    if (enter(P))
        return NULL;
    P->pos++;
    Node *x = parse_signs(P, next);
    P->depth--;
    return x ? node_op(P, N_UNARY, t, x, NULL) : NULL;
}

/* The operand of ^ and .^ may carry unary signs: 2^-1, a.^-b. */
static Node *parse_pow_operand(Parser *P) { return parse_signs(P, parse_primary); }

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

static Node *parse_unary(Parser *P) { return parse_signs(P, parse_postfix); }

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
    exi_verr(ev->err, at_start ? n->sline : n->line, at_start ? n->scol : n->col, fmt, ap);
    va_end(ap);
    return -1;
}

/* Count n elements as held while a sibling is evaluated (release() undoes it);
 * -1 when the evaluation would hold more than MAX_HELD at once. */
static int hold(Ev *ev, const Node *at, double n)
{
    if (ev->held + n > MAX_HELD)
        return e_fail(ev, at, 1, "expression is too large: its intermediate results would hold "
                      "more than %.0f elements at once", MAX_HELD);
    ev->held += n;
    return 0;
}

static void release(Ev *ev, double n) { ev->held -= n; }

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
    double held = 0;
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
        if (k + 1 < na) {
            if (hold(ev, n->kid[k], numel(&a[k])))
                goto done;
            held += numel(&a[k]);
        }
    }
    rc = b->fn(ev, n, b, a, na, out);
done:
    release(ev, held);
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
                   exi_numstr(d, sizeof d, v), name,
                   v == 0 ? " (indices start at 1)" : "");
            goto fail;
        }
        if (extent >= 0 && v > (double)extent) {
            e_fail(ev, arg, 1, "%s %.0f out of range for '%s' (%s)", what, v, name,
                   exi_dimstr(d, sizeof d, base));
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
        if (!exi_val_new(ev->err, n->line, n->col, r, c, out)) {
            for (long i = 0; i < cnt; i++)
                out->v[i] = at_colmajor(base, idx_at(&I, i));
            rc = 0;
        }
        free(I.k);
        return rc;
    }
    if (eval_index(ev, n->kid[0], n->name, base, 0, 2, base->rows, "row index", &I))
        return -1;
    if (hold(ev, n->kid[0], (double)I.n)) {
        free(I.k);
        return -1;
    }
    rc = eval_index(ev, n->kid[1], n->name, base, 1, 2, base->cols, "column index", &J);
    release(ev, (double)I.n);
    if (rc) {
        free(I.k);
        return -1;
    }
    rc = -1;
    long nr = idx_count(&I, base->rows), nc = idx_count(&J, base->cols);
    if (!exi_val_new(ev->err, n->line, n->col, nr, nc, out)) {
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
    const Builtin *b = exi_builtin_find(n->name);
    if (b)
        return call_builtin(ev, n, b, ec, out);
    return unknown_name(ev, n);
}

/* Truth of a scalar operand of && and ||. */
static int truth(Ev *ev, const Node *n, const ExVal *x, int *t)
{
    char d[32];
    if (numel(x) != 1)
        return e_fail(ev, n, 0, "the operands of '%s' must be scalars, not %s", exi_op_text[n->op],
                      exi_dimstr(d, sizeof d, x));
    if (isnan(x->v[0]))
        return e_fail(ev, n, 0, "NaN cannot be used as a logical value in '%s'",
                      exi_op_text[n->op]);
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
    return exi_make_scalar(ev, n, t, out);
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
    double na = numel(&a);
    if (hold(ev, n->kid[0], na)) {
        ex_free(&a);
        return -1;
    }
    rc = eval(ev, n->kid[1], ec, &b);
    release(ev, na);
    if (rc) {
        ex_free(&a);
        return -1;
    }
    rc = -1;
    double nb = numel(&b);
    switch (n->op) {
    case T_STAR:
        if (na == 1 || nb == 1)
            rc = exi_elementwise(ev->err, n->line, n->col, T_STAR, &a, &b, out);
        else
            rc = exi_matmul(ev->err, n->line, n->col, &a, &b, out);
        break;
    case T_SLASH:
        if (nb == 1)
            rc = exi_elementwise(ev->err, n->line, n->col, T_SLASH, &a, &b, out);
        else
            rc = e_fail(ev, n, 0, "matrix right division (%s / %s) is not supported: the divisor "
                        "of '/' must be a scalar (use './' for element-wise division)",
                        exi_dimstr(d1, sizeof d1, &a), exi_dimstr(d2, sizeof d2, &b));
        break;
    case T_BSLASH:
        if (na == 1)
            rc = exi_elementwise(ev->err, n->line, n->col, T_BSLASH, &a, &b, out);
        else
            rc = e_fail(ev, n, 0, "matrix left division (%s \\ %s) is not supported: the left "
                        "operand of '\\' must be a scalar (use '.\\' for element-wise division)",
                        exi_dimstr(d1, sizeof d1, &a), exi_dimstr(d2, sizeof d2, &b));
        break;
    case T_CARET:
        if (na == 1 && nb == 1)
            rc = exi_elementwise(ev->err, n->line, n->col, T_CARET, &a, &b, out);
        else if (nb != 1 || a.rows != a.cols)
            rc = e_fail(ev, n, 0, "'^' needs a square matrix and a scalar exponent, not %s ^ %s "
                        "(use '.^' for the element-wise power)",
                        exi_dimstr(d1, sizeof d1, &a), exi_dimstr(d2, sizeof d2, &b));
        else if (!(b.v[0] >= 0 && b.v[0] == floor(b.v[0]) && isfinite(b.v[0])))
            rc = e_fail(ev, n, 0, "matrix power with the exponent %s is not supported (only "
                        "non-negative integers; use '.^' for the element-wise power)",
                        exi_numstr(d1, sizeof d1, b.v[0]));
        else
            rc = exi_matpow(ev->err, n->line, n->col, &a, b.v[0], out);
        break;
    default:
        rc = exi_elementwise(ev->err, n->line, n->col, n->op, &a, &b, out);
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
                   exi_dimstr(d, sizeof d, &x));
            ex_free(&x);
            return -1;
        }
        b[k] = x.v[0];
        ex_free(&x);
    }
    double a = b[0], s = n->nkid == 3 ? b[1] : 1, z = n->nkid == 3 ? b[2] : b[1];
    if (isnan(a) || isnan(s) || isnan(z))
        return exi_make_scalar(ev, n, NAN, out);
    if (s == 0 || (s > 0 && a > z) || (s < 0 && a < z))
        return exi_val_new(ev->err, n->line, n->col, 1, 0, out);
    /* count with a tolerance, so 0:0.1:0.3 has four elements; at most half a
     * step, or huge bounds with a small step (1e308:1e308) would count a
     * rounding error of many steps as elements */
    double tol = fmin(3 * DBL_EPSILON * fmax(fabs(a), fabs(z)) / fabs(s), 0.5);
    double q = (z - a) / s, cnt = floor(q + tol) + 1;
    if (!isfinite(q) || cnt > MAX_ELEMS)
        return e_fail(ev, n, 0, "the range %s:%s:%s has too many elements",
                      exi_numstr(d, sizeof d, a), exi_numstr(d2, sizeof d2, s),
                      exi_numstr(d3, sizeof d3, z));
    if (exi_val_new(ev->err, n->line, n->col, 1, cnt, out))
        return -1;
    long m = out->cols;
    /* the upper half counts back from the end, which is the exact bound
     * when the steps reach it (MATLAB does the same) */
    double last = m == 1 ? a : fabs(a + (m - 1) * s - z) <= tol * fabs(s) ? z : a + (m - 1) * s;
    /* k == m - 1 is set directly: 0 * s is NaN for an infinite step (1:inf:5) */
    for (long k = 0; k < m; k++)
        out->v[k] = k < m / 2 ? a + k * s : k == m - 1 ? last : last - (m - 1 - k) * s;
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
                          "(%s counts differ)", exi_dimstr(d1, sizeof d1, &acc),
                          exi_dimstr(d2, sizeof d2, &blk[k]), horiz ? "horizontal" : "vertical",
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
    if (exi_val_new(ev->err, at[0]->sline, at[0]->scol, acc.rows, acc.cols, out))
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
    double total = 0;   /* the result holds every element: stop before holding too many */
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
        for (int k = 0; k < n->rowlen[r]; k++) {
            if (eval(ev, kid[k], ec, &el[first + k]))
                goto done;
            if (total + numel(&el[first + k]) > MAX_ELEMS) {
                e_fail(ev, kid[k], 1, "concatenation result is too large (limit %.0f elements)",
                       MAX_ELEMS);
                goto done;
            }
            if (hold(ev, kid[k], numel(&el[first + k])))
                goto done;
            total += numel(&el[first + k]);
        }
        row_at[r] = kid[0];
        if (concat(ev, kid, el + first, n->rowlen[r], 1, &rows[r]))
            goto done;
    }
    rc = concat(ev, row_at, rows, n->nrow, 0, out);
done:
    release(ev, total);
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
        return exi_make_scalar(ev, n, n->num, out);
    case N_NAME:
    case N_CALL:
        return eval_name(ev, n, ec, out);
    case N_END:
        if (!ec)
            return e_fail(ev, n, 0, "'end' is only allowed inside an index, as in v(end)");
        return exi_make_scalar(ev, n, ec->nargs == 1 ? numel(ec->v) : ec->pos == 0 ? ec->v->rows
                                                             : ec->v->cols, out);
    case N_ALL:
        return e_fail(ev, n, 0, "':' alone is only allowed as an index, as in M(:, 1)");
    case N_UNARY:
        return eval_unary(ev, n, ec, out);
    case N_TRANS: {
        ExVal a;
        if (eval(ev, n->kid[0], ec, &a))
            return -1;
        int rc = exi_transpose(ev->err, n->line, n->col, &a, out);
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
    if (exi_val_new(ev->err, at->line, at->col, r, c, &nv))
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
                   lhs->nkid == 1 ? "index" : "row index", &I))
        goto done;
    if (lhs->nkid == 2) {
        if (hold(ev, lhs->kid[0], (double)I.n))
            goto done;
        int jrc = eval_index(ev, lhs->kid[1], name, cur ? cur : &EMPTY, 1, 2, -1,
                             "column index", &J);
        release(ev, (double)I.n);
        if (jrc)
            goto done;
    }
    /* a variable of this scope is changed in place (no copy per statement);
     * one of a parent scope is copied into this one */
    own = exi_scope_find(s, name);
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
                   exi_dimstr(d, sizeof d, rhs), cnt, cnt == 1 ? "" : "s", name);
            goto done;
        }
        if (!I.all && I.max > total) {
            if (v.rows > 1 && v.cols > 1) {
                e_fail(ev, lhs->kid[0], 1, "index %ld out of range for '%s' (%s): a matrix cannot "
                       "grow through a linear index", I.max, name, exi_dimstr(d, sizeof d, &v));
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
        /* repeated indices can ask for more writes than the value has elements */
        if ((double)ni * nj > MAX_ELEMS) {
            e_fail(ev, lhs, 0, "indexed assignment to %ldx%ld elements of '%s' is too large "
                   "(limit %.0f elements)", ni, nj, name, MAX_ELEMS);
            goto done;
        }
        if (nr == 0 && cnt > 0) {
            e_fail(ev, lhs, 0, "deleting elements with '%s(...) = []' is not supported", name);
            goto done;
        }
        if (nr != 1 && nr != cnt) {
            e_fail(ev, lhs, 0, "cannot assign %s to %ldx%ld elements of '%s'",
                   exi_dimstr(d, sizeof d, rhs), ni, nj, name);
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
    if (exi_scope_put(s, name, &v)) {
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

struct ExiTree {
    Tok      *t;
    ArenaBlk *A;
};

void exi_tree_free(ExiTree *x)
{
    if (!x)
        return;
    arena_free(&x->A);
    free(x->t);
    free(x);
}

ExiTree *exi_parse(const char *text, const Node **root, ExError *err)
{
    Tok *t;
    err->msg[0] = 0;
    err->line = err->col = 0;
    *root = NULL;
    if (!text) {
        exi_set_err(err, 1, 1, "no expression");
        return NULL;
    }
    if (lex_all(text, &t, err))
        return NULL;
    ExiTree *x = malloc(sizeof *x);
    if (!x) {
        free(t);
        exi_set_err(err, 1, 1, "out of memory");
        return NULL;
    }
    Parser P = { t, 0, text, err, NULL, 0, 0, 0 };
    Node *n = NULL;
    while (CUR(&P)->k == T_NL)
        P.pos++;
    if (CUR(&P)->k == T_EOF)
        exi_set_err(err, CUR(&P)->line, CUR(&P)->col, "empty expression");
    else if ((n = parse_expr(&P))) {
        while (CUR(&P)->k == T_SEMI || CUR(&P)->k == T_NL)   /* "0.014;" as in a script */
            P.pos++;
        if (CUR(&P)->k != T_EOF) {
            p_unexpected(&P, CUR(&P), CUR(&P)->k == T_ASSIGN ? " (use '==' to compare)" : NULL);
            n = NULL;
        }
    }
    x->t = t;
    x->A = P.A;
    if (!n) {
        exi_tree_free(x);
        return NULL;
    }
    *root = n;
    return x;
}

int exi_eval_node(const ExScope *s, const Node *n, long end_n, ExVal *out, ExError *err)
{
    Ev ev = { s, err, 0 };
    ExVal extent = { 1, (int)end_n, NULL };   /* only its size is read, by `end` */
    EndCtx ec = { &extent, 0, 1 };
    return eval(&ev, n, end_n >= 0 ? &ec : NULL, out);
}

int ex_eval(const ExScope *s, const char *text, ExVal *out, ExError *err)
{
    ExError dummy;
    const Node *n;
    if (!err)
        err = &dummy;
    *out = EMPTY;
    ExiTree *x = exi_parse(text, &n, err);
    if (!x)
        return -1;
    int rc = exi_eval_node(s, n, -1, out, err);
    exi_tree_free(x);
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
        return exi_set_err(err, 1, 1, "no scope or no script");
    if (lex_all(text, &t, err))
        return -1;
    Parser P = { t, 0, text, err, NULL, 0, 0, 0 };
    Ev ev = { s, err, 0 };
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
                    exi_set_err(err, t0->line, t0->col, "'%s' statements are not supported: "
                                "expected 'name = expression'", keywords[k]);
                    goto done;
                }
        if (t0->k != T_NAME) {
            exi_set_err(err, t0->line, t0->col, "expected 'name = expression'");
            goto done;
        }
        P.pos++;
        Node *lhs = node_new(&P, N_NAME, t0);
        if (!lhs || !(lhs->name = tok_name(&P, t0)))
            goto done;
        if (CUR(&P)->k == T_LP && !parse_args(&P, lhs))
            goto done;
        if (CUR(&P)->k != T_ASSIGN) {
            exi_set_err(err, t0->line, t0->col, "expected 'name = expression'");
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
        } else if (exi_scope_put(s, lhs->name, &v)) {
            ex_free(&v);
            exi_set_err(err, t0->line, t0->col, "out of memory");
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
