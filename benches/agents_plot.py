"""The picture of benches/agents.py: per test case, the weighted error against experiment time
(mean and standard deviation over the seeds) for each agent, and the collisions per run of the
agents without the guard."""
from __future__ import annotations

import numpy as np

COLORS = {"none": "tab:gray", "straight": "tab:blue", "guard": "tab:green"}
LABELS = {"none": "no cost", "straight": "straight-line cost", "guard": "guard's cost"}


def plot(report, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = report["results"]
    cases = list(results)
    miles = report["settings"]["milestones_min"]
    fig, axes = plt.subplots(1, len(cases) + 1, figsize=(4.6 * (len(cases) + 1), 4.6), squeeze=False)
    axes = axes[0]
    for ax, case in zip(axes, cases):
        for name, a in results[case].items():
            mean = np.array([a["error"][str(m)]["mean"] if a["error"][str(m)]["mean"] is not None else np.nan
                             for m in miles], dtype=float)
            std = np.array([a["error"][str(m)]["std"] if a["error"][str(m)]["std"] is not None else np.nan
                            for m in miles], dtype=float)
            ls = "-" if a["guard"] else "--"
            mk = "o" if a["guard"] else "s"
            label = f"{LABELS[a['cost']]}, {'guard' if a['guard'] else 'no guard (charged)'}"
            shift = (0.6 if a["guard"] else -0.6) + {"none": -0.3, "straight": 0.0, "guard": 0.3}[a["cost"]]
            ax.errorbar(np.array(miles) + shift, mean, yerr=std, color=COLORS[a["cost"]], ls=ls, marker=mk, ms=4,
                        lw=1.3, capsize=2, label=label)
        obstacle = report["settings"].get("obstacle", {})
        if obstacle.get("case") == case:
            ax.axvline(obstacle["at_min"], color="k", lw=0.8, ls=":")
            ax.text(obstacle["at_min"] + 1, ax.get_ylim()[1] * 0.98, "pillar placed", va="top", fontsize=7)
        ax.set_title(case, fontsize=10)
        ax.set_xlabel("experiment time (min)")
        ax.set_xticks(miles)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("intensity-weighted error (lower is better)")
    axes[0].legend(fontsize=7, loc="upper right")
    bx = axes[-1]
    names = [n for n, a in results[cases[0]].items() if not a["guard"]]
    width = 0.8 / max(1, len(cases))
    for k, case in enumerate(cases):
        vals = [results[case][n]["collisions"]["mean"] or 0.0 for n in names]
        errs = [results[case][n]["collisions"]["std"] or 0.0 for n in names]
        bx.bar(np.arange(len(names)) + k * width, vals, width, yerr=errs, capsize=2, label=case)
    bx.set_xticks(np.arange(len(names)) + width * (len(cases) - 1) / 2)
    bx.set_xticklabels([LABELS[results[cases[0]][n]["cost"]] for n in names], fontsize=8)
    bx.set_ylabel("collisions per 90-min run without the guard")
    bx.set_title("what the guard prevents (with it: 0)", fontsize=10)
    bx.legend(fontsize=7)
    bx.grid(alpha=0.3, axis="y")
    seeds = len(report["settings"]["seeds"])
    fig.suptitle(f"gpCAM agents on the default instrument, {seeds} seed(s) per case; no guard: each collision "
                 f"charged {report['settings']['charges']['collision']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
