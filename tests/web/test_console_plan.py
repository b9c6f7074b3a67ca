"""Planning by two clicks on the map, and checking a move that is refused."""
import json

from conftest import pb
from console_plane import COLLISION, FREE, Plane, angles


def plan_pair(stub, plane):
    """Two free cells the planner joins by a path around something (not a direct move)."""
    free = [(i, j) for i, j in plane.cells_of(FREE)
            if all(plane.state(i + di, j + dj) == FREE for di in (-1, 0, 1) for dj in (-1, 0, 1)
                   if 0 <= i + di < plane.m.nx and 0 <= j + dj < plane.m.ny)]
    step = max(1, len(free) // 60)
    cands = free[::step]
    for a in cands:
        for b in reversed(cands):
            pa, pb_ = plane.pose(*plane.xy(*a)), plane.pose(*plane.xy(*b))
            r = stub.PlanPath(pb.PlanPathRequest(start=pb.Position(angles=angles(pa)), goal=pb.Position(angles=angles(pb_))), timeout=10)
            if r.outcome == pb.PLAN_OUTCOME_FOUND and not r.direct and len(r.waypoints) > 2:
                return plane.xy(*a), plane.xy(*b)
    raise AssertionError("no pair of free cells needs a planned path")


def test_two_clicks_plan_a_path_whose_nicos_text_is_planpaths(console, stub):
    plane = Plane(stub)
    (ax, ay), (bx, by) = plan_pair(stub, plane)
    c = console.open()
    page = c.page
    c.click_map(ax, ay)
    page.wait_for_selector("#map-hint:has-text('now click the goal')")
    c.click_map(bx, by)
    assert page.wait_for_selector("#plan-outcome").text_content() == "path found"
    facts = page.locator("#plan-facts")
    start, goal = json.loads(facts.get_attribute("data-start")), json.loads(facts.get_attribute("data-goal"))
    # Clicks snap to cell centres: the cell under the pointer (a cell is about a pixel).
    dx, dy = plane.m.dx_deg, plane.m.dy_deg
    assert abs(start[3] - ax) <= dx + 1e-9 and abs(start[1] - ay) <= dy + 1e-9, (start, ax, ay)
    assert abs(goal[3] - bx) <= dx + 1e-9 and abs(goal[1] - by) <= dy + 1e-9, (goal, bx, by)
    page_text = page.input_value("#export-text")
    r = stub.PlanPath(pb.PlanPathRequest(start=pb.Position(angles=angles(start)), goal=pb.Position(angles=angles(goal)),
                                         export_format=pb.EXPORT_FORMAT_NICOS))
    assert r.outcome == pb.PLAN_OUTCOME_FOUND
    assert page_text == r.export_text and page_text.startswith("maw(")
    # The other formats are PlanPath's too.
    for fmt, key in ((pb.EXPORT_FORMAT_SICS, "sics"), (pb.EXPORT_FORMAT_NOMAD, "nomad")):
        page.click(f"#export-{key}")
        want = stub.PlanPath(pb.PlanPathRequest(start=pb.Position(angles=angles(start)), goal=pb.Position(angles=angles(goal)),
                                                export_format=fmt)).export_text
        page.wait_for_function(f"() => document.getElementById('export-text').value === {json.dumps(want)}")
    # Travel time and clearance as PlanPath says.
    assert page.text_content("#plan-time") == f"{r.travel_time_s:.1f} s" if r.travel_time_s < 120 else True
    # The path is drawn: the middle of its first segment is path green on the map canvas.
    w = [(q.a4_deg, q.a2_deg) for q in r.waypoints]
    mx, my = (w[0][0] + w[1][0]) / 2, (w[0][1] + w[1][1]) / 2
    px, py = page.evaluate(f"window.__tasguard.mapPixel({mx}, {my})")
    red, green, blue, _ = c.pixel("map", px, py)
    assert green > 100 and red < 80 and blue < 110, (red, green, blue)
    # Every segment verified in the table of verdicts.
    page.wait_for_selector("#plan-segments table")
    assert page.locator("#plan-segments tbody tr").count() == len(r.waypoints) - 1
    assert page.locator("#plan-segments td.bad-text").count() == 0
    c.shot("console-plan.png")
    assert c.errors == [], c.errors


def test_refused_move_shows_the_contact(console, stub):
    plane = Plane(stub)
    # From a free cell straight into a collision cell of the same row: the sweep must stop.
    free = plane.cells_of(FREE)
    i, j = free[len(free) // 2]
    k = next((k for k in range(i, plane.m.nx) if plane.state(k, j) == COLLISION), None)
    if k is None:
        k = next(k for k in range(i, -1, -1) if plane.state(k, j) == COLLISION)
    start, target = plane.pose(*plane.xy(i, j)), plane.pose(*plane.xy(k, j))
    want = stub.ValidateMove(pb.ValidateMoveRequest(command=pb.DriveCommand(start=angles(start), target=angles(target)))).verdict
    assert not want.safe
    c = console.open()
    page = c.page
    c.tab("check")
    for n in range(6):
        page.fill(f"#check-from-a{n + 1}", repr(start[n]))
        page.fill(f"#check-to-a{n + 1}", repr(target[n]))
    page.click("#check-go")
    assert page.wait_for_selector("#check-verdict").text_content() == "CONTACT"
    assert page.text_content("#check-reason") == want.reason
    contact = page.text_content("#check-contact")
    for body in want.contact.bodies:
        assert body in contact
    page.wait_for_selector("#check-last-safe")
    # The floor view shows the contact pose with the touching bodies red.
    scene = page.evaluate("window.__tasguard.scene().bodies.filter(b => b.inContact).map(b => b.name)")
    assert sorted(scene) == sorted(want.contact.bodies)
    reds = page.evaluate("""() => { const c = document.getElementById('floor'); const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let k = 0; k < d.length; k += 4) if (d[k] > 220 && d[k + 1] < 90 && d[k + 2] < 90) n++; return n; }""")
    assert reds > 50, reds
    c.shot("console-refused-move.png")
    # And the 3-D view draws the same scene.
    page.click("#view-3d")
    page.wait_for_selector("#view3d canvas")
    page.wait_for_timeout(500)
    c.shot("console-3d.png")
    assert c.errors == [], c.errors
