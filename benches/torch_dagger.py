"""The PyTorch reference for `cargo bench --bench training`: one DAgger update of pi-hat, in PyTorch.

The bench records DAgger iterations of hari's rollout (`hari::train::replay`) and writes them
with pi-hat's configuration as JSON. This script builds the same model in PyTorch (summed
feature-set embedding -> LayerNorm -> post-norm GELU Transformer encoder over one description;
decoder over [b^s; enc(d^s); enc(d^g); candidates] with segment embeddings, its last layer
computed only at the rows pi-hat reads, as hari's decode_rows does; bilinear candidate scores)
and times what the bench times for burn's replay: every recorded step's encoder and
decoder calls, the learner's argmax read back per step, the weighted cross-entropy, backward and
one Adam step. The recorded index tensors are built once before timing (as burn's are uploaded
from prepared vectors), so Python's list handling is not counted.

Usage: python3 torch_dagger.py TRACE.json THREADS REPEATS (the bench runs $HARI_PYTHON, default
python3, e.g. HARI_PYTHON=.venv/bin/python after `python3 -m venv .venv && .venv/bin/pip install
torch`)
Prints one line: `torch <version> threads <n>: <median s/update> <labelled states/s>`.
"""

import json
import math
import statistics
import sys
import time

import torch
from torch import nn
import torch.nn.functional as F

FIELDS = 5
NEG_LOGIT = -1.0e9


class ExecutionModel(nn.Module):
    def __init__(self, cfg, rows):
        super().__init__()
        d = cfg["hidden"]
        self.d = d
        self.embed = nn.Embedding(rows, d)
        self.norm = nn.LayerNorm(d, eps=cfg["layer_norm_eps"])
        self.drop = nn.Dropout(cfg["hidden_dropout"])

        def transformer(n):
            layer = nn.TransformerEncoderLayer(
                d,
                cfg["heads"],
                cfg["d_ff"],
                dropout=cfg["hidden_dropout"],
                activation="gelu",
                layer_norm_eps=cfg["layer_norm_eps"],
                batch_first=True,
                norm_first=False,
            )
            return nn.TransformerEncoder(layer, n, enable_nested_tensor=False)

        self.encoder = transformer(cfg["layers"])
        self.decoder = transformer(cfg["decoder_layers"])
        self.segment = nn.Embedding(4, d)
        self.init_belief = nn.Parameter(torch.randn(d))
        self.query = nn.Linear(d, d)
        self.key = nn.Linear(d, d)

    def embed_sets(self, ids):
        b, cols = ids.shape
        e = self.embed(ids).view(b, cols // FIELDS, FIELDS, self.d).sum(2)
        return self.drop(self.norm(e))

    def encode(self, ids, pad):
        return self.encoder(self.embed_sets(ids), src_key_padding_mask=pad), pad

    def decode_rows(self, seq, mask, start):
        """hari's decode_rows: every layer but the last in full; the last reads every token as
        key and value but computes queries, attention output and feed-forward only at the rows
        pi-hat reads (b^s_t, row 0, and the candidates, rows start..)."""
        *earlier, last = self.decoder.layers
        x = seq
        for layer in earlier:
            x = layer(x, src_key_padding_mask=mask)
        rows = torch.cat([x[:, :1], x[:, start:]], 1)
        attn = last.self_attn(rows, x, x, key_padding_mask=mask, need_weights=False)[0]
        y = last.norm1(rows + last.dropout1(attn))
        ff = last.linear2(last.dropout(last.activation(last.linear1(y))))
        return last.norm2(y + last.dropout2(ff))

    def step(self, belief, state, goal, cand_ids, cand_pad):
        (hs, ps), (hg, pg) = state, goal
        b = belief.shape[0]
        seg = self.segment.weight
        seq = torch.cat(
            [
                (belief + seg[0]).unsqueeze(1),
                hs + seg[1],
                hg + seg[2],
                self.embed_sets(cand_ids) + seg[3],
            ],
            1,
        )
        mask = torch.cat([torch.zeros(b, 1, dtype=torch.bool), ps, pg, cand_pad], 1)
        start = 1 + hs.shape[1] + hg.shape[1]
        out = self.decode_rows(seq, mask, start)
        new_belief = out[:, 0]
        k = self.key(out[:, 1:])
        q = self.query(new_belief).unsqueeze(2)
        logits = (k @ q).squeeze(2) / math.sqrt(self.d)
        return new_belief, logits.masked_fill(cand_pad, NEG_LOGIT)


def tensors(batch):
    ids = torch.tensor(batch["ids"], dtype=torch.long).view(batch["batch"], batch["len"] * FIELDS)
    pad = torch.tensor(batch["pad"], dtype=torch.bool).view(batch["batch"], batch["len"])
    return ids, pad


def prepare(trace):
    steps = []
    for s in trace["steps"]:
        steps.append(
            {
                "state": tensors(s["state"]),
                "goal": tensors(s["goal"]) if s["goal"] is not None else None,
                "cands": tensors(s["cands"]),
                "targets": torch.tensor(s["targets"], dtype=torch.long),
                "keep": torch.tensor(s["keep"], dtype=torch.long),
                "keep_all": len(s["keep"]) == len(s["targets"]),
                "live": len(s["targets"]),
            }
        )
    return steps


def loss_of(model, steps):
    belief = model.init_belief.unsqueeze(0).expand(steps[0]["live"], -1)
    goal = None
    losses, weights = [], []
    for i, s in enumerate(steps):
        state = model.encode(*s["state"])
        g = model.encode(*s["goal"]) if s["goal"] is not None else goal
        new_belief, logits = model.step(belief, state, g, *s["cands"])
        logits.argmax(1).tolist()  # the learner's actions, read back as the rollout does
        losses.append(F.cross_entropy(logits, s["targets"]))
        weights.append(s["live"])
        if i + 1 < len(steps) and steps[i + 1]["goal"] is None:
            goal = g if s["keep_all"] else (g[0][s["keep"]], g[1][s["keep"]])
        if not s["keep_all"] and len(s["keep"]) > 0:
            new_belief = new_belief[s["keep"]]
        belief = new_belief
    total = float(sum(weights))
    return sum(l * (w / total) for l, w in zip(losses, weights))


def check_decode_rows(model):
    """decode_rows equals the full decoder at the rows it returns (eval mode: no dropout)."""
    model.eval()
    b, n, start = 3, 12, 8
    seq = torch.randn(b, n, model.d)
    mask = torch.zeros(b, n, dtype=torch.bool)
    mask[1, 5:8] = True
    mask[1, 11] = True
    with torch.no_grad():
        full = model.decoder(seq, src_key_padding_mask=mask)
        want = torch.cat([full[:, :1], full[:, start:]], 1)
        got = model.decode_rows(seq, mask, start)
    assert torch.allclose(got, want, atol=1e-5), "decode_rows differs from the full decoder"
    model.train()


def main():
    path, threads, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    if threads > 0:
        torch.set_num_threads(threads)
    torch.manual_seed(1)
    with open(path) as f:
        spec = json.load(f)
    model = ExecutionModel(spec["model"], spec["embedding_rows"])
    check_decode_rows(model)
    model.train()
    optim = torch.optim.Adam(model.parameters(), lr=spec["learning_rate"])
    iterations = [prepare(t) for t in spec["iterations"]]
    states = [sum(s["live"] for s in steps) for steps in iterations]

    def update(steps):
        optim.zero_grad(set_to_none=True)
        loss_of(model, steps).backward()
        optim.step()

    update(iterations[0])  # warm-up
    times = []
    for r in range(repeats):
        for steps in iterations:
            t = time.perf_counter()
            update(steps)
            times.append(time.perf_counter() - t)
    median = statistics.median(times)
    rate = sum(states) * repeats / sum(times)
    print(f"torch {torch.__version__} threads {torch.get_num_threads()}: {median:.4f} s/update {rate:.1f} states/s")


if __name__ == "__main__":
    main()
