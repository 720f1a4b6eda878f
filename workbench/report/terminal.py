"""Terminal tables' common parts: numbers, poles and polynomials as text, a table that never cuts a
name or a number (:func:`grid`), the key/value table, the paper comparison.

Each kind's tables (``workbench/kinds/<kind>/tables.py``) draw with these on the console the CLI
hands them; the CLI owns the console (colour, width, when to print). Computes nothing.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

__all__ = ["cpx", "cpx_list", "escaped", "fmt", "frequencies", "grid", "is_pair", "kv_table", "mass_unit", "or_dash",
           "paper_table", "poles_text", "poly"]  # fmt: skip


def or_dash(x, spec: str) -> str:
    """``spec`` of a number; "—" for a figure that is not one (null: not finite)."""
    return spec.format(x) if isinstance(x, int | float) and np.isfinite(x) else "—"


def fmt(x: Any, digits: int = 6) -> str:
    """A number, a [re, im] pair, or a list of them, compactly."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | float):
        return f"{x:.{digits}g}"
    if isinstance(x, list) and x and all(is_pair(v) for v in x):
        return cpx_list(x, digits)
    if isinstance(x, list):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    return str(x)


def is_pair(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(isinstance(a, int | float) for a in v)


def cpx(pair: list, digits: int = 6) -> str:
    re, im = pair
    if not im:
        return f"{re:.{digits}g}"
    return f"{re:.{digits}g}{'+' if im >= 0 else '−'}{abs(im):.{digits}g}j"


def cpx_list(pairs: list, digits: int = 6) -> str:
    return ", ".join(cpx(p, digits) for p in pairs) if pairs else "none"


def poles_text(pairs: list, digits: int = 5) -> str:
    """s-plane poles as a control engineer reads them: a conjugate pair once, "a ± bj" with its damping ζ
    and natural frequency ω_n (rad/s); a real pole with its time constant; "none" for none."""
    import math

    out = []
    for a, b in pairs or []:
        if b < 0 and any(abs(a - a2) < 1e-12 * max(1.0, abs(a)) and abs(b + b2) < 1e-9 * max(1.0, abs(b)) for a2, b2 in pairs):
            continue  # the lower half of a pair already shown
        if b:
            wn = math.hypot(a, b)
            out.append(f"{a:.{digits}g} ± {abs(b):.{digits}g}j (ζ {-a / wn:.3g}, ω_n {wn:.4g} rad/s)")
        else:
            out.append(f"{a:.{digits}g}" + (f" (τ {1 / abs(a):.3g} s)" if a else ""))
    return "; ".join(out) if out else "none"


def frequencies(w: list, digits: int = 4) -> str:
    """Frequencies in rad/s and Hz."""
    import math

    if not w:
        return "none"
    return ", ".join(f"{x:.{digits}g}" for x in w) + " rad/s (" + ", ".join(f"{x / (2 * math.pi):.{digits}g}" for x in w) + " Hz)"


def poly(c: list, digits: int = 6) -> str:
    """Coefficients (descending) as a polynomial in s."""
    n = len(c) - 1
    terms = []
    for k, a in enumerate(c):
        if a == 0:
            continue
        p = n - k
        coef = "" if a == 1 and p > 0 else "-" if a == -1 and p > 0 else f"{a:.{digits}g} "
        s = f"{a:.{digits}g}" if p == 0 else coef + ("s" if p == 1 else f"s^{p}")
        terms.append(s)
    return " + ".join(terms).replace("+ -", "− ") if terms else "0"


def escaped(text) -> str:
    """A design file's own text in a table: printed as written (rich markup escaped)."""
    from rich.markup import escape

    return escape(str(text))


def _longest_word(cell: str) -> int:
    from rich.text import Text

    plain = Text.from_markup(cell).plain if "[" in cell else cell
    return max((len(w) for w in plain.replace("\n", " ").split(" ")), default=0)


def grid(console: Console, title: str, headers, rows, *, styles=None) -> None:
    """Print a table that never cuts a name or a number (issue 20): every column at least as wide as
    its longest word (text wraps only at spaces); when the columns cannot all fit the console's width,
    each row becomes a block of "header  value" lines under its first cell (a stacked layout).
    ``rows``: lists of strings (rich markup allowed); ``styles``: a style per row (or None)."""
    headers = list(headers)
    mins = [max([_longest_word(h) for h in [headers[j]]] + [_longest_word(r[j]) for r in rows]) for j in range(len(headers))]
    need = sum(mins) + 3 * len(headers) + 1
    styles = styles or [None] * len(rows)
    if need <= console.width:
        t = Table(title=title, title_justify="left", header_style="bold")
        for h, w in zip(headers, _widths(headers, rows, mins, console.width), strict=True):
            t.add_column(h, width=w, overflow="fold")
        for r, st in zip(rows, styles, strict=True):
            t.add_row(*r, style=st)
        console.print(t)
        return
    key_w = max(len(h) for h in headers[1:]) + 2 if len(headers) > 1 else 4
    key_w = min(max(key_w, max(_longest_word(r[0]) for r in rows)), max(12, console.width // 3))
    value_w = max([_longest_word(v) for r in rows for v in r[1:]] + [1])
    t = Table(title=title, title_justify="left", header_style="bold", show_header=False, expand=True)
    t.add_column("", min_width=key_w, max_width=key_w, overflow="fold")  # a row's name wraps here, at spaces
    t.add_column("", min_width=value_w, overflow="fold")
    for r, st in zip(rows, styles, strict=True):
        t.add_row(f"[bold]{r[0]}[/bold]", "", style=st)
        for j, (h, v) in enumerate(zip(headers[1:], r[1:], strict=True)):
            t.add_row(f"  {h}", v, style=st, end_section=j == len(headers) - 2)
    console.print(t)


def _longest_line(cell: str) -> int:
    from rich.text import Text

    plain = Text.from_markup(cell).plain if "[" in cell else cell
    return max((len(x) for x in plain.split("\n")), default=0)


def _widths(headers, rows, mins: list[int], width: int) -> list[int]:
    """Each column's width, decided here rather than by rich (whose shrinking can leave a table wider than
    the console, and the console then crops its last columns: the verdict): every column its longest word,
    then the room left shared out toward each column's longest line, the narrowest needs first."""
    natural = [max([_longest_line(headers[j])] + [_longest_line(r[j]) for r in rows]) for j in range(len(headers))]
    room = width - (sum(mins) + 3 * len(headers) + 1)
    out = list(mins)
    for j in sorted(range(len(out)), key=lambda j: natural[j] - mins[j]):
        give = min(natural[j] - out[j], room)
        out[j] += max(give, 0)
        room -= max(give, 0)
    return out


def kv_table(title: str, rows: list[tuple[str, str, str]]) -> Table:
    t = Table(title=title, title_justify="left", show_header=True, header_style="bold")
    t.add_column("quantity")
    t.add_column("value")
    t.add_column("eq.", style="dim")
    for r in rows:
        t.add_row(*r)
    return t


def mass_unit(d: dict) -> str:
    """The file's mass unit as its [design] units string declares it (:mod:`workbench.spec.units`)."""
    from workbench.spec.units import declared_units

    return declared_units(d.get("design", {}).get("units")).mass_label()


def paper_table(console: Console, d: dict) -> None:
    if d["paper"]:
        rows, styles = [], []
        notes = []
        for r in d["paper"]:
            rel = r.get("rel_diff")
            rel_s = "—" if rel is None else f"{rel:.1e}"
            note = r.get("note") or r.get("error", "")
            if note:
                notes.append(note)
                rel_s += f" \\[{len(notes)}]"
            styles.append("" if rel is not None and rel < 1e-3 else "yellow")
            rows.append([escaped(r["key"]), escaped(r["where"]), fmt(r["paper"], 6), fmt(r["computed"], 6), rel_s])
        grid(console, "Paper vs computed", ["quantity", "eq.", "paper", "computed", "rel. diff"], rows, styles=styles)
        for i, note in enumerate(notes, 1):
            console.print(f"  [{i}] {note}", markup=False)
    for w in d.get("warnings", []):
        console.print(f"[yellow]warning:[/yellow] {w}")
