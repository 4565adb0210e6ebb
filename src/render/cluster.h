/* cluster: one frame over the processes of an MPI job (Open MPI), started
 * with `mpirun -n K build/shadowlayers render ...`.
 *
 * Rank 0 holds the film, runs the passes and writes everything; it renders
 * tiles with its own threads and hands the others out on request, one per
 * requesting thread of another rank, with the tile's state (sums, counts,
 * decisions): a rank that is slow or busy asks less often and gets fewer
 * tiles. The rank renders the tile exactly as rank 0 would have (each
 * pixel's samples are a function of the pixel and sample index, summed in
 * index order from the state it received) and sends the state back, so the
 * film is the same bits whatever the rank count and whichever rank rendered
 * which tile.
 *
 * MPI is initialised only when the process was started by an MPI launcher
 * (mpirun sets OMPI_COMM_WORLD_SIZE; PMIx direct launch sets PMIX_RANK);
 * otherwise nothing of MPI runs, no singleton is started and every function
 * here acts as for a job of one rank. */
#ifndef SL_CLUSTER_H
#define SL_CLUSTER_H

#include <signal.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "base/error.h"

/* Before anything else: MPI_Init_thread (thread-multiple) when launched by
 * mpirun. Then cluster_end before the process exits. */
sl_status cluster_start(int *argc, char ***argv);
void cluster_end(void);
int cluster_rank(void);
int cluster_size(void);
/* Ends every process of the job (MPI_Abort) after a fatal error, or exit(). */
void cluster_abort(int code);

/* What the render gives the cluster: a tile's state is at most max_bytes. */
typedef struct cluster_tiles {
    void *ctx;
    int ntiles;
    const int *list; /* tile numbers (ntiles of them), or NULL for 0..ntiles-1 */
    size_t max_bytes;
    /* rank 0: the state of tile t into buf; its size */
    size_t (*pack)(void *ctx, int t, unsigned char *buf);
    /* rank 0: tile t's state back from a rank, with the samples it took */
    void (*unpack)(void *ctx, int t, const unsigned char *buf, size_t n,
                   unsigned long long samples);
    /* other ranks: per rendering thread, before its first tile and after its last */
    sl_status (*thread_begin)(void *ctx, int thread);
    void (*thread_end)(void *ctx, int thread);
    /* other ranks: loads the state of tile t from buf, renders it up to target
     * and stores its new state in buf (the same size); the samples taken */
    unsigned long long (*render)(void *ctx, int thread, int t, uint32_t target, unsigned char *buf,
                                 size_t n);
    /* Sums that any tile may add to anywhere (light-tracing splats), or
     * NULL: each rank keeps its own, and cluster_sync_sums adds the other
     * ranks' to rank 0's. */
    int64_t *sums;
    size_t nsums;
    /* This rank's stop request (its signal number): set by a signal or by rank 0. */
    volatile sig_atomic_t *stop;
} cluster_tiles;

/* All ranks, after setting up the frame: false on every rank if it failed on
 * any (so that none waits for another) or if their frames' shapes (a number
 * that sums up the film's size and layout) differ. *threads_total: the
 * rendering threads of the other ranks. */
bool cluster_frame_ok(bool ok, uint64_t shape, int threads, int *threads_total);

/* Rank 0, during a pass whose local threads take tiles from *next: hands the
 * other ranks tiles from the same counter until every tile is taken and every
 * handed-out tile is back. With *stop set (by a signal to rank 0, or to
 * another rank, which its next result reports) it hands out no more, tells
 * the other ranks to stop and waits for the tiles out, which come back with
 * the samples they took; a rank silent for 0.5 s then is lost
 * (cluster_lost, SL_ERROR). tick is called about every 20 ms. The bytes sent
 * and received are counted. */
sl_status cluster_serve_pass(const cluster_tiles *ct, atomic_int *next, uint32_t target,
                             volatile sig_atomic_t *stop, void (*tick)(void *), void *tick_ctx);
/* Rank 0 between passes (no tile out): adds every other rank's ct->sums to
 * its own, in chunks; theirs are zeroed. A rank lost after a stop: SL_ERROR. */
sl_status cluster_sync_sums(const cluster_tiles *ct, volatile sig_atomic_t *stop);
/* Rank 0 after the last pass: ends the other ranks' cluster_work; they take
 * code as their stop (the signal that interrupted the frame, or 0), so that
 * every rank exits with rank 0's status. SL_ERROR if a rank was lost. */
sl_status cluster_release(int threads_total, int code, volatile sig_atomic_t *stop);
/* The rank found lost (dead, or silent after a stop) and the tile it had
 * (-1: none; *sending: it had not taken it yet), or -1. */
int cluster_lost(int *tile, bool *sending);
/* Other ranks: render what rank 0 hands out, with nthreads threads, until released. */
sl_status cluster_work(const cluster_tiles *ct, int nthreads);

/* Sums n counters over the ranks into rank 0's v. */
void cluster_sum(unsigned long long *v, int n);
/* Rank 0: seconds spent copying tiles' states out and back into the film
 * (the merge), *mpi in the MPI calls that moved them (waits included), and
 * *tiles the tiles that came back. */
double cluster_serve_seconds(unsigned long long *tiles, double *mpi);
/* Bytes this rank sent to other ranks so far (tile messages). */
unsigned long long cluster_bytes_sent(void);
/* Sums over the ranks the bytes each sent: out[rank] on rank 0 (size entries). */
void cluster_gather_bytes(unsigned long long *out);

#endif
