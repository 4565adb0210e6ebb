/* The command line as users meet it: help, bad flags, malformed scenes with
 * file:line:col, unknown casters, outputs written whole. Runs the binary. */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "check_workdir.h"

static char dir[256];
static const char *binary;

/* Runs the binary with args; returns its exit status and its stderr in err. */
static int run(const char *args, char *err, size_t n)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd %s && %s %s 2>%s/stderr.txt >%s/stdout.txt", dir, binary, args,
             dir, dir);
    int st = system(cmd);
    char path[512];
    snprintf(path, sizeof path, "%s/stderr.txt", dir);
    FILE *f = fopen(path, "rb");
    size_t len = f ? fread(err, 1, n - 1, f) : 0;
    err[len] = '\0';
    if (f)
        fclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void write_file(const char *name, const char *text)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    fputs(text, f);
    fclose(f);
}

static bool exists(const char *name)
{
    char path[512];
    struct stat sb;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    return stat(path, &sb) == 0;
}

/* Whether two EXRs of dir hold the same pixels in every channel; quiet, since
 * some checks expect them to differ. */
static bool same_pixels(const char *a, const char *b)
{
    exr_image x = {0}, y = {0};
    bool same = workdir_load(dir, a, &x) && workdir_load(dir, b, &y) &&
                workdir_same_channels(&x, &y, a, NULL);
    exr_image_free(&x);
    exr_image_free(&y);
    return same;
}

static const char *good_scene =
    "LookAt 0 0 -3  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" 40\n"
    "Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 12\n"
    "  \"string filename\" \"ball.png\"\n"
    "Sampler \"random\" \"integer pixelsamples\" 2\n"
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [5 5 5] \"point from\" [0 2 -2]\n"
    "MakeNamedMaterial \"Ball\" \"string type\" \"matte\"\n"
    "NamedMaterial \"Ball\"\n"
    "Shape \"sphere\" \"float radius\" 1\n"
    "WorldEnd\n";

int main(void)
{
    binary = getenv("SL_BINARY");
    if (!binary) {
        printf("SL_BINARY is not set; skipped\n");
        return 77;
    }
    snprintf(dir, sizeof dir, "/tmp/sl_cli_XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    char err[16384];

    CHECK(run("--help", err, sizeof err) == 0);
    CHECK(run("render --help", err, sizeof err) == 0);
    CHECK(run("", err, sizeof err) == 2);
    CHECK(run("frobnicate", err, sizeof err) == 2 && strstr(err, "unknown command"));
    /* ... says where help is, not how to render. */
    CHECK(!strstr(err, "SCENE.pbrt") && strstr(err, "shadowlayers --help"));
    CHECK(run("info --help", err, sizeof err) == 0);
    CHECK(run("composite --help", err, sizeof err) == 0);
    CHECK(run("view --help", err, sizeof err) == 0);
    CHECK(run("view x.exr", err, sizeof err) == 2 && strstr(err, "view --help"));
    CHECK(run("composite x.exr -o y.jpg", err, sizeof err) == 2 && strstr(err, ".exr or .png"));
    CHECK(run("info x.exr --thumb 3", err, sizeof err) == 2 && strstr(err, "--thumb"));
    CHECK(run("render", err, sizeof err) == 2 && strstr(err, "needs a scene"));
    CHECK(run("render x.pbrt --spp", err, sizeof err) == 2 && strstr(err, "--spp needs a value"));
    CHECK(run("render x.pbrt --spp -3", err, sizeof err) == 2 && strstr(err, "--spp"));
    CHECK(run("render x.pbrt --bogus", err, sizeof err) == 2 && strstr(err, "unknown option"));
    CHECK(run("render x.pbrt --skip-prob 1.5", err, sizeof err) == 2);
    CHECK(run("render x.pbrt --skip-mode half", err, sizeof err) == 2 &&
          strstr(err, "--skip-mode"));
    CHECK(run("render missing.pbrt", err, sizeof err) == 1);

    /* A good scene: default output name from the Film's filename, a preview beside it. */
    write_file("good.pbrt", good_scene);
    CHECK(run("render good.pbrt --quiet", err, sizeof err) == 0);
    CHECK(exists("ball.exr"));
    CHECK(exists("ball.png"));
    CHECK(run("render good.pbrt --quiet -o out.exr --casters Ball", err, sizeof err) == 0);
    CHECK(exists("out.exr") && exists("out.Shadow.Ball.png"));

    /* An unknown caster names the objects that exist. */
    CHECK(run("render good.pbrt --quiet --casters Nope", err, sizeof err) == 1);
    CHECK(strstr(err, "\"Nope\"") && strstr(err, "Ball"));

    /* Malformed scenes: file:line:col and a non-zero exit, nothing written. */
    write_file("bad1.pbrt", "WorldBegin\n  Shape \"sphere\" \"float radius\" [ 1\n");
    CHECK(run("render bad1.pbrt -o bad1.exr", err, sizeof err) == 1);
    CHECK(strstr(err, "bad1.pbrt:2:") != NULL);
    CHECK(!exists("bad1.exr"));
    write_file("bad2.pbrt", "WorldBegin\nFrobnicate 3\n");
    CHECK(run("render bad2.pbrt -o bad2.exr", err, sizeof err) == 1);
    CHECK(strstr(err, "bad2.pbrt:2:1:") && strstr(err, "Frobnicate"));
    write_file("bad3.pbrt", "WorldBegin\nNamedMaterial \"nothing\"\n");
    CHECK(run("render bad3.pbrt", err, sizeof err) == 1 && strstr(err, "bad3.pbrt:2:"));

    /* A scene that ends inside a block, without WorldEnd: the block, located; nothing written. */
    write_file("open1.pbrt", "WorldBegin\nAttributeBegin\n  Shape \"sphere\"\n");
    CHECK(run("render open1.pbrt -o open1.exr", err, sizeof err) == 1);
    CHECK(strstr(err, "open1.pbrt:2:1:") && strstr(err, "AttributeBegin"));
    CHECK(!exists("open1.exr"));
    write_file("open2.pbrt", "WorldBegin\nTransformBegin\nObjectBegin \"A\"\n");
    CHECK(run("render open2.pbrt -o open2.exr", err, sizeof err) == 1);
    CHECK(strstr(err, "open2.pbrt:3:1:") && strstr(err, "ObjectBegin"));
    /* With WorldEnd, pbrt-v3 closes them with a warning. */
    write_file("open3.pbrt", "Film \"image\" \"integer xresolution\" 4 \"integer yresolution\" 4\n"
                             "WorldBegin\nAttributeBegin\nShape \"sphere\"\nWorldEnd\n");
    CHECK(run("render open3.pbrt -o open3.exr --spp 1", err, sizeof err) == 0);
    CHECK(strstr(err, "unclosed") && exists("open3.exr"));

    /* An unsupported parameter is a warning with its location, and the render goes on. */
    write_file("warn.pbrt", "Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8\n"
                            "WorldBegin\nShape \"sphere\" \"float radius\" 1 \"float wobble\" 2\n");
    CHECK(run("render warn.pbrt -o warn.exr --spp 1", err, sizeof err) == 0);
    CHECK(strstr(err, "warn.pbrt:3:") && strstr(err, "wobble"));
    CHECK(exists("warn.exr"));

    /* The Integrator's "lightsamplestrategy" chooses the path tracer's light selection, and
     * --light-sampler overrides it (two lights, so the two choices differ). */
    const char *two_lights = "Film \"image\" \"integer xresolution\" 8 \"integer yresolution\" 8\n"
                             "Sampler \"random\" \"integer pixelsamples\" 4\n"
                             "LookAt 0 0 -4  0 0 0  0 1 0\nCamera \"perspective\"\n"
                             "Integrator \"path\" \"string lightsamplestrategy\" \"%s\"\n"
                             "WorldBegin\n"
                             "LightSource \"point\" \"rgb I\" [5 5 5] \"point from\" [-3 0 -1]\n"
                             "LightSource \"point\" \"rgb I\" [5 1 1] \"point from\" [3 0 -1]\n"
                             "Shape \"sphere\" \"float radius\" 1\n";
    char text[1024];
    snprintf(text, sizeof text, two_lights, "power");
    write_file("lpower.pbrt", text);
    snprintf(text, sizeof text, two_lights, "spatial");
    write_file("lspatial.pbrt", text);
    CHECK(run("render lpower.pbrt -o lp.exr --quiet --no-preview", err, sizeof err) == 0);
    CHECK(run("render lspatial.pbrt -o ls.exr --quiet --no-preview", err, sizeof err) == 0);
    CHECK(run("render lspatial.pbrt -o lsp.exr --quiet --no-preview --light-sampler power", err,
              sizeof err) == 0);
    CHECK(run("render lpower.pbrt -o lps.exr --quiet --no-preview --light-sampler spatial", err,
              sizeof err) == 0);
    CHECK(same_pixels("lp.exr", "lsp.exr") && same_pixels("ls.exr", "lps.exr"));
    CHECK(!same_pixels("lp.exr", "ls.exr"));
    snprintf(text, sizeof text, two_lights, "nearest");
    write_file("lbad.pbrt", text);
    CHECK(run("render lbad.pbrt -o lbad.exr --quiet", err, sizeof err) == 1 &&
          strstr(err, "lbad.pbrt:5:") && strstr(err, "lightsamplestrategy"));

    /* No temporary files are left behind. */
    char cmd[600];
    snprintf(cmd, sizeof cmd, "ls %s | grep -q tmp", dir);
    CHECK(system(cmd) != 0);

    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_cli");
}
