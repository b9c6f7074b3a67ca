"""Stopping the daemon turns the status bar to "disconnected"; it recovers on restart."""
from conftest import Console, Daemon


def test_status_bar_shows_disconnected_and_recovers(browser):
    d = Daemon()
    try:
        c = Console(browser, d).open()
        page = c.page
        assert page.text_content("#conn") == "connected"
        d.stop()
        page.wait_for_selector("#conn:has-text('disconnected')", timeout=15000)
        page.wait_for_selector("#serving:has-text('NO ANSWER')")
        c.shot("console-disconnected.png", full_page=False)
        d.start()  # same port, same data directory
        page.wait_for_function("() => document.getElementById('conn').textContent === 'connected'", timeout=30000)
        page.wait_for_selector("#serving:has-text('SERVING')", timeout=30000)
        # The page reloaded its data from the new daemon: the map is there again.
        page.wait_for_function("() => window.__tasguard.map() !== undefined")
        c.close()
    finally:
        d.stop()
