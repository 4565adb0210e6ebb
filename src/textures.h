/* textures: the pbrt-v3 textures a material input can be (constant,
 * checkerboard, scale, mix), created from parameters and evaluated at a
 * surface point.
 *
 * Textures live in scene.textures and refer to their sub-textures by index,
 * so evaluation is a short recursion over plain records. Float textures keep
 * their value in all three components. */
#ifndef SL_TEXTURES_H
#define SL_TEXTURES_H

#include "params.h"
#include "scene.h"

/* Evaluates texture `tex` of s at ctx, recursing through scale, mix and
 * checkerboard sub-textures. An index out of range (or -1) gives black, so a
 * broken record cannot crash the renderer. Thread-safe (reads only). */
vec3 textures_eval(const scene *s, int tex, const texture_ctx *ctx);
/* The first component of textures_eval (float textures). */
float textures_eval_float(const scene *s, int tex, const texture_ctx *ctx);

/* True if texture `tex` has the same value everywhere (a constant, or scale,
 * mix or checkerboard of such with a constant result); the value is stored in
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
 * sub-textures through res (which must not be NULL):
 *   constant:     "value" (default 1)
 *   checkerboard: "tex1" (1), "tex2" (0), "dimension" 2 (3: warning, treated
 *                 as 2D), "aamode" (ignored: no antialiasing), mapping "uv"
 *                 with "uscale" "vscale" (1) "udelta" "vdelta" (0); other
 *                 mappings: warning, uv
 *   scale:        "tex1" (1) * "tex2" (1)
 *   mix:          lerp("amount" (float, 0.5), "tex1" (0), "tex2" (1))
 * Sub-textures are of the texture's own namespace (is_float); "amount" is
 * always a float texture. Any other class gives a warning at loc naming it
 * and a constant 0.5 so the render goes on (its parameters are then not
 * reported). Unused parameters of supported classes are reported with
 * params_report_unused(params, "Texture \"name\""). Returns SL_ERROR only when
 * the resolver failed (already reported); *out is then unspecified. */
sl_status textures_create(const char *name, const char *tex_class, bool is_float,
                          param_list *params, src_loc loc, const texture_resolver *res,
                          texture *out);

#endif
