"""Whether ending at once is the best an agent can do when every action costs C (Figure 3's
cost 0.5): the expected cost of letting π̂ take k moves and then terminating, for k = 0, 1, 2, ...

Terminating the main goal costs its task error, the hop distance to the goal (§6). An agent that
asks nothing and lets π̂ move k times (stopping early if π̂ stops) pays C per move and then the
distance from where it stands. The paper's agent at C = 0.5 ends at once (k = 0): with its π̂ no
number of moves beats that. This script measures the same trade-off for our π̂, from a trace of
the no-assistance agent (each of its steps is one Do).

Usage:
  hari world export [--preset P --world W ...] --out HOUSES.json
  hari eval [...] --agent no_assistance --split val --trace TRACE.jsonl
  python3 tools/stop_or_move.py HOUSES.json TRACE.jsonl [C ...]   (default C = 0.5)

Prints, per split: the mean distance after k moves, and the expected cost C·(moves taken) +
distance for k = 0..8, and the k with the lowest expected cost.
"""

import collections
import json
import sys

from subgoals import Hops, load_graphs

K = 8


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    hops = Hops(load_graphs(argv[1]))
    costs = [float(c) for c in argv[3:]] or [0.5]
    # per split: sums over episodes of (distance after k moves, moves taken by then)
    dist = collections.defaultdict(lambda: [0.0] * (K + 1))
    moves = collections.defaultdict(lambda: [0.0] * (K + 1))
    n = collections.Counter()
    with open(argv[2]) as f:
        for line in f:
            if not line.strip():
                continue
            e = json.loads(line)
            if e["agent"] != "no_assistance":
                continue
            split, house, goal = e["split"], e["house"], e["goal"]
            n[split] += 1
            node, taken = e["start"], 0
            path = [(node, 0)]
            for s in e["steps"]:
                if s["next_node"] != s["node"]:
                    taken += 1
                node = s["next_node"]
                path.append((node, taken))
                if len(path) > K:
                    break
            while len(path) <= K:  # π̂ stopped: it stays where it is
                path.append(path[-1])
            for k, (v, m) in enumerate(path[: K + 1]):
                dist[split][k] += hops(house, v, goal)
                moves[split][k] += m
    for split in sorted(n):
        m = n[split]
        d = [x / m for x in dist[split]]
        mv = [x / m for x in moves[split]]
        print(f"{split} ({m} episodes): mean hops to the goal after k steps of π̂")
        print("  k      " + " ".join(f"{k:>6}" for k in range(K + 1)))
        print("  hops   " + " ".join(f"{x:>6.2f}" for x in d))
        print("  moves  " + " ".join(f"{x:>6.2f}" for x in mv))
        for c in costs:
            total = [c * mv[k] + d[k] for k in range(K + 1)]
            best = min(range(K + 1), key=lambda k: total[k])
            print(
                f"  C = {c}: cost " + " ".join(f"{x:>6.2f}" for x in total)
                + f"   best k = {best}"
            )


if __name__ == "__main__":
    main(sys.argv)
