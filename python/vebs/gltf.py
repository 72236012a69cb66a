"""glTF 2.0 export (the target with one morph target per blendshape, as a GLB) and import (a character
or template file read, its mesh welded, the file written again with new morph targets); docs/gltf.md."""
import ctypes
from ctypes import POINTER as P, c_char_p, c_double, c_int32, c_uint32, c_uint64, c_void_p

import numpy as np

from . import _native as n
from ._handles import Handle, context_arg, double_array, index_array, positions_arg
from .mesh import _path

_PROTOTYPES = {
    "vebs_gltf_create": (c_int32, [c_void_p, c_void_p, c_char_p, P(c_void_p)]),
    "vebs_gltf_destroy": (None, [c_void_p]),
    "vebs_gltf_set_i32": (c_int32, [c_void_p, c_int32, c_int32]),
    "vebs_gltf_get_i32": (c_int32, [c_void_p, c_int32, P(c_int32)]),
    "vebs_gltf_set_f64": (c_int32, [c_void_p, c_int32, c_double]),
    "vebs_gltf_get_f64": (c_int32, [c_void_p, c_int32, P(c_double)]),
    "vebs_gltf_set_texcoords": (c_int32, [c_void_p, c_void_p, c_uint32, c_void_p, c_uint64]),
    "vebs_gltf_set_texcoords_obj": (c_int32, [c_void_p, c_char_p]),
    "vebs_gltf_copy_vertex_map": (c_int32, [c_void_p, c_void_p, c_uint32]),
    "vebs_gltf_add_morph": (c_int32, [c_void_p, c_char_p, c_void_p, c_uint32, c_uint32, c_int32]),
    "vebs_gltf_set_lines": (c_int32, [c_void_p, c_char_p, c_void_p, c_uint32]),
    "vebs_gltf_set_animation": (c_int32, [c_void_p, c_char_p, c_void_p, c_uint32, c_void_p, c_uint32]),
    "vebs_gltf_write": (c_int32, [c_void_p, c_char_p]),
    "vebs_gltf_write_memory": (c_int32, [c_void_p, c_void_p, c_uint64, P(c_uint64)]),
    "vebs_gltf_file_read": (c_int32, [c_void_p, c_char_p, P(c_void_p)]),
    "vebs_gltf_file_read_memory": (c_int32, [c_void_p, c_char_p, c_uint64, P(c_void_p)]),
    "vebs_gltf_file_destroy": (None, [c_void_p]),
    "vebs_gltf_file_find_mesh": (c_int32, [c_void_p, c_char_p, P(c_uint32)]),
    "vebs_gltf_file_get_mesh": (c_int32, [c_void_p, c_uint32, P(c_void_p)]),
    "vebs_gltf_file_get_counts": (c_int32, [c_void_p, c_uint32, P(c_uint32), P(c_uint32)]),
    "vebs_gltf_file_copy_morph_name": (c_int32, [c_void_p, c_uint32, c_uint32, c_char_p, c_uint32, P(c_uint32)]),
    "vebs_gltf_file_copy_morph": (c_int32, [c_void_p, c_uint32, c_uint32, c_void_p, c_uint32, c_uint32, c_int32]),
    "vebs_gltf_file_copy_weld_map": (c_int32, [c_void_p, c_uint32, c_void_p, c_uint32]),
    "vebs_gltf_file_add_morph": (c_int32, [c_void_p, c_uint32, c_char_p, c_void_p, c_uint32, c_uint32, c_int32]),
    "vebs_gltf_file_write": (c_int32, [c_void_p, c_char_p]),
    "vebs_gltf_file_write_memory": (c_int32, [c_void_p, c_void_p, c_uint64, P(c_uint64)]),
}
n.declare(_PROTOTYPES)

NORMALS, UNIT_SCALE, SPARSE, SPARSE_TOLERANCE, QUANTIZE = 1, 2, 3, 4, 5
MORPH_COUNT, VERTEX_COUNT = 32, 33


def _utf8(text):
    return text.encode("utf-8")


def _glb_bytes(write_memory, handle):
    """The bytes a vebs_*_write_memory call writes: its size queried first."""
    size = c_uint64()
    n.call(write_memory, handle, None, 0, ctypes.byref(size))
    buf = np.empty(size.value, dtype=np.uint8)
    n.call(write_memory, handle, buf.ctypes.data, buf.size, ctypes.byref(size))
    return buf.tobytes()


class Gltf(Handle):
    """A GLB builder on the target's neutral mesh `base`:

        with vebs.Gltf(target, name="face") as g:
            for name, shape in shapes.items():
                g.add_morph(name, shape)
            g.write("face.glb")
    """

    _destroy = "vebs_gltf_destroy"

    def __init__(self, base, name=None, normals=False, ctx=None, unit_scale=1.0, sparse=None, quantize=False):
        """`unit_scale`: metres per unit of `base` (0.01 for centimetres); `sparse`: None (dense) or the
        tolerance in metres below which a vertex counts as still; `quantize`: KHR_mesh_quantization."""
        super().__init__(n.new_handle("vebs_gltf_create", context_arg(ctx), base,
                                      None if name is None else _utf8(name)))
        if normals:
            n.call("vebs_gltf_set_i32", self, NORMALS, 1)
        n.call("vebs_gltf_set_f64", self, UNIT_SCALE, float(unit_scale))
        if sparse is not None:
            n.call("vebs_gltf_set_i32", self, SPARSE, 1)
            n.call("vebs_gltf_set_f64", self, SPARSE_TOLERANCE, float(sparse))
        if quantize:
            n.call("vebs_gltf_set_i32", self, QUANTIZE, 1)

    @property
    def vertex_count(self):
        """Vertices written: the base's, or more once texture coordinates split seams."""
        return self._query("vebs_gltf_get_i32", VERTEX_COUNT, c_int32)

    def set_texcoords(self, uvs, corner_uvs):
        """TEXCOORD_0: `uvs` (k, 2) as OBJ vt, `corner_uvs` one uv index per polygon corner of the base."""
        u = double_array(uvs).reshape(-1, 2)
        c = index_array(corner_uvs).ravel()
        n.call("vebs_gltf_set_texcoords", self, u.ctypes.data if u.size else None, u.shape[0],
               c.ctypes.data if c.size else None, c.size)

    def set_texcoords_obj(self, path):
        """TEXCOORD_0 from the vt of the OBJ file the base was read from."""
        n.call("vebs_gltf_set_texcoords_obj", self, _path(path))

    @property
    def vertex_map(self):
        """For each written vertex, the base vertex it copies (uint32 array)."""
        out = np.empty(self.vertex_count, dtype=np.uint32)
        n.call("vebs_gltf_copy_vertex_map", self, out.ctypes.data, out.size)
        return out

    @property
    def morph_count(self):
        return self._query("vebs_gltf_get_i32", MORPH_COUNT, c_int32)

    def add_morph(self, name, positions):
        """Adds a morph target: `positions` (the base's vertex count, float32/float64, any row stride)
        are stored as deltas from the base; names must be unique."""
        keep, ptr, count, stride, kind = positions_arg(positions)
        n.call("vebs_gltf_add_morph", self, _utf8(name), ptr, count, stride, kind)

    def set_lines(self, name, pairs):
        """A LINES primitive on vertex pairs ((m, 2), e.g. VirtualEdges.pairs); empty removes it."""
        p = index_array(pairs, 2, "pairs")
        n.call("vebs_gltf_set_lines", self, _utf8(name), p.ctypes.data if p.size else None, p.shape[0])

    def set_animation(self, name, times, weights):
        """A weight animation: `times` (frames, seconds, increasing), `weights` (frames, morph_count)."""
        t = double_array(times).ravel()
        w = double_array(weights)
        per_frame = w.shape[-1] if w.ndim == 2 else self.morph_count
        n.call("vebs_gltf_set_animation", self, _utf8(name), t.ctypes.data if t.size else None, t.size,
               w.ctypes.data if w.size else None, per_frame)

    def write(self, path):
        n.call("vebs_gltf_write", self, _path(path))

    def to_bytes(self):
        """The GLB file as bytes."""
        return _glb_bytes("vebs_gltf_write_memory", self)


def export_glb(path, base, shapes, vedges=None, name=None, normals=False, ctx=None):
    """Writes `base` with one morph target per entry of `shapes` (dict name -> positions), and the
    virtual edges (a VirtualEdges or (m, 2) pairs) as a lines primitive when given."""
    with Gltf(base, name=name, normals=normals, ctx=ctx) as g:
        for shape_name, positions in shapes.items():
            g.add_morph(shape_name, positions)
        if vedges is not None:
            g.set_lines("virtual edges", getattr(vedges, "pairs", vedges))
        g.write(path)



class GltfFile(Handle):
    """A glTF file read whole (.glb, or .gltf with its buffers beside it), its meshes welded for the
    solve, written again with added morph targets and everything else kept (docs/gltf.md):

        with vebs.GltfFile("character.glb") as f:
            mesh = f.find_mesh("head")
            face = f.mesh(mesh)
            f.add_morph(mesh, "jawOpen", result)
            f.write("character_with_shapes.glb")
    """

    _destroy = "vebs_gltf_file_destroy"

    def __init__(self, path, ctx=None):
        super().__init__(n.new_handle("vebs_gltf_file_read", context_arg(ctx), _path(path)))

    @classmethod
    def from_bytes(cls, data, ctx=None):
        """A GLB (or a .gltf whose buffers are data: URIs) held in memory."""
        return cls._wrap(n.new_handle("vebs_gltf_file_read_memory", context_arg(ctx), bytes(data), len(data)))

    def find_mesh(self, name=None):
        """The index of the mesh named `name` (None: the first mesh)."""
        index = c_uint32()
        n.call("vebs_gltf_file_find_mesh", self, None if name is None else _utf8(name), ctypes.byref(index))
        return index.value

    def mesh(self, mesh=0):
        """The welded triangle mesh of meshes[mesh] (mesh-local coordinates) as a vebs.Mesh."""
        from .mesh import Mesh
        return Mesh._wrap(n.new_handle("vebs_gltf_file_get_mesh", self, mesh))

    def _counts(self, mesh):
        files, morphs = c_uint32(), c_uint32()
        n.call("vebs_gltf_file_get_counts", self, mesh, ctypes.byref(files), ctypes.byref(morphs))
        return files.value, morphs.value

    def morph_names(self, mesh=0):
        """The names of the mesh's morph targets as read."""
        names = []
        for k in range(self._counts(mesh)[1]):
            length = c_uint32()
            n.call("vebs_gltf_file_copy_morph_name", self, mesh, k, None, 0, ctypes.byref(length))
            buf = ctypes.create_string_buffer(length.value + 1)
            n.call("vebs_gltf_file_copy_morph_name", self, mesh, k, buf, length.value + 1, ctypes.byref(length))
            names.append(buf.value.decode("utf-8"))
        return names

    def morph(self, mesh, morph):
        """Morph target `morph`'s positions at the welded vertices, a new (n, 3) float64 array."""
        count = self.mesh(mesh).vertex_count
        out = np.empty((count, 3))
        n.call("vebs_gltf_file_copy_morph", self, mesh, morph, out.ctypes.data, count, 24, 2)
        return out

    def weld_map(self, mesh=0):
        """Per file vertex, the welded vertex it is a copy of (uint32 array)."""
        out = np.empty(self._counts(mesh)[0], dtype=np.uint32)
        n.call("vebs_gltf_file_copy_weld_map", self, mesh, out.ctypes.data, out.size)
        return out

    def add_morph(self, mesh, name, positions):
        """Adds a morph target to meshes[mesh]: `positions` at the welded vertices (mesh-local)."""
        keep, ptr, count, stride, kind = positions_arg(positions)
        n.call("vebs_gltf_file_add_morph", self, mesh, _utf8(name), ptr, count, stride, kind)

    def write(self, path):
        """Writes the file as GLB with the added morph targets."""
        n.call("vebs_gltf_file_write", self, _path(path))

    def to_bytes(self):
        """The GLB file with the added morph targets as bytes."""
        return _glb_bytes("vebs_gltf_file_write_memory", self)
