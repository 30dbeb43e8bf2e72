"""The standard battery of reconstruction benchmark conditions, side by side (not a test).

Runs ``benchmarks/reconstruct.py --methods sequence`` once per condition (two at a time by
default) and prints, per condition, the mean over its cases of the camera-frame and root-relative
MPJPE (mm), the worst case's root-relative error and the wrong-side fraction: the numbers a
change to the method is judged by (docs/methods.md).  Every condition is the whole clips.

    python benchmarks/battery.py [--conditions level,exact,...] [--workers 2] [--out DIR]

``--out DIR`` also keeps each condition's full per-case output as ``DIR/<condition>.txt``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: name -> the arguments of benchmarks/reconstruct.py (besides --methods sequence)
CONDITIONS: dict[str, list[str]] = {
    "level": ["--height-only", "--noise", "2"],
    "exact": ["--noise", "0", "--known-noise"],                 # issue 2: exact 2D, exact lengths
    "lengths": ["--noise", "2"],
    "missing": ["--height-only", "--noise", "2", "--missing", "0.2"],
    "seed1": ["--height-only", "--noise", "2", "--seed", "1"],
    "nocam": ["--height-only", "--noise", "2", "--no-camera"],
    "occlude": ["--height-only", "--noise", "2", "--occlude", "1"],
    "noise5": ["--height-only", "--noise", "5"],
    "down10": ["--height-only", "--noise", "2", "--pitch", "10"],
    "down20": ["--height-only", "--noise", "2", "--pitch", "20"],
    "down30": ["--height-only", "--noise", "2", "--pitch", "30"],
    "fps30": ["--height-only", "--noise", "2", "--every", "4"],
    "asfamc": ["--height-only", "--noise", "2", "--clips", "asfamc"],
    "asfamc_down10": ["--height-only", "--noise", "2", "--pitch", "10", "--clips", "asfamc"],
    "asfamc_down20": ["--height-only", "--noise", "2", "--pitch", "20", "--clips", "asfamc"],
}


def parse_means(text: str) -> dict[str, float]:
    """The ``mean over cases`` line of benchmarks/reconstruct.py's output as {label: value}
    (``MPJPE``, ``rootrel``, ``PA``, ``worst rootrel``, ``side``, ...); {} if it has none."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("mean over cases") and i + 1 < len(lines):
            words = lines[i + 1].split()[1:]             # the method's name first
            out, k = {}, 0
            while k + 1 < len(words):
                if words[k] == "worst":                  # "worst rootrel 108.7"
                    out["worst rootrel"] = float(words[k + 2])
                    k += 3
                    continue
                try:
                    out[words[k]] = float(words[k + 1])
                except ValueError:
                    pass
                k += 2
            return out
    return {}


def run_condition(name: str, out_dir: Path | None) -> tuple[str, dict[str, float], int]:
    cmd = [sys.executable, str(HERE / "reconstruct.py"), "--methods", "sequence", *CONDITIONS[name]]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if out_dir is not None:
        (out_dir / f"{name}.txt").write_text(proc.stdout + proc.stderr)
    return name, parse_means(proc.stdout), proc.returncode


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", default=",".join(CONDITIONS),
                    help=f"comma-separated, of: {', '.join(CONDITIONS)}")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="keep each condition's whole output here")
    args = ap.parse_args(argv)
    names = [c.strip() for c in args.conditions.split(",") if c.strip()]
    unknown = [c for c in names if c not in CONDITIONS]
    if unknown:
        print(f"Error: unknown condition(s) {', '.join(unknown)}; known: {', '.join(CONDITIONS)}", file=sys.stderr)
        return 1
    out_dir = Path(args.out) if args.out else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    print(f"{'condition':<16} {'MPJPE':>7} {'rootrel':>7} {'worst':>7} {'side':>6}", flush=True)
    failed = 0
    with ThreadPoolExecutor(max_workers=max(1, args.workers)) as pool:
        for name, m, rc in pool.map(lambda n: run_condition(n, out_dir), names):
            if rc != 0 or not m:
                failed += 1
                print(f"{name:<16} failed (exit {rc})", flush=True)
                continue
            print(f"{name:<16} {m.get('MPJPE', float('nan')):7.1f} {m.get('rootrel', float('nan')):7.1f} "
                  f"{m.get('worst rootrel', float('nan')):7.1f} {m.get('side', float('nan')):6.3f}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
