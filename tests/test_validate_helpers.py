"""The input checks added for the robot side: per-joint vectors, bounds, text and paths."""

import numpy as np
import pytest

from scara_lab._validate import as_folder, as_path, as_scalar, as_text, as_vector

JOINTS = ("theta1", "theta2", "d3", "theta4")


def test_as_vector_returns_floats_and_names_a_bad_entry_by_index_and_label():
    assert as_vector("kp", np.array([1, 2, 3, 4]), JOINTS) == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(ValueError, match=r"`kp` must have one gain per joint \(4\), got shape "
                                         r"\(3,\)"):
        as_vector("kp", [1, 2, 3], JOINTS, item="gain")
    with pytest.raises(ValueError, match=r"`kp` must not be negative, but `kp\[2\]` \(d3\) is -1"):
        as_vector("kp", [1, 2, -1, 4], JOINTS, nonnegative=True)
    with pytest.raises(ValueError, match=r"`g` must be positive, but `g\[1\]` \(theta2\) is 0"):
        as_vector("g", [1, 0, 1, 1], JOINTS, positive=True)
    with pytest.raises(ValueError, match=r"`m` must have one value per link \(2\)"):
        as_vector("m", [1.0], ("link 1", "link 2"), per="link")
    with pytest.raises(ValueError, match=r"`q\[3\]` is nan"):
        as_vector("q", [0, 0, 0, np.nan], JOINTS)
    with pytest.raises(ValueError, match="`q` must be 1-D"):
        as_vector("q", np.zeros((2, 4)), JOINTS)


def test_as_scalar_bounds_name_the_range_and_unit():
    assert as_scalar("f", 0.01, low=0.01, high=1) == 0.01
    with pytest.raises(ValueError, match=r"`f` must be in \[0.01, 1\], got 1e-06"):
        as_scalar("f", 1e-6, low=0.01, high=1)
    with pytest.raises(ValueError, match="`t` must be at most 3600 s, got 4000 s"):
        as_scalar("t", 4000, unit="s", high=3600)
    with pytest.raises(ValueError, match="`t` must be at least 2, got 1"):
        as_scalar("t", 1, low=2)


def test_as_text():
    assert as_text("host", "h") == "h"
    for bad in ("", None, 5):
        with pytest.raises(ValueError, match=r"`host` must be a non-empty string \(an address\), "
                                             r"got"):
            as_text("host", bad, "an address")


def test_as_path_and_as_folder(tmp_path):
    assert as_path("p", str(tmp_path)) == tmp_path
    with pytest.raises(ValueError, match=r"`p` must be a path \(str or os.PathLike\), got None"):
        as_path("p", None)
    with pytest.raises(ValueError, match="`p` must be a path"):
        as_path("p", "")
    assert as_folder("d", tmp_path) == tmp_path
    with pytest.raises(ValueError, match="`d` must be an existing folder to serve, got"):
        as_folder("d", tmp_path / "nope", "to serve")
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="`d` must be an existing folder, got"):
        as_folder("d", tmp_path / "f")
