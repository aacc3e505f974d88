#!/usr/bin/env python3
"""One image as one process: `dsr render` of Igea and the atrium at 1920x1080, with 1 light (a
directional) and 64 (points, plus the directional), beauty only and `--aov all`, each run as a
fresh process. Prints, per case, the medians over the rounds of the process's wall and CPU time
(user + system, from the kernel's accounting of the child), each stage as `--stats` records it,
and the EXR's size; beside them the start-up alone (`dsr --help`) and the steady-state frame of
the same image in one process and its zip write (shading_bench's BM_Frame and BM_WriteExr: Igea,
2 threads).

  bench/one_shot.py BUILD_DIR [--rounds 3] [--threads 2]
  bench/one_shot.py BUILD_DIR --compression [--rounds 3]   # write time and size per compression and deflate level
  bench/one_shot.py BUILD_DIR --batch [--rounds 3]         # `dsr batch` of 32 cameras of Igea at 1080p

Wall times swing by 2x on a shared machine: read the CPU columns, and compare builds in one run.
"""
import argparse
import json
import math
import os
import pathlib
import resource
import shutil
import statistics
import subprocess
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parent.parent
STAGES = ["load", "bvh", "geometry", "culling", "shading", "write"]
# name or name:deflate level (the default level is 2)
COMPRESSIONS = ["none", "rle", "zips", "zips:1", "zips:4", "zip", "zip:1", "zip:4", "zip:9", "piz", "pxr24", "b44",
                "dwaa"]
LOSSY = {"pxr24", "b44", "dwaa"}


def timed(cmd):
    """Wall seconds and CPU seconds (user + system) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def lights_file(dsr, scene, count, out):
    """`count` point lights at deterministic places in the scene's bounds (range: diagonal / 20),
    and one directional light."""
    info = json.loads(subprocess.run([dsr, "info", str(scene), "--json"], check=True, capture_output=True,
                                     text=True).stdout)
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    diagonal = sum((h - l) ** 2 for l, h in zip(lo, hi)) ** 0.5
    state = 5
    lights = [{"type": "directional", "direction": [-0.4, -1.0, -0.6], "intensity": 3.0}]
    for _ in range(count):
        position = []
        for axis in range(3):
            state = (state * 1664525 + 1013904223) % 2 ** 32
            position.append(lo[axis] + (state >> 8) / 2 ** 24 * (hi[axis] - lo[axis]))
        lights.append({"type": "point", "position": position, "intensity": 1.0, "range": diagonal / 20})
    out.write_text(json.dumps({"lights": lights}))
    return out


def scenes(build, tmp):
    atrium = tmp / "atrium.gltf"
    subprocess.run([build / "dsr-gen", "atrium", "-o", str(atrium), "--seed", "1", "--size", "1"], check=True,
                   stdout=subprocess.DEVNULL)
    return {"Igea": REPO / "scenes/scanned/Igea/Igea.gltf", "atrium": atrium}


def camera(name):
    return ["--camera", "0"] if name == "atrium" else []


def render(dsr, scene, name, lights, aov, threads, tmp, rounds, extra=()):
    rows = []
    for _ in range(rounds):
        stats = tmp / "stats.json"
        cmd = [dsr, "render", str(scene), *camera(name), "--lights", str(lights), "--lights-mode", "replace",
               "--shadows", "none", "--width", "1920", "--height", "1080", "--threads", str(threads), "--quiet",
               "-o", str(tmp / "out.exr"), "--stats", str(stats), *(["--aov", "all"] if aov else []), *extra]
        wall, cpu = timed(cmd)
        s = json.loads(stats.read_text())
        rows.append({"wall": wall, "cpu": cpu, "size": (tmp / "out.exr").stat().st_size,
                     **{k: s["timings_ms"].get(k, 0.0) for k in STAGES},
                     **{"cpu_" + k: s["cpu_ms"].get(k, 0.0) for k in STAGES}})
    return {k: statistics.median(r[k] for r in rows) for k in rows[0]}


def batch(dsr, tmp, rounds):
    """`dsr batch` of 32 cameras around Igea (at 1.2 diagonals from its centre, 40 degrees), 1080p,
    its 64 point lights and the directional, beauty, each round into an empty folder: wall and
    user + system seconds (medians) for --jobs 1 and 2, unshadowed and with ray-traced shadows."""
    scene = REPO / "scenes/scanned/Igea/Igea.gltf"
    info = json.loads(subprocess.run([dsr, "info", str(scene), "--json"], check=True, capture_output=True,
                                     text=True).stdout)
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    diagonal = sum((h - l) ** 2 for l, h in zip(lo, hi)) ** 0.5
    cameras = [{"name": f"c{k:02d}", "target": centre, "yfov_deg": 40,
                "position": [centre[0] + 1.2 * diagonal * math.sin(2 * math.pi * k / 32), centre[1] + 0.2 * diagonal,
                             centre[2] + 1.2 * diagonal * math.cos(2 * math.pi * k / 32)]} for k in range(32)]
    lights = lights_file(dsr, scene, 64, tmp / "batch_lights.json")
    print("| `--jobs` | shadows | wall s | user+sys s | images/s |")
    print("|---:|---|---:|---:|---:|")
    for shadows in ("none", "raytraced"):
        manifest = tmp / f"batch_{shadows}.json"
        manifest.write_text(json.dumps({"jobs": [{
            "scene": str(scene), "output": str(tmp / "batch_out/igea_{camera}.exr"), "cameras": cameras,
            "sizes": ["1920x1080"], "lights": str(lights), "lights-mode": "replace", "shadows": shadows}]}))
        for jobs in (1, 2):
            runs = []
            for _ in range(rounds):
                shutil.rmtree(tmp / "batch_out", ignore_errors=True)
                runs.append(timed([dsr, "batch", str(manifest), "--jobs", str(jobs)]))
            wall = statistics.median(w for w, _ in runs)
            cpu = statistics.median(c for _, c in runs)
            print(f"| {jobs} | {shadows} | {wall:.2f} | {cpu:.1f} | {32 / wall:.1f} |", flush=True)


def steady(build, name):
    """shading_bench's benchmark `name` (2 threads) in steady state: median wall and CPU ms."""
    bench = build / "bench/shading_bench"
    if not bench.exists():
        return None
    out = subprocess.run([bench, f"--benchmark_filter=^{name}$", "--benchmark_format=json",
                          "--benchmark_repetitions=3", "--benchmark_report_aggregates_only=true"],
                         check=True, capture_output=True, text=True).stdout
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            return b["real_time"], b.get("cpu_ms")
    return None


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("build", type=pathlib.Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--compression", action="store_true")
    parser.add_argument("--batch", action="store_true")
    args = parser.parse_args()
    dsr = str(args.build / "dsr")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        if args.batch:
            batch(dsr, tmp, args.rounds)
            return
        found = scenes(args.build, tmp)
        if args.compression:
            print("| scene | layers | compression | write wall ms | write CPU ms | MB |")
            print("|---|---|---|---:|---:|---:|")
            for name, scene in found.items():
                lights = lights_file(dsr, scene, 64, tmp / f"{name}_64.json")
                for aov in (False, True):
                    for c in COMPRESSIONS:
                        kind, _, level = c.partition(":")
                        if aov and kind in LOSSY:
                            continue
                        r = render(dsr, scene, name, lights, aov, args.threads, tmp, args.rounds,
                                   ["--compression", kind, *(["--zip-level", level] if level else [])])
                        print(f"| {name} | {'all' if aov else 'beauty'} | {c} | {r['write']:.0f} | "
                              f"{r['cpu_write']:.0f} | {r['size'] / 1e6:.1f} |", flush=True)
            return
        help_runs = [timed([dsr, "--help"]) for _ in range(args.rounds)]
        print(f"start-up (`dsr --help`): wall {statistics.median(w for w, _ in help_runs) * 1e3:.0f} ms, "
              f"CPU {statistics.median(c for _, c in help_runs) * 1e3:.0f} ms")
        for label, name in (("steady-state frame (BM_Frame/2, Igea, 64 points)", "BM_Frame/2/real_time"),
                            ("steady-state zip write of its beauty (BM_WriteExr, 64 points + directional)",
                             "BM_WriteExr/all:0/zip:1/threads:2/real_time")):
            found_steady = steady(args.build, name)
            if found_steady:
                print(f"{label}: wall {found_steady[0]:.1f} ms, CPU {found_steady[1]:.1f} ms")
        print()
        print("| scene | lights | layers | wall s | CPU s | " + " | ".join(f"{s} ms" for s in STAGES) + " | MB |")
        print("|---|---:|---|---:|---:|" + "---:|" * len(STAGES) + "---:|")
        for name, scene in found.items():
            for count in (0, 64):
                lights = lights_file(dsr, scene, count, tmp / f"{name}_{count}.json")
                for aov in (False, True):
                    r = render(dsr, scene, name, lights, aov, args.threads, tmp, args.rounds)
                    stages = " | ".join(f"{r[s]:.0f}" for s in STAGES)
                    print(f"| {name} | {count + 1} | {'all' if aov else 'beauty'} | {r['wall']:.2f} | "
                          f"{r['cpu']:.2f} | {stages} | {r['size'] / 1e6:.1f} |", flush=True)


if __name__ == "__main__":
    main()
