#!/usr/bin/env python3
"""Read a flat pattern from a DXF as a CAM program does and report its profile, as JSON.

Usage: PY=$(bash scripts/pyenv.sh); "$PY" scripts/flat_profile.py FILE.dxf [LAYER ...]

The cut contours are the LINE, ARC, CIRCLE, ELLIPSE, SPLINE and (LW)POLYLINE entities
of model space on the given layers (default: every layer whose name does not start
with BEND, SEAM or LABEL and is not one of a nested layout's annotations, DIMENSIONS,
LEGEND and SHEET; and no TEXT). They are flattened with ezdxf's `path` module
(chord error 1e-6 of the drawing's size) and chained end to end into closed loops
(ends within 1e-6 of the size). A loop inside an odd number of others is a hole.

Output (stdout):
  {"ok": true, "loops": n, "holes": n, "open_chains": n,
   "outer_area": area inside the outer loops, "hole_area": area of the holes,
   "cut_area": outer_area - hole_area,
   "extents": [long, short] sides of the smallest rectangle around the pattern
              (rotating calipers on the convex hull, so any orientation compares),
   "bbox": [width, height] axis-aligned,
   "hole_diameters": sorted diameters of the round holes (CIRCLE or one-arc loops)}
Exit status 0, or 2 with {"ok": false, "error": ...} when the file cannot be read.
"""
import json
import math
import sys

from dxf_check import inside  # point in polygon (same folder)


def shoelace(p):
    return 0.5 * sum(p[i][0] * p[(i + 1) % len(p)][1] - p[(i + 1) % len(p)][0] * p[i][1] for i in range(len(p)))


def hull(points):
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def min_rectangle(h):
    """Sides (long, short) of the smallest-area rectangle around the convex polygon h."""
    best = None
    n = len(h)
    for i in range(n):
        (x0, y0), (x1, y1) = h[i], h[(i + 1) % n]
        l = math.hypot(x1 - x0, y1 - y0)
        if l == 0:
            continue
        ux, uy = (x1 - x0) / l, (y1 - y0) / l
        s = [p[0] * ux + p[1] * uy for p in h]
        t = [-p[0] * uy + p[1] * ux for p in h]
        w, ht = max(s) - min(s), max(t) - min(t)
        if best is None or w * ht < best[0] * best[1]:
            best = (w, ht)
    return sorted(best, reverse=True) if best else [0.0, 0.0]


def main(argv):
    if len(argv) < 2:
        print(json.dumps({"ok": False, "error": "usage: flat_profile.py FILE.dxf [LAYER ...]"}))
        return 2
    import ezdxf
    from ezdxf import path as ezpath

    try:
        doc = ezdxf.readfile(argv[1])
    except Exception as e:
        print(json.dumps({"ok": False, "error": f"{type(e).__name__}: {e}"}))
        return 2
    layers = set(argv[2:])

    def wanted(e):
        name = e.dxf.get("layer", "0").upper()
        if layers:
            return e.dxf.get("layer", "0") in layers
        return not name.startswith(("BEND", "SEAM", "LABEL")) and name not in ("DIMENSIONS", "LEGEND", "SHEET")

    kinds = ("LINE", "ARC", "CIRCLE", "ELLIPSE", "SPLINE", "LWPOLYLINE", "POLYLINE")
    ents = [e for e in doc.modelspace() if e.dxftype() in kinds and wanted(e)]
    paths = [ezpath.make_path(e) for e in ents]
    # size for the tolerances
    xs, ys = [], []
    for p in paths:
        for v in p.control_vertices():
            xs.append(v.x)
            ys.append(v.y)
    if not xs:
        print(json.dumps({"ok": False, "error": "no contour entities"}))
        return 2
    size = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
    chord = 1e-6 * size
    join = 1e-6 * size
    loops, chains, round_holes_d = [], [], {}
    for e, p in zip(ents, paths):
        pts = [(v.x, v.y) for v in p.flattening(chord)]
        if len(pts) < 2:
            continue
        closed = math.dist(pts[0], pts[-1]) <= join
        if e.dxftype() == "CIRCLE":
            loops.append(pts[:-1] if closed else pts)
            round_holes_d[len(loops) - 1] = 2.0 * float(e.dxf.radius)
        elif closed:
            loops.append(pts[:-1])
        else:
            chains.append(pts)
    # chain open pieces end to end
    open_chains = 0
    while chains:
        cur = chains.pop()
        grown = True
        while grown and math.dist(cur[0], cur[-1]) > join:
            grown = False
            for k, c in enumerate(chains):
                if math.dist(cur[-1], c[0]) <= join:
                    cur = cur + c[1:]
                elif math.dist(cur[-1], c[-1]) <= join:
                    cur = cur + c[::-1][1:]
                elif math.dist(cur[0], c[-1]) <= join:
                    cur = c + cur[1:]
                elif math.dist(cur[0], c[0]) <= join:
                    cur = c[::-1] + cur[1:]
                else:
                    continue
                chains.pop(k)
                grown = True
                break
        if math.dist(cur[0], cur[-1]) <= join and len(cur) > 3:
            loops.append(cur[:-1])
        else:
            open_chains += 1
    depth = []
    for i, l in enumerate(loops):
        probe = l[0]
        depth.append(sum(1 for j, m in enumerate(loops) if j != i and inside(probe, m)))
    outer = sum(abs(shoelace(l)) for l, d in zip(loops, depth) if d % 2 == 0)
    holes = sum(abs(shoelace(l)) for l, d in zip(loops, depth) if d % 2 == 1)
    diam = sorted(round(v, 9) for i, v in round_holes_d.items() if depth[i] % 2 == 1)
    allpts = [q for l in loops for q in l]
    ext = min_rectangle(hull(allpts)) if allpts else [0.0, 0.0]
    bx = [q[0] for q in allpts]
    by = [q[1] for q in allpts]
    print(json.dumps({
        "ok": True,
        "loops": len(loops),
        "holes": sum(1 for d in depth if d % 2 == 1),
        "open_chains": open_chains,
        "outer_area": outer,
        "hole_area": holes,
        "cut_area": outer - holes,
        "extents": ext,
        "bbox": [max(bx) - min(bx), max(by) - min(by)] if allpts else [0.0, 0.0],
        "hole_diameters": diam,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
