"""Loopback means loopback: the suite's nodes, on the suite's DDS settings, bind 127.0.0.1 only.

Read from the kernel's socket tables (/proc/net/udp, udp6, tcp, tcp6) for the sockets each node
process holds, while the nodes talk to each other across processes (lockstep advancing with both
drivers answering, a plan served). The settings are :func:`grasp_common.isolation.loopback`: the
Fast DDS profile ``config/fastdds_loopback.xml`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``.
A control run shows the check sees the sockets that ``LOCALHOST`` alone leaves on other addresses.
"""

from __future__ import annotations

import os
import subprocess
import sys

from grasp_common.isolation import PROFILE_VARIABLES, loopback_profile
from grasp_common.ros import STATE_QOS, stamp_to_ns
from grasp_planner.conversions import make_request
from grasp_planner.node import service_qos
from rclpy.node import Node
from sensor_msgs.msg import JointState
from support.sockets import inet_sockets, off_loopback
from support.waiting import call_answered, wait_for

from grasp_interfaces.srv import PlanGrasp

NODES = ("sim_backend_node", "manus_driver_node", "dlr_hand_driver_node", "grasp_planner_node")

# A participant that publishes for a moment, then prints nothing: its sockets are read meanwhile.
PROBE = """
import sys, time, rclpy
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import String
ctx = Context(); rclpy.init(context=ctx)
node = Node("loopback_probe", context=ctx)
pub = node.create_publisher(String, "/loopback_probe", 10)
print("ready", flush=True)
sys.stdin.readline()
rclpy.try_shutdown(context=ctx)
"""


def test_suite_settings_use_the_profile_and_leave_discovery_to_it() -> None:
    profile = str(loopback_profile())
    assert profile.endswith("config/fastdds_loopback.xml")
    for name in PROFILE_VARIABLES:
        assert os.environ[name] == profile
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"


def test_nodes_bind_no_address_but_loopback(ros_context, spin, node_process) -> None:
    procs = [node_process(name) for name in NODES]
    client = Node("loopback_check", context=ros_context)
    stamps: list[int] = []
    client.create_subscription(JointState, "/manus/joint_states", lambda m: stamps.append(stamp_to_ns(m.header.stamp)),
                               STATE_QOS)
    planner = client.create_client(PlanGrasp, "/grasp_planner/plan_grasp", qos_profile=service_qos())
    spin(client)
    # Lockstep advances only when both drivers answer the backend's states: all of them talk.
    assert wait_for(lambda: bool(stamps) and max(stamps) > 50_000_000, 90.0), (
        "lockstep did not advance:\n" + "\n".join(p.output()[-2000:] for p in procs))
    assert planner.wait_for_service(timeout_sec=60.0)
    response = call_answered(planner, make_request([-0.051, -0.257, 0.0], 0.0224))
    assert response.success, response.message
    assert all(p.alive() for p in procs)

    pids = [p.proc.pid for p in procs] + [os.getpid()]
    sockets = inet_sockets(pids)
    for pid in pids:
        assert any(s.pid == pid and s.table == "udp" for s in sockets), f"no UDP socket found for pid {pid}"
    bad = off_loopback(sockets)
    assert not bad, "sockets off loopback:\n" + "\n".join(map(str, bad))
    print(f"{len(sockets)} sockets of {len(pids)} processes, all on 127.0.0.1: "
          + ", ".join(sorted({f'{s.table}:{s.local_port}' for s in sockets})))


def test_the_check_sees_what_localhost_discovery_alone_binds(ros_env) -> None:
    env = {k: v for k, v in ros_env.items() if k not in PROFILE_VARIABLES}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    probe = subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True)
    try:
        assert probe.stdout is not None and probe.stdout.readline().strip() == "ready"
        bad = off_loopback(inet_sockets([probe.pid]))
    finally:
        probe.communicate("\n", timeout=30.0)
    assert bad, "LOCALHOST without the profile left every socket on 127.0.0.1: the check may be blind"
    assert any(s.local == "0.0.0.0" for s in bad)
