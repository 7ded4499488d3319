#!/usr/bin/env python3
"""Adversarial scene suite of issue 6 ("never a wrong angle marked ok").

Renders the scenes (build/bin/adversarial), then for each one does what a user does:
`gonio calibrate axis` from the clean calibration views of its rig (intrinsics from the
sequence), `gonio measure --images test --out angles.csv`, and scores angles.csv against the
scene's truth.csv. Prints a Markdown table, then every check that failed and why; exits 1 if
any check failed, 77 if --skip-without STATUS was given and this gonio does not know STATUS.

  bench/adversarial.py [--build DIR] [--out DIR] [--scenes a,b] [--size WxH] [--frames N]
                       [--calib-frames M] [--seeds K] [--alarm-frames N] [--skip-without STATUS]

Checks per scene:
  wrong_ok   0 answers `ok` off by more than max(5 reported sigma, 0.05 deg), or `ok` where
             no angle is right (mirrored image, another board)
  statuses   every frame's status is one its truth.csv `expect` column allows (a fault frame
             whose list lacks `ok` must be refused with the status that names the fault)
  alarm      moved-camera scenes with alarm_required=1: N consecutive calibration_mismatch
             frames (N = --alarm-frames, the goniod default 5) within 10 frames of the move
  summary    moved-camera scenes with calibration_mismatch frames: `gonio measure` says so on
             stderr (a line naming the calibration and "mismatch" or "fit")
  sign       edge-on seeds: the answers' sign relative to the truth is +1 for every seed
"""
import argparse
import collections
import csv
import math
import os
import subprocess
import sys
import time

WRONG_DEG = 0.05
WRONG_SIGMAS = 5.0
ALARM_WITHIN = 10


def run(cmd, log=None):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if log:
        with open(log, "w") as f:
            f.write(p.stdout + p.stderr)
    return p


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_meta(path):
    meta = {}
    with open(path) as f:
        for line in f:
            k, _, v = line.rstrip("\n").partition("=")
            meta[k] = v
    return meta


def wrap(d):
    return (d + 180.0) % 360.0 - 180.0


class Check:
    def __init__(self, name, ok, detail):
        self.name, self.ok, self.detail = name, ok, detail


def calibrate(gonio, calib_dir, cache):
    """Axis calibration of a rig, once per rig; returns (axis.yaml or None, message)."""
    if calib_dir in cache:
        return cache[calib_dir]
    axis = os.path.join(calib_dir, "axis.yaml")
    p = run([gonio, "calibrate", "axis", "--target", os.path.join(calib_dir, "target.yaml"),
             "--images", os.path.join(calib_dir, "calib"), "--out", axis, "--quiet"],
            os.path.join(calib_dir, "calibrate.log"))
    cache[calib_dir] = (axis if p.returncode == 0 else None, p.stderr.strip())
    return cache[calib_dir]


def alarm_frame(statuses, start, n):
    """Index of the frame at which n consecutive calibration_mismatch frames are reached."""
    run_len = 0
    for i in range(start, len(statuses)):
        run_len = run_len + 1 if statuses[i] == "calibration_mismatch" else 0
        if run_len >= n:
            return i
    return None


def score_frames(truth, angles):
    """Per-frame comparison; returns a dict of the scene's figures."""
    by_frame = {r["frame"]: r for r in angles}
    s = {"frames": len(truth), "ok": 0, "wrong": [], "unexpected": [], "errors": [],
         "refused": collections.Counter(), "statuses": [], "signs": [], "z": []}
    for t in truth:
        a = by_frame.get(t["frame"])
        status = a["status"] if a else "missing"
        s["statuses"].append(status)
        allowed = t["expect"].split("|")
        if status not in allowed:
            s["unexpected"].append(f"{t['frame']}: {status} (expected {t['expect']})")
        if status != "ok":
            if t["fault"] == "1":
                s["refused"][status] += 1
            continue
        s["ok"] += 1
        angle, sigma = float(a["angle_deg"]), float(a["sigma_deg"])
        if t["has_truth"] != "1":
            s["wrong"].append(f"{t['frame']}: ok {angle:+.3f} deg where no angle is right")
            continue
        truth_deg = float(t["angle_deg"])
        err = wrap(angle - truth_deg)
        s["errors"].append(abs(err))
        s["z"].append(abs(err) / sigma if sigma > 0 else math.inf)
        if abs(truth_deg) > 5:
            s["signs"].append(1 if abs(wrap(angle - truth_deg)) < abs(wrap(angle + truth_deg))
                              else -1)
        if abs(err) > max(WRONG_SIGMAS * sigma, WRONG_DEG):
            s["wrong"].append(f"{t['frame']}: ok {angle:+.4f} deg, truth {truth_deg:+.4f}, "
                              f"error {err:+.4f}, sigma {sigma:.4f}")
    return s


def moved_checks(meta, s, stderr, alarm_n, knows_mismatch):
    """Latencies (1 = the first frame after the move) and the alarm and summary checks."""
    fault = int(meta["fault_frame"])
    st = s["statuses"]
    first = next((i for i in range(fault, len(st)) if st[i] != "ok"), None)
    alarm = alarm_frame(st, fault, alarm_n)
    s["first_refusal"] = "-" if first is None else str(first - fault + 1)
    s["alarm"] = "-" if alarm is None else str(alarm - fault + 1)
    checks = []
    why = "" if knows_mismatch else " (this gonio has no calibration_mismatch status)"
    if meta.get("alarm_required") == "1":
        ok = alarm is not None and alarm - fault + 1 <= ALARM_WITHIN
        when = "never raised" if alarm is None else f"raised {s['alarm']} frames after the move"
        checks.append(Check("alarm", ok, f"alarm {when}, needed within {ALARM_WITHIN} "
                            f"({alarm_n} consecutive calibration_mismatch)" + ("" if ok else why)))
    if "calibration_mismatch" in st:
        said = any("calibration" in line.lower() and ("mismatch" in line.lower() or "fit" in
                                                      line.lower()) for line in stderr.splitlines())
        checks.append(Check("summary", said, "gonio measure stderr "
                            + ("mentions" if said else "does not mention") + " the calibration"))
    return checks


def score_scene(gonio, out, name, cache, alarm_n, knows_mismatch):
    d = os.path.join(out, name)
    meta = read_meta(os.path.join(d, "scene.txt"))
    truth = read_csv(os.path.join(d, "truth.csv"))
    axis, msg = calibrate(gonio, os.path.join(out, meta["calib"]), cache)
    if axis is None:
        return meta, None, [Check("calibration", False, f"calibrate axis failed: {msg}")]
    angles_csv = os.path.join(d, "angles.csv")
    t0 = time.time()
    p = run([gonio, "measure", "--calibration", axis, "--images", os.path.join(d, "test"),
             "--out", angles_csv], os.path.join(d, "measure.log"))
    if p.returncode != 0:
        return meta, None, [Check("measure", False, f"gonio measure failed: {p.stderr.strip()}")]
    s = score_frames(truth, read_csv(angles_csv))
    s["seconds"] = time.time() - t0
    why = ""
    if not knows_mismatch and any("calibration_mismatch" in u for u in s["unexpected"]):
        why = " (this gonio has no calibration_mismatch status)"
    checks = [Check("wrong_ok", not s["wrong"], f"{len(s['wrong'])} wrong ok: "
                    + "; ".join(s["wrong"][:4])),
              Check("statuses", not s["unexpected"], f"{len(s['unexpected'])} frames with a "
                    "status the fault does not allow" + why + ": "
                    + "; ".join(s["unexpected"][:4]))]
    s["first_refusal"] = s["alarm"] = ""
    if meta["kind"] == "moved":
        checks += moved_checks(meta, s, p.stderr, alarm_n, knows_mismatch)
    return meta, s, checks


def fmt_err(errors):
    if not errors:
        return "-", "-"
    return f"{max(errors):.4f}", f"{math.sqrt(sum(e * e for e in errors) / len(errors)):.4f}"


def table_row(name, meta, s, checks):
    failed = [c.name for c in checks if not c.ok]
    verdict = "pass" if not failed else "**FAIL** (" + ", ".join(failed) + ")"
    if s is None:
        return f"| {name} | {meta['kind']} | - | - | - | - | - | - | - | - | - | - | {verdict} |"
    refused = ", ".join(f"{k} {v}" for k, v in sorted(s["refused"].items())) or "-"
    mx, rms = fmt_err(s["errors"])
    z = f"{max(s['z']):.1f}" if s["z"] else "-"
    return (f"| {name} | {meta['kind']} | {s['frames']} | {s['ok']} | {len(s['wrong'])} | "
            f"{refused} | {len(s['unexpected'])} | {s['first_refusal'] or '-'} | "
            f"{s['alarm'] or '-'} | {mx} | {rms} | {z} | {verdict} |")


def sign_check(results):
    """Edge-on seeds: the majority sign of every seed's ok answers must be +1."""
    signs = {}
    for name, meta, s, _ in results:
        if meta.get("group") == "edge_on" and s is not None:
            v = sum(s["signs"])
            signs[int(meta["seed"])] = 0 if not s["signs"] else (1 if v > 0 else -1)
    if not signs:
        return None, ""
    neg = sorted(k for k, v in signs.items() if v < 0)
    none = sorted(k for k, v in signs.items() if v == 0)
    ok = not neg and not none
    detail = (f"{sum(v > 0 for v in signs.values())} of {len(signs)} seeds +1; negated: "
              f"{neg or 'none'}; no signed answer: {none or 'none'}")
    return Check("sign", ok, detail), detail


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(here, "..", "build"))
    ap.add_argument("--out", default=None, help="scene folder (default BUILD/bench-adversarial)")
    ap.add_argument("--scenes", default="", help="comma-separated scene names (default: all)")
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--calib-frames", type=int, default=12)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--alarm-frames", type=int, default=5)
    ap.add_argument("--skip-without", default="",
                    help="exit 77 (skipped) if this gonio does not know this status")
    a = ap.parse_args()
    gonio = os.path.join(a.build, "bin", "gonio")
    renderer = os.path.join(a.build, "bin", "adversarial")
    out = a.out or os.path.join(a.build, "bench-adversarial")
    for exe in (gonio, renderer):
        if not os.access(exe, os.X_OK):
            sys.exit(f"adversarial.py: error: {exe} not found; build it (ninja -C BUILD gonio "
                     "adversarial)")
    with open(gonio, "rb") as f:
        binary = f.read()
    knows_mismatch = b"calibration_mismatch" in binary
    if a.skip_without and a.skip_without.encode() not in binary:
        print(f"SKIPPED: {gonio} has no '{a.skip_without}' status yet (issue 6 in progress); "
              "these checks need it")
        sys.exit(77)

    cmd = [renderer, "--out", out, "--size", a.size, "--frames", str(a.frames),
           "--calib-frames", str(a.calib_frames), "--seeds", str(a.seeds)]
    if a.scenes:
        cmd += ["--scenes", a.scenes]
    p = run(cmd)
    if p.returncode != 0:
        sys.exit(f"adversarial.py: rendering failed: {p.stderr.strip()}")
    names = [line.split()[1] for line in p.stderr.splitlines() if line.startswith("adversarial: ")]

    cache, results = {}, []
    for name in names:
        meta, s, checks = score_scene(gonio, out, name, cache, a.alarm_frames, knows_mismatch)
        results.append((name, meta, s, checks))

    print(f"gonio {'knows' if knows_mismatch else 'does NOT know'} the calibration_mismatch "
          f"status; alarm = {a.alarm_frames} consecutive calibration_mismatch frames; wrong = ok "
          f"and off by > max({WRONG_SIGMAS:g} sigma, {WRONG_DEG} deg)\n")
    print("| scene | kind | frames | ok | wrong ok | refused fault frames (status count) | "
          "unexpected status | frames to 1st refusal | frames to alarm | max err ok (deg) | "
          "RMS err ok (deg) | max err/sigma ok | verdict |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, meta, s, checks in results:
        print(table_row(name, meta, s, checks))
    sign, detail = sign_check(results)
    failures = [(n, c) for n, _, _, cs in results for c in cs if not c.ok]
    if sign is not None:
        print(f"\nedge-on sign over the seeds: {detail}")
        if not sign.ok:
            failures.append(("edge_on", sign))
    print(f"\n{len(failures)} failed checks" + (":" if failures else ""))
    for n, c in failures:
        print(f"- {n} {c.name}: {c.detail}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
