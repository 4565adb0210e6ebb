#include "io/image_cache.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "base/error.h"

typedef struct cache_entry {
    char *path;
    bool is_float, gamma;
    image_wrap wrap;
    image_mip mip;
    int refs;
    struct cache_entry *next;
} cache_entry;

static cache_entry *cache_head;
static int cache_reads;
static pthread_mutex_t cache_lock = PTHREAD_MUTEX_INITIALIZER;

static void entry_free(cache_entry *e)
{
    image_mip_free(&e->mip);
    free(e->path);
    free(e);
}

/* Texels of the pyramid from a read image: RGB (grey replicated, alpha
 * dropped) or, for float textures, pbrt-v3's luminance Y of the stored RGB;
 * then the sRGB decoding when gamma is set. */
static float *convert_texels(const image *img, bool is_float, bool gamma)
{
    size_t n = (size_t)img->width * (size_t)img->height;
    int out_nc = is_float ? 1 : 3;
    float *px = malloc(n * (size_t)out_nc * sizeof *px);
    if (!px)
        return NULL;
    for (size_t i = 0; i < n; i++) {
        const float *src = img->data + i * (size_t)img->nchannels;
        vec3 c = img->nchannels >= 3 ? v3(src[0], src[1], src[2]) : v3s(src[0]);
        if (is_float) {
            float y =
                img->nchannels >= 3 ? 0.212671f * c.x + 0.715160f * c.y + 0.072169f * c.z : c.x;
            px[i] = gamma ? image_srgb_to_linear(y) : y;
        } else {
            px[3 * i + 0] = gamma ? image_srgb_to_linear(c.x) : c.x;
            px[3 * i + 1] = gamma ? image_srgb_to_linear(c.y) : c.y;
            px[3 * i + 2] = gamma ? image_srgb_to_linear(c.z) : c.z;
        }
    }
    return px;
}

const image_mip *image_cache_get(const char *path, bool is_float, bool gamma, image_wrap wrap)
{
    pthread_mutex_lock(&cache_lock);
    for (cache_entry *e = cache_head; e; e = e->next)
        if (e->is_float == is_float && e->gamma == gamma && e->wrap == wrap &&
            strcmp(e->path, path) == 0) {
            e->refs++;
            pthread_mutex_unlock(&cache_lock);
            return &e->mip;
        }
    pthread_mutex_unlock(&cache_lock);

    image img;
    if (image_read(path, &img) != SL_OK)
        return NULL;
    cache_entry *e = calloc(1, sizeof *e);
    float *px = convert_texels(&img, is_float, gamma);
    char *copy = strdup(path);
    sl_status st = SL_ERROR;
    if (!e || !px || !copy)
        error_msg("cannot read '%s': out of memory", path);
    else
        st = image_mip_build(px, img.width, img.height, is_float ? 1 : 3, wrap, &e->mip);
    free(px);
    image_free(&img);
    if (st != SL_OK) {
        free(copy);
        free(e);
        return NULL;
    }
    e->path = copy;
    e->is_float = is_float;
    e->gamma = gamma;
    e->wrap = wrap;
    e->refs = 1;
    pthread_mutex_lock(&cache_lock);
    cache_reads++;
    e->next = cache_head;
    cache_head = e;
    pthread_mutex_unlock(&cache_lock);
    return &e->mip;
}

void image_cache_release(const image_mip *mip)
{
    if (!mip)
        return;
    pthread_mutex_lock(&cache_lock);
    for (cache_entry **pe = &cache_head; *pe; pe = &(*pe)->next)
        if (&(*pe)->mip == mip) {
            cache_entry *e = *pe;
            if (--e->refs <= 0) {
                *pe = e->next;
                entry_free(e);
            }
            break;
        }
    pthread_mutex_unlock(&cache_lock);
}

int image_cache_reads(void)
{
    pthread_mutex_lock(&cache_lock);
    int n = cache_reads;
    pthread_mutex_unlock(&cache_lock);
    return n;
}

int image_cache_size(void)
{
    pthread_mutex_lock(&cache_lock);
    int n = 0;
    for (cache_entry *e = cache_head; e; e = e->next)
        n++;
    pthread_mutex_unlock(&cache_lock);
    return n;
}
