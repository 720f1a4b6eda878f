/* wb_timing.h: the replay harness's timing mode, the same for every kind of design (workbench's fixed
 * source in workbench/export/c/, written with the prefix "wb", here replaced; included by wb_replay.c only).
 * `replay SCENARIO --time < CSV` keeps every row's inputs, then runs init and every step over them
 * WB_TIMING_REPS times, timing each step with CLOCK_MONOTONIC, and prints
 * `ticks median_ns worst_ns sizeof(state) sink` of the best repetition.
 * The includer defines, before including it:
 *   WB_TIMING_INIT(s, p)   the call that starts the state s of scenario p;
 *   WB_TIMING_BEFORE(s)    a call made before each step, untimed (the scenario's run-time moves);
 *   WB_TIMING_SINK(out)    an output summed so that the compiler keeps the steps. */
#ifndef WB_TIMING_H
#define WB_TIMING_H

#define WB_TIMING_REPS 200
#define MAXROWS 200000
static wb_inputs rows[MAXROWS];
static double ticks[MAXROWS];

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int time_steps(const wb_params *p, int n) {
    static wb_state s;
    double best_median = 1e300, best_worst = 1e300, sink = 0.0;
    int rep, j;
    if (n == 0) return 2;
    for (rep = 0; rep < WB_TIMING_REPS; rep++) {
        wb_outputs out;
        WB_TIMING_INIT(&s, p);
        for (j = 0; j < n; j++) {
            WB_TIMING_BEFORE(&s);
            double a = now();
            wb_step(&s, &rows[j], &out);
            ticks[j] = now() - a;
            sink += (double)WB_TIMING_SINK(out);
        }
        qsort(ticks, (size_t)n, sizeof ticks[0], by_value);
        if (ticks[n / 2] < best_median) best_median = ticks[n / 2];
        if (ticks[n - 1] < best_worst) best_worst = ticks[n - 1];
    }
    printf("%d %.0f %.0f %lu %g\n", n, best_median, best_worst, (unsigned long)sizeof(wb_state), sink);
    return 0;
}

#endif
