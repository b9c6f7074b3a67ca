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
