"""Time per 500 Hz sample of the streaming recognizer, beside hmmlearn rescoring the prefix.

The model is the full one: loaded from `--library LIB` (its `LIB.hmm.npz`), or learned here
from the first `--train` demonstrations per task of `--demos`. One held-out recording (default
the last knot2 of `--demos`) is streamed sample by sample through `StreamingRecognizer.push`
(features, emissions, every skill and arm filter, the pooled primitive filters, the dictionary
token tracker), and the skill posterior is read after every observation. The baseline, in the
same run, is what hmmlearn offers for on-line use: at every new observation,
`GaussianHMM.score` of the whole prefix on every composite the recognizer filters; its cost
grows with the prefix, so it is timed at prefixes of 1, 5 and 10 s. Both give the same
log-likelihoods (the largest relative difference is printed). Target: under 0.2 ms per sample.

Usage: python bench/online.py [--library LIB | --demos /work/corpus --train 8] [--file F]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from learning.hmm import store
from learning.hmm.character import as_hmmlearn
from learning.hmm.features import OBS_STEP, SAMPLE_DT_S, arm_observations
from learning.hmm.model import HierarchicalModel
from learning.hmm.streaming import ArmSample, StreamingRecognizer
from learning.library import Library
from ui.learn_command import demonstration

TASKS = ("handover", "handover_back", "knot1", "knot2")
TARGET_MS = 0.2  # ms per sample
PREFIXES_S = (1.0, 5.0, 10.0)  # s, prefix lengths at which hmmlearn's rescoring is timed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", type=Path, help="library whose model to load")
    parser.add_argument("--demos", type=Path, default=Path("/work/corpus"))
    parser.add_argument("--train", type=int, default=8, help="training demos per task")
    parser.add_argument("--file", type=Path, help="recording to stream")
    args = parser.parse_args()
    if args.library:
        model = store.load(store.model_path(args.library))
    else:
        lib, model = Library(), HierarchicalModel()
        for i in range(args.train):
            for k in TASKS:
                model.learn(demonstration(sorted(args.demos.glob(f"{k}_seed*.mcap"))[i]), lib)
    path = args.file or sorted(args.demos.glob("knot2_seed*.mcap"))[-1]
    demo = demonstration(path)
    rec = StreamingRecognizer(model)
    n_states = sum(c.n_states for c in rec.composites.values()) + sum(
        c.n_states for c in rec.pooled.values()
    )
    n_entry_states = sum(b.n_states for b in rec.banks.values())
    n_filters = len(rec.filters) + len(rec.pooled_filters) + len(rec.bank_filters)
    print(
        f"model: {len(model.characters)} characters, {len(model.skills)} skills, "
        f"{n_filters} filters, {n_states} composite states and {n_entry_states} entry-model "
        f"states in all; streaming {path.name} ({len(demo.t)} samples)"
    )
    arms = rec.arms
    samples = [
        {
            a: ArmSample(
                demo.arms[a].pos[i],
                demo.arms[a].quat[i],
                demo.arms[a].force[i],
                float(demo.arms[a].grip[i]),
            )
            for a in arms
        }
        for i in range(len(demo.t))
    ]
    step_times = []
    t0 = time.perf_counter()
    for s in samples:
        a = time.perf_counter()
        if rec.push(s):
            rec.skill_posterior()  # what an on-line user reads after every observation
        step_times.append(time.perf_counter() - a)
    ours_s = time.perf_counter() - t0
    ours_ms = 1e3 * ours_s / len(samples)
    worst_ms = 1e3 * max(step_times)
    p99_ms = 1e3 * float(np.percentile(step_times, 99))

    # Baseline: hmmlearn rescoring the prefix at every new observation, same composites. Its
    # cost grows with the prefix, so it is timed once at each of a few prefix lengths.
    obs = {
        a: arm_observations(
            demo.t, *(getattr(demo.arms[a], f) for f in ("pos", "quat", "force", "grip"))
        ).x
        for a in arms
    }
    models = {key: c.to_hmmlearn(model.table) for key, c in rec.composites.items()}
    models.update({(None, a): c.to_hmmlearn(model.table) for a, c in rec.pooled.items()})
    n_max = min(len(x) for x in obs.values())
    base: dict[float, float] = {}
    for span in PREFIXES_S:
        k = min(int(span / (OBS_STEP * SAMPLE_DT_S)), n_max)
        a = time.perf_counter()
        for (_, arm), m in models.items():
            m.score(obs[arm][:k])
        base[span] = 1e3 * (time.perf_counter() - a) / OBS_STEP  # one rescore per 10 samples

    # Same numbers: our filters after the whole recording against one hmmlearn score.
    worst_rel = 0.0
    for key, f in rec.filters.items():
        x = obs[key[1]][: f.t]
        ref = models[key].score(x)
        worst_rel = max(worst_rel, abs(f.log_likelihood() - ref) / abs(ref))
    # The entry models (stacked in one sparse filter per arm): each skill's crossed entries, one
    # HMM, against hmmlearn. hmmlearn has no per-observation emission penalty nor a time band,
    # so this check streams the samples again with the still penalty (and with it the still
    # cap) and the band off.
    plain = StreamingRecognizer(model, still_penalty=0.0, time_band=False)
    for s in samples:
        plain.push(s)
    worst_entry = 0.0
    for arm, bank in plain.banks.items():
        f = plain.bank_filters[arm]
        assert f.log_alpha is not None
        ours = bank.skill_log_likelihoods(f.log_alpha)
        x = obs[arm][: f.t]
        for skill, states in bank.skill_states.items():
            ref = as_hmmlearn(
                np.exp(bank.log_start[states]) / bank.skills.count(skill),
                bank.trans[states][:, states].toarray(),
                model.table.means[bank.rows[states]],
                model.table.variances[bank.rows[states]],
            ).score(x)
            worst_entry = max(worst_entry, abs(ours[skill] - ref) / abs(ref))
    print(
        f"streaming: {ours_ms:.4f} ms per sample on average (p99 {p99_ms:.3f} ms, worst "
        f"{worst_ms:.3f} ms: the samples that complete an observation), target {TARGET_MS} ms"
    )
    print(
        "hmmlearn rescoring the prefix at every observation: "
        + ", ".join(f"{v:.2f} ms per sample at {k:g} s" for k, v in base.items())
        + f" ({base[PREFIXES_S[-1]] / ours_ms:.0f}x ours at {PREFIXES_S[-1]:g} s)"
    )
    print(
        f"largest relative difference of the log-likelihoods from hmmlearn's: {worst_rel:.2e} "
        f"(skill composites), {worst_entry:.2e} (entry models)"
    )
    print(
        json.dumps(
            {
                "ours_ms_per_sample": round(ours_ms, 4),
                "ours_p99_ms_per_sample": round(p99_ms, 4),
                "ours_worst_ms_per_sample": round(worst_ms, 3),
                **{f"hmmlearn_prefix_{k:g}s_ms_per_sample": round(v, 3) for k, v in base.items()},
                "speedup_at_10s_x": round(base[10.0] / ours_ms, 1),
                "loglik_max_rel_diff": float(f"{worst_rel:.2e}"),
                "entry_loglik_max_rel_diff": float(f"{worst_entry:.2e}"),
                "target_ms_per_sample": TARGET_MS,
                "characters": len(model.characters),
                "states_total": n_states,
                "entry_states_total": n_entry_states,
                "samples": len(samples),
            }
        )
    )


if __name__ == "__main__":
    main()
