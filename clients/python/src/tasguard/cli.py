"""tasguard-ctl: operator CLI for the tasguard daemon.

Exit codes: 0 ok (safe / found / serving); 1 refused move, no path, not serving;
2 daemon unreachable; 3 any other error from the daemon or bad input.
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import time
from typing import Any, Dict, List, Optional

from . import vocab
from .client import AXES, GuardClient
from .errors import GuardError, InvalidArgument, Unreachable
from .types import to_jsonable

EXIT_OK, EXIT_NO, EXIT_UNREACHABLE, EXIT_ERROR = 0, 1, 2, 3


def parse_pose(text: str, what: str = "pose") -> Dict[str, float]:
    """"a2=90,a4=-60" or "h=1,k=0,l=0,e=2" → dict."""
    out: Dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = part.partition("=")
        if not sep:
            raise InvalidArgument(f"{what}: expected key=value, got {part!r}", field=what)
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise InvalidArgument(f"{what}.{key.strip()}: not a number: {value!r}", field=f"{what}.{key.strip()}") from None
    return out


def parse_vec(text: str, what: str) -> List[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InvalidArgument(f"{what}: expected dx,dy[,dz] in metres, got {text!r}", field=what) from None
    return vals


def load_obstacles(path: str) -> List[Dict[str, Any]]:
    """Obstacles from a TOML ([[obstacles]] as in the instrument file) or JSON file."""
    if path.endswith(".json"):
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    else:
        try:
            import tomllib  # Python >= 3.11
        except ImportError:  # pragma: no cover - depends on the interpreter
            raise InvalidArgument("--file: reading TOML needs Python >= 3.11 (use a .json file instead)",
                                  field="--file") from None
        with open(path, "rb") as f:
            data = tomllib.load(f)
    obstacles = data.get("obstacles") if isinstance(data, dict) else data
    if not isinstance(obstacles, list):
        raise InvalidArgument(f"--file: {path} has no [[obstacles]] list", field="--file")
    return obstacles


def read_token(args) -> Optional[str]:
    if args.token_file:
        with open(args.token_file, encoding="utf-8") as f:
            return f.read().strip()
    return os.environ.get("TASGUARD_TOKEN") or None


def _fmt_angles(d: Dict[str, float]) -> str:
    return " ".join(f"{k}={v:.3f}" for k, v in d.items())


def _emit(args, obj: Any, text: str) -> None:
    if args.json:
        print(json.dumps(to_jsonable(obj), indent=None, sort_keys=True))
    else:
        print(text)


def cmd_status(c: GuardClient, args) -> int:
    s = c.get_status()
    v = s.versions
    _emit(args, s, "\n".join([
        f"instrument      {s.instrument}",
        f"serving         {'yes' if s.serving else 'no'}",
        f"obstacles       {s.obstacle_count} (version {v.obstacles_version}, etag {v.obstacles_etag})",
        f"road map        version {v.roadmap_version} from obstacles version {v.roadmap_obstacles_version}, "
        f"age {s.roadmap_age_s:.1f} s, last build {s.last_build_time_s:.3f} s",
        f"rebuild         {s.rebuild_state}{(': ' + s.rebuild_error) if s.rebuild_error else ''}",
        f"build           tasguard {s.build_version}",
    ]))
    return EXIT_OK


def cmd_health(c: GuardClient, args) -> int:
    state = c.health()
    _emit(args, {"status": state}, state)
    return EXIT_OK if state == "SERVING" else EXIT_NO


def cmd_obstacles(c: GuardClient, args) -> int:
    if args.action == "list":
        obs = c.get_obstacles()
        lines = [f"etag {obs.etag} (version {obs.versions.obstacles_version}), {len(obs)} obstacles"]
        for o in obs:
            params = ", ".join(f"{k}={v}" for k, v in o.params.items())
            pad = f" padding {o.padding_m} m" if o.padding_m else ""
            lines.append(f"  {o.name}: {o.shape} {params}{pad}")
        _emit(args, {"etag": obs.etag, "versions": to_jsonable(obs.versions),
                     "obstacles": [o.to_dict() for o in obs]}, "\n".join(lines))
        return EXIT_OK
    kwargs: Dict[str, Any] = dict(expected_etag=args.expect_etag, validate_only=args.dry_run,
                                  request_id=args.request_id,
                                  probe_poses=[parse_pose(p, "--probe") for p in args.probe or ()])
    if args.action == "add":
        obstacles: List[Dict[str, Any]] = []
        if args.file:
            obstacles.extend(load_obstacles(args.file))
        for text in args.obstacle or ():
            try:
                obstacles.append(json.loads(text))
            except json.JSONDecodeError as e:
                raise InvalidArgument(f"--obstacle: not JSON: {e}", field="--obstacle") from None
        if not obstacles:
            raise InvalidArgument("add: give --file F or --obstacle JSON", field="--file")
        kwargs["add"] = obstacles
    elif args.action == "replace":
        if not args.file:
            raise InvalidArgument("replace: give --file F with the complete obstacle list", field="--file")
        wanted = load_obstacles(args.file)
        names = [str(o.get("name", "")) for o in wanted]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InvalidArgument(f"--file: duplicate obstacle names {dup}", field="--file")
        current = c.get_obstacles()
        # One all-or-nothing update: remove every obstacle, add the file's in its order (so the
        # etag of a restored backup equals the backup's). Guarded by the etag just read, so a
        # concurrent change fails instead of being lost.
        kwargs["expected_etag"] = args.expect_etag or current.etag
        kwargs["remove"] = [o.name for o in current]
        kwargs["add"] = wanted
    elif args.action == "remove":
        if not args.names:
            raise InvalidArgument("remove: name the obstacles to remove", field="names")
        kwargs["remove"] = args.names
    elif args.action == "move":
        if not args.names or not args.by:
            raise InvalidArgument("move: give NAME... and --by dx,dy[,dz]", field="--by")
        delta = parse_vec(args.by, "--by")
        kwargs["move"] = [(n, delta) for n in args.names]
    r = c.update_obstacles(**kwargs)
    verb = "would change" if args.dry_run else ("applied" if r.applied else "not applied")
    text = f"{verb}: etag {r.etag_before} -> {r.etag_after} (version {r.obstacles_version})"
    if r.replayed:
        text += " [replayed]"
    if kwargs["probe_poses"]:
        text += f"\nnewly blocked probe poses: {list(r.newly_blocked) or 'none'}"
    _emit(args, r, text)
    return EXIT_OK


def cmd_check(c: GuardClient, args) -> int:
    order = [a.strip() for a in args.order.split(",")] if args.order else None
    v = c.validate_move(parse_pose(args.from_, "--from"), parse_pose(args.to, "--to"), mode=args.mode, order=order)
    text = f"{'SAFE' if v.safe else 'REFUSED'} ({v.outcome}): {v.reason}"
    text += f"\nduration {v.duration_s:.2f} s, min clearance {v.min_clearance_m:.4f} m"
    _emit(args, v, text)
    return EXIT_OK if v.safe else EXIT_NO


def _end_text(e) -> str:
    why = e.bound + (" " + " – ".join(e.bodies) if e.bodies else "") + (f": {e.reason}" if e.reason else "")
    return f"{e.deg:.3f} ({why})"


def cmd_ranges(c: GuardClient, args) -> int:
    r = c.get_axis_ranges(parse_pose(args.at, "--at") if args.at else None)
    lines = [r.reason]
    lines += [f"{x.axis} ({x.motor}) = {x.value_deg:.3f}: from {_end_text(x.lower)} to {_end_text(x.upper)}"
              for x in r.ranges]
    lines.append(f"obstacles version {r.versions.obstacles_version} (etag {r.versions.obstacles_etag}); "
                 f"contact ends within {r.resolution_deg} deg")
    _emit(args, r, "\n".join(lines))
    undecided = any("undecided" in (x.lower.bound, x.upper.bound) for x in r.ranges)
    return EXIT_NO if r.collides or undecided else EXIT_OK


def cmd_plan(c: GuardClient, args) -> int:
    p = c.plan_path(parse_pose(args.from_, "--from"), parse_pose(args.to, "--to"), strategy=args.strategy,
                    export=args.export, mode=args.mode)
    if args.json:
        _emit(args, p, "")
    elif p.found and args.export:
        sys.stdout.write(p.export_text)
    else:
        lines = [f"{p.outcome}: {p.reason}"]
        if p.found:
            lines.append(f"length {p.length_deg:.2f} deg, travel {p.travel_time_s:.2f} s, "
                         f"min clearance {p.min_clearance_m:.3f} m / {p.min_clearance_deg:.2f} deg"
                         f"{' (direct)' if p.direct else ''}")
            lines += [f"  {i}: {_fmt_angles(w)}" for i, w in enumerate(p.waypoints)]
        print("\n".join(lines))
    return EXIT_OK if p.found else EXIT_NO


def cmd_watch(c: GuardClient, args) -> int:
    n = 0
    with c.watch_events() as stream:
        try:
            for ev in stream:
                if args.json:
                    print(json.dumps(to_jsonable(ev), sort_keys=True), flush=True)
                else:
                    fields = {k: v for k, v in to_jsonable(ev).items() if k != "kind"}
                    if ev.kind == "status":
                        s = ev.status
                        desc = (f"instrument={s.instrument} serving={s.serving} obstacles_version="
                                f"{s.versions.obstacles_version} roadmap_version={s.versions.roadmap_version} "
                                f"rebuild={s.rebuild_state}")
                    else:
                        desc = " ".join(f"{k}={v}" for k, v in fields.items())
                    print(f"{ev.kind}: {desc}", flush=True)
                n += 1
                if args.count and n >= args.count:
                    break
        except KeyboardInterrupt:
            pass
    return EXIT_OK


SAMPLE_KEYS = {"t_s", "a1", "a2", "a3", "a4", "a5", "a6", "v", "moving"}


def load_samples(path: str) -> List[Dict[str, Any]]:
    """samples.jsonl: one {"t_s": .., "a1": .., ..., "a6": .., "v": {"a4": ..}, "moving": [..]} a line."""
    out = []
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                s = json.loads(line)
            except json.JSONDecodeError as e:
                raise GuardError(f"{path}:{n}: not JSON: {e.msg}") from None
            if not isinstance(s, dict) or "t_s" not in s:
                raise GuardError(f"{path}:{n}: expected an object with t_s")
            unknown = sorted(set(s) - SAMPLE_KEYS)
            if unknown:
                raise GuardError(f"{path}:{n}: unknown key '{unknown[0]}' (use t_s, a1..a6, v, moving)")
            out.append(s)
    return out


def cmd_monitor(c: GuardClient, args) -> int:
    from google.protobuf import json_format

    from .v1 import guard_pb2 as pb
    samples = load_samples(args.from_file)
    command = None
    if args.command_file:
        with open(args.command_file, encoding="utf-8") as f:
            try:
                command = json_format.Parse(f.read(), pb.DriveCommand())
            except json_format.ParseError as e:
                raise GuardError(f"{args.command_file}: not a DriveCommand in proto JSON: {e}") from None
    stopped = False
    t_wall, t_first = time.monotonic(), samples[0]["t_s"] if samples else 0.0
    with c.monitor(command=command, answer_timeout_s=max(0.3, args.timeout)) as m:
        for s in samples:
            if not args.no_pace:
                wait = (s["t_s"] - t_first) - (time.monotonic() - t_wall)
                if wait > 0:
                    time.sleep(wait)
            angles = {a: s[a] for a in AXES if a in s}
            a = m.sample(s["t_s"], angles, s.get("v"), s.get("moving", ()))
            stopped = stopped or a.stop
            if args.json:
                print(json.dumps(to_jsonable(a), sort_keys=True), flush=True)
            else:
                ttc = "none" if a.time_to_contact_s is None else f"{a.time_to_contact_s:.2f} s"
                print(f"t={a.t_s:.3f} {a.advice} contact in {ttc}, margin {a.stopping_margin_s:.2f} s: "
                      f"{a.reason}", flush=True)
            if a.cause in ("stream_broken", "no_answer"):
                break
    return EXIT_NO if stopped else EXIT_OK


def cmd_render(c: GuardClient, args) -> int:
    png = c.render_config_space(parse_pose(args.from_, "--from") if args.from_ else None,
                                parse_pose(args.to, "--to") if args.to else None,
                                width_px=args.width, height_px=args.height)
    with open(args.output, "wb") as f:
        f.write(png)
    _emit(args, {"output": args.output, "bytes": len(png)}, f"wrote {args.output} ({len(png)} bytes)")
    return EXIT_OK


def _global_flags(p: argparse.ArgumentParser, defaults: bool) -> None:
    """The flags every subcommand takes, before or after its name (`tasguard-ctl status --json`
    as well as `tasguard-ctl --json status`). After the name they have no default, so they
    only override what was given before it."""
    def d(value: Any) -> Any:
        return value if defaults else argparse.SUPPRESS
    p.add_argument("--target", default=d(os.environ.get("TASGUARD_TARGET", "127.0.0.1:50051")),
                   help="daemon address (default: $TASGUARD_TARGET or 127.0.0.1:50051)")
    p.add_argument("--token-file", default=d(None), help="file holding the bearer token (default: $TASGUARD_TOKEN)")
    p.add_argument("--tls-ca", default=d(None), help="PEM root certificate: connect with TLS")
    p.add_argument("--timeout", type=float, default=d(5.0), help="deadline per call, seconds")
    p.add_argument("--json", action="store_true", default=d(False), help="machine-readable output")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tasguard-ctl", description="Operate a tasguard collision-guard daemon.")
    _global_flags(p, defaults=True)
    common = argparse.ArgumentParser(add_help=False)
    _global_flags(common, defaults=False)
    sub = p.add_subparsers(dest="command", required=True)
    add = functools.partial(sub.add_parser, parents=[common])

    add("status", help="instrument, versions, road map, rebuild state")
    add("health", help="grpc health: exit 0 serving, 1 not serving, 2 unreachable")

    ob = add("obstacles", help="list / add / remove / move / replace obstacles")
    ob.add_argument("action", choices=["list", "add", "remove", "move", "replace"],
                    help="replace --file F: make the list exactly the file's, in one atomic update")
    ob.add_argument("names", nargs="*", help="obstacle names (remove, move)")
    ob.add_argument("--file", help="add, replace: TOML ([[obstacles]], as in the instrument file) or JSON file "
                                   "(the output of `obstacles list --json` works)")
    ob.add_argument("--obstacle", action="append", help='add: one obstacle as JSON, e.g. '
                    '\'{"name": "dewar", "cylinder": {"base_m": [-1, -4, 0], "radius_m": 0.3, "height_m": 1.5}}\'')
    ob.add_argument("--by", help="move: translation dx,dy[,dz] in metres")
    ob.add_argument("--dry-run", action="store_true", help="validate only, change nothing")
    ob.add_argument("--expect-etag", help="refuse unless the current etag is this one")
    ob.add_argument("--request-id", help="idempotency key for retries")
    ob.add_argument("--probe", action="append", help="dry run: report whether this pose (a2=..,a4=..) becomes blocked")

    ck = add("check", help="validate one drive command (exit 1 if refused)")
    ck.add_argument("--from", dest="from_", required=True, help="start, e.g. a2=90,a4=-90")
    ck.add_argument("--to", required=True, help="target, e.g. a4=-60")
    ck.add_argument("--mode", default="simultaneous", choices=list(vocab.MODES))
    ck.add_argument("--order", help="sequential axis order, e.g. a4,a2")

    rg = add("ranges", help="each axis' free interval at a pose (exit 1 if the pose touches)")
    rg.add_argument("--at", help="pose, e.g. a4=-60 (unset axes: the current pose; default: the current pose)")

    pl = add("plan", help="plan a verified path (exit 1 if none)")
    pl.add_argument("--from", dest="from_", required=True, help="start angles (a2=..,a4=..) or h=..,k=..,l=..,e=..")
    pl.add_argument("--to", required=True, help="goal angles or h=..,k=..,l=..,e=..")
    pl.add_argument("--strategy", default="shortest", choices=list(vocab.STRATEGIES))
    pl.add_argument("--export", choices=list(vocab.EXPORT_FORMATS), help="print the drive script")
    pl.add_argument("--mode", choices=list(vocab.MODES))

    w = add("watch", help="stream status, obstacle and rebuild events (Ctrl-C ends)")
    w.add_argument("--count", type=int, default=0, help="stop after N events")

    mo = add("monitor", help="replay a recorded move through MonitorMotion (exit 1 on STOP)")
    mo.add_argument("--from-file", required=True, help="samples.jsonl: one sample a line")
    mo.add_argument("--command-file", help="cmd.json: the DriveCommand being driven, in proto JSON")
    mo.add_argument("--no-pace", action="store_true", help="as fast as possible (default: paced by t_s)")
    r = add("render", help="PNG of the configuration space")
    r.add_argument("-o", "--output", required=True)
    r.add_argument("--from", dest="from_", help="draw the planned path from this pose")
    r.add_argument("--to", help="... to this pose")
    r.add_argument("--width", type=int)
    r.add_argument("--height", type=int)
    return p


COMMANDS = {"status": cmd_status, "health": cmd_health, "obstacles": cmd_obstacles, "check": cmd_check,
            "plan": cmd_plan, "ranges": cmd_ranges, "watch": cmd_watch, "render": cmd_render, "monitor": cmd_monitor}


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        token = read_token(args)
    except OSError as e:
        print(f"tasguard-ctl: cannot read token file: {e.strerror}: {args.token_file}", file=sys.stderr)
        return EXIT_ERROR
    client = GuardClient(args.target, token=token, tls=args.tls_ca, timeout_s=args.timeout)
    try:
        return COMMANDS[args.command](client, args)
    except Unreachable as e:
        if args.command == "health" and args.json:
            print(json.dumps({"status": "UNREACHABLE"}))
        print(f"tasguard-ctl: {e}", file=sys.stderr)
        return EXIT_UNREACHABLE
    except GuardError as e:
        print(f"tasguard-ctl: {e}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as e:
        print(f"tasguard-ctl: {e.strerror or e}: {getattr(e, 'filename', '') or ''}".rstrip(": "), file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        return 130
    finally:
        client.close()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
