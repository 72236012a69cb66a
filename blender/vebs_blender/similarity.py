"""Similarity transforms in NumPy: the weighted Umeyama fit and the checks on object matrices.

The add-on solves in the template's frame. With `align="TRANSFORMS"` (the default) the target's data
is taken as it is placed when the two objects' world matrices differ by a similarity (a uniform scale,
a rotation and a translation: removing that similarity puts the target's mesh into the template's
frame unchanged), and any other difference is refused. With `align="VERTICES"` the similarity is
estimated from the meshes themselves: the weighted least-squares fit of the target's world points onto
the template's (Umeyama 1991), from every vertex when both share a topology, else from the marker
pairs. When both world matrices are similarities that fit equals the fit of the local points (a
similarity applied to both point sets only rescales the fit's error), so it is computed on the local
points: the solve then sees the same numbers however the objects are turned, scaled or moved, which
matters because virtual-edge detection is a threshold decision (a 1e-13 change of the input can add
or drop an edge). These move to the library's own alignment call when it lands.
"""
import numpy as np


class AlignmentError(ValueError):
    """A transform that the add-on refuses (a mirror, a shear, a degenerate fit), in words for the UI."""


def umeyama(points, onto, weights=None):
    """The similarity x -> s R x + t minimising sum_i w_i |s R p_i + t - q_i|^2 (closed form, Umeyama
    1991: the SVD of the weighted cross-covariance), as a 4x4 float64 matrix. `points`, `onto`: (k, 3)
    corresponding points; `weights`: k non-negative numbers (None: all 1). A fit that needs a mirror
    (det < 0) raises AlignmentError, as does a degenerate point set."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(onto, dtype=np.float64).reshape(-1, 3)
    if p.shape != q.shape or p.shape[0] < 3:
        raise AlignmentError("alignment needs at least 3 corresponding points (have %d and %d)" % (len(p), len(q)))
    w = np.ones(len(p)) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if w.shape[0] != len(p) or np.any(w < 0) or w.sum() <= 0:
        raise AlignmentError("alignment weights must be %d non-negative numbers, not all 0" % len(p))
    w = w / w.sum()
    mp, mq = w @ p, w @ q
    x, y = p - mp, q - mq
    cov = (y * w[:, None]).T @ x            # sum_i w_i (q_i - mq)(p_i - mp)^T
    u, sv, vt = np.linalg.svd(cov)
    variance = float(w @ (x * x).sum(axis=1))
    if variance <= 0 or sv[1] <= 1e-12 * sv[0]:
        raise AlignmentError("the alignment points are all on one line or one point: give points that span the face")
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        raise AlignmentError("the best alignment of the target onto the template is a mirror image: "
                             "one of them is mirrored (a negative scale or mirrored markers); fix that first")
    r = u @ vt
    s = sv.sum() / variance
    m = np.eye(4)
    m[:3, :3] = s * r
    m[:3, 3] = mq - s * r @ mp
    return m


def similarity_parts(matrix, tolerance=1e-5):
    """(scale, rotation, translation) when the 4x4 `matrix` is a similarity with det > 0 (singular
    values equal to `tolerance`, relative), else AlignmentError saying what it is instead."""
    m = np.asarray(matrix, dtype=np.float64)
    if np.abs(m[3] - (0, 0, 0, 1)).max() > 1e-9:
        raise AlignmentError("the transform is projective, not a similarity")
    a = m[:3, :3]
    u, sv, vt = np.linalg.svd(a)
    if sv[2] <= 0 or sv[2] < sv[0] * 1e-12:
        raise AlignmentError("the transform is singular (a scale of 0 on some axis)")
    if np.linalg.det(a) < 0:
        raise AlignmentError("the target is mirrored relative to the template (a negative scale): "
                             "a mirror would turn every triangle inside out; apply or remove it first")
    if sv[0] - sv[2] > tolerance * sv[0]:
        raise AlignmentError("the target's transform differs from the template's by a non-uniform scale or a shear "
                             "(relative scales %s): apply the scale (Object > Apply > Scale) or use Align: vertices"
                             % ", ".join("%.6g" % v for v in sv / sv[0]))
    return float(sv.mean()), u @ vt, m[:3, 3].copy()


def is_similarity(matrix, tolerance=1e-5):
    """Whether the 4x4 `matrix` is a similarity with det > 0 (to `tolerance`)."""
    try:
        similarity_parts(matrix, tolerance)
    except AlignmentError:
        return False
    return True


def apply(matrix, points):
    """(n, 3) float64 points mapped by a 4x4 matrix."""
    m = np.asarray(matrix, dtype=np.float64)
    return np.asarray(points, dtype=np.float64) @ m[:3, :3].T + m[:3, 3]
