#!/usr/bin/env python3
"""Read a DXF file with ezdxf and report what a CAM program would see, as JSON.

Usage: PY=$(bash scripts/pyenv.sh); "$PY" scripts/dxf_check.py FILE.dxf

Output (stdout):
  {"ok": bool, "dxfversion": "AC1015", "insunits": 4, "measurement": 1,
   "layers": [layer names...],
   "layer_table": [{"name":..., "color":..., "linetype":...}, ...],
   "pieces": [{"layer":..., "closed": bool, "n_vertices": n, "has_bulges": bool,
               "area": signed shoelace area, "perimeter": ...}, ...],
   "bend_lines": number of LINE entities on layer BEND,
   "texts": [{"layer":..., "text":...}, ...],
   "entity_counts": {"LWPOLYLINE": n, ...},
   "total_area": sum of the signed areas of the closed polylines on OUTLINE,
   "audit_errors": [...], "audit_fixes": [...]}

"pieces" lists every LWPOLYLINE / 2D POLYLINE in model space, in file order.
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
    total_area = 0.0
    for e in msp:
        t = e.dxftype()
        counts[t] = counts.get(t, 0) + 1
        layer = e.dxf.get("layer", "0")
        if t == "LWPOLYLINE":
            pts = [(float(x), float(y)) for x, y in e.get_points("xy")]
            bulges = any(b != 0 for *_, b in e.get_points("xyb"))
            closed = bool(e.closed)
        elif t == "POLYLINE" and not (e.is_3d_polyline or e.is_poly_face_mesh or e.is_polygon_mesh):
            pts = [(float(v.dxf.location.x), float(v.dxf.location.y)) for v in e.vertices]
            bulges = any(v.dxf.get("bulge", 0) != 0 for v in e.vertices)
            closed = bool(e.is_closed)
        else:
            if t == "LINE" and layer == "BEND":
                bend_lines += 1
            if t in ("TEXT", "MTEXT"):
                raw = e.plain_text() if t == "MTEXT" else e.dxf.text
                texts.append({"layer": layer, "text": decode_unicode_escapes(raw)})
            continue
        area = shoelace(pts) if closed else 0.0
        pieces.append({
            "layer": layer,
            "closed": closed,
            "n_vertices": len(pts),
            "has_bulges": bulges,
            "area": area,
            "perimeter": perimeter(pts, closed),
        })
        if closed and layer == "OUTLINE":
            total_area += area

    report = {
        "ok": len(audit_errors) == 0,
        "dxfversion": doc.dxfversion,
        "insunits": doc.header.get("$INSUNITS", None),
        "measurement": doc.header.get("$MEASUREMENT", None),
        "layers": [l["name"] for l in layers],
        "layer_table": layers,
        "pieces": pieces,
        "bend_lines": bend_lines,
        "texts": texts,
        "entity_counts": counts,
        "total_area": total_area,
        "audit_errors": audit_errors,
        "audit_fixes": audit_fixes,
    }
    print(json.dumps(report, indent=1))
    return 0 if report["ok"] else 3


if __name__ == "__main__":
    sys.exit(main(sys.argv))
