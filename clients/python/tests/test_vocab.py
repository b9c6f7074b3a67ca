"""One vocabulary from the proto (tasguard.vocab): every value of every enum in guard.proto has
its word, every conversion the package makes shows that word, and the words the README and the
daemon's command line document stay as they are. No daemon needed: these are the generated
descriptors and the package's own conversions."""
import re

import pytest

from tasguard import client as cl
from tasguard import monitor, vocab
from tasguard.cli import build_parser
from tasguard.v1 import guard_pb2 as pb

ENUMS = list(pb.DESCRIPTOR.enum_types_by_name)
WORD = re.compile(r"^[a-z][a-z0-9_]*$")


def wrapper(name):
    return getattr(pb, name)


@pytest.mark.parametrize("name", ENUMS)
def test_every_value_of_every_enum_has_one_word(name):
    enum = wrapper(name)
    words = vocab.labels(enum)
    assert set(words) == {v.number for v in enum.DESCRIPTOR.values}
    assert words[0] == "unspecified"
    assert len(set(words.values())) == len(words), words
    for number, word in words.items():
        assert WORD.match(word), (name, number, word)
        # The rule, stated once more against the proto's own names.
        assert enum.Name(number) == vocab.prefix(enum) + word.upper()


def test_the_documented_words():
    """The words the README, tasguard-ctl's JSON and the daemon's metrics use (more may come)."""
    assert {0: "unspecified", 1: "safe", 2: "contact", 3: "start_in_collision"}.items() <= vocab.OUTCOMES.items()
    assert {1: "found", 2: "start_blocked", 3: "goal_blocked", 4: "no_path"}.items() <= vocab.PLAN_OUTCOMES.items()
    assert list(vocab.MODES) == ["simultaneous", "sequential", "linear"]
    assert list(vocab.STRATEGIES) == ["shortest", "clearance"]
    assert list(vocab.EXPORT_FORMATS) == ["nicos", "nomad", "sics", "csv"]
    assert vocab.STOP_CAUSES[pb.STOP_CAUSE_CONTACT_AHEAD] == "contact_ahead"
    assert vocab.STOP_CAUSES[pb.STOP_CAUSE_UNSPECIFIED] == ""


@pytest.mark.parametrize("number", [v.number for v in pb.Outcome.DESCRIPTOR.values if v.number])
def test_every_outcome_reaches_the_verdict(number):
    v = cl.verdict_from_pb(pb.Verdict(outcome=number), pb.Versions())
    assert v.outcome == vocab.OUTCOMES[number] != "unspecified"


@pytest.mark.parametrize("number", [v.number for v in pb.PlanOutcome.DESCRIPTOR.values if v.number])
def test_every_plan_outcome_reaches_the_plan(number):
    p = cl.plan_from_pb(pb.PlanPathResponse(outcome=number))
    assert p.outcome == vocab.PLAN_OUTCOMES[number] != "unspecified"
    assert p.found == (number == pb.PLAN_OUTCOME_FOUND)


@pytest.mark.parametrize("number", [v.number for v in pb.RebuildState.DESCRIPTOR.values if v.number])
def test_every_rebuild_state_reaches_the_status(number):
    s = cl.status_from_pb(pb.GetStatusResponse(rebuild_state=number))
    assert s.rebuild_state == vocab.REBUILD_STATES[number] != "unspecified"


@pytest.mark.parametrize("number", [v.number for v in pb.StopCause.DESCRIPTOR.values if v.number])
def test_every_stop_cause_reaches_the_answer(number):
    a = monitor.answer_from_pb(pb.MonitorMotionResponse(advice=pb.ADVICE_STOP, cause=number, reason="r"))
    assert a.stop and a.cause == vocab.STOP_CAUSES[number] and a.cause not in ("", "unknown")
    assert a.reason == "r"


def test_unknown_words_and_numbers():
    assert cl.verdict_from_pb(pb.Verdict(outcome=99), pb.Versions()).outcome == "unspecified"
    a = monitor.answer_from_pb(pb.MonitorMotionResponse(advice=pb.ADVICE_STOP, cause=99))
    assert a.stop and a.cause == "unknown"
    with pytest.raises(cl.InvalidArgument, match="use simultaneous, sequential, linear"):
        cl.drive_command({"a4": 0}, {"a4": 1}, mode="diagonal")
    with pytest.raises(cl.InvalidArgument, match="use shortest, clearance"):
        cl.plan_request(None, {"a4": 1}, strategy="widest")
    with pytest.raises(cl.InvalidArgument, match="use nicos, nomad, sics, csv"):
        cl.plan_request(None, {"a4": 1}, export="spec")


def test_advice_fails_closed():
    """Only an explicit CONTINUE continues: an unset (a default message) or unknown advice stops."""
    go = monitor.answer_from_pb(pb.MonitorMotionResponse(advice=pb.ADVICE_CONTINUE))
    assert not go.stop and go.advice == "CONTINUE" and go.cause == ""
    for advice in (pb.ADVICE_UNSPECIFIED, 7):
        a = monitor.answer_from_pb(pb.MonitorMotionResponse(advice=advice, reason="why"))
        assert a.stop and a.advice == "STOP" and a.cause == "unknown", a
        assert "no valid advice" in a.reason and a.reason.endswith("why")


@pytest.mark.parametrize("mode", list(vocab.MODES))
def test_every_word_a_caller_may_name_reaches_the_wire(mode):
    assert cl.drive_command({"a4": 0}, {"a4": 1}, mode=mode.upper()).mode == vocab.MODES[mode]
    for strategy, number in vocab.STRATEGIES.items():
        assert cl.plan_request(None, {"a4": 1}, strategy=strategy, mode=mode).strategy == number
    for export, number in vocab.EXPORT_FORMATS.items():
        assert cl.plan_request(None, {"a4": 1}, export=export).export_format == number


def test_tasguard_ctl_offers_the_same_words():
    choices = {}
    for action in build_parser()._subparsers._group_actions[0].choices.values():
        for a in action._actions:
            if a.choices is not None and a.dest in ("mode", "strategy", "export"):
                choices.setdefault(a.dest, set()).add(tuple(a.choices))
    assert choices == {"mode": {tuple(vocab.MODES)}, "strategy": {tuple(vocab.STRATEGIES)},
                       "export": {tuple(vocab.EXPORT_FORMATS)}}
