"""The plan panel: the Plan button, the timeline (slider, play, step) and the current step."""

from __future__ import annotations

from . import state as st
from .seams import PanelHost
from .step_words import ACTION_WORDS, phase_words, step_number


def step_md(s: st.AppState) -> str:
    """The current step in words: index, primitive, fixture, arm, role, action, target."""
    if s.plan is None:
        if s.plan_problem:
            return f"**No plan**: {s.plan_problem}"
        return "No plan yet: press **Plan**."
    stp = s.current_step
    if stp is None:
        return "The plan has no steps."
    p = stp.pose
    reach = ""
    arm = s.arm_pose
    if arm is not None:
        reach = (
            "\n\narms: target reached"
            if arm.reached
            else f"\n\n**⚠ out of reach**: the {stp.arm} arm's IK misses this target by "
            f"{arm.position_error_m * 1000:.0f} mm"
        )
    elif s.plan is not None:
        reach = "\n\narms: solving the IK along the plan…"
    return (
        f"**{step_number(stp, len(s.plan.steps))}** · {phase_words(stp)}\n\n"
        f"**{stp.arm}** arm ({'leads' if stp.role == 'lead' else 'follows'}) at "
        f"**F{stp.fixture}** (route item {stp.item}) {ACTION_WORDS.get(stp.action, stp.action)}"
        "\n\n"
        f"target x = {p.x_m * 1000:.0f} mm, y = {p.y_m * 1000:.0f} mm, z = {p.z_m * 1000:.0f} mm, "
        f"yaw = {p.yaw_deg:.0f}° · {stp.speed_m_s:.2f} m/s{reach}{_predicted(s, stp.index)}"
    )


def _predicted(s: st.AppState, index: int) -> str:
    """What the rehearsal of this plan predicts at the timeline's step (nothing without one)."""
    pr = s.prediction
    if pr is None or pr.plan is not s.plan:
        return ""
    if pr.fail_step is None:
        return f"\n\n{pr.summary}"
    if index == pr.fail_step:
        return f"\n\n**⚠ rehearsal predicts the failure at this step**: {pr.reason}"
    if index > pr.fail_step:
        return f"\n\nrehearsal: not reached (predicted to fail at step {pr.fail_step})"
    return f"\n\nrehearsal: runs (predicted to fail later, at step {pr.fail_step})"


class PlanPanel:
    def __init__(self, app: PanelHost) -> None:
        gui = app.server.gui
        self.app = app
        with gui.add_folder("Plan preview"):
            self.plan = gui.add_button("Plan", color="blue")
            self.summary = gui.add_markdown("")
            self.slider = gui.add_slider(
                "Step", min=0, max=1, step=1, initial_value=0, disabled=True
            )
            self.prev = gui.add_button("◀ Step back", disabled=True)
            self.next = gui.add_button("Step forward ▶", disabled=True)
            self.playing = gui.add_checkbox("Play", False, disabled=True)
            self.rate = gui.add_slider(
                "Steps per second", min=0.5, max=10.0, step=0.5, initial_value=2.0
            )
            self.current = gui.add_markdown("")
        app.on_gui(self.plan, lambda e: st.RequestPlan(client_id=e))
        app.on_gui(self.slider, lambda e: st.SetStep(int(self.slider.value), client_id=e))
        app.on_gui(self.prev, lambda e: st.StepBy(-1, client_id=e))
        app.on_gui(self.next, lambda e: st.StepBy(1, client_id=e))
        app.on_gui(self.playing, lambda e: st.SetPlaying(bool(self.playing.value), client_id=e))

    @property
    def steps_per_s(self) -> float:
        return float(self.rate.value)

    def sync(self, s: st.AppState) -> None:
        n = 0 if s.plan is None else len(s.plan.steps)
        has = n > 0
        self.plan.disabled = s.route is None
        # A one-step slider needs max > min in the browser; pin it at 1 and disable it.
        new_max = max(n - 1, 1)
        if self.slider.max != new_max:
            self.slider.max = new_max
        self.slider.disabled = n < 2
        self.app.set_widget(self.slider, s.step_index)
        self.prev.disabled = not has or s.step_index <= 0
        self.next.disabled = not has or s.step_index >= n - 1
        self.playing.disabled = not has
        self.app.set_widget(self.playing, s.playing)
        if s.plan is None:
            self.summary.content = ""
        else:
            arms = {a: sum(1 for x in s.plan.steps if x.arm == a) for a in ("left", "right")}
            notes = "".join(f"\n\n_{note}_" for note in s.plan.notes)
            tr = s.arm_trajectory
            if tr is not None and tr.plan is s.plan:
                bad = tr.unreached
                notes += (
                    "\n\nEvery target is within the arms' reach."
                    if not bad
                    else f"\n\n**⚠ {len(bad)} step(s) out of reach**: "
                    + ", ".join(str(k) for k in bad[:12])
                    + ("…" if len(bad) > 12 else "")
                )
            self.summary.content = (
                f"{n} steps ({s.plan.planner}): left {arms['left']} "
                f"(<span style='color:#286ee8'>blue</span>), right {arms['right']} "
                f"(<span style='color:#eb4632'>red</span>){notes}"
            )
        text = step_md(s)
        if s.trace_problem:
            text += f"\n\n_Cable not traced ({s.trace_problem}); the plan assumes the default lay._"
        elif s.trace is not None:
            text += f"\n\n_Cable traced from the photo: {s.trace.status}._"
        self.current.content = text
