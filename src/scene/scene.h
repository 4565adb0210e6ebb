/* scene: the immutable scene the renderer reads, as plain records.
 *
 * The builder fills it from a pbrt-v3 file; after scene_finish nothing in it
 * changes, so every rendering thread reads it without locks. Records refer to
 * each other by index (-1 = none). */
#ifndef SL_SCENE_H
#define SL_SCENE_H

#include <stddef.h>
#include <stdint.h>

#include "base/error.h"
#include "base/sampler.h"
#include "base/sampling.h"
#include "base/transform.h"
#include "base/vecmath.h"

/* ---- textures: every material input is a texture (constants included) ---- */

typedef enum texture_kind {
    TEX_CONSTANT,
    TEX_CHECKERBOARD, /* 2D: tex1 where (floor(s)+floor(t)) is even, else tex2 */
    TEX_SCALE,        /* tex1 * tex2 */
    TEX_MIX,          /* lerp(amount, tex1, tex2) */
    TEX_IMAGEMAP,     /* mip (filtered), times scale, optionally inverted */
    TEX_BILERP,       /* bilinear in (s, t) between v00 v01 v10 v11 */
    TEX_UV,           /* (s - floor(s), t - floor(t), 0) */
    TEX_DOTS,         /* tex1 inside the dots, tex2 outside */
    TEX_FBM,          /* 3D: fractional Brownian motion of Perlin noise */
    TEX_WRINKLED,     /* 3D: turbulence (sum of |noise|) */
    TEX_WINDY,        /* 3D: |fbm(0.1 p)| * fbm(p) */
    TEX_MARBLE,       /* 3D: sin(p.y + variation * fbm) through a colour spline */
} texture_kind;

typedef struct texture {
    texture_kind kind;
    src_loc loc;
    vec3 value;             /* TEX_CONSTANT; float textures keep the value in all three */
    int tex1, tex2, amount; /* sub-textures */
    /* 2D mapping to (s, t) of checkerboard, imagemap, bilerp, uv, dots. */
    enum texture_mapping {
        TEXMAP_UV,          /* s = su * u + du, t = sv * v + dv */
        TEXMAP_SPHERICAL,   /* angles of the point in texture space (xf inverse) */
        TEXMAP_CYLINDRICAL, /* angle about z and z of the unit direction in texture space */
        TEXMAP_PLANAR,      /* s = du + p.v1, t = dv + p.v2 (world p, as pbrt-v3) */
    } mapping;
    float su, sv, du, dv;
    vec3 v1, v2;                 /* planar axes */
    transform xf;                /* the CTM at the Texture directive (texture space to world) */
    vec3 v00, v01, v10, v11;     /* bilerp corners */
    int octaves;                 /* fbm, wrinkled, marble */
    float omega;                 /* "roughness" */
    float scale;                 /* imagemap value scale; marble point scale */
    float variation;             /* marble */
    const struct image_mip *mip; /* imagemap: shared through the image cache */
    bool invert;                 /* imagemap: max(0, 1 - value) */
    enum texture_filter { TEXFILTER_TRILINEAR, TEXFILTER_BILINEAR, TEXFILTER_POINT } filter;
    unsigned cost; /* work of one lookup (textures_cost); 0 where never computed */
} texture;

/* Where a texture is looked up. */
typedef struct texture_ctx {
    vec2 uv;
    vec3 p;          /* world-space point */
    vec3 dpdu, dpdv; /* surface tangents (texture footprints) */
    float footprint; /* world-space width of the pixel's ray cone at p */
} texture_ctx;

/* ---- materials ---- */

typedef enum material_kind {
    MAT_NONE, /* no surface: rays pass through (area-light holders, media boundaries) */
    MAT_MATTE,
    MAT_PLASTIC,
    MAT_GLASS,
    MAT_MIRROR,
    MAT_METAL,
    MAT_UBER,
    MAT_SUBSTRATE,
    MAT_TRANSLUCENT,
    MAT_DISNEY,
    MAT_MIX,
    MAT_KDSUBSURFACE, /* approximated: Kd is the diffuse reflectance */
    MAT_SUBSURFACE,   /* approximated: reflectance from sigma_a, sigma_s, g */
} material_kind;

typedef struct material {
    material_kind kind;
    src_loc loc;
    /* Texture indices of the inputs the kind uses (-1 where unused). Disney's
     * "color" is Kd; translucent's reflect/transmit are Kr/Kt. */
    int Kd, Ks, Kr, Kt, sigma, roughness, uroughness, vroughness, eta, k;
    bool remap_roughness;
    int bump;    /* float displacement texture ("bumpmap"), -1: none */
    int opacity; /* uber */
    /* disney */
    int metallic, speculartint, anisotropic, sheen, sheentint, clearcoat, clearcoatgloss, spectrans,
        flatness, difftrans;
    bool thin;
    /* mix: material indices (lower than this one's), "amount" texture */
    int mix1, mix2, amount;
    unsigned mix_cost; /* MAT_MIX: materials visited per shading point (builder); 0 unknown */
    /* subsurface: sigma_a, sigma_s textures; g; index (a float, as pbrt-v3) */
    int sigma_a, sigma_s;
    float g, sss_eta, sss_norm; /* sss_norm: bsdf_fresnel_diffuse_norm(sss_eta) */
} material;

/* ---- shapes ---- */

typedef enum shape_kind { SHAPE_MESH, SHAPE_SPHERE, SHAPE_DISK } shape_kind;

typedef struct shape {
    shape_kind kind;
    src_loc loc;
    int material;
    int object;       /* object id (see scene.objects), -1 if unnamed */
    int light;        /* area light emitted by this shape, -1 if none */
    bool flip;        /* ReverseOrientation xor a handedness-swapping transform */
    int prototype;    /* -1: in the world; else the ObjectBegin prototype it belongs to */
    int alpha;        /* float texture: surfaces where it is 0 do not exist (cut-outs); -1 none */
    int shadow_alpha; /* the same for shadow rays; -1 none */
    /* SHAPE_MESH: positions and normals in world space (prototype space for prototypes). */
    size_t nverts, ntris;
    float *P, *N, *uv; /* N and uv may be NULL */
    uint32_t *indices;
    /* Per triangle, 9 floats: the unit face normal of its winding, dp/du and dp/dv, exactly
     * as surface.c would compute them per hit (surface_prepare_mesh); NULL: per hit. */
    float *tri_frame;
    /* Its material reads neither uv nor dp/dv (materials_reads_uv false), set at load: shading
     * hits skip them. False (computed) in scenes not made by the builder. */
    bool uv_unread;
    /* SHAPE_SPHERE, SHAPE_DISK: object-to-world (prototype) transform */
    transform xf;
    float radius, inner_radius, height;
    float zmin, zmax, phimax; /* sphere: z range; sphere and disk: sweep in radians */
    float area;               /* world-space surface area (top-level shapes) */
    /* MediumInterface at the Shape directive: media inside and outside (-1 vacuum). Only a
     * shape whose two differ changes the medium of a ray that crosses it (pbrt-v3). */
    int medium_inside, medium_outside;
} shape;

typedef struct prototype {
    const char *name;
    int object; /* object id given by the ObjectBegin name */
    int *shapes;
    int nshapes;
} prototype;

typedef struct instance {
    int prototype;
    transform xf; /* instance-to-world */
    src_loc loc;
} instance;

/* ---- lights ---- */

typedef enum light_kind {
    LIGHT_POINT,
    LIGHT_SPOT,
    LIGHT_DISTANT,
    LIGHT_INFINITE,
    LIGHT_AREA,
} light_kind;

typedef struct light {
    light_kind kind;
    src_loc loc;
    vec3 L;   /* intensity (point, spot), radiance (distant, infinite, area); scale applied.
                 With a map: times the map's mean (the map is stored divided by it), so
                 that L is the mean emission that the light's power needs */
    vec3 pos; /* point, spot */
    vec3 dir; /* spot axis; distant: direction the light travels */
    float cos_total, cos_falloff; /* spot; projection: the cone around the frustum (power) */
    int shape;                    /* area */
    bool twosided;                /* area */
    distrib1d tris;               /* area meshes: triangles by area */
    vec3 *tri_n;     /* area meshes: each triangle's outside normal; x NaN where it varies */
    float *tri_pack; /* area meshes up to LIGHTS_PACK_MAX triangles: per triangle its three
                        vertices and tri_n (12 floats), so that sampling skips the index
                        buffer; NULL: not packed */
    float power;     /* for light selection */
    int index;       /* declaration order, without gaps: the Light<i> of split layers */
    /* pbrt-v3 lights with a light space (spot, infinite, and the point lights
     * "goniometric" (kind LIGHT_POINT) and "projection" (kind LIGHT_SPOT)). */
    bool goniometric, projection;
    transform xf; /* light space to world */
    float *map;   /* "mapname": linear RGB, map_w * map_h * 3, row 0 at the top; NULL:
                     none (constant 1) */
    int map_w, map_h;
    distrib2d map_distrib;    /* infinite with a map: texel cells by luminance * sin(theta) */
    float screen_x, screen_y; /* projection: screen window half-extents at tan(fov/2) = 1 */
    float tan_half_fov;       /* projection */
} light;

/* ---- participating media (pbrt-v3's MakeNamedMedium) ---- */

typedef enum medium_kind {
    MEDIUM_HOMOGENEOUS,
    MEDIUM_GRID, /* pbrt-v3 "heterogeneous": sigma_a, sigma_s times a density grid */
} medium_kind;

typedef struct medium {
    medium_kind kind;
    src_loc loc;
    const char *name;      /* interned */
    int object;            /* object id of the medium's name (casters, catchers) */
    vec3 sigma_a, sigma_s; /* per unit length, "scale" applied; grids: at density 1 */
    float g;               /* Henyey-Greenstein asymmetry, in (-1, 1) */
    /* MEDIUM_GRID: nx*ny*nz densities, x fastest (pbrt-v3's order), trilinear between
     * sample centres, 0 outside the box; world_to_grid maps world points to [0,1]^3
     * (the CTM at MakeNamedMedium, then p0..p1). */
    int nx, ny, nz;
    float *density;
    float max_density;
    transform world_to_grid;
    transform grid_to_world;
} medium;

/* ---- camera, film, sampler, filter, integrator ---- */

typedef enum filter_kind { FILTER_BOX, FILTER_TRIANGLE, FILTER_GAUSSIAN } filter_kind;

typedef struct camera_desc {
    transform camera_to_world;
    float fov; /* degrees, on the shorter image axis */
    float lens_radius, focal_distance;
    float screen[4]; /* xmin xmax ymin ymax */
    bool screen_given;
    float frame_aspect; /* 0 if not given */
} camera_desc;

typedef struct film_desc {
    int xres, yres;
    float crop[4]; /* xmin xmax ymin ymax in [0,1] */
    const char *filename;
} film_desc;

typedef struct filter_desc {
    filter_kind kind;
    float xwidth, ywidth; /* radii */
    float alpha;          /* gaussian */
} filter_desc;

typedef enum integrator_kind {
    INTEGRATOR_PATH,
    INTEGRATOR_DIRECT,
    INTEGRATOR_SHADOW,
    INTEGRATOR_VOLPATH /* the path tracer; media are honoured by every integrator */
} integrator_kind;

typedef struct integrator_desc {
    integrator_kind kind;
    src_loc loc;
    int maxdepth;
    float rrthreshold;
    bool bidirectional; /* Integrator "bdpt": bidirectional path tracing */
    /* "lightsamplestrategy" "power" or "uniform": lights chosen by power, not by the
     * shading point (pbrt-v3's default "spatial") */
    bool light_power;
} integrator_desc;

/* Defaults of the `Integrator "shadow"` parameters (METHOD.md). */
#define SHADOW_DEFAULT_SKIP_PROB 0.5f
#define SHADOW_DEFAULT_SINGLE_FILE true

/* The `Integrator "shadow"` parameters as the scene gives them, read by the
 * builder at load time (so a misspelt one is reported even when no layers
 * are rendered); layers/shadow_layers resolves the names against the objects
 * and applies the command line's overrides. */
typedef struct shadow_desc {
    bool given;  /* the scene's integrator is "shadow" */
    src_loc loc; /* the Integrator directive */
    /* Comma-joined lists as on the command line ("Boxes=TallBox+ShortBox,Glass"):
     * the strings of the parameter joined; NULL when absent (owned). */
    char *casters, *catchers, *noselfshadow;
    float skip_prob; /* in [0, 1] */
    bool skip_both;  /* skipmode "both" (else "random") */
    int max_skips;   /* default: the integrator's maxdepth */
    bool split_lights, split_direct, single_file;
    /* Integrator "bdpt" "lightskipprob": light sub-paths' skip probability
     * (layers/path_layer); 0: none, METHOD.md's rule */
    float light_skip_prob;
} shadow_desc;

/* The description of a scene without shadow parameters. */
static inline shadow_desc shadow_desc_default(int maxdepth)
{
    return (shadow_desc){.skip_prob = SHADOW_DEFAULT_SKIP_PROB,
                         .max_skips = maxdepth,
                         .single_file = SHADOW_DEFAULT_SINGLE_FILE};
}

/* ---- the scene ---- */

typedef struct scene {
    const char *path;

    texture *textures;
    int ntextures;
    material *materials;
    int nmaterials;
    shape *shapes;
    int nshapes;
    prototype *prototypes;
    int nprototypes;
    instance *instances;
    int ninstances;
    light *lights;
    int nlights;
    distrib1d light_select; /* lights by power */
    int infinite_light;     /* the (first) infinite light, -1 if none */

    medium *media;
    int nmedia;
    int camera_medium; /* the medium the camera sits in (CameraMedium), -1 vacuum */

    /* Object names: shapes that share a name form one object; a medium is one too. */
    char **objects;
    int nobjects;

    camera_desc camera;
    film_desc film;
    filter_desc filter;
    sampler_desc sampler;
    integrator_desc integrator;
    shadow_desc shadow; /* the shadow integrator's parameters */

    vec3 bounds_min, bounds_max; /* world bounds of all geometry */
} scene;

/* Releases everything the scene owns. */
void scene_free(scene *s);
/* Frees what one light record owns (triangle and map distributions, the map). */
void scene_light_free(light *l);
/* Frees the lists of a shadow description (they become NULL). */
void scene_shadow_desc_free(shadow_desc *d);

/* Index of the object with this name, -1 if none. */
int scene_find_object(const scene *s, const char *name);

#endif
