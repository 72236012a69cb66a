/* vebs info MESH.obj: what the library sees in a mesh file. */
#include "cli_messages.h"
#include "commands.h"
#include "vebs/vebs.h"

#include <stdio.h>

typedef struct {
    const char *mesh_path;
} options;

static const cli_option OPTIONS[] = {
    {.kind = CLI_OPERAND, .value = "MESH.obj", .flags = CLI_REQUIRED, .help = "the mesh",
     .offset = offsetof(options, mesh_path)},
};

static int run_command(int argc, char **argv)
{
    if (argc != 2) { /* not one mesh: the usage */
        cli_usage(stdout, argv[0], &cmd_info);
        return 2;
    }
    options o = {0};
    int code = cli_parse(&cmd_info, argc, argv, &o);
    if (code != 0)
        return code;
    vebs_mesh *mesh = NULL;
    int32_t status = vebs_obj_read(NULL, o.mesh_path, &mesh);
    if (status < 0)
        return cli_fail("info", o.mesh_path, status);
    static const struct {
        int32_t key;
        const char *name;
    } counts[] = {{VEBS_MESH_VERTEX_COUNT, "vertices"},
                  {VEBS_MESH_TRIANGLE_COUNT, "triangles"},
                  {VEBS_MESH_POLYGON_COUNT, "polygons"},
                  {VEBS_MESH_EDGE_COUNT, "edges"},
                  {VEBS_MESH_COMPONENT_COUNT, "components"},
                  {VEBS_MESH_DEGENERATE_TRIANGLE_COUNT, "degenerate triangles"},
                  {VEBS_MESH_DUPLICATE_TRIANGLE_COUNT, "duplicate triangles"},
                  {VEBS_MESH_NONMANIFOLD_EDGE_COUNT, "non-manifold edges"},
                  {VEBS_MESH_BOUNDARY_EDGE_COUNT, "boundary edges"},
                  {VEBS_MESH_ISOLATED_VERTEX_COUNT, "isolated vertices"}};
    for (size_t i = 0; i < sizeof counts / sizeof counts[0]; i++) {
        int64_t v = 0;
        vebs_mesh_get_i64(mesh, counts[i].key, &v);
        printf("%-22s %lld\n", counts[i].name, (long long)v);
    }
    double mean = 0, lo[3], hi[3];
    vebs_mesh_get_f64(mesh, VEBS_MESH_MEAN_EDGE_LENGTH, &mean);
    vebs_mesh_bounds(mesh, lo, hi);
    printf("%-22s %.6g\n", "mean edge length", mean);
    printf("%-22s [%.6g %.6g %.6g] .. [%.6g %.6g %.6g]\n", "bounds", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
    vebs_mesh_destroy(mesh);
    return 0;
}

const cli_command cmd_info = {
    .run = run_command,
    CLI_TABLE(OPTIONS),
    .description = "  prints vertex, triangle, polygon, edge and component counts,\n"
                   "  degenerate and duplicate triangles, non-manifold and boundary edges, bounds\n",
    .unknown = "unknown option %s (see vebs info --help)",
    .extra = "one mesh only: '%s' is extra",
};
