# tasguard collision guard for a triple-axis spectrometer: copy this setup into your instrument's
# setups directory and adapt the marked lines. Needs the `tasguard` package in NICOS's Python
# (python3 -m pip install tasguard, or clients/python of the tasguard repository).
#
# What it gives you:
#   * every move of the six axes (maw, move, rmaw, scans, dev.start, dev(x)) is checked by the
#     tasguard daemon before it starts, as ONE drive command with all the axes that move
#     together, in physical angles (value + offset);
#   * a TAS move (maw(tas, [h, k, l, E]), qscan, ...) sends all six computed angles at once, and
#     nothing starts unless the daemon and every axis' limits allow all six;
#   * if the guard is misconfigured, missing or cannot be created, or the daemon is down, slow
#     or hung, moves are refused with the reason (within `rpctimeout`). stop() is never asked;
#   * while the axes move, a watcher streams their positions to the daemon's live monitor and
#     stops them when it says STOP (a motor stalled or slower than the daemon models) or when
#     the daemon stops answering.
#
# The angles in the daemon's instrument file are PHYSICAL angles: what each motor reads with its
# NICOS offset at 0, with the same sign. `adjust(stt, ...)` and `setalign` change offsets; the
# guard converts with them (physical = value + offset).

description = 'tasguard collision guard and the guarded triple-axis instrument'
group = 'optional'

# The six axes. Replace these names with your motors' names; they must exist in a setup
# loaded together with this one (see `includes`), and be named in the daemon's instrument file
# as [axes.aN] motor = "...", or be mapped with `axismap`.
MTH, MTT, STH, STT, ATH, ATT = 'mth', 'mtt', 'sth', 'stt', 'ath', 'att'

# The crystals of the monochromator and the analyser (both pyrolytic graphite, 002 here; give
# each its own parameters if yours differ).
PG_002 = dict(unit = 'A-1', dvalue = 3.355, material = 'PG', reflection = (0, 0, 2),
              scatteringsense = 1, crystalside = 1, abslimits = (0.5, 10))

devices = dict(
    tasguard = device('tasguard.nicos.TasGuard',
        description = 'tasguard collision guard (controller of the six TAS axes)',
        # all six, always: the daemon checks the whole pose
        axes = [MTH, MTT, STH, STT, ATH, ATT],
        # where the daemon listens (`tasguard serve --listen ...`)
        address = '127.0.0.1:50051',
        # deadline of one check, from the question to the answer; no retries
        rpctimeout = 2.0,
        # how the motors drive, as the daemon models it: 'simultaneous' (NICOS starts all axes of
        # one command together), 'sequential' or 'linear'
        motionmode = 'simultaneous',
        # while an approved move runs, stream the axes' positions to the daemon's live motion
        # monitor and stop them on its STOP, on a broken stream or on an answer later than
        # watchtimeout (s); watchrate (Hz) must stay above 4 (the daemon's silence timeout 0.25 s)
        watchmoves = True,
        watchrate = 10.0,
        watchtimeout = 0.3,
        # device name -> tasguard axis, only if your motors are not called mth mtt sth stt ath att
        # axismap = {'m2t': 'a2', 's2t': 'a4', ...},   # then list all six
        # bearer token (if the daemon has one) and TLS root certificate
        # tokenfile = '/etc/tasguard/token',
        # cafile = '/etc/tasguard/ca.pem',
    ),
    # The sample cell and the monochromator/analyser (PG_002 above): replace with your own values.
    cell = device('nicos.devices.tas.Cell',
        description = 'sample unit cell',
    ),
    mono = device('nicos.devices.tas.Monochromator',
        description = 'monochromator, PG(002)',
        theta = MTH,
        twotheta = MTT,
        **PG_002
    ),
    ana = device('nicos.devices.tas.Monochromator',
        description = 'analyser, PG(002)',
        theta = ATH,
        twotheta = ATT,
        **PG_002
    ),
    # A nicos.devices.tas.TAS whose moves are checked with all six angles at once, and which
    # refuses every move of its axes while the guard device (`guard`) is missing or failed.
    tas = device('tasguard.nicos.GuardedTAS',
        description = 'triple-axis spectrometer, checked by tasguard',
        instrument = 'generic-tas',
        responsible = 'instrument scientist <tas@example.org>',
        guard = 'tasguard',
        cell = 'cell',
        mono = 'mono',
        ana = 'ana',
        phi = STT,
        psi = STH,
        # the daemon's senses: a2 +1, a4 -1, a6 +1 (its [axes.aN] sense)
        scatteringsense = (1, -1, 1),
        scanmode = 'CKF',
        scanconstant = 1.324257,   # kf (1/A) at a6 = 90 deg
        energytransferunit = 'meV',
    ),
)
