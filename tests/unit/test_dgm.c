/* test_dgm.c: the diagram reader (dgm_read.c) and `flange set` (dgm_edit.c):
 * a full model with positions, every error path with its message and
 * line:col, subsystems from files and inline, cycles, and in-place edits
 * whose diff is exactly the changed line.  Run from the repository root
 * (fixtures in tests/fixtures/dgm/).
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dgm.h"
#include "names.h"
#include "registry.h"

#define FIX "tests/fixtures/dgm/"

/*---- a stand-in block library: weak, so the real family tables win when
 * they are linked.  It has the types and parameters the fixtures use, named
 * as the library names them. ----*/

#define P(name, kind, deflt) { name, kind, deflt, PS_ANY, NAN, NAN, "", "", NULL }
static const ParamSpec p_const[] = { P("value", PK_EXPR, "1") };
static const ParamSpec p_gain[] = { P("K", PK_EXPR, "1") };
static const ParamSpec p_inertia[] = { P("J", PK_EXPR, NULL), P("w0", PK_EXPR, "0"),
                                       P("theta0", PK_EXPR, "0") };
static const ParamSpec p_spring[] = { P("c", PK_EXPR, NULL), P("theta0", PK_EXPR, "0"),
                                      P("dtheta0", PK_EXPR, "0") };
static const ParamSpec p_scope[] = { P("inputs", PK_STRLIST, NULL), P("traces", PK_STRLIST2, "[]") };
static const ParamSpec p_trig[] = { { "func", PK_CHOICE, "sin", PS_ANY, NAN, NAN, "", "", "sin|cos|abs" } };
static const ParamSpec p_sum[] = { P("signs", PK_STRING, "++") };
static const ParamSpec p_ref[] = { P("reference", PK_BOOL, "1") };
static const BlockType t_const = { .name = "Constant", .params = p_const, .n_params = 1 };
static const BlockType t_gain = { .name = "Gain", .params = p_gain, .n_params = 1 };
static const BlockType t_scope = { .name = "Scope", .params = p_scope, .n_params = 2 };
static const BlockType t_trig = { .name = "Trig", .params = p_trig, .n_params = 1 };
static const BlockType t_sum = { .name = "Sum", .params = p_sum, .n_params = 1 };
static const BlockType t_torque = { .name = "TorqueSource", .params = p_ref, .n_params = 1 };
static const BlockType t_inertia = { .name = "Inertia", .params = p_inertia, .n_params = 3 };
static const BlockType t_spring = { .name = "TorsionSpring", .params = p_spring, .n_params = 3 };
static const BlockType t_rref = { .name = "RotationalReference" };
static const BlockType t_speed = { .name = "RotationalSpeedSensor", .params = p_ref, .n_params = 1 };
#define WEAK __attribute__((weak))
WEAK const BlockType *const sources_blocks[] = { &t_const, NULL };
WEAK const BlockType *const signal_blocks[] = { &t_gain, &t_scope, &t_trig, &t_sum, NULL };
WEAK const BlockType *const discrete_blocks[] = { NULL };
WEAK const BlockType *const rotational_blocks[] = { &t_torque, &t_inertia, &t_spring, &t_rref, NULL };
WEAK const BlockType *const translational_blocks[] = { NULL };
WEAK const BlockType *const sensors_blocks[] = { &t_speed, NULL };
WEAK const BlockType *const electrical_blocks[] = { NULL };

/*---- helpers ----*/

typedef struct Cap { DiagList d; char *buf; size_t len; } Cap;
static void cap_begin(Cap *c)
{
    memset(c, 0, sizeof *c);
    c->d.out = open_memstream(&c->buf, &c->len);
}
static char *cap_end(Cap *c)
{
    fclose(c->d.out);
    return c->buf;
}

/* Reading text must fail with a message containing frag. */
#define READ_ERR(name, text, frag) do { Cap cap_; cap_begin(&cap_); \
    Diagram *g_ = dgm_read_string((text), (name), &cap_.d); char *o_ = cap_end(&cap_); \
    CHECK(g_ == NULL); CHECK(cap_.d.n_err > 0); CHECK_HAS(o_, (frag)); \
    dgm_free(g_); free(o_); } while (0)
#define ERR(text, frag) READ_ERR("t.json", text, frag)

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *s = NULL;
    size_t n = 0;
    FILE *m = open_memstream(&s, &n);
    for (int ch; (ch = fgetc(f)) != EOF;)
        fputc(ch, m);
    fclose(m);
    fclose(f);
    return s;
}

static void put(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    fputs(text, f);
    fclose(f);
}

static int count_of(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *p = hay; p && (p = strstr(p, needle)) != NULL; p++)
        n++;
    return n;
}

/* Split into lines (the strings are copies). */
static int lines(const char *s, char ***out)
{
    int n = 0, cap = 16;
    char **v = malloc((size_t)cap * sizeof *v);
    while (*s) {
        size_t k = strcspn(s, "\n");
        if (n == cap)
            v = realloc(v, (size_t)(cap *= 2) * sizeof *v);
        v[n++] = strndup(s, k);
        s += k + (s[k] == '\n');
    }
    *out = v;
    return n;
}

static void free_lines(char **v, int n)
{
    for (int k = 0; k < n; k++)
        free(v[k]);
    free(v);
}

/* The lines of b that differ from a, after the common head and tail:
 * *first is their first line (0-based), *na of them were in a; the new
 * ones are joined with '\n' (caller frees). */
static char *line_diff(const char *a, const char *b, int *first, int *na)
{
    char **la, **lb;
    int n = lines(a, &la), m = lines(b, &lb), h = 0, t = 0;
    while (h < n && h < m && strcmp(la[h], lb[h]) == 0)
        h++;
    while (t < n - h && t < m - h && strcmp(la[n - 1 - t], lb[m - 1 - t]) == 0)
        t++;
    *first = h;
    *na = n - h - t;
    char *s = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&s, &len);
    for (int k = h; k < m - t; k++)
        fprintf(f, "%s%s", k > h ? "\n" : "", lb[k]);
    fclose(f);
    free_lines(la, n);
    free_lines(lb, m);
    return s;
}

/* A parameter of this kind somewhere in the library, for kind checks that
 * do not depend on which blocks exist. */
static const ParamSpec *find_kind(ParamKind kind, const BlockType **bt)
{
    const BlockType *all[REG_MAX];
    int n = reg_list(all, REG_MAX);
    for (int k = 0; k < n && k < REG_MAX; k++)
        for (int p = 0; p < all[k]->n_params; p++)
            if (all[k]->params[p].kind == kind && !(all[k]->flags & BT_SUBSYSTEM)) {
                *bt = all[k];
                return &all[k]->params[p];
            }
    return NULL;
}

/*---- the library the fixtures need ----*/

static void test_library(void)
{
    static const char *const need[][2] = {
        { "Constant", "value" }, { "Gain", "K" }, { "Inertia", "J" }, { "Inertia", "w0" },
        { "Inertia", "theta0" }, { "TorsionSpring", "c" }, { "Scope", "inputs" },
        { "TorqueSource", NULL }, { "RotationalReference", NULL }, { "RotationalSpeedSensor", NULL },
        { "Subsystem", NULL }, { "Inport", NULL }, { "Outport", NULL }, { "Port", NULL },
    };
    for (int k = 0; k < COUNT(need); k++) {
        const BlockType *bt = reg_find(need[k][0]);
        int ok = bt != NULL;
        for (int p = 0; bt && need[k][1] && p <= bt->n_params; p++)
            if (p == bt->n_params)
                ok = 0;
            else if (strcmp(bt->params[p].name, need[k][1]) == 0)
                break;
        if (!ok)
            fprintf(stderr, "test_dgm: the fixtures use %s%s%s, which the library lacks\n",
                    need[k][0], need[k][1] ? "." : "", need[k][1] ? need[k][1] : "");
        CHECK(ok);
    }
}

/*---- the position pass ----*/

static void test_tok(void)
{
    const char *text = "{\n  \"a\\u00e9\": [1, \"x\\\"y\"],\n  \"é\": {\"k\": true}, \"z\": -1.5e3\n}";
    DgTok *t = dgm_tok_parse(text, strlen(text));
    CHECK(t && t->kind == '{' && t->n == 3);
    if (!t)
        return;
    CHECK_STR(t->mem[0].key, "a\xc3\xa9");      /* \u00e9 unescaped to UTF-8 */
    CHECK(t->mem[0].key_loc.line == 2 && t->mem[0].key_loc.col == 3);
    CHECK(t->mem[0].key_start == 4);
    const DgTok *a = &t->item[0];
    CHECK(a->kind == '[' && a->n == 2 && a->loc.line == 2 && a->loc.col == 14);
    CHECK(a->item[1].kind == '"' && a->item[1].loc.col == 18);
    CHECK(a->item[1].end - a->item[1].start == 6);       /* "x\"y" */
    CHECK(text[a->end - 1] == ']');
    int k = -1;
    const DgTok *e = dgm_tok_get(t, "é", &k);
    CHECK(e && k == 1 && e->kind == '{');
    CHECK(e && e->loc.line == 3 && e->loc.col == 8);     /* é counts one column */
    CHECK(e && e->n == 1 && e->item[0].kind == 'l');
    const DgTok *z = dgm_tok_get(t, "z", NULL);
    CHECK(z && z->kind == '0' && z->loc.col == 26 && strncmp(text + z->start, "-1.5e3", 6) == 0 &&
          z->end - z->start == 6);
    CHECK(dgm_tok_get(t, "nope", NULL) == NULL);
    CHECK(dgm_tok_get(a, "a", NULL) == NULL);             /* not an object */
    dgm_tok_free(t);
    CHECK(dgm_tok_parse("{\"a\": }", 7) == NULL);
    CHECK(dgm_tok_parse("[1, 2", 5) == NULL);
}

/*---- a full model ----*/

static const DgParam *param(const DgBlock *b, const char *name)
{
    for (int k = 0; k < b->n_params; k++)
        if (strcmp(b->params[k].name, name) == 0)
            return &b->params[k];
    return NULL;
}

static void test_full_model(void)
{
    Cap cap;
    cap_begin(&cap);
    Diagram *g = dgm_read(FIX "driveline.json", &cap.d);
    char *out = cap_end(&cap);
    CHECK(g != NULL);
    CHECK_STR(out ? out : "", "");
    free(out);
    if (!g)
        return;
    CHECK_STR(g->file, FIX "driveline.json");
    CHECK_STR(g->name, "driveline");
    CHECK(g->parent == NULL && g->root == NULL && g->text && strstr(g->text, "\"flange\""));
    CHECK_STR(g->init_file, FIX "driveline_init.m");
    CHECK_HAS(g->init_text, "J_motor = 0.014;");
    CHECK(g->init_loc.line == 5 && g->init_loc.col == 11);
    CHECK(g->sim.start == 0 && g->sim.stop == 2 && g->sim.reltol == 1e-4 && g->sim.max_step == 1e-3);
    CHECK(isnan(g->sim.abstol) && isnan(g->sim.init_step));
    CHECK_STR(g->sim.solver, "dopri");
    CHECK(g->sim.loc_solver.line == 6 && g->sim.loc_solver.col == 52);
    CHECK(g->n_vars == 2);
    CHECK_STR(g->vars[0].name, "T_demand");
    CHECK(json_integer_value(g->vars[0].value) == 10);
    CHECK(g->vars[0].loc.line == 8 && g->vars[0].loc.col == 17);
    CHECK_STR(g->vars[1].name, "c_shaft");
    CHECK_STR(json_string_value(g->vars[1].value), "4 * c_base");
    CHECK(g->n_mask == 0 && g->mask == NULL);
    CHECK(g->n_blocks == 8);
    static const char *const names[] = { "Torque demand", "Motor torque", "Motor", "Shaft",
                                         "Frame", "Speed", "To rpm", "Scope" };
    for (int k = 0; k < 8 && k < g->n_blocks; k++) {
        CHECK_STR(g->blocks[k].name, names[k]);
        CHECK(g->blocks[k].index == k);
        CHECK(g->blocks[k].loc.line == 12 + k && g->blocks[k].loc.col == 5);
        CHECK(g->blocks[k].sub == NULL && g->blocks[k].sub_file == NULL);
    }
    const DgBlock *m = &g->blocks[2];
    CHECK_STR(m->type, "Inertia");
    CHECK(m->n_params == 2);
    const DgParam *j = param(m, "J"), *w0 = param(m, "w0");
    CHECK(j && json_is_string(j->value) && strcmp(json_string_value(j->value), "J_motor") == 0);
    CHECK(j && j->loc.line == 14 && j->loc.col == 48);
    CHECK(w0 && json_is_integer(w0->value) && w0->loc.col == 65);
    const DgParam *in = param(&g->blocks[7], "inputs");
    CHECK(in && json_array_size(in->value) == 2);
    CHECK(g->blocks[4].n_params == 0);
    CHECK(g->n_signals == 3);
    if (g->n_signals == 3) {
        const DgSignal *s = &g->signals[0];
        CHECK_STR(s->from, "Torque demand");
        CHECK(s->n_to == 2 && s->index == 0 && s->loc.line == 22 && s->loc.col == 5);
        CHECK_STR(s->to[1], "Scope.Torque [Nm]");
        CHECK(g->signals[1].n_to == 1);
        CHECK_STR(g->signals[2].to[0], "Scope.Motor speed [rpm]");
    }
    CHECK(g->n_nodes == 3);
    if (g->n_nodes == 3) {
        CHECK(g->nodes[0].n == 3 && g->nodes[0].loc.line == 27 && g->nodes[0].loc.col == 5);
        CHECK(g->nodes[2].n == 2);
        CHECK_STR(g->nodes[2].ports[1], "Frame");
        CHECK(g->nodes[2].index == 2);
    }
    dgm_free(g);

    /* Defaults: the name is the file stem; settings not given are NAN. */
    cap_begin(&cap);
    g = dgm_read_string("{ \"flange\": 1, \"init\": [\"a = 1;\", \"b = a\"] }", "dir/my_model.json",
                        &cap.d);
    free(cap_end(&cap));
    CHECK(g != NULL);
    if (g) {
        CHECK_STR(g->name, "my_model");
        CHECK_STR(g->init_text, "a = 1;\nb = a\n");
        CHECK(g->init_file == NULL);
        CHECK(isnan(g->sim.start) && isnan(g->sim.stop) && g->sim.solver == NULL);
        CHECK(g->n_blocks == 0 && g->n_signals == 0 && g->n_nodes == 0);
    }
    dgm_free(g);
    /* Inline script text, and a ".m" string that is a statement. */
    cap_begin(&cap);
    g = dgm_read_string("{ \"flange\": 1, \"name\": \"n\", \"init\": \"x = s.m\" }", "t.json", &cap.d);
    free(cap_end(&cap));
    CHECK(g && g->init_file == NULL && strcmp(g->init_text, "x = s.m") == 0);
    CHECK(g && strcmp(g->name, "n") == 0);
    dgm_free(g);
}

/*---- syntax errors ----*/

static void test_syntax(void)
{
    ERR("{\n  \"flange\": 1,\n  \"name\": \"x\",\n}", "t.json:4:1: error: trailing comma before '}'");
    ERR("{\n  \"flange\": 1\n  \"name\": \"x\"\n}",
        "t.json:3:3: error: expected ',' or '}' after an object member, found \"name\"");
    ERR("{\n  \"flange\": 1,\n  \"flange\": 1\n}", "t.json:3:3: error: duplicate key \"flange\"");
    ERR("{\n  \"flange\": 1, // v\n}", "t.json:2:16: error: comments are not allowed in JSON");
    ERR("{\n  \"name\": \"abc\n\"}", "t.json:2:11: error: unterminated string \"abc");
    ERR("{\n  \"flange\": 1,\n  \"blocks\": [\n", "t.json:4:1: error: unexpected end of file");
    ERR("{'flange': 1}", "t.json:1:2: error: expected a key in double quotes or '}', found '");
    ERR("{\n  \"name\": \"é\", x\n}", "t.json:2:16: error: expected a key in double quotes or '}', found x");
    ERR("{ \"flange\": 1 } x", "t.json:1:17: error: text after the end of the top-level object: x");
    ERR("", "t.json:1:1: error: unexpected end of file");
    ERR("{ \"blocks\": [1, 2,] }", "t.json:1:19: error: trailing comma before ']'");
    ERR("{ \"flange\": 01 }", "t.json:1:13: error: invalid number");
    ERR("{ \"flange\": tru }", "t.json:1:13: error: invalid token tru");
    ERR("{ \"flange\": 1e999 }", "t.json:1:13: error: number 1e999 is too large");
    ERR("{ \"flange\": \"\xff\" }", "t.json:1:14: error: invalid UTF-8");
    ERR("[1, 2]", "t.json:1:1: error: a diagram file is a JSON object '{...}', found array");
    ERR("{ \"a\" 1 }", "t.json:1:7: error: expected ':' after the key, found 1");

    /* A NUL byte, which a string cannot carry: from a file. */
    char dir[] = "/tmp/test_dgm_XXXXXX", path[64];
    CHECK(mkdtemp(dir) != NULL);
    snprintf(path, sizeof path, "%s/nul.json", dir);
    FILE *f = fopen(path, "wb");
    fwrite("{\n \"flange\": 1\0 }", 1, 17, f);
    fclose(f);
    Cap cap;
    cap_begin(&cap);
    Diagram *g = dgm_read(path, &cap.d);
    char *out = cap_end(&cap);
    CHECK(g == NULL);
    CHECK_HAS(out, "nul.json:2:13: error: the file contains a NUL byte");
    free(out);
    unlink(path);
    cap_begin(&cap);
    g = dgm_read(path, &cap.d);
    out = cap_end(&cap);
    CHECK(g == NULL);
    CHECK_HAS(out, "nul.json: error: cannot read the diagram file: No such file or directory");
    free(out);
    rmdir(dir);
}

/*---- structure errors ----*/

static void test_top_errors(void)
{
    ERR("{\n  \"blocks\": []\n}", "t.json:1:1: error: missing required key 'flange' (the format version)");
    ERR("{ \"flange\": 2 }", "t.json:1:13: error: unsupported format version 2: this flange reads version 1");
    ERR("{ \"flange\": \"1\" }", "t.json:1:13: error: 'flange' must be the format version number 1, got string");
    ERR("{\n  \"flange\": 1,\n  \"simulaton\": {}\n}",
        "t.json:3:3: error: unknown key 'simulaton' (did you mean 'simulation'?)");
    ERR("{ \"flange\": 1, \"zzzzzz\": 0 }",
        "t.json:1:16: error: unknown key 'zzzzzz'\n  hint: valid keys here: flange, name, description, init,");
    ERR("{ \"flange\": 1, \"name\": \"\" }", "t.json:1:24: error: 'name' must be a non-empty string, got an empty string");
    ERR("{ \"flange\": 1, \"description\": 3 }",
        "t.json:1:31: error: 'description' must be a string or an array of strings, got number");
    ERR("{\n  \"flange\": 1,\n  \"simulation\": { \"stop\": \"5\" }\n}",
        "t.json:3:27: error: simulation: 'stop' must be a number, got string");
    ERR("{ \"flange\": 1, \"simulation\": 5 }", "t.json:1:30: error: 'simulation' must be an object, got number");
    ERR("{ \"flange\": 1, \"simulation\": { \"stpo\": 1 } }",
        "t.json:1:32: error: simulation: unknown key 'stpo' (did you mean 'stop'?)");
    ERR("{ \"flange\": 1, \"simulation\": { \"solver\": \"dopr\" } }",
        "t.json:1:42: error: simulation: unknown solver 'dopr' (did you mean 'dopri'?)");
    ERR("{ \"flange\": 1, \"simulation\": { \"solver\": 1 } }",
        "t.json:1:42: error: simulation: 'solver' must be a string (\"auto\", \"dopri\" or \"bdf\"), got number");
    ERR("{ \"flange\": 1, \"simulation\": { \"solver\": \"autp\" } }",
        "t.json:1:42: error: simulation: unknown solver 'autp' (did you mean 'auto'?)");
    ERR("{ \"flange\": 1, \"simulation\": { \"reltol\": -1 } }",
        "t.json:1:42: error: simulation: 'reltol' must be > 0, got -1");
    ERR("{ \"flange\": 1, \"simulation\": { \"max_step\": 0 } }", "simulation: 'max_step' must be > 0, got 0");
    ERR("{ \"flange\": 1, \"simulation\": { \"start\": 2, \"stop\": 1 } }",
        "t.json:1:52: error: simulation: 'stop' (1) must be greater than 'start' (2)");
    ERR("{ \"flange\": 1, \"variables\": [] }",
        "t.json:1:29: error: 'variables' must be an object { \"NAME\": value, ... }, got array");
    ERR("{ \"flange\": 1, \"variables\": { \"2x\": 1 } }",
        "t.json:1:31: error: variables: '2x' is not a valid name (a letter, then letters, digits or '_')");
    ERR("{ \"flange\": 1, \"variables\": { \"a\": true } }",
        "t.json:1:36: error: variables: 'a' must be a number, an expression string or an array, got boolean");
    ERR("{ \"flange\": 1, \"variables\": { \"a\": \"\" } }", "t.json:1:36: error: variables: 'a' is an empty string");
    ERR("{ \"flange\": 1, \"mask\": { \"R\": null } }",
        "t.json:1:31: error: mask: 'R' must be a number, an expression string or an array, got null");
    READ_ERR(FIX "t.json", "{ \"flange\": 1, \"init\": \"nope_init.m\" }",
             FIX "t.json:1:24: error: init: cannot read init script '" FIX "nope_init.m': No such file");
    ERR("{ \"flange\": 1, \"init\": 5 }",
        "t.json:1:24: error: 'init' must be a script file name (\"model_init.m\"), script text or an array");
    ERR("{ \"flange\": 1, \"init\": [\"a = 1\", 2] }",
        "t.json:1:34: error: init[1] must be a string (one line of the script), got number");
}

static void test_block_errors(void)
{
    ERR("{ \"flange\": 1, \"blocks\": {} }", "t.json:1:26: error: 'blocks' must be an array of block objects, got object");
    ERR("{ \"flange\": 1, \"blocks\": [\"Gain\"] }",
        "t.json:1:27: error: blocks[0] must be an object { \"type\": ..., \"name\": ... }, got string");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\" }\n] }",
        "t.json:2:3: error: blocks[0]: missing required key 'name'");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": 7 }\n] }",
        "t.json:2:29: error: blocks[0]: 'name' must be a string, got number");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": \"\" }\n] }",
        "t.json:2:29: error: blocks[0]: the block name is empty");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": \"a.b\" }\n] }",
        "t.json:2:29: error: blocks[0]: block name 'a.b' must not contain '.'");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": \"a/b\" }\n] }",
        "t.json:2:29: error: blocks[0]: block name 'a/b' must not contain '/'");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": \"G \" }\n] }",
        "t.json:2:29: error: blocks[0]: block name 'G ' begins or ends with a space");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": \"G\" },\n"
        "  { \"type\": \"Gain\", \"name\": \"G\" }\n] }",
        "t.json:3:29: error: blocks[1]: duplicate block name 'G' (blocks[0], line 2, has it already)");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"name\": \"G\" }\n] }",
        "t.json:2:3: error: block 'G' (blocks[0]): missing required key 'type'\n"
        "  hint: `flange blocks` lists the block types");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": 1, \"name\": \"G\" }\n] }",
        "t.json:2:13: error: block 'G' (blocks[0]): 'type' must be a string, got number");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gian\", \"name\": \"G\" }\n] }",
        "t.json:2:13: error: block 'G' (blocks[0]): unknown block type 'Gian' (did you mean 'Gain'?)");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Inertia\", \"name\": \"M\", \"j\": 1 }\n] }",
        "t.json:2:37: error: block 'M' (blocks[0]): unknown parameter 'j' (did you mean 'J'?)");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Inertia\", \"name\": \"M\", \"zzzzzz\": 1 }\n] }",
        "t.json:2:37: error: block 'M' (blocks[0]): unknown parameter 'zzzzzz'\n  hint: parameters of Inertia: J, w0, theta0");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Port\", \"name\": \"P\", \"x\": 1 }\n] }",
        "t.json:2:34: error: block 'P' (blocks[0]): unknown parameter 'x'\n  hint: Port has no parameters");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Inertia\", \"name\": \"M\", \"J\": true }\n] }",
        "t.json:2:42: error: block 'M' (blocks[0]): parameter 'J': must be a number, an expression string or an array, got boolean");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Inertia\", \"name\": \"M\", \"J\": \"\" }\n] }",
        "t.json:2:42: error: block 'M' (blocks[0]): parameter 'J': empty expression");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Inertia\", \"name\": \"M\", \"w0\": null }\n] }",
        "t.json:2:43: error: block 'M' (blocks[0]): parameter 'w0': null is not a value; leave 'w0' out to use its default (0)");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Inertia\", \"name\": \"M\", \"J\": null }\n] }",
        "t.json:2:42: error: block 'M' (blocks[0]): parameter 'J': null is not a value, and 'J' has no default");

    /* The other kinds, on whichever blocks of the library have them. */
    char text[512], frag[512];
    const BlockType *bt;
    const ParamSpec *ps;
    if ((ps = find_kind(PK_CHOICE, &bt)) != NULL) {
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": \"no such choice\" }\n] }", bt->name, ps->name);
        snprintf(frag, sizeof frag, "block 'X' (blocks[0]): parameter '%s': 'no such choice' is not one of %s",
                 ps->name, ps->choices);
        ERR(text, frag);
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": 3 }\n] }", bt->name, ps->name);
        ERR(text, "must be a string, one of");
    } else {
        printf("test_dgm: no PK_CHOICE parameter in the library; check skipped\n");
    }
    if ((ps = find_kind(PK_STRLIST, &bt)) != NULL) {
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": [\"a\", 2] }\n] }", bt->name, ps->name);
        snprintf(frag, sizeof frag, "block 'X' (blocks[0]): parameter '%s': item 1 must be a string, got number",
                 ps->name);
        ERR(text, frag);
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": \"a\" }\n] }", bt->name, ps->name);
        ERR(text, "must be an array of strings, got string");
    }
    if ((ps = find_kind(PK_STRLIST2, &bt)) != NULL) {
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": [[\"a\"], null, [1]] }\n] }", bt->name, ps->name);
        snprintf(frag, sizeof frag, "parameter '%s': item 2 must be an array of strings or null, got array",
                 ps->name);
        ERR(text, frag);
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": {} }\n] }", bt->name, ps->name);
        ERR(text, "must be an array whose items are arrays of strings or null, got object");
    }
    if ((ps = find_kind(PK_STRING, &bt)) != NULL) {
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": 5 }\n] }", bt->name, ps->name);
        snprintf(frag, sizeof frag, "parameter '%s': must be a string, got number", ps->name);
        ERR(text, frag);
    }
    if ((ps = find_kind(PK_BOOL, &bt)) != NULL) {
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"%s\", \"name\": \"X\", "
                 "\"%s\": [1] }\n] }", bt->name, ps->name);
        snprintf(frag, sizeof frag, "parameter '%s': must be true, false, a number or an expression string, "
                 "got array", ps->name);
        ERR(text, frag);
    }
}

#define TWO_BLOCKS "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Gain\", \"name\": \"Gain\" },\n" \
                   "  { \"type\": \"Scope\", \"name\": \"Scope\", \"inputs\": [\"v\"] }\n],\n"

static void test_signal_node_errors(void)
{
    ERR(TWO_BLOCKS "\"signals\": {} }", "t.json:5:12: error: 'signals' must be an array");
    ERR(TWO_BLOCKS "\"signals\": [5] }", "t.json:5:13: error: signals[0] must be an object");
    ERR(TWO_BLOCKS "\"signals\": [{ \"to\": \"Scope\" }] }", "t.json:5:13: error: signals[0]: missing required key 'from'");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain\" }] }", "t.json:5:13: error: signals[0]: missing required key 'to'");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain\", \"too\": \"Scope\" }] }",
        "t.json:5:31: error: signals[0]: unknown key 'too' (did you mean 'to'?)");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": 1, \"to\": \"Scope\" }] }",
        "t.json:5:23: error: signals[0]: 'from' must be a string \"Block.port\", got number");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gian.y\", \"to\": \"Scope\" }] }",
        "t.json:5:23: error: signals[0]: unknown block 'Gian' in 'Gian.y' (did you mean 'Gain'?)");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain\", \"to\": [\"Scope.v\", \"Scoep\"] }] }",
        "t.json:5:49: error: signals[0]: unknown block 'Scoep' (did you mean 'Scope'?)");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain\", \"to\": [] }] }",
        "t.json:5:37: error: signals[0]: 'to' must be a string or a non-empty array of strings, got an empty array");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain\", \"to\": [\"Scope\", 3] }] }",
        "t.json:5:47: error: signals[0]: 'to' item 1 must be a string, got number");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain.\", \"to\": \"Scope\" }] }",
        "t.json:5:23: error: signals[0]: 'Gain.': the port name after '.' is empty");
    ERR(TWO_BLOCKS "\"signals\": [{ \"from\": \".y\", \"to\": \"Scope\" }] }",
        "t.json:5:23: error: signals[0]: '.y' names no block");
    ERR(TWO_BLOCKS "\"nodes\": {} }", "t.json:5:10: error: 'nodes' must be an array of nodes");
    ERR(TWO_BLOCKS "\"nodes\": [\"Gain.A\"] }", "t.json:5:11: error: nodes[0] must be an array of ports");
    ERR(TWO_BLOCKS "\"nodes\": [[\"Gain.A\"]] }", "t.json:5:11: error: nodes[0]: a node joins two or more ports, this one has 1");
    ERR(TWO_BLOCKS "\"nodes\": [[\"Gain.A\", 4]] }", "t.json:5:22: error: nodes[0]: item 1 must be a string \"Block.port\", got number");
    ERR(TWO_BLOCKS "\"nodes\": [[\"Gain.A\", \"Gian.B\"]] }",
        "t.json:5:22: error: nodes[0]: unknown block 'Gian' in 'Gian.B' (did you mean 'Gain'?)");
    ERR(TWO_BLOCKS "\"nodes\": [[\"Gain.A\", \"Gain.A\"]] }", "t.json:5:22: error: nodes[0]: port 'Gain.A' appears twice in this node");
    ERR(TWO_BLOCKS "\"nodes\": [[\"Gain.A\", \"Scope.A\"],\n  [\"Gain.B\", \"Scope.A\"]] }",
        "t.json:6:14: error: nodes[1]: port 'Scope.A' is already in nodes[0] (line 5); a port belongs to one node\n"
        "  hint: join the two nodes into one");
    /* Port names may hold '.' and spaces: only the block part is checked. */
    Cap cap;
    cap_begin(&cap);
    Diagram *g = dgm_read_string(TWO_BLOCKS "\"signals\": [{ \"from\": \"Gain.y.z w\", \"to\": \"Scope.v [m.s]\" }] }",
                                 "t.json", &cap.d);
    free(cap_end(&cap));
    CHECK(g && g->n_signals == 1 && strcmp(g->signals[0].from, "Gain.y.z w") == 0);
    dgm_free(g);
}

/*---- subsystems ----*/

static void test_subsystems(void)
{
    Cap cap;
    cap_begin(&cap);
    Diagram *g = dgm_read(FIX "sub_top.json", &cap.d);
    char *out = cap_end(&cap);
    CHECK(g != NULL);
    CHECK_STR(out ? out : "", "");
    free(out);
    if (g && g->n_blocks == 5) {
        const DgBlock *c = &g->blocks[1], *s = &g->blocks[2];
        CHECK_STR(c->type, "Subsystem");
        CHECK(c->sub && c->sub_file == NULL && c->sub->parent == g);
        CHECK(c->sub && c->sub->n_blocks == 3 && c->sub->n_signals == 2 && c->sub->n_mask == 1);
        CHECK_STR(c->sub ? c->sub->name : NULL, "Ctrl");
        CHECK_STR(c->sub ? c->sub->file : NULL, FIX "sub_top.json");
        CHECK_STR(c->sub ? c->sub->blocks[1].name : NULL, "P");
        CHECK(c->sub && c->sub->blocks[1].loc.line == 9 && c->sub->blocks[1].loc.col == 9);
        CHECK(c->sub && c->sub->root == NULL && c->sub->text == NULL);   /* values keep their own references */
        CHECK(c->n_params == 1);
        CHECK_STR(c->n_params ? c->params[0].name : NULL, "Kp");
        CHECK(c->n_params && json_integer_value(c->params[0].value) == 5 &&
              c->params[0].loc.line == 16 && c->params[0].loc.col == 13);
        CHECK_STR(s->sub_file, "lib/shaft.json");
        CHECK(s->sub && s->sub->parent == g);
        CHECK_STR(s->sub ? s->sub->file : NULL, FIX "lib/shaft.json");
        CHECK_STR(s->sub ? s->sub->name : NULL, "shaft");
        CHECK(s->sub && s->sub->n_mask == 2 && s->sub->n_blocks == 3 && s->sub->n_nodes == 2);
        CHECK(s->n_params == 1 && json_integer_value(s->params[0].value) == 300);
        CHECK_STR(s->sub ? s->sub->blocks[2].type : NULL, "TorsionSpring");
    }
    dgm_free(g);

    /* Errors inside an inline subsystem carry its path. */
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"Ctrl\", \"blocks\": [\n"
        "    { \"type\": \"Gain\", \"name\": \"P\", \"k\": 1 } ] }\n] }",
        "t.json:3:36: error: block 'Ctrl/P' (blocks[0]): unknown parameter 'k' (did you mean 'K'?)");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"Ctrl\", \"mask\": { \"Kp\": 1 },\n"
        "    \"blocks\": [], \"Kq\": 2 }\n] }",
        "t.json:3:19: error: block 'Ctrl' (blocks[0]): unknown mask parameter 'Kq' (did you mean 'Kp'?)");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"Ctrl\", \"blocks\": [], \"zzzz\": 2 }\n] }",
        "t.json:2:56: error: block 'Ctrl' (blocks[0]): unknown mask parameter 'zzzz'\n"
        "  hint: the subsystem declares no \"mask\"");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"Ctrl\", \"mask\": { \"Kp\": 1 },\n"
        "    \"blocks\": [], \"Kp\": false }\n] }",
        "t.json:3:25: error: block 'Ctrl' (blocks[0]): mask parameter 'Kp' must be a number, an expression string or an array, got boolean");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"S\", \"file\": \"x.json\", \"blocks\": [] }\n] }",
        "t.json:2:57: error: block 'S' (blocks[0]): 'blocks' cannot be used together with 'file'");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"S\" }\n] }",
        "t.json:2:3: error: block 'S' (blocks[0]): a Subsystem needs \"file\": \"path.json\" or inline \"blocks\"");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"S\", \"file\": 1 }\n] }",
        "t.json:2:47: error: block 'S' (blocks[0]): 'file' must be the path of a diagram file, got number");
    ERR("{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"S\", \"blocks\": [\n"
        "    { \"type\": \"Gain\", \"name\": \"G\" } ],\n    \"signals\": [ { \"from\": \"G\", \"to\": \"H\" } ] }\n] }",
        "t.json:4:39: error: signals[0]: unknown block 'H' (did you mean 'G'?)");
    READ_ERR(FIX "t.json", "{ \"flange\": 1, \"blocks\": [\n  { \"type\": \"Subsystem\", \"name\": \"S\", \"file\": \"nope.json\" }\n] }",
             FIX "t.json:2:47: error: block 'S' (blocks[0]): cannot read subsystem file '" FIX "nope.json': No such file or directory");

    /* A cycle through two files, reported where it closes. */
    cap_begin(&cap);
    g = dgm_read(FIX "cycle_a.json", &cap.d);
    out = cap_end(&cap);
    CHECK(g == NULL);
    CHECK_HAS(out, FIX "cycle_b.json:4:49: error: block 'A' (blocks[0]): subsystem cycle: "
              FIX "cycle_a.json -> " FIX "cycle_b.json -> " FIX "cycle_a.json");
    free(out);
    /* A file including itself, read from a string named after it. */
    char *self = slurp(FIX "cycle_b.json");
    READ_ERR(FIX "cycle_a.json", self ? self : "", "subsystem cycle: " FIX "cycle_a.json -> " FIX "cycle_a.json");
    free(self);

    /* A broken library file included twice is reported once, in its own file. */
    cap_begin(&cap);
    g = dgm_read(FIX "broken_top.json", &cap.d);
    out = cap_end(&cap);
    CHECK(g == NULL);
    CHECK_HAS(out, FIX "lib/broken.json:4:3: error: unknown key 'singals' (did you mean 'signals'?)");
    CHECK(count_of(out, "unknown key 'singals'") == 1);
    CHECK(cap.d.n_err == 1);
    free(out);
}

/*---- flange set ----*/

typedef struct Tmp { char dir[64], model[96], sub[96], init[96]; } Tmp;

static void tmp_make(Tmp *t)
{
    snprintf(t->dir, sizeof t->dir, "/tmp/test_dgm_XXXXXX");
    CHECK(mkdtemp(t->dir) != NULL);
    char lib[96];
    snprintf(lib, sizeof lib, "%s/lib", t->dir);
    mkdir(lib, 0755);
    snprintf(t->model, sizeof t->model, "%s/driveline.json", t->dir);
    snprintf(t->sub, sizeof t->sub, "%s/sub_top.json", t->dir);
    snprintf(t->init, sizeof t->init, "%s/driveline_init.m", t->dir);
    static const char *const files[] = { "driveline.json", "driveline_init.m", "sub_top.json",
                                         "lib/shaft.json" };
    for (int k = 0; k < COUNT(files); k++) {
        char src[128], dst[128];
        snprintf(src, sizeof src, FIX "%s", files[k]);
        snprintf(dst, sizeof dst, "%s/%s", t->dir, files[k]);
        char *s = slurp(src);
        CHECK(s != NULL);
        put(dst, s ? s : "");
        free(s);
    }
}

/* Nothing but the files we made: no temporary file is left behind. */
static int tmp_count(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    for (struct dirent *e; d && (e = readdir(d));)
        n += e->d_name[0] != '.' || (e->d_name[1] && strcmp(e->d_name, "..") != 0);
    if (d)
        closedir(d);
    return n;
}

static void tmp_remove(Tmp *t)
{
    static const char *const files[] = { "driveline.json", "driveline_init.m", "sub_top.json",
                                         "lib/shaft.json", "m.json", "lib" };
    for (int k = 0; k < COUNT(files); k++) {
        char p[128];
        snprintf(p, sizeof p, "%s/%s", t->dir, files[k]);
        if (remove(p) != 0 && k < 4)
            CHECK(0);
    }
    CHECK(rmdir(t->dir) == 0);
}

/* Apply one set and check that the diff is exactly `want` (the new lines)
 * in place of `n_old` lines from 1-based line `line`. */
#define SET_OK(path, assign, line, n_old, want) do { \
    char *a_ = slurp(path); Cap c_; cap_begin(&c_); char *as_[] = { (char *)(assign) }; \
    int rc_ = dgm_set((path), 1, as_, 0, &c_.d); char *o_ = cap_end(&c_); \
    CHECK(rc_ == 0); CHECK_STR(o_ ? o_ : "", ""); \
    char *b_ = slurp(path); int f_, na_; char *d_ = line_diff(a_, b_, &f_, &na_); \
    CHECK(f_ == (line) - 1); CHECK(na_ == (n_old)); CHECK_STR(d_, (want)); \
    free(a_); free(b_); free(d_); free(o_); } while (0)

/* The text an edit gives (dgm_edit_text: not checked, not written): the
 * diff as in SET_OK, and the file untouched. */
#define TEXT_OK(path, assign, line, n_old, want) do { \
    char *a_ = slurp(path); Cap c_; cap_begin(&c_); char *as_[] = { (char *)(assign) }; \
    Diagram *g_ = dgm_read((path), &c_.d); char *t_ = g_ ? dgm_edit_text(g_, 1, as_, &c_.d) : NULL; \
    char *o_ = cap_end(&c_); CHECK(t_ != NULL); CHECK_STR(o_ ? o_ : "", ""); \
    int f_, na_; char *d_ = line_diff(a_, t_, &f_, &na_); \
    CHECK(f_ == (line) - 1); CHECK(na_ == (n_old)); CHECK_STR(d_, (want)); \
    char *b_ = slurp(path); CHECK(a_ && b_ && strcmp(a_, b_) == 0); \
    dgm_free(g_); free(a_); free(b_); free(d_); free(o_); free(t_); } while (0)

/* A set that must fail with frag and leave the file exactly as it was. */
#define SET_ERR(path, n, assigns, frag) do { \
    char *a_ = slurp(path); Cap c_; cap_begin(&c_); \
    int rc_ = dgm_set((path), (n), (assigns), 0, &c_.d); char *o_ = cap_end(&c_); \
    CHECK(rc_ == -1); CHECK_HAS(o_, (frag)); char *b_ = slurp(path); \
    CHECK(a_ && b_ && strcmp(a_, b_) == 0); free(a_); free(b_); free(o_); } while (0)

static void test_set(void)
{
    Tmp t;
    tmp_make(&t);
    const char *m = t.model;
    int n_files = tmp_count(t.dir);
    chmod(m, 0640);

    SET_OK(m, "Motor.J=0.02", 14, 1,
           "    { \"type\": \"Inertia\", \"name\": \"Motor\", \"J\": 0.02, \"w0\": 0 },");
    SET_OK(m, "Motor.J = J_motor * 2", 14, 1,
           "    { \"type\": \"Inertia\", \"name\": \"Motor\", \"J\": \"J_motor * 2\", \"w0\": 0 },");
    SET_OK(m, "Motor.J=1e-3", 14, 1,
           "    { \"type\": \"Inertia\", \"name\": \"Motor\", \"J\": 1e-3, \"w0\": 0 },");
    SET_OK(m, "Motor.J=.5", 14, 1,       /* not a JSON number: kept as an expression */
           "    { \"type\": \"Inertia\", \"name\": \"Motor\", \"J\": \".5\", \"w0\": 0 },");
    SET_OK(m, "Motor.theta0=-0.5", 14, 1,   /* a new key of a one-line block */
           "    { \"type\": \"Inertia\", \"name\": \"Motor\", \"J\": \".5\", \"w0\": 0, \"theta0\": -0.5 },");
    SET_OK(m, "To rpm.K=60/(2*pi)", 18, 1,
           "    { \"type\": \"Gain\", \"name\": \"To rpm\", \"K\": \"60/(2*pi)\" },");
    TEXT_OK(m, "Torque demand.value=say \"hi\" \\ now", 12, 1,
           "    { \"type\": \"Constant\", \"name\": \"Torque demand\", \"value\": \"say \\\"hi\\\" \\\\ now\" },");
    TEXT_OK(m, "Scope.inputs=[\"a\",\"b c\"]", 19, 1,
           "    { \"type\": \"Scope\", \"name\": \"Scope\", \"inputs\": [\"a\", \"b c\"] }");
    SET_OK(m, "T_demand=20", 8, 1, "    \"T_demand\": 20,");
    SET_OK(m, "k_new=[1 2 3]", 9, 1, "    \"c_shaft\": \"4 * c_base\",\n    \"k_new\": \"[1 2 3]\"");
    struct stat st;
    CHECK(stat(m, &st) == 0 && (st.st_mode & 0777) == 0640);   /* mode kept */
    CHECK(tmp_count(t.dir) == n_files);                        /* no temporary left */

    /* Several at once: one read, one write. */
    char *two[] = { "Motor.J=1", "Motor.w0=2" };
    Cap cap;
    cap_begin(&cap);
    CHECK(dgm_set(m, 2, two, 0, &cap.d) == 0);
    free(cap_end(&cap));
    char *now = slurp(m);
    CHECK_HAS(now, "    { \"type\": \"Inertia\", \"name\": \"Motor\", \"J\": 1, \"w0\": 2, \"theta0\": -0.5 },\n");
    free(now);
    /* The edited file still reads. */
    cap_begin(&cap);
    Diagram *g = dgm_read(m, &cap.d);
    free(cap_end(&cap));
    CHECK(g && g->n_vars == 3 && g->blocks[2].n_params == 3);
    dgm_free(g);

    /* Errors name the assignment and leave the file untouched. */
    char *e1[] = { "Motr.J=1" };
    SET_ERR(m, 1, e1, "driveline.json: error: set 'Motr.J=1': no block 'Motr' (did you mean 'Motor'?)");
    char *e2[] = { "Motor.j=1" };
    SET_ERR(m, 1, e2, "driveline.json:15:5: error: set 'Motor.j=1': block 'Motor' (Inertia) has no "
            "parameter 'j' (did you mean 'J'?)");
    char *e3[] = { "Motor.zzzzzz=1" };
    SET_ERR(m, 1, e3, "has no parameter 'zzzzzz'\n  hint: parameters of 'Inertia': J, w0, theta0");
    char *e4[] = { "Motor.J" };
    SET_ERR(m, 1, e4, "set 'Motor.J': expected NAME=EXPR or Block.param=EXPR");
    char *e5[] = { "2x=1" };
    SET_ERR(m, 1, e5, "set '2x=1': '2x' is not a variable name");
    char *e6[] = { "Motor.J=" };
    SET_ERR(m, 1, e6, "set 'Motor.J=': empty expression after '='");
    char *e7[] = { "=3" };
    SET_ERR(m, 1, e7, "set '=3': nothing before '='");
    char *e8[] = { "Scope.inputs=abc" };
    SET_ERR(m, 1, e8, "set 'Scope.inputs=abc': parameter 'inputs' takes a JSON array of strings");
    char *e9[] = { "Motor/X.J=1" };
    SET_ERR(m, 1, e9, "driveline.json:15:5: error: set 'Motor/X.J=1': block 'Motor' (Inertia) is not a Subsystem");
    char *e10[] = { "Motor." };
    SET_ERR(m, 1, e10, "expected NAME=EXPR");
    char *e11[] = { "Motor.=1" };
    SET_ERR(m, 1, e11, "set 'Motor.=1': no parameter name after '.'");
    char *e12[] = { "Motor.J=2", "Motr.w0=1" };            /* one bad: none applied */
    SET_ERR(m, 2, e12, "set 'Motr.w0=1': no block 'Motr'");
    char *e13[] = { ".J=2" };
    SET_ERR(m, 1, e13, "set '.J=2': no block name before '.'");
    char *e14[] = { "A/B=2" };
    SET_ERR(m, 1, e14, "set 'A/B=2': expected 'Block.param' or 'Sub/Block.param' before '='");

    /* Subsystems: inside an inline one, a mask value, one in a file. */
    const char *s = t.sub;
    SET_OK(s, "Ctrl/P.K=7", 9, 1, "        { \"type\": \"Gain\", \"name\": \"P\", \"K\": 7 },");
    TEXT_OK(s, "Ctrl.Kp=Kp_base", 16, 1, "      \"Kp\": \"Kp_base\" },");
    SET_OK(s, "Shaft.k_scale=2", 17, 1,
           "    { \"type\": \"Subsystem\", \"name\": \"Shaft\", \"file\": \"lib/shaft.json\", \"c\": 300, \"k_scale\": 2 },");
    SET_OK(s, "gain=3", 3, 0, "  \"variables\": {\n    \"gain\": 3\n  },");
    SET_OK(s, "other=4", 4, 1, "    \"gain\": 3,\n    \"other\": 4");
    char *s1[] = { "Shaft/Spring.c=5" };
    SET_ERR(s, 1, s1, "sub_top.json:21:5: error: set 'Shaft/Spring.c=5': block 'Shaft' is a subsystem "
            "from file '");
    SET_ERR(s, 1, s1, "lib/shaft.json': set 'Spring.c' in that file");
    char *s2[] = { "Shaft.cc=1" };
    SET_ERR(s, 1, s2, "set 'Shaft.cc=1': subsystem 'Shaft' has no mask parameter 'cc' (did you mean 'c'?)");
    char *s3[] = { "Ctrl/PP.K=1" };
    SET_ERR(s, 1, s3, "set 'Ctrl/PP.K=1': no block 'PP' in subsystem 'Ctrl' (did you mean 'P'?)");
    char *s4[] = { "Ctrl/P/Z.K=1" };
    SET_ERR(s, 1, s4, "set 'Ctrl/P/Z.K=1': block 'P' (Gain) is not a Subsystem");

    /* Layouts: a block over several lines, an empty object, a one-line file. */
    char mm[128];
    snprintf(mm, sizeof mm, "%s/m.json", t.dir);
    put(mm, "{\n\t\"flange\": 1,\n\t\"variables\": {},\n\t\"blocks\": [\n\t\t{\n\t\t\t\"type\": \"Inertia\",\n"
            "\t\t\t\"name\": \"M\",\n\t\t\t\"J\": 1\n\t\t}\n\t]\n}\n");
    SET_OK(mm, "M.w0=3", 8, 1, "\t\t\t\"J\": 1,\n\t\t\t\"w0\": 3");
    SET_OK(mm, "x=1", 3, 1, "\t\"variables\": { \"x\": 1 },");
    put(mm, "{ \"flange\": 1, \"blocks\": [{ \"type\": \"Inertia\", \"name\": \"M\", \"J\": 1 }] }\n");
    SET_OK(mm, "y=2", 1, 1, "{ \"flange\": 1, \"variables\": { \"y\": 2 }, \"blocks\": [{ \"type\": \"Inertia\", "
           "\"name\": \"M\", \"J\": 1 }] }");
    put(mm, "{\n  \"flange\": 1\n}\n");
    SET_OK(mm, "z=2", 2, 1, "  \"flange\": 1,\n  \"variables\": {\n    \"z\": 2\n  }");
    /* Choices are checked against the list; booleans stay booleans. */
    const BlockType *bt;
    const ParamSpec *ps = find_kind(PK_CHOICE, &bt);
    if (ps) {
        char text[256], as[128], frag[256], first[64];
        snprintf(first, sizeof first, "%.*s", (int)strcspn(ps->choices, "|"), ps->choices);
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [{ \"type\": \"%s\", \"name\": \"X\" }] }\n",
                 bt->name);
        put(mm, text);
        snprintf(as, sizeof as, "X.%s=nonsense", ps->name);
        char *ce[] = { as };
        snprintf(frag, sizeof frag, "set '%s': parameter '%s': 'nonsense' is not one of %s", as, ps->name,
                 ps->choices);
        SET_ERR(mm, 1, ce, frag);
        snprintf(as, sizeof as, "X.%s=%s", ps->name, first);
        char *cok[] = { as };
        cap_begin(&cap);
        CHECK(dgm_set(mm, 1, cok, 0, &cap.d) == 0);
        free(cap_end(&cap));
        char *txt = slurp(mm);
        snprintf(frag, sizeof frag, "\"%s\": \"%s\" }", ps->name, first);
        CHECK_HAS(txt, frag);
        free(txt);
    }
    if ((ps = find_kind(PK_BOOL, &bt)) != NULL) {
        char text[256], as[128], frag[128];
        snprintf(text, sizeof text, "{ \"flange\": 1, \"blocks\": [{ \"type\": \"%s\", \"name\": \"X\" }] }\n",
                 bt->name);
        put(mm, text);
        snprintf(as, sizeof as, "X.%s=true", ps->name);
        char *bok[] = { as };
        cap_begin(&cap);
        CHECK(dgm_set(mm, 1, bok, 0, &cap.d) == 0);
        free(cap_end(&cap));
        char *txt = slurp(mm);
        snprintf(frag, sizeof frag, "\"%s\": true }", ps->name);
        CHECK_HAS(txt, frag);
        free(txt);
    }
    /* A file with errors is not edited. */
    put(mm, "{ \"flange\": 1, \"blocks\": [{ \"type\": \"Inertia\", \"name\": \"M\", \"Jx\": 1 }] }\n");
    char *b1[] = { "M.J=2" };
    SET_ERR(mm, 1, b1, "m.json: error: not changed: the file has errors");
    CHECK(tmp_count(t.dir) == n_files + 1);
    tmp_remove(&t);
}

/*---- the format document's example is the driveline fixture ----*/

static void test_doc_example(void)
{
    char *doc = slurp("docs/diagram-format.md");
    CHECK(doc != NULL);
    if (!doc)
        return;
    const char *h = strstr(doc, "## A complete example");
    const char *b = h ? strstr(h, "```json\n") : NULL;
    const char *e = b ? strstr(b + 8, "\n```") : NULL;
    CHECK(b && e);
    char *fix = slurp(FIX "driveline.json");
    if (b && e && fix) {
        char *ex = strndup(b + 8, (size_t)(e - b - 8) + 1);
        CHECK_STR(ex, fix);
        free(ex);
    }
    free(fix);
    free(doc);
}

/*---- errors inside the big arrays, which are parsed item by item ----*/

/* Reading text must fail with exactly one error, containing frag. */
#define ERR1(text, frag) do { Cap cap_; cap_begin(&cap_); \
    Diagram *g_ = dgm_read_string((text), "t.json", &cap_.d); char *o_ = cap_end(&cap_); \
    CHECK(g_ == NULL); CHECK(cap_.d.n_err == 1); CHECK_HAS(o_, (frag)); \
    dgm_free(g_); free(o_); } while (0)

static void test_item_syntax(void)
{
    /* each after a block with a semantic error: the syntax error alone is
     * reported, where jansson finds it in the whole file */
#define B0 "{ \"flange\": 1, \"blocks\": [ { \"type\": \"Nope\", \"name\": \"A\" },\n  "
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"G\", \"K\": 1, \"K\": 2 } ] }",
         "t.json:2:42: error: duplicate key \"K\" in this object");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"C:\\path\" } ] }", "t.json:2:29: error: invalid escape at \"C:\\p");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"a\tb\" } ] }", "t.json:2:29: error: control character 0x9 at \"a");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"G\", \"K\": 007 } ] }", "t.json:2:39: error: invalid number 0 (no leading zeros in JSON)");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"G\", \"K\": 1e999 } ] }",
         "t.json:2:39: error: number 1e999 is too large");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"G\", \"K\": 99999999999999999999 } ] }",
         "t.json:2:39: error: too big integer at 99999999999999999999");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"G\", \"K\": True } ] }", "t.json:2:39: error: invalid token True");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"\\u0000\" } ] }", "\\u0000 is not allowed");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"\\udc00\" } ] }", "invalid Unicode '\\uDC00'");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"\\ud800x\" } ] }", "invalid Unicode '\\uD800'");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"\xe9t\xe9\" } ] }", "invalid UTF-8");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"\xc0\xaf\" } ] }", "invalid UTF-8");
    ERR1(B0 "{ \"type\": \"Gain\", \"name\": \"\xed\xa0\x80\" } ] }", "invalid UTF-8");
#undef B0
    /* nested deeper than jansson reads */
    char *deep = malloc(2 * 2100 + 64);
    int n = sprintf(deep, "{ \"flange\": 1, \"x\": ");
    for (int k = 0; k < 2100; k++)
        deep[n++] = '[';
    for (int k = 0; k < 2100; k++)
        deep[n++] = ']';
    strcpy(deep + n, " }");
    ERR1(deep, "maximum parsing depth reached");
    free(deep);
    /* what jansson accepts the pass accepts too: escapes, pairs, UTF-8, edge numbers */
    Cap cap;
    cap_begin(&cap);
    Diagram *g = dgm_read_string("{ \"flange\": 1, \"blocks\": [ { \"type\": \"Gain\", \"name\": "
                                 "\"\\u00e9\\ud83d\\ude00\\\"\\\\\\/\\b\\f\\n\\r\\t\xc3\xa9\xf0\x9f\x98\x80\", "
                                 "\"K\": -0.0e-400 },\n { \"type\": \"Gain\", \"name\": \"H\", "
                                 "\"K\": -9223372036854775808 } ] }", "t.json", &cap.d);
    char *out = cap_end(&cap);
    /* refused only as a name: \b is a control character */
    CHECK_HAS(out, "t.json:1:60: error: blocks[0]: block name \"\xc3\xa9\xf0\x9f\x98\x80\\\"\\\\/\\b");
    CHECK(cap.d.n_err == 1 && strstr(out, "(U+0008) at character 6") != NULL);
    free(out);
    dgm_free(g);
}

/*---- limits ----*/

static void test_limits(void)
{
    /* inline subsystems nested 101 deep: the 101st is refused where it is */
    char *t = malloc(101 * 80 + 200), *p = t;
    p += sprintf(p, "{ \"flange\": 1, \"blocks\": [");
    for (int k = 0; k < 101; k++)
        p += sprintf(p, "\n{ \"type\": \"Subsystem\", \"name\": \"S\", \"blocks\": [");
    p += sprintf(p, " { \"type\": \"Gain\", \"name\": \"G\" }");
    for (int k = 0; k < 101; k++)
        p += sprintf(p, " ] }");
    p += sprintf(p, " ] }");
    char want[600];
    p = want + sprintf(want, "t.json:102:1: error: block 'S");
    for (int k = 1; k < 101; k++)
        p += sprintf(p, "/S");
    sprintf(p, "' (blocks[0]): subsystems are nested more than 100 levels deep here");
    ERR1(t, want);
    free(t);
    /* 100 levels are fine, and the count of blocks once expanded is known */
    t = malloc(100 * 160 + 200);
    p = t;
    p += sprintf(p, "{ \"flange\": 1, \"blocks\": [");
    for (int k = 0; k < 100; k++)
        p += sprintf(p, "\n{ \"type\": \"Subsystem\", \"name\": \"S\", \"blocks\": [ { \"type\": \"Gain\", \"name\": \"G\" },");
    p += sprintf(p, " { \"type\": \"Gain\", \"name\": \"H\" }");
    for (int k = 0; k < 100; k++)
        p += sprintf(p, " ] }");
    p += sprintf(p, " ] }");
    Cap cap;
    cap_begin(&cap);
    Diagram *g = dgm_read_string(t, "t.json", &cap.d);
    char *out = cap_end(&cap);
    CHECK_STR(out, "");
    free(out);
    CHECK(g && g->n_flat == 101);
    dgm_free(g);
    free(t);
}

/*---- names ----*/

static void test_names(void)
{
    Names t = { 0 };
    char keys[3000][8];
    int all = 1;
    for (int k = 0; k < 3000; k++) {
        snprintf(keys[k], sizeof keys[k], "b%d", k);
        all &= names_add(&t, keys[k], k) == k;
    }
    CHECK(all);
    CHECK(t.n == 3000 && t.cap >= 6000);
    CHECK(names_add(&t, "b17", 99) == 17);          /* already there: the old value */
    CHECK(names_get(&t, "b2999", 5) == 2999);
    CHECK(names_get(&t, "b12.port", 3) == 12);      /* a prefix of a longer text */
    CHECK(names_get(&t, "b3000", 5) == -1 && names_get(&t, "b", 1) == -1);
    CHECK(names_key(&t, "b5", 2) == keys[5]);
    names_free(&t);
    CHECK(names_get(&t, "b1", 2) == -1);
    char buf[256];
    dgm_safe_name("../../../x", buf, sizeof buf);
    CHECK_STR(buf, "_._.._.._x");
    dgm_safe_name("..", buf, sizeof buf);
    CHECK_STR(buf, "_.");
    dgm_safe_name("a\\b\x1b[2J\xc2\x9b", buf, sizeof buf);
    CHECK_STR(buf, "a_b_[2J_");
    dgm_safe_name("motor \xc3\xa9t\xc3\xa9", buf, sizeof buf);
    CHECK_STR(buf, "motor \xc3\xa9t\xc3\xa9");
    dgm_safe_name("ab\xc3\xa9", buf, 4);                /* cut inside a character: dropped */
    CHECK_STR(buf, "ab");
    dgm_safe_name("", buf, sizeof buf);
    CHECK_STR(buf, "_");
}

int main(void)
{
    test_library();
    test_tok();
    test_full_model();
    test_syntax();
    test_top_errors();
    test_block_errors();
    test_signal_node_errors();
    test_subsystems();
    test_set();
    test_doc_example();
    test_item_syntax();
    test_limits();
    test_names();
    return MT_DONE();
}
