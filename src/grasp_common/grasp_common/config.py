"""Finding and reading the suite's YAML files under ``config/``.

Lookup order for the config folder: the ``GRASP_CONFIG_DIR`` environment variable, the
repository's ``config/`` (source checkouts and editable installs), the ``grasp_common`` share
folder found through the ament index (``colcon build`` installs it there: ``ros2 run`` from an
install tree), then ``<sys.prefix>/share/grasp_common/config`` (a plain pip install).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

import yaml

SAFE_LOADER: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""PyYAML's safe loader, libyaml's C implementation where PyYAML has it (the same documents, about
10x faster than the pure-Python one: every node parses its YAML files at start-up)."""


class ConfigError(ValueError):
    """A configuration file is missing, unreadable or invalid; the message names the field."""


def config_dir() -> Path:
    """Return the folder holding the suite's YAML files."""
    env = os.environ.get("GRASP_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "config"
        if (candidate / "hand_dlr_hit_ii.yaml").is_file():
            return candidate
    for share in (_ament_share(), Path(sys.prefix) / "share" / "grasp_common"):
        if share is not None and (share / "config" / "hand_dlr_hit_ii.yaml").is_file():
            return share / "config"
    raise ConfigError("cannot find the config/ folder (not in the source tree, not in the grasp_common share folder "
                      "of the ament index): set GRASP_CONFIG_DIR to the folder holding hand_dlr_hit_ii.yaml")


def _ament_share() -> Path | None:
    """The ``grasp_common`` share folder registered in the ament index (``AMENT_PREFIX_PATH``), if any."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory("grasp_common"))
    except (LookupError, ValueError):  # PackageNotFoundError is a KeyError
        return None


def resolve(path: str | os.PathLike[str]) -> Path:
    """Resolve a config file name: absolute or existing paths as given, others inside :func:`config_dir`."""
    p = Path(path).expanduser()
    if p.is_absolute() or p.exists():
        return p
    return config_dir() / p


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Load a YAML mapping, raising :class:`ConfigError` with the file name on any problem."""
    p = resolve(path)
    try:
        with open(p, encoding="utf-8") as fh:
            data = yaml.load(fh, Loader=SAFE_LOADER)
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def node_parameters(path: str | os.PathLike[str], node_name: str) -> dict[str, Any]:
    """Return the ``ros__parameters`` of ``node_name`` (or of ``/**``) in a ROS parameter file.

    Nested mappings are flattened with dots (``gains.kp``), as ROS does.
    """
    data = load_yaml(path)
    section = None
    for key in (node_name, "/" + node_name.lstrip("/"), "/**"):
        if key in data:
            section = data[key]
            break
    if not isinstance(section, dict) or "ros__parameters" not in section:
        raise ConfigError(f"{resolve(path)}: no '{node_name}: ros__parameters:' section")
    return flatten(section["ros__parameters"])


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested mappings into dotted keys."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


class ParamReader:
    """Typed reads from a flat parameter mapping; every error is a :class:`ConfigError` naming the key.

    Parameters
    ----------
    params : dict
        Flat (dotted) parameter names to values, as ROS declares them.
    source : str
        Where the values come from, prefixed to error messages ("" for none).
    prefix : str
        Prepended to every key read (e.g. ``"markers."``).
    """

    def __init__(self, params: dict[str, Any], source: str = "", prefix: str = "") -> None:
        self.params, self.prefix = params, prefix
        self._where = f"{source}: " if source else ""

    def error(self, key: str, what: str, value: Any) -> ConfigError:
        """The error for ``key``: it ``what`` (e.g. "must be > 0"), got ``value``."""
        return ConfigError(f"{self._where}parameter '{self.prefix}{key}' {what}, got {value!r}")

    def get(self, key: str) -> Any:
        """The raw value of ``key``."""
        if self.prefix + key not in self.params:
            raise ConfigError(f"{self._where}missing parameter '{self.prefix}{key}'")
        return self.params[self.prefix + key]

    def number(self, key: str, positive: bool = False, what: str | None = None) -> float:
        """A finite float (``positive``: > 0); ``what`` replaces the default wording of the error."""
        v = self.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(key, what or "must be a finite number", v)
        if positive and v <= 0:
            raise self.error(key, what or "must be > 0", v)
        return float(v)

    def integer(self, key: str) -> int:
        """An int (not a bool)."""
        v = self.get(key)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, "must be an integer", v)
        return int(v)
