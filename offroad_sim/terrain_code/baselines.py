"""Evaluation baselines of the terrain code, numpy only: PCA-16 (the reconstruction the SWAE must beat, and
its initialisation), k-NN and multinomial logistic regression (terrain-kind accuracy from a code)."""

from __future__ import annotations

import numpy as np

from offroad_sim.terrain_code.base import CODE_DIM


def pca_fit(patches: np.ndarray, n_components: int = CODE_DIM) -> tuple[np.ndarray, np.ndarray]:
    """(mean (D,), components (n_components, D)) of flattened patches (float64 covariance eigen-decomposition)."""
    flat = patches.reshape(len(patches), -1).astype(np.float64)
    mean = flat.mean(axis=0)
    cov = (flat - mean).T @ (flat - mean) / len(flat)
    values, vectors = np.linalg.eigh(cov)
    return mean, vectors[:, ::-1][:, :n_components].T.copy()


def pca_reconstruct(patches: np.ndarray, mean: np.ndarray, components: np.ndarray) -> np.ndarray:
    """Project patches on the PCA subspace and back (same shape, float64)."""
    flat = patches.reshape(len(patches), -1).astype(np.float64) - mean
    return ((flat @ components.T) @ components + mean).reshape(patches.shape)


def knn_predict(
    train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray, k: int = 5, chunk: int = 512
) -> np.ndarray:
    """Majority vote of the k nearest (Euclidean) training points; ties go to the nearest neighbour's class."""
    train_x = train_x.astype(np.float64)
    sq = (train_x**2).sum(axis=1)
    n_classes = int(train_y.max()) + 1
    out = np.empty(len(test_x), dtype=np.int64)
    for i in range(0, len(test_x), chunk):
        q = test_x[i : i + chunk].astype(np.float64)
        d = sq[None] - 2 * q @ train_x.T
        idx = np.argpartition(d, k - 1, axis=1)[:, :k]
        order = np.take_along_axis(d, idx, axis=1).argsort(axis=1)
        idx = np.take_along_axis(idx, order, axis=1)
        votes = train_y[idx]
        counts = np.stack([(votes == c).sum(axis=1) for c in range(n_classes)], axis=1)
        # Add a small bonus to the nearest neighbour's class to break ties deterministically.
        counts = counts + 0.5 * (np.arange(n_classes)[None] == votes[:, :1])
        out[i : i + chunk] = counts.argmax(axis=1)
    return out


def logistic_regression_predict(
    train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray, steps: int = 500, lr: float = 0.5, l2: float = 1e-4
) -> np.ndarray:
    """Multinomial logistic regression (standardised inputs, full-batch gradient descent with momentum)."""
    mean, std = train_x.mean(axis=0), train_x.std(axis=0) + 1e-8
    x = np.hstack([(train_x - mean) / std, np.ones((len(train_x), 1))])
    n_classes = int(train_y.max()) + 1
    onehot = np.eye(n_classes)[train_y]
    w = np.zeros((x.shape[1], n_classes))
    velocity = np.zeros_like(w)
    for _ in range(steps):
        logits = x @ w
        logits -= logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        p /= p.sum(axis=1, keepdims=True)
        grad = x.T @ (p - onehot) / len(x) + l2 * w
        velocity = 0.9 * velocity - lr * grad
        w += velocity
    xt = np.hstack([(test_x - mean) / std, np.ones((len(test_x), 1))])
    return (xt @ w).argmax(axis=1)
