"""Correspondence between source (template) triangles and target triangles: the identity for a target
of the template's topology, markers (Sumner and Popovic 2004, section 5) or the host's own triangle pairs
for one of another topology (see docs/correspondence.md)."""
import ctypes
from ctypes import POINTER as P, c_char_p, c_double, c_int32, c_int64, c_uint32, c_void_p

import numpy as np

from . import _native as n
from ._handles import Handle, context_arg, double_array, index_array
from .mesh import Mesh, _path

_PROTOTYPES = {
    "vebs_corr_identity": (c_int32, [c_void_p, c_void_p, c_void_p, P(c_void_p)]),
    "vebs_corr_destroy": (None, [c_void_p]),
    "vebs_corr_get_i64": (c_int32, [c_void_p, c_int32, P(c_int64)]),
    "vebs_corr_copy_pairs": (c_int32, [c_void_p, c_void_p, c_uint32]),
    "vebs_corr_options_create": (c_int32, [c_void_p, P(c_void_p)]),
    "vebs_corr_options_destroy": (None, [c_void_p]),
    "vebs_corr_options_set_f64": (c_int32, [c_void_p, c_int32, c_double]),
    "vebs_corr_options_set_schedule": (c_int32, [c_void_p, c_void_p, c_uint32]),
    "vebs_corr_from_markers": (c_int32, [c_void_p, c_void_p, c_void_p, c_void_p, c_uint32, c_void_p, P(c_void_p)]),
    "vebs_corr_from_vertices": (c_int32, [c_void_p, c_void_p, c_void_p, P(c_void_p)]),
    "vebs_corr_from_pairs": (c_int32, [c_void_p, c_void_p, c_void_p, c_void_p, c_uint32, P(c_void_p)]),
    "vebs_markers_read": (c_int32, [c_void_p, c_char_p, c_void_p, c_uint32, P(c_uint32)]),
    "vebs_corr_get_f64": (c_int32, [c_void_p, c_int32, P(c_double)]),
    "vebs_corr_copy_vertex_points": (c_int32, [c_void_p, c_void_p, c_void_p, c_uint32]),
    "vebs_corr_fitted_source": (c_int32, [c_void_p, P(c_void_p)]),
}
n.declare(_PROTOTYPES)

PAIR_COUNT = 1
#: Marker options (pinned keys of vebs.h).
MARKER_OPTIONS = {"w_smooth": 1, "w_identity": 2, "cutoff": 3, "centroid_threshold": 4, "align": 5}
I64_QUERIES = {"identity_pair_count": 2, "matched_vertex_count": 32, "step_count": 33, "factorization_count": 34}
F64_QUERIES = {"fit_mean_distance": 40, "fit_rms_distance": 41, "fit_max_distance": 42,
               "target_mean_distance": 43, "target_max_distance": 44, "centroid_threshold": 45}


class _MarkerOptions(Handle):
    _destroy = "vebs_corr_options_destroy"

    def __init__(self, ctx, schedule, values):
        super().__init__(n.new_handle("vebs_corr_options_create", context_arg(ctx)))
        for name, value in values.items():
            if name not in MARKER_OPTIONS:
                raise TypeError("unknown marker option %r (have %s, schedule)" % (name, ", ".join(MARKER_OPTIONS)))
            n.call("vebs_corr_options_set_f64", self, MARKER_OPTIONS[name], float(value))
        if schedule is not None:
            w = double_array(schedule).ravel()
            n.call("vebs_corr_options_set_schedule", self, w.ctypes.data if w.size else None, w.size)


def read_markers(path, ctx=None):
    """A marker file (`source_vertex target_vertex` per line, '#' comments) as (m, 2) uint32."""
    count = c_uint32()
    n.call("vebs_markers_read", context_arg(ctx), _path(path), None, 0, ctypes.byref(count))
    out = np.empty((count.value, 2), dtype=np.uint32)
    n.call("vebs_markers_read", context_arg(ctx), _path(path), out.ctypes.data, out.shape[0], ctypes.byref(count))
    return out
#: The source index of a pair that asks for the identity deformation of its target triangle.
NO_SOURCE = 0xFFFFFFFF


class Correspondence(Handle):
    """Which source triangle deforms which target triangle: `Correspondence.identity(source_rest,
    target_rest)` when both share a topology; `from_markers` or `from_pairs` otherwise. Queries
    (pair_count, identity_pair_count; for markers matched_vertex_count, step_count,
    factorization_count, fit_mean_distance, fit_rms_distance, fit_max_distance, target_mean_distance,
    target_max_distance, centroid_threshold) are attributes."""

    _destroy = "vebs_corr_destroy"

    def _set_counts(self, target_rest):
        self._target_vertices = target_rest.vertex_count
        return self

    @classmethod
    def identity(cls, source_rest, target_rest, ctx=None):
        """Triangle t to triangle t (and vertex v to vertex v); Error MISMATCH when the triangle lists
        differ."""
        return cls._wrap(n.new_handle("vebs_corr_identity", context_arg(ctx), source_rest,
                                      target_rest))._set_counts(target_rest)

    @classmethod
    def from_vertices(cls, source_rest, target_rest, ctx=None):
        """The source's vertices with the target's own triangles (quads split otherwise, corner lists
        started elsewhere): every target triangle paired with the source triangles covering it."""
        return cls._wrap(n.new_handle("vebs_corr_from_vertices", context_arg(ctx), source_rest,
                                      target_rest))._set_counts(target_rest)

    @classmethod
    def from_markers(cls, source_rest, target_rest, markers, ctx=None, schedule=None, **options):
        """Marker correspondence: `markers` (m, 2) pairs (source vertex, target vertex), or a marker
        file's path. Options: w_smooth, w_identity, cutoff, centroid_threshold (0: derived), align (1: start
        the fit from the source moved by the markers' similarity; default 0), and
        `schedule`, the closeness weights w_C after the first solve (default 1, 50, 500, 5000)."""
        if isinstance(markers, (str, bytes)) or hasattr(markers, "__fspath__"):
            markers = read_markers(markers, ctx)
        m = index_array(markers, 2, "markers")
        opts = _MarkerOptions(ctx, schedule, options) if (options or schedule is not None) else None
        try:
            return cls._wrap(n.new_handle("vebs_corr_from_markers", context_arg(ctx), source_rest, target_rest,
                                          m.ctypes.data, m.shape[0], opts))._set_counts(target_rest)
        finally:
            if opts is not None:
                opts.close()

    @classmethod
    def from_pairs(cls, source_rest, target_rest, pairs, ctx=None):
        """The host's own (source triangle, target triangle) pairs; unpaired target triangles get the
        identity deformation."""
        p = index_array(pairs, 2, "pairs")
        return cls._wrap(n.new_handle("vebs_corr_from_pairs", context_arg(ctx), source_rest, target_rest,
                                      p.ctypes.data, p.shape[0]))._set_counts(target_rest)

    def __getattr__(self, name):
        if name in I64_QUERIES:
            return self._query("vebs_corr_get_i64", I64_QUERIES[name], c_int64)
        if name in F64_QUERIES:
            return self._query("vebs_corr_get_f64", F64_QUERIES[name], c_double)
        raise AttributeError(name)

    @property
    def vertex_points(self):
        """Every target vertex's corresponding source point: ((n, 3) uint32 source vertices, (n, 3)
        barycentric weights)."""
        v = np.empty((self._target_vertices, 3), dtype=np.uint32)
        w = np.empty((self._target_vertices, 3), dtype=np.float64)
        n.call("vebs_corr_copy_vertex_points", self, v.ctypes.data, w.ctypes.data, v.shape[0])
        return v, w

    def fitted_source(self):
        """The source rest deformed onto the target by the marker fit (a new Mesh)."""
        return Mesh._wrap(n.new_handle("vebs_corr_fitted_source", self))

    @property
    def pair_count(self):
        return self._query("vebs_corr_get_i64", PAIR_COUNT, c_int64)

    def __len__(self):
        return self.pair_count

    @property
    def pairs(self):
        """(m, 2) uint32: (source triangle, target triangle); a source of NO_SOURCE asks for the
        identity deformation on its target triangle."""
        out = np.empty((self.pair_count, 2), dtype=np.uint32)
        n.call("vebs_corr_copy_pairs", self, out.ctypes.data, out.shape[0])
        return out
