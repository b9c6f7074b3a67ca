"""Which device really moves, in which coordinate: aliases, offsets, and the axes of a TAS move.

- **Aliases.** A ``DeviceAlias`` forwards ``start`` to the device it points to, and NICOS asks
  that device's controllers. :func:`resolve` follows the alias chain to it.
- **Offsets.** NICOS shows user values: for a ``HasOffset`` device, ``read()`` is the hardware
  (dial) position minus ``offset``, and ``start(x)`` drives the hardware to ``x + offset``
  (``HasOffset.doAdjust``; ``adjust`` and ``setalign`` change the offset). The instrument file's
  angles are physical (the hardware angle, with the same zero and sign), so
  ``physical = user + offset``. A class that overrides ``doAdjust`` has its own convention; its
  sign must be given (``offsetsigns``), or the guard refuses.
- **TAS moves.** :func:`tas_targets` computes the six axis targets of a ``nicos.devices.tas.TAS``
  position exactly as ``TAS.doStart`` and ``Monochromator.doStart`` will drive them; a
  ``MultiSwitcher`` position is its mapping's tuple of targets.
"""
from __future__ import annotations

from typing import Any, Dict, Mapping, Optional

from nicos.core import DeviceAlias
from nicos.core.device import NoDevice
from nicos.core.mixins import HasOffset
from nicos.devices.generic.switcher import MultiSwitcher
from nicos.devices.tas.mono import Monochromator, from_k, thetaangle, to_k
from nicos.devices.tas.spectro import TAS

#: TAS attachment -> tasguard axis: (path through the attached devices, axis).
TAS_AXES = ((("mono", "theta"), "a1"), (("mono", "twotheta"), "a2"), (("psi",), "a3"), (("phi",), "a4"),
            (("ana", "theta"), "a5"), (("ana", "twotheta"), "a6"))


class AxisError(Exception):
    """A device that cannot be guarded as configured (the message says why and what to do)."""


def resolve(dev: Any) -> Any:
    """The device that really moves: follows DeviceAlias chains. Raises AxisError for an alias
    that points to nothing or in a circle."""
    seen = []
    while isinstance(dev, DeviceAlias):
        if any(dev is s for s in seen):
            raise AxisError(f"alias {seen[0]} points in a circle")
        seen.append(dev)
        dev = dev._obj
    if isinstance(dev, NoDevice) or dev is None:
        raise AxisError(f"alias {seen[0] if seen else dev} points to no device")
    return dev


def offset_sign(dev: Any, signs: Mapping[str, int]) -> int:
    """+1 where physical = user + offset (NICOS's HasOffset convention), -1 for the reverse, 0 for
    a device without an offset. ``signs``: explicit signs by device name."""
    name = str(dev)
    if name in signs:
        return int(signs[name])
    if not isinstance(dev, HasOffset):
        return 0
    if type(dev).doAdjust is not HasOffset.doAdjust:
        raise AxisError(f"{name} ({type(dev).__name__}) has its own offset convention (it overrides doAdjust): "
                        f"set offsetsigns = {{{name!r}: 1}} if its value is hardware - offset, -1 if hardware + "
                        f"offset")
    return 1


def offset_of(dev: Any, sign: int) -> float:
    if not sign:
        return 0.0
    value = float(dev.offset)
    return sign * value


def mono_angles(mono: Any, k: float, sense: int) -> Dict[Any, float]:
    """{theta device: angle, twotheta device: angle} as ``Monochromator.doStart`` drives them for
    wave vector ``k`` (1/Å) with scattering sense ``sense``."""
    try:
        angle = thetaangle(mono.dvalue, mono.order, k)
    except ValueError:
        raise AxisError(f"{mono}: wavelength not reachable with d={mono.dvalue:.3f} A and n={mono.order}") from None
    tt = 2.0 * angle * sense
    th = (angle - 90.0) * sense + 90.0 * mono.crystalside
    if mono.reltheta:
        th -= tt
    return {mono._attached_theta: th, mono._attached_twotheta: tt}


def mono_targets(mono: Any, pos: Any) -> Dict[Any, float]:
    """The monochromator's own move (``maw(mono, 2.662)``)."""
    return mono_angles(mono, to_k(float(pos), mono.unit), mono.scatteringsense)


def tas_targets(tas: Any, pos: Any) -> Dict[Any, float]:
    """{device: user target} of every axis a TAS move to ``pos`` (h, k, l, E) starts."""
    qh, qk, ql, ny = pos
    ny = tas._thz(ny)
    ki, kf, phi, psi, alpha = tas._attached_cell.cal_angles(
        [qh, qk, ql], ny, tas.scanmode, tas.scanconstant, tas.scatteringsense[1], tas.axiscoupling, tas.psi360)
    out: Dict[Any, float] = {tas._attached_phi: phi, tas._attached_psi: psi}
    if tas._attached_alpha is not None:
        out[tas._attached_alpha] = alpha
    mono, ana = tas._attached_mono, tas._attached_ana
    # TAS.doStart sets the monochromators' senses from its own before it starts them
    out.update(mono_angles(mono, to_k(from_k(ki, mono.unit), mono.unit), tas.scatteringsense[0]))
    if tas.scanmode != "DIFF":
        out.update(mono_angles(ana, to_k(from_k(kf, ana.unit), ana.unit), tas.scatteringsense[2]))
    return out


def tas_axes(tas: Any) -> Dict[str, Any]:
    """{axis: device (maybe an alias)} of the six TAS axes, found through its attachments."""
    out = {}
    for path, axis in TAS_AXES:
        dev: Optional[Any] = tas
        for step in path:
            dev = resolve(dev)._adevs.get(step)
            if dev is None:
                raise AxisError(f"{tas}: no {'.'.join(path)} device for {axis}")
        out[axis] = dev
    return out


def expand(dev: Any, pos: Any) -> Dict[Any, float]:
    """{device: user target} of the axes a move of ``dev`` to ``pos`` starts, for devices that
    move several axes themselves (a TAS, a TAS monochromator, a MultiSwitcher); else {dev: pos}."""
    real = resolve(dev)
    if isinstance(real, TAS):
        return tas_targets(real, pos)
    if isinstance(real, Monochromator):
        return mono_targets(real, pos)
    if isinstance(real, MultiSwitcher):  # it starts its moveables one after the other
        raw = real._mapTargetValue(pos)
        return dict(zip(real._attached_moveables, raw))
    return {real: pos}


def chain(real: Any) -> list:
    """[the device that moves, the motor below it, ...]: follows an Axis' attached ``motor``
    (``nicos.devices.generic.Axis`` starts it from its positioning thread)."""
    out = [real]
    dev = real
    while True:
        below = getattr(dev, "_adevs", {}).get("motor")
        if below is None or isinstance(below, list) or any(below is d for d in out):
            return out
        below = resolve(below)
        out.append(below)
        dev = below
