/* The HAL on a PC: a simulated clock, motor, endstop and sensor; the UART is a byte queue in,
 * and a file descriptor (a pseudo terminal) or a buffer out.
 */
#define _POSIX_C_SOURCE 200809L
#include "hal_host.h"

#include <errno.h>
#include <string.h>
#include <unistd.h>

#include "hal.h"

hal_host_t hal_host;

static uint8_t rx_buf[HAL_HOST_RX_SIZE];
static uint16_t rx_head, rx_tail;

void hal_host_reset(void)
{
    memset(&hal_host, 0, sizeof hal_host);
    hal_host.tx_fd = -1;
    hal_host.endstop_at = INT32_MIN;
    hal_host.sensor_ready = 1;
    rx_head = rx_tail = 0;
}

uint16_t hal_host_rx_push(const uint8_t *data, uint16_t len)
{
    uint16_t i;
    for (i = 0; i < len; i++) {
        uint16_t next = (uint16_t)((rx_head + 1u) % HAL_HOST_RX_SIZE);
        if (next == rx_tail) {
            break; /* full: the byte is lost, as on a real UART overrun */
        }
        rx_buf[rx_head] = data[i];
        rx_head = next;
    }
    return i;
}

void hal_init(void)
{
}

uint32_t hal_millis(void)
{
    return hal_host.now_ms;
}

int16_t hal_uart_read(void)
{
    uint8_t b;
    if (rx_head == rx_tail) {
        return -1;
    }
    b = rx_buf[rx_tail];
    rx_tail = (uint16_t)((rx_tail + 1u) % HAL_HOST_RX_SIZE);
    return b;
}

void hal_uart_write(const uint8_t *data, uint8_t len)
{
    if (hal_host.tx_fd >= 0) {
        uint8_t done = 0;
        while (done < len) {
            ssize_t n = write(hal_host.tx_fd, data + done, (size_t)(len - done));
            if (n < 0 && errno == EINTR) {
                continue;
            }
            if (n <= 0) {
                return; /* nobody listening: like a bus with no host */
            }
            done = (uint8_t)(done + n);
        }
        return;
    }
    if (hal_host.tx_len + len <= HAL_HOST_TX_SIZE) {
        memcpy(hal_host.tx + hal_host.tx_len, data, len);
        hal_host.tx_len = (uint16_t)(hal_host.tx_len + len);
    }
}

void hal_motor_enable(uint8_t on)
{
    hal_host.motor_enabled = on;
}

void hal_step(int8_t dir)
{
    hal_host.motor_pos += dir;
}

uint8_t hal_endstop(void)
{
    return hal_host.has_endstop && hal_host.motor_pos <= hal_host.endstop_at;
}

int32_t hal_sensor_raw(uint8_t kind, uint8_t *ok)
{
    (void)kind;
    *ok = hal_host.sensor_ready;
    return hal_host.sensor_raw;
}

void hal_watchdog_start(void)
{
}

void hal_watchdog_kick(void)
{
    hal_host.watchdog_kicks++;
}

uint8_t hal_reset_was_watchdog(void)
{
    return hal_host.reset_was_watchdog;
}

uint16_t hal_boot_count(void)
{
    return hal_host.boot_count;
}

uint8_t hal_irq_save(void)
{
    return 0;
}

void hal_irq_restore(uint8_t state)
{
    (void)state;
}
