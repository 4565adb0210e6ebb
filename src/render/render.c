#include "render/render.h"

#include <pmmintrin.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <xmmintrin.h>

#include "trace/accel.h"
#include "shading/camera.h"
#include "render/checkpoint.h"
#include "io/exr.h"
#include "render/integrator.h"
#include "layers/layer_names.h"
#include "io/pngio.h"
#include "render/partial.h"
#include "render/tiles.h"

#define TILE TILES_SIZE

render_options render_options_default(void)
{
    render_options o;
    memset(&o, 0, sizeof o);
    o.previews = true;
    o.checkpoint_every = 60;
    o.shadow.skip_prob = -1;
    o.shadow.max_skips = -1;
    o.shadow.split_lights = o.shadow.split_direct = o.shadow.single_file = -1;
    return o;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#define LENGTH_BINS CHECKPOINT_LENGTH_BINS

typedef struct job {
    const scene *s;
    integrator it;
    camera cam;
    sampler_desc sd;
    filter_desc filter;
    film *film;
    int x0, y0; /* crop offset */
    int tiles_x, ntiles;
    const int *tile_list; /* a farm part: the tiles to render (ntiles of them); NULL: all */
    uint32_t sample_base; /* a sample range: the index of a pixel's first sample */
    uint32_t *counts;     /* samples per pixel */
    uint8_t *done;        /* the pixel renders no more */
    uint32_t cap;         /* no pixel goes past this many samples */
    uint32_t target;      /* the pass brings active pixels up to this many */
    bool adaptive;
    double noise;
    uint32_t min_spp;
    int check_layers[1 + SL_MAX_CASTERS];
    int ncheck;
    volatile sig_atomic_t *stop;
    atomic_int next_tile;
    atomic_ullong samples_done; /* in this pass */
    atomic_ullong pixels_done;
    atomic_ullong rays, shadow_rays, zero_connections, paths;
    atomic_ullong length_hist[LENGTH_BINS];
    sl_status status;
} job;

/* A filter offset in pixels for u, and its weight: box and triangle are
 * sampled exactly (weight 1); the Gaussian uniformly, weighted. */
static float filter_offset(const filter_desc *f, float u, float radius)
{
    switch (f->kind) {
    case FILTER_BOX:
    case FILTER_GAUSSIAN:
        return (2 * u - 1) * radius;
    case FILTER_TRIANGLE:
        return u < 0.5f ? radius * (sqrtf(2 * u) - 1) : radius * (1 - sqrtf(2 - 2 * u));
    }
    return 0;
}

static float gaussian_1d(float x, float r, float alpha)
{
    return fmaxf(0.0f, expf(-alpha * x * x) - expf(-alpha * r * r));
}

/* Sample i of film pixel (x, y): a pure function of the settings and (x, y, i). */
static void render_sample(job *jb, int x, int y, uint32_t i, film_sample *fs, integrator_stats *st)
{
    int px = x + jb->x0, py = y + jb->y0;
    sampler smp;
    sampler_start(&smp, &jb->sd, px, py, i);
    rng skip;
    rng_seed(&skip, rng_hash4(jb->sd.seed, (uint64_t)px, (uint64_t)py, i), 0x5eedu);
    vec2 uf = sampler_2d(&smp);
    vec2 ul = sampler_2d(&smp);
    float dx = filter_offset(&jb->filter, uf.x, jb->filter.xwidth);
    float dy = filter_offset(&jb->filter, uf.y, jb->filter.ywidth);
    float fw = 1;
    if (jb->filter.kind == FILTER_GAUSSIAN)
        fw = gaussian_1d(dx, jb->filter.xwidth, jb->filter.alpha) *
             gaussian_1d(dy, jb->filter.ywidth, jb->filter.alpha);
    ray r;
    float cw = camera_ray(&jb->cam, (float)px + 0.5f + dx, (float)py + 0.5f + dy, ul, &r);
    if (fw > 0 && cw > 0)
        integrator_trace(&jb->it, r, cw, &smp, &skip, fs, st);
    film_commit(jb->film, x, y, fw, fs);
}

/* Adaptive decisions happen once a pixel has exactly one of these counts:
 * min_spp, then 25% more each time. The smallest one above n. */
static uint32_t next_decision(uint32_t min_spp, uint32_t n)
{
    uint64_t b = min_spp;
    while (b <= n)
        b += b / 4 > 1 ? b / 4 : 1;
    return b > UINT32_MAX ? UINT32_MAX : (uint32_t)b;
}

/* The pixel's image and each of its shadow layers are under the target
 * noise. A shadow layer's error is taken relative to the unshadowed value
 * |I| + |S| (what a composite I + kS can show): in an umbra that is the
 * layer's own relative error, while a faint layer in a bright pixel (rare
 * paths, often unseen in the first samples) does not hold the pixel forever. */
static bool converged(const job *jb, int x, int y, uint32_t n)
{
    double main_mean, se = film_standard_error(jb->film, 0, x, y, n, &main_mean);
    if (main_mean > 0 && se > jb->noise * main_mean)
        return false;
    for (int k = 1; k < jb->ncheck; k++) {
        double mean;
        se = film_standard_error(jb->film, jb->check_layers[k], x, y, n, &mean);
        if (mean > 0 && se > jb->noise * (mean + main_mean))
            return false;
    }
    return true;
}

/* Brings pixel (x, y) up to the pass target, deciding at the fixed counts.
 * A stop request is honoured between samples. Returns the samples taken. */
static uint32_t render_pixel(job *jb, int x, int y, film_sample *fs, integrator_stats *st)
{
    size_t idx = (size_t)y * (size_t)jb->film->width + (size_t)x;
    if (jb->done[idx])
        return 0;
    uint32_t c0 = jb->counts[idx], c = c0;
    uint32_t limit = jb->target < jb->cap ? jb->target : jb->cap;
    uint32_t decide = jb->adaptive ? next_decision(jb->min_spp, c) : UINT32_MAX;
    bool done = false;
    while (c < limit && !*jb->stop) {
        render_sample(jb, x, y, jb->sample_base + c, fs, st);
        c++;
        if (c == decide) {
            if (converged(jb, x, y, c)) {
                done = true;
                break;
            }
            decide = next_decision(jb->min_spp, c);
        }
    }
    if (done || c >= jb->cap) {
        jb->done[idx] = 1;
        atomic_fetch_add(&jb->pixels_done, 1);
    }
    jb->counts[idx] = c;
    return c - c0;
}

static void *worker(void *arg)
{
    job *jb = arg;
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    film_sample fs;
    if (film_sample_init(&fs, jb->film) != SL_OK) {
        jb->status = SL_ERROR;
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
                n += render_pixel(jb, x, y, &fs, &st);
        atomic_fetch_add(&jb->samples_done, n);
    }
    atomic_fetch_add(&jb->rays, st.rays + st.shadow_rays);
    atomic_fetch_add(&jb->shadow_rays, st.shadow_rays);
    atomic_fetch_add(&jb->zero_connections, st.zero_connections);
    atomic_fetch_add(&jb->paths, st.paths);
    for (int i = 0; i < LENGTH_BINS && i < (int)(sizeof st.length_hist / sizeof st.length_hist[0]);
         i++)
        atomic_fetch_add(&jb->length_hist[i], st.length_hist[i]);
    film_sample_free(&fs);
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

static const char *sampler_name(sampler_kind k)
{
    switch (k) {
    case SAMPLER_RANDOM:
        return "random";
    case SAMPLER_STRATIFIED:
        return "stratified";
    case SAMPLER_HALTON:
        return "halton";
    case SAMPLER_SOBOL:
        return "sobol";
    }
    return "?";
}

/* Everything that decides the samples' values and the adaptive decisions,
 * one "key value" line each, for checkpoints (the scene text is hashed
 * apart). Threads, time budgets and checkpoint intervals are not in it. */
static char *settings_text(const scene *s, const render_options *o, const render_result *r,
                           const job *jb)
{
    char *text = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&text, &len);
    if (!m)
        return NULL;
    const film *f = &r->film;
    fprintf(m, "format 1\nresolution %d %d\nwindow %d %d %d %d\nseed %llu\n", r->full_w, r->full_h,
            r->x0, r->y0, f->width, f->height, (unsigned long long)jb->sd.seed);
    fprintf(m, "sampler %s\nspp %u\nstrata %d %d %d\n", sampler_name(jb->sd.kind), jb->sd.spp,
            jb->sd.xsamples, jb->sd.ysamples, (int)jb->sd.jitter);
    fprintf(m, "filter %d %a %a %a\n", (int)jb->filter.kind, (double)jb->filter.xwidth,
            (double)jb->filter.ywidth, (double)jb->filter.alpha);
    fprintf(m, "integrator %d maxdepth %d rrthreshold %a\n", (int)s->integrator.kind,
            s->integrator.maxdepth, (double)s->integrator.rrthreshold);
    const char *mode = o->plain ? "plain" : o->shadow.reference ? o->shadow.reference : "layers";
    fprintf(m, "mode %s\n", mode);
    if (r->has_shadow) {
        const shadow_config *c = &r->shadow;
        fprintf(m, "skip %a %s max-skips %d noselfshadow %llx\n", (double)c->skip_prob,
                c->skip_both ? "both" : "random", c->max_skips, (unsigned long long)c->noself);
        fprintf(m, "caster-of-objects");
        for (int i = 0; i < s->nobjects; i++)
            fprintf(m, " %d", c->object_caster[i]);
        fprintf(m, "\ncatcher-objects ");
        for (int i = 0; i < s->nobjects; i++)
            fputc(c->object_catcher[i] ? '1' : '0', m);
        fputc('\n', m);
    }
    fprintf(m, "squares %d\nlayers %d\n", (int)f->squares, f->nlayers);
    for (int l = 0; l < f->nlayers; l++)
        fprintf(m, "layer \"%s\"\n", f->names[l]);
    if (jb->adaptive)
        fprintf(m, "adaptive noise %a min-spp %u max-spp %u\n", jb->noise, jb->min_spp, jb->cap);
    else
        fprintf(m, "adaptive off\n");
    if (fclose(m) != 0) {
        free(text);
        return NULL;
    }
    return text;
}

static uint64_t scene_hash(const scene *s)
{
    uint64_t h;
    if (s->path && checkpoint_hash_file(s->path, &h))
        return h;
    /* A scene from a string: its name only. */
    const char *p = s->path ? s->path : "";
    return checkpoint_hash(p, strlen(p), CHECKPOINT_HASH_INIT ^ 1);
}

static void counters_from(const job *jb, const render_result *out, uint32_t target,
                          checkpoint_counters *c)
{
    c->seconds = out->seconds;
    c->samples = out->samples;
    c->rays = atomic_load(&jb->rays);
    c->shadow_rays = atomic_load(&jb->shadow_rays);
    c->zero_connections = atomic_load(&jb->zero_connections);
    c->paths = atomic_load(&jb->paths);
    c->dropped = out->film.dropped;
    for (int i = 0; i < LENGTH_BINS; i++)
        c->length_hist[i] = atomic_load(&jb->length_hist[i]);
    c->pass_target = target;
    c->passes = out->passes;
}

static volatile sig_atomic_t never_stop; /* never set */

/* One pass: every active pixel up to jb->target, over the threads. */
static void run_pass(job *jb, int nthreads, bool tty, double t0, double budget,
                     unsigned long long samples_before, unsigned long long total_goal)
{
    atomic_store(&jb->next_tile, 0);
    atomic_store(&jb->samples_done, 0);
    pthread_t threads[1024];
    int started = 0;
    for (int i = 0; i < nthreads && i < 1024; i++) {
        if (pthread_create(&threads[i], NULL, worker, jb) != 0)
            break;
        started++;
    }
    if (started == 0)
        worker(jb);
    if (tty && started > 0) {
        size_t npix = (size_t)jb->film->width * (size_t)jb->film->height;
        double shown = 0;
        while (atomic_load(&jb->next_tile) < jb->ntiles + started && !*jb->stop) {
            struct timespec ts = {0, 20 * 1000 * 1000};
            nanosleep(&ts, NULL);
            double el = now_seconds() - t0, frac;
            if (el - shown < 0.25)
                continue;
            shown = el;
            if (budget > 0)
                frac = el / budget;
            else if (jb->adaptive)
                frac = (double)atomic_load(&jb->pixels_done) / (double)npix;
            else
                frac =
                    (double)(samples_before + atomic_load(&jb->samples_done)) / (double)total_goal;
            progress(frac, el);
        }
    }
    for (int i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
}

/* The next pass target: double the samples, but keep a pass within the time
 * left in the budget and the checkpoint interval, as the last pass's speed
 * predicts. The film does not depend on these sizes. */
static uint32_t next_target(const job *jb, const render_options *o, double per_spp, double elapsed)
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
    return t > jb->cap ? jb->cap : (uint32_t)t;
}

/* A farm part or sample range: the fingerprint of what parts to merge share,
 * the part and range added to the checkpoint's settings, the part's tiles
 * (*tiles, for the caller to free), the other pixels marked done. */
static sl_status farm_setup(job *jb, const render_options *o, render_result *out, char **settings,
                            uint64_t shash, int **tiles)
{
    out->fingerprint = checkpoint_hash(*settings, strlen(*settings), shash);
    out->pattern_spp = jb->sd.spp;
    if (o->sample_end > 0) {
        if (jb->adaptive)
            return error_msg("--sample-range does not go with adaptive sampling");
        if (o->sample_end > jb->sd.spp || o->sample_begin >= o->sample_end)
            return error_msg("--sample-range %u:%u is not within the %u samples per pixel",
                             o->sample_begin, o->sample_end, jb->sd.spp);
        jb->sample_base = o->sample_begin;
        jb->cap = o->sample_end - o->sample_begin;
    }
    size_t len = strlen(*settings);
    char *more = realloc(*settings, len + 128);
    if (!more)
        return error_msg("out of memory");
    snprintf(more + len, 128, "part %d %d\nsamples %u %u\n", o->part, o->nparts, o->sample_begin,
             o->sample_end);
    *settings = more;
    if (o->nparts <= 0)
        return SL_OK;
    const film *f = &out->film;
    int n;
    if (tiles_of_part(tiles_count(f->width, f->height), o->part, o->nparts, tiles, &n) != SL_OK)
        return SL_ERROR;
    if (n == 0)
        return error_msg("part %d/%d has no tiles: the frame has only %d", o->part, o->nparts,
                         tiles_count(f->width, f->height));
    jb->tile_list = *tiles;
    jb->ntiles = n;
    /* Pixels of other parts are done from the start. */
    uint8_t *mine = calloc((size_t)f->width * (size_t)f->height, 1);
    if (!mine)
        return error_msg("out of memory");
    for (int i = 0; i < n; i++) {
        int x0, y0, x1, y1;
        tiles_rect(f->width, f->height, (*tiles)[i], &x0, &y0, &x1, &y1);
        for (int y = y0; y < y1; y++)
            for (int x = x0; x < x1; x++)
                mine[(size_t)y * (size_t)f->width + (size_t)x] = 1;
    }
    for (size_t i = 0; i < (size_t)f->width * (size_t)f->height; i++)
        if (!mine[i])
            jb->done[i] = 1;
    free(mine);
    return SL_OK;
}

sl_status render_scene(const scene *s, const render_options *o, render_result *out)
{
    memset(out, 0, sizeof *out);
    int W = o->width > 0 ? o->width : s->film.xres;
    int H = o->height > 0 ? o->height : s->film.yres;
    /* One of the two given: the other follows the film's aspect ratio. */
    if (o->width > 0 && o->height <= 0)
        H = (int)fmax(1.0, floor((double)W * s->film.yres / s->film.xres + 0.5));
    else if (o->height > 0 && o->width <= 0)
        W = (int)fmax(1.0, floor((double)H * s->film.xres / s->film.yres + 0.5));
    /* pbrt-v3's crop: pixels [ceil(W*x0), ceil(W*x1)). */
    int x0 = (int)ceilf((float)W * s->film.crop[0]), x1 = (int)ceilf((float)W * s->film.crop[1]);
    int y0 = (int)ceilf((float)H * s->film.crop[2]), y1 = (int)ceilf((float)H * s->film.crop[3]);
    if (x1 <= x0 || y1 <= y0)
        return error_msg("the crop window leaves no pixels");

    job *jb = calloc(1, sizeof *jb);
    if (!jb)
        return error_msg("out of memory");
    jb->s = s;
    jb->sd = s->sampler;
    jb->adaptive = o->target_noise > 0;
    if (jb->adaptive) {
        jb->noise = (double)o->target_noise;
        jb->min_spp = o->min_spp > 0 ? (uint32_t)o->min_spp : 16u;
        jb->cap = o->max_spp > 0 ? (uint32_t)o->max_spp : o->spp > 0 ? (uint32_t)o->spp : 1024u;
        if (jb->min_spp > jb->cap)
            jb->min_spp = jb->cap;
        sampler_desc_set_spp(&jb->sd, jb->cap);
    } else {
        if (o->spp > 0)
            sampler_desc_set_spp(&jb->sd, (uint32_t)o->spp);
        /* A time budget alone renders as long as it lasts; with --spp, at most that. */
        jb->cap = o->time_budget > 0 && o->spp <= 0 ? 1u << 24 : (jb->sd.spp ? jb->sd.spp : 1);
    }
    jb->sd.seed = o->seed;
    jb->filter = s->filter;
    jb->stop = o->stop ? o->stop : &never_stop;
    camera_init(&jb->cam, &s->camera, W, H);
    jb->x0 = x0;
    jb->y0 = y0;
    out->x0 = x0, out->y0 = y0, out->full_w = W, out->full_h = H;
    out->adaptive = jb->adaptive;

    sl_status st = film_init(&out->film, x1 - x0, y1 - y0, o->squares || jb->adaptive);
    bool want_shadow = !o->plain;
    if (st == SL_OK && want_shadow) {
        st = shadow_config_init(&out->shadow, s, &o->shadow);
        out->has_shadow = true;
        if (st == SL_OK)
            st = shadow_config_add_layers(&out->shadow, &out->film);
    }
    if (st == SL_OK)
        st = film_allocate(&out->film);
    size_t npix = (size_t)out->film.width * (size_t)out->film.height;
    if (st == SL_OK) {
        out->counts = calloc(npix, sizeof *out->counts);
        jb->done = calloc(npix, 1);
        if (!out->counts || !jb->done)
            st = error_msg("out of memory");
    }
    jb->counts = out->counts;
    jb->check_layers[jb->ncheck++] = 0;
    if (st == SL_OK && out->has_shadow && out->shadow.reference == REFERENCE_NONE)
        for (int c = 0; c < out->shadow.ncasters; c++)
            jb->check_layers[jb->ncheck++] = out->shadow.layer_shadow[c];

    /* The checkpoint is checked before anything is rendered or written. */
    char *settings = NULL;
    uint64_t shash = 0;
    checkpoint_counters prev;
    memset(&prev, 0, sizeof prev);
    bool farm = o->nparts > 0 || o->sample_end > 0;
    if (st == SL_OK && (o->checkpoint || o->resume || farm)) {
        settings = settings_text(s, o, out, jb);
        shash = scene_hash(s);
        if (!settings)
            st = error_msg("out of memory");
    }
    int *part_tiles = NULL;
    if (st == SL_OK && farm)
        st = farm_setup(jb, o, out, &settings, shash, &part_tiles);
    if (st == SL_OK && o->resume)
        st = checkpoint_read(o->resume, settings, shash, &out->film, out->counts, jb->done, &prev);
    accel *a = NULL;
    if (st == SL_OK)
        st = accel_build(s, &a);
    if (st != SL_OK) {
        free(settings);
        free(part_tiles);
        free(jb->done);
        free(jb);
        render_result_free(out);
        return SL_ERROR;
    }
    jb->film = &out->film;
    jb->it.s = s;
    jb->it.a = a;
    /* Without casters the bookkeeping has nothing to do: keep it out entirely. */
    jb->it.shadow = out->has_shadow && out->shadow.ncasters > 0 ? &out->shadow : NULL;
    jb->it.maxdepth = s->integrator.maxdepth;
    jb->it.rrthreshold = s->integrator.rrthreshold;
    jb->it.direct_only = s->integrator.kind == INTEGRATOR_DIRECT;
    jb->it.pixel_spread = jb->cam.tan_half * (jb->cam.screen[3] - jb->cam.screen[2]) / (float)H;
    jb->tiles_x = (out->film.width + TILE - 1) / TILE;
    if (!jb->tile_list)
        jb->ntiles = jb->tiles_x * ((out->film.height + TILE - 1) / TILE);
    jb->status = SL_OK;
    atomic_store(&jb->rays, prev.rays);
    atomic_store(&jb->shadow_rays, prev.shadow_rays);
    atomic_store(&jb->zero_connections, prev.zero_connections);
    atomic_store(&jb->paths, prev.paths);
    for (int i = 0; i < LENGTH_BINS; i++)
        atomic_store(&jb->length_hist[i], prev.length_hist[i]);
    unsigned long long pixels_done = 0;
    for (size_t i = 0; i < npix; i++)
        pixels_done += jb->done[i];
    atomic_store(&jb->pixels_done, pixels_done);
    out->samples = prev.samples;
    out->passes = prev.passes;
    jb->target = o->resume && prev.pass_target ? prev.pass_target : jb->adaptive ? jb->min_spp : 1u;
    if (jb->target > jb->cap)
        jb->target = jb->cap;

    int nthreads = o->threads > 0 ? o->threads : cpu_count();
    if (nthreads > jb->ntiles)
        nthreads = jb->ntiles;
    bool tty = !o->quiet && isatty(2);
    unsigned long long goal = (unsigned long long)(npix - pixels_done) * jb->cap;
    double t0 = now_seconds(), last_checkpoint = t0, per_spp = 0;
    for (;;) {
        if (*jb->stop || atomic_load(&jb->pixels_done) >= npix)
            break;
        if (o->time_budget > 0 && now_seconds() - t0 >= o->time_budget)
            break;
        double tp = now_seconds();
        unsigned long long active = npix - atomic_load(&jb->pixels_done);
        run_pass(jb, nthreads, tty, t0, o->time_budget, out->samples, goal);
        unsigned long long n = atomic_load(&jb->samples_done);
        out->samples += n;
        out->passes++;
        double t = now_seconds();
        /* Seconds for one more sample in every active pixel. */
        if (n > 0 && !*jb->stop)
            per_spp = (t - tp) / (double)n * (double)active;
        if (jb->status != SL_OK || *jb->stop)
            break;
        if (jb->target < jb->cap)
            jb->target = next_target(jb, o, per_spp, t - t0);
        out->seconds = prev.seconds + (t - t0);
        if (o->checkpoint && atomic_load(&jb->pixels_done) < npix &&
            t - last_checkpoint >= o->checkpoint_every) {
            checkpoint_counters cc;
            counters_from(jb, out, jb->target, &cc);
            if (checkpoint_write(o->checkpoint, settings, shash, &out->film, out->counts, jb->done,
                                 &cc) != SL_OK) {
                jb->status = SL_ERROR;
                break;
            }
            last_checkpoint = now_seconds();
        }
    }
    double session = now_seconds() - t0;
    out->seconds = prev.seconds + session;
    out->interrupted = *jb->stop != 0 && atomic_load(&jb->pixels_done) < npix;
    if (o->time_budget > 0 && session > o->time_budget)
        out->over_budget = session - o->time_budget;
    if (tty) {
        progress(out->interrupted ? (double)out->samples / (double)goal : 1.0, session);
        fputc('\n', stderr);
    }
    out->rays = atomic_load(&jb->rays);
    out->shadow_rays = atomic_load(&jb->shadow_rays);
    out->zero_connections = atomic_load(&jb->zero_connections);
    out->paths = atomic_load(&jb->paths);
    for (int i = 0; i < LENGTH_BINS; i++)
        out->length_hist[i] = atomic_load(&jb->length_hist[i]);
    out->spp_min = UINT32_MAX;
    for (size_t i = 0; i < npix; i++) {
        uint32_t c = out->counts[i];
        out->spp = c > out->spp ? c : out->spp;
        out->spp_min = c < out->spp_min ? c : out->spp_min;
        if (jb->adaptive && c >= jb->cap)
            out->pixels_at_max++;
    }
    /* The final state, so that a finished or interrupted render can be resumed. */
    st = jb->status;
    if (st == SL_OK && o->checkpoint) {
        checkpoint_counters cc;
        counters_from(jb, out, jb->target, &cc);
        st = checkpoint_write(o->checkpoint, settings, shash, &out->film, out->counts, jb->done,
                              &cc);
    }
    free(settings);
    free(part_tiles);
    accel_free(a);
    if (!o->quiet) {
        double secs = out->seconds > 0 ? out->seconds : 1e-9;
        char spp[128];
        if (out->spp_min == out->spp)
            snprintf(spp, sizeof spp, "%u spp", out->spp);
        else
            snprintf(spp, sizeof spp, "%.1f spp on average (%u to %u)",
                     (double)out->samples / (double)npix, out->spp_min, out->spp);
        fprintf(stderr,
                "rendered %dx%d at %s with %d threads in %.2f s: %.3f M samples/s, %.3f M rays/s, "
                "%.1f%% of %llu light connections reach no layer\n",
                out->film.width, out->film.height, spp, nthreads > 0 ? nthreads : 1, secs,
                (double)out->samples / secs * 1e-6, (double)out->rays / secs * 1e-6,
                out->shadow_rays ? 100.0 * (double)out->zero_connections / (double)out->shadow_rays
                                 : 0.0,
                out->shadow_rays);
        if (o->time_budget > 0)
            fprintf(stderr, "time budget %.2f s: %d passes, the last finished %.2f s late\n",
                    o->time_budget, out->passes, out->over_budget);
        if (jb->adaptive)
            fprintf(stderr,
                    "adaptive: target noise %g, %llu samples (uniform at %u spp: %llu), %llu "
                    "pixels stopped at --max-spp %u\n",
                    jb->noise, out->samples, out->spp, (unsigned long long)npix * out->spp,
                    out->pixels_at_max, jb->cap);
    }
    if (out->film.dropped && !o->quiet)
        fprintf(stderr, "warning: %llu samples with NaN or infinite values were dropped\n",
                out->film.dropped);
    free(jb->done);
    free(jb);
    if (st != SL_OK)
        render_result_free(out);
    return st;
}

void render_result_free(render_result *r)
{
    film_free(&r->film);
    free(r->counts);
    if (r->has_shadow)
        shadow_config_free(&r->shadow);
    memset(r, 0, sizeof *r);
}

void render_default_output(const scene *s, char *buf, size_t n)
{
    const char *name = s->film.filename ? s->film.filename : "pbrt.exr";
    const char *base = strrchr(name, '/');
    base = base ? base + 1 : name;
    snprintf(buf, n, "%s", base);
    char *dot = strrchr(buf, '.');
    if (dot)
        *dot = '\0';
    size_t len = strlen(buf);
    snprintf(buf + len, n - len, ".exr");
}

/* path without its .exr extension, plus suffix. */
static void sibling(const char *path, const char *suffix, char *buf, size_t n)
{
    snprintf(buf, n, "%s", path);
    size_t len = strlen(buf);
    if (len > 4 && strcmp(buf + len - 4, ".exr") == 0)
        buf[len - 4] = '\0';
    len = strlen(buf);
    snprintf(buf + len, n - len, "%s", suffix);
}

/* A farm part's partial EXR (render/partial): the sums of the pixels it holds. */
static sl_status write_partial(const render_options *o, const render_result *r,
                               const float *main_rgb, const exr_attr *attrs, int nattrs,
                               const char *path)
{
    const film *f = &r->film;
    size_t npix = (size_t)f->width * (size_t)f->height;
    uint8_t *held = malloc(npix);
    int *tiles = NULL, n = 0;
    if (!held)
        return error_msg("out of memory");
    memset(held, o->nparts > 0 ? 0 : 1, npix);
    if (o->nparts > 0 &&
        tiles_of_part(tiles_count(f->width, f->height), o->part, o->nparts, &tiles, &n) != SL_OK) {
        free(held);
        return SL_ERROR;
    }
    for (int i = 0; i < n; i++) {
        int x0, y0, x1, y1;
        tiles_rect(f->width, f->height, tiles[i], &x0, &y0, &x1, &y1);
        for (int y = y0; y < y1; y++)
            memset(held + (size_t)y * (size_t)f->width + (size_t)x0, 1, (size_t)(x1 - x0));
    }
    partial_info pi = {o->part,        o->nparts,      o->sample_begin, o->sample_end,
                       r->pattern_spp, r->fingerprint, r->interrupted,  r->adaptive};
    sl_status st = partial_write(path, f, r->counts, held, main_rgb, attrs, nattrs, &pi);
    free(tiles);
    free(held);
    return st;
}

sl_status render_write(const scene *s, const render_options *o, const render_result *r,
                       const char *path)
{
    const film *f = &r->film;
    size_t npix = (size_t)f->width * (size_t)f->height;
    /* Pixels with different sample counts: say how many each has. */
    bool with_samples = r->counts && (r->adaptive || r->interrupted || r->spp_min != r->spp);
    const char *samples_channel = layer_names_samples_channel(o->shadow.channel_names);
    float *pixels = malloc(npix * (3 * (size_t)f->nlayers + 1) * sizeof(float));
    exr_layer *layers = calloc((size_t)f->nlayers + 1, sizeof *layers);
    if (!pixels || !layers) {
        free(pixels);
        free(layers);
        return error_msg("out of memory");
    }
    for (int l = 0; l < f->nlayers; l++) {
        float *px = pixels + (size_t)l * npix * 3;
        film_resolve(f, l, px);
        layers[l] = (exr_layer){f->names[l], 3, px};
    }
    int nlayers = f->nlayers;
    if (with_samples) {
        float *px = pixels + (size_t)f->nlayers * npix * 3;
        for (size_t i = 0; i < npix; i++)
            px[i] = (float)r->counts[i];
        layers[nlayers++] = (exr_layer){samples_channel, 1, px};
    }
    char casters[4096] = "", catchers[4096] = "";
    if (r->has_shadow) {
        const shadow_config *c = &r->shadow;
        size_t off = 0;
        for (int i = 0; i < c->ncasters && off < sizeof casters - 300; i++)
            off += (size_t)snprintf(casters + off, sizeof casters - off, "%s%s", i ? "," : "",
                                    c->caster_names[i]);
        off = 0;
        if (c->all_catchers)
            snprintf(catchers, sizeof catchers, "*");
        else
            for (int i = 0; i < s->nobjects && off < sizeof catchers - 300; i++)
                if (c->object_catcher[i])
                    off += (size_t)snprintf(catchers + off, sizeof catchers - off, "%s%s",
                                            off ? "," : "", s->objects[i]);
    }
    const char *mode = o->plain ? "plain" : o->shadow.reference ? o->shadow.reference : "layers";
    exr_attr attrs[] = {
        {"software", EXR_ATTR_STRING, "shadowlayers", 0, 0},
        {"shadowlayers.scene", EXR_ATTR_STRING, s->path, 0, 0},
        {"shadowlayers.mode", EXR_ATTR_STRING, mode, 0, 0},
        {"shadowlayers.spp", EXR_ATTR_INT, NULL, (int)r->spp, 0},
        {"shadowlayers.seed", EXR_ATTR_INT, NULL, (int)o->seed, 0},
        {"shadowlayers.sampler", EXR_ATTR_STRING, sampler_name(s->sampler.kind), 0, 0},
        {"shadowlayers.maxdepth", EXR_ATTR_INT, NULL, s->integrator.maxdepth, 0},
        {"shadowlayers.seconds", EXR_ATTR_FLOAT, NULL, 0, (float)r->seconds},
        {"shadowlayers.samples", EXR_ATTR_FLOAT, NULL, 0, (float)r->samples},
        {"shadowlayers.droppedSamples", EXR_ATTR_INT, NULL, (int)f->dropped, 0},
        {"shadowlayers.casters", EXR_ATTR_STRING, casters, 0, 0},
        {"shadowlayers.catchers", EXR_ATTR_STRING, catchers, 0, 0},
        {"shadowlayers.skipProbability", EXR_ATTR_FLOAT, NULL, 0,
         r->has_shadow ? r->shadow.skip_prob : 0},
        {"shadowlayers.skipMode", EXR_ATTR_STRING,
         r->has_shadow && r->shadow.skip_both ? "both" : "random", 0, 0},
        {"shadowlayers.sppMin", EXR_ATTR_INT, NULL, (int)r->spp_min, 0},
        {"shadowlayers.interrupted", EXR_ATTR_INT, NULL, (int)r->interrupted, 0},
        {"shadowlayers.targetNoise", EXR_ATTR_FLOAT, NULL, 0, r->adaptive ? o->target_noise : 0},
        {LAYER_NAMES_ATTR, EXR_ATTR_STRING, layer_names_scheme_name(o->shadow.channel_names), 0, 0},
    };
    int nattrs = (int)(sizeof attrs / sizeof attrs[0]);
    sl_status st = SL_OK;
    bool single = !r->has_shadow || r->shadow.single_file;
    if (o->nparts > 0 || o->sample_end > 0) {
        st = write_partial(o, r, layers[0].pixels, attrs, nattrs, path);
        free(pixels);
        free(layers);
        return st;
    }
    if (single) {
        st = exr_write(path, f->width, f->height, layers, nlayers, attrs, nattrs);
    } else {
        for (int l = 0; l < f->nlayers && st == SL_OK; l++) {
            char p[8192], suffix[600];
            snprintf(suffix, sizeof suffix, "%s%s.exr", l ? "." : "", f->names[l]);
            sibling(path, suffix, p, sizeof p);
            exr_layer one[2] = {{"", 3, layers[l].pixels}, {samples_channel, 1, NULL}};
            if (with_samples)
                one[1].pixels = layers[f->nlayers].pixels;
            st = exr_write(p, f->width, f->height, one, with_samples ? 2 : 1, attrs, nattrs);
        }
    }
    if (st == SL_OK && o->previews) {
        for (int l = 0; l < f->nlayers && st == SL_OK; l++) {
            char p[8192], suffix[600];
            snprintf(suffix, sizeof suffix, "%s%s.png", l ? "." : "", f->names[l]);
            sibling(path, suffix, p, sizeof p);
            st = pngio_write_preview(p, f->width, f->height, layers[l].pixels, 0.0f);
        }
    }
    free(pixels);
    free(layers);
    return st;
}
