#include "render/output.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/exr.h"
#include "io/pngio.h"
#include "layers/layer_names.h"
#include "render/partial.h"
#include "render/tiles.h"

void output_default_path(const scene *s, char *buf, size_t n)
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

/* The casters (comma-separated) and catchers ("*": all) as the attributes
 * name them. */
static void shadow_lists(const scene *s, const render_result *r, char *casters, size_t nc,
                         char *catchers, size_t nk)
{
    casters[0] = catchers[0] = '\0';
    if (!r->has_shadow)
        return;
    const shadow_config *c = &r->shadow;
    size_t off = 0;
    for (int i = 0; i < c->ncasters && off < nc - 300; i++)
        off += (size_t)snprintf(casters + off, nc - off, "%s%s", i ? "," : "", c->caster_names[i]);
    off = 0;
    if (c->all_catchers)
        snprintf(catchers, nk, "*");
    else
        for (int i = 0; i < s->nobjects && off < nk - 300; i++)
            if (c->object_catcher[i])
                off += (size_t)snprintf(catchers + off, nk - off, "%s%s", off ? "," : "",
                                        s->objects[i]);
}

/* What the EXR holds: every layer of the film, resolved chunk by chunk as
 * it is written (no copy of the whole film), and the Samples channel when
 * pixels have different counts. */
typedef struct resolved {
    const film *f;
    const uint32_t *counts;
    exr_layer *layers;
    int *film_layer; /* per EXR layer: the film's layer, or -1 for Samples */
    int nlayers;     /* f->nlayers, plus one with Samples */
    bool with_samples;
    const char *samples_channel; /* layers/layer_names: "Samples.Y" or the paper's "Samples" */
} resolved;

static sl_status fill_rows(void *user, int layer, int y0, int nrows, float *dst)
{
    const resolved *rs = user;
    const film *f = rs->f;
    int l = rs->film_layer[layer];
    if (l >= 0) {
        film_resolve_rows(f, l, y0, nrows, dst);
    } else {
        const uint32_t *c = rs->counts + (size_t)y0 * (size_t)f->width;
        for (size_t i = 0; i < (size_t)nrows * (size_t)f->width; i++)
            dst[i] = (float)c[i];
    }
    return SL_OK;
}

static sl_status resolve(const render_options *o, const render_result *r, resolved *out)
{
    out->samples_channel = layer_names_samples_channel(o->shadow.channel_names);
    const film *f = &r->film;
    out->f = f;
    out->counts = r->counts;
    out->with_samples = r->counts && (r->adaptive || r->interrupted || r->spp_min != r->spp);
    out->layers = calloc((size_t)f->nlayers + 1, sizeof *out->layers);
    out->film_layer = calloc((size_t)f->nlayers + 1, sizeof *out->film_layer);
    if (!out->layers || !out->film_layer) {
        free(out->layers);
        free(out->film_layer);
        return error_msg("out of memory");
    }
    for (int l = 0; l < f->nlayers; l++) {
        out->layers[l] = (exr_layer){f->names[l], 3, NULL};
        out->film_layer[l] = l;
    }
    out->nlayers = f->nlayers;
    if (out->with_samples) {
        out->film_layer[out->nlayers] = -1;
        out->layers[out->nlayers++] = (exr_layer){out->samples_channel, 1, NULL};
    }
    return SL_OK;
}

/* One EXR per layer, "<path>.<layer>.exr" (the main one at path). */
static sl_status write_separate(const char *path, const film *f, const resolved *rs,
                                const exr_attr *attrs, int nattrs)
{
    sl_status st = SL_OK;
    for (int l = 0; l < f->nlayers && st == SL_OK; l++) {
        char p[8192], suffix[600];
        snprintf(suffix, sizeof suffix, "%s%s.exr", l ? "." : "", f->names[l]);
        sibling(path, suffix, p, sizeof p);
        exr_layer one[2] = {{"", 3, NULL}, {rs->samples_channel, 1, NULL}};
        int map[2] = {l, -1};
        resolved sub = *rs;
        sub.film_layer = map;
        st = exr_write_rows(p, f->width, f->height, one, rs->with_samples ? 2 : 1, fill_rows, &sub,
                            attrs, nattrs);
    }
    return st;
}

/* One layer at a time, into one buffer: a preview needs the whole layer. */
static sl_status write_previews(const char *path, const film *f)
{
    float *rgb = malloc((size_t)f->width * (size_t)f->height * 3 * sizeof *rgb);
    if (!rgb)
        return error_msg("out of memory for the previews of %s", path);
    sl_status st = SL_OK;
    for (int l = 0; l < f->nlayers && st == SL_OK; l++) {
        char p[8192], suffix[600];
        snprintf(suffix, sizeof suffix, "%s%s.png", l ? "." : "", f->names[l]);
        sibling(path, suffix, p, sizeof p);
        film_resolve(f, l, rgb);
        st = pngio_write_preview(p, f->width, f->height, rgb, 0.0f);
    }
    free(rgb);
    return st;
}

/* A farm part's partial EXR (render/partial): the sums of the pixels it holds. */
static sl_status write_partial(const render_options *o, const render_result *r,
                               const exr_attr *attrs, int nattrs, const char *path)
{
    const film *f = &r->film;
    size_t npix = (size_t)f->width * (size_t)f->height;
    uint8_t *held = malloc(npix);
    float *main_rgb = malloc(npix * 3 * sizeof *main_rgb);
    int *tiles = NULL, n = 0;
    if (!held || !main_rgb) {
        free(held);
        free(main_rgb);
        return error_msg("out of memory");
    }
    film_resolve(f, 0, main_rgb);
    memset(held, o->nparts > 0 ? 0 : 1, npix);
    if (o->nparts > 0 &&
        tiles_of_part(tiles_count(f->width, f->height), o->part, o->nparts, &tiles, &n) != SL_OK) {
        free(held);
        free(main_rgb);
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
    free(main_rgb);
    return st;
}

sl_status output_write(const scene *s, const render_options *o, const render_result *r,
                       const char *path)
{
    const film *f = &r->film;
    resolved rs = {0};
    if (resolve(o, r, &rs) != SL_OK)
        return SL_ERROR;
    char casters[4096], catchers[4096];
    shadow_lists(s, r, casters, sizeof casters, catchers, sizeof catchers);
    const char *mode = o->plain ? "plain" : o->shadow.reference ? o->shadow.reference : "layers";
    exr_attr attrs[] = {
        {"software", EXR_ATTR_STRING, "shadowlayers", 0, 0},
        {"shadowlayers.scene", EXR_ATTR_STRING, s->path, 0, 0},
        {"shadowlayers.mode", EXR_ATTR_STRING, mode, 0, 0},
        {"shadowlayers.spp", EXR_ATTR_INT, NULL, (int)r->spp, 0},
        {"shadowlayers.seed", EXR_ATTR_INT, NULL, (int)o->seed, 0},
        {"shadowlayers.sampler", EXR_ATTR_STRING, sampler_kind_name(s->sampler.kind), 0, 0},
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
    sl_status st;
    if (o->nparts > 0 || o->sample_end > 0)
        st = write_partial(o, r, attrs, nattrs, path);
    else if (!r->has_shadow || r->shadow.single_file)
        st = exr_write_rows(path, f->width, f->height, rs.layers, rs.nlayers, fill_rows, &rs, attrs,
                            nattrs);
    else
        st = write_separate(path, f, &rs, attrs, nattrs);
    if (st == SL_OK && o->previews && !(o->nparts > 0 || o->sample_end > 0))
        st = write_previews(path, f);
    free(rs.layers);
    free(rs.film_layer);
    return st;
}

void output_summary(const render_options *o, const render_result *r)
{
    size_t npix = (size_t)r->film.width * (size_t)r->film.height;
    if (!o->quiet) {
        double secs = r->seconds > 0 ? r->seconds : 1e-9;
        char spp[128];
        if (r->spp_min == r->spp)
            snprintf(spp, sizeof spp, "%u spp", r->spp);
        else
            snprintf(spp, sizeof spp, "%.1f spp on average (%u to %u)",
                     (double)r->samples / (double)npix, r->spp_min, r->spp);
        fprintf(stderr,
                "rendered %dx%d at %s with %d threads in %.2f s: %.3f M samples/s, %.3f M rays/s, "
                "%.1f%% of %llu light connections reach no layer\n",
                r->film.width, r->film.height, spp, r->threads, secs,
                (double)r->samples / secs * 1e-6, (double)r->rays / secs * 1e-6,
                r->shadow_rays ? 100.0 * (double)r->zero_connections / (double)r->shadow_rays : 0.0,
                r->shadow_rays);
        if (o->time_budget > 0)
            fprintf(stderr, "time budget %.2f s: %d passes, the last finished %.2f s late\n",
                    o->time_budget, r->passes, r->over_budget);
        if (r->adaptive)
            fprintf(stderr,
                    "adaptive: target noise %g, %llu samples (uniform at %u spp: %llu), %llu "
                    "pixels stopped at --max-spp %u\n",
                    (double)o->target_noise, r->samples, r->spp, (unsigned long long)npix * r->spp,
                    r->pixels_at_max, r->spp_cap);
    }
    if (r->film.dropped && !o->quiet)
        fprintf(stderr, "warning: %llu samples with NaN or infinite values were dropped\n",
                r->film.dropped);
}
