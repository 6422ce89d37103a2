"""Numerical settings of the simulation and its error type."""

from __future__ import annotations

import dataclasses

from craft_ui.errors import CraftError, ParamError


class SimError(CraftError):
    """The simulation cannot be built or run as asked (the message says what to change)."""


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Numerical settings of the simulation (defaults tuned in notes/mujoco.md §1.5).

    Attributes:
        timestep_s: physics step. 2 ms keeps edge strain ≤ 3 % and peg penetration ≈ 1 mm.
        segment_m: cable element length (2 cm: about 2.5× faster than 1 cm, same routing).
        young_pa: Young's modulus of the cable (EI = E·π·r⁴/4).
        cable_mass_kg_m: linear density of the cable.
        friction: cable–board and cable–fixture sliding friction.
        settle_s: simulated time the laid cable is left to settle when the scene is built.
        control_period_s: how often IK and the motion profile update the arm targets.
        gripper_friction_scale: factor on the gripper kind's jaw friction.
    """

    timestep_s: float = 0.002
    segment_m: float = 0.02
    young_pa: float = 5e6
    cable_mass_kg_m: float = 0.03
    friction: float = 0.5
    settle_s: float = 0.8
    control_period_s: float = 0.01
    gripper_friction_scale: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0005 <= self.timestep_s <= 0.005:
            raise ParamError(
                f"timestep_s = {self.timestep_s:g} is out of range; valid range [0.0005, 0.005]"
            )
        if not 0.005 <= self.segment_m <= 0.05:
            raise ParamError(
                f"segment_m = {self.segment_m:g} is out of range; valid range [0.005, 0.05]"
            )
        if not 0.1 <= self.gripper_friction_scale <= 10.0:
            raise ParamError(
                f"gripper_friction_scale = {self.gripper_friction_scale:g} is out of range; "
                "valid range [0.1, 10]"
            )
        ratio = self.control_period_s / self.timestep_s
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ParamError("control_period_s must be a whole multiple of timestep_s")

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period_s / self.timestep_s)
