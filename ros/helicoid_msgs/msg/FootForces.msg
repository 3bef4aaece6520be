# Per-foot force setpoints published by helicoid on /foot_forces, one message per control tick
# (under load the publisher thread sends the newest tick's result and skips older ones).
#
# All positions, vectors and wrenches are expressed in the body-fixed frame named by
# header.frame_id; moments are taken about the origin of that frame. Forces are ground
# reactions on the robot (see ContactForce).

# Outcome of the allocation for this tick (values of the status field).
# Closed-form equilibrating forces were inside every friction cone: no optimisation was run.
uint8 STATUS_FAST_PATH=0
# The cone-constrained optimisation was solved to tolerance.
uint8 STATUS_SOLVED=1
# The demand was infeasible (certified) or the stance set degenerate: every cone and limit
# holds, the wrench is met as well as the priorities allow; see residual.
uint8 STATUS_DEGRADED=2
# The solver hit its per-tick deadline; the published forces are the fallback answer.
uint8 STATUS_TIMEOUT=3
# No fresh input within the input timeout: forces held, then ramped to zero.
uint8 STATUS_INPUT_TIMEOUT=4
# No input has been received yet: every force is zero.
uint8 STATUS_NO_INPUT=5
# The newest input failed validation and was ignored; the last good answer is repeated.
uint8 STATUS_REJECTED_INPUT=6
# The solver stopped without an answer (iteration cap or numerical trouble); fallback forces.
uint8 STATUS_SOLVER_FAILED=7

# Which fallback answer the forces are (values of the fallback field): the solve ran out of
# its budget or failed (STATUS_TIMEOUT, STATUS_SOLVER_FAILED) and a fallback answered.
# The forces were not produced by a fallback.
uint8 FALLBACK_NONE=0
# The solver's last iterate: it met every cone and limit (and the wrench, in the primary
# stage) to 1e-6 relative.
uint8 FALLBACK_LAST_ITERATE=1
# Warm: the previous answer's interaction forces on the current stance plus the current
# equilibrating forces, clipped into the cones and limits.
uint8 FALLBACK_WARM=2
# Cold: the equilibrating forces clipped into the cones and limits.
uint8 FALLBACK_COLD=3

# stamp: time the forces were computed (ROS time); frame_id: the body frame of every vector below.
std_msgs/Header header

# Sequence number of the input (commanded wrench and contact state) these forces answer.
uint64 input_sequence

# Stamp of that input, copied from it: the input publisher's CLOCK_MONOTONIC as seconds and
# nanoseconds (not ROS time; compare only with other stamps of the same machine's clock).
builtin_interfaces/Time input_stamp

# Outcome of the allocation: one of the STATUS_* constants above.
uint8 status

# Which fallback produced the forces: one of the FALLBACK_* constants above. FALLBACK_NONE
# unless status is STATUS_TIMEOUT or STATUS_SOLVER_FAILED, or the answer repeated or held
# (STATUS_REJECTED_INPUT, STATUS_INPUT_TIMEOUT) was a fallback's.
uint8 fallback

# One entry per configured contact (stance and swing feet), in configuration order.
ContactForce[] contacts

# The part of the demanded wrench the forces do NOT produce: w - G F (demand minus what the
# forces exert). force in newtons (N), torque in newton metres (N m) about the body-frame
# origin, body frame. Zero when the wrench is met exactly.
geometry_msgs/Wrench residual

# Solver iterations used for this tick (0 on the fast path).
uint32 iterations

# Wall-clock time spent allocating forces for this tick, in microseconds (us).
float64 solve_time_us

# Screw axis of the equilibrating force field F_i = Q/n + omega x (r_i - r_mean).
# Unit direction u = omega/|omega| of the screw axis, dimensionless, body frame.
# When screw_translation is true: the direction of Q, the uniform field (unit vector, or zero
# when Q = 0).
geometry_msgs/Vector3 screw_axis_direction

# A point of the screw axis, in metres (m), body frame (the one nearest the contacts'
# centroid: r_mean + u x Q/(n |omega|)). 0 when screw_translation is true.
geometry_msgs/Point screw_axis_point

# Pitch of the screw h = u . Q / (n |omega|), in metres (m). 0 when screw_translation is
# true (the pitch is infinite).
float64 screw_pitch

# Magnitude |omega| of the field's rotational part, in newtons per metre (N/m)
# (the field changes by |omega| N per metre away from the axis). 0 for a pure translation.
float64 screw_magnitude

# True when the equilibrating field is a pure translation (|omega| = 0, all feet carry Q/n,
# including the zero field) and the axis is undefined; screw_axis_point, screw_pitch and
# screw_magnitude are then 0.
bool screw_translation
