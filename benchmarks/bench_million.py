"""Benchmark: a million-sample ``workbench sweep`` — wall time against a hundred 10,000-sample sweeps, and the
peak memory of the whole process tree (the command and its worker processes).

    python3 benchmarks/bench_million.py                    # 10,000 then 1,000,000 samples (minutes on 2 cores)
    python3 benchmarks/bench_million.py --samples 100000   # a quicker look at the same ratio

Each sweep is the fresh command of issue 28 (``workbench sweep designs/feliu-two-mass.toml --scenario adaptive-54g
--vary payload=0.07:0.35 --samples N --json``), its CSV streamed chunk by chunk. The tree's memory is the sum of
the resident sets of the command and every descendant, read from /proc every 0.1 s (the peak of the sum, not of
each process alone, which is what ``/usr/bin/time`` would give). Linear time: the long sweep's ``wall_s`` over
(N / 10,000) times the short one's (issue 28's bound: 1.1).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _tree_rss(pid: int) -> int:
    """The resident bytes of ``pid`` and all its descendants (0 once it has gone)."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    page = os.sysconf("SC_PAGE_SIZE")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{entry}/statm") as fh:
                rss[int(entry)] = int(fh.read().split()[1]) * page
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(int(fields[1]), []).append(int(entry))
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo += children.get(p, [])
    return total


def run(samples: int, out: str) -> dict:
    cmd = [sys.executable, "-m", "workbench", "sweep", "designs/feliu-two-mass.toml", "--scenario", "adaptive-54g"]
    cmd += ["--vary", "payload=0.07:0.35", "--samples", str(samples), "--json", "--out", out]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peak = 0
    while p.poll() is None:
        peak = max(peak, _tree_rss(p.pid))
        time.sleep(0.1)
    out_text, err = p.communicate()
    whole = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"the sweep failed ({p.returncode}): {err.strip()[-400:]}")
    d = json.loads(out_text)
    return {"samples": samples, "wall_s": d["wall_s"], "whole_s": whole, "peak_tree_rss": peak, "csv": d["csv"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=1_000_000, help="the long sweep's samples (default 1,000,000)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="wb-million-") as tmp:
        short = run(10_000, tmp)
        long = run(args.samples, tmp)
        size = Path(long["csv"]).stat().st_size
    ratio = long["wall_s"] / (short["wall_s"] * args.samples / 10_000)
    gib = long["peak_tree_rss"] / 2**30
    print(f"  10,000 samples: wall_s {short['wall_s']:.2f} s (whole command {short['whole_s']:.2f} s), "
          f"peak tree RSS {short['peak_tree_rss'] / 2**20:.0f} MiB")  # fmt: skip
    print(f"  {args.samples:,} samples: wall_s {long['wall_s']:.1f} s (whole command {long['whole_s']:.1f} s), "
          f"peak tree RSS {long['peak_tree_rss'] / 2**20:.0f} MiB, CSV {size / 2**20:.0f} MiB")  # fmt: skip
    print(f"  linear time: {ratio:.3f} x the short sweep's per sample (bound 1.1: {'met' if ratio <= 1.1 else 'not met'})")
    print(f"  memory: {gib:.2f} GiB for the whole tree (bound 1 GiB: {'met' if gib < 1 else 'not met'})")
    bound = 60.0 * args.samples / 1_000_000  # issue 28's 60 s is for a million: another count, its share
    print(
        f"  wall: {long['wall_s']:.1f} s (issue 28's 60 s for 1,000,000 samples"
        + ("" if args.samples == 1_000_000 else f", {bound:.1f} s for {args.samples:,}")
        + f", asked of an engine within 3x of the roofline: {'met' if long['wall_s'] <= bound else 'not met'})"
    )


if __name__ == "__main__":
    main()
