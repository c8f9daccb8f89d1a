/* Mesh files as the scene loader reads them: the OBJ reader (fuzz_obj) or the
 * PLY reader (fuzz_ply, built with FUZZ_PLY), then mesh_validate on what it
 * read, since a scene's meshes always go through both. */
#include <string.h>

#include "fuzz.h"
#include "io/mesh_io.h"
#include "scene/procedural.h"

#ifdef FUZZ_PLY
#define MESH_NAME "input.ply"
#define MESH_READ mesh_read_ply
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
