"""The few RWS (Robot Web Services 1.0) calls the backend makes, with timeouts and one-line errors."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import requests
from abb_robot_client.rws import RWS, ABBException

from craft_ui.robot.real.config import YuMiConfig
from craft_ui.robot.real.errors import ControllerError

T = TypeVar("T")
log = logging.getLogger(__name__)

CONTROLLER_STATE_TEXT: dict[str, str] = {
    "emergencystop": "the emergency stop is pressed on the controller: release it, reset it, "
    "press Motors On, then connect",
    "emergencystopreset": "the controller is in emergency stop reset: press Motors On, then connect",
    "guardstop": "the controller is in guard stop (safety circuit open: a door, light curtain or "
    "enabling device): close it, then connect",
    "motoroff": "the controller switched the motors off: switch them on (or connect again)",
    "sysfail": "the controller is in system failure: restart it (see the FlexPendant's event log)",
    "init": "the controller is still starting up: wait, then connect",
}
"""One line per controller state that forbids motion (``/rw/panel/ctrlstate``)."""


class _TimeoutSession(requests.Session):
    """A session whose every request has a timeout: abb_robot_client sets none."""

    def __init__(self, timeout_s: float) -> None:
        super().__init__()
        self.timeout_s = timeout_s

    def request(self, method: Any, url: Any, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("timeout", self.timeout_s)
        return super().request(method, url, *args, **kwargs)


class RwsRefused(ControllerError):
    """The controller answered, and said no (an unknown resource, a refused request)."""


def _signal_paths(name: str, network: str, unit: str) -> list[str]:
    """Where a signal may be: on the configured device, else by name alone (a signal on no
    device, as the StateMachine add-in's), else on ``Local/DRV_1`` (where RobotWare 6 lists
    many of those)."""
    paths = [f"rw/iosystem/signals/{network}/{unit}/{name}"] if network and unit else []
    paths += [f"rw/iosystem/signals/{name}", f"rw/iosystem/signals/Local/DRV_1/{name}"]
    return list(dict.fromkeys(paths))


class RwsLink:
    """RAPID start/stop, controller and operating state, IO signals and RAPID data of one controller.

    Each :meth:`close` logs the RWS session out (the controller keeps a small number of
    sessions; a client that never logs out uses them up); the next call opens a new one.
    """

    def __init__(self, config: YuMiConfig) -> None:
        self._config = config
        self._rws: RWS | None = None
        self._open_lock = threading.Lock()
        self._signal_path: dict[str, str] = {}  # the path that answered, per signal
        self._pending_stop: threading.Thread | None = None

    def _client(self) -> RWS:
        with self._open_lock:
            if self._rws is None:
                self._rws = _new_client(self._config)
            return self._rws

    def _call(self, what: str, fn: Callable[[RWS], T]) -> T:
        return _guarded(self._config, what, lambda: fn(self._client()))

    def controller_state(self) -> str:
        """``motoron``, ``motoroff``, ``guardstop``, ``emergencystop``, ``init``, …"""
        return self._call("read controller state", lambda r: r.get_controller_state())

    def operation_mode(self) -> str:
        """``AUTO``, ``MANR``, ``MANF``, …"""
        return self._call("read operating mode", lambda r: r.get_operation_mode())

    def motors_on(self) -> None:
        self._call("motors on", lambda r: r.set_controller_state("motoron"))

    def rapid_running(self) -> bool:
        state = self._call("read RAPID execution state", lambda r: r.get_execution_state())
        return str(state.ctrlexecstate).lower() == "running"

    def start_rapid(self, tasks: tuple[str, ...]) -> None:
        self._call("reset program pointer", lambda r: r.resetpp())
        self._call("start RAPID", lambda r: r.start("asis", list(tasks)))

    def stop_rapid(self) -> None:
        self._call("stop RAPID", lambda r: r.stop())

    def _on_signal(
        self, what: str, signal: str, network: str, unit: str, fn: Callable[[RWS, str], T]
    ) -> T:
        known = self._signal_path.get(signal)
        paths = [known] if known else _signal_paths(signal, network, unit)
        refused: RwsRefused | None = None
        for path in paths:
            try:
                result = self._call(what, lambda r, p=path: fn(r, p))
            except RwsRefused as err:
                refused = refused or err
                continue
            self._signal_path[signal] = path
            return result
        assert refused is not None
        raise RwsRefused(
            f"{refused} (tried {', '.join('/' + p for p in paths)}: is signal {signal} defined, "
            "with access level All?)"
        )

    def set_digital(self, signal: str, value: bool, network: str = "", unit: str = "") -> None:
        payload = {"lvalue": "1" if value else "0"}
        self._on_signal(
            f"set {signal}",
            signal,
            network,
            unit,
            lambda r, path: r._do_post(f"{path}?action=set", payload),
        )

    def get_signal(self, signal: str, network: str = "", unit: str = "") -> float:
        reply: Any = self._on_signal(
            f"read {signal}", signal, network, unit, lambda r, path: r._do_get(path)
        )
        return self._parse(
            f"read {signal}", lambda: float(reply["_embedded"]["_state"][0]["lvalue"])
        )

    def set_rapid_num(self, task: str, module: str, var: str, value: float) -> None:
        text = str(int(value)) if float(value).is_integer() else f"{value:g}"
        self._call(
            f"set {task}/{module}/{var}",
            lambda r: r.set_rapid_variable(f"{module}/{var}", text, task),
        )

    def get_rapid_num(self, task: str, module: str, var: str) -> float:
        text = self._call(
            f"read {task}/{module}/{var}", lambda r: r.get_rapid_variable(f"{module}/{var}", task)
        )
        return self._parse(f"read {task}/{module}/{var}", lambda: float(text))

    def _parse(self, what: str, fn: Callable[[], T]) -> T:
        return _guarded(self._config, what, fn)

    def close(self) -> None:
        """Log the session out (best effort, within the RWS timeout) and drop it."""
        with self._open_lock:
            rws, self._rws = self._rws, None
        if rws is not None:
            rws.close()  # logs out; abb_robot_client swallows a failure

    def stop_rapid_in_background(self) -> threading.Thread:
        """Stop RAPID on a thread of its own, in a session of its own, logged out after.

        For STOP: the caller never waits on the controller (a hanging RWS would hold it for
        the whole timeout); a failure is logged, and the EGM communication timeout of the
        RAPID loop stops the arms anyway once the stream is cut.
        """

        def run() -> None:
            rws = _new_client(self._config)
            try:
                _guarded(self._config, "stop RAPID", rws.stop)
            except ControllerError as err:
                log.warning("on stop: %s", err)
            finally:
                rws.close()

        t = threading.Thread(target=run, name="rws-stop", daemon=True)
        t.start()
        self._pending_stop = t
        return t

    def settle_pending_stop(self, should_abort: Callable[[], bool]) -> None:
        """Wait for the last :meth:`stop_rapid_in_background` to land (within its RWS timeout).

        A reconnect right after STOP must not read RAPID's state before that stop arrives:
        it would find RAPID still running, not start it, and lose the EGM stream the moment
        the late stop lands. ``should_abort`` is polled so a new STOP is not held up.
        """
        t = self._pending_stop
        while t is not None and t.is_alive() and not should_abort():
            t.join(0.02)
        if t is not None and not t.is_alive():
            self._pending_stop = None


def _new_client(config: YuMiConfig) -> RWS:
    rws = RWS(config.rws_url, config.rws_user, config.rws_password)
    rws._session = _TimeoutSession(config.rws_timeout_s)
    return rws


def _guarded(config: YuMiConfig, what: str, fn: Callable[[], T]) -> T:
    url = config.rws_url
    try:
        return fn()
    except requests.Timeout:
        raise ControllerError(
            f"controller at {url} did not answer '{what}' within {config.rws_timeout_s:g} s: "
            "check that it is powered and reachable"
        ) from None
    except requests.ConnectionError:
        raise ControllerError(
            f"cannot reach the controller's RWS at {url} ('{what}'): check the address and "
            "that the controller is on"
        ) from None
    except ABBException as err:
        raise RwsRefused(f"controller refused '{what}': {err} (RWS code {err.code})") from None
    except (KeyError, IndexError, ValueError, TypeError) as err:
        raise ControllerError(
            f"unexpected RWS reply to '{what}' from {url} ({err!r}): is this an IRC5 with RobotWare 6?"
        ) from None
    except Exception as err:
        if "401" in str(err):
            raise ControllerError(
                f"the controller at {url} rejected the RWS login of user "
                f"'{config.rws_user}': check rws_user and rws_password"
            ) from None
        # abb_robot_client raises bare Exception for HTTP errors without a status body.
        if "HTTP error 4" in str(err):
            raise RwsRefused(f"controller refused '{what}' at {url}: {err}") from None
        raise ControllerError(f"RWS '{what}' at {url} failed: {err}") from None
