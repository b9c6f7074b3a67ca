"""tasguard for NICOS 3.x: the collision guard as NICOS devices. Imports ``nicos.core``.

Only NICOS setups import this package (``device('tasguard.nicos.TasGuard', ...)``); the rest of
``tasguard`` never does. Devices:

- :class:`TasGuard` (``tasguard.nicos.TasGuard``): the controller of the six TAS axes. Every
  move of them (``maw``, ``move``, scans, ``dev.start``) is checked as one drive command, in
  physical angles, before anything starts.
- :class:`GuardedTAS` (``tasguard.nicos.GuardedTAS``): a ``nicos.devices.tas.TAS`` whose moves are
  checked with all six angles at once, and which refuses every move of its axes while the guard
  is missing.

While the axes of an approved command move, :class:`~tasguard.nicos.watcher.MotionWatcher`
streams their positions to the daemon's live motion monitor and stops them on its STOP or when the
stream breaks (started by ``TasGuard.moveApproved(start, target)``, called once per approved
command just before its axes start; the parameters ``watchmoves``, ``watchrate``, ``watchtimeout``).

Setups to copy: :data:`SETUPS` (``tasguard.py``: guard and TAS; ``tasguard_demo.py``: virtual
motors on the daemon's embedded default instrument).
"""
import os

from .guard import TasGuard
from .tas import GuardedTAS

#: Directory of the shipped setup files.
SETUPS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "setups")

__all__ = ["TasGuard", "GuardedTAS", "SETUPS"]
