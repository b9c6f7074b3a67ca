"""The floor view zooms about the pointer, pans by dragging the floor, and fits the hall again."""


def test_floor_zooms_about_the_pointer_pans_and_fits(console):
    c = console.open()
    page = c.page
    sample = page.evaluate(
        "(() => { const f = window.__tasguard.scene().frames.find((f) => f.name === 'sample.in');"
        " return [f.placement.origin.xM, f.placement.origin.yM]; })()")
    z0 = page.evaluate("window.__tasguard.floorZoom()")
    assert z0["k"] == 1
    box = page.locator("#floor").bounding_box()
    px, py = page.evaluate(f"window.__tasguard.floorPixel({sample[0]}, {sample[1]})")
    page.mouse.move(box["x"] + px, box["y"] + py)
    for _ in range(6):
        page.mouse.wheel(0, -100)
        page.wait_for_timeout(50)
    z = page.evaluate("window.__tasguard.floorZoom()")
    assert z["k"] > 3, z
    assert abs(z["pxPerM"] / z0["pxPerM"] - z["k"]) < 1e-6, (z, z0)
    # The sample stays under the pointer (to the pointer's rounding to whole pixels, at most
    # 0.5 px a side, magnified by the zoom).
    qx, qy = page.evaluate(f"window.__tasguard.floorPixel({sample[0]}, {sample[1]})")
    assert abs(qx - px) < z["k"] / 2 and abs(qy - py) < z["k"] / 2, ((px, py), (qx, qy), z)
    # The zoomed view shows the sample table: the pixel there is drawn, not the floor.
    assert c.pixel("floor", px, py)[:3] != [255, 255, 255]
    c.shot("console-floor-zoom.png", full_page=False)
    # Drag the floor (the sample table is not an obstacle: dragging it pans) by 80 px left.
    page.mouse.down()
    page.mouse.move(box["x"] + px - 80, box["y"] + py, steps=4)
    page.mouse.up()
    rx, ry = page.evaluate(f"window.__tasguard.floorPixel({sample[0]}, {sample[1]})")
    assert abs(rx - (qx - 80)) < 0.01 and abs(ry - qy) < 0.01, ((qx, qy), (rx, ry))
    assert page.evaluate("window.__tasguard.floorZoom().k") == z["k"], "a pan, not a zoom"
    page.click("#zoom-fit")
    assert page.evaluate("window.__tasguard.floorZoom()") == z0
    page.click("#zoom-in")
    assert abs(page.evaluate("window.__tasguard.floorZoom().k") - 1.5) < 1e-9
    assert c.errors == [], c.errors

