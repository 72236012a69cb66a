"""The similarity alignment through the Python package: the estimate of a known similarity, a mirror
refused naming the axis, and a solver on a scaled, turned, moved copy of the source that transfers a
pose to its map (analytic: in the working frame target and source coincide)."""
import numpy as np
import pytest

import vebs


def _rotation(seed):
    q = np.random.default_rng(seed).normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_estimate_and_mirror():
    rng = np.random.default_rng(1)
    p = rng.uniform(-1, 1, size=(30, 3))
    R, t = _rotation(2), np.array([1000.0, -3.0, 7.0])
    q = 10 * p @ R.T + t
    s, R2, t2 = vebs.similarity_estimate(p, q)
    assert abs(s - 10) < 1e-12 and np.abs(R2 - R).max() < 1e-12 and np.abs(t2 - t).max() < 1e-9
    with pytest.raises(vebs.Error, match="flip the y axis"):
        vebs.similarity_estimate(p, p * [1, -1, 1])


def test_solver_on_moved_copy():
    nx, ny = 8, 6
    x, y = np.meshgrid(np.arange(nx + 1, dtype=float), np.arange(ny + 1, dtype=float))
    p = np.stack([x.ravel(), y.ravel(), 0.3 * np.sin(x.ravel()) * np.cos(0.7 * y.ravel())], axis=1)
    tris = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            tris += [[a, a + 1, a + nx + 2], [a, a + nx + 2, a + nx + 1]]
    source = vebs.Mesh(p, np.array(tris))
    R, t = _rotation(5), np.array([0.0, 600.0, -800.0])
    target = vebs.Mesh(0.01 * p @ R.T + t, np.array(tris))
    solver = vebs.Solver(source, target)
    assert solver.align == "auto" and solver.aligned
    s, R2, t2 = solver.alignment
    assert abs(s - 0.01) < 1e-14 and np.abs(R2 - R).max() < 1e-12
    assert np.abs(solver.working_target - p).max() < 1e-9
    solver.assemble()
    pose = p + np.stack([0.2 * np.sin(p[:, 1]), 0.1 * p[:, 0] * p[:, 2], 0 * p[:, 0]], axis=1)
    out = solver.solve(pose)
    assert np.abs(out - (0.01 * pose @ R.T + t)).max() < 1e-9


def test_auto_dead_zone():
    """'auto' leaves a target near the identity as given (1.02 times, turned by 2 degrees) and aligns
    one clearly away (turned by 6 degrees); 'always' aligns both."""
    rng = np.random.default_rng(3)
    p = rng.uniform(-1, 1, size=(40, 3))
    tris = np.array([[i, i + 1, i + 2] for i in range(38)])
    source = vebs.Mesh(p, tris)
    for degrees, expected in ((2, False), (6, True)):
        a = np.radians(degrees)
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        solver = vebs.Solver(source, vebs.Mesh(1.02 * p @ R.T, tris))
        assert abs(solver.alignment[0] - 1.02) < 1e-12
        assert solver.aligned == expected
        solver.align = "always"
        assert solver.aligned
        assert np.abs(solver.working_target - p).max() < 1e-12


def test_pipeline_alignment(demo):
    """generate_blendshapes takes vebs transfer's alignment: the demo target is near the identity, so
    the default solves it as given (the same numbers as align="none"), and align="always" applies the
    estimate; the report says which, beside the estimate."""
    shapes = {"jawOpen": demo["shapes"]["jawOpen"]}
    auto, r_auto = vebs.generate_blendshapes(demo["source_rest"], shapes, demo["target"], thin=0)
    none, r_none = vebs.generate_blendshapes(demo["source_rest"], shapes, demo["target"], thin=0, align="none")
    always, r_always = vebs.generate_blendshapes(demo["source_rest"], shapes, demo["target"], thin=0,
                                                 align="always")
    assert r_auto["parameters"]["align"] == "auto" and not r_auto["alignment"]["applied"]
    assert r_always["alignment"]["applied"] and r_always["parameters"]["align"] == "always"
    assert r_auto["alignment"]["estimate"] == r_always["alignment"]["estimate"]
    s = r_auto["alignment"]["estimate"]["scale"]
    assert s != 1 and abs(s - 1) <= 0.05 and r_auto["alignment"]["estimate"]["rotation_degrees"] <= 5
    np.testing.assert_array_equal(auto["jawOpen"], none["jawOpen"])
    assert np.abs(always["jawOpen"] - auto["jawOpen"]).max() > 0
