"""The picture of autonomous_dispersion.py: left the (h, E) map with the guarded agent's points in
order, the candidates the guard ruled out, and the unguarded agent's refused proposals; right the
configuration plane (a4 against a2) with the planned paths the instrument drove."""
from __future__ import annotations

from typing import Dict

import numpy as np

import tasguard

ORDER = "viridis"


def _forbidden(client, start: Dict[str, float], step_deg: float = 2.0):
    """Poses of the configuration plane that collide where they stand (a zero-length move each),
    with a1 = a2/2 and a3 following a4/2 as the planner holds them."""
    a4s = np.arange(-180.0, 180.0 + 1e-9, step_deg)
    a2s = np.arange(0.0, 180.0 + 1e-9, step_deg)
    poses = []
    for a2 in a2s:
        for a4 in a4s:
            p = dict(start, a1=a2 / 2, a2=a2, a3=start["a3"] + (a4 - start["a4"]) / 2, a4=a4)
            poses.append(p)
    bad = []
    for i in range(0, len(poses), 5000):
        chunk = poses[i:i + 5000]
        bad.extend(not v.safe for v in client.validate_moves([(p, p) for p in chunk]))
    return a4s, a2s, np.array(bad).reshape(len(a2s), len(a4s))


def _angles(client, space, x):
    try:
        return client.compute_angles(hkle=space.hkle(x)).angles
    except tasguard.GuardError:
        return None  # no angles for this point (the reason is in the run's refusals)


def plot(path: str, client, settings, reachable_mask: np.ndarray, runs: Dict[str, object]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.collections import LineCollection

    space, model = settings.space, settings.model
    (h0, h1), (e0, e1) = space.bounds
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(14.5, 7.2), gridspec_kw={"width_ratios": [1.0, 1.15]})
    hh, ee = np.meshgrid(np.linspace(h0, h1, 240), np.linspace(e0, e1, 160))
    rate = model.rate(np.stack([hh.ravel(), ee.ravel()], axis=1)).reshape(hh.shape)
    im = ax.imshow(rate, origin="lower", extent=(h0, h1, e0, e1), aspect="auto", cmap="Oranges", alpha=0.9)
    fig.colorbar(im, ax=ax, pad=0.01, label="true intensity (counts/s)")
    hs = np.linspace(h0, h1, 300)
    ax.plot(hs, model.omega(hs), color="saddlebrown", lw=0.8, ls="--", label="spin wave ω(h) (true)")
    bad = settings.candidates[~reachable_mask]
    if len(bad):
        dh = (h1 - h0) / max(1, len(np.unique(settings.candidates[:, 0])) - 1)
        de = (e1 - e0) / max(1, len(np.unique(settings.candidates[:, 1])) - 1)
        for x in bad:
            ax.add_patch(plt.Rectangle((x[0] - dh / 2, x[1] - de / 2), dh, de, color="0.55", alpha=0.6, lw=0))
        ax.plot([], [], "s", color="0.55", alpha=0.6,
                label=f"guard: unreachable from the start ({len(bad)} of {len(settings.candidates)} candidates)")

    g = runs.get("guarded")
    if g is not None and g.points:
        pts = np.array(g.points)
        order = np.arange(len(pts))
        ax.plot(pts[:, 0], pts[:, 1], color="0.25", lw=0.6, alpha=0.7, zorder=3)
        sc = ax.scatter(pts[:, 0], pts[:, 1], c=order, cmap=ORDER, s=38, edgecolors="k", linewidths=0.5,
                        zorder=4, label=f"guarded gpCAM: {len(pts)} points, numbered in order")
        for i, p in enumerate(pts):
            ax.annotate(str(i + 1), p, textcoords="offset points", xytext=(4, 3), fontsize=6.5, zorder=6)
        cb = fig.colorbar(sc, ax=bx, pad=0.01, label="measurement order")
    u = runs.get("unguarded")
    if u is not None and u.refused:
        r = np.array([x for x, _ in u.refused])
        ax.scatter(r[:, 0], r[:, 1], marker="x", color="red", s=46, lw=1.6, zorder=5,
                   label=f"unguarded gpCAM: {len(r)} proposals that would collide / no angles")
    ax.set_xlim(h0 - 0.02 * (h1 - h0), h1 + 0.02 * (h1 - h0))
    ax.set_ylim(e0 - 0.02 * (e1 - e0), e1 + 0.02 * (e1 - e0))
    ax.set_xlabel("h in (h, 0, 0) (r.l.u.)")
    ax.set_ylabel("energy transfer E (meV)")
    ax.set_title("(Q, E) map: where the agent measured")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=7.5, frameon=False)

    a4s, a2s, forbidden = _forbidden(client, settings.start_pose)
    bx.imshow(np.where(forbidden, 1.0, np.nan), origin="lower", cmap=ListedColormap(["0.55"]), aspect="auto",
              extent=(a4s[0], a4s[-1], a2s[0], a2s[-1]), alpha=0.6)
    bx.plot([], [], "s", color="0.55", alpha=0.6, label="collision where it stands (a1 = a2/2, a3 follows a4/2)")
    if g is not None and g.paths:
        cmap = plt.get_cmap(ORDER)
        segs, colors = [], []
        for i, wps in enumerate(g.paths):
            xy = [(w["a4"], w["a2"]) for w in wps]
            segs.extend(zip(xy[:-1], xy[1:]))
            colors.extend([cmap(i / max(1, len(g.paths) - 1))] * (len(xy) - 1))
        bx.add_collection(LineCollection(segs, colors=colors, linewidths=1.3, zorder=3))
        ends = np.array([(wps[-1]["a4"], wps[-1]["a2"]) for wps in g.paths])
        bx.scatter(ends[:, 0], ends[:, 1], c=np.arange(len(ends)), cmap=ORDER, s=22, edgecolors="k",
                   linewidths=0.4, zorder=4, label="guarded: each move as driven (direct or planned path)")
        bx.plot(settings.start_pose["a4"], settings.start_pose["a2"], "k^", ms=7, zorder=5, label="start pose")
    if u is not None and u.refused:
        ang = [a for a in (_angles(client, space, x) for x, _ in u.refused) if a]
        if ang:
            bx.scatter([a["a4"] for a in ang], [a["a2"] for a in ang], marker="x", color="red", s=46, lw=1.6,
                       zorder=5, label="unguarded: refused targets")
    seen = [(settings.start_pose["a4"], settings.start_pose["a2"])]
    seen += [(w["a4"], w["a2"]) for wps in (g.paths if g is not None else ()) for w in wps]
    lo, hi = np.min(seen, axis=0) - 25.0, np.max(seen, axis=0) + 25.0
    bx.set_xlim(max(lo[0], -180.0), min(hi[0], 180.0))
    bx.set_ylim(max(lo[1], 0.0), min(hi[1], 180.0))
    bx.set_xlabel("a4 (deg, motor)")
    bx.set_ylabel("a2 (deg, motor)")
    bx.set_title("configuration plane: the moves as driven")
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=7.5, frameon=False)
    lines = []
    for name, run in runs.items():
        s = run.summary()
        lines.append(f"{name}: {s['steps']} points, {s['experiment_time_s'] / 60:.0f} min "
                     f"({s['travel_time_s'] / 60:.0f} min moving), error {s['reconstruction_error']:.3f}, "
                     f"refused {s['refused_proposals']}")
    fig.suptitle("gpCAM on a simulated spin wave, the tasguard guard as constraint and cost\n"
                 + "\n".join(lines), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    try:  # a 256-colour palette keeps the file small (Pillow comes with matplotlib)
        from PIL import Image

        with Image.open(path) as im:
            small = im.convert("RGB").quantize(256)
        small.save(path, optimize=True)
    except ImportError:
        pass
