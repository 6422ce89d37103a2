"""Dependencies point one way (README, "Layout"): each layer, imported alone in a fresh
interpreter, loads none of the layers above it nor the heavy libraries it must not need."""

from __future__ import annotations

import subprocess
import sys

import pytest

LAYERS = {
    # module imported: packages it must not load
    "craft_ui.board": [
        "craft_ui.planner",
        "craft_ui.annotate",
        "craft_ui.robot",
        "mujoco",
        "viser",
        "torch",
    ],
    "craft_ui.planner": [
        "craft_ui.annotate",
        "craft_ui.robot",
        "craft_ui.app",
        "mujoco",
        "viser",
        "torch",
    ],
    "craft_ui.annotate": [
        "craft_ui.planner",
        "craft_ui.robot",
        "craft_ui.app",
        "mujoco",
        "viser",
        "torch",
    ],
    "craft_ui.annotate.cli": ["craft_ui.robot", "craft_ui.app", "mujoco", "viser", "torch"],
    "craft_ui.robot": ["craft_ui.annotate", "craft_ui.app", "craft_ui.bench", "viser", "torch"],
    "craft_ui.robot.sim": ["craft_ui.annotate", "craft_ui.app", "craft_ui.bench", "viser", "torch"],
}


@pytest.mark.parametrize("module", sorted(LAYERS))
def test_a_layer_imports_nothing_above_it(module: str) -> None:
    forbidden = LAYERS[module]
    code = (
        f"import sys, {module}\n"
        f"bad = [m for m in {forbidden!r} if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", f"{module} loads {out.stdout.strip()}"
