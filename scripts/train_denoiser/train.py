#!/usr/bin/python3
"""Trains the FFDNet-style denoiser on CPU and exports it for cupd (core/models/).

    /usr/bin/python3 scripts/train_denoiser/train.py --out core/models

writes ffdnet-gray.onnx (static 1x1xTxT inputs 'image' and 'sigma', folded BN, checked with
onnx.checker and against OpenCV DNN when cv2 is importable) and ffdnet-gray.json (recipe,
seed, data, validation PSNR). --smoke trains for a minute-sized run (the ctest).
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import data  # noqa: E402
from ffdnet import FFDNet, export_onnx, fold_bn, from_onnx  # noqa: E402


def psnr(a, b):
    return 10 * math.log10(1.0 / float(np.mean((a - b) ** 2)))


LOSSES = {
    "mse": lambda err: torch.mean(err ** 2),
    "l1": lambda err: torch.mean(torch.abs(err)),
}


def validate(model, sigmas, seed=1):
    """PSNR on the held-out images (camera, coffee as gray), fixed noise, per σ (0..1 units)."""
    rng = np.random.default_rng(seed)
    model.eval()
    out = {}
    with torch.no_grad():
        for s in sigmas:
            vals = []
            for name in data.VALIDATION:
                clean = data.load_gray(name)[:256, :256]
                noisy = clean + s * rng.standard_normal(clean.shape).astype(np.float32)
                x = torch.from_numpy(noisy)[None, None]
                den = model(x, torch.full_like(x, s))[0, 0].numpy()
                vals.append((psnr(noisy, clean), psnr(den, clean)))
            out["%g" % round(s * 255, 3)] = {"noisy_db": round(float(np.mean([v[0] for v in vals])), 2),
                                             "denoised_db": round(float(np.mean([v[1] for v in vals])), 2)}
    return out


def load_exported(path, depth, width):
    """The net of an exported model, to fine-tune, and the recipe that made it."""
    model = from_onnx(path)
    if (model.depth, model.width) != (depth, width):
        sys.exit("%s has depth %d, width %d: give --depth %d --width %d" %
                 (path, model.depth, model.width, model.depth, model.width))
    recipe = {"model": os.path.basename(path)}
    recipe_path = os.path.splitext(path)[0] + ".json"
    if os.path.exists(recipe_path):
        with open(recipe_path) as f:
            earlier = json.load(f)
        recipe.update({k: earlier[k] for k in ("command", "seed", "iterations", "training_seconds",
                                                "optimizer", "validation", "resumed_from")
                       if k in earlier})
    return model, recipe


def earlier_training_seconds(recipe):
    """The training time of the runs a resumed model came from, all of them."""
    total = 0.0
    while recipe:
        total += recipe.get("training_seconds", 0.0)
        recipe = recipe.get("resumed_from")
    return total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="core/models")
    ap.add_argument("--name", default="ffdnet-gray")
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--width", type=int, default=32)
    ap.add_argument("--iterations", type=int, default=3600)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--patch", type=int, default=64)
    ap.add_argument("--sigma-max", type=float, default=55.0, help="in 1/255 units")
    ap.add_argument("--low-sigma-share", type=float, default=0.4,
                    help="share of patches whose σ is drawn from [0, --low-sigma-max] instead")
    ap.add_argument("--low-sigma-max", type=float, default=15.0, help="in 1/255 units")
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--tile", type=int, default=256)
    ap.add_argument("--seed", type=int, default=20261213)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-minutes", type=float, default=0,
                    help="wall-time budget: the learning-rate decay follows whichever of iterations "
                         "or time runs out first, and training stops there (0 = iterations only)")
    ap.add_argument("--loss", choices=sorted(LOSSES), default="mse",
                    help="l1 was tried: no better at σ ≤ 12/255 and 0.5 dB worse at 25-50")
    ap.add_argument("--resume", default="",
                    help="fine-tune an exported .onnx instead of starting afresh. Its BN is folded, "
                         "so the net trains without BN: give a --lr near the end of the first "
                         "run's decay (1e-4; the default 1e-3 undoes the first run in 30 steps). "
                         "The .json beside it goes into the new recipe")
    ap.add_argument("--smoke", action="store_true", help="a one-minute run (ctest)")
    args = ap.parse_args()
    if args.smoke:
        args.iterations, args.batch = 30, 8

    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    source = data.PatchSource(args.seed)
    resumed = None
    if args.resume:
        model, resumed = load_exported(args.resume, args.depth, args.width)
    else:
        model = FFDNet(args.depth, args.width)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, args.lr)
    sigma_max = args.sigma_max / 255.0
    t0 = time.time()
    budget = args.max_minutes * 60.0

    def progress(it):
        p = it / args.iterations
        if budget > 0:
            p = max(p, (time.time() - t0) / budget)
        return min(p, 1.0)

    running = None
    it = 0
    while progress(it) < 1.0:
        it += 1
        # Cosine decay to 1 % of the rate over the run (in iterations or time, see --max-minutes).
        lr = args.lr * (0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * progress(it - 1))))
        for group in opt.param_groups:
            group["lr"] = lr
        model.train()
        noisy, sigma, clean = source.batch(args.batch, args.patch, sigma_max, args.low_sigma_share,
                                           args.low_sigma_max / 255.0)
        out = model(torch.from_numpy(noisy), torch.from_numpy(sigma))
        err = out - torch.from_numpy(clean)
        loss = LOSSES[args.loss](err)
        opt.zero_grad()
        loss.backward()
        opt.step()
        mse = float(torch.mean(err.detach() ** 2))
        running = mse if running is None else 0.98 * running + 0.02 * mse
        if it % 50 == 0:
            print("it %d loss %.3e (%.2f dB) lr %.2e %.0f s" % (it, running, 10 * math.log10(1 / running),
                  lr, time.time() - t0), flush=True)
    train_seconds = time.time() - t0

    folded = fold_bn(model)
    val = validate(folded, [10 / 255, 25 / 255, 50 / 255])
    print("validation", json.dumps(val), flush=True)
    os.makedirs(args.out, exist_ok=True)
    onnx_path = os.path.join(args.out, args.name + ".onnx")
    export_onnx(folded, onnx_path, args.tile)
    check = {}
    try:
        import cv2
        net = cv2.dnn.readNetFromONNX(onnx_path)
        rng = np.random.default_rng(2)
        x = rng.random((1, 1, args.tile, args.tile), dtype=np.float32)
        s = np.full_like(x, 20 / 255)
        net.setInput(x, "image")
        net.setInput(s, "sigma")
        ref = folded(torch.from_numpy(x), torch.from_numpy(s)).detach().numpy()
        check["opencv_vs_torch_max_abs"] = float(np.abs(net.forward() - ref).max())
        print("opencv vs torch max abs diff %.3g" % check["opencv_vs_torch_max_abs"], flush=True)
    except ImportError:
        pass
    meta = {
        "model": args.name + ".onnx",
        "architecture": "FFDNet-style: [image, sigma map] -> pixel-unshuffle x2 (fixed conv) -> "
                        "%d conv3x3 layers (width %d, BN folded, ReLU) -> pixel-shuffle (fixed "
                        "transposed conv) -> residual subtracted from the image" % (args.depth, args.width),
        "inputs": {"image": [1, 1, args.tile, args.tile], "sigma": [1, 1, args.tile, args.tile]},
        "output": "denoised",
        "units": "image and sigma in the same units (trained on images in [0, 1])",
        "tile": args.tile,
        "depth": args.depth,
        "width": args.width,
        "command": "/usr/bin/python3 scripts/train_denoiser/train.py " + " ".join(sys.argv[1:]),
        "seed": args.seed,
        "iterations": it,
        "iterations_requested": args.iterations,
        "max_minutes": args.max_minutes,
        "batch": args.batch,
        "patch": args.patch,
        "sigma_range_255": [0, args.sigma_max],
        "low_sigma": {"share": args.low_sigma_share, "range_255": [0, args.low_sigma_max]},
        "optimizer": "Adam lr %g, cosine decay to 1 %%, %s loss" % (args.lr, args.loss),
        "training_seconds": round(train_seconds, 1),
        "total_training_seconds": round(train_seconds + earlier_training_seconds(resumed), 1),
        "threads": args.threads,
        "torch": torch.__version__,
        "data": {
            "mix": "65 % natural-image crops, 20 % simulated light-spring frames, 15 % streak-like "
                   "synthetic scenes; Gaussian noise, sigma per patch uniform on [0, sigma_max], or for a low_sigma share of the patches on [0, low_sigma_max]",
            "natural_images": {"crops": "random %dx%d crops, 8 flips/rotations, exposure x U(0.5, 1), "
                                        "gray" % (args.patch, args.patch),
                               "scikit-image_version": __import__("skimage").__version__,
                               **data.names_used()},
            "light_springs": "|E_l1 + E_l2|^2 (PHYSICS.md eqs. 2-3), l1 in -3..3, |l1 - l2| in 1..4, "
                             "radius 0.15-0.6 patch, random centre, phase and arm ratio, blur 0-2.5 px",
            "streak_scenes": "gradients plus 1-5 Gaussian blobs, rectangles and lines, smeared "
                             "along one axis (sigma 0-6 px)",
            "not_used": "the SCI benchmark scenes (test data); nothing downloaded",
        },
        "validation": {"images": data.VALIDATION, "crop": "top-left 256x256", "psnr_by_sigma_255": val},
    }
    if resumed:
        meta["resumed_from"] = resumed
    meta.update(check)
    with open(os.path.join(args.out, args.name + ".json"), "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")
    print("wrote", onnx_path, flush=True)


if __name__ == "__main__":
    main()
