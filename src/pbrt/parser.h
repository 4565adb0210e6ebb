/* parser: pbrt-v3 scene files to directive callbacks.
 *
 * The parser knows no scene types: for each directive it calls the matching
 * callback of a parser_target with the directive's location and arguments.
 * It checks the syntax (argument counts, parameter declarations and value
 * counts, brackets) and follows Include/Import. */
#ifndef SL_PARSER_H
#define SL_PARSER_H

#include "pbrt/params.h"

/* Every callback gets `user` and the location of the directive's keyword and
 * returns SL_OK to continue or SL_ERROR (after reporting the error itself) to
 * stop parsing. A NULL callback means the directive is accepted and ignored.
 * Strings passed are valid only during the call. */
typedef struct parser_target {
    void *user;
    sl_status (*identity)(void *user, src_loc loc);
    sl_status (*translate)(void *user, src_loc loc, const double v[3]);
    sl_status (*scale)(void *user, src_loc loc, const double v[3]);
    sl_status (*rotate)(void *user, src_loc loc, double angle_deg, const double axis[3]);
    /* eye, look-at point, up */
    sl_status (*look_at)(void *user, src_loc loc, const double v[9]);
    /* 16 numbers as written in the file (pbrt's column-major order). */
    sl_status (*concat_transform)(void *user, src_loc loc, const double m[16]);
    sl_status (*transform)(void *user, src_loc loc, const double m[16]);
    sl_status (*coordinate_system)(void *user, src_loc loc, const char *name);
    sl_status (*coord_sys_transform)(void *user, src_loc loc, const char *name);
    /* which: "StartTime", "EndTime" or "All" */
    sl_status (*active_transform)(void *user, src_loc loc, const char *which);
    sl_status (*transform_times)(void *user, src_loc loc, double start, double end);
    sl_status (*reverse_orientation)(void *user, src_loc loc);
    sl_status (*world_begin)(void *user, src_loc loc);
    sl_status (*world_end)(void *user, src_loc loc);
    sl_status (*attribute_begin)(void *user, src_loc loc);
    sl_status (*attribute_end)(void *user, src_loc loc);
    sl_status (*transform_begin)(void *user, src_loc loc);
    sl_status (*transform_end)(void *user, src_loc loc);
    sl_status (*object_begin)(void *user, src_loc loc, const char *name);
    sl_status (*object_end)(void *user, src_loc loc);
    sl_status (*object_instance)(void *user, src_loc loc, const char *name);
    /* Entity directives: the params list is owned by the parser and freed after the call
     * returns; a callee that keeps it must params_copy it. params->loc is the directive's. */
    sl_status (*camera)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*film)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*sampler)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*pixel_filter)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*integrator)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*accelerator)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*shape)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*material)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*light_source)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*area_light_source)(void *user, src_loc loc, const char *type, param_list *params);
    sl_status (*make_named_medium)(void *user, src_loc loc, const char *name, param_list *params);
    sl_status (*make_named_material)(void *user, src_loc loc, const char *name, param_list *params);
    sl_status (*named_material)(void *user, src_loc loc, const char *name);
    /* Texture "name" "type" "class" params (type: "float", "spectrum", "color", ...). */
    sl_status (*texture)(void *user, src_loc loc, const char *name, const char *type,
                         const char *tex_class, param_list *params);
    /* With a single string in the file, inside == outside == that string. */
    sl_status (*medium_interface)(void *user, src_loc loc, const char *inside, const char *outside);
} parser_target;

/* Parses the scene file at `path` (read fully into memory), calling target's
 * callbacks in file order. A NULL callback means the directive is accepted and
 * ignored. Parsing stops at the first error (a callback returning SL_ERROR, or
 * a syntax error reported as file:line:col). Include/Import paths are relative
 * to the directory of the including file; nesting deeper than 64 or a cycle is
 * an error. pbrt-v4 directives Option, ColorSpace and Attribute are parsed,
 * warned about and ignored. */
sl_status parser_parse_file(const char *path, const parser_target *target);

/* Same for text in memory (copied); `name` is used in locations; Include paths
 * are relative to the current directory. */
sl_status parser_parse_string(const char *name, const char *text, const parser_target *target);

#endif
