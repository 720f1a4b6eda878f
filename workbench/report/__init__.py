"""Outputs: the JSON contract, atomic files, HTML reports."""

__all__: list[str] = []
