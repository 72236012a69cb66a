# Run by tests/check_gltf_blender.sh inside Blender (blender -b --factory-startup --python-exit-code 1
# --python blender_check.py -- GLB TARGET.obj RESULTS_DIR UNIT NAME...): imports GLB with Blender's own
# glTF importer and checks it against the library's results, read independently from the OBJ files:
# one face object with one UV layer, the shape keys named NAME... in order, the virtual edges (when
# the file has them) as an object of their own, and the basis and every key within 1e-6 m of the
# target's and the results' OBJ positions times UNIT (metres per OBJ unit). The written vertices are
# found by the documented rule (docs/gltf.md): the distinct (vertex, vt) pairs of the OBJ's face
# corners sorted by vertex then vt, and each vertex no face uses (obj_reference.py).
import numpy
numpy.bool = bool  # Debian 12's Blender 3.4 importer calls numpy.bool, which NumPy 1.24 removed
import bpy, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obj_reference import read_obj, written_vertices, largest_difference

args = sys.argv[sys.argv.index('--') + 1:]
glb, target_obj, results, unit, names = args[0], args[1], args[2], float(args[3]), args[4:]
failures = []
def check(ok, what):
    if not ok:
        failures.append(what)

base, vt, corners = read_obj(target_obj)
split = written_vertices(len(base), corners)

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
meshes = [o for o in bpy.data.objects if o.type == 'MESH']
face = [o for o in meshes if len(o.data.polygons) > 0]
edges = [o for o in meshes if len(o.data.polygons) == 0]
check(len(face) == 1, f'{len(face)} face objects, expected 1')
o = face[0]
m = o.data
check(len(m.vertices) == len(split), f'{len(m.vertices)} vertices, expected {len(split)} (the seam split)')
check(len(m.uv_layers) == 1, f'{len(m.uv_layers)} UV layers, expected 1')
key_names = [k.name for k in m.shape_keys.key_blocks] if m.shape_keys else []
check(key_names == ['Basis'] + names, f'shape keys {key_names}, expected Basis + {names}')

def blender_of(p):
    # glTF is Y up, Blender Z up: the importer maps glTF (x, y, z) to Blender (x, -z, y).
    return (p[0] * unit, -p[2] * unit, p[1] * unit)

def worst(coords, reference):
    return largest_difference(coords, split, reference, blender_of)

world = o.matrix_world
def key_coords(block):
    return [world @ d.co for d in block.data]

if len(m.vertices) == len(split) and key_names == ['Basis'] + names:
    w = worst(key_coords(m.shape_keys.key_blocks['Basis']), base)
    print(f'basis: largest difference {w:.3g} m')
    check(w <= 1e-6, f'the basis is {w:.3g} m from the target OBJ (times {unit})')
    for name in names:
        shape, _, _ = read_obj(os.path.join(results, name + '.obj'), False)
        w = worst(key_coords(m.shape_keys.key_blocks[name]), shape)
        print(f'{name}: largest difference {w:.3g} m')
        check(w <= 1e-6, f'shape key {name} is {w:.3g} m from the result OBJ (times {unit})')
    # Every loop's uv is its vertex's vt (each written vertex has one).
    layer = m.uv_layers[0].data
    bad = 0
    for loop in m.loops:
        uv = split[loop.vertex_index][1]
        want = vt[uv] if uv is not None else (0.0, 1.0)
        got = layer[loop.index].uv
        bad += abs(got[0] - want[0]) > 1e-6 or abs(got[1] - want[1]) > 1e-6
    check(bad == 0, f'{bad} loops whose uv is not their vertex\'s vt')
if edges:
    e = edges[0].data
    print(f'virtual edges: an object of {len(e.edges)} edges with {len(e.shape_keys.key_blocks) - 1 if e.shape_keys else 0} keys')
    check(len(edges) == 1 and e.shape_keys is not None and [k.name for k in e.shape_keys.key_blocks] == ['Basis'] + names,
          'the virtual edges are not one object with the same shape keys')
for f in failures:
    print('FAIL ' + f)
print(f'Blender {bpy.app.version_string}: {os.path.basename(glb)}: {len(m.vertices)} vertices, 1 UV layer, '
      f'{len(names)} shape keys' + (' within 1e-6 m' if not failures else ''))
sys.exit(1 if failures else 0)
