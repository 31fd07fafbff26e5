/* libFuzzer harness on the frame parser and node_handle (build: make fuzz; clang).
 *
 * The input's first byte picks the node of the test robot and how often time advances; the
 * rest is fed to the node byte by byte (the parser, then node_handle on every good frame),
 * with the clock, the step interrupt and the housekeeping running in between, and also
 * decoded directly as frames handed to node_handle (so the commands are reached without
 * the fuzzer having to find CRCs).  Built with AddressSanitizer and UBSan: any finding
 * aborts.  The invariants checked: a reply always fits a frame, a stepper never leaves its
 * compiled limits by more than a step once homed, and positions stay inside int32.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "hal.h"
#include "hal_host.h"
#include "node.h"
#include "protocol.h"
#include "stepper.h"
#include "test_robot_nodes.h"

static const mperl_node_config_t nodes[MPERL_NODE_COUNT] = MPERL_NODE_TABLE;

static void tick(node_t *n)
{
    int t;
    hal_host.now_ms++;
    for (t = 0; t < STEPPER_TICK_HZ / STEPPER_CONTROL_HZ; t++) {
        node_timer_tick();
    }
    node_poll(n, hal_host.now_ms);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static node_t n;
    const mperl_node_config_t *cfg;
    size_t i;
    uint8_t every;
    if (size < 2) {
        return 0;
    }
    cfg = &nodes[data[0] % MPERL_NODE_COUNT];
    every = (uint8_t)(1u + (data[0] >> 4)); /* bytes between clock ticks */
    hal_host_reset();
    hal_host.sensor_raw = (int32_t)(data[1] * 1000);
    node_init(&n, cfg, (uint8_t)(data[0] & 1u), 0);
    hal_host.motor_pos = n.stepper.pos;
    hal_host.has_endstop = cfg->has_endstop;
    hal_host.endstop_at = n.lo_steps;
    node_attach(&n);
    for (i = 2; i < size; i++) {
        hal_host.tx_len = 0;
        node_rx_byte(&n, data[i], hal_host.now_ms);
        if (hal_host.tx_len > PROTO_MAX_FRAME) {
            abort(); /* one byte completes at most one frame, one reply */
        }
        if (i % every == 0) {
            int k;
            for (k = 0; k < (data[i] & 0x3f); k++) {
                tick(&n);
            }
            hal_host.sensor_raw += (int8_t)data[i] * 997;
        }
    }
    /* The same bytes as frames with a good CRC: DST SRC CMD LEN PAYLOAD... */
    i = 2;
    while (i + 4 <= size) {
        proto_frame_t req, rep;
        uint8_t out[PROTO_MAX_FRAME];
        uint8_t len = (uint8_t)(data[i + 3] % (PROTO_MAX_PAYLOAD + 1u));
        req.dst = (data[i] & 0x80u) ? cfg->address : data[i];
        req.src = (data[i + 1] & 0x80u) ? PROTO_ADDR_HOST : data[i + 1];
        req.cmd = data[i + 2] & 0x8fu;
        if (i + 4 + len > size) {
            len = (uint8_t)(size - i - 4);
        }
        req.len = len;
        if (len) {
            memcpy(req.payload, data + i + 4, len);
        }
        if (node_handle(&n, &req, &rep, hal_host.now_ms)) {
            if (rep.len > PROTO_MAX_PAYLOAD || proto_encode(&rep, out) != rep.len + PROTO_OVERHEAD) {
                abort();
            }
        }
        tick(&n);
        if (MPERL_IS_STEPPER(cfg->kind) && n.homed && !n.homing &&
            (n.stepper.pos < n.switch_steps - 1 || n.stepper.pos > n.switch_steps + n.range_steps + 1)) {
            abort(); /* a homed stepper outside its compiled range */
        }
        i += 4u + len;
    }
    return 0;
}
