/* Checkpoints (render --resume). The input is a checkpoint without its
 * trailing checksum, which the harness appends, so parsing goes past the
 * checksum. Byte 0 picks the film (size, layers, squares) and whether the
 * render's own settings and scene hash are taken from the input itself (so
 * that the film and counters are reached) or fixed ones (so that mismatches
 * are). The seeds are checkpoints of every such film. */
#include "fuzz.h"
#include "render/checkpoint.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_setup();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > ((size_t)1 << 20))
        return 0;
    uint8_t sel = data[0];
    data++, size--;
    int w = 1 + (sel & 3), h = 1 + ((sel >> 2) & 1), nl = 1 + ((sel >> 3) & 3);
    bool squares = (sel >> 5) & 1, own = (sel >> 6) & 1;
    film f;
    if (film_init(&f, w, h, squares) != SL_OK)
        abort();
    for (int i = 1; i < nl; i++) {
        char name[16];
        snprintf(name, sizeof name, "L%d", i);
        if (film_add_layer(&f, name) < 0)
            abort();
    }
    if (film_allocate(&f) != SL_OK)
        abort();
    char *settings = strdup("spp 1\nseed 0\n");
    uint64_t hash = 0x1234;
    if (own && size >= 12) {
        /* The input's settings text and scene hash, when its length fits. */
        uint32_t slen;
        memcpy(&slen, data + 8, 4);
        if ((size_t)slen <= size - 12 && size - 12 - slen >= 8) {
            free(settings);
            settings = calloc(1, (size_t)slen + 1);
            if (!settings)
                abort();
            memcpy(settings, data + 12, slen);
            memcpy(&hash, data + 12 + slen, 8);
        }
    }
    uint8_t *file = malloc(size + 8);
    if (!file)
        abort();
    memcpy(file, data, size);
    uint64_t sum = checkpoint_hash(file, size, CHECKPOINT_HASH_INIT);
    memcpy(file + size, &sum, 8);
    const char *path = fuzz_input("in.ckpt", file, size + 8);
    free(file);
    size_t npix = (size_t)w * (size_t)h;
    uint32_t *counts = calloc(npix, sizeof *counts);
    uint8_t *done = calloc(npix, 1);
    checkpoint_counters c;
    int errors = error_error_count();
    sl_status st = checkpoint_read(path, settings, hash, &f, counts, done, &c);
    fuzz_reported(st, errors);
    if (st == SL_OK)
        for (size_t i = 0; i < npix; i++)
            if (done[i] > 1)
                abort();
    free(counts);
    free(done);
    free(settings);
    film_free(&f);
    return 0;
}
