/* render: sets up a render (resolution and crop window, film layers, shadow
 * configuration, the checkpoint to resume, the accelerator, the integrator)
 * and hands it to render/passes. */
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render/adaptive.h"
#include "render/checkpoint.h"
#include "render/output.h"
#include "render/passes.h"
#include "render/tiles.h"
#include "trace/accel.h"

render_options render_options_default(void)
{
    render_options o;
    memset(&o, 0, sizeof o);
    o.previews = true;
    o.checkpoint_every = 60;
    o.shadow.skip_prob = -1;
    o.shadow.light_skip_prob = -1;
    o.shadow.max_skips = -1;
    o.shadow.split_lights = o.shadow.split_direct = o.shadow.single_file = -1;
    o.bdpt_s = o.bdpt_t = -1;
    return o;
}

/* Everything that decides the samples' values and the adaptive decisions,
 * one "key value" line each, for checkpoints (the scene text is hashed
 * apart). Threads, time budgets and checkpoint intervals are not in it. */
/* The command line's choice, else the scene's. */
static bool render_light_power(const scene *s, const render_options *o)
{
    return o->light_sampler == RENDER_LIGHTS_SCENE ? s->integrator.light_power
                                                   : o->light_sampler == RENDER_LIGHTS_POWER;
}

static char *settings_text(const scene *s, const render_options *o, const render_result *r,
                           const passes_job *jb)
{
    char *text = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&text, &len);
    if (!m)
        return NULL;
    const film *f = &r->film;
    fprintf(m, "format 1\nresolution %d %d\nwindow %d %d %d %d\nseed %llu\n", r->full_w, r->full_h,
            r->x0, r->y0, f->width, f->height, (unsigned long long)jb->sd.seed);
    fprintf(m, "sampler %s\nspp %u\nstrata %d %d %d\n", sampler_kind_name(jb->sd.kind), jb->sd.spp,
            jb->sd.xsamples, jb->sd.ysamples, (int)jb->sd.jitter);
    fprintf(m, "filter %d %a %a %a\n", (int)jb->filter.kind, (double)jb->filter.xwidth,
            (double)jb->filter.ywidth, (double)jb->filter.alpha);
    fprintf(m, "integrator %d maxdepth %d rrthreshold %a\n", (int)s->integrator.kind,
            s->integrator.maxdepth, (double)s->integrator.rrthreshold);
    const char *mode = o->plain ? "plain" : o->shadow.reference ? o->shadow.reference : "layers";
    fprintf(m, "mode %s\n", mode);
    if (jb->bidirectional)
        fprintf(m, "bdpt strategy %d %d\n", jb->bd.only_s, jb->bd.only_t);
    else if (render_light_power(s, o))
        fprintf(m, "light-sampler power\n");
    if (r->has_shadow) {
        const shadow_config *c = &r->shadow;
        fprintf(m, "skip %a %s max-skips %d noselfshadow %llx\n", (double)c->skip_prob,
                c->skip_both ? "both" : "random", c->max_skips, (unsigned long long)c->noself);
        /* Only when used: checkpoints from before the option stay valid. */
        if (jb->bidirectional && c->light_skip_prob > 0)
            fprintf(m, "light-skip %a\n", (double)c->light_skip_prob);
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
    const adaptive *pol = &jb->policy;
    if (pol->on)
        fprintf(m, "adaptive noise %a min-spp %u max-spp %u\n", pol->noise, pol->min_spp, pol->cap);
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

static volatile sig_atomic_t never_stop; /* never set */

/* The full image size (given one of width and height, the other follows the
 * film's aspect ratio) and pbrt-v3's crop window in it: pixels
 * [ceil(W*x0), ceil(W*x1)). */
static sl_status image_window(const scene *s, const render_options *o, render_result *out, int *w,
                              int *h)
{
    int W = o->width > 0 ? o->width : s->film.xres;
    int H = o->height > 0 ? o->height : s->film.yres;
    if (o->width > 0 && o->height <= 0)
        H = (int)fmax(1.0, floor((double)W * s->film.yres / s->film.xres + 0.5));
    else if (o->height > 0 && o->width <= 0)
        W = (int)fmax(1.0, floor((double)H * s->film.xres / s->film.yres + 0.5));
    int x0 = (int)ceilf((float)W * s->film.crop[0]), x1 = (int)ceilf((float)W * s->film.crop[1]);
    int y0 = (int)ceilf((float)H * s->film.crop[2]), y1 = (int)ceilf((float)H * s->film.crop[3]);
    if (x1 <= x0 || y1 <= y0)
        return error_msg("the crop window leaves no pixels");
    out->x0 = x0, out->y0 = y0, out->full_w = W, out->full_h = H;
    *w = x1 - x0;
    *h = y1 - y0;
    return SL_OK;
}

/* bdpt: splat sums for the layers light tracing can reach only. */
static sl_status enable_splats(const render_options *o, render_result *out)
{
    film *f = &out->film;
    int *layers = malloc((size_t)f->nlayers * sizeof *layers);
    if (!layers)
        return error_msg("out of memory");
    /* With light sub-paths' skip decisions (lightskipprob > 0, layers/path_layer) t = 1
     * reaches the casters' layers too. */
    bool light_skips = out->has_shadow && out->shadow.light_skip_prob > 0;
    int n = shadow_splat_layers(out->has_shadow && out->shadow.ncasters > 0 ? &out->shadow : NULL,
                                light_skips, layers);
    sl_status st = film_enable_splats(f, layers, n);
    free(layers);
    return st;
}

/* The film with its layers, the shadow configuration, the per-pixel counts
 * and done flags. */
static sl_status setup_film(const scene *s, const render_options *o, int w, int h,
                            render_result *out, passes_job *jb)
{
    sl_status st = film_init(&out->film, w, h, o->squares || o->judged_squares || jb->policy.on);
    if (st == SL_OK && !o->plain) {
        st = shadow_config_init(&out->shadow, s, &o->shadow);
        out->has_shadow = true;
        if (st == SL_OK)
            st = shadow_config_add_layers(&out->shadow, &out->film);
    }
    if (st == SL_OK && out->has_shadow)
        adaptive_add_layers(&jb->policy, &out->shadow);
    /* The stopping rule reads the squares of its layers only; split layers keep none. */
    if (st == SL_OK && !o->squares)
        film_squares_only(&out->film, jb->policy.layers, jb->policy.nlayers);
    if (st == SL_OK)
        st = film_allocate(&out->film);
    if (st == SL_OK && jb->bidirectional)
        st = enable_splats(o, out);
    if (st == SL_OK && jb->bidirectional && s->nmedia > 0)
        st = error_msg("the bdpt integrator does not render participating media: use "
                       "--integrator path");
    if (st != SL_OK)
        return st;
    size_t npix = (size_t)out->film.width * (size_t)out->film.height;
    out->counts = calloc(npix, sizeof *out->counts);
    jb->done = calloc(npix, 1);
    if (!out->counts || !jb->done)
        return error_msg("out of memory");
    jb->counts = out->counts;
    jb->film = &out->film;
    return SL_OK;
}

/* A farm part or sample range: the fingerprint of what parts to merge share,
 * the part and range added to the checkpoint's settings, the part's tiles
 * (*tiles, for the caller to free), the other pixels marked done. */
static sl_status farm_setup(passes_job *jb, const render_options *o, render_result *out,
                            char **settings, uint64_t shash, int **tiles)
{
    out->fingerprint = checkpoint_hash(*settings, strlen(*settings), shash);
    out->pattern_spp = jb->sd.spp;
    if (o->sample_end > 0) {
        if (jb->policy.on)
            return error_msg("--sample-range does not go with adaptive sampling");
        if (o->sample_end > jb->sd.spp || o->sample_begin >= o->sample_end)
            return error_msg("--sample-range %u:%u is not within the %u samples per pixel",
                             o->sample_begin, o->sample_end, jb->sd.spp);
        jb->sample_base = o->sample_begin;
        jb->policy.cap = o->sample_end - o->sample_begin;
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

/* The integrator over accelerator a. */
static sl_status setup_integrator(const scene *s, const render_options *o, render_result *out,
                                  const accel *a, int H, passes_job *jb)
{
    jb->it.s = s;
    jb->it.a = a;
    jb->packets = !jb->bidirectional && s->nmedia == 0 && accel_packets_ok(a);
    /* Without casters the bookkeeping has nothing to do: keep it out entirely. */
    jb->it.shadow = out->has_shadow && out->shadow.ncasters > 0 ? &out->shadow : NULL;
    jb->it.maxdepth = s->integrator.maxdepth;
    jb->it.rrthreshold = s->integrator.rrthreshold;
    jb->it.direct_only = s->integrator.kind == INTEGRATOR_DIRECT;
    jb->it.pixel_spread = jb->cam.tan_half * (jb->cam.screen[3] - jb->cam.screen[2]) / (float)H;
    if (!jb->bidirectional)
        return render_light_power(s, o) ? SL_OK : light_grid_create(s, &jb->it.lights);
    int only_s = jb->bd.only_s, only_t = jb->bd.only_t;
    if (bdpt_ctx_init(&jb->bd, &jb->it, &jb->cam, &out->film, jb->x0, jb->y0, s->filter) != SL_OK)
        return SL_ERROR;
    jb->bd.only_s = only_s;
    jb->bd.only_t = only_t;
    return SL_OK;
}

sl_status render_scene(const scene *s, const render_options *o, render_result *out)
{
    memset(out, 0, sizeof *out);
    int w = 0, h = 0;
    if (image_window(s, o, out, &w, &h) != SL_OK)
        return SL_ERROR;
    passes_job *jb = calloc(1, sizeof *jb);
    if (!jb)
        return error_msg("out of memory");
    jb->sd = s->sampler;
    jb->bidirectional = o->integrator == RENDER_BDPT ||
                        (o->integrator == RENDER_SCENE_INTEGRATOR && s->integrator.bidirectional);
    jb->bd.only_s = o->bdpt_s;
    jb->bd.only_t = o->bdpt_t;
    adaptive_init(&jb->policy, o, &jb->sd);
    jb->sd.seed = o->seed;
    jb->filter = s->filter;
    jb->stop = o->stop ? o->stop : &never_stop;
    camera_init(&jb->cam, &s->camera, out->full_w, out->full_h);
    jb->x0 = out->x0;
    jb->y0 = out->y0;
    out->adaptive = jb->policy.on;
    sl_status st = setup_film(s, o, w, h, out, jb);

    /* The checkpoint is checked before anything is rendered or written. */
    char *settings = NULL;
    checkpoint_counters prev;
    memset(&prev, 0, sizeof prev);
    bool farm = o->nparts > 0 || o->sample_end > 0;
    if (st == SL_OK && (o->checkpoint || o->resume || farm)) {
        settings = settings_text(s, o, out, jb);
        jb->scene_hash = scene_hash(s);
        if (!settings)
            st = error_msg("out of memory");
    }
    int *part_tiles = NULL;
    if (st == SL_OK && farm)
        st = farm_setup(jb, o, out, &settings, jb->scene_hash, &part_tiles);
    jb->settings = settings;
    if (st == SL_OK && o->resume)
        st = checkpoint_read(o->resume, settings, jb->scene_hash, &out->film, out->counts, jb->done,
                             &prev);
    accel *a = NULL;
    if (st == SL_OK)
        st = accel_build(s, &a);
    if (st == SL_OK)
        st = setup_integrator(s, o, out, a, out->full_h, jb);
    if (st == SL_OK) {
        st = passes_run(jb, o, &prev, out);
        output_summary(o, out);
    }
    light_grid_free(jb->it.lights);
    accel_free(a);
    free(settings);
    free(part_tiles);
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
