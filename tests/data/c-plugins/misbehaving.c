/*
 * C deformers that break the rules of xface_deformer.h, one way each, for the host's checks
 * (tests/integration/c_plugins.rs); and one that is not linear and keeps them ("lift").
 *   nan-weight    a weight that is NaN
 *   out-of-range  a weight for a vertex past the region
 *   twice         the same entry given twice
 *   refuses       bind fails with a message
 *   failing-apply not linear; apply fails with a message
 *   lift          not linear: every vertex of a point's zone moves by the square of its
 *                 control displacement's length, upward (nothing a sum of weights gives)
 * Built with -DWRONG_VERSION, it claims header version 1 (before `bind` took its descriptor) and aborts if anything is called.
 */
#include <stdlib.h>
#include <string.h>

#include "xface_deformer.h"

#ifdef WRONG_VERSION
XFACE_EXPORT const uint32_t xface_c_abi_version = 1;
XFACE_EXPORT const XfaceDeformer *const *xface_deformers(uint32_t *count) {
    (void)count;
    abort();
}
#else
XFACE_EXPORT const uint32_t xface_c_abi_version = XFACE_C_ABI_VERSION;

typedef enum Fault { NAN_WEIGHT, OUT_OF_RANGE, TWICE, REFUSES, FAILING_APPLY, LIFT } Fault;

typedef struct State {
    Fault fault;
    uint32_t vertex_count;
    uint32_t rows[2], columns[2];
    float values[2];
    /* For lift: each vertex's point (the first whose zone holds it), or UINT32_MAX. */
    uint32_t *point_of;
    /* For lift: the first influence of each point. */
    uint32_t *influence_of;
} State;

static char *message(const char *text) {
    char *copy = malloc(strlen(text) + 1);
    if (copy) strcpy(copy, text);
    return copy;
}

static XfaceBound *bind_as(Fault fault, const XfaceRegion *region, char **error) {
    if (fault == REFUSES) {
        *error = message("this region has no feature point 8.1");
        return NULL;
    }
    State *s = calloc(1, sizeof *s);
    s->fault = fault;
    s->vertex_count = region->vertex_count;
    s->rows[0] = s->rows[1] = 0;
    s->columns[0] = s->columns[1] = 0;
    s->values[0] = s->values[1] = 0.5f;
    if (fault == NAN_WEIGHT) s->values[1] = 0.0f / 0.0f, s->rows[1] = 1;
    if (fault == OUT_OF_RANGE) s->rows[1] = region->vertex_count;
    if (fault == LIFT) {
        s->point_of = malloc(region->vertex_count * sizeof *s->point_of);
        s->influence_of = malloc(region->point_count * sizeof *s->influence_of);
        for (uint32_t v = 0; v < region->vertex_count; v++) s->point_of[v] = UINT32_MAX;
        for (uint32_t p = 0; p < region->point_count; p++) s->influence_of[p] = UINT32_MAX;
        for (uint32_t i = region->influence_count; i-- > 0;)
            s->influence_of[region->influences[i].point] = i;
        for (uint32_t p = 0; p < region->point_count; p++)
            for (uint32_t z = 0; z < region->points[p].zone_count; z++)
                if (s->point_of[region->points[p].zone[z]] == UINT32_MAX)
                    s->point_of[region->points[p].zone[z]] = p;
    }
    return (XfaceBound *)s;
}

static int linear_weights(const XfaceBound *bound, XfaceWeights *weights) {
    const State *s = (const State *)bound;
    if (s->fault == FAILING_APPLY || s->fault == LIFT) return 1;
    weights->count = 2;
    weights->rows = s->rows;
    weights->columns = s->columns;
    weights->values = s->values;
    return 0;
}

static int apply(const XfaceBound *bound, const float *controls, uint32_t control_count,
                 float *out, uint32_t vertex_count, char **error) {
    const State *s = (const State *)bound;
    (void)control_count;
    if (s->fault == FAILING_APPLY) {
        *error = message("the solver diverged");
        return 1;
    }
    for (uint32_t v = 0; v < vertex_count; v++) {
        out[3 * v] = out[3 * v + 1] = out[3 * v + 2] = 0.0f;
        uint32_t p = s->point_of[v];
        if (p == UINT32_MAX || s->influence_of[p] == UINT32_MAX) continue;
        const float *c = &controls[3 * s->influence_of[p]];
        out[3 * v + 1] = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    }
    return 0;
}

static void free_bound(XfaceBound *bound) {
    State *s = (State *)bound;
    free(s->point_of);
    free(s->influence_of);
    free(s);
}

static void free_error(char *error) { free(error); }

/* One bind for every fault: the descriptor's user_data says which. */
static XfaceBound *bind(const XfaceDeformer *deformer, const XfaceRegion *region,
                        const XfaceParam *params, uint32_t param_count, char **error) {
    (void)params;
    (void)param_count;
    return bind_as((Fault)(intptr_t)deformer->user_data, region, error);
}

#define DESCRIPTOR(var, name_text, fault)                                                 \
    static const XfaceDeformer var = {                                                       \
        .abi_version = XFACE_C_ABI_VERSION,                                                  \
        .name = name_text,                                                                   \
        .version = "0.0.1",                                                                  \
        .description = "breaks a rule of xface_deformer.h",                                 \
        .params = NULL,                                                                      \
        .param_count = 0,                                                                    \
        .user_data = (void *)(intptr_t)(fault),                                              \
        .bind = bind,                                                                        \
        .linear_weights = linear_weights,                                                    \
        .apply = apply,                                                                      \
        .free_bound = free_bound,                                                            \
        .free_error = free_error,                                                            \
    };
DESCRIPTOR(nan_weight, "nan-weight", NAN_WEIGHT)
DESCRIPTOR(out_of_range, "out-of-range", OUT_OF_RANGE)
DESCRIPTOR(twice, "twice", TWICE)
DESCRIPTOR(refuses, "refuses", REFUSES)
DESCRIPTOR(failing_apply, "failing-apply", FAILING_APPLY)
DESCRIPTOR(lift, "lift", LIFT)

static const XfaceDeformer *const deformers[] = {
    &nan_weight, &out_of_range, &twice, &refuses, &failing_apply, &lift,
};

XFACE_EXPORT const XfaceDeformer *const *xface_deformers(uint32_t *count) {
    *count = sizeof deformers / sizeof deformers[0];
    return deformers;
}
#endif
