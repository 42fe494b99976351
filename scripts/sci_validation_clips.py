#!/usr/bin/python3
"""Writes held-out video-SCI clips for choosing pnp-ffdnet's settings off the benchmark.

The SCI benchmark scenes (traffic, runner, drop) are the test; a setting chosen by their PSNR
is fitted to them. These clips come from the videos that Debian packages ship (opencv-doc,
python3-imageio): 8 consecutive frames from two points of each video, its centre 256x256
crop in gray, 8 random binary masks (p = 0.5, fixed seed) and the measurement they give, in
the benchmark's .mat layout (mask, meas, orig as uint8/uint16, rows x columns x frames), so
that `cup-bench sci --file CLIP.mat` reads them as it reads a benchmark scene.

The denoiser's training took every 10th to 30th frame of these videos (data.py), so at most
one frame of a clip was a training patch's source; the clips judge the solver's settings, not
the denoiser.

    /usr/bin/python3 scripts/sci_validation_clips.py OUT_DIR
"""
import argparse
import os
import sys

import cv2
import numpy as np
import scipy.io

OPENCV_DATA = "/usr/share/doc/opencv-doc/examples/data"
VIDEOS = {
    "vtest": OPENCV_DATA + "/vtest.avi",
    "tree": OPENCV_DATA + "/tree.avi",
    "megamind": OPENCV_DATA + "/Megamind.avi",
    "cockatoo": "/usr/lib/python3/dist-packages/imageio/resources/images/cockatoo.mp4",
}
FRAMES = 8
SIZE = 256
SEED = 20261221


def gray_frames(path):
    capture = cv2.VideoCapture(path)
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            return frames
        frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))


def centre_crop(frame):
    height, width = frame.shape
    scale = SIZE / min(height, width)
    if scale > 1:  # tree.avi is 240 rows high
        frame = cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        height, width = frame.shape
    top, left = (height - SIZE) // 2, (width - SIZE) // 2
    return frame[top:top + SIZE, left:left + SIZE]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", help="folder for the clips (created)")
    args = parser.parse_args()
    missing = [p for p in VIDEOS.values() if not os.path.exists(p)]
    if missing:
        sys.exit("missing %s: run scripts/setup --training (opencv-doc, python3-imageio)"
                 % ", ".join(missing))
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(SEED)
    for name, path in VIDEOS.items():
        frames = gray_frames(path)
        for part, start in enumerate([len(frames) // 3 + 1, 2 * len(frames) // 3 + 1]):
            orig = np.stack([centre_crop(f) for f in frames[start:start + FRAMES]], 2)
            mask = (rng.random((SIZE, SIZE, FRAMES)) < 0.5).astype(np.uint8)
            meas = (orig.astype(np.float64) * mask).sum(2, keepdims=True).astype(np.uint16)
            out = os.path.join(args.out, "%s%d.mat" % (name, part))
            scipy.io.savemat(out, {"mask": mask, "meas": meas, "orig": orig.astype(np.uint8)})
            print("%s: frames %d-%d of %s" % (out, start, start + FRAMES - 1, path))


if __name__ == "__main__":
    main()
