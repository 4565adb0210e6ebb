/* check_params: parameter lists built by hand, as the parser would build
 * them. Parameter i of a list is at CHECK_PARAMS_FILE:(100 + i):1, so tests
 * can check the locations warnings name. Header-only. */
#ifndef SL_CHECK_PARAMS_H
#define SL_CHECK_PARAMS_H

#include <stdlib.h>
#include <string.h>

#include "pbrt/params.h"

#ifndef CHECK_PARAMS_FILE
#define CHECK_PARAMS_FILE "test.pbrt"
#endif

static inline src_loc test_loc(int line)
{
    return (src_loc){error_intern(CHECK_PARAMS_FILE), line, 1};
}

static inline void add_nums(param_list *l, param_type type, const char *name, const double *v,
                            size_t n)
{
    param p = {0};
    p.type = type;
    p.name = strdup(name);
    p.loc = test_loc(100 + (int)l->count);
    p.count = n;
    p.nums = malloc((n ? n : 1) * sizeof *p.nums);
    memcpy(p.nums, v, n * sizeof *p.nums);
    params_add(l, &p);
}

/* NUMS(l, PARAM_INTEGER, "indices", 0, 1, 2): a numeric parameter from a literal list. */
#define NUMS(l, type, name, ...)                                                                   \
    do {                                                                                           \
        static const double vals_[] = {__VA_ARGS__};                                               \
        add_nums(l, type, name, vals_, sizeof vals_ / sizeof vals_[0]);                            \
    } while (0)

static inline void add_float(param_list *l, const char *name, double v)
{
    add_nums(l, PARAM_FLOAT, name, &v, 1);
}

static inline void add_int(param_list *l, const char *name, double v)
{
    add_nums(l, PARAM_INTEGER, name, &v, 1);
}

static inline void add_bool(param_list *l, const char *name, bool v)
{
    double d = v ? 1.0 : 0.0;
    add_nums(l, PARAM_BOOL, name, &d, 1);
}

static inline void add_rgb(param_list *l, const char *name, double r, double g, double b)
{
    double v[3] = {r, g, b};
    add_nums(l, PARAM_RGB, name, v, 3);
}

/* A string-valued parameter: PARAM_STRING or PARAM_TEXTURE. */
static inline void add_str(param_list *l, param_type type, const char *name, const char *value)
{
    param p = {0};
    p.type = type;
    p.name = strdup(name);
    p.loc = test_loc(100 + (int)l->count);
    p.count = 1;
    p.strs = malloc(sizeof *p.strs);
    p.strs[0] = strdup(value);
    params_add(l, &p);
}

static inline void add_texture(param_list *l, const char *name, const char *value)
{
    add_str(l, PARAM_TEXTURE, name, value);
}

#endif
