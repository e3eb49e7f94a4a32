/*
 * gaussian-c: the example deformer of plugins/examples/gaussian, written in C against
 * xface_deformer.h. Each FAP influence spreads its feature point's displacement over the
 * point's zone with the weight exp(-d^2 / 2 sigma^2) * (1 - (d / d_max)^2)^2, where d is the
 * distance from the point (with the influence's falloff), d_max that of the farthest zone
 * vertex, and sigma = sigma_param * d_max. It is linear: the host asks for the weights once
 * and does the per-frame product itself.
 *
 * Build and use:
 *     cc -shared -fPIC -O2 -ffp-contract=off -I plugins/c \
 *         plugins/examples/c-gaussian/gaussian.c -o libgaussian_c.so -lm
 *     xface --plugin ./libgaussian_c.so compare --deformer raised-cosine \
 *         --deformer gaussian-c --fap joy.fap -o report/
 *
 * (-ffp-contract=off keeps a*b+c two roundings, as Rust computes it: the weights are then
 * bit-identical to the Rust example's.)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "xface_deformer.h"

XFACE_EXPORT const uint32_t xface_c_abi_version = XFACE_C_ABI_VERSION;

/* The weights, as entries: what bind computes and linear_weights hands over. */
typedef struct Entries {
    uint64_t count, capacity;
    uint32_t *rows, *columns;
    float *values;
} Entries;

static char *message(const char *text) {
    char *copy = malloc(strlen(text) + 1);
    if (copy) strcpy(copy, text);
    return copy;
}

static int push(Entries *e, uint32_t row, uint32_t column, float value) {
    if (value == 0.0f) return 0;
    if (e->count == e->capacity) {
        uint64_t capacity = e->capacity ? 2 * e->capacity : 256;
        uint32_t *rows = realloc(e->rows, capacity * sizeof *rows);
        if (rows) e->rows = rows;
        uint32_t *columns = realloc(e->columns, capacity * sizeof *columns);
        if (columns) e->columns = columns;
        float *values = realloc(e->values, capacity * sizeof *values);
        if (values) e->values = values;
        if (!rows || !columns || !values) return -1;
        e->capacity = capacity;
    }
    e->rows[e->count] = row;
    e->columns[e->count] = column;
    e->values[e->count] = value;
    e->count++;
    return 0;
}

static void free_entries(Entries *e) {
    free(e->rows);
    free(e->columns);
    free(e->values);
    free(e);
}

/* The distance from a to b under an influence's falloff, as the Rust API's Falloff::distance. */
static float distance(uint32_t falloff, const float a[3], const float b[3]) {
    float d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    switch (falloff) {
    case XFACE_FALLOFF_ALONG_X: return fabsf(d[0]);
    case XFACE_FALLOFF_ALONG_Y: return fabsf(d[1]);
    case XFACE_FALLOFF_ALONG_Z: return fabsf(d[2]);
    case XFACE_FALLOFF_UNIFORM: return 0.0f;
    default: return sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
}

static XfaceBound *bind(const XfaceDeformer *deformer, const XfaceRegion *region,
                        const XfaceParam *params, uint32_t param_count, char **error) {
    (void)deformer; /* one deformer here: its descriptor tells nothing new */
    float sigma_param = 0.4f;
    for (uint32_t p = 0; p < param_count; p++) {
        if (strcmp(params[p].name, "sigma") == 0) sigma_param = (float)params[p].value;
    }
    if (!(isfinite(sigma_param) && sigma_param > 0.0f)) {
        char text[96];
        snprintf(text, sizeof text, "param `sigma`: must be above 0, found %g", sigma_param);
        *error = message(text);
        return NULL;
    }
    Entries *e = calloc(1, sizeof *e);
    if (!e) {
        *error = message("out of memory");
        return NULL;
    }
    for (uint32_t i = 0; i < region->influence_count; i++) {
        const XfaceInfluence *influence = &region->influences[i];
        const XfaceControlPoint *point = &region->points[influence->point];
        float d_max = 0.0f;
        for (uint32_t z = 0; z < point->zone_count; z++) {
            const float *v = &region->vertices[3 * point->zone[z]];
            d_max = fmaxf(d_max, distance(influence->falloff, point->position, v));
        }
        int failed = 0;
        if (d_max == 0.0f) {
            /* A zone at one distance from its point (a uniform falloff): it moves whole. */
            for (uint32_t z = 0; z < point->zone_count; z++)
                failed |= push(e, point->zone[z], i, 1.0f);
        } else {
            float sigma = sigma_param * d_max;
            for (uint32_t z = 0; z < point->zone_count; z++) {
                const float *v = &region->vertices[3 * point->zone[z]];
                float d = distance(influence->falloff, point->position, v);
                float r = d / d_max;
                float t = 1.0f - r * r;
                float taper = t * t;
                float weight = expf(-d * d / (2.0f * sigma * sigma)) * taper;
                failed |= push(e, point->zone[z], i, weight);
            }
        }
        if (failed) {
            free_entries(e);
            *error = message("out of memory");
            return NULL;
        }
    }
    return (XfaceBound *)e;
}

static int linear_weights(const XfaceBound *bound, XfaceWeights *weights) {
    const Entries *e = (const Entries *)bound;
    weights->count = e->count;
    weights->rows = e->rows;
    weights->columns = e->columns;
    weights->values = e->values;
    return 0;
}

static void free_bound(XfaceBound *bound) { free_entries((Entries *)bound); }

static void free_error(char *error) { free(error); }

static const XfaceParamInfo params[] = {
    {"sigma", 0.4, "width of the bell as a fraction of the zone's radius"},
};

static const XfaceDeformer gaussian = {
    .abi_version = XFACE_C_ABI_VERSION,
    .name = "gaussian-c",
    .version = "0.1.0",
    .description = "example C plugin: a Gaussian bell over each feature point's zone, tapered to 0 at its edge",
    .params = params,
    .param_count = 1,
    .bind = bind,
    .linear_weights = linear_weights,
    .apply = NULL,
    .free_bound = free_bound,
    .free_error = free_error,
};

static const XfaceDeformer *const deformers[] = {&gaussian};

XFACE_EXPORT const XfaceDeformer *const *xface_deformers(uint32_t *count) {
    *count = 1;
    return deformers;
}
