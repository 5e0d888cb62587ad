"""Numeric model arrays: the dynamic stiffness and the mass-matrix check."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import ModelError
from ofrf.model.numeric import check_mass_matrix, dynamic_stiffness


def test_dynamic_stiffness_broadcasts_frequencies_against_points():
    rng = np.random.default_rng(3)
    K, M, C = rng.normal(size=(3, 2, 4, 4))  # two points, four dofs
    w = np.array([0.5, 2.0, 7.0])
    # one frequency per point
    Z = dynamic_stiffness(K, M, C, w[:2, None, None])
    for b in range(2):
        np.testing.assert_array_equal(Z[b], K[b] - w[b] ** 2 * M[b] + 1j * w[b] * C[b])
    # every frequency for every point: (F, B, n, n)
    Z = dynamic_stiffness(K[None], M[None], C[None], w[:, None, None, None])
    assert Z.shape == (3, 2, 4, 4) and Z.dtype == complex
    np.testing.assert_array_equal(Z[2, 1], K[1] - 49.0 * M[1] + 7.0j * C[1])
    # a scalar frequency; at w = 0 the static stiffness
    np.testing.assert_array_equal(dynamic_stiffness(K, M, C, 0.0), K + 0j)


def test_harmonic_balance_per_point_stiffness_is_the_model_one(two_dof):
    num = two_dof.numeric()
    Z = dynamic_stiffness(num.K, num.M, num.C, 3.0)
    assert Z.shape == (1, 2, 2)
    from ofrf.solve.harmonic_balance import dynamic_stiffness as per_point

    np.testing.assert_array_equal(per_point(num, np.array([3.0])), Z)


@pytest.mark.parametrize("m, match", [
    (np.array([[[-1.0]]]), "mass of dof a must be positive, got -1"),
    (np.array([[[1.0, 0.2], [0.0, 1.0]]]), "must be symmetric"),
    (np.array([[[1.0, 2.0], [2.0, 1.0]]]), "must be positive definite"),
])
def test_mass_matrix_check(m, match):
    with pytest.raises(ModelError, match=match):
        check_mass_matrix(m, ("a", "b"))
    check_mass_matrix(np.eye(m.shape[-1])[None], ("a", "b"))  # a valid one passes
