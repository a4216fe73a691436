#!/usr/bin/env python3
"""Prints the criterion medians of the root package's benchmarks as a markdown table.

    python3 benches/medians.py [FILTER...]

Reads target/criterion/**/new/{benchmark,estimates}.json (written by `cargo bench`) and
prints, per benchmark id containing any FILTER (all without one): the median with its 95%
confidence interval, in µs (or ms above 10 ms), and issue 7's target where it has one.
"""
import glob
import json
import os
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target", "criterion")

# Issue 7's targets: (substring of the id, target in µs).
TARGETS = [
    ("ch3_holonomic_n2/riccati/full_sqp", 20.0),
    ("ch3_holonomic_n2/clarabel/full_sqp", 20.0),
    ("ch5_sinusoid_n28/riccati/full_sqp", 1000.0),
    ("ch5_sinusoid_n28/clarabel/full_sqp", 1000.0),
    ("ch5_sinusoid_n28/riccati/rti", 200.0),
    ("ch5_sinusoid_n28/clarabel/rti", 200.0),
    ("ch6_newton_euler_n20/riccati/full_sqp", 1000.0),
    ("ch6_newton_euler_n20/clarabel/full_sqp", 1000.0),
    ("ch6_lagrangian_n20/riccati/full_sqp", 1000.0),
    ("ch6_lagrangian_n20/clarabel/full_sqp", 1000.0),
]


def fmt(ns):
    us = ns / 1e3
    if us >= 1e4:
        return f"{us / 1e3:.2f} ms"
    if us >= 1:
        return f"{us:.2f} µs"
    return f"{ns:.1f} ns"


def main():
    filters = sys.argv[1:]
    rows = []
    for path in glob.glob(os.path.join(ROOT, "**", "new", "benchmark.json"), recursive=True):
        with open(path) as fh:
            bench = json.load(fh)
        full_id = bench.get("full_id") or bench.get("title")
        if filters and not any(f in full_id for f in filters):
            continue
        with open(os.path.join(os.path.dirname(path), "estimates.json")) as fh:
            est = json.load(fh)
        med = est["median"]
        target = next((t for key, t in TARGETS if key == full_id), None)
        rows.append((full_id, med["point_estimate"], med["confidence_interval"], target))
    rows.sort()
    print("| benchmark | median | 95% CI | target | median / target |")
    print("|---|---:|---:|---:|---:|")
    for full_id, point, ci, target in rows:
        t = f"{target:g} µs" if target else ""
        r = f"{point / 1e3 / target:.2f}" if target else ""
        print(
            f"| {full_id} | {fmt(point)} | {fmt(ci['lower_bound'])} – {fmt(ci['upper_bound'])} | {t} | {r} |"
        )


if __name__ == "__main__":
    main()
