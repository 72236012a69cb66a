"""The Python package's view of the C API against include/vebs/vebs.h, read from the sources alone
(nothing is imported or loaded):

  - every function a prototype table (`_PROTOTYPES` in python/vebs/*.py) declares exists in the
    header, with as many arguments, and each ctypes type fits the C type (int32_t -> c_int32, a
    handle -> c_void_p, a handle out-parameter -> POINTER(c_void_p), double * -> POINTER(c_double)
    or c_void_p, ...); the return type too;
  - every function the package calls by name (call("vebs_..."), new_handle("vebs_...")) is declared
    in a table, so ctypes never guesses its types;
  - every pinned number the package writes down (the upper-case module constants) equals the
    header's, through the explicit table PINS below; an upper-case integer constant PINS does not
    know about is an error too, so a new pin cannot go unchecked;
  - a literal key passed straight to a key-taking call is one of that handle's keys.

Usage: check_python_api.py <source dir>. Prints each mismatch with file and line; exits 1 on any.
"""
import ast
import glob
import os
import re
import sys

src = sys.argv[1]
header_path = os.path.join(src, "include", "vebs", "vebs.h")
header = open(header_path).read()
errors = []


def error(where, message):
    errors.append("%s: %s" % (where, message))


# ---- The header: pinned numbers, their type annotations, and the function declarations ----------

macros = {}       # VEBS_X -> integer value
annotations = {}  # VEBS_X -> "f64", "i32" or "i64" when its comment starts with one
for m in re.finditer(r"^#define (VEBS_\w+) (\(?-?(?:0x[0-9a-fA-F]+|\d+)u?\)?)(.*)$", header, re.M):
    macros[m.group(1)] = int(m.group(2).strip("()").rstrip("u"), 0)
    note = re.match(r"\s*/\*\*<\s*(f64|i32|i64)\b", m.group(3))
    if note:
        annotations[m.group(1)] = note.group(1)
macros["VEBS_VERSION_NUMBER"] = (macros["VEBS_VERSION_MAJOR"] * 10000 + macros["VEBS_VERSION_MINOR"] * 100
                                 + macros["VEBS_VERSION_PATCH"])

callbacks = set(re.findall(r"typedef [^;]*\(\*(vebs_\w+_fn)\)", header))
handles = set(re.findall(r"typedef struct (vebs_\w+) \1;", header))

no_comments = re.sub(r"/\*.*?\*/", " ", header, flags=re.S)
functions = {}  # name -> (return type, [parameter types])
for m in re.finditer(r"^VEBS_API\s+([^;(]*?)\b(vebs_\w+)\s*\(([^)]*)\)\s*;", no_comments, re.M):
    params = [" ".join(p.split()) for p in m.group(3).split(",")]
    if params == ["void"]:
        params = []
    types = []
    for p in params:
        # Every parameter of vebs.h is named: the type is what comes before the last identifier.
        t = re.match(r"(.*?)\w+$", p).group(1)
        types.append(t.replace(" *", "*").replace("* ", "*").strip())
    functions[m.group(2)] = (" ".join(m.group(1).split()).replace(" *", "*"), types)

SCALARS = {"int32_t": "c_int32", "uint32_t": "c_uint32", "int64_t": "c_int64", "uint64_t": "c_uint64",
           "double": "c_double", "uint8_t": "c_uint8", "char": "c_char"}


def allowed(c_type):
    """The ctypes spellings that pass a C type sensibly."""
    if c_type.endswith("*const*"):  # const vebs_mesh *const *: an array of handles
        return {"c_void_p", "P(c_void_p)"}
    t = c_type.replace("const ", "").replace("const*", "*").strip()
    if t in SCALARS:
        return {SCALARS[t]}
    if t in callbacks:
        return {"c_void_p", "CFUNCTYPE"}
    if t == "void":
        return {"None"}
    if t.endswith("**"):  # a handle out-parameter
        return {"P(c_void_p)"} if t[:-2] in handles else set()
    if t.endswith("*"):
        base = t[:-1].strip()
        if base in handles:
            return {"c_void_p"}
        if base == "char":
            return {"c_char_p", "c_void_p", "P(c_char)"}
        if base == "void":
            return {"c_void_p", "c_char_p"}
        if base in SCALARS:
            return {"P(%s)" % SCALARS[base], "c_void_p"} | ({"c_char_p"} if base == "uint8_t" else set())
    return set()


# ---- The package: prototype tables, calls by name, constants ------------------------------------

def spell(node):
    """A ctypes type expression as text: c_int32, P(c_double), None, CFUNCTYPE."""
    if isinstance(node, ast.Constant) and node.value is None:
        return "None"
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Call):
        f = spell(node.func)
        if f in ("P", "POINTER"):
            return "P(%s)" % spell(node.args[0])
        if f == "CFUNCTYPE":
            return "CFUNCTYPE"
        return f
    return ast.unparse(node)


def literal(node):
    try:
        return ast.literal_eval(node)
    except ValueError:
        return None


declared = set()
called = []
constants = []  # (where, module, name, value)
for path in sorted(glob.glob(os.path.join(src, "python", "vebs", "*.py"))):
    module = os.path.basename(path)[:-3]
    rel = os.path.relpath(path, src)
    tree = ast.parse(open(path).read(), path)
    for node in tree.body:
        if not isinstance(node, ast.Assign):
            continue
        for target in node.targets:
            if isinstance(target, ast.Name) and target.id == "_PROTOTYPES":
                for key, value in zip(node.value.keys, node.value.values):
                    name = key.value
                    where = "%s:%d" % (rel, key.lineno)
                    declared.add(name)
                    if name not in functions:
                        error(where, "%s is bound but vebs.h declares no such function" % name)
                        continue
                    c_return, c_params = functions[name]
                    restype, argtypes = value.elts
                    py_args = [spell(a) for a in argtypes.elts]
                    if spell(restype) not in allowed(c_return):
                        error(where, "%s returns %s in vebs.h, bound as %s" % (name, c_return, spell(restype)))
                    if len(py_args) != len(c_params):
                        error(where, "%s takes %d arguments in vebs.h, bound with %d" % (name, len(c_params),
                                                                                        len(py_args)))
                        continue
                    for i, (c, py) in enumerate(zip(c_params, py_args)):
                        if py not in allowed(c):
                            error(where, "%s argument %d is %s in vebs.h, bound as %s" % (name, i + 1, c, py))
            names = ([target.id] if isinstance(target, ast.Name)
                     else [e.id for e in target.elts] if isinstance(target, ast.Tuple) else [])
            values = literal(node.value)
            if len(names) > 1 and isinstance(values, tuple):
                pairs = zip(names, values)
            else:
                pairs = [(names[0], values)] if len(names) == 1 else []
            for name, value in pairs:
                if not name.isupper() or name.startswith("_") or isinstance(value, bool):
                    continue
                numbers = list(value.values()) + list(value.keys()) if isinstance(value, dict) else [value]
                pinned = all(isinstance(v, str) or (isinstance(v, int) and not isinstance(v, bool))
                             or (isinstance(v, tuple) and len(v) == 2 and isinstance(v[1], bool)) for v in numbers)
                if pinned and isinstance(value, (int, dict)) and value != {}:
                    constants.append(("%s:%d" % (rel, node.lineno), module, name, value))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and spell(node.func) in ("call", "new_handle") and node.args
                and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            called.append(("%s:%d" % (rel, node.lineno), node.args[0].value, node.args[1:]))

for where, name, args in called:
    if name not in declared:
        error(where, "%s is called but no prototype table declares it" % name)
        continue
    params = functions.get(name, (None, []))[1]
    # A literal key straight after the handle: one of that handle's pinned keys.
    if len(params) >= 2 and params[1] == "int32_t" and len(args) >= 2 and isinstance(args[1], ast.Constant):
        key = args[1].value
        handle = re.match(r"vebs_([a-z]+)_", name).group(1).upper()
        if not any(v == key for k, v in macros.items() if k.startswith("VEBS_%s_" % handle)):
            error(where, "%s is given key %r, which no VEBS_%s_* macro has" % (name, key, handle))


# ---- The pins: which header name each constant stands for ----------------------------------------
# (module, constant) -> how to name the macro: a format for each dict key (or for the constant
# itself), "VALUES:" + format when the dict maps numbers to names, or None for numbers the header
# states in prose only (checked as text where it states them).

PINS = {
    ("_handles", "FLOAT32"): "VEBS_TYPE_FLOAT32",
    ("_handles", "FLOAT64"): "VEBS_TYPE_FLOAT64",
    ("_handles", "LOG_LEVELS"): "VEBS_LOG_{}",
    ("_handles", "STAGES"): "VALUES:VEBS_STAGE_{}",
    ("_native", "WRITTEN_FOR"): "VERSION",
    ("corr", "PAIR_COUNT"): "VEBS_CORR_PAIR_COUNT",
    ("corr", "MARKER_OPTIONS"): "VEBS_CORR_OPTION_{}",
    ("corr", "I64_QUERIES"): "VEBS_CORR_{}",
    ("corr", "F64_QUERIES"): "VEBS_CORR_{}",
    ("corr", "NO_SOURCE"): ("TEXT", "A source of 0xffffffff"),
    ("demo", "SKIN"): ("TEXT", "0 skin"),
    ("demo", "HEAD_AND_NECK"): ("TEXT", "1 head and neck"),
    ("demo", "MOUTH_SOCKET"): ("TEXT", "2 mouth socket"),
    ("demo", "EYE_SOCKETS"): ("TEXT", "3 eye sockets"),
    ("gltf", "NORMALS"): "VEBS_GLTF_NORMALS",
    ("gltf", "MORPH_COUNT"): "VEBS_GLTF_MORPH_COUNT",
    ("gltf", "UNIT_SCALE"): "VEBS_GLTF_UNIT_SCALE",
    ("gltf", "SPARSE"): "VEBS_GLTF_SPARSE",
    ("gltf", "SPARSE_TOLERANCE"): "VEBS_GLTF_SPARSE_TOLERANCE",
    ("gltf", "QUANTIZE"): "VEBS_GLTF_QUANTIZE",
    ("gltf", "VERTEX_COUNT"): "VEBS_GLTF_VERTEX_COUNT",
    ("measures", "QUERIES"): "VEBS_INTERSECTOR_{}",
    ("measures", "GAP_MODES"): "VEBS_GAP_{}",
    ("mesh", "MESH_KEYS"): "VEBS_MESH_{}",
    ("mesh", "MESH_F64_KEYS"): "VEBS_MESH_{}",
    ("retarget", "LAMBDA"): "VEBS_RETARGET_LAMBDA",
    ("retarget", "MU"): "VEBS_RETARGET_MU",
    ("retarget", "SHAPE_COUNT"): "VEBS_RETARGET_SHAPE_COUNT",
    ("retarget", "VERTEX_COUNT"): "VEBS_RETARGET_VERTEX_COUNT",
    ("retarget", "FIT_VERTEX_COUNT"): "VEBS_RETARGET_FIT_VERTEX_COUNT",
    ("rig", "PARAMETERS"): "VEBS_RIG_{}",
    ("rig", "WEIGHT_NORMS"): "VEBS_RIG_NORM_{}",
    ("rig", "WEIGHT_NORM"): "VEBS_RIG_WEIGHT_NORM",
    ("rig", "VE_TARGETS"): "VEBS_RIG_VE_{}",
    ("rig", "VE_TARGET"): "VEBS_RIG_VE_TARGETS",
    ("rig", "WEIGHT_FITS"): "VEBS_RIG_FIT_{}",
    ("rig", "WEIGHT_FIT"): "VEBS_RIG_WEIGHT_FIT",
    ("rig", "I64_QUERIES"): "VEBS_RIG_{}",
    ("rig", "F64_QUERIES"): "VEBS_RIG_{}",
    ("solver", "MODES"): "VEBS_VE_MODE_{}",
    ("solver", "ALPHA"): "VEBS_SOLVER_ALPHA",
    ("solver", "EPS"): "VEBS_SOLVER_EPS",
    ("solver", "VE_MODE"): "VEBS_SOLVER_VE_MODE",
    ("solver", "VE_FLOOR"): "VEBS_SOLVER_VE_FLOOR",
    ("solver", "ALIGN"): "VEBS_SOLVER_ALIGN",
    ("solver", "ALIGNS"): "VEBS_ALIGN_{}",
    ("solver", "QUERIES"): "VEBS_SOLVER_{}",
    ("solver", "ASSEMBLED"): "VEBS_SOLVER_ASSEMBLED",
    ("solver", "ALIGNED"): "VEBS_SOLVER_ALIGNED",
    ("solver", "ALIGN_ANGLE"): "VEBS_SOLVER_ALIGN_ANGLE",
    ("vedges", "PARAMETERS"): "VEBS_VE_{}",
    ("vedges", "EDGE_COUNT"): "VEBS_VE_EDGE_COUNT",
    ("vedges", "CANDIDATE_COUNT"): "VEBS_VE_CANDIDATE_COUNT",
    ("vedges", "VERTEX_COUNT"): "VEBS_VE_VERTEX_COUNT",
    ("vedges", "THIN_RADIUS"): "VEBS_VE_THIN_RADIUS",
}


def compare(where, what, macro, value):
    """value: the package's number, or (number, is_real) for a parameter table."""
    is_real = None
    if isinstance(value, tuple):
        value, is_real = value
    if macro not in macros:
        error(where, "%s stands for %s, which vebs.h does not define" % (what, macro))
    elif macros[macro] != value:
        error(where, "%s is %r, but vebs.h has %s %d" % (what, value, macro, macros[macro]))
    elif is_real is not None and macro in annotations and (annotations[macro] == "f64") != is_real:
        error(where, "%s is marked %s, but vebs.h says %s is %s" % (what, "real" if is_real else "integer",
                                                                    macro, annotations[macro]))


prose = " ".join(re.sub(r"\n\s*\*(?!/)", " ", header).split())  # the header's comments as running text
seen = set()
for where, module, name, value in constants:
    rule = PINS.get((module, name))
    seen.add((module, name))
    what = "%s.%s" % (module, name)
    if rule is None:
        error(where, "%s is a pinned-looking number tests/check_python_api.py does not check: add it to PINS"
              % what)
    elif isinstance(rule, tuple):
        if rule[1] not in prose:
            error(where, "%s: vebs.h no longer says \"%s\"" % (what, rule[1]))
        elif not re.search(r"\b(%d|%s)\b" % (value, hex(value)), rule[1]):
            error(where, "%s is %r, but vebs.h says \"%s\"" % (what, value, rule[1]))
    elif rule == "VERSION":
        number = macros["VEBS_VERSION_NUMBER"]
        if value // 10000 != number // 10000 or value > number:
            error(where, "%s is %d, but vebs.h is version %d" % (what, value, number))
    elif rule.startswith("VALUES:"):
        for number, label in value.items():
            compare(where, "%s[%r]" % (what, number), rule[7:].format(label.upper()), number)
    elif "{}" in rule:
        for key, number in value.items():
            compare(where, "%s[%r]" % (what, key), rule.format(key.upper()), number)
    else:
        compare(where, what, rule, value)
for module, name in sorted(set(PINS) - seen):
    error("tests/check_python_api.py", "PINS names %s.%s, which the package no longer has" % (module, name))

if errors:
    print("\n".join(errors))
    sys.exit(1)
print("python/vebs: %d bound functions and %d pinned constants agree with vebs.h"
      % (len(declared), sum(len(v) if isinstance(v, dict) else 1 for _, _, _, v in constants)))
