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


HWANG_TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "hwang_3dof.h"
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
int main(int argc, char **argv) {
    static char line[65536];
    static hwang_3dof_inputs in[20000];
    static double t[20000];
    int n = 0, j, rep;
    (void)argc;
    const hwang_3dof_params *p = hwang_3dof_scenario(argv[1]);
    if (!fgets(line, sizeof line, stdin)) return 2;
    while (fgets(line, sizeof line, stdin) && n < 20000) {   /* ..., q1..q3 (columns 22-24), dq1..dq3 (25-27) */
        char *c = line; double v[64]; int m = 0;
        while (m < 64) { v[m++] = strtod(c, &c); if (*c != ',') break; c++; }
        for (j = 0; j < 3; j++) { in[n].q[j] = v[21 + j]; in[n].dq[j] = v[24 + j]; }
        n++;
    }
    double best_median = 1e30, best_worst = 1e30, sink = 0;
    for (rep = 0; rep < 50; rep++) {
        hwang_3dof_state s; hwang_3dof_outputs out;
        hwang_3dof_init(&s, p);
        for (j = 0; j < n; j++) { double a = now(); hwang_3dof_step(&s, &in[j], &out); t[j] = now() - a; sink += out.torque[0]; }
        qsort(t, n, sizeof t[0], cmp);
        if (t[n / 2] < best_median) best_median = t[n / 2];
        if (t[n - 1] < best_worst) best_worst = t[n - 1];
    }
    printf("%d %.0f %.0f %zu %g\n", n, best_median, best_worst, sizeof(hwang_3dof_state), sink);
    return 0;
}
"""


def hwang(tmp: Path, run) -> None:
    """The manipulator's exported controller (19): step per 1 ms period, code and state size."""
    run(
        sys.executable, "-m", "workbench", "verify", str(ROOT / "designs/hwang-3dof.toml"), "--no-report", "--out", str(tmp / "h")
    )
    print("exported controller of designs/hwang-3dof.toml (casadi's code generation), gcc -O2:")
    for sc in ("free-simplified", "free-full"):
        for precision in ("double", "float"):
            out = tmp / f"h-{precision}"
            if not out.exists():
                run(sys.executable, "-m", "workbench", "export", str(ROOT / "designs/hwang-3dof.toml"), "--out", str(out),
                    "--precision", precision)  # fmt: skip
            lib = out / "hwang-3dof"
            (lib / "timer.c").write_text(HWANG_TIMER)
            run("gcc", "-std=c99", "-O2", "-c", "hwang_3dof_law.c", "-o", "law.o", cwd=lib)
            run("gcc", "-std=c99", "-O2", "-c", "hwang_3dof.c", "-o", "lib.o", cwd=lib)
            law = run("size", "law.o", cwd=lib).stdout.splitlines()[1].split()
            tables = run("size", "lib.o", cwd=lib).stdout.splitlines()[1].split()
            run("gcc", "-std=c99", "-O2", "hwang_3dof.c", "hwang_3dof_law.c", "timer.c", "-lm", "-o", "timer", cwd=lib)
            csv = (tmp / "h" / "hwang-3dof" / f"scenario-{sc}.csv").read_text()
            n, med, worst, state, _ = run(str(lib / "timer"), sc, input=csv).stdout.split()
            print(
                f"  {sc} ({n} periods) {precision:6s}: step median {med} ns, worst {worst} ns (period 1,000,000 ns: "
                f"{1e6 / float(worst):,.0f}x margin at the worst tick); the law's code {law[0]} B, the path's const "
                f"table {tables[0]} B; state {state} B"
            )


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
        hwang(tmp, run)


if __name__ == "__main__":
    main()
