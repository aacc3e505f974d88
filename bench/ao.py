#!/usr/bin/env python3
"""Ambient occlusion at 1080p: each technique's `ao` stage CPU time at 1920x1080 on one thread
(median of the rounds, per pixel), and for the rays the part of it inside Embree's occlusion calls
(`ao_trace_thread_ms`), on the room (radius 1, its camera 0) and Igea (radius a tenth of its
bounds' diagonal, auto-framed). Their error against 512 rays is bench/time_vs_error's.

  bench/ao.py BUILD_DIR [--rounds 3]
"""
import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile

REPO = pathlib.Path(__file__).resolve().parent.parent
PRESETS = ["low", "medium", "high", "ultra"]


def render(dsr, scene, extra, width, height, tmp, threads):
    stats = tmp / "stats.json"
    subprocess.run([dsr, "render", str(scene), *extra, "--width", str(width), "--height", str(height), "--threads",
                    str(threads), "--shadows", "none", "--quiet", "-o", str(tmp / "out.exr"), "--stats", str(stats)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads(stats.read_text())


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("build", type=pathlib.Path)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    dsr = str(args.build / "dsr")
    igea = REPO / "scenes/scanned/Igea/Igea.gltf"
    info = json.loads(subprocess.run([dsr, "info", str(igea), "--json"], check=True, capture_output=True,
                                     text=True).stdout)
    lo, hi = info["bounds"]["min"], info["bounds"]["max"]
    igea_radius = sum((h - l) ** 2 for l, h in zip(lo, hi)) ** 0.5 / 10
    scenes = {"room": (REPO / "scenes/default/room.gltf", ["--camera", "0"], ["--ao-radius", "1"]),
              "Igea": (igea, [], ["--ao-radius", f"{igea_radius:.4g}"])}
    print("| scene | technique | ao CPU ms (1080p, 1 thread) | ns/pixel | of which Embree ms |")
    print("|---|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        for name, (scene, view, radius) in scenes.items():
            cases = [(f"gtao {p}", ["--ao", "gtao", "--gtao-quality", p]) for p in PRESETS]
            cases.append(("hbao", ["--ao", "hbao"]))
            cases.append(("hbao, bilateral blur", ["--ao", "hbao", "--ao-blur", "bilateral"]))
            cases.append(("hbao 2008 (30°)", ["--ao", "hbao-2008"]))
            cases.append(("hbao 2008 (0°)", ["--ao", "hbao-2008", "--hbao-2008-angle-bias", "0"]))
            cases.append(("ssao (Crytek)", ["--ao", "ssao"]))
            cases.append(("ssao (Crytek), bilateral blur", ["--ao", "ssao", "--ao-blur", "bilateral"]))
            for method in ("gtao", "hbao", "ssao"):
                label = "gtao high" if method == "gtao" else "ssao (Crytek)" if method == "ssao" else method
                cases.append((f"{label}, half resolution", ["--ao", method, "--ao-resolution", "half"]))
            cases.append(("raytraced, 16 rays", ["--ao", "raytraced", "--ao-samples", "16"]))
            for label, ao in cases:
                # Crytek's kernel is in texture coordinates: it takes no radius.
                timed = view + ao + ([] if ao[1] == "ssao" else radius)
                runs = [render(dsr, scene, timed, 1920, 1080, tmp, 1) for _ in range(args.rounds)]
                cpu = statistics.median(r["cpu_ms"]["ao"] for r in runs)
                row = f"| {name} | {label} | {cpu:.0f} | {cpu * 1e6 / (1920 * 1080):.0f} |"
                if ao[1] == "raytraced":
                    row += f" {statistics.median(r['counters']['ao_trace_thread_ms'] for r in runs):.0f}"
                print(row + " |", flush=True)


if __name__ == "__main__":
    main()
