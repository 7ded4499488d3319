"""A calibration file cut short is refused on reload (SIGHUP) and the last good
calibration stays in use (issue 6, finding 4: a file cut before `covariance`
used to be accepted with a sigma 1.6-3x too small). The cut file is a
calibration whose zero is turned by 5 deg, so taking it would move every
angle by -5 deg; the complete version of the same file is then accepted and
does move them, which shows the check could see it."""
import os
import signal
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import SCENE, Goniod, config_text, fail, free_port, read_session, wrap_deg
from test_goniod_e2e import rotate_calibration

AMPL, FREQ = 15.0, 0.2


def mean_shift(rows, t_from, t_to):
    """Mean of (angle - truth at capture) over valid measurements captured in (t_from, t_to)."""
    d = [wrap_deg(r["angle"] - r["truth"]) for r in rows
         if r["valid"] and t_from < r["t_wall"] < t_to]
    return (sum(d) / len(d), len(d)) if d else (None, 0)


def reload(g, what):
    g.signal(signal.SIGHUP)
    if not g.read_notify("READY=1", timeout=10):
        fail(f"no READY=1 after SIGHUP ({what}); stderr:\n" + g.log())


def main():
    port = free_port()
    tmp = tempfile.mkdtemp(prefix="goniod-cut-")
    cal = os.path.join(tmp, "axis.yaml")
    with open(SCENE) as f, open(cal, "w") as o:
        o.write(f.read())
    turned = os.path.join(tmp, "turned.yaml")
    rotate_calibration(SCENE, turned, 5.0)
    text = open(turned).read()
    cut_at = text.find("covariance: !!opencv-matrix")
    if cut_at < 0:
        fail(f"{SCENE} has no covariance node")
    g = Goniod(config_text(tmp, port, amplitude=AMPL, freq=FREQ, calibration=cal), tmp=tmp)
    try:
        if not g.read_notify("READY=1", timeout=20):
            fail("no READY=1 from goniod; stderr:\n" + g.log())
        g.read_notify(timeout=1.5)

        # --- cut before `covariance`: refused, logged, the old calibration kept
        with open(cal + ".new", "w") as f:
            f.write(text[:cut_at])
        os.replace(cal + ".new", cal)
        t_cut = time.time()
        reload(g, "cut calibration")
        g.read_notify(timeout=3.0)
        log = g.log()
        if "reload refused" not in log or "incomplete calibration file" not in log or cal not in log:
            fail("goniod did not log the refusal of the cut calibration, naming it:\n" + log)
        if "last good calibration stays in use" not in log:
            fail("goniod did not say the last good calibration stays in use:\n" + log)

        # --- the complete file: accepted, angles move by -5 deg
        with open(cal + ".new", "w") as f:
            f.write(text)
        os.replace(cal + ".new", cal)
        t_full = time.time()
        reload(g, "complete calibration")
        g.read_notify(timeout=3.5)
        rc = g.stop()
        if rc != 0:
            fail(f"goniod exited with {rc}; stderr:\n" + g.log())

        rows = read_session(os.path.join(tmp, "session.csv"))
        # frames queued or in flight at a switch may use either calibration: skip
        # 1 s after each signal and 0.5 s before
        during, n_during = mean_shift(rows, t_cut + 1.0, t_full - 0.5)
        after, n_after = mean_shift(rows, t_full + 1.5, float("inf"))
        if n_during < 10 or n_after < 10:
            fail(f"too few measurements: {n_during} while refused, {n_after} after the good reload")
        if abs(during) > 0.02:
            fail(f"while the cut file was refused the angles moved by {during:.4f} deg (expected 0)")
        if abs(after + 5.0) > 0.02:
            fail(f"after the complete file the angles moved by {after:.4f} deg (expected -5)")
        print(f"ok: cut file refused ({n_during} angles, shift {during:+.4f} deg), "
              f"complete file taken ({n_after} angles, shift {after:+.4f} deg)")
    finally:
        g.stop()
        g.cleanup()


if __name__ == "__main__":
    main()
