"""The add-on in headless Blender (run by tests/check_blender.sh):

    blender -b --factory-startup --python-exit-code 1 --python check_addon.py -- ZIP demo
    blender -b --factory-startup --python-exit-code 1 --python check_addon.py -- ZIP ict ICT_DIR PARTS
    blender ... -- ZIP nolib            (VEBS_LIBRARY naming no file: the add-on says so)
    blender ... -- - installed PREFIX   (the add-on folder cmake --install wrote, linked into the add-ons)

installs the zip through Preferences (bpy.ops.preferences.addon_install, into BLENDER_USER_SCRIPTS),
enables it, builds the template and target as Blender objects with shape keys, and runs
vebs.generate_blendshapes, comparing its keys with the library's own results on the same float32
inputs. A failed check raises (Blender then exits 1)."""
import os
import sys
import time
import types

import bpy
import numpy as np

args = sys.argv[sys.argv.index("--") + 1:]
zip_path, mode = args[0], args[1]

class _Layout:
    """Stands in for bpy.types.UILayout: records prop() and operator() calls."""

    def __init__(self, calls=None):
        self.calls = [] if calls is None else calls
        self.active = self.enabled = self.alert = True

    def prop(self, data, name, **kw):
        getattr(data, name)  # an AttributeError for an option the settings lack
        self.calls.append(("prop", name))

    def operator(self, idname, **kw):
        props = types.SimpleNamespace()
        self.calls.append(("operator", props))
        return props

    def label(self, **kw):
        self.calls.append(("label", kw.get("text")))

    def box(self):
        return _Layout(self.calls)

    column = row = box


if mode != "installed":  # "installed": the folder cmake --install wrote is linked into the add-on folder
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.preferences.addon_enable(module="vebs_blender")
import vebs_blender  # noqa: E402  (the module the add-on system just imported)
from vebs_blender import blendio, operator  # noqa: E402

vebs = vebs_blender._library.load()
if mode == "nolib":
    message = vebs_blender._library.error()
    assert vebs is None and message.startswith("libvebs could not be loaded: VEBS_LIBRARY=") \
        and "names no file" in message, message
    print("ok: without libvebs the add-on says:", message)
    obj = bpy.data.objects.new("a", bpy.data.meshes.new("a"))
    try:
        bpy.ops.vebs.generate_blendshapes(template="a", target="a")
    except RuntimeError as e:
        assert "libvebs could not be loaded" in str(e), e
        print("ok: and the operator reports it")
    else:
        raise AssertionError("the operator ran without libvebs")
    layout = _Layout()
    operator.VEBS_PT_panel.draw(types.SimpleNamespace(layout=layout), bpy.context)
    text = " ".join(v for kind, v in layout.calls if kind == "label")
    assert text.startswith("libvebs could not be loaded"), text
    print("ok: and the panel shows it:", text[:60], "...")
    print("check_addon nolib: all checks passed")
    raise SystemExit(0)
assert vebs is not None, vebs_blender._library.error()
print("add-on", vebs_blender.__file__, "uses", vebs.__file__, "and", vebs._native.lib._name)
if mode == "installed":
    prefix = args[2]
    assert os.path.realpath(vebs.__file__).startswith(prefix), "not the installed vebs: %s" % vebs.__file__
    assert os.path.realpath(vebs._native.lib._name).startswith(prefix), "not the installed libvebs"
    print("check_addon installed: the linked add-on loads the installed vebs and libvebs")
    raise SystemExit(0)
if "PYTHONPATH" not in os.environ:
    assert vebs.__file__.startswith(os.path.dirname(vebs_blender.__file__)), "not the bundled vebs"


def check(condition, what):
    if not condition:
        raise AssertionError(what)
    print("ok:", what)


def mesh_object(name, positions, sizes, indices):
    faces, k = [], 0
    for s in sizes.tolist():
        faces.append(indices[k:k + s].tolist())
        k += s
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(np.asarray(positions, dtype=np.float64).tolist(), [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def add_keys(obj, shapes):
    obj.shape_key_add(name="Basis", from_mix=False)
    for name, p in shapes.items():
        kb = obj.shape_key_add(name=name, from_mix=False)
        kb.data.foreach_set("co", np.asarray(p, dtype=np.float32).ravel())


def set_parts(obj, labels):
    attr = obj.data.attributes.new(blendio.PART_ATTRIBUTE, "INT", "POINT")
    attr.data.foreach_set("value", np.asarray(labels, dtype=np.int32))


def keys_of(obj):
    out = {}
    if obj.data.shape_keys is None:
        return out
    for kb in obj.data.shape_keys.key_blocks:
        a = np.empty(len(obj.data.vertices) * 3, dtype=np.float32)
        kb.data.foreach_get("co", a)
        out[kb.name] = a.reshape(-1, 3)
    return out


def copy_object(obj, name):
    new = obj.copy()
    new.data = obj.data.copy()
    new.name = name
    bpy.context.scene.collection.objects.link(new)
    return new


def generate(**kw):
    return bpy.ops.vebs.generate_blendshapes(**kw)


def refused(fragment, **kw):
    """The operator fails with a message holding `fragment` (bpy.ops raises RuntimeError on ERROR)."""
    try:
        generate(**kw)
    except RuntimeError as e:
        check(fragment in str(e), "refused: %s" % str(e).strip().splitlines()[0])
        return
    raise AssertionError("the operator did not refuse (%s): %s" % (kw, operator.LAST.get("message")))


def float32_inputs(obj):
    rest = blendio.rest_positions(obj)
    return rest, blendio.polygons(obj)


def reference(template, target, shapes, **options):
    """The library's own results (vebs.generate_blendshapes) on the float32 data Blender holds."""
    rest, poly = float32_inputs(template)
    trest, tpoly = float32_inputs(target)
    src = vebs.Mesh.from_polygons(rest, poly["sizes"], poly["indices"])
    dst = vebs.Mesh.from_polygons(trest, tpoly["sizes"], tpoly["indices"])
    out, report = vebs.generate_blendshapes(src, shapes, dst, batch=True, **options)
    return out, np.linalg.norm(trest.max(0) - trest.min(0))


def max_deviation(obj, ref, diag, matrix=None):
    got = keys_of(obj)
    worst = 0.0
    for name, r in ref.items():
        g = got[name].astype(np.float64)
        r = np.asarray(r, dtype=np.float64)
        if matrix is not None:
            g, r = vebs_blender.similarity.apply(matrix, g), vebs_blender.similarity.apply(matrix, r)
        worst = max(worst, float(np.abs(g - r).max()))
    return worst / diag


def demo():
    t = vebs.demo.template()
    sizes = np.full(t.triangle_count, 3, dtype=np.uint32)
    template = mesh_object("template", t.positions, sizes, t.triangles.ravel())
    names = vebs.demo.shape_names()
    add_keys(template, vebs.demo.shapes())
    g = vebs.demo.target()
    target = mesh_object("target", g.positions, sizes, g.triangles.ravel())
    set_parts(target, vebs.demo.labels())
    untouched = copy_object(target, "untouched")

    # Refusals: nothing changes.
    empty = bpy.data.objects.new("empty", None)
    bpy.context.scene.collection.objects.link(empty)
    refused("is not a mesh (its type is EMPTY)", template="template", target="empty")
    refused("has no shape keys", template="untouched", target="target")
    small = mesh_object("small", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], np.array([3]), np.array([0, 1, 2]))
    refused("another topology needs markers", template="template", target="small")
    refused("no object named", template="template", target="nobody")
    refused("no shape key of the template", template="template", target="target", include="nothing*")
    mirrored = copy_object(target, "mirrored")
    mirrored.scale = (-1, 1, 1)
    bpy.context.view_layer.update()
    refused("mirrored", template="template", target="mirrored")
    linked = bpy.data.objects.new("linked", target.data)
    bpy.context.scene.collection.objects.link(linked)
    refused("share one mesh", template="linked", target="target")
    bpy.context.view_layer.objects.active = mirrored
    bpy.ops.object.mode_set(mode="EDIT")
    refused("is in Edit Mode", template="template", target="mirrored")
    bpy.ops.object.mode_set(mode="OBJECT")
    check(all(o.data.shape_keys is None for o in (target, small, mirrored)),
          "refused runs left the targets without keys")

    # Cancel at the first progress call: the target stays as it was.
    os.environ["VEBS_BLENDER_CANCEL_AT"] = "1"
    result = generate(template="template", target="target")
    del os.environ["VEBS_BLENDER_CANCEL_AT"]
    check(result == {"CANCELLED"} and operator.LAST["cancelled"] and operator.LAST["progress_calls"] == 1,
          "cancel at progress call 1: %s" % operator.LAST.get("message"))
    check(target.data.shape_keys is None, "the cancelled run left the target unchanged")

    # The keys against the library's own results, with every detected edge (thin 0, as vebs demo runs).
    started = time.perf_counter()
    check(generate(template="template", target="target", show_edges=True, thin=0) == {"FINISHED"}, "generated")
    print("demo: %.2f s; %s" % (time.perf_counter() - started, operator.LAST["message"]))
    ref, diag = reference(template, target, vebs.demo.shapes(), labels=vebs.demo.labels(), thin=0)
    check(set(keys_of(target)) == {"Basis", *names}, "one key per template key, same names")
    dev = max_deviation(target, ref, diag)
    check(dev <= 1e-6, "keys equal the library's within %.3g of the bbox diagonal (limit 1e-6)" % dev)
    pairs = operator.LAST["report"]["pairs"]
    check(pairs["plain"] > 0 and pairs["ve"] == 0, "new skin/mouth-socket pairs: plain %d, with virtual edges %d"
          % (pairs["plain"], pairs["ve"]))
    edges = bpy.data.objects[target.name + ".vebs_edges"]
    check(len(edges.data.edges) == operator.LAST["report"]["virtual_edges"] > 0 and len(edges.data.polygons) == 0,
          "the virtual edges shown as an edges-only object (%d edges)" % len(edges.data.edges))

    # The sidebar panel's draw() against a recording layout (headless Blender draws no UI): every
    # option it shows exists on the settings, and the button carries them all to the operator.
    settings = bpy.context.scene.vebs_settings
    settings.template, settings.target, settings.alpha = template, target, 2.5
    layout = _Layout()
    operator.VEBS_PT_panel.draw(types.SimpleNamespace(layout=layout), bpy.context)
    shown = {name for kind, name in layout.calls if kind == "prop"}
    button = next(v for kind, v in layout.calls if kind == "operator")
    check(shown >= set(operator.OPTION_NAMES) - {"use_virtual_edges"} | {"template", "target"}
          and button.template == "template" and button.target == "target" and button.alpha == 2.5,
          "the panel shows every option and passes them to the operator")

    # Parts as vertex groups vebs_part_<name> / vebs_part_<number> instead of the attribute.
    grouped = copy_object(untouched, "grouped")
    labels = vebs.demo.labels()
    for part in np.unique(labels).tolist():
        name = "vebs_part_" + ("skin" if part == 0 else str(part))
        grouped.vertex_groups.new(name=name).add(np.flatnonzero(labels == part).tolist(), 1.0, "REPLACE")
    check(np.array_equal(blendio.part_labels(grouped), labels), "part labels from vebs_part_<name|number> groups")

    # Keep or replace existing keys; include / exclude patterns.
    kb = target.data.shape_keys.key_blocks[names[0]]
    marked = np.zeros(len(target.data.vertices) * 3, dtype=np.float32)
    kb.data.foreach_set("co", marked)
    target.shape_key_remove(target.data.shape_keys.key_blocks[names[1]])
    generate(template="template", target="target", existing="KEEP", include=names[0] + " " + names[1])
    check(operator.LAST["kept"] == [names[0]] and operator.LAST["keys"] == [names[1]], "KEEP leaves a same-named key")
    check(not keys_of(target)[names[0]].any(), "the kept key is untouched")
    generate(template="template", target="target", include=names[0], thin=0)
    check(max_deviation(target, {names[0]: ref[names[0]]}, diag) <= 1e-6, "REPLACE overwrites it")
    generate(template="template", target="untouched", exclude=",".join(names[1:]))
    check(set(keys_of(untouched)) == {"Basis", names[0]}, "exclude patterns")
    basis = target.data.shape_keys.reference_key
    before = keys_of(target)["Basis"].copy()
    target.shape_key_remove(target.data.shape_keys.key_blocks[names[2]])
    basis.name = names[2]
    generate(template="template", target="target", include=names[2])
    check(operator.LAST["kept"] == [names[2]] and np.array_equal(keys_of(target)[names[2]], before),
          "a template key named like the target's basis leaves the basis as it is")
    basis.name = "Basis"

    # Cancel with keys present: every key stays bit for bit.
    before = keys_of(target)
    os.environ["VEBS_BLENDER_CANCEL_AT"] = "1"
    generate(template="template", target="target")
    del os.environ["VEBS_BLENDER_CANCEL_AT"]
    after = keys_of(target)
    check(set(before) == set(after) and all(np.array_equal(before[k], after[k]) for k in before),
          "a cancelled run leaves existing keys as they were")


def ict(ict_dir, parts_path):
    face = os.path.join(ict_dir, "FaceXModel")
    neutral = vebs.Mesh.load_obj(os.path.join(face, "generic_neutral_mesh.obj"))
    names = sorted(f[:-4] for f in os.listdir(face) if f.endswith(".obj")
                   and f != "generic_neutral_mesh.obj" and not f.startswith("identity"))
    check(len(names) == 57, "57 ICT expressions")
    shapes = {k: vebs.Mesh.load_obj(os.path.join(face, k + ".obj")).positions for k in names}
    sizes, indices = neutral.polygons
    template = mesh_object("ict_template", neutral.positions, sizes, indices)
    add_keys(template, shapes)
    labels = vebs.read_labels(parts_path)
    set_parts(template, labels)
    thin = vebs.Mesh.load_obj(os.path.join(ict_dir, "targets", "thin_cheek_a.obj"))
    target = mesh_object("thin_cheek_a", thin.positions, *thin.polygons)
    set_parts(target, labels)
    turned = copy_object(target, "thin_cheek_a_turned")
    turned.scale = (0.01, 0.01, 0.01)
    turned.rotation_euler = (0.7, -0.4, 1.9)
    turned.location = (3.0, -2.0, 0.5)
    plain_copy = copy_object(target, "thin_cheek_a_vertices")
    bpy.context.view_layer.update()

    started = time.perf_counter()
    check(generate(template="ict_template", target="thin_cheek_a") == {"FINISHED"}, "generated on ICT")
    wall = time.perf_counter() - started
    r = operator.LAST["report"]
    print("ICT: 57 keys in %.2f s (the operator's wall time, reading and writing included); library run: %s"
          % (wall, ", ".join("%s %.2f" % kv for kv in r["seconds"].items())))
    print("ICT:", operator.LAST["message"])
    check(len(operator.LAST["keys"]) == 57 and len(keys_of(target)) == 58, "57 keys on thin_cheek_a")
    p = r["pairs"]
    check(p["ve_in_clean"] == 0, "0 new skin/mouth-socket pairs in the %d shapes whose template has none "
          "(plain transfer: %d)" % (p["clean_shapes"], p["plain_in_clean"]))
    ref, diag = reference(template, target, {k: blendio.shape_keys(template, k)[k] for k in names},
                          labels=labels)
    dev = max_deviation(target, ref, diag)
    check(dev <= 1e-6, "ICT keys equal the library's within %.3g of the bbox diagonal" % dev)

    subset = "jawOpen mouthPucker mouthFunnel mouthLeft eyeBlink_L cheekPuff*"
    chosen = [k for k in names if blendio._patterns(subset) and any(
        __import__("fnmatch").fnmatchcase(k, q) for q in blendio._patterns(subset))]
    # Scaled by 0.01, turned and moved: the same keys in world space (TRANSFORMS).
    mg = np.array(turned.matrix_world, dtype=np.float64)
    generate(template="ict_template", target=turned.name, include=subset)
    check(operator.LAST["keys"] == chosen, "%d keys on the turned target" % len(chosen))
    wdiag = diag * 0.01
    dev = max_deviation(turned, {k: ref[k] for k in chosen}, wdiag, matrix=mg)
    check(dev <= 1e-6, "scaled and turned target, align TRANSFORMS: same world-space keys within %.3g of the "
          "bbox diagonal" % dev)
    # Aligned by the vertices (weighted Umeyama): the turned and the untouched copy agree in world space.
    generate(template="ict_template", target=plain_copy.name, include=subset, align="VERTICES")
    generate(template="ict_template", target=turned.name, include=subset, align="VERTICES")
    a, b = keys_of(plain_copy), keys_of(turned)
    dev = max(float(np.abs(a[k].astype(np.float64) - b[k]).max()) for k in chosen) / diag
    check(dev <= 1e-6, "align VERTICES: the turned target's keys equal the untouched copy's within %.3g" % dev)
    shift = max(float(np.abs(a[k].astype(np.float64) - ref[k]).max()) for k in chosen) / diag
    print("align VERTICES vs TRANSFORMS on thin_cheek_a (the heads are fitted, %.3g of the diagonal apart)" % shift)

    # Another topology: remeshed_c (the face alone, 8,448 vertices) through its 68 markers, from the
    # marker file and from vebs_marker_<name> vertex groups, the template cut to the face.
    remeshed = vebs.Mesh.load_obj(os.path.join(ict_dir, "targets", "remeshed_c.obj"))
    other = mesh_object("remeshed_c", remeshed.positions, *remeshed.polygons)
    set_parts(other, vebs.read_labels(os.path.join(ict_dir, "targets", "remeshed_c.parts.txt")))
    marker_file = os.path.join(ict_dir, "targets", "remeshed_c.markers.txt")
    few = "jawOpen mouthPucker"
    refused("another topology needs markers", template="ict_template", target="remeshed_c", include=few)
    generate(template="ict_template", target="remeshed_c", include=few, markers_file=marker_file,
             source_vertices="0-14061")
    print("markers:", operator.LAST["message"])
    few_names = ["jawOpen", "mouthPucker"]
    rest, poly = float32_inputs(template)
    orest, opoly = float32_inputs(other)
    ref_m, _ = vebs.generate_blendshapes(vebs.Mesh.from_polygons(rest, poly["sizes"], poly["indices"]),
                                         {k: blendio.shape_keys(template, k)[k] for k in few_names},
                                         vebs.Mesh.from_polygons(orest, opoly["sizes"], opoly["indices"]),
                                         markers=marker_file, source_ranges=[(0, 14061)], batch=True)
    odiag = np.linalg.norm(orest.max(0) - orest.min(0))
    dev = max_deviation(other, ref_m, odiag)
    check(dev <= 1e-6, "markers from a file onto remeshed_c: the library's keys within %.3g of the bbox diagonal" % dev)
    from_file = keys_of(other)
    pairs = vebs.read_markers(marker_file)
    for k, (a, b) in enumerate(pairs.tolist()):
        template.vertex_groups.new(name="vebs_marker_%02d" % k).add([a], 1.0, "REPLACE")
        other.vertex_groups.new(name="vebs_marker_%02d" % k).add([b], 1.0, "REPLACE")
    for kb in list(other.data.shape_keys.key_blocks)[1:]:
        other.shape_key_remove(kb)
    generate(template="ict_template", target="remeshed_c", include=few, source_vertices="0-14061")
    from_groups = keys_of(other)
    check(all(np.array_equal(from_file[k], from_groups[k]) for k in few_names),
          "markers as vebs_marker_<name> vertex groups: the same keys as from the file")
    other.vertex_groups.remove(other.vertex_groups["vebs_marker_00"])
    refused("on one object only", template="ict_template", target="remeshed_c", include=few)


if mode == "demo":
    demo()
elif mode == "ict":
    ict(args[2], args[3])
else:
    raise SystemExit("unknown mode " + mode)
print("check_addon %s: all checks passed" % mode)
