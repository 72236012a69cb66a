# Run by tests/check_gltf_import.sh inside Blender (blender -b --factory-startup --python-exit-code 1
# --python blender_export.py -- TEMPLATE.glb CHARACTER.glb NEUTRAL.obj TARGET.obj SHAPE.obj...): Blender
# itself writes the two glTF files a user would bring. The template: the neutral as object "ICT" with one
# shape key per SHAPE.obj (named by its file). The character: the target as object "Head" with its UV
# map (the OBJ's vt) and a material "Skin", and a second object "Hat" (a cube with a material "Felt")
# that vebs must leave alone. Both meshes are built from the OBJ text (positions in centimetres, written
# as metres: times 0.01; OBJ y-up to Blender z-up: (x, y, z) -> (x, -z, y)), shaded smooth, their quads
# triangulated the same fixed way, and given the same UV map, so that Blender's exporter writes both
# heads with the same vertex order and triangles (it splits vertices at uv seams alone).
import numpy
numpy.bool = bool  # Debian 12's Blender 3.4 importer and exporter call numpy.bool, which NumPy 1.24 removed
import bmesh, bpy, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from obj_reference import read_obj

args = sys.argv[sys.argv.index('--') + 1:]
template_glb, character_glb, neutral_obj, target_obj, shapes = args[0], args[1], args[2], args[3], args[4:]

def blender_of(p):
    return (0.01 * p[0], -0.01 * p[2], 0.01 * p[1])

def faces_of(path):
    faces, uvs = [], []
    for line in open(path):
        w = line.split()
        if w and w[0] == 'f':
            faces.append([int(c.split('/')[0]) - 1 for c in w[1:]])
            uvs.append([int(c.split('/')[1]) - 1 for c in w[1:]])
    return faces, uvs

def head_object(name, obj_path, vt_path):
    positions, _, _ = read_obj(obj_path, False)
    _, vt, _ = read_obj(vt_path)
    faces, uv_faces = faces_of(vt_path)
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([blender_of(p) for p in positions], [], faces)
    layer = mesh.uv_layers.new(name='UVMap')
    for poly, uv in zip(mesh.polygons, uv_faces):
        for loop, k in zip(poly.loop_indices, uv):
            layer.data[loop].uv = vt[k]
    for poly in mesh.polygons:
        poly.use_smooth = True
    bm = bmesh.new()
    bm.from_mesh(mesh)
    bmesh.ops.triangulate(bm, faces=bm.faces[:], quad_method='FIXED', ngon_method='EAR_CLIP')
    bm.to_mesh(mesh)
    bm.free()
    o = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(o)
    return o

def export(path, objects):
    bpy.ops.object.select_all(action='DESELECT')
    for o in objects:
        o.select_set(True)
    bpy.ops.export_scene.gltf(filepath=path, export_format='GLB', use_selection=True, export_morph=True)

bpy.ops.wm.read_factory_settings(use_empty=True)
ict = head_object('ICT', neutral_obj, neutral_obj)
ict.shape_key_add(name='Basis')
for path in shapes:
    key = ict.shape_key_add(name=os.path.splitext(os.path.basename(path))[0])
    positions, _, _ = read_obj(path, False)
    for i, p in enumerate(positions):
        key.data[i].co = blender_of(p)
export(template_glb, [ict])

bpy.ops.wm.read_factory_settings(use_empty=True)
head = head_object('Head', target_obj, neutral_obj)
skin = bpy.data.materials.new('Skin')
skin.use_nodes = True
skin.node_tree.nodes['Principled BSDF'].inputs['Base Color'].default_value = (0.8, 0.6, 0.5, 1)
head.data.materials.append(skin)
bpy.ops.mesh.primitive_cube_add(size=0.05, location=(0, 0, 0.2))
hat = bpy.context.active_object
hat.name = 'Hat'
felt = bpy.data.materials.new('Felt')
hat.data.materials.append(felt)
export(character_glb, [head, hat])
print(f'Blender {bpy.app.version_string}: wrote {os.path.basename(template_glb)} ({len(shapes)} shape keys) and '
      f'{os.path.basename(character_glb)} (Head with UV map and Skin, Hat)')
