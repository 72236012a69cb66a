# The reference the client checks (blender_check.py, assimp_compare.py) hold a GLB to, read from the OBJ
# files alone: positions, vt and face corners, and the written vertices by the documented rule
# (docs/gltf.md): the distinct (vertex, vt) pairs of the face corners sorted by vertex then vt, and each
# vertex that no face uses.

def read_obj(path, with_faces=True):
    """(positions, vts, corners): corners as (vertex, vt or None), 0-based, in file order."""
    v, vt, corners = [], [], []
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] == 'v':
            v.append(tuple(float(x) for x in w[1:4]))
        elif w[0] == 'vt' and with_faces:
            vt.append((float(w[1]), float(w[2])))
        elif w[0] == 'f' and with_faces:
            for c in w[1:]:
                p = c.split('/')
                corners.append((int(p[0]) - 1, int(p[1]) - 1 if len(p) > 1 and p[1] else None))
    return v, vt, corners


def written_vertices(vertex_count, corners):
    """The (vertex, vt or None) of each written vertex, in the file's order."""
    used = {c[0] for c in corners}
    keys = set(corners) | {(i, None) for i in range(vertex_count) if i not in used}
    return sorted(keys, key=lambda k: (k[0], -1 if k[1] is None else k[1]))


def largest_difference(coords, split, reference, convert):
    """The largest coordinate difference between coords[i] and convert(reference[vertex of i])."""
    w = 0.0
    for i, (vertex, _) in enumerate(split):
        r = convert(reference[vertex])
        c = coords[i]
        w = max(w, abs(c[0] - r[0]), abs(c[1] - r[1]), abs(c[2] - r[2]))
    return w
