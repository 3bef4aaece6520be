# Force setpoint of one foot (contact), as computed by the helicoid force allocator.
#
# All points and vectors are expressed in the body-fixed frame named by
# FootForces.header.frame_id. Forces are the ground reaction on the robot: the force
# the ground exerts on the robot at this contact (a foot in stance pushes down, so the
# force on the robot points up, out of the ground).
#
# force = equilibrating + interaction. The equilibrating part is the minimum-norm
# force field that produces the commanded wrench (a screw field, see the screw_* fields
# of FootForces); the interaction part lies in the null space of the grasp matrix
# (internal forces that the feet exert against each other and that produce no net wrench).

# Contact (foot) name, as configured, e.g. "left_front".
string name

# Contact point, in metres (m), body frame.
geometry_msgs/Point position

# Commanded ground reaction force on the robot at this contact, in newtons (N), body frame.
geometry_msgs/Vector3 force

# Equilibrating part of force (minimum-norm field producing the wrench), in newtons (N), body frame.
geometry_msgs/Vector3 equilibrating

# Interaction (internal, null-space) part of force: force - equilibrating, in newtons (N), body frame.
geometry_msgs/Vector3 interaction

# True when the foot is in stance and may carry force; false for a swing foot (force is zero).
bool in_contact

# Component of force along the contact normal (pointing from the ground into the robot),
# in newtons (N). Positive when the foot pushes on the ground.
float64 normal_force

# Friction cone utilization ||F_t|| / (mu * s * F_n), dimensionless: F_t the tangential part
# of force, F_n = normal_force, mu the contact's friction coefficient and s the friction
# safety factor in (0, 1] (mu * s is the usable friction coefficient the allocator keeps to).
# 0 = purely normal force, 1 = on the boundary of the usable cone, > 1 outside it.
# 0 for a swing foot.
float64 friction_utilization

# True when the contact has a leg model this tick (its Jacobian J and joint-torque limits,
# from the input): joint_torques, torque_utilization and torque_limited are then computed
# and the allocation keeps the limits. False: no leg, those three are zero / false.
bool has_leg

# Joint torques that hold force, tau = -J^T force, in newton metres (N m), one per joint in
# the order of the columns of the leg's Jacobian J (body frame, foot velocity = J qdot).
# Zero without a leg and for a swing foot.
float64[3] joint_torques

# Torque utilization max_k |tau_k| / tau_max_k, dimensionless: 0 = no torque, 1 = some joint
# at its limit, > 1 beyond it. 0 without a leg and for a swing foot.
float64 torque_utilization

# True when a torque limit of this contact's leg is active: torque_utilization >= 1 - 1e-6
# (helicoid_qp::TORQUE_ACTIVE_TOL). False without a leg and for a swing foot.
bool torque_limited
