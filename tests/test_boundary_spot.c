/* All three terms on a real mesh: Spot, with UV seams, under an
 * environment map (boundary_check.h gives the check and its bars). */
#define _POSIX_C_SOURCE 200809L
#include <unistd.h>

#include "boundary_check.h"

/* Spot (UV seams: split vertices that the welded topology joins back) under
 * an environment map, translating: silhouettes and self-shadowing, and no
 * spurious contributions along the seams (measured 0.069 against FD at
 * 8192 spp, whose own noise against FD at 4096 spp is 0.052; with the
 * primary term off, 0.89; with the indirect term off, 0.094, under the
 * bar: the self-shadowing is a small part of this derivative, and the
 * shadow, receiver and mirror programs test that term). Skipped without
 * the shared data folder. */
static void spot_under_envmap(void **state)
{
    (void)state;
    FILE *f = fopen(PN_SHARED_DATA "/meshes/spot_triangulated.obj", "rb");
    if (!f) skip();
    fclose(f);
    /* a smooth environment: two lobes of different colours */
    enum { W = 64, H = 32 };
    static float env[W * H * 3];
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double u = (x + 0.5) / W, v = (y + 0.5) / H, pi2 = 6.283185307179586;
            float *p = env + 3 * (y * W + x);
            p[0] = (float)(1.0 + 0.8 * sin(pi2 * u) * sin(0.5 * pi2 * v));
            p[1] = (float)(1.0 + 0.5 * cos(pi2 * u));
            p[2] = (float)(0.8 + 0.6 * cos(0.5 * pi2 * v));
        }
    char path[256], xml[2048];
    snprintf(path, sizeof path, "/tmp/pn_boundary_env_%d.exr", (int)getpid());
    assert_int_equal(pn_image_write(ctx_, path, W, H, 3, env), PN_OK);
    snprintf(xml, sizeof xml,
             "<scene version='3.0.0'><integrator type='path'><integer name='max_depth' value='2'/></integrator>"
             "<sensor type='perspective'><float name='fov' value='35'/><transform name='to_world'>"
             "<lookat origin='2.2,0.6,2.2' target='0,0.1,0' up='0,1,0'/></transform>"
             "<film type='hdrfilm'><integer name='width' value='32'/><integer name='height' value='32'/>"
             "<rfilter type='box'/></film></sensor>"
             "<emitter type='envmap'><string name='filename' value='%s'/></emitter>"
             "<shape type='obj' id='spot'><string name='filename' value='%s/meshes/spot_triangulated.obj'/>"
             "<bsdf type='diffuse'/></shape></scene>",
             path, PN_SHARED_DATA);
    motion m = {"spot.vertex_positions", {1.0f, 0.0f, 0.0f}};
    result r = check(xml, &m, 1, 512, 256, 8192, 8192, 0.003f);
    remove(path);
    ASSERT_AGREES(r);
}


int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(spot_under_envmap),
    };
    return BOUNDARY_RUN(tests);
}
