"""Soak test of `helicoid run`: the node at its configured rate for a long time under a
synthetic hexapod (`soak_publisher`), with a Cyclone DDS listener and the node's resident
memory sampled every second; then checks and a JSON report.

    python -m helicoid_soak [--duration 600] [--out DIR] [--domain 165] ...

What runs (each with its own iceoryx2 prefix and DDS domain, DDS on loopback only):

1. `python -m helicoid_soak.listen` (Cyclone DDS): every `/diagnostics` message and a
   per-second count of `/foot_forces`.
2. `target/release/examples/soak_publisher`: gaits, slopes, μ, wrenches beyond the cones,
   faults (see its doc comment); it also reads the node's iceoryx2 output mirror, from whose
   stamps it reconstructs the node's deadline grid: per-window wake-up lateness and
   allocation time percentiles, and the number of periods from first to last tick.
3. `target/release/helicoid run --config CFG --set ipc.prefix=P --set control.trigger=timer
   --summary summary.json` (the node, started by helicoid_ros.node's launcher, in timer mode: the
   accounting below is of its deadline grid).

Every `--sample-period` s the node's (and the helpers') /proc/PID/status VmRSS, VmHWM,
RssAnon, RssFile, RssShmem, Threads and CPU time are recorded, with the load average. After
`--duration` s the node gets SIGTERM (it writes its final statistics), then the publisher
and the listener. Files in --out: report.json (figures and checks), node.yaml, node.log,
summary.json, publisher.json, publisher_windows.jsonl, publisher.log, listener.jsonl,
samples.jsonl, run.json (`--analyse-only` re-reads them with other limits).

Checks (limits as options; defaults for a 10-minute run on a 2-core machine):
no crash (exit codes 0, summary written, no panic, no iceoryx2 files left), every tick
accounted for (ticks = sum of the status counts; ticks + overruns = the periods from the first
to the last tick measured on the mirror's stamps, within --tick-tolerance), the node's counters
equal the faults sent (rejected = invalid samples, stale = stale samples, restarts; within
--counter-tolerance), the input-timeout ticks match the pauses, every input-driven status
path seen, resident memory after --warmup flat (growth and linear-fit slope under the limits),
no overrun growth (the overrun fraction of the last third of the windows at most
--overrun-growth-factor times the first third's plus --overrun-growth-margin), overruns at most
--max-overrun-fraction of the periods, /foot_forces received for at least
--min-foot-forces-fraction of the ticks. Exit 0 when every check passes, 1 otherwise (the
failed checks are printed with their reason), 2 on bad arguments or a failed setup.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from helicoid_ipc import prefix_files
from helicoid_ros.node import BINARY, NodeProcess

ROOT = Path(__file__).resolve().parents[2]
BIN = BINARY
PUBLISHER = ROOT / 'target' / 'release' / 'examples' / 'soak_publisher'
CONFIG = ROOT / 'config' / 'hexapod.yaml'
STATUSES = ['fast_path', 'solved', 'degraded', 'timeout', 'input_timeout', 'no_input',
            'rejected_input', 'solver_failed']
#: Status paths the publisher's input must drive (timeout and solver_failed depend on the
#: solver and the machine: reported, not required).
REQUIRED_STATUSES = ['fast_path', 'solved', 'degraded', 'input_timeout', 'no_input', 'rejected_input']
PROC_FIELDS = ('VmRSS', 'VmHWM', 'RssAnon', 'RssFile', 'RssShmem', 'Threads')
CLK_TCK = os.sysconf('SC_CLK_TCK')


@dataclasses.dataclass
class Limits:
    """Pass limits. Defaults: the 10-minute soak on the 2-core development machine."""
    #: RSS growth from the end of the warm-up to the end, KiB.
    max_rss_growth_kib: float = 512.0
    #: Slope of a least-squares line through RSS after the warm-up, KiB per minute. Measured
    #: +21 KiB/min over 10 minutes (all of it in the first five: see the report); a leak of one
    #: byte per tick adds ~58 KiB/min.
    max_rss_slope_kib_per_min: float = 32.0
    #: RSS growth over the second half of the run, KiB (measured 0 in 10 minutes).
    max_rss_second_half_growth_kib: float = 128.0
    #: Overrun fraction of the last third of the windows <= factor x the first third's + margin.
    overrun_growth_factor: float = 2.0
    overrun_growth_margin: float = 0.005
    #: Overruns / (ticks + overruns) over the whole run.
    max_overrun_fraction: float = 0.05
    #: /foot_forces messages received by the Cyclone listener / ticks.
    min_foot_forces_fraction: float = 0.8
    #: Node counters (rejected, stale, restarts) may miss this fraction of the faults sent
    #: (a sample the node never saw as the newest: a node stall longer than the fault gap).
    counter_tolerance: float = 0.02
    #: |ticks + overruns - periods measured on the mirror|.
    tick_tolerance: int = 2


@dataclasses.dataclass
class Settings:
    duration_s: float = 600.0
    out: Path = ROOT / 'out' / 'soak'
    domain: int = 165
    warmup_s: float = 30.0
    window_s: float = 60.0
    sample_period_s: float = 1.0
    seed: int = 1
    fault_period_s: float = 5.0
    config: Path = CONFIG
    binary: Path = BIN
    publisher: Path = PUBLISHER
    prefix: str = ''
    limits: Limits = dataclasses.field(default_factory=Limits)


# --------------------------------------------------------------------------------------------
# processes and sampling
# --------------------------------------------------------------------------------------------

def build_if_needed(s: Settings) -> None:
    if s.binary.exists() and s.publisher.exists():
        return
    subprocess.run(['cargo', 'build', '--release', '-p', 'helicoid-node', '--bin', 'helicoid',
                    '--example', 'soak_publisher'], cwd=ROOT, check=True)


def proc_sample(pid: int) -> dict | None:
    """VmRSS etc. (KiB; Threads a count) and CPU seconds of a live process, None if gone."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return None
    out = {}
    for line in status.splitlines():
        key, _, rest = line.partition(':')
        if key in PROC_FIELDS:
            out[key] = int(rest.split()[0])
    fields = stat.rsplit(')', 1)[1].split()
    out['cpu_s'] = (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime + stime
    return out


def loadavg() -> list:
    return [float(x) for x in Path('/proc/loadavg').read_text().split()[:3]]


def config_rate(text: str) -> float:
    m = re.search(r'^\s*rate_hz:\s*([0-9.eE+-]+)', text, re.M)
    return float(m.group(1)) if m else 1000.0


def stop(proc: subprocess.Popen, timeout: float) -> tuple:
    """SIGTERM, wait; SIGKILL after `timeout`. Returns (exit code, stopped by SIGTERM)."""
    if proc.poll() is not None:
        return proc.returncode, True
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=timeout), True
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait(), False


def iceoryx2_leftovers(prefix: str) -> list:
    """Removes the prefix's persistent node counter (iceoryx2 never removes it) and returns
    any other file of the prefix (a process that did not shut down cleanly)."""
    left = []
    for p in prefix_files(prefix):
        if p.startswith('/dev/shm/') and p.endswith('.global_mgmt'):
            Path(p).unlink(missing_ok=True)
        else:
            left.append(p)
    return left


def read_jsonl(path: Path) -> list:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            pass  # a line cut by a kill
    return out


def run(s: Settings) -> dict:
    """Runs the soak and returns the raw material for `analyse` (also written to s.out)."""
    s.out.mkdir(parents=True, exist_ok=True)
    build_if_needed(s)
    prefix = s.prefix or f'hlcsoak{os.getpid()}_'
    # A copy of the config for the record; the node gets its own iceoryx2 prefix by --set.
    cfg_text = s.config.read_text()
    cfg = s.out / 'node.yaml'
    cfg.write_text(cfg_text)
    rate = config_rate(cfg_text)
    env = dict(os.environ, ROS_DOMAIN_ID=str(s.domain), ROS_LOCALHOST_ONLY='1')
    for f in ('summary.json', 'publisher.json', 'publisher_windows.jsonl', 'listener.jsonl', 'samples.jsonl',
              'run.json'):
        (s.out / f).unlink(missing_ok=True)
    procs = {}
    logs = []
    node = None
    uptime_start = Path('/proc/loadavg').read_text().strip()
    t0 = time.monotonic()
    try:
        listener_log = open(s.out / 'listener.log', 'w')
        logs.append(listener_log)
        procs['listener'] = subprocess.Popen(
            [sys.executable, '-m', 'helicoid_soak.listen', '--domain', str(s.domain),
             '--out', str(s.out / 'listener.jsonl')],
            env=env, stdout=subprocess.DEVNULL, stderr=listener_log)
        deadline = time.monotonic() + 30
        while not any(r.get('kind') == 'ready' for r in read_jsonl(s.out / 'listener.jsonl')):
            if procs['listener'].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'listener did not start: {(s.out / "listener.log").read_text()[-2000:]}')
            time.sleep(0.1)
        pub_log = open(s.out / 'publisher.log', 'w')
        logs.append(pub_log)
        procs['publisher'] = subprocess.Popen(
            [str(s.publisher), '--prefix', prefix, '--rate', str(rate), '--seed', str(s.seed),
             '--fault-period-s', str(s.fault_period_s), '--window-s', str(s.window_s),
             '--report', str(s.out / 'publisher.json'), '--windows', str(s.out / 'publisher_windows.jsonl')],
            env=env, stdout=subprocess.DEVNULL, stderr=pub_log)
        time.sleep(0.5)  # the publisher subscribes to the mirror before the node's first tick
        node_wall = time.time()
        node_mono = time.monotonic()
        # Timer mode: the checks account for every period of the node's deadline grid,
        # which only the timer keeps (input mode ticks when samples arrive).
        node = NodeProcess(cfg, binary=s.binary, workdir=s.out, prefix=prefix, domain_id=s.domain,
                           sets={'control.trigger': 'timer'}, log_path=s.out / 'node.log',
                           args=['--summary', s.out / 'summary.json']).start()
        procs['node'] = node.proc
        samples = []
        early_exit = None
        with open(s.out / 'samples.jsonl', 'w', buffering=1) as sf:
            k = 1
            while True:
                target = node_mono + k * s.sample_period_s
                if target > node_mono + s.duration_s:
                    break
                time.sleep(max(0.0, target - time.monotonic()))
                k += 1
                rec = {'t': time.monotonic() - node_mono, 'load': loadavg()}
                for name, p in procs.items():
                    rec[name] = proc_sample(p.pid) if p.poll() is None else None
                samples.append(rec)
                print(json.dumps(rec), file=sf)
                dead = [n for n, p in procs.items() if p.poll() is not None]
                if dead:
                    early_exit = {n: procs[n].returncode for n in dead}
                    break
        uptime_end = Path('/proc/loadavg').read_text().strip()
        t_stop = time.monotonic() - node_mono
        results = {}
        procs.pop('node')
        results['node'] = (node.stop(30), not node.killed)
        time.sleep(0.3)  # the publisher drains the node's last outputs
        results['publisher'] = stop(procs.pop('publisher'), 15)
        results['listener'] = stop(procs.pop('listener'), 15)
    finally:
        if node is not None:
            node.stop(5)
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        for f in logs:
            f.close()
    leftovers = iceoryx2_leftovers(prefix)
    raw = {
        'settings': {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(s).items()},
        'prefix': prefix,
        'rate_hz': rate,
        'node_start_wall': node_wall,
        'stop_at_s': t_stop,
        'early_exit': early_exit,
        'exit': {n: {'code': c, 'sigterm': ok} for n, (c, ok) in results.items()},
        'loadavg_start': uptime_start,
        'loadavg_end': uptime_end,
        'wall_s': time.monotonic() - t0,
        'iceoryx2_leftovers': leftovers,
    }
    (s.out / 'run.json').write_text(json.dumps(raw, indent=1) + '\n')
    return dict(raw, samples=samples)


def load_run(out: Path) -> dict:
    """The raw material of a finished run in `out` (run.json and samples.jsonl), for `analyse`."""
    raw = json.loads((out / 'run.json').read_text())
    raw['samples'] = read_jsonl(out / 'samples.jsonl')
    return raw


# --------------------------------------------------------------------------------------------
# analysis
# --------------------------------------------------------------------------------------------

def linfit(xs, ys):
    """Least-squares slope and intercept (None with fewer than two points)."""
    n = len(xs)
    if n < 2:
        return None, None
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return None, None
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    return slope, my - slope * mx


def _pick(lst, t):
    """The last record of `lst` (sorted by 'rel') at or before t, else None."""
    best = None
    for r in lst:
        if r['rel'] <= t:
            best = r
        else:
            break
    return best


def analyse(raw: dict, out: Path, limits: Limits) -> dict:
    rate = raw['rate_hz']
    summary = json.loads((out / 'summary.json').read_text()) if (out / 'summary.json').exists() else None
    pub = json.loads((out / 'publisher.json').read_text()) if (out / 'publisher.json').exists() else None
    pubwin = read_jsonl(out / 'publisher_windows.jsonl')
    listener = read_jsonl(out / 'listener.jsonl')
    node_log = (out / 'node.log').read_text(errors='replace') if (out / 'node.log').exists() else ''
    samples = raw['samples']
    settings = raw['settings']
    warmup, window = settings['warmup_s'], settings['window_s']
    diags = [dict(d, rel=d['t'] - raw['node_start_wall']) for d in listener if d.get('kind') == 'diag']
    ff_end = next((d for d in listener if d.get('kind') == 'end'), None)

    rep = {'settings': settings, 'rate_hz': rate, 'stop_at_s': raw['stop_at_s'],
           'loadavg_start': raw['loadavg_start'], 'loadavg_end': raw['loadavg_end'],
           'exit': raw['exit'], 'early_exit': raw['early_exit'],
           'iceoryx2_leftovers': raw['iceoryx2_leftovers']}

    # Resident memory.
    node_s = [(r['t'], r['node']) for r in samples if r.get('node')]
    after = [(t, m) for t, m in node_s if t >= warmup]
    mem = {}
    if node_s:
        first, last = node_s[0][1], node_s[-1][1]
        mem = {'samples': len(node_s), 'first_kib': first['VmRSS'], 'end_kib': last['VmRSS'],
               'hwm_end_kib': last['VmHWM'], 'threads_end': last['Threads'],
               'anon_end_kib': last['RssAnon'], 'shmem_end_kib': last['RssShmem'],
               'file_end_kib': last['RssFile'], 'cpu_s_end': last['cpu_s']}
    if len(after) >= 2:
        t_w, m_w = after[0]
        minutes = (after[-1][0] - t_w) / 60
        slope, _ = linfit([t / 60 for t, _ in after], [m['VmRSS'] for _, m in after])
        aslope, _ = linfit([t / 60 for t, _ in after], [m['RssAnon'] for _, m in after])
        mem.update({
            'warmup_at_s': t_w, 'warmup_kib': m_w['VmRSS'], 'warmup_anon_kib': m_w['RssAnon'],
            'growth_kib': after[-1][1]['VmRSS'] - m_w['VmRSS'],
            'anon_growth_kib': after[-1][1]['RssAnon'] - m_w['RssAnon'],
            'growth_kib_per_min': (after[-1][1]['VmRSS'] - m_w['VmRSS']) / minutes if minutes > 0 else None,
            'fit_slope_kib_per_min': slope, 'anon_fit_slope_kib_per_min': aslope,
            'min_after_warmup_kib': min(m['VmRSS'] for _, m in after),
            'last_change_at_s': next((t for t, m in reversed(node_s) if m['VmRSS'] != last['VmRSS']), 0.0),
            'second_half_from_s': node_s[-1][0] / 2,
            'second_half_growth_kib': after[-1][1]['VmRSS']
            - next(m for t, m in node_s if t >= node_s[-1][0] / 2)['VmRSS'],
            'max_after_warmup_kib': max(m['VmRSS'] for _, m in after),
            'node_cpu_percent': 100 * (after[-1][1]['cpu_s'] - m_w['cpu_s']) / (after[-1][0] - t_w)
            if after[-1][0] > t_w else None,
        })
        for name in ('publisher', 'listener'):
            ps = [(r['t'], r[name]) for r in samples if r.get(name) and r['t'] >= warmup]
            if len(ps) >= 2 and ps[-1][0] > ps[0][0]:
                mem[f'{name}_cpu_percent'] = 100 * (ps[-1][1]['cpu_s'] - ps[0][1]['cpu_s']) / (ps[-1][0] - ps[0][0])
                mem[f'{name}_rss_end_kib'] = ps[-1][1]['VmRSS']
    rep['memory'] = mem

    # Tick accounting.
    acct = {}
    if summary:
        ticks, overruns = summary['ticks'], summary['overruns']
        acct = {'ticks': ticks, 'overruns': overruns, 'sum_status_counts': sum(summary['status_counts']),
                'ticks_plus_overruns': ticks + overruns, 'node_run_s': summary['run_s'],
                'stopped_by': summary['stopped_by']}
        acct['run_s_x_rate'] = summary['run_s'] * rate
        if pub:
            mir = pub['mirror']
            acct.update({'mirror_received': mir['received'], 'mirror_missing': mir['totals']['missing'],
                         'mirror_late_ge_0_9_period': mir['totals'].get('late_ge_0_9_period'),
                         'mirror_grid_periods': mir['grid_periods'], 'mirror_span_s': mir['span_s'],
                         'mirror_span_x_rate_plus_1': mir['span_s'] * rate + 1 if mir['span_s'] is not None else None})
        if ff_end:
            acct['foot_forces_received'] = ff_end['total']
            acct['foot_forces_fraction'] = ff_end['total'] / ticks if ticks else None
            acct['foot_forces_by_status'] = ff_end['by_status']
            acct['foot_forces_decode_checked'] = ff_end.get('decode_checked')
            acct['foot_forces_decode_mismatches'] = ff_end.get('decode_mismatches')
        if diags:
            acct['foot_forces_published_last_diag'] = diags[-1]['values'].get('foot_forces published')
            acct['ticks_last_diag'] = diags[-1]['values'].get('ticks')
            # (ticks + overruns) against the diagnostics' own stamps: slope = the loop rate.
            xs = [d['stamp'] - diags[0]['stamp'] for d in diags]
            ys = [d['values']['ticks'] + d['values']['overruns'] for d in diags]
            slope, icpt = linfit(xs, ys)
            if slope:
                acct['diag_periods_per_s'] = slope
                acct['diag_fit_max_residual'] = max(abs(y - (slope * x + icpt)) for x, y in zip(xs, ys))
    rep['accounting'] = acct

    # Samples sent against the node's counters; status mix.
    if summary:
        rep['status'] = {n: {'ticks': summary['status'][n],
                             'fraction': summary['status'][n] / summary['ticks'] if summary['ticks'] else 0}
                         for n in STATUSES}
    if pub:
        seen = pub['faults_before_node_stop']
        rep['samples'] = {
            'published': pub['published'], 'valid': pub['valid'], 'publish_errors': pub['publish_errors'],
            'faults_sent': pub['faults'], 'faults_before_node_stop': seen,
            'valid_by_stance': pub['valid_by_stance'], 'valid_by_phase': pub['valid_by_phase'],
            'valid_beyond_cones': pub['valid_beyond_cones'], 'valid_with_mu_override': pub['valid_with_mu_override'],
            'publisher_wake_late_us': pub['publisher_wake_late_us'],
            'publisher_skipped_periods': pub['publisher_skipped_periods'],
            'publishing_s': pub['publishing_s'],
            'rejected_runs_on_mirror': pub['rejected_runs'],
        }
        if summary:
            rep['samples']['node'] = {'rejected_samples': summary['rejected_samples'],
                                      'stale_samples': summary['stale_samples'],
                                      'input_restarts': summary['input_restarts'],
                                      'ipc_errors': summary['ipc_errors'],
                                      'input_timeout_ticks': summary['status']['input_timeout'],
                                      'periods_missing_in_timeouts':
                                          pub['mirror']['totals'].get('missing_in_timeout', 0),
                                      'expected_input_timeout_ticks': seen['expected_input_timeout_ticks']}

    # Windows.
    end_t = raw['stop_at_s']
    n_win = max(1, round(end_t / window))  # a short tail joins the last window
    wins = []
    prev = {'ticks': 0, 'overruns': 0, 'status': {n: 0 for n in STATUSES}}
    for k in range(n_win):
        a, b = k * window, min((k + 1) * window, end_t)
        if k == n_win - 1 and summary:
            cur = {'ticks': summary['ticks'], 'overruns': summary['overruns'], 'status': summary['status'],
                   'wake_p99': summary['wakeup_us'][1], 'compute_p99': summary['compute_us'][1]}
        else:
            d = _pick(diags, b)
            if d is None:
                cur = dict(prev)
            else:
                v = d['values']
                cur = {'ticks': v['ticks'], 'overruns': v['overruns'],
                       'status': {n: v.get(n, 0) for n in STATUSES},
                       'wake_p99': v.get('wakeup latency p99 (µs)'), 'compute_p99': v.get('compute time p99 (µs)')}
        ticks = cur['ticks'] - prev['ticks']
        over = cur['overruns'] - prev['overruns']
        periods = ticks + over
        ws = [r for r in samples if a < r['t'] <= b]
        w = {'from_s': a, 'to_s': b, 'ticks': ticks, 'overruns': over,
             'overrun_fraction': over / periods if periods else 0.0,
             'overruns_per_min': over / ((b - a) / 60) if b > a else 0.0,
             'status': {n: cur['status'][n] - prev['status'][n] for n in STATUSES},
             'cumulative_wakeup_p99_us': cur.get('wake_p99'), 'cumulative_compute_p99_us': cur.get('compute_p99'),
             'rss_end_kib': ws[-1]['node']['VmRSS'] if ws and ws[-1].get('node') else None,
             'load1_mean': sum(r['load'][0] for r in ws) / len(ws) if ws else None}
        if k < len(pubwin):
            m = pubwin[k]['mirror']
            w['mirror'] = {'received': m['received'], 'missing': m['missing'],
                           'late_ge_0_9_period': m.get('late_ge_0_9_period'),
                           'wakeup_lateness_us': m['lateness_us'], 'allocation_us': m['solve_us'],
                           'input_age_us': m['input_age_us']}
        wins.append(w)
        prev = cur
    rep['windows'] = wins

    # Trend over the windows after the first (start-up, warm-up).
    full = [w for w in wins[1:] if w['to_s'] - w['from_s'] >= 0.5 * window] or wins
    third = max(1, len(full) // 3)
    trend = {}
    if full:
        def frac(ws):
            p = sum(w['ticks'] + w['overruns'] for w in ws)
            return sum(w['overruns'] for w in ws) / p if p else 0.0
        first, last = full[:third], full[-third:]
        trend = {'windows_compared': [len(first), len(last)], 'first_overrun_fraction': frac(first),
                 'last_overrun_fraction': frac(last)}
        mids = [(w['from_s'] + w['to_s']) / 120 for w in full]
        slope, _ = linfit(mids, [w['overrun_fraction'] for w in full])
        trend['overrun_fraction_slope_per_min'] = slope
        lat = [w['mirror']['wakeup_lateness_us'][1] for w in full if 'mirror' in w]
        alloc = [w['mirror']['allocation_us'][1] for w in full if 'mirror' in w]
        if lat:
            trend['mirror_wakeup_p99_us_first_last'] = [lat[0], lat[-1]]
            trend['mirror_allocation_p99_us_first_last'] = [alloc[0], alloc[-1]]
    rep['trend'] = trend
    rep['checks'] = checks(rep, summary, pub, node_log, limits)
    rep['passed'] = all(c['ok'] for c in rep['checks'])
    return rep


def checks(rep, summary, pub, node_log, lim: Limits) -> list:
    out = []

    def check(name, ok, detail):
        out.append({'name': name, 'ok': bool(ok), 'detail': detail})

    ex = rep['exit']
    check('no crash', summary is not None and rep['early_exit'] is None
          and all(e['code'] == 0 and e['sigterm'] for e in ex.values()) and 'panicked' not in node_log,
          f"exit codes {ex}, early exit {rep['early_exit']}, summary {'written' if summary else 'missing'}"
          + (', node panicked' if 'panicked' in node_log else ''))
    check('iceoryx2 resources released', not rep['iceoryx2_leftovers'], f"left: {rep['iceoryx2_leftovers'][:5]}")
    if summary is None or pub is None:
        check('reports present', False, f"summary {'ok' if summary else 'missing'}, publisher report "
              f"{'ok' if pub else 'missing'}")
        return out
    a = rep['accounting']
    check('ticks = sum of status counts', a['ticks'] == a['sum_status_counts'],
          f"{a['ticks']} ticks, {a['sum_status_counts']} in the status counts")
    gp = a.get('mirror_grid_periods')
    check('ticks + overruns = periods elapsed', gp is not None and abs(a['ticks_plus_overruns'] - gp) <= lim.tick_tolerance
          and a['ticks_plus_overruns'] <= a['run_s_x_rate'] + 1,
          f"{a['ticks_plus_overruns']} ticks + overruns; {gp} periods from first to last tick on the mirror "
          f"({a.get('mirror_span_s')} s x {rep['rate_hz']:g} Hz + 1); node run {a['node_run_s']:.3f} s "
          f"(upper bound {a['run_s_x_rate']:.0f}); tolerance {lim.tick_tolerance}")
    s = rep['samples']
    seen, sent, node = s['faults_before_node_stop'], s['faults_sent'], s['node']
    # A valid sample the node rejected shows on the mirror as a run of rejected_input that no
    # invalid sample explains (seen under heavy load: see the report); those are subtracted.
    runs = s['rejected_runs_on_mirror']
    for key, counter in (('invalid', 'rejected_samples'), ('stale', 'stale_samples'), ('restarts', 'input_restarts')):
        lo = seen[key] - max(1, math.floor(lim.counter_tolerance * seen[key])) if seen[key] else 0
        extra = runs['unexplained'] if key == 'invalid' else 0
        note = (f"; {extra} rejected_input run(s) on the mirror not explained by an invalid sample, at "
                f"{[round(t, 3) for t in runs['unexplained_at_s'][:10]]} s") if extra else ''
        check(f'{counter} = {key} samples sent', lo <= node[counter] - extra <= sent[key],
              f"node {node[counter]}; sent {seen[key]} before the node stopped ({sent[key]} in all); "
              f"accepted [{lo}, {sent[key]}]{note}")
    # Each silence of D ms should give D - 50 input_timeout ticks, +-1 for where the node's ticks
    # fall (+-3 allowed), less the periods the node skipped (overruns) inside it: those are
    # counted on the mirror as missing periods just before an input_timeout output. The
    # silences are the planned pauses and the publisher's stalls (two valid samples further
    # apart than the timeout outside a pause: the publisher was not run in time).
    exp, got, pauses = node['expected_input_timeout_ticks'], node['input_timeout_ticks'], seen['pauses']
    stalls = seen['stalls']
    skipped = node['periods_missing_in_timeouts']
    lo, hi = exp - 3 * (pauses + stalls) - skipped, exp + 3 * (pauses + stalls)
    check('input_timeout ticks match the pauses', lo <= got <= hi,
          f"{got} ticks, {exp:.0f} expected from {pauses} pauses ({seen['silent_ms']:.0f} ms silent) and "
          f"{stalls} publisher stalls ({seen['stall_ms']:.0f} ms), {skipped} periods missing inside them; "
          f"accepted [{max(0, lo):.0f}, {hi:.0f}]")
    missing = [n for n in REQUIRED_STATUSES if summary['status'][n] == 0]
    check('every input-driven status path taken', not missing, f"never: {missing}" if missing else
          ', '.join(f"{n} {summary['status'][n]}" for n in STATUSES))
    m = rep['memory']
    if 'fit_slope_kib_per_min' in m:
        check('resident memory flat', m['growth_kib'] <= lim.max_rss_growth_kib
              and (m['fit_slope_kib_per_min'] or 0) <= lim.max_rss_slope_kib_per_min
              and m['second_half_growth_kib'] <= lim.max_rss_second_half_growth_kib,
              f"VmRSS {m['warmup_kib']} KiB at {m['warmup_at_s']:.0f} s -> {m['end_kib']} KiB: "
              f"{m['growth_kib']:+d} KiB, fit {m['fit_slope_kib_per_min']:+.1f} KiB/min, "
              f"{m['second_half_growth_kib']:+d} KiB after {m['second_half_from_s']:.0f} s (limits "
              f"{lim.max_rss_growth_kib:g} KiB, {lim.max_rss_slope_kib_per_min:g} KiB/min, "
              f"{lim.max_rss_second_half_growth_kib:g} KiB)")
    else:
        check('resident memory flat', False, 'fewer than two samples after the warm-up')
    t = rep['trend']
    if t:
        bound = lim.overrun_growth_factor * t['first_overrun_fraction'] + lim.overrun_growth_margin
        check('no overrun growth', t['last_overrun_fraction'] <= bound,
              f"overrun fraction {t['first_overrun_fraction']:.4%} in the first {t['windows_compared'][0]} "
              f"window(s) after the first, {t['last_overrun_fraction']:.4%} in the last {t['windows_compared'][1]}; "
              f"limit {bound:.4%}")
    frac = a['overruns'] / a['ticks_plus_overruns'] if a['ticks_plus_overruns'] else 1.0
    check('overruns bounded', frac <= lim.max_overrun_fraction,
          f"{a['overruns']} overruns = {frac:.3%} of the periods (limit {lim.max_overrun_fraction:.1%})")
    ffr = a.get('foot_forces_fraction')
    bad = a.get('foot_forces_decode_mismatches')
    check('/foot_forces received', ffr is not None and ffr >= lim.min_foot_forces_fraction and not bad,
          f"{a.get('foot_forces_received')} of {a['ticks']} ticks ({(ffr or 0):.2%}; limit "
          f"{lim.min_foot_forces_fraction:.0%}); node published {a.get('foot_forces_published_last_diag')} "
          f"by its last diagnostics; status byte checked against a full decode on "
          f"{a.get('foot_forces_decode_checked')} samples, {bad} mismatches")
    return out


# --------------------------------------------------------------------------------------------
# summary
# --------------------------------------------------------------------------------------------

def _q(v):
    return '-' if v is None else (f'{v:.1f}' if isinstance(v, float) else str(v))


def summary_text(rep: dict) -> str:
    L = []
    st = rep['settings']
    L.append(f"helicoid soak: {st['duration_s']:g} s at {rep['rate_hz']:g} Hz, domain {st['domain']}, "
             f"seed {st['seed']}, faults every ~{st['fault_period_s']:g} s; out {st['out']}")
    L.append(f"load average at start {rep['loadavg_start']}, at end {rep['loadavg_end']}")
    m = rep['memory']
    if 'growth_kib' in m:
        L.append(f"RSS: {m['first_kib']} KiB at 1 s, {m['warmup_kib']} KiB at {m['warmup_at_s']:.0f} s, "
                 f"{m['end_kib']} KiB at end: {m['growth_kib']:+d} KiB after the warm-up "
                 f"({_q(m['growth_kib_per_min'])} KiB/min end-to-end, fit {m['fit_slope_kib_per_min']:+.2f} KiB/min, "
                 f"{m['second_half_growth_kib']:+d} KiB in the second half, last change at {m['last_change_at_s']:.0f} s); "
                 f"anon {m['anon_growth_kib']:+d} KiB; VmHWM {m['hwm_end_kib']} KiB; {m['threads_end']} threads; "
                 f"node CPU {_q(m.get('node_cpu_percent'))} %, publisher {_q(m.get('publisher_cpu_percent'))} %, "
                 f"listener {_q(m.get('listener_cpu_percent'))} %")
    a = rep['accounting']
    if a:
        L.append(f"ticks {a['ticks']} = status sum {a['sum_status_counts']}; ticks + overruns "
                 f"{a['ticks_plus_overruns']} vs mirror periods {a.get('mirror_grid_periods')} "
                 f"({_q(a.get('mirror_span_s'))} s); overruns {a['overruns']}; mirror received "
                 f"{a.get('mirror_received')}, missing {a.get('mirror_missing')} (woken >= 0.9 period late: "
                 f"{a.get('mirror_late_ge_0_9_period')}); /foot_forces "
                 f"{a.get('foot_forces_received')} ({(a.get('foot_forces_fraction') or 0):.2%})")
    if 'status' in rep:
        L.append('status: ' + ', '.join(f"{n} {v['ticks']} ({v['fraction']:.2%})" for n, v in rep['status'].items()))
    if 'samples' in rep:
        s = rep['samples']
        f, n = s['faults_before_node_stop'], s.get('node', {})
        L.append(f"samples: {s['published']} published ({s['valid']} valid, {s['valid_beyond_cones']} beyond the "
                 f"cones); faults {f['by_kind']}")
        L.append(f"node counters: rejected {n.get('rejected_samples')} / invalid sent {f['invalid']}, stale "
                 f"{n.get('stale_samples')} / {f['stale']}, restarts {n.get('input_restarts')} / {f['restarts']}, "
                 f"input_timeout ticks {n.get('input_timeout_ticks')} / expected {f['expected_input_timeout_ticks']:.0f} "
                 f"({f['pauses']} pauses, {f['stalls']} publisher stalls of {f['stall_ms']:.0f} ms)")
    L.append('window          ticks  overruns  ovr/min  cum wake p99  cum comp p99  mirror wake p99/p99.9/max  '
             'alloc p99  RSS KiB  load1   (µs; "cum": the node\'s since start; mirror lateness saturates at '
             '0.9 period)')
    for w in rep['windows']:
        mw = w.get('mirror', {})
        lat = mw.get('wakeup_lateness_us', [None] * 4)
        al = mw.get('allocation_us', [None] * 4)
        L.append(f"{w['from_s']:6.0f}-{w['to_s']:<6.0f} {w['ticks']:8d} {w['overruns']:9d} {w['overruns_per_min']:8.1f} "
                 f"{_q(w['cumulative_wakeup_p99_us']):>13} {_q(w['cumulative_compute_p99_us']):>13} "
                 f"{_q(lat[1]):>10}/{_q(lat[2])}/{_q(lat[3]):<10} {_q(al[1]):>10} {_q(w['rss_end_kib']):>8} "
                 f"{_q(w['load1_mean']):>6}")
    for c in rep['checks']:
        L.append(f"{'PASS' if c['ok'] else 'FAIL'}  {c['name']}: {c['detail']}")
    L.append('soak: ' + ('passed' if rep['passed'] else 'FAILED'))
    return '\n'.join(L)


def soak(s: Settings, analyse_only: bool = False) -> dict:
    raw = load_run(s.out) if analyse_only else run(s)
    rep = analyse(raw, s.out, s.limits)
    (s.out / 'report.json').write_text(json.dumps(rep, indent=1) + '\n')
    return rep


def main(argv=None) -> int:
    d = Settings()
    p = argparse.ArgumentParser(prog='python -m helicoid_soak', description=__doc__.splitlines()[0])
    p.add_argument('--duration', type=float, default=d.duration_s, help='seconds of node run (default 600)')
    p.add_argument('--out', type=Path, default=d.out, help='output directory (default out/soak)')
    p.add_argument('--domain', type=int, default=d.domain, help='DDS domain (default 165)')
    p.add_argument('--warmup', type=float, default=d.warmup_s, help='RSS reference time, s (default 30)')
    p.add_argument('--window', type=float, default=d.window_s, help='window length, s (default 60)')
    p.add_argument('--seed', type=int, default=d.seed)
    p.add_argument('--fault-period', type=float, default=d.fault_period_s, help='mean s between faults (5)')
    p.add_argument('--config', type=Path, default=d.config, help='node config (default config/hexapod.yaml)')
    p.add_argument('--binary', type=Path, default=d.binary)
    p.add_argument('--publisher', type=Path, default=d.publisher)
    p.add_argument('--analyse-only', action='store_true',
                   help='do not run: analyse the files of an earlier run in --out (other limits)')
    for f in dataclasses.fields(Limits):
        p.add_argument('--' + f.name.replace('_', '-'), type=type(f.default), default=f.default,
                       help=f'limit (default {f.default})')
    a = p.parse_args(argv)
    if a.duration <= 0 or a.window <= 0 or a.warmup < 0 or not 0 <= a.domain <= 232:
        p.error('--duration and --window > 0, --warmup >= 0, --domain in 0..232')
    if a.warmup >= a.duration:
        p.error('--warmup must be shorter than --duration')
    lim = Limits(**{f.name: getattr(a, f.name) for f in dataclasses.fields(Limits)})
    s = Settings(duration_s=a.duration, out=a.out, domain=a.domain, warmup_s=a.warmup, window_s=a.window,
                 seed=a.seed, fault_period_s=a.fault_period, config=a.config, binary=a.binary,
                 publisher=a.publisher, limits=lim)
    try:
        rep = soak(s, analyse_only=a.analyse_only)
    except (RuntimeError, OSError, subprocess.CalledProcessError) as e:
        print(f'soak: setup failed: {e}', file=sys.stderr)
        return 2
    print(summary_text(rep))
    return 0 if rep['passed'] else 1


if __name__ == '__main__':
    sys.exit(main())
