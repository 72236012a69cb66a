"""libvebs for Blender: generate a character's shape keys from a template's by deformation transfer with
virtual-edge constraints (docs/blender.md).

The operator vebs.generate_blendshapes (3D view sidebar, tab "libvebs"; or from Python with the
template and target object names) reads the template's basis and shape keys and the target's mesh,
detects virtual edges on the target, assembles and factorizes once, solves every key in one batch and
writes one shape key per template key on the target. The `vebs` package and libvebs are found as
_library.py says; when they cannot be, the panel and the operator say why.
"""
bl_info = {
    "name": "libvebs blendshapes",
    "author": "libvebs developers",
    "version": (1, 0, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > libvebs",
    "description": "Generate a character's facial shape keys from a template by deformation transfer "
                   "with virtual-edge constraints",
    "doc_url": "",
    "category": "Animation",
}

if "bpy" in locals():  # a reload from Blender's scripts reload
    import importlib
    for _m in (_library, similarity, job, blendio, operator):  # noqa: F821
        importlib.reload(_m)
else:
    from . import _library, similarity, job, blendio, operator  # noqa: F401

import bpy  # noqa: E402,F401


def register():
    _library.load()  # tried once at enable time, so that the panel can say at once when it fails
    operator.register()


def unregister():
    operator.unregister()
