/* The real scenes of $SL_SHARED_DIR/scenes: every .pbrt file must load and
 * render to a finite, non-negative, not-all-black image at low resolution;
 * and the Cornell box must match Tungsten's reference render (mean within 1%,
 * median 8x8-block error within 2%). Skips (77) without the shared folder.
 *
 * A file meant only to be included by others (no WorldBegin) must either be
 * rejected with an error or load and render like a scene. */
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "load/builder.h"
#include "check.h"
#include "io/exr.h"
#include "render/render.h"

static bool quick;

#define MAX_FILES 256

static char *files[MAX_FILES];
static int nfiles;

static bool ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

static void collect(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        struct stat st;
        if (stat(path, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode))
            collect(path);
        else if (ends_with(e->d_name, ".pbrt") && nfiles < MAX_FILES)
            files[nfiles++] = strdup(path);
    }
    closedir(d);
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* True if the file has a WorldBegin directive (a whole scene, not a fragment). */
static bool has_world(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return false;
    char buf[8192];
    bool found = false;
    size_t keep = 0;
    for (;;) {
        size_t n = fread(buf + keep, 1, sizeof buf - 1 - keep, f);
        if (n == 0)
            break;
        buf[keep + n] = '\0';
        if (strstr(buf, "WorldBegin")) {
            found = true;
            break;
        }
        /* keep a tail so a word split between reads is still found */
        size_t len = keep + n;
        keep = len < 16 ? len : 16;
        memmove(buf, buf + len - keep, keep);
    }
    fclose(f);
    return found;
}

static render_options low_options(int spp)
{
    render_options o = render_options_default();
    o.quiet = true;
    o.threads = 2;
    o.spp = spp;
    o.seed = 1;
    o.previews = false;
    return o;
}

/* Loads and renders one scene at 48 pixels wide (the scene's aspect), with
 * its own shadow layers when it asks for them. */
static bool smoke(const char *path)
{
    scene s;
    if (builder_load_file(path, &s) != SL_OK) {
        printf("  FAIL load: %s\n", path);
        return false;
    }
    render_options o = low_options(quick ? 1 : 4);
    o.width = 48;
    o.height = (int)lround(48.0 * s.film.yres / (s.film.xres > 0 ? s.film.xres : 1));
    if (o.height < 1)
        o.height = 1;
    render_result r;
    sl_status st = render_scene(&s, &o, &r);
    if (st != SL_OK) {
        printf("  FAIL render: %s\n", path);
        scene_free(&s);
        return false;
    }
    double sum = 0;
    int bad = 0;
    for (int y = 0; y < r.film.height; y++)
        for (int x = 0; x < r.film.width; x++) {
            vec3 v = film_value(&r.film, 0, x, y);
            if (!v3_is_finite(v) || v.x < 0 || v.y < 0 || v.z < 0)
                bad++;
            else
                sum += (double)(v.x + v.y + v.z);
        }
    /* Shadow layers may hold negative values (they are differences), but
     * never non-finite ones. */
    int bad_layers = 0;
    for (int l = 1; l < r.film.nlayers; l++)
        for (int y = 0; y < r.film.height; y++)
            for (int x = 0; x < r.film.width; x++)
                if (!v3_is_finite(film_value(&r.film, l, x, y)))
                    bad_layers++;
    bad += bad_layers;
    double mean = sum / (3.0 * r.film.width * r.film.height);
    bool ok = bad == 0 && mean > 0;
    printf("  %s %s: %dx%d, %u spp, %d layers, mean %.4g, %d bad pixels, %llu dropped, %.2f s\n",
           ok ? "ok  " : "FAIL", path, r.film.width, r.film.height, r.spp, r.film.nlayers, mean,
           bad, r.film.dropped, r.seconds);
    render_result_free(&r);
    scene_free(&s);
    return ok;
}

/* ---- the Cornell box against Tungsten ---- */

static double median(double *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && v[j - 1] > v[j]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Mean ratio and median block error of img (W x H, 3 planes) against ref;
 * flip_x/flip_y read the reference mirrored. */
static void compare(const float *img, const float *ref, int W, int H, bool flip_x, bool flip_y,
                    double *ratio, double *med)
{
    double si = 0, sr = 0;
    int bw = W / 8, bh = H / 8;
    double *err = malloc(sizeof(double) * (size_t)(bw * bh * 3));
    if (!err) {
        *ratio = *med = (double)NAN;
        return;
    }
    int ne = 0;
    for (int by = 0; by < bh; by++)
        for (int bx = 0; bx < bw; bx++)
            for (int c = 0; c < 3; c++) {
                double bi = 0, br = 0;
                for (int y = by * 8; y < by * 8 + 8; y++)
                    for (int x = bx * 8; x < bx * 8 + 8; x++) {
                        int rx = flip_x ? W - 1 - x : x, ry = flip_y ? H - 1 - y : y;
                        bi += (double)img[(size_t)c * W * H + (size_t)y * W + x];
                        br += (double)ref[(size_t)c * W * H + (size_t)ry * W + rx];
                    }
                si += bi, sr += br;
                if (br > 0)
                    err[ne++] = fabs(bi - br) / br;
            }
    *ratio = si / sr;
    *med = ne ? median(err, ne) : (double)NAN;
    free(err);
}

static void cornell(const char *shared)
{
    char path[4096], refpath[4096];
    snprintf(path, sizeof path, "%s/scenes/cornell-box/scene.pbrt", shared);
    snprintf(refpath, sizeof refpath, "%s/scenes/cornell-box/reference/TungstenRender.exr", shared);
    exr_image ref;
    if (exr_read(refpath, &ref) != SL_OK) {
        CHECK(!"the reference does not read");
        return;
    }
    const float *rc[3] = {exr_image_channel(&ref, "R"), exr_image_channel(&ref, "G"),
                          exr_image_channel(&ref, "B")};
    CHECK(rc[0] && rc[1] && rc[2]);
    scene s;
    sl_status st = builder_load_file(path, &s);
    CHECK(st == SL_OK);
    if (st != SL_OK || !rc[0] || !rc[1] || !rc[2]) {
        exr_image_free(&ref);
        return;
    }
    /* Quick (sanitizer) runs: a quarter of the pixels at a quarter of the
     * samples; the mean is then within about 1.5% and the block median within
     * about 4% (the noise, not the bias, grows), so the bounds are 2% and 5%. */
    int res = quick ? 64 : 128, spp = quick ? 64 : 256;
    double mean_tol = quick ? 0.02 : 0.01, block_tol = quick ? 0.05 : 0.02;
    render_options o = low_options(spp);
    o.width = o.height = res;
    o.plain = true;
    render_result r;
    st = render_scene(&s, &o, &r);
    CHECK(st == SL_OK);
    if (st != SL_OK) {
        scene_free(&s);
        exr_image_free(&ref);
        return;
    }
    int W = r.film.width, H = r.film.height;
    CHECK(W == res && H == res);
    CHECK(ref.width % W == 0 && ref.height % H == 0);
    int fx = ref.width / W, fy = ref.height / H;
    float *img = malloc(sizeof(float) * 3 * (size_t)W * (size_t)H);
    float *down = calloc(3 * (size_t)W * (size_t)H, sizeof(float));
    if (img && down && fx > 0 && fy > 0) {
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                vec3 v = film_value(&r.film, 0, x, y);
                for (int c = 0; c < 3; c++) {
                    img[(size_t)c * W * H + (size_t)y * W + x] = v3_get(v, c);
                    double acc = 0;
                    for (int j = 0; j < fy; j++)
                        for (int i = 0; i < fx; i++)
                            acc += (double)
                                rc[c][(size_t)(y * fy + j) * ref.width + (size_t)(x * fx + i)];
                    down[(size_t)c * W * H + (size_t)y * W + x] = (float)(acc / (fx * fy));
                }
            }
        double ratio, med, rx, mx, ry, my;
        compare(img, down, W, H, false, false, &ratio, &med);
        compare(img, down, W, H, true, false, &rx, &mx);
        compare(img, down, W, H, false, true, &ry, &my);
        double ch[3] = {0, 0, 0}, chr[3] = {0, 0, 0};
        for (int c = 0; c < 3; c++)
            for (size_t i = 0; i < (size_t)W * H; i++) {
                ch[c] += (double)img[(size_t)c * W * H + i];
                chr[c] += (double)down[(size_t)c * W * H + i];
            }
        printf("cornell-box: mean ratio per channel R %.4f G %.4f B %.4f\n", ch[0] / chr[0],
               ch[1] / chr[1], ch[2] / chr[2]);
        printf("cornell-box %dx%d %u spp: mean ratio %.4f (render/reference), median block "
               "error %.2f%%; against the reference mirrored left-right %.2f%%, upside down "
               "%.2f%%; %.2f s\n",
               W, H, r.spp, ratio, 100 * med, 100 * mx, 100 * my, r.seconds);
        CHECK_NEAR(ratio, 1.0, mean_tol);
        CHECK(med <= block_tol);
        /* The comparison must see orientation: the box's red and green walls
         * swap places in a mirrored image. */
        CHECK(mx > 2 * med);
    } else {
        CHECK(!"out of memory or bad reference size");
    }
    free(img);
    free(down);
    render_result_free(&r);
    scene_free(&s);
    exr_image_free(&ref);
}

int main(void)
{
    const char *q = getenv("SL_TEST_QUICK");
    quick = q && *q && strcmp(q, "0") != 0;
    const char *shared = getenv("SL_SHARED_DIR");
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/scenes", shared ? shared : "");
    struct stat st;
    if (!shared || !*shared || stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        printf("test_scenes: no shared scenes (SL_SHARED_DIR), skipped\n");
        return 77;
    }
    collect(dir);
    qsort(files, (size_t)nfiles, sizeof files[0], cmp_str);
    printf("%d .pbrt files under %s\n", nfiles, dir);
    CHECK(nfiles > 0);
    int failed = 0, fragments = 0;
    for (int i = 0; i < nfiles; i++) {
        if (!has_world(files[i])) {
            /* An Include fragment: loading it alone must fail cleanly (an
             * error, no crash), or, if it loads, render like a scene. */
            scene s;
            if (builder_load_file(files[i], &s) != SL_OK) {
                printf("  ok   %s: an Include fragment, rejected with an error as it must be\n",
                       files[i]);
                fragments++;
                free(files[i]);
                continue;
            }
            scene_free(&s);
        }
        if (!smoke(files[i])) {
            failed++;
        }
        free(files[i]);
    }
    printf("%d scenes rendered, %d failed, %d fragments rejected\n", nfiles - fragments - failed,
           failed, fragments);
    CHECK(failed == 0);
    cornell(shared);
    return check_done("test_scenes");
}
