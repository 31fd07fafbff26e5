/* Trapezoidal step generation: a 1 kHz velocity planner and a STEPPER_TICK_HZ step clock.
 *
 * stepper_tick() runs in the timer interrupt and calls the planner every
 * STEPPER_TICK_HZ / STEPPER_CONTROL_HZ ticks, so all motion state belongs to the interrupt;
 * the main loop reads and writes it only with interrupts masked (see node.c).
 * Velocity is kept in Q8 steps/s so that small accelerations still integrate.
 */
#ifndef MPERL_STEPPER_H
#define MPERL_STEPPER_H

#include <stdint.h>

#include "mperl_hardware.h" /* the step clock: the hardware table */

#define STEPPER_TICK_HZ MPERL_STEPPER_TICK_HZ
#define STEPPER_CONTROL_HZ MPERL_STEPPER_CONTROL_HZ
#define STEPPER_MAX_SPEED (STEPPER_TICK_HZ / 2L) /* steps/s: at most one step per two ticks */

typedef struct {
    int32_t pos;        /* step counter */
    int32_t target;     /* step target */
    int32_t v_q8;       /* signed velocity, steps/s * 256 */
    int32_t vmax_q8;    /* speed limit (may be lowered, e.g. for homing) */
    int32_t vfloor_q8;  /* start/stop speed: sqrt(2 a), the speed one step can absorb */
    int32_t dv_q8;      /* velocity change per control period: a / STEPPER_CONTROL_HZ */
    int32_t accel;      /* steps/s^2 */
    uint32_t phase;     /* step phase, one step = 65536 */
    uint32_t inc;       /* phase increment per tick at the current speed */
    uint8_t divider;    /* ticks until the next planner run */
    uint8_t stopping;   /* decelerating to rest, then holding */
} stepper_t;

void stepper_init(stepper_t *s, int32_t pos, int32_t max_speed, int32_t max_accel);
void stepper_set_speed_limit(stepper_t *s, int32_t max_speed);
void stepper_set_target(stepper_t *s, int32_t target);
/* Decelerate at the acceleration limit and hold where the motor comes to rest. */
void stepper_stop(stepper_t *s);
/* Stop at once (an endstop was hit): no deceleration. */
void stepper_halt(stepper_t *s, int32_t pos);
/* One planner step (1 / STEPPER_CONTROL_HZ s). */
void stepper_control(stepper_t *s);
/* One clock tick; returns the step to emit now: -1, 0 or +1. */
int8_t stepper_tick(stepper_t *s);
uint8_t stepper_moving(const stepper_t *s);
/* Velocity in steps/s. */
int32_t stepper_speed(const stepper_t *s);

#endif
