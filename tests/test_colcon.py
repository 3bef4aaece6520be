"""The colcon packages (docs/ros.md, "The colcon package"): a ROS 2 workspace whose src/ holds
the repository (a symlink here, a clone for a user) builds with colcon from PyPI
(ros/requirements.txt: colcon-core, colcon-ros, colcon-cmake, and colcon-cargo on purpose), and
ament_index_python, as `ros2 run` and launch_ros use it, finds the node's executable and its
share files in the install.

* colcon finds exactly `helicoid_msgs` and `helicoid` in the repository, with colcon-cargo's
  extensions and without them (COLCON_EXTENSION_BLOCKLIST), in dependency order.
* `colcon build --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=<venv python>` in a
  fresh workspace builds both (helicoid's CMake runs `cargo build --release --locked -p
  helicoid-node --bin helicoid` in the repository's target/, so the release binary that the
  test command built beforehand is reused), in the venv's ROS environment (AMENT_PREFIX_PATH,
  CMAKE_PREFIX_PATH: the wheels' packages), COLCON_HOME isolated.
* In a shell that sourced install/setup.sh: get_package_prefix / get_package_share_directory
  / get_resource find lib/helicoid/helicoid (the only executable there, as ros2 run lists
  them), share/helicoid/config (the repository's config/, file for file) and
  share/helicoid/launch; the executable runs (`--version` gives package.xml's version,
  `check-config` accepts the installed hexapod.yaml); helicoid_msgs imports from the
  workspace's install, not from the venv, and its type support serialises a message.
* A second `colcon build` runs cargo again (an always-run target: cargo decides what is up
  to date), and the package's cargo build resolves the features of the test command's
  workspace build (so it reuses its artifacts: `cargo tree`).
* The launch files compile and have the launch_ros structure docs/ros.md describes (AST
  checks: the `launch` packages have no wheels, so they are not run here).

Needs the venv of launch_scripts/setup_venv.sh (rclpy, helicoid_msgs, colcon), cargo, a C/C++
compiler. No DDS traffic: no ROS_DOMAIN_ID of its own.
"""

import ast
import filecmp
import json
import os
import re
import subprocess
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import helicoid_ros

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ["helicoid_msgs", "helicoid"]  # dependency order
# colcon-cargo's extensions (entry points), blocked to see what colcon finds without them
CARGO_EXTENSIONS = os.pathsep.join([
    "colcon_core.package_identification.cargo",
    "colcon_core.package_identification.cargo_workspace",
    "colcon_core.package_discovery.cargo_workspace",
])
BUILD_TIMEOUT = 1800  # s: generous, a fresh machine without target/ builds the node from scratch
# the cargo target dir the package builds in by default (ros/helicoid/CMakeLists.txt)
RELEASE_BIN = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target").absolute() / "release" / "helicoid"


def _venv():
    try:
        return helicoid_ros.check()
    except RuntimeError as e:
        pytest.fail(str(e), pytrace=False)


def _prepend(value, item):
    return os.pathsep.join([item] + [p for p in (value or "").split(os.pathsep) if p and p != item])


def colcon_env(ws):
    """The environment of a ROS user who sourced the venv's ROS (launch_scripts/ros_env.sh)
    and builds in `ws`: AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH led by the venv, its bin/
    (colcon, cmake) on PATH, COLCON_HOME in the workspace (no user defaults or mixins)."""
    venv = str(_venv())
    e = helicoid_ros.env()
    e["CMAKE_PREFIX_PATH"] = _prepend(e.get("CMAKE_PREFIX_PATH"), venv)
    e["PATH"] = _prepend(e.get("PATH"), os.path.join(venv, "bin"))
    e["COLCON_HOME"] = str(ws / ".colcon")
    e.pop("COLCON_PREFIX_PATH", None)
    e.pop("COLCON_EXTENSION_BLOCKLIST", None)
    return e


def colcon(ws, *args, env=None, timeout=120):
    return subprocess.run([str(_venv() / "bin" / "colcon"), *args], cwd=ws, env=env or colcon_env(ws),
                          capture_output=True, text=True, timeout=timeout)


def build(ws, *args):
    """colcon build with the packages' output on colcon's stdout and stderr (console_direct: the
    per-package log files need colcon-output, which is not installed)."""
    r = colcon(ws, "build", *args, "--event-handlers", "console_direct+", "--cmake-args", "-DBUILD_TESTING=OFF",
               f"-DPython3_EXECUTABLE={_venv() / 'bin' / 'python'}", timeout=BUILD_TIMEOUT)
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).splitlines()[-80:])
        pytest.fail(f"colcon build {' '.join(args)} failed ({r.returncode}):\n{tail}", pytrace=False)
    return r.stdout + r.stderr  # the packages' stderr (cargo's progress) is colcon's


def in_workspace(ws, argv, timeout=60):
    """Run argv in a POSIX shell that sourced ws/install/setup.sh, as a user does."""
    script = '. "$1/install/setup.sh" && shift && exec "$@"'
    return subprocess.run(["sh", "-c", script, "sh", str(ws), *map(str, argv)], env=colcon_env(ws), cwd="/",
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def ws_src(tmp_path_factory):
    """A workspace whose src/helicoid is the repository (what a clone into src/ gives)."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    (ws / "src").mkdir()
    (ws / "src" / "helicoid").symlink_to(ROOT, target_is_directory=True)
    return ws


@pytest.fixture(scope="module")
def built(ws_src):
    ws = ws_src
    t0 = time.monotonic()
    out = build(ws)
    print(f"colcon build of {PACKAGES}: {time.monotonic() - t0:.1f} s")
    for p in PACKAGES:
        assert re.search(rf"^Finished <<< {p} ", out, re.M), out[-3000:]
    (ws / "first_build.txt").write_text(out)
    return ws


def _listed(ws, env):
    r = colcon(ws, "list", "--topological-order", env=env)
    assert r.returncode == 0, r.stderr
    rows = [line.split("\t") for line in r.stdout.splitlines() if line.strip()]
    return [(name, path, kind) for name, path, kind in rows]


def test_colcon_finds_exactly_the_two_packages(ws_src):
    """With colcon-cargo installed (ros/requirements.txt) the repository's cargo workspace
    would hide every other folder and offer its crates: [workspace.metadata.colcon] names the
    two packages and each crate has a COLCON_IGNORE. Without colcon-cargo, the crawl finds
    them itself and skips fuzz/, third_party/, python/, sim/ (COLCON_IGNORE)."""
    ws = ws_src
    with_cargo = _listed(ws, colcon_env(ws))
    env = colcon_env(ws)
    env["COLCON_EXTENSION_BLOCKLIST"] = CARGO_EXTENSIONS
    without_cargo = _listed(ws, env)
    for rows in (with_cargo, without_cargo):
        assert rows == [
            ("helicoid_msgs", "src/helicoid/ros/helicoid_msgs", "(ros.ament_cmake)"),
            ("helicoid", "src/helicoid/ros/helicoid", "(ros.ament_cmake)"),
        ], rows


def test_ament_index_finds_the_node_and_its_files(built):
    """What `ros2 run helicoid helicoid` and launch_ros's Node(package='helicoid',
    executable='helicoid') look up, through ament_index_python in the sourced workspace."""
    ws = built
    code = """if True:
        import json, os
        from ament_index_python import get_resource
        from ament_index_python.packages import get_package_prefix, get_package_share_directory
        prefix = get_package_prefix("helicoid")
        lib = os.path.join(prefix, "lib", "helicoid")
        # ros2pkg's get_executable_paths: the executable files under <prefix>/lib/<package>
        exes = sorted(os.path.relpath(os.path.join(d, f), lib) for d, _, fs in os.walk(lib) for f in fs
                      if os.access(os.path.join(d, f), os.X_OK))
        _, marker = get_resource("packages", "helicoid")  # the prefix that has the marker
        print(json.dumps({"prefix": prefix, "share": get_package_share_directory("helicoid"),
                          "marker": marker, "exes": exes,
                          "msgs_share": get_package_share_directory("helicoid_msgs"),
                          "ament_prefix_path": os.environ["AMENT_PREFIX_PATH"].split(os.pathsep)}))
    """
    r = in_workspace(ws, [_venv() / "bin" / "python", "-c", code])
    assert r.returncode == 0, r.stderr
    found = json.loads(r.stdout.strip().splitlines()[-1])
    install = ws / "install"
    assert Path(found["prefix"]) == install / "helicoid"
    assert Path(found["share"]) == install / "helicoid" / "share" / "helicoid"
    assert Path(found["marker"]) == install / "helicoid"
    assert (install / "helicoid" / "share" / "ament_index" / "resource_index" / "packages" / "helicoid").is_file()
    assert found["exes"] == ["helicoid"]
    assert Path(found["msgs_share"]) == install / "helicoid_msgs" / "share" / "helicoid_msgs"
    # the workspace overlays the venv (the "underlay")
    app = [Path(p) for p in found["ament_prefix_path"]]
    assert app.index(install / "helicoid") < app.index(_venv()), app

    exe = Path(found["prefix"]) / "lib" / "helicoid" / "helicoid"
    share = Path(found["share"])
    # the share files are the repository's
    cmp = filecmp.dircmp(ROOT / "config", share / "config")
    assert not cmp.left_only and not cmp.right_only and not cmp.diff_files, (cmp.left_only, cmp.right_only, cmp.diff_files)
    sub = cmp.subdirs["scenarios"]
    assert sub.left_list and not sub.left_only and not sub.right_only and not sub.diff_files
    for f in ("helicoid.launch.py", "two_robots.launch.py"):
        assert filecmp.cmp(ROOT / "launch_scripts" / f, share / "launch" / f, shallow=False), f
    assert sorted(p.name for p in (share / "launch").iterdir()) == ["helicoid.launch.py", "two_robots.launch.py"]

    # the executable runs, in the workspace's environment, with the installed configuration
    version = ET.parse(ROOT / "ros" / "helicoid" / "package.xml").getroot().findtext("version")
    cargo_version = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]["version"]
    assert version == cargo_version, "ros/helicoid/package.xml <version> must be the cargo workspace's"
    r = in_workspace(ws, [exe, "--version"])
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["helicoid-node", version], r.stdout
    r = in_workspace(ws, [exe, "check-config", share / "config" / "hexapod.yaml"])
    assert r.returncode == 0, r.stdout + r.stderr
    # ...and is the release binary that cargo built in the repository's target dir
    assert filecmp.cmp(exe, RELEASE_BIN, shallow=False)
    # a broken configuration is refused through the installed executable too
    r = in_workspace(ws, [exe, "check-config", share / "launch" / "helicoid.launch.py"])
    assert r.returncode != 0


def test_helicoid_msgs_imports_from_the_workspace(built):
    """The sourced workspace's helicoid_msgs shadows the venv's copy (PYTHONPATH and
    LD_LIBRARY_PATH of install/setup.sh), and its C type support serialises a message."""
    ws = built
    code = """if True:
        import json
        import helicoid_msgs
        from helicoid_msgs.msg import ContactForce, FootForces
        from rclpy.serialization import deserialize_message, serialize_message
        m = FootForces(contacts=[ContactForce(name="lf", has_leg=True)], status=FootForces.STATUS_SOLVED)
        back = deserialize_message(serialize_message(m), FootForces)
        maps = open("/proc/self/maps").read()
        libs = sorted({l.split()[-1] for l in maps.splitlines() if "libhelicoid_msgs__rosidl_typesupport" in l})
        print(json.dumps({"file": helicoid_msgs.__file__, "equal": back == m, "libs": libs}))
    """
    r = in_workspace(ws, [_venv() / "bin" / "python", "-c", code])
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    install = ws / "install" / "helicoid_msgs"
    assert Path(got["file"]).is_relative_to(install / "lib"), got["file"]
    assert got["equal"] is True
    assert got["libs"] and all(Path(p).is_relative_to(install / "lib") for p in got["libs"]), got["libs"]


def test_every_colcon_build_runs_cargo(built):
    """The cargo build is an always-run target: a rebuild asks cargo again (which finds the
    binary up to date) and installs the same binary."""
    ws = built
    cargo_done = re.compile(r"^\s*Finished `release` profile", re.M)
    first = (ws / "first_build.txt").read_text()
    assert len(cargo_done.findall(first)) == 1, first[-3000:]
    t0 = time.monotonic()
    again = build(ws, "--paths", "src/helicoid/ros/helicoid")  # only helicoid
    print(f"second colcon build of helicoid: {time.monotonic() - t0:.1f} s")
    assert "cargo build --release -p helicoid-node --bin helicoid" in again, again[-3000:]
    assert len(cargo_done.findall(again)) == 1, again[-3000:]
    assert filecmp.cmp(ws / "install" / "helicoid" / "lib" / "helicoid" / "helicoid",
                       RELEASE_BIN, shallow=False)


def _cargo_units(*args):
    """{"name vX (path)|features"} of `cargo tree` for the host target: one entry per
    package instance that cargo compiles (host build dependencies apart)."""
    host = next(line.split(":", 1)[1].strip() for line in subprocess.run(
        ["rustc", "-vV"], capture_output=True, text=True, check=True).stdout.splitlines() if line.startswith("host:"))
    r = subprocess.run(["cargo", "tree", "--locked", "--target", host, "--prefix", "none", "-f", "{p}|{f}", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return {line.removesuffix(" (*)") for line in r.stdout.splitlines() if "|" in line}


def test_the_package_build_resolves_the_test_commands_features():
    """`cargo build -p helicoid-node --bin helicoid` (the package's build) compiles only units
    that the test command's workspace build with dev-dependencies (`cargo test --workspace`,
    `cargo build --workspace --examples`) has compiled already: every package instance with
    the same features. Otherwise the colcon build after the test command compiles RustDDS,
    ros2-client and the node again (crates/helicoid-node/Cargo.toml names the features)."""
    node = _cargo_units("-p", "helicoid-node", "-e", "normal,build")
    workspace = _cargo_units("--workspace", "-e", "normal,build,dev")
    assert any(u.startswith("rustdds ") for u in node) and any(u.startswith("helicoid-node ") for u in node)
    assert not sorted(node - workspace), (
        "cargo build -p helicoid-node resolves these differently from the workspace build with "
        f"dev-dependencies (add the features to crates/helicoid-node/Cargo.toml): {sorted(node - workspace)}")


# --- the launch files (not run: no `launch` wheels) ---------------------------------------

def _tree(name):
    path = ROOT / "launch_scripts" / name
    tree = ast.parse(path.read_text(), filename=str(path))
    compile(tree, str(path), "exec")
    return tree


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and (getattr(n.func, "id", None) == name or getattr(n.func, "attr", None) == name)]


def _kw(call, name):
    return next((k.value for k in call.keywords if k.arg == name), None)


def _strings(node):
    return [n.value for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)]


def _imports(tree):
    return {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}


def _check_launch(name, declared):
    """The structure both launch files share; returns the tree and its Node calls."""
    tree = _tree(name)
    assert "generate_launch_description" in {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    imports = _imports(tree)
    assert {("launch", "LaunchDescription"), ("launch.actions", "DeclareLaunchArgument"),
            ("launch.substitutions", "LaunchConfiguration"), ("launch_ros.actions", "Node"),
            ("ament_index_python.packages", "get_package_share_directory")} <= imports, imports
    # the ament_index_python names exist (that package is installed here)
    import importlib
    for mod, attr in imports:
        if mod.startswith("ament_index_python"):
            assert hasattr(importlib.import_module(mod), attr), (mod, attr)
    assert _no_binary_by_path(tree)
    args = {c.args[0].value for c in _calls(tree, "DeclareLaunchArgument")}
    assert args == declared, args
    # default config: <share of helicoid>/config/hexapod.yaml
    share = _calls(tree, "get_package_share_directory")
    assert [[a.value for a in c.args] for c in share] == [["helicoid"]]
    join = next(c for c in _calls(tree, "join") if any(a is share[0] for a in c.args))
    assert [a.value for a in join.args[1:]] == ["config", "hexapod.yaml"]
    nodes = _calls(tree, "Node")
    assert nodes
    for node in nodes:
        assert getattr(_kw(node, "package"), "value", None) == "helicoid"
        assert getattr(_kw(node, "executable"), "value", None) == "helicoid"
        for k in ("name", "namespace", "arguments", "parameters", "ros_arguments"):
            assert _kw(node, k) is not None, (name, k)
        arguments = _kw(node, "arguments")
        assert isinstance(arguments, ast.List) and [getattr(e, "value", None) for e in arguments.elts[:2]] == ["run", "--config"]
        assert len(arguments.elts) == 3 and "config" in _strings(arguments.elts[2])
        assert "--ros-args" not in _strings(node), "launch_ros adds --ros-args itself"
        ros_arguments = _kw(node, "ros_arguments")
        assert getattr(ros_arguments.elts[0], "value", None) == "--log-level" and "log_level" in _strings(ros_arguments.elts[1])
        params = _kw(node, "parameters")
        assert isinstance(params, ast.List) and all(isinstance(p, ast.Dict) for p in params.elts)
        assert "use_sim_time" in {k.value for p in params.elts for k in p.keys}
    return tree, nodes


def _no_binary_by_path(tree):
    """No binary started by path (target/release/helicoid): the package's executable only."""
    return "target" not in _strings(tree) and "release" not in _strings(tree)


def test_launch_file_starts_the_package_node():
    """launch_scripts/helicoid.launch.py (share/helicoid/launch): one launch_ros Node of the
    helicoid package, `run --config CONFIG`, name/namespace/use_sim_time/log level/output
    topic from launch arguments."""
    tree, nodes = _check_launch("helicoid.launch.py",
                                {"config", "namespace", "node_name", "use_sim_time", "log_level", "foot_forces"})
    assert len(nodes) == 1
    node = nodes[0]
    assert _strings(_kw(node, "name")) == ["node_name"] and _strings(_kw(node, "namespace")) == ["namespace"]
    remaps = _kw(node, "remappings")
    assert isinstance(remaps, ast.List) and len(remaps.elts) == 1
    src, dst = remaps.elts[0].elts
    assert src.value == "foot_forces" and _strings(dst) == ["foot_forces"]
    assert not _calls(tree, "ExecuteProcess")


def test_two_robots_launch_file():
    """launch_scripts/two_robots.launch.py: the same Node once per robot, namespaces hex1 and
    hex2, each with its own iceoryx2 prefix (ipc.prefix = NAMESPACE_), sim time by default,
    and an optional simulator process."""
    tree, nodes = _check_launch("two_robots.launch.py", {"config", "use_sim_time", "log_level", "simulator"})
    robots = next(n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                  and getattr(n.targets[0], "id", None) == "ROBOTS")
    assert [e.value for e in robots.elts] == ["hex1", "hex2"]
    (node,) = nodes
    fn = next(f for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) and node in list(ast.walk(f)))
    ns = fn.args.args[0].arg
    assert getattr(_kw(node, "namespace"), "id", None) == ns
    assert getattr(_kw(node, "name"), "value", None) == "helicoid"
    (params,) = _kw(node, "parameters").elts
    prefix = dict(zip([k.value for k in params.keys], params.values))["ipc.prefix"]
    assert isinstance(prefix, ast.BinOp) and prefix.left.id == ns and prefix.right.value == "_"
    assert any(isinstance(c, ast.Call) and getattr(c.func, "id", None) == fn.name for c in ast.walk(tree))
    default_sim_time = next(c for c in _calls(tree, "DeclareLaunchArgument") if c.args[0].value == "use_sim_time")
    assert _kw(default_sim_time, "default_value").value == "true"
    (sim,) = _calls(tree, "ExecuteProcess")
    assert _kw(sim, "condition") is not None and _kw(sim, "shell").value is True
