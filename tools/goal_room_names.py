"""How much the request's room name gives away: tasks whose goal room has a name no other room of
its house has ("find a towel in the kitchen" names one room), and success on them.

A request names the goal room by its label. Where that label is unique in the house, reaching the
right room needs no search; where several rooms share it (three bedrooms, "other room"), the
agent must guess. This script measures the share of such tasks per split and, given traces, each
agent's success on unique and on shared names.

Usage:
  hari world export [--preset P --world W ...] --out HOUSES.json
  hari data [--preset P --world W ...] --out DATA_DIR
  hari eval [...] --split all --trace TRACE.jsonl        (optional, any number of traces)
  python3 tools/goal_room_names.py HOUSES.json DATA_DIR [TRACE.jsonl ...]

Prints one line per evaluation split (tasks, share with a unique goal-room name), then, per trace
and agent, success on unique and shared names per split kind (str / obj / env), and on UnseenEnv
by goal-room name (where π̂'s successes in unseen houses come from: e.g. stairs that stand at the
same place in every house).
"""

import collections
import json
import sys

SPLITS = [
    "val_unseen_str",
    "val_unseen_obj",
    "val_unseen_env",
    "test_unseen_str",
    "test_unseen_obj",
    "test_unseen_env",
]


def load_houses(path):
    with open(path) as f:
        houses = json.load(f)["houses"]
    out = {}
    for h in houses:
        names = {r["id"]: r["name"] for r in h["rooms"]}
        count = collections.Counter(names.values())
        node_room = [names[n["room"]] for n in h["nodes"]]
        out[h["id"]] = (node_room, count)
    return out


def unique_goal_room(houses, house, goal):
    node_room, count = houses[house]
    return count[node_room[goal]] == 1


def goal_room(houses, house, goal):
    return houses[house][0][goal]


def read_jsonl(path, skip_header):
    with open(path) as f:
        lines = f.read().splitlines()
    return [json.loads(l) for l in lines[1 if skip_header else 0 :] if l.strip()]


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    houses = load_houses(argv[1])
    print("split              tasks  unique goal-room name %")
    for split in SPLITS:
        tasks = read_jsonl(f"{argv[2]}/{split}.jsonl", skip_header=True)
        u = sum(unique_goal_room(houses, t["house"], t["goal"]) for t in tasks)
        print(f"{split:<18} {len(tasks):>5}  {100.0 * u / max(len(tasks), 1):>6.1f}")
    for trace in argv[3:]:
        tally = collections.defaultdict(lambda: [0, 0])
        by_room = collections.defaultdict(lambda: [0, 0])
        for e in read_jsonl(trace, skip_header=False):
            kind = e["split"].rsplit("_", 1)[-1]
            name = "unique" if unique_goal_room(houses, e["house"], e["goal"]) else "shared"
            cells = [tally[(e["agent"], kind, name)]]
            if kind == "env":
                cells.append(by_room[(e["agent"], goal_room(houses, e["house"], e["goal"]))])
            for t in cells:
                t[0] += bool(e["success"])
                t[1] += 1
        print(f"\n{trace}: success % on tasks whose goal-room name is unique / shared (episodes)")
        for agent in sorted({k[0] for k in tally}):
            cells = []
            for kind in ["str", "obj", "env"]:
                u, s = tally[(agent, kind, "unique")], tally[(agent, kind, "shared")]
                if u[1] + s[1] == 0:
                    continue
                pct = lambda t: f"{100.0 * t[0] / t[1]:.1f}" if t[1] else "-"
                cells.append(f"{kind} {pct(u)} / {pct(s)} ({u[1]}/{s[1]})")
            print(f"  {agent:<26} " + "   ".join(cells))
        print(f"\n{trace}: UnseenEnv (val + test) by goal-room name: tasks, success %, share of successes")
        for agent in sorted({k[0] for k in by_room}):
            rows = [(room, t) for (a, room), t in by_room.items() if a == agent]
            wins = max(sum(t[0] for _, t in rows), 1)
            print(f"  {agent}")
            for room, t in sorted(rows, key=lambda r: (-r[1][0], -r[1][1], r[0])):
                print(
                    f"    {room:<16} {t[1]:>5} {100.0 * t[0] / t[1]:>6.1f} {100.0 * t[0] / wins:>6.1f}"
                )


if __name__ == "__main__":
    main(sys.argv)
