"""Config lookup and ROS parameter files."""

from __future__ import annotations

from pathlib import Path

import pytest
from grasp_common.config import ConfigError, config_dir, flatten, load_yaml, node_parameters

ROOT = Path(__file__).resolve().parents[1]


def test_config_dir_is_the_repository_config() -> None:
    assert config_dir() == ROOT / "config"


def test_env_override(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("GRASP_CONFIG_DIR", str(tmp_path))
    assert config_dir() == tmp_path


def test_every_parameter_file_is_readable() -> None:
    for path in sorted((ROOT / "config").glob("*.yaml")):
        data = load_yaml(path)
        sections = [k for k, v in data.items() if isinstance(v, dict) and "ros__parameters" in v]
        for name in sections:  # a ROS parameter file: one section per node, each readable
            params = node_parameters(path, name)
            assert params and all("." not in k or k.split(".")[0] for k in params)


def test_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_yaml(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="bad.yaml"):
        load_yaml(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_yaml(lst)
    p = tmp_path / "n.yaml"
    p.write_text("other:\n  ros__parameters: {a: 1}\n")
    with pytest.raises(ConfigError, match="no 'mine: ros__parameters:'"):
        node_parameters(p, "mine")


def test_flatten_and_wildcard(tmp_path: Path) -> None:
    assert flatten({"a": {"b": 1, "c": {"d": 2}}, "e": 3}) == {"a.b": 1, "a.c.d": 2, "e": 3}
    p = tmp_path / "w.yaml"
    p.write_text("/**:\n  ros__parameters:\n    gains: {kp: 2.0}\n")
    assert node_parameters(p, "anything") == {"gains.kp": 2.0}


def test_param_reader_types_and_errors_name_the_parameter() -> None:
    from grasp_common.config import ParamReader

    rd = ParamReader({"a.x": 2, "a.y": -1.5, "a.flag": True, "a.n": float("nan")}, source="f.yaml", prefix="a.")
    assert rd.integer("x") == 2 and isinstance(rd.number("x"), float) and rd.number("y") == -1.5
    cases = {
        lambda: rd.get("z"): "f.yaml: missing parameter 'a.z'",
        lambda: rd.number("y", positive=True): "f.yaml: parameter 'a.y' must be > 0, got -1.5",
        lambda: rd.number("n"): "f.yaml: parameter 'a.n' must be a finite number, got nan",
        lambda: rd.number("flag"): "parameter 'a.flag' must be a finite number, got True",   # a bool is no number
        lambda: rd.integer("y"): "parameter 'a.y' must be an integer, got -1.5",
        lambda: rd.number("y", positive=True, what="must be a positive length (m)"): "must be a positive length (m)",
    }
    for call, message in cases.items():
        with pytest.raises(ConfigError) as err:
            call()
        assert message in str(err.value)
