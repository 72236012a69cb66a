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


TRUE_WEIGHTS = np.array([[0.7, 0.1, 0.0], [0.0, 0.6, 0.4], [0.3, 0.0, 0.9]])


def _offset_examples(demo):
    """A plain solver, three template shapes and examples the transfer cannot reproduce exactly:
    blends of the template's own offsets with TRUE_WEIGHTS."""
    src, tgt = demo["source_rest"], demo["target"]
    names = ["jawOpen", "mouthSmile", "eyeBlink_L"]
    solver = vebs.Solver(src, tgt)
    solver.assemble()
    template = [src.with_positions(demo["shapes"][k]) for k in names]
    b0, a0 = tgt.positions, src.positions
    examples = [tgt.with_positions(b0 + np.einsum("s,svc->vc", w, np.stack([demo["shapes"][k] for k in names]) - a0))
                for w in TRUE_WEIGHTS]
    return solver, template, examples


@pytest.mark.parametrize("name, default, other, default_number, bad", [
    ("weight_norm", "edges", "vertices", 1, "faces"),
    ("weight_fit", "anchored", "free", 2, "loose"),
])
def test_rig_choices(demo, name, default, other, default_number, bad):
    solver, template, examples = _offset_examples(demo)
    initial = np.where(TRUE_WEIGHTS > 0, np.clip(TRUE_WEIGHTS - 0.15, 0.05, 1), 0)
    first = vebs.Rig(solver, template, examples, initial, rounds=3)
    assert getattr(first, name) == default and first.ve_targets == "examples"
    second = vebs.Rig(solver, template, examples, initial, rounds=3, **{name: other})
    assert getattr(second, name) == other
    assert first.run() == 0 and second.run() == 0
    assert np.max(np.abs(first.weights - second.weights)) > 1e-6
    # the default (anchored) fit keeps the weights the guesses leave at 0 at 0
    assert np.all(first.weights[initial == 0] == 0)
    setattr(second, name, default_number)  # the pinned number works too
    assert getattr(second, name) == default and second.run() == 0
    np.testing.assert_array_equal(second.weights, first.weights)
    with pytest.raises(ValueError):
        setattr(second, name, bad)
    with pytest.raises(vebs.Error):
        setattr(second, name, 3)
    assert getattr(second, name) == default
