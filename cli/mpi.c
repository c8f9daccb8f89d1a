/* The penumbra command's MPI group (cli/group.h), compiled only when CMake
 * finds MPI. A render's collectives are the library's pn_comm allgatherv,
 * here MPI_Allgatherv over MPI_COMM_WORLD. */
#define _POSIX_C_SOURCE 200809L
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/resource.h>

#include <mpi.h>

#include "group.h"

static int g_rank = 0, g_size = 1, g_local = 1, g_joined = 0;
/* this rank's collectives (printed with PENUMBRA_MPI_STATS=1) */
static unsigned long long g_calls = 0;
static double g_sent = 0.0, g_received = 0.0, g_seconds = 0.0;

/* Whether an MPI launcher started this process: OpenMPI's mpirun, a PMIx
 * launcher (OpenMPI, srun --mpi=pmix) or a PMI one (MPICH's hydra, srun
 * --mpi=pmi2). A process started alone does not initialise MPI at all, so
 * that the command behaves as a build without MPI. */
static int launched(void)
{
    return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMIX_RANK") || getenv("PMI_RANK") || getenv("PMI_SIZE");
}

int group_init(int *argc, char ***argv)
{
    if (!launched()) return 0;
    if (MPI_Init(argc, argv) != MPI_SUCCESS) {
        fprintf(stderr, "penumbra: MPI_Init failed\n");
        return 1;
    }
    g_joined = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_size);
    MPI_Comm local;
    if (MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local) == MPI_SUCCESS) {
        MPI_Comm_size(local, &g_local);
        MPI_Comm_free(&local);
    }
    return 0;
}

int group_rank(void) { return g_rank; }
int group_size(void) { return g_size; }
int group_local_size(void) { return g_local; }

/* pn_comm's allgatherv: MPI counts and displacements are ints, so a
 * collective of 2 GiB or more fails (the render then fails). */
static int mpi_allgatherv(void *user, const void *send, size_t bytes, void *recv, const size_t *counts)
{
    (void)user;
    int *c = malloc(sizeof(int) * (size_t)g_size), *d = malloc(sizeof(int) * (size_t)g_size);
    int ok = c && d;
    size_t at = 0;
    for (int r = 0; ok && r < g_size; ++r) {
        if (counts[r] > (size_t)INT_MAX || at > (size_t)INT_MAX - counts[r]) ok = 0;
        else {
            c[r] = (int)counts[r];
            d[r] = (int)at;
            at += counts[r];
        }
    }
    double t0 = MPI_Wtime();
    if (ok) ok = MPI_Allgatherv(send, (int)bytes, MPI_BYTE, recv, c, d, MPI_BYTE, MPI_COMM_WORLD) == MPI_SUCCESS;
    g_seconds += MPI_Wtime() - t0;
    g_calls++;
    g_sent += (double)bytes;
    g_received += (double)(at - bytes);
    free(c);
    free(d);
    return ok ? 0 : 1;
}

void group_attach(pn_context *ctx)
{
    if (g_size < 2) return;
    pn_comm comm = {(uint32_t)g_rank, (uint32_t)g_size, mpi_allgatherv, NULL};
    pn_context_set_comm(ctx, &comm);
}

int group_finish(int rc)
{
    if (!g_joined) return rc;
    const char *stats = getenv("PENUMBRA_MPI_STATS");
    if (stats && stats[0] == '1') {
        struct rusage ru;
        getrusage(RUSAGE_SELF, &ru);
        double cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_sec +
                     1e-6 * (double)ru.ru_stime.tv_usec;
        fprintf(stderr, "penumbra: rank %d of %d: %llu collectives, %.0f bytes sent, %.0f received, %.3f s in them, "
                "%.3f s of CPU\n", g_rank, g_size, g_calls, g_sent, g_received, g_seconds, cpu);
    }
    fflush(stdout);
    fflush(stderr);
    /* the other ranks may wait in a collective for this one: end them all */
    if (rc != 0 && g_size > 1) MPI_Abort(MPI_COMM_WORLD, rc);
    MPI_Finalize();
    return rc;
}
