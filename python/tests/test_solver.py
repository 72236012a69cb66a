import threading

import numpy as np
import pytest

import vebs


@pytest.fixture(scope="module")
def plain(demo):
    s = vebs.Solver(demo["source_rest"], demo["target"])
    assert s.assemble() == 0 and s.assembled
    return s


def test_parameters_and_queries(demo):
    ve = vebs.VirtualEdges.detect(demo["target"])
    s = vebs.Solver(demo["source_rest"], demo["target"], alpha=2.0, eps=1e-2, mode="gradient", vedges=ve)
    assert (s.alpha, s.eps, s.mode) == (2.0, 1e-2, "gradient")
    assert s.vedge_count == len(ve)
    with pytest.raises(vebs.Error) as e:
        s.solve(demo["shapes"]["jawOpen"])
    assert e.value.status == "VEBS_ERROR_NOT_ASSEMBLED" and e.value.code == -10
    s.assemble()
    n = demo["target"].vertex_count
    assert s.unknown_count == n and s.nonzero_count > n
    assert s.triangle_flags.shape == (demo["target"].triangle_count,) and not s.triangle_flags.any()
    s.alpha = 1.0  # enters the matrix: stale until assembled again
    assert not s.assembled
    with pytest.raises(vebs.Error) as e:
        s.solve(demo["shapes"]["jawOpen"])
    assert e.value.code == -11 and "assemble again" in e.value.message
    with pytest.raises(vebs.Error) as e:
        s.eps = -1
    assert e.value.status == "VEBS_ERROR_INVALID_ARGUMENT"
    with pytest.raises(ValueError):
        s.mode = "sideways"
    lo, hi = vebs.solver.parameter_bounds("alpha")
    assert lo == 0 and hi >= 1
    # The one-sided mode needs the plain factor: stale until assembled in that mode.
    s.assemble()
    s.mode = "one_sided"
    assert s.mode == "one_sided" and not s.assembled
    s.assemble()
    assert s.assembled and s.ve_floor == 0.8
    s.ve_floor = 0.5  # enters the solves only
    assert s.assembled and s.ve_floor == 0.5
    assert vebs.solver.parameter_bounds("ve_floor") == (0.0, 1.0)
    with pytest.raises(vebs.Error):
        s.ve_floor = 1.5


def test_onto_itself_and_translation(demo):
    """Transferring onto the source itself reproduces the pose; a translated pose translates the target
    (aligned: by the translation seen in the target's frame, scale * R @ shift; as given: by the shift)."""
    src, tgt = demo["source_rest"], demo["target"]
    pose = demo["shapes"]["jawOpen"]
    own = vebs.Solver(src, src)
    own.assemble()
    np.testing.assert_allclose(own.solve(pose), pose, rtol=0, atol=1e-9)
    s = vebs.Solver(src, tgt)
    s.align = "always"
    s.assemble()
    shift = np.array([0.5, -1.25, 2.0])
    scale, R, _ = s.alignment
    np.testing.assert_allclose(s.solve(src.positions + shift), tgt.positions + scale * R @ shift, rtol=0, atol=1e-9)
    s.align = "none"
    s.assemble()
    np.testing.assert_allclose(s.solve(src.positions + shift), tgt.positions + shift, rtol=0, atol=1e-9)


def test_float32_strided_input_equals_float64(plain, demo):
    pose = demo["shapes"]["mouthSmile"]
    # an engine-style interleaved float32 buffer: xyz + normal + uv (8 floats, 32-byte stride)
    buf = np.zeros((pose.shape[0], 8), dtype=np.float32)
    buf[:, :3] = pose
    assert buf.strides[0] == 32
    as64 = buf[:, :3].astype(np.float64)
    np.testing.assert_array_equal(plain.solve(buf), plain.solve(as64))
    # Fortran-ordered or reversed-row input is made contiguous, same numbers
    np.testing.assert_array_equal(plain.solve(np.asfortranarray(as64)), plain.solve(as64))
    np.testing.assert_array_equal(plain.solve(as64[::-1][::-1]), plain.solve(as64))


def test_output_into_caller_buffers(plain, demo):
    pose = demo["shapes"]["cheekPuff"]
    ref = plain.solve(pose)
    out = np.full((pose.shape[0], 8), 7.0, dtype=np.float32)
    assert plain.solve(pose, out=out) is out
    np.testing.assert_array_equal(out[:, :3], ref.astype(np.float32))
    assert np.all(out[:, 3:] == 7.0)  # the other attributes of the rows stay
    with pytest.raises(ValueError):
        plain.solve(pose, out=np.empty((3, 3)))


def test_batch_matches_single_solves(plain, demo):
    names = list(demo["shapes"])
    stack = np.stack([demo["shapes"][k] for k in names])
    singles = np.stack([plain.solve(p) for p in stack])
    out = plain.solve_batch(stack)
    np.testing.assert_allclose(out, singles, rtol=0, atol=1e-12)
    # a batch of one is the single solve bit for bit
    np.testing.assert_array_equal(plain.solve_batch(stack[:1])[0], singles[0])
    # strided float32 stack into a strided float32 output
    buf = np.zeros((len(names), stack.shape[1], 5), dtype=np.float32)
    buf[:, :, :3] = stack
    res = np.zeros_like(buf)
    plain.solve_batch(buf, out=res)
    np.testing.assert_array_equal(res[:, :, :3], plain.solve_batch(buf[:, :, :3].astype(np.float64))
                                  .astype(np.float32))


def test_pins(demo):
    src, tgt = demo["source_rest"], demo["target"]
    pins = [0, 17, 100]
    s = vebs.Solver(src, tgt, pins=pins)
    s.assemble()
    assert s.unknown_count == tgt.vertex_count - 3
    values = tgt.positions[pins] + [[0.1, 0.2, 0.3]]
    out = s.solve(demo["shapes"]["jawOpen"], pins=values)
    np.testing.assert_array_equal(out[pins], values)
    with pytest.raises(ValueError):
        s.solve(demo["shapes"]["jawOpen"], pins=values[:2])
    s.set_pins(None)
    assert not s.assembled


def test_solve_gradients_with_source_gradients(plain, demo):
    """Identity gradients with the rest pose as source give the target rest back."""
    src, tgt = demo["source_rest"], demo["target"]
    m = tgt.triangle_count
    eye = np.broadcast_to(np.eye(3), (1, m, 3, 3))
    out = plain.solve_gradients(eye, src.positions[None])
    np.testing.assert_allclose(out[0], tgt.positions, rtol=0, atol=1e-9)
    with pytest.raises(ValueError):
        plain.solve_gradients(eye[:, :-1], src.positions[None])


def test_threads_share_an_assembled_solver(plain, demo):
    names = list(demo["shapes"])
    ref = {k: plain.solve(demo["shapes"][k]) for k in names}
    got = {}

    def work(k):
        got[k] = plain.solve(demo["shapes"][k])

    threads = [threading.Thread(target=work, args=(k,)) for k in names]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in names:
        np.testing.assert_array_equal(got[k], ref[k])
