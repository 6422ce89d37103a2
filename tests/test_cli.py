"""The `craft-ui` command: JSON outputs and bad input (exit 2, one line, no traceback)."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from craft_ui.cli import main


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_score_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["score", "demo_tier2", "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    assert set(d) == {"score", "tier", "n_unimanual", "n_bimanual", "turning_deg"}
    assert d["tier"] == 2 and d["n_unimanual"] == 2 and d["n_bimanual"] == 1


def test_score_route_override_and_text(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["score", "--route", "<0, -1>"], capsys)
    assert rc == 0 and "tier 1" in out


def test_schema_command(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["schema"], capsys)
    assert rc == 0 and json.loads(out)["title"].startswith("craft_ui board file")


def _write(tmp_path: Path, text: str) -> str:
    p = tmp_path / "board.json"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["score", "no_such_board"], "unknown board"),
        (["score", "--route", "0, 1"], "needs a sign"),
        (["score", "--route", "0, -1, +9"], "no fixture 9"),
        (["score", "--route", ""], "empty"),
        (["plan", "--param", "lam=1.5"], "lam"),
        (["plan", "--param", "bogus=1"], "unknown planner parameter"),
        (["plan", "--param", "omega"], "name=value"),
        # Every command that plans parses --param the one way, before it simulates or connects.
        (["sim", "--param", "bogus=1"], "unknown planner parameter"),
        (["run", "--backend", "sim", "--param", "omega"], "name=value"),
        (["run", "--backend", "real", "--param", "lam=1.5"], "lam"),
        (["preview", "-o", "preview.png", "--param", "bogus=1"], "unknown planner parameter"),
        (["score", "--bogus"], "unrecognized arguments"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) if "--bogus" in argv else contextlib.nullcontext():
        rc, _, err = _run(argv, capsys)
        assert rc == 2
        assert err.count("\n") == 1 and needle in err and "Traceback" not in err
    if "--bogus" in argv:
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("{not json", "not valid JSON"),
        ('{"schema": "craft_ui.board/1"}', "name"),
        ("[]", "JSON object"),
    ],
)
def test_malformed_board_file(
    tmp_path: Path, text: str, needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, _, err = _run(["score", _write(tmp_path, text)], capsys)
    assert rc == 2 and needle in err and err.count("\n") == 1


def test_console_script_exit_code_no_traceback(tmp_path: Path) -> None:
    bad = _write(tmp_path, '{"schema": "craft_ui.board/1", "name": "x", "grid": {"nx": 1}}')
    proc = subprocess.run(
        [sys.executable, "-m", "craft_ui.cli", "score", bad, "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
