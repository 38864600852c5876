#!/usr/bin/env python3
"""Writes the STEP fixtures of fixtures/step/ that stand for files of other CAD systems
(see fixtures/step/README.md, section make_step_cad_fixtures.py).

Usage: PY=$(bash scripts/pyenv.sh); $PY scripts/make_step_cad_fixtures.py
(needs cadquery-ocp from scripts/requirements.txt)

  vp_parts.step          a part of two solids (an L-bracket and a cube) with CAx-IF
                         geometric validation properties (surface area, volume,
                         centroid) on the part and on each solid; each solid's
                         properties hang on a SHAPE_ASPECT whose SHAPE_REPRESENTATION
                         holds the solid again (as STEPCAFControl_Writer, CATIA V5 and
                         CADDS 5 write them)
  vp_aspect_related.step the same, its aspect representations also tied to the part's
                         representation by SHAPE_REPRESENTATION_RELATIONSHIPs
  vp_assembly.step       an assembly placing the two-solid part twice, with validation
                         properties on the part and on its solids
  ruled_halfcone.step    a degree (1, 2) rational B-spline half-cone (r 10, height 20)
                         whose apex is a row of equal poles, closed by its planar base
                         half-disc and its planar triangle
  drill_point.step       a drilled hole's bottom: cylinder r 5, length 20, ending in a
                         118° cone whose apex lies on the face boundary, with a
                         planar top
  frustum_mm.step        a 45° frustum r 20 -> 26 mm (full turn) between a cylinder
                         r 20 (length 10) and a cylinder r 26 (length 10), closed by planes
  frustum_m.step         the same solid written in metres
  i_beam.step            an I-beam of 14 planes: a 200 x 100 mm profile (flanges
                         10 mm, web 6 mm) extruded 1 m
"""
import math
import os
import re
import sys

from OCP.BRep import BRep_Builder
from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon, BRepBuilderAPI_Sewing, BRepBuilderAPI_MakeSolid
from OCP.BRepGProp import BRepGProp
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCone, BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakeRevol
from OCP.GProp import GProp_GProps
from OCP.Geom import Geom_BSplineSurface, Geom_Plane
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.STEPCAFControl import STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer
try:  # OCP 8 exposes the collection templates in OCP.collections
    from OCP.collections import Array1_double as TColStd_Array1OfReal, Array1_int as TColStd_Array1OfInteger
    from OCP.collections import Array2_double as TColStd_Array2OfReal, Array2_gp_Pnt as TColgp_Array2OfPnt
except ImportError:
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal
    from OCP.TColgp import TColgp_Array2OfPnt
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDocStd import TDocStd_Document
from OCP.TopAbs import TopAbs_SOLID, TopAbs_SHELL
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Compound
from OCP.XCAFDoc import XCAFDoc_Area, XCAFDoc_Centroid, XCAFDoc_DocumentTool, XCAFDoc_Volume
from OCP.gp import gp_Ax1, gp_Ax2, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "step")


def fix_stamp(path, name):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    text = re.sub(r"FILE_NAME\('[^']*','[^']*'", f"FILE_NAME('{name}','2025-01-01T00:00:00'", text, count=1)
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    return text


def write(shape, name, unit="MM", folder=HERE):
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    Interface_Static.SetCVal_s("write.step.unit", unit)
    w = STEPControl_Writer()
    w.Transfer(shape, STEPControl_AsIs)
    path = os.path.join(folder, name)
    if w.Write(path) != IFSelect_RetDone:
        raise SystemExit(f"could not write {name}")
    text = fix_stamp(path, name)
    print(f"wrote {name} ({len(text)} bytes)", file=sys.stderr)


def first_solid(shape):
    ex = TopExp_Explorer(shape, TopAbs_SOLID)
    return TopoDS.Solid(ex.Current())


def l_bracket():
    a = BRepPrimAPI_MakeBox(40.0, 20.0, 3.0).Shape()
    b = BRepPrimAPI_MakeBox(gp_Pnt(0.0, 0.0, 0.0), 3.0, 20.0, 30.0).Shape()
    return first_solid(BRepAlgoAPI_Fuse(a, b).Shape())


def set_props(label, shape):
    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, g)
    XCAFDoc_Area.Set_s(label, g.Mass())
    v = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, v)
    XCAFDoc_Volume.Set_s(label, v.Mass())
    XCAFDoc_Centroid.Set_s(label, v.CentreOfMass())


def two_solid_part():
    c = TopoDS_Compound()
    bb = BRep_Builder()
    bb.MakeCompound(c)
    solids = [l_bracket(), first_solid(BRepPrimAPI_MakeBox(gp_Pnt(100.0, 0.0, 0.0), 10.0, 10.0, 10.0).Shape())]
    for s in solids:
        bb.Add(c, s)
    return c, solids


def write_xcaf(name, assembly):
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    st = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    part, solids = two_solid_part()
    plabel = st.AddShape(part, False)
    set_props(plabel, part)
    for s in solids:
        sl = st.AddSubShape(plabel, s)
        set_props(sl, s)
    if assembly:
        top = st.NewShape()
        for dx in (0.0, 200.0):
            t = gp_Trsf()
            t.SetTranslation(gp_Vec(dx, 50.0, 0.0))
            st.AddComponent(top, plabel, TopLoc_Location(t))
        st.UpdateAssemblies()
    path = os.path.join(HERE, name)
    write_doc(doc, path)
    return path, fix_stamp(path, name)


def write_doc(doc, path):
    """Writes an XCAF document as AP214 STEP in millimetres, with its validation
    properties (also used by scripts/bench_inspect.py)."""
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    w = STEPCAFControl_Writer()
    w.SetPropsMode(True)
    w.Transfer(doc, STEPControl_AsIs)
    if w.Write(path) != IFSelect_RetDone:
        raise SystemExit(f"could not write {path}")


def relate_aspects(src, name):
    """vp_parts.step with each aspect representation tied to the part's representation."""
    with open(src, encoding="utf-8") as f:
        text = f.read()
    main_rep = re.search(r"#\d+ = SHAPE_DEFINITION_REPRESENTATION\(#\d+,(#\d+)\);\n#\d+ = PRODUCT_DEFINITION_SHAPE", text).group(1)
    aspects = re.findall(r"SHAPE_DEFINITION_REPRESENTATION\((#\d+),(#\d+)\);\n\1 = PROPERTY_DEFINITION\('shape with specific properties'", text)
    last = max(int(m) for m in re.findall(r"^#(\d+) =", text, re.M))
    extra = ""
    for k, (_, rep) in enumerate(aspects):
        extra += f"#{last + 1 + k} = SHAPE_REPRESENTATION_RELATIONSHIP('','',{rep},{main_rep});\n"
    if not aspects:
        raise SystemExit("no shape aspects found")
    text = text.replace("ENDSEC;\nEND-ISO-10303-21;", extra + "ENDSEC;\nEND-ISO-10303-21;")
    text = re.sub(r"FILE_NAME\('[^']*'", f"FILE_NAME('{name}'", text, count=1)
    with open(os.path.join(HERE, name), "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    print(f"wrote {name} ({len(text)} bytes)", file=sys.stderr)


def ruled_halfcone():
    """Degree (1, 2) rational B-spline: u = 0 the apex (three equal poles), u = 1 a half
    circle of radius 10 in z = 0 (three rational arcs of 60°)."""
    r, h = 10.0, 20.0
    n = 7  # poles along the half circle: 3 arcs of 60°
    poles = TColgp_Array2OfPnt(1, 2, 1, n)
    weights = TColStd_Array2OfReal(1, 2, 1, n)
    w_mid = math.cos(math.pi / 6)
    for j in range(n):
        ang = j * math.pi / 6
        if j % 2 == 0:
            x, y, wt = r * math.cos(ang), r * math.sin(ang), 1.0
        else:
            rr = r / w_mid
            x, y, wt = rr * math.cos(ang), rr * math.sin(ang), w_mid
        poles.SetValue(1, j + 1, gp_Pnt(0.0, 0.0, h))
        poles.SetValue(2, j + 1, gp_Pnt(x, y, 0.0))
        weights.SetValue(1, j + 1, wt)
        weights.SetValue(2, j + 1, wt)
    uk = TColStd_Array1OfReal(1, 2)
    uk.SetValue(1, 0.0)
    uk.SetValue(2, 1.0)
    um = TColStd_Array1OfInteger(1, 2)
    um.SetValue(1, 2)
    um.SetValue(2, 2)
    vk = TColStd_Array1OfReal(1, 4)
    vm = TColStd_Array1OfInteger(1, 4)
    for i, (k, m) in enumerate([(0.0, 3), (1.0, 2), (2.0, 2), (3.0, 3)]):
        vk.SetValue(i + 1, k)
        vm.SetValue(i + 1, m)
    surf = Geom_BSplineSurface(poles, weights, uk, vk, um, vm, 1, 2, False, False)
    cone = BRepBuilderAPI_MakeFace(surf, 1e-7).Face()
    # base half disc (z = 0) and the triangle through the axis (y = 0)
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire
    from OCP.GC import GC_MakeArcOfCircle

    arc = BRepBuilderAPI_MakeEdge(GC_MakeArcOfCircle(gp_Pnt(r, 0, 0), gp_Pnt(0, r, 0), gp_Pnt(-r, 0, 0)).Value()).Edge()
    dia = BRepBuilderAPI_MakeEdge(gp_Pnt(-r, 0, 0), gp_Pnt(r, 0, 0)).Edge()
    base = BRepBuilderAPI_MakeFace(BRepBuilderAPI_MakeWire(arc, dia).Wire()).Face()
    tri = BRepBuilderAPI_MakeFace(BRepBuilderAPI_MakePolygon(gp_Pnt(r, 0, 0), gp_Pnt(-r, 0, 0), gp_Pnt(0, 0, h), True).Wire()).Face()
    sew = BRepBuilderAPI_Sewing(1e-6)
    for f in (cone, base, tri):
        sew.Add(f)
    sew.Perform()
    sewn = sew.SewedShape()
    ex = TopExp_Explorer(sewn, TopAbs_SHELL)
    shell = TopoDS.Shell(ex.Current())
    return BRepBuilderAPI_MakeSolid(shell).Solid()


def drill_point():
    r, length = 5.0, 20.0
    tip = r / math.tan(math.radians(59.0))  # 118° point angle
    cyl = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), r, length).Shape()
    cone = BRepPrimAPI_MakeCone(gp_Ax2(gp_Pnt(0, 0, -tip), gp_Dir(0, 0, 1)), 0.0, r, tip).Shape()
    return first_solid(BRepAlgoAPI_Fuse(cyl, cone).Shape())


def frustum(k):
    """Profile revolved a full turn about z: cylinder r 20 (z 0..10), 45° frustum to
    r 26 (z 10..16), cylinder r 26 (z 16..26); lengths times k."""
    pts = [(0, 0), (20, 0), (20, 10), (26, 16), (26, 26), (0, 26)]
    poly = BRepBuilderAPI_MakePolygon()
    for x, z in pts:
        poly.Add(gp_Pnt(x * k, 0.0, z * k))
    poly.Close()
    face = BRepBuilderAPI_MakeFace(poly.Wire()).Face()
    return BRepPrimAPI_MakeRevol(face, gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), 2 * math.pi).Shape()


def i_beam():
    h, b, tf, tw, length = 200.0, 100.0, 10.0, 6.0, 1000.0
    x, y = b / 2, h / 2
    w = tw / 2
    pts = [(-x, -y), (x, -y), (x, -y + tf), (w, -y + tf), (w, y - tf), (x, y - tf), (x, y), (-x, y), (-x, y - tf), (-w, y - tf), (-w, -y + tf), (-x, -y + tf)]
    poly = BRepBuilderAPI_MakePolygon()
    for px, py in pts:
        poly.Add(gp_Pnt(px, py, 0.0))
    poly.Close()
    face = BRepBuilderAPI_MakeFace(poly.Wire()).Face()
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    return BRepPrimAPI_MakePrism(face, gp_Vec(0.0, 0.0, length)).Shape()


def main():
    path, text = write_xcaf("vp_parts.step", assembly=False)
    print(f"wrote vp_parts.step ({len(text)} bytes)", file=sys.stderr)
    relate_aspects(path, "vp_aspect_related.step")
    _, text = write_xcaf("vp_assembly.step", assembly=True)
    print(f"wrote vp_assembly.step ({len(text)} bytes)", file=sys.stderr)
    write(ruled_halfcone(), "ruled_halfcone.step")
    write(drill_point(), "drill_point.step")
    write(frustum(1.0), "frustum_mm.step")
    write(frustum(1.0), "frustum_m.step", unit="M")  # the writer scales mm to m
    write(i_beam(), "i_beam.step")


if __name__ == "__main__":
    main()
