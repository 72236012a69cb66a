"""Loading libvebs and declaring the C functions the package calls (pure ctypes, nothing compiled).

The library is looked for, in order: the VEBS_LIBRARY environment variable (a path), next to this
package (libvebs.so.1 copied or linked there), where `cmake --install` put it (the package installed
by it carries _location.py), then the system's library path.
"""
import ctypes
import ctypes.util
import os

#: The library version this package was written for (VEBS_VERSION_NUMBER of its header).
WRITTEN_FOR = 10000

c_void_p = ctypes.c_void_p
c_int32 = ctypes.c_int32
c_uint32 = ctypes.c_uint32
c_int64 = ctypes.c_int64
c_uint64 = ctypes.c_uint64
c_double = ctypes.c_double
c_char_p = ctypes.c_char_p
P = ctypes.POINTER


def _candidates():
    env = os.environ.get("VEBS_LIBRARY")
    if env:
        yield env
    here = os.path.dirname(os.path.abspath(__file__))
    for name in ("libvebs.so.1", "libvebs.so"):
        yield os.path.join(here, name)
    try:
        from . import _location
    except ImportError:  # the source tree, or a package installed by pip: no install location
        pass
    else:
        yield os.path.normpath(os.path.join(here, _location.LIBRARY_FROM_PACKAGE))
    found = ctypes.util.find_library("vebs")
    if found:
        yield found
    yield "libvebs.so.1"


def _load():
    errors = []
    for path in _candidates():
        if os.sep in path and not os.path.exists(path):
            continue
        try:
            return ctypes.CDLL(path)
        except OSError as e:
            errors.append("%s: %s" % (path, e))
    raise ImportError("libvebs not found; set VEBS_LIBRARY to the path of libvebs.so.1 (tried: %s)"
                      % "; ".join(errors or ["nothing found"]))


lib = _load()

# Every declaration: name -> (restype, argtypes). Kept in one table so that a signature is written once.
_PROTOTYPES = {
    "vebs_version_number": (c_int32, []),
    "vebs_status_string": (c_char_p, [c_int32]),
    "vebs_last_error_message": (c_char_p, []),
    "vebs_context_create": (c_int32, [P(c_void_p)]),
    "vebs_context_set_i32": (c_int32, [c_void_p, c_int32, c_int32]),
    "vebs_context_get_i32": (c_int32, [c_void_p, c_int32, P(c_int32)]),
    "vebs_context_set_log": (c_int32, [c_void_p, c_void_p, c_void_p]),
    "vebs_context_set_progress": (c_int32, [c_void_p, c_void_p, c_void_p]),
    "vebs_context_destroy": (None, [c_void_p]),
}


def declare(table, optional=False):
    """Declares restype/argtypes for the functions of `table` (a module's prototype table). A function
    the library does not export raises AttributeError, unless `optional` (for calls newer than 1.0.0,
    looked up with `exports`), when it is left out. Returns the names declared."""
    declared = set()
    for name, (restype, argtypes) in table.items():
        if optional and not hasattr(lib, name):
            continue
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
        declared.add(name)
    return declared


def exports(name):
    """Whether the loaded library exports the function `name`."""
    return hasattr(lib, name)


declare(_PROTOTYPES)


class Error(Exception):
    """A failing libvebs call: `code` is the status (negative), `status` its name, `message` the
    library's own words."""

    def __init__(self, code, message, call=""):
        self.code = code
        self.status = lib.vebs_status_string(code).decode()
        self.message = message
        super().__init__("%s%s: %s" % (call + ": " if call else "", self.status, message))


def check(status, call=""):
    """Raises Error for a negative status; returns the status (0 or a positive warning)."""
    if status < 0:
        raise Error(status, lib.vebs_last_error_message().decode("utf-8", "replace"), call)
    return status


def call(name, *args):
    """Calls a library function by name and raises Error when it fails (ValueError for arguments
    that cannot be passed, such as a closed handle)."""
    try:
        status = getattr(lib, name)(*args)
    except ctypes.ArgumentError as e:
        raise ValueError("%s: %s" % (name, e)) from None
    return check(status, name)


def version():
    """The loaded library's vebs_version_number() (MAJOR * 10000 + MINOR * 100 + PATCH)."""
    return lib.vebs_version_number()


def new_handle(name, *args):
    """Calls a creating function whose last argument is the handle out-parameter; returns the
    handle as c_void_p (raises Error on failure)."""
    out = c_void_p()
    call(name, *args, ctypes.byref(out))
    return out


if version() // 10000 != WRITTEN_FOR // 10000 or version() < WRITTEN_FOR:
    raise ImportError("libvebs %d found, but this package was written for %d (same major, at least that)"
                      % (version(), WRITTEN_FOR))
