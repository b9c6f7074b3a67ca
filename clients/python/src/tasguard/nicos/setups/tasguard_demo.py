# tasguard demo: six virtual motors at the embedded default instrument's pose (the daemon's
# `tasguard serve` without --instrument), guarded by the setup `tasguard` (through `tasguard_tas`).
#
#   tasguard serve --listen 127.0.0.1:50051 --data-dir /tmp/tasguard-demo
#   NICOS: NewSetup('tasguard_demo')
#   maw(stt, -60)            # safe
#   maw(stt, -175)           # refused: the sample-analyser arm would touch the monochromator shielding
#   maw(mtt, 60, stt, 60)    # refused: each is safe alone, not together
#   maw(tas, [1, 0, 0, 0])   # a TAS move, all six angles checked at once

description = 'tasguard demo: virtual TAS axes on the default instrument'
group = 'basic'
includes = ['tasguard_tas']


def motor(description, limits, curvalue, speed):
    # the limits and speeds of the default instrument file; speed=0 moves at once
    return device('nicos.devices.generic.VirtualMotor',
        description = description,
        unit = 'deg',
        abslimits = limits,
        curvalue = curvalue,
        speed = speed,
        precision = 0.001,
    )


devices = dict(
    mth = motor('monochromator crystal rotation (a1)', (-180, 180), 45, 2.0),
    mtt = motor('monochromator scattering angle (a2)', (0, 180), 90, 0.5),
    sth = motor('sample rotation (a3)', (-180, 180), 45, 3.0),
    stt = motor('sample scattering angle (a4)', (-180, 180), -90, 1.0),
    ath = motor('analyser crystal rotation (a5)', (-180, 180), 45, 2.0),
    att = motor('analyser scattering angle (a6)', (0, 180), 90, 1.5),
)
