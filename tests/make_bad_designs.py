"""Regenerate tests/bad_designs/ (run: python3 tests/make_bad_designs.py).

Each case is a small valid design with one defect; its first line states the
message the workbench must print (a substring of the one stderr line).
"""

from __future__ import annotations

from pathlib import Path

BASE = """[design]
name = "bad"
title = "a design with one defect"
kind = "flexible-arm"

[arm]
masses = [0.12136, 0.12136]
stiffness = [[-176.6032, 110.377], [27.59425, -22.0754]]
input = [66.2262, -5.51885]
coupling = [-6.159, 2.053, 4.106]

[motor]
inertia = 0.005529
viscous = 0.01216
torque_constant = 2.184
coulomb = 0.2883
current_limit = 2.0

[inner]
period = 0.003
delay = 1
A = [17.442, -2.442]
B = [6.667, -5.667]
step = 0.1

[outer]
period = 0.006
R1 = [1.0, 2.0, 0.0, 0.0]
R2 = 1.0

[[scenario]]
name = "s"
payload = 0.12
controller = "adaptive"
experiment = "four-phase"
distance = 0.2
move_time = 0.4
duration = 2.6

[[check]]
name = "c"
quantity = "scenarios.s.stable"
expect = true
"""

# name: (expected substring, old, new)  -- old → new applied to BASE once ("" old: prepend new)
CASES = {
    "qp-on-a-move": (
        "scenario.s.feedforward: the QP feedforward drives the open-loop phases of the four-phase experiment",
        ("[[scenario]]", 'experiment = "four-phase"'),
        ("[feedforward]\nmotor_max = 1.0\n\n[[scenario]]", 'experiment = "move"\nfeedforward = "qp"'),
    ),
    "not-toml": ("not valid TOML", 'title = "a design with one defect"', 'title = "unterminated'),
    "not-toml-table": ("line 7, column 5", "[arm]", "[arm"),  # line 1 is the expect comment
    "empty-file": ("design: is missing", BASE, ""),
    "missing-design": (
        "design: is missing",
        '[design]\nname = "bad"\ntitle = "a design with one defect"\nkind = "flexible-arm"\n',
        "",
    ),
    "missing-name": ("design.name: is missing", 'name = "bad"\n', ""),
    "bad-name": ("design.name: 'Bad Name' is not a valid name", 'name = "bad"', 'name = "Bad Name"'),
    "unknown-kind": ("did you mean 'flexible-arm'?", 'kind = "flexible-arm"', 'kind = "flexible-arms"'),
    "typo-table": ("armm: unknown key: did you mean 'arm'?", "[arm]", "[armm]"),
    "typo-key": ("arm.masses: is missing: found 'mases': a typo for 'masses'?", "masses = [", "mases = ["),
    "unknown-key": ("arm.colour: unknown key", "[arm]\n", '[arm]\ncolour = "blue"\n'),
    "masses-string": ("arm.masses: is a string (expected a list of numbers)", "masses = [0.12136, 0.12136]", 'masses = "0.12"'),
    "masses-negative": ("arm.masses[1]: -0.12136 is not positive", "masses = [0.12136, 0.12136]", "masses = [0.12136, -0.12136]"),
    "masses-zero": ("arm.masses[0]: 0 is not positive", "masses = [0.12136, 0.12136]", "masses = [0.0, 0.12136]"),
    "masses-nan": ("arm.masses[0]: is nan (expected a finite number)", "masses = [0.12136, 0.12136]", "masses = [nan, 0.12136]"),
    "masses-inf": ("arm.masses[1]: is inf (expected a finite number)", "masses = [0.12136, 0.12136]", "masses = [0.12136, inf]"),
    "masses-huge": ("absurdly large", "masses = [0.12136, 0.12136]", "masses = [0.12136, 1e300]"),
    "masses-bool": ("arm.masses[0]: is a boolean (expected a number)", "masses = [0.12136, 0.12136]", "masses = [true, 0.12136]"),
    "stiffness-shape": (
        "arm.stiffness: is 2x3 (expected 2x2)",
        "[[-176.6032, 110.377], [27.59425, -22.0754]]",
        "[[-176.6, 110.4, 1.0], [27.6, -22.1, 1.0]]",
    ),
    "stiffness-ragged": (
        "arm.stiffness[1]: has 1 entries while row 0 has 2",
        "[[-176.6032, 110.377], [27.59425, -22.0754]]",
        "[[-176.6032, 110.377], [27.59425]]",
    ),
    "stiffness-flat": (
        "arm.stiffness: is a list (expected a matrix",
        "[[-176.6032, 110.377], [27.59425, -22.0754]]",
        "[-176.6032, 110.377, 27.59425, -22.0754]",
    ),
    "stiffness-no-restoring-force": (
        "arm.stiffness: has no restoring force",
        "[[-176.6032, 110.377], [27.59425, -22.0754]]",
        "[[176.6032, 110.377], [27.59425, -22.0754]]",
    ),
    "stiffness-zero": (
        "arm.stiffness: has no restoring force",
        "[[-176.6032, 110.377], [27.59425, -22.0754]]",
        "[[0.0, 0.0], [0.0, 0.0]]",
    ),
    "input-length": ("arm.input: has 3 entries (expected 2)", "input = [66.2262, -5.51885]", "input = [66.2262, -5.51885, 1.0]"),
    "input-zero": ("arm.input: is all zeros", "input = [66.2262, -5.51885]", "input = [0.0, 0.0]"),
    "coupling-length": (
        "arm.coupling: has 2 entries (expected 3)",
        "coupling = [-6.159, 2.053, 4.106]",
        "coupling = [-6.159, 2.053]",
    ),
    "unstabilisable": (
        "arm.input: the pair (A, B) of (14) is not stabilisable",
        "stiffness = [[-176.6032, 110.377], [27.59425, -22.0754]]\ninput = [66.2262, -5.51885]",
        "stiffness = [[-100.0, 0.0], [0.0, -400.0]]\ninput = [100.0, 0.0]",
    ),
    "geometry-and-matrices": (
        "arm.stiffness: is given together with arm.lengths",
        "[arm]\n",
        "[arm]\nlengths = [0.2, 0.2]\nEI = 1.0\n",
    ),
    "geometry-negative-length": (
        "arm.lengths[0]: -0.2 is not positive",
        "stiffness = [[-176.6032, 110.377], [27.59425, -22.0754]]\ninput = [66.2262, -5.51885]\ncoupling = [-6.159, 2.053, 4.106]",
        "lengths = [-0.2, 0.2]\nEI = 1.0",
    ),
    "geometry-zero-EI": (
        "arm.EI: 0 is not positive",
        "stiffness = [[-176.6032, 110.377], [27.59425, -22.0754]]\ninput = [66.2262, -5.51885]\ncoupling = [-6.159, 2.053, 4.106]",
        "lengths = [0.2, 0.2]\nEI = 0.0",
    ),
    "outer-period-zero": ("outer.period: 0 is not positive", "period = 0.006", "period = 0.0"),
    "outer-period-negative": ("outer.period: -0.006 is not positive", "period = 0.006", "period = -0.006"),
    "outer-period-missing": ("outer.period: is missing", "period = 0.006\n", ""),
    "outer-period-not-multiple": (
        "outer.period: 0.005 s is not a whole multiple of inner.period",
        "period = 0.006",
        "period = 0.005",
    ),
    "R1-length": ("outer.R1: has 3 entries (expected 4)", "R1 = [1.0, 2.0, 0.0, 0.0]", "R1 = [1.0, 2.0, 0.0]"),
    "R1-negative": ("outer.R1[1]: -2 is negative", "R1 = [1.0, 2.0, 0.0, 0.0]", "R1 = [1.0, -2.0, 0.0, 0.0]"),
    "R1-not-symmetric": (
        "outer.R1: is not symmetric",
        "R1 = [1.0, 2.0, 0.0, 0.0]",
        "R1 = [[1, 1, 0, 0], [0, 2, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]",
    ),
    "R1-blind": ("outer.R1: R1 does not see the mode", "R1 = [1.0, 2.0, 0.0, 0.0]", "R1 = [0.0, 0.0, 0.0, 0.0]"),
    "R2-zero": ("outer.R2: 0 is not positive", "R2 = 1.0", "R2 = 0.0"),
    "motor-negative-inertia": ("motor.inertia: -0.005529 is not positive", "inertia = 0.005529", "inertia = -0.005529"),
    "motor-zero-current-limit": ("motor.current_limit: 0 is not positive", "current_limit = 2.0", "current_limit = 0.0"),
    "inner-without-motor": (
        "motor: is missing",
        "[motor]\ninertia = 0.005529\nviscous = 0.01216\ntorque_constant = 2.184\ncoulomb = 0.2883\ncurrent_limit = 2.0\n",
        "",
    ),
    "inner-delay-fraction": (
        "inner.delay: 1.5 is not a whole number (expected a whole number of samples",
        "delay = 1",
        "delay = 1.5",
    ),
    "inner-delay-negative": ("inner.delay: -1 is below 0", "delay = 1", "delay = -1"),
    "inner-delay-string": ("inner.delay: '1' is not a whole number", "delay = 1", 'delay = "1"'),
    "inner-A-length": ("inner.A: has 3 entries (expected 2)", "A = [17.442, -2.442]", "A = [17.442, -2.442, 0.0]"),
    "inner-settle-band": ("inner.settle_band: 1.5 is not a fraction", "step = 0.1", "step = 0.1\nsettle_band = 1.5"),
    "scenario-payload-zero": ("scenario.s.payload: 0 is not positive", "payload = 0.12", "payload = 0.0"),
    "scenario-payload-typo": ("scenario.s.payload: is missing: found 'paylaod'", "payload = 0.12", "paylaod = 0.12"),
    "scenario-controller": ("did you mean 'adaptive'?", 'controller = "adaptive"', 'controller = "adaptve"'),
    "scenario-duplicate": (
        "scenario[1].name: 's' is used twice",
        "[[check]]",
        '[[scenario]]\nname = "s"\npayload = 0.1\ncontroller = "nominal"\ndistance = 0.2\nmove_time = 0.4\nduration = 1.0\n\n[[check]]',
    ),
    "check-unknown-scenario": (
        "names an unknown scenario 'x'",
        'quantity = "scenarios.s.stable"',
        'quantity = "scenarios.x.stable"',
    ),
    "check-unknown-figure": (
        "did you mean 'max_tip_error'?",
        'quantity = "scenarios.s.stable"\nexpect = true',
        'quantity = "scenarios.s.max_tip_eror"\nmax = 1.0',
    ),
    "check-no-criterion": ("has no criterion", "expect = true\n", ""),
    "check-unknown-quantity": (
        "check.c.quantity: names an unknown quantity 'outer.poles'",
        'quantity = "scenarios.s.stable"',
        'quantity = "outer.poles"',
    ),
    "adaptation-empty-range": (
        "adaptation.payload_range: [0.3, 0.1] is empty",
        "[outer]",
        "[adaptation]\npayload_range = [0.3, 0.1]\n\n[outer]",
    ),
    "sensors-fit-even": ("sensors.fit: 8 is even", "[outer]", "[sensors]\nfit = 8\n\n[outer]"),
    "infeasible-current-limit": (
        "motor.current_limit: 0.1 A cannot overcome the Coulomb friction (0.132 A)",
        ("current_limit = 2.0", "step = 0.1"),
        ("current_limit = 0.1", "step = 0.1\noptimise = true"),
    ),
    "four-phase-with-pd": (
        "scenario.s.experiment: the four-phase experiment is for the general scheme",
        "R2 = 1.0",
        "R2 = 1.0\n\n[outer.pd]\nkp = 164.0\nkd = 37.5\nfilter_pole = 100.0",
    ),
    "pd-on-nmp-arm": (
        "outer.pd: the minimum-phase scheme (7) needs a minimum-phase arm",
        ("R2 = 1.0", 'experiment = "four-phase"\n'),
        ("R2 = 1.0\n\n[outer.pd]\nkp = 164.0\nkd = 37.5\nfilter_pole = 100.0", ""),
    ),
    # issue 19: every count, length and duration has a bound; checks are validated by type
    "huge-fit": ("sensors.fit: 1000000001 is above 1001", "[outer]", "[sensors]\nfit = 1000000001\n\n[outer]"),
    "long-duration": ("scenario.s.duration: 1e+07 s is", "duration = 2.6", "duration = 1e7"),
    "many-masses": (
        "arm.masses: has 11 masses (expected at most 10",
        "masses = [0.12136, 0.12136]",
        "masses = [" + ", ".join(["0.1"] * 11) + "]",
    ),
    "tiny-mass": ("arm.masses[0]: 1e-300 is absurdly small", "masses = [0.12136, 0.12136]", "masses = [1e-300, 0.12136]"),
    "long-name": ("design.name: is 300 characters long", 'name = "bad"', 'name = "' + "a" * 300 + '"'),
    "deep-nesting": (
        "is nested too deeply",
        "[arm]",
        "x = [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]"
        + "\n[arm]",
    ),
    "tiny-R2": ("outer.R2: 1e-300 is absurdly small", "R2 = 1.0", "R2 = 1e-300"),
    "huge-outer-delay": ("outer.delay: 1000 is above 100", "R2 = 1.0", "R2 = 1.0\ndelay = 1000"),
    "zero-B": ("inner.B: B(1) = 0 + 0 is 0", "B = [6.667, -5.667]", "B = [0.0, 0.0]"),
    "move-after-run": ("move_time: 3 s is not shorter than duration = 2.6 s", "move_time = 0.4", "move_time = 3.0"),
    "expect-string": ("check.c.expect: is str (expected true, false or a number)", "expect = true", 'expect = "yes"'),
    "expect-list": ("check.c.expect: is list", "expect = true", "expect = [1]"),
    "min-above-max": (
        "check.c.min: 1 is above max = 0",
        ('quantity = "scenarios.s.stable"', "expect = true"),
        ('quantity = "scenarios.s.max_tip_error"', "min = 1.0\nmax = 0.0"),
    ),
    "region-on-flag": ("'scenarios.s.stable' is a flag, not a list of poles", "expect = true", "min_decay = 1.0"),
    "values-on-flag": (
        "'scenarios.s.stable' is a flag, not a list of poles",
        "expect = true",
        "values = [[1.0, 0.0]]\ntolerance = 0.1",
    ),
    "bound-on-flag": ("check.c.max: is a bound on a flag ('scenarios.s.stable')", "expect = true", "max = 1.0"),
    "true-for-number": (
        "check.c.expect: is true for a number",
        'quantity = "scenarios.s.stable"',
        'quantity = "scenarios.s.max_tip_error"',
    ),
    "negative-index": (
        "names an unknown quantity 'outer.gain.-1'",
        ('quantity = "scenarios.s.stable"', "expect = true"),
        ('quantity = "outer.gain.-1"', "max = 1.0"),
    ),
    "region-on-number": (
        "'outer.gain.0' is a number, not a list of poles",
        ('quantity = "scenarios.s.stable"', "expect = true"),
        ('quantity = "outer.gain.0"', "min_decay = 1.0"),
    ),
    "bound-on-poles": (
        "'outer.closed_loop_poles' is a list of poles",
        ('quantity = "scenarios.s.stable"', "expect = true"),
        ('quantity = "outer.closed_loop_poles"', "max = 1.0"),
    ),
    "table-quantity": (
        "'outer' is a table, not a value a check can judge",
        ('quantity = "scenarios.s.stable"', "expect = true"),
        ('quantity = "outer"', "max = 1.0"),
    ),
    "duplicate-check": (
        "check[1].name: 'c' is used twice",
        'quantity = "scenarios.s.stable"\nexpect = true',
        'quantity = "scenarios.s.stable"\nexpect = true\n\n[[check]]\nname = "c"\nquantity = "scenarios.s.stable"\nexpect = false',
    ),
}

# name: (expected substring, old, new) applied to M_BASE (Hwang 1985); its cases carry the prefix "manipulator-".
M_BASE = """[design]
name = "bad"
title = "a manipulator design with one defect"
kind = "manipulator"

[arm]
a = [0.0, 0.30, 0.0]
s = [0.40, 0.0, 0.0]
alpha_deg = [90.0, 0.0, 90.0]
offset_deg = [180.0, 180.0, 90.0]
masses = [16.7, 4.86, 3.12]
com = [[0.0, -0.20, 0.0], [-0.5187, 0.0, 0.0], [0.0, 0.0, 0.108]]
gyration = [[0.21, 0.10, 0.21], [0.061, 0.536, 0.536], [0.178, 0.178, 0.036]]
hand = [0.0, 0.0, 0.30]

[trajectory]
radius = 0.10
center = [0.30, 0.30, 0.40]
alpha_deg = 30.0
beta_deg = 60.0
duration = 2.0
ramp = 0.5
hold = 0.1

[reference_model]
A1 = [400.0, 400.0, 400.0]
A2 = [40.0, 40.0, 40.0]
Gamma1 = [400.0, 400.0, 400.0]
Gamma2 = [1.0, 1.0, 1.0]

[adaptation]
G_p = 2.0
G_i = 100.0
gamma_p = 50.0
gamma_v = 10.0
gamma_k = 10.0
length_unit = "cm"

[controller]
period = 0.002

[[scenario]]
name = "s"
law = "simplified"

[[check]]
name = "c"
quantity = "scenarios.s.max_error_mm"
max = 100.0
"""

M_CASES = {
    "outside-workspace": (
        "trajectory: starts outside the reachable workspace: r(s = 0) = (",
        "center = [0.30, 0.30, 0.40]",
        "center = [0.90, 0.90, 0.40]",
    ),
    "leaves-workspace": (
        "trajectory: leaves the reachable workspace at s = ",
        ("radius = 0.10", "center = [0.30, 0.30, 0.40]"),
        ("radius = 0.20", "center = [0.35, 0.35, 0.40]"),
    ),
    "singular-pose": (
        "trajectory: passes a singular arm pose at s = ",
        ("center = [0.30, 0.30, 0.40]", "alpha_deg = 30.0\nbeta_deg = 60.0"),
        ("center = [0.0, 0.10, 0.70]", "alpha_deg = 0.0\nbeta_deg = 0.0\nstart_deg = 270.0"),
    ),
    "zero-mass": ("arm.masses[1]: 0 is not positive", "masses = [16.7, 4.86, 3.12]", "masses = [16.7, 0.0, 3.12]"),
    "negative-mass": ("arm.masses[2]: -3.12 is not positive", "masses = [16.7, 4.86, 3.12]", "masses = [16.7, 4.86, -3.12]"),
    "zero-gyration": ("arm.gyration: [2][2] = 0 is not positive", "0.178, 0.036]]", "0.178, 0.0]]"),
    "hand-at-elbow": ("arm.hand: is the origin of frame 3", "hand = [0.0, 0.0, 0.30]", "hand = [0.0, 0.0, 0.0]"),
    "negative-gain": ("adaptation.gamma_p: -50 is not positive", "gamma_p = 50.0", "gamma_p = -50.0"),
    "zero-integral-gain": ("adaptation.G_i: 0 is not positive", "G_i = 100.0", "G_i = 0.0"),
    "zero-model-gain": ("reference_model.A1[1]: 0 is not positive", "A1 = [400.0, 400.0, 400.0]", "A1 = [400.0, 0.0, 400.0]"),
    "bad-unit": ("adaptation.length_unit: 'inch' is not a valid choice", 'length_unit = "cm"', 'length_unit = "inch"'),
    "bad-law": ("scenario.s.law: 'adaptive' is not a valid choice", 'law = "simplified"', 'law = "adaptive"'),
    "unknown-baseline": (
        "scenario.s.baseline: names 'nope', which is not another scenario",
        'law = "simplified"',
        'law = "simplified"\nbaseline = "nope"',
    ),
    "long-ramp": ("trajectory.ramp: 1.5 s is more than half of duration = 2 s", "ramp = 0.5", "ramp = 1.5"),
    "flexible-figure": (
        "check.c.quantity: 'max_tip_error' is not a scenario figure",
        'quantity = "scenarios.s.max_error_mm"',
        'quantity = "scenarios.s.max_tip_error"',
    ),
    "tiny-period": ("controller.period: 1e-07 s gives", "period = 0.002", "period = 1e-7"),
    "typo-table": ("trajectry: unknown key", "[trajectory]", "[trajectry]"),
    "load-after-run": (
        "scenario.s.load_time: 99 s is after the run ends",
        'law = "simplified"',
        'law = "simplified"\nload_time = 99.0',
    ),
    "huge-substeps": ("controller.substeps: 1000000 is above 100", "period = 0.002", "period = 0.002\nsubsteps = 1000000"),
    "many-revolutions": ("trajectory.revolutions: 1e+06 is above 1000", "ramp = 0.5", "ramp = 0.5\nrevolutions = 1e6"),
    "study-unit": (
        "study.length_units: 'km' is not a length unit",
        "[controller]",
        '[study]\ndurations = [2.0]\nlength_units = ["km"]\n\n[controller]',
    ),
}


#: The circle of M_BASE, which the path cases replace (issue 26: each bad path of its item 3).
CIRCLE = "radius = 0.10\ncenter = [0.30, 0.30, 0.40]\nalpha_deg = 30.0\nbeta_deg = 60.0"
SEAM = 'kind = "spline"\npoints_file = "%s"'
P_CASES = {
    "path-leaves-reach": (
        "trajectory: leaves the reachable workspace at s = ",
        'kind = "polyline"\npoints = [[0.30, 0.30, 0.40], [0.90, 0.90, 0.40]]',
    ),
    "path-through-singular-pose": (
        "trajectory: passes a singular arm pose at s = ",
        'kind = "line"\nstart = [0.10, 0.10, 0.60]\nend = [-0.10, -0.10, 0.60]',
    ),
    "path-repeated-waypoint": (
        "trajectory.points[1]: repeats points[0] = (0.3, 0.3, 0.4) m",
        'kind = "polyline"\npoints = [[0.30, 0.30, 0.40], [0.30, 0.30, 0.40], [0.35, 0.30, 0.40]]',
    ),
    "path-one-point": ("trajectory.points: has 1 point (expected at least 2", 'kind = "polyline"\npoints = [[0.30, 0.30, 0.40]]'),
    "spline-three-points": (
        "trajectory.points: has 3 points (expected at least 4",
        'kind = "spline"\npoints = [[0.30, 0.30, 0.40], [0.32, 0.30, 0.40], [0.32, 0.33, 0.40]]',
    ),
    "blend-too-large": (
        "trajectory.blend: 0.05 m needs 0.05 m of each leg at points[1] (a 90.0° corner), more than half the shorter",
        'kind = "polyline"\npoints = [[0.25, 0.30, 0.40], [0.33, 0.30, 0.40], [0.33, 0.40, 0.40]]\nblend = 0.05',
    ),
    "corner-without-blend": (
        "trajectory.blend: is 0: the tangent jumps by 90.0° at points[1]",
        'kind = "polyline"\npoints = [[0.25, 0.30, 0.40], [0.33, 0.30, 0.40], [0.33, 0.40, 0.40]]',
    ),
    "path-too-fast": (
        "trajectory.max_acceleration: asks the hand for ",
        CIRCLE + "\nmax_acceleration = 0.5",
    ),
    "points-file-missing": ("trajectory.points_file: 'nowhere.csv' does not exist", SEAM % "nowhere.csv"),
    "points-file-not-numeric": ("trajectory.points_file: 'seam-text.csv' line 3 is not numeric", SEAM % "seam-text.csv"),
    "points-file-unknown-unit": ("trajectory.points_file: 'seam-feet.csv' gives the unit 'ft' for x", SEAM % "seam-feet.csv"),
    "points-file-truncated": ("trajectory.points_file: 'seam-cut.csv' line 5 has 2 fields", SEAM % "seam-cut.csv"),
    "points-file-repeats": (
        "trajectory.points_file: 'seam-repeat.csv' repeats the waypoint of line 3 on line 4",
        SEAM % "seam-repeat.csv",
    ),
    "points-and-file": ("trajectory.points_file: is given beside points", SEAM % "seam-cut.csv" + "\npoints = [[0.3, 0.3, 0.4]]"),
    "duration-and-speed": ("trajectory.speed: is given beside duration", CIRCLE + "\nspeed = 0.1"),
    "revolutions-on-open-path": (
        "trajectory.revolutions: is for closed paths; this line is open",
        'kind = "line"\nstart = [0.25, 0.30, 0.40]\nend = [0.35, 0.30, 0.40]\nrevolutions = 2',
    ),
    "unknown-path-kind": ("trajectory.kind: 'arc' is not a valid choice", 'kind = "arc"\n' + CIRCLE),
    "helix-without-pitch": (
        "trajectory.pitch: is 0: that is a circle",
        'kind = "helix"\nradius = 0.05\ncenter = [0.30, 0.30, 0.40]\npitch = 0.0\nturns = 1',
    ),
}
#: The waypoint files the points_file cases read (beside the design files).
CSV_FILES = {
    "seam-text.csv": "x [mm],y [mm],z [mm]\n300,300,400\n310,three hundred,400\n320,310,400\n330,320,400\n",
    "seam-feet.csv": "x [ft],y [ft],z [ft]\n1,1,1.3\n1.1,1,1.3\n1.2,1.1,1.3\n1.3,1.2,1.3\n",
    "seam-cut.csv": "x [mm],y [mm],z [mm]\n300,300,400\n310,300,400\n320,310,400\n330,32",
    "seam-repeat.csv": "x [mm],y [mm],z [mm]\n300,300,400\n310,300,400\n310,300,400\n330,320,400\n",
}


def _apply(base: str, name: str, old, new) -> str:
    if old == base:
        return new
    text = base
    for o, n in zip(*((old, new) if isinstance(old, tuple) else ((old,), (new,))), strict=True):
        assert o in text, name
        text = text.replace(o, n, 1)
    return text


def main() -> None:
    here = Path(__file__).resolve().parent / "bad_designs"
    here.mkdir(exist_ok=True)
    for old in [*here.glob("*.toml"), *here.glob("*.csv")]:
        old.unlink()
    for name, (expect, old, new) in CASES.items():
        (here / f"{name}.toml").write_text(f"# expect: {expect}\n{_apply(BASE, name, old, new)}")
    for name, (expect, old, new) in M_CASES.items():
        (here / f"manipulator-{name}.toml").write_text(f"# expect: {expect}\n{_apply(M_BASE, name, old, new)}")
    for name, (expect, trajectory) in P_CASES.items():
        (here / f"path-{name}.toml").write_text(f"# expect: {expect}\n{_apply(M_BASE, name, CIRCLE, trajectory)}")
    for name, text in CSV_FILES.items():
        (here / name).write_text(text)


if __name__ == "__main__":
    main()
