#!/usr/bin/env python3
"""Read a DXF file with ezdxf and report what a CAM program would see, as JSON.

Usage: PY=$(bash scripts/pyenv.sh); "$PY" scripts/dxf_check.py FILE.dxf

Output (stdout):
  {"ok": bool, "dxfversion": "AC1015", "insunits": 4, "measurement": 1,
   "layers": [layer names...],
   "layer_table": [{"name":..., "color":..., "linetype":...}, ...],
   "pieces": [{"layer":..., "closed": bool, "n_vertices": n, "has_bulges": bool,
               "n_bulges": n, "area": signed area, "perimeter": ...,
               "bbox": [xmin, ymin, xmax, ymax] of the vertices}, ...],
   "circles": [{"layer":..., "center": [x, y], "radius": r, "hole": bool,
                "area": signed area, "perimeter": 2 pi r}, ...],
   "n_circles": number of CIRCLE entities on OUTLINE,
   "n_bulges": number of bulged vertices of the polylines on OUTLINE (arcs),
   "bend_lines": number of LINE entities on layer BEND,
   "marking_lines": {layer: number of LINE entities} on BEND_UP, BEND_DOWN, BEND_ZONE, SEAM,
   "texts": [{"layer":..., "text":...}, ...],
   "entity_counts": {"LWPOLYLINE": n, ...},
   "total_area": sum of the signed areas of the closed loops on OUTLINE,
   "total_perimeter": sum of the lengths of the closed loops on OUTLINE,
   "audit_errors": [...], "audit_fixes": [...]}

"pieces" lists every LWPOLYLINE / 2D POLYLINE in model space, in file order. A
polyline's area is its shoelace area plus, for each bulged vertex (bulge b = tan(θ/4),
θ the arc's signed sweep), the circular segment r²(θ − sin θ)/2 between chord and arc;
its perimeter counts the arcs' lengths r|θ|. A CIRCLE has no orientation: its area is
+πr² when it lies inside an even number of the other closed loops on OUTLINE (an
outline) and −πr² inside an odd number (a hole), so that "total_area" is the area cut
out, like the polylines' signed areas (outlines counter-clockwise, holes clockwise).
"ok" is true when the file was read and the audit found no errors.
Exit status: 0 when "ok" is true, 3 when the file was read but the audit found errors,
2 when it could not be read at all (the JSON then carries "ok": false and "error").
"""
import json
import math
import re
import sys


def decode_unicode_escapes(s):
    """DXF up to R2004 stores non-ASCII characters as \\U+XXXX."""
    return re.sub(r"\\U\+([0-9A-Fa-f]{4})", lambda m: chr(int(m.group(1), 16)), s)


def shoelace(pts):
    n = len(pts)
    s = 0.0
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        s += x0 * y1 - x1 * y0
    return 0.5 * s


def perimeter(pts, closed):
    n = len(pts)
    m = n if closed else n - 1
    return sum(math.dist(pts[i], pts[(i + 1) % n]) for i in range(max(m, 0)))


def bulge_arc(p, q, b):
    """Radius, signed sweep and centre of the arc from p to q with bulge b."""
    theta = 4.0 * math.atan(b)
    chord = math.dist(p, q)
    r = chord / (2.0 * math.sin(0.5 * abs(theta)))
    # the centre lies on the chord's normal through its middle, r cos(θ/2) to the left
    # of p→q for a counter-clockwise arc (θ > 0), to the right for a clockwise one
    mx, my = 0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])
    nx, ny = -(q[1] - p[1]) / chord, (q[0] - p[0]) / chord
    d = r * math.cos(0.5 * theta) * (1.0 if theta > 0 else -1.0)
    return r, theta, (mx + d * nx, my + d * ny)


def bulged_area(pts, bulges, closed):
    """Signed area of a closed polyline with bulges: shoelace plus circular segments."""
    if not closed:
        return 0.0
    a = shoelace(pts)
    n = len(pts)
    for i in range(n):
        if bulges[i] != 0:
            r, th, _ = bulge_arc(pts[i], pts[(i + 1) % n], bulges[i])
            a += 0.5 * r * r * (th - math.sin(th))
    return a


def bulged_perimeter(pts, bulges, closed):
    n = len(pts)
    m = n if closed else n - 1
    total = 0.0
    for i in range(max(m, 0)):
        p, q = pts[i], pts[(i + 1) % n]
        if bulges[i] != 0:
            r, th, _ = bulge_arc(p, q, bulges[i])
            total += r * abs(th)
        else:
            total += math.dist(p, q)
    return total


def flattened(pts, bulges):
    """A closed bulged polyline as a polygon (arcs at 256 points a turn), for
    point-in-loop tests."""
    out = []
    n = len(pts)
    for i in range(n):
        p, q = pts[i], pts[(i + 1) % n]
        out.append(p)
        if bulges[i] != 0:
            r, th, c = bulge_arc(p, q, bulges[i])
            k = max(2, int(math.ceil(abs(th) / (2 * math.pi) * 256)))
            a0 = math.atan2(p[1] - c[1], p[0] - c[0])
            for j in range(1, k):
                t = a0 + th * j / k
                out.append((c[0] + r * math.cos(t), c[1] + r * math.sin(t)))
    return out


def inside(pt, poly):
    x, y = pt
    c = False
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            c = not c
    return c


def main(argv):
    if len(argv) != 2:
        print(json.dumps({"ok": False, "error": "usage: dxf_check.py FILE.dxf"}))
        return 2
    path = argv[1]
    try:
        import ezdxf
    except Exception as e:  # pragma: no cover
        print(json.dumps({"ok": False, "error": f"ezdxf not available: {e}"}))
        return 2
    try:
        doc = ezdxf.readfile(path)
    except Exception as e:  # IOError, ezdxf.DXFStructureError, ...
        print(json.dumps({"ok": False, "error": f"{type(e).__name__}: {e}"}))
        return 2

    auditor = doc.audit()
    audit_errors = [f"{err.code}: {err.message}" for err in auditor.errors]
    audit_fixes = [f"{fix.code}: {fix.message}" for fix in auditor.fixes]

    layers = []
    for layer in doc.layers:
        layers.append({
            "name": layer.dxf.name,
            "color": layer.dxf.get("color", None),
            "linetype": layer.dxf.get("linetype", None),
        })

    msp = doc.modelspace()
    pieces = []
    counts = {}
    texts = []
    bend_lines = 0
    marking_lines = {}
    total_area = 0.0
    total_perimeter = 0.0
    n_bulges = 0
    circles = []
    loops = []
    for e in msp:
        t = e.dxftype()
        counts[t] = counts.get(t, 0) + 1
        layer = e.dxf.get("layer", "0")
        if t == "LWPOLYLINE":
            pts = [(float(x), float(y)) for x, y in e.get_points("xy")]
            bulge = [float(b) for *_, b in e.get_points("xyb")]
            closed = bool(e.closed)
        elif t == "POLYLINE" and not (e.is_3d_polyline or e.is_poly_face_mesh or e.is_polygon_mesh):
            pts = [(float(v.dxf.location.x), float(v.dxf.location.y)) for v in e.vertices]
            bulge = [float(v.dxf.get("bulge", 0)) for v in e.vertices]
            closed = bool(e.is_closed)
        elif t == "CIRCLE":
            c = e.dxf.center
            circles.append({"layer": layer, "center": [float(c.x), float(c.y)], "radius": float(e.dxf.radius)})
            continue
        else:
            if t == "LINE" and layer == "BEND":
                bend_lines += 1
            if t == "LINE" and layer in ("BEND_UP", "BEND_DOWN", "BEND_ZONE", "SEAM"):
                marking_lines[layer] = marking_lines.get(layer, 0) + 1
            if t in ("TEXT", "MTEXT"):
                raw = e.plain_text() if t == "MTEXT" else e.dxf.text
                texts.append({"layer": layer, "text": decode_unicode_escapes(raw)})
            continue
        area = bulged_area(pts, bulge, closed)
        n_b = sum(1 for b in bulge if b != 0)
        pieces.append({
            "layer": layer,
            "closed": closed,
            "n_vertices": len(pts),
            "has_bulges": n_b > 0,
            "n_bulges": n_b,
            "area": area,
            "perimeter": bulged_perimeter(pts, bulge, closed),
            "bbox": [min(p[0] for p in pts), min(p[1] for p in pts), max(p[0] for p in pts), max(p[1] for p in pts)] if pts else None,
        })
        if closed and layer == "OUTLINE":
            total_area += area
            total_perimeter += pieces[-1]["perimeter"]
            n_bulges += n_b
            loops.append(flattened(pts, bulge))

    # a circle is a hole inside an odd number of the other loops on OUTLINE
    outline_circles = [c for c in circles if c["layer"] == "OUTLINE"]
    for c in circles:
        r = c["radius"]
        depth = sum(1 for lp in loops if inside(tuple(c["center"]), lp))
        depth += sum(1 for o in outline_circles if o is not c and o["radius"] > r
                     and math.dist(o["center"], c["center"]) < o["radius"])
        c["hole"] = depth % 2 == 1
        c["area"] = (-1.0 if c["hole"] else 1.0) * math.pi * r * r
        c["perimeter"] = 2.0 * math.pi * r
        if c["layer"] == "OUTLINE":
            total_area += c["area"]
            total_perimeter += c["perimeter"]

    report = {
        "ok": len(audit_errors) == 0,
        "dxfversion": doc.dxfversion,
        "insunits": doc.header.get("$INSUNITS", None),
        "measurement": doc.header.get("$MEASUREMENT", None),
        "layers": [l["name"] for l in layers],
        "layer_table": layers,
        "pieces": pieces,
        "circles": circles,
        "n_circles": sum(1 for c in circles if c["layer"] == "OUTLINE"),
        "n_bulges": n_bulges,
        "bend_lines": bend_lines,
        "marking_lines": marking_lines,
        "texts": texts,
        "entity_counts": counts,
        "total_area": total_area,
        "total_perimeter": total_perimeter,
        "audit_errors": audit_errors,
        "audit_fixes": audit_fixes,
    }
    print(json.dumps(report, indent=1))
    return 0 if report["ok"] else 3


if __name__ == "__main__":
    sys.exit(main(sys.argv))
