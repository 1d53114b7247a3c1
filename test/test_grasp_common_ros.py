"""grasp_common.ros: the node entry points' command line and executors, run as real processes."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from grasp_common.ros import EXECUTORS, make_executor

BIN = Path(sys.executable).parent


def test_help_lists_the_executor_flag_and_the_parameters() -> None:
    out = subprocess.run([str(BIN / "manus_driver_node"), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    assert "--executor" in out.stdout and "events" in out.stdout and "kp" in out.stdout


@pytest.mark.parametrize("args", [["--executor", "bogus"], ["--executor"], ["--frobnicate"]])
def test_bad_command_lines_exit_2_with_a_message(args: list[str], ros_env: dict[str, str]) -> None:
    out = subprocess.run([str(BIN / "sim_backend_node"), *args], capture_output=True, text=True, timeout=60,
                         env=ros_env)
    assert out.returncode == 2
    assert "error" in out.stderr and ("executor" in out.stderr or "unknown arguments" in out.stderr)


@pytest.mark.parametrize("kind", EXECUTORS)
def test_a_node_serves_on_every_executor_and_stops_on_sigint(kind: str, node_process: object, ros_context: object) -> None:
    from rclpy.node import Node

    from grasp_interfaces.srv import SetObject

    proc = node_process("sim_backend_node", "--executor", kind, "--ros-args", "-p", "clock_mode:=realtime")  # type: ignore[operator]
    client_node = Node("probe", context=ros_context)
    client = client_node.create_client(SetObject, "/sim_backend/set_object")
    try:
        assert client.wait_for_service(timeout_sec=30.0), proc.output()
        t0 = time.monotonic()
        code = proc.stop()
        assert code == 0, proc.output()
        assert time.monotonic() - t0 < 10.0       # SIGINT alone ended it
    finally:
        client_node.destroy_node()


def test_make_executor_refuses_unknown_kinds(ros_context: object) -> None:
    with pytest.raises(ValueError, match="unknown executor"):
        make_executor("fast", ros_context)  # type: ignore[arg-type]
