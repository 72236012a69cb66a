"""The whole pipeline from Python equals the C CLI's to the last bit (OBJs are written with shortest
round-trip digits, so reading them back gives the CLI's doubles exactly)."""
import json
import os
import subprocess

import numpy as np
import pytest

import vebs
from conftest import run_cli


def read(path):
    with vebs.Mesh.load_obj(path) as m:
        return m.positions


def test_demo_equals_cli_bit_for_bit(demo, demo_cli_out):
    cli_report = json.loads((demo_cli_out / "report.json").read_text())
    cli_rows = {r["name"]: r for r in cli_report["shapes"]}
    for ve, sub in ((True, "ve"), (False, "plain")):
        # vebs demo keeps every detected edge and solves shape by shape
        shapes, report = vebs.generate_blendshapes(demo["source_rest"], demo["shapes"], demo["target"], ve=ve,
                                                   thin=0, labels=demo["labels"])
        assert list(shapes) == list(cli_rows) == vebs.demo.shape_names()
        for name, result in shapes.items():
            assert np.array_equal(result, read(demo_cli_out / sub / (name + ".obj"))), (sub, name)
            pairs = report["shapes"][name]["new_pairs"]
            cli_pairs = {(p["part_a"], p["part_b"]): p for p in cli_rows[name]["part_pairs"]}
            result_key = "new_intersecting_pairs" if ve else "plain_new_intersecting_pairs"
            assert pairs["skin_mouth_socket"]["result"] == cli_pairs[0, 2][result_key]
            assert pairs["skin_mouth_socket"]["source"] == cli_pairs[0, 2]["source_new_intersecting_pairs"]
            assert pairs["skin_eye_sockets"]["result"] == cli_pairs[0, 3][result_key]
        assert report["shape_count"] == len(shapes) and report["vertex_count"] == cli_report["counts"]["vertices"]
        if ve:
            assert report["virtual_edges"] == cli_report["counts"]["virtual_edges"]
            assert report["parameters"]["tau_d"] == cli_report["options"]["tau_d"]
            assert report["parameters"]["ve_mode"] == "closing_relative" and report["parameters"]["thin"] == 0
            assert sum(r["new_pairs"]["skin_mouth_socket"]["result"] for r in report["shapes"].values()) == 0
        else:
            assert report["virtual_edges"] == 0 and not report["parameters"]["ve"]
        for key in ("load", "detect", "assemble", "solve", "measure", "total"):
            assert report["seconds"][key] >= 0
    edges = vebs.VirtualEdges.read(demo["target"], demo_cli_out / "vedges.txt")
    np.testing.assert_array_equal(edges.pairs, vebs.VirtualEdges.detect(demo["target"]).pairs)


def test_files_in_float32_strided_and_batch(demo, demo_cli_out, tmp_path):
    """OBJ paths in (the CLI's template files), results written like the target; float32 rows with
    padding give the float64 result of the same values; batch solves agree to rounding."""
    names = vebs.demo.shape_names()
    paths = [demo_cli_out / "template" / (k + ".obj") for k in names]
    shapes, report = vebs.generate_blendshapes(demo_cli_out / "template" / "neutral.obj", paths,
                                               demo_cli_out / "target.obj", thin=0)
    assert list(shapes) == names
    written = vebs.save_blendshapes(shapes, demo_cli_out / "target.obj", tmp_path)  # like target.obj
    for name, path in zip(names, written):
        assert os.path.basename(path) == name + ".obj"
        assert (tmp_path / (name + ".obj")).read_bytes() == (demo_cli_out / "ve" / (name + ".obj")).read_bytes()
    padded = {}
    for k in names:
        buf = np.zeros((demo["target"].vertex_count, 6), dtype=np.float32)
        buf[:, :3] = demo["shapes"][k]
        padded[k] = buf
    from32, _ = vebs.generate_blendshapes(demo["source_rest"], padded, demo["target"])
    from64, _ = vebs.generate_blendshapes(demo["source_rest"], {k: v[:, :3].astype(np.float64)
                                                               for k, v in padded.items()}, demo["target"])
    for k in names:
        assert np.array_equal(from32[k], from64[k]), k
    batched, _ = vebs.generate_blendshapes(demo["source_rest"], demo["shapes"], demo["target"], thin=0, batch=True)
    for k in names:
        np.testing.assert_allclose(batched[k], shapes[k], rtol=0, atol=1e-12)


def test_generator_caches_the_solver(demo):
    with vebs.Generator(demo["source_rest"], demo["target"], alpha=2.0, tau_f=2.5, thin=0.3) as g:
        assert g.report["parameters"]["alpha"] == 2.0 and g.report["parameters"]["thin"] == 0.3
        assert g.report["virtual_edges"] == len(g.vedges) < g.vedges.candidate_count
        first, _ = g.solve({"jawOpen": demo["shapes"]["jawOpen"]})
        again, info = g.solve({"jawOpen": demo["shapes"]["jawOpen"], "cheekSuck": demo["shapes"]["cheekSuck"]})
        assert np.array_equal(first["jawOpen"], again["jawOpen"])
        assert info["shapes"] == {"jawOpen": {}, "cheekSuck": {}}  # no labels, no counts
    assert demo["target"].vertex_count > 0  # the caller's meshes stay open
    with pytest.raises(TypeError):
        vebs.Generator(demo["source_rest"], demo["target"], alfa=1)


def ict_transfer_args(ict_dir):
    face = os.path.join(ict_dir, "FaceXModel")
    names = sorted(f[:-4] for f in os.listdir(face) if f.endswith(".obj") and f != "generic_neutral_mesh.obj"
                   and not f.startswith("identity"))
    return os.path.join(face, "generic_neutral_mesh.obj"), [os.path.join(face, k + ".obj") for k in names]


def cli_has(cli, command):
    done = subprocess.run([cli, command, "--help"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return done.returncode == 0


def test_ict_equals_cli_transfer(cli, ict_dir, tmp_path):
    """vebs transfer with its defaults (one batch solve) and generate_blendshapes(batch=True) give the
    same results. vebs transfer writes 9 significant digits (programs/vebs/cmd_transfer.c, OBJ_DIGITS),
    so the comparison is of the files: the Python results written alike are the same bytes."""
    assert cli_has(cli, "transfer"), "the vebs CLI has no transfer command"
    rest, paths = ict_transfer_args(ict_dir)
    assert len(paths) == 57
    target = os.path.join(ict_dir, "targets", "thin_cheek_a.obj")
    sources = [a for p in paths for a in ("--source", p)]
    run_cli(cli, "transfer", "--source-rest", rest, "--target", target, "--out", tmp_path / "cli", *sources)
    shapes, report = vebs.generate_blendshapes(rest, paths, target, batch=True)
    assert report["vertex_count"] == 26719 and report["virtual_edges"] > 0
    written = vebs.save_blendshapes(shapes, target, tmp_path / "py", digits=9)
    for name, path in zip(shapes, written):
        with open(path, "rb") as a, open(tmp_path / "cli" / (name + ".obj"), "rb") as b:
            assert a.read() == b.read(), name


def test_ict_other_topology_equals_cli_transfer(cli, ict_dir, tmp_path):
    """A target of another topology through markers, the template cut to its face (vertices
    0-14061): vebs transfer --markers --source-vertices and generate_blendshapes(markers=,
    source_ranges=, batch=True) write the same bytes."""
    rest, _ = ict_transfer_args(ict_dir)
    face = os.path.dirname(rest)
    paths = [os.path.join(face, k + ".obj") for k in ("jawOpen", "mouthPucker", "eyeBlink_L", "browInnerUp_R")]
    target = os.path.join(ict_dir, "targets", "remeshed_c.obj")
    markers = os.path.join(ict_dir, "targets", "remeshed_c.markers.txt")
    sources = [a for p in paths for a in ("--source", p)]
    run_cli(cli, "transfer", "--source-rest", rest, "--target", target, "--out", tmp_path / "cli", "--markers",
            markers, "--source-vertices", "0-14061", *sources)
    shapes, report = vebs.generate_blendshapes(rest, paths, target, markers=markers, source_ranges=[(0, 14061)],
                                               batch=True)
    assert report["vertex_count"] == 8448 and report["virtual_edges"] > 0
    written = vebs.save_blendshapes(shapes, target, tmp_path / "py", digits=9)
    for name, path in zip(shapes, written):
        with open(path, "rb") as a, open(tmp_path / "cli" / (name + ".obj"), "rb") as b:
            assert a.read() == b.read(), name


def test_ict_thin_cheek_safety(ict_dir, ict_parts):
    """On the ICT head onto the thin-cheeked target with the library's defaults, the shapes that
    drive the cheek through the mouth socket under plain transfer gain no skin against mouth-socket
    intersection their source lacks (mouthClose, a corrective shape, has pairs of its own: no more)."""
    rest, _ = ict_transfer_args(ict_dir)
    face = os.path.dirname(rest)
    risky = ["jawOpen", "mouthPucker", "mouthLeft", "mouthFunnel", "mouthClose"]
    paths = [os.path.join(face, k + ".obj") for k in risky]
    parts = ict_parts
    target = os.path.join(ict_dir, "targets", "thin_cheek_a.obj")
    _, report = vebs.generate_blendshapes(rest, paths, target, labels=parts)
    _, plain = vebs.generate_blendshapes(rest, paths, target, labels=parts, ve=False)
    assert report["virtual_edges"] > 0
    gained = 0
    for name in risky:
        mouth = report["shapes"][name]["new_pairs"]["skin_mouth_socket"]
        plain_mouth = plain["shapes"][name]["new_pairs"]["skin_mouth_socket"]
        assert mouth["result"] <= mouth["source"], (name, mouth)
        gained += plain_mouth["result"] > plain_mouth["source"]
    assert gained >= 2  # plain transfer does penetrate here: the check has teeth
