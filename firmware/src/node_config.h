/* The per-node configuration that a generated <module>_nodes.h fills in.
 *
 * Positions on the wire and in this struct are in micro-units: 1e-6 rad for rotary nodes,
 * 1e-6 m for linear ones (int32: +-2147 rad or +-2147 m).  Velocities are micro-units per
 * second.  steps_per_unit converts SI units to motor steps (sensor counts for sensors).
 */
#ifndef MPERL_NODE_CONFIG_H
#define MPERL_NODE_CONFIG_H

#include <stdint.h>

#include "mperl_hardware.h" /* MPERL_MICRO_PER_UNIT, mperl_kind_t, mperl_unit_t: the table */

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

#endif
