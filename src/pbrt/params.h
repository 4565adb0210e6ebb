/* params: the typed parameter lists of pbrt entity directives.
 *
 * A list holds `"type name" values` entries as parsed. Lookups are by name,
 * convert between compatible types, fall back to a default with a warning on
 * an incompatible type, and mark the parameter used so that the builder can
 * warn about parameters nothing looked at. */
#ifndef SL_PARAMS_H
#define SL_PARAMS_H

#include <stdbool.h>
#include <stddef.h>

#include "base/error.h"
#include "base/vecmath.h"

typedef enum param_type {
    PARAM_INTEGER,
    PARAM_FLOAT,
    PARAM_POINT2,
    PARAM_VECTOR2,
    PARAM_POINT3,
    PARAM_VECTOR3,
    PARAM_NORMAL,
    PARAM_RGB,
    PARAM_XYZ,
    PARAM_SPECTRUM,
    PARAM_BLACKBODY,
    PARAM_BOOL,
    PARAM_STRING,
    PARAM_TEXTURE
} param_type;

typedef struct param {
    param_type type;
    char *name;   /* "radius" (owned) */
    src_loc loc;  /* where the "type name" string starts */
    size_t count; /* number of values */
    double *nums; /* numeric values, bools as 0/1; NULL for string types (owned) */
    char **strs;  /* PARAM_STRING, PARAM_TEXTURE values, or a spectrum file name; else NULL
                     (owned, each string owned) */
    bool used;    /* set by every lookup */
} param;

typedef struct param_list {
    param *items;
    size_t count, cap;
    src_loc loc; /* the directive */
} param_list;

/* An empty list (no allocation). */
void params_init(param_list *l);
/* Frees every parameter and the array; leaves l empty and reusable. */
void params_free(param_list *l);
/* Deep copy of src into dst (dst is overwritten, not freed first); `used`
 * flags and locations are copied. On failure dst is left empty. */
sl_status params_copy(const param_list *src, param_list *dst);
/* Appends *p, taking ownership of p->name, p->nums, p->strs (the caller must
 * not free them, even on failure). A parameter with the same name as an
 * earlier one replaces it, with a warning at p->loc. */
sl_status params_add(param_list *l, param *p);
/* Frees the arrays of one parameter not in a list. */
void params_free_param(param *p);

/* The parameter called `name` (marked used), or NULL if absent. */
param *params_find(param_list *l, const char *name);

/* Typed lookups: the first value of `name`, or `def` if absent. A parameter of
 * an incompatible type gives a warning at its location and `def`. A
 * parameter given as a texture is left alone (not marked used, no warning,
 * `def`): the caller asks params_get_texture for it.
 * float: INTEGER or FLOAT. int: INTEGER (or an integral FLOAT). bool: BOOL.
 * string: STRING. point3: POINT3, VECTOR3, NORMAL. */
float params_get_float(param_list *l, const char *name, float def);
int params_get_int(param_list *l, const char *name, int def);
bool params_get_bool(param_list *l, const char *name, bool def);
const char *params_get_string(param_list *l, const char *name, const char *def);
vec3 params_get_point3(param_list *l, const char *name, vec3 def);

/* A colour (linear sRGB): RGB as is; XYZ through the standard XYZ->sRGB
 * matrix; BLACKBODY (pbrt-v3 pairs of temperature K and scale, or a single
 * temperature) as Planck's law converted to RGB and normalised so that its
 * largest RGB component is 1, times scale; SPECTRUM (lambda nm, value) pairs,
 * interpolated linearly (clamped at the ends), integrated against the CIE 1931
 * matching functions (Wyman, Sloan & Shirley 2013 fit) with Y of the constant
 * spectrum 1 normalised to 1, then to RGB; a spectrum file name or named
 * spectrum: warning, def; a single FLOAT: grey. Negative components of
 * converted spectra are clamped to 0. Returns def if absent. */
vec3 params_get_rgb(param_list *l, const char *name, vec3 def);

/* The texture name if the parameter is given as `"texture name" "texname"`,
 * else NULL (and the parameter is not marked used then). */
const char *params_get_texture(param_list *l, const char *name);

/* One warning per parameter never looked up:
 * `file:line:col: warning: unused parameter "float foo" in Shape "sphere"`
 * (what = `Shape "sphere"`; the canonical type name is printed). */
void params_report_unused(const param_list *l, const char *what);

/* "float", "rgb", ... as written in pbrt files (the canonical spelling). */
const char *params_type_name(param_type t);

/* Parses a type word of a "type name" declaration ("point" and "point3",
 * "color" and "rgb", "normal" and "normal3", "vector" and "vector3" are
 * synonyms). Returns false for an unknown word. */
bool params_type_from_name(const char *word, size_t len, param_type *out);

/* Conversions used by params_get_rgb, exposed for tests. */
vec3 params_xyz_to_rgb(const double xyz[3]);
/* Normalised blackbody RGB (largest component 1) at temperature kelvin;
 * black for kelvin <= 0. */
vec3 params_blackbody_rgb(double kelvin);
/* RGB of a piecewise-linear spectrum given as n (lambda, value) pairs (any
 * order); black if n == 0. */
vec3 params_spectrum_rgb(const double *pairs, size_t n);

#endif
