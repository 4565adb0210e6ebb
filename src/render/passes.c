#include "render/passes.h"

#include <math.h>
#include <pmmintrin.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <xmmintrin.h>

#include "render/tiles.h"
#include "shading/filter.h"

#define TILE TILES_SIZE

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Sample i of film pixel (x, y): a pure function of the settings and (x, y, i). */
static void render_sample(passes_job *jb, int x, int y, uint32_t i, film_sample *fs,
                          bdpt_scratch *bs, integrator_stats *st)
{
    int px = x + jb->x0, py = y + jb->y0;
    sampler smp;
    sampler_start(&smp, &jb->sd, px, py, i);
    rng skip;
    rng_seed(&skip, rng_hash4(jb->sd.seed, (uint64_t)px, (uint64_t)py, i), 0x5eedu);
    vec2 uf = sampler_2d(&smp);
    vec2 ul = sampler_2d(&smp);
    float dx, dy;
    float fw = filter_sample(&jb->filter, uf, &dx, &dy);
    ray r;
    float cw = camera_ray(&jb->cam, (float)px + 0.5f + dx, (float)py + 0.5f + dy, ul, &r);
    if (fw > 0 && cw > 0 && jb->bidirectional)
        bdpt_trace(&jb->bd, r, cw, &smp, fs, bs, st);
    else if (fw > 0 && cw > 0)
        integrator_trace(&jb->it, r, cw, &smp, &skip, fs, st);
    film_commit(jb->film, x, y, fw, fs);
}

/* Brings pixel (x, y) up to the pass target, deciding at the fixed counts.
 * A stop request is honoured between samples. Returns the samples taken. */
static uint32_t render_pixel(passes_job *jb, int x, int y, film_sample *fs, bdpt_scratch *bs,
                             integrator_stats *st)
{
    const adaptive *pol = &jb->policy;
    size_t idx = (size_t)y * (size_t)jb->film->width + (size_t)x;
    if (jb->done[idx])
        return 0;
    uint32_t c0 = jb->counts[idx], c = c0;
    uint32_t limit = jb->target < pol->cap ? jb->target : pol->cap;
    uint32_t decide = pol->on ? adaptive_next_decision(pol, c) : UINT32_MAX;
    bool done = false;
    while (c < limit && !*jb->stop) {
        render_sample(jb, x, y, jb->sample_base + c, fs, bs, st);
        c++;
        if (c == decide) {
            if (adaptive_converged(pol, jb->film, x, y, c)) {
                done = true;
                break;
            }
            decide = adaptive_next_decision(pol, c);
        }
    }
    if (done || c >= pol->cap) {
        jb->done[idx] = 1;
        atomic_fetch_add(&jb->pixels_done, 1);
    }
    jb->counts[idx] = c;
    return c - c0;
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
            for (int x = tx; x < xe; x++)
                n += render_pixel(jb, x, y, &fs, &bs, &st);
        atomic_fetch_add(&jb->samples_done, n);
    }
    add_stats(jb, &st);
    film_sample_free(&fs);
    bdpt_scratch_free(&bs);
    return NULL;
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

/* Redraws the bar every quarter second until the threads have taken every tile. */
static void watch_pass(passes_job *jb, int started, const progress_info *pi)
{
    size_t npix = (size_t)jb->film->width * (size_t)jb->film->height;
    double shown = 0;
    while (atomic_load(&jb->next_tile) < jb->ntiles + started && !*jb->stop) {
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
        double el = now_seconds() - pi->t0, frac;
        if (el - shown < 0.25)
            continue;
        shown = el;
        if (pi->budget > 0)
            frac = el / pi->budget;
        else if (jb->policy.on)
            frac = (double)atomic_load(&jb->pixels_done) / (double)npix;
        else
            frac = (double)(pi->samples_before + atomic_load(&jb->samples_done)) / (double)pi->goal;
        progress(frac, el);
    }
}

/* One pass: every active pixel up to jb->target, over the threads. */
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
    if (pi->tty && started > 0)
        watch_pass(jb, started, pi);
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
    jb->target = o->resume && prev->pass_target ? prev->pass_target : pol->on ? pol->min_spp : 1u;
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
    for (;;) {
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
            if (write_checkpoint(jb, o, out) != SL_OK) {
                atomic_store(&jb->status, SL_ERROR);
                break;
            }
            last_checkpoint = now_seconds();
        }
    }
    double session = now_seconds() - pi.t0;
    out->seconds = prev->seconds + session;
    out->interrupted = *jb->stop != 0 && atomic_load(&jb->pixels_done) < npix;
    if (o->time_budget > 0 && session > o->time_budget)
        out->over_budget = session - o->time_budget;
    if (pi.tty) {
        progress(out->interrupted ? (double)out->samples / (double)pi.goal : 1.0, session);
        fputc('\n', stderr);
    }
    finish(jb, out);
    /* The final state, so that a finished or interrupted render can be resumed. */
    sl_status st = atomic_load(&jb->status);
    if (st == SL_OK && o->checkpoint)
        st = write_checkpoint(jb, o, out);
    return st;
}
