/*
 * sg_wire.h: the UDP wire format between a control loop and (virtual) hardware,
 * protocol versions 2 (one axis) and 3 (several axes, a gantry), in C99: its
 * constants and little-endian byte helpers. A program that includes it defines
 * SG_N_AXES (1 or 2; default 1) first: it then speaks version SG_WIRE_VERSION.
 * Written by servogantry next to the generated runner (sg_runner.c) and the virtual
 * stage (virtual_stage.c); do not edit (regenerate).
 *
 * The specification is the Python module servogantry.realtime.protocol: every packet
 * is one datagram, little-endian, fixed size, with a 4-byte header
 * magic "SG", version (u8), type (u8); a test checks these constants against it.
 */
#ifndef SERVOGANTRY_SG_WIRE_H
#define SERVOGANTRY_SG_WIRE_H

#include <stdint.h>
#include <string.h>

#if defined(__GNUC__)
#define SG_UNUSED __attribute__((unused))
#else
#define SG_UNUSED
#endif

/* header: magic, version, packet types */
#define SG_MAGIC "SG"
#define SG_MAGIC_0 'S'
#define SG_MAGIC_1 'G'
#define SG_VERSION 2
#define SG_HELLO 1    /* loop -> hw: start a session (seq u64 = 0) */
#define SG_COMMAND 2  /* loop -> hw: seq u64, t_send f64, u f64, flags u32 */
#define SG_POSITION 3 /* hw -> loop: seq u64, t_sample f64, position f64, u_applied f64, flags u32 */
#define SG_BYE 4      /* loop -> hw: end my session (seq u64 = 0) */
#define SG_REFUSE 5   /* hw -> loop: code u32, version u32, message 192 bytes */

/* version 3: COMMAND seq u64, t_send f64, flags u32, n_axes u32, u SG_MAX_AXES x f64;
 * POSITION seq u64, t_sample f64, flags u32, n_axes u32, position SG_MAX_AXES x f64,
 * u_applied SG_MAX_AXES x f64 (HELLO, BYE and REFUSE as in version 2) */
#define SG_VERSION_AXES 3
#define SG_MAX_AXES 2
#define SG_COMMAND_AXES_BYTES 44
#define SG_POSITION_AXES_BYTES 60

#ifndef SG_N_AXES
#define SG_N_AXES 1
#endif
#if SG_N_AXES == 1
#define SG_WIRE_VERSION SG_VERSION /* the version this program speaks */
#else
#define SG_WIRE_VERSION SG_VERSION_AXES
#endif

/* packet sizes [bytes] (BYE: that of HELLO) */
#define SG_HEADER_BYTES 4
#define SG_HELLO_BYTES 12
#define SG_COMMAND_BYTES 32
#define SG_POSITION_BYTES 40
#define SG_REFUSE_BYTES 204
#define SG_REFUSE_MESSAGE_BYTES 192

/* flags bit 0: amplifier enabled (POSITION) / enable requested (COMMAND) */
#define SG_FLAG_ENABLED 1u
/* flags bit 1: the hardware advances one sample per command (POSITION) / the command
 * answers position seq (COMMAND): lockstep, see the protocol module */
#define SG_FLAG_LOCKSTEP 2u

/* REFUSE code: another client holds the session; the packet was of another version;
 * lockstep and free-running do not match */
#define SG_REFUSE_BUSY 1u
#define SG_REFUSE_VERSION 2u
#define SG_REFUSE_MODE 3u
/* REFUSE code (version 3): the COMMAND's n_axes is not the hardware's */
#define SG_REFUSE_AXES 4u

/* ---- little-endian bytes ---------------------------------------------------------- */

/* the low `bytes` bytes of v, least significant first */
static SG_UNUSED void put_le(unsigned char *b, uint64_t v, int bytes)
{
    int i;
    for (i = 0; i < bytes; ++i) {
        b[i] = (unsigned char)(v >> (8 * i));
    }
}

/* `bytes` bytes, least significant first */
static SG_UNUSED uint64_t get_le(const unsigned char *b, int bytes)
{
    uint64_t v = 0;
    int i;
    for (i = bytes - 1; i >= 0; --i) {
        v = (v << 8) | b[i];
    }
    return v;
}

static SG_UNUSED void put_u32(unsigned char *b, uint32_t v)
{
    put_le(b, v, 4);
}

static SG_UNUSED void put_u64(unsigned char *b, uint64_t v)
{
    put_le(b, v, 8);
}

static SG_UNUSED void put_f64(unsigned char *b, double x)
{
    uint64_t v;
    memcpy(&v, &x, sizeof v);
    put_u64(b, v);
}

static SG_UNUSED uint32_t get_u32(const unsigned char *b)
{
    return (uint32_t)get_le(b, 4);
}

static SG_UNUSED uint64_t get_u64(const unsigned char *b)
{
    return get_le(b, 8);
}

static SG_UNUSED double get_f64(const unsigned char *b)
{
    uint64_t v = get_u64(b);
    double x;
    memcpy(&x, &v, sizeof x);
    return x;
}

/* ---- the header of a packet -------------------------------------------------------- */

/* magic, SG_WIRE_VERSION and `type` into b[0..4) */
static SG_UNUSED void put_header(unsigned char *b, int type)
{
    b[0] = SG_MAGIC_0;
    b[1] = SG_MAGIC_1;
    b[2] = SG_WIRE_VERSION;
    b[3] = (unsigned char)type;
}

/* whether the n bytes at b are long enough for a header and start with the magic */
static SG_UNUSED int has_magic(const unsigned char *b, long n)
{
    return n >= SG_HEADER_BYTES && b[0] == SG_MAGIC_0 && b[1] == SG_MAGIC_1;
}

#endif
