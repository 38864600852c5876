#!/usr/bin/env python3
"""Read a STEP file with OpenCASCADE (the kernel behind FreeCAD) and report what it saw.

Usage: occ_check.py FILE.step [--grid N]

Prints one JSON object to stdout:

  ok                 true when the file was read and transferred, no reader or transfer
                     step reported a fail, and BRepCheck_Analyzer finds the shape valid
  reader_status      IFSelect return status of ReadFile, as text
  messages           every fail and warning of the load and transfer steps
                     ({"stage", "severity", "entity", "text"}), plus whatever OpenCASCADE
                     printed on the console while reading ("stage": "console")
  unit               the file's length unit: "mm", "m", "in" or the name OpenCASCADE gave;
                     all lengths, poles and areas below are in this unit (the transfer is
                     run with the file's unit as system unit, so nothing is converted)
  unit_names         length unit names found in the file (STEPControl_Reader.FileUnits)
  unit_in_mm         millimetres per file unit
  area_unit          e.g. "m^2"
  brep_valid         BRepCheck_Analyzer(shape).IsValid()
  shells, edges      number of shells and of distinct edges
  edge_types         distinct edges by curve type (GeomAbs name without prefix, e.g.
                     {"Line": 12, "Circle": 4, "BSplineCurve": 8}, BRepAdaptor_Curve)
  circle_edges       number of distinct edges on a circle (GeomAbs_Circle)
  free_edges         edges bounding one face only (seams and the degenerate edge at a
                     cone's apex not counted): the open boundary
  faces              per face: type (GeomAbs name without prefix, e.g. "BSplineSurface",
                     "Plane"), name-less geometry data, area (adaptive Gauss integration,
                     BRepGProp.SurfaceProperties_s), and gaussian_curvature_max_abs over a
                     grid of points inside the face (BRepLProp_SLProps; points where the
                     curvature is not defined are counted, not used). For B-spline faces:
                     u_degree, v_degree, nb_u_poles, nb_v_poles, poles (u index outer),
                     u_knots, v_knots, u_mults, v_mults, rational.
  total_area         sum of the face areas

Exit status: 0 when "ok" is true; 3 when the file was read and transferred but a check
failed ("ok" false: a reader or transfer fail, or an invalid shape); 2 when it could not
be read or nothing was transferred (the JSON then says why); 1 on usage errors.
"""
import json
import os
import re
import sys
import tempfile


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    grid = 9
    if "--grid" in argv:
        i = argv.index("--grid")
        try:
            grid = int(argv[i + 1])
            args = [a for a in args if a != argv[i + 1]]
        except (IndexError, ValueError):
            print("usage: occ_check.py FILE.step [--grid N]", file=sys.stderr)
            return 1
    if len(args) != 1:
        print("usage: occ_check.py FILE.step [--grid N]", file=sys.stderr)
        return 1
    path = args[0]

    # OpenCASCADE writes its own messages to the process's stdout; keep stdout for the
    # JSON and collect those messages in a temporary file instead.
    sys.stdout.flush()
    saved = os.dup(1)
    capture = tempfile.TemporaryFile(mode="w+b")
    os.dup2(capture.fileno(), 1)
    try:
        report = check(path, grid)
    except Exception as e:  # report, do not hide
        report = {"ok": False, "reader_status": "exception", "messages": [
            {"stage": "script", "severity": "fail", "entity": None, "text": repr(e)}], "faces": []}
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
    capture.seek(0)
    console = capture.read().decode("utf-8", "replace")
    for line in console.splitlines():
        text = ANSI.sub("", line).strip()
        if text:
            upper = text.upper()
            severity = "fail" if ("ERR" in upper or "FAIL" in upper) else (
                "warning" if "WARN" in upper else "info")
            report.setdefault("messages", []).append(
                {"stage": "console", "severity": severity, "entity": None, "text": text})
    if any(m["severity"] == "fail" for m in report.get("messages", [])):
        report["ok"] = False
    print(json.dumps(report, indent=1))
    if not report.get("readable"):
        return 2
    return 0 if report.get("ok") else 3


ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def check_messages(model, it, stage):
    """Fails and warnings of an Interface_CheckIterator."""
    out = []
    it.Start()
    while it.More():
        ch = it.Value()
        entity = None
        try:
            num = it.Number()
            if num > 0 and model is not None:
                entity = model.StringLabel(model.Value(num)).ToCString()
        except Exception:
            entity = None
        for i in range(1, ch.NbFails() + 1):
            out.append({"stage": stage, "severity": "fail", "entity": entity, "text": ch.CFail(i)})
        for i in range(1, ch.NbWarnings() + 1):
            out.append({"stage": stage, "severity": "warning", "entity": entity, "text": ch.CWarning(i)})
        it.Next()
    return out


# length unit names as STEPControl_Reader.FileUnits gives them (SI prefix + "metre", or the
# name of a CONVERSION_BASED_UNIT) -> (short name, millimetres per unit)
UNITS = {"millimetre": ("mm", 1.0), "metre": ("m", 1000.0), "centimetre": ("cm", 10.0),
         "decimetre": ("dm", 100.0), "micrometre": ("um", 1e-3), "kilometre": ("km", 1e6),
         "inch": ("in", 25.4), "foot": ("ft", 304.8), "feet": ("ft", 304.8)}


def check(path, grid):
    from OCP.STEPControl import STEPControl_Reader
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.OCP.collections import Sequence_TCollection_AsciiString as Seq
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED, TopAbs_IN, TopAbs_ON
    from OCP.TopoDS import TopoDS
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_SurfaceType
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.BRepTools import BRepTools
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.gp import gp_Pnt2d
    from OCP.TopExp import TopExp
    from OCP.TopAbs import TopAbs_SHELL, TopAbs_EDGE
    from OCP.OCP.collections import (
        IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as TopTools_IndexedMapOfShape,
        IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher as
        TopTools_IndexedDataMapOfShapeListOfShape)
    from OCP.BRep import BRep_Tool

    report = {"ok": False, "readable": False, "file": path, "messages": [], "faces": []}
    if not os.path.isfile(path):
        report["reader_status"] = "missing file"
        report["messages"].append({"stage": "load", "severity": "fail", "entity": None,
                                   "text": "no such file: " + path})
        return report
    reader = STEPControl_Reader()
    status = reader.ReadFile(path)
    report["reader_status"] = str(status).split(".")[-1]
    model = reader.StepModel()
    ws = reader.WS()
    try:
        report["messages"] += check_messages(model, ws.ModelCheckList(False), "load")
    except Exception as e:
        report["messages"].append({"stage": "load", "severity": "fail", "entity": None,
                                   "text": "could not read the check list: " + repr(e)})
    if status != IFSelect_RetDone:
        return report

    lengths, angles, solids = Seq(), Seq(), Seq()
    reader.FileUnits(lengths, angles, solids)
    names = [lengths.Value(i).ToCString() for i in range(1, lengths.Length() + 1)]
    report["unit_names"] = names
    first = names[0].lower() if names else ""
    if len(set(n.lower() for n in names)) > 1:
        report["messages"].append({"stage": "script", "severity": "warning", "entity": None,
                                   "text": "several length units in the file: %s; reporting in %s"
                                   % (names, names[0])})
    if first in UNITS:
        report["unit"], unit_mm = UNITS[first]
        # transfer in the file's own unit: no scaling of poles, lengths or areas
        reader.SetSystemLengthUnit(unit_mm)
    else:
        # unknown unit name: OpenCASCADE converts to millimetre, so report in millimetre
        report["messages"].append({"stage": "script", "severity": "warning", "entity": None,
                                   "text": "unknown length unit %r; values are in mm" % first})
        report["unit"], unit_mm = "mm", 1.0
    report["unit_in_mm"] = unit_mm
    report["area_unit"] = report["unit"] + "^2"

    nroots = reader.TransferRoots()
    try:
        tp = ws.TransferReader().TransientProcess()
        report["messages"] += check_messages(model, tp.CheckList(False), "transfer")
    except Exception as e:
        report["messages"].append({"stage": "transfer", "severity": "fail", "entity": None,
                                   "text": "could not read the transfer check list: " + repr(e)})
    report["roots_transferred"] = nroots
    if nroots == 0 or reader.NbShapes() == 0:
        report["messages"].append({"stage": "transfer", "severity": "fail", "entity": None,
                                   "text": "no shape transferred"})
        return report
    report["readable"] = True
    shape = reader.OneShape()
    report["brep_valid"] = bool(BRepCheck_Analyzer(shape).IsValid())
    shells = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_SHELL, shells)
    edge_faces = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, edge_faces)
    report["shells"] = shells.Extent()
    report["edges"] = edge_faces.Extent()
    # an edge used by one face only (a seam edge is used twice by the same face; the
    # zero-length edge OpenCASCADE puts at a cone's apex bounds nothing)
    free = 0
    for i in range(1, edge_faces.Extent() + 1):
        edge = TopoDS.Edge(edge_faces.FindKey(i))
        owners = edge_faces.FindFromIndex(i)
        if BRep_Tool.Degenerated_s(edge):
            continue
        if owners.Size() == 1 and not BRep_Tool.IsClosed_s(edge, TopoDS.Face(owners.First())):
            free += 1
    report["free_edges"] = free
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_CurveType
    edge_types = {}
    for i in range(1, edge_faces.Extent() + 1):
        edge = TopoDS.Edge(edge_faces.FindKey(i))
        if BRep_Tool.Degenerated_s(edge):
            continue
        ct = BRepAdaptor_Curve(edge).GetType()
        cname = (ct.name if hasattr(ct, "name") else str(ct)).split(".")[-1].replace("GeomAbs_", "")
        edge_types[cname] = edge_types.get(cname, 0) + 1
    report["edge_types"] = edge_types
    report["circle_edges"] = edge_types.get("Circle", 0)

    total = 0.0
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face(exp.Current())
        exp.Next()
        adaptor = BRepAdaptor_Surface(face, True)
        st = adaptor.GetType()
        tname = st.name if hasattr(st, "name") else str(st)
        tname = tname.split(".")[-1].replace("GeomAbs_", "")
        info = {"type": tname, "reversed": face.Orientation() == TopAbs_REVERSED}
        if st == GeomAbs_SurfaceType.GeomAbs_BSplineSurface:
            bs = adaptor.BSpline()
            nu, nv = bs.NbUPoles(), bs.NbVPoles()
            info["u_degree"] = bs.UDegree()
            info["v_degree"] = bs.VDegree()
            info["nb_u_poles"] = nu
            info["nb_v_poles"] = nv
            info["rational"] = bool(bs.IsURational() or bs.IsVRational())
            poles = []
            for i in range(1, nu + 1):
                for j in range(1, nv + 1):
                    p = bs.Pole(i, j)
                    poles.append([p.X(), p.Y(), p.Z()])
            info["poles"] = poles
            info["u_knots"] = [bs.UKnot(i) for i in range(1, bs.NbUKnots() + 1)]
            info["u_mults"] = [bs.UMultiplicity(i) for i in range(1, bs.NbUKnots() + 1)]
            info["v_knots"] = [bs.VKnot(i) for i in range(1, bs.NbVKnots() + 1)]
            info["v_mults"] = [bs.VMultiplicity(i) for i in range(1, bs.NbVKnots() + 1)]
        elif st == GeomAbs_SurfaceType.GeomAbs_Plane:
            pl = adaptor.Plane()
            loc, ax = pl.Location(), pl.Axis().Direction()
            info["origin"] = [loc.X(), loc.Y(), loc.Z()]
            info["normal"] = [ax.X(), ax.Y(), ax.Z()]

        props = GProp_GProps()
        err = BRepGProp.SurfaceProperties_s(face, props, 1e-13)
        area = props.Mass()
        info["area"] = area
        info["area_rel_error_estimate"] = err
        total += area

        umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
        info["uv_bounds"] = [umin, umax, vmin, vmax]
        kmax = 0.0
        samples = undefined = 0
        # the surface normal at each grid point inside the face: a fold shows as
        # neighbours whose normals point apart (planes have one normal)
        normals = {}
        for a in range(grid):
            for b in range(grid):
                u = umin + (umax - umin) * (a + 0.5) / grid
                v = vmin + (vmax - vmin) * (b + 0.5) / grid
                state = BRepClass_FaceClassifier(face, gp_Pnt2d(u, v), 1e-9).State()
                if state not in (TopAbs_IN, TopAbs_ON):
                    continue
                slp = BRepLProp_SLProps(adaptor, u, v, 2, 1e-12)
                if slp.IsNormalDefined():
                    nd = slp.Normal()
                    normals[(a, b)] = ((u, v), (nd.X(), nd.Y(), nd.Z()))
                if not slp.IsCurvatureDefined():
                    undefined += 1
                    continue
                samples += 1
                kmax = max(kmax, abs(slp.GaussianCurvature()))
        def normal_at(uv):
            slp = BRepLProp_SLProps(adaptor, uv[0], uv[1], 1, 1e-12)
            if not slp.IsNormalDefined():
                return None
            nd = slp.Normal()
            return (nd.X(), nd.Y(), nd.Z())

        def reverses(pa, na, pb, nb, depth):
            # neighbours whose normals point apart: a fold, unless the normal turns
            # smoothly between them (a tight bend the grid steps over), which halving
            # the step shows
            if na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2] > 0.0:
                return False
            if depth == 0:
                return True
            pm = (0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]))
            nm = normal_at(pm)
            if nm is None:
                return False  # a singular point (an apex, a pole): no normal to compare
            return reverses(pa, na, pm, nm, depth - 1) or reverses(pm, nm, pb, nb, depth - 1)

        reversals = 0
        for (a, b), (pa, na) in normals.items():
            for m in (normals.get((a + 1, b)), normals.get((a, b + 1))):
                if m is not None and reverses(pa, na, m[0], m[1], 10):
                    reversals += 1
        info["normal_reversals"] = reversals
        if reversals:
            report["messages"].append({"stage": "faces", "severity": "fail", "entity": None,
                                       "text": "face %d (%s): its normal reverses between %d pair(s) of neighbouring samples inside it (a fold)" % (len(report["faces"]), tname, reversals)})
        info["gaussian_curvature_max_abs"] = kmax if samples else None
        info["curvature_samples"] = samples
        info["curvature_undefined"] = undefined
        report["faces"].append(info)
    report["total_area"] = total
    fails = [m for m in report["messages"] if m["severity"] == "fail"]
    report["ok"] = bool(not fails and report["brep_valid"] and report["faces"])
    return report


if __name__ == "__main__":
    sys.exit(main(sys.argv))
