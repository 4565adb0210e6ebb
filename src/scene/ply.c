#include "scene/ply.h"

#include "base/fileio.h"

#include <errno.h>
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum ply_type { T_NONE, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 } ply_type;

static const size_t type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};

typedef enum ply_format { FMT_ASCII, FMT_LE, FMT_BE } ply_format;

/* Names point into the file buffer, which outlives the parse. */
typedef struct ply_prop {
    const char *name;
    size_t len;
    ply_type type;       /* scalar type, or the item type of a list */
    ply_type count_type; /* T_NONE for a scalar */
    int line;
} ply_prop;

typedef struct ply_elem {
    const char *name;
    size_t len;
    uint64_t count;
    ply_prop *props;
    size_t nprops, cap;
    int line;
} ply_elem;

typedef struct ply_ctx {
    const char *path;
    const uint8_t *data; /* whole file; data[size] == 0 so strtod stops at the end */
    size_t size;
    const uint8_t *p, *end; /* data cursor */
    ply_format fmt;
    int line; /* current line of ascii data */
    ply_elem *elems;
    size_t nelems, cap;
    const ply_elem *cur; /* element being decoded, for messages */
    uint64_t item;
} ply_ctx;

static sl_status ply_fail(const ply_ctx *c, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Formats first so that the file name is interned only when something fails. */
static sl_status ply_fail(const ply_ctx *c, int line, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    src_loc loc = {error_intern(c->path), line > 0 ? line : 0, 0};
    return error_at(loc, "%s", msg);
}

/* A header token made printable for messages (files may be binary garbage). */
static const char *printable(const uint8_t *s, size_t n, char buf[48])
{
    size_t k = 0;
    for (size_t i = 0; i < n && k < 40; i++)
        buf[k++] = (s[i] >= 32 && s[i] < 127) ? (char)s[i] : '?';
    if (n > 40)
        buf[k - 1] = buf[k - 2] = buf[k - 3] = '.';
    buf[k] = 0;
    return buf;
}

static bool is_space(uint8_t ch)
{
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n' || ch == '\v' || ch == '\f';
}

typedef struct tok {
    const uint8_t *s;
    size_t n;
} tok;

static bool tok_is(tok t, const char *word)
{
    size_t n = strlen(word);
    return t.n == n && memcmp(t.s, word, n) == 0;
}

/* Splits [s, e) at whitespace; stores up to max tokens, returns how many there are. */
static int split(const uint8_t *s, const uint8_t *e, tok *t, int max)
{
    int n = 0;
    while (s < e) {
        while (s < e && is_space(*s))
            s++;
        if (s == e)
            break;
        const uint8_t *b = s;
        while (s < e && !is_space(*s))
            s++;
        if (n < max)
            t[n] = (tok){b, (size_t)(s - b)};
        n++;
    }
    return n;
}

static ply_type parse_type(tok t)
{
    static const struct {
        const char *name;
        ply_type type;
    } names[] = {
        {"char", T_I8},   {"uchar", T_U8},   {"short", T_I16},   {"ushort", T_U16},
        {"int", T_I32},   {"uint", T_U32},   {"float", T_F32},   {"double", T_F64},
        {"int8", T_I8},   {"uint8", T_U8},   {"int16", T_I16},   {"uint16", T_U16},
        {"int32", T_I32}, {"uint32", T_U32}, {"float32", T_F32}, {"float64", T_F64},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (tok_is(t, names[i].name))
            return names[i].type;
    return T_NONE;
}

static bool is_int_type(ply_type t)
{
    return t != T_NONE && t != T_F32 && t != T_F64;
}

static bool parse_count(tok t, uint64_t *out)
{
    if (t.n == 0 || t.n > 20)
        return false;
    uint64_t v = 0;
    for (size_t i = 0; i < t.n; i++) {
        if (t.s[i] < '0' || t.s[i] > '9')
            return false;
        unsigned d = (unsigned)(t.s[i] - '0');
        if (v > (UINT64_MAX - d) / 10)
            return false;
        v = 10 * v + d;
    }
    *out = v;
    return true;
}

static sl_status add_elem(ply_ctx *c, tok name, uint64_t count, int line)
{
    if (c->nelems == c->cap) {
        size_t cap = c->cap ? 2 * c->cap : 8;
        ply_elem *grown = realloc(c->elems, cap * sizeof *grown);
        if (!grown)
            return ply_fail(c, line, "out of memory");
        c->elems = grown;
        c->cap = cap;
    }
    c->elems[c->nelems++] = (ply_elem){(const char *)name.s, name.n, count, NULL, 0, 0, line};
    return SL_OK;
}

static sl_status add_prop(ply_ctx *c, ply_elem *e, ply_prop p)
{
    if (e->nprops == e->cap) {
        size_t cap = e->cap ? 2 * e->cap : 8;
        ply_prop *grown = realloc(e->props, cap * sizeof *grown);
        if (!grown)
            return ply_fail(c, p.line, "out of memory");
        e->props = grown;
        e->cap = cap;
    }
    e->props[e->nprops++] = p;
    return SL_OK;
}

static sl_status parse_header(ply_ctx *c)
{
    const uint8_t *s = c->data, *end = c->data + c->size;
    bool have_format = false;
    char buf[48];
    for (int line = 1;; line++) {
        if (s >= end)
            return ply_fail(c, line == 1 ? 0 : line - 1,
                            line == 1 ? "empty file, not a PLY file" : "header has no end_header");
        const uint8_t *nl = memchr(s, '\n', (size_t)(end - s));
        const uint8_t *le = nl ? nl : end;
        tok t[6];
        int n = split(s, le, t, 6);
        s = nl ? nl + 1 : end;
        if (line == 1) {
            if (n != 1 || !tok_is(t[0], "ply"))
                return ply_fail(c, 0, "not a PLY file (no 'ply' magic line)");
            continue;
        }
        if (n == 0 || tok_is(t[0], "comment") || tok_is(t[0], "obj_info"))
            continue;
        if (tok_is(t[0], "format")) {
            if (n != 3)
                return ply_fail(c, line, "expected 'format <type> <version>'");
            if (tok_is(t[1], "ascii"))
                c->fmt = FMT_ASCII;
            else if (tok_is(t[1], "binary_little_endian"))
                c->fmt = FMT_LE;
            else if (tok_is(t[1], "binary_big_endian"))
                c->fmt = FMT_BE;
            else
                return ply_fail(c, line, "unsupported format '%s'", printable(t[1].s, t[1].n, buf));
            if (t[2].n < 1 || t[2].s[0] != '1')
                return ply_fail(c, line, "unsupported PLY version '%s'",
                                printable(t[2].s, t[2].n, buf));
            have_format = true;
        } else if (tok_is(t[0], "element")) {
            uint64_t count;
            if (n != 3)
                return ply_fail(c, line, "expected 'element <name> <count>'");
            if (!parse_count(t[2], &count))
                return ply_fail(c, line, "invalid element count '%s'",
                                printable(t[2].s, t[2].n, buf));
            if (add_elem(c, t[1], count, line))
                return SL_ERROR;
        } else if (tok_is(t[0], "property")) {
            if (c->nelems == 0)
                return ply_fail(c, line, "property before any element");
            ply_prop p = {0};
            p.line = line;
            tok name;
            if (n >= 2 && tok_is(t[1], "list")) {
                if (n != 5)
                    return ply_fail(c, line, "expected 'property list <count type> <type> <name>'");
                p.count_type = parse_type(t[2]);
                p.type = parse_type(t[3]);
                if (!is_int_type(p.count_type))
                    return ply_fail(c, line, "list count type '%s' is not an integer type",
                                    printable(t[2].s, t[2].n, buf));
                if (p.type == T_NONE)
                    return ply_fail(c, line, "unknown property type '%s'",
                                    printable(t[3].s, t[3].n, buf));
                name = t[4];
            } else {
                if (n != 3)
                    return ply_fail(c, line, "expected 'property <type> <name>'");
                p.type = parse_type(t[1]);
                if (p.type == T_NONE)
                    return ply_fail(c, line, "unknown property type '%s'",
                                    printable(t[1].s, t[1].n, buf));
                name = t[2];
            }
            p.name = (const char *)name.s;
            p.len = name.n;
            if (add_prop(c, &c->elems[c->nelems - 1], p))
                return SL_ERROR;
        } else if (tok_is(t[0], "end_header")) {
            if (n != 1)
                return ply_fail(c, line, "unexpected text after end_header");
            if (!have_format)
                return ply_fail(c, line, "header has no format line");
            c->p = s;
            c->end = end;
            c->line = line + 1;
            return SL_OK;
        } else {
            return ply_fail(c, line, "unexpected '%s' in header", printable(t[0].s, t[0].n, buf));
        }
    }
}

/* ---- value decoding ---------------------------------------------------- */

static inline uint16_t ld16(const uint8_t *p, bool be)
{
    return be ? (uint16_t)(p[0] << 8 | p[1]) : (uint16_t)(p[1] << 8 | p[0]);
}

static inline uint32_t ld32(const uint8_t *p, bool be)
{
    if (be)
        return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
    return (uint32_t)p[3] << 24 | (uint32_t)p[2] << 16 | (uint32_t)p[1] << 8 | p[0];
}

static inline uint64_t ld64(const uint8_t *p, bool be)
{
    uint64_t a = ld32(p, be), b = ld32(p + 4, be);
    return be ? a << 32 | b : b << 32 | a;
}

static inline float ldf32(const uint8_t *p, bool be)
{
    uint32_t u = ld32(p, be);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* Two's complement reinterpretation without implementation-defined casts. */
static inline int64_t sext(uint64_t u, unsigned bits)
{
    uint64_t sign = (uint64_t)1 << (bits - 1);
    return (int64_t)(u & (sign - 1)) - (int64_t)(u & sign);
}

static double load_scalar(const uint8_t *p, ply_type t, bool be)
{
    switch (t) {
    case T_I8:
        return (double)sext(p[0], 8);
    case T_U8:
        return p[0];
    case T_I16:
        return (double)sext(ld16(p, be), 16);
    case T_U16:
        return ld16(p, be);
    case T_I32:
        return (double)sext(ld32(p, be), 32);
    case T_U32:
        return ld32(p, be);
    case T_F32:
        return (double)ldf32(p, be);
    case T_F64: {
        uint64_t u = ld64(p, be);
        double d;
        memcpy(&d, &u, sizeof d);
        return d;
    }
    case T_NONE:
        break;
    }
    return 0;
}

static float to_float(double d)
{
    if (d > (double)FLT_MAX)
        return INFINITY;
    if (d < -(double)FLT_MAX)
        return -INFINITY;
    return (float)d;
}

static sl_status truncated(const ply_ctx *c)
{
    return ply_fail(c, c->fmt == FMT_ASCII ? c->line : 0,
                    "truncated data in element '%.*s' (item %" PRIu64 " of %" PRIu64 ")",
                    (int)c->cur->len, c->cur->name, c->item, c->cur->count);
}

static sl_status read_ascii(ply_ctx *c, ply_type t, double *v)
{
    const uint8_t *p = c->p, *end = c->end;
    while (p < end && is_space(*p)) {
        if (*p == '\n')
            c->line++;
        p++;
    }
    c->p = p;
    if (p == end)
        return truncated(c);
    const uint8_t *b = p;
    while (p < end && !is_space(*p))
        p++;
    char *q;
    double d = strtod((const char *)b, &q);
    char buf[48];
    if ((const uint8_t *)q != p || (is_int_type(t) && d != floor(d)))
        return ply_fail(c, c->line, "invalid %s '%s' in element '%.*s'",
                        is_int_type(t) ? "integer" : "number", printable(b, (size_t)(p - b), buf),
                        (int)c->cur->len, c->cur->name);
    c->p = p;
    *v = d;
    return SL_OK;
}

static sl_status read_value(ply_ctx *c, ply_type t, double *v)
{
    if (c->fmt == FMT_ASCII)
        return read_ascii(c, t, v);
    size_t n = type_size[t];
    if ((size_t)(c->end - c->p) < n)
        return truncated(c);
    *v = load_scalar(c->p, t, c->fmt == FMT_BE);
    c->p += n;
    return SL_OK;
}

static sl_status read_count(ply_ctx *c, const ply_prop *p, uint32_t *count)
{
    double d;
    if (read_value(c, p->count_type, &d))
        return SL_ERROR;
    if (!(d >= 0 && d <= (double)UINT32_MAX))
        return ply_fail(c, c->fmt == FMT_ASCII ? c->line : 0,
                        "invalid list length %.17g for property '%.*s' of '%.*s' item %" PRIu64, d,
                        (int)p->len, p->name, (int)c->cur->len, c->cur->name, c->item);
    *count = (uint32_t)d;
    return SL_OK;
}

/* Skips one value of property p (a scalar or a whole list). */
static sl_status skip_prop(ply_ctx *c, const ply_prop *p)
{
    double d;
    if (p->count_type == T_NONE)
        return read_value(c, p->type, &d);
    uint32_t n = 0;
    if (read_count(c, p, &n))
        return SL_ERROR;
    if (c->fmt != FMT_ASCII) {
        size_t bytes = (size_t)n * type_size[p->type];
        if ((size_t)(c->end - c->p) < bytes)
            return truncated(c);
        c->p += bytes;
        return SL_OK;
    }
    for (uint32_t i = 0; i < n; i++)
        if (read_ascii(c, p->type, &d))
            return SL_ERROR;
    return SL_OK;
}

/* Bytes per item if e has no list properties, else 0; *min gets a lower bound
 * on the bytes of one item in any format. */
static size_t fixed_stride(const ply_elem *e, size_t *min)
{
    size_t stride = 0, lo = 0;
    bool lists = false;
    for (size_t j = 0; j < e->nprops; j++) {
        const ply_prop *p = &e->props[j];
        if (p->count_type != T_NONE) {
            lists = true;
            lo += type_size[p->count_type];
        } else {
            stride += type_size[p->type];
            lo += type_size[p->type];
        }
    }
    *min = lo;
    return lists ? 0 : stride;
}

/* Rejects element counts the remaining data cannot hold, before allocating:
 * a binary item needs at least min bytes, an ascii one a character per value. */
static sl_status check_room(ply_ctx *c, const ply_elem *e, size_t min)
{
    size_t room = (size_t)(c->end - c->p);
    size_t per = c->fmt == FMT_ASCII ? e->nprops : min;
    if (per > 0 && e->count > room / per) {
        c->item = room / per;
        return truncated(c);
    }
    return SL_OK;
}

static sl_status skip_elem(ply_ctx *c, const ply_elem *e)
{
    if (e->nprops == 0 || e->count == 0)
        return SL_OK;
    size_t min, stride = fixed_stride(e, &min);
    if (check_room(c, e, min))
        return SL_ERROR;
    if (c->fmt != FMT_ASCII && stride) {
        c->p += (size_t)e->count * stride;
        return SL_OK;
    }
    for (c->item = 0; c->item < e->count; c->item++)
        for (size_t j = 0; j < e->nprops; j++)
            if (skip_prop(c, &e->props[j]))
                return SL_ERROR;
    return SL_OK;
}

/* ---- vertices ---------------------------------------------------------- */

enum { SLOT_X, SLOT_Y, SLOT_Z, SLOT_NX, SLOT_NY, SLOT_NZ, SLOT_U, SLOT_V, NSLOTS };

static int find_prop(const ply_elem *e, const char *name)
{
    for (size_t j = 0; j < e->nprops; j++)
        if (tok_is((tok){(const uint8_t *)e->props[j].name, e->props[j].len}, name))
            return (int)j;
    return -1;
}

static sl_status find_vertex_props(ply_ctx *c, const ply_elem *e, int slot[NSLOTS])
{
    static const char *const xyz[] = {"x", "y", "z", "nx", "ny", "nz"};
    static const char *const uvnames[][2] = {
        {"u", "v"}, {"s", "t"}, {"texture_u", "texture_v"}, {"texture_s", "texture_t"}};
    for (int k = 0; k < 6; k++)
        slot[k] = find_prop(e, xyz[k]);
    slot[SLOT_U] = slot[SLOT_V] = -1;
    for (size_t k = 0; k < sizeof uvnames / sizeof uvnames[0]; k++) {
        int u = find_prop(e, uvnames[k][0]), v = find_prop(e, uvnames[k][1]);
        if (u >= 0 && v >= 0) {
            slot[SLOT_U] = u;
            slot[SLOT_V] = v;
            break;
        }
    }
    for (int k = 0; k < 3; k++)
        if (slot[k] < 0)
            return ply_fail(c, e->line, "vertex element has no '%s' property", xyz[k]);
    if (slot[SLOT_NX] < 0 || slot[SLOT_NY] < 0 || slot[SLOT_NZ] < 0)
        slot[SLOT_NX] = slot[SLOT_NY] = slot[SLOT_NZ] = -1;
    for (int k = 0; k < NSLOTS; k++)
        if (slot[k] >= 0 && e->props[slot[k]].count_type != T_NONE)
            return ply_fail(c, e->props[slot[k]].line, "vertex property '%.*s' must not be a list",
                            (int)e->props[slot[k]].len, e->props[slot[k]].name);
    return SL_OK;
}

static sl_status read_vertices(ply_ctx *c, const ply_elem *e, const int slot[NSLOTS], ply_mesh *m)
{
    size_t n = (size_t)e->count;
    size_t min, stride = fixed_stride(e, &min);
    if (check_room(c, e, min))
        return SL_ERROR;
    m->nverts = n;
    m->P = malloc((n ? n : 1) * 3 * sizeof(float));
    if (slot[SLOT_NX] >= 0)
        m->N = malloc((n ? n : 1) * 3 * sizeof(float));
    if (slot[SLOT_U] >= 0)
        m->uv = malloc((n ? n : 1) * 2 * sizeof(float));
    if (!m->P || (slot[SLOT_NX] >= 0 && !m->N) || (slot[SLOT_U] >= 0 && !m->uv))
        return ply_fail(c, e->line, "out of memory for %zu vertices", n);

    /* Where each slot's value goes: array, components per vertex, component. */
    float *dst[NSLOTS] = {m->P, m->P, m->P, m->N, m->N, m->N, m->uv, m->uv};
    static const unsigned width[NSLOTS] = {3, 3, 3, 3, 3, 3, 2, 2};
    static const unsigned comp[NSLOTS] = {0, 1, 2, 0, 1, 2, 0, 1};
    int nslots = 0, slot_of[NSLOTS], prop_slot[NSLOTS];
    for (int k = 0; k < NSLOTS; k++)
        if (slot[k] >= 0) {
            slot_of[nslots] = k;
            prop_slot[nslots++] = slot[k];
        }

    if (c->fmt != FMT_ASCII && stride) {
        /* Fixed layout: decode each wanted value from its offset. */
        bool be = c->fmt == FMT_BE, all_float = true;
        size_t off[NSLOTS];
        ply_type type[NSLOTS];
        for (int s = 0; s < nslots; s++) {
            off[s] = 0;
            for (int j = 0; j < prop_slot[s]; j++)
                off[s] += type_size[e->props[j].type];
            type[s] = e->props[prop_slot[s]].type;
            all_float &= type[s] == T_F32;
        }
        const uint8_t *p = c->p;
        for (size_t i = 0; i < n; i++, p += stride)
            for (int s = 0; s < nslots; s++) {
                int k = slot_of[s];
                float f = all_float ? ldf32(p + off[s], be)
                                    : to_float(load_scalar(p + off[s], type[s], be));
                dst[k][i * width[k] + comp[k]] = f;
            }
        c->p = p;
        return SL_OK;
    }

    int *which = malloc(e->nprops * sizeof *which); /* slot of each property, or -1 */
    if (!which)
        return ply_fail(c, e->line, "out of memory");
    for (size_t j = 0; j < e->nprops; j++)
        which[j] = -1;
    for (int s = 0; s < nslots; s++)
        which[prop_slot[s]] = slot_of[s];
    sl_status st = SL_OK;
    for (c->item = 0; c->item < n && !st; c->item++) {
        size_t i = (size_t)c->item;
        for (size_t j = 0; j < e->nprops && !st; j++) {
            int k = which[j];
            double d;
            if (k < 0)
                st = skip_prop(c, &e->props[j]);
            else if (!(st = read_value(c, e->props[j].type, &d)))
                dst[k][i * width[k] + comp[k]] = to_float(d);
        }
    }
    free(which);
    return st;
}

/* ---- faces ------------------------------------------------------------- */

typedef struct tri_buf {
    uint32_t *idx;
    size_t n, cap; /* in triangles */
} tri_buf;

static bool tri_reserve(tri_buf *b, size_t more)
{
    if (b->n + more <= b->cap)
        return true;
    size_t cap = b->cap ? b->cap : 16;
    while (cap < b->n + more) {
        if (cap > SIZE_MAX / 24)
            return false;
        cap *= 2;
    }
    uint32_t *grown = realloc(b->idx, cap * 3 * sizeof *grown);
    if (!grown)
        return false;
    b->idx = grown;
    b->cap = cap;
    return true;
}

static sl_status bad_index(const ply_ctx *c, double v, size_t nverts)
{
    return ply_fail(c, c->fmt == FMT_ASCII ? c->line : 0,
                    "face %" PRIu64 " refers to vertex %.17g of %zu", c->item, v, nverts);
}

static sl_status few_vertices(const ply_ctx *c, uint32_t n)
{
    return ply_fail(c, c->fmt == FMT_ASCII ? c->line : 0,
                    "face %" PRIu64 " has %" PRIu32 " vertices (needs at least 3)", c->item, n);
}

static sl_status oom_tris(const ply_ctx *c)
{
    return ply_fail(c, 0, "out of memory for triangles");
}

/* The common binary layout: only the index list, uchar counts, 32-bit indices. */
static sl_status read_faces_fast(ply_ctx *c, const ply_elem *e, size_t nverts, tri_buf *b)
{
    bool be = c->fmt == FMT_BE, is_signed = e->props[0].type == T_I32;
    const uint8_t *p = c->p, *end = c->end;
    for (c->item = 0; c->item < e->count; c->item++) {
        if (p == end)
            goto trunc;
        uint32_t n = *p++;
        if (n < 3)
            return few_vertices(c, n);
        if ((size_t)(end - p) < 4 * (size_t)n)
            goto trunc;
        if (!tri_reserve(b, n - 2))
            return oom_tris(c);
        uint32_t v[3];
        for (uint32_t k = 0; k < n; k++, p += 4) {
            uint32_t u = ld32(p, be);
            if (u >= nverts || (is_signed && (u & 0x80000000u)))
                return bad_index(c, is_signed ? (double)sext(u, 32) : (double)u, nverts);
            if (k < 2) {
                v[k] = u;
                continue;
            }
            v[2] = u;
            uint32_t *t = b->idx + 3 * b->n++;
            t[0] = v[0];
            t[1] = v[1];
            t[2] = v[2];
            v[1] = u;
        }
    }
    c->p = p;
    return SL_OK;
trunc:
    c->p = p;
    return truncated(c);
}

static sl_status read_faces(ply_ctx *c, const ply_elem *e, int fi, size_t nverts, tri_buf *b)
{
    size_t min;
    fixed_stride(e, &min);
    if (check_room(c, e, min))
        return SL_ERROR;
    /* One triangle per face is typical; more grows the buffer. */
    if (!tri_reserve(b, (size_t)e->count))
        return oom_tris(c);
    const ply_prop *ip = &e->props[fi];
    if (c->fmt != FMT_ASCII && e->nprops == 1 && ip->count_type == T_U8 &&
        (ip->type == T_I32 || ip->type == T_U32))
        return read_faces_fast(c, e, nverts, b);

    for (c->item = 0; c->item < e->count; c->item++)
        for (size_t j = 0; j < e->nprops; j++) {
            if ((int)j != fi) {
                if (skip_prop(c, &e->props[j]))
                    return SL_ERROR;
                continue;
            }
            uint32_t n = 0;
            if (read_count(c, ip, &n))
                return SL_ERROR;
            if (n < 3)
                return few_vertices(c, n);
            uint32_t v[3];
            for (uint32_t k = 0; k < n; k++) {
                double d;
                if (read_value(c, ip->type, &d))
                    return SL_ERROR;
                if (!(d >= 0 && d < (double)nverts))
                    return bad_index(c, d, nverts);
                uint32_t u = (uint32_t)d;
                if (k < 2) {
                    v[k] = u;
                    continue;
                }
                if (!tri_reserve(b, 1))
                    return oom_tris(c);
                uint32_t *t = b->idx + 3 * b->n++;
                t[0] = v[0];
                t[1] = v[1];
                t[2] = u;
                v[1] = u;
            }
        }
    return SL_OK;
}

/* ---- driver ------------------------------------------------------------ */

static sl_status read_file(ply_ctx *c)
{
    unsigned char *buf;
    size_t n;
    if (fileio_read(c->path, PLY_MAX_BYTES, &buf, &n) != SL_OK)
        return SL_ERROR;
    c->data = buf;
    c->size = n;
    return SL_OK;
}

static sl_status decode(ply_ctx *c, ply_mesh *m)
{
    if (parse_header(c))
        return SL_ERROR;
    const ply_elem *ve = NULL, *fe = NULL;
    for (size_t i = 0; i < c->nelems; i++) {
        const ply_elem *e = &c->elems[i];
        tok name = {(const uint8_t *)e->name, e->len};
        if (!ve && tok_is(name, "vertex"))
            ve = e;
        else if (!fe && tok_is(name, "face"))
            fe = e;
    }
    if (!ve)
        return ply_fail(c, 0, "no vertex element");
    int slot[NSLOTS];
    if (find_vertex_props(c, ve, slot))
        return SL_ERROR;
    if (ve->count > UINT32_MAX)
        return ply_fail(c, ve->line, "too many vertices (%" PRIu64 ")", ve->count);
    int fi = -1;
    if (fe) {
        fi = find_prop(fe, "vertex_indices");
        if (fi < 0)
            fi = find_prop(fe, "vertex_index");
        if (fi < 0)
            return ply_fail(c, fe->line, "face element has no vertex_indices property");
        const ply_prop *p = &fe->props[fi];
        if (p->count_type == T_NONE)
            return ply_fail(c, p->line, "face property '%.*s' must be a list", (int)p->len,
                            p->name);
        if (!is_int_type(p->type))
            return ply_fail(c, p->line, "face vertex indices must have an integer type");
    }

    tri_buf tris = {0};
    for (size_t i = 0; i < c->nelems; i++) {
        const ply_elem *e = &c->elems[i];
        c->cur = e;
        c->item = 0;
        sl_status st;
        if (e == ve)
            st = read_vertices(c, e, slot, m);
        else if (e == fe)
            st = read_faces(c, e, fi, (size_t)ve->count, &tris);
        else
            st = skip_elem(c, e);
        if (st) {
            free(tris.idx);
            return SL_ERROR;
        }
    }
    if (!tris.idx && !(tris.idx = malloc(3 * sizeof(uint32_t))))
        return ply_fail(c, 0, "out of memory");
    m->indices = tris.idx;
    m->ntris = tris.n;
    return SL_OK;
}

sl_status ply_read(const char *path, ply_mesh *out)
{
    *out = (ply_mesh){0};
    if (!path)
        return error_msg("ply_read: no file name");
    ply_ctx c = {0};
    c.path = path;
    if (read_file(&c))
        return SL_ERROR;
    ply_mesh m = {0};
    sl_status st = decode(&c, &m);
    for (size_t i = 0; i < c.nelems; i++)
        free(c.elems[i].props);
    free(c.elems);
    free((void *)c.data);
    if (st) {
        ply_mesh_free(&m);
        return SL_ERROR;
    }
    *out = m;
    return SL_OK;
}

void ply_mesh_free(ply_mesh *m)
{
    if (!m)
        return;
    free(m->P);
    free(m->N);
    free(m->uv);
    free(m->indices);
    *m = (ply_mesh){0};
}
