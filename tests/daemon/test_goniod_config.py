"""goniod --check-config and start-up on bad configs: one line naming the
file, the key and the problem, exit 1, and the daemon does not start."""
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import GONIOD, GONIO, SCENE, config_text, fail, free_port  # noqa: F401


def check(tmp, text, *expect, name="goniod.yaml", run=False):
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        f.write(text)
    args = [GONIOD, "--config", path] if run else [GONIOD, "--check-config", path]
    p = subprocess.run(args, capture_output=True, text=True, timeout=30, cwd=tmp)
    if p.returncode != 1:
        fail(f"exit {p.returncode} (expected 1) for {expect}: {p.stdout}{p.stderr}")
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    if len(lines) != 1:
        fail(f"expected one error line, got {lines}")
    for e in (path,) + expect:
        if e not in lines[0]:
            fail(f"error line lacks {e!r}: {lines[0]}")
    return lines[0]


def main():
    tmp = tempfile.mkdtemp(prefix="goniod-config-")
    good = config_text(tmp, free_port())
    path = os.path.join(tmp, "good.yaml")
    with open(path, "w") as f:
        f.write(good)
    p = subprocess.run([GONIOD, "--check-config", path], capture_output=True, text=True, timeout=30)
    if p.returncode != 0 or "ok" not in p.stdout:
        fail(f"a good config was refused: {p.stdout}{p.stderr}")
    # missing file
    p = subprocess.run([GONIOD, "--check-config", os.path.join(tmp, "nope.yaml")], capture_output=True, text=True)
    if p.returncode != 1 or "nope.yaml" not in p.stderr:
        fail("missing config not named: " + p.stderr)
    check(tmp, "axes: [\n  {name: x\n", "not valid YAML", "line")
    check(tmp, good + "bogus_key: 1\n", "bogus_key", "unknown key")
    check(tmp, good + "stale_timeout_ms: 900\n", "stale_timeout_ms", "given twice")
    check(tmp, good.replace("fps: 30", "fps: 30\n      fps: 60"), "axes[0].camera.fps", "given twice")
    check(tmp, good.replace("fps: 30", "fps: -5"), "axes[0].camera", "fps")
    check(tmp, good.replace("name: rudder", "name: Rudder Left"), "axes[0].name")
    check(tmp, good.replace("stale_timeout_ms: 150", "stale_timeout_ms: 2"), "stale_timeout_ms")
    check(tmp, good.replace("transport: log", "transport: carrier-pigeon"), "outputs.can.transport")
    check(tmp, good.replace(f"port: ", "port: 99999 #"), "outputs.modbus")
    check(tmp, good.replace("kind: sine", "kind: zigzag"), "axes[0].camera", "zigzag")
    check(tmp, good.replace("scene: " + SCENE, "scene: " + tmp + "/missing.yaml"), "synthetic.scene", "missing.yaml")
    # calibrations: corrupt, and for another image size
    bad_cal = os.path.join(tmp, "bad-cal.yaml")
    with open(bad_cal, "w") as f:
        f.write("%YAML:1.0\n---\nimage_width: 640\n")
    check(tmp, good.replace("calibration: " + SCENE, "calibration: " + bad_cal), "rudder", "bad-cal.yaml")
    sim = os.path.join(tmp, "big")
    subprocess.run([GONIO, "simulate", "--out", sim, "--placement", "oblique", "--size", "1280x960",
                    "--points-only", "--quiet"], check=True, capture_output=True)
    big = os.path.join(sim, "truth_axis.yaml")
    check(tmp, good.replace("calibration: " + SCENE, "calibration: " + big), "1280x960", "640x480")
    # the daemon itself does not start on a bad config
    check(tmp, good + "bogus_key: 1\n", "bogus_key", run=True)
    check_machine(tmp, good)
    print("ok: bad configs and calibrations are refused with one line naming file, key and problem")


def check_machine(tmp, good):
    """What a start needs of the machine: --check-config refuses what a start
    would fail on (folders, the CAN interface, the serial device), and the
    daemon refuses it the same way before starting."""
    missing = os.path.join(tmp, "no-such-folder")
    a_file = os.path.join(tmp, "a-file")
    with open(a_file, "w") as f:
        f.write("not a folder\n")
    session = f"session_log: {tmp}/session.csv"
    check(tmp, good.replace(session, f"session_log: {missing}/session.csv"), "session_log",
          "does not exist")
    check(tmp, good.replace(session, f"session_log: {tmp}"), "session_log", "is a folder")
    check(tmp, good.replace(f"state_dir: {tmp}/state", f"state_dir: {a_file}"), "state_dir",
          "is not a folder")
    check(tmp, good.replace(f"state_dir: {tmp}/state", f"state_dir: {a_file}/state"), "state_dir",
          "cannot be created")
    check(tmp, good.replace(f"log_path: {tmp}/can.log", f"log_path: {missing}/can.log"),
          "outputs.can.log_path", "does not exist")
    can = good.replace("transport: log", "transport: socketcan\n    interface: gonio-nocan")
    check(tmp, can, "outputs.can.interface", "no network interface 'gonio-nocan'")
    rtu = good.replace("transport: tcp", f"transport: rtu\n    rtu_device: {tmp}/ttyNONE")
    check(tmp, rtu, "outputs.modbus.rtu_device", "ttyNONE")
    check(tmp, good.replace("transport: tcp", f"transport: rtu\n    rtu_device: {a_file}"),
          "outputs.modbus.rtu_device", "not a serial device")
    # a state_dir that does not exist yet but can be created is fine: goniod creates it
    fresh = good.replace(f"state_dir: {tmp}/state", f"state_dir: {tmp}/new/state/dir")
    path = os.path.join(tmp, "fresh.yaml")
    with open(path, "w") as f:
        f.write(fresh)
    p = subprocess.run([GONIOD, "--check-config", path], capture_output=True, text=True, timeout=30)
    if p.returncode != 0:
        fail(f"a creatable state_dir was refused: {p.stderr}")
    check(tmp, good.replace(session, f"session_log: {missing}/session.csv"), "session_log",
          run=True)


if __name__ == "__main__":
    main()
