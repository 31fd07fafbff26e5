#include "node.h"

#include "hal.h"

static node_t *active_node;

/* ---------------------------------------------------------------- unit conversion */
static int32_t round_to_i32(float x)
{
    if (x >= 2147483520.0f) {
        return INT32_MAX;
    }
    if (x <= -2147483520.0f) {
        return INT32_MIN;
    }
    return (int32_t)(x >= 0.0f ? x + 0.5f : x - 0.5f);
}

static int32_t micro_to_steps(const node_t *n, int32_t micro)
{
    return round_to_i32((float)micro * n->steps_per_micro);
}

static int32_t steps_to_micro(const node_t *n, int32_t steps)
{
    return round_to_i32((float)steps * n->micro_per_step);
}

static void update_step_limits(node_t *n)
{
    /* Innermost whole steps: rounding a limit to a step never leaves the limit. */
    n->lo_steps = micro_to_steps(n, n->lo);
    if (steps_to_micro(n, n->lo_steps) < n->lo) {
        n->lo_steps++;
    }
    n->hi_steps = micro_to_steps(n, n->hi);
    if (steps_to_micro(n, n->hi_steps) > n->hi) {
        n->hi_steps--;
    }
}

/* Saturating int32 arithmetic: a sensor's counts (hostile or broken hardware) and a
 * coarse calibration (one count per unit) must never overflow. */
static int32_t sat_i32(int64_t x)
{
    return x > INT32_MAX ? INT32_MAX : x < INT32_MIN ? INT32_MIN : (int32_t)x;
}

static uint8_t is_stepper(const node_t *n)
{
    return MPERL_IS_STEPPER(n->cfg->kind);
}

/* ---------------------------------------------------------------- motion (irq-safe) */
typedef struct {
    int32_t pos;
    int32_t speed;
    uint8_t moving;
} motion_t;

static motion_t motion(node_t *n)
{
    motion_t m;
    uint8_t irq = hal_irq_save();
    m.pos = n->stepper.pos;
    m.speed = stepper_speed(&n->stepper);
    m.moving = stepper_moving(&n->stepper);
    hal_irq_restore(irq);
    return m;
}

static void motion_target(node_t *n, int32_t steps)
{
    uint8_t irq = hal_irq_save();
    stepper_set_target(&n->stepper, steps);
    hal_irq_restore(irq);
}

static void motion_stop(node_t *n)
{
    uint8_t irq = hal_irq_save();
    stepper_stop(&n->stepper);
    stepper_set_speed_limit(&n->stepper, n->cfg->max_speed);
    hal_irq_restore(irq);
    n->homing = 0;
    n->latched |= FLAG_STOPPED;
}

static void motion_halt_at(node_t *n, int32_t steps)
{
    uint8_t irq = hal_irq_save();
    stepper_halt(&n->stepper, steps);
    hal_irq_restore(irq);
}

static void motion_speed_limit(node_t *n, int32_t speed)
{
    uint8_t irq = hal_irq_save();
    stepper_set_speed_limit(&n->stepper, speed);
    hal_irq_restore(irq);
}

/* ---------------------------------------------------------------- state */
void node_init(node_t *n, const mperl_node_config_t *cfg, uint8_t watchdog_reset, uint32_t now)
{
    float spu = cfg->steps_per_unit > 0.0f ? cfg->steps_per_unit : 1.0f;
    n->cfg = cfg;
    proto_parser_reset(&n->parser);
    n->parser.last_ms = now;
    n->lo = cfg->lo;
    n->hi = cfg->hi;
    n->steps_per_micro = spu / MPERL_MICRO_PER_UNIT;
    n->micro_per_step = MPERL_MICRO_PER_UNIT / spu;
    update_step_limits(n);
    n->switch_steps = n->lo_steps; /* the compiled limits, before any SET_LIMITS */
    n->range_steps = n->hi_steps - n->lo_steps;
    n->home_steps = micro_to_steps(n, cfg->home);
    n->boot = hal_boot_count();
    n->latched = watchdog_reset ? FLAG_WATCHDOG_RESET : 0u;
    /* Without an endstop the node trusts that it was powered up at its home pose. */
    n->homed = is_stepper(n) ? (uint8_t)!cfg->has_endstop : 1u;
    n->homing = 0;
    n->endstop = 0;
    n->rx_errors = 0;
    n->last_rx_ms = now;
    n->last_poll_ms = now;
    n->sensor_raw = 0;
    n->sensor_zero = 0;
    n->sensor_velocity = 0;
    n->velocity_ref = cfg->home;
    n->velocity_ms = now;
    n->sensor_ms = now;
    n->sensor_seen = 0;
    n->sensor_zeroed = 0;
    stepper_init(&n->stepper, n->home_steps, cfg->max_speed, cfg->max_accel);
}

void node_attach(node_t *n)
{
    active_node = n;
}

void node_timer_tick(void)
{
    int8_t step;
    if (active_node == 0 || !MPERL_IS_STEPPER(active_node->cfg->kind)) {
        return;
    }
    step = stepper_tick(&active_node->stepper);
    if (step != 0) {
        hal_step(step);
    }
}

static int32_t sensor_value(const node_t *n)
{
    int32_t counts = sat_i32((int64_t)n->sensor_raw - n->sensor_zero);
    return sat_i32((int64_t)n->cfg->home + round_to_i32((float)counts * n->micro_per_step));
}

int32_t node_position(node_t *n)
{
    if (is_stepper(n)) {
        return steps_to_micro(n, motion(n).pos);
    }
    return sensor_value(n);
}

int32_t node_velocity(node_t *n)
{
    if (is_stepper(n)) {
        return steps_to_micro(n, motion(n).speed);
    }
    return n->sensor_velocity;
}

uint16_t node_flags(node_t *n)
{
    uint16_t f = n->latched;
    int32_t pos = node_position(n);
    if (n->homed) {
        f |= FLAG_HOMED;
    }
    if (n->homing) {
        f |= FLAG_HOMING | FLAG_MOVING;
    }
    if (is_stepper(n)) {
        if (motion(n).moving) {
            f |= FLAG_MOVING;
        }
        if (n->endstop) {
            f |= FLAG_ENDSTOP;
        }
    } else if (!n->sensor_seen) {
        f |= FLAG_SENSOR_FAULT;
    }
    if (n->sensor_seen || is_stepper(n)) {
        if (pos < n->lo || pos > n->hi) {
            f |= FLAG_OUT_OF_RANGE;
        }
    }
    return f;
}

/* ---------------------------------------------------------------- commands */
static uint8_t reply_status(proto_frame_t *rep, uint8_t status)
{
    rep->len = 1;
    rep->payload[0] = status;
    return 1;
}

static uint8_t cmd_set_target(node_t *n, const proto_frame_t *req, proto_frame_t *rep)
{
    int32_t target, steps;
    if (req->len != 4u) {
        return reply_status(rep, ST_BAD_LENGTH);
    }
    if (!is_stepper(n)) {
        return reply_status(rep, ST_UNSUPPORTED);
    }
    if (n->homing) {
        return reply_status(rep, ST_BUSY);
    }
    if (n->latched & FLAG_FAULT) {
        return reply_status(rep, ST_FAULT);
    }
    if (!n->homed) {
        return reply_status(rep, ST_NOT_HOMED);
    }
    target = proto_get_i32(req->payload);
    /* The node does not trust the host: a target outside its limits is refused whole. */
    if (target < n->lo || target > n->hi) {
        return reply_status(rep, ST_OUT_OF_LIMITS);
    }
    steps = micro_to_steps(n, target);
    if (steps < n->lo_steps) {
        steps = n->lo_steps;
    }
    if (steps > n->hi_steps) {
        steps = n->hi_steps;
    }
    motion_target(n, steps);
    n->latched &= (uint16_t)~(FLAG_STOPPED | FLAG_COMM_LOST);
    return reply_status(rep, ST_OK);
}

static uint8_t cmd_set_limits(node_t *n, const proto_frame_t *req, proto_frame_t *rep)
{
    int32_t lo, hi;
    if (req->len != 8u) {
        return reply_status(rep, ST_BAD_LENGTH);
    }
    lo = proto_get_i32(req->payload);
    hi = proto_get_i32(req->payload + 4);
    if (lo > hi) {
        return reply_status(rep, ST_BAD_ARGUMENT);
    }
    /* Limits may only be narrowed inside the ones compiled into the node. */
    if (lo < n->cfg->lo || hi > n->cfg->hi) {
        return reply_status(rep, ST_OUT_OF_LIMITS);
    }
    if (n->homing || (is_stepper(n) && motion(n).moving)) {
        return reply_status(rep, ST_BUSY);
    }
    n->lo = lo;
    n->hi = hi;
    update_step_limits(n);
    return reply_status(rep, ST_OK);
}

static uint8_t cmd_home(node_t *n, proto_frame_t *rep)
{
    if (!is_stepper(n)) {
        if (!n->sensor_seen) {
            return reply_status(rep, ST_FAULT);
        }
        n->sensor_zero = n->sensor_raw; /* tare: this reading is the home value */
        n->sensor_zeroed = 1;
        return reply_status(rep, ST_OK);
    }
    if (n->homing) {
        return reply_status(rep, ST_OK); /* idempotent, so that a retried HOME is harmless */
    }
    if (motion(n).moving) {
        return reply_status(rep, ST_BUSY);
    }
    n->latched &= (uint16_t)~(FLAG_STOPPED | FLAG_COMM_LOST | FLAG_FAULT);
    if (!n->cfg->has_endstop) {
        motion_halt_at(n, n->home_steps); /* declare: the motor is at home now */
        n->homed = 1;
        return reply_status(rep, ST_OK);
    }
    n->homed = 0;
    n->homing = 1;
    motion_speed_limit(n, n->cfg->max_speed / NODE_HOMING_SPEED_DIV);
    /* Seek down; travelling the whole compiled range plus a quarter without the switch is a
     * fault (the compiled range: the counter may be off by anything up to it). */
    {
        int32_t range = n->range_steps;
        motion_target(n, sat_i32((int64_t)motion(n).pos - range - range / 4 - 1));
    }
    return reply_status(rep, ST_OK);
}

uint8_t node_handle(node_t *n, const proto_frame_t *req, proto_frame_t *rep, uint32_t now)
{
    const mperl_node_config_t *cfg = n->cfg;
    if ((req->cmd & PROTO_REPLY) || req->src != PROTO_ADDR_HOST) {
        return 0; /* another node's reply, or not from the host */
    }
    if (req->dst == PROTO_ADDR_BROADCAST) {
        n->last_rx_ms = now;
        if (req->cmd == CMD_STOP && req->len == 0u) {
            motion_stop(n);
        }
        return 0; /* never answer a broadcast: the replies would collide */
    }
    if (req->dst != cfg->address) {
        return 0;
    }
    n->last_rx_ms = now;
    rep->dst = PROTO_ADDR_HOST;
    rep->src = cfg->address;
    rep->cmd = (uint8_t)(req->cmd | PROTO_REPLY);
    switch (req->cmd) {
    case CMD_PING:
        if (req->len != 0u) {
            return reply_status(rep, ST_BAD_LENGTH);
        }
        rep->len = 16;
        rep->payload[0] = ST_OK;
        rep->payload[1] = PROTO_VERSION;
        rep->payload[2] = cfg->kind;
        rep->payload[3] = cfg->unit;
        proto_put_i32(rep->payload + 4, cfg->lo);
        proto_put_i32(rep->payload + 8, cfg->hi);
        proto_put_i32(rep->payload + 12, cfg->home);
        return 1;
    case CMD_SET_TARGET:
        return cmd_set_target(n, req, rep);
    case CMD_READ_STATE:
        if (req->len != 0u) {
            return reply_status(rep, ST_BAD_LENGTH);
        }
        rep->len = 14;
        rep->payload[0] = ST_OK;
        proto_put_i32(rep->payload + 1, node_position(n));
        proto_put_i32(rep->payload + 5, node_velocity(n));
        proto_put_u16(rep->payload + 9, node_flags(n));
        rep->payload[11] = n->rx_errors;
        proto_put_u16(rep->payload + 12, n->boot);
        return 1;
    case CMD_READ_SENSOR:
        if (req->len != 0u) {
            return reply_status(rep, ST_BAD_LENGTH);
        }
        if (!is_stepper(n) && !n->sensor_seen) {
            return reply_status(rep, ST_FAULT);
        }
        rep->len = 9;
        rep->payload[0] = ST_OK;
        /* A stepper's "sensor" is its step counter. */
        proto_put_i32(rep->payload + 1, is_stepper(n) ? motion(n).pos : n->sensor_raw);
        proto_put_i32(rep->payload + 5, node_position(n));
        return 1;
    case CMD_SET_LIMITS:
        return cmd_set_limits(n, req, rep);
    case CMD_STOP:
        if (req->len != 0u) {
            return reply_status(rep, ST_BAD_LENGTH);
        }
        motion_stop(n);
        return reply_status(rep, ST_OK);
    case CMD_HOME:
        if (req->len != 0u) {
            return reply_status(rep, ST_BAD_LENGTH);
        }
        return cmd_home(n, rep);
    default:
        return reply_status(rep, ST_UNKNOWN_COMMAND);
    }
}

void node_rx_byte(node_t *n, uint8_t byte, uint32_t now)
{
    proto_frame_t reply;
    uint8_t out[PROTO_MAX_FRAME];
    uint8_t len;
    proto_result_t r = proto_feed(&n->parser, byte, now);
    if (r == PROTO_FRAME) {
        if (node_handle(n, &n->parser.frame, &reply, now)) {
            len = proto_encode(&reply, out);
            hal_uart_write(out, len);
        }
    } else if (r != PROTO_NONE && n->rx_errors < 255u) {
        n->rx_errors++;
    }
}

/* ---------------------------------------------------------------- housekeeping */
static void poll_stepper(node_t *n, uint32_t now)
{
    motion_t m = motion(n);
    n->endstop = n->cfg->has_endstop ? hal_endstop() : 0u;
    if (n->homing == 1) {
        if (n->endstop) {
            /* The switch sits at the compiled lower limit (not at a narrowed one): set the
             * counter there, then go home. */
            motion_halt_at(n, n->switch_steps);
            motion_speed_limit(n, n->cfg->max_speed);
            motion_target(n, n->home_steps);
            n->homed = 1;
            n->homing = 2;
        } else if (!m.moving) {
            n->homing = 0;
            n->latched |= FLAG_FAULT | FLAG_STOPPED; /* travelled the whole range: no switch */
            motion_speed_limit(n, n->cfg->max_speed);
        }
    } else if (n->homing == 2) {
        if (!m.moving) {
            n->homing = 0;
        }
    } else if (n->endstop && m.speed < 0 &&
               m.pos > n->switch_steps + 4 + n->range_steps / 64) {
        /* The switch closed well above where it sits: the counter had slipped (lost
         * steps).  Stop at once; the node must be homed again. */
        motion_halt_at(n, n->switch_steps);
        n->latched |= FLAG_FAULT | FLAG_STOPPED;
        n->homed = 0;
    }
    if (NODE_COMM_TIMEOUT_MS > 0u && (m.moving || n->homing) &&
        (uint32_t)(now - n->last_rx_ms) > NODE_COMM_TIMEOUT_MS &&
        !(n->latched & FLAG_COMM_LOST)) {
        motion_stop(n);
        n->latched |= FLAG_COMM_LOST;
    }
}

static void poll_sensor(node_t *n, uint32_t now)
{
    uint8_t ok = 0;
    int32_t raw = hal_sensor_raw(n->cfg->kind, &ok);
    if (ok) {
        n->sensor_raw = raw;
        n->sensor_ms = now;
        if (!n->sensor_zeroed) {
            /* Sensors are zeroed at power-up: the robot starts at its home pose. */
            n->sensor_zero = raw;
            n->sensor_zeroed = 1;
            n->velocity_ref = n->cfg->home;
            n->velocity_ms = now;
        }
        n->sensor_seen = 1;
    } else if (n->sensor_seen && (uint32_t)(now - n->sensor_ms) > NODE_SENSOR_TIMEOUT_MS) {
        n->sensor_seen = 0;
    }
    if ((uint32_t)(now - n->velocity_ms) >= 100u) {
        int32_t v = sensor_value(n);
        n->sensor_velocity = sat_i32(((int64_t)v - n->velocity_ref) * 10);
        n->velocity_ref = v;
        n->velocity_ms = now;
    }
}

void node_poll(node_t *n, uint32_t now)
{
    n->last_poll_ms = now;
    if (is_stepper(n)) {
        poll_stepper(n, now);
    } else {
        poll_sensor(n, now);
    }
}

void node_service(node_t *n)
{
    int16_t c;
    uint32_t now = hal_millis();
    while ((c = hal_uart_read()) >= 0) {
        node_rx_byte(n, (uint8_t)c, now);
    }
    if (now != n->last_poll_ms) {
        node_poll(n, now);
    }
    hal_watchdog_kick();
}
