# The options dialog of the TorseFit macro: mode (fit surface / sheet metal),
# K-factor, tolerance, the files to write and where to keep them.
#
# Only the widgets live here; what the choices mean (validation, torse flags) is
# torse_options.py, so that it is testable without a GUI.
#
#     import torse_dialog, torse_options
#     opts = torse_dialog.ask_options(torse_options.TorseOptions())  # None on Cancel

try:  # FreeCAD's PySide shim (0.20): QtGui carries the widget classes too
    from PySide import QtCore, QtGui

    QtWidgets = QtGui
except ImportError:  # plain PySide2
    from PySide2 import QtCore, QtWidgets

from torse_options import OUTPUT_KINDS, SHEET_METAL_OUTPUTS, TorseOptions

_OUTPUT_HELP = {
    "step": "surface.step: the fitted surface (the document's surface feature)",
    "dxf": "development.dxf: the flat pattern (the document's pattern and sketch)",
    "svg": "development.svg: the flat pattern as a drawing",
    "html": "report.html: the report with a 3D view",
    "glb": "surface.glb: the surface as glTF",
    "obj": "surface.obj: the surface mesh, developed coordinates as texture",
}


def warn(parent, text):
    QtWidgets.QMessageBox.warning(parent, "torse fit", text)


class OptionsDialog(QtWidgets.QDialog):
    def __init__(self, initial=None, parent=None, fit_outputs=None):
        QtWidgets.QDialog.__init__(self, parent)
        self.setWindowTitle("torse fit")
        initial = initial or TorseOptions()
        self.options = None
        form = QtWidgets.QFormLayout()

        self.fit = QtWidgets.QRadioButton("Fit surface")
        self.fit.setToolTip("fit exactly developable surfaces to the faces or the mesh")
        self.sheet = QtWidgets.QRadioButton("Sheet metal")
        self.sheet.setToolTip("develop each STEP solid as a sheet-metal part of constant thickness (bend allowances by the K-factor)")
        mode = QtWidgets.QHBoxLayout()
        mode.addWidget(self.fit)
        mode.addWidget(self.sheet)
        form.addRow("Mode", mode)

        self.k = QtWidgets.QDoubleSpinBox()
        self.k.setRange(0.0, 1.0)
        self.k.setDecimals(3)
        self.k.setSingleStep(0.01)
        self.k.setToolTip("fraction of the thickness from the inner skin of each bend to the neutral fibre")
        form.addRow("K-factor", self.k)

        self.tol = QtWidgets.QLineEdit()
        self.tol.setPlaceholderText("torse's default (2e-4 of the diagonal)")
        self.tol.setToolTip("largest allowed point-to-surface distance, in model units; empty for torse's default")
        form.addRow("Tolerance", self.tol)

        self.outputs = {}
        grid = QtWidgets.QGridLayout()
        for i, kind in enumerate(OUTPUT_KINDS):
            cb = QtWidgets.QCheckBox(kind)
            cb.setToolTip(_OUTPUT_HELP[kind])
            grid.addWidget(cb, i // 3, i % 3)
            self.outputs[kind] = cb
        form.addRow("Outputs", grid)

        self.folder = QtWidgets.QLineEdit()
        self.folder.setPlaceholderText("not kept (only the document's features)")
        self.folder.setToolTip("folder where torse's files and report are kept; empty: they are removed once loaded")
        browse = QtWidgets.QPushButton("...")
        browse.clicked.connect(self._browse)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.folder)
        row.addWidget(browse)
        form.addRow("Output folder", row)

        buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        layout = QtWidgets.QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(buttons)

        self._fit_outputs = set(OUTPUT_KINDS)
        self.sheet.toggled.connect(self._mode_changed)
        self.set_options(initial, fit_outputs)

    def _mode_changed(self, sheet):
        # K only means something for sheet metal, and sheet metal's outputs are
        # torse's fixed set: shown, not chosen; the fit mode's choice comes back
        self.k.setEnabled(sheet)
        if sheet:
            self._fit_outputs = {k for k, cb in self.outputs.items() if cb.isChecked()}
        for kind, cb in self.outputs.items():
            cb.setEnabled(not sheet)
            cb.setChecked(kind in SHEET_METAL_OUTPUTS if sheet else kind in self._fit_outputs)

    def set_options(self, o, fit_outputs=None):
        """Show `o`; for sheet metal, `fit_outputs` are the outputs the fit mode
        shows when switched to (default: all)."""
        o = o.validated()
        self._fit_outputs = set(o.outputs) if not o.sheet_metal else set(fit_outputs or OUTPUT_KINDS)
        self.fit.setChecked(True)
        self._mode_changed(False)  # the fit mode's outputs, choosable
        if o.sheet_metal:
            self.sheet.setChecked(True)  # keeps them aside and shows sheet metal's
        self.k.setValue(float(o.k_factor))
        self.tol.setText("" if o.tolerance is None else repr(float(o.tolerance)))
        self.folder.setText(o.folder or "")

    def current(self):
        """The widgets' choices, validated (raises ValueError)."""
        sheet = self.sheet.isChecked()
        return TorseOptions(
            sheet_metal=sheet,
            k_factor=self.k.value(),
            tolerance=self.tol.text().strip() or None,
            outputs=None if sheet else tuple(k for k, cb in self.outputs.items() if cb.isChecked()),
            folder=self.folder.text().strip(),
        ).validated()

    def accept(self):
        try:
            o = self.current()
        except ValueError as e:
            # the dialog stays open on the offending choice
            warn(self, str(e))
            return
        self.options = o
        QtWidgets.QDialog.accept(self)

    def _browse(self):
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Output folder", self.folder.text())
        if d:
            self.folder.setText(d)


def ask_options(initial=None, parent=None, fit_outputs=None):
    """Show the dialog; the chosen TorseOptions, or None when cancelled."""
    dlg = OptionsDialog(initial, parent, fit_outputs)
    if dlg.exec_() == QtWidgets.QDialog.Accepted:
        return dlg.options
    return None
