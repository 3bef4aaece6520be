"""The simulator's per-run plot (sim/helicoid_sim/plots.py) on a synthetic record: single
spikes (a pulling foot at the 1000 cap, a utilisation of 40, a commanded -100 N, a 4 N m
residual) must not set the axes, and must still be shown and counted. Needs the simulator
in the venv (launch_scripts/setup_venv.sh sim/requirements.txt)."""

import numpy as np
import pytest

from helicoid_sim.plots import RESIDUAL_FLOOR, UTIL_TOP, run_figure, run_plot
from helicoid_sim.simulator import Recorder

N = 1000


def record(spikes: bool) -> Recorder:
    rec = Recorder(N)
    rec.k = N
    rec.t[:] = np.arange(N) * 1e-3
    rec.stance[:] = True
    rec.real_ok[:] = True
    rec.normal_cmd[:] = 8.0
    rec.normal_real[:] = 8.1
    rec.util_cmd[:] = 0.5
    rec.util_cmd[200:300, 1] = 1.3  # outside the cone, on the axis
    rec.residual_f[:] = 1e-15
    if spikes:
        rec.normal_cmd[500, 4] = -100.0  # pulling: the node reports the cap
        rec.util_cmd[500, 4] = 1000.0
        rec.util_cmd[700, 2] = 40.0  # beyond the axis
        rec.residual_t[600] = (0.0, 4.0, 0.0)
    return rec


def legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_spikes_do_not_set_the_axes_and_are_counted():
    fig = run_figure(record(spikes=True), 1e-3, "synthetic")
    normal, util, _slip, residual, _body = fig.axes[:5]
    assert util.get_ylim() == (0.0, UTIL_TOP)
    texts = legend_texts(util)
    assert "outside: 101 foot-steps,\nmax 40.00" in texts, texts
    assert f"beyond {UTIL_TOP} (1 foot-steps)" in texts, texts
    assert "pulling: commanded normal <= 0\n(1 foot-steps)" in texts, texts
    lo, hi = normal.get_ylim()
    assert -3.0 < lo < 0.0 and 8.1 < hi < 12.0, (lo, hi)
    assert "commanded beyond the axis\n(1 foot-steps, -100 .. 8 N)" in legend_texts(normal)
    assert residual.get_yscale() == "log"
    rlo, rhi = residual.get_ylim()
    assert rlo == pytest.approx(RESIDUAL_FLOOR / 2) and rhi >= 4.0 * 2.9, (rlo, rhi)


def test_no_spike_entries_without_spikes(tmp_path):
    rec = record(spikes=False)
    fig = run_figure(rec, 1e-3, "synthetic")
    texts = legend_texts(fig.axes[1])
    assert "outside: 100 foot-steps,\nmax 1.30" in texts, texts
    assert not [t for t in texts if t.startswith(("beyond", "pulling"))], texts
    assert not [t for t in legend_texts(fig.axes[0]) if "beyond" in t]
    assert fig.axes[3].get_ylim()[1] == pytest.approx(1e-3)  # the residual axis' smallest top
    path = run_plot(rec, 1e-3, "synthetic", str(tmp_path / "p" / "run.png"))
    assert open(path, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
