/* test_blocks: the same checks on every block type of the library — unique
 * names, help texts, parameter tables whose defaults evaluate inside their
 * own ranges, choices that contain their default, ports with unique names,
 * physical blocks that stamp, and conventions (signs, directions, units):
 * every physical block and every source states them, one per line, and
 * docs/diagram-format.md lists the same lines.  A new block gets them
 * without a test.  Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "expr.h"
#include "minitest.h"
#include "registry.h"

static int in_choices(const char *choices, const char *v)
{
    size_t lv = strlen(v);
    for (const char *c = choices; c && *c;) {
        const char *bar = strchr(c, '|');
        size_t lc = bar ? (size_t)(bar - c) : strlen(c);
        if (lc == lv && strncmp(c, v, lc) == 0)
            return 1;
        c = bar ? bar + 1 : NULL;
    }
    return 0;
}

static void check_type(const BlockType *t)
{
    char what[160];
    snprintf(what, sizeof what, "%s", t->name);
    CHECK(t->name && *t->name);
    CHECK(t->family && *t->family);
    if (!t->help || !*t->help)
        fprintf(stderr, "%s: no help text\n", what);
    CHECK(t->help && *t->help);
    for (int k = 0; k < t->n_params; k++) {
        const ParamSpec *p = &t->params[k];
        CHECK(p->name && *p->name);
        CHECK(p->help && *p->help);
        for (int j = 0; j < k; j++)
            if (strcmp(p->name, t->params[j].name) == 0) {
                fprintf(stderr, "%s: parameter '%s' twice\n", what, p->name);
                CHECK(0);
            }
        if (p->kind == PK_CHOICE) {
            CHECK(p->choices && *p->choices);
            if (p->deflt && !in_choices(p->choices, p->deflt)) {
                fprintf(stderr, "%s.%s: default '%s' not among '%s'\n", what, p->name, p->deflt, p->choices);
                CHECK(0);
            }
        }
        if ((p->kind == PK_EXPR || p->kind == PK_BOOL) && p->deflt) {
            ExVal v;
            ExError e;
            int ok = ex_eval(NULL, p->deflt, &v, &e) == 0;
            if (!ok)
                fprintf(stderr, "%s.%s: default '%s' does not evaluate: %s\n", what, p->name, p->deflt, e.msg);
            CHECK(ok);
            if (!ok)
                continue;
            int n = v.rows * v.cols;
            if (p->kind == PK_EXPR && p->shape == PS_SCALAR)
                CHECK(n == 1);
            for (int i = 0; i < n; i++) {
                double x = v.v[i];
                int inside = x != x || ((p->lo != p->lo || x >= p->lo) && (p->hi != p->hi || x <= p->hi));
                if (!inside)
                    fprintf(stderr, "%s.%s: default %g outside [%g, %g]\n", what, p->name, x, p->lo, p->hi);
                CHECK(inside);
            }
            ex_free(&v);
        }
        if (p->lo == p->lo && p->hi == p->hi)
            CHECK(p->lo <= p->hi);
    }
    for (int a = 0; a < t->n_in; a++)
        for (int b = 0; b < a; b++)
            CHECK(strcmp(t->in[a].name, t->in[b].name) != 0);
    for (int a = 0; a < t->n_out; a++)
        for (int b = 0; b < a; b++)
            CHECK(strcmp(t->out[a].name, t->out[b].name) != 0);
    for (int a = 0; a < t->n_phys; a++) {
        CHECK(t->phys[a].dom > DOM_NONE && t->phys[a].dom < DOM_N);
        for (int b = 0; b < a; b++)
            CHECK(strcmp(t->phys[a].name, t->phys[b].name) != 0);
    }
    if (t->flags & BT_PHYSICAL)
        CHECK(t->stamp != NULL && t->n_phys > 0);
    if (t->flags & BT_REFERENCE)
        CHECK(t->n_phys == 1);
    if (t->stamp)
        CHECK((t->flags & BT_PHYSICAL) != 0);
}

/*---- conventions ----*/

#define CONV_LINE_MAX 100    /* one line of `flange blocks NAME`, indented */
#define DOC "docs/diagram-format.md"

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = n >= 0 ? malloc((size_t)n + 1) : NULL;
    size_t got = s ? fread(s, 1, (size_t)n, f) : 0;
    fclose(f);
    if (s)
        s[got] = 0;
    return s;
}

/* Line k (from 0) of a '\n'-separated text into buf; 0 past the end. */
static int line_of(const char *text, int k, char *buf, size_t n)
{
    for (; k > 0; k--) {
        text = strchr(text, '\n');
        if (!text)
            return 0;
        text++;
    }
    size_t len = strcspn(text, "\n");
    snprintf(buf, n, "%.*s", (int)(len < n ? len : n - 1), text);
    return 1;
}

/* The docs list a type's conventions as "**`NAME`**" followed by one
 * "- LINE" per line, in order (a '*' may be written "\*" there). */
static void check_doc(const BlockType *t, const char *doc)
{
    char head[160];
    snprintf(head, sizeof head, "\n**`%s`**\n", t->name);
    const char *at = strstr(doc, head);
    if (!at) {
        fprintf(stderr, "%s: " DOC " has no \"**`%s`**\" with its conventions\n", t->name, t->name);
        CHECK(0);
        return;
    }
    at += strlen(head);
    char want[512], got[512];
    for (int k = 0; line_of(t->conventions, k, want, sizeof want); k++) {
        char raw[520];
        line_of(at, k, raw, sizeof raw);
        size_t j = 0;
        for (const char *r = raw; *r && j + 1 < sizeof got; r++)
            if (!(r[0] == '\\' && r[1] == '*'))
                got[j++] = *r;
        got[j] = 0;
        int same = strncmp(got, "- ", 2) == 0 && strcmp(got + 2, want) == 0;
        if (!same)
            fprintf(stderr, "%s: " DOC " has \"%s\" where its conventions say \"- %s\"\n", t->name, raw, want);
        CHECK(same);
        if (!same)
            return;
    }
    int n = 0;
    while (line_of(t->conventions, n, want, sizeof want))
        n++;
    line_of(at, n, got, sizeof got);
    if (strncmp(got, "- ", 2) == 0)
        fprintf(stderr, "%s: " DOC " lists \"%s\", which its conventions do not say\n", t->name, got);
    CHECK(strncmp(got, "- ", 2) != 0);
}

static void check_conventions(const BlockType *t, const char *doc)
{
    int must = (t->flags & BT_PHYSICAL) || strcmp(t->family, "sources") == 0;
    if (must && !(t->conventions && *t->conventions))
        fprintf(stderr, "%s: a physical block or a source states its conventions (BlockType.conventions)\n",
                t->name);
    CHECK(!must || (t->conventions && *t->conventions));
    if (!t->conventions)
        return;
    char line[512];
    for (int k = 0; line_of(t->conventions, k, line, sizeof line); k++) {
        size_t n = strlen(line);
        int ok = n > 0 && n <= CONV_LINE_MAX && line[0] != ' ' && line[n - 1] != ' ';
        if (!ok)
            fprintf(stderr, "%s: conventions line %d \"%s\": not empty, no edge spaces, at most %d characters\n",
                    t->name, k + 1, line, CONV_LINE_MAX);
        CHECK(ok);
    }
    /* a block whose "reference" ties flange A to the frame says so */
    for (int k = 0; k < t->n_params; k++)
        if (strcmp(t->params[k].name, "reference") == 0)
            CHECK_HAS(t->conventions, "reference (true by default) ties flange A to the reference frame");
    if (doc)
        check_doc(t, doc);
}

int main(void)
{
    const BlockType *all[REG_MAX];
    int n = reg_list(all, REG_MAX);
    CHECK(n > 40 && n <= REG_MAX);
    char *doc = read_text(DOC);
    CHECK(doc != NULL);
    for (int k = 0; k < n && k < REG_MAX; k++) {
        check_type(all[k]);
        check_conventions(all[k], doc);
        CHECK(reg_find(all[k]->name) == all[k]);
        for (int j = 0; j < k; j++)
            if (strcmp(all[k]->name, all[j]->name) == 0) {
                fprintf(stderr, "block type '%s' registered twice\n", all[k]->name);
                CHECK(0);
            }
    }
    CHECK(reg_find("NoSuchBlock") == NULL);
    CHECK_STR(reg_suggest("Inerta"), "Inertia");
    CHECK_STR(reg_suggest("TorsionSprng"), "TorsionSpring");
    free(doc);
    return MT_DONE();
}
