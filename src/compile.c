/* compile.c: Diagram -> Model.  Evaluates the workspace (init script,
 * variables, --set), flattens subsystems into one list of blocks with
 * hierarchical names, evaluates parameters against each block's ParamSpec
 * table, connects signals and physical nodes, infers widths, sets blocks up,
 * builds the networks (net.c) and sorts by direct feedthrough.
 * The simulation itself is sim.c.
 * SPDX-License-Identifier: MIT */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "names.h"
#include "net.h"
#include "registry.h"

/*---- small helpers ----*/

static char *xstrdup(const char *s) { return s ? strdup(s) : NULL; }

static char *joinpath(const char *prefix, const char *name)
{
    size_t n = strlen(prefix) + strlen(name) + 1;
    char *p = malloc(n);
    if (p)
        snprintf(p, n, "%s%s", prefix, name);
    return p;
}

/*---- compile context ----*/

typedef struct Sub {          /* one Subsystem instance */
    Diagram *g;               /* its contents            */
    char    *prefix;          /* "Drive/"                */
    ExScope *scope;
} Sub;

typedef struct Cx {
    Model    *m;
    DiagList *d;
    const SetArg *set; int n_set;
    unsigned char *set_used;
    int       cap_blk;
    ExScope **bscope;         /* per block: scope its parameters are evaluated in */
    DgBlock **bsrc;           /* per block: its source in the diagram */
    Names     paths;          /* block path -> index in m->blk */
    Sub      *sub; int n_sub, cap_sub;
    int      *pkey0;          /* per block: first physical key (-1 none) */
    int       n_keys;
    int       oom;            /* out of memory was reported */
} Cx;

/* Out of memory: said once; what follows would only be its consequences,
 * so err_at and berr say nothing more.  Returns -1. */
static int nomem(Cx *cx)
{
    if (!cx->oom)
        diag_err(cx->d, cx->m->dg->file, 0, 0, "out of memory while compiling the model");
    cx->oom = 1;
    return -1;
}

static void err_at(Cx *cx, const char *file, DgLoc l, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void err_at(Cx *cx, const char *file, DgLoc l, const char *fmt, ...)
{
    char msg[1400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (!cx->oom)
        diag_err(cx->d, file, l.line, l.col, "%s", msg);
}

static void berr(Cx *cx, const BlockCtx *b, DgLoc l, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void berr(Cx *cx, const BlockCtx *b, DgLoc l, const char *fmt, ...)
{
    char msg[1200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (!l.line)
        l = b->loc;
    if (!cx->oom)
        diag_err(cx->d, b->file, l.line, l.col, "block '%s' (blocks[%d]): %s", b->path, b->index, msg);
}

/*---- values: JSON or text -> ExVal ----*/

/* Position of a character inside a JSON string value (approximate when the
 * string holds escapes): the value's column plus the opening quote. */
static DgLoc inner_loc(DgLoc at, const ExError *e)
{
    DgLoc l = at;
    if (!at.line)
        return l;
    if (e->line <= 1)
        l.col = at.col + e->col;
    else {
        l.line = at.line + e->line - 1;
        l.col = e->col;
    }
    return l;
}

/* A JSON number, bool, string expression, or (nested) array of numbers or
 * expressions -> matrix.  `what` names the value in messages. */
static int json_to_val(Cx *cx, const ExScope *s, json_t *j, const char *file, DgLoc at,
                       const char *what, ExVal *out)
{
    memset(out, 0, sizeof *out);
    if (json_is_number(j) || json_is_boolean(j) || json_is_null(j)) {
        if (!(out->v = malloc(sizeof(double))))
            return nomem(cx);
        out->rows = out->cols = 1;
        out->v[0] = json_is_null(j) ? NAN : json_is_boolean(j) ? (json_is_true(j) ? 1 : 0)
                                                                : json_number_value(j);
        return 0;
    }
    if (json_is_string(j)) {
        ExError e;
        if (ex_eval(s, json_string_value(j), out, &e) == 0)
            return 0;
        if (strcmp(e.msg, "out of memory") == 0)
            return nomem(cx);
        err_at(cx, file, inner_loc(at, &e), "%s: %s", what, e.msg);
        return -1;
    }
    if (json_is_array(j)) {
        size_t n = json_array_size(j);
        if (n == 0)
            return 0;
        int nested = json_is_array(json_array_get(j, 0));
        int rows = nested ? (int)n : 1;
        int cols = nested ? (int)json_array_size(json_array_get(j, 0)) : (int)n;
        if (!(out->v = calloc((size_t)rows * (size_t)cols + 1, sizeof(double))))
            return nomem(cx);
        out->rows = rows;
        out->cols = cols;
        for (int r = 0; r < rows; r++) {
            json_t *row = nested ? json_array_get(j, (size_t)r) : j;
            if (nested && (!json_is_array(row) || (int)json_array_size(row) != cols)) {
                err_at(cx, file, at, "%s: rows of a matrix must be arrays of equal length", what);
                ex_free(out);
                return -1;
            }
            for (int c = 0; c < cols; c++) {
                ExVal e1;
                if (json_to_val(cx, s, json_array_get(row, (size_t)c), file, at, what, &e1) != 0) {
                    ex_free(out);
                    return -1;
                }
                if (e1.rows * e1.cols != 1) {
                    err_at(cx, file, at, "%s: elements of an array must be scalars (got %dx%d)",
                           what, e1.rows, e1.cols);
                    ex_free(&e1);
                    ex_free(out);
                    return -1;
                }
                out->v[r * cols + c] = e1.v[0];
                ex_free(&e1);
            }
        }
        return 0;
    }
    err_at(cx, file, at, "%s: expected a number, an array or an expression string", what);
    return -1;
}

static int text_to_val(Cx *cx, const ExScope *s, const char *text, const char *where,
                       const char *what, ExVal *out)
{
    ExError e;
    if (ex_eval(s, text, out, &e) == 0)
        return 0;
    if (strcmp(e.msg, "out of memory") == 0)
        return nomem(cx);
    diag_err(cx->d, NULL, 0, 0, "%s: %s: %s (in '%s')", where, what, e.msg, text);
    return -1;
}

/* A parameter's default: most are plain numbers, read without the
 * expression engine (a large model has hundreds of thousands of them). */
static int default_val(Cx *cx, const ExScope *s, const char *text, const char *what, ExVal *out)
{
    if (strcmp(text, "[]") == 0) {
        memset(out, 0, sizeof *out);
        return 0;
    }
    char *end;
    double x = strtod(text, &end);
    if (end == text || *end || x != x)
        return text_to_val(cx, s, text, "default", what, out);
    if (!(out->v = malloc(sizeof(double))))
        return nomem(cx);
    out->rows = out->cols = 1;
    out->v[0] = x;
    return 0;
}

/*---- workspace ----*/

static int run_script(Cx *cx, ExScope *s, const Diagram *g)
{
    if (!g->init_text)
        return 0;
    ExError e;
    if (ex_run(s, g->init_text, &e) == 0)
        return 0;
    if (strcmp(e.msg, "out of memory") == 0)
        return nomem(cx);
    if (g->init_file)
        diag_err(cx->d, g->init_file, e.line, e.col, "%s", e.msg);
    else
        err_at(cx, g->file, inner_loc(g->init_loc, &e), "init script: %s", e.msg);
    return -1;
}

static int eval_vars(Cx *cx, ExScope *s, const Diagram *g, const DgParam *v, int n, const char *kind)
{
    int rc = 0;
    for (int k = 0; k < n; k++) {
        char what[300];
        snprintf(what, sizeof what, "%s '%s'", kind, v[k].name);
        ExVal x;
        if (json_to_val(cx, s, v[k].value, g->file, v[k].loc, what, &x) != 0) {
            rc = -1;
            continue;
        }
        if (ex_scope_set(s, v[k].name, &x) != 0)
            rc = nomem(cx);
        ex_free(&x);
    }
    return rc;
}

/* --set NAME=EXPR (no '.'): a model variable that must already exist. */
static int apply_var_sets(Cx *cx, ExScope *s)
{
    int rc = 0;
    for (int k = 0; k < cx->n_set; k++) {
        const char *lhs = cx->set[k].lhs;
        if (strchr(lhs, '.'))
            continue;
        cx->set_used[k] = 1;
        if (!ex_scope_get(s, lhs)) {
            const char *near = ex_suggest(s, lhs);
            diag_err(cx->d, NULL, 0, 0, "--set %s=%s: the model has no variable '%s'%s%s%s",
                     lhs, cx->set[k].expr, lhs, DIAG_DYM(near));
            diag_hint(cx->d, "set a block parameter with --set \"Block.param=EXPR\"");
            rc = -1;
            continue;
        }
        ExVal x;
        if (text_to_val(cx, s, cx->set[k].expr, "--set", lhs, &x) != 0) {
            rc = -1;
            continue;
        }
        if (ex_scope_set(s, lhs, &x) != 0)
            rc = nomem(cx);
        ex_free(&x);
    }
    return rc;
}

/* The --set override of PATH.PARAM, or NULL. */
static const char *set_for(Cx *cx, const char *path, const char *param)
{
    size_t lp = strlen(path);
    for (int k = 0; k < cx->n_set; k++) {
        const char *lhs = cx->set[k].lhs;
        if (strncmp(lhs, path, lp) == 0 && lhs[lp] == '.' && strcmp(lhs + lp + 1, param) == 0) {
            cx->set_used[k] = 1;
            return cx->set[k].expr;
        }
    }
    return NULL;
}

/*---- flattening ----*/

static int grow_subs(Cx *cx)
{
    int cap = cx->cap_sub ? 2 * cx->cap_sub : 8;
    Sub *sub = realloc(cx->sub, (size_t)cap * sizeof *cx->sub);
    if (!sub)
        return -1;
    cx->sub = sub;
    cx->cap_sub = cap;
    return 0;
}

/* A new flattened block, or NULL when out of memory. */
static BlockCtx *new_block(Cx *cx)
{
    Model *m = cx->m;
    if (m->n_blk == cx->cap_blk) {
        int cap = cx->cap_blk ? 2 * cx->cap_blk : 64;
        BlockCtx *blk = realloc(m->blk, (size_t)cap * sizeof *m->blk);
        if (blk)
            m->blk = blk;
        ExScope **bs = realloc(cx->bscope, (size_t)cap * sizeof *cx->bscope);
        if (bs)
            cx->bscope = bs;
        DgBlock **src = realloc(cx->bsrc, (size_t)cap * sizeof *cx->bsrc);
        if (src)
            cx->bsrc = src;
        if (!blk || !bs || !src) {
            nomem(cx);
            return NULL;
        }
        cx->cap_blk = cap;
    }
    BlockCtx *b = &m->blk[m->n_blk++];
    memset(b, 0, sizeof *b);
    b->m = m;
    return b;
}

static int flatten(Cx *cx, Diagram *g, const char *prefix, ExScope *scope)
{
    int rc = 0;
    for (int k = 0; k < g->n_blocks; k++) {
        DgBlock *db = &g->blocks[k];
        const BlockType *t = reg_find(db->type);
        if (!t) {            /* the reader checked types; be defensive */
            diag_err(cx->d, g->file, db->loc.line, db->loc.col, "unknown block type '%s'", db->type);
            rc = -1;
            continue;
        }
        char *path = joinpath(prefix, db->name);
        if (!path)
            return nomem(cx);
        if (t->flags & BT_SUBSYSTEM) {
            ExScope *s = ex_scope_new(scope);
            Diagram *sg = db->sub;
            if (!s || (cx->n_sub == cx->cap_sub && grow_subs(cx) != 0)) {
                ex_scope_free(s);
                free(path);
                return nomem(cx);
            }
            cx->sub[cx->n_sub++] = (Sub){ sg, NULL, s };      /* freed with the context */
            /* mask: defaults, then the instance's values, then --set; all in the parent's scope */
            for (int i = 0; i < sg->n_mask; i++) {
                const DgParam *mp = &sg->mask[i];
                const DgParam *given = NULL;
                for (int j = 0; j < db->n_params; j++)
                    if (strcmp(db->params[j].name, mp->name) == 0)
                        given = &db->params[j];
                const char *ov = set_for(cx, path, mp->name);
                char what[400];
                snprintf(what, sizeof what, "block '%s' (blocks[%d]): mask parameter '%s'",
                         path, db->index, mp->name);
                ExVal x;
                int e = ov ? text_to_val(cx, scope, ov, "--set", what, &x)
                      : given ? json_to_val(cx, scope, given->value, g->file, given->loc, what, &x)
                              : json_to_val(cx, scope, mp->value, sg->file, mp->loc, what, &x);
                if (e != 0) {
                    rc = -1;
                    continue;
                }
                if (ex_scope_set(s, mp->name, &x) != 0)
                    rc = nomem(cx);
                ex_free(&x);
            }
            if (run_script(cx, s, sg) != 0 || eval_vars(cx, s, sg, sg->vars, sg->n_vars, "variable") != 0)
                rc = -1;
            char *pfx = joinpath(path, "/");
            free(path);
            if (!(cx->sub[cx->n_sub - 1].prefix = pfx))
                return nomem(cx);
            if (flatten(cx, sg, pfx, s) != 0)
                rc = -1;
            continue;
        }
        BlockCtx *b = new_block(cx);
        if (!b) {
            free(path);
            return -1;
        }
        b->type = t;
        b->path = path;
        b->file = g->file;
        b->index = db->index;
        b->loc = db->loc;
        cx->bscope[cx->m->n_blk - 1] = scope;
        cx->bsrc[cx->m->n_blk - 1] = db;
        if (names_add(&cx->paths, b->path, cx->m->n_blk - 1) < 0)
            rc = nomem(cx);
    }
    return rc;
}

/*---- parameters ----*/

static const DgParam *find_param(const DgBlock *db, const char *name)
{
    for (int j = 0; j < db->n_params; j++)
        if (strcmp(db->params[j].name, name) == 0)
            return &db->params[j];
    return NULL;
}

/* Infinity is a value only where the bound on its side is itself infinite
 * (a limit that is absent, an open circuit); NaN only for PS_ANY_AUTO
 * ("automatic").  Otherwise an element that is not finite -- 1/0, 1e400,
 * 10^1000, 0/0, nan -- is an error: it would run to NaN outputs. */
static int check_finite(Cx *cx, BlockCtx *b, const ParamSpec *ps, const PVal *pv)
{
    int n = pv->v.rows * pv->v.cols;
    for (int i = 0; i < n; i++) {
        double x = pv->v.v[i];
        if (isfinite(x) || (x != x && ps->shape == PS_ANY_AUTO) ||
            (x == INFINITY && ps->hi == INFINITY) || (x == -INFINITY && ps->lo == -INFINITY))
            continue;
        const char *got = x != x ? "NaN" : x > 0 ? "inf" : "-inf";
        if (n > 1)
            berr(cx, b, pv->loc, "parameter '%s': element %d is not finite (got %s)", ps->name,
                 i + 1, got);
        else
            berr(cx, b, pv->loc, "parameter '%s': must be a finite number (got %s)", ps->name, got);
        if (x != x)
            diag_hint(cx->d, "NaN (not a number) comes from 0/0, inf - inf, 0*inf or nan");
        else
            diag_hint(cx->d, "numbers beyond +-1.8e308 (1e400, 10^1000) and division by zero "
                      "give infinity; '%s' takes no infinite value", ps->name);
        return -1;
    }
    return 0;
}

static int check_range(Cx *cx, BlockCtx *b, const ParamSpec *ps, PVal *pv)
{
    int n = pv->v.rows * pv->v.cols;
    if (ps->shape == PS_SCALAR && n != 1) {
        berr(cx, b, pv->loc, "parameter '%s': must be a scalar (got %dx%d)", ps->name, pv->v.rows, pv->v.cols);
        return -1;
    }
    if (ps->shape == PS_VECTOR && pv->v.rows > 1 && pv->v.cols > 1) {
        berr(cx, b, pv->loc, "parameter '%s': must be a vector (got %dx%d)", ps->name, pv->v.rows, pv->v.cols);
        return -1;
    }
    if (check_finite(cx, b, ps, pv) != 0)
        return -1;
    for (int i = 0; i < n; i++) {
        double x = pv->v.v[i];
        if (x != x)
            continue;               /* PS_ANY_AUTO: automatic */
        if ((ps->lo == ps->lo && !(x >= ps->lo)) || (ps->hi == ps->hi && !(x <= ps->hi))) {
            char range[96];
            if (ps->lo == ps->lo && ps->hi == INFINITY)
                snprintf(range, sizeof range, ">= %g (or inf)", ps->lo);
            else if (ps->lo == ps->lo && ps->hi == ps->hi)
                snprintf(range, sizeof range, "between %g and %g", ps->lo, ps->hi);
            else if (ps->lo == ps->lo)
                snprintf(range, sizeof range, ">= %g", ps->lo);
            else
                snprintf(range, sizeof range, "<= %g", ps->hi);
            berr(cx, b, pv->loc, "parameter '%s': must be %s (got %.17g)", ps->name, range, x);
            return -1;
        }
    }
    return 0;
}

/* The strings of array j, copied; NULL when out of memory. */
static char **strlist(json_t *j, int *n)
{
    int len = (int)json_array_size(j);
    char **l = calloc((size_t)len + 1, sizeof *l);
    for (int i = 0; l && i < len; i++)
        if (!(l[i] = xstrdup(json_string_value(json_array_get(j, (size_t)i))))) {
            while (i--)
                free(l[i]);
            free(l);
            l = NULL;
        }
    *n = l ? len : 0;
    return l;
}

static int all_strings(json_t *j)
{
    if (!json_is_array(j))
        return 0;
    for (size_t i = 0; i < json_array_size(j); i++)
        if (!json_is_string(json_array_get(j, i)))
            return 0;
    return 1;
}

static int eval_param(Cx *cx, BlockCtx *b, int k)
{
    const ParamSpec *ps = &b->type->params[k];
    PVal *pv = &b->p[k];
    const DgBlock *db = cx->bsrc[b - cx->m->blk];
    const ExScope *s = cx->bscope[b - cx->m->blk];
    const DgParam *dp = find_param(db, ps->name);
    const char *ov = set_for(cx, b->path, ps->name);
    char what[300];
    snprintf(what, sizeof what, "block '%s' (blocks[%d]): parameter '%s'", b->path, b->index, ps->name);
    pv->given = dp || ov;
    pv->from_set = ov != NULL;
    if (dp && !ov)
        pv->loc = dp->loc;      /* a --set value has no place in the file: the block's */
    if (!dp && !ov && !ps->deflt) {
        if (ps->kind == PK_STRLIST2) {   /* optional by nature: absent = all null */
            pv->n_list = 0;
            return 0;
        }
        berr(cx, b, b->loc, "parameter '%s' is required (%s)", ps->name, ps->help ? ps->help : "no default");
        return -1;
    }
    switch (ps->kind) {
    case PK_EXPR:
    case PK_BOOL: {
        int e = ov ? text_to_val(cx, s, ov, "--set", what, &pv->v)
              : dp ? json_to_val(cx, s, dp->value, b->file, dp->loc, what, &pv->v)
                   : default_val(cx, s, ps->deflt, what, &pv->v);
        if (e != 0)
            return -1;
        if (ps->kind == PK_BOOL && (pv->v.rows * pv->v.cols != 1 || !isfinite(pv->v.v[0]))) {
            berr(cx, b, pv->loc, "parameter '%s': must be true or false", ps->name);
            return -1;
        }
        return ps->kind == PK_EXPR ? check_range(cx, b, ps, pv) : 0;
    }
    case PK_STRING:
    case PK_CHOICE: {
        const char *v = ov ? ov : dp ? json_string_value(dp->value) : ps->deflt;
        if (!v) {
            berr(cx, b, pv->loc, "parameter '%s': must be a string", ps->name);
            return -1;
        }
        if (!(pv->s = xstrdup(v)))
            return nomem(cx);
        if (ps->kind == PK_CHOICE) {
            /* choices "a|b|c": find the index */
            int idx = 0;
            const char *c = ps->choices;
            size_t lv = strlen(v);
            pv->choice = -1;
            while (c && *c) {
                const char *bar = strchr(c, '|');
                size_t lc = bar ? (size_t)(bar - c) : strlen(c);
                if (lc == lv && strncmp(c, v, lc) == 0) {
                    pv->choice = idx;
                    break;
                }
                idx++;
                c = bar ? bar + 1 : NULL;
            }
            if (pv->choice < 0) {
                berr(cx, b, pv->loc, "parameter '%s': '%s' is not one of %s", ps->name, v, ps->choices);
                return -1;
            }
        }
        return 0;
    }
    case PK_STRLIST:
        if (ov || !dp) {
            if (!dp && ps->deflt && !*ps->deflt)
                return (pv->list = calloc(1, sizeof *pv->list)) ? 0 : nomem(cx);
            berr(cx, b, pv->loc, "parameter '%s': must be given in the file as an array of strings", ps->name);
            return -1;
        }
        if (!all_strings(dp->value)) {
            berr(cx, b, pv->loc, "parameter '%s': must be an array of strings", ps->name);
            return -1;
        }
        return (pv->list = strlist(dp->value, &pv->n_list)) ? 0 : nomem(cx);
    case PK_STRLIST2: {
        if (ov || !dp) {
            if (!dp)
                return 0;
            berr(cx, b, pv->loc, "parameter '%s': cannot be set from the command line", ps->name);
            return -1;
        }
        json_t *j = dp->value;
        if (!json_is_array(j)) {
            berr(cx, b, pv->loc, "parameter '%s': must be an array (one item per plot: an array of names or null)", ps->name);
            return -1;
        }
        int n = (int)json_array_size(j);
        pv->list2 = calloc((size_t)n + 1, sizeof *pv->list2);
        pv->n2 = calloc((size_t)n + 1, sizeof *pv->n2);
        if (!pv->list2 || !pv->n2)
            return nomem(cx);
        pv->n_list = n;
        for (int i = 0; i < n; i++) {
            json_t *it = json_array_get(j, (size_t)i);
            if (json_is_null(it))
                continue;
            if (!all_strings(it)) {
                berr(cx, b, pv->loc, "parameter '%s': item %d must be an array of strings or null", ps->name, i + 1);
                return -1;
            }
            if (!(pv->list2[i] = strlist(it, &pv->n2[i])))
                return nomem(cx);
        }
        return 0;
    }
    }
    return -1;
}

/*---- ports and signals ----*/

/* The blkctx.c setters leave a port array empty, or a name NULL, when memory
 * runs out: 1 if none did. */
static int ports_ok(const BlockCtx *b)
{
    if (!b->in || !b->out)
        return 0;
    for (int k = 0; k < b->n_in; k++)
        if (!b->in[k].name)
            return 0;
    for (int k = 0; k < b->n_out; k++)
        if (!b->out[k].name)
            return 0;
    return 1;
}

/* The block type's ports; 0, or -1 when out of memory. */
static int default_ports(BlockCtx *b)
{
    const BlockType *t = b->type;
    blk_set_n_in(b, t->n_in);
    for (int k = 0; k < b->n_in; k++) {
        blk_set_in_name(b, k, t->in[k].name);
        b->in[k].req_width = t->in[k].width;
    }
    blk_set_n_out(b, t->n_out);
    for (int k = 0; k < b->n_out; k++) {
        blk_set_out_name(b, k, t->out[k].name);
        b->out[k].width = t->out[k].width;
    }
    b->n_phys = t->n_phys;
    b->node = calloc((size_t)(t->n_phys + 1), sizeof *b->node);
    b->phys_off = calloc((size_t)(t->n_phys + 1), 1);
    return b->node && b->phys_off && ports_ok(b) ? 0 : -1;
}

/* The input (dir 0) or output (dir 1) of b named `name`, by name or by
 * 1-based number; -1 if none. */
static int port_index(const BlockCtx *b, int dir, const char *name)
{
    int n = dir ? b->n_out : b->n_in;
    for (int k = 0; k < n; k++)
        if (strcmp(dir ? b->out[k].name : b->in[k].name, name) == 0)
            return k;
    char *end;
    long v = strtol(name, &end, 10);
    if (*name && !*end && v >= 1 && v <= n)
        return (int)v - 1;
    return -1;
}

typedef struct PortRef { int blk, port; } PortRef;

static void list_names(char *buf, size_t len, char *const *names, int n)
{
    buf[0] = 0;
    for (int k = 0; k < n; k++) {
        size_t l = strlen(buf);
        snprintf(buf + l, len - l, "%s'%s'", k ? ", " : "", names[k]);
    }
    if (!n)
        snprintf(buf, len, "none");
}

/* The terminal block (kind DG_INPORT, DG_OUTPORT or DG_PORT, type name
 * `want`) of subsystem diagram sg that port names, or its only one when port
 * is NULL; -1 if there is none. */
static int terminal(const Diagram *sg, int kind, const char *want, const char *port)
{
    if (!port)
        return sg->n_term[kind] == 1 ? sg->term0[kind] : -1;
    const DgBlock *tb = dgm_block(sg, port, strlen(port));
    return tb && strcmp(tb->type, want) == 0 ? (int)(tb - sg->blocks) : -1;
}

/* The names of sg's blocks of type want, for a message. */
static void terminal_names(const Diagram *sg, const char *want, char *list, size_t n)
{
    char *names[512];
    int nn = 0;
    for (int k = 0; k < sg->n_blocks && nn < 512; k++)
        if (strcmp(sg->blocks[k].type, want) == 0)
            names[nn++] = sg->blocks[k].name;
    list_names(list, n, names, nn);
}

static const char *near_block(Cx *cx, const Diagram *g, const char *name)
{
    const char *cand[512];
    int n = 0;
    for (int k = 0; k < g->n_blocks && n < 512; k++)
        cand[n++] = g->blocks[k].name;
    (void)cx;
    return diag_nearest(name, cand, n);
}

/* The flattened block at prefix + name (+ "/" + inner), or -1.  Names have
 * no length limit, so neither has the path. */
static int find_path(Cx *cx, const char *prefix, const char *name, const char *inner)
{
    size_t n = strlen(prefix) + strlen(name) + (inner ? strlen(inner) + 1 : 0) + 1;
    char *path = malloc(n);
    if (!path)
        return nomem(cx);
    if (inner)
        snprintf(path, n, "%s%s/%s", prefix, name, inner);
    else
        snprintf(path, n, "%s%s", prefix, name);
    int bi = names_get(&cx->paths, path, n - 1);
    free(path);
    return bi;
}

/* Resolve "Block.port" / "Block" written in diagram g (prefix) to a block
 * signal port: dir 0 = an input ("to"), 1 = an output ("from");
 * bname and port are ref split at its first '.'. */
static int resolve_signal_in(Cx *cx, const Diagram *g, const char *prefix, const char *ref,
                             const char *bname, const char *port, int dir, DgLoc at, PortRef *out)
{
    const DgBlock *db = dgm_block(g, bname, strlen(bname));
    if (!db) {
        const char *near = near_block(cx, g, bname);
        err_at(cx, g->file, at, "signal %s '%s': no block named '%s'%s%s%s", dir ? "from" : "to", ref,
               bname, DIAG_DYM(near));
        return -1;
    }
    const BlockType *t = reg_find(db->type);
    if (t && (t->flags & BT_SUBSYSTEM)) {
        /* a subsystem's terminal: the Inport (to) / Outport (from) block inside */
        const char *want = dir ? "Outport" : "Inport";
        const Diagram *sg = db->sub;
        int found = terminal(sg, dir ? DG_OUTPORT : DG_INPORT, want, port);
        if (found < 0) {
            char list[1024];
            terminal_names(sg, want, list, sizeof list);
            err_at(cx, g->file, at, "signal %s '%s': subsystem '%s' has no %s '%s' (its %ss: %s)",
                   dir ? "from" : "to", ref, bname, dir ? "output" : "input", port ? port : "", dir ? "output" : "input", list);
            return -1;
        }
        out->blk = find_path(cx, prefix, bname, sg->blocks[found].name);
        out->port = 0;
        return out->blk >= 0 ? 0 : -1;
    }
    int bi = find_path(cx, prefix, bname, NULL);
    if (bi < 0)
        return -1;
    BlockCtx *b = &cx->m->blk[bi];
    int n = dir ? b->n_out : b->n_in;
    int p = port ? port_index(b, dir, port) : (n == 1 ? 0 : -1);
    if (p < 0) {
        char **names = malloc((size_t)(n + 1) * sizeof *names);
        if (!names)
            return nomem(cx);
        for (int k = 0; k < n; k++)
            names[k] = dir ? b->out[k].name : b->in[k].name;
        char list[2048];
        list_names(list, sizeof list, names, n);
        if (n == 0)
            err_at(cx, g->file, at, "signal %s '%s': block '%s' (%s) has no %ss", dir ? "from" : "to", ref,
                   bname, b->type->name, dir ? "output" : "input");
        else if (!port && n > 1)
            err_at(cx, g->file, at, "signal %s '%s': block '%s' has %d %ss; name one (%s)",
                   dir ? "from" : "to", ref, bname, n, dir ? "output" : "input", list);
        else {
            const char *near = port ? diag_nearest(port, (const char *const *)names, n) : NULL;
            err_at(cx, g->file, at, "signal %s '%s': block '%s' (%s) has no %s '%s'%s%s%s (its %ss: %s)",
                   dir ? "from" : "to", ref, bname, b->type->name, dir ? "output" : "input",
                   port ? port : "", DIAG_DYM(near),
                   dir ? "output" : "input", list);
        }
        free(names);
        return -1;
    }
    out->blk = bi;
    out->port = p;
    return 0;
}

static int resolve_signal(Cx *cx, const Diagram *g, const char *prefix, const char *ref,
                          int dir, DgLoc at, PortRef *out)
{
    const char *dot = strchr(ref, '.');
    char *bname = strndup(ref, dot ? (size_t)(dot - ref) : strlen(ref));
    if (!bname)
        return nomem(cx);
    int rc = resolve_signal_in(cx, g, prefix, ref, bname, dot ? dot + 1 : NULL, dir, at, out);
    free(bname);
    return rc;
}

static int connect_signals(Cx *cx, const Diagram *g, const char *prefix)
{
    int rc = 0;
    for (int s = 0; s < g->n_signals; s++) {
        const DgSignal *sg = &g->signals[s];
        PortRef from;
        if (resolve_signal(cx, g, prefix, sg->from, 1, sg->loc, &from) != 0) {
            rc = -1;
            continue;
        }
        for (int k = 0; k < sg->n_to; k++) {
            PortRef to;
            if (resolve_signal(cx, g, prefix, sg->to[k], 0, sg->loc, &to) != 0) {
                rc = -1;
                continue;
            }
            InPort *in = &cx->m->blk[to.blk].in[to.port];
            if (in->src_blk >= 0) {
                const BlockCtx *o = &cx->m->blk[in->src_blk];
                err_at(cx, g->file, sg->loc, "signal to '%s': that input is already driven by '%s.%s'",
                       sg->to[k], o->path, o->out[in->src_port].name);
                rc = -1;
                continue;
            }
            in->src_blk = from.blk;
            in->src_port = from.port;
            in->loc = sg->loc;
            cx->m->blk[from.blk].out[from.port].n_dest++;
        }
    }
    return rc;
}

/* Goto/From tags, local to one diagram level as PLECS's and Simulink's
 * "local" scope: a From reads the signal that drives the Goto with its tag
 * among the blocks of the same subsystem instance (the same path prefix).
 * The From's one input (created by its .ports) is wired to that signal.
 * Two Gotos with one tag, a From without a Goto, a From whose input was
 * connected by hand or whose Goto has no input are errors naming them. */
static int same_level(const char *a, const char *b)
{
    const char *sa = strrchr(a, '/'), *sb = strrchr(b, '/');
    size_t la = sa ? (size_t)(sa - a) : 0, lb = sb ? (size_t)(sb - b) : 0;
    return la == lb && strncmp(a, b, la) == 0;
}

static const char *tag_of(const BlockCtx *b)
{
    for (int k = 0; k < b->type->n_params; k++)
        if (strcmp(b->type->params[k].name, "tag") == 0)
            return b->p[k].s ? b->p[k].s : "";
    return "";
}

static int resolve_goto_from(Cx *cx)
{
    Model *m = cx->m;
    int rc = 0;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *g = &m->blk[i];
        if (!(g->type->flags & BT_GOTO))
            continue;
        for (int j = 0; j < i; j++) {
            const BlockCtx *o = &m->blk[j];
            if ((o->type->flags & BT_GOTO) && same_level(o->path, g->path) &&
                strcmp(tag_of(o), tag_of(g)) == 0) {
                berr(cx, g, g->loc, "tag '%s' is already used by Goto '%s' (blocks[%d]) at this level",
                     tag_of(g), o->path, o->index);
                diag_hint(cx->d, "a tag names one signal; give each Goto its own tag");
                rc = -1;
                break;
            }
        }
    }
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *f = &m->blk[i];
        if (!(f->type->flags & BT_FROM) || f->n_in != 1)
            continue;
        if (f->in[0].src_blk >= 0) {
            berr(cx, f, f->in[0].loc, "a From has no input to connect: it reads the signal of its "
                 "Goto (tag '%s')", tag_of(f));
            rc = -1;
            continue;
        }
        const BlockCtx *g = NULL;
        char list[512] = "";
        for (int j = 0; j < m->n_blk && !g; j++) {
            const BlockCtx *o = &m->blk[j];
            if (!(o->type->flags & BT_GOTO) || !same_level(o->path, f->path))
                continue;
            if (strcmp(tag_of(o), tag_of(f)) == 0)
                g = o;
            else if (strlen(list) + strlen(tag_of(o)) + 8 < sizeof list)
                snprintf(list + strlen(list), sizeof list - strlen(list), "%s'%s'", *list ? ", " : "",
                         tag_of(o));
        }
        if (!g) {
            berr(cx, f, f->loc, "no Goto with tag '%s' at this level (tags here: %s)", tag_of(f),
                 *list ? list : "none");
            diag_hint(cx->d, "Goto and From tags are local: both blocks must be in the same subsystem");
            rc = -1;
        } else if (g->in[0].src_blk < 0) {
            berr(cx, f, f->loc, "its Goto '%s' (tag '%s') has no input signal", g->path, tag_of(f));
            rc = -1;
        } else {
            f->in[0].src_blk = g->in[0].src_blk;
            f->in[0].src_port = g->in[0].src_port;
            f->in[0].loc = g->in[0].loc;
            m->blk[g->in[0].src_blk].out[g->in[0].src_port].n_dest++;
        }
    }
    return rc;
}

/*---- physical nodes ----*/

static int uf_find(int *par, int k)
{
    while (par[k] != k) {
        par[k] = par[par[k]];
        k = par[k];
    }
    return k;
}

/* Key of a physical port reference written in g; -1 after an error.
 * bname and port are ref split at its first '.'. */
static int resolve_phys_in(Cx *cx, const Diagram *g, const char *prefix, const char *ref,
                           const char *bname, const char *port, DgLoc at)
{
    const DgBlock *db = dgm_block(g, bname, strlen(bname));
    if (!db) {
        const char *near = near_block(cx, g, bname);
        err_at(cx, g->file, at, "node: no block named '%s'%s%s%s", bname,
               DIAG_DYM(near));
        return -1;
    }
    const BlockType *t = reg_find(db->type);
    if (t && (t->flags & BT_SUBSYSTEM)) {
        const Diagram *sg = db->sub;
        int found = terminal(sg, DG_PORT, "Port", port);
        if (found < 0) {
            char list[1024];
            terminal_names(sg, "Port", list, sizeof list);
            err_at(cx, g->file, at, "node: subsystem '%s' has no physical port '%s' (its ports: %s)",
                   bname, port ? port : "", list);
            return -1;
        }
        int bi = find_path(cx, prefix, bname, sg->blocks[found].name);
        return bi >= 0 ? cx->pkey0[bi] : -1;
    }
    int bi = find_path(cx, prefix, bname, NULL);
    if (bi < 0)
        return -1;
    BlockCtx *b = &cx->m->blk[bi];
    if (strcmp(b->type->name, "Port") == 0)
        return cx->pkey0[bi];
    int n = b->type->n_phys, n_free = 0, only = -1;
    for (int k = 0; k < n; k++)
        if (b->phys_off[k] != 1) {
            n_free++;
            only = k;
        }
    if (n == 0) {
        err_at(cx, g->file, at, "node: block '%s' (%s) has no physical ports", bname, b->type->name);
        return -1;
    }
    int p = -1;
    if (!port) {
        if (n_free == 1)
            p = only;     /* the one port not tied to the reference */
        else {
            err_at(cx, g->file, at, "node: block '%s' has %d physical ports; name one ('%s.%s' ...)",
                   bname, n, bname, b->type->phys[0].name);
            return -1;
        }
    } else {
        for (int k = 0; k < n; k++)
            if (strcmp(b->type->phys[k].name, port) == 0)
                p = k;
    }
    if (p < 0) {
        const char *names[64];
        for (int k = 0; k < n && k < 64; k++)
            names[k] = b->type->phys[k].name;
        const char *near = diag_nearest(port, names, n);
        char list[512] = "";
        for (int k = 0; k < n; k++) {
            size_t l = strlen(list);
            snprintf(list + l, sizeof list - l, "%s'%s'", k ? ", " : "", names[k]);
        }
        err_at(cx, g->file, at, "node: block '%s' (%s) has no physical port '%s'%s%s%s (its ports: %s)",
               bname, b->type->name, port, DIAG_DYM(near), list);
        return -1;
    }
    if (b->phys_off[p] == 1) {
        err_at(cx, g->file, at, "node: port '%s.%s' is tied to the reference frame inside the block",
               bname, b->type->phys[p].name);
        diag_hint(cx->d, "set \"reference\": false on '%s' to use its second flange, or leave '%s' out of the node",
                  bname, ref);
        return -1;
    }
    return cx->pkey0[bi] + p;
}

static int resolve_phys(Cx *cx, const Diagram *g, const char *prefix, const char *ref, DgLoc at)
{
    const char *dot = strchr(ref, '.');
    char *bname = strndup(ref, dot ? (size_t)(dot - ref) : strlen(ref));
    if (!bname)
        return nomem(cx);
    int key = resolve_phys_in(cx, g, prefix, ref, bname, dot ? dot + 1 : NULL, at);
    free(bname);
    return key;
}

static const char *dom_name(Domain d)
{
    static const char *const n[] = { "none", "electrical", "rotational", "translational" };
    return d < DOM_N ? n[d] : "?";
}

static int connect_nodes(Cx *cx, int *par, unsigned char *used)
{
    int rc = 0;
    /* the top diagram, then every subsystem instance with its prefix */
    for (int s = -1; s < cx->n_sub; s++) {
        const Diagram *g = s < 0 ? cx->m->dg : cx->sub[s].g;
        const char *prefix = s < 0 ? "" : cx->sub[s].prefix;
        for (int n = 0; n < g->n_nodes; n++) {
            const DgNode *nd = &g->nodes[n];
            int first = -1;
            for (int k = 0; k < nd->n; k++) {
                int key = resolve_phys(cx, g, prefix, nd->ports[k], nd->loc);
                if (key < 0) {
                    rc = -1;
                    continue;
                }
                if (used[key] == 1 && strchr(nd->ports[k], '.')) {
                    err_at(cx, g->file, nd->loc, "node: port '%s' is already in another node", nd->ports[k]);
                    rc = -1;
                }
                used[key] = 1;
                if (first < 0)
                    first = key;
                else
                    par[uf_find(par, key)] = uf_find(par, first);
            }
        }
    }
    return rc;
}

static int build_nodes(Cx *cx)
{
    Model *m = cx->m;
    int nk = 0;
    if (!(cx->pkey0 = malloc((size_t)(m->n_blk + 1) * sizeof *cx->pkey0)))
        return nomem(cx);
    for (int b = 0; b < m->n_blk; b++) {
        int n = strcmp(m->blk[b].type->name, "Port") == 0 ? 1 : m->blk[b].type->n_phys;
        cx->pkey0[b] = n ? nk : -1;
        nk += n;
    }
    cx->n_keys = nk;
    if (!nk)
        return 0;
    int *par = malloc((size_t)nk * sizeof *par);
    unsigned char *used = calloc((size_t)nk, 1);
    /* classes: reference, domain, and an owner port for messages */
    int *isref = calloc((size_t)nk, sizeof *isref);
    int *dom = calloc((size_t)nk, sizeof *dom);
    int *who = malloc((size_t)nk * sizeof *who);
    int *id = malloc((size_t)nk * sizeof *id);
    int rc = par && used && isref && dom && who && id ? 0 : nomem(cx);
    for (int k = 0; k < nk && rc == 0; k++) {
        par[k] = k;
        who[k] = -1;
    }
    if (rc == 0)
        rc = connect_nodes(cx, par, used);
    for (int b = 0; b < m->n_blk && rc == 0; b++) {
        BlockCtx *bk = &m->blk[b];
        if (cx->pkey0[b] < 0 || strcmp(bk->type->name, "Port") == 0)
            continue;
        for (int p = 0; p < bk->type->n_phys; p++) {
            int key = cx->pkey0[b] + p;
            if (!used[key]) {
                if (bk->phys_off[p] == 1)
                    continue;
                if (bk->type->flags & (BT_MAY_FLOAT | BT_REFERENCE)) {
                    if (!(bk->type->flags & BT_REFERENCE))
                        bk->phys_off[p] = 2;
                    continue;
                }
                berr(cx, bk, bk->loc, "physical port '%s' is not connected", bk->type->phys[p].name);
                diag_hint(cx->d, "add \"%s.%s\" to one of the diagram's \"nodes\"", bk->path, bk->type->phys[p].name);
                rc = -1;
                continue;
            }
            int r = uf_find(par, key);
            if (bk->type->flags & BT_REFERENCE)
                isref[r] = 1;
            Domain d = bk->type->phys[p].dom;
            if (dom[r] && (Domain)dom[r] != d) {
                const BlockCtx *o = &m->blk[who[r] >> 8];
                berr(cx, bk, bk->loc, "port '%s' (%s) is joined to '%s.%s' (%s): a node joins ports of one domain",
                     bk->type->phys[p].name, dom_name(d), o->path, o->type->phys[who[r] & 255].name,
                     dom_name((Domain)dom[r]));
                rc = -1;
            }
            dom[r] = (int)d;
            who[r] = b << 8 | p;
        }
    }
    /* node ids: one per class that holds a real port and is not a reference */
    int next = 0;
    for (int k = 0; k < nk && rc == 0; k++)
        id[k] = -2;
    for (int b = 0; b < m->n_blk && rc == 0; b++) {
        BlockCtx *bk = &m->blk[b];
        if (cx->pkey0[b] < 0 || strcmp(bk->type->name, "Port") == 0)
            continue;
        for (int p = 0; p < bk->type->n_phys; p++) {
            int key = cx->pkey0[b] + p;
            if (bk->phys_off[p] == 1 || (bk->type->flags & BT_REFERENCE)) {
                bk->node[p] = -1;
                continue;
            }
            if (bk->phys_off[p] == 2) {
                bk->node[p] = next++;       /* a floating flange: a node of its own */
                continue;
            }
            int r = uf_find(par, key);
            if (isref[r])
                bk->node[p] = -1;
            else {
                if (id[r] == -2)
                    id[r] = next++;
                bk->node[p] = id[r];
            }
        }
    }
    free(par);
    free(used);
    free(isref);
    free(dom);
    free(who);
    free(id);
    return rc;
}

/*---- widths ----*/

static void default_widths(BlockCtx *b)
{
    int w = 0, all = 1;
    for (int k = 0; k < b->n_in; k++) {
        if (!b->in[k].width)
            all = 0;
        else if (b->in[k].width > w)
            w = b->in[k].width;
    }
    if (!b->n_in)
        w = 1;
    if (!all)
        return;
    for (int k = 0; k < b->n_out; k++)
        if (!b->out[k].width)
            b->out[k].width = w;
}

/* One visit of block b: its inputs take the widths of their sources, then
 * its widths callback runs.  1 if it resolved another output. */
static int visit_widths(Model *m, BlockCtx *b)
{
    for (int k = 0; k < b->n_in; k++)
        if (b->in[k].src_blk >= 0 && !b->in[k].width)
            b->in[k].width = m->blk[b->in[k].src_blk].out[b->in[k].src_port].width;
    int before = 0, after = 0;
    for (int k = 0; k < b->n_out; k++)
        before += b->out[k].width > 0;
    if (b->type->widths)
        b->type->widths(b);
    else
        default_widths(b);
    for (int k = 0; k < b->n_out; k++)
        after += b->out[k].width > 0;
    return after != before;
}

/* When nothing more follows, a loop passes widths round: give the first
 * unresolved output of a block without direct feedthrough (or, in a loop
 * of feedthrough blocks -- an algebraic loop the sort will report -- of any
 * block) width 1.  Outputs only ever get resolved, so the two cursors only
 * move forward.  The block, or -1 if every output is resolved. */
static int fix_stalled(Model *m, int cursor[2])
{
    for (int any = 0; any < 2; any++)
        for (; cursor[any] < m->n_blk; cursor[any]++) {
            BlockCtx *b = &m->blk[cursor[any]];
            int ft = 0;
            for (int k = 0; k < b->n_in; k++)
                ft |= b->in[k].feedthrough;
            if (ft && !any)
                continue;
            for (int k = 0; k < b->n_out; k++)
                if (!b->out[k].width) {
                    b->out[k].width = 1;
                    return cursor[any];
                }
        }
    return -1;
}

/* Widths flow from sources to destinations: a worklist of blocks to visit,
 * a block visited again when one of its sources resolves an output, so the
 * work is linear in blocks and signals whatever their order in the file. */
static int infer_widths(Cx *cx)
{
    Model *m = cx->m;
    int n = m->n_blk, ne = 0;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < m->blk[i].n_in; k++)
            ne += m->blk[i].in[k].src_blk >= 0;
    int *off = calloc((size_t)n + 2, sizeof *off), *dst = malloc(((size_t)ne + 1) * sizeof *dst);
    int *queue = malloc(((size_t)n + 1) * sizeof *queue);
    unsigned char *inq = malloc((size_t)n + 1);
    if (!off || !dst || !queue || !inq) {
        free(off), free(dst), free(queue), free(inq);
        return nomem(cx);
    }
    for (int i = 0; i < n; i++)         /* destinations of each block, grouped by source */
        for (int k = 0; k < m->blk[i].n_in; k++)
            if (m->blk[i].in[k].src_blk >= 0)
                off[m->blk[i].in[k].src_blk + 2]++;
    for (int i = 0; i < n; i++)
        off[i + 2] += off[i + 1];
    for (int i = 0; i < n; i++)
        for (int k = 0; k < m->blk[i].n_in; k++)
            if (m->blk[i].in[k].src_blk >= 0)
                dst[off[m->blk[i].in[k].src_blk + 1]++] = i;
    /* the queue is a ring of at most n blocks, each in it at most once */
    int head = 0, len = n, cursor[2] = { 0, 0 };
    for (int i = 0; i < n; i++) {
        queue[i] = i;
        inq[i] = 1;
    }
    for (;;) {
        while (len > 0) {
            int i = queue[head];
            head = (head + 1) % n;
            len--;
            inq[i] = 0;
            if (!visit_widths(m, &m->blk[i]))
                continue;
            for (int e = off[i]; e < off[i + 1]; e++)
                if (!inq[dst[e]]) {
                    inq[dst[e]] = 1;
                    queue[(head + len++) % n] = dst[e];
                }
        }
        int f = fix_stalled(m, cursor);
        if (f < 0)
            break;
        queue[head] = f;        /* the queue is empty: go on from f and its destinations */
        inq[f] = 1;
        len = 1;
        for (int e = off[f]; e < off[f + 1]; e++)
            if (!inq[dst[e]]) {
                inq[dst[e]] = 1;
                queue[(head + len++) % n] = dst[e];
            }
    }
    free(off);
    free(dst);
    free(queue);
    free(inq);
    int rc = 0;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        for (int k = 0; k < b->n_out; k++)
            if (b->out[k].width <= 0) {
                berr(cx, b, b->loc, "cannot infer the width of output '%s'", b->out[k].name);
                diag_hint(cx->d, "its inputs form a loop of blocks that pass widths on; give a width explicitly");
                rc = -1;
            }
        for (int k = 0; k < b->n_in; k++) {
            InPort *in = &b->in[k];
            if (in->req_width > 0 && in->width > 0 && in->width != in->req_width) {
                const BlockCtx *o = &m->blk[in->src_blk];
                berr(cx, b, in->loc, "input '%s' needs width %d, but '%s.%s' has width %d",
                     in->name, in->req_width, o->path, o->out[in->src_port].name, in->width);
                rc = -1;
            }
        }
    }
    return rc;
}

/*---- scopes ----*/

/* A scope writes DIR/<stem>.csv and .png through temporary files named
 * ".<stem>.csv.tmp<pid>.<ns>.<n>" (trace.c): the stem leaves room for them
 * within NAME_MAX. */
#define STEM_MAX (NAME_MAX - 40)

static int find_pidx(const BlockType *t, const char *name)
{
    for (int k = 0; k < t->n_params; k++)
        if (strcmp(t->params[k].name, name) == 0)
            return k;
    return -1;
}

static int make_scopes(Cx *cx)
{
    Model *m = cx->m;
    int rc = 0;
    for (int i = 0; i < m->n_blk; i++)
        if (m->blk[i].type->flags & BT_SCOPE)
            m->n_scope++;
    m->scope = calloc((size_t)m->n_scope + 1, sizeof *m->scope);
    m->scope_blk = calloc((size_t)m->n_scope + 1, sizeof *m->scope_blk);
    if (!m->scope || !m->scope_blk) {
        m->n_scope = 0;
        return nomem(cx);
    }
    int s = 0;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (!(b->type->flags & BT_SCOPE))
            continue;
        ScopeRec *r = &m->scope[s];
        m->scope_blk[s++] = i;
        r->path = strdup(b->path);
        r->stem = strdup(b->path);
        r->model = strdup(m->name);
        r->plot = calloc((size_t)b->n_in + 1, sizeof *r->plot);
        if (!r->path || !r->stem || !r->model || !r->plot)
            return nomem(cx);
        r->n_plots = b->n_in;
        for (char *c = r->stem; *c; c++)
            if (*c == '/')
                *c = '.';
        if (strlen(r->stem) > STEM_MAX) {
            berr(cx, b, b->loc, "its files would be named '%.40s...%s.csv' (%zu bytes), longer "
                 "than file names may be", r->stem, r->stem + strlen(r->stem) - 20,
                 strlen(r->stem) + 4);
            diag_hint(cx->d, "a scope's file name is its path with '/' as '.': shorten the names "
                      "of the scope and its subsystems to %d bytes in all", STEM_MAX);
            rc = -1;
        }
        int it = find_pidx(b->type, "traces"), ilo = find_pidx(b->type, "ymin"), ihi = find_pidx(b->type, "ymax");
        int nlo = 0, nhi = 0;
        const double *lo = ilo >= 0 ? blk_pv(b, ilo, &nlo) : NULL;
        const double *hi = ihi >= 0 ? blk_pv(b, ihi, &nhi) : NULL;
        if ((nlo > 1 && nlo != b->n_in) || (nhi > 1 && nhi != b->n_in)) {
            berr(cx, b, b->loc, "ymin/ymax need one value per plot (%d plots) or one for all", b->n_in);
            rc = -1;
        }
        int n_cols = 0;         /* r->n_cols once r->col is there (trace_free reads it) */
        for (int k = 0; k < b->n_in; k++) {
            ScopePlot *pl = &r->plot[k];
            if (!(pl->label = strdup(b->in[k].name)))
                return nomem(cx);
            pl->col0 = n_cols;
            pl->width = b->in[k].width;
            pl->ymin = nlo == 1 ? lo[0] : nlo > k ? lo[k] : NAN;
            pl->ymax = nhi == 1 ? hi[0] : nhi > k ? hi[k] : NAN;
            n_cols += pl->width;
        }
        if (!(r->col = calloc((size_t)n_cols + 1, sizeof *r->col)))
            return nomem(cx);
        r->n_cols = n_cols;
        for (int k = 0; k < b->n_in; k++) {
            ScopePlot *pl = &r->plot[k];
            int nn = 0;
            const char *const *names = it >= 0 ? blk_plist2(b, it, k, &nn) : NULL;
            if (names && nn != pl->width) {
                berr(cx, b, b->p[it].loc, "plot '%s' has %d traces but %d trace names", pl->label, pl->width, nn);
                rc = -1;
                names = NULL;
            }
            for (int j = 0; j < pl->width; j++) {
                char buf[1024];
                if (pl->width == 1 && !names)
                    snprintf(buf, sizeof buf, "%s", pl->label);
                else if (names)
                    snprintf(buf, sizeof buf, "%s:%s", pl->label, names[j]);
                else
                    snprintf(buf, sizeof buf, "%s[%d]", pl->label, j + 1);
                if (!(r->col[pl->col0 + j] = strdup(buf)))
                    return nomem(cx);
            }
        }
    }
    return rc;
}

/*---- the whole compile ----*/

static int setup_blocks(Cx *cx)
{
    Model *m = cx->m;
    int rc = 0;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        b->scope = cx->bscope[i];      /* for blk_pprog; subsystem scopes end with the compile */
        if (b->type->setup && b->type->setup(b) != 0)
            rc = -1;
        b->scope = NULL;
        if (b->type->flags & BT_PHYSICAL && !b->type->stamp) {
            berr(cx, b, b->loc, "physical block without a stamp (library bug)");
            rc = -1;
        }
    }
    if (rc)
        return rc;
    /* states, zero crossings, buffers */
    m->nx = 0;
    m->nzc = 0;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        b->x_off = m->nx;
        m->nx += b->nx;
        b->zc_off = m->nzc;
        m->nzc += b->nzc;
        b->d = calloc((size_t)b->nd + 1, sizeof *b->d);
        b->mode = calloc((size_t)b->nmode + 1, sizeof *b->mode);
        if (!b->d || !b->mode)
            return nomem(cx);
        for (int k = 0; k < b->n_out; k++) {
            b->out[k].y = calloc((size_t)b->out[k].width + 1, sizeof(double));
            b->out[k].ydot = calloc((size_t)b->out[k].width + 1, sizeof(double));
            if (!b->out[k].y || !b->out[k].ydot)
                return nomem(cx);
        }
        if (b->period < 0) {
            berr(cx, b, b->loc, "sample time must be positive (got %g)", b->period);
            rc = -1;
        }
    }
    return rc;
}

static int init_blocks(Cx *cx)
{
    Model *m = cx->m;
    int rc = 0;
    m->x = calloc((size_t)m->nx + 1, sizeof *m->x);
    m->dx = calloc((size_t)m->nx + 1, sizeof *m->dx);
    if (!m->x || !m->dx)
        return nomem(cx);
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (b->type->init && b->type->init(b) != 0)
            rc = -1;
    }
    return rc;
}

static int check_inputs(Cx *cx)
{
    int rc = 0;
    Model *m = cx->m;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        for (int k = 0; k < b->n_in; k++)
            if (b->in[k].src_blk < 0) {
                if (strcmp(b->type->name, "Inport") == 0)
                    berr(cx, b, b->loc, "subsystem input '%s' is not connected outside the subsystem", b->path);
                else
                    berr(cx, b, b->loc, "input '%s' is not connected", b->in[k].name);
                diag_hint(cx->d, "add a signal {\"from\": ..., \"to\": \"%s.%s\"}",
                          strrchr(b->path, '/') ? strrchr(b->path, '/') + 1 : b->path, b->in[k].name);
                rc = -1;
            }
        if (b->type->flags & BT_PHYSICAL)
            continue;     /* a sensor's or friction's extra outputs are optional */
        for (int k = 0; k < b->n_out; k++)
            if (!b->out[k].n_dest)
                diag_warn(cx->d, b->file, b->loc.line, b->loc.col, "block '%s' (blocks[%d]): output '%s' is not connected",
                          b->path, b->index, b->out[k].name);
    }
    return rc;
}

Model *model_compile(Diagram *dg, const SetArg *set, int n_set, DiagList *d)
{
    Model *m = calloc(1, sizeof *m);
    if (!m) {
        diag_err(d, dg->file, 0, 0, "out of memory while compiling the model");
        dgm_free(dg);
        return NULL;
    }
    m->dg = dg;
    m->diag = d;
    m->file = strdup(dg->file);
    m->name = strdup(dg->name);
    m->sim = dg->sim;
    m->t = NAN;
    Cx cx = { .m = m, .d = d, .set = set, .n_set = n_set };
    cx.set_used = calloc((size_t)n_set + 1, 1);
    int rc = 0;

    m->vars = ex_scope_new(NULL);
    if (!m->file || !m->name || !cx.set_used || !m->vars) {
        nomem(&cx);
        goto fail;
    }
    if (run_script(&cx, m->vars, dg) != 0 || eval_vars(&cx, m->vars, dg, dg->vars, dg->n_vars, "variable") != 0 ||
        apply_var_sets(&cx, m->vars) != 0)
        goto fail;
    if (flatten(&cx, dg, "", m->vars) != 0)
        goto fail;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (!(b->p = calloc((size_t)b->type->n_params + 1, sizeof *b->p))) {
            rc = nomem(&cx);
            break;
        }
        for (int k = 0; k < b->type->n_params; k++)
            if (eval_param(&cx, b, k) != 0)
                rc = -1;
    }
    for (int k = 0; k < n_set; k++)
        if (!cx.set_used[k]) {
            const char *lhs = set[k].lhs, *dot = strrchr(lhs, '.');
            char path[1024];
            snprintf(path, sizeof path, "%.*s", (int)(dot - lhs), lhs);
            int bi = names_get(&cx.paths, path, strlen(path)), si = -1;
            for (int j = 0; j < cx.n_sub; j++)
                if (strncmp(cx.sub[j].prefix, path, strlen(path)) == 0 && cx.sub[j].prefix[strlen(path)] == '/' &&
                    !cx.sub[j].prefix[strlen(path) + 1])
                    si = j;
            if (si >= 0) {
                const Diagram *sg = cx.sub[si].g;
                const char *cand[128];
                char list[1024] = "";
                int nc = 0;
                for (int j = 0; j < sg->n_mask && nc < 128; j++) {
                    cand[nc++] = sg->mask[j].name;
                    size_t l = strlen(list);
                    snprintf(list + l, sizeof list - l, "%s'%s'", j ? ", " : "", sg->mask[j].name);
                }
                const char *near = diag_nearest(dot + 1, cand, nc);
                diag_err(d, NULL, 0, 0, "--set %s=%s: subsystem '%s' has no mask parameter '%s'%s%s%s", lhs,
                         set[k].expr, path, dot + 1, DIAG_DYM(near));
                diag_hint(d, "its mask parameters: %s", nc ? list : "none");
            } else if (bi < 0) {
                const char *cand[1024];
                int nc = 0;
                for (int i = 0; i < m->n_blk && nc < 1024; i++)
                    cand[nc++] = m->blk[i].path;
                for (int s = 0; s < cx.n_sub && nc < 1024; s++)
                    cand[nc++] = cx.sub[s].prefix;
                const char *near = diag_nearest(path, cand, nc);
                diag_err(d, NULL, 0, 0, "--set %s=%s: no block '%s'%s%s%s", lhs, set[k].expr, path,
                         DIAG_DYM(near));
            } else {
                const BlockType *t = m->blk[bi].type;
                const char *cand[128];
                for (int j = 0; j < t->n_params && j < 128; j++)
                    cand[j] = t->params[j].name;
                const char *near = diag_nearest(dot + 1, cand, t->n_params);
                diag_err(d, NULL, 0, 0, "--set %s=%s: block '%s' (%s) has no parameter '%s'%s%s%s", lhs,
                         set[k].expr, path, t->name, dot + 1, DIAG_DYM(near));
            }
            rc = -1;
        }
    if (rc)
        goto fail;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        if (default_ports(b) != 0)
            rc = nomem(&cx);
        else if (b->type->ports && b->type->ports(b) != 0)
            rc = -1;
        else if (!ports_ok(b))
            rc = nomem(&cx);
    }
    if (rc)
        goto fail;
    if (connect_signals(&cx, dg, "") != 0)
        rc = -1;
    for (int s = 0; s < cx.n_sub; s++)
        if (connect_signals(&cx, cx.sub[s].g, cx.sub[s].prefix) != 0)
            rc = -1;
    if (rc || resolve_goto_from(&cx) != 0)
        goto fail;
    if (check_inputs(&cx) != 0 || infer_widths(&cx) != 0 || build_nodes(&cx) != 0)
        goto fail;
    if (setup_blocks(&cx) != 0 || make_scopes(&cx) != 0)
        goto fail;
    sched_mark_rates(m);
    if (init_blocks(&cx) != 0 || net_compile(m, d) != 0)
        goto fail;
    /* the network slots were appended to m->nx: grow the state buffers */
    double *x = realloc(m->x, (size_t)(m->nx + 1) * sizeof *m->x);
    if (x)
        m->x = x;
    double *dx = realloc(m->dx, (size_t)(m->nx + 1) * sizeof *m->dx);
    if (dx)
        m->dx = dx;
    if (!x || !dx) {
        nomem(&cx);
        goto fail;
    }
    for (int n = 0; n < m->n_net; n++)
        for (int k = 0; k < m->net[n]->nx_max; k++)
            m->x[m->net[n]->x_off + k] = m->dx[m->net[n]->x_off + k] = 0;
    if (net_start(m, d) != 0 || sched_sort(m, d) != 0)
        goto fail;
    if (!m->sim.reltol || m->sim.reltol != m->sim.reltol)
        m->sim.reltol = 1e-3;
    goto done;
fail:
    model_free(m);
    m = NULL;
done:
    for (int s = 0; s < cx.n_sub; s++) {
        ex_scope_free(cx.sub[s].scope);
        free(cx.sub[s].prefix);
    }
    free(cx.sub);
    free(cx.bscope);
    free(cx.bsrc);
    names_free(&cx.paths);
    free(cx.pkey0);
    free(cx.set_used);
    return m;
}

static void free_pval(PVal *p)
{
    ex_free(&p->v);
    free(p->s);
    for (int i = 0; p->list && i < p->n_list; i++)
        free(p->list[i]);
    free(p->list);
    for (int i = 0; p->list2 && i < p->n_list; i++) {
        for (int j = 0; p->list2[i] && j < p->n2[i]; j++)
            free(p->list2[i][j]);
        free(p->list2[i]);
    }
    free(p->list2);
    free(p->n2);
}

void model_free(Model *m)
{
    if (!m)
        return;
    for (int i = 0; i < m->n_blk; i++) {
        BlockCtx *b = &m->blk[i];
        for (int k = 0; b->p && k < b->type->n_params; k++)
            free_pval(&b->p[k]);
        free(b->p);
        for (int k = 0; k < b->n_in; k++)
            free(b->in[k].name);
        free(b->in);
        for (int k = 0; k < b->n_out; k++) {
            free(b->out[k].name);
            free(b->out[k].y);
            free(b->out[k].ydot);
        }
        free(b->out);
        if (b->priv_fini && b->priv)
            b->priv_fini(b->priv);
        free(b->priv);
        free(b->d);
        free(b->drive);
        free(b->feeds);
        free(b->drive_rate);
        free(b->mode);
        free(b->node);
        free(b->phys_off);
        free(b->path);
    }
    free(m->blk);
    free(m->evonly);
    sched_cache_free(m);
    for (int n = 0; n < m->n_net; n++)
        net_free(m->net[n]);
    free(m->net);
    for (int s = 0; s < m->n_scope; s++)
        trace_free(&m->scope[s]);
    free(m->scope);
    free(m->scope_blk);
    free(m->sched);
    free(m->x);
    free(m->dx);
    ex_scope_free(m->vars);
    dgm_free(m->dg);
    free(m->name);
    free(m->file);
    free(m);
}
