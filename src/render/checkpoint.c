#include "render/checkpoint.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/fileio.h"

static const char magic[8] = {'S', 'L', 'C', 'K', 'P', 'T', '1', '\n'};

uint64_t checkpoint_hash(const void *data, size_t n, uint64_t h)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

bool checkpoint_hash_file(const char *path, uint64_t *out)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return false;
    uint64_t h = CHECKPOINT_HASH_INIT;
    unsigned char buf[65536];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, fp)) > 0)
        h = checkpoint_hash(buf, n, h);
    bool ok = !ferror(fp);
    fclose(fp);
    *out = h;
    return ok;
}

static size_t counters_size(void)
{
    return 8 + 6 * 8 + INTEGRATOR_LENGTH_BINS * 8 + 4 + 4;
}

static size_t body_size(size_t settings_len, size_t npix, size_t stride)
{
    return sizeof magic + 4 + settings_len + 8 + 4 * 4 + 8 + counters_size() + 4 * npix + npix +
           4 * npix * stride;
}

static void put(unsigned char **p, const void *src, size_t n)
{
    memcpy(*p, src, n);
    *p += n;
}

static void get(const unsigned char **p, void *dst, size_t n)
{
    memcpy(dst, *p, n);
    *p += n;
}

static void put_counters(unsigned char **p, const checkpoint_counters *c)
{
    put(p, &c->seconds, 8);
    const unsigned long long v[6] = {c->samples,          c->rays,  c->shadow_rays,
                                     c->zero_connections, c->paths, c->dropped};
    put(p, v, sizeof v);
    put(p, c->length_hist, sizeof c->length_hist);
    put(p, &c->pass_target, 4);
    put(p, &c->passes, 4);
}

static void get_counters(const unsigned char **p, checkpoint_counters *c)
{
    get(p, &c->seconds, 8);
    unsigned long long v[6];
    get(p, v, sizeof v);
    c->samples = v[0], c->rays = v[1], c->shadow_rays = v[2];
    c->zero_connections = v[3], c->paths = v[4], c->dropped = v[5];
    get(p, c->length_hist, sizeof c->length_hist);
    get(p, &c->pass_target, 4);
    get(p, &c->passes, 4);
}

/* Light-tracing splats (bdpt) follow the sums. */
static size_t splat_bytes(const film *f)
{
    return f->splat ? 8 * 3 * (size_t)f->width * (size_t)f->height * (size_t)f->nlayers : 0;
}

sl_status checkpoint_write(const char *path, const char *settings, uint64_t scene_hash,
                           const film *f, const uint32_t *counts, const uint8_t *done,
                           const checkpoint_counters *c)
{
    size_t npix = (size_t)f->width * (size_t)f->height;
    uint32_t slen = (uint32_t)strlen(settings);
    size_t n = body_size(slen, npix, f->stride) + splat_bytes(f);
    unsigned char *buf = malloc(n + 8);
    if (!buf)
        return error_msg("out of memory for the checkpoint %s", path);
    unsigned char *p = buf;
    put(&p, magic, sizeof magic);
    put(&p, &slen, 4);
    put(&p, settings, slen);
    put(&p, &scene_hash, 8);
    int32_t dims[3] = {f->width, f->height, f->nlayers};
    uint32_t squares = f->squares;
    uint64_t stride = f->stride;
    put(&p, dims, sizeof dims);
    put(&p, &squares, 4);
    put(&p, &stride, 8);
    put_counters(&p, c);
    put(&p, counts, 4 * npix);
    put(&p, done, npix);
    put(&p, f->data, 4 * npix * f->stride);
    if (f->splat)
        put(&p, f->splat, splat_bytes(f));
    uint64_t h = checkpoint_hash(buf, n, CHECKPOINT_HASH_INIT);
    put(&p, &h, 8);

    char *tmp = fileio_temp_path(path);
    FILE *fp = tmp ? fopen(tmp, "wb") : NULL;
    bool ok = fp && fwrite(buf, 1, n + 8, fp) == n + 8;
    if (fp && fclose(fp) != 0)
        ok = false;
    free(buf);
    sl_status st;
    if (ok) {
        st = fileio_commit(tmp, path);
    } else {
        fileio_discard(tmp);
        st = error_msg("cannot write the checkpoint %s", path);
    }
    free(tmp);
    return st;
}

/* The first line where the two settings texts differ, for the message. */
static void first_difference(const char *a, const char *b, char *buf, size_t n)
{
    while (*a || *b) {
        size_t la = strcspn(a, "\n"), lb = strcspn(b, "\n");
        if (la != lb || memcmp(a, b, la) != 0) {
            snprintf(buf, n, "\"%.*s\" in the checkpoint, \"%.*s\" in this render",
                     (int)(la < 200 ? la : 200), a, (int)(lb < 200 ? lb : 200), b);
            return;
        }
        a += la + (a[la] == '\n');
        b += lb + (b[lb] == '\n');
    }
    snprintf(buf, n, "(no line differs)");
}

sl_status checkpoint_read(const char *path, const char *settings, uint64_t scene_hash, film *f,
                          uint32_t *counts, uint8_t *done, checkpoint_counters *c)
{
    /* The file is the expected body plus a settings text of another length
     * at most: a larger one cannot be this render's, and is refused before
     * anything is allocated for it. */
    size_t npix = (size_t)f->width * (size_t)f->height;
    size_t expect = body_size(strlen(settings), npix, f->stride) + 8;
    unsigned char *buf = NULL;
    size_t len = 0;
    if (fileio_read(path, expect + CHECKPOINT_MAX_SETTINGS, &buf, &len) != SL_OK)
        return SL_ERROR;
    sl_status st = SL_ERROR;
    /* Every length below is checked against what is left before it is used,
     * as a difference of sizes that cannot wrap. */
    if (len < sizeof magic + 4 + 8 + 8 || memcmp(buf, magic, sizeof magic) != 0) {
        error_msg("%s is not a shadowlayers checkpoint", path);
        goto done;
    }
    uint64_t stored;
    memcpy(&stored, buf + len - 8, 8);
    if (checkpoint_hash(buf, len - 8, CHECKPOINT_HASH_INIT) != stored) {
        error_msg("the checkpoint %s is corrupt or truncated (its checksum does not match); "
                  "refusing to resume from it",
                  path);
        goto done;
    }
    const unsigned char *p = buf + sizeof magic;
    uint32_t slen;
    get(&p, &slen, 4);
    /* len >= header + scene hash + checksum, checked above. */
    if ((size_t)slen > len - (size_t)(p - buf) - 8 - 8) {
        error_msg("the checkpoint %s is corrupt (bad settings length)", path);
        goto done;
    }
    char *their = malloc((size_t)slen + 1);
    if (!their) {
        error_msg("out of memory");
        goto done;
    }
    get(&p, their, slen);
    their[slen] = '\0';
    uint64_t their_hash;
    get(&p, &their_hash, 8);
    if (their_hash != scene_hash) {
        error_msg("the checkpoint %s was made from another scene (or the scene file has changed "
                  "since); refusing to resume from it",
                  path);
        free(their);
        goto done;
    }
    if (strcmp(their, settings) != 0) {
        char diff[600];
        first_difference(their, settings, diff, sizeof diff);
        error_msg("the checkpoint %s was made with other settings: %s; refusing to resume from it",
                  path, diff);
        free(their);
        goto done;
    }
    free(their);
    int32_t dims[3];
    uint32_t squares;
    uint64_t stride;
    if (len - (size_t)(p - buf) < sizeof dims + 12 + 8) {
        error_msg("the checkpoint %s is truncated", path);
        goto done;
    }
    get(&p, dims, sizeof dims);
    get(&p, &squares, 4);
    get(&p, &stride, 8);
    if (dims[0] != f->width || dims[1] != f->height || dims[2] != f->nlayers ||
        squares != (uint32_t)f->squares || stride != f->stride ||
        len != body_size(slen, npix, f->stride) + splat_bytes(f) + 8) {
        error_msg("the checkpoint %s does not match this render's film (%dx%d, %d layers)", path,
                  f->width, f->height, f->nlayers);
        goto done;
    }
    checkpoint_counters cc;
    get_counters(&p, &cc);
    const unsigned char *pc = p, *pd = p + 4 * npix;
    for (size_t i = 0; i < npix; i++)
        if (pd[i] > 1) {
            error_msg("the checkpoint %s is corrupt (bad pixel state)", path);
            goto done;
        }
    get(&pc, counts, 4 * npix);
    get(&pd, done, npix);
    memcpy(f->data, pd, 4 * npix * f->stride);
    if (f->splat)
        memcpy(f->splat, pd + 4 * npix * f->stride, splat_bytes(f));
    f->dropped = cc.dropped;
    *c = cc;
    st = SL_OK;
done:
    free(buf);
    return st;
}
