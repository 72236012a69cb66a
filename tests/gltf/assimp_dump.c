/* Run by tests/check_gltf_assimp.sh: reads a glTF file with assimp (libassimp, what engine importers
 * use; no post-processing, so vertices stay as the file has them) and prints every mesh as
 * "mesh NAME VERTICES ANIM_MESHES", then for each mesh its positions and its anim meshes' (morph
 * targets, absolute positions) as "positions NAME" followed by one "x y z" line per vertex. */
#include <assimp/cimport.h>
#include <assimp/scene.h>

#include <stdio.h>

static void dump(const char *name, const struct aiVector3D *v, unsigned count)
{
    printf("positions %s\n", name);
    for (unsigned i = 0; i < count; i++)
        printf("%.9g %.9g %.9g\n", v[i].x, v[i].y, v[i].z);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: assimp_dump FILE.glb\n");
        return 2;
    }
    const struct aiScene *scene = aiImportFile(argv[1], 0);
    if (scene == NULL) {
        fprintf(stderr, "assimp: %s\n", aiGetErrorString());
        return 1;
    }
    for (unsigned m = 0; m < scene->mNumMeshes; m++) {
        const struct aiMesh *mesh = scene->mMeshes[m];
        printf("mesh %s %u %u\n", mesh->mName.data, mesh->mNumVertices, mesh->mNumAnimMeshes);
        dump("basis", mesh->mVertices, mesh->mNumVertices);
        for (unsigned a = 0; a < mesh->mNumAnimMeshes; a++)
            dump(mesh->mAnimMeshes[a]->mName.data, mesh->mAnimMeshes[a]->mVertices, mesh->mAnimMeshes[a]->mNumVertices);
    }
    aiReleaseImport(scene);
    return 0;
}
