"""The operator's interactive path in a real Blender window (run by tests/check_blender.sh under
xvfb-run, Blender started with --enable-event-simulate):

    blender --factory-startup --enable-event-simulate --python check_modal.py -- ZIP

invoke() starts the solve on a worker thread and the modal handler follows it on timer events: the
demo head's keys equal the library's; one Ctrl+Z removes them all (one undo step); an Esc simulated
while the solve runs cancels it and leaves the target as it was. Exits 0 when every check passed."""
import os
import sys
import time
import traceback

import bpy
import numpy as np

zip_path = sys.argv[sys.argv.index("--") + 1]
steps, state = [], {}


def fail(message):
    print("check_modal: FAILED:", message)
    sys.stdout.flush()
    os._exit(1)


def check(condition, what):
    if not condition:
        fail(what)
    print("ok:", what)


def view3d():
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return dict(window=win, area=area, region=region)


def build():
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="vebs_blender")
    import vebs_blender
    vebs = vebs_blender._library.load()
    assert vebs is not None, vebs_blender._library.error()
    state.update(vebs=vebs, operator=vebs_blender.operator, blendio=vebs_blender.blendio)
    for name, mesh in (("template", vebs.demo.template()), ("target", vebs.demo.target())):
        data = bpy.data.meshes.new(name)
        data.from_pydata(mesh.positions.tolist(), [], mesh.triangles.tolist())
        obj = bpy.data.objects.new(name, data)
        bpy.context.scene.collection.objects.link(obj)
    template = bpy.data.objects["template"]
    template.shape_key_add(name="Basis", from_mix=False)
    for name, p in vebs.demo.shapes().items():
        template.shape_key_add(name=name, from_mix=False).data.foreach_set("co", p.astype(np.float32).ravel())
    with bpy.context.temp_override(**view3d()):
        bpy.ops.ed.undo_push(message="libvebs check: objects built")


def start(**kw):
    state["operator"].LAST.clear()
    with bpy.context.temp_override(**view3d()):
        result = bpy.ops.vebs.generate_blendshapes("INVOKE_DEFAULT", template="template", target="target", **kw)
    check(result == {"RUNNING_MODAL"}, "invoke started the worker thread (%s)" % result)


def done():
    return bool(state["operator"].LAST)


def run_and_compare():
    start(thin=0)


def compare():
    vebs, blendio = state["vebs"], state["blendio"]
    last = state["operator"].LAST
    check(not last["cancelled"] and not last["error"], "the modal run finished: %s" % last.get("message"))
    check(last["progress_calls"] > 0, "the progress bar followed %d library progress calls" % last["progress_calls"])
    template, target = bpy.data.objects["template"], bpy.data.objects["target"]
    rest, poly = blendio.rest_positions(template), blendio.polygons(template)
    trest = blendio.rest_positions(target)
    src = vebs.Mesh.from_polygons(rest, poly["sizes"], poly["indices"])
    dst = vebs.Mesh.from_polygons(trest, poly["sizes"], poly["indices"])
    ref, _ = vebs.generate_blendshapes(src, blendio.shape_keys(template), dst, batch=True, thin=0)
    got = blendio.shape_keys(target)
    diag = np.linalg.norm(trest.max(0) - trest.min(0))
    dev = max(float(np.abs(got[k].astype(np.float64) - r).max()) for k, r in ref.items()) / diag
    check(dev <= 1e-6, "modal run: keys equal the library's within %.3g of the bbox diagonal" % dev)


def undo():
    with bpy.context.temp_override(**view3d()):
        bpy.ops.ed.undo()
    check(bpy.data.objects["target"].data.shape_keys is None, "one Ctrl+Z removes every key the run added")


def run_and_escape():
    # Slow every progress call down (here, not in the add-on: 0.2 s, about 4 s in all) so that the solve
    # is still running when the simulated Esc arrives, however fast the machine.
    from vebs_blender import job
    plain = job.Job._progress
    job.Job._progress = lambda self, stage, fraction: (time.sleep(0.2), plain(self, stage, fraction))[1]
    start()
    press_escape()


def press_escape():
    """Simulates Esc (again on every tick until the run ends: a loaded machine may drop one)."""
    win = bpy.context.window_manager.windows[0]
    win.event_simulate(type="ESC", value="PRESS")
    win.event_simulate(type="ESC", value="RELEASE")


def escape_done():
    if done():
        return True
    press_escape()
    return False


def escaped():
    last = state["operator"].LAST
    check(last["cancelled"], "Esc during the solve cancelled it: %s" % last.get("message"))
    check(bpy.data.objects["target"].data.shape_keys is None, "and left the target as it was")


PLAN = [(build, None), (run_and_compare, done), (compare, None), (undo, None), (run_and_escape, escape_done),
        (escaped, None)]


def tick():
    try:
        if "step" not in state:
            state["step"], state["waiting"] = 0, None
        if state["waiting"] is not None:
            if not state["waiting"]():
                state["ticks"] = state.get("ticks", 0) + 1
                if state["ticks"] > 600:
                    fail("the operator did not finish within 60 s")
                return 0.1
            state["waiting"] = None
        if state["step"] == len(PLAN):
            print("check_modal: all checks passed")
            sys.stdout.flush()
            os._exit(0)
        action, wait = PLAN[state["step"]]
        state["step"] += 1
        action()
        state["waiting"], state["ticks"] = wait, 0
    except Exception:
        traceback.print_exc()
        fail("exception")
    return 0.1


bpy.app.timers.register(tick, first_interval=1.0)
