#!/usr/bin/env python3
"""Mutation testing: proves that the tests catch deliberate bugs in dsr's documented invariants.

  tools/mutate.py [--only ID,ID...] [--list] [--build-dir build-mutate] [--jobs 2]

Each entry of tests/mutations.json names a file, a short pattern that must occur in it exactly
once, its replacement (the bug), and the test programs expected to catch it (optionally narrowed
by a GoogleTest filter). The script copies the committed sources (`git ls-files`, plus uncommitted
edits) into BUILD_DIR/src, configures one Release build there, and for each mutation: applies it,
builds those test programs, runs them, and restores the file. A mutation is caught when a test fails;
a pattern that no longer matches exactly once, or a build that fails, is an error (the list must be
kept up to date when code moves). Prints one line per mutation and a summary; exit 1 unless every
mutation was caught. Slow (a rebuild per mutation): not part of CI; run it before resolving an
issue that touches a guarded invariant. No Debian package does mutation testing for C++.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

root = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--only", help="comma-separated mutation ids")
parser.add_argument("--list", action="store_true", help="print the mutations and exit")
parser.add_argument("--build-dir", default=os.path.join(root, "build-mutate"))
parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
args = parser.parse_args()

with open(os.path.join(root, "tests", "mutations.json")) as f:
    mutations = json.load(f)["mutations"]
ids = [m["id"] for m in mutations]
if len(set(ids)) != len(ids):
    sys.exit("mutate: duplicate ids in tests/mutations.json")
if args.only:
    wanted = args.only.split(",")
    unknown = [w for w in wanted if w not in ids]
    if unknown:
        sys.exit("mutate: no such mutation: " + ", ".join(unknown))
    mutations = [m for m in mutations if m["id"] in wanted]
# Every pattern must match exactly once in the current sources before anything is built.
for m in mutations:
    with open(os.path.join(root, m["file"])) as f:
        count = f.read().count(m["find"])
    if count != 1:
        sys.exit(f"mutate: {m['id']}: the pattern occurs {count} times in {m['file']} (must be once): {m['find']!r}")

if args.list:
    for m in mutations:
        print(f"{m['id']:32s} {m['file']}: {m['why']}")
    sys.exit(0)

src = os.path.join(args.build_dir, "src")
build = os.path.join(args.build_dir, "build")
files = subprocess.run(["git", "ls-files", "-z"], cwd=root, check=True, capture_output=True).stdout.decode().split("\0")
for rel in filter(None, files):
    source, target = os.path.join(root, rel), os.path.join(src, rel)
    if not os.path.isfile(source):
        continue
    os.makedirs(os.path.dirname(target), exist_ok=True)
    if not os.path.exists(target) or open(source, "rb").read() != open(target, "rb").read():
        shutil.copy2(source, target)  # unchanged files keep their time stamps: no needless rebuilds


def touch_later(path):
    """A written file's time stamp set 2 s ahead: a write in the same clock tick as the last build of
    its object would otherwise look up to date to ninja (seen once: a mutation built unmutated)."""
    later = time.time() + 2
    os.utime(path, (later, later))


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


if not os.path.exists(os.path.join(build, "build.ninja")):
    r = run(["cmake", "-S", src, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release", "-DDSR_BUILD_BENCH=OFF"])
    if r.returncode != 0:
        sys.exit("mutate: configure failed\n" + r.stdout + r.stderr)
targets = sorted({t for m in mutations for t in m["tests"]})
r = run(["cmake", "--build", build, "--target", *targets, "--", f"-j{args.jobs}"])
if r.returncode != 0:
    sys.exit("mutate: the unmutated build failed\n" + r.stdout[-4000:])

results = []
for m in mutations:
    path = os.path.join(src, m["file"])
    with open(path) as f:
        original = f.read()
    start = time.time()
    try:
        with open(path, "w") as f:
            f.write(original.replace(m["find"], m["replace"], 1))
        touch_later(path)
        b = run(["cmake", "--build", build, "--target", *m["tests"], "--", f"-j{args.jobs}"])
        if b.returncode != 0:
            outcome, detail = "ERROR", "does not build: " + (b.stdout[-600:] + b.stderr[-600:]).strip().replace("\n", " | ")
        else:
            failed = []
            for test in m["tests"]:
                cmd = [os.path.join(build, "tests", test), "--gtest_brief=1"]
                if m.get("filter"):
                    cmd.append("--gtest_filter=" + m["filter"])
                t = run(cmd, cwd=os.path.join(build, "tests"), timeout=1800)
                if t.returncode != 0:
                    names = [line.split("]", 1)[1].strip().split(",")[0].split(" ")[0] for line in t.stdout.splitlines()
                             if line.startswith("[  FAILED  ]")]
                    names = [n for n in names if n and not n[0].isdigit()]
                    failed += sorted(set(names)) or [f"{test} (exit {t.returncode})"]
            if failed:
                outcome, detail = "caught", "by " + ", ".join(failed[:4]) + (" ..." if len(failed) > 4 else "")
            else:
                outcome, detail = "NOT CAUGHT", "every test of " + ", ".join(m["tests"]) + " passed"
    finally:
        with open(path, "w") as f:
            f.write(original)
        touch_later(path)
    seconds = time.time() - start
    results.append(outcome)
    print(f"{outcome:10s} {m['id']:32s} {seconds:6.0f} s  {detail}", flush=True)

# Leave the scratch build matching the sources, so that the next run rebuilds only what it mutates.
run(["cmake", "--build", build, "--target", *targets, "--", f"-j{args.jobs}"])
caught = results.count("caught")
print(f"\n{caught} of {len(results)} mutations caught"
      + ("" if caught == len(results) else f"; {len(results) - caught} not caught or in error"))
sys.exit(0 if caught == len(results) else 1)
