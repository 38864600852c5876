#!/usr/bin/env python3
"""Writes the mesh-class fixtures in fixtures/made/classes/ (plain Python, no packages).

Each file is one member of a class of ordinary third-party meshes that a fit must
handle: polyhedra whose faces have no interior vertex (boxes, prisms), the same under
rotations, scales and glTF node transforms, faceted bands, square-to-round duct
transitions, cylinder strips between planar rings, and closed developables with
sharp edge arcs (oloid, sphericon). The tests in
tests/real_meshes.rs state what each must give. Run from the repository root:
    python3 scripts/make_mesh_classes.py
"""
import base64
import json
import math
import os
import random
import struct

OUT = os.path.join(os.path.dirname(__file__), "..", "fixtures", "made", "classes")


def write_obj(name, verts, faces, comment):
    with open(os.path.join(OUT, name), "w") as fh:
        fh.write("# torse fixture: %s\n" % comment)
        for p in verts:
            fh.write("v %.12g %.12g %.12g\n" % tuple(p))
        for f in faces:
            fh.write("f " + " ".join(str(i + 1) for i in f) + "\n")


def welder(digits):
    """A vertex list and the function giving a point's index in it, points equal to
    `digits` decimals sharing one vertex (a welded mesh)."""
    index = {}
    verts = []

    def vid(p):
        key = tuple(round(c, digits) for c in p)
        if key not in index:
            index[key] = len(verts)
            verts.append(list(p))
        return index[key]

    return verts, vid


def rotation(axis, angle):
    n = math.sqrt(sum(a * a for a in axis))
    x, y, z = (a / n for a in axis)
    c, s = math.cos(angle), math.sin(angle)
    C = 1 - c
    return [
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ]


def apply(m, p, t=(0, 0, 0)):
    return [sum(m[i][k] * p[k] for k in range(3)) + t[i] for i in range(3)]


def box(sx, sy, sz, n=1):
    """Axis-aligned box [0,sx]x[0,sy]x[0,sz]; each face an n x n grid of quads (n=1: two
    triangles per face, no interior vertex). Vertices shared along the edges."""
    verts, vid = welder(9)

    faces = []
    size = (sx, sy, sz)
    for axis in range(3):
        for side in (0, 1):
            u, v = [(a) for a in range(3) if a != axis]
            for i in range(n):
                for j in range(n):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = [0.0, 0.0, 0.0]
                        p[axis] = side * size[axis]
                        p[u] = (i + di) / n * size[u]
                        p[v] = (j + dj) / n * size[v]
                        quad.append(vid(p))
                    # outward winding
                    if (side == 1) != (axis == 1):
                        quad.reverse()
                    faces.append([quad[0], quad[1], quad[2]])
                    faces.append([quad[0], quad[2], quad[3]])
    return verts, faces


def prism(n, r=1.0, h=2.0, cap="fan"):
    """Closed regular n-gon prism: the band one quad (two triangles) per side, caps as a
    fan from a centre vertex (cap='fan') or from the polygon's first vertex ('poly')."""
    verts = []
    for z in (0.0, h):
        for i in range(n):
            a = 2 * math.pi * i / n
            verts.append([r * math.cos(a), r * math.sin(a), z])
    faces = []
    for i in range(n):
        a, b = i, (i + 1) % n
        faces.append([a, b, n + b])
        faces.append([a, n + b, n + a])
    if cap == "fan":
        c0 = len(verts)
        verts.append([0.0, 0.0, 0.0])
        c1 = len(verts)
        verts.append([0.0, 0.0, h])
        for i in range(n):
            a, b = i, (i + 1) % n
            faces.append([c0, b, a])
            faces.append([c1, n + a, n + b])
    else:
        for i in range(1, n - 1):
            faces.append([0, i + 1, i])
            faces.append([n, n + i, n + i + 1])
    return verts, faces


def open_band(n, r=1.0, h=2.0, turn=2 * math.pi):
    """Faceted open cylinder (Blender style): n quads around, one triangle pair each."""
    closed = abs(turn - 2 * math.pi) < 1e-12
    m = n if closed else n + 1
    verts = []
    for z in (0.0, h):
        for i in range(m):
            a = turn * i / n
            verts.append([r * math.cos(a), r * math.sin(a), z])
    faces = []
    for i in range(n):
        a, b = i, (i + 1) % m
        faces.append([a, b, m + b])
        faces.append([a, m + b, m + a])
    return verts, faces


def square_to_round(a=2.0, r=0.7, h=1.5, per_quarter=24, offset=(0.0, 0.0), rings=1):
    """Square-to-round duct transition: square a x a at z = 0 (centred on the origin), a
    circle of radius r at z = h centred at `offset`. Four planar triangles (one per side,
    from the side's ends to the circle point above its middle... the tangent point) and
    four oblique cone fans from each square corner to a quarter of the circle. `rings`
    subdivides each fan triangle along its rulings (1 = the usual fan of slivers).
    One closed loop, open at both ends."""
    cx, cy = offset
    corners = [(a / 2, a / 2), (-a / 2, a / 2), (-a / 2, -a / 2), (a / 2, -a / 2)]
    # circle points: the point of the circle with outward normal along a side's normal is
    # where that side's plane touches the circle; quarter k runs between the tangent
    # points of sides k and k+1 (side k between corner k-1 and corner k)
    side_normals = [(1, 0), (0, 1), (-1, 0), (0, -1)]  # sides: x=+a/2 ... y=-a/2
    verts = []
    faces = []

    def vid(p):
        verts.append(list(p))
        return len(verts) - 1

    corner_id = [vid((x, y, 0.0)) for x, y in corners]
    nq = per_quarter
    circle = []  # 4*nq points, starting at angle 0 (tangent point of side x=+a/2)
    for i in range(4 * nq):
        phi = 2 * math.pi * i / (4 * nq)
        circle.append(vid((cx + r * math.cos(phi), cy + r * math.sin(phi), h)))
    # corner k = (±a/2, ±a/2) lies between tangent points at angles 90k and 90(k+1)...
    # corner 0 (+,+) sits between angle 0 (side x+) and 90 (side y+)
    def ring_point(c, q, s):
        return [c[i] + (q[i] - c[i]) * s for i in range(3)]

    for k in range(4):
        c = corner_id[k]
        cpos = verts[c]
        arc = [circle[(k * nq + j) % (4 * nq)] for j in range(nq + 1)]
        if rings == 1:
            for j in range(nq):
                faces.append([c, arc[j], arc[j + 1]])
        else:
            # subdivide along the rulings: rows of points at s = 1/rings ... 1
            rows = []
            for m in range(1, rings + 1):
                s = m / rings
                if m == rings:
                    rows.append(arc)
                else:
                    rows.append([vid(ring_point(cpos, verts[q], s)) for q in arc])
            for j in range(nq):
                faces.append([c, rows[0][j], rows[0][j + 1]])
            for m in range(rings - 1):
                lo, hi = rows[m], rows[m + 1]
                for j in range(nq):
                    faces.append([lo[j], hi[j], hi[j + 1]])
                    faces.append([lo[j], hi[j + 1], lo[j + 1]])
        # planar triangle of the next side: corner k, corner k+1, tangent point between
        nxt = corner_id[(k + 1) % 4]
        tp = circle[((k + 1) * nq) % (4 * nq)]
        faces.append([c, tp, nxt])
    # the planar triangles' far vertex is the circle's tangent point; orientation: make
    # every triangle wind outward (the fans above wind corner→arc ccw seen from outside)
    return verts, faces


def rect_to_round(a=3.0, b=2.0, r=0.6, h=1.5, per_quarter=24, offset=(0.0, 0.0)):
    """Rectangle-to-round: as square_to_round with an a x b rectangle."""
    cx, cy = offset
    corners = [(a / 2, b / 2), (-a / 2, b / 2), (-a / 2, -b / 2), (a / 2, -b / 2)]
    verts = []
    faces = []

    def vid(p):
        verts.append(list(p))
        return len(verts) - 1

    corner_id = [vid((x, y, 0.0)) for x, y in corners]
    nq = per_quarter
    circle = [vid((cx + r * math.cos(2 * math.pi * i / (4 * nq)), cy + r * math.sin(2 * math.pi * i / (4 * nq)), h)) for i in range(4 * nq)]
    for k in range(4):
        c = corner_id[k]
        for j in range(nq):
            faces.append([c, circle[(k * nq + j) % (4 * nq)], circle[(k * nq + j + 1) % (4 * nq)]])
        faces.append([c, circle[((k + 1) * nq) % (4 * nq)], corner_id[(k + 1) % 4]])
    return verts, faces


def cylinder_between_rings(n_around=64, n_along=8, r=1.0, h=3.0, ring_width=0.8):
    """Open cylinder band (r, height h) with a planar annulus at each end (inner radius r,
    outer r + ring_width), all one mesh. The band's development is a rectangle
    2πr x h with straight edges along the rings."""
    verts = []
    faces = []
    rows = []
    radii_z = [(r + ring_width, 0.0)] + [(r, h * k / n_along) for k in range(n_along + 1)] + [(r + ring_width, h)]
    for rad, z in radii_z:
        row = []
        for i in range(n_around):
            a = 2 * math.pi * i / n_around
            verts.append([rad * math.cos(a), rad * math.sin(a), z])
            row.append(len(verts) - 1)
        rows.append(row)
    for m in range(len(rows) - 1):
        lo, hi = rows[m], rows[m + 1]
        for i in range(n_around):
            j = (i + 1) % n_around
            faces.append([lo[i], lo[j], hi[j]])
            faces.append([lo[i], hi[j], hi[i]])
    return verts, faces


def domed_box(n=16, h=0.3):
    """A 2 x 2 x 1 box whose top is the dome z = 1 + h(1 − x²)(1 − y²) over [−1, 1]²
    (doubly curved: not developable), an n x n grid; the four sides are n x 1 strips
    meeting the dome's rim, the bottom two triangles. Sharp edges everywhere."""
    verts, vid = welder(12)

    faces = []
    g = [-1.0 + 2.0 * i / n for i in range(n + 1)]
    top = [[vid((x, y, 1.0 + h * (1 - x * x) * (1 - y * y))) for y in g] for x in g]
    for i in range(n):
        for j in range(n):
            a, b, c, d = top[i][j], top[i + 1][j], top[i + 1][j + 1], top[i][j + 1]
            faces.append([a, b, c])
            faces.append([a, c, d])
    # sides: the rim (z = 1 on the box's edges, since (1 − x²)(1 − y²) = 0 there) down to z = 0
    rim = [top[i][0] for i in range(n + 1)] + [top[n][j] for j in range(1, n + 1)] + [top[i][n] for i in range(n - 1, -1, -1)] + [top[0][j] for j in range(n - 1, 0, -1)]
    low = [vid((verts[r][0], verts[r][1], 0.0)) for r in rim]
    m = len(rim)
    for k in range(m):
        a, b = rim[k], rim[(k + 1) % m]
        c, d = low[(k + 1) % m], low[k]
        faces.append([a, d, c])
        faces.append([a, c, b])
    # bottom: a fan from the centre
    c0 = vid((0.0, 0.0, 0.0))
    for k in range(m):
        faces.append([c0, low[(k + 1) % m], low[k]])
    return verts, faces


def hull_strip(ps, qs, others):
    """Triangles of the convex hull between two point chains that a band of the hull
    spans (ps on one curve, qs on the other, each in order, ps[0]-qs[0] and
    ps[-1]-qs[-1] hull edges): at each step the next triangle is the candidate whose
    plane has all points (others) on one side, as a hull algorithm finds it.
    Returns (chain, i) per corner."""
    def sub(a, b):
        return [a[k] - b[k] for k in range(3)]

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    def dot(a, b):
        return sum(a[k] * b[k] for k in range(3))

    def spread(a, b, c):
        # how far the points reach to the weaker side of the triangle's plane
        n = cross(sub(b, a), sub(c, a))
        d = [dot(sub(p, a), n) for p in others]
        return min(max(d), -min(d)) / math.sqrt(dot(n, n))

    tris = []
    i = j = 0
    while i < len(ps) - 1 or j < len(qs) - 1:
        if i == len(ps) - 1:
            adv_p = False
        elif j == len(qs) - 1:
            adv_p = True
        else:
            adv_p = spread(ps[i], ps[i + 1], qs[j]) <= spread(ps[i], qs[j + 1], qs[j])
        if adv_p:
            tris.append((("p", i), ("p", i + 1), ("q", j)))
            i += 1
        else:
            tris.append((("p", i), ("q", j + 1), ("q", j)))
            j += 1
    return tris


def oloid(n=96, scale=1.0, turn=None, shift=(0.0, 0.0, 0.0)):
    """The oloid: the convex hull of two unit circles in perpendicular planes, each
    through the other's centre (x^2 + y^2 = 1, z = 0 and (x - 1)^2 + z^2 = 1, y = 0),
    as a hull of n points on each circle's 240 degree edge arc. Every vertex lies on one
    of the two sharp edge arcs; each triangle spans a ruling. The surface is developable
    (Dirnboeck and Stachel 1997); its area is 4 pi, the area of the unit sphere."""
    # C1's edge arc t in [pi/3, 5pi/3], C2's s in [-2pi/3, 2pi/3]; four quarter bands
    # between the y = 0 and the t = pi/3 / 5pi/3 rulings
    def c1(t):
        return (math.cos(t), math.sin(t), 0.0)

    def c2(s):
        return (1.0 + math.cos(s), 0.0, math.sin(s))

    h = n // 2
    ts = [math.pi / 3 + (2 * math.pi / 3) * k / h for k in range(h + 1)]  # pi/3 .. pi
    ss = [(2 * math.pi / 3) * k / h for k in range(h + 1)]  # 0 .. 2pi/3
    verts, vid = welder(9)

    faces = []
    centre = (0.5, 0.0, 0.0)
    everything = [c1(sy * t) for t in ts for sy in (1, -1)] + [c2(sz * s) for s in ss for sz in (1, -1)]
    for sy in (1, -1):
        for sz in (1, -1):
            ps = [c1(sy * t) for t in ts]
            qs = [c2(sz * s) for s in ss]
            for tri in hull_strip(ps, qs, everything):
                pts = [ps[k] if ch == "p" else qs[k] for ch, k in tri]
                ids = [vid(p) for p in pts]
                # outward orientation
                a, b, c = pts
                nrm = [(b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]),
                       (b[2] - a[2]) * (c[0] - a[0]) - (b[0] - a[0]) * (c[2] - a[2]),
                       (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])]
                if sum(nrm[k] * (a[k] - centre[k]) for k in range(3)) < 0:
                    ids = [ids[0], ids[2], ids[1]]
                faces.append(ids)
    m = rotation(turn, 0.9) if turn else None
    out = []
    for p in verts:
        q = [scale * c for c in p]
        if m:
            q = apply(m, q)
        out.append([q[k] + shift[k] for k in range(3)])
    return out, faces


def sphericon(n=48, r=1.0):
    """The sphericon: a double cone of half-angle 45 degrees (apexes (+-r, 0, 0), rim
    x = 0 of radius r) cut along the plane z = 0 through its axis, the lower half turned
    by 90 degrees about z. Four half-cone fans of n triangles; each apex is an end of
    the other half's rim, and the rims are the sharp edges. Developable, area
    2 sqrt(2) pi r^2 (the double cone's)."""
    verts, vid = welder(9)

    faces = []
    # upper half: rim (0, r cos f, r sin f), f in [0, pi], apexes (+-r, 0, 0)
    upper = [vid((0.0, r * math.cos(math.pi * k / n), r * math.sin(math.pi * k / n))) for k in range(n + 1)]
    lower = [vid((r * math.cos(math.pi * k / n), 0.0, -r * math.sin(math.pi * k / n))) for k in range(n + 1)]
    ax_p, ax_m = vid((r, 0.0, 0.0)), vid((-r, 0.0, 0.0))
    ay_p, ay_m = vid((0.0, r, 0.0)), vid((0.0, -r, 0.0))
    for k in range(n):
        a, b = upper[k], upper[k + 1]
        faces.append([ax_p, a, b])
        faces.append([ax_m, b, a])
        a, b = lower[k], lower[k + 1]
        faces.append([ay_p, b, a])
        faces.append([ay_m, a, b])
    # outward: the solid is star-shaped about the origin
    def outward(f):
        p, q, s = (verts[i] for i in f)
        u = [q[k] - p[k] for k in range(3)]
        w = [s[k] - p[k] for k in range(3)]
        n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
        return f if sum(n[k] * (p[k] + q[k] + s[k]) for k in range(3)) > 0 else [f[0], f[2], f[1]]
    return verts, [outward(f) for f in faces]


def write_gltf_box(name, node, parent=None):
    """A 12-triangle box as glTF 2.0 with its buffer in a data: URI and one node with
    the given transform fields (translation / rotation / scale or matrix); with
    `parent`, that node's transform fields above it (a parent's non-uniform scale
    after a child's rotation shears the box)."""
    verts, faces = box(1.0, 2.0, 0.5)
    pos = b"".join(struct.pack("<3f", *p) for p in verts)
    idx = b"".join(struct.pack("<3H", *f) for f in faces)
    pad = (4 - len(idx) % 4) % 4
    buf = pos + idx + b"\0" * pad
    lo = [min(p[i] for p in verts) for i in range(3)]
    hi = [max(p[i] for p in verts) for i in range(3)]
    doc = {
        "asset": {"version": "2.0", "generator": "torse fixtures"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [dict(node, mesh=0)] if parent is None else [dict(parent, children=[1]), dict(node, mesh=0)],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
            {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx)},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(verts), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5123, "count": 3 * len(faces), "type": "SCALAR"},
        ],
    }
    with open(os.path.join(OUT, name), "w") as fh:
        json.dump(doc, fh, indent=1)


def main():
    os.makedirs(OUT, exist_ok=True)
    rnd = random.Random(20261220)
    # boxes: no interior vertex, and 4x4 grids per face; sizes from 1 mm to 1 km, turned
    for n, size, tag in ((1, (1.0, 2.0, 0.5), "unit"), (4, (1.0, 2.0, 0.5), "grid"), (1, (0.004, 0.003, 0.001), "tiny"), (1, (800.0, 1200.0, 300.0), "large")):
        v, f = box(*size, n=n)
        m = rotation((rnd.uniform(-1, 1), rnd.uniform(-1, 1), rnd.uniform(-1, 1)), rnd.uniform(0.3, 2.8))
        t = [rnd.uniform(-5, 5) * size[0] for _ in range(3)]
        v = [apply(m, p, t) for p in v]
        write_obj("box_%s.obj" % tag, v, f, "box %g x %g x %g, %d x %d quads per face, rotated and moved" % (size + (n, n)))
    # glTF node transforms: TRS with rotation and non-uniform scale, and a matrix
    q = (math.sin(0.35) * 0.6, math.sin(0.35) * 0.0, math.sin(0.35) * 0.8, math.cos(0.35))
    write_gltf_box("box_trs.gltf", {"translation": [3.0, -1.0, 2.0], "rotation": list(q), "scale": [2.0, 0.5, 3.0]})
    m = rotation((1.0, 2.0, 0.5), 1.1)
    s = (0.25, 4.0, 1.5)
    # column-major 4x4: M = R * S (scale first, then rotate), then translate
    mat = []
    for col in range(4):
        for row in range(4):
            if col < 3 and row < 3:
                mat.append(m[row][col] * s[col])
            elif col == 3 and row < 3:
                mat.append([1.0, 2.0, -3.0][row])
            else:
                mat.append(1.0 if row == col else 0.0)
    write_gltf_box("box_matrix.gltf", {"matrix": mat})
    # the other order: a child's rotation under a parent's non-uniform scale, S * R
    write_gltf_box("box_sheared.gltf", {"rotation": list(q)}, parent={"scale": [2.0, 0.5, 3.0], "translation": [-1.0, 4.0, 0.5]})
    # prisms: 6 to 64 sides, caps fanned from a centre or from a corner
    for n, cap in ((6, "fan"), (12, "poly"), (32, "fan"), (64, "poly")):
        v, f = prism(n, cap=cap)
        write_obj("prism_%d.obj" % n, v, f, "closed regular %d-gon prism, r 1 (circumradius), h 2, caps %s" % (n, cap))
    # faceted open cylinders (Blender's default cylinder side, 8 to 64 quads)
    for n in (8, 32, 64):
        v, f = open_band(n)
        write_obj("band_%d.obj" % n, v, f, "open faceted cylinder: %d quads around, r 1 (circumradius), h 2" % n)
    # square-to-round and rectangle-to-round transitions
    v, f = square_to_round(per_quarter=24)
    write_obj("s2r_24.obj", v, f, "square-to-round: square 2 x 2 at z 0, circle r 0.7 at z 1.5, 24 fan triangles per quarter")
    v, f = square_to_round(per_quarter=96)
    write_obj("s2r_96.obj", v, f, "square-to-round: square 2 x 2 at z 0, circle r 0.7 at z 1.5, 96 fan triangles per quarter")
    v, f = square_to_round(per_quarter=24, offset=(0.25, -0.15), rings=4)
    write_obj("s2r_offset.obj", v, f, "square-to-round, circle centre off by (0.25, -0.15), fans split in 4 along the rulings")
    v, f = rect_to_round(per_quarter=32, offset=(0.3, 0.1))
    write_obj("r2r_offset.obj", v, f, "rectangle-to-round: 3 x 2 at z 0, circle r 0.6 at z 1.5 centred at (0.3, 0.1), 32 per quarter")
    v, f = domed_box()
    write_obj("domed_box.obj", v, f, "2 x 2 x 1 box whose top is the dome z = 1 + 0.3(1 - x^2)(1 - y^2): five planes and a non-developable top")
    v, f = cylinder_between_rings()
    write_obj("ringed_cylinder.obj", v, f, "open cylinder r 1, h 3 (64 x 8 quads) with a planar ring of width 0.8 at each end")
    # closed developables with sharp edge arcs: every vertex of an oloid's hull lies
    # on one of its two edge arcs, whose crease fades to nothing at their ends; a
    # sphericon's rims end in the other half's apexes
    for n in (24, 96, 384):
        v, f = oloid(n)
        write_obj("oloid_%d.obj" % n, v, f, "oloid of unit circles, hull of %d points on each edge arc (the smooth oloid's area is 4 pi)" % (n + 1))
    v, f = oloid(96, scale=40.0, turn=(0.3, -1.0, 0.6), shift=(120.0, -35.0, 8.0))
    write_obj("oloid_96_turned.obj", v, f, "oloid of circles r 40, 97 points on each edge arc, turned and moved")
    for n in (12, 48):
        v, f = sphericon(n)
        write_obj("sphericon_%d.obj" % n, v, f, "sphericon r 1, %d triangles per half-cone fan" % n)
    # a duct transition at workshop size, turned and moved: 400 x 400 mm to a circle
    # of r 140 mm, 600 mm high, 48 fan triangles a quarter
    v, f = square_to_round(a=400.0, r=140.0, h=600.0, per_quarter=48, offset=(30.0, -20.0))
    m = rotation((0.4, -0.7, 0.2), 1.9)
    v = [apply(m, p, (250.0, 1200.0, -80.0)) for p in v]
    write_obj("s2r_turned.obj", v, f, "square-to-round 400 x 400 mm to r 140 mm, 600 mm high, circle off by (30, -20) mm, 48 per quarter, turned and moved")


if __name__ == "__main__":
    main()
