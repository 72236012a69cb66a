# Run by tests/check_gltf_import.sh inside Blender (blender -b --factory-startup --python-exit-code 1
# --python blender_import_check.py -- CHARACTER.glb OUT.glb WELD.txt RESULTS_DIR NAME...): Blender's own
# importer reads the character file and the file vebs wrote from it, and OUT.glb must hold all of the
# character (the same objects with the same names, vertex counts, materials and UV layers; every
# object's vertices where they were, Head's basis included) plus the shape keys NAME... on Head, each
# within 1e-6 m of the library's results read independently: RESULTS_DIR/NAME.obj, the results of
# `vebs transfer` onto the welded head written as OBJ (glTF coordinates), vertex weld[i] for glTF
# vertex i (WELD.txt: one index per line). Blender's vertices are the glTF vertices in order.
import numpy
numpy.bool = bool  # Debian 12's Blender 3.4 importer calls numpy.bool, which NumPy 1.24 removed
import bpy, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obj_reference import read_obj

args = sys.argv[sys.argv.index('--') + 1:]
character, out, weld_path, results, names = args[0], args[1], args[2], args[3], args[4:]
weld = [int(line) for line in open(weld_path)]
failures = []
def check(ok, what):
    if not ok:
        failures.append(what)

def scene(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path)
    objects = {}
    for o in bpy.data.objects:
        if o.type != 'MESH':
            continue
        m = o.data
        keys = [k.name for k in m.shape_keys.key_blocks] if m.shape_keys else []
        coords = {k.name: [tuple(o.matrix_world @ d.co) for d in k.data] for k in m.shape_keys.key_blocks} \
            if m.shape_keys else {'Basis': [tuple(o.matrix_world @ v.co) for v in m.vertices]}
        objects[o.name] = dict(vertices=len(m.vertices), polygons=len(m.polygons),
                               materials=[s.material.name if s.material else None for s in o.material_slots],
                               uv_layers=[u.name for u in m.uv_layers], keys=keys, coords=coords)
    return objects

def largest(a, b):
    return max(max(abs(p[c] - q[c]) for c in range(3)) for p, q in zip(a, b))

before, after = scene(character), scene(out)
check(sorted(before) == sorted(after), f'objects {sorted(after)}, expected {sorted(before)}')
for name, o in before.items():
    a = after.get(name)
    if a is None:
        continue
    for what in ('vertices', 'polygons', 'materials', 'uv_layers'):
        check(a[what] == o[what], f'{name}: {what} {a[what]}, expected {o[what]}')
    if a['vertices'] == o['vertices']:
        w = largest(a['coords']['Basis'], o['coords']['Basis'])
        print(f'{name}: {a["vertices"]} vertices, materials {a["materials"]}, UV layers {a["uv_layers"]}, '
              f'basis moved by {w:.3g} m')
        check(w <= 1e-9, f'{name}: the basis moved by {w:.3g} m')
head = after.get('Head')
check(head is not None and head['keys'] == ['Basis'] + names, f'Head shape keys {head and head["keys"]}, '
      f'expected Basis + {names}')
if head and head['keys'] == ['Basis'] + names:
    check(len(weld) == head['vertices'], f'{len(weld)} weld entries for {head["vertices"]} vertices')
    for name in names:
        shape, _, _ = read_obj(os.path.join(results, name + '.obj'), False)
        reference = [(shape[w][0], -shape[w][2], shape[w][1]) for w in weld]  # glTF y-up -> Blender z-up
        w = largest(head['coords'][name], reference)
        print(f'{name}: largest difference {w:.3g} m from the library\'s result')
        check(w <= 1e-6, f'shape key {name} is {w:.3g} m from the library\'s result')
for f in failures:
    print('FAIL ' + f)
print(f'Blender {bpy.app.version_string}: {os.path.basename(out)} holds all of {os.path.basename(character)} and '
      f'{len(names)} new shape keys' + (' within 1e-6 m' if not failures else ''))
sys.exit(1 if failures else 0)
