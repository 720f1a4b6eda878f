"""The thin command-line layer (typer + rich)."""

from workbench.cli.app import app, main

__all__ = ["app", "main"]
