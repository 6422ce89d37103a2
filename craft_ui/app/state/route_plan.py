"""The route and plan reducer: the route text, planning, the timeline (step, play, the
loop's ticks) and the arms' joints computed along the plan in the background."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from craft_ui.errors import CraftError

from .derive import route_head, with_route_text, with_trace
from .effects import Notice, Outcome, Reducer, refuse
from .intents import (
    Intent,
    RequestPlan,
    SetArmTrajectory,
    SetPlaying,
    SetPrediction,
    SetRouteText,
    SetStep,
    StepBy,
    Tick,
)
from .model import AppState, Services


def _set_route_text(s: AppState, it: SetRouteText, services: Services) -> Outcome:
    if it.text == s.route_text:
        return Outcome(s)
    t = with_route_text(s, it.text)
    # The initial grasps sit between F0, F1 and F2: re-trace only when those change.
    if t.route is not None and route_head(t.route) != s.trace_for:
        t = with_trace(t, services)
    return Outcome(dataclasses.replace(t, edits=s.edits + 1))


def _plan(s: AppState, it: RequestPlan, services: Services) -> Outcome:
    cid = it.client_id
    if s.route is None:
        msg = s.route_problem.message if s.route_problem else "type a route first"
        return refuse(s, cid, "Route has an error", msg)
    try:
        plan = services.plan(s.board, s.route, s.trace)
    except CraftError as err:
        t = dataclasses.replace(s, plan=None, plan_problem=str(err), step_index=0, playing=False)
        return Outcome(t, (Notice(cid, "No plan", str(err), "red"),))
    t = dataclasses.replace(s, plan=plan, plan_problem=None, step_index=0, playing=False)
    return Outcome(
        t, (Notice(cid, "Plan ready", f"{len(plan.steps)} steps for route {plan.route}", "green"),)
    )


def _at_step(s: AppState, k: int) -> AppState:
    if s.plan is None or not s.plan.steps:
        return dataclasses.replace(s, step_index=0)
    return dataclasses.replace(s, step_index=min(max(int(k), 0), len(s.plan.steps) - 1))


def _set_step(s: AppState, it: SetStep, _services: Services) -> Outcome:
    return Outcome(_at_step(s, it.index))


def _step_by(s: AppState, it: StepBy, _services: Services) -> Outcome:
    return Outcome(_at_step(dataclasses.replace(s, playing=False), s.step_index + it.delta))


def _set_playing(s: AppState, it: SetPlaying, _services: Services) -> Outcome:
    p = it.playing
    if p and s.plan is None:
        return refuse(s, it.client_id, "No plan", "press Plan first")
    k = s.step_index
    if p and s.plan is not None and k >= len(s.plan.steps) - 1:
        k = 0  # play from the start again once at the end
    return Outcome(dataclasses.replace(s, playing=p, step_index=k))


def _set_arm_trajectory(s: AppState, it: SetArmTrajectory, _services: Services) -> Outcome:
    if it.trajectory.plan is not s.plan:
        return Outcome(s)
    return Outcome(dataclasses.replace(s, arm_trajectory=it.trajectory))


def _set_prediction(s: AppState, it: SetPrediction, _services: Services) -> Outcome:
    if it.prediction.plan is not s.plan:
        return Outcome(s)
    return Outcome(dataclasses.replace(s, prediction=it.prediction))


def _tick(s: AppState, _it: Tick, _services: Services) -> Outcome:
    if not s.playing or s.plan is None:
        return Outcome(s)
    last = len(s.plan.steps) - 1
    k = min(s.step_index + 1, last)
    return Outcome(dataclasses.replace(s, step_index=k, playing=k < last))


REDUCERS: Mapping[type[Intent], Reducer] = {
    SetRouteText: _set_route_text,
    RequestPlan: _plan,
    SetStep: _set_step,
    StepBy: _step_by,
    SetPlaying: _set_playing,
    SetArmTrajectory: _set_arm_trajectory,
    SetPrediction: _set_prediction,
    Tick: _tick,
}
