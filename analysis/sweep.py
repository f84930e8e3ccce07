"""Sweeps: grids and Monte Carlo of real SIL flights, on Dask distributed.

    python -m analysis.sweep SWEEP.toml --out DIR [--workers N [--cpus-per-worker C]]
                             [--scheduler tcp://HOST:8786] [--keep]

Every point is a lockstep flight through the launcher's own flight code (processes, UDP,
MAVLink), run on a Dask worker: by default a LocalCluster on this machine, one worker per
usable CPU, each worker's flights pinned to its own CPUs (the usable CPUs shared out, or
--cpus-per-worker each), each flight's vehicles in a pack per CPU of its worker
(sil/pack.py: the same flight to the byte); with --scheduler, the workers of an existing
cluster (`dask scheduler`, `dask worker`, or dask-jobqueue's). The sweep file is analysis/sweep_spec.py's.

DIR gets, as flights finish:
- results.csv: one row per flight: the varied fields (named as in the sweep file), seed,
  every scalar of the flight's metrics.json, wall_s, cpu_s (the flight's processes), the
  worker that flew it, and error (empty when there is none); results.jsonl holds the same
  rows as they come, each with the CPUs its flight was pinned to (`cpus`), the fork server
  it was forked from (`fork_server`: pid, and its how-manieth flight), and on a worker's
  first flight the CPU its fork server took to start (`warm_up_cpu_s`);
- flights/<key>/metrics.json for every flight (the whole run folder with --keep);
- summary.json and plots/<metric>_vs_<field>.png (each metric against each varied field,
  one series per law) at the end.
Rerunning into the same DIR resumes: finished flights are not flown again. A changed sweep
file aimed at an existing DIR is refused. Ctrl-C stops every flight and process; the rows
already finished stay. A flight that fails is a row with its error.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from collections import Counter
from concurrent.futures import CancelledError
from pathlib import Path

from analysis import sweep_spec, sweep_worker
from sil import runfolder

SUMMARY_METRICS = ("steady_error_m", "settle_time_s", "max_tilt_deg", "min_separation_m", "link_loss_total")
# metrics of how a flight ran, not of what it flew (they differ from run to run, or from a
# standalone launch, which is not packed); the rest are the flight's
TIMING = ("loop_wall_s", "realtime_factor", "startup_s", "pack")


CSV_EVERY_S = 1.0  # results.csv is rewritten as flights finish, at most this often,
CSV_SHARE = 0.02  # and taking at most this share of the sweep's time (the rest is in results.jsonl at once)

# A worker's own CPU counts in its flights' (and takes it from them): Dask's statistical
# profiler (a sample every 10 ms) and its 20 ms event-loop watchdog cost an idle worker about
# 40 ms of CPU a second; without them, about 9. Neither is needed to fly.
QUIET_WORKERS = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s"}


class SweepStopped(Exception):
    """Ctrl-C."""


class ClusterLost(RuntimeError):
    """The cluster can no longer fly the sweep: its scheduler, or the link to it, has gone.
    The finished rows stay, and the same command resumes."""


# --- the sweep -------------------------------------------------------------------------------
def _rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break  # a line cut short by a kill: flown again
    return rows


def write_csv(path: Path, fields: list[str], rows: list[dict]) -> None:
    """results.csv from the rows (written aside, then moved: never half a file)."""
    metric_cols = sorted({k for r in rows for k in r["metrics"]} - set(fields))
    cols = fields + ["seed"] + metric_cols + ["wall_s", "cpu_s", "worker", "error"]
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            values = dict(r["values"])
            w.writerow(
                [values.get(f, "") for f in fields]
                + [r["seed"]]
                + ["" if r["metrics"].get(k) is None else r["metrics"][k] for k in metric_cols]
                + [_seconds(r["wall_s"]), _seconds(r["cpu_s"]), r.get("worker", ""), r["error"]]
            )
    tmp.replace(path)


def _seconds(x) -> str:
    return "" if x is None or not math.isfinite(x) else f"{x:.3f}"


class Progress:
    def __init__(self, total: int, done: int, stream=sys.stderr):
        self.total, self.done, self.failed, self.stream = total, done, 0, stream
        self.start_done, self.t0 = done, time.monotonic()
        self.tty = stream.isatty()

    def update(self, failed: bool = False) -> None:
        self.done += 1
        self.failed += int(failed)
        flown = self.done - self.start_done
        rate = flown / max(1e-9, time.monotonic() - self.t0)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        bar = "#" * int(width * self.done / max(1, self.total))
        eta = "?" if not math.isfinite(left) else f"{int(left // 60)}:{int(left % 60):02d}"
        line = f"[{bar:<{width}}] {self.done}/{self.total} flights, {self.failed} failed, {eta} left"
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=self.stream)


def run(
    sweep_file,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    keep: bool = False,
    quiet: bool = False,
    cpus_per_worker: int | None = None,
) -> dict:
    """Fly a sweep (a sweep file, or a sweep_spec.Sweep) into DIR, resuming what is there; the summary.

    On the local cluster, `workers` share out the usable CPUs, or get `cpus_per_worker` each
    (workers x cpus_per_worker must not exceed them); by default, as many workers as the
    usable CPUs hold (one per CPU, or per cpus_per_worker)."""
    sw = sweep_file if isinstance(sweep_file, sweep_spec.Sweep) else sweep_spec.load(sweep_file)
    placement = _placement(workers, cpus_per_worker, scheduler)
    note = _shared_cpus_note(placement)
    if note:
        print(note, file=sys.stderr)
    points = sw.check()  # every point's scenario, before anything flies
    try:
        out = runfolder.make(Path(out))
    except runfolder.RunFolderError as exc:
        raise sweep_spec.SweepError(str(exc)) from None
    meta = out / "sweep.json"
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("fingerprint") != sw.fingerprint:
            raise sweep_spec.SweepError(
                f"{out} holds another sweep (made from {old.get('sweep_file')}); the sweep "
                "file or its scenario has changed since. Use a new --out, or delete it"
            )
    else:
        source = "a sweep table" if isinstance(sweep_file, sweep_spec.Sweep) else str(Path(sweep_file).resolve())
        meta.write_text(
            json.dumps(
                {"fingerprint": sw.fingerprint, "sweep_file": source, "fields": sw.fields, "points": len(points)},
                indent=2,
            )
            + "\n"
        )
    jsonl = out / "results.jsonl"
    rows = _rows(jsonl)
    done = {r["key"] for r in rows}
    todo = [p for p in points if p.key not in done]
    progress = None if quiet else Progress(len(points), len(points) - len(todo))
    try:
        if todo:
            _fly(sw, todo, out, jsonl, rows, placement=placement, scheduler=scheduler, keep=keep, progress=progress)
    finally:  # stopped or not, results.csv has every finished flight
        if progress:
            progress.close()
        write_csv(out / "results.csv", sw.fields, rows)
    summary = summarize(sw.fields, rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    plot(out / "plots", sw.fields, rows)
    return summary


def _placement(workers: int | None, cpus_per_worker: int | None, scheduler: str | None):
    """(local workers, CPUs each, the usable CPUs) of a local cluster; None with a scheduler."""
    if workers is not None and workers < 1:
        raise sweep_spec.SweepError(f"--workers must be 1 or more, got {workers}")
    if cpus_per_worker is not None and cpus_per_worker < 1:
        raise sweep_spec.SweepError(f"--cpus-per-worker must be 1 or more, got {cpus_per_worker}")
    if scheduler:
        if workers is not None or cpus_per_worker is not None:
            raise sweep_spec.SweepError(
                "--workers and --cpus-per-worker are for the local cluster; with --scheduler "
                "the cluster's own workers fly (dask worker --nthreads, taskset)"
            )
        return None
    cpus = sorted(os.sched_getaffinity(0))
    n = workers or max(1, len(cpus) // (cpus_per_worker or 1))  # as many workers as the CPUs hold
    if cpus_per_worker is None:
        return n, max(1, len(cpus) // n), cpus
    if n * cpus_per_worker > len(cpus):
        raise sweep_spec.SweepError(
            f"{n} worker{'s' if n != 1 else ''} x {cpus_per_worker} CPUs each need "
            f"{n * cpus_per_worker} CPUs; "
            f"this process may use {len(cpus)} (CPUs {', '.join(map(str, cpus))})"
        )
    return n, cpus_per_worker, cpus


def _shared_cpus_note(placement) -> str | None:
    """What to tell a user who asked for more local workers than there are CPUs: their
    flights then take turns on shared CPUs (a flight costs the same CPU, and more wall time)."""
    if placement is None:
        return None
    n, _, cpus = placement
    if n <= len(cpus):
        return None
    return (
        f"note: {n} workers on {len(cpus)} CPU{'s' if len(cpus) != 1 else ''}: some workers share a CPU and "
        "the flights on a shared CPU take turns"
    )


def _fly(sw, todo, out: Path, jsonl: Path, rows: list[dict], *, placement, scheduler, keep, progress) -> None:
    """Fly `todo`, appending each finished flight's row to `rows` and to results.jsonl."""
    import logging

    import dask
    from distributed import Client, KilledWorker, LocalCluster, as_completed

    cluster = None
    per_worker, cpus = None, None
    if scheduler:
        client = Client(scheduler, timeout="30s")
    else:
        n, per_worker, cpus = placement
        with dask.config.set(QUIET_WORKERS):  # the workers take the configuration they start with
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        client = Client(cluster)
    futures, lost = [], False
    try:
        tasks = [
            {
                "key": p.key,
                "values": [list(v) for v in p.values],
                "seed": p.seed,
                "scenario": sw.scenario_dict(p),
                "out": str(out / "flights" / p.key),
                "keep": keep,
                "cpus_per_worker": per_worker,
                "cpus": cpus,
            }
            for p in todo
        ]
        # one submission for all: the scheduler then sees them as one group and queues them, each
        # worker holding only what it flies (a worker that dies loses no more than that)
        futures = client.map(sweep_worker.fly_point, tasks, key=[f"flight-{t['key']}" for t in tasks], pure=False)
        task_of = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        with open(jsonl, "a") as fh:
            last_csv, csv_every = time.monotonic(), CSV_EVERY_S
            for fut in as_completed(futures):
                try:
                    row = fut.result()
                except KilledWorker as exc:  # a worker that died is replaced, and its flight flown again: a
                    # flight that every worker flying it died under is a row with its error, as a bad point
                    row = lost_row(task_of[fut.key], exc)
                except (CancelledError, OSError) as exc:  # the scheduler, or the way to it, has gone
                    lost = True
                    why = (str(exc).splitlines() or [""])[0]
                    raise ClusterLost(
                        f"the cluster lost flight {task_of[fut.key]['key']} ({type(exc).__name__}: {why}); "
                        f"the {len(rows)} finished flights are in results.csv, and the same command "
                        "goes on from there"
                    ) from None
                except Exception as exc:  # fly_point does not raise: a task that could not run at all
                    row = lost_row(task_of[fut.key], exc)
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                rows.append(row)
                if progress:
                    progress.update(failed=bool(row["error"]))
                if time.monotonic() - last_csv > csv_every:
                    t0 = time.monotonic()
                    write_csv(out / "results.csv", sw.fields, rows)
                    last_csv = time.monotonic()
                    # the whole file each time: a large sweep's rewrite (0.13 s at 5,000 rows here)
                    # is kept to a small share of this machine's CPU, which flies the flights
                    csv_every = max(CSV_EVERY_S, (last_csv - t0) / CSV_SHARE)
    except KeyboardInterrupt:
        client.cancel(futures)
        client.run(sweep_worker.stop_flights)  # each worker stops the fleets it is flying: no process is left
        raise SweepStopped() from None
    finally:
        if lost:  # closing cuts the client's reconnection short, which it would log as an error
            logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
        client.close()
        if cluster is not None:
            cluster.close()
            _stop_resource_tracker()


def lost_row(task: dict, exc: Exception) -> dict:
    """The row of a flight the cluster could not fly: its workers all died while flying it
    (Dask's KilledWorker), or its task could not run at all."""
    tries = getattr(exc, "allowed_failures", None)
    last = getattr(getattr(exc, "last_worker", None), "address", "")
    why = (
        f"every worker that flew it died ({tries + 1} tr{'y' if tries == 0 else 'ies'}, the last {last})"
        if tries is not None
        else str(exc)
    )
    return {
        "key": task["key"],
        "values": task["values"],
        "seed": task["seed"],
        "wall_s": None,
        "cpu_s": None,
        "error": f"{type(exc).__name__}: {why}",
        "worker": last,
        "cpus": [],
        "fork_server": None,
        "metrics": {},
    }


def _stop_resource_tracker() -> None:
    """multiprocessing's resource tracker, started for the LocalCluster's spawned workers,
    would outlive the sweep until this process exits: it is stopped with the cluster."""
    from multiprocessing import resource_tracker

    stop = getattr(resource_tracker._resource_tracker, "_stop", None)
    if stop is not None:
        try:
            stop()
        except (OSError, ChildProcessError):
            pass


def summarize(fields: list[str], rows: list[dict]) -> dict:
    ok = [r for r in rows if not r["error"]]
    out: dict = {
        "flights": len(rows),
        "failed": len(rows) - len(ok),
        "fields": fields,
        "metrics": {},
        "by_field": {},
        "cpu_per_flight_s": _mean([r["cpu_s"] for r in rows]),
        "wall_per_flight_s": _mean([r["wall_s"] for r in rows]),
        # the workers' fork servers' start (once a worker, in no flight's cpu_s)
        "warm_up_cpu_s": sum(r.get("warm_up_cpu_s") or 0.0 for r in rows),
    }
    # each failure's message: how many flights it ended, the most common first
    out["errors"] = dict(Counter(r["error"] for r in rows if r["error"]).most_common())
    for m in SUMMARY_METRICS:
        vals = [r["metrics"].get(m) for r in ok if isinstance(r["metrics"].get(m), (int, float))]
        if vals:
            out["metrics"][m] = {"mean": _mean(vals), "min": min(vals), "max": max(vals), "n": len(vals)}
    for f in fields:
        groups: dict = {}
        for r in ok:
            groups.setdefault(json.dumps(dict(r["values"])[f]), []).append(r)
        out["by_field"][f] = {
            k: {
                m: _mean([g["metrics"].get(m) for g in grp if isinstance(g["metrics"].get(m), (int, float))])
                for m in SUMMARY_METRICS
            }
            for k, grp in groups.items()
        }
    return out


def _mean(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]  # a lost flight's time is not known
    return sum(xs) / len(xs) if xs else None


def plot(folder: Path, fields: list[str], rows: list[dict]) -> None:
    """Each summary metric against each numeric varied field that takes two values or more,
    one series per law."""
    ok = [r for r in rows if not r["error"]]
    if not ok:
        return
    folder.mkdir(parents=True, exist_ok=True)
    axes = []
    for f in fields:
        xs = [dict(r["values"])[f] for r in ok]
        if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs):
            continue  # a field of names (a law, an airframe) is a series, not an axis
        if len(set(xs)) < 2:
            continue  # a field held at one value is not an axis either
        axes.append(f)
    if not axes:
        return  # nothing to draw: no matplotlib (0.6 s of a sweep's wall time here)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = sorted({r["metrics"].get("law", "?") for r in ok})
    for f in axes:
        for m in SUMMARY_METRICS:
            if not any(isinstance(r["metrics"].get(m), (int, float)) for r in ok):
                continue
            fig, ax = plt.subplots(figsize=(5.5, 3.8))
            for law in laws:
                pts = sorted(
                    (dict(r["values"])[f], r["metrics"][m])
                    for r in ok
                    if r["metrics"].get("law", "?") == law and isinstance(r["metrics"].get(m), (int, float))
                )
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], "o", ms=4, alpha=0.7, label=law)
            ax.set_xlabel(f)
            ax.set_ylabel(m)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            fig.savefig(folder / f"{m}_vs_{f.replace('.', '_')}.png", dpi=110)
            plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.sweep", description="Fly a sweep of SIL flights on Dask.")
    p.add_argument("sweep", help="sweep file (TOML)")
    p.add_argument("--out", required=True, help="folder for results.csv, summary.json, plots/ and flights/")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local workers (default: one per usable CPU, or per --cpus-per-worker CPUs)",
    )
    p.add_argument(
        "--cpus-per-worker",
        type=int,
        default=None,
        help="CPUs pinned to each local worker (default: the usable CPUs shared out among the workers)",
    )
    p.add_argument("--scheduler", default=None, help="an existing Dask scheduler, tcp://HOST:8786")
    p.add_argument("--keep", action="store_true", help="keep each flight's whole run folder")
    a = p.parse_args(argv)
    try:
        s = run(
            a.sweep, a.out, workers=a.workers, scheduler=a.scheduler, keep=a.keep, cpus_per_worker=a.cpus_per_worker
        )
    except sweep_spec.SweepError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SweepStopped:
        print("\nstopped: the finished flights are in results.csv; run again to go on", file=sys.stderr)
        return 130
    except ClusterLost as exc:
        print(f"\nerror: {exc}", file=sys.stderr)
        return 1
    print(closing_lines(s, Path(a.out)))
    return 1 if s["failed"] else 0


def closing_lines(s: dict, out: Path, errors_shown: int = 3) -> str:
    """What a finished sweep prints: flights, failures and cost, and why the most common
    failures failed (every row's error is in results.csv)."""
    cost = (
        f", {s['cpu_per_flight_s']:.2f} s of CPU and {s['wall_per_flight_s']:.1f} s a flight"
        if s.get("cpu_per_flight_s") is not None and s.get("wall_per_flight_s") is not None
        else ""
    )
    lines = [f"{s['flights']} flights, {s['failed']} failed{cost} -> {out / 'results.csv'}"]
    errors = list(s.get("errors", {}).items())
    for text, n in errors[:errors_shown]:
        lines.append(f"  {n} failed: {text}")
    if len(errors) > errors_shown:
        lines.append(f"  ... and {len(errors) - errors_shown} other errors (results.csv: error)")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
