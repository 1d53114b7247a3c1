"""grasp_common.isolation and grasp_common.processes: domains of their own, orphan nodes seen."""

from __future__ import annotations

from pathlib import Path

import pytest
from grasp_common.processes import nodes_on_domain

from grasp_common import isolation


def _fake_proc(root: Path, pid: int, argv: list[str], env: dict[str, str]) -> None:
    d = root / str(pid)
    d.mkdir()
    (d / "cmdline").write_bytes(b"\0".join(a.encode() for a in argv) + b"\0")
    (d / "environ").write_bytes(b"\0".join(f"{k}={v}".encode() for k, v in env.items()) + b"\0")


def test_nodes_on_domain_matches_node_scripts_on_that_domain_only(tmp_path: Path) -> None:
    py = "/venv/bin/python"
    _fake_proc(tmp_path, 10, [py, "/venv/bin/manus_driver_node", "--ros-args"], {"ROS_DOMAIN_ID": "7"})
    _fake_proc(tmp_path, 11, [py, "/venv/bin/sim_backend_node"], {"ROS_DOMAIN_ID": "8"})
    # A path that merely contains "_node" (a test's tmp folder) is not a node.
    _fake_proc(tmp_path, 12, [py, "/venv/bin/reach-and-grasp", "--output", "/tmp/test_nodes_x"], {"ROS_DOMAIN_ID": "7"})
    _fake_proc(tmp_path, 13, [py, "/venv/bin/dlr_hand_driver_node"], {"ROS_DOMAIN_ID": "77"})
    (tmp_path / "self").mkdir()                        # non-numeric entries are ignored
    found = nodes_on_domain(7, tmp_path)
    assert found == ["/venv/bin/python /venv/bin/manus_driver_node --ros-args"]
    assert nodes_on_domain(9, tmp_path) == []
    assert nodes_on_domain(7, tmp_path / "missing") == []


def test_reserve_domain_skips_a_domain_with_orphan_nodes(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(isolation, "LOCK_DIR", tmp_path)
    monkeypatch.setattr(isolation, "DOMAIN_RANGE", range(40, 43))
    monkeypatch.setattr(isolation, "_held", [])
    monkeypatch.setattr(isolation.os, "getpid", lambda: 42 * 3)       # the search starts at domain 40
    monkeypatch.setattr(isolation, "nodes_on_domain", lambda d: ["python manus_driver_node"] if d == 40 else [])
    assert isolation.reserve_domain() == 41
    assert "domain 40 skipped" in capsys.readouterr().err
    assert isolation.reserve_domain() == 42           # 41 is held (locked) by this process now
    with pytest.raises(RuntimeError, match="no free ROS domain"):
        isolation.reserve_domain(40)
    for fh in isolation._held:
        fh.close()
