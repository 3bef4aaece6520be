"""Soak test of the helicoid node (issue "Reliability", item 5): `python -m helicoid_soak`
runs `helicoid run` for --duration seconds (default 600) under the synthetic hexapod
publisher `soak_publisher`, samples its resident memory, listens on `/diagnostics` and
`/foot_forces` with Cyclone DDS and checks that nothing crashed, every tick is accounted
for, memory stays flat and overruns do not grow. See `helicoid_soak.soak` and
`launch_scripts/soak.sh`; `tests/test_soak.py` is the 60-second CI version."""

from .soak import Limits, Settings, analyse, run, soak, summary_text

__all__ = ['Limits', 'Settings', 'analyse', 'run', 'soak', 'summary_text']
