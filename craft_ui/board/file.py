"""The board file ``craft_ui.board/1``: pydantic models at the edge, converted straight into
the domain types; every error names the field and, where the value is one of a set, lists
the valid options. Also where boards are found (``static_boards/``) and how they are
written (atomically).
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Any, Literal

import pydantic

from craft_ui.board.types import (
    DEFAULT_FIXTURE_GEOMETRY,
    Arrangement,
    Board,
    CableSpec,
    Camera,
    Fixture,
    FixtureType,
    Grid,
    Placement,
    Workspace,
)
from craft_ui.errors import BoardError

BOARD_SCHEMA = "craft_ui.board/1"
"""The ``schema`` value of a board file."""


# --------------------------------------------------------------------------------------
# Board file: pydantic models at the edge


_StrictFloat = Annotated[float, pydantic.Field(allow_inf_nan=False)]


class _Model(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, strict=False)


class _GridModel(_Model):
    nx: int = pydantic.Field(ge=2, le=500, description="number of hole columns (i)")
    ny: int = pydantic.Field(ge=2, le=500, description="number of hole rows (j)")
    pitch_m: _StrictFloat = pydantic.Field(gt=0.0, le=0.2, description="hole spacing, metres")


class _PlacementModel(_Model):
    xyz_m: tuple[_StrictFloat, _StrictFloat, _StrictFloat] = pydantic.Field(
        description="board-frame origin in the robot frame, metres"
    )
    yaw_deg: _StrictFloat = pydantic.Field(description="board x axis from robot x, degrees CCW")


class _CableModel(_Model):
    length_m: _StrictFloat = pydantic.Field(gt=0.05, le=20.0)
    radius_m: _StrictFloat = pydantic.Field(gt=0.0, le=0.05)


_Row3 = tuple[_StrictFloat, _StrictFloat, _StrictFloat]
_Row4 = tuple[_StrictFloat, _StrictFloat, _StrictFloat, _StrictFloat]


class _CameraModel(_Model):
    H_pixel_from_board: tuple[_Row3, _Row3, _Row3] = pydantic.Field(
        description="3x3 homography, board metres (x, y, 1) to pixels (u, v, 1)"
    )
    image_size_px: tuple[int, int] | None = None
    K: tuple[_Row3, _Row3, _Row3] | None = None
    T_cam_board: tuple[_Row4, _Row4, _Row4, _Row4] | None = None
    reprojection_error_px: _StrictFloat | None = None


class _FixtureModel(_Model):
    id: int = pydantic.Field(ge=0)
    type: Literal["peg", "c_clip", "u_clip", "y_clip", "connector"]
    hole: tuple[int, int] = pydantic.Field(description="(i, j), 1-indexed")
    yaw_deg: _StrictFloat | None = None


class _GeometryModel(_Model):
    height_m: _StrictFloat | None = pydantic.Field(default=None, gt=0.0, le=0.3)
    radius_m: _StrictFloat | None = pydantic.Field(default=None, gt=0.0, le=0.1)
    slot_width_m: _StrictFloat | None = pydantic.Field(default=None, ge=0.0, le=0.1)
    length_m: _StrictFloat | None = pydantic.Field(default=None, ge=0.0, le=0.3)


class _WorkspaceModel(_Model):
    x_m: tuple[_StrictFloat, _StrictFloat]
    y_m: tuple[_StrictFloat, _StrictFloat]
    z_m: tuple[_StrictFloat, _StrictFloat]


class _BoardModel(_Model):
    schema_: Literal["craft_ui.board/1"] = pydantic.Field(alias="schema")
    name: str = pydantic.Field(min_length=1, max_length=200)
    grid: _GridModel
    placement: _PlacementModel | None = None
    cable: _CableModel | None = None
    image: str | None = None
    camera: _CameraModel | None = None
    fixtures: list[_FixtureModel]
    routes: dict[str, str] = pydantic.Field(default_factory=dict)
    fixture_geometry: (
        dict[Literal["peg", "c_clip", "u_clip", "y_clip", "connector"], _GeometryModel] | None
    ) = None
    workspace: _WorkspaceModel | None = None

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def _loc_text(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            if part == "schema_":
                part = "schema"
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _field_names(model: type[pydantic.BaseModel]) -> list[str]:
    return [(f.alias or name) for name, f in model.model_fields.items()]


def _model_at(loc: tuple[int | str, ...]) -> type[pydantic.BaseModel] | None:
    """The pydantic model that the location's last part is a field of (for error hints)."""
    model: Any = _BoardModel
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        fields = getattr(model, "model_fields", {})
        if part not in fields:
            return None
        ann = fields[part].annotation
        model = next(
            (
                a
                for a in _flatten_annotation(ann)
                if isinstance(a, type) and issubclass(a, pydantic.BaseModel)
            ),
            None,
        )
        if model is None:
            return None
    return model


def _flatten_annotation(ann: Any) -> Iterable[Any]:
    args = getattr(ann, "__args__", None)
    if not args:
        yield ann
        return
    for a in args:
        yield from _flatten_annotation(a)


def _format_validation_error(err: pydantic.ValidationError) -> str:
    e = err.errors(include_url=False)[0]
    loc = tuple(e["loc"])
    where = _loc_text(loc)
    kind = e["type"]
    value = e.get("input")
    if kind == "extra_forbidden":
        model = _model_at(loc)
        options = f"; valid fields: {', '.join(_field_names(model))}" if model else ""
        return f"{where}: unknown field{options}"
    if kind == "missing":
        return f"{where}: required field is missing"
    if kind == "literal_error":
        expected = e.get("ctx", {}).get("expected", "")
        return f"{where}: {json.dumps(value)} is not valid; valid options: {expected}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return f"{where}: {value!r} is out of range ({e['msg'].lower()})"
    if kind == "finite_number":
        return f"{where}: must be a finite number, not {value!r}"
    return f"{where}: {e['msg']} (got {json.dumps(value, default=str)[:60]})"


def board_from_dict(data: Any, *, source_dir: Path | None = None) -> Board:
    """Validate a parsed board file and convert it to a :class:`Board`.

    Raises:
        BoardError: one line naming the offending field and, where it applies, the valid
            options or range.
    """
    if not isinstance(data, dict):
        raise BoardError(f"board file must hold a JSON object, not {type(data).__name__}")
    schema = data.get("schema")
    if schema != BOARD_SCHEMA:
        raise BoardError(
            f"schema: {json.dumps(schema)} is not supported; valid options: '{BOARD_SCHEMA}'"
            if schema is not None
            else f"schema: required field is missing; set it to '{BOARD_SCHEMA}'"
        )
    try:
        m = _BoardModel.model_validate(data)
    except pydantic.ValidationError as err:
        raise BoardError(_format_validation_error(err)) from None
    fixtures = tuple(
        Fixture(
            id=f.id,
            type=FixtureType(f.type),
            hole=(f.hole[0], f.hole[1]),
            yaw_deg=(f.yaw_deg if f.yaw_deg is not None else (0.0 if f.type != "peg" else None)),
        )
        for f in m.fixtures
    )
    geometry = dict(DEFAULT_FIXTURE_GEOMETRY)
    for type_name, g in (m.fixture_geometry or {}).items():
        t = FixtureType(type_name)
        geometry[t] = dataclasses.replace(
            geometry[t], **{k: v for k, v in g.model_dump().items() if v is not None}
        )
    return Board(
        name=m.name,
        grid=Grid(m.grid.nx, m.grid.ny, m.grid.pitch_m),
        fixtures=Arrangement(fixtures),
        placement=(
            Placement(m.placement.xyz_m, m.placement.yaw_deg) if m.placement else Placement()
        ),
        cable=CableSpec(m.cable.length_m, m.cable.radius_m) if m.cable else CableSpec(),
        image=m.image,
        camera=(
            Camera(
                H_pixel_from_board=m.camera.H_pixel_from_board,
                image_size_px=m.camera.image_size_px,
                K=m.camera.K,
                T_cam_board=m.camera.T_cam_board,
                reprojection_error_px=m.camera.reprojection_error_px,
            )
            if m.camera
            else None
        ),
        routes=dict(m.routes),
        fixture_geometry=geometry,
        workspace=(
            Workspace(m.workspace.x_m, m.workspace.y_m, m.workspace.z_m)
            if m.workspace
            else Workspace()
        ),
        source_dir=source_dir,
    )


def board_to_dict(board: Board) -> dict[str, Any]:
    """The board file content for a board (``board_from_dict(board_to_dict(b)) == b``).

    Defaults are written out explicitly, so a file saved by the app is self-describing;
    the fixture geometry is written only where it differs from the defaults.
    """
    out: dict[str, Any] = {
        "schema": BOARD_SCHEMA,
        "name": board.name,
        "grid": {"nx": board.grid.nx, "ny": board.grid.ny, "pitch_m": board.grid.pitch_m},
        "placement": {
            "xyz_m": [float(v) for v in board.placement.xyz_m],
            "yaw_deg": float(board.placement.yaw_deg),
        },
        "cable": {"length_m": board.cable.length_m, "radius_m": board.cable.radius_m},
    }
    if board.image is not None:
        out["image"] = board.image
    if board.camera is not None:
        cam: dict[str, Any] = {
            "H_pixel_from_board": [list(r) for r in board.camera.H_pixel_from_board]
        }
        if board.camera.image_size_px is not None:
            cam["image_size_px"] = list(board.camera.image_size_px)
        if board.camera.K is not None:
            cam["K"] = [list(r) for r in board.camera.K]
        if board.camera.T_cam_board is not None:
            cam["T_cam_board"] = [list(r) for r in board.camera.T_cam_board]
        if board.camera.reprojection_error_px is not None:
            cam["reprojection_error_px"] = board.camera.reprojection_error_px
        out["camera"] = cam
    fixtures = []
    for f in board.fixtures:
        d: dict[str, Any] = {"id": f.id, "type": f.type.value, "hole": list(f.hole)}
        if f.yaw_deg is not None:
            d["yaw_deg"] = float(f.yaw_deg)
        fixtures.append(d)
    out["fixtures"] = fixtures
    out["routes"] = dict(board.routes)
    changed = {
        t.value: {
            k: v
            for k, v in dataclasses.asdict(g).items()
            if v != getattr(DEFAULT_FIXTURE_GEOMETRY[t], k)
        }
        for t, g in board.fixture_geometry.items()
        if g != DEFAULT_FIXTURE_GEOMETRY[t]
    }
    if changed:
        out["fixture_geometry"] = changed
    if board.workspace != Workspace():
        out["workspace"] = {
            "x_m": list(board.workspace.x_m),
            "y_m": list(board.workspace.y_m),
            "z_m": list(board.workspace.z_m),
        }
    return out


def board_to_json(board: Board) -> str:
    """The board file text: one top-level field per line, one fixture per line, a trailing
    newline (diff-friendly and still readable)."""
    d = board_to_dict(board)
    lines = []
    for key, value in d.items():
        if key == "fixtures":
            body = ",\n".join("    " + json.dumps(f) for f in value)
            lines.append(f'  "fixtures": [\n{body}\n  ]')
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def board_json_schema() -> dict[str, Any]:
    """JSON Schema of the board file ``craft_ui.board/1``."""
    schema = _BoardModel.model_json_schema(by_alias=True)
    schema["$id"] = "https://craft-ui.invalid/schemas/craft_ui.board-1.json"
    schema["title"] = "craft_ui board file (craft_ui.board/1)"
    return schema


def static_boards_dir() -> Path:
    """The folder of ready-made boards: the repo's ``static_boards/`` in a checkout, or the
    copy shipped inside the installed package."""
    package = Path(__file__).resolve().parent.parent  # craft_ui/
    for candidate in (package.parent / "static_boards", package / "static_boards"):
        if candidate.is_dir():
            return candidate
    return package.parent / "static_boards"


DEFAULT_BOARD_NAME = "demo_tier2"
"""The board ``craft-ui serve`` and the other commands open when no BOARD is given."""


def static_board_names() -> list[str]:
    """Names of the boards in ``static_boards/``."""
    root = static_boards_dir()
    return sorted(p.parent.name for p in root.glob("*/board.json"))


def resolve_board_path(board: str | os.PathLike[str] | None) -> Path:
    """Turn a BOARD argument (path to board.json, a folder, a static board name, or None for
    the default board) into a board.json path.

    Raises:
        BoardError: no such file or board name (the message lists the names).
    """
    if board is None:
        board = DEFAULT_BOARD_NAME
    p = Path(board)
    if p.is_dir() and (p / "board.json").is_file():
        return p / "board.json"
    if p.is_file():
        return p
    named = static_boards_dir() / str(board) / "board.json"
    if named.is_file():
        return named
    if p.suffix == ".json" or os.sep in str(board):
        raise BoardError(f"board file {str(board)!r} does not exist; give a path to a board.json")
    names = ", ".join(static_board_names()) or "(none)"
    raise BoardError(f"unknown board {str(board)!r}; give a board.json path or one of: {names}")


def load_board(board: str | os.PathLike[str] | None = None) -> Board:
    """Read and validate a board file (path, folder, static board name, or None = default).

    Raises:
        BoardError: unreadable file, invalid JSON (with line and column), or invalid content.
    """
    path = resolve_board_path(board)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise BoardError(f"cannot read board file {str(path)!r}: {err}") from None
    return board_from_text(text, source_dir=path.parent.resolve(), origin=str(path))


def board_from_text(
    text: str, *, source_dir: Path | None = None, origin: str = "board file"
) -> Board:
    """Parse board file text (see :func:`load_board`)."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise BoardError(
            f"{origin} is not valid JSON: {err.msg} at line {err.lineno}, column {err.colno}"
        ) from None
    try:
        return board_from_dict(data, source_dir=source_dir)
    except BoardError as err:
        raise BoardError(f"{origin}: {err}") from None


def write_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, flush it to disk, then rename it
    over ``path``: a crash mid-write never leaves a truncated file."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def save_board(board: Board, path: str | os.PathLike[str]) -> Path:
    """Write a board file atomically (:func:`write_atomic`)."""
    return write_atomic(path, board_to_json(board).encode("utf-8"))
