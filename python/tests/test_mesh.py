import os

import numpy as np
import pytest

import vebs


def quad_grid(w, h):
    xs, ys = np.meshgrid(np.arange(w + 1.0), np.arange(h + 1.0))
    p = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    tris = []
    for y in range(h):
        for x in range(w):
            v = y * (w + 1) + x
            tris += [[v, v + 1, v + w + 2], [v, v + w + 2, v + w + 1]]
    return p, np.array(tris, dtype=np.uint32)


def test_mesh_from_arrays_any_layout():
    p, t = quad_grid(4, 3)
    m64 = vebs.Mesh(p, t)
    assert m64.vertex_count == 20 and m64.triangle_count == 24
    assert m64.edge_count == 4 * 4 + 3 * 5 + 12
    # float32 rows interleaved with other attributes (stride 24 bytes, 3 of 6 floats used)
    inter = np.zeros((20, 6), dtype=np.float32)
    inter[:, :3] = p
    m32 = vebs.Mesh(inter, t)
    np.testing.assert_array_equal(m32.positions, p)
    np.testing.assert_array_equal(m32.triangles, t)
    with m64, m32:
        pass
    with pytest.raises(ValueError):
        m64.vertex_count


def test_errors_carry_code_and_message():
    p, t = quad_grid(1, 1)
    t[1, 2] = 99
    with pytest.raises(vebs.Error) as e:
        vebs.Mesh(p, t)
    assert e.value.status == "VEBS_ERROR_OUT_OF_RANGE"
    assert e.value.code == -5
    assert "vertex 99" in e.value.message
    with pytest.raises(vebs.Error) as e:
        vebs.Mesh.load_obj("/nonexistent/face.obj")
    assert e.value.status == "VEBS_ERROR_IO"


def test_obj_round_trip(tmp_path):
    p, t = quad_grid(2, 2)
    p[:, 2] = np.sin(p[:, 0]) * 1e-3
    m = vebs.Mesh(p, t)
    m.save_obj(tmp_path / "m.obj")
    back = vebs.Mesh.load_obj(tmp_path / "m.obj")
    np.testing.assert_array_equal(back.positions, p)
    shape = back.with_positions(p * 2)
    del back  # the shape keeps the topology alive
    np.testing.assert_array_equal(shape.triangles, t)


def test_context_threads():
    ctx = vebs.Context(threads=2)
    assert ctx.threads == 2
    assert ctx.threads_in_use == 2
    ctx.threads = 0
    assert ctx.threads == 0
    assert ctx.threads_in_use == min(os.cpu_count(), 256)
    p, t = quad_grid(1, 1)
    m = vebs.Mesh(p, t, ctx=ctx)
    ctx.close()  # the mesh keeps the context alive
    assert m.triangle_count == 2
