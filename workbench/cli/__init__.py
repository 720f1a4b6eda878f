"""The thin command-line layer (typer + rich): parse, call the library, render.

The only place that prints, reads the terminal or exits. May import anything of
the library; nothing imports it (a kind's table hook imports its renderer lazily).
"""

from workbench.cli.app import app, main

__all__ = ["app", "main"]
