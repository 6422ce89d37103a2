"""Table I of the paper as one object: :class:`PlannerParams`.

h and r (fixture height and peg radius) and φ (U-clip orientation) come from the board's
fixtures, not from here. Defaults are the values that routed every tested case in
simulation (notes/primitive.md §4), except μ (below); the ranges are the paper's (λ∈(0,1),
ω>1, μ>1, σ>1, α>1, β>1, m>1, 0<τ<1) closed off at practical upper bounds.

μ = 3 rather than the single-peg study's 2: on the static boards (``craft-ui sim``, seed 0)
μ = 3 routed 18 of the 41 fixtures against 17 at μ = 2, and fully routed tier2_zigzag (4/4,
against 3/4) and routed tier3_mixed's U-clip (3/6, against 2/6), at a cost on tier3_loop
(2/5, against 3/5); tier 1, demo_tier2, tier4_spiral and tier4_long were unchanged.
μ = 2.5 was no better than μ = 2 on tier2_zigzag and worse on tier3_loop.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from craft_ui.errors import ParamError

_INF = math.inf


@dataclasses.dataclass(frozen=True)
class ParamRange:
    """An interval for one parameter; ``open_low``/``open_high`` exclude the bound."""

    low: float
    high: float
    open_low: bool = True
    open_high: bool = True

    def contains(self, value: float) -> bool:
        lo_ok = value > self.low if self.open_low else value >= self.low
        hi_ok = value < self.high if self.open_high else value <= self.high
        return lo_ok and hi_ok and math.isfinite(value)

    def __str__(self) -> str:
        lo = "(" if self.open_low else "["
        hi = ")" if self.open_high else "]"
        high = "∞" if self.high == _INF else f"{self.high:g}"
        return f"{lo}{self.low:g}, {high}{hi}"


@dataclasses.dataclass(frozen=True)
class PlannerParams:
    """The CRAFT planner's parameters (Table I) plus motion settings.

    Attributes:
        lam: λ ∈ (0, 1), eq. 1: G1 lies λ·d(P_i, P_{i+1}) from P_i (slack reduction).
        omega: ω > 1, eqs. 1 and 6: lifting height ω·h above the board.
        mu: μ > 1, eq. 2: the routing point P_{r+1} is μ·r beside the peg.
        sigma: σ > 1, eq. 2: G2 pulls σ times as far from P_i as G1.
        alpha: α > 1, eq. 3: G3 overshoots the peg to α·d(P_i, P_{i+1}) from P_i.
        beta: β > 1, eq. 4: G4 lies β·‖G3 − P_i‖ from P_i on the line P_i→P_{i+1}.
        m: m ≥ 1, eq. 5: the gripper rotates θ/m about the peg. The paper asks m > 1; in
            simulation m ≤ 1.05 gives the exit direction within 15° (notes/primitive.md §2.5),
            so 1.0 is admitted.
        tau: τ ∈ (0, 1), eq. 7: P̃_l = P_i + τ(G2 − P_i), the follower's grasp seed.
        gamma_m: γ, eq. 6: gripper offset from the U-clip centre along its slot, metres.
        swap_pull_m: how far the leader pulls the cable out before a hand swap, metres.
        speed_m_s: Cartesian speed of routing moves.
        approach_speed_m_s: speed of free moves (no cable load, e.g. to a grasp).
        insert_speed_m_s: speed of the final ω·h descent into a U/Y-clip.
        insert_stages: the two grippers' ω·h descent into a U/Y-clip alternates between
            them in this many equal stages (a Step moves one arm; the paper moves both).
        swap_turn_deg: the path turning after F1 above which a hand swap is triggered.
        side_band_m: how far across the robot's mid-plane (robot y = 0) a fixture may lie
            and still be worked by the other side's arm; beyond it the arm of that side leads
            (a hand swap is added before it, and a turn or loop swap that would hand the cable
            to the far arm is skipped). Each arm reaches only ~0.12–0.24 m past the mid-plane;
            0.11 m lets the paper's swap stand on tier3_loop, whose F3 lies 0.10 m past it
            (0.05 skipped that swap and the right wrist ran into its limits on F3's wrap).
    """

    lam: float = 0.5
    omega: float = 1.5
    mu: float = 3.0
    sigma: float = 1.5
    alpha: float = 1.15
    beta: float = 1.3
    m: float = 1.05
    tau: float = 0.6
    gamma_m: float = 0.04
    swap_pull_m: float = 0.05
    speed_m_s: float = 0.1
    approach_speed_m_s: float = 0.15
    insert_speed_m_s: float = 0.03
    insert_stages: int = 3
    swap_turn_deg: float = 90.0
    side_band_m: float = 0.11

    def __post_init__(self) -> None:
        for name, rng in PARAM_RANGES.items():
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ParamError(f"{name} must be a number, not {type(value).__name__}")
            if not rng.contains(float(value)):
                raise ParamError(f"{name} = {value:g} is out of range; valid range {rng}")
        if not float(self.insert_stages).is_integer():
            raise ParamError(f"insert_stages = {self.insert_stages:g} must be a whole number")

    def with_(self, **changes: Any) -> PlannerParams:
        """A validated copy with some parameters changed.

        Raises:
            ParamError: an unknown name, or a value outside its range.
        """
        unknown = set(changes) - set(PARAM_RANGES)
        if unknown:
            raise ParamError(
                f"unknown planner parameter {sorted(unknown)[0]!r}; valid: {', '.join(PARAM_RANGES)}"
            )
        return dataclasses.replace(self, **changes)


PARAM_RANGES: dict[str, ParamRange] = {
    "lam": ParamRange(0.0, 1.0),
    "omega": ParamRange(1.0, 10.0, open_high=False),
    "mu": ParamRange(1.0, 10.0, open_high=False),
    "sigma": ParamRange(1.0, 5.0, open_high=False),
    "alpha": ParamRange(1.0, 3.0, open_high=False),
    "beta": ParamRange(1.0, 3.0, open_high=False),
    "m": ParamRange(1.0, 5.0, open_low=False, open_high=False),
    "tau": ParamRange(0.0, 1.0),
    "gamma_m": ParamRange(0.0, 0.2, open_high=False),
    "swap_pull_m": ParamRange(0.0, 0.3, open_low=False, open_high=False),
    "speed_m_s": ParamRange(0.0, 0.5, open_high=False),
    "approach_speed_m_s": ParamRange(0.0, 0.5, open_high=False),
    "insert_speed_m_s": ParamRange(0.0, 0.5, open_high=False),
    "insert_stages": ParamRange(1.0, 10.0, open_low=False, open_high=False),
    "swap_turn_deg": ParamRange(0.0, 360.0, open_high=False),
    "side_band_m": ParamRange(0.0, 1.0, open_low=False, open_high=False),
}
"""Valid range of every parameter (the paper's open bounds, practical upper bounds)."""

PARAM_SYMBOLS: dict[str, str] = {
    "lam": "λ",
    "omega": "ω",
    "mu": "μ",
    "sigma": "σ",
    "alpha": "α",
    "beta": "β",
    "m": "m",
    "tau": "τ",
    "gamma_m": "γ",
}
"""The paper's symbol for each Table I parameter."""


def parse_param_overrides(pairs: list[str]) -> dict[str, float]:
    """Parse ``name=value`` strings (``--param omega=2``) into overrides.

    Raises:
        ParamError: a malformed pair or a value that is not a number.
    """
    out: dict[str, float] = {}
    for pair in pairs:
        name, sep, raw = pair.partition("=")
        name = name.strip()
        if not sep:
            raise ParamError(f"--param {pair!r}: write name=value, e.g. omega=2")
        try:
            out[name] = float(raw)
        except ValueError:
            raise ParamError(f"--param {name}: {raw!r} is not a number") from None
    return out
