"""The exported controller's cost on this machine: ``step`` per tick (ns), code and state size.

    python3 benchmarks/bench_export.py

Exports designs/feliu-two-mass.toml and designs/hwang-3dof.toml (C, double and float); ``workbench
export`` compiles each library with gcc -O2 and times its step with the replay harness's ``--time``
mode over the first exported scenario's record (every tick's recorded inputs, 200 repetitions; the
median and the worst tick of the best repetition; the times include clock_gettime's own cost), and
reads the object code's size (``size``: code and const tables, the scenarios' references among them)
and sizeof(state) — the figures export.json and the design's page carry. Compared with the base
period (3 ms for the arm, 1 ms for Hwang's controller): the margin a real-time loop has. Reference:
python-control has no code generation; the engine's own step (numba) is timed by bench_engine.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for design in ("feliu-two-mass", "hwang-3dof"):
            for precision in ("double", "float"):
                p = subprocess.run(
                    [sys.executable, "-m", "workbench", "export", str(ROOT / "designs" / f"{design}.toml"), "--out", str(tmp / "c"),
                     "--reports", str(tmp / "r"), "--precision", precision, "--json"],
                    check=True, capture_output=True, text=True,
                )  # fmt: skip
                m = json.loads(p.stdout)["measured"]
                if not m["measured"]:
                    print(f"{design} {precision}: not measured ({m['why']})")
                    continue
                print(
                    f"{design} {precision:6s}, scenario {m['scenario']} ({m['ticks']} ticks): step median {m['step_ns_median']:.0f} ns, "
                    f"worst {m['step_ns_worst']:.0f} ns (base period {m['base_period_s'] * 1e9:,.0f} ns: "
                    f"{1 / m['worst_fraction_of_period']:,.0f}x margin at the worst tick); code and const tables "
                    f"{m['text_bytes']} B, data {m['data_bytes']} B; state {m['state_bytes']} B"
                )
                wt = m["worst_tick"]
                print(
                    f"    slowest tick of any scenario: {wt['step_ns']:,.0f} ns in {wt['scenario']} ({wt['fraction_of_period']:.2g} of the period)"
                )


if __name__ == "__main__":
    main()
