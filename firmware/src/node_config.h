/* The per-node configuration that a generated <module>_nodes.h fills in.
 *
 * Positions on the wire and in this struct are in micro-units: 1e-6 rad for rotary nodes,
 * 1e-6 m for linear ones (int32: +-2147 rad or +-2147 m).  Velocities are micro-units per
 * second.  steps_per_unit converts SI units to motor steps (sensor counts for sensors).
 */
#ifndef MPERL_NODE_CONFIG_H
#define MPERL_NODE_CONFIG_H

#include <stdint.h>

#define MPERL_MICRO_PER_UNIT 1000000.0f

typedef enum {
    MPERL_KIND_ROTARY_STEPPER = 1,
    MPERL_KIND_LINEAR_STEPPER = 2,
    MPERL_KIND_SPOOL = 3,
    MPERL_KIND_ROTARY_ENCODER = 4,
    MPERL_KIND_LINEAR_ENCODER = 5,
    MPERL_KIND_LOAD_CELL = 6
} mperl_kind_t;

typedef enum { MPERL_UNIT_RAD = 0, MPERL_UNIT_M = 1 } mperl_unit_t;

typedef struct {
    uint8_t address;       /* bus address, 1..126 */
    uint8_t kind;          /* mperl_kind_t */
    uint8_t unit;          /* mperl_unit_t */
    uint8_t has_endstop;   /* steppers: a lower-limit switch to home against */
    int32_t lo;            /* lower limit, micro-units */
    int32_t hi;            /* upper limit, micro-units */
    int32_t home;          /* home (start-up) value, micro-units */
    float steps_per_unit;  /* motor steps (sensor counts) per rad or per m */
    int32_t max_speed;     /* steps/s */
    int32_t max_accel;     /* steps/s^2 */
} mperl_node_config_t;

#define MPERL_IS_STEPPER(kind) ((kind) >= MPERL_KIND_ROTARY_STEPPER && (kind) <= MPERL_KIND_SPOOL)

#endif
