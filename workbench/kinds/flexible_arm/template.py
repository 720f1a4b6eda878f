"""The flexible arm ``workbench new flexible-arm`` prints: 1–5 masses in SI with the paper's motor and
inner loop, designed and verified as it stands."""

from __future__ import annotations

import numpy as np

from workbench.errors import OptionError

MAX_TEMPLATE_MASSES = 5
__all__ = ["flexible_arm_template", "MAX_TEMPLATE_MASSES"]


_LB_IN = 0.1129848290276167  # N·m per lb·in
_LENGTH = 0.6  # m, hub to tip
_MASS = 0.055  # kg per mass: the paper's 0.12136 lb


def _fmt(x: float) -> str:
    return f"{float(x):.6g}"


def _vec(v) -> str:
    return "[" + ", ".join(_fmt(x) for x in np.ravel(v)) + "]"


#: Per mass count, what `workbench verify` of the template measured (issue 29: no saturation, the
#: motor loop alone not growing over the identification record, the default margins met):
#: (κ = [inner] coupling_gain, move_time s, the identification's amplitude rad, 0: the default).
#: Two masses: with κ = 1 the motor loop alone grows ×2e8 over the 30 s record (the 40 rad/s mode:
#: (4) cancels the coupling one computation delay late) and saturates 3.7 s; κ = 0.6 holds it
#: (|z| 0.99994, ×4.2 / 55.1° at θ_mr, ×2.29 / 33.8° at the current); the move in 0.4 s commands
#: 5.2 A, in 0.6 s 1.1 A; the chirp of 0.04 rad saturates at the resonance, 0.01 rad peaks 0.96 A.
#: Three masses: κ = 1 grows ×24, 0.7 holds it (30.7° at the current); four: κ = 1 grows ×2.5,
#: 0.85 ×1.3 (30.07° at the current; 0.9 leaves the move's stick–slip flagged as growing, 0.7 29.9°).
_MEASURED = {2: (0.6, 0.6, 0.01), 3: (0.7, None, 0.0), 4: (0.85, None, 0.0)}


def flexible_arm_template(masses: int = 2, geometry: bool = False) -> str:
    """A commented flexible-arm design file of ``masses`` lumped masses.

    Parameters
    ----------
    masses
        1 … :data:`MAX_TEMPLATE_MASSES`.
    geometry
        Give the beam by its geometry (``lengths``, ``EI``) instead of the matrices of (1), (3).
    """
    from workbench.plants.geometry import arm_matrices_from_geometry

    if not 1 <= masses <= MAX_TEMPLATE_MASSES:
        raise OptionError(f"{masses} masses", key="--masses", expected=f"1 to {MAX_TEMPLATE_MASSES} (the templates verified)")
    n = masses
    lengths = np.full(n, _LENGTH / n)
    m = np.full(n, _MASS)
    st1, _, _ = arm_matrices_from_geometry(lengths, 1.0)
    modes1 = np.sqrt(np.abs(np.linalg.eigvals(st1 / m[:, None])))
    top = 40.0 if n > 1 else 6.0
    EI = float((top / np.max(modes1)) ** 2)
    stiffness, inp, coupling = arm_matrices_from_geometry(lengths, EI)
    w1 = float(np.sqrt(np.min(np.abs(np.linalg.eigvals(stiffness / m[:, None])))))
    move_time = round(max(0.4, 0.4 * (6.0 / w1) ** 2), 2)  # slow modes: the analytic feedforward within the amplifier's limit
    kappa, measured_time, amplitude = _MEASURED.get(n, (1.0, None, 0.0))
    move_time = measured_time or move_time
    duration = round(max(3.0, 3.0 * 6.0 / w1) + move_time, 1)
    modes = np.sort(np.sqrt(np.abs(np.linalg.eigvals(stiffness / m[:, None]))))
    R1 = [1.0] * (n - 1) + [2.0] + [0.0] * n
    R2 = 1.0
    if geometry:
        arm = f"""masses = {_vec(m)}          # kg, hub to tip; the last is the tip payload the controller is tuned for
lengths = {_vec(lengths)}         # m: hub→m1, m1→m2, …, equally spaced
EI = {_fmt(EI)}                   # N·m²: chosen so that the highest mode is at {top:g} rad/s"""
    else:
        rows = ",\n             ".join(_vec(r) for r in stiffness)
        arm = f"""masses = {_vec(m)}          # kg, hub to tip; the last is the tip payload the controller is tuned for
# (1): M·Θ̈ = EI·A·Θ + EI·B·θ_m (the rows of [EI·A | EI·B] sum to zero: a rigid rotation strains
# nothing); (3): the coupling torque on the motor C_t = h_1·Θ_1 + … + h_n·Θ_n + h_(n+1)·θ_m.
# These are a massless cantilever's with lengths {_vec(lengths)} m and EI = {_fmt(EI)} N·m²
# (`workbench new flexible-arm --geometry` gives them by geometry); replace them by your arm's.
stiffness = [{rows}]   # EI·A, kg/s² (per rad)
input = {_vec(inp)}     # EI·B, kg/s²
coupling = {_vec(coupling)}   # h_1 … h_(n+1), N·m/rad"""
    margin_note = ""
    if n == 5:  # measured: the paper's motor loop leaves 29.8° at the current whatever the tip loop (R2 0.5 … 4)
        margin_note = (
            "phase_margin = 29.5               # degrees, not 30: with the paper's motor loop the current break of five masses\n"
            'reason = "the motor loop of Sec. 6.1.1 keeps 29.8° at the current on this arm whatever the tip loop (R2 from 0.5 to 4); '
            'a faster motor loop would raise it"\n'
        )
    kappa_line = (
        f"coupling_gain = {_fmt(kappa)}             # κ, the share of the coupling (4) cancels: with all of it the motor loop alone "
        "(the identification, tip loop open) grows at this beam's 40 rad/s mode\n"
        if kappa != 1.0
        else ""
    )
    amplitude_line = (
        f"amplitude = {_fmt(amplitude)}               # rad of θ_mr: the default (0.3·i_max/A(1)) saturates at this beam's resonance\n"
        if amplitude
        else ""
    )
    return f"""# A flexible arm of {n} lumped mass{"es" if n > 1 else ""} (Feliu, Rattan & Brown 1989), written by `workbench new`.
# It designs and verifies as it stands: `workbench verify this.toml`. Then make it yours.
# Units: SI (kg, m, s, rad, N·m, A). Natural frequencies of this beam: {", ".join(f"{w:.3g}" for w in modes)} rad/s.

[design]
name = "my-arm"                 # lower-case, digits, '-': names the output folder
title = "My {n}-mass flexible arm"
kind = "flexible-arm"
units = "SI: kg, m, s, rad, N·m, A"

[arm]
{arm}

[outer]                          # the tip loop: LQR (13) on x = (Θ_1 … Θ_n, Θ̇_1 … Θ̇_n), input θ_mr
period = 0.006                  # s, a whole multiple of [inner] period (Sec. 6.2.2)
R1 = {_vec(R1)}   # state weights, positions Θ first, then velocities Θ̇: the tip weighted twice
R2 = {_fmt(R2)}                        # the weight on θ_mr
method = "sampled"              # Λ for the loop that runs (ZOH, the inner loop, both delays); "continuous": the paper's (13)

[motor]                          # the D.C. motor (2): the paper's (Sec. 6.1), converted from lb·in
inertia = {_fmt(0.005529 * _LB_IN)}            # J, kg·m²
viscous = {_fmt(0.01216 * _LB_IN)}             # V, N·m·s/rad
torque_constant = {_fmt(2.184 * _LB_IN)}       # K, N·m/A
coulomb = {_fmt(0.2883 * _LB_IN)}              # CF, N·m (compensated by (4))
current_limit = 2.0             # A, the amplifier's limit

[inner]                          # the motor-position loop of Fig. 3 (Sec. 6.1.1)
period = 0.003                  # s
delay = 1                       # computation delay, samples
A = [17.442, -2.442]            # A(z) = a0 + a1·z⁻¹, A/rad: the paper's
B = [6.667, -5.667]             # B(z) = b0 + b1·z⁻¹, B(1) = 1 (θ_m follows θ_mr)
step = 0.1                      # rad, the step the inner loop's figures use
compensation = "error"          # (4)'s friction term near rest from θ_mr − θ_m, not sgn ω̂_m: no stick–slip hunting
                                 # (docs/explanation/decisions.md, "The friction limit cycle"; "sign" is the paper's)
{kappa_line}
[[scenario]]                     # `verify` closes the loops in simulation (friction, limit, sampling, delays)
name = "move"
payload = {_fmt(m[-1])}                 # kg: the true tip mass (try another: a heavier payload)
controller = "nominal"          # or "adaptive": estimate the payload and retune (Sec. 5)
distance = 0.2                  # rad
move_time = {move_time}                # s: long enough for the slowest mode ({w1:.3g} rad/s)
duration = {duration}                 # s
# moves = [[0.0, 0.2, {move_time}], [{round(duration / 2, 1)}, 0.0, {move_time}]]   # instead of distance and move_time: moves
#                                 # commanded at run time, [t_start s, goal rad, move_time s] (`<prefix>_move` in the C)

[[scenario]]                     # the arm driven for `workbench identify` (docs/how-to/identification.md, "Identification")
name = "identification"
experiment = "identification"   # the inner loop closed, a chirp on θ_mr (band, amplitude from the design), the outer loop open
noise = 0.0001                  # rad on the measured Θ
{amplitude_line}
[default_checks]                 # every design gets them (docs/reference/design-files.md, "Verdicts"): margins ×2 and 30° at θ_mr and at the
                                 # current, the current saturated at most 5 % of a run, θ_m still within 1 mrad at the end
{margin_note}# [default_checks.off]           # a check turned off says why, e.g. limit_cycle = "…"

[[check]]
name = "the whole sampled loop is stable"
quantity = "loop.spectral_radius"
max = 0.9999                    # |z|max of the period map (docs/explanation/decisions.md, "The whole sampled loop")

[[check]]
name = "the move is stable"
quantity = "scenarios.move.stable"
expect = true

[[check]]
name = "the tip within 3 % of the goal over the last 0.5 s"
quantity = "scenarios.move.residual_tip_error"
max = 0.006                     # rad: the motor's stick–slip near rest keeps the tip moving a few mrad
"""
