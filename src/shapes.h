/* shapes: pbrt-v3 shapes that are rendered as triangle meshes, built from
 * their parameters in object space. Spheres and disks are exact (accel);
 * trianglemesh and plymesh are read by the builder. */
#ifndef SL_SHAPES_H
#define SL_SHAPES_H

#include "params.h"
#include "ply.h"

/* Builds the mesh of shape `type` from params into *out (object space; the
 * caller frees it with ply_mesh_free). *supported is false, with nothing
 * built, for types this module does not know. Errors are reported at loc. */
sl_status shapes_create_mesh(const char *type, param_list *params, src_loc loc, ply_mesh *out,
                             bool *supported);

#endif
