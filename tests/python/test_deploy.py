"""Deployment files (deploy/): systemd unit, container image, Kubernetes manifests, ops guide.

Parses every file and checks the properties the operations guide promises, and that the files
agree with each other and with the daemon: flags against `tasguard serve --help` (TASGUARD_BIN,
default target/debug/tasguard), environment variables against the ones src/ reads, config keys
against config/tasguard.toml, metric names against the ones src/ registers. The shipped daemon
configs are started for real on a loopback port.
"""
import json
import os
import queue
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

import grpc
import pytest
import yaml
from grpc_health.v1 import health_pb2, health_pb2_grpc

try:
    import tomllib  # Python >= 3.11
except ModuleNotFoundError:  # older Pythons: pip install tomli
    import tomli as tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("TASGUARD_BIN", os.path.join(ROOT, "target", "debug", "tasguard"))
DEPLOY = os.path.join(ROOT, "deploy")
K8S = os.path.join(DEPLOY, "kubernetes")
UNIT = os.path.join(DEPLOY, "systemd", "tasguard@.service")
ENV_EXAMPLE = os.path.join(DEPLOY, "systemd", "tasguard.env.example")
INSTANCE_CONFIG = os.path.join(DEPLOY, "systemd", "instrument-config.example.toml")
DOCKERFILE = os.path.join(DEPLOY, "Dockerfile")
DOCKERIGNORE = os.path.join(DEPLOY, "Dockerfile.dockerignore")
GUIDE = os.path.join(DEPLOY, "README.md")

RELEASE_BUILD = "cargo build --release --locked"

sys.path.insert(0, DEPLOY)
import oci_image  # noqa: E402  (deploy/oci_image.py: the Dockerfile parser and image builder)


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


# ---------------------------------------------------------------------------- helpers ----


def manifest_files():
    return sorted(f for f in os.listdir(K8S) if f.endswith((".yaml", ".yml")))


def load_docs(name):
    return [d for d in yaml.safe_load_all(read(os.path.join(K8S, name))) if d is not None]


def all_objects():
    """Every Kubernetes object in the manifests (the kustomization excluded)."""
    out = []
    for name in manifest_files():
        if name == "kustomization.yaml":
            continue
        out.extend(load_docs(name))
    return out


def one(kind):
    found = [o for o in all_objects() if o["kind"] == kind]
    assert len(found) == 1, f"expected one {kind}, found {len(found)}"
    return found[0]


def named(kind, name):
    return [o for o in all_objects() if o["kind"] == kind and o["metadata"]["name"] == name]


def statefulset():
    return one("StatefulSet")


def pod_spec():
    return statefulset()["spec"]["template"]["spec"]


def container():
    cs = pod_spec()["containers"]
    assert len(cs) == 1, "one container per pod"
    return cs[0]


def container_env():
    env = {}
    for e in container().get("env", []):
        assert "value" in e, f"env {e['name']} must be a literal value"
        assert e["name"] not in env, f"env {e['name']} set twice"
        env[e["name"]] = e["value"]
    return env


def port_of(addr):
    host, _, port = addr.rpartition(":")
    assert host and port.isdigit(), f"{addr!r} is not HOST:PORT"
    return int(port)


def mount_path(volume_name):
    mounts = [m for m in container()["volumeMounts"] if m["name"] == volume_name]
    assert len(mounts) == 1, f"volume {volume_name} must be mounted once"
    return mounts[0]["mountPath"]


def volume(name):
    vs = [v for v in pod_spec()["volumes"] if v["name"] == name]
    assert len(vs) == 1, f"no volume {name}"
    return vs[0]


def flags_of(argv):
    """`--flag` names in an argument vector (`--flag=value` counts as `--flag`)."""
    return [a.split("=", 1)[0] for a in argv if a.startswith("--")]


def flag_value(argv, flag):
    for i, a in enumerate(argv):
        if a == flag:
            return argv[i + 1]
        if a.startswith(flag + "="):
            return a.split("=", 1)[1]
    raise AssertionError(f"{flag} not in {argv}")


_HELP = {}


def serve_help():
    if "text" not in _HELP:
        assert os.access(BIN, os.X_OK), f"tasguard binary not found at {BIN} (set TASGUARD_BIN)"
        r = subprocess.run([BIN, "serve", "--help"], capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        _HELP["text"] = r.stdout
    return _HELP["text"]


def help_flags():
    return set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", serve_help()))


def quantity(q):
    """A Kubernetes quantity (250m, 64Mi, 1Gi, 2) as a float in base units."""
    m = re.fullmatch(r"([0-9.]+)(m|Ki|Mi|Gi|Ti|k|M|G|T)?", str(q))
    assert m, f"bad quantity {q!r}"
    scale = {None: 1, "m": 1e-3, "k": 1e3, "M": 1e6, "G": 1e9, "T": 1e12,
             "Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40}[m.group(2)]
    return float(m.group(1)) * scale


def timespan_s(v):
    """A systemd time span (10s, 2min, 500ms, 10) in seconds."""
    total = 0.0
    units = {"ms": 1e-3, "s": 1, "sec": 1, "m": 60, "min": 60, "h": 3600, "": 1}
    parts = re.findall(r"([0-9.]+)\s*([a-z]*)", v)
    assert parts and "".join(n + u for n, u in parts) == v.replace(" ", ""), f"bad span {v!r}"
    for n, u in parts:
        total += float(n) * units[u]
    return total


def parse_unit(path):
    """A systemd unit as {section: {key: [values...]}}.

    Not configparser: systemd keys repeat (SystemCallFilter=, Environment=), a repeated key
    appends, an empty assignment resets the list, and `\\` continues a line.
    """
    sections, cur, pending = {}, None, ""
    for raw in read(path).splitlines():
        line = pending + raw.strip()
        pending = ""
        if line.endswith("\\"):
            pending = line[:-1] + " "
            continue
        if not line or line[0] in "#;":
            continue
        if line.startswith("[") and line.endswith("]"):
            cur = sections.setdefault(line[1:-1], {})
            continue
        assert cur is not None, f"{path}: assignment before any section: {line}"
        assert "=" in line, f"{path}: not KEY=VALUE: {line}"
        key, value = (s.strip() for s in line.split("=", 1))
        if value == "":
            cur[key] = []
        else:
            cur.setdefault(key, []).append(value)
    return sections


def unit_value(sections, section, key):
    values = sections.get(section, {}).get(key)
    assert values, f"[{section}] {key}= missing"
    return values[-1]


def parse_env_file(path):
    env = {}
    for n, raw in enumerate(read(path).splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = re.fullmatch(r"([A-Z_][A-Z0-9_]*)=(.*)", line)
        assert m, f"{path}:{n}: not KEY=VALUE: {line}"
        env[m.group(1)] = m.group(2)
    return env


def dockerfile_instructions():
    """(INSTRUCTION, arguments) pairs, with `\\` continuations joined and comments dropped."""
    return oci_image.dockerfile_instructions(DOCKERFILE)


def dockerfile_stages():
    return oci_image.dockerfile_stages(DOCKERFILE)


def dockerfile_env(stage):
    env = {}
    for instr, args in stage["ins"]:
        if instr == "ENV":
            for tok in shlex.split(args):
                k, sep, v = tok.partition("=")
                assert sep, f"ENV {args!r}: use KEY=VALUE"
                env[k] = v
    return env


def env_vars_read_by_daemon():
    names = set()
    for dirpath, _, files in os.walk(os.path.join(ROOT, "src")):
        for f in files:
            if f.endswith(".rs"):
                names.update(re.findall(r'"(TASGUARD_[A-Z_]+)"', read(os.path.join(dirpath, f))))
    assert "TASGUARD_LISTEN" in names, "cannot find the environment variables in src/"
    return names


def known_config_keys():
    """Keys of config/tasguard.toml, which lists every key (some commented out)."""
    keys = set(re.findall(r"^#?\s*([a-z_]+)\s*=", read(os.path.join(ROOT, "config", "tasguard.toml")), re.M))
    assert {"listen", "instrument", "data_dir"} <= keys
    return keys


def start_daemon(config_text):
    """Runs `tasguard serve` with a config on a loopback port until its health says SERVING
    (the instrument loaded and its first road map built), then SIGTERM; returns the exit code.
    Fails with the daemon's stderr if it does not get there."""
    work = tempfile.mkdtemp(prefix="tasguard-deploy-")
    cfg = os.path.join(work, "tasguard.toml")
    with open(cfg, "w", encoding="utf-8") as f:
        f.write(config_text)
    env = {k: v for k, v in os.environ.items() if not k.startswith("TASGUARD_")}
    proc = subprocess.Popen(
        [BIN, "serve", "--config", cfg, "--listen", "127.0.0.1:0", "--data-dir", os.path.join(work, "data")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
    )
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stderr], daemon=True).start()
    seen = []

    def fail(why):
        time.sleep(0.2)
        while not lines.empty():
            seen.append(lines.get())
        raise AssertionError(f"{why}\n" + "".join(seen))

    deadline = time.time() + 60
    try:
        addr = None
        while addr is None and time.time() < deadline and proc.poll() is None:
            try:
                seen.append(lines.get(timeout=0.2))
            except queue.Empty:
                continue
            m = re.search(r"tasguard listening on (\S+)", seen[-1])
            addr = m and m.group(1)
        if addr is None:
            fail(f"tasguard serve did not listen (exit {proc.poll()})")
        with grpc.insecure_channel(addr) as channel:
            stub = health_pb2_grpc.HealthStub(channel)
            req = health_pb2.HealthCheckRequest(service="tasguard.v1.GuardService")
            status = None
            while time.time() < deadline and proc.poll() is None:
                status = stub.Check(req, timeout=5).status
                if status == health_pb2.HealthCheckResponse.SERVING:
                    break
                time.sleep(0.1)
            if status != health_pb2.HealthCheckResponse.SERVING:
                fail(f"health {status}, exit {proc.poll()}")
        proc.send_signal(signal.SIGTERM)
        return proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        shutil.rmtree(work, ignore_errors=True)


# ------------------------------------------------------------------------- Kubernetes ----


def test_every_manifest_parses_into_named_objects():
    files = manifest_files()
    assert "kustomization.yaml" in files and "statefulset.yaml" in files
    for name in files:
        docs = load_docs(name)
        assert docs, f"{name} is empty"
        for d in docs:
            assert isinstance(d, dict) and d.get("apiVersion") and d.get("kind"), f"{name}: {d!r:.80}"
            if d["kind"] != "Kustomization":
                assert d["metadata"]["name"], f"{name}: object without a name"
    kinds = sorted(o["kind"] for o in all_objects())
    assert kinds == ["ConfigMap", "Secret", "Service", "StatefulSet"], kinds


def test_kustomization_lists_exactly_the_manifest_files():
    (k,) = load_docs("kustomization.yaml")
    assert k["kind"] == "Kustomization"
    resources = k.get("resources", [])
    assert len(resources) == len(set(resources)), f"duplicates in {resources}"
    assert set(resources) == set(manifest_files()) - {"kustomization.yaml"}
    # the image the StatefulSet names is the one kustomize rewrites
    images = {i["name"] for i in k.get("images", [])}
    assert container()["image"].split(":")[0] in images


def test_one_replica_with_a_persistent_data_dir_where_the_env_points():
    sts = statefulset()
    assert sts["spec"]["replicas"] == 1, "one daemon per data dir: never more than one replica"
    data_dir = container_env()["TASGUARD_DATA_DIR"]
    claims = {c["metadata"]["name"]: c for c in sts["spec"]["volumeClaimTemplates"]}
    mounted = [m for m in container()["volumeMounts"] if m["mountPath"] == data_dir]
    assert len(mounted) == 1, f"nothing (or several) mounted at {data_dir}"
    assert mounted[0]["name"] in claims, "the data dir must be a volumeClaimTemplate, not a pod volume"
    assert not mounted[0].get("readOnly", False)
    assert mounted[0]["name"] not in {v["name"] for v in pod_spec().get("volumes", [])}
    claim = claims[mounted[0]["name"]]["spec"]
    assert claim["accessModes"] == ["ReadWriteOnce"] or claim["accessModes"] == ["ReadWriteOncePod"]
    assert quantity(claim["resources"]["requests"]["storage"]) >= 2**20
    retention = sts["spec"].get("persistentVolumeClaimRetentionPolicy", {})
    assert retention.get("whenDeleted", "Retain") == "Retain"
    assert retention.get("whenScaled", "Retain") == "Retain"


def test_probes_are_native_grpc_on_the_container_port():
    c = container()
    listen_port = port_of(container_env()["TASGUARD_LISTEN"])
    ports = {p["name"]: p["containerPort"] for p in c["ports"]}
    assert ports["grpc"] == listen_port
    expected = {
        "startupProbe": "tasguard.v1.GuardService",
        "readinessProbe": "tasguard.v1.GuardService",
        "livenessProbe": "",
    }
    for probe, service in expected.items():
        p = c[probe]
        assert set(p) & {"httpGet", "tcpSocket", "exec"} == set(), f"{probe} must be grpc only"
        assert p["grpc"]["port"] == listen_port, probe
        assert p["grpc"].get("service", "") == service, probe
    # the startup probe must allow more than the first map takes (< 1 s at 0.5 deg)
    s = c["startupProbe"]
    assert s.get("periodSeconds", 10) * s.get("failureThreshold", 3) >= 30


def test_runs_as_non_root_read_only_without_privileges():
    pod = pod_spec()
    psc = pod["securityContext"]
    assert psc["runAsNonRoot"] is True
    assert psc.get("runAsUser", 1) != 0 and psc.get("runAsGroup", 1) != 0
    assert isinstance(psc.get("fsGroup"), int) and psc["fsGroup"] != 0
    csc = container()["securityContext"]
    assert csc["readOnlyRootFilesystem"] is True
    assert csc["allowPrivilegeEscalation"] is False
    assert csc["capabilities"]["drop"] == ["ALL"]
    assert pod["automountServiceAccountToken"] is False
    # A Service named tasguard would otherwise inject TASGUARD_PORT=tcp://... and friends.
    assert pod["enableServiceLinks"] is False


def test_resources_are_sized():
    r = container()["resources"]
    assert quantity(r["requests"]["cpu"]) > 0
    req, lim = quantity(r["requests"]["memory"]), quantity(r["limits"]["memory"])
    # measured RSS < 30 MB with a 0.1 deg map: request above it, limit with headroom
    assert 32 * 2**20 <= req <= lim
    assert lim >= 4 * 30 * 2**20


def test_referenced_configmaps_secrets_and_service_exist():
    pod, c = pod_spec(), container()
    refs = []
    for v in pod.get("volumes", []):
        if "configMap" in v:
            refs.append(("ConfigMap", v["configMap"]["name"], v["configMap"].get("optional", False)))
        if "secret" in v:
            refs.append(("Secret", v["secret"]["secretName"], v["secret"].get("optional", False)))
    for e in c.get("envFrom", []):
        for kind, key in (("ConfigMap", "configMapRef"), ("Secret", "secretRef")):
            if key in e:
                refs.append((kind, e[key]["name"], e[key].get("optional", False)))
    assert {k for k, _, _ in refs} == {"ConfigMap", "Secret"}
    for kind, name, optional in refs:
        assert not optional, f"{kind} {name} must not be optional"
        assert named(kind, name), f"{kind} {name} is referenced but not in the manifests"
    volumes = {v["name"] for v in pod["volumes"]}
    claims = {t["metadata"]["name"] for t in statefulset()["spec"]["volumeClaimTemplates"]}
    for m in c["volumeMounts"]:
        assert m["name"] in volumes | claims, f"mount of unknown volume {m['name']}"
    (svc,) = named("Service", statefulset()["spec"]["serviceName"])
    labels = statefulset()["spec"]["template"]["metadata"]["labels"]
    assert svc["spec"]["selector"].items() <= labels.items()
    assert statefulset()["spec"]["selector"]["matchLabels"].items() <= labels.items()


def test_service_exposes_grpc_and_scrapable_metrics():
    svc = one("Service")
    assert svc["spec"].get("type", "ClusterIP") == "ClusterIP"
    cports = {p["name"]: p["containerPort"] for p in container()["ports"]}
    sports = {p["name"]: p for p in svc["spec"]["ports"]}
    assert sports["grpc"]["port"] == 50051 and sports["grpc"]["targetPort"] in ("grpc", cports["grpc"])
    metrics_port = port_of(container_env()["TASGUARD_METRICS_LISTEN"])
    assert cports["metrics"] == metrics_port
    assert sports["metrics"]["targetPort"] in ("metrics", metrics_port)
    ann = svc["metadata"]["annotations"]
    assert ann["prometheus.io/scrape"] == "true"
    assert int(ann["prometheus.io/port"]) == sports["metrics"]["port"]
    assert ann.get("prometheus.io/path", "/metrics") == "/metrics"


def test_token_and_config_files_are_where_the_daemon_looks():
    env = container_env()
    # token: a key of the Secret, in the secret volume's mount
    token_vol = next(v for v in pod_spec()["volumes"] if "secret" in v)
    (secret,) = named("Secret", token_vol["secret"]["secretName"])
    token_file = env["TASGUARD_TOKEN_FILE"]
    assert os.path.dirname(token_file) == mount_path(token_vol["name"])
    keys = set(secret.get("stringData", {})) | set(secret.get("data", {}))
    assert os.path.basename(token_file) in keys
    assert "TASGUARD_TOKEN" not in env, "the token comes from the Secret file, not a literal"
    # daemon config and instrument: keys of the ConfigMap, in its mount
    cfg_vol = next(v for v in pod_spec()["volumes"] if "configMap" in v)
    (cm,) = named("ConfigMap", cfg_vol["configMap"]["name"])
    mount = mount_path(cfg_vol["name"])
    args = container().get("args", [])
    config_path = flag_value(args, "--config")
    assert os.path.dirname(config_path) == mount and os.path.basename(config_path) in cm["data"]
    config = tomllib.loads(cm["data"][os.path.basename(config_path)])
    assert os.path.dirname(config["instrument"]) == mount
    assert os.path.basename(config["instrument"]) in cm["data"]


def test_container_flags_and_env_are_the_daemons():
    assert set(flags_of(container().get("args", []))) <= help_flags()
    assert "command" not in container(), "keep the image's ENTRYPOINT (tasguard serve)"
    assert set(container_env()) <= env_vars_read_by_daemon()
    env = container_env()
    assert not env["TASGUARD_LISTEN"].startswith("127."), "a pod must listen beyond loopback"
    assert env["TASGUARD_LOG_FORMAT"] in ("json", "text")


def test_configmap_config_and_instrument_start_the_daemon():
    (cm,) = named("ConfigMap", next(v for v in pod_spec()["volumes"] if "configMap" in v)["configMap"]["name"])
    config = tomllib.loads(cm["data"]["tasguard.toml"])
    assert set(config) <= known_config_keys(), set(config) - known_config_keys()
    instrument = tomllib.loads(cm["data"]["instrument.toml"])
    assert instrument["instrument"]["name"]
    with tempfile.TemporaryDirectory() as d:
        inst = os.path.join(d, "instrument.toml")
        with open(inst, "w", encoding="utf-8") as f:
            f.write(cm["data"]["instrument.toml"])
        text = cm["data"]["tasguard.toml"].replace(config["instrument"], inst)
        assert start_daemon(text) == 0


def test_kustomize_builds_the_manifests():
    kubectl = shutil.which("kubectl")
    if kubectl is None:
        pytest.skip("kubectl not installed")
    r = subprocess.run([kubectl, "kustomize", K8S], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    (k,) = load_docs("kustomization.yaml")
    built = [d for d in yaml.safe_load_all(r.stdout) if d]
    assert sorted(d["kind"] for d in built) == sorted(o["kind"] for o in all_objects())
    assert all(d["metadata"].get("namespace") == k["namespace"] for d in built)


# ---------------------------------------------------------------------------- systemd ----


def test_unit_is_a_hardened_notify_service():
    u = parse_unit(UNIT)
    assert set(u) == {"Unit", "Service", "Install"}
    s = "Service"
    assert unit_value(u, s, "Type") == "notify"
    assert unit_value(u, s, "NotifyAccess") == "main"
    assert timespan_s(unit_value(u, s, "WatchdogSec")) > 0
    assert unit_value(u, s, "Restart") == "on-failure"
    assert unit_value(u, s, "ProtectSystem") == "strict"
    assert unit_value(u, s, "NoNewPrivileges") == "yes"
    assert unit_value(u, s, "PrivateTmp") == "yes"
    assert unit_value(u, s, "ProtectHome") in ("yes", "read-only", "tmpfs")
    assert quantity(unit_value(u, s, "MemoryMax").replace("M", "Mi").replace("G", "Gi")) >= 64 * 2**20
    families = set(" ".join(u[s]["RestrictAddressFamilies"]).split())
    # AF_UNIX: the daemon talks to NOTIFY_SOCKET; AF_INET/6: gRPC and metrics
    assert families == {"AF_INET", "AF_INET6", "AF_UNIX"}
    assert unit_value(u, s, "StateDirectory") == "tasguard/%i"
    assert unit_value(u, "Install", "WantedBy") == "multi-user.target"
    # after a SIGTERM the daemon finishes in-flight calls: give it time
    assert timespan_s(unit_value(u, s, "TimeoutStopSec")) >= 10


def test_unit_runs_serve_with_the_instance_files_and_state_dir():
    u = parse_unit(UNIT)
    (exec_start,) = u["Service"]["ExecStart"]
    argv = shlex.split(exec_start)
    assert os.path.isabs(argv[0]) and os.path.basename(argv[0]) == "tasguard"
    assert argv[1] == "serve"
    flags = flags_of(argv[2:])
    assert set(flags) <= help_flags(), f"not in `tasguard serve --help`: {set(flags) - help_flags()}"
    assert len(flags) == len(set(flags))
    # the data dir is the StateDirectory (%S = /var/lib), the config is the instance's file
    assert flag_value(argv, "--data-dir") == "%S/" + unit_value(u, "Service", "StateDirectory")
    assert flag_value(argv, "--config") == "/etc/tasguard/%i.toml"
    assert "-/etc/tasguard/%i.env" in u["Service"]["EnvironmentFile"]
    # the token file is a credential the unit loads (%d = its credentials directory)
    token = flag_value(argv, "--token-file")
    assert token.startswith("%d/")
    creds = dict(c.split(":", 1) for c in u["Service"]["LoadCredential"])
    assert creds[token[len("%d/"):]] == "/etc/tasguard/%i.token"
    for e in u["Service"].get("Environment", []):
        for name in re.findall(r"(TASGUARD_[A-Z_]+)=", e):
            assert name in env_vars_read_by_daemon()


def test_env_example_sets_only_variables_the_daemon_reads():
    env = parse_env_file(ENV_EXAMPLE)
    assert env, "the example sets nothing"
    assert set(env) <= env_vars_read_by_daemon(), set(env) - env_vars_read_by_daemon()
    assert "TASGUARD_TOKEN" not in env, "the token belongs in the credential file"
    port_of(env["TASGUARD_LISTEN"])
    if "TASGUARD_METRICS_LISTEN" in env:
        assert port_of(env["TASGUARD_METRICS_LISTEN"]) != port_of(env["TASGUARD_LISTEN"])
    assert env.get("TASGUARD_LOG_FORMAT", "json") in ("json", "text")


def test_instance_config_example_starts_the_daemon():
    text = read(INSTANCE_CONFIG)
    config = tomllib.loads(text)
    assert set(config) <= known_config_keys(), set(config) - known_config_keys()
    assert "data_dir" not in config and "token_file" not in config, "the unit fixes these"
    inst = os.path.join(ROOT, "config", "default-instrument.toml")
    assert start_daemon(text.replace(config["instrument"], inst)) == 0


def test_unit_passes_systemd_analyze_verify():
    tool = shutil.which("systemd-analyze")
    if tool is None:
        pytest.skip("systemd-analyze not installed")
    with tempfile.TemporaryDirectory() as d:
        unit = os.path.join(d, "tasguard@thales.service")
        with open(unit, "w", encoding="utf-8") as f:
            f.write(read(UNIT).replace("/usr/local/bin/tasguard", os.path.abspath(BIN)))
        r = subprocess.run([tool, "verify", "--man=no", unit], capture_output=True, text=True, timeout=60)
        problems = [l for l in (r.stdout + r.stderr).splitlines() if "tasguard@" in l]
        assert r.returncode == 0 and not problems, r.stdout + r.stderr


# ----------------------------------------------------------------------------- Docker ----


def test_dockerfile_is_multi_stage_and_runs_as_non_root():
    stages = dockerfile_stages()
    assert len(stages) >= 2
    final = stages[-1]
    users = [a for i, a in final["ins"] if i == "USER"]
    assert users, "the last stage must set USER"
    uid = users[-1].split(":")[0]
    assert uid not in ("root", "0"), users[-1]
    # the uid the pod runs as is the image's
    assert uid.isdigit() and int(uid) == pod_spec()["securityContext"]["runAsUser"]
    # only the binary and an empty data dir come from the builder
    builder = stages[0]["from"].split()
    assert len(builder) == 3 and builder[1].upper() == "AS"
    for instr, args in final["ins"]:
        if instr == "COPY":
            assert f"--from={builder[2]}" in args.split(), args


def test_dockerfile_builds_with_the_ci_release_command():
    commands = []
    for instr, args in dockerfile_instructions():
        if instr == "RUN":
            commands += [c.strip() for c in re.split(r"&&|;", args) if "cargo build" in c]
    assert len(commands) == 1, commands
    (cmd,) = commands
    cmd = cmd[cmd.index("cargo build"):]
    ci = []
    for name in sorted(os.listdir(os.path.join(ROOT, ".ci"))):
        for line in read(os.path.join(ROOT, ".ci", name)).splitlines():
            line = line.strip()
            if line.startswith("cargo build") and "--release" in line.split():
                ci.append(line)
    # .ci/ has no release build yet: the documented one is `cargo build --release --locked`
    assert cmd in (ci or [RELEASE_BUILD]), (cmd, ci)


def test_dockerfile_runtime_matches_the_deployment():
    stages = dockerfile_stages()
    final = stages[-1]
    env = dockerfile_env(final)
    assert set(env) <= env_vars_read_by_daemon()
    assert env["TASGUARD_DATA_DIR"] == container_env()["TASGUARD_DATA_DIR"]
    assert env["TASGUARD_LOG_FORMAT"] == "json"
    assert port_of(env["TASGUARD_LISTEN"]) == 50051 and not env["TASGUARD_LISTEN"].startswith("127.")
    volumes = [a for i, a in final["ins"] if i == "VOLUME"]
    assert volumes and volumes[-1].strip('[]" ') == env["TASGUARD_DATA_DIR"]
    exposed = {int(p.split("/")[0]) for i, a in final["ins"] if i == "EXPOSE" for p in a.split()}
    assert {50051, port_of(env["TASGUARD_METRICS_LISTEN"])} <= exposed
    (entry,) = [a for i, a in final["ins"] if i == "ENTRYPOINT"]
    entry = yaml.safe_load(entry)  # exec form is a JSON array
    assert isinstance(entry, list) and os.path.basename(entry[0]) == "tasguard" and entry[1:] == ["serve"]


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("apt-get"),
                    reason="needs root (chroot) and apt-get (Debian); CI has both")
def test_the_image_the_dockerfile_describes_runs_its_entrypoint():
    # No container engine runs here, so the image is assembled as an OCI layout from the same
    # Debian 12 packages as its distroless base, the stripped binary and the data dir
    # (deploy/oci_image.py), and its entrypoint is run in it under chroot as its user.
    with tempfile.TemporaryDirectory() as out:
        p = subprocess.run([sys.executable, os.path.join(DEPLOY, "oci_image.py"), "--binary", BIN,
                            "--out", os.path.join(out, "image"), "--smoke"],
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]
        report = json.loads(p.stdout)
        with open(os.path.join(out, "image", "index.json")) as f:
            assert json.load(f)["manifests"][0]["annotations"]
    said = report["smoke"]
    assert said[0].startswith("tasguard "), said
    assert said[1].startswith("safe: "), said
    assert said[2].startswith("tasguard listening on 127.0.0.1:"), said
    assert said[3] == "serve exited 0 on SIGTERM", said
    layers = {l["layer"]: l for l in report["layers"]}
    # The release binary carries no DWARF (Cargo.toml's release profile), and the image's
    # layer holds it as it is (objcopy --strip-debug has nothing left to take): both lean.
    assert report["binary_bytes"] < 40e6, report
    assert layers["bin"]["tar_bytes"] < 40e6, report
    assert report["image_gzip_bytes"] < 40e6, report


def test_dockerfile_copies_everything_the_build_reads():
    builder = dockerfile_stages()[0]
    copied = set()
    for instr, args in builder["ins"]:
        if instr == "COPY" and "--from" not in args:
            copied.update(os.path.normpath(s) for s in shlex.split(args)[:-1] if not s.startswith("--"))
    needed = {"Cargo.toml", "Cargo.lock", "build.rs", "src", "proto"}
    # [[bench]] / [[bin]] targets must exist for cargo to load the manifest
    cargo = tomllib.loads(read(os.path.join(ROOT, "Cargo.toml")))
    for kind, default_dir in (("bench", "benches"), ("bin", "src/bin"), ("test", "tests"), ("example", "examples")):
        for t in cargo.get(kind, []):
            needed.add(t.get("path", f"{default_dir}/{t['name']}.rs").split("/")[0])
    # files embedded with include_str!/include_bytes!
    for dirpath, _, files in os.walk(os.path.join(ROOT, "src")):
        for f in files:
            if f.endswith(".rs"):
                for rel in re.findall(r'include_(?:str|bytes)!\(\s*"([^"]+)"', read(os.path.join(dirpath, f))):
                    target = os.path.relpath(os.path.normpath(os.path.join(dirpath, rel)), ROOT)
                    needed.add(target.split(os.sep)[0])
    missing = {n for n in needed if n not in copied}
    assert not missing, f"the builder does not COPY {missing}"
    ignore = [l.strip() for l in read(DOCKERIGNORE).splitlines() if l.strip() and not l.startswith("#")]
    if ignore and ignore[0] in ("*", "**"):
        for n in copied:
            assert "!" + n in ignore, f"{DOCKERIGNORE} leaves {n} out of the context"


# ---------------------------------------------------------------------- the guide ----


def test_guide_documents_every_exported_metric():
    registered = set()
    for dirpath, _, files in os.walk(os.path.join(ROOT, "src")):
        for f in files:
            if f.endswith(".rs"):
                registered.update(re.findall(r'register\(\s*"(tasguard_[a-z0-9_]+)"', read(os.path.join(dirpath, f))))
    assert registered, "no metrics registered in src/"
    guide = read(GUIDE)
    section = guide.split("## Metrics", 1)[1].split("\n## ", 1)[0]
    documented = set(re.findall(r"\btasguard_[a-z0-9_]+", section))
    # OpenMetrics names: counters end in _total, info metrics in _info, histograms have
    # _bucket/_sum/_count series
    suffixes = ("_total", "_info", "_bucket", "_sum", "_count")
    for name in registered:
        assert any(d == name or d[len(name):] in suffixes for d in documented if d.startswith(name)), \
            f"{name} is exported but not in the guide's metrics section"
    for d in documented:
        base = next((d[: -len(s)] for s in suffixes if d.endswith(s) and d[: -len(s)] in registered), d)
        assert base in registered, f"the guide names {d}, which the daemon does not export"


def guide_code():
    """Code in the guide: fenced blocks (continuation lines joined) and inline spans."""
    guide = read(GUIDE)
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", guide, re.M | re.S)
    code = [l for b in blocks for l in b.replace("\\\n", " ").splitlines()]
    prose = re.sub(r"^```.*?^```", "", guide, flags=re.M | re.S)
    return code + re.findall(r"`([^`\n]+)`", prose)


def test_guide_names_the_flags_and_variables_it_uses():
    guide = read(GUIDE)
    commands = [c.split("tasguard serve", 1)[1] for c in guide_code() if "tasguard serve" in c]
    assert commands, "the guide shows no `tasguard serve` command"
    for c in commands:
        flags = set(flags_of(c.replace("[", " ").replace("]", " ").split()))
        assert flags <= help_flags(), f"not in `tasguard serve --help`: {flags - help_flags()} ({c})"
    # TASGUARD_TARGET is tasguard-ctl's; TASGUARD_PORT is the service link Kubernetes would inject
    not_daemon = {"TASGUARD_TARGET", "TASGUARD_BIN", "TASGUARD_PORT"}
    for name in set(re.findall(r"\bTASGUARD_[A-Z_]+\b", guide)) - not_daemon:
        assert name in env_vars_read_by_daemon(), name
