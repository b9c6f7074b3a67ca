"""GuardedTAS: a ``nicos.devices.tas.TAS`` whose moves are checked as one, before anything starts.

``TAS.doIsAllowed`` checks the monochromators through ``Monochromator.doIsAllowed``, which checks
only the two-theta axes; the crystal axes (mth, ath) are first checked inside ``TAS.doStart``,
after stt, sth and mtt have started. ``GuardedTAS.doIsAllowed`` computes all six angles as
``doStart`` will drive them, has the guard check them as ONE drive command, and checks every
axis' own limits, all before ``doStart`` starts anything.

It is also the interlock for a guard that is missing: it registers itself as a controller of
its six axes, and refuses every move of them (and of itself) while the guard device named by
``guard`` cannot be had (not configured, failed to create) or does not guard exactly these six
axes as a1..a6.
"""
from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

from nicos import session
from nicos.core import LimitError, Param
from nicos.core.mixins import IsController
from nicos.devices.tas.spectro import TAS

from . import axes as ax
from .guard import TasGuard


class GuardedTAS(IsController, TAS):
    """TAS checked by the tasguard collision guard: ``maw(tas, [h, k, l, E])`` is refused before any
    axis starts when the six angles it drives would collide, or any axis is out of its limits."""

    parameters = {
        "guard": Param("name of the TasGuard device that checks this instrument", type=str, default="tasguard"),
    }

    def doInit(self, mode):
        TAS.doInit(self, mode)
        self._interlock()

    def _interlock(self) -> Dict[str, Any]:
        """{axis: device that moves} of the six axes, each with this device as a controller."""
        real = {}
        for axis, dev in ax.tas_axes(self).items():
            real[axis] = ax.resolve(dev)
            real[axis]._controllers.add(self._name)
        return real

    def _guard(self) -> Tuple[Optional[TasGuard], str]:
        """The guard, or None and why every move is refused."""
        guard = session.devices.get(self.guard)  # not created here: NICOS may be iterating controllers
        if guard is None:
            why = session.device_failures.get(self.guard) or "it does not exist (CreateDevice it)"
            return None, f"collision guard {self.guard!r} is not available, so no TAS axis may move: {why}"
        if not isinstance(guard, TasGuard):
            return None, f"{self.guard!r} is a {type(guard).__name__}, not a tasguard.nicos.TasGuard"
        try:
            real = self._interlock()
        except ax.AxisError as err:
            return None, f"{self}: {err}"
        why = guard._unusable()
        if why:
            return None, why
        mine = guard._real
        wrong = [f"{axis} is {dev} here but {mine.get(axis, 'nothing')} for {guard}"
                 for axis, dev in real.items() if mine.get(axis) is not dev]
        if wrong:
            return None, f"{self} and {guard} disagree about the axes, every move is refused: {'; '.join(wrong)}"
        return guard, ""

    def isAdevTargetAllowed(self, adev, adevtarget):
        guard, why = self._guard()
        if guard is None:
            return False, why
        return True, ""  # the guard is a controller of each axis itself and answers for it

    def doIsAllowed(self, pos):
        guard, why = self._guard()
        if guard is None:
            return False, why
        try:
            targets = ax.tas_targets(self, pos)
        except ax.AxisError as err:  # a wavelength the monochromator cannot reach
            return False, str(err)
        except Exception as err:  # ComputationError: no such (h, k, l, E) in this scan mode
            return False, f"cannot compute the angles: {err}"
        with guard.command([(self, pos)]):
            ok, why = guard.check_command()  # all six axes, as one drive command
            if not ok:
                return False, why
            for dev, value in targets.items():  # their own limits (the guard's answer is reused)
                ok, why = dev.isAllowed(value)
                if not ok:
                    return False, f"{dev} -> {dev.format(value, unit=True)}: {why}"
            return TAS.doIsAllowed(self, pos)

    def doStart(self, target):
        guard, why = self._guard()
        if guard is None:  # only when the guard vanished between the check and the start
            raise LimitError(self, why)
        with guard.command([(self, target)]):
            TAS.doStart(self, target)
