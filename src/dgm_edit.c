/* dgm_edit.c: `flange set MODEL A=EXPR...`: rewrites parameter values and
 * model variables in a diagram file, changing only the bytes of the values
 * concerned (or inserting one member for a new key), so that a diff shows
 * exactly the edit.  Positions come from dgm_read.c's position pass; the
 * result is checked by reading it back before it atomically replaces the file.
 * SPDX-License-Identifier: MIT */
#include "dgm.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "diag.h"
#include "model.h"
#include "registry.h"

/* One step from a container to a child: a member key or an array index. */
typedef struct Step { const char *key; int index; } Step;

typedef struct Set {            /* one assignment being applied */
    const char *path;           /* the file, for messages */
    const char *assign;         /* as given, for messages */
    DiagList *d;
} Set;

static int set_err(const Set *s, DgLoc at, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int set_err(const Set *s, DgLoc at, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    diag_err(s->d, s->path, at.line, at.col, "set '%s': %s", s->assign, msg);
    return -1;
}

/*---- text edits ----*/

/* Out of memory, these return NULL, and so do they when given a NULL. */

/* text with bytes [a, b) replaced by ins (a new allocation; text is freed). */
static char *replace_bytes(char *text, size_t a, size_t b, const char *ins)
{
    if (!text || !ins) {
        free(text);
        return NULL;
    }
    size_t n = strlen(text), k = strlen(ins);
    char *out = malloc(n - (b - a) + k + 1);
    if (!out) {
        free(text);
        return NULL;
    }
    memcpy(out, text, a);
    memcpy(out + a, ins, k);
    memcpy(out + a + k, text + b, n - b + 1);
    free(text);
    return out;
}

/* The whitespace that begins the line holding byte off. */
static char *line_indent(const char *text, size_t off)
{
    size_t b = off;
    while (b > 0 && text[b - 1] != '\n')
        b--;
    size_t e = b;
    while (text[e] == ' ' || text[e] == '\t')
        e++;
    return strndup(text + b, e - b);
}

static char *cat(const char *a, const char *b, const char *c, const char *d, const char *e)
{
    if (!a || !b || !c || !d || !e)
        return NULL;
    size_t n = strlen(a) + strlen(b) + strlen(c) + strlen(d) + strlen(e);
    char *s = malloc(n + 1);
    if (s)
        snprintf(s, n + 1, "%s%s%s%s%s", a, b, c, d, e);
    return s;
}

/* Add member `key: val` (key already JSON text) to object obj: as a new line
 * after its last member with that member's indentation, or, for an object
 * written on one line, on that line.  before >= 0 puts it in front of member
 * `before` instead. */
static char *insert_member(char *text, const DgTok *obj, const char *key, const char *val,
                           int before)
{
    char *member = cat(key, ": ", val, "", ""), *ins, *out;
    if (!text) {
        ins = out = NULL;
    } else if (obj->n == 0) {
        ins = cat("{ ", member, " }", "", "");
        out = replace_bytes(text, obj->start, obj->end, ins);
    } else if (before >= 0) {
        const DgMember *m = &obj->mem[before];
        char *ind = line_indent(text, m->key_start);
        ins = m->key_loc.line == obj->loc.line ? cat(member, ", ", "", "", "")
                                               : cat(member, ",\n", ind, "", "");
        out = replace_bytes(text, m->key_start, m->key_start, ins);
        free(ind);
    } else {
        const DgMember *m = &obj->mem[obj->n - 1];
        size_t at = obj->item[obj->n - 1].end;
        char *ind = line_indent(text, m->key_start);
        ins = m->key_loc.line == obj->loc.line ? cat(", ", member, "", "", "")
                                               : cat(",\n", ind, member, "", "");
        out = replace_bytes(text, at, at, ins);
        free(ind);
    }
    free(ins);
    free(member);
    return out;
}

static const DgTok *walk(const DgTok *t, const Step *st, int n)
{
    for (int k = 0; k < n && t; k++) {
        if (st[k].key)
            t = dgm_tok_get(t, st[k].key, NULL);
        else
            t = t->kind == '[' && st[k].index < t->n ? &t->item[st[k].index] : NULL;
    }
    return t;
}

/*---- values ----*/

/* A JSON number as written by a person: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)? */
static int is_number_literal(const char *s)
{
    const char *p = s;
    if (*p == '-')
        p++;
    if (*p == '0')
        p++;
    else if (*p >= '1' && *p <= '9')
        while (*p >= '0' && *p <= '9')
            p++;
    else
        return 0;
    if (*p == '.') {
        if (!(*++p >= '0' && *p <= '9'))
            return 0;
        while (*p >= '0' && *p <= '9')
            p++;
    }
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-')
            p++;
        if (!(*p >= '0' && *p <= '9'))
            return 0;
        while (*p >= '0' && *p <= '9')
            p++;
    }
    return *p == 0 && isfinite(strtod(s, NULL));
}

static char *json_text(json_t *v)
{
    char *s = v ? json_dumps(v, JSON_ENCODE_ANY) : NULL;
    json_decref(v);
    return s;
}

/* A string as JSON text (jansson escapes it); NULL if s is not UTF-8. */
static char *quote(const char *s)
{
    return json_text(json_string(s));
}

enum { KIND_VALUE = -1 };      /* a variable or mask parameter: like PK_EXPR */

/* The JSON text for EXPR given to a parameter of kind `kind`: a number when
 * it is a number literal, otherwise a string (lists and booleans keep their
 * JSON types).  NULL after reporting. */
static char *value_json(const Set *s, DgLoc at, const char *pname, int kind,
                        const char *choices, const char *expr)
{
    if (kind == PK_STRLIST || kind == PK_STRLIST2) {
        json_error_t je;
        json_t *v = json_loads(expr, JSON_DECODE_ANY, &je);
        int ok = json_is_array(v);
        size_t i;
        json_t *x;
        json_array_foreach(v, i, x) {
            if (json_is_string(x) || (kind == PK_STRLIST2 && json_is_null(x)))
                continue;
            size_t j;
            json_t *y;
            ok &= kind == PK_STRLIST2 && json_is_array(x);
            json_array_foreach(x, j, y)
                ok &= json_is_string(y);
        }
        if (!ok) {
            json_decref(v);
            set_err(s, at, "parameter '%s' takes a JSON array of %s, e.g. %s", pname,
                    kind == PK_STRLIST ? "strings" : "arrays of strings or null",
                    kind == PK_STRLIST ? "'[\"a\", \"b\"]'" : "'[[\"a\", \"b\"], null]'");
            return NULL;
        }
        return json_text(v);
    }
    if (kind == PK_CHOICE) {
        const char *cand[32];
        char opts[32][64];
        int n = 0;
        for (const char *p = choices ? choices : ""; *p && n < 32;) {
            size_t k = strcspn(p, "|");
            snprintf(opts[n], sizeof opts[n], "%.*s", (int)k, p);
            cand[n] = opts[n];
            if (strcmp(opts[n], expr) == 0)
                return quote(expr);
            n++;
            p += k + (p[k] == '|');
        }
        const char *near = diag_nearest(expr, cand, n);
        set_err(s, at, "parameter '%s': '%s' is not one of %s%s%s%s", pname, expr,
                choices ? choices : "", DIAG_DYM(near));
        return NULL;
    }
    if (kind == PK_BOOL && (strcmp(expr, "true") == 0 || strcmp(expr, "false") == 0))
        return strdup(expr);
    if (kind != PK_STRING && is_number_literal(expr))
        return strdup(expr);
    char *q = quote(expr);
    if (!q)
        set_err(s, at, "the value is not valid UTF-8");
    return q;
}

/*---- resolving an assignment ----*/

static char *trim(const char *s, size_t n)
{
    while (n && (*s == ' ' || *s == '\t'))
        s++, n--;
    while (n && (s[n - 1] == ' ' || s[n - 1] == '\t'))
        n--;
    return strndup(s, n);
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

/* " (did you mean 'x'?)" or "" */
static const char *dym(char *buf, size_t n, const char *near)
{
    if (!near)
        return "";
    snprintf(buf, n, " (did you mean '%s'?)", near);
    return buf;
}

static const DgBlock *find_block(const Diagram *g, const char *name, const char **near)
{
    const char **names = malloc(((size_t)g->n_blocks + 1) * sizeof *names);
    const DgBlock *found = NULL;
    for (int k = 0; k < g->n_blocks; k++) {
        names[k] = g->blocks[k].name;
        if (strcmp(names[k], name) == 0)
            found = &g->blocks[k];
    }
    *near = found ? NULL : diag_nearest(name, names, g->n_blocks);
    free(names);
    return found;
}

/* Where an assignment goes: the object that holds the key, as steps from
 * the root, and how its value is written. */
typedef struct Target {
    Step step[128];
    int n_step;
    const char *key;            /* the member (points into the assignment) */
    int kind;                   /* ParamKind or KIND_VALUE */
    const char *choices;
    DgLoc loc;                  /* for messages: the block */
} Target;

/* "Sub/Inner.param": the block, through inline subsystems, and its parameter. */
static int resolve_block(const Set *s, const Diagram *g, const char *lhs, Target *tg)
{
    const char *dot = strchr(lhs, '.'), *p = lhs;
    const Diagram *cur = g;
    const DgBlock *b = NULL;
    char dbuf[200];
    tg->key = dot + 1;
    tg->kind = KIND_VALUE;
    while (p < dot) {
        size_t k = strcspn(p, "/");
        if (p + k > dot)
            k = (size_t)(dot - p);
        char *comp = strndup(p, k);
        const char *near;
        b = find_block(cur, comp, &near);
        if (!b) {
            if (cur == g)
                set_err(s, (DgLoc){ 0, 0 }, "no block '%s'%s", comp, dym(dbuf, sizeof dbuf, near));
            else
                set_err(s, (DgLoc){ 0, 0 }, "no block '%s' in subsystem '%.*s'%s", comp,
                        (int)(p - 1 - lhs), lhs, dym(dbuf, sizeof dbuf, near));
            free(comp);
            return -1;
        }
        free(comp);
        if (tg->n_step + 2 > COUNT(tg->step))
            return set_err(s, b->loc, "the block path is too deep");
        tg->step[tg->n_step++] = (Step){ "blocks", 0 };
        tg->step[tg->n_step++] = (Step){ NULL, b->index };
        p += k;
        if (p == dot)
            break;
        p++;                                    /* past '/' */
        if (strcmp(b->type, "Subsystem") != 0)
            return set_err(s, b->loc, "block '%s' (%s) is not a Subsystem", b->name, b->type);
        if (b->sub_file)
            return set_err(s, b->loc, "block '%s' is a subsystem from file '%s': set '%s' in "
                           "that file", b->name, b->sub->file, p);
        cur = b->sub;
    }
    if (!b)
        return set_err(s, (DgLoc){ 0, 0 }, "no block name before '.'");
    tg->loc = b->loc;
    const char *param = tg->key;
    if (!*param)
        return set_err(s, b->loc, "no parameter name after '.'");
    const BlockType *bt = strcmp(b->type, "Subsystem") == 0 ? NULL : reg_find(b->type);
    int n = bt ? bt->n_params : b->sub->n_mask, known = 0;
    const char **names = malloc(((size_t)n + 1) * sizeof *names);
    for (int k = 0; k < n; k++) {
        names[k] = bt ? bt->params[k].name : b->sub->mask[k].name;
        if (strcmp(names[k], param) == 0) {
            known = 1;
            if (bt) {
                tg->kind = (int)bt->params[k].kind;
                tg->choices = bt->params[k].choices;
            }
        }
    }
    if (!known) {
        const char *near = diag_nearest(param, names, n);
        if (bt)
            set_err(s, b->loc, "block '%s' (%s) has no parameter '%s'%s", b->name, b->type,
                    param, dym(dbuf, sizeof dbuf, near));
        else
            set_err(s, b->loc, "subsystem '%s' has no mask parameter '%s'%s", b->name, param,
                    dym(dbuf, sizeof dbuf, near));
        char list[1024] = "";
        for (int k = 0; k < n; k++) {
            size_t l = strlen(list);
            snprintf(list + l, sizeof list - l, "%s%s", k ? ", " : "", names[k]);
        }
        if (!near && n)
            diag_hint(s->d, "%s of '%s': %s", bt ? "parameters" : "mask parameters",
                      bt ? bt->name : b->name, list);
        else if (!near && b->sub_file)
            diag_hint(s->d, "the blocks inside '%s' are set in that file", b->sub->file);
        else if (!near && !bt)
            diag_hint(s->d, "'%s' declares no \"mask\"; its blocks are set as '%s/Block.param'",
                      b->name, b->name);
        free(names);
        return -1;
    }
    free(names);
    return 0;
}

/* Apply one assignment to *text (the current edited text). */
static int apply(const Set *s, const Diagram *g, char **text)
{
    const char *a = s->assign, *eq = strchr(a, '=');
    if (!eq)
        return set_err(s, (DgLoc){ 0, 0 }, "expected NAME=EXPR or Block.param=EXPR");
    char *lhs = trim(a, (size_t)(eq - a)), *expr = trim(eq + 1, strlen(eq + 1));
    char *val = NULL;
    Target tg = { .kind = KIND_VALUE };
    int rc = -1, variable = !strchr(lhs, '.') && !strchr(lhs, '/');
    if (!*lhs) {
        set_err(s, (DgLoc){ 0, 0 }, "nothing before '='");
        goto out;
    }
    if (!*expr) {
        set_err(s, (DgLoc){ 0, 0 }, "empty expression after '='");
        goto out;
    }
    if (variable) {
        if (!is_ident(lhs)) {
            set_err(s, (DgLoc){ 0, 0 }, "'%s' is not a variable name (a letter, then letters, "
                    "digits or '_')", lhs);
            goto out;
        }
        tg.step[tg.n_step++] = (Step){ "variables", 0 };
        tg.key = lhs;
    } else if (!strchr(lhs, '.')) {
        set_err(s, (DgLoc){ 0, 0 }, "expected 'Block.param' or 'Sub/Block.param' before '='");
        goto out;
    } else if (resolve_block(s, g, lhs, &tg) < 0) {
        goto out;
    }
    val = value_json(s, tg.loc, tg.key, tg.kind, tg.choices, expr);
    char *key = quote(tg.key);
    if (!val || !key) {
        if (!key)
            set_err(s, (DgLoc){ 0, 0 }, "the name is not valid UTF-8");
        free(key);
        goto out;
    }
    DgTok *root = dgm_tok_parse(*text, strlen(*text));
    if (!root) {
        set_err(s, (DgLoc){ 0, 0 }, "%s", errno == ENOMEM ? "out of memory" : "internal error: "
                "the edited text is not JSON");
        free(key);
        goto out;
    }
    const DgTok *obj = walk(root, tg.step, tg.n_step), *cur;
    int before = -1;
    if (!obj && variable && root && root->kind == '{') {
        /* No "variables" yet: a new member of the top level, before "blocks"
         * where the reader of the file expects it. */
        dgm_tok_get(root, "blocks", &before);
        int anchor = before >= 0 ? before : root->n - 1;
        char *ind = anchor >= 0 ? line_indent(*text, root->mem[anchor].key_start) : strdup("");
        char *ind2 = ind ? cat(ind, *ind ? ind : "  ", "", "", "") : NULL;
        char *body;
        if (anchor < 0 || root->mem[anchor].key_loc.line == root->loc.line) {
            body = cat("{ ", key, ": ", val, " }");
        } else {
            char *head = cat("{\n", ind2, key, ": ", val);
            body = cat(head, "\n", ind, "}", "");
            free(head);
        }
        *text = insert_member(*text, root, "\"variables\"", body, before);
        free(body);
        free(ind2);
        free(ind);
        rc = 0;
    } else if (!obj || obj->kind != '{') {
        set_err(s, tg.loc, "internal error: the position pass lost the object");
    } else if ((cur = dgm_tok_get(obj, tg.key, NULL)) != NULL) {
        *text = replace_bytes(*text, cur->start, cur->end, val);
        rc = 0;
    } else {
        *text = insert_member(*text, obj, key, val, -1);
        rc = 0;
    }
    dgm_tok_free(root);
    free(key);
    if (!*text)
        rc = set_err(s, (DgLoc){ 0, 0 }, "out of memory");
out:
    free(val);
    free(lhs);
    free(expr);
    return rc;
}

/*---- writing ----*/

/* Replace path by text atomically: a temporary file in the same directory
 * with the original's owner and mode, flushed to disk, then renamed over the
 * original (st: the original's, as locked). */
static int replace_file(const char *path, const char *text, const struct stat *st, int force,
                        DiagList *d)
{
    char real[PATH_MAX];
    const char *target = realpath(path, real) ? real : path;
    const char *slash = strrchr(target, '/');
    size_t nd = slash ? (size_t)(slash - target) : 0;
    const char *base = slash ? slash + 1 : target;
    size_t nt = nd + strlen(base) + 16;
    char *tmp = malloc(nt);
    if (!tmp) {
        diag_err(d, path, 0, 0, "out of memory (the file is unchanged)");
        return -1;
    }
    snprintf(tmp, nt, "%.*s%s.%s.XXXXXX", (int)nd, target, slash ? "/" : "", base);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        diag_err(d, path, 0, 0, "cannot create a temporary file next to it: %s", strerror(errno));
        free(tmp);
        return -1;
    }
    size_t n = strlen(text), done = 0;
    int e = 0;
    while (done < n && !e) {
        ssize_t k = write(fd, text + done, n - done);
        if (k < 0 && errno != EINTR)
            e = errno;
        else if (k > 0)
            done += (size_t)k;
    }
    /* the owner first: changing it clears set-id bits, which the mode restores */
    if (!e && (st->st_uid != geteuid() || st->st_gid != getegid()) &&
        fchown(fd, st->st_uid, st->st_gid) != 0) {
        if (!force) {
            diag_err(d, path, 0, 0, "cannot keep its owner and group (%ld:%ld) in the new file: "
                     "%s (the file is unchanged)", (long)st->st_uid, (long)st->st_gid, strerror(errno));
            diag_hint(d, "flange set --force replaces it anyway, owned by you");
            e = -1;
        } else {
            diag_warn(d, path, 0, 0, "the new file is owned by you, not %ld:%ld", (long)st->st_uid,
                      (long)st->st_gid);
        }
    }
    if (!e && fchmod(fd, st->st_mode & 07777) != 0)
        e = errno;
    if (!e && fsync(fd) != 0)
        e = errno;
    if (close(fd) != 0 && !e)
        e = errno;
    if (!e && rename(tmp, target) != 0)
        e = errno;
    if (e) {
        if (e > 0)
            diag_err(d, path, 0, 0, "cannot write the file: %s (it is unchanged)", strerror(e));
        unlink(tmp);
        free(tmp);
        return -1;
    }
    char *dir = nd ? strndup(target, nd) : strdup(slash ? "/" : ".");
    int dfd = dir ? open(dir, O_RDONLY | O_DIRECTORY) : -1;
    if (dfd >= 0) {                     /* make the rename itself durable */
        fsync(dfd);
        close(dfd);
    }
    free(dir);
    free(tmp);
    return 0;
}

/* An exclusive lock on the model file, so that two `flange set` on it take
 * turns instead of one losing the other's edit.  The lock is on the file
 * that path names once it is held: a set that waited while the other
 * replaced the file locks the new one.  The descriptor, or -1. */
static int lock_model(const char *path, struct stat *st, DiagList *d)
{
    for (int attempt = 0; attempt < 1000; attempt++) {
        int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
        if (fd < 0 || fstat(fd, st) != 0) {
            diag_err(d, path, 0, 0, "cannot read the diagram file: %s", strerror(errno));
            if (fd >= 0)
                close(fd);
            return -1;
        }
        if (!S_ISREG(st->st_mode)) {
            diag_err(d, path, 0, 0, "cannot edit it: it is not a regular file");
            close(fd);
            return -1;
        }
        int rc;
        while ((rc = flock(fd, LOCK_EX)) != 0 && errno == EINTR)
            ;
        struct stat now;
        if (rc != 0) {
            diag_err(d, path, 0, 0, "cannot lock the file for editing: %s", strerror(errno));
            close(fd);
            return -1;
        }
        if (stat(path, &now) == 0 && now.st_dev == st->st_dev && now.st_ino == st->st_ino)
            return fd;
        close(fd);                      /* replaced while we waited: lock the new file */
    }
    diag_err(d, path, 0, 0, "cannot lock the file for editing: it keeps being replaced");
    return -1;
}

/* The errors of reading and compiling text as the model at path, one entry
 * per error (its message without the position, then its hints), each entry
 * a line of *msgs; *shown gets them as printed.  The count. */
static int model_errors(const char *path, const char *text, char **shown)
{
    char *buf = NULL;
    size_t len = 0;
    DiagList q = { open_memstream(&buf, &len), 0, 0, 1 };
    if (!q.out) {
        *shown = NULL;
        return -1;
    }
    Diagram *g = dgm_read_string(text, path, &q);
    Model *m = g ? model_compile(g, NULL, 0, &q) : NULL;
    model_free(m);
    fclose(q.out);
    *shown = buf;
    return q.n_err;
}

/* The message of the error line at s (after "error: "), its length in *n. */
static const char *error_text(const char *s, size_t *n)
{
    const char *e = strstr(s, "error: ");
    const char *end = strchr(s, '\n');
    if (!end)
        end = s + strlen(s);
    if (!e || e > end)
        e = s;
    else
        e += 7;
    *n = (size_t)(end - e);
    return e;
}

/* Print the errors (with their hints) of `after` that `before` does not
 * have; their number. */
static int new_errors(const char *before, const char *after, DiagList *d)
{
    FILE *f = d->out ? d->out : stderr;
    int n = 0, show = 0;
    for (const char *l = after; l && *l;) {
        const char *nl = strchr(l, '\n');
        size_t ll = nl ? (size_t)(nl - l + 1) : strlen(l);
        if (strncmp(l, "  hint: ", 8) != 0) {
            size_t n1;
            const char *m1 = error_text(l, &n1);
            show = 1;
            for (const char *o = before; o && *o && show;) {
                size_t n2;
                const char *m2 = error_text(o, &n2);
                show = !(n1 == n2 && memcmp(m1, m2, n1) == 0);
                o = strchr(o, '\n');
                o = o ? o + 1 : NULL;
            }
            n += show;
        }
        if (show)
            fwrite(l, 1, ll, f);
        l += ll;
    }
    d->n_err += n;
    return n;
}

/* The edit must leave the model without errors it did not have before:
 * read and compiled as `flange check` does.  0, or -1 after reporting. */
static int check_edit(const char *path, const char *before, const char *after, DiagList *d)
{
    char *shown_after = NULL, *shown_before = NULL;
    int rc = 0, n_after = model_errors(path, after, &shown_after);
    if (n_after != 0) {
        int n_before = model_errors(path, before, &shown_before);
        if (n_after < 0 || n_before < 0) {
            diag_err(d, path, 0, 0, "out of memory while checking the edit (the file is unchanged)");
            rc = -1;
        } else if (new_errors(shown_before, shown_after, d) > 0) {
            diag_err(d, path, 0, 0, "not changed: the edit leaves the model with %s errors",
                     n_before ? "new" : "these");
            rc = -1;
        }
    }
    free(shown_after);
    free(shown_before);
    return rc;
}

char *dgm_edit_text(const Diagram *g, int n, char *const *assign, DiagList *d)
{
    char *text = strdup(g->text);
    if (!text) {
        diag_err(d, g->file, 0, 0, "out of memory (the file is unchanged)");
        return NULL;
    }
    int rc = 0;
    for (int k = 0; k < n && text; k++) {
        Set s = { g->file, assign[k], d };
        if (apply(&s, g, &text) < 0)
            rc = -1;
    }
    if (rc == 0 && text)
        return text;
    free(text);
    return NULL;
}

int dgm_set(const char *path, int n, char *const *assign, int force, DiagList *d)
{
    struct stat st;
    int lock = lock_model(path, &st, d);
    if (lock < 0)
        return -1;
    int rc = -1;
    char *text = NULL;
    Diagram *g = NULL;
    if (!force && (!(st.st_mode & 0222) || access(path, W_OK) != 0)) {
        diag_err(d, path, 0, 0, "not changed: the file is read-only (mode %04o%s)",
                 (unsigned)(st.st_mode & 07777), access(path, W_OK) != 0 ? ", not writable by you" : "");
        diag_hint(d, "flange set --force replaces it anyway, keeping its mode");
        goto out;
    }
    if (!(g = dgm_read(path, d))) {
        diag_err(d, path, 0, 0, "not changed: the file has errors");
        goto out;
    }
    if (!(text = dgm_edit_text(g, n, assign, d)))
        goto out;
    rc = 0;
    if (strcmp(text, g->text) == 0)
        goto out;                       /* nothing to change */
    if ((rc = check_edit(path, g->text, text, d)) != 0)
        goto out;
    if (st.st_nlink > 1)
        diag_warn(d, path, 0, 0, "it has %ld hard links: the edit replaces this name's file, "
                  "the other links keep the old contents", (long)st.st_nlink);
    rc = replace_file(path, text, &st, force, d);
out:
    free(text);
    dgm_free(g);
    close(lock);                        /* and with it the lock */
    return rc;
}
