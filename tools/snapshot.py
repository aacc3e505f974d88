#!/usr/bin/env python3
"""Fingerprints of everything dsr writes, for a change that must not change behaviour: renders
every scene of the repository (and of $DSR_SCENES, when set) small, under variants that reach
every pass (spp and filters, transparency modes, transparent shadows, reversed-Z, G-buffer
formats, double precision, tile sizes), and validates each; prints one line per job with the
SHA-256 of the EXR, of its pixels and header less the settings record (`pixels`), of the stats
JSON less its timings, and of the validate report less its CPU times. Two snapshots of the same tree are identical; `diff` two of them across a refactor.

  tools/snapshot.py DSR_BINARY OUT.txt [--jobs 2] [--ignore-counters a,b]

--ignore-counters leaves those stats counters out (a change that adds counters compares the rest)."""
import argparse
import concurrent.futures
import hashlib
import json
import os
import pathlib
import re
import subprocess
import tempfile

REPO = pathlib.Path(__file__).resolve().parent.parent
SIZE = ["--width", "64", "--height", "36", "--threads", "2"]
VARIANTS = {
    "base": ["--aov", "all"],
    "spp4-gaussian": ["--spp", "4", "--filter", "gaussian", "--aov", "all"],
    "spp16-bh": ["--spp", "16", "--filter", "blackman-harris"],
    "sorted": ["--transparency", "sorted-by-object", "--aov", "all"],
    "klayers-transmittance": ["--transparency", "k-layers=2", "--transparent-shadows", "transmittance", "--aov",
                              "all"],
    "reversed-z": ["--reversed-z", "--aov", "all"],
    "formats": ["--gbuffer-normals", "oct16", "--gbuffer-position", "depth", "--aov", "all"],
    "double-nocull": ["--precision", "double", "--culling", "none", "--light-threshold", "0"],
    "tiles": ["--raster-tile", "8", "--tile-size", "8", "--aov", "Z,N,id,coverage"],
}
VALIDATE_VARIANTS = {"validate": [], "validate-reversed-z": ["--reversed-z"]}


def scenes():
    roots = [REPO / "scenes"] + ([pathlib.Path(os.environ["DSR_SCENES"])] if "DSR_SCENES" in os.environ else [])
    seen, out = set(), []
    for root in roots:
        for path in sorted(root.rglob("*.gl*")):
            if path.suffix in (".gltf", ".glb") and path.name not in seen:
                seen.add(path.name)
                out.append(path)
    return out


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


IGNORED = set()
# Scanlines per chunk of each OpenEXR compression (OpenEXR's ImfCompression.h), by its header code.
LINES_PER_CHUNK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256}


def exr_pixels(data: bytes) -> bytes:
    """A scanline EXR's header attributes other than the dsr:settings/dsr:inputs records, and its
    chunks (without the offset table, whose offsets move with the header): what the image is, for
    a change that only rewrites how settings are recorded."""
    at, kept, attrs = 8, [], {}
    while data[at] != 0:
        name_end = data.index(0, at)
        type_end = data.index(0, name_end + 1)
        size = int.from_bytes(data[type_end + 1:type_end + 5], "little")
        name, value = data[at:name_end], data[type_end + 5:type_end + 5 + size]
        attrs[name] = value
        if name not in (b"dsr:settings", b"dsr:inputs"):
            kept.append(data[at:type_end + 5 + size])
        at = type_end + 5 + size
    window = [int.from_bytes(attrs[b"dataWindow"][i:i + 4], "little", signed=True) for i in range(0, 16, 4)]
    chunks = -(-(window[3] - window[1] + 1) // LINES_PER_CHUNK[attrs[b"compression"][0]])
    return b"".join(kept) + data[at + 1 + 8 * chunks:]


def untimed_stats(text: str) -> bytes:
    stats = json.loads(text)
    stats.pop("timings_ms", None)
    stats.pop("cpu_ms", None)
    stats["counters"] = {k: v for k, v in stats.get("counters", {}).items()
                         if not k.endswith("_ms") and k not in IGNORED}
    return json.dumps(stats, sort_keys=True).encode()


def job(dsr, scene, name, args):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        if name.startswith("validate"):
            run = subprocess.run([dsr, "validate", str(scene), *SIZE, *args, "--report", str(tmp / "r.json")],
                                 capture_output=True)
            report = (tmp / "r.json").read_bytes() if (tmp / "r.json").exists() else b""
            text = re.sub(rb"CPU:.*", b"", run.stdout)
            if report:  # less its CPU times and their ratio
                report = json.loads(report)
                report = json.dumps({k: v for k, v in report.items() if not k.endswith("_ms") and
                                     k != "ray_over_raster"}, sort_keys=True).encode()
            return f"{scene.name} {name} rc={run.returncode} out={sha(text)} report={sha(report)}"
        run = subprocess.run([dsr, "render", str(scene), *SIZE, *args, "-o", str(tmp / "o.exr"), "--stats",
                              str(tmp / "s.json"), "--quiet"], capture_output=True)
        exr = pixels = "-"
        if (tmp / "o.exr").exists():
            data = (tmp / "o.exr").read_bytes()
            exr, pixels = sha(data), sha(exr_pixels(data))
        stats = sha(untimed_stats((tmp / "s.json").read_text())) if (tmp / "s.json").exists() else "-"
        return f"{scene.name} {name} rc={run.returncode} exr={exr} pixels={pixels} stats={stats} stderr={sha(run.stderr)}"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dsr")
    parser.add_argument("out")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--ignore-counters", default="")
    args = parser.parse_args()
    IGNORED.update(filter(None, args.ignore_counters.split(",")))
    work = [(s, n, a) for s in scenes() for n, a in {**VARIANTS, **VALIDATE_VARIANTS}.items()]
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        lines = list(pool.map(lambda w: job(args.dsr, *w), work))
    pathlib.Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"{len(lines)} jobs -> {args.out}")


if __name__ == "__main__":
    main()
