"""Tables II and III of the ur5_table results (issue 17 part 5) from the committed episode files.

Reads ``docs/results/ur5_table/eval/<run>/episodes/<method>/<task>/*.json`` (copies of the
`vlmpc eval` run directories) and prints markdown: success and mean time per task beside the
paper's real-robot numbers. Every number comes from the episode files.

    python docs/results/ur5_table/tables.py > /tmp/tables.md
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent / "eval"
TASKS = ("grasp_towel", "put_banana", "turn_on_lamp", "wipe_water")
# paper Table II (real UR5): success %, time s; goal image / language instruction
PAPER_II = {
    "image": {
        "grasp_towel": (76.67, 162.4),
        "put_banana": (60.00, 203.9),
        "turn_on_lamp": (83.33, 128.4),
        "wipe_water": (36.67, 289.3),
    },
    "language": {
        "grasp_towel": (73.33, 184.6),
        "put_banana": (46.67, 230.7),
        "turn_on_lamp": (86.67, 142.8),
        "wipe_water": (23.33, 331.9),
    },
}
# paper Table III (real UR5, goal image): success %, time s (None: no success)
PAPER_III = {
    "vlmpc-rs": {
        "grasp_towel": (63.33, 302.5),
        "put_banana": (40.0, 389.5),
        "turn_on_lamp": (73.33, 256.7),
        "wipe_water": (13.33, 573.9),
    },
    "vlmpc-pd": {
        "grasp_towel": (26.67, 178.3),
        "put_banana": (0.0, None),
        "turn_on_lamp": (60.00, 123.6),
        "wipe_water": (0.0, None),
    },
    "vlmpc-vs": {
        "grasp_towel": (56.67, 201.5),
        "put_banana": (46.67, 297.3),
        "turn_on_lamp": (56.67, 243.7),
        "wipe_water": (10.0, 543.9),
    },
    "vlmpc": PAPER_II["image"],
}


def episodes(run: str) -> list[dict]:
    out = []
    for path in sorted((HERE / run / "episodes").glob("*/*/*.json")):
        d = json.loads(path.read_text(encoding="utf-8"))
        d.pop("records", None)
        out.append(d)
    return out


def cell(eps: list[dict]) -> str:
    if not eps:
        return "not run"
    wins = [e for e in eps if e["success"]]
    s = f"{len(wins)}/{len(eps)}"
    if wins:
        t = sum(e["time_to_success_s"] for e in wins) / len(wins)
        st = sum(e["first_success_step"] for e in wins) / len(wins)
        s += f", {t:.0f} s / {st:.0f} steps"
    return s


def paper(p: tuple[float, float | None]) -> str:
    return f"{p[0]:.1f} %, {p[1]:.0f} s" if p[1] is not None else f"{p[0]:.1f} %, –"


def pick(eps: list[dict], task: str, method: str = "vlmpc", inst: set[int] | None = None) -> list:
    return [
        e
        for e in eps
        if e["task"] == task and e["method"] == method and (inst is None or e["instance"] in inst)
    ]


def instances(eps: list[dict]) -> str:
    seen = sorted({e["instance"] for e in eps})
    if not seen:
        return "none"
    if len(seen) == 1:
        return str(seen[0])
    return f"{seen[0]}–{seen[-1]}" if seen == list(range(seen[0], seen[-1] + 1)) else str(seen)


def main() -> None:
    runs = {r.name: episodes(r.name) for r in sorted(HERE.iterdir()) if (r / "episodes").is_dir()}
    print("Each cell: successes / trials, mean wall time and planned steps to success over the")
    print("successes (ours); success rate and mean time (paper, real UR5, 30 trials).\n")
    v3, new, old = (runs.get(k, []) for k in ("t2-image-v3", "t2-image-v2", "t2-image"))
    print("### Table II, goal image: VLMPC (privileged oracle, simulation) vs paper\n")
    print(
        f"Guide prior λ = 1 (the ur5 preset now): instances {instances(v3)}; λ = 0 with the "
        f"stage-aware φ_D: instances {instances(new)}; φ_D = 0.5 throughout (first run): "
        f"instances {instances(old)}.\n"
    )
    print(
        "| task | ours, λ = 1 | ours, λ = 0 | λ = 0, instances of the λ = 1 run "
        "| ours, φ_D = 0.5 | paper |"
    )
    print("|---|---|---|---|---|---|")
    for t in TASKS:
        a = pick(v3, t)
        same = pick(new, t, inst={e["instance"] for e in a})
        print(
            f"| {t} | {cell(a)} | {cell(pick(new, t))} | {cell(same)} | {cell(pick(old, t))} "
            f"| {paper(PAPER_II['image'][t])} |"
        )
    print()
    lang3 = runs.get("t2-language-v3", [])
    lang, lamp = runs.get("t2-language-v2", []), runs.get("t2-language-lamp-v3", [])
    print("### Table II, language instruction: VLMPC (privileged oracle, simulation) vs paper\n")
    print(
        f"Guide prior λ = 1: instances {instances(lang3)}; λ = 0: instances {instances(lang)}, "
        f"turn_on_lamp also with the switch as its sub-goal (`t2-language-lamp-v3`, instances "
        f"{instances(lamp)}; the λ = 1 run has the switch too). No goal image: w_D = 0.\n"
    )
    print("| task | ours, λ = 1 | ours, λ = 0 | λ = 0, the switch as the lamp's sub-goal | paper |")
    print("|---|---|---|---|---|")
    for t in TASKS:
        fixed = cell(pick(lamp, t)) if t == "turn_on_lamp" else "–"
        print(
            f"| {t} | {cell(pick(lang3, t))} | {cell(pick(lang, t))} | {fixed} "
            f"| {paper(PAPER_II['language'][t])} |"
        )
    print()
    screens = {
        "λ = 0 (`t2-language-v2`)": "t2-language-v2",
        "attraction_vertical_weight 0.25": "screen-vw025",
        "λ = 0.5": "screen-g05",
        "λ = 0.5, attraction_vertical_weight 0": "screen-g05-vw0",
        "λ = 1": "screen-g1",
    }
    print("### The guide prior's screen: language, instances 0–4, put_banana and grasp_towel\n")
    print("| planner | put_banana | grasp_towel |")
    print("|---|---|---|")
    for label, run in screens.items():
        eps = runs.get(run, [])
        row = [cell(pick(eps, t, inst=set(range(5)))) for t in ("put_banana", "grasp_towel")]
        print(f"| {label} | " + " | ".join(row) + " |")
    print()
    guide = runs.get("oracle-only", [])
    print(
        "### The oracle's direction alone (N = 1, T = 1, σ = 0, w_VLM = 1, w_sub = 0), goal image\n"
    )
    print(f"Instances {instances(guide)} (tablecloths change at 10 and 20).\n")
    print("| task | guide alone | VLMPC λ = 1, same instances | VLMPC λ = 0, same instances |")
    print("|---|---|---|---|")
    for t in TASKS:
        g = pick(guide, t)
        ids = {e["instance"] for e in g}
        print(
            f"| {t} | {cell(g)} | {cell(pick(v3, t, inst=ids))} | {cell(pick(new, t, inst=ids))} |"
        )
    print()
    print("### Simulator-predictor upper bound, goal image (privileged oracle, simulation)\n")
    sim_old = runs.get("sim-image-rest", []) + runs.get("sim-image", [])
    sim_new = runs.get("sim-stage", []) + runs.get("sim-image", [])  # the lamp is single-stage
    sim_v3 = runs.get("sim-v3", []) + runs.get("sim-v3-lamp", [])
    print(
        "| task | φ_D = 0.5 throughout | stage-aware φ_D, λ = 0 | λ = 1 "
        "| DMVFN-Act λ = 1, same instances | DMVFN-Act λ = 0, same instances |"
    )
    print("|---|---|---|---|---|---|")
    for t in TASKS:
        sv = pick(sim_v3, t)
        ids = {e["instance"] for e in sv}
        row = [
            pick(sim_old, t),
            pick(sim_new, t),
            sv,
            pick(v3, t, inst=ids),
            pick(new, t, inst=ids),
        ]
        print(f"| {t} | " + " | ".join(cell(r) for r in row) + " |")
    print()
    abl3 = runs.get("t3-v3", [])
    abl = [e for n, eps in runs.items() if n.startswith("t3-") and n != "t3-v3" for e in eps]
    for title, ablations, full in (("λ = 1 (the ur5 preset now)", abl3, v3), ("λ = 0", abl, new)):
        ids = {e["instance"] for e in ablations}
        print(f"### Table III, goal image, {title} (privileged oracle, simulation) vs paper\n")
        print(f"Instances {instances(ablations)}.\n")
        print("| method | " + " | ".join(TASKS) + " |")
        print("|---|" + "---|" * len(TASKS))
        for m in ("vlmpc-rs", "vlmpc-pd", "vlmpc-vs", "vp2-mppi", "vlmpc"):
            row = []
            for t in TASKS:
                mine = pick(full, t, inst=ids) if m == "vlmpc" else pick(ablations, t, m)
                p = PAPER_III.get(m, {}).get(t)
                row.append(cell(mine) + (f" (paper {paper(p)})" if p else ""))
            print(f"| {m} | " + " | ".join(row) + " |")
        print()


if __name__ == "__main__":
    main()
