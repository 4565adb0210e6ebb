/* ply: a reader for PLY triangle meshes (Stanford polygon files), as
 * referenced by pbrt's "plymesh" shape.
 *
 * Handles ascii, binary_little_endian and binary_big_endian data of any
 * layout: properties and elements the renderer does not need are skipped,
 * list properties included. Polygons are split into triangles as a fan. */
#ifndef SL_PLY_H
#define SL_PLY_H

#include <stddef.h>
#include <stdint.h>

#include "base/error.h"

typedef struct ply_mesh {
    size_t nverts, ntris;
    float *P;          /* 3*nverts positions */
    float *N;          /* 3*nverts normals, or NULL if the file has none */
    float *uv;         /* 2*nverts texture coordinates, or NULL */
    uint32_t *indices; /* 3*ntris; quads (and convex polygons) split into triangles as a fan */
} ply_mesh;

/* The largest PLY file read, in bytes. */
#define PLY_MAX_BYTES ((size_t)1 << 32)

/* Reads the PLY file at path (non-NULL), a regular file of at most
 * PLY_MAX_BYTES, into *out (non-NULL). Element counts are checked against
 * the bytes left in the file before anything is allocated for them.
 *
 * Vertex element "vertex": x y z required; nx ny nz give N only when all three
 * are present; uv from the first complete pair of u/v, s/t, texture_u/texture_v,
 * texture_s/texture_t; these may have any scalar type (char uchar short ushort
 * int uint float double, or int8 ... float64), other properties are skipped.
 * Face element "face": list property vertex_indices (or vertex_index) with
 * integer count and index types; every face needs >= 3 vertices and indices
 * in [0, nverts). Other elements and properties are skipped. Only the first
 * "vertex" and the first "face" element are used. A file without a face
 * element gives ntris == 0 (not an error; the caller decides).
 *
 * On success returns SL_OK; *out owns its arrays (P and indices are never
 * NULL, even when empty) and the caller frees them with ply_mesh_free. On any
 * problem (unreadable file, not a PLY, unsupported format, bad header,
 * truncated or malformed data, index out of range) reports one error with
 * error_at at path:line (the header line, the data line for ascii data, or 0)
 * and returns SL_ERROR with *out zeroed. ASCII numbers are parsed with strtod,
 * so the C locale ("." decimal point) is assumed. */
sl_status ply_read(const char *path, ply_mesh *out);

/* Frees the arrays of m and zeroes it; m may be NULL or already freed. */
void ply_mesh_free(ply_mesh *m);

#endif
