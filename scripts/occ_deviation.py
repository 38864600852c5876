#!/usr/bin/env python3
"""Measure, with OpenCASCADE, how far a fitted surface.step lies from the input it was
fitted to: an independent check of the deviation torse reports.

Usage: occ_deviation.py INPUT SURFACE.step [--grid N] [--edge-points N] [--max-points N] [--untrimmed]

INPUT is the file given to `torse fit`: an OBJ mesh (its vertices are the input's
points) or a STEP file (points on its faces, a grid of N × N parameters per face kept
inside the face's trims, plus points along every edge of the faces: the CAD boundary).
Both files are read in their own length unit (no conversion), so distances are in the
unit torse reports. Each group of points (a mesh's boundary vertices, its other vertices,
points inside faces, points on edges) is thinned evenly to at most --max-points (default
800): every maximum below is a measured distance, so it bounds the true maximum from
below.

Two directions are measured, each point's distance to the other side's *trimmed*
faces (BRepExtrema_DistShapeShape: inside the trims, or to their edges):

  input_to_surface   every input point to surface.step's faces: what `max_deviation`
                     states (max, rms, the worst point, and separately the maximum over
                     the input's edge points alone, "edges_max": a mesh's boundary
                     vertices, a CAD model's edges; "faces_max" the others)
  surface_to_input   points on surface.step's faces (grid inside the trims and along their
                     edges) to the input: to the mesh's triangles or to the CAD faces

With --untrimmed the input's points are measured to surface.step's faces' surfaces
within their parameter bounds, trims ignored: whether points (a tessellation's
vertices, INPUT then being surface.obj) lie on the surfaces written, wherever the trims
run.

Prints one JSON object: {"ok", "unit", "input_points", "input_to_surface": {"max",
"rms", "at", "edges_max"}, "surface_to_input": {"max", "rms", "at"}, "messages"}.
Exit status: 0 when both files were read and measured ("ok" true), 3 when a measurement
could not be made ("ok" false, "messages" says why), 1 on usage errors.
"""
import json
import math
import os
import sys


def usage():
    print("usage: occ_deviation.py INPUT SURFACE.step [--grid N] [--edge-points N] [--max-points N] [--untrimmed]", file=sys.stderr)
    return 1


def main(argv):
    args, opts = [], {"--grid": 9, "--edge-points": 96, "--max-points": 800}
    untrimmed = False
    i = 1
    while i < len(argv):
        a = argv[i]
        if a == "--untrimmed":
            untrimmed = True
            i += 1
            continue
        if a in opts:
            try:
                opts[a] = int(argv[i + 1])
            except (IndexError, ValueError):
                return usage()
            i += 2
            continue
        args.append(a)
        i += 1
    if len(args) != 2:
        return usage()
    # OpenCASCADE prints on the process's stdout: keep it for the JSON
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        report = measure(args[0], args[1], opts["--grid"], opts["--edge-points"], opts["--max-points"], untrimmed)
    except Exception as e:  # report, do not hide
        report = {"ok": False, "messages": ["exception: " + repr(e)]}
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    print(json.dumps(report, indent=1))
    return 0 if report.get("ok") else 3


UNITS = {"millimetre": 1.0, "metre": 1000.0, "centimetre": 10.0, "decimetre": 100.0,
         "micrometre": 1e-3, "kilometre": 1e6, "inch": 25.4, "foot": 304.8, "feet": 304.8}


def read_step(path, in_unit=None):
    """The shape of a STEP file in the file's own length unit (or in `in_unit`, a
    name of UNITS), and that unit's name."""
    from OCP.STEPControl import STEPControl_Reader
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.OCP.collections import Sequence_TCollection_AsciiString as Seq
    reader = STEPControl_Reader()
    if reader.ReadFile(path) != IFSelect_RetDone:
        raise RuntimeError("OpenCASCADE cannot read " + path)
    lengths, angles, solids = Seq(), Seq(), Seq()
    reader.FileUnits(lengths, angles, solids)
    names = [lengths.Value(i).ToCString().lower() for i in range(1, lengths.Length() + 1)]
    unit = names[0] if names else "millimetre"
    if in_unit is not None:
        unit = in_unit
    reader.SetSystemLengthUnit(UNITS.get(unit, 1.0))
    if reader.TransferRoots() == 0 or reader.NbShapes() == 0:
        raise RuntimeError("no shape transferred from " + path)
    return reader.OneShape(), unit


def faces_of(shape):
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopoDS import TopoDS
    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        out.append(TopoDS.Face(exp.Current()))
        exp.Next()
    return out


def sample_shape(shape, grid, edge_points, budget):
    """Points on the faces (a grid inside each face's trims) and on their edges:
    (face points, edge points), each at most about `budget` (fewer points per edge
    when there are many edges, at least each edge's start and middle)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface, BRepAdaptor_Curve
    from OCP.BRepTools import BRepTools
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.TopAbs import TopAbs_IN, TopAbs_ON, TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.BRep import BRep_Tool
    from OCP.gp import gp_Pnt2d
    from OCP.OCP.collections import IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as ShapeMap
    inner = []
    from OCP.IntTools import IntTools_FClass2d
    for face in faces_of(shape):
        s = BRepAdaptor_Surface(face, True)
        umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
        # one classifier per face (a BRepClass_FaceClassifier per point rebuilt the
        # face's edges each time: 4 minutes on a written face of 300 edges)
        inside = IntTools_FClass2d(face, 1e-9)
        for a in range(grid + 1):
            for b in range(grid + 1):
                u = umin + (umax - umin) * a / grid
                v = vmin + (vmax - vmin) * b / grid
                st = inside.Perform(gp_Pnt2d(u, v))
                if st not in (TopAbs_IN, TopAbs_ON):
                    continue
                p = s.Value(u, v)
                inner.append((p.X(), p.Y(), p.Z()))
    edges = ShapeMap()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, edges)
    on_edges = []
    per_edge = max(2, min(edge_points, budget // max(edges.Extent(), 1)))
    for i in range(1, edges.Extent() + 1):
        e = TopoDS.Edge(edges.FindKey(i))
        if BRep_Tool.Degenerated_s(e):
            continue
        c = BRepAdaptor_Curve(e)
        t0, t1 = c.FirstParameter(), c.LastParameter()
        for k in range(per_edge + 1):
            p = c.Value(t0 + (t1 - t0) * k / per_edge)
            on_edges.append((p.X(), p.Y(), p.Z()))
    return thin(inner, budget), thin(on_edges, budget)


def thin(points, budget):
    """At most `budget` of the points, evenly spread over the list."""
    n = len(points)
    if n <= budget:
        return list(points)
    return [points[(k * n) // budget] for k in range(budget)]


def boundary_vertices(tris):
    """Vertices on edges used by one triangle only: the mesh's open boundary."""
    count = {}
    for t in tris:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            k = (min(a, b), max(a, b))
            count[k] = count.get(k, 0) + 1
    return sorted(set(i for k, c in count.items() if c == 1 for i in k))


def read_obj(path):
    pts, tris = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            w = line.split()
            if not w:
                continue
            if w[0] == "v":
                pts.append(tuple(float(x) for x in w[1:4]))
            elif w[0] == "f":
                idx = []
                for x in w[1:]:
                    k = int(x.split("/")[0])
                    idx.append(k - 1 if k > 0 else len(pts) + k)
                for j in range(1, len(idx) - 1):
                    tris.append((idx[0], idx[j], idx[j + 1]))
    return pts, tris


def distances_to_shape(points, shape, untrimmed=False):
    """Each point's distance to the shape's faces within their trims: the faces in the
    order of their bounding boxes' distance, each measured exactly until no box is
    nearer than the nearest face found. On a face, the point's foot on the untrimmed
    surface (GeomAPI_ProjectPointOnSurf, global) is the nearest point of the face when
    the trim holds it (IntTools_FClass2d); otherwise BRepExtrema_DistShapeShape
    of the point and the face gives the distance to its trims. (BRepExtrema alone is
    not enough: on a degree-(1,3) B-spline face it returned 2.95e-3 for a point
    1.2e-6 from the face, its sampled start missing the interior minimum.) With
    `untrimmed`, the foot on the surface counts wherever the trims run."""
    import numpy as np
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepBndLib import BRepBndLib
    from OCP.IntTools import IntTools_FClass2d
    from OCP.BRepTools import BRepTools
    from OCP.BRep import BRep_Tool
    from OCP.Bnd import Bnd_Box
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.TopAbs import TopAbs_IN, TopAbs_ON
    from OCP.gp import gp_Pnt, gp_Pnt2d
    faces = faces_of(shape)
    if not faces:
        raise RuntimeError("no faces to measure against")
    lo, hi, dss, surfs = [], [], [], []
    for f in faces:
        box = Bnd_Box()
        BRepBndLib.Add_s(f, box, False)
        a, b = box.CornerMin(), box.CornerMax()
        lo.append((a.X(), a.Y(), a.Z()))
        hi.append((b.X(), b.Y(), b.Z()))
        d = BRepExtrema_DistShapeShape()
        d.LoadS2(f)
        dss.append(d)
        surfs.append((BRep_Tool.Surface_s(f), BRepTools.UVBounds_s(f), IntTools_FClass2d(f, 1e-9)))
    lo, hi = np.asarray(lo), np.asarray(hi)

    def to_face(k, p, v):
        surf, (u0, u1, v0, v1), inside = surfs[k]
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*p), surf, u0, u1, v0, v1)
        if proj.NbPoints() > 0:
            u, w = proj.LowerDistanceParameters()
            if untrimmed:
                return proj.LowerDistance()
            st = inside.Perform(gp_Pnt2d(u, w))
            if st in (TopAbs_IN, TopAbs_ON):
                return proj.LowerDistance()
        d = dss[k]
        d.LoadS1(v)
        if not d.Perform() or not d.IsDone():
            raise RuntimeError("BRepExtrema_DistShapeShape failed at %r" % (p,))
        return d.Value()

    out = []
    for p in points:
        q = np.asarray(p)
        gap = np.sqrt((np.maximum(0.0, np.maximum(lo - q, q - hi)) ** 2).sum(1))
        best = math.inf
        v = BRepBuilderAPI_MakeVertex(gp_Pnt(*p)).Vertex()
        for k in np.argsort(gap, kind="stable"):
            if gap[k] >= best:
                break
            best = min(best, to_face(k, p, v))
        out.append(best)
    return out


def distances_to_triangles(points, verts, tris):
    """Each point's distance to the nearest triangle (exact point-triangle distance)."""
    import numpy as np
    V = np.asarray(verts, dtype=float)
    T = np.asarray(tris, dtype=np.int64)
    A, B, C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    out = []
    P = np.asarray(points, dtype=float)
    chunk = max(1, 400000 // max(len(T), 1))
    for k in range(0, len(P), chunk):
        p = P[k:k + chunk, None, :]
        out.extend(np.sqrt(point_triangle_sq(p, A[None], B[None], C[None]).min(1)).tolist())
    return out


def point_triangle_sq(p, A, B, C):
    """Squared distances of points p (shape (m, 1, 3)) to the triangles (A, B, C)
    (shape (1, n, 3)): an (m, n) array (Ericson, Real-Time Collision Detection 5.1.5,
    vectorised)."""
    import numpy as np
    ab, ac, ap = B - A, C - A, p - A
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    bp = p - B
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    cp = p - C
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        den = va + vb + vc
        v = np.where(den != 0, vb / den, 0.0)
        w = np.where(den != 0, vc / den, 0.0)
        q = A + ab * v[..., None] + ac * w[..., None]
        # regions: vertex A, B, C; edges AB, AC, BC
        t_ab = np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0)
        t_ac = np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0)
        t_bc = np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0)
    q = np.where(((vc <= 0) & (d1 >= 0) & (d3 <= 0))[..., None], A + ab * t_ab[..., None], q)
    q = np.where(((vb <= 0) & (d2 >= 0) & (d6 <= 0))[..., None], A + ac * t_ac[..., None], q)
    q = np.where(((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0))[..., None], B + (C - B) * t_bc[..., None], q)
    q = np.where(((d1 <= 0) & (d2 <= 0))[..., None], A, q)
    q = np.where(((d3 >= 0) & (d4 <= d3))[..., None], B, q)
    q = np.where(((d6 >= 0) & (d5 <= d6))[..., None], C, q)
    return ((q - p) ** 2).sum(-1)


def stats(points, dists):
    if not dists:
        return {"max": None, "rms": None, "at": None, "count": 0}
    k = max(range(len(dists)), key=lambda i: dists[i])
    rms = math.sqrt(sum(x * x for x in dists) / len(dists))
    return {"max": dists[k], "rms": rms, "at": list(points[k]), "count": len(dists)}


def measure(input_path, step_path, grid, edge_points, budget, untrimmed=False):
    surface, unit = read_step(step_path)
    report = {"ok": False, "unit": unit, "messages": []}
    lower = input_path.lower()
    on_input_edges = []
    if lower.endswith(".obj"):
        pts, tris = read_obj(input_path)
        if not pts or not tris:
            raise RuntimeError("no vertices or faces in " + input_path)
        edge = boundary_vertices(tris)
        on_edge = set(edge)
        used = sorted(set(i for t in tris for i in t) - on_edge)
        inner = thin([pts[i] for i in used], budget)
        on_input_edges = thin([pts[i] for i in edge], budget)
        back = lambda q: distances_to_triangles(q, pts, tris)
    elif lower.endswith(".step") or lower.endswith(".stp"):
        shape, in_unit = read_step(input_path)
        if in_unit != unit:
            # (torse writes a centimetre model in millimetres): the input is read in
            # surface.step's unit, and the figures are in that unit
            report["messages"].append("input in %s, read in surface.step's %s" % (in_unit, unit))
            shape, _ = read_step(input_path, unit)
        inner, on_input_edges = sample_shape(shape, grid, edge_points, budget)
        back = lambda q: distances_to_shape(q, shape)
    else:
        raise RuntimeError("unsupported input (OBJ or STEP): " + input_path)
    d_inner = distances_to_shape(inner, surface, untrimmed)
    d_edges = distances_to_shape(on_input_edges, surface, untrimmed)
    report["input_points"] = len(inner) + len(on_input_edges)
    fw = stats(inner + on_input_edges, d_inner + d_edges)
    fw["edges_max"] = max(d_edges) if d_edges else None
    fw["faces_max"] = max(d_inner) if d_inner else None
    report["input_to_surface"] = fw
    s_inner, s_edges = sample_shape(surface, grid, edge_points, budget)
    q = s_inner + s_edges
    report["surface_to_input"] = stats(q, back(q))
    report["ok"] = True
    return report


if __name__ == "__main__":
    sys.exit(main(sys.argv))
