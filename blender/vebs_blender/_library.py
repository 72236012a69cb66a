"""Finding the `vebs` package and, through it, libvebs.

Tried in order: an already importable `vebs` (the installed python3-vebs, or PYTHONPATH), the copy
bundled inside this add-on (the zip built by `vebs_blender_zip` carries python/vebs as
vebs_blender/vebs), then a `vebs` folder beside this add-on's real location (the add-on installed by
`cmake --install` next to the package, linked into Blender's add-on folder). Each copy finds libvebs
itself (VEBS_LIBRARY, the installed library, the system's library path: docs/python.md). Nothing here
raises: `load()` returns the module or None, and `error()` says why in words for Blender's UI.
"""
import importlib
import os
import sys

_state = {"module": None, "error": None, "tried": False}


def _candidates():
    yield "vebs", None
    yield (__package__ or "vebs_blender") + ".vebs", None
    here = os.path.dirname(os.path.realpath(__file__))
    parent = os.path.dirname(here)
    if os.path.isfile(os.path.join(parent, "vebs", "__init__.py")):
        yield "vebs", parent


def load():
    """The `vebs` module, or None when no copy could be imported (see error())."""
    if _state["tried"]:
        return _state["module"]
    _state["tried"] = True
    errors = []
    for name, path in _candidates():
        added = False
        if path is not None and path not in sys.path:
            sys.path.append(path)
            added = True
        try:
            _state["module"] = importlib.import_module(name)
            _state["error"] = None
            return _state["module"]
        except ModuleNotFoundError as e:
            if e.name not in (name, name.split(".")[0]):
                errors.append("%s: %s" % (name, e))
        except Exception as e:  # the library not found, a version mismatch, ...
            errors.append(str(e))
        finally:
            if added and _state["module"] is None:
                sys.path.remove(path)
    named = os.environ.get("VEBS_LIBRARY")
    if named and not os.path.exists(named):
        errors.insert(0, "VEBS_LIBRARY=%s names no file" % named)
    _state["error"] = ("libvebs could not be loaded: %s. Install the libvebs1 package (or python3-vebs), "
                       "or start Blender with VEBS_LIBRARY=/path/to/libvebs.so.1"
                       % ("; ".join(dict.fromkeys(errors)) if errors else "no vebs Python package found"))
    return None


def error():
    """Why load() failed (None after a successful load)."""
    load()
    return _state["error"]
