/* helicoid iceoryx2 payloads, C view. Must match crates/helicoid-ipc/src/payload.rs
 * byte for byte (checked by crates/helicoid-ipc/tests/c_layout.rs).
 * Little-endian, 8-byte aligned, no implicit padding. Units: m, N, N·m; one
 * body-fixed frame; moments about its origin. stamp_ns: CLOCK_MONOTONIC ns of the
 * publishing process. iceoryx2 type names: "helicoid::ContactState",
 * "helicoid::ContactStateV2", "helicoid::ForceSetpoints".
 * Payload version 2 (helicoid_contact_state_v2) is published on its own service
 * (default "helicoid/contact_state_v2"); version 1 stays accepted on its service. */
#ifndef HELICOID_IPC_H
#define HELICOID_IPC_H
#include <stdint.h>

#define HELICOID_MAX_CONTACTS 8
#define HELICOID_CONTACT_STATE_VERSION 1
#define HELICOID_CONTACT_STATE_V2_VERSION 2
#define HELICOID_FORCE_SETPOINTS_VERSION 1

typedef struct {
    double position[3];   /* m, body frame */
    double normal[3];     /* outward unit surface normal, body frame */
    uint8_t in_contact;   /* 1 stance, 0 swing */
    uint8_t has_mu;       /* 1: mu overrides the configured friction coefficient */
    uint8_t _pad[6];
    double mu;
} helicoid_contact_sample; /* 64 bytes */

typedef struct {
    uint32_t version;       /* HELICOID_CONTACT_STATE_VERSION */
    uint32_t contact_count; /* = number of configured legs */
    uint64_t sequence;      /* strictly increasing per publisher */
    uint64_t stamp_ns;      /* CLOCK_MONOTONIC */
    double wrench_force[3]; /* N: what the contact forces must exert on the body */
    double wrench_torque[3];/* N·m about the body-frame origin */
    helicoid_contact_sample contacts[HELICOID_MAX_CONTACTS];
} helicoid_contact_state; /* 584 bytes */

/* Payload version 2: a contact with an optional per-tick normal-force range and an
 * optional leg. Flags are 0 or 1; fields behind a 0 flag are ignored. */
typedef struct {
    double position[3];   /* m, body frame */
    double normal[3];     /* outward unit surface normal, body frame */
    uint8_t in_contact;   /* 1 stance, 0 swing */
    uint8_t has_mu;       /* 1: mu overrides the configured friction coefficient */
    uint8_t has_normal_range; /* 1: normal_min/normal_max replace the configured range this tick */
    uint8_t has_leg;      /* 1: jacobian/torque_max are the leg this tick; 0: no torque limit */
    uint8_t _pad[4];
    double mu;
    double normal_min;    /* N, finite, 0 <= normal_min <= normal_max <= 1e8 */
    double normal_max;    /* N */
    double jacobian[9];   /* m, body frame, foot velocity = J qdot; row-major: J[r][c] =
                             jacobian[3*r + c]; |entry| <= 100. Joint torques tau = -J^T F */
    double torque_max[3]; /* N·m per joint, in (0, 1e6] */
} helicoid_contact_sample_v2; /* 176 bytes */

typedef struct {
    uint32_t version;       /* HELICOID_CONTACT_STATE_V2_VERSION */
    uint32_t contact_count; /* = number of configured legs */
    uint64_t sequence;      /* strictly increasing per publisher */
    uint64_t stamp_ns;      /* CLOCK_MONOTONIC */
    double wrench_force[3]; /* N */
    double wrench_torque[3];/* N·m about the body-frame origin */
    helicoid_contact_sample_v2 contacts[HELICOID_MAX_CONTACTS];
} helicoid_contact_state_v2; /* 1480 bytes */

typedef struct {
    uint32_t version;        /* HELICOID_FORCE_SETPOINTS_VERSION */
    uint32_t status;         /* 0 fast_path 1 solved 2 degraded 3 timeout 4 input_timeout
                                5 no_input 6 rejected_input 7 solver_failed */
    uint32_t contact_count;
    uint32_t _pad0;
    uint64_t input_sequence; /* the sample answered */
    uint64_t input_stamp_ns;
    uint64_t stamp_ns;       /* when computed, CLOCK_MONOTONIC */
    double forces[HELICOID_MAX_CONTACTS][3]; /* N, ground reaction on the robot */
    double normal_force[HELICOID_MAX_CONTACTS];
    double utilization[HELICOID_MAX_CONTACTS]; /* |F_t| / (mu s F_n) */
    uint8_t in_contact[HELICOID_MAX_CONTACTS];
    double residual_force[3];  /* w - G F */
    double residual_torque[3];
    uint32_t iterations;
    uint32_t _pad1;
    double solve_time_us;
} helicoid_force_setpoints; /* 432 bytes */

#endif
