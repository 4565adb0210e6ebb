/* Render farms: --part I/N parts merged give the full render bit for bit
 * (every channel and every header attribute but the time), with casters,
 * splits and adaptive sampling; a missing part, an overlap and a part of
 * another seed are refused, naming them, and nothing is written;
 * --sample-range parts merged agree with the full render within the float
 * rounding bound of docs/NOTES.md; the same for bdpt, whose parts carry
 * light-tracing splats over the whole frame. merge streams its parts: with
 * exr_read's whole-image cap lowered below a part's size it still merges, to
 * the same bytes, and its previews are those of the full render's layers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "check.h"
#include "check_workdir.h"
#include "io/exr.h"
#include "io/pngio.h"
#include "layers/layer_names.h"
#include "tools/merge.h"

static char dir[256];
static const char *binary;
static char scene[1024];

/* Runs the binary with args in dir; its exit status, stderr in err. */
static int run(const char *args, char *err, size_t n)
{
    char line[8192];
    snprintf(line, sizeof line, "%s %s", binary, args);
    return workdir_sh(dir, line, err, n);
}

static bool load(const char *name, exr_image *img)
{
    return workdir_load(dir, name, img);
}
static bool identical(const char *a, const char *b)
{
    return workdir_identical(dir, a, b);
}
static bool exists(const char *name)
{
    return workdir_exists(dir, name);
}

#define COMMON "--seed 5 --width 40 --threads 2 --quiet --no-preview"
#define LAYERS "--split-lights --split-direct --scattered"

static void test_parts(void)
{
    char err[8192], args[4096];
    snprintf(args, sizeof args, "render %s --spp 8 %s %s -o full.exr", scene, COMMON, LAYERS);
    CHECK(run(args, err, sizeof err) == 0);
    for (int i = 1; i <= 3; i++) {
        snprintf(args, sizeof args, "render %s --spp 8 %s %s --part %d/3 -o p%d.exr", scene, COMMON,
                 LAYERS, i, i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge p3.exr p1.exr p2.exr -o merged.exr --no-preview --quiet", err, sizeof err) ==
          0);
    CHECK(identical("full.exr", "merged.exr"));
    /* A part alone is not the frame: its pixels differ from the full render's. */
    CHECK(!identical("full.exr", "p1.exr"));

    /* Refused, naming the parts, and nothing written. */
    CHECK(run("merge p1.exr p3.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "part 2/3") && strstr(err, "missing"));
    for (int i = 1; i <= 2; i++) {
        snprintf(args, sizeof args, "render %s --spp 8 %s %s --part %d/2 -o h%d.exr", scene, COMMON,
                 LAYERS, i, i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge p1.exr p2.exr p3.exr h1.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "part 2/2") && strstr(err, "missing"));
    CHECK(run("merge p1.exr p2.exr p3.exr h1.exr h2.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "overlap") && strstr(err, "h") && strstr(err, "p"));
    CHECK(run("merge p1.exr p2.exr p3.exr p2.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "both part 2/3") != NULL);
    snprintf(args, sizeof args, "render %s --spp 8 %s %s --part 3/3 --seed 6 -o s3.exr", scene,
             COMMON, LAYERS);
    CHECK(run(args, err, sizeof err) == 0);
    CHECK(run("merge p1.exr p2.exr s3.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "s3.exr") && strstr(err, "different") && strstr(err, "seed"));
    CHECK(run("merge full.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "full.exr") && strstr(err, "not a partial"));
    CHECK(!exists("bad.exr"));
}

/* merge_parts in this process on the parts named (in dir), to out. */
static sl_status merge_here(const char *const *names, int n, const char *out, bool previews)
{
    char paths[8][600], outp[600];
    const char *argv[8];
    for (int i = 0; i < n && i < 8; i++) {
        snprintf(paths[i], sizeof paths[i], "%s/%s", dir, names[i]);
        argv[i] = paths[i];
    }
    snprintf(outp, sizeof outp, "%s/%s", dir, out);
    return merge_parts(argv, n, outp, previews, true);
}

static bool same_bytes(const char *a, const char *b)
{
    char cmd[1400];
    snprintf(cmd, sizeof cmd, "cmp -s %s/%s %s/%s", dir, a, dir, b);
    return system(cmd) == 0;
}

/* Every layer's preview of merge's out (stem.png, stem.<layer>.png) is the
 * preview of that layer of ref, an EXR read whole; the number of layers. */
static int check_previews(const char *ref, const char *stem)
{
    exr_image img;
    if (!load(ref, &img))
        return 0;
    size_t n = (size_t)img.width * (size_t)img.height;
    float *rgb = malloc(n * 3 * sizeof *rgb);
    int layers = 0;
    for (int c = 0; rgb && c < img.nchannels; c++) {
        size_t len = strlen(img.names[c]);
        if (strcmp(img.names[c] + len - 1, "R") != 0 || (len > 1 && img.names[c][len - 2] != '.'))
            continue;
        char layer[256], want[700], got[700];
        snprintf(layer, sizeof layer, "%.*s", (int)(len > 1 ? len - 2 : 0), img.names[c]);
        for (int k = 0; k < 3; k++) {
            char ch[300];
            snprintf(ch, sizeof ch, "%s%s%c", layer, layer[0] ? "." : "", "RGB"[k]);
            const float *v = exr_image_channel(&img, ch);
            for (size_t i = 0; v && i < n; i++)
                rgb[3 * i + (size_t)k] = v[i];
            CHECK(v != NULL);
        }
        snprintf(want, sizeof want, "%s/want.png", dir);
        CHECK(pngio_write_preview(want, img.width, img.height, rgb, 0.0f) == SL_OK);
        snprintf(got, sizeof got, "%s%s%s.png", stem, layer[0] ? "." : "", layer);
        bool same = same_bytes("want.png", got);
        if (!same)
            fprintf(stderr, "preview %s differs\n", got);
        CHECK(same);
        layers++;
    }
    free(rgb);
    exr_image_free(&img);
    return layers;
}

/* Over exr_read's cap (lowered here, in this process): a part is not read
 * whole, yet merge streams it, to the bytes the merge command wrote (and the
 * full render's pixels), with the full render's layers as previews. */
static void test_streamed(void)
{
    char err[8192];
    CHECK(run("merge p3.exr p1.exr p2.exr -o wm.exr --quiet", err, sizeof err) == 0);
    exr_set_whole_image_cap(1000);
    exr_image img;
    CHECK(!load("p1.exr", &img));
    const char *parts[] = {"p3.exr", "p1.exr", "p2.exr"};
    CHECK(merge_here(parts, 3, "sm.exr", true) == SL_OK);
    exr_set_whole_image_cap(0);
    CHECK(same_bytes("wm.exr", "sm.exr"));
    CHECK(identical("full.exr", "sm.exr"));
    int n = check_previews("full.exr", "sm");
    printf("streamed merge: %d previews as the full render's\n", n);
    CHECK(n > 10);
}

static void test_adaptive_parts(void)
{
    char err[8192], args[4096];
    const char *ad = "--target-noise 0.1 --min-spp 4 --max-spp 32";
    snprintf(args, sizeof args, "render %s %s %s -o afull.exr", scene, ad, COMMON);
    CHECK(run(args, err, sizeof err) == 0);
    for (int i = 1; i <= 2; i++) {
        snprintf(args, sizeof args, "render %s %s %s --part %d/2 -o a%d.exr", scene, ad, COMMON, i,
                 i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge a1.exr a2.exr -o amerged.exr --no-preview --quiet", err, sizeof err) == 0);
    CHECK(identical("afull.exr", "amerged.exr"));
    exr_image img;
    CHECK(load("amerged.exr", &img) &&
          exr_image_channel(&img, layer_names_samples_channel(LAYER_NAMES_COMPOSITOR)));
    exr_image_free(&img);
    snprintf(args, sizeof args, "render %s %s %s --sample-range 0:4 -o bad.exr", scene, ad, COMMON);
    CHECK(run(args, err, sizeof err) == 1);
    CHECK(strstr(err, "adaptive") && !exists("bad.exr"));
}

/* Float sums of n non-negative terms in two orders differ by at most 2
 * gamma_{n-1} of the sum; the weight sum likewise, and the ratio's two
 * roundings add 4u: relative (4n + 4) u, u = 2^-24. */
static void test_sample_ranges(void)
{
    char err[8192], args[4096];
    const int spp = 12;
    snprintf(args, sizeof args, "render %s --spp %d %s %s -o rfull.exr", scene, spp, COMMON,
             LAYERS);
    CHECK(run(args, err, sizeof err) == 0);
    const char *ranges[] = {"0:5", "5:6", "6:12"};
    for (int i = 0; i < 3; i++) {
        snprintf(args, sizeof args, "render %s --spp %d %s %s --sample-range %s -o r%d.exr", scene,
                 spp, COMMON, LAYERS, ranges[i], i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge r2.exr r0.exr r1.exr -o rmerged.exr --no-preview --quiet", err, sizeof err) ==
          0);
    exr_image a, b;
    CHECK(load("rfull.exr", &a) && load("rmerged.exr", &b));
    CHECK(a.nchannels == b.nchannels && a.nchannels > 40);
    const double bound = (4.0 * spp + 4) * 0x1p-24;
    double worst = 0;
    long differing = 0;
    size_t n = (size_t)a.width * (size_t)a.height;
    for (int c = 0; c < a.nchannels; c++) {
        const float *o = exr_image_channel(&b, a.names[c]);
        CHECK(o != NULL);
        for (size_t i = 0; o && i < n; i++) {
            double d = fabs((double)o[i] - (double)a.data[c][i]);
            double lim = bound * fabs((double)a.data[c][i]) + 1e-30;
            worst = fmax(worst, d / lim);
            differing += d > 0;
        }
    }
    printf("sample ranges: %ld values differ from the full render, worst at %.3f of the bound\n",
           differing, worst);
    CHECK(worst <= 1);
    CHECK(strcmp(exr_image_attr(&b, "shadowlayers.spp"), "12") == 0);
    exr_image_free(&a);
    exr_image_free(&b);

    /* A missing range, an overlap and a range past the sampler's spp are refused. */
    CHECK(run("merge r0.exr r2.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "samples 5 to 5") != NULL);
    CHECK(run("merge r0.exr r0.exr r1.exr r2.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "overlap") != NULL);
    snprintf(args, sizeof args, "render %s --spp %d %s --sample-range 6:13 -o r9.exr", scene, spp,
             COMMON);
    CHECK(run(args, err, sizeof err) == 1);
    CHECK(!exists("bad.exr") && !exists("r9.exr"));
    /* A prefix of the ranges is a frame of its own: 0..5 of a 12-sample pattern. */
    CHECK(run("merge r0.exr r1.exr -o prefix.exr --no-preview --quiet", err, sizeof err) == 0);
}

/* bdpt: light-tracing splats land anywhere in the frame; every part carries
 * the frame's splat sums (integers), which merge adds. Parts merged give the
 * full render bit for bit; sample ranges agree within the camera side's
 * bound plus the two roundings of the final camera + splat sum: (4n + 6) u,
 * taken as (4n + 8) u for the second-order terms. */
static void test_bdpt(void)
{
    char err[8192], args[4096];
    const int spp = 8;
    const char *bd = "--integrator bdpt --plain";
    snprintf(args, sizeof args, "render %s --spp %d %s %s -o bfull.exr", scene, spp, bd, COMMON);
    CHECK(run(args, err, sizeof err) == 0);
    for (int i = 1; i <= 3; i++) {
        snprintf(args, sizeof args, "render %s --spp %d %s %s --part %d/3 -o bp%d.exr", scene, spp,
                 bd, COMMON, i, i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge bp2.exr bp3.exr bp1.exr -o bmerged.exr --no-preview --quiet", err,
              sizeof err) == 0);
    CHECK(identical("bfull.exr", "bmerged.exr"));
    /* With casters, split and Scattered layers: splats reach the main and Scattered layers. */
    const char *bl = "--integrator bdpt --split-lights --split-direct --scattered";
    snprintf(args, sizeof args, "render %s --spp %d %s %s -o blfull.exr", scene, spp, bl, COMMON);
    CHECK(run(args, err, sizeof err) == 0);
    for (int i = 1; i <= 3; i++) {
        snprintf(args, sizeof args, "render %s --spp %d %s %s --part %d/3 -o blp%d.exr", scene, spp,
                 bl, COMMON, i, i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge blp1.exr blp2.exr blp3.exr -o blmerged.exr --no-preview --quiet", err,
              sizeof err) == 0);
    CHECK(identical("blfull.exr", "blmerged.exr"));
    /* Streamed over exr_read's cap: the same bytes. */
    exr_set_whole_image_cap(1000);
    const char *bl3[] = {"blp1.exr", "blp2.exr", "blp3.exr"};
    CHECK(merge_here(bl3, 3, "blstream.exr", false) == SL_OK);
    exr_set_whole_image_cap(0);
    CHECK(same_bytes("blmerged.exr", "blstream.exr"));
    /* Only those layers have splat channels in the parts. */
    exr_image full, part;
    CHECK(load("blfull.exr", &full) && load("blp2.exr", &part));
    int nscattered = 0, nsplat = 0, nshadow = 0;
    for (int c = 0; c < full.nchannels; c++) {
        size_t len = strlen(full.names[c]);
        bool red = len > 2 && strcmp(full.names[c] + len - 2, ".R") == 0;
        nscattered += red && strncmp(full.names[c], "Scattered.", 10) == 0;
        nshadow += red && strncmp(full.names[c], "Shadow.", 7) == 0;
    }
    for (int c = 0; c < part.nchannels; c++) {
        size_t len = strlen(part.names[c]);
        nsplat += strncmp(part.names[c], "farm.splat.", 11) == 0 && len > 5 &&
                  strcmp(part.names[c] + len - 5, ".lo.R") == 0;
    }
    printf("bdpt parts: %d layers with splat channels, %d Scattered, %d Shadow\n", nsplat,
           nscattered, nshadow);
    CHECK(nscattered >= 1 && nshadow > nscattered && nsplat == 1 + nscattered);
    /* The part rewritten without the main layer's splat channels (its attributes as text,
     * which is how they are read): merged with the others it is refused by name. */
    exr_layer *keep = calloc((size_t)part.nchannels, sizeof *keep);
    exr_attr *attrs = calloc((size_t)part.nattrs, sizeof *attrs);
    int nkeep = 0, nattrs = 0;
    for (int c = 0; keep && c < part.nchannels; c++)
        if (strncmp(part.names[c], "farm.splat.0.", 13) != 0)
            keep[nkeep++] = (exr_layer){part.names[c], 1, part.data[c]};
    for (int a = 0; attrs && a < part.nattrs; a++)
        if (strncmp(part.attr_names[a], "shadowlayers.", 13) == 0)
            attrs[nattrs++] =
                (exr_attr){part.attr_names[a], EXR_ATTR_STRING, part.attr_values[a], 0, 0};
    char cut[600];
    snprintf(cut, sizeof cut, "%s/blp2cut.exr", dir);
    CHECK(keep && attrs && nkeep == part.nchannels - 9 &&
          exr_write(cut, part.width, part.height, keep, nkeep, attrs, nattrs) == SL_OK);
    CHECK(run("merge blp1.exr blp2cut.exr blp3.exr -o blbad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "splats for layer 0") && strstr(err, "blp2cut.exr") && !exists("blbad.exr"));
    /* A splat piece that is not a whole number (in the last band) is refused by name. */
    nkeep = 0;
    for (int c = 0; keep && c < part.nchannels; c++) {
        if (strcmp(part.names[c], "farm.splat.0.lo.G") == 0)
            part.data[c][(size_t)part.width * (size_t)(part.height - 1) + 3] += 0.5f;
        keep[nkeep++] = (exr_layer){part.names[c], 1, part.data[c]};
    }
    snprintf(cut, sizeof cut, "%s/blp2bad.exr", dir);
    CHECK(keep && exr_write(cut, part.width, part.height, keep, nkeep, attrs, nattrs) == SL_OK);
    CHECK(run("merge blp1.exr blp2bad.exr blp3.exr -o blbad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "blp2bad.exr") && strstr(err, "a bad splat value") && !exists("blbad.exr"));
    free(keep);
    free(attrs);
    exr_image_free(&full);
    exr_image_free(&part);
    /* The splats are there: a part holds some outside its own pixels. */
    exr_image p;
    CHECK(load("bp1.exr", &p));
    const float *held = exr_image_channel(&p, "farm.held");
    const float *lo = exr_image_channel(&p, "farm.splat.0.lo.G");
    long outside = 0;
    for (size_t i = 0; held && lo && i < (size_t)p.width * (size_t)p.height; i++)
        outside += held[i] == 0 && lo[i] != 0;
    CHECK(outside > 0);
    exr_image_free(&p);
    /* A part without its splats (a path-traced part) is refused. */
    snprintf(args, sizeof args, "render %s --spp %d --plain %s --part 3/3 -o pt3.exr", scene, spp,
             COMMON);
    CHECK(run(args, err, sizeof err) == 0);
    CHECK(run("merge bp1.exr bp2.exr pt3.exr -o bad.exr --quiet", err, sizeof err) == 1);
    CHECK(strstr(err, "pt3.exr") && !exists("bad.exr"));

    const char *ranges[] = {"0:3", "3:8"};
    for (int i = 0; i < 2; i++) {
        snprintf(args, sizeof args, "render %s --spp %d %s %s --sample-range %s -o br%d.exr", scene,
                 spp, bd, COMMON, ranges[i], i);
        CHECK(run(args, err, sizeof err) == 0);
    }
    CHECK(run("merge br1.exr br0.exr -o brmerged.exr --no-preview --quiet", err, sizeof err) == 0);
    exr_image a, b;
    CHECK(load("bfull.exr", &a) && load("brmerged.exr", &b));
    const double bound = (4.0 * spp + 8) * 0x1p-24;
    double worst = 0;
    size_t n = (size_t)a.width * (size_t)a.height;
    for (int c = 0; c < a.nchannels; c++) {
        const float *o = exr_image_channel(&b, a.names[c]);
        CHECK(o != NULL);
        for (size_t i = 0; o && i < n; i++)
            worst = fmax(worst, fabs((double)o[i] - (double)a.data[c][i]) /
                                    (bound * fabs((double)a.data[c][i]) + 1e-30));
    }
    printf("bdpt sample ranges: worst at %.3f of the bound\n", worst);
    CHECK(worst <= 1);
    exr_image_free(&a);
    exr_image_free(&b);
}

int main(void)
{
    binary = getenv("SL_BINARY");
    const char *src = getenv("SL_SOURCE_DIR");
    if (!binary || !src) {
        printf("SL_BINARY or SL_SOURCE_DIR is not set; skipped\n");
        return 77;
    }
    snprintf(scene, sizeof scene, "%s/scenes/demo.pbrt", src);
    snprintf(dir, sizeof dir, "/tmp/sl_farm_XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    error_set_quiet(true);
    test_parts();
    test_streamed();
    test_adaptive_parts();
    test_sample_ranges();
    test_bdpt();
    char cmd[600];
    snprintf(cmd, sizeof cmd, "ls %s | grep -q tmp", dir);
    CHECK(system(cmd) != 0);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_farm");
}
