#!/usr/bin/env python3
"""A machine planner on pilepose's iceoryx2 services, through iceoryx2's official Python binding.

It plays the part of the loader's own software: it publishes the machine's pose (as its
localisation would), subscribes to the daemon's candidates and status, prints the chosen attack
pose at every sweep, and drives the machine towards it: straight at the point STANDOFF metres
before the chosen pose, turning to its heading on the way, and stops there.

Against `pileposed run --sim --follow-poses` the simulated scanner rides where this script says,
so the daemon scores the pile from wherever the drive has brought the machine.

Exit status: 0 the machine reached the chosen pose's standoff and held it for --hold sweeps;
1 it did not before --seconds (no daemon, no pile, no choice); 2 a usage error.
"""

import argparse
import ctypes
import json
import math
import sys
import time

import iceoryx2 as iox2

import pilepose_shm as shm

EXAMPLES = """examples:
  pileposed run --sim --follow-poses &          # the daemon on a simulated scanner it does not drive
  python3 planner.py                            # drive to the chosen pose, print each sweep's choice
  python3 planner.py --json --seconds 60 > drive.jsonl
  python3 planner.py --no-drive                 # only watch: publish a standing pose, print choices
"""


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="Drive a machine towards pilepose's chosen attack pose over iceoryx2.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--prefix", default="iox2_", help="iceoryx2 prefix of the daemon (default iox2_)")
    p.add_argument(
        "--start",
        default="0,0,0",
        help="the machine's first pose X,Y,HEADING_DEG in the world (default 0,0,0)",
    )
    p.add_argument("--speed", type=float, default=1.0, help="driving speed, m/s (default 1)")
    p.add_argument("--turn-rate", type=float, default=20.0, help="turning rate, deg/s (default 20)")
    p.add_argument(
        "--standoff",
        type=float,
        default=4.0,
        help="stop this far before the chosen pose, along its heading, m (default 4)",
    )
    p.add_argument("--hold", type=int, default=2, help="sweeps to stand at the goal before exiting (default 2)")
    p.add_argument("--rate", type=float, default=50.0, help="poses published per second (default 50)")
    p.add_argument("--seconds", type=float, default=120.0, help="give up after this long (default 120)")
    p.add_argument("--no-drive", action="store_true", help="stand still: only publish the start pose and print")
    p.add_argument("--json", action="store_true", help="one JSON object per line, for scripts")
    a = p.parse_args(argv)
    try:
        x, y, h = (float(v) for v in a.start.split(","))
    except ValueError:
        p.error(f"--start {a.start!r}: expected X,Y,HEADING_DEG")
    a.start = (x, y, math.radians(h))
    if a.speed <= 0 or a.rate <= 0 or a.turn_rate <= 0:
        p.error("--speed, --rate and --turn-rate must be positive")
    return a


def monotonic_ns():
    """CLOCK_MONOTONIC, the clock of every *_ns field."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def open_service(node, name, payload):
    """Opens a service with the QoS the daemon uses (shm_types::open), creating it if first."""
    q = shm.QOS[name]
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .max_publishers(q["max_publishers"])
        .max_subscribers(q["max_subscribers"])
        .history_size(q["history_size"])
        .subscriber_max_buffer_size(q["subscriber_max_buffer_size"])
        .enable_safe_overflow(q["enable_safe_overflow"])
        .open_or_create()
    )


def flag_names(flags):
    return [n for n, v in vars(shm.candidate_flags).items() if not n.startswith("_") and flags & v]


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class Machine:
    """The machine's pose, driven towards a goal at a fixed speed and turning rate."""

    def __init__(self, start):
        self.x, self.y, self.heading = start
        self.goal = None

    def step(self, dt, speed, turn_rate):
        if self.goal is None:
            return
        gx, gy, gh = self.goal
        dx, dy = gx - self.x, gy - self.y
        d = math.hypot(dx, dy)
        move = min(d, speed * dt)
        if d > 1e-9:
            self.x += dx / d * move
            self.y += dy / d * move
        # Turn towards the goal's heading, never faster than the turning rate.
        turn = wrap(gh - self.heading)
        self.heading = wrap(self.heading + max(-turn_rate * dt, min(turn_rate * dt, turn)))

    def near(self, goal, metres=0.1, degrees=1.0):
        """Whether the machine stands at a goal (the chosen pose moves by centimetres between
        sweeps as the pile is seen closer, so the goal is a small neighbourhood)."""
        gx, gy, gh = goal
        return math.hypot(gx - self.x, gy - self.y) < metres and abs(wrap(gh - self.heading)) < math.radians(degrees)

    def pose(self):
        half = self.heading / 2
        return shm.VehiclePose(
            stamp_ns=monotonic_ns(),
            position=(ctypes.c_double * 3)(self.x, self.y, 0.0),
            orientation=(ctypes.c_double * 4)(0.0, 0.0, math.sin(half), math.cos(half)),
            position_sigma_m=0.02,
            flags=shm.pose_flags.VALID,
        )


def goal_of(c, standoff):
    """The point STANDOFF m before an attack pose along its heading, facing it."""
    x, y, _ = c.position
    h = c.heading_rad
    return (x - standoff * math.cos(h), y - standoff * math.sin(h), h)


def main(argv):
    a = parse_args(argv)
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(a.prefix)
    node = iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)

    poses = open_service(node, shm.services.VEHICLE_POSE, shm.VehiclePose).publisher_builder().create()
    candidates = open_service(node, shm.services.CANDIDATES, shm.AttackCandidates).subscriber_builder().create()
    status = open_service(node, shm.services.STATUS, shm.DaemonStatus).subscriber_builder().create()

    machine = Machine(a.start)
    period = 1.0 / a.rate
    deadline = time.monotonic() + a.seconds
    last_sweep = None
    daemon_state = None
    held = 0
    sweeps = 0
    exit_code = 1
    last = time.monotonic()

    def say(obj, text):
        print(json.dumps(obj) if a.json else text, flush=True)

    while time.monotonic() < deadline:
        poses.send_copy(machine.pose())

        while (sample := status.receive()) is not None:
            s = sample.payload().contents
            state = shm.DAEMON_STATES.get(s.state, "unknown")
            if state != daemon_state:
                daemon_state = state
                say({"event": "state", "state": state}, f"daemon: {state}")

        while (sample := candidates.receive()) is not None:
            c = sample.payload().contents
            if c.sweep_id == last_sweep:
                continue
            last_sweep = c.sweep_id
            sweeps += 1
            flags = flag_names(c.flags)
            if c.chosen < 0 or c.chosen >= c.count:
                say(
                    {"event": "sweep", "sweep": c.sweep_id, "chosen": None, "flags": flags},
                    f"sweep {c.sweep_id}: no choice yet ({', '.join(flags) or 'no flags'})",
                )
                continue
            pose = c.candidates[c.chosen]
            goal = goal_of(pose, a.standoff)
            if not a.no_drive:
                machine.goal = goal
            held = held + 1 if machine.near(goal) else 0
            say(
                {
                    "event": "sweep",
                    "sweep": c.sweep_id,
                    "chosen": {
                        "x": pose.position[0],
                        "y": pose.position[1],
                        "z": pose.position[2],
                        "heading_deg": math.degrees(pose.heading_rad),
                        "score": pose.score,
                        "track": c.chosen_track,
                        **{n: pose.quantities[i] for i, n in enumerate(shm.QUANTITY_NAMES)},
                    },
                    "candidates": c.count,
                    "pile_volume_m3": c.pile_volume_m3,
                    "poses_accepted": c.poses_accepted,
                    "poses_rejected": c.poses_rejected_content + c.poses_rejected_stamp,
                    "method": shm.METHODS.get(c.method, "unknown"),
                    "flags": flags,
                    "machine": {"x": machine.x, "y": machine.y, "heading_deg": math.degrees(machine.heading)},
                    "at_goal": held > 0,
                },
                f"sweep {c.sweep_id}: chosen ({pose.position[0]:.2f}, {pose.position[1]:.2f}) "
                f"heading {math.degrees(pose.heading_rad):.1f}° score {pose.score:.3f} "
                f"of {c.count}; machine at ({machine.x:.2f}, {machine.y:.2f}) "
                f"{math.degrees(machine.heading):.1f}°{' [at goal]' if held else ''}"
                f"{' ' + ','.join(flags) if flags else ''}",
            )
            if held >= a.hold:
                exit_code = 0
                break
        if exit_code == 0:
            break

        now = time.monotonic()
        machine.step(now - last, a.speed, math.radians(a.turn_rate))
        last = now
        try:
            node.wait(iox2.Duration.from_secs_f64(period))
        except Exception:
            # SIGINT or SIGTERM: iceoryx2's node says so by failing its wait.
            break

    say(
        {
            "event": "end",
            "at_goal": exit_code == 0,
            "sweeps": sweeps,
            "machine": {"x": machine.x, "y": machine.y, "heading_deg": math.degrees(machine.heading)},
        },
        f"{'reached the goal' if exit_code == 0 else 'did not reach a goal'} after {sweeps} sweeps; "
        f"machine at ({machine.x:.2f}, {machine.y:.2f}) {math.degrees(machine.heading):.1f}°",
    )
    return exit_code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
