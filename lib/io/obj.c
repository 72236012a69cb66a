/* Wavefront OBJ: reading positions and polygons, writing meshes, and re-emitting a host's file with
 * only its vertex positions replaced. */
#include "io/obj.h"

#include "base/parallel.h"
#include "base/text.h"

#include <string.h>

/* Statements that carry nothing the mesh needs but are legal OBJ; anything else is a parse error,
 * so that a binary or foreign file is reported rather than read as an empty mesh. */
static const char *const IGNORED[] = {"vt", "vn", "vp", "o", "g", "s", "usemtl", "mtllib", "l", "p",
                                      "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm",
                                      "trim", "hole", "scrv", "sp", "end", "con", "mg", "bevel",
                                      "c_interp", "d_interp", "lod", "maplib", "usemap", "shadow_obj",
                                      "trace_obj", "ctech", "stech", NULL};

/* Growable arrays for the reader. */
typedef struct {
    vebs_context *ctx;
    void *data;
    size_t count, capacity, element;
} growable;

static int grow_push(growable *g, const void *item)
{
    if (g->count == g->capacity) {
        size_t capacity = g->capacity ? 2 * g->capacity : 1024;
        void *data = vebs__realloc(g->ctx, g->data, capacity * g->element);
        if (data == NULL)
            return -1;
        g->data = data, g->capacity = capacity;
    }
    memcpy((char *)g->data + g->count * g->element, item, g->element);
    g->count++;
    return 0;
}

typedef struct {
    growable positions;  /* double[3] */
    growable face_sizes; /* uint32 */
    growable indices;    /* int64: resolved 0-based vertex index, checked at the end */
    growable index_line; /* uint32 line of each face index, for messages */
    int64_t uv_count, normal_count;
    growable *uvs, *corner_uvs; /* when not NULL (vebs__obj_parse_texcoords): double[2] per vt, and the
                                   int64 0-based vt of each face corner (-1: none) */
} obj_reader;

/* Reads a face corner "v", "v/vt", "v//vn" or "v/vt/vn" and resolves negative (relative) indices. */
static int32_t read_corner(obj_reader *r, vebs__span *s, uint32_t line, int64_t *vertex)
{
    int64_t refs[3] = {0, 0, 0}, totals[3] = {(int64_t)r->positions.count, r->uv_count, r->normal_count};
    static const char *const names[3] = {"vertex", "texture coordinate", "normal"};
    for (int k = 0; k < 3; k++) {
        if (k > 0) {
            if (s->p >= s->end || *s->p != '/')
                break;
            s->p++;
            if (k == 1 && s->p < s->end && *s->p == '/')
                continue; /* v//vn */
        }
        if (s->p >= s->end || *s->p == ' ' || *s->p == '\t' || vebs__parse_i64(s, &refs[k]) != 0)
            return vebs__fail(VEBS_ERROR_PARSE, "line %u: expected a %s index in a face", line, names[k]);
        if (refs[k] == 0)
            return vebs__fail(VEBS_ERROR_PARSE, "line %u: %s index 0 (OBJ indices start at 1)", line, names[k]);
        if (refs[k] < 0) {
            if (-refs[k] > totals[k])
                return vebs__fail(VEBS_ERROR_PARSE,
                                  "line %u: relative %s index %lld reaches before the first of the %lld defined",
                                  line, names[k], (long long)refs[k], (long long)totals[k]);
            refs[k] = totals[k] + refs[k] + 1;
        } else if (k > 0 && refs[k] > totals[k]) {
            return vebs__fail(VEBS_ERROR_PARSE, "line %u: %s index %lld, but only %lld are defined", line,
                              names[k], (long long)refs[k], (long long)totals[k]);
        }
    }
    if (s->p < s->end && *s->p != ' ' && *s->p != '\t')
        return vebs__fail(VEBS_ERROR_PARSE, "line %u: expected blank or end of line after a face corner", line);
    *vertex = refs[0] - 1;
    int64_t uv = refs[1] - 1;
    if (r->corner_uvs && grow_push(r->corner_uvs, &uv))
        return vebs__out_of_memory("OBJ texture coordinates");
    return VEBS_OK;
}

static int keyword_is(const vebs__span *s, size_t n, const char *word)
{
    return strlen(word) == n && memcmp(s->p, word, n) == 0;
}

static int32_t parse_obj(obj_reader *r, const char *text, size_t size)
{
    const char *cursor = text, *end = text + size;
    vebs__span s;
    uint32_t line = 0;
    while (vebs__next_line(&cursor, end, &s)) {
        line++;
        if (line == UINT32_MAX)
            return vebs__fail(VEBS_ERROR_TOO_LARGE, "the file has more than %u lines", UINT32_MAX - 1);
        if (vebs__at_end(&s) || *s.p == '#')
            continue;
        size_t n = 0;
        while (s.p + n < s.end && s.p[n] != ' ' && s.p[n] != '\t')
            n++;
        if (keyword_is(&s, n, "v")) {
            s.p += n;
            double xyz[3];
            for (int c = 0; c < 3; c++) {
                int e = vebs__parse_f64(&s, &xyz[c]);
                if (e != 0)
                    return vebs__fail(VEBS_ERROR_PARSE, "line %u: %s %c coordinate of vertex %zu", line,
                                      e == -2 ? "non-finite" : "expected a number as the", "xyz"[c],
                                      r->positions.count + 1);
            }
            /* Optional w or r g b after x y z: numbers, checked and ignored. */
            double extra;
            for (int k = 0; !vebs__at_end(&s); k++)
                if (k >= 4 || vebs__parse_f64(&s, &extra) != 0)
                    return vebs__fail(VEBS_ERROR_PARSE,
                                      "line %u: expected at most 'v x y z [w | r g b [a]]' numbers", line);
            if (r->positions.count >= VEBS_MAX_ELEMENTS)
                return vebs__fail(VEBS_ERROR_TOO_LARGE, "line %u: more than %u vertices", line, VEBS_MAX_ELEMENTS);
            if (grow_push(&r->positions, xyz))
                return vebs__out_of_memory("OBJ vertices");
        } else if (keyword_is(&s, n, "f")) {
            s.p += n;
            uint32_t corners = 0;
            while (!vebs__at_end(&s)) {
                int64_t vertex = 0;
                int32_t status = read_corner(r, &s, line, &vertex);
                if (status != VEBS_OK)
                    return status;
                if (r->indices.count >= VEBS_MAX_ELEMENTS)
                    return vebs__fail(VEBS_ERROR_TOO_LARGE, "line %u: more than %u face indices", line,
                                      VEBS_MAX_ELEMENTS);
                if (grow_push(&r->indices, &vertex) || grow_push(&r->index_line, &line))
                    return vebs__out_of_memory("OBJ faces");
                corners++;
            }
            if (corners < 3)
                return vebs__fail(VEBS_ERROR_PARSE, "line %u: a face needs at least 3 corners, found %u", line,
                                  corners);
            if (grow_push(&r->face_sizes, &corners))
                return vebs__out_of_memory("OBJ faces");
        } else {
            int known = 0;
            for (const char *const *k = IGNORED; *k && !known; k++)
                known = keyword_is(&s, n, *k);
            if (!known)
                return vebs__fail(VEBS_ERROR_PARSE, "line %u: unknown statement '%.*s' (expected v, f, vt, vn, "
                                  "o, g, s, usemtl, mtllib or a comment)", line, (int)(n < 32 ? n : 32), s.p);
            if (keyword_is(&s, n, "vt")) {
                r->uv_count++;
                s.p += n;
                double uv[2] = {0, 0}, w; /* vt u [v [w]]: v defaults to 0, w is ignored */
                if (r->uvs && (vebs__parse_f64(&s, &uv[0]) != 0 || (!vebs__at_end(&s) && vebs__parse_f64(&s, &uv[1]) != 0) ||
                               (!vebs__at_end(&s) && (vebs__parse_f64(&s, &w) != 0 || !vebs__at_end(&s)))))
                    return vebs__fail(VEBS_ERROR_PARSE, "line %u: expected 'vt u [v [w]]' numbers", line);
                if (r->uvs && grow_push(r->uvs, uv))
                    return vebs__out_of_memory("OBJ texture coordinates");
            }
            else if (keyword_is(&s, n, "vn"))
                r->normal_count++;
        }
    }
    if (r->positions.count == 0)
        return vebs__fail(VEBS_ERROR_PARSE, "the file has no 'v' lines: expected vertex positions");
    if (r->face_sizes.count == 0)
        return vebs__fail(VEBS_ERROR_PARSE, "the file has no 'f' lines: expected faces");
    const int64_t *idx = r->indices.data;
    for (size_t i = 0; i < r->indices.count; i++)
        if (idx[i] < 0 || idx[i] >= (int64_t)r->positions.count)
            return vebs__fail(VEBS_ERROR_PARSE, "line %u: face references vertex %lld, but the file has %zu",
                              ((const uint32_t *)r->index_line.data)[i], (long long)idx[i] + 1,
                              r->positions.count);
    return VEBS_OK;
}

/* An empty reader; `uvs` and `corner_uvs`, when not NULL, also collect the texture coordinates. */
static obj_reader reader_make(vebs_context *ctx, growable *uvs, growable *corner_uvs)
{
    obj_reader r = {{ctx, NULL, 0, 0, 3 * sizeof(double)}, {ctx, NULL, 0, 0, sizeof(uint32_t)},
                    {ctx, NULL, 0, 0, sizeof(int64_t)}, {ctx, NULL, 0, 0, sizeof(uint32_t)}, 0, 0, uvs, corner_uvs};
    return r;
}

static void reader_free(obj_reader *r)
{
    vebs__free(r->positions.ctx, r->positions.data);
    vebs__free(r->positions.ctx, r->face_sizes.data);
    vebs__free(r->positions.ctx, r->indices.data);
    vebs__free(r->positions.ctx, r->index_line.data);
}

static int32_t read_obj_text(vebs_context *ctx, const char *text, size_t size, vebs_mesh **out,
                             growable *uvs, growable *corner_uvs)
{
    obj_reader r = reader_make(ctx, uvs, corner_uvs);
    int32_t status = parse_obj(&r, text, size);
    if (status == VEBS_OK && out) {
        /* Narrow the checked indices to uint32 in place (int64 slots hold them). */
        uint32_t *narrow = r.indices.data;
        const int64_t *wide = r.indices.data;
        for (size_t i = 0; i < r.indices.count; i++)
            narrow[i] = (uint32_t)wide[i];
        status = vebs__mesh_build(ctx, r.positions.data, (uint32_t)r.positions.count, r.face_sizes.data,
                                  (uint32_t)r.face_sizes.count, narrow, r.indices.count, out);
    }
    reader_free(&r);
    return status;
}

/* One file of vebs_obj_read_positions: read and parsed as vebs_obj_read does (every statement and
 * face index checked), its positions exported without building a mesh. */
static int32_t read_positions_file(vebs_context *ctx, const char *path, uint32_t vertex_count, void *out,
                                   uint32_t out_stride, int32_t out_type)
{
    if (path == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_obj_read_positions: a path is NULL");
    vebs__text_file file;
    int32_t status = vebs__text_file_read(ctx, path, &file);
    if (status != VEBS_OK)
        return status;
    obj_reader r = reader_make(ctx, NULL, NULL);
    status = parse_obj(&r, file.text, file.size);
    vebs__text_file_free(&file);
    if (status == VEBS_ERROR_PARSE)
        status = vebs__fail_within(status, "%s", path);
    else if (status == VEBS_OK && r.positions.count != vertex_count)
        status = vebs__fail(VEBS_ERROR_MISMATCH, "%s has %zu vertices, %u were expected", path, r.positions.count,
                            vertex_count);
    if (status == VEBS_OK)
        vebs__export_positions(r.positions.data, vertex_count, out, out_stride, out_type);
    reader_free(&r);
    return status;
}

typedef struct {
    vebs_context *ctx;
    const char *const *paths;
    uint32_t vertex_count;
    unsigned char *out;
    uint64_t out_shape_stride;
    uint32_t out_stride;
    int32_t out_type;
    int32_t *status;
} positions_job;

static void positions_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const positions_job *j = arg;
    (void)worker;
    for (uint32_t i = begin; i < end; i++)
        j->status[i] = read_positions_file(j->ctx, j->paths[i], j->vertex_count, j->out + i * j->out_shape_stride,
                                           j->out_stride, j->out_type);
}

VEBS_API int32_t vebs_obj_read_positions(vebs_context *ctx, const char *const *paths, uint32_t path_count,
                                         uint32_t vertex_count, void *out, uint64_t out_shape_stride,
                                         uint32_t out_stride, int32_t out_type, uint32_t *failed_index)
{
    vebs__clear_error();
    if (failed_index)
        *failed_index = UINT32_MAX;
    if (path_count == 0)
        return VEBS_OK;
    VEBS__CHECK_NULL(paths);
    ctx = vebs__context_or_default(ctx);
    int32_t status = vebs__check_positions(out, vertex_count, out_stride, out_type, "output positions");
    if (status != VEBS_OK)
        return status;
    if (out == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_obj_read_positions: out is NULL");
    uint64_t element = out_type == VEBS_TYPE_FLOAT32 ? 4 : 8;
    if (path_count > 1 && out_shape_stride < (uint64_t)(vertex_count - 1) * out_stride + 3 * element)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_obj_read_positions: the shape stride %llu bytes is smaller than one file's %u "
                          "vertices",
                          (unsigned long long)out_shape_stride, vertex_count);
    int32_t *statuses = vebs__malloc_array(ctx, path_count, sizeof *statuses);
    if (statuses == NULL)
        return vebs__out_of_memory("the files' statuses");
    positions_job job = {ctx, paths, vertex_count, out, out_shape_stride, out_stride, out_type, statuses};
    vebs__parallel_for(ctx, path_count, 1, positions_range, &job);
    status = VEBS_OK;
    for (uint32_t i = 0; i < path_count && status == VEBS_OK; i++)
        if (statuses[i] < 0) {
            /* Read again here, for the message on the calling thread. */
            status = read_positions_file(ctx, paths[i], vertex_count, job.out + i * out_shape_stride, out_stride,
                                         out_type);
            if (status >= 0)
                status = statuses[i];
            if (failed_index)
                *failed_index = i;
        }
    vebs__free(ctx, statuses);
    return status;
}

VEBS_API int32_t vebs_obj_read_memory(vebs_context *ctx, const void *data, uint64_t size, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    if (data == NULL && size > 0)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_obj_read_memory: data is NULL but size is %llu",
                          (unsigned long long)size);
    if (size > SIZE_MAX)
        return vebs__fail(VEBS_ERROR_TOO_LARGE, "vebs_obj_read_memory: %llu bytes", (unsigned long long)size);
    return read_obj_text(vebs__context_or_default(ctx), data ? data : "", (size_t)size, out, NULL, NULL);
}

VEBS_API int32_t vebs_obj_read(vebs_context *ctx, const char *path, vebs_mesh **out)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(out);
    *out = NULL;
    VEBS__CHECK_NULL(path);
    vebs__text_file file;
    int32_t status = vebs__text_file_read(ctx, path, &file);
    if (status != VEBS_OK)
        return status;
    status = read_obj_text(file.ctx, file.text, file.size, out, NULL, NULL);
    vebs__text_file_free(&file);
    if (status == VEBS_ERROR_PARSE) {
        status = vebs__fail_within(status, "%s", path);
    }
    return status;
}

int32_t vebs__obj_parse_texcoords(vebs_context *ctx, const char *text, size_t size, vebs__obj_texcoords *out)
{
    growable uvs = {ctx, NULL, 0, 0, 2 * sizeof(double)}, corners = {ctx, NULL, 0, 0, sizeof(int64_t)};
    int32_t status = read_obj_text(ctx, text, size, NULL, &uvs, &corners);
    out->uvs = uvs.data, out->uv_count = uvs.count;
    out->corner_uvs = corners.data, out->corner_count = corners.count;
    if (status != VEBS_OK)
        vebs__obj_texcoords_free(ctx, out);
    return status;
}

void vebs__obj_texcoords_free(vebs_context *ctx, vebs__obj_texcoords *t)
{
    vebs__free(ctx, t->uvs);
    vebs__free(ctx, t->corner_uvs);
    t->uvs = NULL, t->corner_uvs = NULL, t->uv_count = t->corner_count = 0;
}

static int check_digits(int32_t digits)
{
    return digits >= 0 && digits <= 17;
}

/* "x y z" into `line` (3 x 32 bytes); its length. */
static size_t format_xyz(const double *xyz, int digits, char *line)
{
    size_t n = 0;
    for (int c = 0; c < 3; c++) {
        if (c > 0)
            line[n++] = ' ';
        n += (size_t)vebs__format_f64(xyz[c], digits, line + n);
    }
    return n;
}

/* Output gathered in a block and written one block at a time: a call to fwrite per piece of a line
 * costs more than formatting the line. */
typedef struct {
    FILE *file;
    size_t used;
    char data[16384];
} out_block;

static void block_flush(out_block *b)
{
    fwrite(b->data, 1, b->used, b->file);
    b->used = 0;
}

static void block_put(out_block *b, const char *p, size_t n)
{
    if (n > sizeof b->data - b->used) {
        block_flush(b);
        if (n > sizeof b->data) {
            fwrite(p, 1, n, b->file);
            return;
        }
    }
    memcpy(b->data + b->used, p, n);
    b->used += n;
}

VEBS_API int32_t vebs_obj_write(const vebs_mesh *mesh, const char *path, int32_t significant_digits)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(path);
    if (!check_digits(significant_digits))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "significant_digits must be 0 to 17, got %d",
                          significant_digits);
    vebs__atomic_file f;
    int32_t status = vebs__atomic_open(mesh->base.ctx, path, &f);
    if (status != VEBS_OK)
        return status;
    const vebs__topology *t = mesh->topo;
    fprintf(f.file, "# written by libvebs %d.%d.%d: %u vertices, %u faces\n", VEBS_VERSION_MAJOR,
            VEBS_VERSION_MINOR, VEBS_VERSION_PATCH, t->vertex_count, t->polygon_count);
    for (uint32_t v = 0; v < t->vertex_count; v++) {
        char line[2 + 3 * 32];
        size_t n = 2 + format_xyz(mesh->positions + 3 * (size_t)v, significant_digits, line + 2);
        line[0] = 'v', line[1] = ' ', line[n++] = '\n';
        fwrite(line, 1, n, f.file);
    }
    for (uint32_t p = 0; p < t->polygon_count; p++) {
        fputc('f', f.file);
        for (uint64_t k = t->polygon_offsets[p]; k < t->polygon_offsets[p + 1]; k++)
            fprintf(f.file, " %u", t->polygon_indices[k] + 1);
        fputc('\n', f.file);
    }
    return vebs__atomic_close(&f, status);
}

/* Re-emits `text` with each `v` line's three coordinates replaced. A line whose numbers already read
 * as the mesh's positions is copied as it is; otherwise the coordinates are rewritten and whatever
 * followed them (w, colours, comments) is kept. Line endings are kept as they were. */
static int32_t write_like(const double *p, uint32_t n, const char *text, size_t size, FILE *file, int digits,
                          const char *like_path)
{
    out_block block, *out = &block;
    out->file = file, out->used = 0;
    uint32_t v = 0;
    const char *cursor = text, *end = text + size;
    uint32_t line_number = 0;
    while (cursor < end) {
        const char *line_start = cursor;
        vebs__span s;
        vebs__next_line(&cursor, end, &s);
        line_number++;
        vebs__span probe = s;
        vebs__skip_blank(&probe);
        int is_vertex = probe.end - probe.p >= 2 && probe.p[0] == 'v' && (probe.p[1] == ' ' || probe.p[1] == '\t');
        if (!is_vertex) {
            block_put(out, line_start, (size_t)(cursor - line_start));
            continue;
        }
        if (v >= n)
            return vebs__fail(VEBS_ERROR_MISMATCH, "'%s' has more 'v' lines than the mesh's %u vertices (line %u)",
                              like_path, n, line_number);
        probe.p += 1;
        const char *numbers_start = probe.p;
        double xyz[3];
        for (int c = 0; c < 3; c++)
            if (vebs__parse_f64(&probe, &xyz[c]) != 0)
                return vebs__fail(VEBS_ERROR_PARSE, "%s: line %u: expected three coordinates", like_path,
                                  line_number);
        const double *q = p + 3 * (size_t)v++;
        if (xyz[0] == q[0] && xyz[1] == q[1] && xyz[2] == q[2]) {
            block_put(out, line_start, (size_t)(cursor - line_start));
            continue;
        }
        char numbers[1 + 3 * 32];
        numbers[0] = ' ';
        block_put(out, line_start, (size_t)(numbers_start - line_start));
        block_put(out, numbers, 1 + format_xyz(q, digits, numbers + 1));
        block_put(out, probe.p, (size_t)(cursor - probe.p)); /* the rest, with its line ending */
    }
    if (v != n)
        return vebs__fail(VEBS_ERROR_MISMATCH, "'%s' has %u 'v' lines, but the mesh has %u vertices", like_path, v, n);
    block_flush(out);
    return VEBS_OK;
}

VEBS_API int32_t vebs_obj_write_like(const vebs_mesh *mesh, const char *like_path, const char *out_path,
                                     int32_t significant_digits)
{
    vebs__clear_error();
    VEBS__CHECK_NULL(mesh);
    VEBS__CHECK_NULL(like_path);
    VEBS__CHECK_NULL(out_path);
    if (!check_digits(significant_digits))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "significant_digits must be 0 to 17, got %d",
                          significant_digits);
    vebs__text_file like;
    int32_t status = vebs__text_file_read(mesh->base.ctx, like_path, &like);
    if (status != VEBS_OK)
        return status;
    vebs__atomic_file f;
    status = vebs__atomic_open(mesh->base.ctx, out_path, &f);
    if (status == VEBS_OK)
        status = vebs__atomic_close(&f, write_like(mesh->positions, mesh->topo->vertex_count, like.text, like.size,
                                                   f.file, significant_digits, like_path));
    vebs__text_file_free(&like);
    return status;
}

typedef struct {
    vebs_context *ctx;
    const vebs__text_file *like;
    const char *like_path;
    const char *const *out_paths;
    const unsigned char *positions;
    uint32_t vertex_count;
    uint64_t shape_stride;
    uint32_t stride;
    int32_t type, digits;
    int32_t *status;
} write_like_job;

/* File i of vebs_obj_write_like_many: its positions imported (checked finite), then written as
 * vebs_obj_write_like writes them. */
static int32_t write_like_one(const write_like_job *j, uint32_t i)
{
    if (j->out_paths[i] == NULL)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "vebs_obj_write_like_many: out path %u is NULL", i);
    double *xyz = vebs__malloc_array(j->ctx, 3 * (size_t)j->vertex_count, sizeof *xyz);
    if (xyz == NULL)
        return vebs__out_of_memory("a file's positions");
    char name[64];
    snprintf(name, sizeof name, "positions of file %u", i);
    int32_t status = vebs__import_positions(j->positions + i * j->shape_stride, j->vertex_count, j->stride, j->type,
                                            xyz, name);
    vebs__atomic_file f;
    if (status == VEBS_OK)
        status = vebs__atomic_open(j->ctx, j->out_paths[i], &f);
    if (status == VEBS_OK)
        status = vebs__atomic_close(&f, write_like(xyz, j->vertex_count, j->like->text, j->like->size, f.file,
                                                   j->digits, j->like_path));
    vebs__free(j->ctx, xyz);
    return status;
}

static void write_like_range(void *arg, uint32_t begin, uint32_t end, uint32_t worker)
{
    const write_like_job *j = arg;
    (void)worker;
    for (uint32_t i = begin; i < end; i++)
        j->status[i] = write_like_one(j, i);
}

VEBS_API int32_t vebs_obj_write_like_many(vebs_context *ctx, const char *like_path, const char *const *out_paths,
                                          uint32_t path_count, const void *positions, uint32_t vertex_count,
                                          uint64_t shape_stride, uint32_t stride, int32_t type,
                                          int32_t significant_digits, uint32_t *failed_index)
{
    vebs__clear_error();
    if (failed_index)
        *failed_index = UINT32_MAX;
    VEBS__CHECK_NULL(like_path);
    if (path_count == 0)
        return VEBS_OK;
    VEBS__CHECK_NULL(out_paths);
    VEBS__CHECK_NULL(positions);
    if (!check_digits(significant_digits))
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT, "significant_digits must be 0 to 17, got %d",
                          significant_digits);
    int32_t status = vebs__check_positions(positions, vertex_count, stride, type, "positions");
    if (status != VEBS_OK)
        return status;
    uint64_t element = type == VEBS_TYPE_FLOAT32 ? 4 : 8;
    if (path_count > 1 && vertex_count > 0 && shape_stride < (uint64_t)(vertex_count - 1) * stride + 3 * element)
        return vebs__fail(VEBS_ERROR_INVALID_ARGUMENT,
                          "vebs_obj_write_like_many: the shape stride %llu bytes is smaller than one shape's %u "
                          "vertices",
                          (unsigned long long)shape_stride, vertex_count);
    ctx = vebs__context_or_default(ctx);
    vebs__text_file like;
    if ((status = vebs__text_file_read(ctx, like_path, &like)) != VEBS_OK)
        return status;
    int32_t *statuses = vebs__malloc_array(ctx, path_count, sizeof *statuses);
    if (statuses == NULL) {
        vebs__text_file_free(&like);
        return vebs__out_of_memory("the files' statuses");
    }
    write_like_job job = {ctx,          &like,  like_path, out_paths, positions, vertex_count, shape_stride,
                          stride,       type,   significant_digits, statuses};
    vebs__parallel_for(ctx, path_count, 1, write_like_range, &job);
    for (uint32_t i = 0; i < path_count && status == VEBS_OK; i++)
        if (statuses[i] < 0) {
            /* Written again here, for the message on the calling thread. */
            status = write_like_one(&job, i);
            if (status >= 0)
                status = statuses[i];
            if (failed_index)
                *failed_index = i;
        }
    vebs__free(ctx, statuses);
    vebs__text_file_free(&like);
    return status;
}
