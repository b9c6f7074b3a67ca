# tasguard collision guard for a triple-axis spectrometer: copy this setup into your instrument's
# setups directory, adapt the marked lines, and INCLUDE IT FROM YOUR INSTRUMENT'S BASE SETUP
# (includes = ['tasguard']), so that it is loaded whenever the axes are. Needs the `tasguard`
# package in NICOS's Python (python3 -m pip install tasguard, or clients/python of the tasguard
# repository). It works with the instrument's own tas/mono/ana/cell devices (a drop-in: nothing
# else to change); `tasguard_tas.py` is a TAS stack for instruments that have none.
#
# What it gives you:
#   * every start of the six axes and of the motors below them is checked by the tasguard
#     daemon where NICOS starts the motor (its doStart): maw, move, rmaw, scans, dev.start,
#     dev(x), a TAS or monochromator move, an Axis' positioning thread; as ONE drive command
#     with all the axes of the command and those already moving, in physical angles (value +
#     offset), under one lock per session;
#   * devices created, re-created or aliased later are checked the same way;
#   * if the guard is misconfigured, disagrees with the daemon's instrument, was removed or
#     cannot be created, or the daemon is down, slow or hung, moves are refused with the reason
#     (within `rpctimeout`). stop() is never asked;
#   * a motor re-zeroed with setPosition refuses moves until tasguard.confirmzero('stt');
#   * while the axes move, a watcher streams their positions to the daemon's live monitor and
#     stops them when it says STOP (a motor stalled or slower than the daemon models) or when
#     the daemon stops answering; the wait on the stopped axes (maw, scans) raises an error.
#
# The angles in the daemon's instrument file are PHYSICAL angles: what each motor reads with its
# NICOS offset at 0, with the same sign. `adjust(stt, ...)` and `setalign` change offsets; the
# guard converts with them (physical = value + offset).

description = 'tasguard collision guard and the guarded triple-axis instrument'
group = 'lowlevel'

# The six axes. Replace these names with your motors' names; they must exist in a setup
# loaded together with this one (see `includes`), and be named in the daemon's instrument file
# as [axes.aN] motor = "...", or be mapped with `axismap`.
MTH, MTT, STH, STT, ATH, ATT = 'mth', 'mtt', 'sth', 'stt', 'ath', 'att'

devices = dict(
    tasguard = device('tasguard.nicos.TasGuard',
        description = 'tasguard collision guard (controller of the six TAS axes)',
        # all six, always: the daemon checks the whole pose
        axes = [MTH, MTT, STH, STT, ATH, ATT],
        # where the daemon listens (`tasguard serve --listen ...`)
        address = '127.0.0.1:50051',
        # deadline of one check, from the question to the answer; no retries
        rpctimeout = 2.0,
        # the daemon's instrument this setup is for: its name, and the fingerprint the guard's
        # error names when it is wrong ('' = not checked). NICOS's units, limits, speeds and TAS
        # senses are compared with the daemon's at start-up; any mismatch refuses every move.
        instrument = 'generic-tas',
        fingerprint = '',
        # while the instrument is at rest, narrow each motor's user limits to the range it may
        # travel alone without a contact (the daemon's GetAxisRanges), so that a start that does
        # not ask the guard is refused by the motor itself; the user's limits come back for
        # approved moves and on shutdown, and are never widened
        dynamiclimits = True,
        # while an approved move runs, stream the axes' positions to the daemon's live motion
        # monitor and stop them on its STOP, on a broken stream or on an answer later than
        # watchtimeout (s) or 3 measured round trips of the link; watchrate (Hz) must stay above 4
        # (the daemon's silence timeout 0.25 s)
        watchmoves = True,
        watchrate = 10.0,
        watchtimeout = 0.3,
        # device name -> tasguard axis, only if your motors are not called mth mtt sth stt ath att
        # axismap = {'m2t': 'a2', 's2t': 'a4', ...},   # then list all six
        # bearer token (if the daemon has one) and TLS root certificate
        # tokenfile = '/etc/tasguard/token',
        # cafile = '/etc/tasguard/ca.pem',
    ),
)
