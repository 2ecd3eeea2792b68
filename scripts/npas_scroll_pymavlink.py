#!/usr/bin/env python3
"""Fly an NPAS multiaxis scroll on the morphwing SITL vehicle with pymavlink.

Start the vehicle first:   cargo run --release -- serve
then:                      .venv/bin/python scripts/npas_scroll_pymavlink.py

The vehicle is first restarted in level trim (MAV_CMD_MORPHWING_RESET;
--no-reset flies from wherever it is), so every run flies the same scroll:
HOLD is an open-loop level trim, and after a maneuver the vehicle drifts
into a slow spiral. The targets are relative to the flight path the
vehicle freezes at OFFBOARD entry, which fly_profile reads from it.
The scroll is alpha = A sin(wt), beta = B cos(wt) with a smooth ramp-in,
streamed as SET_ATTITUDE_TARGET (type_mask 7) at 20 Hz; the vehicle enters
OFFBOARD after the first setpoints, and goes back to HOLD at the end. All
times are simulation time from the vehicle's telemetry, so the same call
flies the same scroll against `serve --speedup K`, K times faster. The
achieved (alpha, beta) come from MORPHWING_MORPH_STATE (the dialect is
generated on the fly with mavgen from `morphwing dialect --write`).
"""
import argparse
import sys
from pathlib import Path

import morphwing_client as mc
from morphwing_client import mavlink  # noqa: E402  (sets MAVLINK20=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=mc.HelpFormatter)
    ap.add_argument("--url", default="udpin:0.0.0.0:14540",
                    help="pymavlink connection (the API link)")
    ap.add_argument("--alpha", type=float, default=0.1, help="alpha amplitude, rad")
    ap.add_argument("--beta", type=float, default=0.2, help="beta amplitude, rad")
    ap.add_argument("--period", type=float, default=15.0, help="scroll period, s")
    ap.add_argument("--ramp", type=float, default=3.0, help="ramp-in time, s")
    ap.add_argument("--duration", type=float, default=20.0, help="flight time (simulation), s")
    ap.add_argument("--csv", type=Path, help="write the samples to this CSV file")
    ap.add_argument("--no-reset", action="store_true",
                    help="fly from the current state instead of a fresh level trim")
    a = ap.parse_args()

    mc.load_dialect()
    c = mc.connect(a.url)
    hb = mc.wait_heartbeat(c, 15)
    print(f"vehicle {c.target_system}: custom_mode {hb.custom_mode}")
    speedup = mc.vehicle_speedup(c)
    if speedup != 1.0:
        # K times the telemetry too: keep only what the scroll reads (the
        # morph state, and ATTITUDE at 10 Hz), or this loop falls behind.
        mc.only_streams(c, {mc.MORPH_STATE_ID: 20, mavlink.MAVLINK_MSG_ID_ATTITUDE: 10})
        print(f"vehicle runs at {speedup:g}x real time: streams other than"
              " the morph state and ATTITUDE (10 Hz) turned off")
    if not a.no_reset:
        nan = float("nan")  # the serve defaults (trim airspeed, alpha, beta, roll)
        ack = mc.command_long(c, mc.MAV_CMD_MORPHWING_RESET, nan, nan, nan, nan)
        if ack is None or ack.result != 0:
            sys.exit(f"MORPHWING_RESET refused ({ack}); try --no-reset")
        print("vehicle restarted in level trim (HOLD)")
    path = mc.flight_path(c)
    if path is not None:
        print(f"flight path: heading {path[0]:+.3f} rad, climb {path[1]:+.3f} rad")
    last = [-1.0]

    def show(s):
        if s.t - last[0] >= 1.0:
            last[0] = s.t
            print(f"t={s.t:5.1f}s  target a={s.target_alpha:+.3f} b={s.target_beta:+.3f}"
                  f"  achieved a={s.alpha:+.3f} b={s.beta:+.3f}  clamped={s.clamped}")

    prof = lambda t: mc.scroll_target(t, a.alpha, a.beta, a.period, a.ramp)
    samples, ack = mc.fly_profile(c, prof, a.duration, on_sample=show, speedup=speedup)
    print("OFFBOARD:", "accepted" if ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED else f"refused ({ack})")
    if len(samples) > 1 and samples[-1].wall > samples[0].wall:
        flown = samples[-1].sim - samples[0].sim
        wall = samples[-1].wall - samples[0].wall
        # Below the vehicle's --speedup when the stall guard held it for
        # this client (descheduled, or slower than the stream it asked for).
        print(f"flew {flown:.1f} s of simulation in {wall:.2f} s of wall clock"
              f" ({flown / wall:.1f}x)")
    e = mc.tracking_errors(samples, skip=1.0)
    if e:
        print(f"tracking error (rad): alpha max {e['alpha_max']:.4f} rms {e['alpha_rms']:.4f},"
              f" beta max {e['beta_max']:.4f} rms {e['beta_rms']:.4f} ({e['n']} samples)")
    if a.csv:
        mc.write_csv(a.csv, samples)
        print("wrote", a.csv)


if __name__ == "__main__":
    main()
