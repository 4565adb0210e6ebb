#include "pbrt/params.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const type_names[] = {
    [PARAM_INTEGER] = "integer",
    [PARAM_FLOAT] = "float",
    [PARAM_POINT2] = "point2",
    [PARAM_VECTOR2] = "vector2",
    [PARAM_POINT3] = "point3",
    [PARAM_VECTOR3] = "vector3",
    [PARAM_NORMAL] = "normal",
    [PARAM_RGB] = "rgb",
    [PARAM_XYZ] = "xyz",
    [PARAM_SPECTRUM] = "spectrum",
    [PARAM_BLACKBODY] = "blackbody",
    [PARAM_BOOL] = "bool",
    [PARAM_STRING] = "string",
    [PARAM_TEXTURE] = "texture",
};

const char *params_type_name(param_type t)
{
    if ((unsigned)t < sizeof type_names / sizeof type_names[0])
        return type_names[t];
    return "unknown";
}

bool params_type_from_name(const char *word, size_t len, param_type *out)
{
    static const struct {
        const char *word;
        param_type type;
    } table[] = {
        {"integer", PARAM_INTEGER}, {"float", PARAM_FLOAT},       {"point2", PARAM_POINT2},
        {"vector2", PARAM_VECTOR2}, {"point3", PARAM_POINT3},     {"point", PARAM_POINT3},
        {"vector3", PARAM_VECTOR3}, {"vector", PARAM_VECTOR3},    {"normal3", PARAM_NORMAL},
        {"normal", PARAM_NORMAL},   {"rgb", PARAM_RGB},           {"color", PARAM_RGB},
        {"xyz", PARAM_XYZ},         {"spectrum", PARAM_SPECTRUM}, {"blackbody", PARAM_BLACKBODY},
        {"bool", PARAM_BOOL},       {"string", PARAM_STRING},     {"texture", PARAM_TEXTURE},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (strlen(table[i].word) == len && memcmp(table[i].word, word, len) == 0) {
            *out = table[i].type;
            return true;
        }
    return false;
}

void params_init(param_list *l)
{
    memset(l, 0, sizeof *l);
}

void params_free_param(param *p)
{
    free(p->name);
    free(p->nums);
    if (p->strs) {
        for (size_t i = 0; i < p->count; i++)
            free(p->strs[i]);
        free(p->strs);
    }
    p->name = NULL;
    p->nums = NULL;
    p->strs = NULL;
    p->count = 0;
}

void params_free(param_list *l)
{
    for (size_t i = 0; i < l->count; i++)
        params_free_param(&l->items[i]);
    free(l->items);
    l->items = NULL;
    l->count = l->cap = 0;
}

static sl_status copy_param(const param *s, param *d)
{
    *d = *s;
    d->name = strdup(s->name);
    d->nums = NULL;
    d->strs = NULL;
    if (!d->name)
        return SL_ERROR;
    if (s->nums) {
        d->nums = malloc((s->count ? s->count : 1) * sizeof *d->nums);
        if (!d->nums)
            return SL_ERROR;
        memcpy(d->nums, s->nums, s->count * sizeof *d->nums);
    }
    if (s->strs) {
        d->strs = calloc(s->count ? s->count : 1, sizeof *d->strs);
        if (!d->strs)
            return SL_ERROR;
        for (size_t i = 0; i < s->count; i++)
            if (!(d->strs[i] = strdup(s->strs[i])))
                return SL_ERROR;
    }
    return SL_OK;
}

sl_status params_copy(const param_list *src, param_list *dst)
{
    params_init(dst);
    dst->loc = src->loc;
    if (src->count == 0)
        return SL_OK;
    dst->items = calloc(src->count, sizeof *dst->items);
    if (!dst->items)
        return error_msg("out of memory copying parameters");
    dst->cap = src->count;
    for (size_t i = 0; i < src->count; i++) {
        dst->count = i + 1;
        if (copy_param(&src->items[i], &dst->items[i]) != SL_OK) {
            params_free(dst);
            dst->loc = src->loc;
            return error_msg("out of memory copying parameters");
        }
    }
    return SL_OK;
}

/* Lookup without marking used. */
static param *find(const param_list *l, const char *name)
{
    for (size_t i = 0; i < l->count; i++)
        if (strcmp(l->items[i].name, name) == 0)
            return &l->items[i];
    return NULL;
}

sl_status params_add(param_list *l, param *p)
{
    param *old = find(l, p->name);
    if (old) {
        error_warn_at(p->loc, "parameter \"%s\" given twice; the later value is used", p->name);
        params_free_param(old);
        *old = *p;
        return SL_OK;
    }
    if (l->count == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 8;
        param *grown = realloc(l->items, cap * sizeof *grown);
        if (!grown) {
            params_free_param(p);
            return error_at(p->loc, "out of memory");
        }
        l->items = grown;
        l->cap = cap;
    }
    l->items[l->count++] = *p;
    return SL_OK;
}

param *params_find(param_list *l, const char *name)
{
    param *p = find(l, name);
    if (p)
        p->used = true;
    return p;
}

/* The parameter for a typed lookup, or NULL (absent, or a texture left for
 * params_get_texture). Marks it used otherwise. */
static param *lookup(param_list *l, const char *name)
{
    param *p = find(l, name);
    if (!p || p->type == PARAM_TEXTURE)
        return NULL;
    p->used = true;
    return p;
}

static void mismatch(const param *p, const char *wanted)
{
    error_warn_at(p->loc, "parameter \"%s\" is %s %s, expected %s; using the default", p->name,
                  p->type == PARAM_INTEGER ? "an" : "a", params_type_name(p->type), wanted);
}

float params_get_float(param_list *l, const char *name, float def)
{
    param *p = lookup(l, name);
    if (!p)
        return def;
    if ((p->type == PARAM_FLOAT || p->type == PARAM_INTEGER) && p->count > 0)
        return (float)p->nums[0];
    mismatch(p, "a float");
    return def;
}

int params_get_int(param_list *l, const char *name, int def)
{
    param *p = lookup(l, name);
    if (!p)
        return def;
    if ((p->type == PARAM_INTEGER || p->type == PARAM_FLOAT) && p->count > 0) {
        double v = p->nums[0];
        if (v == floor(v) && fabs(v) <= 2147483647.0)
            return (int)v;
    }
    mismatch(p, "an integer");
    return def;
}

bool params_get_bool(param_list *l, const char *name, bool def)
{
    param *p = lookup(l, name);
    if (!p)
        return def;
    if (p->type == PARAM_BOOL && p->count > 0)
        return p->nums[0] != 0.0;
    mismatch(p, "a bool");
    return def;
}

const char *params_get_string(param_list *l, const char *name, const char *def)
{
    param *p = lookup(l, name);
    if (!p)
        return def;
    if (p->type == PARAM_STRING && p->count > 0)
        return p->strs[0];
    mismatch(p, "a string");
    return def;
}

vec3 params_get_point3(param_list *l, const char *name, vec3 def)
{
    param *p = lookup(l, name);
    if (!p)
        return def;
    if ((p->type == PARAM_POINT3 || p->type == PARAM_VECTOR3 || p->type == PARAM_NORMAL) &&
        p->count >= 3 && p->nums)
        return v3((float)p->nums[0], (float)p->nums[1], (float)p->nums[2]);
    mismatch(p, "a point3");
    return def;
}

const char *params_get_texture(param_list *l, const char *name)
{
    param *p = find(l, name);
    if (!p || p->type != PARAM_TEXTURE || p->count == 0)
        return NULL;
    p->used = true;
    return p->strs[0];
}

void params_report_unused(const param_list *l, const char *what)
{
    for (size_t i = 0; i < l->count; i++) {
        const param *p = &l->items[i];
        if (!p->used)
            error_warn_at(p->loc, "unused parameter \"%s %s\" in %s", params_type_name(p->type),
                          p->name, what);
    }
}

/* ---- Colour conversions ------------------------------------------------ */

/* One lobe of the Wyman, Sloan & Shirley (JCGT 2013) piecewise Gaussian fit,
 * with different widths left and right of the mean. */
static double lobe(double lambda, double mu, double sigma_lo, double sigma_hi)
{
    double t = (lambda - mu) / (lambda < mu ? sigma_lo : sigma_hi);
    return exp(-0.5 * t * t);
}

/* CIE 1931 2-degree matching functions, multi-lobe fit (their equation 2). */
static void cie_xyz(double lambda, double out[3])
{
    out[0] = 1.056 * lobe(lambda, 599.8, 37.9, 31.0) + 0.362 * lobe(lambda, 442.0, 16.0, 26.7) -
             0.065 * lobe(lambda, 501.1, 20.4, 26.2);
    out[1] = 0.821 * lobe(lambda, 568.8, 46.9, 40.5) + 0.286 * lobe(lambda, 530.9, 16.3, 31.1);
    out[2] = 1.217 * lobe(lambda, 437.0, 11.8, 36.0) + 0.681 * lobe(lambda, 459.0, 26.0, 13.8);
}

/* Integration range and step (nm); the fit is negligible outside. */
#define LAMBDA_MIN 360.0
#define LAMBDA_MAX 830.0
#define LAMBDA_STEP 1.0

/* Integrates f(lambda) against the matching functions, normalised so that the
 * constant spectrum 1 has Y = 1 (as pbrt-v3 divides by CIE_Y_integral). */
static void integrate_xyz(double (*f)(double lambda, const void *ctx), const void *ctx,
                          double xyz[3])
{
    double sum[3] = {0, 0, 0}, ysum = 0;
    for (double lambda = LAMBDA_MIN; lambda <= LAMBDA_MAX; lambda += LAMBDA_STEP) {
        double cmf[3];
        cie_xyz(lambda, cmf);
        double v = f(lambda, ctx);
        for (int i = 0; i < 3; i++)
            sum[i] += cmf[i] * v;
        ysum += cmf[1];
    }
    for (int i = 0; i < 3; i++)
        xyz[i] = sum[i] / ysum;
}

vec3 params_xyz_to_rgb(const double xyz[3])
{
    /* XYZ to linear sRGB (D65), IEC 61966-2-1. */
    double r = 3.2404542 * xyz[0] - 1.5371385 * xyz[1] - 0.4985314 * xyz[2];
    double g = -0.9692660 * xyz[0] + 1.8760108 * xyz[1] + 0.0415560 * xyz[2];
    double b = 0.0556434 * xyz[0] - 0.2040259 * xyz[1] + 1.0572252 * xyz[2];
    return v3((float)r, (float)g, (float)b);
}

static vec3 clamp_black(vec3 c)
{
    return v3(fmaxf(c.x, 0.0f), fmaxf(c.y, 0.0f), fmaxf(c.z, 0.0f));
}

static double planck(double lambda_nm, const void *ctx)
{
    const double c = 299792458.0, h = 6.62606957e-34, kb = 1.3806488e-23;
    double T = *(const double *)ctx;
    double l = lambda_nm * 1e-9;
    return (2.0 * h * c * c) / (pow(l, 5.0) * (exp((h * c) / (l * kb * T)) - 1.0));
}

vec3 params_blackbody_rgb(double kelvin)
{
    if (!(kelvin > 0.0) || !isfinite(kelvin))
        return v3s(0.0f);
    double xyz[3];
    integrate_xyz(planck, &kelvin, xyz);
    vec3 c = clamp_black(params_xyz_to_rgb(xyz));
    /* The absolute scale of Planck's law is meaningless here (its units vary
     * by orders of magnitude with T); like pbrt-v3's BlackbodyNormalized,
     * which scales the spectrum to peak 1, we normalise, but in RGB: the
     * largest component becomes 1 so that "scale" sets the brightness. */
    float m = v3_max_comp(c);
    return m > 0.0f ? v3_scale(c, 1.0f / m) : c;
}

typedef struct pwl {
    const double *pairs; /* sorted by lambda */
    size_t n;
} pwl;

static double pwl_eval(double lambda, const void *ctx)
{
    const pwl *s = ctx;
    const double *p = s->pairs;
    if (lambda <= p[0])
        return p[1];
    if (lambda >= p[2 * (s->n - 1)])
        return p[2 * (s->n - 1) + 1];
    /* Binary search for the segment; called for every 1 nm step. */
    size_t lo = 0, hi = s->n - 1;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (p[2 * mid] <= lambda)
            lo = mid;
        else
            hi = mid;
    }
    double l0 = p[2 * lo], l1 = p[2 * hi];
    double t = l1 > l0 ? (lambda - l0) / (l1 - l0) : 0.0;
    return p[2 * lo + 1] * (1.0 - t) + p[2 * hi + 1] * t;
}

static int cmp_pair(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

vec3 params_spectrum_rgb(const double *pairs, size_t n)
{
    if (n == 0)
        return v3s(0.0f);
    double *sorted = malloc(2 * n * sizeof *sorted);
    if (!sorted)
        return v3s(0.0f);
    memcpy(sorted, pairs, 2 * n * sizeof *sorted);
    qsort(sorted, n, 2 * sizeof *sorted, cmp_pair);
    pwl s = {sorted, n};
    double xyz[3];
    integrate_xyz(pwl_eval, &s, xyz);
    free(sorted);
    return clamp_black(params_xyz_to_rgb(xyz));
}

vec3 params_get_rgb(param_list *l, const char *name, vec3 def)
{
    param *p = lookup(l, name);
    if (!p)
        return def;
    const double *v = p->nums;
    switch (p->type) {
    case PARAM_RGB:
        if (p->count >= 3)
            return v3((float)v[0], (float)v[1], (float)v[2]);
        break;
    case PARAM_XYZ:
        if (p->count >= 3)
            return params_xyz_to_rgb(v);
        break;
    case PARAM_BLACKBODY:
        if (p->count == 1)
            return params_blackbody_rgb(v[0]);
        if (p->count >= 2)
            return v3_scale(params_blackbody_rgb(v[0]), (float)v[1]);
        break;
    case PARAM_SPECTRUM:
        if (p->strs) {
            error_warn_at(p->loc,
                          "spectrum \"%s\" for parameter \"%s\": spectrum files and named "
                          "spectra are not supported; using the default",
                          p->count ? p->strs[0] : "", p->name);
            return def;
        }
        if (v && p->count >= 2)
            return params_spectrum_rgb(v, p->count / 2);
        break;
    case PARAM_FLOAT:
        if (p->count == 1)
            return v3s((float)v[0]);
        break;
    default:
        break;
    }
    mismatch(p, "a colour");
    return def;
}
