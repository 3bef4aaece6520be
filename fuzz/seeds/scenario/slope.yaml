# Standing across a 25° slope (the body frame is aligned with the ground, so the
# weight appears tilted: 196.2 N · (0, sin 25°, cos 25°)) on μ 0.55, with the
# body's weight acting 9 cm downhill of the foot centroid. The field's forces
# leave the cones of the uphill feet; interaction forces bring them back.
wrench:
  force: [0.0, 82.92, 177.82]
  torque: [16.0, 0.0, 0.0]
defaults: {mu: 0.52, friction_safety: 0.95, normal_min: 2.0, normal_max: 150.0}
contacts:
  - {name: lf, position: [0.25, 0.15, -0.12]}
  - {name: lm, position: [0.0, 0.20, -0.12]}
  - {name: lr, position: [-0.25, 0.15, -0.12]}
  - {name: rf, position: [0.25, -0.15, -0.12]}
  - {name: rm, position: [0.0, -0.20, -0.12]}
  - {name: rr, position: [-0.25, -0.15, -0.12]}
