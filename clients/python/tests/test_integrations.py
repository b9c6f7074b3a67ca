from tasguard.integrations import agent

START = {"a2": 90, "a4": -90}


def test_agent_filter_and_best(client):
    cands = [{"a4": -60}, {"a4": -175}, {"h": 1, "k": 0, "l": 0, "energy_mev": 0}]
    pairs = agent.evaluate(client, START, cands)
    assert len(pairs) == 3 and pairs[0][0] is cands[0]
    kept = agent.filter_reachable(client, START, cands, require_direct=True)
    assert [c for c, _ in kept] == [cands[0]]
    assert agent.filter_reachable(client, START, cands, max_travel_s=0.001) == []
    best = agent.best_by_cost(client, START, cands, [0.1, 0.2, 100.0])
    assert best is not None and best[0] in cands[:2]


def test_costed_rule_charges_the_way_that_will_be_driven():
    from tasguard.types import TargetEvaluation

    def ev(reachable, direct, direct_s, path_s):
        return TargetEvaluation(reachable=reachable, safe_directly=direct, direct_travel_time_s=direct_s,
                                path_travel_time_s=path_s, path_length_deg=0.0, reason="", target_angles=None)
    # Safe directly: the direct time, whatever the road map's path would take (the over-costing case).
    assert agent.costed_seconds(ev(True, True, 18.1, 183.3)) == 18.1
    # A safe direct move is a safe way even where no path was planned.
    assert agent.costed_reachable(ev(False, True, 18.1, 0.0)) and agent.costed_seconds(ev(False, True, 18.1, 0.0)) == 18.1
    assert agent.costed_seconds(ev(True, False, 18.1, 183.3)) == 183.3
    assert agent.costed_seconds(ev(False, False, 18.1, 0.0)) == float("inf")
    assert not agent.costed_reachable(ev(False, False, 18.1, 0.0))


def test_filter_charges_the_direct_time_when_the_direct_move_is_safe(client):
    evs = client.evaluate_targets(START, [{"a4": -60}], plan_paths=True)
    assert evs[0].safe_directly
    kept = agent.filter_reachable(client, START, [{"a4": -60}], max_travel_s=evs[0].direct_travel_time_s + 1e-6)
    assert len(kept) == 1
