# A lateral push of 150 N on flat ground with μ 0.5: more than the 98 N of friction
# that 196.2 N of weight can give. Infeasible: the allocator keeps every cone and
# limit, meets the vertical force first and reports the residual (status degraded).
wrench:
  force: [0.0, 150.0, 196.2]
  torque: [0.0, 0.0, 0.0]
defaults: {mu: 0.5, normal_min: 5.0, normal_max: 150.0}
contacts:
  - {name: lf, position: [0.25, 0.15, -0.12]}
  - {name: lm, position: [0.0, 0.20, -0.12]}
  - {name: lr, position: [-0.25, 0.15, -0.12]}
  - {name: rf, position: [0.25, -0.15, -0.12]}
  - {name: rm, position: [0.0, -0.20, -0.12]}
  - {name: rr, position: [-0.25, -0.15, -0.12]}
