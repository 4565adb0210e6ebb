/* Long renders: a real SIGINT to a real process leaves a whole, valid EXR;
 * resuming its checkpoint gives the uninterrupted render bit for bit; a
 * corrupt or mismatched checkpoint is refused and nothing is overwritten;
 * a time budget is kept; adaptive sampling reaches the target noise with
 * fewer samples than uniform sampling at the same worst-pixel noise. */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "load/builder.h"
#include "check.h"
#include "check_names.h"
#include "io/exr.h"
#include "render/render.h"

#define SIZE "--width 64 --height 48"

static char dir[256];
static const char *binary;
static char scene_path[1024];
static bool quick;

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static void path_in(const char *name, char *buf, size_t n)
{
    snprintf(buf, n, "%s/%s", dir, name);
}

static bool exists(const char *name)
{
    char p[512];
    struct stat sb;
    path_in(name, p, sizeof p);
    return stat(p, &sb) == 0;
}

/* A whole file in memory; *n its size. NULL if absent. */
static unsigned char *slurp(const char *name, size_t *n)
{
    char p[512];
    path_in(name, p, sizeof p);
    FILE *f = fopen(p, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    unsigned char *buf = malloc(len > 0 ? (size_t)len : 1);
    *n = buf ? fread(buf, 1, (size_t)len, f) : 0;
    fclose(f);
    return buf;
}

static void spit(const char *name, const void *data, size_t n)
{
    char p[512];
    path_in(name, p, sizeof p);
    FILE *f = fopen(p, "wb");
    if (f) {
        fwrite(data, 1, n, f);
        fclose(f);
    }
}

/* Runs the binary through the shell in dir; returns its exit status, stderr in err. */
static int run(const char *args, char *err, size_t n)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd %s && %s %s 2>%s/stderr.txt >/dev/null", dir, binary, args, dir);
    int st = system(cmd);
    size_t len = 0;
    unsigned char *e = slurp("stderr.txt", &len);
    len = len < n - 1 ? len : n - 1;
    if (e)
        memcpy(err, e, len);
    err[len] = '\0';
    free(e);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Starts the binary with argv (NULL-terminated, without argv[0]) in dir. */
static pid_t start(const char *const *args)
{
    pid_t pid = fork();
    if (pid == 0) {
        if (chdir(dir) != 0)
            _exit(127);
        char errp[512];
        snprintf(errp, sizeof errp, "%s/child_stderr.txt", dir);
        int fd = open(errp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0)
            dup2(fd, 2);
        const char *argv[64];
        int n = 0;
        argv[n++] = binary;
        for (int i = 0; args[i] && n < 63; i++)
            argv[n++] = args[i];
        argv[n] = NULL;
        execv(binary, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

/* Interrupts a render with a real signal once its first checkpoint exists.
 * Returns the exit status (-1 if it did not exit normally). */
static int render_and_interrupt(const char *const *args, const char *ckpt, int sig)
{
    pid_t pid = start(args);
    if (pid < 0)
        return -1;
    for (int i = 0; i < 60000 && !exists(ckpt); i++)
        sleep_ms(1);
    kill(pid, sig);
    int st;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
        ;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static bool read_exr(const char *name, exr_image *img)
{
    char p[512];
    path_in(name, p, sizeof p);
    return exr_read(p, img) == SL_OK;
}

/* Every channel of a is in b with the same bits (and the same channel set,
 * except a Samples channel in a when ignore_samples). */
static bool same_pixels(const exr_image *a, const exr_image *b)
{
    if (a->width != b->width || a->height != b->height || a->nchannels != b->nchannels)
        return false;
    size_t n = (size_t)a->width * (size_t)a->height;
    for (int c = 0; c < a->nchannels; c++) {
        const float *other = exr_image_channel(b, a->names[c]);
        if (!other || memcmp(a->data[c], other, n * sizeof(float)) != 0)
            return false;
    }
    return true;
}

static void test_interrupt_and_resume(void)
{
    /* Big enough that the signal, sent as soon as the first pass is checkpointed,
     * arrives well before the end. */
    const char *spp = quick ? "64" : "256";
    char err[16384];
    char args[2048];
    /* The uninterrupted render. */
    snprintf(args, sizeof args,
             "render %s --spp %s --seed 3 %s --threads 2 -o full.exr --quiet "
             "--no-preview",
             scene_path, spp, SIZE);
    CHECK(run(args, err, sizeof err) == 0);

    /* SIGINT once the first pass is checkpointed: exit 130, the image reached so far. */
    const char *a1[] = {"render",
                        scene_path,
                        "--spp",
                        spp,
                        "--seed",
                        "3",
                        "--threads",
                        "2",
                        "--width",
                        "64",
                        "--height",
                        "48",
                        "-o",
                        "part.exr",
                        "--no-preview",
                        "--quiet",
                        "--checkpoint",
                        "ck.bin",
                        "--checkpoint-every",
                        "0",
                        "--stats",
                        "part.json",
                        NULL};
    int rc = render_and_interrupt(a1, "ck.bin", SIGINT);
    CHECK(rc == 130);
    size_t nj = 0;
    char *json = (char *)slurp("part.json", &nj);
    json = json ? realloc(json, nj + 1) : NULL;
    if (json)
        json[nj] = '\0';
    CHECK(json && strstr(json, "\"interrupted\": true"));
    free(json);
    size_t n = 0;
    unsigned char *msg = slurp("child_stderr.txt", &n);
    CHECK(msg && strstr((char *)msg, "interrupted by SIGINT"));
    free(msg);
    exr_image part = {0}, full = {0};
    bool okp = read_exr("part.exr", &part), okf = read_exr("full.exr", &full);
    CHECK(okp && okf);
    if (okp && okf) {
        /* Whole and valid: every channel of the full render plus Samples, all finite;
         * every pixel has at least one sample and fewer than spp somewhere. */
        CHECK(part.nchannels == full.nchannels + 1);
        for (int c = 0; c < full.nchannels; c++)
            CHECK(exr_image_channel(&part, full.names[c]) != NULL);
        const float *samples =
            exr_image_channel(&part, layer_names_samples_channel(LAYER_NAMES_COMPOSITOR));
        CHECK(samples != NULL);
        size_t np = (size_t)part.width * (size_t)part.height;
        bool finite = true;
        for (int c = 0; c < part.nchannels; c++)
            for (size_t i = 0; i < np; i++)
                finite = finite && isfinite(part.data[c][i]);
        CHECK(finite);
        float lo = 1e30f, hi = 0;
        for (size_t i = 0; samples && i < np; i++)
            lo = fminf(lo, samples[i]), hi = fmaxf(hi, samples[i]);
        printf("interrupted render: pixels have %g to %g of %s samples\n", (double)lo, (double)hi,
               spp);
        CHECK(lo >= 1 && lo < (float)atoi(spp));
        /* Unbiased: its mean difference to the full render is within 5 standard errors. */
        const float *pr = exr_image_channel(&part, "R"), *fr = exr_image_channel(&full, "R");
        double s = 0, s2 = 0;
        for (size_t i = 0; pr && fr && i < np; i++) {
            double d = (double)pr[i] - (double)fr[i];
            s += d, s2 += d * d;
        }
        double mean = s / (double)np, se = sqrt((s2 / (double)np - mean * mean) / (double)np);
        printf("interrupted vs full: mean difference %.3g, standard error %.3g\n", mean, se);
        CHECK(se > 0 && fabs(mean) < 5 * se);
    }
    exr_image_free(&part);
    size_t nck = 0;
    unsigned char *ck = slurp("ck.bin", &nck);
    CHECK(ck != NULL);
    if (ck)
        spit("ck_saved.bin", ck, nck);
    free(ck);

    /* Resumed with another thread count: the uninterrupted render, bit for bit. */
    snprintf(args, sizeof args,
             "render %s --spp %s --seed 3 %s --threads 1 -o resumed.exr --quiet "
             "--no-preview --resume ck.bin --stats resumed.json",
             scene_path, spp, SIZE);
    CHECK(run(args, err, sizeof err) == 0);
    exr_image res = {0};
    bool okr = read_exr("resumed.exr", &res);
    CHECK(okr && okf && same_pixels(&res, &full));
    exr_image_free(&res);
    CHECK(exists("resumed.json"));

    /* SIGTERM: 143, and a whole image too. */
    const char *a2[] = {"render",
                        scene_path,
                        "--spp",
                        spp,
                        "--seed",
                        "3",
                        "--width",
                        "64",
                        "--height",
                        "48",
                        "-o",
                        "term.exr",
                        "--no-preview",
                        "--quiet",
                        "--checkpoint",
                        "ck_term.bin",
                        "--checkpoint-every",
                        "0",
                        NULL};
    CHECK(render_and_interrupt(a2, "ck_term.bin", SIGTERM) == 143);
    exr_image term = {0};
    CHECK(read_exr("term.exr", &term) &&
          exr_image_channel(&term, layer_names_samples_channel(LAYER_NAMES_COMPOSITOR)) != NULL);
    exr_image_free(&term);

    /* Refused checkpoints: a clear message, exit 1, the output and the checkpoint untouched. */
    size_t nsaved = 0;
    unsigned char *saved = slurp("ck_saved.bin", &nsaved);
    if (!saved || nsaved < 1000) {
        CHECK(!"no checkpoint saved");
        free(saved);
        exr_image_free(&full);
        return;
    }
    spit("keep.exr", "not an image, must survive", 26);
    struct {
        const char *what, *extra, *expect;
    } cases[] = {
        {"corrupt", "", "corrupt"},
        {"truncated", "", "truncated"},
        {"garbage", "", "not a shadowlayers checkpoint"},
        {"other seed", "--seed 4", "other settings"},
        {"other size", "--width 20 --height 16", "other settings"},
        {"other spp", "--spp 8", "spp"},
        {"plain", "--plain", "other settings"},
        {"other scene", "", "another scene"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        unsigned char *copy = malloc(nsaved);
        memcpy(copy, saved, nsaved);
        size_t len = nsaved;
        if (k == 0)
            copy[nsaved / 2] ^= 0x10;
        if (k == 1)
            len = nsaved / 2;
        if (k == 2)
            memset(copy, 'x', len = 64);
        spit("bad.bin", copy, len);
        free(copy);
        char scene_arg[1100];
        snprintf(scene_arg, sizeof scene_arg, "%s", scene_path);
        if (k == 7) {
            /* The same scene with one more comment is another file text. */
            size_t ns = 0;
            unsigned char *text = NULL;
            FILE *f = fopen(scene_path, "rb");
            if (f) {
                text = malloc(1 << 16);
                ns = fread(text, 1, 1 << 16, f);
                fclose(f);
            }
            char p[512];
            path_in("other.pbrt", p, sizeof p);
            FILE *o = fopen(p, "wb");
            if (o && text) {
                fwrite(text, 1, ns, o);
                fputs("# changed\n", o);
            }
            if (o)
                fclose(o);
            free(text);
            snprintf(scene_arg, sizeof scene_arg, "other.pbrt");
        }
        const char *seed = strstr(cases[k].extra, "--seed") ? "" : "--seed 3";
        const char *sppf = strstr(cases[k].extra, "--spp") ? "" : "--spp";
        const char *size = strstr(cases[k].extra, "--width") ? "" : SIZE;
        snprintf(args, sizeof args, "render %s %s %s %s %s %s --resume bad.bin -o keep.exr --quiet",
                 scene_arg, sppf, *sppf ? spp : "", seed, size, cases[k].extra);
        rc = run(args, err, sizeof err);
        bool said = strstr(err, cases[k].expect) != NULL;
        if (rc != 1 || !said)
            printf("%s: exit %d, message: %s\n", cases[k].what, rc, err);
        else
            printf("%s: refused: %s", cases[k].what, err);
        CHECK(rc == 1);
        CHECK(said);
        size_t nk = 0;
        unsigned char *kept = slurp("keep.exr", &nk);
        CHECK(kept && nk == 26 && memcmp(kept, "not an image, must survive", 26) == 0);
        free(kept);
        size_t nb = 0;
        unsigned char *b = slurp("bad.bin", &nb);
        CHECK(b && nb == len);
        free(b);
    }
    free(saved);
    exr_image_free(&full);
}

/* --time: whole passes until the budget is spent, a uniform image. */
static void test_time_budget(void)
{
    char err[16384], args[2048];
    snprintf(args, sizeof args,
             "render %s --time 0.5 --seed 1 -o timed.exr --no-preview --stats timed.json",
             scene_path);
    CHECK(run(args, err, sizeof err) == 0);
    CHECK(strstr(err, "time budget 0.50 s") != NULL);
    printf("%s", err);
    exr_image img = {0};
    CHECK(read_exr("timed.exr", &img));
    CHECK(exr_image_channel(&img, layer_names_samples_channel(LAYER_NAMES_COMPOSITOR)) ==
          NULL); /* whole passes: every pixel alike */
    exr_image_free(&img);
    size_t n = 0;
    char *json = (char *)slurp("timed.json", &n);
    CHECK(json && strstr(json, "\"time_budget\""));
    if (json) {
        char *p = strstr(json, "\"seconds\": ");
        double secs = p ? atof(p + 11) : 0;
        CHECK(secs >= 0.5);
        json = realloc(json, n + 1);
        json[n] = '\0';
        CHECK(strstr(json, "\"zero_radiance_fraction\"") && strstr(json, "\"Shadow.Ball\""));
    }
    free(json);
}

/* Per-sample variance (mean over channels) and mean absolute value of a layer
 * at a pixel, from the film's sums over n unit-weight samples. */
static void pixel_moments(const film *f, int layer, int x, int y, unsigned n, double *var,
                          double *mean)
{
    float sum[3], sq[3];
    film_sums(f, layer, x, y, sum, sq);
    *var = *mean = 0;
    for (int c = 0; c < 3; c++) {
        double m = (double)sum[c] / n;
        *mean += fabs(m) / 3;
        *var += ((double)sq[c] / n - m * m) * n / (n - 1.0) / 3;
    }
}

/* Adaptive sampling against an independent high-spp uniform reference: its
 * per-pixel per-sample relative variance says what error each pixel of the
 * adaptive render really has, and how many uniform samples give the same
 * worst-pixel error. */
static void test_adaptive(void)
{
    scene s;
    if (builder_load_file(scene_path, &s) != SL_OK) {
        CHECK(!"scene failed to load");
        return;
    }
    const float target = quick ? 0.2f : 0.1f;
    const int max_spp = quick ? 1024 : 4096, ref_spp = quick ? 256 : 1024;
    render_options o = render_options_default();
    o.quiet = true;
    o.previews = false;
    o.threads = 2;
    o.seed = 11;
    o.target_noise = target;
    o.min_spp = 16;
    o.max_spp = max_spp;
    render_result ad, ad2, ref;
    bool ok = render_scene(&s, &o, &ad) == SL_OK;
    /* Thread count does not change an adaptive render. */
    o.threads = 1;
    bool ok2 = render_scene(&s, &o, &ad2) == SL_OK;
    render_options u = render_options_default();
    u.quiet = true;
    u.previews = false;
    u.squares = true;
    u.seed = 12345;
    u.spp = ref_spp;
    bool okr = render_scene(&s, &u, &ref) == SL_OK;
    CHECK(ok && ok2 && okr);
    if (ok && ok2 && okr) {
        const film *fa = &ad.film, *fr = &ref.film;
        size_t np = (size_t)fa->width * (size_t)fa->height;
        CHECK(memcmp(fa->data, ad2.film.data, np * fa->stride * sizeof(float)) == 0);
        CHECK(memcmp(ad.counts, ad2.counts, np * sizeof *ad.counts) == 0);
        int layers[2] = {0, film_find_layer(fr, "Shadow.Ball")};
        CHECK(layers[1] > 0);
        /* Per pixel: the reference's per-sample relative variance r2 (worst layer that the
         * pixel contributes to), so the adaptive pixel's expected relative error is
         * sqrt(r2 / n) and uniform sampling needs r2 / e^2 samples for error e. */
        double worst_ad = 0, worst_r2 = 0, total_ad = 0, sum_e2 = 0;
        size_t over = 0, counted = 0;
        for (int y = 0; y < fa->height; y++)
            for (int x = 0; x < fa->width; x++) {
                size_t i = (size_t)y * (size_t)fa->width + (size_t)x;
                /* The image relative to itself, the shadow layer relative to the
                 * unshadowed value |I| + |S|, as the adaptive criterion says. */
                double vi, mi, vs, ms, r2 = 0;
                pixel_moments(fr, layers[0], x, y, (unsigned)ref_spp, &vi, &mi);
                pixel_moments(fr, layers[1], x, y, (unsigned)ref_spp, &vs, &ms);
                if (mi > 0)
                    r2 = vi / (mi * mi);
                if (ms > 0)
                    r2 = fmax(r2, vs / ((mi + ms) * (mi + ms)));
                total_ad += ad.counts[i];
                worst_r2 = fmax(worst_r2, r2);
                double e = sqrt(r2 / ad.counts[i]);
                worst_ad = fmax(worst_ad, e);
                if (ad.counts[i] < (unsigned)max_spp) {
                    counted++;
                    over += e > 1.5 * (double)target;
                    sum_e2 += e * e;
                }
            }
        double uniform_spp = ceil(worst_r2 / (worst_ad * worst_ad));
        double total_uniform = uniform_spp * (double)np;
        printf("adaptive (target %g, %d..%d spp): %.0f samples (%.1f spp on average, %llu pixels "
               "at the maximum), worst-pixel error %.3g by the reference\n",
               (double)target, 16, max_spp, total_ad, total_ad / (double)np, ad.pixels_at_max,
               worst_ad);
        printf("uniform at the same worst-pixel error: %.0f spp, %.0f samples (%.2fx the "
               "adaptive)\n",
               uniform_spp, total_uniform, total_uniform / total_ad);
        printf("pixels below max spp: RMS error %.3g by the reference; %zu of %zu over 1.5x "
               "the target\n",
               sqrt(sum_e2 / (double)(counted ? counted : 1)), over, counted);
        CHECK(total_ad < total_uniform);
        /* The target is reached: the RMS of the real errors is about the target (each
         * pixel stops a little under it, but from a noisy estimate of its error, so a
         * few stop too early: not many). */
        CHECK(counted > 0 && sqrt(sum_e2 / (double)counted) < 1.25 * (double)target);
        CHECK((double)over <= 0.1 * (double)counted);
        CHECK(ad.spp_min >= 16 && ad.spp <= (unsigned)max_spp);
        /* Unbiased within statistics: the mean over pixels of the main layer difference,
         * with its standard error from the spread of the differences. */
        double sd = 0, sd2 = 0;
        for (int y = 0; y < fa->height; y++)
            for (int x = 0; x < fa->width; x++) {
                double d = (double)film_value(fa, 0, x, y).x - (double)film_value(fr, 0, x, y).x;
                sd += d, sd2 += d * d;
            }
        double mean = sd / (double)np, se = sqrt((sd2 / (double)np - mean * mean) / (double)np);
        printf("adaptive vs reference: mean difference %.3g, standard error %.3g\n", mean, se);
        CHECK(fabs(mean) < 5 * se);
    }
    if (ok)
        render_result_free(&ad);
    if (ok2)
        render_result_free(&ad2);
    if (okr)
        render_result_free(&ref);
    scene_free(&s);
}

int main(void)
{
    binary = getenv("SL_BINARY");
    const char *src = getenv("SL_SOURCE_DIR");
    quick = getenv("SL_TEST_QUICK") != NULL;
    if (!binary || !src) {
        printf("SL_BINARY or SL_SOURCE_DIR is not set; skipped\n");
        return 77;
    }
    snprintf(scene_path, sizeof scene_path, "%s/tests/scenes/long_adaptive.pbrt", src);
    snprintf(dir, sizeof dir, "/tmp/sl_long_XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    error_set_quiet(true);
    test_interrupt_and_resume();
    test_time_budget();
    test_adaptive();

    /* No temporary files are left behind. */
    char cmd[600];
    snprintf(cmd, sizeof cmd, "ls %s | grep -q tmp", dir);
    CHECK(system(cmd) != 0);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_long_renders");
}
