/* shadow_layers: the bookkeeping of METHOD.md, kept out of the integrator.
 *
 * Holds which objects are casters (possibly grouped), catchers and
 * no-self-shadow casters; the per-path state (altered, encountered,
 * assigned); the skip decisions; the Embree filters that pass casters in one
 * traversal; and the routing of a contribution to its film layer. */
#ifndef SL_SHADOW_LAYERS_H
#define SL_SHADOW_LAYERS_H

#include <stdint.h>

#include "trace/accel.h"
#include "trace/film.h"
#include "layers/layer_names.h"
#include "pbrt/params.h"
#include "base/rng.h"
#include "scene/scene.h"

#define SL_MAX_CASTERS 64

/* What the user asked for; strings are comma-separated lists as on the
 * command line ("Boxes=TallBox+ShortBox,Glass"). NULL: take the scene's. */
typedef struct shadow_options {
    const char *casters, *catchers, *noselfshadow;
    float skip_prob;       /* < 0: the scene's (default 0.5) */
    const char *skip_mode; /* "random", "both"; NULL: the scene's */
    int max_skips;         /* < 0: the scene's */
    int split_lights, split_direct, scattered, single_file; /* -1: the scene's */
    /* --reference invisible:NAME or blackbody:NAME */
    const char *reference;
    layer_names_scheme channel_names; /* --channel-names; 0: compositor */
} shadow_options;

typedef enum reference_kind {
    REFERENCE_NONE,
    REFERENCE_INVISIBLE,
    REFERENCE_BLACKBODY
} reference_kind;

typedef struct shadow_config {
    int ncasters;
    char *caster_names[SL_MAX_CASTERS];
    int *object_caster;   /* object id -> caster index, -1 */
    bool *object_catcher; /* object id -> catcher (all true when catchers is empty) */
    bool all_catchers;
    uint64_t noself; /* casters that do not separate their own shadow */
    float skip_prob;
    bool skip_both; /* follow both outcomes of a skip decision instead of choosing */
    int max_skips;
    bool split_lights, split_direct, scattered, single_file;
    layer_names_scheme channel_names;
    reference_kind reference;
    int reference_caster;
    int nlights;
    /* Film layers: shadow[c], light[c][i] (split lights), part[c][(i*2)+direct?0:1] */
    int *layer_shadow;
    int *layer_scattered;
    int *layer_split; /* [c][light][2] flattened; -1 where absent */
    const scene *s;
} shadow_config;

/* Reads the Integrator's shadow parameters and the overrides, resolves the
 * names against the scene's objects (an unknown name is an error listing the
 * objects that exist), and reports unused integrator parameters. */
sl_status shadow_config_init(shadow_config *c, const scene *s, const shadow_options *o);
void shadow_config_free(shadow_config *c);
/* Adds this configuration's layers to the film (after its main layer). */
sl_status shadow_config_add_layers(shadow_config *c, film *f);

static inline int shadow_caster_of_shape(const shadow_config *c, const scene *s, int shape_idx)
{
    int obj = s->shapes[shape_idx].object;
    return obj >= 0 ? c->object_caster[obj] : -1;
}

/* Per-path state. */
typedef struct shadow_path {
    bool altered;
    int assigned; /* the caster the path passes through, -1 */
    uint64_t encountered;
    uint64_t scattered; /* casters the altered path scattered on */
    int skips;
    bool skipped_here; /* the current segment passed the assigned caster first */
    bool resumed;      /* a skip branch waits to trace its first segment */
    bool absorbed;     /* blackbody reference: the path ended on the caster */
} shadow_path;

static inline void shadow_path_init(shadow_path *p)
{
    p->altered = false;
    p->assigned = -1;
    p->encountered = p->scattered = 0;
    p->skips = 0;
    p->skipped_here = false;
    p->resumed = false;
    p->absorbed = false;
}

/* A continuation ray is about to be traced: its segment passed the assigned
 * caster first only if it is a skip branch's first segment. */
static inline void shadow_path_segment(shadow_path *p)
{
    p->skipped_here = p->resumed;
    p->resumed = false;
}

/* A path vertex where the path scatters, on object `object` of shape `shape`:
 * alteration begins at the first catcher, and scattering on a caster after
 * that is remembered for the scattered layers. */
void shadow_path_vertex(const shadow_config *c, shadow_path *p, int shape_idx);

/* The surfaces the current continuation ray must pass: filter for
 * accel_intersect, or NULL when none. The filter data lives in *storage. */
typedef struct shadow_filter_data {
    const shadow_config *c;
    int pass;             /* caster to pass through */
    uint64_t encountered; /* shadow rays: casters that block */
    uint64_t crossed;     /* shadow rays: caster passed, out */
    bool two;             /* shadow rays: two casters crossed */
} shadow_filter_data;

const accel_filter *shadow_continuation_filter(const shadow_config *c, const shadow_path *p,
                                               accel_filter *storage, shadow_filter_data *data);

/* What the continuation ray's hit on a caster means for the path. */
typedef enum shadow_hit {
    SHADOW_HIT_SCATTER, /* the path goes on from the hit */
    SHADOW_HIT_SKIP,    /* trace the same ray again: the assigned caster's surfaces pass */
    SHADOW_HIT_BOTH     /* scatter here, and also follow a skip branch (shadow_path_branch) */
} shadow_hit;

/* After the continuation ray found its closest hit on `shape`: the skip
 * decision of METHOD.md. At random (skipmode "random"), SKIP or SCATTER
 * with *beta scaled by 1/p or 1/(1-p). With skipmode "both" and can_branch,
 * BOTH and no weight: both outcomes are estimated, the skip one by a copy of
 * the path made with shadow_path_branch. For the blackbody reference, marks
 * the path absorbed. */
shadow_hit shadow_path_hit(const shadow_config *c, shadow_path *p, int shape_idx, rng *skip_rng,
                           bool can_branch, vec3 *beta);

/* Turns a copy of a path that got SHADOW_HIT_BOTH on `shape_idx` into its
 * skip branch: it passes that caster, from the same ray on. */
void shadow_path_branch(const shadow_config *c, shadow_path *p, int shape_idx);

/* Tests a light connection. Returns the caster whose layer receives it
 * (SL_MAIN = -1 for the main layer, SL_NONE = -2 if occluded) and sets
 * *direct. */
#define SL_MAIN (-1)
#define SL_NONE (-2)
int shadow_connect(const shadow_config *c, const shadow_path *p, const accel *a, const ray *r,
                   bool *direct);

/* Adds L (from light index `light`, -1 if unknown) to the film sample: the
 * main layer (and the scattered layers of the casters the path scattered
 * on) when caster is SL_MAIN, else the caster's shadow layer and its splits. */
void shadow_route(const shadow_config *c, const shadow_path *p, film_sample *fs, int caster,
                  int light_idx, bool direct, vec3 L);

#endif
