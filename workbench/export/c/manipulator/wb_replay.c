/* wb_replay.c: replay a scenario CSV of `workbench verify` through the exported controller.
 * usage: wb_replay SCENARIO < scenario-SCENARIO.csv > replayed.csv   (adds T1_replay, T2_replay, T3_replay)
 *        wb_replay SCENARIO --time < scenario-SCENARIO.csv   (ticks, median and worst step in ns, sizeof(state))
 * Build: gcc -std=c99 -O2 the .c files of this folder -lm -o replay
 * workbench's fixed source (in workbench/export/c/manipulator/) written with the prefix "wb", here replaced. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "wb.h"

#define WB_TIMING_INIT(s, p) wb_init(s, p)
#define WB_TIMING_BEFORE(s) (void)(s)
#define WB_TIMING_SINK(out) (out).torque[0]
#include "wb_timing.h"

#define MAXLINE 65536
#define MAXCOLS 256

static int split(char *line, char **cols) {
    int n = 0;
    char *c = line;
    cols[n++] = c;
    for (; *c; c++) if (*c == ',' && n < MAXCOLS) { *c = 0; cols[n++] = c + 1; }
    return n;
}

static int find(char **names, int n, const char *name) {
    int i;
    for (i = 0; i < n; i++) if (strcmp(names[i], name) == 0) return i;
    fprintf(stderr, "replay: the CSV has no column '%s'\n", name);
    exit(2);
}

int main(int argc, char **argv) {
    static char line[MAXLINE], head[MAXLINE], copy[MAXLINE];
    char *names[MAXCOLS], *cols[MAXCOLS];
    int nc, iq[3], idq[3], j, timing = argc == 3 && strcmp(argv[2], "--time") == 0, nrows = 0;
    const wb_params *p;
    static wb_state s;
    if ((argc != 2 && !timing) || !(p = wb_scenario(argv[1]))) {
        fprintf(stderr, "usage: %s SCENARIO [--time] < scenario.csv\n", argv[0]);
        return 2;
    }
    if (!fgets(head, sizeof head, stdin)) return 2;
    head[strcspn(head, "\r\n")] = 0;
    if (!timing) printf("%s,T1_replay,T2_replay,T3_replay\n", head);
    strcpy(copy, head);
    nc = split(copy, names);
    for (j = 0; j < 3; j++) {
        char q[8], dq[8];
        sprintf(q, "q%d", j + 1); sprintf(dq, "dq%d", j + 1);
        iq[j] = find(names, nc, q); idq[j] = find(names, nc, dq);
    }
    wb_init(&s, p);
    while (fgets(line, sizeof line, stdin)) {
        wb_inputs in;
        wb_outputs out;
        line[strcspn(line, "\r\n")] = 0;
        strcpy(copy, line);
        if (split(copy, cols) < nc || !*cols[iq[0]]) { printf("%s,,,\n", line); continue; }  /* after a blow-up */
        for (j = 0; j < 3; j++) { in.q[j] = (wb_real)strtod(cols[iq[j]], 0); in.dq[j] = (wb_real)strtod(cols[idq[j]], 0); }
        if (timing) {
            if (nrows < MAXROWS) rows[nrows++] = in;
            continue;
        }
        wb_step(&s, &in, &out);
        printf("%s,%.17g,%.17g,%.17g\n", line, (double)out.torque[0], (double)out.torque[1], (double)out.torque[2]);
    }
    return timing ? time_steps(p, nrows) : 0;
}
