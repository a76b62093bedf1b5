/* test_blocks: the same checks on every block type of the library — unique
 * names, help texts, parameter tables whose defaults evaluate inside their
 * own ranges, choices that contain their default, ports with unique names,
 * physical blocks that stamp.  A new block gets them without a test.
 * SPDX-License-Identifier: MIT */
#include <stdio.h>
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

int main(void)
{
    const BlockType *all[REG_MAX];
    int n = reg_list(all, REG_MAX);
    CHECK(n > 40 && n <= REG_MAX);
    for (int k = 0; k < n && k < REG_MAX; k++) {
        check_type(all[k]);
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
    return MT_DONE();
}
