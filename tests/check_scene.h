/* check_scene: a fake builder for the material and texture tests: a scene
 * whose textures and materials are hand-made arrays, and a texture resolver
 * that makes constants and finds named textures. Header-only; each test has
 * one such scene. The test points S.textures at TEX and S.materials at MAT. */
#ifndef SL_CHECK_SCENE_H
#define SL_CHECK_SCENE_H

#include <string.h>

#include "pbrt/params.h"
#include "scene/scene.h"

#ifndef FAKE_MAX
#define FAKE_MAX 512
#endif

static scene S;
static texture TEX[FAKE_MAX];
static const char *TEXNAME[FAKE_MAX];
static bool TEXFLOAT[FAKE_MAX];
static material MAT[FAKE_MAX];

static inline int add_tex(texture t, const char *name, bool is_float)
{
    if (S.ntextures >= FAKE_MAX)
        return -1;
    TEX[S.ntextures] = t;
    TEXNAME[S.ntextures] = name;
    TEXFLOAT[S.ntextures] = is_float;
    return S.ntextures++;
}

static inline int add_const(vec3 v, const char *name, bool is_float)
{
    texture t = {.kind = TEX_CONSTANT,
                 .value = v,
                 .tex1 = -1,
                 .tex2 = -1,
                 .amount = -1,
                 .su = 1.0f,
                 .sv = 1.0f};
    return add_tex(t, name, is_float);
}

/* The texture_resolver callback the builder would give. */
static inline int fake_input(void *user, param_list *params, const char *name, vec3 def,
                             bool is_float)
{
    const char *tn = params_get_texture(params, name);
    if (tn) {
        for (int i = S.ntextures - 1; i >= 0; i--)
            if (TEXNAME[i] && strcmp(TEXNAME[i], tn) == 0 && TEXFLOAT[i] == is_float)
                return i;
        error_at(params_find(params, name)->loc, "no texture named \"%s\"", tn);
        return -1;
    }
    vec3 v =
        is_float ? v3s(params_get_float(params, name, def.x)) : params_get_rgb(params, name, def);
    return add_const(v, NULL, is_float);
}

#endif
