#include "render/passes.h"

#include <math.h>
#include <pmmintrin.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <xmmintrin.h>

#include "render/cluster.h"
#include "render/tiles.h"
#include "shading/filter.h"

#define TILE TILES_SIZE

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A pixel sample up to its camera ray. */
typedef struct camera_sample {
    sampler smp;
    rng skip;
    ray r;
    float fw, cw; /* filter and camera weights */
} camera_sample;

/* Camera rays traced as one packet: up to this many samples of a pixel. */
#define RUN_MAX SAMPLER_BATCH_MAX

/* Sample i of image pixel (px, py) from its started sampler on: a pure
 * function of the settings and (px, py, i). */
static inline void start_camera(passes_job *jb, int px, int py, uint32_t i, camera_sample *cs)
{
    /* Only caster skips, media and bdpt draw from this stream: a plain path
     * tracing of a scene without media saves its four hash rounds. */
    if (jb->bidirectional || jb->it.shadow || jb->it.s->nmedia > 0)
        rng_seed(&cs->skip, rng_hash4(jb->sd.seed, (uint64_t)px, (uint64_t)py, i), 0x5eedu);
    else
        cs->skip = (rng){0, 1};
    vec2 uf = sampler_2d(&cs->smp);
    vec2 ul = sampler_2d(&cs->smp);
    float dx, dy;
    cs->fw = filter_sample(&jb->filter, uf, &dx, &dy);
    cs->cw = camera_ray(&jb->cam, (float)px + 0.5f + dx, (float)py + 0.5f + dy, ul, &cs->r);
}

/* Sample i of film pixel (x, y). */
static void start_sample(passes_job *jb, int x, int y, uint32_t i, camera_sample *cs)
{
    int px = x + jb->x0, py = y + jb->y0;
    sampler_start(&cs->smp, &jb->sd, px, py, i);
    start_camera(jb, px, py, i, cs);
}

static bool traced(const camera_sample *cs)
{
    return cs->fw > 0 && cs->cw > 0;
}

/* The sample's paths from its camera ray (whose hit is first, if not NULL). */
static void finish_sample(passes_job *jb, int x, int y, camera_sample *cs,
                          const integrator_first *first, film_sample *fs, bdpt_scratch *bs,
                          integrator_stats *st)
{
    if (traced(cs) && jb->bidirectional)
        bdpt_trace(&jb->bd, cs->r, cs->cw, &cs->smp, &cs->skip, fs, bs, st);
    else if (traced(cs))
        integrator_trace(&jb->it, cs->r, cs->cw, first, &cs->smp, &cs->skip, fs, st);
    film_commit(jb->film, x, y, cs->fw, fs);
}

static void render_sample(passes_job *jb, int x, int y, uint32_t i, film_sample *fs,
                          bdpt_scratch *bs, integrator_stats *st)
{
    camera_sample cs;
    start_sample(jb, x, y, i, &cs);
    finish_sample(jb, x, y, &cs, NULL, fs, bs, st);
}

/* Camera samples whose rays are traced together, their first hits, and
 * their sampler values computed together. */
typedef struct run {
    camera_sample cs[RUN_MAX];
    integrator_first first[RUN_MAX];
    uint32_t n;
    sampler_batch sb;
} run;

/* Samples i .. i + n - 1 of film pixel (x, y) as the run's next ones: with
 * a batching sampler only added to its batch (start_run starts them), else
 * started. */
static void add_samples(passes_job *jb, run *ru, int x, int y, uint32_t i, uint32_t n)
{
    for (uint32_t j = 0; j < n; j++) {
        if (sampler_batches(&jb->sd))
            sampler_batch_add(&ru->sb, x + jb->x0, y + jb->y0, i + j);
        else
            start_sample(jb, x, y, i + j, &ru->cs[ru->n + j]);
    }
}

/* Starts the run's samples once all are in its batch. */
static void start_run(passes_job *jb, run *ru)
{
    sampler_batch *sb = &ru->sb;
    for (uint32_t j = 0; sampler_batches(&jb->sd) && j < ru->n; j++) {
        sampler_start_batched(&ru->cs[j].smp, sb, j);
        start_camera(jb, sb->px[j], sb->py[j], sb->index[j], &ru->cs[j]);
    }
}

/* The camera rays of the run's samples as one packet (coherent rays:
 * Embree traces them faster together). */
static void trace_run(const passes_job *jb, run *ru)
{
    ray rays[RUN_MAX];
    int which[RUN_MAX], m = 0;
    for (uint32_t j = 0; j < ru->n; j++) {
        if (traced(&ru->cs[j])) {
            rays[m] = ru->cs[j].r;
            which[m++] = (int)j;
        }
    }
    if (m == 0)
        return;
    hit h[RUN_MAX];
    bool found[RUN_MAX];
    accel_intersect_packet(jb->it.a, rays, m, h, found);
    for (int k = 0; k < m; k++)
        ru->first[which[k]] = (integrator_first){h[k], found[k]};
}

/* Samples from .. from + n - 1 of the run, all of pixel (x, y): each one's
 * paths in order from its first hit, as render_sample would. */
static void finish_run(passes_job *jb, int x, int y, run *ru, uint32_t from, uint32_t n,
                       film_sample *fs, bdpt_scratch *bs, integrator_stats *st)
{
    for (uint32_t j = from; j < from + n; j++)
        finish_sample(jb, x, y, &ru->cs[j], traced(&ru->cs[j]) ? &ru->first[j] : NULL, fs, bs, st);
}

/* Samples i .. i + n - 1 of pixel (x, y), n <= RUN_MAX, as one run. */
static void render_run(passes_job *jb, int x, int y, uint32_t i, uint32_t n, film_sample *fs,
                       bdpt_scratch *bs, integrator_stats *st)
{
    run ru;
    ru.n = 0;
    sampler_batch_init(&ru.sb, &jb->sd);
    add_samples(jb, &ru, x, y, i, n);
    ru.n = n;
    start_run(jb, &ru);
    trace_run(jb, &ru);
    finish_run(jb, x, y, &ru, 0, n, fs, bs, st);
}

/* How many samples from count c render_pixel takes as one run: with packets
 * up to RUN_MAX, never past the pass's limit nor the next decision. */
static uint32_t run_length(const passes_job *jb, uint32_t c, uint32_t limit, uint32_t decide)
{
    if (!jb->packets)
        return 1;
    uint32_t n = limit - c < RUN_MAX ? limit - c : RUN_MAX;
    return decide > c && decide - c < n ? decide - c : n;
}

/* Where pixel (x, y) stands in a pass: its count, the pass's limit for it
 * and its next decision count. False if the pixel is done. */
typedef struct pixel_plan {
    size_t idx;
    uint32_t c, limit, decide;
} pixel_plan;

static bool plan_pixel(const passes_job *jb, int x, int y, uint32_t target, pixel_plan *pp)
{
    const adaptive *pol = &jb->policy;
    pp->idx = (size_t)y * (size_t)jb->film->width + (size_t)x;
    pp->c = jb->counts[pp->idx];
    pp->limit = target < pol->cap ? target : pol->cap;
    pp->decide = pol->on ? adaptive_next_decision(pol, pp->c) : UINT32_MAX;
    return !jb->done[pp->idx];
}

/* A pixel's first run of a pass, started and traced with other pixels'. */
typedef struct head {
    run *ru;
    uint32_t from, n;
} head;

/* Brings pixel (x, y) up to the pass target, deciding at the fixed counts;
 * its first run is hd's if hd is not NULL. A stop request is honoured
 * between runs. Returns the samples taken. */
static uint32_t render_pixel(passes_job *jb, int x, int y, uint32_t target, const head *hd,
                             film_sample *fs, bdpt_scratch *bs, integrator_stats *st)
{
    const adaptive *pol = &jb->policy;
    pixel_plan pp;
    if (!plan_pixel(jb, x, y, target, &pp))
        return 0;
    uint32_t c0 = pp.c, c = c0, decide = pp.decide;
    bool done = false;
    while (c < pp.limit && !*jb->stop) {
        uint32_t n = run_length(jb, c, pp.limit, decide);
        if (hd) /* made with the same count, limit and decision: n == hd->n */
            finish_run(jb, x, y, hd->ru, hd->from, hd->n, fs, bs, st);
        else if (n > 1)
            render_run(jb, x, y, jb->sample_base + c, n, fs, bs, st);
        else
            render_sample(jb, x, y, jb->sample_base + c, fs, bs, st);
        hd = NULL;
        c += n;
        if (c == decide) {
            if (adaptive_converged(pol, jb->film, x, y, c)) {
                done = true;
                break;
            }
            decide = adaptive_next_decision(pol, c);
        }
    }
    if (done || c >= pol->cap) {
        jb->done[pp.idx] = 1;
        atomic_fetch_add(&jb->pixels_done, 1);
    }
    jb->counts[pp.idx] = c;
    return c - c0;
}

/* Starts the first runs of the pass of pixels x, x + 1, ... (< x1) of row y
 * while they fit one packet together, and traces it; returns how many
 * pixels, each with its head. */
static int group_heads(passes_job *jb, int x, int x1, int y, uint32_t target, run *ru, head *heads)
{
    ru->n = 0;
    sampler_batch_init(&ru->sb, &jb->sd);
    int np = 0;
    for (int p = x; p < x1 && np < RUN_MAX; p++) {
        pixel_plan pp;
        bool active = plan_pixel(jb, p, y, target, &pp) && pp.c < pp.limit;
        uint32_t n = active ? run_length(jb, pp.c, pp.limit, pp.decide) : 0;
        if (ru->n + n > RUN_MAX)
            break;
        add_samples(jb, ru, p, y, jb->sample_base + pp.c, n);
        heads[np++] = (head){ru, ru->n, n};
        ru->n += n;
    }
    start_run(jb, ru);
    trace_run(jb, ru);
    return np;
}

/* Pixels x0 .. x1 - 1 of row y up to the pass target. With packets, pixels
 * whose first run is short (the first passes take 1, 1, 2, 4 ... samples)
 * share a packet with their neighbours' first runs; each pixel's samples
 * are still rendered and committed in order. Returns the samples taken. */
static unsigned long long render_row(passes_job *jb, int x0, int x1, int y, uint32_t target,
                                     film_sample *fs, bdpt_scratch *bs, integrator_stats *st)
{
    unsigned long long n = 0;
    if (!jb->packets) {
        for (int x = x0; x < x1; x++)
            n += render_pixel(jb, x, y, target, NULL, fs, bs, st);
        return n;
    }
    run ru;
    head heads[RUN_MAX];
    for (int x = x0; x < x1;) {
        int np = group_heads(jb, x, x1, y, target, &ru, heads);
        for (int k = 0; k < np; k++)
            n += render_pixel(jb, x + k, y, target, &heads[k], fs, bs, st);
        x += np;
    }
    return n;
}

static void add_stats(passes_job *jb, const integrator_stats *st)
{
    atomic_fetch_add(&jb->rays, st->rays + st->shadow_rays);
    atomic_fetch_add(&jb->shadow_rays, st->shadow_rays);
    atomic_fetch_add(&jb->zero_connections, st->zero_connections);
    atomic_fetch_add(&jb->paths, st->paths);
    for (int i = 0; i < INTEGRATOR_LENGTH_BINS; i++)
        atomic_fetch_add(&jb->length_hist[i], st->length_hist[i]);
}

static void *worker(void *arg)
{
    passes_job *jb = arg;
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    film_sample fs;
    bdpt_scratch bs = {0};
    if (film_sample_init(&fs, jb->film) != SL_OK ||
        (jb->bidirectional && bdpt_scratch_init(&bs, jb->it.maxdepth) != SL_OK)) {
        film_sample_free(&fs);
        atomic_store(&jb->status, SL_ERROR);
        return NULL;
    }
    integrator_stats st;
    memset(&st, 0, sizeof st);
    while (!*jb->stop) {
        int t = atomic_fetch_add(&jb->next_tile, 1);
        if (t >= jb->ntiles)
            break;
        if (jb->tile_list)
            t = jb->tile_list[t];
        int tx = (t % jb->tiles_x) * TILE, ty = (t / jb->tiles_x) * TILE;
        int xe = tx + TILE < jb->film->width ? tx + TILE : jb->film->width;
        int ye = ty + TILE < jb->film->height ? ty + TILE : jb->film->height;
        unsigned long long n = 0;
        for (int y = ty; y < ye; y++)
            n += render_row(jb, tx, xe, y, jb->target, &fs, &bs, &st);
        atomic_fetch_add(&jb->samples_done, n);
    }
    add_stats(jb, &st);
    film_sample_free(&fs);
    bdpt_scratch_free(&bs);
    return NULL;
}

/* ---- MPI (render/cluster): a tile's state travels between ranks as its
 * pixels' counts (u32), decisions (u8) and film sums (floats), row by row. */

struct passes_remote {
    film_sample fs;
    bdpt_scratch bs;
    integrator_stats st;
};

static size_t tile_bytes(const passes_job *jb)
{
    return (size_t)TILE * TILE * (sizeof(uint32_t) + 1 + jb->film->stride * sizeof(float));
}

/* Tile t is one of the frame's and n the size of its state. */
static bool tile_fits(const passes_job *jb, int t, size_t n)
{
    const film *f = jb->film;
    if (t < 0 || t >= jb->tiles_x * ((f->height + TILE - 1) / TILE))
        return false;
    int x0, y0, x1, y1;
    tiles_rect(f->width, f->height, t, &x0, &y0, &x1, &y1);
    return n == (size_t)((x1 - x0) * (y1 - y0)) * (tile_bytes(jb) / (TILE * TILE));
}

/* Copies tile t's state to buf (to_buf) or from it; the bytes. */
static size_t tile_copy(passes_job *jb, int t, unsigned char *buf, bool to_buf)
{
    const film *f = jb->film;
    int x0, y0, x1, y1;
    tiles_rect(f->width, f->height, t, &x0, &y0, &x1, &y1);
    size_t w = (size_t)(x1 - x0), off = 0;
    for (int y = y0; y < y1; y++) {
        size_t i = (size_t)y * (size_t)f->width + (size_t)x0;
        void *parts[3] = {jb->counts + i, jb->done + i, f->data + i * f->stride};
        size_t sizes[3] = {w * sizeof(uint32_t), w, w * f->stride * sizeof(float)};
        for (int k = 0; k < 3; k++) {
            if (to_buf)
                memcpy(buf + off, parts[k], sizes[k]);
            else
                memcpy(parts[k], buf + off, sizes[k]);
            off += sizes[k];
        }
    }
    return off;
}

static size_t pack_tile(void *ctx, int t, unsigned char *buf)
{
    return tile_copy(ctx, t, buf, true);
}

/* Rank 0: a tile back; its newly finished pixels and its samples are counted. */
static void unpack_tile(void *ctx, int t, const unsigned char *buf, size_t n,
                        unsigned long long samples)
{
    passes_job *jb = ctx;
    const film *f = jb->film;
    if (!tile_fits(jb, t, n))
        return; /* cluster checks the sizes of messages: this does not happen */
    int x0, y0, x1, y1;
    tiles_rect(f->width, f->height, t, &x0, &y0, &x1, &y1);
    long long change = 0;
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++)
            change -= jb->done[(size_t)y * (size_t)f->width + (size_t)x];
    tile_copy(jb, t, (unsigned char *)buf, false);
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++)
            change += jb->done[(size_t)y * (size_t)f->width + (size_t)x];
    atomic_fetch_add(&jb->pixels_done, (unsigned long long)change);
    atomic_fetch_add(&jb->samples_done, samples);
}

static sl_status remote_begin(void *ctx, int thread)
{
    passes_job *jb = ctx;
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    struct passes_remote *rt = &jb->remote[thread];
    memset(rt, 0, sizeof *rt);
    if (film_sample_init(&rt->fs, jb->film) != SL_OK ||
        (jb->bidirectional && bdpt_scratch_init(&rt->bs, jb->it.maxdepth) != SL_OK))
        return SL_ERROR;
    return SL_OK;
}

static void remote_end(void *ctx, int thread)
{
    passes_job *jb = ctx;
    add_stats(jb, &jb->remote[thread].st);
    film_sample_free(&jb->remote[thread].fs);
    bdpt_scratch_free(&jb->remote[thread].bs);
}

/* Another rank: tile t from its state in buf up to target, as worker() renders it. */
static unsigned long long remote_render(void *ctx, int thread, int t, uint32_t target,
                                        unsigned char *buf, size_t n)
{
    passes_job *jb = ctx;
    const film *f = jb->film;
    if (!tile_fits(jb, t, n))
        return 0;
    int x0, y0, x1, y1;
    tiles_rect(f->width, f->height, t, &x0, &y0, &x1, &y1);
    tile_copy(jb, t, buf, false);
    unsigned long long samples = 0;
    struct passes_remote *rt = &jb->remote[thread];
    for (int y = y0; y < y1; y++)
        samples += render_row(jb, x0, x1, y, target, &rt->fs, &rt->bs, &rt->st);
    tile_copy(jb, t, buf, true);
    return samples;
}

static cluster_tiles cluster_tiles_of(passes_job *jb)
{
    const film *f = jb->film;
    size_t nsplat = film_splat_count(f);
    return (cluster_tiles){jb,          jb->ntiles,   jb->tile_list, tile_bytes(jb), pack_tile,
                           unpack_tile, remote_begin, remote_end,    remote_render,  f->splat,
                           nsplat,      jb->stop};
}

/* A rank other than 0: renders what rank 0 hands out. True if rank 0 sums the
 * counters next (it does unless the render was stopped). */
static bool remote_work(passes_job *jb, int nthreads)
{
    jb->remote = calloc((size_t)nthreads, sizeof *jb->remote);
    if (!jb->remote) {
        error_msg("out of memory");
        cluster_abort(1);
    }
    cluster_tiles ct = cluster_tiles_of(jb);
    bool reduce = cluster_work(&ct, nthreads) == SL_OK;
    free(jb->remote);
    jb->remote = NULL;
    return reduce;
}

/* The counters of every rank into rank 0's, and what each rank sent. */
static void sum_over_ranks(passes_job *jb, film *f, bool quiet)
{
    enum { N = 6 + INTEGRATOR_LENGTH_BINS };
    unsigned long long v[N] = {atomic_load(&jb->rays),
                               atomic_load(&jb->shadow_rays),
                               atomic_load(&jb->zero_connections),
                               atomic_load(&jb->paths),
                               f->dropped,
                               f->splats_dropped};
    for (int i = 0; i < INTEGRATOR_LENGTH_BINS; i++)
        v[6 + i] = atomic_load(&jb->length_hist[i]);
    cluster_sum(v, N);
    unsigned long long *sent = calloc((size_t)cluster_size(), sizeof *sent);
    if (!sent) {
        error_msg("out of memory");
        cluster_abort(1);
    }
    cluster_gather_bytes(sent);
    if (cluster_rank() == 0) {
        atomic_store(&jb->rays, v[0]);
        atomic_store(&jb->shadow_rays, v[1]);
        atomic_store(&jb->zero_connections, v[2]);
        atomic_store(&jb->paths, v[3]);
        f->dropped = v[4];
        f->splats_dropped = v[5];
        for (int i = 0; i < INTEGRATOR_LENGTH_BINS; i++)
            atomic_store(&jb->length_hist[i], v[6 + i]);
        if (!quiet) {
            fprintf(stderr, "MPI: %d ranks; bytes of tiles sent:", cluster_size());
            for (int r = 0; r < cluster_size(); r++)
                fprintf(stderr, " rank %d %llu", r, sent[r]);
            unsigned long long tiles;
            double mpi, copies = cluster_serve_seconds(&tiles, &mpi);
            fprintf(stderr, "; rank 0 served %llu tiles: %.6f s copying states, %.4f s in MPI\n",
                    tiles, copies, mpi);
        }
    }
    free(sent);
}

/* Rank 0: the other ranks' light-tracing splats added to this film. */
static sl_status sync_splats(passes_job *jb)
{
    if (cluster_size() == 1 || !jb->film->splat)
        return SL_OK;
    cluster_tiles ct = cluster_tiles_of(jb);
    return cluster_sync_sums(&ct, jb->stop);
}

/* Rank 0: a rank died or stopped answering; nothing more is written. */
static void report_lost(const passes_job *jb, const render_options *o, bool checkpointed)
{
    int tile;
    bool sending;
    int r = cluster_lost(&tile, &sending);
    char where[160] = "between tiles";
    if (tile >= 0) {
        int x0, y0, x1, y1;
        tiles_rect(jb->film->width, jb->film->height, tile, &x0, &y0, &x1, &y1);
        snprintf(where, sizeof where, "%s tile %d (pixels %d..%d x %d..%d)",
                 sending ? "before it took" : "while rendering", tile, x0, x1 - 1, y0, y1 - 1);
    }
    char ck[4200];
    if (o->checkpoint && checkpointed)
        snprintf(ck, sizeof ck, "the last checkpoint %s is usable: resume with --resume %s",
                 o->checkpoint, o->checkpoint);
    else
        snprintf(ck, sizeof ck, "%s",
                 o->checkpoint ? "no checkpoint was written yet" : "no --checkpoint was asked for");
    error_msg("MPI rank %d was lost (it died or stopped answering) %s; the image is not "
              "written; %s",
              r, where, ck);
}

static void format_time(double s, char *buf, size_t n)
{
    if (!(s >= 0) || s > 1e7)
        snprintf(buf, n, "--:--");
    else if (s >= 3600)
        snprintf(buf, n, "%d:%02d:%02d", (int)s / 3600, ((int)s / 60) % 60, (int)s % 60);
    else
        snprintf(buf, n, "%d:%02d", (int)s / 60, (int)s % 60);
}

static void progress(double frac, double elapsed)
{
    char e[32], r[32];
    if (frac > 1)
        frac = 1;
    format_time(elapsed, e, sizeof e);
    format_time(frac > 0 ? elapsed * (1 - frac) / frac : -1, r, sizeof r);
    int width = 40, done = (int)(frac * width);
    char bar[64];
    for (int i = 0; i < width; i++)
        bar[i] = i < done ? '#' : '.';
    bar[width] = '\0';
    fprintf(stderr, "\r[%s] %5.1f%%  elapsed %s  left %s ", bar, 100 * frac, e, r);
    fflush(stderr);
}

static int cpu_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)n : 1;
}

/* What the progress bar needs to know of the whole render. */
typedef struct progress_info {
    bool tty;
    double t0, budget;
    unsigned long long samples_before, goal;
} progress_info;

typedef struct watch {
    passes_job *jb;
    const progress_info *pi;
    double shown;
} watch;

/* Redraws the bar if a quarter second has passed. */
static void watch_tick(void *arg)
{
    watch *w = arg;
    passes_job *jb = w->jb;
    const progress_info *pi = w->pi;
    double el = now_seconds() - pi->t0, frac;
    if (el - w->shown < 0.25)
        return;
    w->shown = el;
    size_t npix = (size_t)jb->film->width * (size_t)jb->film->height;
    if (pi->budget > 0)
        frac = el / pi->budget;
    else if (jb->policy.on)
        frac = (double)atomic_load(&jb->pixels_done) / (double)npix;
    else
        frac = (double)(pi->samples_before + atomic_load(&jb->samples_done)) / (double)pi->goal;
    progress(frac, el);
}

/* Redraws the bar until the threads have taken every tile. */
static void watch_pass(passes_job *jb, int started, const progress_info *pi)
{
    watch w = {jb, pi, 0};
    while (atomic_load(&jb->next_tile) < jb->ntiles + started && !*jb->stop) {
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
        watch_tick(&w);
    }
}

/* One pass: every active pixel up to jb->target, over the threads (and, with
 * MPI, the other ranks, served from this thread, which also draws the bar). */
static void run_pass(passes_job *jb, int nthreads, const progress_info *pi)
{
    atomic_store(&jb->next_tile, 0);
    atomic_store(&jb->samples_done, 0);
    pthread_t threads[RENDER_MAX_THREADS];
    int started = 0;
    for (int i = 0; i < nthreads && i < RENDER_MAX_THREADS; i++) {
        if (pthread_create(&threads[i], NULL, worker, jb) != 0)
            break;
        started++;
    }
    if (started == 0)
        worker(jb);
    if (cluster_size() > 1) {
        cluster_tiles ct = cluster_tiles_of(jb);
        watch w = {jb, pi, 0};
        if (cluster_serve_pass(&ct, &jb->next_tile, jb->target, jb->stop,
                               pi->tty ? watch_tick : NULL, &w) != SL_OK)
            atomic_store(&jb->status, SL_ERROR);
    } else if (pi->tty && started > 0) {
        watch_pass(jb, started, pi);
    }
    for (int i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
}

/* The next pass target: double the samples, but keep a pass within the time
 * left in the budget and the checkpoint interval, as the last pass's speed
 * predicts. The film does not depend on these sizes. */
static uint32_t next_target(const passes_job *jb, const render_options *o, double per_spp,
                            double elapsed)
{
    uint64_t step = jb->target;
    double limit = HUGE_VAL;
    if (o->time_budget > 0)
        limit = o->time_budget - elapsed;
    if (o->checkpoint && o->checkpoint_every > 0 && o->checkpoint_every < limit)
        limit = o->checkpoint_every;
    if (per_spp > 0 && isfinite(limit)) {
        double fit = floor(limit / per_spp);
        if (fit < (double)step)
            step = fit >= 1 ? (uint64_t)fit : 1;
    }
    uint64_t t = (uint64_t)jb->target + (step ? step : 1);
    return t > jb->policy.cap ? jb->policy.cap : (uint32_t)t;
}

void passes_counters(const passes_job *jb, const render_result *out, checkpoint_counters *c)
{
    c->seconds = out->seconds;
    c->samples = out->samples;
    c->rays = atomic_load(&jb->rays);
    c->shadow_rays = atomic_load(&jb->shadow_rays);
    c->zero_connections = atomic_load(&jb->zero_connections);
    c->paths = atomic_load(&jb->paths);
    c->dropped = out->film.dropped;
    for (int i = 0; i < INTEGRATOR_LENGTH_BINS; i++)
        c->length_hist[i] = atomic_load(&jb->length_hist[i]);
    c->pass_target = jb->target;
    c->passes = out->passes;
}

static sl_status write_checkpoint(const passes_job *jb, const render_options *o,
                                  const render_result *out)
{
    checkpoint_counters cc;
    passes_counters(jb, out, &cc);
    return checkpoint_write(o->checkpoint, jb->settings, jb->scene_hash, jb->film, jb->counts,
                            jb->done, &cc);
}

/* Restores the counters of a resumed render and sets the first pass's target. */
static void start(passes_job *jb, const render_options *o, const checkpoint_counters *prev,
                  render_result *out)
{
    atomic_store(&jb->status, SL_OK);
    atomic_store(&jb->rays, prev->rays);
    atomic_store(&jb->shadow_rays, prev->shadow_rays);
    atomic_store(&jb->zero_connections, prev->zero_connections);
    atomic_store(&jb->paths, prev->paths);
    for (int i = 0; i < INTEGRATOR_LENGTH_BINS; i++)
        atomic_store(&jb->length_hist[i], prev->length_hist[i]);
    size_t npix = (size_t)jb->film->width * (size_t)jb->film->height;
    unsigned long long pixels_done = 0;
    for (size_t i = 0; i < npix; i++)
        pixels_done += jb->done[i];
    atomic_store(&jb->pixels_done, pixels_done);
    jb->tiles_x = (jb->film->width + TILE - 1) / TILE;
    if (!jb->tile_list)
        jb->ntiles = jb->tiles_x * ((jb->film->height + TILE - 1) / TILE);
    out->samples = prev->samples;
    /* Light tracing: one light path per sample, over the whole film. */
    jb->film->splat_paths = out->samples;
    out->passes = prev->passes;
    const adaptive *pol = &jb->policy;
    /* A time budget or checkpoints need the first passes short, to learn
     * the speed and save early; adaptive sampling decides first at min_spp. Otherwise
     * the first pass takes a full run per pixel: passes of 1 to 8 samples
     * per pixel cost up to a fifth more per sample (the pixel's set-up and
     * its sampler table shared by fewer samples; docs/BENCHMARKS.md), and the
     * film does not depend on the pass sizes. */
    bool clocked = o->time_budget > 0 || o->checkpoint;
    jb->target = o->resume && prev->pass_target ? prev->pass_target
                 : pol->on                      ? pol->min_spp
                 : clocked                      ? 1u
                                                : RUN_MAX;
    if (jb->target > pol->cap)
        jb->target = pol->cap;
}

/* The result's statistics at the end of the session. */
static void finish(passes_job *jb, render_result *out)
{
    size_t npix = (size_t)jb->film->width * (size_t)jb->film->height;
    out->rays = atomic_load(&jb->rays);
    out->shadow_rays = atomic_load(&jb->shadow_rays);
    out->zero_connections = atomic_load(&jb->zero_connections);
    out->paths = atomic_load(&jb->paths);
    for (int i = 0; i < INTEGRATOR_LENGTH_BINS; i++)
        out->length_hist[i] = atomic_load(&jb->length_hist[i]);
    out->spp_min = UINT32_MAX;
    out->spp_cap = jb->policy.cap;
    for (size_t i = 0; i < npix; i++) {
        uint32_t c = out->counts[i];
        out->spp = c > out->spp ? c : out->spp;
        out->spp_min = c < out->spp_min ? c : out->spp_min;
        if (jb->policy.on && c >= jb->policy.cap)
            out->pixels_at_max++;
    }
}

sl_status passes_run(passes_job *jb, const render_options *o, const checkpoint_counters *prev,
                     render_result *out)
{
    start(jb, o, prev, out);
    size_t npix = (size_t)jb->film->width * (size_t)jb->film->height;
    int nthreads = o->threads > 0 ? o->threads : cpu_count();
    if (nthreads > jb->ntiles)
        nthreads = jb->ntiles;
    out->threads = nthreads > 0 ? nthreads : 1;
    /* Pixels done from the start (resumed, or another farm part's) are not part of the goal. */
    progress_info pi = {!o->quiet && isatty(2), now_seconds(), o->time_budget, 0,
                        (unsigned long long)(npix - atomic_load(&jb->pixels_done)) *
                            jb->policy.cap};
    double last_checkpoint = pi.t0, per_spp = 0;
    bool checkpointed = o->resume != NULL;
    /* MPI: every rank has set the frame up; rank 0 runs the passes, the others
     * render the tiles it hands out until it releases them. */
    int remote_threads = 0;
    bool reduce = false;
    if (cluster_size() > 1) {
        uint64_t frame_shape = checkpoint_hash(&jb->film->stride, sizeof jb->film->stride,
                                               (uint64_t)npix * 1000003u + (uint64_t)jb->ntiles);
        if (!cluster_frame_ok(true, frame_shape, nthreads, &remote_threads))
            atomic_store(&jb->status, error_msg("another MPI rank could not set the frame up"));
        else if (cluster_rank() > 0)
            reduce = remote_work(jb, nthreads);
    }
    while (cluster_rank() == 0 && atomic_load(&jb->status) == SL_OK) {
        if (*jb->stop || atomic_load(&jb->pixels_done) >= npix)
            break;
        if (o->time_budget > 0 && now_seconds() - pi.t0 >= o->time_budget)
            break;
        double tp = now_seconds();
        unsigned long long active = npix - atomic_load(&jb->pixels_done);
        pi.samples_before = out->samples;
        run_pass(jb, nthreads, &pi);
        unsigned long long n = atomic_load(&jb->samples_done);
        out->samples += n;
        jb->film->splat_paths = out->samples;
        out->passes++;
        double t = now_seconds();
        /* Seconds for one more sample in every active pixel. */
        if (n > 0 && !*jb->stop)
            per_spp = (t - tp) / (double)n * (double)active;
        if (atomic_load(&jb->status) != SL_OK || *jb->stop)
            break;
        if (jb->target < jb->policy.cap)
            jb->target = next_target(jb, o, per_spp, t - pi.t0);
        out->seconds = prev->seconds + (t - pi.t0);
        if (o->checkpoint && atomic_load(&jb->pixels_done) < npix &&
            t - last_checkpoint >= o->checkpoint_every) {
            if (sync_splats(jb) != SL_OK || write_checkpoint(jb, o, out) != SL_OK) {
                atomic_store(&jb->status, SL_ERROR);
                break;
            }
            last_checkpoint = now_seconds();
            checkpointed = true;
        }
    }
    double session = now_seconds() - pi.t0;
    bool interrupted = *jb->stop != 0 && atomic_load(&jb->pixels_done) < npix;
    if (cluster_size() > 1 && cluster_rank() == 0 && cluster_lost(NULL, NULL) < 0 &&
        atomic_load(&jb->status) == SL_OK) {
        /* Every tile is back: the other ranks' splats, then their release;
         * they exit with this rank's status. */
        interrupted = *jb->stop != 0 && atomic_load(&jb->pixels_done) < npix;
        if (sync_splats(jb) != SL_OK ||
            cluster_release(remote_threads, interrupted ? (int)*jb->stop : 0, jb->stop) != SL_OK)
            atomic_store(&jb->status, SL_ERROR);
        else
            reduce = true;
    }
    if (cluster_rank() == 0 && cluster_lost(NULL, NULL) >= 0)
        report_lost(jb, o, checkpointed);
    if (reduce)
        sum_over_ranks(jb, jb->film, o->quiet);
    out->seconds = prev->seconds + session;
    out->interrupted = interrupted;
    if (o->time_budget > 0 && session > o->time_budget)
        out->over_budget = session - o->time_budget;
    if (pi.tty) {
        progress(out->interrupted ? (double)out->samples / (double)pi.goal : 1.0, session);
        fputc('\n', stderr);
    }
    finish(jb, out);
    /* The final state, so that a finished or interrupted render can be resumed. */
    sl_status st = atomic_load(&jb->status);
    if (st == SL_OK && o->checkpoint && cluster_rank() == 0)
        st = write_checkpoint(jb, o, out);
    return st;
}
