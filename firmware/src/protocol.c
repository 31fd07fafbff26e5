#include "protocol.h"

enum { S_SOF, S_DST, S_SRC, S_CMD, S_LEN, S_PAYLOAD, S_CRC_HI, S_CRC_LO };

uint16_t proto_crc16_update(uint16_t crc, uint8_t byte)
{
    uint8_t i;
    crc ^= (uint16_t)((uint16_t)byte << 8);
    for (i = 0; i < 8u; i++) {
        crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

uint16_t proto_crc16(const uint8_t *data, uint8_t len)
{
    uint16_t crc = 0xFFFFu;
    uint8_t i;
    for (i = 0; i < len; i++) {
        crc = proto_crc16_update(crc, data[i]);
    }
    return crc;
}

void proto_parser_reset(proto_parser_t *p)
{
    p->state = S_SOF;
    p->idx = 0;
    p->crc = 0xFFFFu;
    p->crc_hi = 0;
}

proto_result_t proto_feed(proto_parser_t *p, uint8_t byte, uint32_t now_ms)
{
    proto_result_t stalled = PROTO_NONE;
    if (p->state != S_SOF && (uint32_t)(now_ms - p->last_ms) > PROTO_BYTE_TIMEOUT_MS) {
        proto_parser_reset(p);
        stalled = PROTO_ERR_TIMEOUT; /* this byte may still start the next frame */
    }
    p->last_ms = now_ms;
    switch (p->state) {
    case S_SOF:
        if (byte == PROTO_SOF) {
            p->crc = 0xFFFFu;
            p->state = S_DST;
        }
        return stalled;
    case S_DST:
        p->frame.dst = byte;
        p->state = S_SRC;
        break;
    case S_SRC:
        p->frame.src = byte;
        p->state = S_CMD;
        break;
    case S_CMD:
        p->frame.cmd = byte;
        p->state = S_LEN;
        break;
    case S_LEN:
        if (byte > PROTO_MAX_PAYLOAD) {
            proto_parser_reset(p);
            return PROTO_ERR_LENGTH;
        }
        p->frame.len = byte;
        p->idx = 0;
        p->state = byte ? S_PAYLOAD : S_CRC_HI;
        break;
    case S_PAYLOAD:
        p->frame.payload[p->idx++] = byte;
        if (p->idx >= p->frame.len) {
            p->state = S_CRC_HI;
        }
        break;
    case S_CRC_HI:
        p->crc_hi = byte;
        p->state = S_CRC_LO;
        return PROTO_NONE;
    default: /* S_CRC_LO */
    {
        uint16_t got = (uint16_t)(((uint16_t)p->crc_hi << 8) | byte);
        uint16_t want = p->crc;
        proto_parser_reset(p);
        return got == want ? PROTO_FRAME : PROTO_ERR_CRC;
    }
    }
    p->crc = proto_crc16_update(p->crc, byte);
    return PROTO_NONE;
}

uint8_t proto_encode(const proto_frame_t *f, uint8_t *out)
{
    uint16_t crc;
    uint8_t i;
    uint8_t n = 0;
    if (f->len > PROTO_MAX_PAYLOAD) {
        return 0;
    }
    out[n++] = PROTO_SOF;
    out[n++] = f->dst;
    out[n++] = f->src;
    out[n++] = f->cmd;
    out[n++] = f->len;
    for (i = 0; i < f->len; i++) {
        out[n++] = f->payload[i];
    }
    crc = proto_crc16(out + 1, (uint8_t)(n - 1u));
    out[n++] = (uint8_t)(crc >> 8);
    out[n++] = (uint8_t)(crc & 0xFFu);
    return n;
}

void proto_put_i32(uint8_t *p, int32_t v)
{
    uint32_t u = (uint32_t)v;
    p[0] = (uint8_t)(u & 0xFFu);
    p[1] = (uint8_t)((u >> 8) & 0xFFu);
    p[2] = (uint8_t)((u >> 16) & 0xFFu);
    p[3] = (uint8_t)((u >> 24) & 0xFFu);
}

void proto_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

int32_t proto_get_i32(const uint8_t *p)
{
    uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
                 ((uint32_t)p[3] << 24);
    /* Two's complement conversion without implementation-defined behaviour. */
    if (u & 0x80000000u) {
        return -(int32_t)(~u) - 1;
    }
    return (int32_t)u;
}
