"""The suite's own scheduling: ``--dist loadgroup`` (pyproject) keeps an ``xdist_group`` on one worker.

The trial modules rely on it to run their module fixture's trial once. pytest 9.2 with pytest-xdist
3.8 ignores the marks without a word (pytest-dev/pytest-xdist#1386; requirements.lock holds pytest
at 9.1.1): this fails if a pin moves to such a pair.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

GROUPED = """
import os
import pytest

pytestmark = pytest.mark.xdist_group("together")


@pytest.mark.parametrize("i", range(6))
def test_grouped(i):
    print("WORKER", os.environ["PYTEST_XDIST_WORKER"])
"""

FREE = """
import pytest


@pytest.mark.parametrize("i", range(6))
def test_free(i):
    pass
"""


def test_an_xdist_group_runs_on_one_worker(tmp_path: Path) -> None:
    (tmp_path / "test_grouped.py").write_text(GROUPED)
    (tmp_path / "test_free.py").write_text(FREE)
    out = subprocess.run([sys.executable, "-m", "pytest", "-n", "2", "--dist", "loadgroup", "-v", "-p", "no:cacheprovider",
                          "-p", "no:randomly", "-s", str(tmp_path)],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    grouped = [line.split()[0] for line in out.stdout.splitlines() if "test_grouped.py::" in line and "PASSED" in line]
    assert len(grouped) == 6, out.stdout[-3000:]
    assert len(set(grouped)) == 1, f"the group ran on workers {sorted(set(grouped))}:\n{out.stdout[-3000:]}"
