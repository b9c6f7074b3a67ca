"""Starts the real `tasguard serve` binary (TASGUARD_BIN, default <repo>/target/debug/tasguard)."""
import os
import socket
import subprocess
import sys
import tempfile
import time

import pytest

import tasguard

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
BIN = os.environ.get("TASGUARD_BIN", os.path.join(ROOT, "target", "debug", "tasguard"))
TOKEN = "s3cret-token"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    def __init__(self, token=None, args=()):
        if not os.path.exists(BIN):
            pytest.skip(f"daemon binary not built: {BIN} (cargo build --bin tasguard)")
        self.port = free_port()
        self.target = f"127.0.0.1:{self.port}"
        self.data_dir = tempfile.mkdtemp(prefix="tasguard-pyclient-")
        self.token = token
        env = dict(os.environ)
        env.pop("TASGUARD_TOKEN", None)
        if token:
            env["TASGUARD_TOKEN"] = token
        self.log = open(os.path.join(self.data_dir, "daemon.log"), "wb")
        self.proc = subprocess.Popen(
            [BIN, "serve", "--listen", self.target, "--data-dir", self.data_dir, *args],
            stdout=self.log, stderr=subprocess.STDOUT, env=env,
        )
        client = tasguard.GuardClient(self.target, timeout_s=2)
        try:
            client.wait_serving(timeout_s=60)
        finally:
            client.close()

    def client(self, **kw):
        kw.setdefault("token", self.token)
        return tasguard.GuardClient(self.target, **kw)

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


@pytest.fixture(scope="module")
def daemon():
    d = Daemon()
    yield d
    d.stop()


@pytest.fixture(scope="module")
def token_daemon():
    d = Daemon(token=TOKEN)
    yield d
    d.stop()


@pytest.fixture
def client(daemon):
    c = daemon.client()
    yield c
    c.close()


def run_ctl(*args, env_extra=None, timeout=60):
    """Runs `python -m tasguard.cli ...` (the code behind the tasguard-ctl console script)."""
    env = dict(os.environ)
    env.pop("TASGUARD_TOKEN", None)
    env.pop("TASGUARD_TARGET", None)
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "tasguard.cli", *args], capture_output=True, text=True,
                          env=env, timeout=timeout)


@pytest.fixture
def wait_for():
    def _wait(pred, timeout=30.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if pred():
                return True
            time.sleep(0.05)
        return False
    return _wait
