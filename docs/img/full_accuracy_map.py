#!/usr/bin/env python3
"""Where the fast model is within 2 %, 5 % and 10 % of the full model: the map of docs/model-accuracy.md.

Reads the CSV of tests/full/accuracy_sweep.cpp. Per case (flake type, pvc, diameter, spread, layer
thickness) it looks at d = (fast - full) / full over the six ASTM geometries x three wavelengths (18
values), with u the full model's relative standard error, in two ways:
  - worst: the largest |d|; "within X %" when |d| + 2u <= X for every value, "outside 10 %" when
    |d| - 2u > 10 % for some value;
  - mean: the mean of |d| over the 18 values; "within X %" when mean |d| + 2 sqrt(sum u^2) / 18 <= X,
    "outside 10 %" when |mean d| - 2 sqrt(sum u^2) / 18 > 10 %;
anything else is "unresolved" (the Monte Carlo error does not decide it). Prints markdown tables per flake
type (rows pvc, columns diameter) and the per-case list, and writes FILE.map.dat for
docs/img/full_accuracy_map.gp.

  python3 docs/img/full_accuracy_map.py docs/img/full_accuracy.csv [LONGER_RUNS.csv ...]
(cases in later files replace the same cases of earlier ones; the .map.dat goes beside the first)
"""
import csv
import sys
from collections import OrderedDict


def cls_of(upper, lower):
    if upper <= 0.02:
        return "within 2 %"
    if upper <= 0.05:
        return "within 5 %"
    if upper <= 0.10:
        return "within 10 %"
    if lower > 0.10:
        return "outside 10 %"
    return "unresolved"


def classify(rows):
    d_all, u_all = [], []
    for r in rows:
        f_full = float(r["f_full"])
        if f_full <= 0:
            continue
        d_all.append((float(r["f_fast"]) - f_full) / f_full)
        u_all.append(float(r["u_full"]) / f_full)
    n = len(d_all)
    worst = max(abs(d) for d in d_all)
    w_up = max(abs(d) + 2 * u for d, u in zip(d_all, u_all))
    w_lo = max(abs(d) - 2 * u for d, u in zip(d_all, u_all))
    mean_abs = sum(abs(d) for d in d_all) / n
    u_mean = (sum(u * u for u in u_all)) ** 0.5 / n
    m_up = mean_abs + 2 * u_mean
    m_lo = abs(sum(d_all) / n) - 2 * u_mean
    return {"worst": worst, "worst_cls": cls_of(w_up, w_lo), "w_up": w_up, "w_lo": max(w_lo, 0),
            "mean": mean_abs, "mean_signed": sum(d_all) / n, "mean_cls": cls_of(m_up, m_lo), "u_mean": u_mean}


CODE = {"within 2 %": 0, "within 5 %": 1, "within 10 %": 2, "unresolved": 3, "outside 10 %": 4}


def main(paths):
    cases = OrderedDict()
    for path in paths:  # a case in a later file replaces the same case of an earlier one (a longer run)
        lines = [l for l in open(path) if not l.startswith("#")]
        these = OrderedDict()
        for r in csv.DictReader(lines):
            key = (r["sweep"], r["type"], float(r["pvc"]), float(r["diameter_um"]), float(r["sigma_deg"]),
                   float(r["thickness_um"]))
            these.setdefault(key, []).append(r)
        cases.update(these)
    path = paths[0]
    results = OrderedDict((k, classify(v)) for k, v in cases.items())
    with open(path + ".map.dat", "w") as out:
        out.write("# type pvc diameter_um mean_class mean_abs_rel_percent worst_class worst_rel_percent\n")
        for (sweep, typ, pvc, dia, sig, th), c in results.items():
            if sweep == "pvc-diameter":
                out.write("%s %g %g %d %.1f %d %.1f\n" % (typ, pvc, dia, CODE[c["mean_cls"]], 100 * c["mean"],
                                                         CODE[c["worst_cls"]], 100 * c["worst"]))
    for view, label in (("mean", "mean over the 18 values"), ("worst", "worst of the 18 values")):
        for typ in ("metallic", "pearl"):
            grid = {(k[2], k[3]): v for k, v in results.items() if k[0] == "pvc-diameter" and k[1] == typ}
            if not grid:
                continue
            pvcs = sorted({p for p, _ in grid})
            dias = sorted({d for _, d in grid})
            print("\n%s flakes, sigma 10 deg, layer 20 um: |fast - full| / full, %s\n" % (typ, label))
            print("| pvc | " + " | ".join("D = %g um" % d for d in dias) + " |")
            print("|---|" + "---|" * len(dias))
            for p in pvcs:
                cells = []
                for d in dias:
                    c = grid.get((p, d))
                    cells.append("%.0f %% (%s)" % (100 * c[view], c[view + "_cls"]) if c else "")
                print("| %g %% | " % (100 * p) + " | ".join(cells) + " |")
    print("\nAll cases\n")
    print("| sweep | type | pvc | D um | sigma deg | layer um | mean (fast - full) / full | mean abs | +- | class | "
          "worst abs | class |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (sweep, typ, pvc, dia, sig, th), c in results.items():
        print("| %s | %s | %g %% | %g | %g | %g | %+.1f %% | %.1f %% | %.1f %% | %s | %.1f %% | %s |" %
              (sweep, typ, 100 * pvc, dia, sig, th, 100 * c["mean_signed"], 100 * c["mean"], 200 * c["u_mean"],
               c["mean_cls"], 100 * c["worst"], c["worst_cls"]))


if __name__ == "__main__":
    main(sys.argv[1:])
