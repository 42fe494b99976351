#!/usr/bin/python3
"""Reads what shot_file_fixture wrote, with h5py and numpy (Debian's, hence /usr/bin/python3),
and checks layout, dtypes, shapes and values against the formulas of shot_fixtures.cpp.

usage: read_shot_files.py FIXTURE_BINARY    (exit 0 pass, 1 fail, 77 skip: no h5py/numpy)
"""
import base64
import io
import json
import os
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError as e:  # pragma: no cover
    print(f"skipped: {e} (install python3-h5py python3-numpy)")
    sys.exit(77)

SHOT_ID = "20261213-120102-0001"
H, W, B, MH, MW = 37, 29, 6, 16, 12
failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAIL:", what)


def expected_arrays():
    i, j = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
    raw = ((i * 2579 + j * 31) % 65536).astype(np.uint16)
    mi, mj = np.meshgrid(np.arange(MH), np.arange(MW), indexing="ij")
    mask = ((mi * 7 + mj * 3) % 5 == 0).astype(np.uint8)
    calibrated = (mi - mj).astype(np.float32) * np.float32(0.125)
    dark = i.astype(np.float32) * np.float32(0.5) + j.astype(np.float32)
    b, ci, cj = np.meshgrid(np.arange(B), np.arange(MH), np.arange(MW), indexing="ij")
    cube = (b * 1000 + ci * 10 + cj).astype(np.float32) * np.float32(0.25) - np.float32(100)
    times = np.arange(B) * 2.0
    angles = np.arange(B) * 1.5 - 3.0
    return raw, mask, calibrated, dark, cube, times, angles


def check_dataset(f, name, dtype, values, chunks):
    check(name in f, f"/{name} exists")
    if name not in f:
        return
    d = f[name]
    check(d.dtype == np.dtype(dtype), f"/{name} dtype {d.dtype} == {dtype}")
    check(d.shape == values.shape, f"/{name} shape {d.shape} == {values.shape}")
    check(d.chunks == chunks, f"/{name} chunks {d.chunks} == {chunks}")
    check(d.compression == "gzip", f"/{name} compression {d.compression} == gzip")
    check(d.shuffle == (np.dtype(dtype).itemsize > 1), f"/{name} shuffle {d.shuffle}")
    check(np.array_equal(d[()], values), f"/{name} values")


def check_text_attr(f, name):
    v = f.attrs.get(name)
    check(isinstance(v, str), f"attribute {name} is str (variable-length UTF-8), got {type(v)}")
    return v if isinstance(v, str) else ""


def check_shot(path):
    raw, mask, calibrated, dark, cube, times, angles = expected_arrays()
    with h5py.File(path, "r") as f:
        check_dataset(f, "raw", "<u2", raw, (H, W))
        check_dataset(f, "mask", "u1", mask, (MH, MW))
        check_dataset(f, "mask_calibrated", "<f4", calibrated, (MH, MW))
        check_dataset(f, "dark", "<f4", dark, (H, W))
        check_dataset(f, "cube", "<f4", cube, (1, MH, MW))
        for name, values in (("analysis/times_ps", times), ("analysis/angles_deg", angles)):
            d = f[name]
            check(d.dtype == np.float64 and d.shape == (B,), f"/{name} float64 ({B},)")
            check(np.array_equal(d[()], values), f"/{name} values")
        check(set(f.keys()) == {"raw", "mask", "mask_calibrated", "dark", "cube", "analysis"},
              f"top-level names {sorted(f.keys())}")

        summary = json.loads(check_text_attr(f, "summary"))
        check(summary["shot_id"] == SHOT_ID, "summary.shot_id")
        check(summary["file"] == path, f"summary.file {summary['file']} == {path}")
        check(summary["label"] == "h5py check ✓", "summary.label (UTF-8)")
        check(summary["analysis"]["petals"] == 2, "summary.analysis.petals")
        check(check_text_attr(f, "shot_id") == SHOT_ID, "attr shot_id")
        check(check_text_attr(f, "time") == "2026-12-13T12:01:02.000Z", "attr time")
        check(check_text_attr(f, "software_version") == "0.1.0-test", "attr software_version")
        settings = json.loads(check_text_attr(f, "device_settings"))
        check(settings["camera"]["trigger"] == "software", "attr device_settings")
        recon = json.loads(check_text_attr(f, "reconstruction"))
        check(recon == {"algorithm": "admm-tv", "iterations": 100, "rho": 0.5},
              "attr reconstruction")
        config = json.loads(check_text_attr(f, "config"))
        check(config["sim"]["world"]["seed"] == 7, "attr config")

        a = f.attrs
        check(a["delay_fs"] == 30.0 and a["delay_fs"].dtype == np.float64, "attr delay_fs float64")
        check(a["analysis.petals"] == 2 and a["analysis.petals"].dtype == np.int64,
              "attr analysis.petals int64")
        check(a["analysis.omega_deg_per_ps"] == 1.2411, "attr analysis.omega_deg_per_ps")
        check(a["analysis.direction"] == "ccw", "attr analysis.direction str")
        check(a["source.l2"] == -1, "attr source.l2")
        check(a["raw.max"] == 65535 and a["raw.max"].dtype == np.int64,
              f"attr raw.max int64 (parsed JSON), got {a['raw.max'].dtype}")
        check(a["timings_ms.save"] == 12.5, "attr timings_ms.save")
        check(isinstance(a["reconstruct"], np.bool_) and bool(a["reconstruct"]),
              f"attr reconstruct is numpy bool, got {type(a['reconstruct'])}")
        check(check_text_attr(f, "label") == "h5py check ✓", "attr label")
        check("analysis.warnings" not in a and "analysis.times_ps" not in a,
              "arrays stay in the summary only")


def check_recon(path):
    with h5py.File(path, "r") as f:
        check("raw" not in f, "a reconstruction file has no /raw")
        check("cube" in f, "a reconstruction file has /cube")
        check(check_text_attr(f, "recon_of") == SHOT_ID, "attr recon_of")
        check(f.attrs["recon_index"] == 1, "attr recon_index")
        check(json.loads(check_text_attr(f, "reconstruction"))["algorithm"] == "gap-tv",
              "recon attr reconstruction")


def check_npy(folder):
    raw, mask, _, _, cube, _, _ = expected_arrays()
    for name, want in (("raw", raw), ("mask", mask), ("cube", cube)):
        got = np.load(os.path.join(folder, name + ".npy"), allow_pickle=False)
        check(got.dtype == want.dtype and got.shape == want.shape,
              f"{name}.npy {got.dtype}{got.shape} == {want.dtype}{want.shape}")
        check(np.array_equal(got, want), f"{name}.npy values")
        check(got.flags["C_CONTIGUOUS"], f"{name}.npy is C order")
    v = np.load(os.path.join(folder, "vector.npy"))
    check(v.dtype == np.float32 and v.shape == (3,), "vector.npy float32 (3,)")
    check(np.array_equal(v, np.array([1.5, -2.0, 1e-30], dtype=np.float32)), "vector.npy values")
    s = np.load(os.path.join(folder, "scalar.npy"))
    check(s.shape == () and s == np.float32(7.25), "scalar.npy 0-d")
    e = np.load(os.path.join(folder, "empty.npy"))
    check(e.shape == (0, 4) and e.dtype == np.uint16, "empty.npy (0, 4) uint16")
    with open(os.path.join(folder, "payload.json")) as p:
        payload = json.load(p)
    check(payload["encoding"] == "base64" and payload["format"] == "npy", "payload fields")
    arr = np.load(io.BytesIO(base64.b64decode(payload["data"], validate=True)))
    check(list(arr.shape) == payload["shape"], "payload shape")
    check(np.array_equal(arr, cube), "payload values")


def main():
    fixture = sys.argv[1]
    with tempfile.TemporaryDirectory(prefix="cupd-h5py-") as folder:
        subprocess.run([fixture, folder], check=True)
        shots = os.path.join(os.path.abspath(folder), "shots")
        names = sorted(os.listdir(shots))
        check(names == [SHOT_ID + ".h5", SHOT_ID + ".recon-1.h5"], f"files {names}")
        check_shot(os.path.join(shots, SHOT_ID + ".h5"))
        check_recon(os.path.join(shots, SHOT_ID + ".recon-1.h5"))
        check_npy(folder)
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    print("h5py and numpy read every dataset, attribute and .npy as written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
