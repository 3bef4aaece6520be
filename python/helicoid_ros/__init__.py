"""The ROS 2 environment of helicoid: rclpy + Fast DDS (ROS 2 Jazzy from PyPI wheels) and the
type support of ros/helicoid_msgs, all inside the project's venv.

launch_scripts/setup_venv.sh installs ros/requirements.txt into the venv and
launch_scripts/setup_ros.sh builds helicoid_msgs into the venv's own prefix, next to std_msgs
and the other wheel packages. What a process needs, and when:

* Run the venv's python (`python()`), never another interpreter. At start-up the wheels'
  bootstrapper (ros_wheels_bootstrapper.pth) re-executes that python once with
  LD_LIBRARY_PATH = VENV/lib plus the wheels' site-packages/ros_*.libs folders, and marks the
  environment with _ROS_WHEELS_BOOTSTRAP_COMPLETE=1. Then `import rclpy` and
  `from helicoid_msgs.msg import FootForces` work in-process with no PYTHONPATH and no
  LD_LIBRARY_PATH of ours.
* LD_LIBRARY_PATH only counts when a process starts (the dynamic loader reads it once):
  rosidl_typesupport_c dlopen()s libhelicoid_msgs__rosidl_typesupport_fastrtps_c.so (and
  std_msgs' alike) by bare name when a publisher or subscription is created, so setting
  os.environ in a running process does not help. A child that inherits the bootstrap mark but
  not VENV/lib on LD_LIBRARY_PATH (another venv's process, or an env built from scratch)
  would fail: `env()` drops the mark in that case so that the child bootstraps itself.
* AMENT_PREFIX_PATH=VENV only for ament_index lookups (ament_index_python, share folders);
  the wheels do not set it and rclpy publishing/subscribing does not need it.
* rcl reads ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE at each rclpy.init() (and
  RMW_IMPLEMENTATION when it first loads the RMW), so these may be set in os.environ of a
  running process before that.

Only Fast DDS is available (rmw_fastrtps_cpp; rcl refuses rmw_cyclonedds_cpp). The REP-2011
type descriptions are VENV/share/<pkg>/msg/<Type>.json (srv/ for services); `type_hash()`
reads the RIHS01 hash from them.

    import helicoid_ros
    subprocess.run([helicoid_ros.python(), "script.py"], env=helicoid_ros.env(domain_id=42))

Shell scripts: `source launch_scripts/ros_env.sh VENV` does the same as `env()`.
Command line (the venv's python; setup_venv.sh installs python/ there, editable):
`python -m helicoid_ros [check|prefix|hashes TYPE...]`.
"""

import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BOOTSTRAP_MARK = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"
PACKAGE = "helicoid_msgs"

__all__ = ["venv", "prefix", "python", "env", "overlay", "check", "share_dir", "type_hash", "type_hashes"]


def _has_ros(path):
    return (Path(path) / "share" / "rclpy").is_dir()


def venv():
    """The venv that holds ROS: this interpreter's when it is a venv with the ROS wheels, else
    $HELICOID_VENV, else the repository's .venv (what setup_venv.sh makes)."""
    if sys.prefix != sys.base_prefix and _has_ros(sys.prefix):
        return Path(sys.prefix)
    return Path(os.environ.get("HELICOID_VENV") or ROOT / ".venv").absolute()


def prefix():
    """The install prefix of helicoid_msgs: the venv itself (VENV/lib, VENV/share,
    VENV/lib/python3.X/site-packages)."""
    return venv()


def python():
    """The venv's interpreter: start every rclpy process with it."""
    return venv() / "bin" / "python"


def _prepend(value, item):
    parts = [p for p in (value or "").split(os.pathsep) if p]
    return os.pathsep.join([item] + [p for p in parts if p != item])


def env(base=None, *, domain_id=None, localhost=None):
    """The environment for a subprocess that uses ROS 2 (rclpy, helicoid_msgs): a copy of
    `base` (default os.environ) with AMENT_PREFIX_PATH led by the venv, the wheels' bootstrap
    mark dropped unless LD_LIBRARY_PATH already has VENV/lib, and optionally ROS_DOMAIN_ID
    (`domain_id`) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (`localhost=True`)."""
    e = dict(os.environ if base is None else base)
    v = str(venv())
    e["AMENT_PREFIX_PATH"] = _prepend(e.get("AMENT_PREFIX_PATH"), v)
    if os.path.join(v, "lib") not in (e.get("LD_LIBRARY_PATH") or "").split(os.pathsep):
        e.pop(BOOTSTRAP_MARK, None)
    if domain_id is not None:
        e["ROS_DOMAIN_ID"] = str(int(domain_id))
    if localhost is not None:
        if localhost:
            e["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        else:
            e.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    return e


def overlay(e, extra):
    """`e` (an environment dict, changed in place and returned) with the variables of `extra`
    set, a value of None removing one."""
    for k, v in (extra or {}).items():
        if v is None:
            e.pop(k, None)
        else:
            e[k] = str(v)
    return e


def check():
    """Raise RuntimeError naming what is missing unless the venv has rclpy and a built
    helicoid_msgs; returns the venv."""
    v = venv()
    need = [v / "bin" / "python", v / "share" / "rclpy", v / "share" / PACKAGE / "msg" / "FootForces.json",
            v / "lib" / f"lib{PACKAGE}__rosidl_typesupport_fastrtps_c.so"]
    missing = [str(p) for p in need if not p.exists()]
    if missing:
        raise RuntimeError(f"ROS 2 / {PACKAGE} not set up in {v} (missing {', '.join(missing)}): "
                           f"run launch_scripts/setup_venv.sh (HELICOID_VENV={v})")
    return v


def share_dir(package):
    """VENV/share/<package>: package.xml, msg/ and srv/ (.msg, .idl and type-description .json)."""
    return prefix() / "share" / package


def type_hashes(type_name):
    """{type name: RIHS01 hash} from the type-description JSON of `type_name`
    ("pkg/msg/Type" or "pkg/srv/Type"): the type itself and every type it refers to."""
    pkg, kind, name = type_name.split("/")
    data = json.loads((share_dir(pkg) / kind / f"{name}.json").read_text())
    return {h["type_name"]: h["hash_string"] for h in data["type_hashes"]}


def type_hash(type_name):
    """The REP-2011 hash ("RIHS01_<64 hex>") of "pkg/msg/Type" or "pkg/srv/Type"."""
    return type_hashes(type_name)[type_name]


def _main(argv):
    cmd = argv[0] if argv else "check"
    if cmd == "check":
        print(check())
    elif cmd == "prefix":
        print(prefix())
    elif cmd == "hashes":
        for t in argv[1:]:
            print(t, type_hash(t))
    else:
        print("usage: python -m helicoid_ros [check|prefix|hashes TYPE...]", file=sys.stderr)
        return 2
    return 0
