"""``sweep``: one scenario over thousands of parameter samples, on the batched engine.

The samples run in chunks (bounded memory, a progress report per chunk, a clean
stop on Ctrl-C); each chunk is one batch of :func:`workbench.sim.scenario.run_scenario`
(a flexible arm) or :func:`workbench.sim.manipulator.simulate_manipulator` (a
manipulator: the same engine as ``verify``). The scenario's checks (those naming
``scenarios.<scenario>.<figure>``) are evaluated per sample, on the whole array
at once where they are bounds or expected values.

Local workers (``jobs`` > 1, one per core by default) are forked processes. For a
flexible arm they start before the design, so that they load the compiled engine while it runs,
and each chunk is sent to them (a few kB); a manipulator's workers are forked after
the design and inherit it (its compiled casadi step cannot be pickled).
"""

from __future__ import annotations

import difflib
import io
import time
from dataclasses import dataclass, replace

import numpy as np

from workbench import kinds
from workbench.checks import _evaluate, passes
from workbench.errors import DesignError, DesignFileError, OptionError
from workbench.quantities import clean
from workbench.spec.load import require_scenario
from workbench.spec.rules import RuleError
from workbench.spec.schema import DesignSpec

__all__ = ["MAX_SAMPLES", "parse_vary", "SweepResult", "SweepChunk", "csv_header", "csv_rows", "sweep"]

#: The memory a chunk of samples may hold (bytes): chunks shrink to fit it (results do not
#: depend on the chunking), and a scenario whose one sample exceeds it is refused.
MEMORY_BUDGET = 2 * 1024**3
#: Samples per sweep at most: each costs ~1 ms of engine time and ~200 bytes of
#: results (arrays and the CSV row); 1e6 samples is ~20 min and ~200 MB of CSV.
MAX_SAMPLES = 1_000_000


def parse_vary(text: str) -> tuple[str, float, float]:
    """``KEY=LOW:HIGH`` → (engine variable, low, high), or :class:`OptionError`."""
    if "=" not in text or ":" not in text.split("=", 1)[1]:
        raise OptionError(f"'{text}' is not KEY=LOW:HIGH", key="--vary", expected="e.g. --vary payload=0.07:0.35")
    key, rng = text.split("=", 1)
    known = {k: v for name in kinds.names() for k, v in kinds.get(name).sweep_variables.items()}
    if key not in known:
        near = difflib.get_close_matches(key, list(known), n=1)
        raise OptionError(
            f"'{key}' cannot be varied",
            key="--vary",
            expected=f"did you mean '{near[0]}'?" if near else "one of " + ", ".join(known),
        )
    try:
        lo, hi = (float(x) for x in rng.split(":", 1))
    except ValueError:
        raise OptionError(f"'{rng}' is not LOW:HIGH with numbers", key="--vary") from None
    if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
        raise OptionError(f"{key}: LOW ({lo:g}) must be below HIGH ({hi:g})", key="--vary", expected="LOW < HIGH, both finite")
    return known[key], lo, hi  # the bounds are the design file's, checked by sweep() on the scenario


#: How many unstable samples a summary names (the CSV has them all).
UNSTABLE_LISTED = 10


@dataclass(frozen=True, eq=False)
class SweepResult:
    design: str
    scenario: str
    names: list[str]
    params: np.ndarray  # (N, k)
    figures: dict
    checks: dict  # check name → bool array
    passed: np.ndarray
    wall_s: float
    worst_key: str = "max_tip_error"  # the figure whose largest value is "the worst sample"
    skipped: tuple = ()  # the scenario's checks on figures a sweep does not compute per sample (loop.*)
    design_cached: bool = False  # the base design read from the disk cache (an earlier sweep's), not computed

    def region(self) -> dict | None:
        """With two varied axes, the pass/fail and stability map and its boundaries (:func:`region_map`)."""
        return region_map(self.params, self.passed, self.figures["stable"], self.names)

    def summary(self) -> dict:
        N = len(self.passed)
        stable = np.asarray(self.figures["stable"], dtype=bool)
        err = np.where(np.isfinite(self.figures[self.worst_key]), self.figures[self.worst_key], np.inf)
        # the worst of the stable samples (an unstable one is named in "unstable", whatever its error)
        w = int(np.argmax(np.where(stable, err, -np.inf))) if stable.any() else int(np.argmax(err))
        bad = np.flatnonzero(~stable)
        return {
            "design": self.design,
            "scenario": self.scenario,
            "samples": N,
            "stable": int(np.sum(self.figures["stable"])),
            "passed": int(np.sum(self.passed)),
            "checks": {k: int(np.sum(v)) for k, v in self.checks.items()},
            "checks_not_evaluated": list(self.skipped),
            **({"region": clean(r)} if (r := self.region()) is not None else {}),
            "unstable": {
                "count": int(bad.size),
                "samples": [
                    {"index": int(i), "parameters": {n: float(self.params[i, j]) for j, n in enumerate(self.names)}}
                    for i in bad[:UNSTABLE_LISTED]
                ],
            },
            "worst": {
                "index": w,
                "parameters": {n: float(self.params[w, j]) for j, n in enumerate(self.names)},
                "figures": {k: _py(v[w]) for k, v in self.figures.items()},
            },
            "worst_key": self.worst_key,
            "design_cached": self.design_cached,
            "wall_s": self.wall_s,
        }

    def csv(self) -> str:
        """The CSV of every sample (:func:`csv_header`, :func:`csv_rows`); ``workbench sweep`` writes the
        same text chunk by chunk as the samples finish."""
        return csv_header(self.names, self.figures, self.checks) + csv_rows(self.params, self.figures, self.checks, self.passed)


@dataclass(frozen=True, eq=False)
class SweepChunk:
    """The samples ``start`` .. ``start + len(params) - 1`` of a sweep, done: what :func:`sweep` hands its
    ``sink`` in sample order, as the chunks finish."""

    start: int
    params: np.ndarray
    figures: dict
    checks: dict
    passed: np.ndarray


def csv_header(names, figures, checks) -> str:
    """The sweep CSV's header row: the varied quantities, the figures, ``check:<name>`` per check, ``passed``."""
    import csv

    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([*names, *figures, *(f"check:{c}" for c in checks), "passed"])
    return buf.getvalue()  # a check's name may hold a comma, a quote or a newline


def csv_rows(params: np.ndarray, figures: dict, checks: dict, passed: np.ndarray) -> str:
    """The sweep CSV's rows of these samples: every number exactly (the shortest repr that reads back to
    the same double), a value that is not finite an empty field, flags ``true``/``false``. Column by column
    (a column's cells formatted in one pass over its Python floats), then the rows joined: no cell needs
    quoting (digits, ``.``, ``e``, ``-``, ``true``, ``false`` or nothing), so the text is the ``csv``
    module's writer's, which took 80 % of the time (``repr`` takes most of what is left)."""
    flags = lambda a: np.where(np.asarray(a, dtype=bool), "true", "false").tolist()  # noqa: E731

    def numbers(a, blank: bool = True) -> list[str]:
        a = np.asarray(a, dtype=float)
        cells = list(map(repr, a.tolist()))  # map: a quarter faster than a comprehension
        for i in np.flatnonzero(~np.isfinite(a)).tolist() if blank else ():
            cells[i] = ""
        return cells

    cols = [numbers(params[:, j], blank=False) for j in range(params.shape[1])]
    for f in figures:
        a = np.asarray(figures[f])
        cols.append(flags(a) if a.dtype == bool else numbers(a))
    cols += [flags(checks[c]) for c in checks]
    cols.append(flags(passed))
    if not cols or not cols[0]:
        return ""
    return "\n".join(map(",".join, zip(*cols, strict=True))) + "\n"


def _py(v):
    if isinstance(v, np.bool_ | bool):
        return bool(v)
    v = float(v)
    return v if np.isfinite(v) else None


def samples(varies: list[tuple[str, float, float]], n: int, grid: bool, seed: int) -> np.ndarray:
    """(N, k) parameter samples: a full grid (⌈n^(1/k)⌉ per axis, truncated to n) or uniform random."""
    k = len(varies)
    if grid:
        per = max(1, int(round(n ** (1 / k))))
        axes = [np.linspace(lo, hi, per) for _, lo, hi in varies]
        mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
        return mesh
    rng = np.random.default_rng(seed)
    lo = np.array([v[1] for v in varies])
    hi = np.array([v[2] for v in varies])
    return lo + (hi - lo) * rng.random((n, k))


def region_map(params: np.ndarray, passed: np.ndarray, stable: np.ndarray, names, bins: int = 24) -> dict | None:
    """A two-axis sweep as a map: the fraction of samples that pass (and that are stable) per cell —
    the grid's own points for a ``--grid`` sweep, ``bins`` × ``bins`` cells for random samples — and
    the boundaries between passing and failing (stable and unstable) cells: the midpoints between
    neighbouring cells on either side of 1/2, along both axes. None unless two axes vary."""
    if params.ndim != 2 or params.shape[1] != 2 or len(params) == 0:
        return None
    x, y = params[:, 0], params[:, 1]
    ux, uy = np.unique(x), np.unique(y)
    if ux.size > 1 and uy.size > 1 and ux.size * uy.size == len(x):  # a full grid
        xs, ys = ux, uy
        ix, iy = np.searchsorted(ux, x), np.searchsorted(uy, y)
    else:
        ex = np.linspace(x.min(), x.max(), bins + 1)
        ey = np.linspace(y.min(), y.max(), bins + 1)
        xs, ys = 0.5 * (ex[1:] + ex[:-1]), 0.5 * (ey[1:] + ey[:-1])
        ix = np.clip(np.searchsorted(ex, x, side="right") - 1, 0, bins - 1)
        iy = np.clip(np.searchsorted(ey, y, side="right") - 1, 0, bins - 1)

    def cells(flag):
        total = np.zeros((ys.size, xs.size))
        count = np.zeros((ys.size, xs.size))
        np.add.at(total, (iy, ix), np.asarray(flag, dtype=float))
        np.add.at(count, (iy, ix), 1.0)
        with np.errstate(invalid="ignore"):
            return np.where(count > 0, total / np.maximum(count, 1), np.nan)

    def edges(frac):
        good = frac >= 0.5
        known = np.isfinite(frac)
        pts = []
        for j in range(ys.size):
            for i in range(xs.size - 1):
                if known[j, i] and known[j, i + 1] and good[j, i] != good[j, i + 1]:
                    pts.append([0.5 * (xs[i] + xs[i + 1]), float(ys[j])])
        for i in range(xs.size):
            for j in range(ys.size - 1):
                if known[j, i] and known[j + 1, i] and good[j, i] != good[j + 1, i]:
                    pts.append([float(xs[i]), 0.5 * (ys[j] + ys[j + 1])])
        return pts

    P, S = cells(passed), cells(stable)
    return {
        "axes": list(names), "x": xs, "y": ys, "passed": P, "stable": S,
        "boundary": edges(P), "stability_boundary": edges(S),
    }  # fmt: skip


def sweep(
    spec: DesignSpec,
    scenario: str,
    varies: list[tuple[str, float, float]],
    n: int,
    *,
    grid: bool = False,
    seed: int = 0,
    progress=None,
    scheduler: str | None = None,
    jobs: int | None = None,
    chunk: int | None = None,
    sink=None,
) -> SweepResult:
    """Run ``scenario`` over the samples (see module doc).

    ``sink``: called with each :class:`SweepChunk` in sample order as soon as it and every chunk before
    it are done (``workbench sweep`` writes the CSV so, never holding it whole).

    ``jobs``: local worker processes for the chunks (default: the machine's cores;
    1: in this process). Every member's figures are independent of how the samples
    are chunked and where a chunk runs, so the results do not depend on ``jobs``.

    ``chunk``: samples per batch (default: the kind's, which bounds the engine's memory).

    ``scheduler``: the address of a Dask distributed scheduler; the chunks are
    then run by its workers (``pip install 'workbench[distributed]'``). The results
    are identical to a local run: the chunks and every member's noise stream are
    the same.
    """
    require_scenario(spec, scenario, "--scenario")
    if n < 1:
        raise OptionError(f"{n} samples", key="--samples", expected="at least 1")
    if chunk is not None and chunk < 1:
        raise OptionError(f"{chunk} samples per chunk", key="chunk", expected="at least 1")
    if jobs is not None and jobs < 1:
        raise OptionError(f"{jobs} jobs", key="--jobs", expected="at least 1 worker process")
    if n > MAX_SAMPLES:
        raise OptionError(
            f"{n} samples is more than {MAX_SAMPLES:,}",
            key="--samples",
            expected=f"at most {MAX_SAMPLES:,} (about 1 ms and 200 bytes of results each)",
        )
    if seed < 0:
        raise OptionError(f"{seed} is negative", key="--seed", expected="a seed >= 0")
    if len({v[0] for v in varies}) != len(varies):
        raise OptionError("the same quantity is varied twice", key="--vary")
    sc = next(s for s in spec.scenarios if s.name == scenario)
    kind = kinds.of(spec)
    for var, _, _ in varies:
        if var not in set(kind.sweep_variables.values()):
            raise OptionError(
                f"'{var}' cannot be varied on a {kind.name} design",
                key="--vary",
                expected="one of " + ", ".join(kind.sweep_variables),
            )
    if not kind.sweep_distributable and scheduler is not None:
        raise OptionError(
            f"is not for {kind.name} designs: their engine is compiled code that does not travel to workers",
            key="--scheduler",
            expected=f"a local sweep (no --scheduler) for a {kind.name} design",
        )
    for var, lo, hi in varies:  # the same bounds as in a design file: the scenario (or the path) built at either end
        for x in (lo, hi):
            if var in kind.path_variables:
                try:
                    kind.variant(spec, var, x)
                except (DesignFileError, DesignError) as exc:
                    raise OptionError(f"{var} = {x:g}: {exc.key}: {exc.message}", key="--vary", expected=exc.expected) from None
                continue
            try:
                replace(spec, scenarios=tuple(replace(s, **{var: x}) if s is sc else s for s in spec.scenarios))
            except RuleError as exc:
                raise OptionError(f"{var}: {exc.message}", key="--vary", expected=exc.expected) from None
    t0 = time.perf_counter()
    P = samples(varies, n, grid, seed)
    N = len(P)
    per_sample = kind.sweep_bytes_per_sample(spec, sc)
    if per_sample > MEMORY_BUDGET:
        raise OptionError(
            f"one sample of scenario '{scenario}' needs {per_sample / 2**30:.3g} GiB",
            key="--scenario",
            expected=f"a run within the sweep's memory budget of {MEMORY_BUDGET / 2**30:g} GiB per chunk (a shorter duration)",
        )
    if chunk is None:
        chunk = min(kind.sweep_chunk, MEMORY_BUDGET // per_sample)
        if any(v[0] in kind.path_variables for v in varies):
            # every sample is designed anew (≈ 0.5 s): small chunks keep every worker busy to the end
            chunk = max(1, min(chunk, -(-N // (4 * _jobs(jobs, N)))))
    starts = list(range(0, N, chunk))
    workers = None
    # an earlier sweep's design, read from the cache, is there at once: the workers forked after it inherit it
    # (and its modules) instead of each unpickling it with every chunk
    plan = kind.cached_sweep_plan(spec, sc) if scheduler is None else None
    if plan is None and scheduler is None and kind.sweep_prestart_workers:
        workers = _start_workers(jobs, len(starts))  # they load the compiled engine while this process designs
    done: list[SweepChunk] = []
    waiting: dict[int, dict] = {}
    skipped: list[str] = []

    def deliver(j: int, part: dict) -> None:
        """Chunk ``j`` is done (in any order): hand on every chunk that now follows the last one handed on."""
        waiting[j] = part
        while len(done) in waiting:
            k = len(done)
            figs = waiting.pop(k)
            checks, skipped[:] = _checks(spec, scenario, figs)
            ok = np.all(np.stack(list(checks.values())), axis=0) if checks else figs["stable"].astype(bool)
            c = SweepChunk(starts[k], P[starts[k] : starts[k] + len(ok)], figs, checks, ok)
            done.append(c)
            if sink is not None:  # its own dicts (the same arrays): the joining below empties ours
                sink(replace(c, figures=dict(figs), checks=dict(checks)))
            if progress:  # the samples done in order (written, with a sink): a chunk done early waits its turn
                progress(min(1.0, (starts[k] + len(ok)) / N))

    try:
        if plan is None:
            plan = kind.sweep_plan(spec, sc)
        work = (plan.design, sc, varies, P, starts, chunk, plan.extra)
        if scheduler is None:
            _run_local(plan.runner, work, jobs, workers, deliver)
        else:
            _run_distributed(scheduler, plan.runner, *work, deliver)
    finally:
        if workers is not None:
            workers.terminate()
            workers.join()
    figures = _joined([c.figures for c in done])  # each chunk's arrays let go as they are joined: memory ~1x
    checks = _joined([c.checks for c in done])
    passed = np.concatenate([c.passed for c in done])
    return SweepResult(
        design=spec.meta.name,
        scenario=scenario,
        names=[v[0] for v in varies],
        params=P,
        figures=figures,
        checks=checks,
        passed=passed,
        wall_s=time.perf_counter() - t0,
        worst_key=kind.worst_figure,
        skipped=tuple(skipped),
        design_cached=plan.cached,
    )


def _joined(parts: list[dict]) -> dict:
    """The chunks' arrays joined key by key, each chunk's array of a key dropped once joined (a million
    samples' figures are ~8 MB each: never all twice)."""
    out = {}
    for k in list(parts[0]):
        out[k] = np.concatenate([p[k] for p in parts])
        for p in parts:
            del p[k]
    return out


def _checks(spec: DesignSpec, scenario: str, figures: dict) -> tuple[dict, list[str]]:
    """The scenario's checks on each sample of ``figures`` (name → bool array; bounds and expected values on
    the whole array at once), and the checks not evaluated per sample (the sampled loop's ``loop.*``)."""
    checks, skipped = {}, []
    for ck in spec.checks:
        parts = ck.quantity.split(".", 2)
        if parts[0] == "scenarios" and parts[1] == scenario:
            if parts[2] not in figures:  # the sampled-loop analysis (loop.*) runs in verify, not per sample
                skipped.append(ck.name)
                continue
            vals = figures[parts[2]]
            ok = passes(ck, vals)
            checks[ck.name] = ok if ok is not None else np.array([_evaluate(ck, _py(v), {}).passed for v in vals])
    return checks, skipped


_INHERITED: tuple | None = None  # set in a worker forked after the design, by _inherit (never in the parent)


def _inherit(runner, work) -> None:
    """A worker forked after the design: ignore Ctrl-C and keep what it inherited. With the fork
    start method a pool's ``initargs`` are not pickled: the worker has the parent's objects."""
    global _INHERITED
    _ignore_sigint()
    _keep_freed_memory()
    _INHERITED = (runner, work)


def _ignore_sigint() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def _keep_freed_memory() -> None:
    """A worker keeps the memory its chunks free for the next chunk (glibc's ``mallopt``; elsewhere nothing).

    A chunk's arrays are tens of MB each. By default glibc serves those by ``mmap`` and gives them back
    when freed, so every chunk faults its pages in anew and zeroes them: about 1 s of kernel time in a
    100,000-sample sweep's two workers. With the thresholds raised they stay in the heap, and the next
    chunk reuses them. The peak is the same, since a chunk needed it anyway (measured:
    docs/explanation/performance.md, "The nineteenth session")."""
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None)
        libc.mallopt(-3, 1 << 30)  # M_MMAP_THRESHOLD: arrays up to 1 GiB from the heap
        libc.mallopt(-1, (1 << 31) - 1)  # M_TRIM_THRESHOLD: the heap's free top kept
    except (OSError, AttributeError):  # no glibc (musl): its allocator's own way
        pass


def _warm_worker() -> None:
    """A worker started before the design: ignore Ctrl-C, and load the compiled engine (the loop in SIMD
    lanes from its cache, milliseconds, built the first time on a machine; numba's first call where there is
    no compiler, ~0.5 s) while the parent designs, at a lower priority than it."""
    import os

    _ignore_sigint()
    _keep_freed_memory()
    os.nice(5)  # the parent's design goes first; the workers run alone afterwards
    from workbench.sim.closed_loop import warm

    warm()


def _work_chunk(j: int):
    runner, (res, sc, varies, P, starts, chunk, extra) = _INHERITED
    s = starts[j]
    return j, runner(res, sc, varies, P[s : s + chunk], s, *extra)


def _work_sent(task: tuple):
    j, runner, args = task
    return j, runner(*args)


def _jobs(jobs: int | None, chunks: int) -> int:
    import multiprocessing
    import os

    cores = os.cpu_count() or 1
    jobs = cores if jobs is None else min(jobs, MAX_JOBS_PER_CORE * cores)  # more workers than that only queue
    return min(jobs, chunks) if "fork" in multiprocessing.get_all_start_methods() else 1


#: ``--jobs`` is capped at this many worker processes per core (each worker holds its chunk's arrays).
MAX_JOBS_PER_CORE = 2


def _start_workers(jobs: int | None, chunks: int):
    """A pool of forked workers that load the compiled engine at once, or None for one process."""
    import multiprocessing

    jobs = _jobs(jobs, chunks)
    return multiprocessing.get_context("fork").Pool(jobs, initializer=_warm_worker) if jobs > 1 else None


def _run_local(runner, work: tuple, jobs: int | None, workers, deliver) -> None:
    """The chunks in this process, or in worker processes (one per core by default); ``deliver(j, part)``
    as each chunk j is done (in any order).

    ``workers``: a pool started before the design (flexible arms: each chunk is sent to it,
    a few kB pickled). Otherwise workers are forked now, after the design, and inherit it
    (a manipulator's compiled casadi step cannot be pickled). Workers ignore SIGINT; on
    Ctrl-C the parent terminates them and nothing is written.
    """
    import multiprocessing

    res, sc, varies, P, starts, chunk, extra = work
    if workers is not None:
        tasks = [(j, runner, (res, sc, varies, P[s : s + chunk], s, *extra)) for j, s in enumerate(starts)]
        for j, part in workers.imap_unordered(_work_sent, tasks):
            deliver(j, part)
        return
    jobs = _jobs(jobs, len(starts))
    if jobs <= 1:
        for j, start in enumerate(starts):
            deliver(j, runner(res, sc, varies, P[start : start + chunk], start, *extra))
        return
    with multiprocessing.get_context("fork").Pool(jobs, initializer=_inherit, initargs=(runner, work)) as pool:
        for j, part in pool.imap_unordered(_work_chunk, range(len(starts))):
            deliver(j, part)


def _run_distributed(address: str, runner, res, sc, varies, P, starts, chunk, extra, deliver) -> None:
    """The chunks on a Dask cluster; ``deliver(j, part)`` as each chunk j is done."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise OptionError("needs Dask", key="--scheduler", expected="pip install 'workbench[distributed]'") from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise OptionError(
            f"cannot reach the scheduler at {address}: {exc}",
            key="--scheduler",
            expected="the address of a running dask scheduler, e.g. tcp://host:8786",
        ) from None
    try:
        res_f = client.scatter(res, broadcast=True)
        futures = [client.submit(runner, res_f, sc, varies, P[s : s + chunk], s, *extra, pure=False) for s in starts]
        index = {f.key: j for j, f in enumerate(futures)}
        for f in as_completed(futures):
            deliver(index[f.key], f.result())
    finally:
        client.close()
