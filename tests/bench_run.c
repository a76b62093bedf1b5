/* bench_run: median wall time of whole processes, for `make bench`.
 *   bench_run N CMD ARGS...   runs CMD N times (output discarded) and prints
 *   the median, minimum and maximum wall time and the median CPU time (user
 *   plus system) in milliseconds, then the median peak memory (resident) in KB.
 * Timing is done here, around posix_spawn and waitpid, so no shell or
 * `date` process is counted.
 * SPDX-License-Identifier: MIT */
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e3 * (double)ts.tv_sec + 1e-6 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: bench_run N CMD [ARGS...]\n");
        return 2;
    }
    int n = atoi(argv[1]);
    if (n < 1)
        n = 1;
    double *t = malloc((size_t)n * sizeof *t), *cpu = malloc((size_t)n * sizeof *cpu);
    double *rss = malloc((size_t)n * sizeof *rss);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    for (int i = 0; i < n; i++) {
        pid_t pid;
        double t0 = now_ms();
        if (posix_spawn(&pid, argv[2], &fa, NULL, argv + 2, environ) != 0) {
            perror(argv[2]);
            return 1;
        }
        int st;
        struct rusage ru;
        wait4(pid, &st, 0, &ru);
        t[i] = now_ms() - t0;
        cpu[i] = 1e3 * ((double)ru.ru_utime.tv_sec + (double)ru.ru_stime.tv_sec) +
                 1e-3 * ((double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_usec);
        rss[i] = (double)ru.ru_maxrss;
        if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
            fprintf(stderr, "bench_run: %s failed\n", argv[2]);
            return 1;
        }
    }
    qsort(t, (size_t)n, sizeof *t, cmp);
    qsort(cpu, (size_t)n, sizeof *cpu, cmp);
    qsort(rss, (size_t)n, sizeof *rss, cmp);
    printf("%.2f %.2f %.2f %.2f %.0f\n", t[n / 2], t[0], t[n - 1], cpu[n / 2], rss[n / 2]);
    free(t);
    free(cpu);
    free(rss);
    posix_spawn_file_actions_destroy(&fa);
    return 0;
}
