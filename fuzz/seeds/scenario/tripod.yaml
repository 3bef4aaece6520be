# Tripod gait, mid-stance: lf, rm, lr carry the body while the other three swing.
# The body decelerates forward (8 N) and resists a small yaw moment.
wrench:
  force: [-8.0, 0.0, 196.2]
  torque: [0.0, 0.0, 1.5]
defaults: {mu: 0.6, normal_min: 5.0, normal_max: 150.0}
contacts:
  - {name: lf, position: [0.25, 0.15, -0.12]}
  - {name: lm, position: [0.0, 0.20, -0.12], in_contact: false}
  - {name: lr, position: [-0.25, 0.15, -0.12]}
  - {name: rf, position: [0.25, -0.15, -0.12], in_contact: false}
  - {name: rm, position: [0.0, -0.20, -0.12]}
  - {name: rr, position: [-0.25, -0.15, -0.12], in_contact: false}
