#!/usr/bin/env python3
"""goniod through Aravis' fake GigE Vision camera on loopback, against the
synthetic ring source: frame rate, drops, and the acquisition path's cost.

  bench/aravis_bench.py [BUILD_DIR] [--seconds 8] [--fps 200] [--rounds 2] [--rt-camera] [--no-pin] [--packet-socket]
                        [--stream-priority normal|high|realtime]

Runs itself in a private network namespace (unshare -n) when permitted. Per
round, alternately:
- synthetic: goniod's synthetic camera, ring mode (pre-rendered), paced at
  --fps, the same 640x480 scene and render;
- aravis: tests/tools/fake_gige_camera (pinned to core 1, as a camera is
  other hardware) at AcquisitionFrameRate --fps, 640x480 Mono8, 16000-byte
  packets, 4 MiB socket buffer; goniod (both runs: pinned to core 0) with
  camera.backend aravis, aravis.device 127.0.0.1. --rt-camera runs the fake
  camera's threads SCHED_FIFO (chrt -f 10), as camera hardware keeps its
  rate whatever the host's load (it needs CAP_SYS_NICE); goniod stays normal
  but for aravis.stream_priority (--stream-priority, default normal).
Latency = from the frame's making at the source (synthetic: its due time,
its capture stamp; Aravis: the fake camera's own timestamp of it, when it
filled it, from its truth log: the frame identified by goniod's sequence) to
after the CAN write and the Modbus update (session log, CLOCK_MONOTONIC).
Beside it: the capture stamp (Aravis: its system timestamp, when its stream
thread took the first packet) to the frame's arrival in goniod
(Camera::next() handing it over), and that arrival to CAN + Modbus. Drops: the frames the
fake camera sent in the window (its truth log) against the frames goniod's
sequence accounts for (measured + counted gaps); uncounted = the difference.
Prints a markdown table."""
import os
import shutil
import subprocess
import sys
import tempfile

sent_fps = 0.0
KEEP = None

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(SRC, "tests", "daemon"))
sys.path.insert(0, HERE)
from daemon_bench import BUILD, GONIOD, SECONDS, config, pct, run  # noqa: E402

os.environ.setdefault("GONIO_BINARY_DIR", BUILD)
from aravis_peer import FAKE, FakeCamera, Truth, in_private_network  # noqa: E402

FPS = float(sys.argv[sys.argv.index("--fps") + 1]) if "--fps" in sys.argv else 200.0
RT_CAMERA = "--rt-camera" in sys.argv
PIN = "--no-pin" not in sys.argv
PACKET_SOCKET = "--packet-socket" in sys.argv
PRIORITY = sys.argv[sys.argv.index("--stream-priority") + 1] if "--stream-priority" in sys.argv else "normal"
ROUNDS = int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 2
SCENE = os.path.join(SRC, "config", "calibration", "synthetic-rudder.yaml")
RENDER = "{blur_px: 0.8, noise_grey: 1.5}"


def stats(rows):
    rows = [r for r in rows if r["t_arrival"] > 0]  # not a stale re-announcement
    rows = rows[len(rows) // 10:]  # skip the start
    span = rows[-1]["t_published"] - rows[0]["t_published"]
    cap = [(r["t_published"] - r["t_mono"]) * 1e3 for r in rows]
    arr = [(r["t_published"] - r["t_arrival"]) * 1e3 for r in rows]
    acq = [(r["t_arrival"] - r["t_mono"]) * 1e3 for r in rows]
    return rows, {"fps": (len(rows) - 1) / span, "n": len(rows), "ok": sum(r["valid"] for r in rows) / len(rows),
                  "cap50": pct(cap, 0.5), "cap99": pct(cap, 0.99), "arr50": pct(arr, 0.5), "arr99": pct(arr, 0.99),
                  "acq50": pct(acq, 0.5), "acq99": pct(acq, 0.99)}


def synthetic():
    tmp = tempfile.mkdtemp(prefix="aravis-bench-syn-")
    cam = f"""      backend: synthetic
      fps: {FPS}
      synthetic:
        scene: {SCENE}
        mode: ring
        ring_frames: 32
        render: {RENDER}
        trajectory: {{kind: sine, amplitude_deg: 15, frequency_hz: 0.2}}"""
    rows, s = stats(run(tmp, config(tmp, SCENE, cam), SECONDS, pin=PIN))
    err = [abs(r["angle"] - r["truth"]) for r in rows if r["valid"]]
    s["max_err"] = max(err) if err else float("nan")
    s["sent"] = s["counted"] = s["uncounted"] = s["sent_fps"] = None
    s["src50"], s["src99"] = s["cap50"], s["cap99"]  # its capture stamp is the frame's due time
    shutil.rmtree(tmp, ignore_errors=True)
    return s


def drops(rows, truth):
    """Frames the camera sent from the first to the last row's frame, the
    sequence's span over them, and the angle error of the valid rows. A frame
    lost and not counted shifts goniod's sequence against the frame ids: the
    offset between them (Truth.offset) of the rows after it grows by one, so
    offsets are taken over runs of 100 rows."""
    rows = [r for r in rows if r["t_arrival"] > 0]
    ks = [truth.offset(rows[i:i + 100]) for i in range(0, len(rows), 100)]
    by_id = {fid: t for t, fid, _ in truth.frames}
    first = by_id[(rows[0]["sequence"] + ks[0]) % 65535 + 1]
    last = by_id[(rows[-1]["sequence"] + ks[-1]) % 65535 + 1]
    sent = sum(1 for t, _, _ in truth.frames if first <= t <= last)
    span = rows[-1]["sequence"] - rows[0]["sequence"] + 1
    global sent_fps
    sent_fps = (sent - 1) / (last - first)
    shown = truth.frames_by_sequence(rows)
    if shown is None:
        sys.exit(f"aravis_bench: the measurements do not map onto the frames sent by their sequence "
                 f"(kept: {KEEP})")
    err = [abs(r["angle"] - shown[round(r["t_wall"] * 1e6)][2]) for r in rows if r["valid"]]
    # the camera's own timestamp of the frame (its fill, CLOCK_REALTIME) on CLOCK_MONOTONIC
    cam = [(r["t_published"] - (shown[round(r["t_wall"] * 1e6)][0] + r["t_mono"] - r["t_wall"])) * 1e3
           for r in rows]
    return sent, span, len(rows), max(err) if err else float("nan"), cam


def aravis():
    tmp = tempfile.mkdtemp(prefix="aravis-bench-gige-")
    truth_path = os.path.join(tmp, "truth.csv")
    pin = [shutil.which("taskset"), "-c", "1"] if PIN and shutil.which("taskset") else []
    fake = FakeCamera(SCENE, truth_path, "--steps", "12", "--amplitude", "20", "--hold-ms", "400",
                      "--blur", "0.8", "--noise", "1.5")
    if pin:
        subprocess.run([pin[0], "-a", "-p", "-c", "1", str(fake.proc.pid)], check=True, capture_output=True)
    if RT_CAMERA:  # camera hardware keeps its frame rate whatever the host's load
        subprocess.run(["chrt", "-a", "-f", "-p", "10", str(fake.proc.pid)], check=True, capture_output=True)
    cam = f"""      backend: aravis
      aravis:
        device: 127.0.0.1
        width: 640
        height: 480
        frame_rate: {FPS}
        packet_size: 16000
        socket_buffer_bytes: 4194304
        stream_priority: {PRIORITY}
        packet_socket: {"true" if PACKET_SOCKET else "false"}"""
    try:
        rows = run(tmp, config(tmp, SCENE, cam), SECONDS, pin=PIN)
    finally:
        fake.stop()
    global KEEP
    KEEP = tmp
    rows, s = stats(rows)
    sent, span, measured, s["max_err"], cam = drops(rows, Truth([truth_path]))
    s["src50"], s["src99"] = pct(cam, 0.5), pct(cam, 0.99)
    s["sent"], s["counted"], s["uncounted"] = sent, span - measured, sent - span
    s["sent_fps"] = sent_fps
    shutil.rmtree(tmp, ignore_errors=True)
    return s


def row(name, s):
    d = "-" if s["sent"] is None else f"{s['sent_fps']:.1f} | {s['sent']} / {s['counted']} / {s['uncounted']}"
    if s["sent"] is None:
        d = f"({FPS:g} due) | -"
    return (f"| {name} | {d} | {s['fps']:.1f} | {s['n']} | {100 * s['ok']:.1f} % | {s['src50']:.2f} / {s['src99']:.2f} "
            f"| {s['acq50']:.2f} / {s['acq99']:.2f} | {s['arr50']:.2f} / {s['arr99']:.2f} | {s['max_err']:.4f} |")


def main():
    if not os.path.exists(GONIOD) or not os.path.exists(FAKE):
        sys.exit(f"aravis_bench: {GONIOD} or {FAKE} not found; build goniod and fake_gige_camera first")
    private = in_private_network(os.path.abspath(__file__))
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} at start; "
          f"{'goniod pinned to core 0, the fake camera to core 1' if PIN else 'nothing pinned'}{' at SCHED_FIFO 10' if RT_CAMERA else ''}; {'private network namespace' if private else 'host loopback'}; "
          f"640x480 at {FPS:g} fps, {SECONDS:g} s per run; aravis.stream_priority {PRIORITY}, "
          f"packet_socket {'true' if PACKET_SOCKET else 'false'}\n")
    print("| source | frames/s sent | frames sent / lost and counted / uncounted | frames/s measured | "
          "measurements | answered | frame made at the source -> CAN + Modbus, median / p99 (ms) | "
          "capture stamp -> arrival in goniod, median / p99 (ms) | arrival in goniod -> CAN + Modbus, "
          "median / p99 (ms) | max angle error (deg) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for k in range(ROUNDS):
        print(row(f"synthetic ring, paced (round {k + 1})", synthetic()), flush=True)
        print(row(f"Aravis fake GigE camera (round {k + 1})", aravis()), flush=True)
    print(f"\nload {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
