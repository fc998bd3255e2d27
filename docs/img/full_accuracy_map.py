#!/usr/bin/env python3
"""Where the fast model is within 2 %, 5 % and 10 % of the full model: the map of docs/model-accuracy.md.

Reads the CSV of tests/full/accuracy_sweep.cpp and, per case (flake type, pvc, diameter, spread, layer
thickness), takes the worst of the six ASTM geometries and three wavelengths of |fast - full| / full. A
case is classed with the full model's standard error u (relative) taken into account:
  - "<= X %"  when |d| + 2u <= X at every geometry and wavelength (shown within X, at 2 sigma);
  - "> 10 %"  when |d| - 2u > 10 at some geometry (shown outside 10 %);
  - otherwise "unresolved" at the smallest X the upper bound allows, e.g. "<= 10 %?"...
Prints a markdown table per flake type (rows pvc, columns diameter) and the per-case list, and writes
FILE.map.dat for docs/img/full_accuracy_map.gp.

  python3 docs/img/full_accuracy_map.py docs/img/full_accuracy.csv
"""
import csv
import sys
from collections import OrderedDict


def classify(rows):
    worst_d = worst_ub = worst_lb = 0.0
    for r in rows:
        f_full = float(r["f_full"])
        if f_full <= 0:
            continue
        d = abs(float(r["f_fast"]) - f_full) / f_full
        u = float(r["u_full"]) / f_full
        worst_d = max(worst_d, d)
        worst_ub = max(worst_ub, d + 2 * u)
        worst_lb = max(worst_lb, d - 2 * u)
    if worst_ub <= 0.02:
        cls = "<= 2 %"
    elif worst_ub <= 0.05:
        cls = "<= 5 %"
    elif worst_ub <= 0.10:
        cls = "<= 10 %"
    elif worst_lb > 0.10:
        cls = "> 10 %"
    else:
        cls = "unresolved"
    return worst_d, worst_ub, worst_lb, cls


def main(path):
    lines = [l for l in open(path) if not l.startswith("#")]
    cases = OrderedDict()
    for r in csv.DictReader(lines):
        key = (r["sweep"], r["type"], float(r["pvc"]), float(r["diameter_um"]), float(r["sigma_deg"]),
               float(r["thickness_um"]))
        cases.setdefault(key, []).append(r)
    code = {"<= 2 %": 0, "<= 5 %": 1, "<= 10 %": 2, "unresolved": 3, "> 10 %": 4}
    results = OrderedDict((k, classify(v)) for k, v in cases.items())
    with open(path + ".map.dat", "w") as out:
        out.write("# type pvc diameter_um class_code worst_rel_percent\n")
        for (sweep, typ, pvc, dia, sig, th), (d, ub, lb, cls) in results.items():
            if sweep == "pvc-diameter":
                out.write("%s %g %g %d %.1f\n" % (typ, pvc, dia, code[cls], 100 * d))
    for typ in ("metallic", "pearl"):
        grid = {(k[2], k[3]): v for k, v in results.items() if k[0] == "pvc-diameter" and k[1] == typ}
        if not grid:
            continue
        pvcs = sorted({p for p, _ in grid})
        dias = sorted({d for _, d in grid})
        print("\n%s flakes, sigma 10 deg, layer 20 um: worst |fast - full| / full, and the class\n" % typ)
        print("| pvc | " + " | ".join("D = %g um" % d for d in dias) + " |")
        print("|---|" + "---|" * len(dias))
        for p in pvcs:
            cells = []
            for d in dias:
                if (p, d) in grid:
                    w, ub, lb, cls = grid[(p, d)]
                    cells.append("%.0f %% (%s)" % (100 * w, cls))
                else:
                    cells.append("")
            print("| %g %% | " % (100 * p) + " | ".join(cells) + " |")
    print("\nAll cases: worst |d|, worst |d| + 2u, worst |d| - 2u\n")
    print("| sweep | type | pvc | D um | sigma deg | layer um | worst | upper | lower | class |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (sweep, typ, pvc, dia, sig, th), (d, ub, lb, cls) in results.items():
        print("| %s | %s | %g %% | %g | %g | %g | %.1f %% | %.1f %% | %.1f %% | %s |" %
              (sweep, typ, 100 * pvc, dia, sig, th, 100 * d, 100 * ub, 100 * max(lb, 0), cls))


if __name__ == "__main__":
    main(sys.argv[1])
