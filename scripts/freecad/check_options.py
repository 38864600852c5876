# The options of the FreeCAD integration without FreeCAD: run by a plain python3,
#
#     python3 scripts/freecad/check_options.py
#
# it prints, as JSON, what torse_options makes of a set of choices (the `torse fit`
# flags, or the error message), of environments of a headless run, of a parameter
# round trip through a stand-in for FreeCAD's parameter group, and what package.xml
# holds as xml.etree parses it. tests/freecad.rs asserts on that.

import json
import os
import sys
import xml.etree.ElementTree as ET

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import torse_options as t  # noqa: E402

# name -> TorseOptions fields
CASES = {
    "default": {},
    "sheet_metal_k044": {"sheet_metal": True, "k_factor": 0.44},
    "sheet_metal_default_k": {"sheet_metal": True},
    "sheet_metal_k0": {"sheet_metal": True, "k_factor": 0},
    "sheet_metal_k1": {"sheet_metal": True, "k_factor": 1},
    "sheet_metal_k_string": {"sheet_metal": True, "k_factor": "0.33"},
    "sheet_metal_outputs_subset": {"sheet_metal": True, "outputs": "dxf"},
    "fit_k_ignored": {"k_factor": 0.44},
    "tolerance": {"tolerance": 0.05},
    "tolerance_small": {"tolerance": 1e-5},
    "tolerance_text": {"tolerance": "2.5e-3"},
    "tolerance_empty": {"tolerance": ""},
    "outputs_step_dxf": {"outputs": ("dxf", "step")},
    "outputs_text": {"outputs": " SVG, dxf "},
    "outputs_all": {"outputs": t.OUTPUT_KINDS},
    "everything": {"sheet_metal": True, "k_factor": 0.47, "tolerance": 0.01},
    # each of these must raise ValueError
    "bad_k_high": {"sheet_metal": True, "k_factor": 1.2},
    "bad_k_negative": {"sheet_metal": True, "k_factor": -0.1},
    "bad_k_text": {"sheet_metal": True, "k_factor": "half"},
    "bad_k_nan": {"sheet_metal": True, "k_factor": float("nan")},
    "bad_k_fit_mode": {"k_factor": 2.0},
    "bad_tolerance_zero": {"tolerance": 0},
    "bad_tolerance_negative": {"tolerance": -0.1},
    "bad_tolerance_text": {"tolerance": "fine"},
    "bad_tolerance_inf": {"tolerance": float("inf")},
    "bad_outputs_unknown": {"outputs": "step,pdf"},
    "bad_outputs_no_feature": {"outputs": "svg,html"},
    "bad_outputs_none": {"outputs": ()},
    "bad_sheet_metal_glb": {"sheet_metal": True, "outputs": "step,glb"},
}

ENVS = {
    "empty": {},
    "sheet_metal": {"TORSE_SHEET_METAL": "1", "TORSE_K_FACTOR": "0.47", "TORSE_OUTPUTS": "step,dxf"},
    "sheet_metal_yes": {"TORSE_SHEET_METAL": "yes"},
    "fit": {"TORSE_SHEET_METAL": "0", "TORSE_TOLERANCE": "0.02", "TORSE_OUTPUTS": "step,dxf"},
    "bad_flag": {"TORSE_SHEET_METAL": "maybe"},
    "bad_k": {"TORSE_SHEET_METAL": "1", "TORSE_K_FACTOR": "1.5"},
    "bad_k_without_sheet_metal": {"TORSE_K_FACTOR": "0.44"},
    "bad_tolerance": {"TORSE_TOLERANCE": "-1"},
    "bad_outputs": {"TORSE_OUTPUTS": "dwg"},
}


def outcome(f):
    try:
        return {"ok": True, "value": f()}
    except ValueError as e:
        return {"ok": False, "error": str(e)}
    except Exception as e:  # anything but ValueError is a defect of the mapping
        return {"ok": False, "error": str(e), "unexpected": type(e).__name__}


class Group:
    """A stand-in for FreeCAD's ParameterGrp: typed values by name, with defaults."""

    def __init__(self):
        self.values = {}

    def _get(self, kind, name, default):
        return self.values.get((kind, name), default)

    def GetBool(self, name, default=False):
        return self._get("bool", name, default)

    def GetFloat(self, name, default=0.0):
        return self._get("float", name, default)

    def GetString(self, name, default=""):
        return self._get("string", name, default)

    def SetBool(self, name, v):
        self.values[("bool", name)] = bool(v)

    def SetFloat(self, name, v):
        self.values[("float", name)] = float(v)

    def SetString(self, name, v):
        self.values[("string", name)] = str(v)


def params():
    out = {}
    g = Group()
    out["fresh"] = t.load(g).__dict__
    t.save(g, t.TorseOptions(tolerance=0.02, outputs=("step", "dxf", "obj"), folder="/tmp/x"))
    out["fit_saved"] = t.load(g).__dict__
    # a sheet-metal run keeps the fit mode's outputs
    t.save(g, t.TorseOptions(sheet_metal=True, k_factor=0.44))
    out["sheet_metal_saved"] = t.load(g).__dict__
    stored = g.GetString("Outputs")
    fit_outputs = list(t.load_fit_outputs(g))
    g.SetFloat("KFactor", 7.0)  # edited by hand to something invalid: defaults
    out["invalid_saved"] = t.load(g).__dict__
    out = {k: dict(v, outputs=list(v["outputs"])) for k, v in out.items()}
    out["outputs_kept_by_sheet_metal"] = stored
    out["fit_outputs_after_sheet_metal"] = fit_outputs
    return out


def package():
    path = os.path.join(HERE, "package.xml")
    ns = {"p": "https://wiki.freecad.org/Package_Metadata"}
    root = ET.parse(path).getroot()
    text = lambda e: (e.text or "").strip() if e is not None else None  # noqa: E731
    macros = root.findall("p:content/p:macro", ns)
    return {
        "tag": root.tag,
        "format": root.get("format"),
        "name": text(root.find("p:name", ns)),
        "description": text(root.find("p:description", ns)),
        "version": text(root.find("p:version", ns)),
        "maintainers": [{"name": text(m), "email": m.get("email")} for m in root.findall("p:maintainer", ns)],
        "licenses": [text(x) for x in root.findall("p:license", ns)],
        "urls": [{"type": u.get("type"), "url": text(u)} for u in root.findall("p:url", ns)],
        "macros": [{"name": text(m.find("p:name", ns)), "files": [text(f) for f in m.findall("p:file", ns)]} for m in macros],
        "folder": HERE,
    }


def macro_header():
    """The macro's __Title__/__Version__/__Files__ as FreeCAD's macro list reads them."""
    out = {}
    with open(os.path.join(HERE, "TorseFit.FCMacro"), encoding="utf-8") as f:
        for line in f:
            for key in ("__Title__", "__Version__", "__Files__"):
                if line.startswith(key):
                    out[key] = line.split("=", 1)[1].strip().strip("\"'")
    return out


def main():
    result = {
        "args": {name: outcome(lambda c=c: t.torse_args(c)) for name, c in CASES.items()},
        "args_from_dataclass": outcome(lambda: t.torse_args(t.TorseOptions(sheet_metal=True, k_factor=0.44, tolerance=0.01))),
        "env": {name: outcome(lambda e=e: (lambda o: dict(o.__dict__, outputs=list(o.outputs), args=t.torse_args(o)))(t.from_env(e))) for name, e in ENVS.items()},
        "params": outcome(params),
        "package": outcome(package),
        "macro": macro_header(),
        "output_kinds": list(t.OUTPUT_KINDS),
        "sheet_metal_outputs": list(t.SHEET_METAL_OUTPUTS),
        "python": sys.version.split()[0],
    }
    json.dump(result, sys.stdout, indent=1)
    sys.stdout.write("\n")


main()
