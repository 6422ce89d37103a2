"""The few RWS (Robot Web Services 1.0) calls the backend makes, with timeouts and one-line errors."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import requests
from abb_robot_client.rws import RWS, ABBException

from craft_ui.robot.real.config import YuMiConfig
from craft_ui.robot.real.errors import ControllerError

T = TypeVar("T")


class _TimeoutSession(requests.Session):
    """A session whose every request has a timeout: abb_robot_client sets none."""

    def __init__(self, timeout_s: float) -> None:
        super().__init__()
        self.timeout_s = timeout_s

    def request(self, method: Any, url: Any, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("timeout", self.timeout_s)
        return super().request(method, url, *args, **kwargs)


class RwsLink:
    """RAPID start/stop, controller and operating state, and IO signals of one controller."""

    def __init__(self, config: YuMiConfig) -> None:
        self._config = config
        self._rws = RWS(config.rws_url, config.rws_user, config.rws_password)
        self._rws._session = _TimeoutSession(config.rws_timeout_s)

    def _call(self, what: str, fn: Callable[..., T], *args: Any) -> T:
        url = self._config.rws_url
        try:
            return fn(*args)
        except requests.Timeout:
            raise ControllerError(
                f"controller at {url} did not answer '{what}' within {self._config.rws_timeout_s:g} s: "
                "check that it is powered and reachable"
            ) from None
        except requests.ConnectionError:
            raise ControllerError(
                f"cannot reach the controller's RWS at {url} ('{what}'): check the address and "
                "that the controller is on"
            ) from None
        except ABBException as err:
            raise ControllerError(
                f"controller refused '{what}': {err} (RWS code {err.code})"
            ) from None
        except (KeyError, ValueError, TypeError) as err:
            raise ControllerError(
                f"unexpected RWS reply to '{what}' from {url} ({err!r}): is this an IRC5 with RobotWare 6?"
            ) from None
        except Exception as err:
            if "401" in str(err):
                raise ControllerError(
                    f"the controller at {url} rejected the RWS login of user "
                    f"'{self._config.rws_user}': check rws_user and rws_password"
                ) from None
            # abb_robot_client raises bare Exception for HTTP errors without a status body.
            raise ControllerError(f"RWS '{what}' at {url} failed: {err}") from None

    def controller_state(self) -> str:
        """``motoron``, ``motoroff``, ``guardstop``, ``emergencystop``, ``init``, …"""
        return self._call("read controller state", self._rws.get_controller_state)

    def operation_mode(self) -> str:
        """``AUTO``, ``MANR``, ``MANF``, …"""
        return self._call("read operating mode", self._rws.get_operation_mode)

    def motors_on(self) -> None:
        self._call("motors on", self._rws.set_controller_state, "motoron")

    def rapid_running(self) -> bool:
        state = self._call("read RAPID execution state", self._rws.get_execution_state)
        return str(state.ctrlexecstate).lower() == "running"

    def start_rapid(self, tasks: tuple[str, ...]) -> None:
        self._call("reset program pointer", self._rws.resetpp)
        self._call("start RAPID", self._rws.start, "asis", list(tasks))

    def stop_rapid(self) -> None:
        self._call("stop RAPID", self._rws.stop)

    def set_analog(self, signal: str, value: float) -> None:
        io = self._config.io
        self._call(f"set {signal}", self._rws.set_analog_io, signal, value, io.network, io.unit)

    def set_digital(self, signal: str, value: bool) -> None:
        io = self._config.io
        self._call(f"set {signal}", self._rws.set_digital_io, signal, value, io.network, io.unit)

    def get_analog(self, signal: str) -> float:
        io = self._config.io
        return self._call(f"read {signal}", self._rws.get_analog_io, signal, io.network, io.unit)

    def close(self) -> None:
        self._rws.close()
