/* test_fuzz_regress.c: every input in tests/fuzz/regress/ (minimised fuzzer
 * findings and hand-made edge cases, see tests/fuzz/README.md) goes through
 * the fuzzer's path, dgm_read_string then model_compile and model_free, and
 * must either compile without errors or fail with at least one reported
 * "error:" message; never both, never neither.  A file named ok_* is a valid
 * diagram and must compile.  Crashes, leaks and undefined
 * behaviour show under `make san`.  Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>

#include "dgm.h"
#include "model.h"

#define DIR_REGRESS "tests/fuzz/regress/"

/* Whole file, NUL-terminated (a NUL inside ends the text, as in the fuzzer). */
static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t n = 0, cap = 4096;
    char *s = malloc(cap);
    for (size_t k; (k = fread(s + n, 1, cap - n - 1, f)) > 0;) {
        n += k;
        if (cap - n - 1 == 0)
            s = realloc(s, cap *= 2);
    }
    fclose(f);
    s[n] = 0;
    return s;
}

static int by_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* One input; 1 if it behaved (success xor reported error; success if must_ok). */
static int run_one(const char *path, int must_ok)
{
    char *text = slurp(path);
    CHECK(text != NULL);
    if (!text)
        return 0;
    char *buf = NULL;
    size_t len = 0;
    DiagList d = { 0 };
    d.out = open_memstream(&buf, &len);
    Model *m = NULL;
    Diagram *dg = dgm_read_string(text, path, &d);
    if (dg)
        m = model_compile(dg, NULL, 0, &d);
    fclose(d.out);
    int ok = m ? d.n_err == 0 : !must_ok && d.n_err > 0 && strstr(buf, "error:") != NULL;
    if (!ok)
        fprintf(stderr, "%s: %s with %d errors; messages:\n%s\n", path,
                m ? "compiled" : "failed", d.n_err, buf);
    CHECK(ok);
    model_free(m);
    free(buf);
    free(text);
    return ok;
}

int main(void)
{
    DIR *dir = opendir(DIR_REGRESS);
    CHECK(dir != NULL);
    if (!dir)
        return MT_DONE();
    char **names = NULL;
    int n = 0;
    for (struct dirent *e; (e = readdir(dir));) {
        if (e->d_name[0] == '.')
            continue;
        names = realloc(names, (size_t)(n + 1) * sizeof *names);
        names[n++] = strdup(e->d_name);
    }
    closedir(dir);
    qsort(names, (size_t)n, sizeof *names, by_name);
    /* the directory holds the cases: an empty one means they were lost */
    CHECK(n > 0);
    int good = 0;
    for (int k = 0; k < n; k++) {
        char path[1024];
        snprintf(path, sizeof path, "%s%s", DIR_REGRESS, names[k]);
        good += run_one(path, strncmp(names[k], "ok_", 3) == 0);
        free(names[k]);
    }
    free(names);
    printf("%d of %d regression inputs behaved\n", good, n);
    return MT_DONE();
}
