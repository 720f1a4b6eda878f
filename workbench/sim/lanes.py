"""The manipulator's step for many members at once, in SIMD lanes.

casadi compiles the step (:mod:`workbench.sim.manipulator`) as scalar C: one member per call, 9,426
instructions a member and period for Hwang's arm, about 2.3 instructions a nanosecond (the thirteenth
session's account in docs/explanation/performance.md). This module writes the same instructions, read
one by one from casadi's own algorithm of the SX function (``Function.instruction_id`` and its inputs,
outputs and constants), as C on GCC's vector types: each variable holds one value per member, four
members (AVX2) or two advance together, and one compiled call runs every group of members over a chunk
of periods.

The arithmetic is the same IEEE operations in the same order as casadi's generated C, which the engine
ran before (casadi's virtual machine differs from its C only in fmin and fmax of +0 and −0):

- + − × ÷ are exact per lane, whatever the vector width;
- contraction to FMA is off (``-ffp-contract=off``; AVX2 without ``-mfma``);
- the library functions (sin, cos, sqrt, pow, fmin, …) are called lane by lane, the very calls casadi
  makes; a sin and a cos of one variable are one ``sincos``, glibc's same code.

So each member's numbers are those of casadi's compiled step bit for bit (``tests/test_lanes.py`` holds
every operation, and a batch's whole run, to it exactly), at a quarter of its time
(``benchmarks/bench_manipulator.py``; what is left is two thirds the arithmetic, one third glibc's
scalar ``sincos``).

A function with an operation this module does not write (the tables of ``_ops``) is refused
(:class:`NotLaned`): the caller then runs casadi's compiled step.
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass

import numpy as np

__all__ = ["LaneStep", "NotLaned", "lane_count", "lane_step"]


class NotLaned(ValueError):
    """The function has an operation (or a form) that :func:`lane_source` does not write."""


def _ops() -> tuple[dict, dict, dict]:
    import casadi as ca

    vector = {  # operations on whole vectors: exact per lane
        ca.OP_ADD: "({0}+{1})",
        ca.OP_SUB: "({0}-{1})",
        ca.OP_MUL: "({0}*{1})",
        ca.OP_DIV: "({0}/{1})",
        ca.OP_NEG: "(-{0})",
        ca.OP_TWICE: "(2.*{0})",  # casadi's C: (2.*a)
        ca.OP_SQ: "({0}*{0})",  # casadi_sq: x*x
        ca.OP_INV: "(1./{0})",
        ca.OP_ASSIGN: "{0}",
    }
    unary = {  # a library call (or casadi's helper) lane by lane
        ca.OP_SIN: "sin({0})", ca.OP_COS: "cos({0})", ca.OP_TAN: "tan({0})", ca.OP_EXP: "exp({0})",
        ca.OP_LOG: "log({0})", ca.OP_SQRT: "sqrt({0})", ca.OP_FABS: "fabs({0})", ca.OP_ASIN: "asin({0})",
        ca.OP_ACOS: "acos({0})", ca.OP_ATAN: "atan({0})", ca.OP_SINH: "sinh({0})", ca.OP_COSH: "cosh({0})",
        ca.OP_TANH: "tanh({0})", ca.OP_FLOOR: "floor({0})", ca.OP_CEIL: "ceil({0})", ca.OP_ERF: "erf({0})",
        ca.OP_NOT: "(double)(!{0})", ca.OP_SIGN: "wb_sign({0})",
    }  # fmt: skip
    binary = {
        ca.OP_POW: "pow({0},{1})", ca.OP_CONSTPOW: "pow({0},{1})", ca.OP_FMIN: "fmin({0},{1})",
        ca.OP_FMAX: "fmax({0},{1})", ca.OP_ATAN2: "atan2({0},{1})", ca.OP_FMOD: "fmod({0},{1})",
        ca.OP_COPYSIGN: "copysign({0},{1})", ca.OP_LT: "(double)({0}<{1})", ca.OP_LE: "(double)({0}<={1})",
        ca.OP_EQ: "(double)({0}=={1})", ca.OP_NE: "(double)({0}!={1})", ca.OP_AND: "(double)({0}&&{1})",
        ca.OP_OR: "(double)({0}||{1})", ca.OP_IF_ELSE_ZERO: "({0}?{1}:0)",
    }  # fmt: skip
    return vector, unary, binary


def lane_count() -> tuple[int, tuple[str, ...]]:
    """Members per vector and the compiler flags for this CPU: 4 with AVX2 (``-mavx2``, no FMA), else 2
    (SSE2 on x86-64, NEON on arm64: GCC's vector types on the baseline)."""
    from workbench.native import cpu_flags

    return (4, ("-mavx2",)) if "avx2" in cpu_flags() else (2, ())


def lane_source(fn, lanes: int, shared: tuple[int, ...], log_output: int) -> str:
    """C for ``wb_run`` (module doc): ``fn``'s states (inputs and outputs 0..k−1, matched in order) advanced
    period by period for every member, ``shared`` inputs one row per period for all members, the other
    inputs one row per member, and output ``log_output``'s rows ``row0 .. row0+nrows−1`` stored per
    member and period.

    Raises :class:`NotLaned` for an operation outside ``_ops``'s tables or a function that is not one SX algorithm with dense inputs and outputs.
    """
    import casadi as ca

    if not fn.is_a("SXFunction"):
        raise NotLaned(f"{fn.name()} is a {fn.class_name()}, not an SX function")
    vector, unary, binary = _ops()
    n_in, n_out = fn.n_in(), fn.n_out()
    for k in range(n_in):
        if fn.sparsity_in(k).nnz() != fn.numel_in(k):
            raise NotLaned(f"input {k} is sparse")
    for k in range(n_out):
        if fn.sparsity_out(k).nnz() != fn.numel_out(k):
            raise NotLaned(f"output {k} is sparse")
    states = [k for k in range(n_out) if k != log_output]
    member = [k for k in range(n_in) if k not in shared and k not in states]
    if states != list(range(len(states))) or any(fn.numel_in(k) != fn.numel_out(k) for k in states):
        raise NotLaned("the states are not the first inputs and outputs, of equal sizes")
    if tuple(shared) != (len(states),) or member != [len(states) + 1]:
        raise NotLaned("the inputs are expected as the states, one shared row, one per-member row (LaneStep.run's order)")
    (par,) = member
    L = lanes
    names = {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}

    def vec(c: float) -> str:
        h = float(c).hex() if np.isfinite(c) else ("NAN" if np.isnan(c) else ("INFINITY" if c > 0 else "-INFINITY"))
        return "(vd){" + ",".join([h] * L) + "}"

    n_ins = fn.n_instructions()
    ops = [fn.instruction_id(k) for k in range(n_ins)]
    ins = [fn.instruction_input(k) for k in range(n_ins)]
    outs = [fn.instruction_output(k) for k in range(n_ins)]
    later = _sincos_pairs(ca, ops, ins, outs)

    def each(stmt: str) -> str:
        """``stmt`` once per lane, written out (``[l]`` → ``[0]``, ``[1]``, …): no loop for the compiler to unroll."""
        return "".join(stmt.replace("[l]", f"[{lane}]") for lane in range(L))

    body = []
    for k in range(n_ins):
        op, i, o = ops[k], ins[k], outs[k]
        if k in later:  # the second of a sin/cos pair: computed with the first
            body.append(f"a{o[0]}=c{later[k]};")
        elif k in later.values():  # sin(x) and cos(x) by one sincos(x): the same bits (module doc)
            s, c = (f"a{o[0]}[l]", f"c{k}[l]") if op == ca.OP_SIN else (f"c{k}[l]", f"a{o[0]}[l]")
            body.append(each(f"sincos(a{i[0]}[l],&{s},&{c});"))
        elif op == ca.OP_CONST:
            body.append(f"a{o[0]}={vec(fn.instruction_constant(k))};")
        elif op == ca.OP_INPUT:
            j, nz = i
            if j in shared:
                body.append(f"a{o[0]}=bc(i{j}[{nz}]);")
            else:
                body.append(f"a{o[0]}=i{j}[{nz}];")
        elif op == ca.OP_OUTPUT:
            j, nz = o
            if j == log_output:
                body.append(f"if((unsigned)({nz}-row0)<(unsigned)nrows)put(lg+({nz}-row0),stride,a{i[0]},nl);")
            else:
                body.append(f"o{j}[{nz}]=a{i[0]};")
        elif op in vector:
            body.append(f"a{o[0]}=" + vector[op].format(*(f"a{v}" for v in i)) + ";")
        elif op in unary:
            body.append(each(f"a{o[0]}[l]=" + unary[op].format(f"a{i[0]}[l]") + ";"))
        elif op in binary:
            body.append(each(f"a{o[0]}[l]=" + binary[op].format(f"a{i[0]}[l]", f"a{i[1]}[l]") + ";"))
        else:
            raise NotLaned(f"operation {names.get(op, op)} is not written in lanes")
    nw = fn.sz_w()
    arg_in = ", ".join(f"const double *restrict i{j}" if j in shared else f"const vd *restrict i{j}" for j in range(n_in))
    arg_out = ", ".join(f"vd *restrict o{j}" for j in states)
    n = {j: fn.numel_in(j) for j in range(n_in)}
    decl = "\n".join(f"    vd s{j}[{n[j]}], t{j}[{n[j]}];" for j in states) + f"\n    vd p[{n[par]}];"
    loads = "\n".join(f"    load(s{j}, x{j} + (size_t)g * {n[j]}, {n[j]}, nl);" for j in states)
    loads += f"\n    load(p, x{par} + (size_t)g * {n[par]}, {n[par]}, nl);"
    stores = "\n".join(f"    store(x{j} + (size_t)g * {n[j]}, s{j}, {n[j]}, nl);" for j in states)
    copies = " ".join(f"memcpy(s{j}, t{j}, sizeof s{j});" for j in states)
    call_in = ", ".join(f"x{j} + (size_t)k * {n[j]}" if j in shared else (f"s{j}" if j in states else "p") for j in range(n_in))
    run_args = ", ".join(f"const double *x{j}" if (j in shared or j == par) else f"double *x{j}" for j in range(n_in))
    return f"""/* {fn.name()} in {L} SIMD lanes: written by workbench.sim.lanes from casadi's algorithm. */
#define _GNU_SOURCE
#include <math.h>
#include <stddef.h>
#include <string.h>
typedef double vd __attribute__((vector_size({8 * L})));
static inline vd bc(double c) {{ vd v; for (int l = 0; l < {L}; l++) v[l] = c; return v; }}
static inline double wb_sign(double x) {{ return x < 0 ? -1 : x > 0 ? 1 : x; }}  /* casadi_sign */
static inline void put(double *d, size_t stride, vd v, int nl) {{ for (int l = 0; l < nl; l++) d[l * stride] = v[l]; }}
static void load(vd *v, const double *src, int n, int nl) {{
    for (int j = 0; j < n; j++) for (int l = 0; l < {L}; l++) v[j][l] = src[(size_t)(l < nl ? l : 0) * n + j];
}}
static void store(double *dst, const vd *v, int n, int nl) {{
    for (int j = 0; j < n; j++) for (int l = 0; l < nl; l++) dst[(size_t)l * n + j] = v[j][l];
}}
static void step({arg_in}, {arg_out}, double *restrict lg, size_t stride, int nl, int row0, int nrows) {{
    vd {", ".join([f"a{w}" for w in range(nw)] + [f"c{k}" for k in sorted(later.values())])};
    {chr(10).join("    " + s for s in body).lstrip()}
}}
int wb_lanes(void) {{ return {L}; }}
/* every member over nsteps periods: states (members, n) C order, updated in place; the shared inputs
   (nsteps, n); the per-member one (members, n); log (members, nsteps, nrows) of output {log_output}'s rows
   row0 .. row0+nrows-1 */
void wb_run(int nm, int nsteps, {run_args}, double *lg, int row0, int nrows) {{
  const size_t stride = (size_t)nsteps * nrows;
  for (int g = 0; g < nm; g += {L}) {{
    const int nl = nm - g < {L} ? nm - g : {L};
{decl}
{loads}
    for (int k = 0; k < nsteps; k++) {{
      step({call_in}, {", ".join(f"t{j}" for j in states)}, lg + ((size_t)g * nsteps + k) * nrows, stride, nl, row0, nrows);
      {copies}
    }}
{stores}
  }}
}}
"""


def _sincos_pairs(ca, ops, ins, outs) -> dict[int, int]:
    """The sin and cos of one variable, the second before the variable is written again: {second: first}.
    glibc's ``sincos`` is its ``sin`` and ``cos`` code in one call (measured equal bit for bit on 18 million
    arguments from 1e-8 to 1e22), at about the cost of one of them."""
    twin = {ca.OP_SIN: ca.OP_COS, ca.OP_COS: ca.OP_SIN}
    pairs: dict[int, int] = {}
    for k, op in enumerate(ops):
        if op not in twin or k in pairs or outs[k][0] == ins[k][0]:
            continue
        x = ins[k][0]
        for j in range(k + 1, len(ops)):
            if ops[j] == twin[op] and ins[j][0] == x and j not in pairs:
                pairs[j] = k
                break
            if ops[j] != ca.OP_OUTPUT and outs[j] and outs[j][0] == x:
                break
    return pairs


@dataclass(frozen=True)
class LaneStep:
    """A compiled ``wb_run`` (module doc) with its sizes: what :func:`workbench.sim.manipulator.simulate_manipulator`
    runs in place of casadi's step."""

    lib: object  # the ctypes library (kept alive with the function)
    sizes_in: tuple[int, ...]  # the states', the shared row's and the member's row's sizes (run checks the arrays)
    log_rows: int
    lanes: int

    def run(self, states: list[np.ndarray], ref: np.ndarray, par: np.ndarray, log: np.ndarray, row0: int) -> None:
        """Advance every member over the ``len(ref)`` periods: ``states`` (members, n) C-contiguous, updated
        in place; ``log`` (members, periods, rows) C-contiguous, filled with output rows ``row0 ..``."""
        nm, nsteps, nrows = log.shape
        arrays = [*states, ref, par, log]
        for a in arrays:
            if a.dtype != np.float64 or not a.flags.c_contiguous:
                raise ValueError("the lanes' arrays are C-contiguous float64")
        want = [(nm, n) for n in self.sizes_in[:-2]] + [(nsteps, self.sizes_in[-2]), (nm, self.sizes_in[-1])]
        if [a.shape for a in arrays[:-1]] != want:
            raise ValueError(f"the lanes' arrays have shapes {[a.shape for a in arrays[:-1]]}, not {want}")
        if row0 < 0 or row0 + nrows > self.log_rows:
            raise ValueError(f"rows {row0}..{row0 + nrows - 1} of {self.log_rows}")
        ptr = [a.ctypes.data_as(ctypes.c_void_p) for a in arrays]
        self.lib.wb_run(ctypes.c_int(nm), ctypes.c_int(nsteps), *ptr, ctypes.c_int(row0), ctypes.c_int(nrows))


def lane_step(fn, shared: tuple[int, ...] = (3,), log_output: int = 3, lanes: int | None = None) -> LaneStep | None:
    """``fn`` compiled in lanes (module doc), cached on disk like casadi's compiled step; None without a
    compiler (or with ``WORKBENCH_NO_LANES=1``, or when the build fails). Raises :class:`NotLaned`.

    ``lanes``: members per vector (default: this CPU's, :func:`lane_count`); another count is built for
    the baseline instruction set (GCC splits wider vectors), as the tests do to check each width."""
    from workbench.native import loaded_library

    if os.environ.get("WORKBENCH_NO_LANES"):
        return None
    own, flags = lane_count()
    if lanes is None or lanes == own:
        lanes = own
    else:
        flags = ()
    src = lane_source(fn, lanes, shared, log_output).encode()
    cdll = loaded_library(src, ("-O1", "-ffp-contract=off", *flags), "lanes")  # -O2, -O3: no faster (measured)
    if cdll is None:
        return None
    cdll.wb_run.restype = None
    if cdll.wb_lanes() != lanes:
        return None
    return LaneStep(cdll, tuple(fn.numel_in(k) for k in range(fn.n_in())), fn.numel_out(log_output), lanes)
