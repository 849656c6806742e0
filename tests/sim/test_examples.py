"""The README's library example is shipped (examples/library_api.py) and run: the code in the
README is the file's code, and what it prints is what the README says it prints, so the
documented API cannot break, or drift from its documentation, silently."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _readme_blocks() -> tuple[str, str]:
    """(code, printed) of the README's Library API section."""
    s = (ROOT / "README.md").read_text()
    m = re.search(r"## Library API\n\n```python\n(.*?)```\nprints \(`(.*?)`.*?\n```\n(.*?)```",
                  s, re.S)
    assert m, "README: Library API section with a python block and its printed output"
    assert m.group(2).endswith("examples/library_api.py")
    return m.group(1), m.group(3)


@pytest.mark.slow
def test_readme_library_example_is_the_shipped_file_and_prints_what_it_says():
    code, printed = _readme_blocks()
    src = (ROOT / "examples" / "library_api.py").read_text()
    body = src.split('"""', 2)[2].lstrip("\n")  # the file's code after its docstring
    assert body == code
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "library_api.py")],
                       capture_output=True, text=True, timeout=240, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.splitlines() == printed.splitlines()
