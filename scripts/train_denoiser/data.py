"""Training patches made on this machine: scikit-image's bundled images (augmented), simulated
light-spring frames (PHYSICS.md, eqs. 2-3) and streak-like synthetic scenes. Nothing is
downloaded and none of the SCI benchmark scenes (the test) is used.
"""
import numpy as np
import skimage.data
import skimage.io
import skimage.transform
from skimage.color import rgb2gray
from scipy.ndimage import gaussian_filter
import os
from math import factorial

DATA_DIR = os.path.dirname(skimage.data.__file__)
# Held out for validation (never cropped for training).
VALIDATION = ["camera.png", "coffee.png"]
TRAINING = ["astronaut.png", "brick.png", "cell.png", "chelsea.png", "clock_motion.png",
            "coins.png", "grass.png", "gravel.png", "horse.png", "hubble_deep_field.jpg", "ihc.png",
            "microaneurysms.png", "moon.png", "motorcycle_left.png", "page.png", "phantom.png",
            "retina.jpg", "rocket.jpg", "text.png", "logo.png", "color.png"]
SCALES = [1.0, 0.75, 0.5]

# scikit-image's 21 pictures are too few for the SCI scenes' street and motion textures: more
# photographs and video frames from Debian packages (none of them is an SCI benchmark scene;
# pywt's cameraman is left out because it is the validation image).
OPENCV_DATA = "/usr/share/doc/opencv-doc/examples/data"
EXTRA_PHOTOS = {
    "opencv-doc": [OPENCV_DATA + "/" + n for n in [
        "aero1.jpg", "aero3.jpg", "aloeL.jpg", "apple.jpg", "baboon.jpg", "basketball1.png",
        "board.jpg", "box_in_scene.png", "building.jpg", "butterfly.jpg", "chicky_512.png",
        "ela_original.jpg", "fruits.jpg", "graf1.png", "home.jpg", "leuvenA.jpg", "messi5.jpg",
        "orange.jpg", "rubberwhale1.png", "smarties.png", "squirrel_cls.jpg", "starry_night.jpg",
        "sudoku.png", "left01.jpg"]],
    "python3-pywt": ["pywt:aero", "pywt:ascent"],
    "python3-sklearn": ["/usr/lib/python3/dist-packages/sklearn/datasets/images/china.jpg",
                        "/usr/lib/python3/dist-packages/sklearn/datasets/images/flower.jpg"],
    "python-matplotlib-data": ["/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg"],
}
# (package, file, every n-th frame)
VIDEOS = [("opencv-doc", OPENCV_DATA + "/vtest.avi", 25), ("opencv-doc", OPENCV_DATA + "/tree.avi", 30),
          ("opencv-doc", OPENCV_DATA + "/Megamind.avi", 20),
          ("python3-imageio", "/usr/lib/python3/dist-packages/imageio/resources/images/cockatoo.mp4", 10)]
VIDEO_SCALES = [1.0, 0.5]


def load_gray(name):
    img = skimage.io.imread(os.path.join(DATA_DIR, name))
    return to_gray(img)


def to_gray(img):
    img = np.asarray(img)
    if img.ndim == 3:
        img = rgb2gray(img[..., :3])
    img = img.astype(np.float64)
    if img.max() > 1.0:
        img = img / (65535.0 if img.max() > 255 else 255.0)
    return img.astype(np.float32)


def missing(package, path):
    return FileNotFoundError("%s not found: it comes with the Debian package %s; install the "
                             "training packages with scripts/setup --training" % (path, package))


def load_extra_photos():
    out = []
    for package, paths in EXTRA_PHOTOS.items():
        for path in paths:
            if path.startswith("pywt:"):
                try:
                    import pywt.data
                except ImportError:
                    raise missing(package, "pywt.data") from None
                out.append(to_gray(getattr(pywt.data, path[5:])()))
                continue
            if not os.path.exists(path):
                raise missing(package, path)
            out.append(to_gray(skimage.io.imread(path)))
    return out


def load_video_frames():
    import cv2
    out = []
    for package, path, every in VIDEOS:
        if not os.path.exists(path):
            raise missing(package, path)
        cap = cv2.VideoCapture(path)
        index = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            if index % every == 0:
                out.append(to_gray(frame[..., ::-1]))
            index += 1
    return out


def names_used():
    """What the natural-image share is made of, for the model's JSON."""
    return {"scikit-image": TRAINING, "scales": SCALES,
            "photos": {k: [os.path.basename(p) for p in v] for k, v in EXTRA_PHOTOS.items()},
            "video_frames": ["%s (%s, every %d-th frame)" % (os.path.basename(p), k, n) for k, p, n in VIDEOS],
            "video_scales": VIDEO_SCALES}


class NaturalPatches:
    def __init__(self, names=TRAINING, scales=SCALES, extra=True):
        self.images = []
        photos = [load_gray(name) for name in names] + (load_extra_photos() if extra else [])
        for base in photos:
            self.add(base, scales)
        if extra:
            for frame in load_video_frames():
                self.add(frame, VIDEO_SCALES)

    def add(self, base, scales):
        for s in scales:
            img = base if s == 1.0 else skimage.transform.rescale(base, s, anti_aliasing=True)
            if min(img.shape) >= 80:
                self.images.append(img.astype(np.float32))

    def sample(self, rng, size):
        img = self.images[rng.integers(len(self.images))]
        y = rng.integers(img.shape[0] - size + 1)
        x = rng.integers(img.shape[1] - size + 1)
        p = img[y:y + size, x:x + size]
        return dihedral(p, rng.integers(8))


def dihedral(p, k):
    p = np.rot90(p, k % 4)
    return np.ascontiguousarray(p[:, ::-1] if k >= 4 else p)


def light_spring(rng, size):
    """One frame of |E_l1 + E_l2|² (eq. 3) at a random phase, radius, charges and blur."""
    l1 = int(rng.integers(-3, 4))
    l2 = l1 + int(rng.choice([-4, -3, -2, -1, 1, 2, 3, 4]))
    w = rng.uniform(0.15, 0.6) * size
    cy, cx = rng.uniform(0.3, 0.7, 2) * size
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)
    r = np.hypot(yy - cy, xx - cx)
    th = np.arctan2(yy - cy, xx - cx)

    def amp(l, wl):
        return np.sqrt(2 / (np.pi * factorial(abs(l)))) / wl * (r * np.sqrt(2) / wl) ** abs(l) * np.exp(-r ** 2 / wl ** 2)

    a2 = rng.uniform(0.6, 1.0)
    phase = rng.uniform(0, 2 * np.pi)
    e = amp(l1, w) * np.exp(1j * l1 * th) + a2 * amp(l2, w * rng.uniform(0.9, 1.1)) * np.exp(1j * (l2 * th + phase))
    img = np.abs(e) ** 2
    img = gaussian_filter(img, rng.uniform(0.0, 2.5))
    return (img / img.max() * rng.uniform(0.3, 1.0)).astype(np.float32)


def streak_scene(rng, size):
    """Streak-like frames: bars and blobs smeared along one axis, edges, smooth backgrounds."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    img = rng.uniform(0, 0.3) * (rng.uniform(-1, 1) * yy + rng.uniform(-1, 1) * xx) + rng.uniform(0, 0.2)
    for _ in range(rng.integers(1, 6)):
        kind = rng.integers(3)
        cy, cx = rng.uniform(0, 1, 2)
        a = rng.uniform(0.2, 1.0)
        if kind == 0:  # Gaussian blob
            s = rng.uniform(0.02, 0.2)
            img = img + a * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * s * s))
        elif kind == 1:  # sharp rectangle
            h, w = rng.uniform(0.05, 0.5, 2)
            img = img + a * ((abs(yy - cy) < h / 2) & (abs(xx - cx) < w / 2))
        else:  # thin line
            t = rng.uniform(0, np.pi)
            d = (yy - cy) * np.cos(t) - (xx - cx) * np.sin(t)
            img = img + a * (abs(d) < rng.uniform(0.005, 0.05))
    img = np.asarray(img, np.float32)
    # The sweep's smear: blur along one axis (time shears into rows).
    sig = [rng.uniform(0, 6), rng.uniform(0, 1.0)]
    if rng.integers(2):
        sig = sig[::-1]
    img = gaussian_filter(img, sig)
    img = img - img.min()
    return (img / max(img.max(), 1e-6) * rng.uniform(0.3, 1.0)).astype(np.float32)


class PatchSource:
    """Mix: 65 % natural images, 20 % light springs, 15 % streak-like scenes."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)
        self.natural = NaturalPatches()

    def batch(self, n, size, sigma_max, low_share=0.0, low_max=0.0):
        out = np.empty((n, 1, size, size), np.float32)
        for i in range(n):
            u = self.rng.random()
            if u < 0.65:
                p = self.natural.sample(self.rng, size)
                p = p * self.rng.uniform(0.5, 1.0)  # exposure
            elif u < 0.85:
                p = light_spring(self.rng, size)
            else:
                p = streak_scene(self.rng, size)
            out[i, 0] = p
        # A share of the patches gets a low σ: PnP's last stages denoise at 6-12/255, and with σ
        # uniform over the whole range the net learns to leave such faint noise in.
        top = np.where(self.rng.random((n, 1, 1, 1)) < low_share, low_max, sigma_max)
        sigma = (self.rng.random((n, 1, 1, 1)) * top).astype(np.float32)
        noisy = out + sigma * self.rng.standard_normal(out.shape).astype(np.float32)
        return noisy, np.broadcast_to(sigma, out.shape).copy(), out
