/* report.c: messages and whole-file reads shared by the output modules
 * (report.h).
 * SPDX-License-Identifier: MIT */
#include "report.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

void rep_seterr(char *err, size_t n, const char *fmt, ...)
{
    if (!err || !n)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
}

void rep_report(DiagList *d, int warn, const char *msg)
{
    void (*put)(DiagList *, const char *, int, int, const char *, ...) =
        warn ? diag_warn : diag_err;
    const char *sep = strstr(msg, ": ");
    if (!sep) {
        put(d, NULL, 0, 0, "%s", msg);
        return;
    }
    /* "FILE:LINE:COL" or "FILE:LINE" or "FILE" before the first ": " */
    size_t end = (size_t)(sep - msg);
    int nums[2] = { 0, 0 }, got = 0;
    for (int k = 0; k < 2; k++) {
        size_t j = end;
        while (j > 0 && msg[j - 1] >= '0' && msg[j - 1] <= '9')
            j--;
        if (j == end || j == 0 || msg[j - 1] != ':')
            break;
        nums[k] = atoi(msg + j);
        got++;
        end = j - 1;
    }
    char *file = strndup(msg, end);
    int line = got == 2 ? nums[1] : got == 1 ? nums[0] : 0;
    int col = got == 2 ? nums[0] : 0;
    put(d, file ? file : "?", line, col, "%s", sep + 2);
    free(file);
}

int rep_open_regular(const char *path, char *err, size_t errlen)
{
    /* O_NONBLOCK: opening a FIFO for reading would wait for a writer */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        rep_seterr(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(fd, &st) != 0) {
        rep_seterr(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        close(fd);
        return -1;
    }
    if (!S_ISREG(st.st_mode)) {
        const char *what = S_ISDIR(st.st_mode) ? "a directory" : S_ISFIFO(st.st_mode) ? "a FIFO"
                         : S_ISSOCK(st.st_mode) ? "a socket" : "a device";
        rep_seterr(err, errlen, "%s: not a regular file (%s)", path, what);
        close(fd);
        return -1;
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl != -1)
        fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    return fd;
}

char *rep_read_file(const char *path, size_t *len, char *err, size_t errlen)
{
    *len = 0;
    int fd = rep_open_regular(path, err, errlen);
    if (fd < 0)
        return NULL;
    char *buf = NULL;
    size_t cap = 0, n = 0;
    for (;;) {
        if (n + 65536 + 1 > cap) {
            size_t nc = cap ? 2 * cap : 1 << 16;
            char *b2 = realloc(buf, nc);
            if (!b2) {
                free(buf);
                close(fd);
                rep_seterr(err, errlen, "%s: out of memory", path);
                return NULL;
            }
            buf = b2;
            cap = nc;
        }
        ssize_t got = read(fd, buf + n, cap - n - 1);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0) {
            rep_seterr(err, errlen, "%s: read error: %s", path, strerror(errno));
            free(buf);
            close(fd);
            return NULL;
        }
        if (got == 0)
            break;
        n += (size_t)got;
    }
    close(fd);
    buf[n] = 0;
    *len = n;
    return buf;
}
