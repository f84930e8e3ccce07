"""Fleet files: where each vehicle's pair of nodes runs (the paper's one computer per vehicle).

    [[host]]
    address = "10.0.0.11"                           # the vehicle's nodes bind here
    command = ["ip", "netns", "exec", "uav1"]       # how to start a process there (optional;
                                                    # e.g. ["ssh", "uav1"]); default: here
    [[host]]
    address = "10.0.0.12"
    ...

Host i serves vehicle i; a fleet needs at least as many hosts as vehicles. Without a fleet
file every node binds loopback only.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from pathlib import Path

from sil.scenario import ScenarioError, read_toml


@dataclass(frozen=True)
class Host:
    address: str
    command: tuple[str, ...] = ()


def load(path: str | Path) -> list[Host]:
    path = Path(path)
    d = read_toml(path, "fleet file")
    unknown = sorted(set(d) - {"host"})
    if unknown:
        raise ScenarioError(f"{path}: unknown key {unknown[0]!r} (accepted: host)")
    hosts = d.get("host")
    if not isinstance(hosts, list) or not hosts:
        raise ScenarioError(f"{path}: needs at least one [[host]] table")
    out = []
    for i, h in enumerate(hosts):
        where = f"{path}: host {i + 1}"
        if not isinstance(h, dict):
            raise ScenarioError(f"{where} must be a table")
        bad = sorted(set(h) - {"address", "command"})
        if bad:
            raise ScenarioError(f"{where}: unknown key {bad[0]!r} (accepted: address, command)")
        try:
            addr = str(ipaddress.IPv4Address(h.get("address", "")))
        except ValueError:
            raise ScenarioError(f"{where}: address must be an IPv4 address, got {h.get('address')!r}") from None
        cmd = h.get("command", [])
        if not isinstance(cmd, list) or not all(isinstance(c, str) and c for c in cmd):
            raise ScenarioError(f"{where}: command must be a list of strings, got {cmd!r}")
        out.append(Host(addr, tuple(cmd)))
    return out


def for_fleet(hosts: list[Host] | None, vehicles: int, bind: str) -> list[Host]:
    """The host of each vehicle: from the fleet file, or `bind` here for all."""
    if hosts is None:
        return [Host(bind)] * vehicles
    if len(hosts) < vehicles:
        raise ScenarioError(f"the fleet file names {len(hosts)} host(s) for {vehicles} vehicles")
    return hosts[:vehicles]
