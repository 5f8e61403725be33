"""Cyclone DDS plumbing shared by the G1 backend and the sim bridge: one Domain per process bound to
a chosen network interface, and reader/writer helpers for the unitree_hg topics."""

from __future__ import annotations

import logging
import threading

log = logging.getLogger(__name__)

_domains: dict[int, tuple[str | None, object]] = {}
_lock = threading.Lock()


def domain_xml(net_iface: str | None) -> str:
    """Cyclone 0.10 config: pin the interface (the robot's Ethernet, or ``lo`` for the sim bridge).

    Loopback has no multicast flag, so discovery there goes by unicast to localhost.
    """
    if not net_iface:
        return "<CycloneDDS><Domain Id='any'></Domain></CycloneDDS>"
    peers = "<Discovery><Peers><Peer address='127.0.0.1'/></Peers></Discovery>" if net_iface == "lo" else ""
    return (
        "<CycloneDDS><Domain Id='any'><General><Interfaces>"
        f"<NetworkInterface name='{net_iface}' priority='default' multicast='default'/>"
        f"</Interfaces></General>{peers}</Domain></CycloneDDS>"
    )


def participant(domain_id: int, net_iface: str | None):
    """A DomainParticipant on ``domain_id``, its Domain configured for ``net_iface`` once per process."""
    from cyclonedds.domain import Domain, DomainParticipant

    with _lock:
        if domain_id in _domains:
            iface, _ = _domains[domain_id]
            if iface != net_iface:
                raise RuntimeError(
                    f"DDS domain {domain_id} is already bound to {iface!r} in this process, not {net_iface!r}"
                )
        else:
            _domains[domain_id] = (net_iface, Domain(domain_id, domain_xml(net_iface)))
            log.info("DDS domain %d on interface %s", domain_id, net_iface or "<default>")
    return DomainParticipant(domain_id)


def writer_qos():
    """Reliable offers the most, so whatever the robot's reader requests is matched; keep-last 1 never blocks."""
    from cyclonedds.qos import Policy, Qos

    return Qos(Policy.Reliability.Reliable(max_blocking_time=0), Policy.History.KeepLast(1))


def reader_qos():
    """Best effort requests the least (matches any writer); only the newest sample matters."""
    from cyclonedds.qos import Policy, Qos

    return Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))


def write_cdr(writer, payload: bytes) -> None:
    """Publish an already-encoded sample (4-byte CDR header + payload), skipping the IDL objects."""
    from cyclonedds._clayer import ddspy_write
    from cyclonedds.core import DDSException

    ret = ddspy_write(writer._ref, payload)
    if ret < 0:
        raise DDSException(ret, f"writing {writer}")


def take_cdr(reader, n: int = 8) -> list[bytes]:
    """Take up to n raw samples (CDR with header), valid data only (no disposals)."""
    from cyclonedds._clayer import ddspy_take
    from cyclonedds.core import DDSException

    ret = ddspy_take(reader._ref, n)
    if isinstance(ret, int):
        raise DDSException(ret, f"taking from {reader}")
    return [data for data, info in ret if info.valid_data]
