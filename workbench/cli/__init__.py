"""The thin command-line layer (typer + rich): parse, call the library, render.

The only place that prints, reads the terminal or exits. May import anything of
the library; nothing imports it (a kind's table hook imports its renderer lazily).

A command's BLAS runs on one thread (:func:`one_blas_thread`), before anything here
imports numpy.
"""

import os

#: The thread-count variables of the BLAS libraries numpy and scipy load (their own OpenBLAS
#: copies; MKL where numpy is built with it), each set to 1 unless the user set it.
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """One BLAS thread in this process and every process it starts (sweep workers, tests' children),
    unless the environment already says how many.

    The workbench's matrices are small (an arm's 4–12 states; an identification's 10⁴ × 10 regressor):
    a second OpenBLAS thread never shortened a command (measured: ``design --tune`` 17.1 s on one thread
    against 17.6 s on two, which burnt 27.9 s of CPU against 16.9 s — the idle thread spins), and it
    steals the core a sweep's second worker needs. One thread also makes a reduction's order, and so its
    last bits, independent of the machine's core count. Takes effect only before numpy is imported.
    """
    for name in BLAS_THREADS:
        os.environ.setdefault(name, "1")


one_blas_thread()

from workbench.cli.app import app, main  # noqa: E402  (after the BLAS threads are fixed)

__all__ = ["BLAS_THREADS", "app", "main", "one_blas_thread"]
