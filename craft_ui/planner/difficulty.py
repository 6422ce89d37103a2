"""Routing difficulty, the paper's eq. 8, and its four tiers.

    S = w1·(N_u + η·N_b)/N + w2·Σθ_r/θ_max,  w1 = w2 = 0.5, η = 2, N = 10, θ_max = 1000°.

N_u and N_b count the route's items after F0 (visits: a revisit counts again); unimanual
items are pegs, C-clips and connectors, bimanual ones U- and Y-clips. θ_r is the cable's
turning at each interior item k (1 ≤ k ≤ n−2) between P_k − P_{k−1} and P_{k+1} − P_k:
for a signed item the wrap angle in its direction in [0°, 360°) (clockwise for '+',
counter-clockwise for '-'); for an unsigned item the absolute turning angle in [0°, 180°].
"""

from __future__ import annotations

import dataclasses
import math

from craft_ui.board import Board, Route

W1 = 0.5
W2 = 0.5
ETA = 2.0
N_MAX = 10
THETA_MAX_DEG = 1000.0
TIER_BOUNDS = (0.25, 0.5, 0.75)
"""Lower bounds of tiers 2, 3 and 4."""


@dataclasses.dataclass(frozen=True)
class Difficulty:
    """Eq. 8 for one route on one board.

    Attributes:
        score: S.
        tier: 1–4.
        n_unimanual: N_u, visits to pegs, C-clips and connectors after F0.
        n_bimanual: N_b, visits to U- and Y-clips after F0.
        turning_deg: Σθ_r over the interior items, degrees.
        turning_per_item_deg: θ_r for every route item (0 for the first and last).
        fixture_term: w1·(N_u + η·N_b)/N.
        turning_term: w2·Σθ_r/θ_max.
    """

    score: float
    tier: int
    n_unimanual: int
    n_bimanual: int
    turning_deg: float
    turning_per_item_deg: tuple[float, ...]
    fixture_term: float
    turning_term: float

    def to_json(self) -> dict[str, float | int]:
        """The ``craft-ui score --json`` object."""
        return {
            "score": self.score,
            "tier": self.tier,
            "n_unimanual": self.n_unimanual,
            "n_bimanual": self.n_bimanual,
            "turning_deg": self.turning_deg,
        }


def tier_of(score: float) -> int:
    """Tier 1: S < 0.25; 2: 0.25 ≤ S < 0.5; 3: 0.5 ≤ S < 0.75; 4: S ≥ 0.75."""
    return 1 + sum(score >= b for b in TIER_BOUNDS)


def _ccw_deg(ax: int, ay: int, bx: int, by: int) -> float:
    """Counter-clockwise angle from a to b in [0°, 360°)."""
    ang = math.degrees(math.atan2(ax * by - ay * bx, ax * bx + ay * by))
    return ang + 360.0 if ang < 0.0 else ang


def turning_angle_deg(
    prev_hole: tuple[int, int], hole: tuple[int, int], next_hole: tuple[int, int], sign: int
) -> float:
    """θ_r at one interior item, from the holes of the previous, current and next items.

    Computed on integer hole offsets so that collinear fixtures give exactly 0° (a float
    round-off would otherwise turn a straight '+' pass into 359.99…°).
    """
    ax, ay = hole[0] - prev_hole[0], hole[1] - prev_hole[1]
    bx, by = next_hole[0] - hole[0], next_hole[1] - hole[1]
    ccw = _ccw_deg(ax, ay, bx, by)
    if sign < 0:
        return ccw
    if sign > 0:
        return 0.0 if ccw == 0.0 else 360.0 - ccw
    return min(ccw, 360.0 - ccw)


def difficulty(board: Board, route: Route) -> Difficulty:
    """Eq. 8 for ``route`` on ``board`` (exactly the definition above)."""
    types = [board.fixtures.by_id(it.fixture_id).type for it in route.items]
    holes = [board.fixtures.by_id(it.fixture_id).hole for it in route.items]
    n_bi = sum(1 for t in types[1:] if t.bimanual)
    n_uni = len(types) - 1 - n_bi
    per_item = [0.0] * len(route.items)
    for k in range(1, len(route.items) - 1):
        per_item[k] = turning_angle_deg(holes[k - 1], holes[k], holes[k + 1], route.items[k].sign)
    total = sum(per_item)
    fixture_term = W1 * (n_uni + ETA * n_bi) / N_MAX
    turning_term = W2 * total / THETA_MAX_DEG
    score = fixture_term + turning_term
    return Difficulty(
        score=score,
        tier=tier_of(score),
        n_unimanual=n_uni,
        n_bimanual=n_bi,
        turning_deg=total,
        turning_per_item_deg=tuple(per_item),
        fixture_term=fixture_term,
        turning_term=turning_term,
    )
