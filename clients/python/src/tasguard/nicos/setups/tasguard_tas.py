# A triple-axis spectrometer stack (cell, monochromator, analyser, TAS) for the tasguard guard,
# for instruments that have none of their own (with your own tas/mono/ana/cell, include just
# `tasguard`). Replace the crystal values and the axis names with yours.

description = 'triple-axis spectrometer checked by tasguard'
group = 'lowlevel'
includes = ['tasguard']

MTH, MTT, STH, STT, ATH, ATT = 'mth', 'mtt', 'sth', 'stt', 'ath', 'att'

# The crystals of the monochromator and the analyser (both pyrolytic graphite, 002 here; give
# each its own parameters if yours differ).
PG_002 = dict(unit = 'A-1', dvalue = 3.355, material = 'PG', reflection = (0, 0, 2),
              scatteringsense = 1, crystalside = 1, abslimits = (0.5, 10))

devices = dict(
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
