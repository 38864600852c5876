#!/usr/bin/env python3
"""Benchmark of `torse inspect` on generated many-face STEP files (written once with
OpenCASCADE into target/bench/):

  boxes_1002.step   167 boxes in one part (1,002 planar faces)
  assembly_1001.step an assembly of 77 occurrences of a two-solid part (a drilled block
                    and a box, 13 faces) with validation properties: 1,001 faces
  plate_300.step    a plate 300 × 300 × 5 with 300 drilled holes (306 faces)
  boxes_3006.step   501 boxes (3,006 faces), to show the time grows linearly

Usage: PY=$(bash scripts/pyenv.sh); cargo build --release; $PY scripts/bench_inspect.py [--repeat N]
Prints one line per file (faces, median / min / max wall seconds of N runs) and writes
target/bench/inspect.json. A benchmark, not a test: run it on a quiet machine.
"""
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
OUT = os.path.join(ROOT, "target", "bench")


def write(shape, path):
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Interface import Interface_Static
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    Interface_Static.SetCVal_s("write.step.unit", "MM")
    w = STEPControl_Writer()
    w.Transfer(shape, STEPControl_AsIs)
    if w.Write(path) != IFSelect_RetDone:
        raise SystemExit(f"could not write {path}")


def boxes(n, path):
    from OCP.BRep import BRep_Builder
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.TopoDS import TopoDS_Compound
    from OCP.gp import gp_Pnt

    c = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(c)
    side = int(n**0.5) + 1
    for i in range(n):
        x, y = i % side, i // side
        b.Add(c, BRepPrimAPI_MakeBox(gp_Pnt(20.0 * x, 20.0 * y, 0.0), 10.0, 10.0, 5.0 + (i % 7)).Shape())
    write(c, path)


def assembly(n, path):
    """An assembly of n occurrences of one part (a drilled block of 7 faces and a
    6-face box, two solids) placed by NEXT_ASSEMBLY_USAGE_OCCURRENCE records, with
    validation properties (area, volume, centroid), written through XCAF."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS_Compound
    from OCP.XCAFDoc import XCAFDoc_DocumentTool
    # the fixtures' XCAF helpers (validation properties, the writer)
    from make_step_cad_fixtures import set_props, write_doc
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec

    block = BRepAlgoAPI_Cut(BRepPrimAPI_MakeBox(10.0, 10.0, 5.0).Shape(), BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(5.0, 5.0, -1.0), gp_Dir(0, 0, 1)), 2.0, 7.0).Shape()).Shape()
    part = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(part)
    b.Add(part, block)
    b.Add(part, BRepPrimAPI_MakeBox(gp_Pnt(12.0, 0.0, 0.0), 4.0, 4.0, 4.0).Shape())
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    st = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    label = st.AddShape(part, False)
    set_props(label, part)
    top = st.NewShape()
    side = int(n**0.5) + 1
    for i in range(n):
        t = gp_Trsf()
        t.SetTranslation(gp_Vec(25.0 * (i % side), 25.0 * (i // side), 0.0))
        st.AddComponent(top, label, TopLoc_Location(t))
    st.UpdateAssemblies()
    write_doc(doc, path)


def plate(holes, path):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt

    p = BRepPrimAPI_MakeBox(300.0, 300.0, 5.0).Shape()
    tools = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(tools)
    side = 18
    for i in range(holes):
        x, y = 10.0 + 16.0 * (i % side), 10.0 + 16.0 * (i // side)
        b.Add(tools, BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(x, y, -1.0), gp_Dir(0, 0, 1)), 3.0, 7.0).Shape())
    write(BRepAlgoAPI_Cut(p, tools).Shape(), path)


def main(argv):
    repeat = int(argv[argv.index("--repeat") + 1]) if "--repeat" in argv else 3
    os.makedirs(OUT, exist_ok=True)
    files = [
        ("boxes_1002.step", lambda p: boxes(167, p)),
        ("assembly_1001.step", lambda p: assembly(77, p)),
        ("plate_300.step", lambda p: plate(300, p)),
        ("boxes_3006.step", lambda p: boxes(501, p)),
    ]
    torse = os.path.join(ROOT, "target", "release", "torse")
    rows = []
    for name, make in files:
        path = os.path.join(OUT, name)
        if not os.path.exists(path):
            make(path)
        times, faces = [], None
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = subprocess.run([torse, "inspect", "--json", path], capture_output=True, text=True)
            times.append(time.perf_counter() - t0)
            if out.returncode != 0:
                raise SystemExit(f"torse inspect {name} failed: {out.stderr}")
            faces = sum(len(p.get("faces", [])) for p in json.loads(out.stdout)["parts"])
        row = {"file": name, "faces": faces, "median_s": statistics.median(times), "min_s": min(times), "max_s": max(times), "runs": repeat}
        rows.append(row)
        print(f"{name:18} {faces:6d} faces  median {row['median_s']:.3f} s  ({row['min_s']:.3f}–{row['max_s']:.3f}, {repeat} runs)")
    with open(os.path.join(OUT, "inspect.json"), "w") as f:
        json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main(sys.argv)
