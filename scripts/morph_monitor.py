#!/usr/bin/env python3
"""Print the live morph telemetry of the morphwing SITL vehicle.

    cargo run --release -- serve        # in another terminal
    .venv/bin/python scripts/morph_monitor.py --seconds 10 --png morph.png

Decodes MORPHWING_MORPH_STATE with the generated dialect (mavgen, from
`morphwing dialect --write`). Optional CSV; optional PNG plot if matplotlib
is installed (it is in the test venv, pulled in by MAVProxy).
"""
import argparse
import csv
import time
from pathlib import Path

import morphwing_client as mc  # noqa: E402

FIELDS = ["time_boot_ms", "alpha", "beta", "target_alpha", "target_beta", "airspeed",
          "dihedral_left", "dihedral_right", "incidence_left", "incidence_right",
          "elevator", "rudder", "thrust", "clamped", "guidance_health"]


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=mc.HelpFormatter)
    ap.add_argument("--url", default="udpin:0.0.0.0:14540", help="pymavlink connection")
    ap.add_argument("--seconds", type=float, default=0, help="stop after this long (0: Ctrl-C)")
    ap.add_argument("--csv", type=Path, help="write every sample to this CSV")
    ap.add_argument("--png", type=Path, help="plot alpha/beta and dihedrals to this PNG (matplotlib)")
    a = ap.parse_args()
    mc.load_dialect()
    c = mc.connect(a.url)
    mc.wait_heartbeat(c, 15)
    rows, last = [], 0.0
    t0 = time.monotonic()
    try:
        while not a.seconds or time.monotonic() - t0 < a.seconds:
            m = mc.recv(c, "MORPHWING_MORPH_STATE", 2)
            if m is None:
                continue
            rows.append([getattr(m, f) for f in FIELDS])
            if time.monotonic() - last >= 0.5:
                last = time.monotonic()
                print(f"t={m.time_boot_ms / 1e3:7.2f}s a={m.alpha:+.4f} (tgt {m.target_alpha:+.4f})"
                      f" b={m.beta:+.4f} (tgt {m.target_beta:+.4f}) U={m.airspeed:5.2f}"
                      f" dih L/R={m.dihedral_left:+.3f}/{m.dihedral_right:+.3f}"
                      f" elev={m.elevator:+.3f} rud={m.rudder:+.3f} clamped={m.clamped}")
    except KeyboardInterrupt:
        pass
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(FIELDS)
            w.writerows(rows)
        print("wrote", a.csv)
    if a.png and rows:
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib not installed: no plot (use --csv)")
            return
        t = [r[0] / 1e3 for r in rows]
        col = {f: [r[i] for r in rows] for i, f in enumerate(FIELDS)}
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
        for k in ("alpha", "target_alpha", "beta", "target_beta"):
            ax[0].plot(t, col[k], label=k)
        for k in ("dihedral_left", "dihedral_right", "elevator", "rudder"):
            ax[1].plot(t, col[k], label=k)
        ax[0].set_ylabel("rad"); ax[1].set_ylabel("rad"); ax[1].set_xlabel("sim time, s")
        ax[0].legend(); ax[1].legend()
        fig.savefig(a.png, dpi=100)
        print("wrote", a.png)


if __name__ == "__main__":
    main()
