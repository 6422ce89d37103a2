"""The board layer: domain types of a cable-routing board (:mod:`~craft_ui.board.types`),
the route grammar (:mod:`~craft_ui.board.route`) and the board file ``craft_ui.board/1``
(:mod:`~craft_ui.board.file`). Pure data and parsing; it imports no other layer.

Every name is importable from ``craft_ui.board`` itself.
"""

from craft_ui.board.file import BOARD_SCHEMA as BOARD_SCHEMA
from craft_ui.board.file import DEFAULT_BOARD_NAME as DEFAULT_BOARD_NAME
from craft_ui.board.file import board_from_dict as board_from_dict
from craft_ui.board.file import board_from_text as board_from_text
from craft_ui.board.file import board_json_schema as board_json_schema
from craft_ui.board.file import board_to_dict as board_to_dict
from craft_ui.board.file import board_to_json as board_to_json
from craft_ui.board.file import load_board as load_board
from craft_ui.board.file import resolve_board_path as resolve_board_path
from craft_ui.board.file import save_board as save_board
from craft_ui.board.file import static_board_names as static_board_names
from craft_ui.board.file import static_boards_dir as static_boards_dir
from craft_ui.board.file import write_atomic as write_atomic
from craft_ui.board.route import Route as Route
from craft_ui.board.route import RouteItem as RouteItem
from craft_ui.board.route import parse_route as parse_route
from craft_ui.board.types import DEFAULT_FIXTURE_GEOMETRY as DEFAULT_FIXTURE_GEOMETRY
from craft_ui.board.types import FIXTURE_TYPE_NAMES as FIXTURE_TYPE_NAMES
from craft_ui.board.types import Z0_M as Z0_M
from craft_ui.board.types import Arrangement as Arrangement
from craft_ui.board.types import Board as Board
from craft_ui.board.types import CableSpec as CableSpec
from craft_ui.board.types import Camera as Camera
from craft_ui.board.types import Fixture as Fixture
from craft_ui.board.types import FixtureGeometry as FixtureGeometry
from craft_ui.board.types import FixtureType as FixtureType
from craft_ui.board.types import Grid as Grid
from craft_ui.board.types import Matrix3 as Matrix3
from craft_ui.board.types import Placement as Placement
from craft_ui.board.types import Workspace as Workspace
