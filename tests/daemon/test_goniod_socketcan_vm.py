"""goniod on a real SocketCAN bus: inside a QEMU VM with Debian's kernel
(vcan0 up; tests/vm/run-in-vm.sh), goniod publishes on vcan0 from a
folder camera, `candump -L` records the bus, `cansend` sends the documented
tare command frame. Back on the host, cantools decodes the recording with the
shipped DBC: angles match the truth of the images, the command was applied
(the angle reads 0 at the tared frame). Skips (77) when the VM cannot run."""
import os
import subprocess
import sys
import tempfile

import cantools

sys.path.insert(0, os.path.dirname(__file__))
from goniod_harness import BIN, DBC, GONIO, GONIOD, SRC, fail, read_candump

WRAPPER = os.path.join(SRC, "tests", "can", "run_in_vm.sh")
TOOL = os.environ.get("GONIO_RUN_IN_VM", os.path.join(SRC, "tests", "vm", "run-in-vm.sh"))


def main():
    work = tempfile.mkdtemp(prefix="goniod-vm-", dir="/tmp")
    sim = os.path.join(work, "sim")
    # Four test frames at known angles, no occlusion: the folder camera loops them.
    subprocess.run([GONIO, "simulate", "--out", sim, "--placement", "oblique", "--frames", "4",
                    "--calibration-frames", "3", "--occluded-fraction", "0", "--quiet"], check=True,
                   capture_output=True)
    truth = {}
    with open(os.path.join(sim, "truth.csv")) as f:
        next(f)
        for line in f:
            name, a, _ = line.strip().split(",")
            truth[name] = float(a)
    cfg = os.path.join(work, "goniod.yaml")
    with open(cfg, "w") as f:
        f.write(f"""
state_dir: {work}/state
stale_timeout_ms: 2000
session_log: {work}/session.csv
axes:
  - name: rudder
    calibration: {sim}/truth_axis.yaml
    tracking: false
    camera: {{backend: folder, path: {sim}/test, fps: 5, loop: true}}
outputs:
  can: {{transport: socketcan, interface: vcan0}}
  modbus: {{enabled: false}}
""")
    inner = os.path.join(work, "inner.sh")
    with open(inner, "w") as f:
        f.write(f"""#!/bin/bash
cd {work}
candump -L vcan0 > can.log &
dump=$!
{GONIOD} --config {cfg} 2> goniod.log &
g=$!
# wait (the VM's CPU is emulated, ~20x slower) until goniod measures, then a few frames more
for i in $(seq 1 600); do grep -q "ready" goniod.log && break; sleep 0.1; done
sleep 3
cansend vcan0 128#01FE      # CMD axis 0: tare (the current angle becomes 0)
sleep 8
kill -TERM $g; wait $g; echo "goniod exit $?" >> goniod.log
kill $dump; wait $dump 2>/dev/null
exit 0
""")
    os.chmod(inner, 0o755)
    env = dict(os.environ, VM_RW=work, VM_TIMEOUT="200")
    p = subprocess.run([WRAPPER, TOOL, "/bin/bash", inner], env=env, capture_output=True, text=True, timeout=260)
    if p.returncode == 77:
        print(p.stdout.strip().splitlines()[-1] if p.stdout.strip() else "SKIP: the VM cannot run")
        sys.exit(77)
    if p.returncode != 0:
        fail(f"VM run failed ({p.returncode}): {p.stdout}{p.stderr}")
    log = open(os.path.join(work, "goniod.log")).read()
    if "goniod exit 0" not in log:
        fail("goniod did not stop cleanly in the VM:\n" + log)
    if "tare" not in log:
        fail("goniod did not apply the CAN tare command:\n" + log)
    db = cantools.database.load_file(DBC)
    frames = read_candump(os.path.join(work, "can.log"))
    angles = []
    for t, fid, data in frames:
        m = db.get_message_by_frame_id(fid)
        if m.name == "GONIO_A0_ANGLE":
            angles.append((t, m.decode(data, decode_choices=False)))
    ok = [(t, s) for t, s in angles if s["Ok"]]
    if len(ok) < 4:  # the VM's emulated CPU measures about one frame a second
        fail(f"only {len(ok)} ok angle frames on vcan0:\n{log}")
    # Before the tare every ok angle is one of the truth angles; after it, the
    # truths minus the tared one (one of them reads 0).
    values = sorted(truth.values())
    t_cmd = next((t for t, fid, data in frames if fid == 0x128), None)
    if t_cmd is None:
        fail("the command frame is not in the recording")
    before = [s["Angle"] for t, s in ok if t < t_cmd]
    after = [s["Angle"] for t, s in ok if t > t_cmd + 1.5]
    for a in before:
        if min(abs(a - v) for v in values) > 0.02:
            fail(f"angle {a} on vcan0 matches none of the truth angles {values}")
    if not after:
        fail("no ok angles after the tare")
    # after the tare every angle is (truth - tared truth) for some pair of truths
    diffs = [v - w for v in values for w in values]
    for a in after:
        if min(abs(a - d) for d in diffs) > 0.02:
            fail(f"after the tare {a} is no difference of truth angles")
    if not before:
        fail("no ok angles before the tare")
    print(f"ok: {len(ok)} ok frames on vcan0 (kernel SocketCAN), tare by CAN command applied; "
          f"angles before {sorted(set(round(a, 3) for a in before))[:4]}..., after {sorted(set(round(a, 3) for a in after))[:4]}...")


if __name__ == "__main__":
    main()
