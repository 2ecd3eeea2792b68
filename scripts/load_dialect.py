#!/usr/bin/env python3
"""Generate the pymavlink morphwing dialect and show how to use it.

    .venv/bin/python scripts/load_dialect.py --out out/dialect

runs `morphwing dialect --write OUT` (morphwing.xml + common/standard/
minimal.xml), then `mavgen --lang=Python3 --wire-protocol=2.0` into
OUT/morphwing.py. In your own code:

    import os; os.environ["MAVLINK20"] = "1"          # before pymavlink
    import morphwing_client as mc                      # scripts/ on sys.path
    mc.load_dialect(Path("out/dialect/morphwing.py"))  # installs into mavutil
    c = mc.connect("udpin:0.0.0.0:14540")
    m = c.recv_match(type="MORPHWING_MORPH_STATE", blocking=True)

With --listen it connects and prints a few decoded morph messages.
MAVSDK: `morphwing dialect --standalone` gives one file without <include>
for MavlinkDirect.load_custom_xml.
"""
import argparse
from pathlib import Path

import morphwing_client as mc  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=mc.HelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/dialect"), help="output folder")
    ap.add_argument("--binary", type=Path, help="morphwing binary (default: $MORPHWING_BIN or target/)")
    ap.add_argument("--listen", metavar="URL", help="then decode from this connection, e.g. udpin:0.0.0.0:14540")
    a = ap.parse_args()
    path = mc.generate_dialect(a.out, a.binary)
    mod = mc.load_dialect(path)
    print(f"generated {path}: MORPHWING_MORPH_STATE id {mod.MAVLINK_MSG_ID_MORPHWING_MORPH_STATE},"
          f" MAV_CMD_MORPHWING_STEP {mod.MAV_CMD_MORPHWING_STEP}")
    if a.listen:
        c = mc.connect(a.listen)
        mc.wait_heartbeat(c, 15)
        for _ in range(3):
            print(mc.recv(c, "MORPHWING_MORPH_STATE", 5))


if __name__ == "__main__":
    main()
