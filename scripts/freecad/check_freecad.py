# Cross-check of torse inside FreeCAD, run headless:
#
#     TORSE=target/release/torse TORSE_FC_WORK=/tmp/w TORSE_FC_ROOT=. freecadcmd scripts/freecad/check_freecad.py
#
# It drives the FreeCAD integration (torse_freecad.run) the way a user would and
# records what FreeCAD itself sees, as JSON in $TORSE_FC_WORK/freecad.json; the
# assertions against torse's own outputs (report.json, surface.step, development.dxf)
# are made by tests/freecad.rs. Cases, each with its output folder under the work
# folder:
#   cone      a 120° sector of a right circular frustum (r 20 -> 40, height 60), one face
#   bracket   the sheet-metal bracket STEP (3 solids, planes and cylinders), whole object
#   mesh      the L-bracket OBJ as a Mesh feature
#   sphere    a sphere: torse refuses it and nothing may be added
#   unwrap    FreeCAD's flatmesh.FaceUnwrapper against torse's development on the cone
#             face, both measured against the cone's exact development (annular sector)
#   steps     Part.read of every STEP file torse wrote (and the inputs FreeCAD exported)
#   dialog    the options dialog (Qt, offscreen) driven by hand, and the GUI entry point
#             with the dialog: OK with choices fits with them, Cancel adds nothing
#   metadata  package.xml as FreeCAD's own reader (App.Metadata) sees it
#   cli       torse_freecad.py's command line (main_cli) on an OBJ file
#
# With TORSE_FC_INSPECT="a.FCStd;b.FCStd" it only opens those documents (saved by the
# headless macro) and records their objects, in $TORSE_FC_WORK/inspect.json.
#
# freecadcmd exits 0 even when a script raises, so errors are caught here, written to
# the JSON ("error") and turned into exit code 1.

import json
import math
import os
import sys
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals() else os.path.join(os.environ["TORSE_FC_ROOT"], "scripts", "freecad")
sys.path.insert(0, HERE)

import FreeCAD as App  # noqa: E402
import Part  # noqa: E402

import torse_freecad as tf  # noqa: E402

# the cone case
R1, R2, H, ANGLE = 20.0, 40.0, 60.0, 120.0


def shape_info(shape):
    return {
        "area": shape.Area,
        "faces": [{"type": f.Surface.__class__.__name__, "area": f.Area, "holes": len(f.Wires) - 1} for f in shape.Faces],
        "valid": shape.isValid(),
    }


def record_run(doc, result):
    n_after = len(doc.Objects)
    out = {"status": result["status"], "message": result.get("message", ""), "objects_after": n_after, "timings": result.get("timings", {})}
    t0 = time.time()
    if result["status"] != "ok":
        return out
    surf, pat, sk = result["surface"], result["pattern"], result["sketch"]
    out["surface"] = shape_info(surf.Shape)
    out["surface_props"] = {p: getattr(surf, p) for p in ("Status", "ModelUnits", "Tolerance", "MaxDeviation", "RmsDeviation", "Area3D", "AreaFlat", "Segments")}
    out["pattern"] = pattern_info(pat)
    out["sketch"] = sketch_info(sk)
    out["timings"]["record"] = time.time() - t0
    return out


def pattern_info(pat):
    ps = pat.Shape  # a copy per access: take it once
    pfaces = ps.Faces
    zs = [v.Point.z for v in ps.Vertexes]
    return {
        "area": sum(f.Area for f in pfaces),
        "faces": len(pfaces),
        "holes": sum(len(f.Wires) - 1 for f in pfaces),
        "bend_edges": sum(1 for c in ps.childShapes() if c.ShapeType == "Edge"),
        "planar": max(zs) - min(zs) < 1e-9,
        "AreaFlat": pat.AreaFlat,
    }


def sketch_info(sk):
    sks = sk.Shape
    wires = sks.Wires
    geo = sk.Geometry
    return {
        "area": Part.makeFace(wires, "Part::FaceMakerBullseye").Area if wires else 0.0,
        "wires": len(wires),
        "geometry": len(geo),
        "construction": sum(1 for i in range(len(geo)) if sk.getConstruction(i)),
        "closed": all(w.isClosed() for w in wires),
    }


def case_cone(doc, torse, work):
    c = Part.makeCone(R1, R2, H, App.Vector(0, 0, 0), App.Vector(0, 0, 1), ANGLE)
    obj = doc.addObject("Part::Feature", "Cone")
    obj.Shape = c
    doc.recompute()
    names = ["Face%d" % (i + 1) for i, f in enumerate(c.Faces) if isinstance(f.Surface, Part.Cone)]
    selection = "Cone:" + ",".join(names)
    face = obj.getSubObject(names[0])
    # the same cone and a sphere in a document of their own, for the macro run headless
    # by tests/freecad.rs (freecadcmd TorseFit.FCMacro)
    d2 = App.newDocument("ConeAndSphere")
    d2.addObject("Part::Feature", "Cone").Shape = c
    d2.addObject("Part::Feature", "Sphere").Shape = Part.makeSphere(10)
    d2.recompute()
    d2.saveAs(os.path.join(work, "cone.FCStd"))
    App.closeDocument(d2.Name)
    App.setActiveDocument(doc.Name)
    n_before = len(doc.Objects)
    result = tf.run(doc, [(obj, names)], torse=torse, outdir=os.path.join(work, "cone"), name="ConeFit")
    rec = record_run(doc, result)
    rec["objects_before"] = n_before
    rec["input"] = shape_info(face)
    rec["selection"] = selection
    s = math.hypot(R2 - R1, H)
    rec["exact"] = {"area": 0.5 * math.radians(ANGLE) * (R1 + R2) * s, "slant": s, "arc1": R1 * math.radians(ANGLE), "arc2": R2 * math.radians(ANGLE)}
    rec["gui_selection"] = case_selection(doc, obj, names)
    return rec, face


def with_selection(obj, names, f):
    """Calls f() with FreeCADGui.Selection.getSelectionEx() returning a selection
    object of obj's sub-elements `names`; the selection is stubbed, since
    FreeCADGui.Selection needs the GUI."""
    import types

    class SelectionObject:
        def __init__(self, o, subs):
            self.Object, self.ObjectName = o, o.Name
            self.SubElementNames = subs
            self.SubObjects = tuple(o.getSubObject(s) for s in subs)
            self.HasSubObjects = bool(subs)

    stub = types.ModuleType("FreeCADGui")
    stub.Selection = types.SimpleNamespace(getSelectionEx=lambda *a: [SelectionObject(obj, names)])
    saved = sys.modules.get("FreeCADGui")
    sys.modules["FreeCADGui"] = stub
    try:
        return f()
    finally:
        if saved is None:
            del sys.modules["FreeCADGui"]
        else:
            sys.modules["FreeCADGui"] = saved


def case_selection(doc, obj, names):
    """The GUI entry point (run_selection) on a selection object as
    Gui.Selection.getSelectionEx() returns it."""
    App.setActiveDocument(doc.Name)
    n_before = len(doc.Objects)
    res = with_selection(obj, names, tf.run_selection)
    rec = record_run(doc, res)
    rec["objects_before"] = n_before
    return rec


def options_dict(o):
    return dict(o.__dict__, outputs=list(o.outputs))


def dialog_state(d):
    """What the options dialog shows, and the options it would give."""
    try:
        current = options_dict(d.current())
    except ValueError as e:
        current = {"error": str(e)}
    return {
        "options": current,
        "sheet_metal": d.sheet.isChecked(),
        "k_enabled": d.k.isEnabled(),
        "outputs_checked": [k for k, cb in d.outputs.items() if cb.isChecked()],
        "outputs_enabled": [k for k, cb in d.outputs.items() if cb.isEnabled()],
    }


def case_dialog(doc, torse, work):
    """The options dialog (offscreen Qt) and the GUI entry point with it. The user's
    Torse parameters are put back afterwards."""
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # no display: Qt draws nowhere
    from PySide import QtCore, QtGui

    import torse_dialog
    import torse_options as to

    app = QtGui.QApplication.instance() or QtGui.QApplication([])  # noqa: F841 (keeps Qt up)
    group = App.ParamGet(to.PARAM_PATH)
    saved_params = group.GetContents() or []
    out = {"qt": QtCore.__name__}
    warnings = []
    torse_dialog.warn = lambda parent, text: warnings.append(text)  # no modal message box
    try:
        # by hand: fit mode with three outputs, then sheet metal, then back
        d = torse_dialog.OptionsDialog(to.TorseOptions(outputs=("step", "dxf", "svg"), tolerance=0.05))
        out["initial"] = dialog_state(d)
        d.sheet.setChecked(True)
        d.k.setValue(0.44)
        out["sheet_metal"] = dialog_state(d)
        out["sheet_metal"]["args"] = to.torse_args(d.current())
        d.fit.setChecked(True)
        out["back_to_fit"] = dialog_state(d)
        d.tol.setText("-1")
        d.accept()  # refused: the dialog stays, with a warning
        out["bad_tolerance"] = {"state": dialog_state(d), "accepted": d.options is not None, "warnings": list(warnings)}
        d.tol.setText("")
        out["empty_tolerance"] = dialog_state(d)
        d2 = torse_dialog.OptionsDialog(to.TorseOptions(sheet_metal=True, k_factor=0.3), fit_outputs=("step", "dxf", "glb"))
        out["initial_sheet_metal"] = dialog_state(d2)
        d2.fit.setChecked(True)
        out["initial_sheet_metal_to_fit"] = dialog_state(d2)

        # the GUI entry point: the dialog opens on the last choices, is filled in and
        # accepted by a timer (as a user would), and the fit runs with those options
        cone = Part.makeCone(R1, R2, H, App.Vector(0, 0, 0), App.Vector(0, 0, 1), ANGLE)
        obj = doc.addObject("Part::Feature", "DialogCone")
        obj.Shape = cone
        doc.recompute()
        names = ["Face%d" % (i + 1) for i, f in enumerate(cone.Faces) if isinstance(f.Surface, Part.Cone)]
        folder = os.path.join(work, "dialog")
        shown = {}

        def fill_and_accept():
            dlg = QtGui.QApplication.activeModalWidget()
            shown["opened_with"] = dialog_state(dlg)
            dlg.fit.setChecked(True)
            shown["switched_to_fit"] = dialog_state(dlg)
            dlg.tol.setText("0.05")
            for kind, cb in dlg.outputs.items():
                cb.setChecked(kind in ("step", "dxf"))
            dlg.folder.setText(folder)
            dlg.accept()

        def cancel():
            dlg = QtGui.QApplication.activeModalWidget()
            shown["cancelled"] = dialog_state(dlg)
            dlg.reject()

        App.setActiveDocument(doc.Name)
        # the choices the dialog opens on: a fit, then a sheet-metal run saved earlier
        to.save(group, to.TorseOptions(outputs=("step", "dxf", "obj")))
        to.save(group, to.TorseOptions(sheet_metal=True, k_factor=0.41))
        n_before = len(doc.Objects)
        QtCore.QTimer.singleShot(0, fill_and_accept)
        res = with_selection(obj, names, lambda: tf.run_selection(torse=torse, ask=True))
        rec = record_run(doc, res)
        rec["objects_before"] = n_before
        rec["outdir"] = res.get("outdir")
        rec["files"] = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
        rec["saved_params"] = options_dict(to.load(group))
        out["gui_ok"] = rec
        n_before = len(doc.Objects)
        QtCore.QTimer.singleShot(0, cancel)
        res = with_selection(obj, names, lambda: tf.run_selection(torse=torse, ask=True))
        out["gui_cancel"] = {"result": res, "objects_before": n_before, "objects_after": len(doc.Objects)}
        out["shown"] = shown
    finally:
        group.Clear()
        setters = {"String": group.SetString, "Integer": group.SetInt, "Float": group.SetFloat, "Boolean": group.SetBool, "Unsigned": group.SetUnsigned}
        for kind, name, value in saved_params:
            setters[kind](name, value)
    return out


def case_cli(torse, work, root):
    """The command line of torse_freecad.py (main_cli), called in-process: the flags
    become the headless run's environment."""
    out = {}
    folder = os.path.join(work, "cli")
    result = os.path.join(work, "cli.json")
    argv = [os.path.join(root, "fixtures", "made", "cone.obj"), "-o", folder, "--tolerance", "0.05", "--outputs", "step,dxf", "--torse", torse, "--result", result]
    code = tf.main_cli(argv)
    with open(result) as f:
        out["run"] = {"code": code, "result": json.load(f), "files": sorted(os.listdir(folder))}
    # a flag without its value: argparse's usage error, exit code 2
    try:
        tf.main_cli([argv[0], "-o", folder, "--k-factor"])
        out["bad_flag"] = {"code": None}
    except SystemExit as e:
        out["bad_flag"] = {"code": e.code}
    return out


def case_metadata(root):
    """package.xml through FreeCAD's own metadata reader (what the Addon Manager uses)."""
    folder = os.path.join(root, "scripts", "freecad")
    m = App.Metadata(os.path.join(folder, "package.xml"))
    content = m.Content
    return {
        "name": m.Name,
        "version": m.Version,
        "description": m.Description,
        "maintainers": m.Maintainer,
        "licenses": [x["name"] for x in m.License],
        "urls": m.Urls,
        "freecadmin": m.FreeCADMin,
        "content": {kind: [{"name": x.Name, "files": list(x.File), "exist": [os.path.isfile(os.path.join(folder, f)) for f in x.File]} for x in items] for kind, items in content.items()},
    }


def inspect_documents(paths):
    """The objects of saved documents: type, label, shape or mesh, the Torse properties."""
    out = {}
    for path in paths:
        doc = App.openDocument(path)
        objs = {}
        for o in doc.Objects:
            rec = {"type": o.TypeId, "label": o.Label}
            if o.TypeId == "Mesh::Feature":
                rec["mesh"] = {"facets": o.Mesh.CountFacets, "points": o.Mesh.CountPoints, "area": o.Mesh.Area}
                bb = o.Mesh.BoundBox
            elif o.TypeId == "Sketcher::SketchObject":
                rec["sketch"] = sketch_info(o)
                bb = o.Shape.BoundBox
            else:
                rec["shape"] = shape_info(o.Shape)
                if hasattr(o, "AreaFlat") and o.Name.endswith("Pattern"):
                    rec["pattern"] = pattern_info(o)
                bb = o.Shape.BoundBox
            rec["bbox"] = [bb.XMin, bb.YMin, bb.ZMin, bb.XMax, bb.YMax, bb.ZMax]
            props = {}
            for p in o.PropertiesList:
                if o.getGroupOfProperty(p) == "Torse":
                    v = getattr(o, p)
                    props[p] = v.Name if hasattr(v, "Name") else v
            rec["props"] = props
            objs[o.Name] = rec
        out[path] = {"objects": objs, "name": doc.Name}
        App.closeDocument(doc.Name)
    return out


def case_bracket(doc, torse, work, root):
    obj = doc.addObject("Part::Feature", "Bracket")
    obj.Shape = Part.read(os.path.join(root, "fixtures", "step", "sheet-metal-bracket.step"))
    doc.recompute()
    n_before = len(doc.Objects)
    result = tf.run(doc, [obj], torse=torse, outdir=os.path.join(work, "bracket"), name="BracketFit")
    rec = record_run(doc, result)
    rec["objects_before"] = n_before
    rec["input"] = shape_info(obj.Shape)
    return rec


def case_mesh(doc, torse, work, root):
    import Mesh

    obj = doc.addObject("Mesh::Feature", "LBracketMesh")
    obj.Mesh = Mesh.Mesh(os.path.join(root, "fixtures", "made", "bracket.obj"))
    doc.recompute()
    n_before = len(doc.Objects)
    result = tf.run(doc, [obj], torse=torse, outdir=os.path.join(work, "mesh"), name="MeshFit")
    rec = record_run(doc, result)
    rec["objects_before"] = n_before
    rec["input"] = {"area": obj.Mesh.Area, "facets": obj.Mesh.CountFacets}
    # fixtures/made/bracket.obj: legs 50 and 40, 90° bend of radius 8, width 60
    rec["exact"] = {"area": 60.0 * (50.0 + 8.0 * math.pi / 2.0 + 40.0)}
    return rec


def case_sphere(doc, torse, work):
    obj = doc.addObject("Part::Feature", "Sphere")
    obj.Shape = Part.makeSphere(10)
    doc.recompute()
    n_before = len(doc.Objects)
    result = tf.run(doc, [obj], torse=torse, outdir=os.path.join(work, "sphere"), name="SphereFit")
    rec = record_run(doc, result)
    rec["objects_before"] = n_before
    return rec


# ------------------------------------------------------------------ exact development


def develop_exact(p):
    """The exact development of the cone (axis z, r(z) = R1 + (R2-R1) z/H) at the
    orthogonal projection of p onto the cone's generator through p's azimuth:
    apex distance rho along the generator and flat angle psi (R2-R1)/slant."""
    s = math.hypot(R2 - R1, H)
    sin_b, cos_b = (R2 - R1) / s, H / s
    z_apex = -H * R1 / (R2 - R1)
    psi = math.atan2(p[1], p[0])
    rho = (p[0] * math.cos(psi) + p[1] * math.sin(psi)) * sin_b + (p[2] - z_apex) * cos_b
    phi = psi * sin_b
    return (rho * math.cos(phi), rho * math.sin(phi))


def cone_distance(p):
    """Distance of p from the (infinite) cone, in its meridian half-plane."""
    r = math.hypot(p[0], p[1])
    return abs((r - R1) * H - (R2 - R1) * p[2]) / math.hypot(R2 - R1, H)


def tri_area(a, b, c):
    return 0.5 * abs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))


def isometry_errors(nodes3d, flat, tris):
    """A flattening's errors against the exact development of the same nodes:
    total flat area (relative), and over all mesh edges the largest relative and
    absolute length error (flat length against exact developed length)."""
    exact = [develop_exact(p) for p in nodes3d]
    area_f = sum(tri_area(flat[i], flat[j], flat[k]) for i, j, k in tris)
    area_e = sum(tri_area(exact[i], exact[j], exact[k]) for i, j, k in tris)
    edges = set()
    for t in tris:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            edges.add((min(a, b), max(a, b)))
    max_rel, max_abs = 0.0, 0.0
    for a, b in edges:
        lf = math.hypot(flat[a][0] - flat[b][0], flat[a][1] - flat[b][1])
        le = math.hypot(exact[a][0] - exact[b][0], exact[a][1] - exact[b][1])
        if le > 0:
            max_rel = max(max_rel, abs(lf - le) / le)
            max_abs = max(max_abs, abs(lf - le))
    return {
        "nodes": len(nodes3d),
        "triangles": len(tris),
        "edges": len(edges),
        "flat_area": area_f,
        "exact_area": area_e,
        "area_error_rel": abs(area_f - area_e) / area_e,
        "edge_error_rel": max_rel,
        "edge_error_abs": max_abs,
    }


def read_obj_with_uv(path):
    """Positions, texture coordinates (torse: the development) and triangles of an OBJ
    written as `f v/vt/vn` with one vt per v."""
    vs, vts, tris = [], [], []
    with open(path) as f:
        for line in f:
            w = line.split()
            if not w:
                continue
            if w[0] == "v":
                vs.append(tuple(float(x) for x in w[1:4]))
            elif w[0] == "vt":
                vts.append(tuple(float(x) for x in w[1:3]))
            elif w[0] == "f":
                idx = [int(x.split("/")[0]) - 1 for x in w[1:]]
                tidx = [int(x.split("/")[1]) - 1 for x in w[1:]]
                if idx != tidx:
                    raise RuntimeError("%s: position and texture indices differ" % path)
                for k in range(1, len(idx) - 1):
                    tris.append((idx[0], idx[k], idx[k + 1]))
    if len(vts) != len(vs):
        raise RuntimeError("%s: %d vt for %d v" % (path, len(vts), len(vs)))
    return vs, vts, tris


def case_unwrap(face, work):
    import flatmesh

    out = {}
    # FreeCAD's own route (MeshPart "Unwrap Face"): the face as NURBS, tessellated,
    # unwrapped by FaceUnwrapper with the command's parameters
    nurbs = face.toNurbs().Faces[0]
    for deflection in (0.05, 0.01):
        f = nurbs.copy()
        f.tessellate(deflection)
        u = flatmesh.FaceUnwrapper(f)
        u.findFlatNodes(5, 0.99)
        nodes = [tuple(p) for p in u.nodes.tolist()]
        flat = [tuple(p) for p in u.ze_nodes.tolist()]
        tris = [tuple(t) for t in u.tris.tolist()]
        rec = isometry_errors(nodes, flat, tris)
        # the mesh nodes lie on the cone: their distance from it shows the exact map is fair
        rec["node_offset"] = max(cone_distance(p) for p in nodes)
        rec["deflection"] = deflection
        out["freecad_%g" % deflection] = rec
    # torse's development: the tessellation torse wrote carries it as texture coordinates
    vs, vts, tris = read_obj_with_uv(os.path.join(work, "cone", "surface.obj"))
    rec = isometry_errors(vs, vts, tris)
    rec["node_offset"] = max(cone_distance(p) for p in vs)
    out["torse"] = rec
    return out


def case_steps(work):
    out = {}
    for dirpath, _, files in os.walk(work):
        for fn in sorted(files):
            if fn.lower().endswith((".step", ".stp")):
                p = os.path.join(dirpath, fn)
                shape = Part.read(p)
                out[os.path.relpath(p, work)] = shape_info(shape)
    return out


def finish(work, name, result):
    """Writes `result` to work/name whole (a temporary file renamed into place), and
    on a failed check prints its error and exits 1."""
    tmp = os.path.join(work, name + ".tmp")
    with open(tmp, "w") as f:
        json.dump(result, f, indent=1)
    os.replace(tmp, os.path.join(work, name))
    if not result["ok"]:
        sys.stderr.write(result["error"])
        sys.exit(1)


def main_inspect(work, paths):
    result = {"ok": False}
    try:
        result["documents"] = inspect_documents(paths)
        result["ok"] = True
    except Exception:
        result["error"] = traceback.format_exc()
    finish(work, "inspect.json", result)


def main():
    work = os.environ["TORSE_FC_WORK"]
    os.makedirs(work, exist_ok=True)
    inspect = os.environ.get("TORSE_FC_INSPECT")
    if inspect:
        return main_inspect(work, [p for p in inspect.split(";") if p])
    torse = os.environ["TORSE"]
    root = os.environ["TORSE_FC_ROOT"]
    only = os.environ.get("TORSE_FC_CASES", "cone,bracket,mesh,sphere,unwrap,steps,dialog,metadata,cli").split(",")
    result = {"freecad": ".".join(App.Version()[:3]), "ok": False}
    doc = App.newDocument("TorseCheck")
    face = None
    try:
        if "cone" in only:
            result["cone"], face = case_cone(doc, torse, work)
        if "bracket" in only:
            result["bracket"] = case_bracket(doc, torse, work, root)
        if "mesh" in only:
            result["mesh"] = case_mesh(doc, torse, work, root)
        if "sphere" in only:
            result["sphere"] = case_sphere(doc, torse, work)
        if "unwrap" in only and face is not None:
            result["unwrap"] = case_unwrap(face, work)
        if "steps" in only:
            result["steps"] = case_steps(work)
        if "dialog" in only:
            # after "steps": its run's STEP files are not among the cases' there
            result["dialog"] = case_dialog(doc, torse, work)
        if "metadata" in only:
            result["metadata"] = case_metadata(root)
        if "cli" in only:
            result["cli"] = case_cli(torse, work, root)
        # the document saves and reloads with the added features and their properties
        path = os.path.join(work, "check.FCStd")
        doc.saveAs(path)
        App.closeDocument(doc.Name)
        d2 = App.openDocument(path)
        result["reloaded"] = {o.Name: o.TypeId for o in d2.Objects}
        App.closeDocument(d2.Name)
        result["ok"] = True
    except Exception:
        result["error"] = traceback.format_exc()
    finish(work, "freecad.json", result)


main()
