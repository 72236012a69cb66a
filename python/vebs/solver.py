"""The solver: deformation transfer with the virtual-edge energy, factorized once, solved per shape
(see docs/energy.md for the energies)."""
import ctypes
from ctypes import POINTER as P, c_double, c_int32, c_int64, c_uint32, c_uint64, c_void_p

import numpy as np

from . import _native as n
from ._handles import Handle, context_arg, double_array, enum_property, index_array, positions_arg, positions_out, \
    stack_arg, stack_out
from .corr import Correspondence

_PROTOTYPES = {
    "vebs_solver_create": (c_int32, [c_void_p, c_void_p, c_void_p, c_void_p, P(c_void_p)]),
    "vebs_solver_destroy": (None, [c_void_p]),
    "vebs_solver_set_f64": (c_int32, [c_void_p, c_int32, c_double]),
    "vebs_solver_set_i32": (c_int32, [c_void_p, c_int32, c_int32]),
    "vebs_solver_get_f64": (c_int32, [c_void_p, c_int32, P(c_double)]),
    "vebs_solver_get_i32": (c_int32, [c_void_p, c_int32, P(c_int32)]),
    "vebs_solver_get_i64": (c_int32, [c_void_p, c_int32, P(c_int64)]),
    "vebs_solver_bounds_f64": (c_int32, [c_int32, P(c_double), P(c_double)]),
    "vebs_solver_set_vedges": (c_int32, [c_void_p, c_void_p]),
    "vebs_solver_set_pins": (c_int32, [c_void_p, c_void_p, c_uint32]),
    "vebs_solver_assemble": (c_int32, [c_void_p]),
    "vebs_solver_copy_triangle_flags": (c_int32, [c_void_p, c_void_p, c_uint32]),
    "vebs_solver_copy_alignment": (c_int32, [c_void_p, c_void_p, c_uint32]),
    "vebs_solver_copy_working_target": (c_int32, [c_void_p, c_void_p, c_uint32, c_uint32, c_int32]),
    "vebs_similarity_estimate": (c_int32, [c_void_p, c_void_p, c_void_p, c_uint32, c_void_p]),
    "vebs_solver_solve": (c_int32, [c_void_p, c_void_p, c_uint32, c_uint32, c_int32, c_void_p, c_void_p, c_uint32,
                                    c_uint32, c_int32]),
    "vebs_solver_solve_batch": (c_int32, [c_void_p, c_uint32, c_void_p, c_uint32, c_uint64, c_uint32, c_int32,
                                          c_void_p, c_void_p, c_uint32, c_uint64, c_uint32, c_int32]),
    "vebs_solver_solve_gradients": (c_int32, [c_void_p, c_uint32, c_void_p, c_uint32, c_void_p, c_uint32,
                                              c_uint64, c_uint32, c_int32, c_void_p, c_void_p, c_uint32, c_uint64,
                                              c_uint32, c_int32]),
}
n.declare(_PROTOTYPES)

#: Virtual-edge target modes (pinned numbers of vebs.h).
MODES = {"gradient": 1, "source_relative": 2, "closing_relative": 3, "one_sided": 4}
ALPHA, EPS, VE_MODE, ALIGN, VE_FLOOR = 1, 2, 3, 4, 5
#: Alignment modes (pinned numbers of vebs.h).
ALIGNS = {"none": 0, "auto": 1, "always": 2}
QUERIES = {"degenerate_triangle_count": 32, "vedge_count": 33, "unknown_count": 34, "nonzero_count": 35}
ASSEMBLED, ALIGNED, ALIGN_ANGLE = 36, 37, 41


def parameter_bounds(name):
    """Inclusive (min, max) of "alpha", "eps" or "ve_floor"."""
    lo, hi = c_double(), c_double()
    n.call("vebs_solver_bounds_f64", {"alpha": ALPHA, "eps": EPS, "ve_floor": VE_FLOOR}[name], ctypes.byref(lo),
           ctypes.byref(hi))
    return lo.value, hi.value


class Solver(Handle):
    """Transfers deformations of `source_rest` onto `target_rest` through `corr` (identity when None).

        solver = vebs.Solver(source_rest, target, vedges=ve, alpha=1.0)
        solver.assemble()
        shape = solver.solve(source_pose)          # (n, 3) float64
        shapes = solver.solve_batch(source_stack)  # (s, n, 3)

    alpha (virtual-edge weight), eps (anchor weight), mode ("gradient", "source_relative",
    "closing_relative", "one_sided") and ve_floor (one_sided's floor) are attributes. Changing alpha, eps, the virtual edges or the pins makes an
    assembled solver stale: assemble() again. An assembled solver may be shared by threads that each
    solve (the library releases the GIL during a solve)."""

    _destroy = "vebs_solver_destroy"

    def __init__(self, source_rest, target_rest, corr=None, ctx=None, alpha=None, eps=None, mode=None,
                 vedges=None, pins=None):
        if corr is None:
            corr = Correspondence.identity(source_rest, target_rest, ctx)
        super().__init__(n.new_handle("vebs_solver_create", context_arg(ctx), source_rest, target_rest, corr))
        self._target_count = target_rest.vertex_count
        self._triangle_count = target_rest.triangle_count
        self._pin_count = 0
        if alpha is not None:
            self.alpha = alpha
        if eps is not None:
            self.eps = eps
        if mode is not None:
            self.mode = mode
        if vedges is not None:
            self.set_vedges(vedges)
        if pins is not None:
            self.set_pins(pins)

    @property
    def alpha(self):
        return self._query("vebs_solver_get_f64", ALPHA, c_double)

    @alpha.setter
    def alpha(self, value):
        n.call("vebs_solver_set_f64", self, ALPHA, float(value))

    @property
    def eps(self):
        return self._query("vebs_solver_get_f64", EPS, c_double)

    @eps.setter
    def eps(self, value):
        n.call("vebs_solver_set_f64", self, EPS, float(value))

    @property
    def ve_floor(self):
        """The one_sided mode's floor: a fraction in [0, 1] of the source's relative gap."""
        return self._query("vebs_solver_get_f64", VE_FLOOR, c_double)

    @ve_floor.setter
    def ve_floor(self, value):
        n.call("vebs_solver_set_f64", self, VE_FLOOR, float(value))

    mode = enum_property("vebs_solver_get_i32", "vebs_solver_set_i32", VE_MODE, MODES, "virtual-edge mode",
                         "The virtual-edge target mode as its name.")

    align = enum_property("vebs_solver_get_i32", "vebs_solver_set_i32", ALIGN, ALIGNS, "alignment",
                          "'always': solve on the target mapped into the source's frame by the estimated "
                          "similarity, results back in the target's; 'auto' (default): as 'always' when the "
                          "estimate is clearly away from the identity (scale off 1 by 5%, 5 degrees, the "
                          "centroid moved by 5% of the bounding-box diagonal), else as 'none': on the target "
                          "as given. See aligned.")

    @property
    def alignment(self):
        """The similarity estimated at creation, target = scale * rotation @ source + translation:
        (scale, rotation (3, 3), translation (3,)). Raises Error when no similarity follows (a mirror,
        points on a line)."""
        out = np.empty(13)
        n.call("vebs_solver_copy_alignment", self, out.ctypes.data, 13)
        return float(out[0]), out[1:10].reshape(3, 3).copy(), out[10:13].copy()

    @property
    def alignment_angle(self):
        """The rotation angle of the estimated similarity, degrees in [0, 180]."""
        return self._query("vebs_solver_get_f64", ALIGN_ANGLE, c_double)

    @property
    def working_target(self):
        """The target rest in the frame the solver works in, (n, 3) float64."""
        out = np.empty((self._target_count, 3))
        n.call("vebs_solver_copy_working_target", self, out.ctypes.data, self._target_count, 24, 2)
        return out

    def set_vedges(self, vedges):
        """Uses the current edges of a VirtualEdges (copied now), or none for None."""
        n.call("vebs_solver_set_vedges", self, vedges)

    def set_pins(self, vertices):
        """Pins target vertices (eliminated from the system); empty or None removes the pins."""
        v = index_array([] if vertices is None else vertices).ravel()
        n.call("vebs_solver_set_pins", self, v.ctypes.data if v.size else None, v.size)
        self._pin_count = v.size

    def assemble(self):
        """Builds and factorizes the normal equations. Returns the status: 0, or the warning
        VEBS_WARNING_DEGENERATE (1) when some target triangles were left out of the transfer term."""
        return n.call("vebs_solver_assemble", self)

    @property
    def assembled(self):
        """True when assembled and not stale."""
        return bool(self._query("vebs_solver_get_i32", ASSEMBLED, c_int32))

    @property
    def aligned(self):
        """True when the solver works in the source's frame (the estimated similarity applied)."""
        return bool(self._query("vebs_solver_get_i32", ALIGNED, c_int32))

    def __getattr__(self, name):
        if name in QUERIES:
            return self._query("vebs_solver_get_i64", QUERIES[name], c_int64)
        raise AttributeError(name)

    @property
    def triangle_flags(self):
        """One bool per target triangle: True where it is left out of the transfer term."""
        out = np.empty(self._triangle_count, dtype=np.uint8)
        n.call("vebs_solver_copy_triangle_flags", self, out.ctypes.data, out.size)
        return out.astype(bool)

    def _pin_values(self, pins, shapes):
        if pins is None:
            return None, None
        p = double_array(pins)
        if p.size != 3 * self._pin_count * shapes:
            raise ValueError("pin positions: %d values given, %d needed (3 per pin%s)"
                             % (p.size, 3 * self._pin_count * shapes, " per shape" if shapes > 1 else ""))
        return p, p.ctypes.data

    def solve(self, source_positions, pins=None, out=None, dtype=np.float64):
        """Transfers one source pose ((n, 3) float32/float64, any row stride). `pins`: None for the
        default pin values, or (pins, 3) positions. Returns the target pose: a new (n, 3) array of
        `dtype`, or `out` (written in place, any row stride)."""
        keep, ptr, count, stride, kind = positions_arg(source_positions, "source positions")
        pkeep, pptr = self._pin_values(pins, 1)
        out, optr, cap, ostride, okind = positions_out(out, self._target_count, dtype)
        n.call("vebs_solver_solve", self, ptr, count, stride, kind, pptr, optr, cap, ostride, okind)
        return out

    def solve_batch(self, source_stack, pins=None, out=None, dtype=np.float64):
        """Transfers a stack of poses ((s, n, 3), any shape and row strides) at once. `pins`: None, or
        (s, pins, 3). Returns a new (s, n, 3) array of `dtype`, or `out` written in place."""
        keep, ptr, shapes, count, shape_stride, stride, kind = stack_arg(source_stack, "source shapes")
        pkeep, pptr = self._pin_values(pins, shapes)
        out, optr, cap, oshape, ostride, okind = stack_out(out, shapes, self._target_count, dtype)
        n.call("vebs_solver_solve_batch", self, shapes, ptr, count, shape_stride, stride, kind, pptr, optr, cap,
               oshape, ostride, okind)
        return out

    def solve_gradients(self, gradients, source_stack, pins=None, out=None, dtype=np.float64):
        """As solve_batch with given per-triangle gradients ((s, triangles, 3, 3) row-major) in place
        of the source's deformation gradients in the transfer term."""
        keep, ptr, shapes, count, shape_stride, stride, kind = stack_arg(source_stack, "source shapes")
        g = double_array(gradients)
        if g.size != shapes * self._triangle_count * 9:
            raise ValueError("gradients: %d values given, %d needed (9 per target triangle per shape)"
                             % (g.size, shapes * self._triangle_count * 9))
        pkeep, pptr = self._pin_values(pins, shapes)
        out, optr, cap, oshape, ostride, okind = stack_out(out, shapes, self._target_count, dtype)
        n.call("vebs_solver_solve_gradients", self, shapes, g.ctypes.data, self._triangle_count, ptr, count,
               shape_stride, stride, kind, pptr, optr, cap, oshape, ostride, okind)
        return out


def similarity_estimate(source, target, weights=None):
    """The similarity mapping `source` points onto `target` points best (weighted least squares,
    closed form): (scale, rotation (3, 3), translation (3,)) with target ~ scale * rotation @ p +
    translation. Raises Error for a mirror (naming the axis to flip), points on a line, or fewer than 3."""
    a, b = double_array(source).reshape(-1, 3), double_array(target).reshape(-1, 3)
    if a.shape != b.shape:
        raise ValueError("similarity_estimate: %d source points, %d target points" % (len(a), len(b)))
    w = None if weights is None else double_array(weights).ravel()
    if w is not None and w.size != len(a):
        raise ValueError("similarity_estimate: %d weights for %d points" % (w.size, len(a)))
    out = np.empty(13)
    n.call("vebs_similarity_estimate", a.ctypes.data, b.ctypes.data, None if w is None else w.ctypes.data, len(a),
           out.ctypes.data)
    return float(out[0]), out[1:10].reshape(3, 3).copy(), out[10:13].copy()
