"""Board file: strict validation with errors that name the field, lossless round trip, schema."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from craft_ui.board import (
    BOARD_SCHEMA,
    Board,
    Camera,
    FixtureType,
    Grid,
    Placement,
    board_from_dict,
    board_from_text,
    board_json_schema,
    board_to_dict,
    board_to_json,
    load_board,
    resolve_board_path,
    save_board,
    static_board_names,
)
from craft_ui.errors import BoardError

EXAMPLE = {
    "schema": "craft_ui.board/1",
    "name": "demo",
    "grid": {"nx": 30, "ny": 40, "pitch_m": 0.0125},
    "placement": {"xyz_m": [0.15, -0.24, 0.0], "yaw_deg": 0},
    "cable": {"length_m": 1.5, "radius_m": 0.0025},
    "image": "overhead.png",
    "camera": {"H_pixel_from_board": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
    "fixtures": [
        {"id": 0, "type": "connector", "hole": [1, 2], "yaw_deg": 90},
        {"id": 1, "type": "peg", "hole": [20, 15]},
        {"id": 2, "type": "c_clip", "hole": [12, 29], "yaw_deg": 0},
        {"id": 3, "type": "u_clip", "hole": [24, 30], "yaw_deg": 45},
    ],
    "routes": {"default": "0, -1, +2, 3"},
}


def test_design_example_parses() -> None:
    b = board_from_dict(copy.deepcopy(EXAMPLE))
    assert b.name == "demo"
    assert b.grid == Grid(30, 40, 0.0125)
    assert b.fixtures.by_id(3).type is FixtureType.U_CLIP
    assert b.fixtures.by_id(3).yaw_deg == 45
    assert b.fixtures.by_id(1).yaw_deg is None
    assert b.camera is not None and b.camera.H.shape == (3, 3)
    np.testing.assert_allclose(b.xy_of(1), [19 * 0.0125, 14 * 0.0125])


def test_optional_fields_take_defaults() -> None:
    d = copy.deepcopy(EXAMPLE)
    for key in ("image", "camera", "placement", "cable", "routes"):
        d.pop(key)
    b = board_from_dict(d)
    assert b.image is None and b.camera is None
    assert b.placement == Placement()
    assert b.routes == {}


@pytest.mark.parametrize("name", static_board_names())
def test_static_boards_round_trip(name: str, tmp_path: Path) -> None:
    b = load_board(name)
    assert board_from_dict(board_to_dict(b)) == b
    out = save_board(b, tmp_path / "board.json")
    assert load_board(out) == b
    # Writing what was read gives the same text again (stable format).
    assert board_to_json(load_board(out)) == out.read_text()


def test_round_trip_with_camera_and_geometry(tmp_path: Path) -> None:
    d = copy.deepcopy(EXAMPLE)
    d["camera"] = {
        "H_pixel_from_board": [[2000.0, 0.0, 100.0], [0.0, -2000.0, 700.0], [0.0, 0.0, 1.0]],
        "image_size_px": [1280, 720],
        "reprojection_error_px": 0.4,
    }
    d["fixture_geometry"] = {"peg": {"height_m": 0.05}}
    b = board_from_dict(d)
    assert b.fixture_geometry[FixtureType.PEG].height_m == 0.05
    assert b.fixture_geometry[FixtureType.PEG].radius_m == 0.010
    assert board_from_text(board_to_json(b)) == b


def test_camera_maps_both_ways() -> None:
    cam = Camera(((2000.0, 10.0, 100.0), (5.0, -2000.0, 700.0), (0.001, 0.0, 1.0)))
    xy = np.array([[0.0, 0.0], [0.3, 0.2], [0.1, 0.45]])
    np.testing.assert_allclose(cam.board_from_pixel(cam.pixel_from_board(xy)), xy, atol=1e-12)


def _err(mutate) -> str:
    d = copy.deepcopy(EXAMPLE)
    mutate(d)
    with pytest.raises(BoardError) as info:
        board_from_dict(d)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_unknown_fixture_type_lists_options() -> None:
    msg = _err(lambda d: d["fixtures"][1].update(type="pegg"))
    assert msg.startswith("fixtures[1].type")
    for option in ("peg", "c_clip", "u_clip", "y_clip", "connector"):
        assert option in msg


def test_unknown_field_lists_valid_fields() -> None:
    msg = _err(lambda d: d["grid"].update(pitch=0.01))
    assert msg.startswith("grid.pitch") and "pitch_m" in msg


def test_missing_field_is_named() -> None:
    msg = _err(lambda d: d.pop("grid"))
    assert msg.startswith("grid") and "missing" in msg


def test_schema_version_is_checked() -> None:
    msg = _err(lambda d: d.update(schema="craft_ui.board/2"))
    assert msg.startswith("schema") and BOARD_SCHEMA in msg


def test_hole_off_grid() -> None:
    msg = _err(lambda d: d["fixtures"][1].update(hole=[31, 2]))
    assert "fixtures[id=1].hole" in msg and "[30, 40]" in msg


def test_duplicate_id_and_shared_hole() -> None:
    assert "id 1 is used twice" in _err(lambda d: d["fixtures"][2].update(id=1))
    assert "share hole" in _err(lambda d: d["fixtures"][2].update(hole=[20, 15]))


def test_fixture_zero_must_be_connector() -> None:
    msg = _err(lambda d: d["fixtures"][0].update(type="peg", yaw_deg=None))
    assert "connector" in msg


def test_peg_takes_no_yaw() -> None:
    assert "yaw" in _err(lambda d: d["fixtures"][1].update(yaw_deg=10))


def test_out_of_range_and_non_finite() -> None:
    assert _err(lambda d: d["grid"].update(pitch_m=-1)).startswith("grid.pitch_m")
    assert _err(lambda d: d["cable"].update(length_m=float("nan"))).startswith("cable.length_m")


def test_bad_route_in_file_is_named() -> None:
    msg = _err(lambda d: d["routes"].update(default="0, 1, 2"))
    assert msg.startswith("routes.default") and "sign" in msg


def test_bad_json_reports_line_and_column() -> None:
    with pytest.raises(BoardError, match=r"line 2, column"):
        board_from_text('{\n  "schema": ,}')


def test_unknown_board_name_lists_names() -> None:
    with pytest.raises(BoardError, match="demo_tier2"):
        resolve_board_path("no_such_board")


def test_missing_board_file() -> None:
    with pytest.raises(BoardError, match="does not exist"):
        resolve_board_path("missing/board.json")


def test_save_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    b = load_board()
    target = save_board(b, tmp_path / "b.json")
    before = target.read_text()

    def boom(*_a: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr("os.replace", boom)
    with pytest.raises(OSError):
        save_board(b.with_(name="other"), target)
    assert target.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["b.json"]


def test_json_schema_describes_the_file() -> None:
    schema = board_json_schema()
    assert set(schema["required"]) >= {"schema", "name", "grid", "fixtures"}
    assert "fixtures" in schema["properties"]
    text = json.dumps(schema)
    assert "u_clip" in text
    shipped = Path(__file__).resolve().parents[1] / "docs" / "board.schema.json"
    assert json.loads(shipped.read_text()) == schema, "regenerate docs/board.schema.json"


def test_grid_nearest_hole_and_off_board() -> None:
    g = Grid(30, 40, 0.0125)
    assert g.nearest_hole((0.0, 0.0)) == (1, 1)
    assert g.nearest_hole((0.0124, 0.0126)) == (2, 2)
    assert g.nearest_hole((29 * 0.0125 + 0.006, 0.1)) == (30, 9)
    assert g.nearest_hole((-0.01, 0.1)) is None
    assert g.nearest_hole((0.1, 0.5)) is None


def test_placement_transform_round_trip() -> None:
    p = Placement((0.2, -0.1, 0.05), 30.0)
    pts = np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.03]])
    np.testing.assert_allclose(p.board_from_robot(p.robot_from_board(pts)), pts, atol=1e-12)
    np.testing.assert_allclose(p.robot_from_board([0.0, 0.0, 0.0]), [0.2, -0.1, 0.05])


def test_board_edits_are_revalidated() -> None:
    b: Board = load_board()
    with pytest.raises(BoardError):
        b.with_(grid=Grid(5, 5, 0.0125))
