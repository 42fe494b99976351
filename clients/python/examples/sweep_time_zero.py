#!/usr/bin/env python3
"""Find the interferometer's time zero: sweep the delay δt through zero, print Ω(δt) against
theory and the sweep fit (time zero, slope, chirp C, τ0), optionally plot it.

    ./scripts/run                                   # cupd on the simulated lab, one terminal
    python3 clients/python/examples/sweep_time_zero.py --plot sweep.png     # another

Ω follows a straight line through the time zero: Ω = slope · (δt − t0) (PHYSICS.md), so the
fitted t0 is how far the stage's zero is off; ``stage.set_zero`` with it corrects the stage.
Runs from the source tree (the package beside it) or with cupd_client installed.
"""

import argparse
import math
import os
import shutil
import sys

try:
    import cupd_client
except ImportError:  # straight from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import cupd_client


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    where = p.add_argument_group("cupd")
    where.add_argument("--host", default="127.0.0.1")
    where.add_argument("--port", type=int, default=cupd_client.DEFAULT_PORT)
    where.add_argument("--unix", metavar="PATH", help="cupd's Unix socket instead of TCP")
    where.add_argument("--token-file", help="log in with this token (auth.login) when not on a trusted network")
    sweep = p.add_argument_group("sweep")
    sweep.add_argument("--start-fs", type=float, default=-100.0)
    sweep.add_argument("--stop-fs", type=float, default=100.0)
    sweep.add_argument("--step-fs", type=float, default=20.0)
    sweep.add_argument("--shots-per-point", type=int, default=1)
    sweep.add_argument("--iterations", type=int, help="reconstruction iterations per shot (cupd's default if not given)")
    sweep.add_argument("--algorithm", help="admm-tv, gap-tv or pnp-ffdnet (cupd's default if not given)")
    sweep.add_argument("--on-error", choices=["abort", "retry", "skip"], default="abort")
    sweep.add_argument("--timeout", type=float, default=3600.0, help="give up waiting after this many seconds")
    out = p.add_argument_group("output")
    out.add_argument("--plot", metavar="PNG", help="draw Ω vs δt with the fit and theory (needs matplotlib)")
    out.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = p.parse_args(argv)
    if args.step_fs == 0:
        p.error("--step-fs must not be 0")
    return args


def value_and_stderr(fit, name, *stderr_names):
    """A fit value and its standard error (None where the daemon gave none)."""
    value = fit.get(name)
    for s in stderr_names:
        if fit.get(s) is not None:
            return value, fit[s]
    return value, None


def fmt(x, spec):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def print_table(points):
    print(f"{'δt (fs)':>9}  {'Ω (°/ps)':>10} {'± stderr':>9}  {'theory':>9}  {'Ω − theory':>10}  {'error':>8}  status")
    for pt in points:
        omega, se, theory = pt.get("omega_deg_per_ps"), pt.get("omega_stderr_deg_per_ps"), pt.get("theory_omega_deg_per_ps")
        diff = omega - theory if omega is not None and theory is not None else None
        rel = 100.0 * diff / theory if diff is not None and theory else None
        print(f"{pt['delay_fs']:9.1f}  {fmt(omega, '10.4f')} {fmt(se, '9.4f')}  {fmt(theory, '9.4f')}  "
              f"{fmt(diff, '+10.4f')}  {fmt(rel, '+7.2f') + '%' if rel is not None else '       —'}  "
              f"{pt.get('status', '')}")


def print_fit(fit, truth):
    if not fit:
        print("\nno fit (fewer than 3 good points?)")
        return
    rows = [
        ("time zero", value_and_stderr(fit, "time_zero_fs", "time_zero_stderr_fs"), "fs", ".2f"),
        ("slope", value_and_stderr(fit, "slope_deg_per_ps_per_fs", "slope_stderr", "slope_stderr_deg_per_ps_per_fs"), "°/ps per fs", ".5f"),
        ("chirp C", value_and_stderr(fit, "chirp_rad_per_ps2", "chirp_stderr", "chirp_stderr_rad_per_ps2"), "rad/ps²", ".6f"),
        ("τ0 estimate", value_and_stderr(fit, "tau0_fs_estimate", "tau0_stderr_fs", "tau0_fs_estimate_stderr"), "fs", ".2f"),
    ]
    print("\nfit: Ω = slope · (δt − time zero)")
    for label, (v, se), unit, spec in rows:
        print(f"  {label:<12} {fmt(v, spec):>12} ± {fmt(se, spec):<10} {unit}")
    if fit.get("reduced_chi2") is not None:
        print(f"  reduced χ²   {fit['reduced_chi2']:12.3f}")
    if truth:
        t0, tau0 = fit.get("time_zero_fs"), fit.get("tau0_fs_estimate")
        offset, world_tau0 = truth.get("delay_zero_offset_fs"), truth.get("tau0_fs")
        print("simulated lab (the world's truth):")
        if offset is not None and t0 is not None:
            # The light sees the commanded delay minus the offset: Ω = 0 at commanded δt = offset.
            print(f"  simulated world: delay_zero_offset_fs {offset:.2f}, "
                  f"fit − truth = {t0 - offset:+.2f} fs")
        if world_tau0 is not None and tau0 is not None:
            print(f"  τ0 {world_tau0:.2f} fs: fit − truth = {100.0 * (tau0 - world_tau0) / world_tau0:+.2f} %")


def world_truth(cupd):
    """sim.get's truth when the daemon runs the simulated lab, else None."""
    if "sim.get" not in cupd.method_specs:
        return None
    truth = cupd.sim_get()
    source = truth.get("source") if isinstance(truth.get("source"), dict) else {}
    world = truth.get("world") if isinstance(truth.get("world"), dict) else {}
    merged = {**world, **source, **truth}
    return {"delay_zero_offset_fs": merged.get("delay_zero_offset_fs"), "tau0_fs": merged.get("tau0_fs")}


def plot(path, result):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        # cupd draws the same plot itself (OpenCV) when a sweep ends; on the daemon's machine its
        # file is readable here, so a Python without matplotlib still gets a picture.
        drawn = result.get("plot")
        if isinstance(drawn, str) and os.path.isfile(drawn):
            shutil.copyfile(drawn, path)
            print(f"plot: {path} (drawn by cupd: matplotlib is not installed here)")
            return
        sys.exit(f"--plot {path}: matplotlib is not installed (Debian: apt install python3-matplotlib; "
                 "or pip install matplotlib); the table above has the numbers")
    points = [p for p in result.get("points", []) if p.get("omega_deg_per_ps") is not None]
    delays = [p["delay_fs"] for p in points]
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    ax.errorbar(delays, [p["omega_deg_per_ps"] for p in points],
                yerr=[p.get("omega_stderr_deg_per_ps") or 0.0 for p in points],
                fmt="o", color="tab:blue", label="measured Ω", capsize=3)
    theory = [(p["delay_fs"], p["theory_omega_deg_per_ps"]) for p in points if p.get("theory_omega_deg_per_ps") is not None]
    if theory:
        ax.plot(*zip(*theory), "--", color="tab:gray", label="theory (stage zero as set)")
    fit = result.get("fit") or {}
    if fit.get("slope_deg_per_ps_per_fs") is not None and fit.get("time_zero_fs") is not None and delays:
        lo, hi = min(delays), max(delays)
        s, t0 = fit["slope_deg_per_ps_per_fs"], fit["time_zero_fs"]
        ax.plot([lo, hi], [s * (lo - t0), s * (hi - t0)], "-", color="tab:red",
                label=f"fit: time zero {t0:.2f} fs")
        ax.axvline(t0, color="tab:red", lw=0.8, alpha=0.5)
    ax.axhline(0, color="black", lw=0.6)
    ax.set_xlabel("δt (fs)")
    ax.set_ylabel("Ω (°/ps)")
    ax.set_title(f"sweep {result.get('sweep_id', '')}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    print(f"\nplot: {path}")


def main(argv=None):
    args = parse_args(argv)
    try:
        cupd = cupd_client.Client(unix=args.unix, token_file=args.token_file) if args.unix else \
            cupd_client.Client(args.host, args.port, token_file=args.token_file)
    except cupd_client.TransportError as e:
        sys.exit(f"sweep_time_zero: {e}")
    params = {"start_fs": args.start_fs, "stop_fs": args.stop_fs, "step_fs": args.step_fs,
              "shots_per_point": args.shots_per_point, "on_error": args.on_error}
    if args.iterations is not None:
        params["iterations"] = args.iterations
    if args.algorithm:
        params["algorithm"] = args.algorithm

    def progress(event):
        if args.quiet:
            return
        pt = event.get("point", event)
        print(f"point {event.get('done_points', '?')}/{event.get('total_points', '?')}: δt {pt.get('delay_fs', 0):.1f} fs, "
              f"Ω {fmt(pt.get('omega_deg_per_ps'), '.4f')} °/ps ({pt.get('status', '')})", file=sys.stderr, flush=True)

    with cupd:
        truth = world_truth(cupd)
        try:
            result = cupd.sweep(progress, timeout=args.timeout, **params)
        except cupd_client.SweepFailed as e:
            result = e.result
            print(f"sweep_time_zero: {e}", file=sys.stderr)
        except cupd_client.CupdError as e:
            sys.exit(f"sweep_time_zero: {e}")
        print(f"sweep {result.get('sweep_id')}: {result.get('state')}, "
              f"{result.get('done_points')} of {result.get('total_points')} points\n")
        print_table(result.get("points", []))
        print_fit(result.get("fit"), truth)
        if result.get("fit_error"):
            print(f"fit: {result['fit_error']}")
        if args.plot:
            plot(args.plot, result)
    return 0 if result.get("state") == "done" else 1


if __name__ == "__main__":
    sys.exit(main())
