"""The thesis's printed numbers, each table and equation once (Z. Ren, the thesis text).

Data only: plain tuples and dicts of floats (and the printed coefficient strings where
the number of printed digits matters), no vvtlab or third-party imports, so any layer
may read it (plants calibrate to it, design reproduces it, the reproduction items compare
with it).  Transfer functions are ``(numerator, denominator)``, highest power of ``s``
first, exactly as printed.  Where the thesis has a slip, the value is kept as printed
and the slip is listed in :data:`SLIPS`; the reader of a table decides what to compare.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = [
    "BASELINES",
    "DESIGN_PLANTS",
    "EQ_2_14",
    "EQ_2_17",
    "EQ_3_26",
    "EQ_3_27",
    "EQ_3_35",
    "EQ_4_39",
    "PRINTED_CONTROLLERS",
    "SEC_4_7",
    "SLIPS",
    "TABLE_2_2_2_3",
    "TABLE_2_4",
    "TABLE_2_5_2_6",
    "TABLE_2_5_2_6_CLOSED_LOOP",
    "TABLE_3_3",
    "TABLE_3_4",
    "TABLE_3_5",
    "TABLE_3_6_7_OS",
    "TABLE_3_6_7_TR",
    "TABLE_3_6_7_TS",
    "TABLE_3_9",
    "TABLE_3_10_11",
    "TABLE_4_2",
    "TABLE_4_3",
    "TABLE_4_4",
    "TABLE_4_5",
]

TF = tuple[tuple[float, ...], tuple[float, ...]]

# ------------------------------------------------------------------------- chapter 2

#: Table 2-4 settings (PRBS order, number of Markov parameters q, ID model order),
#: keyed by (plant, controller or "open-loop").
TABLE_2_4: dict[tuple[str, str], tuple[int, int, int]] = {
    ("G1", "open-loop"): (8, 10, 1), ("G1", "P"): (8, 10, 1), ("G1", "PI"): (9, 60, 2),
    ("G1", "dynamic"): (10, 60, 2),
    ("G2", "open-loop"): (11, 60, 2), ("G2", "P"): (11, 60, 2), ("G2", "PI"): (13, 60, 3),
    ("G2", "dynamic"): (11, 60, 3),
}
#: Tables 2-2 and 2-3: the closed-loop controllers of chapter 2, keyed by (plant, name).
TABLE_2_2_2_3: dict[tuple[str, str], TF] = {
    ("G1", "P"): ((0.2,), (1.0,)), ("G1", "dynamic"): ((1.0, 0.5), (1.0, 1.0)),
    ("G1", "PI"): ((0.2, 5.0), (1.0, 0.0)),
    ("G2", "P"): ((0.2,), (1.0,)), ("G2", "dynamic"): ((1.0, 0.5), (1.0, 1.0)),
    ("G2", "PI"): ((0.5, 0.2), (1.0, 0.0)),
}
#: The calculated plants as printed in Tables 2-5 and 2-6 (approach b), keyed by (plant,
#: controller, setup).  Where a leading coefficient is printed without its power of ten
#: (Table 2-5 general / dynamic "-1.03 s^2", Table 2-6 "1.5^-6") it is read as 1e-5 / 1e-6,
#: which changes nothing at 0.01 Hz.
TABLE_2_5_2_6: dict[tuple[str, str, str], TF] = {
    ("G1", "P", "general"): ((0.992,), (0.298, 1)),
    ("G1", "dynamic", "general"): ((-1.03e-5, 3.33, 3.67), (1, 4.43, 3.65)),
    ("G1", "PI", "general"): ((1.3e-4, 3.34, 0.046), (1, 3.37, -0.19)),
    ("G1", "P", "controller"): ((-2.1e-5, 0.99), (0.298, 1)),
    ("G1", "dynamic", "controller"): ((-1e-5, 3.33, 6.38, 3), (1, 5.21, 7.49, 3.14)),
    ("G1", "PI", "controller"): ((-2.2e-5, 0.662, 16.7, 0), (0.2, 5.66, 16.5, 0.4)),
    ("G1", "P", "compensator"): ((-2.1e-5, 0.992), (0.298, 1)),
    ("G1", "dynamic", "compensator"): ((-1e-5, 3.33, 6.38, 3), (1, 5.21, 7.49, 3.14)),
    ("G1", "PI", "compensator"): ((1.3e-4, 3.38, -0.188, 0), (1, 3.38, -0.433, -0.939)),
    ("G2", "P", "general"): ((1.6e-5, 0.0032, 1.0), (1, 1.0, 0.99)),
    ("G2", "dynamic", "general"): ((-3e-6, -0.00061, 0.99, 0.84), (1, 1.8, 1.99, 0.84)),
    ("G2", "PI", "general"): ((1.5e-6, -0.0003, 1, 0.0022), (1, 1.0, 0.99, 0.0017)),
    ("G2", "P", "controller"): ((1.6e-5, 0.0032, 1.0), (1, 1.0, 0.99)),
    ("G2", "dynamic", "controller"): ((-4e-6, -0.001, 1, 1.2, 0.2), (1, 2.3, 2.5, 1.4, 0.28)),
    ("G2", "PI", "controller"): ((-1.3e-6, -0.0003, 0.5, 0.2, 0), (0.5, 0.7, 0.7, 0.2, 0.00034)),
    ("G2", "P", "compensator"): ((1.6e-5, 0.0032, 1), (1, 1.0, 0.99)),
    ("G2", "dynamic", "compensator"): ((-3e-6, -0.0006, 1, 1.5, 0.5), (1, 2.5, 3, 2.1, 0.42)),
    ("G2", "PI", "compensator"): ((-1.3e-6, -0.0003, 1, 0.002, 0), (1, 1, 0.99, 0.0006, -0.00045)),
}
#: The identified closed-loop models Ĥ of Tables 2-5 and 2-6 as printed, for the controller
#: setup (reference to output) and the compensator setup (plant-input excitation to output),
#: keyed by (plant, controller, setup).
TABLE_2_5_2_6_CLOSED_LOOP: dict[tuple[str, str, str], TF] = {
    ("G1", "P", "controller"): ((-1.395e-5, 0.6651), (1, 4.019)),
    ("G1", "dynamic", "controller"): ((2.263e-5, 3.339, 1.775), (1, 7.689, 5.185)),
    ("G1", "PI", "controller"): ((-2.18e-5, 0.662, 16.7), (1, 3.95, 16.8)),
    ("G1", "P", "compensator"): ((-6.97e-5, 3.33), (1, 4.02)),
    ("G1", "dynamic", "compensator"): ((-1.03e-5, 3.33, 3.05), (1, 7.54, 4.67)),
    ("G1", "PI", "compensator"): ((0.000132, 3.38, -0.188), (1, 4.03, 15.9)),
    ("G2", "P", "controller"): ((3.2e-6, 0.00064, 0.20), (1, 1.0, 1.2)),
    ("G2", "dynamic", "controller"): ((-3.7e-6, -0.00075, 1, 0.2), (1, 1.7, 2.6, 0.78)),
    ("G2", "PI", "controller"): ((-1.3e-6, -0.00025, 0.5, 0.2), (1, 1.0, 1.5, 0.20)),
    ("G2", "P", "compensator"): ((1.62e-5, 0.0032, 1), (1, 1.0, 1.2)),
    ("G2", "dynamic", "compensator"): ((-3.0e-6, -0.00062, 1, 0.52), (1, 1.5, 2.5, 0.68)),
    ("G2", "PI", "compensator"): ((1.5e-6, 0.0003, 1, 0.0023), (1, 1.0, 1.5, 0.20)),
}
#: (2.14): the open-loop identified plants of G1 = 1/(0.3 s + 1), G2 = 1/(s^2 + s + 1).
EQ_2_14: dict[str, TF] = {"G1": ((-6e-5, 0.984), (0.298, 1.0)),
                          "G2": ((-1.7e-5, -0.0037, 0.993), (1.0, 0.98, 1.0))}
#: (2.17): first-order plant, compensator setup, PI controller, order-11 PRBS.
EQ_2_17: TF = ((4.07e-6, 3.335, 0.00013, 0.0), (1.0, 3.336, -0.015, -0.000648))

# ------------------------------------------------------------------------- chapter 3

#: (3.26) as printed: numerator, denominator (highest power first).
EQ_3_26: dict[int, TF] = {
    1000: ((-0.0001, -6.32, 768.6), (1.0001, 32.98, 1060.7)),
    1500: ((0.00252, -6.3, 1339.0), (0.998, 52.74, 1664.5)),
    2000: ((0.0006, -9.99, 1911.6), (0.999, 78.86, 2140.2)),
}
#: Table 3-3 as printed (highest power first).
TABLE_3_3: dict[str, TF] = {
    "1000 rpm 4th": ((3.6e-4, -5.3, 586.0, -1.8e4, 2.1e6), (1.0, 11.63, 2780.0, 3.21e4, 4.6e4)),
    "1000 rpm 2nd": ((3.56e-4, -5.27, 592.2), (1.0, 11.63, 16.7)),
    "1500 rpm 4th": ((0.012, -3.1, 1354.0, -2.9e4, 9.0e6), (1.0, 14.54, 5971.0, 8.54e4, 2.38e5)),
    "1500 rpm 2nd": ((0.0124, -2.04, 1582.0), (1.0, 16.78, 34.82)),
}
#: (3.27) as printed: the nominal bench model, DC 31.3 °/V (a 45 psi model).
EQ_3_27: TF = ((0.0003, -0.06, 647.2), (1.0, 7.615, 20.67))
#: Table 3-4 as printed: (psi, rpm) -> (adv os PI, OCC, ts PI, OCC, tr PI, OCC,
#: ret os PI, OCC, ts PI, OCC, tr PI, OCC).
TABLE_3_4: dict[tuple[float, float], tuple[float, ...]] = {
    (45.0, 900.0): (7, 3, 2.16, 2.24, 0.39, 0.34, 4, 3, 2.38, 2.10, 0.19, 0.17),
    (45.0, 1200.0): (5, 4, 2.39, 2.20, 0.36, 0.32, 5, 3, 1.86, 2.03, 0.17, 0.15),
    (45.0, 1500.0): (5, 4, 2.01, 2.26, 0.32, 0.28, 3, 3, 1.91, 2.1, 0.20, 0.21),
    (45.0, 1800.0): (6, 4, 2.10, 1.98, 0.33, 0.26, 4, 3, 1.82, 2.02, 0.18, 0.21),
    (60.0, 900.0): (6, 3, 2.26, 2.01, 0.33, 0.24, 6, 3, 2.57, 1.92, 0.17, 0.14),
    (60.0, 1200.0): (6, 3, 2.49, 2.00, 0.30, 0.20, 5, 3, 1.82, 1.88, 0.20, 0.20),
    (60.0, 1500.0): (6, 3, 1.71, 1.97, 0.28, 0.18, 5, 3, 1.84, 1.98, 0.16, 0.21),
    (60.0, 1800.0): (5, 3, 1.61, 1.84, 0.25, 0.18, 5, 3, 1.84, 1.82, 0.16, 0.20),
}
#: Tables 3-6 (advance) and 3-7 (retard) overshoot as printed: (psi, rpm) ->
#: (adv OCC, PI, LPV, ret OCC, PI, LPV).
TABLE_3_6_7_OS: dict[tuple[float, float], tuple[float, ...]] = {
    (45.0, 900.0): (4.1, 5.7, 5.0, 3.6, 4.8, 3.9),
    (45.0, 1200.0): (4.0, 5.5, 4.5, 3.6, 4.2, 3.6),
    (45.0, 1500.0): (4.2, 5.3, 4.5, 3.1, 3.6, 3.3),
    (45.0, 1800.0): (4.2, 5.5, 4.8, 4.0, 4.1, 3.0),
    (60.0, 900.0): (3.7, 6.1, 5.8, 3.0, 5.5, 4.0),
    (60.0, 1200.0): (3.5, 6.1, 5.3, 3.0, 5.2, 3.9),
    (60.0, 1500.0): (3.3, 5.6, 5.1, 3.0, 4.7, 3.4),
    (60.0, 1800.0): (3.9, 6.0, 5.2, 3.5, 4.6, 3.2),
}
#: Tables 3-6/3-7 rise times (advance OCC, PI, LPV, retard OCC, PI, LPV).
TABLE_3_6_7_TR: dict[tuple[float, float], tuple[float, ...]] = {
    (45.0, 900.0): (0.31, 0.31, 0.30, 0.23, 0.16, 0.16),
    (45.0, 1200.0): (0.31, 0.30, 0.31, 0.24, 0.17, 0.16),
    (45.0, 1500.0): (0.29, 0.30, 0.30, 0.26, 0.16, 0.16),
    (45.0, 1800.0): (0.29, 0.28, 0.29, 0.23, 0.16, 0.16),
    (60.0, 900.0): (0.24, 0.25, 0.23, 0.18, 0.16, 0.16),
    (60.0, 1200.0): (0.20, 0.22, 0.23, 0.21, 0.15, 0.14),
    (60.0, 1500.0): (0.21, 0.21, 0.21, 0.25, 0.13, 0.13),
    (60.0, 1800.0): (0.20, 0.20, 0.20, 0.21, 0.13, 0.13),
}
#: Tables 3-6/3-7 settling times as printed, s (advance OCC, PI, LPV, retard OCC, PI, LPV).
TABLE_3_6_7_TS: dict[tuple[float, float], tuple[float, ...]] = {
    (45.0, 900.0): (2.27, 1.59, 2.02, 2.21, 1.91, 1.32),
    (45.0, 1200.0): (2.23, 1.63, 2.02, 2.27, 1.40, 1.61),
    (45.0, 1500.0): (2.09, 1.69, 2.07, 2.16, 1.45, 1.43),
    (45.0, 1800.0): (2.09, 1.59, 2.34, 2.00, 1.90, 2.17),
    (60.0, 900.0): (2.18, 1.84, 1.93, 2.32, 1.98, 0.89),
    (60.0, 1200.0): (2.05, 1.37, 1.64, 2.10, 1.54, 1.20),
    (60.0, 1500.0): (2.06, 1.02, 1.62, 2.00, 1.55, 1.14),
    (60.0, 1800.0): (1.92, 1.73, 1.75, 1.90, 1.80, 1.39),
}
#: Table 3-5: plant gain factors of the LPV model (3.34) by oil pressure (psi) and speed.
TABLE_3_5: dict[float, dict[float, float]] = {
    45.0: {900.0: 0.70, 1500.0: 0.72, 1800.0: 0.68},
    60.0: {900.0: 0.95, 1500.0: 0.98, 1800.0: 0.93},
}
#: Table 3-9 as printed, keyed by the subscripts (phaser, rpm).  The thesis's row labels of
#: rows 2 and 3 ("Intake VVT @1500", "Exhaust VVT @1200") contradict their subscripts
#: (G_e_1200, G_i_1500); vvtlab follows the subscripts because they group consistently:
#: intake DC 26.5 / 25.8 °/V with an s-coefficient of -27.8 / -31.2, exhaust 33.4 / 37.0 °/V
#: with -13.8 / -13.4 (a slip, see SLIPS).
TABLE_3_9: dict[tuple[str, float], TF] = {
    ("intake", 1200.0): ((0.0199, -27.8, 911.0), (1.0, 7.09, 34.4)),
    ("exhaust", 1200.0): ((-0.000283, -13.8, 675.0), (1.0, 5.92, 20.2)),
    ("intake", 1500.0): ((0.00519, -31.2, 1191.0), (1.0, 8.33, 46.1)),
    ("exhaust", 1500.0): ((0.00609, -13.4, 954.0), (1.0, 6.34, 25.8)),
}
#: (3.35) as printed: the nominal dyno model, the average of the identified models.
EQ_3_35: TF = ((0.003585, -21.69, 900.4), (1.0, 6.928, 31.68))
#: Tables 3-10 (motoring) and 3-11 (combusting) as printed: (table, direction, rpm, cam)
#: -> (overshoot PI, OCC, settling PI, OCC, rise PI, OCC).
TABLE_3_10_11: dict[tuple[str, str, float, str], tuple[float, ...]] = {
    ("3-10", "advance", 1200.0, "intake"): (10.60, 3.10, 1.00, 2.17, 0.20, 0.20),
    ("3-10", "advance", 1800.0, "intake"): (7.10, 2.50, 0.50, 2.10, 0.13, 0.13),
    ("3-10", "advance", 1200.0, "exhaust"): (6.90, 1.90, 0.90, 2.30, 0.20, 0.30),
    ("3-10", "advance", 1800.0, "exhaust"): (6.20, 3.30, 0.90, 2.00, 0.20, 0.20),
    ("3-10", "retard", 1200.0, "intake"): (9.00, 2.80, 1.70, 2.60, 0.20, 0.20),
    ("3-10", "retard", 1800.0, "intake"): (8.00, 2.80, 1.20, 2.60, 0.13, 0.20),
    ("3-10", "retard", 1200.0, "exhaust"): (8.20, 2.80, 2.90, 2.30, 0.20, 0.20),
    ("3-10", "retard", 1800.0, "exhaust"): (8.30, 3.40, 1.30, 2.30, 0.13, 0.20),
    ("3-11", "advance", 1200.0, "intake"): (9.80, 2.90, 2.30, 2.40, 0.20, 0.20),
    ("3-11", "advance", 1800.0, "intake"): (7.10, 2.50, 0.50, 2.20, 0.13, 0.20),
    ("3-11", "advance", 1200.0, "exhaust"): (7.80, 2.90, 1.50, 2.60, 0.20, 0.20),
    ("3-11", "advance", 1800.0, "exhaust"): (5.60, 3.00, 0.90, 2.20, 0.13, 0.13),
    ("3-11", "retard", 1200.0, "intake"): (9.00, 2.90, 1.10, 2.70, 0.20, 0.20),
    ("3-11", "retard", 1800.0, "intake"): (7.60, 2.90, 0.70, 2.30, 0.20, 0.20),
    ("3-11", "retard", 1200.0, "exhaust"): (8.10, 3.00, 2.20, 2.30, 0.20, 0.20),
    ("3-11", "retard", 1800.0, "exhaust"): (7.30, 3.40, 0.90, 2.40, 0.13, 0.20),
}

# ------------------------------------------------------------------ printed controllers

#: The printed OCC controllers as coefficient strings (the printed digits set the matching
#: precision), highest power first: equation -> (numerator, denominator, sign), sign -1
#: where the thesis prints ``u = -K e`` (a slip, see SLIPS).  (4.43)'s constant 6.7e7 is
#: kept as printed (a slip for 6.7e6, see SLIPS).
PRINTED_CONTROLLERS: MappingProxyType[str, tuple[tuple[str, ...], tuple[str, ...], int]] = \
    MappingProxyType({
        # (3.31): (194.8 s + 2701)/(s^2 + 131 s + 8582)
        "3.31": (("194.8", "2701"), ("1", "131", "8582"), +1),
        # (3.32): (-239.9 s^2 - 2751 s - 1.1e4)/(s (s^3 + 51.3 s^2 + 1305 s + 1.97e4))
        "3.32": (("-239.9", "-2751", "-1.1e4"), ("1", "51.3", "1305", "1.97e4", "0"), -1),
        # (3.33): (84.5 s^3 + 935.2 s^2 + 1164.5 s + 220)/(s^4 + 122.2 s^3 + 7464.7 s^2 +
        # 3022 s)
        "3.33": (("84.5", "935.2", "1164.5", "220"), ("1", "122.2", "7464.7", "3022", "0"),
                 +1),
        # (3.40): (119.2 s^3 + 1083 s^2 + 1503 s + 292.4)/(s^4 + 265.8 s^3 + 1.43e4 s^2 +
        # 5281 s)
        "3.40": (("119.2", "1083", "1503", "292.4"), ("1", "265.8", "1.43e4", "5281", "0"),
                 +1),
        # (4.37): (-164 s^3 - 3.9e4 s^2 - 2.9e5 s - 2.8e4)/(s^4 + 298.8 s^3 + 1.8e4 s^2 +
        # 3.27e5 s + 3.25e4)
        "4.37": (("-164", "-3.9e4", "-2.9e5", "-2.8e4"),
                 ("1", "298.8", "1.8e4", "3.27e5", "3.25e4"), -1),
        # (4.43), rpm/°: (6.35e4 s^3 + 8.465e5 s^2 + 1e7 s + 6.7e7)/(s^4 + 147.6 s^3 +
        # 6937 s^2 + 8.62e4 s + 8.17e4)
        "4.43": (("6.35e4", "8.465e5", "1e7", "6.7e7"),
                 ("1", "147.6", "6937", "8.62e4", "8.17e4"), +1),
    })

#: The baseline tunings as (kp, ki, kd), keyed by equation.
BASELINES: MappingProxyType[str, tuple[float, float, float]] = MappingProxyType({
    "3.28": (0.2, 0.1, 0.0),      # hydraulic bench PI, V/°
    "3.36": (0.07, 0.01, 0.0),    # dyno PI; printed "0.07 + 0.01s", read as 0.07 + 0.01/s
    "4.34-K1": (7.0, 0.0, 0.03),  # EVVT PD without feedforward, rpm/°
    "4.34-K2": (1.0, 0.0, 0.005),  # EVVT PD with feedforward
    "4.40": (80.0, 0.0, 0.0),     # EVVT bench P, rpm/°
})

#: The design plants as printed, (A, B, C) row by row, D = 0.
DESIGN_PLANTS: MappingProxyType[str, tuple[tuple[tuple[float, ...], ...], tuple[float, ...],
                                           tuple[float, ...]]] = MappingProxyType({
    # (3.29): hydraulic bench nominal (3.27) as printed by the thesis (controllable
    # canonical form, D ~ 0: the 0.0003 s^2 term of (3.27) is dropped). V, 0-5 V -> °CA.
    "3.29": (((-7.62, -20.68), (1.0, 0.0)), (1.0, 0.0), (-0.063, 647.39)),
    # (3.37): engine-dyno nominal (3.35); (3.38) is its multi-input augmentation.
    "3.37": (((-6.93, -31.69), (1.0, 0.0)), (1.0, 0.0), (-21.7, 900.7)),
    # (4.35): EVVT physics model, motor-speed command -> cam phase; Dp = [0 0 0 1]^T.
    "4.35": (((0.0, 225.0, 0.0, -25.0), (0.0, -230.0, 0.1, 0.0), (0.0, -225.0, 0.0, 0.0),
              (0.0, 0.0, 0.0, -5.0)), (0.0, 1.0, 1.0, 0.0), (6.0, 0.0, 0.0, 0.0)),
    # (4.41): EVVT bench nominal (4.39) in °/(1000 rpm). The thesis prints B with five
    # entries (SPEC §9); the fourth-order model needs B = [1 0 0 0]^T.
    "4.41": (((-12.17, -158.9, 62.31, -11.19), (1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0),
              (0.0, 0.0, 1.0, 0.0)), (1.0, 0.0, 0.0, 0.0), (-9.64, 139.9, 5756.0, 5783.0)),
})

# ------------------------------------------------------------------------- chapter 4

#: Table 4-2 (4 samples/cycle): error y - r (°CA) at the end of cycles 1-4.
TABLE_4_2: dict[int, dict[str, tuple[float, ...]]] = {
    1500: {"PD": (3.5, 2.3, 1.1, -0.1), "PD w/ ff": (0.9, -0.8, -1.5, -1.5),
           "OCC w/ ff": (-0.5, -1.0, -0.9, -0.8)},
    2000: {"PD": (2.8, 1.8, 0.8, -0.1), "PD w/ ff": (1.6, -0.2, -1.2, -1.5),
           "OCC w/ ff": (1.3, -0.5, -0.6, -0.8)},
}
#: Table 4-3 (1500 rpm): 8 and 16 samples per cycle.
TABLE_4_3: dict[int, dict[str, tuple[float, ...]]] = {
    8: {"PD": (2.6, 1.7, 0.9, 0.1), "PD w/ ff": (1.2, 0.0, -0.6, -0.9),
        "OCC w/ ff": (0.3, -0.3, -0.4, -0.4)},
    16: {"PD": (2.6, 1.8, 0.9, 0.1), "PD w/ ff": (1.8, 0.7, -0.1, -0.5),
         "OCC w/ ff": (1.0, 0.5, 0.2, 0.0)},
}
#: Table 4-4 settings: output period (s), PRBS order, Markov parameters, model order.
TABLE_4_4: dict[int, tuple[float, int, int, int]] = {1000: (0.030, 13, 100, 4),
                                                     1500: (0.020, 13, 100, 4)}
#: (4.39), °/(1000 rpm): the identified EVVT bench model.
EQ_4_39: TF = ((-9.72, 139.0, 5760.0, 5785.0), (1.0, 12.17, 158.9, -62.33, 11.2))
#: Table 4-5 (thesis text): frequency -> (gain P, gain OCC, lag P, lag OCC) per rpm.
TABLE_4_5: dict[int, dict[float, tuple[float, float, float, float]]] = {
    1000: {0.01: (1, 1, 6, 5), 0.1: (0.98, 0.98, 21, 16), 0.2: (0.97, 0.96, 30, 19),
           0.4: (0.95, 0.97, 46, 30), 0.8: (1.18, 1.18, 74, 49), 1.0: (1.33, 1.35, 94, 58),
           1.5: (1.05, 1.04, 161, 108), 2.0: (0.70, 0.72, 202, 137)},
    1500: {0.01: (1, 1, 4, 4), 0.1: (0.97, 0.97, 21, 9), 0.2: (0.95, 0.96, 33, 19),
           0.4: (0.93, 0.95, 50, 21), 0.8: (0.96, 1.02, 66, 46), 1.0: (0.95, 0.98, 87, 58),
           1.5: (0.82, 0.78, 119, 91), 2.0: (0.60, 0.61, 144, 115)},
}
#: §4.7, 20° advance step at 1500 rpm with the OCC (4.43): oil -> (10-90 % rise time s,
#: motor speed cap in units above half engine speed).
SEC_4_7: dict[str, tuple[float, float]] = {"SAE 5W20": (0.30, 50.0), "SAE 30": (0.48, 30.0)}

# ------------------------------------------------------------------------- slips

#: Slips in the thesis text, listed in every reproduction report.
SLIPS: tuple[str, ...] = (
    "(3.32) and (4.37) are printed with the u = −K·e sign; vvtlab uses e = r − y, u = K e.",
    "(3.36) prints the dyno PI as \"0.07 + 0.01s\"; vvtlab runs it as 0.07 + 0.01/s (a PI), "
    "which needs 19.8 s to settle to ±1° after a 20° step on the thesis's own model (3.35) "
    "while the thesis's PI settles in 0.5-2.9 s; 0.07 + 0.2/s gives the thesis's PI (6.4°, "
    "1.55 s): a thesis inconsistency with both readings in item table3-10-3-11.",
    "(4.41) prints B with five entries for a four-state model.",
    "(4.43) constant term 6.7·10⁷ looks like a typo for ≈6.5·10⁶ (the LQG of §3.3 at the "
    "printed settings gives 6.667·10⁶).",
    "Table 3-9's subscripts for rows 2 and 3 are swapped relative to their row labels.",
    "(3.38) Cp is missing the trailing 0 for the integrator state.",
    "(4.32)-(4.33): the feedforward derivative filter printed as 0.05 s reproduces Table 4-2 "
    "only with 0.002-0.005 s (feedforward of §4.3.2, item table4-2).",
)
