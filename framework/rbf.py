"""The Gaussian radial-basis-function layer ``S(Z)``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .errors import ParameterError
from .validation import check_positive_scalar

__all__ = ["GaussianRBF", "StackedRBF"]


class GaussianRBF:
    """Gaussian hidden layer, ``S_j(Z) = exp(-||Z - mu_j||^2 / sigma^2)``.

    Parameters
    ----------
    centers : array_like, shape (m, p)
        Node positions ``mu_j`` in the input space.
    sigma : float
        Width (same unit as the inputs). Note the paper's form divides by ``sigma^2``, not
        ``2 sigma^2``.

    Attributes
    ----------
    m, p : int
        Number of nodes and input dimension.
    """

    def __init__(self, centers: ArrayLike, sigma: float) -> None:
        c = np.asarray(centers, dtype=float)
        if c.ndim != 2 or c.shape[0] < 1 or not np.all(np.isfinite(c)):
            raise ParameterError(
                "The 'centers' parameter of GaussianRBF must be a finite array of shape "
                f"(m, p) with m >= 1. Got shape {c.shape} instead."
            )
        self.centers = np.ascontiguousarray(c)
        self.sigma = check_positive_scalar(sigma, "sigma", "GaussianRBF")
        self.m, self.p = c.shape
        self._neg_gamma = -1.0 / self.sigma**2
        self._c2 = np.einsum("ij,ij->i", self.centers, self.centers)
        self._neg2ct = np.ascontiguousarray(-2.0 * self.centers.T)  # (p, m)

    def __call__(self, Z: ArrayLike) -> np.ndarray:
        """Activations.

        Parameters
        ----------
        Z : array_like, shape (K, p) or (p,)

        Returns
        -------
        numpy.ndarray, shape (K, m) or (m,)
        """
        Z = np.asarray(Z, dtype=float)
        if Z.shape[-1] != self.p or Z.ndim > 2:
            raise ParameterError(
                f"GaussianRBF expects inputs of shape (K, {self.p}) or ({self.p},). Got "
                f"{Z.shape} instead."
            )
        if Z.ndim == 1:
            # One input (a controller call in a real-time loop): the same expansion and order
            # of operations as for many, in place, with a scalar |Z|^2.
            d2 = Z.dot(self._neg2ct)  # ndarray.dot: less dispatch than @ on one vector
            d2 += Z.dot(Z)
            d2 += self._c2
            np.maximum(d2, 0.0, out=d2)
            d2 *= self._neg_gamma
            return np.exp(d2, out=d2)
        return _activations(Z, self._neg2ct, self._c2, self._neg_gamma)

    def __repr__(self) -> str:
        return f"GaussianRBF(m={self.m}, p={self.p}, sigma={self.sigma:g})"


class StackedRBF:
    """Several Gaussian layers with the same node count on one input, evaluated together.

    The activations of R layers (different centres and widths) at the same inputs, as R calls
    of :class:`GaussianRBF` would give them, but through one BLAS product over all R m nodes:
    a batch of runs that track one reference (seeds, widths) gets its features in one pass.

    Parameters
    ----------
    layers : sequence of GaussianRBF
        R layers with equal ``m`` and ``p``.
    """

    def __init__(self, layers: Sequence[GaussianRBF]) -> None:
        layers = list(layers)
        if not layers or len({(g.m, g.p) for g in layers}) != 1:
            raise ParameterError("StackedRBF needs one or more layers with equal m and p.")
        self.R, self.m, self.p = len(layers), layers[0].m, layers[0].p
        self._neg2ct = np.concatenate([g._neg2ct for g in layers], axis=1)  # (p, R m)
        self._c2 = np.concatenate([g._c2 for g in layers])
        self._neg_gamma = np.repeat([g._neg_gamma for g in layers], self.m)

    def __call__(self, Z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Activations at inputs ``Z`` (K, p): shape (K, R, m), written into ``out`` if given
        (a (K, R, m) C-contiguous buffer, e.g. reused chunk after chunk)."""
        K = len(Z)
        if out is not None and not (out.shape == (K, self.R, self.m) and out.flags.c_contiguous):
            raise ParameterError(
                f"StackedRBF's out must be C-contiguous of shape {(K, self.R, self.m)}."
            )
        flat = None if out is None else out.reshape(K, self.R * self.m)  # a view
        return _activations(Z, self._neg2ct, self._c2, self._neg_gamma, flat).reshape(
            K, self.R, self.m
        )


def _activations(Z, neg2ct, c2, neg_gamma, out=None):
    """``exp(-gamma ||Z - mu||^2)`` for inputs (K, p) and nodes given by ``-2 mu^T`` (p, m)."""
    # ||Z - mu||^2 = |Z|^2 + |mu|^2 - 2 Z mu^T through one BLAS product, as scikit-learn's
    # rbf_kernel computes it, in place and without its input copies.
    d2 = np.matmul(Z, neg2ct, out=out)
    d2 += np.einsum("ij,ij->i", Z, Z)[:, None]
    d2 += c2
    np.maximum(d2, 0.0, out=d2)
    d2 *= neg_gamma
    return np.exp(d2, out=d2)
