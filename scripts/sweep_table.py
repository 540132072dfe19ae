#!/usr/bin/env python3
"""One Markdown table of several evaluation sweeps of a model against motion copying:
per run the model's overall and per-height success, whether it is at least as
successful as motion copying at every height, and motion copying's overall rate; then
the mean, the worst and how many runs hold that finding. Used by scripts/study.sh (a
run per training seed) and scripts/robustness.sh (a run per perturbation).

    python3 scripts/sweep_table.py --label seed --noun seeds  3 out/study/seed-3/sweep/summary.json  4 ...
"""
import argparse
import json
import os
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--label", required=True, help="the first column's title")
    ap.add_argument("--noun", required=True, help="what the runs are, plural")
    ap.add_argument("runs", nargs="*", help="LABEL SUMMARY_JSON pairs")
    a = ap.parse_args()
    if len(a.runs) % 2:
        sys.exit("expected LABEL SUMMARY_JSON pairs")
    rows = []
    for label, path in zip(a.runs[::2], a.runs[1::2]):
        if not os.path.isfile(path):
            print(f"{label}: no {path} (not run, or not finished)")
            continue
        methods = json.load(open(path))["methods"]
        nn = next(m for m in methods if m != "motion-copy")
        mc = methods["motion-copy"]
        rate = lambda r: 100.0 * r["rate"]
        heights = list(methods[nn]["by_height"])
        by_h = [rate(methods[nn]["by_height"][h]) for h in heights]
        at_least = all(rate(methods[nn]["by_height"][h]) >= rate(mc["by_height"][h]) for h in heights)
        rows.append((label, rate(methods[nn]["overall"]), by_h, at_least, rate(mc["overall"]), heights))
    if not rows:
        sys.exit(f"no {a.noun} have finished")
    heights = rows[0][5]
    print(f"| {a.label} | NN overall | " + " | ".join(f"{h} cm" for h in heights)
          + " | NN ≥ motion copying at every height | motion copying |")
    print("|---|---|" + "---|" * len(heights) + "---|---|")
    for label, o, by_h, ok, mc, _ in rows:
        print(f"| {label} | {o:.1f} % | " + " | ".join(f"{x:.0f} %" for x in by_h)
              + f" | {'yes' if ok else 'no'} | {mc:.1f} % |")
    overall = [r[1] for r in rows]
    print(f"\n{len(rows)} {a.noun}: NN overall mean {sum(overall) / len(overall):.1f} %, "
          f"worst {min(overall):.1f} %; NN ≥ motion copying at every height in "
          f"{sum(r[3] for r in rows)} of {len(rows)}")


if __name__ == "__main__":
    main()
