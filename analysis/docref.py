"""The guides' reference tables, rendered from the code's own lists.

    python -m analysis.docref            # rewrite every generated block under docs/
    python -m analysis.docref --check    # exit 1, naming each block that is stale

A generated block sits between `<!-- BEGIN generated: NAME ... -->` and
`<!-- END generated: NAME -->` in its guide. The lists it is made from are the ones the code
uses: scenario keys (controllers/scenario_keys.py, held to the validator by tests), the
launcher's argparse, trajectory.csv's columns and metrics.json's keys (held to their
writers), sweep-file fields, ground-station parameters (with the ranges VehicleParams
enforces), the MAVLink a vehicle takes and sends (nodes/gcs_protocol.py), and the
benchmark's figures (docs/bench.json, a `python -m bridge.bench --json` run).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: tuple[str, ...], rows) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def scenario_keys() -> str:
    from controllers import scenario_keys as sk

    out: list[str] = []
    for table in sk.tables():
        out += ["", f"#### {sk.TITLES[table]}", ""]
        rows = []
        for k in sk.KEYS:
            if k.table != table:
                continue
            if isinstance(k.default, sk.Marker):
                default = f"*{k.default}*"
            elif k.type in ("table", "array of tables") or (
                isinstance(k.default, str) and k.table == "events.formation"
            ):
                default = str(k.default)
            else:
                default = f"`{_toml(k.default)}`"
            rows.append((f"`{k.key}`", k.type, k.unit or "", default, k.accepts, k.meaning))
        out += _table(("key", "type", "unit", "default", "accepts", "meaning"), rows)
    return "\n".join(out[1:])


def launch_options() -> str:
    from sil import launch

    rows = []
    for action in launch.parser()._actions:
        if not action.option_strings or "--help" in action.option_strings:
            continue
        name = max(action.option_strings, key=len)
        arg = "" if action.nargs == 0 else f" {action.metavar or action.dest.upper()}"
        if action.choices:
            arg = " " + "\\|".join(action.choices)
        rows.append((f"`{name}{arg}`", (action.help or "").replace("%%", "%")))
    return "\n".join(_table(("option", "what"), rows))


def trajectory_columns() -> str:
    from bridge import trajectory

    return "\n".join(
        _table(("column", "unit", "meaning"), ((f"`{k}`", u, m) for k, (u, m) in trajectory.COLUMN_DOCS.items()))
    )


def metrics_keys() -> str:
    from sil import runfolder

    return "\n".join(
        _table(("key", "unit", "meaning"), ((f"`{k}`", u, m) for k, (u, m) in runfolder.METRIC_DOCS.items()))
    )


def sweep_fields() -> str:
    from analysis import sweep_spec

    return "\n".join(
        _table(
            ("field", "type", "default", "meaning"),
            ((f"`{k}`", t, d, m) for k, (t, d, m) in sweep_spec.FIELD_DOCS.items()),
        )
    )


def _range(p) -> str:
    if p.put is None:
        return "read-only"
    return f"[{p.lo:g}, {p.hi:g}]"


def gcs_parameters() -> str:
    from controllers.params import PARAM_DOCS
    from controllers.step import VehicleStep
    from sil import scenario as scenario_mod

    step = VehicleStep(1, scenario_mod.from_dict({"law": "integral"}))  # the law with every gain
    table = step.params.table
    return "\n".join(
        _table(
            ("parameter", "unit", "range", "meaning"),
            ((f"`{n}`", u, _range(table[n]), m) for n, (u, m) in PARAM_DOCS.items()),
        )
    )


def mavlink_commands() -> str:
    from bridge.mavlink_io import mavlink2 as M
    from nodes.gcs_protocol import COMMANDS

    names = {v: k for k, v in vars(M).items() if k.startswith("MAV_CMD_") and isinstance(v, int)}
    return "\n".join(
        _table(
            ("command", "parameters", "what the vehicle does"),
            ((f"{names[c].removeprefix('MAV_CMD_')} ({c})", p, e) for c, (p, e) in COMMANDS.items()),
        )
    )


def mavlink_messages() -> str:
    from nodes.gcs_protocol import MESSAGES_IN, REPLIES, STREAMED

    out = ["Taken from a ground station (any other message is ignored):", ""]
    out += _table(("message", "what the vehicle does"), ((f"`{k}`", v) for k, v in MESSAGES_IN.items()))
    out += ["", "Streamed (SET_MESSAGE_INTERVAL changes the rates):", ""]
    out += _table(("message", "default rate", "what it carries"), ((f"`{k}`", r, v) for k, (r, v) in STREAMED.items()))
    out += ["", "Sent in answer:", ""]
    out += _table(("message", "when"), ((f"`{k}`", v) for k, v in REPLIES.items()))
    return "\n".join(out)


def bench_figures() -> str:
    from analysis import bench

    r = json.loads((DOCS / "bench.json").read_text())
    return (
        "Measured by `python -m bridge.bench --json docs/bench.json` (the full bench); regenerate this "
        "table with `python -m analysis.docref`.\n\n" + bench.table(r)
    )


def sensor_profiles() -> str:
    from dataclasses import fields

    from controllers import sensors

    active = [p for p, spec in sensors.PROFILES.items() if spec.active]
    rows = []
    for kind, cls in sensors.KINDS.items():
        for f in fields(cls):
            cells = []
            for p in active:
                spec = getattr(sensors.PROFILES[p], kind)
                cells.append("-" if spec is None else f"{getattr(spec, f.name):g}")
            rows.append((f"`{kind}.{f.name}`", sensors.unit_of(f.name), *cells))
    out = _table(("parameter", "unit", *active), rows)
    return "`truth` carries no sensors. A `-` is a sensor the profile does not fit.\n\n" + "\n".join(out)


def sensing_figures() -> str:
    r = json.loads((DOCS / "sensing_study.json").read_text())
    out = [
        f"`python -m analysis.sensing_study --seeds {r['profiles'][0]['flights']} --nees-flights "
        f"{r['nees']['flights']} --out docs` (the scenario `{r['scenario']}`, lockstep, seeds 0, 1, ...), on "
        f"{r['machine']}; regenerate this table with `python -m analysis.docref`.",
        "",
    ]
    rows = []
    for p in r["profiles"]:
        est = "-" if p["estimation_error_rms_m_mean"] is None else f"{p['estimation_error_rms_m_mean']:.4f}"
        nees = "-" if p["nees_mean"] is None else f"{p['nees_mean']:.2f}"
        rows.append(
            (
                f"`{p['profile']}`",
                p["flights"],
                f"{p['steady_error_m_mean']:.4f} / {p['steady_error_m_max']:.4f}",
                f"{p['steady_slot_error_m_mean']:.4f}",
                est,
                nees,
                p["crashes"],
            )
        )
    out += _table(
        (
            "profile",
            "flights",
            "`steady_error_m` (I_a, m), mean / worst",
            "a vehicle's steady slot error (m), mean",
            "`estimation_error_rms_m` (m), mean",
            "flight's mean NEES",
            "crashes",
        ),
        rows,
    )
    n = r["nees"]
    out += [
        "",
        f"Consistency on `{n['profile']}` over {n['flights']} flights: the mean NEES across the flights at each "
        f"whole second from 1 s, for each vehicle, averages **{n['average_nees']:.2f}** (3 for a consistent "
        f"filter); its 95 % band for {n['flights']} flights is {n['band_95'][0]:.2f} to {n['band_95'][1]:.2f}, "
        f"and {100 * n['inside_band_fraction']:.0f} % of the (time, vehicle) points lie inside it. Per vehicle: "
        + ", ".join(f"{x:.2f}" for x in n["per_vehicle_average"])
        + ".",
    ]
    return "\n".join(out)


BLOCKS = {  # name -> (guide, renderer)
    "scenario-keys": ("scenarios.md", scenario_keys),
    "launch-options": ("reference.md", launch_options),
    "trajectory-columns": ("reference.md", trajectory_columns),
    "metrics-keys": ("reference.md", metrics_keys),
    "sweep-fields": ("sweeps.md", sweep_fields),
    "gcs-parameters": ("ground-station.md", gcs_parameters),
    "mavlink-commands": ("ground-station.md", mavlink_commands),
    "mavlink-messages": ("ground-station.md", mavlink_messages),
    "bench-figures": ("performance.md", bench_figures),
    "sensor-profiles": ("sensors.md", sensor_profiles),
    "sensing-figures": ("sensors.md", sensing_figures),
}


def _pattern(name: str) -> re.Pattern:
    return re.compile(
        r"(<!-- BEGIN generated: "
        + re.escape(name)
        + r"\b[^>]*-->\n)(.*?)(<!-- END generated: "
        + re.escape(name)
        + r" -->)",
        re.S,
    )


def update(docs: Path = DOCS, check: bool = False) -> list[str]:
    """Rewrite (or, with check, compare) every block; the names of the stale ones."""
    stale = []
    texts: dict[Path, str] = {}
    for name, (guide, render) in BLOCKS.items():
        path = docs / guide
        text = texts.get(path) or path.read_text()
        m = _pattern(name).search(text)
        if m is None:
            raise SystemExit(f"error: {path} has no block {name!r} (<!-- BEGIN generated: {name} -->)")
        body = render().rstrip("\n") + "\n"
        if m.group(2) != body:
            stale.append(name)
            text = text[: m.start(2)] + body + text[m.end(2) :]
        texts[path] = text
    if not check:
        for path, text in texts.items():
            if path.read_text() != text:
                path.write_text(text)
    return stale


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.docref", description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="change nothing; exit 1 naming each stale block")
    p.add_argument("--docs", default=str(DOCS), help="the guides' folder")
    a = p.parse_args(argv)
    stale = update(Path(a.docs), check=a.check)
    if a.check and stale:
        print("stale generated blocks (run python -m analysis.docref): " + ", ".join(stale), file=sys.stderr)
        return 1
    if not a.check:
        print(f"{len(stale)} block(s) rewritten" + (f": {', '.join(stale)}" if stale else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
