#include "render/cluster.h"

#include <mpi.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Tags: a thread asks (its number), rank 0 answers the thread, the thread returns a tile. */
enum { TAG_REQUEST = 1, TAG_RESULT = 2, TAG_WORK = 100 };

/* Every message of tiles starts with this header. tile < 0 releases a
 * thread; then target says whether rank 0 sums the counters next. */
typedef struct header {
    int32_t tile;
    uint32_t target;
    uint64_t samples;
} header;

#define HDR sizeof(header)

static bool active; /* MPI initialised */
static int rank, size = 1;
static atomic_ullong bytes_sent;
/* Rank 0: threads of other ranks waiting for a tile, as (rank, thread). */
static int (*waiting)[2];
static int nwaiting, cap_waiting;
static int released; /* threads of other ranks sent their release */
static int threads_remote;
/* Rank 0: time spent copying tiles' states out and back in (the merge), and in MPI calls. */
static double copy_seconds, mpi_seconds;
static unsigned long long served_tiles;

sl_status cluster_start(int *argc, char ***argv)
{
    if (!getenv("OMPI_COMM_WORLD_SIZE") && !getenv("PMIX_RANK"))
        return SL_OK;
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_MULTIPLE, &provided) != MPI_SUCCESS)
        return error_msg("MPI could not be initialised");
    active = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (provided < MPI_THREAD_MULTIPLE && size > 1) {
        if (rank == 0)
            error_msg("this MPI library does not support threads (MPI_THREAD_MULTIPLE); "
                      "shadowlayers needs it to render over several ranks");
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    return SL_OK;
}

static void release_all(int reduce);

void cluster_end(void)
{
    if (!active)
        return;
    /* A render stopped by a signal released nobody yet (it wrote first). */
    if (rank == 0 && size > 1 && threads_remote > released)
        release_all(0);
    free(waiting);
    waiting = NULL;
    MPI_Finalize();
    active = false;
}

int cluster_rank(void)
{
    return rank;
}

int cluster_size(void)
{
    return size;
}

void cluster_abort(int code)
{
    if (active && size > 1)
        MPI_Abort(MPI_COMM_WORLD, code);
    exit(code);
}

bool cluster_frame_ok(bool ok, uint64_t shape, int threads, int *threads_total)
{
    *threads_total = 0;
    if (size == 1)
        return ok;
    int mine = ok ? 1 : 0, all = 0, t = rank == 0 ? 0 : threads, sum = 0;
    MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    uint64_t lo = 0, hi = 0;
    MPI_Allreduce(&shape, &lo, 1, MPI_UINT64_T, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(&shape, &hi, 1, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
    if (lo != hi) {
        if (rank == 0)
            error_msg("the MPI ranks set up different frames (different files or options?)");
        all = 0;
    }
    MPI_Allreduce(&t, &sum, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    *threads_total = sum;
    threads_remote = sum;
    released = 0;
    nwaiting = 0;
    return all == 1;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static sl_status push_waiting(int src, int thread)
{
    if (nwaiting == cap_waiting) {
        int n = cap_waiting ? 2 * cap_waiting : 64;
        void *p = realloc(waiting, (size_t)n * sizeof *waiting);
        if (!p)
            return error_msg("out of memory");
        waiting = p;
        cap_waiting = n;
    }
    waiting[nwaiting][0] = src;
    waiting[nwaiting][1] = thread;
    nwaiting++;
    return SL_OK;
}

/* Rank 0: one message of another rank, if any has come. *outstanding counts tiles out. */
static sl_status receive_one(const cluster_tiles *ct, unsigned char *buf, int *outstanding,
                             bool *got)
{
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    *got = flag != 0;
    if (!flag)
        return SL_OK;
    if (st.MPI_TAG == TAG_REQUEST) {
        int thread;
        MPI_Recv(&thread, 1, MPI_INT, st.MPI_SOURCE, TAG_REQUEST, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE);
        return push_waiting(st.MPI_SOURCE, thread);
    }
    int n = 0;
    MPI_Get_count(&st, MPI_BYTE, &n);
    if (st.MPI_TAG != TAG_RESULT || n < (int)HDR || (size_t)n > ct->max_bytes + HDR)
        return error_msg("rank %d sent an unexpected message (tag %d, %d bytes)", st.MPI_SOURCE,
                         st.MPI_TAG, n);
    MPI_Recv(buf, n, MPI_BYTE, st.MPI_SOURCE, TAG_RESULT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    header h;
    memcpy(&h, buf, HDR);
    served_tiles++;
    double t = now();
    if (ct && ct->unpack)
        ct->unpack(ct->ctx, h.tile, buf + HDR, (size_t)n - HDR, (unsigned long long)h.samples);
    copy_seconds += now() - t;
    (*outstanding)--;
    return SL_OK;
}

sl_status cluster_serve_pass(const cluster_tiles *ct, atomic_int *next, uint32_t target,
                             volatile sig_atomic_t *stop, void (*tick)(void *), void *tick_ctx)
{
    if (size == 1)
        return SL_OK;
    unsigned char *buf = malloc(ct->max_bytes + HDR);
    if (!buf)
        return error_msg("out of memory");
    int outstanding = 0;
    double shown = now();
    sl_status status = SL_OK;
    while (status == SL_OK) {
        while (nwaiting > 0 && !*stop) {
            int k = atomic_fetch_add(next, 1);
            if (k >= ct->ntiles)
                break;
            int t = ct->list ? ct->list[k] : k;
            double t_send = now();
            nwaiting--;
            header h = {t, target, 0};
            memcpy(buf, &h, HDR);
            size_t n = HDR + ct->pack(ct->ctx, t, buf + HDR);
            double t_mpi = now();
            copy_seconds += t_mpi - t_send;
            MPI_Send(buf, (int)n, MPI_BYTE, waiting[nwaiting][0], TAG_WORK + waiting[nwaiting][1],
                     MPI_COMM_WORLD);
            atomic_fetch_add(&bytes_sent, n);
            outstanding++;
            mpi_seconds += now() - t_mpi;
        }
        /* Stopped: the tiles still out keep the state they had (the job is ending). */
        if (*stop || (atomic_load(next) >= ct->ntiles && outstanding == 0))
            break;
        bool got;
        double t = now(), c = copy_seconds;
        status = receive_one(ct, buf, &outstanding, &got);
        if (got)
            mpi_seconds += now() - t - (copy_seconds - c);
        if (!got) {
            struct timespec ts = {0, 200 * 1000};
            nanosleep(&ts, NULL);
        }
        if (tick && now() - shown >= 0.02) {
            tick(tick_ctx);
            shown = now();
        }
    }
    free(buf);
    return status;
}

/* Rank 0: every thread of the other ranks gets its release; results that
 * still come (after a stop) are dropped. */
static void release_all(int reduce)
{
    unsigned char *buf = NULL;
    size_t cap = 0;
    while (released < threads_remote) {
        while (nwaiting > 0) {
            nwaiting--;
            header h = {-1, (uint32_t)reduce, 0};
            MPI_Send(&h, (int)HDR, MPI_BYTE, waiting[nwaiting][0], TAG_WORK + waiting[nwaiting][1],
                     MPI_COMM_WORLD);
            released++;
        }
        if (released == threads_remote)
            break;
        MPI_Status st;
        MPI_Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
        int n = 0;
        MPI_Get_count(&st, MPI_BYTE, &n);
        if (st.MPI_TAG == TAG_REQUEST) {
            int thread;
            MPI_Recv(&thread, 1, MPI_INT, st.MPI_SOURCE, TAG_REQUEST, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE);
            if (push_waiting(st.MPI_SOURCE, thread) != SL_OK)
                cluster_abort(1);
            continue;
        }
        if ((size_t)n > cap) {
            free(buf);
            cap = (size_t)n;
            buf = malloc(cap);
            if (!buf)
                cluster_abort(1);
        }
        MPI_Recv(buf, n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    }
    free(buf);
}

sl_status cluster_release(int threads_total)
{
    if (size == 1)
        return SL_OK;
    threads_remote = threads_total;
    release_all(1);
    return SL_OK;
}

typedef struct worker {
    const cluster_tiles *ct;
    int thread;
    uint32_t reduce;
    sl_status status;
} worker;

static void *work(void *arg)
{
    worker *w = arg;
    const cluster_tiles *ct = w->ct;
    unsigned char *buf = malloc(ct->max_bytes + HDR);
    if (!buf || ct->thread_begin(ct->ctx, w->thread) != SL_OK) {
        error_msg("rank %d: out of memory", rank);
        cluster_abort(1);
    }
    for (;;) {
        int me = w->thread;
        MPI_Send(&me, 1, MPI_INT, 0, TAG_REQUEST, MPI_COMM_WORLD);
        MPI_Status st;
        MPI_Recv(buf, (int)(ct->max_bytes + HDR), MPI_BYTE, 0, TAG_WORK + w->thread, MPI_COMM_WORLD,
                 &st);
        int n = 0;
        MPI_Get_count(&st, MPI_BYTE, &n);
        header h;
        memcpy(&h, buf, HDR);
        if (h.tile < 0) {
            w->reduce = h.target;
            break;
        }
        h.samples = ct->render(ct->ctx, w->thread, h.tile, h.target, buf + HDR, (size_t)n - HDR);
        memcpy(buf, &h, HDR);
        MPI_Send(buf, n, MPI_BYTE, 0, TAG_RESULT, MPI_COMM_WORLD);
        atomic_fetch_add(&bytes_sent, (unsigned long long)n);
    }
    ct->thread_end(ct->ctx, w->thread);
    free(buf);
    return NULL;
}

sl_status cluster_work(const cluster_tiles *ct, int nthreads)
{
    worker *ws = calloc((size_t)nthreads, sizeof *ws);
    pthread_t *th = calloc((size_t)nthreads, sizeof *th);
    if (!ws || !th) {
        error_msg("rank %d: out of memory", rank);
        cluster_abort(1);
    }
    int started = 0;
    for (int i = 0; i < nthreads; i++) {
        ws[i] = (worker){ct, i, 0, SL_OK};
        if (pthread_create(&th[i], NULL, work, &ws[i]) != 0)
            break;
        started++;
    }
    /* Rank 0 counts on every thread it was told of. */
    if (started < nthreads) {
        error_msg("rank %d: could not start its threads", rank);
        cluster_abort(1);
    }
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    bool reduce = ws[0].reduce != 0;
    free(ws);
    free(th);
    return reduce ? SL_OK : SL_ERROR;
}

void cluster_sum(unsigned long long *v, int n)
{
    if (size == 1)
        return;
    if (rank == 0)
        MPI_Reduce(MPI_IN_PLACE, v, n, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    else
        MPI_Reduce(v, NULL, n, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
}

double cluster_serve_seconds(unsigned long long *tiles, double *mpi)
{
    *tiles = served_tiles;
    *mpi = mpi_seconds;
    return copy_seconds;
}

unsigned long long cluster_bytes_sent(void)
{
    return atomic_load(&bytes_sent);
}

void cluster_gather_bytes(unsigned long long *out)
{
    unsigned long long mine = atomic_load(&bytes_sent);
    if (size == 1) {
        out[0] = mine;
        return;
    }
    MPI_Gather(&mine, 1, MPI_UNSIGNED_LONG_LONG, rank == 0 ? out : NULL, 1, MPI_UNSIGNED_LONG_LONG,
               0, MPI_COMM_WORLD);
}
