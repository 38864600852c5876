"""Writes fixtures/step/folded_patch.step: one B-spline face folded over itself in its
parameters (S(u, v) = (x(u), v, 0) with x = (2u-1)^3 - (2u-1): a plane whose
normal S_u x S_v reverses twice inside the face). scripts/occ_check.py must report
it ("its normal reverses ... (a fold)"); tests/occ_check.rs holds it to that.
Run with the project's venv: target/pyenv/bin/python scripts/make_folded_step.py"""
import os
from OCP.collections import Array2_gp_Pnt as TColgp_Array2OfPnt
from OCP.collections import Array1_double as TColStd_Array1OfReal, Array1_int as TColStd_Array1OfInteger
from OCP.gp import gp_Pnt
from OCP.Geom import Geom_BSplineSurface
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.STEPControl import STEPControl_Writer, STEPControl_AsIs
# x(s) = (2s-1)^3 - (2s-1) on [0, 1] as a cubic Bezier: its poles solve the Bernstein
# collocation at four points
import numpy as np
# fit poles exactly: Bezier of degree 3 through x(s) polynomial: solve with 4 samples
S=np.array([0,1/3,2/3,1.0]); X=(2*S-1)**3-(2*S-1)
B=np.array([[ (1-s)**3, 3*s*(1-s)**2, 3*s*s*(1-s), s**3] for s in S]); P=np.linalg.solve(B,X)
poles=TColgp_Array2OfPnt(1,4,1,2)
for i in range(4):
    for j in range(2):
        poles.SetValue(i+1,j+1,gp_Pnt(P[i], float(j), 0.0))
uk=TColStd_Array1OfReal(1,2); uk.SetValue(1,0); uk.SetValue(2,1)
um=TColStd_Array1OfInteger(1,2); um.SetValue(1,4); um.SetValue(2,4)
vk=TColStd_Array1OfReal(1,2); vk.SetValue(1,0); vk.SetValue(2,1)
vm=TColStd_Array1OfInteger(1,2); vm.SetValue(1,2); vm.SetValue(2,2)
srf=Geom_BSplineSurface(poles,uk,vk,um,vm,3,1)
f=BRepBuilderAPI_MakeFace(srf,1e-7).Face()
w=STEPControl_Writer(); w.Transfer(f,STEPControl_AsIs); w.Write(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'fixtures', 'step', 'folded_patch.step'))
