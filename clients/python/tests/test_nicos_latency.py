"""tasguard.nicos in real NICOS with a daemon that is slow or hung (a TCP proxy in front of the real
daemon, or a listener that never answers): safety must not depend on latency, refusals come
within ``rpctimeout``, and stop() is never blocked."""
import threading
import time

import pytest

import nicos_harness as h
from nicos.commands.device import maw, move
from nicos.core import LimitError, status

RPCTIMEOUT = 1.0
SLACK = 0.75  # what the test machine may add to a deadline (thread switches, a busy CI box)


@pytest.fixture
def proxy(daemon):
    p = h.Proxy(daemon.target)
    yield p
    p.close()


@pytest.fixture
def slow(proxy, tmp_path):
    """The demo setups, talking to the daemon through the proxy."""
    h.load(h.shipped_setups(str(tmp_path), proxy.address, rpctimeout=8.0))
    yield proxy
    h.unload()


def test_collision_of_two_axes_is_refused_when_every_check_takes_over_a_second(slow):
    slow.delay_s = 1.2
    t0 = time.monotonic()
    maw(h.dev("stt"), -89)  # safe; only to see the delay
    assert time.monotonic() - t0 >= 1.2
    before = h.positions()
    with pytest.raises(LimitError, match="would touch"):
        maw(h.dev("mtt"), 60, h.dev("ath"), 44, h.dev("stt"), 60)
    assert h.positions() == before
    maw(h.dev("tas"), [1, 0, 0, 0])  # a TAS move is one check too
    assert h.dev("tas").read(0) == pytest.approx([1, 0, 0, 0], abs=1e-4)


def test_hung_daemon_refuses_within_the_deadline(tmp_path):
    hung = h.HungListener()
    try:
        h.load(h.shipped_setups(str(tmp_path), hung.address, rpctimeout=RPCTIMEOUT))
        for name, target in (("stt", -60), ("tas", [1, 0, 0, 0])):
            before = h.positions()
            t0 = time.monotonic()
            with pytest.raises(LimitError) as exc:
                maw(h.dev(name), target)
            took = time.monotonic() - t0
            assert "did not answer in time" in str(exc.value) and hung.address in str(exc.value)
            assert took < RPCTIMEOUT + SLACK, f"refused after {took:.2f} s, deadline {RPCTIMEOUT} s"
            assert h.positions() == before
    finally:
        h.unload()
        hung.close()


def test_stop_is_never_blocked_while_a_check_hangs(proxy, tmp_path):
    # the motion watcher off: its samples would be swallowed too, and this test must know when the
    # check itself is in flight (test_nicos_watch.py: a hung daemon mid-move stops the axes)
    h.load(h.shipped_setups(str(tmp_path), proxy.address, rpctimeout=RPCTIMEOUT, watch=False), instant=False)
    try:
        stt = h.dev("stt")
        stt.speed = 1.0
        move(stt, -80)  # approved, now driving at 1 deg/s
        assert stt.status(0)[0] == status.BUSY
        proxy.hang = True  # from now on the daemon never hears a question
        outcome = {}

        def other_move():
            t0 = time.monotonic()
            try:
                maw(h.dev("mth"), 44)
                outcome["result"] = "moved"
            except Exception as err:
                outcome["result"] = str(err)
            outcome["took"] = time.monotonic() - t0

        worker = threading.Thread(target=other_move)
        worker.start()
        deadline = time.monotonic() + 5
        while proxy.swallowed == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proxy.swallowed > 0 and worker.is_alive()  # the check is in flight now
        t0 = time.monotonic()
        stt.stop()
        h.dev("tasguard").stop()
        stopped_in = time.monotonic() - t0
        assert stopped_in < 0.5, f"stop took {stopped_in:.2f} s"
        stt.wait()  # the virtual motor's thread notices the stop within its step (0.1 s)
        pos = stt.read(0)
        assert -90 < pos < -80
        worker.join(timeout=RPCTIMEOUT + 5)
        assert "did not answer in time" in outcome["result"]
        assert outcome["took"] < RPCTIMEOUT + SLACK
        assert h.dev("mth").read(0) == 45
        time.sleep(0.3)
        assert stt.read(0) == pos  # it really stopped
    finally:
        h.unload()


def test_daemon_slower_than_the_deadline_refuses_within_it(proxy, tmp_path):
    h.load(h.shipped_setups(str(tmp_path), proxy.address, rpctimeout=RPCTIMEOUT))
    try:
        proxy.delay_s = RPCTIMEOUT + 0.5  # the answer would come, but too late
        before = h.positions()
        t0 = time.monotonic()
        with pytest.raises(LimitError, match="did not answer in time"):
            maw(h.dev("stt"), -60)
        assert time.monotonic() - t0 < RPCTIMEOUT + SLACK
        assert h.positions() == before
    finally:
        h.unload()
