"""The calibration panel: detect the photo's hole grid without clicks, or click ≥ 4 holes
on the raw photo and enter their (i, j); see the fit (its reprojection error, and green
dots where it puts every hole) and apply it."""

from __future__ import annotations

from . import state as st
from .seams import PanelHost


def calibration_md(s: st.AppState) -> str:
    lines: list[str] = []
    if s.calib_pending_uv is not None:
        u, v = s.calib_pending_uv
        lines.append(
            f"Clicked pixel ({u:.0f}, {v:.0f}): enter its hole (i, j) and press **Add point**."
        )
    elif s.mode == "calibrate":
        lines.append("Press **Detect grid**, or click a hole in the photo.")
    for k, p in enumerate(s.calib_points, start=1):
        lines.append(
            f"{k}. hole ({p.hole[0]}, {p.hole[1]}) ↔ pixel ({p.uv_px[0]:.0f}, {p.uv_px[1]:.0f})"
        )
    fit = s.calib_fit
    if fit is not None and fit.source == "grid":
        lines.append(
            f"\n**Grid detected: {fit.n_points} holes, RMS reprojection error "
            f"{fit.rms_px:.2f} px.** The green dots are where it puts every hole: if they "
            "sit on the photo's holes, press **Apply calibration**."
        )
    elif fit is not None:
        lines.append(f"\n**RMS reprojection error: {fit.rms_px:.2f} px** ({fit.n_points} points)")
        if fit.mirrored:
            lines.append("⚠ the fit mirrors the board: are i (column) and j (row) swapped?")
    elif s.calib_problem is not None:
        lines.append(f"\n✘ {s.calib_problem}")
    elif len(s.calib_points) < 4:
        lines.append(f"\n{len(s.calib_points)} of at least 4 points.")
    if s.board.camera is not None and s.board.camera.reprojection_error_px is not None:
        lines.append(f"\nCurrent calibration: {s.board.camera.reprojection_error_px:.2f} px RMS")
    return "\n\n".join(lines)


class CalibrationPanel:
    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Photo calibration", expand_by_default=False):
            self.mode = gui.add_button("Calibrate photo")
            self.detect = gui.add_button(
                "Detect grid", hint="Find the board's hole grid in the photo (no clicks)"
            )
            self.i = gui.add_number("Hole i (column)", 1, min=1, step=1)
            self.j = gui.add_number("Hole j (row)", 1, min=1, step=1)
            self.add = gui.add_button("Add point")
            self.remove = gui.add_button("Remove last point")
            self.apply = gui.add_button("Apply calibration", color="green")
            self.info = gui.add_markdown("")
        app.on_gui(self.mode, self._toggle)
        app.on_gui(
            self.add,
            lambda e: st.AddCalibPoint((int(self.i.value), int(self.j.value)), client_id=e),
        )
        app.on_gui(self.remove, lambda e: st.RemoveCalibPoint(client_id=e))
        app.on_gui(self.apply, lambda e: st.ApplyCalibration(client_id=e))
        app.on_gui(self.detect, lambda e: st.DetectGrid(client_id=e))

    def _toggle(self, cid: int | None) -> st.Intent:
        mode: st.Mode = "annotate" if self.app.state.mode == "calibrate" else "calibrate"
        return st.SetMode(mode, client_id=cid)

    def sync(self, s: st.AppState) -> None:
        self.mode.label = "Back to fixtures" if s.mode == "calibrate" else "Calibrate photo"
        self.mode.disabled = s.photo is None
        self.detect.disabled = s.photo is None
        calibrating = s.mode == "calibrate"
        for w in (self.i, self.j, self.add, self.remove):
            w.disabled = not calibrating
        self.i.max = s.board.grid.nx
        self.j.max = s.board.grid.ny
        self.apply.disabled = s.calib_fit is None
        self.info.content = (
            calibration_md(s) if (calibrating or s.board.camera) else "No photo loaded."
        )
