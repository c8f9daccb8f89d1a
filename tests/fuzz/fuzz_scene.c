/* XML scenes through pn_scene_load_string, which also commits them. File
 * names resolve against a scratch folder that LLVMFuzzerInitialize fills with
 * one small file of each kind a scene can name (mesh.obj, mesh.ply,
 * mesh.serialized, tex.pfm, tex.png, tex.exr, tex.npy, and part.xml for
 * <include>), written by the project's own writers where it has one, so
 * that references resolve and the fuzzer reaches the readers behind them. */
#include <stdlib.h>
#include <string.h>

#include <zlib.h>

#include "core/image.h"
#include "fuzz.h"
#include "penumbra/penumbra.h"

static pn_context *ctx;
static char base_dir[512];

static void write_text(const char *name, const char *text)
{
    fuzz_write(fuzz_path(name), (const uint8_t *)text, strlen(text));
}

/* One triangle with uv as a version-4 serialized file (its only shape, so
 * without the offset table that shape_index > 0 would need). */
static void write_serialized(const char *name)
{
    unsigned char raw[128], out[256];
    const uint32_t flags = 0x0002u;
    const uint64_t counts[2] = {3, 1};
    const float data[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1};
    const uint32_t tri[3] = {0, 1, 2};
    size_t n = 0;
    memcpy(raw + n, &flags, 4);
    n += 4;
    raw[n++] = '\0';
    memcpy(raw + n, counts, sizeof counts);
    n += sizeof counts;
    memcpy(raw + n, data, sizeof data);
    n += sizeof data;
    memcpy(raw + n, tri, sizeof tri);
    n += sizeof tri;
    const unsigned char head[4] = {0x1C, 0x04, 4, 0};
    memcpy(out, head, 4);
    uLongf clen = sizeof out - 4;
    if (compress2(out + 4, &clen, raw, n, 6) != Z_OK) abort();
    fuzz_write(fuzz_path(name), out, 4 + clen);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    if (pn_context_create(1, &ctx) != PN_OK) abort();
    write_text("mesh.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n");
    write_text("mesh.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                           "property float z\nproperty float u\nproperty float v\nelement face 1\n"
                           "property list uchar int vertex_indices\nend_header\n"
                           "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n");
    write_serialized("mesh.serialized");
    write_text("part.xml", "<scene version=\"3.0.0\"><bsdf type=\"diffuse\" id=\"inc\"/>"
                           "<shape type=\"sphere\"><ref id=\"inc\"/></shape></scene>");
    float px[2 * 2 * 3] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f, 0.7f, 0.8f, 0.9f, 1.0f, 0.5f, 0.25f};
    image img = {2, 2, 3, px};
    const char *names[] = {"tex.pfm", "tex.png", "tex.exr", "tex.npy"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        errbuf err;
        if (image_write(fuzz_path(names[i]), &img, &err) != PN_OK) abort();
    }
    /* fuzz_path("") is the folder with a trailing '/' */
    strncpy(base_dir, fuzz_path(""), sizeof base_dir - 1);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *xml = malloc(size + 1);
    if (!xml) return 0;
    memcpy(xml, data, size);
    xml[size] = '\0';
    pn_scene *sc = NULL;
    if (pn_scene_load_string(ctx, xml, base_dir, NULL, 0, &sc) == PN_OK) pn_scene_destroy(sc);
    free(xml);
    return 0;
}
