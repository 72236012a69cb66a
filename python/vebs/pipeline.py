"""The whole job in one call: a template's blendshapes transferred onto a target, with virtual edges.

    shapes, report = vebs.generate_blendshapes("neutral.obj", ["jawOpen.obj", ...], "person.obj")

`Generator` is the same job split where a host wants to cache: prepare once per target (virtual-edge
detection, solver assembly), then solve shapes on demand.
"""
import os
import threading
import time

import numpy as np

from . import _handles
from ._native import Error
from .corr import Correspondence, read_markers
from .measures import Intersector
from .mesh import Mesh, as_mesh, read_labels
from .solver import Solver
from .vedges import VirtualEdges

#: Part pairs counted per shape when labels are given (ICT-FaceKit's part numbers).
PART_PAIRS = {"skin_mouth_socket": (0, 2), "skin_eye_sockets": (0, 3)}

#: Default thinning spacing in mean target edge lengths: the product default of `vebs transfer`
#: (programs/vebs/cmd_transfer.c), the widest spacing at which the ICT head's shapes keep every skin /
#: mouth-socket pair out with alpha 1.
DEFAULT_THIN_EDGES = 0.4

#: The options that change results, with their defaults (None: the library's default or estimate;
#: thin None: DEFAULT_THIN_EDGES x the target's mean edge length, 0: no thinning).
OPTIONS = {"ve": True, "ve_mode": None, "alpha": None, "eps": None, "tau_d": None, "tau_f": None,
           "per_vertex": None, "cross_components": None, "thin": None, "mask": None, "ranges": None,
           "vedges": None, "pins": None, "corr": None, "markers": None, "marker_options": None,
           "source_ranges": None, "align": None}


def _name_of(path):
    return os.path.splitext(os.path.basename(os.fspath(path)))[0]


def shape_dict(source_shapes):
    """Source shapes as an ordered dict name -> value: a dict is taken as it is; a list of OBJ paths
    is named by file name without extension."""
    if isinstance(source_shapes, dict):
        return dict(source_shapes)
    out = {}
    for item in source_shapes:
        if not isinstance(item, (str, bytes, os.PathLike)):
            raise TypeError("a list of source shapes must hold OBJ paths (use a dict name -> array otherwise)")
        name = _name_of(item)
        if name in out:
            raise ValueError("two source shapes are named %r" % name)
        out[name] = item
    return out


def _positions(value, ctx):
    if isinstance(value, Mesh):
        return value.positions
    if isinstance(value, (str, bytes, os.PathLike)):
        with Mesh.load_obj(value, ctx) as m:
            return m.positions
    return np.asarray(value)


def _labels(value):
    if value is None:
        return None
    if isinstance(value, (str, bytes, os.PathLike)):
        return read_labels(value)
    return _handles.label_array(value)


class Generator:
    """One target prepared for transfer: virtual edges detected on the target rest (unless ve=False
    or `vedges` given: a VirtualEdges or (m, 2) pairs), the solver assembled. Then solve(shapes) as
    often as wanted. Options (keywords): ve, ve_mode, alpha, eps, tau_d (None: estimated), tau_f,
    per_vertex, cross_components, thin (spacing in mesh units; None: 0.4 x the target's mean edge
    length, as vebs transfer; 0: every detected edge), mask / ranges (detection vertices),
    vedges, pins (target vertices), corr (a Correspondence; identity when None), markers ((m, 2) pairs
    source vertex, target vertex, or a marker file: marker correspondence for a target of another
    topology, with marker_options such as schedule, w_smooth, cutoff), source_ranges (inclusive vertex
    ranges the source rest and shapes are cut to, e.g. [(0, 14061)] for ICT's face), labels /
    source_labels (per-vertex parts, arrays or files, for the per-shape intersection counts; source
    labels are given on the uncut source), part_pairs, threads, ctx."""

    def __init__(self, source_rest, target, labels=None, source_labels=None, part_pairs=None, threads=1,
                 ctx=None, **options):
        unknown = set(options) - set(OPTIONS)
        if unknown:
            raise TypeError("unknown option(s) %s (have %s)" % (", ".join(sorted(unknown)), ", ".join(OPTIONS)))
        o = dict(OPTIONS, **options)
        t0 = time.perf_counter()
        self._owned = []  # handles made here, closed by close(); the caller's own stay open
        self.ctx = ctx if ctx is not None else self._own(_handles.Context(threads=threads))
        self.source_rest = self._own_new(as_mesh(source_rest, self.ctx, name="source_rest"), source_rest)
        self.target = self._own_new(as_mesh(target, self.ctx, name="target"), target)
        self.labels = _labels(labels)
        self.source_labels = _labels(source_labels)
        if self.source_labels is None and self.labels is not None \
                and self.source_rest.vertex_count == self.target.vertex_count:
            self.source_labels = self.labels
        self._source_index = None  # the kept source vertices when the source is cut
        self._source_full_count = self.source_rest.vertex_count
        if o["source_ranges"] is not None:
            cut, self._source_index = self.source_rest.subset(o["source_ranges"])
            self.source_rest = self._own(cut)
            if self.source_labels is not None:
                self.source_labels = self.source_labels[self._source_index]
        self.part_pairs = dict(PART_PAIRS if part_pairs is None else part_pairs)
        seconds = {"load": time.perf_counter() - t0}

        if o["corr"] is not None:
            corr = o["corr"]
        elif o["markers"] is not None:
            # As vebs transfer: the fit starts from the template moved by the markers' similarity.
            marker_options = dict({"align": 0 if o["align"] == "none" else 1}, **(o["marker_options"] or {}))
            corr = self._own(Correspondence.from_markers(self.source_rest, self.target, self._markers(o["markers"]),
                                                         self.ctx, **marker_options))
        else:
            corr = self._own(Correspondence.identity(self.source_rest, self.target, self.ctx))
        self.corr = corr
        self.solver = self._own(Solver(self.source_rest, self.target, corr, ctx=self.ctx, alpha=o["alpha"],
                                       eps=o["eps"], mode=o["ve_mode"], pins=o["pins"]))
        if o["align"] is not None:
            self.solver.align = o["align"]

        t = time.perf_counter()
        self.vedges = None
        if isinstance(o["vedges"], VirtualEdges):
            self.vedges = o["vedges"]
        elif o["vedges"] is not None:
            self.vedges = self._own(VirtualEdges.from_pairs(self.target, o["vedges"], self.ctx))
        elif o["ve"]:
            # Detected on the target in the solver's frame, as vebs transfer does: the edges do not depend
            # on the target's units and pose.
            working = self._own(self.target.with_positions(self.solver.working_target))
            params = {k: o[k] for k in ("tau_f", "per_vertex", "cross_components") if o[k] is not None}
            thin = DEFAULT_THIN_EDGES * working.mean_edge_length if o["thin"] is None else o["thin"]
            self.vedges = self._own(VirtualEdges.detect(working, ctx=self.ctx, tau_d=o["tau_d"], thin=thin,
                                                        mask=o["mask"], ranges=o["ranges"], **params))
        seconds["detect"] = time.perf_counter() - t
        if self.vedges is not None:
            self.solver.set_vedges(self.vedges)
        t = time.perf_counter()
        status = self.solver.assemble()
        seconds["assemble"] = time.perf_counter() - t

        parameters = {"ve": self.vedges is not None, "alpha": self.solver.alpha, "eps": self.solver.eps,
                      "ve_mode": self.solver.mode, "align": self.solver.align}
        if self.vedges is not None:
            parameters.update(tau_d=self.vedges.tau_d, tau_f=self.vedges.tau_f, per_vertex=self.vedges.per_vertex,
                              cross_components=self.vedges.cross_components, thin=self.vedges.thin_radius)
        self.report = {
            "vertex_count": self.target.vertex_count, "triangle_count": self.target.triangle_count,
            "virtual_edges": 0 if self.vedges is None else self.vedges.edge_count,
            "parameters": parameters,
            "solver": {"unknowns": self.solver.unknown_count, "nonzeros": self.solver.nonzero_count,
                       "degenerate_triangles": self.solver.degenerate_triangle_count, "assemble_status": status},
            "alignment": self._alignment(),
            "seconds": seconds,
        }
        self._source_isect = self._target_isect = None
        self._measure_lock = threading.Lock()  # intersectors are one-thread objects; solves are not

    def _alignment(self):
        """The solver's estimate (target = scale * rotation @ source + translation) and whether the
        solver applied it; the estimate is None when no similarity follows (a mirror, points on a line)
        and the alignment is off."""
        try:
            scale, _, translation = self.solver.alignment
            estimate = {"scale": scale, "rotation_degrees": self.solver.alignment_angle,
                        "translation": translation.tolist()}
        except Error:
            estimate = None
        return {"estimate": estimate, "applied": self.solver.aligned}

    def _own(self, handle):
        self._owned.append(handle)
        return handle

    def _own_new(self, mesh, given):
        return mesh if mesh is given else self._own(mesh)

    def close(self):
        """Releases the handles made here (the caller's own meshes and edges stay open)."""
        for h in reversed(self._owned):
            h.close()
        self._owned = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def solve(self, source_shapes, batch=False, dtype=np.float64):
        """Transfers source shapes (dict name -> Mesh, array or OBJ path; or a list of OBJ paths).
        Returns (dict name -> (n, 3) array, info) where info holds "shapes" (name -> per-shape report:
        new intersecting pairs when labels were given) and "seconds" (solve, measure). Shapes are
        solved one by one, so a shape's result does not depend on which shapes it is solved with
        (and equals vebs demo's); `batch` solves them in multi-right-hand-side passes instead, faster
        for many shapes, equal to the one-by-one results to rounding (about 1e-14 relative)."""
        items = shape_dict(source_shapes)
        names = list(items)
        stack = np.stack([self._cut(_positions(items[k], self.ctx)) for k in names]) if names else \
            np.empty((0, self.source_rest.vertex_count, 3))
        t = time.perf_counter()
        if batch and names:
            out = self.solver.solve_batch(stack, dtype=dtype)
        else:
            out = np.empty((len(names), self.target.vertex_count, 3), dtype=dtype)
            for k in range(len(names)):
                self.solver.solve(stack[k], out=out[k])
        solve_seconds = time.perf_counter() - t
        results = {name: out[k] for k, name in enumerate(names)}
        rows = {name: {} for name in names}
        t = time.perf_counter()
        if self.labels is not None:
            with self._measure_lock:
                for k, name in enumerate(names):
                    rows[name]["new_pairs"] = self._new_pairs(stack[k], out[k])
        return results, {"shapes": rows, "seconds": {"solve": solve_seconds, "measure": time.perf_counter() - t}}

    def _markers(self, markers):
        """Marker pairs with their source vertices in the (cut) source rest's numbering."""
        if isinstance(markers, (str, bytes, os.PathLike)):
            markers = read_markers(markers, self.ctx)
        m = np.array(markers, dtype=np.int64).reshape(-1, 2)
        if self._source_index is None:
            return m
        new_index = np.full(self._source_full_count, -1, dtype=np.int64)
        new_index[self._source_index] = np.arange(self._source_index.size)
        for i, v in enumerate(m[:, 0]):
            if not 0 <= v < self._source_full_count or new_index[v] < 0:
                raise ValueError("marker %d names source vertex %d, which %s" % (
                    i + 1, v, "source_ranges cut away" if 0 <= v < self._source_full_count else
                    "is past the source's vertex count"))
        m[:, 0] = new_index[m[:, 0]]
        return m

    def _cut(self, positions):
        return positions if self._source_index is None else np.asarray(positions)[self._source_index]

    def _new_pairs(self, source, result):
        """Pairs of the part pairs new against each rest pose, in the source shape and in the result."""
        if self._target_isect is None:
            self._target_isect = self._own(Intersector(self.target, self.labels, self.ctx))
            if self.source_labels is not None:
                self._source_isect = self._own(Intersector(self.source_rest, self.source_labels, self.ctx))
        self._target_isect.update(result)
        if self._source_isect is not None:
            self._source_isect.update(source)
        counts = {}
        for key, (p, q) in self.part_pairs.items():
            counts[key] = {"result": self._target_isect.count(p, q, only_new=True)}
            if self._source_isect is not None:
                counts[key]["source"] = self._source_isect.count(p, q, only_new=True)
        return counts


def generate_blendshapes(source_rest, source_shapes, target, batch=False, dtype=np.float64, **options):
    """Transfers every source shape onto `target` with virtual edges in one call; returns (dict
    name -> (n, 3) array, report). The defaults are vebs transfer's: tau_d estimated from the target,
    tau_f 2, 3 edges per vertex, thinning at 0.4 mean edge lengths, closing-relative mode, alpha 1,
    eps 1e-3.

    `source_rest` and `target` are Mesh objects or OBJ paths; `source_shapes` a dict name -> Mesh,
    array or OBJ path, or a list of OBJ paths (named by file). Options are Generator's (ve, ve_mode,
    alpha, eps, tau_d, tau_f, per_vertex, cross_components, thin, mask, ranges, vedges, pins, corr,
    markers, marker_options, source_ranges, align, labels, source_labels, part_pairs, threads, ctx) and
    `batch` is Generator.solve's (vebs transfer solves in one batch: batch=True gives its numbers).
    The report holds the counts, the parameters in force, the solver's size, timings in seconds
    (load, detect, assemble, solve, measure, total), the alignment (the estimate and whether it was
    applied, as vebs transfer's report), and per shape, with labels, the new intersecting pairs of skin
    against the sockets in source and result."""
    t0 = time.perf_counter()
    with Generator(source_rest, target, **options) as g:
        results, info = g.solve(source_shapes, batch=batch, dtype=dtype)
        report = dict(g.report, shape_count=len(results), shapes=info["shapes"])
        report["seconds"] = dict(g.report["seconds"], **info["seconds"], total=time.perf_counter() - t0)
    return results, report


def save_blendshapes(shapes, target, out_dir, like=None, digits=0):
    """Writes each shape as OUT_DIR/<name>.obj on the target's topology (a Mesh or an OBJ path): like
    the OBJ file `like` (its uv, normals, groups and polygons kept; by default the target's file when
    `target` is a path), or as plain OBJ with like=False or a Mesh target. Returns the paths."""
    if like is None and isinstance(target, (str, bytes, os.PathLike)):
        like = target
    target = as_mesh(target)
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for name, positions in shapes.items():
        path = os.path.join(out_dir, name + ".obj")
        with target.with_positions(positions) as m:
            if not like:
                m.save_obj(path, digits)
            else:
                m.save_like(like, path, digits)
        paths.append(path)
    return paths
