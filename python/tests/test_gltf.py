import json
import struct

import numpy as np

import vebs


def parse_glb(data):
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    json_len, json_type = struct.unpack_from("<I4s", data, 12)
    assert json_type == b"JSON"
    doc = json.loads(data[20:20 + json_len])
    bin_len, bin_type = struct.unpack_from("<I4s", data, 20 + json_len)
    assert bin_type == b"BIN\x00"
    return doc, data[28 + json_len:28 + json_len + bin_len]


def accessor(doc, binary, index):
    a = doc["accessors"][index]
    view = doc["bufferViews"][a["bufferView"]]
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    assert a["componentType"] == 5126 and a["type"] == "VEC3"  # float vec3
    return a, np.frombuffer(binary, dtype="<f4", count=3 * a["count"], offset=start).reshape(-1, 3)


def test_glb_morph_targets(demo, tmp_path):
    base = demo["target"]
    shapes, _ = vebs.generate_blendshapes(demo["source_rest"], demo["shapes"], base)
    ve = vebs.VirtualEdges.detect(base)
    vebs.export_glb(tmp_path / "face.glb", base, shapes, vedges=ve, name="demo face")
    data = (tmp_path / "face.glb").read_bytes()
    doc, binary = parse_glb(data)
    mesh = doc["meshes"][0]
    assert mesh["name"] == "demo face" and mesh["extras"]["targetNames"] == list(shapes)
    prim = mesh["primitives"][0]
    a, pos = accessor(doc, binary, prim["attributes"]["POSITION"])
    np.testing.assert_array_equal(pos, base.positions.astype(np.float32))
    for i, name in enumerate(shapes):
        a, delta = accessor(doc, binary, prim["targets"][i]["POSITION"])
        expected = (shapes[name] - base.positions).astype(np.float32)
        np.testing.assert_array_equal(delta, expected)
        assert a["min"] == expected.min(axis=0).tolist() and a["max"] == expected.max(axis=0).tolist()
    lines = doc["meshes"][1]["primitives"][0]  # the lines are a mesh (and a node) of their own
    assert lines["mode"] == 1 and doc["accessors"][lines["indices"]]["count"] == 2 * len(ve)
    assert doc["nodes"][1]["mesh"] == 1
    with vebs.Gltf(base) as g:
        g.add_morph("jawOpen", shapes["jawOpen"])
        g.set_animation("talk", [0.0, 0.5, 1.0], [[0.0], [1.0], [0.25]])
        doc, _ = parse_glb(g.to_bytes())
        assert doc["animations"][0]["name"] == "talk" and g.morph_count == 1
        try:
            g.add_morph("late", shapes["jawOpen"])
            raise AssertionError("a morph target after the animation must fail")
        except vebs.Error as e:
            assert e.status == "VEBS_ERROR_MISMATCH" and e.message


SEAM_OBJ = ("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
            "vt 0 0\nvt 0.5 0\nvt 0 1\nvt 0.5 1\nvt 0.25 0\nvt 0.25 1\nvt 0.75 0\nvt 0.75 1\n"
            "f 1/1 2/2 5/4 4/3\nf 2/5 3/7 6/8 5/6\n")


def test_glb_texcoords_unit_quantized(tmp_path):
    # Two quads whose middle column (vertices 1 and 4) is on a uv seam: written as 8 vertices.
    path = tmp_path / "seam.obj"
    path.write_text(SEAM_OBJ)
    base = vebs.Mesh.load_obj(path)
    shape = base.positions.copy()
    shape[0, 2] += 1.0
    with vebs.Gltf(base, unit_scale=0.01, sparse=0.0) as g:
        g.set_texcoords_obj(path)
        assert g.vertex_count == 8
        assert g.vertex_map.tolist() == [0, 1, 1, 2, 3, 4, 4, 5]
        g.add_morph("corner", shape)
        doc, binary = parse_glb(g.to_bytes())
    prim = doc["meshes"][0]["primitives"][0]
    _, pos = accessor(doc, binary, prim["attributes"]["POSITION"])
    np.testing.assert_array_equal(pos, (base.positions[[0, 1, 1, 2, 3, 4, 4, 5]] * 0.01).astype(np.float32))
    sparse = doc["accessors"][prim["targets"][0]["POSITION"]]["sparse"]
    assert sparse["count"] == 1  # only vertex 0 moves
    with vebs.Gltf(base, quantize=True) as g:
        g.set_texcoords([[0, 0]] * 8, list(range(8)))  # every corner its own uv: one vertex per corner
        assert g.vertex_count == 8
        g.add_morph("corner", shape)
        doc, _ = parse_glb(g.to_bytes())
    assert doc["extensionsRequired"] == ["KHR_mesh_quantization"]
    assert doc["accessors"][doc["meshes"][0]["primitives"][0]["targets"][0]["POSITION"]]["componentType"] == 5122


def test_gltf_file_round_trip(demo, tmp_path):
    """A GLB written by Gltf, read by GltfFile: the mesh and morph targets come back (float32), the
    weld map is the identity (no seams), and a rewrite adds a target while keeping the old ones."""
    base = demo["target"]
    shapes, _ = vebs.generate_blendshapes(demo["source_rest"], demo["shapes"], base)
    first = next(iter(shapes))
    vebs.export_glb(tmp_path / "face.glb", base, {first: shapes[first]}, name="demo face")
    with vebs.GltfFile(tmp_path / "face.glb") as f:
        index = f.find_mesh("demo face")
        mesh = f.mesh(index)
        assert mesh.vertex_count == base.vertex_count
        np.testing.assert_array_equal(mesh.positions, base.positions.astype(np.float32))
        assert f.morph_names(index) == [first]
        np.testing.assert_allclose(f.morph(index, 0), shapes[first], atol=1e-6)
        np.testing.assert_array_equal(f.weld_map(index), np.arange(base.vertex_count))
        moved = mesh.positions + [0.0, 0.0, 0.125]
        f.add_morph(index, "lift", moved)
        data = f.to_bytes()
    with vebs.GltfFile.from_bytes(data) as g:
        assert g.morph_names(0) == [first, "lift"]
        np.testing.assert_allclose(g.morph(0, 1), moved, atol=1e-6)
        np.testing.assert_allclose(g.morph(0, 0), shapes[first], atol=1e-6)
