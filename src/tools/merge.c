#include "tools/merge.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/exr.h"
#include "io/pngio.h"
#include "layers/layer_names.h"
#include "render/partial.h"
#include "trace/film.h"

/* Attributes that differ between parts of one frame; merge recomputes them. */
static const char *const per_part[] = {
    "shadowlayers.spp",     "shadowlayers.sppMin",         "shadowlayers.samples",
    "shadowlayers.seconds", "shadowlayers.droppedSamples", "shadowlayers.interrupted",
};

static bool is_per_part(const char *name)
{
    for (size_t i = 0; i < sizeof per_part / sizeof per_part[0]; i++)
        if (strcmp(name, per_part[i]) == 0)
            return true;
    return false;
}

static void attr_value(const exr_attr *a, char *buf, size_t n)
{
    if (a->kind == EXR_ATTR_INT)
        snprintf(buf, n, "%d", a->i);
    else if (a->kind == EXR_ATTR_FLOAT)
        snprintf(buf, n, "%g", (double)a->f);
    else
        snprintf(buf, n, "\"%s\"", a->s ? a->s : "");
}

static bool same_attr(const exr_attr *a, const exr_attr *b)
{
    if (a->kind != b->kind || strcmp(a->name, b->name) != 0)
        return false;
    if (a->kind == EXR_ATTR_INT)
        return a->i == b->i;
    if (a->kind == EXR_ATTR_FLOAT)
        return memcmp(&a->f, &b->f, sizeof a->f) == 0;
    return strcmp(a->s ? a->s : "", b->s ? b->s : "") == 0;
}

/* Part b may be merged with part a: same frame, scene and settings. */
static sl_status check_same(const partial *a, const char *pa, const partial *b, const char *pb)
{
    if (a->width != b->width || a->height != b->height)
        return error_msg("%s and %s are not of the same frame (%dx%d and %dx%d)", pa, pb, a->width,
                         a->height, b->width, b->height);
    char why[512] = "";
    for (int i = 0; i < a->nattrs && !why[0]; i++) {
        if (is_per_part(a->attrs[i].name))
            continue;
        const exr_attr *other = NULL;
        for (int j = 0; j < b->nattrs; j++)
            if (strcmp(b->attrs[j].name, a->attrs[i].name) == 0)
                other = &b->attrs[j];
        char va[200], vb[200] = "absent";
        attr_value(&a->attrs[i], va, sizeof va);
        if (other)
            attr_value(other, vb, sizeof vb);
        if (!other || !same_attr(&a->attrs[i], other))
            snprintf(why, sizeof why, ": %s is %s and %s", a->attrs[i].name, va, vb);
    }
    bool layers = a->nlayers == b->nlayers;
    for (int l = 0; layers && l < a->nlayers; l++)
        layers = strcmp(a->names[l], b->names[l]) == 0;
    if (!layers && !why[0])
        snprintf(why, sizeof why, ": their layers differ");
    if (a->info.pattern_spp != b->info.pattern_spp && !why[0])
        snprintf(why, sizeof why, ": the sampler's spp is %u and %u", a->info.pattern_spp,
                 b->info.pattern_spp);
    if (!a->splat != !b->splat && !why[0])
        snprintf(why, sizeof why, ": %s has light-tracing splats (bdpt) and %s has not",
                 a->splat ? pa : pb, a->splat ? pb : pa);
    for (int l = 0; layers && a->splat && b->splat && l < a->nlayers && !why[0]; l++)
        if (partial_has_splats(a, l) != partial_has_splats(b, l))
            snprintf(why, sizeof why, ": %s has light-tracing splats for layer %d and %s has not",
                     partial_has_splats(a, l) ? pa : pb, l, partial_has_splats(a, l) ? pb : pa);
    if (why[0] || a->info.fingerprint != b->info.fingerprint)
        return error_msg("%s and %s come from different scenes or settings%s", pa, pb, why);
    return SL_OK;
}

static uint32_t range_begin(const partial *p)
{
    return p->info.sample_end ? p->info.sample_begin : 0;
}

static uint32_t range_end(const partial *p)
{
    return p->info.sample_end ? p->info.sample_end : p->info.pattern_spp;
}

/* Parts of N that are absent or doubled, among those of the same sample range. */
static sl_status check_part_numbers(partial *parts, const char *const *paths, int n)
{
    for (int i = 0; i < n; i++) {
        const partial_info *a = &parts[i].info;
        if (a->nparts == 0)
            continue;
        for (int j = i + 1; j < n; j++) {
            const partial_info *b = &parts[j].info;
            if (b->nparts == a->nparts && b->part == a->part &&
                range_begin(&parts[i]) == range_begin(&parts[j]) &&
                range_end(&parts[i]) == range_end(&parts[j]))
                return error_msg("%s and %s are both part %d/%d", paths[i], paths[j], a->part,
                                 a->nparts);
        }
        for (int k = 1; k <= a->nparts; k++) {
            bool found = false;
            for (int j = 0; j < n && !found; j++) {
                const partial_info *b = &parts[j].info;
                found = b->nparts == a->nparts && b->part == k &&
                        range_begin(&parts[i]) == range_begin(&parts[j]) &&
                        range_end(&parts[i]) == range_end(&parts[j]);
            }
            if (!found)
                return error_msg("part %d/%d (samples %u:%u) is missing: %s has part %d/%d", k,
                                 a->nparts, range_begin(&parts[i]), range_end(&parts[i]), paths[i],
                                 a->part, a->nparts);
        }
    }
    return SL_OK;
}

/* Every pixel's parts, taken by first sample index, cover [0, B) once, with one
 * B for the frame. order: the parts sorted by first sample index. */
static sl_status check_coverage(const partial *parts, const char *const *paths, const int *order,
                                int n, uint32_t *frame_end)
{
    int W = parts[0].width, H = parts[0].height;
    *frame_end = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * (size_t)W + (size_t)x;
            uint32_t pos = 0;
            int last = -1;
            for (int k = 0; k < n; k++) {
                const partial *p = &parts[order[k]];
                if (!partial_holds(p, i))
                    continue;
                uint32_t b = range_begin(p);
                if (b < pos)
                    return error_msg("%s and %s overlap at pixel (%d, %d)", paths[order[last]],
                                     paths[order[k]], x, y);
                if (b > pos)
                    return error_msg("samples %u to %u of pixel (%d, %d) are in no part "
                                     "(a sample range is missing)",
                                     pos, b - 1, x, y);
                pos = range_end(p);
                last = k;
            }
            if (pos == 0)
                return error_msg("pixel (%d, %d) is in no part (a part is missing)", x, y);
            if (i == 0)
                *frame_end = pos;
            else if (pos != *frame_end)
                return error_msg("pixel (%d, %d) has samples 0 to %u but pixel (0, 0) 0 to %u "
                                 "(a sample range is missing)",
                                 x, y, pos - 1, *frame_end - 1);
        }
    return SL_OK;
}

/* path without its .exr extension, plus suffix (as render names previews). */
static void sibling(const char *path, const char *suffix, char *buf, size_t n)
{
    snprintf(buf, n, "%s", path);
    size_t len = strlen(buf);
    if (len > 4 && strcmp(buf + len - 4, ".exr") == 0)
        buf[len - 4] = '\0';
    len = strlen(buf);
    snprintf(buf + len, n - len, "%s", suffix);
}

/* The merge in progress: the parts, and one band of rows of the merged film
 * at a time for the writer (exr_write_rows asks a chunk of rows per layer,
 * layer 0 first). */
typedef struct merger {
    const char *const *paths;
    partial *parts;
    const int *order; /* the parts by first sample index */
    int n;
    const uint32_t *counts; /* per pixel of the frame */
    unsigned long long splat_paths;
    film band;               /* rows [band_y0, band_y0 + band.height) of the merged film */
    int band_y0;             /* -1: none yet */
    float *buf;              /* one band of one part's planes */
    size_t buf_cap;          /* floats */
    unsigned char **preview; /* per layer its PNG's bytes (NULL: no previews) */
} merger;

/* The band film: the parts' layers, and splat sums for those they have. */
static sl_status band_init(merger *m, int rows)
{
    const partial *p0 = &m->parts[0];
    film_free(&m->band);
    sl_status st = film_init(&m->band, p0->width, rows, false);
    for (int l = 1; st == SL_OK && l < p0->nlayers; l++)
        if (film_add_layer(&m->band, p0->names[l]) < 0)
            st = SL_ERROR;
    if (st == SL_OK)
        st = film_allocate(&m->band);
    int *layers = st == SL_OK && p0->splat ? malloc((size_t)p0->nlayers * sizeof *layers) : NULL;
    if (st == SL_OK && p0->splat && !layers)
        st = error_msg("out of memory");
    int ns = 0;
    for (int l = 0; layers && l < p0->nlayers; l++)
        if (partial_has_splats(p0, l))
            layers[ns++] = l;
    if (layers)
        st = film_enable_splats(&m->band, layers, ns);
    free(layers);
    m->band.splat_paths = m->splat_paths;
    return st;
}

/* Part p's band (in m->buf, nrows rows from y0) added to the band film. */
static void add_part(merger *m, const partial *p, int y0, int nrows)
{
    film *f = &m->band;
    size_t w = (size_t)f->width, n = (size_t)nrows * w, base = (size_t)y0 * w;
    const float *buf = m->buf;
    for (size_t i = 0; i < n; i++) {
        if (!partial_holds(p, base + i))
            continue;
        float *px = &f->data[i * f->stride];
        px[0] += buf[i];
        for (size_t k = 1; k < 1 + 3 * (size_t)f->nlayers; k++)
            px[k] += buf[k * n + i];
    }
    /* Splats cover the whole frame in every part; integer sums, exact in any order. */
    for (int l = 0; p->splat && l < f->nlayers; l++) {
        if (!film_has_splats(f, l))
            continue;
        const float *pl = buf + (size_t)p->splat_plane[l] * n;
        for (size_t i = 0; i < n; i++) {
            int64_t *d = film_splat_sums(f, i, f->splat_slot[l]);
            /* Wrapping (unsigned) sums: a hostile file cannot overflow. */
            for (size_t c = 0; c < 3; c++) {
                int64_t v = partial_splat(pl[(3 * c) * n + i], pl[(3 * c + 1) * n + i],
                                          pl[(3 * c + 2) * n + i]);
                d[c] = (int64_t)((uint64_t)d[c] + (uint64_t)v);
            }
        }
    }
}

/* Rows [y0, y0 + nrows) of the merged film: every part's band, in order. */
static sl_status load_band(merger *m, int y0, int nrows)
{
    sl_status st = SL_OK;
    if (!m->band.data || nrows > m->band.height)
        st = band_init(m, nrows);
    size_t w = (size_t)m->parts[0].width, need = (size_t)m->parts[0].nplanes * (size_t)nrows * w;
    if (st == SL_OK && need > m->buf_cap) {
        float *nb = realloc(m->buf, need * sizeof *nb);
        if (!nb)
            return error_msg("out of memory");
        m->buf = nb;
        m->buf_cap = need;
    }
    if (st != SL_OK)
        return st;
    film *f = &m->band;
    memset(f->data, 0, (size_t)f->height * w * f->stride * sizeof *f->data);
    if (f->splat)
        memset(f->splat, 0, film_splat_count(f) * sizeof *f->splat);
    for (int k = 0; st == SL_OK && k < m->n; k++) {
        partial *p = &m->parts[m->order[k]];
        st = partial_rows(p, m->paths[m->order[k]], y0, nrows, m->buf);
        if (st == SL_OK)
            add_part(m, p, y0, nrows);
    }
    m->band_y0 = st == SL_OK ? y0 : -1;
    return st;
}

/* exr_fill_fn: layer l's rows from the band film; the layer after the
 * film's is Samples, from the counts. */
static sl_status fill_rows(void *user, int layer, int y0, int nrows, float *dst)
{
    merger *m = user;
    size_t w = (size_t)m->parts[0].width, n = (size_t)nrows * w;
    if (layer == m->parts[0].nlayers) {
        for (size_t i = 0; i < n; i++)
            dst[i] = (float)m->counts[(size_t)y0 * w + i];
        return SL_OK;
    }
    if (m->band_y0 != y0 && load_band(m, y0, nrows) != SL_OK)
        return SL_ERROR;
    film_resolve_rows(&m->band, layer, 0, nrows, dst);
    if (m->preview)
        pngio_preview_bytes(dst, 3 * n, 0.0f, m->preview[layer] + (size_t)y0 * w * 3);
    return SL_OK;
}

/* The merged film written as render_write writes a finished frame, band by
 * band, and its previews. */
static sl_status write_frame(merger *m, const exr_attr *attrs, int nattrs, bool with_samples,
                             const char *out, bool previews)
{
    const partial *p0 = &m->parts[0];
    int nl = p0->nlayers, W = p0->width, H = p0->height;
    exr_layer *layers = calloc((size_t)nl + 1, sizeof *layers);
    if (previews)
        m->preview = calloc((size_t)nl, sizeof *m->preview);
    sl_status st = layers && (!previews || m->preview) ? SL_OK : error_msg("out of memory");
    for (int l = 0; st == SL_OK && m->preview && l < nl; l++)
        if (!(m->preview[l] = malloc((size_t)W * (size_t)H * 3)))
            st = error_msg("out of memory for the previews");
    for (int l = 0; l < nl; l++)
        layers[l] = (exr_layer){p0->names[l], 3, NULL};
    /* The parts' channel-name scheme (layers/layer_names) names Samples. */
    const char *scheme = NULL;
    for (int a = 0; a < nattrs; a++)
        if (strcmp(attrs[a].name, LAYER_NAMES_ATTR) == 0 && attrs[a].kind == EXR_ATTR_STRING)
            scheme = attrs[a].s;
    int nout = nl;
    if (with_samples)
        layers[nout++] =
            (exr_layer){layer_names_samples_channel(layer_names_file_scheme(scheme)), 1, NULL};
    m->band_y0 = -1;
    if (st == SL_OK)
        st = exr_write_rows(out, W, H, layers, nout, fill_rows, m, attrs, nattrs);
    for (int l = 0; st == SL_OK && m->preview && l < nl; l++) {
        char path[8192], suffix[600];
        snprintf(suffix, sizeof suffix, "%s%s.png", l ? "." : "", p0->names[l]);
        sibling(out, suffix, path, sizeof path);
        st = pngio_write_rgb8(path, W, H, m->preview[l]);
    }
    for (int l = 0; m->preview && l < nl; l++)
        free(m->preview[l]);
    free(m->preview);
    m->preview = NULL;
    free(layers);
    return st;
}

static const partial *sort_parts; /* for by_begin */

static int by_begin(const void *a, const void *b)
{
    int i = *(const int *)a, j = *(const int *)b;
    uint32_t bi = range_begin(&sort_parts[i]), bj = range_begin(&sort_parts[j]);
    if (bi != bj)
        return bi < bj ? -1 : 1;
    return (i > j) - (i < j);
}

/* The checks of the parts' headers and pixel sets; *end the frame's sample end. */
static sl_status check_parts(partial *parts, const char *const *paths, int *order, int n,
                             uint32_t *end)
{
    sl_status st = SL_OK;
    for (int i = 1; st == SL_OK && i < n; i++)
        st = check_same(&parts[0], paths[0], &parts[i], paths[i]);
    for (int i = 0; st == SL_OK && i < n; i++)
        if (parts[i].info.interrupted && parts[i].info.sample_end > 0)
            st = error_msg("%s was interrupted: a sample range must be complete to be merged",
                           paths[i]);
    if (st == SL_OK)
        st = check_part_numbers(parts, paths, n);
    if (st != SL_OK)
        return st;
    for (int i = 0; i < n; i++)
        order[i] = i;
    sort_parts = parts;
    qsort(order, (size_t)n, sizeof *order, by_begin);
    return check_coverage(parts, paths, order, n, end);
}

/* The merged frame's attributes: p0's, with the per-part ones recomputed;
 * *interrupted whether a part was. */
static void merged_attrs(merger *m, exr_attr *attrs, bool *interrupted, uint32_t *spp,
                         uint32_t *spp_min)
{
    const partial *p0 = &m->parts[0];
    double seconds = 0;
    long long dropped = 0;
    *interrupted = false;
    for (int k = 0; k < m->n; k++) {
        const partial *p = &m->parts[m->order[k]];
        for (int a = 0; a < p->nattrs; a++) {
            const exr_attr *at = &p->attrs[a];
            if (strcmp(at->name, "shadowlayers.seconds") == 0)
                seconds += (double)at->f;
            else if (strcmp(at->name, "shadowlayers.droppedSamples") == 0)
                dropped += at->i;
        }
        *interrupted = *interrupted || p->info.interrupted;
        if (p->splat)
            m->splat_paths += p->splat_paths;
    }
    *spp = 0, *spp_min = UINT32_MAX;
    unsigned long long samples = 0;
    size_t npix = (size_t)p0->width * (size_t)p0->height;
    for (size_t i = 0; i < npix; i++) {
        *spp = m->counts[i] > *spp ? m->counts[i] : *spp;
        *spp_min = m->counts[i] < *spp_min ? m->counts[i] : *spp_min;
        samples += m->counts[i];
    }
    memcpy(attrs, p0->attrs, (size_t)p0->nattrs * sizeof *attrs);
    for (int a = 0; a < p0->nattrs; a++) {
        const char *name = attrs[a].name;
        if (strcmp(name, "shadowlayers.spp") == 0)
            attrs[a].i = (int)*spp;
        else if (strcmp(name, "shadowlayers.sppMin") == 0)
            attrs[a].i = (int)*spp_min;
        else if (strcmp(name, "shadowlayers.samples") == 0)
            attrs[a].f = (float)samples;
        else if (strcmp(name, "shadowlayers.seconds") == 0)
            attrs[a].f = (float)seconds;
        else if (strcmp(name, "shadowlayers.droppedSamples") == 0)
            attrs[a].i = (int)dropped;
        else if (strcmp(name, "shadowlayers.interrupted") == 0)
            attrs[a].i = *interrupted;
    }
}

/* Opens and checks the parts (a pass over each one's held pixels and sample
 * counts), then writes the frame band by band: memory is a few bands of
 * every part, the counts and the held bits, not whole images. */
sl_status merge_parts(const char *const *paths, int n, const char *out, bool previews, bool quiet)
{
    if (n < 1)
        return error_msg("merge needs at least one part");
    partial *parts = calloc((size_t)n, sizeof *parts);
    int *order = calloc((size_t)n, sizeof *order);
    uint32_t *counts = NULL;
    exr_attr *attrs = NULL;
    merger m = {.paths = paths, .parts = parts, .order = order, .n = n, .band_y0 = -1};
    sl_status st = parts && order ? SL_OK : error_msg("out of memory");
    for (int i = 0; st == SL_OK && i < n; i++) {
        st = partial_open(paths[i], &parts[i]);
        /* The counts are the frame's size, known from the first part's header. */
        size_t npix = (size_t)parts[i].width * (size_t)parts[i].height;
        if (st == SL_OK && i == 0 && !(counts = calloc(npix ? npix : 1, sizeof *counts)))
            st = error_msg("out of memory");
        /* A part of another size is refused by check_parts, so adds no counts. */
        bool same = parts[i].width == parts[0].width && parts[i].height == parts[0].height;
        if (st == SL_OK)
            st = partial_scan(&parts[i], paths[i], same ? counts : NULL);
    }
    uint32_t end = 0;
    if (st == SL_OK)
        st = check_parts(parts, paths, order, n, &end);
    const partial *p0 = parts ? &parts[0] : NULL;
    if (st == SL_OK && !(attrs = calloc((size_t)p0->nattrs + 1, sizeof *attrs)))
        st = error_msg("out of memory");
    if (st == SL_OK) {
        m.counts = counts;
        bool interrupted;
        uint32_t spp, spp_min;
        merged_attrs(&m, attrs, &interrupted, &spp, &spp_min);
        bool with_samples = p0->info.adaptive || interrupted || spp_min != spp;
        st = write_frame(&m, attrs, p0->nattrs, with_samples, out, previews);
        if (st == SL_OK && !quiet)
            fprintf(stderr, "merged %d parts into %s: %dx%d, samples 0 to %u of every pixel%s\n", n,
                    out, p0->width, p0->height, end - 1,
                    interrupted ? " (from interrupted parts: pixels have fewer samples)" : "");
    }
    for (int i = 0; parts && i < n; i++)
        partial_close(&parts[i]);
    free(parts);
    free(order);
    free(counts);
    free(attrs);
    film_free(&m.band);
    free(m.buf);
    return st;
}
