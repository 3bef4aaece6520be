# helicoid node configuration for a six-legged robot (the reference hexapod).
# `helicoid run --config config/hexapod.yaml`; `helicoid check-config FILE` validates
# a file offline. `--set key.path=value` (both commands, repeatable) overrides one value
# (e.g. `--set ipc.prefix=test_`, `--set legs.lm.mu=0.3`); it beats this file, also
# across hot reloads. Fields marked "live" take effect while running (hot reload, within
# 100 ms); the others need a restart and a changed value is refused with a log line.
# Every field is also a ROS 2 parameter of the node with its dotted name (legs.defaults.mu,
# allocator.time_budget_us; a leg's overrides are legs.<name>.mu ...): live ones can be set
# (same validation, last valid change wins), the others are read-only.

control:
  trigger: input             # input: answer each signalled sample at once (and tick at least
                             # 1.25 periods); timer: a fixed grid at rate_hz. Restart to change
  rate_hz: 1000.0            # loop rate, Hz [1, 10000] (input mode: the lowest rate)
  input_timeout_ms: 50.0     # live: no fresh sample for this long -> input_timeout
  hold_ms: 100.0             # live: then hold the last forces this long ...
  ramp_ms: 400.0             # live: ... and ramp them to zero over this long
  future_tolerance_ms: 5.0   # live: samples stamped further ahead are rejected
  stats_period_ms: 200.0     # loop statistics handed to /diagnostics this often

legs:
  defaults:                  # live
    mu: 0.6                  # friction coefficient [0.001, 10]
    friction_safety: 0.9     # usable cone mu * s, s in [0.01, 1]
    normal_min: 2.0          # N, lowest normal force in stance
    normal_max: 150.0        # N, highest normal force in stance
  list:                      # payload order: contact i of the input is leg i
    - {name: lf}
    - {name: lm}
    - {name: lr}
    - {name: rf}
    - {name: rm}
    - {name: rr}

allocator:                   # live
  friction_cones: true       # false: equilibrating forces only (comparison baseline, not for hardware)
  time_budget_us: 500.0      # per allocation, both stages
  iteration_budget: 0        # 1..500: budget in interior-point iterations instead (repeatable, for simulation); 0: time
  regularization: 1.0e-4     # degraded stage: eps/2 |F - F_eq|^2
  objective: min_interaction # min_interaction: smallest interaction forces (the field when feasible);
                             # max_margin: largest smallest friction margin m (every foot keeps
                             # m mu s N_i of tangential reserve, N_i its reference load), regularised
                             # by the interaction norm; every tick a Clarabel solve (60-90 us p50
                             # here, no fast or exact path)
  margin_weight: 1.0         # max_margin: weight of m against |F - F_eq|^2 / 2 S^2, [1e-3, 1e3];
                             # >= 1: the largest margin; smaller blends towards min_interaction
  priorities:                # degraded stage weights on squared wrench errors
    force_z: 1000.0
    torque_xy: 100.0
    force_xy: 10.0
    torque_z: 1.0
  exact:                     # fast exact path before Clarabel, answers only with a KKT certificate
    enabled: true
    max_steps: 12            # Newton steps; beyond them Clarabel answers
  solver:
    max_iter: 50
    tol_feas: 1.0e-7
    tol_gap_abs: 1.0e-7
    tol_gap_rel: 1.0e-7
    iterative_refinement: false

ipc:
  contact_state_service: helicoid/contact_state   # input, payload version 1 (ContactState, 584 bytes)
  # input, payload version 2 (ContactStateV2, 1480 bytes: per-tick normal ranges, leg Jacobians and
  # joint-torque limits); the node reads both inputs (the newer sample by stamp_ns when both
  # bring one in a tick). A service name distinct from the other two; restart to change.
  contact_state_v2_service: helicoid/contact_state_v2
  foot_forces_service: helicoid/foot_forces       # output mirror (ForceSetpoints)

ros:                         # restart; every field is also a ROS 2 parameter (live ones writable)
  node_name: helicoid         # --ros-args -r __node:=NAME beats it
  namespace: /                # --ros-args -r __ns:=/NS beats it
  frame_id: base_link
  foot_forces_topic: foot_forces   # relative: moves with the namespace (/hex1/foot_forces)
  # markers_topic: ~/markers       # private: /<namespace>/<node_name>/markers
  # diagnostics_topic: /diagnostics
  # remappings: ["foot_forces:=/hex1/forces"]   # rcl remap rules; -r rules come first
  foot_forces_qos: {reliability: reliable, depth: 1}   # matches default-QoS and sensor-data subscribers
  parameters: read_write     # ROS 2 parameter services: read_write, read_only (sets refused) or off
  use_sim_time: false        # true: follow /clock (the parameter use_sim_time): stamps, input timeout,
                             # hold, ramp and deadline ticks in simulated time (docs/ros.md)
  start_type_description_service: true  # serve ~/get_type_description (REP 2011); the parameter of this name
  lifecycle: false           # true: a managed node (starts unconfigured; ~/change_state configure, activate, ...)

realtime:
  lock_memory: false         # mlockall; warns when refused
  priority: 0                # SCHED_FIFO 1..99; 0 = leave the scheduler alone
  timer_slack_ns: 1          # timer slack of the loop thread
  spin_us: 0.0               # busy-wait before each deadline (CPU for jitter)
