/* wb_sil.c: The real-time driver of a software-in-the-loop run: the exported controller as its own process.
 *
 * <prefix>_sil SCENARIO TICKS [STALL] runs the library's step every base period T_i, woken by
 * clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) on an absolute deadline (deadline k = start + k*T_i:
 * a late tick does not shift the ones after it). It asks for SCHED_FIFO and mlockall and says
 * whether it got them. Per tick it reads the sensors from stdin, issues the scenario's run-time moves,
 * steps, and writes to stdout the current and its timings; the plant (workbench/sil.py) is another
 * process at the pipes' other ends.
 *
 * Why pipes: the exchange is strictly alternating and a few doubles each way, so a blocking read is the
 * synchronisation itself - no polling, no lock, no shared-memory set-up, nothing left behind by a killed
 * run - and the kernel wakes the reader on the write, tens of microseconds against a period of
 * milliseconds. Shared memory would only pay below that.
 *
 * Wire format (native doubles): first the driver writes [fifo, locked] (1: granted); then per tick k
 * it reads the sensors (theta_m, then the design's Theta[N] or its Kalman filter's sensors, in the
 * inputs struct's order) and writes [current, wake_ns, read_ns, done_ns, fault]: when it woke, when the
 * sensors had arrived and when the current was written, each from deadline k. STALL: at that tick the
 * driver busy-waits two periods before stepping (a test of the miss path).
 * workbench's fixed source (in workbench/export/c/arm/) written with the prefix "wb", here replaced. */
#define _GNU_SOURCE
#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>
#include "wb.h"

/* the doubles of one tick's sensors: theta_m, then Theta (every mass angle) or the filter's other sensors */
#define WB_INPUTS (1 + (WB_SENSORS == 0 ? WB_N : WB_HAS_ROOT_STRAIN + WB_HAS_TIP_ACCELERATION))

static double ns(const struct timespec *t) { return (double)t->tv_sec * 1e9 + (double)t->tv_nsec; }

static int read_all(void *buf, size_t n) {
    char *p = buf;
    while (n) {
        ssize_t r = read(0, p, n);
        if (r <= 0) { if (r < 0 && errno == EINTR) continue; return -1; }
        p += r; n -= (size_t)r;
    }
    return 0;
}

static int write_all(const void *buf, size_t n) {
    const char *p = buf;
    while (n) {
        ssize_t r = write(1, p, n);
        if (r <= 0) { if (r < 0 && errno == EINTR) continue; return -1; }
        p += r; n -= (size_t)r;
    }
    return 0;
}

int main(int argc, char **argv) {
    const wb_params *p = argc > 2 ? wb_scenario(argv[1]) : NULL;
    long ticks = argc > 2 ? atol(argv[2]) : 0, stall = argc > 3 ? atol(argv[3]) : -1, k;
    static wb_state s;
    struct sched_param sp;
    struct timespec next, t;
    double head[2], period_ns;
    if (!p || ticks <= 0) { fprintf(stderr, "usage: %s SCENARIO TICKS [STALL]\n", argv[0]); return 2; }
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = 80;
    head[0] = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
    head[1] = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    wb_init(&s, p, NULL);
    period_ns = (double)p->Ti * 1e9;
    if (write_all(head, sizeof head)) return 3;
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (k = 0; k < ticks; k++) {
        wb_inputs in;
        wb_outputs out;
        double sensors[WB_INPUTS], row[5], deadline;
        long add = next.tv_nsec + (long)period_ns;
        next.tv_sec += add / 1000000000L;
        next.tv_nsec = add % 1000000000L;
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {}
        deadline = ns(&next);
        clock_gettime(CLOCK_MONOTONIC, &t);
        row[1] = ns(&t) - deadline;
        if (read_all(sensors, sizeof sensors)) return 3;
        clock_gettime(CLOCK_MONOTONIC, &t);
        row[2] = ns(&t) - deadline;
        {
            int i = 0;
            in.theta_m = (wb_real)sensors[i++];
#if WB_SENSORS == 0
            for (int j = 0; j < WB_N; j++) in.Theta[j] = (wb_real)sensors[i++];
#endif
#if WB_HAS_ROOT_STRAIN
            in.root_strain = (wb_real)sensors[i++];
#endif
#if WB_HAS_TIP_ACCELERATION
            in.tip_acceleration = (wb_real)sensors[i++];
#endif
            (void)i;
        }
        if (k == stall) { do clock_gettime(CLOCK_MONOTONIC, &t); while (ns(&t) - deadline < 2 * period_ns); }
        wb_play_scenario(&s);
        wb_step(&s, &in, &out);
        clock_gettime(CLOCK_MONOTONIC, &t);
        row[0] = (double)out.current;
        row[3] = ns(&t) - deadline;
        row[4] = (double)out.fault;
        if (write_all(row, sizeof row)) return 3;
    }
    return 0;
}
