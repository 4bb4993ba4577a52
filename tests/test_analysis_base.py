"""Every analysis says so when a result is read before compute()."""

import copy

import numpy as np
import pytest

from dipsim.analysis import (
    BlockAverage,
    ContactStatistics,
    MeanSquaredDisplacement,
    MinimumSeparation,
    Occupancy,
    PairDistribution,
    VelocityStatistics,
)
from dipsim.analysis.contacts import ContactAngles

RESULTS = [
    (BlockAverage, "error"),
    (MeanSquaredDisplacement, "D"),
    (VelocityStatistics, "std"),
    (PairDistribution, "p"),
    (Occupancy, "sigma"),
    (MinimumSeparation, "value"),
    (ContactStatistics, "contacts_per_particle"),
    (ContactAngles, "per_step"),
]


@pytest.mark.parametrize(("cls", "result"), RESULTS)
def test_a_result_read_before_compute_is_a_clear_error(cls, result):
    with pytest.raises(AttributeError, match=rf"^{cls.__name__}\.{result}: read before compute"):
        getattr(cls(), result)
    assert not hasattr(cls(), result)  # still an AttributeError: hasattr and getattr work


def test_after_compute_results_are_read_and_a_wrong_name_is_a_plain_error(rng):
    walk = np.cumsum(rng.normal(size=(200, 10, 3)), axis=0)
    msd = MeanSquaredDisplacement().compute(walk, 1.0)
    assert msd.D.shape == (3,)
    with pytest.raises(AttributeError, match="has no attribute 'D_typo'"):
        msd.D_typo  # noqa: B018
    np.testing.assert_array_equal(copy.deepcopy(msd).D, msd.D)
