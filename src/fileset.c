/* fileset.c: a run's files written as a set (fileset.h).
 * SPDX-License-Identifier: MIT */
#include "fileset.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "report.h"

struct FsFile {
    char *dest, *tmp, *old;    /* old: where the replaced file is kept */
    int   kept;                /* 0 no earlier file, 1 linked to old, 2 moved to old */
};

/*---- Names ----*/

void fs_tmp_name(char *buf, size_t n, const char *dir, const char *kind)
{
    static unsigned long seq;
    snprintf(buf, n, "%s%s.flange-%ld-%lu.%s", *dir ? dir : "", *dir ? "/" : "", (long)getpid(),
             seq++, kind);
}

/* The pid of a temporary's name (ours: ".flange-PID-N.tmp" or ".old"; the
 * format before: ".NAME.tmpPID.NSEC.K"), or 0 when it is not one. */
static long tmp_pid(const char *name)
{
    long pid;
    unsigned long seq;
    char kind[8];
    int used = 0;
    if (sscanf(name, ".flange-%ld-%lu.%3[a-z]%n", &pid, &seq, kind, &used) == 3 &&
        !name[used] && (strcmp(kind, "tmp") == 0 || strcmp(kind, "old") == 0))
        return pid;
    const char *p = name[0] == '.' ? strstr(name, ".tmp") : NULL;
    for (; p; p = strstr(p + 1, ".tmp")) {
        long ns;
        int k;
        used = 0;
        if (sscanf(p, ".tmp%ld.%ld.%d%n", &pid, &ns, &k, &used) == 3 && !p[used])
            return pid;
    }
    return 0;
}

int fs_sweep(const char *dir)
{
    DIR *dp = opendir(*dir ? dir : ".");
    if (!dp)
        return 0;
    int n = 0;
    struct dirent *de;
    while ((de = readdir(dp)) != NULL) {
        long pid = tmp_pid(de->d_name);
        if (pid <= 0 || pid == (long)getpid() || kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue;                        /* not one, or its process lives */
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", *dir ? dir : ".", de->d_name);
        n += unlink(path) == 0;
    }
    closedir(dp);
    return n;
}

int fs_mkdirs(const char *dir)
{
    if (!*dir)
        return 0;
    struct stat st;
    if (stat(dir, &st) == 0)
        return S_ISDIR(st.st_mode) ? 0 : (errno = ENOTDIR, -1);
    char *p = strdup(dir);
    if (!p)
        return -1;
    int rc = 0;
    for (char *q = p + 1;; q++) {
        if (*q == '/' || *q == 0) {
            char c = *q;
            *q = 0;
            if (mkdir(p, 0777) != 0 && errno != EEXIST) {
                rc = -1;
                break;
            }
            *q = c;
            if (!c)
                break;
        }
    }
    free(p);
    if (rc == 0 && (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)))
        return errno = ENOTDIR, -1;
    return rc;
}

/*---- Temporaries the signal handler removes ----*/

static char **g_path;              /* registered temporaries */
static volatile sig_atomic_t g_n;
static int g_cap, g_sets;          /* open sets with handlers installed */
static struct sigaction g_old[3];
static const int g_sig[3] = { SIGINT, SIGTERM, SIGHUP };

static void on_signal(int sig)
{
    for (sig_atomic_t k = 0; k < g_n; k++)
        if (g_path[k])
            unlink(g_path[k]);
    /* SA_RESETHAND restored the default; the signal, blocked while we run,
     * ends the process when we return */
    raise(sig);
}

static void block(sigset_t *old, int on)
{
    if (on) {
        sigset_t s;
        sigemptyset(&s);
        for (int k = 0; k < 3; k++)
            sigaddset(&s, g_sig[k]);
        sigprocmask(SIG_BLOCK, &s, old);
    } else {
        sigprocmask(SIG_SETMASK, old, NULL);
    }
}

static int reg_add(char *path)
{
    sigset_t old;
    block(&old, 1);
    int rc = 0;
    if (g_n == g_cap) {
        int cap = g_cap ? 2 * g_cap : 16;
        char **p2 = realloc(g_path, (size_t)cap * sizeof *p2);
        if (p2) {
            g_path = p2;
            g_cap = cap;
        } else {
            rc = -1;
        }
    }
    if (rc == 0)
        g_path[g_n++] = path;
    block(&old, 0);
    return rc;
}

static void reg_drop(const char *path)
{
    sigset_t old;
    block(&old, 1);
    for (sig_atomic_t k = 0; k < g_n; k++)
        if (g_path[k] == path) {
            g_path[k] = g_path[g_n - 1];
            g_n--;
            break;
        }
    block(&old, 0);
}

static void handlers(int on)
{
    if (on && g_sets++ == 0) {
        for (int k = 0; k < 3; k++) {
            struct sigaction sa;
            memset(&sa, 0, sizeof sa);
            sa.sa_handler = on_signal;
            sa.sa_flags = SA_RESETHAND;
            sigemptyset(&sa.sa_mask);
            sigaction(g_sig[k], NULL, &g_old[k]);
            if (g_old[k].sa_handler != SIG_IGN)      /* nohup and the like stay */
                sigaction(g_sig[k], &sa, NULL);
        }
    } else if (!on && --g_sets == 0) {
        for (int k = 0; k < 3; k++)
            if (g_old[k].sa_handler != SIG_IGN)
                sigaction(g_sig[k], &g_old[k], NULL);
    }
}

/*---- Locking ----*/

int fs_lock_dir(const char *dir, int quiet, char *err, size_t errlen)
{
    int fd = open(*dir ? dir : ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) {
        rep_seterr(err, errlen, "%s: cannot open the output folder: %s", dir, strerror(errno));
        return -1;
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (errno != EWOULDBLOCK) {
            rep_seterr(err, errlen, "%s: cannot lock the output folder: %s", dir,
                       strerror(errno));
            close(fd);
            return -1;
        }
        if (!quiet)
            fprintf(stderr, "flange: %s: locked by another run writing there; waiting for it\n", dir);
        while (flock(fd, LOCK_EX) != 0) {
            if (errno != EINTR) {
                rep_seterr(err, errlen, "%s: cannot lock the output folder: %s", dir,
                           strerror(errno));
                close(fd);
                return -1;
            }
        }
    }
    return fd;
}

/*---- The set ----*/

int fs_begin(FileSet *fs, const char *dir, int quiet, char *err, size_t errlen)
{
    memset(fs, 0, sizeof *fs);
    fs->lock_fd = -1;
    if (fs_mkdirs(dir) != 0) {
        rep_seterr(err, errlen, "%s: cannot create the output folder: %s", dir, strerror(errno));
        return -1;
    }
    fs->dir = strdup(dir);
    if (!fs->dir) {
        rep_seterr(err, errlen, "%s: out of memory", dir);
        return -1;
    }
    fs->lock_fd = fs_lock_dir(dir, quiet, err, errlen);
    if (fs->lock_fd < 0) {
        free(fs->dir);
        fs->dir = NULL;
        return -1;
    }
    char holds[4096];
    snprintf(holds, sizeof holds, "%s/holds", dir);
    fs_sweep(dir);
    fs_sweep(holds);
    handlers(1);
    return 0;
}

const char *fs_add(FileSet *fs, const char *dest, char *err, size_t errlen)
{
    if (fs->n == fs->cap) {
        int cap = fs->cap ? 2 * fs->cap : 16;
        FsFile *f2 = realloc(fs->f, (size_t)cap * sizeof *f2);
        if (!f2) {
            rep_seterr(err, errlen, "%s: out of memory", dest);
            return NULL;
        }
        fs->f = f2;
        fs->cap = cap;
    }
    const char *slash = strrchr(dest, '/');
    char *folder = slash ? strndup(dest, (size_t)(slash - dest)) : strdup("");
    size_t n = strlen(dest) + 64;
    FsFile *f = &fs->f[fs->n];
    memset(f, 0, sizeof *f);
    f->dest = strdup(dest);
    f->tmp = malloc(n);
    f->old = malloc(n);
    if (!folder || !f->dest || !f->tmp || !f->old) {
        rep_seterr(err, errlen, "%s: out of memory", dest);
        goto fail;
    }
    if (fs_mkdirs(folder) != 0) {
        rep_seterr(err, errlen, "%s: cannot create directory '%s': %s", dest, folder,
                   strerror(errno));
        goto fail;
    }
    fs_tmp_name(f->tmp, n, folder, "tmp");
    fs_tmp_name(f->old, n, folder, "old");
    if (reg_add(f->tmp) != 0) {
        rep_seterr(err, errlen, "%s: out of memory", dest);
        goto fail;
    }
    /* the kernel applies the umask to 0666, which mkstemp's 0600 would not */
    int fd = open(f->tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        rep_seterr(err, errlen, "%s: cannot create a temporary file: %s", dest, strerror(errno));
        reg_drop(f->tmp);
        goto fail;
    }
    close(fd);
    free(folder);
    fs->n++;
    return f->tmp;
fail:
    free(folder);
    free(f->dest);
    free(f->tmp);
    free(f->old);
    return NULL;
}

FILE *fs_open(FileSet *fs, const char *dest, char *err, size_t errlen)
{
    const char *tmp = fs_add(fs, dest, err, errlen);
    if (!tmp)
        return NULL;
    FILE *f = fopen(tmp, "w");
    if (!f)
        rep_seterr(err, errlen, "%s: cannot write: %s", dest, strerror(errno));
    return f;
}

int fs_close(FILE *f, const char *dest, char *err, size_t errlen)
{
    int bad = fflush(f) != 0 || ferror(f);
    int e = errno;
    if (fclose(f) != 0 && !bad) {
        bad = 1;
        e = errno;
    }
    if (bad)
        rep_seterr(err, errlen, "%s: cannot write: %s", dest, strerror(e ? e : EIO));
    return bad ? -1 : 0;
}

static void fs_end(FileSet *fs)
{
    for (int k = 0; k < fs->n; k++) {
        reg_drop(fs->f[k].tmp);
        free(fs->f[k].dest);
        free(fs->f[k].tmp);
        free(fs->f[k].old);
    }
    free(fs->f);
    if (fs->lock_fd >= 0) {
        handlers(0);
        close(fs->lock_fd);                  /* lets go of the lock */
    }
    free(fs->dir);
    memset(fs, 0, sizeof *fs);
    fs->lock_fd = -1;
}

void fs_abort(FileSet *fs)
{
    for (int k = 0; k < fs->n; k++)
        unlink(fs->f[k].tmp);
    fs_end(fs);
}

int fs_commit(FileSet *fs, char *err, size_t errlen)
{
    sigset_t old;
    block(&old, 1);                          /* a signal waits until the set is in place */
    int rc = 0, k;
    /* keep each file to be replaced: a second name for it (or, where the
     * file system has no hard links, the file moved aside) */
    for (k = 0; k < fs->n && rc == 0; k++) {
        FsFile *f = &fs->f[k];
        struct stat st;
        if (lstat(f->dest, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode)) {
            rep_seterr(err, errlen, "%s: is a directory; it is not replaced", f->dest);
            rc = -1;
        } else if (link(f->dest, f->old) == 0) {
            f->kept = 1;
        } else if (rename(f->dest, f->old) == 0) {
            f->kept = 2;
        } else {
            rep_seterr(err, errlen, "%s: cannot keep the earlier file: %s", f->dest,
                       strerror(errno));
            rc = -1;
        }
    }
    int placed = 0;
    for (; rc == 0 && placed < fs->n; placed++)
        if (rename(fs->f[placed].tmp, fs->f[placed].dest) != 0) {
            rep_seterr(err, errlen, "%s: cannot replace: %s", fs->f[placed].dest,
                       strerror(errno));
            rc = -1;
            break;
        }
    for (k = 0; k < fs->n; k++) {
        FsFile *f = &fs->f[k];
        if (rc != 0) {
            /* back as it was: the earlier file in its place, no new one
             * (renaming a second name of a file over the first does nothing) */
            if (f->kept == 2 || (f->kept == 1 && k < placed))
                rename(f->old, f->dest);
            else if (f->kept == 1)
                unlink(f->old);
            else if (k < placed)
                unlink(f->dest);
            unlink(f->tmp);
        } else if (f->kept) {
            unlink(f->old);
        }
    }
    block(&old, 0);
    fs_end(fs);
    return rc;
}
