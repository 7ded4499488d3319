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
2. Rate noise: a paced 200 fps camera on a 1 Hz, 2 deg sine (pre-rendered,
   one frame per 5 ms of trajectory time), the Kalman rate against frame
   differencing of the same angles. Noise = the part caused by the angle
   noise: frame differencing minus differencing of the true angles; the
   Kalman rate minus the same filter run on the true angles (its lag on the
   sine is not noise and is reported separately).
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


def config(tmp, scene, camera_block, accel=1.0):
    return f"""
state_dir: {tmp}/state
stale_timeout_ms: 500
session_log: {tmp}/session.csv
axes:
  - name: rudder
    calibration: {scene}
    camera:
{camera_block}
    rate: {{accel_noise_deg_s2: {accel}}}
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


def kalman_on(times, zs, sigmas, accel):
    """The same constant-velocity filter as vision::RateFilter (no jump logic)."""
    q = accel * accel
    x = [zs[0], 0.0]
    P = [[sigmas[0] ** 2, 0.0], [0.0, 1e4]]
    out = [0.0]
    for i in range(1, len(times)):
        dt = times[i] - times[i - 1]
        xp = [x[0] + dt * x[1], x[1]]
        P00 = P[0][0] + dt * (P[1][0] + P[0][1]) + dt * dt * P[1][1] + q * dt ** 3 / 3
        P01 = P[0][1] + dt * P[1][1] + q * dt * dt / 2
        P11 = P[1][1] + q * dt
        S = P00 + max(sigmas[i] ** 2, 1e-14)
        K0, K1 = P00 / S, P01 / S
        y = zs[i] - xp[0]
        x = [xp[0] + K0 * y, xp[1] + K1 * y]
        P = [[P00 - K0 * P00, P01 - K0 * P01], [P01 - K1 * P00, P11 - K1 * P01]]
        out.append(x[1])
    return out


def rate_noise(scene, seconds):
    tmp = tempfile.mkdtemp(prefix="goniod-rate-")
    fps, freq, ampl = 200, 1.0, 2.0
    accel_deg = 1.0  # the shipped config's rate.accel_noise_deg_s2
    cam = f"""      backend: synthetic
      fps: {fps}
      synthetic:
        scene: {scene}
        mode: ring
        ring_frames: {int(fps / freq)}
        render: {{blur_px: 0.8, noise_grey: 1.5}}
        trajectory: {{kind: sine, amplitude_deg: {ampl}, frequency_hz: {freq}}}"""
    rows = [r for r in run(tmp, config(tmp, scene, cam, accel=accel_deg), seconds) if r["valid"]]
    rows = rows[len(rows) // 5:]
    shutil.rmtree(tmp, ignore_errors=True)
    d = math.radians
    t = [r["t_mono"] for r in rows]
    z = [d(r["angle"]) for r in rows]
    zt = [d(r["truth"]) for r in rows]
    sg = [d(r["sigma"]) for r in rows]
    fd = [(z[i] - z[i - 1]) / (t[i] - t[i - 1]) for i in range(1, len(t))]
    fdt = [(zt[i] - zt[i - 1]) / (t[i] - t[i - 1]) for i in range(1, len(t))]
    fd_noise = math.sqrt(sum((a - b) ** 2 for a, b in zip(fd, fdt)) / len(fd))
    kf_truth = kalman_on(t, zt, sg, d(accel_deg))
    warm = 50
    kf = [d(r["rate"]) for r in rows]
    kf_noise = math.sqrt(sum((a - b) ** 2 for a, b in zip(kf[warm:], kf_truth[warm:])) / (len(kf) - warm))
    # lag of the filter itself on the sine: its rate on the true angles vs the true rate
    w = 2 * math.pi * freq
    # the true rate at each frame from the trajectory phase of its truth angle is ambiguous;
    # use central differences of the true angles instead
    tr = [(zt[i + 1] - zt[i - 1]) / (t[i + 1] - t[i - 1]) for i in range(1, len(t) - 1)]
    lag = math.sqrt(sum((kf_truth[i] - tr[i - 1]) ** 2 for i in range(warm, len(t) - 1)) / (len(t) - 1 - warm))
    ang_err = math.sqrt(sum((a - b) ** 2 for a, b in zip(z, zt)) / len(z))
    return {"fps_seen": (len(t) - 1) / (t[-1] - t[0]), "n": len(t), "fd": math.degrees(fd_noise),
            "kf": math.degrees(kf_noise), "lag": math.degrees(lag), "ang_rms": math.degrees(ang_err),
            "peak_rate": ampl * w, "accel": accel_deg}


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
    r = rate_noise(scene640, SECONDS)
    print(f"\nRate noise, 640x480 paced at 200 fps ({r['fps_seen']:.0f} fps seen, {r['n']} frames), "
          f"sine 2 deg at 1 Hz (peak rate {r['peak_rate']:.1f} deg/s), angle RMS error {r['ang_rms']:.4f} deg, "
          f"Kalman accel noise {r['accel']} deg/s^2/sqrt(Hz):\n")
    print("| rate estimate | noise RMS (deg/s) | vs frame differencing |")
    print("|---|---|---|")
    print(f"| frame differencing (Molina Saqui 2020, eq. 4.11) | {r['fd']:.4f} | 1 |")
    print(f"| Kalman (vision::RateFilter) | {r['kf']:.4f} | {r['fd'] / r['kf']:.1f}x lower |")
    print(f"\n(The Kalman filter's own lag on this sine, on noise-free angles: {r['lag']:.4f} deg/s RMS.)")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
