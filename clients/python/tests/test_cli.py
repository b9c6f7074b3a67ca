"""tasguard-ctl against the real daemon: every subcommand, exit codes, errors without tracebacks."""
import json
import os
import shutil
import sys

import pytest

from conftest import TOKEN, free_port, run_ctl

TOML = """
[[obstacles]]
name = "cli dewar"
cylinder = { base_m = [-1.0, -4.0, 0.0], radius_m = 0.3, height_m = 1.5 }
"""


def ctl(daemon, *args, **kw):
    return run_ctl("--target", daemon.target, *args, **kw)


def test_console_script_installed():
    exe = shutil.which("tasguard-ctl", path=os.path.dirname(sys.executable))
    assert exe, "pip install -e clients/python installs the tasguard-ctl console script"


def test_status_and_json(daemon):
    r = ctl(daemon, "status")
    assert r.returncode == 0, r.stderr
    assert "serving         yes" in r.stdout
    j = json.loads(ctl(daemon, "--json", "status").stdout)
    assert j["serving"] is True and j["versions"]["obstacles_etag"]


def test_global_flags_after_the_subcommand(daemon, tmp_path):
    """`tasguard-ctl status --json` reads as `tasguard check ... --json` does in the Rust CLI."""
    r = run_ctl("status", "--json", "--target", daemon.target, "--timeout", "3")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["serving"] is True
    # After the name overrides before it; unset after the name keeps what came before.
    r = run_ctl("--target", "127.0.0.1:1", "health", "--target", daemon.target)
    assert r.returncode == 0 and r.stdout.strip() == "SERVING", r.stderr
    r = run_ctl("--json", "--target", daemon.target, "health")
    assert json.loads(r.stdout)["status"] == "SERVING"
    missing = tmp_path / "no-such-token"
    r = run_ctl("obstacles", "list", "--target", daemon.target, "--token-file", str(missing))
    assert r.returncode == 3 and "cannot read token file" in r.stderr


def test_target_from_env(daemon):
    r = run_ctl("health", env_extra={"TASGUARD_TARGET": daemon.target})
    assert r.returncode == 0 and r.stdout.strip() == "SERVING"


def test_health_exit_codes(daemon):
    assert ctl(daemon, "health").returncode == 0
    down = run_ctl("--target", f"127.0.0.1:{free_port()}", "--timeout", "1", "health")
    assert down.returncode == 2
    assert down.stderr.count("\n") == 1 and "unreachable" in down.stderr and "Traceback" not in down.stderr


@pytest.mark.parametrize("args", [["status"], ["obstacles", "list"], ["check", "--from", "a2=90,a4=-90", "--to", "a4=-60"],
                                  ["watch", "--count", "1"], ["obstacles", "remove", "x"]])
def test_unreachable_everywhere_one_line_exit_2(args):
    r = run_ctl("--target", f"127.0.0.1:{free_port()}", "--timeout", "1", *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr


def test_check_safe_refused_and_bad_input(daemon):
    ok = ctl(daemon, "check", "--from", "a2=90,a4=-90", "--to", "a4=-60")
    assert ok.returncode == 0 and ok.stdout.startswith("SAFE")
    no = ctl(daemon, "check", "--from", "a2=90,a4=-90", "--to", "a4=-175")
    assert no.returncode == 1 and no.stdout.startswith("REFUSED")
    j = json.loads(ctl(daemon, "--json", "check", "--from", "a2=90,a4=-90", "--to", "a4=-175").stdout)
    assert j["safe"] is False and j["contact"]["bodies"]
    seq = ctl(daemon, "check", "--from", "a2=90,a4=-90", "--to", "a2=95,a4=-60", "--mode", "sequential",
              "--order", "a4,a2")
    assert seq.returncode == 0
    bad = ctl(daemon, "check", "--from", "a2=90,a4=-90", "--to", "a4=nan")
    assert bad.returncode == 3 and "command.target.a4_deg" in bad.stderr and "Traceback" not in bad.stderr
    typo = ctl(daemon, "check", "--from", "a2=90,a4=-90", "--to", "a4")
    assert typo.returncode == 3 and "Traceback" not in typo.stderr


def test_plan_export_and_text(daemon):
    r = ctl(daemon, "plan", "--from", "a2=90,a4=90", "--to", "a2=90,a4=-90", "--export", "nicos")
    assert r.returncode == 0 and r.stdout.startswith("maw(")
    t = ctl(daemon, "plan", "--from", "a2=90,a4=90", "--to", "a2=90,a4=-90", "--strategy", "clearance")
    assert t.returncode == 0 and t.stdout.startswith("found") and "length" in t.stdout
    blocked = ctl(daemon, "plan", "--from", "a2=90,a4=-90", "--to", "h=1,k=0,l=0,e=0")
    assert blocked.returncode == 1
    j = json.loads(ctl(daemon, "--json", "plan", "--from", "a2=90,a4=90", "--to", "a2=90,a4=-90").stdout)
    assert j["outcome"] == "found" and len(j["waypoints"]) >= 2


def test_render(daemon, tmp_path):
    out = tmp_path / "map.png"
    r = ctl(daemon, "render", "-o", str(out), "--from", "a2=90,a4=90", "--to", "a2=90,a4=-90")
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_obstacles_cli_with_token(token_daemon, tmp_path):
    d = token_daemon
    f = tmp_path / "obstacles.toml"
    f.write_text(TOML)
    tok = tmp_path / "token"
    tok.write_text(TOKEN + "\n")
    # no token → refused, one line, exit 3
    r = ctl(d, "obstacles", "add", "--file", str(f))
    assert r.returncode == 3 and "UNAUTHENTICATED" in r.stderr and "Traceback" not in r.stderr
    listing = json.loads(ctl(d, "--json", "obstacles", "list").stdout)
    etag = listing["etag"]
    dry = ctl(d, "--token-file", str(tok), "obstacles", "add", "--file", str(f), "--dry-run",
              "--probe", "a2=90,a4=-90")
    assert dry.returncode == 0 and dry.stdout.startswith("would change") and "newly blocked" in dry.stdout
    stale = ctl(d, "--token-file", str(tok), "obstacles", "add", "--file", str(f), "--expect-etag", "0000")
    assert stale.returncode == 3 and "FAILED_PRECONDITION" in stale.stderr
    add = ctl(d, "--token-file", str(tok), "obstacles", "add", "--file", str(f), "--expect-etag", etag)
    assert add.returncode == 0 and add.stdout.startswith("applied"), add.stderr
    assert "cli dewar" in ctl(d, "obstacles", "list").stdout
    mv = run_ctl("--target", d.target, "obstacles", "move", "cli dewar", "--by", "0.5,0",
                 env_extra={"TASGUARD_TOKEN": TOKEN})
    assert mv.returncode == 0, mv.stderr
    moved = [o for o in json.loads(ctl(d, "--json", "obstacles", "list").stdout)["obstacles"] if o["name"] == "cli dewar"]
    assert moved[0]["cylinder"]["base_m"][0] == pytest.approx(-0.5)
    js = ctl(d, "--token-file", str(tok), "obstacles", "add", "--obstacle",
             '{"name": "cli ball", "sphere": {"center_m": [4, 4, 0.5], "radius_m": 0.2}}')
    assert js.returncode == 0, js.stderr
    rm = ctl(d, "--token-file", str(tok), "obstacles", "remove", "cli dewar", "cli ball")
    assert rm.returncode == 0
    assert "cli dewar" not in ctl(d, "obstacles", "list").stdout
    missing = ctl(d, "--token-file", str(tmp_path / "nope"), "obstacles", "remove", "x")
    assert missing.returncode == 3 and "Traceback" not in missing.stderr


def test_watch_prints_status_first(daemon):
    r = ctl(daemon, "watch", "--count", "1")
    assert r.returncode == 0 and r.stdout.startswith("status: ")
    j = ctl(daemon, "--json", "watch", "--count", "1")
    assert json.loads(j.stdout.splitlines()[0])["kind"] == "status"


def test_obstacles_replace_restores_a_backup(token_daemon, tmp_path):
    d = token_daemon
    tok = tmp_path / "token"
    tok.write_text(TOKEN + "\n")
    backup = tmp_path / "backup.json"
    before = ctl(d, "--json", "obstacles", "list")
    backup.write_text(before.stdout)
    names_before = sorted(o["name"] for o in json.loads(before.stdout)["obstacles"])
    assert names_before, "the default instrument has obstacles"
    # Change the list: remove one, move another, add a new one.
    assert ctl(d, "--token-file", str(tok), "obstacles", "remove", names_before[0]).returncode == 0
    assert ctl(d, "--token-file", str(tok), "obstacles", "move", names_before[-1], "--by", "0.25,0").returncode == 0
    assert ctl(d, "--token-file", str(tok), "obstacles", "add", "--obstacle",
               '{"name": "stray", "sphere": {"center_m": [6, 6, 0.5], "radius_m": 0.2}}').returncode == 0
    changed = json.loads(ctl(d, "--json", "obstacles", "list").stdout)
    assert changed["etag"] != json.loads(before.stdout)["etag"]
    # A stale --expect-etag refuses and changes nothing.
    stale = ctl(d, "--token-file", str(tok), "obstacles", "replace", "--file", str(backup), "--expect-etag", "0000")
    assert stale.returncode == 3 and "FAILED_PRECONDITION" in stale.stderr
    assert json.loads(ctl(d, "--json", "obstacles", "list").stdout)["etag"] == changed["etag"]
    # Dry run changes nothing either.
    dry = ctl(d, "--token-file", str(tok), "obstacles", "replace", "--file", str(backup), "--dry-run")
    assert dry.returncode == 0 and dry.stdout.startswith("would change"), dry.stderr
    assert json.loads(ctl(d, "--json", "obstacles", "list").stdout)["etag"] == changed["etag"]
    r = ctl(d, "--token-file", str(tok), "obstacles", "replace", "--file", str(backup))
    assert r.returncode == 0 and r.stdout.startswith("applied"), r.stderr
    after = json.loads(ctl(d, "--json", "obstacles", "list").stdout)
    assert sorted(o["name"] for o in after["obstacles"]) == names_before
    assert after["etag"] == json.loads(before.stdout)["etag"]  # same content, same etag
    # Duplicate names in the file are refused before anything is sent.
    dup = tmp_path / "dup.json"
    one = json.loads(before.stdout)["obstacles"][0]
    dup.write_text(json.dumps({"obstacles": [one, one]}))
    bad = ctl(d, "--token-file", str(tok), "obstacles", "replace", "--file", str(dup))
    assert bad.returncode == 3 and "duplicate" in bad.stderr


def test_ranges_text_json_and_exit_codes(daemon):
    r = ctl(daemon, "ranges")
    assert r.returncode == 0, r.stderr
    assert "a4 (stt) = -90.000: from " in r.stdout and "contact monochromator shielding" in r.stdout
    j = json.loads(ctl(daemon, "ranges", "--json").stdout)
    a4 = j["ranges"][3]
    assert a4["axis"] == "a4" and a4["upper"]["bound"] == "contact" and 112.65 < a4["upper"]["deg"] < 112.75
    assert j["versions"]["obstacles_etag"] and j["collides"] is False
    at = json.loads(ctl(daemon, "--json", "ranges", "--at", "a4=-60").stdout)
    assert at["pose"]["a4"] == -60
    stuck = ctl(daemon, "ranges", "--at", "a4=125")
    assert stuck.returncode == 1 and "collides" in stuck.stdout
    bad = ctl(daemon, "ranges", "--at", "a6=200")
    assert bad.returncode == 3 and "pose.a6_deg" in bad.stderr and "Traceback" not in bad.stderr
