"""From trajectories to primitives, skills and completions: pure numerics, no simulator, no UI."""
