/* mperl bus protocol: framing, CRC and the byte-at-a-time parser.
 *
 * Frame:  A5 | DST | SRC | CMD | LEN | PAYLOAD[LEN] | CRC_HI | CRC_LO
 * CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over DST..PAYLOAD, sent high byte first.
 * Length-based framing, no byte stuffing; multi-byte payload fields are little-endian.
 * See docs/protocol.md for the command set.
 */
#ifndef MPERL_PROTOCOL_H
#define MPERL_PROTOCOL_H

#include <stdint.h>

#include "mperl_hardware.h" /* the bus addresses: the hardware table */

#define PROTO_VERSION 1u
#define PROTO_SOF 0xA5u
#define PROTO_ADDR_BROADCAST MPERL_BUS_BROADCAST
#define PROTO_ADDR_HOST MPERL_BUS_HOST
#define PROTO_ADDR_MAX_NODE MPERL_BUS_MAX_NODE
#define PROTO_MAX_PAYLOAD 32u
#define PROTO_OVERHEAD 7u /* SOF DST SRC CMD LEN + 2 CRC bytes */
#define PROTO_MAX_FRAME (PROTO_MAX_PAYLOAD + PROTO_OVERHEAD)
#define PROTO_REPLY 0x80u           /* set in the CMD byte of every reply */
#define PROTO_BYTE_TIMEOUT_MS 5u    /* a longer gap inside a frame drops it */

/* Commands (host -> node). */
#define CMD_PING 0x01u
#define CMD_SET_TARGET 0x02u
#define CMD_READ_STATE 0x03u
#define CMD_READ_SENSOR 0x04u
#define CMD_SET_LIMITS 0x05u
#define CMD_STOP 0x06u
#define CMD_HOME 0x07u

/* Status, the first payload byte of every reply. */
#define ST_OK 0x00u
#define ST_UNKNOWN_COMMAND 0x01u
#define ST_BAD_LENGTH 0x02u
#define ST_OUT_OF_LIMITS 0x03u
#define ST_BUSY 0x04u
#define ST_NOT_HOMED 0x05u
#define ST_UNSUPPORTED 0x06u
#define ST_FAULT 0x07u
#define ST_BAD_ARGUMENT 0x08u

/* READ_STATE flags. */
#define FLAG_HOMED 0x0001u
#define FLAG_MOVING 0x0002u
#define FLAG_HOMING 0x0004u
#define FLAG_STOPPED 0x0008u
#define FLAG_ENDSTOP 0x0010u
#define FLAG_COMM_LOST 0x0020u
#define FLAG_FAULT 0x0040u
#define FLAG_SENSOR_FAULT 0x0080u
#define FLAG_OUT_OF_RANGE 0x0100u
#define FLAG_WATCHDOG_RESET 0x0200u

typedef struct {
    uint8_t dst;
    uint8_t src;
    uint8_t cmd;
    uint8_t len;
    uint8_t payload[PROTO_MAX_PAYLOAD];
} proto_frame_t;

typedef enum {
    PROTO_NONE = 0,     /* byte consumed, no frame yet */
    PROTO_FRAME,        /* a complete frame with a good CRC is in parser.frame */
    PROTO_ERR_CRC,      /* a frame ended with a bad CRC: dropped */
    PROTO_ERR_LENGTH,   /* LEN above PROTO_MAX_PAYLOAD: dropped */
    PROTO_ERR_TIMEOUT   /* a frame stalled mid-way (truncated): dropped */
} proto_result_t;

typedef struct {
    uint8_t state;
    uint8_t idx;
    uint8_t crc_hi;
    uint16_t crc;
    uint32_t last_ms;
    proto_frame_t frame;
} proto_parser_t;

uint16_t proto_crc16_update(uint16_t crc, uint8_t byte);
uint16_t proto_crc16(const uint8_t *data, uint8_t len);

void proto_parser_reset(proto_parser_t *p);
/* Feed one received byte; now_ms drives the inter-byte timeout. */
proto_result_t proto_feed(proto_parser_t *p, uint8_t byte, uint32_t now_ms);

/* Encode f into out (PROTO_MAX_FRAME bytes); returns the frame length, 0 if f->len is too big. */
uint8_t proto_encode(const proto_frame_t *f, uint8_t *out);

/* Little-endian field access, bounds are the caller's. */
void proto_put_i32(uint8_t *p, int32_t v);
void proto_put_u16(uint8_t *p, uint16_t v);
int32_t proto_get_i32(const uint8_t *p);

#endif
