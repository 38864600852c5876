# torse in FreeCAD: fit developable surfaces to the selected faces, solids or meshes
# of a document and bring back the fitted surface, the flat pattern and the report.
#
# Works in the GUI (through TorseFit.FCMacro) and headless under freecadcmd:
#
#     import torse_freecad
#     result = torse_freecad.run(doc, [doc.getObject("Cone")], torse="/path/to/torse")
#
# What `run` does:
#   1. exports the selection to a temporary file: Part shapes (faces, shells, solids)
#      as STEP, mesh objects as OBJ (one or the other, not both);
#   2. runs `torse fit INPUT -o OUTDIR [--tolerance T]` (binary from the `torse`
#      argument, else the TORSE environment variable, else the user parameter
#      BaseApp/Preferences/Mod/Torse/TorseBinary, else PATH);
#   3. adds to the document
#        - a Part::Feature "<name>Surface" with the shape of surface.step, carrying
#          the report's figures as properties (group "Torse");
#        - a Part::Feature "<name>Pattern": the flat pattern as faces (outline minus
#          holes, read from development.dxf) plus the bend lines as edges;
#        - a Sketcher::SketchObject "<name>Sketch" with the same outlines as line
#          segments, arcs and circles, and the bend lines as construction lines;
#   4. shows the report: a console summary, and a dialog in the GUI.
#
# When torse refuses the input (exit code 1, "not developable within T"), its
# message is reported and nothing is added to the document.
#
# The DXF is parsed here rather than with FreeCAD's importDXF: torse writes a small,
# fixed subset of DXF R2000 (LWPOLYLINE outlines and holes on layer OUTLINE, with
# bulges where a CAD face's loop has arcs, CIRCLEs on OUTLINE for its round holes and
# discs, LINE bend lines on layers BEND, BEND_UP, BEND_DOWN, BEND_ZONE, TEXT labels on layer LABEL, $INSUNITS in the
# header) with vertices at full double precision, and reading it directly keeps that
# precision and the layer meaning (importDXF would need the GUI's preferences and
# rounds).

import json
import os
import shutil
import subprocess
import tempfile
import time

import FreeCAD as App
import Part

PARAM_PATH = "User parameter:BaseApp/Preferences/Mod/Torse"

# DXF $INSUNITS code -> millimetres per drawing unit (FreeCAD's internal length unit).
# 0 (unitless) is taken as millimetres: torse's input from FreeCAD is in mm.
_INSUNITS_MM = {0: 1.0, 1: 25.4, 2: 304.8, 4: 1.0, 5: 10.0, 6: 1000.0}


class TorseError(Exception):
    """torse could not be run, or its outputs could not be read."""


class Refused(Exception):
    """torse refused the input (not developable within the tolerance)."""

    def __init__(self, message, report=None):
        Exception.__init__(self, message)
        self.message = message
        self.report = report


# --------------------------------------------------------------------------- binary


def find_torse(torse=None):
    """The torse executable: the argument, $TORSE, the user parameter, or PATH."""
    candidates = [torse, os.environ.get("TORSE")]
    try:
        candidates.append(App.ParamGet(PARAM_PATH).GetString("TorseBinary"))
    except Exception:
        pass
    for c in candidates:
        if c:
            if os.path.isfile(c) and os.access(c, os.X_OK):
                return c
            found = shutil.which(c)
            if found:
                return found
            raise TorseError("torse binary %r is not an executable file" % c)
    found = shutil.which("torse")
    if not found:
        raise TorseError("no torse binary: pass torse=..., set TORSE, or put torse on PATH")
    return found


# --------------------------------------------------------------------------- selection


def _is_mesh(x):
    try:
        import Mesh
    except ImportError:
        return False
    return isinstance(x, Mesh.Mesh)


def collect(items):
    """Split a selection into (shapes, meshes).

    Accepts document objects (Part features, links, bodies, mesh features), Part
    shapes, Mesh.Mesh objects, Gui selection objects (their sub-elements when faces
    are picked), and (object, [sub-element names]) pairs.
    """
    shapes, meshes = [], []
    for it in items:
        if isinstance(it, tuple) and len(it) == 2:
            obj, subs = it
            for s in subs:
                sub = obj.getSubObject(s)
                if sub is None:
                    raise TorseError("%s has no element %s" % (obj.Label, s))
                shapes.append(sub)
        elif hasattr(it, "SubObjects") and hasattr(it, "Object"):  # Gui.SelectionObject
            subs = [s for s in it.SubObjects if isinstance(s, Part.Shape)]
            if subs:
                shapes.extend(subs)
            else:
                collect_one(it.Object, shapes, meshes)
        else:
            collect_one(it, shapes, meshes)
    if shapes and meshes:
        raise TorseError("select either Part shapes or meshes, not both")
    if not shapes and not meshes:
        raise TorseError("nothing selected: select faces, a solid or a mesh")
    return shapes, meshes


def collect_one(it, shapes, meshes):
    if isinstance(it, Part.Shape):
        shapes.append(it)
    elif _is_mesh(it):
        meshes.append(it)
    elif hasattr(it, "Mesh") and _is_mesh(getattr(it, "Mesh")):
        meshes.append(it.Mesh)
    elif hasattr(it, "Shape") or hasattr(it, "getLinkedObject"):
        shape = Part.getShape(it)
        if shape.isNull():
            raise TorseError("%s has no shape" % getattr(it, "Label", it))
        shapes.append(shape)
    else:
        raise TorseError("cannot use %r: not a shape, a mesh or a document object with one" % (it,))


def export_input(shapes, meshes, folder):
    """Write the selection to `folder`; returns the input file's path."""
    if shapes:
        faces = [f for s in shapes for f in s.Faces]
        if not faces:
            raise TorseError("the selection has no faces")
        path = os.path.join(folder, "input.step")
        shape = shapes[0] if len(shapes) == 1 else Part.makeCompound(shapes)
        shape.exportStep(path)
    else:
        import Mesh

        merged = Mesh.Mesh()
        for m in meshes:
            merged.addMesh(m)
        path = os.path.join(folder, "input.obj")
        merged.write(path)
    if not os.path.isfile(path) or os.path.getsize(path) == 0:
        raise TorseError("FreeCAD did not write %s" % path)
    return path


# --------------------------------------------------------------------------- torse


def run_torse(torse, input_path, outdir, tolerance=None, extra_args=()):
    """Run `torse fit`; returns the report (dict). Raises Refused or TorseError."""
    args = [torse, "fit", input_path, "-o", outdir]
    if tolerance is not None:
        args += ["--tolerance", repr(float(tolerance))]
    args += list(extra_args)
    try:
        proc = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    except OSError as e:
        raise TorseError("cannot run %s: %s" % (torse, e))
    report_path = os.path.join(outdir, "report.json")
    report = None
    if os.path.isfile(report_path):
        with open(report_path) as f:
            report = json.load(f)
    if proc.returncode == 1 and "not developable" in (proc.stderr + proc.stdout):
        msg = (proc.stderr.strip() or proc.stdout.strip()).splitlines()
        raise Refused("\n".join(msg), report)
    if proc.returncode != 0:
        raise TorseError("torse fit failed (exit code %d):\n%s" % (proc.returncode, proc.stderr.strip()))
    if report is None:
        raise TorseError("torse fit wrote no report.json in %s" % outdir)
    return report


# --------------------------------------------------------------------------- DXF


def read_dxf(path):
    """Read the subset of DXF that torse writes.

    Returns a dict: `unit_mm` (millimetres per drawing unit), `outlines` (closed
    LWPOLYLINEs on layer OUTLINE, each a list of (x, y), counter-clockwise for
    outlines and clockwise for holes), `bulges` (per outline, the bulge of each
    vertex: tan(θ/4) of the arc it starts, 0 for a straight edge), `circles` (CIRCLE
    on OUTLINE, ((cx, cy), r)), `bends` (LINE on BEND, BEND_UP, BEND_DOWN, BEND_ZONE, ((x0, y0), (x1, y1))), `labels`
    ((text, x, y) of TEXT on LABEL), `other` (count of entities skipped).
    """
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    if len(lines) % 2:
        lines = lines[:-1]
    pairs = []
    for i in range(0, len(lines), 2):
        try:
            code = int(lines[i].strip())
        except ValueError:
            raise TorseError("%s: line %d: group code %r is not an integer" % (path, i + 1, lines[i]))
        pairs.append((code, lines[i + 1].strip(), i + 2))

    out = {"unit_mm": 1.0, "insunits": 0, "outlines": [], "bulges": [], "circles": [], "bends": [], "labels": [], "other": 0}
    # header: $INSUNITS
    for k, (code, value, _) in enumerate(pairs):
        if code == 9 and value == "$INSUNITS" and k + 1 < len(pairs):
            units = int(pairs[k + 1][1])
            if units not in _INSUNITS_MM:
                raise TorseError("%s: $INSUNITS %d is not a length unit this reader knows" % (path, units))
            out["insunits"] = units
            out["unit_mm"] = _INSUNITS_MM[units]
            break
    # entities: split the ENTITIES section at group code 0
    start = None
    for k in range(len(pairs) - 1):
        if pairs[k][:2] == (0, "SECTION") and pairs[k + 1][:2] == (2, "ENTITIES"):
            start = k + 2
            break
    if start is None:
        raise TorseError("%s: no ENTITIES section" % path)
    entities, cur = [], None
    for code, value, line in pairs[start:]:
        if code == 0:
            if cur is not None:
                entities.append(cur)
            if value == "ENDSEC":
                cur = None
                break
            cur = (value, line, [])
        elif cur is not None:
            cur[2].append((code, value))

    def num(v, line):
        try:
            x = float(v)
        except ValueError:
            raise TorseError("%s: entity at line %d: %r is not a number" % (path, line, v))
        if x != x or x in (float("inf"), float("-inf")):
            raise TorseError("%s: entity at line %d: coordinate %r is not finite" % (path, line, v))
        return x

    for kind, line, codes in entities:
        layer = next((v for c, v in codes if c == 8), "")
        if kind == "LWPOLYLINE" and layer == "OUTLINE":
            pts, bulges, x = [], [], None
            for c, v in codes:
                if c == 10:
                    x = num(v, line)
                elif c == 20:
                    if x is None:
                        raise TorseError("%s: LWPOLYLINE at line %d: y before x" % (path, line))
                    pts.append((x, num(v, line)))
                    bulges.append(0.0)
                    x = None
                elif c == 42:
                    if not bulges:
                        raise TorseError("%s: LWPOLYLINE at line %d: bulge before a vertex" % (path, line))
                    bulges[-1] = num(v, line)
            flags = int(next((v for c, v in codes if c == 70), "0"))
            if not flags & 1:
                raise TorseError("%s: LWPOLYLINE at line %d on OUTLINE is not closed" % (path, line))
            if len(pts) >= 2 and pts[0] == pts[-1] and bulges[-1] == 0.0:
                pts, bulges = pts[:-1], bulges[:-1]
            if len(pts) < 2 or (len(pts) < 3 and not any(bulges)):
                raise TorseError("%s: LWPOLYLINE at line %d has %d vertices" % (path, line, len(pts)))
            out["outlines"].append(pts)
            out["bulges"].append(bulges)
        elif kind == "CIRCLE" and layer == "OUTLINE":
            d = {c: v for c, v in codes}
            try:
                centre = (num(d[10], line), num(d[20], line))
                radius = num(d[40], line)
            except KeyError:
                raise TorseError("%s: CIRCLE at line %d lacks its centre or radius" % (path, line))
            if not radius > 0.0:
                raise TorseError("%s: CIRCLE at line %d has radius %r" % (path, line, radius))
            out["circles"].append((centre, radius))
        elif kind == "LINE" and layer in ("BEND", "BEND_UP", "BEND_DOWN", "BEND_ZONE"):
            d = {c: v for c, v in codes}
            try:
                p = (num(d[10], line), num(d[20], line))
                q = (num(d[11], line), num(d[21], line))
            except KeyError:
                raise TorseError("%s: LINE at line %d lacks an end point" % (path, line))
            out["bends"].append((p, q))
        elif kind == "TEXT" and layer == "LABEL":
            d = {c: v for c, v in codes}
            out["labels"].append((d.get(1, ""), num(d.get(10, "0"), line), num(d.get(20, "0"), line)))
        else:
            out["other"] += 1
    if not out["outlines"] and not out["circles"]:
        raise TorseError("%s: no closed outline on layer OUTLINE" % path)
    return out


def sketch_geometry(edge):
    """The sketch geometry of a pattern edge: a line segment, an arc (counter-clockwise
    about +z, as the sketcher keeps them) or a whole circle."""
    c = edge.Curve
    if not isinstance(c, Part.Circle):
        return Part.LineSegment(edge.Vertexes[0].Point, edge.Vertexes[-1].Point)
    circle = Part.Circle(c.Center, App.Vector(0, 0, 1), c.Radius)
    if edge.isClosed():
        return circle
    import math

    p, q = edge.Vertexes[0].Point, edge.Vertexes[-1].Point
    if c.Axis.z < 0:
        p, q = q, p
    a0 = math.atan2(p.y - c.Center.y, p.x - c.Center.x)
    a1 = math.atan2(q.y - c.Center.y, q.x - c.Center.x)
    while a1 <= a0:
        a1 += 2.0 * math.pi
    return Part.ArcOfCircle(circle, a0, a1)


def signed_area(pts):
    """Shoelace area; positive for counter-clockwise."""
    a = 0.0
    n = len(pts)
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        a += x0 * y1 - x1 * y0
    return 0.5 * a


def pattern_shapes(dxf):
    """Part objects of a flat pattern: (faces, outline wires, bend edges), in mm."""
    s = dxf["unit_mm"]

    def wire(pts, bulges):
        vs = [App.Vector(x * s, y * s, 0) for x, y in pts]
        if not any(bulges):
            return Part.makePolygon(vs + [vs[0]])
        edges = []
        n = len(vs)
        for i in range(n):
            a, b = vs[i], vs[(i + 1) % n]
            if bulges[i] == 0.0:
                edges.append(Part.LineSegment(a, b).toShape())
                continue
            # the arc's middle: off the chord's middle by the sagitta (chord/2)·bulge,
            # to the right of a→b for a counter-clockwise arc (bulge > 0)
            d = b - a
            right = App.Vector(d.y, -d.x, 0)
            mid = (a + b) * 0.5 + right * (0.5 * bulges[i])
            edges.append(Part.Arc(a, mid, b).toShape())
        return Part.Wire(edges)

    wires = [wire(p, b) for p, b in zip(dxf["outlines"], dxf["bulges"])]
    wires += [Part.Wire([Part.makeCircle(r * s, App.Vector(c[0] * s, c[1] * s, 0))]) for c, r in dxf["circles"]]
    # outlines are counter-clockwise, holes clockwise; the bullseye face maker nests them
    faces = Part.makeFace(wires, "Part::FaceMakerBullseye")
    faces = faces.Faces
    bends = [Part.LineSegment(App.Vector(p[0] * s, p[1] * s, 0), App.Vector(q[0] * s, q[1] * s, 0)).toShape() for p, q in dxf["bends"]]
    return faces, wires, bends


# --------------------------------------------------------------------------- document


def _add_props(obj, report, files):
    props = [
        ("App::PropertyString", "Status", report.get("status", "")),
        ("App::PropertyString", "ModelUnits", report.get("units", "")),
        ("App::PropertyFloat", "Tolerance", report.get("tolerance", 0.0)),
        ("App::PropertyFloat", "MaxDeviation", report.get("max_deviation", 0.0)),
        ("App::PropertyFloat", "RmsDeviation", report.get("rms_deviation", 0.0)),
        ("App::PropertyFloat", "Area3D", report.get("area_3d", 0.0)),
        ("App::PropertyFloat", "AreaFlat", report.get("area_flat", 0.0)),
        ("App::PropertyInteger", "Segments", len(report.get("segments", []))),
        ("App::PropertyString", "OutputFolder", files),
    ]
    dev = report.get("development") or {}
    if "max_length_error_rel" in dev:
        props.append(("App::PropertyFloat", "LengthErrorRel", dev["max_length_error_rel"]))
    for kind, name, value in props:
        obj.addProperty(kind, name, "Torse", "torse fit: " + name)
        setattr(obj, name, value)
        obj.setEditorMode(name, 1)  # read-only in the property editor


def _bbox(shapes_or_meshes):
    bb = App.BoundBox()
    for s in shapes_or_meshes:
        bb.add(s.BoundBox)
    return bb


def summary(report):
    """One paragraph for the console / dialog."""
    u = report.get("units", "")
    lines = [
        "torse fit: %s, %d segment(s)" % (report.get("status", "?"), len(report.get("segments", []))),
        "  max deviation %.4g %s, rms %.4g %s (tolerance %.4g %s)"
        % (report.get("max_deviation", 0), u, report.get("rms_deviation", 0), u, report.get("tolerance", 0), u),
        "  area 3D %.10g %s^2, flat %.10g %s^2" % (report.get("area_3d", 0), u, report.get("area_flat", 0), u),
    ]
    dev = report.get("development") or {}
    if dev:
        lines.append("  development: largest relative length error %.3g, folds: %s" % (dev.get("max_length_error_rel", 0), dev.get("folds")))
    for n in report.get("notes", []):
        lines.append("  note: " + n)
    return "\n".join(lines)


def show_report(text, title="torse", error=False):
    (App.Console.PrintError if error else App.Console.PrintMessage)(text + "\n")
    if App.GuiUp:
        try:
            from PySide import QtGui

            box = QtGui.QMessageBox.warning if error else QtGui.QMessageBox.information
            box(None, title, text)
        except Exception:
            pass


def run(doc, items, torse=None, tolerance=None, outdir=None, name="Torse", sketch=True, beside=True, extra_args=(), quiet=False):
    """Fit `items` (see `collect`) with torse and add the results to `doc`.

    Returns a dict: `status` ("ok" or "not developable"), `report` (report.json as a
    dict, or None), `message` (torse's refusal), `outdir`, and the created objects
    `surface`, `pattern`, `sketch` (absent when torse refused).

    `outdir` keeps torse's files there; by default they go to a temporary folder that
    is removed afterwards. `beside` places the pattern next to the model instead of at
    the origin. Raises TorseError when torse cannot run or its output is unreadable.
    """
    if doc is None:
        raise TorseError("no active document")
    shapes, meshes = collect(items)
    torse = find_torse(torse)
    timings = {}
    clock = [time.time()]

    def lap(what):
        now = time.time()
        timings[what] = now - clock[0]
        clock[0] = now

    work = tempfile.mkdtemp(prefix="torse-freecad-")
    keep = outdir is not None
    out = os.path.abspath(outdir) if keep else os.path.join(work, "out")
    try:
        input_path = export_input(shapes, meshes, work)
        lap("export")
        if keep:
            os.makedirs(out, exist_ok=True)
            shutil.copy(input_path, os.path.join(out, os.path.basename(input_path)))
        try:
            report = run_torse(torse, input_path, out, tolerance, extra_args)
            lap("torse")
        except Refused as r:
            if not quiet:
                show_report("torse refused the selection; nothing was added:\n" + r.message, error=True)
            return {"status": "not developable", "message": r.message, "report": r.report, "outdir": out if keep else None}
        surface_path = os.path.join(out, "surface.step")
        dxf_path = os.path.join(out, "development.dxf")
        surface_shape = Part.read(surface_path)
        lap("read_step")
        if surface_shape.isNull() or not surface_shape.Faces:
            raise TorseError("%s holds no faces" % surface_path)
        dxf = read_dxf(dxf_path)
        faces, wires, bends = pattern_shapes(dxf)
        lap("pattern")

        surf = doc.addObject("Part::Feature", name + "Surface")
        surf.Shape = surface_shape
        _add_props(surf, report, out if keep else "")
        surf.Label = name + " surface"

        pat = doc.addObject("Part::Feature", name + "Pattern")
        pat.Shape = Part.makeCompound(faces + bends)
        pat.Label = name + " flat pattern"
        pat.addProperty("App::PropertyFloat", "AreaFlat", "Torse", "area of the flat pattern (mm^2)")
        pat.AreaFlat = sum(f.Area for f in faces)
        pat.addProperty("App::PropertyLink", "Surface", "Torse", "the fitted surface this pattern unfolds")
        pat.Surface = surf

        placement = App.Placement()
        if beside:
            model = _bbox(shapes or meshes)
            flat = _bbox(wires)
            gap = 0.1 * max(model.DiagonalLength, flat.DiagonalLength)
            placement.Base = App.Vector(model.XMax + gap - flat.XMin, model.YMin - flat.YMin, model.ZMin)
        pat.Placement = placement

        sk = None
        if sketch:
            import Sketcher

            sk = doc.addObject("Sketcher::SketchObject", name + "Sketch")
            sk.Label = name + " flat pattern sketch"
            geo = []
            for w in wires:
                for e in w.Edges:
                    geo.append(sketch_geometry(e))
            sk.addGeometry(geo, False)
            if bends:
                sk.addGeometry([Part.LineSegment(b.Vertexes[0].Point, b.Vertexes[1].Point) for b in bends], True)
            sk.Placement = placement
        doc.recompute()
        lap("document")
        if App.GuiUp:
            try:
                surf.ViewObject.ShapeColor = (0.45, 0.65, 0.95)
            except Exception:
                pass
        if not quiet:
            show_report(summary(report) + ("\n  files: " + out if keep else ""), title="torse fit")
        return {"status": report.get("status", "ok"), "report": report, "message": "", "outdir": out if keep else None, "surface": surf, "pattern": pat, "sketch": sk, "timings": timings}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def run_selection(torse=None, tolerance=None):
    """GUI entry point: fit the current selection of the active document."""
    import FreeCADGui as Gui

    sel = Gui.Selection.getSelectionEx()
    qt = None
    try:
        if not App.GuiUp:
            raise ImportError("no GUI")
        from PySide import QtCore, QtGui

        QtGui.QApplication.setOverrideCursor(QtCore.Qt.WaitCursor)  # the fit blocks the GUI
        qt = QtGui
    except Exception:
        pass
    try:
        res = run(App.ActiveDocument, sel, torse=torse, tolerance=tolerance, quiet=True)
        error = None
    except TorseError as e:
        res, error = None, str(e)
    finally:
        if qt is not None:
            qt.QApplication.restoreOverrideCursor()
    if error is not None:
        show_report(error, error=True)
    elif res["status"] != "ok":
        show_report("torse refused the selection; nothing was added:\n" + res["message"], error=True)
    else:
        show_report(summary(res["report"]), title="torse fit")
    return res


def parse_selection(doc, spec):
    """Objects and sub-elements from text: "Cone:Face1,Face2;Mesh001" (objects by
    name or label, separated by ';'; sub-elements after ':' separated by ',')."""
    items = []
    for part in [p.strip() for p in spec.split(";") if p.strip()]:
        name, _, subs = part.partition(":")
        obj = doc.getObject(name.strip())
        if obj is None:
            found = doc.getObjectsByLabel(name.strip())
            obj = found[0] if found else None
        if obj is None:
            raise TorseError("document %s has no object %r" % (doc.Name, name.strip()))
        subs = [s.strip() for s in subs.split(",") if s.strip()]
        items.append((obj, subs) if subs else obj)
    return items


def main_headless(env=None):
    """`freecadcmd TorseFit.FCMacro` without a GUI; arguments from the environment:

    TORSE_FC_DOC     the document (.FCStd) to open (required)
    TORSE_FC_SELECT  what to fit, e.g. "Cone:Face1;Bracket" (see parse_selection)
    TORSE_FC_SAVE    where to save the document with the results (default: in place)
    TORSE_FC_OUT     keep torse's files in this folder (optional)
    TORSE_TOLERANCE  the fit tolerance in model units (optional)
    TORSE            the torse binary (else the parameter or PATH)
    TORSE_FC_RESULT  write a JSON summary here (optional)

    Returns the exit code: 0 fitted, 1 refused (not developable), 2 error.
    """
    env = os.environ if env is None else env
    result = {"status": "error"}
    code = 2
    try:
        path = env.get("TORSE_FC_DOC")
        spec = env.get("TORSE_FC_SELECT", "")
        if not path or not spec:
            raise TorseError("set TORSE_FC_DOC (a .FCStd file) and TORSE_FC_SELECT (e.g. \"Cone:Face1\")")
        doc = App.openDocument(path)
        tol = env.get("TORSE_TOLERANCE")
        res = run(doc, parse_selection(doc, spec), tolerance=float(tol) if tol else None, outdir=env.get("TORSE_FC_OUT") or None)
        result = {"status": res["status"], "message": res.get("message", "")}
        if res["status"] == "ok":
            result.update({k: res[k].Name for k in ("surface", "pattern", "sketch") if res.get(k) is not None})
            save = env.get("TORSE_FC_SAVE")
            if save:
                doc.saveAs(save)
            else:
                doc.save()
            result["saved"] = doc.FileName
            code = 0
        else:
            code = 1
        App.closeDocument(doc.Name)
    except Exception as e:  # reported, and turned into the exit code
        import traceback

        result["message"] = "%s: %s" % (type(e).__name__, e)
        App.Console.PrintError("torse: %s\n%s" % (result["message"], traceback.format_exc()))
    out = env.get("TORSE_FC_RESULT")
    if out:
        with open(out + ".tmp", "w") as f:
            json.dump(result, f, indent=1)
        os.replace(out + ".tmp", out)
    return code
