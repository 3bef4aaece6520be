# A 40 kg hexapod (a heavy payload) standing on flat ground on long lever arms: each
# hip 0.09-0.12 m inboard of its foot, 0.12 m above it. The left middle leg's motors
# hold only 5 N·m; its share of the weight (67 N) would need 8 N·m at the femur. The
# field is inside every cone, but not inside that leg's torque limits: the fast path
# and the exact path are refused, and Clarabel moves weight to the other legs (status
# solved, path clarabel, lm at torque utilisation 1).
#
# leg: the Jacobian J in the body frame, as rows (foot velocity x, y, z = J q̇, one
# column per joint: coxa, femur, tibia), m; the joint torques that hold a ground
# reaction F are tau = -J^T F, kept within +-torque_max (N·m).
wrench:
  force: [0.0, 0.0, 400.0]     # N, weight support
  torque: [0.0, 0.0, 0.0]      # N·m about the body origin
defaults:
  mu: 0.6
  friction_safety: 1.0
  normal_min: 2.0
  normal_max: 300.0
contacts:
  - name: lf
    position: [0.25, 0.15, -0.12]
    leg: {jacobian: [[-0.09, 0, 0], [0, -0.12, -0.2], [0, -0.09, -0.045]], torque_max: [30, 30, 30]}
  - name: lm
    position: [0, 0.2, -0.12]
    leg: {jacobian: [[-0.12, 0, 0], [0, -0.12, -0.2], [0, -0.12, -0.06]], torque_max: [5, 5, 5]}
  - name: lr
    position: [-0.25, 0.15, -0.12]
    leg: {jacobian: [[-0.09, 0, 0], [0, -0.12, -0.2], [0, -0.09, -0.045]], torque_max: [30, 30, 30]}
  - name: rf
    position: [0.25, -0.15, -0.12]
    leg: {jacobian: [[0.09, 0, 0], [0, 0.12, 0.2], [0, -0.09, -0.045]], torque_max: [30, 30, 30]}
  - name: rm
    position: [0, -0.2, -0.12]
    leg: {jacobian: [[0.12, 0, 0], [0, 0.12, 0.2], [0, -0.12, -0.06]], torque_max: [30, 30, 30]}
  - name: rr
    position: [-0.25, -0.15, -0.12]
    leg: {jacobian: [[0.09, 0, 0], [0, 0.12, 0.2], [0, -0.09, -0.045]], torque_max: [30, 30, 30]}
