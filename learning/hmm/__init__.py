"""The hierarchical HMM (issue 6): primitive characters, skill words, a dictionary by prefix.

Modules, one job each: `features` (causal per-sample features and observations), `character`
(left-to-right HMM per primitive, size by BIC), `forward` (log-space forward recursion),
`words` (skill word models), `composite` (characters joined by a word model; Viterbi),
`dictionary` (prefix tree), `model` (incremental updates per demonstration), `streaming`
(sample-by-sample recognizer), `recognize` (a whole demonstration), `store` (the model file).
The models and update rules are described in docs/learning-recognition.md.
"""
