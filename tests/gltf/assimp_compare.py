# Run by tests/check_gltf_assimp.sh: reads assimp_dump's output (stdin) for a GLB of `vebs transfer` and
# checks the first mesh against the OBJ files (obj_reference.py): the seam-split vertex count, one anim
# mesh (morph target) per NAME with its name, and the basis and every anim mesh within 1e-6 m of the
# target's and the results' OBJ positions times UNIT. Every other mesh (the virtual edges) must carry
# the same anim meshes. Usage: assimp_compare.py TARGET.obj RESULTS_DIR UNIT NAME... < DUMP
import os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obj_reference import read_obj, written_vertices, largest_difference

target_obj, results, unit, names = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4:]
meshes = []  # (name, vertex count, {positions name: [xyz]}) in order
for line in sys.stdin:
    w = line.split()
    if w[0] == 'mesh':
        meshes.append((' '.join(w[1:-2]), int(w[-2]), {}, []))
    elif w[0] == 'positions':
        current = meshes[-1][2].setdefault(' '.join(w[1:]), [])
        meshes[-1][3].append(' '.join(w[1:]))
    else:
        current.append(tuple(float(x) for x in w))
failures = []
base, _, corners = read_obj(target_obj)
split = written_vertices(len(base), corners)
metres = lambda p: (p[0] * unit, p[1] * unit, p[2] * unit)  # assimp keeps glTF's axes
name, count, positions, order = meshes[0]
if count != len(split):
    failures.append(f'{name}: {count} vertices, expected {len(split)}')
if order != ['basis'] + names:
    failures.append(f'{name}: anim meshes {order[1:]}, expected {names}')
else:
    w = largest_difference(positions['basis'], split, base, metres)
    print(f'basis: largest difference {w:.3g} m')
    if w > 1e-6:
        failures.append(f'the basis is {w:.3g} m from the target OBJ')
    for n in names:
        shape, _, _ = read_obj(os.path.join(results, n + '.obj'), False)
        w = largest_difference(positions[n], split, shape, metres)
        print(f'{n}: largest difference {w:.3g} m')
        if w > 1e-6:
            failures.append(f'anim mesh {n} is {w:.3g} m from the result OBJ')
for other in meshes[1:]:
    if other[3] != ['basis'] + names:
        failures.append(f'mesh {other[0]}: anim meshes {other[3][1:]}, expected {names}')
for f in failures:
    print('FAIL ' + f)
print(f'assimp: {len(meshes)} meshes, {len(names)} morph targets each' + ('' if failures else ', within 1e-6 m'))
sys.exit(1 if failures else 0)
