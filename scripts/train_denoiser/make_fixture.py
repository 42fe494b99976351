#!/usr/bin/python3
"""The fixture that checks cupd's C++ inference (OpenCV DNN, tiled) against PyTorch.

    /usr/bin/python3 scripts/train_denoiser/make_fixture.py

reads core/models/ffdnet-gray.onnx's weights into the PyTorch network (so the reference is a
second implementation, not OpenCV again) and runs it once over a whole 272x264 frame - larger
than the 256 tile on both axes, so the C++ side has to tile it. Writes tests/core/fixtures/
ffdnet_input_272x264.u8 (the noisy frame, 8-bit: value/255), ffdnet_clean_272x264.u8 (the same
crop before noise: scene content for the solver test) and ffdnet_output_272x264.f32
(float32 little-endian, row-major). Re-run after re-training the model.
"""
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import data  # noqa: E402
from ffdnet import from_onnx  # noqa: E402

H, W = 272, 264
SIGMA = 20.0 / 255.0


def main():
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=os.path.join(ROOT, "core", "models", "ffdnet-gray.onnx"))
    args = ap.parse_args()
    model = from_onnx(args.model)
    rng = np.random.default_rng(7)
    clean = data.load_gray("camera.png")[100:100 + H, 150:150 + W]
    noisy = np.clip(clean + SIGMA * rng.standard_normal(clean.shape), 0, 1)
    u8 = np.round(noisy * 255).astype(np.uint8)
    clean_u8 = np.round(clean * 255).astype(np.uint8)
    x = torch.from_numpy(u8.astype(np.float32) / 255.0)[None, None]
    with torch.no_grad():
        out = model(x, torch.full_like(x, SIGMA))[0, 0].numpy().astype("<f4")
    fixtures = os.path.join(ROOT, "tests", "core", "fixtures")
    u8.tofile(os.path.join(fixtures, "ffdnet_input_%dx%d.u8" % (H, W)))
    clean_u8.tofile(os.path.join(fixtures, "ffdnet_clean_%dx%d.u8" % (H, W)))
    out.tofile(os.path.join(fixtures, "ffdnet_output_%dx%d.f32" % (H, W)))
    print("fixture written: sigma %.6f, output range %.4f..%.4f" % (SIGMA, out.min(), out.max()))


if __name__ == "__main__":
    main()
