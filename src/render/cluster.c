#include "render/cluster.h"

#include <mpi.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Tags: a thread asks (its number), rank 0 answers the thread, the thread
 * returns a tile or its rank's sums; rank 0 tells a rank's main thread to
 * stop or that the frame is done. */
enum { TAG_REQUEST = 1, TAG_RESULT = 2, TAG_SUMS = 3, TAG_CONTROL = 4, TAG_WORK = 100 };
/* Header tiles that are not tiles: release the thread; send the rank's sums. */
enum { TILE_RELEASE = -1, TILE_SUMS = -2 };
enum { CTRL_STOP = 1, CTRL_DONE = 2 };

/* Every message of tiles starts with this header. A release's target says
 * whether rank 0 sums the counters next; a result's the signal that stopped
 * that rank (0: none); a chunk of sums has its offset in samples. */
typedef struct header {
    int32_t tile;
    uint32_t target;
    uint64_t samples;
} header;

#define HDR sizeof(header)
/* Sums per message (int64), so that a large frame's are sent in pieces. */
#define SUMS_CHUNK ((size_t)1 << 17)
/* Once stopped, a rank that sends nothing for this long is lost (Open MPI
 * kills the job 1 s after its SIGTERM: rank 0 must still write). */
#define LOST_AFTER 0.5

static bool active; /* MPI initialised */
static int rank, size = 1;
static atomic_ullong bytes_sent;
/* Rank 0: threads of other ranks waiting for a tile, as (rank, thread). */
static int (*waiting)[2];
static int nwaiting, cap_waiting;
static int released; /* threads of other ranks sent their release */
static int threads_remote;
static int *rank_threads, *rank_released; /* per rank */
/* Rank 0: when each rank's last message came. Once ranks go silent, the lost
 * one is taken to be the one silent longest: a rank that is only slow (on a
 * loaded machine) still sent its results after the other one died. */
static double *rank_heard;
/* Rank 0: tiles out, as (rank, thread, tile). */
static int (*outs)[3];
static int nouts, cap_outs;
static size_t *sums_got; /* per rank, during a sync */
static int lost_rank = -1, lost_tile = -1;
static bool lost_sending; /* lost while rank 0 sent it lost_tile */
static bool stop_sent;
static double heard, stop_seen; /* the last message; when the stop was seen */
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

static sl_status release_all(int reduce, int code, volatile sig_atomic_t *stop);

void cluster_end(void)
{
    if (!active)
        return;
    /* A render that ended without releasing the others (an error): release
     * them now, giving up on ranks that do not answer. */
    static volatile sig_atomic_t give_up = 1;
    if (rank == 0 && size > 1 && threads_remote > released && lost_rank < 0)
        release_all(0, 0, &give_up);
    free(waiting);
    free(outs);
    free(rank_threads);
    free(rank_released);
    free(rank_heard);
    free(sums_got);
    waiting = NULL;
    outs = NULL;
    rank_threads = rank_released = NULL;
    rank_heard = NULL;
    sums_got = NULL;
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

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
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
    if (rank == 0 && !rank_threads) {
        rank_threads = calloc((size_t)size, sizeof *rank_threads);
        rank_released = calloc((size_t)size, sizeof *rank_released);
        sums_got = calloc((size_t)size, sizeof *sums_got);
        rank_heard = calloc((size_t)size, sizeof *rank_heard);
        if (!rank_threads || !rank_released || !sums_got || !rank_heard) {
            error_msg("out of memory");
            cluster_abort(1);
        }
    }
    MPI_Gather(&t, 1, MPI_INT, rank_threads, 1, MPI_INT, 0, MPI_COMM_WORLD);
    *threads_total = sum;
    threads_remote = sum;
    released = 0;
    nwaiting = nouts = 0;
    if (rank_released)
        memset(rank_released, 0, (size_t)size * sizeof *rank_released);
    lost_rank = lost_tile = -1;
    stop_sent = false;
    if (rank_heard) {
        double t0 = now();
        for (int r = 0; r < size; r++)
            rank_heard[r] = t0;
    }
    return all == 1;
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

static sl_status push_out(int src, int thread, int tile)
{
    if (nouts == cap_outs) {
        int n = cap_outs ? 2 * cap_outs : 64;
        void *p = realloc(outs, (size_t)n * sizeof *outs);
        if (!p)
            return error_msg("out of memory");
        outs = p;
        cap_outs = n;
    }
    outs[nouts][0] = src;
    outs[nouts][1] = thread;
    outs[nouts][2] = tile;
    nouts++;
    return SL_OK;
}

static void drop_out(int src, int tile)
{
    for (int i = 0; i < nouts; i++)
        if (outs[i][0] == src && outs[i][2] == tile) {
            memcpy(outs[i], outs[nouts - 1], sizeof outs[i]);
            nouts--;
            return;
        }
}

/* Bytes of the largest message: a tile's state or a chunk of sums. */
static size_t message_bytes(const cluster_tiles *ct)
{
    size_t sums = ct->sums ? SUMS_CHUNK * sizeof(int64_t) : 0;
    return HDR + (ct->max_bytes > sums ? ct->max_bytes : sums);
}

/* Once stopped: no rank has sent anything for LOST_AFTER seconds. */
static bool silent(volatile sig_atomic_t *stop)
{
    if (!stop || !*stop)
        return false;
    double t = now();
    if (stop_seen == 0)
        stop_seen = t;
    double since = heard > stop_seen ? heard : stop_seen;
    return t - since > LOST_AFTER;
}

/* Rank 0: handles one message of another rank, if any has come (*got).
 * Results go back into the film (through unpack); a result from a rank that
 * was stopped by a signal stops the render (*stop); chunks of sums are added
 * to ct->sums. */
static sl_status receive_one(const cluster_tiles *ct, unsigned char *buf,
                             volatile sig_atomic_t *stop, bool *got)
{
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    *got = flag != 0;
    if (!flag)
        return SL_OK;
    heard = now();
    rank_heard[st.MPI_SOURCE] = heard;
    if (st.MPI_TAG == TAG_REQUEST) {
        int thread;
        MPI_Recv(&thread, 1, MPI_INT, st.MPI_SOURCE, TAG_REQUEST, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE);
        return push_waiting(st.MPI_SOURCE, thread);
    }
    int n = 0;
    MPI_Get_count(&st, MPI_BYTE, &n);
    if ((st.MPI_TAG != TAG_RESULT && st.MPI_TAG != TAG_SUMS) || n < (int)HDR ||
        (size_t)n > message_bytes(ct))
        return error_msg("rank %d sent an unexpected message (tag %d, %d bytes)", st.MPI_SOURCE,
                         st.MPI_TAG, n);
    MPI_Recv(buf, n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    header h;
    memcpy(&h, buf, HDR);
    if (st.MPI_TAG == TAG_SUMS) {
        size_t k = ((size_t)n - HDR) / sizeof(int64_t);
        if (!ct->sums || h.samples > ct->nsums || k > ct->nsums - h.samples)
            return error_msg("rank %d sent sums out of range", st.MPI_SOURCE);
        const unsigned char *p = buf + HDR;
        for (size_t i = 0; i < k; i++) {
            int64_t v;
            memcpy(&v, p + i * sizeof v, sizeof v);
            int64_t *d = &ct->sums[h.samples + i];
            *d = (int64_t)((uint64_t)*d + (uint64_t)v);
        }
        sums_got[st.MPI_SOURCE] += k;
        return SL_OK;
    }
    served_tiles++;
    drop_out(st.MPI_SOURCE, h.tile);
    if (h.target && stop && !*stop)
        *stop = (sig_atomic_t)h.target;
    double t = now();
    if (ct->unpack)
        ct->unpack(ct->ctx, h.tile, buf + HDR, (size_t)n - HDR, (unsigned long long)h.samples);
    copy_seconds += now() - t;
    return SL_OK;
}

/* Rank 0: every other rank stops its tiles (between samples) after a stop. */
static void send_stop(int sig)
{
    stop_sent = true;
    for (int r = 1; r < size; r++) {
        int msg[2] = {CTRL_STOP, sig};
        MPI_Send(msg, 2, MPI_INT, r, TAG_CONTROL, MPI_COMM_WORLD);
    }
}

static void idle(void)
{
    struct timespec ts = {0, 200 * 1000};
    nanosleep(&ts, NULL);
}

/* Rank 0: a tile's state to a waiting thread. Large messages wait for the
 * receiver, and a dead one never takes them: once stopped (Open MPI sends
 * SIGTERM when a rank dies), a send not done within LOST_AFTER loses that
 * rank (false). */
static bool send_tile(const unsigned char *buf, size_t n, int dest, int tag,
                      volatile sig_atomic_t *stop)
{
    MPI_Request req;
    MPI_Isend(buf, (int)n, MPI_BYTE, dest, tag, MPI_COMM_WORLD, &req);
    for (;;) {
        int done = 0;
        MPI_Test(&req, &done, MPI_STATUS_IGNORE);
        if (done)
            return true;
        if (silent(stop))
            return false;
        idle();
    }
}

sl_status cluster_serve_pass(const cluster_tiles *ct, atomic_int *next, uint32_t target,
                             volatile sig_atomic_t *stop, void (*tick)(void *), void *tick_ctx)
{
    if (size == 1)
        return SL_OK;
    unsigned char *buf = malloc(message_bytes(ct));
    if (!buf)
        return error_msg("out of memory");
    double shown = now();
    sl_status status = SL_OK;
    while (status == SL_OK) {
        if (*stop && !stop_sent)
            send_stop((int)*stop);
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
            status = push_out(waiting[nwaiting][0], waiting[nwaiting][1], t);
            if (status == SL_OK &&
                !send_tile(buf, n, waiting[nwaiting][0], TAG_WORK + waiting[nwaiting][1], stop)) {
                lost_rank = waiting[nwaiting][0];
                lost_tile = t;
                lost_sending = true;
                return SL_ERROR; /* buf stays allocated: the send may still hold it */
            }
            atomic_fetch_add(&bytes_sent, n);
            mpi_seconds += now() - t_mpi;
        }
        /* Stopped: the tiles out come back with the samples they took (their
         * ranks stop too), unless a rank is lost. */
        if (nouts == 0 && (*stop || atomic_load(next) >= ct->ntiles))
            break;
        if (silent(stop)) {
            int o = 0;
            for (int i = 1; i < nouts; i++)
                if (rank_heard[outs[i][0]] < rank_heard[outs[o][0]])
                    o = i;
            lost_rank = outs[o][0];
            lost_tile = outs[o][2];
            status = SL_ERROR;
            break;
        }
        bool got;
        double t = now(), c = copy_seconds;
        if (status == SL_OK)
            status = receive_one(ct, buf, stop, &got);
        if (got)
            mpi_seconds += now() - t - (copy_seconds - c);
        else
            idle();
        if (tick && now() - shown >= 0.02) {
            tick(tick_ctx);
            shown = now();
        }
    }
    free(buf);
    return status;
}

/* Index in waiting of a thread of rank r, or -1. */
static int waiting_of(int r)
{
    for (int i = 0; i < nwaiting; i++)
        if (waiting[i][0] == r)
            return i;
    return -1;
}

sl_status cluster_sync_sums(const cluster_tiles *ct, volatile sig_atomic_t *stop)
{
    if (size == 1 || !ct->sums)
        return SL_OK;
    unsigned char *buf = malloc(message_bytes(ct));
    bool *asked = calloc((size_t)size, sizeof *asked);
    if (!buf || !asked) {
        free(buf);
        free(asked);
        return error_msg("out of memory");
    }
    memset(sums_got, 0, (size_t)size * sizeof *sums_got);
    int left = size - 1;
    sl_status status = SL_OK;
    while (status == SL_OK && left > 0) {
        /* One thread per rank sends its rank's sums, while no tile is out. */
        for (int r = 1; r < size; r++) {
            int i = asked[r] ? -1 : waiting_of(r);
            if (i < 0)
                continue;
            header h = {TILE_SUMS, 0, 0};
            MPI_Send(&h, (int)HDR, MPI_BYTE, r, TAG_WORK + waiting[i][1], MPI_COMM_WORLD);
            memcpy(waiting[i], waiting[nwaiting - 1], sizeof waiting[i]);
            nwaiting--;
            asked[r] = true;
        }
        bool got;
        status = receive_one(ct, buf, stop, &got);
        left = 0;
        for (int r = 1; r < size; r++)
            left += sums_got[r] < ct->nsums;
        if (!got && left > 0 && silent(stop)) {
            int blame = -1;
            for (int r = 1; r < size; r++)
                if (sums_got[r] < ct->nsums && (blame < 0 || rank_heard[r] < rank_heard[blame]))
                    blame = r;
            lost_rank = blame;
            status = SL_ERROR;
        } else if (!got) {
            idle();
        }
    }
    free(buf);
    free(asked);
    return status;
}

/* Rank 0: every thread of the other ranks gets its release (results that
 * still come are dropped), then every rank's main thread hears the end and
 * code (the signal that interrupted the frame, or 0). With *stop set, a rank
 * that stays silent is lost. */
static sl_status release_all(int reduce, int code, volatile sig_atomic_t *stop)
{
    unsigned char *buf = NULL;
    int cap = 0;
    while (released < threads_remote) {
        while (nwaiting > 0) {
            nwaiting--;
            header h = {TILE_RELEASE, (uint32_t)reduce, 0};
            MPI_Send(&h, (int)HDR, MPI_BYTE, waiting[nwaiting][0], TAG_WORK + waiting[nwaiting][1],
                     MPI_COMM_WORLD);
            rank_released[waiting[nwaiting][0]]++;
            released++;
        }
        if (released == threads_remote)
            break;
        int flag = 0;
        MPI_Status st;
        MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
        if (!flag) {
            if (silent(stop)) {
                int blame = -1;
                for (int r = 1; r < size; r++)
                    if (rank_released[r] < rank_threads[r] &&
                        (blame < 0 || rank_heard[r] < rank_heard[blame]))
                        blame = r;
                lost_rank = blame;
                free(buf);
                return SL_ERROR;
            }
            idle();
            continue;
        }
        heard = now();
        rank_heard[st.MPI_SOURCE] = heard;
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
        if (n > cap) {
            free(buf);
            cap = n;
            buf = malloc((size_t)cap);
            if (!buf)
                cluster_abort(1);
        }
        MPI_Recv(buf, n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    }
    free(buf);
    for (int r = 1; r < size; r++) {
        int msg[2] = {CTRL_DONE, code};
        MPI_Send(msg, 2, MPI_INT, r, TAG_CONTROL, MPI_COMM_WORLD);
    }
    return SL_OK;
}

sl_status cluster_release(int threads_total, int code, volatile sig_atomic_t *stop)
{
    if (size == 1)
        return SL_OK;
    threads_remote = threads_total;
    return release_all(1, code, stop);
}

int cluster_lost(int *tile, bool *sending)
{
    if (tile)
        *tile = lost_tile;
    if (sending)
        *sending = lost_sending;
    return lost_rank;
}

typedef struct worker {
    const cluster_tiles *ct;
    int thread;
    uint32_t reduce;
    sl_status status;
} worker;

/* Another rank's thread: its rank's sums to rank 0 in chunks, then zeros
 * (rank 0 adds them to its own: integers, exact in any order). No tile is
 * out while rank 0 asks, so no other thread adds to them meanwhile. */
static void send_sums(const cluster_tiles *ct, unsigned char *buf)
{
    for (size_t off = 0; off < ct->nsums; off += SUMS_CHUNK) {
        size_t k = ct->nsums - off < SUMS_CHUNK ? ct->nsums - off : SUMS_CHUNK;
        header h = {TILE_SUMS, 0, off};
        memcpy(buf, &h, HDR);
        memcpy(buf + HDR, ct->sums + off, k * sizeof(int64_t));
        MPI_Send(buf, (int)(HDR + k * sizeof(int64_t)), MPI_BYTE, 0, TAG_SUMS, MPI_COMM_WORLD);
        atomic_fetch_add(&bytes_sent, (unsigned long long)(HDR + k * sizeof(int64_t)));
    }
    memset(ct->sums, 0, ct->nsums * sizeof(int64_t));
}

static void *work(void *arg)
{
    worker *w = arg;
    const cluster_tiles *ct = w->ct;
    size_t cap = message_bytes(ct);
    unsigned char *buf = malloc(cap);
    if (!buf || ct->thread_begin(ct->ctx, w->thread) != SL_OK) {
        error_msg("rank %d: out of memory", rank);
        cluster_abort(1);
    }
    for (;;) {
        int me = w->thread;
        MPI_Send(&me, 1, MPI_INT, 0, TAG_REQUEST, MPI_COMM_WORLD);
        MPI_Status st;
        MPI_Recv(buf, (int)cap, MPI_BYTE, 0, TAG_WORK + w->thread, MPI_COMM_WORLD, &st);
        int n = 0;
        MPI_Get_count(&st, MPI_BYTE, &n);
        header h;
        memcpy(&h, buf, HDR);
        if (h.tile == TILE_RELEASE) {
            w->reduce = h.target;
            break;
        }
        if (h.tile == TILE_SUMS) {
            send_sums(ct, buf);
            continue;
        }
        h.samples = ct->render(ct->ctx, w->thread, h.tile, h.target, buf + HDR, (size_t)n - HDR);
        /* A signal to this rank stops the frame: rank 0 hears of it here. */
        h.target = ct->stop ? (uint32_t)*ct->stop : 0;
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
    /* This thread hears rank 0's stop (the tiles end between samples) and,
     * after every thread's release, the end with the code the frame ended
     * with (the signal that interrupted it, or 0), which this rank takes. */
    for (;;) {
        int msg[2];
        MPI_Recv(msg, 2, MPI_INT, 0, TAG_CONTROL, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (ct->stop && (msg[0] == CTRL_DONE || !*ct->stop))
            *ct->stop = (sig_atomic_t)msg[1];
        if (msg[0] == CTRL_DONE)
            break;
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
