#include "shapes.h"

#include <stdlib.h>
#include <string.h>

/* The control mesh of a subdivision surface, as triangles. */
static sl_status control_mesh(param_list *params, src_loc loc, ply_mesh *out)
{
    param *P = params_find(params, "P");
    param *idx = params_find(params, "indices");
    if (!P || !P->nums || P->count < 9 || P->count % 3)
        return error_at(loc, "loopsubdiv needs \"point P\" with at least 3 points");
    if (!idx || !idx->nums || idx->count % 3)
        return error_at(loc, "loopsubdiv needs \"integer indices\", 3 per triangle");
    size_t nv = P->count / 3, nt = idx->count / 3;
    memset(out, 0, sizeof *out);
    out->P = malloc(nv * 3 * sizeof(float));
    out->indices = malloc((nt ? nt : 1) * 3 * sizeof(uint32_t));
    if (!out->P || !out->indices) {
        ply_mesh_free(out);
        return error_msg("out of memory");
    }
    for (size_t i = 0; i < nv * 3; i++)
        out->P[i] = (float)P->nums[i];
    for (size_t i = 0; i < nt * 3; i++) {
        double v = idx->nums[i];
        if (!(v >= 0 && v < (double)nv)) {
            ply_mesh_free(out);
            return error_at(idx->loc, "index %zu is %.0f, outside the %zu vertices", i, v, nv);
        }
        out->indices[i] = (uint32_t)v;
    }
    out->nverts = nv;
    out->ntris = nt;
    return SL_OK;
}

sl_status shapes_create_mesh(const char *type, param_list *params, src_loc loc, ply_mesh *out,
                             bool *supported)
{
    *supported = true;
    if (strcmp(type, "loopsubdiv") == 0) {
        error_warn_at(loc, "loopsubdiv is not supported yet; rendering its control mesh");
        params_find(params, "levels");
        params_find(params, "nlevels");
        return control_mesh(params, loc, out);
    }
    *supported = false;
    return SL_OK;
}
