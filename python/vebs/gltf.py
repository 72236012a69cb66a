"""glTF 2.0 export: the target with one morph target per blendshape, as a GLB (see docs/gltf.md)."""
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
}
n.declare(_PROTOTYPES)

NORMALS, UNIT_SCALE, SPARSE, SPARSE_TOLERANCE, QUANTIZE = 1, 2, 3, 4, 5
MORPH_COUNT, VERTEX_COUNT = 32, 33


def _utf8(text):
    return text.encode("utf-8")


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
        size = c_uint64()
        n.call("vebs_gltf_write_memory", self, None, 0, ctypes.byref(size))
        buf = np.empty(size.value, dtype=np.uint8)
        n.call("vebs_gltf_write_memory", self, buf.ctypes.data, buf.size, ctypes.byref(size))
        return buf.tobytes()


def export_glb(path, base, shapes, vedges=None, name=None, normals=False, ctx=None):
    """Writes `base` with one morph target per entry of `shapes` (dict name -> positions), and the
    virtual edges (a VirtualEdges or (m, 2) pairs) as a lines primitive when given."""
    with Gltf(base, name=name, normals=normals, ctx=ctx) as g:
        for shape_name, positions in shapes.items():
            g.add_morph(shape_name, positions)
        if vedges is not None:
            g.set_lines("virtual edges", getattr(vedges, "pairs", vedges))
        g.write(path)
