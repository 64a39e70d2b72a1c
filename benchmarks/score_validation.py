#!/usr/bin/env python3
"""Runs wingbeat on a validation recording from an independent renderer as a new user would,
and scores the fit against that recording's truth.

A validation folder (README.txt, cam1..3/NNNNNN.png, calib/camN/pose_XX.png, truth/) holds
what a user knows and, apart, the truth. This script writes, under OUT:
  morphology.json   what a user would give: the body ellipsoids and hinges of truth/morphology
                    .json, the wing as "the whole outline traced around the hair brim" (the
                    membrane polygon pushed out to the envelope of the marginal hairs' tips)
                    with the membrane polygon as wing.membrane_xi_eta_mm;
  calibration/calibration_images.json
                    the board (10 x 7 inner corners, 0.30 mm), gravity in cam1's frame (the
                    README's g_W turned by the true cam1: a level beside the rig), the calib/
                    images;
  recording.json    the frames, 10 kHz, 20 us shutter, 8 bit;
  truth/truth.json, truth/cameras_true.json
                    truth/kinematics.csv and truth/cameras.json in wingbeat's truth format, so
                    that `wingbeat fit` scores itself against them: it relates the truth's world
                    to the calibration's through the true cameras and compares every frame's
                    wing angles in the truth's stroke plane (frame k of the recording is row
                    k of kinematics.csv, both at the exposure centre k / fps).
Then `run` calibrates (`wingbeat calibrate`) and fits (`wingbeat fit`, automatic start), and
prints the fit's accuracy table.

The truth's d_m / R is relative to the membrane's R with the bending zero at the membrane
tip, the fit's to the longer outline's: the d_m column compares the two only roughly.

Usage:
  benchmarks/score_validation.py prepare VALIDATION_DIR OUT
  benchmarks/score_validation.py run VALIDATION_DIR OUT [--wingbeat build/app/wingbeat]
                                 [-- extra arguments for wingbeat fit]
"""

import argparse
import csv
import json
import math
import os
import subprocess
import sys


def quat_from_matrix(r):
    """(w, x, y, z) of a 3x3 rotation matrix (lists)."""
    t = r[0][0] + r[1][1] + r[2][2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return [0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s]
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + r[i][i] - r[j][j] - r[k][k]) * 2
    q = [0.0] * 4
    q[0] = (r[k][j] - r[j][k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (r[j][i] + r[i][j]) / s
    q[1 + k] = (r[k][i] + r[i][k]) / s
    return q


def hair_brim_outline(membrane, hairs):
    """The membrane polygon pushed out along its normals to the envelope of the hair tips.

    Each hair end point is assigned to its nearest membrane vertex and pushes that vertex out
    by its distance along the vertex normal; a running maximum over +-3 vertices (about one hair
    spacing each side) then traces the envelope as a user following the tips would."""
    n = len(membrane)
    area2 = sum(membrane[i][0] * membrane[(i + 1) % n][1] - membrane[(i + 1) % n][0] * membrane[i][1]
                for i in range(n))
    orient = 1.0 if area2 > 0 else -1.0  # counter-clockwise in (xi, eta): outward = right of travel
    normals = []
    for i in range(n):
        a, b = membrane[i - 1], membrane[(i + 1) % n]
        tx, ty = b[0] - a[0], b[1] - a[1]
        length = math.hypot(tx, ty) or 1.0
        normals.append((orient * ty / length, -orient * tx / length))
    push = [0.0] * n
    for h in hairs:
        for p in ((h[0], h[1]), (h[2], h[3])):
            i = min(range(n), key=lambda k: (membrane[k][0] - p[0]) ** 2 + (membrane[k][1] - p[1]) ** 2)
            d = (p[0] - membrane[i][0]) * normals[i][0] + (p[1] - membrane[i][1]) * normals[i][1]
            push[i] = max(push[i], d)
    envelope = [max(push[(i + k) % n] for k in range(-3, 4)) for i in range(n)]
    out = []
    for i in range(n):
        x = membrane[i][0] + envelope[i] * normals[i][0]
        y = membrane[i][1] + envelope[i] * normals[i][1]
        out.append([max(0.0, x), y])
    return out


def write_json(path, value):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(value, f, indent=1)


def morphology(truth_morph):
    body = truth_morph["body"]
    ellipsoids = [{
        "name": e["name"],
        "center_b": e["center_B"],
        "semi_axes_mm": e["semi_axes_along_xb_yb_zb"],
        "body_from_ellipsoid_wxyz": [1.0, 0.0, 0.0, 0.0],
    } for e in body["ellipsoids"]]
    membrane = truth_morph["planform"]["polygon_xi_eta_mm"]
    hairs = truth_morph["marginal_hairs"]["segments_xi0_eta0_xi1_eta1_mm"]
    return {
        "format": "wingbeat-morphology",
        "conventions": "wingbeat-conventions-1",
        "name": "validation",
        "units": "mm",
        "body": {
            "ellipsoids": ellipsoids,
            "head_b": body["head_point_H_B"],
            "abdomen_tip_b": body["abdomen_tip_A_B"],
            "left_hinge_b": body["hinge_left_B"],
            "right_hinge_b": body["hinge_right_B"],
            "hinge_distance_mm": body["l_r_mm"],
        },
        "wing": {
            "planform_xi_eta_mm": hair_brim_outline(membrane, hairs),
            "membrane_xi_eta_mm": membrane,
        },
    }


def gravity_in_cam1(src):
    """g in cam1's frame, as a user measures it beside the rig (a level on the camera): the
    README's g_W turned by the true cam1's rotation."""
    t = json.load(open(os.path.join(src, "truth", "cameras.json")))
    r = t["cameras"]["cam1"]["R_cam_from_world"]
    g = t["gravity_W"]
    return [sum(r[i][k] * g[k] for k in range(3)) for i in range(3)]


def calibration_images(src, out, g_cam1, cams):
    poses = sorted({f for c in cams for f in os.listdir(os.path.join(src, "calib", c))
                    if f.endswith(".png")})
    return {
        "format": "wingbeat-calibration-images",
        "version": 1,
        # What the README lets a user estimate: ~175 mm working distance over a field of view of
        # ~7 mm on 896 px (7.8 um/px at the insect).
        "cameras": [{"name": c, "folder": os.path.relpath(os.path.join(src, "calib", c),
                                                         os.path.join(out, "calibration")),
                     "nominal_focal_px": 175.0 / (7.0 / 896)}
                    for c in cams],
        "target": {"type": "chessboard", "cols": 10, "rows": 7, "pitch_mm": 0.30},
        "gravity": {"direction": g_cam1, "frame": "cam1"},
        "poses": poses,
    }


def recording(src, out, cams, n_frames):
    return {
        "format": "wingbeat-recording",
        "version": 1,
        "name": os.path.basename(os.path.normpath(src)),
        "calibration": "calibration.json",
        "morphology": "morphology.json",
        "truth": "truth/truth.json",
        "gravity_W": [0.0, 0.0, -1.0],  # the calibration's world: gravity along -Z
        "air_kinematic_viscosity_m2_s": 1.56e-5,
        "cameras": [{
            "name": c, "bit_depth": 8, "frame_offset": 0, "frame_rate_hz": 10000.0,
            "shutter_s": 20e-6,
            "source": {"type": "image_sequence", "folder": os.path.relpath(os.path.join(src, c), out),
                       "pattern": "%06d.png", "first_number": 0},
        } for c in cams],
        "frames": n_frames,
    }


def truth_json(src, truth_morph, g_w):
    rows = list(csv.DictReader(open(os.path.join(src, "truth", "kinematics.csv"))))
    beta = float(rows[0]["beta_deg"])
    frames = []
    for r in rows:
        f = float
        frames.append({
            "frame": int(r["frame"]), "time_s": f(r["time_s"]),
            "world_from_body": {
                "rotation_wxyz": [f(r["body_qw"]), f(r["body_qx"]), f(r["body_qy"]), f(r["body_qz"])],
                "translation_mm": [f(r["body_x"]), f(r["body_y"]), f(r["body_z"])]},
            "wings": {side: {"phi_deg": f(r["phi_" + s]), "theta_deg": f(r["theta_" + s]),
                             "psi_deg": f(r["psi_" + s]), "dm_over_R": f(r["dm_over_R_" + s])}
                      for side, s in (("right", "R"), ("left", "L"))},
        })
    summary = json.load(open(os.path.join(src, "truth", "summary.json")))
    return {
        "format": "wingbeat-synth-truth", "version": 1, "conventions": "wingbeat-conventions-1",
        "stroke_plane_deg": beta, "gravity_W": g_w, "frame_rate_hz": 10000.0,
        "wingbeat_frequency_hz": summary.get("n_Hz_mean", 0.0),
        "stroke_amplitude_deg": {"right": summary.get("Phi_deg_mean", 0.0),
                                 "left": summary.get("Phi_deg_mean", 0.0)},
        "advance_ratio_J": summary.get("J", 0.0),
        "wing_length_mm": truth_morph["planform"]["R_mm"],
        "frames": frames,
    }


def true_cameras(src):
    t = json.load(open(os.path.join(src, "truth", "cameras.json")))
    cams = []
    for name in sorted(t["cameras"]):
        c = t["cameras"][name]
        k = c["K"]
        d = c["distortion"] + [0.0] * (5 - len(c["distortion"]))
        cams.append({
            "name": name, "image_size": [c["width"], c["height"]], "model": "pinhole-brown",
            "intrinsics": {"fx": k[0][0], "fy": k[1][1], "cx": k[0][2], "cy": k[1][2],
                           "k1": d[0], "k2": d[1], "p1": d[2], "p2": d[3], "k3": d[4]},
            "cam_from_world": {"rotation_wxyz": quat_from_matrix(c["R_cam_from_world"]),
                               "translation_mm": c["t_cam_from_world"]},
        })
    return {"format": "wingbeat-calibration", "version": 1, "gravity_W": t["gravity_W"], "cameras": cams}


def prepare(src, out):
    cams = ["cam1", "cam2", "cam3"]
    truth_morph = json.load(open(os.path.join(src, "truth", "morphology.json")))
    g_w = json.load(open(os.path.join(src, "truth", "cameras.json")))["gravity_W"]
    n_frames = len([f for f in os.listdir(os.path.join(src, "cam1")) if f.endswith(".png")])
    write_json(os.path.join(out, "morphology.json"), morphology(truth_morph))
    write_json(os.path.join(out, "calibration", "calibration_images.json"),
               calibration_images(src, out, gravity_in_cam1(src), cams))
    rec = recording(src, out, cams, n_frames)
    rec.pop("frames")
    write_json(os.path.join(out, "recording.json"), rec)
    write_json(os.path.join(out, "truth", "truth.json"), truth_json(src, truth_morph, g_w))
    write_json(os.path.join(out, "truth", "cameras_true.json"), true_cameras(src))
    print("prepared", out)


def run(src, out, wingbeat, fit_args):
    prepare(src, out)
    subprocess.run([wingbeat, "calibrate", os.path.join(out, "calibration", "calibration_images.json"),
                    "-o", os.path.join(out, "calibration.json"), "--force"], check=True)
    cmd = [wingbeat, "fit", os.path.join(out, "recording.json"), "-o", os.path.join(out, "fits.json"),
           "--force", "--wingbeats", "0", "--errors", os.path.join(out, "errors.csv")] + fit_args
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd).returncode


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=["prepare", "run"])
    ap.add_argument("validation_dir")
    ap.add_argument("out")
    ap.add_argument("--wingbeat", default="build/app/wingbeat")
    ap.add_argument("fit_args", nargs="*", help="after --: extra arguments for wingbeat fit")
    a = ap.parse_args()
    if a.action == "prepare":
        prepare(a.validation_dir, a.out)
        return 0
    return run(a.validation_dir, a.out, a.wingbeat, a.fit_args)


if __name__ == "__main__":
    sys.exit(main())
