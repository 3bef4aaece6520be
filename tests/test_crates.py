"""The offline crates on their own (README, "Layout"): `helicoid solve` and its scenario format
live in crates/helicoid-solve, the contact defaults they share with the node in
crates/helicoid-config, and neither depends on RustDDS/ros2-client or iceoryx2, so the tool and
the `scenario` fuzz target build without them. The `helicoid` binary (crates/helicoid-node)
runs `helicoid solve` from helicoid-solve.

`cargo tree --locked -e normal,build --prefix none --target all` lists every package that a
build compiles, for any platform, build scripts' dependencies included. No build, no DDS
traffic: no ROS_DOMAIN_ID of its own. Needs cargo and the registry's index in cargo's cache
(the test command's build fetched it).
"""

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# Packages that bring DDS or iceoryx2 (iceoryx2's own crates are iceoryx2-bb-*, -cal, -pal-*).
DDS = ("rustdds", "ros2-client")
ICEORYX2 = "iceoryx2"


def packages(*args):
    """The names of the packages in `cargo tree --locked -e normal,build --prefix none
    --target all ARGS`, each once."""
    r = subprocess.run(["cargo", "tree", "--locked", "-e", "normal,build", "--prefix", "none", "--target", "all",
                        "-f", "{p}", *args], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    names = {line.split()[0] for line in r.stdout.splitlines() if line.strip()}
    assert names, r.stdout
    return names


def dds_or_iceoryx2(names):
    return sorted(n for n in names if n in DDS or n == ICEORYX2 or n.startswith(ICEORYX2 + "-"))


@pytest.mark.parametrize("crate, needs", [
    ("helicoid-config", {"helicoid", "helicoid-qp", "nalgebra", "serde"}),
    ("helicoid-solve", {"helicoid", "helicoid-qp", "helicoid-config", "clarabel", "serde_norway", "serde_json"}),
])
def test_the_offline_crates_build_without_dds_or_iceoryx2(crate, needs):
    names = packages("-p", crate)
    assert crate in names and needs <= names, (crate, sorted(needs - names))
    assert not dds_or_iceoryx2(names), f"{crate} depends on {dds_or_iceoryx2(names)}"
    assert "helicoid-node" not in names


def test_the_node_runs_helicoid_solve_from_its_crate():
    """helicoid-node depends on both crates directly (the `helicoid solve` subcommand, the
    re-exported contact defaults), and on RustDDS, ros2-client and iceoryx2: the names the
    test above looks for are the real ones."""
    direct = packages("-p", "helicoid-node", "--depth", "1")
    assert {"helicoid-solve", "helicoid-config"} <= direct, sorted(direct)
    everything = packages("-p", "helicoid-node")
    found = dds_or_iceoryx2(everything)
    assert set(DDS) <= set(found) and ICEORYX2 in found, found
    assert not (ROOT / "crates" / "helicoid-node" / "src" / "scenario.rs").exists()
    assert not (ROOT / "crates" / "helicoid-node" / "src" / "solve.rs").exists()


def test_the_scenario_fuzz_target_builds_without_dds_or_iceoryx2():
    """fuzz/ without its feature `node` (allocate, scenario) compiles neither; with it
    (payload, the node's controller: launch_scripts/fuzz.sh) it does."""
    manifest = ["--manifest-path", str(ROOT / "fuzz" / "Cargo.toml")]
    plain = packages(*manifest)
    assert {"helicoid-fuzz", "helicoid-solve", "helicoid-qp", "libfuzzer-sys"} <= plain, sorted(plain)
    assert not dds_or_iceoryx2(plain) and "helicoid-node" not in plain, dds_or_iceoryx2(plain)
    node = packages(*manifest, "--features", "node")
    assert "helicoid-node" in node and set(DDS) <= set(dds_or_iceoryx2(node)), sorted(node)


def test_no_import_cycles_among_the_node_crates_modules():
    """launch_scripts/module_cycles.py (the `crate::` references between the node crate's
    top-level modules) finds no cycle; it exits 1 and names the modules of one."""
    script = ROOT / "launch_scripts" / "module_cycles.py"
    r = subprocess.run(["python3", str(script), "crates/helicoid-node/src"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "no import cycles" in r.stdout, r.stdout + r.stderr
