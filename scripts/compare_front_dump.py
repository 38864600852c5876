#!/usr/bin/env python3
"""Compares two dumps of examples/front_stages.rs (standard library only).

Meshes, slots, triangle corners, singular flags and the whole segmentation (each
segment's vertices, slots, areas, triangles, frame, boundary loops, neighbours and
figures, the summary, and the serialised JSON byte for byte) must agree exactly; per-slot floating-point estimates to within --tol (absolute).
Exits non-zero on any difference.

    python3 scripts/compare_front_dump.py DUMP_A DUMP_B [--tol 1e-12]
"""
import json
import os
import struct
import sys

EXACT = ["read_positions", "read_triangles", "read_parts", "read_part_names",
         "weld_positions", "weld_triangles", "weld_parts", "weld_part_names",
         "slot_vertex", "corner_slots", "singular"]
CLOSE = ["normals", "curvatures", "rulings", "ruling_signal", "normal_sigma", "radius"]


def f64s(path):
    data = open(path, "rb").read()
    return struct.unpack("<%dd" % (len(data) // 8), data)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    tol = 1e-12
    if "--tol" in sys.argv:
        tol = float(sys.argv[sys.argv.index("--tol") + 1])
        args = [a for a in args if a != str(sys.argv[sys.argv.index("--tol") + 1])]
    a, b = args[:2]
    bad = 0
    for name in EXACT:
        same = open(os.path.join(a, name), "rb").read() == open(os.path.join(b, name), "rb").read()
        print("%-18s %s" % (name, "identical" if same else "DIFFERENT"))
        bad += not same
    for name in CLOSE:
        x, y = f64s(os.path.join(a, name)), f64s(os.path.join(b, name))
        if len(x) != len(y):
            print("%-18s DIFFERENT length %d vs %d" % (name, len(x), len(y)))
            bad += 1
            continue
        worst = 0.0
        for p, q in zip(x, y):
            if p != p and q != q:
                continue
            if (p != p) != (q != q):
                worst = float("inf")
                break
            if p != q:
                worst = max(worst, abs(p - q))
        print("%-18s max |diff| %.3g" % (name, worst))
        bad += not (worst <= tol)
    sa = json.load(open(os.path.join(a, "segmentation.json")))
    sb = json.load(open(os.path.join(b, "segmentation.json")))
    kinds = lambda s: [("planar" if "Planar" in json.dumps(g["kind"]) else "curved") for g in s["segments"]]
    same = sa["segment_of_triangle"] == sb["segment_of_triangle"] and kinds(sa) == kinds(sb)
    print("segmentation       %s (%d segments)" % ("identical" if same else "DIFFERENT", len(sa["segments"])))
    bad += not same
    # everything else segment() returns, field by field and exactly: each segment's
    # vertices, slots, areas, triangles, frame, kind, boundary loops, t range,
    # neighbours (chains) and figures, and the summary
    fields = sorted(set().union(*[g.keys() for g in sa["segments"] + sb["segments"]])) if sa["segments"] or sb["segments"] else []
    for f in fields:
        diff = [i for i, (g, h) in enumerate(zip(sa["segments"], sb["segments"])) if g.get(f) != h.get(f)]
        ok = len(sa["segments"]) == len(sb["segments"]) and not diff
        print("segments.%-18s %s" % (f, "identical" if ok else "DIFFERENT (segments %s)" % diff[:8]))
        bad += not ok
    ok = sa["summary"] == sb["summary"]
    print("summary            %s" % ("identical" if ok else "DIFFERENT"))
    bad += not ok
    # and the whole serialised result, byte for byte
    ja = open(os.path.join(a, "segmentation.json"), "rb").read()
    jb = open(os.path.join(b, "segmentation.json"), "rb").read()
    print("segmentation.json  %s" % ("identical bytes" if ja == jb else "DIFFERENT bytes"))
    bad += ja != jb
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
