"""How episodes end: how close to the main goal the agent gets, when it is back on the main goal
after its subgoals, and whether it then stops, runs out of time or arrives.

Table 2 asks why a larger goal stack helps in unseen houses; tools/subgoals.py shows which
subgoals π̂ reaches. This script follows the main goal g_1: the hop distance from the agent to it
at the start, each time the stack is back to g_1 alone after a subgoal (a "return"), and at the
end, with the steps left at the last return and the way the episode ended (the main goal
terminated by Done or by π̂'s stop under Do, or the horizon H).

Usage:
  hari world export [--preset P --world W ...] --out HOUSES.json
  hari eval [...] --agent learned_rl [--stack-size L] --trace TRACE.jsonl   (any number of traces)
  python3 tools/endings.py HOUSES.json TRACE.jsonl [TRACE.jsonl ...]

Prints, per trace, agent and split: success, the share of episodes that end at the horizon and
the share that end by terminating g_1 away from it; mean hops to g_1 at the start, at the last
return and at the end (the task error); the share of episodes ending within one hop; returns
per episode and the steps left after the last one.
"""

import collections
import sys

from subgoals import Hops, load_graphs

import json


def summarise(e, hops):
    """One episode's figures: (ended at horizon, stopped away from g_1, hops at start, hops at
    the last return or None, steps left after it, returns, final hops)."""
    house, g1, steps = e["house"], e["goal"], e["steps"]
    horizon = e["horizon"]
    returns, last_hops, left = 0, None, None
    for s in steps:
        if len(s["stack"]) > 1 and len(s["next_stack"]) == 1:
            returns += 1
            last_hops = hops(house, s["next_node"], g1)
            left = horizon - (s["t"] + 1)
    final = hops(house, e["final_node"], g1)
    at_horizon = e["end"] == "horizon"
    stopped_away = not at_horizon and not e["success"]
    return at_horizon, stopped_away, hops(house, e["start"], g1), last_hops, left, returns, final


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    hops = Hops(load_graphs(argv[1]))
    for trace in argv[2:]:
        rows = collections.defaultdict(list)
        with open(trace) as f:
            for line in f:
                if line.strip():
                    e = json.loads(line)
                    rows[(e["agent"], e["split"], e["stack_size"])].append(
                        (e["success"],) + summarise(e, hops)
                    )
        print(f"\n{trace}")
        print(
            "  agent split L: episodes, success %, ended at H %, stopped away %, hops at start,"
            " at the last return, at the end, ends within 1 hop %, returns per episode,"
            " steps left after the last return"
        )
        for key in sorted(rows):
            r = rows[key]
            n = len(r)
            mean = lambda i: sum(x[i] for x in r) / n  # noqa: E731
            ret = [x for x in r if x[4] is not None]
            last = sum(x[4] for x in ret) / max(len(ret), 1)
            left = sum(x[5] for x in ret) / max(len(ret), 1)
            print(
                f"  {key[0]} {key[1]} L={key[2]}: {n}, {100 * mean(0):.1f}, {100 * mean(1):.1f},"
                f" {100 * mean(2):.1f}, {mean(3):.2f}, {last:.2f} ({len(ret)} episodes),"
                f" {mean(7):.2f}, {100 * sum(x[7] <= 1 for x in r) / n:.1f}, {mean(6):.2f},"
                f" {left:.1f}"
            )


if __name__ == "__main__":
    main(sys.argv)
