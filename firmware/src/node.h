/* The node: protocol commands, limits, homing, sensors and the communication watchdog.
 * All of it is plain C over hal.h, so the host build unit-tests exactly what the AVR runs.
 */
#ifndef MPERL_NODE_H
#define MPERL_NODE_H

#include <stdint.h>

#include "node_config.h"
#include "protocol.h"
#include "stepper.h"

#ifndef NODE_COMM_TIMEOUT_MS
#define NODE_COMM_TIMEOUT_MS 2000u /* a moving node stops when the host is silent this long */
#endif
#define NODE_SENSOR_TIMEOUT_MS 500u /* no fresh sensor reading this long: SENSOR_FAULT */
#define NODE_HOMING_SPEED_DIV 4     /* homing runs at max_speed / this */

typedef struct {
    const mperl_node_config_t *cfg;
    proto_parser_t parser;
    stepper_t stepper;        /* owned by the step interrupt; see node.c */
    int32_t lo, hi;           /* active limits, micro-units (SET_LIMITS may narrow them) */
    int32_t lo_steps, hi_steps, home_steps;
    int32_t switch_steps;     /* where the endstop closes: the compiled lower limit, whatever
                               * SET_LIMITS has narrowed since */
    int32_t range_steps;      /* the compiled range, for the homing run's length */
    uint16_t boot;            /* hal_boot_count() at init, reported by READ_STATE */
    float steps_per_micro;    /* steps (counts) per micro-unit */
    float micro_per_step;
    uint16_t latched;         /* STOPPED, COMM_LOST, FAULT, WATCHDOG_RESET */
    uint8_t homed;
    uint8_t homing;           /* 0 idle, 1 seeking the endstop, 2 returning home */
    uint8_t endstop;
    uint8_t rx_errors;        /* frames dropped (bad CRC, length, truncated), saturating */
    uint32_t last_rx_ms;
    uint32_t last_poll_ms;
    int32_t sensor_raw, sensor_zero, sensor_velocity;
    int32_t velocity_ref;     /* sensor value at velocity_ms */
    uint32_t velocity_ms, sensor_ms;
    uint8_t sensor_seen, sensor_zeroed;
} node_t;

void node_init(node_t *n, const mperl_node_config_t *cfg, uint8_t watchdog_reset, uint32_t now);
/* One received byte; sends a reply through hal_uart_write when a frame calls for one. */
void node_rx_byte(node_t *n, uint8_t byte, uint32_t now);
/* Handle one decoded frame; returns 1 and fills *reply when the node must answer. */
uint8_t node_handle(node_t *n, const proto_frame_t *req, proto_frame_t *reply, uint32_t now);
/* Housekeeping, once a millisecond: homing, endstop, sensor, watchdogs. */
void node_poll(node_t *n, uint32_t now);
/* The main-loop body: drain the UART, poll, kick the watchdog. */
void node_service(node_t *n);
/* Make n the node the timer interrupt drives (node_timer_tick). */
void node_attach(node_t *n);

int32_t node_position(node_t *n);   /* micro-units */
int32_t node_velocity(node_t *n);   /* micro-units per second */
uint16_t node_flags(node_t *n);

#endif
