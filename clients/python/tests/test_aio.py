"""AsyncGuardClient against the real daemon (coroutines run with asyncio.run; no pytest-asyncio)."""
import asyncio
import inspect
import math
import time

import grpc
import grpc.aio
import pytest

import tasguard
import tasguard.aio
from conftest import free_port

START = {"a2": 90, "a4": -90}
DEWAR = {"name": "dewar", "cylinder": {"base_m": [-1.0, -4.0, 0.0], "radius_m": 0.3, "height_m": 1.5}}


def run(coro_fn, *args, **kw):
    """Runs ``coro_fn(client)`` with an AsyncGuardClient made inside the event loop."""
    async def main():
        async with tasguard.AsyncGuardClient(*args, **kw) as c:
            return await coro_fn(c)
    return asyncio.run(main())


def test_exported_and_mirrors_sync_api():
    assert tasguard.AsyncGuardClient is tasguard.aio.AsyncGuardClient
    assert "AsyncGuardClient" in tasguard.__all__
    sync_sig = inspect.signature(tasguard.GuardClient.__init__)
    assert inspect.signature(tasguard.AsyncGuardClient.__init__) == sync_sig  # same arguments and defaults
    public = [n for n in vars(tasguard.GuardClient) if not n.startswith("_") and n != "close"]
    assert "monitor" in public
    for name in public:
        method = getattr(tasguard.AsyncGuardClient, name)
        params = inspect.signature(getattr(tasguard.GuardClient, name)).parameters
        assert inspect.signature(method).parameters == params, name
        # the streams return objects to iterate (async for / async with), the rest are coroutines
        assert inspect.iscoroutinefunction(method) == (name not in ("watch_events", "monitor")), name
    assert inspect.signature(tasguard.AsyncMonitor.sample) == inspect.signature(tasguard.Monitor.sample)
    assert inspect.iscoroutinefunction(tasguard.AsyncMonitor.sample)


def test_validate_safe_and_refused(daemon):
    async def go(c):
        return await c.validate_move(START, {"a4": -60}), await c.validate_move(START, {"a4": -175})
    safe, refused = run(go, daemon.target)
    assert isinstance(safe, tasguard.Verdict)
    assert safe.safe and safe.outcome == "safe" and safe.contact is None and safe.min_clearance_m > 0
    assert not refused.safe and refused.outcome == "contact"
    assert refused.contact is not None and len(refused.contact.bodies) == 2 and refused.last_safe_pose
    sync = daemon.client()
    assert sync.validate_move(START, {"a4": -175}) == refused
    sync.close()


def test_nan_names_the_field(daemon):
    async def go(c):
        with pytest.raises(tasguard.InvalidArgument) as e:
            await c.validate_move(START, {"a4": math.nan})
        return e.value
    err = run(go, daemon.target)
    assert err.field == "command.target.a4_deg" and err.code == grpc.StatusCode.INVALID_ARGUMENT


def test_field_from_aio_trailing_metadata():
    """The field comes from the tasguard-field trailer (grpc.aio.Metadata) even without a message prefix."""
    calls = []

    async def bad(req, timeout=None, metadata=None):
        calls.append(timeout)
        raise grpc.aio.AioRpcError(grpc.StatusCode.INVALID_ARGUMENT, grpc.aio.Metadata(),
                                   grpc.aio.Metadata(("tasguard-field", "goal.angles.a2_deg")),
                                   details="out of limits")

    async def go(c):
        with pytest.raises(tasguard.InvalidArgument) as e:
            await c._call(bad, None)
        return e.value
    err = run(go, "127.0.0.1:1", retries=3, backoff_s=0.0)
    assert err.field == "goal.angles.a2_deg" and len(calls) == 1  # not retried


def test_retry_only_idempotent_calls():
    from tasguard.v1 import guard_pb2 as pb
    calls = []

    def flaky(response):
        async def rpc(req, timeout=None, metadata=None):
            calls.append(timeout)
            if len(calls) < 3:
                raise grpc.aio.AioRpcError(grpc.StatusCode.UNAVAILABLE, grpc.aio.Metadata(), grpc.aio.Metadata(),
                                           details="road map rebuilding, retry in 1 s")
            return response
        return rpc

    async def go(c):
        c._stub.GetStatus = flaky(pb.GetStatusResponse(serving=True))
        assert (await c.get_status()).serving
        assert len(calls) == 3 and calls[0] == 5  # retried, each with the default deadline
        calls.clear()
        c._stub.UpdateObstacles = flaky(pb.UpdateObstaclesResponse(applied=True))
        with pytest.raises(tasguard.Unavailable) as e:
            await c.update_obstacles(remove=["x"])
        assert len(calls) == 1 and not isinstance(e.value, tasguard.Unreachable)  # never retried
    run(go, "127.0.0.1:1", retries=3, backoff_s=0.0)


def test_plan_path_nicos_equals_sync(daemon):
    args = ({"a2": 90, "a4": 90}, {"a2": 90, "a4": -90})

    async def go(c):
        return await c.plan_path(*args, export="nicos")
    plan = run(go, daemon.target)
    sync = daemon.client()
    expected = sync.plan_path(*args, export="nicos")
    sync.close()
    assert plan.found and "maw(" in plan.export_text
    assert plan.export_text == expected.export_text and plan == expected


def test_read_methods_match_sync(daemon):
    async def go(c):
        return (await c.health(), await c.health(service="no.such.Service"), await c.get_status(),
                await c.get_obstacles(),
                await c.validate_moves([(START, {"a4": -60}), {"start": START, "target": {"a4": -175}}]),
                await c.evaluate_targets(START, [{"a4": -60}, {"h": 1, "k": 0, "l": 0, "energy_mev": 0}]),
                await c.compute_angles(hkle={"h": 1, "k": 0, "l": 0, "energy_mev": 0}),
                await c.render_config_space(width_px=400, height_px=300),
                await c.get_axis_ranges(), await c.get_axis_ranges({"a4": 0}))
    health, unknown, status, obstacles, verdicts, evals, angles, png, ranges, ranges0 = run(go, daemon.target)
    s = daemon.client()
    assert (health, unknown) == ("SERVING", "SERVICE_UNKNOWN")
    assert status.serving and status.versions == s.get_status().versions
    assert obstacles == s.get_obstacles()
    assert [v.safe for v in verdicts] == [True, False]
    assert evals == s.evaluate_targets(START, [{"a4": -60}, {"h": 1, "k": 0, "l": 0, "energy_mev": 0}])
    assert angles == s.compute_angles(hkle={"h": 1, "k": 0, "l": 0, "energy_mev": 0})
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert ranges == s.get_axis_ranges() and ranges["a4"].upper.bound == "contact"
    assert ranges0 == s.get_axis_ranges({"a4": 0}) and ranges0.pose["a4"] == 0
    s.close()


def test_concurrent_validate_moves(daemon):
    targets = [{"a4": -60} if i % 2 == 0 else {"a4": -175} for i in range(50)]

    async def go(c):
        return await asyncio.gather(*(c.validate_move(START, tg) for tg in targets))
    verdicts = run(go, daemon.target)
    assert len(verdicts) == 50
    assert [v.safe for v in verdicts] == [i % 2 == 0 for i in range(50)]
    assert len({v.versions for v in verdicts}) == 1
    assert all(v == verdicts[i % 2] for i, v in enumerate(verdicts))  # identical answers for identical moves


def test_watch_sees_obstacle_update_with_token(token_daemon):
    name = "aio-watch-probe"

    async def go(c):
        async with c.watch_events() as stream:
            first = await stream.__anext__()
            assert isinstance(first, tasguard.StatusEvent) and first.status.serving

            async def collect():
                seen = []
                async for ev in stream:
                    seen.append(ev)
                    if isinstance(ev, tasguard.ObstaclesChangedEvent):
                        return seen
                return seen

            reader = asyncio.ensure_future(collect())
            await asyncio.sleep(0.2)
            r = await c.update_obstacles(add=[{"name": name, "sphere": {"center_m": [5, 5, 0.5], "radius_m": 0.2}}])
            seen = await asyncio.wait_for(reader, 30)
        rest = [ev async for ev in stream]  # cancelled: iteration ends
        await c.update_obstacles(remove=[name])
        return r, seen, rest

    assert token_daemon.token
    r, seen, rest = run(go, token_daemon.target, token=token_daemon.token)
    assert r.applied
    changed = [e for e in seen if isinstance(e, tasguard.ObstaclesChangedEvent)]
    assert changed and changed[0].obstacles_version == r.obstacles_version
    assert changed[0].obstacles_etag == r.etag_after
    assert rest == []


def test_missing_or_wrong_token_refused(token_daemon):
    async def go(c):
        assert (await c.get_status()).serving  # reads are open
        with pytest.raises(tasguard.Unauthenticated) as e:
            await c.update_obstacles(add=[DEWAR], validate_only=True)
        return e.value
    err = run(go, token_daemon.target)
    assert err.code == grpc.StatusCode.UNAUTHENTICATED

    async def wrong(c):
        with pytest.raises(tasguard.PermissionDenied):
            await c.update_obstacles(add=[DEWAR], validate_only=True)
    run(wrong, token_daemon.target, token="wrong")


def test_daemon_down_is_unreachable_quickly():
    async def go(c):
        for call in (c.get_status, c.health, lambda: c.validate_move(START, {"a4": -60}),
                     lambda: c.update_obstacles(remove=["x"])):
            with pytest.raises(tasguard.Unreachable) as e:
                await call()
            assert "unreachable" in str(e.value) and isinstance(e.value, tasguard.Unavailable)
    t0 = time.monotonic()
    run(go, f"127.0.0.1:{free_port()}", timeout_s=1, retries=2, backoff_s=0.05)
    assert time.monotonic() - t0 < 5


def arm_sweep(n, dt=0.05):
    """a4 (and a3 = a4/2) turning from -120 at -1 deg/s towards the shielding at -175."""
    for k in range(n):
        a4 = -120.0 - k * dt
        yield {"t_s": k * dt, "a1": 45.0, "a2": 90.0, "a3": a4 / 2, "a4": a4, "a5": 45.0, "a6": 90.0,
               "moving": ["a3", "a4"]}


def test_monitor_gives_the_sync_clients_answers(daemon):
    """The same samples through the async and the sync monitor: the same advice, sample by sample,
    and a STOP before the shielding."""
    samples = list(arm_sweep(1200))

    async def go(c):
        answers = []
        async with c.monitor(answer_timeout_s=5) as m:
            assert isinstance(m, tasguard.AsyncMonitor)
            for s in samples:
                a = await m.sample(s["t_s"], {k: s[k] for k in tasguard.AXES}, moving=s["moving"])
                answers.append(a)
                if a.stop:
                    break
        return answers

    answers = run(go, daemon.target)
    sync = daemon.client()
    with sync.monitor(samples=samples[:len(answers)], answer_timeout_s=5) as m:
        expected = list(m)
    sync.close()
    assert [a.t_s for a in answers] == [s["t_s"] for s in samples[:len(answers)]]
    assert [a.advice for a in answers] == [a.advice for a in expected]
    last = answers[-1]
    assert last.stop and last.cause == "contact_ahead" and last.stop_axes == ("a3", "a4"), last.reason
    assert last.stop_axes == expected[-1].stop_axes and last.cause == expected[-1].cause
    assert all(a.advice == "CONTINUE" and a.clearance_m > 0 for a in answers[:-1])
    assert -175.0 < samples[len(answers) - 1]["a4"]


def test_monitor_iterates_with_a_command_and_reports_the_deviation(daemon):
    command = {"start": {"a2": 90.0, "a4": -100.0}, "target": {"a4": -110.0}}
    samples = [{"t_s": 0.0, "a2": 90.0, "a4": -100.0}, {"t_s": 0.5, "a2": 90.0, "a4": -99.0}]

    async def go(c):
        return [a async for a in c.monitor(command=command, start_t_s=0.0, samples=samples)]
    answers = run(go, daemon.target)
    assert [a.t_s for a in answers] == [0.0, 0.5]
    assert answers[0].deviation_deg["a4"] == pytest.approx(0.0)
    assert answers[1].deviation_deg["a4"] > 0.9
    assert any("off the validated trajectory" in w for w in answers[1].warnings), answers[1].warnings


def test_monitor_bad_sample_and_dead_daemon_are_a_final_stop(daemon):
    async def bad(c):
        async with c.monitor() as m:
            first = await m.sample(0.0, {"a4": math.nan}, moving=["a4"])
            again = await m.sample(0.1, {"a4": -90.0}, moving=["a4"])
        return first, again
    first, again = run(bad, daemon.target)
    assert first.stop and first.cause == "stream_broken" and "sample.angles.a4_deg" in first.reason
    assert again is first  # final: nothing more is sent on a broken stream

    async def down(c):
        async with c.monitor(answer_timeout_s=2) as m:
            return await m.sample(0.0, {"a4": -90.0}, moving=["a4"])
    t0 = time.monotonic()
    a = run(down, f"127.0.0.1:{free_port()}")
    assert a.stop and a.cause in ("stream_broken", "no_answer") and a.stop_axes == ("a4",), a
    assert time.monotonic() - t0 < 5
