"""Recorded data is untrusted input (issue 33): the probe's reproductions as a corpus. Each bad record,
identification file or option is exit 2 (4 for a fit that is not physical), one stderr line, nothing
written, in under 10 s."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

DESIGNS = Path(__file__).resolve().parent.parent / "designs"


@pytest.fixture(scope="module")
def two_mass_record_ident(reports):
    """The shipped two-mass record identified (the library's result, its design text checked)."""
    from workbench.stages.identify import identify_file

    return identify_file(reports / "feliu-two-mass" / "scenario-identification.csv")


@pytest.fixture
def record(reports, tmp_path):
    """The two-mass identification record verify wrote, in a folder of its own: (its lines, the design)."""
    src = reports / "feliu-two-mass" / "scenario-identification.csv"
    lines = src.read_text().split("\n")
    lines[0] = f"# design: {DESIGNS / 'feliu-two-mass.toml'}"
    return lines


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines).rstrip("\n") + "\n")
    return path


def _scaled(lines: list[str], column: str, factor: float) -> list[str]:
    head = lines[2].split(",")
    j = [h.split(" [")[0] for h in head].index(column)
    out = lines[:3]
    for ln in lines[3:]:
        if not ln:
            continue
        v = ln.split(",")
        v[j] = repr(float(v[j]) * factor)
        out.append(",".join(v))
    return out


def _renamed(lines: list[str], old: str, new: str) -> list[str]:
    return [*lines[:2], lines[2].replace(old, new, 1), *lines[3:]]


def _check(cli, tmp_path, args, code, phrase):
    before = sorted(p.name for p in tmp_path.iterdir())
    # CPU time, not the wall clock: a loaded machine stretches the one, not the other
    t0 = time.process_time()
    r = cli(*args)
    took = time.process_time() - t0
    assert r.code == code, (args, r.code, r.err)
    assert len(r.err.strip().splitlines()) == 1 and phrase in r.err, (args, r.err)
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "something was written"
    assert took < 10, (args, took)


CASES = {
    # (what the record becomes, the phrase of its one line, the exit code)
    "a mass column renamed theta_x_measured": (
        lambda ls: _renamed(ls, "theta_2_measured", "theta_x_measured"),
        "is not theta_<j>_measured",
        2,
    ),
    "a mass column renamed theta__measured": (
        lambda ls: _renamed(ls, "theta_2_measured", "theta__measured"),
        "is not theta_<j>_measured",
        2,
    ),
    "a header cell 'current [A] x'": (lambda ls: _renamed(ls, "current [A]", "current [A] x"), "is not a column name", 2),
    "a header cell 'cur]rent'": (lambda ls: _renamed(ls, "current [A]", "cur]rent [A]"), "is not a column name", 2),
    "a duplicated current column": (lambda ls: _renamed(ls, "theta_1 [rad]", "current [A]"), "is named twice", 2),
    "a quoted cell over two lines": (
        lambda ls: [*ls[:8], '"1\n2"' + ls[8][ls[8].index(",") :], *ls[9:]],
        "a quoted cell spans lines",
        2,
    ),
    "the motor x 1e300": (lambda ls: _scaled(ls, "motor", 1e300), "not an angle of an arm in motion", 2),
    "a mass angle x 1e-300": (lambda ls: _scaled(ls, "theta_1_measured", 1e-300), "not an angle of an arm in motion", 2),
}


def test_a_fit_that_is_not_physical_writes_nothing(two_mass_record_ident):
    # The last guard (issue 33, item 4): the identified design must be one `workbench design` accepts —
    # here its masses made 7.5e26 lb, what the probe's Θ₁ × 1e-300 record gave — else exit 4 (SolverError)
    # before a file is staged (identify returns the checked text; publish only writes it).
    import dataclasses as dc

    from workbench.errors import SolverError
    from workbench.stages.identify import physical_design_text

    ident = two_mass_record_ident
    assert physical_design_text(ident) == ident.design_text  # the real fit is physical
    est = dict(ident.estimates)
    key = next(k for k in est if k.startswith("arm.masses"))
    est[key] = np.full_like(np.asarray(est[key], dtype=float), 7.5e26)
    with pytest.raises(SolverError, match="the fit is not physical: .*absurdly large"):
        physical_design_text(dc.replace(ident, estimates=est))
    assert SolverError.exit_code == 4


@pytest.mark.parametrize("case", list(CASES))
def test_bad_records_are_one_line(cli, tmp_path, record, case):
    make, phrase, code = CASES[case]
    f = _write(tmp_path / "record.csv", make(list(record)))
    _check(cli, tmp_path, ["identify", f.name, "--out", "out"], code, phrase)


def test_a_record_cut_short_and_one_with_a_nul(cli, tmp_path, record):
    text = "\n".join(record).rstrip("\n")
    (tmp_path / "cut.csv").write_text(text[:-3])  # the last number cut, no line end
    _check(cli, tmp_path, ["identify", "cut.csv", "--out", "out"], 2, "ends inside a row")
    (tmp_path / "nul.csv").write_text(text[:500] + "\0" + text[500:] + "\n")
    _check(cli, tmp_path, ["identify", "nul.csv", "--out", "out"], 2, "holds a NUL byte")


def test_two_million_rows_are_refused_at_once(cli, tmp_path, record):
    # The reader counts the lines first (8 MiB blocks): 2,000,000 rows are one line in well under 10 s,
    # before a cell is parsed (the bound: a million rows).
    with open(tmp_path / "big.csv", "w") as fh:
        fh.write("\n".join(record[:3]) + "\n")
        fh.write((record[10] + "\n") * 2_000_000)
    _check(cli, tmp_path, ["identify", "big.csv", "--out", "out"], 2, "has more than 1,000,000 rows")


def test_a_byte_order_mark_is_accepted(tmp_path, record):
    from workbench.identification.data import read_table

    f = tmp_path / "bom.csv"
    f.write_text("\ufeff" + "\n".join(record).rstrip("\n") + "\n")
    tab = read_table(f)
    assert tab.meta["design"].endswith("feliu-two-mass.toml") and "motor" in tab.columns and tab.rows == 10_000


def test_paths_that_are_not_files(cli, tmp_path, record):
    # A FIFO would hang the reader and /dev/zero fill the memory: each path a command opens is checked first.
    os.mkfifo(tmp_path / "fifo")
    for args in (["identify", "fifo", "--out", "out"], ["verify", "fifo"], ["design", "fifo"], ["identify", "/dev/zero"]):
        _check(cli, tmp_path, args, 2, "not a regular file")
    _check(cli, tmp_path, ["design", str(tmp_path)], 2, "is a directory")
    lines = list(record)
    lines[0] = f"# design: {tmp_path / 'fifo'}"  # the record's design line names a FIFO
    _write(tmp_path / "r.csv", lines)
    _check(cli, tmp_path, ["identify", "r.csv", "--out", "out"], 2, "is a FIFO")


def test_identification_files_that_are_not(cli, tmp_path, record):
    _write(tmp_path / "r.csv", record)
    design = DESIGNS / "feliu-two-mass.toml"
    twice = f'[identify]\ndesign = "{design}"\n[columns]\nmasses = ["theta_1_measured", "theta_1_measured"]\n'
    (tmp_path / "twice.toml").write_text(twice)
    _check(
        cli, tmp_path, ["identify", "r.csv", "--spec", "twice.toml", "--out", "out"], 2, "names column 'theta_1_measured' twice"
    )
    for depth in (300, 5000):
        (tmp_path / "deep.toml").write_text("[identify]\na = " + "[" * depth + "]" * depth + "\n")
        _check(cli, tmp_path, ["identify", "r.csv", "--spec", "deep.toml", "--out", "out"], 2, "deep.toml")


def test_set_is_one_value(cli, tmp_path):
    f = str(DESIGNS / "feliu-two-mass.toml")
    _check(cli, tmp_path, ["design", f, "--set", 'outer.R2=1\ndesign.name="zz"'], 2, "is not one TOML value")
    _check(cli, tmp_path, ["design", f, "--set", "outer.R1=" + "[" * 2000 + "]" * 2000], 2, "nested too deeply")


def test_output_places_and_names(cli, tmp_path):
    f = str(DESIGNS / "feliu-two-mass.toml")
    _check(cli, tmp_path, ["verify", f, "--out", ""], 2, "--out: is empty")
    _check(cli, tmp_path, ["export", f, "--reports="], 2, "--reports: is empty")
    _check(cli, tmp_path, ["export", f, "--prefix", "abc\n"], 2, "'abc\\n' is not a C identifier")


def test_a_file_name_cannot_write_toml(cli, tmp_path, record):
    # The record's name, copied into the identified design's comments, had its newline start a TOML line.
    name = 'evil\nname = "x".csv'
    _write(tmp_path / name, record)
    r = cli("identify", name, "--out", "out")
    assert r.code == 0, r.err
    import workbench

    (design,) = (tmp_path / "out").glob("*/*-identified.toml")
    text = design.read_text()
    assert "evil\\nname" in text
    spec = workbench.load_design(design)
    assert spec.meta.name == "feliu-two-mass-identified"
    # issue 31, item 7: it tells the truth about itself — its own title, not the original's header comments
    assert "identified from evil\\nname" in spec.meta.title and "Sec. 6.2: the two-mass flexible arm" not in text


def test_jobs_are_capped_at_the_cores():
    from workbench.stages.sweep import MAX_JOBS_PER_CORE, _jobs

    assert _jobs(1000, 400) == min(400, MAX_JOBS_PER_CORE * (os.cpu_count() or 1))


pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo") or shutil.which("true") is None, reason="POSIX")


def test_two_million_rows_in_bounded_memory(tmp_path, record):
    # The probe's 2,000,000-row record reached 7.97 GB. Refused now by counting lines in 8 MiB blocks:
    # the process's peak memory is the interpreter's and its libraries' (measured ~80 MB), far below the
    # 2 GiB bound README states, and it uses well under 10 s of CPU. The peak is the child's own VmHWM (its
    # memory map's high-water mark, new at exec): ru_maxrss would carry the forking test process's size.
    import subprocess
    import sys

    with open(tmp_path / "big.csv", "w") as fh:
        fh.write("\n".join(record[:3]) + "\n")
        fh.write((record[10] + "\n") * 2_000_000)
    probe = (
        "import sys\n"
        "sys.argv = ['workbench', 'identify', 'big.csv', '--out', 'out']\n"
        "try:\n"
        "    from workbench.cli.app import main\n"
        "    main()\n"
        "finally:\n"
        "    hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0].split()[1]\n"
        "    open('peak_kb', 'w').write(hwm)\n"
        "    import resource\n"
        "    ru = resource.getrusage(resource.RUSAGE_SELF)\n"
        "    open('cpu_s', 'w').write(str(ru.ru_utime + ru.ru_stime))\n"
    )
    p = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    # the child's own CPU time (imports included), which load does not stretch as it does the wall clock
    assert float((tmp_path / "cpu_s").read_text()) < 10
    assert p.returncode == 2 and "more than 1,000,000 rows" in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    peak = int((tmp_path / "peak_kb").read_text()) * 1024
    assert peak < 1 << 30, peak
    assert not (tmp_path / "out").exists()
