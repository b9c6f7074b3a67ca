"""Obstacle edits through the page: dry run with probe poses, then apply with the etag; a
missing token is refused with the daemon's message. Then the obstacle is in the list, in the
floor view at once, and in the map after the rebuild."""
import math
import time

from conftest import pb, TOKEN
from console_plane import COLLISION, Plane, angles

# A cylinder on the circle the sample table runs on (3.5 m around the monochromator at
# (-5, -8)), at a2 = 125 deg (2 m from the table at the current a2 = 90 deg): it closes poses
# near a2 = 125 deg and those where the analyser arm reaches it.
MAGNET = {"x": -5 + 3.5 * math.cos(math.radians(125)), "y": -8 + 3.5 * math.sin(math.radians(125))}


def still(stub, q):
    """The verdict of standing still at pose q."""
    return stub.ValidateMove(pb.ValidateMoveRequest(command=pb.DriveCommand(start=angles(q), target=angles(q)))).verdict


def fill_cylinder(page, name, x, y, r=0.3, hgt=1.5, pad=0.05):
    page.fill("#obst-name", name)
    page.select_option("#obst-kind", "cylinder")
    for k, v in {"cx": x, "cy": y, "cz": 0.0, "r": r, "hgt": hgt}.items():
        page.fill(f"#obst-{k}", f"{v:.3f}")
    page.fill("#obst-pad", str(pad))
    page.click("#obst-submit")


def test_edit_without_token_is_refused_with_the_message(console, stub):
    c = console.open()
    c.tab("obstacles")
    before = stub.GetObstacles(pb.GetObstaclesRequest()).versions.obstacles_etag
    fill_cylinder(c.page, "no token magnet", MAGNET["x"], MAGNET["y"])
    err = c.page.wait_for_selector("#edit-error").text_content()
    assert "UNAUTHENTICATED" in err and "authorization: Bearer <token>" in err, err
    assert "type it into the field at the top right" in err
    assert stub.GetObstacles(pb.GetObstaclesRequest()).versions.obstacles_etag == before


def test_dry_run_then_apply_shows_the_obstacle_in_list_floor_and_map(console, stub, daemon):
    c = console.open()
    page = c.page
    c.unlock()
    # The token is in memory only: not in the URL, storage or cookies.
    assert TOKEN not in page.url
    assert page.evaluate("localStorage.length + sessionStorage.length") == 0
    assert page.evaluate("document.cookie") == ""
    c.tab("obstacles")
    before = stub.GetObstacles(pb.GetObstaclesRequest()).versions
    fill_cylinder(page, "web magnet", MAGNET["x"], MAGNET["y"])

    summary = page.wait_for_selector("#dry-run-summary").text_content()
    blocked = page.evaluate("window.__tasguard.blocked()")
    assert "become blocked" in summary and len(blocked) > 0, summary
    assert str(len(blocked)) in summary
    assert page.locator("#blocked-list li").count() >= min(len(blocked), 12)
    # The dry run changed nothing.
    assert stub.GetObstacles(pb.GetObstaclesRequest()).versions.obstacles_etag == before.obstacles_etag
    # Every listed pose is free now (the daemon said "newly" blocked).
    for q in blocked[:20]:
        assert still(stub, q).safe, q
    c.shot("console-dry-run.png")

    page.click("#edit-apply")
    page.wait_for_selector("#edit-applied")
    after = stub.GetObstacles(pb.GetObstaclesRequest())
    assert after.versions.obstacles_version == before.obstacles_version + 1
    assert "web magnet" in [o.name for o in after.obstacles]
    # The listed poses are blocked now, by the new obstacle.
    for q in blocked[:20]:
        v = still(stub, q)
        assert not v.safe and "web magnet" in v.reason, (q, v.reason)
    q = blocked[0]
    # In the list.
    page.wait_for_selector("#obst-table tr[data-name='web magnet']")
    # In the floor view: the scene the page draws has it, and its pixels are obstacle amber.
    page.wait_for_function("() => window.__tasguard.scene().bodies.some(b => b.name === 'web magnet')")
    px, py = page.evaluate(f"window.__tasguard.floorPixel({MAGNET['x']}, {MAGNET['y']})")
    r, g, b, _ = c.pixel("floor", px, py)
    assert r > 200 and g > 140 and b < 120, (r, g, b)
    # In the map once the rebuild is done: the cell of a blocked pose is red.
    version = after.versions.obstacles_version
    page.wait_for_function(f"() => window.__tasguard.map().obstaclesVersion >= {version}n", timeout=60000)
    plane = Plane(stub)
    i = round((q[3] - plane.m.x0_deg) / plane.m.dx_deg)
    j = round((q[1] - plane.m.y0_deg) / plane.m.dy_deg)
    assert plane.state(i, j) == COLLISION
    px, py = page.evaluate(f"window.__tasguard.mapPixel({q[3]}, {q[1]})")
    r, g, b, _ = c.pixel("map", px, py)
    assert r > 150 and g < 110 and b < 110, (r, g, b)
    page.wait_for_selector(f"#roadmap-version:has-text('v')")
    c.shot("console-obstacle-added.png")
    assert c.errors == [], c.errors


def test_conflict_shows_the_other_change_and_asks_again(console, stub):
    c = console.open()
    page = c.page
    c.unlock()
    c.tab("obstacles")
    fill_cylinder(page, "late crate", 4.0, 4.0)
    page.wait_for_selector("#dry-run-summary")
    # Someone else changes the obstacles between the dry run and Apply.
    md = (("authorization", f"Bearer {TOKEN}"),)
    other = pb.Obstacle(name="other crate", padding_m=0.0, sphere=pb.Sphere(center=pb.Vec3(x_m=6, y_m=6, z_m=0.5), radius_m=0.2))
    stub.UpdateObstacles(pb.UpdateObstaclesRequest(ops=[pb.ObstacleOp(add=other)]), metadata=md)
    page.click("#edit-apply")
    txt = page.wait_for_selector("#edit-conflict").text_content()
    assert "changed since this dry run" in txt
    assert "add 'other crate'" in page.text_content("#conflict-changes")
    assert "late crate" not in [o.name for o in stub.GetObstacles(pb.GetObstaclesRequest()).obstacles]
    # Asked again: a new dry run on the new list, then Apply works.
    page.wait_for_function("() => document.querySelector('#obst-table') && document.querySelector(\"#obst-table tr[data-name='other crate']\")")
    page.click("#edit-retry")
    page.wait_for_selector("#dry-run-summary")
    page.click("#edit-apply")
    page.wait_for_selector("#edit-applied")
    assert "late crate" in [o.name for o in stub.GetObstacles(pb.GetObstaclesRequest()).obstacles]
