#include "render/tiles.h"

#include <stdint.h>
#include <stdlib.h>

#include "base/rng.h"

int tiles_count(int width, int height)
{
    return ((width + TILES_SIZE - 1) / TILES_SIZE) * ((height + TILES_SIZE - 1) / TILES_SIZE);
}

void tiles_rect(int width, int height, int t, int *x0, int *y0, int *x1, int *y1)
{
    int tiles_x = (width + TILES_SIZE - 1) / TILES_SIZE;
    *x0 = (t % tiles_x) * TILES_SIZE;
    *y0 = (t / tiles_x) * TILES_SIZE;
    *x1 = *x0 + TILES_SIZE < width ? *x0 + TILES_SIZE : width;
    *y1 = *y0 + TILES_SIZE < height ? *y0 + TILES_SIZE : height;
}

typedef struct keyed {
    uint64_t key;
    int tile;
} keyed;

static int by_key(const void *a, const void *b)
{
    const keyed *p = a, *q = b;
    if (p->key != q->key)
        return p->key < q->key ? -1 : 1;
    return (p->tile > q->tile) - (p->tile < q->tile);
}

sl_status tiles_deal(int ntiles, int nparts, int *part_of)
{
    if (ntiles <= 0 || nparts <= 0)
        return error_msg("no tiles to deal into %d parts", nparts);
    keyed *k = malloc((size_t)ntiles * sizeof *k);
    if (!k)
        return error_msg("out of memory");
    for (int t = 0; t < ntiles; t++)
        k[t] = (keyed){rng_hash64(0x7113u ^ ((uint64_t)t << 20)), t};
    qsort(k, (size_t)ntiles, sizeof *k, by_key);
    for (int i = 0; i < ntiles; i++)
        part_of[k[i].tile] = 1 + i % nparts;
    free(k);
    return SL_OK;
}

sl_status tiles_of_part(int ntiles, int part, int nparts, int **list, int *n)
{
    *list = NULL;
    *n = 0;
    int *part_of = malloc((size_t)(ntiles > 0 ? ntiles : 1) * sizeof *part_of);
    int *out = malloc((size_t)(ntiles > 0 ? ntiles : 1) * sizeof *out);
    if (!part_of || !out) {
        free(part_of);
        free(out);
        return error_msg("out of memory");
    }
    if (tiles_deal(ntiles, nparts, part_of) != SL_OK) {
        free(part_of);
        free(out);
        return SL_ERROR;
    }
    int m = 0;
    for (int t = 0; t < ntiles; t++)
        if (part_of[t] == part)
            out[m++] = t;
    free(part_of);
    *list = out;
    *n = m;
    return SL_OK;
}
