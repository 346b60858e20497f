"""Which seeds a benchmark fold learns from and which it holds out (bench/recognition.py,
bench/discovery.py).

Seeds are indices 0..train+test-1 into each task's sorted recordings. Fold 0 holds out the
`test` seeds after the first `train` (the issue's split); fold f > 0 holds out the f-th block
of `test` seeds from the start. Every fold learns from the other `train` seeds, so folds 0 to
train / test hold out every seed exactly once.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def max_folds(n_train: int, n_test: int) -> int:
    """How many folds the seeds allow (each holding out a different block)."""
    return 1 + n_train // n_test


def fold_seeds(n_train: int, n_test: int, fold: int) -> tuple[list[int], list[int]]:
    """(seeds learned from, seeds held out) of one fold, each in increasing order.

    Raises:
        ValueError: a fold outside 0..`max_folds` - 1, or no training or test seed.
    """
    if n_train < 1 or n_test < 1:
        raise ValueError(f"need at least one training and one test seed, got {n_train}, {n_test}")
    if not 0 <= fold < max_folds(n_train, n_test):
        raise ValueError(
            f"fold {fold} out of range: {n_train} + {n_test} seeds allow folds "
            f"0..{max_folds(n_train, n_test) - 1}"
        )
    pool = n_train + n_test
    start = n_train if fold == 0 else (fold - 1) * n_test
    held = list(range(start, start + n_test))
    return [i for i in range(pool) if i not in held], held


def fold_files(
    files: dict[str, list[Path]], n_train: int, n_test: int, fold: int
) -> tuple[list[Path], dict[str, list[Path]]]:
    """(training recordings, held-out recordings per task) of one fold, from each task's
    recordings sorted by seed. Training recordings are interleaved by seed, as
    `Library.learn` sees them in a session."""
    keep, held = fold_seeds(n_train, n_test, fold)
    train = [fs[i] for i in keep for fs in files.values()]
    return train, {task: [fs[i] for i in held] for task, fs in files.items()}


def add_folds_option(parser: argparse.ArgumentParser) -> None:
    """The benchmarks' `--folds K` option (1, the default: the issue's split alone)."""
    parser.add_argument(
        "--folds",
        type=int,
        default=1,
        help="1: the issue's split; K > 1 also holds out the first K - 1 blocks of --test "
        "seeds in turn and pools all held-out demos (at most 1 + train // test)",
    )


def check_folds(folds: int, n_train: int, n_test: int) -> None:
    """Exit with a message naming the allowed range if `folds` does not fit the seeds."""
    if not 1 <= folds <= max_folds(n_train, n_test):
        raise SystemExit(
            f"error: --folds {folds}: {n_train} + {n_test} seeds allow 1 to "
            f"{max_folds(n_train, n_test)}"
        )
