#!/usr/bin/python3
"""Runs pnp-ffdnet over the held-out SCI clips for several values of one setting.

Prints, per clip, gap-tv's PSNR and pnp-ffdnet's PSNR / SSIM at each value, then the mean
and the median PSNR over the clips: the figures by which README's "Learned denoiser" chose
`joint_tv` (the clips: scripts/sci_validation_clips.py).

    /usr/bin/python3 scripts/sci_validation_sweep.py CLIP_DIR [--joint-tv 0 0.05 0.1 ...]
"""
import argparse
import glob
import json
import os
import statistics
import subprocess
import sys

BENCH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "bin", "cup-bench")


def run(clip, *args):
    out = subprocess.run([BENCH, "sci", "--file", clip, "--json", *args],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("clips", help="folder written by sci_validation_clips.py")
    parser.add_argument("--joint-tv", nargs="+", type=float, default=[0, 0.05, 0.1, 0.15, 0.2])
    args = parser.parse_args()
    clips = sorted(glob.glob(os.path.join(args.clips, "*.mat")))
    if not clips:
        sys.exit("no .mat clips in %s: run scripts/sci_validation_clips.py %s first"
                 % (args.clips, args.clips))
    psnr = {v: [] for v in args.joint_tv}
    print("clip | gap-tv | " + " | ".join("joint_tv %g" % v for v in args.joint_tv))
    for clip in clips:
        cells = ["%.2f" % run(clip, "--algorithm", "gap-tv")["psnr_db"]]
        for v in args.joint_tv:
            r = run(clip, "--algorithm", "pnp-ffdnet", "--joint-tv", str(v))
            psnr[v].append(r["psnr_db"])
            cells.append("%.2f / %.3f" % (r["psnr_db"], r["ssim"]))
        print(os.path.basename(clip) + " | " + " | ".join(cells), flush=True)
    print("mean | | " + " | ".join("%.2f" % statistics.mean(psnr[v]) for v in args.joint_tv))
    print("median | | " + " | ".join("%.2f" % statistics.median(psnr[v]) for v in args.joint_tv))


if __name__ == "__main__":
    main()
