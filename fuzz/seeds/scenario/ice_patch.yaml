# Standing on a 15° slope with the two middle feet on an ice patch (μ 0.12):
# the field gives every foot the same share of the downhill load, too much for
# the ice. Interaction forces move that load to the four feet on rock.
wrench:
  force: [0.0, 50.78, 189.52]
  torque: [0.0, 0.0, 0.0]
defaults: {mu: 0.7, normal_min: 2.0, normal_max: 150.0}
contacts:
  - {name: lf, position: [0.25, 0.15, -0.12]}
  - {name: lm, position: [0.0, 0.20, -0.12], mu: 0.12}
  - {name: lr, position: [-0.25, 0.15, -0.12]}
  - {name: rf, position: [0.25, -0.15, -0.12]}
  - {name: rm, position: [0.0, -0.20, -0.12], mu: 0.12}
  - {name: rr, position: [-0.25, -0.15, -0.12]}
