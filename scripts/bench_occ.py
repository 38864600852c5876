#!/usr/bin/env python3
"""OpenCASCADE reads a STEP file and meshes it: the peer row of scripts/bench's CAD
table. Run in the venv of scripts/pyenv.sh (cadquery-ocp).

    bench_occ.py FILE [--deflection REL]

Prints one JSON line: the time to import OCP, to read and transfer the file
(STEPControl_Reader), to mesh every face (BRepMesh_IncrementalMesh, linear deflection
REL of the bounding box's diagonal, default 1e-3, angular 0.5 rad: what a viewer such
as FreeCAD asks for), the faces and triangles made, and the shape's area."""
import json
import sys
import time

t0 = time.perf_counter()
from OCP.BRep import BRep_Tool
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepGProp import BRepGProp
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.Bnd import Bnd_Box
from OCP.GProp import GProp_GProps
from OCP.IFSelect import IFSelect_RetDone
from OCP.STEPControl import STEPControl_Reader
from OCP.TopAbs import TopAbs_FACE
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS

t1 = time.perf_counter()


def main():
    path = sys.argv[1]
    rel = float(sys.argv[sys.argv.index("--deflection") + 1]) if "--deflection" in sys.argv else 1e-3
    r = STEPControl_Reader()
    if r.ReadFile(path) != IFSelect_RetDone:
        raise SystemExit("%s: OpenCASCADE could not read it" % path)
    r.TransferRoots()
    shape = r.OneShape()
    t2 = time.perf_counter()
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box)
    diag = box.SquareExtent() ** 0.5
    BRepMesh_IncrementalMesh(shape, rel * diag, False, 0.5, True)
    t3 = time.perf_counter()
    faces = tris = 0
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        faces += 1
        tri = BRep_Tool.Triangulation_s(TopoDS.Face(ex.Current()), TopLoc_Location())
        if tri is not None:
            tris += tri.NbTriangles()
        ex.Next()
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props)
    print(json.dumps({"import_s": t1 - t0, "read_s": t2 - t1, "mesh_s": t3 - t2, "read_mesh_s": t3 - t1, "faces": faces,
                      "triangles": tris, "area": props.Mass(), "deflection": rel * diag}))


if __name__ == "__main__":
    main()
