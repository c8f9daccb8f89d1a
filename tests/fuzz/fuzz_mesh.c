/* Mesh files as the scene loader reads them: the OBJ reader (fuzz_obj), the
 * PLY reader (fuzz_ply, built with FUZZ_PLY) or the serialized reader
 * (fuzz_serialized, FUZZ_SERIALIZED; shape 0, then shape 1 through the
 * end-of-file table), then mesh_validate on what it read, since a scene's
 * meshes always go through both. */
#include <string.h>

#include "fuzz.h"
#include "io/mesh_io.h"
#include "scene/procedural.h"

#if defined(FUZZ_PLY)
#define MESH_NAME "input.ply"
#define MESH_READ mesh_read_ply
#elif defined(FUZZ_SERIALIZED)
#define MESH_NAME "input.serialized"
static pn_status read_serialized_twice(const char *path, shape *sh, errbuf *err)
{
    pn_status st = mesh_read_serialized(path, 0, sh, NULL, err);
    mesh_free_arrays(sh);
    memset(sh, 0, sizeof *sh);
    return st == PN_OK ? mesh_read_serialized(path, 1, sh, NULL, err) : st;
}
#define MESH_READ read_serialized_twice
#else
#define MESH_NAME "input.obj"
#define MESH_READ mesh_read_obj
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_path(MESH_NAME);
    fuzz_write(path, data, size);
    shape sh;
    memset(&sh, 0, sizeof sh);
    errbuf err;
    if (MESH_READ(path, &sh, &err) == PN_OK) {
        uint32_t removed = 0;
        (void)mesh_validate(&sh, MESH_NAME, &removed, &err);
    }
    mesh_free_arrays(&sh);
    return 0;
}
