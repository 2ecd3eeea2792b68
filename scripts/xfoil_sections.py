#!/usr/bin/env python3
"""Generate the attached-flow XFOIL polars of the flapped NACA 0012 sections.

The flight model fuses these polars with the full-range Sheldahl-Klimas /
Critzos tables and a bent-flat-plate post-stall model
(`src/aero/fused.rs`); this script only runs XFOIL and records what it did.
Its output is checked in (`src/aero/data/naca0012_flap40_re250k_xfoil.csv`),
so neither the build nor CI needs XFOIL.

    python3 scripts/xfoil_sections.py                      # the checked-in file
    python3 scripts/xfoil_sections.py --deltas 0,10 --out /tmp/check.csv

XFOIL 6.99 (Debian package `xfoil`): the Debian build traps floating-point
exceptions in its plot calls when graphics are switched off (PLOP G), so it
runs with graphics on against a virtual display (`xvfb-run`, package
`xvfb`) unless DISPLAY is set. Nothing is drawn that the script reads.

Per deflection: NACA 0012 (XFOIL's own generator), PPAR N panels, GDES FLAP
at the hinge (x/c, y/c = 0) by delta (positive = trailing edge down, XFOIL's
convention and the model's), PANE, viscous at Re with Ncrit, free
transition, ITER iterations, and two sweeps from alpha = 0 outwards (up and
down) so that every point starts from a converged neighbour. Points XFOIL
does not converge are not in its polar and not in the file.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "src" / "aero" / "data" / "naca0012_flap40_re250k_xfoil.csv"


def parse_deltas(text: str) -> list[float]:
    """`0,5,10` or `0:2.5:50` (start:step:stop, inclusive)."""
    if ":" in text:
        start, step, stop = (float(x) for x in text.split(":"))
        n = int(round((stop - start) / step))
        return [round(start + i * step, 6) for i in range(n + 1)]
    return [float(x) for x in text.split(",") if x.strip()]


SWEEP_TIMEOUT_S = 120  # a sweep takes 2-4 s; XFOIL can spin on a hopeless point


def xfoil_command() -> list[str]:
    """XFOIL under coreutils `timeout` (which kills XFOIL itself, so that
    the virtual display exits with it), on a virtual display unless DISPLAY
    is set."""
    exe = shutil.which("xfoil")
    if exe is None:
        sys.exit("xfoil not found: apt-get install xfoil xvfb")
    cmd = ["timeout", str(SWEEP_TIMEOUT_S), exe]
    if os.environ.get("DISPLAY"):
        return cmd
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        sys.exit("no DISPLAY and no xvfb-run: apt-get install xvfb (see the module doc)")
    return [xvfb, "-a"] + cmd


def xfoil_version() -> str:
    out = subprocess.run(
        xfoil_command(), input="QUIT\n", capture_output=True, text=True, timeout=60
    ).stdout
    for line in out.splitlines():
        if "XFOIL Version" in line:
            return line.strip()
    return "unknown"


def sweep(
    args: argparse.Namespace, delta: float, start: float, end: float
) -> list[tuple[float, float, float, float]]:
    """One XFOIL sweep from alpha `start` to `end` (deg) at flap `delta` (deg)."""
    step = args.step if end > start else -args.step
    with tempfile.TemporaryDirectory() as tmp:
        polar = pathlib.Path(tmp) / "polar.txt"
        flap = f"GDES\nFLAP\n{args.hinge}\n0\n{delta}\nX\n\n" if delta != 0.0 else ""
        # VPAR XTR prompts for the top, then the bottom trip x/c.
        trip = f"XTR\n{args.xtr}\n{args.xtr}\n" if args.xtr < 1.0 else ""
        script = (
            f"NACA 0012\nPPAR\nN {args.panels}\n\n\n{flap}PANE\n"
            f"OPER\nVISC {args.re}\nVPAR\nN {args.ncrit}\n{trip}\nITER {args.iter}\n"
            f"PACC\n{polar}\n\nASEQ {start} {end} {step}\nPACC\n\nQUIT\n"
        )
        try:
            subprocess.run(
                xfoil_command(),
                input=script,
                capture_output=True,
                text=True,
                timeout=SWEEP_TIMEOUT_S + 60,
                cwd=tmp,
            )
        except subprocess.TimeoutExpired:
            pass  # what XFOIL wrote to its polar before it hung is kept
        rows = []
        if polar.exists():
            started = False
            for line in polar.read_text().splitlines():
                if line.strip().startswith("------"):
                    started = True
                    continue
                if started and line.strip():
                    a, cl, cd, _cdp, cm = (float(x) for x in line.split()[:5])
                    rows.append((a, cl, cd, cm))
        return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=pathlib.Path, default=DEFAULT_OUT)
    p.add_argument("--re", type=float, default=2.5e5, help="Reynolds number (tail chord 0.15 m at 25 m/s: 2.57e5)")
    p.add_argument("--ncrit", type=float, default=9.0, help="e^N transition amplification (9: a clean wind tunnel)")
    p.add_argument("--xtr", type=float, default=1.0,
                   help="transition forced at this x/c on both surfaces (XTR); 1 = free transition")
    p.add_argument("--panels", type=int, default=160)
    p.add_argument("--iter", type=int, default=300)
    p.add_argument("--hinge", type=float, default=0.6, help="hinge x/c (1 - cf/c)")
    p.add_argument("--deltas", default="0:2.5:50", help="flap deflections, deg (TE down > 0)")
    p.add_argument("--alpha-max", type=float, default=25.0, help="sweep to +- this alpha, deg")
    p.add_argument("--restarts", default="-5,-10,-15,5,10,15", help="extra sweep starts, deg")
    p.add_argument("--step", type=float, default=0.25, help="alpha step, deg")
    p.add_argument("--cross", default="",
                   help="extra sweep starts on the other side of 0, run through it outwards where the "
                        "sweep from 0 lost convergence, deg (e.g. -3,3); default none")
    args = p.parse_args()

    deltas = parse_deltas(args.deltas)
    version = xfoil_version()
    # From 0 outwards; where that sweep loses convergence early (the flap's
    # separated side at large deflection), restarted from every `--restarts`
    # angle on that side, outwards and back towards 0. The first sweep's
    # points win, then the restarts' in the order given.
    starts = parse_deltas(args.restarts)
    expected = int(round(args.alpha_max / args.step)) + 1
    results: dict[tuple[float, float, float], list[tuple[float, float, float, float]]] = {}

    def run(jobs: list[tuple[float, float, float]]) -> None:
        with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
            futures = {pool.submit(sweep, args, *job): job for job in jobs}
            for n, fut in enumerate(concurrent.futures.as_completed(futures), 1):
                job = futures[fut]
                results[job] = fut.result()
                print(f"[{n}/{len(jobs)}] delta {job[0]:+.1f} deg, {job[1]:+.0f} -> {job[2]:+.0f} deg: "
                      f"{len(results[job])} converged points", file=sys.stderr)

    first = [(d, 0.0, e) for d in deltas for e in (args.alpha_max, -args.alpha_max)]
    run(first)
    restarts = []
    for d, _, e in first:
        if len(results[(d, 0.0, e)]) < 0.9 * expected:
            for s0 in starts:
                if (s0 > 0) == (e > 0):
                    restarts += [(d, s0, e), (d, s0, 0.0)]
            for s0 in parse_deltas(args.cross) if args.cross else []:
                if (s0 > 0) != (e > 0):
                    restarts.append((d, s0, e))
    if restarts:
        print(f"restarting {len(restarts)} sweeps", file=sys.stderr)
        run(restarts)
    jobs = first + restarts

    lines = [
        "# XFOIL attached-flow polars of NACA 0012 with a plain trailing-edge flap.",
        f"# generator: scripts/xfoil_sections.py, {datetime.date.today().isoformat()}",
        "# command: python3 scripts/xfoil_sections.py " + " ".join(sys.argv[1:]),
        f"# xfoil: {version} (Debian package xfoil), graphics on a virtual display",
        f"# airfoil: NACA 0012 (XFOIL NACA generator), PPAR N {args.panels}, then PANE after the flap",
        f"# flap: GDES FLAP hinge x/c {args.hinge}, y/c 0 (cf/c {1 - args.hinge:.2f}), delta > 0 trailing edge down",
        f"# viscous: Re {args.re:.4g}, Mach 0, Ncrit {args.ncrit:g}, "
        + ("free transition" if args.xtr >= 1.0 else f"transition forced at x/c {args.xtr:g} (VPAR XTR)")
        + f", ITER {args.iter}",
        f"# xtr: {args.xtr:g}",
        f"# sweeps: ASEQ from 0 to +-{args.alpha_max:g} deg in {args.step:g} deg steps per delta, "
        f"restarted at {args.restarts} deg outwards and back to 0"
        + (f" and at {args.cross} deg through 0 outwards" if args.cross else "")
        + " (first sweep's point wins); "
        "unconverged points omitted",
        f"# chord_ratio: {1 - args.hinge:.4g}",
        f"# reynolds: {args.re:.6g}",
        "# columns: delta_deg, alpha_deg, cl, cd, cm (quarter chord of the undeflected chord, nose up)",
        "delta_deg,alpha_deg,cl,cd,cm",
    ]
    for d in deltas:
        seen: set[float] = set()
        rows = []
        for job in jobs:
            if job[0] != d:
                continue
            for a, cl, cd, cm in results[job]:
                if a not in seen:
                    seen.add(a)
                    rows.append((a, cl, cd, cm))
        for a, cl, cd, cm in sorted(rows):
            lines.append(f"{d:g},{a:g},{cl:.4f},{cd:.5f},{cm:.4f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
