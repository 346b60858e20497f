"""Character HMMs: one left-to-right Gaussian HMM per primitive, its size chosen by BIC.

A character model is fitted with hmmlearn's `GaussianHMM` (diagonal covariances) on the
standardized observation sequences of the primitive's instances. Left-to-right topology: the
start probability is [1, 0, ...] and is not re-estimated; the transition matrix starts upper
bidiagonal (stay or step to the next state), and Baum-Welch keeps its zeros at zero. Means and
variances start from time slices of the instances, so state k models the k-th part of the
motion: the first state from each instance's start, 1 / n of it but at most `ONSET_OBS`
observations (0.3 s), the others from equal slices of the rest. An eighth of a 6 s wind is
mostly fast, and Baum-Welch kept such a first state fast. The number of states is the
candidate of `state_candidates` with the lowest BIC (-2 log L + p log T, p the free
parameters, T the observations).

The last state leaves the primitive with `exit_prob` per observation, 1 / the mean number of
observations the instances spend in it (Viterbi), which the continuous decoder needs.

The first state of a chain of two or more is then replaced by a chain of k copies (same
emission, `_erlang_first_state`), k and the copies' self-loop matched to the mean and variance
of the instances' stays in it (Viterbi): a negative binomial duration instead of a geometric
one. A motion starts from rest, so its first state is a slow, nearly still one, fitted on one
arm in one context and sharper there than the hold pooled over every rest; with a geometric
duration it could explain seconds of rest at a few nats' cost (an arm resting at the end of a
handover was read as the start of handover_back's next grasp, which the handover skill pays
for once, and the demonstration went to handover_back). A first state the instances leave
after 5-9 observations now cannot stay 80.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from hmmlearn.hmm import GaussianHMM

from learning.hmm.exceptions import HMMError

MAX_STATES = 8  # largest left-to-right chain tried
MAX_INSTANCES = 40  # instances a character is fitted on at most (holds collect hundreds)
MIN_OBS_PER_STATE = 3  # the shortest instance needs this many observations per state
MIN_VAR = 1e-2  # variance floor of the standardized features (their total variance is 1)
FIT_ITER = 25  # Baum-Welch iterations
FIT_TOL = 1e-3  # convergence on log-likelihood
SEED = 0
LOG_LENGTH_FLOOR = 0.15  # std of log length for a primitive seen once or always alike
ONSET_OBS = 15  # observations (0.3 s): the first state starts on at most this much of each start
MAX_FIRST_COPIES = 6  # copies of the first state at most (each adds a state to every composite)


@dataclass(frozen=True)
class CharacterHMM:
    """A fitted left-to-right Gaussian HMM of one primitive.

    Attributes:
        name: the primitive's symbol.
        startprob: (S,) start probabilities ([1, 0, ...]).
        transmat: (S, S) transitions, upper bidiagonal, rows sum to 1.
        means: (S, F) state means, standardized features.
        variances: (S, F) diagonal variances.
        exit_prob: per-observation probability of leaving the last state.
        bic: BIC of the chosen size on the training data.
        n_obs: observations it was trained on.
        log_length: (mean, std) of the log instance length in observations (std floored at
            `LOG_LENGTH_FLOOR`), the duration model of isolated recognition.
    """

    name: str
    startprob: np.ndarray
    transmat: np.ndarray
    means: np.ndarray
    variances: np.ndarray
    exit_prob: float
    bic: float
    n_obs: int
    log_length: tuple[float, float] = (0.0, 1.0)

    @property
    def n_states(self) -> int:
        return len(self.startprob)

    def to_hmmlearn(self) -> GaussianHMM:
        """The same model as an hmmlearn `GaussianHMM` (for scoring and checks)."""
        return as_hmmlearn(self.startprob, self.transmat, self.means, self.variances)

    def log_emission(self, x: np.ndarray) -> np.ndarray:
        """(T, S) log densities of observations (T, F) under each state."""
        return log_gaussian(x, self.means, self.variances)

    def log_length_density(self, n: int) -> float:
        """log density of an instance lasting n observations (log-normal)."""
        mu, sd = self.log_length
        z = (np.log(max(n, 1)) - mu) / sd
        return float(-0.5 * z * z - np.log(sd * np.sqrt(2 * np.pi)))

    def score(self, x: np.ndarray, *, complete: bool = False) -> float:
        """log P(x | model) of one instance (T, F), ending in any state (hmmlearn's `score`),
        or with `complete` in the last state and leaving it (a whole instance: otherwise a
        short hold fits the still first state of any motion)."""
        from learning.hmm.forward import ForwardFilter

        with np.errstate(divide="ignore"):
            f = ForwardFilter(np.log(self.startprob), self.transmat)
            for row in self.log_emission(x):
                f.step(row)
            if not complete:
                return f.log_likelihood()
            end = np.full(self.n_states, -np.inf)
            end[-1] = np.log(self.exit_prob)
            return f.log_likelihood(end)


@dataclass(frozen=True)
class GaussianTerms:
    """The parts of S diagonal Gaussians' log densities that do not depend on x: inv_t (F, S)
    the inverse variances, scaled_means_t (F, S) means over variances, mean_quad (S,) the sum
    of mean^2 / variance, const (S,) the normalizing constant."""

    inv_t: np.ndarray
    scaled_means_t: np.ndarray
    mean_quad: np.ndarray
    const: np.ndarray

    @classmethod
    def of(cls, means: np.ndarray, variances: np.ndarray) -> GaussianTerms:
        """From means and variances (S, F)."""
        inv = 1.0 / variances
        return cls(
            inv_t=np.ascontiguousarray(inv.T),
            scaled_means_t=np.ascontiguousarray((means * inv).T),
            mean_quad=np.sum(means**2 * inv, axis=1),
            const=-0.5 * (means.shape[1] * np.log(2 * np.pi) + np.sum(np.log(variances), axis=1)),
        )


    def log_densities(self, x: np.ndarray) -> np.ndarray:
        """(T, S) log densities of observations x (T, F)."""
        x = np.atleast_2d(x)
        quad = (x**2) @ self.inv_t - 2.0 * x @ self.scaled_means_t + self.mean_quad
        return np.asarray(self.const - 0.5 * quad)


def log_gaussian(x: np.ndarray, means: np.ndarray, variances: np.ndarray) -> np.ndarray:
    """(T, S) diagonal-Gaussian log densities of x (T, F) for S states (S, F)."""
    return GaussianTerms.of(means, variances).log_densities(x)


def as_hmmlearn(
    startprob: np.ndarray, transmat: np.ndarray, means: np.ndarray, variances: np.ndarray
) -> GaussianHMM:
    """An hmmlearn `GaussianHMM` with these parameters (diagonal covariances)."""
    m = GaussianHMM(n_components=len(startprob), covariance_type="diag", min_covar=0.0)
    m.n_features = means.shape[1]
    m.startprob_ = startprob
    m.transmat_ = transmat
    m.means_ = means
    m.covars_ = variances
    return m


def state_candidates(lengths: Sequence[int]) -> list[int]:
    """Chain sizes to try: 1 to `MAX_STATES`, each leaving the shortest instance at least
    `MIN_OBS_PER_STATE` observations per state."""
    top = max(1, min(MAX_STATES, min(lengths) // MIN_OBS_PER_STATE))
    return list(range(1, top + 1))


def _initial(seqs: Sequence[np.ndarray], n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Left-to-right start: the first state's data is each instance's start (1 / n of it, at
    most `ONSET_OBS` observations), the other states' equal time slices of the rest, so state
    k models the k-th part of the motion and the first one its start from rest."""
    parts: list[list[np.ndarray]] = [[] for _ in range(n)]
    for x in seqs:
        if n == 1:
            parts[0].append(x)
            continue
        head = max(1, min(ONSET_OBS, len(x) // n))
        parts[0].append(x[:head])
        for k, chunk in enumerate(np.array_split(x[head:], n - 1)):
            parts[k + 1].append(chunk)
    means = np.array([np.concatenate(p).mean(axis=0) for p in parts])
    variances = np.array([np.concatenate(p).var(axis=0) for p in parts]) + MIN_VAR
    mean_len = float(np.mean([len(x) for x in seqs]))
    stay = np.full(n, 1.0 - n / max(mean_len, n + 1.0))
    stay = np.clip(stay, 0.5, 0.98)
    trans = np.diag(stay) + np.diag(1.0 - stay[:-1], 1)
    trans[-1, -1] = 1.0
    return means, variances, trans


def _fit_size(seqs: Sequence[np.ndarray], n: int) -> tuple[GaussianHMM, float]:
    x = np.concatenate(seqs)
    lengths = [len(s) for s in seqs]
    means, variances, trans = _initial(seqs, n)
    m = GaussianHMM(
        n_components=n,
        covariance_type="diag",
        min_covar=MIN_VAR,
        n_iter=FIT_ITER,
        tol=FIT_TOL,
        init_params="",
        params="tmc",
        random_state=SEED,
    )
    start = np.zeros(n)
    start[0] = 1.0
    m.startprob_, m.transmat_, m.means_, m.covars_ = start, trans, means, variances
    log = logging.getLogger("hmmlearn.base")
    level = log.level
    log.setLevel(logging.ERROR)  # hmmlearn logs EM steps that lose 1e-3 nats on tiny data
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m.fit(x, lengths)
    finally:
        log.setLevel(level)
    fitted = np.asarray(m.transmat_).copy()
    if not (np.all(np.isfinite(fitted)) and np.all(np.isfinite(m.means_))):
        # EM broke down (a state lost all its mass on near-constant data): keep the start
        m.transmat_, m.means_, m.covars_ = trans, means, variances
    else:
        empty = fitted.sum(axis=1) <= 0.0  # a state EM never visited keeps its initial row
        fitted[empty] = trans[empty]
        m.transmat_ = fitted
        # hmmlearn's M-step can leave diagonal variances below min_covar (a feature constant
        # in a hold): floor them, or such a state rejects a held-out hold for a tremor
        m.covars_ = np.maximum(np.asarray(m._covars_), MIN_VAR)
    loglik = float(m.score(x, lengths))
    f = x.shape[1]
    free = (n - 1) + 2 * n * f  # n - 1 free transitions (the last row is fixed), means, variances
    return m, -2.0 * loglik + free * np.log(len(x))


def fit_character(name: str, sequences: Sequence[np.ndarray]) -> CharacterHMM:
    """Fit the character HMM of one primitive.

    Args:
        name: the primitive's symbol.
        sequences: its instances' standardized observations, each (T_i, F).

    Raises:
        HMMError: no instance, or an instance shorter than 2 observations.
    """
    every = [np.asarray(s, dtype=np.float64) for s in sequences]
    pick = np.unique(np.linspace(0, len(every) - 1, min(len(every), MAX_INSTANCES)).round())
    seqs = [every[int(i)] for i in pick]  # spread over all instances (and so all demos)
    if not seqs or min(len(s) for s in seqs) < 2:
        raise HMMError(
            f"primitive {name}: need instances of >= 2 observations, got lengths "
            f"{[len(s) for s in seqs]}"
        )
    best: tuple[GaussianHMM, float] | None = None
    for n in state_candidates([len(s) for s in seqs]):
        m, bic = _fit_size(seqs, n)
        if best is None or bic < best[1]:
            best = (m, bic)
    assert best is not None
    m, bic = best
    n = m.n_components
    trans = np.asarray(m.transmat_) * (np.eye(n) + np.eye(n, k=1))  # the zeros stay exact
    trans /= trans.sum(axis=1, keepdims=True)
    last = n - 1
    paths = [m.predict(s) for s in seqs]
    in_last = [float(np.sum(z == last)) for z in paths]
    exit_prob = 1.0 / max(float(np.mean(in_last)), 1.0)
    log_len = np.log([len(s) for s in every])
    start = np.asarray(m.startprob_, dtype=np.float64)
    means = np.asarray(m.means_, dtype=np.float64)
    variances = np.maximum(np.asarray(m._covars_, dtype=np.float64), MIN_VAR)
    if n >= 2:
        stays = np.array([np.sum(z == 0) for z in paths], dtype=np.float64)
        start, trans, means, variances = _erlang_first_state(start, trans, means, variances, stays)
    return CharacterHMM(
        name=name,
        startprob=start,
        transmat=trans,
        means=means,
        variances=variances,
        exit_prob=exit_prob,
        bic=float(bic),
        n_obs=int(sum(len(s) for s in seqs)),
        log_length=(float(log_len.mean()), max(float(log_len.std()), LOG_LENGTH_FLOOR)),
    )


def _erlang_first_state(
    start: np.ndarray,
    trans: np.ndarray,
    means: np.ndarray,
    variances: np.ndarray,
    stays: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Replace state 0 of a left-to-right chain by k copies in a row, each staying with
    probability a: the stay in it is then a sum of k geometric ones (negative binomial, mean
    k / (1 - a), variance k a / (1 - a)^2), matched to the mean m and variance v of `stays`
    (observations the instances spent in it): k = m^2 / (v + m), a = 1 - k / m, k rounded and
    clipped to [1, `MAX_FIRST_COPIES`]. Unchanged when k is 1."""
    m = float(np.mean(stays))
    v = float(np.var(stays))
    k = int(np.clip(round(m * m / (v + m)) if m > 0 else 1, 1, MAX_FIRST_COPIES))
    if k <= 1:
        return start, trans, means, variances
    a = max(1.0 - k / m, 0.0)
    n = len(start)
    out = np.zeros((n + k - 1, n + k - 1))
    for i in range(k):
        out[i, i] = a
        out[i, i + 1] = 1.0 - a  # the last copy steps to the old state 1
    out[k:, k:] = trans[1:, 1:]
    first = np.zeros(n + k - 1)
    first[0] = 1.0
    rows = np.r_[np.zeros(k, dtype=int), np.arange(1, n)]
    return first, out, means[rows], variances[rows]


def recognize_isolated(models: Sequence[CharacterHMM], x: np.ndarray) -> list[tuple[str, float]]:
    """(name, log P(x, complete | model) + log P(length | model)) for one instance (T, F),
    best first."""
    scores = [(m.name, m.score(x, complete=True) + m.log_length_density(len(x))) for m in models]
    return sorted(scores, key=lambda s: -s[1])
