"""What every browser test module shares: its marks and where screenshots go."""

from __future__ import annotations

from pathlib import Path

import pytest

from craft_ui.app import testing as bt

BROWSER_MARKS = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        bt.chromium_path() is None, reason="Debian's chromium is not installed (/usr/bin/chromium)"
    ),
]
"""The ``pytestmark`` of a browser test module."""

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
"""Screenshots for a person to look at (not compared)."""
