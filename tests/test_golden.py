"""Every number the workbench prints stays what it was: the outputs of ``design --json`` and
``verify --json`` on the shipped designs against the stored ones (``tests/golden/``, made by
``tests/golden/make_golden.py`` at the commit in its PROVENANCE.json).

Each number is held to a tolerance its problem's conditioning justifies, never to the last bits
one machine produced (another CPU makes OpenBLAS pick other kernels, and numba's LLVM other
instructions; ``.ci/run`` re-runs this file under another OpenBLAS core type and generic numba
code). The rule, by what a number is (:func:`rule_for`):

- **designed quantities** (gains, poles, zeros, frequencies, margins, filter coefficients, the
  loop analysis): 1e-9 relative (``RTOL``). A scalar that is a numerical zero (|x| < 1e-14) passes
  against another; in a vector, matrix or list of poles an entry passes within 1e-11 of the
  list's largest magnitude (``LIST_FLOOR``): the imaginary part of a real pole or the real part
  of an undamped one is round-off of the eigenvalue solver, not a designed number. Poles and
  zeros are compared as complex numbers, |Δp| ≤ 1e-9·|p| + floor.
- **poles of the sampled loop given in s** (``loop.equivalent_s_poles``, log(z)/T) are compared in
  z: a pole z near 0 is determined to ~1e-13 in z, which log(z)/T turns into a relative error
  1/(|z|·|log z|) times larger; so |Δs| ≤ 1e-9·|s| + ``Z_FLOOR``/(|z|·T).
- **simulated figures** (a scenario's errors, residuals, times, estimates; the inner loop's
  responses with friction; the identification run; Hwang's runs and study): 1e-7 relative
  (``SIM_RTOL``). The friction events (stick, slip) of a run amplify a last-bit difference of the
  design by about 1e4 (measured on three kernels: 1e-13 in a gain gives up to 7e-10 in a
  four-phase run's residual), and a run is as reproducible as its events. A figure near zero (the
  residual of an arm come to rest: 4e-7 rad) passes within 1e-10 absolute (``SIM_ATOL``, in rad,
  A or s): 1e-9 of the runs' scale (moves of 0.1-0.2 rad, currents of 1-2 A); measured up to 6e-12.
  A design whose encoder counts (``[sensors] encoder_resolution`` > 0) runs a discontinuous loop:
  once a last-bit difference moves a reading across a count, the rest of the run differs by a count
  and more (measured: the observer design's residuals under another kernel). Its simulated figures
  are not compared; its checks' verdicts and everything designed are (``_without_run_figures``).
- **residuals and solver accuracies** (Riccati residual, the feedforward's low-order residual,
  OSQP's distance from the exact QP optimum, the placement deviation of exact pole placement,
  Hwang's (48) check, the MRAC Lyapunov residual): compared as "below a bound" (``BOUNDS``), not
  as values — their value is round-off.
- **relative differences from a printed number** (``paper[].rel_diff``, a check's ``max relative
  deviation``): 1e-9 absolute, the tolerance of the numbers they compare.
- **the inner-loop optimum** (``inner.optimised``, ``inner.at_paper_ratio.optimised``): the
  bisection's feasibility solves are local (SLSQP from grid starts), and whether one succeeds at
  the bracket's edge follows the last bits, so the settling time it reaches is held to three steps
  of its grid (``inner.solver.resolution``; measured: the printed-ratio optimum moved by two on
  another CPU). The controller it returns is one feasible point of many: it is not compared
  here; ``tests/test_inner_loop.py`` checks that it meets the specification and beats the paper's.
- **how a solver got there** (iteration and solve counts): not compared (``PATH``).

Strings, flags and integers are compared exactly. Keys that name where a run wrote its files
(``report``, ``design.file``) are not numbers of the design. ``test_a_change_of_1e8_is_seen``
shows that every designed number, moved by 1e-8 relative, fails the comparison.
"""

from __future__ import annotations

import cmath
import copy
import json
import math
import re
from pathlib import Path

import pytest
from conftest import SHIPPED

import workbench

GOLDEN = Path(__file__).resolve().parent / "golden"
SKIP = {"report", "design.file"}

RTOL = 1e-9
SIM_RTOL = 1e-7
SIM_ATOL = 1e-10
ATOL = 1e-14
LIST_FLOOR = 1e-11
Z_FLOOR = 1e-11
REL_DIFF_ATOL = 1e-9
OPTIMUM_STEPS = 3

#: Residuals and solver accuracies: the value must stay below the bound (regular expressions on the
#: dotted key, list indices as ``#``).
BOUNDS = {
    r"outer\.riccati_residual": 1e-9,  # relative; the design warns above 1e-8
    r"feedforward\.low_order_residual\.#": 1e-10,  # 1 − g_n·ĝ_n's s⁰..s² coefficients (relative): the triple zero
    r"feedforward\.qp\.osqp_distance": 1e-9,  # rad; README: OSQP lands within 9e-11 of the exact optimum
    r"adaptation\.max_deviation\.poles": 1e-12,  # exact placement of the nominal poles
    r"dynamics\.check_48\..*": 1e-12,  # the derived dynamics against (48) as printed
    r"mrac\.lyapunov_residual": 1e-12,
    r"outer\.sampled\.gradient_norm": 1e-7,  # the sampled design's stationarity (its solve's own bound)
}
#: How a solver got there: not results.
PATH = (
    r"inner\.solver\.(feasibility_solves|bisection_steps)",
    r"feedforward\.qp\.(iterations|exact_steps)",
    r"outer\.sampled\.iterations",
    r"tune\.evaluations",
    r"inner\.optimised_reused",  # computed or read from the optimiser's disk cache: the same optimum either way
)
#: The optimiser's reached settling times (held to OPTIMUM_STEPS grid steps) and its returned point (not compared).
OPTIMUM_TIMES = (r"inner\.(at_paper_ratio\.)?optimised\.settling_time", r"inner\.solver\.bracket\.#")
OPTIMUM_POINT = r"inner\.(at_paper_ratio\.)?optimised\..*"
#: Simulated figures.
SIMULATED = (
    r"scenarios\.#\.(?!loop\.).*",
    r"inner\.(at_paper_ratio\.)?friction.*",
    r"identification\.#\..*",
    r"study\..*",
)
REL_DIFF = (r"paper\.#\.rel_diff", r".*\.max relative deviation")
POLE_LIST = re.compile(r"(^|\.)[a-z_]*(poles|zeros|roots)(\.[a-z_-]+)?(\.#)*$")


def _pattern(where: str) -> str:
    return re.sub(r"\.\d+(?=\.|$)", ".#", where)


def rule_for(where: str) -> str:
    """The comparison a number at dotted key ``where`` gets: "bound", "path", "optimum",
    "optimum-point", "simulated", "rel-diff" or "designed"."""
    p = _pattern(where)
    full = lambda rx: re.fullmatch(rx, p) is not None  # noqa: E731
    if any(full(rx) for rx in BOUNDS):
        return "bound"
    if any(full(rx) for rx in PATH):
        return "path"
    if any(full(rx) for rx in OPTIMUM_TIMES):
        return "optimum"
    if full(OPTIMUM_POINT):
        return "optimum-point"
    if any(full(rx) for rx in REL_DIFF):
        return "rel-diff"
    if any(full(rx) for rx in SIMULATED):
        return "simulated"
    return "designed"


def _bound(where: str) -> float:
    p = _pattern(where)
    return next(b for rx, b in BOUNDS.items() if re.fullmatch(rx, p))


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _numbers(x) -> list[float]:
    if isinstance(x, list):
        return [v for item in x for v in _numbers(item)]
    return [abs(x)] if _is_number(x) and math.isfinite(x) else []


class Context:
    """What a comparison needs from around a number: the whole outputs (a check's quantity, the
    optimiser's resolution) and, inside a list, the list's scale and the loop's period."""

    def __init__(self, root: dict) -> None:
        self.root = root
        self.resolution = (root.get("inner") or {}).get("solver", {}).get("resolution") if isinstance(root, dict) else None

    def check_rule(self, where: str) -> str | None:
        """The rule of the quantity a ``checks.N.value`` reports (checks name it by scenario name)."""
        m = re.fullmatch(r"checks\.(\d+)\.value(\..*)?", where)
        if not m:
            return None
        q = self.root["checks"][int(m.group(1))]["quantity"]
        q = re.sub(r"^(scenarios|identification)\.[^.]+\.", r"\1.0.", q) + (m.group(2) or "")
        return q


def _close(a: float, b: float, rtol: float, atol: float) -> bool:
    if not (math.isfinite(a) and math.isfinite(b)):
        return a == b or (math.isnan(a) and math.isnan(b))
    return abs(a - b) <= rtol * max(abs(a), abs(b)) + atol


def differences(
    a, b, where: str = "", ctx: Context | None = None, *, scale: float = 0.0, period: float | None = None
) -> list[str]:
    """Every place where ``b`` differs from ``a`` beyond its tolerance (dotted key: a vs b)."""
    if ctx is None:
        ctx = Context(a)
    if where in SKIP:
        return []
    if isinstance(a, dict) and isinstance(b, dict):
        key = {k: f"{where}.{k}" if where else k for k in a.keys() | b.keys()}
        out = [f"{key[k]}: missing" for k in a.keys() - b.keys() if key[k] not in SKIP]
        out += [f"{key[k]}: new" for k in b.keys() - a.keys() if key[k] not in SKIP]
        T = a.get("period") if _is_number(a.get("period")) else period
        for k in sorted(a.keys() & b.keys()):
            out += differences(a[k], b[k], key[k], ctx, scale=scale, period=T)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: length {len(a)} vs {len(b)}"]
        nums = _numbers(a)
        if nums and len(nums) == len(_numbers(b)):  # a vector, matrix or list of poles: its scale (a row keeps its matrix's)
            scale = max([scale, *nums])
        if POLE_LIST.search(_pattern(where)) and all(
            isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in a + b
        ):
            return [d for i, (p, q) in enumerate(zip(a, b, strict=True)) for d in _pole(p, q, f"{where}.{i}", ctx, scale, period)]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{where}.{i}", ctx, scale=scale, period=period)
        ]
    if not _is_number(a) or not _is_number(b) or isinstance(a, int) and isinstance(b, int):
        if rule_for(where) == "path":
            return []
        return [] if a == b else [f"{where}: {a!r} vs {b!r}"]
    return [] if _number_ok(float(a), float(b), where, ctx, scale) else [f"{where}: {a!r} vs {b!r}"]


def _number_ok(a: float, b: float, where: str, ctx: Context, scale: float) -> bool:
    rule = rule_for(ctx.check_rule(where) or where)
    if rule == "bound":
        bound = _bound(ctx.check_rule(where) or where)
        return abs(a) <= bound and abs(b) <= bound
    if rule in ("path", "optimum-point"):
        return True
    if rule == "optimum":
        return ctx.resolution is not None and abs(a - b) <= OPTIMUM_STEPS * ctx.resolution * (1 + 1e-9)
    if rule == "rel-diff":
        return _close(a, b, 0.0, REL_DIFF_ATOL)
    if rule == "simulated":
        return _close(a, b, SIM_RTOL, max(SIM_ATOL, LIST_FLOOR * scale))
    return _close(a, b, RTOL, max(ATOL, LIST_FLOOR * scale))


def _pole(p, q, where: str, ctx: Context, scale: float, period: float | None) -> list[str]:
    """A pole (or zero) [re, im] against another, as complex numbers (see the module doc)."""
    if rule_for(where + ".0") in ("path", "optimum-point"):
        return []
    a, b = complex(*p), complex(*q)
    if not (cmath.isfinite(a) and cmath.isfinite(b)):
        return [] if p == q else [f"{where}: {p!r} vs {q!r}"]
    atol = max(ATOL, LIST_FLOOR * scale)
    if where.startswith("loop.equivalent_s_poles") and period:
        z = min(abs(cmath.exp(a * period)), abs(cmath.exp(b * period)))
        atol = max(atol, Z_FLOOR / max(z * period, 1e-300))
    rtol = SIM_RTOL if rule_for(where + ".0") == "simulated" else RTOL
    return [] if abs(a - b) <= rtol * max(abs(a), abs(b)) + atol else [f"{where}: {p!r} vs {q!r}"]


def golden(name: str, command: str) -> dict:
    return json.loads((GOLDEN / f"{name}.{command}.json").read_text())


def test_the_comparison_sees_a_change():
    base = {"a": [1.0, {"b": 2.0}], "report": "x", "flag": True, "n": 3}
    assert differences(base, base) == []
    assert differences(base, {"a": [1.0 + 1e-11, {"b": 2.0}], "report": "y", "flag": True, "n": 3}) == []
    assert differences(base, {"a": [1.0 + 1e-8, {"b": 2.0}], "report": "x", "flag": True, "n": 3}) == ["a.0: 1.0 vs 1.00000001"]
    assert differences(base, {"a": [1.0, {"b": 2.0}], "report": "x", "flag": False, "n": 3}) == ["flag: True vs False"]
    assert differences(base, {"a": [1.0, {"b": 2.0}], "report": "x", "flag": True, "n": 4}) == ["n: 3 vs 4"]
    assert differences(base, {"a": [1.0], "flag": True, "n": 3}) == ["a: length 2 vs 1"]
    # a residual is below its bound or not; an entry of a list is round-off below the list's scale
    res = {"outer": {"riccati_residual": 1e-14}}
    assert differences(res, {"outer": {"riccati_residual": 5e-13}}) == []
    assert differences(res, {"outer": {"riccati_residual": 2e-9}}) == ["outer.riccati_residual: 1e-14 vs 2e-09"]
    poles = {"outer": {"closed_loop_poles": [[1e-16, 40.0], [1e-16, -40.0], [-3.2, 0.0]]}}
    assert differences(poles, {"outer": {"closed_loop_poles": [[-2e-15, 40.0], [-2e-15, -40.0], [-3.2, 1e-17]]}}) == []
    assert differences(poles, {"outer": {"closed_loop_poles": [[1e-16, 40.0], [1e-16, -40.0], [-3.2 * (1 + 1e-8), 0.0]]}}) != []
    # a pole of the sampled loop near z = 0 is compared in z
    s = {"loop": {"period": 0.003, "equivalent_s_poles": [[-1285.2145658775253, 0.0], [-2.338, 0.0]]}}
    assert differences(s, {"loop": {"period": 0.003, "equivalent_s_poles": [[-1285.21456583, 0.0], [-2.338, 0.0]]}}) == []
    assert differences(
        s, {"loop": {"period": 0.003, "equivalent_s_poles": [[-1285.2145658775253, 0.0], [-2.338 * (1 + 1e-8), 0.0]]}}
    )


def _designed_numbers(d, where: str = "") -> list[str]:
    """The dotted keys of every number of ``d`` that the "designed" rule compares relatively (not a
    numerical zero of its list)."""
    ctx = Context(d)
    out: list[str] = []

    def walk(x, w, scale):
        if w in SKIP:
            return
        if isinstance(x, dict):
            for k, v in x.items():
                walk(v, f"{w}.{k}" if w else k, scale)
        elif isinstance(x, list):
            nums = _numbers(x)
            s = max([scale, *nums])
            for i, v in enumerate(x):
                walk(v, f"{w}.{i}", s)
        elif _is_number(x) and isinstance(x, float) and math.isfinite(x):
            rule = rule_for(ctx.check_rule(w) or w)
            if rule == "designed" and abs(x) * 1e-8 > 2 * max(ATOL, LIST_FLOOR * scale) and "equivalent_s_poles" not in w:
                out.append(w)

    walk(d, where, 0.0)
    return out


def _moved(d, keys: set[str], factor: float):
    d = copy.deepcopy(d)

    def walk(x, w):
        if isinstance(x, dict):
            for k in x:
                x[k] = walk(x[k], f"{w}.{k}" if w else k)
        elif isinstance(x, list):
            for i in range(len(x)):
                x[i] = walk(x[i], f"{w}.{i}")
        elif w in keys:
            return x * factor
        return x

    return walk(d, "")


@pytest.mark.parametrize("command", ["design", "verify"])
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_a_change_of_1e8_is_seen(path, command):
    # Every designed number of the stored outputs, moved by 1e-8 relative, is reported (each number's
    # comparison is independent, so moving all of them at once shows each one's).
    then = golden(path.stem, command)
    keys = _designed_numbers(then)
    assert len(keys) > 50
    reported = {d.split(":")[0] for d in differences(then, _moved(then, set(keys), 1 + 1e-8))}
    missed = [k for k in keys if k not in reported and k.rsplit(".", 1)[0] not in reported]  # a pole is reported whole
    assert not missed, missed[:10]
    # and the residuals, the simulated figures, the optimum are held to their own rules
    assert differences(then, then) == []


#: A scenario's own keys that are not simulated figures (kept for a quantized encoder's runs too). Not
#: ``stable``: on a loop that hunts by the encoder's counts it compares two quarters' peaks of the limit
#: cycle with 1.05, and the two-mass observer design's move-54g sits on that line (measured: a ratio of
#: 1.010 with numba's fused multiply-adds, 1.090 in SIMD lanes or numba's generic CPU, which do not fuse).
SCENARIO_KEYS = {
    "name",
    "payload",
    "controller",
    "experiment",
    "estimator",
    "retune",
    "residual_window",
    "phases",
    "loop",
}


def _without_run_figures(d: dict) -> dict:
    """``d`` without what a run with a quantized encoder does not determine: the closed loop reads θ_m to
    whole counts, a discontinuous map, so a last-bit difference that once moves a reading across a count
    changes the rest of the run by a count and more (measured under OpenBLAS Sandybridge with generic
    numba: the two-mass observer design's residuals move by a count, its peak current by 2.5 %). Its
    simulated figures are then determined only to the file's checks, whose verdicts stay compared."""
    d = json.loads(json.dumps(d))
    for sc in d.get("scenarios", []):
        for k in [k for k in sc if k not in SCENARIO_KEYS]:
            sc.pop(k)
    for c in d.get("checks", []):
        if str(c.get("quantity", "")).startswith("scenarios."):
            c.pop("value", None)
    d["warnings"] = [w for w in d.get("warnings", []) if not w.startswith("scenario ")]
    return d


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_verify_outputs_are_unchanged(reports, path):
    now = json.loads((reports / path.stem / "verify.json").read_text())
    then = golden(path.stem, "verify")
    sensors = getattr(workbench.load_design(path), "sensors", None)
    if sensors is not None and sensors.encoder_resolution > 0:  # a quantized encoder: the runs' figures are not conditioned
        then, now = _without_run_figures(then), _without_run_figures(now)
        assert now["passed"] and all(c["passed"] for c in now["checks"])
    assert differences(then, now) == []


#: What the inner-loop optimisation adds to a design (compared in the verify outputs, which run it).
OPTIMISER = ("inner.optimised", "inner.floor_settling_time", "inner.solver", "inner.at_paper_ratio", "inner.optimised_reused")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_design_outputs_are_unchanged(cli, path):
    # The design command without the optimiser (its results are in the verify outputs above).
    r = cli("design", path, "--json", "--no-optimise")
    assert r.code == 0, r.err
    then = golden(path.stem, "design")
    now = json.loads(r.out)
    skipped = [k for k in OPTIMISER if k.split(".")[1] in then.get("inner", {})]
    for k in skipped:
        then["inner"].pop(k.split(".")[1])
    assert differences(then, now) == []
    assert not skipped or "optimised" in golden(path.stem, "verify")["inner"]


def test_the_docs_stay_inside_the_repository():
    # A clone has no ../shared: README and docs/ send readers only to files of the repository. A page in
    # docs/how-to/ links to its neighbours with ../, so what is checked is where each link lands.
    root = GOLDEN.parent.parent.resolve()
    for doc in [root / "README.md", *sorted((root / "docs").rglob("*.md"))]:
        text = doc.read_text()
        assert "shared/" not in text and "NOTES.md" not in text, doc
        for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", text):  # relative links land on files of the clone
            where = (doc.parent / target).resolve()
            assert where.exists() and where.is_relative_to(root), (doc, target)
