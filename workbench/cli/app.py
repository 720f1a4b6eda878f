"""The ``workbench`` command line: parse, call the library, render. No computation here.

Exit codes: 0 success; 1 a check failed (verify); 2 bad input (design file or
option); 3 an internal error (``--debug`` shows the traceback); 130 interrupted.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer

from workbench import __version__
from workbench.errors import OptionError

app = typer.Typer(
    name="workbench",
    help=(
        "Design, verify and report the controllers of robot arms "
        "(Feliu, Rattan & Brown 1989; Hwang 1985).\n\n"
        "Example: workbench design designs/feliu-two-mass.toml"
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

_state: dict = {"debug": False, "interrupted": False, "tx": None, "outcome": 0, "kept": None}

FilesArg = Annotated[
    list[Path] | None,
    typer.Argument(help="Design files (TOML); none: every designs/*.toml.", show_default=False),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout and nothing else there.")]
OutOpt = Annotated[Path, typer.Option("--out", help="The reports folder: results go to OUT/<design name>/.")]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"workbench {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show the traceback of an internal error.")] = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    _state["debug"] = debug


def _outputs(out: Path):
    """The run's one output transaction (files renamed into place together at the end, one run's
    commit at a time into ``out``)."""
    from workbench.report.files import Transaction

    _state["tx"] = Transaction(lock=out)
    return _state["tx"]


def _writable(out: Path, junit: Path | None = None, key: str = "--out") -> None:
    """Every output place checked before any work: exit 2 with one line, nothing written (``key``: the
    option that named ``out``)."""
    from workbench.report.files import file_problem, folder_problem

    if not str(out).strip():  # Path("") is ".": an empty option would write into the working folder
        raise OptionError("is empty", key=key, expected="a folder where results can be written")
    problem = folder_problem(out)
    if problem:
        raise OptionError(f"{out} {problem}", key=key, expected="a folder where results can be written")
    if junit is not None and (problem := file_problem(junit)):
        raise OptionError(f"{junit} {problem}", key="--junit", expected="a file path where the JUnit XML can be written")


def _console(json_mode: bool):
    from rich.console import Console

    class _Console(Console):
        def on_broken_pipe(self) -> None:  # rich exits 1 here; a closed pipe is not a failed check
            self.quiet = True
            raise BrokenPipeError

    # rich turns colour off when stdout is not a terminal and under NO_COLOR.
    return _Console(stderr=json_mode, no_color=bool(os.environ.get("NO_COLOR")) or None, highlight=False)


SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="KEY=VALUE over the file's value, validated as the file's (repeatable; recorded in the JSON and the page): "
        "--set outer.R2=1 --set scenario.adaptive-54g.payload=0.2",
        show_default=False,
    ),
]


def _overrides(sets: list[str] | None) -> tuple:
    """--set KEY=VALUE pairs, in order (a later one wins)."""
    out = []
    for item in sets or ():
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise OptionError(f"'{item}' is not KEY=VALUE", key="--set", expected="e.g. --set outer.R2=1")
        out.append((key.strip(), value.strip()))
    return tuple(out)


def _earlier_export(folder: Path) -> list[str]:
    """The files an earlier export wrote into ``folder`` (its export.json's list; none if unreadable)."""
    import json

    try:
        files = json.loads((folder / "export.json").read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [f for f in files if isinstance(f, str) and "/" not in f and f == Path(f).name and not f.startswith(".")]


@app.command()
def design(
    files: FilesArg = None,
    json_out: JsonOpt = False,
    out: OutOpt = Path("reports"),
    optimise: Annotated[
        bool | None,
        typer.Option("--optimise/--no-optimise", help="Run (or skip) the inner-loop optimisation; default: as the file says."),
    ] = None,
    sets: SetOpt = None,
    tune: Annotated[
        bool,
        typer.Option("--tune", help="Meet the file's \\[tune] goals first (margins, |z|max) by its tunables; print the values."),
    ] = False,
) -> None:
    """Compute models, gains, filters and controllers; print them beside the paper's numbers.

    Writes OUT/<name>/design.json (the same object --json prints). Every file is
    validated before anything is computed or written.

    Example: workbench design designs/feliu-two-mass.toml --json

    Example: workbench design designs/feliu-two-mass.toml --set outer.R2=2

    Example: workbench design my-arm.toml --tune   (needs a \\[tune] table: docs/explanation/decisions.md, "Tuning goals")
    """
    from workbench.cli import render
    from workbench.report.jsonout import design_to_dict, dumps
    from workbench.stages.design import design as run_design
    from workbench.stages.load import load_design

    paths = _design_files(files)
    if json_out and len(paths) != 1:
        raise OptionError(f"--json takes exactly one design file (got {len(paths)})", key="--json")
    _writable(out)
    console = _console(json_out)
    specs = [load_design(p, _overrides(sets)) for p in paths]
    if tune:
        for spec in specs:
            if getattr(spec, "tune", None) is None:
                raise OptionError(f"{spec.path} has no [tune] table", key="--tune", expected="a [tune] table of goals")
    done = []
    with _outputs(Path(out)) as tx:
        for spec in specs:
            with render.progress(console, enabled=not json_out) as prog:
                result = run_design(spec, optimise=optimise, progress=prog, tune=tune)
            d = design_to_dict(result)
            text = dumps(d)
            target = Path(out) / spec.meta.name / "design.json"
            tx.write_text(target, text)
            done.append((d, text, target))
    for d, text, target in done:
        if json_out:
            sys.stdout.write(text)
        else:
            render.design_tables(console, d)
            console.print(f"[dim]wrote {target}[/dim]")


@app.command()
def verify(
    files: FilesArg = None,
    json_out: JsonOpt = False,
    out: OutOpt = Path("reports"),
    junit: Annotated[Path | None, typer.Option("--junit", help="Also write the checks as JUnit XML to this file.")] = None,
    no_report: Annotated[bool, typer.Option("--no-report", help="Do not write the HTML report.")] = False,
    sets: SetOpt = None,
) -> None:
    """Close the loops in simulation, run every scenario and check; exit 1 if a check fails.

    Writes OUT/<name>/verify.json, one CSV of time series per scenario, the HTML
    report OUT/<name>/index.html and OUT/index.html. No FILE: every designs/*.toml. With several files, --json prints
    {"passed": …, "designs": \\[one object per design]}.

    Example: workbench verify designs/feliu-two-mass.toml --junit checks.xml

    Example: workbench verify designs/hwang-3dof.toml --json

    Example: workbench verify designs/feliu-two-mass.toml --set scenario.adaptive-54g.payload=0.2
    """
    from workbench import __version__ as version
    from workbench.cli import render
    from workbench.report.jsonout import dumps
    from workbench.report.junit import junit_xml
    from workbench.stages.load import load_design
    from workbench.stages.publish import publish_verify
    from workbench.stages.verify import verify as run_verify

    paths = _design_files(files)
    _writable(out, junit)
    console = _console(json_out)
    specs = [load_design(p, _overrides(sets)) for p in paths]
    results = []
    with _outputs(Path(out)) as tx:
        for spec in specs:
            with render.progress(console, enabled=not json_out) as prog:
                vr = run_verify(spec, progress=prog)
            results.append(publish_verify(tx, Path(out), vr, version, report=not no_report))
        if junit is not None:
            tx.write_text(junit, junit_xml(results))
    passed = all(r["passed"] for r in results)
    _state["outcome"] = 0 if passed else 1  # also when the reader of stdout has gone (… | head)
    if not json_out:
        for d in results:
            render.verify_tables(console, d)
    if json_out:
        obj = results[0] if len(results) == 1 else {"passed": passed, "designs": results}
        sys.stdout.write(dumps(obj))
    elif len(results) > 1:
        console.print(f"[bold]{sum(r['passed'] for r in results)}/{len(results)} designs pass their checks[/bold]")
    if not passed:
        raise typer.Exit(1)


@app.command()
def sweep(
    file: Annotated[Path, typer.Argument(help="A design file (TOML).", show_default=False)],
    scenario: Annotated[
        str, typer.Option("--scenario", help="The scenario to sweep (a \\[\\[scenario]] name in the file).", show_default=False)
    ],
    vary: Annotated[
        list[str],
        typer.Option(
            "--vary",
            help=(
                "KEY=LOW:HIGH; KEY one of payload, coulomb (motor.coulomb), stiffness_scale, noise (a flexible arm) "
                "or load, load_time, speed, blend (a manipulator; speed and blend change its path). Repeatable."
            ),
        ),
    ],
    samples: Annotated[
        int, typer.Option("--samples", help="Number of samples (a grid rounds to a whole number per axis).")
    ] = 1000,
    grid: Annotated[bool, typer.Option("--grid/--random", help="A full grid, or uniform random samples.")] = False,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the random samples.")] = 0,
    json_out: JsonOpt = False,
    out: OutOpt = Path("reports"),
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help="A Dask scheduler address: run the chunks on its workers (pip install 'workbench\\[distributed]').",
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs", help="Local worker processes for the chunks (default: one per core; 1: no workers).", show_default=False
        ),
    ] = None,
    sets: SetOpt = None,
) -> None:
    """Map robustness: run one scenario over many parameter samples on the batched engine.

    Writes OUT/<name>/sweep-<scenario>.csv (one row per sample: parameters,
    figures, each check, passed), chunk by chunk as the samples finish, and its
    figures OUT/<name>/sweep-<scenario>.html (linked from the design's report), and
    prints a summary (or, with --json, samples, stable, passed, checks, worst,
    wall_s). Ctrl-C keeps the samples done, in order, as
    sweep-<scenario>.incomplete.csv (exit 130) and writes nothing else.

    Example: workbench sweep designs/feliu-two-mass.toml --scenario adaptive-54g --vary payload=0.07:0.35 --vary coulomb=0.1:0.4 --samples 2000

    Example: workbench sweep designs/hwang-3dof.toml --scenario loaded-3kg-unknown --vary load=0:6 --samples 100
    """
    from workbench import __version__ as version
    from workbench import kinds
    from workbench.cli import render
    from workbench.report.jsonout import dumps
    from workbench.stages.load import load_design
    from workbench.stages.publish import SweepCsv, publish_sweep, sweep_csv_path
    from workbench.stages.sweep import parse_vary
    from workbench.stages.sweep import sweep as run_sweep

    varies = [parse_vary(v) for v in vary]
    _writable(out)
    spec = load_design(file, _overrides(sets))
    console = _console(json_out)
    with render.progress(console, enabled=not json_out) as prog, _outputs(Path(out)) as tx:
        csv_path = sweep_csv_path(Path(out), spec.meta.name, scenario)
        stream = SweepCsv(tx, csv_path, [v[0] for v in varies])  # written chunk by chunk, in sample order
        try:
            res = run_sweep(
                spec,
                scenario,
                varies,
                samples,
                grid=grid,
                seed=seed,
                scheduler=scheduler,
                jobs=jobs,
                progress=(lambda f: prog(f"sweep {scenario}", f)) if prog else None,
                sink=stream.write,
            )
        except KeyboardInterrupt:
            kept = stream.keep_incomplete()
            if kept is not None:
                _state["kept"] = f"{stream.rows:,} of {samples:,} samples kept in {kept} (in sample order; the rest not run)"
            raise
        finally:
            stream.close()
        summary = res.summary()
        _, page = publish_sweep(tx, Path(out), res, summary, version, csv_staged=True)
    summary["csv"] = str(csv_path)
    summary["report"] = str(page)
    if json_out:
        sys.stdout.write(dumps(summary))
    else:
        render.sweep_summary(console, summary, kinds.of(spec))


@app.command()
def compare(
    a: Annotated[Path, typer.Argument(help="The first design file.")],
    b: Annotated[Path, typer.Argument(help="The second design file (of the same kind).")],
    json_out: JsonOpt = False,
    sets: SetOpt = None,
    verify: Annotated[
        bool,
        typer.Option(
            "--verify",
            help="Also simulate both and compare each scenario they share (settling, overshoot, residual, peak current, saturation, max error).",
        ),
    ] = False,
) -> None:
    """Design two files and print their key figures side by side, with the largest relative change.

    --set applies to the second file (A as it is, B with the change): what one change does. --verify
    also closes the loops of both and compares their shared scenarios' behaviour.

    Example: workbench compare designs/feliu-two-mass.toml designs/feliu-two-mass.toml --set outer.R2=2
    """
    from workbench.cli import render
    from workbench.report.jsonout import dumps
    from workbench.stages.compare import compare as run_compare
    from workbench.stages.load import load_design

    spec_a, spec_b = load_design(a), load_design(b, _overrides(sets))
    console = _console(json_out)
    with render.progress(console, enabled=not json_out) as prog:
        c = run_compare(spec_a, spec_b, progress=prog, verify=verify)
    if json_out:
        sys.stdout.write(dumps(c.to_dict()))
        return
    render.comparison(console, c.to_dict(), spec_b.meta.overrides)


@app.command()
def new(
    kind: Annotated[str, typer.Argument(help="flexible-arm or manipulator.")],
    masses: Annotated[int, typer.Option("--masses", help="Lumped masses of a flexible arm, 1 to 5.")] = 2,
    geometry: Annotated[
        bool, typer.Option("--geometry", help="Give the beam by lengths and EI instead of the matrices of (1), (3).")
    ] = False,
) -> None:
    """Print a commented design file that designs and verifies as it stands: a start for your own.

    A flexible arm in SI (the paper's motor and inner loop, an LQR tip loop, one move and its
    checks), or Hwang's manipulator with the adaptive law (47) and fixed gains.

    Example: workbench new flexible-arm --masses 3 > my-arm.toml && workbench verify my-arm.toml
    """
    from workbench import kinds

    if kind not in kinds.names():
        raise OptionError(f"'{kind}' is not a kind of design", key="KIND", expected=" or ".join(kinds.names()))
    sys.stdout.write(kinds.get(kind).template(masses=masses, geometry=geometry))


@app.command()
def export(
    files: FilesArg = None,
    out: Annotated[Path, typer.Option("--out", help="Where the libraries go: OUT/<design name>/.")] = Path("export"),
    precision: Annotated[str, typer.Option("--precision", help="double or float: the type of every real.")] = "double",
    prefix: Annotated[
        str | None, typer.Option("--prefix", help="Names of the C functions and types (default: the design's name).")
    ] = None,
    reports: Annotated[
        Path, typer.Option("--reports", help="The reports folder: the verify results and page, with the export listed.")
    ] = Path("reports"),
    measure: Annotated[
        bool, typer.Option("--measure/--no-measure", help="Compile the library here and time its step over a scenario.")
    ] = True,
    json_out: JsonOpt = False,
) -> None:
    """Write the designed controllers as C99 for the real-time target, from what verify simulated.

    Verifies the design (its checks must pass), then writes OUT/<name>/: the library, whose logic is
    workbench's fixed C with the prefix replaced (<prefix>.h, <prefix>.c) and whose design is data
    (<prefix>_config.h: sizes and options; <prefix>_data.c: each scenario's parameters and tables);
    <prefix>_replay.c (replays a scenario CSV of verify through the C controller; --time times the
    step); README.md and export.json (with the code and state sizes and the step's cost measured
    here); and the design's verify results and page into REPORTS/<name>/ with the export listed.
    No FILE: every designs/*.toml that can be exported (the others are named).

    Example: workbench export designs/feliu-two-mass.toml --out build --precision float
    """
    from workbench import __version__ as version
    from workbench.cli import render
    from workbench.export import PRECISIONS, check_prefix
    from workbench.report.jsonout import dumps
    from workbench.stages.export import check_exportable
    from workbench.stages.export import export as run_export
    from workbench.stages.load import load_design
    from workbench.stages.publish import publish_verify
    from workbench.stages.verify import verify as run_verify

    paths = _design_files(files)
    if precision not in PRECISIONS:  # bad input before any work
        raise OptionError(f"'{precision}' is not a precision", key="--precision", expected="double or float")
    if prefix is not None:
        check_prefix(prefix)
        if len(paths) > 1:
            raise OptionError("--prefix names one library", key="--prefix", expected="one design file with --prefix")
    if json_out and len(paths) != 1:
        raise OptionError(f"--json takes exactly one design file (got {len(paths)})", key="--json")
    _writable(out)
    _writable(reports, key="--reports")
    console = _console(json_out)
    specs = [load_design(p) for p in paths]
    made, left_out = [], []
    if files:
        for spec in specs:  # before any work: a design the export does not cover is bad input
            check_exportable(spec)
    with _outputs(Path(out)) as tx:
        for spec in specs:
            try:
                check_exportable(spec)
            except OptionError as exc:
                left_out.append(exc.line())  # every shipped design: those that cannot be exported are named
                continue
            with render.progress(console, enabled=not json_out) as prog:
                vr = run_verify(spec, progress=prog)
            from workbench.errors import collected_warnings

            try:
                with collected_warnings() as caught:  # numpy's and casadi's warnings: into export.json, not stderr
                    r = run_export(vr, prefix=prefix, precision=precision, version=version)
            except OptionError as exc:
                if files or exc.key != "export":
                    raise
                left_out.append(exc.line())  # every shipped design: those that cannot be exported are said, not fatal
                continue
            folder = Path(out) / r.design
            for name, text in r.files.items():
                tx.write_text(folder / name, text)
            for name in _earlier_export(folder):  # an export replaces the earlier one whole (another prefix's main())
                if name not in r.files:
                    tx.owns(folder, name)
            manifest = {
                "design": r.design, "prefix": r.prefix, "precision": r.precision, "folder": str(folder),
                "files": sorted(r.files), "scenarios": list(r.scenarios), "not_exported": r.skipped,
            }  # fmt: skip
            if measure:
                from workbench.stages.export import measure_export

                with collected_warnings() as more:
                    manifest["measured"] = measure_export(vr, r)
                caught += more
                worst = manifest["measured"].get("worst_tick") or {}
                if worst.get("fraction_of_period", 0) >= 1:  # a tick that cannot fit its period here
                    caught.append(
                        f"the slowest tick ({worst['step_ns']:,.0f} ns in {worst['scenario']}) does not fit the "
                        f"{manifest['measured']['base_period_s'] * 1e3:g} ms period on this machine: re-measure on the target"
                    )
            if caught:
                manifest["warnings"] = list(caught)
            tx.write_text(folder / "export.json", dumps(manifest))
            tx.also_lock(Path(reports))
            publish_verify(tx, Path(reports), vr, version, export=manifest)
            made.append(manifest)
    if json_out:
        sys.stdout.write(dumps(made[0]))
        return
    from rich.markup import escape

    for m in made:
        console.print(
            f"[bold]{m['design']}[/bold]: {escape(m['folder'])}/{m['prefix']}.h, .c, _config.h, _data.c, _replay.c ({m['precision']})"
        )
        console.print(f"  scenarios: {', '.join(m['scenarios'])}")
        ms = m.get("measured") or {}
        if ms.get("measured"):
            console.print(
                f"  step {ms['step_ns_median']:.0f} ns median, {ms['step_ns_worst']:.0f} ns worst over {ms['ticks']} ticks of "
                f"{ms['scenario']} ({ms['worst_fraction_of_period']:.2g} of the {ms['base_period_s'] * 1e3:g} ms period, this machine); "
                f"code and const tables {ms['text_bytes']} B, state {ms['state_bytes']} B"
            )
            wt = ms["worst_tick"]
            console.print(
                f"  slowest tick of any scenario: {wt['step_ns']:,.0f} ns in {wt['scenario']} ({wt['fraction_of_period']:.2g} of the period)"
            )
        elif ms:
            console.print(f"  [yellow]not measured[/yellow]: {escape(ms['why'])}")
        for k, v in m["not_exported"].items():
            console.print(f"  [yellow]not exported yet[/yellow]: {k} ({escape(v)})")
        for w in m.get("warnings", []):
            console.print(f"  [yellow]warning[/yellow]: {escape(w)}")
    for line in left_out:
        console.print(f"[yellow]not exported[/yellow]: {escape(line)}")


@app.command()
def sil(
    file: Annotated[Path, typer.Argument(help="A flexible-arm design file (TOML).", show_default=False)],
    scenario: Annotated[str, typer.Option("--scenario", help="The scenario to run in real time.", show_default=False)],
    stall: Annotated[
        int, typer.Option("--stall", help="Make the controller busy-wait two periods at this tick (tests the miss path).")
    ] = -1,
    json_out: JsonOpt = False,
) -> None:
    """Run the exported C controller in real time against the engine's plant (software in the loop).

    Verifies the design, exports and compiles its library with a driver that wakes every T_i on an
    absolute monotonic deadline (clock_nanosleep) in its own process, and exchanges sensors and current
    over pipes with the engine's plant in this one. Prints the tick jitter (median, p99, max), the
    deadlines missed (a current written after the next deadline: the amplifier held the last one), the
    machine's load, and the tip against verify's (equal when no deadline is missed). Runs as long as the
    scenario (its duration in real time).

    Example: workbench sil designs/feliu-two-mass.toml --scenario adaptive-54g
    """
    from workbench import kinds
    from workbench.cli import render
    from workbench.report.jsonout import dumps
    from workbench.sil import run_sil
    from workbench.spec.load import require_scenario
    from workbench.stages.load import load_design
    from workbench.stages.verify import verify as run_verify

    spec = load_design(file)
    reason = kinds.of(spec).sil_refusal(spec)
    if reason:
        raise OptionError(f"design '{spec.meta.name}': {reason}", key="sil", expected="a flexible-arm design with scenarios")
    require_scenario(spec, scenario, "--scenario")
    console = _console(json_out)
    with render.progress(console, enabled=not json_out) as prog:
        vr = run_verify(spec, progress=prog)
        if not vr.passed:
            failed = ", ".join(c.name for c in vr.checks if not c.passed)
            raise OptionError(
                f"design '{vr.name}' does not verify (failed: {failed})", key="sil", expected="a design whose checks pass"
            )
        r = run_sil(vr, scenario, stall=stall, progress=prog)
    d = r.as_dict()
    if json_out:
        sys.stdout.write(dumps(d))
        return
    render.sil_table(console, d)


@app.command()
def identify(
    data: Annotated[Path, typer.Argument(help="A recorded experiment (CSV).", show_default=False)],
    spec: Annotated[
        Path | None, typer.Option("--spec", help="ID.toml: the CSV's columns and units, the structure, the design it completes.")
    ] = None,
    design: Annotated[
        Path | None, typer.Option("--design", help="Without --spec: the design it completes (default: the CSV's).")
    ] = None,
    masses: Annotated[
        int | None, typer.Option("--masses", help="Without --spec: the model's masses (the design's count).")
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="Results go to OUT/<design name>-identified/.")] = Path("identified"),
    resample: Annotated[
        bool, typer.Option("--resample", help="Interpolate a non-uniform time column onto its median step.")
    ] = False,
    json_out: JsonOpt = False,
) -> None:
    """Estimate the arm and motor of a design from a recorded experiment; write the identified design.

    Fits the grey-box model of (1)-(3) (masses, stiffness, motor inertia, viscous and Coulomb
    friction) by a frequency-domain start and a prediction-error refinement; writes
    OUT/<name>-identified/<name>-identified.toml (the design with \\[arm] and \\[motor] identified: verify it),
    arm-motor.toml (the fragment, standard errors in comments), identify.json and identify.html.
    A CSV that verify wrote for an identification scenario needs no --spec.

    Example: workbench identify reports/feliu-two-mass/scenario-identification.csv

    Example: workbench identify lab-run.csv --spec lab-run.toml --out identified
    """
    from workbench import __version__ as version
    from workbench.cli import render
    from workbench.report.jsonout import dumps
    from workbench.stages.identify import identify_file
    from workbench.stages.publish import publish_identify

    _writable(out)
    console = _console(json_out)
    from workbench.errors import collected_warnings

    with render.progress(console, enabled=not json_out) as prog, collected_warnings() as caught:
        result = identify_file(data, spec=spec, design=design, masses=masses, resample=resample, progress=prog)
    if caught:  # numpy's and scipy's warnings on the record: into the result (its JSON and page), not stderr
        import dataclasses

        result = dataclasses.replace(result, warnings=(*result.warnings, *caught))
    with _outputs(Path(out)) as tx:
        d = publish_identify(tx, Path(out), result, version)
        # rendered before the files are committed: printing cannot fail after writing
        shown = dumps(d) if json_out else render.captured(console, lambda c: render.identify_tables(c, d))
    sys.stdout.write(shown)


def _design_files(files: list[Path] | None) -> list[Path]:
    """The files given, or every designs/*.toml below the working folder."""
    if files:
        return list(files)
    found = sorted(Path("designs").glob("*.toml"))
    if not found:
        raise OptionError(
            "no design file given and no designs/*.toml here", expected="a design file, e.g. designs/feliu-two-mass.toml"
        )
    return found


def main() -> None:
    """Console-script entry point: one error path for every command."""
    import signal

    _state.update(interrupted=False, tx=None, outcome=0, kept=None)
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        _no_empty_places(sys.argv[1:])
        rv = app(standalone_mode=False)
    except BaseException as exc:
        sys.exit(_report(exc))
    finally:
        signal.signal(signal.SIGINT, previous)
    if rv == 130:  # typer turns Ctrl-C into exit code 130
        sys.exit(_report(KeyboardInterrupt()))
    sys.exit(rv if isinstance(rv, int) else 0)


#: The options that name a place to write: an empty one would be the working folder (``Path("")`` is ".").
_PLACES = ("--out", "--reports", "--junit")


def _no_empty_places(args: list[str]) -> None:
    """``--out ""`` (or ``--out=``) is refused before typer turns it into the working folder."""
    for i, a in enumerate(args):
        name, eq, value = a.partition("=")
        if name in _PLACES and ((eq and not value.strip()) or (not eq and i + 1 < len(args) and not args[i + 1].strip())):
            raise OptionError("is empty", key=name, expected="a path where results can be written")


def _on_sigint(signum, frame) -> None:
    """Ctrl-C raises KeyboardInterrupt as usual, and is remembered: a solver or library that
    catches it and reports a failure of its own still ends the run as an interrupt."""
    _state["interrupted"] = True
    raise KeyboardInterrupt


def _report(exc: BaseException) -> int:
    """The one error path: a line on stderr; the exit code of docs/reference/exit-codes.md."""
    try:  # typer ≥ 0.17 vendors click as typer._click; older typer uses click itself
        from typer._click import exceptions as cexc
    except ImportError:  # pragma: no cover
        from click import exceptions as cexc

    from workbench.errors import WorkbenchError

    if isinstance(exc, SystemExit):
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    if isinstance(exc, typer.Exit):
        return exc.exit_code
    if isinstance(exc, BrokenPipeError):  # stdout's reader left (… | head): the results are written
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the interpreter's last flush does not fail too
        return _state["outcome"]
    if isinstance(exc, KeyboardInterrupt | typer.Abort) or _state["interrupted"]:
        tx = _state["tx"]
        done = tx is not None and tx.committed
        if _state["kept"] and not done:  # an interrupted sweep keeps its chunks done, marked incomplete
            sys.stderr.write(f"interrupted: {_state['kept']}; nothing else was written\n")
        else:
            sys.stderr.write("interrupted: " + ("after the results were written in full\n" if done else "nothing was written\n"))
        return 130
    if isinstance(exc, WorkbenchError):
        sys.stderr.write(f"error: {exc.line()}\n")
        return exc.exit_code
    if isinstance(exc, cexc.UsageError):
        if isinstance(exc, getattr(cexc, "NoArgsIsHelpError", ())):
            return 2  # the help was printed; no error line
        where = f"{exc.ctx.command_path}: " if exc.ctx is not None else ""
        sys.stderr.write(f"error: {where}{exc.format_message()}\n")
        return 2
    if not isinstance(exc, Exception):
        raise exc
    if _state["debug"]:  # an internal error: short message, traceback on request
        import traceback

        traceback.print_exception(exc)
    else:
        sys.stderr.write(f"internal error: {type(exc).__name__}: {exc} (this is a bug; run with --debug for the traceback)\n")
    return 3
