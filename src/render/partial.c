#include "render/partial.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FORMAT "1"

/* Spaces, newlines and backslashes escaped, so a list splits on both. */
static void put_escaped(FILE *m, const char *s)
{
    for (; s && *s; s++) {
        if (*s == '\\')
            fputs("\\\\", m);
        else if (*s == '\n')
            fputs("\\n", m);
        else if (*s == ' ')
            fputs("\\s", m);
        else
            fputc(*s, m);
    }
}

/* Undoes put_escaped over [s, end) into a new string. */
static char *unescape(const char *s, const char *end)
{
    char *out = malloc((size_t)(end - s) + 1), *o = out;
    if (!out)
        return NULL;
    for (; s < end; s++) {
        if (*s == '\\' && s + 1 < end) {
            s++;
            *o++ = *s == 'n' ? '\n' : *s == 's' ? ' ' : *s;
        } else {
            *o++ = *s;
        }
    }
    *o = '\0';
    return out;
}

/* "kind name value" per line: i and %d, f and %a (exact), s and the escaped text. */
static char *attrs_text(const exr_attr *attrs, int nattrs)
{
    char *text = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&text, &len);
    if (!m)
        return NULL;
    for (int i = 0; i < nattrs; i++) {
        const exr_attr *a = &attrs[i];
        fputc(a->kind == EXR_ATTR_INT ? 'i' : a->kind == EXR_ATTR_FLOAT ? 'f' : 's', m);
        fputc(' ', m);
        put_escaped(m, a->name);
        fputc(' ', m);
        if (a->kind == EXR_ATTR_INT)
            fprintf(m, "%d", a->i);
        else if (a->kind == EXR_ATTR_FLOAT)
            fprintf(m, "%a", (double)a->f);
        else
            put_escaped(m, a->s ? a->s : "");
        fputc('\n', m);
    }
    if (fclose(m) != 0) {
        free(text);
        return NULL;
    }
    return text;
}

static char *names_text(const film *f)
{
    char *text = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&text, &len);
    if (!m)
        return NULL;
    for (int l = 0; l < f->nlayers; l++) {
        fputc('[', m); /* so that the main layer's empty name is a word */
        put_escaped(m, f->names[l]);
        fputc('\n', m);
    }
    if (fclose(m) != 0) {
        free(text);
        return NULL;
    }
    return text;
}

/* What partial_write's fill reads: exr layer k (from 1) is the weight, the
 * samples, the held flags, then the sums of layer k - 4, then the splat
 * pieces of splat_of[k] (a film layer) piece piece_of[k]. */
typedef struct pw_source {
    const film *f;
    const uint32_t *counts;
    const uint8_t *held;
    int *splat_of, *piece_of;
} pw_source;

/* exr_fill_fn: rows [y0, y0 + nrows) of layer k from the film, interleaved. */
static sl_status pw_fill(void *user, int k, int y0, int nrows, float *dst)
{
    const pw_source *s = user;
    const film *f = s->f;
    size_t first = (size_t)y0 * (size_t)f->width, n = (size_t)nrows * (size_t)f->width;
    int nl = f->nlayers;
    for (size_t j = 0; j < n; j++) {
        size_t i = first + j;
        const float *px = &f->data[i * f->stride];
        if (k == 1)
            dst[j] = px[0];
        else if (k == 2)
            dst[j] = (float)s->counts[i];
        else if (k == 3)
            dst[j] = s->held[i] ? 1.0f : 0.0f;
        else if (k < 4 + nl)
            for (size_t c = 0; c < 3; c++)
                dst[3 * j + c] = px[1 + 3 * (size_t)(k - 4) + c];
        else
            for (size_t c = 0; c < 3; c++) {
                int piece = s->piece_of[k];
                uint64_t v = (uint64_t)film_splat_sums(f, i, f->splat_slot[s->splat_of[k]])[c];
                /* lo and mid: 22 bits each; hi: the top 20, with the sign. */
                int64_t part = (int64_t)(piece == 2 ? v >> 44 : (v >> (22 * piece)) & 0x3fffff);
                if (piece == 2 && part >= 1 << 19)
                    part -= 1 << 20;
                dst[3 * j + c] = (float)part;
            }
    }
    return SL_OK;
}

/* Written chunk by chunk from the film (exr_write_rows), so a part of a
 * large frame needs no copy of its film. */
sl_status partial_write(const char *path, const film *f, const uint32_t *counts,
                        const uint8_t *held, const float *main_rgb, const exr_attr *attrs,
                        int nattrs, const partial_info *info)
{
    int nl = f->nlayers;
    /* Per layer its sums; per layer with splats their three pieces. */
    size_t nexr = (size_t)nl + (f->splat ? 3 * (size_t)f->nsplat : 0);
    exr_layer *layers = calloc(nexr + 4, sizeof *layers);
    char(*lnames)[40] = calloc(nexr, sizeof *lnames);
    char *atext = attrs_text(attrs, nattrs), *ntext = names_text(f);
    exr_attr *all = calloc((size_t)nattrs + 12, sizeof *all);
    pw_source src = {f, counts, held, calloc(nexr + 4, sizeof(int)), calloc(nexr + 4, sizeof(int))};
    sl_status st = SL_OK;
    if (!layers || !lnames || !atext || !ntext || !all || !src.splat_of || !src.piece_of) {
        st = error_msg("out of memory");
        goto done;
    }
    int n = 0;
    layers[n++] = (exr_layer){"", 3, main_rgb};
    layers[n++] = (exr_layer){"farm.weight", 1, NULL};
    layers[n++] = (exr_layer){"farm.samples", 1, NULL};
    layers[n++] = (exr_layer){"farm.held", 1, NULL};
    for (int l = 0; l < nl; l++) {
        snprintf(lnames[l], sizeof lnames[l], "farm.sum.%d", l);
        layers[n++] = (exr_layer){lnames[l], 3, NULL};
    }
    static const char *const piece[3] = {"lo", "mid", "hi"};
    for (int l = 0; f->splat && l < nl; l++)
        for (int k = 0; film_has_splats(f, l) && k < 3; k++) {
            char *name = lnames[n - 4];
            snprintf(name, sizeof lnames[0], "farm.splat.%d.%s", l, piece[k]);
            src.splat_of[n] = l;
            src.piece_of[n] = k;
            layers[n++] = (exr_layer){name, 3, NULL};
        }
    char paths[32], sdropped[32];
    snprintf(paths, sizeof paths, "%llu", f->splat_paths);
    snprintf(sdropped, sizeof sdropped, "%llu", f->splats_dropped);
    char fp[32], part[64], range[64];
    snprintf(fp, sizeof fp, "%016" PRIx64, info->fingerprint);
    snprintf(part, sizeof part, "%d/%d", info->part, info->nparts);
    snprintf(range, sizeof range, "%u:%u", info->sample_begin, info->sample_end);
    memcpy(all, attrs, (size_t)nattrs * sizeof *all);
    int na = nattrs;
    all[na++] = (exr_attr){"shadowlayers.farm.format", EXR_ATTR_STRING, FORMAT, 0, 0};
    all[na++] = (exr_attr){"shadowlayers.farm.fingerprint", EXR_ATTR_STRING, fp, 0, 0};
    all[na++] = (exr_attr){"shadowlayers.farm.part", EXR_ATTR_STRING, part, 0, 0};
    all[na++] = (exr_attr){"shadowlayers.farm.samples", EXR_ATTR_STRING, range, 0, 0};
    all[na++] =
        (exr_attr){"shadowlayers.farm.patternSpp", EXR_ATTR_INT, NULL, (int)info->pattern_spp, 0};
    all[na++] =
        (exr_attr){"shadowlayers.farm.interrupted", EXR_ATTR_INT, NULL, info->interrupted, 0};
    all[na++] = (exr_attr){"shadowlayers.farm.adaptive", EXR_ATTR_INT, NULL, info->adaptive, 0};
    all[na++] = (exr_attr){"shadowlayers.farm.layers", EXR_ATTR_STRING, ntext, 0, 0};
    all[na++] = (exr_attr){"shadowlayers.farm.attrs", EXR_ATTR_STRING, atext, 0, 0};
    if (f->splat) {
        all[na++] = (exr_attr){"shadowlayers.farm.splatPaths", EXR_ATTR_STRING, paths, 0, 0};
        all[na++] = (exr_attr){"shadowlayers.farm.splatsDropped", EXR_ATTR_STRING, sdropped, 0, 0};
    }
    st = exr_write_rows(path, f->width, f->height, layers, n, pw_fill, &src, all, na);
done:
    free(src.splat_of);
    free(src.piece_of);
    free(layers);
    free(lnames);
    free(atext);
    free(ntext);
    free(all);
    return st;
}

static bool parse_u32(const char *s, char stop, uint32_t *v, const char **end)
{
    char *e;
    errno = 0;
    unsigned long long x = strtoull(s, &e, 10);
    if (errno || e == s || *e != stop || x > UINT32_MAX)
        return false;
    *v = (uint32_t)x;
    *end = e;
    return true;
}

/* The lines of farm.layers into p->names. */
static bool read_names(partial *p, const char *text)
{
    int n = 0;
    for (const char *s = text; *s; s++)
        n += *s == '\n';
    if (n < 1 || n > FILM_MAX_LAYERS)
        return false;
    p->names = calloc((size_t)n, sizeof *p->names);
    if (!p->names)
        return false;
    const char *s = text;
    for (int l = 0; l < n; l++) {
        const char *e = strchr(s, '\n');
        if (*s != '[' || !e)
            return false;
        p->names[l] = unescape(s + 1, e);
        p->nlayers = l + 1;
        if (!p->names[l])
            return false;
        s = e + 1;
    }
    return true;
}

/* The lines of farm.attrs into p->attrs. */
static bool read_attrs(partial *p, const char *text)
{
    int n = 0;
    for (const char *s = text; *s; s++)
        n += *s == '\n';
    p->attrs = calloc((size_t)n + 1, sizeof *p->attrs);
    if (!p->attrs)
        return false;
    const char *s = text;
    for (int i = 0; i < n; i++) {
        const char *e = strchr(s, '\n');
        const char *sp =
            e && e - s > 2 && s[1] == ' ' ? memchr(s + 2, ' ', (size_t)(e - s - 2)) : NULL;
        if (!sp)
            return false;
        exr_attr *a = &p->attrs[i];
        a->name = unescape(s + 2, sp);
        p->nattrs = i + 1;
        if (!a->name)
            return false;
        char *value = unescape(sp + 1, e), *end;
        if (!value)
            return false;
        if (s[0] == 's') {
            a->kind = EXR_ATTR_STRING;
            a->s = value;
        } else {
            errno = 0;
            if (s[0] == 'i') {
                a->kind = EXR_ATTR_INT;
                long v = strtol(value, &end, 10);
                a->i = (int)v;
                if (v < INT32_MIN || v > INT32_MAX)
                    errno = ERANGE;
            } else {
                a->kind = EXR_ATTR_FLOAT;
                a->f = strtof(value, &end);
            }
            bool ok = !errno && end != value && !*end && (s[0] == 'i' || s[0] == 'f');
            free(value);
            if (!ok)
                return false;
        }
        s = e + 1;
    }
    return true;
}

/* The splat channels of a bdpt part, if it has them, as planes after the
 * sums; what is wrong, or NULL. */
static const char *find_splats(partial *p, const exr_image *h)
{
    const char *paths = exr_image_attr(h, "shadowlayers.farm.splatPaths");
    const char *dropped = exr_image_attr(h, "shadowlayers.farm.splatsDropped");
    if (!paths)
        return NULL;
    char *e1, *e2;
    errno = 0;
    p->splat_paths = strtoull(paths, &e1, 10);
    p->splats_dropped = dropped ? strtoull(dropped, &e2, 10) : 0;
    if (!dropped || errno || *e1 || e1 == paths || *e2 || e2 == dropped)
        return "a bad splat count";
    p->splat = true;
    static const char *const piece[3] = {"lo", "mid", "hi"};
    for (int l = 0; l < p->nlayers; l++) {
        /* A layer light tracing cannot reach has no splat channels at all. */
        char name[64];
        snprintf(name, sizeof name, "farm.splat.%d.lo.R", l);
        if (exr_image_index(h, name) < 0)
            continue;
        p->splat_plane[l] = p->nplanes;
        for (int c = 0; c < 3; c++)
            for (int k = 0; k < 3; k++) {
                snprintf(name, sizeof name, "farm.splat.%d.%s.%c", l, piece[k], "RGB"[c]);
                int ch = exr_image_index(h, name);
                if (ch < 0)
                    return "a splat channel is missing";
                p->sel[p->nplanes++] = ch;
            }
    }
    return NULL;
}

/* Whole numbers in the pieces' ranges only, so that they convert exactly:
 * the splat planes of nrows rows in buf, which starts at plane base. */
static bool splats_valid(const partial *p, const float *buf, int base, size_t nrows)
{
    size_t n = nrows * (size_t)p->width;
    for (int l = 0; l < p->nlayers; l++)
        for (int j = 0; p->splat && p->splat_plane[l] >= 0 && j < 9; j++) {
            const float *ch = buf + (size_t)(p->splat_plane[l] + j - base) * n;
            bool top = j % 3 == 2;
            float lo = top ? -(float)(1 << 19) : 0, hi = (float)(top ? 1 << 19 : 1 << 22);
            for (size_t i = 0; i < n; i++)
                if (!(ch[i] >= lo && ch[i] < hi && ch[i] == floorf(ch[i])))
                    return false;
        }
    return true;
}

/* The header's farm attributes into p; what is wrong, or NULL. */
static const char *parse_header(partial *p, const exr_image *img)
{
    const char *format = exr_image_attr(img, "shadowlayers.farm.format");
    const char *fp = exr_image_attr(img, "shadowlayers.farm.fingerprint");
    const char *part = exr_image_attr(img, "shadowlayers.farm.part");
    const char *range = exr_image_attr(img, "shadowlayers.farm.samples");
    const char *pspp = exr_image_attr(img, "shadowlayers.farm.patternSpp");
    const char *intr = exr_image_attr(img, "shadowlayers.farm.interrupted");
    const char *adap = exr_image_attr(img, "shadowlayers.farm.adaptive");
    const char *names = exr_image_attr(img, "shadowlayers.farm.layers");
    const char *attrs = exr_image_attr(img, "shadowlayers.farm.attrs");
    partial_info *pi = &p->info;
    const char *e;
    uint32_t u, u2;
    char *fe;
    if (strcmp(format, FORMAT) != 0)
        return "a partial-render format this version does not read";
    if (!fp || !part || !range || !pspp || !intr || !adap || !names || !attrs)
        return "a shadowlayers.farm attribute is missing";
    if ((pi->fingerprint = strtoull(fp, &fe, 16), *fe || fe == fp))
        return "a bad fingerprint";
    if (!parse_u32(part, '/', &u, &e) || !parse_u32(e + 1, '\0', &u2, &e) || u > u2 ||
        u2 > 1u << 20)
        return "a bad part";
    if (!parse_u32(range, ':', &pi->sample_begin, &e) ||
        !parse_u32(e + 1, '\0', &pi->sample_end, &e) || pi->sample_begin > pi->sample_end)
        return "a bad sample range";
    if (!read_names(p, names))
        return "a bad layer list";
    if (!read_attrs(p, attrs))
        return "a bad attribute list";
    pi->part = (int)u;
    pi->nparts = (int)u2;
    pi->pattern_spp = (uint32_t)atol(pspp);
    pi->interrupted = atoi(intr) != 0;
    pi->adaptive = atoi(adap) != 0;
    return NULL;
}

/* The planes of partial_rows (partial.h); what is wrong, or NULL. */
static const char *find_planes(partial *p, const exr_image *h)
{
    size_t most = 1 + 3 * (size_t)p->nlayers + 9 * (size_t)p->nlayers;
    p->sel = calloc(most, sizeof *p->sel);
    p->splat_plane = malloc((size_t)p->nlayers * sizeof *p->splat_plane);
    if (!p->sel || !p->splat_plane)
        return "too little memory";
    for (int l = 0; l < p->nlayers; l++)
        p->splat_plane[l] = -1;
    p->sel[p->nplanes++] = exr_image_index(h, "farm.weight");
    if (p->sel[0] < 0)
        return "a channel is missing";
    for (int l = 0; l < p->nlayers; l++)
        for (int c = 0; c < 3; c++) {
            char name[64];
            snprintf(name, sizeof name, "farm.sum.%d.%c", l, "RGB"[c]);
            if ((p->sel[p->nplanes++] = exr_image_index(h, name)) < 0)
                return "a channel is missing";
        }
    return find_splats(p, h);
}

sl_status partial_scan(partial *p, const char *path, uint32_t *counts)
{
    int held_ch = p->held_ch, samples_ch = p->samples_ch;
    int first = 1 + 3 * p->nlayers, nsplat = p->nplanes - first;
    int nsel = 2 + nsplat, band = exr_reader_band(p->reader);
    size_t w = (size_t)p->width, plane = (size_t)band * w;
    int *sel = malloc((size_t)nsel * sizeof *sel);
    float *buf = malloc((size_t)nsel * plane * sizeof *buf);
    float **dst = malloc((size_t)nsel * sizeof *dst);
    sl_status st = sel && buf && dst ? SL_OK : error_msg("%s: out of memory", path);
    for (int y = 0; st == SL_OK && y < p->height; y += band) {
        int n = p->height - y < band ? p->height - y : band;
        /* The splat planes first, at their places in partial_rows' layout less `first`. */
        for (int k = 0; k < nsel; k++) {
            sel[k] = k < nsplat ? p->sel[first + k] : k == nsplat ? held_ch : samples_ch;
            dst[k] = buf + (size_t)k * (size_t)n * w;
        }
        st = exr_reader_rows(p->reader, y, n, sel, nsel, dst);
        if (st == SL_OK && !splats_valid(p, buf, first, (size_t)n))
            st = error_msg("%s: a damaged partial render (a bad splat value)", path);
        const float *held = dst[nsplat], *samples = dst[nsplat + 1];
        for (size_t i = 0; st == SL_OK && i < (size_t)n * w; i++)
            if (held[i] > 0) {
                size_t at = (size_t)y * w + i;
                p->held[at >> 3] |= (uint8_t)(1u << (at & 7));
                if (counts)
                    counts[at] += (uint32_t)samples[i];
            }
    }
    free(sel);
    free(buf);
    free(dst);
    return st;
}

sl_status partial_open(const char *path, partial *out)
{
    memset(out, 0, sizeof *out);
    if (exr_reader_open(path, &out->reader) != SL_OK)
        return SL_ERROR;
    const exr_image *img = exr_reader_header(out->reader);
    if (!exr_image_attr(img, "shadowlayers.farm.format"))
        return error_msg("%s: not a partial render (made by render --part or --sample-range)",
                         path);
    out->width = img->width;
    out->height = img->height;
    const char *why = parse_header(out, img);
    out->held_ch = exr_image_index(img, "farm.held");
    out->samples_ch = exr_image_index(img, "farm.samples");
    if (!why && (out->held_ch < 0 || out->samples_ch < 0))
        why = "a channel is missing";
    if (!why)
        why = find_planes(out, img);
    size_t npix = (size_t)out->width * (size_t)out->height;
    if (!why && !(out->held = calloc(npix / 8 + 1, 1)))
        why = "too little memory";
    if (why)
        return error_msg("%s: a damaged partial render (%s)", path, why);
    return SL_OK;
}

sl_status partial_rows(partial *p, const char *path, int y0, int nrows, float *buf)
{
    float **dst = malloc((size_t)p->nplanes * sizeof *dst);
    if (!dst)
        return error_msg("%s: out of memory", path);
    for (int k = 0; k < p->nplanes; k++)
        dst[k] = buf + (size_t)k * (size_t)nrows * (size_t)p->width;
    sl_status st = exr_reader_rows(p->reader, y0, nrows, p->sel, p->nplanes, dst);
    free(dst);
    /* Checked again: the file is read twice and must not convert out of range. */
    if (st == SL_OK && !splats_valid(p, buf, 0, (size_t)nrows))
        st = error_msg("%s: a damaged partial render (a bad splat value)", path);
    return st;
}

void partial_close(partial *p)
{
    for (int l = 0; p->names && l < p->nlayers; l++)
        free(p->names[l]);
    free(p->names);
    for (int i = 0; p->attrs && i < p->nattrs; i++) {
        free((char *)p->attrs[i].name);
        free((char *)p->attrs[i].s);
    }
    free(p->attrs);
    free(p->held);
    free(p->sel);
    free(p->splat_plane);
    exr_reader_close(p->reader);
    memset(p, 0, sizeof *p);
}
