"""The benchmarks' folds (bench/folds.py): every seed held out once, never learned from in its
own fold."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "folds", Path(__file__).resolve().parent.parent / "bench" / "folds.py"
)
assert _spec is not None and _spec.loader is not None
folds = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(folds)


@pytest.mark.parametrize(
    ("n_train", "n_test", "expected_folds"), [(8, 4, 3), (10, 2, 6), (4, 1, 5)]
)
def test_every_seed_is_held_out_exactly_once(n_train: int, n_test: int, expected_folds: int):
    assert folds.max_folds(n_train, n_test) == expected_folds
    held_out: list[int] = []
    for fold in range(expected_folds):
        keep, held = folds.fold_seeds(n_train, n_test, fold)
        assert len(keep) == n_train and len(held) == n_test
        assert not set(keep) & set(held)
        assert sorted(keep + held) == list(range(n_train + n_test))
        held_out += held
    assert sorted(held_out) == list(range(n_train + n_test))


def test_fold_zero_is_the_issues_split():
    assert folds.fold_seeds(8, 4, 0) == ([0, 1, 2, 3, 4, 5, 6, 7], [8, 9, 10, 11])
    assert folds.fold_seeds(8, 4, 1) == ([4, 5, 6, 7, 8, 9, 10, 11], [0, 1, 2, 3])


@pytest.mark.parametrize(("n_train", "n_test", "fold"), [(8, 4, 3), (8, 4, -1), (0, 4, 0)])
def test_a_fold_the_seeds_do_not_allow_is_refused(n_train: int, n_test: int, fold: int):
    with pytest.raises(ValueError, match="fold|seed"):
        folds.fold_seeds(n_train, n_test, fold)


def test_a_folds_option_the_seeds_do_not_allow_names_the_range():
    folds.check_folds(3, 8, 4)  # allowed: returns
    with pytest.raises(SystemExit, match="8 \\+ 4 seeds allow 1 to 3"):
        folds.check_folds(4, 8, 4)
