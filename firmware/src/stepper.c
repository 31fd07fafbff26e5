#include "stepper.h"

static int32_t isqrt32(int32_t x)
{
    int32_t r = 0;
    int32_t bit = 1L << 30;
    if (x <= 0) {
        return 0;
    }
    while (bit > x) {
        bit >>= 2;
    }
    while (bit != 0) {
        if (x >= r + bit) {
            x -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    return r;
}

static int32_t clamp_speed(int32_t v)
{
    if (v < 1) {
        return 1;
    }
    return v > STEPPER_MAX_SPEED ? STEPPER_MAX_SPEED : v;
}

void stepper_init(stepper_t *s, int32_t pos, int32_t max_speed, int32_t max_accel)
{
    int32_t vfloor;
    s->pos = pos;
    s->target = pos;
    s->v_q8 = 0;
    s->accel = max_accel < 1 ? 1 : max_accel;
    s->dv_q8 = (s->accel * 256L) / STEPPER_CONTROL_HZ;
    if (s->dv_q8 < 1) {
        s->dv_q8 = 1;
    }
    vfloor = isqrt32(2L * s->accel);
    s->vfloor_q8 = clamp_speed(vfloor < 1 ? 1 : vfloor) * 256L;
    s->phase = 0;
    s->inc = 0;
    s->divider = 0;
    s->stopping = 0;
    stepper_set_speed_limit(s, max_speed);
}

void stepper_set_speed_limit(stepper_t *s, int32_t max_speed)
{
    s->vmax_q8 = clamp_speed(max_speed) * 256L;
    if (s->vfloor_q8 > s->vmax_q8) {
        s->vfloor_q8 = s->vmax_q8;
    }
}

void stepper_set_target(stepper_t *s, int32_t target)
{
    s->target = target;
    s->stopping = 0;
}

void stepper_stop(stepper_t *s)
{
    if (s->v_q8 == 0) {
        s->target = s->pos;
        s->stopping = 0;
    } else {
        s->stopping = 1;
    }
}

void stepper_halt(stepper_t *s, int32_t pos)
{
    s->pos = pos;
    s->target = pos;
    s->v_q8 = 0;
    s->inc = 0;
    s->phase = 0;
    s->stopping = 0;
}

static void set_velocity(stepper_t *s, int32_t v_q8)
{
    int32_t speed = v_q8 < 0 ? -v_q8 : v_q8;
    s->v_q8 = v_q8;
    /* steps per tick in Q16: speed/256 / TICK_HZ * 65536 */
    s->inc = (uint32_t)((speed * 256L) / STEPPER_TICK_HZ);
    if (v_q8 == 0) {
        s->phase = 0;
    }
}

void stepper_control(stepper_t *s)
{
    int32_t v = s->v_q8;
    int32_t speed = v < 0 ? -v : v;
    int32_t dist, adist, dir, speed_steps, vmax_steps, want;

    if (s->stopping) {
        speed -= s->dv_q8;
        if (speed <= s->vfloor_q8) {
            set_velocity(s, 0);
            s->target = s->pos;
            s->stopping = 0;
        } else {
            set_velocity(s, v < 0 ? -speed : speed);
        }
        return;
    }
    dist = s->target - s->pos;
    adist = dist < 0 ? -dist : dist;
    dir = dist > 0 ? 1 : (dist < 0 ? -1 : 0);
    if (dist == 0 && speed <= s->vfloor_q8 + s->dv_q8) {
        set_velocity(s, 0);
        return;
    }
    if (v != 0 && (dir == 0 || (v > 0) != (dir > 0))) {
        /* Moving away from the target (it was changed, or we overshot): brake first. */
        speed -= s->dv_q8;
        if (speed <= s->vfloor_q8) {
            speed = 0;
        }
        set_velocity(s, v < 0 ? -speed : speed);
        return;
    }
    /* The fastest speed from which the motor can still stop on the target, looking one
     * period ahead: v = sqrt(2 a d).  Follow it, changing speed by at most dv a period. */
    speed_steps = speed >> 8;
    adist -= speed_steps / STEPPER_CONTROL_HZ;
    if (adist < 1) {
        adist = 1;
    }
    vmax_steps = s->vmax_q8 >> 8;
    if (adist >= (vmax_steps * vmax_steps) / (2L * s->accel) + 1L) {
        want = s->vmax_q8;
    } else {
        want = isqrt32(2L * s->accel * adist) * 256L;
    }
    if (want > s->vmax_q8) {
        want = s->vmax_q8;
    }
    if (speed == 0) {
        speed = s->vfloor_q8;
    } else if (speed < want) {
        speed = speed + s->dv_q8 < want ? speed + s->dv_q8 : want;
    } else {
        speed = speed - s->dv_q8 > want ? speed - s->dv_q8 : want;
    }
    if (speed < s->vfloor_q8) {
        speed = s->vfloor_q8; /* creep the last steps at the start/stop speed */
    }
    set_velocity(s, dir * speed);
}

int8_t stepper_tick(stepper_t *s)
{
    int8_t step;
    if (s->divider == 0) {
        s->divider = (uint8_t)(STEPPER_TICK_HZ / STEPPER_CONTROL_HZ);
        stepper_control(s);
    }
    s->divider--;
    if (s->v_q8 == 0) {
        return 0;
    }
    s->phase += s->inc;
    if (s->phase < 65536UL) {
        return 0;
    }
    s->phase -= 65536UL;
    step = s->v_q8 > 0 ? 1 : -1;
    if (s->pos == s->target && !s->stopping && s->v_q8 <= s->vfloor_q8 + s->dv_q8 &&
        s->v_q8 >= -(s->vfloor_q8 + s->dv_q8)) {
        /* Arrived at creep speed: do not step past the target. */
        set_velocity(s, 0);
        return 0;
    }
    s->pos += step;
    return step;
}

uint8_t stepper_moving(const stepper_t *s)
{
    return s->v_q8 != 0 || s->pos != s->target;
}

int32_t stepper_speed(const stepper_t *s)
{
    return s->v_q8 / 256L;
}
