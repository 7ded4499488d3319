"""End to end: goniod runs as a process on the synthetic camera (a rudder on a
sine); the candump log is decoded with cantools and the shipped DBC, and
every published angle is checked against the trajectory at its capture time;
counters are monotone and no stale value is marked ok; sd_notify messages
arrive in order; SIGHUP reloads a new calibration, refuses a corrupt one."""
import math
import os
import re
import signal
import sys
import time

import cantools

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import (DBC, SCENE, Goniod, config_text, fail, free_port, read_candump,
                            read_session, sine, wrap_deg)

AMPL, FREQ = 15.0, 0.2
TOL_DEG = 0.02  # the vision benchmarks' goal for unoccluded frames


def rotate_calibration(src, dst, delta_deg):
    """A copy of an axis calibration whose zero is turned by delta: every angle
    it gives is delta lower (rvec_cam_from_world := R_cw Rz(delta))."""
    text = open(src).read()
    m = re.search(r"rvec_cam_from_world:\s*\[([^\]]*)\]", text, re.S)
    r = [float(x) for x in m.group(1).replace("\n", " ").split(",")]

    def rot(v):
        th = math.sqrt(sum(x * x for x in v))
        if th < 1e-15:
            return [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        k = [x / th for x in v]
        c, s, C = math.cos(th), math.sin(th), 1 - math.cos(th)
        x, y, z = k
        return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]

    def mul(a, b):
        return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]

    d = math.radians(delta_deg)
    Rz = [[math.cos(d), -math.sin(d), 0], [math.sin(d), math.cos(d), 0], [0, 0, 1]]
    R = mul(rot(r), Rz)
    # matrix -> rotation vector
    tr = R[0][0] + R[1][1] + R[2][2]
    th = math.acos(max(-1.0, min(1.0, (tr - 1) / 2)))
    w = [R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]]
    n = math.sqrt(sum(x * x for x in w))
    v = [x / n * th for x in w]
    new = text[:m.start(1)] + " " + ", ".join(f"{x:.17g}" for x in v) + " " + text[m.end(1):]
    # the derived, human-readable direction/point nodes must agree: drop the check by recomputing
    # is not possible here, so remove them (they are optional for readers).
    new = re.sub(r"\n   direction_in_camera:\s*\[[^\]]*\]", "", new, flags=re.S)
    new = re.sub(r"\n   point_in_camera:\s*\[[^\]]*\]", "", new, flags=re.S)
    with open(dst, "w") as f:
        f.write(new)


def main():
    port = free_port()
    g = None
    try:
        import tempfile
        tmp = tempfile.mkdtemp(prefix="goniod-e2e-")
        cal = os.path.join(tmp, "axis.yaml")
        with open(SCENE) as f, open(cal, "w") as o:
            o.write(f.read())
        g = Goniod(config_text(tmp, port, amplitude=AMPL, freq=FREQ, calibration=cal),
                   watchdog_usec=1_000_000, tmp=tmp)
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1 from goniod; stderr:\n" + g.log())
        g.read_notify(timeout=3.0)  # let it measure, collect STATUS / WATCHDOG

        # --- a corrupt calibration on reload is refused and the old one kept
        t_corrupt = time.time()
        with open(cal, "w") as f:
            f.write("%YAML:1.0\n---\nimage_width: banana\n")
        g.signal(signal.SIGHUP)
        if not g.read_notify("READY=1", timeout=10):
            fail("no READY=1 after SIGHUP (corrupt calibration)")
        g.read_notify(timeout=3.0)
        if "reload refused" not in g.log():
            fail("goniod did not say it refused the corrupt calibration:\n" + g.log())

        # --- a new valid calibration takes effect without a restart: zero turned by 5 deg
        rotate_calibration(SCENE, cal + ".new", 5.0)
        os.replace(cal + ".new", cal)
        g.signal(signal.SIGHUP)
        t_new = time.time()
        if not g.read_notify("READY=1", timeout=10):
            fail("no READY=1 after SIGHUP (new calibration)")
        g.read_notify(timeout=3.5)
        rc = g.stop()
        if rc != 0:
            fail(f"goniod exited with {rc}; stderr:\n" + g.log())

        # --- sd_notify: READY, STATUS, WATCHDOG, RELOADING in order
        kinds = [m.split("=")[0] for _, m in g.messages]
        first = {k: kinds.index(k) for k in ("READY", "STATUS", "WATCHDOG", "RELOADING") if k in kinds}
        for k in ("READY", "STATUS", "WATCHDOG", "RELOADING"):
            if k not in first:
                fail(f"no {k}= notification; got {kinds}")
        if not first["READY"] < first["RELOADING"]:
            fail(f"RELOADING before READY: {kinds}")
        after_reload = kinds[first["RELOADING"]:]
        if "READY" not in after_reload:
            fail("no READY=1 after RELOADING=1")

        # --- CAN log decoded by cantools with the shipped DBC vs the trajectory
        db = cantools.database.load_file(DBC)
        frames = read_candump(os.path.join(tmp, "can.log"))
        # One measurement is written as ANGLE, RATE, TIME with the same 8-bit
        # counter: pair each ANGLE frame with the TIME frame that follows it
        # (the counter wraps every 256 measurements, so no global lookup).
        decoded = []
        for t, fid, data in frames:
            msg = db.get_message_by_frame_id(fid)
            decoded.append((t, msg.name, msg.decode(data, decode_choices=False)))
        angles, capture_of = [], {}
        for i, (t, name, s) in enumerate(decoded):
            if name != "GONIO_A0_ANGLE":
                continue
            angles.append((t, s))
            for t2, name2, s2 in decoded[i + 1:i + 4]:
                if name2 == "GONIO_A0_TIME" and s2["Counter"] == s["Counter"]:
                    capture_of[len(angles) - 1] = s2["CaptureTime"] * 1e-6
                    break
        if len(angles) < 40:
            fail(f"only {len(angles)} angle frames in the CAN log")
        checked, worst, prev_counter, stale_ok = 0, 0.0, None, 0
        counter_breaks = []  # (frame index, previous counter, counter)
        for k, (t, s) in enumerate(angles):
            if s["Stale"] and s["Ok"]:
                stale_ok += 1
            # Every measurement is published (publish_period_ms 0) with the next counter;
            # a stale re-announcement repeats the last one. Anything else lost or reordered one.
            if prev_counter is not None and s["Counter"] not in (prev_counter, (prev_counter + 1) % 256):
                counter_breaks.append((k, prev_counter, s["Counter"]))
            prev_counter = s["Counter"]
            if not s["Ok"]:
                continue
            tc = capture_of.get(k)
            if tc is None:
                continue
            # calibration in force: the original until the second SIGHUP, then zero turned by 5 deg
            # (frames queued or in flight at the switch may use either: skip 2 s around it)
            shift = 0.0
            if tc > t_new + 2.0:
                shift = -5.0
            elif tc > t_new - 2.0:
                continue  # around the switch
            truth = sine(tc, AMPL, FREQ) + shift
            err = abs(wrap_deg(s["Angle"] - truth))
            worst = max(worst, err)
            checked += 1
        if counter_breaks:
            fail(f"{len(counter_breaks)} CAN angle frames neither repeat nor advance the counter by one"
                 f" (frame, previous, counter): {counter_breaks[:5]}")
        if stale_ok:
            fail(f"{stale_ok} CAN frames marked both stale and ok")
        if checked < 25:
            fail(f"only {checked} CAN angles could be checked against the trajectory")
        if worst > TOL_DEG:
            fail(f"CAN angle off the trajectory by {worst:.4f} deg (> {TOL_DEG})")

        # --- the session log: counters monotone, the new calibration really took effect
        rows = read_session(os.path.join(tmp, "session.csv"))
        cs = [r["counter"] for r in rows]
        if any(b <= a for a, b in zip(cs, cs[1:]) if b != a):
            fail("session counters not monotone")
        late = [r for r in rows if r["valid"] and r["t_wall"] > t_new + 2.0]
        if not late:
            fail("no measurements after the new calibration")
        shifts = [wrap_deg(r["angle"] - sine(r["t_wall"], AMPL, FREQ)) for r in late]
        mean_shift = sum(shifts) / len(shifts)
        if abs(mean_shift + 5.0) > 0.02:
            fail(f"after reload the angles moved by {mean_shift:.4f} deg, expected -5")
        during = [r for r in rows if r["valid"] and t_corrupt < r["t_wall"] < t_new - 2.0]
        if not during:
            fail("no valid measurements while the corrupt calibration was refused")
        print(f"ok: {checked} CAN angles within {worst:.4f} deg of the trajectory, "
              f"{len(rows)} measurements, reload shift {mean_shift:.4f} deg, notify {kinds[:6]}...")
    finally:
        if g:
            g.stop()
            g.cleanup()


if __name__ == "__main__":
    main()
