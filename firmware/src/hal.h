/* The hardware the node logic needs, and nothing else.  hal_avr.c drives an ATmega328P;
 * hal_host.c simulates a node on a PC so that the same logic is unit-tested and can be run
 * as a process speaking the protocol on a pseudo terminal.
 */
#ifndef MPERL_HAL_H
#define MPERL_HAL_H

#include <stdint.h>

void hal_init(void);
uint32_t hal_millis(void);

/* The next received byte, or -1 when none is waiting (never blocks). */
int16_t hal_uart_read(void);
/* Send a whole frame; drives the RS-485 driver-enable line around it. */
void hal_uart_write(const uint8_t *data, uint8_t len);

void hal_motor_enable(uint8_t on);
/* One step pulse; dir is +1 or -1. */
void hal_step(int8_t dir);
/* 1 while the lower-limit switch is pressed. */
uint8_t hal_endstop(void);

/* Raw reading of the node's sensor (potentiometer ADC counts, or HX711 counts);
 * *ok is 0 when the sensor gave no fresh reading (the last value is returned). */
int32_t hal_sensor_raw(uint8_t kind, uint8_t *ok);

void hal_watchdog_start(void);
void hal_watchdog_kick(void);
uint8_t hal_reset_was_watchdog(void);
/* A number that changes at every start of the node (a counter kept in EEPROM on the AVR):
 * the host compares it between READ_STATEs to see that a node restarted. */
uint16_t hal_boot_count(void);

/* Mask the step interrupt while the main loop touches motion state. */
uint8_t hal_irq_save(void);
void hal_irq_restore(uint8_t state);

/* Provided by the node logic: called STEPPER_TICK_HZ times a second from the timer. */
void node_timer_tick(void);

#endif
