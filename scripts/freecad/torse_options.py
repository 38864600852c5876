# The options of a torse run from FreeCAD, and their mapping to `torse fit` flags.
#
# Kept apart from the dialog (torse_dialog.py) and from the document logic
# (torse_freecad.py), and free of FreeCAD imports, so that the mapping and its
# validation run (and are tested) under plain python3.
#
#     from torse_options import TorseOptions, torse_args
#     torse_args(TorseOptions(sheet_metal=True, k_factor=0.44))
#     # -> ['--sheet-metal', '--k-factor', '0.44']  (sheet metal's outputs are fixed)
#     torse_args(TorseOptions(tolerance=0.01, outputs=("step", "dxf")))
#     # -> ['--tolerance', '0.01', '--outputs', 'step,dxf']

import math
from dataclasses import dataclass, replace

# The files `torse fit --outputs` can write besides report.json, in the order torse
# lists them. FreeCAD's features are built from two of them: the surface feature
# from surface.step ("step"), the flat pattern and its sketch from development.dxf
# ("dxf").
OUTPUT_KINDS = ("step", "dxf", "svg", "html", "glb", "obj")
FEATURE_OUTPUTS = ("step", "dxf")
# What the macro has `torse fit --sheet-metal` write: its whole set (torse makes no
# glb or obj for sheet metal; the macro always asks for the rest, which the features
# and the pattern's sketch are read from).
SHEET_METAL_OUTPUTS = ("step", "dxf", "svg", "html")

# FreeCAD parameter group holding the last choices of the dialog.
PARAM_PATH = "User parameter:BaseApp/Preferences/Mod/Torse"


@dataclass
class TorseOptions:
    """What the dialog asks and what the headless route reads from the environment.

    sheet_metal  develop each STEP solid as sheet metal (--sheet-metal) instead of
                 fitting its faces
    k_factor     neutral-fibre position (0..1 of the thickness from the inner skin),
                 used with sheet_metal only
    tolerance    fit tolerance in model units; None leaves torse's default (2e-4 of
                 the bounding-box diagonal)
    outputs      the files torse writes (see OUTPUT_KINDS); None (or all of them)
                 for torse's default: all, or with sheet_metal its fixed set
                 SHEET_METAL_OUTPUTS, which torse writes whatever is asked (so only
                 those may be asked for, and all of them are loaded)
    folder       where torse's files are kept; "" keeps them only while the results
                 are loaded into the document
    """

    sheet_metal: bool = False
    k_factor: float = 0.5
    tolerance: float = None
    outputs: tuple = None
    folder: str = ""

    def validated(self):
        """A normalised copy (outputs in torse's order, numbers as floats); raises
        ValueError naming the option and the problem."""
        k = _number("K-factor", self.k_factor)
        if not 0.0 <= k <= 1.0:
            raise ValueError("K-factor %r is outside [0, 1]: it is the fraction of the thickness from the inner skin to the neutral fibre" % (self.k_factor,))
        tol = None
        if self.tolerance is not None and self.tolerance != "":
            tol = _number("tolerance", self.tolerance)
            if not tol > 0.0:
                raise ValueError("tolerance %r is not positive: give a distance in model units, or leave it empty for torse's default" % (self.tolerance,))
        if self.sheet_metal:
            asked = parse_outputs(self.outputs if self.outputs is not None else SHEET_METAL_OUTPUTS, need_feature=False)
            if asked == OUTPUT_KINDS:  # "everything": what sheet metal writes
                asked = SHEET_METAL_OUTPUTS
            other = [o for o in asked if o not in SHEET_METAL_OUTPUTS]
            if other:
                raise ValueError("outputs %s: with sheet metal torse writes %s only" % (",".join(other), ", ".join(SHEET_METAL_OUTPUTS)))
            outputs = SHEET_METAL_OUTPUTS
        else:
            outputs = parse_outputs(self.outputs if self.outputs is not None else OUTPUT_KINDS)
        return replace(self, sheet_metal=bool(self.sheet_metal), k_factor=k, tolerance=tol, outputs=outputs, folder=self.folder or "")


def _number(what, value):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError("%s %r is not a number" % (what, value))
    if not math.isfinite(x):
        raise ValueError("%s %r is not a finite number" % (what, value))
    return x


def parse_outputs(outputs, need_feature=True):
    """Output kinds from a comma-separated string or a sequence, in torse's order;
    raises ValueError on an unknown kind, or (`need_feature`) when neither step nor
    dxf is asked for (the document would get nothing)."""
    if isinstance(outputs, str):
        outputs = outputs.split(",")
    wanted = set()
    for o in outputs:
        o = o.strip().lower()
        if not o:
            continue
        if o not in OUTPUT_KINDS:
            raise ValueError("output %r is not one torse writes: choose among %s" % (o, ", ".join(OUTPUT_KINDS)))
        wanted.add(o)
    if need_feature and not wanted & set(FEATURE_OUTPUTS):
        raise ValueError("outputs %s: choose step or dxf (or both), the FreeCAD features are built from surface.step and development.dxf" % (",".join(sorted(wanted)) or "(none)"))
    return tuple(o for o in OUTPUT_KINDS if o in wanted)


def _fmt(x):
    # repr keeps every digit of a float, and torse parses Python's forms (1e-05)
    return repr(float(x))


def torse_args(options):
    """The `torse fit` flags for `options` (a TorseOptions, or a dict of its fields).
    Validates first: raises ValueError on a K-factor outside [0, 1], a tolerance that
    is not positive, or unknown outputs."""
    if isinstance(options, dict):
        options = TorseOptions(**options)
    o = options.validated()
    args = []
    if o.sheet_metal:
        # torse's K-factor applies to sheet metal only; without it the flag is left out
        args += ["--sheet-metal", "--k-factor", _fmt(o.k_factor)]
    if o.tolerance is not None:
        args += ["--tolerance", _fmt(o.tolerance)]
    if not o.sheet_metal and o.outputs != OUTPUT_KINDS:
        # all kinds is torse's default: the flag is only needed to leave some out
        # (with --sheet-metal the macro takes torse's whole set: no flag needed)
        args += ["--outputs", ",".join(o.outputs)]
    return args


# ------------------------------------------------------------------ environment

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("", "0", "false", "no", "off")


def _flag(env, name):
    v = env.get(name, "").strip().lower()
    if v in _TRUE:
        return True
    if v in _FALSE:
        return False
    raise ValueError("%s=%r: use 1 or 0 (also true/false, yes/no, on/off)" % (name, env.get(name)))


def from_env(env):
    """Options from the environment of a headless run:

    TORSE_SHEET_METAL  1 to develop STEP solids as sheet metal (default 0)
    TORSE_K_FACTOR     the K-factor, with TORSE_SHEET_METAL=1 (default 0.5)
    TORSE_TOLERANCE    the fit tolerance in model units (default: torse's)
    TORSE_OUTPUTS      comma-separated files to write (default: all of OUTPUT_KINDS;
                       with sheet metal torse's fixed set, SHEET_METAL_OUTPUTS)

    Raises ValueError naming the variable when a value cannot be used."""
    sheet = _flag(env, "TORSE_SHEET_METAL")
    k = env.get("TORSE_K_FACTOR", "").strip()
    if k and not sheet:
        raise ValueError("TORSE_K_FACTOR=%s applies to sheet metal only: set TORSE_SHEET_METAL=1 as well" % k)
    tol = env.get("TORSE_TOLERANCE", "").strip()
    outs = env.get("TORSE_OUTPUTS", "").strip()
    o = TorseOptions(sheet_metal=sheet, k_factor=k or 0.5, tolerance=tol or None, outputs=outs or None)
    try:
        return o.validated()
    except ValueError as e:
        names = {"K-factor": "TORSE_K_FACTOR", "tolerance": "TORSE_TOLERANCE", "output": "TORSE_OUTPUTS"}
        var = next((v for w, v in names.items() if str(e).startswith(w)), None)
        raise ValueError("%s: %s" % (var, e) if var else str(e))


# ------------------------------------------------------------------ parameters


def load(group):
    """The last choices, from a FreeCAD parameter group (App.ParamGet(PARAM_PATH));
    the defaults where nothing was saved or what was saved no longer validates."""
    d = TorseOptions()
    try:
        tol = group.GetString("Tolerance", "").strip()
        sheet = group.GetBool("SheetMetal", d.sheet_metal)
        # the stored outputs are the fit's (see save): sheet metal has its own
        outs = "" if sheet else group.GetString("Outputs", "")
        o = TorseOptions(
            sheet_metal=sheet,
            k_factor=group.GetFloat("KFactor", d.k_factor),
            tolerance=tol or None,
            outputs=outs or None,
            folder=group.GetString("OutputFolder", ""),
        )
        return o.validated()
    except (ValueError, AttributeError):
        return d.validated()


def load_fit_outputs(group):
    """The outputs last chosen for a fit, kept while sheet-metal runs came since (the
    dialog shows them on switching to the fit mode)."""
    try:
        return parse_outputs(group.GetString("Outputs", "") or OUTPUT_KINDS)
    except (ValueError, AttributeError):
        return OUTPUT_KINDS


def save(group, options):
    """Remember `options` in the parameter group for the next run."""
    o = options.validated()
    group.SetBool("SheetMetal", o.sheet_metal)
    group.SetFloat("KFactor", o.k_factor)
    group.SetString("Tolerance", "" if o.tolerance is None else _fmt(o.tolerance))
    if not o.sheet_metal:
        # sheet metal's outputs are torse's fixed set, not a choice: the fit mode's
        # choice stays for the next fit
        group.SetString("Outputs", ",".join(o.outputs))
    group.SetString("OutputFolder", o.folder)
