"""The ``reports`` fixture's folder, made in the background for a whole-suite run on xdist workers
(``tests/conftest.py``, ``pytest_configure``): ``python tests/make_reports.py ROOT`` verifies every shipped
design into ROOT/reports and marks it done (or failed). It runs holding the fixture's lock, inherited from
the controller, which the workers wait on."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from conftest import _make_whole, verify_shipped  # noqa: E402

if __name__ == "__main__":
    root = Path(sys.argv[1])
    try:
        _make_whole(root / "reports", root / "reports.done", root / "reports.failed", verify_shipped)
    except BaseException:
        sys.exit(1)
