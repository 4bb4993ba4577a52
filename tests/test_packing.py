import numpy as np
import pytest

from dipsim.errors import InputError
from dipsim.packing import GROWTH_RATE, frame_state, random_packing
from dipsim.records import FrameData
from dipsim.trajectory import TrajectoryWriter
from standins import box_side, brute_min_separation

DC = 2.005


@pytest.mark.parametrize("phi", [0.005, 0.3, 0.6])
def test_random_packing_is_overlap_free_at_the_contact_distance(phi):
    n = 200
    L = box_side(n, phi)
    x, info = random_packing(n, L, DC, seed=5)
    assert x.shape == (n, 3)
    assert np.all((x >= 0) & (x < L))
    assert brute_min_separation(x, L) >= DC
    assert info["growth_rate"] == GROWTH_RATE
    assert info["status"] == "target"
    assert info["packed_density"] >= phi * (DC / 2) ** 3


def test_random_packing_is_seeded():
    L = box_side(100, 0.3)
    a, _ = random_packing(100, L, DC, seed=1)
    b, _ = random_packing(100, L, DC, seed=1)
    c, _ = random_packing(100, L, DC, seed=2)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def write_frame(path, x, L):
    with TrajectoryWriter(path, L, {}) as w:
        w.append(FrameData(0, 0.0, x, np.zeros_like(x), 0.0))


def test_frame_state_pushes_near_contacts_to_d_c(tmp_path, rng):
    n = 100
    L = box_side(n, 0.3)
    x, _ = random_packing(n, L, 2.0005, seed=3)  # some pairs in [2, d_c)
    assert brute_min_separation(x, L) < DC
    write_frame(tmp_path / "f.gsd", x, L)
    y, info = frame_state(tmp_path / "f.gsd", n, L, DC, 1e-6, 1000)
    assert brute_min_separation(y, L) >= DC - 1e-6
    assert info["contacts_resolved"] > 0
    # float32 storage: positions within a few float32 ulps of the frame written
    d = (y - x + 0.5 * L) % L - 0.5 * L
    assert np.max(np.abs(d)) < 0.5 * (DC - 2.0) + 1e-5 * L


def test_frame_state_rejects_overlaps_and_mismatches(tmp_path):
    L = 12.0
    x = np.array([[1.0, 1.0, 1.0], [2.5, 1.0, 1.0], [6.0, 6.0, 6.0]])
    write_frame(tmp_path / "f.gsd", x, L)
    with pytest.raises(InputError, match=r"^system.initial: spheres 0 and 1 .* overlap"):
        frame_state(tmp_path / "f.gsd", 3, L, DC, 1e-6, 1000)
    with pytest.raises(InputError, match=r"^system.initial: .* holds 3 particles, config 4"):
        frame_state(tmp_path / "f.gsd", 4, L, DC, 1e-6, 1000)
    with pytest.raises(InputError, match=r"^system.initial: .* box side"):
        frame_state(tmp_path / "f.gsd", 3, 13.0, DC, 1e-6, 1000)
    (tmp_path / "junk.gsd").write_bytes(b"not a gsd file")
    with pytest.raises(InputError, match=r"^system.initial: cannot read"):
        frame_state(tmp_path / "junk.gsd", 3, L, DC, 1e-6, 1000)


@pytest.mark.parametrize(
    ("row", "value", "words"),
    [(1, np.nan, "sphere 1 .* non-finite position"), (2, np.inf, "sphere 2 .* non-finite")],
)
def test_frame_state_names_system_initial_for_non_finite_positions(tmp_path, row, value, words):
    L = 12.0
    x = np.array([[1.0, 1.0, 1.0], [4.5, 1.0, 1.0], [6.0, 6.0, 6.0]])
    x[row, 1] = value
    write_frame(tmp_path / "f.gsd", x, L)
    with pytest.raises(InputError, match=rf"^system.initial: {words}"):
        frame_state(tmp_path / "f.gsd", 3, L, DC, 1e-6, 1000)
