"""The suite's own guards (tests/conftest.py): real-PX4 coverage cannot vanish silently."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _run(tmp_path: Path, require: bool) -> subprocess.CompletedProcess:
    (tmp_path / "conftest.py").write_text(
        f"import sys\nsys.path.insert(0, {str(REPO)!r})\n"
        "from tests.conftest import pytest_runtest_makereport, pytest_terminal_summary  # noqa\n")
    (tmp_path / "test_px4_like.py").write_text(
        "import pytest\n\ndef test_needs_px4():\n"
        "    pytest.skip('no PX4 SITL: set PX4_SITL or provide ../shared/px4-sitl/run')\n\n"
        "def test_other():\n    pytest.skip('something else')\n")
    env = {k: v for k, v in os.environ.items() if k != "OFFBOARD_REQUIRE_PX4"}
    if require:
        env["OFFBOARD_REQUIRE_PX4"] = "1"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           str(tmp_path)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=60)


def test_without_px4_a_users_run_skips_and_says_so_in_one_line(tmp_path):
    p = _run(tmp_path, require=False)
    assert p.returncode == 0, p.stdout
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("PX4 SITL not found")]
    assert len(lines) == 1 and "1 tests of real PX4 were skipped" in lines[0], p.stdout


def test_under_ci_a_missing_px4_fails_the_run(tmp_path):
    p = _run(tmp_path, require=True)
    assert p.returncode == 1, p.stdout
    assert "1 failed, 1 skipped" in p.stdout, p.stdout
