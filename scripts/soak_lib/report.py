"""The soak's end: the checks on disk and in the series, and the summary it prints."""
import collections
import os
import statistics

# RSS and fds are judged on the restarted cupd (the longer-lived of the two), after a warm-up in
# which the first shots allocate the solver's buffers and the HDF5 library its caches: the
# median of the last third of its samples against that of the first third. A leak of one buffer
# per shot (about 0.2-8 MiB, tens of shots) or one descriptor per connection (hundreds of
# connections from the leaver alone) exceeds these; allocator noise does not.
WARMUP_S = 20
RSS_GROWTH = 0.30
FD_GROWTH = 10
MIN_SAMPLES = 6


def check_files(data_dir, listed, results, kill, ledger):
    shots_dir = os.path.join(data_dir, "shots")
    files = sorted(f for f in os.listdir(shots_dir) if f.endswith(".h5")) if os.path.isdir(shots_dir) else []
    out = {"files": len(files), "readable": 0}
    try:
        import h5py
    except ImportError:
        ledger.violation("files", "h5py is missing (scripts/setup installs python3-h5py)")
        return out
    for name in files:
        path = os.path.join(shots_dir, name)
        try:
            with h5py.File(path, "r") as f:
                f["raw"][...]  # the data, not only the header
                if not f.attrs.keys():
                    raise ValueError("no attributes")
            out["readable"] += 1
        except Exception as e:  # any failure to read is the finding
            ledger.violation("files", f"{path} does not read with h5py: {type(e).__name__}: {e}")

    ids = {n[:-3] for n in files if ".recon-" not in n}
    for shot_id, (path, who) in sorted(results.shots.items()):
        if shot_id not in ids:
            ledger.violation("files", f"shot {shot_id} ({who}) completed but "
                             f"{shot_id}.h5 is not in {shots_dir} (its summary said {path})")
    if listed is not None:
        out["listed"] = len(listed)
        for shot_id in sorted(ids - listed):
            ledger.violation("files", f"{shot_id}.h5 is on disk but shot.list does not list it")
        for shot_id in sorted(listed - ids):
            ledger.violation("files", f"shot.list lists {shot_id}, which has no file")

    allowed = kill["in_flight"] if kill else set()
    incomplete_dir = os.path.join(shots_dir, "incomplete")
    out["incomplete"] = sorted(os.listdir(incomplete_dir)) if os.path.isdir(incomplete_dir) else []
    for name in out["incomplete"]:
        if name.split(".")[0] not in allowed:
            ledger.violation("files", f"shots/incomplete/{name}: not a shot that was in flight at "
                             f"the kill ({sorted(allowed) or 'none was'})")
    # A clean stop (SIGTERM) finishes the file it writes: no half-written one may remain.
    for name in sorted(os.listdir(shots_dir)) if os.path.isdir(shots_dir) else []:
        if ".h5.tmp" in name:
            ledger.violation("files", f"shots/{name} left half-written by the SIGTERM stop")
    return out


def judge_series(lab, ledger, advisory=False):
    d = lab.daemons[-1]
    born = d.started - lab.t0
    series = [(s[0], s[3], s[4]) for s in lab.samples if s[1] == d.gen and s[0] - born >= WARMUP_S]
    if len(series) < MIN_SAMPLES:
        return (f"not judged: {len(series)} samples of cupd {d.gen} after its {WARMUP_S} s warm-up "
                f"(at least {MIN_SAMPLES}; run longer)")
    third = len(series) // 3
    rss0, rss1 = (statistics.median(s[1] for s in part) for part in (series[:third], series[-third:]))
    fd0, fd1 = (statistics.median(s[2] for s in part) for part in (series[:third], series[-third:]))
    verdict = (f"cupd {d.gen}, {len(series)} samples after {WARMUP_S} s: median RSS of the first "
               f"third {rss0 / 1024:.1f} MiB, last third {rss1 / 1024:.1f} MiB ({(rss1 / rss0 - 1) * 100:+.1f} %, "
               f"limit +{RSS_GROWTH * 100:.0f} %); fds {fd0:.0f} -> {fd1:.0f} (limit +{FD_GROWTH})")
    grew = []
    if rss1 > rss0 * (1 + RSS_GROWTH):
        grew.append("RSS grew: " + verdict)
    if fd1 > fd0 + FD_GROWTH:
        grew.append("open fds grew: " + verdict)
    for finding in grew:
        if advisory:
            # A 3-minute run ends while the restarted cupd is still warming up (its RSS levels
            # off about 60 s in): the same build measured +23 % and +31 %. Longer runs judge.
            print(f"soak: advisory (--advisory-resources): {finding}")
        else:
            ledger.violation("resources", finding)
    return verdict + (" [advisory]" if advisory else "")


def finish(args, lab, ledger, results, kill, listed, stop, work):
    files = check_files(lab.data_dir, listed, results, kill, ledger)
    flat = judge_series(lab, ledger, advisory=args.advisory_resources)

    totals = collections.Counter()
    for tally in ledger.tally.values():
        totals.update(tally)
    twice = [k for k, n in ledger.answers.items() if n > 1]

    print("\n== soak summary ==")
    print(f"load {args.minutes:g} min, seed {args.seed}; cupd {args.cupd}")
    for d in lab.daemons:
        print(f"cupd {d.gen}: pid {d.pid}, log {d.log_path}")
    if kill:
        print(f"kill: SIGKILL to cupd {kill['gen']} (pid {kill['pid']}) at t={kill['t']:.0f} s; "
              f"shots in flight {sorted(kill['in_flight']) or 'none'}; restarted on the same data dir")
    else:
        print("kill: none (the load was too short to reach it)")
        ledger.violation("soak", "cupd was never killed")
    print(f"stop: SIGTERM to cupd {stop['gen']}: exit status {stop['rc']} after {stop['s']:.1f} s")
    print(f"requests: {totals['sent']} sent and awaited, {totals['answered']} answered "
          f"({totals['results']} results, {totals['errors']} errors), {totals['lost_to_kill']} in "
          f"flight at the kill ({totals['cut_by_kill']} of them cut mid-line), "
          f"{totals['unanswered']} unanswered, {len(twice)} answered twice; "
          f"{totals['sent_unread']} more sent by clients that never read (subscriber, leaver); "
          f"{totals['events']} events read")
    codes = ", ".join(f"{c}: {n}" for c, n in sorted(ledger.codes.items(), key=lambda x: str(x[0])))
    print(f"replies by outcome: {codes}")
    print("per client (sent / answered / errors / in flight at the kill / unanswered / never read):")
    for name, t in sorted(ledger.tally.items()):
        codes = " ".join(f"{c}:{n}" for c, n in sorted(t.items(), key=lambda x: str(x[0]))
                         if not isinstance(c, str))
        print(f"  {name:12s} {t['sent']:6d} {t['answered']:6d} {t['errors']:6d} {t['lost_to_kill']:4d} "
              f"{t['unanswered']:4d} {t['sent_unread']:5d}   {codes}")
    print("first error of each code, per client:")
    for (name, code), text in sorted(ledger.examples.items(), key=lambda x: (x[0][0], str(x[0][1]))):
        print(f"  {name} {code}: {text}")
    by_who = collections.Counter(who for _, who in results.shots.values())
    print(f"shots completed: {len(results.shots)} ({', '.join(f'{w} {n}' for w, n in sorted(by_who.items()))})")
    print(f"shot files: {files['files']} .h5, {files['readable']} read with h5py; shot.list lists "
          f"{files.get('listed', '?')}; shots/incomplete/: {files['incomplete'] or 'empty'}")
    faults = sum(n for k, n in results.counts.items() if k.startswith("faults injected"))
    print(f"faults injected: {faults} (" + ", ".join(
        f"{k[len('faults injected: '):]} {n}" for k, n in sorted(results.counts.items())
        if k.startswith("faults injected")) + f"), cleared {results.counts['faults cleared']} times")
    others = {k: n for k, n in results.counts.items() if not k.startswith("faults")}
    print("other: " + ", ".join(f"{k} {n}" for k, n in sorted(others.items())))
    print("series, sampled every ~5 s:")
    for gen in sorted({s[1] for s in lab.samples}):
        pts = [s for s in lab.samples if s[1] == gen]
        print(f"  cupd {gen} RSS MiB: " + " ".join(f"{s[3] / 1024:.0f}" for s in pts))
        print(f"  cupd {gen} fds:     " + " ".join(str(s[4]) for s in pts))
        print(f"  cupd {gen} anon MiB:" + " ".join(f"{s[5] / 1024:.0f}" for s in pts))
        print(f"  cupd {gen} threads: " + " ".join(str(s[6]) for s in pts))
        print(f"  cupd {gen} t s:     " + " ".join(f"{s[0]:.0f}" for s in pts))
        print(f"  cupd {gen} start -> end: RSS {pts[0][3] / 1024:.1f} -> {pts[-1][3] / 1024:.1f} MiB, "
              f"fds {pts[0][4]} -> {pts[-1][4]}")
    print(f"flatness: {flat}")
    if ledger.violations:
        print(f"\nsoak: FAILED: {len(ledger.violations)} violated checks:")
        for v in ledger.violations[:ledger.SHOW]:
            print("  - " + v)
        if len(ledger.violations) > ledger.SHOW:
            print(f"  ... and {len(ledger.violations) - ledger.SHOW} more")
    else:
        print("\nsoak: OK: every check held")
