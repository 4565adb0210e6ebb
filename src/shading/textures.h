/* textures: the pbrt-v3 textures a material input can be (constant, scale,
 * mix, checkerboard, imagemap, bilerp, uv, dots, fbm, wrinkled, windy,
 * marble) with their 2D mappings, created from parameters and evaluated at
 * a surface point.
 *
 * Textures live in scene.textures and refer to their sub-textures by index,
 * so evaluation is a short recursion over plain records. Float textures keep
 * their value in all three components. */
#ifndef SL_TEXTURES_H
#define SL_TEXTURES_H

#include "pbrt/params.h"
#include "scene/scene.h"

/* Evaluates texture `tex` of s at ctx, recursing through sub-textures. An
 * index out of range (or -1) gives black, so a broken record cannot crash
 * the renderer. Thread-safe (reads only). */
vec3 textures_eval_graph(const scene *s, int tex, const texture_ctx *ctx);

/* textures_eval_graph, with constants (most material inputs) read in place
 * instead of through the recursive evaluator. */
static inline vec3 textures_eval(const scene *s, int tex, const texture_ctx *ctx)
{
    if (s && tex >= 0 && tex < s->ntextures && s->textures[tex].kind == TEX_CONSTANT)
        return s->textures[tex].value;
    return textures_eval_graph(s, tex, ctx);
}

/* The first component of textures_eval (float textures). */
static inline float textures_eval_float(const scene *s, int tex, const texture_ctx *ctx)
{
    return textures_eval(s, tex, ctx).x;
}

/* The most work one lookup of a texture may take, in node evaluations (a
 * noise texture counts one per octave). Sub-textures are evaluated where
 * they are used, so a graph that uses a texture twice at every level would
 * cost 2^depth: the builder refuses graphs past this cost. */
#define TEXTURES_MAX_COST 10000u

/* The cost of one lookup of t (not yet in s) whose sub-textures are records
 * of s with their cost set: 1 plus the sum of the sub-textures' costs (the
 * larger of the two for checkerboard and dots, which evaluate one), plus the
 * octaves of noise textures. Saturates at UINT_MAX. */
unsigned textures_cost(const scene *s, const texture *t);

/* True if texture `tex` has the same value everywhere (a constant, or scale,
 * mix, checkerboard, dots or bilerp of such with a constant result); the value is stored in
 * *value if value is not NULL. False for an invalid index. */
bool textures_is_constant(const scene *s, int tex, vec3 *value);

/* How the builder resolves a material's or texture's inputs: `input` returns
 * the index of a texture for parameter `name` of params: the named texture
 * when the parameter is given as "texture name" (an error at the parameter's
 * location if no such texture exists in the namespace, float or colour as
 * is_float says, as pbrt-v3 keeps them apart), else a constant texture made
 * from the given value (rgb, spectrum, float...), else a constant from `def`
 * (all three components used for colours, def.x for floats). Returns -1 only
 * after reporting an error. The parameter is marked used. */
typedef struct texture_resolver {
    void *user;
    int (*input)(void *user, param_list *params, const char *name, vec3 def, bool is_float);
} texture_resolver;

/* Creates texture `name` of class tex_class from params into *out, resolving
 * sub-textures through res (which must not be NULL). ctm is the current
 * transformation matrix at the Texture directive (texture space to world;
 * NULL means identity). Classes, with pbrt-v3's parameters and defaults:
 *   constant:     "value" (1)
 *   scale:        "tex1" (1) * "tex2" (1)
 *   mix:          lerp("amount" (float, 0.5), "tex1" (0), "tex2" (1))
 *   checkerboard: "tex1" (1), "tex2" (0), "dimension" 2 (3: warning, treated
 *                 as 2D), "aamode" (ignored: point-sampled), 2D mapping
 *   imagemap:     "filename" (relative to the directory of loc.file),
 *                 "scale" (1), "invert" (false: pbrt-v4's max(0, 1 - v)),
 *                 "wrap" repeat|black|clamp, "gamma" (default: the file name
 *                 ends in .png or .tga, as pbrt-v3: sRGB-decode the stored
 *                 values; pbrt-v4's "encoding" "sRGB"|"linear" also sets it),
 *                 "filter" trilinear (default)|bilinear|point ("ewa" is
 *                 trilinear), "trilinear" and "maxanisotropy" accepted and
 *                 ignored (always trilinear: no EWA). Float versions take the
 *                 luminance Y of the stored RGB, then the sRGB decoding (as
 *                 pbrt-v3). An unreadable file gives a warning and a
 *                 constant 0.5 (pbrt-v3 goes on too). Images are cached by
 *                 (path, float, gamma, wrap): shared textures read once.
 *                 The filter width is 2 * max(ds, dt) (pbrt-v3's trilinear
 *                 rule on its differentials) with the per-pixel change of s
 *                 and t estimated from the ray cone: for the uv mapping
 *                 ds = |uscale| * footprint / |dpdu|, dt = |vscale| *
 *                 footprint / |dpdv|; for the other mappings the change of
 *                 (s, t) over footprint-long steps along the unit tangents.
 *   bilerp:       "v00" (0) "v01" (1) "v10" (0) "v11" (1), 2D mapping
 *   uv:           (s - floor(s), t - floor(t), 0), 2D mapping
 *   dots:         "inside" (1) within the dots, "outside" (0), 2D mapping
 *                 (pbrt-v3 passes them to its constructor swapped, so its
 *                 renders show "inside" outside; this follows the names)
 *   fbm:          "octaves" (8) "roughness" (0.5)
 *   wrinkled:     "octaves" (8) "roughness" (0.5) (turbulence)
 *   windy:        no parameters
 *   marble:       "octaves" (8) "roughness" (0.5) "scale" (1) "variation"
 *                 (0.2); colour (a float marble gives a warning, red channel)
 * The 2D mapping: "mapping" uv ("uscale" "vscale" (1) "udelta" "vdelta" (0)),
 * spherical and cylindrical (of the point taken to texture space by the
 * inverse of ctm), planar ("v1" (1,0,0) "v2" (0,1,0) "udelta" "vdelta" (0),
 * of the world-space point as pbrt-v3 does); another name: warning, uv. The
 * 3D textures (fbm, wrinkled, windy, marble) map the point by ctm itself, as
 * pbrt-v3 does (its IdentityMapping3D receives the texture-to-world matrix as
 * its world-to-texture one). Noise is Perlin's improved gradient noise with a
 * permutation table of this module's own (a fixed-seed shuffle), so the
 * patterns are pbrt's in character and statistics but not value for value.
 * Sub-textures are of the texture's own namespace (is_float); "amount" is
 * always a float texture. Any other class gives a warning at loc naming it
 * and a constant 0.5 so the render goes on (its parameters are then not
 * reported). Unused parameters of supported classes are reported with
 * params_report_unused(params, "Texture \"name\""). Returns SL_ERROR only when
 * the resolver failed (already reported); *out is then unspecified. */
sl_status textures_create_at(const char *name, const char *tex_class, bool is_float,
                             param_list *params, src_loc loc, const transform *ctm,
                             const texture_resolver *res, texture *out);

/* textures_create_at with the identity transform (kept for existing callers). */
sl_status textures_create(const char *name, const char *tex_class, bool is_float,
                          param_list *params, src_loc loc, const texture_resolver *res,
                          texture *out);

/* Releases what a texture record holds (an imagemap's reference to a cached
 * image, see io/image_cache.h). Records are then plain data; safe on any
 * record, twice too. */
void textures_release(texture *t);

/* pbrt-v3's Perlin noise at p (0 at integer lattice points, in [-1, 1]), and
 * its fractional Brownian motion and turbulence sums over octaves (the
 * number of octaves reduced by the footprint vectors dpdx, dpdy as pbrt-v3:
 * clamp(-1 - log2(max |dp|) , 0, octaves)). Exposed for tests. */
float textures_noise(vec3 p);
float textures_fbm(vec3 p, vec3 dpdx, vec3 dpdy, float omega, int octaves);
float textures_turbulence(vec3 p, vec3 dpdx, vec3 dpdy, float omega, int octaves);

#endif
