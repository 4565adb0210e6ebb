/* split: one EXR per layer; what goes where is in split.h. */
#include "tools/split.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "io/pngio.h"
#include "layers/layer_names.h"

/* A safe file name for a layer: the image is "image". */
static void file_stem(const char *layer, char *buf, size_t n)
{
    snprintf(buf, n, "%s", layer[0] ? layer : "image");
    for (char *p = buf; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
              *p == '.' || *p == '_' || *p == '-'))
            *p = '_';
    if (buf[0] == '.')
        buf[0] = '_';
}

/* Writes dir/stem.exr (and .png) from planes (1 or 3 of them). */
static sl_status write_one(const exr_image *img, const char *src_path, const char *dir,
                           const char *stem, const char *layer, const float *const *planes,
                           int nplanes, float exposure, bool previews, bool quiet)
{
    size_t npix = (size_t)img->width * (size_t)img->height;
    float *px = malloc((npix ? npix : 1) * 3 * sizeof *px);
    if (!px)
        return error_msg("out of memory");
    for (size_t i = 0; i < npix; i++)
        for (int c = 0; c < 3; c++)
            px[i * 3 + (size_t)c] = planes[nplanes == 3 ? c : 0][i];
    float *grey = NULL;
    if (nplanes == 1) {
        grey = malloc((npix ? npix : 1) * sizeof *grey);
        if (!grey) {
            free(px);
            return error_msg("out of memory");
        }
        memcpy(grey, planes[0], npix * sizeof *grey);
    }
    size_t plen = strlen(dir) + strlen(stem) + 8;
    char *path = malloc(plen);
    if (!path) {
        free(px);
        free(grey);
        return error_msg("out of memory");
    }
    snprintf(path, plen, "%s/%s.exr", dir, stem);
    exr_layer l = nplanes == 3 ? (exr_layer){"", 3, px} : (exr_layer){"Y", 1, grey};
    exr_attr attrs[] = {
        {"software", EXR_ATTR_STRING, "shadowlayers split", 0, 0},
        {"shadowlayers.layer", EXR_ATTR_STRING, layer, 0, 0},
        {"shadowlayers.splitFrom", EXR_ATTR_STRING, src_path, 0, 0},
    };
    sl_status st = exr_write(path, img->width, img->height, &l, 1, attrs, 3);
    if (st == SL_OK && !quiet)
        printf("%s\n", path);
    if (st == SL_OK && previews) {
        snprintf(path, plen, "%s/%s.png", dir, stem);
        st = pngio_write_preview(path, img->width, img->height, px, exposure);
        if (st == SL_OK && !quiet)
            printf("%s\n", path);
    }
    free(path);
    free(px);
    free(grey);
    return st;
}

sl_status split_write(const exr_image *img, const char *src_path, const char *dir, float exposure,
                      bool previews, bool quiet)
{
    struct stat sb;
    if (stat(dir, &sb) != 0) {
        if (mkdir(dir, 0777) != 0)
            return error_msg("cannot create directory '%s': %s", dir, strerror(errno));
    } else if (!S_ISDIR(sb.st_mode)) {
        return error_msg("'%s' is not a directory", dir);
    }
    int nc = img->nchannels;
    bool *done = calloc((size_t)nc + 1, sizeof *done);
    if (!done)
        return error_msg("out of memory");
    sl_status st = SL_OK;
    static const char *const rgb[3] = {"R", "G", "B"};
    for (int i = 0; i < nc && st == SL_OK; i++) {
        if (done[i])
            continue;
        char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX], stem[LAYER_NAMES_MAX + 16];
        layer_id id;
        layer_names_parse_channel(img->names[i], LAYER_NAMES_ANY, &id, layer, comp);
        /* The layer's R, G, B, when it has all three. */
        const float *planes[3];
        int idx[3] = {-1, -1, -1};
        for (int c = 0; c < 3; c++)
            for (int j = 0; j < nc; j++) {
                char l2[LAYER_NAMES_MAX], c2[LAYER_NAMES_MAX];
                layer_id id2;
                layer_names_parse_channel(img->names[j], LAYER_NAMES_ANY, &id2, l2, c2);
                if (strcmp(l2, layer) == 0 && strcmp(c2, rgb[c]) == 0)
                    idx[c] = j;
            }
        bool is_rgb = idx[0] >= 0 && idx[1] >= 0 && idx[2] >= 0;
        if (is_rgb && (i == idx[0] || i == idx[1] || i == idx[2])) {
            for (int c = 0; c < 3; c++) {
                planes[c] = img->data[idx[c]];
                done[idx[c]] = true;
            }
            file_stem(layer, stem, sizeof stem);
            st = write_one(img, src_path, dir, stem, layer, planes, 3, exposure, previews, quiet);
            continue;
        }
        /* A lone channel: Samples (Samples.Y or the paper's bare Samples)
         * keeps its layer's name, any other its full channel name. */
        done[i] = true;
        planes[0] = img->data[i];
        bool samples = id.kind == LAYER_SAMPLES;
        file_stem(samples ? layer : img->names[i], stem, sizeof stem);
        st = write_one(img, src_path, dir, stem, samples ? layer : img->names[i], planes, 1,
                       exposure, previews, quiet);
    }
    free(done);
    return st;
}
