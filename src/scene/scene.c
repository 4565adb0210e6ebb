#include "scene/scene.h"

#include <stdlib.h>
#include <string.h>

#include "io/image_cache.h"

void scene_light_free(light *l)
{
    distrib1d_free(&l->tris);
    free(l->tri_n);
    l->tri_n = NULL;
    free(l->tri_pack);
    l->tri_pack = NULL;
    distrib2d_free(&l->map_distrib);
    free(l->map);
    l->map = NULL;
    l->map_w = l->map_h = 0;
}

void scene_shadow_desc_free(shadow_desc *d)
{
    free(d->casters);
    free(d->catchers);
    free(d->noselfshadow);
    d->casters = d->catchers = d->noselfshadow = NULL;
}

void scene_free(scene *s)
{
    for (int i = 0; i < s->nshapes; i++) {
        free(s->shapes[i].P);
        free(s->shapes[i].N);
        free(s->shapes[i].uv);
        free(s->shapes[i].indices);
        free(s->shapes[i].tri_frame);
    }
    for (int i = 0; i < s->ntextures; i++)
        if (s->textures[i].kind == TEX_IMAGEMAP)
            image_cache_release(s->textures[i].mip);
    for (int i = 0; i < s->nlights; i++)
        scene_light_free(&s->lights[i]);
    for (int i = 0; i < s->nprototypes; i++)
        free(s->prototypes[i].shapes);
    for (int i = 0; i < s->nobjects; i++)
        free(s->objects[i]);
    for (int i = 0; i < s->nmedia; i++)
        free(s->media[i].density);
    free(s->media);
    if (s->nlights > 0)
        distrib1d_free(&s->light_select);
    scene_shadow_desc_free(&s->shadow);
    free(s->textures);
    free(s->materials);
    free(s->shapes);
    free(s->prototypes);
    free(s->instances);
    free(s->lights);
    free(s->objects);
    memset(s, 0, sizeof *s);
}

int scene_find_object(const scene *s, const char *name)
{
    for (int i = 0; i < s->nobjects; i++)
        if (strcmp(s->objects[i], name) == 0)
            return i;
    return -1;
}
