"""The committed stubs equal what generate.sh produces from proto/ now."""
import filecmp
import os
import subprocess
import sys

import pytest

pytest.importorskip("grpc_tools", reason="grpcio-tools not installed (pip install -e 'clients/python[dev]')")

HERE = os.path.dirname(os.path.abspath(__file__))
PKG = os.path.dirname(HERE)
FILES = ["guard_pb2.py", "guard_pb2.pyi", "guard_pb2_grpc.py", "health_pb2.py", "health_pb2.pyi"]


def test_committed_stubs_are_fresh(tmp_path):
    env = dict(os.environ, PYTHON=sys.executable)
    subprocess.run(["bash", os.path.join(PKG, "generate.sh"), str(tmp_path)], check=True, env=env)
    for name in FILES:
        fresh = tmp_path / "tasguard" / "v1" / name
        committed = os.path.join(PKG, "src", "tasguard", "v1", name)
        assert fresh.exists(), name
        assert filecmp.cmp(str(fresh), committed, shallow=False), (
            f"{name} is stale: run clients/python/generate.sh")


def test_health_messages_coexist_with_grpcio_health_checking():
    """Our grpc.health.v1 messages are the standard ones, byte for byte: protobuf's one default pool
    per process takes a file twice only when name and content match, so a process may import both."""
    theirs = pytest.importorskip("grpc_health.v1.health_pb2", reason="grpcio-health-checking not installed")
    from tasguard.v1 import health_pb2 as ours

    assert ours.DESCRIPTOR.name == theirs.DESCRIPTOR.name == "grpc_health/v1/health.proto"
    assert ours.DESCRIPTOR.serialized_pb == theirs.DESCRIPTOR.serialized_pb
    req = ours.HealthCheckRequest(service="tasguard.v1.GuardService").SerializeToString()
    assert theirs.HealthCheckRequest.FromString(req).service == "tasguard.v1.GuardService"
