#!/usr/bin/env python3
"""Time JSBSim's stock c172x, headless, as a reference point for morphwing.

Measures, on this machine:
  * fdm.run() cost at JSBSim's native 120 Hz step (dt = 1/120 s),
  * the same at 1 kHz (dt = 0.001 s),
  * a full trim (simulation/do_simple_trim = 1) from a cruise IC.

All JSBSim output is disabled: the stock c172x.xml carries a CSV <output>
directive, so the aircraft folder is copied to a temporary directory with its
top-level <output> elements removed, and fdm.disable_output() is called as
well. What is timed is pure FDM cost plus one Python call per step.

Usage (after scripts/test.sh has created .venv):
    .venv/bin/python scripts/bench_jsbsim.py [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

try:
    import jsbsim  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - depends on the environment
    sys.stderr.write(
        "error: the 'jsbsim' Python package is not installed in this interpreter "
        f"({sys.executable}).\n"
        "Run scripts/test.sh once (it creates .venv from scripts/requirements-test.txt),\n"
        "then: .venv/bin/python scripts/bench_jsbsim.py\n"
    )
    sys.exit(2)

AIRCRAFT = "c172x"

# Steady cruise initial condition. Order matters to JSBSim's FGInitialCondition:
# position first, then altitude, then the airspeed (so it is kept as calibrated).
CRUISE_IC = {
    "ic/lat-geod-deg": 37.0,
    "ic/long-gc-deg": -122.0,
    "ic/psi-true-deg": 0.0,
    "ic/phi-deg": 0.0,
    "ic/gamma-deg": 0.0,
    "ic/h-sl-ft": 3000.0,
    "ic/vc-kts": 100.0,
}
THROTTLE = 0.7


def machine_info() -> dict:
    fields: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if not line.strip():
                    break  # first processor block is enough
                k, _, v = line.partition(":")
                fields.setdefault(k.strip().lower(), v.strip())
    except OSError:
        pass
    cpu = fields.get("model name") or platform.processor() or platform.machine()
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        usable = os.cpu_count()
    info = {
        "cpu_model": cpu,
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }
    for key, name in (("cpu family", "cpu_family"), ("model", "cpu_model_id"),
                      ("stepping", "cpu_stepping"), ("cpu mhz", "cpu_mhz")):
        if key in fields:
            info[name] = fields[key]
    if "flags" in fields:
        info["hypervisor"] = "hypervisor" in fields["flags"].split()
    return info


def jsbsim_version() -> str:
    v = getattr(jsbsim, "__version__", None)
    return str(v) if v else "unknown"


def root_dir() -> str | None:
    get = getattr(jsbsim, "get_default_root_dir", None)
    return get() if get else None


_AIRCRAFT_DIR: str | None = None
_OUTPUTS_REMOVED = 0


def aircraft_dir_without_outputs() -> str:
    """Copy <root>/aircraft/c172x to a temp dir, minus its <output> directives."""
    global _AIRCRAFT_DIR, _OUTPUTS_REMOVED
    if _AIRCRAFT_DIR is not None:
        return _AIRCRAFT_DIR
    root = root_dir()
    if root is None:
        raise RuntimeError("cannot locate JSBSim's data (jsbsim.get_default_root_dir missing)")
    src = os.path.join(root, "aircraft", AIRCRAFT)
    if not os.path.isfile(os.path.join(src, AIRCRAFT + ".xml")):
        raise RuntimeError(f"{AIRCRAFT}.xml not found under {src}")
    tmp = tempfile.mkdtemp(prefix="bench_jsbsim_")
    dst = os.path.join(tmp, AIRCRAFT)
    shutil.copytree(src, dst)
    path = os.path.join(dst, AIRCRAFT + ".xml")
    tree = ET.parse(path)
    top = tree.getroot()
    outs = top.findall("output")  # direct children only, not FCS components' <output>
    for o in outs:
        top.remove(o)
    _OUTPUTS_REMOVED = len(outs)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    _AIRCRAFT_DIR = tmp
    return tmp


def cleanup() -> None:
    if _AIRCRAFT_DIR is not None:
        shutil.rmtree(_AIRCRAFT_DIR, ignore_errors=True)


def quiet_jsbsim() -> None:
    """Silence JSBSim's banner and console chatter where the binding allows it."""
    try:
        jsbsim.FGJSBBase().debug_lvl = 0
    except Exception:  # noqa: BLE001 - best effort only
        pass


def new_fdm(dt: float):
    fdm = jsbsim.FGFDMExec(root_dir())
    try:
        fdm.set_debug_level(0)
    except Exception:  # noqa: BLE001
        pass
    if hasattr(fdm, "disable_output"):
        fdm.disable_output()
    fdm.set_aircraft_path(aircraft_dir_without_outputs())
    if not fdm.load_model(AIRCRAFT):
        raise RuntimeError(f"JSBSim could not load aircraft {AIRCRAFT!r}")
    fdm.set_dt(dt)
    return fdm


def init_cruise(fdm) -> None:
    """Apply the cruise IC, start the engine and set throttle (not timed)."""
    for k, v in CRUISE_IC.items():
        fdm[k] = v
    if not fdm.run_ic():
        raise RuntimeError("fdm.run_ic() failed")
    fdm["propulsion/set-running"] = -1  # all engines running
    fdm["fcs/throttle-cmd-norm"] = THROTTLE
    fdm["fcs/mixture-cmd-norm"] = 1.0  # c172x also has automatic mixture control


def try_trim(fdm) -> tuple[bool, str]:
    try:
        fdm["simulation/do_simple_trim"] = 1  # 1 = full trim
    except Exception as exc:  # noqa: BLE001 - TrimFailureError and friends
        return False, f"{type(exc).__name__}: {exc}".strip()
    return True, ""


def bench_steps(dt: float, n: int, reps: int, warmup_s: float) -> dict:
    fdm = new_fdm(dt)
    n = max(1, n)
    n_warm = max(1, round(warmup_s / dt))
    times = []
    trimmed_all = True
    sanity = {}
    for _ in range(reps):
        init_cruise(fdm)
        ok, _ = try_trim(fdm)
        trimmed_all &= ok
        run = fdm.run
        for _ in range(n_warm):
            run()
        h0 = fdm["position/h-sl-ft"]
        t0 = time.perf_counter()
        for _ in range(n):
            run()
        t1 = time.perf_counter()
        times.append(t1 - t0)
        sanity = {
            "h_start_ft": round(h0, 1),
            "h_end_ft": round(fdm["position/h-sl-ft"], 1),
            "vc_end_kts": round(fdm["velocities/vc-kts"], 1),
            "vtrue_end_kts": round(fdm["velocities/vtrue-kts"], 1),
            "engine_rpm_end": round(fdm["propulsion/engine/engine-rpm"], 0),
        }
    med = statistics.median(times)
    return {
        "dt_s": dt,
        "steps_per_rep": n,
        "sim_seconds_per_rep": n * dt,
        "reps": reps,
        "wall_s_median": med,
        "wall_s_min": min(times),
        "wall_s_max": max(times),
        "us_per_step": med / n * 1e6,
        "us_per_step_min": min(times) / n * 1e6,
        "realtime_factor": (n * dt) / med,
        "trimmed_before_run": trimmed_all,
        "last_rep_state": sanity,
    }


def bench_trim(reps: int) -> dict:
    fdm = new_fdm(1.0 / 120.0)
    times_ok = []
    failures = []
    for _ in range(reps):
        init_cruise(fdm)
        t0 = time.perf_counter()
        ok, err = try_trim(fdm)
        t1 = time.perf_counter()
        if ok:
            times_ok.append(t1 - t0)
        else:
            failures.append({"ms": (t1 - t0) * 1e3, "error": err})
    out = {
        "reps": reps,
        "succeeded": len(times_ok),
        "failed": len(failures),
        "ms_median": statistics.median(times_ok) * 1e3 if times_ok else None,
        "ms_min": min(times_ok) * 1e3 if times_ok else None,
        "ms_max": max(times_ok) * 1e3 if times_ok else None,
    }
    if failures:
        out["first_failure"] = failures[0]
    if times_ok:
        out["trimmed_state"] = {
            "alpha_deg": round(fdm["aero/alpha-deg"], 3),
            "throttle": round(fdm["fcs/throttle-cmd-norm"], 4),
            "elevator_cmd": round(fdm["fcs/elevator-cmd-norm"], 4),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short run (smoke test, a few seconds)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE")
    ap.add_argument("--steps", type=int,
                    help="fdm.run() calls per repetition, same for both step sizes "
                         "(default 30000; 1000 with --quick)")
    ap.add_argument("--reps", type=int, help="repetitions per step-size measurement")
    ap.add_argument("--trim-reps", type=int, help="number of trims to time")
    args = ap.parse_args(argv)

    steps = args.steps or (1000 if args.quick else 30000)
    reps = args.reps or (3 if args.quick else 7)
    trim_reps = args.trim_reps or (3 if args.quick else 15)
    warm = 0.25 if args.quick else 1.0

    quiet_jsbsim()
    info = machine_info()
    print(f"JSBSim {jsbsim_version()} ({AIRCRAFT}), Python {info['python']}")
    print(f"CPU: {info['cpu_model']}  cores: {info['cores']} (usable {info['usable_cores']})")
    print(f"run: {steps} steps x {reps} reps per step size (median reported), {trim_reps} trims"
          f"{'  [--quick]' if args.quick else ''}")
    sys.stdout.flush()

    try:
        r120 = bench_steps(1.0 / 120.0, steps, reps, warm)
        r1k = bench_steps(0.001, steps, reps, warm)
        trim = bench_trim(trim_reps)
    finally:
        cleanup()

    print()
    print(f"{'case':<18}{'us/step':>9}{'(min)':>8}{'RT factor':>11}{'sim s/rep':>11}"
          f"{'median wall s':>15}")
    for name, r in (("c172x 120 Hz", r120), ("c172x 1 kHz", r1k)):
        print(f"{name:<18}{r['us_per_step']:>9.2f}{r['us_per_step_min']:>8.2f}"
              f"{r['realtime_factor']:>10.0f}x{r['sim_seconds_per_rep']:>11.1f}"
              f"{r['wall_s_median']:>15.4f}")
    if trim["ms_median"] is not None:
        print(f"{'c172x full trim':<18}{trim['ms_median']:>9.2f} ms median"
              f" (min {trim['ms_min']:.2f}, max {trim['ms_max']:.2f};"
              f" {trim['succeeded']}/{trim['reps']} succeeded)")
    else:
        print(f"{'c172x full trim':<18} FAILED in all {trim['reps']} tries")
    if trim["failed"]:
        print(f"  trim failures: {trim['failed']}; first: {trim['first_failure']['error']}")
    for name, r in (("120 Hz", r120), ("1 kHz", r1k)):
        if not r["trimmed_before_run"]:
            print(f"  note: {name} run started from an untrimmed state (trim failed)")
        s = r["last_rep_state"]
        print(f"  {name} last rep: h {s['h_start_ft']} -> {s['h_end_ft']} ft, "
              f"vc {s['vc_end_kts']} kt, rpm {s['engine_rpm_end']:.0f}")

    if args.json:
        doc = {
            "machine": info,
            "jsbsim_version": jsbsim_version(),
            "aircraft": AIRCRAFT,
            "output_directives_removed": _OUTPUTS_REMOVED,
            "quick": bool(args.quick),
            "c172x_120hz": r120,
            "c172x_1khz": r1k,
            "c172x_trim_ms": trim["ms_median"],
            "c172x_trim": trim,
        }
        d = os.path.dirname(os.path.abspath(args.json))
        os.makedirs(d, exist_ok=True)
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
        print(f"\nwrote {args.json}")
    return 0 if trim["succeeded"] else 1


if __name__ == "__main__":
    sys.exit(main())
