"""What ψθ's Sub requests buy: how far each subgoal lies, whether π̂ reaches it, and how many Sub
requests are answered with the agent's own viewpoint (asked while standing at its top goal).

ω_A places a subgoal k = min(⌊|p|/2⌋, l_max) nodes along the shortest path p to the top goal. A
subgoal one hop away is described by the move there (a NextAction feature set); a farther one by
its dense d^g, which π̂ must match against what it sees. A Sub asked at the top goal itself
(|p| = 1, k = 0) pushes the agent's own viewpoint: it costs γ_Sub and tells ψθ it has arrived.

Usage:
  hari world export [--preset P --world W ...] --out HOUSES.json
  hari eval [...] --agent learned_rl [--stack-size L] --trace TRACE.jsonl   (any number of traces)
  python3 tools/subgoals.py HOUSES.json TRACE.jsonl [TRACE.jsonl ...]

Prints, per trace, agent and split: Sub requests per episode and how many of them were answered
with the agent's own viewpoint; then every push by the stack depth it makes (2 = a subgoal of
the main goal, 3 = a subgoal of a subgoal) and the subgoal's distance in hops: pushes, the share
π̂ reached before the subgoal left the stack, and the share whose Do budget ran out.
"""

import collections
import json
import sys


def load_graphs(path):
    with open(path) as f:
        houses = json.load(f)["houses"]
    graphs = {}
    for h in houses:
        adj = collections.defaultdict(list)
        for a, b in h["edges"]:
            adj[a].append(b)
            adj[b].append(a)
        graphs[h["id"]] = adj
    return graphs


class Hops:
    """Hop distances to a node, by breadth-first search, computed once per (house, node)."""

    def __init__(self, graphs):
        self.graphs = graphs
        self.cache = {}

    def __call__(self, house, a, b):
        key = (house, b)
        if key not in self.cache:
            adj = self.graphs[house]
            dist = {b: 0}
            queue = [b]
            for u in queue:
                for v in adj[u]:
                    if v not in dist:
                        dist[v] = dist[u] + 1
                        queue.append(v)
            self.cache[key] = dist
        return self.cache[key].get(a)


def follow(steps, i, depth, goal):
    """Whether the subgoal pushed at step i was reached (stood on while it was on the stack's
    top), and whether its Do budget ran out."""
    if steps[i]["next_node"] == goal:
        return True, False
    for s in steps[i + 1 :]:
        if len(s["stack"]) < depth or s["stack"][depth - 1] != goal:
            return False, False
        if s["stack"][-1] == goal and s["node"] == goal:
            return True, False
        if len(s["next_stack"]) < depth:
            return s["next_node"] == goal, bool(s["auto_pop"])
    return False, False


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    hops = Hops(load_graphs(argv[1]))
    for trace in argv[2:]:
        episodes = collections.Counter()
        subs = collections.Counter()
        at_goal = collections.Counter()
        pushes = collections.defaultdict(lambda: [0, 0, 0])
        with open(trace) as f:
            for line in f:
                if not line.strip():
                    continue
                e = json.loads(line)
                key = (e["agent"], e["split"])
                episodes[key] += 1
                steps = e["steps"]
                for i, s in enumerate(steps):
                    if s["intention"] == "sub":
                        subs[key] += 1
                    if len(s["next_stack"]) <= len(s["stack"]):
                        continue
                    depth, goal = len(s["next_stack"]), s["next_stack"][-1]
                    at_goal[key] += goal == s["node"]
                    reached, ran_out = follow(steps, i, depth, goal)
                    cell = pushes[key + (depth, hops(e["house"], s["node"], goal))]
                    cell[0] += 1
                    cell[1] += reached
                    cell[2] += ran_out
        print(f"\n{trace}")
        for key in sorted(episodes):
            n = episodes[key]
            print(
                f"  {key[0]} {key[1]}: {n} episodes, Sub {subs[key] / n:.2f} per episode, "
                f"{at_goal[key] / n:.2f} of them answered with the agent's own viewpoint"
            )
            print("    depth  hops  pushes  reached %  budget ran out %")
            for k in sorted(k for k in pushes if k[:2] == key):
                c = pushes[k]
                print(
                    f"    {k[2]:>5}  {k[3]:>4}  {c[0]:>6}  {100.0 * c[1] / c[0]:>9.1f}"
                    f"  {100.0 * c[2] / c[0]:>16.1f}"
                )


if __name__ == "__main__":
    main(sys.argv)
