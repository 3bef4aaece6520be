# A 20 kg hexapod standing on flat ground: the equilibrating field is inside
# every cone, so the solver is skipped (status fast_path).
wrench:
  force: [0.0, 0.0, 196.2]     # N, weight support
  torque: [0.0, 0.0, 0.0]      # N·m about the body origin
defaults:
  mu: 0.6
  friction_safety: 1.0
  normal_min: 5.0
  normal_max: 150.0
contacts:
  - {name: lf, position: [0.25, 0.15, -0.12]}
  - {name: lm, position: [0.0, 0.20, -0.12]}
  - {name: lr, position: [-0.25, 0.15, -0.12]}
  - {name: rf, position: [0.25, -0.15, -0.12]}
  - {name: rm, position: [0.0, -0.20, -0.12]}
  - {name: rr, position: [-0.25, -0.15, -0.12]}
