#!/usr/bin/env python3
"""Writes fixtures/step/circular/: CAD solids and sheets made of circular cylinders and
cones, varying what a converter meets in real files (sizes from 0.5 mm to 3 m, units
mm / m / inch, tilted and far-off placements, seams and seamless full turns, cone
apexes on the face, holes through walls, curved cuts).

Usage: PY=$(bash scripts/pyenv.sh); $PY scripts/make_circular_fixtures.py
(needs cadquery-ocp from scripts/requirements.txt)

  pin_small.step        cylinder r 0.5, h 3 mm (a pin)
  tank_m.step           cylinder r 1.5 m, h 4 m, axis tilted, origin (1000, -2000, 500) m
  frustum_in.step       cone frustum r 2 -> 3 in over 4 in, axis along (1, 1, 1), in inches
  spike.step            pointed cone r 10, h 40 mm, tilted, its apex on the face
  block_hole.step       a 60 x 40 x 20 block with a through hole r 8 (inward wall)
  pipe_oblique.step     cylinder r 10, h 50 cut by a plane at 30 degrees (an ellipse on
                        the cylinder), closed by the cut face
  cone_oblique.step     frustum r 10 -> 20 over 30 cut by an inclined plane (a curved
                        edge on the cone)
  tee.step              two cylinders r 10 and r 6 fused at right angles (saddle edges
                        on both)
  half_shell.step       an open half cylinder sheet r 25, h 60 (one face, no solid)
  cone_sheet.step       an open cone sector sheet (u from 0 to 3 rad), apex off the face
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_step_cad_fixtures  # noqa: E402  (its STEP writer with a fixed time stamp)

from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_Transform
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCone, BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakeHalfSpace
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace as MakeFace
from OCP.Geom import Geom_ConicalSurface, Geom_CylindricalSurface
from OCP.gp import gp_Ax2, gp_Ax3, gp_Dir, gp_Pln, gp_Pnt, gp_Trsf, gp_Vec

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "step", "circular")


def write(shape, name, unit="MM"):
    make_step_cad_fixtures.write(shape, name, unit, folder=HERE)


def moved(shape, axis=(0.0, 0.0, 1.0), angle=0.0, to=(0.0, 0.0, 0.0)):
    t = gp_Trsf()
    if angle:
        t.SetRotation(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(*axis)).Axis(), angle)
    m = gp_Trsf()
    m.SetTranslation(gp_Vec(*to))
    return BRepBuilderAPI_Transform(shape, m.Multiplied(t), True).Shape()


def cut_by_plane(shape, point, normal):
    """The part of `shape` on the side of the plane opposite to `normal`."""
    far = gp_Pnt(point[0] + normal[0], point[1] + normal[1], point[2] + normal[2])
    face = MakeFace(gp_Pln(gp_Pnt(*point), gp_Dir(*normal))).Face()
    half = BRepPrimAPI_MakeHalfSpace(face, far).Solid()
    return BRepAlgoAPI_Cut(shape, half).Shape()


def main():
    os.makedirs(HERE, exist_ok=True)
    write(BRepPrimAPI_MakeCylinder(0.5, 3.0).Shape(), "pin_small.step")
    # the writer scales the model's millimetres to metres
    tank = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0.3, -0.2, 0.9)), 1500.0, 4000.0).Shape()
    write(moved(tank, to=(1.0e6, -2.0e6, 5.0e5)), "tank_m.step", unit="M")
    frustum = BRepPrimAPI_MakeCone(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(1, 1, 1)), 2.0 * 25.4, 3.0 * 25.4, 4.0 * 25.4).Shape()
    write(frustum, "frustum_in.step", unit="INCH")
    spike = BRepPrimAPI_MakeCone(gp_Ax2(gp_Pnt(5, -7, 3), gp_Dir(-0.4, 0.5, 0.77)), 10.0, 0.0, 40.0).Shape()
    write(spike, "spike.step")
    block = BRepPrimAPI_MakeBox(60.0, 40.0, 20.0).Shape()
    hole = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(30, 20, -5), gp_Dir(0, 0, 1)), 8.0, 30.0).Shape()
    write(BRepAlgoAPI_Cut(block, hole).Shape(), "block_hole.step")
    pipe = BRepPrimAPI_MakeCylinder(10.0, 50.0).Shape()
    s30 = math.sin(math.radians(30.0))
    c30 = math.cos(math.radians(30.0))
    write(cut_by_plane(pipe, (0.0, 0.0, 35.0), (s30, 0.0, c30)), "pipe_oblique.step")
    cone = BRepPrimAPI_MakeCone(10.0, 20.0, 30.0).Shape()
    write(cut_by_plane(cone, (0.0, 0.0, 20.0), (0.0, 0.45, 0.89)), "cone_oblique.step")
    main_pipe = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(-40, 0, 0), gp_Dir(1, 0, 0)), 10.0, 80.0).Shape()
    branch = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), 6.0, 30.0).Shape()
    write(BRepAlgoAPI_Fuse(main_pipe, branch).Shape(), "tee.step")
    cyl = Geom_CylindricalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 1, 0), gp_Dir(1, 0, 0)), 25.0)
    write(BRepBuilderAPI_MakeFace(cyl, 0.0, math.pi, 0.0, 60.0, 1e-7).Face(), "half_shell.step")
    con = Geom_ConicalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1), gp_Dir(1, 0, 0)), math.radians(20.0), 15.0)
    write(BRepBuilderAPI_MakeFace(con, 0.0, 3.0, 0.0, 25.0, 1e-7).Face(), "cone_sheet.step")


if __name__ == "__main__":
    main()
