#!/usr/bin/env python3
"""A site planner on Zenoh: hears every machine's pile-bridge and prints each one's chosen attack
pose and pile volume. PyPI's eclipse-zenoh, peer mode.

Exit status: 0 once --machines machines have each sent a candidate set with a chosen pose (or at
--seconds when --machines is 0); 1 if they did not by --seconds; 2 a usage error.
"""

import argparse
import json
import sys
import time

import zenoh

EXAMPLES = """examples:
  pile-bridge --machine loader-1 --connect tcp/127.0.0.1:7447 &   # on each machine
  python3 site_planner.py --listen tcp/127.0.0.1:7447            # the planner
  python3 site_planner.py --connect tcp/10.0.0.5:7447 --json --machines 3
"""


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Print every machine's chosen attack pose, from pile-bridge over Zenoh.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--connect", action="append", default=[], help="a Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--listen", action="append", default=[], help="a Zenoh endpoint to listen on (repeatable)")
    p.add_argument("--multicast", action="store_true", help="find peers by multicast scouting")
    p.add_argument("--machines", type=int, default=0, help="exit once this many machines have a chosen pose")
    p.add_argument("--seconds", type=float, default=60.0, help="give up after this long (default 60)")
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    return p.parse_args(argv)


def main(argv):
    a = parse_args(argv)
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("connect/endpoints", json.dumps(a.connect))
    cfg.insert_json5("listen/endpoints", json.dumps(a.listen))
    cfg.insert_json5("scouting/multicast/enabled", "true" if a.multicast else "false")
    chosen = {}
    volumes = {}
    with zenoh.open(cfg) as session:
        sub = session.declare_subscriber("pilepose/*/candidates")
        vol = session.declare_subscriber("pilepose/*/volume")
        if not a.json:
            print("listening for pilepose/*/candidates", file=sys.stderr, flush=True)
        deadline = time.monotonic() + a.seconds
        while time.monotonic() < deadline:
            while (s := vol.try_recv()) is not None:
                v = json.loads(s.payload.to_bytes())
                volumes[v["machine"]] = v["pile_volume_m3"]
            s = sub.try_recv()
            if s is None:
                time.sleep(0.02)
                continue
            c = json.loads(s.payload.to_bytes())
            m = c["machine"]
            if c["chosen"] is None:
                continue
            k = c["candidates"][c["chosen"]]
            chosen[m] = k
            line = {"machine": m, "key": str(s.key_expr), "sweep_id": c["sweep_id"], "chosen": k,
                    "pile_volume_m3": volumes.get(m)}
            if a.json:
                print(json.dumps(line), flush=True)
            else:
                print(f"{m} sweep {c['sweep_id']}: attack at ({k['x']:.2f}, {k['y']:.2f}) "
                      f"heading {k['heading_deg']:.1f}° score {k['score']:.3f}", flush=True)
            if a.machines and len(chosen) >= a.machines:
                return 0
    return 0 if a.machines == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
