"""The real robot's overhead camera: an image source and what the run sees through it.

An :class:`ImageSource` gives fresh overhead images with the calibration they are read with
(:class:`craft_ui.board.Camera`): :class:`VideoCaptureSource` from an OpenCV device (a USB
camera, or a stream URL), :class:`FolderImageSource` from a folder of images (tests, replays).
:class:`OverheadView` runs the same perception on them as the simulator's render goes
through: annotate's tracer gives the cable from F0 (board frame), the routed check of an
item is judged on that trace, and the GUI can show :meth:`OverheadView.latest`.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from craft_ui.board import Board, Camera
from craft_ui.errors import CraftError

if TYPE_CHECKING:
    from craft_ui.robot.looks import Tracer

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


class CameraError(CraftError):
    """The overhead camera cannot give an image (the message says what to fix)."""


@dataclasses.dataclass(frozen=True)
class OverheadImage:
    """One overhead image and how to read it.

    Attributes:
        rgb: H×W×3 uint8, RGB.
        camera: the calibration the image is read with (board metres ⇄ pixels).
        time_s: ``time.monotonic()`` when it was taken.
        origin: where it came from (a device, a file), for messages.
    """

    rgb: npt.NDArray[np.uint8]
    camera: Camera
    time_s: float
    origin: str


@runtime_checkable
class ImageSource(Protocol):
    """Fresh overhead images of the board."""

    def capture(self) -> OverheadImage:
        """An image taken now (raises :class:`CameraError` when there is none)."""
        ...

    def close(self) -> None: ...


@runtime_checkable
class LiveImageSource(ImageSource, Protocol):
    """A camera that films all the time: an image taken for display (the GUI's live view)
    costs the run's looks nothing. A :class:`FolderImageSource` is not one: it gives each
    of its images once."""

    live: bool


class FolderImageSource:
    """The images of a folder in name order, one per :meth:`capture`; the last one repeats.

    Each image is read with the truth file written beside it (``craft-ui render``), else
    with ``camera``, else the board's calibration.
    """

    def __init__(self, folder: str | Path, board: Board, camera: Camera | None = None) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise CameraError(f"image folder {str(self.folder)!r} does not exist")
        self._paths = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self._paths:
            raise CameraError(
                f"image folder {str(self.folder)!r} holds no {'/'.join(IMAGE_SUFFIXES)} images"
            )
        self._board = board
        self._camera = camera
        self._next = 0
        self._lock = threading.Lock()

    def capture(self) -> OverheadImage:
        from craft_ui.annotate import camera_for_image, load_image
        from craft_ui.annotate.render import read_truth_camera

        with self._lock:
            path = self._paths[min(self._next, len(self._paths) - 1)]
            self._next += 1
        camera = read_truth_camera(path) or self._camera or camera_for_image(self._board, None)
        try:
            rgb = load_image(path, camera.image_size_px)
        except CraftError as err:
            raise CameraError(str(err)) from None
        return OverheadImage(rgb, camera, time.monotonic(), str(path))

    def close(self) -> None:
        pass


class VideoCaptureSource:
    """An OpenCV ``VideoCapture`` device (index or URL) with a fixed calibration.

    Each capture grabs a few frames first, so the image is not one the driver buffered
    before the last motion.
    """

    live = True

    def __init__(
        self, device: int | str, camera: Camera, *, flush_frames: int = 3, timeout_s: float = 2.0
    ) -> None:
        import cv2

        if camera.image_size_px is None:
            raise CameraError(
                "the camera calibration has no image size: calibrate it on an image of this camera"
            )
        self.device = device
        self.camera = camera
        self._flush = flush_frames
        self._cap = cv2.VideoCapture(device)
        if not self._cap.isOpened():
            raise CameraError(
                f"cannot open camera {device!r}: check the device index or URL and that no "
                "other program holds it"
            )
        w, h = camera.image_size_px
        self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
        self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
        self._cap.set(cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, 1000 * timeout_s)
        self._lock = threading.Lock()

    def capture(self) -> OverheadImage:
        import cv2

        with self._lock:
            for _ in range(self._flush):
                self._cap.grab()
            ok, bgr = self._cap.read()
        if not ok or bgr is None:
            raise CameraError(f"camera {self.device!r} gave no image: is it still connected?")
        size = self.camera.image_size_px
        if size is not None and (bgr.shape[1], bgr.shape[0]) != tuple(size):
            raise CameraError(
                f"camera {self.device!r} gives {bgr.shape[1]}×{bgr.shape[0]} images but the "
                f"calibration is for {size[0]}×{size[1]}: set the camera's resolution or recalibrate"
            )
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        return OverheadImage(
            np.ascontiguousarray(rgb, dtype=np.uint8),
            self.camera,
            time.monotonic(),
            str(self.device),
        )

    def close(self) -> None:
        with self._lock:
            self._cap.release()


@dataclasses.dataclass(frozen=True)
class CableSighting:
    """The cable as one overhead image showed it.

    Attributes:
        image: the image it was traced in.
        cable_xyz_m: the centreline in the board frame, F0 first, (N, 3), at the cable's
            radius above the board.
        complete: the tracer followed it to the end (not lost or cut short).
    """

    image: OverheadImage
    cable_xyz_m: npt.NDArray[np.float64]
    complete: bool


class OverheadView:
    """What the real run sees: the cable traced in fresh images of an :class:`ImageSource`.

    Thread-safe; :meth:`latest` is for display and never takes an image itself.
    """

    def __init__(self, board: Board, source: ImageSource, tracer: Tracer | None = None) -> None:
        """``tracer``: what traces the images (annotate's :func:`trace_cable` if None; e.g.
        ``annotate.make_tracer("learned").trace``)."""
        self.board = board
        self.source = source
        self.tracer = tracer
        self._lock = threading.Lock()
        self._latest: OverheadImage | None = None
        self._sighting: CableSighting | None = None

    def capture(self) -> OverheadImage:
        image = self.source.capture()
        with self._lock:
            self._latest = image
        return image

    def latest(self) -> OverheadImage | None:
        """The last image taken (for the GUI's live view), or None."""
        with self._lock:
            return self._latest

    def last_sighting(self) -> CableSighting | None:
        with self._lock:
            return self._sighting

    def look(self) -> CableSighting:
        """Take an image and trace the cable in it.

        Raises:
            CameraError: no image.
            PerceptionError: the tracer finds no cable from F0 (annotate's message).
        """
        from craft_ui.annotate import trace_cable

        image = self.capture()
        result = (self.tracer or trace_cable)(image.rgb, self.board, image.camera)
        xy = np.asarray(result.points_board_m, dtype=float)
        xyz = np.column_stack([xy, np.full(len(xy), self.board.cable.radius_m)])
        sighting = CableSighting(image, xyz, result.status == "complete")
        with self._lock:
            self._sighting = sighting
        return sighting

    def routed(self, fixture_id: int, sign: int) -> bool | None:
        """The routed check of one fixture on a fresh trace; None when nothing could look."""
        from craft_ui.robot.sim.checks import check_fixture

        try:
            sighting = self.look()
        except CraftError as err:
            log.warning("routed check of F%d: nothing to judge it on: %s", fixture_id, err)
            return None
        check = check_fixture(self.board, fixture_id, sign, sighting.cable_xyz_m)
        log.info("routed check of F%d from the overhead image: %s", fixture_id, check.detail)
        return check.routed


def open_overhead_view(board: Board, spec: str, tracer: Tracer | None = None) -> OverheadView:
    """The overhead camera named on the command line (``--camera``): a folder of images, or
    an OpenCV device index or URL read with the board's calibration; its images traced by
    ``tracer`` (see :class:`OverheadView`).

    Raises:
        CameraError: the board has no calibration for a device, or it does not open.
    """
    source: ImageSource
    if Path(spec).is_dir():
        source = FolderImageSource(spec, board)
    else:
        if board.camera is None:
            raise CameraError(
                f"board '{board.name}' has no camera calibration: calibrate it (click ≥ 4 "
                "holes in the app) before running with --camera"
            )
        device: int | str = int(spec) if spec.isdigit() else spec
        source = VideoCaptureSource(device, board.camera)
    return OverheadView(board, source, tracer=tracer)
