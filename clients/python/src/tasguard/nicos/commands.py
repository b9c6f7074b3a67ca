"""The NICOS command a check belongs to, found on the call stack.

NICOS asks a controller about one device at a time: ``maw(mtt, 60, stt, 60)`` calls
``mtt.isAllowed(60)``, then ``stt.isAllowed(60)``, and starts both only when both said yes. Two
targets that are safe alone can collide together, so the guard must see the whole command when
it is asked about its first device. NICOS has no hook for that; the command is, however, in the
local variables of the NICOS function that is executing it. :func:`current_command` walks the
stack through these functions (identified by their code objects, not by name) and returns their
(device, position) pairs:

- ``nicos.commands.device._basemove(dev_pos_list, waithook, poshook)``: ``move``, ``maw``,
  ``rmove``, ``rmaw`` (and ``drive``/``switch``, which are the same commands). Entries already
  checked are taken from its ``movelist`` (their converted positions); relative moves go through
  its ``poshook``.
- ``nicos.core.scan.Scan.moveDevices(devices, positions)``: every step of every scan.
- ``nicos.core.device.Moveable.start(pos)``: ``dev.start(pos)``, ``dev.maw(pos)``, ``dev(pos)``.

The result is computed fresh for every check, from the live frame: nothing is remembered between
commands. When this NICOS does not have these functions with these variables,
:data:`UNSUPPORTED` says why, and the guard refuses every move.
"""
from __future__ import annotations

import sys
from typing import Any, List, Optional, Tuple

from nicos.commands import device as _device_commands
from nicos.core import Moveable
from nicos.core.scan import Scan

Entry = Tuple[Any, Any, bool]  # (device, position as NICOS will start it, whether it may yet be refused)


def _code(func: Any, needed: Tuple[str, ...]) -> Tuple[Optional[Any], str]:
    code = getattr(func, "__code__", None)
    if code is None:
        return None, f"{func!r} has no code object"
    missing = [v for v in needed if v not in code.co_varnames]
    if missing:
        return None, f"{code.co_name} has no local {', '.join(missing)}"
    return code, ""


_BASEMOVE, _why1 = _code(getattr(_device_commands, "_basemove", None), ("dev_pos_list", "poshook", "movelist", "devs"))
_MOVEDEVICES, _why2 = _code(getattr(Scan, "moveDevices", None), ("devices", "positions", "dev"))
_START, _why3 = _code(getattr(Moveable, "start", None), ("self", "pos"))
#: Why this NICOS cannot be supported ("" when it can).
UNSUPPORTED = "; ".join(w for w in (_why1, _why2, _why3) if w)


def _command_frames() -> List[Any]:
    """The frames of the recognised NICOS move functions on the stack, innermost first."""
    frame, found = sys._getframe(1), []
    while frame is not None:
        if frame.f_code in (_BASEMOVE, _MOVEDEVICES, _START):
            found.append(frame)
        frame = frame.f_back
    return found


def _basemove_entries(loc: dict) -> List[Entry]:
    """Every entry still to start: ``_basemove`` checks them all, then starts them one by one
    (``devs``: those started); an entry not yet checked is checked the way NICOS will."""
    from nicos.commands.device import _devposlist  # the same expansion of the arguments NICOS uses

    started = {id(dev) for dev in loc.get("devs") or ()}
    checked = {id(dev): pos for dev, pos in loc.get("movelist") or ()}
    poshook = loc.get("poshook")
    out: List[Entry] = []
    for dev, pos in _devposlist(loc["dev_pos_list"], Moveable):
        if id(dev) in started:
            continue
        if id(dev) in checked:
            out.append((dev, checked[id(dev)], False))
            continue
        if poshook:
            pos = poshook(dev, pos)
        out.append((dev, dev.valuetype(pos), False))
    return out


def _movedevices_entries(loc: dict) -> List[Entry]:
    """A scan starts its devices one by one and goes on after a refused one: the entries from the
    one being started on (those before it started or were skipped); the later ones may yet be
    refused by their own checks."""
    pairs = list(zip(loc["devices"], loc["positions"]))
    current = loc.get("dev")
    first = next((i for i, (d, _) in enumerate(pairs) if d is current), 0)
    return [(d, p, i > first) for i, (d, p) in enumerate(pairs) if i >= first]


def _entries(frame) -> List[Entry]:
    loc = frame.f_locals
    if frame.f_code is _BASEMOVE:
        return _basemove_entries(loc)
    if frame.f_code is _MOVEDEVICES:
        return _movedevices_entries(loc)
    dev = loc["self"]
    return [(dev, dev.valuetype(loc["pos"]), False)]


def current_command() -> Tuple[Optional[object], List[Entry]]:
    """(frame, entries) of the NICOS move command being executed, or (None, []); the entries
    still to start, each (device, position, may yet be refused).

    The frame is the outermost recognised one: it identifies the command while it runs (the guard
    keeps one verdict per command). The entries are those of every recognised frame, outermost
    first: ``maw(tas, q)`` and, inside ``TAS.doStart``, ``stt.start(x)``; a device whose
    ``doStart`` calls ``move(a, x, b, y)`` adds a and b to its own command. Raises what NICOS
    itself would raise for an entry it cannot start (a bad value, a busy device in a relative
    move): that command will not start anything.
    """
    frames = _command_frames()
    if not frames:
        return None, []
    entries: List[Entry] = []
    for frame in reversed(frames):
        entries += _entries(frame)
    return frames[-1], entries
