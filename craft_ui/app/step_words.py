"""A plan step in the operator's words, and its one number: ``Step.index`` (from 0), the
number the execution log, the plan JSON, the timeline slider and the 3D label all use."""

from __future__ import annotations

from craft_ui.planner import Step

PHASE_WORDS: dict[str, str] = {
    "G0": "takes the cable near the connector",
    "GF": "holds the cable by the connector",
    "G1": "takes up slack and lifts the cable",
    "G2": "carries the cable past the fixture",
    "G3": "overshoots the fixture",
    "G4": "lowers the cable against the fixture",
    "G5": "wraps the cable round the fixture",
    "Gt3": "second arm takes the cable",
    "Gt4": "second arm holds the cable taut",
    "insert": "presses the cable into the clip",
    "release": "lets go of the cable",
    "pull": "pulls the cable tight",
    "fetch": "fetches the cable's free end",
    "end": "brings the free end in",
}
"""The paper's phase labels (G0 … G5, G̃3 written Gt3, …) in words."""

ACTION_WORDS: dict[str, str] = {
    "move": "moves (cable follows)",
    "cage": "closes loosely (cable slides)",
    "grip": "grips the cable",
    "release": "opens",
    "slide": "slides along the cable",
}


def phase_words(step: Step) -> str:
    """What the step is for, in words (the phase tag itself where it has none)."""
    return PHASE_WORDS.get(step.phase, step.phase)


def step_number(step: Step, n_steps: int) -> str:
    """``Step k of 0–(n-1)``: the plan's own index, as the log and the JSON give it."""
    return f"Step {step.index} of 0–{n_steps - 1}"


def step_label(step: Step) -> str:
    """The 3D label of the current step: its number, the arm, and what it does."""
    return f"{step.index}: {step.arm} arm {phase_words(step)}"
