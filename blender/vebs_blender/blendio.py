"""Reading and writing Blender meshes in bulk: positions, polygons, shape keys and part labels through
`foreach_get` / `foreach_set` into NumPy (no per-vertex Python loop; the one exception is vertex-group
membership, which Blender's Python API has no bulk read for: see groups())."""
import fnmatch
import re

import numpy as np

MARKER_PREFIX = "vebs_marker_"
PART_PREFIX = "vebs_part_"
PART_ATTRIBUTE = "vebs_part"
#: Part names a `vebs_part_<name>` vertex group may use (the numbers of ICT-FaceKit's parts.txt).
PART_NAMES = {"skin": 0, "head_and_neck": 1, "mouth_socket": 2, "eye_sockets": 3, "gums_and_tongue": 4,
              "teeth": 5, "eyeballs": 6, "lacrimal": 7, "eyelashes": 8}


def rest_positions(obj):
    """(n, 3) float32: the object's rest pose in local space (its basis shape key when it has keys)."""
    mesh = obj.data
    out = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    keys = mesh.shape_keys
    if keys is not None and keys.reference_key is not None:
        keys.reference_key.data.foreach_get("co", out)
    else:
        mesh.vertices.foreach_get("co", out)
    return out.reshape(-1, 3)


def polygons(obj):
    """{"sizes", "indices"}: the faces as vertex counts and their vertex indices in order (uint32)."""
    mesh = obj.data
    count = len(mesh.polygons)
    sizes = np.empty(count, dtype=np.int64)
    starts = np.empty(count, dtype=np.int64)
    mesh.polygons.foreach_get("loop_total", sizes)
    mesh.polygons.foreach_get("loop_start", starts)
    loops = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", loops)
    offsets = np.cumsum(sizes) - sizes
    if not np.array_equal(starts, offsets):  # loops not stored in face order: gather them
        loops = loops[np.repeat(starts - offsets, sizes) + np.arange(int(sizes.sum()))]
    return {"sizes": sizes.astype(np.uint32), "indices": loops.astype(np.uint32)}


def shape_keys(obj, include="", exclude=""):
    """Ordered dict name -> (n, 3) float32 of the object's shape keys but its basis whose names match
    one of the `include` patterns (fnmatch globs separated by commas or spaces; empty: all) and none of
    the `exclude` ones."""
    keys = obj.data.shape_keys
    if keys is None:
        return {}
    inc, exc = _patterns(include), _patterns(exclude)
    n = len(obj.data.vertices)
    out = {}
    for kb in keys.key_blocks:
        if kb == keys.reference_key:
            continue
        if inc and not any(fnmatch.fnmatchcase(kb.name, p) for p in inc):
            continue
        if any(fnmatch.fnmatchcase(kb.name, p) for p in exc):
            continue
        a = np.empty(n * 3, dtype=np.float32)
        kb.data.foreach_get("co", a)
        out[kb.name] = a.reshape(-1, 3)
    return out


def _patterns(text):
    return [p for p in re.split(r"[,\s]+", text or "") if p]


def groups(obj, prefix):
    """{suffix: vertex indices} of the vertex groups named prefix + suffix. Blender's API reads group
    membership only vertex by vertex (MeshVertex.groups), so this loops over the vertices once, and only
    when such groups exist."""
    wanted = {vg.index: vg.name[len(prefix):] for vg in obj.vertex_groups if vg.name.startswith(prefix)}
    if not wanted:
        return {}
    members = {name: [] for name in wanted.values()}
    for v in obj.data.vertices:
        for g in v.groups:
            name = wanted.get(g.group)
            if name is not None and g.weight > 0:
                members[name].append(v.index)
    return {k: np.array(v, dtype=np.int64) for k, v in members.items()}


def part_labels(obj):
    """Per-vertex parts (int32, -1 for none) from an integer point attribute `vebs_part`, else from
    vertex groups `vebs_part_<number>` or `vebs_part_<name>` (PART_NAMES); None when it has neither."""
    mesh = obj.data
    attr = mesh.attributes.get(PART_ATTRIBUTE)
    if attr is not None and attr.domain == "POINT" and attr.data_type == "INT":
        out = np.empty(len(mesh.vertices), dtype=np.int32)
        attr.data.foreach_get("value", out)
        return out
    found = groups(obj, PART_PREFIX)
    if not found:
        return None
    out = np.full(len(mesh.vertices), -1, dtype=np.int32)
    for name, vertices in found.items():
        part = int(name) if name.isdigit() else PART_NAMES.get(name.lower())
        if part is not None:
            out[vertices] = part
    return out


def marker_groups(template, target):
    """(k, 2) int64 marker pairs (template vertex, target vertex) from vertex groups vebs_marker_<name>
    present on both objects, one vertex each, with the names; ((0, 2) array, []) when there are none.
    A group that holds other than one vertex, or is on one object only, raises ValueError."""
    a, b = groups(template, MARKER_PREFIX), groups(target, MARKER_PREFIX)
    if not a and not b:
        return np.empty((0, 2), dtype=np.int64), []
    only = sorted(set(a) ^ set(b))
    if only:
        raise ValueError("marker group%s %s on one object only: each vebs_marker_<name> must be on both"
                         % ("s" if len(only) > 1 else "", ", ".join(MARKER_PREFIX + k for k in only)))
    names = sorted(a)
    for obj, found in ((template, a), (target, b)):
        bad = [k for k in names if found[k].size != 1]
        if bad:
            raise ValueError("marker group %s on %r holds %d vertices: a marker is one vertex"
                             % (MARKER_PREFIX + bad[0], obj.name, found[bad[0]].size))
    return np.array([[a[k][0], b[k][0]] for k in names], dtype=np.int64), names


def write_shape_keys(obj, results, replace=True):
    """Writes one shape key per result (name -> (n, 3) float32, local space): adds a basis first when
    the object has no keys; a key of the same name is overwritten when `replace`, else left as it is
    (the basis itself always is). Returns (written names, kept names)."""
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    keys = obj.data.shape_keys
    blocks = keys.key_blocks
    written, kept = [], []
    for name, positions in results.items():
        kb = blocks.get(name)
        if kb is not None and (not replace or kb == keys.reference_key):
            kept.append(name)
            continue
        if kb is None:
            kb = obj.shape_key_add(name=name, from_mix=False)
        kb.data.foreach_set("co", np.ascontiguousarray(positions, dtype=np.float32).ravel())
        written.append(name)
    obj.data.update()
    return written, kept


def edges_object(bpy, target, rest, pairs, name=None):
    """An edges-only object showing the virtual edges on the target's rest pose (local space), placed
    like the target; replaces its previous mesh when it exists."""
    name = name or target.name + ".vebs_edges"
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(rest))
    mesh.vertices.foreach_set("co", np.ascontiguousarray(rest, dtype=np.float32).ravel())
    mesh.edges.add(len(pairs))
    mesh.edges.foreach_set("vertices", np.ascontiguousarray(pairs, dtype=np.int32).ravel())
    mesh.update()
    obj = bpy.data.objects.get(name)
    if obj is None or obj.type != "MESH":
        obj = bpy.data.objects.new(name, mesh)
        collections = target.users_collection
        (collections[0] if collections else bpy.context.scene.collection).objects.link(obj)
    else:
        old, obj.data = obj.data, mesh
        if old.users == 0:
            bpy.data.meshes.remove(old)
    obj.matrix_world = target.matrix_world.copy()
    return obj
