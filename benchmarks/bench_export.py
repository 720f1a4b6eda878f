"""The exported controller's cost on the target: ``step`` per tick (ns), code and state size.

    python3 benchmarks/bench_export.py

Exports designs/feliu-two-mass.toml (C, double and float), verifies it for the scenario
CSVs, and times the library's step over a whole recorded scenario (every tick's measured
inputs replayed, 2,000 repetitions; the median and the worst tick of the best repetition),
compiled with gcc -O2. Also: the object code's size (``size``) and sizeof(state). Compared
with the base period (3 ms): the margin a real-time loop has. Reference: python-control has
no code generation; the engine's own step (numba) is timed by bench_engine.py.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "PREFIX.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
int main(int argc, char **argv) {
    static char line[65536];
    static PREFIX_inputs in[100000];
    static double t[100000];
    int n = 0, j, rep;
    (void)argc;
    const PREFIX_params *p = PREFIX_scenario(argv[1]);
    if (!fgets(line, sizeof line, stdin)) return 2;
    while (fgets(line, sizeof line, stdin) && n < 100000) {   /* columns: k,t,tip,tip_ref,motor,motor_ref,current,estimate,Theta,Theta_measured */
        char *c = line; double v[64]; int m = 0;
        while (m < 64) { v[m++] = strtod(c, &c); if (*c != ',') break; c++; }
        in[n].theta_m = v[4];
        for (j = 0; j < UPPER_N; j++) in[n].Theta[j] = v[8 + UPPER_N + j];
        n++;
    }
    double best_median = 1e30, best_worst = 1e30, sink = 0;
    for (rep = 0; rep < 2000; rep++) {
        PREFIX_state s; PREFIX_outputs out;
        PREFIX_init(&s, p);
        for (j = 0; j < n; j++) { double a = now(); PREFIX_step(&s, &in[j], &out); t[j] = now() - a; sink += out.current; }
        qsort(t, n, sizeof t[0], cmp);
        if (t[n / 2] < best_median) best_median = t[n / 2];
        if (t[n - 1] < best_worst) best_worst = t[n - 1];
    }
    printf("%d %.0f %.0f %zu %g\n", n, best_median, best_worst, sizeof(PREFIX_state), sink);
    return 0;
}
"""


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run = lambda *a, **k: subprocess.run(a, check=True, capture_output=True, text=True, **k)  # noqa: E731
        run(
            sys.executable,
            "-m",
            "workbench",
            "verify",
            str(ROOT / "designs/feliu-two-mass.toml"),
            "--no-report",
            "--out",
            str(tmp / "r"),
        )
        print("exported controller of designs/feliu-two-mass.toml, scenario nominal-133g (867 ticks of 3 ms), gcc -O2:")
        for precision in ("double", "float"):
            out = tmp / precision
            run(sys.executable, "-m", "workbench", "export", str(ROOT / "designs/feliu-two-mass.toml"), "--out", str(out),
                "--precision", precision)  # fmt: skip
            lib = out / "feliu-two-mass"
            (lib / "timer.c").write_text(TIMER.replace("UPPER", "FELIU_TWO_MASS").replace("PREFIX", "feliu_two_mass"))
            run("gcc", "-std=c99", "-O2", "-c", "feliu_two_mass.c", "-o", "lib.o", cwd=lib)
            size = run("size", "lib.o", cwd=lib).stdout.splitlines()[1].split()
            run("gcc", "-std=c99", "-O2", "feliu_two_mass.c", "timer.c", "-lm", "-o", "timer", cwd=lib)
            csv = (tmp / "r" / "feliu-two-mass" / "scenario-nominal-133g.csv").read_text()
            n, med, worst, state, _ = run(str(lib / "timer"), "nominal-133g", input=csv).stdout.split()
            print(
                f"  {precision:6s}: step median {med} ns, worst {worst} ns (base period 3,000,000 ns: "
                f"{3e6 / float(worst):,.0f}x margin at the worst tick; the times include clock_gettime's own cost); "
                f"code and const tables (the scenarios' references) {size[0]} B, data {size[1]} B; state {state} B"
            )


if __name__ == "__main__":
    main()
