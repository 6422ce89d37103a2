"""``craft-ui serve`` and ``craft-ui preview``."""

from __future__ import annotations

import dataclasses
import logging
import secrets
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2

from craft_ui.board import load_board, resolve_board_path
from craft_ui.errors import CraftError
from craft_ui.planner.params import PlannerParams

from .errors import AppError
from .execution import execution_extension
from .seams import ExtensionHost
from .services import default_services, load_photo, trace_with_perception

log = logging.getLogger("craft_ui.app")

_OPEN_HOSTS = {"0.0.0.0", "::", ""}


@dataclasses.dataclass(frozen=True)
class PreviewOptions:
    """What ``craft-ui preview`` was asked for.

    Attributes:
        output: the image to write (.png or .jpg).
        board: board.json path, folder or static board name; None for the default board.
        route: route text or name; None for the board's default route.
        planner: ``craft`` or ``baseline``.
        params: the planner's parameters.
        rehearse: run the plan in the simulator first and write its prediction in.
    """

    output: str
    board: str | None = None
    route: str | None = None
    planner: str = "craft"
    params: PlannerParams = dataclasses.field(default_factory=PlannerParams)
    rehearse: bool = False


@dataclasses.dataclass(frozen=True)
class ServeOptions:
    """What ``craft-ui serve`` was asked for.

    Attributes:
        board: board.json path, folder or static board name; None for the default board.
        backend: the execution panel's backend, ``sim``, ``real`` or ``none``.
        host: the address to serve on.
        port: the port to serve on (0: any free one).
        token: the secret a browser must give to take control (``auto``: a fresh one).
        controller: the YuMi controller's address (real backend).
        camera: the overhead camera, a device index or URL or a folder of images (real
            backend); None: none.
        tracer: how photos are traced, ``classical``, ``learned`` or ``auto``.
    """

    board: str | None = None
    backend: str = "none"
    host: str = "127.0.0.1"
    port: int = 8080
    token: str | None = None
    controller: str = "127.0.0.1"
    camera: str | None = None
    tracer: str = "classical"


def run_preview(options: PreviewOptions) -> int:
    """Write the pre-run plan preview (top view over the photo) as a PNG."""
    from craft_ui.planner import build_plan_for_board

    from .preview import render_preview, with_banner

    board = load_board(options.board)
    route = board.route(options.route)
    photo = None
    trace = None
    image_path = board.image_path()
    if image_path is not None:
        photo = load_photo(image_path)
        if board.camera is not None:
            try:
                trace = trace_with_perception(board, photo, route)
            except CraftError as err:
                log.warning("cable not traced, planning with the default lay: %s", err)
    initial = None
    if trace is not None and trace.status == "complete":
        import numpy as np

        initial = np.asarray(trace.points_xy_m, dtype=float)
    plan = build_plan_for_board(
        board,
        route,
        params=options.params,
        planner=options.planner,
        initial_cable=initial,
    )
    out = Path(options.output)
    if out.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise AppError(f"-o {out}: write a .png (or .jpg) file")
    if out.parent and not out.parent.exists():
        raise AppError(f"-o {out}: folder {str(out.parent)!r} does not exist")
    prediction = None
    if options.rehearse:
        prediction = _rehearse(board, plan, initial)
    img = render_preview(board, route, plan, photo_rgb=photo.rgb if photo else None, trace=trace)
    if prediction is not None:
        img = with_banner(img, prediction.words(), ok=prediction.ok)
    ok, buf = cv2.imencode(out.suffix.lower(), img)
    if not ok:
        raise AppError(f"-o {out}: could not encode the image")
    try:
        out.write_bytes(buf.tobytes())
    except OSError as err:
        raise AppError(f"-o {out}: cannot write: {err.strerror}") from None
    print(f"wrote {out} ({img.shape[1]}×{img.shape[0]} px, {len(plan.steps)} steps, route {route})")
    if prediction is None:
        return 0
    print(prediction.words())
    return 0 if prediction.ok else EXIT_PREDICTED_FAILURE


EXIT_PREDICTED_FAILURE = 1
"""``craft-ui preview --rehearse``: the rehearsal predicts the plan fails (or cannot start)."""


def _rehearse(board: Any, plan: Any, initial: Any) -> Any:
    """The rehearsal of ``plan`` in the simulator, through the one runner (see
    :mod:`craft_ui.app.execution.rehearsal`); one that cannot start is a predicted failure."""
    from .execution.rehearsal import RehearsalError, rehearse

    log.info("rehearsing the plan in the simulator…")
    try:
        return rehearse(board, plan, cable_xy_m=initial)
    except RehearsalError as err:
        return _CannotStart(str(err))


@dataclasses.dataclass(frozen=True)
class _CannotStart:
    reason: str
    ok: bool = False

    def words(self) -> str:
        return f"Rehearsal predicts the plan cannot start: {self.reason}"


def _execution_extension(options: ServeOptions) -> Callable[[ExtensionHost], None] | None:
    """The execution panel for ``--backend sim|real`` (``craft_ui.app.execution``)."""
    if options.camera is not None and options.backend != "real":
        raise AppError("--camera is for the real backend; the simulator renders its own view")
    if options.backend == "none":
        return None
    return execution_extension(options.backend, options.controller, options.camera)


def build_app(
    board_arg: str | None,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    extensions: tuple[Any, ...] = (),
    autosave_root: Path | None = None,
    verbose: bool = False,
    backend: str = "none",
    access_token: str | None = None,
    tracer: str = "classical",
) -> Any:
    """A running :class:`~craft_ui.app.app.OperatorApp` for a board (its autosave restored),
    on a new viser server, its arm preview solved by the IK of ``backend`` (``sim``, ``real``
    or ``none``). The caller stops it (``app.close(); app.server.stop()``). With
    ``access_token``, a browser must give it before it may take control."""
    import viser

    from . import state as st
    from .app import OperatorApp, open_board_with_autosave
    from .autosave import AutosaveStore
    from .robot_model import load_yumi

    path = resolve_board_path(board_arg).resolve()
    store = AutosaveStore(autosave_root)
    opened = open_board_with_autosave(path, store)
    services = dataclasses.replace(default_services(backend, tracer), access_token=access_token)
    state, effects = st.initial_state(
        opened.board,
        services,
        source_path=opened.path,
        route_text=opened.route_text,
        restored_at=opened.restored_at,
    )
    server = viser.ViserServer(host=host, port=port, label="craft_ui", verbose=verbose)
    server.gui.configure_theme(
        control_width="large", show_share_button=False, brand_color=(40, 110, 235)
    )
    return OperatorApp(
        server,
        state,
        services,
        autosave=store,
        robot=load_yumi(),
        extensions=extensions,
        initial_effects=(*opened.notices, *effects),
    )


def is_loopback(host: str) -> bool:
    """Whether ``host`` serves this machine only."""
    return host not in _OPEN_HOSTS and host.startswith(("127.", "localhost", "::1"))


def access_token(host: str, token: str | None) -> str | None:
    """The secret a browser must give before it may take control: ``token`` as given
    (``auto``: a fresh random one), None on loopback without one.

    Raises AppError when the GUI would be served beyond loopback without a secret: anyone
    on the network could then drive the robot.
    """
    if token is None:
        if is_loopback(host):
            return None
        raise AppError(
            f"--host {host or 'every interface'} serves the GUI beyond this machine: give "
            "--token SECRET (or --token auto) so that only holders of the secret can drive"
        )
    if token == "auto":
        return secrets.token_urlsafe(16)
    if len(token) < 8 or any(c.isspace() for c in token):
        raise AppError("--token: give a secret of 8 or more characters without spaces (or auto)")
    return token


def run_serve(options: ServeOptions) -> int:
    """Serve the operator GUI until interrupted."""
    token = access_token(options.host, options.token)
    if not 0 <= options.port <= 65535:
        raise AppError(f"--port {options.port}: give a port number from 0 to 65535")
    ext = _execution_extension(options)
    app = build_app(
        options.board,
        host=options.host,
        port=options.port,
        extensions=(ext,) if ext else (),
        backend=options.backend,
        access_token=token,
        tracer=options.tracer,
    )
    port = app.server.get_port()
    shown = "127.0.0.1" if options.host in _OPEN_HOSTS else options.host
    if port != options.port:
        sys.stderr.write(f"port {options.port} is busy; using {port}\n")
    query = f"?token={token}" if token is not None else ""
    print(
        f"craft-ui: open http://{shown}:{port}/{query}  (board {app.state.board.name}; "
        "Ctrl+C stops)",
        flush=True,
    )
    if token is not None:
        print("craft-ui: browsers without the token watch but cannot take control", flush=True)
    if app.last_autosave is None and app.autosave is not None:
        log.info("edits autosave to %s", app.autosave.root)
    stop = threading.Event()
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        app.close()
        app.server.stop()
    return 0
