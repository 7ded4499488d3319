"""The Debian package under a real systemd (issue 9): in the QEMU VM with
systemd as PID 1 (tests/vm/run-in-vm.sh, VM_INIT=systemd), in_vm.sh installs
gonio_<version>_amd64.deb with dpkg, starts goniod with systemctl (the
packaged unit, hardening on) on a folder camera of pre-rendered frames,
SocketCAN vcan0 and Modbus TCP, reloads a turned and a corrupt calibration,
stops the daemon to trip the watchdog, upgrades to a newer build and purges.
Back on the host this checks what it saw; cantools decodes vcan0 with the
shipped DBC. Skips (77) when the VM cannot run.
  test_package_vm.py DEB_DIR    (gonio.deb and gonio-next.deb: build_debs.sh)"""
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile

import cantools

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "daemon"))
from goniod_harness import DBC, GONIO, SRC, read_candump
from test_goniod_e2e import rotate_calibration

WRAPPER = os.path.join(SRC, "tests", "can", "run_in_vm.sh")
TOOL = os.environ.get("GONIO_RUN_IN_VM", os.path.join(SRC, "tests", "vm", "run-in-vm.sh"))
TURN_DEG = 5.0
fails = []


def check(name, ok, detail=""):
    print(("ok: " if ok else "FAIL: ") + name + ("" if ok else f" ({detail})"))
    if not ok:
        fails.append(name)


def prepare(work, deb_dir):
    sim = os.path.join(work, "sim")
    subprocess.run([GONIO, "simulate", "--out", sim, "--placement", "oblique", "--frames", "4",
                    "--calibration-frames", "3", "--occluded-fraction", "0", "--quiet"],
                   check=True, capture_output=True)
    shutil.copytree(os.path.join(sim, "test"), os.path.join(work, "frames"))
    shutil.copy(os.path.join(sim, "truth_axis.yaml"), os.path.join(work, "good.yaml"))
    rotate_calibration(os.path.join(sim, "truth_axis.yaml"), os.path.join(work, "turned.yaml"),
                       TURN_DEG)
    with open(os.path.join(work, "corrupt.yaml"), "w") as f:
        f.write("%YAML:1.0\n---\naxis_calibration: [this is not, a calibration\n")
    for name in ("gonio.deb", "gonio-next.deb"):
        shutil.copy(os.path.join(deb_dir, name), os.path.join(work, name))
    # The emulated CPU measures about one frame a second: slow camera, lax staleness.
    with open(os.path.join(work, "goniod.yaml"), "w") as f:
        f.write("""state_dir: /var/lib/goniod
stale_timeout_ms: 3000
session_log: ""
axes:
  - name: rudder
    calibration: calibration/rudder.yaml
    tracking: false
    camera: {backend: folder, path: /srv/gonio/frames, fps: 2, loop: true}
outputs:
  can: {transport: socketcan, interface: vcan0}
  modbus: {transport: tcp, address: 127.0.0.1, port: 1502}
""")
    truth = {}
    with open(os.path.join(sim, "truth.csv")) as f:
        next(f)
        for line in f:
            name, a, _ = line.strip().split(",")
            truth[name] = float(a)
    return sorted(truth.values())


def read(work, name):
    p = os.path.join(work, name)
    return open(p, errors="replace").read() if os.path.exists(p) else ""


def steps_of(work):
    out = {}
    for line in read(work, "steps.txt").splitlines():
        _, name, wall, up = line.split()
        out[name] = (float(wall), float(up))
    return out


def rc_of(work):
    return dict(line.split() for line in read(work, "rc.txt").splitlines())


def near(a, values, tol=0.02):
    return min(abs(a - v) for v in values) <= tol


def check_install(work, rc):
    check("dpkg -i installs", rc.get("dpkg-install") == "0", read(work, "dpkg-install.txt"))
    check("the goniod user exists", read(work, "user.txt").startswith("goniod:"))
    check("/var/lib/goniod is goniod's, 0750", read(work, "statedir.txt").strip() == "goniod:goniod 750",
          read(work, "statedir.txt"))
    check("installing enables nothing", read(work, "enabled.txt").strip() == "disabled",
          read(work, "enabled.txt"))
    check("nor starts it", read(work, "active-after-install.txt").strip() == "inactive")


def check_start(work, rc, steps):
    show = dict(line.split("=", 1) for line in read(work, "show-start.txt").splitlines())
    states = [line.split()[1:] for line in read(work, "poll.txt").splitlines()]
    check("the unit reaches active", bool(states) and states[-1][0] == "active", states[-3:])
    check("it is activating (main process running, no READY yet) before active",
          ["activating", "start"] in states, states[:5])
    check("the packaged unit, no drop-ins", show.get("DropInPaths", "x") == "" and
          rc.get("unit-as-shipped") == "0", show)
    journal = read(work, "journal.txt")
    m = re.search(r"^\[\s*([0-9.]+)\] \S+ goniod\[\d+\]: .*ready: ", journal, re.M)
    active_s = int(show.get("ActiveEnterTimestampMonotonic", "0")) / 1e6
    main_s = int(show.get("ExecMainStartTimestampMonotonic", "0")) / 1e6
    check("the journal holds goniod's ready line", m is not None, journal[-2000:])
    if m:
        check("active comes with READY (within 1 s), not with the process start",
              abs(float(m.group(1)) - active_s) < 1.0 and active_s - main_s > 0.1,
              f"ready {m.group(1)}, active {active_s}, main start {main_s}")
    status = read(work, "status.txt")
    check("systemctl status shows goniod's STATUS= line (Status: \"rudder: ...\")",
          re.search(r'^\s+Status: "rudder: ', status, re.M) is not None, status)
    return active_s - steps["start"][1]


def angles_between(frames, t0, t1):
    db = cantools.database.load_file(DBC)
    out = []
    for t, fid, data in frames:
        if t0 <= t < t1 and fid == db.get_message_by_name("GONIO_A0_ANGLE").frame_id:
            s = db.decode_message(fid, data, decode_choices=False)
            if s["Ok"]:
                out.append(s["Angle"])
    return out


def check_can_and_reload(work, truth, steps):
    frames = read_candump(os.path.join(work, "can.log"))
    check("goniod publishes on vcan0", bool(frames))
    if not frames:
        return None
    first = frames[0][0] - steps["start"][0]
    before = angles_between(frames, steps["start"][0], steps["reload_turned"][0])
    turned = [v - TURN_DEG for v in truth]
    check(f"{len(before)} ok angles decode with the DBC to the truth angles",
          len(before) >= 3 and all(near(a, truth) for a in before), before)
    after = angles_between(frames, steps["reload_turned"][0] + 4, steps["reload_corrupt"][0])
    check(f"reload with a turned calibration shifts them by -{TURN_DEG} deg ({len(after)})",
          len(after) >= 3 and all(near(a, turned) for a in after), after)
    kept = angles_between(frames, steps["reload_corrupt"][0], steps["reload_done"][0])
    check(f"a corrupt calibration is refused, the turned one kept ({len(kept)})",
          len(kept) >= 3 and all(near(a, turned) for a in kept), kept)
    journal = read(work, "journal.txt")
    check("the journal says the reload was refused", "reload refused" in journal, journal[-1500:])
    return first


def check_modbus(work, rc, truth):
    regs = re.findall(r"\[\d+\]:\s+0x([0-9A-Fa-f]{4})", read(work, "mbpoll.txt"))
    ok = rc.get("mbpoll") == "0" and len(regs) == 20 and int(regs[19], 16) == 1
    angle = struct.unpack(">f", bytes.fromhex(regs[0] + regs[1]))[0] if ok else None
    check(f"Modbus TCP reads a valid angle (input registers 0-1: {angle}, valid: 19)",
          ok and near(angle, truth), read(work, "mbpoll.txt"))


def check_security(work):
    m = re.search(r"Overall exposure level for goniod.service: ([0-9.]+)", read(work, "security.txt"))
    score = float(m.group(1)) if m else None
    check(f"systemd-analyze security goniod <= 2.6 (got {score})", score is not None and score <= 2.6,
          read(work, "security.txt")[-500:])
    return score


def check_watchdog(work):
    after = dict(kv.split("=") for kv in read(work, "after-watchdog.txt").split())
    before = read(work, "pid-before-watchdog.txt").strip()
    check("a stopped daemon is killed by the watchdog and restarted (Restart=on-failure)",
          int(after.get("NRestarts", "0")) >= 1 and after.get("ActiveState") == "active" and
          after.get("MainPID") not in ("", "0", before), after)
    check("the journal says why", "Watchdog timeout" in read(work, "journal.txt"))


def check_upgrade_and_purge(work, rc):
    check("dpkg -i of a newer build", rc.get("dpkg-upgrade") == "0" and
          read(work, "version-after-upgrade.txt").strip() == "0.1.0+1", read(work, "dpkg-upgrade.txt"))
    check("the upgrade keeps the edited config",
          "# edited on the rig" in read(work, "config-after-upgrade.yaml") and
          read(work, "config-after-upgrade.yaml") == read(work, "config-before-upgrade.yaml"))
    state = read(work, "state-before-upgrade.yaml")
    check("and the state (tare)", "tare" in state and state == read(work, "state-after-upgrade.yaml"),
          state + " / " + read(work, "state-after-upgrade.yaml"))
    check("and restarts the service", read(work, "pid-after-upgrade.txt").strip() not in
          ("", "0", read(work, "pid-before-upgrade.txt").strip()))
    check("apt purge", rc.get("purge") == "0", read(work, "purge.txt"))
    left = read(work, "left-after-purge.txt")
    check("purge removes config, state and logs", left.count("No such file") == 3, left)
    check("no goniod process is left", rc.get("pgrep") == "1", read(work, "procs-after-purge.txt"))
    check("nor the unit", "goniod" not in read(work, "unit-after-purge.txt"),
          read(work, "unit-after-purge.txt"))


def main():
    deb_dir = sys.argv[1]
    work = tempfile.mkdtemp(prefix="gonio-pkg-vm-", dir="/tmp")
    truth = prepare(work, deb_dir)
    env = dict(os.environ, VM_RW=work, VM_INIT="systemd", VM_TIMEOUT="900",
               SRC_UNIT=os.path.join(SRC, "systemd", "goniod.service"))
    p = subprocess.run([WRAPPER, TOOL, "/bin/bash", os.path.join(SRC, "tests", "package", "in_vm.sh"),
                        work], env=env, capture_output=True, text=True, timeout=1000)
    if p.returncode == 77:
        print(p.stdout.strip().splitlines()[-1] if p.stdout.strip() else "SKIP: the VM cannot run")
        sys.exit(77)
    check("the VM ran the test", p.returncode == 0, p.stdout + p.stderr)
    rc, steps = rc_of(work), steps_of(work)
    check_install(work, rc)
    to_active = check_start(work, rc, steps)
    first_can = check_can_and_reload(work, truth, steps)
    check_modbus(work, rc, truth)
    score = check_security(work)
    check_watchdog(work)
    check_upgrade_and_purge(work, rc)
    print(f"timings: VM boot to script {steps['script'][1]:.1f} s (uptime), dpkg -i "
          f"{steps['start'][1] - steps['script'][1]:.1f} s, start to active {to_active:.1f} s "
          f"(boot to active {steps['active'][1]:.1f} s), start to first CAN frame {first_can:.1f} s; "
          f"security {score}")
    if fails:
        print(f"FAIL: {len(fails)} checks; the VM's files are in {work}")
        sys.exit(1)
    shutil.rmtree(work)


if __name__ == "__main__":
    main()
