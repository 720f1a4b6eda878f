/* wb_replay.c: replay a scenario CSV through the exported controller.
 * usage: wb_replay SCENARIO < scenario-SCENARIO.csv > replayed.csv
 *        wb_replay SCENARIO --time < scenario-SCENARIO.csv   (ticks, median and worst step in ns, sizeof(state))
 * The controller starts in the sensors' own zero (init with NULL: the record's coordinates).
 * Every row must have the header's number of fields; an empty cell is a missing reading (NaN: the
 * controller faults), a cell that is not a number, a short or long row, a NUL byte: exit 2 naming the row.
 * No limit on line length or columns; --time keeps at most MAXROWS rows (more: exit 2).
 * Build: gcc -std=c99 -O2 wb.c wb_data.c wb_replay.c -lm -o replay
 * workbench's fixed source (in workbench/export/c/arm/) written with the prefix "wb", here replaced. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "wb.h"

#define WB_TIMING_INIT(s, p) wb_init(s, p, NULL)
#define WB_TIMING_BEFORE(s) wb_play_scenario(s)
#define WB_TIMING_SINK(out) (out).current
#include "wb_timing.h"

static long count_fields(const char *line) {
    long n = 1;
    for (; *line; line++) n += *line == ',';
    return n;
}

static void split(char *line, char **cols) {
    long n = 0;
    char *c = line;
    cols[n++] = c;
    for (; *c; c++)
        if (*c == ',') { *c = 0; cols[n++] = c + 1; }
}

static long find(char **names, long n, const char *name) {
    long i;
    for (i = 0; i < n; i++) if (strcmp(names[i], name) == 0) return i;
    fprintf(stderr, "wb_replay: the CSV has no column %s\n", name);
    exit(2);
}

static wb_real cell(const char *c, long row, const char *name) {
    char *end;
    double v;
    if (*c == 0) return (wb_real)NAN;  /* a missing reading */
    v = strtod(c, &end);
    if (end == c || *end != 0) {
        fprintf(stderr, "wb_replay: row %ld, column %s: '%.40s' is not a number\n", row, name, c);
        exit(2);
    }
    return (wb_real)v;
}

static char *read_line(char **buf, size_t *cap, long row) {
    ssize_t len = getline(buf, cap, stdin);
    if (len < 0) return NULL;
    if ((size_t)len != strlen(*buf)) { fprintf(stderr, "wb_replay: row %ld holds a NUL byte\n", row); exit(2); }
    (*buf)[strcspn(*buf, "\r\n")] = 0;
    return *buf;
}

/* the buffers live for the whole run (globals: a leak checker sees them held, not lost) */
static char *line, *head, *copy, **names, **cols;

int main(int argc, char **argv) {
    size_t cap = 0, hcap = 0;
    const wb_params *p = argc > 1 ? wb_scenario(argv[1]) : NULL;
    int timing = argc > 2 && strcmp(argv[2], "--time") == 0, nrows = 0;
    long row = 1, n, j;
    if (!p) { fprintf(stderr, "usage: %s SCENARIO [--time] < scenario.csv (a scenario of the design)\n", argv[0]); return 2; }
    if (!read_line(&head, &hcap, row) || !*head) { fprintf(stderr, "wb_replay: no header row\n"); return 2; }
    if (!timing) printf("%s,current_replay,command_replay,theta_mr_replay,estimate_replay,fault_replay\n", head);
    n = count_fields(head);
    names = malloc((size_t)n * sizeof *names);
    cols = malloc((size_t)n * sizeof *cols);
    if (!names || !cols) { fprintf(stderr, "wb_replay: out of memory\n"); return 2; }
    split(head, names);
    long c_motor = find(names, n, "motor");
#if WB_SENSORS == 0
    long c_th[WB_N];
    for (j = 0; j < WB_N; j++) { char name[64]; sprintf(name, "theta_%ld_measured", j + 1); c_th[j] = find(names, n, name); }
#endif
#if WB_HAS_ROOT_STRAIN
    long c_root_strain = find(names, n, "root_strain_measured");
#endif
#if WB_HAS_TIP_ACCELERATION
    long c_tip_acceleration = find(names, n, "tip_acceleration_measured");
#endif
    wb_state s;
    wb_init(&s, p, NULL);
    while (read_line(&line, &cap, ++row)) {
        long got = count_fields(line);
        int moved = timing ? 0 : wb_play_scenario(&s);  /* the scenario's run-time moves, at their ticks */
        if (moved) { fprintf(stderr, "wb_replay: row %ld: the scenario's move was refused (code %d)\n", row, moved); return 2; }
        if (got != n) { fprintf(stderr, "wb_replay: row %ld has %ld fields (expected %ld)\n", row, got, n); return 2; }
        copy = realloc(copy, strlen(line) + 1);
        if (!copy) { fprintf(stderr, "wb_replay: out of memory\n"); return 2; }
        strcpy(copy, line);
        split(copy, cols);
        wb_inputs in;
        wb_outputs out;
        in.theta_m = cell(cols[c_motor], row, "motor");
#if WB_SENSORS == 0
        for (j = 0; j < WB_N; j++) in.Theta[j] = cell(cols[c_th[j]], row, "theta_measured");
#endif
#if WB_HAS_ROOT_STRAIN
        in.root_strain = cell(cols[c_root_strain], row, "root_strain_measured");
#endif
#if WB_HAS_TIP_ACCELERATION
        in.tip_acceleration = cell(cols[c_tip_acceleration], row, "tip_acceleration_measured");
#endif
        if (timing) {
            if (nrows >= MAXROWS) { fprintf(stderr, "wb_replay: --time takes at most %d rows\n", MAXROWS); return 2; }
            rows[nrows++] = in;
            continue;
        }
        wb_step(&s, &in, &out);
        printf("%s,%.17g,%.17g,%.17g,%.17g,%d\n", line, (double)out.current, (double)out.command, (double)out.theta_mr,
               out.estimate_valid ? (double)out.estimate : (double)NAN, out.fault);
    }
    (void)j;
    return timing ? time_steps(p, nrows) : 0;
}
