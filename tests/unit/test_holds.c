/* test_holds.c: scope CSV files (bit-exact round trip, quoting, every read
 * error with its position), atomic writes, held sets (save, replace, drop,
 * clear, order, matching, stale sets, damaged files), and out_write without
 * pictures (files, cursor readings, renderer errors).
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include "holds.h"
#include "output.h"
#include "report.h"
#include "trace.h"

static char tmp[64];

static void path(char *buf, size_t n, const char *rel)
{
    snprintf(buf, n, "%s/%s", tmp, rel);
}

static int exists(const char *rel)
{
    char p[256];
    path(p, sizeof p, rel);
    struct stat st;
    return stat(p, &st) == 0;
}

static void put_file(const char *rel, const char *text)
{
    char p[256];
    path(p, sizeof p, rel);
    FILE *f = fopen(p, "w");
    fputs(text, f);
    fclose(f);
}

/* A scope with plots "Speed [rad/s]" (one column) and "Currents" (ia, ib). */
static void make_scope(ScopeRec *s, const char *path_, size_t n, double gain)
{
    memset(s, 0, sizeof *s);
    s->path = strdup(path_);
    s->stem = strdup(path_);
    for (char *c = s->stem; *c; c++)
        if (*c == '/')
            *c = '.';
    s->model = strdup("drive");
    s->n_plots = 2;
    s->plot = calloc(2, sizeof *s->plot);
    s->plot[0] = (ScopePlot){ strdup("Speed [rad/s]"), 0, 1, NAN, NAN };
    s->plot[1] = (ScopePlot){ strdup("Currents"), 1, 2, -2, 2 };
    s->n_cols = 3;
    s->col = calloc(3, sizeof *s->col);
    s->col[0] = strdup("Speed [rad/s]");
    s->col[1] = strdup("Currents:ia");
    s->col[2] = strdup("Currents:ib");
    for (size_t i = 0; i < n; i++) {
        double t = 0.01 * (double)i;
        double row[3] = { gain * t, sin(t), cos(t) };
        trace_append(s, t, row);
    }
}

/*---- CSV ----*/

static void test_csv_roundtrip(void)
{
    ScopeRec s = { 0 };
    s.path = strdup("Sub/Scope");
    s.stem = strdup("Sub.Scope");
    s.n_cols = 4;
    s.col = calloc(4, sizeof *s.col);
    s.col[0] = strdup("plain");
    s.col[1] = strdup("with, comma:x");
    s.col[2] = strdup("say \"hi\"[1]");
    s.col[3] = strdup(" padded");
    uint64_t seed = 88172645463325252ull;
    static const double special[] = { 0.1, -0.0, 5e-324, 1.7976931348623157e308, -1e-310,
                                      1.0 / 3, 123456789012345678.0, 2.5e-8 };
    size_t n = 2000;
    for (size_t i = 0; i < n; i++) {
        double row[4];
        for (int k = 0; k < 4; k++) {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            uint64_t bits = seed;
            double v;
            memcpy(&v, &bits, sizeof v);
            if (!isfinite(v))
                v = (double)(seed >> 11) * 0x1p-53;
            row[k] = i < 8 ? special[(i + (size_t)k) % 8] : v;
        }
        CHECK(trace_append(&s, 1e-3 * (double)i / 3, row) == 0);
    }
    CHECK(s.cap >= s.n && s.n == n);
    char err[512] = "";
    CHECK(trace_write_csv(&s, tmp, err, sizeof err) == 0);
    char p[256];
    path(p, sizeof p, "Sub.Scope.csv");
    ScopeRec r;
    CHECK(trace_read_csv(p, &r, err, sizeof err) == 0);
    CHECK(r.n == n && r.n_cols == 4);
    int same = r.n == n && r.n_cols == 4 && memcmp(r.t, s.t, n * sizeof *s.t) == 0 &&
               memcmp(r.y, s.y, n * 4 * sizeof *s.y) == 0;
    CHECK(same);                                       /* bit for bit, -0 included */
    for (int k = 0; k < 4 && r.n_cols == 4; k++)
        CHECK_STR(r.col[k], s.col[k]);
    CHECK_STR(r.stem, "Sub.Scope");
    /* plots from the headings: "plain", "with, comma", "say "hi"", " padded" */
    CHECK(r.n_plots == 4);
    if (r.n_plots == 4) {
        CHECK_STR(r.plot[1].label, "with, comma");
        CHECK_STR(r.plot[2].label, "say \"hi\"");
        CHECK(isnan(r.plot[0].ymin) && isnan(r.plot[0].ymax));
    }
    /* the header as RFC 4180 writes it */
    FILE *f = fopen(p, "r");
    char line[256] = "";
    CHECK(f && fgets(line, sizeof line, f));
    if (f)
        fclose(f);
    CHECK_STR(line, "time,plain,\"with, comma:x\",\"say \"\"hi\"\"[1]\",\" padded\"\n");
    /* shortest round-trip numbers: 0.1 is written as 0.1 */
    char buf[40];
    trace_fmt_double(buf, sizeof buf, 0.1);
    CHECK_STR(buf, "0.1");
    trace_fmt_double(buf, sizeof buf, 1.0 / 3);
    CHECK_STR(buf, "0.3333333333333333");
    trace_fmt_double(buf, sizeof buf, -INFINITY);
    CHECK_STR(buf, "-inf");
    trace_free(&r);
    trace_free(&s);
    CHECK(s.n == 0 && s.t == NULL);
}

static void test_plot_of(void)
{
    char b[64];
    CHECK_STR(trace_plot_of("Currents:ia", b, sizeof b), "Currents");
    CHECK_STR(trace_plot_of("Currents[2]", b, sizeof b), "Currents");
    CHECK_STR(trace_plot_of("Speed [rad/s]", b, sizeof b), "Speed [rad/s]");
    CHECK_STR(trace_plot_of("Speed [rad/s][12]", b, sizeof b), "Speed [rad/s]");
    CHECK_STR(trace_plot_of("Speed [rad/s]:w", b, sizeof b), "Speed [rad/s]");
    CHECK_STR(trace_plot_of("x[]", b, sizeof b), "x[]");
    CHECK_STR(trace_plot_of("abcdef", b, 4), "abc");
}

static void read_error(const char *text, const char *want)
{
    put_file("bad.csv", text);
    char p[256], err[512] = "";
    path(p, sizeof p, "bad.csv");
    ScopeRec r;
    CHECK(trace_read_csv(p, &r, err, sizeof err) == -1);
    CHECK_HAS(err, want);
    CHECK_HAS(err, "bad.csv");
}

static void test_csv_errors(void)
{
    read_error("", "bad.csv: no header row (empty file)");
    read_error("time,a\n0,1\n1,2,3\n", "bad.csv:3:5: more fields than the 2 of the header row");
    read_error("time,a,b\n0,1,2\n1,2\n", "bad.csv:3: 2 fields, the header row has 3");
    read_error("time,a\n0,1\n1,abc\n", "bad.csv:3:3: not a number: 'abc'");
    read_error("time,a\n0,1\n2,1\n1,1\n", "bad.csv:4:1: time goes backwards");
    read_error("time,\"a\n", "bad.csv:1:6: unterminated quoted field");
    read_error("time,\"a\"b\n", "bad.csv:1:9: text after a closing quote");
    read_error("time,a\nnan,1\n", "bad.csv:2:1: time is not a number");
    char err[512] = "";
    ScopeRec r;
    CHECK(trace_read_csv("/nonexistent/none.csv", &r, err, sizeof err) == -1);
    CHECK_HAS(err, "/nonexistent/none.csv: cannot open: No such file or directory");
    /* CRLF, a byte order mark, blank lines, a quoted heading with a newline,
     * columns of one plot apart (regrouped) */
    put_file("ok.csv",
             "\xEF\xBB\xBFtime,\"two\nlines\",c:x,d,c:y\r\n0,1,2,3,4\r\n\r\n1,5,6,7,8\r\n");
    char p[256];
    path(p, sizeof p, "ok.csv");
    CHECK(trace_read_csv(p, &r, err, sizeof err) == 0);
    CHECK(r.n == 2 && r.n_cols == 4 && r.n_plots == 3);
    if (r.n_plots == 3 && r.n == 2) {
        CHECK_STR(r.col[0], "two\nlines");
        CHECK_STR(r.plot[1].label, "c");
        CHECK(r.plot[1].col0 == 1 && r.plot[1].width == 2);
        CHECK_STR(r.col[2], "c:y");
        CHECK_NEAR(r.y[1 * 4 + 2], 8, 0);         /* c:y moved next to c:x */
        CHECK_NEAR(r.y[1 * 4 + 3], 7, 0);
    }
    trace_free(&r);
}

static void test_atomic(void)
{
    char p[256], err[512] = "";
    path(p, sizeof p, "deep/er/file.txt");
    CHECK(write_atomic(p, "hello", 5, err, sizeof err) == 0);
    CHECK(write_atomic(p, "bye", 3, err, sizeof err) == 0);
    FILE *f = fopen(p, "r");
    char b[16] = "";
    CHECK(f && fread(b, 1, sizeof b - 1, f) == 3);
    if (f)
        fclose(f);
    CHECK_STR(b, "bye");
    /* a path through a regular file cannot be made */
    path(p, sizeof p, "deep/er/file.txt/x.csv");
    CHECK(write_atomic(p, "x", 1, err, sizeof err) == -1);
    CHECK_HAS(err, "x.csv: cannot create directory");
    CHECK_HAS(err, "Not a directory");
}

/*---- Held sets ----*/

static void test_holds(void)
{
    ScopeRec s[2];
    make_scope(&s[0], "Scope", 50, 1);
    make_scope(&s[1], "Drive/Currents", 30, 1);
    char err[512] = "";
    CHECK(holds_save(tmp, "Run 10", s, 2, err, sizeof err) == 0);
    CHECK(holds_save(tmp, "Run 2", s, 1, err, sizeof err) == 0);
    CHECK(holds_save(tmp, ".odd/label", s, 1, err, sizeof err) == -1);
    CHECK_HAS(err, "may not contain '/'");
    CHECK(holds_save(tmp, "", s, 1, err, sizeof err) == -1);
    CHECK(holds_save(tmp, "a.b %x", s, 1, err, sizeof err) == 0);
    CHECK(exists("holds/Run 10.hold") && exists("holds/a.b %25x.hold"));

    DiagList d = { 0 };
    char *msg = NULL;
    size_t mlen = 0;
    d.out = open_memstream(&msg, &mlen);
    HeldSet *h;
    int n;
    CHECK(holds_load(tmp, 1, NULL, &h, &n, &d) == 0);
    CHECK(n == 3);
    if (n == 3) {
        /* natural order: "Run 2" before "Run 10" */
        CHECK_STR(h[0].label, "Run 2");
        CHECK_STR(h[1].label, "Run 10");
        CHECK_STR(h[2].label, "a.b %x");
        CHECK(h[1].n_scope == 2 && strlen(h[1].created) == 20);
        const ScopeRec *c = holds_scope(&h[1], "Drive/Currents");
        CHECK(c != NULL);
        if (c) {
            CHECK(c->n == 30 && c->n_cols == 3 && c->n_plots == 2);
            CHECK_STR(c->stem, "Drive.Currents");
            CHECK_STR(c->model, "drive");
            int p = holds_plot(c, "Currents");
            CHECK(p == 1);
            if (p == 1) {
                CHECK(c->plot[1].col0 == 1 && c->plot[1].width == 2);
                CHECK_NEAR(c->plot[1].ymin, -2, 0);
                CHECK_NEAR(c->plot[1].ymax, 2, 0);
            }
            CHECK(memcmp(c->y, s[1].y, 30 * 3 * sizeof(double)) == 0);
        }
        CHECK(holds_scope(&h[0], "Drive/Currents") == NULL);
        CHECK(holds_plot(&s[0], "Voltage") == -1);
    }
    holds_free(h, n);
    /* skipping the label being held now */
    CHECK(holds_load(tmp, 1, "Run 10", &h, &n, &d) == 0);
    CHECK(n == 2);
    holds_free(h, n);

    /* replacing a label keeps one file, with the new data */
    ScopeRec s2;
    make_scope(&s2, "Scope", 7, 3);
    CHECK(holds_save(tmp, "Run 2", &s2, 1, err, sizeof err) == 0);
    CHECK(holds_load(tmp, 0, NULL, &h, &n, &d) == 0);   /* a listing: counts only */
    CHECK(n == 3);
    if (n == 3) {
        CHECK_STR(h[0].label, "Run 2");
        CHECK(h[0].n_scope == 1 && h[0].scope[0].n == 7 && h[0].scope[0].t == NULL);
        CHECK_STR(h[1].scope[1].path, "Drive/Currents");
        CHECK(h[1].scope[1].n == 30);
    }
    holds_free(h, n);

    /* stale sets: a scope that is gone, a plot that was renamed */
    ScopeRec cur;
    make_scope(&cur, "Scope", 5, 1);
    free(cur.plot[0].label);
    cur.plot[0].label = strdup("Speed [rad/sec]");
    CHECK(holds_load(tmp, 1, NULL, &h, &n, &d) == 0);
    fflush(d.out);
    size_t before = mlen;
    int w = holds_report_stale(h, n, &cur, 1, &d);
    fflush(d.out);
    const char *rep = msg + before;
    CHECK(w == 4);           /* Run 2: Speed; Run 10: Speed, Drive/Currents; a.b: Speed */
    CHECK_HAS(rep, "Run 10.hold: warning: held set 'Run 10': scope 'Drive/Currents' is not in "
                   "this run; its held traces are not drawn");
    CHECK_HAS(rep, "held set 'Run 2': scope 'Scope' has no plot 'Speed [rad/s]' any more");
    CHECK_HAS(rep, "hint: renamed to 'Speed [rad/sec]'?");
    holds_free(h, n);

    /* a damaged file is reported and left out */
    put_file("holds/broken.hold", "label: broken\ncreated: x\nscopes: 1\ncontains: 3: Scope\n"
             "scope: Scope\nstem: Scope\nmodel: m\nplot: 0 1 nan nan a\ndata: 3\ntime,a\n0,1\n");
    before = mlen;
    CHECK(holds_load(tmp, 1, NULL, &h, &n, &d) == 0);
    fflush(d.out);
    CHECK(n == 3);
    CHECK_HAS(msg + before, "broken.hold:9: warning: 1 rows of data, 3 declared (a damaged "
                            "file?)");
    CHECK_HAS(msg + before, "--drop 'broken'` removes it");
    holds_free(h, n);
    CHECK(holds_drop(tmp, "broken", err, sizeof err) == 0);

    /* drop and clear */
    CHECK(holds_drop(tmp, "Run 2", err, sizeof err) == 0);
    CHECK(!exists("holds/Run 2.hold"));
    CHECK(holds_drop(tmp, "Run 2", err, sizeof err) == -1);
    CHECK_HAS(err, "no held set 'Run 2'");
    int cleared = 0;
    CHECK(holds_clear(tmp, &cleared, err, sizeof err) == 0);
    CHECK(cleared == 2);
    CHECK(!exists("holds"));
    CHECK(holds_load(tmp, 1, NULL, &h, &n, &d) == 0 && n == 0);
    fclose(d.out);
    free(msg);
    trace_free(&s[0]);
    trace_free(&s[1]);
    trace_free(&s2);
    trace_free(&cur);
}

/*---- out_write without pictures ----*/

static int capture_begin(char *name)
{
    fflush(stdout);
    int fd = mkstemp(name), saved = dup(1);
    dup2(fd, 1);
    close(fd);
    return saved;
}

static void capture_end(int saved, const char *name, char *buf, size_t n)
{
    fflush(stdout);
    dup2(saved, 1);
    close(saved);
    FILE *f = fopen(name, "r");
    size_t k = f ? fread(buf, 1, n - 1, f) : 0;
    buf[k] = 0;
    if (f)
        fclose(f);
    unlink(name);
}

static void test_out_write(void)
{
    ScopeRec s[2];
    make_scope(&s[0], "Scope", 101, 1);
    make_scope(&s[1], "Drive/Currents", 101, 2);
    char dir[256];
    path(dir, sizeof dir, "out/run");
    DiagList d = { 0 };
    char *msg = NULL;
    size_t mlen = 0;
    d.out = open_memstream(&msg, &mlen);
    OutOpts o = { .png = 0, .hold = "Run 1", .t0 = NAN, .t1 = NAN };
    CHECK(out_write(s, 2, dir, &o, &d) == 0);
    CHECK(exists("out/run/Scope.csv") && exists("out/run/Drive.Currents.csv"));
    CHECK(exists("out/run/holds/Run 1.hold"));
    CHECK(!exists("out/run/Scope.png"));

    /* cursors: the readings of the current run and of every held set */
    s[0].y[100 * 3] = 99;                           /* current differs from Run 1 */
    OutOpts oc = { .png = 0, .t0 = NAN, .t1 = NAN, .n_cursors = 2, .cursor = { 0.5, 1.0 } };
    char name[] = "/tmp/th_outXXXXXX", out[8192];
    int saved = capture_begin(name);
    int rc = out_write(s, 1, dir, &oc, &d);
    capture_end(saved, name, out, sizeof out);
    CHECK(rc == 0);
    CHECK_HAS(out, "Scope: cursors at t1 = 0.5 s, t2 = 1 s (dt = 0.5 s, 1/dt = 2 Hz)");
    CHECK_HAS(out, "Speed [rad/s]");
    CHECK_HAS(out, "Run 1: Currents:ib");
    /* Speed at 0.5 is 0.5; at 1.0 the current run was changed to 99 */
    CHECK_HAS(out, "\n  Speed [rad/s]                    0.5              99            98.5\n");
    CHECK_HAS(out, "\n  Run 1: Speed [rad/s]             0.5               1             0.5\n");
    /* only Scope ran this time: Run 1's Drive/Currents is stale */
    fflush(d.out);
    CHECK_HAS(msg, "held set 'Run 1': scope 'Drive/Currents' is not in this run");

    /* a renderer that cannot be loaded: a clear error naming it */
    setenv("FLANGE_RENDER", "/nonexistent/libflange-render.so", 1);
    OutOpts op = { .png = 1, .t0 = NAN, .t1 = NAN };
    size_t before = mlen;
    CHECK(out_write(s, 1, dir, &op, &d) == -1);
    fflush(d.out);
    CHECK_HAS(msg + before, "/nonexistent/libflange-render.so: error: cannot load the renderer: ");
    CHECK_HAS(msg + before, "or run with --no-png");
    unsetenv("FLANGE_RENDER");

    /* a bad hold label is refused before anything is written */
    OutOpts ob = { .png = 0, .hold = "a/b", .t0 = NAN, .t1 = NAN };
    char d2[256];
    path(d2, sizeof d2, "out/never");
    CHECK(out_write(s, 1, d2, &ob, &d) == -1);
    CHECK(!exists("out/never"));
    /* an output folder that cannot be made */
    path(d2, sizeof d2, "out/run/Scope.csv/sub");
    before = mlen;
    OutOpts on = { .png = 0, .t0 = NAN, .t1 = NAN };
    CHECK(out_write(s, 1, d2, &on, &d) == -1);
    fflush(d.out);
    CHECK_HAS(msg + before, "Scope.csv: error: not a folder, so the output folder '");

    /* rep_report places positions */
    before = mlen;
    rep_report(&d, 0, "a.csv:3:7: not a number");
    rep_report(&d, 1, "b.hold:9: short");
    rep_report(&d, 0, "c.png: cannot write: No space left on device");
    fflush(d.out);
    CHECK_HAS(msg + before, "a.csv:3:7: error: not a number\n");
    CHECK_HAS(msg + before, "b.hold:9: warning: short\n");
    CHECK_HAS(msg + before, "c.png: error: cannot write: No space left on device\n");
    fclose(d.out);
    free(msg);
    trace_free(&s[0]);
    trace_free(&s[1]);
}

static void test_cmd_holds(void)
{
    ScopeRec s;
    make_scope(&s, "Scope", 12, 1);
    char dir[256], err[512];
    path(dir, sizeof dir, "cmd");
    CHECK(holds_save(dir, "Run 1", &s, 1, err, sizeof err) == 0);
    CHECK(holds_save(dir, "Run 2", &s, 1, err, sizeof err) == 0);
    char name[] = "/tmp/th_cmdXXXXXX", out[4096];
    int saved = capture_begin(name);
    int rc = cmd_holds(1, (char *[]){ dir });
    capture_end(saved, name, out, sizeof out);
    CHECK(rc == 0);
    CHECK_HAS(out, "Run 1   (created ");
    CHECK_HAS(out, ", 1 scope)\n    Scope");
    CHECK_HAS(out, "12 samples");
    char name2[] = "/tmp/th_cmdXXXXXX";
    saved = capture_begin(name2);
    rc = cmd_holds(3, (char *[]){ dir, "--drop", "Run 1" });
    capture_end(saved, name2, out, sizeof out);
    CHECK(rc == 0);
    CHECK_HAS(out, "removed held set 'Run 1'");
    CHECK(cmd_holds(4, (char *[]){ dir, "--drop", "Run 2", "--clear" }) == 2);
    CHECK(exists("cmd/holds/Run 2.hold"));
    CHECK(cmd_holds(3, (char *[]){ dir, "--drop", "Run 9" }) == 1);
    CHECK(cmd_holds(0, (char *[]){ NULL }) == 2);
    CHECK(cmd_holds(2, (char *[]){ dir, "--bogus" }) == 2);
    char name3[] = "/tmp/th_cmdXXXXXX";
    saved = capture_begin(name3);
    rc = cmd_holds(2, (char *[]){ dir, "--clear" });
    capture_end(saved, name3, out, sizeof out);
    CHECK(rc == 0);
    CHECK_HAS(out, "removed 1 held set\n");
    trace_free(&s);
}

/* cmd_holds with stdout and stderr captured; its exit code. */
static int holds_run(int argc, char **argv, char *out, char *err, size_t n)
{
    char on[] = "/tmp/th_outXXXXXX", en[] = "/tmp/th_errXXXXXX";
    int so = capture_begin(on);
    fflush(stderr);
    int fe = mkstemp(en), se = dup(2);
    dup2(fe, 2);
    close(fe);
    int rc = cmd_holds(argc, argv);
    fflush(stderr);
    dup2(se, 2);
    close(se);
    capture_end(so, on, out, n);
    FILE *f = fopen(en, "r");
    size_t k = f ? fread(err, 1, n - 1, f) : 0;
    err[k] = 0;
    if (f)
        fclose(f);
    unlink(en);
    return rc;
}

/* Cut the last `lines` lines off a file. */
static void cut_lines(const char *rel, int lines)
{
    char p[256], text[1 << 15];
    path(p, sizeof p, rel);
    FILE *f = fopen(p, "r");
    size_t len = f ? fread(text, 1, sizeof text, f) : 0;
    if (f)
        fclose(f);
    long keep = (long)len - 1;
    for (int k = 0; k < lines && keep > 0; keep--)
        k += text[keep - 1] == '\n';
    CHECK(len > 0 && truncate(p, keep + 1) == 0);
}

/* `flange holds` lists only what it has read whole and checked (issue 9: a
 * truncated set and a duplicate were listed as healthy); -q is quiet. */
static void test_holds_checked(void)
{
    ScopeRec s[2];
    make_scope(&s[0], "Scope", 40, 1);
    make_scope(&s[1], "Drive/Currents", 25, 2);
    char dir[256], err[512], out[4096], msg[4096];
    path(dir, sizeof dir, "chk");
    CHECK(holds_save(dir, "Run 1", s, 2, err, sizeof err) == 0);
    CHECK(holds_save(dir, "Run 2", s, 2, err, sizeof err) == 0);
    CHECK(holds_save(dir, "Run 3", s, 1, err, sizeof err) == 0);
    CHECK(holds_run(1, (char *[]){ dir }, out, msg, sizeof out) == 0);
    CHECK(msg[0] == 0);
    /* cut short in the last data section: the head still says 25 rows */
    cut_lines("chk/holds/Run 2.hold", 3);
    /* an altered number */
    char p[256];
    path(p, sizeof p, "chk/holds/Run 3.hold");
    FILE *f = fopen(p, "r+");
    CHECK(f && fseek(f, -8, SEEK_END) == 0 && fputc('x', f) != EOF);
    if (f)
        fclose(f);
    /* a copy of Run 1 under another name */
    char cmd[600];
    snprintf(cmd, sizeof cmd, "cp '%s/holds/Run 1.hold' '%s/holds/Run 1 (copy).hold'", dir, dir);
    CHECK(system(cmd) == 0);
    int rc = holds_run(1, (char *[]){ dir }, out, msg, sizeof out);
    CHECK(rc == 1);
    CHECK_HAS(msg, "Run 2.hold:");
    CHECK_HAS(msg, "rows of data, 25 declared (a damaged file?)");
    CHECK_HAS(msg, "Run 3.hold:");
    CHECK_HAS(msg, "not a number");
    CHECK_HAS(msg, "--drop 'Run 3'` removes it");
    CHECK_HAS(msg, "Run 1 (copy).hold: warning: held set 'Run 1' is also in");
    CHECK_HAS(out, "Run 1   (created ");
    CHECK(strstr(out, "Run 2") == NULL && strstr(out, "Run 3") == NULL);
    CHECK(strstr(strstr(out, "Run 1") + 1, "Run 1   (") == NULL);     /* listed once */
    /* quiet: no warnings and no hints; the exit code still tells */
    rc = holds_run(2, (char *[]){ dir, "-q" }, out, msg, sizeof out);
    CHECK(rc == 1 && msg[0] == 0);
    CHECK_HAS(out, "Run 1   (created ");
    /* the same in a run's picture path: held sets loaded with -q print nothing */
    DiagList d = { .quiet_warn = 1 };
    char *mb = NULL;
    size_t ml = 0;
    d.out = open_memstream(&mb, &ml);
    HeldSet *h;
    int n;
    CHECK(holds_load(dir, HOLDS_DATA, NULL, &h, &n, &d) == 0);
    fflush(d.out);
    CHECK(n == 1 && d.n_warn == 3 && ml == 0);
    holds_free(h, n);
    fclose(d.out);
    free(mb);
    /* --drop removes every copy of the label, and a damaged file by its name */
    rc = holds_run(3, (char *[]){ dir, "--drop", "Run 1" }, out, msg, sizeof out);
    CHECK(rc == 0);
    CHECK(!exists("chk/holds/Run 1.hold") && !exists("chk/holds/Run 1 (copy).hold"));
    CHECK(holds_run(3, (char *[]){ dir, "--drop", "Run 3" }, out, msg, sizeof out) == 0);
    CHECK(!exists("chk/holds/Run 3.hold"));
    /* the head disagreeing with a section */
    CHECK(holds_save(dir, "Run 4", s, 2, err, sizeof err) == 0);
    path(p, sizeof p, "chk/holds/Run 4.hold");
    f = fopen(p, "r+");
    char text[8192];
    size_t len = f ? fread(text, 1, sizeof text - 1, f) : 0;
    text[len] = 0;
    char *c = strstr(text, "contains: 40: Scope");
    CHECK(c != NULL);
    if (f && c) {
        c[10] = '3';                                  /* "contains: 30: Scope" */
        rewind(f);
        fwrite(text, 1, len, f);
    }
    if (f)
        fclose(f);
    rc = holds_run(1, (char *[]){ dir }, out, msg, sizeof out);
    CHECK(rc == 1);
    CHECK_HAS(msg, "Run 4.hold:");
    CHECK_HAS(msg, "40 rows of data, 30 declared");
    /* a second unknown option style is a usage error */
    CHECK(holds_run(2, (char *[]){ dir, "-x" }, out, msg, sizeof out) == 2);
    trace_free(&s[0]);
    trace_free(&s[1]);
}

/* What is written of a recording: rows at multiples of a sample_time
 * (exact on a piecewise-linear recording, the value after a jump), and a
 * row budget that keeps every bucket's extremes. */
/* An empty scope `name` with traces a and b, one plot each. */
static void two_traces(ScopeRec *s, const char *name, const char *a, const char *b)
{
    memset(s, 0, sizeof *s);
    s->path = strdup(name);
    s->stem = strdup(name);
    s->n_cols = s->n_plots = 2;
    s->col = calloc(2, sizeof *s->col);
    s->col[0] = strdup(a);
    s->col[1] = strdup(b);
    s->plot = calloc(2, sizeof *s->plot);
    s->plot[0] = (ScopePlot){ strdup(a), 0, 1, NAN, NAN };
    s->plot[1] = (ScopePlot){ strdup(b), 1, 1, NAN, NAN };
}

static void test_reduce(void)
{
    ScopeRec s;
    two_traces(&s, "Scope", "a", "b");
    /* a = 3 t + 1 at uneven steps, jumping by 10 at t = 0.5; b = -t */
    double t = 0.003;
    while (t < 1.0) {
        double row[2] = { 3 * t + 1 + (t >= 0.5 ? 10 : 0), -t };
        if (t < 0.5 && t + 0.0137 >= 0.5) {
            double r0[2] = { 3 * 0.5 + 1, -0.5 }, r1[2] = { 3 * 0.5 + 11, -0.5 };
            trace_append(&s, t, row);
            trace_append(&s, 0.5, r0);
            trace_append(&s, 0.5, r1);
            t = 0.5 + 0.0071;
            continue;
        }
        trace_append(&s, t, row);
        t += t < 0.5 ? 0.0137 : 0.0071;
    }
    ScopeRec r;
    CHECK(trace_resample(&s, 0.1, &r) == 0);
    /* 0.1 .. 0.9 lie inside [0.003, ~0.998] */
    CHECK(r.n == 9);
    for (size_t i = 0; i < r.n; i++) {
        double ti = 0.1 * (double)(i + 1);
        CHECK_NEAR(r.t[i], ti, 1e-15);
        CHECK_NEAR(r.y[2 * i], 3 * ti + 1 + (ti >= 0.5 ? 10 : 0), 1e-12);
        CHECK_NEAR(r.y[2 * i + 1], -ti, 1e-12);
    }
    CHECK(r.n_plots == 2 && strcmp(r.col[1], "b") == 0 && strcmp(r.stem, "Scope") == 0);
    trace_free(&r);
    /* 10^5 rows of noise with spikes: at most 1000 kept, the spikes among them */
    ScopeRec big;
    two_traces(&big, "Big", "x", "y");
    unsigned long long q = 7;
    size_t n = 100000, spike[3] = { 10007, 45678, 99001 };
    for (size_t i = 0; i < n; i++) {
        q = q * 6364136223846793005ull + 1442695040888963407ull;
        double v = (double)(q >> 11) * 0x1p-53, row[2] = { v, -v };
        for (int k = 0; k < 3; k++)
            if (i == spike[k])
                row[0] = 5 + k, row[1] = -7 - k;
        trace_append(&big, 1e-5 * (double)i, row);
    }
    CHECK(trace_min_rows(&big) == 6);
    CHECK(trace_decimate(&big, 1000, &r) == 0);
    CHECK(r.n <= 1000 && r.n >= 500);
    CHECK(r.t[0] == big.t[0] && r.t[r.n - 1] == big.t[n - 1]);
    int found = 0;
    for (size_t i = 0; i < r.n; i++)
        for (int k = 0; k < 3; k++)
            found += r.t[i] == big.t[spike[k]] && r.y[2 * i] == 5 + k && r.y[2 * i + 1] == -7 - k;
    CHECK(found == 3);
    /* every kept row is a recorded row, in order */
    int ordered = 1;
    for (size_t i = 1; i < r.n; i++)
        ordered &= r.t[i] > r.t[i - 1];
    CHECK(ordered);
    trace_free(&r);
    /* under budget: untouched */
    CHECK(trace_decimate(&s, 100000, &r) == 0);
    CHECK(r.n == s.n && memcmp(r.y, s.y, s.n * 2 * sizeof *s.y) == 0);
    trace_free(&r);
    /* out_write with a budget: the CSV within it */
    char dir[256], p[300];
    path(dir, sizeof dir, "reduced");
    DiagList d = { .quiet_warn = 1 };
    OutOpts o = { .png = 0, .t0 = NAN, .t1 = NAN, .max_rows = 300, .quiet = 1 };
    CHECK(out_write(&big, 1, dir, &o, &d) == 0);
    snprintf(p, sizeof p, "%s/Big.csv", dir);
    ScopeRec back;
    char err[512];
    CHECK(trace_read_csv(p, &back, err, sizeof err) == 0);
    CHECK(back.n <= 300 && back.n > 100);
    trace_free(&back);
    /* two scopes on one file: "A/B" and a scope named "A.B" */
    ScopeRec two[2];
    make_scope(&two[0], "A/B", 3, 1);
    make_scope(&two[1], "A.B", 3, 1);
    char *mb = NULL;
    size_t ml = 0;
    DiagList d2 = { open_memstream(&mb, &ml), 0, 0, 0 };
    CHECK(out_check(two, 2, dir, &o, &d2) == -1);
    fflush(d2.out);
    CHECK_HAS(mb, "scopes 'A.B' and 'A/B' would both be written as A.B.csv");
    fclose(d2.out);
    free(mb);
    trace_free(&two[0]);
    trace_free(&two[1]);
    OutOpts o2 = { .png = 0, .t0 = NAN, .t1 = NAN, .max_rows = 5, .quiet = 1 };
    d.out = fopen("/dev/null", "w");
    CHECK(out_write(&big, 1, dir, &o2, &d) == -1);       /* 6 needed for two traces */
    fclose(d.out);
    trace_free(&s);
    trace_free(&big);
}

int main(void)
{
    snprintf(tmp, sizeof tmp, "/tmp/test_holds_XXXXXX");
    if (!mkdtemp(tmp))
        return 1;
    test_csv_roundtrip();
    test_plot_of();
    test_csv_errors();
    test_atomic();
    test_holds();
    test_out_write();
    test_cmd_holds();
    test_holds_checked();
    test_reduce();
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", tmp);
    return MT_DONE();
}
