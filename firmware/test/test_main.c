/* Host unit tests of the node firmware: the shared protocol vectors, every single-bit
 * corruption of every vector frame, the node's conversation and limits, the stepper's motion
 * profile, homing, the watchdogs and the sensors.   usage: test_firmware VECTORS.json
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hal.h"
#include "hal_host.h"
#include "json.h"
#include "node.h"
#include "protocol.h"
#include "stepper.h"
#include "test_robot_nodes.h"

static const mperl_node_config_t nodes[MPERL_NODE_COUNT] = MPERL_NODE_TABLE;
static int failures, checks;
static char text[256 * 1024];

#define CHECK(cond, ...)                                                                     \
    do {                                                                                     \
        checks++;                                                                            \
        if (!(cond)) {                                                                       \
            failures++;                                                                      \
            printf("FAIL %s:%d: ", __FILE__, __LINE__);                                      \
            printf(__VA_ARGS__);                                                             \
            printf("\n");                                                                    \
        }                                                                                    \
    } while (0)

static int unhex(const char *hex, uint8_t *out, int size)
{
    int n = 0;
    while (hex[0] && hex[1] && n < size) {
        unsigned v;
        if (sscanf(hex, "%2x", &v) != 1) {
            return -1;
        }
        out[n++] = (uint8_t)v;
        hex += 2;
    }
    return n;
}

static int hex_field(int obj, const char *key, uint8_t *out, int size)
{
    char buf[600];
    if (json_copy(json_get(obj, key), buf, sizeof buf) < 0) {
        return -1;
    }
    return unhex(buf, out, size);
}

static double num_field(int obj, const char *key)
{
    int n = json_get(obj, key);
    return n >= 0 ? json_nodes[n].num : -1e300;
}

/* Feed bytes to a fresh parser at one instant; how many good frames came out. */
static int frames_in(const uint8_t *data, int len, proto_frame_t *last)
{
    proto_parser_t p;
    int i, frames = 0;
    proto_parser_reset(&p);
    p.last_ms = 0;
    for (i = 0; i < len; i++) {
        if (proto_feed(&p, data[i], 0) == PROTO_FRAME) {
            frames++;
            if (last) {
                *last = p.frame;
            }
        }
    }
    return frames;
}

static void test_crc(int root)
{
    const uint8_t check[] = "123456789";
    int crc = json_get(root, "crc");
    uint8_t want[2];
    CHECK(hex_field(crc, "crc", want, 2) == 2, "crc vector");
    CHECK(proto_crc16(check, 9) == (uint16_t)((want[0] << 8) | want[1]),
          "CRC-16/CCITT-FALSE check value: got %04x", proto_crc16(check, 9));
}

static void test_frames(int root)
{
    int v, count = 0, corruptions = 0;
    for (v = json_nodes[json_get(root, "frames")].first; v >= 0; v = json_nodes[v].next) {
        uint8_t raw[PROTO_MAX_FRAME + 8], payload[PROTO_MAX_PAYLOAD], out[PROTO_MAX_FRAME];
        proto_frame_t f, enc;
        char name[128];
        int len = hex_field(v, "frame", raw, sizeof raw);
        int plen = hex_field(v, "payload", payload, sizeof payload);
        int byte, bit;
        json_copy(json_get(v, "name"), name, sizeof name);
        count++;
        CHECK(frames_in(raw, len, &f) == 1, "%s: decodes to one frame", name);
        CHECK(f.dst == (uint8_t)num_field(v, "dst") && f.src == (uint8_t)num_field(v, "src") &&
                  f.cmd == (uint8_t)num_field(v, "cmd"),
              "%s: header fields", name);
        CHECK(f.len == plen && memcmp(f.payload, payload, (size_t)plen) == 0, "%s: payload",
              name);
        enc.dst = f.dst;
        enc.src = f.src;
        enc.cmd = f.cmd;
        enc.len = (uint8_t)plen;
        memcpy(enc.payload, payload, (size_t)plen);
        CHECK(proto_encode(&enc, out) == len && memcmp(out, raw, (size_t)len) == 0,
              "%s: encodes to the vector's bytes", name);
        /* Every single-bit corruption must be rejected, and the parser must recover. */
        for (byte = 0; byte < len; byte++) {
            for (bit = 0; bit < 8; bit++) {
                proto_parser_t p;
                int i, bad = 0, good = 0;
                uint8_t c[PROTO_MAX_FRAME + 8];
                memcpy(c, raw, (size_t)len);
                c[byte] ^= (uint8_t)(1u << bit);
                proto_parser_reset(&p);
                p.last_ms = 0;
                for (i = 0; i < len; i++) {
                    bad += proto_feed(&p, c[i], 0) == PROTO_FRAME;
                }
                for (i = 0; i < len; i++) { /* the next frame, after a pause */
                    good += proto_feed(&p, raw[i], 100) == PROTO_FRAME;
                }
                corruptions++;
                CHECK(bad == 0, "%s: bit %d of byte %d flipped was accepted", name, bit, byte);
                CHECK(good == 1, "%s: no recovery after bit %d of byte %d", name, bit, byte);
            }
        }
    }
    printf("  %d vector frames, %d single-bit corruptions rejected\n", count, corruptions);
}

static void test_invalid(int root)
{
    int v;
    for (v = json_nodes[json_get(root, "invalid")].first; v >= 0; v = json_nodes[v].next) {
        uint8_t raw[128];
        char name[64];
        int len = hex_field(v, "frame", raw, sizeof raw);
        json_copy(json_get(v, "name"), name, sizeof name);
        CHECK(frames_in(raw, len, 0) == 0, "invalid frame '%s' accepted", name);
    }
}

static void run_ms(node_t *n, uint32_t ms)
{
    uint32_t i;
    int t;
    for (i = 0; i < ms; i++) {
        hal_host.now_ms++;
        for (t = 0; t < STEPPER_TICK_HZ / STEPPER_CONTROL_HZ; t++) {
            node_timer_tick();
        }
        node_poll(n, hal_host.now_ms);
    }
}

static uint8_t command(node_t *n, uint8_t cmd);

/* Like run_ms, with the host polling READ_STATE every 100 ms (keeps the link watchdog fed). */
static void run_polled(node_t *n, uint32_t ms)
{
    uint32_t i;
    for (i = 0; i < ms; i += 100) {
        run_ms(n, 100);
        command(n, CMD_READ_STATE);
    }
}

static void start_node(node_t *n, int address)
{
    hal_host_reset();
    node_init(n, &nodes[address - 1], 0, 0);
    hal_host.motor_pos = n->stepper.pos;
    hal_host.has_endstop = nodes[address - 1].has_endstop;
    hal_host.endstop_at = n->lo_steps;
    node_attach(n);
}

/* Send a request; the reply frame (status in payload[0]); 0 when the node stayed silent. */
static int ask(node_t *n, uint8_t cmd, const uint8_t *payload, uint8_t len, proto_frame_t *rep)
{
    proto_frame_t req;
    uint8_t raw[PROTO_MAX_FRAME];
    int i, rl;
    req.dst = n->cfg->address;
    req.src = PROTO_ADDR_HOST;
    req.cmd = cmd;
    req.len = len;
    if (len) {
        memcpy(req.payload, payload, len); /* memcpy(x, NULL, 0) is undefined */
    }
    rl = proto_encode(&req, raw);
    hal_host.tx_len = 0;
    for (i = 0; i < rl; i++) {
        node_rx_byte(n, raw[i], hal_host.now_ms);
    }
    return hal_host.tx_len > 0 && frames_in(hal_host.tx, hal_host.tx_len, rep) == 1;
}

static uint8_t set_target(node_t *n, int32_t micro)
{
    uint8_t p[4];
    proto_frame_t rep;
    proto_put_i32(p, micro);
    return ask(n, CMD_SET_TARGET, p, 4, &rep) ? rep.payload[0] : 0xFF;
}

static uint8_t command(node_t *n, uint8_t cmd)
{
    proto_frame_t rep;
    return ask(n, cmd, 0, 0, &rep) ? rep.payload[0] : 0xFF;
}

static void test_exchanges(int root)
{
    static node_t n;
    int node = json_get(root, "node"), e, count = 0;
    int address = (int)num_field(node, "address");
    const mperl_node_config_t *cfg = &nodes[address - 1];
    CHECK(cfg->lo == (int32_t)(num_field(node, "lo") * 1e6 + 0.5) &&
              cfg->hi == (int32_t)(num_field(node, "hi") * 1e6 + 0.5) &&
              cfg->home == (int32_t)(num_field(node, "home") * 1e6 + 0.5) &&
              cfg->steps_per_unit == (float)num_field(node, "steps_per_unit") &&
              cfg->has_endstop == (uint8_t)num_field(node, "endstop"),
          "the vectors' node is node %d of test_robot_nodes.h", address);
    start_node(&n, address);
    for (e = json_nodes[json_get(root, "exchanges")].first; e >= 0; e = json_nodes[e].next) {
        uint8_t req[PROTO_MAX_FRAME], want[PROTO_MAX_FRAME];
        char name[128];
        int rl = hex_field(e, "request", req, sizeof req);
        int wl = hex_field(e, "reply", want, sizeof want);
        int i;
        json_copy(json_get(e, "name"), name, sizeof name);
        hal_host.now_ms += 10;
        hal_host.tx_len = 0;
        for (i = 0; i < rl; i++) {
            node_rx_byte(&n, req[i], hal_host.now_ms);
        }
        CHECK(hal_host.tx_len == wl && memcmp(hal_host.tx, want, (size_t)wl) == 0,
              "exchange '%s': reply differs (%d bytes, want %d)", name, hal_host.tx_len, wl);
        count++;
    }
    printf("  %d exchanges with node %d\n", count, address);
}

static void home_node(node_t *n)
{
    int i;
    CHECK(command(n, CMD_HOME) == ST_OK, "HOME accepted");
    for (i = 0; i < 100 && (n->homing || stepper_moving(&n->stepper)); i++) {
        run_polled(n, 100);
    }
    CHECK(n->homed && !n->homing, "homed within 10 s");
}

static void test_limits(void)
{
    static node_t n;
    const mperl_node_config_t *cfg = &nodes[0];
    proto_frame_t rep;
    int32_t bad[] = {cfg->lo - 1, cfg->hi + 1, INT32_MIN, INT32_MAX, cfg->hi + 1000000};
    unsigned i;
    start_node(&n, 1);
    CHECK(set_target(&n, 0) == ST_NOT_HOMED, "a stepper with an endstop must be homed first");
    home_node(&n);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        CHECK(set_target(&n, bad[i]) == ST_OUT_OF_LIMITS, "target %ld refused", (long)bad[i]);
        CHECK(n.stepper.target == n.home_steps, "a refused target leaves the motor alone");
    }
    CHECK(set_target(&n, cfg->hi) == ST_OK, "target at hi accepted");
    run_polled(&n, 3000);
    CHECK(n.stepper.pos <= n.hi_steps && node_position(&n) <= cfg->hi,
          "never past hi: %ld", (long)node_position(&n));
    CHECK(set_target(&n, cfg->lo) == ST_OK, "target at lo accepted");
    {
        int32_t lowest = n.stepper.pos;
        int t;
        for (t = 0; t < 3000; t++) {
            run_ms(&n, 1);
            if (t % 100 == 0) {
                command(&n, CMD_READ_STATE);
            }
            lowest = n.stepper.pos < lowest ? n.stepper.pos : lowest;
        }
        CHECK(lowest >= n.lo_steps, "never past lo");
        CHECK(n.stepper.pos == n.lo_steps && !stepper_moving(&n.stepper), "reached lo");
    }
    CHECK(ask(&n, CMD_READ_STATE, 0, 0, &rep) && rep.payload[0] == ST_OK &&
              proto_get_i32(rep.payload + 1) >= cfg->lo,
          "READ_STATE at lo");
    {
        /* Narrowed limits: refused outside them, and never wider than compiled. */
        uint8_t p[8];
        proto_put_i32(p, cfg->lo / 2);
        proto_put_i32(p + 4, cfg->hi / 2);
        CHECK(ask(&n, CMD_SET_LIMITS, p, 8, &rep) && rep.payload[0] == ST_OK, "narrow limits");
        CHECK(set_target(&n, cfg->hi / 2 + 1) == ST_OUT_OF_LIMITS, "outside narrowed limits");
        CHECK(set_target(&n, cfg->hi / 2) == ST_OK, "inside narrowed limits");
    }
}

/* Drive a bare stepper from rest to target; check the trapezoidal profile. */
static void profile(int32_t vmax, int32_t accel, int32_t from, int32_t to)
{
    stepper_t s;
    int32_t v_prev = 0, peak = 0, steps_seen = 0;
    long t, ms = 0;
    int ok_accel = 1, ok_speed = 1, overshoot = 0;
    double ideal;
    double d = (double)(to > from ? to - from : from - to);
    stepper_init(&s, from, vmax, accel);
    stepper_set_target(&s, to);
    for (t = 0; t < 60L * STEPPER_TICK_HZ && stepper_moving(&s); t++) {
        int8_t step = stepper_tick(&s);
        steps_seen += step;
        if ((to > from && s.pos > to) || (to < from && s.pos < to)) {
            overshoot = 1;
        }
        if (t % (STEPPER_TICK_HZ / STEPPER_CONTROL_HZ) == 0) {
            int32_t v = s.v_q8, dv = v - v_prev;
            int32_t av = v < 0 ? -v : v, ap = v_prev < 0 ? -v_prev : v_prev;
            if (dv < 0) {
                dv = -dv;
            }
            /* Starting from or stopping to rest is a jump of at most the start speed. */
            if (dv > s.dv_q8 + 1 && !((av == 0 && ap <= s.vfloor_q8 + s.dv_q8) ||
                                       (ap == 0 && av <= s.vfloor_q8 + s.dv_q8))) {
                ok_accel = 0;
            }
            if (av > s.vmax_q8) {
                ok_speed = 0;
            }
            peak = av > peak ? av : peak;
            v_prev = v;
            ms++;
        }
    }
    CHECK(s.pos == to && steps_seen == to - from, "profile %ld->%ld ends on target (%ld)",
          (long)from, (long)to, (long)s.pos);
    CHECK(!overshoot, "profile %ld->%ld overshoots", (long)from, (long)to);
    CHECK(ok_accel, "profile vmax %ld a %ld: acceleration limit broken", (long)vmax, (long)accel);
    CHECK(ok_speed, "profile vmax %ld: speed limit broken (peak %ld)", (long)vmax, (long)peak);
    /* Time of the ideal trapezoid (or triangle): the discrete one is at most 15 % + 50 ms
     * slower (it can be faster: it starts and stops at the start/stop speed). */
    if (d >= (double)vmax * vmax / accel) {
        ideal = d / vmax + (double)vmax / accel;
    } else {
        double x = d / accel;
        ideal = 2.0 * (x > 0 ? sqrt(x) : 0);
    }
    CHECK(ms / 1000.0 <= ideal * 1.15 + 0.05 && ms / 1000.0 >= ideal * 0.5 - 0.05,
          "profile %ld steps, vmax %ld, a %ld: %.3f s, ideal %.3f s", (long)d, (long)vmax,
          (long)accel, ms / 1000.0, ideal);
}

static void test_profiles(void)
{
    stepper_t s;
    int t;
    profile(4000, 20000, 0, 8000);   /* cruises */
    profile(4000, 20000, 0, -300);   /* triangle: never reaches vmax */
    profile(500, 1000, 100, 2100);   /* 28BYJ-48-like */
    profile(5000, 200000, 0, 50000); /* the fastest the header allows */
    profile(50, 100, 0, 7);          /* a few slow steps */
    profile(1000, 3000, 0, 1);       /* one step */
    /* Reversal: a new target behind a fast motor brakes, then comes back. */
    stepper_init(&s, 0, 4000, 20000);
    stepper_set_target(&s, 10000);
    for (t = 0; t < 5000; t++) {
        stepper_tick(&s);
    }
    stepper_set_target(&s, 0);
    for (t = 0; t < 100000 && stepper_moving(&s); t++) {
        stepper_tick(&s);
    }
    CHECK(s.pos == 0 && s.v_q8 == 0, "reversal ends at the new target (%ld)", (long)s.pos);
    /* STOP decelerates and holds where it comes to rest. */
    stepper_init(&s, 0, 4000, 20000);
    stepper_set_target(&s, 100000);
    for (t = 0; t < 10000; t++) {
        stepper_tick(&s);
    }
    {
        int32_t at = s.pos;
        stepper_stop(&s);
        for (t = 0; t < 100000 && stepper_moving(&s); t++) {
            stepper_tick(&s);
        }
        /* from 4000 steps/s at 20000 steps/s^2: about 400 steps to stop */
        CHECK(s.v_q8 == 0 && s.target == s.pos && s.pos - at < 500 && s.pos - at > 300,
              "stop brakes over %ld steps", (long)(s.pos - at));
    }
}

static int32_t micro_to_steps_test(const node_t *n, int32_t micro)
{
    return (int32_t)lroundf((float)micro * n->steps_per_micro);
}

/* READ_STATE carries the boot count (hal_boot_count at init), little-endian after rx_errors. */
static void test_boot_count(void)
{
    static node_t n;
    proto_frame_t rep;
    start_node(&n, 2);
    hal_host.boot_count = 0x0102;
    node_init(&n, &nodes[1], 0, hal_host.now_ms);
    CHECK(ask(&n, CMD_READ_STATE, 0, 0, &rep) && rep.len == 14 && rep.payload[12] == 0x02 &&
              rep.payload[13] == 0x01,
          "READ_STATE reports the boot count (len %d)", rep.len);
}

/* A coarse load cell (one count per rad): far readings saturate, never overflow. */
static void test_coarse_sensor(void)
{
    static node_t n;
    static const mperl_node_config_t coarse = {
        .address = 9, .kind = MPERL_KIND_LOAD_CELL, .unit = MPERL_UNIT_RAD, .has_endstop = 0,
        .lo = -500000, .hi = 500000, .home = 400000, .steps_per_unit = 1.0f,
        .max_speed = 0, .max_accel = 0};
    hal_host_reset();
    hal_host.sensor_raw = INT32_MIN;
    node_init(&n, &coarse, 0, 0);
    run_ms(&n, 1); /* zeroed at INT32_MIN */
    hal_host.sensor_raw = INT32_MAX;
    run_ms(&n, 100);
    CHECK(node_position(&n) == INT32_MAX && node_velocity(&n) == INT32_MAX,
          "saturated: %ld, %ld", (long)node_position(&n), (long)node_velocity(&n));
    hal_host.sensor_raw = INT32_MIN;
    run_ms(&n, 100);
    CHECK(node_position(&n) == 400000 && node_velocity(&n) < 0, "back at zero: %ld",
          (long)node_position(&n));
}

static void test_homing(void)
{
    static node_t n;
    proto_frame_t rep;
    start_node(&n, 1);
    hal_host.motor_pos += 123; /* the motor is not where the counter says */
    home_node(&n);
    CHECK(n.stepper.pos == n.home_steps, "homed counter at home");
    CHECK(hal_host.motor_pos - n.home_steps >= -2 && hal_host.motor_pos - n.home_steps <= 2,
          "homing corrected the counter: motor %ld, counter %ld", (long)hal_host.motor_pos,
          (long)n.stepper.pos);
    CHECK(ask(&n, CMD_READ_STATE, 0, 0, &rep) &&
              (proto_get_i32(rep.payload + 1) == 0) &&
              (rep.payload[9] & FLAG_HOMED),
          "READ_STATE after homing");
    /* Narrowed limits do not move the switch: homing after SET_LIMITS raised the lower limit
     * still references the switch's real place (the compiled lower limit). */
    start_node(&n, 1);
    home_node(&n);
    {
        uint8_t p[8];
        proto_put_i32(p, -500000);
        proto_put_i32(p + 4, 1570796);
        CHECK(ask(&n, CMD_SET_LIMITS, p, 8, &rep) && rep.payload[0] == ST_OK, "narrow lo");
    }
    CHECK(set_target(&n, -400000) == ST_OK, "move near the narrowed limit");
    run_polled(&n, 3000);
    home_node(&n);
    CHECK(hal_host.motor_pos - n.stepper.pos >= -2 && hal_host.motor_pos - n.stepper.pos <= 2,
          "homing after SET_LIMITS: motor %ld, counter %ld", (long)hal_host.motor_pos,
          (long)n.stepper.pos);
    CHECK(set_target(&n, 1000000) == ST_OK, "a move after re-homing");
    run_polled(&n, 3000);
    CHECK(hal_host.motor_pos - micro_to_steps_test(&n, 1000000) >= -2 &&
              hal_host.motor_pos - micro_to_steps_test(&n, 1000000) <= 2,
          "the move ends where it was sent: motor %ld", (long)hal_host.motor_pos);
    /* No switch closes: homing fails, the node refuses targets until it is homed. */
    start_node(&n, 1);
    hal_host.has_endstop = 0;
    CHECK(command(&n, CMD_HOME) == ST_OK, "HOME accepted");
    CHECK(set_target(&n, 0) == ST_BUSY, "busy while homing");
    run_polled(&n, 10000);
    CHECK(!n.homed && (node_flags(&n) & FLAG_FAULT), "homing without a switch faults");
    CHECK(set_target(&n, 0) == ST_FAULT, "a faulted node refuses targets");
}

static void test_watchdogs(void)
{
    static node_t n;
    uint32_t kicks;
    start_node(&n, 2);
    CHECK(set_target(&n, 200000) == ST_OK, "long move");
    run_ms(&n, NODE_COMM_TIMEOUT_MS - 100);
    CHECK(stepper_moving(&n.stepper) && !(node_flags(&n) & FLAG_COMM_LOST), "still moving");
    run_ms(&n, 300);
    CHECK(node_flags(&n) & FLAG_COMM_LOST, "a silent host stops the node");
    run_ms(&n, 2000);
    CHECK(!stepper_moving(&n.stepper) && (node_flags(&n) & FLAG_STOPPED), "stopped");
    CHECK(set_target(&n, 100000) == ST_OK && !(node_flags(&n) & FLAG_COMM_LOST),
          "a new target clears COMM_LOST");
    kicks = hal_host.watchdog_kicks;
    node_service(&n);
    CHECK(hal_host.watchdog_kicks == kicks + 1, "the main loop kicks the watchdog");
    hal_host.reset_was_watchdog = 1;
    node_init(&n, &nodes[1], hal_reset_was_watchdog(), hal_host.now_ms);
    CHECK(node_flags(&n) & FLAG_WATCHDOG_RESET, "a watchdog reset is reported");
}

static void test_sensor(void)
{
    static node_t n;
    proto_frame_t rep;
    start_node(&n, 3); /* load cell, 1e6 counts per rad */
    CHECK(ask(&n, CMD_READ_SENSOR, 0, 0, &rep) && rep.payload[0] == ST_FAULT,
          "no reading yet: FAULT");
    hal_host.sensor_raw = 1000;
    run_ms(&n, 1);
    hal_host.sensor_raw = 1000 + 250000;
    run_ms(&n, 1);
    CHECK(ask(&n, CMD_READ_SENSOR, 0, 0, &rep) && rep.payload[0] == ST_OK &&
              proto_get_i32(rep.payload + 1) == 251000 &&
              proto_get_i32(rep.payload + 5) == 250000,
          "calibrated: zeroed at power-up, 0.25 rad (%ld)", (long)proto_get_i32(rep.payload + 5));
    CHECK(set_target(&n, 0) == ST_UNSUPPORTED, "a sensor takes no target");
    CHECK(command(&n, CMD_HOME) == ST_OK, "HOME tares");
    CHECK(ask(&n, CMD_READ_SENSOR, 0, 0, &rep) && proto_get_i32(rep.payload + 5) == 0, "tared");
    hal_host.sensor_raw = 1000 + 250000 + 900000;
    run_ms(&n, 1);
    CHECK(node_flags(&n) & FLAG_OUT_OF_RANGE, "a reading beyond the limits is flagged");
    hal_host.sensor_ready = 0;
    run_ms(&n, NODE_SENSOR_TIMEOUT_MS + 10);
    CHECK(node_flags(&n) & FLAG_SENSOR_FAULT, "a silent sensor is flagged");
    /* An encoder: 217.3 counts per rad around home 0.5 rad. */
    start_node(&n, 4);
    hal_host.sensor_raw = 512;
    run_ms(&n, 1);
    hal_host.sensor_raw = 512 + 217;
    run_ms(&n, 1);
    CHECK(ask(&n, CMD_READ_STATE, 0, 0, &rep) &&
              proto_get_i32(rep.payload + 1) > 1498000 && proto_get_i32(rep.payload + 1) < 1500000,
          "encoder: one rad above home (%ld)", (long)proto_get_i32(rep.payload + 1));
}

int main(int argc, char **argv)
{
    FILE *f;
    size_t len;
    int root;
    if (argc != 2) {
        fprintf(stderr, "usage: %s protocol_vectors.json\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "rb");
    if (!f) {
        perror(argv[1]);
        return 2;
    }
    len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    root = json_parse(text);
    if (root < 0) {
        fprintf(stderr, "%s: cannot parse\n", argv[1]);
        return 2;
    }
    printf("firmware unit tests\n");
    test_crc(root);
    test_frames(root);
    test_invalid(root);
    test_exchanges(root);
    test_limits();
    test_profiles();
    test_homing();
    test_boot_count();
    test_coarse_sensor();
    test_watchdogs();
    test_sensor();
    printf("%d checks, %d failed\n", checks, failures);
    return failures ? 1 : 0;
}
