"""libvebs for Python: facial blendshape generation by deformation transfer with virtual-edge
constraints, through ctypes (nothing compiled) and NumPy.

    import vebs
    shapes, report = vebs.generate_blendshapes("neutral.obj", ["jawOpen.obj", "mouthPucker.obj"],
                                               "person.obj")

Classes own library handles (close(), `with`, or garbage collection, in any order): Context, Mesh,
VirtualEdges, Correspondence, Solver, Intersector, Gltf, Retarget, Rig. Arrays go in as float32 or float64
NumPy arrays of any row stride (coordinates contiguous) and come out as float64 (or into the caller's
array). Every failing library call raises vebs.Error with the status code and the library's message.
`vebs.demo` builds the embedded demo head; `vebs.batch` runs many targets on Dask.
"""
from ._native import Error, WRITTEN_FOR, version
from ._handles import Context
from .mesh import Mesh, read_labels
from .vedges import VirtualEdges, estimate_tau_d, estimate_tau_d_auto
from .corr import Correspondence, read_markers
from .solver import Solver, similarity_estimate
from .measures import Intersector, deviation, gap, separation
from .gltf import Gltf, export_glb
from .retarget import Retarget, blend_shapes
from .rig import Rig
from .pipeline import Generator, generate_blendshapes, save_blendshapes
from . import demo

__all__ = ["Error", "WRITTEN_FOR", "version", "Context", "Mesh", "read_labels", "VirtualEdges", "estimate_tau_d",
           "estimate_tau_d_auto", "Correspondence", "read_markers", "Solver", "Intersector", "deviation", "gap", "separation",
           "Gltf", "export_glb", "Retarget", "blend_shapes", "Rig", "Generator", "generate_blendshapes",
           "save_blendshapes", "demo"]
