/* test_alloc_fail.c: failure injection.  The allocator (malloc, calloc,
 * realloc, strdup, strndup, posix_memalign, open_memstream) and the engine's
 * phases (net_compile, net_start, sim_run) are wrapped at link time
 * (-Wl,--wrap, see the Makefile), so this program can make the Nth
 * allocation fail, for every N, while a realistic model is read and
 * compiled: the tutorial's mechanical_domain_2 and a model with an inline
 * and a file subsystem.  Every failure in reading and compiling must end in
 * a clean error that says "out of memory" (or a run that still succeeds),
 * with no leak and no crash; under `make san` the sanitizers watch too.
 *
 * Failures inside the network compiler (net_compile, net_start) are run in
 * a child process and only counted: that code is not yet written for them.
 * `test_alloc_fail --sim` also fails every allocation of a short run of each
 * model the same way, and `-v` lists every failure that crashed, aborted,
 * leaked or said nothing, with the allocating frames (tests/alloc_fail_sites.sh
 * names them with addr2line and counts them per site).
 * Run from the repository root.
 * SPDX-License-Identifier: MIT */
#include "minitest.h"

#include <errno.h>
#include <execinfo.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "model.h"
#include "net.h"

/*---- the wrapped allocator ----*/

enum { PH_NONE, PH_READ, PH_COMPILE, PH_NET, PH_SIM, PH_SKIP, PH_N };
static const char *const ph_name[PH_N] = { "other", "read", "compile", "net", "sim", "skipped" };

enum { LIVE_CAP = 1 << 16, MAX_FRAMES = 8 };

static struct {
    int  armed;                 /* count (and maybe fail) allocations */
    long count, fail_at;        /* allocations so far; the one to fail (0: none) */
    int  phase;
    int  no_fail;               /* inside jansson's lexer buffer: see below */
    int  verbose;
    int  hit, hit_phase;        /* the failure happened, and where */
    void *frames[MAX_FRAMES];
    int  n_frames;
    unsigned char *rec;         /* recording: the phase of every allocation */
    long n_rec, cap_rec;
    /* allocations made while armed and not freed: pointers tagged with the
     * generation of the run, so that a new run starts empty at no cost */
    struct { void *p; unsigned gen; } live[LIVE_CAP];
    unsigned gen;
    long n_live, overflow;
    long skipped;               /* allocations of jansson's lexer buffer */
} fi;

static void *const TOMB = (void *)1;

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
void  __real_free(void *p);
int   __real_posix_memalign(void **p, size_t align, size_t n);
FILE *__real_open_memstream(char **buf, size_t *len);
int   __real_net_compile(Model *m, DiagList *d);
int   __real_net_start(Model *m, DiagList *d);
int   __real_sim_run(Model *m, const SimOpts *o);
int   __real_strbuffer_append_byte(void *buf, char c);

void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t n);
void  __wrap_free(void *p);
char *__wrap_strdup(const char *s);
char *__wrap_strndup(const char *s, size_t max);
int   __wrap_posix_memalign(void **p, size_t align, size_t n);
FILE *__wrap_open_memstream(char **buf, size_t *len);
int   __wrap_net_compile(Model *m, DiagList *d);
int   __wrap_net_start(Model *m, DiagList *d);
int   __wrap_sim_run(Model *m, const SimOpts *o);
int   __wrap_strbuffer_append_byte(void *buf, char c);

static size_t live_slot(const void *p)
{
    uintptr_t h = (uintptr_t)p;
    h ^= h >> 17;
    h *= 0x9E3779B97F4A7C15u;
    return (size_t)(h >> 40) & (LIVE_CAP - 1);
}

static void live_add(void *p)
{
    if (!p || !fi.armed)
        return;
    if (fi.n_live >= LIVE_CAP / 2) {
        fi.overflow++;
        return;
    }
    size_t k = live_slot(p);
    while (fi.live[k].gen == fi.gen && fi.live[k].p != TOMB)
        k = (k + 1) & (LIVE_CAP - 1);
    fi.live[k].p = p;
    fi.live[k].gen = fi.gen;
    fi.n_live++;
}

static void live_remove(void *p)
{
    if (!p)
        return;
    for (size_t k = live_slot(p); fi.live[k].gen == fi.gen; k = (k + 1) & (LIVE_CAP - 1))
        if (fi.live[k].p == p) {
            fi.live[k].p = TOMB;
            fi.n_live--;
            return;
        }
}

/* Count one allocation; 1 if it is the one to fail. */
static int fail_now(void)
{
    if (fi.armed && fi.no_fail)
        fi.skipped++;
    if (!fi.armed || fi.no_fail)
        return 0;
    fi.count++;
    if (fi.rec) {
        if (fi.n_rec == fi.cap_rec) {
            fi.cap_rec = fi.cap_rec ? 2 * fi.cap_rec : 4096;
            fi.rec = __real_realloc(fi.rec, (size_t)fi.cap_rec);
        }
        fi.rec[fi.n_rec++] = (unsigned char)fi.phase;
    }
    if (fi.count != fi.fail_at)
        return 0;
    fi.hit = 1;
    fi.hit_phase = fi.phase;
    fi.n_frames = backtrace(fi.frames, MAX_FRAMES);
    if (fi.verbose) {           /* now: the process may not live to tell */
        fprintf(stderr, "failing allocation %ld (%s), frames:", fi.count, ph_name[fi.phase]);
        for (int k = 1; k < fi.n_frames; k++)
            fprintf(stderr, " %p", fi.frames[k]);
        fprintf(stderr, "\n");
    }
    errno = ENOMEM;
    return 1;
}

void *__wrap_malloc(size_t n)
{
    if (fail_now())
        return NULL;
    void *p = __real_malloc(n);
    live_add(p);
    return p;
}

void *__wrap_calloc(size_t n, size_t size)
{
    if (fail_now())
        return NULL;
    void *p = __real_calloc(n, size);
    live_add(p);
    return p;
}

void *__wrap_realloc(void *p, size_t n)
{
    if (fail_now())
        return NULL;
    void *q = __real_realloc(p, n);
    if (q) {
        live_remove(p);
        live_add(q);
    }
    return q;
}

void __wrap_free(void *p)
{
    live_remove(p);
    __real_free(p);
}

char *__wrap_strdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *p = __wrap_malloc(n);
    return p ? memcpy(p, s, n) : NULL;
}

char *__wrap_strndup(const char *s, size_t max)
{
    size_t n = strnlen(s, max);
    char *p = __wrap_malloc(n + 1);
    if (p) {
        memcpy(p, s, n);
        p[n] = 0;
    }
    return p;
}

int __wrap_posix_memalign(void **p, size_t align, size_t n)
{
    if (fail_now())
        return ENOMEM;
    int e = __real_posix_memalign(p, align, n);
    if (e == 0)
        live_add(*p);
    return e;
}

/* The stream's buffer is glibc's; only its creation can fail here. */
FILE *__wrap_open_memstream(char **buf, size_t *len)
{
    return fail_now() ? NULL : __real_open_memstream(buf, len);
}

static int in_phase(int ph, int rc_phase_call(void *, void *), void *a, void *b)
{
    int save = fi.phase;
    fi.phase = ph;
    int rc = rc_phase_call(a, b);
    fi.phase = save;
    return rc;
}

static int call_net_compile(void *m, void *d) { return __real_net_compile(m, d); }
static int call_net_start(void *m, void *d) { return __real_net_start(m, d); }
static int call_sim_run(void *m, void *o) { return __real_sim_run(m, o); }

/* jansson's lexer (load.c: lex_save) ignores a failure to grow the buffer
 * of the token it reads, and then reads the token past its end (an
 * assertion, or worse).  Those allocations are not failed; they are
 * counted apart.  jansson is a Debian package, not ours to fix. */
int __wrap_strbuffer_append_byte(void *buf, char c)
{
    int save = fi.no_fail;
    fi.no_fail = 1;
    int rc = __real_strbuffer_append_byte(buf, c);
    fi.no_fail = save;
    return rc;
}

int __wrap_net_compile(Model *m, DiagList *d) { return in_phase(PH_NET, call_net_compile, m, d); }
int __wrap_net_start(Model *m, DiagList *d) { return in_phase(PH_NET, call_net_start, m, d); }
int __wrap_sim_run(Model *m, const SimOpts *o) { return in_phase(PH_SIM, call_sim_run, m, (void *)o); }

/*---- one run of a model ----*/

typedef struct Result {
    int  rc;                    /* 0: read, compiled (and run) */
    int  n_err, said_oom, internal;
    long leaks;
    int  hit, hit_phase, n_frames;
    void *frames[MAX_FRAMES];
} Result;

/* Read, compile and (sim) run path with allocation fail_at failing (0:
 * none); everything it allocated must be freed at the end. */
static void run_model(const char *path, int sim, long fail_at, Result *r)
{
    char *buf = NULL;
    size_t len = 0;
    DiagList d = { open_memstream(&buf, &len), 0, 0, 1 };
    fi.gen++;
    fi.n_live = fi.overflow = fi.skipped = 0;
    fi.count = 0;
    fi.fail_at = fail_at;
    fi.hit = 0;
    fi.armed = 1;
    fi.phase = PH_READ;
    Diagram *g = dgm_read(path, &d);
    fi.phase = PH_COMPILE;
    Model *m = g ? model_compile(g, NULL, 0, &d) : NULL;
    int rc = m ? 0 : -1;
    if (m && sim) {
        SimOpts so = { .stop = 0.05, .progress = 0 };
        rc = sim_run(m, &so);
    }
    fi.phase = PH_NONE;
    model_free(m);
    fi.armed = 0;
    fclose(d.out);
    *r = (Result){ rc, d.n_err, buf && strstr(buf, "out of memory") != NULL,
                   buf && strstr(buf, "internal error") != NULL, fi.n_live + fi.overflow,
                   fi.hit, fi.hit_phase, fi.n_frames, { 0 } };
    memcpy(r->frames, fi.frames, sizeof r->frames);
    free(buf);
}

/* The same in a child process, which may crash: 0 and *r, or the signal
 * (or 1000 + the exit code of a child that died otherwise, e.g. a
 * sanitizer's report). */
static int run_child(const char *path, int sim, long fail_at, Result *r, int verbose)
{
    int fd[2];
    if (pipe(fd) != 0)
        return -1;
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        struct rlimit no_core = { 0, 0 };
        setrlimit(RLIMIT_CORE, &no_core);     /* an abort is expected here: no core file */
        close(fd[0]);
        if (!verbose && freopen("/dev/null", "w", stderr) == NULL)
            _exit(3);
        Result res;
        run_model(path, sim, fail_at, &res);
        ssize_t w = write(fd[1], &res, sizeof res);
        _exit(w == (ssize_t)sizeof res ? 0 : 2);
    }
    close(fd[1]);
    ssize_t got = pid > 0 ? read(fd[0], r, sizeof *r) : -1;
    close(fd[0]);
    int st = 0;
    if (pid < 0 || waitpid(pid, &st, 0) != pid)
        return -1;
    if (WIFSIGNALED(st))
        return WTERMSIG(st);
    if (WEXITSTATUS(st) != 0 || got != (ssize_t)sizeof *r)
        return 1000 + WEXITSTATUS(st);
    return 0;
}

static void print_frames(const char *what, long n, const Result *r)
{
    fprintf(stderr, "  allocation %ld (%s): %s; frames:", n, ph_name[r->hit_phase], what);
    for (int k = 1; k < r->n_frames; k++)
        fprintf(stderr, " %p", r->frames[k]);
    fprintf(stderr, "\n");
}

/* Is the outcome clean: a run that still worked, or an error that says
 * out of memory; nothing left allocated. */
static int clean(const Result *r)
{
    return !r->internal && r->leaks == 0 && (r->rc == 0 ? r->n_err == 0 : r->said_oom);
}

/*---- every N ----*/

typedef struct Tally { long injected, clean, crashed, leaked, silent; } Tally;

static void sweep(const char *path, int sim, int verbose)
{
    Result r;
    run_model(path, sim, 0, &r);            /* warm-up: caches filled once */
    CHECK(r.rc == 0 && r.n_err == 0);
    fi.n_rec = 0;
    fi.cap_rec = 4096;
    fi.rec = __real_malloc((size_t)fi.cap_rec);
    run_model(path, sim, 0, &r);            /* the allocations, and their phases */
    unsigned char *rec = fi.rec;
    long total = fi.n_rec, skipped = fi.skipped;
    fi.rec = NULL;
    CHECK(r.rc == 0 && r.n_err == 0);
    CHECK(r.leaks == 0);
    Tally t[PH_N] = { { 0 } };
    long n_bad = 0;
    for (long n = 1; n <= total; n++) {
        int ph = rec[n - 1], asserted = ph == PH_READ || ph == PH_COMPILE;
        int sig = 0;
        if (asserted)
            run_model(path, sim, n, &r);
        else
            sig = run_child(path, sim, n, &r, verbose);
        Tally *tp = &t[ph];
        tp->injected++;
        const char *bad = sig > 0 && sig < 1000 ? strsignal(sig) : sig ? "died (a sanitizer?)"
                        : !r.hit ? "not reached" : r.internal ? "an internal error"
                        : r.leaks ? "leaked" : r.rc && !r.said_oom ? "no out-of-memory message" : NULL;
        if (sig)
            tp->crashed++;
        else if (r.leaks)
            tp->leaked++;
        else if (r.rc && !r.said_oom)
            tp->silent++;
        else if (!bad)
            tp->clean++;
        if (asserted) {
            CHECK(r.hit);
            CHECK(clean(&r));
            if (bad && n_bad++ < 20) {
                fprintf(stderr, "%s: ", path);
                print_frames(bad, n, &r);
            }
        } else if (bad && verbose) {
            fprintf(stderr, "%s: allocation %ld (%s): %s\n", path, n, ph_name[ph], bad);
        }
    }
    free(rec);
    printf("%s%s: %ld allocations failed one at a time (%ld more in jansson's lexer "
           "buffer are not: it ignores their failure)\n", path, sim ? " (with a run)" : "", total,
           skipped);
    for (int ph = 1; ph < PH_N; ph++)
        if (t[ph].injected)
            printf("  %-8s %6ld: %ld clean, %ld crashed or aborted, %ld leaked, %ld without "
                   "a message%s\n", ph_name[ph], t[ph].injected, t[ph].clean, t[ph].crashed,
                   t[ph].leaked, t[ph].silent,
                   ph == PH_READ || ph == PH_COMPILE ? "" : " (counted, not asserted)");
}

int main(int argc, char **argv)
{
    int sim = 0, verbose = 0;
    for (int k = 1; k < argc; k++) {
        sim |= strcmp(argv[k], "--sim") == 0;
        verbose |= strcmp(argv[k], "-v") == 0;
    }
    fi.verbose = verbose;
    void *warm[1];
    backtrace(warm, 1);                     /* loads the unwinder before any failure */
    sweep("models/mechanical_domain_2.json", sim, verbose);
    sweep("models/examples/driveline_subsystem.json", sim, verbose);
    return MT_DONE();
}
