"""Owning wrappers of library handles and the passing of NumPy arrays.

A handle is destroyed once, by close(), by leaving a `with` block, or when Python collects the object;
the library keeps each handle's parents alive by itself, so the order does not matter. Arrays are passed
to the library as pointer + count + byte stride + element type, without copying when their layout
allows it (float32 or float64, rows of three leading coordinates at any positive row stride).
"""
import ctypes

import numpy as np

from . import _native as n

FLOAT32 = 1
FLOAT64 = 2

_POSITION_TYPES = {np.dtype(np.float32): FLOAT32, np.dtype(np.float64): FLOAT64}


class Handle:
    """Base class: owns one handle and destroys it once."""

    _destroy = None  # name of the C destroy function

    def __init__(self, pointer):
        self._ptr = pointer

    @classmethod
    def _wrap(cls, pointer):
        """An object of this class owning `pointer`, made without running the class's constructor."""
        obj = cls.__new__(cls)
        Handle.__init__(obj, pointer)
        return obj

    @property
    def _as_parameter_(self):
        if not self._ptr:
            raise ValueError("%s is closed" % type(self).__name__)
        return self._ptr

    @property
    def closed(self):
        return not getattr(self, "_ptr", None)

    def close(self):
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            getattr(n.lib, self._destroy)(ptr)

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _query(self, function, key, ctype):
        v = ctype()
        n.call(function, self, key, ctypes.byref(v))
        return v.value


def enum_property(getter, setter, key, names, what, doc):
    """A property for the i32 parameter `key` whose pinned values are named by `names` (name -> number):
    it reads as the name (the number when it has none) and is set by name (case-insensitive, '-' for
    '_'; ValueError naming `what` for an unknown name) or by number (the library checks it)."""
    numbers = {v: k for k, v in names.items()}

    def fget(self):
        number = self._query(getter, key, ctypes.c_int32)
        return numbers.get(number, number)

    def fset(self, value):
        if isinstance(value, str):
            try:
                value = names[value.lower().replace("-", "_")]
            except KeyError:
                raise ValueError("unknown %s %r (have %s)" % (what, value, ", ".join(names))) from None
        n.call(setter, self, key, int(value))

    return property(fget, fset, doc=doc)


def _point_rows(array, name):
    a = np.asarray(array)
    if a.dtype not in _POSITION_TYPES:
        a = a.astype(np.float64)
    if a.ndim != 2 or a.shape[1] < 3:
        raise ValueError("%s must have shape (n, 3) (or (n, k >= 3) with xyz leading), got %s" % (name, a.shape))
    return a


def positions_arg(array, name="positions"):
    """A NumPy array of points as (array, pointer, count, byte stride, type) without copying: float32
    or float64, shape (n, 3) or (n, k >= 3) whose rows start with 3 coordinates, any positive row
    stride with contiguous coordinates (other layouts and element types are copied to float64 or
    made contiguous). The array returned must be kept alive for the call."""
    a = _point_rows(array, name)
    if a.strides[1] != a.itemsize or a.strides[0] <= 0:
        a = np.ascontiguousarray(a)
    return a, a.ctypes.data, a.shape[0], a.strides[0], _POSITION_TYPES[a.dtype]


def positions_out(out, count, dtype=np.float64, name="out"):
    """An output array of `count` points as (array, pointer, capacity, byte stride, type): a new
    (count, 3) array of `dtype`, or the caller's writable float32/float64 array of shape (m >= count,
    k >= 3) with contiguous coordinates (written in place: its other columns stay)."""
    if out is None:
        out = np.empty((count, 3), dtype=dtype)
    elif not isinstance(out, np.ndarray) or out.dtype not in _POSITION_TYPES:
        raise ValueError("%s must be a float32 or float64 NumPy array" % name)
    if out.ndim != 2 or out.shape[1] < 3 or out.shape[0] < count:
        raise ValueError("%s must have shape (%d, 3) or wider rows, got %s" % (name, count, out.shape))
    if out.strides[1] != out.itemsize or out.strides[0] <= 0 or not out.flags.writeable:
        raise ValueError("%s must be writable with contiguous coordinates and a positive row stride" % name)
    return out, out.ctypes.data, out.shape[0], out.strides[0], _POSITION_TYPES[out.dtype]


def stack_arg(stack, name="shapes"):
    """A stack of poses, shape (s, n, 3) or (s, n, k >= 3), as (array, pointer, shape count, vertex
    count, shape byte stride, vertex byte stride, type) without copying when the coordinates are
    contiguous and the strides are not negative (a shape stride of 0 repeats one pose)."""
    a = np.asarray(stack)
    if a.dtype not in _POSITION_TYPES:
        a = a.astype(np.float64)
    if a.ndim != 3 or a.shape[2] < 3:
        raise ValueError("%s must have shape (shapes, n, 3), got %s" % (name, a.shape))
    if a.strides[2] != a.itemsize or a.strides[1] <= 0 or a.strides[0] < 0:
        a = np.ascontiguousarray(a)
    return a, a.ctypes.data, a.shape[0], a.shape[1], a.strides[0], a.strides[1], _POSITION_TYPES[a.dtype]


def stack_out(out, shapes, count, dtype=np.float64, name="out"):
    """An output stack as (array, pointer, vertex capacity, shape byte stride, vertex byte stride,
    type): a new (shapes, count, 3) array, or the caller's writable (shapes, m >= count, k >= 3) array
    with contiguous coordinates and positive strides."""
    if out is None:
        out = np.empty((shapes, count, 3), dtype=dtype)
    elif not isinstance(out, np.ndarray) or out.dtype not in _POSITION_TYPES:
        raise ValueError("%s must be a float32 or float64 NumPy array" % name)
    if out.ndim != 3 or out.shape[0] != shapes or out.shape[1] < count or out.shape[2] < 3:
        raise ValueError("%s must have shape (%d, %d, 3) or wider rows, got %s" % (name, shapes, count, out.shape))
    if (out.strides[2] != out.itemsize or out.strides[1] <= 0 or (shapes > 1 and out.strides[0] <= 0)
            or not out.flags.writeable):
        raise ValueError("%s must be writable with contiguous coordinates and positive strides" % name)
    return out, out.ctypes.data, out.shape[1], out.strides[0], out.strides[1], _POSITION_TYPES[out.dtype]


def index_array(array, columns=None, name="indices"):
    """A packed uint32 array (copied when it is not one already); `columns` checks the row width."""
    a = np.ascontiguousarray(array, dtype=np.uint32)
    if columns is not None and (a.ndim != 2 or a.shape[1] != columns):
        if a.size == 0:
            return a.reshape(0, columns)
        raise ValueError("%s must have shape (m, %d), got %s" % (name, columns, a.shape))
    return a


def label_array(labels, name="labels"):
    """Per-vertex labels as a packed int32 array."""
    a = np.ascontiguousarray(labels, dtype=np.int32)
    if a.ndim != 1:
        raise ValueError("%s must be one label per vertex (1-D), got shape %s" % (name, a.shape))
    return a


def double_array(values, name="values"):
    return np.ascontiguousarray(values, dtype=np.float64)


def context_arg(ctx):
    """NULL (the process-wide default context) for None, else the Context."""
    return None if ctx is None else ctx


_LOG_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int32, ctypes.c_char_p)
_PROGRESS_FN = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.c_int32, ctypes.c_double)

LOG_LEVELS = {"error": 1, "warning": 2, "info": 3, "debug": 4}
STAGES = {1: "detect", 2: "thin", 3: "assemble", 4: "solve", 5: "correspond", 6: "rig", 7: "retarget",
          8: "intersect"}


class Context(Handle):
    """Host settings shared by the handles made from it: worker threads (0 = all cores; results do not
    depend on the count), and optional log and progress hooks. Functions that take `ctx=None` use the
    library's process-wide default context instead."""

    _destroy = "vebs_context_destroy"

    def __init__(self, threads=1, log=None, log_level="warning", progress=None):
        super().__init__(n.new_handle("vebs_context_create"))
        self._hooks = {}
        self.threads = threads
        if log is not None:
            self.set_log(log, log_level)
        if progress is not None:
            self.set_progress(progress)

    @property
    def threads(self):
        return self._query("vebs_context_get_i32", 1, ctypes.c_int32)

    @threads.setter
    def threads(self, value):
        n.call("vebs_context_set_i32", self, 1, int(value))

    @property
    def threads_in_use(self):
        """The threads parallel work uses: `threads`, or for 0 the cores online now."""
        return self._query("vebs_context_get_i32", 3, ctypes.c_int32)

    def set_log(self, log, level="warning"):
        """Calls log(level_name, message) for library messages up to `level` ("error", "warning",
        "info", "debug"); None removes the hook. May be called from the library's worker threads."""
        if log is None:
            n.call("vebs_context_set_log", self, None, None)
            return
        names = {v: k for k, v in LOG_LEVELS.items()}
        fn = _LOG_FN(lambda user, lvl, msg: log(names.get(lvl, str(lvl)), msg.decode("utf-8", "replace")))
        self._hooks["log"] = fn
        n.call("vebs_context_set_i32", self, 2, LOG_LEVELS[level])
        n.call("vebs_context_set_log", self, fn, None)

    def set_progress(self, progress):
        """Calls progress(stage_name, fraction) during long calls; a true return value (or an
        exception) cancels the running call, which then raises Error VEBS_ERROR_CANCELLED. None
        removes the hook."""
        if progress is None:
            n.call("vebs_context_set_progress", self, None, None)
            return

        def hook(user, stage, fraction):
            try:
                return 1 if progress(STAGES.get(stage, str(stage)), fraction) else 0
            except Exception:
                return 1

        fn = _PROGRESS_FN(hook)
        self._hooks["progress"] = fn
        n.call("vebs_context_set_progress", self, fn, None)

    def close(self):
        # Handles made from this context keep it alive in the library, but the Python hooks die with
        # this object: unhook them first so that no later call reaches a freed callback.
        if not self.closed and getattr(self, "_hooks", None):
            n.lib.vebs_context_set_log(self._ptr, None, None)
            n.lib.vebs_context_set_progress(self._ptr, None, None)
            self._hooks = {}
        super().close()
