#!/usr/bin/env python3
"""Check the printed sigma values of Tables V.1-V.7 against the identities the design imposes.

The compensator numerators are adj(Q) K and adj(Q) H (Chapter IV, Eq. IV.2.9-IV.2.11), with

    adj(Q) = [[s^2 + q3 s + q2, -(q1 s + q0)], [1, s^2]]
    K(s)   = [[mu19 s + mu17, mu1_10 s + mu18], [mu29 s + mu27, mu2_10 s + mu28]]
    H(s)   = [[mu15 s^2 + mu13 s + mu11, mu16 s^2 + mu14 s + mu12],
              [mu25 s^2 + mu23 s + mu21, mu26 s^2 + mu24 s + mu22]]

    C1 = (adjQ K)_11: sigma3..sigma0     C5 = (adjQ K)_22: sigma21..sigma18
    C2 = (adjQ K)_12: sigma7..sigma4     C6 = (adjQ K)_21: sigma25..sigma22
    C3 = (adjQ H)_11: sigma12..sigma8    C7 = (adjQ H)_22: sigma30..sigma26
    C4 = (adjQ H)_12: sigma17..sigma13   C8 = (adjQ H)_21: sigma35..sigma31

The 36 sigmas depend on 20 mu's (rank 20), so the structure imposes 16 linear identities. The second
row of adj(Q) is [1, s^2], so C5..C8 expose the mu's directly (sigma22 = mu17, sigma23 = mu19,
sigma24 = mu27, sigma25 = mu29, sigma18 = mu18, sigma19 = mu1_10, sigma20 = mu28, sigma21 = mu2_10,
sigma26 = mu12, sigma27 = mu14, sigma28 = mu16 + mu22, sigma29 = mu24, sigma30 = mu26, sigma31 = mu11,
sigma32 = mu13, sigma33 = mu15 + mu21, sigma34 = mu23, sigma35 = mu25), and sigma12 = mu15,
sigma17 = mu16. Substituting into C1..C4 gives the identities listed in IDENTITIES below. (Eq. IV.2.11
of the thesis lists the sigma formulas but is garbled in the OCR: two lines labelled sigma10, sigma9
missing, "+ q0 mu25" where "- q0 mu25" is right, "q2 mu13" for "q2 mu13"/"q3 mu11", sigma15's
"- q1 mu24 - q0 mu26" shortened to "- q1 mu26", and sigma29 missing; the list here is derived afresh.)

Every printed sigma has three decimals, so each carries up to 0.0005 of rounding. An identity's
residual is compared with that rounding bound, 0.0005 * (1 + sum |coefficient|), and is also printed
relative to the magnitude of its terms, sum |coefficient * value|.

Usage:
    python check_sigma_identities.py              # both as printed and with the ocr_notes readings
    python check_sigma_identities.py --printed    # only the values as printed
    python check_sigma_identities.py --corrected  # only with the ocr_notes readings applied
    python check_sigma_identities.py --derive     # also re-derive the identities with sympy
    python check_sigma_identities.py --all        # list every identity, not only the flagged ones

Exit status: 1 if any identity fails with the readings applied (the corrected data), else 0.
Plain Python 3 (json, math, argparse); sympy only for --derive.
"""
import argparse
import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# the printed tables are package data of cosim.thesis (this script stays plain Python: no import of it)
TABLES = os.path.join(HERE, os.pardir, os.pardir, "cosim", "thesis", "data", "thesis_tables.json")

# Each identity: (name, lhs sigma index, [(coefficient, sigma index), ...]) with the coefficient a
# function of q; "lhs = sum coefficient * sigma". Indices are sigma numbers.
def _identities(q):
    q0, q1, q2, q3 = q["q0"], q["q1"], q["q2"], q["q3"]
    return [
        # C1 = (adjQ K)_11 against C6 = (adjQ K)_21 (mu17 = s22, mu19 = s23, mu27 = s24, mu29 = s25)
        ("C1 s^3", 3, [(1.0, 23)]),
        ("C1 s^2", 2, [(1.0, 22), (q3, 23), (-q1, 25)]),
        ("C1 s^1", 1, [(q3, 22), (q2, 23), (-q1, 24), (-q0, 25)]),
        ("C1 s^0", 0, [(q2, 22), (-q0, 24)]),
        # C2 = (adjQ K)_12 against C5 = (adjQ K)_22 (mu18 = s18, mu1_10 = s19, mu28 = s20, mu2_10 = s21)
        ("C2 s^3", 7, [(1.0, 19)]),
        ("C2 s^2", 6, [(1.0, 18), (q3, 19), (-q1, 21)]),
        ("C2 s^1", 5, [(q3, 18), (q2, 19), (-q1, 20), (-q0, 21)]),
        ("C2 s^0", 4, [(q2, 18), (-q0, 20)]),
        # C3 = (adjQ H)_11 against C8 = (adjQ H)_21
        # (mu11 = s31, mu13 = s32, mu15 = s12, mu21 = s33 - s12, mu23 = s34, mu25 = s35)
        ("C3 s^3", 11, [(1.0, 32), (q3, 12), (-q1, 35)]),
        ("C3 s^2", 10, [(1.0, 31), (q3, 32), (q2, 12), (-q1, 34), (-q0, 35)]),
        ("C3 s^1", 9, [(q3, 31), (q2, 32), (-q1, 33), (q1, 12), (-q0, 34)]),
        ("C3 s^0", 8, [(q2, 31), (-q0, 33), (q0, 12)]),
        # C4 = (adjQ H)_12 against C7 = (adjQ H)_22
        # (mu12 = s26, mu14 = s27, mu16 = s17, mu22 = s28 - s17, mu24 = s29, mu26 = s30)
        ("C4 s^3", 16, [(1.0, 27), (q3, 17), (-q1, 30)]),
        ("C4 s^2", 15, [(1.0, 26), (q3, 27), (q2, 17), (-q1, 29), (-q0, 30)]),
        ("C4 s^1", 14, [(q3, 26), (q2, 27), (-q1, 28), (q1, 17), (-q0, 29)]),
        ("C4 s^0", 13, [(q2, 26), (-q0, 28), (q0, 17)]),
    ]


def identity_text(ident):
    name, lhs, terms = ident
    parts = []
    for c, i in terms:
        mag = "" if abs(c) == 1.0 else "%g*" % abs(c)
        parts.append(("- " if c < 0 else "+ ") + mag + "s%d" % i)
    rhs = " ".join(parts)
    if rhs.startswith("+ "):
        rhs = rhs[2:]
    return "%s: s%d = %s" % (name, lhs, rhs)


def load_tables(path=TABLES):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def corrected_table(table):
    """A copy of a table with every ocr_notes reading applied.

    sigma: a list of 36 values (None where the reading is null); g, q: dicts; poles: list of [re, im];
    theta1_deg, theta2_deg as read; sigma_tolerance: per-sigma uncertainty of the value (0.0005, the
    rounding of a three-decimal print, unless a note gives a larger "tolerance")."""
    t = json.loads(json.dumps(table))  # deep copy
    t["sigma_tolerance"] = [0.0005] * 36
    for note in table.get("ocr_notes", []):
        sym, val = note["symbol"], note["reading"]
        if sym.startswith("sigma"):
            k = int(sym[5:])
            t["sigma"][k] = val
            if "tolerance" in note:
                t["sigma_tolerance"][k] = note["tolerance"]
        elif sym in ("g11", "g12", "g21", "g22"):
            t["g"][sym] = val
        elif sym in ("q0", "q1", "q2", "q3"):
            t["q"][sym] = val
        elif sym.startswith("p_d"):
            t["poles"][int(sym[3:]) - 1] = val
        elif sym in ("theta1_deg", "theta2_deg"):
            t[sym] = val
        else:
            raise ValueError("unknown ocr_notes symbol %r" % sym)
    return t


def sigma_values(table, corrected):
    """The table's 36 sigmas and their tolerances, as printed or with the ocr_notes readings applied.

    None marks an unknown value (printed null, or a note whose reading is null)."""
    if corrected:
        t = corrected_table(table)
        return t["sigma"], t["sigma_tolerance"]
    return list(table["sigma"]), [0.0005] * 36


def check_table(table, corrected, factor=2.0):
    """Return a list of (identity, residual, bound, relative residual, status) tuples.

    bound = sum over the identity's values of |coefficient| * tolerance (0.0005 for a complete
    three-decimal value). status: 'ok' if |residual| <= factor * bound, 'FAIL' if not, 'n/a' if a value
    is unknown. The factor 2 allows for the thesis having rounded intermediate values (its mu's) too;
    in Tables V.2 and V.5, which need no correction, the largest |residual| / bound is 0.83."""
    sig, tol = sigma_values(table, corrected)
    q = corrected_table(table)["q"] if corrected else table["q"]
    rows = []
    for ident in _identities(q):
        name, lhs, terms = ident
        vals = [sig[lhs]] + [sig[i] for _, i in terms]
        if any(v is None for v in vals):
            rows.append((ident, None, None, None, "n/a"))
            continue
        rhs = sum(c * sig[i] for c, i in terms)
        res = sig[lhs] - rhs
        scale = abs(sig[lhs]) + sum(abs(c * sig[i]) for c, i in terms)
        bound = tol[lhs] + sum(abs(c) * tol[i] for c, i in terms)
        rel = res / scale if scale > 0 else 0.0
        status = "ok" if abs(res) <= factor * bound else "FAIL"
        rows.append((ident, res, bound, rel, status))
    return rows


# Empirical cross-table check of the g's (not a design identity): in every table made with the
# default poles (V.1-V.6), g_ij * kv is affine in cos(theta2) (as the arm's inertia matrix is).
# The line through V.2 and V.4 (kv = 0.684, four decimals) predicts the others.
G_FIT_TABLES = ("V.2", "V.4")
G_CHECK_TABLES = ("V.1", "V.3", "V.5", "V.6")


def check_g(tables, corrected, tol=2e-4):
    """Return rows (table, g name, value, predicted, difference, status)."""
    get = corrected_table if corrected else (lambda t: t)
    t2, t4 = (get(tables[k]) for k in G_FIT_TABLES)
    rows = []
    for gk in ("g11", "g12", "g21", "g22"):
        c2, c4 = (math.cos(math.radians(t["theta2_deg"])) for t in (t2, t4))
        y2, y4 = t2["g"][gk] * t2["kv"], t4["g"][gk] * t4["kv"]
        b = (y2 - y4) / (c2 - c4)
        a = y2 - b * c2
        for key in G_CHECK_TABLES:
            t = get(tables[key])
            pred = (a + b * math.cos(math.radians(t["theta2_deg"]))) / t["kv"]
            d = t["g"][gk] - pred
            rows.append((key, gk, t["g"][gk], pred, d, "ok" if abs(d) <= tol else "FAIL"))
    return rows


def derive_with_sympy():
    """Re-derive the 16 identities symbolically and confirm the list above (needs sympy)."""
    import sympy as sp
    s, q0, q1, q2, q3 = sp.symbols("s q0 q1 q2 q3")
    names = ["11", "12", "13", "14", "15", "16", "17", "18", "19", "1_10",
             "21", "22", "23", "24", "25", "26", "27", "28", "29", "2_10"]
    mu = {k: sp.Symbol("mu" + k) for k in names}
    adj = sp.Matrix([[s**2 + q3*s + q2, -(q1*s + q0)], [1, s**2]])
    H = sp.Matrix([[mu["15"]*s**2 + mu["13"]*s + mu["11"], mu["16"]*s**2 + mu["14"]*s + mu["12"]],
                   [mu["25"]*s**2 + mu["23"]*s + mu["21"], mu["26"]*s**2 + mu["24"]*s + mu["22"]]])
    K = sp.Matrix([[mu["19"]*s + mu["17"], mu["1_10"]*s + mu["18"]],
                   [mu["29"]*s + mu["27"], mu["2_10"]*s + mu["28"]]])
    AK, AH = (adj*K).expand(), (adj*H).expand()
    blocks = [(AK[0, 0], 3, 0), (AK[0, 1], 3, 4), (AH[0, 0], 4, 8), (AH[0, 1], 4, 13),
              (AK[1, 1], 3, 18), (AK[1, 0], 3, 22), (AH[1, 1], 4, 26), (AH[1, 0], 4, 31)]
    sig = {}
    for poly, deg, base in blocks:
        P = sp.Poly(poly, s)
        for k in range(deg + 1):
            sig[base + k] = P.coeff_monomial(s**k)
    M = sp.Matrix([[sp.diff(sig[i], mu[k]) for k in names] for i in range(36)])
    assert M.rank() == 20, M.rank()
    qs = {"q0": q0, "q1": q1, "q2": q2, "q3": q3}
    for name, lhs, terms in _identities(qs):
        expr = sp.expand(sig[lhs] - sum(c * sig[i] for c, i in terms))
        assert expr == 0, (name, expr)
    print("sympy: sigma map has rank 20 (16 identities); all 16 identities above hold symbolically.")


def report(tables, corrected, show_all):
    label = "with ocr_notes readings" if corrected else "as printed"
    failures = 0
    for key in sorted(tables, key=lambda k: int(k.split(".")[1])):
        t = tables[key]
        rows = check_table(t, corrected)
        nfail = sum(r[4] == "FAIL" for r in rows)
        nna = sum(r[4] == "n/a" for r in rows)
        failures += nfail
        print("Table %s (theta1=%g, theta2=%g deg, kv=%g), %s: %d ok, %d FAIL, %d n/a"
              % (key, t["theta1_deg"], t["theta2_deg"], t["kv"], label,
                 16 - nfail - nna, nfail, nna))
        for ident, res, bound, rel, status in rows:
            if status == "ok" and not show_all:
                continue
            if res is None:
                print("    %-4s %-70s  (a value is unknown)" % (status, identity_text(ident)))
            else:
                print("    %-4s %-70s  residual %+11.4f  bound %.4f  relative %+.2e"
                      % (status, identity_text(ident), res, bound, rel))
    grows = check_g(tables, corrected)
    gfail = sum(r[5] == "FAIL" for r in grows)
    print("g check (empirical: g*kv affine in cos(theta2), line through %s), %s: %d ok, %d FAIL"
          % (" and ".join(G_FIT_TABLES), label, len(grows) - gfail, gfail))
    for key, gk, val, pred, d, status in grows:
        if status == "ok" and not show_all:
            continue
        print("    %-4s %s %s = %.4f, predicted %.5f, difference %+.5f" % (status, key, gk, val, pred, d))
    return failures + gfail


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--printed", action="store_true", help="only the values as printed")
    ap.add_argument("--corrected", action="store_true", help="only with the readings applied")
    ap.add_argument("--derive", action="store_true", help="re-derive the identities with sympy")
    ap.add_argument("--all", action="store_true", help="list every identity, not only failures")
    ap.add_argument("--tables", default=TABLES, help="path of thesis_tables.json")
    a = ap.parse_args(argv)
    if a.derive:
        derive_with_sympy()
    tables = load_tables(a.tables)
    do_printed = a.printed or not a.corrected
    do_corrected = a.corrected or not a.printed
    if do_printed:
        report(tables, corrected=False, show_all=a.all)
        print()
    failures = 0
    if do_corrected:
        failures = report(tables, corrected=True, show_all=a.all)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
