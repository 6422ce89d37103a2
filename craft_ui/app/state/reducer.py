"""The one update function, ``reduce(state, intent, services)``: the control rule, then the
domain reducer the dispatch table names for the intent's type."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from craft_ui.errors import BoardError, RouteError

from ..errors import CalibrationError
from . import calibration, fixtures, route_plan, session
from .control import needs_control, why_not_drive
from .effects import Outcome, Reducer, refuse
from .intents import DragFixture, Intent
from .model import AppState, Services


def _dispatch_table(*domains: Mapping[type[Intent], Reducer]) -> Mapping[type[Intent], Reducer]:
    table: dict[type[Intent], Reducer] = {}
    for domain in domains:
        twice = set(table) & set(domain)
        if twice:
            names = ", ".join(sorted(t.__name__ for t in twice))
            raise TypeError(f"intents with two reducers: {names}")
        table.update(domain)
    return table


DISPATCH: Mapping[type[Intent], Reducer] = _dispatch_table(
    fixtures.REDUCERS, route_plan.REDUCERS, calibration.REDUCERS, session.REDUCERS
)
"""Intent type → the domain reducer that applies it (every intent has exactly one)."""


def reduce(state: AppState, intent: Intent, services: Services) -> Outcome:
    """Apply one intent. Never raises for bad input: a refused request leaves the state as
    it was and returns a :class:`Notice` saying why, for the client that asked."""
    cid = intent.client_id
    if needs_control(intent):
        why = why_not_drive(
            state.controller, cid, token_required=state.token_required, trusted=state.trusted
        )
        if why is not None:
            if isinstance(intent, DragFixture) and not intent.done:
                # A drag streams its moves: the watcher is told once, at the drop.
                return Outcome(state)
            return refuse(state, cid, "You are watching", why)
        if state.controller is None:
            state = dataclasses.replace(state, controller=cid)
    rule = DISPATCH.get(type(intent))
    if rule is None:
        raise TypeError(f"unknown intent {type(intent).__name__}")
    try:
        return rule(state, intent, services)
    except (BoardError, RouteError, CalibrationError) as err:
        return refuse(state, cid, "Not changed", str(err))
