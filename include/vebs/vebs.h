/*
 * libvebs: facial blendshape generation by deformation transfer with virtual-edge constraints.
 *
 * This header is the whole public API. It compiles as C99 and as C++. It declares no struct layout:
 * every object is an opaque handle, every call returns an int32_t status (0 success, negative error,
 * positive warning; the numbers below are pinned forever), and every array is passed as pointer +
 * count + byte stride + element type, so hosts written in C, C++, Python ctypes, C#, Rust or LuaJIT
 * call it without mirroring anything of ours.
 *
 * Ownership: inputs are copied; outputs go into caller buffers whose capacity is passed alongside.
 * A handle keeps the handles it was made from alive internally, so handles may be destroyed in any
 * order; vebs_*_destroy(NULL) does nothing.
 *
 * Threads: a context may be shared by threads once configured. Meshes, virtual-edge sets and
 * correspondences are immutable after they are built and may be read from any number of threads.
 * An assembled solver may be shared by threads that each call vebs_solver_solve at the same time;
 * setters and vebs_solver_assemble must not run concurrently with anything else on that solver.
 */
#ifndef VEBS_VEBS_H
#define VEBS_VEBS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------- */
/* Versions and exports                                                                            */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup versions Versions and exports
 * @{ */

#define VEBS_VERSION_MAJOR 1
#define VEBS_VERSION_MINOR 0
#define VEBS_VERSION_PATCH 0
/** MAJOR * 10000 + MINOR * 100 + PATCH. */
#define VEBS_VERSION_NUMBER (VEBS_VERSION_MAJOR * 10000 + VEBS_VERSION_MINOR * 100 + VEBS_VERSION_PATCH)

#if defined(_WIN32) && defined(VEBS_BUILDING_SHARED)
#define VEBS_API __declspec(dllexport)
#elif defined(_WIN32) && defined(VEBS_USING_SHARED)
#define VEBS_API __declspec(dllimport)
#elif defined(__GNUC__)
#define VEBS_API __attribute__((visibility("default")))
#else
#define VEBS_API
#endif

/** The library's VEBS_VERSION_NUMBER, to compare with the header a host was compiled against. */
VEBS_API int32_t vebs_version_number(void);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Status codes (pinned)                                                                           */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup status Status codes
 * @{ */

#define VEBS_OK 0
/* Warnings: the call did its work; the result is usable but something deserves a look. */
#define VEBS_WARNING_DEGENERATE 1        /**< some triangles were degenerate and left out */
#define VEBS_WARNING_NOT_CONVERGED 2     /**< an iteration stopped at its limit before its tolerance */
/* Errors: the call did nothing observable (outputs untouched or documented as undefined). */
#define VEBS_ERROR_INVALID_ARGUMENT (-1) /**< NULL pointer, bad count, stride, type or value */
#define VEBS_ERROR_OUT_OF_MEMORY (-2)    /**< an allocation failed */
#define VEBS_ERROR_PARSE (-3)            /**< a text file is malformed (the message names the line) */
#define VEBS_ERROR_IO (-4)               /**< a file could not be opened, read or written */
#define VEBS_ERROR_OUT_OF_RANGE (-5)     /**< an index refers past the end of an array */
#define VEBS_ERROR_NON_FINITE (-6)       /**< a coordinate or parameter is NaN or infinite */
#define VEBS_ERROR_EMPTY (-7)            /**< a mesh or set that must not be empty is */
#define VEBS_ERROR_TOO_LARGE (-8)        /**< counts whose products overflow the documented limits */
#define VEBS_ERROR_MISMATCH (-9)         /**< meshes or arrays that must agree (counts, topology) do not */
#define VEBS_ERROR_NOT_ASSEMBLED (-10)   /**< solve called before vebs_solver_assemble */
#define VEBS_ERROR_STALE (-11)           /**< a setting that enters the matrix changed since assembly */
#define VEBS_ERROR_NOT_POSITIVE_DEFINITE (-12) /**< the system matrix is singular or indefinite */
#define VEBS_ERROR_CANCELLED (-13)       /**< the progress callback asked to stop */
#define VEBS_ERROR_UNKNOWN_KEY (-14)     /**< a parameter or query key this handle does not have */
#define VEBS_ERROR_BUFFER_TOO_SMALL (-15) /**< an output capacity is smaller than the result */
#define VEBS_ERROR_NUMERICAL (-16)       /**< a computation produced NaN or infinity */
#define VEBS_ERROR_INTERNAL (-17)        /**< a bug in libvebs: please report it with the message */

/** A short constant name for a status code ("VEBS_ERROR_PARSE"); never NULL. */
VEBS_API const char *vebs_status_string(int32_t status);

/**
 * The message of the last failing call on this thread, in words a user can act on
 * ("triangle 1041 references vertex 90211, but the mesh has 26719 vertices").
 * Never NULL; "" when no call on this thread has failed. Valid until the thread's next vebs call.
 */
VEBS_API const char *vebs_last_error_message(void);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Element types of host arrays (pinned)                                                           */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup types Element types of host arrays
 * @{ */

#define VEBS_TYPE_FLOAT32 1 /**< three consecutive float per vertex, at the given byte stride */
#define VEBS_TYPE_FLOAT64 2 /**< three consecutive double per vertex, at the given byte stride */
#define VEBS_TYPE_UINT32 3  /**< indices */

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Context: what belongs to the host                                                               */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup context The context: what belongs to the host
 * @{ */

typedef struct vebs_context vebs_context;

/** Allocation hooks. They must behave like malloc/realloc/free; size 0 is never requested. */
typedef void *(*vebs_malloc_fn)(void *user, uint64_t size);
typedef void *(*vebs_realloc_fn)(void *user, void *pointer, uint64_t size);
typedef void (*vebs_free_fn)(void *user, void *pointer);

#define VEBS_LOG_ERROR 1
#define VEBS_LOG_WARNING 2
#define VEBS_LOG_INFO 3
#define VEBS_LOG_DEBUG 4
/** Log hook: `message` is valid only during the call. May be called from worker threads. */
typedef void (*vebs_log_fn)(void *user, int32_t level, const char *message);

#define VEBS_STAGE_DETECT 1
#define VEBS_STAGE_THIN 2
#define VEBS_STAGE_ASSEMBLE 3
#define VEBS_STAGE_SOLVE 4
#define VEBS_STAGE_CORRESPOND 5
#define VEBS_STAGE_RIG 6
#define VEBS_STAGE_RETARGET 7
#define VEBS_STAGE_INTERSECT 8
/**
 * Progress hook: `fraction` runs from 0 to 1 within `stage`. Returning nonzero cancels the running
 * call, which then returns VEBS_ERROR_CANCELLED. Called from the thread that made the call, with 0
 * first and 1 last in every call that reports progress and runs to its end.
 */
typedef int32_t (*vebs_progress_fn)(void *user, int32_t stage, double fraction);

/** Context parameters (pinned). */
#define VEBS_CONTEXT_THREADS 1   /**< i32: worker threads for parallel work; 0 = all cores (default 1) */
#define VEBS_CONTEXT_LOG_LEVEL 2 /**< i32: most verbose level passed to the log hook (default WARNING) */
/** Context queries (pinned). */
#define VEBS_CONTEXT_THREADS_IN_USE 3 /**< i32: the threads parallel work uses: VEBS_CONTEXT_THREADS, or for 0
                                           the cores online now (at most 256) */

/**
 * Creates a context with the default allocator (malloc), no log, no progress hook and one thread.
 * Functions that take a context accept NULL for a process-wide default context of that kind.
 */
VEBS_API int32_t vebs_context_create(vebs_context **out);
/** Sets the allocator. Must be called before any handle is made from this context. */
VEBS_API int32_t vebs_context_set_allocator(vebs_context *ctx, vebs_malloc_fn malloc_fn,
                                            vebs_realloc_fn realloc_fn, vebs_free_fn free_fn, void *user);
/** Sets the log hook (NULL: no log) and the `user` pointer passed back to it; messages up to
 * VEBS_CONTEXT_LOG_LEVEL reach it. */
VEBS_API int32_t vebs_context_set_log(vebs_context *ctx, vebs_log_fn log_fn, void *user);
/** Sets the progress hook (NULL: none) and the `user` pointer passed back to it. */
VEBS_API int32_t vebs_context_set_progress(vebs_context *ctx, vebs_progress_fn progress_fn, void *user);
/** Sets VEBS_CONTEXT_THREADS (0..256) or VEBS_CONTEXT_LOG_LEVEL (0..VEBS_LOG_DEBUG); a value outside
 * gives VEBS_ERROR_INVALID_ARGUMENT and keeps the old one, another key VEBS_ERROR_UNKNOWN_KEY. */
VEBS_API int32_t vebs_context_set_i32(vebs_context *ctx, int32_t key, int32_t value);
/** Reads VEBS_CONTEXT_THREADS, VEBS_CONTEXT_LOG_LEVEL or the query VEBS_CONTEXT_THREADS_IN_USE into `*value`. */
VEBS_API int32_t vebs_context_get_i32(const vebs_context *ctx, int32_t key, int32_t *value);
/** Inclusive bounds of a context parameter, as doubles: exactly the values vebs_context_set_i32 accepts. */
VEBS_API int32_t vebs_context_bounds_f64(int32_t key, double *min_value, double *max_value);
/** Releases the host's reference; the context lives on while handles made from it exist. */
VEBS_API void vebs_context_destroy(vebs_context *ctx);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Meshes                                                                                          */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup mesh Meshes
 * @{ */

typedef struct vebs_mesh vebs_mesh;

/** Limits: vertex, triangle and polygon-index counts are below 2^31. */
#define VEBS_MAX_ELEMENTS 0x7fffffffu

/**
 * Creates a triangle mesh.
 * `positions` must hold `vertex_count` vertices of `position_stride` bytes each, three coordinates of
 * `position_type` (VEBS_TYPE_FLOAT32 or _FLOAT64) at the start of each; all finite.
 * `triangles` holds `triangle_count` triangles, three uint32 vertex indices at the start of every
 * `triangle_stride` bytes (12 for a packed array). Degenerate and duplicate triangles, isolated vertices
 * and non-manifold edges are legal (see the queries). Inputs are copied.
 */
VEBS_API int32_t vebs_mesh_create(vebs_context *ctx, const void *positions, uint32_t vertex_count,
                                  uint32_t position_stride, int32_t position_type,
                                  const uint32_t *triangles, uint32_t triangle_count,
                                  uint32_t triangle_stride, vebs_mesh **out);

/**
 * Creates a mesh from polygons: `face_sizes[f]` (>= 3) vertices of face f, listed one after the other in
 * `indices` (`index_count` = sum of face sizes). Each polygon is triangulated as a fan from its first
 * vertex (topology only, so meshes that share a polygon list share a triangulation), and the polygon
 * list is kept for writing results back.
 */
VEBS_API int32_t vebs_mesh_create_polygons(vebs_context *ctx, const void *positions,
                                           uint32_t vertex_count, uint32_t position_stride,
                                           int32_t position_type, const uint32_t *face_sizes,
                                           uint32_t face_count, const uint32_t *indices,
                                           uint64_t index_count, vebs_mesh **out);

/** A mesh with the topology of `base` and new positions (a blendshape); shares the topology. */
VEBS_API int32_t vebs_mesh_with_positions(const vebs_mesh *base, const void *positions,
                                          uint32_t vertex_count, uint32_t position_stride,
                                          int32_t position_type, vebs_mesh **out);

/**
 * The sub-mesh on a set of vertices, given as `range_count` inclusive ranges [first, last] in
 * `ranges` (2 * range_count values). Triangles (and polygons) with all their vertices in the set are
 * kept; vertices keep their relative order. `old_index`, when not NULL, receives for each new vertex
 * its index in `mesh` (capacity `old_index_capacity`).
 */
VEBS_API int32_t vebs_mesh_subset(const vebs_mesh *mesh, const uint32_t *ranges, uint32_t range_count,
                                  uint32_t *old_index, uint32_t old_index_capacity, vebs_mesh **out);

/** Releases the host's reference; the mesh lives on while handles made from it exist. */
VEBS_API void vebs_mesh_destroy(vebs_mesh *mesh);

/** Mesh queries (pinned): integers through vebs_mesh_get_i64, lengths through vebs_mesh_get_f64. */
#define VEBS_MESH_VERTEX_COUNT 1
#define VEBS_MESH_TRIANGLE_COUNT 2
#define VEBS_MESH_POLYGON_COUNT 3          /**< faces as given (triangles for vebs_mesh_create) */
#define VEBS_MESH_POLYGON_INDEX_COUNT 4    /**< sum of polygon sizes */
#define VEBS_MESH_EDGE_COUNT 5             /**< distinct undirected edges */
#define VEBS_MESH_COMPONENT_COUNT 6        /**< connected components through edges (isolated vertices count) */
#define VEBS_MESH_DEGENERATE_TRIANGLE_COUNT 7 /**< area <= 1e-12 times the mean triangle area */
#define VEBS_MESH_DUPLICATE_TRIANGLE_COUNT 8  /**< triangles on the same vertex set as an earlier one */
#define VEBS_MESH_NONMANIFOLD_EDGE_COUNT 9 /**< edges shared by more than two triangles */
#define VEBS_MESH_ISOLATED_VERTEX_COUNT 10 /**< vertices in no triangle */
#define VEBS_MESH_BOUNDARY_EDGE_COUNT 11   /**< edges of exactly one triangle */
#define VEBS_MESH_MEAN_EDGE_LENGTH 32      /**< f64 */
#define VEBS_MESH_BOUNDING_DIAGONAL 33     /**< f64: length of the bounding box diagonal */

/** Reads an integer query (the counts above) into `*value`. */
VEBS_API int32_t vebs_mesh_get_i64(const vebs_mesh *mesh, int32_t key, int64_t *value);
/** Reads VEBS_MESH_MEAN_EDGE_LENGTH or VEBS_MESH_BOUNDING_DIAGONAL into `*value`. */
VEBS_API int32_t vebs_mesh_get_f64(const vebs_mesh *mesh, int32_t key, double *value);
/** Axis-aligned bounds: `min_xyz` and `max_xyz` receive three doubles each. */
VEBS_API int32_t vebs_mesh_bounds(const vebs_mesh *mesh, double *min_xyz, double *max_xyz);
/** Copies positions out, converting to `type`, `stride` bytes apart; `capacity` vertices fit. */
VEBS_API int32_t vebs_mesh_copy_positions(const vebs_mesh *mesh, void *out, uint32_t capacity,
                                          uint32_t stride, int32_t type);
/** Copies triangles (3 indices each, packed); `capacity` counts triangles. */
VEBS_API int32_t vebs_mesh_copy_triangles(const vebs_mesh *mesh, uint32_t *out, uint32_t capacity);
/** Copies polygon sizes (`size_capacity`) and indices (`index_capacity`). */
VEBS_API int32_t vebs_mesh_copy_polygons(const vebs_mesh *mesh, uint32_t *face_sizes,
                                         uint32_t size_capacity, uint32_t *indices,
                                         uint64_t index_capacity);
/** Copies the connected component id of every vertex (0-based, in order of lowest vertex). */
VEBS_API int32_t vebs_mesh_copy_components(const vebs_mesh *mesh, uint32_t *out, uint32_t capacity);
/** Copies the distinct edges (2 indices each, smaller first, sorted); `capacity` counts edges. */
VEBS_API int32_t vebs_mesh_copy_edges(const vebs_mesh *mesh, uint32_t *out, uint32_t capacity);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* OBJ files                                                                                       */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup obj OBJ files
 * @{ */

/**
 * Reads a Wavefront OBJ file: `v` positions and `f` polygons (v, v/vt, v//vn, v/vt/vn, negative
 * indices); `vt`, `vn`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p` and comments are accepted and
 * ignored by the mesh (vebs_obj_write_like keeps them). A malformed file gives VEBS_ERROR_PARSE with
 * the line number and what was expected.
 */
VEBS_API int32_t vebs_obj_read(vebs_context *ctx, const char *path, vebs_mesh **out);
/** As vebs_obj_read, from `size` bytes in memory. */
VEBS_API int32_t vebs_obj_read_memory(vebs_context *ctx, const void *data, uint64_t size,
                                      vebs_mesh **out);
/**
 * Reads the vertex positions of `path_count` OBJ files (the shapes of one mesh, say), several at once
 * on the context's threads, without building a mesh of each: file i's `vertex_count` positions go to
 * `out + i * out_shape_stride` bytes, `out_stride` bytes apart, as `out_type` (VEBS_TYPE_FLOAT32 or
 * _FLOAT64). Every file is checked as vebs_obj_read checks it.
 * - `paths` must hold `path_count` file names; every file must have exactly `vertex_count` `v` lines
 *   (VEBS_ERROR_MISMATCH otherwise).
 * - `out_shape_stride` must be at least one file's positions when `path_count` > 1.
 * Returns the status of the first file (in the order given) that failed, with its message, and its
 * index in `*failed_index` (if not NULL; UINT32_MAX when all were read); the other files' positions are
 * written either way. The context's allocator is called from its worker threads.
 */
VEBS_API int32_t vebs_obj_read_positions(vebs_context *ctx, const char *const *paths, uint32_t path_count,
                                         uint32_t vertex_count, void *out, uint64_t out_shape_stride,
                                         uint32_t out_stride, int32_t out_type, uint32_t *failed_index);
/**
 * Writes `mesh` as OBJ: its `v` lines and its polygons as `f` lines. `significant_digits` 1..17, or 0
 * for the shortest text that reads back to the same double.
 */
VEBS_API int32_t vebs_obj_write(const vebs_mesh *mesh, const char *path, int32_t significant_digits);
/**
 * Re-emits the OBJ file `like_path` (uv, normals, groups, materials, polygons, comments, line endings)
 * with only its `v` lines replaced by `mesh`'s positions; the vertex counts must agree. A position that
 * equals what its line reads as keeps its original text, so rewriting an unchanged mesh reproduces
 * the file byte for byte.
 */
VEBS_API int32_t vebs_obj_write_like(const vebs_mesh *mesh, const char *like_path,
                                     const char *out_path, int32_t significant_digits);
/**
 * As vebs_obj_write_like for `path_count` shapes at once, several files at a time on the context's
 * threads, `like_path` read once: shape i's `vertex_count` positions, at `positions + i *
 * shape_stride` bytes, `stride` bytes apart, of `type` (VEBS_TYPE_FLOAT32 or _FLOAT64), go to
 * `out_paths[i]`, each file byte for byte what vebs_obj_write_like writes for a mesh of them.
 * - `out_paths` must hold `path_count` file names; `like_path` must have `vertex_count` `v` lines.
 * - every position must be finite (VEBS_ERROR_NON_FINITE otherwise, and that file is not written).
 * Returns the status of the first file (in the order given) that failed, with its message, and its
 * index in `*failed_index` (if not NULL; UINT32_MAX when all were written); the other files are written
 * either way. The context's allocator is called from its worker threads.
 */
VEBS_API int32_t vebs_obj_write_like_many(vebs_context *ctx, const char *like_path, const char *const *out_paths,
                                          uint32_t path_count, const void *positions, uint32_t vertex_count,
                                          uint64_t shape_stride, uint32_t stride, int32_t type,
                                          int32_t significant_digits, uint32_t *failed_index);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Part labels                                                                                     */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup labels Part labels
 * @{ */

/**
 * Reads a label file: one integer per vertex, one per line; lines starting with '#' and blank lines
 * are skipped. With `out` NULL only counts (into `*count`); otherwise `capacity` labels fit in `out`.
 */
VEBS_API int32_t vebs_labels_read(vebs_context *ctx, const char *path, int32_t *out, uint32_t capacity,
                                  uint32_t *count);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Virtual edges                                                                                   */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup vedges Virtual edges
 * @{ */

typedef struct vebs_vedges vebs_vedges;

/** Virtual-edge parameters (pinned). */
#define VEBS_VE_TAU_D 1             /**< f64: Euclidean threshold, mesh units (> 0; default 1.5) */
#define VEBS_VE_TAU_F 2             /**< f64: geodesic / Euclidean ratio threshold (> 1; default 2) */
#define VEBS_VE_PER_VERTEX 3        /**< i32: most candidates kept per vertex, k (1..64; default 3) */
#define VEBS_VE_CROSS_COMPONENTS 4  /**< i32: 1 = pairs between connected components count (default 1) */
/** Virtual-edge queries (pinned). */
#define VEBS_VE_EDGE_COUNT 32       /**< i64: edges in the current set */
#define VEBS_VE_CANDIDATE_COUNT 33  /**< i64: edges found by detection, before thinning */
#define VEBS_VE_VERTEX_COUNT 34     /**< i64: vertices that are an endpoint of some edge */
#define VEBS_VE_THIN_RADIUS 35      /**< f64: spacing of the last thinning (0 = none) */

/**
 * Creates an empty virtual-edge set on `mesh` with default parameters (fill it with
 * vebs_vedges_detect). Keeps `mesh` alive; `*out` is released with vebs_vedges_destroy.
 */
VEBS_API int32_t vebs_vedges_create(vebs_context *ctx, const vebs_mesh *mesh, vebs_vedges **out);
/**
 * Builds a set from the host's own pairs (`pair_count` pairs of two uint32, packed; the first of each
 * pair is its anchor), kept in the order given. Each pair must join two distinct vertices of `mesh`
 * at distinct positions (VEBS_ERROR_OUT_OF_RANGE, VEBS_ERROR_INVALID_ARGUMENT otherwise, naming the
 * pair), and no unordered pair may be given twice. The set can be thinned like a detected one, every
 * partner of a vertex counting as its candidate. Keeps `mesh` alive.
 */
VEBS_API int32_t vebs_vedges_from_pairs(vebs_context *ctx, const vebs_mesh *mesh, const uint32_t *pairs,
                                        uint32_t pair_count, vebs_vedges **out);
/** Releases the host's reference (a solver using the set keeps its own). NULL does nothing. */
VEBS_API void vebs_vedges_destroy(vebs_vedges *ve);
/**
 * Sets a parameter (VEBS_VE_TAU_D, VEBS_VE_TAU_F as f64; VEBS_VE_PER_VERTEX,
 * VEBS_VE_CROSS_COMPONENTS as i32). A value outside the bounds gives VEBS_ERROR_INVALID_ARGUMENT (a
 * non-finite one VEBS_ERROR_NON_FINITE) and keeps the old value. Takes effect at the next detection.
 */
VEBS_API int32_t vebs_vedges_set_f64(vebs_vedges *ve, int32_t key, double value);
/** As vebs_vedges_set_f64, for the integer parameters VEBS_VE_PER_VERTEX (1..64) and
 * VEBS_VE_CROSS_COMPONENTS (0 or 1). */
VEBS_API int32_t vebs_vedges_set_i32(vebs_vedges *ve, int32_t key, int32_t value);
/** Reads a parameter, or the query VEBS_VE_THIN_RADIUS (f64). */
VEBS_API int32_t vebs_vedges_get_f64(const vebs_vedges *ve, int32_t key, double *value);
/** Reads VEBS_VE_PER_VERTEX or VEBS_VE_CROSS_COMPONENTS into `*value`. */
VEBS_API int32_t vebs_vedges_get_i32(const vebs_vedges *ve, int32_t key, int32_t *value);
/** The counts VEBS_VE_EDGE_COUNT, VEBS_VE_CANDIDATE_COUNT and VEBS_VE_VERTEX_COUNT. */
VEBS_API int32_t vebs_vedges_get_i64(const vebs_vedges *ve, int32_t key, int64_t *value);
/**
 * Inclusive bounds of a parameter (integer ones too, as doubles): exactly the values its setter
 * accepts, so VEBS_VE_TAU_D starts at the smallest positive double and VEBS_VE_TAU_F just above 1.
 */
VEBS_API int32_t vebs_vedges_bounds_f64(int32_t key, double *min_value, double *max_value);
/**
 * Restricts detection to vertices whose `mask` byte is nonzero (`count` = vertex count); both ends of
 * an edge must be in the mask. NULL clears the restriction.
 */
VEBS_API int32_t vebs_vedges_set_mask(vebs_vedges *ve, const uint8_t *mask, uint32_t count);
/** As vebs_vedges_set_mask, with `range_count` inclusive vertex ranges [first, last]. */
VEBS_API int32_t vebs_vedges_set_ranges(vebs_vedges *ve, const uint32_t *ranges, uint32_t range_count);
/**
 * Detects the virtual edges with the current parameters (see docs/virtual-edges.md), replacing the
 * set. Reports VEBS_STAGE_DETECT progress; on cancellation (VEBS_ERROR_CANCELLED) or any error the
 * previous set is kept. VEBS_ERROR_INVALID_ARGUMENT when the mesh spans more than the largest double.
 */
VEBS_API int32_t vebs_vedges_detect(vebs_vedges *ve);
/**
 * Thins the detected set to spacing `radius` (mesh units, >= 0): vertices in order of their shortest
 * candidate distance each keep their edges to non-excluded candidates, then exclude every vertex closer
 * than `radius` to them and to their partners (docs/virtual-edges.md). Always starts from the detected
 * set; 0 restores it. Edges from different anchors end at least `radius` apart. Reports
 * VEBS_STAGE_THIN progress; on cancellation the set is unchanged.
 */
VEBS_API int32_t vebs_vedges_thin(vebs_vedges *ve, double radius);
/** Copies the edges (anchor vertex first; 2 uint32 each); `capacity` counts edges. */
VEBS_API int32_t vebs_vedges_copy_pairs(const vebs_vedges *ve, uint32_t *out, uint32_t capacity);
/** Copies the rest lengths of the edges; `capacity` counts edges. */
VEBS_API int32_t vebs_vedges_copy_lengths(const vebs_vedges *ve, double *out, uint32_t capacity);
/** One byte per vertex: 1 where the vertex is an endpoint of an edge, else 0. */
VEBS_API int32_t vebs_vedges_copy_vertex_flags(const vebs_vedges *ve, uint8_t *out, uint32_t capacity);
/**
 * Counts the edges between label pairs: `labels` gives one label in [0, label_count) per vertex;
 * `counts` receives a label_count x label_count row-major table, counts[a * label_count + b] with a <= b
 * (the lower triangle is zero). NULL `labels` uses the connected component ids.
 */
VEBS_API int32_t vebs_vedges_count_by_label(const vebs_vedges *ve, const int32_t *labels,
                                            uint32_t vertex_count, uint32_t label_count,
                                            uint64_t *counts);
/**
 * tau_d from two vertices the user picks on either side of a thin region (the paper's workflow):
 * 1.25 times their distance. Both must be vertices of `mesh` at distinct positions.
 */
VEBS_API int32_t vebs_vedges_estimate_tau_d(const vebs_mesh *mesh, uint32_t vertex_a, uint32_t vertex_b,
                                            double *tau_d);
/**
 * tau_d from mesh scale and density alone: max(bounding-box diagonal / 32, 4 x mean edge length)
 * (docs/virtual-edges.md explains the rule; 1.485 on the ICT head, in centimetres).
 */
VEBS_API int32_t vebs_vedges_estimate_tau_d_auto(const vebs_mesh *mesh, double *tau_d);
/**
 * Writes the current edges as text: one "a b" pair per line (0-based, anchor first) after a header of
 * '#' comment lines holding the vertex count and the parameters. The file is replaced atomically.
 */
VEBS_API int32_t vebs_vedges_write(const vebs_vedges *ve, const char *path);
/**
 * Reads a file in vebs_vedges_write's format as a set of host pairs on `mesh` (as
 * vebs_vedges_from_pairs). Comment lines are skipped, except that a "# vertices N" line must match
 * the mesh (VEBS_ERROR_MISMATCH); a malformed line gives VEBS_ERROR_PARSE with its number.
 */
VEBS_API int32_t vebs_vedges_read(vebs_context *ctx, const vebs_mesh *mesh, const char *path,
                                  vebs_vedges **out);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Correspondence between source (template) and target triangles                                   */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup corr Correspondence
 * @{ */

typedef struct vebs_corr vebs_corr;

/**
 * Identity correspondence: source and target share topology (triangle t to triangle t; target vertex
 * v corresponds to source vertex v). Fails with VEBS_ERROR_MISMATCH when the triangle lists differ.
 * Keeps both meshes alive. Release with vebs_corr_destroy.
 */
VEBS_API int32_t vebs_corr_identity(vebs_context *ctx, const vebs_mesh *source_rest,
                                    const vebs_mesh *target_rest, vebs_corr **out);
/** Releases the host's reference; the correspondence lives on while solvers made from it exist.
 * NULL does nothing. */
VEBS_API void vebs_corr_destroy(vebs_corr *corr);
/**
 * A correspondence for a target with the source's vertices (same count, vertex v of one is vertex v of
 * the other) and its own triangles: the same polygons split along other diagonals, corner lists
 * started at another vertex, any other triangulation of the surface. Every target triangle is paired
 * with the source triangles that cover it (on the source rest: overlapping it by more than 1e-3 of the
 * smaller area in its plane, facing the same way); one that nothing covers gets the identity
 * deformation. VEBS_ERROR_MISMATCH when the vertex counts differ. Keeps both meshes alive.
 */
VEBS_API int32_t vebs_corr_from_vertices(vebs_context *ctx, const vebs_mesh *source_rest,
                                         const vebs_mesh *target_rest, vebs_corr **out);
/** Correspondence queries (pinned). */
#define VEBS_CORR_PAIR_COUNT 1 /**< i64: (source triangle, target triangle) pairs */
VEBS_API int32_t vebs_corr_get_i64(const vebs_corr *corr, int32_t key, int64_t *value);
/**
 * Copies the pairs (source triangle, target triangle; 2 uint32 each); `capacity` counts pairs. A source
 * of 0xffffffff asks for the identity deformation on its target triangle (a triangle nothing matched).
 */
VEBS_API int32_t vebs_corr_copy_pairs(const vebs_corr *corr, uint32_t *out, uint32_t capacity);

/* Marker correspondence for targets of another topology (Sumner and Popovic 2004, section 5; see
 * docs/correspondence.md): the source rest mesh is deformed onto the target with the markers as hard
 * constraints, then triangle pairs and per-vertex corresponding points are read off the fit. */

typedef struct vebs_corr_options vebs_corr_options;

/** Options of vebs_corr_from_markers (pinned keys; real values through vebs_corr_options_set_f64). */
#define VEBS_CORR_OPTION_W_SMOOTH 1           /**< f64: w_S, smoothness weight ([1e-12, 1e12]; default 1) */
#define VEBS_CORR_OPTION_W_IDENTITY 2         /**< f64: w_I, identity weight ([1e-12, 1e12]; default 0.001) */
#define VEBS_CORR_OPTION_CUTOFF 3             /**< f64: closest points farther than this (mesh units) are
                                                   rejected; 0 = no cut-off (default) */
#define VEBS_CORR_OPTION_CENTROID_THRESHOLD 4 /**< f64: triangle pairs need centroids closer than this (mesh
                                                   units); 0 = 2 x the larger mean edge length of fitted
                                                   source and target (default) */
#define VEBS_CORR_OPTION_ALIGN 5              /**< f64: 1 starts the fit from the source rest moved onto the
                                                   target by the markers' similarity (scale, rotation,
                                                   translation; vebs_similarity_estimate), so that the fit
                                                   does not depend on the target's units and pose; 0 (default)
                                                   from the source as it is */

/** Creates options with the defaults above and the closeness schedule w_C = 1, 50, 500, 5000. */
VEBS_API int32_t vebs_corr_options_create(vebs_context *ctx, vebs_corr_options **out);
/** Releases the options (a correspondence made with them keeps no reference). NULL does nothing. */
VEBS_API void vebs_corr_options_destroy(vebs_corr_options *options);
/** Sets an option: finite (else VEBS_ERROR_NON_FINITE) and within vebs_corr_options_bounds_f64 (else
 * VEBS_ERROR_INVALID_ARGUMENT); on failure the old value is kept. */
VEBS_API int32_t vebs_corr_options_set_f64(vebs_corr_options *options, int32_t key, double value);
/** Reads an option into `*value`. */
VEBS_API int32_t vebs_corr_options_get_f64(const vebs_corr_options *options, int32_t key, double *value);
/** Inclusive bounds of an option. */
VEBS_API int32_t vebs_corr_options_bounds_f64(int32_t key, double *min_value, double *max_value);
/**
 * Sets the closeness schedule: after a first solve without E_C, one solve per weight, in order
 * (`count` 0..64 weights in (0, 1e12]; 0 weights: the markers-only solve). Copied.
 */
VEBS_API int32_t vebs_corr_options_set_schedule(vebs_corr_options *options, const double *weights,
                                                uint32_t count);
/** Copies the schedule: `*count` receives its length; `out` (NULL to query the length) holds `capacity`. */
VEBS_API int32_t vebs_corr_options_copy_schedule(const vebs_corr_options *options, double *out,
                                                 uint32_t capacity, uint32_t *count);

/**
 * Marker correspondence: deforms `source_rest` onto `target_rest` (minimising w_S E_S + w_I E_I + w_C E_C
 * with the markers as hard constraints, w_C raised along the schedule), then pairs every source and every
 * target triangle with its closest compatible partner (centroids within the threshold, normals within
 * 90 degrees); target triangles left without a pair get the identity deformation. Every target vertex
 * corresponds to its closest point on the fitted source.
 * `markers` holds `marker_count` pairs (source vertex, target vertex), 2 uint32 each; a source vertex may
 * appear in several pairs only with the same target vertex. Every connected part of the source needs a
 * marker (cut unmarked parts off with vebs_mesh_subset). `options` NULL uses the defaults.
 * Keeps both meshes alive. Reports progress in VEBS_STAGE_CORRESPOND. Release with vebs_corr_destroy.
 */
VEBS_API int32_t vebs_corr_from_markers(vebs_context *ctx, const vebs_mesh *source_rest,
                                        const vebs_mesh *target_rest, const uint32_t *markers,
                                        uint32_t marker_count, const vebs_corr_options *options,
                                        vebs_corr **out);
/**
 * A correspondence from the host's own triangle pairs (`pair_count` pairs (source triangle, target
 * triangle), 2 uint32 each; repeats are dropped). Target triangles in no pair get the identity
 * deformation. Target vertex v corresponds to its closest point on the source triangles paired with the
 * triangles at v (rest positions), or on the whole source when those have no pair.
 */
VEBS_API int32_t vebs_corr_from_pairs(vebs_context *ctx, const vebs_mesh *source_rest,
                                      const vebs_mesh *target_rest, const uint32_t *pairs,
                                      uint32_t pair_count, vebs_corr **out);
/**
 * Reads a marker file: one pair `source_vertex target_vertex` (0-based) per line, '#' to the end of a
 * line is a comment, blank lines are skipped. With `out` NULL only counts (into `*count`); otherwise
 * `capacity` pairs (2 uint32 each) fit in `out`. VEBS_ERROR_PARSE names the line.
 */
VEBS_API int32_t vebs_markers_read(vebs_context *ctx, const char *path, uint32_t *out, uint32_t capacity,
                                   uint32_t *count);

/** Further correspondence queries (pinned): i64 through vebs_corr_get_i64, f64 through vebs_corr_get_f64.
 * Those marked [fit] need a marker correspondence (others give VEBS_ERROR_INVALID_ARGUMENT). */
#define VEBS_CORR_IDENTITY_PAIR_COUNT 2   /**< i64: target triangles matched by nothing (identity pairs) */
#define VEBS_CORR_MATCHED_VERTEX_COUNT 32 /**< i64 [fit]: source vertices with a valid closest target point
                                               in the last solve */
#define VEBS_CORR_STEP_COUNT 33           /**< i64 [fit]: solves (1 + schedule length) */
#define VEBS_CORR_FACTORIZATION_COUNT 34  /**< i64 [fit]: numeric factorizations (a solve whose w_C and
                                               valid vertices equal the previous one's reuses the factor) */
#define VEBS_CORR_FIT_MEAN_DISTANCE 40    /**< f64 [fit]: mean distance, fitted source vertices to the
                                               target surface */
#define VEBS_CORR_FIT_RMS_DISTANCE 41     /**< f64 [fit]: their root mean square */
#define VEBS_CORR_FIT_MAX_DISTANCE 42     /**< f64 [fit]: their maximum */
#define VEBS_CORR_TARGET_MEAN_DISTANCE 43 /**< f64 [fit]: mean distance, target vertices to their
                                               corresponding points on the fitted source */
#define VEBS_CORR_TARGET_MAX_DISTANCE 44  /**< f64 [fit]: their maximum */
#define VEBS_CORR_CENTROID_THRESHOLD 45   /**< f64 [fit]: the centroid threshold the pairs used */
VEBS_API int32_t vebs_corr_get_f64(const vebs_corr *corr, int32_t key, double *value);
/**
 * Copies every target vertex's corresponding source point: three source vertices (`vertices`) and their
 * barycentric weights (`weights`) per target vertex; `capacity` counts target vertices.
 */
VEBS_API int32_t vebs_corr_copy_vertex_points(const vebs_corr *corr, uint32_t *vertices, double *weights,
                                              uint32_t capacity);
/** The fitted source (source topology, fitted positions) [fit]: a new reference for vebs_mesh_destroy. */
VEBS_API int32_t vebs_corr_fitted_source(const vebs_corr *corr, vebs_mesh **out);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Solver: deformation transfer with virtual-edge energy                                           */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup solver The transfer solver
 * @{ */

typedef struct vebs_solver vebs_solver;

/** Virtual-edge target modes (pinned); see docs/energy.md. */
#define VEBS_VE_MODE_GRADIENT 1
#define VEBS_VE_MODE_SOURCE_RELATIVE 2
#define VEBS_VE_MODE_CLOSING_RELATIVE 3
#define VEBS_VE_MODE_ONE_SIDED 4 /**< plain transfer, corrected only where a gap closes beyond its floor */

/** Solver parameters (pinned). Marked [matrix] when a change makes an assembled solver stale. */
#define VEBS_SOLVER_ALPHA 1   /**< f64 [matrix]: virtual-edge weight (>= 0; default 1) */
#define VEBS_SOLVER_EPS 2     /**< f64 [matrix]: anchor weight (>= 0; default 1e-3) */
#define VEBS_SOLVER_VE_MODE 3 /**< i32: VEBS_VE_MODE_* (default CLOSING_RELATIVE) */
#define VEBS_SOLVER_ALIGN 4   /**< i32 [matrix]: VEBS_ALIGN_* (default AUTO): solve in the source's frame */
#define VEBS_SOLVER_VE_FLOOR 5 /**< f64: ONE_SIDED's floor, a fraction in [0, 1] of the source's relative gap
                                    (default 0.8) */
/** Alignment modes (pinned): NONE solves on the target as given; ALWAYS maps the target into the
 * source's frame by the similarity estimated at creation, solves there, and maps every result back;
 * AUTO does as ALWAYS when the estimate is clearly away from the identity (a scale outside
 * 1 +- 0.05, a rotation above 5 degrees, or the points' centroid moved by more than 5% of the
 * target's bounding-box diagonal) and as NONE otherwise (a different person of the template's model
 * in its pose and units): see VEBS_SOLVER_ALIGNED and docs/energy.md, "Units and pose". */
#define VEBS_ALIGN_NONE 0
#define VEBS_ALIGN_AUTO 1
#define VEBS_ALIGN_ALWAYS 2
/** Solver queries (pinned). */
#define VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT 32 /**< i64: target triangles left out of the transfer term */
#define VEBS_SOLVER_VEDGE_COUNT 33               /**< i64: virtual edges in the system (as given, before
                                                      the first assembly) */
#define VEBS_SOLVER_UNKNOWN_COUNT 34             /**< i64: rows of the factorized matrix */
#define VEBS_SOLVER_NONZERO_COUNT 35             /**< i64: nonzeros of the factor */
#define VEBS_SOLVER_ASSEMBLED 36                 /**< i32: 1 when assembled and not stale */
#define VEBS_SOLVER_ALIGNED 37                   /**< i32: 1 when the solver works in the source's frame
                                                      (the estimate applied), 0 on the target as given */
#define VEBS_SOLVER_ALIGN_SCALE 40               /**< f64: estimated scale s (target units per source unit) */
#define VEBS_SOLVER_ALIGN_ANGLE 41               /**< f64: estimated rotation angle of R, degrees [0, 180] */
#define VEBS_SOLVER_ALIGN_TX 42                  /**< f64: estimated translation t, x (target units) */
#define VEBS_SOLVER_ALIGN_TY 43                  /**< f64: estimated translation t, y */
#define VEBS_SOLVER_ALIGN_TZ 44                  /**< f64: estimated translation t, z */

/**
 * Creates a solver for transferring deformations of `source_rest` onto `target_rest` through `corr`
 * (which must be made from these two meshes, or meshes equal to them). Keeps all three alive.
 * Target triangles whose rest area is at most 1e-12 times the mean (or whose only source partners
 * are such) are left out of the transfer term: see VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT.
 * Defaults: alpha 1, eps 1e-3, CLOSING_RELATIVE, VEBS_ALIGN_AUTO, no virtual edges, no pins.
 * Estimates the similarity x = s R p + t from every target vertex x and its corresponding source point
 * p (vebs_similarity_estimate, all weights 1); when it is applied (VEBS_ALIGN_ALWAYS, or VEBS_ALIGN_AUTO
 * with an estimate clearly away from the identity: VEBS_SOLVER_ALIGNED) the transfer is solved on the
 * target mapped into the source's frame and every result (and given pin or gradient) is converted, so
 * results are in the target's own frame and units. When the estimate fails (a mirrored target, points
 * on a line) the solver is still made and vebs_solver_assemble reports the failure unless
 * VEBS_ALIGN_NONE.
 */
VEBS_API int32_t vebs_solver_create(vebs_context *ctx, const vebs_mesh *source_rest,
                                    const vebs_mesh *target_rest, const vebs_corr *corr,
                                    vebs_solver **out);
/** Releases the host's reference; the solver lives on while a rig made on it exists. NULL does
 * nothing. */
VEBS_API void vebs_solver_destroy(vebs_solver *solver);
/** Sets a parameter; a [matrix] parameter set to a different value makes an assembled solver stale. */
VEBS_API int32_t vebs_solver_set_f64(vebs_solver *solver, int32_t key, double value);
/** Sets VEBS_SOLVER_VE_MODE (a VEBS_VE_MODE_*; the mode enters the right-hand side only, so an
 * assembled solver stays assembled, except that ONE_SIDED needs a second factor, the matrix without
 * virtual edges: switching an assembled solver with virtual edges to it from another mode makes it
 * stale) or VEBS_SOLVER_ALIGN (a VEBS_ALIGN_*; a change makes the solver not assembled). */
VEBS_API int32_t vebs_solver_set_i32(vebs_solver *solver, int32_t key, int32_t value);
/** Reads VEBS_SOLVER_ALPHA, VEBS_SOLVER_EPS, VEBS_SOLVER_VE_FLOOR or an alignment query
 * (VEBS_SOLVER_ALIGN_SCALE to VEBS_SOLVER_ALIGN_TZ: the estimate, whichever VEBS_SOLVER_ALIGN is) into
 * `*value`. */
VEBS_API int32_t vebs_solver_get_f64(const vebs_solver *solver, int32_t key, double *value);
/** Reads VEBS_SOLVER_VE_MODE, VEBS_SOLVER_ALIGN or the query VEBS_SOLVER_ASSEMBLED or
 * VEBS_SOLVER_ALIGNED into `*value`. */
VEBS_API int32_t vebs_solver_get_i32(const vebs_solver *solver, int32_t key, int32_t *value);
/** Reads a count query (VEBS_SOLVER_DEGENERATE_TRIANGLE_COUNT .. VEBS_SOLVER_NONZERO_COUNT) into
 * `*value`; the system's counts are 0 before the first assembly. */
VEBS_API int32_t vebs_solver_get_i64(const vebs_solver *solver, int32_t key, int64_t *value);
/** Inclusive bounds of a real parameter (VEBS_SOLVER_ALPHA, VEBS_SOLVER_EPS, VEBS_SOLVER_VE_FLOOR). */
VEBS_API int32_t vebs_solver_bounds_f64(int32_t key, double *min_value, double *max_value);
/**
 * Uses the current edges of `ve` (made on a mesh of the target rest's topology; e0 is measured on the
 * target rest), or none when NULL. The edges are copied now: later changes to `ve` do not reach the
 * solver. Edges shorter than 1e-9 times the mean target edge length are left out. [matrix]
 */
VEBS_API int32_t vebs_solver_set_vedges(vebs_solver *solver, const vebs_vedges *ve);
/**
 * Pins `count` distinct target vertices (eliminated from the system; their positions are given per
 * solve, by default the rest position plus the displacement of the corresponding source point).
 * `count` 0 removes the pins. [matrix]
 */
VEBS_API int32_t vebs_solver_set_pins(vebs_solver *solver, const uint32_t *vertices, uint32_t count);
/**
 * Builds the normal equations and factorizes them (CHOLMOD AMD analyse + supernodal factorize).
 * Returns VEBS_WARNING_DEGENERATE (assembled) when some target triangles were left out,
 * VEBS_ERROR_EMPTY when all of them were, VEBS_ERROR_NOT_POSITIVE_DEFINITE when eps is 0 and
 * some connected part of the target has no pin, and the alignment estimate's failure (a mirrored
 * target, points on a line: VEBS_ERROR_INVALID_ARGUMENT; see vebs_solver_create) unless
 * VEBS_SOLVER_ALIGN is VEBS_ALIGN_NONE.
 * Reports progress in VEBS_STAGE_ASSEMBLE. On failure a previous assembly stays in force.
 */
VEBS_API int32_t vebs_solver_assemble(vebs_solver *solver);
/**
 * Copies the similarity estimated at creation into `out` (`capacity` >= 13 doubles): the scale s, the
 * rotation R (9, row-major) and the translation t (3), with target = s R source + t. Returns the
 * estimate's failure (the identity is copied) when it had one.
 */
VEBS_API int32_t vebs_solver_copy_alignment(const vebs_solver *solver, double *out, uint32_t capacity);
/**
 * Copies the target rest in the frame the solver works in (the host's target mapped by the inverse of
 * the alignment when VEBS_SOLVER_ALIGNED; the target as given otherwise) into `out`
 * (`capacity` vertices, `stride` bytes apart, `type`). Virtual edges detected on a mesh with these
 * positions do not depend on the target's units and pose; vebs_solver_set_vedges takes them as they
 * are (the topology is the target's).
 */
VEBS_API int32_t vebs_solver_copy_working_target(const vebs_solver *solver, void *out, uint32_t capacity,
                                                 uint32_t stride, int32_t type);
/**
 * Estimates the similarity that maps `from` onto `to` best: scale s > 0, proper rotation R and
 * translation t minimising sum_i w_i |to_i - (s R from_i + t)|^2 in closed form (Horn's quaternions,
 * Umeyama's scale). `from` and `to` hold `count` packed xyz doubles each; `weights` holds `count`
 * finite weights >= 0, or is NULL for all 1. Writes s, R (9, row-major) and t (3) to `out` (13 doubles).
 * VEBS_ERROR_INVALID_ARGUMENT for fewer than 3 weighted points, points that coincide or lie on one
 * line, and a mirror (the message names the axis of `to` to flip); VEBS_ERROR_NON_FINITE for NaN/Inf.
 */
VEBS_API int32_t vebs_similarity_estimate(const double *from, const double *to, const double *weights,
                                          uint32_t count, double *out);
/**
 * Copies one byte per target triangle (`capacity` bytes fit): 1 where the triangle is left out of the
 * transfer term (degenerate rest frame, or no valid source partner), else 0.
 */
VEBS_API int32_t vebs_solver_copy_triangle_flags(const vebs_solver *solver, uint8_t *out,
                                                 uint32_t capacity);
/**
 * Transfers one source pose: `source_positions` holds the deformed source vertices (the source rest's
 * vertex count, `source_stride` bytes apart, `source_type`); the target vertices go to `out`
 * (`out_capacity` vertices, `out_stride` bytes apart, `out_type`). `pin_positions`: NULL for the
 * default pin values, or 3 doubles per pinned vertex in the order given to vebs_solver_set_pins.
 * Returns VEBS_ERROR_NOT_ASSEMBLED / VEBS_ERROR_STALE before a (fresh) assembly, and
 * VEBS_ERROR_NUMERICAL if a result coordinate would not be finite (`out` is then undefined).
 * Thread-safe on an assembled solver. The solver keeps the buffers of its last single solve and of its
 * last batch for the next call of the same kind (on the 26,719-vertex ICT head about 20 MB a chunk of
 * a batch, two chunks), so that repeated calls allocate nothing; a call made while another holds them
 * allocates its own. Assembly, a change of VEBS_SOLVER_ALIGN and vebs_solver_destroy free them.
 */
VEBS_API int32_t vebs_solver_solve(const vebs_solver *solver, const void *source_positions,
                                   uint32_t source_count, uint32_t source_stride, int32_t source_type,
                                   const double *pin_positions, void *out, uint32_t out_capacity,
                                   uint32_t out_stride, int32_t out_type);
/**
 * Transfers `shape_count` poses at once (multi-right-hand-side solves, up to 32 shapes per
 * factor pass). Pose s starts at byte s * `source_shape_stride` of `source_positions`, its vertices
 * `source_stride` bytes apart; result s at byte s * `out_shape_stride` of `out` (results must not
 * overlap). `pin_positions`: NULL, or 3 doubles per pin per shape. Reports progress in
 * VEBS_STAGE_SOLVE and may be cancelled; on an error the contents of `out` are undefined.
 */
VEBS_API int32_t vebs_solver_solve_batch(const vebs_solver *solver, uint32_t shape_count,
                                         const void *source_positions, uint32_t source_count,
                                         uint64_t source_shape_stride, uint32_t source_stride,
                                         int32_t source_type, const double *pin_positions, void *out,
                                         uint32_t out_capacity, uint64_t out_shape_stride,
                                         uint32_t out_stride, int32_t out_type);
/**
 * As vebs_solver_solve_batch, with given per-triangle gradients in place of the source's deformation
 * gradients in the transfer term (for methods that refine gradients, such as example-based rigging):
 * `gradients` holds, for each of the `shape_count` shapes, `triangle_count` (the target's triangle
 * count) row-major 3x3 matrices, 9 doubles each, shape after shape. A target triangle with k pairs
 * weighs its gradient k times, as in the transfer. The source positions still give the anchor's
 * displacement and the virtual edges' targets (the gradient mode averages the given gradients).
 */
VEBS_API int32_t vebs_solver_solve_gradients(const vebs_solver *solver, uint32_t shape_count,
                                             const double *gradients, uint32_t triangle_count,
                                             const void *source_positions, uint32_t source_count,
                                             uint64_t source_shape_stride, uint32_t source_stride,
                                             int32_t source_type, const double *pin_positions,
                                             void *out, uint32_t out_capacity,
                                             uint64_t out_shape_stride, uint32_t out_stride,
                                             int32_t out_type);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* glTF export: the target with one morph target per blendshape, as a GLB file engines import      */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup gltf glTF export
 * @{ */

typedef struct vebs_gltf vebs_gltf;

/** glTF parameters and queries (pinned). */
#define VEBS_GLTF_NORMALS 1      /**< i32: 1 = write area-weighted vertex normals for the base and NORMAL
                                      deltas per morph target (default 0); set before the first morph */
#define VEBS_GLTF_UNIT_SCALE 2   /**< f64: metres per unit of the base mesh's coordinates, in [1e-9, 1e9]
                                      (default 1; 0.01 for centimetres): glTF is in metres, so positions and
                                      deltas are written times this; set before the first morph */
#define VEBS_GLTF_SPARSE 3       /**< i32: 1 = sparse morph accessors: a morph target stores only the
                                      vertices that move (more than VEBS_GLTF_SPARSE_TOLERANCE), its normals
                                      only where a vertex or a neighbour moves, when that is smaller than
                                      dense (default 0) */
#define VEBS_GLTF_SPARSE_TOLERANCE 4 /**< f64: metres, in [0, 1]: with VEBS_GLTF_SPARSE, a vertex whose
                                          delta is at most this in every coordinate is written as still
                                          (delta 0) (default 0: only exactly still vertices) */
#define VEBS_GLTF_QUANTIZE 5     /**< i32: 1 = KHR_mesh_quantization (an extension the file then requires):
                                      morph POSITION deltas as normalized int16 and NORMAL deltas as
                                      normalized int8, in units of the node's scale S (the largest
                                      |coordinate| of the base and the deltas, in metres), the base's POSITION
                                      as float divided by S; a delta rounds to the nearest S / 32767
                                      (default 0) */
#define VEBS_GLTF_MORPH_COUNT 32 /**< i32 (query): morph targets added */
#define VEBS_GLTF_VERTEX_COUNT 33 /**< i32 (query): vertices written: the base's, or more after
                                       vebs_gltf_set_texcoords splits vertices at uv seams */

/**
 * Creates a GLB builder on `base` (the target's neutral mesh): one node and one mesh named `name`
 * (NULL for "vebs"; valid UTF-8) whose triangles are `base`'s, in the library's order (polygons are
 * triangulated as in vebs_mesh_create_polygons, so triangle indices of a report refer to the file's).
 * Coordinates must fit in float. Keeps `base` alive. Release with vebs_gltf_destroy.
 */
VEBS_API int32_t vebs_gltf_create(vebs_context *ctx, const vebs_mesh *base, const char *name,
                                  vebs_gltf **out);
/** Releases the builder and its reference to the base mesh. NULL does nothing. */
VEBS_API void vebs_gltf_destroy(vebs_gltf *gltf);
/** Sets VEBS_GLTF_NORMALS, VEBS_GLTF_SPARSE or VEBS_GLTF_QUANTIZE (each 0 or 1); changing the
 * normals after the first morph target gives VEBS_ERROR_INVALID_ARGUMENT (sparseness and quantization
 * apply when the file is written). */
VEBS_API int32_t vebs_gltf_set_i32(vebs_gltf *gltf, int32_t key, int32_t value);
/** Reads VEBS_GLTF_NORMALS, VEBS_GLTF_SPARSE or the queries VEBS_GLTF_MORPH_COUNT and
 * VEBS_GLTF_VERTEX_COUNT into `*value`. */
VEBS_API int32_t vebs_gltf_get_i32(const vebs_gltf *gltf, int32_t key, int32_t *value);
/** Sets VEBS_GLTF_UNIT_SCALE or VEBS_GLTF_SPARSE_TOLERANCE; a value outside the key's range gives
 * VEBS_ERROR_INVALID_ARGUMENT, a new unit after the first morph target likewise. */
VEBS_API int32_t vebs_gltf_set_f64(vebs_gltf *gltf, int32_t key, double value);
/** Reads VEBS_GLTF_UNIT_SCALE or VEBS_GLTF_SPARSE_TOLERANCE into `*value`. */
VEBS_API int32_t vebs_gltf_get_f64(const vebs_gltf *gltf, int32_t key, double *value);
/**
 * Writes TEXCOORD_0: `uvs` holds `uv_count` (u, v) pairs, packed doubles, as an OBJ's `vt` (v up; the
 * file gets glTF's 1 - v); `corner_uvs` gives, per polygon corner of the base mesh in its order (the
 * order of the polygons and their vertices given to vebs_mesh_create_polygons), the index of its uv.
 * `corner_count` must be the base's number of polygon corners, each index < `uv_count`, each uv finite.
 * A vertex whose corners use different uvs (a seam) is written once per uv, with the same position,
 * normal and morph deltas (vebs_gltf_copy_vertex_map tells which vertex each written one is).
 * `uv_count` and `corner_count` 0 remove the texture coordinates. Inputs are copied.
 */
VEBS_API int32_t vebs_gltf_set_texcoords(vebs_gltf *gltf, const double *uvs, uint32_t uv_count,
                                         const uint32_t *corner_uvs, uint64_t corner_count);
/**
 * vebs_gltf_set_texcoords with the `vt` of the OBJ file at `obj_path`, the file the base mesh was read
 * from (its faces must be the base's, corner by corner; every corner must name its `vt`).
 * VEBS_ERROR_EMPTY when the file has no `vt`.
 */
VEBS_API int32_t vebs_gltf_set_texcoords_obj(vebs_gltf *gltf, const char *obj_path);
/**
 * Copies, for each written vertex, the index of the base mesh vertex it is a copy of into `out`
 * (`capacity` elements, at least VEBS_GLTF_VERTEX_COUNT; VEBS_ERROR_BUFFER_TOO_SMALL otherwise):
 * the identity without texture coordinates.
 */
VEBS_API int32_t vebs_gltf_copy_vertex_map(const vebs_gltf *gltf, uint32_t *out, uint32_t capacity);
/**
 * Adds a morph target: its POSITION deltas are `positions` minus the base's, taken in double and
 * stored as float, with the per-coordinate min/max the spec requires; names go in
 * mesh.extras.targetNames in the order added.
 * `name` must be non-empty valid UTF-8 and differ from the names added before. `positions` must hold
 * the base's vertex count (`count`) vertices of `stride` bytes, three coordinates of `type`
 * (VEBS_TYPE_FLOAT32 or _FLOAT64) at the start of each, all finite. Inputs are copied.
 * Fails with VEBS_ERROR_MISMATCH once an animation is set (add every morph target first).
 */
VEBS_API int32_t vebs_gltf_add_morph(vebs_gltf *gltf, const char *name, const void *positions,
                                     uint32_t count, uint32_t stride, int32_t type);
/**
 * Adds a second node with a mesh of one primitive in LINES mode on the base's vertices (and the same
 * morph targets, driven by the animation too), for
 * example the virtual edges of vebs_vedges_copy_pairs: `pair_count` pairs of two vertex indices,
 * packed, each pair two different vertices. `name` (non-empty UTF-8) goes in the primitive's
 * extras.name. A later call replaces the lines; `pair_count` 0 removes them.
 */
VEBS_API int32_t vebs_gltf_set_lines(vebs_gltf *gltf, const char *name, const uint32_t *pairs,
                                     uint32_t pair_count);
/**
 * Sets an animation `name` of the morph target weights (LINEAR sampler on the node's "weights"):
 * `times` holds `frame_count` seconds, the first >= 0, strictly increasing as floats; `weights` holds
 * `frame_count` * `weights_per_frame` values, frame after frame, and `weights_per_frame` must equal
 * the number of morph targets added. A later call replaces the animation; `frame_count` 0 removes it.
 */
VEBS_API int32_t vebs_gltf_set_animation(vebs_gltf *gltf, const char *name, const double *times,
                                         uint32_t frame_count, const double *weights,
                                         uint32_t weights_per_frame);
/** Writes the GLB file to `path` (through a temporary file, so a failed write leaves no file). */
VEBS_API int32_t vebs_gltf_write(const vebs_gltf *gltf, const char *path);
/**
 * Writes the GLB file into `out` (`capacity` bytes). `*size` always receives the file's size: call
 * with `out` NULL and `capacity` 0 to query it; VEBS_ERROR_BUFFER_TOO_SMALL when it does not fit.
 */
VEBS_API int32_t vebs_gltf_write_memory(const vebs_gltf *gltf, void *out, uint64_t capacity,
                                        uint64_t *size);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* glTF import: a character or template file read, its mesh as a vebs_mesh, the file written again */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup gltf_file glTF import and rewrite
 * A glTF 2.0 file read whole (docs/gltf.md, "Reading glTF"): .glb, or .gltf with its buffers in files
 * beside it (relative URIs only) or in data: URIs. A mesh of it is read as a vebs_mesh of its triangle
 * primitives in mesh-local coordinates (node transforms are not applied), with the vertices an
 * exporter split at uv, normal and material seams welded again; its morph targets are read as
 * absolute positions of the welded vertices. Morph targets added to a mesh are written back into the
 * same file (vebs_gltf_file_write): every other part of it is kept, the binary data byte for byte.
 * Errors name the JSON path or GLB chunk ("meshes[0].primitives[0].attributes.POSITION: accessor 7
 * out of range (the file has 3)"). A handle is not shareable between threads while it is written to.
 * @{ */

typedef struct vebs_gltf_file vebs_gltf_file;

/** Reads the glTF file at `path` (.glb or .gltf, by its content). Release with vebs_gltf_file_destroy. */
VEBS_API int32_t vebs_gltf_file_read(vebs_context *ctx, const char *path, vebs_gltf_file **out);
/** As vebs_gltf_file_read, from `size` bytes in memory (copied): buffers in other files cannot be read. */
VEBS_API int32_t vebs_gltf_file_read_memory(vebs_context *ctx, const void *data, uint64_t size,
                                            vebs_gltf_file **out);
/** Releases the file (meshes taken from it stay valid). NULL does nothing. */
VEBS_API void vebs_gltf_file_destroy(vebs_gltf_file *file);
/** The index of the mesh named `name` in meshes[], or with `name` NULL of the first mesh
 * (VEBS_ERROR_EMPTY when there is none, VEBS_ERROR_OUT_OF_RANGE when no mesh has the name). */
VEBS_API int32_t vebs_gltf_file_find_mesh(const vebs_gltf_file *file, const char *name, uint32_t *mesh);
/** The welded triangle mesh of meshes[`mesh`], a new reference the caller releases with
 * vebs_mesh_destroy. The first call on a mesh reads and welds it; a malformed mesh fails here. */
VEBS_API int32_t vebs_gltf_file_get_mesh(vebs_gltf_file *file, uint32_t mesh, vebs_mesh **out);
/** The file vertices of meshes[`mesh`] (over its triangle primitives' distinct POSITION accessors, in
 * order of first use: more than the welded mesh has where the exporter split vertices) and its morph
 * targets as read; either pointer may be NULL. */
VEBS_API int32_t vebs_gltf_file_get_counts(vebs_gltf_file *file, uint32_t mesh, uint32_t *file_vertex_count,
                                           uint32_t *morph_count);
/** Copies the name of morph target `morph` (mesh.extras.targetNames, else "target <i>") with its NUL
 * into `out` (`capacity` bytes); `*length` receives its length without the NUL (query with `out`
 * NULL and `capacity` 0). */
VEBS_API int32_t vebs_gltf_file_copy_morph_name(vebs_gltf_file *file, uint32_t mesh, uint32_t morph,
                                                char *out, uint32_t capacity, uint32_t *length);
/** Copies the positions of morph target `morph` (base plus its deltas) at the welded mesh's vertices:
 * `count` must be the welded mesh's vertex count, `out` `count` elements of `stride` bytes of `type`. */
VEBS_API int32_t vebs_gltf_file_copy_morph(vebs_gltf_file *file, uint32_t mesh, uint32_t morph, void *out,
                                           uint32_t count, uint32_t stride, int32_t type);
/** Copies, per file vertex, the welded mesh vertex it is a copy of into `out` (`capacity` at least the
 * file vertex count of vebs_gltf_file_get_counts). */
VEBS_API int32_t vebs_gltf_file_copy_weld_map(vebs_gltf_file *file, uint32_t mesh, uint32_t *out,
                                              uint32_t capacity);
/**
 * Adds a morph target to meshes[`mesh`] for the next vebs_gltf_file_write: `positions` are the welded
 * mesh's vertices (`count` of them, `stride` bytes of `type` each, mesh-local like the mesh), stored as
 * float deltas from the base, the same delta for every file copy of a vertex. `name` must be
 * non-empty UTF-8 and differ from the mesh's other target names. Inputs are copied.
 */
VEBS_API int32_t vebs_gltf_file_add_morph(vebs_gltf_file *file, uint32_t mesh, const char *name,
                                          const void *positions, uint32_t count, uint32_t stride,
                                          int32_t type);
/** Writes the file as GLB to `path` with the added morph targets (through a temporary file). */
VEBS_API int32_t vebs_gltf_file_write(const vebs_gltf_file *file, const char *path);
/** As vebs_gltf_file_write into `out` (`capacity` bytes); `*size` receives the size (query with `out`
 * NULL and `capacity` 0); VEBS_ERROR_BUFFER_TOO_SMALL when it does not fit. */
VEBS_API int32_t vebs_gltf_file_write_memory(const vebs_gltf_file *file, void *out, uint64_t capacity,
                                             uint64_t *size);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Expression retargeting: a performance fitted in template weights, replayed on a target          */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup retarget Expression retargeting
 * @{ */

typedef struct vebs_retarget vebs_retarget;

/** Retargeting parameters (pinned); the energy is in docs/retargeting.md. */
#define VEBS_RETARGET_LAMBDA 1 /**< f64: ridge weight on ||w||^2, mesh units squared (0..1e12; default 1e-7) */
#define VEBS_RETARGET_MU 2     /**< f64: temporal weight on ||w - w_prev||^2 (0..1e12; default 1e-6) */
/** Retargeting queries (pinned). */
#define VEBS_RETARGET_SHAPE_COUNT 32      /**< i64: template blendshapes */
#define VEBS_RETARGET_VERTEX_COUNT 33     /**< i64: template vertices */
#define VEBS_RETARGET_FIT_VERTEX_COUNT 34 /**< i64: vertices the fit uses (the mask's, or all) */

/**
 * Creates a weight fitter for performances on the template `source_rest` (A0) with its
 * `shape_count` (1..65535) blendshapes `shapes` (A_i, each with A0's vertex count). Computes the Gram
 * matrix of the offsets A_i - A0 once. Keeps the meshes alive. Threads: a built fitter may be shared
 * by threads that each call vebs_retarget_fit; setters must not run concurrently with anything else
 * on it. Release with vebs_retarget_destroy.
 */
VEBS_API int32_t vebs_retarget_create(vebs_context *ctx, const vebs_mesh *source_rest,
                                      const vebs_mesh *const *shapes, uint32_t shape_count,
                                      vebs_retarget **out);
/** Releases the fitter and its references to the meshes and context; NULL does nothing. */
VEBS_API void vebs_retarget_destroy(vebs_retarget *rt);
/** Sets VEBS_RETARGET_LAMBDA or _MU (finite, within vebs_retarget_bounds_f64); takes effect at the next fit. */
VEBS_API int32_t vebs_retarget_set_f64(vebs_retarget *rt, int32_t key, double value);
/** Reads a parameter (f64) or a query (i64: VEBS_RETARGET_SHAPE_COUNT and the vertex counts). */
VEBS_API int32_t vebs_retarget_get_f64(const vebs_retarget *rt, int32_t key, double *value);
/** Reads a query (VEBS_RETARGET_SHAPE_COUNT, _VERTEX_COUNT, _FIT_VERTEX_COUNT) into `*value`. */
VEBS_API int32_t vebs_retarget_get_i64(const vebs_retarget *rt, int32_t key, int64_t *value);
/** Inclusive bounds of a parameter. */
VEBS_API int32_t vebs_retarget_bounds_f64(int32_t key, double *min_value, double *max_value);
/**
 * Fits on the vertices whose `mask` byte is nonzero (`count` = template vertex count; at least one
 * selected), recomputing the Gram matrix; NULL restores all vertices.
 */
VEBS_API int32_t vebs_retarget_set_mask(vebs_retarget *rt, const uint8_t *mask, uint32_t count);
/**
 * Fits the template weights of `frame_count` frames in order: frame f minimises
 * ||F_f - A0 - sum_i w_i (A_i - A0)||^2 + lambda ||w||^2 + mu ||w - w_(f-1)||^2 over 0 <= w <= 1
 * exactly, warm-started from frame f-1. Frame f's vertices start at byte f * `frame_stride` of
 * `positions`, `vertex_count` (the template's) vertices `stride` bytes apart of `type`; only the fit
 * vertices are read and must be finite. `previous_weights`: NULL when frame 0 has no predecessor (its
 * temporal term is then left out), or the shape_count weights before it (to continue a sequence).
 * `weights` receives shape_count doubles per frame, frame after frame (`weight_capacity` doubles).
 * Reports VEBS_STAGE_RETARGET progress. Thread-safe on a fitter no setter is changing.
 */
VEBS_API int32_t vebs_retarget_fit(const vebs_retarget *rt, uint32_t frame_count, const void *positions,
                                   uint32_t vertex_count, uint64_t frame_stride, uint32_t stride,
                                   int32_t type, const double *previous_weights, double *weights,
                                   uint64_t weight_capacity);
/**
 * Synthesises a frame from blendshape weights: out = B0 + sum_i w_i (B_i - B0), with `rest` B0 and
 * its `shape_count` shapes `shapes` (B0's vertex count each) and `weight_count` (= shape_count) finite
 * weights, not clipped. `out` receives B0's vertex count (`out_capacity` at least) vertices
 * `out_stride` bytes apart of `out_type`. Thread-safe.
 */
VEBS_API int32_t vebs_blend_shapes(const vebs_mesh *rest, const vebs_mesh *const *shapes,
                                   uint32_t shape_count, const double *weights, uint32_t weight_count,
                                   void *out, uint32_t out_capacity, uint32_t out_stride,
                                   int32_t out_type);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Example-based facial rigging: blendshapes refined to reproduce example poses of the target      */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup rig Example-based facial rigging
 * @{ */

/*
 * Example-Based Facial Rigging (Li, Weise and Pauly 2010) with virtual edges in its reconstruction
 * step (docs/rig.md). Given the template neutral A0 and blendshapes A_1..A_n, the target neutral B0
 * (the source and target rest of an assembled solver) and m example poses S_1..S_m of the target
 * with rough initial weights, it starts from the solver's transfer of every template shape and
 * alternates, for a fixed number of rounds:
 *   a. a blendshape step in gradient space: per target triangle, with the local frames
 *      M = [v2 - v1, v3 - v1, unit normal], the frame offsets D_i = M(B_i) - M(B0) minimise
 *      sum_j ||M(S_j) - M(B0) - sum_i w_ij D_i||_F^2 + beta sum_i c_i ||D_i - P_i||_F^2, with the
 *      template's prior P_i = (M(A_i) M(A0)^-1 - I) M(B0) and
 *      c_i = ((1 + |M(A_i) - M(A0)|_F) / (kappa + |M(A_i) - M(A0)|_F))^theta; then each B_i is
 *      rebuilt by the solver from the gradients M(B_i) M(B0)^-1 (as vebs_solver_solve_gradients:
 *      the solver's virtual-edge and anchor terms included, the template shape A_i the anchor's source
 *      pose), the virtual edges' targets fitted to the examples' gaps the same way, kept above a
 *      floor (default), or the template's as in the transfer (VEBS_RIG_VE_TARGETS, VEBS_RIG_VE_FLOOR);
 *      a shape no example uses is its transfer;
 *   b. a weight step per example: w_j = argmin over [0, 1]^n of
 *      ||S_j - B0 - sum_i w_ij (B_i - B0)||_N^2 + eta ||w_j - w_j(initial)||^2 (exact), the norm N
 *      over the target's edges (default) or vertices, in units of its mean edge length
 *      (VEBS_RIG_WEIGHT_NORM); by default only the weights the guess has nonzero, and between rounds
 *      each shape's weights divided by its scale against its transfer (VEBS_RIG_WEIGHT_FIT).
 * beta and eta run geometrically from their start to their end value over the rounds (linearly
 * when one of them is 0).
 *
 * Threads: vebs_rig_run uses the rig context's worker threads (and the solver's, for its solves); it
 * must not run concurrently with anything else on the rig. After a run the const queries may be
 * called from any number of threads. The solver may be used by other threads while a rig runs on
 * it, as long as nobody changes its settings.
 */
typedef struct vebs_rig vebs_rig;

/** Rig parameters (pinned). */
#define VEBS_RIG_ROUNDS 1      /**< i32: rounds of the alternation (0..10000; default 10; 0 = the transfer) */
#define VEBS_RIG_TOLERANCE 2   /**< f64: stop after a round whose change (VEBS_RIG_CHANGE) is below it
                                    (0..1e9; default 0: every round runs) */
#define VEBS_RIG_BETA_START 3  /**< f64: prior weight beta in the first round (1e-9..1e9; default 0.5) */
#define VEBS_RIG_BETA_END 4    /**< f64: beta in the last round (1e-9..1e9; default 0.002) */
#define VEBS_RIG_ETA_START 5   /**< f64: weight prior eta in the first round (0..1e12; default 10) */
#define VEBS_RIG_ETA_END 6     /**< f64: eta in the last round (0..1e12; default 1) */
#define VEBS_RIG_KAPPA 7       /**< f64: kappa of the prior's stiffness c_i (1e-9..1e9; default 0.1) */
#define VEBS_RIG_THETA 8       /**< f64: exponent theta of c_i (0..16; default 2) */
#define VEBS_RIG_WEIGHT_NORM 9 /**< i32: the weight step's norm: VEBS_RIG_NORM_EDGES (default) or
                                    VEBS_RIG_NORM_VERTICES */
#define VEBS_RIG_VE_TARGETS 10 /**< i32: where the rebuild's virtual-edge targets come from:
                                    VEBS_RIG_VE_EXAMPLES (default) or VEBS_RIG_VE_TEMPLATE */
#define VEBS_RIG_VE_FLOOR 11   /**< f64: with VEBS_RIG_VE_EXAMPLES, the least fraction of the gap its
                                    template keeps that an edge's target keeps across the layers
                                    (0..1; default 0.5) */
#define VEBS_RIG_WEIGHT_FIT 12 /**< i32: how the weight step treats the scale/weight trade:
                                    VEBS_RIG_FIT_ANCHORED (default) or VEBS_RIG_FIT_FREE */
/** Norms of the rig's weight step (pinned): sums over the target's edges of the squared change of the
 * edge vector, or over its vertices of the squared displacement, both over h^2 (h: the target's mean
 * edge length). */
#define VEBS_RIG_NORM_EDGES 1
#define VEBS_RIG_NORM_VERTICES 2
/** Sources of the rig's virtual-edge targets (pinned): the template shape's gap motion, as in the
 * transfer, or a per-edge fit to the examples' gap vectors (the template's as its prior), kept above
 * VEBS_RIG_VE_FLOOR. */
#define VEBS_RIG_VE_TEMPLATE 1
#define VEBS_RIG_VE_EXAMPLES 2
/** Weight fits of the rig (pinned). FREE: every weight of every example is fitted, each round from the
 * current shapes. ANCHORED: only the weights an example's initial guess has nonzero (all, for a guess
 * that is all 0), and after every weight step but the last each shape's weights are divided by its
 * scale against its transfer (over the vertices, whatever the weight step's norm), so that a weight guessed too low cannot stay
 * low while its shape grows to match. */
#define VEBS_RIG_FIT_FREE 1
#define VEBS_RIG_FIT_ANCHORED 2
/** Rig queries (pinned). */
#define VEBS_RIG_SHAPE_COUNT 32   /**< i64: template blendshapes n */
#define VEBS_RIG_EXAMPLE_COUNT 33 /**< i64: example poses m */
#define VEBS_RIG_ROUNDS_RUN 34    /**< i64: rounds the last successful run completed (-1 before any) */
#define VEBS_RIG_CHANGE 35        /**< f64: the last round's change: the larger of the RMS vertex change of
                                       the blendshapes over the mean target edge length and the largest
                                       weight change */
#define VEBS_RIG_RESIDUAL_RMS 36  /**< f64: RMS distance of the examples' vertices from their fitted blends */

/**
 * Creates a rig on `solver`, whose source rest is the template neutral A0 and whose target rest is
 * the target neutral B0 (any correspondence). `shapes` holds the `shape_count` (1 .. 65536) template
 * blendshapes A_i (A0's topology); `examples` the `example_count` (1 .. 65536) example poses S_j (B0's
 * topology); `initial_weights` example_count x shape_count values in [0, 1], example after example
 * (`weight_count` = example_count * shape_count; zeros are allowed). Keeps the solver and the
 * meshes alive; the weights are copied. The solver need not be assembled yet, but must be (and not
 * stale) when vebs_rig_run is called; its settings (virtual edges, alpha, eps, mode, pins) are used
 * as they are then. Defaults: 10 rounds, tolerance 0, beta 0.5 -> 0.002, eta 10 -> 1, kappa 0.1,
 * theta 2, the edge norm, the examples' virtual-edge targets with floor 0.5, the anchored weight fit.
 * Release with vebs_rig_destroy.
 */
VEBS_API int32_t vebs_rig_create(vebs_context *ctx, const vebs_solver *solver, const vebs_mesh *const *shapes,
                                 uint32_t shape_count, const vebs_mesh *const *examples, uint32_t example_count,
                                 const double *initial_weights, uint64_t weight_count, vebs_rig **out);
/** Releases the rig and its references to the solver and the meshes. NULL does nothing. */
VEBS_API void vebs_rig_destroy(vebs_rig *rig);
/** Sets a real parameter: finite (else VEBS_ERROR_NON_FINITE) and within vebs_rig_bounds_f64 (else
 * VEBS_ERROR_INVALID_ARGUMENT); on failure the old value is kept. Takes effect at the next run. */
VEBS_API int32_t vebs_rig_set_f64(vebs_rig *rig, int32_t key, double value);
/** Sets VEBS_RIG_ROUNDS (0..10000), VEBS_RIG_WEIGHT_NORM (a VEBS_RIG_NORM_*), VEBS_RIG_VE_TARGETS (a
 * VEBS_RIG_VE_TEMPLATE or _EXAMPLES) or VEBS_RIG_WEIGHT_FIT (a VEBS_RIG_FIT_*), as vebs_rig_set_f64. */
VEBS_API int32_t vebs_rig_set_i32(vebs_rig *rig, int32_t key, int32_t value);
/** Reads a real parameter, or the query VEBS_RIG_CHANGE or VEBS_RIG_RESIDUAL_RMS, into `*value`. */
VEBS_API int32_t vebs_rig_get_f64(const vebs_rig *rig, int32_t key, double *value);
/** Reads VEBS_RIG_ROUNDS, VEBS_RIG_WEIGHT_NORM, VEBS_RIG_VE_TARGETS or VEBS_RIG_WEIGHT_FIT into `*value`. */
VEBS_API int32_t vebs_rig_get_i32(const vebs_rig *rig, int32_t key, int32_t *value);
/** Reads a count query (VEBS_RIG_SHAPE_COUNT, _EXAMPLE_COUNT, _ROUNDS_RUN) into `*value`. */
VEBS_API int32_t vebs_rig_get_i64(const vebs_rig *rig, int32_t key, int64_t *value);
/** Inclusive bounds of a real parameter. */
VEBS_API int32_t vebs_rig_bounds_f64(int32_t key, double *min_value, double *max_value);
/**
 * Runs the method from the start (the transfer of every template shape) with the current parameters.
 * Reports progress in VEBS_STAGE_RIG (0 before the transfer, then after the transfer and after each
 * round) and may be cancelled; its solves report VEBS_STAGE_SOLVE too. On success the refined
 * shapes and fitted weights replace those of a previous run; on any error they are unchanged. Returns VEBS_ERROR_NOT_ASSEMBLED / VEBS_ERROR_STALE
 * when the solver is not freshly assembled, VEBS_WARNING_NOT_CONVERGED (results kept) when a positive
 * tolerance was not reached within the rounds.
 */
VEBS_API int32_t vebs_rig_run(vebs_rig *rig);
/**
 * Copies refined blendshape `shape` (0 .. shape_count - 1) of the last run: B0's vertex count
 * (`capacity` at least) vertices, `stride` bytes apart, of `type`. Fails with
 * VEBS_ERROR_INVALID_ARGUMENT before a successful run.
 */
VEBS_API int32_t vebs_rig_copy_shape(const vebs_rig *rig, uint32_t shape, void *out, uint32_t capacity,
                                     uint32_t stride, int32_t type);
/**
 * Copies the fitted weights of the last run: example_count x shape_count doubles, example after
 * example (`capacity` doubles at least). Fails with VEBS_ERROR_INVALID_ARGUMENT before a run.
 */
VEBS_API int32_t vebs_rig_copy_weights(const vebs_rig *rig, double *out, uint64_t capacity);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* Measures: self-intersections, gaps, separations, deviations                                     */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup measure Measures
 * @{ */

/*
 * Self-intersections. Two triangles of a mesh intersect when, as closed point sets at the given
 * positions, they share at least one point (touching at a corner or along an edge counts, and so
 * does overlap in a common plane) and they have no vertex index in common (triangles around a
 * vertex always touch there, so such pairs are never counted, even when they also overlap
 * elsewhere). Degenerate triangles are their point sets (segments or points). The decision is
 * exact for the given doubles (float input is converted exactly): no tolerance, no epsilon; see
 * docs/measures.md for the predicates and the one limit of the range (|coordinate| <= 2^300;
 * magnitudes below 2^-280 are taken as 0).
 *
 * An intersector holds a triangle tree of one mesh's topology, built once from the mesh's positions
 * and refitted to each pose, the intersecting pairs of the last searched pose, the pairs of a
 * reference pose (to count only pairs that are new), and optional per-vertex part labels. Right
 * after creation both the current pairs and the reference pairs are those of the mesh's own
 * positions.
 *
 * Threads: use one intersector per thread. The const queries (count, copy, get) may run from several
 * threads at once, but not at the same time as a call that changes the handle (update, set_*).
 * Searches use the context's worker threads internally; results are sorted, so they are identical
 * for any thread count.
 */
typedef struct vebs_intersector vebs_intersector;

/** Intersector queries (pinned), through vebs_intersector_get_i64. */
#define VEBS_INTERSECTOR_TRIANGLE_COUNT 1       /**< triangles of the mesh */
#define VEBS_INTERSECTOR_PAIR_COUNT 2           /**< intersecting pairs of the last searched pose */
#define VEBS_INTERSECTOR_NEW_PAIR_COUNT 3       /**< of those, the pairs absent from the reference */
#define VEBS_INTERSECTOR_REFERENCE_PAIR_COUNT 4 /**< intersecting pairs of the reference pose */
#define VEBS_INTERSECTOR_CANDIDATE_COUNT 5      /**< triangle pairs the last search gave the exact test (an
                                                 * incremental search: only those with a moved triangle) */
#define VEBS_INTERSECTOR_NODE_COUNT 6           /**< nodes of the triangle tree */
#define VEBS_INTERSECTOR_PART_COUNT 7           /**< 1 + the largest part label (0 without labels) */

/**
 * Creates an intersector on `mesh`: builds the triangle tree at the mesh's positions and finds their
 * intersecting pairs, which are also the reference until vebs_intersector_set_reference.
 * Keeps `mesh` alive.
 * Returns VEBS_ERROR_INVALID_ARGUMENT when a coordinate exceeds 2^300 in magnitude.
 */
VEBS_API int32_t vebs_intersector_create(vebs_context *ctx, const vebs_mesh *mesh, vebs_intersector **out);
/** Frees the intersector and releases its mesh; NULL does nothing. */
VEBS_API void vebs_intersector_destroy(vebs_intersector *isect);
/**
 * Sets per-vertex part labels: `labels` holds `count` (= the mesh's vertex count) labels >= 0, or -1
 * for a vertex in no part. A triangle belongs to a part when its three vertices carry that label,
 * else to none. NULL `labels` (count 0) removes the labels. Copied.
 */
VEBS_API int32_t vebs_intersector_set_labels(vebs_intersector *isect, const int32_t *labels, uint32_t count);
/**
 * Searches the pose `positions` (`count` = the mesh's vertex count, `stride` bytes apart, `type`
 * VEBS_TYPE_FLOAT32 or _FLOAT64, all finite) and keeps its pairs as the reference: pairs intersecting
 * there are not "new" in later counts. NULL `positions` takes the mesh's own positions again.
 * The current pairs stay; their "new" flags are recomputed. A pose equal to the current pairs' (the
 * last one searched) is not searched again: its pairs are copied; another is searched incrementally
 * against the old reference (as vebs_intersector_update). On any error the reference is unchanged.
 */
VEBS_API int32_t vebs_intersector_set_reference(vebs_intersector *isect, const void *positions,
                                                uint32_t count, uint32_t stride, int32_t type);
/**
 * Refits the tree to the pose `positions` (same topology: `count` = the mesh's vertex count, layout as
 * in vebs_intersector_set_reference) and finds its intersecting pairs, which replace the current
 * ones. The search is incremental: only triangle pairs with a vertex that differs (bitwise) from the
 * reference pose are tested, the reference's other pairs are kept; the pairs are those of a full
 * search. Reports progress in VEBS_STAGE_INTERSECT and may be cancelled. On any error the current
 * pairs are unchanged.
 */
VEBS_API int32_t vebs_intersector_update(vebs_intersector *isect, const void *positions, uint32_t count,
                                         uint32_t stride, int32_t type);
/**
 * Counts current pairs: with `part_p` and `part_q` both -1, all of them; otherwise the pairs of one
 * triangle in part_p and the other in part_q (-1 = any part, or none), in either order, so (0, 2)
 * counts skin against mouth socket and (0, -1) every pair with a skin triangle. Parts other than -1
 * need labels. `only_new` 1 counts only pairs absent from the reference, 0 all.
 */
VEBS_API int32_t vebs_intersector_count(const vebs_intersector *isect, int32_t part_p, int32_t part_q,
                                        int32_t only_new, uint64_t *count);
/**
 * Copies the pairs that vebs_intersector_count counts with the same arguments: two triangle indices
 * each, the smaller first, sorted by first then second index. `capacity` counts pairs (`out` holds
 * 2 * capacity values); `*written` receives the number of pairs written. When they do not fit, returns
 * VEBS_ERROR_BUFFER_TOO_SMALL, writes nothing to `out` and sets `*written` to the number needed.
 */
VEBS_API int32_t vebs_intersector_copy_pairs(const vebs_intersector *isect, int32_t part_p, int32_t part_q,
                                             int32_t only_new, uint32_t *out, uint64_t capacity,
                                             uint64_t *written);
/**
 * Counts current pairs by the parts of their two triangles: `counts` receives a label_count x
 * label_count row-major table, counts[a * label_count + b] with a <= b holding the pairs of a triangle
 * in part a and one in part b (the lower triangle is zero). Pairs with a triangle in no part or in a
 * part >= label_count are not in the table. Needs labels; 1 <= label_count <= 65536.
 */
VEBS_API int32_t vebs_intersector_count_by_part(const vebs_intersector *isect, int32_t only_new,
                                                uint32_t label_count, uint64_t *counts);
/** Reads a VEBS_INTERSECTOR_* query into `*value`; VEBS_ERROR_UNKNOWN_KEY for other keys. */
VEBS_API int32_t vebs_intersector_get_i64(const vebs_intersector *isect, int32_t key, int64_t *value);

/*
 * Gaps, separations and deviations: measures on host position arrays. `rest`, `pose`, `a`, `b` and
 * `positions` each hold `vertex_count` vertices, `stride` bytes apart, three coordinates of `type`
 * (VEBS_TYPE_FLOAT32 or _FLOAT64), all finite. Vertex indices must be below vertex_count.
 */

/** How vebs_measure_gap pairs a region vertex with the other side (pinned). */
#define VEBS_GAP_NEAREST 1      /**< the nearest vertex of `other`, found again in each pose */
#define VEBS_GAP_REST_PARTNER 2 /**< the vertex of `other` nearest at rest, followed into the pose */
/** Entries of vebs_measure_gap's result (pinned). */
#define VEBS_GAP_REST_MEAN 0    /**< mean rest gap, mesh units */
#define VEBS_GAP_POSE_MEAN 1    /**< mean pose gap, mesh units */
#define VEBS_GAP_SCALED 2       /**< 10 * POSE_MEAN / REST_MEAN: the pose gap when the rest gap is 10 */
#define VEBS_GAP_POSE_MIN 3     /**< smallest pose gap of a region vertex, mesh units */
#define VEBS_GAP_RESULT_COUNT 4

/**
 * The gap of a thin region (the paper's Tables 2 and 3): for each vertex r of `region`, its gap is the
 * distance to a vertex of `other` (the other side: e.g. the partners of virtual edges, or another
 * part's vertices), never r itself. VEBS_GAP_NEAREST takes the nearest such vertex in each pose;
 * VEBS_GAP_REST_PARTNER takes the one nearest at rest (ties: lowest index) in both poses. `result`
 * receives VEBS_GAP_RESULT_COUNT values: the means over the region of the rest and pose gaps, the
 * pose mean scaled so that the rest mean is 10, and the smallest pose gap. `region` and `other`
 * hold `region_count` and `other_count` vertex indices (repeats allowed). Returns VEBS_ERROR_EMPTY
 * when a set is empty or `other` has no vertex but r for some r, VEBS_ERROR_NUMERICAL when the rest
 * mean is 0.
 */
VEBS_API int32_t vebs_measure_gap(vebs_context *ctx, const void *rest, const void *pose, uint32_t vertex_count,
                                  uint32_t stride, int32_t type, const uint32_t *region, uint32_t region_count,
                                  const uint32_t *other, uint32_t other_count, int32_t mode, double *result);
/**
 * Pair separations: out[i] receives the distance between vertices pairs[2 i] and pairs[2 i + 1]
 * (e.g. the two lip midpoints), `pair_count` pairs.
 */
VEBS_API int32_t vebs_measure_separation(const void *positions, uint32_t vertex_count, uint32_t stride,
                                         int32_t type, const uint32_t *pairs, uint32_t pair_count, double *out);

/** Entries of a vebs_measure_deviation group (pinned). */
#define VEBS_DEVIATION_MAX 0  /**< largest vertex distance */
#define VEBS_DEVIATION_MEAN 1 /**< mean vertex distance */
#define VEBS_DEVIATION_RMS 2  /**< root mean square vertex distance */
#define VEBS_DEVIATION_GROUP_SIZE 3

/**
 * Vertex deviation between two poses a and b: the distances |a_v - b_v| summarised as max, mean and
 * RMS (VEBS_DEVIATION_GROUP_SIZE doubles per group). `out` receives the group of all vertices, then,
 * when `labels` (vertex_count labels) is not NULL, one group per label 0 .. label_count - 1 (vertices
 * with other labels count only in the first group; a label without vertices gives zeros). `out`
 * holds VEBS_DEVIATION_GROUP_SIZE * (1 + label_count) doubles, or GROUP_SIZE without labels.
 */
VEBS_API int32_t vebs_measure_deviation(vebs_context *ctx, const void *a, const void *b, uint32_t vertex_count,
                                        uint32_t stride, int32_t type, const int32_t *labels,
                                        uint32_t label_count, double *out);

/** @} */

/* ---------------------------------------------------------------------------------------------- */
/* The embedded demo: a procedural head with a template expression set and a thin-cheeked target   */
/* ---------------------------------------------------------------------------------------------- */
/** @defgroup demo The embedded demo
 * @{ */

/*
 * A head built from formulas (no files, the same on every run): skin with a mouth whose lips roll
 * into a mouth-socket lining close behind the cheeks, two eye pockets (eyelids over a socket), a nose,
 * a template expression set and a thin-cheeked target of the same topology whose lining sits at 27%
 * of the template's depth. Centimetres, y up, z out of the face, x to the person's left. `vebs demo`
 * runs the whole pipeline on it (lib/demo/demo_head.c describes the construction).
 */

/** Number of template expressions (jawOpen, mouthPucker, cheekSuck, mouthSmile, eyeBlink_L, ...). */
VEBS_API int32_t vebs_demo_shape_count(int32_t *count);
/**
 * Copies the name of template expression `shape` (0 .. count - 1), with its terminating zero, into
 * `out` (`capacity` bytes; 32 always suffice).
 */
VEBS_API int32_t vebs_demo_shape_name(int32_t shape, char *out, uint32_t capacity);
/**
 * Builds the template head in expression `shape` (0 .. count - 1), or its neutral for -1. Every shape
 * and the target share one topology (quads and pole triangles). The caller owns `*out`.
 */
VEBS_API int32_t vebs_demo_template(vebs_context *ctx, int32_t shape, vebs_mesh **out);
/** Builds the thin-cheeked target neutral (other proportions, same topology). The caller owns `*out`. */
VEBS_API int32_t vebs_demo_target(vebs_context *ctx, vebs_mesh **out);
/**
 * The part of every vertex, numbered as ICT-FaceKit's parts.txt: 0 skin, 1 head and neck, 2 mouth
 * socket, 3 eye sockets (vertices are ordered by part). With `labels` NULL only `*count` is set;
 * otherwise `capacity` labels fit in `labels`.
 */
VEBS_API int32_t vebs_demo_labels(int32_t *labels, uint32_t capacity, uint32_t *count);
/**
 * The two vertices where the lips meet at the middle of the mouth (on the upper and the lower lip):
 * their distance is the mouth opening.
 */
VEBS_API int32_t vebs_demo_lip_pair(uint32_t *upper, uint32_t *lower);

/** @} */

#ifdef __cplusplus
}
#endif

#endif /* VEBS_VEBS_H */
