"""``workbench export``: the designed controllers as C99 for the real-time target.

Owns: the C generator (:mod:`workbench.export.c_arm`) and the replay harness. It reads
the numbers the engine ran (a scenario run's ``controller`` and ``loop``), so the C
controller is the simulated one, not a copy typed by hand. May import: numpy,
``workbench.control``, ``workbench.errors``; it runs no design and no simulation itself.
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass

__all__ = ["ExportResult", "check_prefix", "PRECISIONS", "c_comment", "timing_c", "interface_readme"]

PRECISIONS = ("double", "float")
_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long register "
    "restrict return short signed sizeof static struct switch typedef union unsigned void volatile while _Bool _Complex "
    "_Imaginary main".split()
)


def check_prefix(prefix: str) -> None:
    """A prefix names C functions and types: an identifier, not a keyword, ≤ 31 characters."""
    from workbench.errors import OptionError

    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,30}", prefix) or prefix in _C_KEYWORDS or keyword.iskeyword(prefix):
        raise OptionError(
            f"{prefix!r} is not a C identifier for the library",
            key="--prefix",
            expected="letters, digits and _, not starting with a digit, at most 31 characters, not a C keyword",
        )


@dataclass(frozen=True)
class ExportResult:
    """The C library of one design: ``files`` by name, the scenarios exported and those left out."""

    design: str
    prefix: str
    precision: str
    files: dict
    scenarios: tuple[str, ...]
    skipped: dict


#: Repetitions of the whole record in the replay harness's timing mode (the best repetition's median and worst tick).
TIMING_REPS = 200


def c_comment(text: str) -> str:
    """``text`` (a file's path) fit for a C comment: no ``*/`` to end it, no control character to break
    its line, at most 200 characters."""
    safe = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text)).replace("*/", "*\\/")
    return safe if len(safe) <= 200 else safe[:197] + "..."


def timing_c(prefix: str, sink: str, init: str = "{prefix}_init(&s, p)", before: str = "") -> str:
    """The replay harness's timing mode, the same C for every kind: ``replay SCENARIO --time < CSV`` keeps
    every row's inputs, then runs init and every step over them TIMING_REPS times, timing each step with
    CLOCK_MONOTONIC, and prints ``ticks median_ns worst_ns sizeof(state)`` of the best repetition.
    ``sink``: an output summed so that the compiler keeps the steps; ``init``: the call that starts
    the state ``s`` of scenario ``p`` (``rows``, the inputs, are in scope); ``before``: a call made
    before each step, untimed (the scenario's run-time moves)."""
    return f"""
#define MAXROWS 200000
static {prefix}_inputs rows[MAXROWS];
static double ticks[MAXROWS];

static double now(void) {{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}}

static int by_value(const void *a, const void *b) {{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}}

static int time_steps(const {prefix}_params *p, int n) {{
    static {prefix}_state s;
    double best_median = 1e300, best_worst = 1e300, sink = 0.0;
    int rep, j;
    if (n == 0) return 2;
    for (rep = 0; rep < {TIMING_REPS}; rep++) {{
        {prefix}_outputs out;
        {init.format(prefix=prefix)};
        for (j = 0; j < n; j++) {{
            {(before.format(prefix=prefix) + ";") if before else ""}
            double a = now();
            {prefix}_step(&s, &rows[j], &out);
            ticks[j] = now() - a;
            sink += (double)out.{sink};
        }}
        qsort(ticks, (size_t)n, sizeof ticks[0], by_value);
        if (ticks[n / 2] < best_median) best_median = ticks[n / 2];
        if (ticks[n - 1] < best_worst) best_worst = ticks[n - 1];
    }}
    printf("%d %.0f %.0f %lu %g\\n", n, best_median, best_worst, (unsigned long)sizeof({prefix}_state), sink);
    return 0;
}}
"""


def interface_readme(r: ExportResult) -> str:
    """The README written beside the library: its interface, the conventions where the wiring happens,
    start-up, faults, and how to build and replay it."""
    p = r.prefix
    P = p.upper()
    header = r.files.get(f"{p}.h", "")
    observer = " root_strain;" in header or " tip_acceleration;" in header
    source = r.files.get(f"{p}.c", "")
    online = [s for s in r.scenarios if re.search(rf"{p}_scenario_{s.replace('-', '_')} = {{[^;]*\.online = 1", source)]
    first = online[0] if online else r.scenarios[0]  # the skeleton runs the scenario that takes moves, if one does
    sc0 = first.replace("-", "_")
    reads = ["    in.theta_m = encoder_read_rad();"]
    if observer:
        if " root_strain;" in header:
            reads.append(
                "    in.root_strain = strain_gauge_read();          /* the root moment C_t of (3), the design's torque unit */"
            )
        if " tip_acceleration;" in header:
            reads.append("    in.tip_acceleration = accelerometer_read();    /* the tip's angular acceleration, rad/s^2 */")
    else:
        reads.append(f"    for (j = 0; j < {P}_N; j++) in.Theta[j] = mass_angle_read_rad(j);")
    lines = [
        f"# `{p}`: the controllers of design `{r.design}` as C99",
        "",
        "Generated by `workbench export` from the numbers `workbench verify` simulated: do not edit, re-export after a",
        f"design change. Every real is `{r.precision}` (`{p}_real`). No `malloc`, no mutable globals (the scenarios'",
        "parameters and reference tables are `const` data); links only libm.",
        "",
        "## Conventions (where the wiring happens)",
        "",
        "* **Signs**: a positive current gives a positive motor torque K·i and turns the motor to a positive θ_m. Every",
        "  angle is measured from the hub's reference line, positive the same way; the design's model (1)–(3) says how",
        "  each mass angle Θ_i and the coupling moment C_t relate to it. Check one by hand: a small positive current at",
        "  rest must increase the encoder's reading.",
        "* **Units**: angles rad, current A (after the amplifier's limit: `out.current` is what to command), the root",
        "  moment in the design file's torque unit, the tip acceleration in rad/s², the payload estimate in its mass unit.",
        "* **The inputs** are exactly the sensors the design declares (`[sensors] measured`): "
        + (
            "the encoder and the Kalman filter's sensors; the filter, run inside `step`, estimates Θ and Θ̇."
            if observer
            else "the encoder and every mass angle Θ_i."
        ),
        "* **One tick** every base period T_i (the inner loop's; `Ti` in the parameters): read the sensors, call",
        f"  `{p}_step`, write `out.current` to the amplifier — in that order, as early in the tick as possible (the",
        "  design's computation delays are those the engine simulated: one inner and the outer delay of the file).",
        "",
        "## Start-up, the end of a move, faults",
        "",
        f"* `{p}_init(&s, params, &first)` takes the sensors as they read at power-up as the origin (the arm at rest",
        "  there): no current step at start. `NULL` for `first` means the sensors' own zero (the arm must be at rest",
        "  there: the replay harness uses it, the records being in those coordinates).",
        "* After a scenario's last tick the references hold their final values: the controller holds the goal for as",
        "  long as it runs (no table is read past its end).",
        "* Every input is checked every tick: not finite, beyond its range from the origin (`angle_range`, a whole turn",
        "  or four times the longest move; `sensor_range`), or an encoder step larger than the motor can turn in one",
        "  tick (`jump_max`: its top speed K·i_max/V over T_i and two counts). A fault latches: `out.current` is 0 from",
        f"  that tick on, `out.fault` names it ({P}_FAULT_NOT_FINITE, _RANGE, _JUMP, _NUMERIC), and `{p}_reset(&s, &now)`",
        "  starts again, at rest, from the sensors as they read then. No NaN leaves `step`; |`out.current`| never",
        "  exceeds the amplifier's limit. What to do on a fault is the application's: open the amplifier's enable,",
        "  brake, and reset only once the cause is understood.",
        "",
        "## A skeleton for a timer interrupt",
        "",
        "```c",
        f'#include "{p}.h"',
        f"static {p}_state s;",
        "",
        "void start(void) {",
        f"    {p}_inputs first;",
        "    int j;",
        "    (void)j;",
        *[ln.replace("in.", "first.") for ln in reads],
        f'    {p}_init(&s, &{p}_scenario_{sc0}, &first);   /* or {p}_scenario("{first}") */',
        "    timer_start_periodic(TI_SECONDS, tick);          /* T_i: the params' Ti */",
        "}",
        *(
            [
                "",
                "int go_to(double goal_rad, double seconds) {        /* from the application, between ticks */",
                f"    return {p}_move(&s, goal_rad, seconds);        /* {P}_MOVE_STARTED, or why not */",
                "}",
            ]
            if online
            else []
        ),
        "",
        "void tick(void) {                                  /* the timer's interrupt, every T_i */",
        f"    {p}_inputs in;",
        f"    {p}_outputs out;",
        "    int j;",
        "    (void)j;",
        *reads,
        f"    {p}_step(&s, &in, &out);",
        "    amplifier_write_amperes(out.current);",
        "    if (out.fault) amplifier_disable();              /* and report out.fault */",
        "}",
        "```",
        "",
        "`step` runs, in order: the input checks; "
        + ("the Kalman filter's correction from the sensors; " if observer else "")
        + "the estimator's low-pass and the payload estimator (Sec. 5.1); at tick `k_est` the",
        "tuning of Sec. 5.2 ((35)/(36), the poles re-placed, the QP feedforward re-solved, or none); every `ko`-th tick the tip controller (the general scheme with its",
        "phases and the feedforward (21) from the reference tables, or the minimum-phase loop (7)/(27)) and its",
        "computation delay; the inner loop of Fig. 3 with its delay; the compensation (4); the amplifier's limit"
        + ("; the filter's prediction." if observer else "."),
        "The reference tables (`ref_p`, `ref_s`, `Th_p`, `Th_s`, `cmd1`, `p0`, `p2`) hold the filtered profile per",
        "base tick, already advanced by the outer delay, as the simulation precomputes them. The worst step measured",
        "here is in `export.json` (`measured`); a slow target must fit it within T_i.",
        "",
        "Scenarios exported (one `const` parameter set each): " + ", ".join(f"`{s}`" for s in r.scenarios) + ".",
    ]
    if online:
        lines += [
            "",
            "## Moves at run time",
            "",
            f"The parameters of {', '.join(f'`{s}`' for s in online)} (a scenario with `moves` in the design file: `online = 1`)",
            f"play no table: `{p}_move(&s, goal_rad, move_time_s)` starts a move from rest at the last goal (the origin",
            "after `init`) to `goal_rad`, with the design's profile (Fig. 6) and feedforward (21) generated inside `step`",
            "(workbench/control/moves.py, step for step). The move starts on the next `step`; that tick's outer sample",
            f"reads the profile's start. `{p}_moving(&s)` is 1 until the profile rests at its goal, which the controller",
            f"then holds. Refused with nothing changed: while a move runs ({P}_MOVE_BUSY: one at a time, not queued), a",
            f"goal or time not finite, a time ≤ 0 or beyond {P}_MOVE_TIME_MAX s, a goal beyond half `angle_range`",
            f"({P}_MOVE_BAD), after a fault ({P}_MOVE_FAULTED), on a scenario of tables ({P}_MOVE_TABLES). The time is",
            f"rounded to the outer grid (2·To). `{p}_hold(&s)` stops at once where the profile is (velocity and",
            f"acceleration dropped to 0: a stop, not a smooth motion). `{p}_play_scenario(&s)` issues the scenario's own",
            "moves at their ticks (the replay harness calls it before each `step`).",
        ]
    if f"{p}_qp_work" in r.files.get(f"{p}.h", ""):
        lines += [
            "",
            "The QP feedforward (`qp = 1` scenarios): phase 1 plays the nominal optimum (`cmd1`); at `k_est` `step` poses",
            "the QP at the estimated tip mass and solves it exactly (Goldfarb–Idnani's dual active set from the nominal",
            "optimum's active set, in double whatever the precision), and phase 3 plays the result. That tick is far",
            "slower than the others (`export.json`, `measured.worst_tick`); the commands are first needed at phase 3, so",
            "a slow target can run the solve in a background task during phase 2. `s.qp_status`: 1 solved",
            "(`s.qp_steps` dual steps), -1 failed (the nominal commands kept). The state holds the QP's workspace.",
            "Compiled without floating-point contraction (`-std=c99`, or `-ffp-contract=off`), it runs the simulation's",
            "own loops in the same order; its commands agree with the simulation's to the QP's conditioning (1e-11 rad:",
            "its data, the estimate and the model at it, carry the last bits of sums that move with the CPU).",
        ]
    if r.skipped:
        lines += ["", "Not exported yet:"] + [f"- `{k}`: {v}." for k, v in r.skipped.items()]
    lines += [
        "",
        "Build and replay a scenario CSV that `workbench verify` wrote (adds `current_replay`, `command_replay`,",
        "`theta_mr_replay`, `estimate_replay`, `fault_replay` beside the recorded columns; a row it cannot read is",
        "one line naming the row, exit 2):",
        "",
        "```sh",
        f"gcc -std=c99 -Wall -Wextra -Werror -pedantic -O2 {p}.c {p}_replay.c -lm -o replay",
        f"./replay {r.scenarios[0]} < reports/{r.design}/scenario-{r.scenarios[0]}.csv > replayed.csv",
        f"./replay {r.scenarios[0]} --time < reports/{r.design}/scenario-{r.scenarios[0]}.csv   # ticks, median and worst step (ns), sizeof(state)",
        "```",
        "",
    ]
    return "\n".join(lines)
