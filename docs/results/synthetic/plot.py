"""The sweep's table and plot: success against the synthetic VLM's error level, one line a method.

    python docs/results/synthetic/plot.py            # reads sweep/ beside this file
    python docs/results/synthetic/plot.py runs/sweep # or the cells of a sweep in progress

Reads the episode files of every cell ``WORLD/ROW/LEVEL`` that `sweep.sh` wrote (copied here as
``sweep/``) and writes, per world, ``success_vs_error-WORLD.md`` (the table: successes / episodes
per cell, the instances each cell holds, and per task at the gpt4o level) and
``success_vs_error-WORLD.png`` beside this file. VP²-MPPI asks no VLM: its one cell (level
"none") is drawn as a flat line.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
LEVELS = ("perfect", "gpt4o", "qwen25vl", "qwen25vlx2")
ROWS = {
    "vlmpc": "VLMPC (shipped preset)",
    "guide": "VLMPC, trusted-guide settings",
    "pd": "VLMPC-PD (pixel cost only)",
    "vs": "VLMPC-VS (knowledge cost only)",
    "rs": "VLMPC-rs (random sampling)",
    "direction": "the VLM's direction alone",
    "mppi": "VP²-MPPI (no VLM)",
}


Outcomes = dict[tuple[str, int], bool]


def outcomes(path: Path) -> Outcomes:
    """(task, instance) -> success over a cell's episode files."""
    got = {}
    for f in sorted((path / "episodes").glob("*/*/*.json")):
        record = json.loads(f.read_text(encoding="utf-8"))
        got[(f.parent.name, int(record["instance"]))] = bool(record["success"])
    return got


def per_task(got: Outcomes) -> dict[str, list[int]]:
    """task -> [successes, episodes]."""
    tasks: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for (task, _), success in got.items():
        tasks[task][0] += success
        tasks[task][1] += 1
    return dict(tasks)


def cell_level(row: str, level: str) -> str:
    """The cell's level: VP²-MPPI's one cell is "none" at every level."""
    return "none" if row == "mppi" else level


def paired(cells: dict[tuple[str, str], Outcomes]) -> list[str]:
    """VLMPC against every other row, start by start, at each level (the starts both hold)."""
    rows = []
    for row, label in ROWS.items():
        if row == "vlmpc":
            continue
        texts = []
        for level in LEVELS:
            mine = cells.get(("vlmpc", level), {})
            other = cells.get((row, cell_level(row, level)), {})
            both = sorted(set(mine) & set(other))
            won = sum(mine[k] and not other[k] for k in both)
            lost = sum(other[k] and not mine[k] for k in both)
            texts.append(f"{won} / {lost} of {len(both)}" if both else "–")
        if any(t != "–" for t in texts):
            rows.append(f"| {label} | " + " | ".join(texts) + " |")
    if not rows:
        return []
    return [
        "",
        "VLMPC against each row, start by start (won / lost on the starts both ran):",
        "",
        "| VLMPC against | " + " | ".join(LEVELS) + " |",
        "|---|" + "---|" * len(LEVELS),
        *rows,
    ]


def span(instances: list[int]) -> str:
    """ "10–19" for a run of instances, else the list."""
    if not instances:
        return "–"
    if instances == list(range(instances[0], instances[-1] + 1)):
        return f"{instances[0]}–{instances[-1]}"
    return ",".join(map(str, instances))


def world_table(root: Path) -> tuple[list[str], dict[str, list[float]]]:
    """The markdown lines and, per row, success % per level (nan where a cell is missing)."""
    cells = {
        (row, level): outcomes(root / row / level)
        for row in ROWS
        for level in {cell_level(row, lv) for lv in LEVELS}
        if (root / row / level / "episodes").is_dir()
    }
    head = "| method | " + " | ".join(LEVELS) + " | instances |"
    lines = [head, "|---|" + "---|" * (len(LEVELS) + 1)]
    curves: dict[str, list[float]] = {}
    for row, label in ROWS.items():
        texts, ys, held = [], [], set()
        for level in LEVELS:
            got = cells.get((row, cell_level(row, level)))
            if not got:
                texts.append("–")
                ys.append(float("nan"))
                continue
            s, n = sum(got.values()), len(got)
            texts.append(f"{s}/{n} ({100 * s / n:.0f} %)")
            ys.append(100.0 * s / n)
            held.add(span(sorted({instance for _, instance in got})))
        if all(t == "–" for t in texts):
            continue
        lines.append(f"| {label} | " + " | ".join(texts) + f" | {'; '.join(sorted(held))} |")
        curves[label] = ys
    at_gpt4o = {row: per_task(cells.get((row, cell_level(row, "gpt4o")), {})) for row in ROWS}
    tasks = sorted({t for per in at_gpt4o.values() for t in per})
    lines += ["", "At the gpt4o level, per task:", ""]
    lines.append("| method | " + " | ".join(tasks) + " |")
    lines.append("|---|" + "---|" * len(tasks))
    for row, label in ROWS.items():
        per = at_gpt4o[row]
        if not per:
            continue
        lines.append(
            f"| {label} | "
            + " | ".join(f"{per[t][0]}/{per[t][1]}" if t in per else "–" for t in tasks)
            + " |"
        )
    return lines + paired(cells), curves


def plot(world: str, curves: dict[str, list[float]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for label, ys in curves.items():
        style = "--" if label.startswith("VP²") else "-"
        ax.plot(list(LEVELS), ys, style, marker="o", label=label)
    ax.set_xlabel("synthetic VLM preset (perfect: no errors; x2: twice qwen25vl's rates)")
    ax.set_ylabel(f"success %, {world} report set")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv: list[str]) -> None:
    sweep = Path(argv[0]) if argv else HERE / "sweep"
    for root in sorted(p for p in sweep.iterdir() if p.is_dir()):
        lines, curves = world_table(root)
        (HERE / f"success_vs_error-{root.name}.md").write_text("\n".join(lines) + "\n", "utf-8")
        plot(root.name, curves, HERE / f"success_vs_error-{root.name}.png")
        print(f"## {root.name}\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
