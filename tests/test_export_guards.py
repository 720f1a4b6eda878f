"""The exported flexible-arm controller as something to run an arm with (issue 30): it never reads past
a table, starts at the sensors' origin, faults on bad input with 0 A and no NaN out, runs the Kalman
filter of the sensors a design declares, and its replay harness refuses what it cannot read — all
under AddressSanitizer and UndefinedBehaviorSanitizer."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import without_optimiser

DESIGNS = Path(__file__).resolve().parent.parent / "designs"
SAN = ["-std=c99", "-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
ARMS = ("feliu-two-mass", "feliu-single-mass", "three-mass-arm", "two-mass-observer")

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc (on every machine here and in CI)")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Every flexible arm exported once (with its scenario CSVs from verify): name → (folder, prefix, manifest)."""
    from typer.testing import CliRunner

    from workbench.cli.app import app

    root = tmp_path_factory.mktemp("guards")
    out = {}
    for name in ARMS:
        r = CliRunner().invoke(
            app, ["export", str(without_optimiser(name, root)), "--out", str(root / "c"), "--reports", str(root / "reports"),
                  "--no-measure", "--json"],
        )  # fmt: skip
        assert r.exit_code == 0, r.output
        m = json.loads(r.stdout)
        out[name] = (root / "c" / name, m["prefix"], m, root / "reports" / name)
    return out


def _inputs_of(folder: Path, prefix: str) -> list[str]:
    """The inputs struct's signals, as the compiler sees the header (preprocessed: the fields the design's
    ``_config.h`` compiles in), in their order."""
    header = subprocess.run(
        ["gcc", "-E", "-P", "-x", "c", f"{prefix}.h"], cwd=folder, capture_output=True, text=True, check=True
    ).stdout
    body = header[header.index("typedef struct {", header.index("_params;")) : header.index("_inputs;")]
    return [m.group(1) for m in re.finditer(r"_real (\w+\[?)", body)]


#: The drivers' common start: the library's header and a xorshift generator (the same stream every run).
PRNG = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "PREFIX.h"
static unsigned long long x = 88172645463325252ULL;
static double u01(void) { x ^= x << 13; x ^= x >> 7; x ^= x << 17; return (double)(x >> 11) * (1.0 / 9007199254740992.0); }
"""

HOSTILE = (
    PRNG
    + r"""
static double hostile(double ok) {
    double r = u01();
    if (r < 0.002) return NAN;
    if (r < 0.003) return INFINITY;
    if (r < 0.004) return -INFINITY;
    if (r < 0.005) return 1e300;
    if (r < 0.006) return -1e300;
    if (r < 0.007) return -ok * 1e6;   /* a sign flip, magnified */
    if (r < 0.008) return ok + 2.0;    /* a jump */
    if (r < 0.0085) return 5e-324;     /* a denormal */
    return ok;
}
int main(int argc, char **argv) {
    long ticks = atol(argv[1]), k, faults = 0, resets = 0, moves = 0;
    int sc = 2, nsc = argc - 2;
    const PREFIX_params *p = PREFIX_scenario(argv[sc]);
    PREFIX_state s;
    PREFIX_inputs in, zero;
    PREFIX_outputs out;
    memset(&zero, 0, sizeof zero);
    PREFIX_init(&s, p, &zero);
    for (k = 0; k < ticks; k++) {
        double t = (double)(k % 4000) * 0.003, a = 0.1 * sin(t);
        int j;
        (void)j;
        in.theta_m = hostile(a + 1e-4 * (u01() - 0.5));
FILL
        if (u01() < 0.001) {  /* a move commanded at run time, its goal and time hostile too */
            int code = PREFIX_move(&s, hostile(0.4 * (u01() - 0.5)), hostile(0.1 + u01()));
            if (code < UPPER_MOVE_STARTED || code > UPPER_MOVE_TABLES) { printf("VIOLATION: move code %d\n", code); return 1; }
            moves += code == UPPER_MOVE_STARTED;
        }
        if (u01() < 0.0001) PREFIX_hold(&s);
        PREFIX_step(&s, &in, &out);
        if (!isfinite(out.current) || !isfinite(out.command) || !isfinite(out.theta_mr) || !isfinite(out.estimate)
            || fabs(out.current) > p->current_limit) {
            printf("VIOLATION at tick %ld: current %g command %g theta_mr %g estimate %g fault %d\n", k, out.current,
                   out.command, out.theta_mr, out.estimate, out.fault);
            return 1;
        }
        if (out.fault) {
            faults++;
            if (out.current != 0) { printf("VIOLATION: %g A after fault %d\n", out.current, out.fault); return 1; }
            if (u01() < 0.05) {  /* an operator clears it, sometimes on another scenario */
                sc = 2 + (int)(u01() * nsc) % nsc;
                p = PREFIX_scenario(argv[sc]);
                s.p = p;
                PREFIX_reset(&s, &zero);
                resets++;
            }
        }
    }
    printf("%ld %ld %ld %ld\n", ticks, faults, resets, moves);
    return 0;
}
"""
)


def _fill(signals: list[str]) -> str:
    lines = []
    for f in signals:
        if f == "Theta[":
            lines.append("        for (j = 0; j < UPPER_N; j++) in.Theta[j] = hostile(a * (j + 1) / UPPER_N);")
        elif f == "root_strain":
            lines.append("        in.root_strain = hostile(0.05 * sin(3 * t));")
        elif f == "tip_acceleration":
            lines.append("        in.tip_acceleration = hostile(2.0 * sin(5 * t));")
    return "\n".join(lines)


def _san_build(folder: Path, prefix: str, main_c: str, exe: str) -> Path:
    (folder / f"{exe}.c").write_text(main_c)
    p = subprocess.run(
        ["gcc", *SAN, f"{prefix}.c", f"{prefix}_data.c", f"{exe}.c", "-lm", "-o", exe], cwd=folder, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    return folder / exe


@pytest.mark.parametrize("name", ARMS)
def test_a_million_hostile_ticks_under_the_sanitizers(exported, name):
    # NaN, ±inf, ±1e300, magnified sign flips, 2 rad jumps and denormals on every input, about 1 % of
    # ticks each; faults cleared now and then, on any scenario: never a NaN out, never beyond the
    # amplifier's limit, 0 A while faulted, no sanitizer report.
    folder, prefix, m, _ = exported[name]
    src = HOSTILE.replace("FILL", _fill(_inputs_of(folder, prefix))).replace("UPPER", prefix.upper()).replace("PREFIX", prefix)
    exe = _san_build(folder, prefix, src, "hostile")
    # a QP scenario re-solves its QP at every start's tuning tick (2 ms, 10 ms under ASan): 10,000 ticks of it
    qp = [sc for sc in m["scenarios"] if sc.endswith("-qp")]
    runs = [("1000000", [sc for sc in m["scenarios"] if sc not in qp])] + ([("10000", qp)] if qp else [])
    import workbench

    online = {sc.name for sc in workbench.load_design(DESIGNS / f"{name}.toml").scenarios if getattr(sc, "moves", ())}
    for ticks_asked, scenarios in runs:
        r = subprocess.run([str(exe), ticks_asked, *scenarios], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0 and r.stderr == "", r.stdout + r.stderr
        ticks, faults, resets, moves = map(int, r.stdout.split())
        assert ticks == int(ticks_asked) and faults > ticks // 100 and resets > ticks // 10_000  # the faults were exercised
        assert moves > 0 or not set(scenarios) & online  # and the run-time moves, where a scenario takes them


def test_the_sensors_the_design_declares(exported):
    # The inputs struct has exactly the design's [sensors] measured: Θ for the papers' files, the encoder
    # and the root gauge for the observer's (no Θ).
    for name in ARMS:
        folder, prefix, _, _ = exported[name]
        signals = _inputs_of(folder, prefix)
        assert signals == (["theta_m", "root_strain"] if name == "two-mass-observer" else ["theta_m", "Theta["]), name


def _replay(folder: Path, prefix: str, scenario: str, text: str, exe: Path):
    return subprocess.run([str(exe), scenario], input=text, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def harnesses(exported):
    """The replay harness of every arm under the sanitizers."""
    out = {}
    for name, (folder, prefix, _, _) in exported.items():
        p = subprocess.run(
            ["gcc", *SAN, f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_replay.c", "-lm", "-o", "replay_san"],
            cwd=folder,
            capture_output=True,
            text=True,
        )
        assert p.returncode == 0, p.stderr
        out[name] = folder / "replay_san"
    return out


@pytest.mark.parametrize("name", ARMS)
def test_ten_times_a_scenario_holds_the_goal(exported, harnesses, name):
    # Every exported scenario, then nine times its length more with the sensors frozen at their last
    # reading: no sanitizer report, the current finite, within the limit, and settled (the last 100
    # ticks within 1e-9 A of each other) — the controller holds its goal past its tables.
    import workbench

    folder, prefix, m, reports = exported[name]
    limit = workbench.load_design(DESIGNS / f"{name}.toml").motor.current_limit
    for sc in m["scenarios"]:
        text = (reports / f"scenario-{sc}.csv").read_text()
        lines = text.rstrip("\n").split("\n")
        last = next(ln for ln in reversed(lines[1:]) if "," in ln)
        r = _replay(folder, prefix, sc, "\n".join(lines + [last] * (9 * (len(lines) - 1))) + "\n", harnesses[name])
        assert r.returncode == 0 and r.stderr == "", (sc, r.stderr[-2000:])
        rows = list(csv.DictReader(r.stdout.splitlines()))
        assert len(rows) == 10 * (len(lines) - 1)
        i = np.array([float(x["current_replay"]) for x in rows])
        assert np.all(np.isfinite(i)) and np.max(np.abs(i)) <= limit, sc
        assert np.ptp(i[-100:]) <= 1e-9, (sc, np.ptp(i[-100:]))


def test_the_observer_design_replays_the_engine(exported):
    # The Kalman filter in C (the design's encoder and root gauge): the replayed current is the engine's
    # to 1e-9 relative (the flexible arm's rule, tests/test_export.py).
    folder, prefix, m, reports = exported["two-mass-observer"]
    exe = folder / "replay_plain"
    subprocess.run(
        ["gcc", "-std=c99", "-O2", f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_replay.c", "-lm", "-o", str(exe)],
        cwd=folder,
        check=True,
    )
    for sc in m["scenarios"]:
        r = subprocess.run([str(exe), sc], stdin=open(reports / f"scenario-{sc}.csv"), capture_output=True, text=True, check=True)
        rows = list(csv.DictReader(r.stdout.splitlines()))
        a = np.array([float(x["current"]) for x in rows])
        b = np.array([float(x["current_replay"]) for x in rows])
        assert len(rows) > 500 and all(x["fault_replay"] == "0" for x in rows)
        assert np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-3 * np.max(np.abs(a)))) <= 1e-9, sc
        assert "root_strain_measured" in rows[0] and "theta_1_estimated" in rows[0]


START = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "PREFIX.h"
int main(void) {
    const PREFIX_params *p = PREFIX_scenario("SCENARIO");
    PREFIX_state s, z;
    PREFIX_inputs in, zero;
    PREFIX_outputs out, oz;
    int k, j;
    memset(&in, 0, sizeof in);
    memset(&zero, 0, sizeof zero);
    in.theta_m = 1.0;                       /* the encoder at 1 rad at power-up */
    for (j = 0; j < UPPER_N; j++) in.Theta[j] = 1.0;
    PREFIX_init(&s, p, &in);
    PREFIX_init(&z, p, &zero);
    for (k = 0; k < 50; k++) {               /* the same as starting at 0 from 0: no current step */
        PREFIX_step(&s, &in, &out);
        PREFIX_step(&z, &zero, &oz);
        if (out.current != oz.current || out.fault) { printf("start differs at %d: %g vs %g\n", k, out.current, oz.current); return 1; }
    }
    in.theta_m = NAN;                        /* one NaN from the encoder: fault and 0 A on that tick */
    PREFIX_step(&s, &in, &out);
    if (out.fault != UPPER_FAULT_NOT_FINITE || out.current != 0) { printf("NaN: fault %d current %g\n", out.fault, out.current); return 1; }
    in.theta_m = 1.0;                        /* latched: good readings do not clear it */
    PREFIX_step(&s, &in, &out);
    if (out.fault != UPPER_FAULT_NOT_FINITE || out.current != 0) { printf("latch: fault %d\n", out.fault); return 1; }
    in.theta_m = 1.0 + 10.0;                 /* reset at the sensors as they read: the origin moves */
    PREFIX_reset(&s, &in);
    PREFIX_step(&s, &in, &out);
    if (out.fault || !isfinite(out.current)) { printf("reset: fault %d\n", out.fault); return 1; }
    in.theta_m += 1.5;                       /* an encoder jump beyond the motor's top speed over one tick */
    PREFIX_step(&s, &in, &out);
    if (out.fault != UPPER_FAULT_JUMP || out.current != 0) { printf("jump: fault %d\n", out.fault); return 1; }
    PREFIX_reset(&s, &in);
    for (j = 0; j < UPPER_N; j++) in.Theta[j] = 1.0 + 7.0;   /* beyond a whole turn from the origin */
    PREFIX_step(&s, &in, &out);
    if (out.fault != UPPER_FAULT_RANGE || out.current != 0) { printf("range: fault %d\n", out.fault); return 1; }
    printf("ok\n");
    return 0;
}
"""


def test_start_up_faults_and_reset(exported):
    # Power-up with the encoder and the masses at 1 rad: the same currents as starting from 0 (no step);
    # one NaN from the encoder gives the fault NOT_FINITE and 0 A on that very tick, latched until reset;
    # a jump beyond the motor's top speed is JUMP, an angle beyond a whole turn from the origin RANGE.
    folder, prefix, m, _ = exported["feliu-two-mass"]
    src = START.replace("SCENARIO", m["scenarios"][0]).replace("UPPER", prefix.upper()).replace("PREFIX", prefix)
    exe = _san_build(folder, prefix, src, "start")
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok" and r.stderr == "", r.stdout + r.stderr


def _corpus(good: str) -> dict[str, tuple[str, str | None]]:
    """Hostile replay input → (the text, a phrase its one stderr line must hold; None: it is read)."""
    head, first, *rest = good.split("\n")
    n = head.count(",") + 1
    return {
        "a short first row": (f"{head}\n{','.join(first.split(',')[:3])}\n", "row 2 has 3 fields"),
        "a long row": (f"{head}\n{first},1\n", f"row 2 has {n + 1} fields"),
        "an empty first line": (f"\n{head}\n{first}\n", "no header row"),
        "no input at all": ("", "no header row"),
        "a NUL byte": (f"{head}\n{first[:5]}\0{first[5:]}\n", "row 2 holds a NUL byte"),
        "garbage after the header": (f"{head}\nthis is not a record\n", "row 2 has 1 fields"),
        "a word in a number's place": (f"{head}\n" + ",".join(["abc"] * n) + "\n", "is not a number"),
        "a megabyte line": (f"{head}\n{first}\n" + "9" * 1_000_000 + "\n", "row 3 has 1 fields"),
        "three hundred columns": (
            ",".join([head] + [f"x{i}" for i in range(300)]) + "\n" + ",".join([first] + ["0"] * 300) + "\n",
            None,
        ),
        "the columns missing": ("a,b,c\n1,2,3\n", "has no column motor"),
    }


@pytest.mark.parametrize("name", ["feliu-two-mass", "two-mass-observer"])
def test_the_replay_harness_refuses_bad_records(exported, harnesses, name):
    # The probe's corpus (issue 30): every hostile record is one stderr line naming the row, exit 2, or is
    # read whole (300 extra columns); nothing for the sanitizers to report.
    folder, prefix, m, reports = exported[name]
    good = (reports / f"scenario-{m['scenarios'][0]}.csv").read_text()
    for what, (text, phrase) in _corpus(good).items():
        r = subprocess.run([str(harnesses[name]), m["scenarios"][0]], input=text.encode(), capture_output=True, timeout=600)
        err = r.stderr.decode(errors="replace")
        if phrase is None:
            assert r.returncode == 0 and err == "", (what, err)
            assert len(r.stdout.decode().splitlines()) == 2, what
        else:
            assert r.returncode == 2 and len(err.strip().splitlines()) == 1 and phrase in err, (what, err)


def test_an_export_replaces_the_earlier_one_whole(tmp_path):
    # --prefix a, then --prefix b into one folder: a's files go, so README's `gcc *.c` builds.
    from typer.testing import CliRunner

    from workbench.cli.app import app

    args = [
        "export",
        str(DESIGNS / "two-mass-observer.toml"),
        "--out",
        str(tmp_path / "c"),
        "--reports",
        str(tmp_path / "r"),
        "--no-measure",
    ]
    for prefix in ("a", "b"):
        assert CliRunner().invoke(app, [*args, "--prefix", prefix]).exit_code == 0
    folder = tmp_path / "c" / "two-mass-observer"
    assert sorted(p.name for p in folder.iterdir()) == [
        "README.md",
        "b.c",
        "b.h",
        "b_config.h",
        "b_data.c",
        "b_replay.c",
        "b_timing.h",
        "export.json",
    ]
    p = subprocess.run("gcc -std=c99 -O2 *.c -lm -o replay", shell=True, cwd=folder, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


STUBS = r"""
#define TI_SECONDS 0.003
double encoder_read_rad(void) { return 0.0; }
double mass_angle_read_rad(int j) { return 0.0 * j; }
double strain_gauge_read(void) { return 0.0; }
double accelerometer_read(void) { return 0.0; }
void amplifier_write_amperes(double i) { (void)i; }
void amplifier_disable(void) {}
void timer_start_periodic(double T, void (*f)(void)) { (void)T; f(); }
void tick(void);
void start(void);
"""


@pytest.mark.parametrize("name", ["feliu-two-mass", "two-mass-observer"])
def test_the_readme_skeleton_compiles(exported, name):
    # The README's timer-interrupt skeleton, with the hardware stubbed, compiles warning-free against the
    # library: its inputs are the design's.
    folder, prefix, _, _ = exported[name]
    text = (folder / "README.md").read_text()
    code = text.split("```c\n", 1)[1].split("```", 1)[0]
    head, rest = code.split("\n", 1)
    (folder / "skeleton.c").write_text(head + "\n" + STUBS + rest + "\nint main(void) { start(); return 0; }\n")
    p = subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wno-missing-prototypes", f"{prefix}.c", f"{prefix}_data.c", "skeleton.c", "-lm",
         "-o", "skeleton"],
        cwd=folder, capture_output=True, text=True,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "Signs" in text and f"{prefix}_reset" in text and "_FAULT_NOT_FINITE" in text


HWANG_HOSTILE = (
    PRNG
    + r"""
static double hostile(double ok) {
    double r = u01();
    if (r < 0.002) return NAN;
    if (r < 0.003) return INFINITY;
    if (r < 0.004) return 1e30;
    if (r < 0.005) return -ok * 1e6;
    if (r < 0.006) return ok + 0.5;   /* the probe's 0.5 rad encoder jump */
    return ok;
}
int main(int argc, char **argv) {
    long ticks = atol(argv[1]), k, faults = 0;
    const PREFIX_params *p = PREFIX_scenario(argv[2]);
    static PREFIX_state s;
    PREFIX_inputs in;
    PREFIX_outputs out;
    int j;
    PREFIX_init(&s, p);
    for (k = 0; k < ticks; k++) {
        double t = (double)(k % 2000) * 0.01;
        for (j = 0; j < 3; j++) { in.q[j] = hostile(0.5 + 0.1 * sin(t + j)); in.dq[j] = hostile(0.1 * cos(t + j)); }
        PREFIX_step(&s, &in, &out);
        for (j = 0; j < 3; j++)
            if (!isfinite(out.torque[j]) || fabs(out.torque[j]) > p->torque_limit[j]) { printf("VIOLATION %ld\n", k); return 1; }
        if (out.fault) {
            faults++;
            if (out.torque[0] != 0 || out.torque[1] != 0 || out.torque[2] != 0) { printf("torque after fault\n"); return 1; }
            if (u01() < 0.05) PREFIX_reset(&s);
        }
    }
    printf("%ld %ld\n", ticks, faults);
    return 0;
}
"""
)


def test_hwangs_law_under_hostile_input(hwang_verified, tmp_path):
    # The probe's reproductions on the manipulator (issue 30, items 8 and 11): one NaN in q or inf in q̇
    # made every later torque NaN, 1e30 q̇ commanded 8e91 N·m, a 0.5 rad jump 2.4e6 N·m. Now each is a
    # latched fault with 0 N·m, every torque within the limit the export states (the design has none:
    # twice the verified peak), under ASan/UBSan over 10⁶ periods. (The session's verify of the design, through
    # the export stage the CLI runs.)
    from workbench.stages.export import export

    lib = export(hwang_verified)
    folder, prefix = tmp_path / "c", lib.prefix
    folder.mkdir()
    for name, text in lib.files.items():
        (folder / name).write_text(text)
    m = {"scenarios": list(lib.scenarios)}
    assert "no [controller] torque_limit: 2 times the verified peak" in (folder / f"{prefix}_config.h").read_text()
    (folder / "hostile.c").write_text(HWANG_HOSTILE.replace("PREFIX", prefix))
    p = subprocess.run(["gcc", *SAN, f"{prefix}.c", f"{prefix}_data.c", f"{prefix}_law.c", "hostile.c", "-lm", "-o", "hostile"], cwd=folder,
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 0, p.stderr
    r = subprocess.run([str(folder / "hostile"), "1000000", m["scenarios"][0]], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "", r.stdout + r.stderr
    ticks, faults = map(int, r.stdout.split())
    assert ticks == 1_000_000 and faults > 10_000


def _as_wb(text: str, prefix: str) -> str:
    """A generated file of the library ``prefix`` renamed to the fixed sources' own prefix ``wb``."""
    text = re.sub(rf"\b{prefix}(?=[_.])", "wb", text)
    return re.sub(rf"\b{prefix.upper()}(?=_)", "WB", text)


def test_the_fixed_sources_compile_as_they_are(exported, tmp_path):
    # The C logic is real files in the package (workbench/export/c/), compiled here as they are, warning-free,
    # against each exported arm's generated config and data (renamed to the prefix wb): the papers' arms
    # (every Θ measured; the QP compiled in for feliu-two-mass), the observer's (the root gauge), and a
    # config with the accelerometer too (a compile of the branch no shipped design takes). An export's
    # fixed files are the package's with the one substitution: nothing else differs.
    from workbench.export import C_SOURCES, fixed_source

    pkg = C_SOURCES / "arm"
    flags = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", f"-I{pkg}", f"-I{C_SOURCES}"]
    variants = {}
    for name, (folder, prefix, _, _) in exported.items():
        for fixed, written in (("wb.h", f"{prefix}.h"), ("wb.c", f"{prefix}.c"), ("wb_replay.c", f"{prefix}_replay.c")):
            assert (folder / written).read_text() == fixed_source(f"arm/{fixed}", prefix), written
            assert _as_wb((folder / written).read_text(), prefix) == (pkg / fixed).read_text(), written
        variants[name] = {f: _as_wb((folder / f"{prefix}{f[2:]}").read_text(), prefix) for f in ("wb_config.h", "wb_data.c")}
    cfg = variants["two-mass-observer"]["wb_config.h"]
    assert "#define WB_HAS_ROOT_STRAIN 1" in cfg and "#define WB_HAS_TIP_ACCELERATION 0" in cfg
    variants["observer-with-accelerometer"] = {
        "wb_config.h": re.sub(r"#define WB_SENSORS (\d+)", lambda m: f"#define WB_SENSORS {int(m.group(1)) + 1}", cfg).replace(
            "#define WB_HAS_TIP_ACCELERATION 0", "#define WB_HAS_TIP_ACCELERATION 1"
        ),
        "wb_data.c": variants["two-mass-observer"]["wb_data.c"],
    }
    assert "#define WB_QP_N 0" not in variants["feliu-two-mass"]["wb_config.h"]  # the QP's section is compiled
    for name, files in variants.items():
        d = tmp_path / name
        d.mkdir()
        for f, text in files.items():
            (d / f).write_text(text)
        for main in ("wb_replay.c", "wb_sil.c"):
            srcs = [str(pkg / "wb.c"), "wb_data.c", str(pkg / main)]
            p = subprocess.run([*flags, f"-I{d}", *srcs, "-lm", "-o", "a.out"], cwd=d, capture_output=True, text=True)
            assert p.returncode == 0 and p.stderr == "", f"{name}, {main}: {p.stderr}"
