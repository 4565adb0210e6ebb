/* Hostile inputs (issue 16): the defects fuzzing found, and the limits that
 * keep a file from making a reader allocate or work without bound. Each case
 * must fail at once with a message naming the file (and line for scenes). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zlib.h>

#include "base/fileio.h"
#include "check.h"
#include "check_files.h"
#include "io/exr.h"
#include "io/image.h"
#include "io/pngio.h"
#include "load/builder.h"
#include "render/checkpoint.h"
#include "scene/ply.h"

static char dir[256];
static char captured[8192];
static int saved_stderr = -1;

/* Messages go to a file while a case runs, so that they can be checked. */
static void capture_begin(void)
{
    char p[512];
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    fflush(stderr);
    saved_stderr = dup(2);
    if (!freopen(p, "w", stderr))
        abort();
}

static const char *capture_end(void)
{
    char p[512];
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    fflush(stderr);
    dup2(saved_stderr, 2);
    close(saved_stderr);
    size_t n;
    unsigned char *b = read_all(p, &n);
    snprintf(captured, sizeof captured, "%s", b ? (char *)b : "");
    free(b);
    return captured;
}

static void path_of(char *out, size_t n, const char *name)
{
    snprintf(out, n, "%s/%s", dir, name);
}

static void write_text(const char *name, const char *text)
{
    char p[512];
    path_of(p, sizeof p, name);
    write_all(p, (const unsigned char *)text, strlen(text));
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Loads a scene file; true if it failed with `want` in a message that names
 * `where` (e.g. "file.pbrt:3:"). */
static bool scene_fails(const char *name, const char *where, const char *want)
{
    char p[512];
    path_of(p, sizeof p, name);
    scene s;
    capture_begin();
    sl_status st = builder_load_file(p, &s);
    const char *msg = capture_end();
    if (st == SL_OK) {
        scene_free(&s);
        fprintf(stderr, "%s loaded\n", name);
        return false;
    }
    bool ok = strstr(msg, where) && strstr(msg, want);
    if (!ok)
        fprintf(stderr, "%s: want \"%s\" ... \"%s\", got: %s", name, where, want, msg);
    return ok;
}

/* Every checkpoint shorter than its fixed fields, with a valid checksum and a
 * settings length that would wrap the old bound check, is refused. */
static void test_checkpoint_lengths(void)
{
    film f;
    CHECK(film_init(&f, 2, 2, false) == SL_OK && film_allocate(&f) == SL_OK);
    uint32_t counts[4] = {0};
    uint8_t done[4] = {0};
    checkpoint_counters c;
    char p[512];
    path_of(p, sizeof p, "short.ckpt");
    for (size_t len = 12; len <= 64; len++) {
        unsigned char buf[64] = "SLCKPT1\n";
        uint32_t slen = 0xfffffff0u;
        memcpy(buf + 8, &slen, 4);
        uint64_t h = checkpoint_hash(buf, len - 8, CHECKPOINT_HASH_INIT);
        memcpy(buf + len - 8, &h, 8);
        write_all(p, buf, len);
        capture_begin();
        sl_status st = checkpoint_read(p, "spp 1\n", 0, &f, counts, done, &c);
        const char *msg = capture_end();
        CHECK(st == SL_ERROR && strstr(msg, p));
    }
    /* A whole checkpoint reads back; with its settings length made huge (and
     * the checksum fixed) it is refused as corrupt. */
    checkpoint_counters c0 = {0};
    CHECK(checkpoint_write(p, "spp 1\n", 7, &f, counts, done, &c0) == SL_OK);
    CHECK(checkpoint_read(p, "spp 1\n", 7, &f, counts, done, &c) == SL_OK);
    size_t n;
    unsigned char *b = read_all(p, &n);
    CHECK(b && n > 40);
    if (b && n > 40) {
        uint32_t slen = (uint32_t)n;
        memcpy(b + 8, &slen, 4);
        uint64_t h = checkpoint_hash(b, n - 8, CHECKPOINT_HASH_INIT);
        memcpy(b + n - 8, &h, 8);
        write_all(p, b, n);
        capture_begin();
        sl_status st = checkpoint_read(p, "spp 1\n", 7, &f, counts, done, &c);
        const char *msg = capture_end();
        CHECK(st == SL_ERROR && strstr(msg, "bad settings length"));
    }
    free(b);
    /* Not a regular file. */
    capture_begin();
    sl_status st = checkpoint_read(dir, "spp 1\n", 7, &f, counts, done, &c);
    CHECK(st == SL_ERROR && strstr(capture_end(), "is a directory"));
    film_free(&f);
}

/* A chain of textures each using the previous one twice costs 2^n per
 * lookup: refused past TEXTURES_MAX_COST at the texture's line; one within
 * the limit loads. Mix materials likewise. */
static void test_graph_cost(void)
{
    char text[16384];
    for (int pass = 0; pass < 2; pass++) {
        int n = pass == 0 ? 12 : 40; /* cost 2^(n+1) - 1: 8191 loads, past 13 refused */
        size_t k = (size_t)snprintf(text, sizeof text,
                                    "WorldBegin\nTexture \"t0\" \"float\" \"constant\" \"float "
                                    "value\" 0.5\n");
        for (int i = 1; i <= n; i++)
            k += (size_t)snprintf(text + k, sizeof text - k,
                                  "Texture \"t%d\" \"float\" \"scale\" \"texture tex1\" \"t%d\" "
                                  "\"texture tex2\" \"t%d\"\n",
                                  i, i - 1, i - 1);
        snprintf(text + k, sizeof text - k,
                 "Material \"matte\" \"texture sigma\" \"t%d\"\nShape \"sphere\"\n", n);
        write_text("texchain.pbrt", text);
        if (pass == 0) {
            char p[512];
            path_of(p, sizeof p, "texchain.pbrt");
            scene s;
            CHECK(builder_load_file(p, &s) == SL_OK);
            scene_free(&s);
        } else {
            double t0 = now();
            /* t13 is on line 15. */
            CHECK(scene_fails("texchain.pbrt", "texchain.pbrt:15:", "evaluations per lookup"));
            CHECK(now() - t0 < 5.0);
        }
    }
    for (int pass = 0; pass < 2; pass++) {
        int n = pass == 0 ? 9 : 30; /* 2^(n+1) - 1 materials: 1023 loads, 2047 refused */
        size_t k = (size_t)snprintf(text, sizeof text,
                                    "WorldBegin\nMakeNamedMaterial \"m0\" \"string type\" "
                                    "\"matte\"\n");
        for (int i = 1; i <= n; i++)
            k += (size_t)snprintf(text + k, sizeof text - k,
                                  "MakeNamedMaterial \"m%d\" \"string type\" \"mix\" \"string "
                                  "namedmaterial1\" \"m%d\" \"string namedmaterial2\" \"m%d\"\n",
                                  i, i - 1, i - 1);
        snprintf(text + k, sizeof text - k, "NamedMaterial \"m%d\"\nShape \"sphere\"\n", n);
        write_text("mixchain.pbrt", text);
        if (pass == 0) {
            char p[512];
            path_of(p, sizeof p, "mixchain.pbrt");
            scene s;
            CHECK(builder_load_file(p, &s) == SL_OK);
            scene_free(&s);
        } else {
            CHECK(scene_fails("mixchain.pbrt", "mixchain.pbrt:12:", "materials per shading"));
        }
    }
}

/* Where a file is expected, a directory or a device is refused by name. */
static void test_not_regular(void)
{
    char p[512];
    ply_mesh m;
    capture_begin();
    CHECK(ply_read(dir, &m) == SL_ERROR && strstr(capture_end(), "is a directory"));
    capture_begin();
    CHECK(ply_read("/dev/zero", &m) == SL_ERROR &&
          strstr(capture_end(), "/dev/zero': not a regular file"));
    image img;
    capture_begin();
    CHECK(image_read(dir, &img) == SL_ERROR && strstr(capture_end(), "is a directory"));
    capture_begin();
    CHECK(image_read("/dev/zero", &img) == SL_ERROR && strstr(capture_end(), "not a regular"));
    exr_image ei;
    capture_begin();
    CHECK(exr_read("/dev/zero", &ei) == SL_ERROR && strstr(capture_end(), "not a regular"));
    int w, h, nc;
    float *px;
    capture_begin();
    CHECK(pngio_read(dir, &w, &h, &nc, &px) == SL_ERROR && strstr(capture_end(), "directory"));

    write_text("plydir.pbrt", "WorldBegin\n\nShape \"plymesh\" \"string filename\" \".\"\n");
    CHECK(scene_fails("plydir.pbrt", "plydir.pbrt:3:1:", "is a directory"));
    write_text("plyzero.pbrt", "WorldBegin\nShape \"plymesh\" \"string filename\" \"/dev/zero\"\n");
    CHECK(scene_fails("plyzero.pbrt", "plyzero.pbrt:2:1:", "not a regular file"));
    write_text("inczero.pbrt", "WorldBegin\n  Include \"/dev/zero\"\n");
    CHECK(scene_fails("inczero.pbrt", "inczero.pbrt:2:3:", "not a regular file"));
    write_text("incdir.pbrt", "WorldBegin\nInclude \".\"\n");
    CHECK(scene_fails("incdir.pbrt", "incdir.pbrt:2:1:", "is a directory"));
    /* An image texture that names a directory loads as a constant, with the
     * reason at the directive's line. */
    write_text("texdir.pbrt", "WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" "
                              "\"string filename\" \".\"\n");
    path_of(p, sizeof p, "texdir.pbrt");
    scene s;
    error_set_quiet(false);
    capture_begin();
    sl_status st = builder_load_file(p, &s);
    const char *msg = capture_end();
    error_set_quiet(true);
    CHECK(st == SL_OK && strstr(msg, "texdir.pbrt:2:1: warning") && strstr(msg, "is a directory") &&
          !strstr(msg, "error"));
    if (st == SL_OK)
        scene_free(&s);
}

/* Counts in headers are checked against the file's real size first. */
static void test_header_counts(void)
{
    char p[512];
    path_of(p, sizeof p, "huge.ply");
    const char *plys[] = {
        "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\nproperty float "
        "y\nproperty float z\nend_header\n0 0 0\n",
        "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float "
        "x\nproperty float y\nproperty float z\nend_header\n0000",
        "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
        "y\nproperty float z\nelement face 1000000000\nproperty list uchar int "
        "vertex_indices\nend_header\n",
    };
    for (int i = 0; i < 3; i++) {
        write_all(p, (const unsigned char *)plys[i], strlen(plys[i]));
        ply_mesh m;
        double t0 = now();
        capture_begin();
        CHECK(ply_read(p, &m) == SL_ERROR && strstr(capture_end(), "huge.ply"));
        CHECK(now() - t0 < 1.0);
    }

    /* A 1x1 PNG whose header claims 10000x10000 pixels. */
    path_of(p, sizeof p, "huge.png");
    const unsigned char rgb[3] = {1, 2, 3};
    CHECK(pngio_write_rgb8(p, 1, 1, rgb) == SL_OK);
    size_t n;
    unsigned char *b = read_all(p, &n);
    CHECK(b && n > 33 && memcmp(b + 12, "IHDR", 4) == 0);
    if (b && n > 33) {
        const unsigned char dims[8] = {0, 0, 0x27, 0x10, 0, 0, 0x27, 0x10};
        memcpy(b + 16, dims, 8);
        uLong crc = crc32(0L, b + 12, 17);
        const unsigned char c4[4] = {(unsigned char)(crc >> 24), (unsigned char)(crc >> 16),
                                     (unsigned char)(crc >> 8), (unsigned char)crc};
        memcpy(b + 29, c4, 4);
        write_all(p, b, n);
        int w, h, nc;
        float *px;
        capture_begin();
        CHECK(pngio_read(p, &w, &h, &nc, &px) == SL_ERROR && strstr(capture_end(), "cannot fit"));
    }
    free(b);

    /* An EXR whose data window claims 16000x16000 pixels. */
    path_of(p, sizeof p, "huge.exr");
    const float one[3] = {1, 1, 1};
    exr_layer layer = {"", 3, one};
    CHECK(exr_write(p, 1, 1, &layer, 1, NULL, 0) == SL_OK);
    b = read_all(p, &n);
    unsigned char *dw = NULL;
    for (size_t i = 0; b && i + 40 < n; i++)
        if (memcmp(b + i, "dataWindow\0box2i\0", 17) == 0) {
            dw = b + i + 17 + 4;
            break;
        }
    CHECK(dw != NULL);
    if (dw) {
        int32_t box[4] = {0, 0, 15999, 15999};
        memcpy(dw, box, sizeof box);
        write_all(p, b, n);
        exr_image ei;
        capture_begin();
        CHECK(exr_read(p, &ei) == SL_ERROR && strstr(capture_end(), "huge.exr"));
    }
    free(b);
}

/* Includes that are no cycle but repeat: each file includes the next twice,
 * 2^20 files to parse, refused past the scene's Include budget. */
static void test_include_budget(void)
{
    char name[64], text[256];
    for (int i = 0; i < 20; i++) {
        snprintf(name, sizeof name, "inc%d.pbrt", i);
        if (i == 19)
            snprintf(text, sizeof text, "# empty\n");
        else
            snprintf(text, sizeof text, "Include \"inc%d.pbrt\"\nInclude \"inc%d.pbrt\"\n", i + 1,
                     i + 1);
        write_text(name, text);
    }
    write_text("incroot.pbrt", "WorldBegin\nInclude \"inc0.pbrt\"\n");
    CHECK(scene_fails("incroot.pbrt", ".pbrt:", "Include and Import directives"));
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/sl_hostile_%ld", (long)getpid());
    mkdir(dir, 0755);
    error_set_quiet(true);
    test_checkpoint_lengths();
    test_graph_cost();
    test_not_regular();
    test_header_counts();
    test_include_budget();
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_hostile");
}
