"""The suite's own scheduling: ``--dist loadgroup`` (pyproject) keeps an ``xdist_group`` on one worker.

The trial modules rely on it to run their module fixture's trial once. pytest 9.2 with pytest-xdist
3.8 ignores the marks without a word (pytest-dev/pytest-xdist#1386; requirements.lock holds pytest
at 9.1.1): this fails if a pin moves to such a pair. And a worker that dies ends the run, naming the
test it ran (``--max-worker-restart=0``): with restarts the run hung after the crash.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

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


CRASHING = """
import os
import time
import pytest

pytestmark = pytest.mark.xdist_group("together")


@pytest.mark.parametrize("i", range(4))
def test_grouped(i):
    time.sleep(0.5)
    if i == 1:
        os._exit(1)   # the worker dies, as in a crash of a test process
"""

SLOW = """
import time
import pytest


@pytest.mark.parametrize("i", range(8))
def test_slow(i):
    time.sleep(0.3)
"""


def test_a_worker_that_dies_ends_the_run_naming_its_test(tmp_path: Path) -> None:
    found = re.search(r'^addopts = "(.*)"$', (ROOT / "pyproject.toml").read_text(), re.MULTILINE)  # Python 3.10: no tomllib
    assert found is not None
    addopts = found.group(1)
    (tmp_path / "test_crashing.py").write_text(CRASHING)
    (tmp_path / "test_slow.py").write_text(SLOW)
    # (with restarts: the crashed test ran again on the replacement, which died too, and the run hung)
    out = subprocess.run([sys.executable, "-m", "pytest", "-n", "2", *shlex.split(addopts), "-p", "no:randomly",
                          str(tmp_path)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 1, out.stdout[-3000:] + out.stderr[-2000:]
    assert "crashed while running 'test_crashing.py::test_grouped[1]@together'" in out.stdout, out.stdout[-3000:]
