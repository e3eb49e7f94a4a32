/*
 * xface_deformer.h — deformers and animation sources for Xface-rs written in C or C++.
 *
 * A plugin is a shared library (.so) that defines the variable `xface_c_abi_version` and the
 * function `xface_deformers`, and may define `xface_sources` (version 3):
 *
 *     #include "xface_deformer.h"
 *     XFACE_EXPORT const uint32_t xface_c_abi_version = XFACE_C_ABI_VERSION;
 *     XFACE_EXPORT const XfaceDeformer *const *xface_deformers(uint32_t *count);
 *     XFACE_EXPORT const XfaceSource *const *xface_sources(uint32_t *count);
 *
 * and is loaded like any plugin: `xface --plugin ./libmine.so …`, or from a folder named in
 * XFACE_PLUGIN_PATH. The host reads `xface_c_abi_version` before it calls anything; a library
 * built against another version of this header is refused without a call.
 *
 * The split is libigl's precompute/solve, as in the Rust plugin API:
 *   - `bind` runs once per region, when the face loads: it gets the region's rest geometry and
 *     the config's params, and returns the plugin's own bound state;
 *   - a linear deformer then hands its weights over once (`linear_weights`), and the host does
 *     the per-frame product in its own fused kernel: a C deformer costs nothing per frame;
 *   - a deformer that is not linear computes every frame in `apply` instead.
 *
 * The region. Vertices are the region's (the union of its feature points' zones), indexed
 * 0..vertex_count. Feature points carry their control channels ("influences"): influence i
 * moves its point by a displacement the host computes from the FAPs (the same for every
 * deformer); the deformer decides how that spreads over the region. A vertex's displacement is
 * out[v] = sum_i W[v][i] * control[i] for a linear deformer (the same weight on x, y and z).
 * Every pointer in a region is valid only during `bind`: copy what you keep.
 *
 * Params. A region's params in the face config are a RON struct of numbers, e.g.
 * `(sigma: 0.5)`. The host reads them, refuses names the deformer does not declare in `params`
 * (with the nearest declared name), and passes every declared param, the default where the
 * config gives none, in the order declared.
 *
 * Errors. A function that fails sets `*error` to a message it allocated and returns NULL (or a
 * non-zero status); the host copies the message and gives it back through `free_error`.
 *
 * Threads. `bind` may run on several threads at once for different regions; `linear_weights`
 * and `apply` may run on several threads at once on the same bound state and must not change
 * it. `free_bound` runs once, after the last call on that state.
 *
 * The host checks what comes back: the weights' indices in range, every value finite, no entry
 * twice; displacements finite. It cannot guard against a crash inside the library: a plugin
 * runs in the host's process.
 *
 * Sources (version 3): see `XfaceSource` at the end. A source is opened on its input (a file)
 * with its params, says which FAPs and morph targets it sets and its timing, and is then
 * sampled at times in seconds.
 *
 * Version 3 adds the sources and changes nothing before them: a library built against version
 * 2 (deformers only) keeps loading. Version 1 was never released (its `bind` had no `deformer`
 * argument). A change to anything here raises XFACE_C_ABI_VERSION; the Rust mirror of these
 * types is the crate xface-c-abi beside this file.
 */
#ifndef XFACE_DEFORMER_H
#define XFACE_DEFORMER_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define XFACE_C_ABI_VERSION 3u

#if defined(_WIN32)
#define XFACE_EXPORT __declspec(dllexport)
#else
#define XFACE_EXPORT __attribute__((visibility("default")))
#endif

/* How an influence measures distance from its feature point (Xface's RaisedCosInfluence
 * types). Deformers may ignore it. */
typedef enum XfaceFalloff {
    XFACE_FALLOFF_SPHERICAL = 0, /* Euclidean distance */
    XFACE_FALLOFF_ALONG_X = 1,   /* |dx| only */
    XFACE_FALLOFF_ALONG_Y = 2,   /* |dy| only */
    XFACE_FALLOFF_ALONG_Z = 3,   /* |dz| only */
    XFACE_FALLOFF_UNIFORM = 4    /* no falloff: the whole zone moves with the point */
} XfaceFalloff;

/* A feature point of the region. */
typedef struct XfaceControlPoint {
    const char *name;     /* its MPEG-4 name, e.g. "2.1", for messages */
    float position[3];    /* rest position (x the face's left, y up, z toward the viewer) */
    int64_t vertex;       /* its vertex (an index into the region's vertices), or -1 */
    const uint32_t *zone; /* its zone of influence: region vertex indices, ascending */
    uint32_t zone_count;
} XfaceControlPoint;

/* One control channel: a FAP's influence on a feature point. */
typedef struct XfaceInfluence {
    uint32_t point;   /* index into the region's points */
    uint32_t falloff; /* an XfaceFalloff */
    float weight;     /* the config's weight (already part of the control displacement) */
    uint32_t fap;     /* the FAP number, 3 to 68, for messages */
} XfaceInfluence;

/* What a deformer binds to: the rest geometry of one region. */
typedef struct XfaceRegion {
    const char *name;            /* the region's name in the config */
    const float *vertices;       /* rest positions, 3 floats per vertex */
    uint32_t vertex_count;
    const uint32_t *triangles;   /* the triangles among the region's vertices, 3 per triangle */
    uint32_t triangle_count;
    const XfaceControlPoint *points;
    uint32_t point_count;
    const XfaceInfluence *influences; /* the control channels, in config order */
    uint32_t influence_count;
    const uint32_t *boundary;    /* vertices with an edge to the skin outside: where to fade out */
    uint32_t boundary_count;
} XfaceRegion;

/* A param as declared by the deformer. */
typedef struct XfaceParamInfo {
    const char *name;        /* field name in the params RON */
    double default_value;    /* used where the config gives none */
    const char *description; /* what it does, for `xface plugins list` */
} XfaceParamInfo;

/* A param's value, as the host passes it to `bind`. */
typedef struct XfaceParam {
    const char *name;
    double value;
} XfaceParam;

/* Weights as a list of entries (row = region vertex, column = influence): entries not given
 * are 0. Owned by the bound state; valid until `free_bound`. */
typedef struct XfaceWeights {
    uint64_t count;
    const uint32_t *rows;
    const uint32_t *columns;
    const float *values;
} XfaceWeights;

/* The plugin's own bound state. */
typedef struct XfaceBound XfaceBound;

/* A deformer. */
typedef struct XfaceDeformer {
    uint32_t abi_version;    /* XFACE_C_ABI_VERSION */
    const char *name;        /* registry name: lowercase, words joined by '-' */
    const char *version;     /* of the implementation */
    const char *description; /* one line */
    const XfaceParamInfo *params;
    uint32_t param_count;
    void *user_data;         /* the plugin's own, for `bind` (the host never reads it) */

    /* Binds to a region: returns the bound state, or NULL with *error set. `deformer` is this
     * descriptor (one bind can serve several deformers, told apart by their user_data). */
    XfaceBound *(*bind)(const struct XfaceDeformer *deformer, const XfaceRegion *region,
                        const XfaceParam *params, uint32_t param_count, char **error);

    /* A linear deformer: fills *weights and returns 0. Not linear: returns 1 (the host then
     * calls `apply` every frame). May be NULL for a deformer that is never linear. */
    int (*linear_weights)(const XfaceBound *bound, XfaceWeights *weights);

    /* Every frame, for a deformer that is not linear: `controls` holds 3 floats per influence,
     * `out` 3 floats per region vertex (to overwrite). Returns 0, or non-zero with *error set.
     * May be NULL for a deformer that is always linear. */
    int (*apply)(const XfaceBound *bound, const float *controls, uint32_t control_count,
                 float *out, uint32_t vertex_count, char **error);

    /* Frees a bound state. */
    void (*free_bound)(XfaceBound *bound);

    /* Frees a message this plugin set in *error. */
    void (*free_error)(char *error);
} XfaceDeformer;

/* ---- Animation sources (version 3) ---------------------------------------------------- */

/* An opened source: the plugin's own. */
typedef struct XfaceStream XfaceStream;

/* What an opened source says about itself, filled by `open`. Its pointers are the stream's and
 * valid until `free_stream`. */
typedef struct XfaceStreamInfo {
    double duration;   /* length in seconds, or a negative number for an endless source */
    double frame_rate; /* the rate its data comes at, or 0 when it has none */
    const uint32_t *faps; /* the FAP numbers it sets (3 to 68, each once), in the order of
                           * the values `sample` gives */
    uint32_t fap_count;
    const char *const *morph_targets; /* the morph targets it sets, by name, in the order of
                                       * the weights `sample` gives */
    uint32_t morph_target_count;
} XfaceStreamInfo;

/* A source of face states over time. */
typedef struct XfaceSource {
    uint32_t abi_version;    /* XFACE_C_ABI_VERSION */
    const char *name;        /* registry name: lowercase, words joined by '-' */
    const char *version;     /* of the implementation */
    const char *description; /* one line */
    const XfaceParamInfo *params; /* numeric params, as a deformer's */
    uint32_t param_count;
    void *user_data;         /* the plugin's own (the host never reads it) */

    /* Opens the source on `input` (a file path, UTF-8; NULL when the params give none: the
     * params' one string field, `input`), fills *info and returns the stream, or NULL with
     * *error set. */
    XfaceStream *(*open)(const struct XfaceSource *source, const char *input,
                         const XfaceParam *params, uint32_t param_count, XfaceStreamInfo *info,
                         char **error);

    /* The state at `time` seconds from the start: writes info.fap_count FAP values (in the
     * FAPs' units) to `faps` and info.morph_target_count weights to `weights`. Times past the
     * end give the last state; times may go back (a player that seeks). Returns 0, or non-zero
     * with *error set. One thread at a time calls it on a stream. */
    int (*sample)(XfaceStream *stream, double time, float *faps, float *weights, char **error);

    /* What the source fell back on since the last call that a user should hear about (frames
     * it could not read, a value it held), one notice a line, or NULL when nothing; freed with
     * `free_error`. May be NULL for a source that never has any. */
    char *(*notices)(XfaceStream *stream);

    /* Closes a stream. */
    void (*free_stream)(XfaceStream *stream);

    /* Frees a message this plugin set in *error. */
    void (*free_error)(char *error);
} XfaceSource;

#ifdef __cplusplus
}
#endif

#endif /* XFACE_DEFORMER_H */
