/* Controls of the simulated hardware in hal_host.c, for the unit tests and node_host. */
#ifndef MPERL_HAL_HOST_H
#define MPERL_HAL_HOST_H

#include <stdint.h>

#define HAL_HOST_RX_SIZE 512u
#define HAL_HOST_TX_SIZE 512u

typedef struct {
    uint32_t now_ms;        /* simulated clock */
    int32_t motor_pos;      /* where the motor really is, in steps */
    int32_t endstop_at;     /* the switch closes at motor_pos <= endstop_at */
    uint8_t has_endstop;
    uint8_t motor_enabled;
    int32_t sensor_raw;     /* what the sensor reads */
    uint8_t sensor_ready;   /* 0: the sensor does not answer */
    uint32_t watchdog_kicks;
    uint8_t reset_was_watchdog;
    uint16_t boot_count;    /* what hal_boot_count reports */
    int tx_fd;              /* >= 0: replies go to this file descriptor */
    uint8_t tx[HAL_HOST_TX_SIZE]; /* else they are kept here */
    uint16_t tx_len;
} hal_host_t;

extern hal_host_t hal_host;

void hal_host_reset(void);
/* Queue received bytes for hal_uart_read. Returns how many fitted. */
uint16_t hal_host_rx_push(const uint8_t *data, uint16_t len);

#endif
