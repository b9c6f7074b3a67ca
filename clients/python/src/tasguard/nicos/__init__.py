"""tasguard for NICOS 3.x: the collision guard as NICOS devices. Imports ``nicos.core``.

Only NICOS setups import this package (``device('tasguard.nicos.TasGuard', ...)``); the rest of
``tasguard`` never does. Devices:

- :class:`TasGuard` (``tasguard.nicos.TasGuard``): the guard of the six TAS axes. The check sits
  in the start of every guarded motor (:mod:`tasguard.nicos.gate`: each device's ``doStart``, the
  Axis and the motor below it, under one lock per session), deciding (:mod:`tasguard.nicos.check`)
  the command being started, from the positions now and the remaining motion of every moving
  axis, as one drive command; devices created later are covered; a removed guard leaves its axes
  refusing; the configuration is compared with the daemon's instrument
  (:mod:`tasguard.nicos.config`); at rest, the motors' limits are narrowed to their free ranges
  (:mod:`tasguard.nicos.limits`).
- :class:`GuardedTAS` (``tasguard.nicos.GuardedTAS``): a ``nicos.devices.tas.TAS`` whose moves are
  checked with all six angles at once, and which refuses every move of its axes while the guard
  is missing.

While the axes of an approved command move, :class:`~tasguard.nicos.watcher.MotionWatcher`
streams their positions to the daemon's live motion monitor and stops them on its STOP or when the
stream breaks (``watchmoves``, ``watchrate``, ``watchtimeout``); the next wait on them raises
:class:`~tasguard.nicos.gate.CollisionStop`.

Setups to copy: :data:`SETUPS` (``tasguard.py``: the guard, to include from the instrument's base
setup; ``tasguard_tas.py``: a TAS stack with the guard; ``tasguard_demo.py``: virtual motors on the
daemon's embedded default instrument).
"""
import os

from .guard import TasGuard
from .tas import GuardedTAS

#: Directory of the shipped setup files.
SETUPS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "setups")

__all__ = ["TasGuard", "GuardedTAS", "SETUPS"]
