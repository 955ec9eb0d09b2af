#!/usr/bin/env python3
"""The geometric rig (`voxrig rig --template none`) on noisy surfaces: joints, and how much of a
forearm a 60-degree elbow turn leaves behind.

The figure (`voxrig generate figure`, 15 true joints) with a surface as a thresholded scan has
one: the mask blurred (Gaussian, 1 voxel) plus Gaussian noise (amplitude AMP, blurred 0.7 voxel),
above one half, its largest piece. The elbow and the wrist are the humanoid template's on the
smooth figure; the noisy rig's joint nearest that elbow is turned by 60 degrees, and the forearm's
rest voxels (within two radii of the elbow-to-wrist segment, its first two radii left out) that
are still object afterwards are "left behind". Beside it: the surface's measures of noise
(`--json`'s surface_noise), the template `--template auto` picks with the votes it took, and the
rig with `--denoise on`.

usage: bench/rig_noise.py VOXRIG [--work DIR]
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

import numpy as np
from scipy import ndimage

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "build" / "python"))


def noisy(mask, amp, seed):
    rng = np.random.default_rng(seed)
    f = ndimage.gaussian_filter(mask.astype(np.float32), 1.0) + ndimage.gaussian_filter(
        rng.normal(0, amp, mask.shape).astype(np.float32), 0.7)
    out = f > 0.5
    lab, n = ndimage.label(out, structure=np.ones((3, 3, 3)))
    if n > 1:
        out = lab == 1 + int(np.argmax(ndimage.sum(out, lab, range(1, n + 1))))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("voxrig")
    ap.add_argument("--work")
    a = ap.parse_args()
    import voxrig  # noqa: E402  (the build's module)
    work = pathlib.Path(a.work or tempfile.mkdtemp(prefix="voxrig-noise-"))
    work.mkdir(parents=True, exist_ok=True)
    V = a.voxrig

    def run(*args):
        return subprocess.run([V, *map(str, args)], check=True, capture_output=True, text=True).stdout

    run("generate", "figure", "-o", work / "figure.nrrd", "-q")
    fig = voxrig.read(work / "figure.nrrd")
    smooth = np.asarray(fig.array) > 0
    run("rig", work / "figure.nrrd", "--template", "humanoid", "--thinness", "2", "-o", work / "truth.json", "-q")
    truth = {j["name"]: np.array(j["world"]) for j in json.loads(run("joints", work / "truth.json", "--json"))["joints"]}
    elbow, wrist = truth["elbow.L"], truth["wrist.L"]
    cases = [("smooth", smooth)] + [(f"noise {amp} seed {s}", noisy(smooth, amp, s)) for amp in (0.4, 0.5, 0.6)
                                    for s in (1, 2, 3)]
    print(f"{'surface':18s} {'joints':>6s} {'ends':>5s} {'elbow off mm':>12s} {'forearm left behind':>20s} "
          f"{'share':>6s} {'/100f':>6s} {'auto: template, votes':>22s} {'--denoise on: joints, template':>31s}")
    for tag, m in cases:
        vol = work / "case.nrrd"
        voxrig.write(vol, m.astype(np.uint8), spacing=fig.spacing, origin=fig.origin)
        out = json.loads(run("rig", vol, "--template", "none", "-o", work / "case_rig.json", "--json", "-q"))
        joints = json.loads(run("joints", work / "case_rig.json", "--json"))["joints"]
        near = min(joints, key=lambda j: np.linalg.norm(np.array(j["world"]) - elbow))
        off = float(np.linalg.norm(np.array(near["world"]) - elbow))
        d = wrist - elbow
        axis = np.cross(d, [0, 0, 1.0])
        axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-6 else np.array([1.0, 0, 0])
        (work / "turn.json").write_text(json.dumps({"format": "voxrig-pose", "rotations": [
            {"joint": near["name"], "axis": axis.tolist(), "angle": 60}]}))
        run("pose", work / "case_rig.json", "--pose", work / "turn.json", "-o", work / "turned.json", "-q")
        run("reconstruct", work / "turned.json", "-o", work / "turned.nrrd", "-q")
        posed = np.asarray(voxrig.read(work / "turned.nrrd").array) > 0
        z, y, x = np.nonzero(m)
        pts = np.stack([x, y, z], 1) * np.asarray(fig.spacing) + np.asarray(fig.origin)
        t = (pts - elbow) @ d / (d @ d)
        r = float(near["radius_mm"]) if near["radius_mm"] > 0 else 3.0
        dist = np.linalg.norm(pts - elbow - np.outer(t, d), axis=1)
        fore = (t > 0) & (t < 1) & (np.linalg.norm(pts - elbow, axis=1) > 2 * r) & (dist < 2 * r)
        left = float(posed[z[fore], y[fore], x[fore]].mean()) if fore.any() else float("nan")
        ends = sum(1 for j in joints if j["kind"] == "end")
        auto = json.loads(run("rig", vol, "-o", work / "auto_rig.json", "--json", "-q"))
        on = json.loads(run("rig", vol, "--template", "none", "--denoise", "on", "-o", work / "on_rig.json", "--json", "-q"))
        on_auto = json.loads(run("rig", vol, "--denoise", "on", "-o", work / "on_rig.json", "--json", "-q"))
        print(f"{tag:18s} {out['joints']:6d} {ends:5d} {off:12.1f} {100 * left:19.1f}% "
              f"{out['surface_noise']['one_voxel_share']:6.2f} {out['surface_noise']['one_voxel_per_100_faces']:6.2f} "
              f"{auto['template']:>18s}, {auto['denoise_votes']} {on['joints']:25d}, {on_auto['template']}")


if __name__ == "__main__":
    main()
