/*
 * sg_runner.c: the real-time runner of a generated controller (C99 + POSIX).
 * Copied by `servogantry codegen CONTROLLER --runner`; do not edit (regenerate).
 *
 * One program, two modes (docs/runner.md):
 *
 * - run (default): every period T = 1 / rate, clocked by the hardware's position
 *   packets (--sync hardware: each period runs when the packet after the one used
 *   last arrives) or by absolute deadlines r_k = t0 + k T of CLOCK_MONOTONIC
 *   (--sync clock: clock_nanosleep TIMER_ABSTIME, the newest packet read), run the
 *   controller and the safety supervisor of each axis on it
 *   (servogantry.realtime.loop.runner.control_sample), send the command(s), log the
 *   sample (UDP protocol of servogantry.realtime.protocol: version 2 for one axis, 3
 *   for SG_N_AXES = 2, a gantry). A gantry has one controller and one supervisor per
 *   axis, tied into one supervisor: a trip of either axis trips the other, and a
 *   contour error beyond SG_CONTOUR_MAX trips both (CONTOUR_ERROR). The timing is in
 *   sg_timing.h: a period without a new sample is stale (the controllers not stepped,
 *   their last outputs held through the supervisors, whose commands are re-sent), releases already past are skipped (no catch-up), a
 *   command held longer than one period plus --max-late trips OVERRUN, and a
 *   platform pre-check before the hardware is touched refuses a rate the machine
 *   does not hold (exit 5).
 *   At the end one JSON line of statistics goes to stdout. The log (--log) is
 *   streamed to disk in the runner log format (sg_runner_config.h, docs/runner.md):
 *   the loop puts each row into a preallocated ring (no I/O, no allocation, no
 *   lock), a writer thread appends the ring's rows to the file with write(2) every
 *   LOG_INTERVAL, so a run killed with SIGKILL leaves every block written so far.
 * - replay (--replay IN --out OUT): the controller and the supervisor on
 *   recorded inputs, without timing or network.
 *
 * Exit codes: 0 finished, 1 supervisor tripped, 130 interrupted (Ctrl-C),
 * 2 usage error, unreadable file or unreachable hardware, 5 refused by the pre-check.
 */
#define _GNU_SOURCE /* sched_setaffinity and CPU_SET (glibc); includes the POSIX 2008 API */

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/prctl.h> /* PR_SET_TIMERSLACK */
#endif

#include "sg_runner_config.h"
#include "sg_supervisor.h"
#include "sg_wire.h" /* UDP protocol v2/v3: constants, little-endian put_/get_ helpers */
#include "sg_timing.h" /* sync, stale policy, hold budget, platform pre-check */

/* ------------------------------------------------------------------ limits */

#define MAX_RATE 100000.0             /* Hz: the Python loop's MAX_RATE */
#define AFTER_TRIP 0.05               /* s of log kept after the safe state */
#define LEAD 0.02                     /* s from the start to the first release */
#define HELLO_INTERVAL 0.1            /* s between two HELLO while connecting */
#define RESEND_INTERVAL 0.05          /* s: lockstep, the command sent again (its answer lost) */

/* ------------------------------------------------------------------ errors */

static const char *g_program = SG_PROGRAM;

static void usage_error(const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, "%s: error: ", g_program);
    fprintf(stderr, fmt, a, b);
    fputc('\n', stderr);
    exit(2);
}

static void usage(void)
{
    printf("usage: %s [--hw udp://HOST:PORT] [--rate HZ] [--duration S] [--log FILE]\n",
           g_program);
    printf("       [--reference FILE] [--priority N] [--cpu N] [--lock-memory]\n");
    printf("       [--sync hardware|clock] [--stale hold] [--max-late S]\n");
    printf("       [--platform-check S] [--force-platform]\n");
    printf("       [--connect-timeout S] [--allow-remote] [--lockstep]\n");
    printf("   or: %s --replay INPUT --out OUTPUT\n\n", g_program);
    printf("Runs the %s controller (%s) and the safety supervisor at %g Hz against the\n",
           SG_CONTROLLER_NAME, SG_SCENARIO_NAME, SG_RATE);
    printf("hardware (UDP protocol v%d, %d axis/axes; default %s). See docs/runner.md.\n",
           SG_WIRE_VERSION, SG_N_AXES, SG_DEFAULT_HW);
}

/* ------------------------------------------------------------------ runner log format */
/*
 * Header: magic "SGRUNLOG" (8 bytes), version u32 (1), columns u32, name
 * bytes u32 (32), state u32, then each column name in 32 bytes (UTF-8,
 * NUL-padded); then the rows, each `columns` float64. Little-endian.
 * The state: TABLE_COMPLETE, the file size gives the rows (a table written
 * whole, or a streamed log closed at the normal end); TABLE_OPEN, a streamed
 * log not closed (rows unknown: the complete rows are read, a partial last
 * row is ignored).
 */
#define TABLE_MAGIC "SGRUNLOG"
#define TABLE_VERSION 1u
#define TABLE_NAME_BYTES 32u
#define TABLE_MAX_COLUMNS 64u
#define TABLE_HEADER_BYTES 24u
#define TABLE_STATE_OFFSET 20
#define TABLE_COMPLETE 0u
#define TABLE_OPEN 1u

typedef struct {
    unsigned columns;
    char names[TABLE_MAX_COLUMNS][TABLE_NAME_BYTES + 1];
    size_t rows;
    double *data; /* rows x columns */
} table;

/* The header of a table of `columns` (at most TABLE_MAX_COLUMNS) into `head`; its size. */
static size_t table_header(unsigned char *head, unsigned columns, const char *const *names,
                           unsigned state)
{
    unsigned c;
    memcpy(head, TABLE_MAGIC, 8);
    put_u32(head + 8, TABLE_VERSION);
    put_u32(head + 12, columns);
    put_u32(head + 16, TABLE_NAME_BYTES);
    put_u32(head + TABLE_STATE_OFFSET, state);
    for (c = 0; c < columns; c++) {
        unsigned char *name = head + TABLE_HEADER_BYTES + c * TABLE_NAME_BYTES;
        size_t len = strlen(names[c]);
        memset(name, 0, TABLE_NAME_BYTES);
        memcpy(name, names[c], len < TABLE_NAME_BYTES ? len : TABLE_NAME_BYTES);
    }
    return TABLE_HEADER_BYTES + columns * TABLE_NAME_BYTES;
}

static int table_write(const char *path, unsigned columns, const char *const *names,
                       const double *data, size_t rows)
{
    unsigned char head[TABLE_HEADER_BYTES + TABLE_MAX_COLUMNS * TABLE_NAME_BYTES];
    unsigned char cell[8];
    size_t i;
    FILE *f = fopen(path, "wb");
    if (f == NULL) return -1;
    fwrite(head, 1, table_header(head, columns, names, TABLE_COMPLETE), f);
    for (i = 0; i < rows * columns; i++) {
        put_f64(cell, data[i]);
        fwrite(cell, 1, sizeof cell, f);
    }
    if (fflush(f) != 0 || ferror(f)) {
        fclose(f);
        return -1;
    }
    return fclose(f) == 0 ? 0 : -1;
}

/* Read a table; on error print a message naming `what` and exit 2. */
static void table_read(const char *path, const char *what, table *t)
{
    unsigned char head[24];
    unsigned char name[TABLE_NAME_BYTES];
    unsigned char cell[8];
    long size;
    size_t row_bytes, header_bytes, i;
    unsigned c, d, state;
    struct stat st;
    FILE *f;
    /* a regular file only: /dev/zero, a FIFO or a folder is refused before it is opened */
    if (stat(path, &st) != 0) usage_error("%s %s: cannot open it", what, path);
    if (!S_ISREG(st.st_mode)) usage_error("%s %s: not a regular file", what, path);
    f = fopen(path, "rb");
    if (f == NULL) usage_error("%s %s: cannot open it", what, path);
    if (fread(head, 1, sizeof head, f) != sizeof head || memcmp(head, TABLE_MAGIC, 8) != 0)
        usage_error("%s %s: not a runner table (no SGRUNLOG header)", what, path);
    if (get_u32(head + 8) != TABLE_VERSION)
        usage_error("%s %s: runner table of another version (this program reads version 1 "
                    "only)", what, path);
    if (get_u32(head + 16) != TABLE_NAME_BYTES)
        usage_error("%s %s: the header's name size is not 32 bytes (a damaged header)", what,
                    path);
    t->columns = get_u32(head + 12);
    if (t->columns < 1 || t->columns > TABLE_MAX_COLUMNS)
        usage_error("%s %s: column count outside 1-64", what, path);
    state = get_u32(head + TABLE_STATE_OFFSET);
    if (state != TABLE_COMPLETE && state != TABLE_OPEN)
        usage_error("%s %s: unknown table state in the header (a damaged header)", what,
                    path);
    for (c = 0; c < t->columns; c++) {
        size_t len;
        if (fread(name, 1, sizeof name, f) != sizeof name)
            usage_error("%s %s: truncated header", what, path);
        memcpy(t->names[c], name, TABLE_NAME_BYTES);
        t->names[c][TABLE_NAME_BYTES] = '\0';
        len = strlen(t->names[c]);
        if (len == 0) usage_error("%s %s: a column has an empty name", what, path);
        for (; len < TABLE_NAME_BYTES; len++) /* NUL padding only after the name */
            if (name[len] != 0) usage_error("%s %s: a column name has a NUL inside", what, path);
        for (d = 0; d < c; d++)
            if (strcmp(t->names[d], t->names[c]) == 0) {
                fprintf(stderr, "%s: error: %s %s: column name %s given twice\n", g_program,
                        what, path, t->names[c]);
                exit(2);
            }
    }
    header_bytes = sizeof head + t->columns * TABLE_NAME_BYTES;
    if (fseek(f, 0L, SEEK_END) != 0 || (size = ftell(f)) < 0)
        usage_error("%s %s: cannot read it", what, path);
    row_bytes = 8u * t->columns;
    if ((size_t)size < header_bytes) usage_error("%s %s: truncated header", what, path);
    /* a log not closed (its run killed) may end inside its last row: that row is left out */
    if (state == TABLE_COMPLETE && ((size_t)size - header_bytes) % row_bytes != 0)
        usage_error("%s %s: ends in the middle of a row (truncated)", what, path);
    t->rows = ((size_t)size - header_bytes) / row_bytes;
    fseek(f, (long)header_bytes, SEEK_SET);
    t->data = malloc(t->rows * t->columns * sizeof(double) + sizeof(double));
    if (t->data == NULL) usage_error("%s %s: not enough memory to read it", what, path);
    for (i = 0; i < t->rows * t->columns; i++) {
        if (fread(cell, 1, sizeof cell, f) != sizeof cell)
            usage_error("%s %s: cannot read it", what, path);
        t->data[i] = get_f64(cell);
    }
    fclose(f);
}

static int table_column(const table *t, const char *name, int required, const char *what,
                        const char *path)
{
    unsigned c;
    for (c = 0; c < t->columns; c++)
        if (strcmp(t->names[c], name) == 0) return (int)c;
    if (required) {
        fprintf(stderr, "%s: error: %s %s: no column %s\n", g_program, what, path, name);
        exit(2);
    }
    return -1;
}

/* ------------------------------------------------------------------ options */

typedef struct {
    const char *hw;
    const char *log;
    const char *reference;
    const char *replay;
    const char *out;
    double rate;
    double duration;     /* NaN: the reference's */
    double connect_timeout;
    int priority;        /* 0: not asked */
    int cpu;             /* -1: not asked */
    int lock_memory;
    int allow_remote;
    int lockstep;        /* --lockstep: one sample per position packet, no release clock */
    sgt_options timing;  /* --sync, --stale, --max-late, --platform-check, --force-platform */
} options;

static double parse_number(const char *opt, const char *text, const char *range)
{
    char *end = NULL;
    double x;
    errno = 0;
    x = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(x)) {
        fprintf(stderr, "%s: error: %s = '%s': not a number (%s)\n", g_program, opt, text,
                range);
        exit(2);
    }
    return x;
}

static long parse_integer(const char *opt, const char *text, long lo, long hi, const char *what)
{
    char *end = NULL;
    long v;
    char range[96];
    errno = 0;
    v = strtol(text, &end, 10);
    sprintf(range, "must be an integer in %ld-%ld%s", lo, hi, what);
    if (end == text || *end != '\0' || errno == ERANGE || v < lo || v > hi) {
        fprintf(stderr, "%s: error: %s = '%s': %s\n", g_program, opt, text, range);
        exit(2);
    }
    return v;
}

static int known_option(const char *key)
{
    static const char *const with_value[] = {
        "--hw", "--log", "--reference", "--replay", "--out", "--rate", "--duration",
        "--connect-timeout", "--priority", "--cpu",
    };
    size_t i;
    for (i = 0; i < sizeof with_value / sizeof with_value[0]; i++)
        if (strcmp(key, with_value[i]) == 0) return 1;
    return sgt_value_option(key);
}

static void parse_options(int argc, char **argv, options *o)
{
    int i;
    o->hw = SG_DEFAULT_HW;
    o->log = NULL;
    o->reference = NULL;
    o->replay = NULL;
    o->out = NULL;
    o->rate = SG_RATE;
    o->duration = NAN;
    o->connect_timeout = 3.0;
    o->priority = 0;
    o->cpu = -1;
    o->lock_memory = 0;
    o->allow_remote = 0;
    o->lockstep = 0;
    sgt_defaults(&o->timing);
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = NULL;
        char key[64];
        const char *eq = strchr(a, '=');
        if (strncmp(a, "--", 2) != 0) usage_error("unexpected argument '%s'%s", a, " (see --help)");
        if (eq != NULL && (size_t)(eq - a) < sizeof key) {
            memcpy(key, a, (size_t)(eq - a));
            key[eq - a] = '\0';
            v = eq + 1;
        } else {
            strncpy(key, a, sizeof key - 1);
            key[sizeof key - 1] = '\0';
        }
        if (strcmp(key, "--help") == 0) {
            usage();
            exit(0);
        }
        if (strcmp(key, "--lock-memory") == 0) {
            o->lock_memory = 1;
            continue;
        }
        if (strcmp(key, "--allow-remote") == 0) {
            o->allow_remote = 1;
            continue;
        }
        if (strcmp(key, "--lockstep") == 0) {
            o->lockstep = 1;
            continue;
        }
        if (strcmp(key, "--force-platform") == 0) {
            o->timing.force_platform = 1;
            continue;
        }
        sgt_removed_option(key);
        if (!known_option(key)) usage_error("unknown option %s%s (see --help)", key, "");
        if (v == NULL) {
            if (i + 1 >= argc) usage_error("%s: needs a value%s", key, "");
            v = argv[++i];
        }
        if (sgt_parse(key, v, &o->timing)) {
            continue;
        } else if (strcmp(key, "--hw") == 0) {
            o->hw = v;
        } else if (strcmp(key, "--log") == 0) {
            o->log = v;
        } else if (strcmp(key, "--reference") == 0) {
            o->reference = v;
        } else if (strcmp(key, "--replay") == 0) {
            o->replay = v;
        } else if (strcmp(key, "--out") == 0) {
            o->out = v;
        } else if (strcmp(key, "--rate") == 0) {
            o->rate = parse_number(key, v, "must be in (0, 100000] Hz");
            if (!(o->rate > 0.0 && o->rate <= MAX_RATE))
                usage_error("--rate = '%s': must be a number in (0, 100000] Hz%s (the loop "
                            "cannot be scheduled faster than a period of 10 us)", v, "");
            if (fabs(o->rate - SG_RATE) > 1e-9 * SG_RATE) {
                fprintf(stderr, "%s: error: --rate = '%s': this runner was generated for %.17g "
                        "Hz (controller, supervisor and reference compiled for that period); "
                        "regenerate with servogantry codegen --runner --rate %s\n",
                        g_program, v, SG_RATE, v);
                exit(2);
            }
        } else if (strcmp(key, "--duration") == 0) {
            o->duration = parse_number(key, v, "must be > 0 s");
            if (!(o->duration > 0.0)) usage_error("--duration = '%s': must be a number > 0 s%s", v, "");
        } else if (strcmp(key, "--connect-timeout") == 0) {
            o->connect_timeout = parse_number(key, v, "must be in (0, 3600] s");
            if (!(o->connect_timeout > 0.0 && o->connect_timeout <= 3600.0))
                usage_error("--connect-timeout = '%s': must be a number in (0, 3600] s%s", v, "");
        } else if (strcmp(key, "--priority") == 0) {
            int lo = sched_get_priority_min(SCHED_FIFO), hi = sched_get_priority_max(SCHED_FIFO);
            o->priority = (int)parse_integer(key, v, lo, hi, " (SCHED_FIFO)");
        } else if (strcmp(key, "--cpu") == 0) {
            long ncpu = sysconf(_SC_NPROCESSORS_CONF);
            if (ncpu < 1) ncpu = 1;
            if (ncpu > CPU_SETSIZE) ncpu = CPU_SETSIZE;
            o->cpu = (int)parse_integer(key, v, 0, ncpu - 1, " (a CPU of this machine)");
        } else {
            usage_error("unknown option %s%s (see --help)", key, "");
        }
    }
    if ((o->replay == NULL) != (o->out == NULL))
        usage_error("--replay INPUT and --out OUTPUT go together%s%s", "", "");
}

/* ------------------------------------------------------------------ hardware address */

static void parse_hw(const char *url, int allow_remote, char *host, size_t host_size,
                     char *port, struct sockaddr_in *addr)
{
    const char *rest, *colon, *p;
    size_t host_len;
    long port_num;
    char *end = NULL;
    struct addrinfo hints, *res = NULL;
    int rc;
    uint32_t ip;
    if (strncmp(url, "udp://", 6) != 0)
        usage_error("--hw '%s': the scheme must be udp:// (e.g. udp://127.0.0.1:5555)%s", url, "");
    rest = url + 6;
    colon = strrchr(rest, ':');
    if (colon == NULL || colon == rest)
        usage_error("--hw '%s': give udp://HOST:PORT (e.g. udp://127.0.0.1:5555)%s", url, "");
    host_len = (size_t)(colon - rest);
    if (host_len >= host_size) usage_error("--hw '%s': host name too long%s", url, "");
    memcpy(host, rest, host_len);
    host[host_len] = '\0';
    for (p = host; *p; p++)
        if (*p == '/' || *p == '?' || *p == '#' || *p == '@' || *p == '[' || *p == ']')
            usage_error("--hw '%s': only udp://HOST:PORT with an IPv4 host%s", url, "");
    errno = 0;
    port_num = strtol(colon + 1, &end, 10);
    if (end == colon + 1 || errno == ERANGE || port_num < 1 || port_num > 65535 ||
        (*end != '\0' && strcmp(end, "/") != 0) || colon[1] == '-' || colon[1] == '+')
        usage_error("--hw '%s': give a port in 1-65535 (e.g. udp://127.0.0.1:5555)%s", url, "");
    sprintf(port, "%ld", port_num);
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    rc = getaddrinfo(host, port, &hints, &res);
    if (rc != 0 || res == NULL) {
        fprintf(stderr, "%s: error: --hw '%s': cannot resolve host '%s' (%s)\n", g_program, url,
                host, gai_strerror(rc));
        exit(2);
    }
    memcpy(addr, res->ai_addr, sizeof *addr);
    freeaddrinfo(res);
    ip = ntohl(addr->sin_addr.s_addr);
    if (ip == 0xFFFFFFFFu || (ip >> 28) == 14u) { /* 255.255.255.255, 224.0.0.0/4 */
        fprintf(stderr, "%s: error: --hw '%s': %s is a broadcast or multicast address: the "
                "protocol is a session with one stage, give its own (unicast) address\n",
                g_program, url, host);
        exit(2);
    }
    if (!allow_remote && (ip >> 24) != 127u) {
        fprintf(stderr, "%s: error: --hw '%s': %s is not a loopback address (127.0.0.0/8); the "
                "protocol has no authentication and this program drives an actuator: give "
                "--allow-remote to connect to it anyway\n", g_program, url, host);
        exit(2);
    }
}

/* ------------------------------------------------------------------ clock */

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void sleep_until_ns(int64_t t)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(t / 1000000000LL);
    ts.tv_nsec = (long)(t % 1000000000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

/* ------------------------------------------------------------------ UDP client (protocol v2/v3) */

#if SG_N_AXES == 1
#define RX_POSITION_BYTES SG_POSITION_BYTES /* v2 */
#define TX_COMMAND_BYTES SG_COMMAND_BYTES
#else
#define RX_POSITION_BYTES SG_POSITION_AXES_BYTES /* v3: n_axes = SG_N_AXES */
#define TX_COMMAND_BYTES SG_COMMAND_AXES_BYTES
#endif

typedef struct {
    double position[SG_N_AXES], sample_time, applied[SG_N_AXES];
    int64_t seq;
    uint32_t flags;
} measurement;

typedef struct {
    int fd;
    uint32_t flags;
    uint64_t cmd_seq;
    measurement last;
    int64_t first_seq;
    long received, stale_reads, out_of_order, malformed, send_errors, resent;
    unsigned char last_command[TX_COMMAND_BYTES]; /* lockstep: sent again if unanswered */
    char refusal[SG_REFUSE_MESSAGE_BYTES + 128];
} hardware;

static void hw_send(hardware *h, const unsigned char *packet, size_t n)
{
    if (send(h->fd, packet, n, 0) < 0) h->send_errors++;
}

static void hw_hello(hardware *h, int kind)
{
    unsigned char b[SG_HELLO_BYTES];
    put_header(b, kind);
    put_u64(b + 4, 0u);
    hw_send(h, b, sizeof b);
}

static void hw_other(hardware *h, const unsigned char *b, ssize_t n)
{
    h->malformed++;
    if (!has_magic(b, (long)n)) return;
    if (b[2] != SG_WIRE_VERSION) {
        sprintf(h->refusal, "it speaks protocol version %u, this client speaks version %d "
                "(%d axis/axes): %s", (unsigned)b[2], SG_WIRE_VERSION, SG_N_AXES,
                SG_N_AXES > 1 || b[2] == SG_VERSION_AXES
                    ? "a gantry runner needs a gantry stage and a single-axis one a single "
                      "axis (protocol 2 one axis, 3 a gantry)"
                    : "update one side");
        return;
    }
#if SG_N_AXES > 1
    if (b[3] == SG_POSITION && n == RX_POSITION_BYTES) {
        sprintf(h->refusal, "it serves %u axes, this runner drives %d",
                (unsigned)get_u32(b + 24), SG_N_AXES);
        return;
    }
#endif
    if (b[3] == SG_REFUSE && n == SG_REFUSE_BYTES) {
        memcpy(h->refusal, b + 12, SG_REFUSE_MESSAGE_BYTES);
        h->refusal[SG_REFUSE_MESSAGE_BYTES] = '\0';
    }
}

/* Whether the n bytes at b are a position packet of this runner's version and axes. */
static int is_position(const unsigned char *b, ssize_t n)
{
    if (n != RX_POSITION_BYTES || !has_magic(b, (long)n) || b[2] != SG_WIRE_VERSION ||
        b[3] != SG_POSITION)
        return 0;
#if SG_N_AXES > 1
    if (get_u32(b + 24) != (uint32_t)SG_N_AXES) return 0;
#endif
    return 1;
}

/* The fields of a position packet (is_position) into m. */
static void parse_position(measurement *m, const unsigned char *got)
{
#if SG_N_AXES == 1
    m->seq = (int64_t)get_u64(got + 4);
    m->sample_time = get_f64(got + 12);
    m->position[0] = get_f64(got + 20);
    m->applied[0] = get_f64(got + 28);
    m->flags = get_u32(got + 36);
#else
    int a;
    m->seq = (int64_t)get_u64(got + 4);
    m->sample_time = get_f64(got + 12);
    m->flags = get_u32(got + 20);
    for (a = 0; a < SG_N_AXES; a++) {
        m->position[a] = get_f64(got + 28 + 8 * a);
        m->applied[a] = get_f64(got + 28 + 8 * SG_MAX_AXES + 8 * a);
    }
#endif
}

/* Drain the socket; h->last is the newest position packet (by seq) seen so far. */
static const measurement *hw_read(hardware *h)
{
    unsigned char b[2048];
    unsigned char got[RX_POSITION_BYTES];
    int have = 0;
    int64_t best = h->last.seq;
    for (;;) {
        ssize_t n = recv(h->fd, b, sizeof b, 0);
        int64_t seq;
        if (n < 0) {
            if (errno == EINTR) continue;
            if (errno != EAGAIN && errno != EWOULDBLOCK) h->send_errors++; /* ICMP errors */
            break;
        }
        if (!is_position(b, n)) {
            hw_other(h, b, n);
            continue;
        }
        seq = (int64_t)get_u64(b + 4);
        if (seq <= best) {
            h->out_of_order++;
            continue;
        }
        best = seq;
        h->received++;
        memcpy(got, b, sizeof got);
        have = 1;
    }
    if (!have) {
        h->stale_reads++;
        return &h->last;
    }
    parse_position(&h->last, got);
    if (h->first_seq < 0) h->first_seq = h->last.seq;
    return &h->last;
}

/* sg_timing.h's reader: drain the socket; the seq of the newest position packet seen. */
static int64_t hw_newest(void *h)
{
    return hw_read((hardware *)h)->seq;
}

/* A command packet: u[a] [V] per axis. */
static void hw_command(hardware *h, const double *u)
{
    unsigned char b[TX_COMMAND_BYTES];
    put_header(b, SG_COMMAND);
    put_u64(b + 4, h->cmd_seq);
    put_f64(b + 12, (double)now_ns() * 1e-9);
#if SG_N_AXES == 1
    put_f64(b + 20, u[0]);
    put_u32(b + 28, h->flags);
#else
    {
        int a;
        put_u32(b + 20, h->flags);
        put_u32(b + 24, (uint32_t)SG_N_AXES);
        for (a = 0; a < SG_MAX_AXES; a++) put_f64(b + 28 + 8 * a, a < SG_N_AXES ? u[a] : 0.0);
    }
#endif
    hw_send(h, b, sizeof b);
    memcpy(h->last_command, b, sizeof b);
    h->cmd_seq++;
}

static const double ZERO_COMMAND[SG_N_AXES] = {0.0}; /* every axis 0 V */

static volatile sig_atomic_t g_sigint = 0;

static void on_sigint(int sig)
{
    (void)sig;
    if (g_sigint < 2) g_sigint++;
}

/* Lockstep: wait for position packet k (the answer to command k - 1, sent again every
 * RESEND_INTERVAL: UDP may lose either); 0, or -1 after `timeout` s, a REFUSE or a second
 * Ctrl-C. No release clock: the wall clock only bounds the wait. */
static int hw_wait_position(hardware *h, int64_t k, double timeout)
{
    int64_t now = now_ns();
    int64_t deadline = now + (int64_t)(timeout * 1e9);
    int64_t resend = now + (int64_t)(RESEND_INTERVAL * 1e9);
    while (h->last.seq < k) {
        struct pollfd p;
        now = now_ns();
        if (g_sigint >= 2 || now > deadline || h->refusal[0] != '\0') return -1;
        if (now >= resend && h->cmd_seq > 0) {
            hw_send(h, h->last_command, sizeof h->last_command);
            h->resent++;
            resend = now + (int64_t)(RESEND_INTERVAL * 1e9);
        }
        p.fd = h->fd;
        p.events = POLLIN;
        p.revents = 0;
        if (poll(&p, 1, 10) > 0) (void)hw_read(h);
    }
    return 0;
}


/* A non-blocking UDP socket connected to the hardware; nothing is sent (an argument
 * check: the OS refuses a broadcast address such as a subnet's x.x.x.255 here). */
static int hw_socket(const struct sockaddr_in *addr, const char *url)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0 || connect(fd, (const struct sockaddr *)addr, sizeof *addr) != 0 ||
        fcntl(fd, F_SETFL, fcntl(fd, F_GETFL, 0) | O_NONBLOCK) != 0) {
        int err = errno;
        if (err == EACCES || err == EPERM)
            fprintf(stderr, "%s: error: --hw '%s': the OS refuses to send to it (%s): a "
                    "broadcast address (255.255.255.255, or a subnet's such as x.x.x.255) or a "
                    "firewall rule; give the stage's own (unicast) address\n", g_program, url,
                    strerror(err));
        else
            fprintf(stderr, "%s: error: --hw '%s': cannot open a UDP socket (%s)\n", g_program,
                    url, strerror(err));
        exit(2);
    }
    return fd;
}

/* HELLO on the socket of hw_socket until the first position packet; exit 2 on failure. */
static void hw_open(hardware *h, int fd, const char *url, const char *port, double timeout,
                    int lockstep)
{
    int64_t deadline, next_hello = 0;
    int a;
    memset(h, 0, sizeof *h);
    for (a = 0; a < SG_N_AXES; a++) h->last.position[a] = h->last.applied[a] = NAN;
    h->last.sample_time = NAN;
    h->last.seq = -1;
    h->first_seq = -1;
    h->fd = fd;
    deadline = now_ns() + (int64_t)(timeout * 1e9);
    while (h->last.seq < 0) {
        int64_t now = now_ns();
        if (g_sigint) {
            hw_hello(h, SG_BYE);
            fprintf(stderr, "%s: interrupted while connecting to %s\n", g_program, url);
            exit(130);
        }
        if (now > deadline) {
            fprintf(stderr, "%s: error: no position packet from %s within %g s: is "
                    "`servogantry virtual-hw --port %s` (or your hardware) running?\n",
                    g_program, url, timeout, port);
            exit(2);
        }
        if (now >= next_hello) {
            hw_hello(h, SG_HELLO);
            next_hello = now + (int64_t)(HELLO_INTERVAL * 1e9);
        }
        sleep_until_ns(now + 5000000LL);
        hw_read(h);
        if (h->refusal[0] != '\0') {
            fprintf(stderr, "%s: error: %s refused the session: %s\n", g_program, url,
                    h->refusal);
            close(h->fd);
            exit(2);
        }
    }
    if (((h->last.flags & SG_FLAG_LOCKSTEP) != 0) != (lockstep != 0)) {
        hw_hello(h, SG_BYE);
        if (lockstep)
            fprintf(stderr, "%s: error: --lockstep: %s is not in lockstep (it samples on its "
                    "own clock): start it with `servogantry virtual-hw --lockstep`\n",
                    g_program, url);
        else
            fprintf(stderr, "%s: error: %s is in lockstep (it advances one sample per "
                    "command): run with --lockstep\n", g_program, url);
        close(h->fd);
        exit(2);
    }
}

/* Amplifier on, command zero; the packet counters start here. In lockstep no command
 * (each one advances the stage a sample): the first one is sample 0's, from position 0. */
static void hw_enable(hardware *h, int lockstep)
{
    hw_read(h);
    h->first_seq = lockstep ? h->last.seq : h->last.seq + 1;
    h->received = h->stale_reads = h->out_of_order = h->malformed = h->send_errors = 0;
    h->resent = 0;
    if (lockstep) h->received = 1; /* position 0, sample 0's */
    h->flags = SG_FLAG_ENABLED | (lockstep ? SG_FLAG_LOCKSTEP : 0u);
    if (!lockstep) hw_command(h, ZERO_COMMAND);
}

/* Amplifier off (sent three times: UDP may lose one), BYE, close. */
static void hw_close(hardware *h)
{
    int i;
    h->flags &= SG_FLAG_LOCKSTEP; /* the amplifier off, the mode kept */
    for (i = 0; i < 3; i++) hw_command(h, ZERO_COMMAND);
    hw_hello(h, SG_BYE);
    close(h->fd);
}

/* ------------------------------------------------------------------ one sample */

typedef struct {
    SG_CTRL_PARAMS cp;
    SG_CTRL_STATE cs;
    sgsup_params sp;
    sgsup_state ss;
} loop_state;

/* Each axis' controller and supervisor parameters (sg_runner_config.h): axis 0's are
 * the controller's and the supervisor's defaults; a gantry's y axis has its own nominal
 * model (the same controller code) and limits. */
static const SG_CTRL_PARAMS CTRL_PARAMS[SG_N_AXES] = SG_CTRL_PARAMS_INITS;
static const sgsup_params SUP_PARAMS[SG_N_AXES] = SG_SUP_PARAMS_INITS;

static void loop_state_init(loop_state *L, int axis)
{
    L->sp = SUP_PARAMS[axis];
    L->cp = CTRL_PARAMS[axis];
#if SG_CTRL_FILTERED
    /* filtered_control_sample: the command filter chain's last clip is the supervisor's clamp */
    L->cp.u_max = L->sp.u_max;
#else
    /* control_sample passes the controller's raw output to the supervisor: no clip here */
    L->cp.u_max = INFINITY;
#endif
    SG_CTRL_INIT(&L->cs, &L->cp);
    sgsup_init(&L->ss);
}

/* servogantry.realtime.loop.kernels.control_sample (filtered_control_sample with a command
 * filter chain, which the controller's step runs): the controller (skipped while tripped or
 * for a non-finite position), then the supervisor; returns the command [V]. */
static double control_sample(loop_state *L, double y, double yd, double yd_dot, double yd_ddot,
                             double t, double t_y, double u_applied, double *uc, double *v)
{
    *uc = 0.0;
    *v = SG_CTRL_VELOCITY(L->cs);
    if (L->ss.tripped == 0.0 && isfinite(y)) {
        *uc = SG_CTRL_STEP(&L->cs, &L->cp, y, yd, yd_dot, yd_ddot);
        *v = L->cs.v;
    }
    return sgsup_step(&L->sp, &L->ss, t, y, t_y, yd, *uc, u_applied);
}

/* One axis' sample: its measurement, reference and what the loop computed from them. */
typedef struct {
    double y, applied, yd, yd_dot, yd_ddot; /* in: [m], [V], [m], [m/s], [m/s^2] */
    double uc, v, u, e;                     /* out: [V], [m/s], [V], y - yd [m] */
} axis_sample;

/* control_sample of axis a on its sample */
static void axis_control(loop_state *L, axis_sample *S, double t, double t_y)
{
    S->u = control_sample(L, S->y, S->yd, S->yd_dot, S->yd_ddot, t, t_y, S->applied, &S->uc,
                          &S->v);
    S->e = S->y - S->yd;
}

/* Before the step on a sample `periods` > 1 control periods after the last fresh one (a stall):
 * the low-pass estimator's last position moved so that its backward difference spans the gap,
 * not one period (servogantry.controllers.velocity.bridge_gap). */
static void bridge_gap(loop_state *L, double y, double periods)
{
    if (L->cp.velocity.method == 0.0 && L->cs.velocity.started != 0.0 && periods > 1.0 &&
        isfinite(y))
        L->cs.velocity.y_prev = y - (y - L->cs.velocity.y_prev) / periods;
}

/* Control periods between the sample time t_y [s] and the last fresh one t_last [s], rounded
 * (1 without a last one; servogantry.controllers.velocity.gap_periods). */
static double gap_periods(double t_y, double t_last, double T)
{
    double k;
    if (!isfinite(t_y) || !isfinite(t_last)) return 1.0;
    k = floor((t_y - t_last) / T + 0.5);
    return k > 1.0 ? k : 1.0;
}

/* Latch a trip on every axis (the first latch of each counts). */
static void trip_all(loop_state *L, int reason, double t)
{
    int a;
    for (a = 0; a < SG_N_AXES; a++) (void)sgsup_trip(&L[a].sp, &L[a].ss, reason, t);
}

/* The first tripped axis, -1 while none is. */
static int tripped_axis(const loop_state *L)
{
    int a;
    for (a = 0; a < SG_N_AXES; a++)
        if (L[a].ss.tripped != 0.0) return a;
    return -1;
}

static int all_safe(const loop_state *L)
{
    int a;
    for (a = 0; a < SG_N_AXES; a++)
        if (L[a].ss.safe == 0.0) return 0;
    return 1;
}

#if SG_N_AXES > 1
/* The gantry's one supervisor, before the axes' steps: an axis tripped (at the previous
 * sample) trips the others with its reason and time; a contour error of the measured point
 * beyond SG_CONTOUR_MAX [m] trips every axis (CONTOUR_ERROR) at t. Returns the contour
 * error [m] (SG_CONTOUR_ERROR of sg_runner_config.h: the path's distance function). */
static double gantry_supervise(loop_state *L, const axis_sample *S, double t, int *trip_axis)
{
    double c = SG_CONTOUR_ERROR(S[0].y, S[1].y);
    int lead = tripped_axis(L);
    if (lead >= 0) {
        trip_all(L, (int)L[lead].ss.reason, L[lead].ss.trip_time);
    } else if (c > SG_CONTOUR_MAX) {
        trip_all(L, SG_REASON_CONTOUR_ERROR, t);
        *trip_axis = SG_N_AXES; /* all of them */
    }
    return c;
}
#endif

/* ------------------------------------------------------------------ statistics */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* numpy.percentile (linear) of x[0..n), sorted in place. */
static double percentile(double *x, size_t n, double q)
{
    double pos, frac;
    size_t i;
    if (n == 0) return NAN;
    pos = q / 100.0 * (double)(n - 1);
    i = (size_t)pos;
    frac = pos - (double)i;
    if (i + 1 >= n) return x[n - 1];
    return x[i] + (x[i + 1] - x[i]) * frac;
}

static void json_number(FILE *f, const char *key, double x, int comma)
{
    if (isfinite(x))
        fprintf(f, "\"%s\": %.17g", key, x);
    else
        fprintf(f, "\"%s\": null", key);
    if (comma) fputs(", ", f);
}

static void json_string(FILE *f, const char *key, const char *s, int comma)
{
    fprintf(f, "\"%s\": ", key);
    if (s == NULL) {
        fputs("null", f);
    } else {
        fputc('"', f);
        for (; *s; s++) {
            unsigned char c = (unsigned char)*s;
            if (c == '"' || c == '\\')
                fprintf(f, "\\%c", c);
            else if (c < 0x20)
                fprintf(f, "\\u%04x", c);
            else
                fputc(c, f);
        }
        fputc('"', f);
    }
    if (comma) fputs(", ", f);
}

/* ------------------------------------------------------------------ output files */

/* Exit 2 naming `what` unless `path` can be written at the end: checked before the table
 * is read or the hardware touched. An existing file is opened for writing (not changed); a
 * new one is created and removed again. */
static void check_writable(const char *what, const char *path)
{
    struct stat st;
    int fd;
    if (stat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode)) usage_error("%s %s: is a folder (a file is wanted)", what, path);
        if (!S_ISREG(st.st_mode) && !S_ISCHR(st.st_mode))
            usage_error("%s %s: is not a regular file", what, path);
        fd = open(path, O_WRONLY | O_NONBLOCK);
        if (fd >= 0) {
            close(fd);
            return;
        }
    } else if (errno == ENOENT) {
        fd = open(path, O_WRONLY | O_CREAT | O_EXCL, 0644);
        if (fd >= 0) {
            close(fd);
            unlink(path);
            return;
        }
    }
    fprintf(stderr, "%s: error: %s %s: cannot write it (%s)\n", g_program, what, path,
            strerror(errno));
    exit(2);
}

/* ------------------------------------------------------------------ replay */

static const char *const REPLAY_OUT[] = {
    "controller_command", "velocity_estimate", "command", "tripped", "trip_reason",
    "trip_time", "safe",
};
#define REPLAY_OUT_COLUMNS 7

static int replay(const options *o)
{
    table in;
    loop_state L;
    double *out;
    size_t i, m;
    int c_t, c_y, c_ty, c_yd, c_v, c_a, c_app, c_req, c_req_t, c_fresh;
    double held[2]; /* controller_command, velocity_estimate of the last step */
    double last_ty = -INFINITY, T = 1.0 / SG_RATE; /* the last fresh row's sample time [s] */
    const char *what = "--replay";
    if (SG_N_AXES > 1)
        usage_error("--replay: a single-axis runner's mode (this one drives %s axes)%s", "2",
                    "");
    check_writable("--out", o->out);
    table_read(o->replay, what, &in);
    c_t = table_column(&in, "time", 1, what, o->replay);
    c_y = table_column(&in, "position", 1, what, o->replay);
    c_ty = table_column(&in, "sample_time", 1, what, o->replay);
    c_yd = table_column(&in, "reference", 1, what, o->replay);
    c_v = table_column(&in, "reference_velocity", 1, what, o->replay);
    c_a = table_column(&in, "reference_acceleration", 1, what, o->replay);
    c_app = table_column(&in, "applied_command", 1, what, o->replay);
    c_req = table_column(&in, "trip_request", 0, what, o->replay);
    c_req_t = table_column(&in, "trip_request_time", 0, what, o->replay);
    c_fresh = table_column(&in, "fresh", 0, what, o->replay); /* 0: a stale period, held */
    m = in.columns;
    out = malloc((in.rows + 1) * REPLAY_OUT_COLUMNS * sizeof(double));
    if (out == NULL) usage_error("--replay %s: not enough memory%s", o->replay, "");
    loop_state_init(&L, 0);
    held[0] = 0.0;
    held[1] = SG_CTRL_VELOCITY(L.cs);
    for (i = 0; i < in.rows; i++) {
        const double *r = in.data + i * m;
        double uc, v, u;
        double *w = out + i * REPLAY_OUT_COLUMNS;
        if (c_req >= 0 && r[c_req] > 0.0) /* a trip from outside (Ctrl-C, overrun) */
            (void)sgsup_trip(&L.sp, &L.ss, (int)r[c_req], c_req_t >= 0 ? r[c_req_t] : r[c_t]);
        if (c_fresh >= 0 && r[c_fresh] == 0.0) { /* --stale hold: the supervisor alone */
            uc = held[0];
            v = held[1];
            u = sgsup_step(&L.sp, &L.ss, r[c_t], r[c_y], r[c_ty], r[c_yd], uc, r[c_app]);
        } else {
            if (r[c_ty] - last_ty > 1.5 * T) /* after a gap, as the loop does */
                bridge_gap(&L, r[c_y], gap_periods(r[c_ty], last_ty, T));
            last_ty = r[c_ty];
            u = control_sample(&L, r[c_y], r[c_yd], r[c_v], r[c_a], r[c_t], r[c_ty], r[c_app],
                               &uc, &v);
            held[0] = uc;
            held[1] = v;
        }
        w[0] = uc;
        w[1] = v;
        w[2] = u;
        w[3] = L.ss.tripped;
        w[4] = L.ss.reason;
        w[5] = L.ss.tripped != 0.0 ? L.ss.trip_time : NAN;
        w[6] = L.ss.safe;
    }
    if (table_write(o->out, REPLAY_OUT_COLUMNS, REPLAY_OUT, out, in.rows) != 0)
        usage_error("--out %s: cannot write it (%s)", o->out, strerror(errno));
    free(out);
    free(in.data);
    return 0;
}

/* ------------------------------------------------------------------ the loop */

static const char *const LOG_NAMES[] = SG_LOG_COLUMN_NAMES;
enum {
    L_SEQ, L_TICK, L_TIME, L_JITTER, L_COMPUTE, L_POSITION, L_SAMPLE_TIME, L_HW_SEQ, L_FRESH,
    L_REF, L_REF_V, L_REF_A, L_ERROR, L_VELOCITY, L_UC, L_U, L_APPLIED, L_TRIPPED, L_REASON,
    L_AXIS_END
};
/* A gantry's log: axis 0's columns where a single axis has them, each further axis' nine
 * after L_AXIS_END (position, reference, its velocity and acceleration, error, velocity
 * estimate, controller command, command, applied command), then contour_error. */
#define L_PER_AXIS 9
#define L_COLUMNS (L_AXIS_END + L_PER_AXIS * (SG_N_AXES - 1) + (SG_N_AXES > 1 ? 1 : 0))
#define L_CONTOUR (L_COLUMNS - 1) /* SG_N_AXES > 1 */
typedef char log_columns_match[(sizeof LOG_NAMES / sizeof LOG_NAMES[0]) == L_COLUMNS ? 1 : -1];

/* Axis a's columns of a log row. */
static void log_axis(double *row, int a, const axis_sample *S)
{
    static const int first[L_PER_AXIS] = {
        L_POSITION, L_REF, L_REF_V, L_REF_A, L_ERROR, L_VELOCITY, L_UC, L_U, L_APPLIED,
    };
    const double values[L_PER_AXIS] = {
        S->y, S->yd, S->yd_dot, S->yd_ddot, S->e, S->v, S->uc, S->u, S->applied,
    };
    int j;
    for (j = 0; j < L_PER_AXIS; j++)
        row[a == 0 ? first[j] : L_AXIS_END + L_PER_AXIS * (a - 1) + j] = values[j];
}

/* Running sums of a tracking measure: rms and max over the samples counted. */
typedef struct {
    double sq, max;
    size_t n;
} error_sum;

static void error_add(error_sum *E, double e)
{
    if (!isfinite(e)) return;
    E->sq += e * e;
    E->n++;
    if (fabs(e) > E->max) E->max = fabs(e);
}

static double error_rms(const error_sum *E)
{
    return E->n ? sqrt(E->sq / (double)E->n) : NAN;
}

/* A healthy sample's errors: each axis' |y - yd|, the error vector's length |p - p_ref|
 * and the contour error (NaN with one axis: not counted). */
static void tracking_add(error_sum *E, error_sum *E_all, error_sum *E_contour,
                         const axis_sample *S, double contour)
{
    double e_sq = 0.0;
    int a;
    for (a = 0; a < SG_N_AXES; a++) {
        error_add(&E[a], S[a].e);
        e_sq += S[a].e * S[a].e;
    }
    error_add(E_all, sqrt(e_sq));
    error_add(E_contour, contour);
}

/* The gantry's trip state in a log row: that of the axis tripped first (one axis: its). */
static void log_trip(double *row, const loop_state *L)
{
    int lead = tripped_axis(L);
    const loop_state *G = &L[lead >= 0 ? lead : 0];
    row[L_TRIPPED] = G->ss.tripped;
    row[L_REASON] = G->ss.reason;
}

/* ------------------------------------------------------------------ the streamed log */
/*
 * The loop (the one producer) copies each row into a ring of preallocated slots
 * and publishes it by advancing `head` (a release store); the writer thread (the
 * one consumer) takes the rows up to `head` (an acquire load), converts them to
 * little-endian in blocks of at most block_rows and appends each block to the
 * file with write(2), then frees their slots by advancing `tail`. No lock, no
 * I/O and no allocation in the loop: a row finding the ring full is dropped and
 * counted (log_dropped), the loop never waits. The file's header says
 * TABLE_OPEN until the normal end, which writes the last rows and then
 * TABLE_COMPLETE: a log left TABLE_OPEN is that of a run that did not end (kill
 * -9, a crash), every block written before it readable.
 */
#define LOG_INTERVAL 0.02       /* s between two drains of the ring (at most 0.05 s) */
#define LOG_BLOCK_SECONDS 0.05  /* s of samples at most in one write(2) */
#define LOG_RING_SECONDS 1.0    /* s of samples the ring holds: the writer's slack */
#define LOG_ROW_BYTES (8u * L_COLUMNS)

enum { LOG_WAIT, LOG_RUN, LOG_STOP };

typedef struct {
    double *slots;          /* n_slots x L_COLUMNS */
    unsigned char *block;   /* block_rows rows, little-endian: what one write(2) takes */
    size_t n_slots;         /* a power of two */
    size_t block_rows;
    size_t head;            /* rows published by the loop (written by the loop only) */
    size_t tail;            /* rows taken by the writer (written by the writer only) */
    size_t dropped;         /* rows the loop found no free slot for (loop only) */
    size_t written;         /* rows in the file (writer; read after the join) */
    int fd;
    int command;            /* LOG_WAIT, LOG_RUN, LOG_STOP (main thread -> writer) */
    int error;              /* errno of the first failed write (writer; read after the join) */
    pthread_t thread;
} log_stream;

/* write(2) all of it (a short write continued, EINTR retried); 0 or -1 with errno. */
static int write_all(int fd, const unsigned char *p, size_t n)
{
    while (n > 0) {
        ssize_t k = write(fd, p, n);
        if (k < 0) {
            if (errno == EINTR) continue;
            return -1;
        }
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

/* Writer: append the published rows to the file, a block per write(2). */
static void log_drain(log_stream *s)
{
    size_t head = __atomic_load_n(&s->head, __ATOMIC_ACQUIRE);
    size_t tail = s->tail;
    while (tail != head) {
        size_t k, n = head - tail;
        unsigned c;
        unsigned char *p = s->block;
        if (n > s->block_rows) n = s->block_rows;
        for (k = 0; k < n; k++) {
            const double *row = s->slots + ((tail + k) & (s->n_slots - 1)) * L_COLUMNS;
            for (c = 0; c < L_COLUMNS; c++, p += 8) put_f64(p, row[c]);
        }
        tail += n;
        __atomic_store_n(&s->tail, tail, __ATOMIC_RELEASE); /* copied: the slots are free */
        if (s->error == 0) {
            if (write_all(s->fd, s->block, (size_t)(p - s->block)) != 0)
                s->error = errno ? errno : EIO;
            else
                s->written += n;
        }
    }
}

static void *log_writer(void *arg)
{
    log_stream *s = arg;
    struct timespec pause;
    pause.tv_sec = 0;
    pause.tv_nsec = (long)(LOG_INTERVAL * 1e9);
    for (;;) {
        int command = __atomic_load_n(&s->command, __ATOMIC_ACQUIRE);
        if (command != LOG_WAIT) log_drain(s); /* after LOG_STOP: the last rows too */
        if (command == LOG_STOP) return NULL;
        nanosleep(&pause, NULL);
    }
}

/* The ring (touched: no page fault in the loop) and the writer thread, waiting for the file;
 * started before the real-time settings, so that it keeps the normal scheduling and CPUs. */
static void log_start(log_stream *s, size_t samples)
{
    sigset_t all, old;
    size_t want = (size_t)ceil(SG_RATE * LOG_RING_SECONDS);
    s->block_rows = (size_t)ceil(SG_RATE * LOG_BLOCK_SECONDS);
    if (want > samples) want = samples;
    for (s->n_slots = 1; s->n_slots < want; s->n_slots *= 2) {
    }
    s->slots = malloc(s->n_slots * LOG_ROW_BYTES);
    s->block = malloc(s->block_rows * LOG_ROW_BYTES);
    if (s->slots == NULL || s->block == NULL)
        usage_error("--log: not enough memory for its ring%s%s", "", "");
    memset(s->slots, 0, s->n_slots * LOG_ROW_BYTES);
    memset(s->block, 0, s->block_rows * LOG_ROW_BYTES);
    s->head = s->tail = s->dropped = s->written = 0;
    s->fd = -1;
    s->command = LOG_WAIT;
    s->error = 0;
    sigfillset(&all); /* signals go to the loop's thread, not the writer */
    pthread_sigmask(SIG_BLOCK, &all, &old);
    errno = pthread_create(&s->thread, NULL, log_writer, s);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (errno != 0) usage_error("--log: cannot start its writer thread (%s)%s", strerror(errno), "");
}

/* Create the file and write its header (TABLE_OPEN), then let the writer go; -1 on error. */
static int log_open(log_stream *s, const char *path)
{
    unsigned char head[TABLE_HEADER_BYTES + L_COLUMNS * TABLE_NAME_BYTES];
    size_t n = table_header(head, L_COLUMNS, LOG_NAMES, TABLE_OPEN);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return -1;
    if (write_all(fd, head, n) != 0) {
        int err = errno;
        close(fd);
        errno = err;
        return -1;
    }
    s->fd = fd;
    __atomic_store_n(&s->command, LOG_RUN, __ATOMIC_RELEASE); /* s->fd published with it */
    return 0;
}

/* The loop: the row into a free slot, published; no free slot: dropped and counted. */
static void log_push(log_stream *s, const double *row)
{
    size_t head = __atomic_load_n(&s->head, __ATOMIC_RELAXED); /* its own */
    if (head - __atomic_load_n(&s->tail, __ATOMIC_ACQUIRE) >= s->n_slots) {
        s->dropped++;
        return;
    }
    memcpy(s->slots + (head & (s->n_slots - 1)) * L_COLUMNS, row, LOG_ROW_BYTES);
    __atomic_store_n(&s->head, head + 1, __ATOMIC_RELEASE);
}

/* After the loop: the writer writes the last rows and ends; then the header says
 * TABLE_COMPLETE (the log closed). 0, or -1 with errno (the rows written stay). */
static int log_finish(log_stream *s)
{
    unsigned char state[4];
    __atomic_store_n(&s->command, LOG_STOP, __ATOMIC_RELEASE);
    pthread_join(s->thread, NULL);
    free(s->slots);
    free(s->block);
    if (s->error != 0) {
        close(s->fd);
        errno = s->error;
        return -1;
    }
    put_u32(state, TABLE_COMPLETE);
    if (pwrite(s->fd, state, sizeof state, TABLE_STATE_OFFSET) != (ssize_t)sizeof state) {
        int err = errno;
        close(s->fd);
        errno = err;
        return -1;
    }
    return close(s->fd) == 0 ? 0 : -1;
}

static void reference_path(const char *argv0, char *buf, size_t size)
{
    const char *slash = strrchr(argv0, '/');
    size_t dir = slash ? (size_t)(slash - argv0) + 1 : 0;
    if (dir + strlen(SG_REFERENCE_FILE) + 1 > size) dir = 0;
    memcpy(buf, argv0, dir);
    strcpy(buf + dir, SG_REFERENCE_FILE);
}

static void realtime_setup(const options *o, char *applied, size_t size)
{
    applied[0] = '\0';
#ifdef PR_SET_TIMERSLACK
    /* wake at the deadline, not up to 50 us after it (the default timer slack) */
    (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
#endif
    if (o->priority > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = o->priority;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
            fprintf(stderr, "warning: --priority %d: the OS refused SCHED_FIFO (%s%s); running "
                    "without it\n", o->priority, strerror(errno),
                    errno == EPERM ? ": needs root or CAP_SYS_NICE" : "");
        else
            snprintf(applied + strlen(applied), size - strlen(applied),
                     "%sSCHED_FIFO priority %d", applied[0] ? ", " : "", o->priority);
    }
    if (o->cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(o->cpu, &set);
        if (sched_setaffinity(0, sizeof set, &set) != 0)
            fprintf(stderr, "warning: --cpu %d: the OS refused the CPU affinity (%s); running "
                    "without it\n", o->cpu, strerror(errno));
        else
            snprintf(applied + strlen(applied), size - strlen(applied), "%spinned to CPU %d",
                     applied[0] ? ", " : "", o->cpu);
    }
    if (o->lock_memory) {
        if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
            fprintf(stderr, "warning: --lock-memory: the OS refused mlockall (%s%s); running "
                    "without it\n", strerror(errno),
                    errno == EPERM ? ": needs root or CAP_IPC_LOCK"
                    : errno == ENOMEM ? ": RLIMIT_MEMLOCK too small (ulimit -l)" : "");
        else
            snprintf(applied + strlen(applied), size - strlen(applied), "%smemory locked",
                     applied[0] ? ", " : "");
    }
}

int main(int argc, char **argv)
{
    options o;
    table ref;
    char ref_buf[4096], host[256], port[16], applied[256];
    struct sockaddr_in addr;
    hardware h;
    loop_state L[SG_N_AXES];
    axis_sample S[SG_N_AXES];
    error_sum E[SG_N_AXES], E_all, E_contour;
    static const char *const REF_NAMES[SG_N_AXES][3] = SG_REF_COLUMN_NAMES;
    struct sigaction sa;
    int c_ref[SG_N_AXES][3], fd, a, trip_axis = -1;
    size_t n, seq = 0, tick = 0, last_tick = 0, misses = 0, skipped = 0, streak = 0,
           longest = 0;
    double *jitter, *compute;
    double row[L_COLUMNS], u_out[SG_N_AXES];
    log_stream logs;
    double T = 1.0 / SG_RATE, end_at = INFINITY, last_ty = -INFINITY;
    sgt_state tm;
    int64_t t0;
    int status_tripped, stop, code, lockstep_lost = 0;
    int64_t lockstep_start = 0, lockstep_last = 0;
    const char *status;
    double j50, j99, jmax, c50, c99, cmax, rate_achieved = NAN, span, first;
    long lost;

    parse_options(argc, argv, &o);
    if (o.replay != NULL) return replay(&o);

    /* the reference, sampled at the runner's rate by the generator */
    if (o.reference == NULL) {
        reference_path(argv[0], ref_buf, sizeof ref_buf);
        o.reference = ref_buf;
    }
    table_read(o.reference, "--reference", &ref);
    for (a = 0; a < SG_N_AXES; a++) {
        int j;
        for (j = 0; j < 3; j++)
            c_ref[a][j] = table_column(&ref, REF_NAMES[a][j], 1, "--reference", o.reference);
    }
    if (ref.rows < 1) usage_error("--reference %s: no rows%s", o.reference, "");
    n = ref.rows;
    if (!isnan(o.duration)) {
        double want = floor(o.duration * SG_RATE + 0.5);
        if (want < 1.0) usage_error("--duration: shorter than one period 1/rate%s%s", "", "");
        if (want > (double)ref.rows) {
            fprintf(stderr, "%s: error: --duration = %g s: the reference %s holds %g s (%lu "
                    "samples at %g Hz); regenerate with a longer --duration\n", g_program,
                    o.duration, o.reference, (double)ref.rows * T, (unsigned long)ref.rows,
                    SG_RATE);
            exit(2);
        }
        n = (size_t)want;
    }
    parse_hw(o.hw, o.allow_remote, host, sizeof host, port, &addr);
    /* every argument checked before the hardware is touched: --log too (created once the
     * hardware answers) */
    if (o.log != NULL) check_writable("--log", o.log);
    fd = hw_socket(&addr, o.hw); /* connect(2) sends nothing */

    /* every buffer before the loop, touched (no page fault mid-run) */
    jitter = malloc(n * sizeof(double));
    compute = malloc(n * sizeof(double));
    if (jitter == NULL || compute == NULL)
        usage_error("--duration: not enough memory for the statistics of the run%s%s", "", "");
    memset(jitter, 0, n * sizeof(double));
    memset(compute, 0, n * sizeof(double));

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sigint;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    memset(&logs, 0, sizeof logs);
    if (o.log != NULL) log_start(&logs, n); /* before the real-time settings */

    /* before connecting: a refusal must not hold the hardware's session */
    realtime_setup(&o, applied, sizeof applied);
    if (applied[0]) fprintf(stderr, "%s: %s\n", g_program, applied);
    sgt_init(&tm, &o.timing, o.lockstep);
    sgt_platform_check(&tm); /* at the real-time settings, before the hardware is touched */
    sgt_refuse_unless_held(&tm);

    hw_open(&h, fd, o.hw, port, o.connect_timeout, o.lockstep);
    if (o.log != NULL && log_open(&logs, o.log) != 0) {
        fprintf(stderr, "%s: error: --log %s: cannot write it (%s)\n", g_program, o.log,
                strerror(errno));
        hw_close(&h); /* BYE: the session is not held */
        exit(2);
    }
    for (a = 0; a < SG_N_AXES; a++) loop_state_init(&L[a], a);
    memset(E, 0, sizeof E);
    memset(&E_all, 0, sizeof E_all);
    memset(&E_contour, 0, sizeof E_contour);
    fprintf(stderr, "%s: running %s with %s at %g Hz%s for %g s against %s (Ctrl-C stops)\n",
            g_program, SG_SCENARIO_NAME, SG_CONTROLLER_NAME, SG_RATE,
            o.lockstep ? " in lockstep" : "", (double)n * T, o.hw);
    sgt_forced_warning(&tm);

    hw_enable(&h, o.lockstep);
    memset(S, 0, sizeof S); /* before the first step: no command, the initial velocity */
    for (a = 0; a < SG_N_AXES; a++) S[a].v = SG_CTRL_VELOCITY(L[a].cs);
    t0 = o.lockstep ? now_ns() : sgt_first_release(&tm, h.fd, hw_newest, &h, LEAD,
                                                   o.connect_timeout);
    if (t0 < 0) {
        hw_close(&h);
        fprintf(stderr, "%s: error: no position packet from %s within %g s of the enable "
                "(--connect-timeout)\n", g_program, o.hw, o.connect_timeout);
        exit(2);
    }
#define RELEASE(k) (t0 + (int64_t)llround((double)(k) * T * 1e9))
    while (tick < n) {
        int64_t r = RELEASE(tick), now, done, late;
        const measurement *m;
        double ty, t, contour = NAN;
        int fresh = 1, stepped;
        if (o.lockstep) { /* sample `tick` is position `tick`: wait for it, whenever */
            if (hw_wait_position(&h, (int64_t)tick, o.connect_timeout) != 0) {
                lockstep_lost = g_sigint < 2;
                break;
            }
            now = r = now_ns();
            m = &h.last;
        } else { /* sg_timing.h: the next sample, or a stale period at its deadline */
            fresh = sgt_wait(&tm, h.fd, hw_newest, &h, &r, &now);
            m = &h.last;
        }
        ty = m->sample_time;
        /* fresh: a new packet whose sample time is later than the last fresh one's (a sensor
         * frozen behind a live stream is stale too), as in the Python loop */
        if (fresh && !(ty > last_ty)) {
            fresh = 0;
            tm.stale++;
        }
        if (fresh && ty - last_ty > 1.5 * T) /* after a gap: its velocity not one period's */
            for (a = 0; a < SG_N_AXES; a++)
                bridge_gap(&L[a], m->position[a], gap_periods(ty, last_ty, T));
        if (fresh) last_ty = ty;
        for (a = 0; a < SG_N_AXES; a++) {
            const double *r = ref.data + tick * ref.columns;
            S[a].y = m->position[a];
            S[a].applied = m->applied[a];
            S[a].yd = r[c_ref[a][0]];
            S[a].yd_dot = r[c_ref[a][1]];
            S[a].yd_ddot = r[c_ref[a][2]];
            S[a].e = S[a].y - S[a].yd;
        }
        t = o.lockstep ? (double)tick * T : (double)(now - t0) * 1e-9;
        if (g_sigint && tripped_axis(L) < 0) trip_all(L, SGSUP_REASON_STOP_REQUESTED, t);
        if (!o.lockstep && tripped_axis(L) < 0 && sgt_overrun(&tm, now, !fresh))
            trip_all(L, SGSUP_REASON_OVERRUN, t);
        stepped = fresh || tripped_axis(L) >= 0; /* the hold is over (or moot once tripped) */
        if (fresh) {
#if SG_N_AXES > 1
            contour = gantry_supervise(L, S, t, &trip_axis);
#endif
            for (a = 0; a < SG_N_AXES; a++) {
                axis_control(&L[a], &S[a], t, ty);
                u_out[a] = S[a].u;
            }
            if (trip_axis < 0) trip_axis = tripped_axis(L);
            if (o.lockstep) h.cmd_seq = tick; /* the command of position `tick` */
            hw_command(&h, u_out);
        } else { /* --stale hold: the controllers not stepped (S[a].uc, v held); each
                  * supervisor stepped with its held output, so its watchdogs and a trip's
                  * ramp act, and the command re-sent (the Python loop's stale period) */
            for (a = 0; a < SG_N_AXES; a++) {
                S[a].u = sgsup_step(&L[a].sp, &L[a].ss, t, S[a].y, ty, S[a].yd, S[a].uc,
                                    S[a].applied);
                u_out[a] = S[a].u;
            }
            if (trip_axis < 0) trip_axis = tripped_axis(L);
            hw_command(&h, u_out);
#if SG_N_AXES > 1
            contour = SG_CONTOUR_ERROR(S[0].y, S[1].y); /* of the sample held, logged only */
#endif
        }
        done = now_ns();
        row[L_SEQ] = (double)seq;
        row[L_TICK] = (double)tick;
        row[L_TIME] = t;
        row[L_JITTER] = (double)(now - r) * 1e-9;
        row[L_COMPUTE] = (double)(done - now) * 1e-9;
        row[L_SAMPLE_TIME] = ty;
        row[L_HW_SEQ] = (double)m->seq;
        row[L_FRESH] = fresh;
        for (a = 0; a < SG_N_AXES; a++) log_axis(row, a, &S[a]);
        log_trip(row, L);
#if SG_N_AXES > 1
        row[L_CONTOUR] = contour;
#endif
        if (o.log != NULL) log_push(&logs, row);
        jitter[seq] = row[L_JITTER];
        compute[seq] = row[L_COMPUTE];
        if (o.lockstep) {
            if (seq == 0) lockstep_start = now;
            lockstep_last = now;
        } else if (stepped && done > r + llround(T * 1e9)) { /* left after the next release */
            misses++;
            streak++;
        } else {
            streak = 0;
        }
        if (tripped_axis(L) < 0) {
            if (fresh) tracking_add(E, &E_all, &E_contour, S, contour);
        } else if (isinf(end_at) && all_safe(L)) { /* safe state reached */
            end_at = t + AFTER_TRIP;
        }
        if (!o.lockstep) { /* the hold budget, after the row is logged */
            if (tripped_axis(L) < 0 && sgt_overrun(&tm, done, !fresh))
                trip_all(L, SGSUP_REASON_OVERRUN, (double)(done - t0) * 1e-9);
            sgt_period_end(&tm, done, stepped, fresh);
        }
        last_tick = tick;
        seq++;
        tick++;
        if (t >= end_at || g_sigint >= 2) break;
        late = done - RELEASE(tick);
        if (!o.lockstep && (double)late * 1e-9 > T) { /* skip the releases already past: no catch-up burst */
            size_t j = (size_t)(((double)late * 1e-9) / T);
            if (j > n - tick) j = n - tick; /* releases past the end are not run */
            skipped += j;
            tick += j;
            streak += j; /* each a release without a command: the last one is held */
        }
        if (streak > longest) longest = streak;
    }
    hw_close(&h);
    if (trip_axis < 0) trip_axis = tripped_axis(L);
    if (trip_axis >= 0) /* the gantry's one supervisor: every axis tripped (one axis: itself) */
        trip_all(L, (int)L[trip_axis % SG_N_AXES].ss.reason,
                 L[trip_axis % SG_N_AXES].ss.trip_time);

    first = seq ? jitter[0] : NAN;
    span = seq > 1 ? ((double)last_tick * T + jitter[seq - 1]) - first : NAN;
    if (o.lockstep) span = (double)(lockstep_last - lockstep_start) * 1e-9; /* wall clock */
    if (seq > 1 && span > 0) rate_achieved = (double)(seq - 1) / span;
    qsort(jitter, seq, sizeof(double), cmp_double);
    qsort(compute, seq, sizeof(double), cmp_double);
    j50 = percentile(jitter, seq, 50.0);
    j99 = percentile(jitter, seq, 99.0);
    jmax = seq ? jitter[seq - 1] : NAN;
    c50 = percentile(compute, seq, 50.0);
    c99 = percentile(compute, seq, 99.0);
    cmax = seq ? compute[seq - 1] : NAN;

    status_tripped = L[0].ss.tripped != 0.0;
    stop = status_tripped && (int)L[0].ss.reason == SGSUP_REASON_STOP_REQUESTED;
    if (status_tripped && !stop) {
        status = "tripped";
        code = 1;
    } else if (stop || g_sigint >= 2) {
        status = "interrupted";
        code = 130;
    } else if (lockstep_lost) {
        status = "hardware_lost";
        code = 2;
        fprintf(stderr, "%s: error: --lockstep: no position packet %lu from %s within %g s "
                "(--connect-timeout)%s%s\n", g_program, (unsigned long)tick, o.hw,
                o.connect_timeout, h.refusal[0] ? ": " : "", h.refusal);
    } else {
        status = "finished";
        code = 0;
    }
    if (o.log != NULL && log_finish(&logs) != 0) {
        fprintf(stderr, "%s: error: --log %s: cannot write it (%s)\n", g_program, o.log,
                strerror(errno));
        code = 2;
    }
    {
        char message[2048];
        int reason = (int)L[0].ss.reason;
        if (reason < 0 || reason > SGSUP_REASON_MAX) reason = 0;
        if (status_tripped)
            snprintf(message, sizeof message, "%s at t = %.6f s: %s", sgsup_reason_names[reason],
                     L[0].ss.trip_time, sgsup_reason_messages[reason]);
        else
            snprintf(message, sizeof message, "%s", sgsup_reason_messages[0]);
        if (status_tripped && reason == SGSUP_REASON_OVERRUN) { /* caused by what, the numbers */
            sgt_overrun_message(message + strlen(message), sizeof message - strlen(message), &tm);
            fprintf(stderr, "%s: %s\n", g_program, message);
        }
        lost = h.first_seq >= 0 ? (long)(h.last.seq - h.first_seq + 1) - h.received : 0;
        if (lost < 0) lost = 0;
        printf("{");
        json_string(stdout, "status", status, 1);
        printf("\"tripped\": %s, ", status_tripped ? "true" : "false");
        json_string(stdout, "trip_reason", status_tripped ? sgsup_reason_names[reason] : NULL, 1);
        json_number(stdout, "trip_time", status_tripped ? L[0].ss.trip_time : NAN, 1);
        json_string(stdout, "trip_message", message, 1);
        json_number(stdout, "rate", SG_RATE, 1);
        printf("\"lockstep\": %s, ", o.lockstep ? "true" : "false");
        printf("\"samples\": %lu, \"ticks\": %lu, ", (unsigned long)seq,
               (unsigned long)(tick < n ? tick : n));
        json_number(stdout, "rate_achieved", rate_achieved, 1);
        json_number(stdout, "jitter_p50", j50, 1);
        json_number(stdout, "jitter_p99", j99, 1);
        json_number(stdout, "jitter_max", jmax, 1);
        json_number(stdout, "compute_p50", c50, 1);
        json_number(stdout, "compute_p99", c99, 1);
        json_number(stdout, "compute_max", cmax, 1);
        printf("\"deadline_misses\": %lu, \"skipped_ticks\": %lu, \"longest_miss_streak\": %lu, ",
               (unsigned long)misses, (unsigned long)skipped, (unsigned long)longest);
        sgt_json(stdout, &tm, seq);
        if (o.log != NULL)
            printf("\"log_rows\": %lu, \"log_dropped\": %lu, ", (unsigned long)logs.written,
                   (unsigned long)logs.dropped);
        else
            printf("\"log_rows\": null, \"log_dropped\": 0, ");
#if SG_N_AXES == 1
        json_number(stdout, "rms_error", error_rms(&E[0]), 1);
        json_number(stdout, "max_error", E[0].n ? E[0].max : NAN, 1);
#else
        /* a gantry: rms_error, max_error of |p - p_ref| (both axes' errors), per axis, and
         * of the contour error */
        json_number(stdout, "rms_error", error_rms(&E_all), 1);
        json_number(stdout, "max_error", E_all.n ? E_all.max : NAN, 1);
        for (a = 0; a < SG_N_AXES; a++) {
            char key[32];
            sprintf(key, "rms_error_%c", SG_AXIS_NAMES[a]);
            json_number(stdout, key, error_rms(&E[a]), 1);
            sprintf(key, "max_error_%c", SG_AXIS_NAMES[a]);
            json_number(stdout, key, E[a].n ? E[a].max : NAN, 1);
        }
        json_number(stdout, "contour_rms", error_rms(&E_contour), 1);
        json_number(stdout, "contour_max", E_contour.n ? E_contour.max : NAN, 1);
        json_number(stdout, "contour_error_limit", SG_CONTOUR_MAX, 1);
        {
            char axis_name[SG_N_AXES + 1];
            if (trip_axis >= 0 && trip_axis < SG_N_AXES) {
                axis_name[0] = SG_AXIS_NAMES[trip_axis];
                axis_name[1] = '\0';
            } else {
                memcpy(axis_name, SG_AXIS_NAMES, SG_N_AXES);
                axis_name[SG_N_AXES] = '\0';
            }
            json_string(stdout, "trip_axis", status_tripped ? axis_name : NULL, 1);
        }
        printf("\"axes\": %d, ", SG_N_AXES);
#endif
        json_string(stdout, "log_path", o.log, 1);
        json_string(stdout, "realtime", applied[0] ? applied : NULL, 1);
        printf("\"hardware\": {\"packets_received\": %ld, \"packets_lost\": %ld, "
               "\"packets_out_of_order\": %ld, \"packets_malformed\": %ld, "
               "\"reads_without_new_packet\": %ld, \"send_errors\": %ld, "
               "\"commands_sent\": %lu, \"commands_resent\": %ld, ", h.received, lost,
               h.out_of_order, h.malformed, h.stale_reads, h.send_errors,
               (unsigned long)h.cmd_seq, h.resent);
        json_string(stdout, "refusal", h.refusal[0] ? h.refusal : NULL, 0);
        printf("}}\n");
        fflush(stdout);
    }
    free(jitter);
    free(compute);
    free(ref.data);
    return code;
}
