"""tasguard.nicos in a NICOS session with a real NICOS cache (``nicos-cache`` from the same PyPI
package, in-memory database), as an installation runs it: the checks read positions from the
cache, and parameters such as offsets come from it."""
import getpass
import grp
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

import conftest
import nicos_harness as h
from nicos.commands.device import maw
from nicos.core import LimitError


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A nicos-cache process. NICOS finds its setup through INSTRUMENT=<package>.<instrument>."""
    root = tmp_path_factory.mktemp("nicos-cache")
    inst = root / "tgcache" / "inst"
    (inst / "setups").mkdir(parents=True)
    (root / "tgcache" / "__init__.py").write_text("")
    port = conftest.free_port()
    (inst / "nicos.conf").write_text(
        f'[nicos]\npid_path = "{root}/pid"\nlogging_path = "{root}/log"\n'
        f'user = "{getpass.getuser()}"\ngroup = "{grp.getgrgid(os.getgid()).gr_name}"\n')
    (inst / "setups" / "cache.py").write_text(f"""
description = 'test cache'
group = 'special'
devices = dict(
    DB = device('nicos.services.cache.database.MemoryCacheDatabase'),
    Server = device('nicos.services.cache.server.CacheServer', db = 'DB', server = 'localhost:{port}'),
)
""")
    exe = os.path.join(os.path.dirname(sys.executable), "nicos-cache")
    env = dict(os.environ, INSTRUMENT="tgcache.inst",
               PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    log = open(root / "cache.out", "wb")
    proc = subprocess.Popen([exe, "-S", "cache"], env=env, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            assert proc.poll() is None and time.monotonic() < deadline, (root / "cache.out").read_text()
            time.sleep(0.1)
    yield f"localhost:{port}"
    proc.terminate()
    proc.wait(timeout=30)
    log.close()


@pytest.fixture
def cached(cache, daemon, tmp_path):
    d = h.shipped_setups(str(tmp_path), daemon.target)
    h.write_setup(d, "cached", f"""
description = 'the demo with a cache'
includes = ['tasguard_demo']
sysconfig = dict(cache = {cache!r})
""")
    s = h.load(d, "cached")
    assert s.cache is not None
    yield s
    h.unload()


def test_checks_read_idle_axes_from_the_cache(cached):
    from nicos.devices.generic import VirtualMotor

    maw(h.dev("stt"), -60)  # every axis has been read once now, so its value is in the cache
    reads = []
    orig = VirtualMotor.doRead
    main = threading.current_thread()

    def counted(self, maxage=0):  # the check's reads, not those of the motion watcher's thread
        if threading.current_thread() is main:
            reads.append(str(self))
        return orig(self, maxage)
    VirtualMotor.doRead = counted
    try:
        maw(h.dev("stt"), -61)
        with pytest.raises(LimitError, match="would touch"):
            maw(h.dev("stt"), -175)
    finally:
        VirtualMotor.doRead = orig
    assert set(reads) <= {"stt"}  # the moved axis itself (its cached value is invalidated by its start)
    assert h.dev("stt").read(0) == pytest.approx(-61)


def test_offsets_kept_in_the_cache_are_used(cached):
    stt = h.dev("stt")
    stt.offset = -40
    assert cached.cache.get(stt, "offset") == -40  # stored in the cache, where NICOS keeps it
    with pytest.raises(LimitError, match="would touch"):
        maw(stt, -100)  # physical -140
    maw(stt, -20)
    assert h.physical("stt") == pytest.approx(-60)
    stt.offset = 0
