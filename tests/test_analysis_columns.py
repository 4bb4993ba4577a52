"""The MSD's scratch file: frames appended a chunk at a time read back as each axis's particle
columns, whole series in order, and the file and its directory are gone after, also on error."""

import numpy as np
import pytest

from dipsim.analysis.columns import ColumnFile
from dipsim.analysis.msd import MeanSquaredDisplacement, msd_fft


@pytest.mark.parametrize(("width", "chunk"), [(1, 1), (3, 4), (7, 11), (100, 50)])
def test_blocks_are_the_columns_of_the_appended_frames(tmp_path, rng, width, chunk):
    x = rng.normal(size=(23, 7, 3))
    with ColumnFile(23, 7, width, tmp_path) as f:
        assert f.path.parent.parent == tmp_path  # beside the run
        for a in range(0, 23, chunk):
            f.append(x[a : a + chunk])
        for axis in range(3):
            blocks = list(f.blocks(axis))
            assert all(b.shape[0] == 23 and b.shape[1] <= width for b in blocks)
            np.testing.assert_array_equal(np.concatenate(blocks, axis=1), x[:, :, axis])
    assert list(tmp_path.iterdir()) == []


def test_the_scratch_file_is_removed_on_error(tmp_path, rng):
    with pytest.raises(RuntimeError, match="mid-pass"), ColumnFile(4, 2, 1, tmp_path) as f:
        f.append(rng.normal(size=(2, 2, 3)))
        raise RuntimeError("mid-pass")
    assert list(tmp_path.iterdir()) == []


def test_incomplete_or_excess_frames_are_refused(tmp_path, rng):
    with ColumnFile(4, 2, 1, tmp_path) as f:
        f.append(rng.normal(size=(3, 2, 3)))
        with pytest.raises(ValueError, match="3 of 4 frames"):
            next(f.blocks(0))
        with pytest.raises(ValueError, match="beyond"):
            f.append(rng.normal(size=(2, 2, 3)))


def test_the_msd_from_the_file_is_the_msd_of_the_positions(tmp_path, rng):
    """Oracle: msd_fft of the positions in memory and the direct sum over origins."""
    x = np.cumsum(rng.normal(size=(40, 9, 3)), axis=0)
    with ColumnFile(40, 9, 2, tmp_path) as f:
        f.append(x)
        got = MeanSquaredDisplacement().compute_columns(f.blocks, 40, 0.1)
    want = MeanSquaredDisplacement().compute(x, 0.1)
    # round-off: the columns are summed in other groups
    np.testing.assert_allclose(got.msd, want.msd, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got.D, want.D, rtol=1e-12)
    direct = [np.mean((x[m:, :, 0] - x[: 40 - m, :, 0]) ** 2) for m in range(40)]
    np.testing.assert_allclose(msd_fft(x[:, :, 0]), direct, rtol=1e-10, atol=1e-12)
