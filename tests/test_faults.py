"""Fault injection against the real `helicoid run` binary and real peers (issue
"Reliability", item 3):

a) the iceoryx2 input publisher (a separate Python process) killed with SIGKILL and
   restarted, three times: the node notices the timeout, removes the dead publisher's
   iceoryx2 resources itself (its sweep) and takes the new stream without a restart;
b) the node killed with SIGKILL and started again while the publisher keeps publishing;
c) Cyclone DDS subscribers joining and leaving /foot_forces (20 processes, in sequence and
   four at a time, half of them killed): the loop keeps its rate and nothing blocks;
d) the config file deleted, truncated, emptied and replaced by garbage or refused values
   during hot reload: the node keeps publishing with the last good config, counts every
   refusal, and applies a later valid file;
e) a network cut (veth link down for 3 s) between the node and a DDS subscriber in its own
   network namespace: the loop keeps its rate, publishing goes on, delivery resumes.

Each test has its own iceoryx2 prefix and DDS domain (`dds_domain()`),
stops every process it started and removes its prefix's iceoryx2 files in `finally`. The
figures each test measured are printed (pytest -s shows them) and asserted with margins a
loaded 2-core machine keeps: the loop thread on SCHED_FIFO (as deployed), overruns below 2 %
of the ticks (or below 1.5 times those of a bare 1 kHz loop run beside the node, plus 0.5 %,
when the machine itself misses more), timeouts of tens of seconds. About 35 s in all.
"""

import os
import signal
import time

import pytest

from helicoid_testing import (  # noqa: F401 (built: autouse fixture)
    report,
    timing_bound,
    ANSWERED,
    Netns,
    Node,
    bare_overruns,
    built,
    dds_domain,
    dds_subscriber,
    helper,
    iox_files,
    iox_nodes,
    ip_usable,
    loop_values,
    rate_between,
    remove_prefix_files,
    stamp_s,
    stop_all,
    yaml_set,
)

DIAG = ("--type", "diagnostics", "--topic", "/diagnostics")
#: Overruns allowed, as a fraction of the ticks (the loop skips and counts missed periods)...
MAX_OVERRUN_FRACTION = 0.02
#: ... unless the machine itself missed more: a bare loop beside the node (same SCHED_FIFO
#: priority, timer slack and sleep) then allows this many times its own overruns, plus 0.5 %.
#: A loop that blocks (a publish waiting on the network, a reload on the loop) misses
#: hundreds to thousands of periods the bare loop does not.
BARE_FACTOR = 1.5
#: The loop thread on SCHED_FIFO, as a deployment runs it (root only; refused, the node warns
#: and runs on). On a 2-core machine the Python peers these tests start would otherwise take
#: the loop's CPU (measured here without it: up to 4.5 % overruns in test a, with it 0.5 %).
#: What SCHED_FIFO cannot hide — a blocking call or a lock on the loop — is what the figures
#: below catch; what it cannot prevent either (wake-ups delayed by the kernel while other
#: processes start) the bare loop measures.
RT = {"realtime.priority": 50}


def is_ff(m):
    """A FootForces message (from the subscriber CLI)."""
    return "contacts" in m


def is_diag(m):
    """A DiagnosticArray message."""
    return isinstance(m.get("status"), list)


def start_bare(tmp_path):
    """The reference bare loop, at the loop's rate and priority."""
    bare = helper(tmp_path, "bare", "bareloop", "--rate", 1000, "--priority", RT["realtime.priority"])
    bare.wait_for(lambda l: l.get("event") == "ready", 30, "bare loop")
    return bare


def allowed_overruns(ticks, bare_over):
    return max(MAX_OVERRUN_FRACTION * ticks, BARE_FACTOR * bare_over + 0.005 * ticks)


def check_window(d1, d2, bare, what):
    """The loop kept its rate between two /diagnostics messages: ticks per wall second and
    overruns within the limits above. Returns the window's figures (with the bare loop's)."""
    w = rate_between(d1, d2)
    w["bare_overruns"], _ = bare_overruns(bare, stamp_s(d1), stamp_s(d2))
    allowed = allowed_overruns(w["ticks"], w["bare_overruns"])
    assert w["ticks"] > 0, (what, w)
    assert w["overruns"] <= allowed, (what, w)
    # Ticks against wall time (20 ticks for reading "last tick" and the stamp apart).
    assert w["ticks"] >= 1000 * w["seconds"] - allowed - 20, (what, w)
    return w


def check_final(node, log, bare, whole_run=True):
    """The node stopped cleanly on SIGTERM, and (whole_run) its whole run kept the rate: its
    summary's ticks against the wall time between start and stop, its overruns within the
    limits. Returns (ticks, overruns, run seconds, the bare loop's overruns meanwhile)."""
    assert node.proc.returncode == 0, log[-3000:]
    assert "panicked" not in log
    ticks, overruns = node.final_stats()
    run_s = node.stopped - node.started
    bare_over, _ = bare_overruns(bare, node.started_wall, node.stopped_wall)
    if whole_run:
        allowed = allowed_overruns(ticks, bare_over)
        assert overruns <= allowed, (ticks, overruns, bare_over)
        # Start-up (DDS participant, allocator) and the stop take up to a second of the run.
        assert ticks >= 1000 * (run_s - 1.0) - allowed, (ticks, run_s, bare_over)
    return ticks, overruns, round(run_s, 2), bare_over


def diag_after(diag, wall, timeout=30):
    """The first /diagnostics message stamped after wall-clock time `wall`."""
    return diag.wait_for(lambda m: is_diag(m) and stamp_s(m) > wall, timeout, f"diagnostics after {wall:.3f}")


def wait_until(cond, timeout, what):
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"not within {timeout} s: {what}")
        time.sleep(0.02)
    return time.monotonic()


def test_input_publisher_killed_and_restarted(tmp_path):
    """(a) SIGKILL the iceoryx2 publisher three times and start a new one each time."""
    bare = start_bare(tmp_path)
    domain = dds_domain()
    node = Node(tmp_path, "kpub", domain, extra=RT)
    prefix = node.prefix
    mirror = diag = None
    pubs = []
    cycles = []
    try:
        mirror = helper(tmp_path, "mirror", "mirror", "--prefix", prefix)
        mirror.wait_for(lambda l: l.get("status") == "no_input", 30, "node output (no_input)")
        time.sleep(0.3)
        # The node and the mirror alone: every later process must leave exactly this.
        baseline = iox_files(prefix)
        pub = helper(tmp_path, "pub0", "publish", "--prefix", prefix, "--rate", 500)
        pubs.append(pub)
        ready = pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
        mirror.wait_for(lambda l: l["t"] >= ready["t"] and l.get("status") in ANSWERED, 30, "an answer")
        for cycle in range(3):
            time.sleep(0.5)
            pid = pub.proc.pid
            assert ("alive", "helicoid-py-contact-state-pub", pid) in iox_nodes(prefix)
            files_with_pub = iox_files(prefix)
            assert len(files_with_pub) > len(baseline)

            t_kill = time.monotonic()
            pub.proc.kill()  # SIGKILL: its iceoryx2 node is left behind, dead
            pub.proc.wait()
            seen_dead = ("dead", "helicoid-py-contact-state-pub", pid) in iox_nodes(prefix)
            timed_out = mirror.wait_for(lambda l: l["t"] > t_kill and l.get("status") == "input_timeout", 10, "input_timeout")
            # Nobody creates an iceoryx2 node meanwhile (the mirror exists since the start):
            # only the node's own sweep can remove the dead publisher's resources.
            t_clean = wait_until(
                lambda: all(n[2] != pid for n in iox_nodes(prefix)) and iox_files(prefix) == baseline,
                10,
                f"the dead publisher's node and files removed: {sorted(set(iox_files(prefix)) ^ set(baseline))}",
            )

            t_restart = time.monotonic()
            pub = helper(tmp_path, f"pub{cycle + 1}", "publish", "--prefix", prefix, "--rate", 500)
            pubs.append(pub)
            ready = pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
            back = mirror.wait_for(lambda l: l["t"] >= ready["t"] and l.get("status") in ANSWERED, 30, "an answer again")
            assert back["seq"] < 50_000  # the new stream (it counts from 1)
            cycles.append(
                {
                    "input_timeout_after_ms": round((timed_out["t"] - t_kill) * 1e3, 1),
                    "seen_dead": seen_dead,
                    "stale_files": len(files_with_pub) - len(baseline),
                    "cleaned_after_ms": round((t_clean - t_kill) * 1e3, 1),
                    "publisher_start_s": round(ready["t"] - t_restart, 2),
                    "answer_after_first_sample_ms": round((back["t"] - ready["t"]) * 1e3, 1),
                }
            )
            # Each event was awaited above; how long each took is a figure.
            timing_bound(timed_out["t"] - t_kill < 2.0, f"input_timeout {timed_out['t'] - t_kill:.3f} s after the kill")
            # Swept within a period (1 s) plus the machine's delays.
            timing_bound(t_clean - t_kill < 5.0, f"the dead publisher swept {t_clean - t_kill:.3f} s after the kill")
            timing_bound(back["t"] - ready["t"] < 5.0, f"answered {back['t'] - ready['t']:.3f} s after the new publisher's first sample")

        log = node.log_text()
        for p in pubs[:-1]:
            assert f"removed the stale resources of dead node helicoid-py-contact-state-pub (pid {p.proc.pid}," in log, log[-3000:]
        diag = dds_subscriber(tmp_path, "diag", domain, 1, 30, DIAG)
        loop = loop_values(diag.wait_for(is_diag, 40, "diagnostics"))
        assert int(loop["publisher restarts"]) == 3, loop
        assert int(loop["iceoryx2 errors"]) == 0, loop
    finally:
        stop_all(diag, *pubs, mirror)
        code, log = node.stop()
        stop_all(bare)
        left = iox_files(prefix)
        remove_prefix_files(prefix)
    ticks, overruns, run_s, bare_over = check_final(node, log, bare)
    # Only iceoryx2's per-prefix management segment outlives a clean stop.
    assert [os.path.basename(f) for f in left if "global_mgmt" not in f] == [], left
    report("a", cycles=cycles, ticks=ticks, overruns=overruns, bare_overruns=bare_over, run_s=run_s, publisher_restarts=loop["publisher restarts"])


def test_node_killed_and_restarted(tmp_path):
    """(b) SIGKILL the node while the publisher runs; a new node on the same prefix serves again."""
    bare = start_bare(tmp_path)
    domain = dds_domain()
    node1 = Node(tmp_path, "knode", domain, extra=RT)
    prefix = node1.prefix
    node2 = pub = mirror = sub = None
    try:
        pub = helper(tmp_path, "pub", "publish", "--prefix", prefix, "--rate", 500)
        pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
        mirror = helper(tmp_path, "mirror", "mirror", "--prefix", prefix)
        mirror.wait_for(lambda l: l.get("status") in ANSWERED, 30, "an answer")
        time.sleep(0.5)

        pid1 = node1.proc.pid
        t_kill = time.monotonic()
        node1.kill()
        dead = sorted(n for n in iox_nodes(prefix) if n[2] == pid1)
        # Its three iceoryx2 nodes: the input subscribers of both payload versions and the output.
        assert dead == [("dead", "helicoid-contact-state-sub", pid1), ("dead", "helicoid-contact-state-v2-sub", pid1), ("dead", "helicoid-foot-forces-pub", pid1)], iox_nodes(prefix)
        stale = len(iox_files(prefix))
        time.sleep(1.0)
        assert not [l for l in mirror.lines() if l.get("stamp", 0) > t_kill + 0.01], "output after the kill"
        assert pub.proc.poll() is None, pub.text()[-1000:]

        t_restart = time.monotonic()
        node2 = Node(tmp_path, "knode", domain, prefix=prefix, extra=RT, tag="2")
        back = mirror.wait_for(lambda l: l.get("stamp", 0) > t_restart and l.get("status") in ANSWERED, 30, "an answer of the new node")
        nodes = iox_nodes(prefix)
        assert not [n for n in nodes if n[2] == pid1], nodes  # the killed node's, removed
        assert ("alive", "helicoid-contact-state-sub", node2.proc.pid) in nodes, nodes
        assert ("alive", "helicoid-contact-state-v2-sub", node2.proc.pid) in nodes, nodes
        assert ("alive", "helicoid-foot-forces-pub", node2.proc.pid) in nodes, nodes
        assert ("alive", "helicoid-py-contact-state-pub", pub.proc.pid) in nodes, nodes

        # DDS as well: a new Cyclone subscriber gets answers of the new node.
        sub = dds_subscriber(tmp_path, "sub", domain, 20, 30)
        assert sub.proc.wait(timeout=45) == 0, sub.text()[-2000:]
        msgs = [m for m in sub.lines() if is_ff(m)]
        assert len(msgs) == 20 and all(m["status_name"] in ANSWERED for m in msgs), [m["status_name"] for m in msgs]
        t_end = time.monotonic()
        assert pub.proc.poll() is None, pub.text()[-1000:]
        assert pub.stop() == 0
        done = pub.wait_for(lambda l: l.get("event") == "done", 5, "publisher summary")
    finally:
        stop_all(sub, pub, mirror, node1)
        code, log = node2.stop() if node2 else (None, "")
        stop_all(bare)
        remove_prefix_files(prefix)
    ticks, overruns, run_s, bare_over = check_final(node2, log, bare)
    # The publisher never failed and never stalled for long (a node restart is not its concern).
    assert done["errors"] == 0, done
    timing_bound(done["max_gap_ms"] < 1000, f"the publisher stalled {done['max_gap_ms']} ms: {done}")
    timing_bound(done["sent"] >= 0.5 * 500 * (t_end - t_kill), f"the publisher sent {done['sent']} in {t_end - t_kill:.1f} s at 500 Hz: {done}")
    report(
        "b",
        killed_node_dead_iox_nodes=len(dead),
        files_while_dead=stale,
        restart_to_answer_ms=round((back["t"] - t_restart) * 1e3, 1),
        publisher=done,
        node2_ticks=ticks,
        node2_overruns=overruns,
        bare_overruns=bare_over,
        node2_run_s=run_s,
    )


def test_dds_subscribers_join_and_leave(tmp_path):
    """(c) 20 Cyclone subscriber processes join and leave, in sequence and four at a time."""
    bare = start_bare(tmp_path)
    domain = dds_domain()
    node = Node(tmp_path, "churn", domain, extra=RT)
    pub = diag = None
    subs = []
    joined = []
    try:
        pub = helper(tmp_path, "pub", "publish", "--prefix", node.prefix, "--rate", 500)
        pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
        diag = dds_subscriber(tmp_path, "diag", domain, 100_000, 170, DIAG)
        d0 = diag.wait_for(is_diag, 40, "diagnostics")
        t0 = time.monotonic()

        def got_message(s):
            return s.wait_for(lambda m: is_ff(m) or is_diag(m), 40, "a message")

        def leave(s, kill):
            if kill:
                s.stop(signal.SIGKILL)  # gone without a goodbye: DDS only notices by lease
            else:
                assert s.proc.wait(timeout=40) == 0, s.text()[-1500:]  # --count reached
                s.stop()

        # In sequence: join, receive, leave (every other one killed).
        for i in range(12):
            s = dds_subscriber(tmp_path, f"seq{i}", domain, 5, 40)
            subs.append(s)
            t = time.monotonic()
            got_message(s)
            joined.append(round(time.monotonic() - t, 2))
            leave(s, kill=i % 2 == 1)
        # Four at a time: two leave when done, one is killed, and one reliable /diagnostics
        # reader is killed (a reliable writer keeps a killed reader until its lease ends).
        for batch in range(2):
            group = [
                dds_subscriber(tmp_path, f"b{batch}_{k}", domain, 5 if k != 3 else 1000, 40, DIAG + ("--reliable",) if k == 3 else ())
                for k in range(4)
            ]
            subs += group
            for s in group:
                got_message(s)
            for k, s in enumerate(group):
                leave(s, kill=k in (1, 3))
        churn_s = time.monotonic() - t0
        d1 = diag_after(diag, time.time())
        # Every subscriber got answers of the node.
        for s in subs:
            msgs = [m for m in s.lines() if is_ff(m) or is_diag(m)]
            assert msgs, (s.name, s.text()[-1500:])
            assert all(m["status_name"] in ANSWERED for m in msgs if is_ff(m)), s.name
        window = check_window(d0, d1, bare, "during the churn")
        # The publishing thread kept up with the loop: nothing blocked it.
        assert window["published"] > 0 and window["publish_errors"] == 0, window
        timing_bound(window["published"] >= 0.9 * window["ticks"], f"the ROS thread published {window['published']} of {window['ticks']} ticks: {window}")
        stamps = [stamp_s(m) for m in diag.lines() if is_diag(m)]
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        # /diagnostics comes from the publishing thread once a second: it never stalled.
        assert len(stamps) >= 2, stamps
        timing_bound(max(gaps) < 3.0, f"/diagnostics gaps {gaps}")
    finally:
        stop_all(diag, *subs, pub)
        code, log = node.stop()
        stop_all(bare)
        remove_prefix_files(node.prefix)
    ticks, overruns, run_s, bare_over = check_final(node, log, bare)
    report(
        "c",
        subscribers=len(subs),
        churn_s=round(churn_s, 1),
        join_to_first_message_s=joined,
        window=window,
        max_diag_gap_s=round(max(gaps), 2),
        ticks=ticks,
        overruns=overruns,
        bare_overruns=bare_over,
        run_s=run_s,
    )


def test_config_file_faults_during_hot_reload(tmp_path):
    """(d) delete, truncate, empty and garble the config file while the node runs."""
    bare = start_bare(tmp_path)
    # A solver budget a loaded machine cannot miss, so that the final change shows as
    # `degraded` and not as `timeout`; an input timeout a stalled Python publisher cannot
    # reach (this test is about the file, not the input).
    domain = dds_domain()
    node = Node(tmp_path, "cfg", domain, extra={**RT, "allocator.time_budget_us": 20000.0, "control.input_timeout_ms": 1000.0})
    pub = mirror = diag = None
    path = node.config_path
    good = node.config_text

    def replace(data):
        tmp = path.with_name("node.yaml.tmp")
        (tmp.write_bytes if isinstance(data, bytes) else tmp.write_text)(data)
        os.replace(tmp, path)  # what editors and deployment tools do

    faults = [
        ("deleted", path.unlink),
        ("replaced by its first third", lambda: replace(good[: len(good) // 3])),
        ("truncated in place to 10 bytes", lambda: os.truncate(path, 10)),
        ("emptied", lambda: os.truncate(path, 0)),
        ("replaced by binary garbage", lambda: replace(bytes(range(256)) * 8)),
        ("replaced by YAML garbage", lambda: replace("control: [1, 2\n  legs: {{{\n\t- :")),
        ("normal_max below normal_min", lambda: replace(yaml_set(good, "legs.normal_max", 1.0))),
        ("a restart field changed", lambda: replace(yaml_set(good, "control.rate_hz", 500.0))),
    ]
    try:
        pub = helper(tmp_path, "pub", "publish", "--prefix", node.prefix, "--rate", 500)
        pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
        mirror = helper(tmp_path, "mirror", "mirror", "--prefix", node.prefix)
        first = mirror.wait_for(lambda l: l.get("status") == "fast_path", 30, "fast_path")
        diag = dds_subscriber(tmp_path, "diag", domain, 100_000, 120, DIAG)
        d0 = diag.wait_for(is_diag, 40, "diagnostics")
        assert (loop_values(d0)["reloads applied"], loop_values(d0)["reloads rejected"]) == ("0", "0"), loop_values(d0)

        for _name, act in faults:
            act()
            time.sleep(0.4)  # the reload thread looks every 20 ms
        d1 = diag_after(diag, time.time())
        t_valid = time.monotonic()
        replace(yaml_set(good, "legs.normal_max", 5.0))  # valid: 6 x 5 N cannot carry 43 N
        applied = mirror.wait_for(lambda l: l["t"] > t_valid and l.get("status") == "degraded", 10, "the valid change applied")
        d2 = diag_after(diag, time.time())

        during = [l for l in mirror.lines() if first["t"] <= l["t"] < t_valid and "status" in l]
        assert {l["status"] for l in during} == {"fast_path"}, during  # last good config throughout
        v1, v2 = loop_values(d1), loop_values(d2)
        assert (v1["reloads applied"], v1["reloads rejected"]) == ("0", str(len(faults))), v1
        assert (v2["reloads applied"], v2["reloads rejected"]) == ("1", str(len(faults))), v2
        window = check_window(d0, d1, bare, "during the file faults")
        assert window["published"] > 0 and window["publish_errors"] == 0, window
        timing_bound(window["published"] >= 0.9 * window["ticks"], f"the ROS thread published {window['published']} of {window['ticks']} ticks: {window}")
        assert applied["fmax"] <= 5.0 + 1e-6, applied
        timing_bound(applied["t"] - t_valid < 2.0, f"the valid file applied {applied['t'] - t_valid:.3f} s after it was written")
    finally:
        stop_all(diag, mirror, pub)
        code, log = node.stop()
        stop_all(bare)
        remove_prefix_files(node.prefix)
    # After the last (valid) change the solver runs every tick: its cost is not a fault.
    ticks, overruns, run_s, bare_over = check_final(node, log, bare, whole_run=False)
    # One line each, from the configuration's one change path (crates/helicoid-node/src/live.rs).
    refusals = [l for l in log.splitlines() if "helicoid_node::live" in l and "keeping the running configuration" in l]
    assert len(refusals) == len(faults), refusals
    assert sum("helicoid_node::live" in l and "reloaded: legs.defaults.normal_max = 5" in l for l in log.splitlines()) == 1
    report(
        "d",
        faults=[n for n, _ in faults],
        reloads_rejected=v2["reloads rejected"],
        reloads_applied=v2["reloads applied"],
        window=window,
        valid_change_applied_after_ms=round((applied["t"] - t_valid) * 1e3, 1),
        ticks=ticks,
        overruns=overruns,
        bare_overruns=bare_over,
        run_s=run_s,
    )


def test_network_cut_to_a_subscriber_in_another_namespace(tmp_path):
    """(e) DDS to a subscriber in its own network namespace; the veth link down for 3 s."""
    why = ip_usable()
    if why:
        pytest.skip(why)
    node = pub = ff = diag = None
    cut_s = 3.0
    domain = dds_domain()
    bare = start_bare(tmp_path)
    try:
        with Netns("e") as net:
            try:
                # DDS on every interface (no loopback-only): the veth is one of them. It must
                # exist before the node starts (RustDDS lists the interfaces at start).
                node = Node(tmp_path, "net", domain, extra=RT, localhost_only=False)
                pub = helper(tmp_path, "pub", "publish", "--prefix", node.prefix, "--rate", 500)
                pub.wait_for(lambda l: l.get("event") == "ready", 30, "first sample")
                env = {"CYCLONEDDS_URI": net.cyclone_config(tmp_path / "cyclone_ns.xml")}
                ff = dds_subscriber(tmp_path, "ff", domain, 1_000_000, 120, ("--no-loopback",), netns=net.ns, env=env)
                diag = dds_subscriber(tmp_path, "diag", domain, 100_000, 120, DIAG + ("--no-loopback",), netns=net.ns, env=env)
                wait_until(lambda: len(ff.lines()) >= 500, 40, f"500 messages in the namespace: {ff.text()[-1500:]}")
                diag.wait_for(is_diag, 30, "diagnostics in the namespace")
                time.sleep(1.2)

                t_down = time.time()
                d_before = [m for m in diag.lines() if is_diag(m)][-1]
                net.link(up=False)
                time.sleep(cut_s)
                assert node.proc.poll() is None
                net.link(up=True)
                t_up = time.time()
                wait_until(lambda: sum(stamp_s(m) > t_up for m in ff.lines()) >= 500, 30, "500 messages after the link came back")
                d_after = diag_after(diag, t_up + 1.0)
            finally:
                stop_all(ff, diag, pub)
                code, log = node.stop() if node else (None, "")
                if node:
                    remove_prefix_files(node.prefix)
    finally:
        stop_all(bare)
    ticks, overruns, run_s, bare_over = check_final(node, log, bare)
    stamps = [stamp_s(m) for m in ff.lines() if is_ff(m)]
    before = sum(s < t_down for s in stamps)
    during = sum(t_down <= s <= t_up for s in stamps)
    after = [s for s in stamps if s > t_up]
    # Across the cut: the node's own figures, read after the link came back.
    window = check_window(d_before, d_after, bare, "across the network cut")
    # The publishing thread went on publishing at the loop's pace while the link was down.
    assert window["published"] > 0 and window["publish_errors"] == 0, window
    timing_bound(window["published"] >= 0.9 * window["ticks"], f"the ROS thread published {window['published']} of {window['ticks']} ticks: {window}")
    assert before >= 500 and len(after) >= 500, (before, len(after))
    # Nothing stamped inside the cut arrived, except what was in flight at its edges.
    assert during < 0.1 * cut_s * 1000, during
    resumed_ms = (min(after) - t_up) * 1e3
    timing_bound(resumed_ms < 10_000, f"/foot_forces resumed {resumed_ms:.0f} ms after the link came up")
    report(
        "e",
        netns=net.ns,
        veth=[net.outer, net.inner],
        received_before=before,
        received_stamped_during_cut=during,
        received_after=len(after),
        first_after_up_ms=round(resumed_ms, 1),
        window=window,
        ticks=ticks,
        overruns=overruns,
        bare_overruns=bare_over,
        run_s=run_s,
    )
