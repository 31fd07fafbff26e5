/* Runs the AVR build of a node under simavr, sends it a PING on UART0 and checks the reply.
 *   usage: simavr_ping node.elf ADDRESS
 * Exit 0 when a well-formed PING reply from ADDRESS comes back within 2 simulated seconds.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

#include "../src/protocol.h"

static uint8_t rx[128];
static int rx_len;

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (rx_len < (int)sizeof rx) {
        rx[rx_len++] = (uint8_t)value;
    }
}

/* The same CRC as the firmware's, written again so the test does not link the firmware. */
static uint16_t crc16(const uint8_t *d, int n)
{
    uint16_t crc = 0xFFFF;
    int i, b;
    for (i = 0; i < n; i++) {
        crc ^= (uint16_t)(d[i] << 8);
        for (b = 0; b < 8; b++) {
            crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

int main(int argc, char **argv)
{
    elf_firmware_t fw;
    avr_t *avr;
    avr_irq_t *in, *out;
    uint32_t flags = 0;
    uint8_t req[7];
    uint16_t crc;
    int address, i, sent = 0, state = cpu_Running;

    if (argc != 3) {
        fprintf(stderr, "usage: %s node.elf ADDRESS\n", argv[0]);
        return 2;
    }
    address = atoi(argv[2]);
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "cannot read %s\n", argv[1]);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega328p\n");
        return 2;
    }
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;

    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    out = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT);
    avr_irq_register_notify(out, uart_out, NULL);

    req[0] = PROTO_SOF;
    req[1] = (uint8_t)address;
    req[2] = PROTO_ADDR_HOST;
    req[3] = CMD_PING;
    req[4] = 0;
    crc = crc16(req + 1, 4);
    req[5] = (uint8_t)(crc >> 8);
    req[6] = (uint8_t)crc;

    /* Boot for 20 ms of simulated time, then send the PING; wait up to 2 s for the reply. */
    while (state != cpu_Done && state != cpu_Crashed && avr->cycle < 32000000ULL) {
        state = avr_run(avr);
        if (!sent && avr->cycle > 320000ULL) {
            for (i = 0; i < 7; i++) {
                avr_raise_irq(in, req[i]);
            }
            sent = 1;
        }
        if (rx_len >= 7 && rx_len >= rx[4] + 7) {
            break;
        }
    }
    if (rx_len < 7 || rx_len < rx[4] + 7) {
        fprintf(stderr, "FAIL: no PING reply from the AVR build (%d bytes, cpu state %d)\n",
                rx_len, state);
        return 1;
    }
    crc = crc16(rx + 1, rx[4] + 4);
    if (rx[0] != PROTO_SOF || rx[1] != PROTO_ADDR_HOST || rx[2] != address ||
        rx[3] != (CMD_PING | PROTO_REPLY) || rx[5] != ST_OK ||
        rx[rx[4] + 5] != (uint8_t)(crc >> 8) || rx[rx[4] + 6] != (uint8_t)crc) {
        fprintf(stderr, "FAIL: bad PING reply:");
        for (i = 0; i < rx_len; i++) {
            fprintf(stderr, " %02x", rx[i]);
        }
        fprintf(stderr, "\n");
        return 1;
    }
    printf("simavr: the AVR build of node %d answered PING (kind %d, protocol %d) after %.1f ms\n",
           address, rx[7], rx[6], (double)avr->cycle / 16000.0);
    return 0;
}
