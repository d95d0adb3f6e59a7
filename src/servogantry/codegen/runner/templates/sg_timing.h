/*
 * sg_timing.h: the runner's timing (docs/runner.md, "Timing"). Copied by `servogantry
 * codegen CONTROLLER --runner`; do not edit (regenerate). Included by sg_runner.c after
 * sg_runner_config.h: one translation unit, static functions only; what it uses of
 * sg_runner.c is declared below.
 *
 * - the wait for a period's sample: --sync hardware (default), the loop clocked by the
 *   hardware's position packets: period k waits, from half a period before its expected
 *   arrival e_k = first_arrival + k T + phase (the phase following the stream) until its
 *   deadline e_k + T, for the packet after the one it used last, and runs as soon as it
 *   arrives (its release); --sync clock, the loop's own release t0 + k T, the newest
 *   packet read;
 * - the stale policy (--stale hold, the only one): a period whose deadline e_k + T passes
 *   with no new packet (--sync clock: a read finding none), or whose packet's sample time is
 *   not later than the last fresh one's, is stale: the controller is not stepped, the
 *   supervisor is stepped with its held output (its watchdogs and a trip's ramp act) and
 *   that command re-sent, the period is counted (sg_runner.c; the Python loop's policy);
 * - the hold budget (--max-late): OVERRUN once the command has been held longer than one
 *   period plus max_late [s] (a late loop, skipped releases and stale periods all hold it);
 * - the platform pre-check (--platform-check): a bare clock_nanosleep(TIMER_ABSTIME) loop at
 *   the run's rate, before the hardware is touched; its longest hold beyond one period above
 *   max_late refuses the run (exit 5) unless --force-platform.
 */
#ifndef SERVOGANTRY_SG_TIMING_H
#define SERVOGANTRY_SG_TIMING_H

#include <sys/select.h>
#include <sys/utsname.h>

/* defined in sg_runner.c */
static void usage_error(const char *fmt, const char *a, const char *b);
static double parse_number(const char *opt, const char *text, const char *range);
static int64_t now_ns(void);
static void sleep_until_ns(int64_t t);
static int cmp_double(const void *a, const void *b);
static double percentile(double *x, size_t n, double q);
static void json_number(FILE *f, const char *key, double x, int comma);
static void json_string(FILE *f, const char *key, const char *s, int comma);
/* Drain the hardware's socket; the seq of the newest position packet seen (-1: none). */
typedef int64_t (*sgt_reader)(void *hardware);

#define SGT_MAX_LATE_MAX 3600.0   /* s: the largest --max-late */
#define SGT_CHECK_DEFAULT 0.5     /* s: --platform-check's default */
#define SGT_CHECK_MAX 60.0        /* s: the longest --platform-check */
#define SGT_CHECK_MIN_PERIODS 10  /* periods: the fewest a pre-check measures */
#define SGT_WINDOW 0.5            /* periods before the expected arrival the wait opens */
#define SGT_PHASE_GAIN 8          /* a late arrival moves the expected ones by 1/8 of it */
#define SGT_EXIT_REFUSED 5        /* exit status of a run refused by the pre-check */
/* Test hook: one wake-up of the pre-check comes this many seconds [s] after the one before it
 * (a real sleep), so that its longest hold is at least that. */
#define SGT_CHECK_STALL_ENV "SG_RUNNER_CHECK_STALL"

enum { SGT_SYNC_HARDWARE, SGT_SYNC_CLOCK, SGT_SYNC_LOCKSTEP };
enum { SGT_STALE_HOLD }; /* --stale: the policies (another goes here, and in sgt_parse) */
enum { SGT_CAUSE_NONE, SGT_CAUSE_PLATFORM, SGT_CAUSE_SAMPLES };

static const char *const SGT_SYNC_NAMES[] = {"hardware", "clock", "lockstep"};
static const char *const SGT_STALE_NAMES[] = {"hold"};

typedef struct {
    int sync, stale, force_platform;
    double max_late;      /* s: the hold budget beyond one period */
    double check_seconds; /* s: the pre-check's length (0: none) */
} sgt_options;

typedef struct {
    size_t periods;
    double p50, p99, max;     /* s: wake-up latency */
    double longest_hold;      /* s: the longest time between two wake-ups */
    double extra_hold;        /* s: longest_hold beyond one period */
    int holds;                /* extra_hold <= max_late; -1: not measured */
} sgt_check;

typedef struct {
    sgt_options opt;
    sgt_check check;
    double T;
    int64_t last_sent;        /* ns: when the command held now left */
    int64_t used_seq;         /* seq of the position packet used last */
    int64_t newest;           /* seq of the newest position packet read */
    int64_t phase;            /* ns, in [-T/2, T]: the expected arrivals against first + k T */
    size_t stale, stale_run;  /* stale periods: all, and in a row now */
    double hold_max;          /* s: the longest hold of the run */
    double trip_hold;         /* s: the hold that tripped OVERRUN (NaN: none) */
    size_t trip_stale_run;    /* stale periods in a row at the trip */
    int trip_cause;
} sgt_state;

static void sgt_defaults(sgt_options *o)
{
    o->sync = SGT_SYNC_HARDWARE;
    o->stale = SGT_STALE_HOLD;
    o->force_platform = 0;
    o->max_late = SG_DEFAULT_MAX_LATE;
    o->check_seconds = SGT_CHECK_DEFAULT;
}

/* --max-consecutive-misses was replaced by --max-late: a usage error naming it. */
static void sgt_removed_option(const char *key)
{
    if (strcmp(key, "--max-consecutive-misses") != 0) return;
    fprintf(stderr, "%s: error: --max-consecutive-misses was removed: the overrun budget is a "
            "time, give --max-late SECONDS (the hold beyond one period that trips OVERRUN; "
            "default %g s)\n", SG_PROGRAM, SG_DEFAULT_MAX_LATE);
    exit(2);
}

/* 1: `key` is a timing option taking a value. */
static int sgt_value_option(const char *key)
{
    return strcmp(key, "--sync") == 0 || strcmp(key, "--stale") == 0 ||
           strcmp(key, "--max-late") == 0 || strcmp(key, "--platform-check") == 0;
}

/* Parse a timing option with its value; 1 if it was one, exit 2 on a bad value. */
static int sgt_parse(const char *key, const char *v, sgt_options *o)
{
    if (strcmp(key, "--sync") == 0) {
        if (strcmp(v, "hardware") == 0)
            o->sync = SGT_SYNC_HARDWARE;
        else if (strcmp(v, "clock") == 0)
            o->sync = SGT_SYNC_CLOCK;
        else
            usage_error("--sync = '%s': must be hardware (the loop clocked by the hardware's "
                        "samples) or clock (its own clock, the newest sample read)%s", v, "");
    } else if (strcmp(key, "--stale") == 0) {
        if (strcmp(v, "hold") == 0)
            o->stale = SGT_STALE_HOLD;
        else
            usage_error("--stale = '%s': must be hold (the controller not stepped, the last "
                        "command held)%s", v, "");
    } else if (strcmp(key, "--max-late") == 0) {
        o->max_late = parse_number(key, v, "must be in [0, 3600] s");
        if (!(o->max_late >= 0.0 && o->max_late <= SGT_MAX_LATE_MAX))
            usage_error("--max-late = '%s': must be a number in [0, 3600] s%s", v, "");
    } else if (strcmp(key, "--platform-check") == 0) {
        o->check_seconds = parse_number(key, v, "must be in [0, 60] s");
        if (!(o->check_seconds >= 0.0 && o->check_seconds <= SGT_CHECK_MAX))
            usage_error("--platform-check = '%s': must be a number in [0, 60] s (0: no "
                        "check)%s", v, "");
    } else {
        return 0;
    }
    return 1;
}

static void sgt_init(sgt_state *tm, const sgt_options *o, int lockstep)
{
    memset(tm, 0, sizeof *tm);
    tm->opt = *o;
    if (lockstep) tm->opt.sync = SGT_SYNC_LOCKSTEP;
    tm->T = 1.0 / SG_RATE;
    tm->check.p50 = tm->check.p99 = tm->check.max = NAN;
    tm->check.longest_hold = tm->check.extra_hold = NAN;
    tm->check.holds = -1;
    tm->used_seq = -1;
    tm->trip_hold = NAN;
}

/* ------------------------------------------------------------------ the pre-check */

static double sgt_check_stall(void)
{
    const char *text = getenv(SGT_CHECK_STALL_ENV);
    char *end = NULL;
    double s;
    if (text == NULL || text[0] == '\0') return 0.0;
    s = strtod(text, &end);
    if (end == text || *end != '\0' || !(s >= 0.0 && s <= SGT_CHECK_MAX))
        usage_error("%s = '%s': must be a number in [0, 60] s", SGT_CHECK_STALL_ENV, text);
    return s;
}

/* The wake-ups of a bare periodic loop at the run's rate for --platform-check seconds (as
 * servogantry rt-check measures them): latency p50, p99, max, the longest hold. Run after
 * the real-time settings, before the hardware is touched; 0 s: nothing measured. */
static void sgt_platform_check(sgt_state *tm)
{
    sgt_check *c = &tm->check;
    double *lat, stall = sgt_check_stall();
    int64_t period = llround(tm->T * 1e9), deadline, prev, gap = 0;
    size_t i, n;
    if (tm->opt.sync == SGT_SYNC_LOCKSTEP || tm->opt.check_seconds <= 0.0) return;
    n = (size_t)ceil(tm->opt.check_seconds * SG_RATE);
    if (n < SGT_CHECK_MIN_PERIODS) n = SGT_CHECK_MIN_PERIODS;
    lat = malloc(n * sizeof(double));
    if (lat == NULL) usage_error("--platform-check: not enough memory for %s s%s", "its", "");
    memset(lat, 0, n * sizeof(double));
    prev = deadline = now_ns();
    for (i = 0; i < n; i++) {
        int64_t wake;
        deadline += period;
        if (i == n / 2 && stall > 0.0 && prev + llround(stall * 1e9) > deadline)
            sleep_until_ns(prev + llround(stall * 1e9)); /* the test hook: a late wake-up */
        else
            sleep_until_ns(deadline);
        wake = now_ns();
        lat[i] = (double)(wake - deadline) * 1e-9;
        if (wake - prev > gap) gap = wake - prev;
        prev = wake;
    }
    qsort(lat, n, sizeof(double), cmp_double);
    c->periods = n;
    c->p50 = percentile(lat, n, 50.0);
    c->p99 = percentile(lat, n, 99.0);
    c->max = lat[n - 1];
    c->longest_hold = (double)gap * 1e-9;
    c->extra_hold = c->longest_hold > tm->T ? c->longest_hold - tm->T : 0.0;
    c->holds = c->extra_hold <= tm->opt.max_late;
    free(lat);
}

static int sgt_preempt_rt(void)
{
    struct utsname u;
    FILE *f = fopen("/sys/kernel/realtime", "r");
    if (f != NULL) {
        int c = fgetc(f);
        fclose(f);
        if (c == '1') return 1;
    }
    return uname(&u) == 0 && strstr(u.version, "PREEMPT_RT") != NULL;
}

/* The pre-check's figures in one sentence (platform_check.WakeupStatistics.line's). */
static void sgt_check_line(char *buf, size_t size, const sgt_state *tm)
{
    const sgt_check *c = &tm->check;
    if (c->holds < 0) {
        snprintf(buf, size, "no platform pre-check (--platform-check 0)");
        return;
    }
    snprintf(buf, size, "the pre-check at %g Hz over %g s measured wake-up latency p50 %.0f us, "
             "p99 %.0f us, max %.0f us, the longest hold beyond one period %.0f us", SG_RATE,
             tm->opt.check_seconds, c->p50 * 1e6, c->p99 * 1e6, c->max * 1e6,
             c->extra_hold * 1e6);
}

static void sgt_json(FILE *f, const sgt_state *tm, size_t samples);

/* A pre-check that does not hold refuses the run (exit 5): the paragraph to stderr, the
 * JSON line to stdout. --force-platform: it runs (sgt_forced_warning says so). */
static void sgt_refuse_unless_held(const sgt_state *tm)
{
    char line[512], text[2048];
    if (tm->check.holds != 0 || tm->opt.force_platform) return;
    sgt_check_line(line, sizeof line, tm);
    snprintf(text, sizeof text, "refused: this platform does not hold %g Hz: %s, beyond the "
             "budget --max-late %.0f us%s, so the run would trip OVERRUN because of the "
             "platform, not the controller. What helps: %s. --force-platform runs anyway.",
             SG_RATE, line, tm->opt.max_late * 1e6,
             sgt_preempt_rt() ? "" : " (the kernel is not PREEMPT_RT)", SG_REMEDIES);
    fprintf(stderr, "%s: error: %s\n", SG_PROGRAM, text);
    printf("{");
    json_string(stdout, "status", "refused", 1);
    printf("\"tripped\": false, \"trip_reason\": null, \"trip_time\": null, ");
    json_string(stdout, "trip_message", "not tripped", 1);
    json_string(stdout, "refusal", text, 1);
    json_number(stdout, "rate", SG_RATE, 1);
    printf("\"lockstep\": false, \"samples\": 0, \"ticks\": 0, ");
    sgt_json(stdout, tm, 0);
    printf("\"hardware\": null}\n");
    fflush(stdout);
    exit(SGT_EXIT_REFUSED);
}

/* After the "running" line: a forced run on a platform that does not hold its rate. */
static void sgt_forced_warning(const sgt_state *tm)
{
    char line[512];
    if (tm->check.holds != 0) return;
    sgt_check_line(line, sizeof line, tm);
    fprintf(stderr, "%s: warning: --force-platform: %s, beyond the budget --max-late %.0f us: "
            "an OVERRUN trip is likely\n", SG_PROGRAM, line, tm->opt.max_late * 1e6);
}

/* ------------------------------------------------------------------ the wait */

/* Block until `fd` is readable or `deadline` [ns]; >0 readable. */
static int sgt_readable(int fd, int64_t deadline)
{
    fd_set set;
    struct timespec ts;
    int64_t left = deadline - now_ns();
    if (left < 0) left = 0;
    ts.tv_sec = (time_t)(left / 1000000000LL);
    ts.tv_nsec = (long)(left % 1000000000LL);
    FD_ZERO(&set);
    FD_SET(fd, &set);
    return pselect(fd + 1, &set, NULL, NULL, &ts, NULL);
}

/* The first release (after the enable): --sync hardware, the arrival of the first packet
 * after `lead` s (waited for up to `timeout` s; -1 if none came); --sync clock, `lead` s from
 * now. The command held since the enable starts there. `fd`, `read`, `hw`: the hardware. */
static int64_t sgt_first_release(sgt_state *tm, int fd, sgt_reader read, void *hw, double lead,
                                 double timeout)
{
    int64_t t0 = now_ns() + (int64_t)(lead * 1e9), until;
    tm->used_seq = tm->newest = read(hw); /* what came before the enable: old */
    if (tm->opt.sync == SGT_SYNC_HARDWARE) {
        sleep_until_ns(t0);
        tm->used_seq = tm->newest = read(hw); /* what came during the lead: old too */
        until = now_ns() + (int64_t)(timeout * 1e9);
        for (;;) {
            if (sgt_readable(fd, until) > 0) {
                t0 = now_ns();
                tm->newest = read(hw);
                if (tm->newest > tm->used_seq) break; /* period 0's */
            }
            if (now_ns() >= until) return -1;
        }
    }
    tm->last_sent = t0;
    return t0;
}

/* Period k's sample. In: *release [ns] first_arrival + k T (--sync clock: the release
 * t0 + k T). 1: a new packet, *now its arrival, *release its expected arrival
 * first_arrival + k T + phase; 0: stale, counted, *now the wake-up at the deadline,
 * *release the deadline (expected arrival + T; --sync clock: the release, after the read).
 * The phase follows the arrivals the loop waited for (not those it found queued): an
 * early one sets it, a late one moves it by 1/SGT_PHASE_GAIN of its lateness, from half a
 * period early to one period late, so that the window [expected - T/2, expected + T] stays
 * on the stream when its phase moves (a stall of the hardware, a late first packet, a
 * release skipped after a stall of the loop). */
static int sgt_wait(sgt_state *tm, int fd, sgt_reader read, void *hw, int64_t *release,
                    int64_t *now)
{
    int64_t T = llround(tm->T * 1e9), nominal = *release, seq = tm->newest;
    int64_t expected = nominal + tm->phase, deadline = expected + T;
    int observed = 0; /* the packet arrived while the loop waited (not found queued) */
    if (tm->opt.sync == SGT_SYNC_CLOCK) {
        sleep_until_ns(expected);
        *now = now_ns();
        seq = read(hw);
    } else {
        sleep_until_ns(expected - llround(SGT_WINDOW * (double)T));
        *now = now_ns(); /* period 0: its packet already read (sgt_first_release) */
        if (sgt_readable(fd, 0) > 0) { /* queued: read at once, not an arrival observed */
            *now = now_ns();
            seq = read(hw);
        }
        while (seq <= tm->used_seq) {
            observed = 1;
            if (sgt_readable(fd, deadline) > 0) {
                *now = now_ns();
                seq = read(hw);
                if (seq > tm->used_seq) break;
            }
            *now = now_ns();
            if (*now >= deadline) break;
        }
    }
    tm->newest = seq;
    if (seq > tm->used_seq) {
        tm->used_seq = seq;
        *release = expected;
        if (observed) { /* follow the stream: an early arrival at once, a late one by 1/8 */
            int64_t d = *now - expected;
            tm->phase += d < 0 ? d : d / SGT_PHASE_GAIN;
            if (tm->phase < -T / 2) tm->phase = -T / 2;
            if (tm->phase > T) tm->phase = T;
        }
        return 1;
    }
    tm->stale++;
    *release = tm->opt.sync == SGT_SYNC_HARDWARE ? deadline : expected;
    return 0;
}

/* ------------------------------------------------------------------ the hold budget */

/* 1 when the command held since it left exceeds one period plus max_late at `now` [ns] (the
 * first time: the hold and its cause recorded); `stale` whether this period is stale. */
static int sgt_overrun(sgt_state *tm, int64_t now, int stale)
{
    double hold = (double)(now - tm->last_sent) * 1e-9;
    size_t run = tm->stale_run + (stale ? 1u : 0u);
    if (hold > tm->hold_max) tm->hold_max = hold;
    if (!(hold > tm->T + tm->opt.max_late)) return 0;
    if (tm->trip_cause == SGT_CAUSE_NONE) {
        tm->trip_hold = hold;
        tm->trip_stale_run = run;
        tm->trip_cause = run > 0 ? SGT_CAUSE_SAMPLES : SGT_CAUSE_PLATFORM;
    }
    return 1;
}

/* The end of a period: `sent` whether a command computed from a fresh sample (or after a trip)
 * left at `done` [ns], ending the hold; `fresh` its sample. */
static void sgt_period_end(sgt_state *tm, int64_t done, int sent, int fresh)
{
    if (sent) tm->last_sent = done;
    tm->stale_run = fresh ? 0 : tm->stale_run + 1;
}

/* What an OVERRUN trip was caused by, with the numbers (appended to the trip message). */
static void sgt_overrun_message(char *buf, size_t size, const sgt_state *tm)
{
    char line[512];
    if (tm->trip_cause == SGT_CAUSE_NONE) return;
    sgt_check_line(line, sizeof line, tm);
    if (tm->trip_cause == SGT_CAUSE_SAMPLES)
        snprintf(buf, size, "; caused by the hardware's sample stream: no new position packet "
                 "for %lu period(s), the command held %.0f us, beyond one period %.0f us + "
                 "--max-late %.0f us; %s", (unsigned long)tm->trip_stale_run,
                 tm->trip_hold * 1e6, tm->T * 1e6, tm->opt.max_late * 1e6, line);
    else
        snprintf(buf, size, "; caused by the platform: the loop ran late, the command held "
                 "%.0f us, beyond one period %.0f us + --max-late %.0f us; %s. What helps: %s",
                 tm->trip_hold * 1e6, tm->T * 1e6, tm->opt.max_late * 1e6, line, SG_REMEDIES);
}

/* The timing keys of the JSON line (each followed by ", "). */
static void sgt_json(FILE *f, const sgt_state *tm, size_t samples)
{
    const sgt_check *c = &tm->check;
    json_string(f, "sync", SGT_SYNC_NAMES[tm->opt.sync], 1);
    json_string(f, "stale_policy", SGT_STALE_NAMES[tm->opt.stale], 1);
    json_number(f, "max_late", tm->opt.max_late, 1);
    fprintf(f, "\"stale_samples\": %lu, ", (unsigned long)tm->stale);
    json_number(f, "stale_share", samples ? (double)tm->stale / (double)samples : NAN, 1);
    json_number(f, "longest_hold", tm->opt.sync == SGT_SYNC_LOCKSTEP || samples == 0 ? NAN : tm->hold_max, 1);
    fprintf(f, "\"platform_check\": {");
    json_number(f, "seconds", c->holds < 0 ? 0.0 : tm->opt.check_seconds, 1);
    fprintf(f, "\"periods\": %lu, ", (unsigned long)c->periods);
    json_number(f, "p50", c->p50, 1);
    json_number(f, "p99", c->p99, 1);
    json_number(f, "max", c->max, 1);
    json_number(f, "longest_hold", c->longest_hold, 1);
    json_number(f, "extra_hold", c->extra_hold, 1);
    fprintf(f, "\"holds\": %s, \"forced\": %s}, ",
            c->holds < 0 ? "null" : c->holds ? "true" : "false",
            c->holds == 0 && tm->opt.force_platform ? "true" : "false");
}

#endif
