"""Where a sparse-goal π̂ fails, and what a dense d^s could give back: per split and agent,
success on tasks whose target is among the 100 most frequent categories (a sparse d^s shows it)
and on the others (only a dense d^s does), and how often the episode ends in the goal's room.

Usage:
  hari world export [--preset P --world W ...] --out HOUSES.json
  hari eval [...] --trace TRACE.jsonl [--sparse-state S]     (any number of traces)
  python3 tools/target_frequency.py HOUSES.json TRACE.jsonl [TRACE.jsonl ...]
"""

import collections
import json
import sys


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    with open(argv[1]) as f:
        doc = json.load(f)
    frequent = set(doc["frequent_objects"])
    houses = {h["id"]: h for h in doc["houses"]}
    print("agent split: success % frequent target (tasks) / infrequent target (tasks); "
          "ends in the goal's room %; visits the goal %")
    for trace in argv[2:]:
        tally = collections.defaultdict(lambda: collections.Counter())
        with open(trace) as f:
            for line in f:
                e = json.loads(line)
                if "steps" not in e:
                    continue
                room = [n["room"] for n in houses[e["house"]]["nodes"]]
                last = e["steps"][-1]["next_node"] if e["steps"] else e["start"]
                visited = {s["node"] for s in e["steps"]} | {last}
                t = tally[(e["agent"], e["split"])]
                kind = "freq" if e["target_object"] in frequent else "rare"
                t[kind] += 1
                t[kind + "_success"] += last == e["goal"]
                t["room"] += room[last] == room[e["goal"]]
                t["visited"] += e["goal"] in visited
        for (agent, split), t in sorted(tally.items()):
            n = t["freq"] + t["rare"]
            pct = lambda a, b: 100.0 * a / b if b else float("nan")
            print(
                f"{agent} {split}: {pct(t['freq_success'], t['freq']):.1f} ({t['freq']}) / "
                f"{pct(t['rare_success'], t['rare']):.1f} ({t['rare']}); "
                f"room {pct(t['room'], n):.1f}; visited {pct(t['visited'], n):.1f}"
            )


if __name__ == "__main__":
    main(sys.argv)
