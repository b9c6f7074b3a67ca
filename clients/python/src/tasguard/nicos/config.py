"""The guard's NICOS configuration checked against the daemon's instrument (``GetScene``).

At creation of the guard and whenever one of its axes is created again, :func:`mismatches`
compares, for each axis a1..a6: the unit (deg), NICOS's absolute limits (physical degrees; the
user limits lie inside them) with the instrument file's (NICOS must not allow what the daemon
cannot check), the speed (a ``speed`` parameter within ``speedtolerance`` of the file's, since
the daemon times simultaneous motion with it), and, with a TAS device over these axes, its
scattering senses with the file's a2/a4/a6 ``sense``; the instrument's name and fingerprint with
the setup's ``instrument`` and ``fingerprint``. Any mismatch refuses every move, with the list.

The fingerprint (:func:`fingerprint`) is a SHA-256 over what the daemon reports of the
instrument itself (name, axes with their limits, speeds, accelerations, senses and wrap, and
every instrument body's shape and frame at the zero pose; obstacles excluded, they change at run
time), first 16 hex digits. A speed of 0 (a NICOS virtual motor moving at once) is not compared.
"""
from __future__ import annotations

import hashlib
from typing import Any, Dict, List

from ..v1 import guard_pb2 as pb


def scene(client: Any, timeout_s: float) -> Any:
    """The daemon's GetScene at the zero pose (one RPC, no retries)."""
    pose = pb.Angles(**{f"a{i}_deg": 0.0 for i in range(1, 7)})
    return client._call(client._stub.GetScene, pb.GetSceneRequest(pose=pose), timeout_s=timeout_s)


def fingerprint(sc: Any) -> str:
    h = hashlib.sha256()
    h.update(sc.instrument.encode())
    for a in sorted(sc.axes, key=lambda a: a.axis):
        h.update(repr((a.axis, a.motor, round(a.lower_deg, 9), round(a.upper_deg, 9), round(a.speed_deg_per_s, 9),
                       round(a.accel_deg_per_s2, 9), a.sense, a.wrap)).encode())
    for b in sc.bodies:
        if not b.obstacle:
            c = pb.SceneBody()
            c.CopyFrom(b)
            c.in_contact = False
            h.update(c.SerializeToString(deterministic=True))
    return h.hexdigest()[:16]


def _limits(dev: Any) -> List[tuple]:
    """NICOS's absolute limits, which are physical (without offset); user limits lie inside them."""
    try:
        lo, hi = dev.abslimits
    except Exception:
        return []
    return [("abslimits", float(lo), float(hi))]


def mismatches(sc: Any, chains: Dict[str, List[Any]], offsets: Dict[str, float], senses: Dict[str, int],
               instrument: str, fprint: str, speedtolerance: float) -> List[str]:
    """Every disagreement between the NICOS devices and the daemon's instrument, one sentence each.

    ``chains``: axis -> [device that moves, motor below, ...]; ``offsets``: axis -> physical - user
    of the first device; ``senses``: axis -> scattering sense NICOS drives (from a TAS), if any."""
    out: List[str] = []
    if instrument and sc.instrument != instrument:
        out.append(f"the daemon serves instrument {sc.instrument!r}, this setup is for {instrument!r}")
    fp = fingerprint(sc)
    if fprint and fp != fprint:
        out.append(f"the daemon's instrument {sc.instrument!r} has fingerprint {fp}, the setup says {fprint} "
                   f"(the instrument file changed: check it, then set fingerprint = {fp!r})")
    info = {a.axis: a for a in sc.axes}
    for axis, chain in sorted(chains.items()):
        a = info.get(axis)
        if a is None:
            out.append(f"the daemon has no axis {axis}")
            continue
        top = chain[0]
        for dev in chain:
            unit = getattr(dev, "unit", "deg")
            if unit not in ("deg", "degree", "degrees"):
                out.append(f"{dev} ({axis}) is in {unit!r}: the guard works in degrees")
        if not a.wrap:
            for name, lo, hi in _limits(top):
                if lo < a.lower_deg - 1e-9 or hi > a.upper_deg + 1e-9:
                    out.append(f"{top} ({axis}) {name} are [{lo:g}, {hi:g}] deg physical, wider than the daemon's "
                               f"[{a.lower_deg:g}, {a.upper_deg:g}]")
        speed = next((float(d.speed) for d in chain if "speed" in getattr(d, "parameters", {})), None)
        if speed and a.speed_deg_per_s > 0 and abs(speed - a.speed_deg_per_s) > speedtolerance * a.speed_deg_per_s:
            out.append(f"{top} ({axis}) moves at {speed:g} deg/s, the daemon models {a.speed_deg_per_s:g} deg/s")
        if axis in senses and a.sense and senses[axis] != a.sense:
            out.append(f"the TAS drives {axis} with scattering sense {senses[axis]:+d}, the daemon's sense is "
                       f"{a.sense:+d}")
    return out
