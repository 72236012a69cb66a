"""Example-based facial rigging (Li, Weise and Pauly 2010) with virtual edges in its reconstruction
step: the transferred blendshapes refined to reproduce example poses of the target (docs/rig.md)."""
from ctypes import POINTER as P, c_double, c_int32, c_int64, c_uint32, c_uint64, c_void_p

import numpy as np

from . import _native as n
from ._handles import FLOAT64, Handle, context_arg, double_array, enum_property
from .retarget import _mesh_pointers

_PROTOTYPES = {
    "vebs_rig_create": (c_int32, [c_void_p, c_void_p, c_void_p, c_uint32, c_void_p, c_uint32, c_void_p, c_uint64,
                                  P(c_void_p)]),
    "vebs_rig_destroy": (None, [c_void_p]),
    "vebs_rig_set_f64": (c_int32, [c_void_p, c_int32, c_double]),
    "vebs_rig_set_i32": (c_int32, [c_void_p, c_int32, c_int32]),
    "vebs_rig_get_f64": (c_int32, [c_void_p, c_int32, P(c_double)]),
    "vebs_rig_get_i32": (c_int32, [c_void_p, c_int32, P(c_int32)]),
    "vebs_rig_get_i64": (c_int32, [c_void_p, c_int32, P(c_int64)]),
    "vebs_rig_run": (c_int32, [c_void_p]),
    "vebs_rig_copy_shape": (c_int32, [c_void_p, c_uint32, c_void_p, c_uint32, c_uint32, c_int32]),
    "vebs_rig_copy_weights": (c_int32, [c_void_p, c_void_p, c_uint64]),
}
#: Rigging is newer than 1.0.0's first release: declared when the library exports it.
AVAILABLE = n.declare(_PROTOTYPES, optional=True) == set(_PROTOTYPES)

# Parameters (pinned numbers of vebs.h): name -> (key, is_real)
PARAMETERS = {"rounds": (1, False), "tolerance": (2, True), "beta_start": (3, True), "beta_end": (4, True),
              "eta_start": (5, True), "eta_end": (6, True), "kappa": (7, True), "theta": (8, True),
              "ve_floor": (11, True)}
#: Norms of the weight step (pinned numbers of vebs.h), over the target's edges or its vertices.
WEIGHT_NORMS = {"edges": 1, "vertices": 2}
WEIGHT_NORM = 9
#: Sources of the virtual-edge targets (pinned numbers of vebs.h): the examples' gaps or the template's.
VE_TARGETS = {"template": 1, "examples": 2}
VE_TARGET = 10
#: Weight fits (pinned numbers of vebs.h): every weight free, or the guesses' nonzeros with each
#: shape's scale anchored to its transfer's.
WEIGHT_FITS = {"free": 1, "anchored": 2}
WEIGHT_FIT = 12
I64_QUERIES = {"shape_count": 32, "example_count": 33, "rounds_run": 34}
F64_QUERIES = {"change": 35, "residual_rms": 36}


class Rig(Handle):
    """Refines a target's blendshapes with example poses of the target:

        solver = vebs.Solver(template_rest, target_rest, vedges=ve); solver.assemble()
        rig = vebs.Rig(solver, template_shapes, examples, initial_weights, rounds=10)
        rig.run()
        shapes, weights = rig.shapes, rig.weights

    `template_shapes` and `examples` are lists of Mesh (the template's and the target's topology);
    `initial_weights` is (examples, shapes) in [0, 1]. Parameters (rounds, tolerance, beta_start,
    beta_end, eta_start, eta_end, kappa, theta, ve_floor, weight_norm: "edges" (default) or "vertices",
    the norm of the weight step, ve_targets: "examples" (default) or "template", where the virtual
    edges' targets come from, and weight_fit: "anchored" (default) or "free", the weight step's
    treatment of the scale/weight trade) and queries (shape_count, example_count, rounds_run, change,
    residual_rms) are attributes."""

    _destroy = "vebs_rig_destroy"

    def __init__(self, solver, template_shapes, examples, initial_weights, ctx=None, **parameters):
        if not AVAILABLE:
            raise NotImplementedError("the loaded libvebs has no vebs_rig_* calls")
        shapes, examples = list(template_shapes), list(examples)
        w = double_array(initial_weights)
        if w.size != len(shapes) * len(examples):
            raise ValueError("initial_weights: %d values given, %d needed (examples x shapes)"
                             % (w.size, len(shapes) * len(examples)))
        super().__init__(n.new_handle("vebs_rig_create", context_arg(ctx), solver, _mesh_pointers(shapes),
                                      len(shapes), _mesh_pointers(examples), len(examples), w.ctypes.data, w.size))
        self._target_vertices = examples[0].vertex_count if examples else 0
        for name, value in parameters.items():
            setattr(self, name, value)

    def __getattr__(self, name):
        if name in PARAMETERS:
            key, real = PARAMETERS[name]
            return self._query("vebs_rig_get_f64" if real else "vebs_rig_get_i32", key, c_double if real else c_int32)
        if name in I64_QUERIES:
            return self._query("vebs_rig_get_i64", I64_QUERIES[name], c_int64)
        if name in F64_QUERIES:
            return self._query("vebs_rig_get_f64", F64_QUERIES[name], c_double)
        raise AttributeError(name)

    def __setattr__(self, name, value):
        if name in PARAMETERS:
            key, real = PARAMETERS[name]
            if real:
                n.call("vebs_rig_set_f64", self, key, float(value))
            else:
                n.call("vebs_rig_set_i32", self, key, int(value))
        elif name in I64_QUERIES or name in F64_QUERIES:
            raise AttributeError("%s is a query" % name)
        else:
            super().__setattr__(name, value)

    weight_norm = enum_property("vebs_rig_get_i32", "vebs_rig_set_i32", WEIGHT_NORM, WEIGHT_NORMS, "weight norm",
                                "The weight step's norm as its name (\"edges\" or \"vertices\").")
    ve_targets = enum_property("vebs_rig_get_i32", "vebs_rig_set_i32", VE_TARGET, VE_TARGETS, "virtual-edge targets",
                               "Where the virtual edges' targets come from (\"examples\" or \"template\").")
    weight_fit = enum_property("vebs_rig_get_i32", "vebs_rig_set_i32", WEIGHT_FIT, WEIGHT_FITS, "weight fit",
                               "The weight step's fit (\"anchored\" or \"free\").")

    def run(self):
        """Runs the method from the start; returns the status (0, or VEBS_WARNING_NOT_CONVERGED (2)
        when a positive tolerance was not reached)."""
        return n.call("vebs_rig_run", self)

    @property
    def shapes(self):
        """The refined blendshapes of the last run, (shapes, n, 3) float64."""
        count = self.shape_count
        out = np.empty((count, self._target_vertices, 3), dtype=np.float64)
        for s in range(count):
            n.call("vebs_rig_copy_shape", self, s, out[s].ctypes.data, self._target_vertices, 24, FLOAT64)
        return out

    @property
    def weights(self):
        """The fitted weights of the last run, (examples, shapes)."""
        out = np.empty((self.example_count, self.shape_count), dtype=np.float64)
        n.call("vebs_rig_copy_weights", self, out.ctypes.data, out.size)
        return out
