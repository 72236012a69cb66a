import numpy as np
import pytest

import vebs

pytestmark = pytest.mark.skipif(not vebs.rig.AVAILABLE, reason="the library has no vebs_rig_* calls")


def test_rig_starts_from_the_transfer(demo):
    src, tgt = demo["source_rest"], demo["target"]
    names = ["jawOpen", "mouthSmile", "eyeBlink_L", "cheekPuff"]
    solver = vebs.Solver(src, tgt, vedges=vebs.VirtualEdges.detect(tgt))
    solver.assemble()
    transfer = solver.solve_batch(np.stack([demo["shapes"][k] for k in names]))
    weights = np.array([[0.5, 0.2, 0.0, 0.1], [0.0, 0.8, 0.3, 0.0], [0.9, 0.0, 0.0, 0.6]])
    b0 = tgt.positions
    examples = [tgt.with_positions(b0 + np.einsum("s,svc->vc", w, transfer - b0)) for w in weights]
    template = [src.with_positions(demo["shapes"][k]) for k in names]
    rig = vebs.Rig(solver, template, examples, weights, rounds=0)
    assert (rig.shape_count, rig.example_count, rig.rounds) == (4, 3, 0)
    assert rig.run() == 0 and rig.rounds_run == 0
    # no rounds: the transfer itself, and the examples (blends of it) are reproduced exactly
    np.testing.assert_array_equal(rig.shapes, transfer)
    np.testing.assert_array_equal(rig.weights, weights)
    assert rig.residual_rms < 1e-12
    rig.rounds = 2
    assert rig.run() == 0 and rig.rounds_run == 2
    assert rig.shapes.shape == transfer.shape and np.all((rig.weights >= 0) & (rig.weights <= 1))
    with pytest.raises(AttributeError):
        rig.residual_rms = 0
    with pytest.raises(ValueError):
        vebs.Rig(solver, template, examples, weights[:2])


def test_rig_weight_norm(demo):
    src, tgt = demo["source_rest"], demo["target"]
    names = ["jawOpen", "mouthSmile", "eyeBlink_L"]
    solver = vebs.Solver(src, tgt)
    solver.assemble()
    template = [src.with_positions(demo["shapes"][k]) for k in names]
    # examples the transfer cannot reproduce exactly: blends of the template's own offsets
    b0, a0 = tgt.positions, src.positions
    true_weights = np.array([[0.7, 0.1, 0.0], [0.0, 0.6, 0.4], [0.3, 0.0, 0.9]])
    examples = [tgt.with_positions(b0 + np.einsum("s,svc->vc", w, np.stack([demo["shapes"][k] for k in names]) - a0))
                for w in true_weights]
    initial = np.clip(true_weights + 0.15, 0, 1)
    edges = vebs.Rig(solver, template, examples, initial, rounds=2)
    assert edges.weight_norm == "edges"
    vertices = vebs.Rig(solver, template, examples, initial, rounds=2, weight_norm="vertices")
    assert vertices.weight_norm == "vertices"
    assert edges.run() == 0 and vertices.run() == 0
    assert np.max(np.abs(edges.weights - vertices.weights)) > 1e-6
    vertices.weight_norm = 1  # the pinned number works too
    assert vertices.weight_norm == "edges" and vertices.run() == 0
    np.testing.assert_array_equal(vertices.weights, edges.weights)
    with pytest.raises(ValueError):
        vertices.weight_norm = "faces"
    with pytest.raises(vebs.Error):
        vertices.weight_norm = 3
    assert vertices.weight_norm == "edges"


def test_rig_weight_fit(demo):
    src, tgt = demo["source_rest"], demo["target"]
    names = ["jawOpen", "mouthSmile", "eyeBlink_L"]
    solver = vebs.Solver(src, tgt)
    solver.assemble()
    template = [src.with_positions(demo["shapes"][k]) for k in names]
    b0, a0 = tgt.positions, src.positions
    true_weights = np.array([[0.7, 0.1, 0.0], [0.0, 0.6, 0.4], [0.3, 0.0, 0.9]])
    examples = [tgt.with_positions(b0 + np.einsum("s,svc->vc", w, np.stack([demo["shapes"][k] for k in names]) - a0))
                for w in true_weights]
    initial = np.where(true_weights > 0, np.clip(true_weights - 0.15, 0.05, 1), 0)
    anchored = vebs.Rig(solver, template, examples, initial, rounds=3)
    assert anchored.weight_fit == "anchored" and anchored.ve_targets == "examples"
    free = vebs.Rig(solver, template, examples, initial, rounds=3, weight_fit="free")
    assert free.weight_fit == "free"
    assert anchored.run() == 0 and free.run() == 0
    # the anchored fit keeps the weights the guesses leave at 0 at 0
    assert np.all(anchored.weights[initial == 0] == 0)
    assert np.max(np.abs(anchored.weights - free.weights)) > 1e-6
    free.weight_fit = 2  # the pinned number works too
    assert free.weight_fit == "anchored" and free.run() == 0
    np.testing.assert_array_equal(free.weights, anchored.weights)
    with pytest.raises(ValueError):
        free.weight_fit = "loose"
    with pytest.raises(vebs.Error):
        free.weight_fit = 3
