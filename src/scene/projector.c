/* The projector (see scene/projector.h): per-shape projection data built at
 * commit, and the projection of one seed through the shapes' dispatch,
 * completed through the inverse map. */
#include "scene/projector.h"

#include <stdlib.h>
#include <string.h>

#include "core/alloc.h"

pn_status projector_build(projector *p, const boundary_space *bs, const scene *s, errbuf *err)
{
    memset(p, 0, sizeof *p);
    p->bs = bs;
    p->s = s;
    p->mode = s->integrator.proj_mode;
    /* an integrator that was zeroed rather than given its defaults
     * (integrator_set_defaults) gets 30 steps */
    p->walk_steps = s->integrator.proj_walk_steps > 0 ? s->integrator.proj_walk_steps : 30;
    p->shapes = mem_calloc(bs->count ? bs->count : 1u, sizeof(proj_shape));
    p->bshape_of = mem_malloc(sizeof(int32_t) * (s->shape_count ? s->shape_count : 1u));
    if (!p->shapes || !p->bshape_of) {
        projector_free(p);
        return pn_error(err, PN_ERROR_OUT_OF_MEMORY, "out of memory for projection");
    }
    for (uint32_t i = 0; i < s->shape_count; ++i) p->bshape_of[i] = -1;
    for (uint32_t i = 0; i < bs->count; ++i) {
        const bshape *b = &bs->shapes[i];
        p->bshape_of[b->shape] = (int32_t)i;
        pn_status st = shape_proj_build(&p->shapes[i], b, &s->shapes[b->shape], err);
        if (st != PN_OK) {
            projector_free(p);
            return st;
        }
    }
    return PN_OK;
}

void projector_free(projector *p)
{
    if (p->shapes)
        for (uint32_t i = 0; i < p->bs->count; ++i) shape_proj_free(&p->shapes[i], &p->bs->shapes[i]);
    mem_free(p->shapes);
    mem_free(p->bshape_of);
    memset(p, 0, sizeof *p);
}

/* Finishes a projected sample: fills it through the inverse map, so that
 * it is exactly a point of the sample space. */
static bool finish(const projector *p, bsample *b, float u[3])
{
    if (!boundary_sample_invert(p->bs, p->s, b, BDIR_SPHERE, u)) return false;
    boundary_sample_eval(p->bs, p->s, u[0], u[1], u[2], BDIR_SPHERE, b);
    return b->valid && b->pdf > 0.0f;
}

bool project_seed(const projector *p, vec3 xa, vec3 w, const surface_hit *h, rng *r, bsample *out, float u[3])
{
    if (!h || h->shape < 0 || (uint32_t)h->shape >= p->s->shape_count) return false;
    int32_t bi = p->bshape_of[h->shape];
    if (bi < 0) return false;
    const bshape *b = &p->bs->shapes[bi];
    memset(out, 0, sizeof *out);
    out->shape = b->shape;
    out->bshape = (uint32_t)bi;
    out->kind = b->kind;
    if (!shape_project(&p->s->shapes[h->shape], b, &p->shapes[bi], p->mode, p->walk_steps, xa, w, h, r, out))
        return false;
    return finish(p, out, u);
}
