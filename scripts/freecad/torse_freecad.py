# torse in FreeCAD: fit developable surfaces to the selected faces, solids or meshes
# of a document and bring back the fitted surface, the flat pattern and the report.
#
# Works in the GUI (through TorseFit.FCMacro) and headless under freecadcmd:
#
#     import torse_freecad
#     from torse_options import TorseOptions
#     result = torse_freecad.run(doc, [doc.getObject("Cone")], torse="/path/to/torse")
#     result = torse_freecad.run_file(doc, "part.step", options=TorseOptions(sheet_metal=True, k_factor=0.44))
#
# and from a shell on a STEP, OBJ or glTF file, without a document (main_headless,
# main_cli):
#
#     TORSE_FC_INPUT=part.step TORSE_FC_OUT=out TORSE_SHEET_METAL=1 freecadcmd TorseFit.FCMacro
#     PYTHONPATH=/usr/lib/freecad/lib python3 torse_freecad.py part.step -o out --sheet-metal
#
# What `run` does:
#   1. exports the selection to a temporary file: Part shapes (faces, shells, solids)
#      as STEP, mesh objects as OBJ (one or the other, not both); `run_file` hands
#      its file to torse as it is (torse reads STEP, OBJ and glTF itself, in the
#      file's own units) and adds the file's model to the document;
#   2. runs `torse fit INPUT -o OUTDIR` with the flags of the options (torse_options:
#      sheet metal and K-factor, tolerance, outputs; binary from the `torse`
#      argument, else the TORSE environment variable, else the user parameter
#      BaseApp/Preferences/Mod/Torse/TorseBinary, else PATH);
#   3. adds to the document (the surface when step is among the outputs, the
#      pattern and sketch when dxf is)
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

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

try:
    import FreeCAD as App
except ImportError:
    # run by a plain python3 (main_cli): FreeCAD's modules are where the distribution
    # packages put them, unless PYTHONPATH says otherwise
    for _lib in ("/usr/lib/freecad/lib", "/usr/lib/freecad-python3/lib", "/usr/local/lib/freecad/lib"):
        if os.path.isdir(_lib) and _lib not in sys.path:
            sys.path.append(_lib)
    try:
        import FreeCAD as App
    except ImportError:
        raise ImportError("torse_freecad needs FreeCAD's Python modules: run it in FreeCAD (freecadcmd), or put FreeCAD's lib folder (the one holding FreeCAD.so) on PYTHONPATH")
import Part

import torse_options
from torse_options import PARAM_PATH, TorseOptions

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

# What `run_file` hands to torse as it is, and which of those FreeCAD itself can add
# to the document as the model (FreeCAD 0.20's Mesh module reads no glTF: a glTF
# input shows through torse's results only).
TORSE_INPUTS = (".step", ".stp", ".obj", ".gltf", ".glb")
STEP_INPUTS = (".step", ".stp")
MESH_INPUTS = (".obj",)


def _sheet_metal(report):
    """The report's sheet-metal development (with --sheet-metal: thickness, K-factor,
    the list of bends), or None. A plain fit of a part that looks like sheet metal
    reports only a hint there (thicknesses, a bend count)."""
    sm = report.get("sheet_metal")
    if isinstance(sm, dict) and "k_factor" in sm and isinstance(sm.get("bends"), list):
        return sm
    return None


def _add_props(obj, report, files, skip=()):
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
    sm = _sheet_metal(report)
    if sm:
        props += [
            ("App::PropertyFloat", "Thickness", sm.get("thickness", 0.0)),
            ("App::PropertyFloat", "KFactor", sm.get("k_factor", 0.0)),
            ("App::PropertyInteger", "Bends", len(sm.get("bends", []))),
        ]
    for kind, name, value in props:
        if name in skip:
            continue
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
    sm = _sheet_metal(report)
    hint = report.get("sheet_metal") or {}
    if sm:
        lines.append("  sheet metal: thickness %.6g %s, K-factor %.4g, %d bend(s)" % (sm.get("thickness", 0), u, sm.get("k_factor", 0), len(sm.get("bends", []))))
    elif hint:
        lines.append("  the input looks like sheet metal (%s bend(s)): the Sheet metal mode develops it by its K-factor" % hint.get("bends", "?"))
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


def _options(options, tolerance, extra_args):
    """The validated options and torse's flags for them. A `tolerance` argument
    (the older interface) overrides the options' tolerance."""
    if options is None:
        options = TorseOptions()
    elif isinstance(options, dict):
        options = TorseOptions(**options)
    if tolerance is not None:
        options = dataclasses.replace(options, tolerance=tolerance)
    try:
        opts = options.validated()
        return opts, torse_options.torse_args(opts) + list(extra_args)
    except ValueError as e:
        raise TorseError("options: %s" % e)


def run(doc, items, torse=None, tolerance=None, outdir=None, name="Torse", sketch=True, beside=True, extra_args=(), quiet=False, options=None):
    """Fit `items` (see `collect`) with torse and add the results to `doc`.

    `options` (a torse_options.TorseOptions or a dict of its fields) chooses sheet
    metal, the K-factor, the tolerance and the outputs; without it torse's defaults.

    Returns a dict: `status` ("ok" or "not developable"), `report` (report.json as a
    dict, or None), `message` (torse's refusal), `outdir`, and the created objects
    `surface`, `pattern`, `sketch` (absent when torse refused; None when the outputs
    leave out the file they are made from).

    `outdir` (else the options' folder) keeps torse's files there; by default they
    go to a temporary folder that is removed afterwards. `beside` places the pattern
    next to the model instead of at the origin. Raises TorseError when torse cannot
    run, the options are invalid, or torse's output is unreadable.
    """
    if doc is None:
        raise TorseError("no active document")
    shapes, meshes = collect(items)
    torse = find_torse(torse)
    opts, args = _options(options, tolerance, extra_args)
    work = tempfile.mkdtemp(prefix="torse-freecad-")
    try:
        t0 = time.time()
        input_path = export_input(shapes, meshes, work)
        t_export = time.time() - t0
        model = _bbox(shapes or meshes)
        res = _fit(doc, torse, input_path, outdir or opts.folder or None, work, opts, args, name, sketch, lambda: model, quiet, copy_input=True, beside=beside)
        res.setdefault("timings", {})["export"] = t_export
        return res
    finally:
        shutil.rmtree(work, ignore_errors=True)


def import_model(doc, path, name):
    """Add the model of an input file to `doc` as FreeCAD reads it: a Part feature
    for STEP (in mm, whatever the file's unit), a Mesh feature for OBJ; None for
    what FreeCAD cannot read (glTF)."""
    ext = os.path.splitext(path)[1].lower()
    if ext in STEP_INPUTS:
        shape = Part.read(path)
        if shape.isNull():
            raise TorseError("%s: FreeCAD read no shape from it" % path)
        obj = doc.addObject("Part::Feature", name + "Model")
        obj.Shape = shape
    elif ext in MESH_INPUTS:
        import Mesh

        obj = doc.addObject("Mesh::Feature", name + "Model")
        obj.Mesh = Mesh.Mesh(path)
    else:
        return None
    obj.Label = os.path.basename(path)
    return obj


def run_file(doc, path, torse=None, options=None, outdir=None, name="Torse", sketch=True, beside=True, extra_args=(), quiet=False, add_model=True):
    """Fit a STEP, OBJ or glTF file with torse, the file handed to torse as it is,
    and add the results (see `run`) to `doc`, with the file's model (`add_model`, see
    `import_model`; result key `model`) when torse did not refuse it."""
    if doc is None:
        raise TorseError("no document to add the results to")
    if not os.path.isfile(path):
        raise TorseError("%s: no such file" % path)
    if os.path.splitext(path)[1].lower() not in TORSE_INPUTS:
        raise TorseError("%s: torse reads %s files" % (path, ", ".join(TORSE_INPUTS)))
    torse = find_torse(torse)
    opts, args = _options(options, None, extra_args)
    added = {}

    def model_bbox():
        # the model is added only once torse has accepted the file: a refusal adds nothing
        if add_model:
            try:
                added["model"] = import_model(doc, os.path.abspath(path), name)
            except Exception as e:  # torse's results are still worth having
                App.Console.PrintWarning("torse: %s: FreeCAD cannot add the model (%s); adding torse's results only\n" % (path, e))
                added["model"] = None
        m = added.get("model")
        if m is None:
            return None
        return _bbox([m.Mesh if hasattr(m, "Mesh") else m.Shape])

    work = tempfile.mkdtemp(prefix="torse-freecad-")
    try:
        res = _fit(doc, torse, os.path.abspath(path), outdir or opts.folder or None, work, opts, args, name, sketch, model_bbox, quiet, copy_input=False, beside=beside)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    res["model"] = added.get("model")
    return res


def _fit(doc, torse, input_path, outdir, work, opts, args, name, sketch, near, quiet, copy_input, beside=True):
    """Run torse on `input_path` and add its results to `doc` (see `run`). `near`
    returns the bounding box the pattern is placed beside (None: at the origin); it
    is called once torse has succeeded."""
    timings = {}
    clock = [time.time()]

    def lap(what):
        now = time.time()
        timings[what] = now - clock[0]
        clock[0] = now

    keep = outdir is not None
    out = os.path.abspath(outdir) if keep else os.path.join(work, "out")
    if keep:
        os.makedirs(out, exist_ok=True)
        if copy_input:
            shutil.copy(input_path, os.path.join(out, os.path.basename(input_path)))
    try:
        report = run_torse(torse, input_path, out, None, args)
        lap("torse")
    except Refused as r:
        if not quiet:
            show_report("torse refused %s; nothing was added:\n%s" % ("the selection" if copy_input else input_path, r.message), error=True)
        return {"status": "not developable", "message": r.message, "report": r.report, "outdir": out if keep else None}
    surface_shape = None
    if "step" in opts.outputs:
        surface_path = os.path.join(out, "surface.step")
        surface_shape = Part.read(surface_path)
        lap("read_step")
        if surface_shape.isNull() or not surface_shape.Faces:
            raise TorseError("%s holds no faces" % surface_path)
    faces = wires = bends = None
    if "dxf" in opts.outputs:
        dxf = read_dxf(os.path.join(out, "development.dxf"))
        faces, wires, bends = pattern_shapes(dxf)
        lap("pattern")
    near_bb = near() if near is not None else None
    files = out if keep else ""

    surf = None
    if surface_shape is not None:
        surf = doc.addObject("Part::Feature", name + "Surface")
        surf.Shape = surface_shape
        _add_props(surf, report, files)
        surf.Label = name + " surface"

    pat = sk = None
    if faces is not None:
        pat = doc.addObject("Part::Feature", name + "Pattern")
        pat.Shape = Part.makeCompound(faces + bends)
        pat.Label = name + " flat pattern"
        pat.addProperty("App::PropertyFloat", "AreaFlat", "Torse", "area of the flat pattern (mm^2)")
        pat.AreaFlat = sum(f.Area for f in faces)
        if surf is not None:
            pat.addProperty("App::PropertyLink", "Surface", "Torse", "the fitted surface this pattern unfolds")
            pat.Surface = surf
        else:
            # no surface feature (step left out of the outputs): the report's figures go here
            _add_props(pat, report, files, skip=("AreaFlat",))

        placement = App.Placement()
        if beside:
            model = near_bb if near_bb is not None and near_bb.isValid() else (surface_shape.BoundBox if surface_shape is not None else None)
            if model is not None:
                flat = _bbox(wires)
                gap = 0.1 * max(model.DiagonalLength, flat.DiagonalLength)
                placement.Base = App.Vector(model.XMax + gap - flat.XMin, model.YMin - flat.YMin, model.ZMin)
        pat.Placement = placement

        if sketch:
            import Sketcher  # noqa: F401 (registers Sketcher::SketchObject)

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
    if App.GuiUp and surf is not None:
        try:
            surf.ViewObject.ShapeColor = (0.45, 0.65, 0.95)
        except Exception:
            pass
    if not quiet:
        show_report(summary(report) + ("\n  files: " + out if keep else ""), title="torse fit")
    return {"status": report.get("status", "ok"), "report": report, "message": "", "outdir": out if keep else None, "surface": surf, "pattern": pat, "sketch": sk, "timings": timings}


def ask_options():
    """The options dialog, opened on the last choices (kept in the user parameters);
    the chosen options, remembered for the next time, or None when cancelled."""
    import torse_dialog

    group = App.ParamGet(PARAM_PATH)
    try:
        import FreeCADGui as Gui

        parent = Gui.getMainWindow()
    except Exception:
        parent = None
    opts = torse_dialog.ask_options(torse_options.load(group), parent, torse_options.load_fit_outputs(group))
    if opts is not None:
        torse_options.save(group, opts)
    return opts


def run_selection(torse=None, tolerance=None, options=None, ask=None):
    """GUI entry point: fit the current selection of the active document.

    `ask` (default: when the GUI is up and no options are given) opens the options
    dialog first; Cancel does nothing and returns None."""
    import FreeCADGui as Gui

    sel = Gui.Selection.getSelectionEx()
    if ask is None:
        ask = App.GuiUp and options is None
    if ask:
        if not sel:
            show_report("nothing selected: select faces, a solid or a mesh, then run TorseFit", error=True)
            return None
        options = ask_options()
        if options is None:
            return None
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
        res = run(App.ActiveDocument, sel, torse=torse, tolerance=tolerance, quiet=True, options=options)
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
        show_report(summary(res["report"]) + ("\n  files: " + res["outdir"] if res.get("outdir") else ""), title="torse fit")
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




def main_headless(env=None, argv=()):
    """`freecadcmd TorseFit.FCMacro` without a GUI; arguments from the environment.

    On a document:
    TORSE_FC_DOC       the document (.FCStd) to open
    TORSE_FC_SELECT    what to fit, e.g. "Cone:Face1;Bracket" (see parse_selection)
    TORSE_FC_SAVE      where to save the document with the results (default: in place)
    TORSE_FC_OUT       keep torse's files in this folder (optional)

    On a file, without a document:
    TORSE_FC_INPUT     a STEP, OBJ or glTF file, handed to torse as it is; its model
                       and the results go into a new document
    TORSE_FC_OUT       torse's files, and the document (result.FCStd), go here (required)
    TORSE_FC_SAVE      save the document there instead of TORSE_FC_OUT/result.FCStd

    Either way:
    TORSE_SHEET_METAL, TORSE_K_FACTOR, TORSE_TOLERANCE, TORSE_OUTPUTS
                       the options (see torse_options.from_env)
    TORSE              the torse binary (else the parameter or PATH)
    TORSE_FC_RESULT    write a JSON summary here (optional)

    `argv`: a file named on the command line (`freecadcmd TorseFit.FCMacro part.step`)
    stands for TORSE_FC_INPUT, or for TORSE_FC_DOC when it is a .FCStd.

    Returns the exit code: 0 fitted, 1 refused (not developable), 2 error (bad
    input, bad options, torse or FreeCAD failing).
    """
    env = os.environ if env is None else env
    result = {"status": "error"}
    code = 2
    try:
        opts = torse_options.from_env(env)
        path = env.get("TORSE_FC_DOC")
        inp = env.get("TORSE_FC_INPUT")
        named = [a for a in argv if a]
        if len(named) > 1:
            raise TorseError("one file on the command line, not %d (%s)" % (len(named), " ".join(named)))
        if named:
            if path or inp:
                raise TorseError("%s on the command line and %s in the environment: give one" % (named[0], "TORSE_FC_DOC" if path else "TORSE_FC_INPUT"))
            if named[0].lower().endswith(".fcstd"):
                path = named[0]
            else:
                inp = named[0]
        if path and inp:
            raise TorseError("set TORSE_FC_DOC (a document) or TORSE_FC_INPUT (a model file), not both")
        out = env.get("TORSE_FC_OUT") or None
        save = env.get("TORSE_FC_SAVE")
        if inp:
            if not out:
                raise TorseError("%s: set TORSE_FC_OUT, the folder for torse's files and the document result.FCStd" % inp)
            stem = os.path.splitext(os.path.basename(inp))[0]
            doc = App.newDocument(stem or "Torse")
            res = run_file(doc, inp, torse=env.get("TORSE") or None, options=opts, outdir=out)
            save = save or os.path.join(out, "result.FCStd")
        else:
            spec = env.get("TORSE_FC_SELECT", "")
            if not path or not spec:
                raise TorseError("set TORSE_FC_INPUT (a STEP, OBJ or glTF file), or TORSE_FC_DOC (a .FCStd file) and TORSE_FC_SELECT (e.g. \"Cone:Face1\")")
            if not os.path.isfile(path):
                raise TorseError("%s: no such document" % path)
            doc = App.openDocument(path)
            res = run(doc, parse_selection(doc, spec), torse=env.get("TORSE") or None, options=opts, outdir=out)
        result = {"status": res["status"], "message": res.get("message", ""), "outdir": res.get("outdir")}
        if res["status"] == "ok":
            result.update({k: res[k].Name for k in ("model", "surface", "pattern", "sketch") if res.get(k) is not None})
            if save:
                doc.saveAs(os.path.abspath(save))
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


def main_cli(argv):
    """A command line for a plain python3 that can import FreeCAD (freecadcmd takes
    every argument for a file to open, so there the environment is the interface):

        python3 torse_freecad.py part.step -o out --sheet-metal --k-factor 0.44

    The flags become main_headless's environment variables; returns its exit code."""
    import argparse

    p = argparse.ArgumentParser(prog="torse_freecad.py", description="Fit a STEP, OBJ or glTF file (or a selection of a .FCStd document) with torse and save the results as a FreeCAD document.")
    p.add_argument("input", help="a .step/.stp/.obj/.gltf/.glb file, or a .FCStd document with --select")
    p.add_argument("-o", "--output", help="folder for torse's files and result.FCStd (required for a model file)")
    p.add_argument("--select", help="with a .FCStd: what to fit, e.g. \"Cone:Face1;Bracket\"")
    p.add_argument("--save", help="where to save the document (default: OUTPUT/result.FCStd, or the .FCStd in place)")
    p.add_argument("--sheet-metal", action="store_true", help="develop each STEP solid as sheet metal")
    p.add_argument("--k-factor", help="K-factor of the neutral fibre, with --sheet-metal (default 0.5)")
    p.add_argument("--tolerance", help="fit tolerance in model units (default: torse's)")
    p.add_argument("--outputs", help="files to write: %s (default: all)" % ",".join(torse_options.OUTPUT_KINDS))
    p.add_argument("--torse", help="the torse binary (default: $TORSE, the FreeCAD parameter, PATH)")
    p.add_argument("--result", help="write a JSON summary here")
    a = p.parse_args(argv)
    # the command line alone decides: none of the environment's TORSE_* options leak in
    env = {k: v for k, v in os.environ.items() if not k.startswith("TORSE")}
    if a.torse or os.environ.get("TORSE"):
        env["TORSE"] = a.torse or os.environ["TORSE"]
    is_doc = a.input.lower().endswith(".fcstd")
    env["TORSE_FC_DOC" if is_doc else "TORSE_FC_INPUT"] = a.input
    for var, value in (
        ("TORSE_FC_OUT", a.output),
        ("TORSE_FC_SELECT", a.select),
        ("TORSE_FC_SAVE", a.save),
        ("TORSE_SHEET_METAL", "1" if a.sheet_metal else None),
        ("TORSE_K_FACTOR", a.k_factor),
        ("TORSE_TOLERANCE", a.tolerance),
        ("TORSE_OUTPUTS", a.outputs),
        ("TORSE_FC_RESULT", a.result),
    ):
        if value is not None:
            env[var] = value
    return main_headless(env)


if __name__ == "__main__":
    sys.exit(main_cli(sys.argv[1:]))
