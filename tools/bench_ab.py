#!/usr/bin/env python3
"""A/B of benchmark binaries on a shared machine: runs the binaries in turn, ROUNDS times, each
with three repetitions, and prints for every benchmark and binary the median, minimum and maximum
of each counter over all repetitions. Alternating binaries in the same minutes is what makes
their numbers comparable when the machine's load swings by 2x.

  tools/bench_ab.py ROUNDS FILTER BINARY... [--counters cpu_ms,cull_share]

The benchmarks read the repository's scenes/ (and $DSR_SCENES, when set, for more)."""
import argparse
import collections
import json
import os
import statistics
import subprocess

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("rounds", type=int)
parser.add_argument("filter", help="--benchmark_filter regex")
parser.add_argument("binaries", nargs="+")
parser.add_argument("--counters", default="cpu_ms", help="comma-separated counters to report (real_ms always)")
args = parser.parse_args()

env = dict(os.environ)
counters = args.counters.split(",")
samples = collections.defaultdict(lambda: collections.defaultdict(list))  # (benchmark, binary) -> counter -> values
order = []
for _ in range(args.rounds):
    for binary in args.binaries:
        out = subprocess.run([binary, "--benchmark_filter=" + args.filter, "--benchmark_min_time=0.2",
                              "--benchmark_repetitions=3", "--benchmark_format=json"],
                             capture_output=True, text=True, env=env, check=True).stdout
        for bm in json.loads(out)["benchmarks"]:
            if bm.get("run_type") != "iteration":
                continue
            if bm["run_name"] not in order:
                order.append(bm["run_name"])
            values = samples[(bm["run_name"], binary)]
            values["real_ms"].append(bm["real_time"])
            for counter in counters:
                if counter in bm:
                    values[counter].append(bm[counter])
for name in order:
    print(name)
    for binary in args.binaries:
        stats = " ".join(f"{k} {statistics.median(v):.4g} [{min(v):.4g}, {max(v):.4g}]"
                         for k, v in samples[(name, binary)].items())
        print(f"  {os.path.basename(binary):<24} {stats}")
