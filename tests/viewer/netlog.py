"""Reading Chromium's NetLog (--log-net-log) to show that a browser run stayed on this machine.

A NetLog is one JSON object: "constants" (among them the names of the event and source
types by id) and "events", one a line, each with its type id, its source (id and type)
and params. Chromium writes the closing `]}` only when it exits cleanly.
"""

from __future__ import annotations

import ipaddress
import json
import re
from pathlib import Path
from urllib.parse import urlsplit

# --host-resolver-rules="MAP * ~NOTFOUND" turns every name into this one, which resolves
# to nothing: the resolver's events then name it instead of the host asked for.
SINK = "~notfound"


def read_netlog(path: str | Path) -> dict:
    """The NetLog at `path`; one cut short (the browser killed) is read to its last whole event."""
    text = Path(path).read_text()
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return json.loads(repaired(text))


def repaired(text: str) -> str:
    """`text` with its events ended after the last complete one and the object closed."""
    opening = re.search(r'"events"\s*:\s*\[', text)
    if opening is None:
        raise ValueError("not a NetLog: no events list")
    events = []
    for line in text[opening.end() :].splitlines():
        line = line.strip().rstrip(",")
        closed = line.endswith("]")
        line = line.removesuffix("]")
        if not line:
            continue
        try:
            json.loads(line)
        except json.JSONDecodeError:
            break
        events.append(line)
        if closed:
            break
    return text[: opening.end()] + ",\n".join(events) + "]}"


def is_local(host: str) -> bool:
    """Whether a host name or address stays on this machine (loopback, localhost, the sink)."""
    host = host.strip("[]").lower()
    if host in ("localhost", SINK) or host.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _host(value: str) -> str:
    """The host of a URL, a scheme://host:port or a host:port ("[::1]:443" included)."""
    return urlsplit(value if "://" in value else f"//{value}").hostname or value


def outside_traffic(
    log: dict, allowed: tuple[str, ...], unstoppable: tuple[str, ...] = ()
) -> list[str]:
    """What in `log` reached, or set out to reach, beyond `allowed` and this machine.

    One line per offence, repeats dropped: a request for a URL not in `allowed` (compared
    without query and fragment); a host named that is not local; a TCP connection tried, or
    a UDP socket that carried bytes, to an address that is not local. A UDP socket that is
    only connected sends nothing (the resolver does so to learn whether IPv6 is routed), so
    that alone is not counted. A request for a URL in `unstoppable`, and its host, are not
    counted either: the browser's own requests that no switch stops, which the resolver
    rule keeps on this machine; a connection they tried would still be.
    """
    unstoppable_hosts = {_host(u) for u in unstoppable}
    kinds = {v: k for k, v in log["constants"]["logEventTypes"].items()}
    sources = {v: k for k, v in log["constants"]["logSourceType"].items()}
    found: list[str] = []
    udp_peer: dict[int, str] = {}  # a UDP socket's id -> its non-local peer
    carried: set[int] = set()  # the sockets that sent or received bytes
    for event in log["events"]:
        kind = kinds.get(event["type"], str(event["type"]))
        source = event["source"]["id"]
        udp = "UDP" in sources.get(event["source"]["type"], "")
        bytes_moved = kind.endswith(("_BYTES_SENT", "_BYTES_RECEIVED"))
        params = event.get("params") or {}
        url = params.get("url")
        bare = url.split("#")[0].split("?")[0] if isinstance(url, str) else None
        if bare is not None and bare not in allowed and bare not in unstoppable:
            found.append(f"request for {url!r}")
        host = params.get("host")
        outside = isinstance(host, str) and not is_local(_host(host))
        if outside and _host(host) not in unstoppable_hosts:
            found.append(f"host {host!r}")
        if bytes_moved:
            carried.add(source)
        if kind.endswith("LOCAL_ADDRESS"):  # this machine's end of a socket
            continue
        peers = params.get("address_list") or [params.get("address")]
        for peer in (p for p in peers if isinstance(p, str) and not is_local(_host(p))):
            if udp and not bytes_moved:
                udp_peer.setdefault(source, f"datagrams to {peer}")
            else:
                found.append(f"connection to {peer}")
    found += [line for source, line in udp_peer.items() if source in carried]
    return list(dict.fromkeys(found))
