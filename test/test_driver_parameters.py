"""Both drivers' parameters tell the truth, through their parameter services (processes, DDS on loopback):
a run-time change either takes effect (validated, bounded) or is refused with the reason, and what
reads back is what the driver uses (its /diagnostics); use_sim_time cannot change."""

from __future__ import annotations

import math
from typing import Any

import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from support.driver_rig import DRIVERS, Observer, start_backend, start_driver
from support.waiting import wait_for, wait_future

REFUSED = {   # driver: (name, value, words of the reason)
    "arm": [("kp", 1e9, "(0, 5000] N/m"), ("kd", -1000.0, "[0, 500]"), ("state_timeout", 1e9, "[0.01, 2]"),
            ("state_timeout", math.nan, "finite"), ("arm_file", "/etc/passwd", "read-only"),
            ("control_rate", 0.001, "read-only"), ("use_sim_time", True, "use_sim_time cannot change")],
    "hand": [("gains.mcp.tau_max", math.inf, "finite"), ("gains.mcp.tau_max", 5.0, "actuator's limit"),
             ("gains.pip.kd", -1.0, "[0, 5]"), ("lockstep_state_timeout", 1e9, "[0.1, 10]"),
             ("hand_file", "/etc/passwd", "read-only"), ("control_rate", 0.001, "read-only"),
             ("use_sim_time", True, "use_sim_time cannot change"), ("stall.max_cycle_gap", 0.0, "(0, 1]")],
}
ACCEPTED = {"arm": [("kp", 400.0), ("state_timeout", 0.5)],
            "hand": [("gains.mcp.kp", 2.0), ("state_timeout", 0.5), ("stall.max_cycle_gap", 0.02)]}
SHOWN = {"arm": ("gains", "kp 400 N/m"), "hand": ("gains", "mcp kp 2 ")}


def diag_values(obs: Observer, which: str) -> dict[str, str]:
    return obs.latest_values.get(which, {})


@pytest.mark.parametrize("which", list(DRIVERS))
def test_runtime_changes_take_effect_or_are_refused_with_the_reason(
        which: str, ros_context: Any, spin: Any, node_process: Any) -> None:
    backend = start_backend(node_process, "wall")
    driver = start_driver(node_process, which, "wall")
    obs = Observer(ros_context)
    client = AsyncParameterClient(obs, f"/{DRIVERS[which][2]}")
    spin(obs)
    assert client.wait_for_services(timeout_sec=60.0), driver.output()[-2000:]
    names = sorted({n for n, *_ in REFUSED[which]} | {n for n, _ in ACCEPTED[which]})
    # the first call is sent again when unanswered (idempotent): right after start-up the driver's response
    # writer may not have discovered this client's reader yet, and Fast DDS drops the response (seen in CI-like runs)
    # (an answered call comes within milliseconds; a lost one never: sent again every 2 s, for 60 s at most)
    sent: list[Any] = []
    for _ in range(30):
        sent.append(client.get_parameters(names))
        if wait_for(lambda: any(f.done() for f in sent), 2.0):
            break
    done = [f for f in sent if f.done()]
    assert done, driver.output()[-2000:]
    before = done[0].result().values
    for name, value, words in REFUSED[which]:
        res = wait_future(client.set_parameters([Parameter(name, value=value)]), 30.0).results[0]
        assert not res.successful, (name, value)
        assert words in res.reason, (name, value, res.reason)
    after = wait_future(client.get_parameters(names), 30.0).values
    assert [str(v) for v in after] == [str(v) for v in before]           # nothing changed
    for name, value in ACCEPTED[which]:
        res = wait_future(client.set_parameters([Parameter(name, value=value)]), 30.0).results[0]
        assert res.successful, (name, res.reason)
    got = wait_future(client.get_parameters([n for n, _ in ACCEPTED[which]]), 30.0).values
    assert [v.double_value for v in got] == [v for _, v in ACCEPTED[which]]
    # ... and the driver uses them: its diagnostics show the new gain and watchdog timeout
    key, text = SHOWN[which]
    assert wait_for(lambda: text in diag_values(obs, which).get(key, "")
                    and diag_values(obs, which).get("watchdog_timeout_s", "").startswith("0.5 "), 30.0), \
        diag_values(obs, which)
    assert backend.alive() and driver.alive()
