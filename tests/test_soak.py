"""The 60-second soak: the CI version of `launch_scripts/soak.sh` (10 minutes, not in CI).

`helicoid run` (the real binary) at 1 kHz under the synthetic hexapod `soak_publisher`
(gaits, slopes, per-foot μ, wrenches beyond the cones, invalid and stale samples, pauses
longer than the input timeout, a publisher restart), with a Cyclone DDS listener on
/diagnostics and /foot_forces and the node's RSS sampled every second. The checks are those
of `python -m helicoid_soak` (see python/helicoid_soak/soak.py), with the limits below.
Own iceoryx2 prefix, a DDS domain of its own (`dds_domain()`), loopback-only DDS. About 75 s.
"""

import subprocess
from pathlib import Path

import pytest

from helicoid_soak import Limits, Settings, soak, summary_text
from helicoid_testing import dds_domain

ROOT = Path(__file__).resolve().parent.parent

DOMAIN = dds_domain()

# Limits for 60 s on a loaded 2-core machine (another build running beside it is common).
# Each can still fail: the exact ones (ticks = Σ status counts, ticks + overruns = periods
# between the first and the last tick, node counters = faults sent) do not depend on load.
LIMITS = Limits(
    # RSS from 10 s to 60 s. Measured: +64 KiB (a fit of ~66 KiB/min, mostly the first
    # minute's warm-up). A leak of 8 bytes per tick (~470 KiB/min) fails both limits.
    # The 10-minute soak showed the same warm-up for ~5 minutes, then RSS flat.
    max_rss_growth_kib=512.0,
    max_rss_slope_kib_per_min=256.0,
    max_rss_second_half_growth_kib=256.0,
    # 10-s windows: the overrun fraction of the last one at most 3 x the second one's + 10
    # points. Load swings between windows are large here; a tick that slows down steadily
    # (overruns rising towards every period) fails.
    overrun_growth_factor=3.0,
    overrun_growth_margin=0.10,
    # Measured 0.8 % unloaded-ish, 29 % with two parallel builds: fail only when at least a
    # third of the periods are missed.
    max_overrun_fraction=0.33,
    # Cyclone DDS in Python received 99.4 % (89 % under two parallel builds).
    min_foot_forces_fraction=0.5,
    # About 12 invalid, 4 stale samples and 1 restart in 60 s: allow one missed each (a
    # node stall longer than the 5 ms gap around a fault).
    counter_tolerance=0.1,
    tick_tolerance=2,
)


@pytest.fixture(scope="module", autouse=True)
def built():
    bins = [ROOT / "target" / "release" / "helicoid", ROOT / "target" / "release" / "examples" / "soak_publisher"]
    if not all(b.exists() for b in bins):
        subprocess.run(
            ["cargo", "build", "--release", "-p", "helicoid-node", "--bin", "helicoid", "--example", "soak_publisher"],
            cwd=ROOT,
            check=True,
        )


def test_soak_60_seconds(tmp_path):
    settings = Settings(
        duration_s=60.0,
        out=tmp_path,
        domain=DOMAIN,
        warmup_s=10.0,
        window_s=10.0,
        fault_period_s=3.0,  # ~18 faults: every kind at least once
        limits=LIMITS,
    )
    rep = soak(settings)
    print(summary_text(rep))
    failed = [f"{c['name']}: {c['detail']}" for c in rep["checks"] if not c["ok"]]
    assert not failed, "\n".join(failed) + f"\n(files in {tmp_path})"
    # The checks ran on real figures, not on missing ones.
    a = rep["accounting"]
    assert a["ticks"] > 35_000 and a["ticks"] == a["sum_status_counts"]
    assert rep["samples"]["faults_before_node_stop"]["invalid"] >= 6
    assert rep["samples"]["faults_before_node_stop"]["pauses"] >= 2
    assert len(rep["windows"]) == 6
