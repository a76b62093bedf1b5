/* sweep_mpi.c: the messages of a sweep over MPI, for build/flange-mpi
 * (`make mpi` compiles this file with mpicc and FLANGE_MPI).  Without
 * FLANGE_MPI -- build/flange -- there is no MPI and a sweep runs on local
 * worker processes only.
 * Waiting ranks poll with short sleeps instead of blocking in MPI_Recv:
 * Open MPI's blocking receive spins, and a coordinator or an idle worker
 * spinning on a core that another rank computes on would halve it.
 * SPDX-License-Identifier: MIT */
#include "sweep.h"

#ifdef FLANGE_MPI

#include <mpi.h>
#include <stdlib.h>
#include <time.h>

enum { TAG = 7001 };

static int started;

void sw_mpi_stop(void)
{
    if (started)
        MPI_Finalize();
    started = 0;
}

int sw_mpi_start(int *rank, int *size)
{
    int inited = 0;
    MPI_Initialized(&inited);
    if (!inited && MPI_Init(NULL, NULL) != MPI_SUCCESS)
        return 0;
    started = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, size);
    if (*size == 1)
        sw_mpi_stop();          /* alone: local workers, forked without MPI state */
    return *size > 1;
}

int sw_mpi_max(int v)
{
    int r = v;
    MPI_Allreduce(&v, &r, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return r;
}

int sw_mpi_send(int to, const char *buf, size_t len)
{
    return MPI_Send(buf, (int)len, MPI_BYTE, to, TAG, MPI_COMM_WORLD) == MPI_SUCCESS ? 0 : -1;
}

int sw_mpi_probe(void)
{
    int flag = 0;
    MPI_Iprobe(MPI_ANY_SOURCE, TAG, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
    return flag;
}

int sw_mpi_recv(int *from, char **buf, size_t *len)
{
    /* back off from 20 us to 1 ms while nothing comes */
    long nap = 20000;
    while (!sw_mpi_probe()) {
        struct timespec ts = { 0, nap };
        nanosleep(&ts, NULL);
        if (nap < 1000000)
            nap *= 2;
    }
    MPI_Status st;
    int n;
    MPI_Probe(MPI_ANY_SOURCE, TAG, MPI_COMM_WORLD, &st);
    MPI_Get_count(&st, MPI_BYTE, &n);
    *buf = malloc((size_t)n + 1);
    if (!*buf)
        return -1;
    if (MPI_Recv(*buf, n, MPI_BYTE, st.MPI_SOURCE, TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE) !=
        MPI_SUCCESS) {
        free(*buf);
        return -1;
    }
    *from = st.MPI_SOURCE;
    *len = (size_t)n;
    return 0;
}

#else

int sw_mpi_start(int *rank, int *size)
{
    *rank = 0;
    *size = 1;
    return 0;
}

void sw_mpi_stop(void) {}
int  sw_mpi_send(int to, const char *buf, size_t len) { return -1; }
int  sw_mpi_probe(void) { return 0; }
int  sw_mpi_max(int v) { return v; }
int  sw_mpi_recv(int *from, char **buf, size_t *len) { return -1; }

#endif
