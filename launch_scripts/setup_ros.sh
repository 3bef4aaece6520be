#!/usr/bin/env bash
# Builds the ROS 2 type support of ros/helicoid_msgs (C, C++, Python; Fast DDS and
# introspection type supports; the REP-2011 type descriptions and RIHS01 hashes) with the
# PyPI ROS 2 Jazzy wheels of a venv, and installs it INTO that venv:
#
#   launch_scripts/setup_ros.sh VENV
#
# setup_venv.sh calls it every time, after installing ros/requirements.txt (always part of
# the venv: tests/ import rclpy and helicoid_msgs); a no-op run only checks a stamp.
#
# Why the venv's own prefix (VENV/lib, VENV/lib/python3.11/site-packages, VENV/share) and not
# a separate install folder: the wheels' message packages (std_msgs, ...) live there too, and
# the wheels' bootstrapper (a .pth file: the venv's python re-executes itself once at start
# with LD_LIBRARY_PATH = VENV/lib + the wheels' *.libs folders) makes them work without any
# environment. Installed next to them, helicoid_msgs needs nothing more either: no PYTHONPATH,
# no LD_LIBRARY_PATH. (A separate prefix needs LD_LIBRARY_PATH set before the process starts:
# rosidl_typesupport_c dlopen()s libhelicoid_msgs__rosidl_typesupport_fastrtps_c.so by bare
# name when a publisher or subscription is created, so neither an RPATH nor setting
# os.environ in a running process helps.) python/helicoid_ros and launch_scripts/ros_env.sh
# give the rest (AMENT_PREFIX_PATH); see there.
#
# Files: the build tree, log, stamp and the list of installed files are in
# VENV/helicoid_msgs/; the installed files are VENV/{lib,include,share}/**helicoid_msgs*.
# It rebuilds when the stamp changes: a hash of ros/helicoid_msgs/** (the .msg files,
# CMakeLists.txt, package.xml), this script, the interpreter's version and the names and
# versions of the wheels installed in the venv; or when an installed file is missing. Before a build it rewrites the wheels' exported CMake
# files that name the include folders of the machine that built them
# (/opt/python/cp311-cp311/...) to this interpreter's (pip restores them on a reinstall).
#
# Needs: a C and a C++ compiler and make (Debian: build-essential / g++), Python.h of the
# venv's interpreter, and the venv with ros/requirements.txt (cmake comes from PyPI; no system
# cmake or ROS installation is used). Fails with a message naming what is missing.
# Measured on the 2-core machine: a build 10-22 s (Release; the longer with another build
# running); a no-op run ~30 ms.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${1:?usage: setup_ros.sh VENV}"
[ -d "$VENV" ] || { echo "setup_ros: ERROR: no venv at $VENV (launch_scripts/setup_venv.sh makes it)" >&2; exit 1; }
VENV="$(cd "$VENV" && pwd)"
PKG="$ROOT/ros/helicoid_msgs"
WORK="$VENV/helicoid_msgs"
PY="$VENV/bin/python"
# stdout belongs to setup_venv.sh (it prints the venv's path); everything here goes to stderr.
exec 1>&2
die() {
    echo "setup_ros: ERROR: $*" >&2
    exit 1
}

[ -x "$PY" ] || die "no python at $PY: create the venv with launch_scripts/setup_venv.sh"
[ -f "$PKG/package.xml" ] || die "$PKG/package.xml not found"

mkdir -p "$WORK"
# One build at a time per venv (two scripts may set the venv up at once).
exec 9>"$WORK/.lock"
flock 9

STAMP="$WORK/stamp"
MANIFEST="$WORK/install_manifest.txt"
WANT="$(
    cd "$ROOT"
    {
        find ros/helicoid_msgs -type f -print0 | sort -z | xargs -0 sha256sum
        sha256sum launch_scripts/setup_ros.sh
        "$PY" -S -c 'import sys; print(sys.version)'
        # name-version of every wheel in the venv (ROS, numpy, cmake): an upgrade rebuilds
        (cd "$VENV" && ls -d lib/python*/site-packages/*.dist-info 2>/dev/null | LC_ALL=C sort)
    } | sha256sum | cut -d' ' -f1
)"
up_to_date() {
    [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$WANT" ] && [ -s "$MANIFEST" ] || return 1
    local f
    while IFS= read -r f; do [ -e "$f" ] || return 1; done <"$MANIFEST"
}
if up_to_date; then
    exit 0
fi

[ -x "$VENV/bin/cmake" ] || die "$VENV/bin/cmake missing: install ros/requirements.txt into the venv (launch_scripts/setup_venv.sh does)"
command -v cc >/dev/null || die "no C compiler (cc) on PATH (Debian: apt-get install build-essential)"
command -v c++ >/dev/null || die "no C++ compiler (c++) on PATH (Debian: apt-get install g++)"
command -v make >/dev/null || die "no make on PATH (Debian: apt-get install make)"
# The ROS packages the build finds, the Python modules it runs, and Python.h; then the
# rewrite of the foreign include paths. Prints nothing on success but the rewrite count.
"$PY" - "$VENV" <<'EOF' || die "the venv is not ready for the build (see above)"
import importlib, pathlib, re, sys, sysconfig
venv = pathlib.Path(sys.argv[1])
missing = []
for mod in ("catkin_pkg", "ament_package", "em", "lark", "numpy", "rosidl_generator_py", "rclpy"):
    try:
        importlib.import_module(mod)
    except Exception as e:  # noqa: BLE001 - report every failure the same way
        missing.append(f"python module {mod} ({type(e).__name__}: {e})")
for pkg in ("ament_cmake", "ament_cmake_ros", "rosidl_default_generators", "rosidl_core_generators",
            "rosidl_generator_c", "rosidl_generator_cpp", "rosidl_generator_py",
            "rosidl_generator_type_description", "rosidl_typesupport_c", "rosidl_typesupport_cpp",
            "rosidl_typesupport_fastrtps_c", "rosidl_typesupport_fastrtps_cpp",
            "rosidl_typesupport_introspection_c", "rosidl_typesupport_introspection_cpp",
            "python_cmake_module", "fastrtps_cmake_module", "builtin_interfaces", "std_msgs",
            "geometry_msgs"):
    if not (venv / "share" / pkg / "cmake").is_dir():
        missing.append(f"ROS package {pkg} (no {venv}/share/{pkg}/cmake)")
inc = sysconfig.get_paths()["include"]
if not pathlib.Path(inc, "Python.h").is_file():
    missing.append(f"Python.h in {inc} (the interpreter's development headers)")
if missing:
    print("setup_ros: ERROR: missing:\n  " + "\n  ".join(missing)
          + "\n  (install ros/requirements.txt: launch_scripts/setup_venv.sh)", file=sys.stderr)
    sys.exit(1)
import numpy
npi = numpy.get_include()
# INTERFACE_INCLUDE_DIRECTORIES "a;b;..." of the exported targets: replace each absolute entry
# that does not exist here and names a Python or numpy include folder.
entry_re = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')
def fix(m):
    out = []
    for p in m.group(2).split(";"):
        if p.startswith("/") and "$" not in p and not pathlib.Path(p).exists():
            if re.search(r"/include/python3\.\d+$", p):
                p = inc
            elif re.search(r"/numpy/(_core|core)/include$", p):
                p = npi
        out.append(p)
    return m.group(1) + ";".join(out) + m.group(3)
changed, left = 0, []
for f in sorted((venv / "share").glob("*/cmake/*.cmake")):
    text = f.read_text()
    if "INTERFACE_INCLUDE_DIRECTORIES" not in text:
        continue
    new = entry_re.sub(fix, text)
    if new != text:
        f.write_text(new)
        changed += 1
    if "/opt/python/" in new:
        left.append(str(f))
if changed:
    print(f"setup_ros: rewrote foreign include paths in {changed} CMake files to {inc}, {npi}", file=sys.stderr)
if left:
    print("setup_ros: ERROR: foreign paths left in:\n  " + "\n  ".join(left), file=sys.stderr)
    sys.exit(1)
EOF

echo "setup_ros: building ros/helicoid_msgs type support into $VENV (log: $WORK/build.log)"
t0=$(date +%s%N)
rm -f "$STAMP"
# Remove what the previous build installed (a .msg may have been removed or renamed).
if [ -f "$MANIFEST" ]; then
    while IFS= read -r f; do
        case "$f" in "$VENV"/*helicoid_msgs*) rm -f "$f" ;; esac
    done <"$MANIFEST"
    site="$("$PY" -c 'import sys; print("lib/python%d.%d/site-packages" % sys.version_info[:2])')"
    rm -rf "$VENV/$site/helicoid_msgs" "$VENV/include/helicoid_msgs" "$VENV/share/helicoid_msgs"
fi
rm -rf "$WORK/build"
LOG="$WORK/build.log"
run() { # run STEP COMMAND...: output to the log; on failure its tail and exit 1
    local step="$1"
    shift
    echo "+ $*" >>"$LOG"
    if ! "$@" >>"$LOG" 2>&1; then
        echo "setup_ros: ERROR: the $step of ros/helicoid_msgs failed; last lines of $LOG:" >&2
        tail -n 40 "$LOG" >&2
        exit 1
    fi
}
: >"$LOG"
# AMENT_PREFIX_PATH / CMAKE_PREFIX_PATH: the wheels' packages are all under the venv prefix.
# RPATH $ORIGIN (VENV/lib) and $ORIGIN/../../.. (from site-packages/helicoid_msgs/): the Python
# extension modules then find their libraries without LD_LIBRARY_PATH (the dlopen of the
# type support by name at publisher creation still uses the bootstrapper's LD_LIBRARY_PATH,
# exactly as for std_msgs). -Wno-deprecated: CMake 4 warns about cmake_minimum_required(3.8).
run configure env AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" \
    "$VENV/bin/cmake" -S "$PKG" -B "$WORK/build" -Wno-deprecated \
    -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_INSTALL_PREFIX="$VENV" \
    -DPython3_EXECUTABLE="$PY" \
    -DBUILD_TESTING=OFF \
    '-DCMAKE_INSTALL_RPATH=$ORIGIN;$ORIGIN/../../..'
run build "$VENV/bin/cmake" --build "$WORK/build" --parallel "$(nproc 2>/dev/null || echo 2)"
run install "$VENV/bin/cmake" --install "$WORK/build"
cp "$WORK/build/install_manifest.txt" "$MANIFEST"

# Check the result the way the tests use it (a fresh interpreter: the bootstrapper runs).
for t in FootForces ContactForce; do
    grep -q '"hash_string": "RIHS01_' "$VENV/share/helicoid_msgs/msg/$t.json" 2>/dev/null ||
        die "the build did not produce $VENV/share/helicoid_msgs/msg/$t.json with an RIHS01 hash"
done
(cd / && env -u PYTHONPATH "$PY" -c 'from helicoid_msgs.msg import FootForces, ContactForce; FootForces(contacts=[ContactForce()])') ||
    die "helicoid_msgs was installed but does not import in $PY"
echo "$WANT" >"$STAMP"
echo "setup_ros: helicoid_msgs built and installed in $(( ($(date +%s%N) - t0) / 1000000 )) ms"
