/* Tests for the PLY reader: generated files in every format and layout, then
 * malformed files (which must fail once, cleanly), then the shared scene's
 * meshes when present. */
#include <dirent.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "base/error.h"
#include "scene/ply.h"

static char tmpdir[256];

/* ---- a byte buffer that writes values in the file's format ------------- */

enum { F_ASCII, F_LE, F_BE };
static const char *const fmt_name[] = {"ascii", "binary_little_endian", "binary_big_endian"};

typedef struct wbuf {
    unsigned char *b;
    size_t n, cap;
    int fmt;
    bool crlf;
} wbuf;

static void w_bytes(wbuf *w, const void *p, size_t n)
{
    if (w->n + n > w->cap) {
        w->cap = (w->n + n) * 2 + 64;
        w->b = realloc(w->b, w->cap);
        if (!w->b)
            abort();
    }
    memcpy(w->b + w->n, p, n);
    w->n += n;
}

/* Header text; "\n" becomes "\r\n" when crlf. */
static void w_str(wbuf *w, const char *s)
{
    for (; *s; s++) {
        if (*s == '\n' && w->crlf)
            w_bytes(w, "\r", 1);
        w_bytes(w, s, 1);
    }
}

static void w_line(wbuf *w, const char *a, const char *b, const char *c, const char *d)
{
    char line[256];
    snprintf(line, sizeof line, "%s %s%s%s%s%s\n", a, b, c ? " " : "", c ? c : "", d ? " " : "",
             d ? d : "");
    w_str(w, line);
}

static void w_raw(wbuf *w, uint64_t u, int size)
{
    unsigned char b[8];
    for (int i = 0; i < size; i++) {
        int shift = w->fmt == F_BE ? 8 * (size - 1 - i) : 8 * i;
        b[i] = (unsigned char)(u >> shift);
    }
    w_bytes(w, b, (size_t)size);
}

static bool type_is(const char *t, const char *a, const char *b)
{
    return !strcmp(t, a) || !strcmp(t, b);
}

static void w_val(wbuf *w, const char *type, double v)
{
    if (w->fmt == F_ASCII) {
        char s[64];
        snprintf(s, sizeof s, "%.9g ", v);
        w_bytes(w, s, strlen(s));
        return;
    }
    if (type_is(type, "char", "int8") || type_is(type, "uchar", "uint8"))
        w_raw(w, (uint64_t)(int64_t)v, 1);
    else if (type_is(type, "short", "int16") || type_is(type, "ushort", "uint16"))
        w_raw(w, (uint64_t)(int64_t)v, 2);
    else if (type_is(type, "int", "int32") || type_is(type, "uint", "uint32"))
        w_raw(w, (uint64_t)(int64_t)v, 4);
    else if (type_is(type, "float", "float32")) {
        float f = (float)v;
        uint32_t u;
        memcpy(&u, &f, 4);
        w_raw(w, u, 4);
    } else if (type_is(type, "double", "float64")) {
        uint64_t u;
        memcpy(&u, &v, 8);
        w_raw(w, u, 8);
    } else {
        abort();
    }
}

static void w_eol(wbuf *w)
{
    if (w->fmt == F_ASCII)
        w_str(w, "\n");
}

static void write_file(const char *path, const void *b, size_t n)
{
    /* A fresh file: ext4 flushes files that are truncated and rewritten. */
    unlink(path);
    FILE *f = fopen(path, "wb");
    if (!f)
        abort();
    if (n && fwrite(b, 1, n, f) != n)
        abort();
    fclose(f);
}

/* ---- the reference mesh ------------------------------------------------ */

enum { NV = 6 };
static const int face_len[] = {3, 4, 5};
static const int face_idx[] = {0, 1, 2, 0, 2, 3, 4, 1, 3, 5, 4, 2};
static const uint32_t want_tris[] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 1, 3, 5, 1, 5, 4, 1, 4, 2};
enum { NF = 3, NT = 6 };

/* Integral positions so that integer property types can hold them. */
static double pos(int i, int k)
{
    return k == 0 ? i : k == 1 ? 10 - 2 * i : -3 * i;
}
static double nrm(int i, int k)
{
    return k == 0 ? 0.25 * i - 0.5 : k == 1 ? 0.125 : -0.75 + 0.0625 * i;
}
static double tex(int i, int k)
{
    return k == 0 ? 0.1 * i + 0.05 : 1 - 0.3 * i;
}

typedef struct variant {
    const char *name;
    const char *xyz_type[3];
    const char *ntype;    /* NULL: no normals */
    bool partial_normals; /* only nx ny: the reader must give N == NULL */
    const char *uv[2];    /* property names, NULL: none */
    const char *uvtype;
    bool extras; /* extra properties and elements to skip */
    const char *count_type, *index_type, *index_name;
    bool face_first;
    bool crlf;
} variant;

static const variant variants[] = {
    {"plain",
     {"float", "float", "float"},
     NULL,
     false,
     {NULL, NULL},
     NULL,
     false,
     "uchar",
     "int",
     "vertex_indices",
     false,
     false},
    {"full",
     {"float", "float", "float"},
     "float",
     false,
     {"u", "v"},
     "float",
     true,
     "ushort",
     "uint",
     "vertex_index",
     false,
     false},
    {"types",
     {"double", "short", "char"},
     "double",
     false,
     {"texture_u", "texture_v"},
     "double",
     false,
     "int",
     "int16",
     "vertex_indices",
     true,
     false},
    {"st",
     {"float", "float", "float"},
     "float",
     true,
     {"s", "t"},
     "float",
     true,
     "uint16",
     "uint32",
     "vertex_indices",
     false,
     true},
    {"texst",
     {"float32", "float32", "float64"},
     NULL,
     false,
     {"texture_s", "texture_t"},
     "float32",
     true,
     "uint8",
     "int32",
     "vertex_indices",
     false,
     false},
    {"fastuv",
     {"float", "float", "float"},
     "float",
     false,
     {"u", "v"},
     "float",
     false,
     "uint8",
     "uint",
     "vertex_indices",
     false,
     true},
    {"bytes",
     {"int8", "uint8", "int16"},
     NULL,
     false,
     {NULL, NULL},
     NULL,
     false,
     "uint8",
     "uint8",
     "vertex_index",
     true,
     false},
};

static void write_vertex_header(wbuf *w, const variant *v)
{
    char count[32];
    snprintf(count, sizeof count, "%d", NV);
    w_line(w, "element", "vertex", count, NULL);
    w_line(w, "property", v->xyz_type[0], "x", NULL);
    w_line(w, "property", v->xyz_type[1], "y", NULL);
    if (v->extras)
        w_line(w, "property", "uchar", "red", NULL);
    w_line(w, "property", v->xyz_type[2], "z", NULL);
    if (v->ntype) {
        w_line(w, "property", v->ntype, "nx", NULL);
        w_line(w, "property", v->ntype, "ny", NULL);
        if (!v->partial_normals)
            w_line(w, "property", v->ntype, "nz", NULL);
    }
    if (v->extras)
        w_line(w, "property", "list", "uchar int", "extra");
    if (v->uv[0]) {
        w_line(w, "property", v->uvtype, v->uv[0], NULL);
        w_line(w, "property", v->uvtype, v->uv[1], NULL);
    }
    if (v->extras)
        w_line(w, "property", "double", "confidence", NULL);
}

static void write_vertex_data(wbuf *w, const variant *v)
{
    for (int i = 0; i < NV; i++) {
        w_val(w, v->xyz_type[0], pos(i, 0));
        w_val(w, v->xyz_type[1], pos(i, 1));
        if (v->extras)
            w_val(w, "uchar", 40 * i);
        w_val(w, v->xyz_type[2], pos(i, 2));
        if (v->ntype)
            for (int k = 0; k < (v->partial_normals ? 2 : 3); k++)
                w_val(w, v->ntype, nrm(i, k));
        if (v->extras) {
            w_val(w, "uchar", i % 3);
            for (int k = 0; k < i % 3; k++)
                w_val(w, "int", -7 * k);
        }
        if (v->uv[0])
            for (int k = 0; k < 2; k++)
                w_val(w, v->uvtype, tex(i, k));
        if (v->extras)
            w_val(w, "double", 0.5 * i);
        w_eol(w);
    }
}

static void write_face_header(wbuf *w, const variant *v)
{
    char count[32], types[64];
    snprintf(count, sizeof count, "%d", NF);
    w_line(w, "element", "face", count, NULL);
    if (v->extras)
        w_line(w, "property", "uchar", "flags", NULL);
    snprintf(types, sizeof types, "%s %s", v->count_type, v->index_type);
    w_line(w, "property", "list", types, v->index_name);
    if (v->extras)
        w_line(w, "property", "list", "uint16 float", "weights");
}

static void write_face_data(wbuf *w, const variant *v)
{
    for (int f = 0, at = 0; f < NF; at += face_len[f], f++) {
        if (v->extras)
            w_val(w, "uchar", f + 1);
        w_val(w, v->count_type, face_len[f]);
        for (int k = 0; k < face_len[f]; k++)
            w_val(w, v->index_type, face_idx[at + k]);
        if (v->extras) {
            w_val(w, "uint16", f);
            for (int k = 0; k < f; k++)
                w_val(w, "float", 0.5 * k);
        }
        w_eol(w);
    }
}

static void build(wbuf *w, const variant *v, int fmt)
{
    *w = (wbuf){NULL, 0, 0, fmt, v->crlf};
    w_str(w, "ply\n");
    w_line(w, "format", fmt_name[fmt], "1.0", NULL);
    w_str(w, "comment written by test_ply\nobj_info nothing\n");
    if (v->extras) {
        w_str(w, "element empty 4\n");
        w_str(w, "element edge 2\nproperty int vertex1\nproperty int vertex2\n");
        w_str(w, "property list uchar short path\n");
    }
    if (v->face_first) {
        write_face_header(w, v);
        write_vertex_header(w, v);
    } else {
        write_vertex_header(w, v);
        write_face_header(w, v);
    }
    if (v->extras)
        w_str(w, "element material 1\nproperty float shininess\n");
    w_str(w, "end_header\n");
    if (v->extras)
        for (int e = 0; e < 2; e++) {
            w_val(w, "int", e);
            w_val(w, "int", e + 1);
            w_val(w, "uchar", 2);
            w_val(w, "short", -1);
            w_val(w, "short", 300);
            w_eol(w);
        }
    if (v->face_first) {
        write_face_data(w, v);
        write_vertex_data(w, v);
    } else {
        write_vertex_data(w, v);
        write_face_data(w, v);
    }
    if (v->extras) {
        w_val(w, "float", 32);
        w_eol(w);
    }
}

static void check_mesh(const ply_mesh *m, const variant *v, int fmt)
{
    CHECK(m->nverts == NV);
    CHECK(m->ntris == NT);
    if (m->nverts != NV || m->ntris != NT) {
        fprintf(stderr, "  variant %s, format %s\n", v->name, fmt_name[fmt]);
        return;
    }
    int fails = check_failures;
    for (int i = 0; i < NV; i++)
        for (int k = 0; k < 3; k++)
            CHECK(m->P[3 * i + k] == (float)pos(i, k));
    bool want_n = v->ntype && !v->partial_normals;
    CHECK((m->N != NULL) == want_n);
    if (m->N && want_n)
        for (int i = 0; i < NV; i++)
            for (int k = 0; k < 3; k++)
                CHECK(m->N[3 * i + k] == (float)nrm(i, k));
    CHECK((m->uv != NULL) == (v->uv[0] != NULL));
    if (m->uv && v->uv[0])
        for (int i = 0; i < NV; i++)
            for (int k = 0; k < 2; k++)
                CHECK_NEAR(m->uv[2 * i + k], tex(i, k), 1e-6);
    for (int t = 0; t < 3 * NT; t++)
        CHECK(m->indices[t] == want_tris[t]);
    if (check_failures != fails)
        fprintf(stderr, "  variant %s, format %s\n", v->name, fmt_name[fmt]);
}

static void test_variants(void)
{
    char path[512];
    for (size_t vi = 0; vi < sizeof variants / sizeof variants[0]; vi++)
        for (int fmt = 0; fmt < 3; fmt++) {
            wbuf w;
            build(&w, &variants[vi], fmt);
            snprintf(path, sizeof path, "%s/%s_%d.ply", tmpdir, variants[vi].name, fmt);
            write_file(path, w.b, w.n);
            free(w.b);
            ply_mesh m;
            int errs = error_error_count();
            CHECK(ply_read(path, &m) == SL_OK);
            CHECK(error_error_count() == errs);
            check_mesh(&m, &variants[vi], fmt);
            ply_mesh_free(&m);
            CHECK(m.P == NULL && m.indices == NULL && m.nverts == 0);
            ply_mesh_free(&m); /* harmless twice */
        }
    ply_mesh_free(NULL);
}

/* ---- a bigger random mesh through the binary fast paths ---------------- */

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static uint32_t rnd(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint32_t)(rng >> 11);
}

static void test_random_mesh(void)
{
    enum { V = 3000, F = 4000 };
    char path[512];
    for (int fmt = F_LE; fmt <= F_BE; fmt++) {
        wbuf w = {NULL, 0, 0, fmt, false};
        char hdr[512];
        snprintf(hdr, sizeof hdr,
                 "ply\nformat %s 1.0\nelement vertex %d\nproperty float x\nproperty float y\n"
                 "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                 "property float u\nproperty float v\nelement face %d\n"
                 "property list uint8 int vertex_indices\nend_header\n",
                 fmt_name[fmt], V, F);
        w_str(&w, hdr);
        float *vals = malloc(sizeof(float) * 8 * V);
        uint32_t *want = malloc(sizeof(uint32_t) * 3 * 3 * F);
        size_t nt = 0;
        for (int i = 0; i < 8 * V; i++) {
            vals[i] = (float)((int)(rnd() % 20001) - 10000) * 0.01f;
            w_val(&w, "float", (double)vals[i]);
        }
        for (int f = 0; f < F; f++) {
            uint32_t n = 3 + rnd() % 3, v[5];
            w_val(&w, "uint8", n);
            for (uint32_t k = 0; k < n; k++) {
                v[k] = rnd() % V;
                w_val(&w, "int", v[k]);
            }
            for (uint32_t k = 2; k < n; k++) {
                want[3 * nt] = v[0];
                want[3 * nt + 1] = v[k - 1];
                want[3 * nt + 2] = v[k];
                nt++;
            }
        }
        snprintf(path, sizeof path, "%s/random_%d.ply", tmpdir, fmt);
        write_file(path, w.b, w.n);
        free(w.b);
        ply_mesh m;
        CHECK(ply_read(path, &m) == SL_OK);
        CHECK(m.nverts == V && m.ntris == nt && m.N && m.uv);
        if (m.nverts == V && m.ntris == nt && m.N && m.uv) {
            int bad = 0;
            for (int i = 0; i < V; i++)
                for (int k = 0; k < 3; k++)
                    bad +=
                        m.P[3 * i + k] != vals[8 * i + k] || m.N[3 * i + k] != vals[8 * i + 3 + k];
            for (int i = 0; i < V; i++)
                for (int k = 0; k < 2; k++)
                    bad += m.uv[2 * i + k] != vals[8 * i + 6 + k];
            for (size_t t = 0; t < 3 * nt; t++)
                bad += m.indices[t] != want[t];
            CHECK(bad == 0);
        }
        ply_mesh_free(&m);
        free(vals);
        free(want);
    }
}

/* ---- malformed input --------------------------------------------------- */

/* Sends stderr to a log file (so expected failures make no noise) and back. */
static int saved_stderr = -1;
static char log_path[512];

static void quiet_begin(void)
{
    snprintf(log_path, sizeof log_path, "%s/stderr.txt", tmpdir);
    fflush(stderr);
    saved_stderr = dup(2);
    int fd = open(log_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (saved_stderr < 0 || fd < 0)
        abort();
    dup2(fd, 2);
    close(fd);
}

/* Restores stderr and returns the log's first cap-1 bytes in msg, and the
 * number of "error: " lines in it. */
static int quiet_end(char *msg, size_t cap)
{
    fflush(stderr);
    dup2(saved_stderr, 2);
    close(saved_stderr);
    FILE *f = fopen(log_path, "rb");
    size_t n = 0;
    int lines = 0;
    char line[4096];
    while (f && fgets(line, sizeof line, f)) {
        lines += strstr(line, ": error: ") != NULL;
        size_t k = strlen(line);
        if (n + k < cap) {
            memcpy(msg + n, line, k);
            n += k;
        }
    }
    if (f)
        fclose(f);
    msg[n] = 0;
    return lines;
}

/* ply_read with its messages captured in msg. */
static sl_status read_quiet(const char *path, ply_mesh *m, char *msg, size_t cap)
{
    quiet_begin();
    sl_status st = ply_read(path, m);
    quiet_end(msg, cap);
    return st;
}

/* Writes bytes to a file and expects exactly one error mentioning want. */
static void expect_error_bytes(const void *b, size_t n, const char *want, int line)
{
    char path[512], msg[2048];
    snprintf(path, sizeof path, "%s/bad.ply", tmpdir);
    write_file(path, b, n);
    ply_mesh m;
    int errs = error_error_count();
    sl_status st = read_quiet(path, &m, msg, sizeof msg);
    bool ok = st == SL_ERROR && error_error_count() == errs + 1 && m.P == NULL && m.N == NULL &&
              m.uv == NULL && m.indices == NULL && m.nverts == 0 && m.ntris == 0 &&
              strstr(msg, path) && strstr(msg, "error: ") && (!want || strstr(msg, want));
    CHECK(ok);
    if (!ok)
        fprintf(stderr, "  (test line %d) status %d, errors +%d, message: %s", line, (int)st,
                error_error_count() - errs, msg);
    if (st == SL_OK)
        ply_mesh_free(&m);
}

static void expect_error_text(const char *text, const char *want, int line)
{
    expect_error_bytes(text, strlen(text), want, line);
}

#define BAD(text, want) expect_error_text(text, want, __LINE__)
/* For literals with embedded NUL bytes. */
#define BADB(lit, want) expect_error_bytes(lit, sizeof lit - 1, want, __LINE__)

static void test_malformed_headers(void)
{
    char path[512], msg[2048];
    ply_mesh m;
    snprintf(path, sizeof path, "%s/does_not_exist.ply", tmpdir);
    int errs = error_error_count();
    CHECK(read_quiet(path, &m, msg, sizeof msg) == SL_ERROR);
    CHECK(error_error_count() == errs + 1);
    CHECK(strstr(msg, "cannot read") != NULL);

    BAD("", "not a PLY");
    BAD("plx\nformat ascii 1.0\nend_header\n", "not a PLY");
    BAD("PLY\n", "not a PLY");
    BADB("\x7f"
         "ELF\x02\x01\x01\0\0\0\0\0\0\0\0\0",
         "not a PLY");
    BAD("ply", "end_header");
    BAD("ply\nformat ascii 1.0\nelement vertex 0\n", "end_header");
    BAD("ply\nformat binary_middle_endian 1.0\nend_header\n", "unsupported format");
    BAD("ply\nformat ascii\nend_header\n", "format");
    BAD("ply\nformat ascii 2.0\nend_header\n", "version");
    BAD("ply\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n0 0 0\n",
        "format");
    BAD("ply\nformat ascii 1.0\nhello world\nend_header\n", "unexpected 'hello'");
    BAD("ply\nformat ascii 1.0\n\x01\x02\xff\nend_header\n", "unexpected");
    BAD("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "before any element");
    BAD("ply\nformat ascii 1.0\nelement vertex\nend_header\n", "element");
    BAD("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "invalid element count");
    BAD("ply\nformat ascii 1.0\nelement vertex 3x\nend_header\n", "invalid element count");
    BAD("ply\nformat ascii 1.0\nelement vertex 18446744073709551616\nend_header\n",
        "invalid element count");
    BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
        "unknown property type");
    BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x y\nend_header\n", "property");
    BAD("ply\nformat ascii 1.0\nelement f 1\nproperty list float int vertex_indices\nend_header\n",
        "not an integer type");
    BAD("ply\nformat ascii 1.0\nelement f 1\nproperty list uchar vertex_indices\nend_header\n",
        "property list");
    BAD("ply\nformat ascii 1.0\nelement f 1\nproperty list uchar quad vertex_indices\n"
        "end_header\n",
        "unknown property type");
    BAD("ply\nformat ascii 1.0\nend_header junk\n", "after end_header");
    BAD("ply\nformat ascii 1.0\nend_header\n", "no vertex element");
    BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "end_header\n0 0\n",
        "no 'z' property");
    BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nproperty float z\n"
        "end_header\n0 0\n",
        "no 'x' property");
    BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\n"
        "property float z\nend_header\n1 0 0 0\n",
        "must not be a list");
    BAD("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int corners\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        "no vertex_indices");
    BAD("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3\n",
        "must be a list");
    BAD("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar float vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        "integer type");
    /* The header line is part of the location. */
    BAD("ply\nformat ascii 1.0\ncomment ok\nelement vertex 1\nbogus\nend_header\n", ":5:");
}

static const char ascii_head[] = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 2\n"
                                 "property list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n1 0 0\n1 1 0\n0 1 0\n";

static void bad_ascii_faces(const char *faces, const char *want, int line)
{
    char text[1024];
    snprintf(text, sizeof text, "%s%s", ascii_head, faces);
    expect_error_text(text, want, line);
}

/* A binary file with 4 vertices and the given faces (count type uchar,
 * index type itype; extra adds a face property so the generic path runs). */
static void bad_binary_faces(int fmt, const char *itype, bool extra, const int *faces, int nf,
                             const char *want, int line)
{
    wbuf w = {NULL, 0, 0, fmt, false};
    char hdr[512];
    snprintf(hdr, sizeof hdr,
             "ply\nformat %s 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
             "property float z\nelement face %d\nproperty list uchar %s vertex_indices\n%s"
             "end_header\n",
             fmt_name[fmt], nf, itype, extra ? "property uchar flags\n" : "");
    w_str(&w, hdr);
    for (int i = 0; i < 12; i++)
        w_val(&w, "float", i);
    for (int f = 0, at = 0; f < nf; f++) {
        int n = faces[at++];
        w_val(&w, "uchar", n);
        for (int k = 0; k < n; k++)
            w_val(&w, itype, faces[at++]);
        if (extra)
            w_val(&w, "uchar", 1);
    }
    expect_error_bytes(w.b, w.n, want, line);
    free(w.b);
}

static void test_malformed_data(void)
{
    bad_ascii_faces("3 0 1 2\n3 0 2 4\n", "face 1 refers to vertex 4 of 4", __LINE__);
    bad_ascii_faces("3 0 1 2\n3 0 -1 3\n", "face 1 refers to vertex -1 of 4", __LINE__);
    bad_ascii_faces("3 0 1 2\n2 0 1\n", "face 1 has 2 vertices", __LINE__);
    bad_ascii_faces("0\n3 0 1 2\n", "face 0 has 0 vertices", __LINE__);
    bad_ascii_faces("3 0 1 2\n3 0 1.5 2\n", "invalid integer '1.5'", __LINE__);
    bad_ascii_faces("3 0 1 2\n3 0 one 2\n", "invalid integer 'one'", __LINE__);
    bad_ascii_faces("3 0 1 2\n3 0 1\n", "truncated", __LINE__);
    bad_ascii_faces("3 0 1 2\n", "truncated", __LINE__);
    bad_ascii_faces("3 0 1 2\n-3 0 1 2\n", "invalid list length", __LINE__);
    /* The ascii data line is reported. */
    bad_ascii_faces("3 0 1 2\n\n3 0 1 7\n", ":16:", __LINE__);
    BAD("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n0 0 zero\n",
        "invalid number 'zero'");
    BADB("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n0 0 1\0 2\n",
         "invalid number");

    for (int fmt = F_LE; fmt <= F_BE; fmt++)
        for (int extra = 0; extra < 2; extra++) {
            static const int oob[] = {3, 0, 1, 2, 4, 0, 1, 2, 4};
            static const int neg[] = {3, 0, 1, 2, 3, 0, -2, 3};
            static const int two[] = {3, 0, 1, 2, 2, 0, 1};
            static const int zero[] = {0, 3, 0, 1, 2};
            bad_binary_faces(fmt, "int", extra, oob, 2, "face 1 refers to vertex 4 of 4", __LINE__);
            bad_binary_faces(fmt, "uint", extra, oob, 2, "face 1 refers to vertex 4 of 4",
                             __LINE__);
            bad_binary_faces(fmt, "ushort", extra, oob, 2, "face 1 refers to vertex 4 of 4",
                             __LINE__);
            bad_binary_faces(fmt, "int", extra, neg, 2, "face 1 refers to vertex -2 of 4",
                             __LINE__);
            bad_binary_faces(fmt, "char", extra, neg, 2, "face 1 refers to vertex -2 of 4",
                             __LINE__);
            bad_binary_faces(fmt, "uint", extra, neg, 2, "face 1 refers to vertex 4294967294 of 4",
                             __LINE__);
            bad_binary_faces(fmt, "int", extra, two, 2, "face 1 has 2 vertices", __LINE__);
            bad_binary_faces(fmt, "int", extra, zero, 2, "face 0 has 0 vertices", __LINE__);
        }

    /* Huge counts must fail as truncated, not by allocating. */
    BADB("ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0",
         "truncated");
    BADB("ply\nformat binary_little_endian 1.0\nelement vertex 40000000000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0",
         NULL);
    BADB("ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n0 0 0\n",
         "truncated");
    BADB("ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
         "property float y\nproperty float z\nelement face 18446744073709551615\n"
         "property list uint int vertex_indices\nend_header\n"
         "\0\0\0\0\0\0\0\0\0\0\0\0\xff\xff\xff\xff\0\0\0\0",
         "truncated");
    BADB("ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
         "property float y\nproperty float z\nelement face 1\n"
         "property list uint int vertex_indices\nend_header\n"
         "\0\0\0\0\0\0\0\0\0\0\0\0\xff\xff\xff\xff\0\0\0\0",
         "truncated");
    BADB("ply\nformat binary_little_endian 1.0\nelement blob 1000000\n"
         "property list uint double data\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n\xff\xff\xff\x7f",
         "truncated");
}

/* Every proper prefix of a valid binary file must fail exactly once. */
static void test_truncation(void)
{
    static const int pick[] = {0, 1, 2, 4, 5};
    for (size_t pi = 0; pi < sizeof pick / sizeof pick[0]; pi++)
        for (int fmt = 0; fmt < 3; fmt++) {
            const variant *v = &variants[pick[pi]];
            wbuf w;
            build(&w, v, fmt);
            int failed = 0, wrong = 0;
            char path[512], msg[2048];
            snprintf(path, sizeof path, "%s/bad.ply", tmpdir);
            quiet_begin();
            for (size_t len = 0; len < w.n; len++) {
                write_file(path, w.b, len);
                ply_mesh m;
                int errs = error_error_count();
                sl_status st = ply_read(path, &m);
                if (st == SL_ERROR) {
                    failed++;
                    wrong += error_error_count() != errs + 1 || m.P || m.indices;
                    continue;
                }
                /* ascii may end inside the last number or its trailing space */
                wrong += fmt != F_ASCII || w.n - len > 4 || m.ntris != NT || m.nverts != NV;
                for (size_t t = 0; t < 3 * m.ntris; t++)
                    wrong += m.indices[t] >= m.nverts;
                ply_mesh_free(&m);
            }
            CHECK(quiet_end(msg, sizeof msg) == failed); /* one message per failure */
            CHECK(wrong == 0);
            if (fmt != F_ASCII)
                CHECK(failed == (int)w.n);
            else
                CHECK(failed >= (int)w.n - 4);
            free(w.b);
        }
}

/* Random byte damage: no crash, and either one error or a consistent mesh. */
static void test_fuzz(void)
{
    const char *quick = getenv("SL_TEST_QUICK");
    int rounds = quick && *quick ? 300 : 1200;
    int wrong = 0, oks = 0, errs_seen = 0;
    char path[512], msg[2048];
    snprintf(path, sizeof path, "%s/fuzz.ply", tmpdir);
    quiet_begin();
    for (int r = 0; r < rounds; r++) {
        const variant *v = &variants[r % (sizeof variants / sizeof variants[0])];
        wbuf w;
        build(&w, v, r % 3);
        int nflip = 1 + (int)(rnd() % 4);
        for (int k = 0; k < nflip; k++) {
            size_t at = rnd() % w.n;
            /* Mostly small edits (digits, counts), sometimes any byte. */
            if (rnd() % 2)
                w.b[at] = (unsigned char)rnd();
            else
                w.b[at] ^= (unsigned char)(1u << (rnd() % 8));
        }
        size_t len = rnd() % 8 == 0 ? rnd() % (w.n + 1) : w.n;
        write_file(path, w.b, len);
        free(w.b);
        ply_mesh m;
        int errs = error_error_count();
        sl_status st = ply_read(path, &m);
        if (st == SL_ERROR) {
            errs_seen++;
            wrong += error_error_count() != errs + 1 || m.P || m.indices;
            continue;
        }
        oks++;
        wrong += error_error_count() != errs || !m.P || !m.indices;
        for (size_t t = 0; t < 3 * m.ntris; t++)
            wrong += m.indices[t] >= m.nverts;
        ply_mesh_free(&m);
    }
    CHECK(quiet_end(msg, sizeof msg) == errs_seen);
    CHECK(wrong == 0);
    CHECK(oks > 0 && errs_seen > 0); /* the damage both breaks and spares files */
}

static void test_edge_cases(void)
{
    char path[512];
    ply_mesh m;
    /* No face element: a valid, empty triangle list. */
    static const char nofaces[] = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                                  "property float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n";
    snprintf(path, sizeof path, "%s/nofaces.ply", tmpdir);
    write_file(path, nofaces, strlen(nofaces));
    CHECK(ply_read(path, &m) == SL_OK);
    CHECK(m.nverts == 2 && m.ntris == 0 && m.P && m.indices && !m.N && !m.uv);
    if (m.P && m.nverts == 2)
        CHECK(m.P[0] == 1 && m.P[5] == 6);
    ply_mesh_free(&m);

    /* Doubles beyond float range become infinities, not undefined casts. */
    wbuf w = {NULL, 0, 0, F_LE, false};
    w_str(&w, "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\n"
              "property double y\nproperty double z\nend_header\n");
    w_val(&w, "double", 1e300);
    w_val(&w, "double", -1e300);
    w_val(&w, "double", 0.5);
    snprintf(path, sizeof path, "%s/huge.ply", tmpdir);
    write_file(path, w.b, w.n);
    free(w.b);
    CHECK(ply_read(path, &m) == SL_OK);
    CHECK(m.nverts == 1 && isinf(m.P[0]) && m.P[0] > 0 && isinf(m.P[1]) && m.P[1] < 0 &&
          m.P[2] == 0.5f);
    ply_mesh_free(&m);

    /* A face referencing a vertex element that comes later, and trailing
     * bytes after the last element, are both fine. */
    static const char later[] = "ply\r\nformat ascii 1.0\r\nelement face 1\r\n"
                                "property list uchar uint vertex_index\r\nelement vertex 3\r\n"
                                "property float z\r\nproperty float y\r\nproperty float x\r\n"
                                "end_header\r\n3 2 1 0\r\n1 2 3\r\n4 5 6\r\n7 8 9\r\nrest";
    snprintf(path, sizeof path, "%s/later.ply", tmpdir);
    write_file(path, later, strlen(later));
    CHECK(ply_read(path, &m) == SL_OK);
    CHECK(m.nverts == 3 && m.ntris == 1);
    if (m.nverts == 3 && m.ntris == 1) {
        CHECK(m.P[0] == 3 && m.P[1] == 2 && m.P[2] == 1 && m.P[8] == 7);
        CHECK(m.indices[0] == 2 && m.indices[1] == 1 && m.indices[2] == 0);
    }
    ply_mesh_free(&m);
}

/* ---- the shared scene's meshes ----------------------------------------- */

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static void test_scene_meshes(void)
{
    const char *shared = getenv("SL_SHARED_DIR");
    if (!shared || !*shared)
        shared = "/work/shared";
    char dir[512];
    snprintf(dir, sizeof dir, "%s/scenes/coffee/models", shared);
    DIR *d = opendir(dir);
    if (!d) {
        printf("test_ply: %s absent, scene meshes skipped\n", dir);
        return;
    }
    char *names[256];
    int nnames = 0;
    struct dirent *de;
    while ((de = readdir(d)) && nnames < 256) {
        size_t n = strlen(de->d_name);
        if (n > 4 && !strcmp(de->d_name + n - 4, ".ply"))
            names[nnames++] = strdup(de->d_name);
    }
    closedir(d);
    qsort(names, (size_t)nnames, sizeof names[0], cmp_str);

    size_t total_tris = 0;
    double seconds = 0;
    for (int i = 0; i < nnames; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        /* Whether the header declares normals and uv, to check presence. */
        char head[2048] = {0};
        FILE *f = fopen(path, "rb");
        if (f) {
            size_t got = fread(head, 1, sizeof head - 1, f);
            head[got] = 0;
            fclose(f);
        }
        char *eh = strstr(head, "end_header");
        if (eh)
            *eh = 0;
        bool has_n = strstr(head, " nx\n") != NULL, has_uv = strstr(head, " u\n") != NULL;

        ply_mesh m;
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        sl_status st = ply_read(path, &m);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        seconds += (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        CHECK(st == SL_OK);
        if (st != SL_OK) {
            free(names[i]);
            continue;
        }
        CHECK(m.nverts > 0 && m.ntris > 0);
        CHECK((m.N != NULL) == has_n);
        CHECK((m.uv != NULL) == has_uv);
        size_t bad = 0;
        for (size_t t = 0; t < 3 * m.ntris; t++)
            bad += m.indices[t] >= m.nverts;
        for (size_t k = 0; k < 3 * m.nverts; k++)
            bad += !isfinite(m.P[k]) || (m.N && !isfinite(m.N[k]));
        for (size_t k = 0; m.uv && k < 2 * m.nverts; k++)
            bad += !isfinite(m.uv[k]);
        /* Degenerate fans would mean misaligned decoding. */
        size_t degenerate = 0;
        for (size_t t = 0; t < m.ntris; t++) {
            const uint32_t *x = m.indices + 3 * t;
            degenerate += x[0] == x[1] || x[1] == x[2] || x[0] == x[2];
        }
        CHECK(bad == 0);
        CHECK(degenerate * 100 < m.ntris);
        if (bad)
            fprintf(stderr, "  %s: %zu bad values\n", names[i], bad);
        total_tris += m.ntris;
        ply_mesh_free(&m);
        free(names[i]);
    }
    CHECK(nnames > 0);
    CHECK(total_tris > 0);
    printf("test_ply: %d scene meshes, %zu triangles, read in %.1f ms\n", nnames, total_tris,
           1e3 * seconds);
}

int main(void)
{
    error_set_quiet(true);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/test_ply_XXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    test_variants();
    test_random_mesh();
    test_edge_cases();
    test_malformed_headers();
    test_malformed_data();
    test_truncation();
    test_fuzz();
    test_scene_meshes();

    /* Remove the scratch files. */
    DIR *d = opendir(tmpdir);
    if (d) {
        struct dirent *de;
        char path[1024];
        while ((de = readdir(d)))
            if (de->d_name[0] != '.') {
                snprintf(path, sizeof path, "%s/%s", tmpdir, de->d_name);
                unlink(path);
            }
        closedir(d);
    }
    rmdir(tmpdir);
    return check_done("test_ply");
}
