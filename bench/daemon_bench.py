#!/usr/bin/env python3
"""goniod speed and rate noise, measured on the real process.

  bench/daemon_bench.py [BUILD_DIR] [--seconds 8]

1. Throughput and latency per axis in tracking mode, pinned to one core
   (taskset -c 0: camera, measure, event loop and Modbus threads all share
   it): the synthetic camera serves pre-rendered frames ("ring" mode) as fast
   as the measure thread takes them, at 640x480 and 1280x960, and paced at
   500 fps; CAN (candump log) and Modbus TCP publishing on. Latency = frame
   arrival (Camera::next() handing it to goniod) to after the CAN write and
   the Modbus update, from the session log's CLOCK_MONOTONIC stamps; beside
   it, from the camera's own capture stamp (for the synthetic camera the
   frame's due time, so it includes the camera thread's wake-up delay).
2. Rate error (issue 12): a paced 20 fps camera on a 0.15 Hz, 30 deg sine
   (28 deg/s peak; mode exact: each frame rendered at the angle of its
   capture stamp, so the truth holds even when frames are missed under
   load; not pinned, the camera thread renders); goniod's published
   rate and causal frame differencing of the published angles, both against
   the true rate at each frame's capture time (from the true angles of it
   and its neighbours over the capture stamps): total error, noise and lag
   together. And the published rate sigma's honesty, RMS(error / sigma).
Prints markdown tables."""
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(SRC, "tests", "daemon"))
from goniod_harness import free_port, read_session  # noqa: E402

BUILD = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else os.path.join(SRC, "build")
SECONDS = float(sys.argv[sys.argv.index("--seconds") + 1]) if "--seconds" in sys.argv else 8.0
GONIOD = os.path.join(BUILD, "bin", "goniod")
GONIO = os.path.join(BUILD, "bin", "gonio")


def config(tmp, scene, camera_block, bandwidth=24):
    return f"""
state_dir: {tmp}/state
stale_timeout_ms: 500
session_log: {tmp}/session.csv
axes:
  - name: rudder
    calibration: {scene}
    camera:
{camera_block}
    rate: {{rate_bandwidth_hz: {bandwidth}}}
outputs:
  can: {{transport: log, log_path: {tmp}/can.log}}
  modbus: {{transport: tcp, address: 127.0.0.1, port: {free_port()}}}
"""


def run(tmp, text, seconds, pin=True):
    path = os.path.join(tmp, "goniod.yaml")
    with open(path, "w") as f:
        f.write(text)
    cmd = ([shutil.which("taskset"), "-c", "0"] if pin and shutil.which("taskset") else []) + [GONIOD, "--config", path]
    with open(os.path.join(tmp, "stderr.log"), "w") as err:
        p = subprocess.Popen(cmd, stderr=err, stdout=subprocess.DEVNULL, cwd=tmp)
        # wait until measurements flow (the ring is rendered in start())
        t_end = time.time() + 120
        while time.time() < t_end:
            try:
                if os.path.getsize(os.path.join(tmp, "session.csv")) > 4096:
                    break
            except OSError:
                pass
            if p.poll() is not None:
                sys.exit("goniod exited: " + open(os.path.join(tmp, "stderr.log")).read())
            time.sleep(0.1)
        time.sleep(seconds)
        p.terminate()
        p.wait(20)
    return read_session(os.path.join(tmp, "session.csv"))


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))]


def throughput(scene, size, seconds, paced_fps=None):
    tmp = tempfile.mkdtemp(prefix="goniod-bench-")
    pacing = f"fps: {paced_fps}" if paced_fps else "as_fast_as_possible: true"
    cam = f"""      backend: synthetic
      {pacing}
      synthetic:
        scene: {scene}
        mode: ring
        ring_frames: 32
        render: {{blur_px: 0.8, noise_grey: 1.5}}
        trajectory: {{kind: sine, amplitude_deg: 15, frequency_hz: 0.2}}"""
    rows = run(tmp, config(tmp, scene, cam), seconds)
    rows = rows[len(rows) // 10:]  # skip the start
    span = rows[-1]["t_published"] - rows[0]["t_published"]
    lat = [(r["t_published"] - r["t_arrival"]) * 1e3 for r in rows]
    lat_cap = [(r["t_published"] - r["t_mono"]) * 1e3 for r in rows]
    ok = sum(r["valid"] for r in rows)
    err = [abs(r["angle"] - r["truth"]) for r in rows if r["valid"]]
    shutil.rmtree(tmp, ignore_errors=True)
    return {"size": size, "fps": (len(rows) - 1) / span, "ok": ok / len(rows), "n": len(rows),
            "lat50": pct(lat, 0.5), "lat99": pct(lat, 0.99), "cap50": pct(lat_cap, 0.5), "cap99": pct(lat_cap, 0.99), "max_err": max(err) if err else float("nan")}


def rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v)) if v else float("nan")


def true_rate(t, a):
    """The derivative at t[1] of the parabola through three truth samples: exact to the
    third derivative also where a missed frame makes the spacing uneven (a plain central
    difference is the rate half a gap away)."""
    h1, h2 = t[1] - t[0], t[2] - t[1]
    return (-a[0] * h2 / (h1 * (h1 + h2)) + a[1] * (h2 - h1) / (h1 * h2)
            + a[2] * h1 / (h2 * (h1 + h2)))


def rate_error(scene, seconds):
    tmp = tempfile.mkdtemp(prefix="goniod-rate-")
    fps, freq, ampl = 20, 0.15, 30.0  # the issue's rendered sweep: 28 deg/s peak
    bandwidth = 24  # the shipped config's rate.rate_bandwidth_hz
    cam = f"""      backend: synthetic
      fps: {fps}
      synthetic:
        scene: {scene}
        mode: exact
        render: {{blur_px: 0.8, noise_grey: 1.5}}
        trajectory: {{kind: sine, amplitude_deg: {ampl}, frequency_hz: {freq}}}"""
    # Not pinned: the camera renders every frame.
    rows = [r for r in run(tmp, config(tmp, scene, cam, bandwidth), seconds, pin=False) if r["valid"]]
    rows = rows[len(rows) // 5:]
    shutil.rmtree(tmp, ignore_errors=True)
    t = [r["t_mono"] for r in rows]
    e_kf, e_fd, z = [], [], []
    for i in range(1, len(rows) - 1):
        truth = true_rate(t[i - 1:i + 2], [r["truth"] for r in rows[i - 1:i + 2]])
        e_fd.append((rows[i]["angle"] - rows[i - 1]["angle"]) / (t[i] - t[i - 1]) - truth)
        if rows[i]["rate_valid"]:
            e_kf.append(rows[i]["rate"] - truth)
            z.append(e_kf[-1] / rows[i]["rate_sigma"])
    ang_err = rms([r["angle"] - r["truth"] for r in rows])
    return {"fps_seen": (len(t) - 1) / (t[-1] - t[0]), "n": len(t), "fd": rms(e_fd),
            "fd_max": max(map(abs, e_fd)), "kf": rms(e_kf), "kf_max": max(map(abs, e_kf)),
            "honesty": rms(z), "known": len(e_kf), "ang_rms": ang_err,
            "peak_rate": ampl * 2 * math.pi * freq, "bandwidth": bandwidth}


def main():
    if not os.path.exists(GONIOD):
        sys.exit(f"daemon_bench: {GONIOD} not found; build first")
    scene640 = os.path.join(SRC, "config", "calibration", "synthetic-rudder.yaml")
    tmp = tempfile.mkdtemp(prefix="goniod-scene-")
    subprocess.run([GONIO, "simulate", "--out", tmp, "--placement", "oblique", "--distortion", "mild",
                    "--size", "1280x960", "--points-only", "--quiet"], check=True)
    scene1280 = os.path.join(tmp, "truth_axis.yaml")
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} at start; goniod pinned to core 0\n")
    print("| image | camera | frames/s (tracking, one core) | answered | measurements | latency frame arrival -> CAN + Modbus, median / p99 (ms) | capture stamp -> CAN + Modbus, median / p99 (ms) | max angle error (deg) |")
    print("|---|---|---|---|---|---|---|---|")
    for scene, size, paced in ((scene640, "640x480", None), (scene640, "640x480", 500), (scene1280, "1280x960", None)):
        r = throughput(scene, size, SECONDS, paced)
        cam = f"paced {paced} fps" if paced else "as fast as measured"
        print(f"| {size} | {cam} | {r['fps']:.0f} | {100 * r['ok']:.1f} % | {r['n']} | {r['lat50']:.2f} / {r['lat99']:.2f} | {r['cap50']:.2f} / {r['cap99']:.2f} | {r['max_err']:.4f} |", flush=True)
    r = rate_error(scene640, SECONDS)
    print(f"\nRate error against the true rate, 640x480 paced at 20 fps ({r['fps_seen']:.0f} fps seen, "
          f"{r['n']} frames), sine 30 deg at 0.15 Hz (peak rate {r['peak_rate']:.1f} deg/s), angle RMS error "
          f"{r['ang_rms']:.4f} deg, rate_bandwidth_hz {r['bandwidth']}:\n")
    print("| rate estimate | total RMS error (deg/s) | max error (deg/s) | vs frame differencing |")
    print("|---|---|---|---|")
    print(f"| frame differencing of the published angles | {r['fd']:.4f} | {r['fd_max']:.3f} | 1 |")
    print(f"| goniod (vision::RateFilter) | {r['kf']:.4f} | {r['kf_max']:.3f} | {r['kf'] / r['fd']:.2f} |")
    print(f"\n(Rate sigma honesty, RMS(error / rate_sigma_deg_s): {r['honesty']:.2f} over {r['known']} "
          f"answers with a known rate.)")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
