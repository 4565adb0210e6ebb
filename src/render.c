#include "render.h"

#include <pmmintrin.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <xmmintrin.h>

#include "accel.h"
#include "camera.h"
#include "exr.h"
#include "integrator.h"
#include "pngio.h"

#define TILE 16

render_options render_options_default(void)
{
    render_options o;
    memset(&o, 0, sizeof o);
    o.previews = true;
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

typedef struct job {
    const scene *s;
    integrator it;
    camera cam;
    sampler_desc sd;
    filter_desc filter;
    film *film;
    int x0, y0; /* crop offset */
    int tiles_x, ntiles;
    atomic_int next_tile;
    atomic_ullong samples_done;
    atomic_ullong rays, shadow_rays, zero_connections, paths;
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

static void render_pixel(job *jb, int x, int y, film_sample *fs, integrator_stats *st)
{
    int px = x + jb->x0, py = y + jb->y0;
    for (uint32_t i = 0; i < jb->sd.spp; i++) {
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
    integrator_stats st = {0};
    for (;;) {
        int t = atomic_fetch_add(&jb->next_tile, 1);
        if (t >= jb->ntiles)
            break;
        int tx = (t % jb->tiles_x) * TILE, ty = (t / jb->tiles_x) * TILE;
        int xe = tx + TILE < jb->film->width ? tx + TILE : jb->film->width;
        int ye = ty + TILE < jb->film->height ? ty + TILE : jb->film->height;
        for (int y = ty; y < ye; y++)
            for (int x = tx; x < xe; x++)
                render_pixel(jb, x, y, &fs, &st);
        atomic_fetch_add(&jb->samples_done,
                         (unsigned long long)(xe - tx) * (unsigned long long)(ye - ty) * jb->sd.spp);
    }
    atomic_fetch_add(&jb->rays, st.rays + st.shadow_rays);
    atomic_fetch_add(&jb->shadow_rays, st.shadow_rays);
    atomic_fetch_add(&jb->zero_connections, st.zero_connections);
    atomic_fetch_add(&jb->paths, st.paths);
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

sl_status render_scene(const scene *s, const render_options *o, render_result *out)
{
    memset(out, 0, sizeof *out);
    int W = o->width > 0 ? o->width : s->film.xres;
    int H = o->height > 0 ? o->height : s->film.yres;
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
    if (o->spp > 0)
        sampler_desc_set_spp(&jb->sd, (uint32_t)o->spp);
    jb->sd.seed = o->seed;
    jb->filter = s->filter;
    camera_init(&jb->cam, &s->camera, W, H);
    jb->x0 = x0;
    jb->y0 = y0;
    out->x0 = x0, out->y0 = y0, out->full_w = W, out->full_h = H;
    out->spp = jb->sd.spp;

    sl_status st = film_init(&out->film, x1 - x0, y1 - y0, o->squares);
    bool want_shadow = !o->plain;
    if (st == SL_OK && want_shadow) {
        st = shadow_config_init(&out->shadow, s, &o->shadow);
        out->has_shadow = true;
        if (st == SL_OK)
            st = shadow_config_add_layers(&out->shadow, &out->film);
    }
    if (st == SL_OK)
        st = film_allocate(&out->film);
    accel *a = NULL;
    if (st == SL_OK)
        st = accel_build(s, &a);
    if (st != SL_OK) {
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
    jb->ntiles = jb->tiles_x * ((out->film.height + TILE - 1) / TILE);
    jb->status = SL_OK;

    int nthreads = o->threads > 0 ? o->threads : cpu_count();
    if (nthreads > jb->ntiles)
        nthreads = jb->ntiles;
    pthread_t *threads = calloc((size_t)nthreads, sizeof *threads);
    if (!threads) {
        accel_free(a);
        free(jb);
        render_result_free(out);
        return error_msg("out of memory");
    }
    double t0 = now_seconds();
    int started = 0;
    for (int i = 0; i < nthreads; i++) {
        if (pthread_create(&threads[i], NULL, worker, jb) != 0)
            break;
        started++;
    }
    if (started == 0)
        worker(jb);
    bool tty = !o->quiet && isatty(2);
    unsigned long long total =
        (unsigned long long)out->film.width * (unsigned long long)out->film.height * jb->sd.spp;
    if (tty) {
        while (atomic_load(&jb->samples_done) < total && atomic_load(&jb->next_tile) <= jb->ntiles) {
            progress((double)atomic_load(&jb->samples_done) / (double)total, now_seconds() - t0);
            struct timespec ts = {0, 250 * 1000 * 1000};
            nanosleep(&ts, NULL);
            if (atomic_load(&jb->next_tile) >= jb->ntiles &&
                atomic_load(&jb->samples_done) >= total)
                break;
        }
    }
    for (int i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
    double secs = now_seconds() - t0;
    if (tty) {
        progress(1.0, secs);
        fputc('\n', stderr);
    }
    free(threads);
    out->seconds = secs;
    out->samples = total;
    out->rays = atomic_load(&jb->rays);
    out->shadow_rays = atomic_load(&jb->shadow_rays);
    out->zero_connections = atomic_load(&jb->zero_connections);
    st = jb->status;
    accel_free(a);
    free(jb);
    if (!o->quiet)
        fprintf(stderr,
                "rendered %dx%d at %u spp with %d threads in %.2f s: %.3f M samples/s, %.3f M "
                "rays/s%s\n",
                out->film.width, out->film.height, out->spp, started ? started : 1, secs,
                (double)total / secs * 1e-6, (double)out->rays / secs * 1e-6, "");
    if (out->film.dropped && !o->quiet)
        fprintf(stderr, "warning: %llu samples with NaN or infinite values were dropped\n",
                out->film.dropped);
    if (st != SL_OK)
        render_result_free(out);
    return st;
}

void render_result_free(render_result *r)
{
    film_free(&r->film);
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

sl_status render_write(const scene *s, const render_options *o, const render_result *r,
                       const char *path)
{
    const film *f = &r->film;
    size_t npix = (size_t)f->width * (size_t)f->height;
    float *pixels = malloc(npix * 3 * sizeof(float) * (size_t)f->nlayers);
    exr_layer *layers = calloc((size_t)f->nlayers, sizeof *layers);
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
    };
    int nattrs = (int)(sizeof attrs / sizeof attrs[0]);
    sl_status st = SL_OK;
    bool single = !r->has_shadow || r->shadow.single_file;
    if (single) {
        st = exr_write(path, f->width, f->height, layers, f->nlayers, attrs, nattrs);
    } else {
        for (int l = 0; l < f->nlayers && st == SL_OK; l++) {
            char p[8192], suffix[600];
            snprintf(suffix, sizeof suffix, "%s%s.exr", l ? "." : "", f->names[l]);
            sibling(path, suffix, p, sizeof p);
            exr_layer one = {"", 3, layers[l].pixels};
            st = exr_write(p, f->width, f->height, &one, 1, attrs, nattrs);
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
